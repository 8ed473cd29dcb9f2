//! MuJoCo's own viewer as a host, with no rebuild: preloaded into a MuJoCo
//! 2.2 program that calls `mj_step` (Debian's `mujoco-simulate`), the
//! library installs a control callback from a load-time constructor.
//!
//! It starts only when the library is preloaded (`LD_PRELOAD` names
//! `stepstack`) and `STEPSTACK_ROBOT` is set, and only if the program left
//! `mjcb_control` empty. The environment:
//! - `STEPSTACK_ROBOT`: the robot description (TOML beside the MJCF).
//! - `STEPSTACK_STACK`: a stack file (default: the built-in balance stack).
//! - `STEPSTACK_HAND`: the hand that follows the target body (default
//!   `right`; empty: none).
//! - `STEPSTACK_TARGET_BODY`: that mocap body (default `target`): dragging it
//!   in the viewer moves the hand's target.
//! - `STEPSTACK_STATUS`: a file rewritten every 0.1 s of simulated time with
//!   the time, whether the robot is up, the hand's distance to its target
//!   (m), the stepping phase, steps and codes.
//! - `STEPSTACK_START_AT_KEYFRAME`: `0` leaves the program's initial state.
//!   By default, a callback at time 0 with the model's default pose (qpos0:
//!   the viewer's start and its reset) first puts the data at the robot's
//!   nominal keyframe, since a robot's default pose (the HRP-2-like one has
//!   straight legs, the soles 5.6 cm under the floor) is rarely a standing
//!   one. That tick writes zero torques and drops the contacts found at the
//!   default pose, so the step is a millimetre of free fall from the keyframe.
//!
//! The controller is made at the first callback, from the program's model;
//! a model loaded later is checked against it (a reload of the same robot
//! goes on, another model is refused once, with a message on stderr).

use std::ffi::{c_char, c_int, CStr, CString};
use std::fmt::Write as _;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::ptr;
use std::sync::Mutex;

use super::install::clear_callback;
use super::{lock, stepstack_balance, stepstack_compute, stepstack_free, stepstack_last_error, stepstack_new, stepstack_set_hand_target};
use super::{StepstackBalance, StepstackController};
use crate::plant::FallSettings;
use crate::sim::{ffi, mjData, mjModel, HostCall};

/// Runs the constructor when the library is loaded.
#[used]
#[link_section = ".init_array"]
static ON_LOAD: extern "C" fn() = on_load;

extern "C" fn on_load() {
    let _ = catch_unwind(|| {
        let preloaded = std::env::var_os("LD_PRELOAD").is_some_and(|list| list.to_string_lossy().contains("stepstack"));
        if preloaded && std::env::var_os("STEPSTACK_ROBOT").is_some() {
            start();
        }
    });
}

/// The preloaded controller and what it found in the program's model.
struct Viewer {
    robot: CString,
    stack: Option<CString>,
    hand: Option<CString>,
    target_body: CString,
    status: Option<PathBuf>,
    controller: *mut StepstackController,
    /// Address of the program's model the fields below were found for.
    model: usize,
    /// Address of a model whose refusal was already printed.
    reported: usize,
    mocap: Option<usize>,
    root: usize,
    trunk: usize,
    last_target: [f64; 3],
    status_slot: i64,
    start_at_keyframe: bool,
    nominal_key: usize,
}

// SAFETY: the controller pointer is owned by the Viewer and used only while
// the VIEWER mutex is held.
unsafe impl Send for Viewer {}

impl Drop for Viewer {
    fn drop(&mut self) {
        // SAFETY: the controller was made by stepstack_new (or is null) and
        // is freed once, here.
        unsafe { stepstack_free(self.controller) };
    }
}

static VIEWER: Mutex<Option<Viewer>> = Mutex::new(None);

fn env_string(name: &str) -> Option<CString> {
    std::env::var_os(name).and_then(|value| CString::new(value.into_encoded_bytes()).ok())
}

fn start() {
    let Some(robot) = env_string("STEPSTACK_ROBOT") else { return };
    let hand = env_string("STEPSTACK_HAND").unwrap_or_else(|| c"right".into());
    let viewer = Viewer {
        robot,
        stack: env_string("STEPSTACK_STACK"),
        hand: (!hand.is_empty()).then_some(hand),
        target_body: env_string("STEPSTACK_TARGET_BODY").unwrap_or_else(|| c"target".into()),
        status: std::env::var_os("STEPSTACK_STATUS").map(PathBuf::from),
        controller: ptr::null_mut(),
        model: 0,
        reported: 0,
        mocap: None,
        root: 0,
        trunk: 0,
        last_target: [f64::NAN; 3],
        status_slot: -1,
        start_at_keyframe: std::env::var_os("STEPSTACK_START_AT_KEYFRAME").is_none_or(|v| v != "0"),
        nominal_key: 0,
    };
    let Ok(mut slot) = VIEWER.lock() else { return };
    // SAFETY: mjcb_control is a plain global of libmujoco; at load time no
    // thread of the program steps yet.
    let free = unsafe { ffi::mjcb_control }.is_none();
    if !free {
        eprintln!("stepstack: mjcb_control is already set by the program; the preloaded controller stays off");
        return;
    }
    *slot = Some(viewer);
    // SAFETY: as above.
    unsafe { ffi::mjcb_control = Some(viewer_callback) };
}

/// Stops the preloaded controller (`stepstack_uninstall`).
pub(super) fn stop() {
    clear_callback(viewer_callback);
    if let Ok(mut slot) = VIEWER.lock() {
        slot.take();
    }
}

unsafe extern "C" fn viewer_callback(m: *const mjModel, d: *mut mjData) {
    if HostCall::active() || m.is_null() || d.is_null() {
        return;
    }
    let Ok(mut slot) = VIEWER.try_lock() else { return };
    let Some(viewer) = slot.as_mut() else { return };
    // SAFETY: MuJoCo passes its model and data, valid for the call.
    let _ = catch_unwind(AssertUnwindSafe(|| unsafe { viewer.tick(m, d) }));
}

/// The message of a controller's last call.
///
/// # Safety
/// `c` is a live controller.
unsafe fn last_error(c: *const StepstackController) -> String {
    // SAFETY: the caller's contract; the string is NUL-terminated.
    unsafe { CStr::from_ptr(stepstack_last_error(c)) }.to_string_lossy().into_owned()
}

impl Viewer {
    /// # Safety
    /// `m` and `d` are MuJoCo's valid model and data.
    unsafe fn tick(&mut self, m: *const mjModel, d: *mut mjData) {
        if m as usize != self.model {
            self.model = m as usize;
            // SAFETY: passed on.
            unsafe { self.found_model(m) };
        }
        if self.controller.is_null() {
            return;
        }
        // SAFETY: passed on.
        if self.start_at_keyframe && unsafe { self.put_at_keyframe(m, d) } {
            return;
        }
        // SAFETY: passed on.
        unsafe { self.follow_target(d) };
        // SAFETY: a live controller and MuJoCo's model and data.
        let code = unsafe { stepstack_compute(self.controller, m, d) };
        if code < 0 && self.reported != m as usize {
            self.reported = m as usize;
            // SAFETY: a live controller.
            eprintln!("stepstack: the controller is off for this model: {}", unsafe { last_error(self.controller) });
        }
        if self.status.is_some() {
            // SAFETY: MuJoCo's data.
            unsafe { self.write_status(&*d) };
        }
    }

    /// Makes the controller at the first model; finds the target body and
    /// the robot's root and trunk in each model.
    ///
    /// # Safety
    /// `m` is a valid model.
    unsafe fn found_model(&mut self, m: *const mjModel) {
        if self.controller.is_null() {
            let mut error = [0 as c_char; 1024];
            let stack = self.stack.as_ref().map_or(ptr::null(), |s| s.as_ptr());
            // SAFETY: valid model, NUL-terminated strings, a 1024-byte buffer.
            self.controller = unsafe { stepstack_new(m, self.robot.as_ptr(), stack, error.as_mut_ptr(), error.len()) };
            if self.controller.is_null() {
                // SAFETY: stepstack_new NUL-terminates the buffer.
                eprintln!("stepstack: cannot control this model: {}", unsafe { CStr::from_ptr(error.as_ptr()) }.to_string_lossy());
                return;
            }
            eprintln!("stepstack: controller made; hand {:?} follows body {:?}", self.hand, self.target_body);
        }
        // SAFETY: a live controller, locked only here.
        if let Ok(inner) = lock(unsafe { &*self.controller }) {
            self.root = inner.robot().root.index();
            self.trunk = inner.robot().trunk.index();
            self.nominal_key = inner.robot().nominal_key.index();
        }
        // SAFETY: valid model; mj_name2id reads names only.
        let body = unsafe { ffi::mj_name2id(m, ffi::mjOBJ_BODY as c_int, self.target_body.as_ptr()) };
        // SAFETY: body_mocapid has nbody entries and 0 ≤ body < nbody.
        self.mocap = (body >= 0 && self.hand.is_some())
            .then(|| unsafe { *(*m).body_mocapid.add(body as usize) })
            .filter(|&id| id >= 0)
            .map(|id| id as usize);
        self.last_target = [f64::NAN; 3];
    }

    /// At time 0 in the model's default pose, puts the data at the nominal
    /// keyframe (state, mocap bodies), zero torques and no contacts for the
    /// rest of this step. Returns whether it did.
    ///
    /// # Safety
    /// `m` and `d` are MuJoCo's valid model and data, `m` the one the
    /// controller was made for (the keyframe index is the robot's).
    unsafe fn put_at_keyframe(&mut self, m: *const mjModel, d: *mut mjData) -> bool {
        // SAFETY: MuJoCo's model and data, valid for the callback; the
        // arrays below have the sizes of their documented size fields.
        unsafe {
            let (m, d) = (&*m, &mut *d);
            let (nq, nv, nu, nmocap, key) = (m.nq as usize, m.nv as usize, m.nu as usize, m.nmocap as usize, self.nominal_key);
            if d.time != 0.0 || key >= m.nkey as usize {
                return false;
            }
            let qpos = std::slice::from_raw_parts_mut(d.qpos, nq);
            if qpos != std::slice::from_raw_parts(m.qpos0, nq) {
                return false;
            }
            qpos.copy_from_slice(std::slice::from_raw_parts(m.key_qpos.add(key * nq), nq));
            std::slice::from_raw_parts_mut(d.qvel, nv).copy_from_slice(std::slice::from_raw_parts(m.key_qvel.add(key * nv), nv));
            std::slice::from_raw_parts_mut(d.mocap_pos, 3 * nmocap)
                .copy_from_slice(std::slice::from_raw_parts(m.key_mpos.add(key * 3 * nmocap), 3 * nmocap));
            std::slice::from_raw_parts_mut(d.mocap_quat, 4 * nmocap)
                .copy_from_slice(std::slice::from_raw_parts(m.key_mquat.add(key * 4 * nmocap), 4 * nmocap));
            std::slice::from_raw_parts_mut(d.ctrl, nu).fill(0.0);
            // The contacts of the default pose must not push the keyframe:
            // with no constraint rows, the rest of mj_forward takes the
            // unconstrained acceleration.
            d.ncon = 0;
            d.nefc = 0;
        }
        true
    }

    /// Sends the hand to the target body when it has moved.
    ///
    /// # Safety
    /// `d` is the data of the model `mocap` was found in.
    unsafe fn follow_target(&mut self, d: *const mjData) {
        let (Some(index), Some(hand)) = (self.mocap, self.hand.as_ref()) else { return };
        // SAFETY: mocap_pos holds 3·nmocap doubles and index < nmocap.
        let position = unsafe { std::slice::from_raw_parts((*d).mocap_pos.add(3 * index), 3) };
        if position == self.last_target {
            return;
        }
        self.last_target.copy_from_slice(position);
        // SAFETY: a live controller, a NUL-terminated name, 3 doubles.
        let code = unsafe { stepstack_set_hand_target(self.controller, hand.as_ptr(), self.last_target.as_ptr()) };
        if code < 0 {
            // SAFETY: a live controller.
            eprintln!("stepstack: the target cannot be followed: {}", unsafe { last_error(self.controller) });
            self.mocap = None;
        }
    }

    /// Rewrites the status file every 0.1 s of simulated time.
    ///
    /// # Safety
    /// `d` is the data of the model `root` and `trunk` were found in.
    unsafe fn write_status(&mut self, d: &mjData) {
        let slot = (d.time * 10.0).floor() as i64;
        if slot == self.status_slot {
            return;
        }
        self.status_slot = slot;
        let mut balance = StepstackBalance::default();
        // SAFETY: a live controller and a writable struct.
        unsafe { stepstack_balance(self.controller, &mut balance) };
        // SAFETY: xpos holds 3·nbody and xmat 9·nbody doubles; root and
        // trunk are bodies of this model.
        let (height, cos_tilt) = unsafe { (*d.xpos.add(3 * self.root + 2), *d.xmat.add(9 * self.trunk + 8)) };
        let tilt = cos_tilt.clamp(-1.0, 1.0).acos();
        let hand = self.hand.as_ref().and_then(|h| h.to_str().ok()).unwrap_or("");
        // SAFETY: a live controller, locked only here.
        let hand_error = lock(unsafe { &*self.controller }).ok().and_then(|inner| inner.controller().hand_error(hand)).unwrap_or(f64::NAN);
        let fall = FallSettings::default();
        let up = height >= fall.min_root_height && tilt <= fall.max_trunk_tilt;
        let mut text = String::new();
        let _ = write!(
            text,
            "time {:.3}\nup {}\nroot_height {height:.4}\ntrunk_tilt_deg {:.2}\nhand_error {hand_error:.4}\nphase {}\nsteps {}\nfallback_ticks {}\nlast_code {}\nticks {}\n",
            d.time,
            u8::from(up),
            tilt.to_degrees(),
            balance.phase,
            balance.steps,
            balance.fallback_count,
            balance.last_code,
            balance.ticks
        );
        if let Some(path) = &self.status {
            let temporary = path.with_extension("tmp");
            if std::fs::write(&temporary, text).is_ok() {
                let _ = std::fs::rename(&temporary, path);
            }
        }
    }
}
