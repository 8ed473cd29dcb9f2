//! Where in the front half-space the `cp-step` reach works: runs the
//! paper's experiment for a grid of balls and both hands and prints one
//! line per ball and a summary by number of steps.
//!
//! ```text
//! cargo run --release --example reach_map                 # x = 0.75 … 1.25 m
//! cargo run --release --example reach_map -- 0.95 1.1     # chosen x values, m
//! cargo run --release --example reach_map -- --jobs 1     # one worker thread
//! cargo run --release --example reach_map -- --shard 0/4  # slice 0 of 4 (0-based)
//! cargo run --release --example reach_map -- --offset 0,0.0005,0  # every ball 0.5 mm left
//! ```
//!
//! A ball counts as reached when the robot stays up, the hand ends within
//! 2 cm of it and the CoM has come to rest (< 2 cm/s) at the end of an 8 s
//! run, the issue's criteria.
//! Runs are spread over the machine's cores by the app's batch machinery
//! (rayon; `--jobs` caps the threads, `--shard I/N` runs one slice).
//! `--offset X,Y,Z` (m) moves every ball by the same small amount: at the
//! map's edge an outcome can change with half a millimetre, so comparing two
//! builds on several slightly moved maps tells the code from the grid.

use std::error::Error;
use std::sync::Arc;

use nalgebra::Vector3;
use stepstack::app::batch::{run_batch, BatchSettings, Shard};
use stepstack::app::scenario::{run_reach, Mode, ReachReport, ReachSettings};
use stepstack::robot::Robot;

/// Simulated time of each run, s: longer than the CLI's 5 s so that reaches
/// of three or four steps can finish.
const DURATION: f64 = 8.0;

/// Lateral positions (m, world y) and heights (m) of the grid.
const LATERAL: [f64; 5] = [-0.6, -0.3, 0.0, 0.3, 0.6];
const HEIGHT: [f64; 3] = [0.8, 1.0, 1.2];

/// What the command line asks for.
struct Arguments {
    /// x values of the grid, m.
    ahead: Vec<f64>,
    /// Added to every ball, m.
    offset: Vector3<f64>,
    batch: BatchSettings,
}

fn arguments() -> Result<Arguments, Box<dyn Error>> {
    let mut ahead = Vec::new();
    let mut offset = Vector3::zeros();
    let mut batch = BatchSettings::default();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--jobs" => batch.jobs = Some(args.next().ok_or("--jobs needs a number")?.parse()?),
            "--shard" => batch.shard = args.next().ok_or("--shard needs I/N")?.parse::<Shard>()?,
            "--offset" => offset = parse_offset(&args.next().ok_or("--offset needs X,Y,Z in metres")?)?,
            x => ahead.push(x.parse::<f64>().map_err(|_| format!("{x:?} is neither a flag nor an x value in metres"))?),
        }
    }
    if ahead.is_empty() {
        ahead = vec![0.75, 0.9, 0.95, 1.05, 1.1, 1.25];
    }
    Ok(Arguments { ahead, offset, batch })
}

/// `X,Y,Z` in metres, each finite.
fn parse_offset(text: &str) -> Result<Vector3<f64>, Box<dyn Error>> {
    let parts: Vec<f64> = text.split(',').map(|p| p.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| format!("--offset {text:?}: expected X,Y,Z in metres"))?;
    match parts[..] {
        [x, y, z] if parts.iter().all(|p| p.is_finite()) => Ok(Vector3::new(x, y, z)),
        _ => Err(format!("--offset {text:?}: expected three finite numbers X,Y,Z in metres").into()),
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let Arguments { ahead, offset, batch } = arguments()?;
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("mjcf/hrp2_like.toml");
    let robot = Arc::new(Robot::from_description_file(file)?);

    let mut balls = Vec::new();
    for hand in ["right", "left"] {
        for &x in &ahead {
            for y in LATERAL {
                for z in HEIGHT {
                    balls.push((hand, Vector3::new(x, y, z) + offset));
                }
            }
        }
    }
    let wall = std::time::Instant::now();
    let results = run_batch(
        &balls,
        &batch,
        |_, &(hand, ball)| {
            let settings = ReachSettings { mode: Mode::CpStep, hand: hand.into(), ball: Some(ball), duration: DURATION, ..Default::default() };
            run_reach(&robot, &settings, |_| {}).map_err(|e| e.to_string())
        },
        |_, _| {},
    )?;

    // By number of steps taken: [reached, stood but missed, fell].
    let mut by_steps = [[0usize; 3]; 4];
    // Reached runs that broke one of the issue's other limits.
    let (mut cp_outside, mut with_fallbacks) = (0usize, 0usize);
    println!("hand   ball (x, y, z) m       steps  outcome");
    for (index, report) in &results {
        let (hand, ball) = balls[*index];
        let report = report.as_ref().map_err(|e| format!("{hand} hand, ball {ball:?}: {e}"))?;
        let steps = report.timeline.touchdowns.len();
        let (column, outcome) = classify(report);
        by_steps[steps.min(3)][column] += 1;
        let excursion = report.worst_capture_point_excursion.unwrap_or(0.0);
        if column == 0 {
            cp_outside += usize::from(excursion >= 0.01);
            with_fallbacks += usize::from(report.fallback_ticks > 0);
        }
        println!(
            "{hand:<6} ({:5.2}, {:5.2}, {:4.2})  {steps:>5}  {outcome}; CP at most {:.1} mm outside its polygon; {} fallback ticks",
            ball.x,
            ball.y,
            ball.z,
            excursion * 1e3,
            report.fallback_ticks
        );
    }
    println!("\nsteps  reached  missed (stood)  fell");
    for (steps, [reached, missed, fell]) in by_steps.iter().enumerate() {
        let label = if steps == 3 { "3+".to_string() } else { steps.to_string() };
        println!("{label:>5}  {reached:>7}  {missed:>14}  {fell:>4}");
    }
    println!("\nof the reached: {cp_outside} with the CP 1 cm or more outside its polygon, {with_fallbacks} with fallback ticks");
    println!("slice {} on {} threads, wall time {:.0} s", batch.shard, stepstack::app::batch::thread_count(&batch), wall.elapsed().as_secs_f64());
    Ok(())
}

fn classify(report: &ReachReport) -> (usize, String) {
    if let Some(fall) = &report.timeline.fall {
        return (2, format!("fell at {:.2} s", fall.time));
    }
    if report.final_hand_distance < 0.02 && report.final_com_speed < 0.02 {
        (0, format!("reached ({:.1} mm)", report.final_hand_distance * 1e3))
    } else {
        (1, format!("missed by {:.1} mm, CoM at {:.1} mm/s", report.final_hand_distance * 1e3, report.final_com_speed * 1e3))
    }
}
