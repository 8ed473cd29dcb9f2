//! Errors at construction and bad inputs found per solve.

/// Which array of a [`Level`](super::Level) an [`InputIssue`] is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LevelField {
    /// [`Level::equality_matrix`](super::Level::equality_matrix).
    EqualityMatrix,
    /// [`Level::equality_target`](super::Level::equality_target).
    EqualityTarget,
    /// [`Level::inequality_matrix`](super::Level::inequality_matrix).
    InequalityMatrix,
    /// [`Level::inequality_lower`](super::Level::inequality_lower).
    InequalityLower,
    /// [`Level::inequality_upper`](super::Level::inequality_upper).
    InequalityUpper,
}

/// What is wrong with an input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputIssueKind {
    /// A NaN, or an infinity where only finite values are allowed.
    NonFinite,
    /// `l > u`, `l = +∞` or `u = −∞`.
    InvalidBounds,
    /// The array's shape differs from the one given at construction.
    ShapeChanged,
}

/// The first bad input found by the last [`HierarchicalQp::solve`](super::HierarchicalQp::solve).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InputIssue {
    /// Level index.
    pub level: usize,
    /// Offending array.
    pub field: LevelField,
    /// Row of the offending entry (0 for shape changes).
    pub row: usize,
    /// Column of the offending entry (0 for vectors and shape changes).
    pub column: usize,
    /// What is wrong.
    pub kind: InputIssueKind,
}

/// Errors at construction.
#[derive(thiserror::Error, Debug)]
pub enum HqpError {
    /// A setting is out of range.
    #[error("invalid setting {field} = {value}: {reason}")]
    InvalidSetting {
        /// Field name in [`HqpSettings`](super::HqpSettings).
        field: &'static str,
        /// Offending value.
        value: f64,
        /// Allowed range.
        reason: &'static str,
    },
    /// n = 0.
    #[error("the decision vector must have at least one entry (n = 0)")]
    EmptyDecisionVector,
    /// A level's array does not have the shape its row counts and n imply.
    #[error(
        "level {level} ({name}): {field:?} is {got_rows}×{got_columns}, \
         expected {expected_rows}×{expected_columns}"
    )]
    ShapeMismatch {
        /// Level index.
        level: usize,
        /// Level name.
        name: String,
        /// Offending array.
        field: LevelField,
        /// Expected rows.
        expected_rows: usize,
        /// Expected columns (1 for vectors).
        expected_columns: usize,
        /// Actual rows.
        got_rows: usize,
        /// Actual columns (1 for vectors).
        got_columns: usize,
    },
}
