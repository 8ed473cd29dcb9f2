//! The soak: one long run with a random push at regular intervals (the
//! direction uniform over the circle, the impulse uniform in a range, on the
//! trunk body), to see whether the robot survives pushes one after another
//! and not only one at a time from its initial stance. Its batch form runs
//! many seeds on every core.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::app::batch::{run_batch, BatchError, BatchSettings};
use crate::app::push::{run_push, Push, PushError, PushEvent, PushReport, PushSettings};
use crate::plant::{PlantVariant, Random, RunEnd};
use crate::robot::Robot;
use crate::stacks::{Mode, StackTuning};

/// Settings of a soak.
#[derive(Clone, Debug)]
pub struct SoakSettings {
    pub mode: Mode,
    /// Simulated time, s.
    pub duration: f64,
    /// Time between push starts, s.
    pub every: f64,
    /// The first push, s.
    pub first: f64,
    /// Each push lasts this long, s.
    pub push_duration: f64,
    /// Impulse range, N·s.
    pub min_impulse: f64,
    pub max_impulse: f64,
    /// Seed of the pushes (and of the measurement noise, if any).
    pub seed: u64,
    pub body: Option<String>,
    pub tuning: StackTuning,
    pub plant: PlantVariant,
}

impl Default for SoakSettings {
    fn default() -> Self {
        SoakSettings {
            mode: Mode::CpStep,
            duration: 60.0,
            every: 2.5,
            first: 1.0,
            push_duration: 0.1,
            min_impulse: 5.0,
            max_impulse: 20.0,
            seed: 0,
            body: None,
            tuning: StackTuning::for_balance(),
            plant: PlantVariant::default(),
        }
    }
}

/// Why a soak could not run.
#[derive(Debug, thiserror::Error)]
pub enum SoakError {
    #[error("{0}")]
    Settings(String),
    #[error(transparent)]
    Push(#[from] PushError),
    #[error(transparent)]
    Batch(#[from] BatchError),
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
}

impl SoakSettings {
    /// The pushes of this seed: every `every` s from `first` while they end
    /// before `duration`.
    pub fn pushes(&self) -> Vec<Push> {
        let mut random = Random::new(self.seed);
        let mut pushes = Vec::new();
        let mut start = self.first;
        while start + self.push_duration < self.duration {
            let direction_deg = 360.0 * random.uniform();
            let impulse = self.min_impulse + (self.max_impulse - self.min_impulse) * random.uniform();
            pushes.push(Push { start, duration: self.push_duration, direction_deg, impulse });
            start += self.every;
        }
        pushes
    }

    /// The push run of this seed.
    pub fn run_settings(&self) -> PushSettings {
        let plant = PlantVariant { seed: self.seed, ..self.plant.clone() };
        PushSettings { mode: self.mode, pushes: self.pushes(), body: self.body.clone(), duration: self.duration, tuning: self.tuning.clone(), plant }
    }

    /// Checks the settings (and the run they make) before anything runs.
    pub fn validate(&self, robot: &Robot) -> Result<(), SoakError> {
        let bad = |m: String| Err(SoakError::Settings(m));
        if !(self.every.is_finite() && self.every > self.push_duration) {
            return bad(format!("--every must be longer than a push ({} s), got {}", self.push_duration, self.every));
        }
        if !(self.min_impulse.is_finite() && self.min_impulse >= 0.0 && self.max_impulse.is_finite() && self.max_impulse >= self.min_impulse) {
            return bad(format!("the impulses must satisfy 0 ≤ --min-impulse ≤ --max-impulse, got {} and {}", self.min_impulse, self.max_impulse));
        }
        self.run_settings().validate(robot)?;
        Ok(())
    }
}

/// How one seed's soak went.
#[derive(Clone, Debug)]
pub struct SoakReport {
    pub seed: u64,
    pub pushes: Vec<Push>,
    pub report: PushReport,
}

impl SoakReport {
    /// The push that came last before a fall (the one the robot did not
    /// survive), if it fell.
    pub fn fatal_push(&self) -> Option<&Push> {
        let fall = self.report.fall()?.time;
        self.pushes.iter().rev().find(|p| p.start <= fall)
    }
}

/// Runs one seed's soak.
pub fn run_soak(robot: &Arc<Robot>, settings: &SoakSettings) -> Result<SoakReport, SoakError> {
    settings.validate(robot)?;
    let run = settings.run_settings();
    let report = run_push(robot, &run, |_| {})?;
    Ok(SoakReport { seed: settings.seed, pushes: run.pushes, report })
}

/// Runs the soak for each of `seeds` (this slice of them) on the batch's
/// threads; `done` hears of each finished seed.
pub fn run_soaks(
    robot: &Arc<Robot>,
    settings: &SoakSettings,
    seeds: &[u64],
    batch: &BatchSettings,
    done: impl Fn(&SoakReport) + Sync,
) -> Result<Vec<SoakReport>, SoakError> {
    settings.validate(robot)?;
    let results = run_batch(
        seeds,
        batch,
        |_, &seed| run_soak(robot, &SoakSettings { seed, ..settings.clone() }),
        |_, result| {
            if let Ok(report) = result {
                done(report);
            }
        },
    )?;
    results.into_iter().map(|(_, r)| r).collect()
}

const HEADER: &str = "seed,pushes,pushes_survived,steps,fallback_ticks,outcome,fall_time_s,fatal_push_direction_deg,fatal_push_impulse_N_s";

/// One CSV line of a soak.
pub fn csv_line(soak: &SoakReport) -> String {
    let r = &soak.report;
    let (outcome, time) = match &r.end {
        RunEnd::Completed => ("stood".to_string(), String::new()),
        RunEnd::Fell(fall) => ("fell".to_string(), format!("{:.3}", fall.time)),
        other => (other.to_string().replace(',', ";"), format!("{:.3}", r.time)),
    };
    let (direction, impulse) = soak.fatal_push().map(|p| (format!("{:.1}", p.direction_deg), format!("{:.2}", p.impulse))).unwrap_or_default();
    format!("{},{},{},{},{},{outcome},{time},{direction},{impulse}", soak.seed, r.pushes_started, r.pushes_survived, r.steps, r.fallback_ticks)
}

/// Writes `soak_<mode>.csv` in `folder`, one line per seed, and
/// `soak_<mode>_timeline.csv`, one line per event of every seed (pushes,
/// the CP leaving the support, lift-offs, touchdowns, rests, the returns to
/// the nominal stance, a fall); returns the two paths.
pub fn write_csv(folder: &Path, mode: Mode, soaks: &[SoakReport]) -> Result<[PathBuf; 2], SoakError> {
    let summary = folder.join(format!("soak_{}.csv", mode.name()));
    let timeline = folder.join(format!("soak_{}_timeline.csv", mode.name()));
    let write = |path: &Path, header: &str, lines: &mut dyn Iterator<Item = String>| -> Result<(), SoakError> {
        let result = (|| -> std::io::Result<()> {
            std::fs::create_dir_all(folder)?;
            let mut file = std::io::BufWriter::new(std::fs::File::create(path)?);
            writeln!(file, "{header}")?;
            for line in lines {
                writeln!(file, "{line}")?;
            }
            file.flush()
        })();
        result.map_err(|source| SoakError::Write { path: path.to_path_buf(), source })
    };
    write(&summary, HEADER, &mut soaks.iter().map(csv_line))?;
    let events = soaks.iter().flat_map(|soak| soak.report.events.iter().map(move |event| timeline_line(soak, event)));
    write(&timeline, TIMELINE_HEADER, &mut events.into_iter())?;
    Ok([summary, timeline])
}

const TIMELINE_HEADER: &str = "seed,time_s,event,sole,push_direction_deg,push_impulse_N_s";

/// One line of the timeline file: the event's name, the sole it concerns
/// (0 or 1) and, for a push, its direction and impulse.
fn timeline_line(soak: &SoakReport, event: &PushEvent) -> String {
    let (name, sole, push) = match *event {
        PushEvent::PushStarted { index, .. } => ("push", None, soak.pushes.get(index)),
        PushEvent::CapturePointLeftSupport { .. } => ("cp_left_support", None, None),
        PushEvent::LiftOff { sole, .. } => ("lift_off", Some(sole), None),
        PushEvent::Touchdown { sole, .. } => ("touchdown", Some(sole), None),
        PushEvent::LiftTimedOut { sole, .. } => ("lift_timed_out", Some(sole), None),
        PushEvent::AtRest { .. } => ("at_rest", None, None),
        PushEvent::RecenterStarted { sole, .. } => ("recenter_started", Some(sole), None),
        PushEvent::Recentered { .. } => ("recentered", None, None),
        PushEvent::Fell { .. } => ("fell", None, None),
    };
    let sole = sole.map(|s| s.to_string()).unwrap_or_default();
    let (direction, impulse) = push.map(|p| (format!("{:.1}", p.direction_deg), format!("{:.2}", p.impulse))).unwrap_or_default();
    format!("{},{:.3},{name},{sole},{direction},{impulse}", soak.seed, event.time())
}
