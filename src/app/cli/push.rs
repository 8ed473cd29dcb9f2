//! `push`, `push-map` and `soak`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::Args;

use super::args::{parse_count, parse_finite, parse_non_negative, parse_positive, BalanceModeArg, BatchArgs, OutputArgs, PlantArgs};
use super::{fell_code, load_robot, progress_bar, Outcome};
use crate::app::batch::thread_count;
use crate::app::push::{Push, PushSettings};
use crate::app::push_map::{merge, run_push_map, PushMapSettings};
use crate::app::push_outputs::{push_summary, run_push_experiment};
use crate::app::soak::{csv_line, run_soaks, write_csv, SoakSettings};
use crate::stacks::StackTuning;

#[derive(Args)]
pub struct PushArgs {
    /// Direction of the push, degrees from +x (forward), counter-clockwise seen from above (90: to the left).
    #[arg(long, value_parser = parse_finite, allow_hyphen_values = true)]
    direction: f64,
    /// Impulse = force × duration, N·s.
    #[arg(long, value_parser = parse_non_negative, allow_hyphen_values = true)]
    impulse: f64,
    /// Balance stack: cp (no step) or cp-step.
    #[arg(long, value_enum, default_value = "cp-step")]
    mode: BalanceModeArg,
    /// Start of the push, s.
    #[arg(long, default_value_t = 1.0, value_parser = parse_non_negative)]
    at: f64,
    /// Duration of the push, s.
    #[arg(long, default_value_t = 0.1, value_parser = parse_positive)]
    over: f64,
    /// Body pushed (at its centre of mass), by its MJCF name; default: the robot's trunk body.
    #[arg(long)]
    body: Option<String>,
    /// Simulated time, s.
    #[arg(long, default_value_t = 4.0, value_parser = parse_positive)]
    duration: f64,
    #[command(flatten)]
    plant: PlantArgs,
    #[command(flatten)]
    output: OutputArgs,
}

pub fn push(robot_file: &Path, args: PushArgs) -> Outcome {
    let robot = load_robot(robot_file)?;
    let settings = PushSettings {
        mode: args.mode.into(),
        pushes: vec![Push { start: args.at, duration: args.over, direction_deg: args.direction, impulse: args.impulse }],
        body: args.body,
        duration: args.duration,
        tuning: StackTuning::for_balance(),
        plant: args.plant.variant(),
    };
    settings.validate(&robot)?;
    settings.plant.plant_robot(&robot)?;
    let outputs = args.output.outputs()?;
    let bar = progress_bar(settings.duration, &format!("push ({})", settings.mode.name()));
    let result = run_push_experiment(&robot, &settings, &outputs, |t| bar.set_position((t * 1000.0).round() as u64));
    bar.finish_and_clear();
    let experiment = result?;
    print!("{}", push_summary(&robot, &settings, &experiment));
    Ok(fell_code(!experiment.report.stood()))
}

#[derive(Args)]
pub struct PushMapArgs {
    /// Modes to map (repeat the flag for several).
    #[arg(long, value_enum, default_values = ["cp", "cp-step"])]
    mode: Vec<BalanceModeArg>,
    /// Number of directions, evenly spaced from 0°.
    #[arg(long, default_value_t = 8, value_parser = parse_count)]
    directions: usize,
    /// Largest impulse tried, N·s.
    #[arg(long, default_value_t = 80.0, value_parser = parse_positive)]
    max_impulse: f64,
    /// Bisection resolution, N·s (impulses tried are its multiples).
    #[arg(long, default_value_t = 1.0, value_parser = parse_positive)]
    resolution: f64,
    /// Start and duration of each push, s.
    #[arg(long, default_value_t = 1.0, value_parser = parse_non_negative)]
    at: f64,
    #[arg(long, default_value_t = 0.1, value_parser = parse_positive)]
    over: f64,
    /// Simulated time of each run, s.
    #[arg(long, default_value_t = 4.0, value_parser = parse_positive)]
    duration: f64,
    /// Body pushed; default: the trunk body.
    #[arg(long)]
    body: Option<String>,
    /// Join the slices in these folders (written by --shard runs) instead of running anything.
    #[arg(long, num_args = 1.., conflicts_with_all = ["shard", "jobs"])]
    merge: Vec<PathBuf>,
    /// Output folder.
    #[arg(long, short, default_value = "out/push_map")]
    out: PathBuf,
    #[command(flatten)]
    plant: PlantArgs,
    #[command(flatten)]
    batch: BatchArgs,
}

pub fn push_map(robot_file: &Path, args: PushMapArgs) -> Outcome {
    if !args.merge.is_empty() {
        let (map, settings) = merge(&args.merge)?;
        let files = map.write(&args.out, &settings)?;
        println!("stepstack push-map: merged {} folders, {} cells", args.merge.len(), map.cells.len());
        print_map(&map);
        print_files(&files);
        return Ok(ExitCode::SUCCESS);
    }
    let robot = load_robot(robot_file)?;
    let mut modes = Vec::new();
    for mode in args.mode.iter().map(|&m| crate::stacks::Mode::from(m)) {
        if !modes.contains(&mode) {
            modes.push(mode);
        }
    }
    let settings = PushMapSettings {
        modes,
        directions: args.directions,
        max_impulse: args.max_impulse,
        resolution: args.resolution,
        at: args.at,
        over: args.over,
        duration: args.duration,
        body: args.body,
        tuning: StackTuning::for_balance(),
        plant: args.plant.variant(),
    };
    settings.validate(&robot)?;
    settings.plant.plant_robot(&robot)?;
    let batch = args.batch.settings();
    let wall = Instant::now();
    eprintln!("push-map: {} cells, slice {} on {} threads", settings.cells().len(), batch.shard, thread_count(&batch));
    let map = run_push_map(&robot, &settings, &batch, |cell| {
        let runs = cell.runs.len();
        eprintln!("  {} {:>6.1}°: survived {} N·s ({} runs)", cell.mode.name(), cell.direction_deg, cell.survived, runs);
    })?;
    let files = map.write(&args.out, &settings.describe())?;
    println!("stepstack push-map: {} on MuJoCo {}, slice {}, {} threads, wall time {:.1} s", robot.description.name, crate::sim::mujoco_version(), batch.shard, thread_count(&batch), wall.elapsed().as_secs_f64());
    print_map(&map);
    print_files(&files);
    Ok(ExitCode::SUCCESS)
}

fn print_map(map: &crate::app::push_map::PushMap) {
    println!("mode     direction  survived (N·s)  first fall (N·s)  survived runs with fallback ticks / CP ≥ 1 cm out");
    for cell in &map.cells {
        let fall = cell.first_fall.map(|f| format!("{f}")).unwrap_or_else(|| "-".into());
        let stood = cell.runs.iter().filter(|r| r.stood);
        let flagged = stood.filter(|r| r.fallback_ticks > 0 || r.worst_capture_point_excursion >= 0.01).count();
        println!("{:<8} {:>8.1}°  {:>14}  {:>16}  {flagged}", cell.mode.name(), cell.direction_deg, cell.survived, fall);
    }
}

fn print_files(files: &[PathBuf]) {
    println!("files:");
    for f in files {
        println!("  {}", f.display());
    }
}

#[derive(Args)]
pub struct SoakArgs {
    /// Simulated time, s.
    #[arg(long, default_value_t = 60.0, value_parser = parse_positive)]
    duration: f64,
    /// Time between pushes, s (the first at 1 s).
    #[arg(long, default_value_t = 2.5, value_parser = parse_positive)]
    every: f64,
    /// Impulse range, N·s: each push uniform in it, its direction uniform.
    #[arg(long, default_value_t = 5.0, value_parser = parse_non_negative, allow_hyphen_values = true)]
    min_impulse: f64,
    #[arg(long, default_value_t = 20.0, value_parser = parse_non_negative, allow_hyphen_values = true)]
    max_impulse: f64,
    /// Balance stack.
    #[arg(long, value_enum, default_value = "cp-step")]
    mode: BalanceModeArg,
    /// Run this many seeds, from --seed on (a batch on the worker threads).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    seeds: u64,
    /// Output folder for `soak_<mode>.csv`.
    #[arg(long, short, default_value = "out/soak")]
    out: PathBuf,
    #[command(flatten)]
    plant: PlantArgs,
    #[command(flatten)]
    batch: BatchArgs,
}

pub fn soak(robot_file: &Path, args: SoakArgs) -> Outcome {
    let robot = load_robot(robot_file)?;
    let settings = SoakSettings {
        mode: args.mode.into(),
        duration: args.duration,
        every: args.every,
        min_impulse: args.min_impulse,
        max_impulse: args.max_impulse,
        seed: args.plant.seed,
        plant: args.plant.variant(),
        ..SoakSettings::default()
    };
    settings.validate(&robot)?;
    settings.plant.plant_robot(&robot)?;
    let seeds: Vec<u64> = (0..args.seeds).map(|k| args.plant.seed + k).collect();
    let batch = args.batch.settings();
    let wall = Instant::now();
    println!("stepstack soak: {} on MuJoCo {}, mode {}, {} s, a push every {} s of {}-{} N·s", robot.description.name, crate::sim::mujoco_version(), settings.mode.name(), settings.duration, settings.every, settings.min_impulse, settings.max_impulse);
    println!("seed,pushes,pushes_survived,steps,fallback_ticks,outcome,fall_time_s,fatal_push_direction_deg,fatal_push_impulse_N_s");
    let soaks = run_soaks(&robot, &settings, &seeds, &batch, |soak| println!("{}", csv_line(soak)))?;
    let [summary, timeline] = write_csv(&args.out, settings.mode, &soaks)?;
    let fell = soaks.iter().filter(|s| !s.report.stood()).count();
    println!("stood {} of {} seeds; slice {}, {} threads, wall time {:.1} s", soaks.len() - fell, soaks.len(), batch.shard, thread_count(&batch), wall.elapsed().as_secs_f64());
    println!("files:\n  {}\n  {}", summary.display(), timeline.display());
    Ok(fell_code(fell > 0))
}
