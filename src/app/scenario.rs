//! The paper's reaching experiment (Section V): the robot in half-sitting, a
//! ball beyond the reach of the arm, and one of four ways to treat balance.

use std::sync::Arc;

use nalgebra::{Vector2, Vector3};

use crate::controller::{Controller, ControllerError, ControllerSettings, TickOutcome};
use crate::plant::{Fall, RunEnd, Simulation};
use crate::robot::Robot;
use crate::sim::SimError;
pub use crate::stacks::{default_ball, Mode, StackTuning};
use crate::stacks;
use crate::stepping::StepEvent;
use crate::app::push::{apply_force, Push};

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
    /// Gains and limits of the mode's stack.
    pub tuning: StackTuning,
    /// Base controller settings (hard level, solver, polygons, stepping
    /// timing); when they hold no task levels the mode's stack is used.
    pub controller: Option<ControllerSettings>,
    /// Pushes on the trunk body during the reach (none by default).
    pub pushes: Vec<Push>,
}

impl Default for ReachSettings {
    fn default() -> Self {
        ReachSettings {
            mode: Mode::CpStep,
            hand: "right".into(),
            ball: None,
            duration: 5.0,
            tuning: StackTuning::default(),
            controller: None,
            pushes: Vec::new(),
        }
    }
}

impl ReachSettings {
    /// The controller settings of this run, with the ball at `ball`.
    pub fn stack(&self, robot: &Robot, ball: Vector3<f64>) -> ControllerSettings {
        stacks::reach(robot, self.mode, &self.hand, ball, &self.tuning, self.controller.as_ref())
    }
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
    #[error("the robot has no hand {hand:?} (it has: {})", known.join(", "))]
    UnknownHand { hand: String, known: Vec<String> },
    #[error("the ball at z = {z} m is inside the floor (z must be ≥ 0)")]
    BallBelowFloor { z: f64 },
}

/// One tick's state, for logs, plots and video.
pub struct TickView<'a> {
    pub time: f64,
    pub simulation: &'a Simulation,
    pub controller: &'a Controller,
    /// The hand's goal: the ball of a reach, the held point of a push run, m.
    pub ball: Vector3<f64>,
    pub hand_position: Vector3<f64>,
    /// External force on the robot this tick (a push), world, N.
    pub push_force: Vector3<f64>,
    /// What else the video draws this tick (a push's arrow).
    pub markers: &'a [crate::sim::render::Marker],
}

/// Runs the reaching experiment; `observe` sees every tick.
pub fn run_reach(
    robot: &Arc<Robot>,
    settings: &ReachSettings,
    mut observe: impl FnMut(&TickView),
) -> Result<ReachReport, ScenarioError> {
    let Some((_, hand)) = robot.hand(&settings.hand) else {
        return Err(ScenarioError::UnknownHand { hand: settings.hand.clone(), known: robot.hands.iter().map(|h| h.name.clone()).collect() });
    };
    let hand_site = hand.site;
    let mut simulation = Simulation::new(robot)?;
    let hand_start = Vector3::from(simulation.data().site_position(hand_site));
    let ball = settings.ball.unwrap_or_else(|| default_ball(hand_start));
    if ball.z < 0.0 {
        return Err(ScenarioError::BallBelowFloor { z: ball.z });
    }
    place_ball(&mut simulation, ball);
    let mut controller = Controller::new(robot, settings.stack(robot, ball), &simulation.measurement())?;

    let dt = robot.model.timestep();
    let steps = (settings.duration / dt).round() as u64;
    let mut timeline = Timeline::default();
    let mut closest = f64::INFINITY;
    let mut worst_excursion: f64 = 0.0;
    let mut seen_events = 0;
    let cp_task_polygon = settings.mode.capture_point_polygon();
    let mut end = RunEnd::Completed;
    let trunk = robot.trunk;
    for tick in 0..steps {
        let push_force = settings.pushes.iter().filter(|p| p.acts_at(tick, dt)).map(Push::force).sum();
        apply_force(&mut simulation, trunk, push_force);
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
                worst_excursion = worst_excursion.max(balance.capture_point_polygon(polygon).signed_distance(balance.capture_point));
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
        observe(&TickView { time, simulation: &simulation, controller: &controller, ball, hand_position, push_force, markers: &[] });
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
pub(crate) fn place_ball(simulation: &mut Simulation, ball: Vector3<f64>) {
    let model = Arc::clone(&simulation.robot().model);
    if let Ok(body) = model.body("target") {
        if let Some(index) = model.body_mocap_index(body) {
            simulation.data_mut().mocap_pos_mut()[3 * index..3 * index + 3].copy_from_slice(ball.as_slice());
        }
    }
}

