//! The Goldfarb–Idnani dual active-set method for `min ½‖z‖²` (H = I, as
//! eiquadprog): it starts at the unconstrained minimum z = 0 and adds
//! violated rows one at a time, dropping active rows whose multipliers
//! reach zero on the way, so it needs no feasible start and proves
//! infeasibility when there is no feasible point.

use super::row_state::{Bound, RowHint, RowState};
use super::{dense, slopes_along, ActiveSet, Limits, Outcome, Space, Status, DEPENDENCE};

/// The factorisation of the active normals N = J₁ R.
pub(super) struct DualFactors {
    /// J (columns × columns): orthogonal; its first q columns span the
    /// active normals.
    j: OrthogonalFactor,
    /// R (q × q upper triangular, leading dimension columns).
    r: Vec<f64>,
    /// `d = Jᵀ n` of the row being added.
    d: Vec<f64>,
    /// Primal step direction (z-space).
    direction: Vec<f64>,
    /// Change of the active multipliers per unit step, `R⁻¹ d₁`.
    rates: Vec<f64>,
    multipliers: Vec<f64>,
    /// Listed rows in the active set, in the order of the columns of R.
    active: Vec<usize>,
    /// Listed rows with a hint, in list order: the rows of the warm phase.
    hinted: Vec<usize>,
}

impl DualFactors {
    /// Buffers for at most n coordinates and `total_rows` listed rows.
    pub(super) fn new(n: usize, total_rows: usize) -> Self {
        Self {
            j: OrthogonalFactor { entries: vec![0.0; n * n], start: vec![0; n] },
            r: vec![0.0; n * n],
            d: vec![0.0; n],
            direction: vec![0.0; n],
            rates: vec![0.0; n],
            multipliers: vec![0.0; n + 1],
            active: Vec::with_capacity(n + 1),
            hinted: Vec::with_capacity(total_rows),
        }
    }
}

/// A free row that the current point violates.
#[derive(Clone, Copy, Debug)]
struct Violation {
    /// List index.
    row: usize,
    /// The bound to activate.
    side: Bound,
    /// How far past that bound the row is (> 0, row units).
    amount: f64,
}

/// How the addition of one violated row ended.
enum Addition {
    /// The row joined the active set, or was set aside as met at a
    /// degenerate vertex.
    Done,
    /// No point meets the row and the active rows together.
    Infeasible,
    /// Iteration limit or numerical trouble.
    Failed,
}

impl ActiveSet {
    /// `min ½‖z‖²` over the space's coordinates subject to every listed
    /// row (all must be [`Role::Hard`](super::Role::Hard)). On success the
    /// optimum x is in [`solution`](Self::solution).
    ///
    /// Rows with a hint are considered first (their projected normals are
    /// computed up front and their values updated cheaply); once they all
    /// hold, every row is checked.
    pub(crate) fn solve_proximal(&mut self, space: &Space, limits: &Limits) -> Outcome {
        let columns = space.columns;
        let count = self.list.rows.len();
        self.reset(space);
        self.dual.active.clear();
        self.dual.j.reset(columns);
        self.dual.hinted.clear();
        for i in 0..count {
            if self.list.rows[i].hint != RowHint::Free {
                self.list.project(space, i);
                self.dual.hinted.push(i);
            }
        }
        let mut warm_phase = !self.dual.hinted.is_empty();
        let mut iterations: u32 = 0;
        loop {
            let Some(violation) = self.most_violated(warm_phase) else {
                if warm_phase {
                    // Every warm row holds: check all rows from here on.
                    warm_phase = false;
                    self.refresh_values(space);
                    continue;
                }
                break;
            };
            iterations += 1;
            if iterations > limits.max_iterations {
                return Outcome::failed(iterations);
            }
            let p = violation.row;
            self.list.project(space, p);
            let norm = self.list.normal_norms[p];
            if norm.is_nan() || norm <= limits.rank_tolerance * self.list.rows[p].norm {
                // z cannot move this row: a violation within the margin is
                // round-off, a larger one makes the QP infeasible.
                if violation.amount <= self.list.rows[p].margin {
                    self.list.state[p] = RowState::Ignored;
                    continue;
                }
                return Outcome {
                    status: Status::Infeasible,
                    iterations,
                };
            }
            match self.add_violated(space, violation, warm_phase, limits, &mut iterations) {
                Addition::Done => {}
                Addition::Infeasible => {
                    return Outcome {
                        status: Status::Infeasible,
                        iterations,
                    }
                }
                Addition::Failed => return Outcome::failed(iterations),
            }
        }
        self.finish_optimal(space, iterations)
    }

    /// Steps z towards meeting the violated row, dropping every active row
    /// whose multiplier reaches zero on the way (each drop counts as an
    /// iteration), until the row is met and joins the active set. A row
    /// whose normal depends on the active ones is set aside if it is met
    /// within its margin, and makes the QP infeasible otherwise.
    fn add_violated(
        &mut self,
        space: &Space,
        violation: Violation,
        warm_phase: bool,
        limits: &Limits,
        iterations: &mut u32,
    ) -> Addition {
        let columns = space.columns;
        let p = violation.row;
        let norm = self.list.normal_norms[p];
        let margin = self.list.rows[p].margin;
        let sign = if violation.side == Bound::Lower {
            1.0
        } else {
            -1.0
        };
        // Violation as a negative slack of `sign · c·x ≥ sign · bound`.
        let mut slack = -violation.amount;
        let mut added = 0.0;
        loop {
            let q = self.dual.active.len();
            let tail = self.step_directions(p, sign, columns);
            let (partial, blocking) = self.largest_dual_step(q);
            let dependent = tail.is_nan() || tail <= (DEPENDENCE * norm) * (DEPENDENCE * norm);
            if dependent && added == 0.0 && -slack <= margin {
                // A degenerate vertex: the row depends on the active
                // ones and is met within its margin. Later steps keep
                // it where it is (they are orthogonal to the active
                // normals) until a row leaves the active set.
                self.list.state[p] = RowState::Ignored;
                return Addition::Done;
            }
            let full = if dependent {
                f64::INFINITY
            } else {
                -slack / tail
            };
            let t = partial.min(full);
            if !t.is_finite() {
                if t.is_nan() {
                    return Addition::Failed;
                }
                if -slack <= margin {
                    // As above, after partial steps gave the row the
                    // multiplier `added`: its normal is Σ r_k n_k, so
                    // that multiplier moves onto the active rows,
                    // which keeps z = Σ u_k n_k.
                    for k in 0..q {
                        self.dual.multipliers[k] += added * self.dual.rates[k];
                    }
                    if self.dual.multipliers[..q].iter().any(|&u| u < 0.0) {
                        return Addition::Failed;
                    }
                    self.list.state[p] = RowState::Ignored;
                    return Addition::Done;
                }
                return Addition::Infeasible;
            }
            for k in 0..q {
                self.dual.multipliers[k] -= t * self.dual.rates[k];
            }
            added += t;
            if !dependent {
                for (value, step) in self.z[..columns]
                    .iter_mut()
                    .zip(&self.dual.direction[..columns])
                {
                    *value += t * step;
                }
                slack += t * tail;
                self.advance_values(space, t, warm_phase);
                if full <= partial {
                    if !self.add_active(p, violation.side, added, columns) {
                        return Addition::Failed;
                    }
                    return Addition::Done;
                }
            }
            self.drop_active(blocking, columns);
            *iterations += 1;
            if *iterations > limits.max_iterations {
                return Addition::Failed;
            }
        }
    }

    /// For adding row `p` (normal times `sign`): `d = Jᵀ n`, the primal
    /// direction `J₂ d₂` and the multiplier rates `R⁻¹ d₁`. Returns ‖d₂‖².
    fn step_directions(&mut self, p: usize, sign: f64, columns: usize) -> f64 {
        let n = self.n;
        let q = self.dual.active.len();
        let normal = &self.list.normals[p * n..p * n + columns];
        for column in 0..columns {
            self.dual.d[column] = sign * self.dual.j.column_dot(columns, column, normal);
        }
        let direction = &mut self.dual.direction[..columns];
        direction.fill(0.0);
        let mut tail = 0.0;
        for column in q..columns {
            let factor = self.dual.d[column];
            tail += factor * factor;
            if factor != 0.0 {
                self.dual.j.add_column(columns, column, factor, direction);
            }
        }
        self.dual.rates[..q].copy_from_slice(&self.dual.d[..q]);
        dense::solve_upper(&self.dual.r, columns, q, &mut self.dual.rates[..q]);
        tail
    }

    /// The longest step before an active multiplier reaches zero, and the
    /// active position that blocks it (∞ and `usize::MAX` if none does).
    fn largest_dual_step(&self, q: usize) -> (f64, usize) {
        let mut partial = f64::INFINITY;
        let mut blocking = usize::MAX;
        for k in 0..q {
            let rate = self.dual.rates[k];
            if rate > 0.0 {
                let ratio = self.dual.multipliers[k] / rate;
                if ratio < partial {
                    partial = ratio;
                    blocking = k;
                }
            }
        }
        (partial, blocking)
    }

    /// Updates the row values after a step `t` along the primal direction:
    /// in the warm phase only the hinted rows, the only ones projected then
    /// (the others are not looked at until every row is refreshed), else
    /// all of them.
    fn advance_values(&mut self, space: &Space, t: f64, warm_phase: bool) {
        let n = self.n;
        let columns = space.columns;
        let count = self.list.rows.len();
        self.values_at_x = false;
        if warm_phase {
            for &i in &self.dual.hinted {
                let change = dense::dot(
                    &self.list.normals[i * n..i * n + columns],
                    &self.dual.direction[..columns],
                );
                self.list.values[i] += t * change;
            }
        } else {
            slopes_along(
                &mut self.list,
                &mut self.dx[..n],
                space,
                &self.dual.direction[..columns],
            );
            for (value, slope) in self.list.values[..count].iter_mut().zip(&self.list.slopes) {
                *value += t * slope;
            }
        }
    }

    /// The free row with the largest violation relative to its norm
    /// (hinted rows only in the warm phase).
    fn most_violated(&self, warm_only: bool) -> Option<Violation> {
        if warm_only {
            self.most_violated_of(self.dual.hinted.iter().copied())
        } else {
            self.most_violated_of(0..self.list.rows.len())
        }
    }

    /// [`most_violated`](Self::most_violated) among `candidates`, listed
    /// in increasing order (the first of equal scores wins).
    fn most_violated_of(&self, candidates: impl Iterator<Item = usize>) -> Option<Violation> {
        let mut best: Option<Violation> = None;
        let mut best_score = 0.0;
        for i in candidates {
            let row = &self.list.rows[i];
            if self.list.state[i] != RowState::Free {
                continue;
            }
            let value = self.list.values[i];
            let (side, amount) = if value < row.lower {
                (Bound::Lower, row.lower - value)
            } else if value > row.upper {
                (Bound::Upper, value - row.upper)
            } else {
                continue;
            };
            if amount.is_nan() || amount <= row.tolerance {
                continue;
            }
            let score = amount / row.norm.max(f64::MIN_POSITIVE);
            if score > best_score {
                best_score = score;
                best = Some(Violation {
                    row: i,
                    side,
                    amount,
                });
            }
        }
        best
    }

    /// Adds row `p` at `side` with `multiplier`, its `d = Jᵀ n` in
    /// `dual.d`: rotates d₂ onto its first entry (updating J) and appends
    /// the column to R.
    fn add_active(&mut self, p: usize, side: Bound, multiplier: f64, columns: usize) -> bool {
        let q = self.dual.active.len();
        if q >= columns {
            return false;
        }
        for column in (q + 1..columns).rev() {
            let (a, b) = (self.dual.d[column - 1], self.dual.d[column]);
            if b == 0.0 {
                continue;
            }
            let h = (a * a + b * b).sqrt();
            let (cosine, sine) = (a / h, b / h);
            self.dual.d[column - 1] = h;
            self.dual.d[column] = 0.0;
            self.dual.j.rotate(columns, column - 1, column, cosine, sine);
        }
        if self.dual.d[q] == 0.0 || !self.dual.d[q].is_finite() {
            return false;
        }
        for row in 0..=q {
            self.dual.r[row + q * columns] = self.dual.d[row];
        }
        self.dual.active.push(p);
        self.dual.multipliers[q] = multiplier;
        self.list.state[p] = RowState::Active(side);
        true
    }

    /// Removes active constraint `k` and restores R to triangular form.
    fn drop_active(&mut self, k: usize, columns: usize) {
        self.list.restore_ignored();
        let q = self.dual.active.len();
        let removed = self.dual.active.remove(k);
        self.list.state[removed] = RowState::Free;
        self.dual.multipliers.copy_within(k + 1..q, k);
        let DualFactors { r, j, .. } = &mut self.dual;
        dense::delete_triangular_column(r, columns, q, k, |position, cosine, sine| {
            j.rotate(columns, position, position + 1, cosine, sine);
        });
    }
}

/// The dual method's J, column-major with leading dimension `columns`,
/// stored from each column's first possible nonzero on. J starts as the
/// identity and its columns mix only by plane rotations, so a column's
/// nonzeros start at the earliest start of the columns it was rotated
/// with: after q additions column c ≥ q starts near row c − q, and the
/// rows above are neither written nor multiplied.
struct OrthogonalFactor {
    entries: Vec<f64>,
    /// First row of each column that may be nonzero.
    start: Vec<usize>,
}

/// The multiple of 8 at or before `row`: a `dense::dot` from there puts
/// every entry in the lane it takes in a dot over the whole column, so a
/// dot that skips the leading zeros is the same to the bit.
fn aligned(row: usize) -> usize {
    row & !7
}

impl OrthogonalFactor {
    /// J = I over `columns` coordinates. Each column is written from the
    /// multiple of 8 before its diagonal on; the rows above are never read
    /// (a rotation that reaches them zeroes them first).
    fn reset(&mut self, columns: usize) {
        for column in 0..columns {
            self.start[column] = column;
            let entries = &mut self.entries[column * columns..(column + 1) * columns];
            entries[aligned(column)..].fill(0.0);
            entries[column] = 1.0;
        }
    }

    /// `J[:, column] · v`, `v` of length `columns`.
    fn column_dot(&self, columns: usize, column: usize, v: &[f64]) -> f64 {
        let first = aligned(self.start[column]);
        dense::dot(&self.entries[column * columns + first..(column + 1) * columns], &v[first..columns])
    }

    /// `target += factor · J[:, column]`, `target` of length `columns`.
    fn add_column(&self, columns: usize, column: usize, factor: f64, target: &mut [f64]) {
        let first = self.start[column];
        let source = &self.entries[column * columns + first..(column + 1) * columns];
        dense::axpy(factor, source, &mut target[first..columns]);
    }

    /// Rotates columns `a < b`: `(a, b) ← (c·a + s·b, −s·a + c·b)`, over
    /// the rows where either may be nonzero.
    fn rotate(&mut self, columns: usize, a: usize, b: usize, cosine: f64, sine: f64) {
        let first = self.start[a].min(self.start[b]);
        for column in [a, b] {
            let start = self.start[column];
            if first < start {
                // From the aligned row on, which a dot of this column reads.
                self.entries[column * columns + aligned(first)..column * columns + start].fill(0.0);
                self.start[column] = first;
            }
        }
        dense::rotate_columns(&mut self.entries, columns, first, a, b, cosine, sine);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hqp::active_set::test_stream as stream;

    #[test]
    fn the_stored_part_of_j_is_the_dense_j_to_the_bit() {
        // The dual method's pattern: additions rotate adjacent columns
        // from the last one up, drops from a position down; garbage in
        // the entries never written must not show. 37 columns: the
        // aligned starts fall inside columns.
        let columns = 37;
        let mut next = stream(7);
        let mut dense_j = vec![0.0; columns * columns];
        for k in 0..columns {
            dense_j[k + k * columns] = 1.0;
        }
        let mut stored = OrthogonalFactor { entries: vec![f64::NAN; columns * columns], start: vec![0; columns] };
        stored.reset(columns);
        let mut rotate_both = |a: usize, b: usize, next: &mut dyn FnMut() -> f64| {
            let angle = next() * 3.0;
            let (cosine, sine) = (angle.cos(), angle.sin());
            dense::rotate_columns(&mut dense_j, columns, 0, a, b, cosine, sine);
            stored.rotate(columns, a, b, cosine, sine);
        };
        for q in 0..6 {
            for column in (q + 1..columns).rev() {
                rotate_both(column - 1, column, &mut next);
            }
            if q == 3 {
                for position in 1..q {
                    rotate_both(position, position + 1, &mut next);
                }
            }
        }
        let v: Vec<f64> = (0..columns).map(|_| next()).collect();
        for column in 0..columns {
            let start = stored.start[column];
            let dense_column = &dense_j[column * columns..(column + 1) * columns];
            assert!(dense_column[..start].iter().all(|&entry| entry == 0.0), "column {column} above its start");
            for (row, entry) in dense_column.iter().enumerate().skip(start) {
                assert_eq!(stored.entries[column * columns + row].to_bits(), entry.to_bits(), "({row}, {column})");
            }
            assert_eq!(stored.column_dot(columns, column, &v).to_bits(), dense::dot(dense_column, &v).to_bits(), "dot of column {column}");
            let (mut from_stored, mut from_dense) = (vec![0.0; columns], vec![0.0; columns]);
            stored.add_column(columns, column, 0.5, &mut from_stored);
            for (value, entry) in from_dense.iter_mut().zip(dense_column) {
                *value += 0.5 * entry;
            }
            assert_eq!(from_stored, from_dense, "axpy of column {column}");
        }
        // After six additions a column starts at most six rows above its
        // diagonal: the rows above are what the structure saves.
        assert!((6..columns).all(|column| stored.start[column] + 6 >= column));
    }
}
