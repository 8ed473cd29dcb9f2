//! The orthonormal basis Z of the freedom the solved levels leave, stored
//! by rows, and the products every level and QP takes with it.
//!
//! Z is an n × n row-major buffer of which columns `offset..n` are the
//! current basis: a row of Z (the coordinates of one entry of x) is
//! contiguous, so that
//!
//! * `A Z` for a level's rows is a sum of rows of Z, one per nonzero entry
//!   of A: a posture or joint-limit row (one nonzero) costs a copy, a task
//!   row over v̇ skips the force rows of Z;
//! * the rotation `Z ← Z H₀ ⋯ H_{r−1}` by a level's Householder reflectors
//!   is a dot and an axpy on each row, and skips rows the reflector does not
//!   reach;
//! * dropping the leading `rank` columns after a level only moves `offset`.

use std::cell::RefCell;

use super::dense;

/// Householder reflectors `H₀ ⋯ H_{count−1}` not applied to the stored
/// basis: the basis then stands for `Z Q` (see [`BasisBlock`]).
#[derive(Clone, Copy)]
pub(crate) struct Rotation<'a> {
    /// The reflector tails, stored as [`dense::pivoted_qr`] leaves them
    /// (leading dimension `stride`).
    pub(crate) factor: &'a [f64],
    pub(crate) stride: usize,
    pub(crate) tau: &'a [f64],
    /// Reflector k acts on coordinates `k..ends[k]`.
    pub(crate) ends: &'a [usize],
    pub(crate) count: usize,
}

impl Rotation<'_> {
    /// Coordinates the reflectors touch, summed: `Σ_k ends[k] − k`.
    pub(crate) fn reach(&self) -> usize {
        (0..self.count).map(|step| self.ends[step] - step).sum()
    }

    /// `v ← Qᵀ v = H_{count−1} ⋯ H₀ v`.
    pub(crate) fn apply_transpose(&self, v: &mut [f64]) {
        for step in 0..self.count {
            let end = self.ends[step];
            let tail = &self.factor[step * self.stride + step + 1..step * self.stride + end];
            dense::apply_reflector(tail, self.tau[step], &mut v[step..end]);
        }
    }

    /// `v ← Q v = H₀ ⋯ H_{count−1} v`.
    pub(crate) fn apply(&self, v: &mut [f64]) {
        for step in (0..self.count).rev() {
            let end = self.ends[step];
            let tail = &self.factor[step * self.stride + step + 1..step * self.stride + end];
            dense::apply_reflector(tail, self.tau[step], &mut v[step..end]);
        }
    }
}

/// A block of columns `first..first + columns` of the current basis, or of
/// the current basis times a pending [`Rotation`] (which a QP of a level
/// works in: rotating the stored rows costs n times what rotating the few
/// vectors a QP takes does).
#[derive(Clone, Copy)]
pub(crate) struct BasisBlock<'a> {
    /// n × n row-major.
    data: &'a [f64],
    n: usize,
    /// Position of the block's first column within a row (without a
    /// rotation), or of the basis window (with one).
    start: usize,
    pub(crate) columns: usize,
    rotation: Option<(Rotation<'a>, RotatedFrame<'a>)>,
    /// Z = I, whose rows are read from this `2n − 1` unit vector (1 at
    /// n − 1) rather than from `data`.
    identity: Option<&'a [f64]>,
}

/// Where a block sits in the rotated frame, and the scratch vector of the
/// frame's width.
#[derive(Clone, Copy)]
struct RotatedFrame<'a> {
    first: usize,
    freedom: usize,
    scratch: &'a RefCell<Vec<f64>>,
}

impl<'a> BasisBlock<'a> {
    /// Row `i` of the block (length `columns`), without a rotation; of the
    /// whole window with one.
    #[inline]
    fn row(&self, i: usize) -> &'a [f64] {
        let width = match self.rotation {
            Some((_, frame)) => frame.freedom,
            None => self.columns,
        };
        if let Some(unit) = self.identity {
            // Row i of I is the window of the unit vector with its 1 at i.
            let begin = self.n - 1 - i + self.start;
            return &unit[begin..begin + width];
        }
        let begin = i * self.n + self.start;
        &self.data[begin..begin + width]
    }

    /// `x += Z z` (x of length n, z of length `columns`).
    pub(crate) fn add_combination(&self, x: &mut [f64], z: &[f64]) {
        let z = &z[..self.columns];
        match self.rotation {
            None => {
                for (i, value) in x.iter_mut().enumerate().take(self.n) {
                    *value += dense::dot(self.row(i), z);
                }
            }
            Some((rotation, frame)) => {
                let mut scratch = frame.scratch.borrow_mut();
                let w = &mut scratch[..frame.freedom];
                w.fill(0.0);
                w[frame.first..frame.first + self.columns].copy_from_slice(z);
                rotation.apply(w);
                for (i, value) in x.iter_mut().enumerate().take(self.n) {
                    *value += dense::dot(self.row(i), w);
                }
            }
        }
    }

    /// `out = Zᵀ v` from the products of v's nonzeros with the rows of Z.
    fn transpose_of<I: Iterator<Item = (usize, f64)>>(&self, entries: I, out: &mut [f64]) {
        match self.rotation {
            None => {
                let out = &mut out[..self.columns];
                out.fill(0.0);
                for (i, value) in entries {
                    dense::axpy(value, self.row(i), out);
                }
            }
            Some((rotation, frame)) => {
                let mut scratch = frame.scratch.borrow_mut();
                let t = &mut scratch[..frame.freedom];
                t.fill(0.0);
                for (i, value) in entries {
                    dense::axpy(value, self.row(i), t);
                }
                rotation.apply_transpose(t);
                out[..self.columns].copy_from_slice(&t[frame.first..frame.first + self.columns]);
            }
        }
    }

    /// `out = Zᵀ v` (v of length n, out of length `columns`).
    pub(crate) fn transpose_times(&self, v: &[f64], out: &mut [f64]) {
        let entries = v.iter().take(self.n).copied().enumerate().filter(|&(_, value)| value != 0.0);
        self.transpose_of(entries, out);
    }

    /// `out = Zᵀ cᵀ` for row `row` of the column-major `rows × n` matrix
    /// `matrix`: one axpy per nonzero entry of the row.
    pub(crate) fn transpose_times_row(
        &self,
        matrix: &[f64],
        rows: usize,
        row: usize,
        out: &mut [f64],
    ) {
        let entries = (0..self.n).map(|k| (k, matrix[row + k * rows])).filter(|&(_, value)| value != 0.0);
        self.transpose_of(entries, out);
    }

    /// `out = Zᵀ c` for a row c given by its nonzeros (`columns`,
    /// `values`): one axpy per nonzero.
    pub(crate) fn transpose_times_sparse(&self, columns: &[usize], values: &[f64], out: &mut [f64]) {
        self.transpose_of(columns.iter().copied().zip(values.iter().copied()), out);
    }

    /// `(A Z)[r, :]` for the listed rows r of the column-major `rows × n`
    /// matrix `matrix`: the j-th listed row goes to
    /// `out[j * out_stride..j * out_stride + columns]`.
    pub(crate) fn rows_times(
        &self,
        matrix: &[f64],
        rows: usize,
        listed: &[usize],
        out: &mut [f64],
        out_stride: usize,
    ) {
        debug_assert!(self.rotation.is_none());
        for j in 0..listed.len() {
            out[j * out_stride..j * out_stride + self.columns].fill(0.0);
        }
        for k in 0..self.n {
            let column = &matrix[k * rows..(k + 1) * rows];
            let basis_row = self.row(k);
            for (j, &r) in listed.iter().enumerate() {
                let value = column[r];
                if value != 0.0 {
                    dense::axpy(
                        value,
                        basis_row,
                        &mut out[j * out_stride..j * out_stride + self.columns],
                    );
                }
            }
        }
    }
}

/// The row-major basis buffer and its current window of columns.
pub(crate) struct Basis {
    n: usize,
    /// n × n row-major; columns `offset..n` are Z, unless `identity`.
    data: Vec<f64>,
    offset: usize,
    /// Z = I and `data` not written: a solve's first level replaces the
    /// identity without reading it, so it is only written when a rotation
    /// needs it.
    identity: bool,
    /// `2n − 1` zeros with a 1 in the middle: every row of I is a window
    /// of it.
    unit: Vec<f64>,
    /// Scratch of one row.
    row: Vec<f64>,
    /// Scratch of a block with a pending rotation.
    frame_scratch: RefCell<Vec<f64>>,
}

impl Basis {
    /// The identity of Rⁿ.
    pub(crate) fn new(n: usize) -> Self {
        let mut unit = vec![0.0; (2 * n).max(1) - 1];
        if n > 0 {
            unit[n - 1] = 1.0;
        }
        let mut basis = Self {
            n,
            data: vec![0.0; n * n],
            offset: 0,
            identity: true,
            unit,
            row: vec![0.0; n],
            frame_scratch: RefCell::new(vec![0.0; n]),
        };
        basis.reset();
        basis
    }

    /// Back to the identity, without allocating (or writing the n × n
    /// buffer: see `identity`).
    pub(crate) fn reset(&mut self) {
        self.offset = 0;
        self.identity = true;
    }

    /// Writes the identity into `data`, for an operation on its rows.
    fn write_identity(&mut self) {
        if !self.identity {
            return;
        }
        let n = self.n;
        self.data.fill(0.0);
        for i in 0..n {
            self.data[i * n + i] = 1.0;
        }
        self.identity = false;
    }

    /// Number of columns of Z.
    pub(crate) fn freedom(&self) -> usize {
        self.n - self.offset
    }

    /// Columns `first..first + columns` of Z.
    pub(crate) fn block(&self, first: usize, columns: usize) -> BasisBlock<'_> {
        debug_assert!(first + columns <= self.freedom());
        BasisBlock {
            data: &self.data,
            n: self.n,
            start: self.offset + first,
            columns,
            rotation: None,
            identity: self.identity.then_some(&self.unit[..]),
        }
    }

    /// Columns `first..first + columns` of Z Q, Q the product of the
    /// pending reflectors `rotation`, without rotating the stored rows.
    pub(crate) fn rotated_block<'a>(&'a self, rotation: Rotation<'a>, first: usize, columns: usize) -> BasisBlock<'a> {
        debug_assert!(first + columns <= self.freedom());
        BasisBlock {
            data: &self.data,
            n: self.n,
            start: self.offset,
            columns,
            rotation: Some((
                rotation,
                RotatedFrame {
                    first,
                    freedom: self.freedom(),
                    scratch: &self.frame_scratch,
                },
            )),
            identity: self.identity.then_some(&self.unit[..]),
        }
    }

    /// All of Z.
    pub(crate) fn all(&self) -> BasisBlock<'_> {
        self.block(0, self.freedom())
    }

    /// `Z ← Z H₀ H₁ ⋯ H_{count−1}` for the reflectors stored by
    /// [`dense::householder_qr`] in `factor` (leading dimension
    /// `factor_stride`; reflector k acts on coordinates `k..ends[k]`, its
    /// entries beyond `ends[k]` being zero). A row the reflector does not
    /// reach (zero dot product) is left as it is.
    pub(crate) fn rotate(
        &mut self,
        factor: &[f64],
        factor_stride: usize,
        tau: &[f64],
        ends: &[usize],
        count: usize,
    ) {
        self.write_identity();
        let (n, offset) = (self.n, self.offset);
        // Two rows at a time: each row's reflectors are one chain of
        // dependent dots and axpys, and two chains keep the core busier.
        // Each row sees the same operations as alone.
        let mut pairs = self.data.chunks_exact_mut(2 * n);
        for pair in &mut pairs {
            let (first, second) = pair.split_at_mut(n);
            let (first, second) = (&mut first[offset..], &mut second[offset..]);
            for step in 0..count {
                let scale = tau[step];
                if scale == 0.0 {
                    continue;
                }
                let end = ends[step];
                let tail = &factor[step * factor_stride + step + 1..step * factor_stride + end];
                reflect_row(&mut first[step..end], tail, scale);
                reflect_row(&mut second[step..end], tail, scale);
            }
        }
        if let Some(last) = pairs.into_remainder().get_mut(offset..n) {
            for step in 0..count {
                let scale = tau[step];
                if scale == 0.0 {
                    continue;
                }
                let end = ends[step];
                let tail = &factor[step * factor_stride + step + 1..step * factor_stride + end];
                reflect_row(&mut last[step..end], tail, scale);
            }
        }
    }

    /// `Z ← Z Q₂`: keeps only the null-space columns `rank..freedom` of the
    /// rotation by the reflectors (as [`rotate`](Self::rotate) followed by
    /// [`keep_null_space`](Self::keep_null_space)), from `q2`, the
    /// `freedom × (freedom − rank)` row-major block of Q = H₀ ⋯ H_{rank−1}
    /// (see [`dense::null_space_of_reflectors`]). Row i of the new basis is
    /// row i of Z times Q₂, written in place; `identity` says Z = I.
    pub(crate) fn multiply_null_space(&mut self, q2: &[f64], rank: usize, identity: bool) {
        let (n, offset) = (self.n, self.offset);
        let freedom = n - offset;
        let kept = freedom - rank;
        if identity {
            // Z = I: row i of Z Q₂ is row i of Q₂, which fills the whole
            // new window of every row.
            for i in 0..n {
                self.data[i * n + rank..(i + 1) * n].copy_from_slice(&q2[i * kept..(i + 1) * kept]);
            }
            self.offset += rank;
            self.identity = false;
            return;
        }
        self.write_identity();
        let scratch = &mut self.row[..kept];
        for i in 0..n {
            let row = &mut self.data[i * n + offset..(i + 1) * n];
            scratch.fill(0.0);
            for (k, &value) in row.iter().enumerate() {
                if value != 0.0 {
                    dense::axpy(value, &q2[k * kept..(k + 1) * kept], scratch);
                }
            }
            row[rank..].copy_from_slice(scratch);
        }
        self.offset += rank;
    }

    /// Z without its leading `rank` columns.
    pub(crate) fn keep_null_space(&mut self, rank: usize) {
        self.write_identity();
        self.offset += rank;
    }
}

/// `target ← (I − τ v vᵀ) target` for v = [1; tail], left alone when the
/// reflector does not reach it (zero projection).
#[inline]
fn reflect_row(target: &mut [f64], tail: &[f64], scale: f64) {
    let projection = target[0] + dense::dot(tail, &target[1..]);
    if projection == 0.0 {
        return;
    }
    let factor_value = scale * projection;
    target[0] -= factor_value;
    dense::axpy(-factor_value, tail, &mut target[1..]);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh basis reads the identity's rows from its unit vector; one
    /// whose buffer holds the identity must give the same products, to
    /// the bit, for every block.
    #[test]
    fn the_unit_vector_rows_are_the_written_identity() {
        let n = 7;
        let fresh = Basis::new(n);
        let mut written = Basis::new(n);
        written.write_identity();
        assert!(fresh.identity && !written.identity);
        let v: Vec<f64> = (0..n).map(|i| (i as f64 - 2.5) * 0.37).collect();
        for first in 0..n {
            for columns in 0..=n - first {
                let z: Vec<f64> = (0..columns).map(|j| 1.0 / (j as f64 + 1.5)).collect();
                let (mut x_fresh, mut x_written) = (v.clone(), v.clone());
                fresh.block(first, columns).add_combination(&mut x_fresh, &z);
                written.block(first, columns).add_combination(&mut x_written, &z);
                assert_eq!(x_fresh, x_written, "Z z, block {first}..{}", first + columns);
                let (mut t_fresh, mut t_written) = (vec![0.0; columns], vec![0.0; columns]);
                fresh.block(first, columns).transpose_times(&v, &mut t_fresh);
                written.block(first, columns).transpose_times(&v, &mut t_written);
                assert_eq!(t_fresh, t_written, "Zᵀ v, block {first}..{}", first + columns);
                // Zᵀ v of the identity is v's own entries.
                assert_eq!(t_fresh, v[first..first + columns].to_vec());
            }
        }
    }
}
