//! Writing one QP of the Clarabel path into its workspace: the objective in
//! the coordinates of a block of basis columns, the working rows (held rows
//! widened, the level's own rows hard or elastic) and, for the exact
//! second solve of a least-squares QP, the trust box.

use super::{BuildOutcome, ClarabelPath, Objective, QpSpec, Stage};
use crate::hqp::cascade::{row_tolerance, OwnRows, Problem};
use crate::hqp::dense;

/// Weight, relative to the least-squares Hessian, that keeps the directions
/// a level's objective ignores near the base point in the first solve of a
/// least-squares QP (see [`ClarabelPath::solve_least_squares`]). Without it
/// the interior-point answer drifts to the middle of the polytope in those
/// directions and violates rows left out of the working set.
const NULL_SPACE_WEIGHT: f64 = 1e-8;

/// Strict-convexity term added to the least-squares Hessian, relative to its
/// largest diagonal entry: far below any tolerance, so it only makes the
/// interior-point iterations well posed along directions the level ignores.
const HESSIAN_REGULARIZATION: f64 = 1e-12;

impl ClarabelPath {
    /// Writes the QP `spec` with the working rows into the QP workspace.
    pub(super) fn build_qp(&mut self, problem: &Problem, spec: QpSpec) -> BuildOutcome {
        let slacks = if spec.own == OwnRows::Elastic {
            self.working[problem.index]
                .iter()
                .filter(|&&flag| flag)
                .count()
        } else {
            0
        };
        if !self.qp.begin(spec.columns, slacks) {
            return BuildOutcome::Failed;
        }
        self.write_objective(problem, spec);
        let rows = self.write_rows(problem, spec);
        if rows != BuildOutcome::Built {
            return rows;
        }
        if let Objective::LeastSquares {
            rank,
            stage: Stage::Refine { radius },
        } = spec.objective
        {
            if !self.write_trust_box(rank, spec.columns, radius) {
                return BuildOutcome::Failed;
            }
        }
        BuildOutcome::Built
    }

    /// The objective's Hessian and linear term in the QP's coordinates.
    fn write_objective(&mut self, problem: &Problem, spec: QpSpec) {
        let n = problem.subspace.n;
        let columns = spec.columns;
        match spec.objective {
            Objective::Proximal => {
                for column in 0..columns {
                    *self.qp.hessian_entry(column, column) = 1.0;
                }
            }
            Objective::MinimumNorm => {
                let basis = problem.basis(spec.first_column, columns);
                basis.transpose_times(self.base.as_slice(), &mut self.qp.linear);
                for column in 0..columns {
                    *self.qp.hessian_entry(column, column) = 1.0;
                }
            }
            Objective::LeastSquares { rank, stage } => {
                // ‖R₁ᵀ y − s‖² with R₁ = leading rows of the factor.
                let rows = problem.least_squares.rows();
                let factor = problem.least_squares.factor();
                let permuted_target = problem.least_squares.permuted_target();
                let mut largest: f64 = 0.0;
                for b in 0..rank {
                    for a in 0..=b {
                        let mut sum = 0.0;
                        for row in b..rows {
                            sum += factor[a + row * n] * factor[b + row * n];
                        }
                        *self.qp.hessian_entry(a, b) = sum;
                        if a == b {
                            largest = largest.max(sum);
                        }
                    }
                    let mut linear = 0.0;
                    for row in b..rows {
                        linear += factor[b + row * n] * permuted_target[row];
                    }
                    self.qp.linear[b] = -linear;
                }
                let scale = largest.max(1.0);
                for column in 0..columns {
                    let weight = match stage {
                        Stage::Discover if column >= rank => NULL_SPACE_WEIGHT,
                        _ => HESSIAN_REGULARIZATION,
                    };
                    *self.qp.hessian_entry(column, column) += weight * scale;
                }
            }
        }
    }

    /// The working rows of the listed levels, each as up to two one-sided
    /// rows in the QP's coordinates around the base point.
    fn write_rows(&mut self, problem: &Problem, spec: QpSpec) -> BuildOutcome {
        let n = problem.subspace.n;
        let columns = spec.columns;
        let held = problem.held;
        let tolerance = problem.settings.feasibility_tolerance;
        let last = problem.listed_levels(spec.own);
        let mut slack_index = 0;
        for (level_index, level) in problem.levels.iter().enumerate().take(last) {
            let rows = level.inequality_rows();
            if !self.working[level_index].iter().any(|&flag| flag) {
                continue;
            }
            let own_level = level_index >= held.count();
            let matrix = level.inequality_matrix.as_slice();
            let stride = self.max_inequality_rows;
            let basis = problem.basis(spec.first_column, columns);
            for row in 0..rows {
                if !self.working[level_index][row] {
                    continue;
                }
                basis.transpose_times_row(matrix, rows, row, &mut self.row_buffer);
                for column in 0..columns {
                    self.row_projection[row + column * stride] = self.row_buffer[column];
                }
            }
            dense::multiply(
                matrix,
                rows,
                self.base.as_slice(),
                n,
                &mut self.values,
                rows,
                rows,
                n,
                1,
            );
            for row in 0..rows {
                if !self.working[level_index][row] {
                    continue;
                }
                let value = self.values[row];
                let (lower, upper, slack) = if own_level {
                    let lower = level.inequality_lower[row];
                    let upper = level.inequality_upper[row];
                    if spec.own == OwnRows::Elastic {
                        let slack = slack_index;
                        slack_index += 1;
                        (lower, upper, Some(slack))
                    } else {
                        let margin = row_tolerance(tolerance, lower, upper);
                        (lower - margin, upper + margin, None)
                    }
                } else {
                    let (lower, upper) = held.held_bounds(level_index, row);
                    let margin = row_tolerance(tolerance, lower, upper);
                    let (mut lower, mut upper) = (lower - margin, upper + margin);
                    if spec.objective != Objective::Proximal {
                        // The base point is x₀, which the held set must
                        // contain; a point accepted with a violation just
                        // above the margin would otherwise leave a QP with
                        // no feasible point after an equality fixed it.
                        lower = lower.min(value);
                        upper = upper.max(value);
                    }
                    (lower, upper, None)
                };
                let coefficients = &mut self.row_buffer[..columns];
                for (column, coefficient) in coefficients.iter_mut().enumerate() {
                    *coefficient = self.row_projection[row + column * stride];
                }
                let norm = dense::dot(coefficients, coefficients).sqrt();
                if norm <= problem.settings.rank_tolerance * held.row_norm(level_index, row) {
                    // Z has no say over this row: its value is fixed. A held
                    // row is met by construction (up to round-off, which a
                    // copy could only turn into infeasibility); an elastic
                    // row only adds a constant (its slack variable stays,
                    // pinned to zero by the objective); a hard own row that
                    // is violated makes the QP infeasible.
                    if own_level && spec.own == OwnRows::Hard && (value < lower || value > upper) {
                        return BuildOutcome::Infeasible;
                    }
                    continue;
                }
                if !self.push_sides(lower, upper, value, slack, columns) {
                    return BuildOutcome::Failed;
                }
            }
        }
        BuildOutcome::Built
    }

    /// Pushes `lower ≤ value + r·z (+ w) ≤ upper` (r in `row_buffer`) as
    /// its finite one-sided rows; false if the workspace is full.
    fn push_sides(
        &mut self,
        lower: f64,
        upper: f64,
        value: f64,
        slack: Option<usize>,
        columns: usize,
    ) -> bool {
        let coefficients = &mut self.row_buffer[..columns];
        if upper.is_finite()
            && !self
                .qp
                .push_row(coefficients, slack.map(|s| (s, 1.0)), upper - value)
        {
            return false;
        }
        if lower.is_finite() {
            for coefficient in coefficients.iter_mut() {
                *coefficient = -*coefficient;
            }
            if !self
                .qp
                .push_row(coefficients, slack.map(|s| (s, -1.0)), value - lower)
            {
                return false;
            }
        }
        true
    }

    /// Boxes coordinates `rank..columns` to `radius` around the first-stage
    /// answer; false if the workspace is full.
    fn write_trust_box(&mut self, rank: usize, columns: usize, radius: f64) -> bool {
        let unit = &mut self.row_buffer[..columns];
        for column in rank..columns {
            unit.fill(0.0);
            let centre = self.trust_center[column];
            unit[column] = 1.0;
            if !self.qp.push_row(unit, None, centre + radius) {
                return false;
            }
            unit[column] = -1.0;
            if !self.qp.push_row(unit, None, radius - centre) {
                return false;
            }
        }
        true
    }
}
