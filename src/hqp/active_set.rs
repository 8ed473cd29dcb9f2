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

use super::dense;
use super::Level;

/// Which bound of an inequality row `l ≤ c·x ≤ u` a working row holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Bound {
    /// `c·x ≥ l`.
    Lower,
    /// `c·x ≤ u`.
    Upper,
}

/// State of a listed row during one solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum RowState {
    /// Not in the working set.
    Free,
    /// In the working set at this bound: a hard row held there, or a soft
    /// row whose slack is active there (the row's [`Role`] says which).
    Active(Bound),
    /// Set aside for the rest of a solve: a row that could not join the
    /// working set because its normal depends on the working rows (a
    /// degenerate vertex) while it is met within its margin.
    /// [`ActiveSet::verify`] still checks it.
    Ignored,
}

/// What a warm start knows of a row: its state in the final working set of
/// the same QP in the previous solve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) enum RowHint {
    /// Not in the working set (or no previous solve).
    #[default]
    Free,
    /// In the working set at `bound`, with the role the row had then.
    Active { role: Role, bound: Bound },
}

/// A row counts as linearly dependent on the working set when its part
/// orthogonal to the working normals is below this fraction of its norm.
const DEPENDENCE: f64 = 1e-10;
/// A row's change along a direction is ignored below this fraction of
/// ‖c‖·‖d‖ (it cannot block a step).
const DIRECTION: f64 = 1e-12;
/// Multipliers within this fraction of the gradient scale count as ≥ 0.
const MULTIPLIER: f64 = 1e-10;
/// Rank tolerance of a face least-squares problem, relative to the largest
/// row norm of its matrix.
const FACE_RANK: f64 = 1e-11;
/// A primal step shorter than this (relative to 1 + ‖z‖) is zero.
const STEP: f64 = 1e-14;
/// Rounds of the primal warm start (face optimum, add violated rows); each
/// costs about one primal iteration, a failed warm start a walk from x₀.
const CRASH_ROUNDS: usize = 10;

/// How a row enters a QP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Role {
    /// `l ≤ c·x ≤ u` must hold.
    Hard,
    /// Elastic: `l ≤ c·x + w ≤ u` with `½ w²` in the objective (primal
    /// solver only).
    Soft,
}

/// One inequality row of a QP.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Row {
    /// Level index and row index in that level.
    pub(crate) level: usize,
    pub(crate) row: usize,
    /// Bounds as the QP sees them (already widened where the cascade widens).
    pub(crate) lower: f64,
    pub(crate) upper: f64,
    pub(crate) role: Role,
    /// ‖c‖ of the unprojected row.
    pub(crate) norm: f64,
    /// Violations up to this much are accepted (row units).
    pub(crate) tolerance: f64,
    /// Violations up to this much pass [`ActiveSet::verify`] (row units).
    pub(crate) margin: f64,
    /// Distance to a bound within which a warm row counts as tight at the
    /// primal start (row units).
    pub(crate) tight: f64,
    /// Warm-start hint: the row's state in the final working set of the
    /// same QP in the previous solve (see
    /// [`working_state`](ActiveSet::working_state)).
    pub(crate) hint: RowHint,
}

/// The coordinates of a QP: `x = base + Z[:, first..first + columns] z`.
pub(crate) struct Space<'a> {
    pub(crate) levels: &'a [Level],
    /// n × n, column-major.
    pub(crate) basis: &'a [f64],
    pub(crate) first: usize,
    pub(crate) columns: usize,
    /// Length n.
    pub(crate) base: &'a [f64],
    /// The previous solution of the same QP (length n), if any: the primal
    /// warm start looks for its first point near it.
    pub(crate) reference: Option<&'a [f64]>,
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
    max_objective_rows: usize,
    rows: Vec<Row>,
    /// (level, first list index, end list index) of consecutive rows of one
    /// level.
    segments: Vec<(usize, usize, usize)>,
    /// c·x of every row at the current point.
    values: Vec<f64>,
    /// c·x of every row at the base point.
    base_values: Vec<f64>,
    /// c·d of every row along the current x-space direction.
    slopes: Vec<f64>,
    state: Vec<RowState>,
    /// Projected normal Zᵀc of row i at `i * n`.
    normals: Vec<f64>,
    has_normal: Vec<bool>,
    /// ‖Zᵀc‖ once projected.
    normal_norms: Vec<f64>,
    level_scratch: Vec<f64>,
    row_scratch: Vec<f64>,
    z: Vec<f64>,
    x: Vec<f64>,
    dx: Vec<f64>,
    // Dual method.
    /// J (columns × columns, leading dimension columns): orthogonal; its
    /// first q columns span the active normals.
    j: Vec<f64>,
    /// R (q × q upper triangular, leading dimension columns): active
    /// normals = J₁ R.
    r: Vec<f64>,
    d: Vec<f64>,
    direction: Vec<f64>,
    dual: Vec<f64>,
    multipliers: Vec<f64>,
    /// Listed rows in the active set, in the order of the columns of R.
    active: Vec<usize>,
    // Primal method.
    /// M (objective_rows × columns, leading dimension objective_rows).
    objective: Vec<f64>,
    target: Vec<f64>,
    objective_rows: usize,
    working: Vec<usize>,
    /// Leading working rows whose factorisation in `w_factor` is valid.
    factored: usize,
    soft: Vec<usize>,
    /// Working normals and their Householder QR (columns × k).
    w_factor: Vec<f64>,
    w_tau: Vec<f64>,
    /// `[M; soft normals]`, then times Q.
    stacked: Vec<f64>,
    residual: Vec<f64>,
    /// Transposed face matrix and its QR.
    t_factor: Vec<f64>,
    t_tau: Vec<f64>,
    t_permutation: Vec<usize>,
    /// QR of the trapezoidal factor for rank-deficient faces.
    s_factor: Vec<f64>,
    s_tau: Vec<f64>,
    s_permutation: Vec<usize>,
    permuted: Vec<f64>,
    step: Vec<f64>,
    gradient: Vec<f64>,
    lambda: Vec<f64>,
    scratch: Vec<f64>,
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
            max_objective_rows,
            rows: Vec::with_capacity(total_rows),
            segments: Vec::with_capacity(levels),
            values: vec![0.0; total_rows],
            base_values: vec![0.0; total_rows],
            slopes: vec![0.0; total_rows],
            state: vec![RowState::Free; total_rows],
            normals: vec![0.0; total_rows * n],
            has_normal: vec![false; total_rows],
            normal_norms: vec![0.0; total_rows],
            level_scratch: vec![0.0; max_level_rows.max(1)],
            row_scratch: vec![0.0; n],
            z: vec![0.0; n],
            x: vec![0.0; n],
            dx: vec![0.0; n],
            j: vec![0.0; n * n],
            r: vec![0.0; n * n],
            d: vec![0.0; n],
            direction: vec![0.0; n],
            dual: vec![0.0; n],
            multipliers: vec![0.0; n + 1],
            active: Vec::with_capacity(n + 1),
            objective: vec![0.0; max_objective_rows * n],
            target: vec![0.0; max_objective_rows],
            objective_rows: 0,
            working: Vec::with_capacity(total_rows),
            factored: 0,
            soft: Vec::with_capacity(total_rows),
            w_factor: vec![0.0; n * total_rows.max(n)],
            w_tau: vec![0.0; wide],
            stacked: vec![0.0; stacked_rows * n],
            residual: vec![0.0; stacked_rows],
            t_factor: vec![0.0; n * stacked_rows],
            t_tau: vec![0.0; wide],
            t_permutation: vec![0; stacked_rows],
            s_factor: vec![0.0; stacked_rows * n.min(stacked_rows)],
            s_tau: vec![0.0; wide],
            s_permutation: vec![0; wide],
            permuted: vec![0.0; stacked_rows],
            step: vec![0.0; n],
            gradient: vec![0.0; n],
            lambda: vec![0.0; wide],
            scratch: vec![0.0; wide],
        }
    }

    /// Empties the row list and the objective.
    pub(crate) fn clear(&mut self) {
        self.rows.clear();
        self.segments.clear();
        self.objective_rows = 0;
    }

    /// Appends a row; rows of one level must be pushed consecutively and
    /// at most once each. Returns false if the list is full.
    pub(crate) fn push_row(&mut self, row: Row) -> bool {
        if self.rows.len() == self.rows.capacity() {
            return false;
        }
        let index = self.rows.len();
        match self.segments.last_mut() {
            Some(segment) if segment.0 == row.level => segment.2 = index + 1,
            _ => {
                if self.segments.len() == self.segments.capacity() {
                    return false;
                }
                self.segments.push((row.level, index, index + 1));
            }
        }
        self.rows.push(row);
        true
    }

    /// The rows of the last QP.
    pub(crate) fn rows(&self) -> &[Row] {
        &self.rows
    }

    /// State of row `i` of the list in the final working set of the last
    /// solve. Pass it back as [`Row::hint`].
    pub(crate) fn working_state(&self, i: usize) -> RowHint {
        match self.state[i] {
            RowState::Active(bound) => RowHint::Active {
                role: self.rows[i].role,
                bound,
            },
            RowState::Free | RowState::Ignored => RowHint::Free,
        }
    }

    /// Sets the objective size and returns (M, t) to fill: M is
    /// `rows × columns`, column-major with leading dimension `rows`. Returns
    /// None if it does not fit.
    pub(crate) fn objective_mut(
        &mut self,
        rows: usize,
        columns: usize,
    ) -> Option<(&mut [f64], &mut [f64])> {
        if rows > self.max_objective_rows || columns > self.n {
            return None;
        }
        self.objective_rows = rows;
        Some((
            &mut self.objective[..rows * columns],
            &mut self.target[..rows],
        ))
    }

    /// x of the last successful solve (length n).
    pub(crate) fn solution(&self) -> &[f64] {
        &self.x[..self.n]
    }

    /// Checks the last solution against every hard row of the QP, with
    /// the row's `margin`, from freshly computed values (the solvers update
    /// values incrementally).
    pub(crate) fn verify(&mut self, space: &Space) -> bool {
        if !self.x[..self.n].iter().all(|value| value.is_finite()) {
            return false;
        }
        let x = std::mem::take(&mut self.x);
        self.products(space, &x, false);
        self.x = x;
        self.rows.iter().zip(&self.values).all(|(row, &value)| {
            row.role == Role::Soft
                || (value >= row.lower - row.margin && value <= row.upper + row.margin)
        })
    }

    // ------------------------------------------------------------------
    // Shared helpers.

    /// `out[i] = c_i · y` for every listed row.
    fn products(&mut self, space: &Space, y: &[f64], into_slopes: bool) {
        let n = self.n;
        let out = if into_slopes {
            &mut self.slopes
        } else {
            &mut self.values
        };
        for &(level_index, start, end) in &self.segments {
            let level = &space.levels[level_index];
            let rows = level.inequality_rows();
            dense::multiply(
                level.inequality_matrix.as_slice(),
                rows,
                y,
                n,
                &mut self.level_scratch,
                rows,
                rows,
                n,
                1,
            );
            for (value, row) in out[start..end].iter_mut().zip(&self.rows[start..end]) {
                *value = self.level_scratch[row.row];
            }
        }
    }

    /// Computes the projected normal of row `i` if needed.
    fn project(&mut self, space: &Space, i: usize) {
        if self.has_normal[i] {
            return;
        }
        let n = self.n;
        let row = self.rows[i];
        let level = &space.levels[row.level];
        let rows = level.inequality_rows();
        let matrix = level.inequality_matrix.as_slice();
        for (k, value) in self.row_scratch.iter_mut().enumerate() {
            *value = matrix[row.row + k * rows];
        }
        let out = &mut self.normals[i * n..i * n + space.columns];
        for (column, value) in out.iter_mut().enumerate() {
            let start = (space.first + column) * n;
            *value = dense::dot(&space.basis[start..start + n], &self.row_scratch);
        }
        self.normal_norms[i] = dense::dot(out, out).sqrt();
        self.has_normal[i] = true;
    }

    /// `x = base + Z z`.
    fn point_from_coordinates(&mut self, space: &Space) {
        let n = self.n;
        self.x[..n].copy_from_slice(space.base);
        add_columns(
            &mut self.x[..n],
            space.basis,
            n,
            space.first,
            &self.z[..space.columns],
        );
    }

    /// `dx = Z p` for the coordinates in `source`.
    fn x_direction(&mut self, space: &Space, use_step: bool) {
        let n = self.n;
        self.dx[..n].fill(0.0);
        let source = if use_step {
            &self.step[..space.columns]
        } else {
            &self.direction[..space.columns]
        };
        add_columns(&mut self.dx[..n], space.basis, n, space.first, source);
    }

    fn reset(&mut self, space: &Space) {
        let count = self.rows.len();
        self.z[..space.columns].fill(0.0);
        self.x[..self.n].copy_from_slice(space.base);
        self.has_normal[..count].fill(false);
        self.state[..count].fill(RowState::Free);
        let base = space.base;
        self.products(space, base, false);
    }

    // ------------------------------------------------------------------
    // Dual method (Goldfarb–Idnani) for min ½‖z‖².

    /// `min ½‖z‖²` over the space's coordinates subject to every listed
    /// row (all must be [`Role::Hard`]). On success the optimum x is in
    /// [`solution`](Self::solution).
    pub(crate) fn solve_proximal(&mut self, space: &Space, limits: &Limits) -> Outcome {
        let columns = space.columns;
        let count = self.rows.len();
        self.reset(space);
        self.active.clear();
        let j = &mut self.j[..columns * columns];
        j.fill(0.0);
        for k in 0..columns {
            j[k + k * columns] = 1.0;
        }
        let mut warm_phase = self.rows.iter().any(|row| row.hint != RowHint::Free);
        if warm_phase {
            for i in 0..count {
                if self.rows[i].hint != RowHint::Free {
                    self.project(space, i);
                }
            }
        }
        let mut iterations: u32 = 0;
        let failed = |iterations| Outcome {
            status: Status::Failed,
            iterations,
        };
        loop {
            let Some((p, side, violation)) = self.most_violated(warm_phase) else {
                if warm_phase {
                    // Every warm row holds: check all rows from here on.
                    warm_phase = false;
                    self.point_from_coordinates(space);
                    let x = std::mem::take(&mut self.x);
                    self.products(space, &x, false);
                    self.x = x;
                    continue;
                }
                break;
            };
            iterations += 1;
            if iterations > limits.max_iterations {
                return failed(iterations);
            }
            self.project(space, p);
            let norm = self.normal_norms[p];
            if norm.is_nan() || norm <= limits.rank_tolerance * self.rows[p].norm {
                // z cannot move this row: a violation within the margin is
                // round-off, a larger one makes the QP infeasible.
                if violation <= self.rows[p].margin {
                    self.state[p] = RowState::Ignored;
                    continue;
                }
                return Outcome {
                    status: Status::Infeasible,
                    iterations,
                };
            }
            let sign = if side == Bound::Lower { 1.0 } else { -1.0 };
            // Violation as a negative slack of `sign · c·x ≥ sign · bound`.
            let mut slack = -violation;
            let mut added = 0.0;
            loop {
                let q = self.active.len();
                let n = self.n;
                let normal = &self.normals[p * n..p * n + columns];
                for column in 0..columns {
                    self.d[column] = sign
                        * dense::dot(&self.j[column * columns..(column + 1) * columns], normal);
                }
                let direction = &mut self.direction[..columns];
                direction.fill(0.0);
                let mut tail = 0.0;
                for column in q..columns {
                    let factor = self.d[column];
                    tail += factor * factor;
                    if factor != 0.0 {
                        let source = &self.j[column * columns..(column + 1) * columns];
                        for (value, entry) in direction.iter_mut().zip(source) {
                            *value += factor * entry;
                        }
                    }
                }
                self.dual[..q].copy_from_slice(&self.d[..q]);
                dense::solve_upper(&self.r, columns, q, &mut self.dual[..q]);
                let mut partial = f64::INFINITY;
                let mut blocking = usize::MAX;
                for k in 0..q {
                    let rate = self.dual[k];
                    if rate > 0.0 {
                        let ratio = self.multipliers[k] / rate;
                        if ratio < partial {
                            partial = ratio;
                            blocking = k;
                        }
                    }
                }
                let dependent = tail.is_nan() || tail <= (DEPENDENCE * norm) * (DEPENDENCE * norm);
                if dependent && added == 0.0 && -slack <= self.rows[p].margin {
                    // A degenerate vertex: the row depends on the active
                    // ones and is met within its margin. Later steps keep
                    // it where it is (they are orthogonal to the active
                    // normals) until a row leaves the active set.
                    self.state[p] = RowState::Ignored;
                    break;
                }
                let full = if dependent {
                    f64::INFINITY
                } else {
                    -slack / tail
                };
                let t = partial.min(full);
                if !t.is_finite() {
                    if t.is_nan() {
                        return failed(iterations);
                    }
                    if -slack <= self.rows[p].margin {
                        // As above, after partial steps gave the row the
                        // multiplier `added`: its normal is Σ r_k n_k, so
                        // that multiplier moves onto the active rows,
                        // which keeps z = Σ u_k n_k.
                        for k in 0..q {
                            self.multipliers[k] += added * self.dual[k];
                        }
                        if self.multipliers[..q].iter().any(|&u| u < 0.0) {
                            return failed(iterations);
                        }
                        self.state[p] = RowState::Ignored;
                        break;
                    }
                    return Outcome {
                        status: Status::Infeasible,
                        iterations,
                    };
                }
                for k in 0..q {
                    self.multipliers[k] -= t * self.dual[k];
                }
                added += t;
                if dependent {
                    self.drop_active(blocking, columns);
                    iterations += 1;
                    if iterations > limits.max_iterations {
                        return failed(iterations);
                    }
                    continue;
                }
                for (value, step) in self.z[..columns].iter_mut().zip(&self.direction[..columns]) {
                    *value += t * step;
                }
                slack += t * tail;
                if warm_phase {
                    for i in 0..count {
                        if self.has_normal[i] {
                            let change = dense::dot(
                                &self.normals[i * n..i * n + columns],
                                &self.direction[..columns],
                            );
                            self.values[i] += t * change;
                        }
                    }
                } else {
                    self.x_direction(space, false);
                    let dx = std::mem::take(&mut self.dx);
                    self.products(space, &dx, true);
                    self.dx = dx;
                    for (value, slope) in self.values[..count].iter_mut().zip(&self.slopes) {
                        *value += t * slope;
                    }
                }
                if full <= partial {
                    if !self.add_active(p, side, added, columns) {
                        return failed(iterations);
                    }
                    break;
                }
                self.drop_active(blocking, columns);
                iterations += 1;
                if iterations > limits.max_iterations {
                    return failed(iterations);
                }
            }
        }
        self.point_from_coordinates(space);
        if self.x.iter().all(|value| value.is_finite()) {
            Outcome {
                status: Status::Optimal,
                iterations,
            }
        } else {
            failed(iterations)
        }
    }

    /// The free row with the largest violation relative to its norm:
    /// (row, side to activate, violation > 0).
    fn most_violated(&self, warm_only: bool) -> Option<(usize, Bound, f64)> {
        let mut best: Option<(usize, Bound, f64)> = None;
        let mut best_score = 0.0;
        for (i, row) in self.rows.iter().enumerate() {
            if self.state[i] != RowState::Free || (warm_only && row.hint == RowHint::Free) {
                continue;
            }
            let value = self.values[i];
            let (side, violation) = if value < row.lower {
                (Bound::Lower, row.lower - value)
            } else if value > row.upper {
                (Bound::Upper, value - row.upper)
            } else {
                continue;
            };
            if violation.is_nan() || violation <= row.tolerance {
                continue;
            }
            let score = violation / row.norm.max(f64::MIN_POSITIVE);
            if score > best_score {
                best_score = score;
                best = Some((i, side, violation));
            }
        }
        best
    }

    /// Adds the constraint whose `d = Jᵀ n` is in `self.d`.
    fn add_active(&mut self, p: usize, side: Bound, multiplier: f64, columns: usize) -> bool {
        let q = self.active.len();
        if q >= columns {
            return false;
        }
        for column in (q + 1..columns).rev() {
            let (a, b) = (self.d[column - 1], self.d[column]);
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (cosine, sine) = (a / h, b / h);
            self.d[column - 1] = h;
            self.d[column] = 0.0;
            rotate_columns(&mut self.j, columns, column - 1, column, cosine, sine);
        }
        if self.d[q] == 0.0 || !self.d[q].is_finite() {
            return false;
        }
        for row in 0..=q {
            self.r[row + q * columns] = self.d[row];
        }
        self.active.push(p);
        self.multipliers[q] = multiplier;
        self.state[p] = RowState::Active(side);
        true
    }

    /// Rows set aside at a degenerate vertex take part again once the
    /// working (active) set shrinks: their normals may no longer depend on
    /// it.
    fn restore_ignored(&mut self) {
        for state in self.state[..self.rows.len()].iter_mut() {
            if *state == RowState::Ignored {
                *state = RowState::Free;
            }
        }
    }

    /// Removes active constraint `k` and restores R to triangular form.
    fn drop_active(&mut self, k: usize, columns: usize) {
        self.restore_ignored();
        let q = self.active.len();
        let removed = self.active.remove(k);
        self.state[removed] = RowState::Free;
        for position in k..q - 1 {
            self.multipliers[position] = self.multipliers[position + 1];
            for row in 0..=position + 1 {
                self.r[row + position * columns] = self.r[row + (position + 1) * columns];
            }
        }
        for position in k..q - 1 {
            let a = self.r[position + position * columns];
            let b = self.r[position + 1 + position * columns];
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (cosine, sine) = (a / h, b / h);
            self.r[position + position * columns] = h;
            self.r[position + 1 + position * columns] = 0.0;
            for later in position + 1..q - 1 {
                let upper = self.r[position + later * columns];
                let lower = self.r[position + 1 + later * columns];
                self.r[position + later * columns] = cosine * upper + sine * lower;
                self.r[position + 1 + later * columns] = -sine * upper + cosine * lower;
            }
            rotate_columns(&mut self.j, columns, position, position + 1, cosine, sine);
        }
    }

    // ------------------------------------------------------------------
    // Primal method on the least-squares form.

    /// `min ½‖M z − t‖² + ½ Σ_soft w²` (M, t from
    /// [`objective_mut`](Self::objective_mut)) subject to the listed rows;
    /// z = 0 must meet every hard row. On success the optimum x is in
    /// [`solution`](Self::solution).
    ///
    /// With hints, the solve first jumps to the optimum of the hinted face
    /// (the crash, see [`crash`](Self::crash)); otherwise, or if that point
    /// cannot be made feasible, it starts at z = 0.
    pub(crate) fn solve_least_squares(&mut self, space: &Space, limits: &Limits) -> Outcome {
        let columns = space.columns;
        let count = self.rows.len();
        self.reset(space);
        self.base_values[..count].copy_from_slice(&self.values[..count]);
        let mut iterations: u32 = 0;
        let hinted = self.rows.iter().any(|row| row.hint != RowHint::Free);
        let crashed = hinted && self.crash(space, &mut iterations);
        if !crashed {
            self.cold_start(space);
        }
        // After a crash the working set is factored and z is on its face
        // optimum: go straight to the multipliers.
        let mut on_optimum = crashed;
        let failed = |iterations| Outcome {
            status: Status::Failed,
            iterations,
        };
        let mut k = self.working.len();
        loop {
            if on_optimum {
                on_optimum = false;
                match self.worst_multiplier(columns, k) {
                    None => break,
                    Some(position) => {
                        self.release(position, k);
                        continue;
                    }
                }
            }
            iterations += 1;
            if iterations > limits.max_iterations {
                return failed(iterations);
            }
            k = self.factor_working(columns);
            if !self.face_step(columns, k) {
                return failed(iterations);
            }
            let step_norm = dense::dot(&self.step[..columns], &self.step[..columns]).sqrt();
            let z_norm = dense::dot(&self.z[..columns], &self.z[..columns]).sqrt();
            if step_norm > STEP * (1.0 + z_norm) {
                self.x_direction(space, true);
                let dx = std::mem::take(&mut self.dx);
                self.products(space, &dx, true);
                let dx_norm = dense::dot(&dx[..self.n], &dx[..self.n]).sqrt();
                self.dx = dx;
                let mut alpha = 1.0;
                let mut blocking: Option<(usize, Bound)> = None;
                for i in 0..count {
                    if self.state[i] != RowState::Free {
                        continue;
                    }
                    let row = &self.rows[i];
                    let slope = self.slopes[i];
                    let guard = DIRECTION * row.norm * dx_norm;
                    let value = self.values[i];
                    let (ratio, side) = if slope > guard && row.upper.is_finite() {
                        ((row.upper - value) / slope, Bound::Upper)
                    } else if slope < -guard && row.lower.is_finite() {
                        ((row.lower - value) / slope, Bound::Lower)
                    } else {
                        continue;
                    };
                    let ratio = ratio.max(0.0);
                    if ratio < alpha {
                        alpha = ratio;
                        blocking = Some((i, side));
                    }
                }
                for (value, step) in self.z[..columns].iter_mut().zip(&self.step[..columns]) {
                    *value += alpha * step;
                }
                for (value, slope) in self.values[..count].iter_mut().zip(&self.slopes) {
                    *value += alpha * slope;
                }
                if let Some((i, side)) = blocking {
                    self.activate(space, i, side);
                    continue;
                }
            }
            // On the face optimum: check the multipliers.
            match self.worst_multiplier(columns, k) {
                None => break,
                Some(position) => self.release(position, k),
            }
        }
        self.point_from_coordinates(space);
        if self.x.iter().all(|value| value.is_finite()) {
            Outcome {
                status: Status::Optimal,
                iterations,
            }
        } else {
            failed(iterations)
        }
    }

    /// Puts row `i` into the working set at `side` (hard rows) or makes it
    /// an active soft row.
    fn activate(&mut self, space: &Space, i: usize, side: Bound) {
        self.project(space, i);
        if self.rows[i].role == Role::Soft {
            self.state[i] = RowState::Active(side);
            self.soft.push(i);
        } else {
            self.state[i] = RowState::Active(side);
            self.working.push(i);
        }
    }

    /// Primal start at z = 0: violated soft rows active, hinted hard rows
    /// that are tight at z = 0 in the working set.
    fn cold_start(&mut self, space: &Space) {
        let count = self.rows.len();
        self.z[..space.columns].fill(0.0);
        self.values[..count].copy_from_slice(&self.base_values[..count]);
        self.state[..count].fill(RowState::Free);
        self.working.clear();
        self.factored = 0;
        self.soft.clear();
        for i in 0..count {
            let row = self.rows[i];
            let value = self.values[i];
            match row.role {
                Role::Soft => {
                    if value > row.upper {
                        self.activate(space, i, Bound::Upper);
                    } else if value < row.lower {
                        self.activate(space, i, Bound::Lower);
                    }
                }
                Role::Hard => {
                    if row.hint == RowHint::Free {
                        continue;
                    }
                    if value >= row.upper - row.tight {
                        self.activate(space, i, Bound::Upper);
                    } else if value <= row.lower + row.tight {
                        self.activate(space, i, Bound::Lower);
                    }
                }
            }
        }
    }

    /// Warm start of the primal method: the optimum of the face of the
    /// hinted working set (its hard rows at their bounds, its soft rows
    /// active), then every row violated there joins the working set and the
    /// face is solved again, a few times. Returns true with a feasible
    /// point, its working set and soft set in place; false if no feasible
    /// point came out (the caller then starts at z = 0).
    fn crash(&mut self, space: &Space, iterations: &mut u32) -> bool {
        let n = self.n;
        let columns = space.columns;
        let count = self.rows.len();
        self.state[..count].fill(RowState::Free);
        self.working.clear();
        self.factored = 0;
        self.soft.clear();
        for i in 0..count {
            let row = self.rows[i];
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
        let mut previous = 0;
        let mut previous_soft = 0;
        for round in 0..CRASH_ROUNDS {
            *iterations += 1;
            let k = self.factor_working(columns);
            // Particular point of the face: the z closest to the reference
            // (the previous solution; else 0) with every working row at its
            // bound: z = z_ref + Q₁ R⁻ᵀ (h − Gᵀ z_ref), G = Q [R; 0].
            self.reference_coordinates(space);
            for (position, &i) in self.working.iter().enumerate() {
                let row = &self.rows[i];
                let moved = dense::dot(&self.normals[i * n..i * n + columns], &self.z[..columns]);
                let value = self.base_values[i] + moved;
                self.lambda[position] = if self.state[i] == RowState::Active(Bound::Upper) {
                    row.upper - value
                } else {
                    value - row.lower
                };
            }
            let correction = &mut self.step[..columns];
            correction.fill(0.0);
            correction[..k].copy_from_slice(&self.lambda[..k]);
            dense::solve_upper_transposed(&self.w_factor, columns, k, &mut correction[..k]);
            for step in (0..k).rev() {
                let tail = &self.w_factor[step * columns + step + 1..(step + 1) * columns];
                dense::apply_reflector(tail, self.w_tau[step], &mut correction[step..]);
            }
            for (value, delta) in self.z[..columns].iter_mut().zip(correction.iter()) {
                *value += delta;
            }
            // Soft rows need their values at the particular point.
            for &i in &self.soft {
                let moved = dense::dot(&self.normals[i * n..i * n + columns], &self.z[..columns]);
                self.values[i] = self.base_values[i] + moved;
            }
            // Then the optimum of the face from there.
            if !self.face_step(columns, k) {
                return false;
            }
            for (value, step) in self.z[..columns].iter_mut().zip(&self.step[..columns]) {
                *value += step;
            }
            self.refresh_values(space);
            if !self.values[..count].iter().all(|value| value.is_finite()) {
                return false;
            }
            let mut violated = false;
            for i in 0..count {
                let row = self.rows[i];
                let value = self.values[i];
                if self.state[i] == RowState::Ignored {
                    if value > row.upper + row.margin || value < row.lower - row.margin {
                        // A dependent row this face cannot meet.
                        return false;
                    }
                    continue;
                }
                if self.state[i] != RowState::Free {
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
            if !violated {
                return true;
            }
            if round > 0 && k == previous && self.soft.len() == previous_soft {
                // The rows added last round were all dependent on the
                // working set: it cannot be made feasible this way.
                return false;
            }
            previous = k;
            previous_soft = self.soft.len();
        }
        false
    }

    /// `z = Zᵀ (reference − base)`, or 0 without a reference.
    fn reference_coordinates(&mut self, space: &Space) {
        let n = self.n;
        let z = &mut self.z[..space.columns];
        match space.reference {
            Some(reference) => {
                for ((value, target), base) in
                    self.row_scratch.iter_mut().zip(reference).zip(space.base)
                {
                    *value = target - base;
                }
                for (column, value) in z.iter_mut().enumerate() {
                    let start = (space.first + column) * n;
                    *value = dense::dot(&space.basis[start..start + n], &self.row_scratch);
                }
            }
            None => z.fill(0.0),
        }
    }

    /// Values of every row at `x = base + Z z`.
    fn refresh_values(&mut self, space: &Space) {
        self.point_from_coordinates(space);
        let x = std::mem::take(&mut self.x);
        self.products(space, &x, false);
        self.x = x;
    }

    /// The step from z to the optimum of the current face (working rows
    /// fixed, soft rows active) into `step`, with the working set factored
    /// by [`factor_working`](Self::factor_working) (`k` rows). Returns false
    /// on non-finite numbers.
    fn face_step(&mut self, columns: usize, k: usize) -> bool {
        let n = self.n;
        let m = self.objective_rows;
        let soft_rows = self.soft.len();
        let stacked_rows = m + soft_rows;
        // [M; soft normals] and the residual at z.
        let mut reference: f64 = 0.0;
        for column in 0..columns {
            let target = &mut self.stacked[column * stacked_rows..(column + 1) * stacked_rows];
            target[..m].copy_from_slice(&self.objective[column * m..(column + 1) * m]);
            for (value, &i) in target[m..].iter_mut().zip(&self.soft) {
                *value = self.normals[i * n + column];
            }
        }
        for row in 0..m {
            let mut norm = 0.0;
            let mut product = 0.0;
            for column in 0..columns {
                let entry = self.objective[row + column * m];
                norm += entry * entry;
                product += entry * self.z[column];
            }
            reference = reference.max(norm);
            self.residual[row] = self.target[row] - product;
        }
        for (offset, &i) in self.soft.iter().enumerate() {
            let row = self.rows[i];
            let bound = if self.state[i] == RowState::Active(Bound::Upper) {
                row.upper
            } else {
                row.lower
            };
            self.residual[m + offset] = bound - self.values[i];
            reference = reference.max(self.normal_norms[i] * self.normal_norms[i]);
        }
        // p = Q₂ q, q = minimum-norm solution of (A Q₂) q ≈ residual.
        dense::apply_reflectors_right(
            &mut self.stacked,
            stacked_rows,
            stacked_rows,
            columns,
            &self.w_factor,
            columns,
            &self.w_tau,
            k,
            &mut self.scratch,
        );
        let threshold = FACE_RANK * reference.sqrt();
        self.face_least_squares(stacked_rows, k, columns, threshold);
        self.step[..columns].iter().all(|value| value.is_finite())
    }

    /// Householder QR of the working normals (signed: `n·z ≤ h` form, so
    /// the multipliers solve G λ = −∇f, λ ≥ 0), updated in place: the
    /// columns before `factored` are still valid (a Householder QR of a
    /// column prefix does not depend on later columns), so appending a row
    /// costs O(columns · k) and releasing row p refactors only the columns
    /// after p. A row whose normal lies in the span of the earlier ones
    /// leaves the working set and is set aside (`Ignored`: its value moves
    /// with the working rows, so it stays as met as it is now).
    /// Returns the working-set size.
    fn factor_working(&mut self, columns: usize) -> usize {
        let n = self.n;
        let mut position = self.factored.min(self.working.len());
        while position < self.working.len() {
            let i = self.working[position];
            let sign = if self.state[i] == RowState::Active(Bound::Upper) {
                1.0
            } else {
                -1.0
            };
            let (done, rest) = self.w_factor.split_at_mut(position * columns);
            let column = &mut rest[..columns];
            for (value, normal) in column.iter_mut().zip(&self.normals[i * n..i * n + columns]) {
                *value = sign * normal;
            }
            for step in 0..position {
                let tail = &done[step * columns + step + 1..(step + 1) * columns];
                dense::apply_reflector(tail, self.w_tau[step], &mut column[step..]);
            }
            let remaining = if position < columns {
                dense::dot(&column[position..], &column[position..]).sqrt()
            } else {
                0.0
            };
            if remaining.is_nan() || remaining <= DEPENDENCE * self.normal_norms[i] {
                self.state[i] = RowState::Ignored;
                self.working.remove(position);
                continue;
            }
            self.w_tau[position] = dense::make_reflector(&mut column[position..]);
            position += 1;
        }
        self.factored = self.working.len();
        self.factored
    }

    /// Minimum-norm solution q of `B₂ q ≈ residual`, B₂ = columns k.. of
    /// `stacked` (`rows` rows); writes `step = Q [0; q]`.
    fn face_least_squares(&mut self, rows: usize, k: usize, columns: usize, threshold: f64) {
        let width = columns - k;
        self.step[..columns].fill(0.0);
        if width == 0 || rows == 0 {
            return;
        }
        // T = B₂ᵀ (width × rows), leading dimension width.
        for row in 0..rows {
            for column in 0..width {
                self.t_factor[column + row * width] = self.stacked[row + (k + column) * rows];
            }
        }
        let rank = dense::householder_qr(
            &mut self.t_factor,
            width,
            width,
            rows,
            true,
            threshold,
            &mut self.t_permutation,
            &mut self.t_tau,
        );
        for position in 0..rows {
            self.permuted[position] = self.residual[self.t_permutation[position]];
        }
        let solution = &mut self.step[k..columns];
        if rank == rows {
            solution[..rank].copy_from_slice(&self.permuted[..rank]);
            dense::solve_upper_transposed(&self.t_factor, width, rank, &mut solution[..rank]);
        } else if rank > 0 {
            for column in 0..rank {
                for row in 0..rows {
                    self.s_factor[row + column * rows] = if row >= column {
                        self.t_factor[column + row * width]
                    } else {
                        0.0
                    };
                }
            }
            dense::householder_qr(
                &mut self.s_factor,
                rows,
                rows,
                rank,
                false,
                0.0,
                &mut self.s_permutation,
                &mut self.s_tau,
            );
            let work = &mut self.permuted[..rows];
            for step in 0..rank {
                let tail = &self.s_factor[step * rows + step + 1..step * rows + rows];
                dense::apply_reflector(tail, self.s_tau[step], &mut work[step..]);
            }
            dense::solve_upper(&self.s_factor, rows, rank, work);
            solution[..rank].copy_from_slice(&work[..rank]);
        }
        for step in (0..rank).rev() {
            let tail = &self.t_factor[step * width + step + 1..step * width + width];
            dense::apply_reflector(tail, self.t_tau[step], &mut solution[step..]);
        }
        // p = Q [0; q]
        let p = &mut self.step[..columns];
        for step in (0..k).rev() {
            let tail = &self.w_factor[step * columns + step + 1..(step + 1) * columns];
            dense::apply_reflector(tail, self.w_tau[step], &mut p[step..]);
        }
    }

    /// Multipliers at the current face optimum. Returns the working
    /// position (hard rows: `0..k`, soft rows: `k + index`) of the most
    /// negative one below tolerance, or None at the optimum.
    fn worst_multiplier(&mut self, columns: usize, k: usize) -> Option<usize> {
        let n = self.n;
        let m = self.objective_rows;
        // Gradient of the objective: Mᵀ(M z − t) + Σ_soft g (c·x − bound).
        for row in 0..m {
            let mut product = -self.target[row];
            for column in 0..columns {
                product += self.objective[row + column * m] * self.z[column];
            }
            self.scratch[row] = product;
        }
        let gradient = &mut self.gradient[..columns];
        for (column, entry) in gradient.iter_mut().enumerate() {
            *entry = dense::dot(&self.objective[column * m..(column + 1) * m], &self.scratch[..m]);
        }
        let mut worst = None;
        let mut worst_value = 0.0;
        let mut scale: f64 = 0.0;
        for (offset, &i) in self.soft.iter().enumerate() {
            let row = self.rows[i];
            let value = self.values[i];
            // The soft row's gradient term (c·x − bound) g, and its
            // multiplier: the excess over the bound, ≥ 0 while violated.
            let (signed, excess) = if self.state[i] == RowState::Active(Bound::Upper) {
                (value - row.upper, value - row.upper)
            } else {
                (value - row.lower, row.lower - value)
            };
            for (entry, normal) in gradient
                .iter_mut()
                .zip(&self.normals[i * n..i * n + columns])
            {
                *entry += signed * normal;
            }
            let scaled = excess * self.normal_norms[i];
            scale = scale.max(scaled.abs());
            if scaled < worst_value {
                worst_value = scaled;
                worst = Some(k + offset);
            }
        }
        scale = scale.max(dense::dot(gradient, gradient).sqrt());
        // Hard multipliers: λ = R⁻¹ Q₁ᵀ (−g).
        let work = &mut self.lambda[..columns];
        for (value, entry) in work.iter_mut().zip(gradient.iter()) {
            *value = -entry;
        }
        for step in 0..k {
            let tail = &self.w_factor[step * columns + step + 1..(step + 1) * columns];
            dense::apply_reflector(tail, self.w_tau[step], &mut work[step..]);
        }
        dense::solve_upper(&self.w_factor, columns, k, &mut work[..k]);
        for (value, &i) in work[..k].iter().zip(&self.working) {
            scale = scale.max((value * self.normal_norms[i]).abs());
        }
        let tolerance = MULTIPLIER * scale;
        for (position, (value, &i)) in work[..k].iter().zip(&self.working).enumerate() {
            let scaled = value * self.normal_norms[i];
            if scaled < worst_value {
                worst_value = scaled;
                worst = Some(position);
            }
        }
        if worst_value < -tolerance {
            worst
        } else {
            None
        }
    }

    /// Releases working position `position` (see
    /// [`worst_multiplier`](Self::worst_multiplier)).
    fn release(&mut self, position: usize, k: usize) {
        self.restore_ignored();
        if position < k {
            let i = self.working.remove(position);
            self.state[i] = RowState::Free;
            self.factored = self.factored.min(position);
            return;
        }
        let i = self.soft.remove(position - k);
        let row = self.rows[i];
        let value = self.values[i];
        // A soft row leaving one bound may sit beyond the other one: its
        // slack then switches sides (a feasible descent step in (z, w)).
        if value > row.upper {
            self.state[i] = RowState::Active(Bound::Upper);
            self.soft.push(i);
        } else if value < row.lower {
            self.state[i] = RowState::Active(Bound::Lower);
            self.soft.push(i);
        } else {
            self.state[i] = RowState::Free;
        }
    }
}

/// Rotates columns `a` and `b` of the column-major `matrix` (leading
/// dimension `stride`, `stride` rows): `(a, b) ← (c·a + s·b, −s·a + c·b)`.
fn rotate_columns(matrix: &mut [f64], stride: usize, a: usize, b: usize, cosine: f64, sine: f64) {
    debug_assert!(a < b);
    let (head, tail) = matrix.split_at_mut(b * stride);
    let first = &mut head[a * stride..(a + 1) * stride];
    let second = &mut tail[..stride];
    for (x, y) in first.iter_mut().zip(second.iter_mut()) {
        let (u, v) = (*x, *y);
        *x = cosine * u + sine * v;
        *y = -sine * u + cosine * v;
    }
}

/// `x += Σ_c coordinates[c] · basis[:, first + c]` for an n-row
/// column-major basis.
fn add_columns(x: &mut [f64], basis: &[f64], n: usize, first: usize, coordinates: &[f64]) {
    for (offset, &coordinate) in coordinates.iter().enumerate() {
        if coordinate == 0.0 {
            continue;
        }
        let start = (first + offset) * n;
        for (value, entry) in x.iter_mut().zip(&basis[start..start + n]) {
            *value += coordinate * entry;
        }
    }
}
