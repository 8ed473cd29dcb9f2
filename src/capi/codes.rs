//! The return codes of the C ABI: 0 solved, above 0 a tick that wrote
//! degraded torques, below 0 a call that did nothing.

use std::ffi::c_int;

/// The tick solved every level; `ctrl` holds its torques.
pub const STEPSTACK_OK: c_int = 0;
/// Solved, but some level only inaccurately.
pub const STEPSTACK_INACCURATE: c_int = 1;
/// A task level failed numerically and was skipped; the hard level holds.
pub const STEPSTACK_DEGRADED: c_int = 2;
/// The hard level was met only up to a small least-squares slack.
pub const STEPSTACK_HARD_RELAXED: c_int = 3;
/// No solution: the fallback torque (the last torques, damped) was written.
pub const STEPSTACK_FALLBACK: c_int = 4;
/// The state held a NaN or an infinity: the fallback torque was written.
pub const STEPSTACK_NON_FINITE_STATE: c_int = 5;

/// A required pointer argument was NULL.
pub const STEPSTACK_ERROR_NULL: c_int = -1;
/// The host's model is not the controller's (sizes or names differ).
pub const STEPSTACK_ERROR_MODEL: c_int = -2;
/// An argument was refused: an unknown hand, a non-finite target, a
/// string that is not UTF-8.
pub const STEPSTACK_ERROR_ARGUMENT: c_int = -3;
/// The state cannot start the controller (a NaN at the first tick or
/// after a reset, a non-finite time).
pub const STEPSTACK_ERROR_STATE: c_int = -4;
/// Another thread is inside a call on the same controller.
pub const STEPSTACK_ERROR_BUSY: c_int = -5;
/// stepstack panicked inside the call; the controller is unusable: free it.
pub const STEPSTACK_ERROR_PANIC: c_int = -6;
/// The robot description or its model could not be used (stepstack_new*).
pub const STEPSTACK_ERROR_ROBOT: c_int = -7;
/// The stack file could not be used (stepstack_new*).
pub const STEPSTACK_ERROR_STACK: c_int = -8;

/// Both soles on the ground.
pub const STEPSTACK_PHASE_DOUBLE_SUPPORT: c_int = 0;
/// A foot has lifted off and rises to the step height.
pub const STEPSTACK_PHASE_LIFTING: c_int = 1;
/// A foot descends toward the capture point.
pub const STEPSTACK_PHASE_LANDING: c_int = 2;
