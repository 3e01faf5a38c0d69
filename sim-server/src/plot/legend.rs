//! The legend, drawn in a panel right of the chart so that it never covers the data, with a
//! colour bar below the entries for a chart coloured by a value.

use super::frame::LABEL_SIZE;
use super::picture::{px, rgb, text, Area, DrawResult, SUPERSAMPLE};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// What a legend entry shows before its label.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Swatch {
    /// A line of this width (output pixels).
    Line(u32),
    Dashed,
    Cross,
    Patch,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    pub label: String,
    pub colour: RGBColor,
    pub swatch: Swatch,
}

pub fn entry(label: &str, colour: RGBColor, swatch: Swatch) -> Entry {
    Entry {
        label: label.to_string(),
        colour,
        swatch,
    }
}

/// The scale of a chart coloured by a value: `colour(t)` for `t` in [0, 1] shows the value
/// `lo + t·(hi − lo)`; drawn as a vertical bar, `lo` at the bottom, with labelled ticks.
pub struct ColourBar<'a> {
    /// What the colours show, with its unit (`speed (m/s)`).
    pub title: &'a str,
    pub lo: f64,
    pub hi: f64,
    pub colour: fn(f64) -> [u8; 3],
}

const SWATCH_W: u32 = 34;
const ROW_H: u32 = 30;
const PAD: u32 = 12;
const BAR_W: u32 = 22;
const BAR_H: u32 = 260;
const BAR_TICKS: u32 = 5;

impl ColourBar<'_> {
    /// The value at each tick, bottom to top.
    fn tick_labels(&self) -> Vec<String> {
        (0..BAR_TICKS)
            .map(|i| {
                let t = f64::from(i) / f64::from(BAR_TICKS - 1);
                format!("{:.3}", self.lo + t * (self.hi - self.lo))
            })
            .collect()
    }
}

/// The output width of a panel that fits every label (and the colour bar's).
pub fn panel_width(area: &Area<'_>, entries: &[Entry], bar: Option<&ColourBar<'_>>) -> u32 {
    let width = |label: &str| {
        area.estimate_text_size(label, &text(LABEL_SIZE))
            .map_or(0, |s| s.0)
            / SUPERSAMPLE
    };
    let entries_w = entries.iter().map(|e| width(&e.label)).max().unwrap_or(0) + SWATCH_W;
    let bar_w = bar.map_or(0, |b| {
        let ticks = b.tick_labels().iter().map(|l| width(l)).max().unwrap_or(0) + BAR_W;
        ticks.max(width(b.title).saturating_sub(PAD))
    });
    entries_w.max(bar_w) + 3 * PAD
}

/// Splits a panel for `entries` (and `bar` below them) off the right of `area`, draws them there
/// and returns the rest.
pub fn split_off<'a>(
    area: &Area<'a>,
    entries: &[Entry],
    bar: Option<&ColourBar<'_>>,
) -> Result<Area<'a>, Box<dyn std::error::Error>> {
    if entries.is_empty() && bar.is_none() {
        return Ok(area.clone());
    }
    let (w, _) = area.dim_in_pixel();
    let width = px(panel_width(area, entries, bar));
    let (chart, panel) = area.split_horizontally(w.saturating_sub(width));
    draw(&panel, entries)?;
    if let Some(bar) = bar {
        draw_bar(&panel, 56 + ROW_H * entries.len() as u32, bar)?;
    }
    Ok(chart)
}

/// The colour bar with its title, from `top` (output pixels) down.
fn draw_bar(panel: &Area<'_>, top: u32, bar: &ColourBar<'_>) -> DrawResult {
    let label_style = text(LABEL_SIZE).pos(Pos::new(HPos::Left, VPos::Center));
    panel.draw(&Text::new(
        bar.title.to_string(),
        (px(PAD) as i32, px(top) as i32),
        label_style.clone(),
    ))?;
    let (x0, x1) = (px(PAD) as i32, px(PAD + BAR_W) as i32);
    let (y0, y1) = (
        px(top + ROW_H / 2 + 8) as i32,
        px(top + ROW_H / 2 + 8 + BAR_H) as i32,
    );
    let rows = y1 - y0;
    for r in 0..rows {
        // Row r from the top shows t = 1 at the top down to t = 0 at the bottom.
        let t = 1.0 - f64::from(r) / f64::from(rows - 1);
        panel.draw(&Rectangle::new(
            [(x0, y0 + r), (x1, y0 + r + 1)],
            rgb((bar.colour)(t)).filled(),
        ))?;
    }
    panel.draw(&Rectangle::new(
        [(x0, y0), (x1, y1)],
        BLACK.stroke_width(px(1)),
    ))?;
    let steps = (BAR_TICKS - 1) as i32;
    for (i, label) in bar.tick_labels().into_iter().enumerate() {
        let y = y1 - rows * i as i32 / steps;
        let tick = px(6) as i32;
        panel.draw(&PathElement::new(
            vec![(x1, y), (x1 + tick, y)],
            BLACK.stroke_width(px(1)),
        ))?;
        panel.draw(&Text::new(
            label,
            (x1 + tick + px(4) as i32, y),
            label_style.clone(),
        ))?;
    }
    Ok(())
}

/// The entries, one a row, from the top of `panel` (level with the top of the plot area).
fn draw(panel: &Area<'_>, entries: &[Entry]) -> DrawResult {
    let label_style = text(LABEL_SIZE).pos(Pos::new(HPos::Left, VPos::Center));
    for (i, e) in entries.iter().enumerate() {
        let y = px(56 + ROW_H * i as u32) as i32;
        let (x0, x1) = (px(PAD) as i32, px(PAD + SWATCH_W) as i32);
        let line = |w: u32| ShapeStyle::from(e.colour).stroke_width(px(w));
        match e.swatch {
            Swatch::Line(w) => panel.draw(&PathElement::new(vec![(x0, y), (x1, y)], line(w)))?,
            Swatch::Dashed => {
                let dash = px(SWATCH_W / 3) as i32;
                panel.draw(&PathElement::new(vec![(x0, y), (x0 + dash, y)], line(2)))?;
                panel.draw(&PathElement::new(vec![(x1 - dash, y), (x1, y)], line(2)))?;
            }
            Swatch::Cross => panel.draw(&Cross::new(((x0 + x1) / 2, y), px(6) as i32, line(3)))?,
            Swatch::Patch => {
                let h = px(8) as i32;
                panel.draw(&Rectangle::new(
                    [(x0, y - h), (x1, y + h)],
                    e.colour.filled(),
                ))?
            }
        }
        panel.draw(&Text::new(
            e.label.clone(),
            (x1 + px(PAD) as i32, y),
            label_style.clone(),
        ))?;
    }
    Ok(())
}
