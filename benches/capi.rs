//! `cargo bench --bench capi`: what the C ABI adds to a tick. Two
//! controllers with the built-in balance stack tick in lockstep on the same
//! plant state, a reach with a step: the Rust `Controller::tick` and
//! `stepstack_compute` (which reads the host's mjData and writes its ctrl).
//! Their order alternates every tick; the torques must agree exactly.
//! Prints the medians and the median of the per-tick differences.

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use stepstack::capi::*;
use stepstack::stacks::{self, Hands, StackTuning};
use stepstack::{Controller, Data, Measurement, Robot};

fn median(mut samples: Vec<f64>) -> f64 {
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let robot = Arc::new(Robot::from_description_file(root.join("mjcf/hrp2_like.toml")).expect("robot"));
    let model = Arc::clone(&robot.model);
    let mut data = Data::new(&model).unwrap();
    data.reset_to_keyframe(robot.nominal_key).unwrap();
    data.forward().unwrap();
    let settings = stacks::balance(&robot, true, Hands::Idle, &StackTuning::default());
    let mut rust = Controller::new(&robot, settings, &Measurement::of(&data)).unwrap();
    let description = std::ffi::CString::new(root.join("mjcf/hrp2_like.toml").to_str().unwrap()).unwrap();
    // SAFETY: a valid model, a NUL-terminated path, no error buffer.
    let c = unsafe { stepstack_new(model.as_raw(), description.as_ptr(), std::ptr::null(), std::ptr::null_mut(), 0) };
    assert!(!c.is_null());
    let ball = [1.18, -0.25, 1.0];
    rust.set_hand_target("right", Some(Vector3::from(ball))).unwrap();
    // SAFETY: a live controller, a NUL-terminated name, 3 doubles.
    unsafe { stepstack_set_hand_target(c, c"right".as_ptr(), ball.as_ptr()) };

    let mut tau = vec![0.0; model.nu()];
    let (mut rust_times, mut c_times, mut differences) = (Vec::new(), Vec::new(), Vec::new());
    let mut largest_gap: f64 = 0.0;
    for tick in 0..4000 {
        data.step1().unwrap();
        let time_rust = |rust: &mut Controller, data: &Data, tau: &mut [f64]| {
            let measurement = Measurement::of(data);
            let start = Instant::now();
            rust.tick(&measurement, tau).unwrap();
            start.elapsed()
        };
        let (rust_time, c_time): (Duration, Duration);
        if tick % 2 == 0 {
            rust_time = time_rust(&mut rust, &data, &mut tau);
            let start = Instant::now();
            // SAFETY: a live controller, the model and its data.
            unsafe { stepstack_compute(c, model.as_raw(), data.as_raw_mut()) };
            c_time = start.elapsed();
        } else {
            let start = Instant::now();
            // SAFETY: as above.
            unsafe { stepstack_compute(c, model.as_raw(), data.as_raw_mut()) };
            c_time = start.elapsed();
            rust_time = time_rust(&mut rust, &data, &mut tau);
        }
        let gap = tau.iter().zip(data.ctrl()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        largest_gap = largest_gap.max(gap);
        if tick > 0 {
            rust_times.push(rust_time.as_secs_f64() * 1e6);
            c_times.push(c_time.as_secs_f64() * 1e6);
            differences.push((c_time.as_secs_f64() - rust_time.as_secs_f64()) * 1e6);
        }
        data.step2().unwrap();
    }
    let mut balance = StepstackBalance::default();
    // SAFETY: a live controller and a writable struct.
    unsafe { stepstack_balance(c, &mut balance) };
    // SAFETY: made by stepstack_new, freed once.
    unsafe { stepstack_free(c) };
    println!("reach with the balance stack, {} ticks after the first, {} step(s)", rust_times.len(), balance.steps);
    println!("  Controller::tick                 median {:8.1} µs", median(rust_times));
    println!("  stepstack_compute                median {:8.1} µs", median(c_times));
    println!("  stepstack_compute − tick         median {:8.2} µs (per-tick difference)", median(differences));
    println!("  largest torque difference        {largest_gap:.1e} N·m");
}
