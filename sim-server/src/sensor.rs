//! Sensor noise and lighting changes, applied to a rendered frame (see `protocol::config::SensorConfig`).
//!
//! Noise comes from a fixed table of standard-normal draws (made once per world from a fixed
//! seed), read from a random offset with a random odd stride each frame: cheap enough to keep a
//! noisy step within a small factor of a clean one, and fully determined by the env's RNG.

use protocol::config::SensorConfig;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Entries in the noise table (a power of two, so offsets wrap with a mask).
const TABLE_LEN: usize = 1 << 16;

/// The per-world part: the noise table, already scaled by `noise_std` (fixed point, 1/16 level).
#[derive(Clone, Debug)]
pub struct SensorModel {
    config: SensorConfig,
    noise: Vec<i16>,
}

/// The per-episode lighting of one environment.
#[derive(Clone, Copy, Debug, PartialEq, bincode::Encode, bincode::Decode)]
pub struct Lighting {
    pub gain: f64,
    pub offset: f64,
    pub ramp: f64,
}

impl Default for Lighting {
    fn default() -> Self {
        Lighting {
            gain: 1.0,
            offset: 0.0,
            ramp: 0.0,
        }
    }
}

/// Standard normal draw (Box–Muller), so streams depend only on the RNG's words.
pub fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl SensorModel {
    pub fn new(config: &SensorConfig) -> SensorModel {
        let noise = if config.noise_std > 0.0 {
            let mut rng = ChaCha8Rng::seed_from_u64(0x5e45_0a15e);
            (0..TABLE_LEN)
                .map(|_| {
                    (standard_normal(&mut rng) * config.noise_std * 16.0)
                        .round()
                        .clamp(-32000.0, 32000.0) as i16
                })
                .collect()
        } else {
            Vec::new()
        };
        SensorModel {
            config: config.clone(),
            noise,
        }
    }

    pub fn is_ideal(&self) -> bool {
        self.config.is_ideal()
    }

    /// Draws an episode's lighting.
    pub fn draw_lighting(&self, rng: &mut ChaCha8Rng) -> Lighting {
        let mut symmetric = |amplitude: f64| {
            if amplitude > 0.0 {
                amplitude * (2.0 * rng.random::<f64>() - 1.0)
            } else {
                0.0
            }
        };
        Lighting {
            gain: 1.0 + symmetric(self.config.gain_jitter),
            offset: symmetric(self.config.offset_jitter),
            ramp: symmetric(self.config.ramp_jitter),
        }
    }

    /// Applies lighting and a fresh noise draw to `frame` (row-major, `width` wide).
    pub fn apply(&self, frame: &mut [u8], width: usize, lighting: &Lighting, rng: &mut ChaCha8Rng) {
        if self.is_ideal() {
            return;
        }
        // Fixed point with 4 fractional bits: value·16 = gain·16·p + (offset + ramp(u))·16 + noise.
        let gain = (lighting.gain * 256.0).round() as i32;
        let (start, stride) = if self.noise.is_empty() {
            (0, 0)
        } else {
            (
                rng.random_range(0..TABLE_LEN),
                2 * rng.random_range(0..TABLE_LEN / 2) + 1,
            )
        };
        let mut k = start;
        let ramp_per_px = lighting.ramp / width as f64;
        for row in frame.chunks_exact_mut(width) {
            for (u, px) in row.iter_mut().enumerate() {
                let light = ((lighting.offset + ramp_per_px * (u as f64 + 0.5)
                    - 0.5 * lighting.ramp)
                    * 16.0) as i32;
                let noise = if self.noise.is_empty() {
                    0
                } else {
                    self.noise[k & (TABLE_LEN - 1)] as i32
                };
                k = k.wrapping_add(stride);
                let v = ((*px as i32 * gain) >> 4) + light + noise; // in 1/16 levels
                *px = ((v + 8) >> 4).clamp(0, 255) as u8;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ideal_sensor_leaves_the_frame_alone() {
        let model = SensorModel::new(&SensorConfig::default());
        let mut frame = vec![40u8, 230, 128, 7];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        model.apply(&mut frame, 2, &Lighting::default(), &mut rng);
        assert_eq!(frame, vec![40, 230, 128, 7]);
    }

    #[test]
    fn noise_has_the_configured_spread_and_no_bias() {
        let model = SensorModel::new(&SensorConfig {
            noise_std: 8.0,
            ..Default::default()
        });
        let mut frame = vec![128u8; 320 * 240];
        model.apply(
            &mut frame,
            320,
            &Lighting::default(),
            &mut ChaCha8Rng::seed_from_u64(3),
        );
        let n = frame.len() as f64;
        let mean = frame.iter().map(|&p| p as f64).sum::<f64>() / n;
        let std = (frame
            .iter()
            .map(|&p| (p as f64 - mean).powi(2))
            .sum::<f64>()
            / n)
            .sqrt();
        assert!((mean - 128.0).abs() < 0.2, "mean {mean}");
        assert!((std - 8.0).abs() < 0.3, "std {std}");
    }

    #[test]
    fn lighting_scales_offsets_and_ramps() {
        let model = SensorModel::new(&SensorConfig {
            gain_jitter: 0.5,
            ..Default::default()
        });
        let light = Lighting {
            gain: 1.5,
            offset: -10.0,
            ramp: 20.0,
        };
        let mut frame = vec![100u8; 10];
        model.apply(&mut frame, 10, &light, &mut ChaCha8Rng::seed_from_u64(0));
        // Pixel u gets 150 − 10 + 20·((u + ½)/10 − ½).
        for (u, &p) in frame.iter().enumerate() {
            let expected = 150.0 - 10.0 + 20.0 * ((u as f64 + 0.5) / 10.0 - 0.5);
            assert!(
                (p as f64 - expected).abs() <= 1.0,
                "u={u}: {p} vs {expected}"
            );
        }
        let mut bright = vec![250u8; 4];
        model.apply(&mut bright, 4, &light, &mut ChaCha8Rng::seed_from_u64(0));
        assert!(
            bright.iter().all(|&p| p == 255),
            "saturates instead of wrapping"
        );
    }
}
