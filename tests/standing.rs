//! Closed loop at 1 kHz in MuJoCo: standing and reaching within range.

mod common;

use std::path::Path;

use nalgebra::Vector3;
use stepstack::plant::Simulation;
use stepstack::{Controller, ControllerSettings, TickOutcome};

fn stack(name: &str) -> ControllerSettings {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/stacks").join(name);
    ControllerSettings::from_file(path).unwrap()
}

#[test]
fn stands_ten_seconds_with_com_and_posture_tasks() {
    let robot = common::hrp2();
    let mut simulation = Simulation::new(&robot).unwrap();
    let mut controller = Controller::new(&robot, stack("standing.toml"), &simulation.measurement()).unwrap();
    let sole_start: Vec<Vector3<f64>> = robot.soles.iter().map(|s| Vector3::from(simulation.data().site_position(s.site))).collect();
    let mut com_start = None;
    let (mut com_drift, mut sole_slide, mut sole_tilt): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut fallbacks = 0;
    for tick in 0..10_000 {
        let fall = simulation.tick(&mut controller).unwrap_or_else(|end| panic!("tick {tick}: {end:?}"));
        assert!(fall.is_none(), "{}", fall.unwrap());
        if !matches!(controller.outcome(), TickOutcome::Solved | TickOutcome::Inaccurate) {
            fallbacks += 1;
        }
        let com = controller.balance().com;
        let start = *com_start.get_or_insert(com);
        com_drift = com_drift.max((com - start).norm());
        for (s, sole) in robot.soles.iter().enumerate() {
            let p = Vector3::from(simulation.data().site_position(sole.site));
            sole_slide = sole_slide.max((p - sole_start[s]).xy().norm());
            let r = simulation.data().site_rotation(sole.site);
            sole_tilt = sole_tilt.max(r[8].clamp(-1.0, 1.0).acos());
        }
        if tick % 1000 == 0 {
            println!("t = {:.1} s: CoM drift {:.2} mm, {:?}, solve {:?}", tick as f64 / 1000.0, com_drift * 1e3, controller.outcome(), controller.timings().solve);
        }
    }
    println!("CoM drift {:.2} mm, sole slide {:.3} mm, sole tilt {:.4}°, fallbacks {fallbacks}", com_drift * 1e3, sole_slide * 1e3, sole_tilt.to_degrees());
    assert_eq!(fallbacks, 0, "every tick must solve");
    assert!(com_drift < 0.005, "CoM drifted {:.2} mm (limit 5 mm)", com_drift * 1e3);
    assert!(sole_slide < 0.002, "a sole slid {:.3} mm (limit 2 mm)", sole_slide * 1e3);
    assert!(sole_tilt < 0.5f64.to_radians(), "a sole tilted {:.3}° (limit 0.5°)", sole_tilt.to_degrees());
}

#[test]
fn reaches_within_range_and_stays_up() {
    let robot = common::hrp2();
    let mut simulation = Simulation::new(&robot).unwrap();
    let mut controller = Controller::new(&robot, stack("reaching.toml"), &simulation.measurement()).unwrap();
    let (hand, _) = robot.hand("right").unwrap();
    let hand_site = robot.hands[hand].site;
    let start = Vector3::from(simulation.data().site_position(hand_site));
    let target = start + Vector3::new(0.2, 0.0, 0.1);
    let mut fallbacks = 0;
    // The motion lasts 1 s; the error is judged 1 s after it ends.
    for tick in 0..2000 {
        let fall = simulation.tick(&mut controller).unwrap_or_else(|end| panic!("tick {tick}: {end:?}"));
        assert!(fall.is_none(), "{}", fall.unwrap());
        if !matches!(controller.outcome(), TickOutcome::Solved | TickOutcome::Inaccurate) {
            fallbacks += 1;
        }
        if tick % 250 == 0 {
            println!("t = {:.2} s: hand error {:.1} mm, {:?}, solve {:?}", tick as f64 / 1000.0, controller.hand_error("right").unwrap() * 1e3, controller.outcome(), controller.timings().solve);
        }
    }
    simulation.data_mut().forward().unwrap();
    let error = (Vector3::from(simulation.data().site_position(hand_site)) - target).norm();
    println!("hand error 1 s after the motion: {:.2} mm, fallbacks {fallbacks}", error * 1e3);
    assert_eq!(fallbacks, 0);
    assert!(error < 0.01, "hand {:.1} mm from its target (limit 10 mm)", error * 1e3);
}

#[test]
fn a_user_task_from_plain_rows_takes_its_priority() {
    // Plain rows on v̇: the head yaw joint's acceleration drives it to 0.3 rad
    // with a PD refilled each tick, above the posture task that wants 0.
    use stepstack::tasks::UserTask;
    let robot = common::hrp2();
    let head = robot.joints.iter().find(|j| j.name == "HEAD_JOINT0").unwrap().clone();
    let nv = robot.model.nv();
    let (q_index, dof) = (head.qpos_index, head.dof_index);
    let task = UserTask::dynamic(
        "head-yaw",
        nv,
        1,
        0,
        Box::new(move |context, a, b, _, _, _| {
            a.fill(0.0);
            a[(0, dof)] = 1.0;
            let (q, v) = (context.qpos[q_index], context.model.velocity[dof]);
            b[0] = -100.0 * (q - 0.3) - 20.0 * v;
        }),
    );
    let mut simulation = Simulation::new(&robot).unwrap();
    // Priority 2: below the CoM and trunk levels, above the posture level.
    let mut controller = Controller::builder(&robot, stack("standing.toml")).task(2, Box::new(task)).build(&simulation.measurement()).unwrap();
    for _ in 0..1500 {
        assert!(simulation.tick(&mut controller).unwrap().is_none());
    }
    let angle = simulation.data().qpos()[q_index];
    assert!((angle - 0.3).abs() < 1e-3, "head yaw at {angle} rad, the user task asks 0.3 rad (±1 mrad)");
    assert_eq!(controller.level_names()[3], "head-yaw");
}

/// A head-yaw PD on plain rows (a user task), as in the test above.
fn head_yaw_task(robot: &stepstack::Robot) -> stepstack::tasks::UserTask {
    let head = robot.joints.iter().find(|j| j.name == "HEAD_JOINT0").unwrap().clone();
    let (q_index, dof) = (head.qpos_index, head.dof_index);
    stepstack::tasks::UserTask::dynamic(
        "head-yaw",
        robot.model.nv(),
        1,
        0,
        Box::new(move |context, a, b, _, _, _| {
            a.fill(0.0);
            a[(0, dof)] = 1.0;
            b[0] = -100.0 * (context.qpos[q_index] - 0.3) - 20.0 * context.model.velocity[dof];
        }),
    )
}

#[test]
fn a_restart_after_a_reset_is_a_fresh_controller() {
    // Run the balance stack with a user task and a hand target, reset the
    // plant, restart: from then on the torques must be those of a
    // controller built fresh at the reset state, to the bit.
    use stepstack::stacks::{balance, Hands, StackTuning};
    let robot = common::hrp2();
    let settings = balance(&robot, true, Hands::Idle, &StackTuning::default());
    let mut simulation = Simulation::new(&robot).unwrap();
    let mut controller =
        Controller::builder(&robot, settings.clone()).task(3, Box::new(head_yaw_task(&robot))).build(&simulation.measurement()).unwrap();
    controller.set_hand_target("right", Some(Vector3::new(0.5, -0.3, 1.0))).unwrap();
    for _ in 0..500 {
        assert!(simulation.tick(&mut controller).unwrap().is_none());
    }
    let names = controller.level_names().to_vec();
    let mut fresh_simulation = Simulation::new(&robot).unwrap();
    let mut simulation = Simulation::new(&robot).unwrap();
    controller.restart(&simulation.measurement()).unwrap();
    let mut fresh =
        Controller::builder(&robot, settings).task(3, Box::new(head_yaw_task(&robot))).build(&fresh_simulation.measurement()).unwrap();
    assert_eq!(controller.level_names(), names.as_slice(), "the user task keeps its level");
    assert_eq!(controller.level_names(), fresh.level_names());
    for tick in 0..300 {
        assert!(simulation.tick(&mut controller).unwrap().is_none());
        assert!(fresh_simulation.tick(&mut fresh).unwrap().is_none());
        assert_eq!(simulation.data().ctrl(), fresh_simulation.data().ctrl(), "tick {tick} after the restart");
    }
    assert_eq!(controller.fallback_count(), 0);
}
