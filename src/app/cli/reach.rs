//! `reach`, `stand` and `import`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use clap::{Args, ValueEnum};
use nalgebra::Vector3;

use super::args::{parse_point, parse_positive, OutputArgs};
use super::{fell_code, load_robot, progress_bar, Outcome};
use crate::app::experiment::run_reach_experiment;
use crate::app::scenario::{Mode, ReachSettings, ScenarioError, StackTuning};
use crate::plant::{RunEnd, Simulation};
use crate::robot::Robot;
use crate::{stacks, Controller, ControllerSettings};

#[derive(Clone, Copy, ValueEnum)]
pub enum ModeArg {
    /// No CoM or CP control: the robot falls while reaching.
    None,
    /// CoM kept inside the support polygon: stays up, misses the ball.
    Com,
    /// CP kept inside the support polygon, no step: stays up, misses the ball.
    Cp,
    /// CP kept inside the extended polygon, stepping toward it (the paper's method).
    CpStep,
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Mode {
        match m {
            ModeArg::None => Mode::None,
            ModeArg::Com => Mode::Com,
            ModeArg::Cp => Mode::Cp,
            ModeArg::CpStep => Mode::CpStep,
        }
    }
}

#[derive(Args)]
pub struct ReachArgs {
    /// How balance is treated.
    #[arg(long, value_enum, default_value = "cp-step")]
    mode: ModeArg,
    /// Reaching hand, by its role name in the robot description.
    #[arg(long, default_value = "right")]
    hand: String,
    /// Ball centre in the world frame, metres, as X,Y,Z (default: ahead of the hand, out of reach).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    ball: Option<Vector3<f64>>,
    /// Simulated time, seconds.
    #[arg(long, default_value_t = 5.0, value_parser = parse_positive)]
    duration: f64,
    /// Height of the swing foot's intermediate target, metres.
    #[arg(long, default_value_t = 0.02, value_parser = parse_positive)]
    step_height: f64,
    /// Controller settings (TOML: hard level, solver, polygons, stepping, optional task levels).
    #[arg(long)]
    config: Option<PathBuf>,
    #[command(flatten)]
    output: OutputArgs,
}

#[derive(Args)]
pub struct ImportArgs {
    /// The URDF file.
    urdf: PathBuf,
    /// The robot file (TOML): soles, hands, armature, nominal posture.
    #[arg(long = "robot-file")]
    robot_file: PathBuf,
    /// Output folder for the MJCF and its description.
    #[arg(long, short)]
    out: PathBuf,
}

#[derive(Args)]
pub struct StandArgs {
    /// Simulated time, seconds.
    #[arg(long, default_value_t = 5.0, value_parser = parse_positive)]
    duration: f64,
    /// Controller stack (TOML); default: the shipped standing stack.
    #[arg(long)]
    config: Option<PathBuf>,
}

pub fn reach(robot_file: &Path, args: ReachArgs) -> Outcome {
    let ReachArgs { mode, hand, ball, duration, step_height, config, output } = args;
    // Everything is checked before anything is simulated or written.
    let robot = load_robot(robot_file)?;
    if robot.hand(&hand).is_none() {
        let known = robot.hands.iter().map(|h| h.name.clone()).collect();
        return Err(ScenarioError::UnknownHand { hand, known }.into());
    }
    if let Some(ball) = ball {
        if ball.z < 0.0 {
            return Err(ScenarioError::BallBelowFloor { z: ball.z }.into());
        }
    }
    let controller = config.as_deref().map(ControllerSettings::from_file).transpose()?;
    let tuning = StackTuning { step_height, ..StackTuning::default() };
    let settings = ReachSettings { mode: mode.into(), hand, ball, duration, tuning, controller, pushes: Vec::new() };
    // Validates the stack the run will use.
    let check_ball = ball.unwrap_or_else(|| Vector3::new(1.0, 0.0, 1.0));
    settings.stack(&robot, check_ball).validate(&robot)?;
    let outputs = output.outputs()?;
    let bar = progress_bar(duration, &format!("reach ({})", settings.mode.name()));
    let result = run_reach_experiment(&robot, &settings, &outputs, |t| bar.set_position((t * 1000.0).round() as u64));
    bar.finish_and_clear();
    let experiment = result?;
    print!("{}", crate::app::summary::reach_summary(&robot, &settings, &experiment));
    Ok(fell_code(experiment.report.fell()))
}

pub fn import(args: ImportArgs) -> Outcome {
    // The summary names the soles chosen and every importer warning.
    let imported = crate::urdf::import(&args.urdf, &args.robot_file)?;
    let files = imported.write(&args.out)?;
    print!("{}", imported.summary(&files));
    Ok(ExitCode::SUCCESS)
}

pub fn stand(robot_file: &Path, args: StandArgs) -> Outcome {
    let robot = load_robot(robot_file)?;
    let settings = match args.config {
        Some(path) => ControllerSettings::from_file(path)?,
        None => stacks::standing(),
    };
    let mut simulation = Simulation::new(&robot)?;
    let mut controller = Controller::new(&robot, settings, &simulation.measurement())?;
    let start = controller_com(&mut simulation, &robot);
    let bar = progress_bar(args.duration, "stand");
    let report = simulation.run_observed(args.duration, &mut controller, |d| bar.set_position((d.time() * 1000.0).round() as u64));
    bar.finish_and_clear();
    let end = controller_com(&mut simulation, &robot);
    println!("stepstack stand: {} on MuJoCo {}", robot.description.name, crate::sim::mujoco_version());
    match &report.end {
        RunEnd::Completed => println!("outcome: stood {:.2} s", report.time),
        end => println!("outcome: {end}"),
    }
    println!("CoM moved {:.2} mm; fallback ticks {}", (end - start).norm() * 1e3, controller.fallback_count());
    for w in crate::sim::take_warnings() {
        println!("MuJoCo warning: {w}");
    }
    Ok(fell_code(!matches!(report.end, RunEnd::Completed)))
}

fn controller_com(simulation: &mut Simulation, robot: &Arc<Robot>) -> Vector3<f64> {
    let Ok(mut data) = crate::robot::RobotData::new(robot) else { return Vector3::zeros() };
    match data.update(simulation.data().qpos(), simulation.data().qvel()) {
        Ok(()) => data.com,
        Err(_) => Vector3::zeros(),
    }
}
