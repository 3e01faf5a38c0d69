//! The pictures of `sim-server run` and `sim-server analyse --plot`, as a user gets them: each is
//! written, decodes as a PNG of its size and shows its curves, not a blank canvas.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;

fn sim_server(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_sim-server"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "sim-server {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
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
