//! The Goldfarb–Idnani dual active-set method for `min ½‖z‖²` (H = I, as
//! eiquadprog): it starts at the unconstrained minimum z = 0 and adds
//! violated rows one at a time, dropping active rows whose multipliers
//! reach zero on the way, so it needs no feasible start and proves
//! infeasibility when there is no feasible point. Unlike eiquadprog, which
//! keeps the whole orthogonal factor J = [J₁ J₂] and rotates all of it
//! at each addition, it keeps only J₁ (an orthonormal basis Q of the
//! active normals, extended by Gram–Schmidt) and takes a direction's part
//! in their null space as the direction less its projection on Q.

use super::row_state::{Bound, RowHint, RowState};
use super::{dense, slopes_along, ActiveSet, Limits, Outcome, Space, Status, DEPENDENCE};

/// The factorisation of the active normals N = Q R: Q (columns × q) with
/// orthonormal columns, R (q × q) upper triangular. Only the range part of
/// the method's orthogonal factor J = [Q J₂] is kept: a direction's part
/// in the null space of the active normals is the direction less its
/// projection on Q, and the active sets of these QPs are small (a few rows
/// in 18 to 42 coordinates), so Q costs O(q · columns) an addition where
/// J costs O(columns²).
pub(super) struct DualFactors {
    factor: RangeFactor,
    /// `Qᵀ n` of the row being added (the leading part of `Jᵀ n`).
    d: Vec<f64>,
    /// Primal step direction (z-space): the row's normal less its
    /// projection on Q.
    direction: Vec<f64>,
    /// Change of the active multipliers per unit step, `R⁻¹ d`.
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
            factor: RangeFactor { q: vec![0.0; n * n], r: vec![0.0; n * n] },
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
        let count = self.list.rows.len();
        self.reset(space);
        self.dual.active.clear();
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

    /// For adding row `p` (normal n times `sign`): `d = Qᵀ n`, the primal
    /// direction `n − Q d` (its part in the null space of the active
    /// normals) and the multiplier rates `R⁻¹ d`. Returns the direction's
    /// squared norm.
    fn step_directions(&mut self, p: usize, sign: f64, columns: usize) -> f64 {
        let n = self.n;
        let q = self.dual.active.len();
        let normal = &self.list.normals[p * n..p * n + columns];
        let DualFactors { factor, d, direction, .. } = &mut self.dual;
        let direction = &mut direction[..columns];
        for (value, &entry) in direction.iter_mut().zip(normal) {
            *value = sign * entry;
        }
        factor.project_out(columns, q, direction, &mut d[..q]);
        self.dual.rates[..q].copy_from_slice(&self.dual.d[..q]);
        dense::solve_upper(&self.dual.factor.r, columns, q, &mut self.dual.rates[..q]);
        dense::dot(&self.dual.direction[..columns], &self.dual.direction[..columns])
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

    /// Adds row `p` at `side` with `multiplier`, its `d = Qᵀ n` and
    /// direction from [`step_directions`](Self::step_directions): the
    /// normalised direction becomes Q's next column and `[d; ‖direction‖]`
    /// R's.
    fn add_active(&mut self, p: usize, side: Bound, multiplier: f64, columns: usize) -> bool {
        let q = self.dual.active.len();
        if q >= columns {
            return false;
        }
        let DualFactors { factor, d, direction, .. } = &mut self.dual;
        if !factor.append(columns, q, &direction[..columns], &d[..q]) {
            return false;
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
        self.dual.factor.delete(columns, q, k);
    }
}

/// N = Q R for the active normals N (columns × q): Q with orthonormal
/// columns, R upper triangular, both column-major with leading dimension
/// `columns`; q is the caller's count of active rows.
struct RangeFactor {
    q: Vec<f64>,
    r: Vec<f64>,
}

impl RangeFactor {
    /// `d = Qᵀ v` and `v ← v − Q d` over the first q columns, by modified
    /// Gram–Schmidt taken twice: one pass leaves v orthogonal to Q only to
    /// about ε‖n‖/‖v‖, a second to round-off, however close n lies to
    /// Q's span ("twice is enough").
    fn project_out(&self, columns: usize, q: usize, v: &mut [f64], d: &mut [f64]) {
        d.fill(0.0);
        for _ in 0..2 {
            for (k, coefficient_sum) in d.iter_mut().enumerate().take(q) {
                let column = &self.q[k * columns..(k + 1) * columns];
                let coefficient = dense::dot(column, v);
                *coefficient_sum += coefficient;
                dense::axpy(-coefficient, column, v);
            }
        }
    }

    /// Appends a normal n = Q d + v (v orthogonal to Q, from
    /// [`project_out`](Self::project_out)) as column q: Q's column q is
    /// v / ‖v‖ and R's is `[d; ‖v‖]`. False if ‖v‖ is zero or not finite.
    fn append(&mut self, columns: usize, q: usize, v: &[f64], d: &[f64]) -> bool {
        let length = dense::dot(v, v).sqrt();
        if length == 0.0 || !length.is_finite() {
            return false;
        }
        for (entry, &value) in self.q[q * columns..(q + 1) * columns].iter_mut().zip(v) {
            *entry = value / length;
        }
        self.r[q * columns..q * columns + q].copy_from_slice(d);
        self.r[q + q * columns] = length;
        true
    }

    /// Deletes column k of N (of q): R's later columns move left and plane
    /// rotations restore its triangle, applied to Q's columns alike; Q's
    /// first q − 1 columns then span the remaining normals.
    fn delete(&mut self, columns: usize, q: usize, k: usize) {
        dense::delete_qr_column(&mut self.q, &mut self.r, columns, q, k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hqp::active_set::test_stream as stream;

    /// N = Q R with QᵀQ = I, to 1e-12, after the dual method's pattern of
    /// additions and deletions, a nearly dependent normal among them.
    #[test]
    fn the_range_factor_stays_a_qr_of_the_active_normals() {
        let columns = 13;
        let mut next = stream(11);
        let mut factor = RangeFactor { q: vec![f64::NAN; columns * columns], r: vec![f64::NAN; columns * columns] };
        let mut normals: Vec<Vec<f64>> = Vec::new();
        let (mut v, mut d) = (vec![0.0; columns], vec![0.0; columns]);
        let mut add = |factor: &mut RangeFactor, normals: &mut Vec<Vec<f64>>, normal: Vec<f64>| {
            let q = normals.len();
            v.copy_from_slice(&normal);
            factor.project_out(columns, q, &mut v, &mut d[..q]);
            assert!(factor.append(columns, q, &v, &d[..q]));
            normals.push(normal);
        };
        for _ in 0..5 {
            let normal = (0..columns).map(|_| next()).collect();
            add(&mut factor, &mut normals, normal);
        }
        factor.delete(columns, 5, 1);
        normals.remove(1);
        // Close to the span of the first two, by 1e-9.
        let close: Vec<f64> = (0..columns).map(|i| normals[0][i] - 2.0 * normals[1][i] + 1e-9 * next()).collect();
        add(&mut factor, &mut normals, close);
        factor.delete(columns, 5, 2);
        normals.remove(2);
        for _ in 0..3 {
            let normal = (0..columns).map(|_| next()).collect();
            add(&mut factor, &mut normals, normal);
        }
        let q = normals.len();
        let entry = |matrix: &[f64], row: usize, column: usize| matrix[row + column * columns];
        for (a, normal) in normals.iter().enumerate() {
            for b in 0..q {
                let product: f64 = (0..columns).map(|i| entry(&factor.q, i, a) * entry(&factor.q, i, b)).sum();
                let expected = if a == b { 1.0 } else { 0.0 };
                assert!((product - expected).abs() < 1e-12, "QᵀQ at ({a}, {b}): {product}");
            }
            for (i, &value) in normal.iter().enumerate() {
                let rebuilt: f64 = (0..=a).map(|k| entry(&factor.q, i, k) * entry(&factor.r, k, a)).sum();
                assert!((rebuilt - value).abs() < 1e-12, "N at ({i}, {a}): {rebuilt} against {value}");
            }
        }
    }
}
