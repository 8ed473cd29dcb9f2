//! One grouped column-pivoted QR with its buffers: the factor, its
//! reflectors as a [`Rotation`], and the shrink of the basis to their null
//! space. A level's least squares and the freeze of its binding rows each
//! own one.

use super::subspace::Subspace;
use crate::hqp::basis::Rotation;
use crate::hqp::dense;

/// Buffers of a [`dense::pivoted_qr`] of up to `max_columns` columns of
/// length at most n (leading dimension n), and of the null-space block Q₂
/// of its reflectors.
pub(crate) struct PivotedQr {
    n: usize,
    /// The columns, then R and the reflector tails.
    pub(crate) factor: Vec<f64>,
    /// Original index of the column now at position j.
    pub(crate) permutation: Vec<usize>,
    pub(crate) tau: Vec<f64>,
    /// Support of each reflector (see [`dense::pivoted_qr`]).
    pub(crate) ends: Vec<usize>,
    /// Scratch of the column norms.
    norms: Vec<f64>,
    /// Q₂ of the last null-space update, row-major, up to n × n.
    pub(crate) null_space: Vec<f64>,
    /// Scratch of length `wide`, free between calls.
    pub(crate) scratch: Vec<f64>,
}

impl PivotedQr {
    /// Room for `max_columns` columns of length n; `wide` (at least n and
    /// `max_columns`) is the length of the reflector scales and scratch.
    pub(crate) fn new(n: usize, max_columns: usize, wide: usize) -> Self {
        Self {
            n,
            factor: vec![0.0; n * max_columns],
            permutation: vec![0; max_columns],
            tau: vec![0.0; wide],
            ends: vec![0; wide],
            norms: vec![0.0; 2 * max_columns],
            null_space: vec![0.0; n * n],
            scratch: vec![0.0; wide],
        }
    }

    /// Factors the first `columns` columns of `factor` (their first `rows`
    /// entries); returns the numerical rank (column norms `≤ threshold`
    /// end it).
    pub(crate) fn factorize(&mut self, rows: usize, columns: usize, threshold: f64) -> usize {
        dense::pivoted_qr(
            &mut self.factor,
            self.n,
            rows,
            columns,
            threshold,
            &mut self.permutation,
            &mut self.tau,
            &mut self.ends,
            &mut self.norms,
        )
    }

    /// The first `count` reflectors of the last factorisation.
    pub(crate) fn rotation(&self, count: usize) -> Rotation<'_> {
        reflectors(self.n, &self.factor, &self.tau, &self.ends, count)
    }

    /// The first `count` reflectors and the scratch, borrowed together.
    pub(crate) fn rotation_and_scratch(&mut self, count: usize) -> (Rotation<'_>, &mut [f64]) {
        let rotation = reflectors(self.n, &self.factor, &self.tau, &self.ends, count);
        (rotation, &mut self.scratch)
    }

    /// Z replaced by Z times the first `count` reflectors without its
    /// leading `count` columns (see [`shrink_by_reflectors`]).
    pub(crate) fn shrink_basis(&mut self, subspace: &mut Subspace, count: usize) {
        let rotation = reflectors(self.n, &self.factor, &self.tau, &self.ends, count);
        shrink_by_reflectors(subspace, rotation, &mut self.null_space, &mut self.scratch);
    }
}

/// The first `count` reflectors in `factor` (leading dimension n): one
/// place that names the fields, so that callers can borrow the buffers
/// apart.
fn reflectors<'a>(n: usize, factor: &'a [f64], tau: &'a [f64], ends: &'a [usize], count: usize) -> Rotation<'a> {
    Rotation { factor, stride: n, tau, ends, count }
}

/// `Z ← Z H₀ ⋯ H_{count−1}` without its leading `count` columns: the
/// rotation of the rows of Z and the drop of those columns, or the product
/// with the null-space block Q₂ of the reflectors when that costs fewer
/// operations (many reflectors, few columns kept, or Z = I). `null_space`
/// holds up to n × n entries, `scratch` n.
fn shrink_by_reflectors(
    subspace: &mut Subspace,
    reflectors: Rotation<'_>,
    null_space: &mut [f64],
    scratch: &mut [f64],
) {
    let (n, rank, freedom) = (subspace.n, reflectors.count, subspace.freedom);
    if rank == 0 {
        return;
    }
    let kept = freedom - rank;
    let reach = reflectors.reach();
    let rotation_cost = n * reach;
    let product = if subspace.basis_is_identity { n } else { n * freedom };
    let null_space_cost = kept * reach + product * kept / 2;
    let Rotation { factor, stride, tau, ends, .. } = reflectors;
    if null_space_cost < rotation_cost {
        dense::null_space_of_reflectors(factor, stride, tau, ends, rank, freedom, null_space, scratch);
        subspace.multiply_null_space(null_space, rank);
    } else {
        subspace.basis.rotate(factor, stride, tau, ends, rank);
        subspace.keep_null_space(rank);
    }
    subspace.basis_is_identity = false;
}
