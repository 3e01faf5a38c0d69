//! The camera renderer: an 8-bit grey image of the painted band, anti-aliased by pixel-area coverage.
//!
//! Because the camera has no roll, every image line `v` sees a straight ground line, and along it
//! the ground coordinate is affine in `u` (see `protocol::camera::Scanline`). So the renderer
//! works per scanline, not per pixel: it intersects each pixel-boundary scanline with the band
//! exactly (`Primitive::band_intervals`), then fills each row between two scanlines: memset for
//! the ground and the band's interior, and for the few edge pixels the exact area of the pixel on
//! the band's side of the edge, taken as straight between the two scanlines. A sub-pixel move of
//! the line therefore changes the image continuously. Rows where the band changes topology (a line
//! end, an edge of the image) fall back to averaging four sub-scanlines.

use crate::kinematics::Pose;
use crate::track::{Primitive, Track, Vec2};
use protocol::config::LineStyle;
use protocol::{CameraModel, Scanline};

/// Ground farther than this is not drawn (rows near the vanishing line).
const MAX_RANGE_M: f64 = 30.0;
/// Sub-scanlines per row in the fallback.
const SUBLINES: usize = 4;

/// Everything about the picture that does not change from frame to frame.
#[derive(Clone, Debug)]
pub struct Renderer {
    camera: CameraModel,
    width: usize,
    height: usize,
    half_width: f64,
    line_level: u8,
    ground_level: u8,
    /// Scanlines at the pixel boundaries v = 0..=height (None: sky).
    boundaries: Vec<Option<Scanline>>,
}

/// Reusable buffers, so a frame allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct RenderScratch {
    candidates: Vec<Primitive>,
    intervals: Vec<(f64, f64)>,
    starts: Vec<usize>,
    sub: Vec<(f64, f64)>,
    coverage: Vec<f32>,
}

/// The world-frame ground line of a scanline for a given pose, parametrised by image column.
#[derive(Clone, Copy)]
struct WorldLine {
    origin: Vec2,
    dir: Vec2,
    metres_per_px: f64,
}

impl Renderer {
    pub fn new(camera: &CameraModel, line: &LineStyle) -> Renderer {
        let height = camera.height as usize;
        let boundaries = (0..=height).map(|v| camera.scanline(v as f64, MAX_RANGE_M)).collect();
        Renderer {
            camera: camera.clone(),
            width: camera.width as usize,
            height,
            half_width: line.width_m / 2.0,
            line_level: line.line_level,
            ground_level: line.ground_level,
            boundaries,
        }
    }

    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    pub fn frame_len(&self) -> usize {
        self.width * self.height
    }

    fn world_line(scan: &Scanline, pose: &Pose) -> WorldLine {
        let (s, c) = pose.theta.sin_cos();
        let forward = Vec2::new(c, s);
        let left = Vec2::new(-s, c);
        let p = Vec2::new(pose.x, pose.y);
        WorldLine { origin: p + forward * scan.x + left * (scan.centre_u * scan.metres_per_px), dir: -left, metres_per_px: scan.metres_per_px }
    }

    /// Band intervals along `line`, in image columns clipped to [0, width], sorted and merged.
    fn intervals_on(&self, candidates: &[Primitive], line: &WorldLine, out: &mut Vec<(f64, f64)>) {
        let start = out.len();
        let w = self.width as f64;
        let inv = 1.0 / line.metres_per_px;
        for prim in candidates {
            prim.band_intervals(line.origin, line.dir, self.half_width, |t0, t1| {
                let (a, b) = ((t0 * inv).max(0.0), (t1 * inv).min(w));
                if a < b {
                    out.push((a, b));
                }
            });
        }
        let list = &mut out[start..];
        if list.len() > 1 {
            list.sort_by(|a, b| a.0.total_cmp(&b.0));
            // Merge overlapping or touching intervals (pieces meet at joints).
            let mut merged = start;
            for i in start + 1..out.len() {
                let (a, b) = out[i];
                if a <= out[merged].1 + 1e-9 {
                    out[merged].1 = out[merged].1.max(b);
                } else {
                    merged += 1;
                    out[merged] = (a, b);
                }
            }
            out.truncate(merged + 1);
        }
    }

    /// Renders the view from `pose` into `out` (row-major, `width × height`). Returns whether any
    /// part of the line is in the frame.
    pub fn render(&self, track: &Track, pose: &Pose, out: &mut [u8], scratch: &mut RenderScratch) -> bool {
        assert_eq!(out.len(), self.frame_len(), "frame buffer has the wrong size");
        self.collect_candidates(track, pose, scratch);
        let RenderScratch { candidates, intervals, starts, sub, coverage } = scratch;
        intervals.clear();
        starts.clear();
        for scan in &self.boundaries {
            starts.push(intervals.len());
            if let (Some(scan), false) = (scan, candidates.is_empty()) {
                self.intervals_on(candidates, &Self::world_line(scan, pose), intervals);
            }
        }
        starts.push(intervals.len());
        let visible = !intervals.is_empty();
        let (ground, line) = (self.ground_level, self.line_level);
        for (row, pixels) in out.chunks_exact_mut(self.width).enumerate() {
            pixels.fill(ground);
            let top = &intervals[starts[row]..starts[row + 1]];
            let bottom = &intervals[starts[row + 1]..starts[row + 2]];
            if top.is_empty() && bottom.is_empty() {
                continue;
            }
            let both_ground = self.boundaries[row].is_some() && self.boundaries[row + 1].is_some();
            if top.len() == bottom.len() && both_ground {
                for (&(a0, b0), &(a1, b1)) in top.iter().zip(bottom) {
                    self.fill_trapezoid(pixels, a0, a1, b0, b1);
                }
            } else {
                self.fill_supersampled(row, candidates, pose, pixels, sub, coverage);
            }
        }
        let _ = line;
        visible
    }

    /// Pieces of the track whose band may appear in the frame: a box test against the ground footprint.
    fn collect_candidates(&self, track: &Track, pose: &Pose, scratch: &mut RenderScratch) {
        let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        let w = self.width as f64;
        for scan in self.boundaries.iter().flatten().step_by(self.height.max(1)).chain(self.boundaries.iter().flatten().last()) {
            let line = Self::world_line(scan, pose);
            for u in [0.0, w] {
                let p = line.origin + line.dir * (u * line.metres_per_px);
                lo = lo.inf(&p);
                hi = hi.sup(&p);
            }
        }
        scratch.candidates.clear();
        if lo.x.is_finite() {
            scratch.candidates.extend(track.pieces_near(lo, hi, self.half_width).map(|p| p.prim));
        }
    }

    #[inline]
    fn blend(&self, coverage: f64) -> u8 {
        let (g, l) = (self.ground_level as f64, self.line_level as f64);
        (g + (l - g) * coverage.clamp(0.0, 1.0) + 0.5) as u8
    }

    /// Fills the band between a left edge going from column `a0` (top) to `a1` (bottom) and a right
    /// edge from `b0` to `b1`, with exact area coverage of each edge pixel.
    fn fill_trapezoid(&self, pixels: &mut [u8], a0: f64, a1: f64, b0: f64, b1: f64) {
        let w = self.width;
        let inner_lo = (a0.max(a1).ceil() as usize).min(w);
        let inner_hi = (b0.min(b1).floor() as usize).min(w);
        if inner_lo < inner_hi {
            pixels[inner_lo..inner_hi].fill(self.line_level);
        }
        let left_edge = (a0.min(a1).floor() as usize).min(w)..inner_lo.min(w).max(a0.min(a1).floor() as usize);
        let right_start = (b0.min(b1).floor() as usize).min(w).max(inner_lo.min(w));
        let right_edge = right_start..(b0.max(b1).ceil() as usize).min(w);
        let bright = self.line_level > self.ground_level;
        for j in left_edge.chain(right_edge) {
            let cov = right_of_edge(j, a0, a1) - right_of_edge(j, b0, b1);
            let value = self.blend(cov);
            let px = &mut pixels[j];
            *px = if bright { (*px).max(value) } else { (*px).min(value) };
        }
    }

    /// Fallback for rows where the band's topology changes: average the 1-D coverage of
    /// `SUBLINES` scanlines inside the row.
    fn fill_supersampled(&self, row: usize, candidates: &[Primitive], pose: &Pose, pixels: &mut [u8], sub: &mut Vec<(f64, f64)>, coverage: &mut Vec<f32>) {
        coverage.clear();
        coverage.resize(self.width, 0.0);
        let weight = 1.0 / SUBLINES as f64;
        for k in 0..SUBLINES {
            let v = row as f64 + (k as f64 + 0.5) * weight;
            let Some(scan) = self.camera.scanline(v, MAX_RANGE_M) else { continue };
            sub.clear();
            self.intervals_on(candidates, &Self::world_line(&scan, pose), sub);
            for &(a, b) in sub.iter() {
                let (ja, jb) = (a.floor() as usize, (b.ceil() as usize).min(self.width));
                for j in ja..jb {
                    let overlap = (b.min(j as f64 + 1.0) - a.max(j as f64)).max(0.0);
                    coverage[j] += (overlap * weight) as f32;
                }
            }
        }
        for (px, &c) in pixels.iter_mut().zip(coverage.iter()) {
            if c > 0.0 {
                *px = self.blend(c as f64);
            }
        }
    }
}

/// Fraction of pixel column `j` (the unit square `[j, j+1] × [0, 1]`) lying right of the straight
/// edge that crosses the top at column `e0` and the bottom at `e1`.
#[inline]
fn right_of_edge(j: usize, e0: f64, e1: f64) -> f64 {
    // ∫₀¹ clamp(j + 1 − e(t), 0, 1) dt with e linear; G is the antiderivative of clamp(x, 0, 1).
    #[inline]
    fn g(x: f64) -> f64 {
        if x <= 0.0 {
            0.0
        } else if x < 1.0 {
            0.5 * x * x
        } else {
            x - 0.5
        }
    }
    let c = j as f64 + 1.0;
    let d = e1 - e0;
    if d.abs() < 1e-9 {
        (c - e0).clamp(0.0, 1.0)
    } else {
        (g(c - e0) - g(c - e1)) / d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::builtin;

    fn render(track: &Track, pose: Pose, camera: &CameraModel) -> Vec<u8> {
        let r = Renderer::new(camera, &LineStyle::default());
        let mut out = vec![0; r.frame_len()];
        r.render(track, &pose, &mut out, &mut RenderScratch::default());
        out
    }

    #[test]
    fn edge_coverage_is_exact_for_slanted_and_vertical_edges() {
        assert!((right_of_edge(0, 0.5, 0.5) - 0.5).abs() < 1e-12);
        // An edge from the top-left corner to the bottom-right corner leaves half the pixel on each side.
        assert!((right_of_edge(3, 3.0, 4.0) - 0.5).abs() < 1e-12);
        assert!((right_of_edge(3, 0.0, 1.0) - 1.0).abs() < 1e-12);
        assert!(right_of_edge(3, 7.0, 9.0).abs() < 1e-12);
    }

    #[test]
    fn straight_line_ahead_is_centred_and_as_wide_as_the_camera_predicts() {
        let cam = CameraModel::default();
        let track = builtin::straight(10.0).unwrap();
        let frame = render(&track, Pose { x: 0.0, y: 0.0, theta: 0.0 }, &cam);
        let row = 120;
        let line = &frame[row * 320..(row + 1) * 320];
        let scan = cam.scanline(row as f64 + 0.5, f64::INFINITY).unwrap();
        let expected_px = 0.02 / scan.metres_per_px;
        let (g, l) = (40.0, 230.0);
        let covered: f64 = line.iter().map(|&p| (p as f64 - g) / (l - g)).sum();
        assert!((covered - expected_px).abs() < 0.05, "covered {covered} px, expected {expected_px}");
        let centroid: f64 = line.iter().enumerate().map(|(j, &p)| (j as f64 + 0.5) * (p as f64 - g)).sum::<f64>()
            / line.iter().map(|&p| p as f64 - g).sum::<f64>();
        assert!((centroid - 160.0).abs() < 1e-3, "centroid {centroid}");
    }

    #[test]
    fn sub_pixel_lateral_moves_change_the_image_continuously() {
        let cam = CameraModel::default();
        let track = builtin::straight(10.0).unwrap();
        let base = render(&track, Pose { x: 0.0, y: 0.0, theta: 0.0 }, &cam);
        // The finest ground resolution is at the bottom row: a move of `step` shifts the edges by
        // at most step/mpp pixels there, so no pixel may change by more than that fraction of the contrast.
        let mpp = cam.scanline(240.0, f64::INFINITY).unwrap().metres_per_px;
        for step in [0.0001, 0.00002] {
            let moved = render(&track, Pose { x: 0.0, y: step, theta: 0.0 }, &cam);
            let diff = base.iter().zip(&moved).map(|(&a, &b)| (a as i32 - b as i32).abs()).max().unwrap();
            let bound = (190.0 * step / mpp).ceil() as i32 + 1;
            assert!(diff > 0 && diff <= bound, "a {step} m move changed a pixel by {diff} levels (bound {bound})");
        }
    }

    #[test]
    fn line_out_of_view_renders_plain_ground() {
        let cam = CameraModel::default();
        let track = builtin::straight(10.0).unwrap();
        let r = Renderer::new(&cam, &LineStyle::default());
        let mut out = vec![0; r.frame_len()];
        let visible = r.render(&track, &Pose { x: 0.0, y: 1.0, theta: 0.0 }, &mut out, &mut RenderScratch::default());
        assert!(!visible);
        assert!(out.iter().all(|&p| p == 40));
    }

    #[test]
    fn slanted_line_row_centres_follow_the_ground_geometry() {
        // The line crosses the view at about 11°: each row's centroid must sit where the homography puts it.
        let cam = CameraModel::default();
        let track = builtin::straight(10.0).unwrap();
        let pose = Pose { x: 0.0, y: -0.05, theta: 0.2 };
        let frame = render(&track, pose, &cam);
        for row in [30usize, 120, 200] {
            let line = &frame[row * 320..(row + 1) * 320];
            let w: f64 = line.iter().map(|&p| p as f64 - 40.0).sum();
            let centroid: f64 = line.iter().enumerate().map(|(j, &p)| (j as f64 + 0.5) * (p as f64 - 40.0)).sum::<f64>() / w;
            let scan = cam.scanline(row as f64 + 0.5, f64::INFINITY).unwrap();
            // Ground line x = scan.x in the robot frame meets the world line y = 0 at lateral y_r:
            let (s, c) = pose.theta.sin_cos();
            // world y = pose.y + x s + y_r c = 0
            let y_r = -(pose.y + scan.x * s) / c;
            let expected = scan.column_of(y_r);
            assert!((centroid - expected).abs() < 0.1, "row {row}: {centroid} vs {expected}");
        }
    }
}
