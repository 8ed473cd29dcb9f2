//! The polar plot of a push map: for each mode, the largest impulse survived
//! (radius, N·s) against the push's direction (angle from +x,
//! counter-clockwise, the robot seen from above facing +x).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::*;

/// Pixel size of the polar plot.
pub const POLAR_SIZE: (u32, u32) = (900, 700);

const SERIES_COLORS: [RGBColor; 6] =
    [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44), RGBColor(148, 103, 189), RGBColor(255, 127, 14), RGBColor(23, 170, 180)];

/// A ring spacing of 1, 2 or 5 × 10ᵏ giving about five rings up to `max`.
fn ring_step(max: f64) -> f64 {
    let raw = (max / 5.0).max(1e-9);
    let decade = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * decade).find(|&s| s >= raw).unwrap_or(10.0 * decade)
}

fn polar(direction_deg: f64, radius: f64) -> (f64, f64) {
    let (s, c) = direction_deg.to_radians().sin_cos();
    (radius * c, radius * s)
}

fn draw_polar<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, series: &[(String, Vec<(f64, f64)>)], title: &str, path: &Path) -> Result<(), PlotError> {
    tri!(path, root.fill(&WHITE));
    let body = tri!(path, root.titled(title, font(TITLE_SIZE)));
    let (w, _) = body.dim_in_pixel();
    let (chart_area, legend_area) = body.split_horizontally(w.saturating_sub(LEGEND_WIDTH));
    let largest = series.iter().flat_map(|(_, points)| points.iter().map(|p| p.1)).filter(|v| v.is_finite()).fold(0.0, f64::max);
    let step = ring_step(largest.max(1.0));
    let rings = (largest / step).ceil().max(1.0) as usize;
    let outer = rings as f64 * step;
    let (cw, ch) = chart_area.dim_in_pixel();
    let side = cw.min(ch) as i32;
    let square = chart_area.margin(0, ch as i32 - side, 0, cw as i32 - side);
    let span = outer * 1.18;
    let mut chart = tri!(path, ChartBuilder::on(&square).margin(MARGIN).build_cartesian_2d(-span..span, -span..span));
    let grid = RGBColor(205, 205, 205);
    let label_style = font(TICK_SIZE).pos(Pos::new(HPos::Left, VPos::Bottom));
    for k in 1..=rings {
        let r = k as f64 * step;
        let circle: Vec<(f64, f64)> = (0..=120).map(|i| polar(3.0 * i as f64, r)).collect();
        tri!(path, chart.draw_series(std::iter::once(PathElement::new(circle, grid.stroke_width(1)))));
        let at = polar(80.0, r);
        tri!(path, chart.draw_series(std::iter::once(Text::new(format!("{r} N·s"), at, label_style.clone()))));
    }
    let mut directions: Vec<f64> = series.iter().flat_map(|(_, points)| points.iter().map(|p| p.0)).collect();
    directions.sort_by(f64::total_cmp);
    directions.dedup();
    let spoke_style = font(TICK_SIZE).pos(Pos::new(HPos::Center, VPos::Center));
    for &d in &directions {
        tri!(path, chart.draw_series(std::iter::once(PathElement::new(vec![(0.0, 0.0), polar(d, outer)], grid.stroke_width(1)))));
        tri!(path, chart.draw_series(std::iter::once(Text::new(format!("{d}°"), polar(d, outer * 1.09), spoke_style.clone()))));
    }
    let mut entries = Vec::new();
    for (k, (name, points)) in series.iter().enumerate() {
        let color = SERIES_COLORS[k % SERIES_COLORS.len()];
        let mut outline: Vec<(f64, f64)> = points.iter().filter(|p| p.1.is_finite()).map(|&(d, r)| polar(d, r)).collect();
        if let Some(&first) = outline.first() {
            outline.push(first);
        }
        tri!(path, chart.draw_series(std::iter::once(PathElement::new(outline.clone(), color.stroke_width(3)))));
        tri!(path, chart.draw_series(outline.iter().map(|&p| Circle::new(p, 5, color.filled()))));
        entries.push(LegendEntry { label: name.clone(), sample: Sample::Line { color, width: 3 } });
    }
    entries.push(LegendEntry { label: "0° = push forward (+x),".into(), sample: Sample::Heading });
    entries.push(LegendEntry { label: "90° = push to the left".into(), sample: Sample::Heading });
    draw_legend(&legend_area, MARGIN as i32, &entries, path)
}

/// Writes the polar plot of `series` (name, [(direction in degrees, largest
/// impulse survived in N·s)]) as a PNG of [`POLAR_SIZE`] and an SVG.
pub fn plot_push_map(series: &[(String, Vec<(f64, f64)>)], title: &str, png: &Path, svg: &Path) -> Result<(), PlotError> {
    if series.iter().all(|(_, points)| points.is_empty()) {
        return Err(PlotError::Empty);
    }
    ensure_font()?;
    {
        let root = BitMapBackend::new(png, POLAR_SIZE).into_drawing_area();
        draw_polar(&root, series, title, png)?;
        tri!(png, root.present());
    }
    let root = SVGBackend::new(svg, POLAR_SIZE).into_drawing_area();
    draw_polar(&root, series, title, svg)?;
    tri!(svg, root.present());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::ring_step;

    #[test]
    fn rings_are_round_numbers() {
        assert_eq!(ring_step(40.0), 10.0);
        assert_eq!(ring_step(65.0), 20.0);
        assert_eq!(ring_step(8.0), 2.0);
    }
}
