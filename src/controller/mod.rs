//! One control tick: measured state → model → contacts and stepping →
//! support regions → rows → HQP → τ.
//!
//! [`Controller::tick`] reads only the [`Measurement`] (joint and base state,
//! sole force sensors), updates the model quantities on its own MuJoCo data,
//! lets the stepping machine choose the contact set, refills the hard level
//! and every task's rows in place, solves the strict-priority cascade and
//! recovers the torques from the actuated rows of the dynamics. Everything
//! is built and sized in [`Controller::new`]; a tick allocates nothing.

mod error;
mod measurement;
mod outcome;
mod settings;
mod stack;

use std::sync::Arc;

use nalgebra::{DVector, Matrix3, Vector2, Vector3};

pub use error::ControllerError;
pub use measurement::Measurement;
pub use outcome::{BalanceState, TickOutcome, TickTimings};
pub use settings::{
    ControllerSettings, ExtendedPolygonSettings, LevelSettings, SettingsError, SettingsLocation, SettingsProblem, SettingsSource,
    TaskLocation, DEFAULT_SUPPORT_MARGIN,
};

use self::outcome::TickClock;
use self::stack::TaskStack;
use crate::balance::{SettleRule, StepReach, SupportRegions};
use crate::constraints::{HardConstraints, SOLES};
use crate::hqp::{HierarchicalQp, HqpStatus};
use crate::robot::{Robot, RobotData};
use crate::stepping::{landing_region, side_of, StepInputs, StepPhase, SteppingMachine, SwingTarget, LANDING_REGION_VERTICES};
use crate::tasks::{Task, TaskContext};

/// Joint damping of the fallback torque, N·m·s/rad.
pub const FALLBACK_DAMPING: f64 = 10.0;

/// CoM speed below which a robot that stepped counts as at rest, m/s.
pub const DEFAULT_SETTLE_SPEED: f64 = 0.05;
/// Shortest settling after a touchdown, s.
pub const DEFAULT_SETTLE_TIME: f64 = 0.3;

/// Builds a [`Controller`] with tasks of the user's own beside those of the
/// settings, and a control period other than the model's timestep.
pub struct ControllerBuilder {
    robot: Arc<Robot>,
    settings: ControllerSettings,
    user_tasks: Vec<(usize, Box<dyn Task>)>,
    period: Option<f64>,
}

impl ControllerBuilder {
    /// Adds a task (e.g. [`crate::tasks::UserTask`] from plain rows) as a
    /// level of its own at `priority` among the task levels (0: just below
    /// the hard level; past the end: lowest).
    pub fn task(mut self, priority: usize, task: Box<dyn Task>) -> ControllerBuilder {
        self.user_tasks.push((priority, task));
        self
    }

    /// The control period Δt, s (default: the model's timestep).
    pub fn period(mut self, period: f64) -> ControllerBuilder {
        self.period = Some(period);
        self
    }

    /// Builds the whole controller at the `initial` state: the tasks that hold
    /// something where it starts (the CoM, a hand, the trunk) take it from there.
    pub fn build(self, initial: &Measurement) -> Result<Controller, ControllerError> {
        Controller::build(self, initial)
    }
}

/// The controller: a robot, a stack of tasks below the hard level, and the
/// buffers of every tick.
pub struct Controller {
    robot: Arc<Robot>,
    settings: ControllerSettings,
    period: f64,
    gravity: f64,
    model: RobotData,
    hard: HardConstraints,
    stack: TaskStack,
    hqp: HierarchicalQp,
    stepping: Option<SteppingMachine>,
    in_contact: [bool; SOLES],
    regions: SupportRegions,
    /// The torques of the last solved tick (nu), for the fallback.
    last_tau: Option<DVector<f64>>,
    outcome: TickOutcome,
    timings: TickTimings,
    balance: BalanceState,
    torque_clamp: f64,
    dynamics_residual: f64,
    fallback_count: u64,
}

impl Controller {
    /// A controller for `robot` with the stack of `settings`, built at the
    /// `initial` state (see [`ControllerBuilder::build`]).
    pub fn new(robot: &Arc<Robot>, settings: ControllerSettings, initial: &Measurement) -> Result<Controller, ControllerError> {
        Controller::builder(robot, settings).build(initial)
    }

    /// A builder, for user tasks or another control period.
    pub fn builder(robot: &Arc<Robot>, settings: ControllerSettings) -> ControllerBuilder {
        ControllerBuilder { robot: Arc::clone(robot), settings, user_tasks: Vec::new(), period: None }
    }

    fn build(builder: ControllerBuilder, initial: &Measurement) -> Result<Controller, ControllerError> {
        let ControllerBuilder { robot, settings, user_tasks, period } = builder;
        settings.validate(&robot)?;
        let mut model = RobotData::new(&robot)?;
        check_sizes(&robot, initial, robot.actuated_count())?;
        model.update(initial.qpos, initial.qvel).map_err(ControllerError::InitialState)?;
        let mut hard = HardConstraints::new(&robot, settings.hard.clone());
        hard.update_corners(&robot, &model);
        let mut stack = TaskStack::build(&settings.levels, &robot, &model)?;
        stack.insert_user_tasks(user_tasks);
        let hqp = stack.solver(&robot, settings.hqp.clone())?;
        let stepping = settings.stepping.map(SteppingMachine::new).transpose().map_err(|e| settings_problem(&settings, e))?;
        let regions = SupportRegions::new(step_reach(&robot, &settings), settings.support_margin, settle_rule(&settings), &hard.corner_positions)
            .map_err(ControllerError::Soles)?;
        let [x, y, z] = robot.model.gravity();
        Ok(Controller {
            period: period.unwrap_or(robot.model.timestep()),
            gravity: (x * x + y * y + z * z).sqrt(),
            model,
            hard,
            stack,
            hqp,
            stepping,
            in_contact: [true; SOLES],
            balance: BalanceState::new(&regions),
            regions,
            last_tau: None,
            outcome: TickOutcome::Solved,
            timings: TickTimings::default(),
            torque_clamp: 0.0,
            dynamics_residual: 0.0,
            fallback_count: 0,
            robot,
            settings,
        })
    }

    /// Starts again from `initial` as if just built (after a reset of the
    /// simulation): the tasks take their references from there, the
    /// stepping machine is in double support, hand targets given since are
    /// dropped and the fallback count restarts. User tasks are kept.
    ///
    /// # Errors
    /// As [`Controller::new`]; the controller is then left as it was.
    pub fn restart(&mut self, initial: &Measurement) -> Result<(), ControllerError> {
        let builder = ControllerBuilder { robot: Arc::clone(&self.robot), settings: self.settings.clone(), user_tasks: Vec::new(), period: Some(self.period) };
        let mut fresh = Controller::build(builder, initial)?;
        fresh.stack.insert_user_tasks(self.stack.take_user_tasks());
        match fresh.stack.solver(&fresh.robot, fresh.settings.hqp.clone()) {
            Ok(hqp) => fresh.hqp = hqp,
            Err(error) => {
                self.stack.insert_user_tasks(fresh.stack.take_user_tasks());
                return Err(error);
            }
        }
        *self = fresh;
        Ok(())
    }

    /// One control tick: writes the actuator torques (nu, N·m, actuator order)
    /// into `tau`. A failed solve or a non-finite state is not an error: the
    /// outcome says so and `tau` holds a safe fallback. Allocates nothing.
    ///
    /// # Errors
    /// [`ControllerError::BadMeasurement`] when a slice has the wrong length.
    pub fn tick(&mut self, measurement: &Measurement, tau: &mut [f64]) -> Result<TickOutcome, ControllerError> {
        check_sizes(&self.robot, measurement, tau.len())?;
        let mut clock = TickClock::start();
        if self.model.update(measurement.qpos, measurement.qvel).is_err() {
            self.outcome = TickOutcome::NonFiniteState;
            self.fall_back(measurement.qvel, tau);
            return Ok(self.outcome);
        }
        clock.model_done();
        self.hard.update_corners(&self.robot, &self.model);
        let (omega, capture_point) = self.pendulum();
        let sole_forces = [0, 1].map(|s| self.robot.sole_normal_force(s, measurement.sensordata).unwrap_or(0.0));
        self.regions.update(&self.hard.corner_positions, self.in_contact);
        let (swing, phase) = self.step(measurement.time, capture_point, omega, sole_forces);
        self.fill_rows(measurement, omega, swing);
        clock.rows_done();
        let status = self.hqp.solve();
        clock.solve_done();
        self.outcome = self.apply(status, measurement.qvel, tau);
        self.timings = clock.finish();
        self.record_balance(capture_point, omega, phase, sole_forces);
        Ok(self.outcome)
    }

    /// LIP frequency ω over the stance soles' mean height, and the capture
    /// point ξ = r_c + ṙ_c/ω.
    fn pendulum(&self) -> (f64, Vector2<f64>) {
        let (mut sum, mut count) = (0.0, 0.0);
        for s in (0..SOLES).filter(|&s| self.in_contact[s]) {
            sum += self.model.frames[self.model.sole_frame(s)].position.z;
            count += 1.0;
        }
        let ground = if count > 0.0 { sum / count } else { 0.0 };
        let height = (self.model.com.z - ground).max(0.05);
        let omega = (self.gravity / height).sqrt();
        (omega, self.model.com.xy() + self.model.com_velocity.xy() / omega)
    }

    /// Contacts and stepping: the stepping machine decides the contact set
    /// and the swing target; a change of contacts refills the support regions.
    fn step(&mut self, time: f64, capture_point: Vector2<f64>, omega: f64, sole_forces: [f64; 2]) -> (Option<SwingTarget>, StepPhase) {
        self.update_landing_reach();
        let Some(machine) = self.stepping.as_mut() else { return (None, StepPhase::DoubleSupport) };
        let frames = &self.model.frames;
        let inputs = StepInputs {
            time,
            capture_point,
            sole_positions: [frames[0].position, frames[1].position],
            sole_yaw: [yaw_of(&frames[0].rotation), yaw_of(&frames[1].rotation)],
            sole_normal_forces: sole_forces,
            support_polygon: self.regions.support(),
            sole_polygons: [&self.regions.sole_polygons()[0], &self.regions.sole_polygons()[1]],
            omega,
            com: self.model.com.xy(),
            com_velocity: self.model.com_velocity.xy(),
        };
        let command = machine.update(&inputs);
        let phase = machine.phase();
        self.regions.set_hold(command.hold);
        let changed = command.in_contact != self.in_contact;
        if changed {
            self.in_contact = command.in_contact;
            self.regions.contacts_changed(time, &self.hard.corner_positions, self.in_contact);
        }
        self.regions.update_settling(time, self.model.com_velocity.xy().norm());
        if changed {
            self.update_landing(command.swing);
        }
        (command.swing, phase)
    }

    /// In double support, where each sole could land around the other, for
    /// an extended polygon of the landing reach.
    fn update_landing_reach(&mut self) {
        let Some(machine) = self.stepping.as_ref().filter(|_| self.in_contact == [true; SOLES]) else { return };
        let frame = |s: usize| &self.model.frames[self.model.sole_frame(s)];
        let origins = [frame(0).position.xy(), frame(1).position.xy()];
        let mut regions = [[Vector2::zeros(); LANDING_REGION_VERTICES]; SOLES];
        for (swing, region) in regions.iter_mut().enumerate() {
            let stance = frame(1 - swing);
            let stance_yaw = yaw_of(&stance.rotation);
            let side = side_of(origins[swing], origins[1 - swing], stance_yaw, swing);
            landing_region(machine.settings(), origins[1 - swing], stance_yaw, side, region);
        }
        self.regions.set_landing_reach([&regions[0], &regions[1]], &self.hard.corner_positions, origins);
    }

    /// The landing polygon for a step that starts now (or none).
    fn update_landing(&mut self, swing: Option<SwingTarget>) {
        let mut region = [Vector2::zeros(); LANDING_REGION_VERTICES];
        let step = match (&self.stepping, swing) {
            (Some(machine), Some(target)) => {
                let stance = &self.model.frames[self.model.sole_frame(1 - target.sole)];
                machine.landing_region(stance.position.xy(), yaw_of(&stance.rotation), &mut region);
                Some((target.sole, &region[..]))
            }
            _ => None,
        };
        let swing_origin = swing.map_or(Vector2::zeros(), |t| self.model.frames[self.model.sole_frame(t.sole)].position.xy());
        self.regions.set_landing(step, &self.hard.corner_positions, swing_origin);
    }

    /// The hard level and every task's rows.
    fn fill_rows(&mut self, measurement: &Measurement, omega: f64, swing: Option<SwingTarget>) {
        self.hard.fill(&self.robot, &self.model, measurement.qpos, self.period, self.in_contact, self.hqp.level_mut(0));
        let context = TaskContext {
            time: measurement.time,
            period: self.period,
            model: &self.model,
            qpos: measurement.qpos,
            omega,
            support_polygon: self.regions.task_support(),
            extended_polygon: self.regions.for_extended_tasks(),
            swing,
        };
        self.stack.fill(&context, &mut self.hqp);
    }

    /// τ from the cascade's answer, or the fallback when there is none to use.
    fn apply(&mut self, status: HqpStatus, qvel: &[f64], tau: &mut [f64]) -> TickOutcome {
        let outcome = match status {
            HqpStatus::Solved => TickOutcome::Solved,
            HqpStatus::Inaccurate => TickOutcome::Inaccurate,
            // The hard rows can only just not all be met (e.g. dependent
            // contact rows whose damped targets disagree while a soft contact
            // settles): the least-squares compromise is closer to the model
            // than any fallback.
            HqpStatus::HardInfeasible if self.hqp.reports()[0].slack_norm <= self.settings.hard.max_hard_slack => {
                TickOutcome::HardRelaxed { slack: self.hqp.reports()[0].slack_norm }
            }
            HqpStatus::LevelFailed { level } => TickOutcome::Degraded { level },
            other => TickOutcome::Fallback(other),
        };
        if outcome.is_solved() {
            self.recover_torques(tau);
        } else {
            self.fall_back(qvel, tau);
        }
        outcome
    }

    /// τ from the actuated rows of the dynamics at the solution, clamped to
    /// the limits; kept for the fallback.
    fn recover_torques(&mut self, tau: &mut [f64]) {
        let x = self.hqp.solution();
        let recovery = self.hard.torques(&self.robot, &self.model, x, tau);
        self.torque_clamp = recovery.clamped;
        self.dynamics_residual = recovery.residual;
        match self.last_tau.as_mut() {
            Some(last) => last.copy_from_slice(tau),
            None => self.last_tau = Some(DVector::from_column_slice(tau)),
        }
    }

    /// Holds the last good torques, damped by the measured joint speeds when
    /// they are finite: the safest thing without a model solution.
    fn fall_back(&mut self, qvel: &[f64], tau: &mut [f64]) {
        self.fallback_count += 1;
        for (k, joint) in self.robot.joints.iter().enumerate() {
            let v = qvel.get(joint.dof_index).copied().unwrap_or(0.0);
            let damping = if v.is_finite() { -FALLBACK_DAMPING * v } else { 0.0 };
            let base = self.last_tau.as_ref().map_or(0.0, |last| last[k]);
            tau[k] = (base + damping).clamp(-joint.torque_limit, joint.torque_limit);
        }
    }

    fn record_balance(&mut self, capture_point: Vector2<f64>, omega: f64, phase: StepPhase, sole_forces: [f64; 2]) {
        let b = &mut self.balance;
        b.com = self.model.com;
        b.com_velocity = self.model.com_velocity;
        b.capture_point = capture_point;
        b.omega = omega;
        b.support_polygon = *self.regions.support();
        b.task_support_polygon = *self.regions.task_support();
        b.extended_polygon = *self.regions.extended();
        b.settling = self.regions.settling();
        b.in_contact = self.in_contact;
        b.phase = phase;
        b.sole_positions = [self.model.frames[0].position, self.model.frames[1].position];
        b.sole_forces = sole_forces;
    }

    /// Sends hand `hand` (its role name) to a world point, m, by the PD law
    /// of its task (its error bounded by the task's `max_error`); `None`
    /// idles the task (no rows). Takes effect at the next tick.
    pub fn set_hand_target(&mut self, hand: &str, target: Option<Vector3<f64>>) -> Result<(), ControllerError> {
        let Some((index, _)) = self.robot.hand(hand) else {
            return Err(ControllerError::UnknownHand { hand: hand.into(), known: self.robot.hands.iter().map(|h| h.name.clone()).collect() });
        };
        if let Some(target) = target.filter(|t| !t.iter().all(|v| v.is_finite())) {
            return Err(ControllerError::NonFiniteTarget { target: target.into() });
        }
        let task = self.stack.hand_task_mut(index).ok_or_else(|| ControllerError::NoHandTask { hand: hand.into() })?;
        match target {
            Some(target) => {
                task.set_target(target);
                task.set_enabled(true);
            }
            None => task.set_enabled(false),
        }
        Ok(())
    }

    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// The settings the controller was built from.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// The control period Δt, s.
    pub fn period(&self) -> f64 {
        self.period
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

    /// The solver, with the levels and reports of the last tick.
    pub fn hqp(&self) -> &HierarchicalQp {
        &self.hqp
    }

    /// Names of the levels: "hard", then one per task level.
    pub fn level_names(&self) -> &[String] {
        self.stack.names()
    }

    /// The stepping machine, when stepping is on.
    pub fn stepping(&self) -> Option<&SteppingMachine> {
        self.stepping.as_ref()
    }

    /// Largest torque clamp applied in the last solved tick, N·m.
    pub fn torque_clamp(&self) -> f64 {
        self.torque_clamp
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
        self.stack.hand_task(hand).map(|t| t.error_norm())
    }

    /// Errors of every task, by level, for logs.
    pub fn task_errors(&self) -> impl Iterator<Item = (&str, f64)> {
        self.stack.errors()
    }

    /// The last solution x = (v̇, f) (zeros before the first tick).
    pub fn solution(&self) -> &DVector<f64> {
        self.hqp.solution()
    }
}

fn check_sizes(robot: &Robot, measurement: &Measurement, torques: usize) -> Result<(), ControllerError> {
    let (nq, nv, nu) = (robot.model.nq(), robot.model.nv(), robot.actuated_count());
    for (what, expected, got) in [
        ("positions", nq, measurement.qpos.len()),
        ("velocities", nv, measurement.qvel.len()),
        ("torques", nu, torques),
    ] {
        if expected != got {
            return Err(ControllerError::BadMeasurement { what, expected, got });
        }
    }
    Ok(())
}

fn settings_problem(settings: &ControllerSettings, error: crate::stepping::SteppingError) -> ControllerError {
    let location = SettingsLocation { path: settings.source.as_ref().map(|s| s.path.clone()), task: None };
    ControllerError::Settings(SettingsError::Invalid { location, problem: Box::new(error.into()) })
}

/// The extended polygon's reach: the settings', else the robot's step
/// reach (forward: step length − half a sole; backward and sideways: a
/// quarter and an eighth of the step length and width).
fn step_reach(robot: &Robot, settings: &ControllerSettings) -> StepReach {
    let reach = &robot.description.stepping;
    let sole = &robot.description.soles[0];
    let sole_length = sole.x_max - sole.x_min;
    let given = &settings.extended_polygon;
    StepReach {
        forward: given.forward.unwrap_or((reach.max_step_length - 0.5 * sole_length).max(0.0)),
        backward: given.backward.unwrap_or(0.25 * reach.max_step_length),
        lateral: given.lateral.unwrap_or(0.125 * reach.max_step_width),
        landing: given.landing_reach && settings.stepping.is_some(),
    }
}

fn settle_rule(settings: &ControllerSettings) -> SettleRule {
    let given = &settings.extended_polygon;
    SettleRule { speed: given.settle_speed.unwrap_or(DEFAULT_SETTLE_SPEED), time: given.settle_time.unwrap_or(DEFAULT_SETTLE_TIME) }
}

/// Heading of a frame about world z, rad (its x axis projected on the ground).
pub(crate) fn yaw_of(rotation: &Matrix3<f64>) -> f64 {
    rotation[(1, 0)].atan2(rotation[(0, 0)])
}
