//! `stepstack`: run the paper's reaching experiment, or stand, headless.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use nalgebra::Vector3;

use stepstack::app::experiment::{run_reach_experiment, Film, Outputs};
use stepstack::app::scenario::{Mode, ReachSettings, ScenarioError, StackTuning};
use stepstack::plant::{RunEnd, Simulation};
use stepstack::robot::Robot;
use stepstack::{stacks, Controller, ControllerSettings};

const DEFAULT_ROBOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/mjcf/hrp2_like.toml");

#[derive(Parser)]
#[command(name = "stepstack", version, about = "Whole-body inverse dynamics with a capture-point task and automatic stepping, in MuJoCo")]
struct Cli {
    /// Robot description file (TOML beside the MJCF).
    #[arg(long, global = true, default_value = DEFAULT_ROBOT)]
    robot: PathBuf,
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum ModeArg {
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

#[derive(Subcommand)]
enum Command {
    /// Reach for a ball beyond the arm's reach (the paper's Section V experiment).
    Reach {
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
        /// Output folder for the CSV, plots and video.
        #[arg(long, short, default_value = "out")]
        out: PathBuf,
        /// Controller settings (TOML: hard level, solver, polygons, stepping, optional task levels).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Write an MP4 video (H.264, yuv420p) rendered off-screen with OSMesa.
        #[arg(long)]
        video: bool,
        /// Write PNG frames instead of a video.
        #[arg(long, conflicts_with = "video")]
        frames: bool,
        /// Frames per second of the video.
        #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..=120))]
        fps: u32,
        /// Video width and height in pixels (even numbers).
        #[arg(long, default_value = "640x480", value_parser = parse_size)]
        size: (u32, u32),
        /// Log one control tick in N to the CSV.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
        log_every: u32,
        /// Skip the plots.
        #[arg(long)]
        no_plots: bool,
    },
    /// Import a URDF humanoid into an MJCF scene and robot description the controller runs on.
    Import {
        /// The URDF file.
        urdf: PathBuf,
        /// The robot file (TOML): soles, hands, armature, nominal posture.
        #[arg(long = "robot-file")]
        robot_file: PathBuf,
        /// Output folder for the MJCF and its description.
        #[arg(long, short)]
        out: PathBuf,
    },
    /// Stand in the nominal posture under the standing stack and report what happened.
    Stand {
        /// Simulated time, seconds.
        #[arg(long, default_value_t = 5.0, value_parser = parse_positive)]
        duration: f64,
        /// Controller stack (TOML); default: the shipped standing stack.
        #[arg(long)]
        config: Option<PathBuf>,
    },
}

fn parse_point(text: &str) -> Result<Vector3<f64>, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected X,Y,Z in metres, got {text:?}"));
    }
    let mut v = [0.0; 3];
    for (slot, part) in v.iter_mut().zip(&parts) {
        *slot = part.parse::<f64>().map_err(|_| format!("{part:?} is not a number"))?;
        if !slot.is_finite() {
            return Err(format!("{part:?} is not a finite number"));
        }
    }
    Ok(Vector3::from(v))
}

fn parse_positive(text: &str) -> Result<f64, String> {
    let value: f64 = text.parse().map_err(|_| format!("{text:?} is not a number"))?;
    if value.is_finite() && value > 0.0 { Ok(value) } else { Err(format!("must be positive, got {text}")) }
}

fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text.split_once('x').ok_or_else(|| format!("expected WIDTHxHEIGHT, got {text:?}"))?;
    let parse = |s: &str| s.parse::<u32>().map_err(|_| format!("{s:?} is not a pixel count"));
    let (w, h) = (parse(w)?, parse(h)?);
    if w == 0 || h == 0 || w % 2 == 1 || h % 2 == 1 {
        return Err(format!("video sizes must be even and non-zero, got {w}x{h}"));
    }
    Ok((w, h))
}

fn progress_bar(total: f64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new((total * 1000.0).round() as u64);
    if std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ms simulated ({elapsed})") {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(what.to_string());
    } else {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar
}

fn load_robot(path: &Path) -> Result<Arc<Robot>, stepstack::RobotError> {
    Robot::from_description_file(path).map(Arc::new)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode, Box<dyn std::error::Error>> {
    match cli.command {
        Command::Reach { mode, hand, ball, duration, step_height, out, config, video, frames, fps, size, log_every, no_plots } => {
            // Everything is checked before anything is simulated or written.
            let robot = load_robot(&cli.robot)?;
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
            let settings = ReachSettings { mode: mode.into(), hand, ball, duration, tuning, controller };
            // Validates the stack the run will use.
            let check_ball = ball.unwrap_or_else(|| Vector3::new(1.0, 0.0, 1.0));
            settings.stack(&robot, check_ball).validate(&robot)?;
            let film = if video { Film::Video } else if frames { Film::Frames } else { Film::None };
            if film != Film::None {
                stepstack::sim::render::offscreen_available()?;
            }
            if film == Film::Video {
                stepstack::app::video::ffmpeg_available()?;
            }
            let outputs = Outputs { folder: out, csv: true, plots: !no_plots, film, fps, width: size.0, height: size.1, log_every };
            let bar = progress_bar(duration, &format!("reach ({})", settings.mode.name()));
            let result = run_reach_experiment(&robot, &settings, &outputs, |t| bar.set_position((t * 1000.0).round() as u64));
            bar.finish_and_clear();
            let experiment = result?;
            print!("{}", stepstack::app::summary::reach_summary(&robot, &settings, &experiment));
            Ok(ExitCode::SUCCESS)
        }
        Command::Import { urdf, robot_file, out } => {
            // The summary names the soles chosen and every importer warning.
            let imported = stepstack::urdf::import(&urdf, &robot_file)?;
            let files = imported.write(&out)?;
            print!("{}", imported.summary(&files));
            Ok(ExitCode::SUCCESS)
        }
        Command::Stand { duration, config } => {
            let robot = load_robot(&cli.robot)?;
            let settings = match config {
                Some(path) => ControllerSettings::from_file(path)?,
                None => stacks::standing(),
            };
            let mut simulation = Simulation::new(&robot)?;
            let mut controller = Controller::new(&robot, settings, &simulation.measurement())?;
            let start = controller_com(&mut simulation, &robot);
            let bar = progress_bar(duration, "stand");
            let report = simulation.run_observed(duration, &mut controller, |d| bar.set_position((d.time() * 1000.0).round() as u64));
            bar.finish_and_clear();
            let end = controller_com(&mut simulation, &robot);
            println!("stepstack stand: {} on MuJoCo {}", robot.description.name, stepstack::sim::mujoco_version());
            match &report.end {
                RunEnd::Completed => println!("outcome: stood {:.2} s", report.time),
                end => println!("outcome: {end}"),
            }
            println!("CoM moved {:.2} mm; fallback ticks {}", (end - start).norm() * 1e3, controller.fallback_count());
            for w in stepstack::sim::take_warnings() {
                println!("MuJoCo warning: {w}");
            }
            Ok(if matches!(report.end, RunEnd::Completed) { ExitCode::SUCCESS } else { ExitCode::from(1) })
        }
    }
}

fn controller_com(simulation: &mut Simulation, robot: &Arc<Robot>) -> Vector3<f64> {
    let Ok(mut data) = stepstack::robot::RobotData::new(robot) else { return Vector3::zeros() };
    match data.update(simulation.data().qpos(), simulation.data().qvel()) {
        Ok(()) => data.com,
        Err(_) => Vector3::zeros(),
    }
}
