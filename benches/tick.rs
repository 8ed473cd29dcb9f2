//! `cargo bench`: medians of one physics step, one model-layer update, and
//! the controller tick split into its parts, for the standing, reaching and
//! stepping stacks. A plain harness (no statistics crate): every figure is
//! the median of many closed-loop ticks, printed as a table.

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use stepstack::controller::{Controller, ControllerSettings};
use stepstack::hqp::LevelMethod;
use stepstack::robot::{Robot, RobotData};
use stepstack::plant::Simulation;
use stepstack::app::scenario::{run_reach, Mode, ReachSettings};
use stepstack::sim::Data;

fn median(mut samples: Vec<Duration>) -> Duration {
    samples.sort();
    samples[samples.len() / 2]
}

fn micros(d: Duration) -> String {
    format!("{:8.1} µs", d.as_secs_f64() * 1e6)
}

fn robot() -> Arc<Robot> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("mjcf/hrp2_like.toml");
    Arc::new(Robot::from_description_file(path).expect("robot"))
}

fn physics_step(robot: &Arc<Robot>) -> Duration {
    let mut data = Data::new(&robot.model).unwrap();
    let mut samples = Vec::with_capacity(5000);
    for i in 0..5000 {
        if i % 200 == 0 {
            data.reset_to_keyframe(robot.nominal_key).unwrap();
        }
        let start = Instant::now();
        let _ = data.step();
        samples.push(start.elapsed());
    }
    median(samples)
}

fn model_update(robot: &Arc<Robot>) -> Duration {
    let mut data = Data::new(&robot.model).unwrap();
    data.reset_to_keyframe(robot.nominal_key).unwrap();
    let mut model = RobotData::new(robot).unwrap();
    let qpos = data.qpos().to_vec();
    let qvel: Vec<f64> = (0..robot.model.nv()).map(|i| 0.01 * i as f64).collect();
    let mut samples = Vec::with_capacity(5000);
    for _ in 0..5000 {
        let start = Instant::now();
        model.update(&qpos, &qvel).unwrap();
        samples.push(start.elapsed());
    }
    median(samples)
}

struct Split {
    model: Vec<Duration>,
    rows: Vec<Duration>,
    solve: Vec<Duration>,
    torque: Vec<Duration>,
    total: Vec<Duration>,
    levels: Vec<Vec<LevelSample>>,
}

/// One level of one tick: its time, and its active-set iterations when it
/// solved a QP.
#[derive(Clone, Copy)]
struct LevelSample {
    time: Duration,
    qp_iterations: Option<u32>,
}

impl Split {
    fn new() -> Split {
        Split { model: vec![], rows: vec![], solve: vec![], torque: vec![], total: vec![], levels: vec![] }
    }
    fn record(&mut self, controller: &Controller) {
        let t = controller.timings();
        self.model.push(t.model_update);
        self.rows.push(t.rows);
        self.solve.push(t.solve);
        self.torque.push(t.torque_recovery);
        self.total.push(t.total);
        let hqp = controller.hqp();
        self.levels.resize(hqp.reports().len(), Vec::new());
        for (k, report) in hqp.reports().iter().enumerate() {
            let qp_iterations = (report.method == LevelMethod::QuadraticProgram).then_some(report.active_set_iterations);
            self.levels[k].push(LevelSample { time: report.solve_time, qp_iterations });
        }
    }
    fn print(self, name: &str, level_names: &[String]) {
        println!("\n{name} ({} ticks)", self.total.len());
        println!("  model update     {}", micros(median(self.model)));
        println!("  task rows        {}", micros(median(self.rows)));
        println!("  HQP solve        {}", micros(median(self.solve)));
        let any_qp = self.levels.iter().flatten().any(|sample| sample.qp_iterations.is_some());
        let iterations_per_tick: Vec<u32> = (0..self.total.len())
            .map(|tick| self.levels.iter().map(|level| level[tick].qp_iterations.unwrap_or(0)).sum())
            .collect();
        if any_qp {
            println!("    {:<30}{:>11}   {:<14}{:>11}{:>11} {:>7}", "level", "median", "ticks with QP", "with QP", "without", "it./QP");
        }
        for (k, samples) in self.levels.into_iter().enumerate() {
            if samples.is_empty() {
                continue;
            }
            let name = level_names.get(k).map(String::as_str).unwrap_or("");
            let all = micros(median(samples.iter().map(|sample| sample.time).collect()));
            if any_qp {
                println!("    level {k} {name:<22} {all}   {}", qp_split(&samples));
            } else {
                println!("    level {k} {name:<22} {all}");
            }
        }
        println!("  τ recovery       {}", micros(median(self.torque)));
        println!("  whole tick       {}", micros(median(self.total.clone())));
        let mut sorted = self.total;
        sorted.sort();
        println!(
            "  tick p90 / p99 / max {} / {} / {}",
            micros(quantile(&sorted, 0.9)),
            micros(quantile(&sorted, 0.99)),
            micros(sorted[sorted.len() - 1])
        );
        if any_qp {
            println!("  {}", iteration_tail(&iterations_per_tick));
        }
    }
}

/// The entry at `fraction` of the way through `sorted` (ascending), the
/// last one at most.
fn quantile<T: Copy>(sorted: &[T], fraction: f64) -> T {
    sorted[((sorted.len() as f64 * fraction) as usize).min(sorted.len() - 1)]
}

/// The active-set iterations of a tick, summed over its levels: their
/// median, p90, p99 and maximum over the run, and how many ticks took more
/// than 60. Unlike the times, these do not move with the machine's load:
/// the slowest ticks are the longest walks, so this tracks the tail.
fn iteration_tail(per_tick: &[u32]) -> String {
    let mut sorted = per_tick.to_vec();
    sorted.sort_unstable();
    let at = |fraction| quantile(&sorted, fraction);
    let long = sorted.iter().filter(|&&n| n > 60).count();
    format!(
        "active-set iterations a tick: median {} / p90 {} / p99 {} / max {}; {long} ticks above 60",
        at(0.5),
        at(0.9),
        at(0.99),
        sorted[sorted.len() - 1]
    )
}

/// How many of a level's ticks solved a QP, the median time of those and
/// of the others, and the mean active-set iterations per QP: where a
/// level's time goes when its least-squares candidate breaks a held row.
fn qp_split(samples: &[LevelSample]) -> String {
    let (with_qp, without): (Vec<LevelSample>, Vec<LevelSample>) =
        samples.iter().partition(|sample| sample.qp_iterations.is_some());
    let median_of = |part: &[LevelSample]| {
        if part.is_empty() {
            format!("{:>11}", "—")
        } else {
            micros(median(part.iter().map(|sample| sample.time).collect()))
        }
    };
    let iterations: u64 = with_qp.iter().filter_map(|sample| sample.qp_iterations).map(u64::from).sum();
    let per_qp = if with_qp.is_empty() { 0.0 } else { iterations as f64 / with_qp.len() as f64 };
    format!(
        "{:>5} of {:<5} {} {} {per_qp:5.1}",
        with_qp.len(),
        samples.len(),
        median_of(&with_qp),
        median_of(&without)
    )
}

fn stack(robot: &Arc<Robot>, file: &str, seconds: f64) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/stacks").join(file);
    let settings = ControllerSettings::from_file(path).unwrap();
    let mut simulation = Simulation::new(robot).unwrap();
    let mut controller = Controller::new(robot, settings, &simulation.measurement()).unwrap();
    let mut split = Split::new();
    for _ in 0..(seconds * 1000.0) as usize {
        if simulation.tick(&mut controller).is_err() {
            break;
        }
        split.record(&controller);
    }
    let names = controller.level_names().to_vec();
    split.print(&format!("controller tick, {file}"), &names);
}

fn stepping(robot: &Arc<Robot>) {
    let mut split = Split::new();
    let mut names = Vec::new();
    let settings = ReachSettings { mode: Mode::CpStep, ..Default::default() };
    run_reach(robot, &settings, |view| {
        split.record(view.controller);
        if names.is_empty() {
            names = view.controller.level_names().to_vec();
        }
    })
    .unwrap();
    split.print("controller tick, reach in cp-step mode (steps, inequalities active)", &names);
}

fn main() {
    // `cargo bench --bench tick -- standing` runs only the parts whose name
    // holds one of the words given (physics, model, standing, reaching,
    // cp-step); cargo's own `--bench` flag is not a filter.
    let filters: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let wanted = |name: &str| filters.is_empty() || filters.iter().any(|f| name.contains(f.as_str()));
    let robot = robot();
    println!("stepstack benchmarks: medians of closed-loop ticks (release build)");
    if wanted("physics") {
        println!("physics step (mj_step)  {}", micros(physics_step(&robot)));
    }
    if wanted("model") {
        println!("model-layer update      {}", micros(model_update(&robot)));
    }
    if wanted("standing") {
        stack(&robot, "standing.toml", 3.0);
    }
    if wanted("reaching") {
        stack(&robot, "reaching.toml", 3.0);
    }
    if wanted("cp-step") {
        stepping(&robot);
    }
}
