//! A figure: a [`Canvas`] with a data→pixel mapping, axes with numeric ticks, a title, axis
//! labels and a legend. Data drawing is clipped to the plot area; the decorations are drawn
//! last, by [`Figure::render`], so they stay on top.

use super::canvas::{Canvas, PixelRect, Rgb, BLACK, WHITE};
use super::font;
use std::io;
use std::path::Path;

/// Space around the plot area, in pixels (room for ticks, labels and the title).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margins {
    pub left: u32,
    pub right: u32,
    pub top: u32,
    pub bottom: u32,
}

impl Default for Margins {
    fn default() -> Self {
        Self { left: 100, right: 24, top: 44, bottom: 64 }
    }
}

/// Point markers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Marker {
    Cross,
    Dot,
    Circle,
}

/// What a legend entry shows next to its label.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Swatch {
    Line,
    ThickLine,
    Dashed,
    Marker(Marker),
    /// A filled square of the given opacity.
    Patch(f64),
}

#[derive(Clone, Debug, PartialEq)]
struct LegendEntry {
    label: String,
    color: Rgb,
    swatch: Swatch,
}

/// Line width of data curves, in pixels.
pub const LINE_WIDTH: f64 = 2.0;
/// Integer scale of the 5×7 font for titles, labels and ticks.
const TEXT_SCALE: u32 = 2;
const AXIS_GREY: Rgb = [60, 60, 60];

pub struct Figure {
    canvas: Canvas,
    area: PixelRect,
    x: (f64, f64),
    y: (f64, f64),
    title: String,
    x_label: String,
    y_label: String,
    legend: Vec<LegendEntry>,
}

impl Figure {
    /// A white `width × height` figure showing `x_range × y_range` with default margins.
    pub fn new(width: u32, height: u32, x_range: (f64, f64), y_range: (f64, f64)) -> Self {
        let mut fig = Self {
            canvas: Canvas::new(width, height, WHITE),
            area: PixelRect { left: 0.0, top: 0.0, right: width as f64, bottom: height as f64 },
            x: widen_if_empty(x_range),
            y: widen_if_empty(y_range),
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            legend: Vec::new(),
        };
        fig.set_margins(Margins::default());
        fig
    }

    pub fn margins(mut self, m: Margins) -> Self {
        self.set_margins(m);
        self
    }

    fn set_margins(&mut self, m: Margins) {
        let (w, h) = (self.canvas.width() as f64, self.canvas.height() as f64);
        self.area = PixelRect {
            left: m.left as f64,
            top: m.top as f64,
            right: (w - m.right as f64).max(m.left as f64 + 1.0),
            bottom: (h - m.bottom as f64).max(m.top as f64 + 1.0),
        };
        self.canvas.set_clip(Some(self.area));
    }

    /// Widens the tighter range (about its centre) so one data unit spans the same number of
    /// pixels on both axes: circles look round. Call after [`Figure::margins`].
    pub fn equal_aspect(mut self) -> Self {
        let per_px = ((self.x.1 - self.x.0) / self.area.width()).max((self.y.1 - self.y.0) / self.area.height());
        let widen = |(lo, hi): (f64, f64), px: f64| {
            let (mid, half) = ((lo + hi) / 2.0, per_px * px / 2.0);
            (mid - half, mid + half)
        };
        self.x = widen(self.x, self.area.width());
        self.y = widen(self.y, self.area.height());
        self
    }

    /// The image height that shows `x_range × y_range` at equal aspect in a figure `width`
    /// wide with default margins, clamped to `[min_h, max_h]`.
    pub fn equal_aspect_height(width: u32, x_range: (f64, f64), y_range: (f64, f64), min_h: u32, max_h: u32) -> u32 {
        let m = Margins::default();
        let plot_w = width.saturating_sub(m.left + m.right) as f64;
        let (x, y) = (widen_if_empty(x_range), widen_if_empty(y_range));
        let plot_h = plot_w * (y.1 - y.0) / (x.1 - x.0);
        ((plot_h + (m.top + m.bottom) as f64).round() as u32).clamp(min_h, max_h)
    }

    pub fn title(mut self, title: &str) -> Self {
        self.title = title.to_string();
        self
    }

    pub fn x_label(mut self, label: &str) -> Self {
        self.x_label = label.to_string();
        self
    }

    pub fn y_label(mut self, label: &str) -> Self {
        self.y_label = label.to_string();
        self
    }

    pub fn x_range(&self) -> (f64, f64) {
        self.x
    }

    pub fn y_range(&self) -> (f64, f64) {
        self.y
    }

    /// The plot area in pixels.
    pub fn area(&self) -> PixelRect {
        self.area
    }

    /// Data → continuous pixel coordinates (y up in data, down in pixels).
    pub fn to_pixel(&self, (x, y): (f64, f64)) -> (f64, f64) {
        let a = &self.area;
        (
            a.left + (x - self.x.0) / (self.x.1 - self.x.0) * a.width(),
            a.bottom - (y - self.y.0) / (self.y.1 - self.y.0) * a.height(),
        )
    }

    /// Continuous pixel → data coordinates.
    pub fn to_data(&self, (px, py): (f64, f64)) -> (f64, f64) {
        let a = &self.area;
        (
            self.x.0 + (px - a.left) / a.width() * (self.x.1 - self.x.0),
            self.y.0 + (a.bottom - py) / a.height() * (self.y.1 - self.y.0),
        )
    }

    fn pixels(&self, points: &[(f64, f64)]) -> Vec<(f64, f64)> {
        points.iter().map(|&p| self.to_pixel(p)).collect()
    }

    pub fn polyline(&mut self, points: &[(f64, f64)], width: f64, color: Rgb) {
        let px = self.pixels(points);
        self.canvas.polyline(&px, width, color);
    }

    pub fn dashed(&mut self, points: &[(f64, f64)], width: f64, color: Rgb) {
        let px = self.pixels(points);
        self.canvas.dashed_polyline(&px, width, 9.0, 6.0, color);
    }

    /// A marker of `size` pixels (its full extent) centred on data point `p`.
    pub fn marker(&mut self, p: (f64, f64), marker: Marker, size: f64, color: Rgb) {
        let c = self.to_pixel(p);
        draw_marker(&mut self.canvas, c, marker, size, color);
    }

    /// An arrow from `from` to `to` (data), with a head of `head` pixels.
    pub fn arrow(&mut self, from: (f64, f64), to: (f64, f64), head: f64, width: f64, color: Rgb) {
        let (a, b) = (self.to_pixel(from), self.to_pixel(to));
        draw_arrow(&mut self.canvas, a, b, head, width, color);
    }

    /// An arrow of fixed `length` pixels centred on `at`, pointing along the data-space
    /// direction `dir`: a vector-field glyph that shows direction whatever the magnitude.
    pub fn arrow_along(&mut self, at: (f64, f64), dir: (f64, f64), length: f64, color: Rgb) {
        let c = self.to_pixel(at);
        let (dx, dy) = (dir.0 / (self.x.1 - self.x.0) * self.area.width(), -dir.1 / (self.y.1 - self.y.0) * self.area.height());
        let n = dx.hypot(dy);
        if n == 0.0 || !n.is_finite() {
            return;
        }
        let (hx, hy) = (dx / n * length / 2.0, dy / n * length / 2.0);
        draw_arrow(&mut self.canvas, (c.0 - hx, c.1 - hy), (c.0 + hx, c.1 + hy), length * 0.4, 1.5, color);
    }

    /// Shades the part of the plot area where `inside(x, y)` holds (data coordinates).
    pub fn fill_where(&mut self, color: Rgb, alpha: f64, inside: impl Fn(f64, f64) -> bool) {
        let a = self.area;
        let (x, y) = (self.x, self.y);
        let to_data = |px: f64, py: f64| {
            (x.0 + (px - a.left) / a.width() * (x.1 - x.0), y.0 + (a.bottom - py) / a.height() * (y.1 - y.0))
        };
        self.canvas.fill_where(color, alpha, |px, py| {
            let (dx, dy) = to_data(px, py);
            inside(dx, dy)
        });
    }

    pub fn fill_polygon(&mut self, points: &[(f64, f64)], color: Rgb, alpha: f64) {
        let px = self.pixels(points);
        self.canvas.fill_polygon(&px, color, alpha);
    }

    /// Adds a legend entry (drawn in the top-right corner of the plot area by `render`).
    pub fn legend(&mut self, label: &str, color: Rgb, swatch: Swatch) {
        self.legend.push(LegendEntry { label: label.to_string(), color, swatch });
    }

    /// Draws frame, ticks, labels, title and legend, and returns the finished canvas.
    pub fn render(mut self) -> Canvas {
        self.canvas.set_clip(None);
        self.draw_axes();
        self.draw_titles();
        self.draw_legend();
        self.canvas
    }

    pub fn save_png(self, path: &Path) -> io::Result<()> {
        self.render().save_png(path)
    }

    fn draw_axes(&mut self) {
        let a = self.area;
        let corners = [(a.left, a.top), (a.right, a.top), (a.right, a.bottom), (a.left, a.bottom), (a.left, a.top)];
        self.canvas.polyline(&corners, 1.5, AXIS_GREY);
        let s = TEXT_SCALE;
        let th = font::text_height(s) as f64;
        for (value, label) in ticks(self.x) {
            let (px, _) = self.to_pixel((value, self.y.0));
            self.canvas.line((px, a.bottom), (px, a.bottom + 6.0), 1.5, AXIS_GREY);
            let w = font::text_width(&label, s) as f64;
            self.canvas.text(px - w / 2.0, a.bottom + 10.0, &label, s, BLACK);
        }
        for (value, label) in ticks(self.y) {
            let (_, py) = self.to_pixel((self.x.0, value));
            self.canvas.line((a.left - 6.0, py), (a.left, py), 1.5, AXIS_GREY);
            let w = font::text_width(&label, s) as f64;
            self.canvas.text(a.left - 10.0 - w, py - th / 2.0, &label, s, BLACK);
        }
    }

    fn draw_titles(&mut self) {
        let a = self.area;
        let s = TEXT_SCALE;
        let th = font::text_height(s) as f64;
        let centre_x = (a.left + a.right) / 2.0;
        let w = font::text_width(&self.title, s) as f64;
        self.canvas.text(centre_x - w / 2.0, (a.top - th) / 2.0, &self.title, s, BLACK);
        let w = font::text_width(&self.x_label, s) as f64;
        self.canvas.text(centre_x - w / 2.0, a.bottom + 16.0 + th, &self.x_label, s, BLACK);
        // Left of the widest tick label, as far right as fits, so the two never overlap.
        let widest_tick = ticks(self.y).iter().map(|(_, l)| font::text_width(l, s)).max().unwrap_or(0) as f64;
        let x = (a.left - 18.0 - widest_tick - th).max(2.0);
        let w = font::text_width(&self.y_label, s) as f64;
        self.canvas.text_up(x, (a.top + a.bottom) / 2.0 + w / 2.0, &self.y_label, s, BLACK);
    }

    fn draw_legend(&mut self) {
        if self.legend.is_empty() {
            return;
        }
        let s = TEXT_SCALE;
        let (row_h, swatch_w, pad) = (font::text_height(s) as f64 + 8.0, 28.0, 8.0);
        let label_w = self.legend.iter().map(|e| font::text_width(&e.label, s)).max().unwrap_or(0) as f64;
        let (w, h) = (pad * 3.0 + swatch_w + label_w, pad * 2.0 + row_h * self.legend.len() as f64 - 8.0);
        let (x0, y0) = (self.area.right - w - 8.0, self.area.top + 8.0);
        let frame = [(x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h)];
        self.canvas.fill_polygon(&frame, WHITE, 0.85);
        let mut closed = frame.to_vec();
        closed.push(frame[0]);
        self.canvas.polyline(&closed, 1.0, [150, 150, 150]);
        for (i, e) in self.legend.iter().enumerate() {
            let top = y0 + pad + row_h * i as f64;
            let mid = top + font::text_height(s) as f64 / 2.0;
            let (sx0, sx1) = (x0 + pad, x0 + pad + swatch_w);
            let c = &mut self.canvas;
            match e.swatch {
                Swatch::Line => c.line((sx0, mid), (sx1, mid), LINE_WIDTH, e.color),
                Swatch::ThickLine => c.line((sx0, mid), (sx1, mid), 6.0, e.color),
                Swatch::Dashed => c.dashed_polyline(&[(sx0, mid), (sx1, mid)], LINE_WIDTH, 9.0, 6.0, e.color),
                Swatch::Marker(m) => draw_marker(c, ((sx0 + sx1) / 2.0, mid), m, 12.0, e.color),
                Swatch::Patch(alpha) => {
                    c.fill_polygon(&[(sx0, top), (sx1, top), (sx1, top + 14.0), (sx0, top + 14.0)], e.color, alpha)
                }
            }
            c.text(sx1 + pad, top, &e.label, s, BLACK);
        }
    }
}

/// A pixel-space arrow from `a` to `b` with a filled triangular head `head` pixels long.
fn draw_arrow(canvas: &mut Canvas, a: (f64, f64), b: (f64, f64), head: f64, width: f64, color: Rgb) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = dx.hypot(dy);
    if len == 0.0 || !len.is_finite() {
        return;
    }
    let (ux, uy) = (dx / len, dy / len);
    let back = (b.0 - ux * head, b.1 - uy * head);
    let (nx, ny) = (-uy * head * 0.5, ux * head * 0.5);
    canvas.line(a, back, width, color);
    canvas.fill_polygon(&[b, (back.0 + nx, back.1 + ny), (back.0 - nx, back.1 - ny)], color, 1.0);
}

fn draw_marker(canvas: &mut Canvas, c: (f64, f64), marker: Marker, size: f64, color: Rgb) {
    let h = size / 2.0;
    match marker {
        Marker::Cross => {
            canvas.line((c.0 - h, c.1 - h), (c.0 + h, c.1 + h), 3.0, color);
            canvas.line((c.0 - h, c.1 + h), (c.0 + h, c.1 - h), 3.0, color);
        }
        Marker::Dot => canvas.disc(c, h, color, 1.0),
        Marker::Circle => canvas.ring(c, h, 2.0, color),
    }
}

/// A degenerate or reversed range would divide by zero: give it some width.
fn widen_if_empty((lo, hi): (f64, f64)) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else {
        let pad = if lo.abs() > 0.0 { lo.abs() * 0.1 } else { 1.0 };
        (lo.min(hi) - pad, lo.max(hi) + pad)
    }
}

/// "Nice" tick values (steps of 1, 2 or 5 × 10ⁿ, about six of them) inside `range`, with labels
/// printed to just enough decimals.
pub fn ticks((lo, hi): (f64, f64)) -> Vec<(f64, String)> {
    let raw = (hi - lo) / 6.0;
    if !(raw > 0.0 && raw.is_finite()) {
        return Vec::new();
    }
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * mag).find(|&s| s >= raw).unwrap_or(10.0 * mag);
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last)
        .map(|i| {
            let v = i as f64 * step;
            let label = format!("{v:.decimals$}");
            let label = if label.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') { label.replace('-', "") } else { label };
            (v, label)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_numbers_inside_the_range_without_negative_zero() {
        let t = ticks((-1.05, 1.05));
        let labels: Vec<&str> = t.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, ["-1.0", "-0.5", "0.0", "0.5", "1.0"]);
        let t = ticks((0.0, 37.0));
        assert_eq!(t.first().unwrap().1, "0");
        assert!(t.iter().all(|(v, _)| (0.0..=37.0).contains(v)));
    }

    #[test]
    fn pixel_mapping_round_trips_and_puts_y_up() {
        let fig = Figure::new(400, 300, (0.0, 10.0), (-1.0, 1.0));
        let p = fig.to_pixel((2.5, 0.5));
        let back = fig.to_data(p);
        assert!((back.0 - 2.5).abs() < 1e-12 && (back.1 - 0.5).abs() < 1e-12);
        assert!(fig.to_pixel((0.0, 1.0)).1 < fig.to_pixel((0.0, -1.0)).1);
    }

    #[test]
    fn equal_aspect_gives_the_same_scale_on_both_axes() {
        let fig = Figure::new(800, 500, (0.0, 4.0), (0.0, 1.0)).equal_aspect();
        let (a, b) = (fig.to_pixel((0.0, 0.0)), fig.to_pixel((1.0, 1.0)));
        assert!(((b.0 - a.0) - (a.1 - b.1)).abs() < 1e-9);
        assert!(fig.x_range().0 <= 0.0 && fig.x_range().1 >= 4.0 && fig.y_range().1 - fig.y_range().0 >= 1.0);
    }
}
