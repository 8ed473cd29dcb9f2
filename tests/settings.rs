//! Controller settings from TOML: a typo or a bad value is refused with the
//! line and the reason; NaN states and bad measurements never panic.

use std::path::Path;

use stepstack::plant::Simulation;
use stepstack::{Controller, ControllerSettings, Measurement, TickOutcome};

mod common;

fn refused(text: &str) -> String {
    let robot = common::hrp2();
    match ControllerSettings::from_toml_str(text, Path::new("stack.toml")) {
        Err(e) => e.to_string(),
        Ok(settings) => match Controller::new(&robot, settings, &Simulation::new(&robot).unwrap().measurement()) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("settings must be refused:\n{text}"),
        },
    }
}

#[test]
fn an_unknown_task_kind_names_its_line() {
    let message = refused("[[levels]]\ntasks = [{ kind = \"com\", axes = \"xyz\", kp = 10.0 }]\n\n[[levels]]\ntasks = [{ kind = \"elbow\", kp = 1.0 }]\n");
    assert!(message.contains("line 5") && message.contains("elbow"), "{message}");
}

#[test]
fn a_negative_gain_names_its_line_and_why() {
    let message = refused("[[levels]]\ntasks = [{ kind = \"com\", axes = \"xyz\", kp = 10.0 }]\n[[levels]]\ntasks = [{ kind = \"posture\", kp = -5.0 }]\n");
    assert!(message.contains("line 4") && message.contains("kp must be positive"), "{message}");
}

#[test]
fn a_frame_that_does_not_exist_names_its_line() {
    let message = refused("[[levels]]\ntasks = [{ kind = \"hand\", hand = \"third\", kp = 10.0, offset = [0.1, 0.0, 0.0] }]\n");
    assert!(message.contains("line 2") && message.contains("third") && message.contains("right"), "{message}");
    let message = refused("[[levels]]\ntasks = [{ kind = \"posture\", kp = 10.0, joints = [\"RLEG_JOINT9\"] }]\n");
    assert!(message.contains("line 2") && message.contains("RLEG_JOINT9"), "{message}");
}

#[test]
fn a_capture_point_approach_gain_must_be_positive() {
    let message = refused("[[levels]]\ntasks = [{ kind = \"capture-point\", polygon = \"support\", approach_gain = 0.0 }]\n");
    assert!(message.contains("line 2") && message.contains("approach_gain"), "{message}");
    // `inf` is accepted: the paper's row exactly.
    let text = "[[levels]]\ntasks = [{ kind = \"capture-point\", polygon = \"support\", approach_gain = inf }]\n";
    let settings = ControllerSettings::from_toml_str(text, Path::new("cp.toml")).unwrap();
    let robot = common::hrp2();
    assert!(Controller::new(&robot, settings, &Simulation::new(&robot).unwrap().measurement()).is_ok());
}

#[test]
fn a_typo_in_a_key_names_its_line() {
    let message = refused("[hard]\nfriction_coeficient = 0.5\n[[levels]]\ntasks = [{ kind = \"posture\", kp = 1.0 }]\n");
    assert!(message.contains("line 2") && message.contains("friction_coeficient"), "{message}");
}

#[test]
fn joint_limit_horizons_must_be_positive() {
    for key in ["joint_limit_horizon", "joint_speed_horizon"] {
        let message = refused(&format!("[hard]\n{key} = 0.0\n[[levels]]\ntasks = [{{ kind = \"posture\", kp = 1.0 }}]\n"));
        assert!(message.contains(key) && message.contains("must be positive"), "{message}");
    }
}

#[test]
fn a_nan_in_the_state_gives_a_status_and_a_finite_fallback() {
    let robot = common::hrp2();
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/stacks/standing.toml")).unwrap();
    let settings = ControllerSettings::from_toml_str(&text, Path::new("standing.toml")).unwrap();
    let mut qpos = robot.nominal_qpos.as_slice().to_vec();
    let qvel = vec![0.0; robot.model.nv()];
    let sensors = vec![0.0; 64];
    let mut tau = vec![0.0; robot.model.nu()];
    let good = Measurement { time: 0.0, qpos: &qpos, qvel: &qvel, sensordata: &sensors };
    let mut controller = Controller::new(&robot, settings, &good).unwrap();
    assert_eq!(controller.tick(&good, &mut tau).unwrap(), TickOutcome::Solved);
    qpos[10] = f64::NAN;
    let bad = Measurement { time: 0.001, qpos: &qpos, qvel: &qvel, sensordata: &sensors };
    assert_eq!(controller.tick(&bad, &mut tau).unwrap(), TickOutcome::NonFiniteState);
    assert!(tau.iter().all(|t| t.is_finite()));
    // A measurement of the wrong size is an error, not a panic.
    let short = Measurement { time: 0.002, qpos: &qpos[..10], qvel: &qvel, sensordata: &sensors };
    assert!(controller.tick(&short, &mut tau).is_err());
}

#[test]
fn the_standing_stack_in_code_is_the_shipped_file() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/stacks/standing.toml");
    let file = ControllerSettings::from_file(path).unwrap();
    let code = stepstack::stacks::standing();
    assert_eq!(code.levels, file.levels);
    assert_eq!(code.hard, file.hard);
    assert_eq!(code.stepping, file.stepping);
}

#[test]
fn settings_written_in_code_name_the_level_and_task_of_a_bad_value() {
    use stepstack::tasks::{HandTaskSettings, TaskSettings};
    use stepstack::LevelSettings;
    let robot = common::hrp2();
    let mut settings = stepstack::stacks::standing();
    settings.levels.insert(1, LevelSettings::of(TaskSettings::Hand(HandTaskSettings::toward("third", 10.0, None))));
    let message = settings.validate(&robot).unwrap_err().to_string();
    assert!(message.contains("task level 1, task 0") && message.contains("third") && message.contains("right"), "{message}");
}
