//! `stepstack_compute` and `stepstack_compute_state` allocate nothing after
//! the first call: a counting global allocator watches every call of a
//! closed-loop reach with a step, through the C entry points. One test in
//! this file, so that no other test thread allocates while it counts.

use std::path::Path;
use std::sync::atomic::Ordering;
use std::sync::Arc;

use stepstack::capi::*;
use stepstack::sim::{Data, Model};

#[path = "common/counting_allocator.rs"]
mod counting_allocator;

use counting_allocator::{Counting, ALLOCATIONS, COUNTING};

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations of one call.
fn counted<T>(call: impl FnOnce() -> T) -> (T, usize) {
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.with(|c| c.set(true));
    let value = call();
    COUNTING.with(|c| c.set(false));
    (value, ALLOCATIONS.load(Ordering::SeqCst))
}

/// (allocations after the first call, lift-offs) of a 3 s reach for a ball
/// out of reach, ticked by `stepstack_compute` or `stepstack_compute_state`.
fn reach(with_arrays: bool) -> (usize, u64) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = Arc::new(Model::from_xml_file(root.join("mjcf/hrp2_like.xml")).unwrap());
    let mut data = Data::new(&model).unwrap();
    data.reset_to_keyframe(model.key("half_sitting").unwrap()).unwrap();
    data.forward().unwrap();
    let description = std::ffi::CString::new(root.join("mjcf/hrp2_like.toml").to_str().unwrap()).unwrap();
    // SAFETY: a valid model, a NUL-terminated path, no error buffer.
    let c = unsafe { stepstack_new(model.as_raw(), description.as_ptr(), std::ptr::null(), std::ptr::null_mut(), 0) };
    assert!(!c.is_null());
    let ball = [1.18, -0.25, 1.0];
    // SAFETY: a live controller, a NUL-terminated name, 3 doubles.
    assert_eq!(unsafe { stepstack_set_hand_target(c, c"right".as_ptr(), ball.as_ptr()) }, STEPSTACK_OK);
    let mut tau = vec![0.0; model.nu()];
    let mut total = 0;
    for tick in 0..3000 {
        data.step1().unwrap();
        let (code, count) = if with_arrays {
            let (qpos, qvel, sensordata) = (data.qpos().as_ptr(), data.qvel().as_ptr(), data.sensordata().as_ptr());
            // SAFETY: a live controller and arrays of the model's sizes.
            counted(|| unsafe { stepstack_compute_state(c, data.time(), qpos, qvel, sensordata, tau.as_mut_ptr()) })
        } else {
            let (m, d) = (model.as_raw(), data.as_raw_mut());
            // SAFETY: a live controller, the model and its data.
            counted(|| unsafe { stepstack_compute(c, m, d) })
        };
        assert!(code >= 0, "tick {tick}: code {code}");
        if with_arrays {
            data.ctrl_mut().copy_from_slice(&tau);
        }
        if tick > 0 {
            total += count;
        }
        data.step2().unwrap();
    }
    let mut balance = StepstackBalance::default();
    // SAFETY: a live controller and a writable struct.
    unsafe { stepstack_balance(c, &mut balance) };
    // SAFETY: made by stepstack_new, freed once.
    unsafe { stepstack_free(c) };
    (total, balance.steps)
}

#[test]
fn the_c_entry_points_allocate_nothing_per_tick_after_the_first() {
    for (name, with_arrays) in [("stepstack_compute", false), ("stepstack_compute_state", true)] {
        let (allocations, steps) = reach(with_arrays);
        println!("{name}: {allocations} allocations in 2999 ticks after the first, {steps} step(s)");
        assert!(steps >= 1, "{name}: the reach must step, so that the stepping paths are counted too");
        assert_eq!(allocations, 0, "{name} allocated {allocations} times after its first call");
    }
}
