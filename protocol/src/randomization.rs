//! The randomized world: what may change from episode to episode (or frame to frame),
//! each item off by default, each drawn from the environment's own seeded RNG.
//!
//! Every item is an `Option`: `None` takes the preset's value (`preset = "none"`: off, `"full"`:
//! the moderate value in the item's `full` column below), an explicit value wins over the preset
//! (`preset = "full"` with `gap_rate_per_m = 0` is the full world without worn gaps).
//! The sub-structs are the families: `line` (the painted marks), `ground`, `camera`; each
//! resolves to a plain struct of numbers (`Resolved*`), 0 meaning off.

use crate::bounds::limits;
use crate::error::ConfigError;
use crate::randomization_robot::{ResolvedRobot, RobotRandomization};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// `randomization = "none"` (every item off unless set) or `"full"` (every item at its moderate value).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum RandomizationPreset {
    /// Every item off unless set explicitly: the clean world of the paper.
    #[default]
    None,
    /// Every item at its documented moderate value unless set explicitly.
    Full,
}

impl RandomizationPreset {
    pub const ALL: [RandomizationPreset; 2] =
        [RandomizationPreset::None, RandomizationPreset::Full];

    pub fn name(self) -> &'static str {
        match self {
            RandomizationPreset::None => "none",
            RandomizationPreset::Full => "full",
        }
    }
}

impl std::str::FromStr for RandomizationPreset {
    type Err = String;

    fn from_str(name: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| format!("randomization preset `{name}` is not one of `none`, `full`"))
    }
}

/// One family of items: the config struct (every field an `Option<f64>` with its range from
/// `bounds::limits`), its resolved form, the `full` preset's values and the range checks.
macro_rules! family {
    ($(#[$meta:meta])* $name:ident => $resolved:ident, $path:literal {
        $( $(#[doc = $doc:literal])* $field:ident : $bound:expr, full = $full:expr; )*
    }) => {
        $(#[$meta])*
        #[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
        #[serde(default, deny_unknown_fields)]
        pub struct $name {
            $( $(#[doc = $doc])* #[schemars(transform = $bound.in_schema())] pub $field: Option<f64>, )*
        }

        /// The resolved items of the family (0: off).
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        pub struct $resolved {
            $( pub $field: f64, )*
        }

        impl $name {
            /// The values of the `"full"` preset.
            pub const FULL: $resolved = $resolved { $( $field: $full, )* };

            /// Each explicit value over the preset's.
            pub fn resolve(&self, preset: RandomizationPreset) -> $resolved {
                let base = match preset {
                    RandomizationPreset::None => $resolved::default(),
                    RandomizationPreset::Full => Self::FULL,
                };
                $resolved { $( $field: self.$field.unwrap_or(base.$field), )* }
            }

            /// The family's items by name, with their `"full"` value.
            pub const ITEMS: &'static [(&'static str, f64)] = &[ $( (stringify!($field), $full), )* ];

            /// Sets the item `name` (one of [`Self::ITEMS`]); false if there is no such item.
            pub fn set(&mut self, name: &str, value: f64) -> bool {
                match name {
                    $( stringify!($field) => { self.$field = Some(value); true } )*
                    _ => false,
                }
            }

            fn check_ranges(&self) -> Result<(), ConfigError> {
                $( if let Some(value) = self.$field {
                    $bound.check(concat!("randomization.", $path, ".", stringify!($field)), value)?;
                } )*
                Ok(())
            }
        }

        impl $resolved {
            /// Whether any item of the family is on.
            pub fn any(&self) -> bool {
                false $( || self.$field != 0.0 )*
            }
        }
    };
}

family! {
    /// The painted marks: the line's look, worn gaps, crossing lines, distractors and white patches.
    /// Drawn once per episode; counts are per metre of track (a Poisson process along it).
    LineItems => ResolvedLine, "line" {
        /// Line width drawn uniformly in [w·(1 − j), w·(1 + j)] (relative; full: 0.3).
        width_jitter: limits::RELATIVE_JITTER, full = 0.3;
        /// Line and ground shifted together by a level drawn uniformly in [−j, j] (grey levels; full: 20).
        brightness_jitter: limits::GREY_JITTER, full = 20.0;
        /// Line − ground difference scaled by a factor drawn uniformly in [1 − j, 1 + j] (relative; full: 0.3).
        contrast_jitter: limits::RELATIVE_JITTER, full = 0.3;
        /// Worn gaps in the line per metre of track (full: 0.5).
        gap_rate_per_m: limits::RATE_PER_M, full = 0.5;
        /// Longest worn gap (m); each gap is drawn uniformly in [0.3, 1]× this (full: 0.08).
        gap_length_m: limits::GAP_LENGTH_M, full = 0.08;
        /// Lines crossing the track per metre (two in three are junction stubs that end on the line; full: 0.3).
        crossing_rate_per_m: limits::RATE_PER_M, full = 0.3;
        /// Parallel distractor lines per metre of track, 0.3–1.5 m long, 5–15 cm beside the line (full: 0.2).
        distractor_rate_per_m: limits::RATE_PER_M, full = 0.2;
        /// White patches per metre of track: paper sheets, tape strips and glare spots (full: 0.5).
        patch_rate_per_m: limits::RATE_PER_M, full = 0.5;
    }
}

family! {
    /// The ground: a texture fixed on the floor (seeded noise, tiles, a slow gradient) and shadows
    /// cast across the line. Drawn once per episode.
    GroundItems => ResolvedGround, "ground" {
        /// Amplitude of the ground texture (grey levels; full: 25).
        texture_contrast: limits::GREY_JITTER, full = 25.0;
        /// Shadow bands across the track per metre (full: 0.3).
        shadow_rate_per_m: limits::RATE_PER_M, full = 0.3;
        /// Largest darkening of a shadow (fraction of the light; each drawn in [0.3, 1]× this; full: 0.5).
        shadow_depth: limits::FRACTION, full = 0.5;
    }
}

family! {
    /// The camera: its pose and field of view drawn once per episode around `camera` (through the
    /// one camera model), the lens (radial distortion), motion blur over the exposure, the
    /// exposure and the gain (which amplifies the read noise).
    CameraItems => ResolvedCamera, "camera" {
        /// Mount height drawn uniformly in [h − j, h + j] (m; full: 0.01).
        height_jitter_m: limits::HEIGHT_JITTER_M, full = 0.01;
        /// Tilt drawn uniformly in [t − j, t + j] (degrees; full: 3).
        tilt_jitter_deg: limits::ANGLE_JITTER_DEG, full = 3.0;
        /// A fixed pan offset of the mount drawn uniformly in [−j, j] (degrees; full: 3).
        pan_offset_jitter_deg: limits::ANGLE_JITTER_DEG, full = 3.0;
        /// Horizontal field of view drawn uniformly in [f − j, f + j] (degrees; full: 3).
        hfov_jitter_deg: limits::ANGLE_JITTER_DEG, full = 3.0;
        /// Radial distortion k1 drawn uniformly in camera.k1 ± j (full: 0.1).
        k1_jitter: limits::K1_JITTER, full = 0.1;
        /// Radial distortion k2 drawn uniformly in camera.k2 ± j (full: 0.02).
        k2_jitter: limits::K2_JITTER, full = 0.02;
        /// Exposure time (ms): the frame integrates the motion (V, ω) over it (motion blur; full: 8).
        exposure_ms: limits::EXPOSURE_MS, full = 8.0;
        /// Exposure off by a number of stops drawn uniformly in [−j, j]: brightness × 2^stops,
        /// saturating at 255 (full: 0.5).
        exposure_jitter_stops: limits::EXPOSURE_STOPS, full = 0.5;
        /// Camera gain drawn uniformly in [0, j] dB: the auto-exposure keeps the brightness, so the
        /// gain shows as read noise, 1 grey level (standard deviation) at 0 dB scaled by it (full: 12).
        gain_jitter_db: limits::GAIN_DB, full = 12.0;
    }
}

/// Everything that may change from episode to episode; the `robot` family (wheel slip,
/// actuator noise, frame latency) sits beside these.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct RandomizationConfig {
    /// `"none"` (the default: every item off unless set) or `"full"` (every item at its moderate
    /// value unless set); an explicit item always wins over the preset.
    pub preset: RandomizationPreset,
    /// The painted marks.
    pub line: LineItems,
    /// The ground.
    pub ground: GroundItems,
    /// The camera and its optics.
    pub camera: CameraItems,
    /// Wheel slip, actuator noise and action latency (`crate::randomization_robot`).
    pub robot: RobotRandomization,
}

/// The resolved world items (0: off).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ResolvedWorld {
    pub line: ResolvedLine,
    pub ground: ResolvedGround,
    pub camera: ResolvedCamera,
}

impl ResolvedWorld {
    /// Whether the rendered world differs from the clean one at all.
    pub fn any(&self) -> bool {
        self.line.any() || self.ground.any() || self.camera.any()
    }
}

/// Items that do nothing without a partner (a gap's rate without its length): set together.
const PARTNERS: &[(&str, &str)] = &[
    ("gap_rate_per_m", "gap_length_m"),
    ("gap_length_m", "gap_rate_per_m"),
    ("shadow_rate_per_m", "shadow_depth"),
    ("shadow_depth", "shadow_rate_per_m"),
];

impl RandomizationConfig {
    /// Each item alone at its `"full"` value (with its partner, if it needs one), named
    /// `family.item`: what the tests and the benchmark of each item's cost run.
    pub fn each_item_alone() -> Vec<(String, RandomizationConfig)> {
        let mut out = vec![];
        let families: [(&str, &[(&str, f64)]); 3] = [
            ("line", LineItems::ITEMS),
            ("ground", GroundItems::ITEMS),
            ("camera", CameraItems::ITEMS),
        ];
        for (family, items) in families {
            for &(name, full) in items {
                let mut cfg = RandomizationConfig::default();
                let mut set = |item: &str, value: f64| match family {
                    "line" => cfg.line.set(item, value),
                    "ground" => cfg.ground.set(item, value),
                    _ => cfg.camera.set(item, value),
                };
                set(name, full);
                if let Some(&(_, partner)) = PARTNERS.iter().find(|(a, _)| *a == name) {
                    let value = items
                        .iter()
                        .find(|(n, _)| *n == partner)
                        .map_or(0.0, |&(_, v)| v);
                    set(partner, value);
                }
                out.push((format!("{family}.{name}"), cfg));
            }
        }
        out
    }

    /// The preset `name` with no explicit item.
    pub fn preset(preset: RandomizationPreset) -> RandomizationConfig {
        RandomizationConfig {
            preset,
            ..Default::default()
        }
    }

    /// The values in force: explicit items over the preset.
    pub fn world(&self) -> ResolvedWorld {
        ResolvedWorld {
            line: self.line.resolve(self.preset),
            ground: self.ground.resolve(self.preset),
            camera: self.camera.resolve(self.preset),
        }
    }

    /// The robot items in force: explicit items over the preset.
    pub fn robot(&self) -> ResolvedRobot {
        self.robot.resolve(self.preset == RandomizationPreset::Full)
    }

    /// Each item's range (the error names `randomization.<family>.<item>` and the range).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.line.check_ranges()?;
        self.ground.check_ranges()?;
        self.camera.check_ranges()?;
        self.robot.validate(
            "randomization.robot",
            self.preset == RandomizationPreset::Full,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn explicit_items_win_over_the_preset_and_none_is_all_off() {
        assert!(!RandomizationConfig::default().world().any());
        let full = RandomizationConfig::preset(RandomizationPreset::Full).world();
        assert_eq!(full.line, LineItems::FULL);
        assert!(full.line.gap_rate_per_m > 0.0 && full.ground.any() && full.camera.any());
        let mut cfg = RandomizationConfig::preset(RandomizationPreset::Full);
        cfg.line.gap_rate_per_m = Some(0.0);
        cfg.camera.k1_jitter = Some(0.3);
        let world = cfg.world();
        assert_eq!(
            world.line.gap_rate_per_m, 0.0,
            "an explicit 0 turns the item off under the full preset"
        );
        assert_eq!(world.camera.k1_jitter, 0.3);
        assert_eq!(
            world.line.crossing_rate_per_m,
            LineItems::FULL.crossing_rate_per_m
        );
        let mut none = RandomizationConfig::default();
        none.ground.texture_contrast = Some(10.0);
        assert_eq!(none.world().ground.texture_contrast, 10.0);
        assert!(!none.world().line.any());
    }

    #[test]
    fn each_item_alone_turns_on_just_that_item_and_covers_every_item() {
        let alone = RandomizationConfig::each_item_alone();
        assert_eq!(
            alone.len(),
            LineItems::ITEMS.len() + GroundItems::ITEMS.len() + CameraItems::ITEMS.len()
        );
        let (name, gaps) = &alone[3];
        assert_eq!(name, "line.gap_rate_per_m");
        assert_eq!(
            gaps.world().line,
            ResolvedLine {
                gap_rate_per_m: 0.5,
                gap_length_m: 0.08,
                ..Default::default()
            }
        );
        assert!(alone.iter().all(|(_, c)| c.world().any()));
    }

    #[test]
    fn a_value_out_of_range_names_the_item_and_the_range() {
        let mut cfg = RandomizationConfig::default();
        cfg.line.width_jitter = Some(1.5);
        let e = cfg.validate().unwrap_err();
        assert_eq!(e.field, "randomization.line.width_jitter");
        assert!(e.message.contains("[0, 0.9]"), "{e}");
        let mut cfg = RandomizationConfig::default();
        cfg.camera.exposure_ms = Some(f64::NAN);
        assert_eq!(
            cfg.validate().unwrap_err().field,
            "randomization.camera.exposure_ms"
        );
        assert_eq!(
            "full".parse::<RandomizationPreset>(),
            Ok(RandomizationPreset::Full)
        );
        assert!("most"
            .parse::<RandomizationPreset>()
            .unwrap_err()
            .contains("`none`, `full`"));
    }
}
