//! What a row is to a QP (hard or soft) and where it stands in a solve.

/// How a row enters a QP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Role {
    /// `l ≤ c·x ≤ u` must hold.
    Hard,
    /// Elastic: `l ≤ c·x + w ≤ u` with `½ w²` in the objective (primal
    /// solver only).
    Soft,
}

/// Which bound of an inequality row `l ≤ c·x ≤ u` a working row holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Bound {
    /// `c·x ≥ l`.
    Lower,
    /// `c·x ≤ u`.
    Upper,
}

/// State of a listed row during one solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum RowState {
    /// Not in the working set.
    Free,
    /// In the working set at this bound: a hard row held there, or a soft
    /// row whose slack is active there (the row's [`Role`] says which).
    Active(Bound),
    /// Set aside for the rest of a solve: a row that could not join the
    /// working set because its normal depends on the working rows (a
    /// degenerate vertex) while it is met within its margin.
    /// [`ActiveSet::verify`](super::ActiveSet::verify) still checks it.
    Ignored,
}

/// What a warm start knows of a row: its state in the final working set of
/// the same QP in the previous solve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) enum RowHint {
    /// Not in the working set (or no previous solve).
    #[default]
    Free,
    /// In the working set at `bound`, with the role the row had then.
    Active { role: Role, bound: Bound },
}
