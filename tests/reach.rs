//! The paper's reaching experiment in MuJoCo (Section V), in its four modes.
//! Distances and speeds are physical tolerances from the issue: 2 cm to the
//! ball, 5 cm short of it, |ξ − r_c| < 1 cm, CoM speed < 2 cm/s at the end,
//! and the CP at most 1 cm outside the polygon its task is given.

use nalgebra::Vector3;
use stepstack::app::scenario::{run_reach, Mode, ReachReport, ReachSettings};

mod common;

fn reach(mode: Mode, hand: &str, ball: Option<Vector3<f64>>) -> ReachReport {
    let robot = common::hrp2();
    let settings = ReachSettings { mode, hand: hand.into(), ball, ..Default::default() };
    let report = run_reach(&robot, &settings, |_| {}).expect("the scenario runs");
    println!("{mode:?} {hand}: {:?}; closest {:.1} mm; timeline {:?}", report.end, report.closest_hand_distance * 1e3, report.timeline);
    report
}

#[test]
fn without_com_or_cp_control_the_robot_falls_while_reaching() {
    let report = reach(Mode::None, "right", None);
    assert!(report.fell(), "the robot must fall: {:?}", report.end);
}

#[test]
fn with_the_com_in_the_support_polygon_the_robot_stays_up_and_misses_the_ball() {
    let report = reach(Mode::Com, "right", None);
    assert!(!report.fell(), "{:?}", report.end);
    assert!(report.time >= 3.999, "the run must last its 4 s");
    assert!(report.final_hand_distance > 0.05, "the hand must stop more than 5 cm short, it is {:.1} mm away", report.final_hand_distance * 1e3);
    assert!(report.timeline.lift_offs.is_empty());
}

#[test]
fn with_the_cp_in_the_support_polygon_the_robot_stays_up_and_misses_the_ball() {
    let report = reach(Mode::Cp, "right", None);
    assert!(!report.fell(), "{:?}", report.end);
    assert!(report.time >= 3.999);
    assert!(report.final_hand_distance > 0.05, "the hand must stop more than 5 cm short, it is {:.1} mm away", report.final_hand_distance * 1e3);
    let excursion = report.worst_capture_point_excursion.unwrap();
    assert!(excursion < 0.01, "the CP left its polygon by {:.1} mm", excursion * 1e3);
}

fn assert_steps_and_reaches(report: &ReachReport) {
    assert!(!report.fell(), "{:?}", report.end);
    assert!(report.time >= 3.999);
    let left = report.timeline.capture_point_left_support.expect("ξ must leave the support polygon");
    assert!(left <= 1.0, "ξ left the support polygon at {left:.3} s, not within the first second");
    assert!(!report.timeline.lift_offs.is_empty() && !report.timeline.touchdowns.is_empty(), "one foot must step and land");
    assert!(report.final_hand_distance < 0.02, "the hand ends {:.1} mm from the ball (limit 20 mm)", report.final_hand_distance * 1e3);
    assert!(report.final_capture_point_offset < 0.01, "|ξ − r_c| = {:.1} mm at the end (limit 10 mm)", report.final_capture_point_offset * 1e3);
    assert!(report.final_com_speed < 0.02, "CoM speed {:.1} mm/s at the end (limit 20 mm/s)", report.final_com_speed * 1e3);
    let excursion = report.worst_capture_point_excursion.unwrap();
    assert!(excursion < 0.01, "the CP left its polygon by {:.1} mm", excursion * 1e3);
    assert_eq!(report.fallback_ticks, 0);
}

#[test]
fn stepping_toward_the_cp_the_robot_reaches_the_ball_and_stays_up() {
    let report = reach(Mode::CpStep, "right", None);
    assert_steps_and_reaches(&report);
}

#[test]
fn the_same_with_the_left_hand_and_a_ball_ahead_and_to_the_left() {
    let report = reach(Mode::CpStep, "left", None);
    assert!(report.ball.y > 0.1, "the default ball for the left hand is to the left");
    assert_steps_and_reaches(&report);
}

#[test]
fn targets_across_the_front_half_space_are_reached_with_a_step_chosen_from_the_cp() {
    // Balls ahead, diagonal, across the body, far off to the side, high and
    // low, each beyond what the arm reaches without a step (the full map of
    // the front half-space, with the targets that still fail, is in the
    // README); the foot that steps is chosen by the machine from ξ.
    let cases = [
        ("right", Vector3::new(1.1, 0.0, 1.0)),
        ("right", Vector3::new(1.05, 0.3, 1.0)),
        ("right", Vector3::new(0.9, -0.6, 1.0)),
        ("right", Vector3::new(1.05, -0.3, 0.8)),
        ("right", Vector3::new(1.1, 0.0, 1.2)),
        ("right", Vector3::new(1.25, 0.0, 1.0)),
        ("left", Vector3::new(1.1, 0.3, 1.2)),
        ("left", Vector3::new(1.05, -0.3, 1.0)),
        ("left", Vector3::new(0.95, 0.6, 1.0)),
        ("left", Vector3::new(1.05, 0.0, 0.8)),
    ];
    for (hand, ball) in cases {
        let report = reach(Mode::CpStep, hand, Some(ball));
        assert!(!report.fell(), "{hand} hand, ball {ball:?}: {:?}", report.end);
        assert!(!report.timeline.touchdowns.is_empty(), "{hand} hand, ball {ball:?}: no step");
        assert!(report.final_hand_distance < 0.02, "{hand} hand, ball {ball:?}: {:.1} mm short", report.final_hand_distance * 1e3);
        assert!(report.final_com_speed < 0.02, "{hand} hand, ball {ball:?}: CoM at {:.1} mm/s", report.final_com_speed * 1e3);
    }
}

/// The end state the multi-step and turning reaches are held to: standing,
/// the hand within 2 cm, the CoM at rest (< 2 cm/s), the CP never more than
/// 1 cm outside its task's polygon, no fallback tick.
fn assert_reached_at_rest(hand: &str, ball: Vector3<f64>, report: &ReachReport) {
    assert!(!report.fell(), "{hand} hand, ball {ball:?}: {:?}", report.end);
    assert!(report.final_hand_distance < 0.02, "{hand} hand, ball {ball:?}: {:.1} mm short", report.final_hand_distance * 1e3);
    assert!(report.final_com_speed < 0.02, "{hand} hand, ball {ball:?}: CoM at {:.1} mm/s", report.final_com_speed * 1e3);
    let excursion = report.worst_capture_point_excursion.unwrap();
    assert!(excursion < 0.01, "{hand} hand, ball {ball:?}: the CP left its polygon by {:.1} mm", excursion * 1e3);
    assert_eq!(report.fallback_ticks, 0, "{hand} hand, ball {ball:?}");
}

#[test]
fn a_target_that_needs_several_steps_is_reached_by_stepping_again() {
    // The right hand to a ball 1.25 m ahead and 0.3 m out on its own side
    // (a grid point of the README's reach map): after the first step ξ is
    // at the front foot's toe and the machine lifts the rear foot (the
    // choice on ξ predicted by (12)), so the robot walks two or more steps
    // toward the ball. 8 s runs: the walk takes longer than one step.
    //
    // Of the map's multi-step balls this is the one whose outcome holds
    // near it: reached at rest in 23 of the 25 balls within ±1 mm, with
    // this build's round-off and the previous one's alike, two or more
    // steps in all of them. The others at the map's edge (1.1 to 1.25 m)
    // are reached in two thirds of the balls within ±0.5 mm and fall in
    // 28 to 29 % (README, known limits), so a test of one grid point among
    // them passes or fails with the solver's round-off.
    let robot = common::hrp2();
    let (hand, ball) = ("right", Vector3::new(1.25, -0.3, 0.8));
    let settings = ReachSettings { mode: Mode::CpStep, hand: hand.into(), ball: Some(ball), duration: 8.0, ..Default::default() };
    let report = run_reach(&robot, &settings, |_| {}).expect("the scenario runs");
    println!("{hand}: {:?}; timeline {:?}", report.end, report.timeline);
    assert_reached_at_rest(hand, ball, &report);
    assert!(report.timeline.touchdowns.len() >= 2, "{hand} hand, ball {ball:?}: {} steps", report.timeline.touchdowns.len());
    assert!(report.final_capture_point_offset < 0.01, "{hand} hand, ball {ball:?}: |ξ − r_c| = {:.1} mm", report.final_capture_point_offset * 1e3);
}

#[test]
fn a_ball_across_the_body_is_reached_with_a_turning_step() {
    // The right hand to a ball 0.6 m to the left (the left hand mirrored):
    // with the feet at their heading the body twists and falls; the
    // landing sole turns toward where ξ goes, and the hand gets there.
    let robot = common::hrp2();
    for (hand, ball, turn_sign) in [("right", Vector3::new(1.05, 0.6, 1.0), 1.0), ("left", Vector3::new(1.05, -0.6, 1.0), -1.0)] {
        let settings = ReachSettings { mode: Mode::CpStep, hand: hand.into(), ball: Some(ball), duration: 8.0, ..Default::default() };
        let mut yaws = [0.0; 2];
        let report = run_reach(&robot, &settings, |view| {
            for (s, yaw) in yaws.iter_mut().enumerate() {
                let rotation = view.controller.model().frames[view.controller.model().sole_frame(s)].rotation;
                *yaw = rotation[(1, 0)].atan2(rotation[(0, 0)]);
            }
        })
        .expect("the scenario runs");
        println!("{hand}: {:?}; sole yaws {yaws:?}; timeline {:?}", report.end, report.timeline);
        assert_reached_at_rest(hand, ball, &report);
        let turned = yaws.iter().map(|y| y * turn_sign).fold(f64::NEG_INFINITY, f64::max);
        assert!(turned > 0.1, "{hand} hand: no sole turned toward the ball by 0.1 rad (yaws {yaws:?})");
    }
}
