//! The pictures of `sim-server run` and `sim-server analyse --plot`, as a user gets them: each is
//! written, decodes as a PNG of its size and shows its curves, not a blank canvas.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs `sim-server` with `args`; returns its standard output.
fn sim_server(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_sim-server"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "sim-server {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn out_dir(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("sim-server-pictures-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Decodes `file` and checks it is `min_w` wide or more, has many colours (anti-aliased curves and
/// text) and `min_px` pixels or more near `curve` (the colour of its data).
fn assert_picture(file: &Path, min_w: u32, curve: [u8; 3], min_px: usize) {
    let img = image::open(file)
        .unwrap_or_else(|e| panic!("{}: {e}", file.display()))
        .to_rgb8();
    assert!(
        img.width() >= min_w && img.height() >= 400,
        "{}: {}×{}",
        file.display(),
        img.width(),
        img.height()
    );
    let colours: HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(
        colours.len() > 100,
        "{}: only {} colours",
        file.display(),
        colours.len()
    );
    let near = img
        .pixels()
        .filter(|p| p.0.iter().zip(curve).all(|(&a, b)| a.abs_diff(b) <= 40))
        .count();
    assert!(
        near >= min_px,
        "{}: {near} pixels of the curve's colour {curve:?}",
        file.display()
    );
}

#[test]
fn run_writes_the_top_view_and_the_lateral_error_chart() {
    let dir = out_dir("run");
    sim_server(&[
        "run",
        "--track",
        "circle:radius=0.8",
        "--duration",
        "6",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_picture(&dir.join("trajectory.png"), 800, [200, 30, 30], 300);
    assert_picture(&dir.join("lateral_error.png"), 800, [30, 30, 200], 800);
    std::fs::remove_dir_all(&dir).ok();
}

/// Where the paper's speed modulation slows down within a short run: V = √(a/|c|) < V0.
const SLOWING: [&str; 4] = ["--track", "circle:radius=0.4", "--lateral-accel", "0.05"];

/// A short run of `controller` into a fresh folder, with `extra` flags; returns the folder and
/// the summary line.
fn short_run(name: &str, controller: &str, extra: &[&str]) -> (PathBuf, String) {
    let dir = out_dir(name);
    let mut args = vec![
        "run",
        "--controller",
        controller,
        "--duration",
        "4",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let line = sim_server(&args);
    (dir, line)
}

#[test]
fn run_help_names_every_file_run_writes() {
    let help = sim_server(&["run", "--help"]);
    let (dir, _) = short_run(
        "help",
        "paper",
        &[
            SLOWING[0],
            SLOWING[1],
            SLOWING[2],
            SLOWING[3],
            "--gif",
            "--frames-every",
            "25",
        ],
    );
    let mut written: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    written.sort();
    assert_eq!(
        written,
        [
            "camera.gif",
            "frames",
            "lateral_error.png",
            "metrics.json",
            "speed.png",
            "trajectory.csv",
            "trajectory.png"
        ]
    );
    for name in &written {
        assert!(
            help.contains(name.as_str()),
            "`run --help` does not name {name}:\n{help}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn speed_png_is_written_only_where_the_speed_varies_and_the_summary_says_why_not() {
    let (dir, line) = short_run("constant-speed", "kz", &[]);
    assert!(
        !dir.join("speed.png").exists(),
        "a constant-speed run wrote speed.png"
    );
    assert!(
        line.contains("speed constant at 0.200 m/s, no speed.png"),
        "{line}"
    );
    std::fs::remove_dir_all(&dir).ok();
    let (dir, line) = short_run("varying-speed", "paper", &SLOWING);
    assert!(!line.contains("speed constant"), "{line}");
    let file = dir.join("speed.png");
    assert_picture(&file, 800, [30, 60, 220], 100);
    // The colour bar: both ends of the scale in the panel right of the chart.
    let img = image::open(&file).unwrap().to_rgb8();
    let panel = image::imageops::crop_imm(&img, 780, 0, img.width() - 780, img.height()).to_image();
    for end in [[30, 60, 220], [230, 60, 30]] {
        let near = panel
            .pixels()
            .filter(|p| p.0.iter().zip(end).all(|(&a, b)| a.abs_diff(b) <= 12))
            .count();
        assert!(near > 150, "the colour bar's end {end:?}: {near} pixels");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn analyse_plot_writes_the_phase_plane() {
    let dir = out_dir("analyse");
    let file = dir.join("phase.png");
    sim_server(&[
        "analyse",
        "--radius",
        "0.8",
        "--horizon-m",
        "0.312",
        "--v0",
        "0.2",
        "--k",
        "8",
        "--grid",
        "24",
        "--plot",
        file.to_str().unwrap(),
    ]);
    // The equilibrium's red cross and the blue domain of attraction.
    assert_picture(&file, 1000, [220, 20, 20], 40);
    assert_picture(&file, 1000, [206, 224, 248], 10_000);
    std::fs::remove_dir_all(&dir).ok();
}
