//! The caption under the camera frame: t, lateral error, Z (image and exact), ω, V, the
//! episode's seed and track, in the embedded DejaVu Sans.

use super::layout::Layout;
use super::Shown;
use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};
use std::sync::OnceLock;
use tiny_skia::Pixmap;

const BACKGROUND: u8 = 248;
const INK: [f32; 3] = [25.0, 25.0, 25.0];

fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| {
        FontRef::try_from_slice(crate::plot::picture::FONT_BYTES)
            .expect("the embedded font is a TrueType font")
    })
}

fn mm(x: f64) -> String {
    if x.is_finite() {
        format!("{:+.1} mm", x * 1e3)
    } else {
        "none".into()
    }
}

/// The caption's lines.
pub fn lines(shown: &Shown<'_>, z_image: Option<f64>) -> [String; 4] {
    let r = shown.record;
    let seed = shown.seed.map_or("none".to_string(), |s| s.to_string());
    [
        format!("t {:.2} s   e {}", r.time, mm(r.lateral_error)),
        format!(
            "Z image {}   exact {}",
            mm(z_image.unwrap_or(f64::NAN)),
            mm(r.z_exact)
        ),
        format!("ω {:+.2} rad/s   V {:.2} m/s", r.omega, r.v),
        format!("seed {seed}   track {}", shown.track_name),
    ]
}

pub fn draw(pixmap: &mut Pixmap, layout: &Layout, shown: &Shown<'_>, z_image: Option<f64>) {
    let panel = layout.caption;
    let width = pixmap.width() as usize;
    let data = pixmap.data_mut();
    for y in panel.y as usize..(panel.y + panel.h) as usize {
        let start = (y * width + panel.x as usize) * 4;
        for px in data[start..start + panel.w as usize * 4].chunks_exact_mut(4) {
            px.copy_from_slice(&[BACKGROUND, BACKGROUND, BACKGROUND, 255]);
        }
    }
    let font = font();
    let scale = PxScale::from(layout.font_px);
    let scaled = font.as_scaled(scale);
    let line_h = layout.font_px * super::layout::LINE_SPACING;
    let (x0, x1) = (
        panel.x as f32 + layout.font_px * 0.6,
        (panel.x + panel.w) as i32,
    );
    let (y_top, y_end) = (panel.y as i32, (panel.y + panel.h) as i32);
    for (i, text) in lines(shown, z_image).iter().enumerate() {
        let baseline = panel.y as f32 + layout.font_px * 0.3 + scaled.ascent() + i as f32 * line_h;
        let mut x = x0;
        let mut previous = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = previous {
                x += scaled.kern(p, id);
            }
            previous = Some(id);
            let glyph = id.with_scale_and_position(scale, point(x, baseline));
            x += scaled.h_advance(id);
            let Some(outline) = font.outline_glyph(glyph) else {
                continue;
            };
            let b = outline.px_bounds();
            outline.draw(|gx, gy, coverage| {
                let (px, py) = (b.min.x as i32 + gx as i32, b.min.y as i32 + gy as i32);
                if px < panel.x as i32 || px >= x1 || py < y_top || py >= y_end {
                    return;
                }
                let at = (py as usize * width + px as usize) * 4;
                let c = coverage.clamp(0.0, 1.0);
                for (k, ink) in INK.iter().enumerate() {
                    let old = data[at + k] as f32;
                    data[at + k] = (old + (ink - old) * c).round() as u8;
                }
            });
        }
    }
}
