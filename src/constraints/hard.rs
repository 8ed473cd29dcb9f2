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
}

impl HardConstraints {
    pub fn new(robot: &Robot, settings: HardSettings) -> HardConstraints {
        let nv = robot.model.nv();
        HardConstraints {
            settings,
            nv,
            corner_jacobians: (0..SOLES * CORNERS).map(|_| DMatrix::zeros(3, nv)).collect(),
            corner_positions: [Vector3::zeros(); SOLES * CORNERS],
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
                // A point fixed to the sole: J_p = J_v − [r]× J_ω.
                let skew = Matrix3::new(0.0, -offset.z, offset.y, offset.z, 0.0, -offset.x, -offset.y, offset.x, 0.0);
                let jacobian = &mut self.corner_jacobians[k];
                jacobian.copy_from(&frame.jacobian.rows(0, 3));
                jacobian.gemm(-1.0, &skew, &frame.jacobian.rows(3, 3), 1.0);
            }
        }
    }

    /// Overwrites the hard level for the given contact set. Equality rows:
    /// 6 free-flyer rows, then per sole 6 contact rows and 12 zero-force
    /// rows; inequality rows: 5 per corner, then one torque row and one
    /// joint-limit row per actuated joint.
    pub fn fill(&self, robot: &Robot, model: &RobotData, qpos: &[f64], period: f64, in_contact: [bool; 2], level: &mut Level) {
        level.clear();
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
        for r in 0..6 {
            for c in 0..self.nv {
                level.equality_matrix[(r, c)] = model.mass_matrix[(r, c)];
            }
            for k in 0..SOLES * CORNERS {
                for axis in 0..3 {
                    level.equality_matrix[(r, self.force_column(k, axis))] = -self.corner_jacobians[k][(axis, r)];
                }
            }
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
            for r in 0..6 {
                for c in 0..nv {
                    level.equality_matrix[(row + r, c)] = frame.jacobian[(r, c)];
                }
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
        let (m, b) = (&model.mass_matrix, &model.bias);
        for (row, joint) in (first..).zip(&robot.joints) {
            let d = joint.dof_index;
            for c in 0..self.nv {
                level.inequality_matrix[(row, c)] = m[(d, c)];
            }
            for k in 0..SOLES * CORNERS {
                for axis in 0..3 {
                    level.inequality_matrix[(row, self.force_column(k, axis))] = -self.corner_jacobians[k][(axis, d)];
                }
            }
            level.inequality_lower[row] = -joint.torque_limit - b[d];
            level.inequality_upper[row] = joint.torque_limit - b[d];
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

    /// τ (actuator order, N·m) from the solution x = (v̇, f), clamped to the limits.
    /// Returns the largest amount any torque had to be clamped by.
    pub fn torques(&self, robot: &Robot, model: &RobotData, x: &nalgebra::DVector<f64>, tau: &mut [f64]) -> f64 {
        let nv = self.nv;
        let mut clamped: f64 = 0.0;
        for (k, joint) in robot.joints.iter().enumerate() {
            let d = joint.dof_index;
            let mut t = model.bias[d];
            for c in 0..nv {
                t += model.mass_matrix[(d, c)] * x[c];
            }
            for corner in 0..SOLES * CORNERS {
                for axis in 0..3 {
                    t -= self.corner_jacobians[corner][(axis, d)] * x[self.force_column(corner, axis)];
                }
            }
            let limited = t.clamp(-joint.torque_limit, joint.torque_limit);
            clamped = clamped.max((t - limited).abs());
            tau[k] = limited;
        }
        clamped
    }

    /// Residual of the whole dynamics (1) at x with torques τ: max |M v̇ + b − Sᵀτ − Σ J_kᵀ f_k|.
    pub fn dynamics_residual(&self, robot: &Robot, model: &RobotData, x: &nalgebra::DVector<f64>, tau: &[f64]) -> f64 {
        let nv = self.nv;
        let mut worst: f64 = 0.0;
        for r in 0..nv {
            let mut value = model.bias[r];
            for c in 0..nv {
                value += model.mass_matrix[(r, c)] * x[c];
            }
            for corner in 0..SOLES * CORNERS {
                for axis in 0..3 {
                    value -= self.corner_jacobians[corner][(axis, r)] * x[self.force_column(corner, axis)];
                }
            }
            if let Some(k) = robot.joints.iter().position(|j| j.dof_index == r) {
                value -= tau[k];
            }
            worst = worst.max(value.abs());
        }
        worst
    }

    /// Corner force k (world frame, N) from x.
    pub fn corner_force(&self, x: &nalgebra::DVector<f64>, k: usize) -> Vector3<f64> {
        Vector3::new(x[self.force_column(k, 0)], x[self.force_column(k, 1)], x[self.force_column(k, 2)])
    }
}
