//! Allocation-free dense kernels of the cascade and its active-set solvers.
//!
//! Every routine works on caller-owned, column-major slices with an explicit
//! leading dimension (`stride`): element (row, column) lives at
//! `data[row + column * stride]`. Nothing here allocates, so the solver can
//! run these at 1 kHz on buffers sized once at construction.

/// Dot product of two equally long slices.
///
/// Eight independent partial sums (summed pairwise at the end) let the
/// compiler vectorise the loop; a single running sum is one long chain of
/// dependent additions. The result differs from the left-to-right sum only
/// by round-off.
#[inline]
pub(crate) fn dot(left: &[f64], right: &[f64]) -> f64 {
    let length = left.len().min(right.len());
    let (left, right) = (&left[..length], &right[..length]);
    let mut partial = [0.0; 8];
    let left_chunks = left.chunks_exact(8);
    let right_chunks = right.chunks_exact(8);
    let tail: f64 = left_chunks
        .remainder()
        .iter()
        .zip(right_chunks.remainder())
        .map(|(a, b)| a * b)
        .sum();
    for (a, b) in left_chunks.zip(right_chunks) {
        for lane in 0..8 {
            partial[lane] += a[lane] * b[lane];
        }
    }
    let quads = [
        partial[0] + partial[4],
        partial[1] + partial[5],
        partial[2] + partial[6],
        partial[3] + partial[7],
    ];
    (quads[0] + quads[2]) + (quads[1] + quads[3]) + tail
}

/// Turns `vector` (length ≥ 1) into a Householder reflector in place.
///
/// On return `vector[0]` holds β and `vector[1..]` the tail of the reflector
/// v (with an implicit leading 1), such that `(I − τ v vᵀ) x = β e₁` for the
/// original x. Returns τ (0 when the tail is already zero: the reflector is
/// then the identity). Same conventions as LAPACK's `dlarfg`.
pub(crate) fn make_reflector(vector: &mut [f64]) -> f64 {
    let alpha = vector[0];
    let tail_norm = dot(&vector[1..], &vector[1..]).sqrt();
    if tail_norm == 0.0 {
        return 0.0;
    }
    let norm = alpha.hypot(tail_norm);
    let beta = if alpha >= 0.0 { -norm } else { norm };
    let tau = (beta - alpha) / beta;
    let scale = 1.0 / (alpha - beta);
    for value in &mut vector[1..] {
        *value *= scale;
    }
    vector[0] = beta;
    tau
}

/// Applies `(I − τ v vᵀ)` to `target` (same length as the reflector), where
/// `reflector_tail` is v without its implicit leading 1.
#[inline]
pub(crate) fn apply_reflector(reflector_tail: &[f64], tau: f64, target: &mut [f64]) {
    if tau == 0.0 {
        return;
    }
    let projection = target[0] + dot(reflector_tail, &target[1..]);
    let factor = tau * projection;
    target[0] -= factor;
    for (value, v) in target[1..].iter_mut().zip(reflector_tail) {
        *value -= factor * v;
    }
}

/// Householder QR of the `rows × columns` matrix in `data` (column-major,
/// leading dimension `stride ≥ rows`), optionally with column pivoting.
///
/// On return the upper triangle holds R, the strict lower part the reflector
/// tails, `tau[..rank]` the reflector scales and `permutation[j]` the
/// original index of the column now at position j (identity without
/// pivoting). With pivoting the factorisation stops as soon as the largest
/// remaining column norm is `≤ threshold`: that count is the numerical rank,
/// which is returned. Without pivoting all `min(rows, columns)` steps run.
#[allow(clippy::too_many_arguments)]
pub(crate) fn householder_qr(
    data: &mut [f64],
    stride: usize,
    rows: usize,
    columns: usize,
    pivoting: bool,
    threshold: f64,
    permutation: &mut [usize],
    tau: &mut [f64],
) -> usize {
    for (index, slot) in permutation.iter_mut().take(columns).enumerate() {
        *slot = index;
    }
    let steps = rows.min(columns);
    for step in 0..steps {
        if pivoting {
            let mut best_column = step;
            let mut best_norm_squared = -1.0;
            for column in step..columns {
                let start = column * stride;
                let segment = &data[start + step..start + rows];
                let norm_squared = dot(segment, segment);
                if norm_squared > best_norm_squared {
                    best_norm_squared = norm_squared;
                    best_column = column;
                }
            }
            // A NaN norm also stops here: the caller has already rejected
            // non-finite inputs, so this only guards against overflow.
            let best_norm = best_norm_squared.sqrt();
            if best_norm.is_nan() || best_norm <= threshold {
                return step;
            }
            if best_column != step {
                for row in 0..rows {
                    data.swap(row + step * stride, row + best_column * stride);
                }
                permutation.swap(step, best_column);
            }
        }
        let (head, rest) = data.split_at_mut((step + 1) * stride);
        let reflector = &mut head[step * stride + step..step * stride + rows];
        let scale = make_reflector(reflector);
        tau[step] = scale;
        let reflector_tail = &reflector[1..];
        for column in step + 1..columns {
            let start = (column - step - 1) * stride;
            apply_reflector(reflector_tail, scale, &mut rest[start + step..start + rows]);
        }
    }
    steps
}

/// Multiplies the `height × width` block `basis` (column-major, leading
/// dimension `basis_stride`) from the right by `H₀ H₁ ⋯ H_{count−1}`, the
/// reflectors stored by [`householder_qr`] in `factor` (leading dimension
/// `factor_stride`, reflector k acting on columns k..width). `scratch` needs
/// `height` entries.
#[allow(clippy::too_many_arguments)]
pub(crate) fn apply_reflectors_right(
    basis: &mut [f64],
    basis_stride: usize,
    height: usize,
    width: usize,
    factor: &[f64],
    factor_stride: usize,
    tau: &[f64],
    count: usize,
    scratch: &mut [f64],
) {
    let scratch = &mut scratch[..height];
    for step in 0..count {
        let scale = tau[step];
        if scale == 0.0 {
            continue;
        }
        let tail = &factor[step * factor_stride + step + 1..step * factor_stride + width];
        // u = B v, column by column so every access is contiguous.
        scratch.copy_from_slice(&basis[step * basis_stride..step * basis_stride + height]);
        for (offset, v) in tail.iter().enumerate() {
            let start = (step + 1 + offset) * basis_stride;
            for (u, b) in scratch.iter_mut().zip(&basis[start..start + height]) {
                *u += v * b;
            }
        }
        // B ← B − τ u vᵀ
        {
            let start = step * basis_stride;
            for (b, u) in basis[start..start + height].iter_mut().zip(scratch.iter()) {
                *b -= scale * u;
            }
        }
        for (offset, v) in tail.iter().enumerate() {
            let start = (step + 1 + offset) * basis_stride;
            let factor_value = scale * v;
            for (b, u) in basis[start..start + height].iter_mut().zip(scratch.iter()) {
                *b -= factor_value * u;
            }
        }
    }
}

/// Solves `Rᵀ y = rhs` in place for the leading `size × size` block of an
/// upper-triangular R (column-major, leading dimension `stride`), i.e. a
/// forward substitution with the lower-triangular Rᵀ.
pub(crate) fn solve_upper_transposed(factor: &[f64], stride: usize, size: usize, rhs: &mut [f64]) {
    for row in 0..size {
        // Column `row` of R holds row `row` of Rᵀ above the diagonal.
        let column = &factor[row * stride..row * stride + row];
        let sum = dot(column, &rhs[..row]);
        rhs[row] = (rhs[row] - sum) / factor[row * stride + row];
    }
}

/// Solves `R y = rhs` in place for the leading `size × size` block of an
/// upper-triangular R (column-major, leading dimension `stride`).
pub(crate) fn solve_upper(factor: &[f64], stride: usize, size: usize, rhs: &mut [f64]) {
    for row in (0..size).rev() {
        rhs[row] /= factor[row * stride + row];
        let value = rhs[row];
        // Column-oriented elimination keeps the inner loop contiguous.
        let column = &factor[row * stride..row * stride + row];
        for (entry, r) in rhs[..row].iter_mut().zip(column) {
            *entry -= r * value;
        }
    }
}

/// `output = left · right` for column-major blocks: `left` is
/// `rows × inner` (leading dimension `left_stride`), `right` is
/// `inner × columns` (leading dimension `right_stride`), `output` is
/// `rows × columns` (leading dimension `output_stride`).
///
/// Written as column axpys so it vectorises and, unlike a BLAS-style kernel
/// with packing buffers, never allocates.
#[allow(clippy::too_many_arguments)]
pub(crate) fn multiply(
    left: &[f64],
    left_stride: usize,
    right: &[f64],
    right_stride: usize,
    output: &mut [f64],
    output_stride: usize,
    rows: usize,
    inner: usize,
    columns: usize,
) {
    for column in 0..columns {
        let target = &mut output[column * output_stride..column * output_stride + rows];
        target.fill(0.0);
        let factors = &right[column * right_stride..column * right_stride + inner];
        for (index, &factor) in factors.iter().enumerate() {
            if factor == 0.0 {
                continue;
            }
            let source = &left[index * left_stride..index * left_stride + rows];
            for (value, entry) in target.iter_mut().zip(source) {
                *value += factor * entry;
            }
        }
    }
}

/// `x += Σ_c coordinates[c] · basis[:, first + c]` for an n-row
/// column-major basis; zero coordinates are skipped.
pub(crate) fn add_columns(
    x: &mut [f64],
    basis: &[f64],
    n: usize,
    first: usize,
    coordinates: &[f64],
) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pivoted_qr_reveals_rank_and_reproduces_matrix() {
        // 3 × 4 matrix of rank 2: column 2 = column 0 + column 1, column 3 = 0.
        let rows = 3;
        let columns = 4;
        let original = [1.0, 2.0, 3.0, -1.0, 0.5, 2.0, 0.0, 2.5, 5.0, 0.0, 0.0, 0.0];
        let mut data = original;
        let mut permutation = [0usize; 4];
        let mut tau = [0.0; 4];
        let rank = householder_qr(
            &mut data,
            rows,
            rows,
            columns,
            true,
            1e-12,
            &mut permutation,
            &mut tau,
        );
        assert_eq!(rank, 2);
        // Rebuild column j of A Π as Q R e_j by applying the reflectors to R e_j.
        for column in 0..columns {
            let mut vector = [0.0; 3];
            for row in 0..rank.min(column + 1) {
                vector[row] = data[row + column * rows];
            }
            for step in (0..rank).rev() {
                let tail = &data[step * rows + step + 1..step * rows + rows];
                apply_reflector(tail, tau[step], &mut vector[step..]);
            }
            let source = permutation[column];
            for row in 0..rows {
                assert!((vector[row] - original[row + source * rows]).abs() < 1e-12);
            }
        }
    }
}
