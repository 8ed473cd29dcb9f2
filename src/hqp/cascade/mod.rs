//! The cascade: the levels solved in priority order, each in the freedom
//! the ones above leave, by least squares when that is enough and by QPs
//! (active set first, Clarabel as the fallback or when asked for) when it
//! is not; then the final minimum-norm level. See the module docs of
//! [`hqp`](crate::hqp) for the algorithm.

mod active_set_qps;
mod freeze;
mod held;
mod least_squares;
mod pivoted_qr;
mod subspace;

use std::time::Instant;

use nalgebra::DVector;

use self::active_set_qps::{ActiveSetQps, BaseValues, PrimalObjective};
use self::freeze::Freeze;
pub(crate) use self::held::{is_active, row_tolerance, CheckValues, HeldRows};
use self::least_squares::LeastSquares;
use self::subspace::Subspace;
use super::active_set::Status;
use super::basis::BasisBlock;
use super::clarabel_path::ClarabelPath;
use super::validate::LevelShape;
use super::warm_start::WarmStart;
use super::{HqpSettings, Level, LevelMethod, LevelReport, LevelStatus, QpSolver};

/// How the level's own inequality rows enter a QP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum OwnRows {
    /// Not at all (equality-only level, final regularisation).
    Skip,
    /// As hard rows, widened by the feasibility tolerance.
    Hard,
    /// With one slack w per row in the objective.
    Elastic,
}

/// What the QPs of one level are built from: the levels, the cascade's
/// state and the level's least squares.
pub(crate) struct Problem<'a> {
    pub(crate) levels: &'a [Level],
    /// The level being solved (L for the final minimum-norm level).
    pub(crate) index: usize,
    pub(crate) held: &'a HeldRows,
    pub(crate) subspace: &'a Subspace,
    pub(crate) least_squares: &'a LeastSquares,
    /// The level's least-squares point (x₀ for an equality-free level, the
    /// minimum-norm point for the final level), length n.
    pub(crate) candidate: &'a DVector<f64>,
    pub(crate) settings: &'a HqpSettings,
}

/// Result of one level inside the cascade.
pub(crate) struct LevelOutcome {
    pub(crate) report: LevelReport,
    /// The level's slack is zero within tolerance.
    pub(crate) met: bool,
}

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

    fn iterations(&self) -> u32 {
        self.active_set_iterations + self.clarabel_iterations
    }
}

/// What the solved levels leave and the current level's least squares.
struct CascadeState {
    subspace: Subspace,
    held: HeldRows,
    least_squares: LeastSquares,
    /// The level's optimum candidate: its least-squares point, then its QP
    /// answer; length n.
    candidate: DVector<f64>,
}

impl Problem<'_> {
    /// Columns `first..first + columns` of the basis the level's QPs work
    /// in: Z, or Z times the level's reflectors while its QPs run.
    pub(crate) fn basis(&self, first: usize, columns: usize) -> BasisBlock<'_> {
        if self.subspace.rotation_pending {
            self.subspace
                .basis
                .rotated_block(self.least_squares.rotation(), first, columns)
        } else {
            self.subspace.basis.block(first, columns)
        }
    }
}

impl CascadeState {
    fn problem<'a>(
        &'a self,
        levels: &'a [Level],
        index: usize,
        settings: &'a HqpSettings,
    ) -> Problem<'a> {
        Problem {
            levels,
            index,
            held: &self.held,
            subspace: &self.subspace,
            least_squares: &self.least_squares,
            candidate: &self.candidate,
            settings,
        }
    }
}

/// State, solvers and scratch of the cascade; separate from the levels so
/// that borrowing the (read-only) levels and the (mutable) buffers never
/// clash.
pub(crate) struct Cascade {
    state: CascadeState,
    active_set: ActiveSetQps,
    clarabel: ClarabelPath,
    /// Solve every QP with Clarabel.
    pub(crate) use_clarabel: bool,
    memory: WarmStart,
    freeze: Freeze,
    /// A QP's answer, length n.
    trial: DVector<f64>,
    /// Row values, length max(n, all row counts).
    values: Vec<f64>,
    /// The row values the last check of a candidate took there.
    checked: CheckValues,
    /// The last level needed no QP and its basis update was left for the
    /// final level, which may not need it (its rank; 0 when none is left).
    deferred_rank: usize,
    /// Per level without inequality rows: whether its last least-squares
    /// QP bound no held row (its answer lay in its least-squares optimal
    /// set), which makes the feasibility QP worth trying first (see
    /// `solve_level_qps`).
    feasibility_first: Vec<bool>,
}

impl Cascade {
    /// Buffers for x ∈ Rⁿ and levels of the given shapes.
    pub(crate) fn new(n: usize, shapes: &[LevelShape], settings: &HqpSettings) -> Self {
        let max_equality_rows = shapes.iter().map(|s| s.equality_rows).max().unwrap_or(0);
        let max_inequality_rows = shapes.iter().map(|s| s.inequality_rows).max().unwrap_or(0);
        let total_inequality_rows: usize = shapes.iter().map(|s| s.inequality_rows).sum();
        let values_length = n.max(max_equality_rows).max(max_inequality_rows);
        Self {
            state: CascadeState {
                subspace: Subspace::new(n),
                held: HeldRows::new(n, shapes),
                least_squares: LeastSquares::new(n, max_equality_rows),
                candidate: DVector::zeros(n),
            },
            active_set: ActiveSetQps::new(
                n,
                total_inequality_rows,
                max_inequality_rows,
                max_equality_rows,
                shapes.len(),
            ),
            clarabel: ClarabelPath::new(n, shapes, settings),
            use_clarabel: false,
            memory: WarmStart::new(n, shapes),
            freeze: Freeze::new(n),
            trial: DVector::zeros(n),
            values: vec![0.0; values_length],
            checked: CheckValues::new(shapes),
            deferred_rank: 0,
            feasibility_first: vec![true; shapes.len()],
        }
    }

    /// x₀: after the last level (and the final one), the solution.
    pub(crate) fn point(&self) -> &DVector<f64> {
        &self.state.subspace.point
    }

    /// Starts a solve: x₀ = 0, Z = I, nothing held.
    pub(crate) fn reset(&mut self, levels: &[Level]) {
        self.deferred_rank = 0;
        self.state.subspace.reset();
        self.state.held.reset(levels);
    }

    /// Solves level `index` (all levels above it solved) and holds it:
    /// the least-squares candidate, the QPs if it violates a listed row,
    /// then the level's rows held and the basis shrunk for the levels below.
    pub(crate) fn solve_level(
        &mut self,
        levels: &[Level],
        index: usize,
        settings: &HqpSettings,
    ) -> LevelOutcome {
        let start = Instant::now();
        let level = &levels[index];
        let (mut method, rank) = self.least_squares_candidate(level, settings);
        let has_inequalities = (0..level.inequality_rows())
            .any(|row| is_active(level.inequality_lower[row], level.inequality_upper[row]));
        let own = if has_inequalities {
            OwnRows::Hard
        } else {
            OwnRows::Skip
        };
        let needs_qp = self.candidate_needs_qp(levels, index, own, settings);
        let mut status = LevelStatus::Optimal;
        let mut accepted = true;
        let mut stats = QpStats::default();
        if needs_qp {
            method = LevelMethod::QuadraticProgram;
            // The QPs work in the rotated basis: its leading `rank` columns
            // carry the level's objective. A usable answer replaces the
            // candidate.
            self.state.subspace.rotation_pending = rank > 0;
            (status, accepted) = self.solve_level_qps(levels, index, rank, own, settings, &mut stats);
            if accepted {
                self.state.candidate.copy_from(&self.trial);
            }
        }
        let (slack_norm, met) = self.hold_level(levels, index, rank, own, accepted, needs_qp, settings);
        LevelOutcome {
            report: LevelReport {
                status,
                method,
                iterations: stats.iterations(),
                solver: stats.solver(),
                active_set_iterations: stats.active_set_iterations,
                clarabel_iterations: stats.clarabel_iterations,
                solve_time: start.elapsed(),
                slack_norm,
            },
            met,
        }
    }

    /// The level's candidate: the least-squares point of its equalities in
    /// the current null space, or x₀ when it has none (or no freedom is
    /// left). Returns how it was found and the rank of the equalities.
    fn least_squares_candidate(&mut self, level: &Level, settings: &HqpSettings) -> (LevelMethod, usize) {
        let state = &mut self.state;
        if level.equality_rows() > 0 && state.subspace.freedom > 0 {
            let rank = state.least_squares.solve(level, &state.subspace, settings, &mut state.candidate);
            (LevelMethod::LeastSquares, rank)
        } else {
            state.least_squares.clear();
            state.candidate.copy_from(&state.subspace.point);
            (LevelMethod::Trivial, 0)
        }
    }

    /// Checks the candidate against the listed rows (the held ones, and the
    /// level's own with `own` = `Hard`), keeping their values for the QPs
    /// and the hold: a QP is needed when one is violated and some freedom
    /// is left.
    fn candidate_needs_qp(&mut self, levels: &[Level], index: usize, own: OwnRows, settings: &HqpSettings) -> bool {
        self.active_set.forget_binding();
        self.clarabel.clear_working(index + 1);
        let problem = self.state.problem(levels, index, settings);
        let violated = problem.flag_violations(
            own,
            problem.candidate,
            self.clarabel.working_mut(),
            &mut self.checked,
        );
        violated.total > 0 && self.state.subspace.freedom > 0
    }

    /// Takes an accepted candidate as x₀, freezes the held rows that bind
    /// at the level's QP optimum, shrinks the basis by the level's rows,
    /// and holds the level's rows at their slack there. Returns (‖w*‖,
    /// whether the slack is zero within tolerance).
    #[allow(clippy::too_many_arguments)]
    fn hold_level(
        &mut self,
        levels: &[Level],
        index: usize,
        rank: usize,
        own: OwnRows,
        accepted: bool,
        needs_qp: bool,
        settings: &HqpSettings,
    ) -> (f64, bool) {
        // Held rows that bind at the level's QP optimum become equalities
        // of the basis (see `freeze_binding_rows`), in the same update as
        // the level's own rows when their normals take a column.
        let binding = accepted && needs_qp && !self.active_set.binding().rows.is_empty();
        self.state.subspace.rotation_pending = false;
        let frozen = if binding { self.freeze_binding_rows(settings) } else { 0 };
        let state = &mut self.state;
        if accepted {
            state.subspace.point.copy_from(&state.candidate);
            if rank > 0 && frozen == 0 {
                let last = index + 1 == levels.len();
                if last {
                    // Only the final level would use the shrunk basis, and
                    // it can do without (see `solve_regularization`).
                    self.deferred_rank = rank;
                } else {
                    state.least_squares.shrink_basis(&mut state.subspace);
                }
            }
        }
        // Without a QP, x₀ is the candidate the check multiplied the
        // level's own rows at.
        let level = &levels[index];
        let rows = level.inequality_rows();
        let own_values = (own == OwnRows::Hard && !needs_qp).then_some(&self.checked.own[..rows]);
        let state = &mut self.state;
        state.held.hold(
            level,
            index,
            &state.subspace.point,
            settings.feasibility_tolerance,
            own_values,
            &mut self.values,
        )
    }

    /// Turns the held rows that bind at the level's QP optimum into
    /// equalities of the basis (with the level's own basis update, which
    /// was left for this) and drops them from the held set: the levels
    /// below could not move them anyway, and now neither list nor check
    /// them. Returns how many of their normals took a column of the basis;
    /// when none did, Z already fixes them and the level's own basis
    /// update is still to be done.
    fn freeze_binding_rows(&mut self, settings: &HqpSettings) -> usize {
        let binding = self.active_set.binding();
        let state = &mut self.state;
        let largest = binding
            .rows
            .iter()
            .map(|&(level, row)| state.held.row_norm(level, row))
            .fold(0.0, f64::max);
        let frozen = self.freeze.shrink(
            &mut state.least_squares,
            binding,
            &mut state.subspace,
            settings.rank_tolerance * largest,
        );
        for &(level, row) in &binding.rows {
            state.held.release(level, row);
        }
        frozen
    }

    /// The QPs of a level whose least-squares point violates a row: for an
    /// equality-only level, the least-squares QP under the held rows; for a
    /// level with inequalities (`own` = `Hard`), first the feasibility QP
    /// and, only if it gives no usable answer, the elastic QP. Returns the
    /// status and whether `trial` holds a usable answer.
    fn solve_level_qps(
        &mut self,
        levels: &[Level],
        index: usize,
        rank: usize,
        own: OwnRows,
        settings: &HqpSettings,
        stats: &mut QpStats,
    ) -> (LevelStatus, bool) {
        let last = self
            .state
            .problem(levels, index, settings)
            .listed_levels(own);
        self.clarabel.recall(&self.memory, index, last);
        if own == OwnRows::Skip {
            // If some point of the least-squares optimal set meets every
            // held row, the closest one is an optimum, found by the dual
            // method from the least-squares point; the last tick says
            // whether that is likely (a primal answer that bound no row
            // lay in that set).
            let try_feasibility = !self.use_clarabel
                && self.state.subspace.freedom > rank
                && self.feasibility_first[index];
            if try_feasibility {
                let status = self.proximal_stage(levels, index, rank, false, settings, stats);
                if status.is_usable() {
                    return (status, true);
                }
            }
            let status =
                self.least_squares_stage(levels, index, rank, OwnRows::Skip, settings, stats);
            self.feasibility_first[index] =
                status.is_usable() && self.active_set.binding().rows.is_empty();
            return (status, status.is_usable());
        }
        // Zero slack is possible only inside the least-squares optimal set;
        // look there first, as a hard-constrained QP (closest point to the
        // least-squares point), and solve the elastic QP only if that one
        // is infeasible (or fails).
        if self.state.subspace.freedom > rank {
            let status = self.proximal_stage(levels, index, rank, true, settings, stats);
            if status.is_usable() {
                return (status, true);
            }
        }
        let status =
            self.least_squares_stage(levels, index, rank, OwnRows::Elastic, settings, stats);
        (status, status.is_usable())
    }

    /// Final level `min ½‖x‖²` in the remaining freedom under all held
    /// inequalities.
    pub(crate) fn solve_regularization(
        &mut self,
        levels: &[Level],
        settings: &HqpSettings,
    ) -> LevelReport {
        let start = Instant::now();
        let mut report = LevelReport::not_solved();
        report.status = LevelStatus::Optimal;
        let state = &mut self.state;
        if state.subspace.freedom == self.deferred_rank {
            report.solve_time = start.elapsed();
            return report;
        }
        if self.deferred_rank > 0 {
            if self.regularize_in_last_frame(levels, settings, &mut report) {
                report.solve_time = start.elapsed();
                return report;
            }
            let state = &mut self.state;
            state.least_squares.shrink_basis(&mut state.subspace);
            self.deferred_rank = 0;
        }
        let state = &mut self.state;
        state
            .least_squares
            .minimum_norm(&state.subspace, &mut state.candidate);
        report.method = LevelMethod::LeastSquares;
        if self.take_candidate_if_feasible(levels, settings) {
            report.solve_time = start.elapsed();
            return report;
        }
        report.method = LevelMethod::QuadraticProgram;
        let index = self.state.held.count();
        let last = self.state.problem(levels, index, settings).listed_levels(OwnRows::Skip);
        self.clarabel.recall(&self.memory, index, last);
        let mut stats = QpStats {
            active_set_iterations: report.active_set_iterations,
            ..QpStats::default()
        };
        let status = self.minimum_norm_stage(levels, index, settings, &mut stats);
        if status.is_usable() {
            self.state.subspace.point.copy_from(&self.trial);
        }
        report.status = status;
        report.solver = stats.solver();
        report.active_set_iterations = stats.active_set_iterations;
        report.clarabel_iterations = stats.clarabel_iterations;
        report.iterations = stats.iterations();
        report.solve_time = start.elapsed();
        report
    }

    /// The feasibility QP of a level with inequality rows: the point of
    /// the least-squares optimal set (the least-squares point plus the
    /// basis columns `rank..freedom`) closest to the least-squares point
    /// that meets every held and own row. The answer goes to `trial`;
    /// `Infeasible` means the level's slack cannot be zero. With
    /// `own_checked`, the level's check took its own rows' values at the
    /// least-squares point.
    #[allow(clippy::too_many_arguments)]
    fn proximal_stage(
        &mut self,
        levels: &[Level],
        index: usize,
        rank: usize,
        own_checked: bool,
        settings: &HqpSettings,
        stats: &mut QpStats,
    ) -> LevelStatus {
        let problem = self.state.problem(levels, index, settings);
        let columns = problem.subspace.freedom - rank;
        if !self.use_clarabel {
            let outcome = self.active_set.run_dual(
                &problem,
                OwnRows::Hard,
                rank,
                columns,
                &mut self.memory,
                BaseValues { held: &self.checked.held, own: own_checked.then_some(&self.checked.own) },
                &mut self.trial,
            );
            stats.active_set = true;
            stats.active_set_iterations += outcome.iterations;
            match outcome.status {
                Status::Optimal => return LevelStatus::Optimal,
                Status::Infeasible => return LevelStatus::Infeasible,
                Status::Failed => stats.fallback = true,
            }
        }
        stats.clarabel = true;
        let (status, iterations) = self.clarabel.solve_proximal(
            &problem,
            rank,
            columns,
            &mut self.memory,
            &mut self.trial,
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
        let problem = self.state.problem(levels, index, settings);
        if !self.use_clarabel {
            let outcome = self.active_set.run_primal(
                &problem,
                PrimalObjective::Level { rank },
                own,
                &mut self.memory,
                &mut self.trial,
            );
            stats.active_set = true;
            stats.active_set_iterations += outcome.iterations;
            if outcome.status == Status::Optimal {
                return LevelStatus::Optimal;
            }
            stats.fallback = true;
        }
        stats.clarabel = true;
        let (status, iterations) = self.clarabel.solve_least_squares(
            &problem,
            rank,
            own,
            &mut self.memory,
            &mut self.trial,
        );
        stats.clarabel_iterations += iterations;
        status
    }

    /// The final level's candidate (a minimum-norm point) becomes x₀ if it
    /// meets every held row; the rows it violates are flagged for the
    /// Clarabel path otherwise. Returns whether it was taken.
    fn take_candidate_if_feasible(&mut self, levels: &[Level], settings: &HqpSettings) -> bool {
        self.clarabel.clear_working(levels.len());
        let problem = self.state.problem(levels, self.state.held.count(), settings);
        let violated = problem.flag_violations(
            OwnRows::Skip,
            problem.candidate,
            self.clarabel.working_mut(),
            &mut self.checked,
        );
        if violated.total > 0 {
            return false;
        }
        let state = &mut self.state;
        state.subspace.point.copy_from(&state.candidate);
        true
    }

    /// The final level after a last level whose basis update was left
    /// (`deferred_rank`), without that update: the minimum-norm point
    /// through the last level's reflectors and, if it violates a held row,
    /// the dual QP around it in the columns those reflectors leave,
    /// `Z Q [0; I]` (`rank..freedom` of the rotated basis). Returns true
    /// with the answer in x₀; false if the basis must be shrunk for the
    /// other solvers (the dual one failed, or Clarabel is asked for).
    fn regularize_in_last_frame(
        &mut self,
        levels: &[Level],
        settings: &HqpSettings,
        report: &mut LevelReport,
    ) -> bool {
        let state = &mut self.state;
        state
            .least_squares
            .minimum_norm_after_last(&state.subspace, &mut state.candidate);
        if self.take_candidate_if_feasible(levels, settings) {
            report.method = LevelMethod::LeastSquares;
            return true;
        }
        report.method = LevelMethod::QuadraticProgram;
        if self.use_clarabel {
            return false;
        }
        let rank = self.deferred_rank;
        let index = self.state.held.count();
        self.state.subspace.rotation_pending = true;
        let problem = self.state.problem(levels, index, settings);
        let columns = problem.subspace.freedom - rank;
        let outcome = self.active_set.run_dual(
            &problem,
            OwnRows::Skip,
            rank,
            columns,
            &mut self.memory,
            BaseValues { held: &self.checked.held, own: None },
            &mut self.trial,
        );
        self.state.subspace.rotation_pending = false;
        report.solver = QpSolver::ActiveSet;
        report.active_set_iterations = outcome.iterations;
        report.iterations = outcome.iterations;
        if outcome.status != Status::Optimal {
            return false;
        }
        self.state.subspace.point.copy_from(&self.trial);
        true
    }

    /// The final level's QP, `min ½‖x₀ + Z z‖²` under the held rows: the
    /// dual active-set method around the minimum-norm point, then the
    /// primal one from x₀, then Clarabel. The answer goes to `trial`.
    fn minimum_norm_stage(
        &mut self,
        levels: &[Level],
        index: usize,
        settings: &HqpSettings,
        stats: &mut QpStats,
    ) -> LevelStatus {
        let problem = self.state.problem(levels, index, settings);
        if !self.use_clarabel {
            // ½‖x₀ + Z z‖² is ½‖z'‖² around the minimum-norm point.
            let freedom = problem.subspace.freedom;
            let outcome = self.active_set.run_dual(
                &problem,
                OwnRows::Skip,
                0,
                freedom,
                &mut self.memory,
                BaseValues { held: &self.checked.held, own: None },
                &mut self.trial,
            );
            stats.active_set = true;
            stats.active_set_iterations += outcome.iterations;
            if outcome.status == Status::Optimal {
                return LevelStatus::Optimal;
            }
            // The dual method has to decide feasibility, and at an
            // ill-conditioned vertex (multipliers of 1e7) round-off can make
            // it call this QP infeasible. x₀ meets every held row, so the
            // primal method, which starts there and never has to decide, is
            // the next try.
            let outcome = self.active_set.run_primal(
                &problem,
                PrimalObjective::MinimumNorm,
                OwnRows::Skip,
                &mut self.memory,
                &mut self.trial,
            );
            stats.active_set_iterations += outcome.iterations;
            if outcome.status == Status::Optimal {
                return LevelStatus::Optimal;
            }
            stats.fallback = true;
        }
        stats.clarabel = true;
        let (status, iterations) =
            self.clarabel
                .solve_minimum_norm(&problem, &mut self.memory, &mut self.trial);
        stats.clarabel_iterations += iterations;
        status
    }
}
