//! The C ABI of `libstepstack.so`: the controller as a MuJoCo 2.2 control
//! plugin. `include/stepstack.h` is generated from this module (a test
//! keeps it current), so the documentation here is the header's.
//!
//! With `unsafe` in [`crate::sim`], this module is the only other place the
//! crate uses it: every entry point checks its pointers, runs inside
//! `catch_unwind` (a panic becomes [`STEPSTACK_ERROR_PANIC`] and a
//! message), and marks its thread as inside a stepstack call, so that the
//! MuJoCo errors it raises are kept as messages while the host's own go to
//! the host's handler (see `sim`'s error hooks).
//!
//! Ownership: a `StepstackController` is made by `stepstack_new` or
//! `stepstack_new_from_file` and freed by `stepstack_free`; it keeps a copy
//! of the host's model, so the host may free its `mjModel` at any time.
//! Threads: one call at a time per controller (a second thread gets
//! [`STEPSTACK_ERROR_BUSY`]); different controllers may run on different
//! threads. Units: SI (s, m, N, N·m, rad), MuJoCo's array layouts.

mod codes;
mod host;
mod install;
mod viewer;

use std::ffi::{c_char, c_int, CStr, OsStr};
use std::os::unix::ffi::OsStrExt;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::{Mutex, MutexGuard, TryLockError};

use nalgebra::Vector3;

pub use codes::*;

use self::host::{CallError, HostController, ModelSource};
use crate::controller::Measurement;
use crate::sim::{mjData, mjModel, HostCall, Model};
use crate::stepping::StepPhase;

/// A controller owned by a C host (opaque). Made by `stepstack_new` or
/// `stepstack_new_from_file`, freed by `stepstack_free`.
pub struct StepstackController {
    inner: Mutex<HostController>,
}

/// The controller's balance after its last tick (`stepstack_balance`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct StepstackBalance {
    /// Time of the last tick, s.
    pub time: f64,
    /// Whole-robot centre of mass, world frame, m.
    pub com: [f64; 3],
    /// Its velocity, m/s.
    pub com_velocity: [f64; 3],
    /// Horizontal capture point ξ = c + ċ/ω, world frame, m.
    pub capture_point: [f64; 2],
    /// Linear-inverted-pendulum frequency ω = √(g / z_c), 1/s.
    pub omega: f64,
    /// One of `STEPSTACK_PHASE_*`.
    pub phase: c_int,
    /// The swinging sole (0: the description's first sole, 1: the second), or -1.
    pub swing_sole: c_int,
    /// 1 for each sole the controller holds in contact, else 0.
    pub in_contact: [c_int; 2],
    /// Normal force each sole's sensor measures, N.
    pub sole_forces: [f64; 2],
    /// Lift-offs since the controller (re)started.
    pub steps: u64,
    /// Ticks that wrote the fallback torque since the controller (re)started.
    pub fallback_count: u64,
    /// Ticks computed (repeated same-time calls not counted).
    pub ticks: u64,
    /// The code the last tick returned.
    pub last_code: c_int,
}

/// The sizes of the controller's model (`stepstack_sizes`): those of the
/// arrays `stepstack_compute_state` takes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct StepstackSizes {
    /// Generalised positions (qpos).
    pub nq: c_int,
    /// Degrees of freedom (qvel).
    pub nv: c_int,
    /// Actuators (tau, ctrl).
    pub nu: c_int,
    /// Sensor outputs (sensordata).
    pub nsensordata: c_int,
    /// The model's timestep, which is the control period, s.
    pub timestep: f64,
}

/// Runs an entry point: marks the thread as inside stepstack, and turns a
/// panic into `on_panic`.
fn guarded<T>(on_panic: impl FnOnce(String) -> T, body: impl FnOnce() -> T) -> T {
    let _call = HostCall::enter();
    catch_unwind(AssertUnwindSafe(body)).unwrap_or_else(|payload| {
        let text = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "(no message)".into());
        on_panic(text)
    })
}

/// The controller's state, unless another thread holds it or a panic left it.
fn lock(c: &StepstackController) -> Result<MutexGuard<'_, HostController>, c_int> {
    match c.inner.try_lock() {
        Ok(guard) => Ok(guard),
        Err(TryLockError::WouldBlock) => Err(STEPSTACK_ERROR_BUSY),
        Err(TryLockError::Poisoned(_)) => Err(STEPSTACK_ERROR_PANIC),
    }
}

/// A call on a controller: checks the pointer, takes the lock, records the
/// code and message, catches a panic.
///
/// # Safety
/// `c` is NULL or a live controller of `stepstack_new*`.
unsafe fn with_controller(c: *const StepstackController, body: impl FnOnce(&mut HostController) -> Result<c_int, CallError>) -> c_int {
    // SAFETY: passed on.
    unsafe { call(c, true, body) }
}

/// As [`with_controller`], leaving the last call's message as it was
/// unless this call fails: for the getters.
///
/// # Safety
/// As [`with_controller`].
unsafe fn read_controller(c: *const StepstackController, body: impl FnOnce(&mut HostController) -> Result<c_int, CallError>) -> c_int {
    // SAFETY: passed on.
    unsafe { call(c, false, body) }
}

/// # Safety
/// As [`with_controller`].
unsafe fn call(c: *const StepstackController, records: bool, body: impl FnOnce(&mut HostController) -> Result<c_int, CallError>) -> c_int {
    // SAFETY: the caller's contract: NULL or a live controller.
    let Some(c) = (unsafe { c.as_ref() }) else { return STEPSTACK_ERROR_NULL };
    let on_panic = |text: String| {
        let mut inner = c.inner.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        inner.finish(Err(CallError::new(STEPSTACK_ERROR_PANIC, format!("stepstack panicked ({text}); the controller is unusable: free it"))))
    };
    guarded(on_panic, || match lock(c) {
        Ok(mut inner) => match body(&mut inner) {
            Ok(code) if !records => code,
            result => inner.finish(result),
        },
        Err(code) => code,
    })
}

/// A C string argument as a path.
///
/// # Safety
/// `text` is NULL or NUL-terminated.
unsafe fn path_argument<'a>(text: *const c_char, what: &str) -> Result<Option<&'a Path>, CallError> {
    if text.is_null() {
        return Ok(None);
    }
    // SAFETY: the caller's contract.
    let bytes = unsafe { CStr::from_ptr(text) }.to_bytes();
    if bytes.is_empty() {
        return Err(CallError::new(STEPSTACK_ERROR_ARGUMENT, format!("the {what} path is empty")));
    }
    Ok(Some(Path::new(OsStr::from_bytes(bytes))))
}

/// Writes `message` into the caller's buffer, cut to fit, NUL-terminated.
///
/// # Safety
/// `error` is NULL or writable for `error_size` bytes.
unsafe fn write_error(error: *mut c_char, error_size: usize, message: &str) {
    if error.is_null() || error_size == 0 {
        return;
    }
    let mut end = message.len().min(error_size - 1);
    while !message.is_char_boundary(end) {
        end -= 1;
    }
    // SAFETY: end < error_size bytes are written, then the NUL at `end`.
    unsafe {
        std::ptr::copy_nonoverlapping(message.as_ptr().cast::<c_char>(), error, end);
        *error.add(end) = 0;
    }
}

/// Makes a controller, or reports why not.
///
/// # Safety
/// As `stepstack_new`.
unsafe fn new_controller(
    model: impl FnOnce() -> Result<ModelSource, CallError>,
    robot_description: *const c_char,
    stack_file: *const c_char,
    error: *mut c_char,
    error_size: usize,
) -> *mut StepstackController {
    let build = || -> Result<StepstackController, CallError> {
        // SAFETY: the caller's contract on the strings.
        let description = unsafe { path_argument(robot_description, "robot description") }?
            .ok_or_else(|| CallError::new(STEPSTACK_ERROR_NULL, "the robot description path is NULL"))?;
        // SAFETY: as above.
        let stack = unsafe { path_argument(stack_file, "stack file") }?;
        let host = HostController::new(model()?, description, stack)?;
        Ok(StepstackController { inner: Mutex::new(host) })
    };
    let result = guarded(|text| Err(CallError::new(STEPSTACK_ERROR_PANIC, format!("stepstack panicked ({text})"))), build);
    match result {
        Ok(controller) => {
            // SAFETY: the caller's contract on the error buffer.
            unsafe { write_error(error, error_size, "") };
            Box::into_raw(Box::new(controller))
        }
        Err(failure) => {
            // SAFETY: as above.
            unsafe { write_error(error, error_size, &failure.message) };
            std::ptr::null_mut()
        }
    }
}

/// Makes a controller for the host's model `m`, of the robot described by
/// `robot_description` (the TOML file beside the MJCF: soles, hands,
/// posture; its `mjcf` entry is not read, the host's model is used), with
/// the stack of `stack_file` (TOML, see `examples/stacks/`) or, when it is
/// NULL, the built-in balance stack: the capture point in the extended
/// polygon with stepping, the swing foot, the trunk upright with the CoM
/// height, one task per hand (idle until `stepstack_set_hand_target`), the
/// CoM brought to rest, the posture.
///
/// The controller keeps a copy of `m`; later ticks check the host's model
/// against it. It is built at the robot's nominal keyframe and restarts
/// from the host's state at its first tick.
///
/// Returns NULL on failure, with a NUL-terminated message in `error` (cut
/// to `error_size` bytes; `error` may be NULL). Free the controller with
/// `stepstack_free`.
///
/// # Safety
/// `m` is NULL or a valid `mjModel` of MuJoCo 2.2.2; the strings are NULL
/// or NUL-terminated; `error` is NULL or writable for `error_size` bytes.
#[no_mangle]
pub unsafe extern "C" fn stepstack_new(
    m: *const mjModel,
    robot_description: *const c_char,
    stack_file: *const c_char,
    error: *mut c_char,
    error_size: usize,
) -> *mut StepstackController {
    let model = || {
        if m.is_null() {
            return Err(CallError::new(STEPSTACK_ERROR_NULL, "the model pointer m is NULL"));
        }
        // SAFETY: the caller's contract: a valid 2.2.2 model.
        let copy = unsafe { Model::copy_from_raw(m, "the host's model".into()) }
            .map_err(|e| CallError::new(STEPSTACK_ERROR_MODEL, format!("cannot copy the host's model: {e}")))?;
        Ok(ModelSource::Host(copy))
    };
    // SAFETY: the caller's contract, passed on.
    let controller = unsafe { new_controller(model, robot_description, stack_file, error, error_size) };
    if !controller.is_null() {
        // SAFETY: just made, not shared yet.
        if let Ok(mut inner) = unsafe { &*controller }.inner.lock() {
            inner.mark_model_checked(m as usize);
        }
    }
    controller
}

/// As `stepstack_new`, for hosts that are not MuJoCo 2.2.2 (a newer
/// MuJoCo, another simulator, a robot): the controller loads the MJCF its
/// description names (relative to the description's folder). Tick it with
/// `stepstack_compute_state`.
///
/// # Safety
/// As `stepstack_new`.
#[no_mangle]
pub unsafe extern "C" fn stepstack_new_from_file(
    robot_description: *const c_char,
    stack_file: *const c_char,
    error: *mut c_char,
    error_size: usize,
) -> *mut StepstackController {
    // SAFETY: the caller's contract, passed on.
    unsafe { new_controller(|| Ok(ModelSource::DescriptionFile), robot_description, stack_file, error, error_size) }
}

/// One control tick on the host's data: reads what a robot measures from
/// `d` (time, qpos, qvel, sensordata), writes the actuator torques into
/// `d->ctrl` (N·m). Call it where `mjcb_control` is called (after the
/// position and velocity stages, e.g. between `mj_step1` and `mj_step2`).
///
/// A call at the same `d->time` as the last tick (a paused viewer's
/// `mj_forward`) writes the same torques and advances nothing; an earlier
/// time (a reset) restarts the controller from `d`'s state, keeping the
/// hand targets. The control period is the model's timestep when the
/// controller was made: tick once per physics step.
///
/// Returns 0 when solved, a code above 0 when the torques written are
/// degraded (`STEPSTACK_DEGRADED` … `STEPSTACK_NON_FINITE_STATE`), below 0
/// on an error, when `ctrl` is left untouched (`stepstack_last_error` says
/// why). `m` must be the model the controller was made for, or one equal
/// to it (same sizes and joint, actuator and body names); the first call
/// with a new `m` compares it whole, later ones its sizes.
///
/// # Safety
/// `c` is NULL or a live controller; `m` and `d` are NULL or a valid model
/// and its data of MuJoCo 2.2.2, not used by another thread meanwhile.
#[no_mangle]
pub unsafe extern "C" fn stepstack_compute(c: *mut StepstackController, m: *const mjModel, d: *mut mjData) -> c_int {
    // SAFETY: the caller's contract on c.
    unsafe {
        with_controller(c, |host| {
            // SAFETY: the caller's contract on m and d.
            let (Some(model), Some(data)) = (m.as_ref(), d.as_mut()) else {
                return Err(CallError::new(STEPSTACK_ERROR_NULL, "the model m or the data d is NULL"));
            };
            if !host.model_checked(m as usize) {
                // SAFETY: m is a valid model (the caller's contract).
                let copy = Model::copy_from_raw(m, "the host's model".into())
                    .map_err(|e| CallError::new(STEPSTACK_ERROR_MODEL, format!("cannot copy the host's model: {e}")))?;
                host.check_model(m as usize, &copy)?;
            }
            let sizes = [model.nq, model.nv, model.nu, model.nsensordata].map(|n| n.max(0) as usize);
            host.check_sizes(sizes[0], sizes[1], sizes[2], sizes[3])?;
            // SAFETY: MuJoCo allocates qpos, qvel, sensordata and ctrl of d
            // with the sizes of its model, just checked against the robot's.
            let measurement = Measurement {
                time: data.time,
                qpos: raw_slice(data.qpos, sizes[0]),
                qvel: raw_slice(data.qvel, sizes[1]),
                sensordata: raw_slice(data.sensordata, sizes[3]),
            };
            let code = host.compute(&measurement)?;
            raw_slice_mut(data.ctrl, sizes[2]).copy_from_slice(host.tau());
            Ok(code)
        })
    }
}

/// One control tick from plain arrays in MuJoCo's conventions, for hosts
/// that are not MuJoCo 2.2.2: `time` (s), `qpos` (nq: base position m,
/// base quaternion w x y z, joints rad), `qvel` (nv: base linear velocity
/// in the world frame m/s, base angular velocity in the base frame rad/s,
/// joints rad/s), `sensordata` (nsensordata, the model's sensors in
/// order), `tau` (nu, written, N·m, actuator order). The sizes are those of
/// `stepstack_sizes`. Returns and time rules as `stepstack_compute`; on an
/// error `tau` is left untouched.
///
/// # Safety
/// `c` is NULL or a live controller; each array is NULL or holds its size
/// of doubles (`tau` writable).
#[no_mangle]
pub unsafe extern "C" fn stepstack_compute_state(
    c: *mut StepstackController,
    time: f64,
    qpos: *const f64,
    qvel: *const f64,
    sensordata: *const f64,
    tau: *mut f64,
) -> c_int {
    // SAFETY: the caller's contract on c.
    unsafe {
        with_controller(c, |host| {
            let model = &host.robot().model;
            let (nq, nv, nu, ns) = (model.nq(), model.nv(), model.nu(), model.nsensordata());
            if qpos.is_null() || qvel.is_null() || tau.is_null() || (sensordata.is_null() && ns > 0) {
                return Err(CallError::new(STEPSTACK_ERROR_NULL, "qpos, qvel, sensordata or tau is NULL"));
            }
            // SAFETY: the caller's contract: each array holds its size.
            let measurement = Measurement { time, qpos: raw_slice(qpos, nq), qvel: raw_slice(qvel, nv), sensordata: raw_slice(sensordata, ns) };
            let code = host.compute(&measurement)?;
            raw_slice_mut(tau, nu).copy_from_slice(host.tau());
            Ok(code)
        })
    }
}

/// Puts `c` in MuJoCo's `mjcb_control`: every `mj_step` and `mj_forward`
/// of the process (with the Euler integrator, once per step) then calls
/// `stepstack_compute(c, m, d)` after the velocity stage. One controller at
/// a time: installing another replaces it. Read each tick's code with
/// `stepstack_balance` (`last_code`) and its message with
/// `stepstack_last_error`. Returns 0, or `STEPSTACK_ERROR_NULL`.
///
/// # Safety
/// `c` is NULL or a live controller; it must stay live until
/// `stepstack_uninstall` or `stepstack_free`.
#[no_mangle]
pub unsafe extern "C" fn stepstack_install(c: *mut StepstackController) -> c_int {
    guarded(|_| STEPSTACK_ERROR_PANIC, || install::install(c))
}

/// Takes stepstack's callback out of `mjcb_control` (a callback the host
/// set since is left alone) and stops a preloaded viewer controller; the
/// controller is not freed.
#[no_mangle]
pub extern "C" fn stepstack_uninstall() {
    guarded(
        |_| (),
        || {
            install::uninstall();
            viewer::stop();
        },
    );
}

/// Sends the hand of role name `hand` (the robot description's, e.g.
/// "right") toward the world point `xyz` (3 doubles, m), from the next
/// tick on; NULL `xyz` stops it (its task idles, the posture holds the
/// arm). Targets stay through restarts until changed. Returns 0, or
/// `STEPSTACK_ERROR_ARGUMENT` for an unknown hand or a non-finite point.
///
/// # Safety
/// `c` is NULL or a live controller; `hand` is NULL or NUL-terminated;
/// `xyz` is NULL or holds 3 doubles.
#[no_mangle]
pub unsafe extern "C" fn stepstack_set_hand_target(c: *mut StepstackController, hand: *const c_char, xyz: *const f64) -> c_int {
    // SAFETY: the caller's contract on c.
    unsafe {
        with_controller(c, |host| {
            if hand.is_null() {
                return Err(CallError::new(STEPSTACK_ERROR_NULL, "the hand name is NULL"));
            }
            // SAFETY: the caller's contract on hand and xyz.
            let name = CStr::from_ptr(hand).to_str().map_err(|_| CallError::new(STEPSTACK_ERROR_ARGUMENT, "the hand name is not UTF-8"))?;
            let target = xyz.as_ref().map(|_| Vector3::from_column_slice(raw_slice(xyz, 3)));
            host.set_hand_target(name, target)
        })
    }
}

/// The controller's balance after its last tick, into `out`. Returns 0, or
/// an error code (`out` untouched).
///
/// # Safety
/// `c` is NULL or a live controller; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn stepstack_balance(c: *const StepstackController, out: *mut StepstackBalance) -> c_int {
    // SAFETY: the caller's contract on c.
    unsafe {
        read_controller(c, |host| {
            // SAFETY: the caller's contract on out.
            let out = out.as_mut().ok_or_else(|| CallError::new(STEPSTACK_ERROR_NULL, "out is NULL"))?;
            let controller = host.controller();
            let b = controller.balance();
            let (phase, swing) = match b.phase {
                StepPhase::DoubleSupport => (STEPSTACK_PHASE_DOUBLE_SUPPORT, -1),
                StepPhase::Lifting { swing, .. } => (STEPSTACK_PHASE_LIFTING, swing as c_int),
                StepPhase::Landing { swing, .. } => (STEPSTACK_PHASE_LANDING, swing as c_int),
            };
            *out = StepstackBalance {
                time: host.last_time(),
                com: b.com.into(),
                com_velocity: b.com_velocity.into(),
                capture_point: b.capture_point.into(),
                omega: b.omega,
                phase,
                swing_sole: swing,
                in_contact: b.in_contact.map(c_int::from),
                sole_forces: b.sole_forces,
                steps: host.steps(),
                fallback_count: controller.fallback_count(),
                ticks: host.ticks(),
                last_code: host.last_code(),
            };
            Ok(STEPSTACK_OK)
        })
    }
}

/// The sizes of the controller's model, into `out`. Returns 0, or an error
/// code (`out` untouched).
///
/// # Safety
/// `c` is NULL or a live controller; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn stepstack_sizes(c: *const StepstackController, out: *mut StepstackSizes) -> c_int {
    // SAFETY: the caller's contract on c.
    unsafe {
        read_controller(c, |host| {
            // SAFETY: the caller's contract on out.
            let out = out.as_mut().ok_or_else(|| CallError::new(STEPSTACK_ERROR_NULL, "out is NULL"))?;
            let model = &host.robot().model;
            let size = |n: usize| c_int::try_from(n).unwrap_or(c_int::MAX);
            *out = StepstackSizes {
                nq: size(model.nq()),
                nv: size(model.nv()),
                nu: size(model.nu()),
                nsensordata: size(model.nsensordata()),
                timestep: model.timestep(),
            };
            Ok(STEPSTACK_OK)
        })
    }
}

/// The message of the controller's last call that did not return 0 (""
/// after a call that did), NUL-terminated. The string belongs to the
/// controller and stays valid until its next call or `stepstack_free`.
///
/// # Safety
/// `c` is NULL or a live controller.
#[no_mangle]
pub unsafe extern "C" fn stepstack_last_error(c: *const StepstackController) -> *const c_char {
    const NULL_CONTROLLER: &CStr = c"the controller is NULL";
    const BUSY: &CStr = c"another thread is inside a call on this controller";
    // SAFETY: the caller's contract: NULL or a live controller.
    let Some(c) = (unsafe { c.as_ref() }) else { return NULL_CONTROLLER.as_ptr() };
    guarded(|_| BUSY.as_ptr(), || match c.inner.try_lock() {
        Ok(inner) => inner.message().as_c_ptr(),
        Err(TryLockError::Poisoned(poisoned)) => poisoned.into_inner().message().as_c_ptr(),
        Err(TryLockError::WouldBlock) => BUSY.as_ptr(),
    })
}

/// Frees a controller (NULL does nothing). An installed controller is
/// uninstalled first. Do not free it while another thread ticks it.
///
/// # Safety
/// `c` is NULL or a live controller of `stepstack_new*`, not used after.
#[no_mangle]
pub unsafe extern "C" fn stepstack_free(c: *mut StepstackController) {
    if c.is_null() {
        return;
    }
    install::forget(c);
    guarded(
        |_| (),
        || {
            // SAFETY: the caller's contract: made by Box::into_raw in
            // stepstack_new*, freed once.
            drop(unsafe { Box::from_raw(c) });
        },
    );
}

/// The library's version and the MuJoCo version of the headers it was
/// built on, e.g. "stepstack 0.1.0 (MuJoCo 2.2.2 ABI)"; a static string.
#[no_mangle]
pub extern "C" fn stepstack_version() -> *const c_char {
    concat!("stepstack ", env!("CARGO_PKG_VERSION"), " (MuJoCo 2.2.2 ABI)\0").as_ptr().cast()
}

/// Makes the next compute of `c` panic inside stepstack, to test that the
/// panic comes back as `STEPSTACK_ERROR_PANIC` (not in the C header).
///
/// # Safety
/// `c` is NULL or a live controller.
#[doc(hidden)]
pub unsafe fn testing_panic_on_next_compute(c: *mut StepstackController) -> c_int {
    // SAFETY: the caller's contract.
    unsafe {
        read_controller(c, |host| {
            host.panic_on_next_compute = true;
            Ok(STEPSTACK_OK)
        })
    }
}

/// A MuJoCo array as a slice (empty for NULL or 0).
///
/// # Safety
/// `ptr` is NULL or points to `len` doubles that outlive the slice.
unsafe fn raw_slice<'a>(ptr: *const f64, len: usize) -> &'a [f64] {
    if ptr.is_null() || len == 0 {
        return &[];
    }
    // SAFETY: the caller's contract.
    unsafe { std::slice::from_raw_parts(ptr, len) }
}

/// As [`raw_slice`], writable.
///
/// # Safety
/// As [`raw_slice`], and no other reference to the array exists meanwhile.
unsafe fn raw_slice_mut<'a>(ptr: *mut f64, len: usize) -> &'a mut [f64] {
    if ptr.is_null() || len == 0 {
        return &mut [];
    }
    // SAFETY: the caller's contract.
    unsafe { std::slice::from_raw_parts_mut(ptr, len) }
}
