//! Environment configuration. Every field has a default; `validate` names the field and the
//! allowed range of the first bad value. Serialized as JSON between the Python client and the server.

use crate::bounds::limits;
use crate::camera::CameraModel;
use crate::error::ConfigError;
use crate::randomization::RandomizationConfig;
use crate::track_spec::Tracks;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// The track the robot follows: `straight[:length=L]`, `circle:radius=R[,clockwise=true]`,
    /// `s-curve:radius=R[,arc_deg=A,lead=L]`, `paper`, `random:seed=N[,min_radius=R,min_inflection_gap=G,length=L]`,
    /// `file:PATH` or a path ending in `.json`/`.toml`; `random` without a seed draws a new random
    /// track at every reset from the env's RNG. A list of these: env i runs `track[i % len]`.
    pub track: Tracks,
    /// The camera: resolution, mounting and field of view.
    pub camera: CameraModel,
    /// The painted line and the ground.
    pub line: LineStyle,
    /// Control period (s). The paper's camera is a TV-norm camera: 25 frames per second.
    #[schemars(transform = limits::DT.in_schema())]
    pub dt: f64,
    /// Forward speed used when an action does not set one (m/s).
    #[schemars(transform = limits::V0.in_schema())]
    pub v0: f64,
    /// Wheel-speed limits; `None` (the default) reproduces the paper's ideal unicycle.
    pub wheel_limits: Option<WheelLimits>,
    /// The weights of the per-step reward.
    pub reward: RewardConfig,
    /// When an episode is over for good.
    pub termination: TerminationConfig,
    /// Episode length in steps before `truncated`; 0 means never.
    pub max_steps: u32,
    /// The starting state of each episode.
    pub start: StartConfig,
    /// Sensor noise and lighting changes (all off by default).
    pub sensor: SensorConfig,
    /// Image row (ground distance ahead of P) at which the per-step exact Z is measured and the
    /// reference law looks.
    pub reference_horizon_m: f64,
    /// The paper's law whose ω on every frame the records carry (`reference_omega`).
    pub reference_law: ReferenceLaw,
    /// Where the reference law takes Z (and the curvature) from: `image`, the rendered frame as the
    /// paper's camera would, or `exact`, the true line at its horizon (it sees through every
    /// distractor, gap and lens: a teacher and a ceiling for learned controllers).
    pub reference_perception: Perception,
    /// The lateral-acceleration bound a of the paper's speed modulation (V = √(a/|c|), m/s²) when
    /// `reference_law = "paper"`; `None`: the law's own default (0.15). The race's law row sets it.
    #[schemars(transform = limits::REFERENCE_LATERAL_ACCEL.in_schema())]
    pub reference_lateral_accel: Option<f64>,
    /// The randomized world: a preset (`"none"`, `"full"`) and per-item values that win over it.
    pub randomization: RandomizationConfig,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            track: Tracks::default(),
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
            reference_perception: Perception::default(),
            reference_lateral_accel: None,
            randomization: RandomizationConfig::default(),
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
    pub const ALL: [ReferenceLaw; 3] = [
        ReferenceLaw::Kz,
        ReferenceLaw::Section6,
        ReferenceLaw::Paper,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ReferenceLaw::Kz => "kz",
            ReferenceLaw::Section6 => "section6",
            ReferenceLaw::Paper => "paper",
        }
    }
}

/// By hand: the derive would follow serde's `try_from = "String"` and lose the allowed values.
impl JsonSchema for ReferenceLaw {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "ReferenceLaw".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        let names: Vec<&str> = Self::ALL.iter().map(|law| law.name()).collect();
        schemars::json_schema!({ "type": "string", "enum": names })
    }
}

impl TryFrom<String> for ReferenceLaw {
    type Error = String;

    /// The spelling of the JSON config; the error names the field and the allowed values.
    fn try_from(name: String) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|law| law.name() == name)
            .ok_or_else(|| {
                let allowed: Vec<String> = Self::ALL
                    .iter()
                    .map(|l| format!("`{}`", l.name()))
                    .collect();
                format!(
                    "reference_law `{name}` is not one of {}",
                    allowed.join(", ")
                )
            })
    }
}

/// Where a law takes Z from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", try_from = "String")]
pub enum Perception {
    /// Threshold the horizon row of the camera frame (the paper's method).
    #[default]
    Image,
    /// Take Z from the true geometry, to tell control error from image-processing error.
    Exact,
}

impl Perception {
    pub const ALL: [Perception; 2] = [Perception::Image, Perception::Exact];

    pub fn name(self) -> &'static str {
        match self {
            Perception::Image => "image",
            Perception::Exact => "exact",
        }
    }
}

/// By hand, as [`ReferenceLaw`]'s: the allowed values stay in the schema.
impl JsonSchema for Perception {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Perception".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        let names: Vec<&str> = Self::ALL.iter().map(|p| p.name()).collect();
        schemars::json_schema!({ "type": "string", "enum": names })
    }
}

impl TryFrom<String> for Perception {
    type Error = String;

    fn try_from(name: String) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| format!("reference_perception `{name}` is not one of `image`, `exact`"))
    }
}

/// The painted line and the ground it lies on (8-bit grey levels).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct LineStyle {
    /// Width of the painted line (m).
    #[schemars(transform = limits::LINE_WIDTH_M.in_schema())]
    pub width_m: f64,
    /// Grey level of the line (0-255).
    pub line_level: u8,
    /// Grey level of the ground (0-255); must differ from the line's.
    pub ground_level: u8,
}

impl Default for LineStyle {
    fn default() -> Self {
        Self {
            width_m: 0.02,
            line_level: 230,
            ground_level: 40,
        }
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct WheelLimits {
    /// Distance between the wheels (m).
    #[schemars(transform = limits::WHEEL_AXLE_M.in_schema())]
    pub axle_m: f64,
    /// Largest speed of either wheel (m/s); commands beyond it are scaled down.
    #[schemars(transform = limits::WHEEL_MAX_SPEED.in_schema())]
    pub max_wheel_speed: f64,
}

impl Default for WheelLimits {
    fn default() -> Self {
        Self {
            axle_m: 0.074,
            max_wheel_speed: 0.5,
        }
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// Which reward formula: `"v1"` (the line is the maximum; `LineFollow-v1`) or `"v0"` (the
    /// original, which pays for cutting corners; `LineFollow-v0`).
    pub version: RewardVersion,
    /// Weight of the progress term (earned per step when following the line at v0).
    #[schemars(transform = limits::REWARD_WEIGHT.in_schema())]
    pub progress_weight: f64,
    /// Weight of the squared, normalised lateral error.
    #[schemars(transform = limits::REWARD_WEIGHT.in_schema())]
    pub lateral_weight: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            version: RewardVersion::V1,
            progress_weight: 1.0,
            lateral_weight: 1.0,
        }
    }
}

/// Which reward formula (see [`RewardConfig`]); spelled `"v0"` / `"v1"` in the config.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum RewardVersion {
    /// Progress on the centre line, squared lateral penalty (pays for cutting corners).
    V0,
    /// The robot's own progress along the line, squared lateral penalty: the line is the maximum.
    #[default]
    V1,
}

/// When an episode is over for good (`terminated`, never folded into `truncated`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct TerminationConfig {
    /// The line out of view for this long (s) ends the episode.
    #[schemars(transform = limits::LOST_TIMEOUT_S.in_schema())]
    pub lost_timeout_s: f64,
    /// P farther than this from the line (m) ends the episode.
    #[schemars(transform = limits::MAX_LATERAL_M.in_schema())]
    pub max_lateral_m: f64,
}

impl Default for TerminationConfig {
    fn default() -> Self {
        Self {
            lost_timeout_s: 1.0,
            max_lateral_m: 0.25,
        }
    }
}

/// The starting state: the track start, optionally perturbed (drawn from the env's seeded RNG).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct StartConfig {
    /// Lateral offset of P from the line (m, left positive), before the random part.
    #[schemars(transform = limits::START_LATERAL_OFFSET_M.in_schema())]
    pub lateral_offset_m: f64,
    /// Heading error (rad, anticlockwise positive), before the random part.
    #[schemars(transform = limits::START_HEADING_OFFSET_RAD.in_schema())]
    pub heading_offset_rad: f64,
    /// Standard deviation of the lateral offset of P from the line (m).
    #[schemars(transform = limits::START_LATERAL_STD_M.in_schema())]
    pub lateral_std_m: f64,
    /// Standard deviation of the heading error (rad).
    #[schemars(transform = limits::START_HEADING_STD_RAD.in_schema())]
    pub heading_std_rad: f64,
    /// Start at a uniformly drawn arc length instead of s = 0 (closed tracks only make sense).
    pub random_progress: bool,
}

impl Default for StartConfig {
    fn default() -> Self {
        Self {
            lateral_offset_m: 0.0,
            heading_offset_rad: 0.0,
            lateral_std_m: 0.0,
            heading_std_rad: 0.0,
            random_progress: false,
        }
    }
}

/// Imperfections of the camera and of the scene, drawn from the environment's seeded RNG, so
/// they are as reproducible as everything else. The frame becomes
/// `gain·p + offset + ramp·(u/width − ½) + noise`, clamped to 0..=255, where gain, offset and
/// ramp are drawn once per episode and the noise is drawn for every frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct SensorConfig {
    /// Standard deviation of the per-pixel noise (grey levels).
    #[schemars(transform = limits::NOISE_STD.in_schema())]
    pub noise_std: f64,
    /// Lighting gain drawn uniformly in [1 − gain_jitter, 1 + gain_jitter].
    #[schemars(transform = limits::GAIN_JITTER.in_schema())]
    pub gain_jitter: f64,
    /// Lighting offset drawn uniformly in [−offset_jitter, offset_jitter] (grey levels).
    #[schemars(transform = limits::GREY_JITTER.in_schema())]
    pub offset_jitter: f64,
    /// A shadow across the image: a left-to-right ramp of amplitude drawn uniformly in
    /// [−ramp_jitter, ramp_jitter] (grey levels).
    #[schemars(transform = limits::GREY_JITTER.in_schema())]
    pub ramp_jitter: f64,
}

impl SensorConfig {
    pub fn is_ideal(&self) -> bool {
        self.noise_std == 0.0
            && self.gain_jitter == 0.0
            && self.offset_jitter == 0.0
            && self.ramp_jitter == 0.0
    }
}

impl EnvConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.track.validate()?;
        self.camera.validate().map_err(|e| e.within("camera"))?;
        limits::LINE_WIDTH_M.check("line.width_m", self.line.width_m)?;
        if self.line.line_level == self.line.ground_level {
            return Err(ConfigError::new(
                "line.line_level",
                "must differ from line.ground_level",
            ));
        }
        limits::DT.check("dt", self.dt)?;
        limits::V0.check("v0", self.v0)?;
        if let Some(w) = &self.wheel_limits {
            limits::WHEEL_AXLE_M.check("wheel_limits.axle_m", w.axle_m)?;
            limits::WHEEL_MAX_SPEED.check("wheel_limits.max_wheel_speed", w.max_wheel_speed)?;
        }
        limits::REWARD_WEIGHT.check("reward.progress_weight", self.reward.progress_weight)?;
        limits::REWARD_WEIGHT.check("reward.lateral_weight", self.reward.lateral_weight)?;
        limits::LOST_TIMEOUT_S.check(
            "termination.lost_timeout_s",
            self.termination.lost_timeout_s,
        )?;
        limits::MAX_LATERAL_M.check("termination.max_lateral_m", self.termination.max_lateral_m)?;
        limits::START_LATERAL_OFFSET_M
            .check("start.lateral_offset_m", self.start.lateral_offset_m)?;
        limits::START_HEADING_OFFSET_RAD
            .check("start.heading_offset_rad", self.start.heading_offset_rad)?;
        limits::START_LATERAL_STD_M.check("start.lateral_std_m", self.start.lateral_std_m)?;
        limits::START_HEADING_STD_RAD.check("start.heading_std_rad", self.start.heading_std_rad)?;
        limits::NOISE_STD.check("sensor.noise_std", self.sensor.noise_std)?;
        limits::GAIN_JITTER.check("sensor.gain_jitter", self.sensor.gain_jitter)?;
        limits::GREY_JITTER.check("sensor.offset_jitter", self.sensor.offset_jitter)?;
        limits::GREY_JITTER.check("sensor.ramp_jitter", self.sensor.ramp_jitter)?;
        self.randomization
            .robot
            .validate("randomization.robot", false)?;
        self.camera
            .horizon_row(self.reference_horizon_m)
            .map_err(|e| ConfigError::new("reference_horizon_m", e.message))?;
        if let Some(a) = self.reference_lateral_accel {
            limits::REFERENCE_LATERAL_ACCEL.check("reference_lateral_accel", a)?;
            if self.reference_law != ReferenceLaw::Paper {
                // named as the law: the bound itself is in range, the law does not take one
                return Err(ConfigError::new(
                    "reference_law",
                    format!(
                        "is \"{}\", but reference_lateral_accel is set: it is the speed modulation of reference_law = \"paper\" only",
                        self.reference_law.name()
                    ),
                ));
            }
        }
        self.randomization.validate()?;
        self.check_camera_jitter()
    }

    /// Every camera the jitter can draw must be a valid camera: the extremes of each range are checked.
    fn check_camera_jitter(&self) -> Result<(), ConfigError> {
        let j = self.randomization.world().camera;
        let cam = &self.camera;
        let field = |item: &str| format!("randomization.camera.{item}");
        let refuse = |item: &str, what: String| Err(ConfigError::new(field(item), what));
        if cam.mount_height_m - j.height_jitter_m <= 0.0 {
            return refuse(
                "height_jitter_m",
                format!(
                    "{} would put the camera at or below the ground (camera.mount_height_m = {})",
                    j.height_jitter_m, cam.mount_height_m
                ),
            );
        }
        if cam.tilt_deg - j.tilt_jitter_deg <= 0.0 || cam.tilt_deg + j.tilt_jitter_deg > 90.0 {
            return refuse(
                "tilt_jitter_deg",
                format!(
                    "{} takes the tilt out of (0, 90] degrees (camera.tilt_deg = {})",
                    j.tilt_jitter_deg, cam.tilt_deg
                ),
            );
        }
        if cam.hfov_deg - j.hfov_jitter_deg < 1.0 || cam.hfov_deg + j.hfov_jitter_deg > 170.0 {
            return refuse(
                "hfov_jitter_deg",
                format!(
                    "{} takes the field of view out of [1, 170] degrees (camera.hfov_deg = {})",
                    j.hfov_jitter_deg, cam.hfov_deg
                ),
            );
        }
        if j.k1_jitter > 0.0 || j.k2_jitter > 0.0 {
            for k1 in [cam.k1 - j.k1_jitter, cam.k1 + j.k1_jitter] {
                for k2 in [cam.k2 - j.k2_jitter, cam.k2 + j.k2_jitter] {
                    let lens = CameraModel {
                        k1,
                        k2,
                        hfov_deg: cam.hfov_deg + j.hfov_jitter_deg,
                        ..cam.clone()
                    };
                    if !lens.lens_is_monotonic() {
                        let item = if j.k1_jitter > 0.0 {
                            "k1_jitter"
                        } else {
                            "k2_jitter"
                        };
                        return refuse(item, format!("a lens of k1 = {k1}, k2 = {k2} folds the image over at {} degrees of field of view", lens.hfov_deg));
                    }
                }
            }
        }
        Ok(())
    }

    /// The JSON schema of the configuration: every field's type, default, range and doc.
    /// `sim-server schema` prints it, the handshake carries it, the Python package ships it.
    pub fn json_schema() -> serde_json::Value {
        let generator = schemars::generate::SchemaSettings::draft2020_12()
            .with(|s| s.inline_subschemas = true)
            .into_generator();
        generator.into_root_schema_for::<EnvConfig>().to_value()
    }

    /// Parse a JSON document (unknown keys are errors that name the key).
    pub fn from_json(text: &str) -> Result<Self, ConfigError> {
        let mut de = serde_json::Deserializer::from_str(text);
        let cfg: EnvConfig =
            serde_path_to_error::deserialize(&mut de).map_err(ConfigError::from_json_parse)?;
        de.end()
            .map_err(|e| ConfigError::new("config", e.to_string()))?;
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
        assert!(serde_json::to_string(&section6)
            .unwrap()
            .contains(r#""reference_law":"section6""#));
        let cfg = EnvConfig::default();
        cfg.validate().unwrap();
        let text = serde_json::to_string(&cfg).unwrap();
        assert_eq!(EnvConfig::from_json(&text).unwrap(), cfg);
    }

    #[test]
    fn degenerate_dt_and_max_lateral_that_made_the_reward_non_finite_are_refused() {
        let cfg = EnvConfig {
            dt: 5e-324,
            ..Default::default()
        };
        assert_eq!(cfg.validate().unwrap_err().field, "dt");
        let mut cfg = EnvConfig::default();
        cfg.termination.max_lateral_m = 1e-200;
        assert_eq!(
            cfg.validate().unwrap_err().field,
            "termination.max_lateral_m"
        );
    }

    #[test]
    fn bad_values_name_their_field() {
        let cfg = EnvConfig {
            dt: -0.1,
            ..Default::default()
        };
        assert_eq!(cfg.validate().unwrap_err().field, "dt");
        let mut cfg = EnvConfig::default();
        cfg.camera.hfov_deg = 200.0;
        assert_eq!(cfg.validate().unwrap_err().field, "camera.hfov_deg");
        let e = EnvConfig::from_json(r#"{"track": "circle:radius=-2"}"#).unwrap_err();
        assert_eq!(e.field, "track.radius", "{e}");
        assert!(
            e.message.starts_with("-2 is outside the allowed range"),
            "{e}"
        );
        let e = EnvConfig::from_json(r#"{"reference_law": "pid"}"#).unwrap_err();
        assert!(
            e.message
                .contains("reference_law `pid` is not one of `kz`, `section6`"),
            "{e}"
        );
        let e = EnvConfig::from_json(r#"{"speed": 3}"#).unwrap_err();
        assert!(e.message.contains("unknown field `speed`"), "{e}");
    }

    #[test]
    fn reference_lateral_accel_is_the_paper_laws_and_in_its_range() {
        let ok =
            EnvConfig::from_json(r#"{"reference_law": "paper", "reference_lateral_accel": 16.0}"#)
                .unwrap();
        assert_eq!(ok.reference_lateral_accel, Some(16.0));
        assert!(EnvConfig::default().reference_lateral_accel.is_none());
        let other = EnvConfig {
            reference_lateral_accel: Some(16.0),
            ..Default::default()
        };
        let e = other.validate().unwrap_err();
        assert_eq!(e.field, "reference_law");
        assert!(
            e.message.contains("reference_lateral_accel") && e.message.contains("\"paper\""),
            "{}",
            e.message
        );
        for bad in [0.0, -1.0, 101.0, f64::NAN] {
            let cfg = EnvConfig {
                reference_law: ReferenceLaw::Paper,
                reference_lateral_accel: Some(bad),
                ..Default::default()
            };
            let e = cfg.validate().unwrap_err();
            assert_eq!(e.field, "reference_lateral_accel", "{bad}");
            assert!(e.message.contains("100"), "{}", e.message);
        }
    }

    #[test]
    fn track_errors_quote_the_users_spec_not_a_position_in_the_json() {
        // The JSON a client generates from `track="circle:radius=-1"`: its position means nothing
        // to the user, the spec does.
        let doc = r#"{"dt": 0.04, "v0": 0.2, "max_steps": 0, "track": "circle:radius=-1"}"#;
        let e = EnvConfig::from_json(doc).unwrap_err();
        assert_eq!(e.field, "track.radius");
        assert_eq!(
            e.message,
            "-1 is outside the allowed range (0, 10000] (in the track `circle:radius=-1`)"
        );
        let e = EnvConfig::from_json(r#"{"track": ["paper", "s-curve:arc_deg=400"]}"#).unwrap_err();
        assert_eq!(e.field, "track[1].arc_deg", "{e}");
        assert!(
            e.message.ends_with("(in the track `s-curve:arc_deg=400`)"),
            "{e}"
        );
        // A document that does not parse keeps its position: there it is what the user needs.
        let e = EnvConfig::from_json(r#"{"dt": }"#).unwrap_err();
        assert!(e.message.contains("line 1 column"), "{e}");
    }

    /// Every numeric leaf of the schema with a range: the bound itself passes that field's check
    /// (another field may still object: a camera 8 pixels high sees no 0.25 m horizon), an
    /// exclusive minimum or a value just outside is refused naming that very field.
    #[test]
    fn schema_ranges_are_the_ranges_validate_enforces() {
        let schema = EnvConfig::json_schema();
        let mut checked = 0;
        let mut leaves = vec![];
        let mut objects = vec![(vec![], schema.clone())];
        while let Some((path, object)) = objects.pop() {
            for (key, field) in object["properties"].as_object().unwrap() {
                let here = [path.clone(), vec![key.clone()]].concat();
                match field.get("properties") {
                    Some(_) => objects.push((here, field.clone())),
                    None => leaves.push((here, field.clone())),
                }
            }
        }
        for (path, field) in leaves {
            let dotted = path.join(".");
            let integer = field["type"] == "integer"
                || field["type"]
                    .as_array()
                    .is_some_and(|t| t.iter().any(|t| t == "integer"));
            let try_value = |v: f64| {
                let mut doc = serde_json::to_value(EnvConfig::default()).unwrap();
                let mut node = &mut doc;
                for part in &path[..path.len() - 1] {
                    if node[part].is_null() {
                        node[part] = serde_json::json!({});
                    }
                    node = &mut node[part];
                }
                node[path.last().unwrap().as_str()] =
                    if integer { (v as i64).into() } else { v.into() };
                EnvConfig::from_json(&doc.to_string())
            };
            let is_ours = |r: Result<EnvConfig, ConfigError>| r.is_err_and(|e| e.field == dotted);
            let max = field.get("maximum").and_then(|m| m.as_f64());
            if let Some(max) = max {
                let above = if integer {
                    max + 1.0
                } else {
                    max + max.abs().max(1.0) * 1e-9
                };
                assert!(
                    !is_ours(try_value(max)),
                    "{dotted} = its maximum {max} is refused"
                );
                assert!(
                    is_ours(try_value(above)),
                    "{dotted} = {above} above the maximum is not refused by name"
                );
                checked += 1;
            }
            if let Some(min) = field
                .get("minimum")
                .and_then(|m| m.as_f64())
                .filter(|_| max.is_some())
            {
                let below = if integer {
                    min - 1.0
                } else {
                    min - min.abs().max(1.0) * 1e-9
                };
                assert!(
                    !is_ours(try_value(min)),
                    "{dotted} = its minimum {min} is refused"
                );
                if below >= 0.0 || !integer {
                    assert!(
                        is_ours(try_value(below)),
                        "{dotted} = {below} below the minimum is not refused by name"
                    );
                }
            }
            if let Some(min) = field.get("exclusiveMinimum").and_then(|m| m.as_f64()) {
                assert!(
                    is_ours(try_value(min)),
                    "{dotted} = its exclusive minimum {min} is not refused by name"
                );
            }
        }
        assert!(checked >= 40, "only {checked} ranged fields in the schema");
    }
}
