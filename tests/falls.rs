//! The fall detector in the simulator: without torques the robot falls; a
//! rigid PD hold (a test helper) keeps it standing.

mod common;

use std::convert::Infallible;

use stepstack::plant::{ControlFn, RunEnd, Simulation};
use stepstack::Measurement;

#[test]
fn zero_torques_fall_within_three_seconds_and_the_detector_says_so() {
    let robot = common::hrp2();
    let mut simulation = Simulation::new(&robot).unwrap();
    let mut limp = ControlFn(|_: &Measurement, tau: &mut [f64]| -> Result<(), Infallible> {
        tau.fill(0.0);
        Ok(())
    });
    let report = simulation.run(3.0, &mut limp);
    let fall = report.fall().unwrap_or_else(|| panic!("the limp robot must fall, run ended {:?}", report.end));
    assert!(fall.time < 3.0);
    println!("{fall}");
}

#[test]
fn a_rigid_pd_hold_stands_five_seconds() {
    let robot = common::hrp2();
    let mut simulation = Simulation::new(&robot).unwrap();
    let start = simulation.data().body_position(robot.root);
    let mut hold = common::PdHold::new(&robot, 2000.0);
    let mut control = ControlFn(|m: &Measurement, tau: &mut [f64]| hold.control(m, tau));
    let report = simulation.run(5.0, &mut control);
    assert!(matches!(report.end, RunEnd::Completed), "run ended {:?}", report.end);
    let end = simulation.data().body_position(robot.root);
    // The PD's own steady-state error sags the pelvis a few millimetres.
    assert!((end[2] - start[2]).abs() < 0.01, "pelvis moved {} m vertically", end[2] - start[2]);
}
