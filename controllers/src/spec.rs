//! A law and its parameters as the user gives them, resolved against a configuration: the one
//! builder behind `sim-server run --controller` and the reference law the server computes on
//! every frame (`EnvConfig::reference_law`). Adding a law = a `ReferenceLaw` variant and an arm here.

use crate::paper::{PaperLaw, PaperParams, PaperTuning};
use crate::{Horizon, KzLaw, KzParams, Perception, Policy, Section6Law, Section6Params};
use protocol::{ConfigError, EnvConfig, ReferenceLaw};

/// Which law, with its parameters as the user gave them.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSpec {
    pub kind: ReferenceLaw,
    pub v0: f64,
    /// The gain; for `Kz` either this or (σ, ϖ, R) may be given (default 4·V0/H²).
    pub k: Option<f64>,
    /// Default: the configuration's `reference_horizon_m`.
    pub horizon: Option<Horizon>,
    /// The paper's dimensionless parameters for a circle of radius `radius`.
    pub sigma_varpi: Option<(f64, f64, f64)>,
    pub threshold: u8,
    pub perception: Perception,
    /// The full system's parts and settings (`Paper` only).
    pub paper: PaperTuning,
}

impl ControllerSpec {
    /// The reference law of `cfg` as the server computes it: on the rendered frame (or the true
    /// geometry, `reference_perception = "exact"`), at `reference_horizon_m`, speed V0, the midpoint threshold, gain `k` (k·Z only; default 4·V0/H²).
    pub fn reference(cfg: &EnvConfig, k: Option<f64>) -> ControllerSpec {
        ControllerSpec {
            kind: cfg.reference_law,
            v0: cfg.v0,
            k,
            horizon: Some(Horizon::Metres(cfg.reference_horizon_m)),
            sigma_varpi: None,
            threshold: cfg.line.midpoint_threshold(),
            perception: cfg.reference_perception,
            paper: PaperTuning {
                lateral_accel: cfg.reference_lateral_accel,
                ..PaperTuning::default()
            },
        }
    }

    /// The controller, resolved against the configuration's camera. Errors name the flag and its range.
    pub fn build(&self, cfg: &EnvConfig) -> Result<Box<dyn Policy>, ConfigError> {
        let camera = &cfg.camera;
        let horizon = self
            .horizon
            .unwrap_or(Horizon::Metres(cfg.reference_horizon_m));
        match self.kind {
            ReferenceLaw::Kz => {
                let params = match (self.sigma_varpi, self.k) {
                    (Some(_), Some(_)) => {
                        return Err(ConfigError::new(
                            "k",
                            "give either k or (sigma, varpi, radius), not both",
                        ))
                    }
                    (Some((sigma, varpi, radius)), None) => {
                        if self.horizon.is_some() {
                            return Err(ConfigError::new(
                                "horizon_m",
                                "is set by sigma·radius; do not give it with sigma",
                            ));
                        }
                        KzParams::from_sigma_varpi(
                            camera,
                            sigma,
                            varpi,
                            radius,
                            self.v0,
                            self.threshold,
                        )?
                    }
                    (None, k) => {
                        let h =
                            crate::perception::HorizonRow::resolve(camera, horizon)?.distance_m();
                        if k.is_none() && (self.v0.is_nan() || self.v0 <= 0.0) {
                            // The default gain follows from V0: name the value the user gave.
                            return Err(ConfigError::new(
                                "v0",
                                format!(
                                    "{} gives no default gain 4·V0/H² (it needs V0 > 0); give k",
                                    self.v0
                                ),
                            ));
                        }
                        let k = k.unwrap_or_else(|| KzParams::critically_damped_gain(self.v0, h));
                        KzParams::new(camera, k, self.v0, horizon, self.threshold)?
                    }
                };
                Ok(Box::new(KzLaw::new(params, camera, self.perception)))
            }
            ReferenceLaw::Section6 => {
                if self.k.is_some() || self.sigma_varpi.is_some() {
                    return Err(ConfigError::new("k", "the section-6 law sets its own gain from the curvature; do not give k or sigma/varpi"));
                }
                let params = Section6Params::new(camera, self.v0, horizon, self.threshold)?;
                Ok(Box::new(Section6Law::new(params, camera, self.perception)))
            }
            ReferenceLaw::Paper => {
                if self.k.is_some() || self.sigma_varpi.is_some() {
                    return Err(ConfigError::new("k", "the paper's full system sets its own gain from the curvature; do not give k or sigma/varpi"));
                }
                let mut params =
                    PaperParams::new(camera, self.v0, horizon, self.threshold, cfg.line.width_m)?;
                params.wheel_limits = cfg.wheel_limits.clone();
                Ok(Box::new(PaperLaw::new(
                    self.paper.apply(params)?,
                    camera,
                    self.perception,
                )))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_of_a_config_is_its_law_at_its_horizon() {
        let mut cfg = EnvConfig {
            reference_horizon_m: 0.3,
            ..Default::default()
        };
        for law in ReferenceLaw::ALL {
            cfg.reference_law = law;
            let policy = ControllerSpec::reference(&cfg, None).build(&cfg).unwrap();
            assert_eq!(policy.describe()["controller"], law.name());
            assert!(
                (policy.horizon_m() - 0.3).abs() < 0.01,
                "{}",
                policy.horizon_m()
            );
        }
        let e = ControllerSpec::reference(&cfg, Some(5.0))
            .build(&cfg)
            .err()
            .expect("section 6 with a gain");
        assert_eq!(e.field, "k", "section 6 takes no gain");
    }

    #[test]
    fn the_paper_reference_takes_the_configs_lateral_acceleration_bound() {
        let mut cfg = EnvConfig {
            reference_law: ReferenceLaw::Paper,
            ..Default::default()
        };
        let default = ControllerSpec::reference(&cfg, None).build(&cfg).unwrap();
        assert_eq!(default.describe()["lateral_accel"], 0.15);
        cfg.reference_lateral_accel = Some(16.0);
        let race = ControllerSpec::reference(&cfg, None).build(&cfg).unwrap();
        assert_eq!(race.describe()["lateral_accel"], 16.0);
    }
}
