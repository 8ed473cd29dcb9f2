//! The capture-point task of the paper, eqs. (13)–(16), on a convex polygon.

use nalgebra::Vector2;

use super::com::{fill_polygon_rows, PolygonChoice};
use super::{Task, TaskContext, TaskRows};
use crate::balance::{capture_point_bounds_approaching, MAX_VERTICES};

/// Keeps the next-tick capture point inside a polygon: one inequality row per
/// edge on the CoM acceleration, n·r̈_c ≤ k_a (d − n·r_c − n·ṙ_c (Δt + 1/ω)),
/// with k_a = 2ω / ((ωΔt + 2) Δt).
pub struct CapturePointTask {
    polygon: PolygonChoice,
    normals: [Vector2<f64>; MAX_VERTICES],
    bounds: [f64; MAX_VERTICES],
    /// Distance of ξ outside the polygon at the last compute, m (≤ 0 inside).
    outside: f64,
    /// λ/ω, see [`CapturePointTask::with_approach_gain`].
    approach_gain: f64,
}

/// Default [`CapturePointTask::with_approach_gain`]: ξ closes on an edge no
/// faster than ω times its distance to it.
pub const DEFAULT_APPROACH_GAIN: f64 = 1.0;

impl CapturePointTask {
    /// The paper's rows (approach gain ∞) on `polygon`; the controller's
    /// stacks add [`DEFAULT_APPROACH_GAIN`] unless the settings say otherwise.
    pub fn new(polygon: PolygonChoice) -> CapturePointTask {
        CapturePointTask {
            polygon,
            normals: [Vector2::zeros(); MAX_VERTICES],
            bounds: [0.0; MAX_VERTICES],
            outside: 0.0,
            approach_gain: f64::INFINITY,
        }
    }

    /// Bounds how fast ξ may close on each edge: with margin `e = d − n·ξ`
    /// (m) the row asks `e⁺ ≥ (1 − λΔt) e` at the next tick, λ = `gain`·ω
    /// (1/s), i.e. `n·ξ̇ ≤ λ e` in continuous time, a first-order barrier.
    /// `gain = ∞` (or λΔt ≥ 1) is the paper's (13)–(16): `e⁺ ≥ 0`, which
    /// asks a ξ that reaches an edge at speed to stop within one tick, more
    /// than the CoP can give, so the solver buys it with angular momentum
    /// and the trunk pays. Outside the polygon (e < 0) the same row lets ξ
    /// come back at the rate λ instead of within one tick.
    pub fn with_approach_gain(mut self, gain: f64) -> Self {
        self.approach_gain = gain;
        self
    }
}

impl Task for CapturePointTask {
    fn name(&self) -> &str {
        "capture-point"
    }
    fn equality_rows(&self) -> usize {
        0
    }
    fn inequality_rows(&self) -> usize {
        MAX_VERTICES
    }
    fn compute(&mut self, context: &TaskContext, rows: &mut TaskRows) {
        let m = context.model;
        let polygon = context.polygon(self.polygon);
        let (com, velocity) = (m.com.xy(), m.com_velocity.xy());
        self.outside = polygon.signed_distance(com + velocity / context.omega);
        let rate = self.approach_gain * context.omega;
        let count = capture_point_bounds_approaching(
            polygon,
            com,
            velocity,
            context.omega,
            context.period,
            rate,
            &mut self.normals,
            &mut self.bounds,
        )
        .unwrap_or(0);
        fill_polygon_rows(context, rows, &self.normals[..count], &self.bounds[..count]);
    }
    fn error_norm(&self) -> f64 {
        self.outside.max(0.0)
    }
}
