//! Input checks: the shapes of a level's arrays (at construction and before
//! every solve, against the shapes fixed at construction) and their values
//! (before every solve).

use super::{InputIssue, InputIssueKind, Level, LevelField};

/// Row counts of one level, fixed at construction.
#[derive(Clone, Copy, Debug)]
pub(super) struct LevelShape {
    pub(super) equality_rows: usize,
    pub(super) inequality_rows: usize,
}

impl LevelShape {
    /// The row counts a level's matrices give.
    pub(super) fn of(level: &Level) -> Self {
        Self {
            equality_rows: level.equality_matrix.nrows(),
            inequality_rows: level.inequality_matrix.nrows(),
        }
    }
}

/// An array whose shape (rows, columns) differs from the expected one.
#[derive(Clone, Copy, Debug)]
pub(super) struct ShapeMismatch {
    pub(super) field: LevelField,
    pub(super) expected: (usize, usize),
    pub(super) got: (usize, usize),
}

/// The first array of `level` (in the order of [`LevelField`]) whose shape
/// is not the one the row counts `shape` and x ∈ Rⁿ give.
pub(super) fn shape_mismatch(level: &Level, shape: LevelShape, n: usize) -> Option<ShapeMismatch> {
    let checks = [
        (
            LevelField::EqualityMatrix,
            level.equality_matrix.shape(),
            (shape.equality_rows, n),
        ),
        (
            LevelField::EqualityTarget,
            level.equality_target.shape(),
            (shape.equality_rows, 1),
        ),
        (
            LevelField::InequalityMatrix,
            level.inequality_matrix.shape(),
            (shape.inequality_rows, n),
        ),
        (
            LevelField::InequalityLower,
            level.inequality_lower.shape(),
            (shape.inequality_rows, 1),
        ),
        (
            LevelField::InequalityUpper,
            level.inequality_upper.shape(),
            (shape.inequality_rows, 1),
        ),
    ];
    checks
        .into_iter()
        .find(|&(_, got, expected)| got != expected)
        .map(|(field, got, expected)| ShapeMismatch {
            field,
            expected,
            got,
        })
}

/// The first bad input of a solve: a shape that changed since construction
/// (any level), else the first non-finite entry or invalid bound pair.
pub(super) fn first_issue(levels: &[Level], shapes: &[LevelShape], n: usize) -> Option<InputIssue> {
    for (index, (level, &shape)) in levels.iter().zip(shapes).enumerate() {
        if let Some(mismatch) = shape_mismatch(level, shape, n) {
            return Some(InputIssue {
                level: index,
                field: mismatch.field,
                row: 0,
                column: 0,
                kind: InputIssueKind::ShapeChanged,
            });
        }
    }
    levels
        .iter()
        .enumerate()
        .find_map(|(index, level)| value_issue(index, level))
}

/// The first NaN or infinity in a matrix or a target, NaN bound, or
/// invalid bound pair (`l = +∞`, `u = −∞`, `l > u`) of level `index`.
fn value_issue(index: usize, level: &Level) -> Option<InputIssue> {
    let non_finite = |field: LevelField, row: usize, column: usize| InputIssue {
        level: index,
        field,
        row,
        column,
        kind: InputIssueKind::NonFinite,
    };
    for (field, matrix) in [
        (LevelField::EqualityMatrix, &level.equality_matrix),
        (LevelField::InequalityMatrix, &level.inequality_matrix),
    ] {
        if all_finite(matrix.as_slice()) {
            continue;
        }
        if let Some(position) = matrix
            .as_slice()
            .iter()
            .position(|value| !value.is_finite())
        {
            let rows = matrix.nrows().max(1);
            return Some(non_finite(field, position % rows, position / rows));
        }
    }
    if let Some(row) = level
        .equality_target
        .iter()
        .position(|value| !value.is_finite())
    {
        return Some(non_finite(LevelField::EqualityTarget, row, 0));
    }
    for row in 0..level.inequality_lower.len() {
        let lower = level.inequality_lower[row];
        let upper = level.inequality_upper[row];
        if lower.is_nan() {
            return Some(non_finite(LevelField::InequalityLower, row, 0));
        }
        if upper.is_nan() {
            return Some(non_finite(LevelField::InequalityUpper, row, 0));
        }
        let invalid = |field| InputIssue {
            level: index,
            field,
            row,
            column: 0,
            kind: InputIssueKind::InvalidBounds,
        };
        if lower == f64::INFINITY {
            return Some(invalid(LevelField::InequalityLower));
        }
        if upper == f64::NEG_INFINITY || lower > upper {
            return Some(invalid(LevelField::InequalityUpper));
        }
    }
    None
}

/// Every entry finite, or (rarely) not proven so: a sum of the entries in
/// eight lanes (which vectorises, unlike a search that stops early) is
/// finite when every entry is, and NaN or infinite when one is not (an
/// infinity stays infinite or meets its opposite as NaN). A sum of finite
/// entries can overflow too, so `false` only sends the caller to search
/// the entries one by one.
fn all_finite(values: &[f64]) -> bool {
    let mut partial = [0.0; 8];
    let chunks = values.chunks_exact(8);
    let mut tail = 0.0;
    for value in chunks.remainder() {
        tail += value;
    }
    for chunk in chunks {
        for lane in 0..8 {
            partial[lane] += chunk[lane];
        }
    }
    (partial.iter().sum::<f64>() + tail).is_finite()
}

#[cfg(test)]
mod tests {
    use nalgebra::DVector;

    use super::super::{HierarchicalQp, HqpError, HqpSettings, HqpStatus};
    use super::*;

    #[test]
    fn a_sum_that_overflows_is_not_a_non_finite_entry() {
        let mut level = Level::new("task", 3, 1, 1);
        level.equality_matrix.fill(1e308);
        assert!(!all_finite(level.equality_matrix.as_slice()), "the lanes' sum overflows");
        assert!(value_issue(0, &level).is_none(), "every entry is finite");
        // An infinity and its opposite sum to NaN: still found, at its place.
        level.inequality_matrix[(0, 1)] = f64::INFINITY;
        level.inequality_matrix[(0, 2)] = f64::NEG_INFINITY;
        let issue = value_issue(0, &level).expect("an infinite entry is reported");
        assert_eq!((issue.field, issue.row, issue.column), (LevelField::InequalityMatrix, 0, 1));
        assert_eq!(issue.kind, InputIssueKind::NonFinite);
    }

    #[test]
    fn construction_and_solve_find_the_same_shape_error() {
        let mut level = Level::new("task", 3, 2, 1);
        level.equality_target = DVector::zeros(3);
        let error = HierarchicalQp::new(3, vec![level], HqpSettings::default())
            .err()
            .expect("a 3-entry target for 2 rows is rejected");
        match error {
            HqpError::ShapeMismatch {
                level,
                field,
                expected_rows,
                expected_columns,
                got_rows,
                got_columns,
                ..
            } => {
                assert_eq!((level, field), (0, LevelField::EqualityTarget));
                assert_eq!((expected_rows, expected_columns), (2, 1));
                assert_eq!((got_rows, got_columns), (3, 1));
            }
            other => panic!("expected a shape mismatch, got {other:?}"),
        }

        let levels = vec![Level::new("hard", 3, 1, 1), Level::new("task", 3, 2, 1)];
        let mut hqp = HierarchicalQp::new(3, levels, HqpSettings::default()).expect("valid shapes");
        hqp.level_mut(1).equality_target = DVector::zeros(3);
        assert_eq!(hqp.solve(), HqpStatus::ShapeChanged);
        let issue = hqp.input_issue().expect("the changed shape is reported");
        assert_eq!((issue.level, issue.field), (1, LevelField::EqualityTarget));
        assert_eq!(issue.kind, InputIssueKind::ShapeChanged);
    }
}
