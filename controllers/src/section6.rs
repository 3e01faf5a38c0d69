//! The improvement of section 6: on a circle of curvature c, choosing ϖ = 1 − √(1 − σ²) (σ = H·c)
//! puts P right on the line (v̄ = 1). With ϖ = V0 / (k R²) this means
//!
//! k(c) = V0 · c² / (1 − √(1 − H²c²)) = V0 · (1 + √(1 − H²c²)) / H²,
//!
//! which is smooth in c, from 2·V0/H² on a straight to V0/H² at H·c = 1. The law estimates c
//! from the image (the line's target points on eight rows, mapped to the ground, an algebraic
//! least-squares circle fit through them, `perception::fit_curvature`, then low-pass filtered) and
//! applies ω = k(c)·Z. With exact perception it takes Z and c from the true geometry at the horizon.
//!
//! Lost line: as for the k·Z law, the last Z (and the last curvature) are held.

use crate::perception::{fit_curvature, HeldMeasurement, Horizon, HorizonRow, Perception};
use crate::{Action, Observation, Policy};
use protocol::{CameraModel, ConfigError};
use serde_json::json;

#[derive(Clone, Debug, PartialEq)]
pub struct Section6Params {
    pub v0: f64,
    pub horizon: HorizonRow,
    pub threshold: u8,
    /// Rows on which the line is measured to estimate its curvature.
    pub curvature_rows: Vec<HorizonRow>,
    /// Weight of a new curvature estimate in the low-pass filter, in (0, 1].
    pub smoothing: f64,
    /// Cap on σ = H·|c| in the gain formula (the formula needs σ < 1).
    pub max_sigma: f64,
}

impl Section6Params {
    pub fn new(
        camera: &CameraModel,
        v0: f64,
        horizon: Horizon,
        threshold: u8,
    ) -> Result<Section6Params, ConfigError> {
        ConfigError::check_range("v0", v0, -5.0, 5.0)?;
        let horizon = HorizonRow::resolve(camera, horizon)?;
        // Eight rows spread over the lower 90 % of the image, where the ground is resolved best.
        let h = camera.height;
        let curvature_rows = (0..8)
            .map(|i| Horizon::Row(h - 1 - i * (h * 9 / 10) / 8))
            .map(|r| HorizonRow::resolve(camera, r))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Section6Params {
            v0,
            horizon,
            threshold,
            curvature_rows,
            smoothing: 0.3,
            max_sigma: 0.95,
        })
    }

    /// The gain that puts P on a circle of curvature `c`.
    pub fn gain(&self, curvature: f64) -> f64 {
        let h = self.horizon.distance_m();
        let sigma = (h * curvature.abs()).min(self.max_sigma);
        self.v0 * (1.0 + (1.0 - sigma * sigma).sqrt()) / (h * h)
    }
}

#[derive(Clone, Debug)]
pub struct Section6Law {
    params: Section6Params,
    width: usize,
    perception: Perception,
    held: HeldMeasurement,
    curvature: f64,
    points: Vec<(f64, f64)>,
}

impl Section6Law {
    pub fn new(
        params: Section6Params,
        camera: &CameraModel,
        perception: Perception,
    ) -> Section6Law {
        Section6Law {
            params,
            width: camera.width as usize,
            perception,
            held: HeldMeasurement::default(),
            curvature: 0.0,
            points: Vec::new(),
        }
    }

    /// The filtered curvature estimate (1/m).
    pub fn curvature(&self) -> f64 {
        self.curvature
    }

    fn estimate_curvature(&mut self, frame: &[u8]) -> Option<f64> {
        self.points.clear();
        for row in &self.params.curvature_rows {
            if let Some(y) = row.measure(frame, self.width, self.params.threshold) {
                self.points.push((row.distance_m(), y));
            }
        }
        fit_curvature(&self.points)
    }
}

impl Policy for Section6Law {
    fn act(&mut self, obs: &Observation) -> Action {
        let (z, c) = match self.perception {
            Perception::Image => (
                self.params
                    .horizon
                    .measure(obs.frame, self.width, self.params.threshold),
                self.estimate_curvature(obs.frame),
            ),
            Perception::Exact => match obs.exact {
                Some(e) => (e.z, e.z.map(|_| e.curvature)),
                None => (None, None),
            },
        };
        let z = self.held.update(z);
        if let Some(c) = c {
            self.curvature += self.params.smoothing * (c - self.curvature);
        }
        Action {
            v: self.params.v0,
            omega: self.params.gain(self.curvature) * z,
            pan: None,
        }
    }

    fn reset(&mut self) {
        self.held = HeldMeasurement::default();
        self.curvature = 0.0;
    }

    fn memory(&self) -> Vec<u8> {
        crate::memory::encode(&(self.held, self.curvature))
    }

    fn set_memory(&mut self, memory: &[u8]) -> Result<(), String> {
        (self.held, self.curvature) = crate::memory::decode(memory)?;
        Ok(())
    }

    fn last_measurement(&self) -> Option<f64> {
        self.held.current()
    }

    fn horizon_m(&self) -> f64 {
        self.params.horizon.distance_m()
    }

    fn describe(&self) -> serde_json::Value {
        json!({
            "controller": "section6",
            "v0": self.params.v0,
            "horizon_m": self.horizon_m(),
            "horizon_row": self.params.horizon.row,
            "threshold": self.params.threshold,
            "perception": self.perception,
            "curvature_rows": self.params.curvature_rows.iter().map(|r| r.row).collect::<Vec<_>>(),
            "curvature_smoothing": self.params.smoothing,
            "max_sigma": self.params.max_sigma,
            "k_straight": self.params.gain(0.0),
            "lost_line": "hold the last measured Z and curvature",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gain_puts_p_on_the_circle() {
        // With this gain, ϖ = V0/(k R²) must equal 1 − √(1 − σ²).
        let cam = CameraModel::default();
        let p = Section6Params::new(&cam, 0.2, Horizon::Metres(0.312), 128).unwrap();
        let h = p.horizon.distance_m();
        for r in [0.5, 0.8, 2.0] {
            let k = p.gain(1.0 / r);
            let varpi = 0.2 / (k * r * r);
            let sigma: f64 = h / r;
            assert!((varpi - (1.0 - (1.0 - sigma * sigma).sqrt())).abs() < 1e-12);
        }
        assert!((p.gain(0.0) - 2.0 * 0.2 / (h * h)).abs() < 1e-12);
    }
}
