//! Pushes in MuJoCo: the HRP-2-like robot under the balance stacks (hands
//! held), a horizontal push on the chest for 0.1 s at t = 1 s, 4 s runs.
//! The figures the tests hold the robot to are the issue's: cp-step at least
//! what cp survives sideways (30 N·s), 40 N·s forward where cp falls; the CP
//! within 1 cm of its task's polygon and no fallback tick on a survived push.

use nalgebra::Vector3;
use stepstack::app::push::{run_push, Push, PushEvent, PushReport, PushSettings};
use stepstack::app::push_map::{merge, run_push_map, PushMapSettings};
use stepstack::app::batch::{BatchSettings, Shard};
use stepstack::app::scenario::{run_reach, ReachSettings};
use stepstack::stacks::Mode;

mod common;

fn push(mode: Mode, direction_deg: f64, impulse: f64) -> PushReport {
    let robot = common::hrp2();
    let settings = PushSettings { mode, pushes: vec![Push { start: 1.0, duration: 0.1, direction_deg, impulse }], ..Default::default() };
    let report = run_push(&robot, &settings, |_| {}).expect("the push runs");
    println!("{mode:?} {direction_deg}° {impulse} N·s: {}; {} steps; {:?}", report.end, report.steps, report.events);
    report
}

fn assert_survived_cleanly(report: &PushReport, what: &str) {
    assert!(report.stood(), "{what}: {}", report.end);
    assert!(report.worst_capture_point_excursion < 0.01, "{what}: the CP left its polygon by {:.1} mm", report.worst_capture_point_excursion * 1e3);
    assert_eq!(report.fallback_ticks, 0, "{what}");
}

#[test]
fn a_40_ns_push_forward_topples_the_robot_without_a_step_and_cp_step_survives_it_with_one() {
    let standing = push(Mode::Cp, 0.0, 40.0);
    assert!(!standing.stood(), "cp is expected to fall at 40 N·s forward");
    let stepping = push(Mode::CpStep, 0.0, 40.0);
    assert_survived_cleanly(&stepping, "cp-step, 40 N·s forward");
    assert!(stepping.steps >= 1, "a step must catch it");
}

#[test]
fn sideways_cp_step_survives_the_largest_push_cp_survives() {
    for direction in [90.0, 270.0] {
        assert!(push(Mode::Cp, direction, 30.0).stood(), "cp stands 30 N·s at {direction}°");
        let report = push(Mode::CpStep, direction, 30.0);
        assert_survived_cleanly(&report, &format!("cp-step, 30 N·s at {direction}°"));
        // Back in the nominal stance afterwards, or at least on the way.
        assert!(report.events.iter().any(|e| matches!(e, PushEvent::AtRest { .. })), "{:?}", report.events);
    }
}

#[test]
fn a_push_sideways_during_the_cp_step_reach_and_the_hand_still_reaches() {
    let robot = common::hrp2();
    let sideways = Push { start: 2.0, duration: 0.1, direction_deg: 90.0, impulse: 20.0 };
    let settings = ReachSettings { mode: Mode::CpStep, pushes: vec![sideways], duration: 6.0, ..Default::default() };
    let report = run_reach(&robot, &settings, |_| {}).expect("the reach runs");
    println!("{:?}; timeline {:?}; hand {:.1} mm", report.end, report.timeline, report.final_hand_distance * 1e3);
    assert!(!report.fell(), "{:?}", report.end);
    assert!(report.final_hand_distance < 0.02, "the hand ends {:.1} mm from the ball (limit 20 mm)", report.final_hand_distance * 1e3);
    assert!(report.final_com_speed < 0.02, "CoM at {:.1} mm/s at the end", report.final_com_speed * 1e3);
    assert_eq!(report.fallback_ticks, 0);
}

#[test]
fn a_map_run_in_two_slices_and_merged_is_the_map_run_at_once() {
    let robot = common::hrp2();
    let settings = PushMapSettings { modes: vec![Mode::CpStep], directions: 3, max_impulse: 40.0, resolution: 10.0, duration: 2.5, ..Default::default() };
    let folder = |name: &str| std::env::temp_dir().join(format!("stepstack-push-map-{name}-{}", std::process::id()));
    let whole = run_push_map(&robot, &settings, &BatchSettings { jobs: Some(2), shard: Shard::ALL }, |_| {}).expect("the map runs");
    let mut slices = Vec::new();
    for index in 0..2 {
        let batch = BatchSettings { jobs: Some(1), shard: Shard { index, count: 2 } };
        let slice = run_push_map(&robot, &settings, &batch, |_| {}).expect("the slice runs");
        assert!(slice.cells.len() < whole.cells.len(), "a slice runs only its part");
        let dir = folder(&format!("slice{index}"));
        slice.write(&dir, &settings.describe()).expect("the slice is written");
        slices.push(dir);
    }
    let (merged, text) = merge(&slices).expect("the slices merge");
    let (one, joined) = (folder("one"), folder("joined"));
    whole.write(&one, &settings.describe()).expect("written");
    merged.write(&joined, &text).expect("written");
    for file in ["push_map_cp-step.csv", "runs_cp-step.csv", "push_map_settings.txt"] {
        let a = std::fs::read_to_string(one.join(file)).unwrap();
        let b = std::fs::read_to_string(joined.join(file)).unwrap();
        assert_eq!(a, b, "{file} differs");
    }
    println!("{}", std::fs::read_to_string(one.join("push_map_cp-step.csv")).unwrap());
    // Slices of another map's settings do not merge.
    let other = PushMapSettings { resolution: 5.0, ..settings };
    std::fs::write(slices[1].join("push_map_settings.txt"), other.describe()).unwrap();
    assert!(merge(&slices).is_err());
    for dir in slices.iter().chain([&one, &joined]) {
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn the_push_reaches_the_plant_only_and_acts_for_its_duration() {
    // 20 N·s forward on the chest for 0.1 s: 200 N on the chest body's
    // xfrc_applied over exactly 100 ticks, nothing on any other body; the
    // CoM gains about 20/58 = 0.34 m/s, less what the feet take back.
    let robot = common::hrp2();
    let settings = PushSettings { mode: Mode::Cp, pushes: vec![Push { start: 1.0, duration: 0.1, direction_deg: 0.0, impulse: 20.0 }], duration: 1.2, ..Default::default() };
    let mut pushed_ticks = 0;
    let mut peak_speed: f64 = 0.0;
    run_push(&robot, &settings, |t| {
        let wrenches = t.simulation.data().xfrc_applied();
        let chest = robot.trunk.index();
        let on_chest = Vector3::new(wrenches[6 * chest], wrenches[6 * chest + 1], wrenches[6 * chest + 2]);
        let elsewhere: f64 = wrenches.iter().enumerate().filter(|(k, _)| k / 6 != chest || k % 6 >= 3).map(|(_, v)| v.abs()).sum();
        assert_eq!(elsewhere, 0.0);
        if on_chest.norm() > 0.0 {
            assert!((on_chest - Vector3::new(200.0, 0.0, 0.0)).norm() < 1e-9, "{on_chest}");
            pushed_ticks += 1;
        }
        peak_speed = peak_speed.max(t.controller.balance().com_velocity.x);
    })
    .expect("runs");
    assert_eq!(pushed_ticks, 100);
    assert!(peak_speed > 0.2 && peak_speed < 20.0 / 58.0, "peak CoM speed {peak_speed:.3} m/s");
}

#[test]
fn a_swing_too_weak_to_reach_its_height_lands_all_the_same_and_the_machine_goes_on() {
    // A leg that cannot lift in time, as with low knee torque limits: with
    // the swing task's stiffness at 20 1/s² the sole stays below the 2 cm
    // step height (here it hardly leaves the ground) 0.5 s after lift-off.
    // The machine must send it down from there and touch down instead of
    // waiting in its lift phase. A leg this weak cannot catch a 35 N·s push
    // and the robot falls after the touchdown: what this test holds is the
    // machine, not the balance.
    let robot = common::hrp2();
    let mut settings = PushSettings { mode: Mode::CpStep, pushes: vec![Push { start: 1.0, duration: 0.1, direction_deg: 0.0, impulse: 35.0 }], ..Default::default() };
    settings.tuning.swing_kp = 20.0;
    let report = run_push(&robot, &settings, |_| {}).expect("the push runs");
    println!("{}; {} steps; {:?}", report.end, report.steps, report.events);
    let timed_out = report.events.iter().position(|e| matches!(e, PushEvent::LiftTimedOut { .. })).expect("the lift times out");
    let PushEvent::LiftTimedOut { sole, height, time } = report.events[timed_out] else { unreachable!() };
    assert!(height < settings.tuning.step_height, "the sole was {:.1} cm up", height * 1e2);
    let touchdown = report.events[timed_out..].iter().find_map(|e| match *e {
        PushEvent::Touchdown { time: t, sole: s } if s == sole => Some(t),
        _ => None,
    });
    let touchdown = touchdown.expect("the swing sole touches down after its lift timed out");
    assert!(touchdown - time < 0.5, "touchdown {:.3} s after the timeout", touchdown - time);
}
