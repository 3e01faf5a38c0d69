//! Seeded procedural closed tracks.
//!
//! A random star-shaped polygon (vertices at jittered angles and radii around the origin, so it is
//! simple and turns once anticlockwise; dips in the radius make concave corners, hence inflection
//! points) is filleted with arcs of random radius ≥ `min_radius`. Filleting a closed polygon closes
//! exactly and is G1 by construction. The polygon is then rescaled until the track length is near
//! the target, and the result is checked (inflection spacing, the camera's clearance); a candidate that
//! fails is dropped and the next one is drawn from the same generator, so a seed always gives the
//! same track.

use super::chain::{fillet_polygon, tangent_length, turn_angle};
use super::validate::track_clearance;
use super::{Track, Vec2};
use protocol::ConfigError;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

/// Unrelated parts of a random track stay this far apart: farther than the default camera sees
/// (its far image corners, about 0.62 m from P), so it never sees two parts of the line at once.
pub fn camera_clearance() -> f64 {
    protocol::CameraModel::default().farthest_visible_m()
}
/// Candidates drawn before giving up.
const MAX_ATTEMPTS: usize = 500;
/// The track length must end within this fraction of the target.
const LENGTH_TOLERANCE: f64 = 0.15;
/// Rescaling passes towards the target length.
const RESCALE_PASSES: usize = 4;
/// Chance that a corner is pulled inwards into a dent (a concave bend, so two inflection points).
const DENT_PROBABILITY: f64 = 0.3;
/// A fillet may use at most this fraction of each adjacent edge, so neighbours never overlap.
const MAX_EDGE_SHARE: f64 = 0.5;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RandomTrackParams {
    pub seed: u64,
    pub min_radius: f64,
    pub min_inflection_gap: f64,
    pub length: f64,
}

pub fn build(params: &RandomTrackParams) -> Result<Track, ConfigError> {
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    (0..MAX_ATTEMPTS).find_map(|_| candidate(&mut rng, params)).ok_or_else(|| {
        ConfigError::new(
            "track",
            format!(
                "no random track with min_radius {} m, min_inflection_gap {} m and length {} m (±{:.0}%) \
                 keeping {:.3} m between its parts was found in {MAX_ATTEMPTS} attempts for seed {}; \
                 try a longer length or a smaller min_radius or min_inflection_gap",
                params.min_radius,
                params.min_inflection_gap,
                params.length,
                LENGTH_TOLERANCE * 100.0,
                camera_clearance(),
                params.seed
            ),
        )
    })
}

/// One draw: a polygon and its fillet radii, fitted to the target length, or `None` if it fails a check.
fn candidate(rng: &mut ChaCha8Rng, params: &RandomTrackParams) -> Option<Track> {
    let corners = rng.random_range(7..=10usize);
    let slot = TAU / corners as f64;
    let shape: Vec<Vec2> = (0..corners)
        .map(|k| {
            let angle = slot * (k as f64 + rng.random_range(-0.3..0.3));
            // Some corners pulled well inside their neighbours make the concave bends.
            let radius = if rng.random::<f64>() < DENT_PROBABILITY {
                rng.random_range(0.4..0.6)
            } else {
                rng.random_range(0.95..1.25)
            };
            Vec2::new(angle.cos(), angle.sin()) * radius
        })
        .collect();
    let wanted_radii: Vec<f64> = (0..corners)
        .map(|_| params.min_radius * rng.random_range(1.0..2.5))
        .collect();
    let shape = starting_on_the_longest_edge(shape);
    let mut scale = params.length / TAU;
    let mut track = None;
    for _ in 0..RESCALE_PASSES {
        let vertices: Vec<Vec2> = shape.iter().map(|v| v * scale).collect();
        let built = fillet_fitted(&vertices, &wanted_radii, params.min_radius)?;
        scale *= params.length / built.length();
        track = Some(built);
    }
    let track = track?;
    let length_ok = (track.length() / params.length - 1.0).abs() <= LENGTH_TOLERANCE;
    (length_ok
        && inflections_spaced(&track, params.min_inflection_gap)
        && track_clearance(&track, camera_clearance()).is_none())
    .then_some(track)
}

/// Rotates the vertex list so that edge 0 → 1, where a closed fillet chain starts, is the longest:
/// the robot then starts on the longest straight.
fn starting_on_the_longest_edge(mut shape: Vec<Vec2>) -> Vec<Vec2> {
    let n = shape.len();
    let longest = (0..n).max_by(|&a, &b| {
        (shape[(a + 1) % n] - shape[a])
            .norm()
            .total_cmp(&(shape[(b + 1) % n] - shape[b]).norm())
    });
    shape.rotate_left(longest.unwrap_or(0));
    shape
}

/// Fillets the polygon with the wanted radii, each reduced until its arc uses at most half of each
/// adjacent edge; `None` if that would take a radius below `min_radius`.
fn fillet_fitted(vertices: &[Vec2], wanted_radii: &[f64], min_radius: f64) -> Option<Track> {
    let n = vertices.len();
    let radii: Vec<f64> = (0..n)
        .map(|i| {
            let (prev, here, next) = (
                vertices[(i + n - 1) % n],
                vertices[i],
                vertices[(i + 1) % n],
            );
            let turn = turn_angle(here - prev, next - here);
            let room = MAX_EDGE_SHARE * (here - prev).norm().min((next - here).norm());
            let largest = room / tangent_length(1.0, turn);
            wanted_radii[i].min(largest)
        })
        .collect();
    if radii.iter().any(|&r| r < min_radius) {
        return None;
    }
    Track::new(fillet_polygon(vertices, &radii, true).ok()?, true).ok()
}

/// Consecutive inflection points (cyclically) at least `gap` apart along the track.
fn inflections_spaced(track: &Track, gap: f64) -> bool {
    let points = track.inflection_points();
    let wrap = points
        .first()
        .zip(points.last())
        .map(|(first, last)| first + track.length() - last);
    points
        .windows(2)
        .map(|w| w[1] - w[0])
        .chain(wrap.filter(|_| points.len() > 1))
        .all(|d| d >= gap)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(seed: u64) -> RandomTrackParams {
        RandomTrackParams {
            seed,
            min_radius: 0.4,
            min_inflection_gap: 0.75,
            length: 10.0,
        }
    }

    #[test]
    fn same_seed_gives_the_same_track_bit_for_bit() {
        assert_eq!(build(&params(3)).unwrap(), build(&params(3)).unwrap());
    }

    #[test]
    fn different_seeds_give_different_tracks() {
        let tracks: Vec<Track> = (0..5).map(|seed| build(&params(seed)).unwrap()).collect();
        for i in 0..tracks.len() {
            for j in i + 1..tracks.len() {
                assert_ne!(tracks[i], tracks[j], "seeds {i} and {j}");
            }
        }
    }

    #[test]
    fn thirty_seeds_respect_radius_inflection_gap_clearance_and_length() {
        let mut with_inflections = 0;
        for seed in 0..30 {
            let p = params(seed);
            let track = build(&p).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            assert!(track.is_closed());
            assert_eq!(
                track.pose_at(0.0).2,
                0.0,
                "seed {seed}: starts on a straight"
            );
            assert!(
                track.min_radius() >= p.min_radius,
                "seed {seed}: radius {}",
                track.min_radius()
            );
            assert!(
                inflections_spaced(&track, p.min_inflection_gap),
                "seed {seed}: {:?}",
                track.inflection_points()
            );
            assert_eq!(
                track_clearance(&track, camera_clearance()),
                None,
                "seed {seed}"
            );
            assert!(
                (track.length() / p.length - 1.0).abs() <= 0.3,
                "seed {seed}: length {}",
                track.length()
            );
            with_inflections += usize::from(!track.inflection_points().is_empty());
        }
        assert!(
            with_inflections >= 15,
            "only {with_inflections} of 30 random tracks have inflection points"
        );
    }

    #[test]
    fn impossible_bounds_give_a_clear_error() {
        let e = build(&RandomTrackParams {
            seed: 1,
            min_radius: 3.0,
            min_inflection_gap: 0.75,
            length: 5.0,
        })
        .unwrap_err();
        assert_eq!(e.field, "track");
        assert!(
            e.message.contains("min_radius 3 m") && e.message.contains("attempts"),
            "{}",
            e.message
        );
    }

    #[test]
    fn other_lengths_and_radii_also_build() {
        for (min_radius, length) in [(0.3, 6.0), (0.6, 20.0), (0.4, 40.0)] {
            for seed in 0..5 {
                let p = RandomTrackParams {
                    seed,
                    min_radius,
                    min_inflection_gap: 0.75,
                    length,
                };
                let track = build(&p).unwrap_or_else(|e| panic!("{p:?}: {e}"));
                assert!(
                    track.min_radius() >= min_radius
                        && (track.length() / length - 1.0).abs() <= 0.3,
                    "{p:?}"
                );
            }
        }
    }
}
