//! The pinhole camera model: the one place that maps pixels to the ground and back.
//!
//! Frames. Robot frame: origin at P (rear-axle midpoint), `x` forward, `y` to the left, `z` up.
//! Image: continuous coordinates `(u, v)` with `u` to the right and `v` downwards; pixel
//! `(row i, column j)` covers `[j, j+1] × [i, i+1]`, so its centre is `(j + ½, i + ½)`.
//! The principal point is the image centre and pixels are square, so the vertical field of
//! view follows from the horizontal one and the aspect ratio.
//!
//! The camera has no roll, so every image row sees a ground line `x = const` and, along a
//! row, the lateral ground coordinate `y` is an affine function of `u` ([`Scanline`]).
//! The ground→image map is the homography [`CameraModel::homography`].

use crate::bounds::limits;
use crate::error::ConfigError;
use nalgebra::Matrix3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Camera intrinsics and mounting. Defaults are the paper's camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct CameraModel {
    /// Image width in pixels.
    #[schemars(transform = limits::CAMERA_PIXELS.in_schema())]
    pub width: u32,
    /// Image height in pixels.
    #[schemars(transform = limits::CAMERA_PIXELS.in_schema())]
    pub height: u32,
    /// Height of the optical centre above the ground (m).
    #[schemars(transform = limits::CAMERA_MOUNT_HEIGHT_M.in_schema())]
    pub mount_height_m: f64,
    /// Distance of the optical centre ahead of the rear axle (m).
    #[schemars(transform = limits::CAMERA_MOUNT_FORWARD_M.in_schema())]
    pub mount_forward_m: f64,
    /// Downward tilt of the optical axis from the horizontal (degrees).
    #[schemars(transform = limits::CAMERA_TILT_DEG.in_schema())]
    pub tilt_deg: f64,
    /// Horizontal field of view (degrees).
    #[schemars(transform = limits::CAMERA_HFOV_DEG.in_schema())]
    pub hfov_deg: f64,
    /// Radial lens distortion, first coefficient (see [`CameraModel::undistort`]; 0: a pinhole).
    #[schemars(transform = limits::LENS_K1.in_schema())]
    pub k1: f64,
    /// Radial lens distortion, second coefficient.
    #[schemars(transform = limits::LENS_K2.in_schema())]
    pub k2: f64,
    /// The pan joint (section 7.1); the camera stays straight ahead unless a law or an agent turns it.
    pub pan: PanJoint,
}

impl Default for CameraModel {
    fn default() -> Self {
        Self {
            width: 320,
            height: 240,
            mount_height_m: 0.17,
            mount_forward_m: 0.142,
            tilt_deg: 45.0,
            hfov_deg: 60.0,
            k1: 0.0,
            k2: 0.0,
            pan: PanJoint::default(),
        }
    }
}

/// The pan joint: the camera turns about the vertical axis through its optical centre, by an
/// angle ψ (radians in code, left positive) within ±`range_deg`, at most `rate_deg_s` per second.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct PanJoint {
    /// Largest |ψ| (degrees).
    #[schemars(transform = limits::PAN_RANGE_DEG.in_schema())]
    pub range_deg: f64,
    /// Largest |dψ/dt| (degrees per second).
    #[schemars(transform = limits::PAN_RATE_DEG_S.in_schema())]
    pub rate_deg_s: f64,
}

impl Default for PanJoint {
    fn default() -> Self {
        Self {
            range_deg: 90.0,
            rate_deg_s: 360.0,
        }
    }
}

impl PanJoint {
    pub fn validate(&self) -> Result<(), ConfigError> {
        limits::PAN_RANGE_DEG.check("pan.range_deg", self.range_deg)?;
        limits::PAN_RATE_DEG_S.check("pan.rate_deg_s", self.rate_deg_s)
    }

    /// The angle after one period of `dt` s moving towards `target` (rad): rate-limited, then
    /// clamped to the range. A target equal to the current angle leaves it bit-identical.
    pub fn step(&self, current: f64, target: f64, dt: f64) -> f64 {
        if target == current {
            return current;
        }
        let max_step = self.rate_deg_s.to_radians() * dt;
        let range = self.range_deg.to_radians();
        (current + (target - current).clamp(-max_step, max_step)).clamp(-range, range)
    }
}

/// The ground line seen by one horizontal image line `v` (continuous): the points
/// `(x, y(u))` of the robot frame with `y(u) = (centre_u - u) * metres_per_px`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scanline {
    /// Forward ground distance from P (m).
    pub x: f64,
    /// Lateral metres per pixel along this line.
    pub metres_per_px: f64,
    /// The column `u` that looks straight ahead (`y = 0`).
    pub centre_u: f64,
}

impl Scanline {
    /// Lateral ground coordinate (left positive) at image column `u`.
    #[inline]
    pub fn lateral_at(&self, u: f64) -> f64 {
        (self.centre_u - u) * self.metres_per_px
    }
}

/// A camera's radial lens, from [`CameraModel::lens`].
#[derive(Clone, Copy, Debug)]
pub struct Lens {
    centre: (f64, f64),
    focal_px: f64,
    /// (k1, k2).
    k: (f64, f64),
    /// [`CameraModel::has_lens_distortion`]: a pinhole otherwise, mapped as the identity.
    distorted: bool,
}

impl Lens {
    /// See [`CameraModel::undistort`]: the one definition of the lens.
    #[inline]
    pub fn undistort(&self, u: f64, v: f64) -> (f64, f64) {
        if !self.distorted {
            return (u, v);
        }
        let ((cx, cy), f, (k1, k2)) = (self.centre, self.focal_px, self.k);
        let (x, y) = ((u - cx) / f, (v - cy) / f);
        let r2 = x * x + y * y;
        let scale = 1.0 + k1 * r2 + k2 * r2 * r2;
        (cx + x * scale * f, cy + y * scale * f)
    }
}

impl CameraModel {
    /// A camera of the paper's geometry at another resolution (e.g. 80×60 for learning).
    pub fn with_resolution(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            ..Self::default()
        }
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        limits::CAMERA_PIXELS.check("width", self.width as f64)?;
        limits::CAMERA_PIXELS.check("height", self.height as f64)?;
        limits::CAMERA_MOUNT_HEIGHT_M.check("mount_height_m", self.mount_height_m)?;
        limits::CAMERA_MOUNT_FORWARD_M.check("mount_forward_m", self.mount_forward_m)?;
        limits::CAMERA_TILT_DEG.check("tilt_deg", self.tilt_deg)?;
        limits::CAMERA_HFOV_DEG.check("hfov_deg", self.hfov_deg)?;
        limits::LENS_K1.check("k1", self.k1)?;
        limits::LENS_K2.check("k2", self.k2)?;
        if !self.lens_is_monotonic() {
            return Err(ConfigError::new("k1", format!("the lens (k1 = {}, k2 = {}) folds the image over at this field of view ({} degrees): 1 + 3·k1·r² + 5·k2·r⁴ must stay positive out to the corners", self.k1, self.k2, self.hfov_deg)));
        }
        self.pan.validate()
    }

    /// Whether the lens has radial distortion at all (a pinhole otherwise: every mapping below is then exact).
    pub fn has_lens_distortion(&self) -> bool {
        self.k1 != 0.0 || self.k2 != 0.0
    }

    /// Squared normalised radius of the image corners (as the lens makes the image).
    fn corner_radius_sq(&self) -> f64 {
        let f = self.focal_px();
        let (cx, cy) = self.centre();
        (cx * cx + cy * cy) / (f * f)
    }

    /// The lens maps the image radius one-to-one out to the corners (d r_u / d r_d > 0).
    pub fn lens_is_monotonic(&self) -> bool {
        let r2_max = self.corner_radius_sq();
        (0..=64).all(|i| {
            let r2 = r2_max * i as f64 / 64.0;
            1.0 + 3.0 * self.k1 * r2 + 5.0 * self.k2 * r2 * r2 > 0.0
        })
    }

    /// The lens, the one place it is defined: a point `(u, v)` of the image as the lens makes it
    /// → the point of the ideal pinhole image that sees the same ray. In normalised coordinates
    /// (pixels from the centre over the focal length) `r_u = r_d·(1 + k1·r_d² + k2·r_d⁴)`, so
    /// k1 > 0 is barrel distortion (the image sees wider than the pinhole). Identity without distortion.
    #[inline]
    pub fn undistort(&self, u: f64, v: f64) -> (f64, f64) {
        self.lens().undistort(u, v)
    }

    /// The lens with its focal length and centre worked out once, for mapping many points
    /// ([`Lens::undistort`] is [`Self::undistort`], to the bit).
    pub fn lens(&self) -> Lens {
        let (cx, cy) = self.centre();
        Lens {
            centre: (cx, cy),
            focal_px: self.focal_px(),
            k: (self.k1, self.k2),
            distorted: self.has_lens_distortion(),
        }
    }

    /// The inverse of [`Self::undistort`] (pinhole image → the lens's image), by Newton's method on the radius.
    pub fn distort(&self, u: f64, v: f64) -> (f64, f64) {
        if !self.has_lens_distortion() {
            return (u, v);
        }
        let (cx, cy) = self.centre();
        let f = self.focal_px();
        let (x, y) = ((u - cx) / f, (v - cy) / f);
        let ru = x.hypot(y);
        if ru == 0.0 {
            return (u, v);
        }
        let mut r = ru;
        for _ in 0..30 {
            let r2 = r * r;
            let g = r * (1.0 + self.k1 * r2 + self.k2 * r2 * r2) - ru;
            let dg = 1.0 + 3.0 * self.k1 * r2 + 5.0 * self.k2 * r2 * r2;
            let step = g / dg;
            r -= step;
            if step.abs() < 1e-15 {
                break;
            }
        }
        (cx + x * r / ru * f, cy + y * r / ru * f)
    }

    /// How far (pixels) the lens moves a point of the image border at most: the margin a pinhole
    /// rendering needs around the image to cover what the lens sees.
    pub fn lens_margin_px(&self) -> f64 {
        let (w, h) = (self.width as f64, self.height as f64);
        let border = (0..=32).flat_map(|i| {
            let t = i as f64 / 32.0;
            [(t * w, 0.0), (t * w, h), (0.0, t * h), (w, t * h)]
        });
        border
            .map(|(u, v)| {
                let (a, b) = self.undistort(u, v);
                (a - u).abs().max((b - v).abs())
            })
            .fold(0.0, f64::max)
    }

    /// The pinhole camera of the same pose and focal length, `margin` pixels larger on every
    /// side (same centre): a rendering of it holds every ray the lens of `self` sees when
    /// `margin ≥ lens_margin_px()`. Pixel `(u, v)` of `self`'s pinhole image is `(u + margin, v + margin)` in it.
    pub fn pinhole_with_margin(&self, margin: u32) -> CameraModel {
        let f = self.focal_px();
        let width = self.width + 2 * margin;
        let hfov_deg = (2.0 * ((width as f64 / 2.0) / f).atan()).to_degrees();
        CameraModel {
            width,
            height: self.height + 2 * margin,
            hfov_deg,
            k1: 0.0,
            k2: 0.0,
            ..self.clone()
        }
    }

    /// Focal length in pixels.
    pub fn focal_px(&self) -> f64 {
        (self.width as f64 / 2.0) / (self.hfov_deg.to_radians() / 2.0).tan()
    }

    fn centre(&self) -> (f64, f64) {
        (self.width as f64 / 2.0, self.height as f64 / 2.0)
    }

    /// Ground line seen by continuous image line `v`; `None` where that line sees the sky
    /// (or meets the ground farther than `max_range_m`). Derived from the inverse homography:
    /// with no roll, its last row does not depend on `u`, so along an image line the ground
    /// point moves by a constant lateral step per pixel.
    #[inline]
    pub fn scanline(&self, v: f64, max_range_m: f64) -> Option<Scanline> {
        let (cx, _) = self.centre();
        let g = self.homography().try_inverse()?;
        let w = g[(2, 1)] * v + g[(2, 2)];
        let x = (g[(0, 0)] * cx + g[(0, 1)] * v + g[(0, 2)]) / w;
        // The ray must hit the ground in front of the camera (depth > 0), not behind it.
        let depth = self.homography()[(2, 0)] * x + self.homography()[(2, 2)];
        if depth.is_nan() || depth <= 0.0 || !x.is_finite() || x > max_range_m {
            return None;
        }
        Some(Scanline {
            x,
            metres_per_px: -g[(1, 0)] / w,
            centre_u: cx,
        })
    }

    /// Ground distance ahead of P seen at the centre of image row `row`.
    pub fn row_distance(&self, row: u32) -> Option<f64> {
        self.scanline(row as f64 + 0.5, f64::INFINITY).map(|s| s.x)
    }

    /// Continuous image line `v` that sees the ground line `x` (m ahead of P); `None` if the
    /// camera cannot see that line (behind the camera).
    pub fn image_line_of_distance(&self, x: f64) -> Option<f64> {
        let h = self.homography();
        let w = h[(2, 0)] * x + h[(2, 2)];
        (w > 0.0).then(|| (h[(1, 0)] * x + h[(1, 2)]) / w)
    }

    /// The image row whose centre sees the ground closest to `horizon_m` ahead of P.
    /// Errors if that ground line is outside the image.
    pub fn horizon_row(&self, horizon_m: f64) -> Result<u32, ConfigError> {
        let (near, far) = self.ground_coverage();
        let in_view = self
            .image_line_of_distance(horizon_m)
            .filter(|v| (0.0..=self.height as f64).contains(v));
        match in_view {
            Some(v) => Ok(((v - 0.5).round().max(0.0) as u32).min(self.height - 1)),
            None => Err(ConfigError::new(
                "horizon_m",
                format!("{horizon_m} m is outside the image: this camera sees the ground from {near:.4} m to {far:.4} m ahead of P"),
            )),
        }
    }

    /// Checks an image row index.
    pub fn check_row(&self, row: u32) -> Result<(), ConfigError> {
        if row >= self.height {
            return Err(ConfigError::new(
                "horizon_row",
                format!(
                    "{row} is outside the allowed range [0, {}]",
                    self.height - 1
                ),
            ));
        }
        if self.row_distance(row).is_none() {
            return Err(ConfigError::new(
                "horizon_row",
                format!("row {row} sees the sky, not the ground"),
            ));
        }
        Ok(())
    }

    /// Nearest and farthest ground distance ahead of P in the image (bottom and top edge);
    /// the far one is infinite when the top of the image sees the sky.
    pub fn ground_coverage(&self) -> (f64, f64) {
        let near = self
            .scanline(self.height as f64, f64::INFINITY)
            .map_or(f64::INFINITY, |s| s.x);
        let far = self
            .scanline(0.0, f64::INFINITY)
            .map_or(f64::INFINITY, |s| s.x);
        (near, far)
    }

    /// The farthest ground point in the image, as a distance from P (m): the far corners of the
    /// seen trapezoid; infinite when the top of the image sees the sky. Two parts of a track
    /// farther apart than this are never in view together while P is on one of them.
    pub fn farthest_visible_m(&self) -> f64 {
        let (w, h) = (self.width as f64, self.height as f64);
        [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
            .iter()
            .map(|&(u, v)| {
                self.image_to_ground(u, v)
                    .map_or(f64::INFINITY, |(x, y)| x.hypot(y))
            })
            .fold(0.0, f64::max)
    }

    /// The ground the image sees (camera straight ahead): its border, `per_edge` points a side
    /// from the top-left corner clockwise, mapped through the lens to robot-frame ground points
    /// (m); border points that see the sky are left out. The trapezoid a viewer draws.
    pub fn ground_outline(&self, per_edge: usize) -> Vec<(f64, f64)> {
        let (w, h) = (self.width as f64, self.height as f64);
        let n = per_edge.max(1);
        let corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)];
        (0..4)
            .flat_map(|side| {
                let ((u0, v0), (u1, v1)) = (corners[side], corners[(side + 1) % 4]);
                (0..n).map(move |k| {
                    let s = k as f64 / n as f64;
                    (u0 + (u1 - u0) * s, v0 + (v1 - v0) * s)
                })
            })
            .filter_map(|(u, v)| self.image_to_ground(u, v))
            .collect()
    }

    /// Half-width of the ground seen on the line `x` ahead of P: `Z_max` of the paper.
    pub fn half_width_at(&self, x: f64) -> Option<f64> {
        let v = self.image_line_of_distance(x)?;
        let line = self.scanline(v, f64::INFINITY)?;
        Some(line.metres_per_px * self.width as f64 / 2.0)
    }

    /// Where the panned camera's ground frame sits in the robot frame: that frame is the robot
    /// frame turned by `pan` about the pan axis `(mount_forward_m, 0)`, and the camera sees it as
    /// the unpanned camera sees the robot frame (every other method of this type works in it).
    /// Returns its origin (robot frame, m); at `pan == 0` exactly (0, 0).
    pub fn pan_frame_origin(&self, pan: f64) -> (f64, f64) {
        if pan == 0.0 {
            return (0.0, 0.0);
        }
        let (s, c) = pan.sin_cos();
        let d = self.mount_forward_m;
        (d - d * c, -d * s)
    }

    /// A ground point of the panned camera's frame (what a scanline gives: `x` ahead, `y` left
    /// along the camera's heading) in the robot frame.
    pub fn pan_to_robot(&self, pan: f64, (x, y): (f64, f64)) -> (f64, f64) {
        if pan == 0.0 {
            return (x, y);
        }
        let (s, c) = pan.sin_cos();
        let (ox, oy) = self.pan_frame_origin(pan);
        (ox + c * x - s * y, oy + s * x + c * y)
    }

    /// The inverse of [`Self::pan_to_robot`].
    pub fn robot_to_pan(&self, pan: f64, (x, y): (f64, f64)) -> (f64, f64) {
        if pan == 0.0 {
            return (x, y);
        }
        let (s, c) = pan.sin_cos();
        let (ox, oy) = self.pan_frame_origin(pan);
        let (dx, dy) = (x - ox, y - oy);
        (c * dx + s * dy, -s * dx + c * dy)
    }

    /// Whether the camera panned by `pan` sees the robot-frame ground point `p`.
    pub fn sees(&self, pan: f64, p: (f64, f64)) -> bool {
        let (x, y) = self.robot_to_pan(pan, p);
        let (near, far) = self.ground_coverage();
        (near..=far).contains(&x) && self.half_width_at(x).is_some_and(|half| y.abs() <= half)
    }

    /// `Z_max` on the ground line `x` ahead of P once the camera may pan within ±`pan_range`
    /// (rad): the largest Z such that every point (x, z), |z| ≤ Z, is seen at some pan (on a
    /// 1 mm grid, pans on a 0.25° grid). `half_width_at(x)` at `pan_range = 0` (to 1 mm); None
    /// when the line is never seen.
    pub fn half_width_with_pan(&self, x: f64, pan_range: f64) -> Option<f64> {
        let steps = (pan_range.to_degrees() * 4.0).ceil().max(0.0) as usize;
        let pans: Vec<f64> = (0..=steps)
            .map(|i| pan_range * i as f64 / steps.max(1) as f64)
            .collect();
        let seen = |y: f64| pans.iter().any(|&pan| self.sees(pan, (x, y)));
        if !seen(0.0) {
            return None;
        }
        let mut z = 0.0;
        while z < 10.0 && seen(z + 1e-3) {
            z += 1e-3;
        }
        Some(z)
    }

    /// Bearing of a robot-frame ground point from the pan axis (rad, left positive): the pan that
    /// puts it in the centre column.
    pub fn bearing_from_pan_axis(&self, (x, y): (f64, f64)) -> f64 {
        y.atan2(x - self.mount_forward_m)
    }

    /// Ground (robot frame) → image homography: `(x, y, 1) ↦ w·(u, v, 1)` with `w > 0` in front of the camera.
    pub fn homography(&self) -> Matrix3<f64> {
        let (cx, cy) = self.centre();
        let f = self.focal_px();
        let (s, c) = self.tilt_deg.to_radians().sin_cos();
        let (h, d) = (self.mount_height_m, self.mount_forward_m);
        let w_row = [c, 0.0, s * h - c * d];
        Matrix3::new(
            cx * w_row[0],
            -f,
            cx * w_row[2],
            cy * w_row[0] - f * s,
            0.0,
            cy * w_row[2] + f * (s * d + c * h),
            w_row[0],
            w_row[1],
            w_row[2],
        )
    }

    /// Image point (as the lens makes it) → ground point (robot frame), `None` above the horizon
    /// of the ground plane.
    pub fn image_to_ground(&self, u: f64, v: f64) -> Option<(f64, f64)> {
        let (u, v) = self.undistort(u, v);
        let inv = self.homography().try_inverse()?;
        let g = inv * nalgebra::Vector3::new(u, v, 1.0);
        (g.z.abs() > 1e-15 && self.scanline(v, f64::INFINITY).is_some())
            .then(|| (g.x / g.z, g.y / g.z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ground_outline_is_the_trapezoid_between_the_near_and_far_image_edges() {
        let cam = CameraModel::default();
        let outline = cam.ground_outline(4);
        assert_eq!(outline.len(), 16);
        let (near, far) = cam.ground_coverage();
        // the middle of the top edge sees the far line, of the bottom edge the near one
        let (top, bottom) = (outline[2], outline[10]);
        assert!((top.0 - far).abs() < 1e-9 && top.1.abs() < 1e-9, "{top:?}");
        assert!(
            (bottom.0 - near).abs() < 1e-9 && bottom.1.abs() < 1e-9,
            "{bottom:?}"
        );
        // the top-left corner is left of the axis (y > 0) and wider than the bottom-left one
        assert!(outline[0].1 > outline[12].1 && outline[12].1 > 0.0);
        assert!((outline[0].1 - cam.half_width_at(far).unwrap()).abs() < 1e-9);
    }

    #[test]
    fn paper_camera_focal_length_and_centre_row_distance_match_the_notes() {
        let cam = CameraModel::default();
        assert!((cam.focal_px() - 277.128).abs() < 1e-3);
        let centre = cam.scanline(120.0, f64::INFINITY).unwrap();
        assert!(
            (centre.x - 0.312).abs() < 1e-12,
            "centre line sees {}",
            centre.x
        );
        assert!((cam.half_width_at(0.312).unwrap() - 0.139).abs() < 5e-4);
        let (near, far) = cam.ground_coverage();
        assert!(
            (near - 0.209).abs() < 1e-3 && (far - 0.572).abs() < 1e-3,
            "{near} {far}"
        );
    }

    #[test]
    fn homography_agrees_with_scanlines() {
        let cam = CameraModel::default();
        let (h, g) = (cam.homography(), cam.homography().try_inverse().unwrap());
        let project = |m: &Matrix3<f64>, a: f64, b: f64| {
            let p = m * nalgebra::Vector3::new(a, b, 1.0);
            (p.x / p.z, p.y / p.z)
        };
        for &(u, v) in &[(10.5, 3.5), (160.0, 120.0), (300.25, 230.75)] {
            let (x, y) = project(&g, u, v);
            let line = cam.scanline(v, f64::INFINITY).unwrap();
            assert!((x - line.x).abs() < 1e-12 && (y - line.lateral_at(u)).abs() < 1e-12);
            let (u2, v2) = project(&h, x, y);
            assert!((u2 - u).abs() < 1e-9 && (v2 - v).abs() < 1e-9);
        }
    }

    #[test]
    fn scanlines_match_explicit_ray_casting() {
        // An independent derivation: the ray through pixel (u, v), built from the camera axes in
        // the robot frame (x forward, y left, z up), meets the ground z = 0.
        let cam = CameraModel {
            width: 160,
            height: 120,
            mount_height_m: 0.2,
            mount_forward_m: 0.1,
            tilt_deg: 30.0,
            hfov_deg: 70.0,
            ..Default::default()
        };
        let f = cam.focal_px();
        let (s, c) = cam.tilt_deg.to_radians().sin_cos();
        let forward = [c, 0.0, -s];
        let right = [0.0, -1.0, 0.0];
        let down = [-s, 0.0, -c];
        for &(u, v) in &[(3.0, 40.0), (80.0, 60.0), (150.5, 119.0)] {
            let (du, dv) = ((u - 80.0) / f, (v - 60.0) / f);
            let ray: Vec<f64> = (0..3)
                .map(|i| forward[i] + du * right[i] + dv * down[i])
                .collect();
            let t = cam.mount_height_m / -ray[2];
            let (x, y) = (cam.mount_forward_m + t * ray[0], t * ray[1]);
            let line = cam.scanline(v, f64::INFINITY).unwrap();
            assert!(
                (line.x - x).abs() < 1e-12 && (line.lateral_at(u) - y).abs() < 1e-12,
                "({u}, {v}): {line:?} vs ({x}, {y})"
            );
        }
        // Above the vanishing line (30° tilt, about 25° vertical half-angle: row 0 looks 5° down, so
        // every row sees the ground); with a 10° tilt the top rows see the sky.
        let sky = CameraModel {
            tilt_deg: 10.0,
            ..CameraModel::default()
        };
        assert!(sky.scanline(0.0, f64::INFINITY).is_none());
        assert!(sky.scanline(239.0, f64::INFINITY).is_some());
    }

    #[test]
    fn horizon_row_rejects_distances_outside_the_image() {
        let cam = CameraModel::default();
        assert_eq!(cam.horizon_row(0.312).unwrap(), 120);
        let err = cam.horizon_row(0.1).unwrap_err();
        assert_eq!(err.field, "horizon_m");
        assert!(err.message.contains("0.2093"), "{}", err.message);
        assert!(cam.horizon_row(0.9).is_err());
        assert!(cam.check_row(240).is_err());
    }

    #[test]
    fn farthest_visible_point_is_a_far_corner() {
        let cam = CameraModel::default();
        let (_, far) = cam.ground_coverage();
        let corner = cam.image_to_ground(0.0, 0.0).unwrap();
        assert_eq!(cam.farthest_visible_m(), corner.0.hypot(corner.1));
        assert!(
            cam.farthest_visible_m() > far,
            "the corners see farther than straight ahead"
        );
        assert!(
            (cam.farthest_visible_m() - 0.6219).abs() < 1e-4,
            "{}",
            cam.farthest_visible_m()
        );
        assert_eq!(
            CameraModel {
                tilt_deg: 10.0,
                ..cam
            }
            .farthest_visible_m(),
            f64::INFINITY
        );
    }

    #[test]
    fn pan_turns_the_ground_frame_about_the_pan_axis() {
        let cam = CameraModel::default();
        let pan = 0.6f64;
        // The pan axis itself does not move, and the camera's straight-ahead points lie on the ray
        // from the axis at the pan angle.
        let (ax, ay) = cam.pan_to_robot(pan, (cam.mount_forward_m, 0.0));
        assert!((ax - cam.mount_forward_m).abs() < 1e-15 && ay.abs() < 1e-15);
        let ahead = cam.pan_to_robot(pan, (0.4, 0.0));
        assert!((cam.bearing_from_pan_axis(ahead) - pan).abs() < 1e-12);
        let (px, py) = (0.31, -0.07);
        let back = cam.robot_to_pan(pan, cam.pan_to_robot(pan, (px, py)));
        assert!((back.0 - px).abs() < 1e-15 && (back.1 - py).abs() < 1e-15);
        assert_eq!(cam.pan_to_robot(0.0, (px, py)), (px, py));
        assert_eq!(cam.pan_frame_origin(0.0), (0.0, 0.0));
    }

    #[test]
    fn the_pan_widens_the_half_width_seen_on_a_ground_line() {
        let cam = CameraModel::default();
        let fixed = cam.half_width_at(0.312).unwrap();
        let none = cam.half_width_with_pan(0.312, 0.0).unwrap();
        assert!((none - fixed).abs() < 1e-3, "{none} vs {fixed}");
        let panned = cam.half_width_with_pan(0.312, 45f64.to_radians()).unwrap();
        assert!(
            panned > 2.0 * fixed,
            "panning 45° reaches {panned} m, the fixed camera {fixed} m"
        );
        // A ground line nearer than the fixed view starts is seen once the camera turns.
        assert!(cam
            .half_width_at(0.19)
            .is_some_and(|_| !cam.sees(0.0, (0.19, 0.0))));
        assert!(
            cam.half_width_with_pan(0.19, 90f64.to_radians()).is_none(),
            "straight ahead stays unseen"
        );
        assert!(cam.sees(1.0, cam.pan_to_robot(1.0, (0.3, 0.0))));
    }

    #[test]
    fn pan_joint_is_rate_limited_and_clamped() {
        let joint = PanJoint {
            range_deg: 30.0,
            rate_deg_s: 100.0,
        };
        let step = joint.step(0.0, 1.0, 0.04);
        assert!((step - 4f64.to_radians()).abs() < 1e-12, "{step}");
        assert!((joint.step(0.5, 1.0, 1.0) - 30f64.to_radians()).abs() < 1e-12);
        assert_eq!(joint.step(0.2, 0.2, 0.04), 0.2);
        let bad = CameraModel {
            pan: PanJoint {
                range_deg: 200.0,
                ..Default::default()
            },
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "pan.range_deg");
    }

    #[test]
    fn the_lens_maps_both_ways_and_a_folding_lens_is_refused() {
        let cam = CameraModel {
            k1: 0.2,
            k2: -0.05,
            ..Default::default()
        };
        for &(u, v) in &[(0.0, 0.0), (10.5, 200.25), (160.0, 120.0), (319.0, 5.0)] {
            let (a, b) = cam.undistort(u, v);
            let (u2, v2) = cam.distort(a, b);
            assert!(
                (u2 - u).abs() < 1e-9 && (v2 - v).abs() < 1e-9,
                "({u}, {v}) -> ({a}, {b}) -> ({u2}, {v2})"
            );
        }
        let (a, _) = cam.undistort(0.0, 120.0);
        assert!(
            a < -1.0,
            "barrel: the left edge sees beyond the pinhole's left edge ({a})"
        );
        assert!(cam.lens_margin_px() > 1.0 && CameraModel::default().lens_margin_px() == 0.0);
        assert_eq!(CameraModel::default().undistort(3.25, 7.5), (3.25, 7.5));
        let padded = cam.pinhole_with_margin(10);
        assert!(
            (padded.focal_px() - cam.focal_px()).abs() < 1e-9
                && padded.width == 340
                && !padded.has_lens_distortion()
        );
        // A ground point seen through the lens: image_to_ground undoes the lens.
        let (x, y) = CameraModel::default()
            .image_to_ground(a, cam.undistort(0.0, 120.0).1)
            .unwrap();
        let (x2, y2) = cam.image_to_ground(0.0, 120.0).unwrap();
        assert!((x - x2).abs() < 1e-12 && (y - y2).abs() < 1e-12);
        let folded = CameraModel {
            k1: -0.5,
            hfov_deg: 120.0,
            ..Default::default()
        };
        let e = folded.validate().unwrap_err();
        assert_eq!(e.field, "k1");
        assert!(e.message.contains("folds"), "{e}");
    }

    #[test]
    fn validation_names_the_field() {
        let cam = CameraModel {
            tilt_deg: -3.0,
            ..Default::default()
        };
        assert_eq!(cam.validate().unwrap_err().field, "tilt_deg");
        let cam = CameraModel {
            width: 2,
            ..Default::default()
        };
        assert_eq!(cam.validate().unwrap_err().field, "width");
    }
}
