//! The first level's trailing columns, split before its QR into what its
//! rows see and what none of them does.
//!
//! Columns `start..n` of x that no lower level's equality row reaches and
//! only a few rows of the first level do (for the robot: the contact
//! forces, which only the floating-base dynamics and the zero-force rows of
//! a lifted sole reach) carry a null space of the first level that is known
//! before its QR: with `A_D` those rows' trailing block and
//! `A_Dᵀ = [U₁ U₂] [R; 0]` its QR, every x with x[..start] = 0 and
//! x[start..] in the span of U₂ meets the first level's rows. So the
//! cascade starts from Z = blockdiag(I, [U₁ U₂]) instead of I: the first
//! level's projected rows end at `start + reached` (r = `reached` the rank
//! of A_D), its reflectors leave the last `n − start − r` columns of Z
//! alone, and so does every lower level whose rows end before `start`:
//! those columns stay exactly zero in the rows such a level reaches, and
//! its QR and basis rotation skip them. The null space of the first level
//! is `Z [Q₂ 0; 0 I]`, Q₂ the null-space block of its reflectors over the
//! first `start + r` coordinates.

use super::pivoted_qr::PivotedQr;
use super::subspace::{Split, Subspace};
use crate::hqp::{dense, Level};

/// The QR of the first level's trailing block and the rotation U it gives.
pub(crate) struct TrailingSplit {
    n: usize,
    /// The rows of the first level that reach the trailing block.
    reaching: Vec<usize>,
    /// `A_Dᵀ` (one column per reaching row, leading dimension n), then its
    /// pivoted QR.
    qr: PivotedQr,
    /// U = [U₁ U₂], `(n − start) × (n − start)` row-major.
    rotation: Vec<f64>,
}

impl TrailingSplit {
    /// Buffers for x ∈ Rⁿ and a first level of up to `max_rows` equality
    /// rows.
    pub(crate) fn new(n: usize, max_rows: usize) -> Self {
        Self {
            n,
            reaching: Vec::with_capacity(max_rows),
            qr: PivotedQr::new(n, max_rows, n.max(max_rows)),
            rotation: vec![0.0; n * n],
        }
    }

    /// After a reset (Z = I): starts Z as blockdiag(I, U) when the first
    /// level's trailing block is a proper part of x and has a null space
    /// at least as wide as the rank that fixes it (forming U costs r
    /// reflectors over the block); else leaves Z = I. `rank_tolerance` is
    /// relative to the largest row norm of A_D.
    pub(crate) fn prepare(&mut self, levels: &[Level], rank_tolerance: f64, subspace: &mut Subspace) {
        let n = self.n;
        let Some(first) = levels.first() else { return };
        let start = levels[1..]
            .iter()
            .map(|level| columns_reached(level.equality_matrix.as_slice(), level.equality_rows(), n))
            .max()
            .unwrap_or(0);
        let width = n - start;
        let rows = first.equality_rows();
        // With start = 0 the split would be the first level's own QR.
        if start == 0 || width == 0 || rows == 0 {
            return;
        }
        let matrix = first.equality_matrix.as_slice();
        let largest = self.copy_trailing_block(matrix, rows, start);
        let reached = self.qr.factorize(width, self.reaching.len(), rank_tolerance * largest);
        if width - reached < reached.max(1) {
            return;
        }
        let rotation = &mut self.rotation[..width * width];
        rotation.fill(0.0);
        for i in 0..width {
            rotation[i * width + i] = 1.0;
        }
        let (reflectors, scratch) = self.qr.rotation_and_scratch(reached);
        dense::apply_reflectors_left(
            reflectors.factor,
            reflectors.stride,
            reflectors.tau,
            reflectors.ends,
            reached,
            rotation,
            width,
            scratch,
        );
        subspace.start_split(Split { start, reached }, rotation);
    }

    /// `A_Dᵀ` into the QR's columns, D the first level's rows with a
    /// nonzero in columns `start..n`; returns the largest row norm of A_D.
    fn copy_trailing_block(&mut self, matrix: &[f64], rows: usize, start: usize) -> f64 {
        let n = self.n;
        let norms = &mut self.qr.scratch[..rows];
        norms.fill(0.0);
        for column in matrix.chunks_exact(rows).take(n).skip(start) {
            for (norm, value) in norms.iter_mut().zip(column) {
                *norm += value * value;
            }
        }
        self.reaching.clear();
        self.reaching.extend((0..rows).filter(|&row| norms[row] > 0.0));
        let largest = self.reaching.iter().map(|&row| norms[row]).fold(0.0, f64::max);
        for (j, &row) in self.reaching.iter().enumerate() {
            let column = &mut self.qr.factor[j * n..j * n + n - start];
            for (k, value) in column.iter_mut().enumerate() {
                *value = matrix[row + (start + k) * rows];
            }
        }
        largest.sqrt()
    }
}

/// One past the last column of the column-major `rows × n` matrix with a
/// nonzero entry (0 for a zero matrix).
fn columns_reached(matrix: &[f64], rows: usize, n: usize) -> usize {
    if rows == 0 {
        return 0;
    }
    (0..n)
        .rev()
        .find(|&column| matrix[column * rows..(column + 1) * rows].iter().any(|&v| v != 0.0))
        .map_or(0, |last| last + 1)
}

/// `(A Z)ᵀ` of the listed rows of the first level while Z is
/// blockdiag(I, U) (see the module docs): one column of length n per
/// listed row, leading dimension n, in `out`. The entries past
/// `start + reached` are exactly zero.
pub(crate) fn project_rows(
    matrix: &[f64],
    rows: usize,
    listed: &[usize],
    subspace: &Subspace,
    split: Split,
    out: &mut [f64],
) {
    let n = subspace.n;
    let Split { start, reached } = split;
    for (j, &row) in listed.iter().enumerate() {
        let column = &mut out[j * n..(j + 1) * n];
        for (k, value) in column[..start].iter_mut().enumerate() {
            *value = matrix[row + k * rows];
        }
        column[start..].fill(0.0);
        let seen = &mut column[start..start + reached];
        for k in start..n {
            let value = matrix[row + k * rows];
            if value != 0.0 {
                dense::axpy(value, &subspace.basis.row(k)[start..start + reached], seen);
            }
        }
    }
}
