//! Line plots and stacked panels sharing one x axis: series preparation, ranges, the legend's
//! placement (clipping in `clip`, legend boxes in `legend`, the chart frame in `mesh`).

use super::clip::polyline_length_inside;
use super::legend::{draw_legend, legend_size, LegendEntry, Swatch};
use super::mesh::{build_chart, draw_mesh, Frame, Grid};
use super::style::{palette, Style, DESC_PX, TICK_PX};
use super::{
    check_size, fmt_num, fmt_tick, render, Area, AsRangedCoord, Circle, DashedLineSeries, Failure,
    LinePlot, LineSeries, Path, PlotError, ValueFormatter,
};
use plotters::prelude::IntoLogRange;
use plotters::style::Color;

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

pub(super) fn panel_name(n: usize, k: usize, plot: &LinePlot) -> String {
    match (n, plot.title.is_empty()) {
        (1, true) => "the plot".into(),
        (_, true) => format!("panel {}", k + 1),
        (_, false) => format!("panel \"{}\"", plot.title),
    }
}

/// A series reduced to its runs of plottable points.
pub(super) struct PreparedSeries {
    pub(super) runs: Vec<Vec<(f64, f64)>>,
}

/// A panel with its plottable data and raw (unpadded) data bounds.
pub(super) struct PreparedPlot<'a> {
    pub(super) plot: &'a LinePlot,
    pub(super) series: Vec<PreparedSeries>,
    pub(super) x: (f64, f64),
    pub(super) y: (f64, f64),
}

impl<'a> PreparedPlot<'a> {
    /// `None` if no point of any series is plottable.
    pub(super) fn new(plot: &'a LinePlot) -> Option<Self> {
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
pub(super) fn pad_range((lo, hi): (f64, f64), log: bool, frac: f64) -> Option<(f64, f64)> {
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
pub(super) fn y_label_area(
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

pub(super) fn draw_line_panel(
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
#[expect(
    clippy::too_many_lines,
    reason = "draws one chart bottom to top (axes, bands, series, markers, legend); the order is the z-order"
)]
pub(super) fn draw_line_chart<X, Y>(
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
    let frame = Frame {
        title: &plot.title,
        x_label: &plot.x_label,
        y_label: &plot.y_label,
        margin_right_px: 24.0,
        y_area,
    };
    let mut chart = build_chart(area, &frame, x_spec, y_spec, st)?;

    let (x_span, y_span) = (x.1 - x.0, y.1 - y.0);
    // On a log axis spanning more than a decade, label only the 1-2-3-5 ticks of each decade:
    // all nine collide near the decade's top (0.07 0.08 0.09 0.1).
    let many_decades = plot.log_x && x.1 > 10.0 * x.0;
    let fx = |v: &f64| {
        if plot.log_x {
            let mantissa = *v / 10f64.powf(v.log10().floor());
            let keep = [1.0, 2.0, 3.0, 5.0]
                .iter()
                .any(|m| (mantissa - m).abs() < 1e-6 * m);
            if many_decades && !keep {
                String::new()
            } else {
                fmt_num(*v)
            }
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
    draw_mesh(&mut chart, &frame, (&fx, &fy), Grid::Fine, st)?;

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
