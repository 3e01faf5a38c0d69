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
use crate::track::geometry::{Band, BandAlong};
use crate::track::{Track, Vec2};
use protocol::config::LineStyle;
use protocol::{CameraModel, Scanline};

/// Ground farther than this is not drawn (rows near the vanishing line).
const MAX_RANGE_M: f64 = 30.0;
/// Sub-scanlines per row in the fallback.
const SUBLINES: usize = 4;
/// Slack (m) on the forward reach of a candidate band, far above the rounding of world coordinates.
const REACH_MARGIN_M: f64 = 1e-6;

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
    /// The fallback's `SUBLINES` scanlines inside each row, row after row (None: sky).
    sublines: Vec<Option<Scanline>>,
}

/// A painted band that is not part of the track's line, with the box around it (world frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mark {
    pub band: Band,
    pub lo: Vec2,
    pub hi: Vec2,
}

/// Reusable buffers, so a frame allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct RenderScratch {
    candidates: Vec<BandAlong>,
    /// For each candidate, the range of forward distances (robot frame) its band can occupy:
    /// scanlines outside it cannot meet the band and are not intersected with it.
    reach: Vec<(f64, f64)>,
    intervals: Vec<(f64, f64)>,
    starts: Vec<usize>,
    sub: Vec<(f64, f64)>,
    coverage: Vec<f32>,
    /// One row at the ground level, for [`Renderer::accumulate_marks`].
    row: Vec<u8>,
}

/// The robot's position and axes in the world, computed once per frame.
#[derive(Clone, Copy)]
struct PoseFrame {
    position: Vec2,
    forward: Vec2,
    left: Vec2,
}

impl PoseFrame {
    fn new(pose: &Pose) -> PoseFrame {
        let (s, c) = pose.theta.sin_cos();
        PoseFrame {
            position: Vec2::new(pose.x, pose.y),
            forward: Vec2::new(c, s),
            left: Vec2::new(-s, c),
        }
    }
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
        let boundaries = (0..=height)
            .map(|v| camera.scanline(v as f64, MAX_RANGE_M))
            .collect();
        let weight = 1.0 / SUBLINES as f64;
        let sublines = (0..height)
            .flat_map(|row| {
                (0..SUBLINES).map(move |k| {
                    camera.scanline(row as f64 + (k as f64 + 0.5) * weight, MAX_RANGE_M)
                })
            })
            .collect();
        Renderer {
            camera: camera.clone(),
            width: camera.width as usize,
            height,
            half_width: line.width_m / 2.0,
            line_level: line.line_level,
            ground_level: line.ground_level,
            boundaries,
            sublines,
        }
    }

    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// The grey level of the ground (outside every band).
    pub fn ground_level(&self) -> u8 {
        self.ground_level
    }

    pub fn frame_len(&self) -> usize {
        self.width * self.height
    }

    #[inline]
    fn world_line(scan: &Scanline, frame: &PoseFrame) -> WorldLine {
        WorldLine {
            origin: frame.position
                + frame.forward * scan.x
                + frame.left * (scan.centre_u * scan.metres_per_px),
            dir: -frame.left,
            metres_per_px: scan.metres_per_px,
        }
    }

    /// Band intervals along `line` (at forward distance `x`), in image columns clipped to
    /// [0, width], sorted and merged.
    fn intervals_on(
        &self,
        candidates: &[BandAlong],
        reach: &[(f64, f64)],
        x: f64,
        line: &WorldLine,
        out: &mut Vec<(f64, f64)>,
    ) {
        let start = out.len();
        let w = self.width as f64;
        let inv = 1.0 / line.metres_per_px;
        for (band, &(near, far)) in candidates.iter().zip(reach) {
            if x < near || x > far {
                continue;
            }
            band.intervals(line.origin, |t0, t1| {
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

    /// Renders the view of the camera panned by `pan` (rad, left positive): the unpanned camera's
    /// view from the pose of the panned ground frame (`CameraModel::pan_frame_origin`), so every
    /// pixel↔ground fact stays in `protocol::camera`. At `pan == 0` this is exactly [`Self::render`].
    pub fn render_panned(
        &self,
        track: &Track,
        pose: &Pose,
        pan: f64,
        out: &mut [u8],
        scratch: &mut RenderScratch,
    ) -> bool {
        if pan == 0.0 {
            return self.render(track, pose, out, scratch);
        }
        self.render(track, &self.panned_pose(pose, pan), out, scratch)
    }

    /// The pose from which the unpanned camera sees what the camera panned by `pan` sees.
    pub fn panned_pose(&self, pose: &Pose, pan: f64) -> Pose {
        if pan == 0.0 {
            return *pose;
        }
        let (ox, oy) = self.camera.pan_frame_origin(pan);
        let (s, c) = pose.theta.sin_cos();
        Pose {
            x: pose.x + c * ox - s * oy,
            y: pose.y + s * ox + c * oy,
            theta: pose.theta + pan,
        }
    }

    /// Renders painted marks other than the track's line (`crate::world`: worn line, crossings,
    /// distractors, patches) from `pose` through the very same exact band path, so they are
    /// anti-aliased like the line. Returns whether any of them is in the frame.
    pub fn render_marks(
        &self,
        marks: &[Mark],
        pose: &Pose,
        out: &mut [u8],
        scratch: &mut RenderScratch,
    ) -> bool {
        self.render_marks_with_spans(marks, pose, out, None, scratch)
    }

    /// [`Self::render_marks`], also giving in `spans[row]` the columns of each row the marks
    /// may cover (outside them the row is at the ground level; empty: none).
    pub fn render_marks_with_spans(
        &self,
        marks: &[Mark],
        pose: &Pose,
        out: &mut [u8],
        spans: Option<&mut [(u32, u32)]>,
        scratch: &mut RenderScratch,
    ) -> bool {
        assert_eq!(
            out.len(),
            self.frame_len(),
            "frame buffer has the wrong size"
        );
        let frame = PoseFrame::new(pose);
        self.collect_marks(marks, &frame, scratch);
        let Some(spans) = spans else {
            return self.fill_candidates(&frame, out, scratch);
        };
        assert_eq!(spans.len(), self.height, "one span per row");
        let visible = self.boundary_intervals(&frame, scratch);
        out.fill(self.ground_level);
        for ((row, pixels), span) in out
            .chunks_exact_mut(self.width)
            .enumerate()
            .zip(spans.iter_mut())
        {
            *span = self
                .fill_bands(row, &frame, pixels, scratch)
                .map_or((0, 0), |(lo, hi)| (lo as u32, hi as u32));
        }
        visible
    }

    /// Adds the frame [`Self::render_marks`] would draw, less the ground level, to `sum` (mod
    /// 2^16), touching only the columns the marks reach on each row; `spans[row]` grows to hold
    /// the columns touched. Returns whether any mark is in the frame.
    pub fn accumulate_marks(
        &self,
        marks: &[Mark],
        pose: &Pose,
        sum: &mut [u16],
        spans: &mut [(u32, u32)],
        scratch: &mut RenderScratch,
    ) -> bool {
        assert_eq!(sum.len(), self.frame_len(), "sum buffer has the wrong size");
        assert_eq!(spans.len(), self.height, "one span per row");
        let frame = PoseFrame::new(pose);
        self.collect_marks(marks, &frame, scratch);
        let visible = self.boundary_intervals(&frame, scratch);
        let ground = self.ground_level;
        let mut row = std::mem::take(&mut scratch.row);
        row.clear();
        row.resize(self.width, ground);
        for (i, sums) in sum.chunks_exact_mut(self.width).enumerate() {
            let Some((lo, hi)) = self.fill_bands(i, &frame, &mut row, scratch) else {
                continue;
            };
            let span = &mut spans[i];
            *span = (span.0.min(lo as u32), span.1.max(hi as u32));
            for (s, p) in sums[lo..hi].iter_mut().zip(&mut row[lo..hi]) {
                *s = s.wrapping_add((*p as u16).wrapping_sub(ground as u16));
                *p = ground;
            }
        }
        scratch.row = row;
        visible
    }

    /// The marks whose box meets the frame's ground footprint, each with the range of forward
    /// distances its box spans (scanlines outside it cannot meet the mark).
    fn collect_marks(&self, marks: &[Mark], frame: &PoseFrame, scratch: &mut RenderScratch) {
        scratch.candidates.clear();
        scratch.reach.clear();
        if let Some((lo, hi)) = self.footprint(frame) {
            for m in marks
                .iter()
                .filter(|m| m.lo.x <= hi.x && m.hi.x >= lo.x && m.lo.y <= hi.y && m.hi.y >= lo.y)
            {
                scratch.candidates.push(m.band.along(-frame.left));
                scratch.reach.push(forward_reach(frame, m.lo, m.hi));
            }
        }
    }

    /// Renders the view from `pose` into `out` (row-major, `width × height`). Returns whether any
    /// part of the line is in the frame.
    pub fn render(
        &self,
        track: &Track,
        pose: &Pose,
        out: &mut [u8],
        scratch: &mut RenderScratch,
    ) -> bool {
        assert_eq!(
            out.len(),
            self.frame_len(),
            "frame buffer has the wrong size"
        );
        let frame = PoseFrame::new(pose);
        self.collect_candidates(track, &frame, scratch);
        self.fill_candidates(&frame, out, scratch)
    }

    /// Fills the frame with the ground and the candidate bands (`scratch.candidates`, each with
    /// its forward reach in `scratch.reach`).
    fn fill_candidates(
        &self,
        frame: &PoseFrame,
        out: &mut [u8],
        scratch: &mut RenderScratch,
    ) -> bool {
        let visible = self.boundary_intervals(frame, scratch);
        // One memset for the whole ground, then only the band's pixels per row.
        out.fill(self.ground_level);
        for (row, pixels) in out.chunks_exact_mut(self.width).enumerate() {
            self.fill_bands(row, frame, pixels, scratch);
        }
        visible
    }

    /// The candidate bands' intervals on every pixel-boundary scanline (`scratch.intervals`,
    /// scanline `v`'s from `scratch.starts[v]`); whether there is any.
    fn boundary_intervals(&self, frame: &PoseFrame, scratch: &mut RenderScratch) -> bool {
        let RenderScratch {
            candidates,
            reach,
            intervals,
            starts,
            ..
        } = scratch;
        intervals.clear();
        starts.clear();
        for scan in &self.boundaries {
            starts.push(intervals.len());
            if let (Some(scan), false) = (scan, candidates.is_empty()) {
                self.intervals_on(
                    candidates,
                    reach,
                    scan.x,
                    &Self::world_line(scan, frame),
                    intervals,
                );
            }
        }
        starts.push(intervals.len());
        !intervals.is_empty()
    }

    /// Draws the bands on image row `row` into `pixels` (which hold the ground level outside
    /// them), from [`Self::boundary_intervals`]; returns the columns it may have changed.
    #[inline(always)]
    fn fill_bands(
        &self,
        row: usize,
        frame: &PoseFrame,
        pixels: &mut [u8],
        scratch: &mut RenderScratch,
    ) -> Option<(usize, usize)> {
        let RenderScratch {
            candidates,
            reach,
            intervals,
            starts,
            sub,
            coverage,
            ..
        } = scratch;
        let top = &intervals[starts[row]..starts[row + 1]];
        let bottom = &intervals[starts[row + 1]..starts[row + 2]];
        if top.is_empty() && bottom.is_empty() {
            return None;
        }
        let both_ground = self.boundaries[row].is_some() && self.boundaries[row + 1].is_some();
        if top.len() == bottom.len() && both_ground {
            let combine = top.len() > 1;
            for (&(a0, b0), &(a1, b1)) in top.iter().zip(bottom) {
                self.fill_trapezoid(pixels, (a0, a1), (b0, b1), combine);
            }
            // The intervals are sorted and merged: the first starts leftmost, the last ends rightmost.
            let (first, last) = (
                top[0].0.min(bottom[0].0),
                top[top.len() - 1].1.max(bottom[bottom.len() - 1].1),
            );
            Some((
                floor_pos(first).min(self.width),
                ceil_pos(last).min(self.width),
            ))
        } else {
            Some(self.fill_supersampled(row, (candidates, reach), frame, pixels, sub, coverage))
        }
    }

    /// Pieces of the track whose band may appear in the frame: a box test against the ground footprint.
    fn collect_candidates(&self, track: &Track, frame: &PoseFrame, scratch: &mut RenderScratch) {
        scratch.candidates.clear();
        scratch.reach.clear();
        if let Some((lo, hi)) = self.footprint(frame) {
            let hw = self.half_width;
            for piece in track.pieces_near(lo, hi, hw) {
                scratch
                    .candidates
                    .push(Band::with_rays(&piece.prim, hw, piece.rays).along(-frame.left));
                // The band lies in the piece's box grown by the half-width.
                scratch.reach.push(forward_reach(
                    frame,
                    piece.lo - Vec2::new(hw, hw),
                    piece.hi + Vec2::new(hw, hw),
                ));
            }
        }
    }

    /// The box around the ground the frame sees (world frame); None when it sees only sky.
    fn footprint(&self, frame: &PoseFrame) -> Option<(Vec2, Vec2)> {
        let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        let w = self.width as f64;
        for scan in self
            .boundaries
            .iter()
            .flatten()
            .step_by(self.height.max(1))
            .chain(self.boundaries.iter().flatten().last())
        {
            let line = Self::world_line(scan, frame);
            for u in [0.0, w] {
                let p = line.origin + line.dir * (u * line.metres_per_px);
                lo = lo.inf(&p);
                hi = hi.sup(&p);
            }
        }
        lo.x.is_finite().then_some((lo, hi))
    }

    #[inline]
    fn blend(&self, coverage: f64) -> u8 {
        let (g, l) = (self.ground_level as f64, self.line_level as f64);
        // The saturating cast keeps rounding excursions of the coverage inside 0..=255.
        (g + (l - g) * coverage + 0.5) as u8
    }

    /// Fills the band between a left edge going from column `a0` (top) to `a1` (bottom) and a right
    /// edge from `b0` to `b1`, with exact area coverage of each edge pixel. `combine` is set when
    /// other bands may share pixels of this row.
    #[inline]
    fn fill_trapezoid(
        &self,
        pixels: &mut [u8],
        (a0, a1): (f64, f64),
        (b0, b1): (f64, f64),
        combine: bool,
    ) {
        let w = self.width;
        let (left, right) = (Edge::new(a0, a1), Edge::new(b0, b1));
        let (l_first, l_full, r_first, r_full) = (
            left.first.min(w),
            left.full.min(w),
            right.first.min(w),
            right.full.min(w),
        );
        let bright = self.line_level > self.ground_level;
        let put = |px: &mut u8, cov: f64| {
            let value = self.blend(cov);
            *px = if !combine {
                value
            } else if bright {
                (*px).max(value)
            } else {
                (*px).min(value)
            };
        };
        // Columns touched by the left edge only, by both edges (a band narrower than the edges'
        // spread), wholly inside, and touched by the right edge only.
        let left_only_end = l_full.min(r_first);
        for (j, px) in pixels[l_first..left_only_end].iter_mut().enumerate() {
            put(px, left.right_of(l_first + j));
        }
        let both_end = l_full.min(r_full).max(left_only_end);
        for (j, px) in pixels[left_only_end..both_end].iter_mut().enumerate() {
            let j = left_only_end + j;
            put(px, left.right_of(j) - right.right_of(j));
        }
        let inside_end = r_first.max(both_end);
        if both_end < inside_end {
            fill_run(&mut pixels[both_end..inside_end], self.line_level);
        }
        let right_start = inside_end.max(l_full);
        for (j, px) in pixels[right_start..r_full.max(right_start)]
            .iter_mut()
            .enumerate()
        {
            let j = right_start + j;
            let cov = if j < l_full { left.right_of(j) } else { 1.0 } - right.right_of(j);
            put(px, cov);
        }
    }

    /// Fallback for rows where the band's topology changes: average the 1-D coverage of
    /// `SUBLINES` scanlines inside the row.
    /// Returns the columns it changed.
    fn fill_supersampled(
        &self,
        row: usize,
        (candidates, reach): (&[BandAlong], &[(f64, f64)]),
        frame: &PoseFrame,
        pixels: &mut [u8],
        sub: &mut Vec<(f64, f64)>,
        coverage: &mut Vec<f32>,
    ) -> (usize, usize) {
        // `coverage` is all zero between calls: each call clears the columns it used.
        coverage.resize(self.width, 0.0);
        let weight = 1.0 / SUBLINES as f64;
        let inside = weight as f32;
        let (mut lo, mut hi) = (self.width, 0);
        for scan in self.sublines[row * SUBLINES..(row + 1) * SUBLINES]
            .iter()
            .flatten()
        {
            sub.clear();
            self.intervals_on(
                candidates,
                reach,
                scan.x,
                &Self::world_line(scan, frame),
                sub,
            );
            for &(a, b) in sub.iter() {
                let (ja, jb) = (floor_pos(a), ceil_pos(b).min(self.width));
                if ja >= jb {
                    continue;
                }
                (lo, hi) = (lo.min(ja), hi.max(jb));
                let overlap =
                    |j: usize| ((b.min(j as f64 + 1.0) - a.max(j as f64)).max(0.0) * weight) as f32;
                coverage[ja] += overlap(ja);
                if jb - 1 > ja {
                    // Columns strictly inside the interval are covered whole: overlap 1, exactly.
                    for c in &mut coverage[ja + 1..jb - 1] {
                        *c += inside;
                    }
                    coverage[jb - 1] += overlap(jb - 1);
                }
            }
        }
        for (px, c) in pixels[lo.min(hi)..hi]
            .iter_mut()
            .zip(&mut coverage[lo.min(hi)..hi])
        {
            if *c > 0.0 {
                *px = self.blend(*c as f64);
            }
            *c = 0.0;
        }
        (lo.min(hi), hi)
    }
}

/// The range of forward distances (robot frame) of the box `[lo, hi]`: its corners bound it. The
/// margin covers the rounding of the scanlines' world origins.
fn forward_reach(frame: &PoseFrame, lo: Vec2, hi: Vec2) -> (f64, f64) {
    let (mut near, mut far) = (f64::INFINITY, f64::NEG_INFINITY);
    for (cx, cy) in [(lo.x, lo.y), (lo.x, hi.y), (hi.x, lo.y), (hi.x, hi.y)] {
        let ahead = (Vec2::new(cx, cy) - frame.position).dot(&frame.forward);
        (near, far) = (near.min(ahead), far.max(ahead));
    }
    (near - REACH_MARGIN_M, far + REACH_MARGIN_M)
}

/// A straight edge crossing a pixel row: column `e0` at the row's top, `e1` at its bottom.
#[derive(Clone, Copy, Debug)]
struct Edge {
    e0: f64,
    e1: f64,
    /// 1 / (e1 − e0).
    inv_d: f64,
    /// First column the edge touches.
    first: usize,
    /// First column wholly right of the edge.
    full: usize,
}

/// Sets a run of pixels to `value`. The band's interior is a few pixels long on most rows, where a
/// call to `memset` costs more than the stores: two overlapping word stores cover 8–16 pixels.
#[inline]
fn fill_run(run: &mut [u8], value: u8) {
    let n = run.len();
    if (8..=16).contains(&n) {
        run[..8].copy_from_slice(&[value; 8]);
        run[n - 8..].copy_from_slice(&[value; 8]);
    } else if (4..8).contains(&n) {
        run[..4].copy_from_slice(&[value; 4]);
        run[n - 4..].copy_from_slice(&[value; 4]);
    } else if n > 0 && n < 4 {
        // Three stores cover lengths 1 to 3 (a loop here would be turned back into a memset call).
        (run[0], run[n / 2], run[n - 1]) = (value, value, value);
    } else {
        run.fill(value);
    }
}

/// floor for non-negative finite column values (a 32-bit cast: far cheaper than `as usize` or libm).
#[inline]
fn floor_pos(x: f64) -> usize {
    x as i32 as usize
}

/// ceil for non-negative finite column values.
#[inline]
fn ceil_pos(x: f64) -> usize {
    let t = x as i32;
    (if (t as f64) < x { t + 1 } else { t }) as usize
}

impl Edge {
    #[inline]
    fn new(e0: f64, e1: f64) -> Edge {
        let (first, full) = (floor_pos(e0.min(e1)), ceil_pos(e0.max(e1)));
        // Within one pixel column the area is a trapezoid and needs no 1/d (see `right_of`);
        // an edge over two or more columns has e0 ≠ e1.
        let inv_d = if full <= first + 1 {
            0.0
        } else {
            1.0 / (e1 - e0)
        };
        Edge {
            e0,
            e1,
            inv_d,
            first,
            full,
        }
    }

    /// Fraction of pixel column `j` (the unit square `[j, j+1] × [0, 1]`) right of the edge:
    /// ∫₀¹ clamp(j + 1 − e(t), 0, 1) dt with e linear in t; `g` is the antiderivative of
    /// clamp(x, 0, 1), written without branches (they mispredict on every edge pixel).
    #[inline]
    fn right_of(&self, j: usize) -> f64 {
        #[inline]
        fn g(x: f64) -> f64 {
            let c = x.clamp(0.0, 1.0);
            0.5 * c * c + (x - 1.0).max(0.0)
        }
        let c = j as u32 as f64 + 1.0; // via u32: a u64 → f64 conversion is a long instruction sequence
        if self.inv_d == 0.0 {
            // The edge stays inside column `first`: the part right of it is a trapezoid.
            (c - 0.5 * (self.e0 + self.e1)).clamp(0.0, 1.0)
        } else {
            (g(c - self.e0) - g(c - self.e1)) * self.inv_d
        }
    }
}

#[cfg(test)]
fn right_of_edge(j: usize, e0: f64, e1: f64) -> f64 {
    Edge::new(e0, e1).right_of(j)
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
    fn fill_run_sets_exactly_the_run_at_every_length() {
        for n in 0..40 {
            let mut row = [7u8; 48];
            fill_run(&mut row[3..3 + n], 200);
            assert!(
                row[..3].iter().chain(&row[3 + n..]).all(|&p| p == 7)
                    && row[3..3 + n].iter().all(|&p| p == 200),
                "length {n}"
            );
        }
    }

    #[test]
    fn edge_coverage_is_exact_for_slanted_and_vertical_edges() {
        assert!((right_of_edge(0, 0.5, 0.5) - 0.5).abs() < 1e-12);
        assert!(
            (right_of_edge(2, 2.2, 2.6) - 0.6).abs() < 1e-12,
            "trapezoid inside one column"
        );
        assert!(
            (right_of_edge(2, 2.5, 3.5) - 0.125).abs() < 1e-12,
            "edge across two columns"
        );
        assert!(
            (right_of_edge(3, 2.5, 3.5) - 0.875).abs() < 1e-12,
            "edge across two columns"
        );
        // An edge from the top-left corner to the bottom-right corner leaves half the pixel on each side.
        assert!((right_of_edge(3, 3.0, 4.0) - 0.5).abs() < 1e-12);
        assert!((right_of_edge(3, 0.0, 1.0) - 1.0).abs() < 1e-12);
        assert!(right_of_edge(3, 7.0, 9.0).abs() < 1e-12);
    }

    #[test]
    fn a_panned_camera_sees_the_line_where_the_camera_model_maps_it() {
        // A straight line along the world x axis, the robot beside it heading along it: the line is
        // out of the unpanned view to the left, and panning left by ψ brings it in at the column
        // the camera model predicts through `robot_to_pan`.
        let cam = CameraModel::default();
        let track =
            Track::from_spec(&"straight".parse().unwrap(), std::path::Path::new(".")).unwrap();
        let r = Renderer::new(&cam, &LineStyle::default());
        let pose = Pose {
            x: 0.5,
            y: -0.3,
            theta: 0.0,
        };
        let mut out = vec![0u8; r.frame_len()];
        let mut scratch = RenderScratch::default();
        assert!(
            !r.render(&track, &pose, &mut out, &mut scratch),
            "the line starts out of view"
        );
        let pan = 0.8f64;
        assert!(r.render_panned(&track, &pose, pan, &mut out, &mut scratch));
        let (s, c) = pan.sin_cos();
        let (_, oy) = cam.pan_frame_origin(pan);
        let mut checked = 0;
        for row in 0..240usize {
            let scan = cam.scanline(row as f64 + 0.5, MAX_RANGE_M).unwrap();
            let pixels = &out[row * 320..(row + 1) * 320];
            let bright: Vec<usize> = (0..320).filter(|&j| pixels[j] > 135).collect();
            if bright.is_empty() || bright[0] == 0 || bright[bright.len() - 1] == 319 {
                continue;
            }
            let u = (bright[0] + bright[bright.len() - 1] + 1) as f64 / 2.0;
            // The panned-frame point (scan.x, y) maps to robot y = oy + s·x + c·y, which is 0.3 on the line.
            let y = (0.3 - oy - s * scan.x) / c;
            let (rx, ry) = cam.pan_to_robot(pan, (scan.x, y));
            assert!((ry - 0.3).abs() < 1e-12 && rx > 0.0);
            let expected_u = scan.centre_u - y / scan.metres_per_px;
            assert!(
                (u - expected_u).abs() < 1.0,
                "row {row}: line at column {u}, camera model says {expected_u}"
            );
            checked += 1;
        }
        assert!(checked > 50, "only {checked} rows see the line");
        // Pan 0 renders exactly the unpanned frame.
        let mut a = vec![0u8; r.frame_len()];
        let near = Pose {
            x: 0.5,
            y: -0.05,
            theta: 0.1,
        };
        r.render(&track, &near, &mut out, &mut scratch);
        r.render_panned(&track, &near, 0.0, &mut a, &mut scratch);
        assert_eq!(a, out);
    }

    #[test]
    fn straight_line_ahead_is_centred_and_as_wide_as_the_camera_predicts() {
        let cam = CameraModel::default();
        let track = builtin::straight(10.0).unwrap();
        let frame = render(
            &track,
            Pose {
                x: 0.0,
                y: 0.0,
                theta: 0.0,
            },
            &cam,
        );
        let row = 120;
        let line = &frame[row * 320..(row + 1) * 320];
        let scan = cam.scanline(row as f64 + 0.5, f64::INFINITY).unwrap();
        let expected_px = 0.02 / scan.metres_per_px;
        let (g, l) = (40.0, 230.0);
        let covered: f64 = line.iter().map(|&p| (p as f64 - g) / (l - g)).sum();
        assert!(
            (covered - expected_px).abs() < 0.05,
            "covered {covered} px, expected {expected_px}"
        );
        let centroid: f64 = line
            .iter()
            .enumerate()
            .map(|(j, &p)| (j as f64 + 0.5) * (p as f64 - g))
            .sum::<f64>()
            / line.iter().map(|&p| p as f64 - g).sum::<f64>();
        assert!((centroid - 160.0).abs() < 1e-3, "centroid {centroid}");
    }

    #[test]
    fn sub_pixel_lateral_moves_change_the_image_continuously() {
        let cam = CameraModel::default();
        let track = builtin::straight(10.0).unwrap();
        let base = render(
            &track,
            Pose {
                x: 0.0,
                y: 0.0,
                theta: 0.0,
            },
            &cam,
        );
        // The finest ground resolution is at the bottom row: a move of `step` shifts the edges by
        // at most step/mpp pixels there, so no pixel may change by more than that fraction of the contrast.
        let mpp = cam.scanline(240.0, f64::INFINITY).unwrap().metres_per_px;
        for step in [0.0001, 0.00002] {
            let moved = render(
                &track,
                Pose {
                    x: 0.0,
                    y: step,
                    theta: 0.0,
                },
                &cam,
            );
            let diff = base
                .iter()
                .zip(&moved)
                .map(|(&a, &b)| (a as i32 - b as i32).abs())
                .max()
                .unwrap();
            let bound = (190.0 * step / mpp).ceil() as i32 + 1;
            assert!(
                diff > 0 && diff <= bound,
                "a {step} m move changed a pixel by {diff} levels (bound {bound})"
            );
        }
    }

    #[test]
    fn line_out_of_view_renders_plain_ground() {
        let cam = CameraModel::default();
        let track = builtin::straight(10.0).unwrap();
        let r = Renderer::new(&cam, &LineStyle::default());
        let mut out = vec![0; r.frame_len()];
        let visible = r.render(
            &track,
            &Pose {
                x: 0.0,
                y: 1.0,
                theta: 0.0,
            },
            &mut out,
            &mut RenderScratch::default(),
        );
        assert!(!visible);
        assert!(out.iter().all(|&p| p == 40));
    }

    #[test]
    fn slanted_line_row_centres_follow_the_ground_geometry() {
        // The line crosses the view at about 11°: each row's centroid must sit where the homography puts it.
        let cam = CameraModel::default();
        let track = builtin::straight(10.0).unwrap();
        let pose = Pose {
            x: 0.0,
            y: -0.05,
            theta: 0.2,
        };
        let frame = render(&track, pose, &cam);
        for row in [30usize, 120, 200] {
            let line = &frame[row * 320..(row + 1) * 320];
            let w: f64 = line.iter().map(|&p| p as f64 - 40.0).sum();
            let centroid: f64 = line
                .iter()
                .enumerate()
                .map(|(j, &p)| (j as f64 + 0.5) * (p as f64 - 40.0))
                .sum::<f64>()
                / w;
            let scan = cam.scanline(row as f64 + 0.5, f64::INFINITY).unwrap();
            // Ground line x = scan.x in the robot frame meets the world line y = 0 at lateral y_r:
            let (s, c) = pose.theta.sin_cos();
            // world y = pose.y + x s + y_r c = 0
            let y_r = -(pose.y + scan.x * s) / c;
            let expected = scan.centre_u - y_r / scan.metres_per_px; // the image column of lateral y_r
            assert!(
                (centroid - expected).abs() < 0.1,
                "row {row}: {centroid} vs {expected}"
            );
        }
    }
}
