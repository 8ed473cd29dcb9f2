//! The primal method's warm start ("crash"): jump to the optimum of the
//! face the hints describe, near the previous solution, instead of walking
//! there from the base point one row at a time.

use super::row_state::{Bound, Role, RowHint, RowState};
use super::{dense, ActiveSet, Space, DEPENDENCE};

/// Rounds of the primal warm start (face optimum, add violated rows); each
/// costs about one primal iteration, a failed warm start a walk from x₀
/// (28 to 89 iterations in the cp-step run's long QPs). The value is
/// measured (docs/experiments/hqp-instruction-counts.md).
const CRASH_ROUNDS: usize = 20;

impl ActiveSet {
    /// Warm start of the primal method: the optimum of the face of the
    /// hinted working set (its hard rows at their bounds, its soft rows
    /// active), then every row violated there joins the working set (a row
    /// set aside as dependent on it, in exchange for a working row, see
    /// [`exchange_set_aside`](Self::exchange_set_aside)) and the face is
    /// solved again, a few times. Returns true with a feasible point, its
    /// working set and soft set in place; false if no feasible point came
    /// out (the caller then starts at z = 0).
    pub(super) fn crash(&mut self, space: &Space, iterations: &mut u32) -> bool {
        let columns = space.columns;
        let count = self.list.rows.len();
        self.activate_hinted(space);
        let mut previous = 0;
        let mut previous_soft = 0;
        for round in 0..CRASH_ROUNDS {
            *iterations += 1;
            let k = self.factor_working(columns);
            self.face_particular_point(space, k);
            // Then the optimum of the face from there.
            if !self.face_step(columns, k) {
                return false;
            }
            for (value, step) in self.z[..columns].iter_mut().zip(&self.face.step[..columns]) {
                *value += step;
            }
            self.refresh_values(space);
            if !self.list.values[..count]
                .iter()
                .all(|value| value.is_finite())
            {
                return false;
            }
            let (added, set_aside) = self.activate_violated(space);
            let exchanged = match set_aside {
                Some((i, side)) => {
                    if !self.exchange_set_aside(i, side, columns) {
                        return false;
                    }
                    true
                }
                None => false,
            };
            if !added && !exchanged {
                return true;
            }
            if round > 0 && !exchanged && k == previous && self.working.soft.len() == previous_soft {
                // The rows added last round were all dependent on the
                // working set: it cannot be made feasible this way.
                return false;
            }
            previous = k;
            previous_soft = self.working.soft.len();
        }
        false
    }

    /// Starts the working set from the hints: every hinted row whose role
    /// is unchanged and whose hinted bound is finite.
    fn activate_hinted(&mut self, space: &Space) {
        let count = self.list.rows.len();
        self.list.state[..count].fill(RowState::Free);
        self.working.clear();
        for i in 0..count {
            let row = self.list.rows[i];
            if let RowHint::Active { role, bound } = row.hint {
                let bounded = match bound {
                    Bound::Lower => row.lower.is_finite(),
                    Bound::Upper => row.upper.is_finite(),
                };
                if bounded && role == row.role {
                    self.activate(space, i, bound);
                }
            }
        }
    }

    /// Moves z to the particular point of the face: the z closest to the
    /// reference (the previous solution; else 0) with every working row at
    /// its bound, `z = z_ref + Q₁ R⁻ᵀ (h − Gᵀ z_ref)` with G = Q [R; 0] the
    /// `k` factored working normals. Soft rows get their values there.
    fn face_particular_point(&mut self, space: &Space, k: usize) {
        let n = self.n;
        let columns = space.columns;
        self.reference_coordinates(space);
        for (position, &i) in self.working.hard.iter().enumerate() {
            let row = &self.list.rows[i];
            let moved = dense::dot(
                &self.list.normals[i * n..i * n + columns],
                &self.z[..columns],
            );
            let value = self.list.base_values[i] + moved;
            self.face.lambda[position] = if self.list.state[i] == RowState::Active(Bound::Upper) {
                row.upper - value
            } else {
                value - row.lower
            };
        }
        let correction = &mut self.face.step[..columns];
        correction.fill(0.0);
        correction[..k].copy_from_slice(&self.face.lambda[..k]);
        dense::solve_upper_transposed(&self.working.factor, columns, k, &mut correction[..k]);
        for step in (0..k).rev() {
            let tail = &self.working.factor[step * columns + step + 1..(step + 1) * columns];
            dense::apply_reflector(tail, self.working.tau[step], &mut correction[step..]);
        }
        for (value, delta) in self.z[..columns].iter_mut().zip(correction.iter()) {
            *value += delta;
        }
        self.values_at_x = false;
        for &i in &self.working.soft {
            let moved = dense::dot(
                &self.list.normals[i * n..i * n + columns],
                &self.z[..columns],
            );
            self.list.values[i] = self.list.base_values[i] + moved;
        }
    }

    /// Adds every free row the current point violates (hard rows beyond
    /// their tolerance, soft rows at all) to the working set. Returns
    /// whether any was added, and the set-aside row violated the most
    /// beyond its margin (relative to its norm) with the bound it breaks.
    fn activate_violated(&mut self, space: &Space) -> (bool, Option<(usize, Bound)>) {
        let mut violated = false;
        let mut set_aside = None;
        let mut worst = 0.0;
        for i in 0..self.list.rows.len() {
            let row = self.list.rows[i];
            let value = self.list.values[i];
            if self.list.state[i] == RowState::Ignored {
                let (excess, side) = if value > row.upper + row.margin {
                    (value - row.upper, Bound::Upper)
                } else if value < row.lower - row.margin {
                    (row.lower - value, Bound::Lower)
                } else {
                    continue;
                };
                if excess > worst * row.norm {
                    worst = excess / row.norm;
                    set_aside = Some((i, side));
                }
                continue;
            }
            if self.list.state[i] != RowState::Free {
                continue;
            }
            let allowance = if row.role == Role::Soft {
                0.0
            } else {
                row.tolerance
            };
            if value > row.upper + allowance {
                self.activate(space, i, Bound::Upper);
                violated = true;
            } else if value < row.lower - allowance {
                self.activate(space, i, Bound::Lower);
                violated = true;
            }
        }
        (violated, set_aside)
    }

    /// Brings set-aside row `i`, violated beyond `side`, into the working
    /// set in exchange for a factored working row. Its signed normal is a
    /// combination `s = Σ α_j g_j` of the factored signed working normals
    /// (each held at `g_j·z = h_j`, feasible side `g_j·z < h_j`), so
    /// relaxing row j lowers `s·z` by α_j per unit: the row with the
    /// largest α_j‖g_j‖ > 0 leaves. Returns false when no α_j is positive:
    /// no relaxation of this face can meet row i.
    fn exchange_set_aside(&mut self, i: usize, side: Bound, columns: usize) -> bool {
        let n = self.n;
        let k = self.working.factored.min(self.working.hard.len());
        let sign = if side == Bound::Upper { 1.0 } else { -1.0 };
        let alpha = &mut self.face.lambda[..columns];
        for (value, normal) in alpha.iter_mut().zip(&self.list.normals[i * n..i * n + columns]) {
            *value = sign * normal;
        }
        self.working.coefficients(columns, k, alpha);
        let threshold = DEPENDENCE * self.list.normal_norms[i];
        let mut leaving = None;
        let mut largest = threshold;
        for (position, (&value, &j)) in alpha[..k].iter().zip(&self.working.hard).enumerate() {
            let effect = value * self.list.normal_norms[j];
            if effect > largest {
                largest = effect;
                leaving = Some(position);
            }
        }
        let Some(position) = leaving else {
            return false;
        };
        let j = self.working.remove_hard(position);
        self.list.state[j] = RowState::Free;
        self.list.state[i] = RowState::Active(side);
        self.working.hard.push(i);
        true
    }

    /// `z = Zᵀ (reference − base)`, or 0 without a reference.
    fn reference_coordinates(&mut self, space: &Space) {
        let z = &mut self.z[..space.columns];
        match space.reference {
            Some(reference) => {
                for ((value, target), base) in self
                    .list
                    .row_scratch
                    .iter_mut()
                    .zip(reference)
                    .zip(space.base)
                {
                    *value = target - base;
                }
                space.basis.transpose_times(&self.list.row_scratch, z);
            }
            None => z.fill(0.0),
        }
    }
}
