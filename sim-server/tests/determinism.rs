//! Bitwise determinism: the same seed gives the same frames and records, whatever the batch size
//! and the number of threads.

use protocol::{EnvConfig, EnvRecord};
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use std::path::Path;

fn config() -> EnvConfig {
    let mut cfg = EnvConfig {
        track: "random:seed=4".parse().unwrap(),
        max_steps: 60,
        ..Default::default()
    };
    cfg.start.lateral_std_m = 0.02;
    cfg.start.heading_std_rad = 0.1;
    cfg.start.random_progress = true;
    // Noise and lighting draw from the same per-env RNG: they must reproduce too.
    cfg.sensor = protocol::config::SensorConfig {
        noise_std: 6.0,
        gain_jitter: 0.2,
        offset_jitter: 10.0,
        ramp_jitter: 20.0,
    };
    cfg
}

/// Runs `seeds.len()` environments closed-loop under the reference k·Z law for `steps` steps,
/// resetting each one when it ends, and returns every frame and record it produced, per env.
fn rollout(seeds: &[u64], threads: usize, steps: usize) -> Vec<(Vec<u8>, Vec<u8>)> {
    let n = seeds.len();
    let mut env = BatchEnv::new(config(), n, threads, Path::new(".")).unwrap();
    let mut law = controllers::ControllerSpec::reference(env.config(), Some(12.0));
    law.threshold = 128;
    env.set_reference(Some(&law)).unwrap();
    let mut b = OwnedBatch::new(env);
    let fl = b.env.frame_len();
    let mut history = vec![(Vec::new(), Vec::new()); n];
    let record = |b: &OwnedBatch, history: &mut Vec<(Vec<u8>, Vec<u8>)>| {
        for (i, (frames, records)) in history.iter_mut().enumerate() {
            frames.extend_from_slice(&b.frames[i * fl..(i + 1) * fl]);
            records.extend(EnvRecord::to_bytes(&b.records[i]));
        }
    };
    let resets: Vec<EnvCommand> = seeds
        .iter()
        .map(|&s| EnvCommand::Reset { seed: Some(s) })
        .collect();
    b.apply(&resets).unwrap();
    record(&b, &mut history);
    for _ in 0..steps {
        let commands: Vec<EnvCommand> =
            b.records.iter().map(EnvCommand::follow_reference).collect();
        b.apply(&commands).unwrap();
        record(&b, &mut history);
    }
    history
}

#[test]
fn same_seed_twice_gives_bit_identical_frames_and_records() {
    let a = rollout(&[7, 8], 2, 150);
    let b = rollout(&[7, 8], 2, 150);
    assert!(a == b, "two runs with the same seeds differ");
    assert!(
        a[0] != a[1],
        "different seeds should give different episodes"
    );
}

#[test]
fn batch_of_one_matches_every_env_of_a_batch_of_eight_on_four_threads() {
    let seeds = [3, 1, 4, 1, 5, 9, 2, 6];
    let batch = rollout(&seeds, 4, 150);
    for (i, &seed) in seeds.iter().enumerate() {
        let single = rollout(&[seed], 1, 150);
        assert!(
            single[0] == batch[i],
            "env {i} (seed {seed}) differs between a batch of 1 and a batch of 8"
        );
    }
}

#[test]
fn reset_without_seed_continues_the_stream_and_episodes_still_reproduce() {
    // Both runs reset several times without a seed (after truncation at 60 steps): identical.
    let a = rollout(&[11], 1, 200);
    let b = rollout(&[11], 3, 200);
    assert!(a == b);
}
