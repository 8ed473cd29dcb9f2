//! The plant: a headless MuJoCo simulation of the robot with a controller
//! in the loop, and the fall detector that judges it.

use std::sync::Arc;

use crate::controller::{Controller, ControllerError, Measurement};
use crate::robot::Robot;
use crate::sim::{Data, GeomId, SimError};

/// Thresholds of the fall detector.
#[derive(Clone, Debug)]
pub struct FallSettings {
    /// The root body below this height is a fall, m.
    pub min_root_height: f64,
    /// The trunk's z axis tilted past this from vertical is a fall, rad.
    pub max_trunk_tilt: f64,
}

impl Default for FallSettings {
    fn default() -> Self {
        FallSettings { min_root_height: 0.4, max_trunk_tilt: 45f64.to_radians() }
    }
}

/// How the robot fell.
#[derive(Clone, Debug, PartialEq)]
pub enum FallCause {
    /// A robot geom other than a sole touched the environment.
    Contact { geom: String, other: String },
    /// The root dropped below the threshold (height in m).
    RootTooLow { height: f64 },
    /// The trunk tilted past the threshold (angle in rad).
    TrunkTilted { angle: f64 },
}

/// A detected fall.
#[derive(Clone, Debug, PartialEq)]
pub struct Fall {
    /// Time of detection, s.
    pub time: f64,
    pub cause: FallCause,
}

impl std::fmt::Display for Fall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.cause {
            FallCause::Contact { geom, other } => write!(f, "fell at t = {:.3} s: {geom} touched {other}", self.time),
            FallCause::RootTooLow { height } => write!(f, "fell at t = {:.3} s: root at {height:.3} m", self.time),
            FallCause::TrunkTilted { angle } => {
                write!(f, "fell at t = {:.3} s: trunk tilted {:.1}°", self.time, angle.to_degrees())
            }
        }
    }
}

/// Watches the plant for a fall. Reads the contact list, which a controller must not.
pub struct FallDetector {
    robot: Arc<Robot>,
    settings: FallSettings,
    sole_geoms: [GeomId; 2],
}

impl FallDetector {
    pub fn new(robot: &Arc<Robot>, settings: FallSettings) -> FallDetector {
        FallDetector { robot: Arc::clone(robot), settings, sole_geoms: [robot.soles[0].geom, robot.soles[1].geom] }
    }

    /// Checks the plant's data after its positions and contacts were computed.
    pub fn check(&self, data: &Data) -> Option<Fall> {
        let time = data.time();
        let model = &self.robot.model;
        for i in 0..data.contact_count() {
            let Some(c) = data.contact(i) else { break };
            let (own1, own2) = (self.robot.owns_geom(c.geom1), self.robot.owns_geom(c.geom2));
            if own1 == own2 {
                continue;
            }
            let (mine, other) = if own1 { (c.geom1, c.geom2) } else { (c.geom2, c.geom1) };
            if self.sole_geoms.contains(&mine) {
                continue;
            }
            let name = |g: GeomId| {
                let n = model.geom_name(g);
                if n.is_empty() { format!("geom {} of body {}", g.index(), model.body_name(model.geom_body(g))) } else { n }
            };
            return Some(Fall { time, cause: FallCause::Contact { geom: name(mine), other: name(other) } });
        }
        let root = data.body_position(self.robot.root);
        if root[2] < self.settings.min_root_height {
            return Some(Fall { time, cause: FallCause::RootTooLow { height: root[2] } });
        }
        let trunk = data.body_rotation(self.robot.trunk);
        // The trunk's z axis in the world is the third column of world_from_trunk.
        let angle = trunk[8].clamp(-1.0, 1.0).acos();
        if angle > self.settings.max_trunk_tilt {
            return Some(Fall { time, cause: FallCause::TrunkTilted { angle } });
        }
        None
    }
}

/// A controller in the simulation loop: given the measurement, write the
/// actuator torques (nu, N·m).
pub trait Control {
    /// The error a tick may end with; the run stops and reports it.
    type Error: std::error::Error + Send + Sync + 'static;
    fn control(&mut self, measurement: &Measurement, tau: &mut [f64]) -> Result<(), Self::Error>;
}

impl Control for Controller {
    type Error = ControllerError;
    fn control(&mut self, measurement: &Measurement, tau: &mut [f64]) -> Result<(), ControllerError> {
        self.tick(measurement, tau).map(|_| ())
    }
}

/// A closure as a controller.
pub struct ControlFn<F>(pub F);

impl<E: std::error::Error + Send + Sync + 'static, F: FnMut(&Measurement, &mut [f64]) -> Result<(), E>> Control for ControlFn<F> {
    type Error = E;
    fn control(&mut self, measurement: &Measurement, tau: &mut [f64]) -> Result<(), E> {
        (self.0)(measurement, tau)
    }
}

/// How a run ended.
#[derive(Clone, Debug)]
pub enum RunEnd {
    /// The whole duration was simulated without a fall.
    Completed,
    /// The robot fell; the run stopped there.
    Fell(Fall),
    /// The physics diverged or MuJoCo failed.
    SimulationFailed(Arc<SimError>),
    /// The controller returned an error.
    ControllerFailed(Arc<dyn std::error::Error + Send + Sync>),
    /// The controller wrote a NaN or an infinity into the torque of
    /// `actuator` at `time` (s).
    NonFiniteTorque { time: f64, actuator: usize },
}

impl std::fmt::Display for RunEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunEnd::Completed => write!(f, "completed"),
            RunEnd::Fell(fall) => write!(f, "{fall}"),
            RunEnd::SimulationFailed(e) => write!(f, "simulation failed: {e}"),
            RunEnd::ControllerFailed(e) => write!(f, "controller failed: {e}"),
            RunEnd::NonFiniteTorque { time, actuator } => write!(f, "non-finite torque on actuator {actuator} at t = {time:.4} s"),
        }
    }
}

/// Summary of a run.
#[derive(Clone, Debug)]
pub struct RunReport {
    pub end: RunEnd,
    /// Simulated time at the end, s.
    pub time: f64,
    /// Physics steps taken.
    pub steps: u64,
}

impl RunReport {
    /// The fall, if the robot fell.
    pub fn fall(&self) -> Option<&Fall> {
        match &self.end {
            RunEnd::Fell(fall) => Some(fall),
            _ => None,
        }
    }
}

/// The plant: a MuJoCo data of the robot's model, stepped with a controller.
pub struct Simulation {
    robot: Arc<Robot>,
    data: Data,
    fall: FallDetector,
    tau: Vec<f64>,
}

impl Simulation {
    /// A simulation at the robot's nominal keyframe.
    pub fn new(robot: &Arc<Robot>) -> Result<Simulation, SimError> {
        let mut data = Data::new(&robot.model)?;
        data.reset_to_keyframe(robot.nominal_key)?;
        data.forward()?;
        let tau = vec![0.0; robot.model.nu()];
        Ok(Simulation { robot: Arc::clone(robot), data, fall: FallDetector::new(robot, FallSettings::default()), tau })
    }

    /// Replaces the fall detector's thresholds.
    pub fn set_fall_settings(&mut self, settings: FallSettings) {
        self.fall = FallDetector::new(&self.robot, settings);
    }

    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// The plant's data (for logging, rendering and tests; not for control).
    pub fn data(&self) -> &Data {
        &self.data
    }

    pub fn data_mut(&mut self) -> &mut Data {
        &mut self.data
    }

    /// The state a controller measures now.
    pub fn measurement(&self) -> Measurement<'_> {
        Measurement::of(&self.data)
    }

    /// One tick: positions and sensors, the controller, then actuation and
    /// integration. Returns a fall seen at the start of the tick.
    pub fn tick<C: Control>(&mut self, controller: &mut C) -> Result<Option<Fall>, RunEnd> {
        let simulation_failed = |e| RunEnd::SimulationFailed(Arc::new(e));
        self.data.step1().map_err(simulation_failed)?;
        if let Some(fall) = self.fall.check(&self.data) {
            return Ok(Some(fall));
        }
        let measurement = Measurement::of(&self.data);
        controller.control(&measurement, &mut self.tau).map_err(|e| RunEnd::ControllerFailed(Arc::new(e)))?;
        if let Some(actuator) = self.tau.iter().position(|t| !t.is_finite()) {
            return Err(RunEnd::NonFiniteTorque { time: self.data.time(), actuator });
        }
        self.data.ctrl_mut().copy_from_slice(&self.tau);
        self.data.step2().map_err(simulation_failed)?;
        Ok(None)
    }

    /// Runs for `duration` seconds of simulated time, or until a fall.
    pub fn run<C: Control>(&mut self, duration: f64, controller: &mut C) -> RunReport {
        self.run_observed(duration, controller, |_| {})
    }

    /// As [`Simulation::run`], calling `observe` with the plant's data after every tick.
    pub fn run_observed<C: Control>(&mut self, duration: f64, controller: &mut C, mut observe: impl FnMut(&Data)) -> RunReport {
        let dt = self.robot.model.timestep();
        let steps_wanted = (duration / dt).round() as u64;
        let mut steps = 0;
        let end = loop {
            if steps == steps_wanted {
                break RunEnd::Completed;
            }
            match self.tick(controller) {
                Ok(None) => {}
                Ok(Some(fall)) => break RunEnd::Fell(fall),
                Err(end) => break end,
            }
            steps += 1;
            observe(&self.data);
        };
        RunReport { end, time: self.data.time(), steps }
    }
}
