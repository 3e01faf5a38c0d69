//! Built-in tracks, and the dispatch from a [`TrackSpec`] to the module that builds it.

use super::chain::{fillet_polygon, Turtle};
use super::{file, random, Primitive, Track, Vec2};
use protocol::{ConfigError, TrackSpec};
use std::f64::consts::TAU;
use std::path::Path;

pub fn build(spec: &TrackSpec, base_dir: &Path) -> Result<Track, ConfigError> {
    match *spec {
        TrackSpec::Straight { length } => straight(length),
        TrackSpec::Circle { radius, clockwise } => circle(radius, clockwise),
        TrackSpec::SCurve {
            radius,
            arc_deg,
            lead,
        } => s_curve(radius, arc_deg, lead),
        TrackSpec::Paper => paper(),
        TrackSpec::Random { seed: None, .. } => Err(ConfigError::new(
            "track.seed",
            "is not given: such a random track is drawn per episode by the batch (`env::World`)",
        )),
        TrackSpec::Random {
            seed: Some(seed),
            min_radius,
            min_inflection_gap,
            length,
        } => random::build(&random::RandomTrackParams {
            seed,
            min_radius,
            min_inflection_gap,
            length,
        }),
        TrackSpec::File { ref path } => file::load(&base_dir.join(path)),
    }
}

/// From the origin along +x.
pub fn straight(length: f64) -> Result<Track, ConfigError> {
    Track::new(
        vec![Primitive::Line {
            start: Vec2::zeros(),
            dir: Vec2::x(),
            length,
        }],
        false,
    )
}

/// Centred on the origin, starting at (R, 0) heading +y (anticlockwise) or −y (clockwise).
pub fn circle(radius: f64, clockwise: bool) -> Result<Track, ConfigError> {
    let sweep = if clockwise { -TAU } else { TAU };
    Track::new(
        vec![Primitive::Arc {
            centre: Vec2::zeros(),
            radius,
            start_angle: 0.0,
            sweep,
        }],
        true,
    )
}

/// Shortest lead-out after an S-curve, so the robot's recovery after the second arc is visible.
const MIN_S_CURVE_LEAD_OUT: f64 = 1.0;

/// Fig. 5: from the origin heading +x, a straight lead-in of `lead` m (none if 0), an arc of
/// `radius` turning left by `arc_deg`, the inflection point, the same arc turning right, and a
/// straight lead-out of `max(lead, 1 m)`.
pub fn s_curve(radius: f64, arc_deg: f64, lead: f64) -> Result<Track, ConfigError> {
    let sweep = arc_deg.to_radians();
    let mut t = Turtle::new(Vec2::zeros(), 0.0);
    if lead > 0.0 {
        t.straight(lead);
    }
    t.arc(radius, sweep)
        .arc(radius, -sweep)
        .straight(lead.max(MIN_S_CURVE_LEAD_OUT));
    Track::new(t.into_primitives(), false)
}

/// Smallest radius of the paper track: the experiment's 40 cm (section 8).
pub const PAPER_MIN_RADIUS: f64 = 0.4;

/// The closed test path in the spirit of Fig. 7: a 3 m × 3.2 m rounded rectangle (corner radius
/// 0.5 m) whose two long sides are each dented inwards by a V rounded to the smallest radius,
/// 0.4 m, between shoulders of radius 0.6 m. Each dent gives two inflection points, 0.91 m apart
/// along the track (section 5.4 asks for more than γ_max / c_max ≈ 0.75 m). The closest unrelated
/// parts are a dent's two shoulders, 0.99 m apart, farther than the camera sees (about 0.62 m: `CameraModel::farthest_visible_m`).
/// Filleting the polygon closes the track exactly; it starts at the origin heading +x, in the
/// middle of the 2 m bottom straight. Length ≈ 12.3 m.
pub fn paper() -> Result<Track, ConfigError> {
    const CORNER: f64 = 0.5;
    const SHOULDER: f64 = 0.6;
    let (x, dent_x, top) = (1.5, 0.7, 3.2);
    let (dent_lo, dent_mid, dent_hi) = (1.0, 1.6, 2.2);
    let vertices_and_radii = [
        ((-x, 0.0), CORNER),
        ((x, 0.0), CORNER),
        ((x, dent_lo), SHOULDER),
        ((dent_x, dent_mid), PAPER_MIN_RADIUS),
        ((x, dent_hi), SHOULDER),
        ((x, top), CORNER),
        ((-x, top), CORNER),
        ((-x, dent_hi), SHOULDER),
        ((-dent_x, dent_mid), PAPER_MIN_RADIUS),
        ((-x, dent_lo), SHOULDER),
    ];
    let vertices: Vec<Vec2> = vertices_and_radii
        .iter()
        .map(|&((vx, vy), _)| Vec2::new(vx, vy))
        .collect();
    let radii: Vec<f64> = vertices_and_radii.iter().map(|&(_, r)| r).collect();
    let prims = fillet_polygon(&vertices, &radii, true).map_err(|e| {
        ConfigError::new(
            "track",
            format!("the paper track's polygon does not fillet: {e:?}"),
        )
    })?;
    Track::new(prims, true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::validate::track_clearance;

    use crate::track::random::camera_clearance;

    #[test]
    fn every_track_kind_builds_g1_and_closed_when_claimed() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
        let kinds = [
            ("straight", false),
            ("circle", true),
            ("circle:clockwise=true", true),
            ("s-curve", false),
            ("s-curve:lead=0,arc_deg=45", false),
            ("paper", true),
            ("random:seed=3", true),
            ("file:tracks/example.json", true),
            ("tracks/example-polyline.toml", true),
        ];
        for (spec, closed) in kinds {
            let track = Track::from_spec(&spec.parse().unwrap(), dir)
                .unwrap_or_else(|e| panic!("{spec}: {e}"));
            assert_eq!(track.is_closed(), closed, "{spec}");
            let pieces = track.pieces();
            for w in pieces.windows(2) {
                let (end, h_end) = w[0].prim.end_pose();
                let (start, h_start) = w[1].prim.start_pose();
                assert!(
                    (end - start).norm() < 1e-9
                        && crate::track::geometry::wrap_pi(h_end - h_start).abs() < 1e-9,
                    "{spec}"
                );
            }
        }
    }

    #[test]
    fn circle_starts_at_r_0_heading_plus_y_when_anticlockwise() {
        let (p, h, k) = circle(0.8, false).unwrap().pose_at(0.0);
        assert!(
            (p - Vec2::new(0.8, 0.0)).norm() < 1e-12
                && (h - std::f64::consts::FRAC_PI_2).abs() < 1e-12
                && k > 0.0
        );
    }

    #[test]
    fn s_curve_turns_left_then_right_with_one_inflection_at_the_joint() {
        let (radius, arc_deg, lead) = (0.8, 90.0, 0.5);
        let track = s_curve(radius, arc_deg, lead).unwrap();
        let arc = radius * arc_deg.to_radians();
        assert!((track.length() - (lead + 2.0 * arc + 1.0)).abs() < 1e-12);
        assert!(track.pose_at(lead + arc / 2.0).2 > 0.0 && track.pose_at(lead + 1.5 * arc).2 < 0.0);
        let inflections = track.inflection_points();
        assert_eq!(inflections.len(), 1);
        assert!((inflections[0] - (lead + arc)).abs() < 1e-12);
        let (end, heading, _) = track.pose_at(track.length());
        assert!(heading.abs() < 1e-12, "leaves heading +x again");
        assert!(
            (end - Vec2::new(lead + 2.0 * radius + 1.0, 2.0 * radius)).norm() < 1e-12,
            "{end:?}"
        );
    }

    #[test]
    fn paper_track_has_min_radius_04_four_spaced_inflections_and_camera_clearance() {
        let track = paper().unwrap();
        assert_eq!(track.min_radius(), PAPER_MIN_RADIUS);
        assert!((8.0..=15.0).contains(&track.length()), "{}", track.length());
        let (p, h, k) = track.pose_at(0.0);
        assert!(
            p.norm() < 1e-12 && h.abs() < 1e-12 && k == 0.0,
            "starts at the origin on a straight"
        );
        let inflections = track.inflection_points();
        assert_eq!(inflections.len(), 4, "{inflections:?}");
        let gaps = inflections
            .windows(2)
            .map(|w| w[1] - w[0])
            .chain([inflections[0] + track.length() - inflections[3]]);
        for gap in gaps {
            assert!(gap > 0.75, "inflections {inflections:?}");
        }
        assert_eq!(track_clearance(&track, camera_clearance()), None);
    }

    #[test]
    fn projecting_the_paper_track_onto_itself_gives_back_s_and_zero_distance() {
        let track = paper().unwrap();
        for i in 0..2000 {
            let s = track.length() * i as f64 / 2000.0;
            let (p, _, _) = track.pose_at(s);
            let pr = track.project(p);
            assert!(pr.signed_distance.abs() < 1e-9, "s = {s}: {pr:?}");
            assert!((pr.s - s).abs() < 1e-9, "s = {s}: {pr:?}");
        }
    }
}
