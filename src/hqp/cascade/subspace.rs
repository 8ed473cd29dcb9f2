//! The affine set `x₀ + Z z` the solved levels leave: a point x₀ at their
//! optimum and an orthonormal basis Z of the freedom left.

use nalgebra::DVector;

use crate::hqp::basis::Basis;

/// x₀ and Z (see [`Basis`] for its storage).
pub(crate) struct Subspace {
    pub(crate) n: usize,
    /// x₀, length n.
    pub(crate) point: DVector<f64>,
    pub(crate) basis: Basis,
    pub(crate) freedom: usize,
    /// Z is still the identity (lets the first level skip `A Z`).
    pub(crate) basis_is_identity: bool,
    /// The QPs of the current level work in Z times the level's
    /// reflectors (see [`Problem::basis`](super::Problem::basis)).
    pub(crate) rotation_pending: bool,
}

impl Subspace {
    /// The whole of Rⁿ around x₀ = 0.
    pub(crate) fn new(n: usize) -> Self {
        Self {
            n,
            point: DVector::zeros(n),
            basis: Basis::new(n),
            freedom: n,
            basis_is_identity: true,
            rotation_pending: false,
        }
    }

    /// Back to the whole of Rⁿ around x₀ = 0, without allocating.
    pub(crate) fn reset(&mut self) {
        self.point.fill(0.0);
        self.basis.reset();
        self.basis_is_identity = true;
        self.rotation_pending = false;
        self.freedom = self.n;
    }

    /// Z without its leading `rank` columns: after a level's least squares
    /// rotated the basis, those span the row space of `A Z` and the rest
    /// its null space, the freedom the lower levels keep.
    pub(crate) fn keep_null_space(&mut self, rank: usize) {
        self.basis.keep_null_space(rank);
        self.freedom -= rank;
    }

    /// Z Q₂ (the null-space columns of the rotation, see
    /// [`Basis::multiply_null_space`]) in place of Z.
    pub(crate) fn multiply_null_space(&mut self, q2: &[f64], rank: usize) {
        self.basis.multiply_null_space(q2, rank, self.basis_is_identity);
        self.freedom -= rank;
    }
}
