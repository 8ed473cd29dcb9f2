//! The controller behind the C ABI, in safe Rust: how a host's calls map
//! to [`Controller`] calls. A tick at the time of the last one repeats its
//! torques; an earlier time restarts the controller from the host's state;
//! hand targets outlive restarts; every call leaves a code and, when it is
//! not 0, a message in a buffer sized once.

use std::ffi::c_int;
use std::fmt::{self, Write as _};
use std::path::Path;
use std::sync::Arc;

use nalgebra::Vector3;

use super::codes::*;
use crate::controller::{Controller, ControllerError, ControllerSettings, Measurement, TickOutcome};
use crate::robot::{Robot, RobotDescription};
use crate::sim::{Data, Model};
use crate::stacks::{self, Hands, StackTuning};
use crate::stepping::StepPhase;

/// Bytes of the last call's message, NUL included.
pub(crate) const MESSAGE_CAPACITY: usize = 1024;

/// A NUL-terminated message in a buffer allocated once; longer messages are
/// cut at a character boundary.
pub(crate) struct Message {
    bytes: Vec<u8>,
}

impl Message {
    fn new() -> Message {
        let mut bytes = Vec::with_capacity(MESSAGE_CAPACITY);
        bytes.push(0);
        Message { bytes }
    }

    fn clear(&mut self) {
        self.bytes.clear();
        self.bytes.push(0);
    }

    fn set(&mut self, args: fmt::Arguments) {
        self.bytes.clear();
        let _ = self.write_fmt(args);
        self.bytes.push(0);
    }

    pub(crate) fn as_c_ptr(&self) -> *const std::ffi::c_char {
        self.bytes.as_ptr().cast()
    }
}

impl fmt::Write for Message {
    fn write_str(&mut self, text: &str) -> fmt::Result {
        let room = MESSAGE_CAPACITY - 1 - self.bytes.len();
        let mut end = text.len().min(room);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        // Interior NULs would cut the C string short; they become spaces.
        self.bytes.extend(text[..end].bytes().map(|b| if b == 0 { b' ' } else { b }));
        Ok(())
    }
}

/// What a failed set-up or call reports: a code below 0 and a message.
#[derive(Debug)]
pub(crate) struct CallError {
    pub code: c_int,
    pub message: String,
}

impl CallError {
    pub(crate) fn new(code: c_int, message: impl Into<String>) -> CallError {
        CallError { code, message: message.into() }
    }
}

/// Where the robot's model comes from.
pub(crate) enum ModelSource {
    /// A copy of the host's compiled model.
    Host(Model),
    /// The MJCF the robot description names.
    DescriptionFile,
}

/// The state of a controller owned by a C host.
pub(crate) struct HostController {
    controller: Controller,
    robot: Arc<Robot>,
    /// Address of the host `mjModel` last found to agree with the robot's model.
    checked_model: usize,
    started: bool,
    last_time: f64,
    last_code: c_int,
    /// The torques of the last tick (nu, N·m, actuator order).
    tau: Vec<f64>,
    /// The host's hand targets by hand index, world, m: kept across restarts.
    targets: Vec<Option<Vector3<f64>>>,
    message: Message,
    ticks: u64,
    steps: u64,
    was_lifting: bool,
    /// Test hook: the next compute panics.
    pub(crate) panic_on_next_compute: bool,
}

fn describe(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        let cause_text = cause.to_string();
        if !text.contains(&cause_text) {
            text.push_str(": ");
            text.push_str(&cause_text);
        }
        source = cause.source();
    }
    text
}

impl HostController {
    /// A controller for the robot of `description_file` on `model`, with the
    /// stack of `stack_file` (`None`: the built-in balance stack), built at
    /// the robot's nominal keyframe; the first tick restarts it from the
    /// host's state.
    pub(crate) fn new(model: ModelSource, description_file: &Path, stack_file: Option<&Path>) -> Result<HostController, CallError> {
        let description = RobotDescription::from_file(description_file).map_err(|e| CallError::new(STEPSTACK_ERROR_ROBOT, describe(&e)))?;
        let model = match model {
            ModelSource::Host(model) => model,
            ModelSource::DescriptionFile => {
                Model::from_xml_file(description.mjcf_path()).map_err(|e| CallError::new(STEPSTACK_ERROR_ROBOT, describe(&e)))?
            }
        };
        let robot = Robot::new(description, Arc::new(model)).map_err(|e| {
            CallError::new(STEPSTACK_ERROR_ROBOT, format!("the model does not fit the robot description {}: {}", description_file.display(), describe(&e)))
        })?;
        let robot = Arc::new(robot);
        let settings = match stack_file {
            Some(path) => ControllerSettings::from_file(path).map_err(|e| CallError::new(STEPSTACK_ERROR_STACK, describe(&e)))?,
            None => stacks::balance(&robot, true, Hands::Idle, &StackTuning::default()),
        };
        let state_error = |e: &dyn std::error::Error| CallError::new(STEPSTACK_ERROR_STATE, format!("the nominal keyframe cannot be used: {}", describe(e)));
        let mut data = Data::new(&robot.model).map_err(|e| state_error(&e))?;
        data.reset_to_keyframe(robot.nominal_key).map_err(|e| state_error(&e))?;
        data.forward().map_err(|e| state_error(&e))?;
        let controller = Controller::new(&robot, settings, &Measurement::of(&data)).map_err(|e| {
            let code = if matches!(e, ControllerError::Settings(_) | ControllerError::Task { .. }) { STEPSTACK_ERROR_STACK } else { STEPSTACK_ERROR_ROBOT };
            CallError::new(code, describe(&e))
        })?;
        Ok(HostController {
            tau: vec![0.0; robot.model.nu()],
            targets: vec![None; robot.hands.len()],
            controller,
            robot,
            checked_model: 0,
            started: false,
            last_time: f64::NEG_INFINITY,
            last_code: STEPSTACK_OK,
            message: Message::new(),
            ticks: 0,
            steps: 0,
            was_lifting: false,
            panic_on_next_compute: false,
        })
    }

    pub(crate) fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    pub(crate) fn controller(&self) -> &Controller {
        &self.controller
    }

    pub(crate) fn message(&self) -> &Message {
        &self.message
    }

    pub(crate) fn tau(&self) -> &[f64] {
        &self.tau
    }

    pub(crate) fn last_code(&self) -> c_int {
        self.last_code
    }

    pub(crate) fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Lift-offs since the controller (re)started.
    pub(crate) fn steps(&self) -> u64 {
        self.steps
    }

    pub(crate) fn last_time(&self) -> f64 {
        self.last_time
    }

    /// Records a call's outcome: the code, and the message when it is not 0.
    pub(crate) fn finish(&mut self, result: Result<c_int, CallError>) -> c_int {
        match result {
            Ok(code) => {
                if code == STEPSTACK_OK {
                    self.message.clear();
                }
                code
            }
            Err(error) => {
                self.message.set(format_args!("{}", error.message));
                error.code
            }
        }
    }

    /// Whether the host's model at `address` was already found to agree.
    pub(crate) fn model_checked(&self, address: usize) -> bool {
        address != 0 && address == self.checked_model
    }

    /// Remembers that the host's model at `address` is the one the robot's
    /// model was copied from.
    pub(crate) fn mark_model_checked(&mut self, address: usize) {
        self.checked_model = address;
    }

    /// Compares a copy of a host's model with the robot's; on agreement
    /// remembers its address so that later ticks only compare sizes.
    pub(crate) fn check_model(&mut self, address: usize, copy: &Model) -> Result<(), CallError> {
        if let Some(difference) = self.robot.model.first_difference(copy) {
            return Err(CallError::new(STEPSTACK_ERROR_MODEL, format!("the host's model is not the controller's: {difference}")));
        }
        self.checked_model = address;
        Ok(())
    }

    /// Compares the host's sizes with the robot model's, for every tick.
    pub(crate) fn check_sizes(&self, nq: usize, nv: usize, nu: usize, nsensordata: usize) -> Result<(), CallError> {
        let model = &self.robot.model;
        for (what, host, ours) in
            [("nq", nq, model.nq()), ("nv", nv, model.nv()), ("nu", nu, model.nu()), ("nsensordata", nsensordata, model.nsensordata())]
        {
            if host != ours {
                return Err(CallError::new(STEPSTACK_ERROR_MODEL, format!("the host's model has {what} = {host}, the controller's {ours}")));
            }
        }
        Ok(())
    }

    /// One tick from the measured state; the torques are then in [`Self::tau`].
    /// Returns the code of the tick (≥ 0) or an error.
    pub(crate) fn compute(&mut self, measurement: &Measurement) -> Result<c_int, CallError> {
        if self.panic_on_next_compute {
            self.panic_on_next_compute = false;
            panic!("stepstack test hook: a panic inside stepstack_compute");
        }
        if self.started && measurement.time == self.last_time {
            return Ok(self.last_code);
        }
        if !self.started || measurement.time < self.last_time || measurement.time.is_nan() {
            self.restart(measurement)?;
        }
        let outcome = self.controller.tick(measurement, &mut self.tau).map_err(|e| CallError::new(STEPSTACK_ERROR_ARGUMENT, describe(&e)))?;
        self.ticks += 1;
        self.last_time = measurement.time;
        self.count_steps();
        let code = code_of(outcome);
        self.last_code = code;
        match outcome {
            TickOutcome::Solved => {}
            TickOutcome::NonFiniteState => {
                let (what, index) = first_non_finite(measurement);
                self.message.set(format_args!("{what}[{index}] is not finite: the fallback torque (the last torques, damped) was written"));
            }
            other => self.message.set(format_args!("{}", outcome_message(other))),
        }
        Ok(code)
    }

    /// Starts the controller again from the host's state, keeping the
    /// host's hand targets.
    fn restart(&mut self, measurement: &Measurement) -> Result<(), CallError> {
        if !measurement.time.is_finite() {
            return Err(CallError::new(STEPSTACK_ERROR_STATE, format!("the time {} is not finite", measurement.time)));
        }
        self.controller.restart(measurement).map_err(|e| {
            let (what, index) = first_non_finite(measurement);
            let place = if index == usize::MAX { String::new() } else { format!(" ({what}[{index}] is not finite)") };
            CallError::new(STEPSTACK_ERROR_STATE, format!("the controller cannot start from the host's state{place}: {}", describe(&e)))
        })?;
        for (hand, target) in self.robot.hands.iter().zip(&self.targets) {
            if let Some(target) = target {
                self.controller.set_hand_target(&hand.name, Some(*target)).map_err(|e| CallError::new(STEPSTACK_ERROR_ARGUMENT, describe(&e)))?;
            }
        }
        self.started = true;
        self.steps = 0;
        self.was_lifting = false;
        Ok(())
    }

    fn count_steps(&mut self) {
        let lifting = matches!(self.controller.balance().phase, StepPhase::Lifting { .. });
        if lifting && !self.was_lifting {
            self.steps += 1;
        }
        self.was_lifting = lifting;
    }

    /// Sends a hand to a world point (m), or idles it (`None`).
    pub(crate) fn set_hand_target(&mut self, hand: &str, target: Option<Vector3<f64>>) -> Result<c_int, CallError> {
        self.controller.set_hand_target(hand, target).map_err(|e| CallError::new(STEPSTACK_ERROR_ARGUMENT, describe(&e)))?;
        if let Some((index, _)) = self.robot.hand(hand) {
            self.targets[index] = target;
        }
        Ok(STEPSTACK_OK)
    }
}

/// The C code of a tick's outcome.
pub(crate) fn code_of(outcome: TickOutcome) -> c_int {
    match outcome {
        TickOutcome::Solved => STEPSTACK_OK,
        TickOutcome::Inaccurate => STEPSTACK_INACCURATE,
        TickOutcome::Degraded { .. } => STEPSTACK_DEGRADED,
        TickOutcome::HardRelaxed { .. } => STEPSTACK_HARD_RELAXED,
        TickOutcome::Fallback(_) => STEPSTACK_FALLBACK,
        TickOutcome::NonFiniteState => STEPSTACK_NON_FINITE_STATE,
    }
}

fn outcome_message(outcome: TickOutcome) -> impl fmt::Display {
    struct Text(TickOutcome);
    impl fmt::Display for Text {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            match self.0 {
                TickOutcome::Solved => write!(f, "solved"),
                TickOutcome::Inaccurate => write!(f, "solved, a level only inaccurately"),
                TickOutcome::Degraded { level } => write!(f, "HQP level {level} failed numerically and was skipped; the hard level holds"),
                TickOutcome::HardRelaxed { slack } => write!(f, "the hard level was relaxed by a least-squares slack of {slack:.3e}"),
                TickOutcome::Fallback(status) => write!(f, "no solution ({status:?}): the fallback torque (the last torques, damped) was written"),
                TickOutcome::NonFiniteState => write!(f, "the state is not finite: the fallback torque was written"),
            }
        }
    }
    Text(outcome)
}

/// The first NaN or infinity of a measurement: (array, index), or
/// ("", usize::MAX) when there is none.
fn first_non_finite(measurement: &Measurement) -> (&'static str, usize) {
    for (what, values) in [("qpos", measurement.qpos), ("qvel", measurement.qvel), ("sensordata", measurement.sensordata)] {
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return (what, index);
        }
    }
    ("", usize::MAX)
}
