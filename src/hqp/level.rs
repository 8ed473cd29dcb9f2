//! One priority level of the hierarchy: its equality and inequality rows.

use nalgebra::{DMatrix, DVector};

/// One priority level: equality rows `A x = b` and inequality rows
/// `l ≤ C x ≤ u`, all over the same x ∈ Rⁿ.
///
/// Units are those of the caller's task rows; the solver is unit-agnostic
/// but all rows of one level are weighted equally in its least-squares
/// objective, so scale rows to comparable units within a level.
///
/// Row counts are fixed for the life of a [`HierarchicalQp`](super::HierarchicalQp). To switch a
/// row off, zero its equality row and target, or set an inequality row's
/// bounds to `−∞` and `+∞` ([`Level::clear`] does this for all rows).
#[derive(Clone, Debug)]
pub struct Level {
    /// Human-readable name used in error messages.
    pub name: String,
    /// A, shape `equality_rows × n`.
    pub equality_matrix: DMatrix<f64>,
    /// b, length `equality_rows`.
    pub equality_target: DVector<f64>,
    /// C, shape `inequality_rows × n`.
    pub inequality_matrix: DMatrix<f64>,
    /// l, length `inequality_rows`; `−∞` means no lower bound.
    pub inequality_lower: DVector<f64>,
    /// u, length `inequality_rows`; `+∞` means no upper bound.
    pub inequality_upper: DVector<f64>,
}

impl Level {
    /// A level over x ∈ Rⁿ with `equality_rows` zero equality rows (target
    /// 0) and `inequality_rows` zero inequality rows with bounds `(−∞, +∞)`:
    /// every row starts inactive.
    pub fn new(
        name: impl Into<String>,
        n: usize,
        equality_rows: usize,
        inequality_rows: usize,
    ) -> Self {
        Self {
            name: name.into(),
            equality_matrix: DMatrix::zeros(equality_rows, n),
            equality_target: DVector::zeros(equality_rows),
            inequality_matrix: DMatrix::zeros(inequality_rows, n),
            inequality_lower: DVector::from_element(inequality_rows, f64::NEG_INFINITY),
            inequality_upper: DVector::from_element(inequality_rows, f64::INFINITY),
        }
    }

    /// Deactivates every row in place (zero rows and targets, bounds
    /// `(−∞, +∞)`) without allocating.
    pub fn clear(&mut self) {
        // Through the slices: one contiguous fill each (a memset for the
        // matrices) instead of an element iterator.
        self.equality_matrix.as_mut_slice().fill(0.0);
        self.equality_target.as_mut_slice().fill(0.0);
        self.inequality_matrix.as_mut_slice().fill(0.0);
        self.inequality_lower.as_mut_slice().fill(f64::NEG_INFINITY);
        self.inequality_upper.as_mut_slice().fill(f64::INFINITY);
    }

    /// Number of equality rows (rows of A).
    pub fn equality_rows(&self) -> usize {
        self.equality_matrix.nrows()
    }

    /// Number of inequality rows (rows of C).
    pub fn inequality_rows(&self) -> usize {
        self.inequality_matrix.nrows()
    }
}
