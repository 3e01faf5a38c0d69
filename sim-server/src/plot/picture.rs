//! A picture: a plotters bitmap drawn at [`SUPERSAMPLE`]× and averaged down when written, so that
//! every edge (thick lines, polygons, markers) comes out anti-aliased, with text in the embedded
//! DejaVu Sans (no system font lookup: CI machines have no fonts).

use image::imageops::{resize, FilterType};
use image::RgbImage;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;
use std::io;
use std::path::Path;
use std::sync::Once;

/// Drawing is done at this many pixels per output pixel, in each direction.
pub const SUPERSAMPLE: u32 = 3;

/// The family the embedded font is registered as: plotters' own default, so that every text
/// style, ours or plotters' defaults, finds it.
pub const FONT: &str = "sans-serif";

/// DejaVu Sans 2.37 (Bitstream Vera licence, `assets/fonts/LICENSE-DejaVu.txt`): it has the
/// Greek letters, `≤`, `|` and the subscript letters the figures use.
pub const FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
pub type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Output pixels to drawing pixels.
pub const fn px(n: u32) -> u32 {
    n * SUPERSAMPLE
}

/// A text style of `size` output pixels in the embedded font.
pub fn text(size: u32) -> TextStyle<'static> {
    (FONT, px(size) as f64).into_font().color(&BLACK)
}

fn register_embedded_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            if register_font(FONT, style, FONT_BYTES).is_err() {
                panic!("the embedded font is not a TrueType font");
            }
        }
    });
}

/// Draws a `width × height` picture with `draw` (on a white area [`SUPERSAMPLE`] times larger)
/// and writes it to `path` as PNG.
pub fn write_png(
    path: &Path,
    (width, height): (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> DrawResult,
) -> io::Result<()> {
    register_embedded_font();
    let (w, h) = (px(width), px(height));
    let mut buffer = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
        draw(&root).map_err(|e| io::Error::other(e.to_string()))?;
        root.present()
            .map_err(|e| io::Error::other(e.to_string()))?;
    }
    let large = RgbImage::from_raw(w, h, buffer).expect("the buffer is w × h × 3 bytes");
    resize(&large, width, height, FilterType::Triangle)
        .save_with_format(path, image::ImageFormat::Png)
        .map_err(io::Error::other)
}

/// An `[r, g, b]` as a plotters colour.
pub fn rgb([r, g, b]: [u8; 3]) -> RGBColor {
    RGBColor(r, g, b)
}

/// `colour` at opacity `alpha` over `under`, as an opaque colour (so that abutting patches do
/// not darken where they overlap by a pixel).
pub fn blend(colour: RGBColor, alpha: f64, under: RGBColor) -> RGBColor {
    let mix = |a: u8, b: u8| (a as f64 * alpha + b as f64 * (1.0 - alpha)).round() as u8;
    RGBColor(
        mix(colour.0, under.0),
        mix(colour.1, under.1),
        mix(colour.2, under.2),
    )
}

#[cfg(test)]
pub mod test_support {
    use image::RgbImage;
    use std::collections::HashSet;
    use std::path::Path;

    /// Writes a picture with `write` to a temporary file and decodes it.
    pub fn tmp_png(name: &str, write: impl FnOnce(&Path) -> std::io::Result<()>) -> RgbImage {
        let file =
            std::env::temp_dir().join(format!("sim-server-plot-{}-{name}.png", std::process::id()));
        write(&file).unwrap();
        let img = image::open(&file).unwrap().to_rgb8();
        std::fs::remove_file(&file).ok();
        img
    }

    /// Pixels within `tol` of `colour` on every channel.
    pub fn near_count(img: &RgbImage, colour: [u8; 3], tol: u8) -> usize {
        img.pixels()
            .filter(|p| p.0.iter().zip(colour).all(|(&a, b)| a.abs_diff(b) <= tol))
            .count()
    }

    pub fn colour_count(img: &RgbImage) -> usize {
        img.pixels().map(|p| p.0).collect::<HashSet<_>>().len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ab_glyph::{Font, FontRef};

    #[test]
    fn the_embedded_font_has_every_special_character_the_figures_print() {
        let font = FontRef::try_from_slice(FONT_BYTES).unwrap();
        for c in "σϖ≤|·ₘₐₓ₀₁²…".chars() {
            assert_ne!(font.glyph_id(c).0, 0, "no glyph for {c:?}");
        }
    }

    #[test]
    fn a_picture_is_written_at_its_output_size_with_text_anti_aliased() {
        let img = test_support::tmp_png("text", |file| {
            write_png(file, (200, 60), |root| {
                root.fill(&WHITE)?;
                root.draw(&Text::new(
                    "σ = 0.39, ϖ",
                    (px(10) as i32, px(20) as i32),
                    text(20),
                ))?;
                Ok(())
            })
        });
        assert_eq!((img.width(), img.height()), (200, 60));
        let dark = test_support::near_count(&img, [0, 0, 0], 60);
        assert!(dark > 50, "no text drawn ({dark} dark pixels)");
        assert!(
            test_support::colour_count(&img) > 10,
            "text without grey levels"
        );
    }
}
