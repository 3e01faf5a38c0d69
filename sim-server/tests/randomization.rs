//! The randomized world: every item changes the frames when on and nothing when off, the full
//! preset is deterministic whatever the batch size, bad values name their field and range.

use protocol::randomization::{CameraItems, GroundItems, LineItems};
use protocol::{EnvConfig, EnvRecord, RandomizationConfig, RandomizationPreset};
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use std::path::Path;

fn base() -> EnvConfig {
    EnvConfig {
        track: "circle:radius=0.8".parse().unwrap(),
        max_steps: 0,
        ..Default::default()
    }
}

/// Frames and records of `steps` steps turning a little faster than the circle (so the line moves
/// in the image: a circle followed exactly looks the same in every frame), from seed 5 and then 6
/// (two episodes, so the per-episode draws change).
fn run(cfg: EnvConfig, steps: usize) -> (Vec<u8>, Vec<EnvRecord>) {
    let mut b = OwnedBatch::new(BatchEnv::new(cfg, 1, 1, Path::new(".")).unwrap());
    let (mut frames, mut records) = (vec![], vec![]);
    for seed in [5, 6] {
        b.apply(&[EnvCommand::Reset { seed: Some(seed) }]).unwrap();
        frames.extend_from_slice(b.frame(0));
        records.push(b.records[0]);
        for _ in 0..steps {
            b.apply(&[EnvCommand::Step {
                omega: 0.3,
                v: None,
                pan: None,
            }])
            .unwrap();
            frames.extend_from_slice(b.frame(0));
            records.push(b.records[0]);
        }
    }
    (frames, records)
}

#[test]
fn every_item_changes_the_frames_when_on() {
    let (clean, clean_records) = run(base(), 40);
    // Each item alone at its `full` value (protocol::randomization: the same list the cost bench runs).
    for (name, mut randomization) in RandomizationConfig::each_item_alone() {
        // Marks a few per metre, so some are in view within the run.
        let world = randomization.world();
        for (rate, on) in [
            ("gap_rate_per_m", world.line.gap_rate_per_m),
            ("crossing_rate_per_m", world.line.crossing_rate_per_m),
            ("distractor_rate_per_m", world.line.distractor_rate_per_m),
            ("patch_rate_per_m", world.line.patch_rate_per_m),
        ] {
            if on > 0.0 {
                randomization.line.set(rate, 5.0);
            }
        }
        if world.ground.shadow_rate_per_m > 0.0 {
            randomization.ground.set("shadow_rate_per_m", 5.0);
        }
        let (frames, records) = run(
            EnvConfig {
                randomization,
                ..base()
            },
            40,
        );
        let changed = frames
            .chunks(320 * 240)
            .zip(clean.chunks(320 * 240))
            .filter(|(a, b)| a != b)
            .count();
        assert!(changed > 0, "{name}: no frame changed");
        // The robot's motion is the same (the commands are): only what it sees differs.
        assert!(
            records
                .iter()
                .zip(&clean_records)
                .all(|(a, b)| a.x == b.x && a.lateral_error == b.lateral_error),
            "{name}: the motion changed"
        );
    }
}

#[test]
fn items_off_explicitly_or_by_preset_give_bit_identical_frames_and_records() {
    let (clean, clean_records) = run(base(), 30);
    let clean_bytes: Vec<u8> = clean_records.iter().flat_map(EnvRecord::to_bytes).collect();
    // The full preset with every item set to 0 explicitly is the clean world.
    let mut zero = RandomizationConfig::preset(RandomizationPreset::Full);
    let doc = serde_json::to_value(LineItems::default()).unwrap();
    // 0, not 0.0: the robot's latency items are integers.
    let zeros = |v: &serde_json::Value| {
        v.as_object()
            .unwrap()
            .keys()
            .map(|k| (k.clone(), serde_json::json!(0)))
            .collect::<serde_json::Map<_, _>>()
    };
    zero.line = serde_json::from_value(zeros(&doc).into()).unwrap();
    zero.ground = serde_json::from_value(
        zeros(&serde_json::to_value(GroundItems::default()).unwrap()).into(),
    )
    .unwrap();
    zero.camera = serde_json::from_value(
        zeros(&serde_json::to_value(CameraItems::default()).unwrap()).into(),
    )
    .unwrap();
    zero.robot = serde_json::from_value(
        zeros(
            &serde_json::to_value(protocol::randomization_robot::RobotRandomization::default())
                .unwrap(),
        )
        .into(),
    )
    .unwrap();
    assert!(!zero.world().any() && zero.robot().is_off());
    for randomization in [RandomizationConfig::default(), zero] {
        let (frames, records) = run(
            EnvConfig {
                randomization,
                ..base()
            },
            30,
        );
        assert!(frames == clean, "frames differ with every item off");
        assert!(
            records
                .iter()
                .flat_map(EnvRecord::to_bytes)
                .collect::<Vec<u8>>()
                == clean_bytes,
            "records differ with every item off"
        );
    }
    assert_eq!(clean_records[0].world.line_width_m, 0.02);
    assert_eq!(clean_records[0].world.gaps, 0.0);
}

#[test]
fn the_draws_are_reported_in_the_records() {
    let mut randomization = RandomizationConfig::preset(RandomizationPreset::Full);
    randomization.line.crossing_rate_per_m = Some(2.0);
    let (_, records) = run(
        EnvConfig {
            randomization,
            ..base()
        },
        10,
    );
    let r = records[3];
    assert!(
        r.world.line_width_m != 0.02 && (0.014..=0.026).contains(&r.world.line_width_m),
        "{}",
        r.world.line_width_m
    );
    assert!(
        r.world.crossings >= 1.0
            && r.world.k1 != 0.0
            && r.world.tilt_deg != 45.0
            && r.world.blur_px > 0.0
    );
    assert!(records[0].world.blur_px == 0.0, "no motion at the reset");
    assert!(
        records[11].world.k1 != r.world.k1,
        "a new episode draws a new world"
    );
}

/// The full preset: N = 1 gives, bit for bit, what each env of a batch of 8 on 4 threads gives.
#[test]
fn full_randomization_is_deterministic_for_one_env_against_eight() {
    let seeds = [3u64, 1, 4, 1, 5, 9, 2, 6];
    let cfg = || {
        let mut cfg = EnvConfig {
            track: "random:seed=4".parse().unwrap(),
            max_steps: 25,
            randomization: RandomizationConfig::preset(RandomizationPreset::Full),
            ..Default::default()
        };
        cfg.start.random_progress = true;
        cfg
    };
    let rollout = |seeds: &[u64], threads: usize| {
        let n = seeds.len();
        let mut env = BatchEnv::new(cfg(), n, threads, Path::new(".")).unwrap();
        env.set_reference(Some(&controllers::ControllerSpec::reference(
            env.config(),
            Some(12.0),
        )))
        .unwrap();
        let mut b = OwnedBatch::new(env);
        let mut history = vec![(Vec::new(), Vec::new()); n];
        b.apply(
            &seeds
                .iter()
                .map(|&s| EnvCommand::Reset { seed: Some(s) })
                .collect::<Vec<_>>(),
        )
        .unwrap();
        for _ in 0..60 {
            for (i, (frames, records)) in history.iter_mut().enumerate() {
                frames.extend_from_slice(b.frame(i));
                records.extend(b.records[i].to_bytes());
            }
            let commands: Vec<EnvCommand> =
                b.records.iter().map(EnvCommand::follow_reference).collect();
            b.apply(&commands).unwrap();
        }
        history
    };
    let batch = rollout(&seeds, 4);
    for (i, &seed) in seeds.iter().enumerate() {
        let single = rollout(&[seed], 1);
        assert!(
            single[0] == batch[i],
            "env {i} (seed {seed}) differs between N = 1 and N = 8"
        );
    }
    assert!(
        batch[0] != batch[2],
        "different seeds should give different worlds"
    );
}

#[test]
fn bad_values_name_the_field_and_the_range() {
    for (doc, field, range) in [
        (
            r#"{"randomization": {"line": {"width_jitter": 2}}}"#,
            "randomization.line.width_jitter",
            "[0, 0.9]",
        ),
        (
            r#"{"randomization": {"ground": {"shadow_depth": -0.1}}}"#,
            "randomization.ground.shadow_depth",
            "[0, 1]",
        ),
        (
            r#"{"randomization": {"camera": {"gain_jitter_db": 41}}}"#,
            "randomization.camera.gain_jitter_db",
            "[0, 40]",
        ),
        (r#"{"camera": {"k1": 0.7}}"#, "camera.k1", "[-0.5, 0.5]"),
        (
            r#"{"camera": {"tilt_deg": 80}, "randomization": {"camera": {"tilt_jitter_deg": 20}}}"#,
            "randomization.camera.tilt_jitter_deg",
            "(0, 90]",
        ),
    ] {
        let e = EnvConfig::from_json(doc).unwrap_err();
        assert_eq!(e.field, field, "{doc}: {e}");
        assert!(e.message.contains(range), "{doc}: {e}");
    }
    let e = EnvConfig::from_json(r#"{"randomization": {"preset": "most"}}"#).unwrap_err();
    assert!(
        e.field == "randomization.preset"
            && e.message.contains("none")
            && e.message.contains("full"),
        "{e}"
    );
    let e = EnvConfig::from_json(r#"{"randomization": {"line": {"gaps": 1}}}"#).unwrap_err();
    assert!(e.message.contains("unknown field `gaps`"), "{e}");
}

/// The read noise (the gain item): each frame's noise is the drawn gain's standard deviation,
/// independent from pixel to pixel and from frame to frame.
#[test]
fn read_noise_has_the_gains_spread_and_is_fresh_in_every_pixel_and_frame() {
    let (clean, _) = run(base(), 6);
    let mut randomization = RandomizationConfig::default();
    randomization.camera.gain_jitter_db = Some(12.0);
    let (noisy, records) = run(
        EnvConfig {
            randomization,
            ..base()
        },
        6,
    );
    let frame = 320 * 240;
    let noise: Vec<Vec<f64>> = noisy
        .chunks(frame)
        .zip(clean.chunks(frame))
        .map(|(a, b)| {
            a.iter()
                .zip(b)
                .map(|(&a, &b)| a as f64 - b as f64)
                .collect()
        })
        .collect();
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let correlation = |a: &[f64], b: &[f64]| {
        let (ma, mb) = (mean(a), mean(b));
        let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
        let var = |x: &[f64], m: f64| x.iter().map(|v| (v - m).powi(2)).sum::<f64>();
        cov / (var(a, ma) * var(b, mb)).sqrt()
    };
    for (k, n) in noise.iter().enumerate() {
        // Truncating to a grey level adds a uniform rounding error (variance 1/12).
        let sigma = 10f64.powf(records[k].world.gain_db / 20.0);
        let expected = (sigma * sigma + 1.0 / 12.0).sqrt();
        let m = mean(n);
        let std = (n.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n.len() as f64).sqrt();
        assert!(
            (std / expected - 1.0).abs() < 0.05,
            "frame {k}: noise std {std:.3}, gain says {expected:.3}"
        );
        assert!(
            correlation(&n[..frame - 1], &n[1..]).abs() < 0.02,
            "frame {k}: neighbouring pixels' noise is correlated"
        );
        if k + 1 < noise.len() && records[k + 1].world.gain_db == records[k].world.gain_db {
            assert!(
                correlation(n, &noise[k + 1]).abs() < 0.02,
                "frames {k} and {}: the same noise",
                k + 1
            );
        }
    }
}
