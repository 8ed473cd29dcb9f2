//! Argument parsers and the flag groups several commands share.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use crate::app::batch::{BatchSettings, Shard};
use crate::app::experiment::{Film, Outputs};
use crate::plant::{MeasurementNoise, PlantVariant};
use crate::stacks::Mode;

pub fn parse_point(text: &str) -> Result<nalgebra::Vector3<f64>, String> {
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
    Ok(nalgebra::Vector3::from(v))
}

fn number(text: &str) -> Result<f64, String> {
    let value: f64 = text.parse().map_err(|_| format!("{text:?} is not a number"))?;
    if value.is_finite() { Ok(value) } else { Err(format!("{text:?} is not a finite number")) }
}

pub fn parse_positive(text: &str) -> Result<f64, String> {
    let value = number(text)?;
    if value > 0.0 { Ok(value) } else { Err(format!("must be positive, got {text}")) }
}

pub fn parse_non_negative(text: &str) -> Result<f64, String> {
    let value = number(text)?;
    if value >= 0.0 { Ok(value) } else { Err(format!("must be zero or positive, got {text}")) }
}

pub fn parse_finite(text: &str) -> Result<f64, String> {
    number(text)
}

pub fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text.split_once('x').ok_or_else(|| format!("expected WIDTHxHEIGHT, got {text:?}"))?;
    let parse = |s: &str| s.parse::<u32>().map_err(|_| format!("{s:?} is not a pixel count"));
    let (w, h) = (parse(w)?, parse(h)?);
    if w == 0 || h == 0 || w % 2 == 1 || h % 2 == 1 {
        return Err(format!("video sizes must be even and non-zero, got {w}x{h}"));
    }
    Ok((w, h))
}

pub fn parse_count(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("must be a whole number of at least 1, got {text:?}")),
    }
}

pub fn parse_shard(text: &str) -> Result<Shard, String> {
    text.parse::<Shard>().map_err(|e| e.to_string())
}

/// `--noise`: the stated deviations, or `q=RAD,v=RAD_PER_S,f=N`.
pub fn parse_noise(text: &str) -> Result<MeasurementNoise, String> {
    if text == "stated" {
        return Ok(MeasurementNoise::STATED);
    }
    let mut noise = MeasurementNoise::default();
    for part in text.split(',') {
        let (key, value) = part.split_once('=').ok_or_else(|| format!("--noise takes q=RAD,v=RAD_PER_S,f=N (or nothing for the stated noise), got {part:?}"))?;
        let value = parse_non_negative(value.trim())?;
        match key.trim() {
            "q" => noise.joint_position = value,
            "v" => noise.joint_velocity = value,
            "f" => noise.force = value,
            other => return Err(format!("--noise: unknown channel {other:?} (q: joint positions, rad; v: joint velocities, rad/s; f: sole forces, N)")),
        }
    }
    Ok(noise)
}

/// The balance modes a push runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BalanceModeArg {
    /// CP kept inside the support polygon, no step.
    Cp,
    /// CP kept inside the extended polygon, stepping toward it.
    CpStep,
}

impl From<BalanceModeArg> for Mode {
    fn from(m: BalanceModeArg) -> Mode {
        match m {
            BalanceModeArg::Cp => Mode::Cp,
            BalanceModeArg::CpStep => Mode::CpStep,
        }
    }
}

/// How the plant differs from the controller's model.
#[derive(Args, Clone, Debug, Default)]
pub struct PlantArgs {
    /// Simulate this MJCF of the same robot (other masses, a payload, other friction) instead of the description's; the controller keeps its own model.
    #[arg(long)]
    pub plant: Option<PathBuf>,
    /// Measurement noise: alone, the stated noise (σ 1 mrad on joint positions, 0.02 rad/s on joint velocities, 5 N on sole forces); or q=RAD,v=RAD_PER_S,f=N.
    #[arg(long, num_args = 0..=1, default_missing_value = "stated", value_parser = parse_noise)]
    pub noise: Option<MeasurementNoise>,
    /// Measurements reach the controller this many control ticks late.
    #[arg(long, default_value_t = 0)]
    pub delay_ticks: usize,
    /// Seed of the measurement noise (soaks: of the pushes too).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

impl PlantArgs {
    pub fn variant(&self) -> PlantVariant {
        PlantVariant { mjcf: self.plant.clone(), noise: self.noise.unwrap_or_default(), delay_ticks: self.delay_ticks, seed: self.seed }
    }
}

/// How a batch is spread.
#[derive(Args, Clone, Debug, Default)]
pub struct BatchArgs {
    /// Worker threads (default: one per core).
    #[arg(long, value_parser = parse_count)]
    pub jobs: Option<usize>,
    /// Run only slice I of N of the batch (0 ≤ I < N), e.g. a Slurm array or Kubernetes indexed-Job index.
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<Shard>,
}

impl BatchArgs {
    pub fn settings(&self) -> BatchSettings {
        BatchSettings { jobs: self.jobs, shard: self.shard.unwrap_or_default() }
    }
}

/// The film and the plots of a single run.
#[derive(Args, Clone, Debug)]
pub struct OutputArgs {
    /// Output folder for the CSV, plots and video.
    #[arg(long, short, default_value = "out")]
    pub out: PathBuf,
    /// Write an MP4 video (H.264, yuv420p) rendered off-screen with OSMesa.
    #[arg(long)]
    pub video: bool,
    /// Write PNG frames instead of a video.
    #[arg(long, conflicts_with = "video")]
    pub frames: bool,
    /// Frames per second of the video.
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..=120))]
    pub fps: u32,
    /// Video width and height in pixels (even numbers).
    #[arg(long, default_value = "640x480", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Log one control tick in N to the CSV.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub log_every: u32,
    /// Skip the plots.
    #[arg(long)]
    pub no_plots: bool,
}

impl OutputArgs {
    /// The outputs, after checking that the film can be made.
    pub fn outputs(&self) -> Result<Outputs, Box<dyn std::error::Error>> {
        let film = if self.video { Film::Video } else if self.frames { Film::Frames } else { Film::None };
        if film != Film::None {
            crate::sim::render::offscreen_available()?;
        }
        if film == Film::Video {
            crate::app::video::ffmpeg_available()?;
        }
        Ok(Outputs { folder: self.out.clone(), csv: true, plots: !self.no_plots, film, fps: self.fps, width: self.size.0, height: self.size.1, log_every: self.log_every, camera_azimuth_deg: crate::app::experiment::DEFAULT_CAMERA_AZIMUTH })
    }
}
