//! Plots of a run: the forward (x) time evolution of the paper's Fig. 5/6,
//! and a top view of the feet, the polygons and the CoM/CP paths.
//!
//! Each plot is written twice, as PNG and as SVG. Text is drawn with a TTF
//! read at run time (no system font lookup): DejaVu Sans from the Debian
//! package `fonts-dejavu-core`, or the file named by `STEPSTACK_PLOT_FONT`.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;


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

mod forward;
pub mod polar;
mod top;

pub use forward::{plot_forward_motion, plot_motion, EventKind, MotionAxis, PlotEvent};
pub use top::plot_top_view;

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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;
    use super::forward::event_rows;
    use super::top::convex_hull;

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
