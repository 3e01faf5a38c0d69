//! The legend, drawn in a panel right of the chart so that it never covers the data.

use super::frame::LABEL_SIZE;
use super::picture::{px, text, Area, DrawResult, SUPERSAMPLE};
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

const SWATCH_W: u32 = 34;
const ROW_H: u32 = 30;
const PAD: u32 = 12;

/// The output width of a panel that fits every label.
pub fn panel_width(area: &Area<'_>, entries: &[Entry]) -> u32 {
    let widest = entries
        .iter()
        .map(|e| {
            area.estimate_text_size(&e.label, &text(LABEL_SIZE))
                .map_or(0, |s| s.0)
        })
        .max()
        .unwrap_or(0);
    widest / SUPERSAMPLE + SWATCH_W + 3 * PAD
}

/// Splits a panel for `entries` off the right of `area`, draws them there and returns the rest.
pub fn split_off<'a>(
    area: &Area<'a>,
    entries: &[Entry],
) -> Result<Area<'a>, Box<dyn std::error::Error>> {
    if entries.is_empty() {
        return Ok(area.clone());
    }
    let (w, _) = area.dim_in_pixel();
    let (chart, panel) = area.split_horizontally(w.saturating_sub(px(panel_width(area, entries))));
    draw(&panel, entries)?;
    Ok(chart)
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
