//! Ready-made stacks: the four ways of the paper's Section V to treat
//! balance while a hand reaches, and the standing stack.

use nalgebra::Vector3;
use serde::Deserialize;

use crate::controller::{ControllerSettings, LevelSettings};
use crate::robot::Robot;
use crate::stepping::{RecenterSettings, SteppingSettings};
use crate::tasks::{HandTaskSettings, PolygonChoice, TaskSettings};

/// The standing stack (`examples/stacks/standing.toml`): the CoM held where
/// it starts, the trunk upright, the joints toward the nominal posture.
pub fn standing() -> ControllerSettings {
    let levels = vec![
        LevelSettings::of(TaskSettings::Com { axes: "xyz".into(), kp: 100.0, kv: None, offset: None }),
        LevelSettings::of(TaskSettings::Trunk { kp: 100.0, kv: None, axes: None }),
        LevelSettings::of(TaskSettings::Posture { kp: 50.0, kv: None, joints: None }),
    ];
    ControllerSettings::with_levels(levels)
}

/// How balance is treated while the hand reaches.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// No CoM or CP control (the paper's Fig. 5: the robot falls).
    None,
    /// The CoM kept inside the real support polygon.
    Com,
    /// The CP kept inside the real support polygon, no step.
    Cp,
    /// The CP kept inside the extended polygon, stepping toward it when it
    /// leaves the support polygon (the paper's method).
    CpStep,
}

impl Mode {
    pub const ALL: [Mode; 4] = [Mode::None, Mode::Com, Mode::Cp, Mode::CpStep];

    pub fn name(self) -> &'static str {
        match self {
            Mode::None => "none",
            Mode::Com => "com",
            Mode::Cp => "cp",
            Mode::CpStep => "cp-step",
        }
    }

    pub fn parse(text: &str) -> Option<Mode> {
        Mode::ALL.into_iter().find(|m| m.name() == text)
    }

    /// The polygon the mode's capture-point task is given, if it has one.
    pub fn capture_point_polygon(self) -> Option<PolygonChoice> {
        match self {
            Mode::None | Mode::Com => None,
            Mode::Cp => Some(PolygonChoice::Support),
            Mode::CpStep => Some(PolygonChoice::Extended),
        }
    }
}

/// Gains and limits of the reach stacks.
#[derive(Clone, Debug, PartialEq)]
pub struct StackTuning {
    /// Height of the swing foot's intermediate target, m.
    pub step_height: f64,
    /// Stiffness of the hand task, 1/s².
    pub hand_kp: f64,
    /// Stiffness of the posture task, 1/s².
    pub posture_kp: f64,
    /// Stiffness of the trunk-upright task, 1/s².
    pub trunk_kp: f64,
    /// The hand task's position error saturation, m.
    pub hand_max_error: f64,
    /// Stiffness of the CoM-in-polygon wall (mode `com`), 1/s².
    pub com_polygon_kp: f64,
    /// Damping of the CoM-at-rest task below the hand, 1/s (0: no such task).
    pub com_damping: f64,
    /// Stiffness of the swing-foot task, 1/s².
    pub swing_kp: f64,
    /// The swing foot's position error is shortened to this, m: a foot far
    /// from its target asks for at most `swing_kp`·`swing_max_error`
    /// (100 m/s² by default) instead of an acceleration whose reaction
    /// throws the trunk about.
    pub swing_max_error: f64,
    /// In the [`balance`] stacks with stepping, return to the nominal
    /// stance once at rest after a push (see
    /// [`crate::stepping::RecenterSettings`]). The reach stacks never do: their
    /// step is part of the reach.
    pub recenter: bool,
}

impl Default for StackTuning {
    fn default() -> Self {
        StackTuning {
            step_height: 0.02,
            hand_kp: 100.0,
            posture_kp: 20.0,
            trunk_kp: 100.0,
            hand_max_error: 0.3,
            com_polygon_kp: 10.0,
            com_damping: 5.0,
            swing_kp: 1000.0,
            swing_max_error: 0.1,
            recenter: false,
        }
    }
}

impl StackTuning {
    /// The tuning of the [`balance`] stacks for push recovery: the reach's,
    /// with the swing foot's error bounded at 0.2 m instead of 0.1 and the
    /// return to the nominal stance on. The swing-foot task's PD has a top
    /// speed of kp·max_error/kv (1.6 m/s at 0.1 m): a step across 0.4 to
    /// 0.6 m then takes 0.3 to 0.4 s, while ξ runs ahead of a push faster
    /// than that. At 0.2 m the top speed is 3.2 m/s.
    pub fn for_balance() -> StackTuning {
        StackTuning { swing_max_error: 0.2, recenter: true, ..StackTuning::default() }
    }
}

/// Default ball: straight ahead on the hand's side (0.25 m off the middle),
/// at 1.0 m, 1.1 m ahead of where the hand starts: beyond what the arm
/// reaches with the chest turned and the body leaning (the `cp` mode stops
/// about 13 cm short), so one step is needed.
pub fn default_ball(hand_start: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(hand_start.x + 1.10, 0.25 * hand_start.y.signum(), 1.0)
}

/// The stack of a reach in `mode`: `hand` (its role name) toward `ball`
/// (world, m), on top of `base` (hard level, solver, polygons, stepping
/// timing; default tuning when `None`). A `base` that holds task levels
/// keeps them instead of the mode's. The stepping defaults come from the
/// robot description's foot rules when `base` has no `[stepping]` table.
///
/// Highest priority first, below the hard level: the mode's balance task
/// (CoM or CP in a polygon; cp-step: CP in the extended polygon, then the
/// swing foot), the trunk upright (roll, pitch) with the CoM height, the
/// hand, the CoM brought to rest, the posture.
pub fn reach(robot: &Robot, mode: Mode, hand: &str, ball: Vector3<f64>, tuning: &StackTuning, base: Option<&ControllerSettings>) -> ControllerSettings {
    let mut settings = base.cloned().unwrap_or_default();
    let mut levels = Vec::new();
    match mode {
        Mode::None => {}
        Mode::Com => levels.push(LevelSettings::of(TaskSettings::ComPolygon { polygon: PolygonChoice::Support, kp: tuning.com_polygon_kp, kv: None })),
        Mode::Cp => levels.push(LevelSettings::of(TaskSettings::CapturePoint { polygon: PolygonChoice::Support, approach_gain: None })),
        Mode::CpStep => {
            levels.push(LevelSettings::of(TaskSettings::CapturePoint { polygon: PolygonChoice::Extended, approach_gain: None }));
            levels.push(LevelSettings::of(TaskSettings::SwingFoot { kp: tuning.swing_kp, kv: None, max_error: Some(tuning.swing_max_error) }));
        }
    }
    settings.stepping = (mode == Mode::CpStep).then(|| {
        let mut stepping = settings.stepping.unwrap_or_else(|| SteppingSettings::for_robot(&robot.description.stepping));
        stepping.step_height = tuning.step_height;
        stepping
    });
    levels.push(upright(tuning));
    let mut reach = HandTaskSettings::toward(hand, tuning.hand_kp, Some([ball.x, ball.y, ball.z]));
    reach.max_error = Some(tuning.hand_max_error);
    levels.push(LevelSettings::of(TaskSettings::Hand(reach)));
    // Below the hand the CoM is brought to rest wherever the tasks above
    // leave it, so that after a step ξ and the CoM converge (the paper's
    // final state) instead of drifting with the posture task's compromise.
    if tuning.com_damping > 0.0 {
        levels.push(LevelSettings::of(TaskSettings::ComDamping { kv: tuning.com_damping, axes: None }));
    }
    levels.push(LevelSettings::of(TaskSettings::Posture { kp: tuning.posture_kp, kv: None, joints: None }));
    if settings.levels.is_empty() {
        settings.levels = levels;
    }
    settings
}

/// What the hands do in a [`balance`] stack.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hands {
    /// Each hand's task is idle (no rows) until it is given a target
    /// ([`crate::Controller::set_hand_target`]); the posture task holds the arms.
    Idle,
    /// Each hand held where it starts.
    Held,
}

/// A stack that keeps the robot up and lets the hands be driven: the
/// capture point in the extended polygon with stepping (`stepping`), or in
/// the support polygon without; the swing foot; the trunk upright with the
/// CoM height; one task per hand of the robot; the CoM brought to rest; the
/// posture. The same levels as [`reach`] in modes `cp-step` and `cp`.
///
/// With stepping, the extended polygon is every place a step can land (the
/// settings' `extended_polygon.landing_reach`): a push moves ξ to the side
/// as far as a step can reach, which the reach's grown support polygon (an
/// eighth of the step width sideways) does not cover; with `tuning.recenter`
/// the robot steps back to its nominal stance once at rest.
pub fn balance(robot: &Robot, stepping: bool, hands: Hands, tuning: &StackTuning) -> ControllerSettings {
    let mut levels = Vec::new();
    if stepping {
        levels.push(LevelSettings::of(TaskSettings::CapturePoint { polygon: PolygonChoice::Extended, approach_gain: None }));
        levels.push(LevelSettings::of(TaskSettings::SwingFoot { kp: tuning.swing_kp, kv: None, max_error: Some(tuning.swing_max_error) }));
    } else {
        levels.push(LevelSettings::of(TaskSettings::CapturePoint { polygon: PolygonChoice::Support, approach_gain: None }));
    }
    levels.push(upright(tuning));
    let hand_task = |name: &str| {
        let mut task = HandTaskSettings::toward(name, tuning.hand_kp, None);
        task.max_error = Some(tuning.hand_max_error);
        task.idle = hands == Hands::Idle;
        TaskSettings::Hand(task)
    };
    if !robot.hands.is_empty() {
        levels.push(LevelSettings { tasks: robot.hands.iter().map(|h| hand_task(&h.name)).collect() });
    }
    if tuning.com_damping > 0.0 {
        levels.push(LevelSettings::of(TaskSettings::ComDamping { kv: tuning.com_damping, axes: None }));
    }
    levels.push(LevelSettings::of(TaskSettings::Posture { kp: tuning.posture_kp, kv: None, joints: None }));
    let mut settings = ControllerSettings::with_levels(levels);
    settings.extended_polygon.landing_reach = stepping;
    let recenter = tuning.recenter.then(RecenterSettings::default);
    settings.stepping = stepping.then(|| SteppingSettings { step_height: tuning.step_height, recenter, ..SteppingSettings::for_robot(&robot.description.stepping) });
    settings
}

/// The chest kept upright (roll and pitch) with the CoM at its height.
///
/// Above the hand, so that reaching far comes from the legs and a step, as
/// in the paper's snapshots, not from folding the robot at the waist. The
/// yaw is free: the shoulders turn toward a ball off to the side instead of
/// the arm being stretched across the body into singular poses. The CoM
/// height is the LIP's constant-height assumption, and it keeps the hand's
/// pull from folding the legs.
fn upright(tuning: &StackTuning) -> LevelSettings {
    LevelSettings {
        tasks: vec![
            TaskSettings::Trunk { kp: tuning.trunk_kp, kv: None, axes: Some("xy".into()) },
            TaskSettings::Com { axes: "z".into(), kp: tuning.trunk_kp, kv: None, offset: None },
        ],
    }
}
