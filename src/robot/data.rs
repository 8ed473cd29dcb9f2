//! Model quantities from measured state, on the controller's own MuJoCo data.

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Matrix3, Vector3, Vector6};

use super::{Robot, RobotError};
use crate::sim::{BodyId, Data, Frame, SimError, SiteId};

/// Where a tracked frame lives in the model.
#[derive(Clone, Copy, Debug)]
enum FrameSource {
    Site(SiteId),
    Body(BodyId),
}

/// Kinematics of one frame at the current state, all in the world frame.
#[derive(Clone, Debug)]
pub struct FrameKinematics {
    /// Origin, m.
    pub position: Vector3<f64>,
    /// world_from_frame rotation.
    pub rotation: Matrix3<f64>,
    /// Jacobian (6 × nv): rows 0..3 map v to the origin's linear velocity
    /// (m/s), rows 3..6 to the angular velocity (rad/s).
    pub jacobian: DMatrix<f64>,
    /// J v: (linear m/s, angular rad/s).
    pub velocity: Vector6<f64>,
    /// J̇ v: the acceleration at v̇ = 0 without gravity (linear m/s², angular rad/s²).
    pub jdot_v: Vector6<f64>,
    source: FrameSource,
}

/// Buffers for every model quantity a tick needs, allocated once. Fill them
/// with [`RobotData::update`] from measured (q, v); nothing reads the plant.
pub struct RobotData {
    robot: Arc<Robot>,
    data: Data,
    /// Joint-space inertia M (nv × nv), armature included, kg·m².
    pub mass_matrix: DMatrix<f64>,
    /// Bias b = C(q, v) v + g(q) − passive forces (nv), so M v̇ + b = Sᵀτ + J_cᵀ f.
    pub bias: DVector<f64>,
    /// Measured generalised velocity (nv).
    pub velocity: DVector<f64>,
    /// Whole-robot centre of mass, m.
    pub com: Vector3<f64>,
    /// CoM velocity, m/s.
    pub com_velocity: Vector3<f64>,
    /// CoM Jacobian (3 × nv).
    pub com_jacobian: DMatrix<f64>,
    /// J̇_com v, m/s².
    pub com_jdot_v: Vector3<f64>,
    /// Tracked frames: the soles (0, 1), the hands (2 ..), the trunk, the root.
    pub frames: Vec<FrameKinematics>,
    translational: Vec<f64>,
    rotational: Vec<f64>,
    mass_rowmajor: Vec<f64>,
}

impl RobotData {
    /// Allocates every buffer for this robot.
    pub fn new(robot: &Arc<Robot>) -> Result<RobotData, RobotError> {
        let model = &robot.model;
        let nv = model.nv();
        let mut sources: Vec<FrameSource> = robot.soles.iter().map(|s| FrameSource::Site(s.site)).collect();
        sources.extend(robot.hands.iter().map(|h| FrameSource::Site(h.site)));
        sources.push(FrameSource::Body(robot.trunk));
        sources.push(FrameSource::Body(robot.root));
        let frames = sources
            .into_iter()
            .map(|source| FrameKinematics {
                position: Vector3::zeros(),
                rotation: Matrix3::identity(),
                jacobian: DMatrix::zeros(6, nv),
                velocity: Vector6::zeros(),
                jdot_v: Vector6::zeros(),
                source,
            })
            .collect();
        Ok(RobotData {
            robot: Arc::clone(robot),
            data: Data::new(model)?,
            mass_matrix: DMatrix::zeros(nv, nv),
            bias: DVector::zeros(nv),
            velocity: DVector::zeros(nv),
            com: Vector3::zeros(),
            com_velocity: Vector3::zeros(),
            com_jacobian: DMatrix::zeros(3, nv),
            com_jdot_v: Vector3::zeros(),
            frames,
            translational: vec![0.0; 3 * nv],
            rotational: vec![0.0; 3 * nv],
            mass_rowmajor: vec![0.0; nv * nv],
        })
    }

    /// The robot these buffers belong to.
    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// Index of sole `i` (0 or 1) in `frames`.
    pub fn sole_frame(&self, i: usize) -> usize { i }
    /// Index of hand `k` in `frames`.
    pub fn hand_frame(&self, k: usize) -> usize { 2 + k }
    /// Index of the trunk in `frames`.
    pub fn trunk_frame(&self) -> usize { 2 + self.robot.hands.len() }
    /// Index of the root body in `frames`.
    pub fn root_frame(&self) -> usize { 3 + self.robot.hands.len() }

    /// Recomputes everything from measured positions (nq) and velocities (nv).
    /// Allocates nothing.
    pub fn update(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<(), SimError> {
        let model = Arc::clone(&self.robot.model);
        let (nq, nv) = (model.nq(), model.nv());
        if qpos.len() != nq {
            return Err(SimError::BadLength { name: "qpos", expected: nq, got: qpos.len() });
        }
        if qvel.len() != nv {
            return Err(SimError::BadLength { name: "qvel", expected: nv, got: qvel.len() });
        }
        if qpos.iter().chain(qvel).any(|x| !x.is_finite()) {
            return Err(SimError::Invalid("measured state holds a NaN or an infinity".into()));
        }
        let d = &mut self.data;
        d.qpos_mut().copy_from_slice(qpos);
        d.qvel_mut().copy_from_slice(qvel);
        d.kinematics();
        d.com_pos();
        d.crb();
        d.com_vel();
        d.passive();
        d.rne_bias();
        d.velocity_product_accelerations();

        d.full_mass_matrix(&mut self.mass_rowmajor)?;
        // M is symmetric, so its row-major copy is also its column-major storage.
        self.mass_matrix.as_mut_slice().copy_from_slice(&self.mass_rowmajor);
        for i in 0..nv {
            self.bias[i] = d.qfrc_bias()[i] - d.qfrc_passive()[i];
        }
        self.velocity.as_mut_slice().copy_from_slice(qvel);

        for frame in &mut self.frames {
            let (position, rotation, accel) = match frame.source {
                FrameSource::Site(site) => {
                    d.jacobian_site(site, &mut self.translational, &mut self.rotational)?;
                    (d.site_position(site), d.site_rotation(site), d.frame_acceleration(Frame::Site(site)))
                }
                FrameSource::Body(body) => {
                    d.jacobian_body(body, &mut self.translational, &mut self.rotational)?;
                    (d.body_position(body), d.body_rotation(body), d.frame_acceleration(Frame::Body(body)))
                }
            };
            frame.position = Vector3::from(position);
            frame.rotation = Matrix3::from_row_slice(&rotation);
            copy_rows(&self.translational, nv, &mut frame.jacobian, 0);
            copy_rows(&self.rotational, nv, &mut frame.jacobian, 3);
            frame.jacobian.mul_to(&self.velocity, &mut frame.velocity);
            // MuJoCo orders [angular; linear]; the frames use [linear; angular].
            frame.jdot_v = Vector6::new(accel[3], accel[4], accel[5], accel[0], accel[1], accel[2]);
        }

        self.com = Vector3::from(d.subtree_com_of(self.robot.root));
        self.update_com_motion();
        Ok(())
    }
}

impl RobotData {
    /// The CoM Jacobian and J̇_com v from the free flyer's translational rows
    /// of M v̇ + c, which are the robot's total momentum rate: the root's
    /// three translational coordinates move every body alike, in the world
    /// frame, so `M[0..3, :] v = m ċ` and `M[0..3, :] v̇ + c[0..3] = m c̈ − m g`
    /// (c with gravity, without passive forces). One row scan instead of a
    /// Jacobian per body; cross-checked against MuJoCo's subtree Jacobian
    /// and a finite difference in the tests.
    fn update_com_motion(&mut self) {
        let nv = self.velocity.len();
        let mass = self.robot.mass;
        for (column, entries) in self.com_jacobian.as_mut_slice().chunks_exact_mut(3).enumerate() {
            for (row, entry) in entries.iter_mut().enumerate() {
                *entry = self.mass_rowmajor[row * nv + column] / mass;
            }
        }
        self.com_jacobian.mul_to(&self.velocity, &mut self.com_velocity);
        let gravity = self.robot.model.gravity();
        let bias = self.data.qfrc_bias();
        for axis in 0..3 {
            self.com_jdot_v[axis] = bias[axis] / mass + gravity[axis];
        }
    }
}

/// Copies a 3 × nv row-major block into rows `first..first+3` of `out`
/// (column-major: one column's three entries at a time).
fn copy_rows(rowmajor: &[f64], nv: usize, out: &mut DMatrix<f64>, first: usize) {
    let rows = out.nrows();
    let (top, middle, bottom) = (&rowmajor[..nv], &rowmajor[nv..2 * nv], &rowmajor[2 * nv..3 * nv]);
    for (c, column) in out.as_mut_slice().chunks_exact_mut(rows).enumerate().take(nv) {
        let block = &mut column[first..first + 3];
        block[0] = top[c];
        block[1] = middle[c];
        block[2] = bottom[c];
    }
}
