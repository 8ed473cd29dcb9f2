//! Thin wrappers of the `dense` kernels (which stay crate-private), with
//! their buffers held by the caller in a `QrBuffers`.

use super::dense;

/// Caller-owned buffers of one factorisation, sized for a
/// `rows × columns` matrix.
pub struct QrBuffers {
    pub permutation: Vec<usize>,
    tau: Vec<f64>,
    ends: Vec<usize>,
    norms: Vec<f64>,
    /// Q₂ of [`null_space_of_reflectors`], row-major, `rows × (rows − rank)`.
    pub null_space: Vec<f64>,
    scratch: Vec<f64>,
}

impl QrBuffers {
    pub fn new(rows: usize, columns: usize) -> Self {
        let wide = rows.max(columns);
        Self {
            permutation: vec![0; columns],
            tau: vec![0.0; wide],
            ends: vec![0; wide],
            norms: vec![0.0; 2 * columns],
            null_space: vec![0.0; rows * rows],
            scratch: vec![0.0; wide],
        }
    }
}

/// The cascade's grouped column-pivoted QR; returns the rank.
pub fn pivoted_qr(
    data: &mut [f64],
    stride: usize,
    rows: usize,
    columns: usize,
    threshold: f64,
    buffers: &mut QrBuffers,
) -> usize {
    let QrBuffers { permutation, tau, ends, norms, .. } = buffers;
    dense::pivoted_qr(data, stride, rows, columns, threshold, permutation, tau, ends, norms)
}

/// Q₂ of the reflectors left by [`pivoted_qr`] into `buffers.null_space`.
pub fn null_space_of_reflectors(factor: &[f64], stride: usize, rank: usize, width: usize, buffers: &mut QrBuffers) {
    let QrBuffers { tau, ends, null_space, scratch, .. } = buffers;
    dense::null_space_of_reflectors(factor, stride, tau, ends, rank, width, null_space, scratch);
}

/// The plain Householder QR, with or without (ungrouped) column pivoting.
pub fn householder_qr(
    data: &mut [f64],
    stride: usize,
    rows: usize,
    columns: usize,
    pivoting: bool,
    threshold: f64,
    buffers: &mut QrBuffers,
) -> usize {
    let QrBuffers { permutation, tau, .. } = buffers;
    dense::householder_qr(data, stride, rows, columns, pivoting, threshold, permutation, tau)
}
