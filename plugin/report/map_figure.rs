//! The phase-margin map figure of the linear analysis (paper Fig. 7 analogue), a PNG drawn with
//! [`super::contour_plot`].

use crate::analysis::contour::Point;
use crate::analysis::loops::Timing;
use crate::analysis::map::{MapContours, MapPoint, MAP_LEVELS_DEG};
use std::path::Path;

/// `lines` from `(K_p [V/Pa], K_s [N/m])` to the figure's `(V/bar, N/mm)`.
fn to_figure(lines: &[Vec<Point>]) -> Vec<super::Polyline> {
    lines
        .iter()
        .map(|l| l.iter().map(|&(kp, ks)| (kp * 1e5, ks * 1e-3)).collect())
        .collect()
}

/// The located contours of the map in the figure's units.
fn located(c: &MapContours) -> super::LocatedContours {
    super::LocatedContours {
        iso: c
            .iso
            .iter()
            .map(|(l, c)| (*l, to_figure(&c.lines)))
            .collect(),
        jumps: c
            .iso
            .iter()
            .map(|(l, c)| (*l, to_figure(&c.jumps)))
            .collect(),
        boundary: to_figure(&c.boundary.lines),
        unstable: to_figure(&c.boundary.regions),
    }
}

/// The Fig. 7 analogue: lines of constant phase margin over `(K_p [V/bar], K_s [N/mm])`, the
/// stability boundary, the operating point `(kp [V/Pa], ks [N/m])`, and reference hyperbolas
/// `K_p·K_s = const` through points of the 60° line (to show whether margin follows the product).
/// The boundary and the iso-lines are `contours` ([`crate::analysis::map::map_contours`] at
/// [`MAP_LEVELS_DEG`]), drawn as polylines, with the lines where the margin jumps past a level.
pub fn plot_map(
    path: &Path,
    map: &[Vec<MapPoint>],
    contours: &MapContours,
    op: (f64, f64),
    source: &str,
    timing: Timing,
) -> Result<(), super::PlotError> {
    use super::{contour_plot, ContourPlot, Series};
    let xs: Vec<f64> = map.iter().map(|r| r[0].kp * 1e5).collect();
    let ys: Vec<f64> = map
        .first()
        .map(|r| r.iter().map(|p| p.ks * 1e-3).collect())
        .unwrap_or_default();
    let z = crate::analysis::map::stable_margin_grid(map);
    let stable: Vec<Vec<bool>> = map
        .iter()
        .map(|r| r.iter().map(|p| p.closed_loop_stable).collect())
        .collect();
    // Hyperbolas K_p·K_s = c through the operating point.
    let c = op.0 * 1e5 * op.1 * 1e-3;
    let (x_lo, x_hi) = (
        xs.first().copied().unwrap_or(0.1),
        xs.last().copied().unwrap_or(1.0),
    );
    let hyper: Vec<(f64, f64)> = (0..200)
        .map(|i| {
            let x = x_lo + (x_hi - x_lo) * i as f64 / 199.0;
            (x, c / x)
        })
        .filter(|(_, y)| {
            *y >= ys.first().copied().unwrap_or(0.0) && *y <= ys.last().copied().unwrap_or(0.0)
        })
        .collect();
    let plot = ContourPlot {
        title: format!(
            "Phase margin of L ({}): {}",
            match timing {
                Timing::Continuous => "continuous",
                Timing::Sampled => "sampled, ZOH",
            },
            source.rsplit('/').next().unwrap_or(source)
        ),
        x_label: "K_p [V/bar]".into(),
        y_label: "K_s [N/mm]".into(),
        xs,
        ys,
        z,
        levels: MAP_LEVELS_DEG.to_vec(),
        level_unit: "°".into(),
        stable,
        marker: Some((
            op.0 * 1e5,
            op.1 * 1e-3,
            format!("paper ({:.1} V/bar, {:.1} N/mm)", op.0 * 1e5, op.1 * 1e-3),
        )),
        extra: vec![Series {
            label: "K_p·K_s = const through the paper's point".into(),
            points: hyper,
            dashed: true,
        }],
        located: Some(located(contours)),
    };
    contour_plot(path, &plot, (1000, 750))
}
