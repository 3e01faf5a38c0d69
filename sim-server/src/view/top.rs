//! The top view: the ground, the track at its true width or the episode's marks, the trail, the
//! camera's footprint with the horizon line, image Z and exact Z, and the robot.

use super::layout::{Layout, Panel};
use super::{Framing, Watched};
use crate::track::geometry::Band;
use crate::track::Vec2;
use protocol::config::WheelLimits;
use protocol::{CameraModel, EnvConfig, EnvRecord};
use tiny_skia::{
    FillRule, LineCap, LineJoin, Paint, Path, PathBuilder, Pixmap, Rect, Stroke, Transform,
};

/// Colours (RGBA) of what is drawn over the ground.
const TRAIL: [u8; 4] = [40, 130, 255, 230];
const FOOTPRINT_FILL: [u8; 4] = [255, 170, 0, 45];
const FOOTPRINT_EDGE: [u8; 4] = [255, 170, 0, 210];
const HORIZON: [u8; 4] = [255, 120, 0, 255];
const Z_EXACT: [u8; 4] = [40, 210, 90, 255];
const Z_IMAGE: [u8; 4] = [240, 40, 200, 255];
const BODY: [u8; 4] = [200, 45, 45, 210];
const WHEEL: [u8; 4] = [15, 15, 15, 255];
const PATCH: [u8; 4] = [250, 245, 215, 255];

/// World metres to panel pixels: a scale about a centre, y up.
struct View {
    centre: Vec2,
    px_per_m: f64,
    origin: (f64, f64),
    /// Half the panel's extent in metres (x, y), for culling.
    half_m: (f64, f64),
}

impl View {
    fn new(panel: &Panel, centre: Vec2, span_m: (f64, f64)) -> View {
        let px_per_m = (panel.w as f64 / span_m.0).min(panel.h as f64 / span_m.1);
        View {
            centre,
            px_per_m,
            origin: (
                panel.x as f64 + panel.w as f64 / 2.0,
                panel.y as f64 + panel.h as f64 / 2.0,
            ),
            half_m: (
                panel.w as f64 / 2.0 / px_per_m,
                panel.h as f64 / 2.0 / px_per_m,
            ),
        }
    }

    fn px(&self, p: Vec2) -> (f32, f32) {
        (
            (self.origin.0 + (p.x - self.centre.x) * self.px_per_m) as f32,
            (self.origin.1 - (p.y - self.centre.y) * self.px_per_m) as f32,
        )
    }

    /// Whether the box `[lo, hi]`, grown by `margin`, meets the panel.
    fn meets(&self, lo: Vec2, hi: Vec2, margin: f64) -> bool {
        let (hx, hy) = self.half_m;
        hi.x + margin >= self.centre.x - hx
            && lo.x - margin <= self.centre.x + hx
            && hi.y + margin >= self.centre.y - hy
            && lo.y - margin <= self.centre.y + hy
    }
}

fn paint(rgba: [u8; 4]) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(rgba[0], rgba[1], rgba[2], rgba[3]);
    p.anti_alias = true;
    p
}

fn stroke(width: f32) -> Stroke {
    Stroke {
        width,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        ..Stroke::default()
    }
}

/// Appends a closed polygon (world points) to `pb`.
fn polygon(pb: &mut PathBuilder, view: &View, points: impl IntoIterator<Item = Vec2>) {
    let mut first = true;
    for p in points {
        let (x, y) = view.px(p);
        if first {
            pb.move_to(x, y);
            first = false;
        } else {
            pb.line_to(x, y);
        }
    }
    if !first {
        pb.close();
    }
}

/// The outline of a band, anticlockwise (so that a union of bands fills with the winding rule,
/// with no seams where pieces meet).
fn band_outline(band: &Band, view: &View) -> Vec<Vec2> {
    match *band {
        Band::Rect {
            start,
            tangent,
            normal,
            length,
            half_width,
        } => {
            let (a, b) = (start, start + tangent * length);
            let n = normal * half_width;
            vec![a - n, b - n, b + n, a + n]
        }
        Band::Sector {
            centre,
            inner_sq,
            outer_sq,
            has_hole,
            e_lo,
            e_hi,
        } => {
            let (a0, a1) = (e_lo.y.atan2(e_lo.x), e_hi.y.atan2(e_hi.x));
            let sweep = (a1 - a0).rem_euclid(std::f64::consts::TAU);
            let (r_in, r_out) = (inner_sq.sqrt(), outer_sq.sqrt());
            // About 3 px per chord on the outer edge.
            let n = ((sweep * r_out * view.px_per_m / 3.0).ceil() as usize).clamp(2, 512);
            let at = |r: f64, i: usize| {
                let a = a0 + sweep * i as f64 / n as f64;
                centre + Vec2::new(a.cos(), a.sin()) * r
            };
            let mut out: Vec<Vec2> = (0..=n).map(|i| at(r_out, i)).collect();
            if has_hole {
                out.extend((0..=n).rev().map(|i| at(r_in, i)));
            } else {
                out.push(centre);
            }
            out
        }
    }
}

/// The robot frame to the world frame.
fn to_world(pose: &crate::kinematics::Pose, (x, y): (f64, f64)) -> Vec2 {
    let (s, c) = pose.theta.sin_cos();
    Vec2::new(pose.x + c * x - s * y, pose.y + s * x + c * y)
}

/// The ground the camera sees: the image border (sampled, for the lens) on the ground, in the
/// robot frame. Points of the border that see the sky are left out.
fn footprint(cam: &CameraModel, pan: f64) -> Vec<(f64, f64)> {
    const PER_EDGE: usize = 8;
    let (w, h) = (cam.width as f64, cam.height as f64);
    let mut border = Vec::with_capacity(4 * PER_EDGE);
    for i in 0..PER_EDGE {
        let f = i as f64 / PER_EDGE as f64;
        border.push((w * f, 0.0));
    }
    for i in 0..PER_EDGE {
        let f = i as f64 / PER_EDGE as f64;
        border.push((w, h * f));
    }
    for i in 0..PER_EDGE {
        let f = i as f64 / PER_EDGE as f64;
        border.push((w * (1.0 - f), h));
    }
    for i in 0..PER_EDGE {
        let f = i as f64 / PER_EDGE as f64;
        border.push((0.0, h * (1.0 - f)));
    }
    border
        .into_iter()
        .filter_map(|(u, v)| cam.image_to_ground(u, v))
        .map(|p| cam.pan_to_robot(pan, p))
        .collect()
}

fn framing_view(
    layout: &Layout,
    config: &EnvConfig,
    watched: &Watched<'_>,
    framing: Framing,
) -> View {
    let panel = &layout.top;
    match framing {
        Framing::Follow => {
            let far = config.camera.farthest_visible_m();
            let far = if far.is_finite() {
                far.clamp(0.2, 3.0)
            } else {
                1.0
            };
            let centre = to_world(&watched.pose, (0.35 * far, 0.0));
            let span = 2.3 * far;
            View::new(panel, centre, (span, span))
        }
        Framing::WholeTrack => {
            let pts = watched.track.sample_centre_line(0.05);
            let (mut lo, mut hi) = (Vec2::repeat(f64::INFINITY), Vec2::repeat(f64::NEG_INFINITY));
            for p in &pts {
                lo = lo.inf(p);
                hi = hi.sup(p);
            }
            let margin = 0.15;
            View::new(
                panel,
                (lo + hi) / 2.0,
                (hi.x - lo.x + 2.0 * margin, hi.y - lo.y + 2.0 * margin),
            )
        }
    }
}

#[allow(clippy::too_many_arguments)]
pub fn draw(
    pixmap: &mut Pixmap,
    layout: &Layout,
    config: &EnvConfig,
    watched: &Watched<'_>,
    record: &EnvRecord,
    horizon_x: Option<f64>,
    z_image: Option<(f64, f64)>,
    framing: Framing,
) {
    let view = framing_view(layout, config, watched, framing);
    let unit = layout.unit;
    let id = Transform::identity();
    let panel = layout.top;
    let ground = record.world.ground_level.clamp(0.0, 255.0) as u8;
    let line = record.world.line_level.clamp(0.0, 255.0) as u8;
    if let Some(rect) = Rect::from_xywh(0.0, 0.0, panel.w as f32, panel.h as f32) {
        pixmap.fill_rect(rect, &paint([ground, ground, ground, 255]), id, None);
    }

    // The painted line at the episode's true width, or the randomized world's marks.
    let half_width = record.world.line_width_m / 2.0;
    let mut pb = PathBuilder::new();
    let mut patches = PathBuilder::new();
    match watched.marks {
        None => {
            for piece in watched.track.pieces() {
                if view.meets(piece.lo, piece.hi, half_width) {
                    let band = Band::with_rays(&piece.prim, half_width, piece.rays);
                    polygon(&mut pb, &view, band_outline(&band, &view));
                }
            }
        }
        Some(marks) => {
            for m in marks.paint.iter().filter(|m| view.meets(m.lo, m.hi, 0.0)) {
                polygon(&mut pb, &view, band_outline(&m.band, &view));
            }
            for m in marks.patches.iter().filter(|m| view.meets(m.lo, m.hi, 0.0)) {
                polygon(&mut patches, &view, band_outline(&m.band, &view));
            }
        }
    }
    let fill = |pixmap: &mut Pixmap, pb: PathBuilder, rgba: [u8; 4]| {
        if let Some(path) = pb.finish() {
            pixmap.fill_path(&path, &paint(rgba), FillRule::Winding, id, None);
        }
    };
    fill(pixmap, patches, PATCH);
    fill(pixmap, pb, [line, line, line, 255]);
    if let Some(marks) = watched.marks {
        for &(c, r, strength) in &marks.glares {
            if view.meets(c, c, r) {
                let (x, y) = view.px(c);
                if let Some(path) = PathBuilder::from_circle(x, y, (r * view.px_per_m) as f32) {
                    let a = (strength.clamp(0.0, 1.0) * 120.0) as u8;
                    pixmap.fill_path(
                        &path,
                        &paint([255, 255, 255, a]),
                        FillRule::Winding,
                        id,
                        None,
                    );
                }
            }
        }
    }

    // The trail, up to P now.
    let pose = watched.pose;
    let mut trail = PathBuilder::new();
    let mut first = true;
    for [x, y] in watched.trail.points() {
        let (px, py) = view.px(Vec2::new(x as f64, y as f64));
        if first {
            trail.move_to(px, py);
            first = false;
        } else {
            trail.line_to(px, py);
        }
    }
    if !first {
        let (px, py) = view.px(Vec2::new(pose.x, pose.y));
        trail.line_to(px, py);
        if let Some(path) = trail.finish() {
            pixmap.stroke_path(&path, &paint(TRAIL), &stroke(2.0 * unit), id, None);
        }
    }

    // The camera's footprint and the horizon line on the ground (the panned camera's frame).
    let cam = &config.camera;
    let mut pb = PathBuilder::new();
    polygon(
        &mut pb,
        &view,
        footprint(cam, watched.pan)
            .into_iter()
            .map(|p| to_world(&pose, p)),
    );
    if let Some(path) = pb.finish() {
        pixmap.fill_path(&path, &paint(FOOTPRINT_FILL), FillRule::Winding, id, None);
        pixmap.stroke_path(&path, &paint(FOOTPRINT_EDGE), &stroke(1.5 * unit), id, None);
    }
    if let Some((x, half)) = horizon_x.and_then(|x| Some((x, cam.half_width_at(x)?))) {
        let ends = [(x, -half), (x, half)]
            .map(|p| view.px(to_world(&pose, cam.pan_to_robot(watched.pan, p))));
        if let Some(path) = segment(ends[0], ends[1]) {
            pixmap.stroke_path(&path, &paint(HORIZON), &stroke(2.0 * unit), id, None);
        }
    }
    // Exact Z is measured along the robot's heading, image Z on the panned camera's row.
    if record.z_exact.is_finite() {
        let p = view.px(to_world(
            &pose,
            (config.reference_horizon_m, record.z_exact),
        ));
        if let Some(path) = PathBuilder::from_circle(p.0, p.1, 3.5 * unit) {
            pixmap.fill_path(&path, &paint(Z_EXACT), FillRule::Winding, id, None);
        }
    }
    if let Some((x, z)) = z_image {
        let p = view.px(to_world(&pose, cam.pan_to_robot(watched.pan, (x, z))));
        if let Some(path) = PathBuilder::from_circle(p.0, p.1, 6.0 * unit) {
            pixmap.stroke_path(&path, &paint(Z_IMAGE), &stroke(2.0 * unit), id, None);
        }
    }

    draw_robot(pixmap, &view, config, &pose, unit);
}

fn segment(a: (f32, f32), b: (f32, f32)) -> Option<Path> {
    let mut pb = PathBuilder::new();
    pb.move_to(a.0, a.1);
    pb.line_to(b.0, b.1);
    pb.finish()
}

/// The body from behind the axle to the camera mount, the two wheels on the axle through P.
fn draw_robot(
    pixmap: &mut Pixmap,
    view: &View,
    config: &EnvConfig,
    pose: &crate::kinematics::Pose,
    unit: f32,
) {
    let id = Transform::identity();
    let axle = config
        .wheel_limits
        .as_ref()
        .map_or(WheelLimits::default().axle_m, |w| w.axle_m);
    let rect = |x0: f64, x1: f64, y0: f64, y1: f64| {
        let mut pb = PathBuilder::new();
        polygon(
            &mut pb,
            view,
            [(x0, y0), (x1, y0), (x1, y1), (x0, y1)].map(|p| to_world(pose, p)),
        );
        pb.finish()
    };
    let front = config.camera.mount_forward_m + 0.015;
    let half = axle / 2.0;
    if let Some(body) = rect(-0.035, front, -half + 0.004, half - 0.004) {
        pixmap.fill_path(&body, &paint(BODY), FillRule::Winding, id, None);
        pixmap.stroke_path(&body, &paint([90, 10, 10, 255]), &stroke(unit), id, None);
    }
    for side in [-1.0, 1.0] {
        let y = side * half;
        if let Some(wheel) = rect(-0.021, 0.021, y - 0.006, y + 0.006) {
            pixmap.fill_path(&wheel, &paint(WHEEL), FillRule::Winding, id, None);
        }
    }
    for (x, r, rgba) in [
        (0.0, 2.5, [255, 255, 255, 255]),
        (config.camera.mount_forward_m, 3.0, [30, 30, 30, 255]),
    ] {
        let p = view.px(to_world(pose, (x, 0.0)));
        if let Some(dot) = PathBuilder::from_circle(p.0, p.1, r * unit) {
            pixmap.fill_path(&dot, &paint(rgba), FillRule::Winding, id, None);
        }
    }
}
