//! The chart frame shared by line and contour plots: the chart builder (margins, x and y label
//! areas, title) and the mesh (axis descriptions, tick labels and their fonts, grid, axes).

use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::prelude::{BitMapBackend, Cartesian2d, ChartBuilder, ChartContext};
use plotters::style::{Color, TRANSPARENT};

use super::style::{Style, DESC_PX, GRID_BOLD, GRID_LIGHT, TICK_PX, TITLE_PX};
use super::{Area, Failure, BLACK};

/// The grid drawn under a chart's data.
#[derive(Clone, Copy)]
pub(super) enum Grid {
    /// Bold lines at the labelled ticks and up to four light lines between them (line plots).
    Fine,
    /// Translucent bold lines only, to stay readable over a shaded map (contour plots).
    Coarse,
}

/// The texts and sizes around a chart's plotting area.
pub(super) struct Frame<'t> {
    /// Caption above the chart (empty: none).
    pub(super) title: &'t str,
    /// x-axis description (empty: none, and a smaller label area).
    pub(super) x_label: &'t str,
    /// y-axis description.
    pub(super) y_label: &'t str,
    /// Right margin in pixels at 900 px width.
    pub(super) margin_right_px: f64,
    /// Width of the y label area in pixels (see `line::y_label_area`).
    pub(super) y_area: i32,
}

/// A chart on the bitmap backend over coordinates `X × Y`.
pub(super) type Chart<'a, 'b, X, Y> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<X, Y>>;

/// A tick-label formatter.
pub(super) type TickFormat<'f, V> = &'f dyn Fn(&V) -> String;

/// A chart on `area` with the margins, label areas and caption of `frame`, over `x_spec × y_spec`.
pub(super) fn build_chart<'a, 'b, X, Y>(
    area: &'a Area<'b>,
    frame: &Frame,
    x_spec: X,
    y_spec: Y,
    st: &Style,
) -> Result<Chart<'a, 'b, X::CoordDescType, Y::CoordDescType>, Failure>
where
    X: AsRangedCoord,
    Y: AsRangedCoord,
{
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(st.px(8.0))
        .margin_right(st.px(frame.margin_right_px))
        .x_label_area_size(if frame.x_label.is_empty() {
            st.px(32.0)
        } else {
            st.px(56.0)
        })
        .y_label_area_size(frame.y_area);
    if !frame.title.is_empty() {
        builder.caption(frame.title, st.font(TITLE_PX));
    }
    Ok(builder.build_cartesian_2d(x_spec, y_spec)?)
}

/// Draws the mesh of `chart`: axis descriptions of `frame`, tick labels formatted by `fx` and
/// `fy` (10 on x, 8 on y), `grid` and black axes.
pub(super) fn draw_mesh<X, Y>(
    chart: &mut Chart<X, Y>,
    frame: &Frame,
    (fx, fy): (TickFormat<X::ValueType>, TickFormat<Y::ValueType>),
    grid: Grid,
    st: &Style,
) -> Result<(), Failure>
where
    X: Ranged + ValueFormatter<X::ValueType>,
    Y: Ranged + ValueFormatter<Y::ValueType>,
{
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(frame.x_label)
        .y_desc(frame.y_label)
        .label_style(st.font(TICK_PX))
        .axis_desc_style(st.font(DESC_PX))
        .x_label_formatter(fx)
        .y_label_formatter(fy)
        .x_labels(10)
        .y_labels(8)
        .axis_style(BLACK.stroke_width(1));
    match grid {
        Grid::Fine => mesh
            .max_light_lines(4)
            .light_line_style(GRID_LIGHT)
            .bold_line_style(GRID_BOLD),
        Grid::Coarse => mesh
            .light_line_style(TRANSPARENT)
            .bold_line_style(GRID_BOLD.mix(0.6)),
    };
    Ok(mesh.draw()?)
}
