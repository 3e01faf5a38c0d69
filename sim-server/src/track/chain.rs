//! Two ways of writing a G1 chain of straights and arcs, shared by the built-in, random and file
//! tracks: a turtle (lengths and turn angles from a start pose) and a filleted polygon (corners
//! replaced by tangent arcs). A filleted closed polygon closes exactly by construction, because
//! every piece is computed from the polygon's vertices rather than by accumulating turns.

use super::geometry::{cross, unit, Primitive, Vec2};
use std::f64::consts::FRAC_PI_2;

/// Pieces shorter than this are dropped when filleting (their neighbours already meet).
const NEGLIGIBLE_LENGTH: f64 = 1e-9;

/// Appends straights and arcs one after the other, each starting at the previous one's end pose.
pub struct Turtle {
    position: Vec2,
    heading: f64,
    primitives: Vec<Primitive>,
}

impl Turtle {
    pub fn new(position: Vec2, heading: f64) -> Self {
        Self {
            position,
            heading,
            primitives: Vec::new(),
        }
    }

    pub fn straight(&mut self, length: f64) -> &mut Self {
        self.push(Primitive::Line {
            start: self.position,
            dir: unit(self.heading),
            length,
        })
    }

    /// An arc of `radius` turning by `angle` radians (positive turns left).
    pub fn arc(&mut self, radius: f64, angle: f64) -> &mut Self {
        let side = if angle >= 0.0 { 1.0 } else { -1.0 };
        let centre = self.position + unit(self.heading + side * FRAC_PI_2) * radius;
        self.push(Primitive::Arc {
            centre,
            radius,
            start_angle: self.heading - side * FRAC_PI_2,
            sweep: angle,
        })
    }

    /// Where the next piece would start, and its heading.
    pub fn pose(&self) -> (Vec2, f64) {
        (self.position, self.heading)
    }

    pub fn into_primitives(self) -> Vec<Primitive> {
        self.primitives
    }

    fn push(&mut self, prim: Primitive) -> &mut Self {
        (self.position, self.heading) = prim.end_pose();
        self.primitives.push(prim);
        self
    }
}

/// The signed turn (rad, positive left, in (−π, π)) from direction `a` to direction `b`.
pub fn turn_angle(a: Vec2, b: Vec2) -> f64 {
    cross(a, b).atan2(a.dot(&b))
}

/// One corner of a polygon rounded by a tangent arc.
#[derive(Clone, Copy, Debug)]
struct Fillet {
    /// Where the arc leaves the incoming edge and where it joins the outgoing one.
    enter: Vec2,
    exit: Vec2,
    arc: Option<Primitive>,
}

/// Rounds the corner at `vertex` between unit directions `d_in` and `d_out` with an arc of `radius`.
fn fillet(vertex: Vec2, d_in: Vec2, d_out: Vec2, radius: f64) -> Fillet {
    let turn = turn_angle(d_in, d_out);
    if turn.abs() < 1e-12 {
        return Fillet {
            enter: vertex,
            exit: vertex,
            arc: None,
        };
    }
    let reach = tangent_length(radius, turn);
    let enter = vertex - d_in * reach;
    let side = turn.signum();
    let normal_in = Vec2::new(-d_in.y, d_in.x) * side;
    let centre = enter + normal_in * radius;
    let start = enter - centre;
    let arc = Primitive::Arc {
        centre,
        radius,
        start_angle: start.y.atan2(start.x),
        sweep: turn,
    };
    Fillet {
        enter,
        exit: vertex + d_out * reach,
        arc: Some(arc),
    }
}

/// How far from the corner a fillet of `radius` touches each edge, for a corner turning by `turn`.
pub fn tangent_length(radius: f64, turn: f64) -> f64 {
    radius * (turn.abs() / 2.0).tan()
}

/// Why a polygon cannot be filleted.
#[derive(Clone, Debug, PartialEq)]
pub enum FilletError {
    /// Vertex `vertex` repeats the previous vertex.
    RepeatedVertex { vertex: usize },
    /// The path turns straight back at `vertex`.
    Reversal { vertex: usize },
    /// The fillet at `vertex` overlaps a neighbour's (or runs past an open end); `largest_radius`
    /// is the largest that fits there when every corner uses the same radius.
    DoesNotFit { vertex: usize, largest_radius: f64 },
}

/// The unit direction of each edge `i → i+1` (cyclic when `closed`) and its length.
fn edges(vertices: &[Vec2], closed: bool) -> Result<Vec<(Vec2, f64)>, FilletError> {
    let n = vertices.len();
    let count = if closed { n } else { n - 1 };
    (0..count)
        .map(|i| {
            let d = vertices[(i + 1) % n] - vertices[i];
            let len = d.norm();
            if len < NEGLIGIBLE_LENGTH {
                Err(FilletError::RepeatedVertex {
                    vertex: (i + 1) % n,
                })
            } else {
                Ok((d / len, len))
            }
        })
        .collect()
}

/// Replaces the corners of a polygon by tangent arcs, `radii[i]` at vertex `i` (every vertex when
/// `closed`, the interior ones otherwise; the end radii of an open polyline are ignored).
/// An open chain runs from the first vertex to the last; a closed one starts and ends in the middle
/// of the straight part of edge 0 → 1, so that a robot placed at `s = 0` starts on a straight when
/// that edge has one.
pub fn fillet_polygon(
    vertices: &[Vec2],
    radii: &[f64],
    closed: bool,
) -> Result<Vec<Primitive>, FilletError> {
    let n = vertices.len();
    assert!(
        n >= 2 && radii.len() == n,
        "fillet_polygon needs ≥ 2 vertices and one radius per vertex"
    );
    let edges = edges(vertices, closed)?;
    let is_corner = |i: usize| closed || (i > 0 && i + 1 < n);
    let turns: Vec<f64> = (0..n)
        .map(|i| {
            if is_corner(i) {
                turn_angle(
                    edges[(i + edges.len() - 1) % edges.len()].0,
                    edges[i % edges.len()].0,
                )
            } else {
                0.0
            }
        })
        .collect();
    if let Some(vertex) =
        (0..n).find(|&i| is_corner(i) && turns[i].abs() > std::f64::consts::PI - 1e-9)
    {
        return Err(FilletError::Reversal { vertex });
    }
    let reach = |i: usize| {
        if is_corner(i) {
            tangent_length(radii[i], turns[i])
        } else {
            0.0
        }
    };
    for i in (0..n).filter(|&i| is_corner(i)) {
        let mut largest = f64::INFINITY;
        let mut fits = true;
        for (edge, other) in [((i + n - 1) % n, (i + n - 1) % n), (i, (i + 1) % n)] {
            if edge >= edges.len() {
                continue;
            }
            let length = edges[edge].1;
            let tan_here = (turns[i].abs() / 2.0).tan();
            let tan_other = if is_corner(other) {
                (turns[other].abs() / 2.0).tan()
            } else {
                0.0
            };
            largest = largest.min(length / (tan_here + tan_other));
            fits &= reach(i) + reach(other) <= length + NEGLIGIBLE_LENGTH;
        }
        if !fits {
            return Err(FilletError::DoesNotFit {
                vertex: i,
                largest_radius: largest,
            });
        }
    }
    let fillets: Vec<Fillet> = (0..n)
        .map(|i| {
            if is_corner(i) {
                fillet(
                    vertices[i],
                    edges[(i + edges.len() - 1) % edges.len()].0,
                    edges[i % edges.len()].0,
                    radii[i],
                )
            } else {
                Fillet {
                    enter: vertices[i],
                    exit: vertices[i],
                    arc: None,
                }
            }
        })
        .collect();
    let mut out = Vec::new();
    fn straight(from: Vec2, to: Vec2, dir: Vec2, out: &mut Vec<Primitive>) {
        let length = (to - from).dot(&dir);
        if length > NEGLIGIBLE_LENGTH {
            out.push(Primitive::Line {
                start: from,
                dir,
                length,
            });
        }
    }
    if closed {
        let (dir0, _) = edges[0];
        let middle = (fillets[0].exit + fillets[1].enter) / 2.0;
        straight(middle, fillets[1].enter, dir0, &mut out);
        for k in 1..=n {
            let (i, next) = (k % n, (k + 1) % n);
            out.extend(fillets[i].arc);
            let to = if next == 1 {
                middle
            } else {
                fillets[next].enter
            };
            straight(fillets[i].exit, to, edges[i].0, &mut out);
        }
    } else {
        for i in 0..n - 1 {
            out.extend(fillets[i].arc);
            straight(fillets[i].exit, fillets[i + 1].enter, edges[i].0, &mut out);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::Track;
    use std::f64::consts::PI;

    #[test]
    fn turtle_arcs_turn_the_way_their_sign_says() {
        let mut t = Turtle::new(Vec2::zeros(), 0.0);
        t.straight(1.0).arc(0.5, FRAC_PI_2);
        let (p, h) = t.pose();
        assert!(
            (p - Vec2::new(1.5, 0.5)).norm() < 1e-12 && (h - FRAC_PI_2).abs() < 1e-12,
            "{p:?} {h}"
        );
        t.arc(0.5, -FRAC_PI_2);
        let (p, h) = t.pose();
        assert!(
            (p - Vec2::new(2.0, 1.0)).norm() < 1e-12 && h.abs() < 1e-12,
            "{p:?} {h}"
        );
        Track::new(t.into_primitives(), false).unwrap();
    }

    #[test]
    fn filleted_square_closes_and_has_the_expected_length() {
        let square = [
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(2.0, 2.0),
            Vec2::new(0.0, 2.0),
        ];
        let prims = fillet_polygon(&square, &[0.5; 4], true).unwrap();
        let track = Track::new(prims, true).unwrap();
        assert!((track.length() - (8.0 - 4.0 * 1.0 + 2.0 * PI * 0.5)).abs() < 1e-12);
        let (p, h, _) = track.pose_at(0.0);
        assert!(
            (p - Vec2::new(1.0, 0.0)).norm() < 1e-12 && h.abs() < 1e-12,
            "starts mid-straight: {p:?}"
        );
    }

    #[test]
    fn a_fillet_too_big_for_its_edges_names_the_vertex_and_the_radius_that_fits() {
        let zigzag = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(2.0, 1.0),
        ];
        let err = fillet_polygon(&zigzag, &[0.6; 4], false).unwrap_err();
        let FilletError::DoesNotFit {
            vertex,
            largest_radius,
        } = err
        else {
            panic!("{err:?}")
        };
        assert_eq!(vertex, 1);
        assert!((largest_radius - 0.5).abs() < 1e-12, "{largest_radius}");
        assert!(fillet_polygon(&zigzag, &[0.5; 4], false).is_ok());
    }

    #[test]
    fn a_polyline_that_turns_straight_back_is_refused_at_that_vertex() {
        let back = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.5, 0.0),
        ];
        assert_eq!(
            fillet_polygon(&back, &[0.1; 3], false).unwrap_err(),
            FilletError::Reversal { vertex: 1 }
        );
    }
}
