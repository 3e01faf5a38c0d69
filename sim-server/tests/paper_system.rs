//! The paper's full experimental system: camera pan, speed modulation, adaptive
//! horizon and width check, on the rendered 320×240 image in clean conditions.

use controllers::perception::Horizon;
use controllers::{
    ControllerSpec, Observation, PaperLaw, PaperOptions, PaperParams, PaperTuning, Perception,
    Policy,
};
use protocol::config::{LineStyle, WheelLimits};
use protocol::{CameraModel, EnvConfig, ReferenceLaw};
use sim_server::kinematics::Pose;
use sim_server::render::{RenderScratch, Renderer};
use sim_server::runner::{run_closed_loop, Ending, RunOutput};
use sim_server::track::{Track, Vec2};
use std::path::Path;

const THRESHOLD: u8 = 135;

fn config(track: &str) -> EnvConfig {
    EnvConfig {
        track: track.parse().unwrap(),
        ..Default::default()
    }
}

fn law(kind: ReferenceLaw, v0: f64, horizon_m: f64, paper: PaperTuning) -> ControllerSpec {
    ControllerSpec {
        kind,
        v0,
        k: None,
        horizon: Some(Horizon::Metres(horizon_m)),
        sigma_varpi: None,
        threshold: THRESHOLD,
        perception: Perception::Image,
        paper,
    }
}

fn run(cfg: &EnvConfig, spec: &ControllerSpec, seconds: f64) -> RunOutput {
    let mut policy = spec.build(cfg).unwrap();
    let steps = (seconds / cfg.dt).round() as usize;
    run_closed_loop(
        cfg.clone(),
        Path::new("."),
        policy.as_mut(),
        steps,
        1,
        None,
        |_| {},
    )
    .unwrap()
}

fn abs_errors(out: &RunOutput) -> Vec<f64> {
    let mut e: Vec<f64> = out.samples.iter().map(|s| s.lateral_error.abs()).collect();
    e.sort_by(f64::total_cmp);
    e
}

fn max_error(out: &RunOutput) -> f64 {
    *abs_errors(out).last().unwrap()
}

fn median_error(out: &RunOutput) -> f64 {
    let e = abs_errors(out);
    e[e.len() / 2]
}

/// Time at which P's foot first completes a lap.
fn first_lap_s(out: &RunOutput, length: f64) -> Option<f64> {
    out.samples
        .iter()
        .find(|s| s.progress >= length)
        .map(|s| s.t)
}

#[test]
fn points_measured_through_a_panned_camera_lie_on_the_line_in_the_robot_frame() {
    let cam = CameraModel::default();
    let track = Track::from_spec(&"circle:radius=0.2".parse().unwrap(), Path::new(".")).unwrap();
    let renderer = Renderer::new(&cam, &LineStyle::default());
    let mut frame = vec![0u8; renderer.frame_len()];
    let (p0, heading, _) = track.pose_at(0.0);
    let pose = Pose {
        x: p0.x,
        y: p0.y,
        theta: heading,
    };
    let params = PaperParams::new(&cam, 0.2, Horizon::Metres(0.25), THRESHOLD, 0.02).unwrap();
    for pan in [0.6f64, 0.9, 1.2] {
        renderer.render_panned(
            &track,
            &pose,
            pan,
            &mut frame,
            &mut RenderScratch::default(),
        );
        let mut law = PaperLaw::new(params.clone(), &cam, Perception::Image);
        law.act(&Observation {
            frame: &frame,
            exact: None,
            pan,
        });
        let points = law.seen_points();
        assert!(points.len() >= 10, "pan {pan}: {} points", points.len());
        let (s, c) = pose.theta.sin_cos();
        let offs: Vec<f64> = points
            .iter()
            .map(|&(x, y)| {
                track
                    .project(Vec2::new(pose.x + c * x - s * y, pose.y + s * x + c * y))
                    .signed_distance
                    .abs()
            })
            .collect();
        // Where the line runs along a row (its tangent point) a run is long and its middle less
        // precise; elsewhere the points sit on the centre line to a fraction of a pixel.
        let close = offs.iter().filter(|&&o| o < 1e-3).count();
        eprintln!(
            "pan {pan}: {} points, {close} within 1 mm, worst {:.2} mm",
            offs.len(),
            offs.iter().cloned().fold(0.0, f64::max) * 1e3
        );
        assert!(
            offs.iter().all(|&o| o < 1e-2),
            "pan {pan}: a point is off the line: {offs:?}"
        );
        assert!(
            close * 10 >= offs.len() * 8,
            "pan {pan}: only {close} of {} points within 1 mm",
            offs.len()
        );
        // Without the pan in the mapping the same pixels would land far off the line.
        let wrong = points.iter().filter(|&&(x, y)| {
            let (px, py) = cam.robot_to_pan(pan, (x, y));
            track
                .project(Vec2::new(
                    pose.x + c * px - s * py,
                    pose.y + s * px + c * py,
                ))
                .signed_distance
                .abs()
                > 0.02
        });
        assert!(wrong.count() * 2 > points.len());
    }
}

#[test]
fn paper_system_keeps_p_within_3_cm_and_mostly_within_1_cm_on_the_paper_track_for_120_s() {
    // `sim-server run --controller paper` as it comes: V0 = 0.2 m/s ceiling, H = 0.25 m farthest.
    let cfg = config("paper");
    let out = run(
        &cfg,
        &law(ReferenceLaw::Paper, 0.2, 0.25, PaperTuning::default()),
        120.0,
    );
    let (max, median) = (max_error(&out), median_error(&out));
    eprintln!(
        "paper track, full system, 120 s: max {:.2} cm, median {:.2} cm",
        max * 100.0,
        median * 100.0
    );
    assert_eq!(out.ending, Ending::Completed);
    assert!(
        out.samples.iter().all(|s| !s.z_measured.is_nan()),
        "the line was lost"
    );
    assert!(max < 0.03, "max |lateral error| {max}");
    assert!(median < 0.01, "median |lateral error| {median}");
}

#[test]
fn speed_modulation_laps_faster_than_section6_at_its_fastest_good_speed_with_no_larger_error() {
    // Same wheel-speed limits for both (2 m/s per wheel, the paper robot's 7.4 cm axle).
    let mut cfg = config("paper");
    cfg.wheel_limits = Some(WheelLimits {
        max_wheel_speed: 2.0,
        ..Default::default()
    });
    let length = Track::from_spec(&cfg.track, Path::new("."))
        .unwrap()
        .length();
    // The sweep: section 6 at constant V0, up in 0.1 m/s steps from 0.8 m/s, over three laps, until
    // P strays 3 cm or more from the line.
    let mut best: Option<(f64, f64, f64)> = None;
    for i in 0..12 {
        let v0 = 0.8 + 0.1 * i as f64;
        let out = run(
            &cfg,
            &law(ReferenceLaw::Section6, v0, 0.25, PaperTuning::default()),
            3.0 * length / v0,
        );
        let max = max_error(&out);
        eprintln!(
            "section 6 at V0 = {v0:.1} m/s: max {:.2} cm, first lap {:?} s",
            max * 100.0,
            first_lap_s(&out, length)
        );
        if out.ending != Ending::Completed || max >= 0.03 {
            break;
        }
        best = Some((v0, max, first_lap_s(&out, length).unwrap()));
    }
    let (v0, s6_max, s6_lap) = best.expect("section 6 fails even at 0.8 m/s");
    assert!(v0 < 1.9, "the sweep never found section 6's limit");
    let tuning = PaperTuning {
        lateral_accel: Some(4.0),
        ..Default::default()
    };
    let out = run(
        &cfg,
        &law(ReferenceLaw::Paper, 2.0, 0.25, tuning),
        3.0 * s6_lap,
    );
    let (max, lap) = (max_error(&out), first_lap_s(&out, length).unwrap());
    eprintln!("section 6's fastest V0 {v0:.1}: lap {s6_lap:.2} s, max {:.2} cm; full system: lap {lap:.2} s, max {:.2} cm", s6_max * 100.0, max * 100.0);
    assert!(lap < s6_lap, "lap {lap} s vs section 6's {s6_lap} s");
    assert!(max <= s6_max, "max error {max} vs section 6's {s6_max}");
    // Faster on straights, slower in curves: the speed really varies, within the floor and ceiling.
    let (vmin, vmax) = out
        .samples
        .iter()
        .skip(1)
        .fold((f64::INFINITY, 0.0f64), |(a, b), s| {
            (a.min(s.v), b.max(s.v))
        });
    assert!(
        vmax > 1.8 && (0.2 - 1e-9..1.2).contains(&vmin),
        "speeds {vmin}..{vmax}"
    );
}

#[test]
fn the_pan_follows_a_circle_tighter_than_any_fixed_camera_can() {
    // On a 0.2 m circle no point of the line is ever ahead of P by more than 0.2 m, and the fixed
    // view starts 0.21 m ahead: no fixed-camera law can see it.
    let cfg = config("circle:radius=0.2");
    assert!(cfg.camera.ground_coverage().0 > 0.2);
    let length = std::f64::consts::TAU * 0.2;
    let panned = run(
        &cfg,
        &law(ReferenceLaw::Paper, 0.2, 0.25, PaperTuning::default()),
        30.0,
    );
    let tail = &panned.samples[panned.samples.len() / 4..];
    let steady_max = tail
        .iter()
        .map(|s| s.lateral_error.abs())
        .fold(0.0, f64::max);
    eprintln!(
        "0.2 m circle with pan: max {:.2} cm overall, {:.2} cm after 7.5 s, {:.1} laps",
        max_error(&panned) * 100.0,
        steady_max * 100.0,
        panned.samples.last().unwrap().progress / length
    );
    assert_eq!(panned.ending, Ending::Completed);
    assert!(panned.samples.last().unwrap().progress > 4.0 * length);
    assert!(
        max_error(&panned) < 0.01 && steady_max < 0.005,
        "max {} steady {steady_max}",
        max_error(&panned)
    );
    assert!(
        tail.iter().any(|s| s.pan.abs() > 0.5),
        "the camera never turned"
    );
    // The same law with the camera fixed, and section 6 at its nearest horizon, lose it.
    let no_pan = PaperTuning {
        options: PaperOptions {
            pan: false,
            ..Default::default()
        },
        ..Default::default()
    };
    let nearest = cfg.camera.ground_coverage().0 + 0.001;
    for (name, spec) in [
        (
            "paper --no-pan",
            law(ReferenceLaw::Paper, 0.2, 0.25, no_pan),
        ),
        (
            "section 6",
            law(ReferenceLaw::Section6, 0.2, nearest, PaperTuning::default()),
        ),
    ] {
        let out = run(&cfg, &spec, 30.0);
        eprintln!(
            "0.2 m circle, {name}: {:?} after {:.2} s, max {:.2} cm",
            out.ending,
            out.samples.last().unwrap().t,
            max_error(&out) * 100.0
        );
        assert!(
            out.ending == Ending::Terminated || max_error(&out) > 0.03,
            "{name} followed the circle"
        );
    }
}

#[test]
fn each_part_switches_off_alone() {
    let cfg = config("paper");
    let base = PaperTuning {
        lateral_accel: Some(0.1),
        ..Default::default()
    };
    let spec = |options: PaperOptions| {
        law(
            ReferenceLaw::Paper,
            0.3,
            0.25,
            PaperTuning { options, ..base },
        )
    };
    let all = run(&cfg, &spec(PaperOptions::default()), 20.0);
    let fixed_speed = run(
        &cfg,
        &spec(PaperOptions {
            speed_modulation: false,
            ..Default::default()
        }),
        20.0,
    );
    let no_pan = run(
        &cfg,
        &spec(PaperOptions {
            pan: false,
            ..Default::default()
        }),
        20.0,
    );
    assert!(
        all.samples.iter().any(|s| s.v < 0.25),
        "the full system never slowed down"
    );
    assert!(
        fixed_speed.samples.iter().skip(1).all(|s| s.v == 0.3),
        "without modulation V is V0"
    );
    assert!(
        all.samples.iter().any(|s| s.pan != 0.0),
        "the full system never panned"
    );
    assert!(
        no_pan.samples.iter().all(|s| s.pan == 0.0),
        "without pan the camera stays straight"
    );
    assert!(max_error(&no_pan) < 0.03 && max_error(&fixed_speed) < 0.03);
}
