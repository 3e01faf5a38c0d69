//! The camera of a randomized episode: its pose and field of view drawn around the configured
//! camera, its lens (resampling a pinhole rendering through `CameraModel::undistort`, the one
//! definition of the lens), motion blur over the exposure, the exposure and the gain.

use super::marks::uniform;
use crate::kinematics::Pose;
use crate::sensor::standard_normal;
use protocol::randomization::ResolvedCamera;
use protocol::CameraModel;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::OnceLock;

/// Read-noise table: standard normal draws (fixed seed). A frame reads a run of it from a random
/// offset, one entry per pixel in raster order (contiguous, so it vectorises): a frame of up to
/// 2^17 pixels (320 × 240 is 76,800) meets no entry twice; a larger one wraps round the table.
const NOISE_LEN: usize = 1 << 17;
/// Most sub-exposures a blurred frame averages.
pub const MAX_SUB_EXPOSURES: usize = 4;

fn noise_table() -> &'static [f32] {
    static TABLE: OnceLock<Vec<f32>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut rng = ChaCha8Rng::seed_from_u64(0x0be1_7ead);
        (0..NOISE_LEN)
            .map(|_| standard_normal(&mut rng) as f32)
            .collect()
    })
}

/// `[−j, j]` uniformly; no draw at all when the item is off.
fn symmetric(rng: &mut ChaCha8Rng, j: f64) -> f64 {
    if j > 0.0 {
        uniform(rng, -j, j)
    } else {
        0.0
    }
}

/// Where each output pixel reads the pinhole rendering: its top-left source pixel and the
/// bilinear weights (1/256) to the right and down, packed as `fx | fy << 16`.
#[derive(Clone, Debug, Default)]
pub struct LensMap {
    source: Vec<u32>,
    weights: Vec<u32>,
    source_width: usize,
    source_height: usize,
    /// For each row of the pinhole rendering, the columns `lo..hi` the lens reads (empty: none),
    /// so the scene pass can skip the rest.
    pub columns_read: Vec<(u32, u32)>,
}

impl LensMap {
    /// The map from `camera`'s image (lens included) into the rendering of
    /// `camera.pinhole_with_margin(margin)`.
    pub fn new(camera: &CameraModel, margin: u32) -> LensMap {
        let (w, h) = (camera.width as usize, camera.height as usize);
        let (sw, sh) = (w + 2 * margin as usize, h + 2 * margin as usize);
        let mut map = LensMap {
            source: Vec::with_capacity(w * h),
            weights: Vec::with_capacity(w * h),
            source_width: sw,
            source_height: sh,
            columns_read: vec![(u32::MAX, 0); sh],
        };
        let lens = camera.lens();
        for i in 0..h {
            for j in 0..w {
                let (u, v) = lens.undistort(j as f64 + 0.5, i as f64 + 0.5);
                // Source pixel centres sit at half-integers of the padded image.
                let (x, y) = (
                    (u + margin as f64 - 0.5).clamp(0.0, (sw - 2) as f64),
                    (v + margin as f64 - 0.5).clamp(0.0, (sh - 2) as f64),
                );
                let (x0, y0) = (x.floor(), y.floor());
                map.source.push((y0 as usize * sw + x0 as usize) as u32);
                for row in [y0 as usize, y0 as usize + 1] {
                    let (lo, hi) = &mut map.columns_read[row];
                    (*lo, *hi) = ((*lo).min(x0 as u32), (*hi).max(x0 as u32 + 2));
                }
                map.weights.push(
                    ((x - x0) * 256.0).round() as u32 | (((y - y0) * 256.0).round() as u32) << 16,
                );
            }
        }
        for span in &mut map.columns_read {
            if span.0 > span.1 {
                *span = (0, 0);
            }
        }
        map
    }

    /// The size of the pinhole rendering it reads.
    pub fn scene_len(&self) -> usize {
        self.source_width * self.source_height
    }

    /// The lens's view of `scene` (the pinhole rendering), grey levels per output pixel.
    #[inline]
    pub fn sample(&self, scene: &[u8], k: usize) -> u32 {
        let s = self.source[k] as usize;
        let (fx, fy) = (self.weights[k] & 0xffff, self.weights[k] >> 16);
        let sw = self.source_width;
        let top = scene[s] as u32 * (256 - fx) + scene[s + 1] as u32 * fx;
        let bottom = scene[s + sw] as u32 * (256 - fx) + scene[s + sw + 1] as u32 * fx;
        top * (256 - fy) + bottom * fy // in 1/65536 levels
    }
}

/// The camera of one episode and its optics.
#[derive(Clone, Debug)]
pub struct Optics {
    /// The episode's camera: pose, field of view and lens drawn around the configured one.
    pub camera: CameraModel,
    /// The mount's fixed pan offset (rad), added to the pan joint's angle.
    pub pan_offset: f64,
    /// Pixels rendered around the image so the lens has every ray it needs (0 without a lens).
    pub margin: u32,
    pub lens: Option<LensMap>,
    /// Exposure time (s): the frame integrates the motion over it.
    pub exposure_s: f64,
    /// Brightness multiplier of the exposure error.
    pub brightness: f32,
    pub gain_db: f64,
    /// Standard deviation of the read noise (grey levels; 0: none).
    pub read_noise: f32,
}

impl Optics {
    pub fn draw(items: &ResolvedCamera, nominal: &CameraModel, rng: &mut ChaCha8Rng) -> Optics {
        let mut camera = nominal.clone();
        camera.mount_height_m += symmetric(rng, items.height_jitter_m);
        camera.tilt_deg += symmetric(rng, items.tilt_jitter_deg);
        camera.hfov_deg += symmetric(rng, items.hfov_jitter_deg);
        let pan_offset = symmetric(rng, items.pan_offset_jitter_deg).to_radians();
        camera.k1 += symmetric(rng, items.k1_jitter);
        camera.k2 += symmetric(rng, items.k2_jitter);
        let margin = if camera.has_lens_distortion() {
            camera.lens_margin_px().ceil() as u32 + 2
        } else {
            0
        };
        let lens = camera
            .has_lens_distortion()
            .then(|| LensMap::new(&camera, margin));
        let stops = symmetric(rng, items.exposure_jitter_stops);
        let gain_db = if items.gain_jitter_db > 0.0 {
            uniform(rng, 0.0, items.gain_jitter_db)
        } else {
            0.0
        };
        let gain = 10f64.powf(gain_db / 20.0);
        Optics {
            camera,
            pan_offset,
            margin,
            lens,
            exposure_s: items.exposure_ms / 1000.0,
            // The auto-exposure keeps the brightness at any gain: the gain shows in the noise only.
            brightness: 2f64.powf(stops) as f32,
            gain_db,
            read_noise: if items.gain_jitter_db > 0.0 {
                gain as f32
            } else {
                0.0
            },
        }
    }

    /// Whether the output is the rendering itself (no brightness change, no noise, no lens).
    pub fn is_identity(&self) -> bool {
        self.brightness == 1.0 && self.read_noise == 0.0 && self.lens.is_none()
    }

    /// The image blur (pixels) of a frame taken moving at (v, ω): the larger of the ground's
    /// motion at the bottom row and the rotation's sweep across the image, over the exposure.
    pub fn blur_px(&self, v: f64, omega: f64) -> f64 {
        if self.exposure_s == 0.0 {
            return 0.0;
        }
        let h = self.camera.height as f64;
        let row_m = match (
            self.camera.scanline(h - 1.0, f64::INFINITY),
            self.camera.scanline(h, f64::INFINITY),
        ) {
            (Some(a), Some(b)) => (a.x - b.x).max(1e-9),
            _ => f64::INFINITY,
        };
        (v.abs() * self.exposure_s / row_m)
            .max(omega.abs() * self.exposure_s * self.camera.focal_px())
    }

    /// The poses of the sub-exposures of a frame taken at `pose` moving at (v, ω): the exposure
    /// is the `exposure_s` before the frame, sampled at the middles of `count` equal parts.
    pub fn sub_exposures(
        &self,
        pose: &Pose,
        v: f64,
        omega: f64,
        count: usize,
    ) -> impl Iterator<Item = Pose> + '_ {
        let pose = *pose;
        (0..count).map(move |k| {
            pose.advance(v, omega, -self.exposure_s * (k as f64 + 0.5) / count as f64)
        })
    }

    /// How many sub-exposures a frame blurred by `blur_px` needs (one per pixel of blur, at most `MAX_SUB_EXPOSURES`).
    pub fn sub_exposure_count(blur_px: f64) -> usize {
        (blur_px.ceil() as usize).clamp(1, MAX_SUB_EXPOSURES)
    }

    /// The per-frame read-noise draw: where in the table the frame's noise starts.
    pub fn draw_noise(&self, rng: &mut ChaCha8Rng) -> usize {
        if self.read_noise == 0.0 {
            return 0;
        }
        rng.random_range(0..NOISE_LEN)
    }

    /// The read noise of the frame's pixels `first..first + n` (`start`: the frame's draw), as
    /// runs of the noise table, each with its offset in `0..n`: one run, or two where the table
    /// wraps. Empty when there is no read noise.
    fn noise_runs(
        &self,
        start: usize,
        first: usize,
        n: usize,
    ) -> impl Iterator<Item = (usize, &'static [f32])> {
        let table = noise_table();
        let at = (start + first) % NOISE_LEN;
        let head = n.min(NOISE_LEN - at);
        let runs = if self.read_noise == 0.0 {
            [(0, &table[..0]), (0, &table[..0])]
        } else {
            [(0, &table[at..at + head]), (head, &table[..n - head])]
        };
        runs.into_iter().filter(|(_, run)| !run.is_empty())
    }

    /// Exposure, gain and read noise applied to a rendered frame in place (the frame is the scene:
    /// no lens).
    pub fn expose_frame(&self, frame: &mut [u8], noise: usize) {
        if self.brightness == 1.0 && self.read_noise == 0.0 {
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if super::simd::avx2() {
            // SAFETY: the CPU has AVX2.
            return unsafe { self.expose_frame_avx2(frame, noise) };
        }
        self.expose_frame_portable(frame, noise)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn expose_frame_avx2(&self, frame: &mut [u8], noise: usize) {
        self.expose_frame_portable(frame, noise)
    }

    #[inline(always)]
    fn expose_frame_portable(&self, frame: &mut [u8], noise: usize) {
        let (brightness, read_noise) = (self.brightness, self.read_noise);
        if read_noise == 0.0 {
            for px in frame.iter_mut() {
                *px = to_level(*px as f32 * brightness + 0.5);
            }
            return;
        }
        for (offset, run) in self.noise_runs(noise, 0, frame.len()) {
            for (px, &n) in frame[offset..offset + run.len()].iter_mut().zip(run) {
                *px = to_level(*px as f32 * brightness + n * read_noise + 0.5);
            }
        }
    }

    /// Exposure, gain and read noise over a row of scene values whose first pixel is the frame's
    /// `first`: `value·brightness + noise + 0.5`, truncated into 0..=255.
    #[inline(always)]
    pub fn expose_row(&self, row: &[f32], out: &mut [u8], noise: usize, first: usize) {
        let brightness = self.brightness;
        if self.read_noise == 0.0 {
            for (dst, &value) in out.iter_mut().zip(row) {
                *dst = to_level(value * brightness + 0.5);
            }
            return;
        }
        let read_noise = self.read_noise;
        for (offset, run) in self.noise_runs(noise, first, row.len()) {
            let span = offset..offset + run.len();
            for ((dst, &value), &n) in out[span.clone()].iter_mut().zip(&row[span]).zip(run) {
                *dst = to_level(value * brightness + n * read_noise + 0.5);
            }
        }
    }

    /// The frame through the lens: each output pixel the bilinear sample of the pinhole `scene`
    /// at the place [`LensMap`] gives, then exposure, gain and read noise as in [`Self::expose_row`].
    /// `pairs` is scratch space.
    pub fn expose_through(
        &self,
        map: &LensMap,
        scene: &[u8],
        pairs: &mut Vec<u16>,
        out: &mut [u8],
        noise: usize,
    ) {
        let n = out.len().min(map.source.len());
        assert!(
            scene.len() >= map.scene_len(),
            "the scene is smaller than the lens map's source"
        );
        #[cfg(target_arch = "x86_64")]
        let simd = super::simd::avx2();
        #[cfg(target_arch = "x86_64")]
        if simd {
            // SAFETY: the CPU has AVX2.
            unsafe { super::simd::pair_rows(&scene[..map.scene_len()], map.source_width, pairs) };
        }
        let mut pass = |span: std::ops::Range<usize>, run: &[f32]| {
            let (source, weights, out) = (
                &map.source[span.clone()],
                &map.weights[span.clone()],
                &mut out[span],
            );
            let mut done = 0;
            #[cfg(target_arch = "x86_64")]
            if simd {
                // SAFETY: the CPU has AVX2 (and AVX-512 where `avx512` says so), and
                // `LensMap::new` keeps every source's 2 × 2 neighbourhood inside the scene, whose
                // rows `pairs` pairs. The 16-lane kernel leaves at most 15 pixels to the 8-lane one.
                if super::simd::avx512() {
                    done = unsafe {
                        super::simd::lens_pass_512(
                            pairs,
                            (source, weights),
                            (run, self.read_noise),
                            self.brightness,
                            out,
                        )
                    };
                }
                let rest = if run.is_empty() { run } else { &run[done..] };
                done += unsafe {
                    super::simd::lens_pass(
                        pairs,
                        (&source[done..], &weights[done..]),
                        (rest, self.read_noise),
                        self.brightness,
                        &mut out[done..],
                    )
                };
            }
            let rest = if run.is_empty() { run } else { &run[done..] };
            lens_span(
                scene,
                map.source_width,
                (&source[done..], &weights[done..]),
                (rest, self.read_noise),
                self.brightness,
                &mut out[done..],
            );
        };
        if self.read_noise == 0.0 {
            pass(0..n, &[]);
        } else {
            for (offset, run) in self.noise_runs(noise, 0, n) {
                pass(offset..offset + run.len(), run);
            }
        }
    }
}

/// The lens pass over a run of output pixels, from the pinhole `scene` (`sw` wide): each reads
/// its 2 × 2 source neighbourhood at `source` with the weights `fx | fy << 16` (1/256), then
/// exposure and read noise (`noise[k]·read_noise` for the run's k-th pixel; `noise` is empty
/// without read noise). The portable form of `simd::lens_pass`.
#[inline(always)]
pub(super) fn lens_span(
    scene: &[u8],
    sw: usize,
    (source, weights): (&[u32], &[u32]),
    (noise, read_noise): (&[f32], f32),
    brightness: f32,
    out: &mut [u8],
) {
    for (k, ((dst, &source), &w)) in out.iter_mut().zip(source).zip(weights).enumerate() {
        // One bounds check for the 2 × 2 neighbourhood.
        let quad = &scene[source as usize..source as usize + sw + 2];
        let (fx, fy) = (w & 0xffff, w >> 16);
        let top = quad[0] as u32 * (256 - fx) + quad[1] as u32 * fx;
        let bottom = quad[sw] as u32 * (256 - fx) + quad[sw + 1] as u32 * fx;
        let value = (top * (256 - fy) + bottom * fy) as f32 * (1.0 / 65536.0);
        let noise = if noise.is_empty() {
            0.0
        } else {
            noise[k] * read_noise
        };
        *dst = to_level(value * brightness + noise + 0.5);
    }
}

/// A non-negative grey level truncated into 0..=255 (`x.clamp(0, 255) as u8`, NaN to 0). Written
/// as max/min, which never gives NaN, so the conversion needs no saturation and vectorises.
#[inline(always)]
#[allow(clippy::manual_clamp)] // clamp keeps NaN, and its conversion would then saturate per lane
pub fn to_level(x: f32) -> u8 {
    // SAFETY: the value is in 0..=255 (max/min return the number when one operand is NaN).
    unsafe { x.max(0.0).min(255.0).to_int_unchecked::<i32>() as u8 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lens_map_reads_the_pinhole_rendering_where_the_camera_model_says() {
        let camera = CameraModel {
            k1: 0.2,
            ..CameraModel::with_resolution(80, 60)
        };
        let margin = camera.lens_margin_px().ceil() as u32 + 2;
        let map = LensMap::new(&camera, margin);
        // A scene whose grey level is its column: the lens's view of pixel (j, i) reads the column
        // undistort puts it at, shifted by the margin.
        let sw = 80 + 2 * margin as usize;
        let scene: Vec<u8> = (0..sw * (60 + 2 * margin as usize))
            .map(|k| (k % sw) as u8)
            .collect();
        for &(j, i) in &[(0usize, 0usize), (40, 30), (79, 10)] {
            let got = map.sample(&scene, i * 80 + j) as f64 / 65536.0;
            let (u, _) = camera.undistort(j as f64 + 0.5, i as f64 + 0.5);
            assert!(
                (got - (u + margin as f64 - 0.5)).abs() < 0.01,
                "({j}, {i}): {got} vs {}",
                u + margin as f64 - 0.5
            );
        }
    }

    #[test]
    fn blur_grows_with_speed_and_turn_rate_and_is_zero_without_exposure() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let optics = Optics::draw(
            &ResolvedCamera {
                exposure_ms: 10.0,
                ..Default::default()
            },
            &CameraModel::default(),
            &mut rng,
        );
        assert!(optics.is_identity());
        assert!(
            optics.blur_px(0.4, 0.0) > optics.blur_px(0.2, 0.0) && optics.blur_px(0.2, 0.0) > 1.0
        );
        assert!((optics.blur_px(0.0, 1.0) - 0.01 * optics.camera.focal_px()).abs() < 1e-9);
        let still = Optics::draw(
            &ResolvedCamera::default(),
            &CameraModel::default(),
            &mut rng,
        );
        assert_eq!(still.blur_px(1.0, 1.0), 0.0);
        let poses: Vec<Pose> = optics
            .sub_exposures(&Pose::default(), 0.2, 0.0, 2)
            .collect();
        assert!(
            (poses[0].x + 0.2 * 0.0025).abs() < 1e-12 && (poses[1].x + 0.2 * 0.0075).abs() < 1e-12
        );
    }
}
