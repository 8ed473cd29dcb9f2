//! A push run with its outputs: the CSV log, the plots (motion along the
//! push, top view), the video with the push drawn as an arrow, and the
//! one-screen summary.

use std::fmt::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use nalgebra::Vector3;

use crate::app::experiment::{ExperimentError, Outputs, Recorder};
use crate::app::plot::{plot_motion, plot_top_view, EventKind, MotionAxis, PlotEvent};
use crate::app::push::{direction, run_push, PushError, PushEvent, PushReport, PushSettings, PushTick};
use crate::app::scenario::TickView;
use crate::plant::RunEnd;
use crate::robot::Robot;
use crate::sim::render::Marker;

/// How long after a push its arrow stays in the video, s (a 0.1 s push is
/// three frames at 30 fps).
pub const ARROW_HOLD: f64 = 0.3;

/// What a push run with outputs produced.
#[derive(Debug)]
pub struct PushExperiment {
    pub report: PushReport,
    pub files: Vec<PathBuf>,
    pub frames: u64,
    pub render_time_per_frame: Option<Duration>,
    pub wall_time: Duration,
    pub median_tick: Duration,
}

/// Why a push run with outputs failed.
#[derive(Debug, thiserror::Error)]
pub enum PushExperimentError {
    #[error(transparent)]
    Push(#[from] PushError),
    #[error(transparent)]
    Outputs(#[from] ExperimentError),
}

/// The arrow of a push of `force` (N) on a point (world, m): a shaft ending
/// at the point, 1 mm per newton (0.2 to 0.8 m), and a head.
fn arrow(point: Vector3<f64>, force: Vector3<f64>, out: &mut Vec<Marker>) {
    let magnitude = force.norm();
    if magnitude < 1e-9 {
        return;
    }
    let along = force / magnitude;
    let length = (magnitude * 1e-3).clamp(0.2, 0.8);
    // The tip stops short of the body's centre of mass, at its surface or so.
    let tip = point - along * 0.15;
    let tail = tip - along * length;
    let rgba = [1.0, 0.35, 0.0, 1.0];
    out.push(Marker::Segment { from: tail.into(), to: tip.into(), width: 0.02, rgba });
    let side = Vector3::new(-along.y, along.x, 0.0) * 0.07;
    for s in [side, -side] {
        out.push(Marker::Segment { from: (tip - along * 0.12 + s).into(), to: tip.into(), width: 0.015, rgba });
    }
}

/// Runs the pushes and writes the outputs. `progress` hears the simulated
/// time every 10 ms.
pub fn run_push_experiment(
    robot: &Arc<Robot>,
    settings: &PushSettings,
    outputs: &Outputs,
    mut progress: impl FnMut(f64),
) -> Result<PushExperiment, PushExperimentError> {
    let wall = Instant::now();
    settings.validate(robot)?;
    let mode = settings.mode.name();
    let name = format!("push_{mode}");
    // The camera looks across the first push, so that its arrow and the
    // step are seen from the side.
    let first = settings.pushes.iter().min_by(|a, b| a.start.total_cmp(&b.start));
    let azimuth = first.map_or(outputs.camera_azimuth_deg, |p| p.direction_deg + 90.0);
    let outputs = &Outputs { camera_azimuth_deg: azimuth, ..outputs.clone() };
    let mut recorder = Recorder::start(outputs, &name, mode)?;
    let hand = robot.hands.first().map(|h| h.site);
    let mut hand_start: Option<Vector3<f64>> = None;
    let (mut last_force, mut last_point, mut last_push_time) = (Vector3::zeros(), Vector3::zeros(), f64::NEG_INFINITY);
    let mut markers = Vec::new();
    let mut tick = 0u64;
    let report = run_push(robot, settings, |t: &PushTick| {
        let hand_position = hand.map_or(Vector3::zeros(), |site| Vector3::from(t.simulation.data().site_position(site)));
        let start = *hand_start.get_or_insert(hand_position);
        if t.force != Vector3::zeros() {
            (last_force, last_point, last_push_time) = (t.force, t.point, t.time);
        }
        markers.clear();
        if t.time - last_push_time <= ARROW_HOLD {
            arrow(last_point, last_force, &mut markers);
        }
        let view = TickView { time: t.time, simulation: t.simulation, controller: t.controller, ball: start, hand_position, push_force: t.force, markers: &markers };
        recorder.record(&view);
        if tick.is_multiple_of(10) {
            progress(t.time);
        }
        tick += 1;
    })?;
    let mut recording = recorder.finish(outputs, &name)?;
    if outputs.plots && !recording.rows.is_empty() {
        let angle = first.map_or(0.0, |p| p.direction_deg);
        let axis = MotionAxis { direction: direction(angle), description: format!("position along the push, {angle}° (m)"), edge: "edge".into() };
        let (png, svg) = (outputs.folder.join(format!("motion_{mode}.png")), outputs.folder.join(format!("motion_{mode}.svg")));
        let title = format!("push, mode {mode}: motion along the push");
        plot_motion(&recording.rows, &plot_events(&report), &axis, None, &title, &png, &svg).map_err(ExperimentError::from)?;
        recording.files.extend([png, svg]);
        let (png, svg) = (outputs.folder.join(format!("top_{mode}.png")), outputs.folder.join(format!("top_{mode}.svg")));
        let nowhere = Vector3::new(f64::NAN, f64::NAN, f64::NAN);
        plot_top_view(&recording.rows, nowhere, &format!("push, mode {mode}: top view"), &png, &svg).map_err(ExperimentError::from)?;
        recording.files.extend([png, svg]);
    }
    Ok(PushExperiment {
        report,
        files: recording.files,
        frames: recording.frames,
        render_time_per_frame: recording.render_time_per_frame,
        wall_time: wall.elapsed(),
        median_tick: recording.median_tick,
    })
}

/// The timeline as events of the time plot.
fn plot_events(report: &PushReport) -> Vec<PlotEvent> {
    let mut steps = 0;
    report
        .events
        .iter()
        .filter_map(|event| {
            let (label, kind) = match *event {
                PushEvent::PushStarted { index, .. } => (format!("push {}", index + 1), EventKind::Push),
                PushEvent::CapturePointLeftSupport { .. } => ("CP leaves support".into(), EventKind::CapturePointLeft),
                PushEvent::LiftOff { .. } => {
                    steps += 1;
                    (format!("lift-off {steps}"), EventKind::LiftOff)
                }
                PushEvent::Touchdown { .. } => (format!("touchdown {steps}"), EventKind::Touchdown),
                PushEvent::AtRest { .. } => ("at rest".into(), EventKind::AtRest),
                PushEvent::Recentered { .. } => ("recentred".into(), EventKind::Goal),
                PushEvent::RecenterStarted { .. } | PushEvent::LiftTimedOut { .. } => return None,
                PushEvent::Fell { .. } => ("fall".into(), EventKind::Fall),
            };
            Some(PlotEvent { label, time: event.time(), kind })
        })
        .collect()
}

/// The one-screen summary of a push run.
pub fn push_summary(robot: &Robot, settings: &PushSettings, experiment: &PushExperiment) -> String {
    let r = &experiment.report;
    let mut s = String::new();
    let _ = writeln!(s, "stepstack push: {} on MuJoCo {}, mode {}", robot.description.name, crate::sim::mujoco_version(), settings.mode.name());
    let body = settings.body.clone().unwrap_or_else(|| robot.description.trunk_body.clone());
    for p in &settings.pushes {
        let _ = writeln!(
            s,
            "push: {:.1} N·s at {}° on {body} ({:.0} N for {:.3} s from {:.3} s)",
            p.impulse,
            p.direction_deg,
            p.impulse / p.duration,
            p.duration,
            p.start
        );
    }
    let _ = writeln!(s, "plant: {}", describe_plant(settings));
    let outcome = match &r.end {
        RunEnd::Completed => format!("stood the whole {:.2} s", r.time),
        end => format!("fell: {end}"),
    };
    let steps = if r.steps == 1 { "1 step".to_string() } else { format!("{} steps", r.steps) };
    let _ = writeln!(s, "outcome: {}; {steps}", if r.stood() { "stood" } else { "fell" });
    let _ = writeln!(s, "  {outcome}");
    let _ = writeln!(s, "timeline:");
    let mut steps = 0;
    for event in &r.events {
        let line = match *event {
            PushEvent::PushStarted { index, .. } => format!("push {} starts", index + 1),
            PushEvent::CapturePointLeftSupport { .. } => "capture point leaves the support polygon".into(),
            PushEvent::LiftOff { sole, .. } => {
                steps += 1;
                format!("step {steps} lift-off ({} sole)", robot.soles[sole].name)
            }
            PushEvent::Touchdown { .. } => format!("step {steps} touchdown"),
            PushEvent::LiftTimedOut { height, .. } => format!("step {steps} lift timed out at {:.1} cm, sent down", height * 1e2),
            PushEvent::AtRest { .. } => "at rest".into(),
            PushEvent::RecenterStarted { sole, .. } => format!("back to the nominal stance: {} sole to step", robot.soles[sole].name),
            PushEvent::Recentered { .. } => "back in the nominal stance".into(),
            PushEvent::Fell { .. } => "fall".into(),
        };
        let _ = writeln!(s, "  {line:<48} {:.3} s", event.time());
    }
    let _ = writeln!(
        s,
        "worst CP excursion outside its polygon {:.1} mm; fallback ticks {}; final CoM speed {:.1} mm/s",
        r.worst_capture_point_excursion * 1e3,
        r.fallback_ticks,
        r.final_com_speed * 1e3
    );
    let _ = writeln!(
        s,
        "controller: median tick {:.0} µs; wall time {:.1} s{}",
        experiment.median_tick.as_secs_f64() * 1e6,
        experiment.wall_time.as_secs_f64(),
        experiment.render_time_per_frame.map(|t| format!(", {} frames at {:.0} ms each", experiment.frames, t.as_secs_f64() * 1e3)).unwrap_or_default()
    );
    if !experiment.files.is_empty() {
        let _ = writeln!(s, "files:");
        for f in &experiment.files {
            let _ = writeln!(s, "  {}", f.display());
        }
    }
    s
}

/// The plant in words: the exact model, or what differs.
pub fn describe_plant(settings: &PushSettings) -> String {
    let plant = &settings.plant;
    if plant.is_exact() {
        return "the controller's own model, exact measurements".into();
    }
    let mut parts = Vec::new();
    if let Some(mjcf) = &plant.mjcf {
        parts.push(format!("model {}", mjcf.display()));
    }
    if !plant.noise.is_zero() {
        let n = plant.noise;
        parts.push(format!("noise σ {} rad, {} rad/s, {} N (seed {})", n.joint_position, n.joint_velocity, n.force, plant.seed));
    }
    if plant.delay_ticks > 0 {
        let ticks = if plant.delay_ticks == 1 { "1 tick".to_string() } else { format!("{} ticks", plant.delay_ticks) };
        parts.push(format!("measurements {ticks} late"));
    }
    parts.join("; ")
}
