//! Pixel-space drawing over an [`image::RgbImage`]: anti-aliased thick lines, discs, filled
//! polygons and bitmap text, all alpha-blended and clipped to an optional rectangle.
//!
//! Coordinates are continuous pixels: pixel `(i, j)` covers `[i, i+1] × [j, j+1]`, `y` down.

use super::font;
use image::{Rgb as Px, RgbImage};
use std::io;
use std::path::Path;

/// An sRGB colour.
pub type Rgb = [u8; 3];

pub const BLACK: Rgb = [0, 0, 0];
pub const WHITE: Rgb = [255, 255, 255];

/// An axis-aligned rectangle in continuous pixel coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelRect {
    pub left: f64,
    pub top: f64,
    pub right: f64,
    pub bottom: f64,
}

impl PixelRect {
    pub fn width(&self) -> f64 {
        self.right - self.left
    }

    pub fn height(&self) -> f64 {
        self.bottom - self.top
    }

    fn contains_centre(&self, x: i64, y: i64) -> bool {
        let (cx, cy) = (x as f64 + 0.5, y as f64 + 0.5);
        cx >= self.left && cx <= self.right && cy >= self.top && cy <= self.bottom
    }
}

/// A raster with a clip rectangle.
pub struct Canvas {
    img: RgbImage,
    clip: Option<PixelRect>,
}

impl Canvas {
    pub fn new(width: u32, height: u32, background: Rgb) -> Self {
        Self { img: RgbImage::from_pixel(width, height, Px(background)), clip: None }
    }

    pub fn width(&self) -> u32 {
        self.img.width()
    }

    pub fn height(&self) -> u32 {
        self.img.height()
    }

    pub fn image(&self) -> &RgbImage {
        &self.img
    }

    /// Restricts later drawing to `clip` (pixel centres inside it), or lifts the restriction.
    pub fn set_clip(&mut self, clip: Option<PixelRect>) {
        self.clip = clip;
    }

    /// Mixes `color` into pixel `(x, y)` with opacity `alpha` ∈ [0, 1]; ignores pixels outside.
    pub fn blend(&mut self, x: i64, y: i64, color: Rgb, alpha: f64) {
        if x < 0 || y < 0 || x >= self.width() as i64 || y >= self.height() as i64 || alpha <= 0.0 {
            return;
        }
        if self.clip.is_some_and(|c| !c.contains_centre(x, y)) {
            return;
        }
        let a = alpha.min(1.0);
        let px = self.img.get_pixel_mut(x as u32, y as u32);
        for (dst, src) in px.0.iter_mut().zip(color) {
            *dst = (*dst as f64 * (1.0 - a) + src as f64 * a).round() as u8;
        }
    }

    /// Calls `coverage` on every pixel centre of the box `[x0, x1] × [y0, y1]` and blends by the result.
    fn paint(&mut self, (x0, y0, x1, y1): (f64, f64, f64, f64), color: Rgb, alpha: f64, coverage: impl Fn(f64, f64) -> f64) {
        let (w, h) = (self.width() as f64, self.height() as f64);
        let (ix0, iy0) = (x0.max(0.0).floor() as i64, y0.max(0.0).floor() as i64);
        let (ix1, iy1) = (x1.min(w).ceil() as i64, y1.min(h).ceil() as i64);
        for y in iy0..iy1 {
            for x in ix0..ix1 {
                let c = coverage(x as f64 + 0.5, y as f64 + 0.5);
                if c > 0.0 {
                    self.blend(x, y, color, alpha * c);
                }
            }
        }
    }

    /// An anti-aliased segment of `width` pixels with round caps (coverage falls off over one
    /// pixel at the edge of the capsule around the segment).
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), width: f64, color: Rgb) {
        if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
            return;
        }
        let r = width / 2.0 + 0.5;
        let bbox = (a.0.min(b.0) - r, a.1.min(b.1) - r, a.0.max(b.0) + r, a.1.max(b.1) + r);
        self.paint(bbox, color, 1.0, |x, y| (r - distance_to_segment((x, y), a, b)).clamp(0.0, 1.0));
    }

    pub fn polyline(&mut self, points: &[(f64, f64)], width: f64, color: Rgb) {
        for w in points.windows(2) {
            self.line(w[0], w[1], width, color);
        }
    }

    /// A polyline drawn as dashes of `dash` pixels separated by `gap` pixels, measured along it.
    pub fn dashed_polyline(&mut self, points: &[(f64, f64)], width: f64, dash: f64, gap: f64, color: Rgb) {
        let period = dash + gap;
        let mut s = 0.0; // arc length at the start of the current segment
        for w in points.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len = (b.0 - a.0).hypot(b.1 - a.1);
            if !len.is_finite() || len == 0.0 {
                continue;
            }
            let at = |t: f64| (a.0 + (b.0 - a.0) * t / len, a.1 + (b.1 - a.1) * t / len);
            let mut t = 0.0;
            while t < len {
                let phase = (s + t) % period;
                let end = if phase < dash { (t + dash - phase).min(len) } else { (t + period - phase).min(len) };
                if phase < dash {
                    self.line(at(t), at(end), width, color);
                }
                t = end;
            }
            s += len;
        }
    }

    /// An anti-aliased filled disc.
    pub fn disc(&mut self, c: (f64, f64), radius: f64, color: Rgb, alpha: f64) {
        let r = radius + 0.5;
        self.paint((c.0 - r, c.1 - r, c.0 + r, c.1 + r), color, alpha, |x, y| (r - (x - c.0).hypot(y - c.1)).clamp(0.0, 1.0));
    }

    /// An anti-aliased circle outline.
    pub fn ring(&mut self, c: (f64, f64), radius: f64, width: f64, color: Rgb) {
        let r = radius + width / 2.0 + 0.5;
        let half = width / 2.0 + 0.5;
        self.paint((c.0 - r, c.1 - r, c.0 + r, c.1 + r), color, 1.0, |x, y| {
            (half - ((x - c.0).hypot(y - c.1) - radius).abs()).clamp(0.0, 1.0)
        });
    }

    /// Fills the pixels whose centres satisfy `inside` (even–odd polygons, regions, ...).
    pub fn fill_where(&mut self, color: Rgb, alpha: f64, inside: impl Fn(f64, f64) -> bool) {
        let bbox = (0.0, 0.0, self.width() as f64, self.height() as f64);
        self.paint(bbox, color, alpha, |x, y| if inside(x, y) { 1.0 } else { 0.0 });
    }

    /// Fills a polygon (even–odd rule), semi-transparent when `alpha < 1`.
    pub fn fill_polygon(&mut self, points: &[(f64, f64)], color: Rgb, alpha: f64) {
        if points.len() < 3 {
            return;
        }
        let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for &(x, y) in points {
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
        self.paint((x0, y0, x1, y1), color, alpha, |x, y| if point_in_polygon((x, y), points) { 1.0 } else { 0.0 });
    }

    /// Text with its top-left corner at `(x, y)`, integer `scale` pixels per font pixel.
    pub fn text(&mut self, x: f64, y: f64, text: &str, scale: u32, color: Rgb) {
        self.glyphs(text, scale, color, |col, row| (x + col as f64, y + row as f64));
    }

    /// Text rotated a quarter turn anticlockwise (reading upwards), with the bottom-left
    /// corner of its first glyph (as read) at `(x, y)`: the usual y-axis label.
    pub fn text_up(&mut self, x: f64, y: f64, text: &str, scale: u32, color: Rgb) {
        self.glyphs(text, scale, color, |col, row| (x + row as f64, y - col as f64 - scale as f64));
    }

    /// Draws `text` with `place` mapping an unrotated offset (font pixels × scale) to the
    /// top-left image pixel of that font pixel.
    fn glyphs(&mut self, text: &str, scale: u32, color: Rgb, place: impl Fn(u32, u32) -> (f64, f64)) {
        for (i, c) in text.chars().enumerate() {
            for col in 0..font::GLYPH_W {
                for row in 0..font::GLYPH_H {
                    if !font::is_set(c, col, row) {
                        continue;
                    }
                    let (px, py) = place((i as u32 * font::ADVANCE + col) * scale, row * scale);
                    for dy in 0..scale {
                        for dx in 0..scale {
                            self.blend(px.round() as i64 + dx as i64, py.round() as i64 + dy as i64, color, 1.0);
                        }
                    }
                }
            }
        }
    }

    /// Writes the canvas as a PNG file.
    pub fn save_png(&self, path: &Path) -> io::Result<()> {
        self.img.save_with_format(path, image::ImageFormat::Png).map_err(io::Error::other)
    }
}

fn distance_to_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 { (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (p.0 - a.0 - t * dx).hypot(p.1 - a.1 - t * dy)
}

/// Even–odd rule: count crossings of a ray to the right of `p`.
pub fn point_in_polygon(p: (f64, f64), poly: &[(f64, f64)]) -> bool {
    let mut inside = false;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[j]);
        if (a.1 > p.1) != (b.1 > p.1) && p.0 < a.0 + (p.1 - a.1) * (b.0 - a.0) / (b.1 - a.1) {
            inside = !inside;
        }
        j = i;
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thick_line_is_opaque_on_its_axis_and_untouched_far_away() {
        let mut c = Canvas::new(40, 40, WHITE);
        c.line((5.0, 20.5), (35.0, 20.5), 2.0, BLACK);
        assert_eq!(c.image().get_pixel(20, 20).0, BLACK);
        assert_eq!(c.image().get_pixel(20, 25).0, WHITE);
    }

    #[test]
    fn clip_rectangle_protects_pixels_outside_it() {
        let mut c = Canvas::new(20, 20, WHITE);
        c.set_clip(Some(PixelRect { left: 0.0, top: 0.0, right: 10.0, bottom: 20.0 }));
        c.fill_where(BLACK, 1.0, |_, _| true);
        assert_eq!(c.image().get_pixel(5, 5).0, BLACK);
        assert_eq!(c.image().get_pixel(15, 5).0, WHITE);
    }

    #[test]
    fn semi_transparent_polygon_mixes_with_the_background() {
        let mut c = Canvas::new(20, 20, WHITE);
        c.fill_polygon(&[(2.0, 2.0), (18.0, 2.0), (18.0, 18.0), (2.0, 18.0)], BLACK, 0.5);
        let mid = c.image().get_pixel(10, 10).0[0];
        assert!((120..=135).contains(&mid), "{mid}");
        assert_eq!(c.image().get_pixel(0, 0).0, WHITE);
    }

    #[test]
    fn dashes_leave_gaps_along_the_line() {
        let mut c = Canvas::new(60, 10, WHITE);
        c.dashed_polyline(&[(0.0, 5.0), (60.0, 5.0)], 2.0, 10.0, 10.0, BLACK);
        assert_eq!(c.image().get_pixel(5, 4).0, BLACK);
        assert_eq!(c.image().get_pixel(15, 4).0, WHITE);
        assert_eq!(c.image().get_pixel(25, 4).0, BLACK);
    }

    #[test]
    fn upward_text_is_taller_than_wide() {
        let mut c = Canvas::new(40, 80, WHITE);
        c.text_up(10.0, 70.0, "HHHH", 1, BLACK);
        let ink: Vec<(u32, u32)> = c.image().enumerate_pixels().filter(|p| p.2 .0 == BLACK).map(|p| (p.0, p.1)).collect();
        let (xs, ys): (Vec<u32>, Vec<u32>) = ink.into_iter().unzip();
        let span = |v: &[u32]| v.iter().max().unwrap() - v.iter().min().unwrap();
        assert!(span(&ys) > 2 * span(&xs), "x span {}, y span {}", span(&xs), span(&ys));
        assert!(*ys.iter().max().unwrap() < 70);
    }
}
