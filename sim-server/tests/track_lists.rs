//! Many tracks in one batch: a list where env i runs `track[i % len]`, and random tracks drawn
//! per episode from the env's RNG; bad entries are named by their index; the same seeds give the
//! same frames and records whatever the batch size and the thread count.

use protocol::{EnvConfig, EnvRecord, Tracks};
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use sim_server::track::Track;
use std::path::Path;

fn config(track: &str) -> EnvConfig {
    let mut cfg = EnvConfig::from_json(&format!(r#"{{"track": {track}, "max_steps": 40}}"#))
        .unwrap_or_else(|e| panic!("{track}: {e}"));
    (cfg.camera.width, cfg.camera.height) = (80, 60);
    cfg.start.lateral_std_m = 0.02;
    cfg.start.heading_std_rad = 0.1;
    cfg.start.random_progress = true;
    cfg.sensor.noise_std = 4.0;
    cfg
}

fn reset_all(b: &mut OwnedBatch, seed0: u64) {
    let n = b.env.num_envs() as u64;
    let resets: Vec<EnvCommand> = (0..n)
        .map(|i| EnvCommand::Reset {
            seed: Some(seed0 + i),
        })
        .collect();
    b.apply(&resets).unwrap();
}

#[test]
fn a_list_parses_keeps_its_form_and_a_single_track_stays_a_string() {
    let cfg = EnvConfig::from_json(r#"{"track": ["paper", "circle:radius=0.6"]}"#).unwrap();
    assert_eq!(cfg.track.specs().len(), 2);
    assert_eq!(cfg.track.index_for_env(5), 1);
    let doc = serde_json::to_value(&cfg).unwrap();
    assert_eq!(
        doc["track"],
        serde_json::json!(["paper", "circle:radius=0.6,clockwise=false"])
    );
    assert_eq!(EnvConfig::from_json(&doc.to_string()).unwrap(), cfg);
    let one = serde_json::to_value(EnvConfig::default()).unwrap();
    assert_eq!(one["track"], serde_json::json!("paper"));
    // A random track without a seed keeps having none through its string form.
    let cfg = EnvConfig::from_json(r#"{"track": "random:length=12"}"#).unwrap();
    assert!(cfg.track.first().is_per_episode());
    let again: Tracks = serde_json::from_value(serde_json::to_value(&cfg.track).unwrap()).unwrap();
    assert!(again.first().is_per_episode(), "{again}");
}

#[test]
fn a_bad_entry_is_named_by_its_index() {
    let e = EnvConfig::from_json(r#"{"track": ["paper", "circle:radius=1", "circle:radius=-1"]}"#)
        .unwrap_err();
    assert_eq!(e.field, "track[2].radius", "{e}");
    assert!(e.message.contains("outside the allowed range (0,"), "{e}");
    let e = EnvConfig::from_json(r#"{"track": ["paper", "spiral"]}"#).unwrap_err();
    assert_eq!(e.field, "track[1]", "{e}");
    assert!(e.message.contains("unknown track `spiral`"), "{e}");
    let e = EnvConfig::from_json(r#"{"track": ["paper", "random:seed=-3"]}"#).unwrap_err();
    assert_eq!(e.field, "track[1].seed", "{e}");
    let e = EnvConfig::from_json(r#"{"track": []}"#).unwrap_err();
    assert_eq!(e.field, "track", "{e}");
    assert!(e.message.contains("empty"), "{e}");
    let e = EnvConfig::from_json(r#"{"track": ["paper", 3]}"#).unwrap_err();
    assert!(e.field.starts_with("track"), "{e}");
    // A single bad track keeps its own name.
    let e = EnvConfig::from_json(r#"{"track": "circle:radius=-1"}"#).unwrap_err();
    assert_eq!(e.field, "track.radius", "{e}");
    // Entries that only fail when built (a missing file, impossible random bounds) too.
    for (list, field) in [
        (r#"["paper", "nowhere.json"]"#, "track[1]"),
        (
            r#"["paper", "paper", "random:min_radius=3,length=5"]"#,
            "track[2]",
        ),
    ] {
        let cfg = EnvConfig::from_json(&format!(r#"{{"track": {list}}}"#)).unwrap();
        let e = BatchEnv::new(cfg, 3, 1, Path::new(".")).err().unwrap();
        assert!(e.field.starts_with(field), "{list}: {e}");
    }
}

#[test]
fn env_i_runs_entry_i_mod_len() {
    let radii = [0.5, 0.9, 1.3];
    let mut b = OwnedBatch::new(
        BatchEnv::new(
            EnvConfig::from_json(
                r#"{"track": ["circle:radius=0.5", "circle:radius=0.9", "circle:radius=1.3"]}"#,
            )
            .unwrap(),
            7,
            2,
            Path::new("."),
        )
        .unwrap(),
    );
    reset_all(&mut b, 0);
    for (i, r) in b.records.iter().enumerate() {
        let radius = radii[i % 3];
        assert_eq!(r.track_index, (i % 3) as i64, "env {i}");
        assert_eq!(r.track_seed, -1, "env {i}: a circle has no seed");
        assert!((r.x - radius).abs() < 1e-12 && r.y.abs() < 1e-12, "env {i}");
        assert!((b.env.track(i).min_radius() - radius).abs() < 1e-12);
    }
    // A fixed random track reports its seed.
    let mut b = OwnedBatch::new(
        BatchEnv::new(
            config(r#"["paper", "random:seed=9"]"#),
            2,
            1,
            Path::new("."),
        )
        .unwrap(),
    );
    reset_all(&mut b, 0);
    assert_eq!((b.records[0].track_seed, b.records[1].track_seed), (-1, 9));
}

#[test]
fn random_without_a_seed_draws_a_new_track_at_every_reset_that_its_seed_rebuilds() {
    let cfg = config(r#""random:min_radius=0.5,length=12""#);
    let mut b = OwnedBatch::new(BatchEnv::new(cfg, 1, 1, Path::new(".")).unwrap());
    let mut seeds = Vec::new();
    for episode in 0..4 {
        let seed = (episode == 0).then_some(5);
        b.apply(&[EnvCommand::Reset { seed }]).unwrap();
        let r = b.records[0];
        assert!(r.track_seed >= 0 && r.track_seed <= u32::MAX as i64);
        let rebuilt = Track::from_spec(
            &format!("random:seed={},min_radius=0.5,length=12", r.track_seed)
                .parse()
                .unwrap(),
            Path::new("."),
        )
        .unwrap();
        assert_eq!(
            b.env.track(0),
            &rebuilt,
            "the drawn track is not random:seed={}",
            r.track_seed
        );
        assert!(
            (r.laps - r.progress / rebuilt.length()).abs() < 1e-12,
            "laps on another track's length"
        );
        seeds.push(r.track_seed);
    }
    seeds.dedup();
    assert_eq!(seeds.len(), 4, "a reset kept its track: {seeds:?}");
    // The same reset seed draws the same track.
    b.apply(&[EnvCommand::Reset { seed: Some(5) }]).unwrap();
    assert_eq!(b.records[0].track_seed, seeds[0]);
}

/// `steps` steps of a fixed steering law with autoresets: every frame and record, per env (the
/// record's `track_index`, the env's entry in its own list, is checked apart: it is 0 in a one-entry list).
fn rollout(cfg: &EnvConfig, seeds: &[u64], threads: usize, steps: usize) -> Vec<Vec<u8>> {
    let n = seeds.len();
    let mut b = OwnedBatch::new(BatchEnv::new(cfg.clone(), n, threads, Path::new(".")).unwrap());
    let fl = b.env.frame_len();
    let resets: Vec<EnvCommand> = seeds
        .iter()
        .map(|&s| EnvCommand::Reset { seed: Some(s) })
        .collect();
    b.apply(&resets).unwrap();
    let mut history = vec![Vec::new(); n];
    for step in 0..=steps {
        for (i, seen) in history.iter_mut().enumerate() {
            seen.extend_from_slice(&b.frames[i * fl..(i + 1) * fl]);
            assert_eq!(
                b.records[i].track_index as usize,
                cfg.track.index_for_env(i)
            );
            let record = EnvRecord {
                track_index: 0,
                ..b.records[i]
            };
            seen.extend(record.to_bytes());
        }
        if step == steps {
            break;
        }
        let commands: Vec<EnvCommand> = b
            .records
            .iter()
            .map(|r| match r.terminated != 0 || r.truncated != 0 {
                true => EnvCommand::Reset { seed: None },
                false => EnvCommand::Step {
                    omega: 1.0 / 0.6 * 0.2 + 10.0 * r.lateral_error.clamp(-0.1, 0.1),
                    v: None,
                    pan: None,
                },
            })
            .collect();
        b.apply(&commands).unwrap();
    }
    history
}

#[test]
fn a_batch_of_one_matches_every_env_of_a_batch_of_eight_over_lists_and_random_tracks() {
    let list = [
        "random",
        "circle:radius=0.6",
        "random:min_radius=0.5,length=12",
    ];
    let quoted: Vec<String> = list.iter().map(|t| format!("\"{t}\"")).collect();
    let batch_cfg = config(&format!("[{}]", quoted.join(", ")));
    let seeds = [3, 1, 4, 1, 5, 9, 2, 6];
    // 100 steps at 40 steps an episode: two autoresets, each drawing a new random track.
    let batch = rollout(&batch_cfg, &seeds, 4, 100);
    for (i, &seed) in seeds.iter().enumerate() {
        let single_cfg = config(&format!("[{}]", quoted[i % list.len()]));
        let single = rollout(&single_cfg, &[seed], 1, 100);
        assert!(
            single[0] == batch[i],
            "env {i} (seed {seed}, {}) differs between a batch of 1 and a batch of 8",
            list[i % list.len()]
        );
    }
    assert!(
        batch[0] != batch[3],
        "different seeds gave the same episodes"
    );
    assert!(
        batch == rollout(&batch_cfg, &seeds, 1, 100),
        "one thread and four differ"
    );
}

#[test]
fn run_reports_the_drawn_track_seed_and_refuses_a_list_of_several() {
    let dir = std::env::temp_dir().join(format!("linefollow-track-lists-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_sim-server"))
            .args([
                "run",
                "--quiet",
                "--duration",
                "0.2",
                "--resolution",
                "80x60",
                "--out",
            ])
            .arg(dir.join("out"))
            .args(args)
            .output()
            .unwrap()
    };
    let metrics = |args: &[&str]| {
        let o = run(args);
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let text = std::fs::read_to_string(dir.join("out/metrics.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()
    };
    let m = metrics(&["--track", "random:length=12", "--seed", "4"]);
    let seed = m["track_seed"].as_u64().expect("a drawn track has a seed");
    let rebuilt = Track::from_spec(
        &format!("random:seed={seed},length=12").parse().unwrap(),
        Path::new("."),
    )
    .unwrap();
    assert_eq!(m["track_length_m"].as_f64(), Some(rebuilt.length()));
    assert_eq!(
        metrics(&["--track", "random:length=12", "--seed", "4"])["track_seed"].as_u64(),
        Some(seed)
    );
    assert_ne!(
        metrics(&["--track", "random:length=12", "--seed", "5"])["track_seed"].as_u64(),
        Some(seed)
    );
    assert!(metrics(&["--track", "paper"])["track_seed"].is_null());
    let file = dir.join("list.json");
    std::fs::write(&file, r#"{"track": ["paper", "straight"]}"#).unwrap();
    let o = run(&["--config", file.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("`track`") && err.contains("list of 2"),
        "{err}"
    );
    std::fs::write(&file, r#"{"track": ["circle:radius=0.7"]}"#).unwrap();
    let m = metrics(&["--config", file.to_str().unwrap()]);
    assert_eq!(m["track"], "circle:radius=0.7,clockwise=false");
}
