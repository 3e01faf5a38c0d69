//! User track files, JSON or TOML (by extension), in one of two forms:
//!
//! - segments: a start pose and a list of `{"straight": length}` and
//!   `{"arc": {"radius": r, "angle_deg": a}}` (positive angles turn left);
//! - polyline: a list of `[x, y]` vertices whose corners are rounded with `fillet_radius`.
//!
//! Every error names the offending key (`track.segments[2].radius`, `track.polyline[3]`) and the
//! bound it breaks, so a hand-written file can be fixed from the message alone.

use super::chain::{fillet_polygon, FilletError, Turtle};
use super::geometry::{wrap_pi, Primitive, Vec2};
use super::validate::closest_unrelated_approach;
use super::{Track, JOINT_TOLERANCE};
use protocol::ConfigError;
use serde::Deserialize;
use std::path::Path;

/// Default smallest arc radius (m): a robot cannot follow anything tighter.
pub const DEFAULT_MIN_RADIUS: f64 = 0.05;
/// Default clearance (m) between unrelated parts: the painted line's width, so lines never touch.
pub const DEFAULT_CLEARANCE: f64 = 0.02;
/// Longest track a file may describe (m), as for `straight:length=L`.
pub const MAX_LENGTH: f64 = 1e5;
/// Most points the clearance check may sample (length / step): it must end in seconds.
pub const MAX_CLEARANCE_SAMPLES: f64 = 1e7;

/// A track too long, or a clearance too fine for its length, is refused before the clearance
/// check would sample it for ever (a 1e300 m straight, a 1e-300 m clearance).
fn check_size(prims: &[Primitive], clearance: f64) -> Result<(), ConfigError> {
    let length: f64 = prims.iter().map(Primitive::length).sum();
    if length.is_nan() || length > MAX_LENGTH {
        return Err(ConfigError::new(
            "track",
            format!("is {length:e} m long, more than the limit of {MAX_LENGTH:e} m"),
        ));
    }
    if clearance > 0.0 && length / super::validate::sampling_step(clearance) > MAX_CLEARANCE_SAMPLES
    {
        let finest = length / MAX_CLEARANCE_SAMPLES * 4.0;
        return Err(ConfigError::new(
            "track.clearance",
            format!("{clearance} m is too fine to check on a track of {length:.1} m: give 0 (no check) or at least {finest:.3e} m"),
        ));
    }
    Ok(())
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrackFile {
    #[serde(default)]
    closed: bool,
    start: Option<StartPose>,
    segments: Option<Vec<Segment>>,
    polyline: Option<Vec<[f64; 2]>>,
    fillet_radius: Option<f64>,
    min_radius: Option<f64>,
    clearance: Option<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct StartPose {
    #[serde(default)]
    x: f64,
    #[serde(default)]
    y: f64,
    #[serde(default)]
    heading_deg: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
enum Segment {
    Straight(f64),
    Arc(ArcSegment),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArcSegment {
    radius: f64,
    angle_deg: f64,
}

/// Reads, checks and builds the track in `path` (JSON or TOML by extension).
pub fn load(path: &Path) -> Result<Track, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        ConfigError::new("track.path", format!("cannot read {}: {e}", path.display()))
    })?;
    from_text(&text, path)
}

/// Checks and builds a track file's text; `path` names it in errors and its extension picks the format.
pub fn from_text(text: &str, path: &Path) -> Result<Track, ConfigError> {
    build(&parse(text, path)?)
}

fn parse(text: &str, path: &Path) -> Result<TrackFile, ConfigError> {
    let bad = |e: String| ConfigError::new("track.path", format!("{}: {e}", path.display()));
    match path.extension().and_then(|e| e.to_str()) {
        Some("json") => serde_json::from_str(text).map_err(|e| bad(e.to_string())),
        Some("toml") => toml::from_str(text).map_err(|e| bad(e.to_string().trim_end().to_string())),
        _ => Err(bad("a track file must end in .json or .toml".into())),
    }
}

/// The built primitives, each with the file entry it comes from, for error messages.
struct Labelled {
    prims: Vec<Primitive>,
    labels: Vec<Label>,
}

/// A file entry: its key (`track.polyline[4]`) and how to call it in a sentence.
struct Label {
    key: String,
    described: String,
}

impl Label {
    fn plain(key: String) -> Self {
        Self {
            described: key.clone(),
            key,
        }
    }
}

fn build(file: &TrackFile) -> Result<Track, ConfigError> {
    let min_radius = file.min_radius.unwrap_or(DEFAULT_MIN_RADIUS);
    ConfigError::check_above("track.min_radius", min_radius, 0.0, 1e4)?;
    let clearance = file.clearance.unwrap_or(DEFAULT_CLEARANCE);
    ConfigError::check_range("track.clearance", clearance, 0.0, 100.0)?;
    let chain = match (&file.segments, &file.polyline) {
        (Some(segments), None) => {
            if file.fillet_radius.is_some() {
                return Err(ConfigError::new(
                    "track.fillet_radius",
                    "only applies to a `polyline` track",
                ));
            }
            segments_chain(segments, file.start.as_ref(), file.closed, min_radius)?
        }
        (None, Some(polyline)) => {
            if file.start.is_some() {
                return Err(ConfigError::new(
                    "track.start",
                    "only applies to a `segments` track: a polyline starts at its first vertex",
                ));
            }
            polyline_chain(polyline, file.fillet_radius, file.closed, min_radius)?
        }
        _ => {
            return Err(ConfigError::new(
                "track",
                "a track file needs exactly one of `segments` or `polyline`",
            ))
        }
    };
    check_size(&chain.prims, clearance)?;
    if clearance > 0.0 {
        if let Some(hit) = closest_unrelated_approach(&chain.prims, file.closed, clearance) {
            return Err(ConfigError::new(
                chain.labels[hit.first].key.clone(),
                format!(
                    "{} comes within {:.3} m of {} near ({:.3}, {:.3}); unrelated parts of the track must be at least {clearance} m apart (clearance)",
                    chain.labels[hit.first].described, hit.distance, chain.labels[hit.second].described, hit.at.x, hit.at.y
                ),
            ));
        }
    }
    Track::new(chain.prims, file.closed)
}

fn segments_chain(
    segments: &[Segment],
    start: Option<&StartPose>,
    closed: bool,
    min_radius: f64,
) -> Result<Labelled, ConfigError> {
    let start = start.map_or_else(
        || (Vec2::zeros(), 0.0),
        |s| (Vec2::new(s.x, s.y), s.heading_deg.to_radians()),
    );
    if !(start.0.x.is_finite() && start.0.y.is_finite() && start.1.is_finite()) {
        return Err(ConfigError::new("track.start", "must be finite"));
    }
    if segments.is_empty() {
        return Err(ConfigError::new(
            "track.segments",
            "is empty: a track needs at least one segment",
        ));
    }
    let mut turtle = Turtle::new(start.0, start.1);
    for (i, segment) in segments.iter().enumerate() {
        let key = format!("track.segments[{i}]");
        match *segment {
            Segment::Straight(length) => {
                positive(&format!("{key}.straight"), length)?;
                turtle.straight(length);
            }
            Segment::Arc(ArcSegment { radius, angle_deg }) => {
                positive(&format!("{key}.radius"), radius)?;
                if radius < min_radius {
                    return Err(ConfigError::new(
                        format!("{key}.radius"),
                        format!("{radius} m is below the minimum radius {min_radius} m"),
                    ));
                }
                if !(angle_deg.is_finite() && angle_deg != 0.0 && angle_deg.abs() <= 360.0) {
                    return Err(ConfigError::new(
                        format!("{key}.angle_deg"),
                        format!("{angle_deg} must be non-zero and within [-360, 360]"),
                    ));
                }
                turtle.arc(radius, angle_deg.to_radians());
            }
        }
    }
    let (end, heading) = turtle.pose();
    let (gap, turn) = ((end - start.0).norm(), wrap_pi(heading - start.1).abs());
    if closed && (gap > JOINT_TOLERANCE || turn > JOINT_TOLERANCE) {
        return Err(ConfigError::new(
            "track.segments",
            format!(
                "a closed track must end where and how it starts: it ends at ({:.6}, {:.6}) heading {:.4}°, \
                 {gap:.3e} m and {:.3e}° away from its start (allowed {JOINT_TOLERANCE:e})",
                end.x,
                end.y,
                heading.to_degrees(),
                turn.to_degrees()
            ),
        ));
    }
    Ok(Labelled {
        prims: turtle.into_primitives(),
        labels: (0..segments.len())
            .map(|i| Label::plain(format!("track.segments[{i}]")))
            .collect(),
    })
}

fn polyline_chain(
    points: &[[f64; 2]],
    fillet_radius: Option<f64>,
    closed: bool,
    min_radius: f64,
) -> Result<Labelled, ConfigError> {
    let mut vertices: Vec<Vec2> = points.iter().map(|&[x, y]| Vec2::new(x, y)).collect();
    if let Some(i) = vertices
        .iter()
        .position(|v| !(v.x.is_finite() && v.y.is_finite()))
    {
        return Err(ConfigError::new(
            format!("track.polyline[{i}]"),
            "must be finite",
        ));
    }
    if closed
        && vertices.len() > 1
        && (vertices[0] - vertices[vertices.len() - 1]).norm() < JOINT_TOLERANCE
    {
        vertices.pop(); // A closed polyline may repeat its first vertex at the end.
    }
    let needed = if closed { 3 } else { 2 };
    if vertices.len() < needed {
        return Err(ConfigError::new(
            "track.polyline",
            format!(
                "has {} distinct vertices, needs at least {needed}",
                vertices.len()
            ),
        ));
    }
    let radius = fillet_radius.ok_or_else(|| {
        ConfigError::new("track.fillet_radius", "is required for a polyline track")
    })?;
    positive("track.fillet_radius", radius)?;
    if radius < min_radius {
        return Err(ConfigError::new(
            "track.fillet_radius",
            format!("{radius} m is below the minimum radius {min_radius} m"),
        ));
    }
    let prims = fillet_polygon(&vertices, &vec![radius; vertices.len()], closed).map_err(|e| match e {
        FilletError::RepeatedVertex { vertex } => ConfigError::new(format!("track.polyline[{vertex}]"), "repeats the previous vertex"),
        FilletError::Reversal { vertex } => ConfigError::new(format!("track.polyline[{vertex}]"), "turns straight back (a 180° corner cannot be filleted)"),
        FilletError::DoesNotFit { vertex, largest_radius } => ConfigError::new(
            format!("track.polyline[{vertex}]"),
            format!("a fillet of radius {radius} m does not fit between its neighbours; the largest that fits is {largest_radius:.4} m"),
        ),
    })?;
    let labels = prims
        .iter()
        .map(|p| polyline_label(p, &vertices, closed))
        .collect();
    Ok(Labelled { prims, labels })
}

/// Names a filleted polyline's piece by the polyline entry it comes from: the vertex a fillet
/// rounds, or the edge a straight lies on.
fn polyline_label(prim: &Primitive, vertices: &[Vec2], closed: bool) -> Label {
    let n = vertices.len();
    let nearest = |items: usize, distance: &dyn Fn(usize) -> f64| {
        (0..items)
            .min_by(|&a, &b| distance(a).total_cmp(&distance(b)))
            .unwrap_or(0)
    };
    match *prim {
        Primitive::Arc { centre, .. } => {
            let key = format!(
                "track.polyline[{}]",
                nearest(n, &|i| (vertices[i] - centre).norm())
            );
            Label {
                described: format!("the fillet at {key}"),
                key,
            }
        }
        Primitive::Line { start, dir, length } => {
            let middle = start + dir * (length / 2.0);
            let on_edge = |i: usize| {
                let (a, b) = (vertices[i], vertices[(i + 1) % n]);
                Primitive::Line {
                    start: a,
                    dir: (b - a).normalize(),
                    length: (b - a).norm(),
                }
                .foot(middle)
                .distance
            };
            let edge = nearest(if closed { n } else { n - 1 }, &on_edge);
            Label {
                key: format!("track.polyline[{edge}]"),
                described: format!("the edge track.polyline[{edge}]–[{}]", (edge + 1) % n),
            }
        }
    }
}

fn positive(field: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, format!("{value} must be > 0")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn tracks_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tracks")
    }

    /// Parses `text` as if read from a file named `name` (the extension picks the format).
    fn from_text(name: &str, text: &str) -> Result<Track, ConfigError> {
        build(&parse(text, Path::new(name))?)
    }

    #[test]
    fn example_segments_json_loads_and_closes() {
        let track = load(&tracks_dir().join("example.json")).unwrap();
        assert!(track.is_closed());
        assert!(!track.inflection_points().is_empty());
    }

    #[test]
    fn example_polyline_toml_loads() {
        let track = load(&tracks_dir().join("example-polyline.toml")).unwrap();
        assert!(track.is_closed());
        assert_eq!(track.min_radius(), 0.5);
    }

    #[test]
    fn json_and_toml_segments_give_the_same_track() {
        let json = r#"{"start": {"x": 1, "heading_deg": 90}, "segments": [{"straight": 1.0}, {"arc": {"radius": 0.5, "angle_deg": -90}}]}"#;
        let toml = "start = { x = 1, heading_deg = 90 }\n[[segments]]\nstraight = 1.0\n[[segments]]\narc = { radius = 0.5, angle_deg = -90 }\n";
        let (a, b) = (
            from_text("a.json", json).unwrap(),
            from_text("a.toml", toml).unwrap(),
        );
        assert_eq!(a, b);
        let (end, heading, _) = a.pose_at(a.length());
        assert!(
            (end - Vec2::new(1.5, 1.5)).norm() < 1e-12 && heading.abs() < 1e-12,
            "{end:?}"
        );
    }

    #[test]
    fn malformed_json_names_the_line() {
        let e = from_text(
            "bad.json",
            "{\n  \"segments\": [\n    {\"straight\": 1.0,}\n  ]\n}",
        )
        .unwrap_err();
        assert_eq!(e.field, "track.path");
        assert!(e.message.contains("line 3"), "{}", e.message);
    }

    #[test]
    fn malformed_toml_names_the_line() {
        let e = from_text("bad.toml", "closed = true\n[[segments]]\nstraight = = 1\n").unwrap_err();
        assert_eq!(e.field, "track.path");
        assert!(e.message.contains("line 3"), "{}", e.message);
    }

    #[test]
    fn unknown_keys_are_named() {
        let e = from_text(
            "a.json",
            r#"{"segments": [{"straight": 1.0}], "colour": "white"}"#,
        )
        .unwrap_err();
        assert!(
            e.message.contains("unknown field `colour`"),
            "{}",
            e.message
        );
        let e = from_text(
            "a.toml",
            "[[segments]]\narc = { radius = 0.5, angle = 90 }\n",
        )
        .unwrap_err();
        assert!(e.message.contains("unknown field `angle`"), "{}", e.message);
    }

    #[test]
    fn non_positive_radius_names_the_segment() {
        let e = from_text("a.json", r#"{"segments": [{"straight": 1}, {"straight": 1}, {"arc": {"radius": -0.1, "angle_deg": 90}}]}"#).unwrap_err();
        assert_eq!(e.field, "track.segments[2].radius");
        assert_eq!(e.message, "-0.1 must be > 0");
        let e = from_text("a.json", r#"{"segments": [{"straight": 0}]}"#).unwrap_err();
        assert_eq!(e.field, "track.segments[0].straight");
    }

    #[test]
    fn too_curved_names_the_segment_and_the_bound() {
        let segs = r#"{"segments": [{"straight": 1}, {"arc": {"radius": 0.5, "angle_deg": 90}}, {"straight": 1}, {"arc": {"radius": 0.03, "angle_deg": 90}}]"#;
        let e = from_text("a.json", &format!("{segs}}}")).unwrap_err();
        assert_eq!(e.field, "track.segments[3].radius");
        assert_eq!(e.message, "0.03 m is below the minimum radius 0.05 m");
        let e = from_text("a.json", &format!("{segs}, \"min_radius\": 0.6}}")).unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            (
                "track.segments[1].radius",
                "0.5 m is below the minimum radius 0.6 m"
            )
        );
    }

    #[test]
    fn closed_segments_that_do_not_close_name_the_gap() {
        let e = from_text("a.json", r#"{"closed": true, "segments": [{"straight": 1}, {"arc": {"radius": 0.5, "angle_deg": 180}}, {"straight": 0.9}, {"arc": {"radius": 0.5, "angle_deg": 180}}]}"#)
            .unwrap_err();
        assert_eq!(e.field, "track.segments");
        assert!(e.message.contains("1.000e-1 m"), "{}", e.message);
    }

    #[test]
    fn figure_eight_names_the_two_crossing_segments() {
        // Two diagonals crossing at their middles (the origin), joined by 270° loops turning opposite ways.
        let e = from_text(
            "eight.json",
            r#"{"closed": true, "start": {"x": -0.35355339059327373, "y": -0.35355339059327373, "heading_deg": 45}, "segments": [
                {"straight": 1}, {"arc": {"radius": 0.5, "angle_deg": 270}},
                {"straight": 1}, {"arc": {"radius": 0.5, "angle_deg": -270}}]}"#,
        )
        .unwrap_err();
        assert_eq!(e.field, "track.segments[0]");
        assert!(e.message.contains("of track.segments[2]"), "{}", e.message);
    }

    #[test]
    fn self_crossing_polyline_names_the_crossing_edges() {
        let hook = "closed = true\npolyline = [[0, 0], [4, 0], [4, 2], [0.2, 2], [0.2, 0.5], [3, 0.5], [3, 1.0]]\nfillet_radius = 0.05\n";
        let e = from_text("hook.toml", hook).unwrap_err();
        assert_eq!(e.field, "track.polyline[4]");
        assert!(
            e.message.contains("of the edge track.polyline[6]–[0]"),
            "{}",
            e.message
        );
    }

    #[test]
    fn open_polyline_fillet_too_big_names_the_vertex_and_the_largest_radius() {
        let e = from_text(
            "p.toml",
            "polyline = [[0, 0], [2, 0], [2, 1], [3, 1]]\nfillet_radius = 0.8\n",
        )
        .unwrap_err();
        assert_eq!(e.field, "track.polyline[1]");
        assert!(
            e.message.contains("largest that fits is 0.5000 m"),
            "{}",
            e.message
        );
    }

    #[test]
    fn polyline_repeating_its_first_vertex_closes() {
        let square = "closed = true\npolyline = [[0, 0], [2, 0], [2, 2], [0, 2], [0, 0]]\nfillet_radius = 0.5\n";
        let track = from_text("sq.toml", square).unwrap();
        assert!((track.length() - (4.0 + std::f64::consts::PI)).abs() < 1e-12);
    }
}
