//! The motion along one horizontal axis over time: the paper's Fig. 5/6 for
//! a reach (along x), or along a push's direction.

use std::path::Path;

use nalgebra::Vector2;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::*;
use crate::app::log::LogRow;
use crate::app::scenario::Timeline;

struct Curve {
    label: String,
    sample: Sample,
    runs: Vec<Vec<(f64, f64)>>,
}

/// What an event line on the time plot marks; its colour follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    CapturePointLeft,
    LiftOff,
    Touchdown,
    Goal,
    Push,
    AtRest,
    Fall,
}

impl EventKind {
    fn color(self) -> RGBColor {
        match self {
            EventKind::CapturePointLeft => RGBColor(214, 39, 40),
            EventKind::LiftOff => RGBColor(255, 127, 14),
            EventKind::Touchdown => RGBColor(140, 86, 75),
            EventKind::Goal => RGBColor(23, 170, 180),
            EventKind::Push => RGBColor(148, 40, 190),
            EventKind::AtRest => RGBColor(44, 160, 44),
            EventKind::Fall => RGBColor(60, 60, 60),
        }
    }
}

/// A labelled vertical line on the time plot.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotEvent {
    pub label: String,
    /// s.
    pub time: f64,
    pub kind: EventKind,
}

/// The horizontal axis a time plot follows.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionAxis {
    /// Unit vector, world (x, y).
    pub direction: Vector2<f64>,
    /// Axis description, e.g. "forward position x (m)".
    pub description: String,
    /// Word for the far edge along the axis in the legend, e.g. "front".
    pub edge: String,
}

impl MotionAxis {
    /// World x, forward.
    pub fn forward() -> MotionAxis {
        MotionAxis { direction: Vector2::x(), description: "forward position x (m)".into(), edge: "front".into() }
    }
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

/// The events of a reach's timeline.
fn timeline_events(timeline: &Timeline) -> Vec<PlotEvent> {
    let mut events = Vec::new();
    let mut push = |label: String, time: f64, kind: EventKind| events.push(PlotEvent { label, time, kind });
    if let Some(t) = timeline.capture_point_left_support {
        push("CP leaves support".into(), t, EventKind::CapturePointLeft);
    }
    let numbered = |name: &str, k: usize, n: usize| if n > 1 { format!("{name} {}", k + 1) } else { name.to_string() };
    for (k, &t) in timeline.lift_offs.iter().enumerate() {
        push(numbered("lift-off", k, timeline.lift_offs.len()), t, EventKind::LiftOff);
    }
    for (k, &t) in timeline.touchdowns.iter().enumerate() {
        push(numbered("touchdown", k, timeline.touchdowns.len()), t, EventKind::Touchdown);
    }
    if let Some(t) = timeline.hand_within_2cm {
        push("hand within 2 cm".into(), t, EventKind::Goal);
    }
    if let Some(fall) = &timeline.fall {
        push("fall".into(), fall.time, EventKind::Fall);
    }
    events
}

impl ForwardData {
    fn new(rows: &[LogRow], plot_events: &[PlotEvent], axis: &MotionAxis, stepping_sole: Option<usize>) -> Result<ForwardData, PlotError> {
        let last = rows.last().ok_or(PlotError::Empty)?;
        let d = axis.direction;
        // The far edge along the axis of a sole, from its corners.
        let sole_edge = |r: &LogRow, s: usize| r.sole_corners[s].iter().map(|c| d.dot(c)).fold(f64::NEG_INFINITY, f64::max);
        let (sole, sole_note) = match stepping_sole {
            Some(s) if s >= 2 => return Err(PlotError::InvalidSole(s)),
            Some(s) => (s, "stepping"),
            None => {
                let s = if sole_edge(last, 1) > sole_edge(last, 0) { 1 } else { 0 };
                (s, "ahead at end")
            }
        };
        let support_edge = |r: &LogRow| (0..2).filter(|&s| r.in_contact[s]).map(|s| sole_edge(r, s)).fold(f64::NEG_INFINITY, f64::max);
        let box_edge = |(lo, hi): (Vector2<f64>, Vector2<f64>)| {
            [lo, hi, Vector2::new(lo.x, hi.y), Vector2::new(hi.x, lo.y)].iter().map(|c| d.dot(c)).fold(f64::NEG_INFINITY, f64::max)
        };
        let series = |f: &dyn Fn(&LogRow) -> f64| finite_runs(rows.iter().map(|r| (r.time, f(r))));
        let edge = &axis.edge;
        let extended_label = if d == Vector2::x() { format!("extended polygon {edge}") } else { format!("extended box {edge}") };
        let coordinate = if d == Vector2::x() { "x".to_string() } else { "along the axis".to_string() };
        let curves = vec![
            Curve { label: format!("support polygon {edge}"), sample: Sample::Line { color: SUPPORT_COLOR, width: 6 }, runs: series(&support_edge) },
            Curve { label: extended_label, sample: Sample::Dashed { color: EXTENDED_COLOR, width: 2 }, runs: series(&|r| box_edge(r.extended_bounds)) },
            Curve { label: format!("{edge} of sole {sole} ({sole_note})"), sample: Sample::Line { color: FOOT_COLOR, width: 2 }, runs: series(&|r| sole_edge(r, sole)) },
            Curve { label: format!("CoM {coordinate}"), sample: Sample::Line { color: COM_COLOR, width: 2 }, runs: series(&|r| d.dot(&r.com.xy())) },
            Curve { label: format!("capture point {coordinate}"), sample: Sample::Line { color: CP_COLOR, width: 2 }, runs: series(&|r| d.dot(&r.capture_point)) },
        ];
        let t_range = finite_range(rows.iter().map(|r| r.time)).ok_or(PlotError::NoFiniteData)?;
        let x_range = finite_range(curves.iter().flat_map(|c| c.runs.iter().flatten().map(|p| p.1))).ok_or(PlotError::NoFiniteData)?;

        let mut events: Vec<Event> =
            plot_events.iter().filter(|e| e.time.is_finite()).map(|e| Event { label: e.label.clone(), time: e.time, color: e.kind.color() }).collect();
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
pub(super) fn event_rows(xs_px: &[i32], widths: &[i32]) -> (Vec<usize>, usize) {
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

fn draw_forward<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, data: &ForwardData, y_description: &str, title: &str, path: &Path) -> Result<(), PlotError> {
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
            .y_desc(y_description)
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
    plot_motion(rows, &timeline_events(timeline), &MotionAxis::forward(), stepping_sole, title, png, svg)
}

/// The same plot along any horizontal `axis`, with any `events`: the CoM,
/// the CP and the far edges (along the axis) of a sole, the support polygon
/// and the extended polygon's bounding box.
pub fn plot_motion(
    rows: &[LogRow],
    events: &[PlotEvent],
    axis: &MotionAxis,
    stepping_sole: Option<usize>,
    title: &str,
    png: &Path,
    svg: &Path,
) -> Result<(), PlotError> {
    let data = ForwardData::new(rows, events, axis, stepping_sole)?;
    ensure_font()?;
    {
        let root = BitMapBackend::new(png, FORWARD_SIZE).into_drawing_area();
        draw_forward(&root, &data, &axis.description, title, png)?;
        tri!(png, root.present());
    }
    let root = SVGBackend::new(svg, FORWARD_SIZE).into_drawing_area();
    draw_forward(&root, &data, &axis.description, title, svg)?;
    tri!(svg, root.present());
    Ok(())
}
