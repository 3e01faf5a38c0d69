//! The reward the env computes, swept over the lateral offset e and the curvature κ: with the
//! default (v1) reward the line is the maximum on every curve; the v0 reward, kept for old results,
//! still pays for running inside a curve.
//!
//! Each case starts the robot at offset e, parallel to the line, and drives it on the arc
//! concentric with the line (ω = v0·κ/(1 − κe)), so it keeps that offset exactly; the rewards
//! are the env's own records after each step.

use protocol::config::RewardVersion;
use protocol::EnvConfig;
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use std::path::Path;

/// Every curvature of the suite's tracks and beyond: a straight (κ = 0), circles of 0.3 to 2 m,
/// turning left and right.
const TRACKS: [(&str, f64); 10] = [
    ("straight", 0.0),
    ("circle:radius=0.3", 1.0 / 0.3),
    ("circle:radius=0.4", 1.0 / 0.4),
    ("circle:radius=0.6", 1.0 / 0.6),
    ("circle:radius=0.8", 1.0 / 0.8),
    ("circle:radius=1", 1.0),
    ("circle:radius=2", 0.5),
    ("circle:radius=0.3,clockwise=true", -1.0 / 0.3),
    ("circle:radius=0.6,clockwise=true", -1.0 / 0.6),
    ("circle:radius=1,clockwise=true", -1.0),
];
/// Offsets (m, left positive: inside the circles that turn left), within termination.max_lateral_m.
const OFFSETS: [f64; 15] = [
    -0.2, -0.1, -0.06, -0.045, -0.02, -0.01, -0.002, 0.0, 0.002, 0.01, 0.02, 0.045, 0.06, 0.1, 0.2,
];
const STEPS: usize = 20;

/// The rewards of `STEPS` steps at a constant offset `e` on `track` (curvature `kappa`).
fn rewards_at(version: RewardVersion, track: &str, kappa: f64, e: f64) -> Vec<f64> {
    let mut cfg = EnvConfig {
        track: track.parse().unwrap(),
        max_steps: 0,
        ..Default::default()
    };
    cfg.reward.version = version;
    cfg.start.lateral_offset_m = e;
    let v0 = cfg.v0;
    let mut b = OwnedBatch::new(BatchEnv::new(cfg, 1, 1, Path::new(".")).unwrap());
    b.apply(&[EnvCommand::Reset { seed: Some(0) }]).unwrap();
    let omega = v0 * kappa / (1.0 - kappa * e);
    (0..STEPS)
        .map(|_| {
            b.apply(&[EnvCommand::Step {
                omega,
                v: None,
                pan: None,
            }])
            .unwrap();
            let r = b.records[0];
            assert!(
                (r.lateral_error - e).abs() < 1e-6,
                "{track}: the robot left its offset {e}: {}",
                r.lateral_error
            );
            assert_eq!(r.terminated, 0, "{track}, e = {e}: terminated");
            r.reward
        })
        .collect()
}

#[test]
fn v1_reward_is_highest_on_the_line_for_every_curvature_and_offset() {
    for (track, kappa) in TRACKS {
        let on_line = rewards_at(RewardVersion::V1, track, kappa, 0.0);
        for r in &on_line {
            assert!(
                (r - 1.0).abs() < 1e-9,
                "{track}: on the line a step earns {r}, not 1"
            );
        }
        for e in OFFSETS.into_iter().filter(|&e| e != 0.0) {
            for (step, (off, on)) in rewards_at(RewardVersion::V1, track, kappa, e)
                .iter()
                .zip(&on_line)
                .enumerate()
            {
                assert!(off < on, "{track} (κ = {kappa:.3}), e = {e} m, step {step}: reward {off} ≥ {on} on the line");
            }
        }
    }
}

#[test]
fn v1_progress_term_is_the_robots_own_distance_at_any_offset() {
    // With the lateral term off, a parallel path earns exactly 1 per step wherever it runs.
    for (track, kappa) in TRACKS {
        for e in OFFSETS {
            let mut cfg = EnvConfig {
                track: track.parse().unwrap(),
                max_steps: 0,
                ..Default::default()
            };
            cfg.reward.lateral_weight = 0.0;
            cfg.start.lateral_offset_m = e;
            let omega = cfg.v0 * kappa / (1.0 - kappa * e);
            let mut b = OwnedBatch::new(BatchEnv::new(cfg, 1, 1, Path::new(".")).unwrap());
            b.apply(&[EnvCommand::Reset { seed: Some(0) }]).unwrap();
            b.apply(&[EnvCommand::Step {
                omega,
                v: None,
                pan: None,
            }])
            .unwrap();
            assert!(
                (b.records[0].reward - 1.0).abs() < 1e-9,
                "{track}, e = {e}: progress {}",
                b.records[0].reward
            );
        }
    }
}

#[test]
fn v0_reward_still_pays_for_running_inside_a_curve() {
    // The v0 reward's flaw: 45 mm inside a 0.4 m circle earns 1.094 per step against 1.0 on the line.
    let inside = rewards_at(RewardVersion::V0, "circle:radius=0.4", 2.5, 0.045);
    let on_line = rewards_at(RewardVersion::V0, "circle:radius=0.4", 2.5, 0.0);
    let expected = 0.4 / (0.4 - 0.045) - (0.045f64 / 0.25).powi(2);
    assert!(
        (inside[5] - expected).abs() < 1e-6,
        "v0 inside: {} vs {expected}",
        inside[5]
    );
    assert!((on_line[5] - 1.0).abs() < 1e-9);
    assert!(inside[5] > on_line[5] + 0.09);
}

#[test]
fn reward_version_is_read_from_the_config_as_v0_or_v1() {
    let v0 = EnvConfig::from_json(r#"{"reward": {"version": "v0"}}"#).unwrap();
    assert_eq!(v0.reward.version, RewardVersion::V0);
    assert_eq!(EnvConfig::default().reward.version, RewardVersion::V1);
    let err = EnvConfig::from_json(r#"{"reward": {"version": "v2"}}"#)
        .unwrap_err()
        .to_string();
    assert!(err.contains("v0") && err.contains("v1"), "{err}");
}
