//! Clearance between unrelated parts of a track: the centre line must not cross itself, and two
//! parts that are far apart along the track must stay at least `clearance` apart on the ground
//! (the line width for a drawable file; for the random tracks the farthest point the camera sees,
//! about 0.62 m from P, so it never sees two parts at once: `random::camera_clearance`).
//!
//! "Unrelated" is decided by arc length, not by adjacency: on a curve whose radius is at least
//! `r`, two points `d ≤ π·r` apart along it are at least `2r·sin(d / 2r)` apart on the ground
//! (Schur's comparison theorem). So points closer along the chain than the `d` at which that
//! bound reaches `clearance` may legitimately be closer than `clearance`, and are not flagged.

use super::geometry::{Primitive, Vec2};
use super::Track;

/// The closest approach between two unrelated parts of a chain, closer than the clearance asked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloseApproach {
    /// Indices of the two primitives, `first < second`.
    pub first: usize,
    pub second: usize,
    /// Ground distance between the two centre-line points (0 where they cross, up to sampling).
    pub distance: f64,
    /// The point on `first`.
    pub at: Vec2,
}

/// Finest sampling step (m) along a primitive.
const MAX_STEP: f64 = 0.01;

/// The step along the chain at which the clearance check samples it.
pub fn sampling_step(clearance: f64) -> f64 {
    MAX_STEP.min(clearance / 4.0)
}

/// The closest approach closer than `clearance` between unrelated parts of the chain `prims`
/// (cyclic when `closed`), or `None` if there is none.
pub fn closest_unrelated_approach(
    prims: &[Primitive],
    closed: bool,
    clearance: f64,
) -> Option<CloseApproach> {
    let starts: Vec<f64> = prims
        .iter()
        .scan(0.0, |s, p| Some(std::mem::replace(s, *s + p.length())))
        .collect();
    let total: f64 = prims.iter().map(Primitive::length).sum();
    let related_within = related_arc_length(min_radius(prims), clearance);
    let chain_gap = |a: f64, b: f64| {
        let d = (a - b).abs();
        if closed {
            d.min(total - d)
        } else {
            d
        }
    };
    let boxes: Vec<(Vec2, Vec2)> = prims
        .iter()
        .map(|p| p.bounding_box(clearance / 2.0))
        .collect();
    let step = sampling_step(clearance);
    let mut worst: Option<CloseApproach> = None;
    for (i, a) in prims.iter().enumerate() {
        let samples = (a.length() / step).ceil().max(1.0) as usize;
        for (j, b) in prims.iter().enumerate() {
            if i == j || !boxes_meet(boxes[i], boxes[j]) {
                continue;
            }
            for k in 0..=samples {
                let along = a.length() * k as f64 / samples as f64;
                let (p, _) = a.pose_at(along);
                let foot = b.foot(p);
                if foot.distance >= clearance || worst.is_some_and(|w| w.distance <= foot.distance)
                {
                    continue;
                }
                if chain_gap(starts[i] + along, starts[j] + foot.along) <= related_within {
                    continue;
                }
                let (first, second) = (i.min(j), i.max(j));
                worst = Some(CloseApproach {
                    first,
                    second,
                    distance: foot.distance,
                    at: p,
                });
            }
        }
    }
    worst
}

/// The same check on a built track (indices are those of `track.pieces()`).
pub fn track_clearance(track: &Track, clearance: f64) -> Option<CloseApproach> {
    let prims: Vec<Primitive> = track.pieces().iter().map(|p| p.prim).collect();
    closest_unrelated_approach(&prims, track.is_closed(), clearance)
}

/// Arc length below which two points of a curve of radius ≥ `min_radius` may be closer than
/// `clearance` without the curve coming back on itself (with a small margin for sampling).
fn related_arc_length(min_radius: f64, clearance: f64) -> f64 {
    let d = if clearance >= 2.0 * min_radius {
        std::f64::consts::PI * min_radius
    } else if min_radius.is_finite() {
        2.0 * min_radius * (clearance / (2.0 * min_radius)).asin()
    } else {
        clearance
    };
    d * 1.001 + MAX_STEP.min(clearance / 4.0)
}

fn min_radius(prims: &[Primitive]) -> f64 {
    prims
        .iter()
        .filter_map(|p| match *p {
            Primitive::Arc { radius, .. } => Some(radius),
            Primitive::Line { .. } => None,
        })
        .fold(f64::INFINITY, f64::min)
}

fn boxes_meet((lo_a, hi_a): (Vec2, Vec2), (lo_b, hi_b): (Vec2, Vec2)) -> bool {
    lo_a.x <= hi_b.x && lo_b.x <= hi_a.x && lo_a.y <= hi_b.y && lo_b.y <= hi_a.y
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::chain::Turtle;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn a_tight_circle_is_not_flagged_against_itself() {
        let mut t = Turtle::new(Vec2::zeros(), 0.0);
        t.arc(0.4, PI).arc(0.4, PI);
        assert_eq!(
            closest_unrelated_approach(&t.into_primitives(), true, 0.6),
            None
        );
    }

    #[test]
    fn a_figure_eight_crossing_names_the_two_crossing_straights() {
        // Two diagonals crossing at the middle, joined by semicircles-ish 270° arcs.
        let mut t = Turtle::new(Vec2::zeros(), PI / 4.0);
        t.straight(2.0)
            .arc(0.5, 1.5 * PI)
            .straight(2.0)
            .arc(0.5, -1.5 * PI);
        let prims = t.into_primitives();
        let hit = closest_unrelated_approach(&prims, false, 0.02).expect("the diagonals cross");
        assert_eq!((hit.first, hit.second), (0, 2));
        assert!(hit.distance < 0.01, "{hit:?}");
    }

    #[test]
    fn parallel_legs_of_a_hairpin_closer_than_the_clearance_are_flagged() {
        let mut t = Turtle::new(Vec2::zeros(), 0.0);
        t.straight(2.0)
            .arc(0.2, FRAC_PI_2)
            .arc(0.2, FRAC_PI_2)
            .straight(2.0);
        let prims = t.into_primitives();
        assert_eq!(
            closest_unrelated_approach(&prims, false, 0.3),
            None,
            "0.4 m apart is enough for 0.3"
        );
        let hit = closest_unrelated_approach(&prims, false, 0.6)
            .expect("0.4 m apart is too close for 0.6");
        assert_eq!((hit.first, hit.second), (0, 3));
        assert!((hit.distance - 0.4).abs() < 1e-9);
    }
}
