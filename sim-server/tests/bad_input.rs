//! Bad input gets a clear error naming the field and the allowed range, and a non-zero exit.

use std::process::Command;

fn run(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sim-server")).args(args).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn temp_file(name: &str, text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("linefollow-bad-input-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_string_lossy().into_owned()
}

#[test]
fn unknown_track_lists_the_known_ones() {
    let (code, err) = run(&["run", "--quiet", "--track", "spiral", "--duration", "1"]);
    assert_eq!(code, 2);
    assert!(err.contains("`track`") && err.contains("unknown track `spiral`") && err.contains("circle"), "{err}");
}

#[test]
fn negative_radius_names_the_field_and_the_range() {
    let (code, err) = run(&["run", "--quiet", "--track", "circle:radius=-0.5", "--duration", "1"]);
    assert_eq!(code, 2);
    assert!(err.contains("track.radius") && err.contains("(0, 10000]"), "{err}");
}

#[test]
fn malformed_track_file_names_the_line() {
    let path = temp_file("broken.json", "{\n  \"closed\": false,\n  \"segments\": [ {\"straight\": 1.0}, \n");
    let (code, err) = run(&["run", "--quiet", "--track", &path, "--duration", "1"]);
    assert_eq!(code, 2);
    assert!(err.contains("track.path") && err.contains("line"), "{err}");
}

#[test]
fn too_curved_track_file_names_the_segment_and_the_bound() {
    let path = temp_file("tight.json", r#"{"closed": false, "segments": [{"straight": 1.0}, {"arc": {"radius": 0.01, "angle_deg": 90}}]}"#);
    let (code, err) = run(&["run", "--quiet", "--track", &path, "--duration", "1"]);
    assert_eq!(code, 2);
    assert!(err.contains("track.segments[1].radius") && err.contains("0.05"), "{err}");
}

#[test]
fn horizon_outside_the_image_names_the_visible_range() {
    let (code, err) = run(&["run", "--quiet", "--horizon-m", "0.1", "--duration", "1"]);
    assert_eq!(code, 2);
    assert!(err.contains("horizon_m") && err.contains("0.2093 m to 0.5717 m"), "{err}");
    let (code, err) = run(&["run", "--quiet", "--horizon-row", "240", "--duration", "1"]);
    assert_eq!(code, 2);
    assert!(err.contains("horizon_row") && err.contains("[0, 239]"), "{err}");
}

#[test]
fn analyse_rejects_sigma_outside_zero_one() {
    let (code, err) = run(&["analyse", "--sigma", "1.2", "--varpi", "0.1"]);
    assert_eq!(code, 2);
    assert!(err.contains("sigma") && err.contains("(0, 1)"), "{err}");
}

#[test]
fn nan_action_is_refused_by_the_environment() {
    use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
    let mut b = OwnedBatch::new(BatchEnv::new(Default::default(), 2, 1, std::path::Path::new(".")).unwrap());
    b.apply(&[EnvCommand::Reset { seed: Some(0) }; 2]).unwrap();
    let err = b.apply(&[EnvCommand::Step { omega: 0.1, v: None, pan: None }, EnvCommand::Step { omega: f64::NAN, v: None, pan: None }]).unwrap_err();
    assert_eq!(err.field, "actions[1].omega");
    assert!(err.to_string().contains("not a finite number"));
}
