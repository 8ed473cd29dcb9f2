//! One control tick: state → model → stepping → tasks → HQP → τ.
//!
//! [`Controller::tick`] reads only the measurement (joint and base state,
//! sole force sensors), updates the model quantities on its own MuJoCo data,
//! lets the stepping machine choose the contact set, refills the hard level
//! and every task's rows in place, solves the strict-priority cascade and
//! recovers the torques from the actuated rows of the dynamics.

mod hard;
mod settings;

use std::sync::Arc;
use std::time::{Duration, Instant};

use nalgebra::{DVector, Matrix3, Vector2, Vector3};

pub use hard::{HardConstraints, HardSettings, CORNERS, HARD_EQUALITY_ROWS, SOLES};
use settings::gains;
pub use settings::{
    parse_axes, value, ControllerSettings, ExtendedPolygonSettings, HqpFileSettings, LevelSettings, PolygonName,
    SettingsError, TaskSettings,
};

use crate::balance::{ConvexPolygon, MAX_HULL_POINTS};
use crate::hqp::{HierarchicalQp, HqpStatus, Level};
use crate::robot::{Robot, RobotData, RobotError};
use crate::runner::Measurement;
use crate::stepping::{StepInputs, StepPhase, SteppingMachine, LANDING_REGION_VERTICES};
use crate::tasks::{
    CapturePointTask, ComPolygonTask, ComTask, FramePart, FrameTask, Gains, MinimumJerkLine, PolygonChoice, PostureTask,
    Reference3, Task, TaskContext, TaskRows,
};

/// Joint damping of the fallback torque, N·m·s/rad.
pub const FALLBACK_DAMPING: f64 = 10.0;

/// CoM speed below which a robot that stepped counts as at rest, m/s.
pub const DEFAULT_SETTLE_SPEED: f64 = 0.05;
/// Shortest settling after a touchdown, s.
pub const DEFAULT_SETTLE_TIME: f64 = 0.3;

/// Why a controller could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    #[error(transparent)]
    Settings(#[from] SettingsError),
    #[error(transparent)]
    Robot(#[from] RobotError),
    #[error("cannot build the HQP: {0}")]
    Hqp(String),
    #[error("measurement has {got} {what}, the robot needs {expected}")]
    BadMeasurement { what: &'static str, expected: usize, got: usize },
}

/// What happened in one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TickOutcome {
    /// The cascade solved; τ realises it.
    Solved,
    /// Solved, but some level was only solved inaccurately.
    Inaccurate,
    /// The hard level and the levels above `level` solved; `level` (an HQP
    /// level index, 1 = first task level) failed numerically and was skipped,
    /// so τ still meets every hard constraint.
    Degraded { level: usize },
    /// The hard level could not be met exactly, but its least-squares slack
    /// (`slack`, mixed units of its rows) is within `hard.max_hard_slack`:
    /// τ realises that compromise.
    HardRelaxed { slack: f64 },
    /// The hard level could not be met, or the solver failed: τ is the fallback.
    Fallback(HqpStatus),
    /// The measurement held a NaN or an infinity: τ is the fallback.
    NonFiniteState,
}

/// Time spent in each part of the last tick.
#[derive(Clone, Copy, Debug, Default)]
pub struct TickTimings {
    pub model_update: Duration,
    pub rows: Duration,
    pub solve: Duration,
    pub torque_recovery: Duration,
    pub total: Duration,
}

/// The controller's view of balance after a tick, for logs and plots.
#[derive(Clone, Debug)]
pub struct BalanceState {
    pub com: Vector3<f64>,
    pub com_velocity: Vector3<f64>,
    /// ξ = r_c + ṙ_c/ω (horizontal), m.
    pub capture_point: Vector2<f64>,
    pub omega: f64,
    pub support_polygon: ConvexPolygon,
    /// The support polygon shrunk by the margin: what the balance tasks use.
    pub task_support_polygon: ConvexPolygon,
    pub extended_polygon: ConvexPolygon,
    /// After a touchdown, until the CoM has come to rest: tasks given the
    /// extended polygon then use the support polygon.
    pub settling: bool,
    pub in_contact: [bool; 2],
    pub phase: StepPhase,
    /// Sole frame origins, m.
    pub sole_positions: [Vector3<f64>; 2],
    /// Sole normal forces measured by the sensors, N.
    pub sole_forces: [f64; 2],
}

/// What a task level did in the last tick.
#[derive(Clone, Debug)]
pub struct LevelSummary {
    pub name: String,
    pub error: f64,
}

/// The controller.
pub struct Controller {
    robot: Arc<Robot>,
    settings: ControllerSettings,
    model: RobotData,
    hard: HardConstraints,
    hqp: Option<HierarchicalQp>,
    levels: Vec<Vec<Box<dyn Task>>>,
    level_names: Vec<String>,
    stepping: Option<SteppingMachine>,
    period: f64,
    gravity: f64,
    in_contact: [bool; 2],
    support_polygon: ConvexPolygon,
    /// The support polygon shrunk by the margin, for the balance tasks.
    task_support_polygon: ConvexPolygon,
    /// Each sole's own footprint (in contact or not), world, m.
    sole_polygons: [ConvexPolygon; SOLES],
    extended_polygon: ConvexPolygon,
    /// While a sole swings: the stance sole together with the footprint of
    /// every place the swing sole may land, clipped to the extended polygon
    /// (ξ must not go where no step can follow it).
    step_polygon: Option<ConvexPolygon>,
    extended_reach: (f64, f64, f64),
    last_tau: Vec<f64>,
    have_last_tau: bool,
    outcome: TickOutcome,
    timings: TickTimings,
    balance: BalanceState,
    clamped: f64,
    dynamics_residual: f64,
    fallback_count: u64,
    /// Since the last touchdown, until the CoM has come to rest.
    settling_since: Option<f64>,
    hand_tasks: Vec<(usize, usize, usize)>,
    user_tasks: Vec<(usize, Box<dyn Task>)>,
}

fn placeholder_polygon() -> ConvexPolygon {
    ConvexPolygon::from_box(-1.0, 1.0, -1.0, 1.0).unwrap_or_else(|_| unreachable!("a unit box is a valid polygon"))
}

impl Controller {
    /// Builds a controller; the task stack is built at the first tick, from
    /// the first measurement (tasks that hold "where it starts" need it).
    pub fn new(robot: &Arc<Robot>, settings: ControllerSettings) -> Result<Controller, ControllerError> {
        settings.validate(robot)?;
        let model = RobotData::new(robot)?;
        let hard = HardConstraints::new(robot, settings.hard.clone());
        let stepping = match &settings.stepping {
            Some(s) => Some(SteppingMachine::new(*s).map_err(|e| SettingsError::Check(format!("stepping: {e}")))?),
            None => None,
        };
        let reach = &robot.description.stepping;
        let sole_length = {
            let d = &robot.description.soles[0];
            d.x_max - d.x_min
        };
        let extended_reach = (
            settings.extended_polygon.forward.unwrap_or((reach.max_step_length - 0.5 * sole_length).max(0.0)),
            settings.extended_polygon.backward.unwrap_or(0.25 * reach.max_step_length),
            settings.extended_polygon.lateral.unwrap_or(0.125 * reach.max_step_width),
        );
        let gravity = robot.model.gravity();
        let gravity = (gravity[0] * gravity[0] + gravity[1] * gravity[1] + gravity[2] * gravity[2]).sqrt();
        let nu = robot.actuated_count();
        Ok(Controller {
            robot: Arc::clone(robot),
            settings,
            model,
            hard,
            hqp: None,
            levels: Vec::new(),
            level_names: Vec::new(),
            stepping,
            period: robot.model.timestep(),
            gravity,
            in_contact: [true; 2],
            support_polygon: placeholder_polygon(),
            task_support_polygon: placeholder_polygon(),
            sole_polygons: [placeholder_polygon(); SOLES],
            extended_polygon: placeholder_polygon(),
            step_polygon: None,
            extended_reach,
            last_tau: vec![0.0; nu],
            have_last_tau: false,
            outcome: TickOutcome::Solved,
            timings: TickTimings::default(),
            balance: BalanceState {
                com: Vector3::zeros(),
                com_velocity: Vector3::zeros(),
                capture_point: Vector2::zeros(),
                omega: 0.0,
                support_polygon: placeholder_polygon(),
                task_support_polygon: placeholder_polygon(),
                extended_polygon: placeholder_polygon(),
                settling: false,
                in_contact: [true; 2],
                phase: StepPhase::DoubleSupport,
                sole_positions: [Vector3::zeros(); 2],
                sole_forces: [0.0; 2],
            },
            clamped: 0.0,
            dynamics_residual: 0.0,
            fallback_count: 0,
            settling_since: None,
            hand_tasks: Vec::new(),
            user_tasks: Vec::new(),
        })
    }

    /// Adds a user-defined task (e.g. [`crate::tasks::UserTask`] from plain
    /// rows) as a level of its own, at `priority` among the task levels (0:
    /// just below the hard level; past the end: lowest). Only before the
    /// first tick, when the stack is built; afterwards it is refused.
    pub fn add_task(&mut self, priority: usize, task: Box<dyn Task>) -> Result<(), ControllerError> {
        if self.hqp.is_some() {
            return Err(ControllerError::Hqp("tasks can only be added before the first tick".into()));
        }
        self.user_tasks.push((priority, task));
        Ok(())
    }

    /// Sets the control period Δt (default: the model's timestep), s.
    pub fn set_period(&mut self, period: f64) {
        self.period = period;
    }

    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// Model quantities at the last measured state.
    pub fn model(&self) -> &RobotData {
        &self.model
    }

    /// The outcome of the last tick.
    pub fn outcome(&self) -> TickOutcome {
        self.outcome
    }

    /// Time spent in the last tick.
    pub fn timings(&self) -> TickTimings {
        self.timings
    }

    /// Balance quantities after the last tick.
    pub fn balance(&self) -> &BalanceState {
        &self.balance
    }

    /// The solver, once built (after the first tick).
    pub fn hqp(&self) -> Option<&HierarchicalQp> {
        self.hqp.as_ref()
    }

    /// Names of the levels: "hard", then one per task level.
    pub fn level_names(&self) -> &[String] {
        &self.level_names
    }

    /// The stepping machine, when stepping is on.
    pub fn stepping(&self) -> Option<&SteppingMachine> {
        self.stepping.as_ref()
    }

    /// Largest torque clamp applied in the last tick, N·m.
    pub fn torque_clamp(&self) -> f64 {
        self.clamped
    }

    /// max |M v̇ + b − Sᵀτ − J_cᵀ f| of the last solution, before clamping.
    pub fn dynamics_residual(&self) -> f64 {
        self.dynamics_residual
    }

    /// Ticks that used the fallback torque so far.
    pub fn fallback_count(&self) -> u64 {
        self.fallback_count
    }

    /// The hard constraints (corner forces and Jacobians of the last tick).
    pub fn hard(&self) -> &HardConstraints {
        &self.hard
    }

    /// Error of the hand task for hand `name`, m, if the stack has one.
    pub fn hand_error(&self, name: &str) -> Option<f64> {
        let (hand, _) = self.robot.hand(name)?;
        self.hand_tasks.iter().find(|(h, _, _)| *h == hand).map(|&(_, l, t)| self.levels[l][t].error_norm())
    }

    /// Errors of every task, by level, for logs.
    pub fn task_errors(&self) -> impl Iterator<Item = (&str, f64)> {
        self.levels.iter().flatten().map(|t| (t.name(), t.error_norm()))
    }

    fn build_stack(&mut self) -> Result<(), ControllerError> {
        let robot = Arc::clone(&self.robot);
        let nv = robot.model.nv();
        let mut levels: Vec<Vec<Box<dyn Task>>> = Vec::new();
        self.hand_tasks.clear();
        for (l, level) in self.settings.levels.iter().enumerate() {
            let mut tasks: Vec<Box<dyn Task>> = Vec::new();
            for (t, task) in level.tasks.iter().enumerate() {
                let built: Box<dyn Task> = match task.get_ref() {
                    TaskSettings::CapturePoint { polygon, approach_gain } => Box::new(
                        CapturePointTask::new(choice(*polygon)).with_approach_gain(approach_gain.unwrap_or(crate::tasks::DEFAULT_APPROACH_GAIN)),
                    ),
                    TaskSettings::ComPolygon { polygon, kp, kv } => Box::new(ComPolygonTask::new(choice(*polygon), gains(*kp, *kv))),
                    TaskSettings::Com { axes, kp, kv, offset } => {
                        let mask = parse_axes(axes).map_err(SettingsError::Check)?;
                        let start = self.model.com + Vector3::from(offset.unwrap_or([0.0; 3]));
                        Box::new(ComTask::new(mask, gains(*kp, *kv), Box::new(Reference3::fixed(start))))
                    }
                    TaskSettings::Hand { hand, kp, kv, target, offset, start, duration, max_error } => {
                        let (index, _) = robot.hand(hand).ok_or_else(|| SettingsError::Check(format!("no hand {hand:?}")))?;
                        let frame = self.model.hand_frame(index);
                        let from = self.model.frames[frame].position;
                        let to = match (target, offset) {
                            (Some(target), _) => Vector3::from(*target),
                            (None, Some(offset)) => from + Vector3::from(*offset),
                            (None, None) => from,
                        };
                        let reference: Box<dyn crate::tasks::Trajectory3> = match duration {
                            Some(duration) => Box::new(MinimumJerkLine { from, to, start: *start, duration: *duration }),
                            None => Box::new(Reference3::fixed(to)),
                        };
                        self.hand_tasks.push((index, l, t));
                        Box::new(
                            FrameTask::new(format!("hand-{hand}"), frame, FramePart::Position, gains(*kp, *kv), reference)
                                .with_position_error_limit(max_error.unwrap_or(f64::INFINITY)),
                        )
                    }
                    TaskSettings::ComDamping { kv, axes } => {
                        let mask = parse_axes(axes.as_deref().unwrap_or("xy")).map_err(SettingsError::Check)?;
                        Box::new(ComTask::new(mask, Gains { kp: 0.0, kv: *kv }, Box::new(Reference3::fixed(self.model.com))))
                    }
                    TaskSettings::Trunk { kp, kv, axes } => {
                        let mask = parse_axes(axes.as_deref().unwrap_or("xyz")).map_err(SettingsError::Check)?;
                        let frame = self.model.trunk_frame();
                        let rotation = self.model.frames[frame].rotation;
                        let position = self.model.frames[frame].position;
                        Box::new(
                            FrameTask::new("trunk", frame, FramePart::Orientation, gains(*kp, *kv), Box::new(Reference3::fixed(position)))
                                .with_orientation_reference(rotation)
                                .with_orientation_mask(mask),
                        )
                    }
                    TaskSettings::SwingFoot { kp, kv, max_error } => {
                        Box::new(SwingFootTask::new(&self.model, gains(*kp, *kv), max_error.unwrap_or(f64::INFINITY)))
                    }
                    TaskSettings::Posture { kp, kv, joints } => match joints {
                        None => Box::new(PostureTask::nominal(&robot, gains(*kp, *kv))),
                        Some(names) => {
                            let indices: Vec<usize> = names
                                .iter()
                                .filter_map(|n| robot.joints.iter().position(|j| j.name == *n))
                                .collect();
                            Box::new(PostureTask::subset(&robot, &indices, gains(*kp, *kv)))
                        }
                    },
                };
                tasks.push(built);
            }
            levels.push(tasks);
        }
        // User tasks go in as their own levels, at the priority they asked for.
        for (priority, task) in std::mem::take(&mut self.user_tasks) {
            let at = priority.min(levels.len());
            levels.insert(at, vec![task]);
        }

        let n = HardConstraints::variable_count(nv);
        let mut hqp_levels = vec![Level::new("hard", n, HARD_EQUALITY_ROWS, HardConstraints::inequality_rows(&robot))];
        self.level_names = vec!["hard".to_string()];
        for tasks in &levels {
            let name: Vec<&str> = tasks.iter().map(|t| t.name()).collect();
            let name = name.join("+");
            let equality: usize = tasks.iter().map(|t| t.equality_rows()).sum();
            let inequality: usize = tasks.iter().map(|t| t.inequality_rows()).sum();
            hqp_levels.push(Level::new(name.clone(), n, equality, inequality));
            self.level_names.push(name);
        }
        let hqp = HierarchicalQp::new(n, hqp_levels, self.settings.hqp.to_settings()).map_err(|e| ControllerError::Hqp(e.to_string()))?;
        self.hqp = Some(hqp);
        self.levels = levels;
        Ok(())
    }

    fn update_polygons(&mut self) {
        for (s, polygon) in self.sole_polygons.iter_mut().enumerate() {
            let mut corners = [Vector2::zeros(); CORNERS];
            for (c, corner) in corners.iter_mut().enumerate() {
                *corner = self.hard.corner_positions[s * CORNERS + c].xy();
            }
            if let Ok(hull) = ConvexPolygon::convex_hull(&corners) {
                *polygon = hull;
            }
        }
        let mut points = [Vector2::zeros(); MAX_HULL_POINTS];
        let mut count = 0;
        for s in 0..SOLES {
            if self.in_contact[s] {
                for c in 0..CORNERS {
                    points[count] = self.hard.corner_positions[s * CORNERS + c].xy();
                    count += 1;
                }
            }
        }
        if let Ok(polygon) = ConvexPolygon::convex_hull(&points[..count]) {
            self.task_support_polygon = polygon.expanded(-self.settings.support_margin).unwrap_or(polygon);
            self.support_polygon = polygon;
        }
        // The extended polygon follows the stance only in double support, and
        // stays as it was during a step, so the CP bound does not jump.
        if self.in_contact == [true; 2] {
            let (forward, backward, lateral) = self.extended_reach;
            let offsets = [
                Vector2::new(forward, lateral),
                Vector2::new(forward, -lateral),
                Vector2::new(-backward, lateral),
                Vector2::new(-backward, -lateral),
            ];
            let mut grown = [Vector2::zeros(); MAX_HULL_POINTS];
            let mut k = 0;
            for corner in 0..SOLES * CORNERS {
                for offset in offsets {
                    grown[k] = self.hard.corner_positions[corner].xy() + offset;
                    k += 1;
                }
            }
            if let Ok(polygon) = ConvexPolygon::convex_hull(&grown[..k]) {
                self.extended_polygon = polygon;
            }
        }
    }

    /// Hull of the stance sole's corners and the swing sole's footprint at
    /// every vertex of the machine's landing region, clipped to the extended
    /// polygon; `None` if that is degenerate (the extended polygon is used).
    fn landing_polygon(&self, machine: &SteppingMachine, swing: usize) -> Option<ConvexPolygon> {
        let stance = 1 - swing;
        let stance_frame = &self.model.frames[self.model.sole_frame(stance)];
        let yaw = yaw_of(&stance_frame.rotation);
        let mut region = [Vector2::zeros(); LANDING_REGION_VERTICES];
        machine.landing_region(stance_frame.position.xy(), yaw, &mut region);
        let swing_origin = self.model.frames[self.model.sole_frame(swing)].position.xy();
        let mut points = [Vector2::zeros(); MAX_HULL_POINTS];
        let mut count = 0;
        for c in 0..CORNERS {
            points[count] = self.hard.corner_positions[stance * CORNERS + c].xy();
            count += 1;
        }
        for vertex in region {
            for c in 0..CORNERS {
                points[count] = vertex + (self.hard.corner_positions[swing * CORNERS + c].xy() - swing_origin);
                count += 1;
            }
        }
        let reachable = ConvexPolygon::convex_hull(&points[..count]).ok()?;
        reachable.intersection(&self.extended_polygon).ok()
    }

    fn fallback(&mut self, qvel: &[f64], tau: &mut [f64]) {
        // Hold the last good torques, damped by the measured joint speeds
        // when they are finite: the safest thing without a model solution.
        self.fallback_count += 1;
        for (k, joint) in self.robot.joints.iter().enumerate() {
            let v = qvel.get(joint.dof_index).copied().unwrap_or(0.0);
            let damping = if v.is_finite() { -FALLBACK_DAMPING * v } else { 0.0 };
            let base = if self.have_last_tau { self.last_tau[k] } else { 0.0 };
            tau[k] = (base + damping).clamp(-joint.torque_limit, joint.torque_limit);
        }
    }

    /// One control tick: writes the actuator torques (nu, N·m, actuator order)
    /// into `tau`. A failed solve or a non-finite state is not an error: the
    /// outcome says so and `tau` holds a safe fallback.
    pub fn tick(&mut self, measurement: &Measurement, tau: &mut [f64]) -> Result<TickOutcome, ControllerError> {
        let start = Instant::now();
        let robot = Arc::clone(&self.robot);
        let (nq, nv, nu) = (robot.model.nq(), robot.model.nv(), robot.actuated_count());
        for (what, expected, got) in
            [("positions", nq, measurement.qpos.len()), ("velocities", nv, measurement.qvel.len()), ("torques", nu, tau.len())]
        {
            if expected != got {
                return Err(ControllerError::BadMeasurement { what, expected, got });
            }
        }
        if self.model.update(measurement.qpos, measurement.qvel).is_err() {
            self.fallback(measurement.qvel, tau);
            self.outcome = TickOutcome::NonFiniteState;
            return Ok(self.outcome);
        }
        let model_done = Instant::now();
        if self.hqp.is_none() {
            self.build_stack()?;
        }
        self.hard.update_corners(&robot, &self.model);

        // Balance quantities: LIP over the stance soles' ground height.
        let ground = {
            let (mut sum, mut count) = (0.0, 0.0);
            for s in 0..SOLES {
                if self.in_contact[s] {
                    sum += self.model.frames[self.model.sole_frame(s)].position.z;
                    count += 1.0;
                }
            }
            if count > 0.0 { sum / count } else { 0.0 }
        };
        let height = (self.model.com.z - ground).max(0.05);
        let omega = (self.gravity / height).sqrt();
        let capture_point = self.model.com.xy() + self.model.com_velocity.xy() / omega;
        let sole_positions = [self.model.frames[0].position, self.model.frames[1].position];
        let sole_forces = [
            robot.sole_normal_force(0, measurement.sensordata).unwrap_or(0.0),
            robot.sole_normal_force(1, measurement.sensordata).unwrap_or(0.0),
        ];
        self.update_polygons();

        let mut swing = None;
        let mut phase = StepPhase::DoubleSupport;
        let mut contact_changed = false;
        if let Some(machine) = self.stepping.as_mut() {
            let inputs = StepInputs {
                time: measurement.time,
                capture_point,
                sole_positions,
                sole_yaw: [yaw_of(&self.model.frames[0].rotation), yaw_of(&self.model.frames[1].rotation)],
                sole_normal_forces: sole_forces,
                support_polygon: &self.support_polygon,
                sole_polygons: [&self.sole_polygons[0], &self.sole_polygons[1]],
                omega,
            };
            let command = machine.update(&inputs);
            swing = command.swing;
            phase = machine.phase();
            if command.in_contact != self.in_contact {
                if command.in_contact == [true; 2] {
                    // Touchdown: ξ lies in the new support polygon; hold it
                    // there until the CoM has come to rest (Section IV-C:
                    // "the CoM is ensured to be able to come to a full stop").
                    self.settling_since = Some(measurement.time);
                } else {
                    self.settling_since = None;
                }
                self.in_contact = command.in_contact;
                self.update_polygons();
                contact_changed = true;
            }
            if let Some(since) = self.settling_since {
                let reach = &self.settings.extended_polygon;
                let rested = self.model.com_velocity.xy().norm() < reach.settle_speed.unwrap_or(DEFAULT_SETTLE_SPEED);
                if rested && measurement.time - since >= reach.settle_time.unwrap_or(DEFAULT_SETTLE_TIME) {
                    self.settling_since = None;
                }
            }
        }
        if contact_changed {
            self.step_polygon = match (&self.stepping, swing) {
                (Some(machine), Some(target)) => self.landing_polygon(machine, target.sole),
                _ => None,
            };
        }
        let extended_for_tasks = if self.settling_since.is_some() {
            &self.task_support_polygon
        } else {
            self.step_polygon.as_ref().unwrap_or(&self.extended_polygon)
        };

        let Some(hqp) = self.hqp.as_mut() else { unreachable!("built above") };
        self.hard.fill(&robot, &self.model, measurement.qpos, self.period, self.in_contact, hqp.level_mut(0));
        let context = TaskContext {
            time: measurement.time,
            period: self.period,
            model: &self.model,
            qpos: measurement.qpos,
            omega,
            support_polygon: &self.task_support_polygon,
            extended_polygon: extended_for_tasks,
            swing,
        };
        for (l, tasks) in self.levels.iter_mut().enumerate() {
            let level = hqp.level_mut(l + 1);
            let (mut equality, mut inequality) = (0, 0);
            for task in tasks.iter_mut() {
                let mut rows = TaskRows::new(level, equality, inequality, nv);
                task.compute(&context, &mut rows);
                equality += task.equality_rows();
                inequality += task.inequality_rows();
            }
        }
        let rows_done = Instant::now();
        let status = hqp.solve();
        let solve_done = Instant::now();

        self.outcome = match status {
            HqpStatus::Solved | HqpStatus::Inaccurate => {
                let x = hqp.solution();
                self.clamped = self.hard.torques(&robot, &self.model, x, tau);
                self.dynamics_residual = self.hard.dynamics_residual(&robot, &self.model, x, tau);
                self.last_tau.copy_from_slice(tau);
                self.have_last_tau = true;
                if status == HqpStatus::Solved { TickOutcome::Solved } else { TickOutcome::Inaccurate }
            }
            HqpStatus::HardInfeasible
                if hqp.reports()[0].slack_norm <= self.settings.hard.max_hard_slack
                    && hqp.solution().iter().all(|v| v.is_finite()) =>
            {
                // The hard rows can only just not all be met (e.g. dependent
                // contact rows whose damped targets disagree while a soft
                // contact settles): the least-squares compromise is closer to
                // the model than any fallback.
                let slack = hqp.reports()[0].slack_norm;
                let x = hqp.solution();
                self.clamped = self.hard.torques(&robot, &self.model, x, tau);
                self.dynamics_residual = self.hard.dynamics_residual(&robot, &self.model, x, tau);
                self.last_tau.copy_from_slice(tau);
                self.have_last_tau = true;
                TickOutcome::HardRelaxed { slack }
            }
            HqpStatus::LevelFailed { level } => {
                let x = hqp.solution();
                self.clamped = self.hard.torques(&robot, &self.model, x, tau);
                self.dynamics_residual = self.hard.dynamics_residual(&robot, &self.model, x, tau);
                self.last_tau.copy_from_slice(tau);
                self.have_last_tau = true;
                TickOutcome::Degraded { level }
            }
            other => {
                self.fallback(measurement.qvel, tau);
                TickOutcome::Fallback(other)
            }
        };
        let end = Instant::now();
        self.timings = TickTimings {
            model_update: model_done - start,
            rows: rows_done - model_done,
            solve: solve_done - rows_done,
            torque_recovery: end - solve_done,
            total: end - start,
        };
        self.balance.com = self.model.com;
        self.balance.com_velocity = self.model.com_velocity;
        self.balance.capture_point = capture_point;
        self.balance.omega = omega;
        self.balance.support_polygon = self.support_polygon;
        self.balance.task_support_polygon = self.task_support_polygon;
        self.balance.extended_polygon = self.step_polygon.unwrap_or(self.extended_polygon);
        self.balance.settling = self.settling_since.is_some();
        self.balance.in_contact = self.in_contact;
        self.balance.phase = phase;
        self.balance.sole_positions = sole_positions;
        self.balance.sole_forces = sole_forces;
        Ok(self.outcome)
    }

    /// The last solution x = (v̇, f), when the cascade solved.
    pub fn solution(&self) -> Option<&DVector<f64>> {
        self.hqp.as_ref().map(|h| h.solution())
    }
}

/// Heading of a frame about world z, rad (its x axis projected on the ground).
fn yaw_of(rotation: &Matrix3<f64>) -> f64 {
    rotation[(1, 0)].atan2(rotation[(0, 0)])
}

fn choice(polygon: PolygonName) -> PolygonChoice {
    match polygon {
        PolygonName::Support => PolygonChoice::Support,
        PolygonName::Extended => PolygonChoice::Extended,
    }
}

/// Drives the swinging sole to the stepping target, flat at the step's heading
/// (6 rows per sole; only the swinging sole's rows are active).
pub struct SwingFootTask {
    soles: [FrameTask; 2],
}

impl SwingFootTask {
    fn new(model: &RobotData, gains: Gains, max_error: f64) -> SwingFootTask {
        // Target and heading come with each tick's swing target; a disabled
        // sole's rows are cleared, so its references are never read.
        let make = |s: usize| {
            let frame = &model.frames[model.sole_frame(s)];
            let mut task = FrameTask::new("swing-foot", model.sole_frame(s), FramePart::Pose, gains, Box::new(Reference3::fixed(frame.position)))
                .with_position_error_limit(max_error);
            task.set_enabled(false);
            task
        };
        SwingFootTask { soles: [make(0), make(1)] }
    }
}

impl Task for SwingFootTask {
    fn name(&self) -> &str {
        "swing-foot"
    }
    fn equality_rows(&self) -> usize {
        12
    }
    fn inequality_rows(&self) -> usize {
        0
    }
    fn compute(&mut self, context: &TaskContext, rows: &mut TaskRows) {
        for (s, task) in self.soles.iter_mut().enumerate() {
            match context.swing {
                Some(target) if target.sole == s => {
                    task.set_enabled(true);
                    task.set_target(target.position);
                    task.set_orientation_reference(*nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), target.yaw).matrix());
                }
                _ => task.set_enabled(false),
            }
            let mut sub = rows.sub_rows(6 * s, 0);
            task.compute(context, &mut sub);
        }
    }
    fn error_norm(&self) -> f64 {
        self.soles.iter().map(|t| t.error_norm()).fold(0.0, f64::max)
    }
}

impl crate::runner::Control for Controller {
    type Error = ControllerError;
    fn control(&mut self, measurement: &Measurement, tau: &mut [f64]) -> Result<(), ControllerError> {
        self.tick(measurement, tau).map(|_| ())
    }
}
