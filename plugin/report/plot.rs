//! The figure writers and the marching-squares iso-line extraction (see the
//! [parent module](super) for the overview).
//!
//! Every writer renders into an in-memory RGB buffer with `plotters`' bitmap backend and encodes
//! it as PNG with `image`; nothing is written when the data cannot be plotted. Layout
//! conventions shared by all figures:
//!
//! * font sizes (and line widths) are given for a 900 px wide figure and grow with the width
//!   (never shrink): title 22 px, axis descriptions 18 px, tick labels, legend and contour labels
//!   15 px;
//! * colours come from the "tab10" palette (line plots) or a truncated viridis ramp (iso-lines);
//! * line-plot legends go into the corner of the plotting area that hides the least data;
//!   contour-plot legends get their own column to the right of the map.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{ensure_font, FONT_FAMILY};

// ---------------------------------------------------------------------------------------------
// Public data types
// ---------------------------------------------------------------------------------------------

/// One curve.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Legend text; an empty label keeps the curve out of the legend.
    pub label: String,
    /// The points `(x, y)` in drawing order. Non-finite points (and, on a log axis, non-positive
    /// coordinates) are skipped and the line is broken there.
    pub points: Vec<(f64, f64)>,
    /// Draw the curve dashed instead of solid.
    pub dashed: bool,
}

impl Series {
    /// A solid curve.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            dashed: false,
        }
    }

    /// A dashed curve.
    pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            dashed: true,
        }
    }
}

/// One x–y panel.
///
/// Axis ranges are chosen automatically from the plottable points: tight in x, 5 % padding in y
/// (in decades on a log axis); a degenerate range (one distinct value) is widened around it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LinePlot {
    /// Caption above the panel (empty: none).
    pub title: String,
    /// x-axis description, with units, e.g. `"t \[s\]"`.
    pub x_label: String,
    /// y-axis description, with units, e.g. `"p_A \[bar\]"`.
    pub y_label: String,
    /// The curves, drawn in order with distinct colours.
    pub series: Vec<Series>,
    /// Logarithmic x axis (points with `x ≤ 0` are skipped).
    pub log_x: bool,
    /// Logarithmic y axis (points with `y ≤ 0` are skipped).
    pub log_y: bool,
}

/// A scalar field on a rectilinear grid: `z[i][j]` is the value at `(xs[i], ys[j])`; NaN means
/// undefined (e.g. a margin that is not defined there).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContourPlot {
    /// Caption above the map (empty: none); name the field and its unit here.
    pub title: String,
    /// x-axis description, with units.
    pub x_label: String,
    /// y-axis description, with units.
    pub y_label: String,
    /// Grid abscissae, finite and strictly increasing, at least two.
    pub xs: Vec<f64>,
    /// Grid ordinates, finite and strictly increasing, at least two.
    pub ys: Vec<f64>,
    /// Field values, `xs.len()` rows of `ys.len()` values; NaN/inf = undefined.
    pub z: Vec<Vec<f64>>,
    /// The iso-line levels to draw (non-finite ones are ignored).
    pub levels: Vec<f64>,
    /// Unit appended to the level labels, e.g. `"°"` gives `"60°"`, `" dB"` gives `"6 dB"`.
    pub level_unit: String,
    /// Stability of each grid point, same shape as `z`; empty: no stability information.
    pub stable: Vec<Vec<bool>>,
    /// An operating point to highlight: `(x, y, label)`.
    pub marker: Option<(f64, f64, String)>,
    /// Additional reference curves, always drawn dashed (e.g. hyperbolas `K_p·K_s = const`);
    /// clipped to the grid rectangle.
    pub extra: Vec<Series>,
}

/// Why a figure could not be written. Every variant names the output file.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The requested pixel size is too small (or absurdly large) for the figure.
    #[error(
        "{}: invalid figure size {width}×{height} px (need at least {}×{} px, at most 8192 px a side)",
        path.display(), min.0, min.1
    )]
    InvalidSize {
        /// The output file.
        path: PathBuf,
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
        /// Minimum `(width, height)` for this figure.
        min: (u32, u32),
    },
    /// There is nothing to draw, e.g. every point of a panel is NaN.
    #[error("{}: nothing to plot: {what}", path.display())]
    NoData {
        /// The output file.
        path: PathBuf,
        /// Which panel or field is empty.
        what: String,
    },
    /// The data are malformed: inconsistent grid shapes, a non-monotonic grid, an axis range
    /// that overflows `f64`.
    #[error("{}: invalid data: {reason}", path.display())]
    InvalidData {
        /// The output file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The embedded font could not be registered with `plotters` (should never happen).
    #[error("{}: the embedded DejaVu Sans font could not be loaded", path.display())]
    Font {
        /// The output file.
        path: PathBuf,
    },
    /// `plotters` reported an error while drawing.
    #[error("{}: drawing failed: {message}", path.display())]
    Draw {
        /// The output file.
        path: PathBuf,
        /// The `plotters` error, as text.
        message: String,
    },
    /// Encoding or writing the PNG file failed (e.g. the directory does not exist).
    #[error("{}: could not write the PNG file: {source}", path.display())]
    Write {
        /// The output file.
        path: PathBuf,
        /// The underlying encoder or I/O error.
        #[source]
        source: image::ImageError,
    },
}

// ---------------------------------------------------------------------------------------------
// Public functions
// ---------------------------------------------------------------------------------------------

/// Writes one x–y panel as a PNG file of `size = (width, height)` pixels (at least 200×150).
///
/// # Errors
/// [`PlotError::NoData`] if no series has a plottable point, [`PlotError::InvalidSize`],
/// [`PlotError::InvalidData`] if the data range overflows, [`PlotError::Write`] if the file
/// cannot be written.
pub fn line_plot(path: &Path, plot: &LinePlot, size: (u32, u32)) -> Result<(), PlotError> {
    panels(path, std::slice::from_ref(plot), size)
}

/// Writes several panels stacked vertically (first on top) in one PNG file, each
/// `size.1 / plots.len()` pixels high (at least 150) and `size.0` wide (at least 200) — e.g.
/// Bode magnitude over phase, or positions / forces / pressures over time.
///
/// When all panels have the same `log_x`, they share one x range (the union of their data), and
/// their plotting areas are aligned, so the panels line up vertically.
///
/// # Errors
/// [`PlotError::NoData`] if `plots` is empty or any panel has no plottable point, otherwise as
/// [`line_plot`].
pub fn panels(path: &Path, plots: &[LinePlot], size: (u32, u32)) -> Result<(), PlotError> {
    let n = plots.len().max(1) as u32;
    check_size(path, size, (200, 150 * n))?;
    if plots.is_empty() {
        return Err(PlotError::NoData {
            path: path.to_owned(),
            what: "no panels given".into(),
        });
    }
    let prepared = plots
        .iter()
        .enumerate()
        .map(|(k, p)| PreparedPlot::new(p).ok_or_else(|| panel_name(plots.len(), k, p)))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|what| PlotError::NoData {
            path: path.to_owned(),
            what: format!("{what} has no finite point to plot"),
        })?;

    // Axis ranges: shared x if the axes are of the same kind.
    let share_x = plots.iter().all(|p| p.log_x == plots[0].log_x);
    let union_x = prepared
        .iter()
        .map(|p| p.x)
        .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
        .unwrap_or((0.0, 1.0));
    let mut ranges = Vec::with_capacity(prepared.len());
    for (k, p) in prepared.iter().enumerate() {
        let raw_x = if share_x { union_x } else { p.x };
        let bad = |axis: &str| PlotError::InvalidData {
            path: path.to_owned(),
            reason: format!(
                "the {axis} range of {} overflows",
                panel_name(plots.len(), k, p.plot)
            ),
        };
        let x = pad_range(raw_x, p.plot.log_x, 0.0).ok_or_else(|| bad("x"))?;
        let y = pad_range(p.y, p.plot.log_y, 0.05).ok_or_else(|| bad("y"))?;
        ranges.push((x, y));
    }

    let st = Style::new(size.0);
    render(path, size, |root| {
        let areas = root.split_evenly((prepared.len(), 1));
        // One y-label column width for all panels, so that their plotting areas align.
        let mut y_area = 0;
        for (p, (_, y)) in prepared.iter().zip(&ranges) {
            y_area = y_area.max(y_label_area(root, &st, *y, p.plot.log_y, &p.plot.y_label)?);
        }
        for ((area, p), (x, y)) in areas.iter().zip(&prepared).zip(&ranges) {
            draw_line_panel(area, p, *x, *y, &st, y_area)?;
        }
        Ok(())
    })
}

/// Writes a contour map as a PNG file of `size = (width, height)` pixels (at least 300×200).
///
/// Drawn, bottom to top: grid points with `stable[i][j] == false` lightly shaded red (and, where
/// stable, points with undefined `z` shaded grey), the grid lines, the iso-lines of `z` at each
/// level (marching squares with linear interpolation, see [`iso_segments`]; one colour per
/// level, each connected line labelled with its level, e.g. `"60°"` — lines too short to carry
/// a label stay unlabelled, the legend lists every level), the boundary of the
/// `stable` field as a thick black line (the 0.5 iso-line of the stable/unstable indicator,
/// i.e. midway between a stable and an unstable grid point), the `extra` curves dashed, and the
/// marker as a large gold point with its label. A legend to the right of the map explains the
/// levels, the stable/unstable regions, the boundary, the marker and the extra curves.
///
/// A field with no finite value at all still gives a valid (empty) map.
///
/// # Errors
/// [`PlotError::InvalidData`] if the grid is malformed (fewer than two or non-increasing
/// abscissae/ordinates, `z` or `stable` of the wrong shape), [`PlotError::InvalidSize`],
/// [`PlotError::Write`].
pub fn contour_plot(path: &Path, plot: &ContourPlot, size: (u32, u32)) -> Result<(), PlotError> {
    check_size(path, size, (300, 200))?;
    validate_grid(plot).map_err(|reason| PlotError::InvalidData {
        path: path.to_owned(),
        reason,
    })?;
    let st = Style::new(size.0);
    render(path, size, |root| draw_contour(root, plot, &st))
}

/// Marching squares: the segments of the iso-line `z = level`, each as `(start, end)` in data
/// coordinates.
///
/// `z[i][j]` is the value at `(xs[i], ys[j])`. In every grid cell whose four corner values are
/// finite, the crossing points on the cell edges are found by linear interpolation between the
/// corner values (a corner counts as "above" when `z ≥ level`); ambiguous saddle cells are
/// resolved with the mean of the four corners. Cells touching a non-finite value contribute
/// nothing. Ragged input never panics: only the part where `xs`, `ys` and `z` are consistent is
/// used. A crossing on an edge shared by two cells is computed identically in both, so the
/// segments of one line meet exactly (bit for bit) at their endpoints.
pub fn iso_segments(
    xs: &[f64],
    ys: &[f64],
    z: &[Vec<f64>],
    level: f64,
) -> Vec<((f64, f64), (f64, f64))> {
    let mut out = Vec::new();
    if !level.is_finite() {
        return out;
    }
    // Crossing on the edge from corner `a` to corner `b` (always from the lower to the higher
    // grid index, so both cells sharing the edge get the same bits).
    let cross = |pa: (f64, f64), za: f64, pb: (f64, f64), zb: f64| {
        let t = (level - za) / (zb - za);
        (pa.0 + t * (pb.0 - pa.0), pa.1 + t * (pb.1 - pa.1))
    };
    let above = |v: f64| v >= level;
    let nx = xs.len().min(z.len());
    for i in 0..nx.saturating_sub(1) {
        let (r0, r1) = (&z[i], &z[i + 1]);
        let ny = ys.len().min(r0.len()).min(r1.len());
        for j in 0..ny.saturating_sub(1) {
            let (x0, x1, y0, y1) = (xs[i], xs[i + 1], ys[j], ys[j + 1]);
            let (z00, z10, z01, z11) = (r0[j], r1[j], r0[j + 1], r1[j + 1]);
            if ![x0, x1, y0, y1, z00, z10, z01, z11]
                .iter()
                .all(|v| v.is_finite())
            {
                continue;
            }
            let (a00, a10, a01, a11) = (above(z00), above(z10), above(z01), above(z11));
            let bottom = (a00 != a10).then(|| cross((x0, y0), z00, (x1, y0), z10));
            let right = (a10 != a11).then(|| cross((x1, y0), z10, (x1, y1), z11));
            let top = (a01 != a11).then(|| cross((x0, y1), z01, (x1, y1), z11));
            let left = (a00 != a01).then(|| cross((x0, y0), z00, (x0, y1), z01));
            match (bottom, right, top, left) {
                (Some(b), Some(r), Some(t), Some(l)) => {
                    // Saddle: corners 00 and 11 on one side, 10 and 01 on the other.
                    let centre = 0.25 * (z00 + z10 + z01 + z11);
                    if above(centre) == a00 {
                        // 00 and 11 are connected through the centre: cut off 10 and 01.
                        out.push((b, r));
                        out.push((t, l));
                    } else {
                        // 10 and 01 are connected: cut off 00 and 11.
                        out.push((b, l));
                        out.push((r, t));
                    }
                }
                edges => {
                    let mut pts = [edges.0, edges.1, edges.2, edges.3].into_iter().flatten();
                    if let (Some(p), Some(q)) = (pts.next(), pts.next()) {
                        out.push((p, q));
                    }
                }
            }
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Rendering infrastructure
// ---------------------------------------------------------------------------------------------

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// One iso-line segment, `(start, end)` in data coordinates.
type Segment = ((f64, f64), (f64, f64));

/// A level label waiting to be drawn: text, pixel centre, pixel size, rim colour.
type PendingLabel = (String, (i32, i32), (i32, i32), RGBColor);

/// Internal drawing failure, turned into a [`PlotError`] once the path is attached.
struct Failure(String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for Failure {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        Failure(e.to_string())
    }
}

/// Largest accepted side, in pixels.
const MAX_SIDE: u32 = 8192;

fn check_size(path: &Path, (width, height): (u32, u32), min: (u32, u32)) -> Result<(), PlotError> {
    if width < min.0 || height < min.1 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(PlotError::InvalidSize {
            path: path.to_owned(),
            width,
            height,
            min,
        });
    }
    Ok(())
}

/// Draws with `draw` on a white RGB canvas of `size` and writes it to `path` as PNG.
fn render<F>(path: &Path, size: (u32, u32), draw: F) -> Result<(), PlotError>
where
    F: FnOnce(&Area) -> Result<(), Failure>,
{
    if !ensure_font() {
        return Err(PlotError::Font {
            path: path.to_owned(),
        });
    }
    let (w, h) = size;
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        let result = root
            .fill(&WHITE)
            .map_err(Failure::from)
            .and_then(|()| draw(&root))
            .and_then(|()| root.present().map_err(Failure::from));
        result.map_err(|Failure(message)| PlotError::Draw {
            path: path.to_owned(),
            message,
        })?;
    }
    image::save_buffer_with_format(
        path,
        &buf,
        w,
        h,
        image::ColorType::Rgb8,
        image::ImageFormat::Png,
    )
    .map_err(|source| PlotError::Write {
        path: path.to_owned(),
        source,
    })
}

/// Font sizes and line widths, scaled with the figure width.
struct Style {
    scale: f64,
}

/// Base font sizes in pixels at 900 px width.
const TITLE_PX: f64 = 22.0;
const DESC_PX: f64 = 18.0;
const TICK_PX: f64 = 15.0;
const LEGEND_PX: f64 = 15.0;
const LABEL_PX: f64 = 15.0;

impl Style {
    fn new(width: u32) -> Self {
        Self {
            scale: (f64::from(width) / 900.0).clamp(1.0, 4.0),
        }
    }

    /// `base` pixels at 900 px width, scaled.
    fn px(&self, base: f64) -> i32 {
        (base * self.scale).round() as i32
    }

    fn font(&self, base_px: f64) -> TextStyle<'static> {
        (FONT_FAMILY, base_px * self.scale)
            .into_font()
            .color(&BLACK)
    }
}

/// The "tab10" palette.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn palette(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// Colours for the `extra` curves of a contour plot (distinct from the viridis iso-lines).
const EXTRA_PALETTE: [RGBColor; 5] = [
    RGBColor(214, 39, 40),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

/// Viridis from 0 to 0.85 (the yellow end is too pale on white), `t ∈ [0, 1]`.
fn viridis(t: f64) -> RGBColor {
    const ANCHORS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (53.0, 183.0, 121.0),
        (144.0, 215.0, 67.0),
    ];
    let s = t.clamp(0.0, 1.0) * (ANCHORS.len() - 1) as f64;
    let k = (s.floor() as usize).min(ANCHORS.len() - 2);
    let f = s - k as f64;
    let (a, b) = (ANCHORS[k], ANCHORS[k + 1]);
    let lerp = |u: f64, v: f64| (u + f * (v - u)).round() as u8;
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

const UNSTABLE_FILL: RGBColor = RGBColor(252, 214, 210);
const UNDEFINED_FILL: RGBColor = RGBColor(226, 226, 226);
const MARKER_FILL: RGBColor = RGBColor(255, 196, 0);
const GRID_LIGHT: RGBColor = RGBColor(242, 242, 242);
const GRID_BOLD: RGBColor = RGBColor(210, 210, 210);

// ---------------------------------------------------------------------------------------------
// Number formatting
// ---------------------------------------------------------------------------------------------

fn trim_decimal(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// A number with about four significant digits, plain for `1e-3 ≤ |v| < 1e6`, else `1.5e-4`.
fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e6).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
        trim_decimal(&format!("{v:.decimals$}")).to_string()
    } else {
        sci(v, 3)
    }
}

fn sci(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$e}");
    match s.split_once('e') {
        Some((m, e)) => format!("{}e{e}", trim_decimal(m)),
        None => s,
    }
}

/// A tick label on a linear axis spanning `span`: as many decimals as the tick spacing needs
/// (ticks are at least `span / 10` apart), tiny round-off values shown as `0`.
fn fmt_tick(v: f64, span: f64) -> String {
    if !(span.is_finite() && span > 0.0) {
        return fmt_num(v);
    }
    if v.abs() <= span * 1e-9 {
        return "0".into();
    }
    let step_exp = (span / 10.0).log10().floor() as i32;
    let a = v.abs();
    if (1e-3..1e6).contains(&a) {
        let decimals = (-step_exp).clamp(0, 12) as usize;
        trim_decimal(&format!("{v:.decimals$}")).to_string()
    } else {
        let decimals = (a.log10().floor() as i32 - step_exp).clamp(0, 8) as usize;
        sci(v, decimals)
    }
}

// ---------------------------------------------------------------------------------------------
// Line plots
// ---------------------------------------------------------------------------------------------

fn panel_name(n: usize, k: usize, plot: &LinePlot) -> String {
    match (n, plot.title.is_empty()) {
        (1, true) => "the plot".into(),
        (_, true) => format!("panel {}", k + 1),
        (_, false) => format!("panel \"{}\"", plot.title),
    }
}

/// A series reduced to its runs of plottable points.
struct PreparedSeries {
    runs: Vec<Vec<(f64, f64)>>,
}

/// A panel with its plottable data and raw (unpadded) data bounds.
struct PreparedPlot<'a> {
    plot: &'a LinePlot,
    series: Vec<PreparedSeries>,
    x: (f64, f64),
    y: (f64, f64),
}

impl<'a> PreparedPlot<'a> {
    /// `None` if no point of any series is plottable.
    fn new(plot: &'a LinePlot) -> Option<Self> {
        let ok = |p: &(f64, f64)| {
            p.0.is_finite()
                && p.1.is_finite()
                && (!plot.log_x || p.0 > 0.0)
                && (!plot.log_y || p.1 > 0.0)
        };
        let series: Vec<PreparedSeries> = plot
            .series
            .iter()
            .map(|s| PreparedSeries {
                runs: s
                    .points
                    .split(|p| !ok(p))
                    .filter(|r| !r.is_empty())
                    .map(<[_]>::to_vec)
                    .collect(),
            })
            .collect();
        let mut pts = series.iter().flat_map(|s| s.runs.iter().flatten());
        let first = *pts.next()?;
        let (x, y) = pts.fold(((first.0, first.0), (first.1, first.1)), |(x, y), p| {
            ((x.0.min(p.0), x.1.max(p.0)), (y.0.min(p.1), y.1.max(p.1)))
        });
        Some(Self { plot, series, x, y })
    }
}

/// Pads `(lo, hi)` by `frac` of its span on each side (in decades on a log axis); a degenerate
/// range is widened around its value. `None` if the result is not finite.
fn pad_range((lo, hi): (f64, f64), log: bool, frac: f64) -> Option<(f64, f64)> {
    let widen = |lo: f64, hi: f64, unit: f64| {
        let span = hi - lo;
        if span > 1e-12 * lo.abs().max(hi.abs()) {
            (lo - frac * span, hi + frac * span)
        } else {
            let d = if lo == 0.0 { unit } else { 0.1 * lo.abs() };
            (lo - d, hi + d)
        }
    };
    let (a, b) = if log {
        let (l0, l1) = widen(lo.log10(), hi.log10(), 0.5);
        // Widen a single value by half a decade either side.
        let (l0, l1) = if l1 - l0 < 1e-9 {
            (l0 - 0.5, l1 + 0.5)
        } else {
            (l0, l1)
        };
        // Less than a decade would give no (or one) tick label: extend to whole decades.
        let (l0, l1) = if l1 - l0 < 1.0 {
            (l0.floor(), l1.ceil().max(l0.floor() + 1.0))
        } else {
            (l0, l1)
        };
        // Widened by 1e-9 so that plotters' tick search (`ceil(ln(lo)/ln(10))`) does not lose a
        // decade tick sitting exactly at an end to round-off.
        (10f64.powf(l0) * (1.0 - 1e-9), 10f64.powf(l1) * (1.0 + 1e-9))
    } else {
        widen(lo, hi, 1.0)
    };
    (a.is_finite() && b.is_finite() && b > a && (!log || a > 0.0)).then_some((a, b))
}

/// Width of the y tick-label column for a panel: the widest likely tick label plus room for
/// the rotated axis description.
fn y_label_area(
    root: &Area,
    st: &Style,
    (lo, hi): (f64, f64),
    log: bool,
    desc: &str,
) -> Result<i32, Failure> {
    let font = st.font(TICK_PX);
    let span = hi - lo;
    let samples = if log {
        let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        vec![fmt_num(10f64.powi(a)), fmt_num(10f64.powi(b))]
    } else {
        [lo, hi, 0.5 * (lo + hi), lo + 0.3 * span, lo + 0.7 * span]
            .iter()
            .map(|&v| fmt_tick(v, span))
            .collect()
    };
    let mut w = 0;
    for s in &samples {
        w = w.max(root.estimate_text_size(s, &font)?.0 as i32);
    }
    let desc_room = if desc.is_empty() {
        0
    } else {
        st.px(DESC_PX * 1.4)
    };
    Ok(w + desc_room + st.px(14.0))
}

fn draw_line_panel(
    area: &Area,
    p: &PreparedPlot,
    x: (f64, f64),
    y: (f64, f64),
    st: &Style,
    y_area: i32,
) -> Result<(), Failure> {
    let (xs, ys) = (x.0..x.1, y.0..y.1);
    match (p.plot.log_x, p.plot.log_y) {
        (false, false) => draw_line_chart(area, p, xs, ys, (x, y), st, y_area),
        (true, false) => draw_line_chart(area, p, xs.log_scale(), ys, (x, y), st, y_area),
        (false, true) => draw_line_chart(area, p, xs, ys.log_scale(), (x, y), st, y_area),
        (true, true) => {
            draw_line_chart(area, p, xs.log_scale(), ys.log_scale(), (x, y), st, y_area)
        }
    }
}

#[allow(clippy::type_complexity)]
fn draw_line_chart<X, Y>(
    area: &Area,
    p: &PreparedPlot,
    x_spec: X,
    y_spec: Y,
    (x, y): ((f64, f64), (f64, f64)),
    st: &Style,
    y_area: i32,
) -> Result<(), Failure>
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let plot = p.plot;
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(st.px(8.0))
        .margin_right(st.px(24.0))
        .x_label_area_size(if plot.x_label.is_empty() {
            st.px(32.0)
        } else {
            st.px(56.0)
        })
        .y_label_area_size(y_area);
    if !plot.title.is_empty() {
        builder.caption(&plot.title, st.font(TITLE_PX));
    }
    let mut chart = builder.build_cartesian_2d(x_spec, y_spec)?;

    let (x_span, y_span) = (x.1 - x.0, y.1 - y.0);
    let fx = |v: &f64| {
        if plot.log_x {
            fmt_num(*v)
        } else {
            fmt_tick(*v, x_span)
        }
    };
    let fy = |v: &f64| {
        if plot.log_y {
            fmt_num(*v)
        } else {
            fmt_tick(*v, y_span)
        }
    };
    chart
        .configure_mesh()
        .x_desc(plot.x_label.as_str())
        .y_desc(plot.y_label.as_str())
        .label_style(st.font(TICK_PX))
        .axis_desc_style(st.font(DESC_PX))
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_labels(10)
        .y_labels(8)
        .max_light_lines(4)
        .light_line_style(GRID_LIGHT)
        .bold_line_style(GRID_BOLD)
        .axis_style(BLACK.stroke_width(1))
        .draw()?;

    let lw = st.px(2.0).max(1) as u32;
    let mut entries = Vec::new();
    for (k, (s, prep)) in plot.series.iter().zip(&p.series).enumerate() {
        let color = palette(k);
        let style = color.stroke_width(lw);
        for run in &prep.runs {
            if run.len() == 1 {
                chart.draw_series(std::iter::once(Circle::new(
                    run[0],
                    st.px(3.0),
                    color.filled(),
                )))?;
            } else if s.dashed {
                chart.draw_series(DashedLineSeries::new(
                    run.iter().copied(),
                    st.px(10.0),
                    st.px(6.0),
                    style,
                ))?;
            } else {
                chart.draw_series(LineSeries::new(run.iter().copied(), style))?;
            }
        }
        if !s.label.is_empty() {
            entries.push(LegendEntry {
                label: s.label.clone(),
                swatch: Swatch::Line {
                    color,
                    width: lw,
                    dashed: s.dashed,
                },
            });
        }
    }
    if entries.is_empty() {
        return Ok(());
    }

    // Legend: the candidate position that hides the least data (length of lines under it).
    let pixel_runs: Vec<Vec<(i32, i32)>> = p
        .series
        .iter()
        .flat_map(|s| &s.runs)
        .map(|r| r.iter().map(|q| chart.backend_coord(q)).collect())
        .collect();
    let pa = chart.plotting_area();
    let (bx, by) = pa.get_base_pixel();
    let (pw, ph) = pa.dim_in_pixel();
    let (lw_box, lh_box) = legend_size(area, &entries, st)?;
    let inset = st.px(10.0);
    let (x0, x1) = (
        bx + inset,
        (bx + pw as i32 - inset - lw_box).max(bx + inset),
    );
    let (y0, y1) = (
        by + inset,
        (by + ph as i32 - inset - lh_box).max(by + inset),
    );
    // Corners first (preferred on ties), then the middles of the edges, then inner positions.
    let at = |fx: i32, fy: i32| (x0 + (x1 - x0) * fx / 4, y0 + (y1 - y0) * fy / 4);
    let mut candidates = vec![at(4, 0), at(0, 0), at(4, 4), at(0, 4)];
    candidates.extend([at(2, 0), at(2, 4), at(4, 2), at(0, 2)]);
    for fy in 1..4 {
        for fx in 1..4 {
            candidates.push(at(fx, fy));
        }
    }
    let grow = f64::from(st.px(4.0));
    let cost = |&(cx, cy): &(i32, i32)| {
        let r = (
            f64::from(cx) - grow,
            f64::from(cy) - grow,
            f64::from(cx + lw_box) + grow,
            f64::from(cy + lh_box) + grow,
        );
        pixel_runs
            .iter()
            .map(|run| polyline_length_inside(run, r))
            .sum::<f64>()
    };
    let mut best = candidates[0];
    let mut best_cost = cost(&best);
    for c in &candidates[1..] {
        let k = cost(c);
        if k < best_cost - 0.5 {
            best = *c;
            best_cost = k;
        }
    }
    let (ax, ay) = area.get_base_pixel();
    draw_legend(area, (best.0 - ax, best.1 - ay), &entries, st, true)
}

/// Length (pixels) of the part of a pixel polyline inside rectangle `r = (x0, y0, x1, y1)`;
/// a single point inside counts as 10 px.
fn polyline_length_inside(run: &[(i32, i32)], r: (f64, f64, f64, f64)) -> f64 {
    let to_f = |p: (i32, i32)| (f64::from(p.0), f64::from(p.1));
    if let [p] = run {
        let (x, y) = to_f(*p);
        return if x >= r.0 && x <= r.2 && y >= r.1 && y <= r.3 {
            10.0
        } else {
            0.0
        };
    }
    run.windows(2)
        .filter_map(|w| clip_segment(to_f(w[0]), to_f(w[1]), r))
        .map(|(a, b)| (b.0 - a.0).hypot(b.1 - a.1))
        .sum()
}

/// Liang–Barsky clipping of segment `a`–`b` to the rectangle `(x0, y0, x1, y1)`.
fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    (x0, y0, x1, y1): (f64, f64, f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - x0),
        (dx, x1 - a.0),
        (-dy, a.1 - y0),
        (dy, y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// Clips a data polyline to a rectangle, also breaking it at non-finite points; returns the
/// visible runs.
fn clip_polyline(points: &[(f64, f64)], r: (f64, f64, f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    for w in points.windows(2) {
        let clipped = if finite(&w[0]) && finite(&w[1]) {
            clip_segment(w[0], w[1], r)
        } else {
            None
        };
        match clipped {
            Some((a, b)) => {
                if current.last() != Some(&a) {
                    if current.len() > 1 {
                        runs.push(std::mem::take(&mut current));
                    }
                    current.clear();
                    current.push(a);
                }
                current.push(b);
            }
            None => {
                if current.len() > 1 {
                    runs.push(std::mem::take(&mut current));
                }
                current.clear();
            }
        }
    }
    if current.len() > 1 {
        runs.push(current);
    }
    runs
}

// ---------------------------------------------------------------------------------------------
// Legends
// ---------------------------------------------------------------------------------------------

/// How a legend entry is illustrated.
enum Swatch {
    Line {
        color: RGBColor,
        width: u32,
        dashed: bool,
    },
    Fill(RGBColor),
    Marker,
}

struct LegendEntry {
    label: String,
    swatch: Swatch,
}

/// Geometry of a legend: padding, swatch width, row height.
fn legend_metrics(st: &Style) -> (i32, i32, i32) {
    (st.px(8.0), st.px(34.0), st.px(LEGEND_PX * 1.55))
}

fn legend_size(area: &Area, entries: &[LegendEntry], st: &Style) -> Result<(i32, i32), Failure> {
    let font = st.font(LEGEND_PX);
    let (pad, sw, row) = legend_metrics(st);
    let mut tw = 0;
    for e in entries {
        tw = tw.max(area.estimate_text_size(&e.label, &font)?.0 as i32);
    }
    Ok((
        pad + sw + pad + tw + pad,
        pad + row * entries.len() as i32 + pad / 2,
    ))
}

/// Draws a legend box with its top-left corner at `origin` (pixels, relative to `area`).
fn draw_legend(
    area: &Area,
    origin: (i32, i32),
    entries: &[LegendEntry],
    st: &Style,
    boxed: bool,
) -> Result<(), Failure> {
    let (w, h) = legend_size(area, entries, st)?;
    let (pad, sw, row) = legend_metrics(st);
    let (ox, oy) = origin;
    if boxed {
        area.draw(&Rectangle::new(
            [(ox, oy), (ox + w, oy + h)],
            WHITE.mix(0.92).filled(),
        ))?;
        area.draw(&Rectangle::new(
            [(ox, oy), (ox + w, oy + h)],
            RGBColor(160, 160, 160).stroke_width(1),
        ))?;
    }
    let font = st.font(LEGEND_PX).pos(Pos::new(HPos::Left, VPos::Center));
    for (k, e) in entries.iter().enumerate() {
        let yc = oy + pad + row * k as i32 + row / 2;
        let (sx0, sx1) = (ox + pad, ox + pad + sw);
        match e.swatch {
            Swatch::Line {
                color,
                width,
                dashed,
            } => {
                let style = color.stroke_width(width);
                if dashed {
                    area.draw(&DashedPathElement::new(
                        vec![(sx0, yc), (sx1, yc)],
                        st.px(10.0),
                        st.px(6.0),
                        style,
                    ))?;
                } else {
                    area.draw(&PathElement::new(vec![(sx0, yc), (sx1, yc)], style))?;
                }
            }
            Swatch::Fill(color) => {
                let hh = row / 2 - st.px(2.0);
                let r = [(sx0, yc - hh), (sx1, yc + hh)];
                area.draw(&Rectangle::new(r, color.filled()))?;
                area.draw(&Rectangle::new(r, RGBColor(120, 120, 120).stroke_width(1)))?;
            }
            Swatch::Marker => draw_marker(area, ((sx0 + sx1) / 2, yc), st)?,
        }
        // ab_glyph places text about a sixth of its size high; compensate.
        let dy = st.px(LEGEND_PX * 0.15);
        area.draw(&Text::new(
            e.label.clone(),
            (sx1 + pad, yc + dy),
            font.clone(),
        ))?;
    }
    Ok(())
}

/// The operating-point marker: a gold disc with a black rim.
fn draw_marker(area: &Area, p: (i32, i32), st: &Style) -> Result<(), Failure> {
    area.draw(&Circle::new(p, st.px(8.0), BLACK.filled()))?;
    area.draw(&Circle::new(p, st.px(5.5), MARKER_FILL.filled()))?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Contour plots
// ---------------------------------------------------------------------------------------------

fn validate_axis(name: &str, v: &[f64]) -> Result<(), String> {
    if v.len() < 2 {
        return Err(format!("{name} needs at least 2 values, got {}", v.len()));
    }
    if let Some(k) = v.iter().position(|a| !a.is_finite()) {
        return Err(format!("{name}[{k}] = {} is not finite", v[k]));
    }
    if let Some(k) = v.windows(2).position(|w| w[1] <= w[0]) {
        return Err(format!(
            "{name} is not strictly increasing at index {}",
            k + 1
        ));
    }
    Ok(())
}

fn validate_grid(plot: &ContourPlot) -> Result<(), String> {
    validate_axis("xs", &plot.xs)?;
    validate_axis("ys", &plot.ys)?;
    let (nx, ny) = (plot.xs.len(), plot.ys.len());
    if plot.z.len() != nx {
        return Err(format!(
            "z has {} rows, expected xs.len() = {nx}",
            plot.z.len()
        ));
    }
    if let Some(i) = plot.z.iter().position(|r| r.len() != ny) {
        return Err(format!(
            "z[{i}] has {} values, expected ys.len() = {ny}",
            plot.z[i].len()
        ));
    }
    if !plot.stable.is_empty() {
        if plot.stable.len() != nx {
            return Err(format!(
                "stable has {} rows, expected xs.len() = {nx} (or none)",
                plot.stable.len()
            ));
        }
        if let Some(i) = plot.stable.iter().position(|r| r.len() != ny) {
            return Err(format!(
                "stable[{i}] has {} values, expected ys.len() = {ny}",
                plot.stable[i].len()
            ));
        }
    }
    let (x0, x1) = (plot.xs[0], plot.xs[nx - 1]);
    let (y0, y1) = (plot.ys[0], plot.ys[ny - 1]);
    if !((x1 - x0).is_finite() && (y1 - y0).is_finite()) {
        return Err("the grid extent overflows f64".into());
    }
    Ok(())
}

/// Extent of the node-centred cell of grid point `k`: halfway to the neighbours, clamped to the
/// grid.
fn cell_extent(v: &[f64], k: usize) -> (f64, f64) {
    let lo = if k == 0 {
        v[0]
    } else {
        0.5 * (v[k - 1] + v[k])
    };
    let hi = if k + 1 == v.len() {
        v[k]
    } else {
        0.5 * (v[k] + v[k + 1])
    };
    (lo, hi)
}

/// Connected components of a set of segments (segments sharing an endpoint bit for bit).
fn components(segs: &[Segment]) -> Vec<Vec<usize>> {
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut parent: Vec<usize> = (0..segs.len()).collect();
    let mut seen: HashMap<(u64, u64), usize> = HashMap::new();
    for (i, (a, b)) in segs.iter().enumerate() {
        for p in [a, b] {
            let key = (p.0.to_bits(), p.1.to_bits());
            match seen.get(&key) {
                Some(&j) => {
                    let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
                    parent[ri] = rj;
                }
                None => {
                    seen.insert(key, i);
                }
            }
        }
    }
    let mut groups: HashMap<usize, Vec<usize>> = HashMap::new();
    for i in 0..segs.len() {
        let r = find(&mut parent, i);
        groups.entry(r).or_default().push(i);
    }
    let mut out: Vec<Vec<usize>> = groups.into_values().collect();
    out.sort_by_key(|g| g[0]);
    out
}

/// A placed text box (pixel centre and half sizes), for overlap avoidance.
#[derive(Clone, Copy)]
struct LabelBox {
    c: (f64, f64),
    half: (f64, f64),
}

impl LabelBox {
    /// Chebyshev distance of the centres in units of the combined half sizes: the boxes do not
    /// overlap when this exceeds 1.
    fn separation(&self, o: &LabelBox) -> f64 {
        let dx = (self.c.0 - o.c.0).abs() / (self.half.0 + o.half.0);
        let dy = (self.c.1 - o.c.1).abs() / (self.half.1 + o.half.1);
        dx.max(dy)
    }
}

/// Draws text in a white box centred at `c` (pixels, root coordinates), with a coloured rim.
fn draw_boxed_text(
    root: &Area,
    text: &str,
    c: (i32, i32),
    size: (i32, i32),
    rim: RGBColor,
    st: &Style,
) -> Result<(), Failure> {
    let (hw, hh) = (size.0 / 2, size.1 / 2);
    let r = [(c.0 - hw, c.1 - hh), (c.0 + hw, c.1 + hh)];
    root.draw(&Rectangle::new(r, WHITE.mix(0.9).filled()))?;
    root.draw(&Rectangle::new(r, rim.stroke_width(1)))?;
    let font = st.font(LABEL_PX).pos(Pos::new(HPos::Center, VPos::Center));
    root.draw(&Text::new(
        text.to_string(),
        (c.0, c.1 + st.px(LABEL_PX * 0.15)),
        font,
    ))?;
    Ok(())
}

fn draw_contour(root: &Area, plot: &ContourPlot, st: &Style) -> Result<(), Failure> {
    let (nx, ny) = (plot.xs.len(), plot.ys.len());
    let (gx0, gx1) = (plot.xs[0], plot.xs[nx - 1]);
    let (gy0, gy1) = (plot.ys[0], plot.ys[ny - 1]);
    let grid_rect = (gx0, gy0, gx1, gy1);

    let levels: Vec<f64> = plot
        .levels
        .iter()
        .copied()
        .filter(|l| l.is_finite())
        .collect();
    let level_color = |k: usize| {
        if levels.len() <= 1 {
            viridis(0.4)
        } else {
            viridis(k as f64 / (levels.len() - 1) as f64)
        }
    };
    let level_text = |l: f64| format!("{}{}", fmt_num(l), plot.level_unit);
    let has_stability = !plot.stable.is_empty();
    let is_unstable = |i: usize, j: usize| has_stability && !plot.stable[i][j];
    let is_undefined = |i: usize, j: usize| !plot.z[i][j].is_finite() && !is_unstable(i, j);
    let any_unstable = (0..nx).any(|i| (0..ny).any(|j| is_unstable(i, j)));
    let any_stable = has_stability && (0..nx).any(|i| (0..ny).any(|j| !is_unstable(i, j)));
    let any_undefined = (0..nx).any(|i| (0..ny).any(|j| is_undefined(i, j)));
    let boundary = if has_stability {
        let indicator: Vec<Vec<f64>> = plot
            .stable
            .iter()
            .map(|r| r.iter().map(|&s| if s { 1.0 } else { 0.0 }).collect())
            .collect();
        iso_segments(&plot.xs, &plot.ys, &indicator, 0.5)
    } else {
        Vec::new()
    };

    // Legend entries (the legend gets its own column to the right).
    let lw = st.px(2.0).max(1) as u32;
    let mut entries = Vec::new();
    for (k, &l) in levels.iter().enumerate() {
        entries.push(LegendEntry {
            label: format!("iso-line {}", level_text(l)),
            swatch: Swatch::Line {
                color: level_color(k),
                width: lw,
                dashed: false,
            },
        });
    }
    if any_stable {
        entries.push(LegendEntry {
            label: "stable".into(),
            swatch: Swatch::Fill(WHITE),
        });
    }
    if any_unstable {
        entries.push(LegendEntry {
            label: "unstable".into(),
            swatch: Swatch::Fill(UNSTABLE_FILL),
        });
    }
    if !boundary.is_empty() {
        entries.push(LegendEntry {
            label: "stability boundary".into(),
            swatch: Swatch::Line {
                color: BLACK,
                width: st.px(3.5) as u32,
                dashed: false,
            },
        });
    }
    if any_undefined {
        entries.push(LegendEntry {
            label: "value undefined".into(),
            swatch: Swatch::Fill(UNDEFINED_FILL),
        });
    }
    let marker = plot
        .marker
        .as_ref()
        .filter(|(x, y, _)| x.is_finite() && y.is_finite());
    let marker_inside =
        marker.is_some_and(|(x, y, _)| (gx0..=gx1).contains(x) && (gy0..=gy1).contains(y));
    if let Some((_, _, label)) = marker {
        let label = if label.is_empty() {
            "operating point"
        } else {
            label
        };
        entries.push(LegendEntry {
            label: if marker_inside {
                label.to_string()
            } else {
                format!("{label} (outside the map)")
            },
            swatch: Swatch::Marker,
        });
    }
    for (k, s) in plot.extra.iter().enumerate() {
        if !s.label.is_empty() {
            entries.push(LegendEntry {
                label: s.label.clone(),
                swatch: Swatch::Line {
                    color: EXTRA_PALETTE[k % EXTRA_PALETTE.len()],
                    width: lw,
                    dashed: true,
                },
            });
        }
    }

    let (w, _) = root.dim_in_pixel();
    let legend_w = if entries.is_empty() {
        0
    } else {
        let max_w = (f64::from(w) * 0.4) as i32;
        (legend_size(root, &entries, st)?.0 + st.px(12.0)).min(max_w)
    };
    let (map_area, legend_area) = root.split_horizontally(w as i32 - legend_w);

    let mut builder = ChartBuilder::on(&map_area);
    builder
        .margin(st.px(8.0))
        .margin_right(st.px(16.0))
        .x_label_area_size(if plot.x_label.is_empty() {
            st.px(32.0)
        } else {
            st.px(56.0)
        })
        .y_label_area_size(y_label_area(root, st, (gy0, gy1), false, &plot.y_label)?);
    if !plot.title.is_empty() {
        builder.caption(&plot.title, st.font(TITLE_PX));
    }
    let mut chart = builder.build_cartesian_2d(gx0..gx1, gy0..gy1)?;

    // Shading first, so that the grid lines stay visible on top of it.
    for i in 0..nx {
        let (xa, xb) = cell_extent(&plot.xs, i);
        let mut j = 0;
        while j < ny {
            let class = (is_unstable(i, j), is_undefined(i, j));
            let start = j;
            while j < ny && (is_unstable(i, j), is_undefined(i, j)) == class {
                j += 1;
            }
            let fill = match class {
                (true, _) => UNSTABLE_FILL,
                (false, true) => UNDEFINED_FILL,
                (false, false) => continue,
            };
            let (ya, _) = cell_extent(&plot.ys, start);
            let (_, yb) = cell_extent(&plot.ys, j - 1);
            chart.draw_series(std::iter::once(Rectangle::new(
                [(xa, ya), (xb, yb)],
                fill.filled(),
            )))?;
        }
    }

    let (x_span, y_span) = (gx1 - gx0, gy1 - gy0);
    let fx = |v: &f64| fmt_tick(*v, x_span);
    let fy = |v: &f64| fmt_tick(*v, y_span);
    chart
        .configure_mesh()
        .x_desc(plot.x_label.as_str())
        .y_desc(plot.y_label.as_str())
        .label_style(st.font(TICK_PX))
        .axis_desc_style(st.font(DESC_PX))
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_labels(10)
        .y_labels(8)
        .light_line_style(TRANSPARENT)
        .bold_line_style(GRID_BOLD.mix(0.6))
        .axis_style(BLACK.stroke_width(1))
        .draw()?;

    // Iso-lines.
    let level_segments: Vec<Vec<Segment>> = levels
        .iter()
        .map(|&l| iso_segments(&plot.xs, &plot.ys, &plot.z, l))
        .collect();
    for (k, segs) in level_segments.iter().enumerate() {
        let style = level_color(k).stroke_width(lw);
        chart.draw_series(
            segs.iter()
                .map(|&(a, b)| PathElement::new(vec![a, b], style)),
        )?;
    }

    // Stability boundary.
    let bstyle = BLACK.stroke_width(st.px(3.5) as u32);
    chart.draw_series(
        boundary
            .iter()
            .map(|&(a, b)| PathElement::new(vec![a, b], bstyle)),
    )?;

    // Extra reference curves, dashed and clipped to the map.
    for (k, s) in plot.extra.iter().enumerate() {
        let style = EXTRA_PALETTE[k % EXTRA_PALETTE.len()].stroke_width(lw);
        for run in clip_polyline(&s.points, grid_rect) {
            chart.draw_series(DashedLineSeries::new(run, st.px(10.0), st.px(6.0), style))?;
        }
    }

    // Level labels: one per connected line long enough to carry it, placed where it overlaps
    // the fewest other labels.
    let pa = chart.plotting_area();
    let (bx, by) = pa.get_base_pixel();
    let (pw, ph) = pa.dim_in_pixel();
    let (px0, py0, px1, py1) = (
        f64::from(bx),
        f64::from(by),
        f64::from(bx + pw as i32),
        f64::from(by + ph as i32),
    );
    let label_font = st.font(LABEL_PX);
    let label_pad = st.px(3.0);
    let mut placed: Vec<LabelBox> = Vec::new();
    let marker_px = marker
        .filter(|_| marker_inside)
        .map(|(x, y, _)| chart.backend_coord(&(*x, *y)));
    if let Some(m) = marker_px {
        let r = f64::from(st.px(10.0));
        placed.push(LabelBox {
            c: (f64::from(m.0), f64::from(m.1)),
            half: (r, r),
        });
    }
    let mut labels: Vec<PendingLabel> = Vec::new();
    for (k, segs) in level_segments.iter().enumerate() {
        let text = level_text(levels[k]);
        let (tw, th) = root.estimate_text_size(&text, &label_font)?;
        let size = (tw as i32 + 2 * label_pad, th as i32 + 2 * label_pad);
        let half = (f64::from(size.0) / 2.0, f64::from(size.1) / 2.0);
        let to_px = |p: &(f64, f64)| {
            let q = chart.backend_coord(p);
            (f64::from(q.0), f64::from(q.1))
        };
        let mut comps: Vec<(f64, Vec<(f64, f64)>)> = components(segs)
            .into_iter()
            .map(|g| {
                let mut len = 0.0;
                let mids: Vec<(f64, f64)> = g
                    .iter()
                    .map(|&s| {
                        let (a, b) = (to_px(&segs[s].0), to_px(&segs[s].1));
                        len += (b.0 - a.0).hypot(b.1 - a.1);
                        (0.5 * (a.0 + b.0), 0.5 * (a.1 + b.1))
                    })
                    .collect();
                (len, mids)
            })
            .collect();
        comps.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut labelled = false;
        for (len, mids) in comps {
            if len < 2.5 * f64::from(size.0) {
                continue;
            }
            let fits = |c: &(f64, f64)| {
                c.0 - half.0 >= px0 + 2.0
                    && c.0 + half.0 <= px1 - 2.0
                    && c.1 - half.1 >= py0 + 2.0
                    && c.1 + half.1 <= py1 - 2.0
            };
            let best = mids
                .iter()
                .filter(|c| fits(c))
                .map(|&c| {
                    let b = LabelBox { c, half };
                    let sep = placed
                        .iter()
                        .map(|o| b.separation(o))
                        .fold(f64::INFINITY, f64::min);
                    (sep, c)
                })
                .max_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((sep, c)) = best {
                if sep >= 1.1 || !labelled {
                    placed.push(LabelBox { c, half });
                    labels.push((
                        text.clone(),
                        (c.0.round() as i32, c.1.round() as i32),
                        size,
                        level_color(k),
                    ));
                    labelled = true;
                }
            }
        }
    }
    for (text, c, size, color) in &labels {
        draw_boxed_text(root, text, *c, *size, *color, st)?;
    }

    // Marker on top, with its label beside it (left of it near the right edge).
    if let (Some(m), Some((_, _, label))) = (marker_px, marker) {
        draw_marker(root, m, st)?;
        if !label.is_empty() {
            let (tw, th) = root.estimate_text_size(label, &label_font)?;
            let size = (tw as i32 + 2 * label_pad, th as i32 + 2 * label_pad);
            let off = st.px(12.0);
            let cx = if f64::from(m.0 + off + size.0) <= px1 {
                m.0 + off + size.0 / 2
            } else {
                m.0 - off - size.0 / 2
            };
            let cy = if f64::from(m.1 - off - size.1) >= py0 {
                m.1 - off - size.1 / 2
            } else {
                m.1 + off + size.1 / 2
            };
            draw_boxed_text(root, label, (cx, cy), size, BLACK, st)?;
        }
    }

    if !entries.is_empty() {
        let (_, ly) = legend_area.get_base_pixel();
        draw_legend(&legend_area, (st.px(4.0), by - ly), &entries, st, false)?;
    }
    Ok(())
}

/// One curve of a [`bode_plot`]: label, magnitude points `(f \[Hz\], dB)`, phase points
/// `(f \[Hz\], deg)`, dashed.
pub type BodeCurve = (String, Vec<(f64, f64)>, Vec<(f64, f64)>, bool);

/// A Bode plot: magnitude over phase on a shared logarithmic frequency axis \[Hz\];
/// `mag_label` names the magnitude axis (e.g. `|L| \[dB\]`).
///
/// # Errors
/// As [`panels`].
pub fn bode_plot(
    path: &Path,
    title: &str,
    mag_label: &str,
    curves: Vec<BodeCurve>,
    size: (u32, u32),
) -> Result<(), PlotError> {
    let mk = |label: &str, pts: Vec<(f64, f64)>, dashed: bool| {
        if dashed {
            Series::dashed(label, pts)
        } else {
            Series::new(label, pts)
        }
    };
    let (mut mag, mut phase) = (Vec::new(), Vec::new());
    for (label, m, p, dashed) in curves {
        mag.push(mk(&label, m, dashed));
        phase.push(mk(&label, p, dashed));
    }
    let panel = |title: &str, y: &str, series| LinePlot {
        title: title.to_string(),
        x_label: "frequency [Hz]".into(),
        y_label: y.into(),
        series,
        log_x: true,
        log_y: false,
    };
    panels(
        path,
        &[
            panel(title, mag_label, mag),
            panel("", "phase [deg]", phase),
        ],
        size,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A fresh path in the system temp dir (removed by [`TempPng`]'s drop).
    struct TempPng(PathBuf);

    impl TempPng {
        fn new(name: &str) -> Self {
            static COUNTER: AtomicUsize = AtomicUsize::new(0);
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            TempPng(std::env::temp_dir().join(format!(
                "pneumatic_teleop_report_{}_{n}_{name}.png",
                std::process::id()
            )))
        }
    }

    impl Drop for TempPng {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }

    /// Decodes the PNG, checks its size, and returns the number of non-white pixels and whether
    /// a pixel close to `color` exists.
    fn inspect(path: &Path, size: (u32, u32), color: RGBColor) -> (usize, bool) {
        let bytes = std::fs::read(path).expect("PNG written");
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
            .expect("PNG decodes")
            .to_rgb8();
        assert_eq!(img.dimensions(), size);
        let near = |p: &image::Rgb<u8>| {
            p.0.iter()
                .zip([color.0, color.1, color.2])
                .all(|(&a, b)| (i32::from(a) - i32::from(b)).abs() <= 8)
        };
        let ink = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
        (ink, img.pixels().any(near))
    }

    fn linear_grid(n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n)
            .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
            .collect()
    }

    fn field<T>(xs: &[f64], ys: &[f64], f: impl Fn(f64, f64) -> T) -> Vec<Vec<T>> {
        xs.iter()
            .map(|&x| ys.iter().map(|&y| f(x, y)).collect())
            .collect()
    }

    #[test]
    fn iso_segments_of_a_linear_field_lie_on_the_line() {
        // Non-uniform grid, so that the test does not rely on symmetric spacing.
        let xs: Vec<f64> = (0..15).map(|k| (k as f64 * 0.1).powf(1.3)).collect();
        let ys: Vec<f64> = (0..11).map(|k| -0.5 + 0.13 * k as f64).collect();
        let z = field(&xs, &ys, |x, y| x + y);
        for level in [0.0, 0.731, 1.5, 2.2] {
            let segs = iso_segments(&xs, &ys, &z, level);
            assert!(!segs.is_empty(), "level {level}");
            for (a, b) in segs {
                for p in [a, b] {
                    assert!(
                        (p.0 + p.1 - level).abs() <= 1e-12,
                        "{p:?} off x + y = {level}"
                    );
                    assert!(p.0 >= xs[0] && p.0 <= xs[14] && p.1 >= ys[0] && p.1 <= ys[10]);
                }
            }
        }
        // Outside the range of z there is no iso-line.
        let zmax = xs[14] + ys[10];
        assert!(iso_segments(&xs, &ys, &z, zmax + 0.01).is_empty());
        assert!(iso_segments(&xs, &ys, &z, xs[0] + ys[0] - 0.01).is_empty());
        assert!(iso_segments(&xs, &ys, &z, f64::NAN).is_empty());
    }

    #[test]
    fn iso_segments_of_a_paraboloid_approximate_the_circle() {
        // z = x² + y², level r². Along a cell edge z is a parabola with second derivative 2, so
        // its linear interpolant over an edge of length h overestimates z by
        // (x − x_a)(x_b − x) ≤ h²/4. At an interpolated crossing p the interpolant is `r²`, hence
        // r² − |p|² ∈ [0, h²/4] and r − |p| ∈ [0, h²/(4r)]: the endpoints lie on or just inside
        // the circle, by at most h²/(4r) (≈ 9e-4 here).
        let h = 0.05;
        let xs = linear_grid(41, -1.0, 1.0);
        let ys = linear_grid(41, -1.0, 1.0);
        let z = field(&xs, &ys, |x, y| x * x + y * y);
        let r: f64 = 0.7;
        let tol = h * h / (4.0 * r);
        let segs = iso_segments(&xs, &ys, &z, r * r);
        assert!(segs.len() > 40);
        let mut perimeter = 0.0;
        for (a, b) in &segs {
            for p in [a, b] {
                let rho = p.0.hypot(p.1);
                assert!(
                    r - rho >= -1e-12 && r - rho <= tol,
                    "|p| = {rho}, r = {r}, tol = {tol}"
                );
            }
            perimeter += (b.0 - a.0).hypot(b.1 - a.1);
        }
        // The segments form one closed inscribed polygon.
        assert!((perimeter - 2.0 * std::f64::consts::PI * r).abs() < 0.01 * r);
        assert_eq!(components(&segs).len(), 1);
    }

    #[test]
    fn iso_segments_resolve_saddles_and_skip_undefined_cells() {
        let xs = [0.0, 1.0];
        let ys = [0.0, 1.0];
        // Corners 00 and 11 high, 10 and 01 low; centre mean 0.5 ≥ 0.5: 00–11 connected.
        let z = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        let segs = iso_segments(&xs, &ys, &z, 0.5);
        assert_eq!(segs.len(), 2);
        let expected = [((0.5, 0.0), (1.0, 0.5)), ((0.5, 1.0), (0.0, 0.5))];
        assert_eq!(segs, expected);
        // A NaN corner removes the cell; ragged rows do not panic.
        let z = vec![vec![1.0, f64::NAN], vec![0.0, 1.0]];
        assert!(iso_segments(&xs, &ys, &z, 0.5).is_empty());
        let ragged = vec![vec![1.0, 0.0], vec![0.0]];
        assert!(iso_segments(&xs, &ys, &ragged, 0.5).is_empty());
        assert!(iso_segments(&xs, &[], &z, 0.5).is_empty());
    }

    fn sample_plot() -> LinePlot {
        let t = linear_grid(200, 0.0, 2.0);
        LinePlot {
            title: "Positions".into(),
            x_label: "t [s]".into(),
            y_label: "x [mm]".into(),
            series: vec![
                Series::new(
                    "master",
                    t.iter().map(|&t| (t, 10.0 * (3.0 * t).sin())).collect(),
                ),
                Series::dashed(
                    "slave",
                    t.iter()
                        .map(|&t| (t, 9.0 * (3.0 * t - 0.3).sin()))
                        .collect(),
                ),
            ],
            ..Default::default()
        }
    }

    #[test]
    fn line_plot_writes_a_decodable_png() {
        let out = TempPng::new("line");
        line_plot(&out.0, &sample_plot(), (900, 600)).unwrap();
        let (ink, has_blue) = inspect(&out.0, (900, 600), PALETTE[0]);
        assert!(ink > 5_000, "only {ink} non-white pixels");
        assert!(has_blue, "first series colour not found");
    }

    #[test]
    fn panels_write_a_decodable_png_with_log_axes() {
        let out = TempPng::new("bode");
        let w: Vec<f64> = (0..300)
            .map(|k| 10f64.powf(-1.0 + 4.0 * k as f64 / 299.0))
            .collect();
        let mag = LinePlot {
            title: "Bode".into(),
            x_label: String::new(),
            y_label: "|G| [dB]".into(),
            series: vec![Series::new(
                "G",
                w.iter()
                    .map(|&w| (w, -20.0 * (1.0 + w * w / 100.0).sqrt().log10()))
                    .collect(),
            )],
            log_x: true,
            ..Default::default()
        };
        let phase = LinePlot {
            title: String::new(),
            x_label: "ω [rad/s]".into(),
            y_label: "∠G [°]".into(),
            series: vec![Series::new(
                "G",
                w.iter()
                    .map(|&w| (w, -(w / 10.0).atan().to_degrees()))
                    .collect(),
            )],
            log_x: true,
            ..Default::default()
        };
        let gain = LinePlot {
            y_label: "|G|".into(),
            series: vec![Series::new(
                "",
                w.iter().map(|&w| (w, 1.0 / (1.0 + w))).collect(),
            )],
            log_x: true,
            log_y: true,
            ..Default::default()
        };
        panels(&out.0, &[mag, phase, gain], (900, 900)).unwrap();
        let (ink, has_blue) = inspect(&out.0, (900, 900), PALETTE[0]);
        assert!(ink > 5_000 && has_blue);
    }

    fn sample_contour() -> ContourPlot {
        let xs = linear_grid(61, 0.0, 3.0);
        let ys = linear_grid(41, 0.0, 2.0);
        // A margin-like field that decreases with the product and is undefined near zero.
        let z = field(&xs, &ys, |x, y| {
            if x + y < 0.15 {
                f64::NAN
            } else {
                90.0 - 25.0 * x * y
            }
        });
        let stable = field(&xs, &ys, |x, y| x * y < 2.5);
        ContourPlot {
            title: "Phase margin".into(),
            x_label: "K_p [N/m]".into(),
            y_label: "K_s [-]".into(),
            xs,
            ys,
            z,
            levels: vec![30.0, 45.0, 60.0],
            level_unit: "°".into(),
            stable,
            marker: Some((1.0, 0.8, "nominal".into())),
            extra: vec![Series::dashed(
                "K_p·K_s = 1",
                (1..100)
                    .map(|k| k as f64 * 0.05)
                    .map(|x| (x, 1.0 / x))
                    .collect(),
            )],
        }
    }

    #[test]
    fn contour_plot_writes_a_decodable_png() {
        let out = TempPng::new("contour");
        contour_plot(&out.0, &sample_contour(), (900, 600)).unwrap();
        let (ink, has_shade) = inspect(&out.0, (900, 600), UNSTABLE_FILL);
        assert!(ink > 5_000 && has_shade);
    }

    #[test]
    fn bad_data_gives_errors_not_panics() {
        let out = TempPng::new("nan");
        // NaN and inf inside a series: skipped, the plot is written.
        let mut plot = sample_plot();
        plot.series[0].points[50] = (f64::NAN, 1.0);
        plot.series[0].points[51] = (1.0, f64::INFINITY);
        plot.series[1].points = vec![(f64::NAN, f64::NAN)];
        line_plot(&out.0, &plot, (900, 600)).unwrap();
        // All points NaN, or no series at all: an error naming the file.
        plot.series[0].points = vec![(f64::NAN, 0.0); 3];
        let err = line_plot(&out.0, &plot, (900, 600)).unwrap_err();
        assert!(matches!(err, PlotError::NoData { .. }), "{err}");
        assert!(err.to_string().contains(&*out.0.to_string_lossy()));
        assert!(matches!(
            line_plot(&out.0, &LinePlot::default(), (900, 600)),
            Err(PlotError::NoData { .. })
        ));
        assert!(matches!(
            panels(&out.0, &[], (900, 600)),
            Err(PlotError::NoData { .. })
        ));
        // Only non-positive values on a log axis.
        let log = LinePlot {
            series: vec![Series::new("", vec![(0.0, 1.0), (-1.0, 2.0)])],
            log_x: true,
            ..Default::default()
        };
        assert!(matches!(
            line_plot(&out.0, &log, (900, 600)),
            Err(PlotError::NoData { .. })
        ));
        // A single point and a constant series: degenerate ranges are widened.
        let single = LinePlot {
            series: vec![Series::new("one", vec![(1.0, 5.0)])],
            ..Default::default()
        };
        line_plot(&out.0, &single, (900, 600)).unwrap();
        // Overflowing ranges, bad sizes, unwritable paths.
        let huge = LinePlot {
            series: vec![Series::new("", vec![(0.0, -1e308), (1.0, 1e308)])],
            ..Default::default()
        };
        assert!(matches!(
            line_plot(&out.0, &huge, (900, 600)),
            Err(PlotError::InvalidData { .. })
        ));
        assert!(matches!(
            line_plot(&out.0, &sample_plot(), (0, 600)),
            Err(PlotError::InvalidSize { .. })
        ));
        let missing = std::env::temp_dir()
            .join("pneumatic_teleop_no_such_dir_4711")
            .join("x.png");
        let err = line_plot(&missing, &sample_plot(), (900, 600)).unwrap_err();
        assert!(matches!(err, PlotError::Write { .. }), "{err}");
        assert!(err.to_string().contains("no_such_dir_4711"));

        // Contour: an all-NaN field is an empty but valid map; a bad grid is an error.
        let mut c = sample_contour();
        c.z = field(&c.xs, &c.ys, |_, _| f64::NAN);
        c.marker = Some((f64::NAN, 1.0, "lost".into()));
        c.extra[0].points.push((f64::INFINITY, 0.5));
        contour_plot(&out.0, &c, (900, 600)).unwrap();
        c.z.pop();
        assert!(matches!(
            contour_plot(&out.0, &c, (900, 600)),
            Err(PlotError::InvalidData { .. })
        ));
        let mut c = sample_contour();
        c.xs[3] = c.xs[2];
        assert!(matches!(
            contour_plot(&out.0, &c, (900, 600)),
            Err(PlotError::InvalidData { .. })
        ));
    }

    #[test]
    fn tick_labels_are_compact() {
        assert_eq!(fmt_tick(0.30000000000000004, 1.0), "0.3");
        assert_eq!(fmt_tick(5.551115123125783e-17, 1.0), "0");
        assert_eq!(fmt_tick(100_010.0, 20.0), "100010");
        assert_eq!(fmt_tick(2e6, 1e7), "2e6");
        assert_eq!(fmt_tick(1.2e6, 1e6), "1.2e6");
        assert_eq!(fmt_num(0.001), "0.001");
        assert_eq!(fmt_num(1e-4), "1e-4");
        assert_eq!(fmt_num(60.0), "60");
    }

    #[test]
    fn clipping_keeps_the_inside_part() {
        let r = (0.0, 0.0, 1.0, 1.0);
        assert_eq!(
            clip_segment((-1.0, 0.5), (2.0, 0.5), r),
            Some(((0.0, 0.5), (1.0, 0.5)))
        );
        assert_eq!(clip_segment((2.0, 2.0), (3.0, 3.0), r), None);
        let runs = clip_polyline(&[(0.5, 0.5), (0.6, 0.6), (2.0, 0.6), (0.7, 0.7)], r);
        assert_eq!(runs.len(), 2);
        assert_eq!(runs[0], vec![(0.5, 0.5), (0.6, 0.6), (1.0, 0.6)]);
    }
}
