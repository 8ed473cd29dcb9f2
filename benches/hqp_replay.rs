//! The HQP alone, on the levels of recorded runs: the standing stack (3 s)
//! and the cp-step reach (5 s, one step) are run once in closed loop and
//! every tick's levels written to `target/hqp-replay/NAME.levels`; a fresh
//! solver then solves them in order (warm starts carry from tick to tick
//! as in the run), timing every solve.
//!
//! ```text
//! cargo bench --bench hqp_replay                 # record if needed, 3 rounds, report
//! cargo bench --bench hqp_replay -- record       # record the two runs again
//! cargo bench --bench hqp_replay -- round        # one timed round per run (appended)
//! cargo bench --bench hqp_replay -- clarabel     # every 10th tick against the Clarabel path
//! cargo bench --bench hqp_replay -- report       # medians over the rounds so far
//! cargo bench --bench hqp_replay -- levels cp-step 0.7 0.95  # per level, in a window
//! ```
//!
//! `scripts/compare-daqp.sh` builds DAQP from its PyPI source and a small C
//! driver (`benches/daqp/driver.c`) that solves the same files, alternates
//! the two programs, and ends with `report`, which then puts DAQP's times
//! and its agreement with stepstack's solutions beside stepstack's.
//!
//! File layout (little endian): `HQPL`, u32 version 1, u32 n, u32 levels,
//! u32 ticks, per level u32 equality and inequality rows; then per tick an
//! f64 time (s) and per level A (row-major), b, C (row-major), lower,
//! upper. A solver's round appends one line of per-tick solve times (µs)
//! to `NAME.SOLVER.times`; its solutions (n f64 per tick) are in
//! `NAME.SOLVER.x`.

use std::fs::{self, File, OpenOptions};
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use nalgebra::{DMatrix, DVector};
use stepstack::app::scenario::{run_reach, Mode, ReachSettings};
use stepstack::controller::{Controller, ControllerSettings};
use stepstack::hqp::{HierarchicalQp, Level};
use stepstack::plant::Simulation;
use stepstack::robot::Robot;

const RUNS: [&str; 2] = ["standing", "cp-step"];
/// The window around the step of the cp-step run, s.
const STEP_WINDOW: (f64, f64) = (0.70, 0.95);

fn directory() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target/hqp-replay")
}

fn robot() -> Arc<Robot> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("mjcf/hrp2_like.toml");
    Arc::new(Robot::from_description_file(path).expect("robot"))
}

/// The levels of every tick of one run.
struct Recording {
    n: usize,
    shapes: Vec<(usize, usize)>,
    times: Vec<f64>,
    ticks: Vec<Vec<Level>>,
}

impl Recording {
    fn new() -> Recording {
        Recording { n: 0, shapes: Vec::new(), times: Vec::new(), ticks: Vec::new() }
    }

    fn push(&mut self, time: f64, hqp: &HierarchicalQp) {
        if self.ticks.is_empty() {
            self.n = hqp.n();
            self.shapes = (0..hqp.level_count()).map(|k| (hqp.level(k).equality_rows(), hqp.level(k).inequality_rows())).collect();
        }
        self.times.push(time);
        self.ticks.push((0..hqp.level_count()).map(|k| hqp.level(k).clone()).collect());
    }

    fn write(&self, path: &Path) -> std::io::Result<()> {
        let mut out = BufWriter::new(File::create(path)?);
        out.write_all(b"HQPL")?;
        for value in [1, self.n, self.shapes.len(), self.ticks.len()] {
            out.write_all(&(value as u32).to_le_bytes())?;
        }
        for &(equality, inequality) in &self.shapes {
            out.write_all(&(equality as u32).to_le_bytes())?;
            out.write_all(&(inequality as u32).to_le_bytes())?;
        }
        let put = |value: f64, out: &mut BufWriter<File>| out.write_all(&value.to_le_bytes());
        for (time, levels) in self.times.iter().zip(&self.ticks) {
            put(*time, &mut out)?;
            for level in levels {
                for matrix_and_vectors in [(&level.equality_matrix, vec![&level.equality_target]), (&level.inequality_matrix, vec![&level.inequality_lower, &level.inequality_upper])] {
                    let (matrix, vectors) = matrix_and_vectors;
                    for row in 0..matrix.nrows() {
                        for column in 0..matrix.ncols() {
                            put(matrix[(row, column)], &mut out)?;
                        }
                    }
                    for vector in vectors {
                        for &value in vector.iter() {
                            put(value, &mut out)?;
                        }
                    }
                }
            }
        }
        out.flush()
    }

    fn read(path: &Path) -> std::io::Result<Recording> {
        let mut input = BufReader::new(File::open(path)?);
        let mut magic = [0u8; 4];
        input.read_exact(&mut magic)?;
        assert_eq!(&magic, b"HQPL", "{} is not a level recording", path.display());
        let mut word = || -> std::io::Result<usize> {
            let mut bytes = [0u8; 4];
            input.read_exact(&mut bytes)?;
            Ok(u32::from_le_bytes(bytes) as usize)
        };
        let (_version, n, levels, ticks) = (word()?, word()?, word()?, word()?);
        let mut shapes = Vec::with_capacity(levels);
        for _ in 0..levels {
            shapes.push((word()?, word()?));
        }
        let mut recording = Recording { n, shapes, times: Vec::with_capacity(ticks), ticks: Vec::with_capacity(ticks) };
        let mut value = || -> std::io::Result<f64> {
            let mut bytes = [0u8; 8];
            input.read_exact(&mut bytes)?;
            Ok(f64::from_le_bytes(bytes))
        };
        for _ in 0..ticks {
            recording.times.push(value()?);
            let mut tick = Vec::with_capacity(levels);
            for (index, &(equality, inequality)) in recording.shapes.iter().enumerate() {
                let mut level = Level::new(format!("level {index}"), n, equality, inequality);
                let mut matrix = |rows: usize| -> std::io::Result<DMatrix<f64>> {
                    let mut data = Vec::with_capacity(rows * n);
                    for _ in 0..rows * n {
                        data.push(value()?);
                    }
                    Ok(DMatrix::from_row_slice(rows, n, &data))
                };
                level.equality_matrix = matrix(equality)?;
                let mut vector = |rows: usize| -> std::io::Result<DVector<f64>> { (0..rows).map(|_| value()).collect::<Result<Vec<_>, _>>().map(DVector::from_vec) };
                level.equality_target = vector(equality)?;
                let mut matrix = |rows: usize| -> std::io::Result<DMatrix<f64>> {
                    let mut data = Vec::with_capacity(rows * n);
                    for _ in 0..rows * n {
                        data.push(value()?);
                    }
                    Ok(DMatrix::from_row_slice(rows, n, &data))
                };
                level.inequality_matrix = matrix(inequality)?;
                let mut vector = |rows: usize| -> std::io::Result<DVector<f64>> { (0..rows).map(|_| value()).collect::<Result<Vec<_>, _>>().map(DVector::from_vec) };
                level.inequality_lower = vector(inequality)?;
                level.inequality_upper = vector(inequality)?;
                tick.push(level);
            }
            recording.ticks.push(tick);
        }
        Ok(recording)
    }
}

fn record() {
    let robot = robot();
    fs::create_dir_all(directory()).expect("target/hqp-replay");
    // Standing, 3 s.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/stacks/standing.toml");
    let settings = ControllerSettings::from_file(path).expect("standing stack");
    let mut simulation = Simulation::new(&robot).expect("simulation");
    let mut controller = Controller::new(&robot, settings, &simulation.measurement()).expect("controller");
    let mut standing = Recording::new();
    for _ in 0..3000 {
        let time = simulation.data().time();
        if simulation.tick(&mut controller).is_err() {
            break;
        }
        standing.push(time, controller.hqp());
    }
    standing.write(&directory().join("standing.levels")).expect("write");
    // The cp-step reach, 5 s.
    let mut reach = Recording::new();
    let settings = ReachSettings { mode: Mode::CpStep, ..Default::default() };
    run_reach(&robot, &settings, |view| reach.push(view.time, view.controller.hqp())).expect("reach");
    reach.write(&directory().join("cp-step.levels")).expect("write");
    println!("recorded {} standing and {} cp-step ticks in {}", standing.ticks.len(), reach.ticks.len(), directory().display());
}

fn load(name: &str) -> Recording {
    Recording::read(&directory().join(format!("{name}.levels"))).expect("a recording (run `cargo bench --bench hqp_replay -- record`)")
}

/// One timed pass over a recording with a fresh solver; returns the solve
/// times (µs) and the solutions.
fn replay(recording: &Recording, clarabel: bool, every: usize) -> (Vec<f64>, Vec<DVector<f64>>, Vec<Vec<f64>>) {
    let mut hqp = HierarchicalQp::new(recording.n, recording.ticks[0].clone(), Default::default()).expect("solver");
    hqp.set_use_clarabel(clarabel);
    let mut times = Vec::with_capacity(recording.ticks.len());
    let mut solutions = Vec::with_capacity(recording.ticks.len());
    let mut slacks = Vec::new();
    for levels in recording.ticks.iter().step_by(every) {
        for (k, level) in levels.iter().enumerate() {
            let target = hqp.level_mut(k);
            target.equality_matrix.copy_from(&level.equality_matrix);
            target.equality_target.copy_from(&level.equality_target);
            target.inequality_matrix.copy_from(&level.inequality_matrix);
            target.inequality_lower.copy_from(&level.inequality_lower);
            target.inequality_upper.copy_from(&level.inequality_upper);
        }
        let start = Instant::now();
        hqp.solve();
        times.push(start.elapsed().as_secs_f64() * 1e6);
        solutions.push(hqp.solution().clone());
        slacks.push(hqp.reports().iter().map(|r| r.slack_norm).collect());
    }
    (times, solutions, slacks)
}

fn write_round(name: &str, solver: &str, times: &[f64], solutions: &[DVector<f64>]) {
    let mut file = OpenOptions::new().create(true).append(true).open(directory().join(format!("{name}.{solver}.times"))).expect("times file");
    let line: Vec<String> = times.iter().map(|t| format!("{t:.3}")).collect();
    writeln!(file, "{}", line.join(" ")).expect("write times");
    let mut out = BufWriter::new(File::create(directory().join(format!("{name}.{solver}.x"))).expect("solutions file"));
    for x in solutions {
        for value in x.iter() {
            out.write_all(&value.to_le_bytes()).expect("write");
        }
    }
}

fn round() {
    for name in RUNS {
        let recording = load(name);
        let (times, solutions, _) = replay(&recording, false, 1);
        write_round(name, "stepstack", &times, &solutions);
    }
}

/// Per-tick medians over the rounds in `NAME.SOLVER.times`.
fn medians(name: &str, solver: &str) -> Option<(usize, Vec<f64>)> {
    let text = fs::read_to_string(directory().join(format!("{name}.{solver}.times"))).ok()?;
    let rounds: Vec<Vec<f64>> = text.lines().map(|line| line.split_whitespace().map(|v| v.parse().expect("a time")).collect()).collect();
    let ticks = rounds.first()?.len();
    let per_tick = (0..ticks)
        .map(|tick| {
            let mut values: Vec<f64> = rounds.iter().filter_map(|r| r.get(tick).copied()).collect();
            values.sort_by(f64::total_cmp);
            values[values.len() / 2]
        })
        .collect();
    Some((rounds.len(), per_tick))
}

fn solutions(name: &str, solver: &str, n: usize) -> Option<Vec<Vec<f64>>> {
    let bytes = fs::read(directory().join(format!("{name}.{solver}.x"))).ok()?;
    let values: Vec<f64> = bytes.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().unwrap())).collect();
    Some(values.chunks_exact(n).map(<[f64]>::to_vec).collect())
}

fn percentile(values: &[f64], fraction: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted[((sorted.len() - 1) as f64 * fraction).round() as usize]
}

fn report() {
    for name in RUNS {
        let recording = load(name);
        let window: Vec<usize> = (0..recording.times.len()).filter(|&t| recording.times[t] >= STEP_WINDOW.0 && recording.times[t] <= STEP_WINDOW.1).collect();
        println!("\n{name}: {} ticks, n = {}, {} levels", recording.ticks.len(), recording.n, recording.shapes.len());
        let mut rows = Vec::new();
        for solver in ["stepstack", "daqp"] {
            let Some((rounds, times)) = medians(name, solver) else { continue };
            let whole = (percentile(&times, 0.5), percentile(&times, 0.9), percentile(&times, 0.99));
            let step: Vec<f64> = window.iter().map(|&t| times[t]).collect();
            let around = if name == "cp-step" { Some((percentile(&step, 0.5), percentile(&step, 0.9))) } else { None };
            println!(
                "  {solver:<10} {rounds:>2} rounds: median {:7.1} µs, p90 {:7.1}, p99 {:7.1}{}",
                whole.0,
                whole.1,
                whole.2,
                around.map_or(String::new(), |(m, p)| format!("; around the step ({:.2}–{:.2} s, {} ticks): median {m:.1}, p90 {p:.1}", STEP_WINDOW.0, STEP_WINDOW.1, step.len()))
            );
            rows.push((solver, whole, around));
        }
        if let [(_, ours, our_step), (_, theirs, their_step)] = rows[..] {
            println!("  DAQP / stepstack: median {:.2}×, p90 {:.2}×", theirs.0 / ours.0, theirs.1 / ours.1);
            if let (Some(ours), Some(theirs)) = (our_step, their_step) {
                println!("  around the step:  median {:.2}×, p90 {:.2}×", theirs.0 / ours.0, theirs.1 / ours.1);
            }
        }
        if let (Some(ours), Some(theirs)) = (solutions(name, "stepstack", recording.n), solutions(name, "daqp", recording.n)) {
            let differences: Vec<f64> = ours
                .iter()
                .zip(&theirs)
                .map(|(a, b)| {
                    let scale = a.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
                    a.iter().zip(b).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())) / scale
                })
                .collect();
            let count = |limit: f64| differences.iter().filter(|&&d| d <= limit).count();
            println!(
                "  agreement of x (max |Δx| / max(1, |x|∞)): ≤ 1e-6 on {} of {} ticks, ≤ 1e-4 on {}, ≤ 1e-2 on {}; median {:.1e}, worst {:.1e}",
                count(1e-6),
                differences.len(),
                count(1e-4),
                count(1e-2),
                percentile(&differences, 0.5),
                percentile(&differences, 1.0)
            );
        }
    }
}

/// Every 10th tick of each run solved by a fresh cascade on the active-set
/// path and by one on the Clarabel path: the levels' optimal slacks (the
/// lexicographic objective, which both must reach) compared level by level
/// down to the first level where they differ by more than 1e-6 (relative
/// to max(1, ‖w*‖)); below it the two paths solve different problems.
fn clarabel() {
    for name in RUNS {
        let recording = load(name);
        let (_, _, ours) = replay(&recording, false, 10);
        let (_, _, theirs) = replay(&recording, true, 10);
        let mut agree = 0;
        let mut first_differences = vec![0usize; recording.shapes.len()];
        let mut ours_better = 0;
        let mut worst_agreeing: f64 = 0.0;
        for (a, b) in ours.iter().zip(&theirs) {
            let mut differed = false;
            for (level, (x, y)) in a.iter().zip(b).enumerate() {
                let difference = (x - y).abs() / x.abs().max(1.0);
                if difference > 1e-6 {
                    if std::env::var("REPLAY_VERBOSE").is_ok() {
                        println!("  level {level}: active set {x:.6e}, Clarabel {y:.6e}");
                    }
                    first_differences[level] += 1;
                    ours_better += usize::from(x < y);
                    differed = true;
                    break;
                }
                worst_agreeing = worst_agreeing.max(difference);
            }
            agree += usize::from(!differed);
        }
        println!(
            "{name}: {} ticks; every level's optimal slack agrees with Clarabel's to 1e-6 on {agree} (largest difference there {worst_agreeing:.1e}); first differing level per level index {first_differences:?}, the active set's slack the smaller there on {ours_better}",
            ours.len()
        );
    }
}

/// Per level over the ticks of `name` between `from` and `to` s: median
/// solve time, how many ticks needed a QP and their median active-set
/// iterations.
fn levels(name: &str, from: f64, to: f64) {
    let recording = load(name);
    let mut hqp = HierarchicalQp::new(recording.n, recording.ticks[0].clone(), Default::default()).expect("solver");
    let count = recording.shapes.len() + 1;
    let mut times = vec![Vec::new(); count];
    let mut iterations = vec![Vec::new(); count];
    for (levels, &time) in recording.ticks.iter().zip(&recording.times) {
        // Solved from 50 ms before the window on, for the warm starts.
        if time < from - 0.05 || time > to {
            continue;
        }
        for (k, level) in levels.iter().enumerate() {
            *hqp.level_mut(k) = level.clone();
        }
        hqp.solve();
        if time < from || time > to {
            continue;
        }
        for (k, report) in hqp.reports().iter().chain(std::iter::once(hqp.regularization_report())).enumerate() {
            times[k].push(report.solve_time.as_secs_f64() * 1e6);
            if report.method == stepstack::hqp::LevelMethod::QuadraticProgram {
                iterations[k].push(report.active_set_iterations as f64);
            }
        }
    }
    for k in 0..count {
        let qp_iterations = if iterations[k].is_empty() { 0.0 } else { percentile(&iterations[k], 0.5) };
        println!("  level {k}: median {:6.1} µs, p90 {:6.1}; QP on {:4} of {} ticks, median {qp_iterations} iterations", percentile(&times[k], 0.5), percentile(&times[k], 0.9), iterations[k].len(), times[k].len());
    }
}

fn main() {
    let words: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    match words.first().map(String::as_str) {
        Some("record") => record(),
        Some("round") => round(),
        Some("report") => report(),
        Some("clarabel") => clarabel(),
        Some("levels") => {
            let name = words.get(1).map_or("cp-step", String::as_str);
            let from = words.get(2).and_then(|w| w.parse().ok()).unwrap_or(0.0);
            let to = words.get(3).and_then(|w| w.parse().ok()).unwrap_or(f64::INFINITY);
            levels(name, from, to)
        }
        _ => {
            if !directory().join("cp-step.levels").exists() {
                record();
            }
            for _ in 0..3 {
                round();
            }
            report();
        }
    }
}
