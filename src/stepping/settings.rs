//! Tuning of the stepping machine, with its validation.

use serde::{Deserialize, Serialize};

use super::LIFT_HEIGHT_TOLERANCE;

/// Height tolerance actually used for a given step height, m.
pub(super) fn lift_tolerance(step_height: f64) -> f64 {
    LIFT_HEIGHT_TOLERANCE.min(0.25 * step_height)
}

/// Errors of the stepping machine's configuration.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SteppingError {
    /// A setting is out of its valid range.
    #[error("invalid stepping setting {name} = {value}: {reason}")]
    InvalidSetting {
        /// Field name in [`SteppingSettings`].
        name: &'static str,
        /// Value given.
        value: f64,
        /// What the valid range is.
        reason: &'static str,
    },
}

/// Tuning of the stepping machine.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SteppingSettings {
    /// Height of the intermediate swing target above the ground, m (0.05).
    pub step_height: f64,
    /// Sole normal force that counts as touchdown, N (100; the caller may
    /// prefer a fraction of m·g, e.g. 0.15·m·g).
    pub touchdown_force: f64,
    /// While landing, a sole at most this high above the ground counts as
    /// touched down even without force, m (0.003).
    pub touchdown_height: f64,
    /// Touchdown is not accepted until this long after lift-off, s (0.1), so
    /// the force and height readings right after lift-off are ignored.
    pub min_lift_time: f64,
    /// Minimum double-support duration before another step may start, s
    /// (0.2); counted from the last touchdown, or from the first update.
    pub min_double_support_time: f64,
    /// Minimum lateral distance between the sole frames (in the stance
    /// sole's frame), m (0.16), so the feet do not collide.
    pub min_foot_separation: f64,
    /// Maximum horizontal distance from the stance sole frame to the swing
    /// target, m (0.40).
    pub max_step_length: f64,
    /// How far outside the support polygon ξ must be to trigger a step, m
    /// (0.0), measured with [`crate::balance::ConvexPolygon::signed_distance`].
    pub exit_margin: f64,
    /// How far ahead the swing-foot choice predicts ξ with eq. (12), s
    /// (0.2, about the lift-off-to-touchdown time of a step). 0 compares
    /// the feet on ξ as it is now.
    pub capture_horizon: f64,
    /// Most the swing sole's heading turns in one step, rad (0.5; 0 keeps
    /// every sole at the heading it has, the paper's steps). See
    /// [`super::landing_turn`].
    pub max_step_turn: f64,
    /// Headings of ξ within this of the stance sole's forward axis do not
    /// turn the step, rad (0.35, 20°), so a walk straight ahead stays
    /// straight.
    pub turn_dead_band: f64,
    /// A swing sole still below step height this long after lift-off is
    /// sent down anyway, s (0.5, about five times a lift here): a leg that
    /// cannot lift in time lands where it can instead of holding the
    /// machine in its lift phase.
    pub max_lift_time: f64,
    /// Return to the nominal stance once at rest (`None`, the paper's
    /// machine: the robot stays in whatever stance its steps left).
    pub recenter: Option<super::RecenterSettings>,
}

impl Default for SteppingSettings {
    fn default() -> Self {
        Self {
            step_height: 0.05,
            touchdown_force: 100.0,
            touchdown_height: 0.003,
            min_lift_time: 0.1,
            min_double_support_time: 0.2,
            min_foot_separation: 0.16,
            max_step_length: 0.40,
            exit_margin: 0.0,
            capture_horizon: 0.2,
            max_step_turn: 0.5,
            turn_dead_band: 0.35,
            max_lift_time: 0.5,
            recenter: None,
        }
    }
}

impl SteppingSettings {
    /// The defaults with the foot rules of a robot description: its
    /// `min_foot_separation` and `max_step_length`.
    pub fn for_robot(reach: &crate::robot::StepReachDescription) -> Self {
        Self { min_foot_separation: reach.min_foot_separation, max_step_length: reach.max_step_length, ..Self::default() }
    }

    /// Checks every field's range.
    ///
    /// # Errors
    /// [`SteppingError::InvalidSetting`] naming the first bad field. Required:
    /// all finite; `step_height > 0`; `touchdown_force > 0`;
    /// `0 ≤ touchdown_height < step_height − tol` (tol =
    /// min([`LIFT_HEIGHT_TOLERANCE`], step_height/4), otherwise landing would
    /// end the instant it starts); `min_lift_time ≥ 0`;
    /// `min_double_support_time ≥ 0`; `min_foot_separation ≥ 0`;
    /// `capture_horizon ≥ 0`; `max_step_turn ≥ 0`; `turn_dead_band ≥ 0`;
    /// `max_lift_time > 0`;
    /// `max_step_length > min_foot_separation` (otherwise no target satisfies
    /// both foot rules).
    pub fn validate(&self) -> Result<(), SteppingError> {
        let fields = [
            ("step_height", self.step_height),
            ("touchdown_force", self.touchdown_force),
            ("touchdown_height", self.touchdown_height),
            ("min_lift_time", self.min_lift_time),
            ("min_double_support_time", self.min_double_support_time),
            ("min_foot_separation", self.min_foot_separation),
            ("max_step_length", self.max_step_length),
            ("exit_margin", self.exit_margin),
            ("capture_horizon", self.capture_horizon),
            ("max_step_turn", self.max_step_turn),
            ("turn_dead_band", self.turn_dead_band),
            ("max_lift_time", self.max_lift_time),
        ];
        for (name, value) in fields {
            if !value.is_finite() {
                return Err(invalid(name, value, "must be finite"));
            }
        }
        if self.step_height <= 0.0 {
            return Err(invalid("step_height", self.step_height, "must be > 0"));
        }
        if self.touchdown_force <= 0.0 {
            return Err(invalid(
                "touchdown_force",
                self.touchdown_force,
                "must be > 0",
            ));
        }
        if self.touchdown_height < 0.0
            || self.touchdown_height >= self.step_height - lift_tolerance(self.step_height)
        {
            return Err(invalid(
                "touchdown_height",
                self.touchdown_height,
                "must be >= 0 and below step_height minus the lift tolerance",
            ));
        }
        for (name, value) in [
            ("min_lift_time", self.min_lift_time),
            ("min_double_support_time", self.min_double_support_time),
            ("min_foot_separation", self.min_foot_separation),
            ("capture_horizon", self.capture_horizon),
            ("max_step_turn", self.max_step_turn),
            ("turn_dead_band", self.turn_dead_band),
        ] {
            if value < 0.0 {
                return Err(invalid(name, value, "must be >= 0"));
            }
        }
        if let Some((name, value)) = self.recenter.as_ref().and_then(|r| r.first_invalid()) {
            return Err(invalid(name, value, "must be > 0 and finite"));
        }
        if self.max_lift_time <= 0.0 {
            return Err(invalid("max_lift_time", self.max_lift_time, "must be > 0"));
        }
        if self.max_step_length <= self.min_foot_separation {
            return Err(invalid(
                "max_step_length",
                self.max_step_length,
                "must be > min_foot_separation",
            ));
        }
        Ok(())
    }
}

fn invalid(name: &'static str, value: f64, reason: &'static str) -> SteppingError {
    SteppingError::InvalidSetting {
        name,
        value,
        reason,
    }
}

