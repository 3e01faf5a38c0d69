//! Bad input gets a clear error naming the field and the allowed range, and a non-zero exit.

use std::process::Command;

fn run(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sim-server"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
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
    assert!(
        err.contains("`track`") && err.contains("unknown track `spiral`") && err.contains("circle"),
        "{err}"
    );
}

#[test]
fn negative_radius_names_the_field_and_the_range() {
    let (code, err) = run(&[
        "run",
        "--quiet",
        "--track",
        "circle:radius=-0.5",
        "--duration",
        "1",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("track.radius") && err.contains("(0, 10000]"),
        "{err}"
    );
}

#[test]
fn malformed_track_file_names_the_line() {
    let path = temp_file(
        "broken.json",
        "{\n  \"closed\": false,\n  \"segments\": [ {\"straight\": 1.0}, \n",
    );
    let (code, err) = run(&["run", "--quiet", "--track", &path, "--duration", "1"]);
    assert_eq!(code, 2);
    assert!(err.contains("track.path") && err.contains("line"), "{err}");
}

#[test]
fn too_curved_track_file_names_the_segment_and_the_bound() {
    let path = temp_file(
        "tight.json",
        r#"{"closed": false, "segments": [{"straight": 1.0}, {"arc": {"radius": 0.01, "angle_deg": 90}}]}"#,
    );
    let (code, err) = run(&["run", "--quiet", "--track", &path, "--duration", "1"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("track.segments[1].radius") && err.contains("0.05"),
        "{err}"
    );
}

#[test]
fn horizon_outside_the_image_names_the_visible_range() {
    let (code, err) = run(&["run", "--quiet", "--horizon-m", "0.1", "--duration", "1"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("horizon_m") && err.contains("0.2093 m to 0.5717 m"),
        "{err}"
    );
    let (code, err) = run(&["run", "--quiet", "--horizon-row", "240", "--duration", "1"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("horizon_row") && err.contains("[0, 239]"),
        "{err}"
    );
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
    let mut b = OwnedBatch::new(
        BatchEnv::new(Default::default(), 2, 1, std::path::Path::new(".")).unwrap(),
    );
    b.apply(&[EnvCommand::Reset { seed: Some(0) }; 2]).unwrap();
    let err = b
        .apply(&[
            EnvCommand::Step {
                omega: 0.1,
                v: None,
                pan: None,
            },
            EnvCommand::Step {
                omega: f64::NAN,
                v: None,
                pan: None,
            },
        ])
        .unwrap_err();
    assert_eq!(err.field, "actions[1].omega");
    assert!(err.to_string().contains("not a finite number"));
}

#[test]
fn a_run_too_long_for_memory_names_duration_dt_and_the_limit() {
    let (code, err) = run(&["run", "--quiet", "--duration", "1e6", "--dt", "1e-6"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("`duration`") && err.contains("dt") && err.contains("10000000 steps"),
        "{err}"
    );
    assert!(!err.contains("memory allocation"), "{err}");
}

#[test]
fn kept_frames_beyond_the_memory_limit_name_frames_every() {
    let (code, err) = run(&[
        "run",
        "--quiet",
        "--duration",
        "100000",
        "--frames-every",
        "1",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("`frames_every`") && err.contains("GB"),
        "{err}"
    );
}

#[test]
fn negative_numbers_reach_the_range_check() {
    for (flag, value, field, range) in [
        ("--v0", "-9", "`v0`", "[-5, 5]"),
        ("--noise-std", "-4", "`sensor.noise_std`", "[0, 100]"),
        ("--dt", "-0.1", "`dt`", "[0.000001, 1]"),
        ("--seed", "-1", "--seed", "[0, 18446744073709551615]"),
        ("--duration", "-1", "`duration`", "(0, 1000000]"),
    ] {
        let (code, err) = run(&["run", "--quiet", flag, value]);
        assert_eq!(code, 2, "{flag} {value}: {err}");
        assert!(
            !err.contains("unexpected argument"),
            "{flag} {value}: {err}"
        );
        assert!(
            err.contains(field) && err.contains(range),
            "{flag} {value}: {err}"
        );
    }
    let (code, err) = run(&["run", "--quiet", "--lighting", "-1", "0", "0"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("`sensor.gain_jitter`") && err.contains("[0, 0.9]"),
        "{err}"
    );
}

#[test]
fn a_negative_v0_without_k_names_v0_not_the_derived_gain() {
    let (code, err) = run(&["run", "--quiet", "--v0", "-1", "--duration", "1"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("invalid `v0`") && !err.contains("`k`"),
        "{err}"
    );
}

#[test]
fn the_first_field_named_is_the_one_the_user_gave() {
    let (code, err) = run(&["run", "--quiet", "--v0", "nan"]);
    assert_eq!(code, 2);
    assert!(err.contains("invalid `v0`") && err.contains("NaN"), "{err}");
    let (code, err) = run(&["run", "--quiet", "--resolution", "0x0"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("invalid `camera.width`") && err.contains("[8, 4096]"),
        "{err}"
    );
    let (code, err) = run(&[
        "serve",
        "--name",
        "bad-res",
        "--quiet",
        "--resolution",
        "80x0",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("invalid `camera.height`"), "{err}");
}

#[test]
fn track_and_resolution_are_parsed_like_every_other_flag() {
    // clap's own error format: the flag, the value and why.
    let (code, err) = run(&[
        "serve",
        "--name",
        "bad-track",
        "--track",
        "circle:radius=abc",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("invalid value 'circle:radius=abc' for '--track <TRACK>'")
            && err.contains("track.radius"),
        "{err}"
    );
    let (code, err) = run(&["run", "--resolution", "160"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("invalid value '160' for '--resolution <RESOLUTION>'")
            && err.contains("WIDTHxHEIGHT"),
        "{err}"
    );
}

#[test]
fn a_config_file_value_of_the_wrong_type_names_its_field() {
    let path = temp_file("wrong-type.json", r#"{"line": {"ground_level": 300}}"#);
    let (code, err) = run(&["run", "--quiet", "--config", &path, "--duration", "1"]);
    assert_eq!(code, 2);
    assert!(err.contains("`line.ground_level`"), "{err}");
    let path = temp_file("wrong-type.toml", "[camera]\nwidth = \"wide\"\n");
    let (code, err) = run(&["run", "--quiet", "--config", &path, "--duration", "1"]);
    assert_eq!(code, 2);
    assert!(err.contains("`camera.width`"), "{err}");
}
