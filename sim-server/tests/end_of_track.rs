//! The end of an open track is its own ending: the record says `end_of_track` (with
//! `terminated`), `sim-server run` reports it as such, and neither counts it as a lost line.

use protocol::EnvConfig;
use serde_json::Value;
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use std::path::Path;
use std::process::Command;

fn batch(track: &str) -> OwnedBatch {
    let cfg = EnvConfig {
        track: track.parse().unwrap(),
        max_steps: 0,
        ..Default::default()
    };
    let mut b = OwnedBatch::new(BatchEnv::new(cfg, 1, 1, Path::new(".")).unwrap());
    b.apply(&[EnvCommand::Reset { seed: Some(0) }]).unwrap();
    b
}

/// Steps at ω = `omega` until the episode ends; returns the records of every step.
fn drive(b: &mut OwnedBatch, omega: f64, max_steps: usize) -> Vec<protocol::EnvRecord> {
    let mut records = Vec::new();
    while b.records[0].terminated == 0 {
        assert!(records.len() < max_steps, "the episode did not end");
        b.apply(&[EnvCommand::Step {
            omega,
            v: None,
            pan: None,
        }])
        .unwrap();
        records.push(b.records[0]);
    }
    records
}

#[test]
fn reaching_the_end_of_an_open_track_terminates_with_end_of_track() {
    // Straight along a 1 m straight: the line leaves the frame as its end passes under the
    // frame's bottom edge, and that very step ends the episode.
    let mut b = batch("straight:length=1");
    let near = EnvConfig::default().camera.ground_coverage().0;
    let records = drive(&mut b, 0.0, 400);
    let (last, before) = (records[records.len() - 1], records[records.len() - 2]);
    assert_eq!(
        (last.terminated, last.end_of_track, last.truncated),
        (1, 1, 0)
    );
    assert_eq!(last.line_visible, 0);
    assert!(
        1.0 - last.progress <= near,
        "{} m left",
        1.0 - last.progress
    );
    assert!(
        before.line_visible == 1 && 1.0 - before.progress > near - 0.2 * 0.04,
        "the step before still saw the line"
    );
    assert!(records[..records.len() - 1]
        .iter()
        .all(|r| r.terminated == 0 && r.end_of_track == 0));
}

#[test]
fn losing_the_line_on_an_open_track_is_no_end_of_track() {
    let mut b = batch("straight");
    let last = *drive(&mut b, 2.0, 400).last().unwrap();
    assert_eq!((last.terminated, last.end_of_track), (1, 0));
    assert!(last.progress < 1.0, "progress {}", last.progress);
}

#[test]
fn a_closed_track_has_no_end() {
    // Straight off a circle: the loss is the only ending, wherever the foot is.
    let mut b = batch("circle:radius=0.8");
    let last = *drive(&mut b, 0.0, 400).last().unwrap();
    assert_eq!((last.terminated, last.end_of_track), (1, 0));
    // Following it for several laps never ends the episode.
    let mut b = batch("circle:radius=0.8");
    for _ in 0..2000 {
        b.apply(&[EnvCommand::Step {
            omega: 0.25,
            v: None,
            pan: None,
        }])
        .unwrap();
        assert_eq!(b.records[0].terminated + b.records[0].end_of_track, 0);
    }
}

#[test]
fn run_to_the_end_of_an_open_track_reports_end_of_track_and_no_lost_line() {
    let dir = std::env::temp_dir().join(format!("sim-server-end-of-track-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_sim-server"))
        .args([
            "run",
            "--track",
            "s-curve:radius=0.8",
            "--duration",
            "40",
            "--quiet",
            "--out",
            dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = String::from_utf8_lossy(&out.stdout);
    assert!(
        line.contains("line lost 0 times (reached the end of the track)"),
        "{line}"
    );
    let metrics: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(metrics["ending"], "end_of_track");
    let results = &metrics["results"];
    assert_eq!(results["line_lost_count"], 0);
    assert_eq!(results["line_lost_steps"], 0);
    let (progress, length) = (
        results["progress_m"].as_f64().unwrap(),
        metrics["track_length_m"].as_f64().unwrap(),
    );
    // The line ran out of the frame with P on it, less than the camera's near reach from the end.
    let near = EnvConfig::default().camera.ground_coverage().0;
    assert!(length - progress <= near, "{progress} of {length} m");
    assert!(results["max_abs_error_m"].as_f64().unwrap() < 0.03);
    std::fs::remove_dir_all(&dir).ok();
}
