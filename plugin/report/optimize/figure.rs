//! The optimiser's figures: the Pareto front (objective 1 against objective 2, coloured by a
//! third objective or, with two, by the first variable) and the sensitivity table as a heat map
//! (outputs by variables, each output's ranking statistic scaled to its largest).

use crate::report::plot::{render, Area, Failure};
use crate::report::FONT_FAMILY;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Blue (low) to yellow (high) through green: a short viridis-like ramp, `t ∈ [0, 1]`.
fn ramp(t: f64) -> RGBColor {
    let stops = [
        (68.0, 1.0, 84.0),
        (33.0, 145.0, 140.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (i, f) = if t < 0.5 {
        (0, t * 2.0)
    } else {
        (1, (t - 0.5) * 2.0)
    };
    let (a, b) = (stops[i], stops[i + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// `(lo, hi)` of the finite values, widened when degenerate.
fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-12 * lo.abs().max(1.0) {
        let d = lo.abs().max(1.0) * 0.05;
        return (lo - d, hi + d);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// The Pareto scatter: `points` are `(x, y, colour value)`, labels with units.
pub fn pareto_png(
    path: &Path,
    points: &[(f64, f64, f64)],
    labels: (&str, &str, &str),
    title: &str,
) -> Result<(), crate::report::PlotError> {
    if points.is_empty() {
        return Err(crate::report::PlotError::NoData {
            path: path.to_owned(),
            what: "no feasible non-dominated design".into(),
        });
    }
    let xr = range(points.iter().map(|p| p.0));
    let yr = range(points.iter().map(|p| p.1));
    let (c_lo, c_hi) = range(points.iter().map(|p| p.2));
    render(path, (920, 650), |root: &Area| {
        let (main, bar) = root.split_horizontally(790);
        let caption = format!("{title}; colour: {}", labels.2);
        let mut chart = ChartBuilder::on(&main)
            .caption(caption, (FONT_FAMILY, 18))
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
        chart
            .configure_mesh()
            .x_desc(labels.0)
            .y_desc(labels.1)
            .label_style((FONT_FAMILY, 15))
            .axis_desc_style((FONT_FAMILY, 18))
            .draw()?;
        chart.draw_series(points.iter().map(|&(x, y, c)| {
            let t = (c - c_lo) / (c_hi - c_lo);
            Circle::new((x, y), 6, ramp(t).filled())
        }))?;
        // Colour bar with the third quantity's range.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(50)
            .margin_bottom(60)
            .margin_right(5)
            .y_label_area_size(0)
            .right_y_label_area_size(70)
            .build_cartesian_2d(0.0..1.0, c_lo..c_hi)?;
        cb.configure_mesh()
            .disable_x_mesh()
            .disable_y_mesh()
            .disable_x_axis()
            .y_label_formatter(&|v| format!("{v:.3e}"))
            .label_style((FONT_FAMILY, 12))
            .draw()?;
        let n = 60;
        cb.draw_series((0..n).map(|i| {
            let a = c_lo + (c_hi - c_lo) * i as f64 / n as f64;
            let b = c_lo + (c_hi - c_lo) * (i + 1) as f64 / n as f64;
            Rectangle::new([(0.0, a), (1.0, b)], ramp(i as f64 / n as f64).filled())
        }))?;
        Ok::<(), Failure>(())
    })
}

/// The sensitivity heat map: `values[output][variable]` (the ranking statistic), each row
/// scaled to its largest absolute value; the cells show the scaled value.
pub fn sensitivity_png(
    path: &Path,
    values: &[Vec<f64>],
    outputs: &[String],
    variables: &[String],
    title: &str,
) -> Result<(), crate::report::PlotError> {
    if values.is_empty() || variables.is_empty() {
        return Err(crate::report::PlotError::NoData {
            path: path.to_owned(),
            what: "no sensitivity output".into(),
        });
    }
    let (no, nv) = (outputs.len(), variables.len());
    let h = (140 + 60 * no as u32).clamp(300, 4000);
    let w = (420 + 170 * nv as u32).clamp(700, 4000);
    // Data coordinates: cells `[j, j+1] × [y, y+1]`; the output names left of `x = 0`
    // (`LEFT` cells wide), the variable names below `y = 0`.
    const LEFT: f64 = 2.2;
    render(path, (w, h), |root: &Area| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT_FAMILY, 20))
            .margin(12)
            .build_cartesian_2d(-LEFT..nv as f64, -0.6..no as f64)?;
        let label = |t: &str, x: f64, y: f64, pos: Pos| {
            Text::new(
                t.to_string(),
                (x, y),
                TextStyle::from((FONT_FAMILY, 13).into_font()).pos(pos),
            )
        };
        let centre = Pos::new(HPos::Center, VPos::Center);
        for (o, name) in outputs.iter().enumerate() {
            let y = (no - 1 - o) as f64 + 0.5;
            chart.draw_series(std::iter::once(label(
                name,
                -0.05,
                y,
                Pos::new(HPos::Right, VPos::Center),
            )))?;
        }
        for (j, name) in variables.iter().enumerate() {
            chart.draw_series(std::iter::once(label(name, j as f64 + 0.5, -0.3, centre)))?;
        }
        for (o, row) in values.iter().enumerate() {
            let top = row.iter().map(|v| v.abs()).fold(0.0, f64::max);
            let y = (no - 1 - o) as f64;
            for (j, v) in row.iter().enumerate() {
                let s = if top > 0.0 { v.abs() / top } else { 0.0 };
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(j as f64, y), (j as f64 + 1.0, y + 1.0)],
                    ramp(s).filled(),
                )))?;
                chart.draw_series(std::iter::once(Text::new(
                    format!("{s:.2}"),
                    (j as f64 + 0.42, y + 0.55),
                    (FONT_FAMILY, 15)
                        .into_font()
                        .color(if s > 0.6 { &BLACK } else { &WHITE }),
                )))?;
            }
        }
        Ok::<(), Failure>(())
    })
}
