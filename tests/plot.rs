//! The plots of a run, drawn from synthetic log rows: a CoM moving forward,
//! the CP ahead of it, and a step of the right sole (sole 0) from 0.3 s to
//! 1.1 s, as in the paper's Fig. 6.
//!
//! Set `STEPSTACK_PLOT_DIR` to keep the drawn files in that directory.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use nalgebra::{Vector2, Vector3};
use stepstack::controller::TickOutcome;
use stepstack::app::log::LogRow;
use stepstack::app::plot::{plot_forward_motion, plot_top_view, PlotError, FORWARD_SIZE, TOP_VIEW_SIZE};
use stepstack::plant::{Fall, FallCause};
use stepstack::app::scenario::Timeline;
use stepstack::stepping::StepPhase;

const RIGHT: usize = 0;
const LEFT: usize = 1;
const LIFT_OFF: f64 = 0.3;
const APEX: f64 = 0.7;
const TOUCHDOWN: f64 = 1.1;
/// How far the right sole steps forward, m.
const STEP_LENGTH: f64 = 0.35;
/// A rendered plot has anti-aliased text and lines in several colours: far
/// more than this many distinct pixel colours.
const MIN_DISTINCT_COLOURS: usize = 50;

/// Sole corners of an HRP-2-like sole (x −0.100..0.130, y ±0.065 around
/// its centre line) with its origin at (x, y).
fn corners(x: f64, y: f64) -> [Vector2<f64>; 4] {
    [Vector2::new(x - 0.100, y - 0.065), Vector2::new(x + 0.130, y - 0.065), Vector2::new(x + 0.130, y + 0.065), Vector2::new(x - 0.100, y + 0.065)]
}

fn bounds(points: impl Iterator<Item = Vector2<f64>>) -> (Vector2<f64>, Vector2<f64>) {
    points.fold((Vector2::repeat(f64::INFINITY), Vector2::repeat(f64::NEG_INFINITY)), |(lo, hi), p| (lo.inf(&p), hi.sup(&p)))
}

fn smoothstep(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// 2.5 s at 200 Hz: the CoM moves 0.25 m forward, the CP (LIP, ω = 3.5/s)
/// runs ahead of it; with `step`, the right sole steps 0.35 m from 0.3 s to
/// 1.1 s.
fn synthetic_rows(ball: Vector3<f64>, step: bool) -> Vec<LogRow> {
    let omega = 3.5;
    let dt = 0.005;
    let hand_start = Vector3::new(0.25, -0.3, 0.9);
    (0..=500)
        .map(|k| {
            let t = k as f64 * dt;
            // CoM x: a smooth rise over 0..1.8 s.
            let (s, ds) = (t / 1.8, 1.0 / 1.8);
            let com_x = 0.25 * smoothstep(s);
            let com_vx = if s < 1.0 { 0.25 * 6.0 * s * (1.0 - s) * ds } else { 0.0 };
            let com = Vector3::new(com_x, -0.02 * smoothstep(s), 0.78);
            let com_velocity = Vector3::new(com_vx, 0.0, 0.0);
            let capture_point = com.xy() + com_velocity.xy() / omega;

            let step_length = if step { STEP_LENGTH } else { 0.0 };
            let right_x = step_length * smoothstep((t - LIFT_OFF) / (TOUCHDOWN - LIFT_OFF));
            let right_z = if step && t > LIFT_OFF && t < TOUCHDOWN { 0.05 * (std::f64::consts::PI * (t - LIFT_OFF) / (TOUCHDOWN - LIFT_OFF)).sin() } else { 0.0 };
            let soles = [Vector3::new(right_x, -0.095, right_z), Vector3::new(0.0, 0.095, 0.0)];
            let sole_corners = [corners(soles[RIGHT].x, soles[RIGHT].y), corners(soles[LEFT].x, soles[LEFT].y)];
            let sole_front = sole_corners.map(|c| c.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max));
            let swinging = step && (LIFT_OFF..TOUCHDOWN).contains(&t);
            let in_contact = [!swinging, true];
            let phase = if !swinging {
                StepPhase::DoubleSupport
            } else if t < APEX {
                StepPhase::Lifting { swing: RIGHT, since: LIFT_OFF }
            } else {
                StepPhase::Landing { swing: RIGHT, since: APEX }
            };
            let support_bounds = bounds((0..2).filter(|&s| in_contact[s]).flat_map(|s| sole_corners[s]));
            // The extended polygon: the reachable area of the feet, around the stance.
            let extended_bounds = (Vector2::new(-0.15, -0.30), Vector2::new(0.55, 0.25));
            let hand = hand_start + (ball - hand_start) * smoothstep(t / 1.6);
            LogRow {
                time: t,
                com,
                com_velocity,
                capture_point,
                support_bounds,
                extended_bounds,
                soles,
                sole_front,
                sole_corners,
                in_contact,
                phase,
                hand_error: (hand - ball).norm(),
                hand,
                outcome: TickOutcome::Solved,
                level_status: vec![],
                push_force: Vector2::zeros(),
                tick_time: 0.8e-3,
                solve_time: 0.6e-3,
            }
        })
        .collect()
}

fn timeline() -> Timeline {
    Timeline {
        capture_point_left_support: Some(0.28),
        lift_offs: vec![LIFT_OFF],
        touchdowns: vec![TOUCHDOWN],
        hand_within_2cm: Some(1.52),
        fall: None,
    }
}

/// A fresh directory for one test's files; removed on drop unless
/// `STEPSTACK_PLOT_DIR` asks to keep them.
struct OutDir {
    path: PathBuf,
    keep: bool,
}

impl OutDir {
    fn new(name: &str) -> OutDir {
        let (path, keep) = match std::env::var_os("STEPSTACK_PLOT_DIR") {
            Some(dir) if !dir.is_empty() => (PathBuf::from(dir).join(name), true),
            _ => {
                let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
                (std::env::temp_dir().join(format!("stepstack-plot-{}-{nanos}-{name}", std::process::id())), false)
            }
        };
        std::fs::create_dir_all(&path).expect("create the output directory");
        OutDir { path, keep }
    }

    fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if !self.keep {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

/// Decodes the PNG, checks its size and that it is not one flat colour;
/// returns the number of distinct colours.
fn check_png(path: &Path, size: (u32, u32)) -> usize {
    let file = std::fs::File::open(path).expect("the PNG exists");
    let decoder = png::Decoder::new(std::io::BufReader::new(file));
    let mut reader = decoder.read_info().expect("a PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a PNG frame");
    assert_eq!((info.width, info.height), size, "{}", path.display());
    let channels = info.color_type.samples();
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let pixels = &buf[..info.buffer_size()];
    let colours: HashSet<&[u8]> = pixels.chunks_exact(channels).collect();
    assert!(
        colours.len() > MIN_DISTINCT_COLOURS,
        "{}: only {} distinct colours (want > {MIN_DISTINCT_COLOURS})",
        path.display(),
        colours.len()
    );
    colours.len()
}

fn check_svg(path: &Path, labels: &[&str]) {
    let text = std::fs::read_to_string(path).expect("the SVG exists");
    assert!(text.starts_with("<svg") || text.contains("<svg"), "{} is not an SVG", path.display());
    for label in labels {
        assert!(text.contains(label), "{} lacks the label {label:?}", path.display());
    }
}

fn non_empty(path: &Path) {
    let len = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    assert!(len > 0, "{} is missing or empty", path.display());
}

#[test]
fn forward_motion_plot_with_a_step() {
    let ball = Vector3::new(1.05, -0.25, 1.0);
    let rows = synthetic_rows(ball, true);
    let dir = OutDir::new("forward-step");
    let (png, svg) = (dir.file("forward.png"), dir.file("forward.svg"));
    plot_forward_motion(&rows, &timeline(), Some(RIGHT), "Reaching with a step (cp-step): forward motion", &png, &svg)
        .expect("the forward plot is drawn");
    non_empty(&png);
    non_empty(&svg);
    let colours = check_png(&png, FORWARD_SIZE);
    eprintln!("forward.png: {colours} distinct colours");
    check_svg(
        &svg,
        &[
            "Reaching with a step",
            "time (s)",
            "(m)",
            "CoM x",
            "capture point x",
            "front of sole 0",
            "support polygon front",
            "extended polygon front",
            "CP leaves support",
            "lift-off",
            "touchdown",
            "hand within 2 cm",
        ],
    );
}

#[test]
fn forward_motion_plot_of_a_fall_without_a_step() {
    // The Fig. 5 case: no step, a fall; the front edge drawn is the sole
    // furthest ahead at the end.
    let ball = Vector3::new(1.05, -0.25, 1.0);
    let mut rows = synthetic_rows(ball, false);
    rows.truncate(300);
    let timeline = Timeline {
        capture_point_left_support: Some(0.28),
        lift_offs: vec![],
        touchdowns: vec![],
        hand_within_2cm: None,
        fall: Some(Fall { time: 1.45, cause: FallCause::RootTooLow { height: 0.35 } }),
    };
    let dir = OutDir::new("forward-fall");
    let (png, svg) = (dir.file("forward-fall.png"), dir.file("forward-fall.svg"));
    plot_forward_motion(&rows, &timeline, None, "No CoM/CP control (none): forward motion", &png, &svg).expect("the forward plot is drawn");
    check_png(&png, FORWARD_SIZE);
    check_svg(&svg, &["CoM x", "capture point x", "front of sole", "fall", "CP leaves support"]);
}

#[test]
fn top_view_plot() {
    let ball = Vector3::new(1.05, -0.25, 1.0);
    let rows = synthetic_rows(ball, true);
    let dir = OutDir::new("top");
    let (png, svg) = (dir.file("top.png"), dir.file("top.svg"));
    plot_top_view(&rows, ball, "Reaching with a step (cp-step): top view", &png, &svg).expect("the top view is drawn");
    non_empty(&png);
    non_empty(&svg);
    let colours = check_png(&png, TOP_VIEW_SIZE);
    eprintln!("top.png: {colours} distinct colours");
    check_svg(
        &svg,
        &[
            "top view",
            "x, forward (m)",
            "y, left (m)",
            "sole 0 at start",
            "sole 0 at end",
            "sole 1 at start",
            "sole 1 at end",
            "support polygon (start)",
            "support polygon (end)",
            "extended polygon box (start)",
            "CoM path",
            "capture point path",
            "ball (ground projection)",
        ],
    );
}

#[test]
fn empty_rows_are_an_error() {
    let dir = OutDir::new("empty");
    let (png, svg) = (dir.file("e.png"), dir.file("e.svg"));
    let forward = plot_forward_motion(&[], &timeline(), Some(RIGHT), "empty", &png, &svg);
    assert!(matches!(forward, Err(PlotError::Empty)), "{forward:?}");
    let top = plot_top_view(&[], Vector3::new(1.0, 0.0, 1.0), "empty", &png, &svg);
    assert!(matches!(top, Err(PlotError::Empty)), "{top:?}");
    assert!(!png.exists() && !svg.exists(), "nothing is written for an empty log");
}

#[test]
fn a_sole_that_does_not_exist_is_an_error() {
    let ball = Vector3::new(1.05, -0.25, 1.0);
    let rows = synthetic_rows(ball, true);
    let dir = OutDir::new("bad-sole");
    let result = plot_forward_motion(&rows, &timeline(), Some(2), "bad", &dir.file("b.png"), &dir.file("b.svg"));
    assert!(matches!(result, Err(PlotError::InvalidSole(2))), "{result:?}");
}
