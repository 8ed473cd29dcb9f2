//! The controller in a MuJoCo loop of one's own, through the public API
//! only: load the robot, write the stack in code, tick the controller
//! between `mj_step1` and `mj_step2`, move a hand target while it runs, and
//! read the capture point and the stepping phase.
//!
//! ```text
//! cargo run --release --example embed
//! ```

use std::sync::Arc;

use nalgebra::Vector3;
use stepstack::plant::FallDetector;
use stepstack::tasks::{HandTaskSettings, PolygonChoice};
use stepstack::{Controller, ControllerSettings, Data, LevelSettings, Measurement, Robot, StepPhase, SteppingSettings, TaskSettings};

/// What the loop saw.
pub struct EmbedReport {
    /// Simulated time, s.
    pub time: f64,
    /// Time of the fall the detector saw, if any, s.
    pub fell_at: Option<f64>,
    /// Lift-offs of the stepping machine.
    pub steps: usize,
    /// Distance from the hand to the first target when the second replaces it, m.
    pub first_error: f64,
    /// Distance from the hand to the second target at the end, m.
    pub second_error: f64,
    /// Ticks whose torques were the controller's fallback.
    pub fallback_ticks: u64,
}

/// The stack, highest priority first below the hard level: the capture
/// point in the extended polygon (stepping when it leaves the feet), the
/// swing foot, the trunk upright with the CoM height, the right hand (idle
/// until it gets a target), the CoM brought to rest, the posture.
pub fn stack(robot: &Robot) -> ControllerSettings {
    let hand = HandTaskSettings { max_error: Some(0.3), idle: true, ..HandTaskSettings::toward("right", 100.0, None) };
    let mut settings = ControllerSettings::with_levels(vec![
        LevelSettings::of(TaskSettings::CapturePoint { polygon: PolygonChoice::Extended, approach_gain: None }),
        LevelSettings::of(TaskSettings::SwingFoot { kp: 1000.0, kv: None, max_error: Some(0.1) }),
        LevelSettings {
            tasks: vec![
                TaskSettings::Trunk { kp: 100.0, kv: None, axes: Some("xy".into()) },
                TaskSettings::Com { axes: "z".into(), kp: 100.0, kv: None, offset: None },
            ],
        },
        LevelSettings::of(TaskSettings::Hand(hand)),
        LevelSettings::of(TaskSettings::ComDamping { kv: 5.0, axes: None }),
        LevelSettings::of(TaskSettings::Posture { kp: 20.0, kv: None, joints: None }),
    ]);
    let foot_rules = SteppingSettings::for_robot(&robot.description.stepping);
    settings.stepping = Some(SteppingSettings { step_height: 0.02, ..foot_rules });
    settings
}

/// Runs `seconds` of simulated time: the hand stays idle for 0.5 s, then
/// reaches for `first` (world, m), and from 3 s on for `second`.
pub fn run(robot: &Arc<Robot>, first: Vector3<f64>, second: Vector3<f64>, seconds: f64) -> Result<EmbedReport, Box<dyn std::error::Error>> {
    let mut data = Data::new(&robot.model)?;
    data.reset_to_keyframe(robot.nominal_key)?;
    data.forward()?;
    let mut controller = Controller::new(robot, stack(robot), &Measurement::of(&data))?;
    let falls = FallDetector::new(robot, Default::default());
    let hand_site = robot.hand("right").ok_or("the robot has no right hand")?.1.site;
    let mut tau = vec![0.0; robot.model.nu()];
    let (mut fell_at, mut target, mut phase) = (None, None, StepPhase::DoubleSupport);
    let hand_to = |data: &Data, point: Vector3<f64>| (Vector3::from(data.site_position(hand_site)) - point).norm();
    let mut first_error = f64::INFINITY;
    while data.time() < seconds {
        let wanted = if data.time() >= 3.0 { second } else { first };
        if data.time() >= 0.5 && target != Some(wanted) {
            if target == Some(first) {
                first_error = hand_to(&data, first);
            }
            controller.set_hand_target("right", Some(wanted))?;
            target = Some(wanted);
        }
        data.step1()?;
        if let Some(fall) = falls.check(&data) {
            fell_at = Some(fall.time);
            break;
        }
        controller.tick(&Measurement::of(&data), &mut tau)?;
        data.ctrl_mut().copy_from_slice(&tau);
        data.step2()?;
        let balance = controller.balance();
        if balance.phase != phase {
            phase = balance.phase;
            let cp = balance.capture_point;
            println!("t = {:.3} s: {phase:?}, capture point ({:.3}, {:.3}) m", data.time(), cp.x, cp.y);
        }
    }
    Ok(EmbedReport {
        time: data.time(),
        fell_at,
        steps: controller.stepping().map_or(0, |m| m.events().iter().filter(|e| matches!(e, stepstack::stepping::StepEvent::LiftOff { .. })).count()),
        first_error,
        second_error: hand_to(&data, second),
        fallback_ticks: controller.fallback_count(),
    })
}

#[allow(dead_code)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("mjcf/hrp2_like.toml");
    let robot = Arc::new(Robot::from_description_file(file)?);
    // Out of reach, so that the robot steps; then back within reach.
    let report = run(&robot, Vector3::new(1.18, -0.25, 1.0), Vector3::new(0.75, -0.35, 1.1), 6.0)?;
    match report.fell_at {
        Some(time) => println!("fell at {time:.3} s"),
        None => println!(
            "stood {:.1} s, {} step(s); the hand came within {:.1} mm of the first target and ended {:.1} mm from the second; {} fallback ticks",
            report.time,
            report.steps,
            report.first_error * 1e3,
            report.second_error * 1e3,
            report.fallback_ticks
        ),
    }
    Ok(())
}
