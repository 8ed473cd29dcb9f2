//! Centre-of-mass tasks: a PD on chosen axes, and the CoM inside a polygon.

use nalgebra::Vector2;

use super::{matrix_row, AxisMask, Gains, Task, TaskContext, TaskRows, Trajectory3};
use crate::balance::{com_position_bounds, MAX_VERTICES};

/// Drives the CoM toward a reference on the selected world axes:
/// J_com v̇ = r̈* − J̇_com v.
pub struct ComTask {
    mask: AxisMask,
    gains: Gains,
    reference: Box<dyn Trajectory3>,
    error: f64,
}

impl ComTask {
    pub fn new(mask: AxisMask, gains: Gains, reference: Box<dyn Trajectory3>) -> ComTask {
        ComTask { mask, gains, reference, error: 0.0 }
    }
}

impl Task for ComTask {
    fn name(&self) -> &str {
        "com"
    }
    fn equality_rows(&self) -> usize {
        3
    }
    fn inequality_rows(&self) -> usize {
        0
    }
    fn compute(&mut self, context: &TaskContext, rows: &mut TaskRows) {
        let m = context.model;
        let reference = self.reference.sample(context.time);
        let error = m.com - reference.position;
        let desired = reference.acceleration - self.gains.kp * error - self.gains.kv * (m.com_velocity - reference.velocity);
        self.error = 0.0;
        for axis in 0..3 {
            if self.mask[axis] {
                rows.set_equality(axis, matrix_row(&m.com_jacobian, axis), desired[axis] - m.com_jdot_v[axis]);
                self.error += error[axis] * error[axis];
            } else {
                rows.clear_equality(axis);
            }
        }
        self.error = self.error.sqrt();
    }
    fn error_norm(&self) -> f64 {
        self.error
    }
}

/// Which polygon a balance inequality uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PolygonChoice {
    /// The convex hull of the soles in contact.
    Support,
    /// The region a step can reach.
    Extended,
}

/// Keeps the CoM's ground projection inside a polygon, with a braking wall
/// on each edge (see [`com_position_bounds`]): one row per edge,
/// n·(J_com v̇ + J̇_com v) ≤ bound.
pub struct ComPolygonTask {
    polygon: PolygonChoice,
    gains: Gains,
    normals: [Vector2<f64>; MAX_VERTICES],
    bounds: [f64; MAX_VERTICES],
}

impl ComPolygonTask {
    pub fn new(polygon: PolygonChoice, gains: Gains) -> ComPolygonTask {
        ComPolygonTask { polygon, gains, normals: [Vector2::zeros(); MAX_VERTICES], bounds: [0.0; MAX_VERTICES] }
    }
}

impl Task for ComPolygonTask {
    fn name(&self) -> &str {
        "com-polygon"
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
        let count = com_position_bounds(
            polygon,
            m.com.xy(),
            m.com_velocity.xy(),
            self.gains.kp,
            self.gains.kv,
            context.period,
            &mut self.normals,
            &mut self.bounds,
        )
        .unwrap_or(0);
        fill_polygon_rows(context, rows, &self.normals[..count], &self.bounds[..count]);
    }
}

/// Writes rows n·(J_com,xy v̇ + J̇_com,xy v) ≤ bound and clears the rest.
pub(crate) fn fill_polygon_rows(context: &TaskContext, rows: &mut TaskRows, normals: &[Vector2<f64>], bounds: &[f64]) {
    let m = context.model;
    for i in 0..MAX_VERTICES {
        if i < normals.len() {
            let n = normals[i];
            let drift = n.x * m.com_jdot_v.x + n.y * m.com_jdot_v.y;
            rows.set_inequality(
                i,
                m.com_jacobian.as_slice().chunks_exact(m.com_jacobian.nrows()).map(|column| n.x * column[0] + n.y * column[1]),
                f64::NEG_INFINITY,
                bounds[i] - drift,
            );
        } else {
            rows.clear_inequality(i);
        }
    }
}

