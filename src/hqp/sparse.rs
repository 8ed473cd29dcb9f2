//! The nonzero entries of a level's inequality rows, gathered once per
//! solve: the hard level's friction rows have two, its joint-limit rows
//! one, and a task's rows none in the force columns, so the row values
//! `C x`, taken at every level and every active-set step, and the
//! projected normals `Zᵀc` cost what the rows hold rather than m × n.

use nalgebra::DMatrix;

/// Row-wise nonzeros of one matrix; row r's entries are at
/// `r * n .. r * n + lengths[r]` of `columns` and `values`.
pub(crate) struct SparseRows {
    n: usize,
    lengths: Vec<usize>,
    columns: Vec<usize>,
    values: Vec<f64>,
    /// Nonzeros in all: the sum of `lengths`.
    nonzeros: usize,
}

impl SparseRows {
    /// Room for a `rows × n` matrix.
    pub(crate) fn new(rows: usize, n: usize) -> Self {
        Self {
            n,
            lengths: vec![0; rows],
            columns: vec![0; rows * n],
            values: vec![0.0; rows * n],
            nonzeros: 0,
        }
    }

    /// Gathers the nonzeros of `matrix` (its shape as at construction) and
    /// writes the Euclidean norm of every row into `norms`. A level's
    /// sparsity changes only with the contact set, so the values are read
    /// again at the last gather's places first: if every one of them is
    /// still nonzero and the matrix holds no more nonzeros than there are
    /// places, the pattern is the same and nothing else needs reading.
    pub(crate) fn gather(&mut self, matrix: &DMatrix<f64>, norms: &mut [f64]) {
        let rows = matrix.nrows();
        if rows == 0 {
            self.lengths.fill(0);
            self.nonzeros = 0;
            return;
        }
        let nonzeros = matrix.as_slice().iter().filter(|&&value| value != 0.0).count();
        if nonzeros != self.nonzeros || !self.refill_values(matrix, norms) {
            self.gather_all(matrix, norms);
        }
    }

    /// The values at the known places, row by row (each row's entries in
    /// column order, as [`gather_all`](Self::gather_all) leaves them), and
    /// their norms. False when one of them is now zero (the pattern changed).
    fn refill_values(&mut self, matrix: &DMatrix<f64>, norms: &mut [f64]) -> bool {
        let n = self.n;
        let rows = matrix.nrows();
        let entries = matrix.as_slice();
        let mut all_nonzero = true;
        for (row, norm) in norms.iter_mut().enumerate().take(rows) {
            let start = row * n;
            let end = start + self.lengths[row];
            let mut sum = 0.0;
            for (value, &column) in self.values[start..end].iter_mut().zip(&self.columns[start..end]) {
                *value = entries[column * rows + row];
                all_nonzero &= *value != 0.0;
                sum += *value * *value;
            }
            *norm = sum.sqrt();
        }
        all_nonzero
    }

    /// Every nonzero of `matrix`, its columns and the row norms.
    fn gather_all(&mut self, matrix: &DMatrix<f64>, norms: &mut [f64]) {
        let n = self.n;
        let rows = matrix.nrows();
        self.lengths.fill(0);
        norms.fill(0.0);
        for (column, entries) in matrix.as_slice().chunks_exact(rows).enumerate() {
            for (row, &value) in entries.iter().enumerate() {
                if value != 0.0 {
                    let slot = row * n + self.lengths[row];
                    self.columns[slot] = column;
                    self.values[slot] = value;
                    self.lengths[row] += 1;
                    norms[row] += value * value;
                }
            }
        }
        for norm in norms.iter_mut() {
            *norm = norm.sqrt();
        }
        self.nonzeros = self.lengths.iter().sum();
    }

    /// Columns and values of the nonzeros of row `row`.
    #[inline]
    pub(crate) fn row(&self, row: usize) -> (&[usize], &[f64]) {
        let start = row * self.n;
        let end = start + self.lengths[row];
        (&self.columns[start..end], &self.values[start..end])
    }

    /// `c · x` of row `row`.
    #[inline]
    pub(crate) fn row_dot(&self, row: usize, x: &[f64]) -> f64 {
        let (columns, values) = self.row(row);
        // Most rows are short (a friction row has two entries, a joint
        // limit one): the same sums as below, without the chunked loop's
        // set-up. `0.0 + …` is kept: it turns a −0 product into +0 there too.
        match (columns, values) {
            ([], []) => return 0.0,
            ([c0], [v0]) => return 0.0 + (0.0 + v0 * x[*c0]),
            ([c0, c1], [v0, v1]) => return 0.0 + ((0.0 + v0 * x[*c0]) + v1 * x[*c1]),
            _ => {}
        }
        // Four partial sums: a dense row (a torque limit) is not one long
        // chain of dependent additions.
        let mut partial = [0.0; 4];
        let column_chunks = columns.chunks_exact(4);
        let value_chunks = values.chunks_exact(4);
        let mut tail = 0.0;
        for (&column, &value) in column_chunks.remainder().iter().zip(value_chunks.remainder()) {
            tail += value * x[column];
        }
        for (c, v) in column_chunks.zip(value_chunks) {
            for lane in 0..4 {
                partial[lane] += v[lane] * x[c[lane]];
            }
        }
        (partial[0] + partial[2]) + (partial[1] + partial[3]) + tail
    }

    /// `out[r] = c_r · x` for every row.
    pub(crate) fn multiply(&self, x: &[f64], out: &mut [f64]) {
        for (row, value) in out.iter_mut().enumerate().take(self.lengths.len()) {
            *value = self.row_dot(row, x);
        }
    }
}


#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    /// Rows, values and norms as a fresh gather of `matrix` gives them.
    fn expected(matrix: &DMatrix<f64>) -> Vec<(Vec<usize>, Vec<f64>, f64)> {
        (0..matrix.nrows())
            .map(|row| {
                let columns: Vec<usize> = (0..matrix.ncols()).filter(|&c| matrix[(row, c)] != 0.0).collect();
                let values: Vec<f64> = columns.iter().map(|&c| matrix[(row, c)]).collect();
                let norm = values.iter().map(|v| v * v).sum::<f64>().sqrt();
                (columns, values, norm)
            })
            .collect()
    }

    fn check(sparse: &mut SparseRows, matrix: &DMatrix<f64>) {
        let mut norms = vec![0.0; matrix.nrows()];
        sparse.gather(matrix, &mut norms);
        for (row, (columns, values, norm)) in expected(matrix).into_iter().enumerate() {
            let (got_columns, got_values) = sparse.row(row);
            assert_eq!(got_columns, &columns[..], "row {row}");
            assert_eq!(got_values, &values[..], "row {row}");
            assert_eq!(norms[row], norm, "row {row}");
        }
    }

    #[test]
    fn an_all_zero_first_matrix_then_nonzeros() {
        // The empty start matches an all-zero matrix: no stale entries.
        let (rows, n) = (3, 5);
        let mut matrix = DMatrix::zeros(rows, n);
        let mut sparse = SparseRows::new(rows, n);
        check(&mut sparse, &matrix);
        matrix[(2, 4)] = -1.5;
        check(&mut sparse, &matrix);
    }

    #[test]
    fn gather_follows_values_and_pattern_changes() {
        // 70 columns: the pattern spans two words per row.
        let (rows, n) = (5, 70);
        let mut matrix = DMatrix::from_fn(rows, n, |r, c| if (r + c) % 3 == 0 { (r * n + c) as f64 + 0.5 } else { 0.0 });
        let mut sparse = SparseRows::new(rows, n);
        check(&mut sparse, &matrix);
        // Same pattern, new values: the refill path.
        matrix.iter_mut().for_each(|v| *v *= -2.0);
        check(&mut sparse, &matrix);
        // A zero becomes nonzero past column 64, a nonzero becomes zero.
        matrix[(1, 66)] = 4.0;
        matrix[(0, 0)] = 0.0;
        check(&mut sparse, &matrix);
        // A negative zero counts as zero.
        matrix[(1, 66)] = -0.0;
        check(&mut sparse, &matrix);
        let mut out = vec![0.0; rows];
        let x: Vec<f64> = (0..n).map(|c| c as f64).collect();
        sparse.multiply(&x, &mut out);
        let dense = &matrix * DVector::from_vec(x);
        for row in 0..rows {
            assert!((out[row] - dense[row]).abs() <= 1e-9 * dense[row].abs().max(1.0));
        }
    }
}
