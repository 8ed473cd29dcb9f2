//! The controller in MuJoCo's `mjcb_control`, so that a host's plain
//! `mj_step` (and `mj_forward`) runs it.

use std::ffi::c_int;
use std::ptr;
use std::sync::atomic::{AtomicPtr, Ordering};

use super::{stepstack_compute, StepstackController, STEPSTACK_ERROR_NULL, STEPSTACK_OK};
use crate::sim::{ffi, mjData, mjModel, HostCall};

/// The controller `mjcb_control` runs (null: none).
static INSTALLED: AtomicPtr<StepstackController> = AtomicPtr::new(ptr::null_mut());

/// MuJoCo's control callback while a controller is installed. Calls that
/// come from inside stepstack (its own MuJoCo data) are ignored.
unsafe extern "C" fn installed_callback(m: *const mjModel, d: *mut mjData) {
    if HostCall::active() {
        return;
    }
    let c = INSTALLED.load(Ordering::Acquire);
    if !c.is_null() {
        // SAFETY: an installed controller stays live until stepstack_free,
        // which uninstalls it first; m and d are MuJoCo's own arguments.
        // The code and message stay in the controller for the host to read.
        unsafe { stepstack_compute(c, m, d) };
    }
}

/// Makes `c` the controller `mjcb_control` runs.
pub(super) fn install(c: *mut StepstackController) -> c_int {
    if c.is_null() {
        return STEPSTACK_ERROR_NULL;
    }
    INSTALLED.store(c, Ordering::Release);
    // SAFETY: mjcb_control is a plain global function pointer of libmujoco,
    // read by mj_forward; writing it while another thread steps is the race
    // MuJoCo's own API has, and either value is a valid callback.
    unsafe { ffi::mjcb_control = Some(installed_callback) };
    STEPSTACK_OK
}

/// Empties the installed slot and takes the callback out of `mjcb_control`.
pub(super) fn uninstall() {
    INSTALLED.store(ptr::null_mut(), Ordering::Release);
    clear_callback(installed_callback);
}

/// Empties `mjcb_control` if it holds `callback`.
pub(super) fn clear_callback(callback: unsafe extern "C" fn(*const mjModel, *mut mjData)) {
    // SAFETY: as in stepstack_install.
    unsafe {
        if ffi::mjcb_control.map(|f| f as usize) == Some(callback as usize) {
            ffi::mjcb_control = None;
        }
    }
}

/// Uninstalls `c` if it is the installed controller (before it is freed).
pub(super) fn forget(c: *mut StepstackController) {
    if INSTALLED.compare_exchange(c, ptr::null_mut(), Ordering::AcqRel, Ordering::Acquire).is_ok() {
        clear_callback(installed_callback);
    }
}
