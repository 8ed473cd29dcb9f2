//! Plots of a run: the forward (x) time evolution of the paper's Fig. 5/6,
//! and a top view of the feet, the polygons and the CoM/CP paths.
//!
//! Each plot is written twice, as PNG and as SVG. Text is drawn with a TTF
//! read at run time (no system font lookup): DejaVu Sans from the Debian
//! package `fonts-dejavu-core`, or the file named by `STEPSTACK_PLOT_FONT`.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use nalgebra::{Vector2, Vector3};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;

use crate::app::log::LogRow;
use crate::app::scenario::Timeline;

/// The TTF used for every label when `STEPSTACK_PLOT_FONT` is unset.
pub const DEFAULT_FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
/// Environment variable naming another TTF to use.
pub const FONT_ENV: &str = "STEPSTACK_PLOT_FONT";

/// Pixel size of the forward-motion plot.
pub const FORWARD_SIZE: (u32, u32) = (1000, 600);
/// Pixel size of the top view.
pub const TOP_VIEW_SIZE: (u32, u32) = (1000, 600);

const FONT_FAMILY: &str = "sans-serif";
/// Width of the legend panel at the right of each plot, px.
const LEGEND_WIDTH: u32 = 270;
const MARGIN: u32 = 12;
const X_LABEL_AREA: u32 = 48;
const Y_LABEL_AREA: u32 = 70;
const TITLE_SIZE: f64 = 22.0;
const AXIS_DESC_SIZE: f64 = 17.0;
const TICK_SIZE: f64 = 14.0;
const LEGEND_SIZE: f64 = 14.0;
const EVENT_LABEL_SIZE: f64 = 13.0;
const EVENT_ROW_HEIGHT: u32 = 17;
const MAX_EVENT_ROWS: usize = 4;

/// Why a plot could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("no log rows to plot")]
    Empty,
    #[error("the log holds no finite value to plot")]
    NoFiniteData,
    #[error("stepping sole {0} does not exist (soles are 0 and 1)")]
    InvalidSole(usize),
    #[error("plot font {path} could not be read ({message}): install the Debian package fonts-dejavu-core, or name a TTF in STEPSTACK_PLOT_FONT")]
    FontMissing { path: PathBuf, message: String },
    #[error("plot font {path} is not a usable TrueType/OpenType font")]
    FontInvalid { path: PathBuf },
    #[error("drawing {path}: {message}")]
    Draw { path: PathBuf, message: String },
}

fn font_path() -> PathBuf {
    std::env::var_os(FONT_ENV).filter(|v| !v.is_empty()).map(PathBuf::from).unwrap_or_else(|| PathBuf::from(DEFAULT_FONT))
}

fn read_font(path: &Path) -> Result<Vec<u8>, PlotError> {
    std::fs::read(path).map_err(|e| PlotError::FontMissing { path: path.to_path_buf(), message: e.to_string() })
}

/// Registers the plot font with plotters, once per process. A failure is
/// not remembered: a later call retries (after the package is installed).
fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<()> = OnceLock::new();
    static INIT: Mutex<()> = Mutex::new(());
    if REGISTERED.get().is_some() {
        return Ok(());
    }
    let _guard = INIT.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if REGISTERED.get().is_some() {
        return Ok(());
    }
    let path = font_path();
    let bytes = read_font(&path)?;
    // plotters keeps a &'static reference to the font: it lives for the
    // process, and is loaded exactly once (guarded above).
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, bytes).map_err(|_| PlotError::FontInvalid { path })?;
    let _ = REGISTERED.set(());
    Ok(())
}

/// Tick label without a "-0.0".
fn tick(v: &f64) -> String {
    let text = format!("{v:.2}");
    let text = text.trim_end_matches('0').trim_end_matches('.').to_string();
    if text == "-0" { "0".into() } else { text }
}

fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT_FAMILY, size).into_font()).color(&BLACK)
}

fn draw_error(path: &Path) -> impl Fn(&dyn std::fmt::Display) -> PlotError + '_ {
    move |e| PlotError::Draw { path: path.to_path_buf(), message: e.to_string() }
}

/// Converts any plotters drawing error into a [`PlotError::Draw`] for `path`.
macro_rules! tri {
    ($path:expr, $e:expr) => {
        $e.map_err(|e| draw_error($path)(&e))?
    };
}

const COM_COLOR: RGBColor = RGBColor(31, 119, 180);
const CP_COLOR: RGBColor = RGBColor(214, 39, 40);
const FOOT_COLOR: RGBColor = RGBColor(0, 0, 0);
const SUPPORT_COLOR: RGBColor = RGBColor(120, 200, 110);
const EXTENDED_COLOR: RGBColor = RGBColor(148, 103, 189);
const SOLE_COLORS: [RGBColor; 2] = [RGBColor(31, 119, 180), RGBColor(230, 120, 20)];
const BALL_COLOR: RGBColor = RGBColor(200, 30, 160);

/// How a legend sample is drawn.
#[derive(Clone, Copy)]
enum Sample {
    Line { color: RGBColor, width: u32 },
    Dashed { color: RGBColor, width: u32 },
    Filled { color: RGBColor, alpha: f64 },
    Marker { color: RGBColor },
    Heading,
}

struct LegendEntry {
    label: String,
    sample: Sample,
}

/// Draws the legend entries top-down in `area` (the panel right of a chart).
fn draw_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, top: i32, entries: &[LegendEntry], path: &Path) -> Result<(), PlotError> {
    let (w, _) = area.dim_in_pixel();
    let style = font(LEGEND_SIZE).pos(Pos::new(HPos::Left, VPos::Center));
    let line_height = 22;
    let rows = entries.len() as i32;
    let box_h = rows * line_height + 12;
    tri!(path, area.draw(&Rectangle::new([(2, top), (w as i32 - 6, top + box_h)], ShapeStyle::from(&RGBColor(150, 150, 150)).stroke_width(1))));
    for (k, entry) in entries.iter().enumerate() {
        let y = top + 6 + line_height / 2 + k as i32 * line_height;
        let (x0, x1) = (12, 44);
        match entry.sample {
            Sample::Line { color, width } => {
                tri!(path, area.draw(&PathElement::new(vec![(x0, y), (x1, y)], color.stroke_width(width))));
            }
            Sample::Dashed { color, width } => {
                tri!(path, area.draw(&DashedPathElement::new(vec![(x0, y), (x1, y)], 6, 4, color.stroke_width(width))));
            }
            Sample::Filled { color, alpha } => {
                tri!(path, area.draw(&Rectangle::new([(x0, y - 6), (x1, y + 6)], color.mix(alpha).filled())));
                tri!(path, area.draw(&Rectangle::new([(x0, y - 6), (x1, y + 6)], color.stroke_width(1))));
            }
            Sample::Marker { color } => {
                tri!(path, area.draw(&Circle::new(((x0 + x1) / 2, y), 5, color.filled())));
            }
            Sample::Heading => {}
        }
        let x_text = if matches!(entry.sample, Sample::Heading) { x0 } else { x1 + 8 };
        tri!(path, area.draw_text(&entry.label, &style, (x_text, y)));
    }
    Ok(())
}

/// Splits a sequence of points into runs of finite points.
fn finite_runs(points: impl Iterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
    let mut runs = vec![Vec::new()];
    for (x, y) in points {
        if x.is_finite() && y.is_finite() {
            if let Some(last) = runs.last_mut() {
                last.push((x, y));
            }
        } else if runs.last().is_some_and(|r| !r.is_empty()) {
            runs.push(Vec::new());
        }
    }
    runs.retain(|r| !r.is_empty());
    runs
}

/// Min and max of the finite values, or None.
fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.filter(|v| v.is_finite()).fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// Pads a range by `fraction` of its span (at least `min_span` wide).
fn padded(range: (f64, f64), fraction: f64, min_span: f64) -> (f64, f64) {
    let (lo, hi) = range;
    let span = (hi - lo).max(min_span);
    let mid = 0.5 * (lo + hi);
    let half = 0.5 * span * (1.0 + 2.0 * fraction);
    (mid - half, mid + half)
}

struct Curve {
    label: String,
    sample: Sample,
    runs: Vec<Vec<(f64, f64)>>,
}

struct Event {
    label: String,
    time: f64,
    color: RGBColor,
}

struct ForwardData {
    curves: Vec<Curve>,
    events: Vec<Event>,
    t_range: (f64, f64),
    x_range: (f64, f64),
}

impl ForwardData {
    fn new(rows: &[LogRow], timeline: &Timeline, stepping_sole: Option<usize>) -> Result<ForwardData, PlotError> {
        let last = rows.last().ok_or(PlotError::Empty)?;
        let (sole, sole_note) = match stepping_sole {
            Some(s) if s >= 2 => return Err(PlotError::InvalidSole(s)),
            Some(s) => (s, "stepping"),
            None => {
                let s = if last.sole_front[1] > last.sole_front[0] { 1 } else { 0 };
                (s, "ahead at end")
            }
        };
        let series = |f: &dyn Fn(&LogRow) -> f64| finite_runs(rows.iter().map(|r| (r.time, f(r))));
        let curves = vec![
            Curve {
                label: "support polygon front".into(),
                sample: Sample::Line { color: SUPPORT_COLOR, width: 6 },
                runs: series(&|r| r.support_bounds.1.x),
            },
            Curve {
                label: "extended polygon front".into(),
                sample: Sample::Dashed { color: EXTENDED_COLOR, width: 2 },
                runs: series(&|r| r.extended_bounds.1.x),
            },
            Curve {
                label: format!("front of sole {sole} ({sole_note})"),
                sample: Sample::Line { color: FOOT_COLOR, width: 2 },
                runs: series(&|r| r.sole_front[sole]),
            },
            Curve { label: "CoM x".into(), sample: Sample::Line { color: COM_COLOR, width: 2 }, runs: series(&|r| r.com.x) },
            Curve {
                label: "capture point x".into(),
                sample: Sample::Line { color: CP_COLOR, width: 2 },
                runs: series(&|r| r.capture_point.x),
            },
        ];
        let t_range = finite_range(rows.iter().map(|r| r.time)).ok_or(PlotError::NoFiniteData)?;
        let x_range = finite_range(curves.iter().flat_map(|c| c.runs.iter().flatten().map(|p| p.1))).ok_or(PlotError::NoFiniteData)?;

        let mut events = Vec::new();
        let mut push = |label: String, time: f64, color: RGBColor| {
            if time.is_finite() {
                events.push(Event { label, time, color });
            }
        };
        if let Some(t) = timeline.capture_point_left_support {
            push("CP leaves support".into(), t, RGBColor(214, 39, 40));
        }
        let numbered = |name: &str, k: usize, n: usize| if n > 1 { format!("{name} {}", k + 1) } else { name.to_string() };
        for (k, &t) in timeline.lift_offs.iter().enumerate() {
            push(numbered("lift-off", k, timeline.lift_offs.len()), t, RGBColor(255, 127, 14));
        }
        for (k, &t) in timeline.touchdowns.iter().enumerate() {
            push(numbered("touchdown", k, timeline.touchdowns.len()), t, RGBColor(140, 86, 75));
        }
        if let Some(t) = timeline.hand_within_2cm {
            push("hand within 2 cm".into(), t, RGBColor(23, 170, 180));
        }
        if let Some(fall) = &timeline.fall {
            push("fall".into(), fall.time, RGBColor(60, 60, 60));
        }
        events.sort_by(|a, b| a.time.total_cmp(&b.time));
        // Events outside the logged time still widen the time axis a little,
        // so that every marked event is visible.
        let t_lo = events.iter().map(|e| e.time).fold(t_range.0, f64::min);
        let t_hi = events.iter().map(|e| e.time).fold(t_range.1, f64::max);
        let t_range = if t_hi > t_lo { (t_lo, t_hi) } else { (t_lo - 0.5, t_hi + 0.5) };
        Ok(ForwardData { curves, events, t_range, x_range: padded(x_range, 0.05, 0.05) })
    }
}

/// Assigns each event label a row so that labels in a row do not overlap;
/// returns the row of each event and the number of rows.
fn event_rows(xs_px: &[i32], widths: &[i32]) -> (Vec<usize>, usize) {
    let mut row_end: Vec<i32> = Vec::new();
    let mut rows = Vec::with_capacity(xs_px.len());
    for (&x, &w) in xs_px.iter().zip(widths) {
        let left = x - w / 2;
        let row = match row_end.iter().position(|&end| end + 6 < left) {
            Some(r) => r,
            None if row_end.len() < MAX_EVENT_ROWS => {
                row_end.push(i32::MIN);
                row_end.len() - 1
            }
            // Out of rows: the row whose last label ends earliest.
            None => row_end.iter().enumerate().min_by_key(|(_, &e)| e).map(|(r, _)| r).unwrap_or(0),
        };
        row_end[row] = x + w - w / 2;
        rows.push(row);
    }
    let n = row_end.len();
    (rows, n)
}

fn draw_forward<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, data: &ForwardData, title: &str, path: &Path) -> Result<(), PlotError> {
    tri!(path, root.fill(&WHITE));
    let body = tri!(path, root.titled(title, font(TITLE_SIZE)));
    let (w, _) = body.dim_in_pixel();
    let (chart_area, legend_area) = body.split_horizontally(w.saturating_sub(LEGEND_WIDTH));
    let (chart_w, _) = chart_area.dim_in_pixel();

    // Event labels go in a band above the plot; their pixel x follows the
    // chart's linear time axis.
    let label_style = font(EVENT_LABEL_SIZE).pos(Pos::new(HPos::Center, VPos::Top));
    let plot_left = (MARGIN + Y_LABEL_AREA) as f64;
    let plot_right = chart_w.saturating_sub(MARGIN) as f64;
    let (t0, t1) = data.t_range;
    let to_px = |t: f64| (plot_left + (t - t0) / (t1 - t0) * (plot_right - plot_left)).round() as i32;
    let xs: Vec<i32> = data.events.iter().map(|e| to_px(e.time)).collect();
    let mut widths = Vec::with_capacity(data.events.len());
    for e in &data.events {
        widths.push(tri!(path, chart_area.estimate_text_size(&e.label, &label_style)).0 as i32);
    }
    // A label near an end of the time axis is shifted to stay inside.
    let label_x = |x: i32, w: i32| x.clamp(w / 2 + 3, (chart_w as i32 - w / 2 - 3).max(w / 2 + 3));
    let xs: Vec<i32> = xs.iter().zip(&widths).map(|(&x, &w)| label_x(x, w)).collect();
    let (rows, n_rows) = event_rows(&xs, &widths);
    let band = n_rows as u32 * EVENT_ROW_HEIGHT + 6;

    let mut chart = tri!(
        path,
        ChartBuilder::on(&chart_area)
            .margin(MARGIN)
            .margin_top(MARGIN + band)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(t0..t1, data.x_range.0..data.x_range.1)
    );
    tri!(
        path,
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("forward position x (m)")
            .axis_desc_style(font(AXIS_DESC_SIZE))
            .label_style(font(TICK_SIZE))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(205, 205, 205))
            .x_labels(12)
            .y_labels(10)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .max_light_lines(4)
            .draw()
    );

    let (x_lo, x_hi) = data.x_range;
    for e in &data.events {
        tri!(
            path,
            chart.draw_series(std::iter::once(DashedPathElement::new(
                vec![(e.time, x_lo), (e.time, x_hi)],
                7,
                5,
                e.color.stroke_width(2)
            )))
        );
    }
    for curve in &data.curves {
        for run in &curve.runs {
            match curve.sample {
                Sample::Dashed { color, width } => {
                    tri!(path, chart.draw_series(DashedLineSeries::new(run.iter().copied(), 8, 5, color.stroke_width(width))))
                }
                Sample::Line { color, width } => {
                    tri!(path, chart.draw_series(LineSeries::new(run.iter().copied(), color.stroke_width(width))))
                }
                _ => tri!(path, chart.draw_series(LineSeries::new(run.iter().copied(), BLACK.stroke_width(1)))),
            };
        }
    }

    // Event labels in the band, each with a tick down to the plot's top
    // edge; the ticks first, then the labels on white boxes, so that a tick
    // passing a label of another row does not strike it through.
    let top_px = chart.backend_coord(&(t0, x_hi)).1;
    let origin = chart_area.get_base_pixel();
    let mut placed = Vec::with_capacity(data.events.len());
    for ((e, &row), &w) in data.events.iter().zip(&rows).zip(&widths) {
        let (x, _) = chart.backend_coord(&(e.time, x_hi));
        let (x, top) = (x - origin.0, top_px - origin.1);
        let y = top - band as i32 + row as i32 * EVENT_ROW_HEIGHT as i32 + 2;
        let lx = label_x(x, w);
        tri!(path, chart_area.draw(&PathElement::new(vec![(lx, y + EVENT_ROW_HEIGHT as i32 - 4), (x, top)], e.color.stroke_width(1))));
        placed.push((lx, y, w));
    }
    for (e, &(x, y, w)) in data.events.iter().zip(&placed) {
        let half = w / 2 + 2;
        tri!(path, chart_area.draw(&Rectangle::new([(x - half, y - 2), (x + half, y + EVENT_ROW_HEIGHT as i32 - 2)], WHITE.filled())));
        tri!(path, chart_area.draw_text(&e.label, &label_style.color(&e.color), (x, y)));
    }

    let mut entries: Vec<LegendEntry> = data.curves.iter().rev().map(|c| LegendEntry { label: c.label.clone(), sample: c.sample }).collect();
    if !data.events.is_empty() {
        entries.push(LegendEntry { label: "events (s):".into(), sample: Sample::Heading });
        for e in &data.events {
            entries.push(LegendEntry { label: format!("{} {:.2}", e.label, e.time), sample: Sample::Dashed { color: e.color, width: 2 } });
        }
    }
    draw_legend(&legend_area, (MARGIN + band) as i32, &entries, path)
}

/// Draws the paper's Fig. 5/6: the forward (x) evolution of the CoM, the CP,
/// the front edge of the stepping foot and of the support and extended
/// polygons, with the step events as labelled vertical lines. Writes a PNG
/// of [`FORWARD_SIZE`] and an SVG.
///
/// `stepping_sole`: the sole whose front edge is drawn; None: the sole whose
/// front edge is further ahead at the end.
pub fn plot_forward_motion(
    rows: &[LogRow],
    timeline: &Timeline,
    stepping_sole: Option<usize>,
    title: &str,
    png: &Path,
    svg: &Path,
) -> Result<(), PlotError> {
    let data = ForwardData::new(rows, timeline, stepping_sole)?;
    ensure_font()?;
    {
        let root = BitMapBackend::new(png, FORWARD_SIZE).into_drawing_area();
        draw_forward(&root, &data, title, png)?;
        tri!(png, root.present());
    }
    let root = SVGBackend::new(svg, FORWARD_SIZE).into_drawing_area();
    draw_forward(&root, &data, title, svg)?;
    tri!(svg, root.present());
    Ok(())
}

/// Convex hull (counter-clockwise, no repeated first point) of `points`.
fn convex_hull(points: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
    let mut pts: Vec<Vector2<f64>> = points.iter().copied().filter(|p| p.x.is_finite() && p.y.is_finite()).collect();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup_by(|a, b| (*a - *b).norm() < 1e-12);
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>| (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
    let mut hull: Vec<Vector2<f64>> = Vec::with_capacity(2 * pts.len());
    // Lower hull left to right.
    for &p in &pts {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    // Upper hull right to left, never popping into the lower hull.
    let lower = hull.len() + 1;
    for &p in pts.iter().rev().skip(1) {
        while hull.len() >= lower && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    hull.pop();
    hull
}

struct TopData {
    /// Per sole: start and end outline (closed).
    soles: [[Vec<(f64, f64)>; 2]; 2],
    /// Support polygon (convex hull of the soles in contact) at start and end.
    support: [Vec<(f64, f64)>; 2],
    extended_start: Option<[(f64, f64); 2]>,
    com: Vec<Vec<(f64, f64)>>,
    cp: Vec<Vec<(f64, f64)>>,
    ball: (f64, f64),
    x_range: (f64, f64),
    y_range: (f64, f64),
}

fn closed(points: &[Vector2<f64>]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = points.iter().filter(|p| p.x.is_finite() && p.y.is_finite()).map(|p| (p.x, p.y)).collect();
    if let Some(&first) = out.first() {
        out.push(first);
    }
    out
}

fn support_hull(row: &LogRow) -> Vec<(f64, f64)> {
    let corners: Vec<Vector2<f64>> = (0..2).filter(|&s| row.in_contact[s]).flat_map(|s| row.sole_corners[s]).collect();
    if corners.is_empty() {
        // No sole in contact: the logged bounding box, if any.
        let (lo, hi) = row.support_bounds;
        if [lo.x, lo.y, hi.x, hi.y].iter().all(|v| v.is_finite()) && hi.x >= lo.x && hi.y >= lo.y {
            return closed(&[lo, Vector2::new(hi.x, lo.y), hi, Vector2::new(lo.x, hi.y)]);
        }
        return Vec::new();
    }
    closed(&convex_hull(&corners))
}

impl TopData {
    fn new(rows: &[LogRow], ball: Vector3<f64>) -> Result<TopData, PlotError> {
        let (first, last) = match (rows.first(), rows.last()) {
            (Some(f), Some(l)) => (f, l),
            _ => return Err(PlotError::Empty),
        };
        let soles = [0, 1].map(|s| [closed(&first.sole_corners[s]), closed(&last.sole_corners[s])]);
        let support = [support_hull(first), support_hull(last)];
        let (lo, hi) = first.extended_bounds;
        let extended_start =
            ([lo.x, lo.y, hi.x, hi.y].iter().all(|v| v.is_finite()) && hi.x >= lo.x && hi.y >= lo.y).then_some([(lo.x, lo.y), (hi.x, hi.y)]);
        let com = finite_runs(rows.iter().map(|r| (r.com.x, r.com.y)));
        let cp = finite_runs(rows.iter().map(|r| (r.capture_point.x, r.capture_point.y)));
        let ball = (ball.x, ball.y);

        let mut points: Vec<(f64, f64)> = Vec::new();
        points.extend(soles.iter().flatten().flatten());
        points.extend(support.iter().flatten());
        if let Some([a, b]) = extended_start {
            points.extend([a, b]);
        }
        points.extend(com.iter().flatten());
        points.extend(cp.iter().flatten());
        if ball.0.is_finite() && ball.1.is_finite() {
            points.push(ball);
        }
        let x_range = finite_range(points.iter().map(|p| p.0)).ok_or(PlotError::NoFiniteData)?;
        let y_range = finite_range(points.iter().map(|p| p.1)).ok_or(PlotError::NoFiniteData)?;
        Ok(TopData {
            soles,
            support,
            extended_start,
            com,
            cp,
            ball,
            x_range: padded(x_range, 0.06, 0.1),
            y_range: padded(y_range, 0.08, 0.1),
        })
    }
}

/// Widens one of the ranges so that a metre is as many pixels along x as
/// along y in a plotting area of `w`×`h` px.
fn equal_aspect(x: (f64, f64), y: (f64, f64), w: u32, h: u32) -> ((f64, f64), (f64, f64)) {
    let (w, h) = (w.max(1) as f64, h.max(1) as f64);
    let (sx, sy) = ((x.1 - x.0) / w, (y.1 - y.0) / h);
    let scale = sx.max(sy);
    let grow = |r: (f64, f64), px: f64| {
        let mid = 0.5 * (r.0 + r.1);
        (mid - 0.5 * scale * px, mid + 0.5 * scale * px)
    };
    (grow(x, w), grow(y, h))
}

fn draw_top<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, data: &TopData, title: &str, path: &Path) -> Result<(), PlotError> {
    tri!(path, root.fill(&WHITE));
    let body = tri!(path, root.titled(title, font(TITLE_SIZE)));
    let (w, _) = body.dim_in_pixel();
    let (chart_area, legend_area) = body.split_horizontally(w.saturating_sub(LEGEND_WIDTH));
    let (cw, ch) = chart_area.dim_in_pixel();
    let plot_w = cw.saturating_sub(2 * MARGIN + Y_LABEL_AREA);
    let plot_h = ch.saturating_sub(2 * MARGIN + X_LABEL_AREA);
    let (xr, yr) = equal_aspect(data.x_range, data.y_range, plot_w, plot_h);

    let mut chart = tri!(
        path,
        ChartBuilder::on(&chart_area)
            .margin(MARGIN)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
    );
    tri!(
        path,
        chart
            .configure_mesh()
            .x_desc("x, forward (m)")
            .y_desc("y, left (m)")
            .axis_desc_style(font(AXIS_DESC_SIZE))
            .label_style(font(TICK_SIZE))
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(210, 210, 210))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .max_light_lines(4)
            .draw()
    );

    let mut entries = Vec::new();
    // Polygons first (filled, underneath), then outlines, then paths.
    if let Some([a, b]) = data.extended_start {
        tri!(
            path,
            chart.draw_series(std::iter::once(DashedPathElement::new(
                vec![a, (b.0, a.1), b, (a.0, b.1), a],
                8,
                5,
                EXTENDED_COLOR.stroke_width(2)
            )))
        );
        entries.push(LegendEntry { label: "extended polygon box (start)".into(), sample: Sample::Dashed { color: EXTENDED_COLOR, width: 2 } });
    }
    let support_styles = [(SUPPORT_COLOR, 0.35, "support polygon (start)"), (RGBColor(250, 200, 60), 0.35, "support polygon (end)")];
    for (hull, (color, alpha, label)) in data.support.iter().zip(support_styles) {
        if hull.len() >= 3 {
            tri!(path, chart.draw_series(std::iter::once(Polygon::new(hull.clone(), color.mix(alpha).filled()))));
            tri!(path, chart.draw_series(std::iter::once(PathElement::new(hull.clone(), color.stroke_width(1)))));
            entries.push(LegendEntry { label: label.into(), sample: Sample::Filled { color, alpha } });
        }
    }
    for (s, outlines) in data.soles.iter().enumerate() {
        let color = SOLE_COLORS[s];
        if outlines[0].len() >= 2 {
            tri!(path, chart.draw_series(std::iter::once(PathElement::new(outlines[0].clone(), color.stroke_width(2)))));
            entries.push(LegendEntry { label: format!("sole {s} at start"), sample: Sample::Line { color, width: 2 } });
        }
        if outlines[1].len() >= 2 {
            tri!(path, chart.draw_series(std::iter::once(DashedPathElement::new(outlines[1].clone(), 6, 4, color.stroke_width(2)))));
            entries.push(LegendEntry { label: format!("sole {s} at end"), sample: Sample::Dashed { color, width: 2 } });
        }
    }
    for (runs, color, label) in [(&data.com, COM_COLOR, "CoM path"), (&data.cp, CP_COLOR, "capture point path")] {
        for run in runs.iter() {
            tri!(path, chart.draw_series(LineSeries::new(run.iter().copied(), color.stroke_width(2))));
        }
        if let (Some(start), Some(end)) = (runs.first().and_then(|r| r.first()), runs.last().and_then(|r| r.last())) {
            tri!(path, chart.draw_series(std::iter::once(Circle::new(*start, 4, color.filled()))));
            tri!(path, chart.draw_series(std::iter::once(Cross::new(*end, 6, color.stroke_width(2)))));
            entries.push(LegendEntry { label: label.into(), sample: Sample::Line { color, width: 2 } });
        }
    }
    if data.ball.0.is_finite() && data.ball.1.is_finite() {
        tri!(path, chart.draw_series(std::iter::once(Circle::new(data.ball, 7, BALL_COLOR.filled()))));
        tri!(path, chart.draw_series(std::iter::once(Circle::new(data.ball, 11, BALL_COLOR.stroke_width(2)))));
        entries.push(LegendEntry { label: "ball (ground projection)".into(), sample: Sample::Marker { color: BALL_COLOR } });
    }
    entries.push(LegendEntry { label: "paths: dot = start, x = end".into(), sample: Sample::Heading });
    draw_legend(&legend_area, MARGIN as i32, &entries, path)
}

/// Draws a top view (x forward, y left, equal scale): both soles' outlines
/// at the start (solid) and the end (dashed), the support polygon (convex
/// hull of the soles in contact) at start and end, the extended polygon's
/// bounding box at the start, the CoM and CP paths and the ball's ground
/// projection. Writes a PNG of [`TOP_VIEW_SIZE`] and an SVG.
pub fn plot_top_view(rows: &[LogRow], ball: Vector3<f64>, title: &str, png: &Path, svg: &Path) -> Result<(), PlotError> {
    let data = TopData::new(rows, ball)?;
    ensure_font()?;
    {
        let root = BitMapBackend::new(png, TOP_VIEW_SIZE).into_drawing_area();
        draw_top(&root, &data, title, png)?;
        tri!(png, root.present());
    }
    let root = SVGBackend::new(svg, TOP_VIEW_SIZE).into_drawing_area();
    draw_top(&root, &data, title, svg)?;
    tri!(svg, root.present());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_font_names_the_debian_package() {
        let err = read_font(Path::new("/nonexistent/stepstack/font.ttf")).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err.contains("install the Debian package fonts-dejavu-core"), "{err}");
    }

    #[test]
    fn hull_of_two_feet() {
        let pts = [(0.0, 0.0), (0.2, 0.0), (0.2, 0.1), (0.0, 0.1), (0.3, 0.2), (0.5, 0.2), (0.5, 0.3), (0.3, 0.3), (0.1, 0.05)]
            .map(|(x, y)| Vector2::new(x, y));
        let hull = convex_hull(&pts);
        assert_eq!(hull.len(), 6, "{hull:?}");
    }

    #[test]
    fn event_labels_do_not_share_a_row_when_close() {
        let (rows, n) = event_rows(&[100, 110, 400], &[80, 80, 80]);
        assert_eq!(rows, vec![0, 1, 0]);
        assert_eq!(n, 2);
    }
}
