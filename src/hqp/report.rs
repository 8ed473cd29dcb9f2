//! What a solve reports: per-level outcomes and the status of the whole solve.

use std::time::Duration;

/// Outcome of one level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LevelStatus {
    /// The level optimum was found (its slack may be nonzero).
    Optimal,
    /// Clarabel stopped at reduced accuracy; the point is usable.
    Inaccurate,
    /// Clarabel found the level's QP infeasible (should not happen: the
    /// elastic QP is always feasible); the level was skipped.
    Infeasible,
    /// Clarabel hit `max_iterations` (or its time limit); the level was
    /// skipped.
    MaxIterations,
    /// Clarabel failed numerically; the level was skipped.
    NumericalError,
    /// The level was not reached (invalid input or not solved yet).
    NotSolved,
}

impl LevelStatus {
    pub(super) fn is_usable(self) -> bool {
        matches!(self, Self::Optimal | Self::Inaccurate)
    }
}

/// How a level was solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LevelMethod {
    /// Nothing to do: no active rows, no freedom left, or the current point
    /// already meets the level's inequalities.
    Trivial,
    /// Least squares in the null space of the levels above, no QP.
    LeastSquares,
    /// At least one QP (active set or Clarabel, see [`LevelReport::solver`]).
    QuadraticProgram,
}

/// What happened at one level during the last [`HierarchicalQp::solve`](super::HierarchicalQp::solve).
#[derive(Clone, Debug)]
pub struct LevelReport {
    /// Outcome of the level.
    pub status: LevelStatus,
    /// How the level was solved.
    pub method: LevelMethod,
    /// Iterations summed over the level's QPs (0 without a QP): active-set
    /// iterations plus Clarabel iterations, see the two fields below.
    pub iterations: u32,
    /// Which QP solver produced the level's answer.
    pub solver: QpSolver,
    /// Active-set iterations (one per working-set change) summed over the
    /// level's QPs.
    pub active_set_iterations: u32,
    /// Clarabel interior-point iterations summed over the level's QPs.
    pub clarabel_iterations: u32,
    /// Wall time of the whole level: projection, least squares and QPs.
    pub solve_time: Duration,
    /// ‖w*‖: Euclidean norm of the level's equality residuals `A x − b` and
    /// inequality violations at the returned x, in the rows' units.
    pub slack_norm: f64,
}

impl LevelReport {
    pub(super) fn not_solved() -> Self {
        Self {
            status: LevelStatus::NotSolved,
            method: LevelMethod::Trivial,
            iterations: 0,
            solver: QpSolver::None,
            active_set_iterations: 0,
            clarabel_iterations: 0,
            solve_time: Duration::ZERO,
            slack_norm: 0.0,
        }
    }
}

/// Which solver answered a level's QPs ([`LevelReport::solver`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpSolver {
    /// No QP was needed.
    None,
    /// The dense active-set solvers (the default).
    ActiveSet,
    /// Clarabel, because [`HierarchicalQp::set_use_clarabel`](super::HierarchicalQp::set_use_clarabel) asked for it.
    Clarabel,
    /// The active-set solver failed (iteration limit or numerical trouble)
    /// on at least one of the level's QPs, and Clarabel solved it instead.
    ClarabelFallback,
}

/// Outcome of a whole [`HierarchicalQp::solve`](super::HierarchicalQp::solve).
///
/// Whether x may be used follows from the variant alone: it is usable
/// after `Solved`, `Inaccurate` and `LevelFailed`, a best effort after
/// `HardInfeasible`, and zero after every other status. When more than one
/// applies, the first in this order is returned: `HardFailed`,
/// `HardInfeasible`, `LevelFailed`, `Inaccurate`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HqpStatus {
    /// Every level optimal and the hard level (0) met.
    Solved,
    /// Some level (or the final regularisation) is inaccurate but usable.
    Inaccurate,
    /// The hard level's optimal slack is not zero; x is the best effort of
    /// the cascade (closest to the hard level, then the tasks).
    HardInfeasible,
    /// Task level `level` (≥ 1, the first such level) failed numerically
    /// and was skipped; the lower levels still ran without it. x is finite
    /// and meets the hard level.
    /// [`HierarchicalQp::reports`](super::HierarchicalQp::reports) says how
    /// every level ended.
    LevelFailed {
        /// Index of the first failed level.
        level: usize,
    },
    /// The hard level's own solve failed numerically, or the final x is
    /// not finite: x is zero and must not be used.
    HardFailed,
    /// A NaN or infinity in a matrix, a target or a finite bound; x is zero.
    /// [`HierarchicalQp::input_issue`](super::HierarchicalQp::input_issue)
    /// says where.
    NonFinite,
    /// Crossed or unreachable bounds (`l > u`, `l = +∞` or `u = −∞`); x is
    /// zero. [`HierarchicalQp::input_issue`](super::HierarchicalQp::input_issue)
    /// says where.
    Invalid,
    /// A level's array shapes changed since construction; x is zero.
    /// [`HierarchicalQp::input_issue`](super::HierarchicalQp::input_issue)
    /// says where.
    ShapeChanged,
}
