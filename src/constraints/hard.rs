//! The hard level's rows and the recovery of τ.
//!
//! Decision variable x = (v̇, u): nv accelerations, then for each sole six
//! columns u_s of the wrench w_s = (f_s, τ_s) the ground applies at the
//! centre of its rectangle, in the sole's frame, each column scaled (see
//! [`wrench_scales`]), so that M v̇ + b = Sᵀτ + Σ_s J_sᵀ T_s u_s with J_s
//! the 6 × nv Jacobian of the centre point and the sole's rotation and
//! T_s the map from the columns to the world wrench.
//!
//! A sole's wrench is held in the contact wrench cone of its rectangle
//! (Caron, Pham and Nakamura, ICRA 2015): exactly the wrenches that four
//! corner forces, each unilateral and in its friction pyramid, can make.
//! That is 6 columns and 16 rows a sole, where the corner forces take 12
//! columns and 20 rows, and no unloaded corner: a corner without force is
//! a degenerate vertex of its five rows, which the active-set method
//! crosses one facet at a time (docs/experiments/hqp-instruction-counts.md).

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::hqp::Level;
use crate::robot::{FrameKinematics, Robot, RobotData};

/// Corners per sole.
pub const CORNERS: usize = 4;
/// Number of soles the formulation handles.
pub const SOLES: usize = 2;
/// Rows the hard level needs: 6 dynamics + per sole (6 contact + 6 zero-wrench).
pub const HARD_EQUALITY_ROWS: usize = 6 + SOLES * (6 + 6);
/// Rows per sole of the contact wrench cone, then its least normal force.
const ROWS_PER_SOLE: usize = 17;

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
    /// Smallest normal force per corner of a sole in contact, N: the
    /// sole's normal force is held at four times it or more.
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
    /// Per sole, the map from its six wrench columns to generalized forces
    /// (6 × nv): `Tᵀ J_s`, J_s the Jacobian of the rectangle's centre and
    /// the sole's rotation, T the map from the columns to the world wrench.
    sole_jacobians: Vec<DMatrix<f64>>,
    /// Per sole, the wrench in its own frame per unit of each column (see
    /// [`wrench_scales`]).
    sole_scales: [[f64; 6]; SOLES],
    /// Per sole, the centre of its rectangle in its frame, m.
    sole_centres: [nalgebra::Vector2<f64>; SOLES],
    /// Per sole, the rows of its wrench cone over its scaled columns.
    cone_rows: [[[f64; 6]; 16]; SOLES],
    /// world_from_sole rotation of each sole at the last update.
    sole_rotations: [Matrix3<f64>; SOLES],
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
        // The pyramid is inscribed in the friction cone (|f_x|, |f_y| ≤ μ f_n/√2),
        // so no corner force ever asks for more than μ f_n of friction.
        let mu = settings.friction_coefficient / std::f64::consts::SQRT_2;
        let rectangles: [_; SOLES] = std::array::from_fn(|s| sole_rectangle(robot, s));
        let sole_scales = rectangles.map(|(_, half)| wrench_scales(half));
        let cone_rows = std::array::from_fn(|s| {
            let half = rectangles[s].1;
            wrench_cone_rows(mu, half.x, half.y).map(|row| std::array::from_fn(|axis| row[axis] * sole_scales[s][axis]))
        });
        HardConstraints {
            settings,
            nv,
            sole_jacobians: (0..SOLES).map(|_| DMatrix::zeros(6, nv)).collect(),
            sole_rotations: [Matrix3::identity(); SOLES],
            sole_scales,
            sole_centres: rectangles.map(|(centre, _)| centre),
            cone_rows,
            corner_positions: [Vector3::zeros(); SOLES * CORNERS],
            filled_for: None,
            dynamics_rows: vec![0.0; nv],
        }
    }

    /// Number of decision variables: nv + 6 per sole (its wrench's
    /// columns).
    pub fn variable_count(nv: usize) -> usize {
        nv + 6 * SOLES
    }

    /// Inequality rows of the hard level.
    pub fn inequality_rows(robot: &Robot) -> usize {
        SOLES * ROWS_PER_SOLE + 2 * robot.actuated_count()
    }

    pub fn settings(&self) -> &HardSettings {
        &self.settings
    }

    /// Column of sole `s`'s wrench component `axis` (force 0..3, torque
    /// 3..6) in x.
    fn wrench_column(&self, s: usize, axis: usize) -> usize {
        self.nv + 6 * s + axis
    }

    /// Updates the corner positions and the soles' wrench Jacobians from
    /// the model quantities.
    pub fn update_corners(&mut self, robot: &Robot, model: &RobotData) {
        for s in 0..SOLES {
            let frame = &model.frames[model.sole_frame(s)];
            for c in 0..CORNERS {
                let local = robot.soles[s].corners[c];
                self.corner_positions[s * CORNERS + c] = frame.position + frame.rotation * Vector3::new(local.x, local.y, 0.0);
            }
            self.sole_rotations[s] = frame.rotation;
            self.update_sole_jacobian(frame, s);
        }
    }

    /// `Tᵀ J_s` of sole `s` (see `sole_jacobians`): the rectangle centre's
    /// linear velocity `J_v − [r]× J_ω` and the angular velocity, both in
    /// the sole's frame, each row times its column's scale.
    fn update_sole_jacobian(&mut self, frame: &FrameKinematics, s: usize) {
        let centre = self.sole_centres[s];
        let offset = frame.rotation * Vector3::new(centre.x, centre.y, 0.0);
        let skew = Matrix3::new(0.0, -offset.z, offset.y, offset.z, 0.0, -offset.x, -offset.y, offset.x, 0.0);
        let scales = self.sole_scales[s];
        let sole_from_world = frame.rotation.transpose();
        let out = self.sole_jacobians[s].as_mut_slice();
        for (column, frame_column) in out.chunks_exact_mut(6).zip(frame.jacobian.as_slice().chunks_exact(6)) {
            let angular = Vector3::new(frame_column[3], frame_column[4], frame_column[5]);
            let linear = Vector3::new(frame_column[0], frame_column[1], frame_column[2]) - skew * angular;
            let (linear, angular) = (sole_from_world * linear, sole_from_world * angular);
            for axis in 0..3 {
                column[axis] = scales[axis] * linear[axis];
                column[3 + axis] = scales[3 + axis] * angular[axis];
            }
        }
    }

    /// Overwrites the hard level for the given contact set. Equality rows:
    /// 6 free-flyer rows, then per sole 6 contact rows and 6 zero-wrench
    /// rows; inequality rows: per sole the 16 rows of its wrench cone and
    /// one of its least normal force, then one torque row and one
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
            inequality += ROWS_PER_SOLE;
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
        for s in 0..SOLES {
            let jacobian = self.sole_jacobians[s].as_slice();
            for axis in 0..6 {
                let column = &mut matrix[self.wrench_column(s, axis) * rows..];
                for r in 0..6 {
                    column[r] = -jacobian[6 * r + axis];
                }
            }
        }
        for r in 0..6 {
            level.equality_target[r] = -model.bias[r];
        }
    }

    /// Sole `s`'s rows: in contact, the contact condition (2) and its
    /// wrench in the contact wrench cone (3); in the air, a zero wrench.
    /// Its inequality rows start at `inequality`.
    fn fill_sole(&self, model: &RobotData, s: usize, in_contact: bool, level: &mut Level, inequality: usize) {
        let nv = self.nv;
        let row = 6 + s * 12;
        let frame = &model.frames[model.sole_frame(s)];
        if !in_contact {
            // A sole in the air carries no wrench.
            for axis in 0..6 {
                level.equality_matrix[(row + 6 + axis, self.wrench_column(s, axis))] = 1.0;
            }
            return;
        }
        // Contact condition (2) with drift damping: J v̇ = −J̇v − k J v.
        let rows = level.equality_matrix.nrows();
        let (matrix, jacobian) = (level.equality_matrix.as_mut_slice(), frame.jacobian.as_slice());
        for c in 0..nv {
            matrix[c * rows + row..c * rows + row + 6].copy_from_slice(&jacobian[6 * c..6 * c + 6]);
        }
        for r in 0..6 {
            level.equality_target[row + r] = -frame.jdot_v[r] - self.settings.contact_damping * frame.velocity[r];
        }
        for (offset, cone_row) in self.cone_rows[s].iter().enumerate() {
            let r = inequality + offset;
            for (axis, &value) in cone_row.iter().enumerate() {
                level.inequality_matrix[(r, self.wrench_column(s, axis))] = value;
            }
            level.inequality_upper[r] = 0.0;
        }
        if self.settings.min_corner_force > 0.0 {
            let r = inequality + 16;
            level.inequality_matrix[(r, self.wrench_column(s, 2))] = self.sole_scales[s][2];
            level.inequality_lower[r] = CORNERS as f64 * self.settings.min_corner_force;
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
        for s in 0..SOLES {
            let jacobian = self.sole_jacobians[s].as_slice();
            for axis in 0..6 {
                let column = &mut matrix[self.wrench_column(s, axis) * rows + first..];
                for (entry, joint) in column.iter_mut().zip(&robot.joints) {
                    *entry = -jacobian[6 * joint.dof_index + axis];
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
        for (sole, wrench) in self.sole_jacobians.iter().zip(x[nv..].chunks_exact(6)) {
            for (value, jacobian) in forces.iter_mut().zip(sole.as_slice().chunks_exact(6)) {
                for axis in 0..6 {
                    *value -= jacobian[axis] * wrench[axis];
                }
            }
        }
    }

    /// Sole `s`'s wrench (force N, torque N·m, world frame, at the centre
    /// of its rectangle) from x.
    pub fn sole_wrench(&self, x: &nalgebra::DVector<f64>, s: usize) -> (Vector3<f64>, Vector3<f64>) {
        let (force, torque) = self.sole_wrench_local(x, s);
        (self.sole_rotations[s] * force, self.sole_rotations[s] * torque)
    }

    /// [`sole_wrench`](Self::sole_wrench) in the sole's own frame (at the
    /// last update of the corners).
    pub fn sole_wrench_local(&self, x: &nalgebra::DVector<f64>, s: usize) -> (Vector3<f64>, Vector3<f64>) {
        let w = |axis| self.sole_scales[s][axis] * x[self.wrench_column(s, axis)];
        (Vector3::new(w(0), w(1), w(2)), Vector3::new(w(3), w(4), w(5)))
    }
}

/// A sole's wrench in its own frame per unit of each of its columns, for
/// a rectangle of half sizes `half` (m): the columns are scaled so that
/// their squared norm is the least sum of squared corner forces that
/// makes the wrench, `‖f‖²/4 + τ_x²/4y² + τ_y²/4x² + τ_z²/4(x² + y²)`.
/// The final level's `½‖x‖²` then spreads the load as over corner forces,
/// and a unit of any column is of the size of a corner force.
fn wrench_scales(half: nalgebra::Vector2<f64>) -> [f64; 6] {
    let (x, y) = (half.x, half.y);
    [2.0, 2.0, 2.0, 2.0 * y, 2.0 * x, 2.0 * (x * x + y * y).sqrt()]
}

/// Centre and half sizes of sole `s`'s rectangle in its frame, m.
fn sole_rectangle(robot: &Robot, s: usize) -> (nalgebra::Vector2<f64>, nalgebra::Vector2<f64>) {
    let corners = &robot.soles[s].corners;
    let (mut low, mut high) = (corners[0], corners[0]);
    for corner in corners {
        low = low.inf(corner);
        high = high.sup(corner);
    }
    ((low + high) / 2.0, (high - low) / 2.0)
}

/// The contact wrench cone of a rectangle of half sizes `x` × `y` whose
/// corners each hold a force in the pyramid |f_t| ≤ μ f_n, as rows
/// a·(f, τ) ≤ 0 in the rectangle's frame, the wrench taken at its centre:
/// friction, CoP, then the yaw torque between its two bounds.
pub fn wrench_cone_rows(mu: f64, x: f64, y: f64) -> [[f64; 6]; 16] {
    let mut rows = [[0.0; 6]; 16];
    rows[0] = [1.0, 0.0, -mu, 0.0, 0.0, 0.0];
    rows[1] = [-1.0, 0.0, -mu, 0.0, 0.0, 0.0];
    rows[2] = [0.0, 1.0, -mu, 0.0, 0.0, 0.0];
    rows[3] = [0.0, -1.0, -mu, 0.0, 0.0, 0.0];
    rows[4] = [0.0, 0.0, -y, 1.0, 0.0, 0.0];
    rows[5] = [0.0, 0.0, -y, -1.0, 0.0, 0.0];
    rows[6] = [0.0, 0.0, -x, 0.0, 1.0, 0.0];
    rows[7] = [0.0, 0.0, -x, 0.0, -1.0, 0.0];
    let mut r = 8;
    for a in [1.0, -1.0] {
        for b in [1.0, -1.0] {
            // τ_z ≥ −μ(x + y) f_z + |y f_x − μ τ_x| + |x f_y − μ τ_y|.
            rows[r] = [a * y, b * x, -mu * (x + y), -a * mu, -b * mu, -1.0];
            // τ_z ≤ μ(x + y) f_z − |y f_x + μ τ_x| − |x f_y + μ τ_y|.
            rows[r + 1] = [a * y, b * x, -mu * (x + y), a * mu, b * mu, 1.0];
            r += 2;
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::wrench_cone_rows;

    /// The wrench (force, torque at the centre) of corner forces at (±x, ±y, 0).
    fn wrench(x: f64, y: f64, forces: &[[f64; 3]; 4]) -> [f64; 6] {
        let corners = [(x, y), (-x, y), (-x, -y), (x, -y)];
        let mut w = [0.0; 6];
        for (&(px, py), f) in corners.iter().zip(forces) {
            w[0] += f[0];
            w[1] += f[1];
            w[2] += f[2];
            w[3] += py * f[2];
            w[4] -= px * f[2];
            w[5] += px * f[1] - py * f[0];
        }
        w
    }

    fn value(row: &[f64; 6], w: &[f64; 6]) -> f64 {
        row.iter().zip(w).map(|(a, b)| a * b).sum()
    }

    /// Every wrench of corner forces in their pyramids meets every row (to
    /// round-off, 1e-12 of the forces), and every row is met exactly by
    /// one of the 625 wrenches of corners each unloaded or at one of its
    /// pyramid's edges (unit normal force): each row bounds the corner
    /// forces' wrenches and touches them, none is looser than it need be.
    #[test]
    fn the_rows_hold_every_wrench_of_corner_forces_and_touch_the_extreme_ones() {
        let (mu, x, y) = (0.495, 0.115, 0.0655);
        let rows = wrench_cone_rows(mu, x, y);
        let mut next = crate::hqp::test_stream(5);
        for _ in 0..20_000 {
            let forces: [[f64; 3]; 4] = std::array::from_fn(|_| {
                let normal = 500.0 * (next() + 1.0) / 2.0;
                [mu * normal * next(), mu * normal * next(), normal]
            });
            let w = wrench(x, y, &forces);
            assert!(rows.iter().all(|row| value(row, &w) <= 1e-12 * 500.0));
        }
        let mut closest = [f64::NEG_INFINITY; 16];
        let edges = [[0.0; 3], [mu, mu, 1.0], [-mu, mu, 1.0], [-mu, -mu, 1.0], [mu, -mu, 1.0]];
        for choice in 0..625usize {
            let forces: [[f64; 3]; 4] = std::array::from_fn(|k| edges[choice / 5usize.pow(k as u32) % 5]);
            let w = wrench(x, y, &forces);
            for (best, row) in closest.iter_mut().zip(&rows) {
                *best = best.max(value(row, &w));
            }
        }
        for (r, best) in closest.iter().enumerate() {
            assert!(best.abs() <= 1e-12, "row {r}: the edge forces come {best} from it at best");
        }
    }
}
