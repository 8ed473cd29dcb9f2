//! The push map: for each mode and each of N directions, the largest push
//! the robot survives, found by bisection on a grid of the resolution, each
//! run one line of `runs_<mode>.csv`, the map in `push_map_<mode>.csv`, and
//! a polar plot of every mode.
//!
//! A cell (mode, direction) is one job of the batch: its bisection runs in
//! order on one worker. Slices of the batch (`--shard`) write the same
//! files for their cells; [`merge`] joins them.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::app::batch::{run_batch, BatchError, BatchSettings};
use crate::app::push::{run_push, Push, PushError, PushReport, PushSettings};
use crate::plant::{FallCause, PlantVariant, RunEnd};
use crate::robot::Robot;
use crate::stacks::{Mode, StackTuning};

/// Settings of a push map.
#[derive(Clone, Debug)]
pub struct PushMapSettings {
    /// Modes mapped (cp and/or cp-step).
    pub modes: Vec<Mode>,
    /// Directions, evenly spaced from 0°.
    pub directions: usize,
    /// Largest impulse tried, N·s.
    pub max_impulse: f64,
    /// The bisection stops at this bracket, N·s; impulses tried are multiples of it.
    pub resolution: f64,
    /// Push start and duration, s.
    pub at: f64,
    pub over: f64,
    /// Simulated time of each run, s.
    pub duration: f64,
    /// Body pushed; `None`: the trunk body.
    pub body: Option<String>,
    pub tuning: StackTuning,
    pub plant: PlantVariant,
}

impl Default for PushMapSettings {
    fn default() -> Self {
        PushMapSettings {
            modes: vec![Mode::Cp, Mode::CpStep],
            directions: 8,
            max_impulse: 80.0,
            resolution: 1.0,
            at: 1.0,
            over: 0.1,
            duration: 4.0,
            body: None,
            tuning: StackTuning::for_balance(),
            plant: PlantVariant::default(),
        }
    }
}

/// Why a push map could not be made or merged.
#[derive(Debug, thiserror::Error)]
pub enum PushMapError {
    #[error("{0}")]
    Settings(String),
    #[error(transparent)]
    Push(#[from] PushError),
    #[error(transparent)]
    Batch(#[from] BatchError),
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("cannot read {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Merge { path: PathBuf, message: String },
    #[error("plot failed: {0}")]
    Plot(#[from] crate::app::plot::PlotError),
}

impl PushMapSettings {
    /// The settings of one run.
    fn run_settings(&self, mode: Mode, direction_deg: f64, impulse: f64) -> PushSettings {
        PushSettings {
            mode,
            pushes: vec![Push { start: self.at, duration: self.over, direction_deg, impulse }],
            body: self.body.clone(),
            duration: self.duration,
            tuning: self.tuning.clone(),
            plant: self.plant.clone(),
        }
    }

    /// Checks the settings, and one run of each mode, before anything runs.
    pub fn validate(&self, robot: &Robot) -> Result<(), PushMapError> {
        let bad = |m: String| Err(PushMapError::Settings(m));
        if self.modes.is_empty() {
            return bad("a push map needs at least one mode".into());
        }
        if self.directions == 0 {
            return bad("--directions must be at least 1".into());
        }
        if !(self.resolution.is_finite() && self.resolution > 0.0) {
            return bad(format!("--resolution must be a positive impulse in N·s, got {}", self.resolution));
        }
        if !(self.max_impulse.is_finite() && self.max_impulse >= self.resolution) {
            return bad(format!("--max-impulse must be at least the resolution ({} N·s), got {}", self.resolution, self.max_impulse));
        }
        for &mode in &self.modes {
            self.run_settings(mode, 0.0, self.max_impulse).validate(robot)?;
        }
        if self.at + self.over >= self.duration {
            return bad(format!("the push (at {} s, over {} s) must end before the run does ({} s)", self.at, self.over, self.duration));
        }
        Ok(())
    }

    /// The cells (mode, direction in degrees), mode-major: the jobs of the batch.
    pub fn cells(&self) -> Vec<(Mode, f64)> {
        let step = 360.0 / self.directions as f64;
        self.modes.iter().flat_map(|&m| (0..self.directions).map(move |k| (m, k as f64 * step))).collect()
    }

    /// The settings as `key = value` lines, written beside the map so that a
    /// merge can check its slices belong together.
    pub fn describe(&self) -> String {
        let modes: Vec<&str> = self.modes.iter().map(|m| m.name()).collect();
        let plant = &self.plant;
        let mjcf = plant.mjcf.as_ref().map(|p| p.display().to_string()).unwrap_or_default();
        format!(
            "modes = {modes:?}\ndirections = {}\nmax_impulse_N_s = {}\nresolution_N_s = {}\nat_s = {}\nover_s = {}\nduration_s = {}\nbody = {:?}\nplant_mjcf = {mjcf:?}\nnoise = [{}, {}, {}]\ndelay_ticks = {}\nseed = {}\n",
            self.directions,
            self.max_impulse,
            self.resolution,
            self.at,
            self.over,
            self.duration,
            self.body.clone().unwrap_or_default(),
            plant.noise.joint_position,
            plant.noise.joint_velocity,
            plant.noise.force,
            plant.delay_ticks,
            plant.seed,
        )
    }
}

/// One run of a map.
#[derive(Clone, Debug, PartialEq)]
pub struct MapRun {
    pub direction_deg: f64,
    pub impulse: f64,
    pub stood: bool,
    pub steps: usize,
    /// Fall time (s) and cause, if it fell.
    pub fall: Option<(f64, String)>,
    /// m.
    pub worst_capture_point_excursion: f64,
    pub fallback_ticks: u64,
}

impl MapRun {
    fn of(direction_deg: f64, impulse: f64, report: &PushReport) -> MapRun {
        let fall = match &report.end {
            RunEnd::Completed => None,
            RunEnd::Fell(fall) => Some((fall.time, cause_name(&fall.cause))),
            other => Some((report.time, other.to_string().replace(',', ";"))),
        };
        MapRun {
            direction_deg,
            impulse,
            stood: report.stood(),
            steps: report.steps,
            fall,
            worst_capture_point_excursion: report.worst_capture_point_excursion,
            fallback_ticks: report.fallback_ticks,
        }
    }
}

fn cause_name(cause: &FallCause) -> String {
    match cause {
        FallCause::Contact { geom, .. } => format!("contact:{geom}"),
        FallCause::RootTooLow { .. } => "root-low".into(),
        FallCause::TrunkTilted { .. } => "trunk-tilted".into(),
    }
}

/// The map of one cell.
#[derive(Clone, Debug, PartialEq)]
pub struct CellResult {
    pub mode: Mode,
    pub direction_deg: f64,
    /// Largest impulse survived, N·s (0 when even the smallest step fell).
    pub survived: f64,
    /// Smallest impulse tried that fell, N·s (`None`: none up to the maximum).
    pub first_fall: Option<f64>,
    /// The runs, in the order tried.
    pub runs: Vec<MapRun>,
}

/// Bisection on the grid k × resolution, k = 0 … ⌊max/resolution⌋: the
/// largest k survived is found assuming that a push survived means every
/// smaller one is (the runs file shows every probe, so a violation is visible).
fn map_cell(robot: &Arc<Robot>, settings: &PushMapSettings, mode: Mode, direction_deg: f64) -> Result<CellResult, PushError> {
    let top = (settings.max_impulse / settings.resolution + 1e-9).floor() as u64;
    let mut runs = Vec::new();
    let mut probe = |k: u64| -> Result<bool, PushError> {
        let impulse = k as f64 * settings.resolution;
        let report = run_push(robot, &settings.run_settings(mode, direction_deg, impulse), |_| {})?;
        runs.push(MapRun::of(direction_deg, impulse, &report));
        Ok(report.stood())
    };
    let (mut low, mut high) = (0u64, top);
    if probe(top)? {
        low = top;
    } else {
        while high - low > 1 {
            let middle = (low + high) / 2;
            if probe(middle)? {
                low = middle;
            } else {
                high = middle;
            }
        }
    }
    let survived = low as f64 * settings.resolution;
    let first_fall = (low != top).then_some(high as f64 * settings.resolution);
    Ok(CellResult { mode, direction_deg, survived, first_fall, runs })
}

/// A map: every cell this slice ran, mode-major, directions ascending.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PushMap {
    pub cells: Vec<CellResult>,
}

/// Runs this slice's cells of the map; `done` hears of each finished cell.
pub fn run_push_map(
    robot: &Arc<Robot>,
    settings: &PushMapSettings,
    batch: &BatchSettings,
    done: impl Fn(&CellResult) + Sync,
) -> Result<PushMap, PushMapError> {
    settings.validate(robot)?;
    let cells = settings.cells();
    let results = run_batch(
        &cells,
        batch,
        |_, &(mode, direction)| map_cell(robot, settings, mode, direction),
        |_, result| {
            if let Ok(cell) = result {
                done(cell);
            }
        },
    )?;
    let cells = results.into_iter().map(|(_, r)| r).collect::<Result<Vec<_>, _>>()?;
    Ok(PushMap { cells })
}

const RUNS_HEADER: &str = "direction_deg,impulse_N_s,outcome,steps,fall_time_s,fall_cause,worst_cp_excursion_m,fallback_ticks";
const MAP_HEADER: &str = "direction_deg,survived_impulse_N_s,first_fall_impulse_N_s";
/// Name of the settings file beside a map.
pub const SETTINGS_FILE: &str = "push_map_settings.txt";

impl PushMap {
    fn modes(&self) -> Vec<Mode> {
        let mut modes: Vec<Mode> = Vec::new();
        for cell in &self.cells {
            if !modes.contains(&cell.mode) {
                modes.push(cell.mode);
            }
        }
        modes
    }

    /// Writes `runs_<mode>.csv`, `push_map_<mode>.csv`, the settings and the
    /// polar plot (`push_map.png`, `push_map.svg`) into `folder`; returns the files.
    pub fn write(&self, folder: &Path, settings_text: &str) -> Result<Vec<PathBuf>, PushMapError> {
        std::fs::create_dir_all(folder).map_err(|source| PushMapError::Write { path: folder.into(), source })?;
        let mut files = Vec::new();
        for mode in self.modes() {
            let cells: Vec<&CellResult> = self.cells.iter().filter(|c| c.mode == mode).collect();
            let mut runs = vec![RUNS_HEADER.to_string()];
            let mut map = vec![MAP_HEADER.to_string()];
            for cell in &cells {
                runs.extend(cell.runs.iter().map(run_line));
                let fall = cell.first_fall.map(|f| format!("{f}")).unwrap_or_default();
                map.push(format!("{},{},{fall}", cell.direction_deg, cell.survived));
            }
            files.push(write_lines(&folder.join(format!("runs_{}.csv", mode.name())), &runs)?);
            files.push(write_lines(&folder.join(format!("push_map_{}.csv", mode.name())), &map)?);
        }
        let settings_path = folder.join(SETTINGS_FILE);
        std::fs::write(&settings_path, settings_text).map_err(|source| PushMapError::Write { path: settings_path.clone(), source })?;
        files.push(settings_path);
        let series: Vec<(String, Vec<(f64, f64)>)> = self
            .modes()
            .into_iter()
            .map(|mode| (mode.name().to_string(), self.cells.iter().filter(|c| c.mode == mode).map(|c| (c.direction_deg, c.survived)).collect()))
            .collect();
        let (png, svg) = (folder.join("push_map.png"), folder.join("push_map.svg"));
        crate::app::plot::polar::plot_push_map(&series, "largest push survived (N·s), by direction", &png, &svg)?;
        files.extend([png, svg]);
        Ok(files)
    }
}

fn run_line(run: &MapRun) -> String {
    let (outcome, time, cause) = match &run.fall {
        None => ("stood", String::new(), String::new()),
        Some((time, cause)) => ("fell", format!("{time:.3}"), cause.clone()),
    };
    format!(
        "{},{},{outcome},{},{time},{cause},{:.4},{}",
        run.direction_deg, run.impulse, run.steps, run.worst_capture_point_excursion, run.fallback_ticks
    )
}

fn write_lines(path: &Path, lines: &[String]) -> Result<PathBuf, PushMapError> {
    let write = || -> std::io::Result<()> {
        let mut file = std::io::BufWriter::new(std::fs::File::create(path)?);
        for line in lines {
            writeln!(file, "{line}")?;
        }
        file.flush()
    };
    write().map_err(|source| PushMapError::Write { path: path.into(), source })?;
    Ok(path.to_path_buf())
}

/// Joins the slices in `folders` (each written by [`PushMap::write`] with
/// the same settings) into one map; refuses slices of different settings
/// and a cell given twice with different results.
pub fn merge(folders: &[PathBuf]) -> Result<(PushMap, String), PushMapError> {
    let read = |path: &Path| std::fs::read_to_string(path).map_err(|source| PushMapError::Read { path: path.into(), source });
    let first = folders.first().ok_or_else(|| PushMapError::Settings("--merge needs at least one folder".into()))?;
    let settings = read(&first.join(SETTINGS_FILE))?;
    let mut cells: BTreeMap<(usize, u64), CellResult> = BTreeMap::new();
    for folder in folders {
        let path = folder.join(SETTINGS_FILE);
        if read(&path)? != settings {
            return Err(PushMapError::Merge { path, message: format!("the settings differ from those of {}", first.display()) });
        }
        for (order, mode) in Mode::ALL.into_iter().enumerate() {
            let map_path = folder.join(format!("push_map_{}.csv", mode.name()));
            if !map_path.exists() {
                continue;
            }
            for cell in read_cells(mode, &read(&map_path)?, &read(&folder.join(format!("runs_{}.csv", mode.name())))?, &map_path)? {
                let key = (order, (cell.direction_deg * 1e6).round() as u64);
                match cells.get(&key) {
                    Some(known) if *known != cell => {
                        let message = format!("direction {}° of mode {} differs from another slice's", cell.direction_deg, mode.name());
                        return Err(PushMapError::Merge { path: map_path.clone(), message });
                    }
                    _ => {
                        cells.insert(key, cell);
                    }
                }
            }
        }
    }
    Ok((PushMap { cells: cells.into_values().collect() }, settings))
}

fn read_cells(mode: Mode, map: &str, runs: &str, path: &Path) -> Result<Vec<CellResult>, PushMapError> {
    let bad = |message: String| PushMapError::Merge { path: path.into(), message };
    let number = |field: &str| field.parse::<f64>().map_err(|_| bad(format!("{field:?} is not a number")));
    let mut all_runs = Vec::new();
    for line in runs.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 8 {
            return Err(bad(format!("run line {line:?} has {} fields, expected 8", f.len())));
        }
        let fall = if f[2] == "fell" { Some((number(f[4])?, f[5].to_string())) } else { None };
        all_runs.push(MapRun {
            direction_deg: number(f[0])?,
            impulse: number(f[1])?,
            stood: f[2] == "stood",
            steps: f[3].parse().map_err(|_| bad(format!("{:?} is not a step count", f[3])))?,
            fall,
            worst_capture_point_excursion: number(f[6])?,
            fallback_ticks: f[7].parse().map_err(|_| bad(format!("{:?} is not a tick count", f[7])))?,
        });
    }
    let mut cells = Vec::new();
    for line in map.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 3 {
            return Err(bad(format!("map line {line:?} has {} fields, expected 3", f.len())));
        }
        let direction_deg = number(f[0])?;
        let first_fall = if f[2].is_empty() { None } else { Some(number(f[2])?) };
        let runs = all_runs.iter().filter(|r| r.direction_deg == direction_deg).cloned().collect();
        cells.push(CellResult { mode, direction_deg, survived: number(f[1])?, first_fall, runs });
    }
    Ok(cells)
}
