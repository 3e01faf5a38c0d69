//! Where each part of the picture goes, from the requested width and the camera's size.

/// The allowed picture widths: defined with the wire, which carries them to the client.
pub use protocol::messages::{RENDER_WIDTH_MAX, RENDER_WIDTH_MIN};
use protocol::ConfigError;

/// Checks a requested width; the error names `render_width` and the allowed range.
pub fn check_width(width: u32) -> Result<(), ConfigError> {
    if !(RENDER_WIDTH_MIN..=RENDER_WIDTH_MAX).contains(&width) || !width.is_multiple_of(2) {
        return Err(ConfigError::new(
            "render_width",
            format!("{width} is outside the allowed range: even numbers in [{RENDER_WIDTH_MIN}, {RENDER_WIDTH_MAX}] px"),
        ));
    }
    Ok(())
}

/// A rectangle of the picture (px).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Panel {
    pub x: u32,
    pub y: u32,
    pub w: u32,
    pub h: u32,
}

/// The picture: the top view as a square on the left, the camera frame scaled to the right
/// column's width at its top, the caption under it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    pub width: u32,
    pub height: u32,
    pub top: Panel,
    pub inset: Panel,
    pub caption: Panel,
    /// Caption text size (px).
    pub font_px: f32,
    /// Picture pixels per metre-independent unit: line widths and dots grow with the picture.
    pub unit: f32,
}

/// The caption's line count (t and e; Z; ω and V; seed and track).
pub const CAPTION_LINES: u32 = 4;
/// Caption line height over the text size.
pub const LINE_SPACING: f32 = 1.3;

impl Layout {
    pub fn new(width: u32, camera_w: u32, camera_h: u32) -> Result<Layout, ConfigError> {
        check_width(width)?;
        let side = width / 2;
        let column = width - side;
        let inset_h = (camera_h as f64 * column as f64 / camera_w as f64).round() as u32;
        let font_px = width as f32 / 50.0;
        let caption_h =
            (CAPTION_LINES as f32 * font_px * LINE_SPACING + font_px * 0.5).ceil() as u32;
        // Even, like the width.
        let height = (side.max(inset_h + caption_h) + 1) & !1;
        Ok(Layout {
            width,
            height,
            top: Panel {
                x: 0,
                y: 0,
                w: side,
                h: height,
            },
            inset: Panel {
                x: side,
                y: 0,
                w: column,
                h: inset_h,
            },
            caption: Panel {
                x: side,
                y: inset_h,
                w: column,
                h: height - inset_h,
            },
            font_px,
            unit: width as f32 / 640.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_width_gives_a_square_top_view_beside_the_frame_at_full_size() {
        let l = Layout::new(640, 320, 240).unwrap();
        assert_eq!((l.width, l.height), (640, 320));
        assert_eq!((l.inset.w, l.inset.h), (320, 240));
        assert_eq!(l.caption.y + l.caption.h, l.height);
    }

    #[test]
    fn a_width_outside_the_range_or_odd_is_refused_naming_render_width() {
        for bad in [0, 318, 641, 3842] {
            let e = Layout::new(bad, 320, 240).unwrap_err();
            assert_eq!(e.field, "render_width");
            assert!(e.message.contains("[320, 3840]"), "{}", e.message);
        }
        assert!(Layout::new(3840, 320, 240).is_ok());
    }
}
