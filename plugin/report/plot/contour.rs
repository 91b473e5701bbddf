//! Contour maps over a parameter plane: marching-squares iso-lines, labels, the stability boundary.

use super::iso::{cell_extent, components, iso_segments, validate_grid};
use super::legend::{draw_legend, draw_marker, legend_size, LegendEntry, Swatch};
use super::line::y_label_area;
use super::mesh::{build_chart, draw_mesh, Chart, Frame, Grid};
use super::style::{viridis, Style, EXTRA_PALETTE, LABEL_PX, UNDEFINED_FILL};
use super::{
    check_size, clip_polyline, fmt_num, fmt_tick, render, Area, ContourPlot, DashedLineSeries,
    Failure, HPos, Path, PathElement, PendingLabel, PlotError, Polygon, Pos, RGBColor, Rectangle,
    Segment, Text, VPos, BLACK, UNSTABLE_FILL, WHITE,
};
use plotters::coord::types::RangedCoordf64;
use plotters::style::Color;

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

/// A placed text box (pixel centre and half sizes), for overlap avoidance.
#[derive(Clone, Copy)]
pub(super) struct LabelBox {
    pub(super) c: (f64, f64),
    pub(super) half: (f64, f64),
}

impl LabelBox {
    /// Chebyshev distance of the centres in units of the combined half sizes: the boxes do not
    /// overlap when this exceeds 1.
    pub(super) fn separation(&self, o: &LabelBox) -> f64 {
        let dx = (self.c.0 - o.c.0).abs() / (self.half.0 + o.half.0);
        let dy = (self.c.1 - o.c.1).abs() / (self.half.1 + o.half.1);
        dx.max(dy)
    }
}

/// Draws text in a white box centred at `c` (pixels, root coordinates), with a coloured rim.
pub(super) fn draw_boxed_text(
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

/// The map's chart: data coordinates `f64 × f64` on the bitmap.
type MapChart<'a, 'b> = Chart<'a, 'b, RangedCoordf64, RangedCoordf64>;

/// What each grid cell of a contour map is: unstable, value undefined, or plain.
struct CellClasses<'p> {
    plot: &'p ContourPlot,
}

impl CellClasses<'_> {
    fn unstable(&self, i: usize, j: usize) -> bool {
        !self.plot.stable.is_empty() && !self.plot.stable[i][j]
    }
    fn undefined(&self, i: usize, j: usize) -> bool {
        !self.plot.z[i][j].is_finite() && !self.unstable(i, j)
    }
    fn any(&self, f: impl Fn(usize, usize) -> bool) -> bool {
        let (nx, ny) = (self.plot.xs.len(), self.plot.ys.len());
        (0..nx).any(|i| (0..ny).any(|j| f(i, j)))
    }
}

/// The finite iso-levels of `plot`, the colour of level `k` and its label text.
struct Levels<'p> {
    values: Vec<f64>,
    unit: &'p str,
}

impl Levels<'_> {
    fn color(&self, k: usize) -> RGBColor {
        if self.values.len() <= 1 {
            viridis(0.4)
        } else {
            viridis(k as f64 / (self.values.len() - 1) as f64)
        }
    }
    fn text(&self, l: f64) -> String {
        format!("{}{}", fmt_num(l), self.unit)
    }
}

#[expect(
    clippy::too_many_lines,
    reason = "draws one map bottom to top (cells, iso-lines, boundary, labels, legend); split, the z-order would be spread over several functions"
)]
pub(super) fn draw_contour(root: &Area, plot: &ContourPlot, st: &Style) -> Result<(), Failure> {
    let (nx, ny) = (plot.xs.len(), plot.ys.len());
    let (gx0, gx1) = (plot.xs[0], plot.xs[nx - 1]);
    let (gy0, gy1) = (plot.ys[0], plot.ys[ny - 1]);
    let levels = Levels {
        values: plot
            .levels
            .iter()
            .copied()
            .filter(|l| l.is_finite())
            .collect(),
        unit: &plot.level_unit,
    };
    let cells = CellClasses { plot };
    let boundary = if let Some(loc) = &plot.located {
        polyline_segments(&loc.boundary)
    } else if plot.stable.is_empty() {
        Vec::new()
    } else {
        let indicator: Vec<Vec<f64>> = plot
            .stable
            .iter()
            .map(|r| r.iter().map(|&s| if s { 1.0 } else { 0.0 }).collect())
            .collect();
        iso_segments(&plot.xs, &plot.ys, &indicator, 0.5)
    };
    let marker = plot
        .marker
        .as_ref()
        .filter(|(x, y, _)| x.is_finite() && y.is_finite());
    let marker_inside =
        marker.is_some_and(|(x, y, _)| (gx0..=gx1).contains(x) && (gy0..=gy1).contains(y));
    let level_segments: Vec<Vec<Segment>> = levels
        .values
        .iter()
        .map(|&l| match &plot.located {
            Some(loc) => loc
                .iso
                .iter()
                .filter(|(v, _)| *v == l)
                .flat_map(|(_, p)| polyline_segments(p))
                .collect(),
            None => iso_segments(&plot.xs, &plot.ys, &plot.z, l),
        })
        .collect();
    let entries = contour_legend(
        plot,
        &levels,
        &level_segments,
        &cells,
        &boundary,
        marker_inside,
        st,
    );

    let (w, _) = root.dim_in_pixel();
    let legend_w = if entries.is_empty() {
        0
    } else {
        let max_w = (f64::from(w) * 0.4) as i32;
        (legend_size(root, &entries, st)?.0 + st.px(12.0)).min(max_w)
    };
    let (map_area, legend_area) = root.split_horizontally(w as i32 - legend_w);

    let frame = Frame {
        title: &plot.title,
        x_label: &plot.x_label,
        y_label: &plot.y_label,
        margin_right_px: 16.0,
        y_area: y_label_area(root, st, (gy0, gy1), false, &plot.y_label)?,
    };
    let mut chart = build_chart(&map_area, &frame, gx0..gx1, gy0..gy1, st)?;

    // Shading first, so that the grid lines stay visible on top of it.
    shade_cells(&mut chart, plot, &cells)?;
    let (x_span, y_span) = (gx1 - gx0, gy1 - gy0);
    let fx = |v: &f64| fmt_tick(*v, x_span);
    let fy = |v: &f64| fmt_tick(*v, y_span);
    draw_mesh(&mut chart, &frame, (&fx, &fy), Grid::Coarse, st)?;

    let lw = st.px(2.0).max(1) as u32;
    if let Some(loc) = &plot.located {
        draw_jumps(&mut chart, loc, st)?;
    }
    // Iso-lines.
    for (k, segs) in level_segments.iter().enumerate() {
        let style = levels.color(k).stroke_width(lw);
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
        for run in clip_polyline(&s.points, (gx0, gy0, gx1, gy1)) {
            chart.draw_series(DashedLineSeries::new(run, st.px(10.0), st.px(6.0), style))?;
        }
    }

    let pa = chart.plotting_area();
    let (bx, by) = pa.get_base_pixel();
    let (pw, ph) = pa.dim_in_pixel();
    let frame = (
        f64::from(bx),
        f64::from(by),
        f64::from(bx + pw as i32),
        f64::from(by + ph as i32),
    );
    let marker_px = marker
        .filter(|_| marker_inside)
        .map(|(x, y, _)| chart.backend_coord(&(*x, *y)));
    let labels = place_level_labels(root, &chart, &levels, &level_segments, marker_px, frame, st)?;
    for (text, c, size, color) in &labels {
        draw_boxed_text(root, text, *c, *size, *color, st)?;
    }
    // Marker on top, with its label beside it.
    if let (Some(m), Some((_, _, label))) = (marker_px, marker) {
        draw_marker(root, m, st)?;
        draw_marker_label(root, m, label, frame, st)?;
    }
    if !entries.is_empty() {
        let (_, ly) = legend_area.get_base_pixel();
        draw_legend(&legend_area, (st.px(4.0), by - ly), &entries, st, false)?;
    }
    Ok(())
}

/// The legend of a contour map: one entry per level, the stable/unstable regions, the
/// boundary, undefined values, the marker and the extra curves (only those present).
fn contour_legend(
    plot: &ContourPlot,
    levels: &Levels,
    level_segments: &[Vec<Segment>],
    cells: &CellClasses,
    boundary: &[Segment],
    marker_inside: bool,
    st: &Style,
) -> Vec<LegendEntry> {
    let lw = st.px(2.0).max(1) as u32;
    let line = |color, width, dashed| Swatch::Line {
        color,
        width,
        dashed,
    };
    // Located contours: only the levels that have a line (the others are named by the jump
    // entry, or absent from the map).
    let mut entries: Vec<LegendEntry> = levels
        .values
        .iter()
        .enumerate()
        .filter(|(k, _)| plot.located.is_none() || !level_segments[*k].is_empty())
        .map(|(k, &l)| LegendEntry {
            label: format!("iso-line {}", levels.text(l)),
            swatch: line(levels.color(k), lw, false),
        })
        .collect();
    let has_stability = !plot.stable.is_empty();
    let mut push = |on: bool, label: &str, swatch: Swatch| {
        if on {
            entries.push(LegendEntry {
                label: label.into(),
                swatch,
            });
        }
    };
    push(
        has_stability && cells.any(|i, j| !cells.unstable(i, j)),
        "stable",
        Swatch::Fill(WHITE),
    );
    push(
        cells.any(|i, j| cells.unstable(i, j)),
        "unstable",
        Swatch::Fill(UNSTABLE_FILL),
    );
    push(
        !boundary.is_empty(),
        "stability boundary",
        line(BLACK, st.px(3.5) as u32, false),
    );
    if let Some(loc) = &plot.located {
        let jumped: Vec<String> = levels
            .values
            .iter()
            .filter(|&&l| loc.jumps.iter().any(|(v, p)| *v == l && !p.is_empty()))
            .map(|&l| levels.text(l))
            .collect();
        push(
            !jumped.is_empty(),
            &format!("jumps past {} (new crossover)", jumped.join(", ")),
            line(JUMP_COLOR, lw, true),
        );
    }
    push(
        cells.any(|i, j| cells.undefined(i, j)),
        "value undefined",
        Swatch::Fill(UNDEFINED_FILL),
    );
    if let Some((x, y, label)) = plot.marker.as_ref() {
        if x.is_finite() && y.is_finite() {
            let label = if label.is_empty() {
                "operating point"
            } else {
                label
            };
            let label = if marker_inside {
                label.to_string()
            } else {
                format!("{label} (outside the map)")
            };
            push(true, &label, Swatch::Marker);
        }
    }
    for (k, s) in plot.extra.iter().enumerate() {
        push(
            !s.label.is_empty(),
            &s.label,
            line(EXTRA_PALETTE[k % EXTRA_PALETTE.len()], lw, true),
        );
    }
    entries
}

/// Shades the unstable (red) and undefined (grey) cells, one rectangle per run of equal cells
/// in a column.
fn shade_cells(
    chart: &mut MapChart,
    plot: &ContourPlot,
    cells: &CellClasses,
) -> Result<(), Failure> {
    let (nx, ny) = (plot.xs.len(), plot.ys.len());
    for i in 0..nx {
        let (xa, xb) = cell_extent(&plot.xs, i);
        let mut j = 0;
        while j < ny {
            let class = (cells.unstable(i, j), cells.undefined(i, j));
            let start = j;
            while j < ny && (cells.unstable(i, j), cells.undefined(i, j)) == class {
                j += 1;
            }
            let fill = match class {
                // Located contours shade the unstable region with their own polygons.
                (true, _) if plot.located.is_some() => continue,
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
    if let Some(loc) = &plot.located {
        chart.draw_series(
            loc.unstable
                .iter()
                .map(|p| Polygon::new(p.clone(), UNSTABLE_FILL.filled())),
        )?;
    }
    Ok(())
}

/// Colour of the lines where a field jumps past a level.
const JUMP_COLOR: RGBColor = RGBColor(90, 90, 90);

/// The consecutive segments of `lines`.
fn polyline_segments(lines: &[super::Polyline]) -> Vec<Segment> {
    lines
        .iter()
        .flat_map(|l| l.windows(2).map(|w| (w[0], w[1])))
        .collect()
}

/// The located contours' jump lines, dotted (one line per polyline; the levels' jumps often
/// coincide, a field skipping several levels at once).
fn draw_jumps(
    chart: &mut MapChart,
    loc: &super::LocatedContours,
    st: &Style,
) -> Result<(), Failure> {
    let style = JUMP_COLOR.stroke_width(st.px(2.0).max(1) as u32);
    for (_, lines) in &loc.jumps {
        for l in lines {
            chart.draw_series(DashedLineSeries::new(
                l.clone(),
                st.px(3.0),
                st.px(4.0),
                style,
            ))?;
        }
    }
    Ok(())
}

/// Level labels: one per connected iso-line long enough to carry it, placed inside the plot
/// `frame` (pixels: x0, y0, x1, y1) where it overlaps the fewest labels already placed (and the
/// marker at `marker_px`).
fn place_level_labels(
    root: &Area,
    chart: &MapChart,
    levels: &Levels,
    level_segments: &[Vec<Segment>],
    marker_px: Option<(i32, i32)>,
    (px0, py0, px1, py1): (f64, f64, f64, f64),
    st: &Style,
) -> Result<Vec<PendingLabel>, Failure> {
    let label_font = st.font(LABEL_PX);
    let label_pad = st.px(3.0);
    let mut placed: Vec<LabelBox> = Vec::new();
    if let Some(m) = marker_px {
        let r = f64::from(st.px(10.0));
        placed.push(LabelBox {
            c: (f64::from(m.0), f64::from(m.1)),
            half: (r, r),
        });
    }
    let to_px = |p: &(f64, f64)| {
        let q = chart.backend_coord(p);
        (f64::from(q.0), f64::from(q.1))
    };
    let mut labels: Vec<PendingLabel> = Vec::new();
    for (k, segs) in level_segments.iter().enumerate() {
        let text = levels.text(levels.values[k]);
        let (tw, th) = root.estimate_text_size(&text, &label_font)?;
        let size = (tw as i32 + 2 * label_pad, th as i32 + 2 * label_pad);
        let half = (f64::from(size.0) / 2.0, f64::from(size.1) / 2.0);
        // Each connected line: its length in pixels and its segments' midpoints.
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
        let fits = |c: &(f64, f64)| {
            c.0 - half.0 >= px0 + 2.0
                && c.0 + half.0 <= px1 - 2.0
                && c.1 - half.1 >= py0 + 2.0
                && c.1 + half.1 <= py1 - 2.0
        };
        let mut labelled = false;
        for (len, mids) in comps {
            if len < 2.5 * f64::from(size.0) {
                continue;
            }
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
                        levels.color(k),
                    ));
                    labelled = true;
                }
            }
        }
    }
    Ok(labels)
}

/// The marker's label in a box beside the marker at pixel `m` (to its left near the right edge
/// of `frame`, below it near the top).
fn draw_marker_label(
    root: &Area,
    m: (i32, i32),
    label: &str,
    (_, py0, px1, _): (f64, f64, f64, f64),
    st: &Style,
) -> Result<(), Failure> {
    if label.is_empty() {
        return Ok(());
    }
    let label_pad = st.px(3.0);
    let (tw, th) = root.estimate_text_size(label, &st.font(LABEL_PX))?;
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
    draw_boxed_text(root, label, (cx, cy), size, BLACK, st)
}
