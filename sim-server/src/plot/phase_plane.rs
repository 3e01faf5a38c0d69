//! Fig. 4 of the paper: the phase plane (u, v) of the closed loop on a circle, with the
//! vector field, the constraints, the vision band, the arc where P is on the circle, the
//! inflection transition, the equilibrium and the (numerical) domain of attraction.

use super::frame::{draw_axes, Axes, Chart};
use super::legend::{self, entry, Entry, Swatch};
use super::picture::{blend, px, rgb, write_png, Area, DrawResult};
use crate::analysis::{inflection_jump, CircleAnalysis, Constraint, Domain};
use plotters::prelude::*;
use std::io;
use std::path::Path;

/// Colour of the equilibrium's cross (distinct from everything else on the figure).
pub const EQUILIBRIUM_COLOUR: [u8; 3] = [220, 20, 20];
pub const WIDTH: u32 = 1040;
pub const HEIGHT: u32 = 720;
const DOMAIN: RGBColor = RGBColor(90, 150, 230);
const VISION_DOMAIN: RGBColor = RGBColor(40, 170, 90);
const DOMAIN_ALPHA: f64 = 0.3;
const VISION_ALPHA: f64 = 0.45;
const ARROW: RGBColor = RGBColor(115, 115, 135);
const ARC_GREY: RGBColor = RGBColor(150, 150, 150);
const TRANSITION: RGBColor = RGBColor(90, 90, 90);

/// Samples `u ↦ (u, f(u))` over `[lo, hi]`, keeping points with `v ≥ 0`.
fn curve(lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
    let n = 400;
    (0..=n)
        .map(|i| lo + (hi - lo) * i as f64 / n as f64)
        .map(|u| (u, f(u)))
        .filter(|p| p.1 >= 0.0)
        .collect()
}

fn legend_entries(vision: bool, z_max: bool) -> Vec<Entry> {
    let mut e = vec![entry(
        "domain of attraction",
        blend(DOMAIN, DOMAIN_ALPHA, WHITE),
        Swatch::Patch,
    )];
    if vision {
        e.push(entry(
            "… staying in view",
            blend(
                VISION_DOMAIN,
                VISION_ALPHA,
                blend(DOMAIN, DOMAIN_ALPHA, WHITE),
            ),
            Swatch::Patch,
        ));
    }
    e.push(entry("|u| ≤ 1, v > 0", BLACK, Swatch::Line(2)));
    if z_max {
        e.push(entry("|z| = zₘₐₓ", BLACK, Swatch::Dashed));
    }
    e.push(entry("P on the circle", ARC_GREY, Swatch::Line(2)));
    e.push(entry("inflection transition", TRANSITION, Swatch::Dashed));
    e.push(entry("equilibrium", rgb(EQUILIBRIUM_COLOUR), Swatch::Cross));
    e
}

/// Writes the phase plane. `domain` uses the geometric constraints; `vision` (optional) also
/// keeps the target point in view.
pub fn phase_plane_png(
    path: &Path,
    a: &CircleAnalysis,
    domain: &Domain,
    vision: Option<&Domain>,
) -> io::Result<()> {
    write_png(path, (WIDTH, HEIGHT), |root| {
        draw(root, a, domain, vision).map(|_| ())
    })
}

/// Draws the figure and returns where (in drawing pixels) the equilibrium landed.
fn draw(
    root: &Area<'_>,
    a: &CircleAnalysis,
    domain: &Domain,
    vision: Option<&Domain>,
) -> Result<(i32, i32), Box<dyn std::error::Error>> {
    root.fill(&WHITE)?;
    let area = legend::split_off(
        root,
        &legend_entries(vision.is_some(), a.z_max.is_some()),
        None,
    )?;
    let v_max = domain.grid.v_max;
    let title = format!("Phase plane, σ = {:.3}, ϖ = {:.4}", a.sigma, a.varpi);
    let axes = Axes {
        title: &title,
        x_label: "u = (h + H) / R",
        y_label: "v = r / R",
        x: (-1.1, 1.1),
        y: (-0.04 * v_max, v_max),
        equal_aspect: false,
    };
    let mut chart = draw_axes(&area, &axes)?;
    draw_domains(&mut chart, domain, vision)?;
    draw_field(root, &chart, a, v_max)?;

    let solid = |c: RGBColor| c.stroke_width(px(2));
    let dashed = |chart: &mut Chart<'_>, points: Vec<(f64, f64)>, c: RGBColor| {
        chart
            .draw_series(DashedLineSeries::new(points, px(9), px(6), solid(c)))
            .map(|_| ())
    };
    let edges = [
        (-1.0, v_max * 2.0),
        (-1.0, 0.0),
        (1.0, 0.0),
        (1.0, v_max * 2.0),
    ];
    chart.draw_series(LineSeries::new(edges, solid(BLACK)))?;
    if let Some(z) = a.z_max {
        for sign in [1.0, -1.0] {
            dashed(
                &mut chart,
                curve(-1.0, 1.0, |u| (1.0 - u * u).sqrt() + sign * z),
                BLACK,
            )?;
        }
    }
    let on_circle = curve(a.sigma - 1.0, 1.0, |u| {
        (1.0 - (u - a.sigma).powi(2)).max(0.0).sqrt()
    });
    chart.draw_series(LineSeries::new(on_circle, solid(ARC_GREY)))?;
    let (transition, _) = a.trajectory(inflection_jump(a.equilibrium()), Constraint::Geometry);
    dashed(&mut chart, transition, TRANSITION)?;

    let eq = a.equilibrium();
    chart.draw_series(std::iter::once(Cross::new(
        eq,
        px(8) as i32,
        rgb(EQUILIBRIUM_COLOUR).stroke_width(px(3)),
    )))?;
    Ok(chart.backend_coord(&eq))
}

/// The domains as cells of their grid, opaque colours pre-blended on white (the vision domain
/// over the geometric one), so that abutting cells never overlap darker.
fn draw_domains(chart: &mut Chart<'_>, domain: &Domain, vision: Option<&Domain>) -> DrawResult {
    let g = domain.grid;
    let (du, dv) = (2.0 / g.nu as f64, g.v_max / g.nv as f64);
    let outer = blend(DOMAIN, DOMAIN_ALPHA, WHITE);
    let cells = (0..g.nu)
        .flat_map(|i| (0..g.nv).map(move |j| (i, j)))
        .filter_map(|(i, j)| {
            let (u, v) = g.cell_centre(i, j);
            let base = if domain.contains(u, v) { outer } else { WHITE };
            let colour = if vision.is_some_and(|d| d.contains(u, v)) {
                blend(VISION_DOMAIN, VISION_ALPHA, base)
            } else {
                base
            };
            (colour != WHITE).then(|| {
                Rectangle::new(
                    [(u - du / 2.0, v - dv / 2.0), (u + du / 2.0, v + dv / 2.0)],
                    colour.filled(),
                )
            })
        });
    chart.draw_series(cells)?;
    Ok(())
}

/// The vector field as arrows of one length along the field's direction on a 22 × 18 grid:
/// they show where the state goes, whatever the speed.
fn draw_field(root: &Area<'_>, chart: &Chart<'_>, a: &CircleAnalysis, v_max: f64) -> DrawResult {
    let (nu, nv) = (22, 18);
    let length = px(16) as f64;
    // Pixels per data unit on each axis (y down), measured over the whole plot for precision.
    let (o, e) = (
        chart.backend_coord(&(-1.0, 0.0)),
        chart.backend_coord(&(1.0, v_max)),
    );
    let scale = ((e.0 - o.0) as f64 / 2.0, (e.1 - o.1) as f64 / v_max);
    for i in 0..nu {
        for j in 0..nv {
            let (u, v) = (
                -1.0 + (i as f64 + 0.5) * 2.0 / nu as f64,
                (j as f64 + 0.5) * v_max / nv as f64,
            );
            let (du, dv) = a.field(u, v);
            let c = chart.backend_coord(&(u, v));
            let (dx, dy) = (du * scale.0, dv * scale.1);
            if let Some(arrow) = arrow_at((c.0 as f64, c.1 as f64), (dx, dy), length) {
                root.draw(&PathElement::new(
                    arrow.shaft.to_vec(),
                    ARROW.stroke_width(px(1) + 1),
                ))?;
                root.draw(&Polygon::new(arrow.head.to_vec(), ARROW.filled()))?;
            }
        }
    }
    Ok(())
}

struct Arrow {
    shaft: [(i32, i32); 2],
    head: [(i32, i32); 3],
}

/// An arrow `length` pixels long centred on `c`, pointing along `dir`, its head 40 % of it.
fn arrow_at(c: (f64, f64), dir: (f64, f64), length: f64) -> Option<Arrow> {
    let n = dir.0.hypot(dir.1);
    if !(n > 0.0 && n.is_finite()) {
        return None;
    }
    let (ux, uy) = (dir.0 / n, dir.1 / n);
    let (tail, tip) = (
        (c.0 - ux * length / 2.0, c.1 - uy * length / 2.0),
        (c.0 + ux * length / 2.0, c.1 + uy * length / 2.0),
    );
    let head = length * 0.4;
    let back = (tip.0 - ux * head, tip.1 - uy * head);
    let (nx, ny) = (-uy * head * 0.45, ux * head * 0.45);
    let p = |(x, y): (f64, f64)| (x.round() as i32, y.round() as i32);
    Some(Arrow {
        shaft: [p(tail), p(back)],
        head: [
            p(tip),
            p((back.0 + nx, back.1 + ny)),
            p((back.0 - nx, back.1 - ny)),
        ],
    })
}

#[cfg(test)]
mod tests {
    use super::super::picture::test_support::{colour_count, near_count};
    use super::super::picture::SUPERSAMPLE;
    use super::*;
    use crate::analysis::PhaseGrid;

    #[test]
    fn phase_plane_is_written_with_the_equilibrium_cross_at_its_pixel() {
        let a = CircleAnalysis::new(0.6, 0.07, Some(0.26)).unwrap();
        let grid = PhaseGrid {
            nu: 16,
            nv: 16,
            v_max: 2.0,
        };
        let domain = a.domain_of_attraction(grid, Constraint::Geometry).unwrap();
        let vision = a
            .domain_of_attraction(grid, Constraint::GeometryAndVision)
            .unwrap();
        let file =
            std::env::temp_dir().join(format!("sim-server-phase-{}.png", std::process::id()));
        let mut at = (0, 0);
        write_png(&file, (WIDTH, HEIGHT), |root| {
            at = draw(root, &a, &domain, Some(&vision))?;
            Ok(())
        })
        .unwrap();
        let img = image::open(&file).unwrap().to_rgb8();
        std::fs::remove_file(&file).ok();
        assert_eq!((img.width(), img.height()), (WIDTH, HEIGHT));
        let (px, py) = (at.0 / SUPERSAMPLE as i32, at.1 / SUPERSAMPLE as i32);
        let close = |p: &image::Rgb<u8>| {
            p.0.iter()
                .zip(EQUILIBRIUM_COLOUR)
                .all(|(&a, b)| a.abs_diff(b) <= 30)
        };
        let near = (-3..=3)
            .flat_map(|dy| (-3..=3).map(move |dx| (px + dx, py + dy)))
            .any(|(x, y)| close(img.get_pixel(x as u32, y as u32)));
        assert!(near, "no equilibrium-coloured pixel near ({px}, {py})");
        let everywhere = near_count(&img, EQUILIBRIUM_COLOUR, 30);
        assert!(
            everywhere < 600,
            "equilibrium colour used elsewhere: {everywhere} pixels"
        );
        let RGBColor(r, g, b) = blend(DOMAIN, DOMAIN_ALPHA, WHITE);
        let domain_px = near_count(&img, [r, g, b], 3);
        assert!(
            domain_px > 10_000,
            "the domain of attraction is missing ({domain_px} pixels)"
        );
        assert!(
            colour_count(&img) > 200,
            "too few colours for a figure with text and shading"
        );
    }

    #[test]
    fn an_arrow_points_along_its_direction_and_has_its_length() {
        let a = arrow_at((100.0, 100.0), (3.0, 0.0), 20.0).unwrap();
        assert_eq!(a.shaft[0], (90, 100));
        assert_eq!(a.head[0], (110, 100));
        assert!(arrow_at((0.0, 0.0), (0.0, 0.0), 20.0).is_none());
        assert!(arrow_at((0.0, 0.0), (f64::NAN, 1.0), 20.0).is_none());
    }
}
