//! A face of the primal method: its working set, the Householder QR of the
//! working normals (updated in place as rows come and go) and the
//! minimum-norm least-squares step to the face optimum.

use super::row_state::{Bound, RowState};
use super::triangle_face::{self, TriangleFaceInput};
use super::{dense, ActiveSet, DEPENDENCE};

/// Rank tolerance of a face least-squares problem, relative to the largest
/// row norm of its matrix.
const FACE_RANK: f64 = 1e-11;

/// The primal method's working set: hard rows at a bound, active soft rows.
pub(super) struct WorkingSet {
    /// Hard working rows (list indices), in the order of `factor`'s columns.
    pub(super) hard: Vec<usize>,
    /// Leading hard rows whose factorisation in `factor` is valid.
    pub(super) factored: usize,
    /// Active soft rows (list indices).
    pub(super) soft: Vec<usize>,
    /// Signed working normals and their Householder QR (columns × k).
    pub(super) factor: Vec<f64>,
    pub(super) tau: Vec<f64>,
    /// The first reflector recomputed since the face matrix was last
    /// brought up to date (`usize::MAX`: none).
    pub(super) changed_from: usize,
    /// The QR is `G = Q [R; 0]` with Q in `q`, R in the upper triangle of
    /// `factor` (see the `updated_qr` module), over `columns` coordinates.
    pub(super) explicit: bool,
    pub(super) columns: usize,
    /// Q (columns × columns, column-major) in the explicit form.
    pub(super) q: Vec<f64>,
    /// Two scratch vectors of length n, free between calls.
    pub(super) scratch: Vec<f64>,
    pub(super) column_scratch: Vec<f64>,
}

impl WorkingSet {
    /// Room for `total_rows` rows over at most n coordinates; `wide` is the
    /// length of the reflector scales.
    pub(super) fn new(n: usize, total_rows: usize, wide: usize) -> Self {
        Self {
            hard: Vec::with_capacity(total_rows),
            factored: 0,
            soft: Vec::with_capacity(total_rows),
            factor: vec![0.0; n * total_rows.max(n)],
            tau: vec![0.0; wide],
            changed_from: 0,
            explicit: false,
            columns: 0,
            q: vec![0.0; n * n],
            scratch: vec![0.0; n],
            column_scratch: vec![0.0; n],
        }
    }

    /// Appends the signed normal `sign · normal` as position `position` of
    /// the compact form: through the earlier reflectors, then a reflector
    /// of its own. Returns false if the part of g outside the working span
    /// is at most `threshold`.
    pub(super) fn append_compact(&mut self, position: usize, normal: &[f64], sign: f64, threshold: f64, columns: usize) -> bool {
        let (done, rest) = self.factor.split_at_mut(position * columns);
        let column = &mut rest[..columns];
        for (value, entry) in column.iter_mut().zip(normal) {
            *value = sign * entry;
        }
        for step in 0..position {
            let tail = &done[step * columns + step + 1..(step + 1) * columns];
            dense::apply_reflector(tail, self.tau[step], &mut column[step..]);
        }
        if !outside_span_exceeds(column, position, threshold) {
            return false;
        }
        self.tau[position] = dense::make_reflector(&mut column[position..]);
        true
    }

    /// `v[..k] ← R⁻¹ Q₁ᵀ v` for the first `k` factored working normals G
    /// (the coefficients of v's part in their span, `v ≈ G c`); `v` has
    /// `columns` entries and the rest of it is left as scratch.
    pub(super) fn coefficients(&mut self, columns: usize, k: usize, v: &mut [f64]) {
        if self.explicit {
            // Q₁ᵀ v, then R⁻¹.
            for column in 0..k {
                self.scratch[column] = dense::dot(&self.q[column * columns..(column + 1) * columns], &v[..columns]);
            }
            v[..k].copy_from_slice(&self.scratch[..k]);
            dense::solve_upper(&self.factor, columns, k, &mut v[..k]);
            return;
        }
        for step in 0..k {
            let tail = &self.factor[step * columns + step + 1..(step + 1) * columns];
            dense::apply_reflector(tail, self.tau[step], &mut v[step..]);
        }
        dense::solve_upper(&self.factor, columns, k, &mut v[..k]);
    }

    /// Empties the working set (back to the compact form).
    pub(super) fn clear(&mut self) {
        self.hard.clear();
        self.factored = 0;
        self.soft.clear();
        self.changed_from = 0;
        self.explicit = false;
    }

    /// Removes hard working position `position` and returns its row; the
    /// factorisation keeps what stays valid (compact: the positions before
    /// it; explicit: all, updated).
    pub(super) fn remove_hard(&mut self, position: usize) -> usize {
        let factored = self.factored.min(self.hard.len());
        if self.explicit && position < factored {
            self.remove_explicit(position, factored);
            self.factored = factored - 1;
        } else {
            self.factored = factored.min(position);
        }
        self.hard.remove(position)
    }
}

/// Whether a new working normal, rotated into the working set's frame
/// (`rotated`: its entries from `position` on are its part outside the
/// span of the `position` rows before it), has more than `threshold`
/// outside that span; a NaN part has not.
pub(super) fn outside_span_exceeds(rotated: &[f64], position: usize, threshold: f64) -> bool {
    let remaining = if position < rotated.len() {
        dense::dot(&rotated[position..], &rotated[position..]).sqrt()
    } else {
        0.0
    };
    !(remaining.is_nan() || remaining <= threshold)
}

/// Scratch of a face solve (minimum-norm least squares on the working
/// set's null space) and of the multipliers.
pub(super) struct FaceWork {
    /// `[M; soft normals]` times the working set's reflectors, column-major
    /// with leading dimension `stride`; kept from one face to the next
    /// while the objective, the leading reflectors and the leading soft
    /// rows stay the same, so that a row joining the working set costs one
    /// reflector, not all of them.
    stacked: Vec<f64>,
    stride: usize,
    /// Rows of `stacked` that are up to date (0: none).
    cached_rows: usize,
    /// Reflectors applied to those rows.
    applied: usize,
    /// The soft rows (list indices) behind rows `m..cached_rows`.
    cached_soft: Vec<usize>,
    residual: Vec<f64>,
    /// Transposed face matrix and its QR.
    t_factor: Vec<f64>,
    t_tau: Vec<f64>,
    t_permutation: Vec<usize>,
    /// QR of the trapezoidal factor for rank-deficient faces.
    s_factor: Vec<f64>,
    s_tau: Vec<f64>,
    s_permutation: Vec<usize>,
    permuted: Vec<f64>,
    /// Step from z to the face optimum.
    pub(super) step: Vec<f64>,
    pub(super) gradient: Vec<f64>,
    pub(super) lambda: Vec<f64>,
    /// The tolerance below which the last multipliers count as negative.
    pub(super) multiplier_tolerance: f64,
    pub(super) scratch: Vec<f64>,
}

impl FaceWork {
    /// Forgets the face matrix (a new objective or a new solve).
    pub(super) fn invalidate(&mut self) {
        self.cached_rows = 0;
    }

    /// Buffers for faces of at most `stacked_rows` least-squares rows
    /// (objective rows plus soft rows) over at most n coordinates.
    pub(super) fn new(n: usize, stacked_rows: usize, wide: usize) -> Self {
        Self {
            stacked: vec![0.0; stacked_rows * n],
            stride: stacked_rows.max(1),
            cached_rows: 0,
            applied: 0,
            cached_soft: Vec::with_capacity(stacked_rows),
            residual: vec![0.0; stacked_rows],
            t_factor: vec![0.0; n * stacked_rows],
            t_tau: vec![0.0; wide],
            t_permutation: vec![0; stacked_rows],
            s_factor: vec![0.0; stacked_rows * n.min(stacked_rows)],
            s_tau: vec![0.0; wide],
            s_permutation: vec![0; wide],
            permuted: vec![0.0; stacked_rows],
            step: vec![0.0; n],
            gradient: vec![0.0; n],
            lambda: vec![0.0; wide],
            multiplier_tolerance: 0.0,
            scratch: vec![0.0; wide],
        }
    }
}

impl ActiveSet {
    /// Householder QR of the working normals (signed: `n·z ≤ h` form, so
    /// the multipliers solve G λ = −∇f, λ ≥ 0), updated in place: the
    /// columns before `factored` are still valid (a Householder QR of a
    /// column prefix does not depend on later columns), so appending a row
    /// costs O(columns · k) and releasing row p refactors only the columns
    /// after p (in the explicit form of the `updated_qr` module a release
    /// updates the factorisation at once, and only new rows are appended
    /// here). A row whose normal lies in the span of the earlier ones
    /// leaves the working set and is set aside (`Ignored`: its value moves
    /// with the working rows, so it stays as met as it is now).
    /// Returns the working-set size.
    pub(super) fn factor_working(&mut self, columns: usize) -> usize {
        let n = self.n;
        let mut position = self.working.factored.min(self.working.hard.len());
        self.working.changed_from = self.working.changed_from.min(position);
        while position < self.working.hard.len() {
            let i = self.working.hard[position];
            let sign = if self.list.state[i] == RowState::Active(Bound::Upper) {
                1.0
            } else {
                -1.0
            };
            let normal = &self.list.normals[i * n..i * n + columns];
            let threshold = DEPENDENCE * self.list.normal_norms[i];
            let joined = if self.working.explicit {
                self.working.append_explicit(position, normal, sign, threshold)
            } else {
                self.working.append_compact(position, normal, sign, threshold, columns)
            };
            if !joined {
                self.list.state[i] = RowState::Ignored;
                self.working.hard.remove(position);
                continue;
            }
            position += 1;
        }
        self.working.factored = self.working.hard.len();
        self.working.factored
    }

    /// The step from z to the optimum of the current face (working rows
    /// fixed, soft rows active) into `step`, with the working set factored
    /// by [`factor_working`](Self::factor_working) (`k` rows). Returns false
    /// on non-finite numbers.
    pub(super) fn face_step(&mut self, columns: usize, k: usize) -> bool {
        let m = self.objective.rows;
        let soft_rows = self.working.soft.len();
        let stacked_rows = m + soft_rows;
        // The residual at z (over M's nonzero columns: the zero ones add
        // exact zeros).
        let mut reference: f64 = 0.0;
        for row in 0..m {
            let mut norm = 0.0;
            let mut product = 0.0;
            for column in 0..self.objective.width {
                let entry = self.objective.matrix[row + column * m];
                norm += entry * entry;
                product += entry * self.z[column];
            }
            reference = reference.max(norm);
            self.face.residual[row] = self.objective.target[row] - product;
        }
        for (offset, &i) in self.working.soft.iter().enumerate() {
            let row = self.list.rows[i];
            let bound = if self.list.state[i] == RowState::Active(Bound::Upper) {
                row.upper
            } else {
                row.lower
            };
            self.face.residual[m + offset] = bound - self.list.values[i];
            reference = reference.max(self.list.normal_norms[i] * self.list.normal_norms[i]);
        }
        if soft_rows == 0 && self.triangle_face_step(columns, k) {
            return true;
        }
        if !self.working.explicit {
            self.update_face_matrix(columns, k);
        }
        // p = Q₂ q, q = minimum-norm solution of (A Q₂) q ≈ residual.
        let threshold = FACE_RANK * reference.sqrt();
        self.face_least_squares(stacked_rows, k, columns, threshold);
        self.face.step[..columns]
            .iter()
            .all(|value| value.is_finite())
    }

    /// The face step through the objective's own triangle (see the
    /// `triangle_face` module), when M is one and that costs less: false
    /// if not, or if that step cannot be taken. Once taken, the face
    /// matrix is out of date.
    fn triangle_face_step(&mut self, columns: usize, k: usize) -> bool {
        let Some(shape) = self.objective.triangle else {
            return false;
        };
        let size = self.objective.rows;
        if !triangle_face::pays(size, columns, k) {
            return false;
        }
        let input = TriangleFaceInput {
            triangle: &self.objective.matrix[..size * size],
            shape,
            size,
            residual: &self.face.residual[..size],
            normals: &self.list.normals,
            norms: &self.list.normal_norms,
            n: self.n,
            working: &self.working.hard[..k],
            columns,
            rank_tolerance: FACE_RANK,
        };
        let solved = self.triangle_face.solve(&input, &mut self.face.step);
        self.face.invalidate();
        solved
    }

    /// `[M; soft normals] H₀ ⋯ H_{k−1}` into `stacked`: only the new
    /// reflectors and the new soft rows when the kept matrix allows it.
    fn update_face_matrix(&mut self, columns: usize, k: usize) {
        let n = self.n;
        let m = self.objective.rows;
        let stride = self.face.stride;
        let soft = &self.working.soft;
        let cached_soft = self.face.cached_soft.len();
        let reusable = self.face.cached_rows == m + cached_soft
            && self.face.cached_rows > 0
            && self.working.changed_from >= self.face.applied
            && self.face.applied <= k
            && cached_soft <= soft.len()
            && soft[..cached_soft] == self.face.cached_soft[..];
        let (first_new_row, first_reflector) = if reusable {
            (m + cached_soft, self.face.applied)
        } else {
            (0, 0)
        };
        // The rows not kept: the objective's and the soft normals.
        for column in 0..columns {
            let target = &mut self.face.stacked[column * stride..column * stride + m + soft.len()];
            for row in first_new_row..m + soft.len() {
                target[row] = if row < m {
                    self.objective.matrix[column * m + row]
                } else {
                    self.list.normals[soft[row - m] * n + column]
                };
            }
        }
        // Every reflector for the new rows, then the new reflectors for the
        // kept ones.
        let new_rows = m + soft.len() - first_new_row;
        if new_rows > 0 {
            dense::apply_reflectors_right(
                &mut self.face.stacked[first_new_row..],
                stride,
                new_rows,
                columns,
                &self.working.factor,
                columns,
                &self.working.tau,
                0,
                k,
                &mut self.face.scratch,
            );
        }
        if first_new_row > 0 && first_reflector < k {
            dense::apply_reflectors_right(
                &mut self.face.stacked,
                stride,
                first_new_row,
                columns,
                &self.working.factor,
                columns,
                &self.working.tau,
                first_reflector,
                k,
                &mut self.face.scratch,
            );
        }
        self.face.cached_rows = m + soft.len();
        self.face.applied = k;
        self.face.cached_soft.clear();
        self.face.cached_soft.extend_from_slice(soft);
        self.working.changed_from = usize::MAX;
    }

    /// Minimum-norm solution q of `B₂ q ≈ residual`, B₂ = columns k.. of
    /// `stacked` (`rows` rows); writes `step = Q [0; q]`.
    fn face_least_squares(&mut self, rows: usize, k: usize, columns: usize, threshold: f64) {
        let width = columns - k;
        self.face.step[..columns].fill(0.0);
        if width == 0 || rows == 0 {
            return;
        }
        // T = B₂ᵀ (width × rows), leading dimension width.
        if self.working.explicit {
            self.face_matrix_explicit(rows, k, width);
        } else {
            let stride = self.face.stride;
            for row in 0..rows {
                for column in 0..width {
                    self.face.t_factor[column + row * width] =
                        self.face.stacked[row + (k + column) * stride];
                }
            }
        }
        let rank = dense::householder_qr(
            &mut self.face.t_factor,
            width,
            width,
            rows,
            true,
            threshold,
            &mut self.face.t_permutation,
            &mut self.face.t_tau,
        );
        for position in 0..rows {
            self.face.permuted[position] = self.face.residual[self.face.t_permutation[position]];
        }
        let solution = &mut self.face.step[k..columns];
        if rank == rows {
            solution[..rank].copy_from_slice(&self.face.permuted[..rank]);
            dense::solve_upper_transposed(&self.face.t_factor, width, rank, &mut solution[..rank]);
        } else if rank > 0 {
            for column in 0..rank {
                for row in 0..rows {
                    self.face.s_factor[row + column * rows] = if row >= column {
                        self.face.t_factor[column + row * width]
                    } else {
                        0.0
                    };
                }
            }
            dense::householder_qr(
                &mut self.face.s_factor,
                rows,
                rows,
                rank,
                false,
                0.0,
                &mut self.face.s_permutation,
                &mut self.face.s_tau,
            );
            let work = &mut self.face.permuted[..rows];
            for step in 0..rank {
                let tail = &self.face.s_factor[step * rows + step + 1..step * rows + rows];
                dense::apply_reflector(tail, self.face.s_tau[step], &mut work[step..]);
            }
            dense::solve_upper(&self.face.s_factor, rows, rank, work);
            solution[..rank].copy_from_slice(&work[..rank]);
        }
        for step in (0..rank).rev() {
            let tail = &self.face.t_factor[step * width + step + 1..step * width + width];
            dense::apply_reflector(tail, self.face.t_tau[step], &mut solution[step..]);
        }
        // p = Q [0; q]
        if self.working.explicit {
            let scratch = &mut self.face.scratch[..columns];
            self.working.null_space_times(k, &self.face.step[k..columns], scratch);
            self.face.step[..columns].copy_from_slice(scratch);
            return;
        }
        let p = &mut self.face.step[..columns];
        for step in (0..k).rev() {
            let tail = &self.working.factor[step * columns + step + 1..(step + 1) * columns];
            dense::apply_reflector(tail, self.working.tau[step], &mut p[step..]);
        }
    }
}

impl ActiveSet {
    /// `T = B₂ᵀ` for the explicit form, `B₂ = [M; soft normals] Q₂` with
    /// Q₂ the `width` null-space columns of Q from `k` on: width × rows,
    /// leading dimension width, into `face.t_factor`.
    #[inline(never)]
    fn face_matrix_explicit(&mut self, rows: usize, k: usize, width: usize) {
        let n = self.n;
        let m = self.objective.rows;
        let columns = self.working.columns;
        // M's columns from its width on are zero: their terms are exact
        // zeros, so the sums stop there with the same bits.
        let objective_width = self.objective.width.min(columns);
        for offset in 0..width {
            let q = self.working.null_space_column(k, offset);
            for row in 0..m {
                let mut sum = 0.0;
                for (column, &entry) in q[..objective_width].iter().enumerate() {
                    sum += self.objective.matrix[row + column * m] * entry;
                }
                self.face.t_factor[offset + row * width] = sum;
            }
            for (index, &i) in self.working.soft.iter().enumerate() {
                self.face.t_factor[offset + (m + index) * width] =
                    dense::dot(&self.list.normals[i * n..i * n + columns], q);
            }
        }
        debug_assert_eq!(rows, m + self.working.soft.len());
    }
}
