//! Environment configuration. Every field has a default; `validate` names the field and the
//! allowed range of the first bad value. Serialized as JSON between the Python client and the server.

use crate::camera::CameraModel;
use crate::error::ConfigError;
use crate::track_spec::TrackSpec;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    pub track: TrackSpec,
    pub camera: CameraModel,
    pub line: LineStyle,
    /// Control period (s). The paper's camera is a TV-norm camera: 25 frames per second.
    pub dt: f64,
    /// Forward speed used when an action does not set one (m/s).
    pub v0: f64,
    /// Wheel-speed limits; `None` (the default) reproduces the paper's ideal unicycle.
    pub wheel_limits: Option<WheelLimits>,
    pub reward: RewardConfig,
    pub termination: TerminationConfig,
    /// Episode length in steps before `truncated`; 0 means never.
    pub max_steps: u32,
    pub start: StartConfig,
    /// Sensor noise and lighting changes (all off by default).
    pub sensor: SensorConfig,
    /// Image row (ground distance ahead of P) at which the per-step exact Z is measured and the
    /// reference law looks.
    pub reference_horizon_m: f64,
    /// The paper's law whose ω on every frame the records carry (`reference_omega`).
    pub reference_law: ReferenceLaw,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            track: TrackSpec::default(),
            camera: CameraModel::default(),
            line: LineStyle::default(),
            dt: 1.0 / 25.0,
            v0: 0.2,
            wheel_limits: None,
            reward: RewardConfig::default(),
            termination: TerminationConfig::default(),
            max_steps: 1500,
            start: StartConfig::default(),
            sensor: SensorConfig::default(),
            reference_horizon_m: 0.25,
            reference_law: ReferenceLaw::default(),
        }
    }
}

/// The paper's laws, as the server serves them per frame and `sim-server run --controller` drives them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", try_from = "String")]
pub enum ReferenceLaw {
    /// ω = k·Z at constant V0 (section 4).
    #[default]
    Kz,
    /// k adapted to the curvature estimated in the image so that P sits on the line (section 6).
    Section6,
    /// The paper's full experimental system: section 6 with camera pan, speed modulation, an
    /// adaptive horizon and the width check (sections 7–8).
    Paper,
}

impl ReferenceLaw {
    pub const ALL: [ReferenceLaw; 3] = [ReferenceLaw::Kz, ReferenceLaw::Section6, ReferenceLaw::Paper];

    pub fn name(self) -> &'static str {
        match self {
            ReferenceLaw::Kz => "kz",
            ReferenceLaw::Section6 => "section6",
            ReferenceLaw::Paper => "paper",
        }
    }
}

impl TryFrom<String> for ReferenceLaw {
    type Error = String;

    /// The spelling of the JSON config; the error names the field and the allowed values.
    fn try_from(name: String) -> Result<Self, String> {
        Self::ALL.into_iter().find(|law| law.name() == name).ok_or_else(|| {
            let allowed: Vec<String> = Self::ALL.iter().map(|l| format!("`{}`", l.name())).collect();
            format!("reference_law `{name}` is not one of {}", allowed.join(", "))
        })
    }
}

/// The painted line and the ground it lies on (8-bit grey levels).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LineStyle {
    pub width_m: f64,
    pub line_level: u8,
    pub ground_level: u8,
}

impl Default for LineStyle {
    fn default() -> Self {
        Self { width_m: 0.02, line_level: 230, ground_level: 40 }
    }
}

impl LineStyle {
    /// The default grey-level threshold of the laws' image processing: halfway between the
    /// line and the ground.
    pub fn midpoint_threshold(&self) -> u8 {
        ((self.line_level as u16 + self.ground_level as u16) / 2) as u8
    }
}

/// Differential-drive wheel limits (the paper's robot: 7.4 cm between the wheels).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WheelLimits {
    pub axle_m: f64,
    pub max_wheel_speed: f64,
}

impl Default for WheelLimits {
    fn default() -> Self {
        Self { axle_m: 0.074, max_wheel_speed: 0.5 }
    }
}

/// The reward of a step, in one of two versions (`version`, default `"v1"`).
///
/// `"v1"` (`LineFollow-v1`): `progress_weight · Δs·(1 − κ·e) / (v0·dt) − lateral_weight · (e / termination.max_lateral_m)²`,
/// with Δs the progress of P's foot along the centre line (m), κ the signed curvature there
/// (1/m, left turns positive) and e the signed lateral error of P (m, left positive); κ·e is
/// averaged over the step's two ends. Why: a point at distance e from a line of curvature κ moves
/// `1/(1 − κe)` times faster than its foot on the line, so `Δs·(1 − κe)` is the distance the
/// robot itself covered along the line's direction. Travelling parallel to the line at v0 earns
/// exactly `progress_weight` per step at every offset and curvature: the progress term no longer
/// grows with e (its slope at e = 0 is 0, where v0's is κ), so the lateral term is the only part
/// that depends on e and the line is the strict maximum on every curve. The lateral term stays a
/// square, bounded by `lateral_weight` inside the termination bound: with `|e|` instead, a robot
/// off the line earns less than nothing per step and ending the episode early pays (the CEM
/// learner of the tests then lost every episode within 1.3 s).
///
/// `"v0"` (`LineFollow-v0`, kept to reproduce old results): `progress_weight · Δs / (v0·dt) −
/// lateral_weight · (e / termination.max_lateral_m)²`. Because Δs is measured on the centre line,
/// a robot running inside a curve (e·κ > 0) gains arc length faster than one on it, and near
/// e = 0 that gain (slope κ) beats the square's penalty (slope 0): v0 pays for cutting corners.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    pub version: RewardVersion,
    pub progress_weight: f64,
    pub lateral_weight: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self { version: RewardVersion::V1, progress_weight: 1.0, lateral_weight: 1.0 }
    }
}

/// Which reward formula (see [`RewardConfig`]); spelled `"v0"` / `"v1"` in the config.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RewardVersion {
    /// Progress on the centre line, squared lateral penalty (pays for cutting corners).
    V0,
    /// The robot's own progress along the line, squared lateral penalty: the line is the maximum.
    #[default]
    V1,
}

/// When an episode is over for good (`terminated`, never folded into `truncated`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TerminationConfig {
    /// The line out of view for this long (s) ends the episode.
    pub lost_timeout_s: f64,
    /// P farther than this from the line (m) ends the episode.
    pub max_lateral_m: f64,
}

impl Default for TerminationConfig {
    fn default() -> Self {
        Self { lost_timeout_s: 1.0, max_lateral_m: 0.25 }
    }
}

/// The starting state: the track start, optionally perturbed (drawn from the env's seeded RNG).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StartConfig {
    /// Lateral offset of P from the line (m, left positive), before the random part.
    pub lateral_offset_m: f64,
    /// Heading error (rad, anticlockwise positive), before the random part.
    pub heading_offset_rad: f64,
    /// Standard deviation of the lateral offset of P from the line (m).
    pub lateral_std_m: f64,
    /// Standard deviation of the heading error (rad).
    pub heading_std_rad: f64,
    /// Start at a uniformly drawn arc length instead of s = 0 (closed tracks only make sense).
    pub random_progress: bool,
}

impl Default for StartConfig {
    fn default() -> Self {
        Self { lateral_offset_m: 0.0, heading_offset_rad: 0.0, lateral_std_m: 0.0, heading_std_rad: 0.0, random_progress: false }
    }
}

/// Imperfections of the camera and of the scene, drawn from the environment's seeded RNG, so
/// they are as reproducible as everything else. The frame becomes
/// `gain·p + offset + ramp·(u/width − ½) + noise`, clamped to 0..=255, where gain, offset and
/// ramp are drawn once per episode and the noise is drawn for every frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorConfig {
    /// Standard deviation of the per-pixel noise (grey levels).
    pub noise_std: f64,
    /// Lighting gain drawn uniformly in [1 − gain_jitter, 1 + gain_jitter].
    pub gain_jitter: f64,
    /// Lighting offset drawn uniformly in [−offset_jitter, offset_jitter] (grey levels).
    pub offset_jitter: f64,
    /// A shadow across the image: a left-to-right ramp of amplitude drawn uniformly in
    /// [−ramp_jitter, ramp_jitter] (grey levels).
    pub ramp_jitter: f64,
}

impl SensorConfig {
    pub fn is_ideal(&self) -> bool {
        self.noise_std == 0.0 && self.gain_jitter == 0.0 && self.offset_jitter == 0.0 && self.ramp_jitter == 0.0
    }
}

impl EnvConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.track.validate()?;
        self.camera.validate().map_err(|e| e.within("camera"))?;
        ConfigError::check_above("line.width_m", self.line.width_m, 0.0, 1.0)?;
        if self.line.line_level == self.line.ground_level {
            return Err(ConfigError::new("line.line_level", "must differ from line.ground_level"));
        }
        ConfigError::check_above("dt", self.dt, 0.0, 1.0)?;
        ConfigError::check_range("v0", self.v0, -5.0, 5.0)?;
        if let Some(w) = &self.wheel_limits {
            ConfigError::check_above("wheel_limits.axle_m", w.axle_m, 0.0, 10.0)?;
            ConfigError::check_above("wheel_limits.max_wheel_speed", w.max_wheel_speed, 0.0, 100.0)?;
        }
        ConfigError::check_range("reward.progress_weight", self.reward.progress_weight, -1e6, 1e6)?;
        ConfigError::check_range("reward.lateral_weight", self.reward.lateral_weight, -1e6, 1e6)?;
        ConfigError::check_above("termination.lost_timeout_s", self.termination.lost_timeout_s, 0.0, 1e6)?;
        ConfigError::check_above("termination.max_lateral_m", self.termination.max_lateral_m, 0.0, 1e3)?;
        ConfigError::check_range("start.lateral_offset_m", self.start.lateral_offset_m, -1.0, 1.0)?;
        ConfigError::check_range("start.heading_offset_rad", self.start.heading_offset_rad, -3.2, 3.2)?;
        ConfigError::check_range("start.lateral_std_m", self.start.lateral_std_m, 0.0, 1.0)?;
        ConfigError::check_range("start.heading_std_rad", self.start.heading_std_rad, 0.0, 3.2)?;
        ConfigError::check_range("sensor.noise_std", self.sensor.noise_std, 0.0, 100.0)?;
        ConfigError::check_range("sensor.gain_jitter", self.sensor.gain_jitter, 0.0, 0.9)?;
        ConfigError::check_range("sensor.offset_jitter", self.sensor.offset_jitter, 0.0, 255.0)?;
        ConfigError::check_range("sensor.ramp_jitter", self.sensor.ramp_jitter, 0.0, 255.0)?;
        self.camera.horizon_row(self.reference_horizon_m).map_err(|e| ConfigError::new("reference_horizon_m", e.message))?;
        Ok(())
    }

    /// Parse a JSON document (unknown keys are errors that name the key).
    pub fn from_json(text: &str) -> Result<Self, ConfigError> {
        let cfg: EnvConfig = serde_json::from_str(text).map_err(|e| ConfigError::new("config", e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_config_is_valid_and_round_trips_through_json() {
        let section6 = EnvConfig::from_json(r#"{"reference_law": "section6"}"#).unwrap();
        assert_eq!(section6.reference_law, ReferenceLaw::Section6);
        assert!(serde_json::to_string(&section6).unwrap().contains(r#""reference_law":"section6""#));
        let cfg = EnvConfig::default();
        cfg.validate().unwrap();
        let text = serde_json::to_string(&cfg).unwrap();
        assert_eq!(EnvConfig::from_json(&text).unwrap(), cfg);
    }

    #[test]
    fn bad_values_name_their_field() {
        let cfg = EnvConfig { dt: -0.1, ..Default::default() };
        assert_eq!(cfg.validate().unwrap_err().field, "dt");
        let mut cfg = EnvConfig::default();
        cfg.camera.hfov_deg = 200.0;
        assert_eq!(cfg.validate().unwrap_err().field, "camera.hfov_deg");
        let e = EnvConfig::from_json(r#"{"track": "circle:radius=-2"}"#).unwrap_err();
        assert!(e.message.contains("track.radius"), "{e}");
        let e = EnvConfig::from_json(r#"{"reference_law": "pid"}"#).unwrap_err();
        assert!(e.message.contains("reference_law `pid` is not one of `kz`, `section6`"), "{e}");
        let e = EnvConfig::from_json(r#"{"speed": 3}"#).unwrap_err();
        assert!(e.message.contains("unknown field `speed`"), "{e}");
    }
}
