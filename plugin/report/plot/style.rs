//! Figure style: font sizes scaled with the figure width, palettes, grid colours, number formatting.

use super::{RGBColor, TextStyle, BLACK, FONT_FAMILY};
use plotters::style::IntoFont;

/// Font sizes and line widths, scaled with the figure width.
pub(super) struct Style {
    pub(super) scale: f64,
}

/// Base font sizes in pixels at 900 px width.
pub(super) const TITLE_PX: f64 = 22.0;
pub(super) const DESC_PX: f64 = 18.0;
pub(super) const TICK_PX: f64 = 15.0;
pub(super) const LEGEND_PX: f64 = 15.0;
pub(super) const LABEL_PX: f64 = 15.0;

impl Style {
    pub(super) fn new(width: u32) -> Self {
        Self {
            scale: (f64::from(width) / 900.0).clamp(1.0, 4.0),
        }
    }

    /// `base` pixels at 900 px width, scaled.
    pub(super) fn px(&self, base: f64) -> i32 {
        (base * self.scale).round() as i32
    }

    pub(super) fn font(&self, base_px: f64) -> TextStyle<'static> {
        (FONT_FAMILY, base_px * self.scale)
            .into_font()
            .color(&BLACK)
    }
}

/// The "tab10" palette.
pub(super) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

pub(super) fn palette(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// Colours for the `extra` curves of a contour plot (distinct from the viridis iso-lines).
pub(super) const EXTRA_PALETTE: [RGBColor; 5] = [
    RGBColor(214, 39, 40),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

/// Viridis from 0 to 0.85 (the yellow end is too pale on white), `t ∈ [0, 1]`.
pub(super) fn viridis(t: f64) -> RGBColor {
    const ANCHORS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (53.0, 183.0, 121.0),
        (144.0, 215.0, 67.0),
    ];
    let s = t.clamp(0.0, 1.0) * (ANCHORS.len() - 1) as f64;
    let k = (s.floor() as usize).min(ANCHORS.len() - 2);
    let f = s - k as f64;
    let (a, b) = (ANCHORS[k], ANCHORS[k + 1]);
    let lerp = |u: f64, v: f64| (u + f * (v - u)).round() as u8;
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

pub(super) const UNSTABLE_FILL: RGBColor = RGBColor(252, 214, 210);
pub(super) const UNDEFINED_FILL: RGBColor = RGBColor(226, 226, 226);
pub(super) const MARKER_FILL: RGBColor = RGBColor(255, 196, 0);
pub(super) const GRID_LIGHT: RGBColor = RGBColor(242, 242, 242);
pub(super) const GRID_BOLD: RGBColor = RGBColor(210, 210, 210);

// ---------------------------------------------------------------------------------------------
// Number formatting
// ---------------------------------------------------------------------------------------------

pub(super) fn trim_decimal(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// A number with about four significant digits, plain for `1e-3 ≤ |v| < 1e6`, else `1.5e-4`.
pub(super) fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e6).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
        trim_decimal(&format!("{v:.decimals$}")).to_string()
    } else {
        sci(v, 3)
    }
}

pub(super) fn sci(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$e}");
    match s.split_once('e') {
        Some((m, e)) => format!("{}e{e}", trim_decimal(m)),
        None => s,
    }
}

/// A tick label on a linear axis spanning `span`: as many decimals as the tick spacing needs
/// (ticks are at least `span / 10` apart), tiny round-off values shown as `0`.
pub(super) fn fmt_tick(v: f64, span: f64) -> String {
    if !(span.is_finite() && span > 0.0) {
        return fmt_num(v);
    }
    if v.abs() <= span * 1e-9 {
        return "0".into();
    }
    let step_exp = (span / 10.0).log10().floor() as i32;
    let a = v.abs();
    if (1e-3..1e6).contains(&a) {
        let decimals = (-step_exp).clamp(0, 12) as usize;
        trim_decimal(&format!("{v:.decimals$}")).to_string()
    } else {
        let decimals = (a.log10().floor() as i32 - step_exp).clamp(0, 8) as usize;
        sci(v, decimals)
    }
}

// ---------------------------------------------------------------------------------------------
// Line plots
// ---------------------------------------------------------------------------------------------
