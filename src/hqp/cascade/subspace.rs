//! The affine set `x₀ + Z z` the solved levels leave: a point x₀ at their
//! optimum and an orthonormal basis Z of the freedom left.

use nalgebra::{DMatrix, DVector};

/// x₀ and Z; Z is kept as the leading `freedom` columns of an n × n
/// orthonormal basis.
pub(crate) struct Subspace {
    pub(crate) n: usize,
    /// x₀, length n.
    pub(crate) point: DVector<f64>,
    /// Column-major n × n; its first `freedom` columns are Z.
    pub(crate) basis: DMatrix<f64>,
    pub(crate) freedom: usize,
    /// Z is still the identity (lets the first level skip `A Z`).
    pub(crate) basis_is_identity: bool,
}

impl Subspace {
    /// The whole of Rⁿ around x₀ = 0.
    pub(crate) fn new(n: usize) -> Self {
        Self {
            n,
            point: DVector::zeros(n),
            basis: DMatrix::identity(n, n),
            freedom: n,
            basis_is_identity: true,
        }
    }

    /// Back to the whole of Rⁿ around x₀ = 0, without allocating.
    pub(crate) fn reset(&mut self) {
        self.point.fill(0.0);
        self.basis.fill_with_identity();
        self.basis_is_identity = true;
        self.freedom = self.n;
    }

    /// Z without its leading `rank` columns: after a level's least squares
    /// rotated the basis, those span the row space of `A Z` and the rest
    /// its null space, the freedom the lower levels keep.
    pub(crate) fn keep_null_space(&mut self, rank: usize) {
        let n = self.n;
        let data = self.basis.as_mut_slice();
        for column in 0..self.freedom - rank {
            data.copy_within((column + rank) * n..(column + rank + 1) * n, column * n);
        }
        self.freedom -= rank;
    }
}
