//! The immutable MuJoCo model: loading, sizes, and typed ids by name.

use std::ffi::{c_char, CStr, CString};
use std::path::Path;
use std::ptr::NonNull;

use super::error::{initialise, take_error, SimError};
use super::ffi;

macro_rules! typed_id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(pub(crate) usize);
        impl $name {
            /// The index into MuJoCo's arrays.
            pub fn index(self) -> usize { self.0 }
        }
    };
}
typed_id!(/// A body of the model.
    BodyId);
typed_id!(/// A site (a frame attached to a body).
    SiteId);
typed_id!(/// A joint.
    JointId);
typed_id!(/// An actuator.
    ActuatorId);
typed_id!(/// A sensor.
    SensorId);
typed_id!(/// A geom.
    GeomId);
typed_id!(/// A keyframe.
    KeyId);
typed_id!(/// A camera.
    CameraId);

/// An MJCF model compiled by MuJoCo. Immutable once loaded: share it with
/// `Arc` between the plant's data and the controller's.
pub struct Model {
    ptr: NonNull<ffi::mjModel>,
    source_name: String,
}

// SAFETY: MuJoCo never mutates an mjModel after compilation through the
// functions this layer exposes (they all take `const mjModel*`), so sharing
// it between threads is sound; the model owns no thread-affine resource.
unsafe impl Send for Model {}
// SAFETY: see Send: all access through &Model is read-only.
unsafe impl Sync for Model {}

impl Drop for Model {
    fn drop(&mut self) {
        // SAFETY: ptr came from mj_loadXML and is freed exactly once here.
        unsafe { ffi::mj_deleteModel(self.ptr.as_ptr()) }
    }
}

const ERROR_BUFFER: usize = 1024;

impl Model {
    /// Loads and compiles an MJCF file. Relative asset paths resolve against
    /// the file's folder, as MuJoCo does.
    pub fn from_xml_file(path: impl AsRef<Path>) -> Result<Model, SimError> {
        initialise()?;
        let path = path.as_ref();
        if !path.is_file() {
            return Err(SimError::MissingFile { path: path.to_path_buf() });
        }
        let c_path = CString::new(path.to_string_lossy().as_bytes())
            .map_err(|_| SimError::Invalid(format!("path {} contains a NUL byte", path.display())))?;
        let mut error = [0 as c_char; ERROR_BUFFER];
        // SAFETY: c_path is NUL-terminated, the VFS may be null, and MuJoCo writes
        // at most ERROR_BUFFER bytes (NUL included) into `error`.
        let raw = unsafe {
            ffi::mj_loadXML(c_path.as_ptr(), std::ptr::null(), error.as_mut_ptr(), ERROR_BUFFER as i32)
        };
        Self::finish_load(raw, &error, path.display().to_string())
    }

    /// Compiles an MJCF document held in memory (through MuJoCo's virtual file
    /// system, so nothing is written to disk). The document cannot refer to
    /// asset files.
    pub fn from_xml_string(xml: &str) -> Result<Model, SimError> {
        initialise()?;
        const NAME: &str = "model.xml";
        let source_name = String::from("<xml string>");
        let bytes = xml.as_bytes();
        let size = i32::try_from(bytes.len())
            .map_err(|_| SimError::Invalid("XML document larger than 2 GiB".into()))?;
        // The VFS is a 2 MB struct: keep it off the stack.
        let mut vfs: Box<ffi::mjVFS> = Box::default();
        let c_name = CString::new(NAME).map_err(|_| SimError::Invalid("file name".into()))?;
        // SAFETY: vfs is a valid, zeroed mjVFS; mj_defaultVFS only writes to it.
        unsafe { ffi::mj_defaultVFS(vfs.as_mut()) };
        // SAFETY: vfs is initialised; c_name is NUL-terminated.
        let status = unsafe { ffi::mj_makeEmptyFileVFS(vfs.as_mut(), c_name.as_ptr(), size) };
        if status != 0 {
            return Err(SimError::Load { source_name, message: "MuJoCo's virtual file system refused the document".into() });
        }
        // SAFETY: mj_findFileVFS returns the index of the file just made.
        let index = unsafe { ffi::mj_findFileVFS(vfs.as_ref(), c_name.as_ptr()) };
        let result = if index < 0 {
            Err(SimError::Load { source_name: source_name.clone(), message: "virtual file vanished".into() })
        } else {
            // SAFETY: the VFS allocated `size` bytes for this file.
            unsafe {
                let data = vfs.filedata[index as usize] as *mut u8;
                std::ptr::copy_nonoverlapping(bytes.as_ptr(), data, bytes.len());
            }
            let mut error = [0 as c_char; ERROR_BUFFER];
            // SAFETY: as in from_xml_file, with a valid VFS holding the file.
            let raw = unsafe {
                ffi::mj_loadXML(c_name.as_ptr(), vfs.as_ref(), error.as_mut_ptr(), ERROR_BUFFER as i32)
            };
            Self::finish_load(raw, &error, source_name)
        };
        // SAFETY: frees the buffers the VFS allocated; vfs itself is a Box.
        unsafe { ffi::mj_deleteVFS(vfs.as_mut()) };
        result
    }

    fn finish_load(raw: *mut ffi::mjModel, error: &[c_char], source_name: String) -> Result<Model, SimError> {
        // SAFETY: MuJoCo NUL-terminates the error buffer it was given.
        let message = unsafe { CStr::from_ptr(error.as_ptr()) }.to_string_lossy().trim().to_string();
        take_error("mj_loadXML").map_err(|e| SimError::Load { source_name: source_name.clone(), message: e.to_string() })?;
        match NonNull::new(raw) {
            Some(ptr) => Ok(Model { ptr, source_name }),
            None => Err(SimError::Load {
                source_name,
                message: if message.is_empty() { "unknown compiler error".into() } else { message },
            }),
        }
    }

    /// A copy (`mj_copyModel`) of a model compiled elsewhere, e.g. by the
    /// host that loads the C library: the copy is owned, the original stays
    /// the caller's. `source_name` names it in messages.
    ///
    /// # Safety
    /// `raw` must point to a valid `mjModel` of MuJoCo 2.2.2's layout that
    /// no one mutates during the call.
    pub(crate) unsafe fn copy_from_raw(raw: *const ffi::mjModel, source_name: String) -> Result<Model, SimError> {
        initialise()?;
        if raw.is_null() {
            return Err(SimError::Invalid("the model pointer is NULL".into()));
        }
        // SAFETY: the caller guarantees `raw` is a valid model; a null
        // destination asks MuJoCo to allocate the copy.
        let copy = unsafe { ffi::mj_copyModel(std::ptr::null_mut(), raw) };
        take_error("mj_copyModel")?;
        NonNull::new(copy)
            .map(|ptr| Model { ptr, source_name })
            .ok_or(SimError::Mujoco { during: "mj_copyModel", message: "allocation failed".into() })
    }

    /// The first way `other` differs from this model in what a controller
    /// relies on: the sizes (nq, nv, nu, nbody, njnt, nsensordata, nmocap),
    /// then the joint, actuator and body names in order. `None` when they agree.
    pub fn first_difference(&self, other: &Model) -> Option<String> {
        let (a, b) = (self.raw(), other.raw());
        for (what, mine, theirs) in [
            ("nq", a.nq, b.nq),
            ("nv", a.nv, b.nv),
            ("nu", a.nu, b.nu),
            ("nbody", a.nbody, b.nbody),
            ("njnt", a.njnt, b.njnt),
            ("nsensordata", a.nsensordata, b.nsensordata),
            ("nmocap", a.nmocap, b.nmocap),
        ] {
            if mine != theirs {
                return Some(format!("{what} is {theirs} in {}, {mine} in {}", other.source_name, self.source_name));
            }
        }
        for (kind, label, count) in [
            (ffi::mjOBJ_JOINT, "joint", self.njnt()),
            (ffi::mjOBJ_ACTUATOR, "actuator", self.nu()),
            (ffi::mjOBJ_BODY, "body", self.nbody()),
        ] {
            for id in 0..count {
                let (mine, theirs) = (self.name_of(kind, id), other.name_of(kind, id));
                if mine != theirs {
                    return Some(format!(
                        "{label} {id} is {theirs:?} in {}, {mine:?} in {}",
                        other.source_name, self.source_name
                    ));
                }
            }
        }
        None
    }

    pub(crate) fn raw(&self) -> &ffi::mjModel {
        // SAFETY: ptr is valid for the life of self and only read through &.
        unsafe { self.ptr.as_ref() }
    }

    pub(crate) fn as_ptr(&self) -> *const ffi::mjModel {
        self.ptr.as_ptr()
    }

    /// The `mjModel` pointer, for the C ABI (`capi`) and its tests; valid
    /// while the model lives.
    pub fn as_raw(&self) -> *const ffi::mjModel {
        self.ptr.as_ptr()
    }

    /// Where the model came from (file path or `<xml string>`), for messages.
    pub fn source_name(&self) -> &str {
        &self.source_name
    }

    /// Number of generalised coordinates.
    pub fn nq(&self) -> usize { self.raw().nq as usize }
    /// Number of degrees of freedom.
    pub fn nv(&self) -> usize { self.raw().nv as usize }
    /// Number of actuators.
    pub fn nu(&self) -> usize { self.raw().nu as usize }
    /// Number of bodies, the world included.
    pub fn nbody(&self) -> usize { self.raw().nbody as usize }
    /// Number of geoms.
    pub fn ngeom(&self) -> usize { self.raw().ngeom as usize }
    /// Number of sites.
    pub fn nsite(&self) -> usize { self.raw().nsite as usize }
    /// Number of joints.
    pub fn njnt(&self) -> usize { self.raw().njnt as usize }
    /// Number of sensor output values (the length of sensordata).
    pub fn nsensordata(&self) -> usize { self.raw().nsensordata as usize }
    /// Number of keyframes.
    pub fn nkey(&self) -> usize { self.raw().nkey as usize }
    /// Number of mocap bodies.
    pub fn nmocap(&self) -> usize { self.raw().nmocap as usize }
    /// Physics timestep, s.
    pub fn timestep(&self) -> f64 { self.raw().opt.timestep }
    /// Gravity vector in the world frame, m/s².
    pub fn gravity(&self) -> [f64; 3] { self.raw().opt.gravity }

    fn ids(&self, kind: ffi::mjtObj) -> usize {
        let m = self.raw();
        (match kind {
            ffi::mjOBJ_BODY => m.nbody,
            ffi::mjOBJ_SITE => m.nsite,
            ffi::mjOBJ_JOINT => m.njnt,
            ffi::mjOBJ_ACTUATOR => m.nu,
            ffi::mjOBJ_SENSOR => m.nsensor,
            ffi::mjOBJ_GEOM => m.ngeom,
            ffi::mjOBJ_KEY => m.nkey,
            ffi::mjOBJ_CAMERA => m.ncam,
            _ => 0,
        }) as usize
    }

    /// The name of object `id` of `kind`, or "" when it has none.
    fn name_of(&self, kind: ffi::mjtObj, id: usize) -> String {
        // SAFETY: id < count for kind; mj_id2name returns null or a NUL-terminated
        // string owned by the model.
        let raw = unsafe { ffi::mj_id2name(self.as_ptr(), kind as i32, id as i32) };
        if raw.is_null() {
            String::new()
        } else {
            // SAFETY: non-null, NUL-terminated, lives as long as the model.
            unsafe { CStr::from_ptr(raw) }.to_string_lossy().into_owned()
        }
    }

    fn lookup(&self, kind: ffi::mjtObj, label: &'static str, name: &str) -> Result<usize, SimError> {
        let unknown = |hint: String| SimError::UnknownName {
            what: self.source_name.clone(),
            kind: label,
            name: name.to_string(),
            hint,
        };
        let Ok(c_name) = CString::new(name) else {
            return Err(unknown(String::new()));
        };
        // SAFETY: the model is valid and c_name NUL-terminated.
        let id = unsafe { ffi::mj_name2id(self.as_ptr(), kind as i32, c_name.as_ptr()) };
        if id >= 0 {
            return Ok(id as usize);
        }
        let mut names: Vec<String> = (0..self.ids(kind)).map(|i| self.name_of(kind, i)).filter(|n| !n.is_empty()).collect();
        let hint = if names.is_empty() {
            format!(" (it has no named {label}s)")
        } else {
            // The closest names first: a typo is the usual cause.
            names.sort_by_key(|candidate| edit_distance(candidate, name));
            let shown: Vec<&str> = names.iter().take(6).map(String::as_str).collect();
            format!(" (closest of its {} {label}s: {})", names.len(), shown.join(", "))
        };
        Err(unknown(hint))
    }

    /// Looks up a body by name.
    pub fn body(&self, name: &str) -> Result<BodyId, SimError> { self.lookup(ffi::mjOBJ_BODY, "body", name).map(BodyId) }
    /// Looks up a site by name.
    pub fn site(&self, name: &str) -> Result<SiteId, SimError> { self.lookup(ffi::mjOBJ_SITE, "site", name).map(SiteId) }
    /// Looks up a joint by name.
    pub fn joint(&self, name: &str) -> Result<JointId, SimError> { self.lookup(ffi::mjOBJ_JOINT, "joint", name).map(JointId) }
    /// Looks up an actuator by name.
    pub fn actuator(&self, name: &str) -> Result<ActuatorId, SimError> { self.lookup(ffi::mjOBJ_ACTUATOR, "actuator", name).map(ActuatorId) }
    /// Looks up a sensor by name.
    pub fn sensor(&self, name: &str) -> Result<SensorId, SimError> { self.lookup(ffi::mjOBJ_SENSOR, "sensor", name).map(SensorId) }
    /// Looks up a geom by name.
    pub fn geom(&self, name: &str) -> Result<GeomId, SimError> { self.lookup(ffi::mjOBJ_GEOM, "geom", name).map(GeomId) }
    /// Looks up a keyframe by name.
    pub fn key(&self, name: &str) -> Result<KeyId, SimError> { self.lookup(ffi::mjOBJ_KEY, "keyframe", name).map(KeyId) }
    /// Looks up a camera by name.
    pub fn camera(&self, name: &str) -> Result<CameraId, SimError> { self.lookup(ffi::mjOBJ_CAMERA, "camera", name).map(CameraId) }

    /// Name of a body ("" when unnamed).
    pub fn body_name(&self, id: BodyId) -> String { self.name_of(ffi::mjOBJ_BODY, id.0) }
    /// Name of a geom ("" when unnamed).
    pub fn geom_name(&self, id: GeomId) -> String { self.name_of(ffi::mjOBJ_GEOM, id.0) }
    /// Name of a joint ("" when unnamed).
    pub fn joint_name(&self, id: JointId) -> String { self.name_of(ffi::mjOBJ_JOINT, id.0) }
    /// Name of an actuator ("" when unnamed).
    pub fn actuator_name(&self, id: ActuatorId) -> String { self.name_of(ffi::mjOBJ_ACTUATOR, id.0) }

    fn slice<T>(&self, ptr: *const T, len: usize) -> &[T] {
        if len == 0 || ptr.is_null() {
            return &[];
        }
        // SAFETY: MuJoCo allocates every model array with the length given by
        // its documented size field, and the model outlives the borrow.
        unsafe { std::slice::from_raw_parts(ptr, len) }
    }

    /// Mass of a body alone, kg.
    pub fn body_mass(&self, id: BodyId) -> f64 { self.slice(self.raw().body_mass, self.nbody())[id.0] }
    /// Mass of a body and all its descendants, kg.
    pub fn body_subtree_mass(&self, id: BodyId) -> f64 { self.slice(self.raw().body_subtreemass, self.nbody())[id.0] }
    /// Parent of a body (the world is its own parent).
    pub fn body_parent(&self, id: BodyId) -> BodyId { BodyId(self.slice(self.raw().body_parentid, self.nbody())[id.0] as usize) }
    /// Root of the kinematic tree a body belongs to (the child of the world).
    pub fn body_root(&self, id: BodyId) -> BodyId { BodyId(self.slice(self.raw().body_rootid, self.nbody())[id.0] as usize) }
    /// Body a geom is attached to.
    pub fn geom_body(&self, id: GeomId) -> BodyId { BodyId(self.slice(self.raw().geom_bodyid, self.ngeom())[id.0] as usize) }
    /// Body a site is attached to.
    pub fn site_body(&self, id: SiteId) -> BodyId { BodyId(self.slice(self.raw().site_bodyid, self.nsite())[id.0] as usize) }
    /// Whether a geom takes part in collisions at all.
    pub fn geom_collides(&self, id: GeomId) -> bool {
        let m = self.raw();
        self.slice(m.geom_contype, self.ngeom())[id.0] != 0 || self.slice(m.geom_conaffinity, self.ngeom())[id.0] != 0
    }
    /// Address of a joint's first coordinate in qpos.
    pub fn joint_qpos_address(&self, id: JointId) -> usize { self.slice(self.raw().jnt_qposadr, self.njnt())[id.0] as usize }
    /// Address of a joint's first degree of freedom in qvel.
    pub fn joint_dof_address(&self, id: JointId) -> usize { self.slice(self.raw().jnt_dofadr, self.njnt())[id.0] as usize }
    /// Position limits of a joint (rad or m), when it is limited.
    pub fn joint_range(&self, id: JointId) -> Option<(f64, f64)> {
        let m = self.raw();
        let limited = self.slice(m.jnt_limited, self.njnt())[id.0] != 0;
        let range = self.slice(m.jnt_range, 2 * self.njnt());
        limited.then(|| (range[2 * id.0], range[2 * id.0 + 1]))
    }
    /// Whether a joint is a hinge (1 dof, angle in rad).
    pub fn joint_is_hinge(&self, id: JointId) -> bool { self.slice(self.raw().jnt_type, self.njnt())[id.0] == ffi::mjJNT_HINGE as i32 }
    /// Whether a joint is a free joint (7 coordinates, 6 dofs).
    pub fn joint_is_free(&self, id: JointId) -> bool { self.slice(self.raw().jnt_type, self.njnt())[id.0] == ffi::mjJNT_FREE as i32 }
    /// Joint driven by an actuator, when its transmission is a joint.
    pub fn actuator_joint(&self, id: ActuatorId) -> Option<JointId> {
        let m = self.raw();
        let trntype = self.slice(m.actuator_trntype, self.nu())[id.0];
        let trnid = self.slice(m.actuator_trnid, 2 * self.nu())[2 * id.0];
        (trntype == ffi::mjTRN_JOINT as i32 && trnid >= 0).then_some(JointId(trnid as usize))
    }
    /// Gear ratio of an actuator (first component).
    pub fn actuator_gear(&self, id: ActuatorId) -> f64 { self.slice(self.raw().actuator_gear, 6 * self.nu())[6 * id.0] }
    /// Control range of an actuator (N·m for a motor with gear 1), when limited.
    pub fn actuator_ctrl_range(&self, id: ActuatorId) -> Option<(f64, f64)> {
        let m = self.raw();
        let limited = self.slice(m.actuator_ctrllimited, self.nu())[id.0] != 0;
        let range = self.slice(m.actuator_ctrlrange, 2 * self.nu());
        limited.then(|| (range[2 * id.0], range[2 * id.0 + 1]))
    }
    /// Address and dimension of a sensor's output in sensordata.
    pub fn sensor_span(&self, id: SensorId) -> (usize, usize) {
        let m = self.raw();
        let n = m.nsensor as usize;
        (self.slice(m.sensor_adr, n)[id.0] as usize, self.slice(m.sensor_dim, n)[id.0] as usize)
    }
    /// Keyframe positions (nq).
    pub fn key_qpos(&self, id: KeyId) -> &[f64] {
        let nq = self.nq();
        &self.slice(self.raw().key_qpos, self.nkey() * nq)[id.0 * nq..(id.0 + 1) * nq]
    }
    /// Index of a body in the mocap arrays, when it is a mocap body.
    pub fn body_mocap_index(&self, id: BodyId) -> Option<usize> {
        let index = self.slice(self.raw().body_mocapid, self.nbody())[id.0];
        (index >= 0).then_some(index as usize)
    }
    /// Site's position in its body frame, m.
    pub fn site_local_position(&self, id: SiteId) -> [f64; 3] {
        let p = self.slice(self.raw().site_pos, 3 * self.nsite());
        [p[3 * id.0], p[3 * id.0 + 1], p[3 * id.0 + 2]]
    }

    /// Armature (rotor inertia added to M's diagonal) of degree of freedom `dof`.
    pub fn dof_armature(&self, dof: usize) -> f64 { self.slice(self.raw().dof_armature, self.nv())[dof] }

    /// First degree of freedom of a body's joints in qvel, and how many it has.
    pub fn body_dofs(&self, id: BodyId) -> (usize, usize) {
        let m = self.raw();
        let n = self.nbody();
        (self.slice(m.body_dofadr, n)[id.0].max(0) as usize, self.slice(m.body_dofnum, n)[id.0] as usize)
    }
}

/// Levenshtein distance, for suggesting names.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let substitution = diagonal + usize::from(ca != *cb);
            diagonal = row[j + 1];
            row[j + 1] = substitution.min(row[j] + 1).min(row[j + 1] + 1);
        }
    }
    row[b.len()]
}
