//! `--config` and the flags of `run` and `serve`: a flag overrides the file only when it is
//! given, and what `metrics.json` (run) or the served configuration (serve) reports is the value used.

use clap::Parser;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "linefollow-cli-config-{}-{tag}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `sim-server run --config FILE ARGS` for 0.2 s; returns metrics.json and the trajectory's speeds.
fn run_with(dir: &Path, file: &Value, args: &[&str]) -> (Value, Vec<f64>) {
    let cfg = dir.join("c.json");
    std::fs::write(&cfg, file.to_string()).unwrap();
    let out = dir.join("out");
    let status = Command::new(env!("CARGO_BIN_EXE_sim-server"))
        .args(["run", "--quiet", "--duration", "0.2", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .args(args)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "run {args:?} failed: {}",
        String::from_utf8_lossy(&status.stderr)
    );
    let metrics: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let mut csv = csv::Reader::from_path(out.join("trajectory.csv")).unwrap();
    let v_col = csv
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == "v")
        .unwrap();
    let speeds = csv
        .records()
        .map(|r| r.unwrap()[v_col].parse().unwrap())
        .collect();
    (metrics, speeds)
}

/// One configuration value reachable by a flag: the file's value, a flag that sets another, and
/// where both show up in the effective configuration.
struct Case {
    flag: &'static [&'static str],
    file: Value,
    /// JSON pointer into the effective configuration.
    pointer: &'static str,
    file_value: Value,
    flag_value: Value,
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            flag: &["--track", "circle:radius=1.5"],
            file: json!({"track": "circle:radius=0.9"}),
            pointer: "/track",
            file_value: json!("circle:radius=0.9,clockwise=false"),
            flag_value: json!("circle:radius=1.5,clockwise=false"),
        },
        Case {
            flag: &["--v0", "0.15"],
            file: json!({"v0": 0.35}),
            pointer: "/v0",
            file_value: json!(0.35),
            flag_value: json!(0.15),
        },
        Case {
            flag: &["--dt", "0.05"],
            file: json!({"dt": 0.02}),
            pointer: "/dt",
            file_value: json!(0.02),
            flag_value: json!(0.05),
        },
        Case {
            flag: &["--resolution", "96x72"],
            file: json!({"camera": {"width": 160, "height": 120}}),
            pointer: "/camera",
            file_value: json!([160, 120]),
            flag_value: json!([96, 72]),
        },
        Case {
            flag: &["--start-offset-m", "-0.01"],
            file: json!({"start": {"lateral_offset_m": 0.02}}),
            pointer: "/start/lateral_offset_m",
            file_value: json!(0.02),
            flag_value: json!(-0.01),
        },
        Case {
            flag: &["--start-heading-deg", "-3"],
            file: json!({"start": {"heading_offset_rad": 0.1}}),
            pointer: "/start/heading_offset_rad",
            file_value: json!(0.1),
            flag_value: json!(-3f64.to_radians()),
        },
        Case {
            flag: &["--max-wheel-speed", "0.4"],
            file: json!({"wheel_limits": {"axle_m": 0.1, "max_wheel_speed": 0.3}}),
            pointer: "/wheel_limits",
            file_value: json!({"axle_m": 0.1, "max_wheel_speed": 0.3}),
            flag_value: json!({"axle_m": 0.1, "max_wheel_speed": 0.4}),
        },
        Case {
            flag: &["--noise-std", "2"],
            file: json!({"sensor": {"noise_std": 5.0}}),
            pointer: "/sensor/noise_std",
            file_value: json!(5.0),
            flag_value: json!(2.0),
        },
        Case {
            flag: &["--lighting", "0.1", "2", "3"],
            file: json!({"sensor": {"gain_jitter": 0.2, "offset_jitter": 4.0, "ramp_jitter": 6.0}}),
            pointer: "/sensor",
            file_value: json!([0.2, 4.0, 6.0]),
            flag_value: json!([0.1, 2.0, 3.0]),
        },
    ]
}

/// The value at `pointer`, in the shape the cases compare (resolution and lighting as lists).
fn pick(cfg: &Value, pointer: &str) -> Value {
    let v = cfg
        .pointer(pointer)
        .unwrap_or_else(|| panic!("no {pointer} in {cfg}"));
    match pointer {
        "/camera" => json!([v["width"], v["height"]]),
        "/sensor" => json!([v["gain_jitter"], v["offset_jitter"], v["ramp_jitter"]]),
        _ => v.clone(),
    }
}

#[test]
fn run_keeps_each_file_value_unless_its_flag_is_given() {
    let dir = temp_dir("run");
    let cases = cases();
    for case in &cases {
        let (m, _) = run_with(&dir, &case.file, &[]);
        assert_eq!(
            pick(&m["environment"], case.pointer),
            case.file_value,
            "{:?} absent: the file's value must be kept",
            case.flag
        );
        let (m, _) = run_with(&dir, &case.file, case.flag);
        assert_eq!(
            pick(&m["environment"], case.pointer),
            case.flag_value,
            "{:?} given: the flag must win",
            case.flag
        );
        // Every other flag-reachable value stays at the file's (here: the default) value.
        for other in cases.iter().filter(|o| {
            o.pointer != case.pointer
                && !(o.pointer.starts_with(case.pointer) || case.pointer.starts_with(o.pointer))
        }) {
            let default = serde_json::to_value(protocol::EnvConfig::default()).unwrap();
            if other.pointer != "/wheel_limits" {
                assert_eq!(
                    pick(&m["environment"], other.pointer),
                    pick(&default, other.pointer),
                    "{:?} changed {}",
                    case.flag,
                    other.pointer
                );
            }
        }
    }
}

#[test]
fn run_drives_at_the_effective_v0_and_reports_it() {
    let dir = temp_dir("v0");
    let (m, speeds) = run_with(&dir, &json!({"v0": 0.35}), &[]);
    assert_eq!(
        (m["v0"].clone(), m["environment"]["v0"].clone()),
        (json!(0.35), json!(0.35))
    );
    assert!(
        speeds.iter().all(|&v| v == 0.35),
        "the controller drove at {speeds:?}, not the file's 0.35"
    );
    let (m, speeds) = run_with(&dir, &json!({"v0": 0.35}), &["--v0", "0.15"]);
    assert_eq!(
        (m["v0"].clone(), m["environment"]["v0"].clone()),
        (json!(0.15), json!(0.15))
    );
    assert!(speeds.iter().all(|&v| v == 0.15), "{speeds:?}");
}

#[derive(Parser)]
struct Serve {
    #[command(flatten)]
    args: sim_server::cli::serve::ServeArgs,
}

fn served(dir: &Path, file: &Value, flags: &[&str]) -> Value {
    let cfg = dir.join("c.json");
    std::fs::write(&cfg, file.to_string()).unwrap();
    let mut argv = vec!["serve", "--name", "x", "--config", cfg.to_str().unwrap()];
    argv.extend_from_slice(flags);
    let args = Serve::try_parse_from(argv).unwrap().args;
    let (cfg, base) = sim_server::cli::serve::effective_config(&args).unwrap();
    // What the handshake reports is the batch's own configuration.
    let env = sim_server::env::BatchEnv::new(cfg, 1, 1, &base).unwrap();
    serde_json::to_value(env.config()).unwrap()
}

#[test]
fn serve_keeps_each_file_value_unless_its_flag_is_given() {
    let dir = temp_dir("serve");
    for case in cases()
        .iter()
        .filter(|c| ["--track", "--resolution"].contains(&c.flag[0]))
    {
        assert_eq!(
            pick(&served(&dir, &case.file, &[]), case.pointer),
            case.file_value,
            "{:?} absent",
            case.flag
        );
        assert_eq!(
            pick(&served(&dir, &case.file, case.flag), case.pointer),
            case.flag_value,
            "{:?} given",
            case.flag
        );
    }
}

/// `--randomization full` turns the randomized world on over the file; the file's explicit items
/// win over the preset; metrics.json reports the preset in force and the episode's draws.
#[test]
fn randomization_flag_sets_the_preset_and_the_files_items_win() {
    let dir = temp_dir("randomization");
    let file =
        json!({"track": "circle:radius=0.8", "randomization": {"camera": {"k1_jitter": 0.0}}});
    let (metrics, _) = run_with(&dir, &file, &["--randomization", "full"]);
    assert_eq!(metrics["environment"]["randomization"]["preset"], "full");
    let world = &metrics["world"];
    assert!(
        world["line_width_m"].as_f64().unwrap() != 0.02
            && world["tilt_deg"].as_f64().unwrap() != 45.0,
        "{world}"
    );
    assert_eq!(
        world["k1"], 0.0,
        "the file's k1_jitter = 0 wins over the preset: {world}"
    );
    let (clean, _) = run_with(&dir, &json!({"track": "circle:radius=0.8"}), &[]);
    assert_eq!(clean["world"]["line_width_m"], 0.02);
    assert_eq!(clean["world"]["gaps"], 0.0);
    let bad = Command::new(env!("CARGO_BIN_EXE_sim-server"))
        .args(["run", "--quiet", "--randomization", "most"])
        .output()
        .unwrap();
    assert!(
        !bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("`none`, `full`"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}
