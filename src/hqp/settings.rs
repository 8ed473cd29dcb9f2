//! Numerical settings of the cascade.

use super::HqpError;

/// Numerical settings of the cascade.
#[derive(Clone, Debug)]
pub struct HqpSettings {
    /// A projected equality direction counts as independent if its pivot is
    /// above this fraction of the level's largest row norm (dimensionless,
    /// in (0, 1)). Default 1e-9.
    pub rank_tolerance: f64,
    /// Round-off allowance of a row, in the row's units, relative to
    /// `max(1, |bounds|)` (or `max(1, |b|)` for equalities): held rows may be
    /// exceeded by about twice this, and a row within twice this counts as
    /// met (see the module docs). Default 1e-7.
    pub feasibility_tolerance: f64,
    /// Weight ε of the final `½ ε ‖x‖²` level that picks the minimum-norm x
    /// among all lexicographic optima. It is a strict level of its own, so
    /// any ε > 0 gives the same x; 0 switches it off (x is then the first
    /// optimum the cascade found). Default 1e-6.
    pub regularization: f64,
    /// Iteration limit of each Clarabel solve. Default 100.
    pub max_iterations: u32,
    /// Clarabel's gap (absolute and relative) and feasibility tolerance.
    /// Default 1e-9.
    pub solver_tolerance: f64,
}

impl Default for HqpSettings {
    fn default() -> Self {
        Self {
            rank_tolerance: 1e-9,
            feasibility_tolerance: 1e-7,
            regularization: 1e-6,
            max_iterations: 100,
            solver_tolerance: 1e-9,
        }
    }
}

impl HqpSettings {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), HqpError> {
        let bad = |field: &'static str, value: f64, reason: &'static str| {
            Err(HqpError::InvalidSetting {
                field,
                value,
                reason,
            })
        };
        if !(self.rank_tolerance > 0.0 && self.rank_tolerance < 1.0) {
            return bad("rank_tolerance", self.rank_tolerance, "must lie in (0, 1)");
        }
        if !(self.feasibility_tolerance > 0.0 && self.feasibility_tolerance.is_finite()) {
            return bad(
                "feasibility_tolerance",
                self.feasibility_tolerance,
                "must be positive and finite",
            );
        }
        if !(self.regularization >= 0.0 && self.regularization.is_finite()) {
            return bad(
                "regularization",
                self.regularization,
                "must be nonnegative and finite",
            );
        }
        if self.max_iterations == 0 {
            return bad(
                "max_iterations",
                f64::from(self.max_iterations),
                "must be at least 1",
            );
        }
        if !(self.solver_tolerance > 0.0 && self.solver_tolerance < 1.0) {
            return bad(
                "solver_tolerance",
                self.solver_tolerance,
                "must lie in (0, 1)",
            );
        }
        Ok(())
    }
}
