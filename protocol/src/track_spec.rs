//! How a track is named. The geometry itself is built by the simulator (`sim-server::track`).
//!
//! String form (command line, Python keywords, config files):
//! `straight`, `straight:length=20`, `circle:radius=0.8`, `circle:radius=0.8,clockwise=true`,
//! `s-curve:radius=0.8,arc_deg=180`, `paper`, `random:seed=3`, `random:seed=3,min_radius=0.5`,
//! `random` (no seed: a new random track drawn at every reset from the env's RNG),
//! `file:tracks/my.json`, or a bare path ending in `.json` or `.toml`.
//!
//! [`Tracks`] is the configuration's `track`: one spec for every environment, or a list of them,
//! environment i running `track[i % len]`.

use crate::error::ConfigError;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum TrackSpec {
    /// A straight line from the origin along +x.
    Straight { length: f64 },
    /// A circle of radius `radius` centred on the origin, run anticlockwise unless `clockwise`.
    Circle { radius: f64, clockwise: bool },
    /// Fig. 5: a straight lead-in, an arc turning left, then an arc of the same radius turning
    /// right, joined at an inflection point, then a straight lead-out.
    SCurve {
        radius: f64,
        arc_deg: f64,
        lead: f64,
    },
    /// A closed test path in the spirit of Fig. 7 (smallest radius 0.4 m, inflections, straights).
    #[default]
    Paper,
    /// Seeded procedural closed track with a curvature bound and a minimum inflection spacing;
    /// without a seed, a new one is drawn at every reset from the env's RNG.
    Random {
        seed: Option<u64>,
        min_radius: f64,
        min_inflection_gap: f64,
        length: f64,
    },
    /// A user file (JSON or TOML): straight/arc segments or a polyline that is smoothed.
    File { path: String },
}

/// Largest seed of a random track (`random:seed=N`); the seeds drawn per episode lie in
/// `[0, MAX_TRACK_SEED]` too, so `random:seed=<drawn seed>,...` rebuilds a drawn track.
pub const MAX_TRACK_SEED: u64 = u32::MAX as u64;

impl TrackSpec {
    /// A random track without a seed: each episode draws its own.
    pub fn is_per_episode(&self) -> bool {
        matches!(self, TrackSpec::Random { seed: None, .. })
    }

    pub const KINDS: &'static str =
        "straight, circle, s-curve, paper, random, file:<path> (or a path ending in .json/.toml)";

    /// Range checks on the parameters (the geometry checks happen when the track is built).
    pub fn validate(&self) -> Result<(), ConfigError> {
        match *self {
            TrackSpec::Straight { length } => {
                ConfigError::check_above("track.length", length, 0.0, 1e5)
            }
            TrackSpec::Circle { radius, .. } => {
                ConfigError::check_above("track.radius", radius, 0.0, 1e4)
            }
            TrackSpec::SCurve {
                radius,
                arc_deg,
                lead,
            } => {
                ConfigError::check_above("track.radius", radius, 0.0, 1e4)?;
                ConfigError::check_above("track.arc_deg", arc_deg, 0.0, 360.0)?;
                ConfigError::check_range("track.lead", lead, 0.0, 1e4)
            }
            TrackSpec::Paper => Ok(()),
            TrackSpec::Random {
                min_radius,
                min_inflection_gap,
                length,
                ..
            } => {
                ConfigError::check_above("track.min_radius", min_radius, 0.0, 100.0)?;
                ConfigError::check_range("track.min_inflection_gap", min_inflection_gap, 0.0, 1e3)?;
                ConfigError::check_range("track.length", length, 2.0, 1e4)
            }
            TrackSpec::File { ref path } => {
                if path.is_empty() {
                    Err(ConfigError::new("track.path", "is empty"))
                } else {
                    Ok(())
                }
            }
        }
    }
}

fn parse_params(kind: &str, params: &str) -> Result<Vec<(String, String)>, ConfigError> {
    params
        .split(',')
        .filter(|p| !p.trim().is_empty())
        .map(|p| {
            let (k, v) = p.split_once('=').ok_or_else(|| {
                ConfigError::new(
                    "track",
                    format!("`{p}` in `{kind}:{params}` is not of the form key=value"),
                )
            })?;
            Ok((k.trim().to_string(), v.trim().to_string()))
        })
        .collect()
}

fn take_f64(
    params: &mut Vec<(String, String)>,
    key: &str,
    default: f64,
) -> Result<f64, ConfigError> {
    match params.iter().position(|(k, _)| k == key) {
        None => Ok(default),
        Some(i) => {
            let (_, v) = params.remove(i);
            v.parse().map_err(|_| {
                ConfigError::new(format!("track.{key}"), format!("`{v}` is not a number"))
            })
        }
    }
}

fn take_bool(params: &mut Vec<(String, String)>, key: &str) -> Result<bool, ConfigError> {
    match params.iter().position(|(k, _)| k == key) {
        None => Ok(false),
        Some(i) => {
            let (_, v) = params.remove(i);
            v.parse().map_err(|_| {
                ConfigError::new(
                    format!("track.{key}"),
                    format!("`{v}` is not true or false"),
                )
            })
        }
    }
}

impl FromStr for TrackSpec {
    type Err = ConfigError;

    /// Errors name the parameter (`track.radius`) and quote the spec it is in, so that they point
    /// into what the user wrote wherever the spec came from (a flag, a keyword, a file).
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        let s = s.trim();
        parse_spec(s).map_err(|e| {
            if e.field.starts_with("track.") {
                ConfigError::new(e.field, format!("{} (in the track `{s}`)", e.message))
            } else {
                e
            }
        })
    }
}

fn parse_spec(s: &str) -> Result<TrackSpec, ConfigError> {
    if let Some(path) = s.strip_prefix("file:") {
        let spec = TrackSpec::File {
            path: path.to_string(),
        };
        spec.validate()?;
        return Ok(spec);
    }
    if s.ends_with(".json") || s.ends_with(".toml") {
        return Ok(TrackSpec::File {
            path: s.to_string(),
        });
    }
    let (kind, rest) = s.split_once(':').unwrap_or((s, ""));
    let mut p = parse_params(kind, rest)?;
    let spec = match kind {
        "straight" => TrackSpec::Straight {
            length: take_f64(&mut p, "length", 50.0)?,
        },
        "circle" => TrackSpec::Circle {
            radius: take_f64(&mut p, "radius", 0.8)?,
            clockwise: take_bool(&mut p, "clockwise")?,
        },
        "s-curve" => TrackSpec::SCurve {
            radius: take_f64(&mut p, "radius", 0.8)?,
            arc_deg: take_f64(&mut p, "arc_deg", 180.0)?,
            lead: take_f64(&mut p, "lead", 0.5)?,
        },
        "paper" => TrackSpec::Paper,
        "random" => {
            let seed = match p.iter().any(|(k, _)| k == "seed") {
                false => None,
                true => {
                    let seed = take_f64(&mut p, "seed", 0.0)?;
                    if seed < 0.0 || seed.fract() != 0.0 || seed > MAX_TRACK_SEED as f64 {
                        return Err(ConfigError::new(
                            "track.seed",
                            format!("{seed} is not an integer in [0, {MAX_TRACK_SEED}]"),
                        ));
                    }
                    Some(seed as u64)
                }
            };
            TrackSpec::Random {
                seed,
                min_radius: take_f64(&mut p, "min_radius", 0.4)?,
                min_inflection_gap: take_f64(&mut p, "min_inflection_gap", 0.75)?,
                length: take_f64(&mut p, "length", 10.0)?,
            }
        }
        other => {
            return Err(ConfigError::new(
                "track",
                format!("unknown track `{other}`; known: {}", TrackSpec::KINDS),
            ))
        }
    };
    if let Some((k, _)) = p.first() {
        return Err(ConfigError::new(
            format!("track.{k}"),
            format!("unknown parameter for `{kind}`"),
        ));
    }
    spec.validate()?;
    Ok(spec)
}

impl fmt::Display for TrackSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrackSpec::Straight { length } => write!(f, "straight:length={length}"),
            TrackSpec::Circle { radius, clockwise } => {
                write!(f, "circle:radius={radius},clockwise={clockwise}")
            }
            TrackSpec::SCurve {
                radius,
                arc_deg,
                lead,
            } => write!(f, "s-curve:radius={radius},arc_deg={arc_deg},lead={lead}"),
            TrackSpec::Paper => write!(f, "paper"),
            TrackSpec::Random {
                seed,
                min_radius,
                min_inflection_gap,
                length,
            } => {
                write!(f, "random:")?;
                if let Some(seed) = seed {
                    write!(f, "seed={seed},")?;
                }
                write!(f, "min_radius={min_radius},min_inflection_gap={min_inflection_gap},length={length}")
            }
            TrackSpec::File { path } => write!(f, "file:{path}"),
        }
    }
}

/// In the schema a track is its string form.
impl schemars::JsonSchema for TrackSpec {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "TrackSpec".into()
    }

    fn inline_schema() -> bool {
        true
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({ "type": "string" })
    }
}

impl TryFrom<String> for TrackSpec {
    type Error = ConfigError;
    fn try_from(s: String) -> Result<Self, ConfigError> {
        s.parse()
    }
}

impl From<TrackSpec> for String {
    fn from(t: TrackSpec) -> String {
        t.to_string()
    }
}

/// Most entries of a track list (as many as a batch has environments).
pub const MAX_TRACKS: usize = 65536;

/// The configuration's `track`: one track for every environment, or a list where environment i
/// runs `track[i % len]`. Written as a string or as a list of strings; a list keeps its form
/// through serialization.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Tracks {
    One(TrackSpec),
    List(Vec<TrackSpec>),
}

impl Default for Tracks {
    fn default() -> Self {
        Tracks::One(TrackSpec::default())
    }
}

impl From<TrackSpec> for Tracks {
    fn from(spec: TrackSpec) -> Self {
        Tracks::One(spec)
    }
}

impl From<Vec<TrackSpec>> for Tracks {
    fn from(specs: Vec<TrackSpec>) -> Self {
        Tracks::List(specs)
    }
}

impl Tracks {
    /// Every entry, in order (one for a single track).
    pub fn specs(&self) -> &[TrackSpec] {
        match self {
            Tracks::One(spec) => std::slice::from_ref(spec),
            Tracks::List(specs) => specs,
        }
    }

    /// The first entry (the one track, or env 0's).
    pub fn first(&self) -> &TrackSpec {
        &self.specs()[0]
    }

    /// The entry environment `env` runs: `track[env % len]`.
    pub fn index_for_env(&self, env: usize) -> usize {
        env % self.specs().len().max(1)
    }

    /// The name of entry `i` in errors: `track` for a single track, `track[i]` in a list.
    pub fn field_of(&self, i: usize) -> String {
        match self {
            Tracks::One(_) => "track".into(),
            Tracks::List(_) => format!("track[{i}]"),
        }
    }

    /// An error about entry `i` (its field `track.x`) renamed to that entry (`track[i].x`).
    pub fn name_entry(&self, i: usize, mut e: ConfigError) -> ConfigError {
        if let Some(rest) = e.field.strip_prefix("track") {
            e.field = format!("{}{rest}", self.field_of(i));
        }
        e
    }

    /// Range checks of every entry (errors name the entry: `track[2].radius`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        if let Tracks::List(specs) = self {
            if specs.is_empty() {
                return Err(ConfigError::new(
                    "track",
                    "is an empty list: give one track or a list of at least one",
                ));
            }
            if specs.len() > MAX_TRACKS {
                return Err(ConfigError::new(
                    "track",
                    format!(
                        "is a list of {} tracks, more than the limit of {MAX_TRACKS}",
                        specs.len()
                    ),
                ));
            }
        }
        for (i, spec) in self.specs().iter().enumerate() {
            spec.validate().map_err(|e| self.name_entry(i, e))?;
        }
        Ok(())
    }
}

impl fmt::Display for Tracks {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Tracks::One(spec) => write!(f, "{spec}"),
            Tracks::List(specs) => {
                let names: Vec<String> = specs.iter().map(TrackSpec::to_string).collect();
                write!(f, "[{}]", names.join(", "))
            }
        }
    }
}

/// The command line's `--track NAME`: one track.
impl FromStr for Tracks {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        s.parse().map(Tracks::One)
    }
}

impl<'de> Deserialize<'de> for Tracks {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = Tracks;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "a track name or a list of track names")
            }

            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<Tracks, E> {
                s.parse().map(Tracks::One).map_err(E::custom)
            }

            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Tracks, A::Error> {
                let mut specs = Vec::new();
                while let Some(name) = seq.next_element::<String>()? {
                    let i = specs.len();
                    if i == MAX_TRACKS {
                        return Err(serde::de::Error::custom(ConfigError::new(
                            "track",
                            format!("has more than the limit of {MAX_TRACKS} tracks"),
                        )));
                    }
                    let spec = name.parse::<TrackSpec>().map_err(|e| {
                        serde::de::Error::custom(Tracks::List(vec![]).name_entry(i, e))
                    })?;
                    specs.push(spec);
                }
                let tracks = Tracks::List(specs);
                tracks.validate().map_err(serde::de::Error::custom)?;
                Ok(tracks)
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// In the schema a track is its string form, or a list of them.
impl schemars::JsonSchema for Tracks {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Tracks".into()
    }

    fn inline_schema() -> bool {
        true
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "type": ["string", "array"],
            "items": { "type": "string" },
            "minItems": 1,
            "maxItems": MAX_TRACKS,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_kind_and_round_trips_through_display() {
        for s in [
            "straight",
            "circle:radius=0.6",
            "circle:radius=1,clockwise=true",
            "s-curve:radius=0.5",
            "paper",
            "random:seed=7",
            "file:a/b.json",
            "x.toml",
        ] {
            let spec: TrackSpec = s.parse().unwrap();
            let again: TrackSpec = spec.to_string().parse().unwrap();
            assert_eq!(spec, again, "{s}");
        }
    }

    #[test]
    fn bad_specs_name_the_field() {
        assert_eq!(
            "circle:radius=-1".parse::<TrackSpec>().unwrap_err().field,
            "track.radius"
        );
        assert_eq!(
            "circle:radius=abc".parse::<TrackSpec>().unwrap_err().field,
            "track.radius"
        );
        assert_eq!(
            "circle:radus=1".parse::<TrackSpec>().unwrap_err().field,
            "track.radus"
        );
        let e = "spiral".parse::<TrackSpec>().unwrap_err();
        assert_eq!(e.field, "track");
        assert!(e.message.contains("unknown track `spiral`"));
    }
}
