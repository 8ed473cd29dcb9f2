//! What the QPs of one solve leave for the same QPs of the next solve:
//! between two control ticks the rows that bind rarely change.
//!
//! A QP is named by its context (the level index, or L for the final
//! minimum-norm level) and its solver. For each, the memory keeps a
//! [`RowHint`] per inequality row of every level: the row's state in the
//! final working set of the active-set solvers, or for Clarabel whether the
//! row was active at its answer. The primal active-set QP also keeps its
//! answer, near which its warm start looks for the new optimum. All of it
//! is sized at construction.

use nalgebra::DVector;

use super::active_set::{ActiveSet, Bound, Role, RowHint};
use super::validate::LevelShape;

/// Which solver a remembered QP belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum QpSolverKind {
    /// The dual active-set method (feasibility and minimum-norm QPs).
    Dual,
    /// The primal active-set method (least-squares QPs).
    Primal,
    /// Clarabel (any QP of the context; they share one working set).
    Clarabel,
}

impl QpSolverKind {
    const COUNT: usize = 3;

    fn offset(self) -> usize {
        match self {
            Self::Dual => 0,
            Self::Primal => 1,
            Self::Clarabel => 2,
        }
    }
}

/// The warm-start memory of every QP of the cascade.
pub(crate) struct WarmStart {
    /// Per QP (`COUNT · context + solver`), level and inequality row.
    rows: Vec<Vec<Vec<RowHint>>>,
    /// Per context: the primal QP's last answer (x-space, length n).
    points: Vec<DVector<f64>>,
    /// Per context: whether `points` holds an answer.
    has_point: Vec<bool>,
}

impl WarmStart {
    /// An empty memory for x ∈ Rⁿ, levels of the given shapes and one
    /// context per level plus the final minimum-norm level.
    pub(crate) fn new(n: usize, shapes: &[LevelShape]) -> Self {
        let contexts = shapes.len() + 1;
        Self {
            rows: (0..QpSolverKind::COUNT * contexts)
                .map(|_| {
                    shapes
                        .iter()
                        .map(|shape| vec![RowHint::Free; shape.inequality_rows])
                        .collect()
                })
                .collect(),
            points: (0..contexts).map(|_| DVector::zeros(n)).collect(),
            has_point: vec![false; contexts],
        }
    }

    fn slot(context: usize, solver: QpSolverKind) -> usize {
        QpSolverKind::COUNT * context + solver.offset()
    }

    /// The hints of one QP: per level, per inequality row.
    pub(crate) fn hints(&self, context: usize, solver: QpSolverKind) -> &[Vec<RowHint>] {
        &self.rows[Self::slot(context, solver)]
    }

    /// Stores the final working set of the last active-set solve as the
    /// hints of QP (`context`, `solver`); unlisted rows become free.
    pub(crate) fn remember_working_set(
        &mut self,
        context: usize,
        solver: QpSolverKind,
        active: &ActiveSet,
    ) {
        let hints = &mut self.rows[Self::slot(context, solver)];
        for level in hints.iter_mut() {
            level.fill(RowHint::Free);
        }
        for (i, row) in active.rows().iter().enumerate() {
            hints[row.level][row.row] = active.working_state(i);
        }
    }

    /// The Clarabel hints of a context, to overwrite level by level.
    pub(crate) fn clarabel_hints_mut(&mut self, context: usize) -> &mut [Vec<RowHint>] {
        &mut self.rows[Self::slot(context, QpSolverKind::Clarabel)]
    }

    /// The primal QP's last answer in this context, if there is one.
    pub(crate) fn point(&self, context: usize) -> Option<&[f64]> {
        self.has_point[context].then(|| self.points[context].as_slice())
    }

    /// Drops the primal QP's answer of this context (a solve that fails
    /// leaves no answer to start from).
    pub(crate) fn forget_point(&mut self, context: usize) {
        self.has_point[context] = false;
    }

    /// Stores the primal QP's answer of this context.
    pub(crate) fn remember_point(&mut self, context: usize, x: &DVector<f64>) {
        self.points[context].copy_from(x);
        self.has_point[context] = true;
    }
}

/// The hint of a row at a Clarabel answer: active at its lower bound if
/// the answer is near that one, else at its upper bound if near that one,
/// else free.
pub(crate) fn active_hint(near_lower: bool, near_upper: bool, role: Role) -> RowHint {
    if near_lower {
        RowHint::Active {
            role,
            bound: Bound::Lower,
        }
    } else if near_upper {
        RowHint::Active {
            role,
            bound: Bound::Upper,
        }
    } else {
        RowHint::Free
    }
}
