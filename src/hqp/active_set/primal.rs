//! The primal active-set method on the least-squares form,
//! `min ½‖M z − t‖² + ½ Σ_soft w²`: from a feasible start it steps to the
//! optimum of the current face (working rows at their bounds, active soft
//! rows as extra least-squares rows), adds the first row that blocks the
//! step, and releases the row with the most negative multiplier at a face
//! optimum.

use super::row_state::{Bound, Role, RowHint, RowState};
use super::{dense, slopes_along, ActiveSet, Limits, Outcome, Space};
use super::triangle_face::Triangle;

/// A row's change along a direction is ignored below this fraction of
/// ‖c‖·‖d‖ (it cannot block a step).
const DIRECTION: f64 = 1e-12;
/// Multipliers within this fraction of the gradient scale count as ≥ 0.
const MULTIPLIER: f64 = 1e-10;
/// A primal step shorter than this (relative to 1 + ‖z‖) is zero.
const STEP: f64 = 1e-14;
/// A working row binds for certain when its multiplier exceeds this
/// fraction of the gradient scale: far above round-off (`MULTIPLIER`), so
/// that a row whose true multiplier is zero is never taken for one.
const BINDING: f64 = 1e-6;
/// Iterations (crash rounds included) after which a walk switches the
/// working set's QR to the explicit form (see the `updated_qr` module).
/// Most QPs end in their crash's first rounds and never form Q, whose cost
/// is that of a few iterations in the compact form; the value is measured
/// (docs/experiments/hqp-instruction-counts.md).
const EXPLICIT_AFTER: u32 = 4;

/// `½‖M z − t‖²`, the primal method's objective.
pub(super) struct Objective {
    pub(super) max_rows: usize,
    /// M (rows × columns, leading dimension rows).
    pub(super) matrix: Vec<f64>,
    pub(super) target: Vec<f64>,
    pub(super) rows: usize,
    /// Columns `width..` of M are zero (a level's objective `[T 0]` has
    /// its rank's columns only), so products with M stop there.
    pub(super) width: usize,
    /// M's first `width` columns are a square triangle with a nonzero
    /// diagonal (a level's factor T, or the minimum-norm level's I).
    pub(super) triangle: Option<Triangle>,
}

impl Objective {
    /// Room for `max_rows` rows over at most n coordinates.
    pub(super) fn new(n: usize, max_rows: usize) -> Self {
        Self {
            max_rows,
            matrix: vec![0.0; max_rows * n],
            target: vec![0.0; max_rows],
            rows: 0,
            width: 0,
            triangle: None,
        }
    }

    /// Sets [`width`](Self::width) for M of `columns` columns: one past its
    /// last column with a nonzero.
    fn find_width(&mut self, columns: usize) {
        let rows = self.rows;
        self.width = (0..columns)
            .rev()
            .find(|&column| self.matrix[column * rows..(column + 1) * rows].iter().any(|&v| v != 0.0))
            .map_or(0, |last| last + 1);
        self.triangle = self.find_triangle();
    }

    /// Which triangle holds M's nonzeros, when M is `rows × rows` up to
    /// its zero columns and its diagonal has no zero.
    fn find_triangle(&self) -> Option<Triangle> {
        let size = self.rows;
        if size == 0 || self.width != size {
            return None;
        }
        let entry = |row: usize, column: usize| self.matrix[row + column * size];
        if (0..size).any(|i| entry(i, i) == 0.0) {
            return None;
        }
        let upper_zero = (0..size).all(|column| (0..column).all(|row| entry(row, column) == 0.0));
        if upper_zero {
            return Some(Triangle::Lower);
        }
        let lower_zero = (0..size).all(|column| (column + 1..size).all(|row| entry(row, column) == 0.0));
        lower_zero.then_some(Triangle::Upper)
    }
}

impl ActiveSet {
    /// `min ½‖M z − t‖² + ½ Σ_soft w²` (M, t from
    /// [`objective_mut`](Self::objective_mut)) subject to the listed rows;
    /// z = 0 must meet every hard row. On success the optimum x is in
    /// [`solution`](Self::solution).
    ///
    /// With hints, the solve first jumps to the optimum of the hinted face
    /// (the crash, see [`crash`](Self::crash)); otherwise, or if that point
    /// cannot be made feasible, it starts at z = 0.
    pub(crate) fn solve_least_squares(&mut self, space: &Space, limits: &Limits) -> Outcome {
        let columns = space.columns;
        let count = self.list.rows.len();
        self.reset(space);
        self.objective.find_width(columns);
        self.list.base_values[..count].copy_from_slice(&self.list.values[..count]);
        let mut iterations: u32 = 0;
        let hinted = self.list.rows.iter().any(|row| row.hint != RowHint::Free);
        let crashed = hinted && self.crash(space, &mut iterations);
        if !crashed {
            self.cold_start(space);
        }
        // After a crash the working set is factored and z is on its face
        // optimum: go straight to the multipliers. A crash that lands on a
        // vertex has many negative multipliers there, but releasing them
        // all at once lets the walk add most of them back one per
        // iteration: the worst one leaves, as at any face optimum.
        let mut on_optimum = crashed;
        let mut k = self.working.hard.len();
        loop {
            if on_optimum {
                on_optimum = false;
                let Some(position) = self.worst_multiplier(columns, k) else {
                    break;
                };
                self.release(position, k);
                continue;
            }
            iterations += 1;
            if iterations > limits.max_iterations {
                return Outcome::failed(iterations);
            }
            if !self.working.explicit && iterations > EXPLICIT_AFTER {
                self.working.make_explicit(columns);
                self.face.invalidate();
            }
            k = self.factor_working(columns);
            if !self.face_step(columns, k) {
                return Outcome::failed(iterations);
            }
            if let Some((i, side)) = self.step_towards_face_optimum(space) {
                self.activate(space, i, side);
                continue;
            }
            // On the face optimum: check the multipliers.
            match self.worst_multiplier(columns, k) {
                None => break,
                Some(position) => self.release(position, k),
            }
        }
        if space.centre {
            self.centre(space, k);
        }
        self.finish_optimal(space, iterations)
    }

    /// Moves z along the face step as far as the free rows allow and
    /// returns the row (and bound) that stops it short, if one does; None
    /// means z is now at the face optimum.
    fn step_towards_face_optimum(&mut self, space: &Space) -> Option<(usize, Bound)> {
        let n = self.n;
        let columns = space.columns;
        let count = self.list.rows.len();
        let step_norm = dense::dot(&self.face.step[..columns], &self.face.step[..columns]).sqrt();
        let z_norm = dense::dot(&self.z[..columns], &self.z[..columns]).sqrt();
        if step_norm > STEP * (1.0 + z_norm) {
            slopes_along(
                &mut self.list,
                &mut self.dx[..n],
                space,
                &self.face.step[..columns],
            );
            let dx_norm = dense::dot(&self.dx[..n], &self.dx[..n]).sqrt();
            let (alpha, blocking) = self.ratio_test(dx_norm);
            for (value, step) in self.z[..columns].iter_mut().zip(&self.face.step[..columns]) {
                *value += alpha * step;
            }
            self.values_at_x = false;
            for (value, slope) in self.list.values[..count].iter_mut().zip(&self.list.slopes) {
                *value += alpha * slope;
            }
            return blocking;
        }
        None
    }

    /// The fraction α ≤ 1 of the step (its x-space length `dx_norm`, row
    /// slopes in `slopes`) that keeps every free row within its bounds, and
    /// the first row that would leave them.
    fn ratio_test(&self, dx_norm: f64) -> (f64, Option<(usize, Bound)>) {
        let mut alpha = 1.0;
        let mut blocking = None;
        for i in 0..self.list.rows.len() {
            if self.list.state[i] != RowState::Free {
                continue;
            }
            let row = &self.list.rows[i];
            let slope = self.list.slopes[i];
            let guard = DIRECTION * row.norm * dx_norm;
            let value = self.list.values[i];
            let (ratio, side) = if slope > guard && row.upper.is_finite() {
                ((row.upper - value) / slope, Bound::Upper)
            } else if slope < -guard && row.lower.is_finite() {
                ((row.lower - value) / slope, Bound::Lower)
            } else {
                continue;
            };
            let ratio = ratio.max(0.0);
            if ratio < alpha {
                alpha = ratio;
                blocking = Some((i, side));
            }
        }
        (alpha, blocking)
    }

    /// Puts row `i` into the working set at `side` (hard rows) or makes it
    /// an active soft row.
    pub(super) fn activate(&mut self, space: &Space, i: usize, side: Bound) {
        self.list.project(space, i);
        self.list.state[i] = RowState::Active(side);
        if self.list.rows[i].role == Role::Soft {
            self.working.soft.push(i);
        } else {
            self.working.hard.push(i);
        }
    }

    /// Primal start at z = 0: violated soft rows active, hinted hard rows
    /// that are tight at z = 0 in the working set.
    fn cold_start(&mut self, space: &Space) {
        let count = self.list.rows.len();
        self.z[..space.columns].fill(0.0);
        self.list.values[..count].copy_from_slice(&self.list.base_values[..count]);
        self.values_at_x = false;
        self.list.state[..count].fill(RowState::Free);
        self.working.clear();
        for i in 0..count {
            let row = self.list.rows[i];
            let value = self.list.values[i];
            match row.role {
                Role::Soft => {
                    if value > row.upper {
                        self.activate(space, i, Bound::Upper);
                    } else if value < row.lower {
                        self.activate(space, i, Bound::Lower);
                    }
                }
                Role::Hard => {
                    if row.hint == RowHint::Free {
                        continue;
                    }
                    if value >= row.upper - row.tight {
                        self.activate(space, i, Bound::Upper);
                    } else if value <= row.lower + row.tight {
                        self.activate(space, i, Bound::Lower);
                    }
                }
            }
        }
    }

    /// Multipliers at the current face optimum. Returns the working
    /// position (hard rows: `0..k`, soft rows: `k + index`) of the most
    /// negative one below tolerance, or None at the optimum.
    fn worst_multiplier(&mut self, columns: usize, k: usize) -> Option<usize> {
        let n = self.n;
        let m = self.objective.rows;
        let width = self.objective.width;
        // Gradient of the objective: Mᵀ(M z − t) + Σ_soft g (c·x − bound).
        // M's zero columns add exact zeros to the sums: skipped, the same
        // bits.
        for row in 0..m {
            let mut product = -self.objective.target[row];
            for column in 0..width {
                product += self.objective.matrix[row + column * m] * self.z[column];
            }
            self.face.scratch[row] = product;
        }
        let gradient = &mut self.face.gradient[..columns];
        for (column, entry) in gradient.iter_mut().enumerate().take(width) {
            *entry = dense::dot(
                &self.objective.matrix[column * m..(column + 1) * m],
                &self.face.scratch[..m],
            );
        }
        gradient[width..].fill(0.0);
        let mut worst = None;
        let mut worst_value = 0.0;
        let mut scale: f64 = 0.0;
        for (offset, &i) in self.working.soft.iter().enumerate() {
            let row = self.list.rows[i];
            let value = self.list.values[i];
            // The soft row's gradient term (c·x − bound) g, and its
            // multiplier: the excess over the bound, ≥ 0 while violated.
            let (signed, excess) = if self.list.state[i] == RowState::Active(Bound::Upper) {
                (value - row.upper, value - row.upper)
            } else {
                (value - row.lower, row.lower - value)
            };
            for (entry, normal) in gradient
                .iter_mut()
                .zip(&self.list.normals[i * n..i * n + columns])
            {
                *entry += signed * normal;
            }
            let scaled = excess * self.list.normal_norms[i];
            scale = scale.max(scaled.abs());
            if scaled < worst_value {
                worst_value = scaled;
                worst = Some(k + offset);
            }
        }
        scale = scale.max(dense::dot(gradient, gradient).sqrt());
        // Hard multipliers: λ = R⁻¹ Q₁ᵀ (−g).
        let work = &mut self.face.lambda[..columns];
        for (value, entry) in work.iter_mut().zip(gradient.iter()) {
            *value = -entry;
        }
        self.working.coefficients(columns, k, work);
        for (value, &i) in work[..k].iter().zip(&self.working.hard) {
            scale = scale.max((value * self.list.normal_norms[i]).abs());
        }
        let tolerance = MULTIPLIER * scale;
        self.face.multiplier_tolerance = tolerance;
        for (position, (value, &i)) in work[..k].iter().zip(&self.working.hard).enumerate() {
            let scaled = value * self.list.normal_norms[i];
            if scaled < worst_value {
                worst_value = scaled;
                worst = Some(position);
            }
        }
        if worst_value < -tolerance {
            worst
        } else {
            None
        }
    }

    /// The hard working rows (list indices) whose multipliers at the optimum
    /// of the last [`solve_least_squares`](Self::solve_least_squares) (over
    /// `columns` coordinates) are
    /// clearly positive. Every optimum of that QP has them at their bound:
    /// the objective is strictly convex in its residual, so its optimal set
    /// is the feasible set with the residual fixed, and at any optimum the
    /// KKT multipliers of the one found make each such row's move zero.
    ///
    /// The threshold is relative to the larger of the gradient scale at the
    /// optimum and ‖M‖(‖t‖ + ‖M‖‖z‖), the scale of the gradient's terms: an
    /// optimum with zero residual has a zero gradient, and its multipliers
    /// are round-off.
    pub(crate) fn binding_rows(&self, columns: usize) -> impl Iterator<Item = usize> + '_ {
        let k = self.working.factored.min(self.working.hard.len());
        let threshold = self.binding_threshold(columns);
        self.working.hard[..k]
            .iter()
            .zip(&self.face.lambda[..k])
            .filter(move |&(&i, &lambda)| threshold > 0.0 && lambda * self.list.normal_norms[i] > threshold)
            .map(|(&i, _)| i)
    }

    /// The multiplier (times the row's norm) above which a working row
    /// binds, see [`binding_rows`](Self::binding_rows).
    pub(super) fn binding_threshold(&self, columns: usize) -> f64 {
        let rows = self.objective.rows;
        let matrix = &self.objective.matrix[..rows * columns];
        let target = &self.objective.target[..rows];
        let z = &self.z[..columns];
        let matrix_norm = dense::dot(matrix, matrix).sqrt();
        let terms = matrix_norm * (dense::dot(target, target).sqrt() + matrix_norm * dense::dot(z, z).sqrt());
        let scale = (self.face.multiplier_tolerance / MULTIPLIER).max(terms);
        BINDING * scale
    }

    /// Releases working position `position` (see
    /// [`worst_multiplier`](Self::worst_multiplier)).
    fn release(&mut self, position: usize, k: usize) {
        self.list.restore_ignored();
        if position < k {
            let i = self.working.remove_hard(position);
            self.list.state[i] = RowState::Free;
            return;
        }
        let i = self.working.soft.remove(position - k);
        let row = self.list.rows[i];
        let value = self.list.values[i];
        // A soft row leaving one bound may sit beyond the other one: its
        // slack then switches sides (a feasible descent step in (z, w)).
        if value > row.upper {
            self.list.state[i] = RowState::Active(Bound::Upper);
            self.working.soft.push(i);
        } else if value < row.lower {
            self.list.state[i] = RowState::Active(Bound::Lower);
            self.working.soft.push(i);
        } else {
            self.list.state[i] = RowState::Free;
        }
    }
}
