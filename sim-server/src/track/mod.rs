//! Tracks: the centre line of the painted line, as a chain of straight and circular pieces.
//!
//! Every track answers, for any ground point: the signed distance to the centre line, the
//! arc-length coordinate of the nearest point (progress) and the curvature there; and, for the
//! renderer, where a ground line crosses the painted band.

pub mod batch;
pub mod builtin;
pub mod chain;
pub mod file;
pub mod geometry;
pub mod random;
pub mod validate;

pub use batch::BatchTrack;
pub use geometry::{cross, unit, Foot, Primitive, Vec2};

use protocol::{ConfigError, TrackSpec};
use std::path::Path;

/// One primitive placed on the track: its arc-length offset and the bounding box of its centre line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    pub prim: Primitive,
    /// Arc length of the track at the start of this piece.
    pub s0: f64,
    pub lo: Vec2,
    pub hi: Vec2,
    /// The arc's wedge rays (`Primitive::wedge_rays`), computed once for the renderer.
    pub rays: geometry::WedgeRays,
}

/// Nearest point of the track to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// Arc-length coordinate of the nearest point, in `[0, length]`.
    pub s: f64,
    /// Signed distance (m), positive when the point is left of the line's travel direction.
    pub signed_distance: f64,
    /// Curvature at the nearest point (1/m, positive turning left).
    pub curvature: f64,
    /// Index of the nearest piece.
    pub piece: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    pieces: Vec<Piece>,
    closed: bool,
    length: f64,
}

/// Joints must meet within this distance (m) and heading (rad).
pub const JOINT_TOLERANCE: f64 = 1e-6;

impl Track {
    /// Builds a track from a chain of primitives that must join end to start with the same heading
    /// (G1); a closed track must also end where and how it starts. Arcs are split into quarter turns.
    pub fn new(primitives: Vec<Primitive>, closed: bool) -> Result<Track, ConfigError> {
        if primitives.is_empty() {
            return Err(ConfigError::new(
                "track.segments",
                "is empty: a track needs at least one segment",
            ));
        }
        for (i, p) in primitives.iter().enumerate() {
            if !(p.length() > 0.0 && p.length().is_finite()) {
                return Err(ConfigError::new(
                    format!("track.segments[{i}]"),
                    format!("length {} must be > 0", p.length()),
                ));
            }
        }
        let check_joint = |i: usize,
                           a: &Primitive,
                           b: &Primitive,
                           what: &str|
         -> Result<(), ConfigError> {
            let (pa, ha) = a.end_pose();
            let (pb, hb) = b.start_pose();
            let gap = (pa - pb).norm();
            let turn = geometry::wrap_pi(hb - ha).abs();
            if gap > JOINT_TOLERANCE || turn > JOINT_TOLERANCE {
                return Err(ConfigError::new(
                    format!("track.segments[{i}]"),
                    format!("{what}: gap {gap:.3e} m and heading jump {turn:.3e} rad, allowed at most {JOINT_TOLERANCE:e}"),
                ));
            }
            Ok(())
        };
        for i in 1..primitives.len() {
            check_joint(
                i,
                &primitives[i - 1],
                &primitives[i],
                "does not start where the previous segment ends",
            )?;
        }
        if closed {
            check_joint(
                0,
                primitives.last().unwrap(),
                &primitives[0],
                "a closed track must end where and how it starts",
            )?;
        }
        let mut pieces = Vec::new();
        let mut s = 0.0;
        for prim in primitives
            .into_iter()
            .flat_map(Primitive::split_quarter_turns)
        {
            let (lo, hi) = prim.bounding_box(0.0);
            pieces.push(Piece {
                prim,
                s0: s,
                lo,
                hi,
                rays: prim.wedge_rays(),
            });
            s += prim.length();
        }
        Ok(Track {
            pieces,
            closed,
            length: s,
        })
    }

    /// Builds a named track; relative file paths are resolved against `base_dir`.
    pub fn from_spec(spec: &TrackSpec, base_dir: &Path) -> Result<Track, ConfigError> {
        spec.validate()?;
        builtin::build(spec, base_dir)
    }

    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    pub fn length(&self) -> f64 {
        self.length
    }

    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// Point, heading and curvature at arc length `s` (wrapped on closed tracks, clamped otherwise).
    pub fn pose_at(&self, s: f64) -> (Vec2, f64, f64) {
        let s = if self.closed {
            s.rem_euclid(self.length)
        } else {
            s.clamp(0.0, self.length)
        };
        let i = self.pieces.partition_point(|p| p.s0 <= s).saturating_sub(1);
        let piece = &self.pieces[i];
        let (p, h) = piece.prim.pose_at((s - piece.s0).min(piece.prim.length()));
        (p, h, piece.prim.curvature())
    }

    /// Nearest point of the centre line to `p`.
    pub fn project(&self, p: Vec2) -> Projection {
        self.project_near(p, 0)
    }

    /// Nearest point of the centre line to `p`, trying piece `hint` first (the last answer for a
    /// moving robot): its distance then prunes almost every other piece by its bounding box.
    pub fn project_near(&self, p: Vec2, hint: usize) -> Projection {
        let mut best = Projection {
            s: 0.0,
            signed_distance: f64::INFINITY,
            curvature: 0.0,
            piece: 0,
        };
        let mut best_d = f64::INFINITY;
        let hint = hint.min(self.pieces.len() - 1);
        let order = std::iter::once(hint).chain((0..self.pieces.len()).filter(move |&i| i != hint));
        for i in order {
            let piece = &self.pieces[i];
            // Cheap reject: the box distance bounds the true distance from below.
            let dx = (piece.lo.x - p.x).max(p.x - piece.hi.x).max(0.0);
            let dy = (piece.lo.y - p.y).max(p.y - piece.hi.y).max(0.0);
            if dx * dx + dy * dy >= best_d * best_d {
                continue;
            }
            let foot = piece.prim.foot(p);
            if foot.distance < best_d {
                best_d = foot.distance;
                best = Projection {
                    s: piece.s0 + foot.along,
                    signed_distance: foot.signed,
                    curvature: piece.prim.curvature(),
                    piece: i,
                };
            }
        }
        best
    }

    /// Calls `f` for each piece whose band (half-width `half_width`) may meet the box `[lo, hi]`.
    #[inline]
    pub fn pieces_near<'a>(
        &'a self,
        lo: Vec2,
        hi: Vec2,
        half_width: f64,
    ) -> impl Iterator<Item = &'a Piece> + 'a {
        self.pieces.iter().filter(move |p| {
            p.lo.x - half_width <= hi.x
                && p.hi.x + half_width >= lo.x
                && p.lo.y - half_width <= hi.y
                && p.hi.y + half_width >= lo.y
        })
    }

    /// Smallest arc radius (m); infinite when the track is all straights.
    pub fn min_radius(&self) -> f64 {
        self.pieces
            .iter()
            .filter_map(|p| match p.prim {
                Primitive::Arc { radius, .. } => Some(radius),
                Primitive::Line { .. } => None,
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// Arc lengths, ascending, where the curvature changes sign from one arc to the next: at their
    /// joint, or in the middle of the straights between them (on a closed track, also across s = 0).
    /// These are the paper's inflection points M, N (section 5.4 asks MN > γ_max / c_max).
    pub fn inflection_points(&self) -> Vec<f64> {
        // (sign of curvature, start, end) of each arc; straights carry no sign.
        let turns: Vec<(f64, f64, f64)> = self
            .pieces
            .iter()
            .filter(|p| p.prim.curvature() != 0.0)
            .map(|p| (p.prim.curvature().signum(), p.s0, p.s0 + p.prim.length()))
            .collect();
        let mut points: Vec<f64> = turns
            .windows(2)
            .filter(|w| w[0].0 != w[1].0)
            .map(|w| (w[0].2 + w[1].1) / 2.0)
            .collect();
        if let (true, Some(first), Some(last)) = (self.closed, turns.first(), turns.last()) {
            if first.0 != last.0 {
                points.push(((last.2 + first.1 + self.length) / 2.0).rem_euclid(self.length));
                points.sort_by(f64::total_cmp);
            }
        }
        points
    }

    /// Points of the centre line at most `step_m` apart, from s = 0 to the end (inclusive, so a
    /// closed track's polyline closes), for plots.
    pub fn sample_centre_line(&self, step_m: f64) -> Vec<Vec2> {
        let n = (self.length / step_m.max(1e-6)).ceil().max(1.0) as usize;
        (0..=n)
            .map(|i| self.pose_at(self.length * i as f64 / n as f64).0)
            .collect()
    }

    /// Where the line `origin + t·dir` (`dir` unit) crosses the centre line for `|t| ≤ reach`:
    /// every such `t`, unsorted, skipping pieces whose bounding box misses that segment.
    pub fn centre_crossings_within(&self, origin: Vec2, dir: Vec2, reach: f64, out: &mut Vec<f64>) {
        out.clear();
        let (a, b) = (origin - dir * reach, origin + dir * reach);
        let (lo, hi) = (a.inf(&b), a.sup(&b));
        for piece in self.pieces_near(lo, hi, 0.0) {
            piece.prim.centre_crossings(origin, dir, |t| {
                if t.abs() <= reach {
                    out.push(t)
                }
            });
        }
    }

    /// The part of the segment `origin + t·dir`, `t ∈ [−reach, reach]`, that the painted line
    /// (the band of half-width `half_width` around the centre line) covers, as the middle of the
    /// covered stretch nearest `t = 0`: what a perfect line detector on that row measures. `None`
    /// when the line covers none of it. Abutting stretches of consecutive pieces are one stretch.
    pub fn covered_middle_within(
        &self,
        origin: Vec2,
        dir: Vec2,
        reach: f64,
        half_width: f64,
        stretches: &mut Vec<(f64, f64)>,
    ) -> Option<f64> {
        stretches.clear();
        let (a, b) = (origin - dir * reach, origin + dir * reach);
        let (lo, hi) = (a.inf(&b), a.sup(&b));
        for piece in self.pieces_near(lo, hi, half_width) {
            piece
                .prim
                .band_intervals(origin, dir, half_width, |t0, t1| {
                    let (t0, t1) = (t0.max(-reach), t1.min(reach));
                    if t0 < t1 {
                        stretches.push((t0, t1));
                    }
                });
        }
        stretches.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut best: Option<f64> = None;
        let mut keep = |t0: f64, t1: f64| {
            let mid = (t0 + t1) / 2.0;
            if best.is_none_or(|m| mid.abs() < m.abs()) {
                best = Some(mid);
            }
        };
        let mut run: Option<(f64, f64)> = None;
        for &(t0, t1) in stretches.iter() {
            run = match run {
                Some((r0, r1)) if t0 <= r1 + 1e-9 => Some((r0, r1.max(t1))),
                Some((r0, r1)) => {
                    keep(r0, r1);
                    Some((t0, t1))
                }
                None => Some((t0, t1)),
            };
        }
        if let Some((r0, r1)) = run {
            keep(r0, r1);
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_covered_stretch_across_a_joint_is_one_stretch() {
        let piece = |x: f64| Primitive::Line {
            start: Vec2::new(x, 0.0),
            dir: Vec2::x(),
            length: 1.0,
        };
        let track = Track::new(vec![piece(0.0), piece(1.0)], false).unwrap();
        let mut scratch = Vec::new();
        // Along the line over the joint at x = 1: one stretch [-0.3, 0.3], not two halves.
        let mid =
            track.covered_middle_within(Vec2::new(1.0, 0.0), Vec2::x(), 0.3, 0.01, &mut scratch);
        assert!((mid.unwrap() - 0.0).abs() < 1e-12, "{mid:?}");
        // Across it, half in reach: the middle of the part within reach.
        let across =
            track.covered_middle_within(Vec2::new(0.5, 0.305), -Vec2::y(), 0.3, 0.01, &mut scratch);
        assert!((across.unwrap() - 0.2975).abs() < 1e-12, "{across:?}");
        let beyond =
            track.covered_middle_within(Vec2::new(0.5, 0.32), -Vec2::y(), 0.3, 0.01, &mut scratch);
        assert_eq!(beyond, None);
    }

    #[test]
    fn joints_that_do_not_meet_name_the_segment() {
        let a = Primitive::Line {
            start: Vec2::zeros(),
            dir: Vec2::x(),
            length: 1.0,
        };
        let b = Primitive::Line {
            start: Vec2::new(1.0, 0.1),
            dir: Vec2::x(),
            length: 1.0,
        };
        let e = Track::new(vec![a, b], false).unwrap_err();
        assert_eq!(e.field, "track.segments[1]");
    }

    #[test]
    fn projection_on_a_circle_gives_arc_length_and_inside_is_left() {
        let circle = Primitive::Arc {
            centre: Vec2::zeros(),
            radius: 1.0,
            start_angle: -std::f64::consts::FRAC_PI_2,
            sweep: std::f64::consts::TAU,
        };
        let t = Track::new(vec![circle], true).unwrap();
        assert_eq!(t.pieces().len(), 4);
        let pr = t.project(Vec2::new(0.9, 0.0));
        assert!((pr.s - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((pr.signed_distance - 0.1).abs() < 1e-12);
        assert!((pr.curvature - 1.0).abs() < 1e-12);
        let (p, h, _) = t.pose_at(std::f64::consts::PI);
        assert!(
            (p - Vec2::new(0.0, 1.0)).norm() < 1e-12 && (h - std::f64::consts::PI).abs() < 1e-12
        );
    }
}
