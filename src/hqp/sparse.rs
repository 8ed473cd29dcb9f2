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
}

impl SparseRows {
    /// Room for a `rows × n` matrix.
    pub(crate) fn new(rows: usize, n: usize) -> Self {
        Self {
            n,
            lengths: vec![0; rows],
            columns: vec![0; rows * n],
            values: vec![0.0; rows * n],
        }
    }

    /// Gathers the nonzeros of `matrix` (its shape as at construction) and
    /// writes the Euclidean norm of every row into `norms`.
    pub(crate) fn gather(&mut self, matrix: &DMatrix<f64>, norms: &mut [f64]) {
        let n = self.n;
        let rows = matrix.nrows();
        self.lengths.fill(0);
        norms.fill(0.0);
        if rows == 0 {
            return;
        }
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
