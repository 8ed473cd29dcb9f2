//! A safe layer over MuJoCo 2.2: with the C ABI (`capi`), the only
//! `unsafe` code of the crate.
//!
//! [`Model`] owns a compiled `mjModel` and is immutable; [`Data`] owns an
//! `mjData` and fills it with MuJoCo's algorithms. MuJoCo's error hook is
//! replaced before the first model loads, so the C library never prints and
//! exits or waits for Enter: its errors become [`SimError`] values and its
//! warnings are kept for [`take_warnings`].

mod data;
mod error;
pub(crate) mod ffi;
mod model;
pub mod render;

pub use data::{Contact, Data, Frame};
pub(crate) use error::HostCall;
pub use error::{take_warnings, SimError};
/// MuJoCo 2.2.2's C model and data structs, as the C ABI (`capi`) takes them.
pub use ffi::{mjData, mjModel};
pub use render::{offscreen_available, Marker, OffscreenRenderer, RenderError};
pub use model::{ActuatorId, BodyId, CameraId, GeomId, JointId, KeyId, Model, SensorId, SiteId};

/// MuJoCo's library version, e.g. "2.2.2".
pub fn mujoco_version() -> String {
    // SAFETY: mj_versionString returns a static NUL-terminated string.
    unsafe { std::ffi::CStr::from_ptr(ffi::mj_versionString()) }.to_string_lossy().into_owned()
}
