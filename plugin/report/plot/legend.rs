//! Legends (line and contour plots) and the operating-point marker.

use super::style::{Style, LEGEND_PX, MARKER_FILL};
use super::{
    Area, Circle, DashedPathElement, Failure, HPos, PathElement, Pos, RGBColor, Rectangle, Text,
    VPos, BLACK, WHITE,
};
use plotters::style::Color;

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
