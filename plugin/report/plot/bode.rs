//! Bode plots: magnitude over phase for several curves.

use super::{panels, LinePlot, Path, PlotError, Series};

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
