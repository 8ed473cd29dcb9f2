//! Tasks: each one overwrites its rows of a priority level in place, every
//! tick, from the model quantities in [`RobotData`].
//!
//! The currency between tasks and the solver is the [`Level`] of the HQP:
//! equality rows A x = b and inequality rows l ≤ C x ≤ u over the decision
//! variable x = (v̇, f) (nv joint accelerations, then the contact forces).
//! Tasks only constrain v̇, so they fill the first nv columns and leave the
//! force columns at zero.

mod capture_point;
mod com;
mod frame;
mod posture;
mod settings;
mod swing_foot;
mod user;

pub use capture_point::{CapturePointTask, DEFAULT_APPROACH_GAIN};
pub use com::{ComPolygonTask, ComTask, PolygonChoice};
pub use frame::{FramePart, FrameTask};
pub use posture::PostureTask;
pub use settings::{build_task, gains, parse_axes, AxesError, BuiltTask, HandTaskSettings, TaskSettings, TaskSettingsError};
pub use swing_foot::SwingFootTask;
pub use user::{UserRowsFn, UserTask};

use nalgebra::Vector3;

use crate::balance::ConvexPolygon;
use crate::hqp::Level;
use crate::robot::RobotData;

/// Everything a task may read during a tick.
pub struct TaskContext<'a> {
    /// Time, s.
    pub time: f64,
    /// Control period Δt, s.
    pub period: f64,
    /// Model quantities at the measured state.
    pub model: &'a RobotData,
    /// Measured positions (nq).
    pub qpos: &'a [f64],
    /// Natural frequency of the linear inverted pendulum, 1/s.
    pub omega: f64,
    /// Convex hull of the soles in contact (world xy).
    pub support_polygon: &'a ConvexPolygon,
    /// The region a step can reach (world xy).
    pub extended_polygon: &'a ConvexPolygon,
    /// Target of the swinging sole (its index, position and heading), when
    /// one swings.
    pub swing: Option<crate::stepping::SwingTarget>,
}

impl TaskContext<'_> {
    /// The polygon a balance task asked for.
    pub fn polygon(&self, choice: PolygonChoice) -> &ConvexPolygon {
        match choice {
            PolygonChoice::Support => self.support_polygon,
            PolygonChoice::Extended => self.extended_polygon,
        }
    }
}

/// A task's block of rows inside a level: rows `equality_offset ..` and
/// `inequality_offset ..` belong to it.
pub struct TaskRows<'a> {
    level: &'a mut Level,
    equality_offset: usize,
    inequality_offset: usize,
    nv: usize,
}

impl<'a> TaskRows<'a> {
    pub(crate) fn new(level: &'a mut Level, equality_offset: usize, inequality_offset: usize, nv: usize) -> Self {
        TaskRows { level, equality_offset, inequality_offset, nv }
    }

    /// The rows of a sub-task starting `equality` and `inequality` rows into this block.
    pub fn sub_rows(&mut self, equality: usize, inequality: usize) -> TaskRows<'_> {
        TaskRows {
            level: self.level,
            equality_offset: self.equality_offset + equality,
            inequality_offset: self.inequality_offset + inequality,
            nv: self.nv,
        }
    }

    /// Sets equality row `i` of the task: `jacobian_row · v̇ = target`.
    pub fn set_equality<I: IntoIterator<Item = f64>>(&mut self, i: usize, jacobian_row: I, target: f64) {
        let r = self.equality_offset + i;
        write_row(&mut self.level.equality_matrix, r, jacobian_row, self.nv);
        self.level.equality_target[r] = target;
    }

    /// Sets equality row `i` to a unit row: `v̇[column] = target`.
    pub fn set_unit_equality(&mut self, i: usize, column: usize, target: f64) {
        assert!(column < self.nv, "unit row at column {column} past the {} accelerations", self.nv);
        let r = self.equality_offset + i;
        zero_row(&mut self.level.equality_matrix, r, self.nv);
        self.level.equality_matrix[(r, column)] = 1.0;
        self.level.equality_target[r] = target;
    }

    /// Makes equality row `i` inactive (0 = 0).
    pub fn clear_equality(&mut self, i: usize) {
        let r = self.equality_offset + i;
        let columns = self.level.equality_matrix.ncols();
        zero_row(&mut self.level.equality_matrix, r, columns);
        self.level.equality_target[r] = 0.0;
    }

    /// Sets inequality row `i` of the task: `lower ≤ jacobian_row · v̇ ≤ upper`.
    pub fn set_inequality<I: IntoIterator<Item = f64>>(&mut self, i: usize, jacobian_row: I, lower: f64, upper: f64) {
        let r = self.inequality_offset + i;
        write_row(&mut self.level.inequality_matrix, r, jacobian_row, self.nv);
        self.level.inequality_lower[r] = lower;
        self.level.inequality_upper[r] = upper;
    }

    /// Makes inequality row `i` inactive (−∞ ≤ 0 ≤ ∞).
    pub fn clear_inequality(&mut self, i: usize) {
        let r = self.inequality_offset + i;
        let columns = self.level.inequality_matrix.ncols();
        zero_row(&mut self.level.inequality_matrix, r, columns);
        self.level.inequality_lower[r] = f64::NEG_INFINITY;
        self.level.inequality_upper[r] = f64::INFINITY;
    }
}

/// The entries of row `row` of a matrix stored by columns, in column order
/// (a plain stride, where a row view's iterator is generic over strides).
pub(crate) fn matrix_row(matrix: &nalgebra::DMatrix<f64>, row: usize) -> impl Iterator<Item = f64> + '_ {
    assert!(row < matrix.nrows(), "row {row} of a {}-row matrix", matrix.nrows());
    matrix.as_slice().chunks_exact(matrix.nrows()).map(move |column| column[row])
}

/// Writes the first `columns` entries of row `r` of a matrix stored by
/// columns, by offsets into its storage (one check per entry, where an
/// index by row and column checks both).
fn write_row<I: IntoIterator<Item = f64>>(matrix: &mut nalgebra::DMatrix<f64>, r: usize, values: I, columns: usize) {
    let rows = matrix.nrows();
    assert!(r < rows && columns <= matrix.ncols(), "row {r} of a {rows}-row block");
    let data = matrix.as_mut_slice();
    for (c, value) in values.into_iter().take(columns).enumerate() {
        data[c * rows + r] = value;
    }
}

/// Zeroes the first `columns` entries of row `r` (see [`write_row`]).
fn zero_row(matrix: &mut nalgebra::DMatrix<f64>, r: usize, columns: usize) {
    write_row(matrix, r, std::iter::repeat_n(0.0, columns), columns);
}

/// A task of the stack. `Any` lets the controller reach the concrete type
/// of the tasks it made (a hand task, to give it a new target).
pub trait Task: std::any::Any + Send {
    /// Name for reports and logs.
    fn name(&self) -> &str;
    /// Number of equality rows this task fills (fixed for its life).
    fn equality_rows(&self) -> usize;
    /// Number of inequality rows this task fills (fixed for its life).
    fn inequality_rows(&self) -> usize;
    /// Overwrites every one of its rows for this tick. Must not allocate.
    fn compute(&mut self, context: &TaskContext, rows: &mut TaskRows);
    /// The task's error norm at the last compute (m, rad, ... as the task
    /// defines it), for logs; 0 for inequality tasks that are satisfied.
    fn error_norm(&self) -> f64 {
        0.0
    }
}

/// PD gains of a task: ë* = a_ref − k_p e − k_v ė.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// Stiffness k_p, 1/s².
    pub kp: f64,
    /// Damping k_v, 1/s.
    pub kv: f64,
}

impl Gains {
    /// Critically damped: k_v = 2√k_p, as in the paper.
    pub fn critical(kp: f64) -> Gains {
        Gains { kp, kv: 2.0 * kp.max(0.0).sqrt() }
    }
}

/// A reference trajectory sample: position, velocity, acceleration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference3 {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub acceleration: Vector3<f64>,
}

impl Reference3 {
    /// A fixed point.
    pub fn fixed(position: Vector3<f64>) -> Reference3 {
        Reference3 { position, velocity: Vector3::zeros(), acceleration: Vector3::zeros() }
    }
}

/// A time-varying reference for a 3-D task.
pub trait Trajectory3: Send {
    /// The reference at time t (s).
    fn sample(&self, time: f64) -> Reference3;
}

impl Trajectory3 for Reference3 {
    fn sample(&self, _time: f64) -> Reference3 {
        *self
    }
}

/// A straight line from `from` to `to` between `start` and `start + duration`
/// with a minimum-jerk time law, at rest at both ends.
#[derive(Clone, Copy, Debug)]
pub struct MinimumJerkLine {
    pub from: Vector3<f64>,
    pub to: Vector3<f64>,
    /// s.
    pub start: f64,
    /// s, > 0.
    pub duration: f64,
}

impl Trajectory3 for MinimumJerkLine {
    fn sample(&self, time: f64) -> Reference3 {
        let tau = ((time - self.start) / self.duration).clamp(0.0, 1.0);
        let moving = time > self.start && time < self.start + self.duration;
        let s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
        let ds = if moving { 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / self.duration } else { 0.0 };
        let dds = if moving { 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (self.duration * self.duration) } else { 0.0 };
        let delta = self.to - self.from;
        Reference3 { position: self.from + s * delta, velocity: ds * delta, acceleration: dds * delta }
    }
}

/// Selection of axes (x, y, z) a task acts on.
pub type AxisMask = [bool; 3];
