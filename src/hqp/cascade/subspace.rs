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
    /// Z is still the first level's blockdiag(I, U) (see
    /// [`split`](super::split)).
    pub(crate) split: Option<Split>,
}

/// Where the first level's trailing block starts and the rank its rows
/// have there (see [`split`](super::split)): columns
/// `start + reached..n` of Z are orthogonal to every row of that level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Split {
    pub(crate) start: usize,
    pub(crate) reached: usize,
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
            split: None,
        }
    }

    /// Back to the whole of Rⁿ around x₀ = 0, without allocating.
    pub(crate) fn reset(&mut self) {
        self.point.fill(0.0);
        self.basis.reset();
        self.basis_is_identity = true;
        self.rotation_pending = false;
        self.split = None;
        self.freedom = self.n;
    }

    /// Z = blockdiag(I, U) in place of I, U the `(n − start)²` row-major
    /// `rotation`.
    pub(crate) fn start_split(&mut self, split: Split, rotation: &[f64]) {
        debug_assert!(self.basis_is_identity);
        self.basis.write_trailing_block(split.start, rotation);
        self.basis_is_identity = false;
        self.split = Some(split);
    }

    /// Z without its leading `rank` columns: after a level's least squares
    /// rotated the basis, those span the row space of `A Z` and the rest
    /// its null space, the freedom the lower levels keep.
    pub(crate) fn keep_null_space(&mut self, rank: usize) {
        self.basis.keep_null_space(rank);
        self.freedom -= rank;
        self.split = None;
    }

    /// Z Q₂ (the null-space columns of the rotation, see
    /// [`Basis::multiply_null_space`]) in place of Z.
    pub(crate) fn multiply_null_space(&mut self, q2: &[f64], rank: usize) {
        self.basis.multiply_null_space(q2, rank, self.basis_is_identity);
        self.freedom -= rank;
        self.split = None;
    }

    /// `Z [Q₂ 0; 0 I]` in place of Z = blockdiag(I, U): the first level's
    /// null space, from `q2`, the `(start + reached) × (start + reached −
    /// rank)` row-major null-space block of its reflectors.
    pub(crate) fn multiply_split_null_space(&mut self, q2: &[f64], rank: usize) {
        let split = self.split.take().expect("Z is the first level's split basis");
        self.basis.multiply_split_null_space(q2, rank, split.start, split.reached);
        self.freedom -= rank;
    }
}
