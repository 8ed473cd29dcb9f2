//! The top view of a run: feet, polygons, CoM and CP paths.

use std::path::Path;

use nalgebra::{Vector2, Vector3};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::*;
use crate::app::log::LogRow;

/// Convex hull (counter-clockwise, no repeated first point) of `points`.
pub(super) fn convex_hull(points: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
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

