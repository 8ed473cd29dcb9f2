//! The Clarabel path: every QP of a level solved by Clarabel's interior
//! point method, the reference the active-set solvers are checked against
//! ([`HierarchicalQp::set_use_clarabel`](super::HierarchicalQp::set_use_clarabel))
//! and their fallback when they fail.
//!
//! A QP starts from a working set of rows (the rows the least-squares point
//! violates, plus the rows active at this QP's answer in the previous
//! solve) and adds the rows its answer violates until there are none; the
//! last round takes every row. A least-squares QP whose objective ignores
//! some directions is solved twice (see
//! [`solve_least_squares`](ClarabelPath::solve_least_squares)) so that the
//! interior-point answer does not drift across the polytope in those
//! directions.
//!
//! Building a Clarabel solver allocates, so this path allocates per solve.

mod build;
mod workspace;

use clarabel::solver::{DefaultSettings, SolverStatus};
use nalgebra::DVector;

use self::workspace::QpWorkspace;
use super::active_set::{Role, RowHint};
use super::cascade::{is_active, row_tolerance, CheckValues, OwnRows, Problem};
use super::validate::LevelShape;
use super::warm_start::{active_hint, QpSolverKind, WarmStart};
use super::{dense, HqpSettings, LevelStatus};

/// How many times a QP is re-solved with newly violated rows added before
/// every row is put in (the last round is then exact by construction).
const MAX_ROUNDS: usize = 6;

/// Half-width of the box of the exact second solve of a least-squares QP,
/// relative to the largest first-stage coordinate (at least 1). The biased
/// first answer can sit well away from the nearest exact optimum on
/// ill-conditioned problems, while the box only has to stop the drift, not
/// to be small.
const TRUST_RADIUS: f64 = 1.0;

/// A row within this many row tolerances of a bound counts as active when
/// the working set of the next solve is seeded.
const ACTIVE_MARGIN: f64 = 10.0;

/// Objective of one QP in the coordinates z of a block of basis columns.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Objective {
    /// `½‖z‖²`: the point of the feasible set closest to the base point.
    Proximal,
    /// The level's least-squares objective `½‖A Z z − (b − A x₀)‖²`, known
    /// through the first `rank` rotated basis columns.
    LeastSquares { rank: usize, stage: Stage },
    /// `½‖x₀ + Z z‖²`: the minimum-norm point of the feasible set.
    MinimumNorm,
}

/// The two solves of a least-squares QP whose objective ignores some
/// directions (coordinates `rank..`): see
/// [`ClarabelPath::solve_least_squares`].
#[derive(Clone, Copy, Debug, PartialEq)]
enum Stage {
    /// Weight `NULL_SPACE_WEIGHT` on the ignored directions: slightly biased,
    /// but the answer stays near the base point, so few rows are needed.
    Discover,
    /// Exact objective, ignored directions boxed to `radius` around the
    /// `Discover` answer (which lies that close to an exact optimum).
    Refine { radius: f64 },
}

/// One QP: its objective, how the level's own rows enter, and its
/// coordinates, basis columns `first_column..first_column + columns`
/// around the base point.
#[derive(Clone, Copy, Debug)]
struct QpSpec {
    objective: Objective,
    own: OwnRows,
    first_column: usize,
    columns: usize,
}

/// Result of writing a QP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum BuildOutcome {
    Built,
    /// A fixed hard row is violated: no need to ask Clarabel.
    Infeasible,
    /// A buffer was too small (a logic error, reported as numerical).
    Failed,
}

/// Clarabel's QP buffers and the working set of the QPs of one level.
pub(crate) struct ClarabelPath {
    qp: QpWorkspace,
    /// Per level and inequality row: is the row in the current QP.
    working: Vec<Vec<bool>>,
    /// `C Z` of one level, column-major with leading dimension
    /// `max_inequality_rows`.
    row_projection: Vec<f64>,
    max_inequality_rows: usize,
    /// One projected row, length n.
    row_buffer: Vec<f64>,
    /// Row values, length of the largest inequality row count.
    values: Vec<f64>,
    /// The row values of the last check of an answer.
    checked: CheckValues,
    /// QP base point, length n.
    base: DVector<f64>,
    /// First-stage answer of a least-squares QP: coordinates (length n) and
    /// point (length n).
    trust_center: Vec<f64>,
    fallback: DVector<f64>,
}

impl ClarabelPath {
    /// Buffers for x ∈ Rⁿ and levels of the given shapes.
    pub(crate) fn new(n: usize, shapes: &[LevelShape], settings: &HqpSettings) -> Self {
        let max_inequality_rows = shapes.iter().map(|s| s.inequality_rows).max().unwrap_or(0);
        let total_inequality_rows: usize = shapes.iter().map(|s| s.inequality_rows).sum();
        let clarabel_settings = DefaultSettings::<f64> {
            max_iter: settings.max_iterations,
            verbose: false,
            tol_gap_abs: settings.solver_tolerance,
            tol_gap_rel: settings.solver_tolerance,
            tol_feas: settings.solver_tolerance,
            // Rows with infinite bounds are never passed, so presolve has
            // nothing to remove.
            presolve_enable: false,
            ..DefaultSettings::default()
        };
        Self {
            // Every inequality row contributes at most two rows, and so does
            // every coordinate of a trust box.
            qp: QpWorkspace::new(
                n,
                max_inequality_rows,
                2 * (total_inequality_rows + n),
                clarabel_settings,
            ),
            working: shapes
                .iter()
                .map(|s| vec![false; s.inequality_rows])
                .collect(),
            row_projection: vec![0.0; max_inequality_rows * n],
            max_inequality_rows,
            row_buffer: vec![0.0; n],
            values: vec![0.0; n.max(max_inequality_rows)],
            checked: CheckValues::new(shapes),
            base: DVector::zeros(n),
            trust_center: vec![0.0; n],
            fallback: DVector::zeros(n),
        }
    }

    /// Empties the working set of levels `0..levels`.
    pub(crate) fn clear_working(&mut self, levels: usize) {
        for flags in self.working.iter_mut().take(levels) {
            flags.fill(false);
        }
    }

    /// The working set, per level and inequality row, for the cascade's
    /// check of its least-squares point to seed.
    pub(crate) fn working_mut(&mut self) -> &mut [Vec<bool>] {
        &mut self.working
    }

    /// Adds the rows that were active at this level's Clarabel answer in
    /// the previous solve (levels `0..last`) to the working set: between
    /// two control ticks the active set rarely changes, so this usually
    /// leaves one QP round.
    pub(crate) fn recall(&mut self, memory: &WarmStart, context: usize, last: usize) {
        let hints = memory.hints(context, QpSolverKind::Clarabel);
        for (flags, remembered) in self.working.iter_mut().zip(hints).take(last) {
            for (flag, &hint) in flags.iter_mut().zip(remembered) {
                *flag |= hint != RowHint::Free;
            }
        }
    }

    /// The feasibility QP of a level with inequality rows: the point of
    /// the least-squares optimal set (the least-squares point plus the
    /// basis columns `rank..rank + columns`) closest to the least-squares
    /// point that meets every held and own row. The answer goes to `trial`.
    pub(crate) fn solve_proximal(
        &mut self,
        problem: &Problem,
        rank: usize,
        columns: usize,
        memory: &mut WarmStart,
        trial: &mut DVector<f64>,
    ) -> (LevelStatus, u32) {
        self.base.copy_from(problem.candidate);
        let spec = QpSpec {
            objective: Objective::Proximal,
            own: OwnRows::Hard,
            first_column: rank,
            columns,
        };
        self.run_qp(problem, spec, memory, trial)
    }

    /// `min ½‖x‖²` in the remaining freedom under all held rows; the answer
    /// goes to `trial`.
    pub(crate) fn solve_minimum_norm(
        &mut self,
        problem: &Problem,
        memory: &mut WarmStart,
        trial: &mut DVector<f64>,
    ) -> (LevelStatus, u32) {
        self.base.copy_from(&problem.subspace.point);
        let spec = QpSpec {
            objective: Objective::MinimumNorm,
            own: OwnRows::Skip,
            first_column: 0,
            columns: problem.subspace.freedom,
        };
        self.run_qp(problem, spec, memory, trial)
    }

    /// The level's least-squares QP over all current coordinates around x₀
    /// under the held rows, with the level's own rows elastic (`own` =
    /// `Elastic`) or absent (`Skip`). The answer goes to `trial`.
    ///
    /// Where the objective is flat (coordinates `rank..`, and the held rows
    /// alone decide) an interior-point answer drifts towards the middle of
    /// the polytope, far from x₀, and trips rows left out of the working
    /// set, costing re-solves. So the QP is solved twice: first with a small
    /// weight on those coordinates (stays near x₀, finds the working set,
    /// but biases the optimum by about that weight times the conditioning),
    /// then exactly, with those coordinates boxed around the first answer.
    /// The first answer is that close to an exact optimum, so the box only
    /// stops the drift; the optimal `A x` (and slack) is that of the exact
    /// problem.
    pub(crate) fn solve_least_squares(
        &mut self,
        problem: &Problem,
        rank: usize,
        own: OwnRows,
        memory: &mut WarmStart,
        trial: &mut DVector<f64>,
    ) -> (LevelStatus, u32) {
        let columns = problem.subspace.freedom;
        self.base.copy_from(&problem.subspace.point);
        let mut spec = QpSpec {
            objective: Objective::LeastSquares {
                rank,
                stage: Stage::Discover,
            },
            own,
            first_column: 0,
            columns,
        };
        let (status, iterations) = self.run_qp(problem, spec, memory, trial);
        if !status.is_usable() || columns == rank {
            return (status, iterations);
        }
        let largest = self.qp.solution[rank..columns]
            .iter()
            .fold(0.0_f64, |a, &b| a.max(b.abs()));
        self.trust_center[..columns].copy_from_slice(&self.qp.solution[..columns]);
        self.fallback.copy_from(trial);
        spec.objective = Objective::LeastSquares {
            rank,
            stage: Stage::Refine {
                radius: TRUST_RADIUS * largest.max(1.0),
            },
        };
        let (refined, more) = self.run_qp(problem, spec, memory, trial);
        if refined.is_usable() {
            (refined, iterations + more)
        } else {
            // The first answer is feasible and optimal up to its small bias.
            trial.copy_from(&self.fallback);
            (LevelStatus::Inaccurate, iterations + more)
        }
    }

    /// Solves one QP, adding violated rows until none is left; the answer
    /// goes to `trial`.
    fn run_qp(
        &mut self,
        problem: &Problem,
        spec: QpSpec,
        memory: &mut WarmStart,
        trial: &mut DVector<f64>,
    ) -> (LevelStatus, u32) {
        let mut iterations = 0;
        let last = problem.listed_levels(spec.own);
        for round in 0..MAX_ROUNDS {
            if round + 1 == MAX_ROUNDS {
                for (level_index, level) in problem.levels.iter().enumerate().take(last) {
                    for (row, flag) in self.working[level_index].iter_mut().enumerate() {
                        *flag = is_active(level.inequality_lower[row], level.inequality_upper[row]);
                    }
                }
            }
            match self.build_qp(problem, spec) {
                BuildOutcome::Built => {}
                BuildOutcome::Infeasible => return (LevelStatus::Infeasible, iterations),
                BuildOutcome::Failed => return (LevelStatus::NumericalError, iterations),
            }
            let outcome = self.qp.solve();
            iterations += outcome.iterations;
            let status = map_status(outcome.status);
            if !status.is_usable() {
                return (status, iterations);
            }
            trial.copy_from(&self.base);
            problem
                .basis(spec.first_column, spec.columns)
                .add_combination(trial.as_mut_slice(), &self.qp.solution[..spec.columns]);
            if !trial.iter().all(|value| value.is_finite()) {
                return (LevelStatus::NumericalError, iterations);
            }
            let violated =
                problem.flag_violations(spec.own, trial, &mut self.working, &mut self.checked);
            if violated.new == 0 {
                self.remember_active(problem, spec.own, trial, memory);
                return (status, iterations);
            }
        }
        (LevelStatus::NumericalError, iterations)
    }

    /// Stores which rows are active (or violated) at `trial` for
    /// [`recall`](Self::recall) in the next solve.
    fn remember_active(
        &mut self,
        problem: &Problem,
        own: OwnRows,
        trial: &DVector<f64>,
        memory: &mut WarmStart,
    ) {
        let n = problem.subspace.n;
        let last = problem.listed_levels(own);
        let tolerance = problem.settings.feasibility_tolerance;
        let hints = memory.clarabel_hints_mut(problem.index);
        for (level_index, level) in problem.levels.iter().enumerate() {
            let remembered = &mut hints[level_index];
            remembered.fill(RowHint::Free);
            if level_index >= last {
                continue;
            }
            let rows = level.inequality_rows();
            if rows == 0 {
                continue;
            }
            let own_level = level_index >= problem.held.count();
            let role = if own_level && own == OwnRows::Elastic {
                Role::Soft
            } else {
                Role::Hard
            };
            let (lower, upper) = problem.held.bounds(level_index, level);
            dense::multiply(
                level.inequality_matrix.as_slice(),
                rows,
                trial.as_slice(),
                n,
                &mut self.values,
                rows,
                rows,
                n,
                1,
            );
            for row in 0..rows {
                let margin = ACTIVE_MARGIN * row_tolerance(tolerance, lower[row], upper[row]);
                let value = self.values[row];
                remembered[row] = active_hint(
                    value <= lower[row] + margin,
                    value >= upper[row] - margin,
                    role,
                );
            }
        }
    }
}

fn map_status(status: SolverStatus) -> LevelStatus {
    match status {
        SolverStatus::Solved => LevelStatus::Optimal,
        SolverStatus::AlmostSolved => LevelStatus::Inaccurate,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            LevelStatus::Infeasible
        }
        SolverStatus::MaxIterations | SolverStatus::MaxTime => LevelStatus::MaxIterations,
        _ => LevelStatus::NumericalError,
    }
}
