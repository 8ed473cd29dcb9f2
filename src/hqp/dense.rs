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
    let tail_squared = dot(&vector[1..], &vector[1..]);
    if tail_squared == 0.0 {
        return 0.0;
    }
    // No `hypot`: its overflow guard costs more than the rest of the
    // reflector at these sizes, and the entries here are nowhere near
    // 1e150 (a squared norm that overflowed would show as a non-finite
    // answer, which every caller checks).
    let norm = (alpha * alpha + tail_squared).sqrt();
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

/// `y += alpha · x` over the common length.
#[inline]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (target, value) in y.iter_mut().zip(x) {
        *target += alpha * value;
    }
}

/// Column-pivoted Householder QR of the `rows × columns` matrix in `data`
/// (column-major, leading dimension `stride`), for matrices whose columns
/// end in runs of zeros.
///
/// `ends[j]` is set to one past the last nonzero entry of column j (then
/// of the column now at position j). Columns are taken in groups of
/// increasing end, largest remaining norm first within a group, so that a
/// reflector never reaches past the end of its own column: the reflectors
/// of short columns leave the trailing coordinates alone (for the hard
/// level, the contact rows' reflectors do not touch the force coordinates).
/// A group is left once its largest remaining norm is `≤ threshold`; the
/// factorisation stops when no group has a larger one, and that count is
/// the numerical rank, which is returned. Remaining norms are downdated
/// after each step and recomputed when cancellation makes them inexact.
///
/// On return the upper triangle holds R, the strict lower part the
/// reflector tails, `tau[..rank]` the reflector scales and
/// `permutation[j]` the original index of the column now at position j.
/// `norms` is scratch of `2 · columns` entries.
#[allow(clippy::too_many_arguments)]
pub(crate) fn pivoted_qr(
    data: &mut [f64],
    stride: usize,
    rows: usize,
    columns: usize,
    threshold: f64,
    permutation: &mut [usize],
    tau: &mut [f64],
    ends: &mut [usize],
    norms: &mut [f64],
) -> usize {
    let (norms, exact) = norms.split_at_mut(columns);
    let threshold_squared = threshold * threshold;
    for column in 0..columns {
        permutation[column] = column;
        let entries = &data[column * stride..column * stride + rows];
        ends[column] = entries.iter().rposition(|&v| v != 0.0).map_or(0, |last| last + 1);
        norms[column] = dot(entries, entries);
        exact[column] = norms[column];
    }
    let mut limit = 0;
    let steps = rows.min(columns);
    for step in 0..steps {
        // The best column of the current group, moving to the next group
        // while this one has nothing above the threshold.
        let best_column = loop {
            let mut best = None;
            let mut best_norm = threshold_squared;
            let mut next_limit = usize::MAX;
            for column in step..columns {
                if ends[column] <= limit {
                    if norms[column] > best_norm {
                        best_norm = norms[column];
                        best = Some(column);
                    }
                } else {
                    next_limit = next_limit.min(ends[column]);
                }
            }
            match best {
                Some(column) => break column,
                None if next_limit != usize::MAX => limit = next_limit,
                None => return step,
            }
        };
        if best_column != step {
            for row in 0..rows {
                data.swap(row + step * stride, row + best_column * stride);
            }
            permutation.swap(step, best_column);
            ends.swap(step, best_column);
            norms.swap(step, best_column);
            exact.swap(step, best_column);
        }
        let end = ends[step];
        let (head, rest) = data.split_at_mut((step + 1) * stride);
        let reflector = &mut head[step * stride + step..step * stride + end];
        let scale = make_reflector(reflector);
        tau[step] = scale;
        let reflector_tail = &reflector[1..];
        for column in step + 1..columns {
            let start = (column - step - 1) * stride;
            let target = &mut rest[start + step..start + end];
            if scale != 0.0 && ends[column] > step {
                apply_reflector(reflector_tail, scale, target);
                ends[column] = ends[column].max(end);
            }
            let removed = target[0];
            let remaining = norms[column] - removed * removed;
            if remaining <= 1e-6 * exact[column] {
                let column_end = ends[column];
                let entries = &rest[start + step + 1..start + column_end.max(step + 1)];
                norms[column] = dot(entries, entries);
                exact[column] = norms[column];
            } else {
                norms[column] = remaining;
            }
        }
    }
    steps
}

/// The `width × (width − rank)` row-major block `Q[:, rank..width]` of
/// `Q = H₀ H₁ ⋯ H_{rank−1}`, the reflectors stored by [`pivoted_qr`] in
/// `factor` (leading dimension `factor_stride`; reflector k acts on
/// coordinates `k..ends[k]`), accumulated backwards from `[0; I]`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn null_space_of_reflectors(
    factor: &[f64],
    factor_stride: usize,
    tau: &[f64],
    ends: &[usize],
    rank: usize,
    width: usize,
    out: &mut [f64],
    scratch: &mut [f64],
) {
    let kept = width - rank;
    let out = &mut out[..width * kept];
    out.fill(0.0);
    for k in 0..kept {
        out[(rank + k) * kept + k] = 1.0;
    }
    apply_reflectors_left(factor, factor_stride, tau, ends, rank, out, kept, scratch);
}

/// `M ← H₀ H₁ ⋯ H_{count−1} M` for the row-major block `M` of `columns`
/// columns (`block`, as many rows as the reflectors reach), the reflectors
/// stored by [`pivoted_qr`] in `factor` (leading dimension
/// `factor_stride`; reflector k acts on rows `k..ends[k]`). Rows of M that
/// are zero where a reflector reaches are skipped. `scratch` needs
/// `columns` entries.
#[allow(clippy::too_many_arguments)]
pub(crate) fn apply_reflectors_left(
    factor: &[f64],
    factor_stride: usize,
    tau: &[f64],
    ends: &[usize],
    count: usize,
    block: &mut [f64],
    columns: usize,
    scratch: &mut [f64],
) {
    let kept = columns;
    let out = block;
    let w = &mut scratch[..kept];
    for step in (0..count).rev() {
        let scale = tau[step];
        if scale == 0.0 {
            continue;
        }
        let end = ends[step];
        let tail = &factor[step * factor_stride + step + 1..step * factor_stride + end];
        // w = vᵀ M over rows step..end (v = [1; tail]).
        w.copy_from_slice(&out[step * kept..(step + 1) * kept]);
        for (offset, &v) in tail.iter().enumerate() {
            if v != 0.0 {
                let row = step + 1 + offset;
                axpy(v, &out[row * kept..(row + 1) * kept], w);
            }
        }
        if w.iter().all(|&value| value == 0.0) {
            continue;
        }
        axpy(-scale, w, &mut out[step * kept..(step + 1) * kept]);
        for (offset, &v) in tail.iter().enumerate() {
            if v != 0.0 {
                let row = step + 1 + offset;
                axpy(-scale * v, w, &mut out[row * kept..(row + 1) * kept]);
            }
        }
    }
}

/// Multiplies the `height × width` block `basis` (column-major, leading
/// dimension `basis_stride`) from the right by `H_first ⋯ H_{count−1}`, the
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
    first: usize,
    count: usize,
    scratch: &mut [f64],
) {
    let scratch = &mut scratch[..height];
    for step in first..count {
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

/// Rotates rows `first..stride` of columns `a` and `b` of the column-major
/// `matrix` (leading dimension `stride`): `(a, b) ← (c·a + s·b, −s·a +
/// c·b)`.
pub(crate) fn rotate_columns(matrix: &mut [f64], stride: usize, first: usize, a: usize, b: usize, cosine: f64, sine: f64) {
    debug_assert!(a < b);
    let (head, tail) = matrix.split_at_mut(b * stride);
    let first_column = &mut head[a * stride + first..(a + 1) * stride];
    let second_column = &mut tail[first..stride];
    for (x, y) in first_column.iter_mut().zip(second_column.iter_mut()) {
        let (u, v) = (*x, *y);
        *x = cosine * u + sine * v;
        *y = -sine * u + cosine * v;
    }
}

/// Deletes column `position` of N = Q R, `count` columns: R's later
/// columns move one to the left and plane rotations of rows (j, j + 1), j
/// from `position` on, make R triangular again; each rotation is applied
/// to Q's columns j and j + 1 alike, `(j, j + 1) ← (c·j + s·(j + 1),
/// −s·j + c·(j + 1))`, over all their rows. `r` (upper triangular) and `q`
/// are column-major with leading dimension `stride`.
pub(crate) fn delete_qr_column(q: &mut [f64], r: &mut [f64], stride: usize, count: usize, position: usize) {
    for column in position..count - 1 {
        for row in 0..=column + 1 {
            r[row + column * stride] = r[row + (column + 1) * stride];
        }
    }
    for j in position..count - 1 {
        let (a, b) = (r[j + j * stride], r[j + 1 + j * stride]);
        if b == 0.0 {
            continue;
        }
        let h = (a * a + b * b).sqrt();
        let (cosine, sine) = (a / h, b / h);
        r[j + j * stride] = h;
        r[j + 1 + j * stride] = 0.0;
        for later in j + 1..count - 1 {
            let (upper, lower) = (r[j + later * stride], r[j + 1 + later * stride]);
            r[j + later * stride] = cosine * upper + sine * lower;
            r[j + 1 + later * stride] = -sine * upper + cosine * lower;
        }
        rotate_columns(q, stride, 0, j, j + 1, cosine, sine);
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
