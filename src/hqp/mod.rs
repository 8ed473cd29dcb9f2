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
//! 1. The level's nonzero equality rows are projected (`A Z`, `b − A x₀`)
//!    and solved as a rank-revealing least-squares problem (column-pivoted
//!    Householder QR of `(A Z)ᵀ`, rank relative to `rank_tolerance` times
//!    the largest row norm of A). Z is stored by rows, so `A Z` is a sum of
//!    rows of Z, one per nonzero of A (a posture row costs a copy); the
//!    pivoting takes columns in groups of increasing support, so that the
//!    reflectors of rows that end early (the contact rows, over v̇ only)
//!    leave the trailing coordinates (the forces) alone. The least-squares
//!    point is `x₀ + Z Q [y; 0]`, Q the product of the reflectors.
//! 2. If the least-squares point satisfies every held inequality and the
//!    level's own inequalities, it is the level optimum: no QP is solved.
//! 3. Otherwise a QP is solved: for an equality-only level, the
//!    least-squares objective under the held inequalities (first, when the
//!    level's last least-squares QP bound no held row, the feasibility QP
//!    below: a point of the least-squares optimal set that meets every
//!    held row is an optimum); for a level
//!    with inequalities, first a feasibility QP (closest point to the
//!    least-squares point inside the least-squares-optimal set that meets
//!    all inequalities: if it exists the slack is zero), and only if that is
//!    infeasible the elastic QP in (z, w). The final regularisation is a
//!    minimum-norm QP under the held rows. A level's QPs work in the
//!    rotated basis Z Q (its leading `rank` columns carry the level's
//!    objective) without rotating the stored one: they take Z Q through the
//!    few vectors they need.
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
//!    The primal method's QR of its working rows is kept in compact
//!    Householder form, and past a few iterations with an explicit Q
//!    updated by a reflector per row that joins and rotations per row that
//!    leaves (`active_set::updated_qr`).
//!    After the last level's least-squares QP, its answer moves, in the
//!    directions neither its objective nor its binding rows see, halfway
//!    from the working rows that do not bind to the nearest bound ahead,
//!    and those rows leave the working set (`active_set::centre`): the
//!    same optimum, but the components the objective ignores no longer
//!    collect rows from tick to tick.
//!    Each QP remembers its final working set (and the primal one its
//!    answer) for the next solve: the dual method adds the remembered rows
//!    first, the primal one jumps to the optimum of the remembered face near
//!    the previous answer (the crash of `active_set`). If an active-set solve
//!    fails (iteration limit, numerical trouble) or its answer does not pass
//!    the same row check as a Clarabel answer, that QP is solved by Clarabel
//!    instead (`QpSolver::ClarabelFallback` in the report);
//!    [`HierarchicalQp::set_use_clarabel`] forces Clarabel everywhere. The
//!    Clarabel path starts from a working set (rows the least-squares point
//!    violates, plus rows active at this level's QP answer of the previous
//!    solve) and adds violated rows until its answer meets all of them. A
//!    least-squares QP whose objective ignores some directions is solved
//!    twice there (see `clarabel_path`) so the interior-point answer does
//!    not drift across the polytope in those directions.
//! 5. x₀ moves to the level optimum, Z shrinks to the null space of `A Z`
//!    (the optimal `A x` of a convex least-squares problem is unique): the
//!    rows of Z are rotated by the reflectors and the leading `rank` columns
//!    dropped, or, when that costs less (a level of high rank, or Z = I),
//!    Z is replaced by `Z Q₂` with Q₂ the null-space block of Q. After the
//!    last level the update is left to the final level, which takes the
//!    minimum-norm point through the reflectors and, if that point violates
//!    a held row, solves its dual QP in `Z Q` as the level QPs do; it needs
//!    the shrunk basis only for its other solvers. The level's inequality
//!    rows join the held set with their optimal slack.
//! 6. After a least-squares or elastic QP solved by the primal method,
//!    every held row whose multiplier is clearly positive (above 1e-6 of
//!    the gradient's scale) becomes an equality of the basis: Z shrinks
//!    again, to the null space of those rows' projected normals, and the
//!    rows leave the held set. This changes no level's optimal set: the
//!    level's objective is strictly convex in its residual, so its optimal
//!    set is the feasible set with the residual fixed, and there any KKT
//!    multiplier λᵢ > 0 keeps row i at its bound (λᵀ(C x' − C x*) = 0 with
//!    every term of one sign). The levels below then neither list nor
//!    check those rows and work in a smaller space. Rows whose normals Z
//!    already fixes (nothing left past the level's rank) only leave the
//!    held set, and the level's own update goes on as in step 5. A feasibility or
//!    minimum-norm QP (the dual method) freezes nothing: its objective is
//!    not the level's.
//!
//! Every inequality row's nonzeros are gathered once per solve (only their
//! values when the nonzero pattern is the last solve's), so the row values
//! `C x` (taken at every level and active-set step) and the projected
//! normals `Zᵀc` cost what the rows hold. A row check keeps the values it
//! takes: every dual QP around the checked point starts from them, and a
//! level whose candidate became x₀ without a QP is held at them.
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
//!
//! # Code layout
//!
//! The public types live in `level`, `settings`, `report` and `error`;
//! `validate` checks the inputs. `cascade` runs the levels: the subspace
//! x₀ + Z z, the held rows, the least-squares shortcut, and the QPs of a
//! level handed to `active_set` (the dual and primal methods) or to
//! `clarabel_path` (the interior-point reference and fallback).
//! `warm_start` is the one memory both keep between solves; `basis` holds
//! the row-major Z and its products, `sparse` the rows' nonzeros, `dense`
//! the allocation-free kernels.

#![deny(unsafe_code)]

mod active_set;
#[cfg(test)]
pub(crate) use self::active_set::test_stream;
mod basis;
/// Exists only for `benches/kernels.rs`; not part of the API.
#[doc(hidden)]
pub mod bench_kernels;
mod cascade;
mod clarabel_path;
mod dense;
mod error;
mod level;
mod report;
mod settings;
mod sparse;
mod validate;
mod warm_start;

pub use self::error::{HqpError, InputIssue, InputIssueKind, LevelField};
pub use self::level::Level;
pub use self::report::{HqpStatus, LevelMethod, LevelReport, LevelStatus, QpSolver};
pub use self::settings::HqpSettings;

use nalgebra::DVector;

use self::cascade::Cascade;
use self::validate::LevelShape;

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

    /// Solve every QP with Clarabel (the interior-point reference path)
    /// instead of the dense active-set solvers, for comparison. Default
    /// false: active set, Clarabel only as a fallback.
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
    /// [`HqpStatus::ShapeChanged`]. Panics if `k ≥ level_count()`.
    pub fn level_mut(&mut self, k: usize) -> &mut Level {
        &mut self.levels[k]
    }

    /// Settings the solver was built with.
    pub fn settings(&self) -> &HqpSettings {
        &self.settings
    }

    /// x of the last solve, length n: zeros before the first solve and
    /// after a status that says x is zero (see [`HqpStatus`]).
    pub fn solution(&self) -> &DVector<f64> {
        &self.solution
    }

    /// One report per level of the last solve.
    pub fn reports(&self) -> &[LevelReport] {
        &self.reports
    }

    /// The first bad input of the last solve, if it returned
    /// [`HqpStatus::NonFinite`], [`HqpStatus::Invalid`] or
    /// [`HqpStatus::ShapeChanged`].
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
                InputIssueKind::ShapeChanged => HqpStatus::ShapeChanged,
            };
        }

        self.cascade.reset(&self.levels);
        let mut hard_failed = false;
        let mut first_failed_level = None;
        let mut inaccurate = false;
        let mut hard_infeasible = false;
        for index in 0..self.levels.len() {
            let outcome = self
                .cascade
                .solve_level(&self.levels, index, &self.settings);
            match outcome.report.status {
                LevelStatus::Optimal => {}
                LevelStatus::Inaccurate => inaccurate = true,
                // The lower levels still run: their reports say what they
                // would have done, though x is not returned.
                _ if index == 0 => hard_failed = true,
                _ => {
                    first_failed_level.get_or_insert(index);
                }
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
        self.solution.copy_from(self.cascade.point());
        if hard_failed || !self.solution.iter().all(|value| value.is_finite()) {
            self.solution.fill(0.0);
            return HqpStatus::HardFailed;
        }
        if hard_infeasible {
            HqpStatus::HardInfeasible
        } else if let Some(level) = first_failed_level {
            HqpStatus::LevelFailed { level }
        } else if inaccurate {
            HqpStatus::Inaccurate
        } else {
            HqpStatus::Solved
        }
    }
}
