//! The working set's QR with an explicit Q, updated by one reflector for a
//! row that joins and by plane rotations for a row that leaves.
//!
//! The compact form of [`face`](super::face) (Householder vectors in the
//! factor) makes a row that joins cheap, but a row that leaves costs the
//! refactoring of every later row through all earlier reflectors, and
//! every face step applies all k reflectors to the face matrix and to the
//! step. A long walk (tens of iterations near a vertex) pays those at
//! every iteration. Once a walk goes past a few iterations, the QR
//! switches to `G = Q [R; 0]` with Q formed once (columns × columns): a
//! row that joins then costs `Qᵀg` and one reflector on Q's last columns,
//! a row that leaves O((k − p) · columns) rotations, the face matrix is
//! `[M; soft] Q₂` over the null-space columns left, and the step `Q₂ q`.
//! The switch lasts until the working set is cleared (the next solve).
//! These functions run in long walks only and are kept out of line
//! (`#[inline(never)]`), away from the compact path's code.

use super::face::{outside_span_exceeds, WorkingSet};
use super::dense;

impl WorkingSet {
    /// Forms Q = H₀ ⋯ H_{f−1} of the `factored` leading compact reflectors
    /// (column-major, leading dimension `columns`) and switches to the
    /// explicit form; R stays in the factor's upper triangle, where the
    /// compact form keeps it too.
    #[inline(never)]
    pub(super) fn make_explicit(&mut self, columns: usize) {
        let factored = self.factored.min(self.hard.len());
        let q = &mut self.q[..columns * columns];
        for column in 0..columns {
            let target = &mut q[column * columns..(column + 1) * columns];
            target.fill(0.0);
            target[column] = 1.0;
            // e_c is left alone by the reflectors after c (they act on
            // coordinates from their own index on).
            for step in (0..factored.min(column + 1)).rev() {
                let tail = &self.factor[step * columns + step + 1..(step + 1) * columns];
                dense::apply_reflector(tail, self.tau[step], &mut target[step..]);
            }
        }
        self.factored = factored;
        self.explicit = true;
        self.columns = columns;
    }

    /// Appends the signed normal `sign · normal` as working position
    /// `position` (= the factored count): its column of R is `Qᵀ g` rotated
    /// by a reflector that zeroes it below `position`, applied to Q's
    /// columns from `position` on. Returns false, changing nothing, if the
    /// part of g outside the working span is at most `threshold`.
    #[inline(never)]
    pub(super) fn append_explicit(&mut self, position: usize, normal: &[f64], sign: f64, threshold: f64) -> bool {
        let columns = self.columns;
        let q = &mut self.q[..columns * columns];
        let scratch = &mut self.scratch[..columns];
        for (column, value) in scratch.iter_mut().enumerate() {
            *value = sign * dense::dot(&q[column * columns..(column + 1) * columns], &normal[..columns]);
        }
        if !outside_span_exceeds(scratch, position, threshold) {
            return false;
        }
        let tau = dense::make_reflector(&mut scratch[position..]);
        if tau != 0.0 {
            // Q₂ ← Q₂ (I − τ v vᵀ), v = [1; tail]: s = Q₂ v, then each
            // column j of Q₂ less τ v_j s.
            let sum = &mut self.column_scratch[..columns];
            sum.copy_from_slice(&q[position * columns..(position + 1) * columns]);
            for (offset, &v) in scratch[position + 1..].iter().enumerate() {
                if v != 0.0 {
                    let column = position + 1 + offset;
                    dense::axpy(v, &q[column * columns..(column + 1) * columns], sum);
                }
            }
            for offset in 0..columns - position {
                let v = if offset == 0 { 1.0 } else { scratch[position + offset] };
                if v == 0.0 {
                    continue;
                }
                let column = position + offset;
                dense::axpy(-(tau * v), sum, &mut q[column * columns..(column + 1) * columns]);
            }
        }
        let r = &mut self.factor[position * columns..(position + 1) * columns];
        r[..=position].copy_from_slice(&scratch[..=position]);
        true
    }

    /// Removes factored working position `position` of `k`: R's later
    /// columns move one to the left and plane rotations of rows (j, j+1)
    /// bring R back to triangular form, each applied to Q's columns
    /// (j, j+1). Q's first k − 1 columns then span the rows left.
    #[inline(never)]
    pub(super) fn remove_explicit(&mut self, position: usize, k: usize) {
        let columns = self.columns;
        dense::delete_qr_column(&mut self.q, &mut self.factor, columns, k, position);
    }

    /// `out = Q [0; q]`: the combination of Q's columns from `k` on with
    /// the coefficients `q` (length columns − k).
    #[inline(never)]
    pub(super) fn null_space_times(&self, k: usize, q: &[f64], out: &mut [f64]) {
        let columns = self.columns;
        out[..columns].fill(0.0);
        for (offset, &factor) in q.iter().enumerate() {
            if factor == 0.0 {
                continue;
            }
            let column = k + offset;
            dense::axpy(factor, &self.q[column * columns..(column + 1) * columns], &mut out[..columns]);
        }
    }

    /// Column `k + offset` of Q (length `columns`).
    pub(super) fn null_space_column(&self, k: usize, offset: usize) -> &[f64] {
        let columns = self.columns;
        let column = k + offset;
        &self.q[column * columns..(column + 1) * columns]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hqp::active_set::test_stream as stream;

    #[test]
    fn the_explicit_form_stays_a_qr_of_the_working_normals() {
        // Rows join in the compact form, the QR switches, more rows join
        // and two leave: Q must stay orthonormal and Q₁ R must give back
        // each working normal (sign included) in its position. The data
        // are O(1), so 1e-12 is far above round-off and far below any
        // error of the updates (a wrong rotation is O(1) off).
        let columns = 12;
        let mut next = stream(3);
        let normals: Vec<Vec<f64>> = (0..8).map(|_| (0..columns).map(|_| next()).collect()).collect();
        let signs = [1.0, -1.0, 1.0, 1.0, -1.0, 1.0, -1.0, 1.0];
        let mut working = WorkingSet::new(columns, 16, columns);
        for (position, (normal, &sign)) in normals.iter().zip(&signs).take(4).enumerate() {
            working.hard.push(position);
            assert!(working.append_compact(position, normal, sign, 1e-10, columns));
        }
        working.factored = 4;
        working.make_explicit(columns);
        for (position, (normal, &sign)) in normals.iter().zip(&signs).enumerate().skip(4) {
            working.hard.push(position);
            assert!(working.append_explicit(position, normal, sign, 1e-10));
            working.factored = position + 1;
        }
        assert_eq!(working.remove_hard(2), 2);
        assert_eq!(working.remove_hard(5), 6);
        assert_eq!(working.factored, 6);

        let q = |row: usize, column: usize| working.q[row + column * columns];
        for a in 0..columns {
            for b in 0..columns {
                let product: f64 = (0..columns).map(|row| q(row, a) * q(row, b)).sum();
                let expected = if a == b { 1.0 } else { 0.0 };
                assert!((product - expected).abs() < 1e-12, "QᵀQ at ({a}, {b}): {product}");
            }
        }
        for (position, &row) in working.hard.iter().enumerate() {
            for (coordinate, &normal) in normals[row][..columns].iter().enumerate() {
                let rebuilt: f64 = (0..=position)
                    .map(|j| q(coordinate, j) * working.factor[j + position * columns])
                    .sum();
                let expected = signs[row] * normal;
                assert!((rebuilt - expected).abs() < 1e-12, "row {row}, coordinate {coordinate}");
            }
        }
        // A normal in the span of the working rows does not join.
        let combination: Vec<f64> = (0..columns).map(|c| normals[0][c] - 2.0 * normals[3][c]).collect();
        assert!(!working.append_explicit(6, &combination, 1.0, 1e-10));
    }
}
