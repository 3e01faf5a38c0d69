//! The painted marks of a randomized episode: the line with worn gaps, lines crossing it (and
//! junction stubs), parallel distractor lines and white patches (paper sheets, tape strips).
//! Each is a band of a straight or arc primitive, rendered by the renderer's exact band path.

use crate::render::Mark;
use crate::track::geometry::{Band, Primitive};
use crate::track::{Track, Vec2};
use protocol::randomization::ResolvedLine;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// At most this many marks of one kind per episode (a long track at a high rate).
const MAX_PER_KIND: usize = 2000;

/// Where the marks of one episode lie, and how many of each kind there are.
#[derive(Clone, Debug, Default)]
pub struct Marks {
    /// The line (minus its gaps), the crossing lines and the distractors: painted with the line's paint.
    pub paint: Vec<Mark>,
    /// Paper sheets and tape strips (their own, brighter, paint).
    pub patches: Vec<Mark>,
    /// Glare spots: centre (world frame), radius (m), strength (0..1 of the way to white).
    pub glares: Vec<(Vec2, f64, f64)>,
    pub gaps: usize,
    pub crossings: usize,
    pub distractors: usize,
}

fn mark(prim: &Primitive, half_width: f64) -> Mark {
    let (lo, hi) = prim.bounding_box(half_width);
    Mark {
        band: Band::new(prim, half_width),
        lo,
        hi,
    }
}

/// Arc lengths of a Poisson process of `rate` per metre on `[0, length)`.
pub fn poisson_positions(rng: &mut ChaCha8Rng, rate: f64, length: f64) -> Vec<f64> {
    let mut out = Vec::new();
    if rate <= 0.0 {
        return out;
    }
    let mut s = 0.0;
    while out.len() < MAX_PER_KIND {
        s += -(1.0 - rng.random::<f64>()).ln() / rate;
        if s >= length {
            break;
        }
        out.push(s);
    }
    out
}

/// Uniform in `[lo, hi]`.
pub fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// The part `[a, b]` (arc length from its start) of a primitive, moved `offset` to its left.
fn sub_primitive(prim: &Primitive, a: f64, b: f64, offset: f64) -> Option<Primitive> {
    match *prim {
        Primitive::Line { start, dir, .. } => {
            let normal = Vec2::new(-dir.y, dir.x);
            Some(Primitive::Line {
                start: start + dir * a + normal * offset,
                dir,
                length: b - a,
            })
        }
        Primitive::Arc {
            centre,
            radius,
            start_angle,
            sweep,
        } => {
            // The centre is on the left of a left turn: moving left shrinks its radius.
            let turn = sweep.signum();
            let r = radius - turn * offset;
            (r > 1e-6).then(|| Primitive::Arc {
                centre,
                radius: r,
                start_angle: start_angle + turn * a / radius,
                sweep: turn * (b - a) / radius,
            })
        }
    }
}

/// The track's centre line between arc lengths `s0 < s1` (wrapping on a closed track, clipped on
/// an open one), moved `offset` to its left, as primitives.
pub fn track_run(track: &Track, s0: f64, s1: f64, offset: f64) -> Vec<Primitive> {
    let length = track.length();
    let mut ranges = vec![];
    if track.is_closed() && s1 > length {
        ranges.push((s0, length));
        ranges.push((0.0, (s1 - length).min(s0)));
    } else {
        ranges.push((s0.max(0.0), s1.min(length)));
    }
    let mut out = vec![];
    for (a, b) in ranges {
        for piece in track.pieces() {
            let (p0, p1) = (piece.s0, piece.s0 + piece.prim.length());
            let (lo, hi) = (a.max(p0), b.min(p1));
            if hi - lo > 1e-9 {
                out.extend(sub_primitive(&piece.prim, lo - p0, hi - p0, offset));
            }
        }
    }
    out
}

impl Marks {
    /// Draws an episode's marks along `track` for a line of half-width `half_width`.
    pub fn draw(
        items: &ResolvedLine,
        track: &Track,
        half_width: f64,
        rng: &mut ChaCha8Rng,
    ) -> Marks {
        let length = track.length();
        let mut marks = Marks::default();
        // The line, minus its worn gaps.
        let mut gaps: Vec<(f64, f64)> = poisson_positions(rng, items.gap_rate_per_m, length)
            .into_iter()
            .map(|s| (s, s + uniform(rng, 0.3, 1.0) * items.gap_length_m))
            .collect();
        gaps.retain(|(a, b)| b > a);
        marks.gaps = gaps.len();
        let mut from = 0.0;
        for &(a, b) in &gaps {
            if a > from {
                marks.paint.extend(
                    track_run(track, from, a, 0.0)
                        .iter()
                        .map(|p| mark(p, half_width)),
                );
            }
            from = from.max(b);
        }
        if from < length {
            marks.paint.extend(
                track_run(track, from, length, 0.0)
                    .iter()
                    .map(|p| mark(p, half_width)),
            );
        }
        // Crossing lines, and junction stubs that start on the line.
        for s in poisson_positions(rng, items.crossing_rate_per_m, length) {
            let (p, heading, _) = track.pose_at(s);
            let angle = heading + uniform(rng, 45f64, 135.0).to_radians();
            let dir = Vec2::new(angle.cos(), angle.sin());
            let len = uniform(rng, 0.3, 0.8);
            let (start, dir, len) = match rng.random_range(0..3u32) {
                0 => (p - dir * (len / 2.0), dir, len),
                1 => (p, dir, len / 2.0),
                _ => (p, -dir, len / 2.0),
            };
            marks.paint.push(mark(
                &Primitive::Line {
                    start,
                    dir,
                    length: len,
                },
                half_width,
            ));
            marks.crossings += 1;
        }
        // Parallel distractor lines beside the line.
        for s in poisson_positions(rng, items.distractor_rate_per_m, length) {
            let run = uniform(rng, 0.3, 1.5);
            let side = if rng.random::<bool>() { 1.0 } else { -1.0 };
            let offset = side * uniform(rng, 0.05, 0.15);
            marks.paint.extend(
                track_run(track, s, s + run, offset)
                    .iter()
                    .map(|p| mark(p, half_width)),
            );
            marks.distractors += 1;
        }
        // White patches near the line: a paper sheet, a tape strip or a glare spot.
        for s in poisson_positions(rng, items.patch_rate_per_m, length) {
            let (p, heading, _) = track.pose_at(s);
            let normal = Vec2::new(-heading.sin(), heading.cos());
            let centre = p + normal * uniform(rng, -0.15, 0.15);
            let angle = uniform(rng, 0.0, std::f64::consts::PI);
            let dir = Vec2::new(angle.cos(), angle.sin());
            let (along, across) = match rng.random_range(0..3u32) {
                0 => (uniform(rng, 0.15, 0.3), uniform(rng, 0.1, 0.21)),
                1 => (uniform(rng, 0.1, 0.4), uniform(rng, 0.02, 0.05)),
                _ => {
                    marks
                        .glares
                        .push((centre, uniform(rng, 0.03, 0.1), uniform(rng, 0.5, 1.0)));
                    continue;
                }
            };
            marks.patches.push(mark(
                &Primitive::Line {
                    start: centre - dir * (along / 2.0),
                    dir,
                    length: along,
                },
                across / 2.0,
            ));
        }
        marks
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn a_run_of_the_track_follows_its_centre_line_at_the_offset() {
        let track = Track::from_spec(
            &"circle:radius=0.8".parse().unwrap(),
            std::path::Path::new("."),
        )
        .unwrap();
        let length = track.length();
        // Across the closing point, 5 cm to the left (inside the anticlockwise circle).
        let run = track_run(&track, length - 0.2, length + 0.3, 0.05);
        let total: f64 = run.iter().map(|p| p.length()).sum();
        assert!((total - 0.5 * 0.75 / 0.8).abs() < 1e-9, "{total}");
        for prim in &run {
            let (p, _) = prim.pose_at(prim.length() / 2.0);
            let proj = track.project(p);
            assert!((proj.signed_distance - 0.05).abs() < 1e-9, "{proj:?}");
        }
    }

    #[test]
    fn gaps_cut_the_painted_line_and_nothing_is_drawn_at_rate_zero() {
        let track = Track::from_spec(
            &"straight:length=10".parse().unwrap(),
            std::path::Path::new("."),
        )
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let off = Marks::draw(&ResolvedLine::default(), &track, 0.01, &mut rng);
        assert_eq!(
            (off.paint.len(), off.patches.len(), off.gaps, off.crossings),
            (1, 0, 0, 0)
        );
        let items = ResolvedLine {
            gap_rate_per_m: 2.0,
            gap_length_m: 0.1,
            ..Default::default()
        };
        let worn = Marks::draw(&items, &track, 0.01, &mut rng);
        assert!(worn.gaps > 5 && worn.paint.len() >= 2, "{} gaps", worn.gaps);
        let painted: f64 = worn
            .paint
            .iter()
            .map(|m| match m.band {
                Band::Rect { length, .. } => length,
                _ => 0.0,
            })
            .sum();
        assert!(
            painted < 10.0 - 0.03 && painted > 10.0 - worn.gaps as f64 * 0.1 - 1e-9,
            "painted {painted} m"
        );
    }
}
