//! A plant that is not the controller's model: another MJCF of the same
//! robot (other masses, a payload, other friction), measurement noise and
//! latency. The controller keeps its own model throughout.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::MeasurementNoise;
use crate::robot::{Robot, RobotError};
use crate::sim::Model;

/// How the simulated plant differs from the controller's model.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlantVariant {
    /// Another MJCF of the same robot, simulated instead of the robot
    /// description's: the same joints and actuators in the same order, the
    /// same sensors, the bodies and sites the description names.
    pub mjcf: Option<PathBuf>,
    /// Measurement noise.
    pub noise: MeasurementNoise,
    /// Latency of the measurement, whole control ticks.
    pub delay_ticks: usize,
    /// Seed of the noise.
    pub seed: u64,
}

/// Why a plant variant cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    #[error("plant model {path}: {source}")]
    Load { path: PathBuf, source: RobotError },
    #[error("plant model {path} is not the controller's robot: {what} differs ({plant} in the plant, {controller} in the controller's model)")]
    Incompatible { path: PathBuf, what: &'static str, plant: String, controller: String },
    #[error("measurement noise must be finite and ≥ 0 (got {0:?})")]
    BadNoise(MeasurementNoise),
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
}

impl PlantVariant {
    /// The exact plant: the controller's own model, no noise, no latency.
    pub fn exact() -> PlantVariant {
        PlantVariant::default()
    }

    /// Whether it differs from the exact plant.
    pub fn is_exact(&self) -> bool {
        self.mjcf.is_none() && self.noise.is_zero() && self.delay_ticks == 0
    }

    /// Checks the settings that need no model (the noise).
    pub fn validate(&self) -> Result<(), PlantError> {
        if self.noise.is_valid() { Ok(()) } else { Err(PlantError::BadNoise(self.noise)) }
    }

    /// The robot the plant simulates: `robot` itself, or the same
    /// description resolved against the variant's MJCF (checked to be the
    /// same robot as far as the controller can tell).
    pub fn plant_robot(&self, robot: &Arc<Robot>) -> Result<Arc<Robot>, PlantError> {
        self.validate()?;
        match &self.mjcf {
            None => Ok(Arc::clone(robot)),
            Some(path) => load_plant(robot, path).map(Arc::new),
        }
    }
}

fn load_plant(robot: &Robot, path: &Path) -> Result<Robot, PlantError> {
    let load = |source: RobotError| PlantError::Load { path: path.to_path_buf(), source };
    let model = Arc::new(Model::from_xml_file(path).map_err(|e| load(e.into()))?);
    let plant = Robot::new(robot.description.clone(), model).map_err(load)?;
    let differs = |what: &'static str, plant: String, controller: String| PlantError::Incompatible { path: path.to_path_buf(), what, plant, controller };
    let sizes = |r: &Robot| (r.model.nq(), r.model.nv(), r.model.nu());
    if sizes(&plant) != sizes(robot) {
        return Err(differs("(nq, nv, nu)", format!("{:?}", sizes(&plant)), format!("{:?}", sizes(robot))));
    }
    for (p, c) in plant.joints.iter().zip(&robot.joints) {
        if (p.name.as_str(), p.qpos_index, p.dof_index) != (c.name.as_str(), c.qpos_index, c.dof_index) {
            return Err(differs("the joint order", p.name.clone(), c.name.clone()));
        }
    }
    for (p, c) in plant.soles.iter().zip(&robot.soles) {
        if (p.force_sensor, p.touch_sensor) != (c.force_sensor, c.touch_sensor) {
            return Err(differs("the sole sensors' layout", format!("{:?}", (p.force_sensor, p.touch_sensor)), format!("{:?}", (c.force_sensor, c.touch_sensor))));
        }
    }
    let key = |r: &Robot| r.nominal_qpos.iter().map(|v| format!("{v:.6}")).collect::<Vec<_>>().join(" ");
    if key(&plant) != key(robot) {
        return Err(differs("the nominal keyframe", key(&plant), key(robot)));
    }
    Ok(plant)
}
