//! The QPs of a level as the dense active-set solvers see them: the rows
//! they list, with which bounds, tolerances and warm-start hints, and the
//! check of their answers.

use nalgebra::DVector;

use super::held::{is_active, row_tolerance};
use super::{OwnRows, Problem};
use crate::hqp::active_set::{ActiveSet, Limits, Outcome, Role, Row, Space, Status};
use crate::hqp::warm_start::{QpSolverKind, WarmStart};

/// Iteration limit of an active-set solve, per coordinate and row of the
/// QP (plus a constant): above what a cold solve takes (at most about one
/// per coordinate and row seen), it only stops cycling, after which Clarabel
/// solves the QP.
const ACTIVE_SET_ITERATIONS: usize = 2;

/// An active-set QP stops once no row is violated by more than this
/// fraction of its row tolerance (the rows are already widened by one row
/// tolerance, and an answer is accepted within two).
const TERMINATION: f64 = 1e-2;

/// The objective of a primal active-set solve.
#[derive(Clone, Copy)]
pub(crate) enum PrimalObjective {
    /// The level's least-squares objective through the first `rank`
    /// rotated basis columns.
    Level { rank: usize },
    /// `½‖x₀ + Z z‖²`, the final regularization.
    MinimumNorm,
}

/// The rows' values at a dual QP's base point, as the check of that point
/// took them: the held levels' (per level, by row) and, if the check
/// listed them, the level's own.
#[derive(Clone, Copy)]
pub(crate) struct BaseValues<'a> {
    pub(crate) held: &'a [Vec<f64>],
    pub(crate) own: Option<&'a [f64]>,
}

/// Which rows an active-set QP lists, and how.
#[derive(Clone, Copy)]
struct ListedRows<'a> {
    own: OwnRows,
    /// Widen the held rows' bounds to contain x₀.
    contain_point: bool,
    solver: QpSolverKind,
    /// The rows' values at the QP's base point, when a check took them
    /// there.
    base_values: Option<BaseValues<'a>>,
}

/// The active-set solvers, the scratch of writing their objectives and
/// the rows binding at the last least-squares QP.
pub(crate) struct ActiveSetQps {
    solver: ActiveSet,
    /// Objective scratch, length of the largest row count.
    scratch: Vec<f64>,
    /// The held rows that bind at the optimum of the last least-squares
    /// QP of a level (see [`BindingRows`]).
    binding: BindingRows,
}

/// Held rows that bind at a level's QP optimum, as (level, row), and
/// their normals in the freedom the level leaves: the columns
/// `rank..freedom` of its rotated basis, row-major with stride n.
pub(crate) struct BindingRows {
    pub(crate) rows: Vec<(usize, usize)>,
    pub(crate) normals: Vec<f64>,
    /// Length of each normal (the freedom the level leaves).
    pub(crate) width: usize,
    stride: usize,
}

impl BindingRows {
    fn new(n: usize) -> Self {
        Self { rows: Vec::with_capacity(n), normals: vec![0.0; n * n], width: 0, stride: n }
    }

    /// Normal `j` (length `width`).
    pub(crate) fn normal(&self, j: usize) -> &[f64] {
        &self.normals[j * self.stride..j * self.stride + self.width]
    }
}

impl ActiveSetQps {
    /// Solvers for x ∈ Rⁿ, at most `total_rows` inequality rows in all and
    /// `max_level_rows` in one of `levels` levels, at most
    /// `max_equality_rows` equality rows in one level.
    pub(crate) fn new(
        n: usize,
        total_rows: usize,
        max_level_rows: usize,
        max_equality_rows: usize,
        levels: usize,
    ) -> Self {
        Self {
            // The regularization's objective has one row per remaining
            // degree of freedom, up to n.
            solver: ActiveSet::new(n, n, total_rows, max_level_rows, levels),
            scratch: vec![0.0; max_level_rows.max(max_equality_rows)],
            binding: BindingRows::new(n),
        }
    }

    /// The held rows that bind at the optimum of the last level QP solved by
    /// [`run_primal`](Self::run_primal) since [`forget_binding`](Self::forget_binding).
    pub(crate) fn binding(&self) -> &BindingRows {
        &self.binding
    }

    /// Empties the binding rows, at the start of each level.
    pub(crate) fn forget_binding(&mut self) {
        self.binding.rows.clear();
    }

    /// Records the held rows that bind at the primal optimum just found,
    /// with their normals past the level's `rank` objective columns.
    fn record_binding(&mut self, held_levels: usize, rank: usize, columns: usize) {
        let binding = &mut self.binding;
        binding.rows.clear();
        binding.width = columns - rank;
        for i in self.solver.binding_rows(columns) {
            let row = self.solver.rows()[i];
            let Some(normal) = self.solver.normal(i, columns) else {
                continue;
            };
            if row.level >= held_levels || row.role != Role::Hard {
                continue;
            }
            let j = binding.rows.len();
            binding.normals[j * binding.stride..j * binding.stride + binding.width]
                .copy_from_slice(&normal[rank..]);
            binding.rows.push((row.level, row.row));
        }
    }

    /// `min ½‖z‖²` over basis columns `first..first + columns` around the
    /// least-squares point with the dual solver; the answer goes to `trial`
    /// once it passes [`ActiveSet::verify`]. `base_values` are the rows'
    /// values at that point.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn run_dual(
        &mut self,
        problem: &Problem,
        own: OwnRows,
        first: usize,
        columns: usize,
        memory: &mut WarmStart,
        base_values: BaseValues,
        trial: &mut DVector<f64>,
    ) -> Outcome {
        // The minimum-norm level's held set must contain x₀, as in the
        // Clarabel path.
        let contain_point = own == OwnRows::Skip;
        let base_values = Some(base_values);
        let listed = ListedRows { own, contain_point, solver: QpSolverKind::Dual, base_values };
        if !self.list_rows(problem, listed, memory) {
            return Outcome::failed(0);
        }
        let limits = self.limits(columns, problem);
        let space = Space {
            sparse: problem.held.sparse(),
            basis: problem.basis(first, columns),
            columns,
            base: problem.candidate.as_slice(),
            reference: None,
            centre: false,
        };
        let outcome = self.solver.solve_proximal(&space, &limits);
        if outcome.status != Status::Optimal {
            return outcome;
        }
        if !self.solver.verify(&space) {
            return Outcome::failed(outcome.iterations);
        }
        trial.copy_from_slice(self.solver.solution());
        memory.remember_working_set(problem.index, QpSolverKind::Dual, &self.solver);
        outcome
    }

    /// The level's least-squares QP (own rows skipped or elastic), or the
    /// final minimum-norm QP, over all current coordinates around x₀ with
    /// the primal solver; the answer goes to `trial`.
    pub(crate) fn run_primal(
        &mut self,
        problem: &Problem,
        objective: PrimalObjective,
        own: OwnRows,
        memory: &mut WarmStart,
        trial: &mut DVector<f64>,
    ) -> Outcome {
        let columns = problem.subspace.freedom;
        let listed = ListedRows { own, contain_point: true, solver: QpSolverKind::Primal, base_values: None };
        if !self.list_rows(problem, listed, memory) {
            return Outcome::failed(0);
        }
        let rows = match objective {
            PrimalObjective::Level { rank } => rank,
            PrimalObjective::MinimumNorm => columns,
        };
        let Some((matrix, target)) = self.solver.objective_mut(rows, columns) else {
            return Outcome::failed(0);
        };
        match objective {
            PrimalObjective::Level { rank } => {
                problem.least_squares.write_objective(
                    problem.least_squares.rows(),
                    rank,
                    matrix,
                    target,
                    &mut self.scratch,
                );
            }
            PrimalObjective::MinimumNorm => problem
                .least_squares
                .write_minimum_norm_objective(columns, matrix, target),
        }
        let limits = self.limits(columns, problem);
        let space = Space {
            sparse: problem.held.sparse(),
            basis: problem.basis(0, columns),
            columns,
            base: problem.subspace.point.as_slice(),
            reference: memory.point(problem.index),
            centre: matches!(objective, PrimalObjective::Level { .. })
                && problem.index + 1 == problem.levels.len(),
        };
        let outcome = self.solver.solve_least_squares(&space, &limits);
        let verified = outcome.status == Status::Optimal && self.solver.verify(&space);
        // A failed solve leaves no answer to start the next one from.
        memory.forget_point(problem.index);
        if outcome.status != Status::Optimal {
            return outcome;
        }
        if !verified {
            return Outcome::failed(outcome.iterations);
        }
        trial.copy_from_slice(self.solver.solution());
        memory.remember_working_set(problem.index, QpSolverKind::Primal, &self.solver);
        memory.remember_point(problem.index, trial);
        if let PrimalObjective::Level { rank } = objective {
            self.record_binding(problem.held.count(), rank, columns);
        }
        outcome
    }

    /// Lists the rows of an active-set QP (see [`ListedRows`]): held rows
    /// of the held levels (widened by their tolerance; with
    /// `contain_point` also widened to contain x₀) and, unless `own` is
    /// `Skip`, the level's own rows (`Hard`: widened, `Elastic`: exact and
    /// soft), with the hints of `solver`'s QP of this level. Returns false
    /// if a buffer is too small.
    fn list_rows(&mut self, problem: &Problem, listed: ListedRows, memory: &WarmStart) -> bool {
        let ListedRows { own, contain_point, solver, base_values } = listed;
        let tolerance = problem.settings.feasibility_tolerance;
        let held = problem.held;
        let hints = memory.hints(problem.index, solver);
        let point = problem.subspace.point.as_slice();
        self.solver.clear();
        let last = problem.listed_levels(own);
        for (level_index, level) in problem.levels.iter().enumerate().take(last) {
            let rows = level.inequality_rows();
            if rows == 0 {
                continue;
            }
            let own_level = level_index >= held.count();
            let sparse = &held.sparse()[level_index];
            let (lower_bounds, upper_bounds) = held.bounds(level_index, level);
            let norms = held.row_norms(level_index);
            let level_hints = &hints[level_index];
            let level_base_values = base_values.and_then(|values| {
                if own_level {
                    values.own
                } else {
                    Some(&values.held[level_index][..])
                }
            });
            let soft = own_level && own == OwnRows::Elastic;
            // As in the Clarabel path: x₀ must be feasible.
            let contain = contain_point && !own_level;
            for row in 0..rows {
                let (lower, upper) = (lower_bounds[row], upper_bounds[row]);
                if !is_active(lower, upper) {
                    continue;
                }
                let margin = row_tolerance(tolerance, lower, upper);
                let mut base_value = level_base_values.map(|values| values[row]);
                let (lower, upper, role) = if soft {
                    (lower, upper, Role::Soft)
                } else {
                    let (mut lower, mut upper) = (lower - margin, upper + margin);
                    if contain {
                        let value = sparse.row_dot(row, point);
                        lower = lower.min(value);
                        upper = upper.max(value);
                        // The primal solver starts at x₀: it need not take
                        // the same product again.
                        if solver == QpSolverKind::Primal {
                            base_value = Some(value);
                        }
                    }
                    (lower, upper, Role::Hard)
                };
                let pushed = self.solver.push_row(Row {
                    level: level_index,
                    row,
                    lower,
                    upper,
                    role,
                    norm: norms[row],
                    tolerance: TERMINATION * margin,
                    margin,
                    tight: 2.0 * margin,
                    hint: level_hints[row],
                    base_value,
                });
                if !pushed {
                    return false;
                }
            }
        }
        true
    }

    fn limits(&self, columns: usize, problem: &Problem) -> Limits {
        let rows = self.solver.rows().len();
        Limits {
            rank_tolerance: problem.settings.rank_tolerance,
            max_iterations: (ACTIVE_SET_ITERATIONS * (columns + rows) + 20) as u32,
        }
    }
}
