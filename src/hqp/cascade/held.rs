//! The held set: every solved level's inequality rows, kept inside their
//! bounds shifted by the level's optimal slack, and the row check that
//! decides whether a point meets them.

use nalgebra::DVector;

use super::{OwnRows, Problem};
use crate::hqp::sparse::SparseRows;
use crate::hqp::validate::LevelShape;
use crate::hqp::{dense, Level};

/// The held bounds of the solved levels and the norm of every inequality
/// row.
pub(crate) struct HeldRows {
    /// Held bounds `l − w*`, `u − w*` of each solved level's inequality rows.
    lower: Vec<DVector<f64>>,
    upper: Vec<DVector<f64>>,
    /// The held bounds widened by twice the row tolerance: the limits
    /// of the row check, fixed once a level is held (±∞ for a row that
    /// bounds nothing, which the check then skips).
    check_lower: Vec<Vec<f64>>,
    check_upper: Vec<Vec<f64>>,
    /// Levels `0..count` have their inequality rows in the held set.
    count: usize,
    /// Euclidean norm of every inequality row of every level.
    row_norms: Vec<Vec<f64>>,
    /// The nonzeros of every level's inequality rows.
    sparse: Vec<SparseRows>,
}

/// Counts of rows violated at a point.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Violations {
    /// Violated rows.
    pub(crate) total: usize,
    /// Violated rows that were not flagged yet.
    pub(crate) new: usize,
}

/// The row values a check takes at its point: each held level's rows
/// with a finite limit (the rows a QP lists), and the level's own rows.
pub(crate) struct CheckValues {
    /// Per held level, by row (rows without a finite limit are stale).
    pub(crate) held: Vec<Vec<f64>>,
    /// The level's own rows, when the check lists them.
    pub(crate) own: Vec<f64>,
}

impl CheckValues {
    /// Room for levels of the given shapes.
    pub(crate) fn new(shapes: &[LevelShape]) -> Self {
        let max_rows = shapes.iter().map(|s| s.inequality_rows).max().unwrap_or(0);
        Self {
            held: shapes.iter().map(|s| vec![0.0; s.inequality_rows]).collect(),
            own: vec![0.0; max_rows],
        }
    }
}

impl Violations {
    /// Counts a row that the check found `violated`, and flags it.
    fn count(&mut self, violated: bool, flag: &mut bool) {
        if violated {
            self.total += 1;
            if !*flag {
                *flag = true;
                self.new += 1;
            }
        }
    }
}

impl HeldRows {
    /// An empty held set for x ∈ Rⁿ and levels of the given shapes.
    pub(crate) fn new(n: usize, shapes: &[LevelShape]) -> Self {
        Self {
            lower: shapes
                .iter()
                .map(|s| DVector::zeros(s.inequality_rows))
                .collect(),
            upper: shapes
                .iter()
                .map(|s| DVector::zeros(s.inequality_rows))
                .collect(),
            check_lower: shapes.iter().map(|s| vec![0.0; s.inequality_rows]).collect(),
            check_upper: shapes.iter().map(|s| vec![0.0; s.inequality_rows]).collect(),
            count: 0,
            row_norms: shapes
                .iter()
                .map(|s| vec![0.0; s.inequality_rows])
                .collect(),
            sparse: shapes
                .iter()
                .map(|s| SparseRows::new(s.inequality_rows, n))
                .collect(),
        }
    }

    /// Empties the held set and gathers the inequality rows of `levels`
    /// (their nonzeros and norms).
    pub(crate) fn reset(&mut self, levels: &[Level]) {
        self.count = 0;
        for ((sparse, norms), level) in self.sparse.iter_mut().zip(&mut self.row_norms).zip(levels) {
            sparse.gather(&level.inequality_matrix, norms);
        }
    }

    /// The nonzeros of every level's inequality rows (as of the last
    /// [`reset`](Self::reset)).
    pub(crate) fn sparse(&self) -> &[SparseRows] {
        &self.sparse
    }

    /// Number of levels whose rows are held (`0..count`).
    pub(crate) fn count(&self) -> usize {
        self.count
    }

    /// ‖c‖ of inequality row `row` of level `level`.
    pub(crate) fn row_norm(&self, level: usize, row: usize) -> f64 {
        self.row_norms[level][row]
    }

    /// ‖c‖ of every inequality row of level `level`.
    pub(crate) fn row_norms(&self, level: usize) -> &[f64] {
        &self.row_norms[level]
    }

    /// The held bounds of row `row` of the held level `level`.
    pub(crate) fn held_bounds(&self, level: usize, row: usize) -> (f64, f64) {
        (self.lower[level][row], self.upper[level][row])
    }

    /// The bounds a QP of the level being solved meets for the rows of
    /// level `level_index`: held ones for a held level, else the level's own.
    pub(crate) fn bounds<'a>(
        &'a self,
        level_index: usize,
        level: &'a Level,
    ) -> (&'a DVector<f64>, &'a DVector<f64>) {
        if level_index < self.count {
            (&self.lower[level_index], &self.upper[level_index])
        } else {
            (&level.inequality_lower, &level.inequality_upper)
        }
    }

    /// Drops row `row` of the held level `level` from the held set: the
    /// basis now keeps it at its value (see `Freeze::shrink`), and a
    /// row no QP can move needs no bounds.
    pub(crate) fn release(&mut self, level: usize, row: usize) {
        self.lower[level][row] = f64::NEG_INFINITY;
        self.upper[level][row] = f64::INFINITY;
        self.check_lower[level][row] = f64::NEG_INFINITY;
        self.check_upper[level][row] = f64::INFINITY;
    }

    /// Records the slack of level `index` at x₀ (`point`) and adds its
    /// inequality rows to the held set. Returns (‖w*‖, whether the slack is
    /// zero within tolerance). `inequality_values`, when given, are the
    /// level's inequality row values at `point`; `values` is scratch of at
    /// least the level's row counts.
    pub(crate) fn hold(
        &mut self,
        level: &Level,
        index: usize,
        point: &DVector<f64>,
        tolerance: f64,
        inequality_values: Option<&[f64]>,
        values: &mut [f64],
    ) -> (f64, bool) {
        let n = point.len();
        let mut squared = 0.0;
        let mut met = true;
        let rows = level.equality_rows();
        if rows > 0 {
            dense::multiply(
                level.equality_matrix.as_slice(),
                rows,
                point.as_slice(),
                n,
                values,
                rows,
                rows,
                n,
                1,
            );
            for (row, &value) in values[..rows].iter().enumerate() {
                let target = level.equality_target[row];
                let residual = value - target;
                squared += residual * residual;
                met &= residual.abs() <= 2.0 * tolerance * target.abs().max(1.0);
            }
        }
        let rows = level.inequality_rows();
        if rows > 0 {
            let values = match inequality_values {
                Some(known) => known,
                None => {
                    self.sparse[index].multiply(point.as_slice(), values);
                    &values[..rows]
                }
            };
            for (row, &value) in values.iter().enumerate() {
                let lower = level.inequality_lower[row];
                let upper = level.inequality_upper[row];
                // w* such that l ≤ C x + w* ≤ u with the smallest |w*|.
                let slack = if value < lower {
                    lower - value
                } else if value > upper {
                    upper - value
                } else {
                    0.0
                };
                squared += slack * slack;
                met &= slack.abs() <= 2.0 * row_tolerance(tolerance, lower, upper);
                let (held_lower, held_upper) = (lower - slack, upper - slack);
                self.lower[index][row] = held_lower;
                self.upper[index][row] = held_upper;
                let margin = 2.0 * row_tolerance(tolerance, held_lower, held_upper);
                self.check_lower[index][row] = held_lower - margin;
                self.check_upper[index][row] = held_upper + margin;
            }
        }
        self.count = index + 1;
        (squared.sqrt(), met)
    }
}

impl Problem<'_> {
    /// Number of levels whose inequality rows enter a QP of this level:
    /// the held ones, plus the level itself unless `own` is `Skip`.
    pub(crate) fn listed_levels(&self, own: OwnRows) -> usize {
        if own == OwnRows::Skip {
            self.held.count()
        } else {
            self.index + 1
        }
    }

    /// Flags (in `flags`, per level and row) every active row of the
    /// listed levels that `x` violates by more than twice its row
    /// tolerance. QP rows are widened by one row tolerance, so QP answers
    /// do not trip this check through the solver's own round-off. The
    /// values it takes stay in `values`.
    pub(crate) fn flag_violations(
        &self,
        own: OwnRows,
        x: &DVector<f64>,
        flags: &mut [Vec<bool>],
        values: &mut CheckValues,
    ) -> Violations {
        let tolerance = self.settings.feasibility_tolerance;
        let mut result = Violations::default();
        let last = self.listed_levels(own);
        for (level_index, level) in self.levels.iter().enumerate().take(last) {
            let rows = level.inequality_rows();
            if rows == 0 {
                continue;
            }
            let sparse = &self.held.sparse[level_index];
            let flags = &mut flags[level_index];
            if level_index < self.held.count {
                let lowers = &self.held.check_lower[level_index];
                let uppers = &self.held.check_upper[level_index];
                let limits = lowers.iter().zip(uppers).zip(values.held[level_index].iter_mut());
                for (row, ((&lower, &upper), value)) in limits.enumerate() {
                    // No value, finite or not, is outside (−∞, ∞).
                    if lower == f64::NEG_INFINITY && upper == f64::INFINITY {
                        continue;
                    }
                    *value = sparse.row_dot(row, x.as_slice());
                    result.count(*value < lower || *value > upper, &mut flags[row]);
                }
                continue;
            }
            let (lower, upper) = (&level.inequality_lower, &level.inequality_upper);
            sparse.multiply(x.as_slice(), &mut values.own);
            for row in 0..rows {
                let value = values.own[row];
                let margin = 2.0 * row_tolerance(tolerance, lower[row], upper[row]);
                result.count(value < lower[row] - margin || value > upper[row] + margin, &mut flags[row]);
            }
        }
        result
    }
}

/// Round-off allowance of an inequality row: the feasibility tolerance,
/// relative to the row's bounds once they exceed 1 in magnitude (the
/// solver's residuals scale with the data).
pub(crate) fn row_tolerance(tolerance: f64, lower: f64, upper: f64) -> f64 {
    let mut scale: f64 = 1.0;
    if lower.is_finite() {
        scale = scale.max(lower.abs());
    }
    if upper.is_finite() {
        scale = scale.max(upper.abs());
    }
    tolerance * scale
}

/// A row with at least one finite bound constrains x.
pub(crate) fn is_active(lower: f64, upper: f64) -> bool {
    lower.is_finite() || upper.is_finite()
}
