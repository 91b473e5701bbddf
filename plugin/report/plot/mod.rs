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

use std::path::{Path, PathBuf};

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{ensure_font, FONT_FAMILY};

mod bode;
mod clip;
mod contour;
mod iso;
mod legend;
mod line;
mod mesh;
mod style;

pub use bode::{bode_plot, BodeCurve};
use clip::clip_polyline;
pub use contour::contour_plot;
pub use iso::iso_segments;
pub use line::{line_plot, panels};
use style::{fmt_num, fmt_tick, UNSTABLE_FILL};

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
    /// Contours located beforehand (e.g. by bisection along the grid edges,
    /// `analysis::contour`), drawn instead of the marching squares of `z` and `stable`; `None`:
    /// those.
    pub located: Option<LocatedContours>,
}

/// A polyline `(x, y)` in data coordinates.
pub type Polyline = Vec<(f64, f64)>;

/// Contours of a [`ContourPlot`] computed outside the plot: drawn as they are.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LocatedContours {
    /// Per level (matched with [`ContourPlot::levels`]), its iso-line polylines.
    pub iso: Vec<(f64, Vec<Polyline>)>,
    /// Per level, the polylines where the field jumps past the level (drawn dotted, one legend
    /// entry naming those levels).
    pub jumps: Vec<(f64, Vec<Polyline>)>,
    /// The stability boundary's polylines.
    pub boundary: Vec<Polyline>,
    /// Polygons tiling the unstable region, shaded instead of the unstable grid cells.
    pub unstable: Vec<Polyline>,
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
        source: png::EncodingError,
    },
    /// The complete PNG could not be renamed over its file.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
}

// ---------------------------------------------------------------------------------------------
// Public functions
// ---------------------------------------------------------------------------------------------

pub(super) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// One iso-line segment, `(start, end)` in data coordinates.
pub(super) type Segment = ((f64, f64), (f64, f64));

/// A level label waiting to be drawn: text, pixel centre, pixel size, rim colour.
pub(super) type PendingLabel = (String, (i32, i32), (i32, i32), RGBColor);

/// Internal drawing failure, turned into a [`PlotError`] once the path is attached.
pub(super) struct Failure(String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for Failure {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        Failure(e.to_string())
    }
}

/// Largest accepted side, in pixels.
pub(super) const MAX_SIDE: u32 = 8192;

pub(super) fn check_size(
    path: &Path,
    (width, height): (u32, u32),
    min: (u32, u32),
) -> Result<(), PlotError> {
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
pub(super) fn render<F>(path: &Path, size: (u32, u32), draw: F) -> Result<(), PlotError>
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
    // Encoded to a temporary beside `path`, renamed when complete (`crate::output`).
    let staged = crate::output::Staged::new(path);
    write_png(staged.temp_path(), &buf, size).map_err(|source| PlotError::Write {
        path: path.to_owned(),
        source,
    })?;
    Ok(staged.commit()?)
}

/// Encodes an 8-bit RGB buffer of `(width, height)` as PNG into `path`: fast deflate with the
/// adaptive per-row filter (what `image`'s PNG encoder chose by default, which this replaced,
/// so the files are the same bytes).
fn write_png(path: &Path, rgb: &[u8], (w, h): (u32, u32)) -> Result<(), png::EncodingError> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut encoder = png::Encoder::new(file, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Fast);
    encoder.set_filter(png::FilterType::Sub);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()
}

#[cfg(test)]
mod tests;
