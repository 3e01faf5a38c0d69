//! `sim-server analyse`: the paper's closed-loop analysis on a circle, as JSON on stdout,
//! and optionally the phase plane of Fig. 4 as a PNG.
//!
//! Give either the dimensionless `--sigma` and `--varpi` (R defaults to 1 m) or the physical
//! `--radius`, `--horizon-m`, `--v0` and `--k`. z_max comes from the paper's camera unless
//! `--z-max` overrides it. The report also gives the bound once the camera pans (section 7.1):
//! `z_max_with_pan`, and the domain of attraction that keeps the line in view under it.

use super::CliResult;
use crate::analysis::{
    camera_z_max, inflection_jump, CircleAnalysis, Constraint, Eigenvalue, Outcome, PhaseGrid,
    Physical,
};
use crate::plot::phase_plane::phase_plane_png;
use protocol::{CameraModel, ConfigError};
use serde::Serialize;
use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone)]
pub struct AnalyseArgs {
    /// σ = H / R, in (0, 1).
    #[arg(long, allow_negative_numbers = true)]
    pub sigma: Option<f64>,
    /// ϖ = V0 / (k R²), > 0.
    #[arg(long, allow_negative_numbers = true)]
    pub varpi: Option<f64>,
    /// Circle radius R (m); 1 with --sigma/--varpi unless given.
    #[arg(long, allow_negative_numbers = true)]
    pub radius: Option<f64>,
    /// Horizon distance H ahead of the rear axle (m).
    #[arg(long = "horizon-m", allow_negative_numbers = true)]
    pub horizon_m: Option<f64>,
    /// Forward speed V0 (m/s); optional with --sigma/--varpi (then k is reported).
    #[arg(long, allow_negative_numbers = true)]
    pub v0: Option<f64>,
    /// Gain k of ω = k Z (1/(m·s)).
    #[arg(long, allow_negative_numbers = true)]
    pub k: Option<f64>,
    /// z_max = Z_max / R, overriding the paper camera's half-width at the horizon.
    #[arg(long = "z-max", allow_negative_numbers = true)]
    pub z_max: Option<f64>,
    /// Write the phase plane (Fig. 4) to this PNG file.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Initial states per axis for the numerical domain of attraction.
    #[arg(long, default_value_t = 101)]
    pub grid: usize,
    /// Upper edge of the v range of the domain of attraction and of the plot.
    #[arg(long = "v-max", default_value_t = 2.0, allow_negative_numbers = true)]
    pub v_max: f64,
}

/// The validated inputs: the analysis, R, and the physical parameters where known.
struct Inputs {
    analysis: CircleAnalysis,
    radius_m: f64,
    physical: Option<Physical>,
    z_max_given: bool,
}

fn required(field: &str, value: Option<f64>, mode: &str) -> Result<f64, ConfigError> {
    value.ok_or_else(|| ConfigError::new(field, format!("no value given {mode}")))
}

fn resolve(args: &AnalyseArgs) -> Result<Inputs, ConfigError> {
    let physical_mode = args.horizon_m.is_some() || args.k.is_some();
    if physical_mode {
        for (field, given) in [
            ("sigma", args.sigma.is_some()),
            ("varpi", args.varpi.is_some()),
        ] {
            if given {
                return Err(ConfigError::new(
                    field,
                    "cannot be combined with --horizon-m/--k: give σ and ϖ, or R, H, V0 and k",
                ));
            }
        }
        let mode = "with --horizon-m/--k (give --radius, --horizon-m, --v0 and --k)";
        let p = Physical::new(
            required("radius", args.radius, mode)?,
            required("horizon_m", args.horizon_m, mode)?,
            required("v0", args.v0, mode)?,
            required("k", args.k, mode)?,
        )?;
        let analysis = CircleAnalysis::from_physical(&p, args.z_max)?;
        return Ok(Inputs {
            analysis,
            radius_m: p.radius_m,
            physical: Some(p),
            z_max_given: args.z_max.is_some(),
        });
    }
    let mode = "(give --sigma and --varpi, or --radius, --horizon-m, --v0 and --k)";
    let (sigma, varpi) = (
        required("sigma", args.sigma, mode)?,
        required("varpi", args.varpi, mode)?,
    );
    let radius_m = args.radius.unwrap_or(1.0);
    ConfigError::check_above("radius", radius_m, 0.0, f64::INFINITY)?;
    if let Some(v0) = args.v0 {
        ConfigError::check_above("v0", v0, 0.0, f64::INFINITY)?;
    }
    CircleAnalysis::new(sigma, varpi, args.z_max)?; // reports σ, ϖ and z_max before the camera is consulted
    let z_max = args
        .z_max
        .or_else(|| camera_z_max(sigma * radius_m, radius_m));
    let analysis = CircleAnalysis::new(sigma, varpi, z_max)?;
    let physical = args
        .v0
        .map(|v0| Physical::from_dimensionless(sigma, varpi, radius_m, v0));
    Ok(Inputs {
        analysis,
        radius_m,
        physical,
        z_max_given: args.z_max.is_some(),
    })
}

fn phase_grid(args: &AnalyseArgs) -> Result<PhaseGrid, ConfigError> {
    if !(2..=2000).contains(&args.grid) {
        return Err(ConfigError::new(
            "grid",
            format!("{} is outside the allowed range [2, 2000]", args.grid),
        ));
    }
    ConfigError::check_above("v_max", args.v_max, 0.0, 100.0)?;
    Ok(PhaseGrid {
        nu: args.grid,
        nv: args.grid,
        v_max: args.v_max,
    })
}

#[derive(Serialize)]
struct InputsReport {
    sigma: f64,
    varpi: f64,
    radius_m: f64,
    horizon_m: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    v0: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    k: Option<f64>,
    /// "given" (--z-max) or "camera" (the paper's camera at H).
    z_max_source: &'static str,
}

#[derive(Serialize)]
struct State {
    u: f64,
    v: f64,
}

impl From<(f64, f64)> for State {
    fn from((u, v): (f64, f64)) -> Self {
        Self { u, v }
    }
}

#[derive(Serialize)]
struct Checks {
    /// Section 5.2: σ < 0.7 keeps the equilibrium far from the edge u = 1.
    sigma_below_0_7: bool,
    /// eq. 12: ϖ ≤ σ²/4.
    varpi_within_eq12: bool,
}

#[derive(Serialize)]
struct Transition {
    /// The state just after an inflection point, from the equilibrium.
    jump_state: State,
    converges: bool,
    /// ϖ·τ until within 0.1σ of the equilibrium (section 5.4), in degrees.
    stabilisation_angle_deg: Option<f64>,
}

#[derive(Serialize)]
struct DomainReport {
    grid: [usize; 2],
    v_max: f64,
    /// Fraction of [−1, 1] × (0, v_max] from which the state reaches the equilibrium keeping |u| ≤ 1, v > 0.
    area_fraction: f64,
    /// The same, also keeping |z| ≤ z_max all the way.
    area_fraction_in_vision: Option<f64>,
    /// The same with the panning camera's wider bound `z_max_with_pan`.
    area_fraction_in_vision_with_pan: Option<f64>,
    /// Section 5.3's φ_s = ϖ·T_s over the domain, in degrees.
    max_stabilisation_angle_deg: Option<f64>,
    max_stabilisation_angle_in_vision_deg: Option<f64>,
}

#[derive(Serialize)]
struct Report {
    inputs: InputsReport,
    equilibrium: State,
    op_distance_m: f64,
    steady_lateral_error_m: f64,
    jacobian: [[f64; 2]; 2],
    eigenvalues: [Eigenvalue; 2],
    trace: f64,
    determinant: f64,
    stable: bool,
    z_max: Option<f64>,
    /// Section 7.1: with the camera panning within ±`pan_range_deg`, the field-of-vision bound of
    /// Fig. 4 widens from z_max to this (the paper's camera; None when the horizon is out of view).
    z_max_with_pan: Option<f64>,
    pan_range_deg: f64,
    /// Whether the paper's camera sees the horizon line H at all (it spans about 0.21–0.57 m).
    horizon_in_camera_image: bool,
    margin_ms: Option<f64>,
    section6_varpi: f64,
    checks: Checks,
    inflection: Transition,
    domain_of_attraction: DomainReport,
}

/// Validates the arguments, runs the analysis and, with `--plot`, writes the phase plane.
fn analyse(args: &AnalyseArgs) -> Result<Report, Box<dyn std::error::Error>> {
    let Inputs {
        analysis: a,
        radius_m,
        physical,
        z_max_given,
    } = resolve(args)?;
    let grid = phase_grid(args)?;
    let domain = a.domain_of_attraction(grid, Constraint::Geometry)?;
    let vision = a
        .z_max
        .map(|_| a.domain_of_attraction(grid, Constraint::GeometryAndVision))
        .transpose()?;
    if let Some(path) = &args.plot {
        phase_plane_png(path, &a, &domain, vision.as_ref())
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    let degrees = |tau: f64| a.angle_of(tau).to_degrees();
    let jump = inflection_jump(a.equilibrium());
    let transition_tau = match a.integrate(jump, Constraint::Geometry, |_| {}) {
        Outcome::Arrived(tau) => Some(tau),
        _ => None,
    };
    let horizon_m = a.sigma * radius_m;
    let camera = CameraModel::default();
    let in_image = CameraModel::default().horizon_row(horizon_m).is_ok();
    let z_max_with_pan = if z_max_given || !in_image {
        None
    } else {
        camera
            .half_width_with_pan(horizon_m, camera.pan.range_deg.to_radians())
            .map(|z| z / radius_m)
    };
    let vision_with_pan = z_max_with_pan
        .map(|z| {
            CircleAnalysis::new(a.sigma, a.varpi, Some(z))
                .and_then(|p| p.domain_of_attraction(grid, Constraint::GeometryAndVision))
        })
        .transpose()?;
    Ok(Report {
        inputs: InputsReport {
            sigma: a.sigma,
            varpi: a.varpi,
            radius_m,
            horizon_m,
            v0: physical.map(|p| p.v0),
            k: physical.map(|p| p.k),
            z_max_source: if z_max_given { "given" } else { "camera" },
        },
        equilibrium: a.equilibrium().into(),
        op_distance_m: a.op_distance(radius_m),
        steady_lateral_error_m: a.steady_lateral_error(radius_m),
        jacobian: a.jacobian_at_equilibrium(),
        eigenvalues: a.eigenvalues(),
        trace: a.trace(),
        determinant: a.determinant(),
        stable: a.is_stable(),
        z_max: a.z_max,
        z_max_with_pan,
        pan_range_deg: camera.pan.range_deg,
        horizon_in_camera_image: CameraModel::default().horizon_row(horizon_m).is_ok(),
        margin_ms: a.margin(),
        section6_varpi: crate::analysis::section6_varpi(a.sigma),
        checks: Checks {
            sigma_below_0_7: a.sigma < 0.7,
            varpi_within_eq12: a.satisfies_eq12(),
        },
        inflection: Transition {
            jump_state: jump.into(),
            converges: transition_tau.is_some(),
            stabilisation_angle_deg: transition_tau.map(degrees),
        },
        domain_of_attraction: DomainReport {
            grid: [grid.nu, grid.nv],
            v_max: grid.v_max,
            area_fraction: domain.area_fraction(),
            area_fraction_in_vision: vision.as_ref().map(|d| d.area_fraction()),
            area_fraction_in_vision_with_pan: vision_with_pan.as_ref().map(|d| d.area_fraction()),
            max_stabilisation_angle_deg: domain.max_arrival_tau().map(degrees),
            max_stabilisation_angle_in_vision_deg: vision
                .as_ref()
                .and_then(|d| d.max_arrival_tau())
                .map(degrees),
        },
    })
}

pub fn main(args: AnalyseArgs) -> CliResult {
    let report = analyse(&args)?;
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: AnalyseArgs,
    }

    fn parse(line: &str) -> AnalyseArgs {
        Cli::try_parse_from(std::iter::once("analyse").chain(line.split_whitespace()))
            .unwrap()
            .args
    }

    fn error_of(line: &str) -> String {
        analyse(&parse(line))
            .err()
            .expect("expected an error")
            .to_string()
    }

    #[test]
    fn argument_errors_name_the_field_and_the_allowed_range() {
        assert_eq!(
            error_of("--sigma 1.2 --varpi 0.07"),
            "invalid `sigma`: 1.2 is outside the allowed range (0, 1)"
        );
        assert!(
            error_of("--sigma 0.6 --varpi -0.1").starts_with("invalid `varpi`: -0.1 is outside")
        );
        assert!(error_of("--sigma 0.6").starts_with("invalid `varpi`: no value given"));
        assert!(error_of("--sigma 0.6 --varpi 0.07 --z-max 0").starts_with("invalid `z_max`"));
        assert!(error_of("--sigma 0.6 --varpi 0.07 --radius 0").starts_with("invalid `radius`"));
        assert!(error_of("--sigma 0.6 --varpi 0.07 --grid 1").starts_with("invalid `grid`"));
        assert!(error_of("--radius 1 --horizon-m 0.3 --v0 0.2")
            .starts_with("invalid `k`: no value given"));
        assert!(error_of("--radius 1 --horizon-m 0.3 --v0 0.2 --k -2")
            .starts_with("invalid `k`: -2 is outside"));
        assert!(error_of("--radius 0.2 --horizon-m 0.3 --v0 0.2 --k 2")
            .starts_with("invalid `horizon_m`"));
        assert!(
            error_of("--sigma 0.6 --radius 1 --horizon-m 0.3 --v0 0.2 --k 2")
                .starts_with("invalid `sigma`: cannot be combined")
        );
    }

    #[test]
    fn fig4_report_has_the_paper_equilibrium_and_is_stable() {
        let r = analyse(&parse("--sigma 0.6 --varpi 0.07 --grid 12")).unwrap();
        assert_eq!(
            format!("{:.2} {:.2}", r.equilibrium.u, r.equilibrium.v),
            "0.60 0.88"
        );
        assert!(r.stable && r.checks.sigma_below_0_7 && r.checks.varpi_within_eq12); // 0.07 ≤ 0.6²/4 = 0.09
        assert!(
            (r.op_distance_m - r.equilibrium.v).abs() < 1e-12 && r.steady_lateral_error_m < 0.0
        );
        assert_eq!(r.inputs.z_max_source, "camera");
        assert!(r.margin_ms.is_some() && r.domain_of_attraction.area_fraction > 0.0);
        let json = serde_json::to_value(&r).unwrap();
        assert!(json["inputs"].get("v0").is_none() && json["eigenvalues"][0]["re"].is_number());
    }

    #[test]
    fn the_pan_widens_the_field_of_vision_bound_and_the_domain_in_view() {
        // R = 0.5 m, H = 0.3 m: a horizon inside the paper camera's image.
        let r = analyse(&parse("--sigma 0.6 --varpi 0.07 --radius 0.5 --grid 16")).unwrap();
        assert!(r.horizon_in_camera_image && r.pan_range_deg == 90.0);
        assert!(
            r.z_max_with_pan.unwrap() > 1.5 * r.z_max.unwrap(),
            "{:?} vs {:?}",
            r.z_max_with_pan,
            r.z_max
        );
        let d = &r.domain_of_attraction;
        let (fixed, panned) = (
            d.area_fraction_in_vision.unwrap(),
            d.area_fraction_in_vision_with_pan.unwrap(),
        );
        assert!(
            panned > fixed && panned <= d.area_fraction + 1e-12,
            "{panned} vs {fixed} (all {})",
            d.area_fraction
        );
    }

    #[test]
    fn plot_flag_writes_the_phase_plane_png() {
        let file =
            std::env::temp_dir().join(format!("sim-server-analyse-{}.png", std::process::id()));
        analyse(&parse(&format!(
            "--sigma 0.3 --varpi 0.02 --grid 6 --plot {}",
            file.display()
        )))
        .unwrap();
        let img = image::open(&file).unwrap();
        std::fs::remove_file(&file).ok();
        assert_eq!(
            (img.width(), img.height()),
            (
                crate::plot::phase_plane::WIDTH,
                crate::plot::phase_plane::HEIGHT
            )
        );
    }

    #[test]
    fn physical_inputs_are_converted_to_sigma_and_varpi() {
        let r = analyse(&parse(
            "--radius 1.5 --horizon-m 0.312 --v0 0.2 --k 4 --grid 8",
        ))
        .unwrap();
        assert!((r.inputs.sigma - 0.208).abs() < 1e-12);
        assert!((r.inputs.varpi - 0.2 / (4.0 * 2.25)).abs() < 1e-12);
        assert!(r.horizon_in_camera_image && r.inputs.k == Some(4.0));
    }
}
