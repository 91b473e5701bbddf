//! PNG figures for reports: time histories, Bode plots and stability maps.
//!
//! This module turns simulation output into plain PNG files — line plots ([`line_plot`]),
//! vertically stacked panels sharing one x axis ([`panels`], e.g. Bode magnitude over phase, or
//! positions / forces / pressures over time) and contour maps of a scalar field over a
//! parameter plane with its stability boundary ([`contour_plot`], e.g. phase margin over
//! `K_p`–`K_s` with reference hyperbolas `K_p·K_s = const`). The marching-squares iso-line
//! extraction used by the contour plot is exposed as the pure function [`iso_segments`].
//!
//! Drawing is done with the [`plotters`] crate on an in-memory RGB bitmap, which is then
//! encoded as PNG with the `image` crate. Bad data never panics: non-finite points (and, on a
//! log axis, non-positive ones) are skipped — a line is broken where they were — and
//! nothing-to-draw situations are reported as a [`PlotError`] naming the output file.
//!
//! # No system fonts
//!
//! `plotters` is used without its default `ttf` feature (which loads system fonts through
//! `font-kit` and fontconfig/FreeType) and with its pure-Rust `ab_glyph` text renderer instead.
//! The only font is **DejaVu Sans 2.37**, embedded into the binary with `include_bytes!` from
//! `assets/fonts/DejaVuSans.ttf` and registered as the `"sans-serif"` family once per process,
//! on first use. Rendering therefore works identically on headless CI machines with no fonts
//! installed.
//!
//! # Font licence
//!
//! DejaVu fonts are derived from Bitstream Vera: the fonts are © 2003 Bitstream, Inc.; DejaVu
//! changes are in the public domain; glyphs imported from the Arev fonts are © 2006 Tavmjong
//! Bah. The licence permits use, modification and redistribution (also commercially, as part of
//! a larger package, but not selling the font by itself) provided the copyright and permission
//! notices accompany every copy and modified fonts are renamed. The full notices are in
//! `assets/fonts/LICENSE`; see also <https://dejavu-fonts.github.io/License.html>.

pub mod coupling;
pub mod map_figure;
pub mod optimize;
pub mod performance;
mod plot;
pub mod reproduce;
pub mod shard;
pub mod suite;

pub use plot::{
    bode_plot, contour_plot, iso_segments, line_plot, panels, BodeCurve, ContourPlot, LinePlot,
    LocatedContours, PlotError, Polyline, Series,
};

use std::sync::OnceLock;

/// What can go wrong while writing a report; each variant keeps its source error.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A scenario could not be loaded or run.
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// The linear analysis failed.
    #[error(transparent)]
    Analysis(#[from] crate::analysis::AnalysisError),
    /// A map's contours could not be located (the map is not a grid).
    #[error(transparent)]
    Contour(#[from] crate::analysis::contour::ContourError),
    /// The calibration failed.
    #[error(transparent)]
    Calibration(#[from] crate::analysis::calibrate::CalibrationError),
    /// A file or folder could not be written.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// An output file or folder could not be written (its path named).
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// JSON could not be written.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A file or folder at `path` could not be read, created or written.
    #[error("{}: {source}", path.display())]
    File {
        /// The path concerned.
        path: std::path::PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// An input the report cannot use (a scenario folder without scenarios, a scenario whose
    /// drive a sweep cannot take, …).
    #[error("{file}: {message}")]
    Input {
        /// The file or folder concerned.
        file: String,
        /// What is wrong with it.
        message: String,
    },
    /// Shards' parts that cannot be merged.
    #[error(transparent)]
    Shard(#[from] shard::ShardError),
}

impl ReportError {
    /// Maps an I/O error at `path` to [`ReportError::File`] (for `map_err`).
    pub fn at(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| Self::File {
            path: path.to_path_buf(),
            source,
        }
    }

    /// Shorthand for [`ReportError::Input`].
    pub fn input(file: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Input {
            file: file.into(),
            message: message.into(),
        }
    }
}

/// The embedded DejaVu Sans font (see the module documentation for its licence).
static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The font family name under which [`DEJAVU_SANS`] is registered with `plotters`.
const FONT_FAMILY: &str = "sans-serif";

/// Registers the embedded font with `plotters` (once per process); `false` if it was rejected.
fn ensure_font() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, plotters::style::FontStyle::Normal, DEJAVU_SANS)
            .is_ok()
    })
}
