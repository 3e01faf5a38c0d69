//! Track primitives (straight segments and circular arcs) and the exact queries the simulator
//! needs from them: nearest point, signed distance, and where a ground line crosses the painted band.
//!
//! Arcs are split into pieces of at most a quarter turn when a track is built, so that the
//! angular sector of every arc is a convex wedge (the intersection of two half-planes).

use nalgebra::Vector2;

pub type Vec2 = Vector2<f64>;

#[inline]
pub fn cross(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

#[inline]
pub fn unit(angle: f64) -> Vec2 {
    let (s, c) = angle.sin_cos();
    Vec2::new(c, s)
}

/// One piece of centre line, travelled from its start to its end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Primitive {
    /// From `start` along the unit vector `dir` for `length` metres.
    Line { start: Vec2, dir: Vec2, length: f64 },
    /// Points `centre + radius·(cos φ, sin φ)` for φ from `start_angle` to `start_angle + sweep`;
    /// `sweep > 0` turns left (anticlockwise).
    Arc {
        centre: Vec2,
        radius: f64,
        start_angle: f64,
        sweep: f64,
    },
}

/// Nearest point of a primitive to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Foot {
    /// Arc length from the primitive's start to the foot, in `[0, length]`.
    pub along: f64,
    /// Distance from the query point to the foot (≥ 0).
    pub distance: f64,
    /// Signed distance, positive when the point is left of the travel direction.
    pub signed: f64,
}

impl Primitive {
    pub fn length(&self) -> f64 {
        match *self {
            Primitive::Line { length, .. } => length,
            Primitive::Arc { radius, sweep, .. } => radius * sweep.abs(),
        }
    }

    /// Signed curvature (1/m, positive turning left).
    pub fn curvature(&self) -> f64 {
        match *self {
            Primitive::Line { .. } => 0.0,
            Primitive::Arc { radius, sweep, .. } => sweep.signum() / radius,
        }
    }

    /// Point and heading (rad) at arc length `along` from the start.
    pub fn pose_at(&self, along: f64) -> (Vec2, f64) {
        match *self {
            Primitive::Line { start, dir, .. } => (start + dir * along, dir.y.atan2(dir.x)),
            Primitive::Arc {
                centre,
                radius,
                start_angle,
                sweep,
            } => {
                let phi = start_angle + sweep.signum() * along / radius;
                let heading = phi + sweep.signum() * std::f64::consts::FRAC_PI_2;
                (centre + unit(phi) * radius, heading)
            }
        }
    }

    pub fn start_pose(&self) -> (Vec2, f64) {
        self.pose_at(0.0)
    }

    pub fn end_pose(&self) -> (Vec2, f64) {
        self.pose_at(self.length())
    }

    /// Split an arc into pieces of at most a quarter turn (lines are returned unchanged).
    pub fn split_quarter_turns(self) -> Vec<Primitive> {
        match self {
            Primitive::Line { .. } => vec![self],
            Primitive::Arc {
                centre,
                radius,
                start_angle,
                sweep,
            } => {
                let n = (sweep.abs() / std::f64::consts::FRAC_PI_2 - 1e-9)
                    .ceil()
                    .max(1.0) as usize;
                let step = sweep / n as f64;
                (0..n)
                    .map(|i| Primitive::Arc {
                        centre,
                        radius,
                        start_angle: start_angle + step * i as f64,
                        sweep: step,
                    })
                    .collect()
            }
        }
    }

    /// Nearest point to `p`.
    pub fn foot(&self, p: Vec2) -> Foot {
        match *self {
            Primitive::Line { start, dir, length } => {
                let rel = p - start;
                let along = rel.dot(&dir).clamp(0.0, length);
                let off = p - (start + dir * along);
                let distance = off.norm();
                let side = cross(dir, off);
                Foot {
                    along,
                    distance,
                    signed: if side >= 0.0 { distance } else { -distance },
                }
            }
            Primitive::Arc {
                centre,
                radius,
                start_angle,
                sweep,
            } => {
                let rel = p - centre;
                let phi = rel.y.atan2(rel.x);
                // Angle of p measured from the start, in the travel direction, in [-π, π) around the middle.
                let mid = sweep / 2.0;
                let mut a = (phi - start_angle) * sweep.signum();
                let half = mid.abs();
                a = wrap_pi(a - half) + half;
                let a = a.clamp(0.0, sweep.abs());
                let along = a * radius;
                let (foot, heading) = self.pose_at(along);
                let off = p - foot;
                let distance = off.norm();
                let side = cross(unit(heading), off);
                Foot {
                    along,
                    distance,
                    signed: if side >= 0.0 { distance } else { -distance },
                }
            }
        }
    }

    /// The parameters `t` at which the line `origin + t·dir` (`dir` a unit vector) lies inside the
    /// band of half-width `half_width` around this primitive; up to two intervals, passed to `emit`.
    #[inline]
    pub fn band_intervals(
        &self,
        origin: Vec2,
        dir: Vec2,
        half_width: f64,
        emit: impl FnMut(f64, f64),
    ) {
        Band::new(self, half_width).intervals(origin, dir, emit)
    }

    /// Parameters `t` where the line `origin + t·dir` crosses this piece of centre line
    /// (half-open at the end, so a crossing at a joint is reported once).
    pub fn centre_crossings(&self, origin: Vec2, dir: Vec2, mut emit: impl FnMut(f64)) {
        match *self {
            Primitive::Line {
                start,
                dir: tangent,
                length,
            } => {
                let normal = Vec2::new(-tangent.y, tangent.x);
                let rel = origin - start;
                let dn = dir.dot(&normal);
                if dn.abs() < 1e-15 {
                    return;
                }
                let t = -rel.dot(&normal) / dn;
                let along = rel.dot(&tangent) + t * dir.dot(&tangent);
                if (0.0..length).contains(&along) {
                    emit(t);
                }
            }
            Primitive::Arc {
                centre,
                radius,
                start_angle,
                sweep,
            } => {
                let rel = origin - centre;
                let b = dir.dot(&rel);
                let disc = b * b - (rel.norm_squared() - radius * radius);
                if disc < 0.0 {
                    return;
                }
                let q = disc.sqrt();
                for t in [-b - q, -b + q] {
                    let p = rel + dir * t;
                    let phi = p.y.atan2(p.x);
                    let a = wrap_2pi((phi - start_angle) * sweep.signum());
                    if a < sweep.abs() {
                        emit(t);
                    }
                }
            }
        }
    }

    /// Axis-aligned bounding box of the band of half-width `half_width`: (min, max).
    pub fn bounding_box(&self, half_width: f64) -> (Vec2, Vec2) {
        let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        let mut add = |p: Vec2| {
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        };
        add(self.start_pose().0);
        add(self.end_pose().0);
        if let Primitive::Arc {
            centre,
            radius,
            start_angle,
            sweep,
        } = *self
        {
            for k in 0..4 {
                let axis = k as f64 * std::f64::consts::FRAC_PI_2;
                if wrap_2pi((axis - start_angle) * sweep.signum()) <= sweep.abs() {
                    add(centre + unit(axis) * radius);
                }
            }
        }
        let m = Vec2::new(half_width, half_width);
        (lo - m, hi + m)
    }
}

/// The painted band around one primitive, with everything that does not depend on the query
/// line computed once (the renderer queries the same band on hundreds of scanlines per frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Band {
    /// Rectangle: along-track coordinate in [0, length], normal coordinate in [−hw, hw].
    Rect {
        start: Vec2,
        tangent: Vec2,
        normal: Vec2,
        length: f64,
        half_width: f64,
    },
    /// Annular sector between radii `inner` and `outer`, inside the wedge bounded by the rays
    /// `e_lo` and `e_hi` (less than half a turn apart).
    Sector {
        centre: Vec2,
        inner_sq: f64,
        outer_sq: f64,
        has_hole: bool,
        e_lo: Vec2,
        e_hi: Vec2,
    },
}

/// The unit rays bounding an arc's angular sector, lower angle first (unused for a line).
pub type WedgeRays = (Vec2, Vec2);

impl Primitive {
    /// See [`WedgeRays`]: two `sin_cos` per arc, so a track computes them once per piece.
    pub fn wedge_rays(&self) -> WedgeRays {
        match *self {
            Primitive::Line { .. } => (Vec2::zeros(), Vec2::zeros()),
            Primitive::Arc {
                start_angle, sweep, ..
            } => {
                let (a_lo, a_hi) = if sweep >= 0.0 {
                    (start_angle, start_angle + sweep)
                } else {
                    (start_angle + sweep, start_angle)
                };
                (unit(a_lo), unit(a_hi))
            }
        }
    }
}

impl Band {
    pub fn new(prim: &Primitive, half_width: f64) -> Band {
        Band::with_rays(prim, half_width, prim.wedge_rays())
    }

    /// [`Band::new`] with the arc's wedge rays already computed (`Piece::rays`).
    pub fn with_rays(prim: &Primitive, half_width: f64, (e_lo, e_hi): WedgeRays) -> Band {
        match *prim {
            Primitive::Line { start, dir, length } => Band::Rect {
                start,
                tangent: dir,
                normal: Vec2::new(-dir.y, dir.x),
                length,
                half_width,
            },
            Primitive::Arc { centre, radius, .. } => {
                let inner = (radius - half_width).max(0.0);
                Band::Sector {
                    centre,
                    inner_sq: inner * inner,
                    outer_sq: (radius + half_width).powi(2),
                    has_hole: radius > half_width,
                    e_lo,
                    e_hi,
                }
            }
        }
    }

    /// See [`Primitive::band_intervals`].
    #[inline]
    pub fn intervals(&self, origin: Vec2, dir: Vec2, emit: impl FnMut(f64, f64)) {
        self.along(dir).intervals(origin, emit)
    }

    /// The band prepared for query lines of direction `dir` (unit): a frame's scanlines are all
    /// parallel, so the slab divisions are done once per frame instead of once per scanline.
    #[inline]
    pub fn along(&self, dir: Vec2) -> BandAlong {
        let (s1, s2) = match *self {
            Band::Rect {
                tangent, normal, ..
            } => (Slope::new(dir.dot(&tangent)), Slope::new(dir.dot(&normal))),
            Band::Sector { e_lo, e_hi, .. } => {
                (Slope::new(cross(e_lo, dir)), Slope::new(cross(e_hi, dir)))
            }
        };
        BandAlong {
            band: *self,
            dir,
            s1,
            s2,
        }
    }
}

/// A band and a query direction: see [`Band::along`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BandAlong {
    band: Band,
    dir: Vec2,
    s1: Slope,
    s2: Slope,
}

/// The rate of change of a slab coordinate along the query line, with its reciprocal (0 when parallel).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Slope {
    inv: f64,
}

impl Slope {
    fn new(b: f64) -> Slope {
        Slope {
            inv: if b.abs() < 1e-300 { 0.0 } else { 1.0 / b },
        }
    }
}

/// Clip `[lo, hi]` to the `t` where `a + t·b ∈ [min, max]`, with `b` given by its reciprocal; false if empty.
#[inline]
fn slab_with(a: f64, slope: Slope, min: f64, max: f64, lo: &mut f64, hi: &mut f64) -> bool {
    if slope.inv == 0.0 {
        return a >= min && a <= max;
    }
    let (mut t0, mut t1) = ((min - a) * slope.inv, (max - a) * slope.inv);
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    *lo = lo.max(t0);
    *hi = hi.min(t1);
    *lo < *hi
}

impl BandAlong {
    /// The parameters `t` at which `origin + t·dir` lies inside the band: up to two intervals.
    #[inline]
    pub fn intervals(&self, origin: Vec2, mut emit: impl FnMut(f64, f64)) {
        let dir = self.dir;
        match self.band {
            Band::Rect {
                start,
                tangent,
                normal,
                length,
                half_width,
            } => {
                let rel = origin - start;
                let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
                if slab_with(rel.dot(&tangent), self.s1, 0.0, length, &mut lo, &mut hi)
                    && slab_with(
                        rel.dot(&normal),
                        self.s2,
                        -half_width,
                        half_width,
                        &mut lo,
                        &mut hi,
                    )
                {
                    emit(lo, hi);
                }
            }
            Band::Sector {
                centre,
                inner_sq,
                outer_sq,
                has_hole,
                e_lo,
                e_hi,
            } => {
                let rel = origin - centre;
                let b = dir.dot(&rel);
                let c0 = rel.norm_squared();
                let outer_disc = b * b - (c0 - outer_sq);
                if outer_disc <= 0.0 {
                    return;
                }
                let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
                // The wedge between the two bounding rays: cross(e_lo, q) ≥ 0 and cross(e_hi, q) ≤ 0.
                if !slab_with(
                    cross(e_lo, rel),
                    self.s1,
                    0.0,
                    f64::INFINITY,
                    &mut lo,
                    &mut hi,
                ) || !slab_with(
                    cross(e_hi, rel),
                    self.s2,
                    f64::NEG_INFINITY,
                    0.0,
                    &mut lo,
                    &mut hi,
                ) {
                    return;
                }
                let q = outer_disc.sqrt();
                let (o1, o2) = (-b - q, -b + q);
                let mut clip = |a: f64, b: f64| {
                    let (a, b) = (a.max(lo), b.min(hi));
                    if a < b {
                        emit(a, b);
                    }
                };
                let inner_disc = b * b - (c0 - inner_sq);
                if has_hole && inner_disc > 0.0 {
                    let q = inner_disc.sqrt();
                    clip(o1, -b - q);
                    clip(-b + q, o2);
                } else {
                    clip(o1, o2);
                }
            }
        }
    }
}

/// Wrap to [-π, π).
pub fn wrap_pi(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    a - tau * ((a + std::f64::consts::PI) / tau).floor()
}

/// Wrap to [0, 2π).
pub fn wrap_2pi(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let w = a - tau * (a / tau).floor();
    if w >= tau {
        0.0
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn quarter() -> Primitive {
        Primitive::Arc {
            centre: Vec2::zeros(),
            radius: 1.0,
            start_angle: -FRAC_PI_2,
            sweep: FRAC_PI_2,
        }
    }

    #[test]
    fn line_foot_is_signed_left_positive() {
        let l = Primitive::Line {
            start: Vec2::zeros(),
            dir: Vec2::x(),
            length: 2.0,
        };
        let f = l.foot(Vec2::new(1.0, 0.3));
        assert!((f.along - 1.0).abs() < 1e-12 && (f.signed - 0.3).abs() < 1e-12);
        assert!((l.foot(Vec2::new(1.0, -0.3)).signed + 0.3).abs() < 1e-12);
    }

    #[test]
    fn arc_foot_inside_a_left_turn_is_left() {
        let a = quarter();
        let f = a.foot(Vec2::new(0.9 * (PI / -4.0).cos(), 0.9 * (PI / -4.0).sin()));
        assert!((f.signed - 0.1).abs() < 1e-12, "{f:?}");
        assert!((f.along - PI / 4.0).abs() < 1e-12);
        let right_turn = Primitive::Arc {
            centre: Vec2::zeros(),
            radius: 1.0,
            start_angle: FRAC_PI_2,
            sweep: -FRAC_PI_2,
        };
        assert!(
            (right_turn.foot(Vec2::new(0.5, 0.5)).signed + (1.0 - 0.5f64.hypot(0.5))).abs() < 1e-12
        );
    }

    #[test]
    fn band_of_an_arc_crossed_once_gives_one_interval() {
        // A horizontal line just below the centre crosses the quarter arc (from -90° to 0°) once, at x ≈ 1.
        let a = quarter();
        let mut got = vec![];
        a.band_intervals(Vec2::new(-2.0, -0.2), Vec2::x(), 0.01, |t0, t1| {
            got.push((t0, t1))
        });
        assert_eq!(got.len(), 1, "{got:?}");
        let x_mid = -2.0 + (got[0].0 + got[0].1) / 2.0;
        assert!((x_mid - (1.0f64 - 0.04).sqrt()).abs() < 1e-3);
        // A vertical line at x = 0.3, going down, crosses the band once below the centre: the wedge
        // clips the upper half of the circle.
        let mut got = vec![];
        a.band_intervals(Vec2::new(0.3, 2.0), -Vec2::y(), 0.05, |t0, t1| {
            got.push((t0, t1))
        });
        assert_eq!(got.len(), 1, "{got:?}");
        let (y_in, y_out) = (
            (0.95f64 * 0.95 - 0.09).sqrt(),
            (1.05f64 * 1.05 - 0.09).sqrt(),
        );
        assert!(
            (got[0].0 - (2.0 + y_in)).abs() < 1e-9 && (got[0].1 - (2.0 + y_out)).abs() < 1e-9,
            "{got:?}"
        );
    }

    #[test]
    fn band_of_an_arc_seen_along_a_chord_gives_two_intervals() {
        // The chord through the arc's points at -80° and -10° enters the band near the first and
        // leaves it near the second: two intervals, each around its crossing of the centre line.
        let a = quarter();
        let at = |deg: f64| Vec2::new(deg.to_radians().cos(), deg.to_radians().sin());
        let (p, q) = (at(-80.0), at(-10.0));
        let dir = (q - p).normalize();
        let origin = p - dir;
        let mut got = vec![];
        a.band_intervals(origin, dir, 0.01, |t0, t1| got.push((t0, t1)));
        assert_eq!(got.len(), 2, "{got:?}");
        let chord = (q - p).norm();
        for ((t0, t1), crossing) in got.iter().zip([1.0, 1.0 + chord]) {
            assert!(
                t0 < t1 && ((t0 + t1) / 2.0 - crossing).abs() < 1e-3,
                "{got:?} vs {crossing}"
            );
        }
        // Both intervals are bounded by the band's edges: from the circle of radius 1.01 (outside)
        // to 0.99 at the first crossing, the reverse at the second.
        let radius = |t: f64| (origin + dir * t).norm();
        assert!((radius(got[0].0) - 1.01).abs() < 1e-9 && (radius(got[0].1) - 0.99).abs() < 1e-9);
        assert!((radius(got[1].0) - 0.99).abs() < 1e-9 && (radius(got[1].1) - 1.01).abs() < 1e-9);
    }

    #[test]
    fn centre_crossings_match_band_midpoints_for_a_line() {
        let l = Primitive::Line {
            start: Vec2::new(0.0, 1.0),
            dir: unit(0.3),
            length: 5.0,
        };
        let (mut c, mut b) = (vec![], vec![]);
        l.centre_crossings(Vec2::new(1.0, -3.0), Vec2::y(), |t| c.push(t));
        l.band_intervals(Vec2::new(1.0, -3.0), Vec2::y(), 0.01, |t0, t1| {
            b.push((t0 + t1) / 2.0)
        });
        assert_eq!(c.len(), 1);
        assert!((c[0] - b[0]).abs() < 1e-12);
    }

    #[test]
    fn split_keeps_length_and_bounding_box_holds_the_arc() {
        let a = Primitive::Arc {
            centre: Vec2::new(1.0, 1.0),
            radius: 0.5,
            start_angle: 0.0,
            sweep: 1.5 * PI,
        };
        let parts = a.split_quarter_turns();
        assert_eq!(parts.len(), 3);
        let total: f64 = parts.iter().map(Primitive::length).sum();
        assert!((total - a.length()).abs() < 1e-12);
        let (lo, hi) = a.bounding_box(0.0);
        assert!(
            (lo - Vec2::new(0.5, 0.5)).norm() < 1e-12 && (hi - Vec2::new(1.5, 1.5)).norm() < 1e-12
        );
    }
}
