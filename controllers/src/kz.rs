//! The paper's law (section 4): constant forward speed V0 and ω = k·Z, where Z is the lateral
//! offset of the target point seen on the horizon row.
//!
//! Lost line: when no pixel of the horizon row is bright, the law keeps the last Z it measured
//! (so it keeps turning towards where it last saw the line; 0 before the first sighting).

use crate::perception::{HeldMeasurement, Horizon, HorizonRow, Perception};
use crate::{Action, Observation, Policy};
use protocol::{CameraModel, ConfigError};
use serde_json::json;

/// Parameters of the k·Z law, resolved against a camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KzParams {
    /// Gain k (rad/s per metre of Z).
    pub k: f64,
    /// Forward speed V0 (m/s).
    pub v0: f64,
    pub horizon: HorizonRow,
    /// Grey level at or above which a pixel counts as line.
    pub threshold: u8,
}

impl KzParams {
    pub fn new(
        camera: &CameraModel,
        k: f64,
        v0: f64,
        horizon: Horizon,
        threshold: u8,
    ) -> Result<KzParams, ConfigError> {
        ConfigError::check_range("k", k, 0.0, 1e4)?;
        ConfigError::check_range("v0", v0, -5.0, 5.0)?;
        Ok(KzParams {
            k,
            v0,
            horizon: HorizonRow::resolve(camera, horizon)?,
            threshold,
        })
    }

    /// The default gain: the paper's critically damped family ϖ = σ²/4, i.e. k = 4·V0/H²
    /// whatever R is (`horizon_m` is the effective horizon H).
    pub fn critically_damped_gain(v0: f64, horizon_m: f64) -> f64 {
        4.0 * v0 / (horizon_m * horizon_m)
    }

    /// The paper's (σ, ϖ) for a circle of radius R: k = V0 / (ϖ R²), H = σ R.
    pub fn from_sigma_varpi(
        camera: &CameraModel,
        sigma: f64,
        varpi: f64,
        radius: f64,
        v0: f64,
        threshold: u8,
    ) -> Result<KzParams, ConfigError> {
        ConfigError::check_above("sigma", sigma, 0.0, 1.0)?;
        ConfigError::check_above("varpi", varpi, 0.0, 1e3)?;
        ConfigError::check_above("radius", radius, 0.0, 1e4)?;
        Self::new(
            camera,
            v0 / (varpi * radius * radius),
            v0,
            Horizon::Metres(sigma * radius),
            threshold,
        )
    }

    /// Z measured on `frame`, or None when the horizon row shows no line.
    #[inline]
    pub fn measure(&self, frame: &[u8], width: usize) -> Option<f64> {
        self.horizon.measure(frame, width, self.threshold)
    }

    /// ω for this frame, with the lost-line rule applied through `held`.
    #[inline]
    pub fn omega(&self, frame: &[u8], width: usize, held: &mut HeldMeasurement) -> f64 {
        self.k * held.update(self.measure(frame, width))
    }
}

/// The k·Z law as a policy.
#[derive(Clone, Debug)]
pub struct KzLaw {
    params: KzParams,
    width: usize,
    perception: Perception,
    held: HeldMeasurement,
}

impl KzLaw {
    pub fn new(params: KzParams, camera: &CameraModel, perception: Perception) -> KzLaw {
        KzLaw {
            params,
            width: camera.width as usize,
            perception,
            held: HeldMeasurement::default(),
        }
    }

    pub fn params(&self) -> &KzParams {
        &self.params
    }
}

impl Policy for KzLaw {
    fn act(&mut self, obs: &Observation) -> Action {
        let z = match self.perception {
            Perception::Image => self.params.measure(obs.frame, self.width),
            Perception::Exact => obs.exact.and_then(|e| e.z),
        };
        Action {
            v: self.params.v0,
            omega: self.params.k * self.held.update(z),
            pan: None,
        }
    }

    fn reset(&mut self) {
        self.held = HeldMeasurement::default();
    }

    fn memory(&self) -> Vec<u8> {
        crate::memory::encode(&self.held)
    }

    fn set_memory(&mut self, memory: &[u8]) -> Result<(), String> {
        self.held = crate::memory::decode(memory)?;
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
            "controller": "kz",
            "k": self.params.k,
            "v0": self.params.v0,
            "horizon_m": self.horizon_m(),
            "horizon_row": self.params.horizon.row,
            "threshold": self.params.threshold,
            "perception": self.perception,
            "lost_line": "hold the last measured Z",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn omega_is_k_times_z_and_holds_the_last_z_when_lost() {
        let cam = CameraModel::default();
        let p = KzParams::new(&cam, 8.0, 0.2, Horizon::Row(120), 128).unwrap();
        let mut law = KzLaw::new(p, &cam, Perception::Image);
        let mut frame = vec![40u8; 320 * 240];
        frame[120 * 320 + 60..120 * 320 + 70].fill(230);
        let a = law.act(&Observation {
            frame: &frame,
            exact: None,
            pan: 0.0,
        });
        let z = law.last_measurement().unwrap();
        assert!(z > 0.0 && (a.omega - 8.0 * z).abs() < 1e-12 && a.v == 0.2);
        frame.fill(40);
        let lost = law.act(&Observation {
            frame: &frame,
            exact: None,
            pan: 0.0,
        });
        assert_eq!(law.last_measurement(), None);
        assert_eq!(lost.omega, a.omega);
    }

    #[test]
    fn sigma_varpi_give_the_paper_gain() {
        let cam = CameraModel::default();
        let p = KzParams::from_sigma_varpi(&cam, 0.39, 0.039, 0.8, 0.2, 128).unwrap();
        assert!((p.k - 0.2 / (0.039 * 0.64)).abs() < 1e-12);
        assert_eq!(
            KzParams::from_sigma_varpi(&cam, 1.3, 0.1, 0.8, 0.2, 128)
                .unwrap_err()
                .field,
            "sigma"
        );
    }
}
