//! Errors of the simulation layer, and the hooks that turn MuJoCo's own
//! error and warning callbacks into them.
//!
//! In a process whose host calls stepstack through its C ABI (`capi`) —
//! this code then runs from `libstepstack.so`, loaded by a program of
//! someone else's — MuJoCo's handlers are shared with the host. There the
//! hooks only keep a message raised on a thread inside a stepstack call
//! ([`HostCall`]); an
//! error or warning of the host's own MuJoCo calls goes to the handler the
//! host had set, or, when it had none, is printed as MuJoCo's default does
//! (an error then ends the process with exit(1), as MuJoCo would, without
//! its wait for Enter).

use std::cell::{Cell, RefCell};
use std::ffi::{c_char, CStr};
use std::marker::PhantomData;
use std::os::unix::ffi::OsStrExt;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, Once};

use super::ffi;

/// Every way the MuJoCo layer can fail. A numerical event in the physics
/// (a diverging state) is also an error here, since the data must be reset.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("MuJoCo library version {library} does not match the header version {header} the bindings were built from; rebuild stepstack against the installed libmujoco-dev")]
    VersionMismatch { library: i32, header: i32 },
    #[error("model file {path} does not exist")]
    MissingFile { path: PathBuf },
    #[error("cannot load model {source_name}: {message}")]
    Load { source_name: String, message: String },
    #[error("model {what} has no {kind} named {name:?}{hint}")]
    UnknownName { what: String, kind: &'static str, name: String, hint: String },
    #[error("MuJoCo failed in {during}: {message}")]
    Mujoco { during: &'static str, message: String },
    #[error("simulation became unstable at t = {time:.4} s: {what}; MuJoCo reset the state")]
    Unstable { time: f64, what: String },
    #[error("buffer {name} has length {got}, expected {expected}")]
    BadLength { name: &'static str, expected: usize, got: usize },
    #[error("{0}")]
    Invalid(String),
}

thread_local! {
    static LAST_ERROR: RefCell<Option<String>> = const { RefCell::new(None) };
    static WARNINGS: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
    /// Depth of stepstack calls from a C host on this thread.
    static IN_HOST_CALL: Cell<u32> = const { Cell::new(0) };
}

/// MuJoCo's type of error and warning handler.
type Handler = unsafe extern "C" fn(*const c_char);

/// Set once a C host has called stepstack: the hooks then share MuJoCo's
/// handlers with the host. A Rust program that links the crate and calls
/// the C entry points itself (as the tests do) stays out of it: all its
/// MuJoCo calls are stepstack's, and their errors become `SimError`s.
static HOST_MODE: AtomicBool = AtomicBool::new(false);

/// Whether this code runs from a shared object (the cdylib) rather than
/// from the program's own executable.
fn loaded_as_shared_object() -> bool {
    static SHARED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *SHARED.get_or_init(|| {
        #[repr(C)]
        struct DlInfo {
            file_name: *const c_char,
            file_base: *mut std::ffi::c_void,
            symbol_name: *const c_char,
            symbol_address: *mut std::ffi::c_void,
        }
        extern "C" {
            fn dladdr(address: *const std::ffi::c_void, info: *mut DlInfo) -> std::ffi::c_int;
        }
        let mut info = DlInfo { file_name: std::ptr::null(), file_base: std::ptr::null_mut(), symbol_name: std::ptr::null(), symbol_address: std::ptr::null_mut() };
        // SAFETY: dladdr only reads the loader's tables and fills `info`;
        // the address is one of this crate's functions.
        let found = unsafe { dladdr(loaded_as_shared_object as *const std::ffi::c_void, &mut info) } != 0;
        if !found || info.file_name.is_null() {
            return false;
        }
        // SAFETY: dladdr returns a NUL-terminated path owned by the loader.
        let file = PathBuf::from(std::ffi::OsStr::from_bytes(unsafe { CStr::from_ptr(info.file_name) }.to_bytes()));
        let executable = std::env::current_exe().ok().and_then(|e| e.canonicalize().ok());
        file.canonicalize().ok().is_some_and(|file| Some(file) != executable)
    })
}

/// The host's own error and warning handlers, found in place of stepstack's.
static HOST_HANDLERS: Mutex<[Option<Handler>; 2]> = Mutex::new([None, None]);

/// Marks the current thread as inside a stepstack call from a C host, for
/// its lifetime; MuJoCo errors raised meanwhile are kept for stepstack.
pub(crate) struct HostCall {
    _not_send: PhantomData<*const ()>,
}

impl HostCall {
    /// Enters a call: puts stepstack's hooks back if the host replaced
    /// them since (keeping the host's for its own calls).
    pub(crate) fn enter() -> HostCall {
        if loaded_as_shared_object() {
            HOST_MODE.store(true, Ordering::Relaxed);
            reclaim_hooks();
        }
        let _ = IN_HOST_CALL.try_with(|depth| depth.set(depth.get() + 1));
        HostCall { _not_send: PhantomData }
    }

    /// Whether the current thread is inside a stepstack call from a host.
    pub(crate) fn active() -> bool {
        IN_HOST_CALL.try_with(|depth| depth.get() > 0).unwrap_or(false)
    }
}

impl Drop for HostCall {
    fn drop(&mut self) {
        let _ = IN_HOST_CALL.try_with(|depth| depth.set(depth.get().saturating_sub(1)));
    }
}

/// Puts stepstack's hooks in MuJoCo's handler slots, keeping a host's
/// handler found there for the host's own calls.
fn reclaim_hooks() {
    let ours: [Handler; 2] = [on_error, on_warning];
    // SAFETY: the slots are plain function pointers of libmujoco; a host
    // that writes them while another thread of it calls stepstack races
    // with itself as much as with MuJoCo, which reads them the same way.
    let current = unsafe { [ffi::mju_user_error, ffi::mju_user_warning] };
    for (slot, (found, own)) in current.into_iter().zip(ours).enumerate() {
        let Some(found) = found else { continue };
        if found as usize != own as usize {
            if let Ok(mut handlers) = HOST_HANDLERS.lock() {
                handlers[slot] = Some(found);
            }
        }
    }
    // SAFETY: as above.
    unsafe {
        ffi::mju_user_error = Some(on_error);
        ffi::mju_user_warning = Some(on_warning);
    }
}

/// The host's handler for `slot` (0: error, 1: warning), when an error or
/// warning comes from the host's own MuJoCo call; `Err(())` when stepstack
/// keeps it.
fn host_handler(slot: usize) -> Result<Option<Handler>, ()> {
    if !HOST_MODE.load(Ordering::Relaxed) || HostCall::active() {
        return Err(());
    }
    Ok(HOST_HANDLERS.lock().ok().and_then(|handlers| handlers[slot]))
}

/// Warnings kept per thread before the oldest are dropped: a diverging run
/// can raise one every step, and the log must stay bounded.
const MAX_WARNINGS: usize = 64;

fn message_from(raw: *const c_char) -> String {
    if raw.is_null() {
        return String::from("(no message)");
    }
    // SAFETY: MuJoCo passes a NUL-terminated string that lives for the call.
    unsafe { CStr::from_ptr(raw) }.to_string_lossy().trim().to_string()
}

/// Replaces MuJoCo's default, which prints, waits for Enter and calls exit(1).
/// The message is kept for the wrapper that made the call to return as an error.
extern "C" fn on_error(raw: *const c_char) {
    match host_handler(0) {
        // SAFETY: the host's handler takes MuJoCo's message, as MuJoCo calls it.
        Ok(Some(handler)) => return unsafe { handler(raw) },
        Ok(None) => {
            eprintln!("ERROR: {}", message_from(raw));
            std::process::exit(1);
        }
        Err(()) => {}
    }
    let message = message_from(raw);
    LAST_ERROR.with(|slot| *slot.borrow_mut() = Some(message));
}

/// Replaces MuJoCo's default, which prints and appends to MUJOCO_LOG.TXT.
extern "C" fn on_warning(raw: *const c_char) {
    match host_handler(1) {
        // SAFETY: as in on_error.
        Ok(Some(handler)) => return unsafe { handler(raw) },
        Ok(None) => return eprintln!("WARNING: {}", message_from(raw)),
        Err(()) => {}
    }
    let message = message_from(raw);
    WARNINGS.with(|list| {
        let mut list = list.borrow_mut();
        if list.len() == MAX_WARNINGS {
            list.remove(0);
        }
        list.push(message);
    });
}

static INSTALL: Once = Once::new();

/// Installs the error and warning hooks and checks the library version.
/// Called by every constructor of the layer, so users never need to.
pub(crate) fn initialise() -> Result<(), SimError> {
    INSTALL.call_once(|| {
        // SAFETY: the hooks are plain global function pointers that MuJoCo reads
        // before calling them; they are written once, before any model exists.
        unsafe {
            ffi::mju_user_error = Some(on_error);
            ffi::mju_user_warning = Some(on_warning);
        }
    });
    // SAFETY: mj_version has no preconditions.
    let library = unsafe { ffi::mj_version() };
    let header = ffi::mjVERSION_HEADER as i32;
    if library != header {
        return Err(SimError::VersionMismatch { library, header });
    }
    Ok(())
}

/// Returns the error MuJoCo raised on this thread since the last call, if any.
pub(crate) fn take_error(during: &'static str) -> Result<(), SimError> {
    match LAST_ERROR.with(|slot| slot.borrow_mut().take()) {
        Some(message) => Err(SimError::Mujoco { during, message }),
        None => Ok(()),
    }
}

/// Drains the warnings MuJoCo raised on this thread (oldest first).
pub fn take_warnings() -> Vec<String> {
    WARNINGS.with(|list| std::mem::take(&mut *list.borrow_mut()))
}
