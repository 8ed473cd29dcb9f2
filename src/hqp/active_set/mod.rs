//! Dense active-set solvers for the QPs of the cascade.
//!
//! Every QP of the cascade lives in the coordinates z of a block of columns
//! of the orthonormal null-space basis Z, `x = base + Z z`, and its
//! inequality rows `l ≤ c·x ≤ u` come straight from the levels (rows are
//! kept in x-space; a row's projected normal `Zᵀc` is computed only when the
//! row enters a factorisation). Two solvers cover the four QP kinds:
//!
//! * [`ActiveSet::solve_proximal`]: `min ½‖z‖²` (strictly convex, H = I),
//!   the Goldfarb–Idnani dual active-set method (as eiquadprog). It starts
//!   at the unconstrained minimum z = 0, which may violate any row, so it
//!   needs no feasible point and proves infeasibility when there is none.
//!   Used for the feasibility QP of a level with inequalities (closest point
//!   of the least-squares optimal set meeting all rows) and for the final
//!   minimum-norm level (around the minimum-norm point).
//! * [`ActiveSet::solve_least_squares`]: `min ½‖M z − t‖² + ½ Σ_soft w²`, a
//!   primal active-set method on the least-squares form (no normal
//!   equations). M may be rank deficient (the level's objective ignores the
//!   directions its equalities do not see): each step is the minimum-norm
//!   least-squares step on the current face, so singular directions are
//!   handled exactly, without any regularisation. It needs a feasible start,
//!   which the cascade always has (the current point meets every held row).
//!   *Soft* rows are the elastic rows of a level: the slack of an active
//!   soft row is eliminated (`w = bound − c·x`, the row becomes one more
//!   least-squares row), that of an inactive one is zero.
//!
//! Warm start: each row carries a hint, its state in the final working set
//! of the same QP in the previous solve. The dual method considers the
//! violated hinted rows first. The primal method jumps to the optimum of the
//! hinted face, adds the rows violated there and solves the face again (a
//! "crash", a few rounds); once that point is feasible it is the start. Both
//! are exact for any hint; a good hint only saves iterations.
//!
//! All buffers are sized at construction; nothing here allocates.

mod centre;
mod crash;
mod dual;
mod face;
mod primal;
mod row_state;
mod rows;
mod triangle_face;
mod updated_qr;

pub(crate) use self::row_state::{Bound, Role, RowHint};
pub(crate) use self::rows::Row;

use self::centre::CentreWork;
use self::dual::DualFactors;
use self::face::{FaceWork, WorkingSet};
use self::primal::Objective;
use self::row_state::RowState;
use self::rows::RowList;
use self::triangle_face::TriangleFace;
use super::basis::BasisBlock;
use super::sparse::SparseRows;
use super::dense;

/// A row counts as linearly dependent on the working set when its part
/// orthogonal to the working normals is below this fraction of its norm.
const DEPENDENCE: f64 = 1e-10;

/// An allowance for the round-off of a row's product `c·x`, as a multiple
/// of ‖c‖ ‖x‖∞: several times the √n ε that a sum of n ≤ 64 terms
/// typically carries.
const ROUND_OFF: f64 = 64.0 * f64::EPSILON;

/// The coordinates of a QP: `x = base + Z[:, first..first + columns] z`.
pub(crate) struct Space<'a> {
    /// The nonzeros of every level's inequality rows.
    pub(crate) sparse: &'a [SparseRows],
    /// The basis columns of the QP's coordinates.
    pub(crate) basis: BasisBlock<'a>,
    /// Number of coordinates (the block's width).
    pub(crate) columns: usize,
    /// Length n.
    pub(crate) base: &'a [f64],
    /// The previous solution of the same QP (length n), if any: the primal
    /// warm start looks for its first point near it.
    pub(crate) reference: Option<&'a [f64]>,
    /// After the primal method's optimum, move the components its
    /// objective ignores inside the working rows that do not bind (see
    /// the `centre` module).
    pub(crate) centre: bool,
}

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Status {
    /// The optimum is in [`ActiveSet::solution`].
    Optimal,
    /// The hard rows have no common point (dual solver only).
    Infeasible,
    /// Iteration limit or numerical trouble: use another solver.
    Failed,
}

/// Result of one solve.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Outcome {
    pub(crate) status: Status,
    pub(crate) iterations: u32,
}

impl Outcome {
    pub(crate) fn failed(iterations: u32) -> Self {
        Self {
            status: Status::Failed,
            iterations,
        }
    }
}

/// Numerical limits of one solve.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Limits {
    /// A row whose projected normal is below this fraction of its norm
    /// cannot be moved by z.
    pub(crate) rank_tolerance: f64,
    pub(crate) max_iterations: u32,
}

/// Rows, factorisations and scratch of the active-set solvers.
pub(crate) struct ActiveSet {
    n: usize,
    /// The rows of the current QP and what is known of them.
    list: RowList,
    /// The current point: coordinates z and x = base + Z z.
    z: Vec<f64>,
    x: Vec<f64>,
    /// An x-space direction `Z p`.
    dx: Vec<f64>,
    /// Factorisation of the dual method's active set.
    dual: DualFactors,
    /// The least-squares objective of the primal method.
    objective: Objective,
    /// The primal method's working set and the QR of its normals.
    working: WorkingSet,
    /// The row values are the products at the current x (computed by
    /// [`refresh_values`](Self::refresh_values), not stepped since).
    values_at_x: bool,
    /// Scratch of the primal method's face solves and multipliers.
    face: FaceWork,
    /// Scratch of the face solves through a triangular objective.
    triangle_face: TriangleFace,
    /// Scratch of the step that centres the primal method's answer.
    centre: CentreWork,
}

impl ActiveSet {
    /// Buffers for x ∈ Rⁿ, objectives of at most `max_objective_rows` rows,
    /// at most `total_rows` inequality rows per QP, at most
    /// `max_level_rows` inequality rows in one level (the soft rows of a QP
    /// all belong to one level).
    pub(crate) fn new(
        n: usize,
        max_objective_rows: usize,
        total_rows: usize,
        max_level_rows: usize,
        levels: usize,
    ) -> Self {
        let stacked_rows = max_objective_rows + max_level_rows;
        let wide = n.max(stacked_rows).max(1);
        Self {
            n,
            list: RowList::new(n, total_rows, levels),
            z: vec![0.0; n],
            x: vec![0.0; n],
            dx: vec![0.0; n],
            dual: DualFactors::new(n, total_rows),
            objective: Objective::new(n, max_objective_rows),
            working: WorkingSet::new(n, total_rows, wide),
            face: FaceWork::new(n, stacked_rows, wide),
            triangle_face: TriangleFace::new(n),
            values_at_x: false,
            centre: CentreWork::new(n, max_objective_rows, total_rows),
        }
    }

    /// Empties the row list and the objective.
    pub(crate) fn clear(&mut self) {
        self.list.clear();
        self.objective.rows = 0;
    }

    /// Appends a row; rows of one level must be pushed consecutively and
    /// at most once each. Returns false if the list is full.
    pub(crate) fn push_row(&mut self, row: Row) -> bool {
        self.list.push(row)
    }

    /// The rows of the last QP.
    pub(crate) fn rows(&self) -> &[Row] {
        &self.list.rows
    }

    /// State of row `i` of the list in the final working set of the last
    /// solve. Pass it back as [`Row::hint`].
    pub(crate) fn working_state(&self, i: usize) -> RowHint {
        self.list.hint(i)
    }

    /// Sets the objective size and returns (M, t) to fill: M is
    /// `rows × columns`, column-major with leading dimension `rows`. Returns
    /// None if it does not fit.
    pub(crate) fn objective_mut(
        &mut self,
        rows: usize,
        columns: usize,
    ) -> Option<(&mut [f64], &mut [f64])> {
        if rows > self.objective.max_rows || columns > self.n {
            return None;
        }
        self.objective.rows = rows;
        self.face.invalidate();
        Some((
            &mut self.objective.matrix[..rows * columns],
            &mut self.objective.target[..rows],
        ))
    }

    /// The projected normal `Zᵀc` of listed row `i` in the last QP's
    /// coordinates (length `columns`), if the solve computed it.
    pub(crate) fn normal(&self, i: usize, columns: usize) -> Option<&[f64]> {
        self.list.has_normal[i].then(|| &self.list.normals[i * self.n..i * self.n + columns])
    }

    /// x of the last successful solve (length n).
    pub(crate) fn solution(&self) -> &[f64] {
        &self.x[..self.n]
    }

    /// Checks the last solution against every hard row of the QP, with
    /// the row's `margin` and the round-off of the check's own product
    /// (`ROUND_OFF · ‖c‖ · ‖x‖∞`), from freshly computed values (the
    /// solvers update values incrementally; values computed at this x and
    /// not stepped since are fresh already). A row may end a solve at its
    /// margin exactly: one that joined the working set there, within the
    /// margin past its bound, is held where it joined.
    pub(crate) fn verify(&mut self, space: &Space) -> bool {
        if !self.x[..self.n].iter().all(|value| value.is_finite()) {
            return false;
        }
        if !self.values_at_x {
            self.list.products(space, &self.x, false);
            self.values_at_x = true;
        }
        let largest = self.x[..self.n].iter().fold(0.0, |largest: f64, value| largest.max(value.abs()));
        self.list
            .rows
            .iter()
            .zip(&self.list.values)
            .all(|(row, &value)| {
                let allowance = row.margin + ROUND_OFF * row.norm * largest;
                row.role == Role::Soft || (value >= row.lower - allowance && value <= row.upper + allowance)
            })
    }

    /// Starts a solve at z = 0 (x = base) with every row free and its value
    /// at the base point.
    fn reset(&mut self, space: &Space) {
        let count = self.list.rows.len();
        self.z[..space.columns].fill(0.0);
        self.x[..self.n].copy_from_slice(space.base);
        self.list.has_normal[..count].fill(false);
        self.list.state[..count].fill(RowState::Free);
        self.list.products_at_base(space);
        self.values_at_x = false;
        self.face.invalidate();
    }

    /// `x = base + Z z`.
    fn point_from_coordinates(&mut self, space: &Space) {
        let n = self.n;
        self.x[..n].copy_from_slice(space.base);
        space
            .basis
            .add_combination(&mut self.x[..n], &self.z[..space.columns]);
    }

    /// The end of a method that reached its optimum: `x = base + Z z`, and
    /// `Optimal` unless round-off left x non-finite.
    fn finish_optimal(&mut self, space: &Space, iterations: u32) -> Outcome {
        // Values fresh at x mean x is `base + Z z` for this z already.
        if !self.values_at_x {
            self.point_from_coordinates(space);
        }
        if self.x.iter().all(|value| value.is_finite()) {
            Outcome {
                status: Status::Optimal,
                iterations,
            }
        } else {
            Outcome::failed(iterations)
        }
    }

    /// Values of every row at `x = base + Z z`.
    fn refresh_values(&mut self, space: &Space) {
        self.point_from_coordinates(space);
        self.list.products(space, &self.x, false);
        self.values_at_x = true;
    }
}

/// Fills `dx = Z p` for the z-space direction `p` and the `slopes` of every
/// listed row along it.
fn slopes_along(list: &mut RowList, dx: &mut [f64], space: &Space, p: &[f64]) {
    dx.fill(0.0);
    space.basis.add_combination(dx, p);
    list.products(space, dx, true);
}

/// A reproducible stream of numbers in (−1, 1) for the unit tests.
#[cfg(test)]
pub(crate) fn test_stream(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}
