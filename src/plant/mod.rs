//! The plant: a headless MuJoCo simulation of the robot with a controller
//! in the loop, the fall detector that judges it, and the ways the plant
//! may differ from the controller's model (another MJCF, measurement noise,
//! latency).

mod fall;
mod measurement;
mod variant;

use std::sync::Arc;

pub use fall::{Fall, FallCause, FallDetector, FallSettings};
pub use measurement::{MeasurementChannel, MeasurementNoise, Random};
pub use variant::{PlantError, PlantVariant};

use crate::controller::{Controller, ControllerError, Measurement};
use crate::robot::Robot;
use crate::sim::{Data, SimError};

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
    /// Noise and latency between the plant and the controller, if any.
    channel: Option<MeasurementChannel>,
}

impl Simulation {
    /// A simulation at the robot's nominal keyframe.
    pub fn new(robot: &Arc<Robot>) -> Result<Simulation, SimError> {
        let mut data = Data::new(&robot.model)?;
        data.reset_to_keyframe(robot.nominal_key)?;
        data.forward()?;
        let tau = vec![0.0; robot.model.nu()];
        Ok(Simulation { robot: Arc::clone(robot), data, fall: FallDetector::new(robot, FallSettings::default()), tau, channel: None })
    }

    /// A simulation of `variant`'s plant for a controller of `robot`: the
    /// variant's MJCF (or `robot`'s own), its noise and latency between the
    /// plant and [`Simulation::tick`]'s controller.
    pub fn with_variant(robot: &Arc<Robot>, variant: &PlantVariant) -> Result<Simulation, PlantError> {
        let plant = variant.plant_robot(robot)?;
        let mut simulation = Simulation::new(&plant)?;
        if !variant.noise.is_zero() || variant.delay_ticks > 0 {
            let channel = MeasurementChannel::new(&plant, &simulation.data, variant.noise, variant.delay_ticks, variant.seed);
            simulation.channel = Some(channel);
        }
        Ok(simulation)
    }

    /// Replaces the fall detector's thresholds.
    pub fn set_fall_settings(&mut self, settings: FallSettings) {
        self.fall = FallDetector::new(&self.robot, settings);
    }

    /// The robot the plant simulates (its model may differ from the
    /// controller's, see [`Simulation::with_variant`]).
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

    /// The plant's exact state now, as a controller would measure it
    /// (for building a controller at the start).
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
        let measurement = match self.channel.as_mut() {
            Some(channel) => {
                channel.record(&self.data);
                channel.measurement()
            }
            None => Measurement::of(&self.data),
        };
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
