//! The least-squares shortcut: a level's equality rows solved in the freedom
//! the levels above leave, by a rank-revealing QR, with no QP. The same
//! factorisation rotates Z (its leading `rank` columns span the row space of
//! `A Z`) and gives the QPs of the level their objective.

use nalgebra::DVector;

use super::pivoted_qr::PivotedQr;
use super::subspace::Subspace;
use crate::hqp::basis::Rotation;
use crate::hqp::{dense, HqpSettings, Level};

/// The factorisation of one level's projected equality rows and its
/// least-squares coordinates.
pub(crate) struct LeastSquares {
    n: usize,
    max_equality_rows: usize,
    /// The level's nonzero equality rows (the others cannot count as rank
    /// and only add a constant to the objective).
    listed: Vec<usize>,
    /// `b − A x₀` of every equality row, length `max_equality_rows`.
    residual: Vec<f64>,
    /// `(A Z)ᵀ` of the listed rows (one column each) and then its pivoted
    /// QR; its scratch (length max(n, `max_equality_rows`)) serves the
    /// solve too.
    qr: PivotedQr,
    /// QR of `R₁ᵀ` for rank-deficient least squares, leading dimension
    /// `max_equality_rows`.
    second_factor: Vec<f64>,
    second_permutation: Vec<usize>,
    second_tau: Vec<f64>,
    /// `Πᵀ (b − A x₀)` over the listed rows, length `max_equality_rows`.
    permuted_target: Vec<f64>,
    /// Least-squares coordinates y, length n.
    coordinates: Vec<f64>,
    /// Rank and freedom of the last [`solve`](Self::solve).
    rank: usize,
    freedom: usize,
}

impl LeastSquares {
    /// Buffers for x ∈ Rⁿ and levels of at most `max_equality_rows`
    /// equality rows.
    pub(crate) fn new(n: usize, max_equality_rows: usize) -> Self {
        let wide = n.max(max_equality_rows);
        Self {
            n,
            max_equality_rows,
            listed: Vec::with_capacity(max_equality_rows),
            residual: vec![0.0; max_equality_rows],
            qr: PivotedQr::new(n, max_equality_rows, wide),
            second_factor: vec![0.0; max_equality_rows * max_equality_rows],
            second_permutation: vec![0; max_equality_rows],
            second_tau: vec![0.0; max_equality_rows],
            permuted_target: vec![0.0; max_equality_rows],
            coordinates: vec![0.0; n],
            rank: 0,
            freedom: 0,
        }
    }

    /// Rank-revealing least squares of the level's equality rows in the
    /// freedom of `subspace`. Leaves the minimiser in `candidate` and keeps
    /// the factor for a QP objective, for the QPs' rotated basis
    /// ([`rotation`](Self::rotation)) and for the basis update
    /// ([`shrink_basis`](Self::shrink_basis)). Returns the numerical rank.
    pub(crate) fn solve(
        &mut self,
        level: &Level,
        subspace: &Subspace,
        settings: &HqpSettings,
        candidate: &mut DVector<f64>,
    ) -> usize {
        let freedom = subspace.freedom;
        let threshold = settings.rank_tolerance * self.list_rows(level);
        self.project(level, subspace);
        let rows = self.listed.len();
        let rank = self.qr.factorize(freedom, rows, threshold);
        self.rank = rank;
        self.freedom = freedom;
        for row in 0..rows {
            self.permuted_target[row] = self.residual[self.listed[self.qr.permutation[row]]];
        }
        self.solve_coordinates(rows, rank);
        // The candidate x₀ + Z Q [y; 0], without rotating Z.
        let (reflectors, scratch) = self.qr.rotation_and_scratch(rank);
        let rotated = &mut scratch[..freedom];
        rotated.fill(0.0);
        rotated[..rank].copy_from_slice(&self.coordinates[..rank]);
        reflectors.apply(rotated);
        candidate.copy_from(&subspace.point);
        subspace
            .basis
            .all()
            .add_combination(candidate.as_mut_slice(), rotated);
        rank
    }

    /// Forgets the last solve, for a level without equality rows: it has
    /// no reflectors (rank 0) for its QPs or its basis update.
    pub(crate) fn clear(&mut self) {
        self.listed.clear();
        self.rank = 0;
    }

    /// The last solve's reflectors, for a QP that works in the rotated
    /// basis (its leading `rank` columns span the row space of `A Z`, the
    /// rest its null space) without rotating the stored one.
    pub(crate) fn rotation(&self) -> Rotation<'_> {
        self.qr.rotation(self.rank)
    }

    /// Z replaced by the null space of `A Z` after a level (see
    /// [`PivotedQr::shrink_basis`]).
    pub(crate) fn shrink_basis(&mut self, subspace: &mut Subspace) {
        self.qr.shrink_basis(subspace, self.rank);
    }

    /// Lists the level's nonzero equality rows and returns the largest
    /// norm of its (unprojected) rows, the scale of its rank tolerance: a
    /// row that lies entirely in the span of higher levels projects to
    /// round-off noise, which must not count as rank however it compares
    /// with the other projected rows.
    fn list_rows(&mut self, level: &Level) -> f64 {
        let rows = level.equality_rows();
        let matrix = level.equality_matrix.as_slice();
        let norms = &mut self.qr.scratch[..rows];
        norms.fill(0.0);
        for column in matrix.chunks_exact(rows.max(1)).take(self.n) {
            for (norm, value) in norms.iter_mut().zip(column) {
                *norm += value * value;
            }
        }
        self.listed.clear();
        let mut largest: f64 = 0.0;
        for (row, &norm) in norms.iter().enumerate() {
            if norm > 0.0 {
                self.listed.push(row);
            }
            largest = largest.max(norm);
        }
        largest.sqrt()
    }

    /// `b − A x₀` into `residual` and `(A Z)ᵀ` of the listed rows into
    /// `factor`.
    fn project(&mut self, level: &Level, subspace: &Subspace) {
        let n = self.n;
        let rows = level.equality_rows();
        let freedom = subspace.freedom;
        let matrix = level.equality_matrix.as_slice();
        dense::multiply(
            matrix,
            rows,
            subspace.point.as_slice(),
            n,
            &mut self.residual,
            rows,
            rows,
            n,
            1,
        );
        for (value, target) in self.residual[..rows]
            .iter_mut()
            .zip(level.equality_target.iter())
        {
            *value = target - *value;
        }
        if subspace.basis_is_identity {
            // Z = I (nothing solved yet): A Z is A, skip the product.
            for (j, &row) in self.listed.iter().enumerate() {
                for column in 0..freedom {
                    self.qr.factor[column + j * n] = matrix[row + column * rows];
                }
            }
        } else {
            subspace
                .basis
                .all()
                .rows_times(matrix, rows, &self.listed, &mut self.qr.factor, n);
        }
    }

    /// The coordinates y of the least-squares point. `A Z = Π R₁ᵀ Q₁ᵀ`, so
    /// with y = Q₁ᵀ z the problem is `min ‖R₁ᵀ y − Πᵀ r‖`, R₁ᵀ lower
    /// trapezoidal of full column rank: a triangular solve when it is
    /// square, else a second QR.
    fn solve_coordinates(&mut self, rows: usize, rank: usize) {
        let n = self.n;
        let coordinates = &mut self.coordinates[..rank];
        if rank == rows {
            coordinates.copy_from_slice(&self.permuted_target[..rank]);
            dense::solve_upper_transposed(&self.qr.factor, n, rank, coordinates);
        } else if rank > 0 {
            let stride = self.max_equality_rows;
            for column in 0..rank {
                for row in 0..rows {
                    self.second_factor[row + column * stride] = if row >= column {
                        self.qr.factor[column + row * n]
                    } else {
                        0.0
                    };
                }
            }
            dense::householder_qr(
                &mut self.second_factor,
                stride,
                rows,
                rank,
                false,
                0.0,
                &mut self.second_permutation,
                &mut self.second_tau,
            );
            let work = &mut self.qr.scratch[..rows];
            work.copy_from_slice(&self.permuted_target[..rows]);
            for step in 0..rank {
                let tail = &self.second_factor[step * stride + step + 1..step * stride + rows];
                dense::apply_reflector(tail, self.second_tau[step], &mut work[step..]);
            }
            dense::solve_upper(&self.second_factor, stride, rank, work);
            coordinates.copy_from_slice(&work[..rank]);
        }
    }

    /// The minimum-norm point of `x₀ + Z z` into `candidate`: Z is
    /// orthonormal, so z = t = −Zᵀ x₀ (kept for
    /// [`write_minimum_norm_objective`](Self::write_minimum_norm_objective)).
    pub(crate) fn minimum_norm(&mut self, subspace: &Subspace, candidate: &mut DVector<f64>) {
        let freedom = subspace.freedom;
        let basis = subspace.basis.all();
        basis.transpose_times(subspace.point.as_slice(), &mut self.coordinates);
        for value in &mut self.coordinates[..freedom] {
            *value = -*value;
        }
        candidate.copy_from(&subspace.point);
        basis.add_combination(candidate.as_mut_slice(), &self.coordinates[..freedom]);
    }

    /// The minimum-norm point of `x₀ + Z Q₂ z` into `candidate`, where Z
    /// is the basis the last [`solve`](Self::solve) saw and Q₂ the
    /// null-space block of its reflectors, without forming Z Q₂: with
    /// u = Zᵀx₀, the coordinates are t = −(Qᵀu)[rank..] and the point is
    /// x₀ + Z Q [0; t]. Used after the last level, which needed no QP.
    pub(crate) fn minimum_norm_after_last(&mut self, subspace: &Subspace, candidate: &mut DVector<f64>) {
        let (rank, freedom) = (self.rank, self.freedom);
        let basis = subspace.basis.all();
        let (reflectors, scratch) = self.qr.rotation_and_scratch(rank);
        let work = &mut scratch[..freedom];
        basis.transpose_times(subspace.point.as_slice(), work);
        reflectors.apply_transpose(work);
        work[..rank].fill(0.0);
        for value in &mut work[rank..] {
            *value = -*value;
        }
        reflectors.apply(work);
        candidate.copy_from(&subspace.point);
        basis.add_combination(candidate.as_mut_slice(), work);
    }

    /// The level's least-squares objective (the level has `rows` equality
    /// rows of rank `rank`) in the current coordinates as `½‖M z − t‖²`
    /// with M = [T 0], T the `rank × rank` triangular factor of the last
    /// [`solve`](Self::solve) (constant terms dropped). `matrix` is M,
    /// `rank × columns` with leading dimension `rank`; `target` is t;
    /// `work` is scratch of at least `rows` entries.
    pub(crate) fn write_objective(
        &self,
        rows: usize,
        rank: usize,
        matrix: &mut [f64],
        target: &mut [f64],
        work: &mut [f64],
    ) {
        let n = self.n;
        let stride = self.max_equality_rows;
        matrix.fill(0.0);
        if rank == 0 {
            return;
        }
        if rank == rows {
            // ‖R₁ᵀ y − s‖ with R₁ᵀ lower triangular.
            for column in 0..rank {
                for row in column..rank {
                    matrix[row + column * rank] = self.qr.factor[column + row * n];
                }
            }
            target.copy_from_slice(&self.permuted_target[..rank]);
        } else {
            // R₁ᵀ = Q U (second factor): ‖R₁ᵀ y − s‖² = ‖U y − Qᵀ s‖² + const.
            for column in 0..rank {
                for row in 0..=column {
                    matrix[row + column * rank] = self.second_factor[row + column * stride];
                }
            }
            let work = &mut work[..rows];
            work.copy_from_slice(&self.permuted_target[..rows]);
            for step in 0..rank {
                let tail = &self.second_factor[step * stride + step + 1..step * stride + rows];
                dense::apply_reflector(tail, self.second_tau[step], &mut work[step..]);
            }
            target.copy_from_slice(&work[..rank]);
        }
    }

    /// `½‖x₀ + Z z‖²` as `½‖z − t‖²` over `columns` coordinates (Z
    /// orthonormal, constant dropped), with t from
    /// [`minimum_norm`](Self::minimum_norm). `matrix` is the
    /// `columns × columns` identity to fill.
    pub(crate) fn write_minimum_norm_objective(
        &self,
        columns: usize,
        matrix: &mut [f64],
        target: &mut [f64],
    ) {
        matrix.fill(0.0);
        for k in 0..columns {
            matrix[k + k * columns] = 1.0;
        }
        target.copy_from_slice(&self.coordinates[..columns]);
    }

    /// Number of listed (nonzero) equality rows of the last solve: the
    /// columns of [`factor`](Self::factor).
    pub(crate) fn rows(&self) -> usize {
        self.listed.len()
    }

    /// The pivoted QR factor of `(A Z)ᵀ` (leading dimension n).
    pub(crate) fn factor(&self) -> &[f64] {
        &self.qr.factor
    }

    /// `Πᵀ (b − A x₀)`.
    pub(crate) fn permuted_target(&self) -> &[f64] {
        &self.permuted_target
    }
}
