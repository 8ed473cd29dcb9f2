//! Why a controller could not be built or a call was refused.

use super::SettingsError;
use crate::balance::BalanceError;
use crate::hqp::HqpError;
use crate::robot::RobotError;
use crate::sim::SimError;
use crate::tasks::TaskSettingsError;

/// Why a controller could not be built, or a call was refused. A numerical
/// outcome of a tick (an infeasible hard level, a NaN in the state) is not an
/// error: it is a [`super::TickOutcome`].
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    #[error(transparent)]
    Settings(#[from] SettingsError),
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// A task could not be made from its settings.
    #[error("task level {level}, task {task}: {source}")]
    Task { level: usize, task: usize, source: TaskSettingsError },
    /// The HQP refused its levels (a setting out of range, an empty problem).
    #[error("cannot build the HQP: {0}")]
    Hqp(#[from] HqpError),
    /// The initial state gave no model quantities (a NaN, a bad quaternion).
    #[error("the initial state cannot be used: {0}")]
    InitialState(#[source] SimError),
    /// The soles at the initial state span no support polygon.
    #[error("the soles at the initial state span no support polygon: {0}")]
    Soles(#[source] BalanceError),
    /// A measurement or torque buffer of the wrong size.
    #[error("measurement has {got} {what}, the robot needs {expected}")]
    BadMeasurement { what: &'static str, expected: usize, got: usize },
    /// A hand role name the robot description does not have.
    #[error("the robot has no hand {hand:?} (it has: {})", known.join(", "))]
    UnknownHand { hand: String, known: Vec<String> },
    /// The stack has no task for this hand, so it cannot be given a target.
    #[error("the stack has no task for hand {hand:?}")]
    NoHandTask { hand: String },
    /// A target with a NaN or an infinity.
    #[error("the target {target:?} is not finite")]
    NonFiniteTarget { target: [f64; 3] },
}
