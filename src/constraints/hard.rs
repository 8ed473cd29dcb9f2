//! The hard level's rows and the recovery of τ.
//!
//! Decision variable x = (v̇, f): nv accelerations, then for each sole its 4
//! corner forces (3-D, world frame, applied by the ground on the robot), so
//! that M v̇ + b = Sᵀτ + Σ_k J_kᵀ f_k.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::hqp::Level;
use crate::robot::{Robot, RobotData};

/// Corners per sole, and force components per corner.
pub const CORNERS: usize = 4;
/// Number of soles the formulation handles.
pub const SOLES: usize = 2;
/// Rows the hard level needs: 6 dynamics + per sole (6 contact + 12 zero-force).
pub const HARD_EQUALITY_ROWS: usize = 6 + SOLES * (6 + 3 * CORNERS);
/// Rows per corner of the friction pyramid and the unilateral condition.
const ROWS_PER_CORNER: usize = 5;

/// Tuning of the hard level.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HardSettings {
    /// Friction coefficient μ of the cone the linearised (inscribed) pyramid
    /// approximates; keep it below the simulator's (1.0 for the soles).
    pub friction_coefficient: f64,
    /// Damping of the contact condition against drift, J v̇ = −J̇v − k J v, 1/s.
    pub contact_damping: f64,
    /// Horizon over which joint position limits are turned into
    /// acceleration bounds, s.
    pub joint_limit_horizon: f64,
    /// Horizon over which joint speed limits are turned into acceleration
    /// bounds (q̇ + q̈h within the limits), s; at least the control period.
    pub joint_speed_horizon: f64,
    /// Smallest normal force per corner of a sole in contact, N.
    pub min_corner_force: f64,
    /// A hard level missed by at most this least-squares slack (its rows'
    /// units: N·m, m/s², N) is still used; beyond it the tick falls back.
    pub max_hard_slack: f64,
}

impl Default for HardSettings {
    fn default() -> Self {
        HardSettings {
            friction_coefficient: 0.7,
            contact_damping: 20.0,
            joint_limit_horizon: 0.05,
            joint_speed_horizon: 0.005,
            min_corner_force: 0.0,
            max_hard_slack: 0.01,
        }
    }
}

/// A [`HardSettings`] value out of its range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{name} must be {requirement}, got {value}")]
pub struct HardSettingsError {
    pub name: &'static str,
    pub value: f64,
    pub requirement: &'static str,
}

impl HardSettings {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), HardSettingsError> {
        let positive = |v: f64| v > 0.0 && v.is_finite();
        let non_negative = |v: f64| v >= 0.0 && v.is_finite();
        type Check = (&'static str, f64, fn(f64) -> bool, &'static str);
        let fields: [Check; 6] = [
            ("friction_coefficient", self.friction_coefficient, positive, "positive"),
            ("contact_damping", self.contact_damping, non_negative, "≥ 0 (1/s)"),
            ("joint_limit_horizon", self.joint_limit_horizon, positive, "positive (s)"),
            ("joint_speed_horizon", self.joint_speed_horizon, positive, "positive (s)"),
            ("max_hard_slack", self.max_hard_slack, non_negative, "≥ 0"),
            ("min_corner_force", self.min_corner_force, non_negative, "≥ 0 (N)"),
        ];
        match fields.into_iter().find(|(_, value, ok, _)| !ok(*value)) {
            Some((name, value, _, requirement)) => Err(HardSettingsError { name, value, requirement }),
            None => Ok(()),
        }
    }
}

/// Fills the hard level and recovers τ. Owns the corner Jacobians.
pub struct HardConstraints {
    settings: HardSettings,
    nv: usize,
    /// Translational Jacobian of each corner (3 × nv), sole-major.
    corner_jacobians: Vec<DMatrix<f64>>,
    /// World position of each corner, m.
    pub corner_positions: [Vector3<f64>; SOLES * CORNERS],
    /// The contact set of the last fill: a fill for the same set writes the
    /// same entries, so the level is cleared only when the set changes.
    filled_for: Option<[bool; SOLES]>,
    /// `M v̇ + b − Σ J_kᵀ f_k` at the last recovered solution, then less
    /// the torque each actuated row was given: the residual of each row (nv).
    dynamics_rows: Vec<f64>,
}

/// What the recovery of τ from a solution found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueRecovery {
    /// The largest amount any torque had to be clamped by, N·m.
    pub clamped: f64,
    /// Residual of the whole dynamics (1) with the clamped torques:
    /// max |M v̇ + b − Sᵀτ − Σ J_kᵀ f_k|, N or N·m.
    pub residual: f64,
}

impl HardConstraints {
    pub fn new(robot: &Robot, settings: HardSettings) -> HardConstraints {
        let nv = robot.model.nv();
        HardConstraints {
            settings,
            nv,
            corner_jacobians: (0..SOLES * CORNERS).map(|_| DMatrix::zeros(3, nv)).collect(),
            corner_positions: [Vector3::zeros(); SOLES * CORNERS],
            filled_for: None,
            dynamics_rows: vec![0.0; nv],
        }
    }

    /// Number of decision variables: nv + 3 per corner.
    pub fn variable_count(nv: usize) -> usize {
        nv + 3 * SOLES * CORNERS
    }

    /// Inequality rows of the hard level.
    pub fn inequality_rows(robot: &Robot) -> usize {
        SOLES * CORNERS * ROWS_PER_CORNER + 2 * robot.actuated_count()
    }

    pub fn settings(&self) -> &HardSettings {
        &self.settings
    }

    /// Column of corner `k`'s force component `axis` in x.
    fn force_column(&self, k: usize, axis: usize) -> usize {
        self.nv + 3 * k + axis
    }

    /// Updates corner positions and Jacobians from the model quantities.
    pub fn update_corners(&mut self, robot: &Robot, model: &RobotData) {
        for s in 0..SOLES {
            let frame = &model.frames[model.sole_frame(s)];
            for c in 0..CORNERS {
                let k = s * CORNERS + c;
                let local = robot.soles[s].corners[c];
                let offset = frame.rotation * Vector3::new(local.x, local.y, 0.0);
                self.corner_positions[k] = frame.position + offset;
                let skew = Matrix3::new(0.0, -offset.z, offset.y, offset.z, 0.0, -offset.x, -offset.y, offset.x, 0.0);
                point_jacobian(frame.jacobian.as_slice(), &skew, self.corner_jacobians[k].as_mut_slice());
            }
        }
    }

    /// Overwrites the hard level for the given contact set. Equality rows:
    /// 6 free-flyer rows, then per sole 6 contact rows and 12 zero-force
    /// rows; inequality rows: 5 per corner, then one torque row and one
    /// joint-limit row per actuated joint. `level` is cleared only when the
    /// contact set differs from the last fill's, so it must be the level
    /// this value filled last (or a fresh one).
    pub fn fill(&mut self, robot: &Robot, model: &RobotData, qpos: &[f64], period: f64, in_contact: [bool; 2], level: &mut Level) {
        if self.filled_for != Some(in_contact) {
            level.clear();
            self.filled_for = Some(in_contact);
        }
        self.fill_free_flyer(model, level);
        let mut inequality = 0;
        for (s, &sole_in_contact) in in_contact.iter().enumerate() {
            self.fill_sole(model, s, sole_in_contact, level, inequality);
            inequality += CORNERS * ROWS_PER_CORNER;
        }
        self.fill_torque_limits(robot, model, level, inequality);
        self.fill_joint_limits(robot, model, qpos, period, level, inequality + robot.joints.len());
    }

    /// Free-flyer rows of (1): M_u v̇ − Σ J_k,uᵀ f_k = −b_u.
    fn fill_free_flyer(&self, model: &RobotData, level: &mut Level) {
        let (nv, rows) = (self.nv, level.equality_matrix.nrows());
        let matrix = level.equality_matrix.as_mut_slice();
        let mass = model.mass_matrix.as_slice();
        // Column by column: both matrices are stored by columns.
        for c in 0..nv {
            matrix[c * rows..c * rows + 6].copy_from_slice(&mass[c * nv..c * nv + 6]);
        }
        for k in 0..SOLES * CORNERS {
            let jacobian = self.corner_jacobians[k].as_slice();
            for axis in 0..3 {
                let column = &mut matrix[self.force_column(k, axis) * rows..];
                for r in 0..6 {
                    column[r] = -jacobian[3 * r + axis];
                }
            }
        }
        for r in 0..6 {
            level.equality_target[r] = -model.bias[r];
        }
    }

    /// Sole `s`'s rows: in contact, the contact condition (2) and each
    /// corner's unilateral force in the friction pyramid; in the air, zero
    /// corner forces. Its inequality rows start at `inequality`.
    fn fill_sole(&self, model: &RobotData, s: usize, in_contact: bool, level: &mut Level, inequality: usize) {
        let nv = self.nv;
        let mut row = 6 + s * (6 + 3 * CORNERS);
        // The pyramid is inscribed in the friction cone (|f_x|, |f_y| ≤ μ f_n/√2),
        // so no corner force ever asks for more than μ f_n of friction.
        let mu = self.settings.friction_coefficient / std::f64::consts::SQRT_2;
        let frame = &model.frames[model.sole_frame(s)];
        if in_contact {
            // Contact condition (2) with drift damping: J v̇ = −J̇v − k J v.
            let rows = level.equality_matrix.nrows();
            let (matrix, jacobian) = (level.equality_matrix.as_mut_slice(), frame.jacobian.as_slice());
            for c in 0..nv {
                matrix[c * rows + row..c * rows + row + 6].copy_from_slice(&jacobian[6 * c..6 * c + 6]);
            }
            for r in 0..6 {
                level.equality_target[row + r] = -frame.jdot_v[r] - self.settings.contact_damping * frame.velocity[r];
            }
        }
        row += 6;
        for c in 0..CORNERS {
            let k = s * CORNERS + c;
            let first = inequality + c * ROWS_PER_CORNER;
            if in_contact {
                // Unilateral normal force (3) and the friction pyramid |f_t| ≤ μ f_n.
                let (fx, fy, fz) = (self.force_column(k, 0), self.force_column(k, 1), self.force_column(k, 2));
                level.inequality_matrix[(first, fz)] = 1.0;
                level.inequality_lower[first] = self.settings.min_corner_force;
                for (offset, (tangent, sign)) in [(fx, 1.0), (fx, -1.0), (fy, 1.0), (fy, -1.0)].into_iter().enumerate() {
                    let r = first + 1 + offset;
                    level.inequality_matrix[(r, tangent)] = sign;
                    level.inequality_matrix[(r, fz)] = -mu;
                    level.inequality_upper[r] = 0.0;
                }
            } else {
                // A sole in the air carries no force.
                for axis in 0..3 {
                    level.equality_matrix[(row + axis, self.force_column(k, axis))] = 1.0;
                }
            }
            row += 3;
        }
    }

    /// Torque limits: τ = M_a v̇ + b_a − Σ J_k,aᵀ f_k within ±τ_max, one row
    /// per actuated joint from row `first`.
    fn fill_torque_limits(&self, robot: &Robot, model: &RobotData, level: &mut Level, first: usize) {
        let (nv, rows) = (self.nv, level.inequality_matrix.nrows());
        let matrix = level.inequality_matrix.as_mut_slice();
        let mass = model.mass_matrix.as_slice();
        for c in 0..nv {
            let (column, mass_column) = (&mut matrix[c * rows + first..], &mass[c * nv..(c + 1) * nv]);
            for (entry, joint) in column.iter_mut().zip(&robot.joints) {
                *entry = mass_column[joint.dof_index];
            }
        }
        for k in 0..SOLES * CORNERS {
            let jacobian = self.corner_jacobians[k].as_slice();
            for axis in 0..3 {
                let column = &mut matrix[self.force_column(k, axis) * rows + first..];
                for (entry, joint) in column.iter_mut().zip(&robot.joints) {
                    *entry = -jacobian[3 * joint.dof_index + axis];
                }
            }
        }
        for (row, joint) in (first..).zip(&robot.joints) {
            level.inequality_lower[row] = -joint.torque_limit - model.bias[joint.dof_index];
            level.inequality_upper[row] = joint.torque_limit - model.bias[joint.dof_index];
        }
    }

    /// Joint limits as acceleration bounds over the horizon h: position
    /// (q + q̇h + ½q̈h² within limits) and speed (q̇ + q̈h within limits), one
    /// row per actuated joint from row `first`.
    ///
    /// The speed horizon spans several periods: over one, a joint may take
    /// its whole remaining speed in one tick and must then brake at once,
    /// which an impact can make infeasible.
    fn fill_joint_limits(&self, robot: &Robot, model: &RobotData, qpos: &[f64], period: f64, level: &mut Level, first: usize) {
        let h = self.settings.joint_limit_horizon;
        let speed_horizon = self.settings.joint_speed_horizon.max(period);
        for (row, joint) in (first..).zip(&robot.joints) {
            let (q, v) = (qpos[joint.qpos_index], model.velocity[joint.dof_index]);
            let (lo, hi) = joint.position_limits;
            let mut lower = 2.0 * (lo - q - v * h) / (h * h);
            let mut upper = 2.0 * (hi - q - v * h) / (h * h);
            if joint.velocity_limit.is_finite() {
                lower = lower.max((-joint.velocity_limit - v) / speed_horizon);
                upper = upper.min((joint.velocity_limit - v) / speed_horizon);
            }
            if lower > upper {
                // Past a limit already: brake as hard as the bounds allow, never infeasible.
                let middle = 0.5 * (lower + upper);
                lower = middle;
                upper = middle;
            }
            level.inequality_matrix[(row, joint.dof_index)] = 1.0;
            level.inequality_lower[row] = if lower.is_finite() { lower } else { f64::NEG_INFINITY };
            level.inequality_upper[row] = if upper.is_finite() { upper } else { f64::INFINITY };
        }
    }

    /// τ (actuator order, N·m) from the solution x = (v̇, f), clamped to the
    /// limits, with how far the clamping and the solution miss the dynamics.
    pub fn torques(&mut self, robot: &Robot, model: &RobotData, x: &nalgebra::DVector<f64>, tau: &mut [f64]) -> TorqueRecovery {
        self.fill_dynamics_rows(model, x.as_slice());
        let mut clamped: f64 = 0.0;
        for (k, joint) in robot.joints.iter().enumerate() {
            let row = &mut self.dynamics_rows[joint.dof_index];
            let limited = row.clamp(-joint.torque_limit, joint.torque_limit);
            clamped = clamped.max((*row - limited).abs());
            tau[k] = limited;
            *row -= limited;
        }
        let residual = self.dynamics_rows.iter().fold(0.0, |worst: f64, value| worst.max(value.abs()));
        TorqueRecovery { clamped, residual }
    }

    /// `M v̇ + b − Σ J_kᵀ f_k` at x, every row. Swept by columns (each row
    /// still sums in column order), so that the rows' sums run side by side.
    fn fill_dynamics_rows(&mut self, model: &RobotData, x: &[f64]) {
        let nv = self.nv;
        let forces = &mut self.dynamics_rows;
        forces.copy_from_slice(model.bias.as_slice());
        for (mass_column, &acceleration) in model.mass_matrix.as_slice().chunks_exact(nv).zip(&x[..nv]) {
            for (value, &m) in forces.iter_mut().zip(mass_column) {
                *value += m * acceleration;
            }
        }
        for (corner, force) in self.corner_jacobians.iter().zip(x[nv..].chunks_exact(3)) {
            for (value, jacobian) in forces.iter_mut().zip(corner.as_slice().chunks_exact(3)) {
                for axis in 0..3 {
                    *value -= jacobian[axis] * force[axis];
                }
            }
        }
    }

    /// Corner force k (world frame, N) from x.
    pub fn corner_force(&self, x: &nalgebra::DVector<f64>, k: usize) -> Vector3<f64> {
        Vector3::new(x[self.force_column(k, 0)], x[self.force_column(k, 1)], x[self.force_column(k, 2)])
    }
}

/// The translational Jacobian of a point fixed to a frame, `J_p = J_v − [r]× J_ω`
/// (3 × nv, by columns), from the frame's Jacobian `[J_v; J_ω]` (6 × nv, by
/// columns) and the skew matrix `[r]×` of the point's world offset from the
/// frame's origin. The products are taken in nalgebra's `gemm` order.
fn point_jacobian(frame_jacobian: &[f64], skew: &Matrix3<f64>, out: &mut [f64]) {
    for (column, frame_column) in out.chunks_exact_mut(3).zip(frame_jacobian.chunks_exact(6)) {
        let (linear, angular) = frame_column.split_at(3);
        for axis in 0..3 {
            let mut value = linear[axis];
            for j in 0..3 {
                value += -skew[(axis, j)] * angular[j];
            }
            column[axis] = value;
        }
    }
}
