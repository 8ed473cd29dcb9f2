//! The paper's reaching experiment (Section V): the robot in half-sitting, a
//! ball beyond the reach of the arm, and one of four ways to treat balance.

use std::sync::Arc;

use nalgebra::{Vector2, Vector3};

use crate::controller::{Controller, ControllerError, ControllerSettings, LevelSettings, PolygonName, TaskSettings, TickOutcome};
use crate::robot::Robot;
use crate::runner::{Fall, RunEnd, Simulation};
use crate::sim::SimError;
use crate::stepping::{StepEvent, SteppingSettings};

/// The shipped standing stack (CoM, trunk, posture).
pub const STANDING_STACK: &str = include_str!("../examples/stacks/standing.toml");

/// How balance is treated while the hand reaches.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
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
}

/// Settings of one reaching run.
#[derive(Clone, Debug)]
pub struct ReachSettings {
    pub mode: Mode,
    /// Role name of the reaching hand.
    pub hand: String,
    /// Ball centre, world, m; None: [`default_ball`].
    pub ball: Option<Vector3<f64>>,
    /// Simulated time, s.
    pub duration: f64,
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
    /// Base controller settings (hard level, solver, polygons, stepping
    /// timing); when they hold no task levels the mode's stack is used.
    pub controller: Option<ControllerSettings>,
}

impl Default for ReachSettings {
    fn default() -> Self {
        ReachSettings {
            mode: Mode::CpStep,
            hand: "right".into(),
            ball: None,
            duration: 5.0,
            step_height: 0.02,
            hand_kp: 100.0,
            posture_kp: 20.0,
            trunk_kp: 100.0,
            hand_max_error: 0.3,
            com_polygon_kp: 10.0,
            com_damping: 5.0,
            swing_kp: 1000.0,
            swing_max_error: 0.1,
            controller: None,
        }
    }
}

/// Default ball: straight ahead on the hand's side (0.25 m off the middle),
/// at 1.0 m, 1.1 m ahead of where the hand starts: beyond what the arm
/// reaches with the chest turned and the body leaning (the `cp` mode stops
/// about 12 cm short), so one step is needed.
pub fn default_ball(hand_start: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(hand_start.x + 1.10, 0.25 * hand_start.y.signum(), 1.0)
}

/// The task stack of a mode for `robot` (its foot rules set the stepping
/// defaults when the settings give no `[stepping]` table).
pub fn stack(robot: &Robot, mode: Mode, settings: &ReachSettings, ball: Vector3<f64>) -> ControllerSettings {
    let mut base = settings.controller.clone().unwrap_or_else(|| ControllerSettings {
        hard: Default::default(),
        hqp: Default::default(),
        stepping: None,
        extended_polygon: Default::default(),
        support_margin: 0.02,
        levels: Vec::new(),
        source: None,
    });
    let task = |t: TaskSettings| LevelSettings { tasks: vec![toml::Spanned::new(0..0, t)] };
    let hand = task(TaskSettings::Hand {
        hand: settings.hand.clone(),
        kp: settings.hand_kp,
        kv: None,
        target: Some([ball.x, ball.y, ball.z]),
        offset: None,
        start: 0.0,
        duration: None,
        max_error: Some(settings.hand_max_error),
    });
    let posture = task(TaskSettings::Posture { kp: settings.posture_kp, kv: None, joints: None });
    let mut levels = Vec::new();
    match mode {
        Mode::None => {}
        Mode::Com => levels.push(task(TaskSettings::ComPolygon { polygon: PolygonName::Support, kp: settings.com_polygon_kp, kv: None })),
        Mode::Cp => levels.push(task(TaskSettings::CapturePoint { polygon: PolygonName::Support, approach_gain: None })),
        Mode::CpStep => {
            levels.push(task(TaskSettings::CapturePoint { polygon: PolygonName::Extended, approach_gain: None }));
            levels.push(task(TaskSettings::SwingFoot { kp: settings.swing_kp, kv: None, max_error: Some(settings.swing_max_error) }));
            let mut stepping = base.stepping.unwrap_or_else(|| SteppingSettings::for_robot(&robot.description.stepping));
            stepping.step_height = settings.step_height;
            base.stepping = Some(stepping);
        }
    }
    if mode != Mode::CpStep {
        base.stepping = None;
    }
    // The chest kept upright (roll and pitch) above the hand: reaching far
    // must then come from the legs and a step, as in the paper's snapshots,
    // not from folding the robot over at the waist. Its yaw is left free:
    // the shoulders turn toward a ball off to the side instead of the arm
    // being stretched across the body into singular poses (with the yaw
    // held, 34 of 90 balls 0.75 to 1.05 m ahead were reached, 72 without).
    // The CoM height is held too (the LIP's constant-height assumption), so
    // the hand's pull cannot fold the legs.
    levels.push(LevelSettings {
        tasks: vec![
            toml::Spanned::new(0..0, TaskSettings::Trunk { kp: settings.trunk_kp, kv: None, axes: Some("xy".into()) }),
            toml::Spanned::new(0..0, TaskSettings::Com { axes: "z".into(), kp: settings.trunk_kp, kv: None, offset: None }),
        ],
    });
    levels.push(hand);
    // Below the hand, the CoM is brought to rest wherever the tasks above
    // leave it, so that after a step ξ and the CoM converge (the paper's
    // final state) instead of drifting with the posture task's compromise.
    if settings.com_damping > 0.0 {
        levels.push(task(TaskSettings::ComDamping { kv: settings.com_damping, axes: None }));
    }
    levels.push(posture);
    // A stack given in the settings file replaces the mode's.
    if base.levels.is_empty() {
        base.levels = levels;
    }
    base
}

/// The measured timeline of a run, s from the start.
#[derive(Clone, Debug, Default)]
pub struct Timeline {
    /// ξ first left the real support polygon.
    pub capture_point_left_support: Option<f64>,
    /// Lift-off of each step.
    pub lift_offs: Vec<f64>,
    /// Touchdown of each step.
    pub touchdowns: Vec<f64>,
    /// The hand first came within 2 cm of the ball.
    pub hand_within_2cm: Option<f64>,
    /// The fall, if any.
    pub fall: Option<Fall>,
}

/// How a reaching run ended.
#[derive(Clone, Debug)]
pub struct ReachReport {
    pub mode: Mode,
    pub ball: Vector3<f64>,
    pub timeline: Timeline,
    pub end: RunEnd,
    /// Simulated time, s.
    pub time: f64,
    /// Hand to ball at the end, m.
    pub final_hand_distance: f64,
    /// Closest the hand came to the ball, m.
    pub closest_hand_distance: f64,
    /// |ξ − r_c| at the end (horizontal), m.
    pub final_capture_point_offset: f64,
    /// CoM speed at the end, m/s.
    pub final_com_speed: f64,
    /// Largest distance ξ was outside the polygon its task was given while
    /// the solve succeeded, m (0 when always inside; None without a CP task).
    pub worst_capture_point_excursion: Option<f64>,
    /// Ticks whose solve failed and used the fallback torque.
    pub fallback_ticks: u64,
    /// Sole positions at the end, m.
    pub final_soles: [Vector3<f64>; 2],
}

impl ReachReport {
    pub fn fell(&self) -> bool {
        self.timeline.fall.is_some()
    }
}

/// Why a run could not start.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error(transparent)]
    Controller(#[from] ControllerError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("{0}")]
    Invalid(String),
}

/// One tick's state, for logs, plots and video.
pub struct TickView<'a> {
    pub time: f64,
    pub simulation: &'a Simulation,
    pub controller: &'a Controller,
    pub ball: Vector3<f64>,
    pub hand_position: Vector3<f64>,
}

/// Runs the reaching experiment; `observe` sees every tick.
pub fn run_reach(
    robot: &Arc<Robot>,
    settings: &ReachSettings,
    mut observe: impl FnMut(&TickView),
) -> Result<ReachReport, ScenarioError> {
    let (_, hand) = robot
        .hand(&settings.hand)
        .ok_or_else(|| ScenarioError::Invalid(format!("the robot has no hand {:?}", settings.hand)))?;
    let hand_site = hand.site;
    let mut simulation = Simulation::new(robot)?;
    let hand_start = Vector3::from(simulation.data().site_position(hand_site));
    let ball = settings.ball.unwrap_or_else(|| default_ball(hand_start));
    if ball.z < 0.0 {
        return Err(ScenarioError::Invalid(format!("the ball at z = {} m is inside the floor", ball.z)));
    }
    place_ball(&mut simulation, ball);
    let mut controller = Controller::new(robot, stack(robot, settings.mode, settings, ball))?;

    let dt = robot.model.timestep();
    let steps = (settings.duration / dt).round() as u64;
    let mut timeline = Timeline::default();
    let mut closest = f64::INFINITY;
    let mut worst_excursion: f64 = 0.0;
    let mut seen_events = 0;
    let cp_task_polygon = match settings.mode {
        Mode::None | Mode::Com => None,
        Mode::Cp => Some(PolygonName::Support),
        Mode::CpStep => Some(PolygonName::Extended),
    };
    let mut end = RunEnd::Completed;
    for _ in 0..steps {
        match simulation.tick(&mut controller) {
            Ok(None) => {}
            Ok(Some(fall)) => {
                timeline.fall = Some(fall.clone());
                end = RunEnd::Fell(fall);
                break;
            }
            Err(e) => {
                end = e;
                break;
            }
        }
        let time = simulation.data().time();
        let balance = controller.balance();
        if timeline.capture_point_left_support.is_none()
            && balance.in_contact == [true; 2]
            && balance.support_polygon.signed_distance(balance.capture_point) > 0.0
        {
            timeline.capture_point_left_support = Some(time);
        }
        if let Some(polygon) = cp_task_polygon {
            if matches!(controller.outcome(), TickOutcome::Solved | TickOutcome::Inaccurate) {
                let p = match polygon {
                    PolygonName::Support => &balance.task_support_polygon,
                    PolygonName::Extended if balance.settling => &balance.task_support_polygon,
                    PolygonName::Extended => &balance.extended_polygon,
                };
                worst_excursion = worst_excursion.max(p.signed_distance(balance.capture_point));
            }
        }
        if let Some(machine) = controller.stepping() {
            for event in &machine.events()[seen_events.min(machine.events().len())..] {
                match event {
                    StepEvent::LiftOff { time, .. } => timeline.lift_offs.push(*time),
                    StepEvent::Touchdown { time, .. } => timeline.touchdowns.push(*time),
                    StepEvent::CapturePointLeftSupport { time, .. } if timeline.capture_point_left_support.is_none() => {
                        timeline.capture_point_left_support = Some(*time)
                    }
                    _ => {}
                }
            }
            seen_events = machine.events().len();
        }
        let hand_position = Vector3::from(simulation.data().site_position(hand_site));
        let distance = (hand_position - ball).norm();
        closest = closest.min(distance);
        if distance < 0.02 && timeline.hand_within_2cm.is_none() {
            timeline.hand_within_2cm = Some(time);
        }
        observe(&TickView { time, simulation: &simulation, controller: &controller, ball, hand_position });
    }
    let balance = controller.balance();
    let hand_position = Vector3::from(simulation.data().site_position(hand_site));
    let offset: Vector2<f64> = balance.capture_point - balance.com.xy();
    Ok(ReachReport {
        mode: settings.mode,
        ball,
        timeline,
        end,
        time: simulation.data().time(),
        final_hand_distance: (hand_position - ball).norm(),
        closest_hand_distance: closest,
        final_capture_point_offset: offset.norm(),
        final_com_speed: balance.com_velocity.norm(),
        worst_capture_point_excursion: cp_task_polygon.map(|_| worst_excursion.max(0.0)),
        fallback_ticks: controller.fallback_count(),
        final_soles: balance.sole_positions,
    })
}

/// Moves the target ball (the model's `target` mocap body), when the model has one.
fn place_ball(simulation: &mut Simulation, ball: Vector3<f64>) {
    let model = Arc::clone(&simulation.robot().model);
    if let Ok(body) = model.body("target") {
        if let Some(index) = model.body_mocap_index(body) {
            simulation.data_mut().mocap_pos_mut()[3 * index..3 * index + 3].copy_from_slice(ball.as_slice());
        }
    }
}

