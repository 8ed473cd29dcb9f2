//! `examples/embed.rs` run as a test: a loop of the user's own, through the
//! public API only, makes the robot stand, step toward a target out of reach
//! and reach it, then reach a second target given while it runs.

#[path = "../examples/embed.rs"]
mod embed;

mod common;

use nalgebra::Vector3;

#[test]
fn a_loop_of_ones_own_stands_steps_and_reaches_two_targets() {
    let robot = common::hrp2();
    let report = embed::run(&robot, Vector3::new(1.18, -0.25, 1.0), Vector3::new(0.75, -0.35, 1.1), 6.0).unwrap();
    assert_eq!(report.fell_at, None, "the robot fell");
    assert!(report.time >= 5.999, "the loop must run its 6 s, it stopped at {:.3} s", report.time);
    assert!(report.steps >= 1, "the first target is out of reach: the robot must step");
    assert!(report.first_error < 0.02, "the hand came within {:.1} mm of the first target (limit 20 mm)", report.first_error * 1e3);
    assert!(report.second_error < 0.02, "the hand ended {:.1} mm from the second target (limit 20 mm)", report.second_error * 1e3);
    assert_eq!(report.fallback_ticks, 0);
}
