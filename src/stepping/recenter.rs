//! The return to a nominal stance once a push is absorbed: at rest after a
//! step, the robot shifts its weight over one foot, steps the other to the
//! nominal spacing and heading, and brings its CoM back between the feet,
//! so that the next push finds it ready. Off by default (the paper's
//! machine has no such step); [`super::SteppingSettings::recenter`] turns it on.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::StepInputs;

/// Tuning of the return to the nominal stance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecenterSettings {
    /// The CoM counts as at rest below this horizontal speed, m/s (0.05).
    pub rest_speed: f64,
    /// ... for this long, s (0.2), before anything is done.
    pub rest_time: f64,
    /// A stance whose feet are further than this from the nominal relative
    /// placement is stepped back to it, m (0.03).
    pub position_tolerance: f64,
    /// ... or whose feet's relative heading is off by more than this, rad (0.1).
    pub yaw_tolerance: f64,
    /// ξ further than this from the middle of the feet (in x or y) is
    /// brought back to within half of it, m (0.02).
    pub centre_tolerance: f64,
    /// ξ must be this far inside the stance sole before a recentering step
    /// lifts off, m (0.02).
    pub shift_margin: f64,
    /// A weight shift or a centring that takes longer than this is given up
    /// (and tried again after the next rest), s (2.0).
    pub max_shift_time: f64,
    /// A weight shift or a centring is given up when ξ gets this much
    /// further from where it is held than it was at the start (a push came),
    /// and a recentering step in the air becomes a step toward ξ when ξ
    /// leaves the stance sole by this much, m (0.02).
    pub abort_distance: f64,
}

impl Default for RecenterSettings {
    fn default() -> Self {
        RecenterSettings {
            rest_speed: 0.05,
            rest_time: 0.2,
            position_tolerance: 0.03,
            yaw_tolerance: 0.1,
            centre_tolerance: 0.02,
            shift_margin: 0.02,
            max_shift_time: 2.0,
            abort_distance: 0.02,
        }
    }
}

impl RecenterSettings {
    /// Every field finite and positive.
    pub(super) fn first_invalid(&self) -> Option<(&'static str, f64)> {
        [
            ("recenter.rest_speed", self.rest_speed),
            ("recenter.rest_time", self.rest_time),
            ("recenter.position_tolerance", self.position_tolerance),
            ("recenter.yaw_tolerance", self.yaw_tolerance),
            ("recenter.centre_tolerance", self.centre_tolerance),
            ("recenter.shift_margin", self.shift_margin),
            ("recenter.max_shift_time", self.max_shift_time),
            ("recenter.abort_distance", self.abort_distance),
        ]
        .into_iter()
        .find(|(_, v)| !(v.is_finite() && *v > 0.0))
    }
}

/// Where the capture point is to be held while the robot returns to its
/// nominal stance: the balance task that is given the extended polygon
/// gets this region instead.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CapturePointHold {
    /// Over sole `0` or `1` (its footprint shrunk by the support margin):
    /// the weight shift before a recentering step, and its swing.
    Sole(usize),
    /// Between the feet (the support polygon shrunk toward its middle).
    Centre,
}

/// Stage of the return to the nominal stance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Stage {
    /// Nothing to do, or waiting for the CoM to be at rest.
    Idle,
    /// ξ moving over the stance sole before sole `swing` steps; `start` is
    /// ξ's distance outside the stance sole at the start, m.
    Shifting { swing: usize, since: f64, start: f64 },
    /// The recentering step of sole `swing` is in the air.
    Stepping { swing: usize },
    /// ξ moving back between the feet; `start` as for the shift.
    Centering { since: f64, start: f64 },
}

/// What a recentering step aims at: the swing sole's frame origin (world,
/// m) and heading (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Placement {
    pub position: Vector2<f64>,
    pub yaw: f64,
}

/// The nominal stance: sole 1's origin in sole 0's frame (m) and its
/// heading relative to sole 0 (rad), taken at the first update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Nominal {
    offset: Vector2<f64>,
    yaw: f64,
}

fn rotate(v: Vector2<f64>, angle: f64) -> Vector2<f64> {
    let (s, c) = angle.sin_cos();
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

fn wrap(angle: f64) -> f64 {
    angle.sin().atan2(angle.cos())
}

impl Nominal {
    pub fn of(inputs: &StepInputs) -> Nominal {
        let offset = rotate(inputs.sole_positions[1].xy() - inputs.sole_positions[0].xy(), -inputs.sole_yaw[0]);
        Nominal { offset, yaw: wrap(inputs.sole_yaw[1] - inputs.sole_yaw[0]) }
    }

    /// Whether the stance is off the nominal one by more than the tolerances.
    pub fn is_off(&self, inputs: &StepInputs, settings: &RecenterSettings) -> bool {
        let now = Nominal::of(inputs);
        (now.offset - self.offset).norm() > settings.position_tolerance || wrap(now.yaw - self.yaw).abs() > settings.yaw_tolerance
    }

    /// Where sole `swing` goes for the nominal stance around the other sole.
    pub fn placement(&self, inputs: &StepInputs, swing: usize) -> Placement {
        let stance = 1 - swing;
        let stance_yaw = inputs.sole_yaw[stance];
        let (offset, yaw) = if swing == 1 { (self.offset, self.yaw) } else { (-rotate(self.offset, -self.yaw), -self.yaw) };
        // `offset` is in the stance sole's frame.
        Placement { position: inputs.sole_positions[stance].xy() + rotate(offset, stance_yaw), yaw: stance_yaw + yaw }
    }

    /// The sole whose recentering step leaves the feet's midpoint nearest the CoM.
    pub fn best_swing(&self, inputs: &StepInputs, com: Vector2<f64>) -> usize {
        let miss = |swing: usize| {
            let placed = self.placement(inputs, swing).position;
            (0.5 * (placed + inputs.sole_positions[1 - swing].xy()) - com).norm()
        };
        if miss(1) < miss(0) {
            1
        } else {
            0
        }
    }
}
