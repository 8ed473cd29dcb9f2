//! The primal face step when the objective is a square triangle `[T 0]`
//! (a level's own factor, or the identity of the minimum-norm level) and
//! the face holds no soft rows: the least-norm step p minimising
//! `‖T p₁ − r‖` on the working rows' face `G p = 0`, from small
//! factorisations of the working normals instead of a QR of the face
//! matrix.
//!
//! With p = (p₁, p₂) split at T's t columns and G = [G₁ G₂], the face
//! moves p₁ freely except along `C p₁ = 0`, C = Wᵀ G₁ with W an
//! orthonormal basis of the left null space of G₂ (the conditions that p₂
//! cannot absorb). With y = T p₁ the optimum is the point of
//! `{y : A y = 0}`, A = C T⁻¹, nearest r: y = r − P r, P the projection on
//! A's row space. T invertible makes p₁ = T⁻¹ y unique, so least norm only
//! chooses p₂, the least-norm solution of `G₂ p₂ = −G₁ p₁`. This costs a
//! QR of the k × (columns − t) block G₂ and one of its transposed leading
//! rows, k′ = k − rank G₂ triangular solves and a QR of the t × k′ matrix
//! Aᵀ, where the general face step builds the t × columns face matrix
//! through k reflectors and factors it ([`pays`] weighs the two).

use super::dense;

/// Which triangle of the square objective holds its nonzeros.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Triangle {
    Lower,
    Upper,
}

/// One face: the objective's triangle and residual, the working normals.
pub(super) struct TriangleFaceInput<'a> {
    /// T, `size × size`, column-major (leading dimension `size`), zero
    /// off its `shape` triangle, with a nonzero diagonal.
    pub(super) triangle: &'a [f64],
    pub(super) shape: Triangle,
    pub(super) size: usize,
    /// r = t − M z, length `size`.
    pub(super) residual: &'a [f64],
    /// Row i of the list at `normals[i * n..i * n + columns]`, its norm at
    /// `norms[i]`; `working` lists the k working rows (their signs do not
    /// matter for `G p = 0`).
    pub(super) normals: &'a [f64],
    pub(super) norms: &'a [f64],
    pub(super) n: usize,
    pub(super) working: &'a [usize],
    pub(super) columns: usize,
    /// Relative rank tolerance of the QRs of G₂ and Aᵀ.
    pub(super) rank_tolerance: f64,
}

/// Whether the triangle face step costs fewer operations than factoring
/// the face matrix, for a `size`-row triangle, `columns` coordinates and
/// k working rows. The face matrix is `size × (columns − k)` and its QR
/// about `2 size² (columns − k)`, plus a pass over it for each reflector
/// that joined; this path factors the k × (columns − size) block outside
/// T twice and solves with T once per condition p₂ cannot absorb. So it
/// wins with few working rows (a posture face) and loses with many (a
/// three-row task level holding forty rows, whose face is tiny).
pub(super) fn pays(size: usize, columns: usize, k: usize) -> bool {
    let outside = columns - size;
    let rank = k.min(outside);
    let conditions = k - rank;
    let face = 2 * size * size * (columns - k) + size * columns;
    let triangle = 2 * k * outside * rank + 2 * outside * rank * rank + conditions * size * size + 2 * size * conditions * conditions;
    triangle < face
}

/// Buffers of the triangle face step for x ∈ Rⁿ (at most n working rows).
pub(super) struct TriangleFace {
    n: usize,
    /// G₂ with unit-norm rows of G (k × (columns − t), leading dimension
    /// n), then its pivoted QR.
    right: Vec<f64>,
    right_tau: Vec<f64>,
    right_permutation: Vec<usize>,
    /// G₁ (k × t, leading dimension n), then Q_G₂ᵀ G₁: its trailing rows
    /// are C.
    left: Vec<f64>,
    /// Aᵀ = T⁻ᵀ Cᵀ (t × k′, leading dimension n), then its pivoted QR.
    conditions: Vec<f64>,
    conditions_tau: Vec<f64>,
    conditions_permutation: Vec<usize>,
    /// Sᵀ, the transposed leading rows of G₂'s factor, then its QR.
    transposed: Vec<f64>,
    transposed_tau: Vec<f64>,
    transposed_permutation: Vec<usize>,
    /// Two vectors of length n.
    first: Vec<f64>,
    second: Vec<f64>,
}

impl TriangleFace {
    pub(super) fn new(n: usize) -> Self {
        let n = n.max(1);
        Self {
            n,
            right: vec![0.0; n * n],
            right_tau: vec![0.0; n],
            right_permutation: vec![0; n],
            left: vec![0.0; n * n],
            conditions: vec![0.0; n * n],
            conditions_tau: vec![0.0; n],
            conditions_permutation: vec![0; n],
            transposed: vec![0.0; n * n],
            transposed_tau: vec![0.0; n],
            transposed_permutation: vec![0; n],
            first: vec![0.0; n],
            second: vec![0.0; n],
        }
    }

    /// The face's step into `step[..columns]`. Returns false when a
    /// number is not finite (a T too close to singular): the caller then
    /// factors the face matrix.
    pub(super) fn solve(&mut self, input: &TriangleFaceInput, step: &mut [f64]) -> bool {
        let (t, columns, k) = (input.size, input.columns, input.working.len());
        debug_assert!(t <= columns && k <= self.n && columns <= self.n);
        let outside = columns - t;
        self.gather_normals(input);
        let stride = self.n;
        let rank = if outside > 0 && k > 0 {
            dense::householder_qr(
                &mut self.right,
                stride,
                k,
                outside,
                true,
                input.rank_tolerance,
                &mut self.right_permutation,
                &mut self.right_tau,
            )
        } else {
            0
        };
        // Q_G₂ᵀ G₁: rows `rank..k` are C = Wᵀ G₁.
        for column in 0..t {
            let target = &mut self.left[column * stride..column * stride + k];
            for reflector in 0..rank {
                let tail = &self.right[reflector * stride + reflector + 1..reflector * stride + k];
                dense::apply_reflector(tail, self.right_tau[reflector], &mut target[reflector..]);
            }
        }
        let (p1, p2) = step[..columns].split_at_mut(t);
        self.objective_part(input, rank, p1);
        // b = −G₁ p₁ (unit-norm rows), into `first`.
        for j in 0..k {
            let i = input.working[j];
            let row = &input.normals[i * input.n..i * input.n + t];
            self.first[j] = -dense::dot(row, p1) / input.norms[i];
        }
        p2.fill(0.0);
        if rank > 0 {
            self.outside_part(rank, k, outside, p2);
        }
        step[..columns].iter().all(|value| value.is_finite())
    }

    /// G₁ and G₂ of the working rows scaled to unit norm (so that one
    /// tolerance fits every row) into `left` and `right`.
    fn gather_normals(&mut self, input: &TriangleFaceInput) {
        let (t, columns, stride) = (input.size, input.columns, self.n);
        for (j, &i) in input.working.iter().enumerate() {
            let row = &input.normals[i * input.n..i * input.n + columns];
            let scale = 1.0 / input.norms[i];
            for (column, &value) in row[..t].iter().enumerate() {
                self.left[j + column * stride] = value * scale;
            }
            for (column, &value) in row[t..].iter().enumerate() {
                self.right[j + column * stride] = value * scale;
            }
        }
    }

    /// p₁ = T⁻¹ (r − P r), P the projection on the row space of
    /// A = C T⁻¹ (C in rows `rank..k` of `left`).
    fn objective_part(&mut self, input: &TriangleFaceInput, rank: usize, p1: &mut [f64]) {
        let (t, k, stride) = (input.size, input.working.len(), self.n);
        let conditions = k - rank;
        for condition in 0..conditions {
            let column = &mut self.conditions[condition * stride..condition * stride + t];
            for (entry, position) in column.iter_mut().zip(0..t) {
                *entry = self.left[rank + condition + position * stride];
            }
            solve_transposed(input, column);
        }
        p1.copy_from_slice(input.residual);
        if conditions > 0 {
            let largest = (0..conditions)
                .map(|c| dense::dot(&self.conditions[c * stride..c * stride + t], &self.conditions[c * stride..c * stride + t]))
                .fold(0.0, f64::max)
                .sqrt();
            let independent = dense::householder_qr(
                &mut self.conditions,
                stride,
                t,
                conditions,
                true,
                input.rank_tolerance * largest,
                &mut self.conditions_permutation,
                &mut self.conditions_tau,
            );
            // y = Q [0; (Qᵀ r)₂]: r without its part in A's row space.
            for reflector in 0..independent {
                let tail = &self.conditions[reflector * stride + reflector + 1..reflector * stride + t];
                dense::apply_reflector(tail, self.conditions_tau[reflector], &mut p1[reflector..]);
            }
            p1[..independent].fill(0.0);
            for reflector in (0..independent).rev() {
                let tail = &self.conditions[reflector * stride + reflector + 1..reflector * stride + t];
                dense::apply_reflector(tail, self.conditions_tau[reflector], &mut p1[reflector..]);
            }
        }
        solve_triangle(input, p1);
    }

    /// p₂, the least-norm solution of `G₂ p₂ = b` (b in `first`), from
    /// `G₂ Π = Q [S; 0]` (S = [R₁₁ R₁₂], `rank` rows): with `Sᵀ = Q_S R_S`,
    /// `Πᵀ p₂ = Q_S R_S⁻ᵀ (Qᵀ b)[..rank]`. The equations past `rank` hold
    /// already: they are C p₁ = 0.
    fn outside_part(&mut self, rank: usize, k: usize, outside: usize, p2: &mut [f64]) {
        let stride = self.n;
        let b = &mut self.first[..k];
        for reflector in 0..rank {
            let tail = &self.right[reflector * stride + reflector + 1..reflector * stride + k];
            dense::apply_reflector(tail, self.right_tau[reflector], &mut b[reflector..]);
        }
        for row in 0..rank {
            for column in 0..outside {
                self.transposed[column + row * stride] =
                    if column >= row { self.right[row + column * stride] } else { 0.0 };
            }
        }
        dense::householder_qr(
            &mut self.transposed,
            stride,
            outside,
            rank,
            false,
            0.0,
            &mut self.transposed_permutation,
            &mut self.transposed_tau,
        );
        let solution = &mut self.second[..outside];
        solution.fill(0.0);
        solution[..rank].copy_from_slice(&b[..rank]);
        dense::solve_upper_transposed(&self.transposed, stride, rank, &mut solution[..rank]);
        for reflector in (0..rank).rev() {
            let tail = &self.transposed[reflector * stride + reflector + 1..reflector * stride + outside];
            dense::apply_reflector(tail, self.transposed_tau[reflector], &mut solution[reflector..]);
        }
        for (position, &value) in solution.iter().enumerate() {
            p2[self.right_permutation[position]] = value;
        }
    }
}

/// `v ← T⁻ᵀ v`, by columns of T.
fn solve_transposed(input: &TriangleFaceInput, v: &mut [f64]) {
    // T is packed: its leading dimension is its size.
    let (t, stride, triangle) = (input.size, input.size, input.triangle);
    match input.shape {
        // Tᵀ is upper: from the last entry up, each against the column
        // of T below its diagonal.
        Triangle::Lower => {
            for row in (0..t).rev() {
                let column = &triangle[row * stride + row + 1..row * stride + t];
                v[row] = (v[row] - dense::dot(column, &v[row + 1..t])) / triangle[row * stride + row];
            }
        }
        Triangle::Upper => dense::solve_upper_transposed(triangle, stride, t, v),
    }
}

/// `v ← T⁻¹ v`, by columns of T.
fn solve_triangle(input: &TriangleFaceInput, v: &mut [f64]) {
    // T is packed: its leading dimension is its size.
    let (t, stride, triangle) = (input.size, input.size, input.triangle);
    match input.shape {
        Triangle::Lower => {
            for column in 0..t {
                v[column] /= triangle[column * stride + column];
                let value = v[column];
                let below = &triangle[column * stride + column + 1..column * stride + t];
                dense::axpy(-value, below, &mut v[column + 1..t]);
            }
        }
        Triangle::Upper => dense::solve_upper(triangle, stride, t, v),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hqp::active_set::test_stream as stream;
    use nalgebra::{DMatrix, DVector};

    /// The least-norm minimiser of ‖M p − r‖ over G p = 0 (G of full row
    /// rank), from an orthonormal basis N of G's null space (the
    /// eigenvectors of the projection I − Gᵀ(GGᵀ)⁻¹G for eigenvalue 1):
    /// p = N q, q the least-norm least-squares solution of M N q ≈ r.
    fn reference(m: &DMatrix<f64>, g: &DMatrix<f64>, r: &DVector<f64>) -> DVector<f64> {
        let columns = m.ncols();
        let identity = DMatrix::<f64>::identity(columns, columns);
        let projector = if g.nrows() == 0 {
            identity
        } else {
            let gram = (g * g.transpose()).cholesky().expect("G has full row rank");
            &identity - g.transpose() * gram.solve(g)
        };
        let eigen = projector.symmetric_eigen();
        let kept: Vec<usize> = (0..columns).filter(|&c| eigen.eigenvalues[c] > 0.5).collect();
        let null_space = DMatrix::from_fn(columns, kept.len(), |row, c| eigen.eigenvectors[(row, kept[c])]);
        let reduced = m * &null_space;
        let q = reduced.svd(true, true).solve(r, 1e-10).expect("an SVD with both factors");
        null_space * q
    }

    /// Random faces of every shape the cascade meets: G₂ tall, wide and
    /// square, of full rank or not (two working rows with the same part
    /// outside T), no working rows, no columns outside T, both triangles;
    /// the step agrees with the reference to 1e-10 and keeps G p = 0.
    #[test]
    fn the_step_is_the_least_norm_face_optimum() {
        let n = 12;
        let mut next = stream(7);
        let mut face = TriangleFace::new(n);
        let mut checked = 0;
        let cases = [
            (5, 8, 2, false),
            (5, 8, 3, false),
            (5, 8, 6, false),
            (6, 6, 3, false),
            (4, 9, 0, false),
            (7, 9, 5, false),
            (3, 10, 9, false),
            (8, 8, 0, false),
            (5, 9, 3, true),
            (4, 10, 5, true),
            (6, 9, 4, true),
        ];
        for (size, columns, k, dependent) in cases {
            for shape in [Triangle::Lower, Triangle::Upper] {
                let mut triangle = vec![0.0; size * size];
                for column in 0..size {
                    for row in 0..size {
                        let inside = match shape {
                            Triangle::Lower => row >= column,
                            Triangle::Upper => row <= column,
                        };
                        if inside {
                            triangle[row + column * size] = if row == column { 2.0 + next() } else { next() };
                        }
                    }
                }
                let mut normals: Vec<f64> = (0..n * n).map(|_| next()).collect();
                // Distinct list rows, not in order.
                let working: Vec<usize> = (0..k).map(|j| (5 * j + 1) % n).collect();
                if dependent {
                    let (from, to) = (working[0] * n, working[1] * n);
                    for column in size..columns {
                        normals[to + column] = normals[from + column];
                    }
                }
                let norms: Vec<f64> = (0..n).map(|i| normals[i * n..i * n + columns].iter().map(|v| v * v).sum::<f64>().sqrt()).collect();
                let residual: Vec<f64> = (0..size).map(|_| next()).collect();
                let input = TriangleFaceInput {
                    triangle: &triangle,
                    shape,
                    size,
                    residual: &residual,
                    normals: &normals,
                    norms: &norms,
                    n,
                    working: &working,
                    columns,
                    rank_tolerance: 1e-11,
                };
                let mut step = vec![0.0; columns];
                assert!(face.solve(&input, &mut step), "{size} {columns} {k} {dependent} {shape:?}");
                let m = DMatrix::from_fn(size, columns, |row, column| if column < size { triangle[row + column * size] } else { 0.0 });
                let g = DMatrix::from_fn(working.len(), columns, |j, column| normals[working[j] * n + column]);
                let expected = reference(&m, &g, &DVector::from_vec(residual.clone()));
                for column in 0..columns {
                    assert!((step[column] - expected[column]).abs() < 1e-10, "{size} {columns} {k} {shape:?}: {} against {}", step[column], expected[column]);
                }
                let on_face = &g * DVector::from_vec(step.clone());
                assert!(on_face.amax() < 1e-12, "G p = {on_face}");
                checked += 1;
            }
        }
        assert_eq!(checked, 2 * cases.len());
    }
}
