//! The last level's answer moved inside the rows that do not bind.
//!
//! A least-squares QP whose objective ignores some directions (the last
//! task level ignores the internal contact forces) has a whole face of
//! optima, and the primal method returns the one its steps reach: the
//! ignored components stay where the warm start put them, near the last
//! answer. A row that those components reach joins the working set with
//! a zero multiplier, and nothing ever releases it (only negative
//! multipliers do), so from tick to tick the working set only grows and
//! every later warm start carries rows that constrain nothing the level
//! cares about. After the optimum this step moves z, in the directions
//! the objective and the binding rows do not see, halfway from those
//! rows to the nearest bound ahead, and lets them go: the objective's
//! value is the same (M d = 0), every binding row stays at its bound, and
//! every row stays met, so z is still an optimum, with a working set that
//! holds the rows that bind (and those the step could not leave).

use super::row_state::{Bound, Role, RowState};
use super::{dense, slopes_along, ActiveSet, Space};

/// Rounds of the direction: a row it cannot move inward is kept at its
/// bound and the direction taken again without it.
const ROUNDS: usize = 3;
/// Rank cut-off of the stacked unit objective rows and binding normals.
const RANK: f64 = 1e-9;
/// A row moves inward if its rate along the unit direction exceeds this.
const INWARD: f64 = 1e-9;

/// Scratch of [`ActiveSet::centre`], sized at construction.
pub(super) struct CentreWork {
    /// The stacked unit rows (objective rows, then kept normals), one
    /// column of length n each, up to `objective_rows + total_rows`.
    factor: Vec<f64>,
    tau: Vec<f64>,
    permutation: Vec<usize>,
    /// The direction d, length n (the QP's coordinates).
    direction: Vec<f64>,
    /// Per listed row: kept at its bound by the step.
    kept: Vec<bool>,
}

impl CentreWork {
    /// For z ∈ Rⁿ, objectives of at most `objective_rows` rows and at most
    /// `total_rows` listed rows.
    pub(super) fn new(n: usize, objective_rows: usize, total_rows: usize) -> Self {
        let stacked = objective_rows + total_rows;
        Self {
            factor: vec![0.0; n * stacked],
            tau: vec![0.0; stacked.max(n)],
            permutation: vec![0; stacked],
            direction: vec![0.0; n],
            kept: vec![false; total_rows],
        }
    }
}

impl ActiveSet {
    /// The step of the module docs, at the optimum of the primal method
    /// with `k` factored working rows and their multipliers in
    /// `face.lambda`. Does nothing with soft rows active, when every
    /// working row binds, or when nothing bounds the step.
    pub(super) fn centre(&mut self, space: &Space, k: usize) {
        if k == 0 || k != self.working.hard.len() || !self.working.soft.is_empty() {
            return;
        }
        let count = self.list.rows.len();
        let threshold = self.binding_threshold(space.columns);
        self.centre.kept[..count].fill(false);
        for position in 0..k {
            let i = self.working.hard[position];
            self.centre.kept[i] = self.face.lambda[position] * self.list.normal_norms[i] > threshold;
        }
        for _ in 0..ROUNDS {
            if self.working.hard[..k].iter().all(|&i| self.centre.kept[i]) {
                return;
            }
            self.centring_direction(space.columns, k);
            if self.keep_rows_not_moving_inward(space.columns, k) {
                continue;
            }
            self.step_halfway(space, k);
            return;
        }
    }

    /// d = the projection of Σ ±nᵢ/‖nᵢ‖ over the working rows not kept
    /// (signed inward) on the null space of the objective rows and the
    /// kept rows' normals, into `centre.direction`.
    fn centring_direction(&mut self, columns: usize, k: usize) {
        let n = self.n;
        let m = self.objective.rows;
        let work = &mut self.centre;
        let mut stacked = 0;
        for row in 0..m {
            let target = &mut work.factor[stacked * columns..(stacked + 1) * columns];
            for (column, entry) in target.iter_mut().enumerate() {
                *entry = self.objective.matrix[row + column * m];
            }
            let norm = dense::dot(target, target).sqrt();
            if norm > 0.0 {
                target.iter_mut().for_each(|entry| *entry /= norm);
                stacked += 1;
            }
        }
        let direction = &mut work.direction[..columns];
        direction.fill(0.0);
        for &i in &self.working.hard[..k] {
            let normal = &self.list.normals[i * n..i * n + columns];
            let norm = self.list.normal_norms[i];
            if norm == 0.0 {
                continue;
            }
            if work.kept[i] {
                let target = &mut work.factor[stacked * columns..(stacked + 1) * columns];
                for (entry, value) in target.iter_mut().zip(normal) {
                    *entry = value / norm;
                }
                stacked += 1;
            } else {
                let sign = inward_sign(self.list.state[i]);
                for (entry, value) in direction.iter_mut().zip(normal) {
                    *entry += sign * value / norm;
                }
            }
        }
        let rank = dense::householder_qr(
            &mut work.factor,
            columns,
            columns,
            stacked,
            true,
            RANK,
            &mut work.permutation,
            &mut work.tau,
        );
        // d = (I − Q₁Q₁ᵀ) g: Qᵀ g, its leading `rank` entries zeroed, Q again.
        for step in 0..rank {
            let tail = &work.factor[step * columns + step + 1..(step + 1) * columns];
            dense::apply_reflector(tail, work.tau[step], &mut direction[step..]);
        }
        direction[..rank].fill(0.0);
        for step in (0..rank).rev() {
            let tail = &work.factor[step * columns + step + 1..(step + 1) * columns];
            dense::apply_reflector(tail, work.tau[step], &mut direction[step..]);
        }
    }

    /// Keeps every working row that the direction does not move inward.
    /// Returns whether it kept any (the direction must then be taken
    /// again).
    fn keep_rows_not_moving_inward(&mut self, columns: usize, k: usize) -> bool {
        let n = self.n;
        let direction = &self.centre.direction[..columns];
        let length = dense::dot(direction, direction).sqrt();
        let mut kept_any = false;
        for &i in &self.working.hard[..k] {
            if self.centre.kept[i] {
                continue;
            }
            let normal = &self.list.normals[i * n..i * n + columns];
            let norm = self.list.normal_norms[i];
            let rate = inward_sign(self.list.state[i]) * dense::dot(normal, direction);
            // Not clearly inward, NaN included: the row stays.
            if rate.partial_cmp(&(INWARD * norm * length)) != Some(std::cmp::Ordering::Greater) {
                self.centre.kept[i] = true;
                kept_any = true;
            }
        }
        kept_any
    }

    /// Half the longest step along the direction that keeps every free
    /// row and every row to be released inside its bounds; the rows not
    /// kept leave the working set. Nothing moves if no row bounds the step.
    fn step_halfway(&mut self, space: &Space, k: usize) {
        let n = self.n;
        let columns = space.columns;
        let count = self.list.rows.len();
        if !self.values_at_x {
            self.refresh_values(space);
        }
        slopes_along(&mut self.list, &mut self.dx[..n], space, &self.centre.direction[..columns]);
        let mut longest = f64::INFINITY;
        for i in 0..count {
            let row = &self.list.rows[i];
            let moves = match self.list.state[i] {
                RowState::Free | RowState::Ignored => true,
                RowState::Active(_) => !self.centre.kept[i],
            };
            if !moves || row.role != Role::Hard {
                continue;
            }
            let (slope, value) = (self.list.slopes[i], self.list.values[i]);
            let ratio = if slope > 0.0 && row.upper.is_finite() {
                (row.upper - value) / slope
            } else if slope < 0.0 && row.lower.is_finite() {
                (row.lower - value) / slope
            } else {
                continue;
            };
            longest = longest.min(ratio.max(0.0));
        }
        if !longest.is_finite() || longest == 0.0 {
            return;
        }
        self.release_not_kept(k);
        let alpha = 0.5 * longest;
        for (value, step) in self.z[..columns].iter_mut().zip(&self.centre.direction[..columns]) {
            *value += alpha * step;
        }
        for (value, slope) in self.list.values[..count].iter_mut().zip(&self.list.slopes) {
            *value += alpha * slope;
        }
        self.values_at_x = false;
    }

    /// Drops the working rows not kept, with their multipliers, so that
    /// the remaining rows and `face.lambda` stay aligned.
    fn release_not_kept(&mut self, k: usize) {
        let mut kept = 0;
        for position in 0..k {
            let i = self.working.hard[position];
            if self.centre.kept[i] {
                self.working.hard[kept] = i;
                self.face.lambda[kept] = self.face.lambda[position];
                kept += 1;
            } else {
                self.list.state[i] = RowState::Free;
            }
        }
        self.working.hard.truncate(kept);
        self.working.factored = kept;
        self.working.changed_from = 0;
    }
}

/// +1 for a row at its lower bound (inward is up), −1 at its upper one.
fn inward_sign(state: RowState) -> f64 {
    if state == RowState::Active(Bound::Upper) {
        -1.0
    } else {
        1.0
    }
}
