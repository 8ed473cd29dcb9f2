//! Hierarchical (strict-priority) quadratic programming.
//!
//! A [`HierarchicalQp`] holds `L` [`Level`]s over one decision vector
//! x ∈ Rⁿ. Level 0 has the highest priority and is the *hard* level. Level k
//! has equality rows `A_k x = b_k` and inequality rows `l_k ≤ C_k x ≤ u_k`
//! and minimises `½‖w‖²` over the slacks of its rows
//! (`A_k x − b_k = w_e`, `l_k ≤ C_k x + w_i ≤ u_k`) while every higher level
//! is held at its optimum: its equality values `A_j x` stay at `A_j x_j*` and
//! its inequality rows stay inside `[l_j − w_j*, u_j − w_j*]` (widened by
//! `feasibility_tolerance` against round-off). After the last level the
//! minimum-norm x of what is left is returned, which makes x unique.
//!
//! # Algorithm
//!
//! The cascade keeps `x = x₀ + Z z` with Z an orthonormal basis of the
//! freedom left by the equalities solved so far (Z = I at the start):
//!
//! 1. The equality rows are projected (`A Z`, `b − A x₀`) and solved as a
//!    rank-revealing least-squares problem (column-pivoted Householder QR of
//!    `(A Z)ᵀ`, rank relative to `rank_tolerance` times the largest row norm
//!    of A). The same factorisation rotates Z so that its leading `rank`
//!    columns span the row space of `A Z` and the rest its null space.
//! 2. If the least-squares point satisfies every held inequality and the
//!    level's own inequalities, it is the level optimum: no QP is solved.
//! 3. Otherwise a QP is solved: for an equality-only level, the
//!    least-squares objective under the held inequalities; for a level
//!    with inequalities, first a feasibility QP (closest point to the
//!    least-squares point inside the least-squares-optimal set that meets
//!    all inequalities: if it exists the slack is zero), and only if that is
//!    infeasible the elastic QP in (z, w). The final regularisation is a
//!    minimum-norm QP under the held rows.
//! 4. The QPs are solved by the dense active-set solvers of the
//!    `active_set` module: the feasibility and minimum-norm QPs (`½‖z‖²`,
//!    strictly convex) by the Goldfarb–Idnani dual method, which starts at
//!    the unconstrained minimum and proves infeasibility; the least-squares
//!    and elastic QPs by a primal active-set method on the least-squares
//!    form, started from x₀ (which meets every held row). Their objective
//!    ignores the directions the level's equalities do not see; the primal
//!    method takes minimum-norm least-squares steps on each face, so these
//!    directions need no regularisation and the answer is exact (any point
//!    of the level's optimal set would do: the set, not the point, is what
//!    the lower levels see). Rows enter only when they matter: the dual
//!    method adds violated rows, the primal one rows that block a step.
//!    Each QP remembers its final working set (and the primal one its
//!    answer) for the next solve: the dual method adds the remembered rows
//!    first, the primal one jumps to the optimum of the remembered face near
//!    the previous answer (see `ActiveSet::crash`). If an active-set solve
//!    fails (iteration limit, numerical trouble) or its answer does not pass
//!    the same row check as a Clarabel answer, that QP is solved by Clarabel
//!    instead (`QpSolver::ClarabelFallback` in the report);
//!    [`HierarchicalQp::set_use_clarabel`] forces Clarabel everywhere. The
//!    Clarabel path starts from a working set (rows the unconstrained point
//!    violates, plus rows active at this level's QP answer of the previous
//!    solve) and adds violated rows until its answer meets all of them. A
//!    least-squares QP whose objective ignores some directions is solved
//!    twice there (see `Cascade::run_least_squares_qp`) so the
//!    interior-point answer does not drift across the polytope in those
//!    directions.
//! 5. x₀ moves to the level optimum, Z shrinks to the null space of `A Z`
//!    (the optimal `A x` of a convex least-squares problem is unique) and the
//!    level's inequality rows join the held set with their optimal slack.
//!
//! # Tolerances
//!
//! Each inequality row has a round-off allowance
//! `τ = feasibility_tolerance · max(1, |l|, |u|)` (finite bounds only). QPs
//! widen held rows (and the rows of a feasibility QP) by τ; a point counts as
//! meeting a row, and a least-squares point is accepted, within 2τ. So a
//! lower level can move a higher level's inequality value by at most about
//! 2τ past its held bound, and never changes a higher level's `A x`. The hard
//! level is met when every residual is within 2τ (equalities:
//! `2 · feasibility_tolerance · max(1, |b|)`). The active-set QPs meet
//! their (widened) rows to within `TERMINATION · τ` (1 % of τ); their
//! multipliers count as nonnegative above −10⁻¹⁰ of the gradient scale.
//!
//! All buffers are sized at construction from n and the per-level row counts.
//! The least-squares path and the active-set QPs do not allocate (tested
//! with a counting allocator); building a Clarabel solver does, so only the
//! Clarabel path (forced, or as a fallback) allocates.

#![deny(unsafe_code)]

mod active_set;
mod dense;
mod error;
mod level;
mod qp;
mod report;
mod settings;
mod validate;

pub use self::error::{HqpError, InputIssue, InputIssueKind, LevelField};
pub use self::level::Level;
pub use self::report::{HqpStatus, LevelMethod, LevelReport, LevelStatus, QpSolver};
pub use self::settings::HqpSettings;

use std::time::Instant;

use clarabel::solver::{DefaultSettings, SolverStatus};
use nalgebra::{DMatrix, DVector};

use self::active_set::{ActiveSet, Limits, Role, Row, RowHint, Space, Status};
use self::qp::QpWorkspace;
use self::validate::LevelShape;

/// How many times a QP is re-solved with newly violated rows added before
/// every row is put in (the last round is then exact by construction).
const MAX_ROUNDS: usize = 6;

/// Weight, relative to the least-squares Hessian, that keeps the directions
/// a level's objective ignores near the base point in the first solve of a
/// least-squares QP (see `Cascade::run_least_squares_qp`). Without it the
/// interior-point answer drifts to the middle of the polytope in those
/// directions and violates rows left out of the working set.
const NULL_SPACE_WEIGHT: f64 = 1e-8;

/// Half-width of the box of the exact second solve of a least-squares QP,
/// relative to the largest first-stage coordinate (at least 1). The biased
/// first answer can sit well away from the nearest exact optimum on
/// ill-conditioned problems (1e-2 was measurably too tight), while the box
/// only has to stop the drift, not to be small.
const TRUST_RADIUS: f64 = 1.0;

/// A row within this many row tolerances of a bound counts as active when
/// the working set of the next solve is seeded.
const ACTIVE_MARGIN: f64 = 10.0;

/// Iteration limit of an active-set solve, per coordinate and row of the
/// QP (plus a constant): above what a cold solve takes (at most about one
/// per coordinate and row seen), it only stops cycling, after which Clarabel
/// solves the QP.
const ACTIVE_SET_ITERATIONS: usize = 2;

/// An active-set QP stops once no row is violated by more than this
/// fraction of its row tolerance (the rows are already widened by one row
/// tolerance, and an answer is accepted within two).
const TERMINATION: f64 = 1e-2;

/// Strict-convexity term added to the least-squares Hessian, relative to its
/// largest diagonal entry: far below any tolerance, so it only makes the
/// interior-point iterations well posed along directions the level ignores.
const HESSIAN_REGULARIZATION: f64 = 1e-12;

/// Bookkeeping of the QPs of one level.
#[derive(Clone, Copy, Debug, Default)]
struct QpStats {
    active_set_iterations: u32,
    clarabel_iterations: u32,
    active_set: bool,
    clarabel: bool,
    fallback: bool,
}

impl QpStats {
    fn solver(&self) -> QpSolver {
        if self.fallback {
            QpSolver::ClarabelFallback
        } else if self.clarabel {
            QpSolver::Clarabel
        } else if self.active_set {
            QpSolver::ActiveSet
        } else {
            QpSolver::None
        }
    }
}

/// Strict-priority cascade of least-squares problems; see the module docs.
pub struct HierarchicalQp {
    n: usize,
    levels: Vec<Level>,
    shapes: Vec<LevelShape>,
    settings: HqpSettings,
    solution: DVector<f64>,
    reports: Vec<LevelReport>,
    /// Report of the final minimum-norm level.
    regularization_report: LevelReport,
    input_issue: Option<InputIssue>,
    cascade: Cascade,
}

impl HierarchicalQp {
    /// Builds a solver for x ∈ Rⁿ with `levels` in decreasing priority
    /// (index 0 is the hard level). Every level must have
    /// `equality_matrix` `m_e × n`, `equality_target` `m_e`,
    /// `inequality_matrix` `m_i × n` and bounds of length `m_i`; those row
    /// counts are then fixed.
    pub fn new(n: usize, levels: Vec<Level>, settings: HqpSettings) -> Result<Self, HqpError> {
        settings.validate()?;
        if n == 0 {
            return Err(HqpError::EmptyDecisionVector);
        }
        let mut shapes = Vec::with_capacity(levels.len());
        for (index, level) in levels.iter().enumerate() {
            let shape = LevelShape::of(level);
            if let Some(mismatch) = validate::shape_mismatch(level, shape, n) {
                return Err(HqpError::ShapeMismatch {
                    level: index,
                    name: level.name.clone(),
                    field: mismatch.field,
                    expected_rows: mismatch.expected.0,
                    expected_columns: mismatch.expected.1,
                    got_rows: mismatch.got.0,
                    got_columns: mismatch.got.1,
                });
            }
            shapes.push(shape);
        }
        let cascade = Cascade::new(n, &shapes, &settings);
        let reports = vec![LevelReport::not_solved(); levels.len()];
        Ok(Self {
            n,
            levels,
            shapes,
            settings,
            solution: DVector::zeros(n),
            reports,
            regularization_report: LevelReport::not_solved(),
            input_issue: None,
            cascade,
        })
    }

    /// Solve every QP with Clarabel (the interior-point path that preceded
    /// the active-set solvers) instead of the dense active-set solvers, for
    /// comparison. Default false: active set, Clarabel only as a fallback.
    pub fn set_use_clarabel(&mut self, use_clarabel: bool) {
        self.cascade.use_clarabel = use_clarabel;
    }

    /// Whether every QP is solved with Clarabel (see
    /// [`set_use_clarabel`](Self::set_use_clarabel)).
    pub fn use_clarabel(&self) -> bool {
        self.cascade.use_clarabel
    }

    /// What happened in the final minimum-norm level (`regularization > 0`)
    /// during the last solve; `NotSolved` when it was switched off.
    pub fn regularization_report(&self) -> &LevelReport {
        &self.regularization_report
    }

    /// Dimension n of x.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of levels L (the internal regularisation not counted).
    pub fn level_count(&self) -> usize {
        self.levels.len()
    }

    /// Level `k` (0 = highest priority). Panics if `k ≥ level_count()`,
    /// like slice indexing.
    pub fn level(&self, k: usize) -> &Level {
        &self.levels[k]
    }

    /// Level `k` for overwriting its rows in place between solves. Shapes
    /// must not change: if they do, [`solve`](Self::solve) returns
    /// [`HqpStatus::Failed`]. Panics if `k ≥ level_count()`.
    pub fn level_mut(&mut self, k: usize) -> &mut Level {
        &mut self.levels[k]
    }

    /// Settings the solver was built with.
    pub fn settings(&self) -> &HqpSettings {
        &self.settings
    }

    /// x of the last solve, length n (zeros before the first solve and after
    /// invalid input).
    pub fn solution(&self) -> &DVector<f64> {
        &self.solution
    }

    /// One report per level of the last solve.
    pub fn reports(&self) -> &[LevelReport] {
        &self.reports
    }

    /// The first bad input of the last solve, if it returned
    /// [`HqpStatus::NonFinite`], [`HqpStatus::Invalid`] or failed because a
    /// shape changed.
    pub fn input_issue(&self) -> Option<InputIssue> {
        self.input_issue
    }

    /// Runs the cascade on the current level data.
    pub fn solve(&mut self) -> HqpStatus {
        for report in &mut self.reports {
            *report = LevelReport::not_solved();
        }
        self.regularization_report = LevelReport::not_solved();
        self.input_issue = None;
        if let Some(issue) = validate::first_issue(&self.levels, &self.shapes, self.n) {
            self.input_issue = Some(issue);
            self.solution.fill(0.0);
            return match issue.kind {
                InputIssueKind::NonFinite => HqpStatus::NonFinite,
                InputIssueKind::InvalidBounds => HqpStatus::Invalid,
                InputIssueKind::ShapeChanged => HqpStatus::Failed,
            };
        }

        self.cascade.reset(&self.levels);
        let mut failed = false;
        let mut inaccurate = false;
        let mut hard_infeasible = false;
        for index in 0..self.levels.len() {
            let outcome = self
                .cascade
                .solve_level(&self.levels, index, &self.settings);
            match outcome.report.status {
                LevelStatus::Optimal => {}
                LevelStatus::Inaccurate => inaccurate = true,
                _ => failed = true,
            }
            if index == 0 && !outcome.met {
                hard_infeasible = true;
            }
            self.reports[index] = outcome.report;
        }
        if self.settings.regularization > 0.0 {
            let report = self
                .cascade
                .solve_regularization(&self.levels, &self.settings);
            match report.status {
                LevelStatus::Optimal => {}
                // x still holds every level's optimum, only not the
                // minimum-norm one.
                _ => inaccurate = true,
            }
            self.regularization_report = report;
        }
        self.solution.copy_from(&self.cascade.point);
        if !self.solution.iter().all(|value| value.is_finite()) {
            self.solution.fill(0.0);
            return HqpStatus::Failed;
        }
        if failed {
            HqpStatus::Failed
        } else if hard_infeasible {
            HqpStatus::HardInfeasible
        } else if inaccurate {
            HqpStatus::Inaccurate
        } else {
            HqpStatus::Solved
        }
    }
}

/// Result of one level inside the cascade.
struct LevelOutcome {
    report: LevelReport,
    /// The level's slack is zero within tolerance.
    met: bool,
}

/// The objective of a primal active-set solve.
#[derive(Clone, Copy)]
enum PrimalObjective {
    /// The level's least-squares objective through the first `rank`
    /// rotated basis columns.
    Level { rank: usize },
    /// `½‖x₀ + Z z‖²`, the final regularization.
    MinimumNorm,
}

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
/// directions (coordinates `rank..`): see [`Cascade::run_least_squares_qp`].
#[derive(Clone, Copy, Debug, PartialEq)]
enum Stage {
    /// Weight `NULL_SPACE_WEIGHT` on the ignored directions: slightly biased,
    /// but the answer stays near the base point, so few rows are needed.
    Discover,
    /// Exact objective, ignored directions boxed to `radius` around the
    /// `Discover` answer (which lies that close to an exact optimum).
    Refine { radius: f64 },
}

/// How the level's own inequality rows enter a QP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum OwnRows {
    /// Not at all (equality-only level, final regularisation).
    Skip,
    /// As hard rows, widened by the feasibility tolerance.
    Hard,
    /// With one slack w per row in the objective.
    Elastic,
}

/// Which buffer a row check evaluates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum PointBuffer {
    Candidate,
    Trial,
}

/// State and scratch of the cascade; separate from the levels so that
/// borrowing the (read-only) levels and the (mutable) buffers never clash.
struct Cascade {
    n: usize,
    max_equality_rows: usize,
    /// x₀, length n.
    point: DVector<f64>,
    /// Column-major n × n; its first `freedom` columns are Z.
    basis: DMatrix<f64>,
    freedom: usize,
    /// Z is still the identity (lets the first level skip `A Z`).
    basis_is_identity: bool,
    /// Held bounds `l − w*`, `u − w*` of each solved level's inequality rows.
    held_lower: Vec<DVector<f64>>,
    held_upper: Vec<DVector<f64>>,
    /// Levels 0..held_levels have their inequality rows in the held set.
    held_levels: usize,
    /// Per level and inequality row: is the row in the current QP.
    working: Vec<Vec<bool>>,
    /// Per QP context (level index, or L for the final regularisation),
    /// level and inequality row: was the row active at the last QP answer.
    remembered: Vec<Vec<Vec<bool>>>,
    /// Euclidean norm of every inequality row of every level.
    row_norms: Vec<Vec<f64>>,
    /// `A Z`, column-major with leading dimension `max_equality_rows`.
    projected: Vec<f64>,
    /// `(A Z)ᵀ` and then its pivoted QR, leading dimension n.
    factor: Vec<f64>,
    permutation: Vec<usize>,
    tau: Vec<f64>,
    /// QR of `R₁ᵀ` for rank-deficient least squares, leading dimension
    /// `max_equality_rows`.
    second_factor: Vec<f64>,
    second_permutation: Vec<usize>,
    second_tau: Vec<f64>,
    /// `Πᵀ (b − A x₀)`, length `max_equality_rows`.
    permuted_target: Vec<f64>,
    /// Least-squares coordinates y, length n.
    coordinates: Vec<f64>,
    /// Row values or residuals, length max(n, all row counts).
    values: Vec<f64>,
    /// `C Z` of one level, column-major with leading dimension
    /// `max_inequality_rows`.
    row_projection: Vec<f64>,
    max_inequality_rows: usize,
    /// One projected row, length n.
    row_buffer: Vec<f64>,
    /// Scratch of length n.
    scratch: Vec<f64>,
    /// Unconstrained least-squares point, length n.
    candidate: DVector<f64>,
    /// QP base point and result, length n.
    base: DVector<f64>,
    trial: DVector<f64>,
    /// First-stage answer of a least-squares QP: coordinates (length n) and
    /// point (length n).
    trust_center: Vec<f64>,
    fallback: DVector<f64>,
    qp: QpWorkspace,
    /// Solve every QP with Clarabel.
    use_clarabel: bool,
    /// Dense active-set solvers.
    active: ActiveSet,
    /// Warm start of the active-set solvers: per QP (`2 · context + kind`,
    /// context = level index or L for the final regularisation, kind 0 for
    /// the dual solver, 1 for the primal one), level and inequality row:
    /// the row's state in the final working set of the previous solve
    /// (0 if not in it).
    memory: Vec<Vec<Vec<RowHint>>>,
    /// The solution of the same QP in the previous solve (x-space), for
    /// the primal warm start, and whether there is one.
    memory_points: Vec<DVector<f64>>,
    memory_valid: Vec<bool>,
}

impl Cascade {
    fn new(n: usize, shapes: &[LevelShape], settings: &HqpSettings) -> Self {
        let max_equality_rows = shapes.iter().map(|s| s.equality_rows).max().unwrap_or(0);
        let max_inequality_rows = shapes.iter().map(|s| s.inequality_rows).max().unwrap_or(0);
        let total_inequality_rows: usize = shapes.iter().map(|s| s.inequality_rows).sum();
        let values_length = n.max(max_equality_rows).max(max_inequality_rows);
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
            n,
            max_equality_rows,
            point: DVector::zeros(n),
            basis: DMatrix::identity(n, n),
            freedom: n,
            basis_is_identity: true,
            held_lower: shapes
                .iter()
                .map(|s| DVector::zeros(s.inequality_rows))
                .collect(),
            held_upper: shapes
                .iter()
                .map(|s| DVector::zeros(s.inequality_rows))
                .collect(),
            held_levels: 0,
            working: shapes
                .iter()
                .map(|s| vec![false; s.inequality_rows])
                .collect(),
            remembered: (0..=shapes.len())
                .map(|_| {
                    shapes
                        .iter()
                        .map(|s| vec![false; s.inequality_rows])
                        .collect()
                })
                .collect(),
            row_norms: shapes
                .iter()
                .map(|s| vec![0.0; s.inequality_rows])
                .collect(),
            projected: vec![0.0; max_equality_rows * n],
            factor: vec![0.0; n * max_equality_rows],
            permutation: vec![0; max_equality_rows],
            tau: vec![0.0; n.max(max_equality_rows)],
            second_factor: vec![0.0; max_equality_rows * max_equality_rows],
            second_permutation: vec![0; max_equality_rows],
            second_tau: vec![0.0; max_equality_rows],
            permuted_target: vec![0.0; max_equality_rows],
            coordinates: vec![0.0; n],
            values: vec![0.0; values_length],
            row_projection: vec![0.0; max_inequality_rows * n],
            max_inequality_rows,
            row_buffer: vec![0.0; n],
            scratch: vec![0.0; n.max(max_equality_rows)],
            candidate: DVector::zeros(n),
            base: DVector::zeros(n),
            trial: DVector::zeros(n),
            trust_center: vec![0.0; n],
            fallback: DVector::zeros(n),
            // Every inequality row contributes at most two rows, and so does
            // every coordinate of a trust box.
            qp: QpWorkspace::new(
                n,
                max_inequality_rows,
                2 * (total_inequality_rows + n),
                clarabel_settings,
            ),
            use_clarabel: false,
            active: ActiveSet::new(
                n,
                // The regularization's objective has one row per remaining
                // degree of freedom, up to n.
                n,
                total_inequality_rows,
                max_inequality_rows,
                shapes.len(),
            ),
            memory: (0..2 * (shapes.len() + 1))
                .map(|_| {
                    shapes
                        .iter()
                        .map(|s| vec![RowHint::Free; s.inequality_rows])
                        .collect()
                })
                .collect(),
            memory_points: (0..2 * (shapes.len() + 1))
                .map(|_| DVector::zeros(n))
                .collect(),
            memory_valid: vec![false; 2 * (shapes.len() + 1)],
        }
    }

    fn reset(&mut self, levels: &[Level]) {
        self.point.fill(0.0);
        self.basis.fill_with_identity();
        self.basis_is_identity = true;
        self.freedom = self.n;
        self.held_levels = 0;
        for (norms, level) in self.row_norms.iter_mut().zip(levels) {
            let matrix = &level.inequality_matrix;
            norms.fill(0.0);
            let rows = matrix.nrows();
            if rows > 0 {
                for column in matrix.as_slice().chunks_exact(rows) {
                    for (norm, value) in norms.iter_mut().zip(column) {
                        *norm += value * value;
                    }
                }
            }
            for norm in norms.iter_mut() {
                *norm = norm.sqrt();
            }
        }
    }

    fn solve_level(
        &mut self,
        levels: &[Level],
        index: usize,
        settings: &HqpSettings,
    ) -> LevelOutcome {
        let start = Instant::now();
        let level = &levels[index];
        let has_equalities = level.equality_rows() > 0;
        let has_inequalities = (0..level.inequality_rows())
            .any(|row| is_active(level.inequality_lower[row], level.inequality_upper[row]));

        let mut method = LevelMethod::Trivial;
        let mut status = LevelStatus::Optimal;
        let mut iterations = 0;
        let mut rank = 0;
        if has_equalities && self.freedom > 0 {
            rank = self.least_squares(level, settings);
            method = LevelMethod::LeastSquares;
        } else {
            self.candidate.copy_from(&self.point);
        }

        for flags in self.working.iter_mut().take(index + 1) {
            flags.fill(false);
        }
        let own = if has_inequalities {
            OwnRows::Hard
        } else {
            OwnRows::Skip
        };
        let violated = self.flag_violations(levels, index, own, PointBuffer::Candidate, settings);

        let mut accepted = true;
        let mut stats = QpStats::default();
        if violated.total > 0 && self.freedom > 0 {
            method = LevelMethod::QuadraticProgram;
            self.recall_active(index, own);
            let mut solved = false;
            if !has_inequalities {
                status = self.least_squares_stage(
                    levels,
                    index,
                    rank,
                    OwnRows::Skip,
                    settings,
                    &mut stats,
                );
                solved = status.is_usable();
            } else {
                // Zero slack is possible only inside the least-squares
                // optimal set; look there first, as a hard-constrained QP
                // (closest point to the least-squares point), and solve the
                // elastic QP only if that one is infeasible.
                if self.freedom > rank {
                    let qp_status = self.proximal_stage(levels, index, rank, settings, &mut stats);
                    if qp_status.is_usable() {
                        status = qp_status;
                        solved = true;
                    }
                }
                if !solved {
                    status = self.least_squares_stage(
                        levels,
                        index,
                        rank,
                        OwnRows::Elastic,
                        settings,
                        &mut stats,
                    );
                    solved = status.is_usable();
                }
            }
            iterations = stats.active_set_iterations + stats.clarabel_iterations;
            if solved {
                self.candidate.copy_from(&self.trial);
            } else {
                accepted = false;
            }
        }

        if accepted {
            self.point.copy_from(&self.candidate);
            if rank > 0 {
                // The rotated basis holds the row space of A Z in its first
                // `rank` columns; what is left is the null space.
                let n = self.n;
                let data = self.basis.as_mut_slice();
                for column in 0..self.freedom - rank {
                    data.copy_within((column + rank) * n..(column + rank + 1) * n, column * n);
                }
                self.freedom -= rank;
            }
        }

        let (slack_norm, met) = self.hold_level(level, index, settings);
        LevelOutcome {
            report: LevelReport {
                status,
                method,
                iterations,
                solver: stats.solver(),
                active_set_iterations: stats.active_set_iterations,
                clarabel_iterations: stats.clarabel_iterations,
                solve_time: start.elapsed(),
                slack_norm,
            },
            met,
        }
    }

    /// Final level `min ½‖x‖²` in the remaining freedom under all held
    /// inequalities.
    fn solve_regularization(&mut self, levels: &[Level], settings: &HqpSettings) -> LevelReport {
        let start = Instant::now();
        let mut report = LevelReport::not_solved();
        report.status = LevelStatus::Optimal;
        if self.freedom == 0 {
            report.solve_time = start.elapsed();
            return report;
        }
        let n = self.n;
        let freedom = self.freedom;
        let basis = self.basis.as_slice();
        // Z orthonormal: the minimiser of ‖x₀ + Z z‖ is z = −Zᵀ x₀.
        for column in 0..freedom {
            self.coordinates[column] =
                -dense::dot(&basis[column * n..(column + 1) * n], self.point.as_slice());
        }
        self.candidate.copy_from(&self.point);
        add_columns(
            self.candidate.as_mut_slice(),
            basis,
            n,
            0,
            &self.coordinates[..freedom],
        );
        report.method = LevelMethod::LeastSquares;

        for flags in self.working.iter_mut() {
            flags.fill(false);
        }
        let index = self.held_levels;
        let violated = self.flag_violations(
            levels,
            index,
            OwnRows::Skip,
            PointBuffer::Candidate,
            settings,
        );
        if violated.total == 0 {
            self.point.copy_from(&self.candidate);
            report.solve_time = start.elapsed();
            return report;
        }
        report.method = LevelMethod::QuadraticProgram;
        self.recall_active(index, OwnRows::Skip);
        let mut stats = QpStats::default();
        let mut status = LevelStatus::NumericalError;
        let mut solved = false;
        if !self.use_clarabel {
            // ½‖x₀ + Z z‖² is ½‖z'‖² around the minimum-norm point.
            let slot = 2 * index;
            let outcome = self.run_dual(levels, index, OwnRows::Skip, 0, freedom, slot, settings);
            stats.active_set = true;
            stats.active_set_iterations += outcome.iterations;
            if outcome.status == Status::Optimal {
                status = LevelStatus::Optimal;
                solved = true;
            } else {
                // The dual method has to decide feasibility, and at an
                // ill-conditioned vertex (multipliers of 1e7) round-off
                // can make it call this QP infeasible. x₀ meets every
                // held row, so the primal method, which starts there and
                // never has to decide, is the next try.
                let outcome = self.run_primal(
                    levels,
                    index,
                    PrimalObjective::MinimumNorm,
                    OwnRows::Skip,
                    settings,
                );
                stats.active_set_iterations += outcome.iterations;
                if outcome.status == Status::Optimal {
                    status = LevelStatus::Optimal;
                    solved = true;
                } else {
                    stats.fallback = true;
                }
            }
        }
        if !solved {
            stats.clarabel = true;
            self.base.copy_from(&self.point);
            let (qp_status, qp_iterations) = self.run_qp(
                levels,
                index,
                Objective::MinimumNorm,
                OwnRows::Skip,
                0,
                freedom,
                settings,
            );
            stats.clarabel_iterations += qp_iterations;
            status = qp_status;
        }
        if status.is_usable() {
            self.point.copy_from(&self.trial);
        }
        report.status = status;
        report.solver = stats.solver();
        report.active_set_iterations = stats.active_set_iterations;
        report.clarabel_iterations = stats.clarabel_iterations;
        report.iterations = stats.active_set_iterations + stats.clarabel_iterations;
        report.solve_time = start.elapsed();
        report
    }

    /// The feasibility QP of a level with inequality rows: the point of
    /// the least-squares optimal set (`candidate` plus the basis columns
    /// `rank..freedom`) closest to the least-squares point that meets every
    /// held and own row. The answer goes to `trial`; `Infeasible` means the
    /// level's slack cannot be zero.
    fn proximal_stage(
        &mut self,
        levels: &[Level],
        index: usize,
        rank: usize,
        settings: &HqpSettings,
        stats: &mut QpStats,
    ) -> LevelStatus {
        let columns = self.freedom - rank;
        if !self.use_clarabel {
            let outcome = self.run_dual(levels, index, OwnRows::Hard, rank, columns, 2 * index, settings);
            stats.active_set = true;
            stats.active_set_iterations += outcome.iterations;
            match outcome.status {
                Status::Optimal => return LevelStatus::Optimal,
                Status::Infeasible => return LevelStatus::Infeasible,
                Status::Failed => stats.fallback = true,
            }
        }
        stats.clarabel = true;
        self.base.copy_from(&self.candidate);
        let (status, iterations) = self.run_qp(
            levels,
            index,
            Objective::Proximal,
            OwnRows::Hard,
            rank,
            columns,
            settings,
        );
        stats.clarabel_iterations += iterations;
        status
    }

    /// The level's least-squares QP over all current coordinates around
    /// x₀ under the held rows, with the level's own rows elastic (`own` =
    /// `Elastic`) or absent (`Skip`). The answer goes to `trial`.
    fn least_squares_stage(
        &mut self,
        levels: &[Level],
        index: usize,
        rank: usize,
        own: OwnRows,
        settings: &HqpSettings,
        stats: &mut QpStats,
    ) -> LevelStatus {
        if !self.use_clarabel {
            let outcome = self.run_primal(levels, index, PrimalObjective::Level { rank }, own, settings);
            stats.active_set = true;
            stats.active_set_iterations += outcome.iterations;
            if outcome.status == Status::Optimal {
                return LevelStatus::Optimal;
            }
            stats.fallback = true;
        }
        stats.clarabel = true;
        self.base.copy_from(&self.point);
        let (status, iterations) = self.run_least_squares_qp(levels, index, rank, own, settings);
        stats.clarabel_iterations += iterations;
        status
    }

    /// Lists the rows of an active-set QP: held rows of levels
    /// `0..held_levels` (widened by their tolerance; with `contain_point`
    /// also widened to contain x₀) and, unless `own` is `Skip`, the level's
    /// own rows (`Hard`: widened, `Elastic`: exact and soft). Warm flags
    /// come from memory `slot`. Returns false if a buffer is too small.
    fn list_rows(
        &mut self,
        levels: &[Level],
        index: usize,
        own: OwnRows,
        contain_point: bool,
        slot: usize,
        settings: &HqpSettings,
    ) -> bool {
        let tolerance = settings.feasibility_tolerance;
        let last = if own == OwnRows::Skip {
            self.held_levels
        } else {
            index + 1
        };
        self.active.clear();
        for (level_index, level) in levels.iter().enumerate().take(last) {
            let rows = level.inequality_rows();
            if rows == 0 {
                continue;
            }
            let own_level = level_index >= self.held_levels;
            if contain_point && !own_level {
                dense::multiply(
                    level.inequality_matrix.as_slice(),
                    rows,
                    self.point.as_slice(),
                    self.n,
                    &mut self.values,
                    rows,
                    rows,
                    self.n,
                    1,
                );
            }
            for row in 0..rows {
                let (lower, upper) = if own_level {
                    (level.inequality_lower[row], level.inequality_upper[row])
                } else {
                    (
                        self.held_lower[level_index][row],
                        self.held_upper[level_index][row],
                    )
                };
                if !is_active(lower, upper) {
                    continue;
                }
                let margin = row_tolerance(tolerance, lower, upper);
                let (lower, upper, role) = if own_level && own == OwnRows::Elastic {
                    (lower, upper, Role::Soft)
                } else {
                    let (mut lower, mut upper) = (lower - margin, upper + margin);
                    if contain_point && !own_level {
                        // Exactly as the Clarabel path: x₀ must be feasible.
                        let value = self.values[row];
                        lower = lower.min(value);
                        upper = upper.max(value);
                    }
                    (lower, upper, Role::Hard)
                };
                let pushed = self.active.push_row(Row {
                    level: level_index,
                    row,
                    lower,
                    upper,
                    role,
                    norm: self.row_norms[level_index][row],
                    tolerance: TERMINATION * margin,
                    margin,
                    tight: 2.0 * margin,
                    hint: self.memory[slot][level_index][row],
                });
                if !pushed {
                    return false;
                }
            }
        }
        true
    }

    /// Stores the final working set of the last active-set QP in memory
    /// `slot`.
    fn remember_working_set(&mut self, slot: usize) {
        for flags in self.memory[slot].iter_mut() {
            flags.fill(RowHint::Free);
        }
        for (i, row) in self.active.rows().iter().enumerate() {
            self.memory[slot][row.level][row.row] = self.active.working_state(i);
        }
    }

    fn limits(&self, columns: usize, settings: &HqpSettings) -> Limits {
        let rows = self.active.rows().len();
        Limits {
            rank_tolerance: settings.rank_tolerance,
            max_iterations: (ACTIVE_SET_ITERATIONS * (columns + rows) + 20) as u32,
        }
    }

    /// `min ½‖z‖²` over basis columns `first..first + columns` around
    /// `candidate` with the dual active-set solver; the answer goes to
    /// `trial` once it passes [`ActiveSet::verify`].
    #[allow(clippy::too_many_arguments)]
    fn run_dual(
        &mut self,
        levels: &[Level],
        index: usize,
        own: OwnRows,
        first: usize,
        columns: usize,
        slot: usize,
        settings: &HqpSettings,
    ) -> active_set::Outcome {
        let failed = active_set::Outcome {
            status: Status::Failed,
            iterations: 0,
        };
        // The minimum-norm level's held set must contain x₀ (see build_qp).
        let contain_point = own == OwnRows::Skip;
        if !self.list_rows(levels, index, own, contain_point, slot, settings) {
            return failed;
        }
        let limits = self.limits(columns, settings);
        let space = Space {
            levels,
            basis: self.basis.as_slice(),
            first,
            columns,
            base: self.candidate.as_slice(),
            reference: None,
        };
        let outcome = self.active.solve_proximal(&space, &limits);
        if outcome.status != Status::Optimal {
            return outcome;
        }
        if !self.active.verify(&space) {
            return active_set::Outcome {
                status: Status::Failed,
                iterations: outcome.iterations,
            };
        }
        self.trial.copy_from_slice(self.active.solution());
        self.remember_working_set(slot);
        outcome
    }

    /// The level's least-squares QP (own rows skipped or elastic) over all
    /// current coordinates around x₀ with the primal active-set solver; the
    /// answer goes to `trial`.
    fn run_primal(
        &mut self,
        levels: &[Level],
        index: usize,
        objective: PrimalObjective,
        own: OwnRows,
        settings: &HqpSettings,
    ) -> active_set::Outcome {
        let failed = active_set::Outcome {
            status: Status::Failed,
            iterations: 0,
        };
        let slot = 2 * index + 1;
        let columns = self.freedom;
        if !self.list_rows(levels, index, own, true, slot, settings) {
            return failed;
        }
        let filled = match objective {
            PrimalObjective::Level { rank } => self.fill_objective(levels, index, rank, columns),
            PrimalObjective::MinimumNorm => self.fill_minimum_norm_objective(columns),
        };
        if !filled {
            return failed;
        }
        let limits = self.limits(columns, settings);
        let space = Space {
            levels,
            basis: self.basis.as_slice(),
            first: 0,
            columns,
            base: self.point.as_slice(),
            reference: self.memory_valid[slot].then(|| self.memory_points[slot].as_slice()),
        };
        let outcome = self.active.solve_least_squares(&space, &limits);
        self.memory_valid[slot] = false;
        if outcome.status != Status::Optimal {
            return outcome;
        }
        if !self.active.verify(&space) {
            return active_set::Outcome {
                status: Status::Failed,
                iterations: outcome.iterations,
            };
        }
        self.trial.copy_from_slice(self.active.solution());
        self.remember_working_set(slot);
        self.memory_points[slot].copy_from(&self.trial);
        self.memory_valid[slot] = true;
        outcome
    }

    /// The level's least-squares objective in the current coordinates as
    /// `½‖M z − t‖²` with M = [T 0], T the `rank × rank` triangular factor
    /// of the least-squares solve (constant terms dropped).
    fn fill_objective(&mut self, levels: &[Level], index: usize, rank: usize, columns: usize) -> bool {
        let n = self.n;
        let rows = levels[index].equality_rows();
        let stride = self.max_equality_rows;
        let Some((matrix, target)) = self.active.objective_mut(rank, columns) else {
            return false;
        };
        matrix.fill(0.0);
        if rank == 0 {
            return true;
        }
        if rank == rows {
            // ‖R₁ᵀ y − s‖ with R₁ᵀ lower triangular.
            for column in 0..rank {
                for row in column..rank {
                    matrix[row + column * rank] = self.factor[column + row * n];
                }
            }
            target.copy_from_slice(&self.permuted_target[..rank]);
        } else {
            // R₁ᵀ = Q U (second factor): ‖R₁ᵀ y − s‖² = ‖U y − Qᵀ s‖² + const.
            for column in 0..rank {
                for row in 0..=column {
                    matrix[row + column * rank] = self.second_factor[row + column * stride];
                }
            }
            let work = &mut self.scratch[..rows];
            work.copy_from_slice(&self.permuted_target[..rows]);
            for step in 0..rank {
                let tail = &self.second_factor[step * stride + step + 1..step * stride + rows];
                dense::apply_reflector(tail, self.second_tau[step], &mut work[step..]);
            }
            target.copy_from_slice(&work[..rank]);
        }
        true
    }

    /// `½‖x₀ + Z z‖²` as `½‖z − t‖²` (Z orthonormal, constant dropped),
    /// with t = −Zᵀ x₀ already in `coordinates`.
    fn fill_minimum_norm_objective(&mut self, columns: usize) -> bool {
        let Some((matrix, target)) = self.active.objective_mut(columns, columns) else {
            return false;
        };
        matrix.fill(0.0);
        for k in 0..columns {
            matrix[k + k * columns] = 1.0;
        }
        target.copy_from_slice(&self.coordinates[..columns]);
        true
    }

    /// Rank-revealing least squares of the level's equality rows in the
    /// current freedom. Leaves the minimiser in `candidate`, rotates the
    /// basis (leading `rank` columns = row space of `A Z`) and keeps the
    /// factor for a QP objective. Returns the numerical rank.
    fn least_squares(&mut self, level: &Level, settings: &HqpSettings) -> usize {
        let n = self.n;
        let rows = level.equality_rows();
        let freedom = self.freedom;
        let matrix = level.equality_matrix.as_slice();

        // r = b − A x₀
        dense::multiply(
            matrix,
            rows,
            self.point.as_slice(),
            n,
            &mut self.values,
            rows,
            rows,
            n,
            1,
        );
        for (value, target) in self.values[..rows]
            .iter_mut()
            .zip(level.equality_target.iter())
        {
            *value = target - *value;
        }

        if self.basis_is_identity {
            // Z = I (nothing solved yet): A Z is A, skip the product.
            for row in 0..rows {
                for column in 0..freedom {
                    self.factor[column + row * n] = matrix[row + column * rows];
                }
            }
        } else {
            let projected_stride = self.max_equality_rows;
            dense::multiply(
                matrix,
                rows,
                self.basis.as_slice(),
                n,
                &mut self.projected,
                projected_stride,
                rows,
                n,
                freedom,
            );
            for row in 0..rows {
                for column in 0..freedom {
                    self.factor[column + row * n] = self.projected[row + column * projected_stride];
                }
            }
        }

        // Relative to the unprojected rows: a row that lies entirely in the
        // span of higher levels projects to round-off noise, which must not
        // count as rank however it compares with the other projected rows.
        self.scratch[..rows].fill(0.0);
        for column in 0..n {
            for (norm, value) in self.scratch[..rows]
                .iter_mut()
                .zip(&matrix[column * rows..(column + 1) * rows])
            {
                *norm += value * value;
            }
        }
        let reference = self.scratch[..rows]
            .iter()
            .fold(0.0_f64, |a, &b| a.max(b))
            .sqrt();
        let threshold = settings.rank_tolerance * reference;
        let rank = dense::householder_qr(
            &mut self.factor,
            n,
            freedom,
            rows,
            true,
            threshold,
            &mut self.permutation,
            &mut self.tau,
        );
        self.basis_is_identity &= rank == 0;
        dense::apply_reflectors_right(
            self.basis.as_mut_slice(),
            n,
            n,
            freedom,
            &self.factor,
            n,
            &self.tau,
            rank,
            &mut self.scratch,
        );
        for row in 0..rows {
            self.permuted_target[row] = self.values[self.permutation[row]];
        }

        // A Z = Π R₁ᵀ Q₁ᵀ, so with y = Q₁ᵀ z the problem is
        // min ‖R₁ᵀ y − Πᵀ r‖, R₁ᵀ lower trapezoidal of full column rank.
        let coordinates = &mut self.coordinates[..rank];
        if rank == rows {
            coordinates.copy_from_slice(&self.permuted_target[..rank]);
            dense::solve_upper_transposed(&self.factor, n, rank, coordinates);
        } else if rank > 0 {
            let stride = self.max_equality_rows;
            for column in 0..rank {
                for row in 0..rows {
                    self.second_factor[row + column * stride] = if row >= column {
                        self.factor[column + row * n]
                    } else {
                        0.0
                    };
                }
            }
            dense::householder_qr(
                &mut self.second_factor,
                stride,
                rows,
                rank,
                false,
                0.0,
                &mut self.second_permutation,
                &mut self.second_tau,
            );
            let work = &mut self.scratch[..rows];
            work.copy_from_slice(&self.permuted_target[..rows]);
            for step in 0..rank {
                let tail = &self.second_factor[step * stride + step + 1..step * stride + rows];
                dense::apply_reflector(tail, self.second_tau[step], &mut work[step..]);
            }
            dense::solve_upper(&self.second_factor, stride, rank, work);
            coordinates.copy_from_slice(&work[..rank]);
        }
        self.candidate.copy_from(&self.point);
        add_columns(
            self.candidate.as_mut_slice(),
            self.basis.as_slice(),
            n,
            0,
            coordinates,
        );
        rank
    }

    /// Flags every active row (held levels, plus the level's own rows unless
    /// `own` is `Skip`) that `which` violates by more than twice its row
    /// tolerance. QP rows are widened by one row tolerance, so QP answers do
    /// not trip this check through the solver's own round-off.
    fn flag_violations(
        &mut self,
        levels: &[Level],
        index: usize,
        own: OwnRows,
        which: PointBuffer,
        settings: &HqpSettings,
    ) -> Violations {
        let x = match which {
            PointBuffer::Candidate => &self.candidate,
            PointBuffer::Trial => &self.trial,
        };
        let tolerance = settings.feasibility_tolerance;
        let mut result = Violations::default();
        let last = if own == OwnRows::Skip {
            self.held_levels
        } else {
            index + 1
        };
        for (level_index, level) in levels.iter().enumerate().take(last) {
            let rows = level.inequality_rows();
            if rows == 0 {
                continue;
            }
            let (lower, upper) = if level_index < self.held_levels {
                (&self.held_lower[level_index], &self.held_upper[level_index])
            } else {
                (&level.inequality_lower, &level.inequality_upper)
            };
            dense::multiply(
                level.inequality_matrix.as_slice(),
                rows,
                x.as_slice(),
                self.n,
                &mut self.values,
                rows,
                rows,
                self.n,
                1,
            );
            let flags = &mut self.working[level_index];
            for row in 0..rows {
                let value = self.values[row];
                let margin = 2.0 * row_tolerance(tolerance, lower[row], upper[row]);
                if value < lower[row] - margin || value > upper[row] + margin {
                    result.total += 1;
                    if !flags[row] {
                        flags[row] = true;
                        result.new += 1;
                    }
                }
            }
        }
        result
    }

    /// Seeds the working set with the rows that were active at this
    /// level's QP answer in the previous solve: between two control ticks
    /// the active set rarely changes, so this usually leaves one QP round.
    fn recall_active(&mut self, index: usize, own: OwnRows) {
        let last = if own == OwnRows::Skip {
            self.held_levels
        } else {
            index + 1
        };
        for (flags, remembered) in self
            .working
            .iter_mut()
            .zip(&self.remembered[index])
            .take(last)
        {
            for (flag, &was_active) in flags.iter_mut().zip(remembered) {
                *flag |= was_active;
            }
        }
    }

    /// Stores which rows are active (or violated) at `trial` for
    /// [`recall_active`](Self::recall_active) in the next solve.
    fn remember_active(
        &mut self,
        levels: &[Level],
        index: usize,
        own: OwnRows,
        settings: &HqpSettings,
    ) {
        let last = if own == OwnRows::Skip {
            self.held_levels
        } else {
            index + 1
        };
        for (level_index, level) in levels.iter().enumerate() {
            let remembered = &mut self.remembered[index][level_index];
            remembered.fill(false);
            if level_index >= last {
                continue;
            }
            let rows = level.inequality_rows();
            if rows == 0 {
                continue;
            }
            let (lower, upper) = if level_index < self.held_levels {
                (&self.held_lower[level_index], &self.held_upper[level_index])
            } else {
                (&level.inequality_lower, &level.inequality_upper)
            };
            dense::multiply(
                level.inequality_matrix.as_slice(),
                rows,
                self.trial.as_slice(),
                self.n,
                &mut self.values,
                rows,
                rows,
                self.n,
                1,
            );
            for row in 0..rows {
                let margin = ACTIVE_MARGIN
                    * row_tolerance(settings.feasibility_tolerance, lower[row], upper[row]);
                let value = self.values[row];
                remembered[row] = value <= lower[row] + margin || value >= upper[row] - margin;
            }
        }
    }

    /// The level's least-squares QP over all current coordinates around x₀.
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
    fn run_least_squares_qp(
        &mut self,
        levels: &[Level],
        index: usize,
        rank: usize,
        own: OwnRows,
        settings: &HqpSettings,
    ) -> (LevelStatus, u32) {
        let columns = self.freedom;
        self.base.copy_from(&self.point);
        let discover = Objective::LeastSquares {
            rank,
            stage: Stage::Discover,
        };
        let (status, iterations) = self.run_qp(levels, index, discover, own, 0, columns, settings);
        if !status.is_usable() || columns == rank {
            return (status, iterations);
        }
        let largest = self.qp.solution[rank..columns]
            .iter()
            .fold(0.0_f64, |a, &b| a.max(b.abs()));
        self.trust_center[..columns].copy_from_slice(&self.qp.solution[..columns]);
        self.fallback.copy_from(&self.trial);
        let refine = Objective::LeastSquares {
            rank,
            stage: Stage::Refine {
                radius: TRUST_RADIUS * largest.max(1.0),
            },
        };
        let (refined, more) = self.run_qp(levels, index, refine, own, 0, columns, settings);
        if refined.is_usable() {
            (refined, iterations + more)
        } else {
            // The first answer is feasible and optimal up to its small bias.
            self.trial.copy_from(&self.fallback);
            (LevelStatus::Inaccurate, iterations + more)
        }
    }

    /// Solves a QP in the coordinates of basis columns
    /// `first_column..first_column + columns` around `base`, adding violated
    /// rows until none is left; the answer goes to `trial`.
    #[allow(clippy::too_many_arguments)]
    fn run_qp(
        &mut self,
        levels: &[Level],
        index: usize,
        objective: Objective,
        own: OwnRows,
        first_column: usize,
        columns: usize,
        settings: &HqpSettings,
    ) -> (LevelStatus, u32) {
        let mut iterations = 0;
        let last = if own == OwnRows::Skip {
            self.held_levels
        } else {
            index + 1
        };
        for round in 0..MAX_ROUNDS {
            if round + 1 == MAX_ROUNDS {
                for (level_index, level) in levels.iter().enumerate().take(last) {
                    for (row, flag) in self.working[level_index].iter_mut().enumerate() {
                        *flag = is_active(level.inequality_lower[row], level.inequality_upper[row]);
                    }
                }
            }
            match self.build_qp(
                levels,
                index,
                objective,
                own,
                first_column,
                columns,
                settings,
            ) {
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
            self.trial.copy_from(&self.base);
            add_columns(
                self.trial.as_mut_slice(),
                self.basis.as_slice(),
                self.n,
                first_column,
                &self.qp.solution[..columns],
            );
            if !self.trial.iter().all(|value| value.is_finite()) {
                return (LevelStatus::NumericalError, iterations);
            }
            let violated = self.flag_violations(levels, index, own, PointBuffer::Trial, settings);
            if violated.new == 0 {
                self.remember_active(levels, index, own, settings);
                return (status, iterations);
            }
        }
        (LevelStatus::NumericalError, iterations)
    }

    /// Writes the QP of [`run_qp`](Self::run_qp) with the flagged rows into
    /// the QP workspace.
    #[allow(clippy::too_many_arguments)]
    fn build_qp(
        &mut self,
        levels: &[Level],
        index: usize,
        objective: Objective,
        own: OwnRows,
        first_column: usize,
        columns: usize,
        settings: &HqpSettings,
    ) -> BuildOutcome {
        let n = self.n;
        let slacks = if own == OwnRows::Elastic {
            self.working[index].iter().filter(|&&flag| flag).count()
        } else {
            0
        };
        if !self.qp.begin(columns, slacks) {
            return BuildOutcome::Failed;
        }

        match objective {
            Objective::Proximal => {
                for column in 0..columns {
                    *self.qp.hessian_entry(column, column) = 1.0;
                }
            }
            Objective::MinimumNorm => {
                let basis = self.basis.as_slice();
                for column in 0..columns {
                    *self.qp.hessian_entry(column, column) = 1.0;
                    let start = (first_column + column) * n;
                    self.qp.linear[column] =
                        dense::dot(&basis[start..start + n], self.base.as_slice());
                }
            }
            Objective::LeastSquares { rank, stage } => {
                // ‖R₁ᵀ y − s‖² with R₁ = leading rows of the factor.
                let rows = levels[index].equality_rows();
                let factor = &self.factor;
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
                        linear += factor[b + row * n] * self.permuted_target[row];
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

        let tolerance = settings.feasibility_tolerance;
        let last = if own == OwnRows::Skip {
            self.held_levels
        } else {
            index + 1
        };
        let mut slack_index = 0;
        for (level_index, level) in levels.iter().enumerate().take(last) {
            let rows = level.inequality_rows();
            if !self.working[level_index].iter().any(|&flag| flag) {
                continue;
            }
            let own_level = level_index >= self.held_levels;
            let matrix = level.inequality_matrix.as_slice();
            let stride = self.max_inequality_rows;
            dense::multiply(
                matrix,
                rows,
                &self.basis.as_slice()[first_column * n..],
                n,
                &mut self.row_projection,
                stride,
                rows,
                n,
                columns,
            );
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
                    if own == OwnRows::Elastic {
                        let slack = slack_index;
                        slack_index += 1;
                        (lower, upper, Some(slack))
                    } else {
                        let margin = row_tolerance(tolerance, lower, upper);
                        (lower - margin, upper + margin, None)
                    }
                } else {
                    let lower = self.held_lower[level_index][row];
                    let upper = self.held_upper[level_index][row];
                    let margin = row_tolerance(tolerance, lower, upper);
                    let (mut lower, mut upper) = (lower - margin, upper + margin);
                    if objective != Objective::Proximal {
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
                if norm <= settings.rank_tolerance * self.row_norms[level_index][row] {
                    // Z has no say over this row: its value is fixed. A held
                    // row is met by construction (up to round-off, which a
                    // copy could only turn into infeasibility); an elastic
                    // row only adds a constant (its slack variable stays,
                    // pinned to zero by the objective); a hard own row that
                    // is violated makes the QP infeasible.
                    if own_level && own == OwnRows::Hard && (value < lower || value > upper) {
                        return BuildOutcome::Infeasible;
                    }
                    continue;
                }
                if upper.is_finite() {
                    let pushed =
                        self.qp
                            .push_row(coefficients, slack.map(|s| (s, 1.0)), upper - value);
                    if !pushed {
                        return BuildOutcome::Failed;
                    }
                }
                if lower.is_finite() {
                    for coefficient in coefficients.iter_mut() {
                        *coefficient = -*coefficient;
                    }
                    let pushed =
                        self.qp
                            .push_row(coefficients, slack.map(|s| (s, -1.0)), value - lower);
                    if !pushed {
                        return BuildOutcome::Failed;
                    }
                }
            }
        }
        if let Objective::LeastSquares {
            rank,
            stage: Stage::Refine { radius },
        } = objective
        {
            let unit = &mut self.row_buffer[..columns];
            for column in rank..columns {
                unit.fill(0.0);
                let centre = self.trust_center[column];
                unit[column] = 1.0;
                if !self.qp.push_row(unit, None, centre + radius) {
                    return BuildOutcome::Failed;
                }
                unit[column] = -1.0;
                if !self.qp.push_row(unit, None, radius - centre) {
                    return BuildOutcome::Failed;
                }
            }
        }
        BuildOutcome::Built
    }

    /// Records the level's optimal slack at x₀ and adds its inequality rows
    /// to the held set. Returns (‖w*‖, whether the slack is zero within
    /// tolerance).
    fn hold_level(&mut self, level: &Level, index: usize, settings: &HqpSettings) -> (f64, bool) {
        let n = self.n;
        let tolerance = settings.feasibility_tolerance;
        let mut squared = 0.0;
        let mut met = true;
        let rows = level.equality_rows();
        if rows > 0 {
            dense::multiply(
                level.equality_matrix.as_slice(),
                rows,
                self.point.as_slice(),
                n,
                &mut self.values,
                rows,
                rows,
                n,
                1,
            );
            for row in 0..rows {
                let target = level.equality_target[row];
                let residual = self.values[row] - target;
                squared += residual * residual;
                met &= residual.abs() <= 2.0 * tolerance * target.abs().max(1.0);
            }
        }
        let rows = level.inequality_rows();
        if rows > 0 {
            dense::multiply(
                level.inequality_matrix.as_slice(),
                rows,
                self.point.as_slice(),
                n,
                &mut self.values,
                rows,
                rows,
                n,
                1,
            );
            for row in 0..rows {
                let lower = level.inequality_lower[row];
                let upper = level.inequality_upper[row];
                let value = self.values[row];
                // w* such that l ≤ C x + w* ≤ u with the smallest |w*|.
                let slack = if value < lower {
                    lower - value
                } else if value > upper {
                    upper - value
                } else {
                    0.0
                };
                squared += slack * slack;
                met &= slack.abs() <= 2.0 * row_tolerance(tolerance, lower, upper);
                self.held_lower[index][row] = lower - slack;
                self.held_upper[index][row] = upper - slack;
            }
        }
        self.held_levels = index + 1;
        (squared.sqrt(), met)
    }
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

/// Counts of rows violated at a point.
#[derive(Clone, Copy, Debug, Default)]
struct Violations {
    /// Violated rows.
    total: usize,
    /// Violated rows that were not in the working set yet.
    new: usize,
}

/// Round-off allowance of an inequality row: the feasibility tolerance,
/// relative to the row's bounds once they exceed 1 in magnitude (the
/// solver's residuals scale with the data).
fn row_tolerance(tolerance: f64, lower: f64, upper: f64) -> f64 {
    let mut scale: f64 = 1.0;
    if lower.is_finite() {
        scale = scale.max(lower.abs());
    }
    if upper.is_finite() {
        scale = scale.max(upper.abs());
    }
    tolerance * scale
}

/// A row with at least one finite bound constrains x.
fn is_active(lower: f64, upper: f64) -> bool {
    lower.is_finite() || upper.is_finite()
}

/// `x += Σ_c coordinates[c] · basis[:, first_column + c]` for an n-row
/// column-major basis.
fn add_columns(x: &mut [f64], basis: &[f64], n: usize, first_column: usize, coordinates: &[f64]) {
    for (offset, &coordinate) in coordinates.iter().enumerate() {
        let start = (first_column + offset) * n;
        for (value, entry) in x.iter_mut().zip(&basis[start..start + n]) {
            *value += coordinate * entry;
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
