//! Fig. 4 of the paper: the phase plane (u, v) of the closed loop on a circle, with the
//! vector field, the constraints, the vision band, the arc where P is on the circle, the
//! inflection transition, the equilibrium and the (numerical) domain of attraction.

use super::canvas::{Rgb, BLACK};
use super::figure::{Figure, Marker, Swatch, LINE_WIDTH};
use crate::analysis::{inflection_jump, CircleAnalysis, Constraint, Domain};
use std::io;
use std::path::Path;

/// Colour of the equilibrium's cross (distinct from everything else on the figure).
pub const EQUILIBRIUM_COLOUR: Rgb = [220, 20, 20];
pub const WIDTH: u32 = 800;
pub const HEIGHT: u32 = 720;
const DOMAIN_COLOUR: Rgb = [90, 150, 230];
const VISION_DOMAIN_COLOUR: Rgb = [40, 170, 90];
const ARROW_COLOUR: Rgb = [120, 120, 140];
const ARC_GREY: Rgb = [150, 150, 150];
const TRANSITION_COLOUR: Rgb = [90, 90, 90];

/// Samples `u ↦ (u, f(u))` over `[lo, hi]`, keeping points with `v ≥ 0`.
fn curve(lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
    let n = 400;
    (0..=n).map(|i| lo + (hi - lo) * i as f64 / n as f64).map(|u| (u, f(u))).filter(|p| p.1 >= 0.0).collect()
}

/// The phase-plane figure. `domain` uses the geometric constraints; `vision` (optional) also
/// keeps the target point in view.
pub fn phase_plane_figure(a: &CircleAnalysis, domain: &Domain, vision: Option<&Domain>) -> Figure {
    let v_max = domain.grid.v_max;
    let title = format!("Phase plane, sigma = {:.3}, varpi = {:.4}", a.sigma, a.varpi);
    let mut fig = Figure::new(WIDTH, HEIGHT, (-1.1, 1.1), (-0.04 * v_max, v_max))
        .title(&title)
        .x_label("u = (h + H) / R")
        .y_label("v = r / R");

    fig.fill_where(DOMAIN_COLOUR, 0.3, |u, v| domain.contains(u, v));
    fig.legend("domain of attraction", DOMAIN_COLOUR, Swatch::Patch(0.3));
    if let Some(d) = vision {
        fig.fill_where(VISION_DOMAIN_COLOUR, 0.45, |u, v| d.contains(u, v));
        fig.legend("... staying in view", VISION_DOMAIN_COLOUR, Swatch::Patch(0.45));
    }

    let (nu, nv) = (22, 18);
    for i in 0..nu {
        for j in 0..nv {
            let (u, v) = (-1.0 + (i as f64 + 0.5) * 2.0 / nu as f64, (j as f64 + 0.5) * v_max / nv as f64);
            fig.arrow_along((u, v), a.field(u, v), 16.0, ARROW_COLOUR);
        }
    }

    let edges = [(-1.0, v_max * 2.0), (-1.0, 0.0), (1.0, 0.0), (1.0, v_max * 2.0)];
    fig.polyline(&edges, LINE_WIDTH, BLACK);
    fig.legend("|u| <= 1, v > 0", BLACK, Swatch::Line);

    if let Some(z) = a.z_max {
        for sign in [1.0, -1.0] {
            fig.dashed(&curve(-1.0, 1.0, |u| (1.0 - u * u).sqrt() + sign * z), LINE_WIDTH, BLACK);
        }
        fig.legend("|z| = z_max", BLACK, Swatch::Dashed);
    }

    fig.polyline(&curve(a.sigma - 1.0, 1.0, |u| (1.0 - (u - a.sigma).powi(2)).max(0.0).sqrt()), LINE_WIDTH, ARC_GREY);
    fig.legend("P on the circle", ARC_GREY, Swatch::Line);

    let (transition, _) = a.trajectory(inflection_jump(a.equilibrium()), Constraint::Geometry);
    fig.dashed(&transition, LINE_WIDTH, TRANSITION_COLOUR);
    fig.legend("inflection transition", TRANSITION_COLOUR, Swatch::Dashed);

    fig.marker(a.equilibrium(), Marker::Cross, 16.0, EQUILIBRIUM_COLOUR);
    fig.legend("equilibrium", EQUILIBRIUM_COLOUR, Swatch::Marker(Marker::Cross));
    fig
}

pub fn phase_plane_png(path: &Path, a: &CircleAnalysis, domain: &Domain, vision: Option<&Domain>) -> io::Result<()> {
    phase_plane_figure(a, domain, vision).save_png(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::PhaseGrid;

    #[test]
    fn phase_plane_png_has_the_expected_size_and_the_equilibrium_cross_at_its_pixel() {
        let a = CircleAnalysis::new(0.6, 0.07, Some(0.26)).unwrap();
        let grid = PhaseGrid { nu: 16, nv: 16, v_max: 2.0 };
        let domain = a.domain_of_attraction(grid, Constraint::Geometry).unwrap();
        let vision = a.domain_of_attraction(grid, Constraint::GeometryAndVision).unwrap();
        let fig = phase_plane_figure(&a, &domain, Some(&vision));
        let (px, py) = fig.to_pixel(a.equilibrium());
        let file = std::env::temp_dir().join(format!("sim-server-phase-{}.png", std::process::id()));
        fig.save_png(&file).unwrap();
        let img = image::open(&file).unwrap().to_rgb8();
        std::fs::remove_file(&file).ok();
        assert_eq!((img.width(), img.height()), (WIDTH, HEIGHT));
        let near = |r: i64| {
            (-r..=r).flat_map(|dy| (-r..=r).map(move |dx| (dx, dy))).any(|(dx, dy)| {
                let (x, y) = (px as i64 + dx, py as i64 + dy);
                img.get_pixel(x as u32, y as u32).0 == EQUILIBRIUM_COLOUR
            })
        };
        assert!(near(3), "no equilibrium-coloured pixel near ({px}, {py})");
        let far = fig_pixel_count(&img, EQUILIBRIUM_COLOUR);
        assert!(far < 1000, "equilibrium colour used elsewhere: {far} pixels");
    }

    fn fig_pixel_count(img: &image::RgbImage, c: Rgb) -> usize {
        img.pixels().filter(|p| p.0 == c).count()
    }
}
