//! AVX2 versions of the randomized world's per-pixel loops whose memory reads follow the floor
//! or the lens rather than the image (gathers), chosen at run time where the CPU has AVX2.
//!
//! Each kernel does the same integer and `f32` operations, in the same order, as the portable
//! loop it stands for (no fused multiply-add), so frames are bit-identical either way; the
//! tests below and `tests/golden_frames.rs` pin that.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// Whether the AVX-512 kernels (16 lanes: texture and lens) may run on this CPU (AVX-512 F and BW;
/// checked once, off with `LINEFOLLOW_NO_SIMD` too). Where they may, they run before the AVX2 ones.
pub fn avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        static AVX512: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *AVX512.get_or_init(|| {
            avx2()
                && std::is_x86_feature_detected!("avx512f")
                && std::is_x86_feature_detected!("avx512bw")
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Whether the AVX2 kernels may run on this CPU (checked once; `LINEFOLLOW_NO_SIMD=1` turns
/// them off, to compare the two paths or to profile the portable one).
pub fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        static AVX2: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *AVX2.get_or_init(|| {
            std::is_x86_feature_detected!("avx2")
                && std::env::var_os("LINEFOLLOW_NO_SIMD").is_none_or(|v| v.is_empty() || v == "0")
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// The bilinear texture over the first `row.len() / 8 * 8` pixels of a row (see
/// `Ground::fill_row`): `quads[(iy << 8) | ix]` holds the texels (ix, iy), (ix+1, iy), (ix, iy+1),
/// (ix+1, iy+1) as bytes; `(tx, ty)` are the first pixel's coordinates in 16.16 fixed point,
/// stepping by `(dx, dy)`. Returns how many pixels it wrote.
///
/// # Safety
/// The CPU must have AVX2 ([`avx2`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub unsafe fn texture_row(
    quads: &[u32; 1 << 16],
    (tx, ty): (i32, i32),
    (dx, dy): (i32, i32),
    base: f32,
    scale: f32,
    row: &mut [f32],
) -> usize {
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let mut txv = _mm256_add_epi32(
        _mm256_set1_epi32(tx),
        _mm256_mullo_epi32(lanes, _mm256_set1_epi32(dx)),
    );
    let mut tyv = _mm256_add_epi32(
        _mm256_set1_epi32(ty),
        _mm256_mullo_epi32(lanes, _mm256_set1_epi32(dy)),
    );
    let (stepx, stepy) = (
        _mm256_set1_epi32(dx.wrapping_mul(8)),
        _mm256_set1_epi32(dy.wrapping_mul(8)),
    );
    let (byte, full) = (_mm256_set1_epi32(0xff), _mm256_set1_epi32(256));
    let (base, scale) = (_mm256_set1_ps(base), _mm256_set1_ps(scale));
    let n = row.len() / 8 * 8;
    for chunk in row[..n].chunks_exact_mut(8) {
        let ix = _mm256_and_si256(_mm256_srai_epi32::<16>(txv), byte);
        let iy = _mm256_and_si256(_mm256_srai_epi32::<16>(tyv), byte);
        let index = _mm256_or_si256(_mm256_slli_epi32::<8>(iy), ix);
        // Every index is below 2^16: in bounds of `quads`.
        let q = _mm256_i32gather_epi32::<4>(quads.as_ptr() as *const i32, index);
        let fx = _mm256_and_si256(_mm256_srai_epi32::<8>(txv), byte);
        let fy = _mm256_and_si256(_mm256_srai_epi32::<8>(tyv), byte);
        // In 16-bit halves: the texels (a, c) and (b, d) sign-extended, the weights (256 − fx, fx)
        // twice. Every product and sum of the first stage stays within ±127·256 (the weights sum
        // to 256), so 16 bits hold them exactly; the second stage's madd adds in 32 bits.
        let ac = _mm256_srai_epi16::<8>(_mm256_slli_epi16::<8>(q));
        let bd = _mm256_srai_epi16::<8>(q);
        let wx = _mm256_sub_epi32(full, fx);
        let (wx2, fx2) = (
            _mm256_or_si256(wx, _mm256_slli_epi32::<16>(wx)),
            _mm256_or_si256(fx, _mm256_slli_epi32::<16>(fx)),
        );
        // (top, bottom) = (a, c)·(256 − fx) + (b, d)·fx.
        let top_bottom = _mm256_add_epi16(_mm256_mullo_epi16(ac, wx2), _mm256_mullo_epi16(bd, fx2));
        // top·(256 − fy) + bottom·fy.
        let value = _mm256_madd_epi16(
            top_bottom,
            _mm256_or_si256(_mm256_sub_epi32(full, fy), _mm256_slli_epi32::<16>(fy)),
        );
        let px = _mm256_add_ps(base, _mm256_mul_ps(_mm256_cvtepi32_ps(value), scale));
        _mm256_storeu_ps(chunk.as_mut_ptr(), px);
        txv = _mm256_add_epi32(txv, stepx);
        tyv = _mm256_add_epi32(tyv, stepy);
    }
    n
}

/// [`texture_row`] in 16 lanes, over the first `row.len() / 16 * 16` pixels.
///
/// # Safety
/// The CPU must have AVX-512 F and BW ([`avx512`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw")]
pub unsafe fn texture_row_512(
    quads: &[u32; 1 << 16],
    (tx, ty): (i32, i32),
    (dx, dy): (i32, i32),
    base: f32,
    scale: f32,
    row: &mut [f32],
) -> usize {
    let lanes = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    let mut txv = _mm512_add_epi32(
        _mm512_set1_epi32(tx),
        _mm512_mullo_epi32(lanes, _mm512_set1_epi32(dx)),
    );
    let mut tyv = _mm512_add_epi32(
        _mm512_set1_epi32(ty),
        _mm512_mullo_epi32(lanes, _mm512_set1_epi32(dy)),
    );
    let (stepx, stepy) = (
        _mm512_set1_epi32(dx.wrapping_mul(16)),
        _mm512_set1_epi32(dy.wrapping_mul(16)),
    );
    let (byte, full) = (_mm512_set1_epi32(0xff), _mm512_set1_epi32(256));
    let (base, scale) = (_mm512_set1_ps(base), _mm512_set1_ps(scale));
    let n = row.len() / 16 * 16;
    for chunk in row[..n].chunks_exact_mut(16) {
        // As in `texture_row`.
        let ix = _mm512_and_si512(_mm512_srai_epi32::<16>(txv), byte);
        let iy = _mm512_and_si512(_mm512_srai_epi32::<16>(tyv), byte);
        let index = _mm512_or_si512(_mm512_slli_epi32::<8>(iy), ix);
        let q = _mm512_i32gather_epi32::<4>(index, quads.as_ptr() as *const i32);
        let fx = _mm512_and_si512(_mm512_srai_epi32::<8>(txv), byte);
        let fy = _mm512_and_si512(_mm512_srai_epi32::<8>(tyv), byte);
        let ac = _mm512_srai_epi16::<8>(_mm512_slli_epi16::<8>(q));
        let bd = _mm512_srai_epi16::<8>(q);
        let wx = _mm512_sub_epi32(full, fx);
        let (wx2, fx2) = (
            _mm512_or_si512(wx, _mm512_slli_epi32::<16>(wx)),
            _mm512_or_si512(fx, _mm512_slli_epi32::<16>(fx)),
        );
        let top_bottom = _mm512_add_epi16(_mm512_mullo_epi16(ac, wx2), _mm512_mullo_epi16(bd, fx2));
        let value = _mm512_madd_epi16(
            top_bottom,
            _mm512_or_si512(_mm512_sub_epi32(full, fy), _mm512_slli_epi32::<16>(fy)),
        );
        let px = _mm512_add_ps(base, _mm512_mul_ps(_mm512_cvtepi32_ps(value), scale));
        _mm512_storeu_ps(chunk.as_mut_ptr(), px);
        txv = _mm512_add_epi32(txv, stepx);
        tyv = _mm512_add_epi32(tyv, stepy);
    }
    n
}

/// Pairs each pixel of the pinhole `scene` (`width` wide) with the one below it,
/// `pairs[k] = scene[k] | scene[k + width] << 8`, so one 32-bit read at `pairs[k]` holds a
/// pixel's whole 2 × 2 neighbourhood (the last row pairs with nothing: it is not written).
///
/// # Safety
/// The CPU must have AVX2 ([`avx2`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub unsafe fn pair_rows(scene: &[u8], width: usize, pairs: &mut Vec<u16>) {
    let n = scene.len().saturating_sub(width);
    pairs.clear();
    pairs.extend(
        scene[..n]
            .iter()
            .zip(&scene[width..])
            .map(|(&a, &b)| a as u16 | (b as u16) << 8),
    );
}

/// The lens pass over the first `out.len() / 8 * 8` output pixels (see `optics::lens_span`):
/// for each, the bilinear sample of the scene at `source` with the weights `fx | fy << 16` in
/// 1/256 (read from its [`pair_rows`]), times `brightness`, plus the read noise
/// `noise[k]·read_noise` (`noise` empty: none), then truncated into 0..=255. Returns how many
/// pixels it wrote.
///
/// # Safety
/// The CPU must have AVX2 ([`avx2`]); every `source[k] + 1` must index `pairs`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub unsafe fn lens_pass(
    pairs: &[u16],
    (source, weights): (&[u32], &[u32]),
    (noise, read_noise): (&[f32], f32),
    brightness: f32,
    out: &mut [u8],
) -> usize {
    let noisy = !noise.is_empty();
    let (low_bytes, full) = (_mm256_set1_epi16(0xff), _mm256_set1_epi32(256));
    let (scale, brightness, read_noise, half) = (
        _mm256_set1_ps(1.0 / 65536.0),
        _mm256_set1_ps(brightness),
        _mm256_set1_ps(read_noise),
        _mm256_set1_ps(0.5),
    );
    let (zero, top_level) = (_mm256_setzero_ps(), _mm256_set1_ps(255.0));
    let mut n = out.len().min(source.len()).min(weights.len());
    if noisy {
        n = n.min(noise.len());
    }
    let n = n / 8 * 8;
    let pairs_ptr = pairs.as_ptr() as *const i32;
    for k in (0..n).step_by(8) {
        let s = _mm256_loadu_si256(source.as_ptr().add(k) as *const __m256i);
        let w = _mm256_loadu_si256(weights.as_ptr().add(k) as *const __m256i);
        let (fx, fy) = (
            _mm256_and_si256(w, _mm256_set1_epi32(0xffff)),
            _mm256_srli_epi32::<16>(w),
        );
        // Bytes (p00, p10, p01, p11) per lane: the top row's pair (p00, p01) in the even bytes,
        // the bottom row's (p10, p11) in the odd ones, as 16-bit halves.
        let quad = _mm256_i32gather_epi32::<2>(pairs_ptr, s);
        let (top, bottom) = (
            _mm256_and_si256(quad, low_bytes),
            _mm256_and_si256(_mm256_srli_epi16::<8>(quad), low_bytes),
        );
        // p·(256 − fx) + p'·fx in 32 bits (madd: the pixels and weights fit 16 signed bits).
        let weights_x = _mm256_or_si256(_mm256_sub_epi32(full, fx), _mm256_slli_epi32::<16>(fx));
        let (t, b) = (
            _mm256_cvtepi32_ps(_mm256_madd_epi16(top, weights_x)),
            _mm256_cvtepi32_ps(_mm256_madd_epi16(bottom, weights_x)),
        );
        // The second stage in f32: every product and the sum stay below 2^24, so it is exact.
        let (wy, fyf) = (
            _mm256_cvtepi32_ps(_mm256_sub_epi32(full, fy)),
            _mm256_cvtepi32_ps(fy),
        );
        let value = _mm256_mul_ps(
            _mm256_add_ps(_mm256_mul_ps(t, wy), _mm256_mul_ps(b, fyf)),
            scale,
        );
        let n = if noisy {
            _mm256_mul_ps(_mm256_loadu_ps(noise.as_ptr().add(k)), read_noise)
        } else {
            _mm256_setzero_ps()
        };
        let x = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(value, brightness), n), half);
        store_levels(
            out.as_mut_ptr().add(k),
            _mm256_min_ps(_mm256_max_ps(x, zero), top_level),
        );
    }
    n
}

/// [`lens_pass`] in 16 lanes, over the first `out.len() / 16 * 16` output pixels.
///
/// # Safety
/// The CPU must have AVX-512 F and BW ([`avx512`]); every `source[k] + 1` must index `pairs`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw")]
pub unsafe fn lens_pass_512(
    pairs: &[u16],
    (source, weights): (&[u32], &[u32]),
    (noise, read_noise): (&[f32], f32),
    brightness: f32,
    out: &mut [u8],
) -> usize {
    let noisy = !noise.is_empty();
    let (low_bytes, low_half, full) = (
        _mm512_set1_epi16(0xff),
        _mm512_set1_epi32(0xffff),
        _mm512_set1_epi32(256),
    );
    let (scale, brightness, read_noise, half) = (
        _mm512_set1_ps(1.0 / 65536.0),
        _mm512_set1_ps(brightness),
        _mm512_set1_ps(read_noise),
        _mm512_set1_ps(0.5),
    );
    let (zero, top_level) = (_mm512_setzero_ps(), _mm512_set1_ps(255.0));
    let mut n = out.len().min(source.len()).min(weights.len());
    if noisy {
        n = n.min(noise.len());
    }
    let n = n / 16 * 16;
    let pairs_ptr = pairs.as_ptr() as *const i32;
    for k in (0..n).step_by(16) {
        let s = _mm512_loadu_si512(source.as_ptr().add(k) as *const _);
        let w = _mm512_loadu_si512(weights.as_ptr().add(k) as *const _);
        let (fx, fy) = (_mm512_and_si512(w, low_half), _mm512_srli_epi32::<16>(w));
        // As in `lens_pass`.
        let quad = _mm512_i32gather_epi32::<2>(s, pairs_ptr);
        let (top, bottom) = (
            _mm512_and_si512(quad, low_bytes),
            _mm512_and_si512(_mm512_srli_epi16::<8>(quad), low_bytes),
        );
        let weights_x = _mm512_or_si512(_mm512_sub_epi32(full, fx), _mm512_slli_epi32::<16>(fx));
        let (t, b) = (
            _mm512_cvtepi32_ps(_mm512_madd_epi16(top, weights_x)),
            _mm512_cvtepi32_ps(_mm512_madd_epi16(bottom, weights_x)),
        );
        let (wy, fyf) = (
            _mm512_cvtepi32_ps(_mm512_sub_epi32(full, fy)),
            _mm512_cvtepi32_ps(fy),
        );
        let value = _mm512_mul_ps(
            _mm512_add_ps(_mm512_mul_ps(t, wy), _mm512_mul_ps(b, fyf)),
            scale,
        );
        let n = if noisy {
            _mm512_mul_ps(_mm512_loadu_ps(noise.as_ptr().add(k)), read_noise)
        } else {
            _mm512_setzero_ps()
        };
        let x = _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(value, brightness), n), half);
        // In 0..=255 after the clamp: the truncating narrowing to bytes is exact.
        let levels = _mm512_cvtepi32_epi8(_mm512_cvttps_epi32(_mm512_min_ps(
            _mm512_max_ps(x, zero),
            top_level,
        )));
        _mm_storeu_si128(out.as_mut_ptr().add(k) as *mut __m128i, levels);
    }
    n
}

/// Eight values already in 0..=255, truncated to bytes and stored.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn store_levels(dst: *mut u8, x: __m256) {
    let i = _mm256_cvttps_epi32(x);
    let words = _mm_packus_epi32(_mm256_castsi256_si128(i), _mm256_extracti128_si256::<1>(i));
    let bytes = _mm_packus_epi16(words, words);
    _mm_storel_epi64(dst as *mut __m128i, bytes);
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::super::ground::{texture_span, TEXELS};
    use super::super::optics::lens_span;
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Whether this machine can run the kernels; a machine without AVX2 runs the portable loops
    /// only, and there is nothing to compare.
    fn has_avx2() -> bool {
        std::is_x86_feature_detected!("avx2")
    }

    /// Whether the 16-lane kernels can run here too (the tests ignore `LINEFOLLOW_NO_SIMD`).
    fn has_avx512() -> bool {
        std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("avx512bw")
    }

    #[test]
    fn the_avx2_and_avx512_texture_kernels_give_the_portable_loops_bits() {
        if !has_avx2() {
            eprintln!("no AVX2 on this CPU: the portable loop is the only path");
            return;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut quads = Box::new([0u32; TEXELS * TEXELS]);
        quads.iter_mut().for_each(|q| *q = rng.random());
        for _ in 0..200 {
            let len = rng.random_range(0..400usize);
            let start = (rng.random::<i32>(), rng.random::<i32>());
            let step = (
                rng.random_range(-300_000..300_000),
                rng.random_range(-300_000..300_000),
            );
            let (base, scale) = (
                rng.random_range(0.0..255.0f32),
                rng.random_range(0.0..1e-4f32),
            );
            let (mut simd, mut portable) = (vec![0.0f32; len], vec![0.0f32; len]);
            // SAFETY: the CPU has AVX2.
            let done = unsafe { texture_row(&quads, start, step, base, scale, &mut simd) };
            assert_eq!(done, len / 8 * 8);
            let at = (
                start.0.wrapping_add(step.0.wrapping_mul(done as i32)),
                start.1.wrapping_add(step.1.wrapping_mul(done as i32)),
            );
            texture_span(&quads, at, step, base, scale, &mut simd[done..]);
            texture_span(&quads, start, step, base, scale, &mut portable);
            assert!(
                simd.iter()
                    .zip(&portable)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "len {len}, start {start:?}, step {step:?}"
            );
            if has_avx512() {
                let mut wide = vec![0.0f32; len];
                // SAFETY: the CPU has AVX-512 F and BW.
                let done = unsafe { texture_row_512(&quads, start, step, base, scale, &mut wide) };
                assert_eq!(done, len / 16 * 16);
                let at = (
                    start.0.wrapping_add(step.0.wrapping_mul(done as i32)),
                    start.1.wrapping_add(step.1.wrapping_mul(done as i32)),
                );
                texture_span(&quads, at, step, base, scale, &mut wide[done..]);
                assert!(
                    wide.iter()
                        .zip(&portable)
                        .all(|(a, b)| a.to_bits() == b.to_bits()),
                    "16 lanes: len {len}, start {start:?}, step {step:?}"
                );
            }
        }
    }

    #[test]
    fn the_avx2_and_avx512_lens_kernels_give_the_portable_loops_bits() {
        if !has_avx2() {
            eprintln!("no AVX2 on this CPU: the portable loop is the only path");
            return;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let (sw, sh) = (50usize, 40usize);
        let scene: Vec<u8> = (0..sw * sh).map(|_| rng.random()).collect();
        let mut pairs = vec![];
        // SAFETY: the CPU has AVX2.
        unsafe { pair_rows(&scene, sw, &mut pairs) };
        for case in 0..200 {
            let n = rng.random_range(0..300usize);
            // Sources anywhere the 2 × 2 neighbourhood fits, the last one included.
            let source: Vec<u32> = (0..n)
                .map(|k| {
                    if k == 0 {
                        ((sh - 2) * sw + sw - 2) as u32
                    } else {
                        (rng.random_range(0..sh - 1) * sw + rng.random_range(0..sw - 1)) as u32
                    }
                })
                .collect();
            let weights: Vec<u32> = (0..n)
                .map(|_| rng.random_range(0..=256u32) | rng.random_range(0..=256u32) << 16)
                .collect();
            let noise: Vec<f32> = if case % 3 == 0 {
                vec![]
            } else {
                (0..n).map(|_| rng.random_range(-3.0..3.0f32)).collect()
            };
            let read_noise = rng.random_range(0.5..4.0f32);
            let brightness = rng.random_range(0.5..2.0f32);
            let (mut simd, mut portable) = (vec![0u8; n], vec![0u8; n]);
            // SAFETY: the CPU has AVX2, and the sources' neighbourhoods are in the scene.
            let done = unsafe {
                lens_pass(
                    &pairs,
                    (&source, &weights),
                    (&noise, read_noise),
                    brightness,
                    &mut simd,
                )
            };
            assert_eq!(done, n / 8 * 8);
            let rest = if noise.is_empty() {
                &noise[..]
            } else {
                &noise[done..]
            };
            lens_span(
                &scene,
                sw,
                (&source[done..], &weights[done..]),
                (rest, read_noise),
                brightness,
                &mut simd[done..],
            );
            lens_span(
                &scene,
                sw,
                (&source, &weights),
                (&noise, read_noise),
                brightness,
                &mut portable,
            );
            assert_eq!(simd, portable, "case {case}");
            if has_avx512() {
                let mut wide = vec![0u8; n];
                // SAFETY: the CPU has AVX-512 F and BW, and the sources' neighbourhoods are in the scene.
                let done = unsafe {
                    lens_pass_512(
                        &pairs,
                        (&source, &weights),
                        (&noise, read_noise),
                        brightness,
                        &mut wide,
                    )
                };
                assert_eq!(done, n / 16 * 16);
                let rest = if noise.is_empty() {
                    &noise[..]
                } else {
                    &noise[done..]
                };
                lens_span(
                    &scene,
                    sw,
                    (&source[done..], &weights[done..]),
                    (rest, read_noise),
                    brightness,
                    &mut wide[done..],
                );
                assert_eq!(wide, portable, "case {case}, 16 lanes");
            }
        }
    }
}
