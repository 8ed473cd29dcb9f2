//! Tasks as data: [`TaskSettings`] names a task kind and its gains, as a
//! stack file or code writes it; [`TaskSettings::validate`] checks it
//! against the robot, and [`build_task`] makes the task.

use nalgebra::Vector3;
use serde::Deserialize;

use super::{
    AxisMask, CapturePointTask, ComPolygonTask, ComTask, FramePart, FrameTask, Gains, MinimumJerkLine, PolygonChoice,
    PostureTask, Reference3, SwingFootTask, Task, Trajectory3, DEFAULT_APPROACH_GAIN,
};
use crate::robot::{Robot, RobotData};

/// One task of a level, by kind. Gains: `kp` in 1/s², `kv` in 1/s (default
/// 2√kp, critically damped).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum TaskSettings {
    /// The capture point inside a polygon (inequality, one row per edge).
    /// `approach_gain` (dimensionless, default
    /// [`crate::tasks::DEFAULT_APPROACH_GAIN`]) bounds how fast ξ may close
    /// on an edge, in units of ω; `inf` gives the paper's row exactly.
    CapturePoint { polygon: PolygonChoice, approach_gain: Option<f64> },
    /// The CoM inside a polygon (inequality with a braking wall).
    ComPolygon { polygon: PolygonChoice, kp: f64, kv: Option<f64> },
    /// The CoM held at its initial position (plus `offset`, m) on `axes` ("xy", "xyz", ...).
    Com { axes: String, kp: f64, kv: Option<f64>, offset: Option<[f64; 3]> },
    /// A hand's reaching point (see [`HandTaskSettings`]).
    Hand(HandTaskSettings),
    /// The CoM brought to rest on `axes` (default "xy"): r̈* = −k_v ṙ, no
    /// position goal, so balance tasks decide where it may be.
    ComDamping { kv: f64, axes: Option<String> },
    /// The trunk kept at its initial orientation about the world `axes`
    /// (default "xyz"; "xy" leaves the yaw free).
    Trunk { kp: f64, kv: Option<f64>, axes: Option<String> },
    /// The swing sole driven to the stepping target, kept flat. Position
    /// errors longer than `max_error` (m, default unbounded) are shortened
    /// to it, so a far target asks for at most kp·max_error.
    SwingFoot { kp: f64, kv: Option<f64>, max_error: Option<f64> },
    /// Joints toward the nominal posture (all, or the named `joints`).
    Posture { kp: f64, kv: Option<f64>, joints: Option<Vec<String>> },
}


/// A hand's reaching point driven to `target` (world, m) or by `offset` (m)
/// from where it starts: along a minimum-jerk line over `duration` s from
/// `start` s, or, without `duration`, by the PD law straight to the target
/// (with `max_error` bounding the pull of a far target). With neither
/// `target` nor `offset` it holds where it starts. An `idle` hand task has
/// no rows until it is given a target
/// ([`crate::Controller::set_hand_target`]).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandTaskSettings {
    /// Role name of the hand in the robot description.
    pub hand: String,
    pub kp: f64,
    pub kv: Option<f64>,
    pub target: Option<[f64; 3]>,
    pub offset: Option<[f64; 3]>,
    #[serde(default)]
    pub start: f64,
    pub duration: Option<f64>,
    /// Position errors longer than this are shortened to it, m.
    pub max_error: Option<f64>,
    #[serde(default)]
    pub idle: bool,
}

impl HandTaskSettings {
    /// A hand held by the PD law at `target`, or where it starts (`None`).
    pub fn toward(hand: impl Into<String>, kp: f64, target: Option<[f64; 3]>) -> HandTaskSettings {
        HandTaskSettings { hand: hand.into(), kp, kv: None, target, offset: None, start: 0.0, duration: None, max_error: None, idle: false }
    }
}
/// Why a task's settings were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TaskSettingsError {
    /// A gain, length or duration outside its range.
    #[error("{name} must be {requirement}, got {value}")]
    OutOfRange { name: &'static str, value: f64, requirement: &'static str },
    /// A hand task for a hand the robot description does not have.
    #[error("the robot has no hand {hand:?} (it has: {})", known.join(", "))]
    UnknownHand { hand: String, known: Vec<String> },
    /// A posture task for a joint that is not one of the robot's actuated joints.
    #[error("the robot has no actuated joint {joint:?}")]
    UnknownJoint { joint: String },
    /// An axis selection that is not made of x, y and z.
    #[error(transparent)]
    Axes(#[from] AxesError),
    #[error("a hand task takes `target` or `offset`, not both")]
    TargetAndOffset,
    #[error("hand target/offset must be finite")]
    NonFiniteTarget,
}

/// An axis selection such as "xy" that is not one.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum AxesError {
    #[error("axes must be letters from \"xyz\", got {0:?}")]
    UnknownAxis(String),
    #[error("axes must name at least one of x, y, z")]
    Empty,
}

/// Parses an axis selection such as "xy" or "xyz".
pub fn parse_axes(text: &str) -> Result<AxisMask, AxesError> {
    let mut mask = [false; 3];
    for c in text.chars() {
        let axis = match c {
            'x' => 0,
            'y' => 1,
            'z' => 2,
            _ => return Err(AxesError::UnknownAxis(text.to_string())),
        };
        mask[axis] = true;
    }
    if mask == [false; 3] {
        return Err(AxesError::Empty);
    }
    Ok(mask)
}

fn out_of_range(name: &'static str, value: f64, requirement: &'static str) -> TaskSettingsError {
    TaskSettingsError::OutOfRange { name, value, requirement }
}

/// A gain or length that must be finite and positive (or non-negative).
fn check(name: &'static str, value: f64, positive: bool) -> Result<(), TaskSettingsError> {
    let ok = value.is_finite() && if positive { value > 0.0 } else { value >= 0.0 };
    match (ok, positive) {
        (true, _) => Ok(()),
        (false, true) => Err(out_of_range(name, value, "positive")),
        (false, false) => Err(out_of_range(name, value, "non-negative")),
    }
}

fn check_optional(name: &'static str, value: Option<f64>, positive: bool) -> Result<(), TaskSettingsError> {
    value.map_or(Ok(()), |v| check(name, v, positive))
}

impl TaskSettings {
    /// Checks every value, and every hand and joint name against the robot.
    pub fn validate(&self, robot: &Robot) -> Result<(), TaskSettingsError> {
        match self {
            TaskSettings::CapturePoint { approach_gain, .. } => {
                if let Some(gain) = approach_gain.filter(|g| g.is_nan() || *g <= 0.0) {
                    return Err(out_of_range("approach_gain", gain, "> 0 (inf for the paper's row)"));
                }
            }
            TaskSettings::ComPolygon { kp, kv, .. } | TaskSettings::Trunk { kp, kv, axes: None } => {
                check("kp", *kp, true)?;
                check_optional("kv", *kv, false)?;
            }
            TaskSettings::Trunk { kp, kv, axes: Some(axes) } | TaskSettings::Com { axes, kp, kv, .. } => {
                check("kp", *kp, true)?;
                check_optional("kv", *kv, false)?;
                parse_axes(axes)?;
            }
            TaskSettings::SwingFoot { kp, kv, max_error } => {
                check("kp", *kp, true)?;
                check_optional("max_error", *max_error, true)?;
                check_optional("kv", *kv, false)?;
            }
            TaskSettings::ComDamping { kv, axes } => {
                check("kv", *kv, true)?;
                axes.as_deref().map(parse_axes).transpose()?;
            }
            TaskSettings::Hand(hand) => hand.validate(robot)?,
            TaskSettings::Posture { kp, kv, joints } => {
                check("kp", *kp, true)?;
                check_optional("kv", *kv, false)?;
                if let Some(joint) = joints.iter().flatten().find(|name| robot.joint_index(name).is_none()) {
                    return Err(TaskSettingsError::UnknownJoint { joint: joint.clone() });
                }
            }
        }
        Ok(())
    }
}

impl HandTaskSettings {
    fn validate(&self, robot: &Robot) -> Result<(), TaskSettingsError> {
        check("kp", self.kp, true)?;
        check_optional("max_error", self.max_error, true)?;
        check_optional("kv", self.kv, false)?;
        check_optional("duration", self.duration, true)?;
        hand_index(robot, &self.hand)?;
        if self.target.is_some() && self.offset.is_some() {
            return Err(TaskSettingsError::TargetAndOffset);
        }
        if self.target.iter().chain(self.offset.iter()).flatten().any(|v| !v.is_finite()) {
            return Err(TaskSettingsError::NonFiniteTarget);
        }
        Ok(())
    }
}

fn hand_index(robot: &Robot, hand: &str) -> Result<usize, TaskSettingsError> {
    match robot.hand(hand) {
        Some((index, _)) => Ok(index),
        None => Err(TaskSettingsError::UnknownHand { hand: hand.to_string(), known: robot.hands.iter().map(|h| h.name.clone()).collect() }),
    }
}

/// Gains from settings: k_v defaults to 2√k_p.
pub fn gains(kp: f64, kv: Option<f64>) -> Gains {
    match kv {
        Some(kv) => Gains { kp, kv },
        None => Gains::critical(kp),
    }
}

/// A task made from its settings.
pub struct BuiltTask {
    pub task: Box<dyn Task>,
    /// The hand (index into `Robot::hands`) of a hand task.
    pub hand: Option<usize>,
}

/// Makes the task `settings` describes (which [`TaskSettings::validate`]
/// accepted). Tasks that hold something "where it starts" (the CoM, a hand,
/// the trunk's orientation) read it from `model`, the model quantities at the
/// initial state.
pub fn build_task(settings: &TaskSettings, robot: &Robot, model: &RobotData) -> Result<BuiltTask, TaskSettingsError> {
    let plain = |task: Box<dyn Task>| Ok(BuiltTask { task, hand: None });
    match settings {
        TaskSettings::CapturePoint { polygon, approach_gain } => {
            plain(Box::new(CapturePointTask::new(*polygon).with_approach_gain(approach_gain.unwrap_or(DEFAULT_APPROACH_GAIN))))
        }
        TaskSettings::ComPolygon { polygon, kp, kv } => plain(Box::new(ComPolygonTask::new(*polygon, gains(*kp, *kv)))),
        TaskSettings::Com { axes, kp, kv, offset } => {
            let start = model.com + Vector3::from(offset.unwrap_or([0.0; 3]));
            plain(Box::new(ComTask::new(parse_axes(axes)?, gains(*kp, *kv), Box::new(Reference3::fixed(start)))))
        }
        TaskSettings::Hand(hand) => build_hand_task(hand, robot, model),
        TaskSettings::ComDamping { kv, axes } => {
            let mask = parse_axes(axes.as_deref().unwrap_or("xy"))?;
            plain(Box::new(ComTask::new(mask, Gains { kp: 0.0, kv: *kv }, Box::new(Reference3::fixed(model.com)))))
        }
        TaskSettings::Trunk { kp, kv, axes } => {
            let mask = parse_axes(axes.as_deref().unwrap_or("xyz"))?;
            let frame = &model.frames[model.trunk_frame()];
            let reference = Box::new(Reference3::fixed(frame.position));
            plain(Box::new(
                FrameTask::new("trunk", model.trunk_frame(), FramePart::Orientation, gains(*kp, *kv), reference)
                    .with_orientation_reference(frame.rotation)
                    .with_orientation_mask(mask),
            ))
        }
        TaskSettings::SwingFoot { kp, kv, max_error } => {
            plain(Box::new(SwingFootTask::new(model, gains(*kp, *kv), max_error.unwrap_or(f64::INFINITY))))
        }
        TaskSettings::Posture { kp, kv, joints: None } => plain(Box::new(PostureTask::nominal(robot, gains(*kp, *kv)))),
        TaskSettings::Posture { kp, kv, joints: Some(names) } => {
            let indices = names
                .iter()
                .map(|name| robot.joint_index(name).ok_or_else(|| TaskSettingsError::UnknownJoint { joint: name.clone() }))
                .collect::<Result<Vec<_>, _>>()?;
            plain(Box::new(PostureTask::subset(robot, &indices, gains(*kp, *kv))))
        }
    }
}

fn build_hand_task(settings: &HandTaskSettings, robot: &Robot, model: &RobotData) -> Result<BuiltTask, TaskSettingsError> {
    let index = hand_index(robot, &settings.hand)?;
    let frame = model.hand_frame(index);
    let from = model.frames[frame].position;
    let to = match (settings.target, settings.offset) {
        (Some(target), _) => Vector3::from(target),
        (None, Some(offset)) => from + Vector3::from(offset),
        (None, None) => from,
    };
    let reference: Box<dyn Trajectory3> = match settings.duration {
        Some(duration) => Box::new(MinimumJerkLine { from, to, start: settings.start, duration }),
        None => Box::new(Reference3::fixed(to)),
    };
    let gains = gains(settings.kp, settings.kv);
    let mut task = FrameTask::new(format!("hand-{}", settings.hand), frame, FramePart::Position, gains, reference)
        .with_position_error_limit(settings.max_error.unwrap_or(f64::INFINITY));
    task.set_enabled(!settings.idle);
    Ok(BuiltTask { task: Box::new(task), hand: Some(index) })
}
