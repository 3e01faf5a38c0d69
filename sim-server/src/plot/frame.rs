//! The frame every chart shares: a title, axes with ticks and labels in the embedded font, and
//! (for top views) ranges widened so that a metre spans as many pixels on both axes.

use super::picture::{px, text, Area};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

pub type Chart<'a> =
    ChartContext<'a, BitMapBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Font sizes in output pixels.
pub const TITLE_SIZE: u32 = 24;
pub const LABEL_SIZE: u32 = 19;
pub const TICK_SIZE: u32 = 17;
/// Space around the plot area, in output pixels: the outer margin and the room for the tick
/// labels and axis descriptions left of and below it.
const MARGIN: u32 = 14;
const Y_LABEL_AREA: u32 = 70;
const X_LABEL_AREA: u32 = 52;
/// The strip the title is centred in, above the chart.
pub const TITLE_H: u32 = 40;

pub struct Axes<'s> {
    pub title: &'s str,
    pub x_label: &'s str,
    pub y_label: &'s str,
    pub x: (f64, f64),
    pub y: (f64, f64),
    /// Widen the tighter range about its centre so circles look round.
    pub equal_aspect: bool,
}

/// The output height that shows `x × y` at equal aspect in a chart `width` wide (legend
/// panel excluded), clamped to `[min_h, max_h]`.
pub fn equal_aspect_height(
    width: u32,
    x: (f64, f64),
    y: (f64, f64),
    (min_h, max_h): (u32, u32),
) -> u32 {
    let plot_w = width.saturating_sub(2 * MARGIN + Y_LABEL_AREA) as f64;
    let (x, y) = (nonempty(x), nonempty(y));
    let plot_h = plot_w * (y.1 - y.0) / (x.1 - x.0);
    ((plot_h + (2 * MARGIN + X_LABEL_AREA + TITLE_H) as f64).round() as u32).clamp(min_h, max_h)
}

/// Draws the title and the axes on `area` and returns the chart, ready for data.
pub fn draw_axes<'a>(
    area: &Area<'a>,
    axes: &Axes<'_>,
) -> Result<Chart<'a>, Box<dyn std::error::Error>> {
    let (title_strip, area) = area.split_vertically(px(TITLE_H));
    let centre = (
        (title_strip.dim_in_pixel().0 / 2) as i32,
        px(TITLE_H / 2) as i32,
    );
    title_strip.draw(&Text::new(
        axes.title,
        centre,
        text(TITLE_SIZE).pos(Pos::new(HPos::Center, VPos::Center)),
    ))?;
    let (mut x, mut y) = (nonempty(axes.x), nonempty(axes.y));
    if axes.equal_aspect {
        let (w, h) = area.dim_in_pixel();
        let plot = (
            w.saturating_sub(px(2 * MARGIN + Y_LABEL_AREA)) as f64,
            h.saturating_sub(px(2 * MARGIN + X_LABEL_AREA)) as f64,
        );
        let per_px = ((x.1 - x.0) / plot.0).max((y.1 - y.0) / plot.1);
        let widen = |(lo, hi): (f64, f64), n: f64| {
            ((lo + hi - per_px * n) / 2.0, (lo + hi + per_px * n) / 2.0)
        };
        (x, y) = (widen(x, plot.0), widen(y, plot.1));
    }
    let mut chart = ChartBuilder::on(&area)
        .margin(px(MARGIN))
        .x_label_area_size(px(X_LABEL_AREA))
        .y_label_area_size(px(Y_LABEL_AREA))
        .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
    chart
        .configure_mesh()
        .x_desc(axes.x_label)
        .y_desc(axes.y_label)
        .axis_desc_style(text(LABEL_SIZE))
        .label_style(text(TICK_SIZE))
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .set_all_tick_mark_size(px(5))
        .axis_style(ShapeStyle::from(RGBColor(60, 60, 60)).stroke_width(px(1)))
        .bold_line_style(RGBColor(232, 232, 232).stroke_width(px(1)))
        .light_line_style(TRANSPARENT)
        .draw()?;
    Ok(chart)
}

/// A tick value without a trailing `.0` where it is whole and never as `-0`.
fn tick_label(v: f64) -> String {
    let v = if v == 0.0 { 0.0 } else { v };
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// A degenerate or reversed range would divide by zero: give it some width.
fn nonempty((lo, hi): (f64, f64)) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else {
        let pad = if lo.abs() > 0.0 { lo.abs() * 0.1 } else { 1.0 };
        (lo.min(hi) - pad, lo.max(hi) + pad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_drop_trailing_zeros_and_negative_zero() {
        assert_eq!(tick_label(1.0), "1");
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(-0.0), "0");
        assert_eq!(tick_label(-1e-9), "0");
        assert_eq!(tick_label(-1.5), "-1.5");
    }

    #[test]
    fn an_empty_range_gets_a_width() {
        assert_eq!(nonempty((0.0, 0.0)), (-1.0, 1.0));
        let (lo, hi) = nonempty((2.0, 2.0));
        assert!(lo < 2.0 && hi > 2.0);
    }
}
