//! Line plots and stacked panels sharing one x axis: series preparation, ranges, clipping, legends.

use super::style::{
    palette, Style, DESC_PX, GRID_BOLD, GRID_LIGHT, LEGEND_PX, MARKER_FILL, TICK_PX, TITLE_PX,
};
use super::{
    check_size, fmt_num, fmt_tick, render, Area, AsRangedCoord, ChartBuilder, Circle,
    DashedLineSeries, DashedPathElement, Failure, HPos, LinePlot, LineSeries, Path, PathElement,
    PlotError, Pos, RGBColor, Rectangle, Text, VPos, ValueFormatter, BLACK, WHITE,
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
pub(super) fn polyline_length_inside(run: &[(i32, i32)], r: (f64, f64, f64, f64)) -> f64 {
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
pub(super) fn clip_segment(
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
pub(super) fn clip_polyline(
    points: &[(f64, f64)],
    r: (f64, f64, f64, f64),
) -> Vec<Vec<(f64, f64)>> {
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
pub(super) enum Swatch {
    Line {
        color: RGBColor,
        width: u32,
        dashed: bool,
    },
    Fill(RGBColor),
    Marker,
}

pub(super) struct LegendEntry {
    pub(super) label: String,
    pub(super) swatch: Swatch,
}

/// Geometry of a legend: padding, swatch width, row height.
pub(super) fn legend_metrics(st: &Style) -> (i32, i32, i32) {
    (st.px(8.0), st.px(34.0), st.px(LEGEND_PX * 1.55))
}

pub(super) fn legend_size(
    area: &Area,
    entries: &[LegendEntry],
    st: &Style,
) -> Result<(i32, i32), Failure> {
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
pub(super) fn draw_legend(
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
pub(super) fn draw_marker(area: &Area, p: (i32, i32), st: &Style) -> Result<(), Failure> {
    area.draw(&Circle::new(p, st.px(8.0), BLACK.filled()))?;
    area.draw(&Circle::new(p, st.px(5.5), MARKER_FILL.filled()))?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Contour plots
// ---------------------------------------------------------------------------------------------
