//! The ground of a randomized episode, evaluated per pixel in ground coordinates: a texture fixed
//! on the floor (seeded value noise and tiles, baked once per episode into a periodic table, plus
//! a slow brightness gradient), shadows cast across the line and glare spots.
//!
//! Every image row sees a straight ground line along which the world point is affine in the
//! column (`protocol::camera::Scanline`), so each effect is evaluated per row from that affine
//! map: texture coordinates step by a constant per pixel, and a shadow or a spot covers one
//! interval of columns, found in closed form.

use super::marks::{poisson_positions, uniform};
use crate::track::{Track, Vec2};
use protocol::randomization::ResolvedGround;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// Texels per side of the periodic texture (256: an index is two bytes, coordinates wrap with a mask).
pub(super) const TEXELS: usize = 256;
/// Texel size (m): the texture repeats every 1.024 m.
const TEXEL_M: f64 = 0.004;
/// Columns between exact evaluations of the gradient (linear in between: its wavelength is metres).
const GRADIENT_STEP: usize = 32;

/// The world point seen at column `u` of an image row: `origin + step·u`.
#[derive(Clone, Copy, Debug)]
pub struct RowLine {
    pub origin: Vec2,
    pub step: Vec2,
}

/// A shadow: a strip across the track, darkening the light by up to `depth`.
#[derive(Clone, Copy, Debug)]
struct Shadow {
    centre: Vec2,
    /// Unit vector along the strip (the shadow's length) and across it (its width).
    along: Vec2,
    across: Vec2,
    half_length: f64,
    half_width: f64,
    penumbra: f64,
    depth: f32,
}

/// The ground of one episode.
#[derive(Clone, Debug, Default)]
pub struct Ground {
    /// Signed texture, −127..=127 for −1..1, `TEXELS²`, row-major, stored as the 2 × 2
    /// neighbourhood of each texel (itself, right, below, below right: one byte each), so a
    /// bilinear lookup is one read; None without texture.
    texture: Option<Box<[u32; TEXELS * TEXELS]>>,
    /// Grey levels per texture unit.
    texture_amplitude: f32,
    /// World → texture coordinates (texels): rotation and offset of the texture on the floor.
    texture_axes: (Vec2, Vec2),
    texture_offset: Vec2,
    /// The gradient: amplitude·sin(k·(direction·p) + phase).
    gradient: Option<(f64, Vec2, f64)>,
    shadows: Vec<Shadow>,
    pub shadow_count: usize,
}

/// Periodic value noise: `cells` lattice cells across the texture, smoothstep-interpolated.
fn value_noise(rng: &mut ChaCha8Rng, cells: usize) -> Vec<f32> {
    let lattice: Vec<f32> = (0..cells * cells)
        .map(|_| 2.0 * rng.random::<f32>() - 1.0)
        .collect();
    let per_cell = TEXELS / cells;
    let mut out = vec![0.0; TEXELS * TEXELS];
    let smooth = |t: f32| t * t * (3.0 - 2.0 * t);
    for i in 0..TEXELS {
        let (ci, fi) = (
            i / per_cell,
            smooth((i % per_cell) as f32 / per_cell as f32),
        );
        for j in 0..TEXELS {
            let (cj, fj) = (
                j / per_cell,
                smooth((j % per_cell) as f32 / per_cell as f32),
            );
            let at = |a: usize, b: usize| lattice[(a % cells) * cells + b % cells];
            let top = at(ci, cj) + (at(ci, cj + 1) - at(ci, cj)) * fj;
            let bottom = at(ci + 1, cj) + (at(ci + 1, cj + 1) - at(ci + 1, cj)) * fj;
            out[i * TEXELS + j] = top + (bottom - top) * fi;
        }
    }
    out
}

/// The bilinear texture along a row: `tex` as [`neighbourhoods`] makes it, `(tx, ty)` the first
/// pixel's texel coordinates in 16.16 fixed point, stepping by `(dx, dy)` per pixel; the value
/// is `base` plus the texel value times `scale` (the portable form of `simd::texture_row`).
#[inline(always)]
pub(super) fn texture_span(
    tex: &[u32; TEXELS * TEXELS],
    (mut tx, mut ty): (i32, i32),
    (dx, dy): (i32, i32),
    base: f32,
    scale: f32,
    row: &mut [f32],
) {
    for px in row.iter_mut() {
        let (ix, iy) = ((tx >> 16) & 0xff, (ty >> 16) & 0xff);
        let (fx, fy) = ((tx >> 8) & 0xff, (ty >> 8) & 0xff);
        // The mask proves the index in bounds (no check per texel).
        let q = tex[((iy << 8) | ix) as usize & (TEXELS * TEXELS - 1)];
        let [a, b, c, d] = q.to_le_bytes().map(|t| t as i8 as i32);
        let top = a * (256 - fx) + b * fx;
        let bottom = c * (256 - fx) + d * fx;
        *px = base + (top * (256 - fy) + bottom * fy) as f32 * scale;
        tx = tx.wrapping_add(dx);
        ty = ty.wrapping_add(dy);
    }
}

/// Each texel's 2 × 2 neighbourhood (wrapping): itself, right, below and below right, one byte each.
fn neighbourhoods(texture: &[i8; TEXELS * TEXELS]) -> Box<[u32; TEXELS * TEXELS]> {
    let mut out = Box::new([0u32; TEXELS * TEXELS]);
    let at = |x: usize, y: usize| texture[(y % TEXELS) * TEXELS + x % TEXELS] as u8;
    for (k, q) in out.iter_mut().enumerate() {
        let (x, y) = (k % TEXELS, k / TEXELS);
        *q = u32::from_le_bytes([at(x, y), at(x + 1, y), at(x, y + 1), at(x + 1, y + 1)]);
    }
    out
}

impl Ground {
    /// Draws an episode's ground along `track`.
    pub fn draw(items: &ResolvedGround, track: &Track, rng: &mut ChaCha8Rng) -> Ground {
        let mut ground = Ground::default();
        if items.texture_contrast > 0.0 {
            let coarse = value_noise(rng, 8);
            let fine = value_noise(rng, 32);
            // Floor tiles: n × n per period, each a little lighter or darker, with dark grout.
            let tiles = rng.random_range(4..=8usize);
            let tile_texels = TEXELS / tiles;
            let tile_shade: Vec<f32> = (0..tiles * tiles)
                .map(|_| 0.4 * (2.0 * rng.random::<f32>() - 1.0))
                .collect();
            let mut texture = Box::new([0i8; TEXELS * TEXELS]);
            for (k, texel) in texture.iter_mut().enumerate() {
                let (i, j) = (k / TEXELS, k % TEXELS);
                let grout = i % tile_texels < 2 || j % tile_texels < 2;
                let tile = if grout {
                    -1.0
                } else {
                    tile_shade[(i / tile_texels).min(tiles - 1) * tiles
                        + (j / tile_texels).min(tiles - 1)]
                };
                let value = 0.4 * coarse[k] + 0.25 * fine[k] + 0.35 * tile;
                *texel = (value.clamp(-1.0, 1.0) * 127.0).round() as i8;
            }
            ground.texture = Some(neighbourhoods(&texture));
            ground.texture_amplitude = items.texture_contrast as f32;
            let angle = uniform(rng, 0.0, std::f64::consts::TAU);
            let (s, c) = angle.sin_cos();
            ground.texture_axes = (Vec2::new(c, s) / TEXEL_M, Vec2::new(-s, c) / TEXEL_M);
            ground.texture_offset = Vec2::new(
                uniform(rng, 0.0, TEXELS as f64),
                uniform(rng, 0.0, TEXELS as f64),
            );
            let direction = uniform(rng, 0.0, std::f64::consts::TAU);
            let wavelength = uniform(rng, 2.0, 5.0);
            ground.gradient = Some((
                0.5 * items.texture_contrast,
                Vec2::new(direction.cos(), direction.sin()) * (std::f64::consts::TAU / wavelength),
                uniform(rng, 0.0, std::f64::consts::TAU),
            ));
        }
        if items.shadow_depth > 0.0 {
            for s in poisson_positions(rng, items.shadow_rate_per_m, track.length()) {
                let (p, heading, _) = track.pose_at(s);
                let angle = heading + uniform(rng, 60f64, 120.0).to_radians();
                let along = Vec2::new(angle.cos(), angle.sin());
                ground.shadows.push(Shadow {
                    centre: p + along * uniform(rng, -0.1, 0.1),
                    along,
                    across: Vec2::new(-along.y, along.x),
                    half_length: uniform(rng, 0.25, 0.75),
                    half_width: uniform(rng, 0.015, 0.1),
                    penumbra: uniform(rng, 0.005, 0.02),
                    depth: (items.shadow_depth * uniform(rng, 0.3, 1.0)) as f32,
                });
            }
            ground.shadow_count = ground.shadows.len();
        }
        ground
    }

    pub fn has_texture(&self) -> bool {
        self.texture.is_some()
    }

    /// The ground's grey level over the columns `span` of a row: `base` plus texture and
    /// gradient, per column (the rest of `row` is left as it is). `row` must hold 8 values past
    /// the span's end: the texture kernel writes whole vectors.
    #[inline(always)]
    pub fn fill_row(
        &self,
        line: &RowLine,
        base: f32,
        row: &mut [f32],
        span: std::ops::Range<usize>,
    ) {
        let Some(tex) = &self.texture else {
            row[span].fill(base);
            return;
        };
        // Texture coordinates in 16.16 fixed point, wrapped near 0 so a long track cannot overflow
        // them (a row spans a few hundred texels at most); bilinear weights in 1/256.
        let (ax, ay) = self.texture_axes;
        let centre = line.origin + line.step * 0.5;
        let wrap = |t: f64| t - (t / TEXELS as f64).floor() * TEXELS as f64;
        let t0 = (
            wrap(ax.dot(&centre) + self.texture_offset.x),
            wrap(ay.dot(&centre) + self.texture_offset.y),
        );
        let fixed = |x: f64| (x * 65536.0) as i32;
        let (tx, ty) = (
            fixed(t0.0 - 0.5 + TEXELS as f64 * 4.0),
            fixed(t0.1 - 0.5 + TEXELS as f64 * 4.0),
        );
        let (dx, dy) = (fixed(ax.dot(&line.step)), fixed(ay.dot(&line.step)));
        // Column j's coordinates are the first column's plus j steps (wrapping), wherever the span starts.
        let at = |j: usize| {
            (
                tx.wrapping_add(dx.wrapping_mul(j as i32)),
                ty.wrapping_add(dy.wrapping_mul(j as i32)),
            )
        };
        let scale = self.texture_amplitude / (127.0 * 65536.0);
        let mut done = span.start;
        #[cfg(target_arch = "x86_64")]
        if super::simd::avx2() {
            let whole = (span.end - span.start).next_multiple_of(8);
            if super::simd::avx512() {
                // SAFETY: the CPU has AVX-512 F and BW.
                done += unsafe {
                    super::simd::texture_row_512(
                        tex,
                        at(done),
                        (dx, dy),
                        base,
                        scale,
                        &mut row[done..span.start + whole],
                    )
                };
            }
            // SAFETY: the CPU has AVX2.
            done = (done
                + unsafe {
                    super::simd::texture_row(
                        tex,
                        at(done),
                        (dx, dy),
                        base,
                        scale,
                        &mut row[done..span.start + whole],
                    )
                })
            .min(span.end);
        }
        texture_span(
            tex,
            at(done),
            (dx, dy),
            base,
            scale,
            &mut row[done..span.end],
        );
        if let Some((amplitude, k, phase)) = self.gradient {
            // The phase is affine in the column: the knots step by one rotation (exact, no sin per
            // knot), every `GRADIENT_STEP` columns from column 0.
            let (s0, c0) = (k.dot(&(line.origin + line.step * 0.5)) + phase).sin_cos();
            let (sd, cd) = (k.dot(&line.step) * GRADIENT_STEP as f64).sin_cos();
            let (mut s, mut c) = (s0, c0);
            for first in (0..span.end).step_by(GRADIENT_STEP) {
                let (s1, c1) = (s * cd + c * sd, c * cd - s * sd);
                let (lo, hi) = (first.max(span.start), (first + GRADIENT_STEP).min(span.end));
                if lo < hi {
                    let (g0, slope) = (
                        (amplitude * s) as f32,
                        (amplitude * (s1 - s) / GRADIENT_STEP as f64) as f32,
                    );
                    for (j, px) in row[lo..hi].iter_mut().enumerate() {
                        *px += g0 + slope * (lo - first + j) as i32 as f32; // via i32: converts in vector lanes
                    }
                }
                (s, c) = (s1, c1);
            }
        }
    }

    /// Darkens the columns `span` of a row under the shadows that reach them (`row` holds the
    /// scene's grey levels).
    #[inline(always)]
    pub fn shade_row(&self, line: &RowLine, row: &mut [f32], span: std::ops::Range<usize>) {
        for shadow in &self.shadows {
            // Both strip coordinates are affine in the column: c(u) = c0 + dc·u.
            let rel = line.origin + line.step * 0.5 - shadow.centre;
            let (w0, dw) = (rel.dot(&shadow.across), line.step.dot(&shadow.across));
            let (l0, dl) = (rel.dot(&shadow.along), line.step.dot(&shadow.along));
            let reach = shadow.half_width + shadow.penumbra / 2.0;
            let Some((a, b)) =
                slab(w0, dw, reach).and_then(|r| intersect(r, slab(l0, dl, shadow.half_length)?))
            else {
                continue;
            };
            let (a, b) = (
                (a.floor().max(0.0) as usize).max(span.start),
                (b.ceil().min(row.len() as f64) as usize).min(span.end),
            );
            let inv_pen = 1.0 / shadow.penumbra;
            if a >= b {
                continue;
            }
            let depth = shadow.depth;
            let penumbra = |row: &mut [f32], first: usize| {
                for (k, px) in row.iter_mut().enumerate() {
                    let w = (w0 + dw * (first + k) as i32 as f64).abs(); // via i32: converts in vector lanes
                    let cover = ((reach - w) * inv_pen).clamp(0.0, 1.0) as f32;
                    *px *= 1.0 - depth * cover;
                }
            };
            // The umbra, where the cover is 1 for certain: |w| at least a nanometre and a column
            // inside the penumbra's edge, far above the rounding of w. There the factor is the
            // same for every pixel.
            let (umbra_a, umbra_b) =
                match slab(w0, dw, shadow.half_width - shadow.penumbra / 2.0 - 1e-9) {
                    Some((lo, hi)) => (
                        (lo.ceil() + 1.0).max(a as f64).min(b as f64) as usize,
                        hi.floor().min(b as f64).max(a as f64) as usize,
                    ),
                    None => (b, b),
                };
            if umbra_a >= umbra_b {
                penumbra(&mut row[a..b], a);
                continue;
            }
            penumbra(&mut row[a..umbra_a], a);
            let factor = 1.0 - depth * 1.0;
            for px in &mut row[umbra_a..umbra_b] {
                *px *= factor;
            }
            penumbra(&mut row[umbra_b..b], umbra_b);
        }
    }

    /// The texture's signed value (−1..1) at a world point, nearest texel (for tests).
    #[cfg(test)]
    fn texture_at(&self, p: Vec2) -> f32 {
        let (ax, ay) = self.texture_axes;
        let wrap = |t: f64| (t.floor() as i64).rem_euclid(TEXELS as i64) as usize;
        let (x, y) = (
            wrap(ax.dot(&p) + self.texture_offset.x),
            wrap(ay.dot(&p) + self.texture_offset.y),
        );
        self.texture.as_ref().unwrap()[y * TEXELS + x] as u8 as i8 as f32 / 127.0
    }
}

/// Brightens the columns `span` of a row towards white under glare spots (centre, radius, strength).
#[inline(always)]
pub fn glare_row(
    glares: &[(Vec2, f64, f64)],
    line: &RowLine,
    row: &mut [f32],
    span: std::ops::Range<usize>,
) {
    let step2 = line.step.norm_squared();
    for &(centre, radius, strength) in glares {
        // |p(u) − c|² = d0 + 2·b·u + step²·u²: a quadratic in the column.
        let rel = line.origin + line.step * 0.5 - centre;
        let (b, d0) = (rel.dot(&line.step), rel.norm_squared());
        let r2 = radius * radius;
        let disc = b * b - step2 * (d0 - r2);
        if disc <= 0.0 {
            continue;
        }
        let q = disc.sqrt();
        let (a, e) = ((-b - q) / step2, (-b + q) / step2);
        let (a, e) = (
            (a.floor().max(0.0) as usize).max(span.start),
            (e.ceil().min(row.len() as f64).max(0.0) as usize).min(span.end),
        );
        if a >= e {
            continue;
        }
        for (k, px) in row[a..e].iter_mut().enumerate() {
            let u = (a + k) as i32 as f64; // via i32: converts in vector lanes
            let d2 = d0 + 2.0 * b * u + step2 * u * u;
            let fall = 1.0 - d2 / r2;
            let alpha = (strength * fall * fall) as f32;
            // A select, not a branch, so it vectorises.
            let lit = *px + (255.0 - *px) * alpha;
            *px = if d2 < r2 { lit } else { *px };
        }
    }
}

/// The columns `u` with `|c0 + dc·u| ≤ reach`, unbounded if `dc` is 0 and it holds everywhere.
fn slab(c0: f64, dc: f64, reach: f64) -> Option<(f64, f64)> {
    if dc.abs() < 1e-15 {
        return (c0.abs() <= reach).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let (a, b) = ((-reach - c0) / dc, (reach - c0) / dc);
    Some((a.min(b), a.max(b)))
}

fn intersect((a, b): (f64, f64), (c, d): (f64, f64)) -> Option<(f64, f64)> {
    let (lo, hi) = (a.max(c), b.min(d));
    (lo < hi).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn straight() -> Track {
        Track::from_spec(
            &"straight:length=10".parse().unwrap(),
            std::path::Path::new("."),
        )
        .unwrap()
    }

    #[test]
    fn the_texture_is_fixed_on_the_floor_not_on_the_screen() {
        let items = ResolvedGround {
            texture_contrast: 40.0,
            ..Default::default()
        };
        let ground = Ground::draw(&items, &straight(), &mut ChaCha8Rng::seed_from_u64(2));
        // Two image rows that see the same ground strip from different places give the same values
        // where they overlap: a row seen from 1 cm further along shows the floor shifted by 1 cm.
        let step = Vec2::new(0.0, -0.0015);
        let mut a = vec![0.0f32; 108];
        let mut b = vec![0.0f32; 108];
        ground.fill_row(
            &RowLine {
                origin: Vec2::new(1.0, 0.1),
                step,
            },
            100.0,
            &mut a,
            0..100,
        );
        ground.fill_row(
            &RowLine {
                origin: Vec2::new(1.0, 0.1) + step * 20.0,
                step,
            },
            100.0,
            &mut b,
            0..100,
        );
        for j in 0..80 {
            assert!(
                (a[j + 20] - b[j]).abs() < 0.2,
                "column {j}: {} vs {}",
                a[j + 20],
                b[j]
            );
        }
        let spread = a[..100]
            .iter()
            .fold(0.0f32, |m, &x| m.max((x - 100.0).abs()));
        assert!(spread > 2.0 && spread < 40.0 * 1.5 + 1.0, "spread {spread}");
        assert!(ground.texture_at(Vec2::new(0.3, 0.2)).abs() <= 1.0);
    }

    #[test]
    fn the_umbra_shortcut_gives_the_per_pixel_formulas_bits() {
        // Every shadow's factor evaluated per pixel, as the shortcut must reproduce it.
        let reference = |ground: &Ground, line: &RowLine, row: &mut [f32]| {
            for shadow in &ground.shadows {
                let rel = line.origin + line.step * 0.5 - shadow.centre;
                let (w0, dw) = (rel.dot(&shadow.across), line.step.dot(&shadow.across));
                let (l0, dl) = (rel.dot(&shadow.along), line.step.dot(&shadow.along));
                let reach = shadow.half_width + shadow.penumbra / 2.0;
                let Some((a, b)) = slab(w0, dw, reach)
                    .and_then(|r| intersect(r, slab(l0, dl, shadow.half_length)?))
                else {
                    continue;
                };
                let (a, b) = (
                    (a.floor().max(0.0)) as usize,
                    (b.ceil().min(row.len() as f64)) as usize,
                );
                for (j, px) in row.iter_mut().enumerate().take(b).skip(a) {
                    let w = (w0 + dw * j as f64).abs();
                    let cover = ((reach - w) * (1.0 / shadow.penumbra)).clamp(0.0, 1.0) as f32;
                    *px *= 1.0 - shadow.depth * cover;
                }
            }
        };
        let items = ResolvedGround {
            shadow_rate_per_m: 3.0,
            shadow_depth: 0.8,
            ..Default::default()
        };
        let ground = Ground::draw(&items, &straight(), &mut ChaCha8Rng::seed_from_u64(9));
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        let mut umbra_rows = 0;
        for _ in 0..3000 {
            let s = ground.shadows[rng.random_range(0..ground.shadows.len())];
            // Rows through the shadow at every angle and scale, some almost along its width.
            let angle: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let mpp = rng.random_range(0.0002..0.004);
            let step = Vec2::new(angle.cos(), angle.sin()) * mpp;
            let origin = s.centre + s.along * rng.random_range(-0.8..0.8)
                - step * rng.random_range(0.0..300.0);
            let line = RowLine { origin, step };
            let base: Vec<f32> = (0..320).map(|_| rng.random_range(20.0..240.0f32)).collect();
            let (mut fast, mut slow) = (base.clone(), base.clone());
            ground.shade_row(&line, &mut fast, 0..320);
            reference(&ground, &line, &mut slow);
            assert!(
                fast.iter()
                    .zip(&slow)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "origin {origin:?}, step {step:?}"
            );
            umbra_rows += fast
                .iter()
                .zip(&base)
                .any(|(f, b)| *f == *b * (1.0 - s.depth)) as usize;
        }
        assert!(umbra_rows > 300, "only {umbra_rows} rows crossed an umbra");
    }

    #[test]
    fn a_shadow_darkens_only_inside_its_strip_and_a_glare_brightens_towards_white() {
        let items = ResolvedGround {
            shadow_rate_per_m: 1.0,
            shadow_depth: 1.0,
            ..Default::default()
        };
        let ground = Ground::draw(&items, &straight(), &mut ChaCha8Rng::seed_from_u64(7));
        assert!(ground.shadow_count > 3);
        let s = ground.shadows[0];
        // A row along the shadow's width through its centre: dark in the middle, lit far away.
        let line = RowLine {
            origin: s.centre - s.across * 0.3,
            step: s.across * 0.002,
        };
        let mut row = vec![100.0f32; 300];
        ground.shade_row(&line, &mut row, 0..300);
        assert!(
            row[150] < 100.0 * (1.0 - 0.3 * 0.99) && row[0] == 100.0 && row[299] == 100.0,
            "{} {} {}",
            row[0],
            row[150],
            row[299]
        );
        let mut row = vec![100.0f32; 300];
        glare_row(
            &[(line.origin + line.step * 150.0, 0.05, 1.0)],
            &line,
            &mut row,
            0..300,
        );
        assert!(
            row[150] > 250.0 && row[0] == 100.0,
            "{} {}",
            row[150],
            row[0]
        );
    }
}
