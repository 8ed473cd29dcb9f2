//! Simulation state (`mjData`) and the MuJoCo algorithms that fill it.

use std::ptr::NonNull;
use std::sync::Arc;

use super::error::{take_error, SimError};
use super::ffi;
use super::model::{BodyId, GeomId, KeyId, Model, SiteId};

/// One contact from MuJoCo's collision detection. Only the fall detector and
/// logging read these: a controller must not (see the design notes).
#[derive(Clone, Copy, Debug)]
pub struct Contact {
    pub geom1: GeomId,
    pub geom2: GeomId,
    /// Signed distance between the geoms, m (negative: penetration).
    pub distance: f64,
    /// Contact point in the world frame, m.
    pub position: [f64; 3],
}

/// The kinds of frame MuJoCo can report velocities and accelerations for.
#[derive(Clone, Copy, Debug)]
pub enum Frame {
    /// A site.
    Site(SiteId),
    /// A body's inertial frame (its centre of mass).
    BodyCom(BodyId),
    /// A body's own frame.
    Body(BodyId),
}

impl Frame {
    fn raw(self) -> (i32, i32) {
        match self {
            Frame::Site(id) => (ffi::mjOBJ_SITE as i32, id.0 as i32),
            Frame::BodyCom(id) => (ffi::mjOBJ_BODY as i32, id.0 as i32),
            Frame::Body(id) => (ffi::mjOBJ_XBODY as i32, id.0 as i32),
        }
    }
}

/// Warnings that mean MuJoCo found a non-finite state and reset it.
const DIVERGENCE_WARNINGS: [(usize, &str); 3] = [
    (ffi::mjWARN_BADQPOS as usize, "non-finite qpos"),
    (ffi::mjWARN_BADQVEL as usize, "non-finite qvel"),
    (ffi::mjWARN_BADQACC as usize, "non-finite or huge qacc"),
];

/// An `mjData` bound to the model it was made for. Every buffer is allocated
/// once, here; the algorithms below only fill them.
pub struct Data {
    ptr: NonNull<ffi::mjData>,
    model: Arc<Model>,
    divergences_seen: [i32; 3],
}

// SAFETY: an mjData is plain memory owned by this value; MuJoCo keeps no
// thread-local state in it, so moving it to another thread is sound.
unsafe impl Send for Data {}

impl Drop for Data {
    fn drop(&mut self) {
        // SAFETY: ptr came from mj_makeData and is freed exactly once here.
        unsafe { ffi::mj_deleteData(self.ptr.as_ptr()) }
    }
}

macro_rules! view {
    ($(#[$doc:meta])* $get:ident, $get_mut:ident, $field:ident, $len:expr) => {
        $(#[$doc])*
        pub fn $get(&self) -> &[f64] {
            let len = $len(self.model.raw());
            // SAFETY: MuJoCo allocates this array with exactly `len` entries for
            // the life of the mjData, and &self prevents concurrent mutation.
            unsafe { std::slice::from_raw_parts(self.raw().$field, len) }
        }
        $(#[$doc])*
        pub fn $get_mut(&mut self) -> &mut [f64] {
            let len = $len(self.model.raw());
            // SAFETY: as above, with &mut self giving exclusive access.
            unsafe { std::slice::from_raw_parts_mut(self.raw_mut().$field, len) }
        }
    };
}

impl Data {
    /// Allocates the data of a model, at the model's default state.
    pub fn new(model: &Arc<Model>) -> Result<Data, SimError> {
        // SAFETY: the model pointer is valid; mj_makeData returns null on failure.
        let raw = unsafe { ffi::mj_makeData(model.as_ptr()) };
        take_error("mj_makeData")?;
        let ptr = NonNull::new(raw).ok_or(SimError::Mujoco { during: "mj_makeData", message: "allocation failed".into() })?;
        let mut data = Data { ptr, model: Arc::clone(model), divergences_seen: [0; 3] };
        data.sync_divergences();
        Ok(data)
    }

    /// The model this data belongs to.
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    fn raw(&self) -> &ffi::mjData {
        // SAFETY: ptr is valid for the life of self.
        unsafe { self.ptr.as_ref() }
    }

    fn raw_mut(&mut self) -> &mut ffi::mjData {
        // SAFETY: ptr is valid and &mut self is exclusive.
        unsafe { self.ptr.as_mut() }
    }

    fn m(&self) -> *const ffi::mjModel {
        self.model.as_ptr()
    }

    fn d(&mut self) -> *mut ffi::mjData {
        self.ptr.as_ptr()
    }

    fn sync_divergences(&mut self) {
        let warnings = self.raw().warning;
        for (slot, (warning, _)) in self.divergences_seen.iter_mut().zip(DIVERGENCE_WARNINGS) {
            *slot = warnings[warning].number;
        }
    }

    /// Turns MuJoCo's error hook and its divergence warnings into a Result.
    fn check(&mut self, during: &'static str) -> Result<(), SimError> {
        take_error(during)?;
        for (k, (warning, what)) in DIVERGENCE_WARNINGS.iter().enumerate() {
            let number = self.raw().warning[*warning].number;
            if number != self.divergences_seen[k] {
                self.divergences_seen[k] = number;
                return Err(SimError::Unstable { time: self.time(), what: what.to_string() });
            }
        }
        Ok(())
    }

    view!(/// Generalised positions (nq).
        qpos, qpos_mut, qpos, |m: &ffi::mjModel| m.nq as usize);
    view!(/// Generalised velocities (nv).
        qvel, qvel_mut, qvel, |m: &ffi::mjModel| m.nv as usize);
    view!(/// Generalised accelerations (nv).
        qacc, qacc_mut, qacc, |m: &ffi::mjModel| m.nv as usize);
    view!(/// Actuator controls (nu); torques, N·m, for motors with gear 1.
        ctrl, ctrl_mut, ctrl, |m: &ffi::mjModel| m.nu as usize);
    view!(/// Sensor outputs (nsensordata).
        sensordata, sensordata_mut, sensordata, |m: &ffi::mjModel| m.nsensordata as usize);
    view!(/// Bias forces C(q, v) v + g(q) (nv), from `rne` or `forward`.
        qfrc_bias, qfrc_bias_mut, qfrc_bias, |m: &ffi::mjModel| m.nv as usize);
    view!(/// Passive forces (springs, damping) (nv).
        qfrc_passive, qfrc_passive_mut, qfrc_passive, |m: &ffi::mjModel| m.nv as usize);
    view!(/// Output of inverse dynamics (nv).
        qfrc_inverse, qfrc_inverse_mut, qfrc_inverse, |m: &ffi::mjModel| m.nv as usize);
    view!(/// Applied generalised forces (nv).
        qfrc_applied, qfrc_applied_mut, qfrc_applied, |m: &ffi::mjModel| m.nv as usize);
    view!(/// Applied Cartesian wrenches per body, torque then force (nbody × 6).
        xfrc_applied, xfrc_applied_mut, xfrc_applied, |m: &ffi::mjModel| 6 * m.nbody as usize);
    view!(/// Mocap body positions (nmocap × 3).
        mocap_pos, mocap_pos_mut, mocap_pos, |m: &ffi::mjModel| 3 * m.nmocap as usize);
    view!(/// Body frame positions (nbody × 3), after kinematics.
        xpos, xpos_mut, xpos, |m: &ffi::mjModel| 3 * m.nbody as usize);
    view!(/// Body frame orientations, row-major (nbody × 9), after kinematics.
        xmat, xmat_mut, xmat, |m: &ffi::mjModel| 9 * m.nbody as usize);
    view!(/// Body centres of mass (nbody × 3), after kinematics.
        xipos, xipos_mut, xipos, |m: &ffi::mjModel| 3 * m.nbody as usize);
    view!(/// Site positions (nsite × 3), after kinematics.
        site_xpos, site_xpos_mut, site_xpos, |m: &ffi::mjModel| 3 * m.nsite as usize);
    view!(/// Site orientations, row-major (nsite × 9), after kinematics.
        site_xmat, site_xmat_mut, site_xmat, |m: &ffi::mjModel| 9 * m.nsite as usize);
    view!(/// Subtree centres of mass (nbody × 3), after `com_pos`.
        subtree_com, subtree_com_mut, subtree_com, |m: &ffi::mjModel| 3 * m.nbody as usize);
    view!(/// Body spatial accelerations in the CoM-based frame (nbody × 6).
        cacc, cacc_mut, cacc, |m: &ffi::mjModel| 6 * m.nbody as usize);
    view!(/// Time derivative of the dof motion axes (nv × 6), after `com_vel`.
        cdof_dot, cdof_dot_mut, cdof_dot, |m: &ffi::mjModel| 6 * m.nv as usize);
    view!(/// Geom positions (ngeom × 3), after kinematics.
        geom_xpos, geom_xpos_mut, geom_xpos, |m: &ffi::mjModel| 3 * m.ngeom as usize);

    /// Simulation time, s.
    pub fn time(&self) -> f64 {
        self.raw().time
    }

    /// Sets the simulation time, s.
    pub fn set_time(&mut self, time: f64) {
        self.raw_mut().time = time;
    }

    /// Resets to the model's default state (qpos0, zero velocity, t = 0).
    pub fn reset(&mut self) {
        // SAFETY: model and data match (the data was made from this model).
        unsafe { ffi::mj_resetData(self.m(), self.d()) };
        self.sync_divergences();
    }

    /// Resets to a keyframe.
    pub fn reset_to_keyframe(&mut self, key: KeyId) -> Result<(), SimError> {
        if key.0 >= self.model.nkey() {
            return Err(SimError::Invalid(format!("keyframe {} out of range", key.0)));
        }
        // SAFETY: model and data match, and key < nkey.
        unsafe { ffi::mj_resetDataKeyframe(self.m(), self.d(), key.0 as i32) };
        self.sync_divergences();
        take_error("mj_resetDataKeyframe")
    }

    /// Full forward dynamics at the current state (no integration).
    pub fn forward(&mut self) -> Result<(), SimError> {
        // SAFETY: model and data match.
        unsafe { ffi::mj_forward(self.m(), self.d()) };
        self.check("mj_forward")
    }

    /// One physics step with the controls currently in `ctrl`.
    pub fn step(&mut self) -> Result<(), SimError> {
        // SAFETY: model and data match.
        unsafe { ffi::mj_step(self.m(), self.d()) };
        self.check("mj_step")
    }

    /// First half of a step: positions, velocities and sensors of the current
    /// state. Write `ctrl` after it, then call [`Data::step2`].
    pub fn step1(&mut self) -> Result<(), SimError> {
        // SAFETY: model and data match.
        unsafe { ffi::mj_step1(self.m(), self.d()) };
        self.check("mj_step1")
    }

    /// Second half of a step: actuation, acceleration, integration.
    pub fn step2(&mut self) -> Result<(), SimError> {
        // SAFETY: model and data match.
        unsafe { ffi::mj_step2(self.m(), self.d()) };
        self.check("mj_step2")
    }

    /// Inverse dynamics: `qfrc_inverse` from qpos, qvel, qacc.
    pub fn inverse(&mut self) -> Result<(), SimError> {
        // SAFETY: model and data match.
        unsafe { ffi::mj_inverse(self.m(), self.d()) };
        self.check("mj_inverse")
    }

    /// Forward kinematics: body, geom and site poses from qpos.
    pub fn kinematics(&mut self) {
        // SAFETY: model and data match.
        unsafe { ffi::mj_kinematics(self.m(), self.d()) }
    }

    /// Subtree centres of mass and the CoM-based dof axes; needs `kinematics`.
    pub fn com_pos(&mut self) {
        // SAFETY: model and data match.
        unsafe { ffi::mj_comPos(self.m(), self.d()) }
    }

    /// Composite rigid body inertias and the joint-space inertia `qM`; needs `com_pos`.
    pub fn crb(&mut self) {
        // SAFETY: model and data match.
        unsafe { ffi::mj_crb(self.m(), self.d()) }
    }

    /// Body velocities and `cdof_dot`; needs `com_pos` and qvel.
    pub fn com_vel(&mut self) {
        // SAFETY: model and data match.
        unsafe { ffi::mj_comVel(self.m(), self.d()) }
    }

    /// Passive forces into `qfrc_passive`; needs `com_vel`.
    pub fn passive(&mut self) {
        // SAFETY: model and data match.
        unsafe { ffi::mj_passive(self.m(), self.d()) }
    }

    /// Recursive Newton-Euler into `qfrc_bias` (with `with_acceleration`
    /// false: C(q, v) v + g(q)); needs `com_vel`.
    pub fn rne_bias(&mut self) {
        let bias = self.raw().qfrc_bias;
        // SAFETY: model and data match; qfrc_bias has nv entries and
        // mj_rne reads only qpos-derived fields, qvel and the stack.
        unsafe { ffi::mj_rne(self.m(), self.d(), 0, bias) }
    }

    /// Dense joint-space inertia M (nv × nv, row-major) into `out`; needs `crb`.
    pub fn full_mass_matrix(&self, out: &mut [f64]) -> Result<(), SimError> {
        let nv = self.model.nv();
        if out.len() != nv * nv {
            return Err(SimError::BadLength { name: "mass matrix", expected: nv * nv, got: out.len() });
        }
        // SAFETY: out holds nv² entries; qM has nM entries as mj_fullM expects.
        unsafe { ffi::mj_fullM(self.m(), out.as_mut_ptr(), self.raw().qM) };
        Ok(())
    }

    fn check_jacobian(&self, name: &'static str, buffer: &[f64]) -> Result<(), SimError> {
        let expected = 3 * self.model.nv();
        if buffer.len() != expected {
            return Err(SimError::BadLength { name, expected, got: buffer.len() });
        }
        Ok(())
    }

    /// Site Jacobians, translational and rotational (each 3 × nv, row-major,
    /// world frame); needs `com_pos`.
    pub fn jacobian_site(&mut self, site: SiteId, translational: &mut [f64], rotational: &mut [f64]) -> Result<(), SimError> {
        self.check_jacobian("translational Jacobian", translational)?;
        self.check_jacobian("rotational Jacobian", rotational)?;
        // SAFETY: both buffers hold 3·nv entries; site < nsite by construction of SiteId.
        unsafe { ffi::mj_jacSite(self.m(), self.d(), translational.as_mut_ptr(), rotational.as_mut_ptr(), site.0 as i32) };
        Ok(())
    }

    /// Jacobians of a body's frame origin (each 3 × nv, row-major, world frame).
    pub fn jacobian_body(&mut self, body: BodyId, translational: &mut [f64], rotational: &mut [f64]) -> Result<(), SimError> {
        self.check_jacobian("translational Jacobian", translational)?;
        self.check_jacobian("rotational Jacobian", rotational)?;
        // SAFETY: both buffers hold 3·nv entries; body < nbody.
        unsafe { ffi::mj_jacBody(self.m(), self.d(), translational.as_mut_ptr(), rotational.as_mut_ptr(), body.0 as i32) };
        Ok(())
    }

    /// Jacobian of the centre of mass of a body's subtree (3 × nv, row-major).
    pub fn jacobian_subtree_com(&mut self, body: BodyId, translational: &mut [f64]) -> Result<(), SimError> {
        self.check_jacobian("CoM Jacobian", translational)?;
        // SAFETY: the buffer holds 3·nv entries; body < nbody.
        unsafe { ffi::mj_jacSubtreeCom(self.m(), self.d(), translational.as_mut_ptr(), body.0 as i32) };
        Ok(())
    }

    /// Velocity of a frame, [angular; linear] in the world frame (rad/s, m/s);
    /// needs `com_vel`.
    pub fn frame_velocity(&self, frame: Frame) -> [f64; 6] {
        let (kind, id) = frame.raw();
        let mut out = [0.0; 6];
        // SAFETY: id is valid for kind; out holds 6 entries.
        unsafe { ffi::mj_objectVelocity(self.m(), self.ptr.as_ptr(), kind, id, out.as_mut_ptr(), 0) };
        out
    }

    /// Acceleration of a frame from `cacc`, [angular; linear] in the world
    /// frame, with the centripetal term MuJoCo adds for a point.
    pub fn frame_acceleration(&self, frame: Frame) -> [f64; 6] {
        let (kind, id) = frame.raw();
        let mut out = [0.0; 6];
        // SAFETY: id is valid for kind; out holds 6 entries.
        unsafe { ffi::mj_objectAcceleration(self.m(), self.ptr.as_ptr(), kind, id, out.as_mut_ptr(), 0) };
        out
    }

    /// Integrates positions: qpos ← qpos ⊕ qvel·dt, on the manifold.
    pub fn integrate_positions(&self, qpos: &mut [f64], qvel: &[f64], dt: f64) -> Result<(), SimError> {
        let (nq, nv) = (self.model.nq(), self.model.nv());
        if qpos.len() != nq || qvel.len() != nv {
            return Err(SimError::BadLength { name: "qpos/qvel", expected: nq, got: qpos.len() });
        }
        // SAFETY: lengths checked above.
        unsafe { ffi::mj_integratePos(self.m(), qpos.as_mut_ptr(), qvel.as_ptr(), dt) };
        Ok(())
    }

    /// Number of contacts found by the last collision detection.
    pub fn contact_count(&self) -> usize {
        self.raw().ncon.max(0) as usize
    }

    /// The i-th contact of the last collision detection.
    pub fn contact(&self, i: usize) -> Option<Contact> {
        if i >= self.contact_count() {
            return None;
        }
        // SAFETY: i < ncon ≤ nconmax, the length of the contact array.
        let c = unsafe { &*self.raw().contact.add(i) };
        Some(Contact { geom1: GeomId(c.geom1 as usize), geom2: GeomId(c.geom2 as usize), distance: c.dist, position: c.pos })
    }

    /// Position of a site in the world frame, m; needs `kinematics`.
    pub fn site_position(&self, site: SiteId) -> [f64; 3] {
        let p = &self.site_xpos()[3 * site.0..3 * site.0 + 3];
        [p[0], p[1], p[2]]
    }

    /// Orientation of a site in the world frame, row-major; needs `kinematics`.
    pub fn site_rotation(&self, site: SiteId) -> [f64; 9] {
        let mut r = [0.0; 9];
        r.copy_from_slice(&self.site_xmat()[9 * site.0..9 * site.0 + 9]);
        r
    }

    /// Position of a body's frame in the world, m; needs `kinematics`.
    pub fn body_position(&self, body: BodyId) -> [f64; 3] {
        let p = &self.xpos()[3 * body.0..3 * body.0 + 3];
        [p[0], p[1], p[2]]
    }

    /// Orientation of a body's frame in the world, row-major; needs `kinematics`.
    pub fn body_rotation(&self, body: BodyId) -> [f64; 9] {
        let mut r = [0.0; 9];
        r.copy_from_slice(&self.xmat()[9 * body.0..9 * body.0 + 9]);
        r
    }

    /// Centre of mass of a body's subtree, m; needs `com_pos`.
    pub fn subtree_com_of(&self, body: BodyId) -> [f64; 3] {
        let p = &self.subtree_com()[3 * body.0..3 * body.0 + 3];
        [p[0], p[1], p[2]]
    }

    /// Copies the whole state of another data of the same model into this one.
    pub fn copy_from(&mut self, other: &Data) -> Result<(), SimError> {
        if !Arc::ptr_eq(&self.model, &other.model) {
            return Err(SimError::Invalid("copy between data of different models".into()));
        }
        // SAFETY: both data were made for this model; mj_copyData copies buffers
        // of identical sizes and returns dest.
        unsafe { ffi::mj_copyData(self.d(), self.m(), other.ptr.as_ptr()) };
        self.sync_divergences();
        take_error("mj_copyData")
    }

    /// Fills `cacc` with each body's acceleration at zero joint acceleration
    /// and without gravity, the velocity-product term that J̇v needs (MuJoCo
    /// 2.2 has no mj_jacDot). It is the forward pass of recursive Newton-Euler
    /// with qacc = 0: cacc(body) = cacc(parent) + Σ cdof_dot·qvel over the
    /// body's dofs. Needs `com_vel`. Read the result with `frame_acceleration`.
    pub fn velocity_product_accelerations(&mut self) {
        let model = Arc::clone(&self.model);
        let qvel = self.raw().qvel;
        let cdof_dot = self.raw().cdof_dot;
        let cacc = self.cacc_mut();
        cacc[..6].fill(0.0);
        for body in 1..model.nbody() {
            let id = BodyId(body);
            let parent = model.body_parent(id).0;
            let (dof_start, dof_count) = model.body_dofs(id);
            for k in 0..6 {
                let mut a = cacc[6 * parent + k];
                for dof in dof_start..dof_start + dof_count {
                    // SAFETY: dof < nv; cdof_dot holds 6·nv and qvel nv entries.
                    a += unsafe { *cdof_dot.add(6 * dof + k) * *qvel.add(dof) };
                }
                cacc[6 * body + k] = a;
            }
        }
    }

    pub(crate) fn as_mut_ptr(&mut self) -> *mut ffi::mjData {
        self.ptr.as_ptr()
    }

    /// The `mjData` pointer, for the C ABI (`capi`) and its tests; valid
    /// while the data lives, and only while no other borrow of it is in use.
    pub fn as_raw_mut(&mut self) -> *mut ffi::mjData {
        self.ptr.as_ptr()
    }
}
