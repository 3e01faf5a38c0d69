//! The episode picture (`sim_server::view`): deterministic whatever the batch, drawn from the
//! env's own state (the track at its width, the marks, the trail, the footprint, the inset's
//! horizon row), refusing a bad width by name; and `sim-server run --video` writes every state.

use protocol::{EnvConfig, RandomizationPreset};
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use sim_server::view::{self, Framing, Picture, Shown};
use std::path::Path;

fn config(preset: RandomizationPreset) -> EnvConfig {
    let mut cfg = EnvConfig {
        track: "paper".parse().unwrap(),
        max_steps: 0,
        ..Default::default()
    };
    cfg.randomization.preset = preset;
    // Each seed starts somewhere else on the track, so that seeds tell envs apart.
    cfg.start.random_progress = true;
    cfg
}

/// `n` envs reset with `seeds`, stepped `steps` times under the reference law.
fn batch(preset: RandomizationPreset, seeds: &[u64], steps: usize) -> OwnedBatch {
    let mut env = BatchEnv::new(config(preset), seeds.len(), 1, Path::new(".")).unwrap();
    env.set_reference(Some(&controllers::ControllerSpec::reference(
        env.config(),
        None,
    )))
    .unwrap();
    let mut b = OwnedBatch::new(env);
    let resets: Vec<_> = seeds
        .iter()
        .map(|&s| EnvCommand::Reset { seed: Some(s) })
        .collect();
    b.apply(&resets).unwrap();
    for _ in 0..steps {
        let cmds: Vec<_> = b
            .records
            .iter()
            .map(|r| EnvCommand::Step {
                omega: r.reference_omega,
                v: None,
                pan: None,
            })
            .collect();
        b.apply(&cmds).unwrap();
    }
    b
}

fn picture(b: &OwnedBatch, env: usize, width: u32, framing: Framing) -> Picture {
    let shown = Shown {
        frame: b.frame(env),
        record: &b.records[env],
        seed: Some(7),
        track_name: "paper",
    };
    view::draw(b.env.config(), &b.env.watch(env), &shown, width, framing).unwrap()
}

fn pixel(p: &Picture, x: u32, y: u32) -> [u8; 3] {
    let i = ((y * p.width + x) * 3) as usize;
    [p.rgb[i], p.rgb[i + 1], p.rgb[i + 2]]
}

#[test]
fn the_picture_is_the_same_bytes_for_the_same_seed_whatever_the_batch() {
    for preset in [RandomizationPreset::None, RandomizationPreset::Full] {
        let alone = batch(preset, &[11], 40);
        let among = batch(preset, &[3, 5, 11], 40);
        let a = picture(&alone, 0, 640, Framing::Follow);
        let b = picture(&among, 2, 640, Framing::Follow);
        assert_eq!((a.width, a.height), (640, 320));
        assert!(
            a.rgb == b.rgb,
            "{preset:?}: env 2 of 3 differs from the env alone"
        );
        assert!(a.rgb != picture(&among, 0, 640, Framing::Follow).rgb);
    }
}

#[test]
fn the_picture_shows_the_robot_moving_its_trail_and_the_randomized_marks() {
    let early = batch(RandomizationPreset::None, &[1], 1);
    let later = batch(RandomizationPreset::None, &[1], 60);
    let p0 = picture(&early, 0, 640, Framing::Follow);
    let p1 = picture(&later, 0, 640, Framing::Follow);
    assert!(p0.rgb != p1.rgb);
    // The trail's blue, drawn only once the robot has moved.
    let blue = |p: &Picture| {
        p.rgb
            .chunks_exact(3)
            .filter(|c| c[2] > 200 && c[0] < 120 && c[1] > 100 && c[1] < 170)
            .count()
    };
    assert!(
        blue(&p1) > 50 && blue(&p1) > 5 * blue(&p0).max(1),
        "{} {}",
        blue(&p0),
        blue(&p1)
    );
    // Under `full` the episode's marks and levels change the ground around the robot.
    let full = batch(RandomizationPreset::Full, &[1], 60);
    assert!(picture(&full, 0, 640, Framing::Follow).rgb != p1.rgb);
}

#[test]
fn the_inset_is_the_camera_frame_scaled_up_with_the_horizon_row_marked() {
    let b = batch(RandomizationPreset::None, &[2], 10);
    let p = picture(&b, 0, 1280, Framing::Follow);
    let cam = &b.env.config().camera;
    let scale = 640 / cam.width;
    let row = cam.horizon_row(b.env.config().reference_horizon_m).unwrap();
    let frame = b.frame(0);
    // A row far from the horizon: every inset pixel is its frame pixel, grey.
    let v = (row + 40) % cam.height;
    for u in (0..cam.width).step_by(7) {
        let g = frame[(v * cam.width + u) as usize];
        assert_eq!(pixel(&p, 640 + u * scale + 1, v * scale + 1), [g, g, g]);
    }
    // On the horizon row the mark tints every pixel orange (red above blue).
    let y = row * scale + scale / 2;
    for u in (0..cam.width).step_by(7) {
        let [r, _, b] = pixel(&p, 640 + u * scale, y);
        assert!(r > b, "column {u}: {r} {b}");
    }
}

#[test]
fn the_whole_track_view_differs_from_the_follow_view() {
    let b = batch(RandomizationPreset::None, &[4], 20);
    assert!(
        picture(&b, 0, 640, Framing::Follow).rgb != picture(&b, 0, 640, Framing::WholeTrack).rgb
    );
}

#[test]
fn a_width_outside_the_range_is_refused_naming_render_width() {
    let b = batch(RandomizationPreset::None, &[4], 0);
    let shown = Shown {
        frame: b.frame(0),
        record: &b.records[0],
        seed: None,
        track_name: "paper",
    };
    for width in [100, 641, 10_000] {
        let e = view::draw(
            b.env.config(),
            &b.env.watch(0),
            &shown,
            width,
            Framing::Follow,
        )
        .unwrap_err();
        assert_eq!(e.field, "render_width");
        assert!(e.message.contains("[320, 3840]"), "{}", e.message);
    }
}

#[test]
fn run_video_writes_a_gif_of_every_state_at_the_control_rate() {
    let dir = std::env::temp_dir().join(format!("lf-view-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let gif = dir.join("run.gif");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_sim-server"))
        .args(["run", "--duration", "0.4", "--quiet", "--out"])
        .arg(&dir)
        .arg("--video")
        .arg(&gif)
        .status()
        .unwrap();
    assert!(status.success());
    let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap();
    use image::AnimationDecoder;
    let frames = decoder.into_frames().collect_frames().unwrap();
    // 0.4 s at the default 25 Hz: 10 steps, 11 states.
    assert_eq!(frames.len(), 11);
    for f in &frames {
        assert_eq!(f.buffer().dimensions(), (640, 320));
        let (num, den) = f.delay().numer_denom_ms();
        assert_eq!(num / den, 40);
    }
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_sim-server"))
        .args(["run", "--duration", "0.1", "--quiet", "--out"])
        .arg(&dir)
        .args(["--video", "run.avi"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains(".mp4 or .gif"));
    std::fs::remove_dir_all(&dir).ok();
}
