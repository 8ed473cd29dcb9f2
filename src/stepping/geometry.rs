//! The geometry of a step: where a swing foot may land relative to the
//! stance sole, which foot is where, and how a step turns.

use nalgebra::Vector2;

use super::{StepInputs, SteppingSettings};

/// Vertices of [`landing_region`].
pub const LANDING_REGION_VERTICES: usize = 5;

/// Vertices (world, m, counter-clockwise) of the region a swing sole's frame
/// origin may land in around a stance sole at `stance_origin` (world, m)
/// with heading `stance_yaw` (rad), the swing foot on `side` of it (+1 left,
/// −1 right, in the stance sole's frame): {lateral offset on that side ≥
/// `min_foot_separation`} ∩ {distance ≤ `max_step_length`}, with its arc
/// replaced by inscribed chords (so every vertex, and so the whole polygon,
/// is a target the machine reaches unclamped). Returns the number of
/// vertices written ([`LANDING_REGION_VERTICES`]).
pub fn landing_region(
    settings: &SteppingSettings,
    stance_origin: Vector2<f64>,
    stance_yaw: f64,
    side: f64,
    out: &mut [Vector2<f64>; LANDING_REGION_VERTICES],
) -> usize {
    let (s, c) = stance_yaw.sin_cos();
    let length = settings.max_step_length;
    let first = (settings.min_foot_separation / length).asin();
    let span = std::f64::consts::PI - 2.0 * first;
    for (i, vertex) in out.iter_mut().enumerate() {
        // Angles from the stance sole's forward axis toward the swing side;
        // listed so that the loop runs counter-clockwise in world.
        let k = if side > 0.0 { i } else { LANDING_REGION_VERTICES - 1 - i };
        let angle = first + span * k as f64 / (LANDING_REGION_VERTICES - 1) as f64;
        let local = Vector2::new(length * angle.cos(), side * length * angle.sin());
        *vertex = stance_origin + Vector2::new(c * local.x - s * local.y, s * local.x + c * local.y);
    }
    LANDING_REGION_VERTICES
}

/// How much nearer to ξ the far sole must be able to land before it is
/// chosen over the closest one, m.
pub const SWING_CHOICE_TOLERANCE: f64 = 0.02;

/// ξ headings further than this from the stance sole's forward axis (60°)
/// do not turn the step: a step sideways or backward keeps its heading.
pub const TURN_CONE: f64 = 1.05;

/// How much a step turns the swing sole's heading, rad (counter-clockwise
/// positive), from `direction` (world, m: ξ relative to the feet's
/// midpoint at lift-off) and the stance sole's heading `stance_yaw` (rad).
///
/// Feet that keep their heading can face a ball across the body only with
/// the chest's yaw, and each step past the other foot twists the body
/// further. Turning the landing sole toward where ξ goes lets the body turn
/// over the steps. The turn is the angle between ξ's
/// heading and the stance sole's, less `dead_band`, at most `max_turn`;
/// zero when ξ is within `dead_band` of straight ahead, beyond
/// [`TURN_CONE`], or at the midpoint.
pub fn landing_turn(direction: Vector2<f64>, stance_yaw: f64, max_turn: f64, dead_band: f64) -> f64 {
    if direction.norm_squared() < 1e-12 {
        return 0.0;
    }
    let relative = direction.y.atan2(direction.x) - stance_yaw;
    let relative = relative.sin().atan2(relative.cos());
    if relative.abs() >= TURN_CONE {
        return 0.0;
    }
    (relative.abs() - dead_band).clamp(0.0, max_turn).copysign(relative)
}

/// Centre of the support: the middle of the two soles' footprints, world, m.
pub(super) fn centre_of(inputs: &StepInputs) -> Vector2<f64> {
    0.5 * (inputs.sole_polygons[0].centroid() + inputs.sole_polygons[1].centroid())
}

/// Swing sole height above the stance sole ("ground z"), m.
pub(super) fn sole_height(inputs: &StepInputs, swing: usize) -> f64 {
    inputs.sole_positions[swing].z - inputs.sole_positions[1 - swing].z
}

/// Sole whose frame origin is horizontally closest to ξ (0 on a tie).
pub(super) fn closest_sole(inputs: &StepInputs) -> usize {
    let d0 = (inputs.sole_positions[0].xy() - inputs.capture_point).norm_squared();
    let d1 = (inputs.sole_positions[1].xy() - inputs.capture_point).norm_squared();
    if d1 < d0 {
        1
    } else {
        0
    }
}

/// +1 if the swing sole is left of the stance sole (in the stance frame),
/// −1 if right. Coincident frames cannot happen with two feet on the ground;
/// fall back to "sole 1 is the left one".
pub(super) fn lateral_side(inputs: &StepInputs, swing: usize, stance: usize) -> f64 {
    side_of(inputs.sole_positions[swing].xy(), inputs.sole_positions[stance].xy(), inputs.sole_yaw[stance], swing)
}

/// The side (+1 left, −1 right) of sole `swing` at `swing_origin` relative
/// to a stance sole at `stance_origin` with heading `stance_yaw` (world, m,
/// rad), in the stance sole's frame; coincident frames count sole 1 as the
/// left one.
pub fn side_of(swing_origin: Vector2<f64>, stance_origin: Vector2<f64>, stance_yaw: f64, swing: usize) -> f64 {
    let w = swing_origin - stance_origin;
    let (s, c) = stance_yaw.sin_cos();
    let lateral = -s * w.x + c * w.y;
    if lateral > 1e-6 {
        1.0
    } else if lateral < -1e-6 {
        -1.0
    } else if swing == 1 {
        1.0
    } else {
        -1.0
    }
}

/// Projection of `p` (stance frame, m) onto {side·y ≥ min_sep} ∩ {|p| ≤ max_len}
/// (a convex set, non-empty because max_len > min_sep ≥ 0).
///
/// The projection onto an intersection of two convex sets is the projection
/// onto one of them if that lands in the other, and otherwise lies on both
/// boundaries (here: one of the two corner points).
pub(super) fn clamp_step(p: Vector2<f64>, side: f64, min_sep: f64, max_len: f64) -> Vector2<f64> {
    // Work with u = lateral distance toward the swing foot's own side.
    let x = p.x;
    let u = side * p.y;
    let in_half = |u: f64| u >= min_sep;
    let in_disk = |x: f64, u: f64| x * x + u * u <= max_len * max_len;
    let norm = (x * x + u * u).sqrt();
    let (x, u) = if in_half(u) && norm <= max_len {
        (x, u)
    } else if norm > max_len && in_half(u * max_len / norm) {
        // Radial projection onto the disk already satisfies the separation.
        (x * max_len / norm, u * max_len / norm)
    } else if in_disk(x, u.max(min_sep)) {
        // Projection onto the half-plane lies within reach.
        (x, u.max(min_sep))
    } else {
        // Nearest of the two points where both boundaries meet.
        let corner = (max_len * max_len - min_sep * min_sep).max(0.0).sqrt();
        (corner.copysign(x), min_sep)
    };
    Vector2::new(x, side * u)
}
