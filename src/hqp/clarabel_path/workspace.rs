//! Assembly of one small convex QP and its solution with Clarabel.
//!
//! The cascade writes a problem in the variables v = (z, w) — `z` the
//! coordinates in the current null-space basis, `w` the slacks of the level's
//! own inequality rows — as
//!
//! ```text
//! minimise ½ zᵀ H z + gᵀ z + ½ ‖w‖²   subject to   G z + S w ≤ h
//! ```
//!
//! with dense H (upper triangle used), dense rows G and at most one slack per
//! row (coefficient ±1). Clarabel's form is `A v + s = b, s ≥ 0`, so every
//! row goes into one nonnegative cone. Buffers are sized once; only
//! Clarabel's own solver construction allocates.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// Outcome of one Clarabel solve.
#[derive(Clone, Copy, Debug)]
pub(crate) struct QpOutcome {
    pub(crate) status: SolverStatus,
    pub(crate) iterations: u32,
}

/// Preallocated QP data for at most `max_coordinates` z-variables,
/// `max_slacks` w-variables and `max_rows` inequality rows.
pub(crate) struct QpWorkspace {
    max_coordinates: usize,
    max_slacks: usize,
    max_rows: usize,
    coordinates: usize,
    slacks: usize,
    rows: usize,
    /// H, column-major `max_coordinates × max_coordinates`, leading dimension
    /// `coordinates` of the current problem.
    pub(crate) hessian: Vec<f64>,
    /// g followed by the (zero) linear term of the slacks.
    pub(crate) linear: Vec<f64>,
    /// G, row-major with row stride `max_coordinates`.
    row_coefficients: Vec<f64>,
    row_bounds: Vec<f64>,
    /// (slack index, coefficient) per row; rows without a slack hold `None`.
    row_slacks: Vec<Option<(usize, f64)>>,
    hessian_csc: CscMatrix<f64>,
    constraint_csc: CscMatrix<f64>,
    /// Optimal v = (z, w) of the last successful solve.
    pub(crate) solution: Vec<f64>,
    settings: DefaultSettings<f64>,
}

impl QpWorkspace {
    pub(crate) fn new(
        max_coordinates: usize,
        max_slacks: usize,
        max_rows: usize,
        settings: DefaultSettings<f64>,
    ) -> Self {
        let variables = max_coordinates + max_slacks;
        // Bounds on the row count: rows without a slack plus two per slack.
        let rows = max_rows.max(1);
        let hessian_entries = max_coordinates * (max_coordinates + 1) / 2 + max_slacks;
        let constraint_entries = rows * max_coordinates + 2 * max_slacks;
        Self {
            max_coordinates,
            max_slacks,
            max_rows: rows,
            coordinates: 0,
            slacks: 0,
            rows: 0,
            hessian: vec![0.0; max_coordinates * max_coordinates],
            linear: vec![0.0; variables],
            row_coefficients: vec![0.0; rows * max_coordinates],
            row_bounds: vec![0.0; rows],
            row_slacks: vec![None; rows],
            hessian_csc: empty_csc(variables, hessian_entries),
            constraint_csc: empty_csc(variables, constraint_entries),
            solution: vec![0.0; variables],
            settings,
        }
    }

    /// Starts a new problem with `coordinates` z-variables and `slacks`
    /// w-variables; H and g are zeroed. Returns false if it does not fit.
    pub(crate) fn begin(&mut self, coordinates: usize, slacks: usize) -> bool {
        if coordinates > self.max_coordinates || slacks > self.max_slacks {
            return false;
        }
        self.coordinates = coordinates;
        self.slacks = slacks;
        self.rows = 0;
        self.hessian[..coordinates * coordinates].fill(0.0);
        self.linear[..coordinates + slacks].fill(0.0);
        true
    }

    /// Mutable access to H(row, column) of the current problem.
    #[inline]
    pub(crate) fn hessian_entry(&mut self, row: usize, column: usize) -> &mut f64 {
        &mut self.hessian[row + column * self.coordinates]
    }

    /// Appends the row `coefficients · z + slack ≤ bound`; `coefficients`
    /// has one entry per z-variable. Returns false if the buffer is full
    /// (the caller sized it, so this only guards against logic errors).
    pub(crate) fn push_row(
        &mut self,
        coefficients: &[f64],
        slack: Option<(usize, f64)>,
        bound: f64,
    ) -> bool {
        if self.rows >= self.max_rows || coefficients.len() != self.coordinates {
            return false;
        }
        let start = self.rows * self.max_coordinates;
        self.row_coefficients[start..start + self.coordinates].copy_from_slice(coefficients);
        self.row_bounds[self.rows] = bound;
        self.row_slacks[self.rows] = slack;
        self.rows += 1;
        true
    }

    fn assemble(&mut self) {
        let coordinates = self.coordinates;
        let variables = coordinates + self.slacks;

        let hessian = &mut self.hessian_csc;
        hessian.m = variables;
        hessian.n = variables;
        hessian.colptr.clear();
        hessian.rowval.clear();
        hessian.nzval.clear();
        hessian.colptr.push(0);
        for column in 0..coordinates {
            for row in 0..=column {
                let value = self.hessian[row + column * coordinates];
                if value != 0.0 {
                    hessian.rowval.push(row);
                    hessian.nzval.push(value);
                }
            }
            hessian.colptr.push(hessian.nzval.len());
        }
        for slack in 0..self.slacks {
            hessian.rowval.push(coordinates + slack);
            hessian.nzval.push(1.0);
            hessian.colptr.push(hessian.nzval.len());
        }

        let constraints = &mut self.constraint_csc;
        constraints.m = self.rows;
        constraints.n = variables;
        constraints.colptr.clear();
        constraints.rowval.clear();
        constraints.nzval.clear();
        constraints.colptr.push(0);
        for column in 0..coordinates {
            for row in 0..self.rows {
                let value = self.row_coefficients[row * self.max_coordinates + column];
                if value != 0.0 {
                    constraints.rowval.push(row);
                    constraints.nzval.push(value);
                }
            }
            constraints.colptr.push(constraints.nzval.len());
        }
        for slack in 0..self.slacks {
            // Each slack appears in at most two rows; a scan of the row
            // list is cheaper than keeping a second index.
            for row in 0..self.rows {
                if let Some((index, coefficient)) = self.row_slacks[row] {
                    if index == slack {
                        constraints.rowval.push(row);
                        constraints.nzval.push(coefficient);
                    }
                }
            }
            constraints.colptr.push(constraints.nzval.len());
        }
    }

    /// Solves the current problem. On success (`Solved`/`AlmostSolved`) the
    /// optimal v is in `solution[..coordinates + slacks]`.
    pub(crate) fn solve(&mut self) -> QpOutcome {
        if self.rows == 0 {
            // Clarabel wants at least one cone row; 0 ≤ 1 changes nothing.
            self.row_coefficients[..self.coordinates].fill(0.0);
            self.row_bounds[0] = 1.0;
            self.row_slacks[0] = None;
            self.rows = 1;
        }
        self.assemble();
        let variables = self.coordinates + self.slacks;
        let cones = [SupportedConeT::NonnegativeConeT(self.rows)];
        let hessian = &self.hessian_csc;
        let constraints = &self.constraint_csc;
        let linear = &self.linear[..variables];
        let bounds = &self.row_bounds[..self.rows];
        let settings = self.settings.clone();
        let output = &mut self.solution[..variables];
        // Clarabel reports bad input through its Result, but a panic deep in
        // a factorisation must not take the controller down either.
        let run =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                match DefaultSolver::new(hessian, linear, constraints, bounds, &cones, settings) {
                    Ok(mut solver) => {
                        solver.solve();
                        let solution = &solver.solution;
                        let mut status = solution.status;
                        let usable = solution.x.len() == output.len()
                            && solution.x.iter().all(|value| value.is_finite());
                        if usable {
                            output.copy_from_slice(&solution.x);
                        } else if matches!(
                            status,
                            SolverStatus::Solved | SolverStatus::AlmostSolved
                        ) {
                            status = SolverStatus::NumericalError;
                        }
                        Some(QpOutcome {
                            status,
                            iterations: solution.iterations,
                        })
                    }
                    Err(_) => None,
                }
            }));
        match run {
            Ok(Some(outcome)) => outcome,
            _ => QpOutcome {
                status: SolverStatus::NumericalError,
                iterations: 0,
            },
        }
    }
}

/// An empty 0 × 0 CSC matrix whose vectors can hold a matrix of `columns`
/// columns and `entries` nonzeros without reallocating.
fn empty_csc(columns: usize, entries: usize) -> CscMatrix<f64> {
    let mut column_pointers = Vec::with_capacity(columns + 1);
    column_pointers.push(0);
    CscMatrix::new(
        0,
        0,
        column_pointers,
        Vec::with_capacity(entries),
        Vec::with_capacity(entries),
    )
}
