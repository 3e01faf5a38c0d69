//! The camera frame, scaled to the right column (nearest pixel, so its pixels stay visible),
//! with the horizon row and the image Z marked.

use super::layout::Layout;
use controllers::perception::HorizonRow;
use protocol::CameraModel;
use tiny_skia::{Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};

pub fn draw(
    pixmap: &mut Pixmap,
    layout: &Layout,
    cam: &CameraModel,
    frame: &[u8],
    row: Option<HorizonRow>,
    z_image: Option<(f64, f64)>,
) {
    let panel = layout.inset;
    let (cw, ch) = (cam.width as usize, cam.height as usize);
    let stride = pixmap.width() as usize * 4;
    let columns: Vec<usize> = (0..panel.w as usize)
        .map(|x| (x * cw / panel.w as usize).min(cw - 1))
        .collect();
    let data = pixmap.data_mut();
    for y in 0..panel.h as usize {
        let src = &frame[(y * ch / panel.h as usize).min(ch - 1) * cw..][..cw];
        let start = (panel.y as usize + y) * stride + panel.x as usize * 4;
        let out = &mut data[start..start + panel.w as usize * 4];
        for (px, &c) in out.chunks_exact_mut(4).zip(&columns) {
            let g = src[c];
            px.copy_from_slice(&[g, g, g, 255]);
        }
    }
    let Some(row) = row else { return };
    let id = Transform::identity();
    let scale = panel.w as f32 / cw as f32;
    let y = panel.y as f32 + (row.row as f32 + 0.5) * scale;
    let mut paint = Paint::default();
    paint.set_color_rgba8(255, 120, 0, 150);
    let thick = scale.max(1.0);
    if let Some(r) = Rect::from_xywh(panel.x as f32, y - thick / 2.0, panel.w as f32, thick) {
        pixmap.fill_rect(r, &paint, id, None);
    }
    if let Some((_, z)) = z_image {
        // lateral_at(u) = (centre_u − u)·metres_per_px, solved for u.
        let u = row.scanline.centre_u - z / row.scanline.metres_per_px;
        let x = panel.x as f32 + u as f32 * scale;
        if let Some(path) = PathBuilder::from_circle(x, y, 6.0 * layout.unit) {
            paint.set_color_rgba8(240, 40, 200, 255);
            let stroke = Stroke {
                width: 2.0 * layout.unit,
                ..Stroke::default()
            };
            pixmap.stroke_path(&path, &paint, &stroke, id, None);
        }
    }
}
