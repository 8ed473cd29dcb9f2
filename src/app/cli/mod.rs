//! The `stepstack` command line: the paper's reach, standing, pushes, push
//! maps, soaks and URDF import. Exit codes: 0 done, 1 the robot fell, 2 bad
//! input (refused before anything runs) or a failure.

mod args;
mod push;
mod reach;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::robot::Robot;

/// The robot description shipped with the crate.
pub const DEFAULT_ROBOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/mjcf/hrp2_like.toml");

#[derive(Parser)]
#[command(name = "stepstack", version, about = "Whole-body inverse dynamics with a capture-point task and automatic stepping, in MuJoCo")]
struct Cli {
    /// Robot description file (TOML beside the MJCF).
    #[arg(long, global = true, default_value = DEFAULT_ROBOT)]
    robot: PathBuf,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Reach for a ball beyond the arm's reach (the paper's Section V experiment).
    Reach(reach::ReachArgs),
    /// Import a URDF humanoid into an MJCF scene and robot description the controller runs on.
    Import(reach::ImportArgs),
    /// Stand in the nominal posture under the standing stack and report what happened.
    Stand(reach::StandArgs),
    /// Push the standing robot (the mode's balance stack, hands held) and report whether it stood.
    Push(push::PushArgs),
    /// The largest push survived in each direction, by bisection, for each mode.
    PushMap(push::PushMapArgs),
    /// Random pushes at regular intervals over a long run, for one seed or many.
    Soak(push::SoakArgs),
}

/// Parses the command line and runs it.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Reach(args) => reach::reach(&cli.robot, args),
        Command::Import(args) => reach::import(args),
        Command::Stand(args) => reach::stand(&cli.robot, args),
        Command::Push(args) => push::push(&cli.robot, args),
        Command::PushMap(args) => push::push_map(&cli.robot, args),
        Command::Soak(args) => push::soak(&cli.robot, args),
    };
    match result {
        Ok(code) => code,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}

/// What a command returns: its exit code, or an error printed with exit code 2.
type Outcome = Result<ExitCode, Box<dyn std::error::Error>>;

/// Exit code 1 when the robot fell, 0 otherwise.
fn fell_code(fell: bool) -> ExitCode {
    if fell { ExitCode::from(1) } else { ExitCode::SUCCESS }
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

fn load_robot(path: &Path) -> Result<Arc<Robot>, crate::RobotError> {
    Robot::from_description_file(path).map(Arc::new)
}
