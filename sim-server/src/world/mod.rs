//! The randomized world (`EnvConfig::randomization`): one episode's draws and how its frames are made.
//!
//! - `marks.rs`: the painted marks (the line with worn gaps, crossings, distractors, patches);
//! - `ground.rs`: the floor's texture, shadows and glare, per pixel in ground coordinates;
//! - `optics.rs`: the episode's camera (pose jitter, lens), motion blur, exposure and gain.
//!
//! Everything is drawn from the environment's own RNG at reset (and the read noise per frame),
//! so frames depend only on the seed and the commands. With every item off the environment never
//! builds an `EpisodeWorld` and renders exactly as before.
//!
//! A frame: the marks are rendered through the renderer's exact band path, on the episode's
//! pinhole camera (enlarged by the lens's margin), as coverage masks (averaged over the
//! sub-exposures when the motion blurs); each row of the ground is then evaluated from the row's
//! affine ground line, the marks laid over it, shadows and glare applied; the lens resamples that
//! pinhole image and exposure, gain and read noise make the grey levels. Where nothing needs a
//! per-pixel scene pass (the line's look, gaps, crossings, distractors, the camera's pose, blur,
//! exposure, gain) the renderer draws the marks straight into the frame at the episode's grey levels.

pub mod ground;
pub mod marks;
pub mod optics;
mod simd;

use crate::kinematics::Pose;
use crate::render::{Mark, RenderScratch, Renderer};
use crate::track::{Track, Vec2};
use ground::{glare_row, Ground, RowLine};
use marks::{uniform, Marks};
use optics::Optics;
use protocol::config::LineStyle;
use protocol::record::WorldDraws;
use protocol::{CameraModel, EnvConfig, ResolvedWorld, Scanline};
use rand_chacha::ChaCha8Rng;

/// Ground farther than this is not drawn (as in the renderer).
const MAX_RANGE_M: f64 = 30.0;

/// Reusable per-frame buffers.
#[derive(Clone, Debug, Default)]
struct Buffers {
    paint: Vec<u8>,
    patches: Vec<u8>,
    sums: Sums,
    /// The columns of each row the paint and the patches may cover.
    paint_spans: Vec<(u32, u32)>,
    patch_spans: Vec<(u32, u32)>,
    scene: Vec<u8>,
    /// The scene's rows paired for the lens pass.
    pairs: Vec<u16>,
    row: Vec<f32>,
}

/// One episode of the randomized world.
#[derive(Clone, Debug)]
pub struct EpisodeWorld {
    pub draws: WorldDraws,
    optics: Optics,
    marks: Marks,
    ground: Ground,
    line_level: f32,
    ground_level: f32,
    patch_level: f32,
    /// Renders the marks: at the episode's grey levels (direct) or as coverage 0..=255.
    renderer: Renderer,
    /// No per-pixel scene pass: the renderer's output is the scene (exposure and gain by table).
    direct: bool,
    /// Scanlines at the row centres of the rendered (pinhole, margin-enlarged) image.
    rows: Vec<Option<Scanline>>,
    buffers: Buffers,
}

/// A grey level drawn around `level`.
fn clamp_level(x: f64) -> f64 {
    x.clamp(0.0, 255.0)
}

impl EpisodeWorld {
    /// Where this episode's marks lie (the picture draws them: `crate::view`).
    pub fn marks(&self) -> &Marks {
        &self.marks
    }

    /// The episode's camera (its pose, field of view and lens drawn around the configured one).
    pub fn camera(&self) -> &CameraModel {
        &self.optics.camera
    }

    /// Draws an episode's world (`items`: the resolved items, at least one on).
    pub fn draw(
        items: &ResolvedWorld,
        config: &EnvConfig,
        track: &Track,
        rng: &mut ChaCha8Rng,
    ) -> EpisodeWorld {
        let optics = Optics::draw(&items.camera, &config.camera, rng);
        let line = &items.line;
        let width = config.line.width_m
            * if line.width_jitter > 0.0 {
                uniform(rng, 1.0 - line.width_jitter, 1.0 + line.width_jitter)
            } else {
                1.0
            };
        let (l, g) = (
            config.line.line_level as f64,
            config.line.ground_level as f64,
        );
        let contrast = if line.contrast_jitter > 0.0 {
            uniform(rng, 1.0 - line.contrast_jitter, 1.0 + line.contrast_jitter)
        } else {
            1.0
        };
        let shift = if line.brightness_jitter > 0.0 {
            uniform(rng, -line.brightness_jitter, line.brightness_jitter)
        } else {
            0.0
        };
        let mid = (l + g) / 2.0;
        let (line_level, ground_level) = (
            clamp_level(mid + (l - mid) * contrast + shift),
            clamp_level(mid + (g - mid) * contrast + shift),
        );
        let marks = Marks::draw(line, track, width / 2.0, rng);
        let patch_level = if marks.patches.is_empty() {
            255.0
        } else {
            uniform(rng, 210.0, 255.0)
        };
        let ground = Ground::draw(&items.ground, track, rng);
        let render_camera = optics.camera.pinhole_with_margin(optics.margin);
        let direct = optics.lens.is_none()
            && marks.patches.is_empty()
            && marks.glares.is_empty()
            && !ground.has_texture()
            && ground.shadow_count == 0;
        let levels = if direct {
            // Grey levels as u8, like the clean renderer's (line and ground stay distinct).
            let (lu, gu) = (line_level.round() as u8, ground_level.round() as u8);
            (
                lu,
                if gu == lu {
                    if lu > 0 {
                        lu - 1
                    } else {
                        1
                    }
                } else {
                    gu
                },
            )
        } else {
            (255, 0)
        };
        let renderer = Renderer::new(
            &render_camera,
            &LineStyle {
                width_m: width,
                line_level: levels.0,
                ground_level: levels.1,
            },
        );
        let rows = (0..render_camera.height)
            .map(|i| render_camera.scanline(i as f64 + 0.5, MAX_RANGE_M))
            .collect();
        let cam = &optics.camera;
        let draws = WorldDraws {
            line_width_m: width,
            line_level: if direct { levels.0 as f64 } else { line_level },
            ground_level: if direct {
                levels.1 as f64
            } else {
                ground_level
            },
            gaps: marks.gaps as f64,
            crossings: marks.crossings as f64,
            distractors: marks.distractors as f64,
            patches: (marks.patches.len() + marks.glares.len()) as f64,
            texture_contrast: items.ground.texture_contrast,
            shadows: ground.shadow_count as f64,
            camera_height_m: cam.mount_height_m,
            tilt_deg: cam.tilt_deg,
            pan_offset_deg: optics.pan_offset.to_degrees(),
            hfov_deg: cam.hfov_deg,
            k1: cam.k1,
            k2: cam.k2,
            exposure_ms: optics.exposure_s * 1000.0,
            brightness: optics.brightness as f64,
            gain_db: optics.gain_db,
            blur_px: 0.0,
        };
        EpisodeWorld {
            draws,
            optics,
            marks,
            ground,
            line_level: line_level as f32,
            ground_level: ground_level as f32,
            patch_level: patch_level as f32,
            renderer,
            direct,
            rows,
            buffers: Buffers::default(),
        }
    }

    /// The frame seen from `pose` with the pan joint at `pan`, moving at (v, ω); returns whether
    /// any painted line (the track's, a crossing or a distractor) is in the rendered view (with a
    /// lens: the margin-enlarged pinhole view). `rng` gives the frame's read noise.
    pub fn render(
        &mut self,
        pose: &Pose,
        pan: f64,
        (v, omega): (f64, f64),
        out: &mut [u8],
        scratch: &mut RenderScratch,
        rng: &mut ChaCha8Rng,
    ) -> bool {
        let blur = self.optics.blur_px(v, omega);
        self.draws.blur_px = blur;
        let count = if self.optics.exposure_s > 0.0 {
            Optics::sub_exposure_count(blur)
        } else {
            1
        };
        let pan = pan + self.optics.pan_offset;
        let poses: Vec<Pose> = if self.optics.exposure_s > 0.0 {
            self.optics
                .sub_exposures(pose, v, omega, count)
                .map(|p| self.renderer.panned_pose(&p, pan))
                .collect()
        } else {
            vec![self.renderer.panned_pose(pose, pan)]
        };
        let len = self.renderer.frame_len();
        let Buffers {
            paint,
            patches,
            sums,
            paint_spans,
            patch_spans,
            scene,
            pairs,
            row,
        } = &mut self.buffers;
        if self.direct {
            let visible = average_renders(
                &self.renderer,
                &self.marks.paint,
                &poses,
                out,
                sums,
                scratch,
            );
            self.optics.expose_frame(out, self.optics.draw_noise(rng));
            return visible;
        }
        paint.resize(len, 0);
        let visible = average_renders(
            &self.renderer,
            &self.marks.paint,
            &poses,
            paint,
            sums,
            scratch,
        );
        std::mem::swap(paint_spans, &mut sums.spans);
        let has_patches = !self.marks.patches.is_empty() && {
            patches.resize(len, 0);
            let any = average_renders(
                &self.renderer,
                &self.marks.patches,
                &poses,
                patches,
                sums,
                scratch,
            );
            std::mem::swap(patch_spans, &mut sums.spans);
            any
        };
        // The ground is taken at the middle of the exposure.
        let middle = if self.optics.exposure_s > 0.0 {
            self.renderer
                .panned_pose(&pose.advance(v, omega, -self.optics.exposure_s / 2.0), pan)
        } else {
            poses[0]
        };
        let lens = self.optics.lens.is_some();
        if lens {
            scene.resize(len, 0);
        }
        let noise = self.optics.draw_noise(rng);
        let composer = Composer {
            rows: &self.rows,
            ground: &self.ground,
            glares: &self.marks.glares,
            optics: &self.optics,
            levels: (self.ground_level, self.line_level, self.patch_level),
            width: self.renderer.camera().width as usize,
            columns: self.optics.lens.as_ref().map(|map| &map.columns_read[..]),
        };
        let target = if lens {
            &mut scene[..len]
        } else {
            &mut out[..]
        };
        composer.compose(
            &middle,
            (paint, paint_spans),
            has_patches.then_some((&patches[..], &patch_spans[..])),
            row,
            target,
            lens,
            noise,
        );
        if let Some(map) = &self.optics.lens {
            self.optics.expose_through(map, scene, pairs, out, noise);
        }
        visible
    }
}

/// The per-pixel scene pass of a frame: each row of the ground evaluated from its affine ground
/// line, the marks laid over it, shadows and glare, then the grey levels (the scene's, for the
/// lens to resample, or the frame's). Compiled twice, for AVX2 and for the portable target, with
/// the same arithmetic (`simd`).
struct Composer<'a> {
    rows: &'a [Option<Scanline>],
    ground: &'a Ground,
    glares: &'a [(Vec2, f64, f64)],
    optics: &'a Optics,
    /// Ground, line and patch grey levels.
    levels: (f32, f32, f32),
    width: usize,
    /// Through a lens, the columns of each row it reads (`LensMap::columns_read`).
    columns: Option<&'a [(u32, u32)]>,
}

impl Composer<'_> {
    #[allow(clippy::too_many_arguments)]
    fn compose(
        &self,
        pose: &Pose,
        paint: Coverage,
        patches: Option<Coverage>,
        row: &mut Vec<f32>,
        out: &mut [u8],
        to_scene: bool,
        noise: usize,
    ) {
        #[cfg(target_arch = "x86_64")]
        if simd::avx2() {
            // SAFETY: the CPU has AVX2.
            return unsafe { self.compose_avx2(pose, paint, patches, row, out, to_scene, noise) };
        }
        self.compose_rows(pose, paint, patches, row, out, to_scene, noise)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn compose_avx2(
        &self,
        pose: &Pose,
        paint: Coverage,
        patches: Option<Coverage>,
        row: &mut Vec<f32>,
        out: &mut [u8],
        to_scene: bool,
        noise: usize,
    ) {
        self.compose_rows(pose, paint, patches, row, out, to_scene, noise)
    }

    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn compose_rows(
        &self,
        pose: &Pose,
        paint: Coverage,
        patches: Option<Coverage>,
        row: &mut Vec<f32>,
        out: &mut [u8],
        to_scene: bool,
        noise: usize,
    ) {
        let (s, c) = pose.theta.sin_cos();
        let (position, forward, left) =
            (Vec2::new(pose.x, pose.y), Vec2::new(c, s), Vec2::new(-s, c));
        let (ground_level, line_level, patch_level) = self.levels;
        let width = self.width;
        // 8 values of slack, so the texture kernel writes whole vectors and needs no scalar tail.
        row.resize(width + 8, 0.0);
        let padded = &mut row[..];
        for (i, scan) in self.rows.iter().enumerate() {
            // Through a lens, only the columns it reads (the others are never looked at).
            let (lo, hi) = self
                .columns
                .map_or((0, width), |c| (c[i].0 as usize, c[i].1 as usize));
            if lo >= hi {
                continue;
            }
            let span = i * width + lo..i * width + hi;
            let line = scan.as_ref().map(|scan| RowLine {
                origin: position + forward * scan.x + left * (scan.centre_u * scan.metres_per_px),
                step: -left * scan.metres_per_px,
            });
            if let Some(line) = &line {
                self.ground.fill_row(line, ground_level, padded, lo..hi);
            }
            match &line {
                Some(line) => {
                    let first = i * width;
                    for ((coverage, spans), level) in [(paint, line_level)]
                        .into_iter()
                        .chain(patches.map(|p| (p, patch_level)))
                    {
                        // Only where the marks may cover this row: elsewhere the coverage is 0.
                        let (a, b) = ((spans[i].0 as usize).max(lo), (spans[i].1 as usize).min(hi));
                        if a < b {
                            lay_paint(&mut padded[a..b], &coverage[first + a..first + b], level);
                        }
                    }
                    self.ground.shade_row(line, &mut padded[..width], lo..hi);
                    glare_row(self.glares, line, &mut padded[..width], lo..hi);
                }
                None => padded[lo..hi].fill(ground_level),
            }
            let row = &padded[lo..hi];
            if to_scene {
                for (dst, &value) in out[span].iter_mut().zip(row.iter()) {
                    *dst = optics::to_level(value + 0.5);
                }
            } else {
                let first = span.start;
                self.optics.expose_row(row, &mut out[span], noise, first);
            }
        }
    }
}

/// A coverage frame (0..=255) and, per row, the columns where it may be non-zero.
type Coverage<'a> = (&'a [u8], &'a [(u32, u32)]);

/// `value + (level − value)·coverage` for each pixel of a row (coverage 0..=255).
#[inline(always)]
fn lay_paint(row: &mut [f32], coverage: &[u8], level: f32) {
    for (px, &c) in row.iter_mut().zip(coverage) {
        *px += (level - *px) * (c as f32 * (1.0 / 255.0));
    }
}

/// Scratch space of [`average_renders`]: the marks' sums less the ground level (all zero between
/// calls) and the columns the marks touched on each row.
#[derive(Clone, Debug, Default)]
struct Sums {
    sum: Vec<u16>,
    spans: Vec<(u32, u32)>,
}

/// Renders `marks` from each pose and averages the frames into `out` (one pose: rendered in
/// place); `sums.spans` then holds, for each row, the columns the marks may cover (rows without
/// marks: an empty span).
fn average_renders(
    renderer: &Renderer,
    marks: &[Mark],
    poses: &[Pose],
    out: &mut [u8],
    sums: &mut Sums,
    scratch: &mut RenderScratch,
) -> bool {
    let (width, height) = (
        renderer.camera().width as usize,
        renderer.camera().height as usize,
    );
    let Sums { sum, spans } = sums;
    if let [pose] = poses {
        spans.clear();
        spans.resize(height, (0, 0));
        return renderer.render_marks_with_spans(marks, pose, out, Some(spans), scratch);
    }
    if sum.len() != out.len() {
        sum.clear();
        sum.resize(out.len(), 0);
    }
    spans.clear();
    spans.resize(height, (u32::MAX, 0));
    let mut visible = false;
    for pose in poses {
        visible |= renderer.accumulate_marks(marks, pose, sum, spans, scratch);
    }
    // Every frame holds the ground level outside its marks: the sum of N frames is N times it
    // plus the marks' differences.
    let ground = renderer.ground_level();
    let base = ground as u16 * poses.len() as u16;
    for ((pixels, sums), &(lo, hi)) in out
        .chunks_exact_mut(width)
        .zip(sum.chunks_exact_mut(width))
        .zip(spans.iter())
    {
        pixels.fill(ground);
        if lo >= hi {
            continue;
        }
        let (pixels, sums) = (
            &mut pixels[lo as usize..hi as usize],
            &mut sums[lo as usize..hi as usize],
        );
        // A constant divisor per arm: the compiler turns each division into a multiply (vectorised).
        match poses.len() {
            2 => mean_of::<2>(pixels, sums, base),
            3 => mean_of::<3>(pixels, sums, base),
            4 => mean_of::<4>(pixels, sums, base),
            n => panic!("{n} sub-exposures: at most {}", optics::MAX_SUB_EXPOSURES),
        }
    }
    visible
}

/// `out = round((base + sum) / N)` per pixel (mod 2^16: the true sum fits), and `sum` back to 0.
#[inline]
fn mean_of<const N: u16>(out: &mut [u8], sum: &mut [u16], base: u16) {
    for (p, s) in out.iter_mut().zip(sum) {
        *p = ((base.wrapping_add(*s) + N / 2) / N) as u8;
        *s = 0;
    }
}
