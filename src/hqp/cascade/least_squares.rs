//! The least-squares shortcut: a level's equality rows solved in the freedom
//! the levels above leave, by a rank-revealing QR, with no QP. The same
//! factorisation rotates Z (its leading `rank` columns span the row space of
//! `A Z`) and gives the QPs of the level their objective.

use nalgebra::DVector;

use super::subspace::Subspace;
use crate::hqp::{dense, HqpSettings, Level};

/// The factorisation of one level's projected equality rows and its
/// least-squares coordinates.
pub(crate) struct LeastSquares {
    n: usize,
    max_equality_rows: usize,
    /// `b − A x₀`, length `max_equality_rows`.
    residual: Vec<f64>,
    /// `A Z`, column-major with leading dimension `max_equality_rows`.
    projected: Vec<f64>,
    /// `(A Z)ᵀ` and then its pivoted QR, leading dimension n.
    factor: Vec<f64>,
    permutation: Vec<usize>,
    tau: Vec<f64>,
    /// QR of `R₁ᵀ` for rank-deficient least squares, leading dimension
    /// `max_equality_rows`.
    second_factor: Vec<f64>,
    second_permutation: Vec<usize>,
    second_tau: Vec<f64>,
    /// `Πᵀ (b − A x₀)`, length `max_equality_rows`.
    permuted_target: Vec<f64>,
    /// Least-squares coordinates y, length n.
    coordinates: Vec<f64>,
    /// Scratch of length max(n, `max_equality_rows`).
    scratch: Vec<f64>,
}

impl LeastSquares {
    /// Buffers for x ∈ Rⁿ and levels of at most `max_equality_rows`
    /// equality rows.
    pub(crate) fn new(n: usize, max_equality_rows: usize) -> Self {
        Self {
            n,
            max_equality_rows,
            residual: vec![0.0; max_equality_rows],
            projected: vec![0.0; max_equality_rows * n],
            factor: vec![0.0; n * max_equality_rows],
            permutation: vec![0; max_equality_rows],
            tau: vec![0.0; n.max(max_equality_rows)],
            second_factor: vec![0.0; max_equality_rows * max_equality_rows],
            second_permutation: vec![0; max_equality_rows],
            second_tau: vec![0.0; max_equality_rows],
            permuted_target: vec![0.0; max_equality_rows],
            coordinates: vec![0.0; n],
            scratch: vec![0.0; n.max(max_equality_rows)],
        }
    }

    /// Rank-revealing least squares of the level's equality rows in the
    /// freedom of `subspace`. Leaves the minimiser in `candidate`, rotates
    /// the basis (leading `rank` columns = row space of `A Z`) and keeps
    /// the factor for a QP objective. Returns the numerical rank.
    pub(crate) fn solve(
        &mut self,
        level: &Level,
        subspace: &mut Subspace,
        settings: &HqpSettings,
        candidate: &mut DVector<f64>,
    ) -> usize {
        let n = self.n;
        let rows = level.equality_rows();
        let freedom = subspace.freedom;
        self.project(level, subspace);
        let threshold = settings.rank_tolerance * self.largest_row_norm(level);
        let rank = dense::householder_qr(
            &mut self.factor,
            n,
            freedom,
            rows,
            true,
            threshold,
            &mut self.permutation,
            &mut self.tau,
        );
        subspace.basis_is_identity &= rank == 0;
        dense::apply_reflectors_right(
            subspace.basis.as_mut_slice(),
            n,
            n,
            freedom,
            &self.factor,
            n,
            &self.tau,
            rank,
            &mut self.scratch,
        );
        for row in 0..rows {
            self.permuted_target[row] = self.residual[self.permutation[row]];
        }
        self.solve_coordinates(rows, rank);
        candidate.copy_from(&subspace.point);
        dense::add_columns(
            candidate.as_mut_slice(),
            subspace.basis.as_slice(),
            n,
            0,
            &self.coordinates[..rank],
        );
        rank
    }

    /// `b − A x₀` into `residual` and `(A Z)ᵀ` into `factor`.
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
            for row in 0..rows {
                for column in 0..freedom {
                    self.factor[column + row * n] = matrix[row + column * rows];
                }
            }
        } else {
            let projected_stride = self.max_equality_rows;
            dense::multiply(
                matrix,
                rows,
                subspace.basis.as_slice(),
                n,
                &mut self.projected,
                projected_stride,
                rows,
                n,
                freedom,
            );
            for row in 0..rows {
                for column in 0..freedom {
                    self.factor[column + row * n] = self.projected[row + column * projected_stride];
                }
            }
        }
    }

    /// The largest norm of the level's unprojected equality rows, the scale
    /// of its rank tolerance: a row that lies entirely in the span of
    /// higher levels projects to round-off noise, which must not count as
    /// rank however it compares with the other projected rows.
    fn largest_row_norm(&mut self, level: &Level) -> f64 {
        let rows = level.equality_rows();
        let matrix = level.equality_matrix.as_slice();
        self.scratch[..rows].fill(0.0);
        for column in 0..self.n {
            for (norm, value) in self.scratch[..rows]
                .iter_mut()
                .zip(&matrix[column * rows..(column + 1) * rows])
            {
                *norm += value * value;
            }
        }
        self.scratch[..rows]
            .iter()
            .fold(0.0_f64, |a, &b| a.max(b))
            .sqrt()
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
            dense::solve_upper_transposed(&self.factor, n, rank, coordinates);
        } else if rank > 0 {
            let stride = self.max_equality_rows;
            for column in 0..rank {
                for row in 0..rows {
                    self.second_factor[row + column * stride] = if row >= column {
                        self.factor[column + row * n]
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
            let work = &mut self.scratch[..rows];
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
        let n = self.n;
        let freedom = subspace.freedom;
        let basis = subspace.basis.as_slice();
        for column in 0..freedom {
            self.coordinates[column] = -dense::dot(
                &basis[column * n..(column + 1) * n],
                subspace.point.as_slice(),
            );
        }
        candidate.copy_from(&subspace.point);
        dense::add_columns(
            candidate.as_mut_slice(),
            basis,
            n,
            0,
            &self.coordinates[..freedom],
        );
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
                    matrix[row + column * rank] = self.factor[column + row * n];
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

    /// The pivoted QR factor of `(A Z)ᵀ` (leading dimension n).
    pub(crate) fn factor(&self) -> &[f64] {
        &self.factor
    }

    /// `Πᵀ (b − A x₀)`.
    pub(crate) fn permuted_target(&self) -> &[f64] {
        &self.permuted_target
    }
}
