//! Balance geometry: the linear inverted pendulum and its capture point
//! (paper Section III), convex support polygons, the inequality rows that
//! keep the capture point (paper eq. 13–16) or the CoM inside a polygon, and
//! the support regions a tick's balance tasks are given ([`SupportRegions`]).
//!
//! Conventions used throughout this module:
//! - All positions are horizontal world coordinates in metres (`x` forward,
//!   `y` left), velocities in m/s, accelerations in m/s², times in seconds,
//!   frequencies in 1/s.
//! - A polygon is described by half-planes `nᵢ·p ≤ dᵢ` with `nᵢ` the outward
//!   unit normal of edge `i` and `dᵢ` its offset in metres.
//! - Nothing here allocates: polygons live in fixed arrays so that they can be
//!   rebuilt every control tick.

pub mod capture_point_rows;
pub mod lip;
pub mod polygon;
mod support;

pub use capture_point_rows::{
    capture_point_bounds, capture_point_bounds_approaching, capture_point_gain, com_position_bounds, next_tick_capture_point,
    next_tick_com,
};
pub use lip::LinearInvertedPendulum;
pub use polygon::{ConvexPolygon, MAX_HULL_POINTS, MAX_VERTICES};
pub use support::{SettleRule, StepReach, SupportRegions};

/// Errors of the balance geometry. Every constructor and row builder reports
/// bad input through this type instead of panicking, because these functions
/// run inside the control loop.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum BalanceError {
    /// The pendulum needs finite `gravity > 0` (m/s²) and `com_height > 0` (m).
    #[error("invalid pendulum: gravity {gravity} m/s² and CoM height {com_height} m must both be finite and > 0")]
    InvalidPendulum {
        /// Gravity given, m/s².
        gravity: f64,
        /// CoM height given, m.
        com_height: f64,
    },
    /// Fewer than three non-collinear points (or a polygon of zero area).
    #[error("degenerate polygon: fewer than 3 non-collinear vertices")]
    DegeneratePolygon,
    /// More input points than the fixed hull workspace holds.
    #[error("too many input points for the convex hull: {count} > {max}")]
    TooManyPoints {
        /// Number of points given.
        count: usize,
        /// Capacity ([`MAX_HULL_POINTS`]).
        max: usize,
    },
    /// The polygon would need more vertices than [`MAX_VERTICES`].
    #[error("polygon has {count} vertices, more than the capacity {max}")]
    TooManyVertices {
        /// Number of vertices needed.
        count: usize,
        /// Capacity ([`MAX_VERTICES`]).
        max: usize,
    },
    /// The vertices given are not a strictly convex, counter-clockwise loop.
    #[error("vertices are not strictly convex and counter-clockwise")]
    NotConvex,
    /// An input coordinate or parameter was NaN or infinite.
    #[error("non-finite input")]
    NonFinite,
    /// A scalar parameter is out of its valid range.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Value given.
        value: f64,
        /// What the valid range is.
        reason: &'static str,
    },
    /// A caller-provided output buffer is shorter than the number of rows.
    #[error("output buffer too small: {needed} rows needed, {got} available")]
    OutputTooSmall {
        /// Rows to write (the polygon's edge count).
        needed: usize,
        /// Length of the shortest output slice.
        got: usize,
    },
}
