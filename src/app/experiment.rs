//! The reaching experiment with its outputs: CSV log, plots, video.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::balance::ConvexPolygon;
use crate::app::log::{write_csv, LogRow};
use crate::robot::Robot;
use crate::app::scenario::{run_reach, ReachReport, ReachSettings, ScenarioError, TickView};
use crate::sim::render::{Marker, OffscreenRenderer, RenderError};
use crate::sim::Data;
use crate::app::video::{write_png, VideoError, VideoWriter};

/// How the run is filmed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Film {
    /// No rendering at all (no cost).
    None,
    /// An H.264 MP4 (yuv420p).
    Video,
    /// PNG frames in a `frames/` folder.
    Frames,
}

/// The video camera's default azimuth, degrees.
pub const DEFAULT_CAMERA_AZIMUTH: f64 = 145.0;

/// What to write, and where.
#[derive(Clone, Debug)]
pub struct Outputs {
    pub folder: PathBuf,
    pub csv: bool,
    pub plots: bool,
    pub film: Film,
    pub fps: u32,
    pub width: u32,
    pub height: u32,
    /// Log one tick in this many.
    pub log_every: u32,
    /// Direction the video's camera looks toward, degrees from +x
    /// counter-clockwise (145: from ahead and to the right of the robot).
    pub camera_azimuth_deg: f64,
}

impl Default for Outputs {
    fn default() -> Self {
        Outputs {
            folder: PathBuf::from("out"),
            csv: true,
            plots: true,
            film: Film::Video,
            fps: 30,
            width: 640,
            height: 480,
            log_every: 1,
            camera_azimuth_deg: DEFAULT_CAMERA_AZIMUTH,
        }
    }
}

/// Why the experiment failed.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Video(#[from] VideoError),
    #[error("cannot write {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("plot failed: {0}")]
    Plot(#[from] crate::app::plot::PlotError),
}

/// What the experiment produced.
#[derive(Debug)]
pub struct ExperimentReport {
    pub report: ReachReport,
    pub files: Vec<PathBuf>,
    /// Mean cost of rendering one frame.
    pub render_time_per_frame: Option<Duration>,
    pub frames: u64,
    /// Wall-clock time of the whole run.
    pub wall_time: Duration,
    /// Median controller tick.
    pub median_tick: Duration,
}

/// Off-screen filming of a run. The renderer is made at the first frame,
/// for the model the plant simulates (which a plant variant may change).
struct Filming {
    renderer: Option<(OffscreenRenderer, Data)>,
    width: u32,
    height: u32,
    azimuth: f64,
    rgb: Vec<u8>,
    video: Option<VideoWriter>,
    frames_folder: Option<PathBuf>,
    next_frame_time: f64,
    frame_period: f64,
    frames: u64,
    render_time: Duration,
    markers: Vec<Marker>,
    error: Option<ExperimentError>,
}

fn polygon_outline(polygon: &ConvexPolygon, height: f64, width: f64, rgba: [f32; 4], out: &mut Vec<Marker>) {
    let v = polygon.vertices();
    for i in 0..v.len() {
        let (a, b) = (v[i], v[(i + 1) % v.len()]);
        out.push(Marker::Segment { from: [a.x, a.y, height], to: [b.x, b.y, height], width, rgba });
    }
}

impl Filming {
    fn frame(&mut self, view: &TickView) {
        if self.error.is_some() || view.time + 1e-9 < self.next_frame_time {
            return;
        }
        self.next_frame_time += self.frame_period;
        let start = Instant::now();
        let result = self.render(view);
        self.render_time += start.elapsed();
        self.frames += 1;
        if let Err(e) = result {
            self.error = Some(e);
        }
    }

    fn render(&mut self, view: &TickView) -> Result<(), ExperimentError> {
        let model = &view.simulation.robot().model;
        if self.renderer.is_none() {
            let renderer = OffscreenRenderer::new(model, self.width, self.height)?;
            self.renderer = Some((renderer, Data::new(model).map_err(RenderError::from)?));
        }
        let Some((renderer, data)) = self.renderer.as_mut() else { return Ok(()) };
        data.copy_from(view.simulation.data()).map_err(RenderError::from)?;
        let balance = view.controller.balance();
        self.markers.clear();
        let cp = balance.capture_point;
        self.markers.push(Marker::Sphere { position: [cp.x, cp.y, 0.02], radius: 0.025, rgba: [0.9, 0.1, 0.1, 1.0] });
        let com = balance.com;
        self.markers.push(Marker::Sphere { position: [com.x, com.y, 0.02], radius: 0.02, rgba: [0.1, 0.3, 0.95, 1.0] });
        polygon_outline(&balance.support_polygon, 0.006, 0.005, [0.1, 0.8, 0.2, 1.0], &mut self.markers);
        polygon_outline(&balance.extended_polygon, 0.004, 0.003, [0.95, 0.8, 0.1, 1.0], &mut self.markers);
        self.markers.extend_from_slice(view.markers);
        renderer.set_free_camera([com.x, com.y, 0.7], 2.5, self.azimuth, -15.0);
        renderer.render(data, &self.markers, &mut self.rgb)?;
        if let Some(video) = self.video.as_mut() {
            video.write_frame(&self.rgb)?;
        }
        if let Some(folder) = &self.frames_folder {
            write_png(&folder.join(format!("frame_{:05}.png", self.frames)), self.width, self.height, &self.rgb)?;
        }
        Ok(())
    }
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> ExperimentError + '_ {
    move |source| ExperimentError::Io { path: path.to_path_buf(), source }
}

impl Filming {
    /// Starts filming when the outputs ask for it: the video or the frames
    /// folder (`<name>.mp4`, `frames_<mode>/`, added to `files`).
    fn start(outputs: &Outputs, name: &str, mode: &str, files: &mut Vec<PathBuf>) -> Result<Option<Filming>, ExperimentError> {
        if outputs.film == Film::None {
            return Ok(None);
        }
        crate::sim::render::offscreen_available()?;
        let (video, frames_folder) = if outputs.film == Film::Video {
            let path = outputs.folder.join(format!("{name}.mp4"));
            files.push(path.clone());
            (Some(VideoWriter::create(&path, outputs.width, outputs.height, outputs.fps)?), None)
        } else {
            let folder = outputs.folder.join(format!("frames_{mode}"));
            std::fs::create_dir_all(&folder).map_err(io_error(&folder))?;
            files.push(folder.clone());
            (None, Some(folder))
        };
        Ok(Some(Filming {
            renderer: None,
            width: outputs.width,
            height: outputs.height,
            azimuth: outputs.camera_azimuth_deg,
            rgb: Vec::new(),
            video,
            frames_folder,
            next_frame_time: 0.0,
            frame_period: 1.0 / f64::from(outputs.fps.max(1)),
            frames: 0,
            render_time: Duration::ZERO,
            markers: Vec::with_capacity(64),
            error: None,
        }))
    }

    /// Closes the video; the number of frames and the mean time of one.
    fn finish(self) -> Result<(u64, Option<Duration>), ExperimentError> {
        if let Some(error) = self.error {
            return Err(error);
        }
        let render_time = (self.frames > 0).then(|| self.render_time / self.frames as u32);
        if let Some(video) = self.video {
            video.finish()?;
        }
        Ok((self.frames, render_time))
    }
}

/// Everything a run's observer keeps: the log rows, the tick times, the
/// film. Shared by the reach and the push runs.
pub struct Recorder {
    rows: Vec<LogRow>,
    tick_times: Vec<Duration>,
    level_names: Vec<String>,
    filming: Option<Filming>,
    log_every: u64,
    ticks: u64,
    /// Files written so far.
    pub files: Vec<PathBuf>,
}

/// What a recorder made.
pub struct Recording {
    pub rows: Vec<LogRow>,
    pub files: Vec<PathBuf>,
    pub frames: u64,
    pub render_time_per_frame: Option<Duration>,
    pub median_tick: Duration,
}

impl Recorder {
    /// A recorder for the outputs; `name` names the video (`<name>.mp4`),
    /// `mode` the frames folder.
    pub fn start(outputs: &Outputs, name: &str, mode: &str) -> Result<Recorder, ExperimentError> {
        std::fs::create_dir_all(&outputs.folder).map_err(io_error(&outputs.folder))?;
        let mut files = Vec::new();
        let filming = Filming::start(outputs, name, mode, &mut files)?;
        Ok(Recorder { rows: Vec::new(), tick_times: Vec::new(), level_names: Vec::new(), filming, log_every: u64::from(outputs.log_every.max(1)), ticks: 0, files })
    }

    /// Records one tick.
    pub fn record(&mut self, view: &TickView) {
        if self.ticks.is_multiple_of(self.log_every) {
            self.rows.push(LogRow::from_view(view));
        }
        if self.level_names.is_empty() {
            self.level_names = view.controller.level_names().to_vec();
        }
        self.tick_times.push(view.controller.timings().total);
        self.ticks += 1;
        if let Some(f) = self.filming.as_mut() {
            f.frame(view);
        }
    }

    /// Closes the film and writes the CSV (`<name>.csv`) when asked.
    pub fn finish(self, outputs: &Outputs, name: &str) -> Result<Recording, ExperimentError> {
        let Recorder { rows, mut tick_times, level_names, filming, mut files, .. } = self;
        let (frames, render_time_per_frame) = match filming {
            Some(f) => f.finish()?,
            None => (0, None),
        };
        if outputs.csv {
            let path = outputs.folder.join(format!("{name}.csv"));
            write_csv(&path, &rows, &level_names).map_err(io_error(&path))?;
            files.push(path);
        }
        tick_times.sort();
        let median_tick = tick_times.get(tick_times.len() / 2).copied().unwrap_or_default();
        Ok(Recording { rows, files, frames, render_time_per_frame, median_tick })
    }
}

/// The two plots (motion along x, top view), PNG and SVG, added to `files`.
fn write_plots(rows: &[LogRow], report: &ReachReport, folder: &Path, mode: &str, files: &mut Vec<PathBuf>) -> Result<(), ExperimentError> {
    let stepping_sole = report.timeline.lift_offs.first().and_then(|_| {
        rows.iter().find_map(|r| match r.phase {
            crate::stepping::StepPhase::Lifting { swing, .. } => Some(swing),
            _ => None,
        })
    });
    let title = format!("reach, mode {mode}: motion along x");
    let (png, svg) = (folder.join(format!("forward_{mode}.png")), folder.join(format!("forward_{mode}.svg")));
    crate::app::plot::plot_forward_motion(rows, &report.timeline, stepping_sole, &title, &png, &svg)?;
    files.extend([png, svg]);
    let title = format!("reach, mode {mode}: top view");
    let (png, svg) = (folder.join(format!("top_{mode}.png")), folder.join(format!("top_{mode}.svg")));
    crate::app::plot::plot_top_view(rows, report.ball, &title, &png, &svg)?;
    files.extend([png, svg]);
    Ok(())
}

/// Runs the reaching experiment and writes its outputs. `progress` is called
/// with the simulated time every 10 ms of simulation.
pub fn run_reach_experiment(
    robot: &Arc<Robot>,
    settings: &ReachSettings,
    outputs: &Outputs,
    mut progress: impl FnMut(f64),
) -> Result<ExperimentReport, ExperimentError> {
    let wall = Instant::now();
    let mode = settings.mode.name();
    let name = format!("reach_{mode}");
    let mut recorder = Recorder::start(outputs, &name, mode)?;
    let mut tick = 0u64;
    let report = run_reach(robot, settings, |view| {
        recorder.record(view);
        if tick.is_multiple_of(10) {
            progress(view.time);
        }
        tick += 1;
    })?;
    let mut recording = recorder.finish(outputs, &name)?;
    if outputs.plots && !recording.rows.is_empty() {
        write_plots(&recording.rows, &report, &outputs.folder, mode, &mut recording.files)?;
    }
    Ok(ExperimentReport {
        report,
        files: recording.files,
        render_time_per_frame: recording.render_time_per_frame,
        frames: recording.frames,
        wall_time: wall.elapsed(),
        median_tick: recording.median_tick,
    })
}
