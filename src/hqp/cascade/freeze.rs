//! Held rows that bind at a level's QP optimum, made equalities of the
//! basis: Z shrinks to the null space of the level's rows and of the
//! binding rows' normals in one update.
//!
//! The binding normals come in the level's rotated frame (Z Q, Q the
//! level's reflectors), past its `rank` objective columns, so the new basis
//! is `Z Q [0; Q_b₂]` with Q_b₂ the null-space block of the binding
//! normals' own QR. When few columns are left, forming that block (a
//! `freedom × kept` matrix) and taking one product with Z costs far less
//! than rotating every row of Z by both sets of reflectors.

use super::active_set_qps::BindingRows;
use super::least_squares::LeastSquares;
use super::pivoted_qr::PivotedQr;
use super::subspace::Subspace;
use crate::hqp::basis::Rotation;
use crate::hqp::dense;

/// The QR of the binding normals and the blocks of the combined update.
pub(crate) struct Freeze {
    n: usize,
    /// The binding normals (one column each) and then their pivoted QR;
    /// its null-space block is Q_b₂.
    qr: PivotedQr,
    /// `Q [0; Q_b₂]`, row-major, up to n × n.
    block: Vec<f64>,
}

impl Freeze {
    /// Buffers for x ∈ Rⁿ (at most n binding rows: they are independent
    /// rows of a working set).
    pub(crate) fn new(n: usize) -> Self {
        Self {
            n,
            qr: PivotedQr::new(n, n, n),
            block: vec![0.0; n * n],
        }
    }

    /// After a level whose least squares `level` left its reflectors
    /// unapplied (Z still the basis its QPs started from; none for a level
    /// without equality rows): Z replaced by the null space of the level's
    /// rows and of the binding rows' normals (below `threshold` they are
    /// left out: Z already fixes them). Returns the number of binding
    /// normals that took a column; when that is 0, Z is left as it was,
    /// the level's own update still to do.
    pub(crate) fn shrink(
        &mut self,
        level: &mut LeastSquares,
        binding: &BindingRows,
        subspace: &mut Subspace,
        threshold: f64,
    ) -> usize {
        let rank = self.factor_binding(binding, threshold);
        if rank == 0 {
            return 0;
        }
        let level_reflectors = level.rotation();
        let width = binding.width;
        let kept = width - rank;
        let reach = level_reflectors.reach() + self.qr.rotation(rank).reach();
        let product = if subspace.basis_is_identity { subspace.n } else { subspace.n * subspace.freedom };
        let combined_cost = kept * reach + product * kept / 2;
        if combined_cost < subspace.n * reach {
            self.combined_block(level_reflectors, rank, width);
            subspace.multiply_null_space(&self.block, level_reflectors.count + rank);
            subspace.basis_is_identity = false;
        } else {
            level.shrink_basis(subspace);
            self.qr.shrink_basis(subspace, rank);
        }
        rank
    }

    /// Pivoted QR of the binding normals (`width` long each); returns its
    /// numerical rank.
    fn factor_binding(&mut self, binding: &BindingRows, threshold: f64) -> usize {
        let n = self.n;
        let width = binding.width;
        let count = binding.rows.len();
        for j in 0..count {
            self.qr.factor[j * n..j * n + width].copy_from_slice(binding.normal(j));
        }
        self.qr.factorize(width, count, threshold)
    }

    /// `Q_level [0; Q_b₂]` into `block` (`(level rank + width) × kept`,
    /// row-major), Q_b₂ the null-space block of the binding normals' QR of
    /// rank `rank`.
    fn combined_block(&mut self, level_reflectors: Rotation<'_>, rank: usize, width: usize) {
        let kept = width - rank;
        let level_rank = level_reflectors.count;
        let qr = &mut self.qr;
        dense::null_space_of_reflectors(
            &qr.factor,
            self.n,
            &qr.tau,
            &qr.ends,
            rank,
            width,
            &mut qr.null_space,
            &mut qr.scratch,
        );
        let height = level_rank + width;
        let block = &mut self.block[..height * kept];
        block[..level_rank * kept].fill(0.0);
        block[level_rank * kept..].copy_from_slice(&qr.null_space[..width * kept]);
        let Rotation { factor, stride, tau, ends, count } = level_reflectors;
        dense::apply_reflectors_left(factor, stride, tau, ends, count, block, kept, &mut qr.scratch);
    }
}
