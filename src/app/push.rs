//! The push scenario: the standing robot (the mode's balance stack, the hands
//! held where they start) takes horizontal pushes on a body, and the run
//! says whether it stood, how it stepped and when it came to rest.
//!
//! A push is a constant horizontal force on a body's centre of mass for a
//! while, written into the plant's `xfrc_applied` only: the controller
//! never sees it (it reads only the [`crate::Measurement`]).

use std::sync::Arc;

use nalgebra::{Vector2, Vector3};

use crate::controller::{Controller, ControllerSettings, TickOutcome};
use crate::plant::{Fall, PlantError, PlantVariant, RunEnd, Simulation};
use crate::robot::Robot;
use crate::sim::BodyId;
use crate::stacks::{self, Hands, Mode, StackTuning};
use crate::stepping::StepEvent;

/// Horizontal CoM speed below which the robot counts as at rest, m/s.
pub const REST_SPEED: f64 = 0.02;

/// One push: a horizontal force on a body for a while.
#[derive(Clone, Debug, PartialEq)]
pub struct Push {
    /// Start, s of simulated time.
    pub start: f64,
    /// How long the force acts, s (> 0).
    pub duration: f64,
    /// Direction of the force, degrees from +x, counter-clockwise seen from above.
    pub direction_deg: f64,
    /// Impulse = force × duration, N·s (≥ 0).
    pub impulse: f64,
}

impl Push {
    /// The force, world frame, N.
    pub fn force(&self) -> Vector3<f64> {
        let (s, c) = self.direction_deg.to_radians().sin_cos();
        Vector3::new(c, s, 0.0) * (self.impulse / self.duration)
    }

    /// Whether the force acts over tick `tick` of period `dt` (s).
    pub fn acts_at(&self, tick: u64, dt: f64) -> bool {
        let (first, end) = self.ticks(dt);
        (first..end).contains(&tick)
    }

    /// The tick range [first, end) the force acts over, for a control period `dt` (s).
    fn ticks(&self, dt: f64) -> (u64, u64) {
        let first = (self.start / dt).round() as u64;
        (first, first + ((self.duration / dt).round() as u64).max(1))
    }
}

/// Settings of a push run.
#[derive(Clone, Debug)]
pub struct PushSettings {
    /// `Cp` (no step) or `CpStep`.
    pub mode: Mode,
    /// The pushes, any order.
    pub pushes: Vec<Push>,
    /// Body the pushes act on (name in the MJCF); `None`: the robot's trunk body.
    pub body: Option<String>,
    /// Simulated time, s.
    pub duration: f64,
    /// Gains and limits of the balance stack.
    pub tuning: StackTuning,
    /// The plant: its model, measurement noise and delay.
    pub plant: PlantVariant,
}

impl Default for PushSettings {
    fn default() -> Self {
        PushSettings {
            mode: Mode::CpStep,
            pushes: vec![Push { start: 1.0, duration: 0.1, direction_deg: 0.0, impulse: 20.0 }],
            body: None,
            duration: 4.0,
            tuning: StackTuning::for_balance(),
            plant: PlantVariant::default(),
        }
    }
}

/// Why a push run could not start.
#[derive(Debug, thiserror::Error)]
pub enum PushError {
    #[error("push scenarios run the balance stacks of modes cp and cp-step, not {0}")]
    Mode(&'static str),
    #[error("the robot has no body {body:?} to push (the trunk body is {trunk:?})")]
    UnknownBody { body: String, trunk: String },
    #[error("push {index}: {what} must be {requirement}, got {value}")]
    BadPush { index: usize, what: &'static str, requirement: &'static str, value: f64 },
    #[error("the duration must be positive and finite, got {0} s")]
    BadDuration(f64),
    #[error(transparent)]
    Plant(#[from] PlantError),
    #[error(transparent)]
    Settings(#[from] crate::controller::SettingsError),
    #[error(transparent)]
    Controller(#[from] crate::controller::ControllerError),
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
}

impl PushSettings {
    /// The controller settings of this run: the mode's balance stack, hands held.
    pub fn stack(&self, robot: &Robot) -> Result<ControllerSettings, PushError> {
        let stepping = match self.mode {
            Mode::Cp => false,
            Mode::CpStep => true,
            other => return Err(PushError::Mode(other.name())),
        };
        Ok(stacks::balance(robot, stepping, Hands::Held, &self.tuning))
    }

    /// Checks everything that can be checked before a run: the mode, the
    /// body, the pushes, the duration, the plant and the stack.
    pub fn validate(&self, robot: &Robot) -> Result<BodyId, PushError> {
        self.stack(robot)?.validate(robot)?;
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(PushError::BadDuration(self.duration));
        }
        for (index, push) in self.pushes.iter().enumerate() {
            let bad = |what, requirement, value| PushError::BadPush { index, what, requirement, value };
            if !(push.impulse.is_finite() && push.impulse >= 0.0) {
                return Err(bad("the impulse (N·s)", "≥ 0 and finite", push.impulse));
            }
            if !(push.duration.is_finite() && push.duration > 0.0) {
                return Err(bad("its duration (s)", "> 0 and finite", push.duration));
            }
            if !(push.start.is_finite() && push.start >= 0.0) {
                return Err(bad("its start (s)", "≥ 0 and finite", push.start));
            }
            if !push.direction_deg.is_finite() {
                return Err(bad("its direction (degrees)", "finite", push.direction_deg));
            }
        }
        self.plant.validate()?;
        self.pushed_body(robot)
    }

    /// The body the pushes act on.
    pub fn pushed_body(&self, robot: &Robot) -> Result<BodyId, PushError> {
        let name = self.body.as_deref().unwrap_or(&robot.description.trunk_body);
        robot.model.body(name).map_err(|_| PushError::UnknownBody { body: name.into(), trunk: robot.description.trunk_body.clone() })
    }
}

/// Something that happened in a push run, with its time (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PushEvent {
    /// Push `index` (into [`PushSettings::pushes`]) starts.
    PushStarted { time: f64, index: usize },
    /// ξ left the support polygon in double support.
    CapturePointLeftSupport { time: f64 },
    /// Sole `sole` lifted off.
    LiftOff { time: f64, sole: usize },
    /// Sole `sole` touched down.
    Touchdown { time: f64, sole: usize },
    /// Sole `sole`, `height` m above the ground, was still below the step
    /// height `max_lift_time` after lift-off and was sent down from there.
    LiftTimedOut { time: f64, sole: usize, height: f64 },
    /// The robot came to rest: double support, CoM slower than [`REST_SPEED`],
    /// ξ inside the support polygon (once after each push or step).
    AtRest { time: f64 },
    /// At rest off the nominal stance, the robot starts back to it: a
    /// weight shift, then a step of sole `sole`.
    RecenterStarted { time: f64, sole: usize },
    /// Back in the nominal stance, ξ between the feet, at rest.
    Recentered { time: f64 },
    /// The fall detector fired.
    Fell { time: f64 },
}

impl PushEvent {
    /// Time of the event, s.
    pub fn time(&self) -> f64 {
        match *self {
            PushEvent::PushStarted { time, .. }
            | PushEvent::CapturePointLeftSupport { time }
            | PushEvent::LiftOff { time, .. }
            | PushEvent::Touchdown { time, .. }
            | PushEvent::LiftTimedOut { time, .. }
            | PushEvent::AtRest { time }
            | PushEvent::RecenterStarted { time, .. }
            | PushEvent::Recentered { time }
            | PushEvent::Fell { time } => time,
        }
    }
}

/// How a push run ended.
#[derive(Clone, Debug)]
pub struct PushReport {
    pub mode: Mode,
    pub end: RunEnd,
    /// Simulated time at the end, s.
    pub time: f64,
    /// The timeline, in order.
    pub events: Vec<PushEvent>,
    /// Steps taken (touchdowns).
    pub steps: usize,
    /// Pushes that started before the end of the run.
    pub pushes_started: usize,
    /// Pushes after which the robot did not fall before the next one started
    /// (or, for the last, before the end).
    pub pushes_survived: usize,
    /// Largest distance ξ was outside the polygon its task was given as a
    /// bound (the support, extended, landing or settling polygon; not where
    /// the return to the nominal stance holds it, which is a goal), over the
    /// solved ticks, m (0 when always inside).
    pub worst_capture_point_excursion: f64,
    /// Ticks that used the fallback torque.
    pub fallback_ticks: u64,
    /// Horizontal CoM speed at the end, m/s.
    pub final_com_speed: f64,
    /// Sole positions at the end, m.
    pub final_soles: [Vector3<f64>; 2],
}

impl PushReport {
    /// The fall, if any.
    pub fn fall(&self) -> Option<&Fall> {
        match &self.end {
            RunEnd::Fell(fall) => Some(fall),
            _ => None,
        }
    }

    /// The run reached its end without a fall or a failure.
    pub fn stood(&self) -> bool {
        matches!(self.end, RunEnd::Completed)
    }
}

/// One tick of a push run, for logs, plots and video.
pub struct PushTick<'a> {
    pub time: f64,
    pub simulation: &'a Simulation,
    pub controller: &'a Controller,
    /// Force on the pushed body this tick, world, N.
    pub force: Vector3<f64>,
    /// Point the force acts at (the body's centre of mass), world, m.
    pub point: Vector3<f64>,
}

/// Runs the pushes; `observe` sees every tick.
pub fn run_push(robot: &Arc<Robot>, settings: &PushSettings, mut observe: impl FnMut(&PushTick)) -> Result<PushReport, PushError> {
    let body = settings.validate(robot)?;
    let mut simulation = Simulation::with_variant(robot, &settings.plant)?;
    // The reach's target ball (a mocap body, not touching anything) out of sight.
    crate::app::scenario::place_ball(&mut simulation, Vector3::new(0.0, 0.0, -5.0));
    let mut controller = Controller::new(robot, settings.stack(robot)?, &simulation.measurement())?;
    let dt = robot.model.timestep();
    let total = (settings.duration / dt).round() as u64;
    let mut watch = Watch::new(settings, dt);
    let hands = HandAnchors::new(robot, &simulation, &controller);
    let mut end = RunEnd::Completed;
    for tick in 0..total {
        let force = settings.pushes.iter().filter(|p| p.acts_at(tick, dt)).map(Push::force).sum();
        apply_force(&mut simulation, body, force);
        watch.pushes_at(tick, simulation.data().time());
        match simulation.tick(&mut controller) {
            Ok(None) => {}
            Ok(Some(fall)) => {
                watch.events.push(PushEvent::Fell { time: fall.time });
                end = RunEnd::Fell(fall);
                break;
            }
            Err(failure) => {
                end = failure;
                break;
            }
        }
        if watch.tick(&controller, simulation.data().time(), force != Vector3::zeros()) {
            hands.follow_stance(&mut controller);
        }
        let point = Vector3::from_column_slice(&simulation.data().xipos()[3 * body.index()..3 * body.index() + 3]);
        observe(&PushTick { time: simulation.data().time(), simulation: &simulation, controller: &controller, force, point });
    }
    Ok(watch.report(settings, end, &simulation, &controller))
}

/// Sets the plant's external forces: `force` (world, N) on `body`'s centre
/// of mass, nothing elsewhere.
pub(crate) fn apply_force(simulation: &mut Simulation, body: BodyId, force: Vector3<f64>) {
    let wrenches = simulation.data_mut().xfrc_applied_mut();
    wrenches.fill(0.0);
    // xfrc_applied holds (force, torque) per body, world frame, at the body's CoM.
    wrenches[6 * body.index()..6 * body.index() + 3].copy_from_slice(force.as_slice());
}

/// What a run has seen so far.
struct Watch {
    mode: Mode,
    events: Vec<PushEvent>,
    /// Stepping events already read (the machine's log is bounded).
    step_events_seen: u64,
    /// Waiting for the robot to come to rest (after a push or a step).
    disturbed: bool,
    /// (first tick, index) of each push.
    push_starts: Vec<(u64, usize)>,
    worst_excursion: f64,
}

impl Watch {
    fn new(settings: &PushSettings, dt: f64) -> Watch {
        let push_starts = settings.pushes.iter().enumerate().map(|(k, p)| (p.ticks(dt).0, k)).collect();
        Watch { mode: settings.mode, events: Vec::new(), step_events_seen: 0, disturbed: false, push_starts, worst_excursion: 0.0 }
    }

    /// Records the pushes that start at this tick.
    fn pushes_at(&mut self, tick: u64, time: f64) {
        for &(start, index) in &self.push_starts {
            if start == tick {
                self.events.push(PushEvent::PushStarted { time, index });
                self.disturbed = true;
            }
        }
    }

    /// Returns whether the held hands are to be re-anchored: the robot has
    /// just touched down, come to rest or recentred.
    fn tick(&mut self, controller: &Controller, time: f64, pushing: bool) -> bool {
        let balance = controller.balance();
        let support_distance = balance.support_polygon.signed_distance(balance.capture_point);
        let double = balance.in_contact == [true; 2];
        if double && support_distance > 0.0 && !self.left_support_since_push() {
            self.events.push(PushEvent::CapturePointLeftSupport { time });
        }
        if matches!(controller.outcome(), TickOutcome::Solved | TickOutcome::Inaccurate) {
            if let Some(choice) = self.mode.capture_point_polygon() {
                self.worst_excursion = self.worst_excursion.max(balance.capture_point_polygon(choice).signed_distance(balance.capture_point));
            }
        }
        let anchor = self.read_steps(controller);
        let speed = balance.com_velocity.xy().norm();
        let idle = controller.stepping().is_none_or(|m| m.swing_sole().is_none());
        if self.disturbed && double && idle && speed < REST_SPEED && support_distance < 0.0 && !pushing {
            self.events.push(PushEvent::AtRest { time });
            self.disturbed = false;
            return true;
        }
        anchor
    }

    /// Whether ξ already left the support since the last push started.
    fn left_support_since_push(&self) -> bool {
        for event in self.events.iter().rev() {
            match event {
                PushEvent::CapturePointLeftSupport { .. } => return true,
                PushEvent::PushStarted { .. } | PushEvent::Touchdown { .. } => return false,
                _ => {}
            }
        }
        false
    }

    /// Reads the stepping machine's new events; returns whether one of them
    /// is a touchdown or a return to the nominal stance (the stance changed).
    fn read_steps(&mut self, controller: &Controller) -> bool {
        let Some(machine) = controller.stepping() else { return false };
        let mut anchor = false;
        let log = machine.events();
        let total = machine.events_dropped() + log.len() as u64;
        let new = (total - self.step_events_seen).min(log.len() as u64) as usize;
        for event in &log[log.len() - new..] {
            match *event {
                StepEvent::LiftOff { time, sole } => {
                    self.events.push(PushEvent::LiftOff { time, sole });
                    self.disturbed = true;
                }
                StepEvent::Touchdown { time, sole, .. } => {
                    self.events.push(PushEvent::Touchdown { time, sole });
                    anchor = true;
                }
                StepEvent::LiftTimedOut { time, sole, height } => self.events.push(PushEvent::LiftTimedOut { time, sole, height }),
                StepEvent::RecenterStarted { time, sole, .. } => self.events.push(PushEvent::RecenterStarted { time, sole }),
                StepEvent::Recentered { time } => {
                    self.events.push(PushEvent::Recentered { time });
                    anchor = true;
                }
                StepEvent::CapturePointLeftSupport { time, .. } if !self.left_support_since_push() => {
                    self.events.push(PushEvent::CapturePointLeftSupport { time })
                }
                _ => {}
            }
        }
        self.step_events_seen = total;
        anchor
    }

    fn report(self, settings: &PushSettings, end: RunEnd, simulation: &Simulation, controller: &Controller) -> PushReport {
        let time = simulation.data().time();
        let fall_time = match &end {
            RunEnd::Completed => None,
            RunEnd::Fell(fall) => Some(fall.time),
            _ => Some(time),
        };
        let mut starts: Vec<f64> = settings.pushes.iter().map(|p| p.start).filter(|&s| s < time + 1e-9).collect();
        starts.sort_by(f64::total_cmp);
        let survived = match fall_time {
            None => starts.len(),
            Some(fell) => starts.iter().enumerate().filter(|(k, _)| starts.get(k + 1).is_some_and(|&next| next <= fell)).count(),
        };
        let steps = self.events.iter().filter(|e| matches!(e, PushEvent::Touchdown { .. })).count();
        let balance = controller.balance();
        PushReport {
            mode: settings.mode,
            end,
            time,
            steps,
            pushes_started: starts.len(),
            pushes_survived: survived,
            worst_capture_point_excursion: self.worst_excursion.max(0.0),
            fallback_ticks: controller.fallback_count(),
            final_com_speed: balance.com_velocity.xy().norm(),
            final_soles: balance.sole_positions,
            events: self.events,
        }
    }
}

/// The hands' held points in the frame of the feet (the middle of the sole
/// frames, their mean heading) at the start: at each touchdown, once the
/// robot has come to rest and when it is back in its nominal stance, the
/// hands are held there again, in the new frame of the feet. Held at world
/// points, the hands of a robot that stepped stay stretched back to where it
/// stood, and their tasks (above the CoM damping) walk it back there.
struct HandAnchors {
    /// (hand name, position in the feet's frame, m).
    offsets: Vec<(String, Vector3<f64>)>,
}

/// Origin (world, m) and heading (rad) of the frame of the feet.
fn feet_frame(controller: &Controller) -> (Vector3<f64>, f64) {
    let model = controller.model();
    let sole = |s: usize| &model.frames[model.sole_frame(s)];
    let origin = 0.5 * (sole(0).position + sole(1).position);
    let heading: Vector2<f64> = (0..2).map(|s| sole(s).rotation.fixed_view::<2, 1>(0, 0).into_owned()).sum();
    (Vector3::new(origin.x, origin.y, 0.0), heading.y.atan2(heading.x))
}

fn rotate_z(v: Vector3<f64>, angle: f64) -> Vector3<f64> {
    let (s, c) = angle.sin_cos();
    Vector3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
}

impl HandAnchors {
    fn new(robot: &Robot, simulation: &Simulation, controller: &Controller) -> HandAnchors {
        let (origin, yaw) = feet_frame(controller);
        let offsets = robot
            .hands
            .iter()
            .map(|h| (h.name.clone(), rotate_z(Vector3::from(simulation.data().site_position(h.site)) - origin, -yaw)))
            .collect();
        HandAnchors { offsets }
    }

    fn follow_stance(&self, controller: &mut Controller) {
        let (origin, yaw) = feet_frame(controller);
        for (name, offset) in &self.offsets {
            // The hand exists (it was read from the robot) and the target is
            // finite: this cannot fail for a robot whose stack holds its hands.
            let _ = controller.set_hand_target(name, Some(origin + rotate_z(*offset, yaw)));
        }
    }
}

/// The unit vector of a direction in degrees from +x, counter-clockwise.
pub fn direction(direction_deg: f64) -> Vector2<f64> {
    let (s, c) = direction_deg.to_radians().sin_cos();
    Vector2::new(c, s)
}
