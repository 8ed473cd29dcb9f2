//! The robot: an immutable description resolved against a MuJoCo model
//! ([`Robot`]), and the model quantities an inverse-dynamics controller needs,
//! computed from measured state on the controller's own MuJoCo data
//! ([`RobotData`]).

mod data;
mod description;

use std::path::Path;
use std::sync::Arc;

use nalgebra::{DVector, Vector2};

pub use data::{FrameKinematics, RobotData};
pub use description::{DescriptionError, HandDescription, RobotDescription, SoleDescription, StepReachDescription};

use crate::sim::{ActuatorId, BodyId, GeomId, JointId, KeyId, Model, SimError, SiteId};

/// Why a robot could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error(transparent)]
    Description(#[from] DescriptionError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("robot {robot}: {message}")]
    Structure { robot: String, message: String },
}

/// A sole resolved to model ids.
#[derive(Clone, Debug)]
pub struct Sole {
    pub name: String,
    pub site: SiteId,
    pub geom: GeomId,
    pub body: BodyId,
    pub corner_sites: [SiteId; 4],
    /// Address and size of the force sensor's output in sensordata.
    pub force_sensor: Option<(usize, usize)>,
    /// Address of the touch sensor's output in sensordata.
    pub touch_sensor: Option<usize>,
    /// Corners of the sole rectangle in the sole frame (x, y), m,
    /// counter-clockwise from back-right.
    pub corners: [Vector2<f64>; 4],
}

/// A hand resolved to model ids.
#[derive(Clone, Debug)]
pub struct Hand {
    pub name: String,
    pub site: SiteId,
    pub body: BodyId,
}

/// An actuated joint: a hinge or slide with one motor.
#[derive(Clone, Debug)]
pub struct ActuatedJoint {
    pub name: String,
    pub joint: JointId,
    pub actuator: ActuatorId,
    /// Index in qpos.
    pub qpos_index: usize,
    /// Index in qvel (≥ 6: after the free flyer).
    pub dof_index: usize,
    /// Position limits, rad (±∞ when unlimited).
    pub position_limits: (f64, f64),
    /// Torque limit |τ| ≤ this, N·m (∞ when unlimited).
    pub torque_limit: f64,
    /// Speed limit |q̇| ≤ this, rad/s (∞ when unlimited).
    pub velocity_limit: f64,
}

/// Everything the controller knows about the robot, fixed at set-up.
pub struct Robot {
    pub description: RobotDescription,
    pub model: Arc<Model>,
    pub root: BodyId,
    pub trunk: BodyId,
    pub nominal_key: KeyId,
    /// Nominal configuration (nq).
    pub nominal_qpos: DVector<f64>,
    pub soles: [Sole; 2],
    pub hands: Vec<Hand>,
    /// One per actuator, in actuator order; τ vectors follow this order.
    pub joints: Vec<ActuatedJoint>,
    /// Mass of the robot (the root's subtree), kg.
    pub mass: f64,
}

impl Robot {
    /// Loads a description file and its MJCF.
    pub fn from_description_file(path: impl AsRef<Path>) -> Result<Robot, RobotError> {
        let description = RobotDescription::from_file(path)?;
        let model = Arc::new(Model::from_xml_file(description.mjcf_path())?);
        Robot::new(description, model)
    }

    /// Resolves a description against an already loaded model.
    pub fn new(description: RobotDescription, model: Arc<Model>) -> Result<Robot, RobotError> {
        let structure = |message: String| RobotError::Structure { robot: description.name.clone(), message };
        let root = model.body(&description.root_body)?;
        let trunk = model.body(&description.trunk_body)?;
        let nominal_key = model.key(&description.nominal_keyframe)?;

        let (nq, nv, nu) = (model.nq(), model.nv(), model.nu());
        if nq < 7 || nv < 6 {
            return Err(structure(format!("needs a free-flying root: nq = {nq}, nv = {nv}")));
        }
        if nu != nv - 6 {
            return Err(structure(format!(
                "every joint but the free flyer must carry one motor: nv - 6 = {} joints, {nu} actuators",
                nv - 6
            )));
        }
        let root_dofs = model.body_dofs(root);
        if root_dofs != (0, 6) {
            return Err(structure(format!("root body {} must own the free joint (dofs 0..6)", description.root_body)));
        }
        // The CoM's motion is read off M's translational rows (see
        // `RobotData`), which a rotor inertia on a free joint would distort.
        let root_joint_is_free = (0..model.njnt())
            .map(JointId)
            .find(|&joint| model.joint_dof_address(joint) == 0)
            .is_some_and(|joint| model.joint_is_free(joint));
        if !root_joint_is_free {
            return Err(structure(format!("root body {} must own a free joint", description.root_body)));
        }
        if (0..3).any(|dof| model.dof_armature(dof) != 0.0) {
            return Err(structure(format!(
                "the free joint of {} has armature on its translation; remove it (it has no physical meaning there)",
                description.root_body
            )));
        }

        let mut joints = Vec::with_capacity(nu);
        let mut dof_seen = vec![false; nv];
        for a in 0..nu {
            let actuator = ActuatorId(a);
            let name = model.actuator_name(actuator);
            let joint = model
                .actuator_joint(actuator)
                .ok_or_else(|| structure(format!("actuator {name:?} does not drive a joint")))?;
            if model.actuator_gear(actuator) != 1.0 {
                return Err(structure(format!("actuator {name:?} must be a motor with gear 1 (τ = ctrl)")));
            }
            let dof_index = model.joint_dof_address(joint);
            if model.joint_is_free(joint) || dof_index < 6 || dof_seen[dof_index] {
                return Err(structure(format!("actuator {name:?} must drive its own 1-dof joint")));
            }
            dof_seen[dof_index] = true;
            let torque_limit = match model.actuator_ctrl_range(actuator) {
                Some((lo, hi)) => lo.abs().min(hi.abs()),
                None => f64::INFINITY,
            };
            let joint_name = model.joint_name(joint);
            let velocity_limit = description.velocity_limits.get(&joint_name).copied().unwrap_or(f64::INFINITY);
            joints.push(ActuatedJoint {
                name: joint_name,
                joint,
                actuator,
                qpos_index: model.joint_qpos_address(joint),
                dof_index,
                position_limits: model.joint_range(joint).unwrap_or((f64::NEG_INFINITY, f64::INFINITY)),
                torque_limit,
                velocity_limit,
            });
        }
        for name in description.velocity_limits.keys() {
            model.joint(name)?;
        }

        let sole = |d: &SoleDescription| -> Result<Sole, RobotError> {
            let mut corner_sites = [SiteId(0); 4];
            for (slot, name) in corner_sites.iter_mut().zip(&d.corner_sites) {
                *slot = model.site(name)?;
            }
            let force_sensor = d.force_sensor.as_deref().map(|n| model.sensor(n).map(|s| model.sensor_span(s))).transpose()?;
            let touch_sensor = d.touch_sensor.as_deref().map(|n| model.sensor(n).map(|s| model.sensor_span(s).0)).transpose()?;
            Ok(Sole {
                name: d.name.clone(),
                site: model.site(&d.site)?,
                geom: model.geom(&d.geom)?,
                body: model.body(&d.body)?,
                corner_sites,
                force_sensor,
                touch_sensor,
                corners: [
                    Vector2::new(d.x_min, d.y_min),
                    Vector2::new(d.x_max, d.y_min),
                    Vector2::new(d.x_max, d.y_max),
                    Vector2::new(d.x_min, d.y_max),
                ],
            })
        };
        let soles = [sole(&description.soles[0])?, sole(&description.soles[1])?];
        let hands = description
            .hands
            .iter()
            .map(|h| Ok(Hand { name: h.name.clone(), site: model.site(&h.site)?, body: model.body(&h.body)? }))
            .collect::<Result<Vec<_>, RobotError>>()?;
        let nominal_qpos = DVector::from_column_slice(model.key_qpos(nominal_key));
        let mass = model.body_subtree_mass(root);
        Ok(Robot { description, model, root, trunk, nominal_key, nominal_qpos, soles, hands, joints, mass })
    }

    /// Number of actuated joints (= nv − 6).
    pub fn actuated_count(&self) -> usize {
        self.joints.len()
    }

    /// The hand with this role name.
    pub fn hand(&self, name: &str) -> Option<(usize, &Hand)> {
        self.hands.iter().enumerate().find(|(_, h)| h.name == name)
    }

    /// Index (into `joints`, the actuator order) of the actuated joint with this name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The sole with this role name.
    pub fn sole_index(&self, name: &str) -> Option<usize> {
        self.soles.iter().position(|s| s.name == name)
    }

    /// Whether a geom belongs to this robot (its body descends from the root).
    pub fn owns_geom(&self, geom: GeomId) -> bool {
        self.model.body_root(self.model.geom_body(geom)) == self.root
    }

    /// Normal force on a sole from its sensors, N (touch sensor if there is one,
    /// else the force sensor's z), or None when it has no sensor.
    pub fn sole_normal_force(&self, sole: usize, sensordata: &[f64]) -> Option<f64> {
        let s = &self.soles[sole];
        if let Some(address) = s.touch_sensor {
            return sensordata.get(address).copied();
        }
        s.force_sensor.and_then(|(address, _)| sensordata.get(address + 2).map(|f| f.abs()))
    }
}
