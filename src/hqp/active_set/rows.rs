//! The rows of one QP: their bounds and tolerances as the cascade lists
//! them, their states during a solve, their values and projected normals.

use super::row_state::{Role, RowHint, RowState};
use super::Space;
use crate::hqp::dense;

/// One inequality row of a QP.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Row {
    /// Level index and row index in that level.
    pub(crate) level: usize,
    pub(crate) row: usize,
    /// Bounds as the QP sees them (already widened where the cascade widens).
    pub(crate) lower: f64,
    pub(crate) upper: f64,
    pub(crate) role: Role,
    /// ‖c‖ of the unprojected row.
    pub(crate) norm: f64,
    /// Violations up to this much are accepted (row units).
    pub(crate) tolerance: f64,
    /// Violations up to this much pass
    /// [`ActiveSet::verify`](super::ActiveSet::verify) (row units).
    pub(crate) margin: f64,
    /// Distance to a bound within which a warm row counts as tight at the
    /// primal start (row units).
    pub(crate) tight: f64,
    /// Warm-start hint: the row's state in the final working set of the
    /// same QP in the previous solve (see
    /// [`working_state`](super::ActiveSet::working_state)).
    pub(crate) hint: RowHint,
    /// `c·x` at the QP's base point, when the caller has computed it
    /// already (the same product the solver would take).
    pub(crate) base_value: Option<f64>,
}

/// The listed rows of a QP, their states, values and projected normals.
pub(super) struct RowList {
    n: usize,
    pub(super) rows: Vec<Row>,
    /// (level, first list index, end list index) of consecutive rows of one
    /// level.
    segments: Vec<(usize, usize, usize)>,
    pub(super) state: Vec<RowState>,
    /// c·x of every row at the current point.
    pub(super) values: Vec<f64>,
    /// c·x of every row at the base point.
    pub(super) base_values: Vec<f64>,
    /// c·d of every row along the current x-space direction.
    pub(super) slopes: Vec<f64>,
    /// Projected normal Zᵀc of row i at `i * n`.
    pub(super) normals: Vec<f64>,
    pub(super) has_normal: Vec<bool>,
    /// ‖Zᵀc‖ once projected.
    pub(super) normal_norms: Vec<f64>,
    /// Scratch of length n.
    pub(super) row_scratch: Vec<f64>,
}

impl RowList {
    /// Room for `total_rows` rows from at most `levels` levels, over x ∈ Rⁿ.
    pub(super) fn new(n: usize, total_rows: usize, levels: usize) -> Self {
        Self {
            n,
            rows: Vec::with_capacity(total_rows),
            segments: Vec::with_capacity(levels),
            state: vec![RowState::Free; total_rows],
            values: vec![0.0; total_rows],
            base_values: vec![0.0; total_rows],
            slopes: vec![0.0; total_rows],
            normals: vec![0.0; total_rows * n],
            has_normal: vec![false; total_rows],
            normal_norms: vec![0.0; total_rows],
            row_scratch: vec![0.0; n],
        }
    }

    pub(super) fn clear(&mut self) {
        self.rows.clear();
        self.segments.clear();
    }

    /// Appends a row; rows of one level must be pushed consecutively and
    /// at most once each. Returns false if the list is full.
    pub(super) fn push(&mut self, row: Row) -> bool {
        if self.rows.len() == self.rows.capacity() {
            return false;
        }
        let index = self.rows.len();
        match self.segments.last_mut() {
            Some(segment) if segment.0 == row.level => segment.2 = index + 1,
            _ => {
                if self.segments.len() == self.segments.capacity() {
                    return false;
                }
                self.segments.push((row.level, index, index + 1));
            }
        }
        self.rows.push(row);
        true
    }

    /// `c_i · y` for every listed row, into `slopes` or `values`.
    pub(super) fn products(&mut self, space: &Space, y: &[f64], into_slopes: bool) {
        let out = if into_slopes {
            &mut self.slopes
        } else {
            &mut self.values
        };
        for &(level_index, start, end) in &self.segments {
            let sparse = &space.sparse[level_index];
            for (value, row) in out[start..end].iter_mut().zip(&self.rows[start..end]) {
                *value = sparse.row_dot(row.row, y);
            }
        }
    }

    /// `c_i · base` for every listed row into `values`, taking the values
    /// the rows bring where they have one.
    pub(super) fn products_at_base(&mut self, space: &Space) {
        for &(level_index, start, end) in &self.segments {
            let sparse = &space.sparse[level_index];
            for (value, row) in self.values[start..end].iter_mut().zip(&self.rows[start..end]) {
                *value = match row.base_value {
                    Some(known) => known,
                    None => sparse.row_dot(row.row, space.base),
                };
            }
        }
    }

    /// Computes the projected normal of row `i` if needed.
    pub(super) fn project(&mut self, space: &Space, i: usize) {
        if self.has_normal[i] {
            return;
        }
        let n = self.n;
        let row = self.rows[i];
        let (columns, values) = space.sparse[row.level].row(row.row);
        let out = &mut self.normals[i * n..i * n + space.columns];
        space.basis.transpose_times_sparse(columns, values, out);
        self.normal_norms[i] = dense::dot(out, out).sqrt();
        self.has_normal[i] = true;
    }

    /// Rows set aside at a degenerate vertex take part again once the
    /// working (active) set shrinks: their normals may no longer depend on
    /// it.
    pub(super) fn restore_ignored(&mut self) {
        for state in self.state[..self.rows.len()].iter_mut() {
            if *state == RowState::Ignored {
                *state = RowState::Free;
            }
        }
    }

    /// Row `i`'s state in the final working set, as the next solve's hint.
    pub(super) fn hint(&self, i: usize) -> RowHint {
        match self.state[i] {
            RowState::Active(bound) => RowHint::Active {
                role: self.rows[i].role,
                bound,
            },
            RowState::Free | RowState::Ignored => RowHint::Free,
        }
    }
}
