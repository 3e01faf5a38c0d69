//! The paper's predictions, checked by closed-loop simulation on the rendered camera image.

use controllers::{ControllerSpec, Horizon, Perception};
use protocol::{CameraModel, EnvConfig, ReferenceLaw as ControllerKind};
use sim_server::analysis::CircleAnalysis;
use sim_server::runner::{run_closed_loop, Ending, RunOutput, Summary};
use sim_server::track::Track;
use std::path::Path;

/// The laws' default threshold: halfway between the line and the ground (as `sim-server run` and the server use).
const THRESHOLD: u8 = 135;

fn config(track: &str) -> EnvConfig {
    EnvConfig {
        track: track.parse().unwrap(),
        ..Default::default()
    }
}

fn kz(k: f64, v0: f64, horizon_m: f64, perception: Perception) -> ControllerSpec {
    ControllerSpec {
        kind: ControllerKind::Kz,
        v0,
        k: Some(k),
        horizon: Some(Horizon::Metres(horizon_m)),
        sigma_varpi: None,
        threshold: THRESHOLD,
        perception,
        paper: Default::default(),
    }
}

/// A law with `sim-server run`'s defaults: V0 = 0.2 m/s, H = 0.25 m, image perception (k·Z: k = 4·V0/H²).
fn default_law(kind: ControllerKind) -> ControllerSpec {
    ControllerSpec {
        kind,
        v0: 0.2,
        k: None,
        horizon: Some(Horizon::Metres(0.25)),
        sigma_varpi: None,
        threshold: THRESHOLD,
        perception: Perception::Image,
        paper: Default::default(),
    }
}

/// 2.2 laps of the paper track under `kind` with its defaults.
fn paper_track_laps(kind: ControllerKind) -> (RunOutput, Summary) {
    let cfg = config("paper");
    let track = Track::from_spec(cfg.track.first(), Path::new(".")).unwrap();
    let (out, _) = run(cfg, &default_law(kind), 2.2 * track.length() / 0.2);
    let summary = Summary::of(&out);
    (out, summary)
}

fn run(cfg: EnvConfig, spec: &ControllerSpec, seconds: f64) -> (RunOutput, f64) {
    assert_eq!(cfg.line.midpoint_threshold(), THRESHOLD);
    let mut policy = spec.build(&cfg).unwrap();
    let horizon = policy.horizon_m();
    let steps = (seconds / cfg.dt).round() as usize;
    (
        run_closed_loop(cfg, Path::new("."), policy.as_mut(), steps, 1, None, |_| {}).unwrap(),
        horizon,
    )
}

/// (R, H, V0, ϖ/σ², start): σ = H/R from 0.2 to 0.75, ϖ from σ²/8 to 2σ², gains from ϖ = V0/(kR²).
/// `start` is the fraction of the way from the line to the predicted equilibrium where P starts:
/// with ϖ = 2σ² the response is underdamped and its target sits near the edge of the 60° view
/// (z̄ ≈ 2σ² against z_max ≈ 0.44σ), so from P on the line the overshoot leaves the field of view;
/// at σ = 0.75 with P on the line the target, Z = R(1 − √(1 − σ²)), starts just outside the view.
const CIRCLE_CASES: [(f64, f64, f64, f64, f64); 7] = [
    (1.5, 0.30, 0.20, 1.0 / 8.0, 0.0),   // σ = 0.20, ϖ = σ²/8
    (1.5, 0.30, 0.20, 2.0, 0.6),         // σ = 0.20, ϖ = 2σ²
    (0.8, 0.32, 0.20, 0.25, 0.0),        // σ = 0.40, ϖ = σ²/4
    (0.6, 0.30, 0.15, 0.5, 0.0),         // σ = 0.50, ϖ = σ²/2
    (0.5, 0.30, 0.15, 0.07 / 0.36, 0.0), // σ = 0.60, ϖ = 0.07 (Fig. 4)
    (0.4, 0.30, 0.30, 1.0 / 8.0, 0.5),   // σ = 0.75, ϖ = σ²/8
    (0.6, 0.45, 0.20, 0.25, 0.5),        // σ = 0.75, ϖ = σ²/4
];

/// Runs each case to its steady state and returns (R, predicted |OP|, worst |OP| in the last 10 %).
fn circle_steady_states(perception: Perception) -> Vec<(f64, f64, f64, f64, f64)> {
    CIRCLE_CASES
        .iter()
        .map(|&(r, h, v0, varpi_over_sigma2, start)| {
            // Resolve the horizon to its image row first: the effective H is what the theory needs.
            let row_h = controllers::perception::HorizonRow::resolve(&CameraModel::default(), Horizon::Metres(h)).unwrap().distance_m();
            let sigma = row_h / r;
            let varpi = varpi_over_sigma2 * (h / r).powi(2);
            let k = v0 / (varpi * r * r);
            let laps = 4.0 * std::f64::consts::TAU * r / v0;
            let predicted = CircleAnalysis::new(sigma, v0 / (k * r * r), None).unwrap().op_distance(r);
            let mut cfg = config(&format!("circle:radius={r}"));
            cfg.start.lateral_offset_m = start * (r - predicted);
            let (out, horizon) = run(cfg, &kz(k, v0, h, perception), laps);
            assert_eq!(out.ending, Ending::Completed, "R={r}: the run ended early");
            assert!((horizon - row_h).abs() < 1e-12);
            let steady = &out.samples[out.samples.len() * 9 / 10..];
            // Anticlockwise circle: left of the line is inside, so |OP| = R − e.
            let worst = steady.iter().map(|s| ((r - s.lateral_error) - predicted).abs()).fold(0.0, f64::max);
            eprintln!("{perception:?}: R={r} H={row_h:.4} V0={v0} k={k:.3} σ={sigma:.3} ϖ={varpi:.4}: predicted |OP| {predicted:.5} m, worst steady deviation {:.4} mm", worst * 1e3);
            (r, sigma, varpi, predicted, worst)
        })
        .collect()
}

#[test]
fn circle_equilibrium_radius_matches_vbar_r_within_half_a_millimetre_with_exact_perception() {
    let cases = circle_steady_states(Perception::Exact);
    let sigmas: Vec<f64> = cases.iter().map(|c| c.1).collect();
    assert!(
        sigmas.iter().cloned().fold(1.0, f64::min) < 0.21
            && sigmas.iter().cloned().fold(0.0, f64::max) > 0.74
    );
    for (r, sigma, varpi, predicted, worst) in cases {
        assert!(
            worst < 0.5e-3,
            "R={r} σ={sigma:.3} ϖ={varpi:.4}: |OP| off the prediction {predicted:.5} by {:.3} mm",
            worst * 1e3
        );
    }
}

#[test]
fn circle_equilibrium_radius_matches_vbar_r_within_three_millimetres_with_image_perception() {
    for (r, sigma, varpi, predicted, worst) in circle_steady_states(Perception::Image) {
        assert!(
            worst < 3e-3,
            "R={r} σ={sigma:.3} ϖ={varpi:.4}: |OP| off the prediction {predicted:.5} by {:.3} mm",
            worst * 1e3
        );
    }
}

#[test]
fn section6_law_holds_p_within_three_millimetres_on_circles_from_0_6_m() {
    for r in [0.6, 0.8, 1.2, 2.0] {
        let spec = default_law(ControllerKind::Section6);
        let (out, _) = run(
            config(&format!("circle:radius={r}")),
            &spec,
            3.0 * std::f64::consts::TAU * r / 0.2,
        );
        let steady = &out.samples[out.samples.len() * 3 / 4..];
        let worst = steady
            .iter()
            .map(|s| s.lateral_error.abs())
            .fold(0.0, f64::max);
        eprintln!(
            "section 6, R={r}: steady |lateral error| up to {:.3} mm",
            worst * 1e3
        );
        assert!(
            worst < 3e-3,
            "R={r}: steady |lateral error| up to {:.2} mm",
            worst * 1e3
        );
        // The basic law at the same horizon would sit far inside: the improvement is real.
        let basic = CircleAnalysis::new(0.25 / r, 0.25f64.powi(2) / (4.0 * r * r), None)
            .unwrap()
            .steady_lateral_error(r)
            .abs();
        assert!(
            worst < basic / 3.0,
            "R={r}: {worst} vs the basic law's {basic}"
        );
    }
}

#[test]
fn s_curve_robot_leaves_the_first_arc_equilibrium_and_settles_on_the_second() {
    let (r, h, v0) = (0.8, 0.3, 0.2);
    let cfg = config(&format!("s-curve:radius={r},arc_deg=180,lead=0.3"));
    let track = Track::from_spec(cfg.track.first(), Path::new(".")).unwrap();
    let k = 4.0 * v0 / (h * h);
    let (out, horizon) = run(cfg, &kz(k, v0, h, Perception::Exact), track.length() / v0);
    let expected = CircleAnalysis::new(horizon / r, v0 / (k * r * r), None)
        .unwrap()
        .steady_lateral_error(r)
        .abs();
    let arc = std::f64::consts::PI * r;
    let (end_first, end_second) = (0.3 + arc, 0.3 + 2.0 * arc);
    // Just before each arc ends (by the time the horizon reaches the next piece), P sits at that arc's
    // equilibrium: inside a left turn (left, positive) on the first, inside a right turn on the second.
    let near = |s_end: f64| {
        let window: Vec<f64> = out
            .samples
            .iter()
            .filter(|s| s.progress > s_end - 0.45 && s.progress < s_end - 0.35)
            .map(|s| s.lateral_error)
            .collect();
        assert!(!window.is_empty());
        window.iter().sum::<f64>() / window.len() as f64
    };
    let (first, second) = (near(end_first), near(end_second));
    eprintln!(
        "s-curve: predicted ±{expected:.5} m, first arc {first:.5} m, second arc {second:.5} m"
    );
    assert!(
        (first - expected).abs() < 0.5e-3,
        "first arc: {first} vs {expected}"
    );
    assert!(
        (second + expected).abs() < 0.5e-3,
        "second arc: {second} vs {}",
        -expected
    );
}

#[test]
fn paper_track_basic_law_runs_laps_without_losing_the_line() {
    let (out, summary) = paper_track_laps(ControllerKind::Kz);
    eprintln!("paper track, k·Z: {summary:?}");
    assert_eq!(out.ending, Ending::Completed);
    assert_eq!(summary.line_lost_count, 0);
    assert!(summary.laps.unwrap() > 2.0, "laps {:?}", summary.laps);
    assert!(
        summary.episode.max_abs_error_m < 0.06,
        "max error {}",
        summary.episode.max_abs_error_m
    );
}

#[test]
fn paper_track_section6_law_keeps_p_within_three_centimetres() {
    let (_, summary) = paper_track_laps(ControllerKind::Section6);
    eprintln!("paper track, section 6: {summary:?}");
    assert_eq!(summary.line_lost_count, 0);
    assert!(
        summary.episode.max_abs_error_m < 0.03,
        "max error {}",
        summary.episode.max_abs_error_m
    );
}

#[test]
fn kz_law_still_tracks_a_circle_under_sensor_noise_and_lighting_changes() {
    let mut cfg = config("circle:radius=0.8");
    cfg.sensor = protocol::config::SensorConfig {
        noise_std: 12.0,
        gain_jitter: 0.3,
        offset_jitter: 20.0,
        ramp_jitter: 40.0,
    };
    let (h, v0) = (0.3, 0.2);
    let k = 4.0 * v0 / (h * h);
    let (clean, horizon) = run(
        config("circle:radius=0.8"),
        &kz(k, v0, h, Perception::Image),
        60.0,
    );
    let (noisy, _) = run(cfg, &kz(k, v0, h, Perception::Image), 60.0);
    let predicted = CircleAnalysis::new(horizon / 0.8, v0 / (k * 0.64), None)
        .unwrap()
        .steady_lateral_error(0.8)
        .abs();
    let steady_mean = |out: &RunOutput| {
        let tail = &out.samples[out.samples.len() * 3 / 4..];
        tail.iter().map(|s| s.lateral_error).sum::<f64>() / tail.len() as f64
    };
    assert_eq!(noisy.ending, Ending::Completed);
    let (c, n) = (steady_mean(&clean), steady_mean(&noisy));
    eprintln!("noise: predicted {predicted:.5}, clean {c:.5}, noisy {n:.5}");
    assert!(
        (n - predicted).abs() < 3e-3,
        "noisy steady error {n} vs predicted {predicted}"
    );
    // The noise must actually reach the image: the frames differ from the clean run's.
    assert!(noisy
        .samples
        .iter()
        .zip(&clean.samples)
        .any(|(a, b)| a.z_measured != b.z_measured));
}
