//! State snapshots: a restored environment replays bit-exactly; a blob that does not fit is
//! refused with a reason and changes nothing.

use controllers::ControllerSpec;
use protocol::config::SensorConfig;
use protocol::randomization_robot::RobotRandomization;
use protocol::{EnvConfig, EnvRecord, ReferenceLaw};
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use std::path::Path;

/// Every random item on: sensor noise, lighting, and the robot randomization. (The world's
/// randomization items join here, one line each, so the round trip covers them too.)
fn randomized(mut cfg: EnvConfig) -> EnvConfig {
    cfg.sensor = SensorConfig {
        noise_std: 6.0,
        gain_jitter: 0.2,
        offset_jitter: 10.0,
        ramp_jitter: 20.0,
    };
    cfg.randomization.robot = RobotRandomization {
        slip: Some(0.2),
        speed_noise_std: Some(0.01),
        omega_noise_std: Some(0.1),
        latency_min_steps: Some(1),
        latency_max_steps: Some(3),
    };
    cfg
}

fn config(law: ReferenceLaw) -> EnvConfig {
    let mut cfg = EnvConfig {
        track: "random:seed=4".parse().unwrap(),
        max_steps: 50,
        reference_law: law,
        ..Default::default()
    };
    (cfg.camera.width, cfg.camera.height) = (80, 60);
    cfg.start.lateral_std_m = 0.02;
    cfg.start.heading_std_rad = 0.1;
    cfg.start.random_progress = true;
    randomized(cfg)
}

fn batch(cfg: EnvConfig, n: usize) -> OwnedBatch {
    let mut env = BatchEnv::new(cfg, n, 2, Path::new(".")).unwrap();
    let law = ControllerSpec::reference(env.config(), None);
    env.set_reference(Some(&law)).unwrap();
    let mut b = OwnedBatch::new(env);
    b.apply(
        &(0..n as u64)
            .map(|s| EnvCommand::Reset {
                seed: Some(100 + s),
            })
            .collect::<Vec<_>>(),
    )
    .unwrap();
    b
}

/// `steps` closed-loop steps under each env's reference law (pan included), resetting an env
/// whose episode ended: every frame and record, per env.
fn run(b: &mut OwnedBatch, steps: usize) -> Vec<(Vec<u8>, Vec<u8>)> {
    let n = b.env.num_envs();
    let fl = b.env.frame_len();
    let mut history = vec![(Vec::new(), Vec::new()); n];
    for _ in 0..steps {
        let commands: Vec<EnvCommand> = b
            .records
            .iter()
            .map(|r| match r.terminated != 0 || r.truncated != 0 {
                true => EnvCommand::Reset { seed: None },
                false => EnvCommand::Step {
                    omega: r.reference_omega,
                    v: Some(r.reference_v),
                    pan: Some(r.reference_pan),
                },
            })
            .collect();
        b.apply(&commands).unwrap();
        for (i, (frames, records)) in history.iter_mut().enumerate() {
            frames.extend_from_slice(&b.frames[i * fl..(i + 1) * fl]);
            records.extend(EnvRecord::to_bytes(&b.records[i]));
        }
    }
    history
}

fn states(b: &OwnedBatch) -> Vec<Vec<u8>> {
    (0..b.env.num_envs()).map(|i| b.env.get_state(i)).collect()
}

/// Restores `which` envs from `blobs` and puts back the records the snapshots were taken with
/// (the commands of `run` are read from them, as a client keeps the observation with its snapshot).
fn restore(b: &mut OwnedBatch, blobs: &[Vec<u8>], records: &[EnvRecord], which: &[usize]) {
    let pairs: Vec<(usize, &[u8])> = which.iter().map(|&i| (i, blobs[i].as_slice())).collect();
    b.env.set_states(&pairs).unwrap();
    for &i in which {
        b.records[i] = records[i];
    }
}

#[test]
fn a_restored_batch_replays_bit_exactly_under_every_reference_law() {
    for law in ReferenceLaw::ALL {
        let mut b = batch(config(law), 4);
        run(&mut b, 20);
        let (blobs, records) = (states(&b), b.records.clone());
        // 45 steps cross the episode end at 50 (an autoreset with the continued RNG stream).
        let first = run(&mut b, 45);
        restore(&mut b, &blobs, &records, &[0, 1, 2, 3]);
        let again = run(&mut b, 45);
        for i in 0..4 {
            assert!(
                first[i] == again[i],
                "{law:?}: env {i} does not replay after the restore"
            );
        }
        let later = run(&mut b, 45);
        assert!(
            later[0] != first[0],
            "{law:?}: the test would pass without a restore"
        );
    }
}

#[test]
fn restoring_only_some_envs_replays_them_and_leaves_the_others_going() {
    let mut b = batch(config(ReferenceLaw::Kz), 4);
    run(&mut b, 10);
    let (blobs, records) = (states(&b), b.records.clone());
    let first = run(&mut b, 30);
    let untouched = [b.env.get_state(0), b.env.get_state(2)];
    restore(&mut b, &blobs, &records, &[1, 3]);
    assert_eq!(
        [b.env.get_state(0), b.env.get_state(2)],
        untouched,
        "an env that was not named changed"
    );
    let again = run(&mut b, 30);
    assert!(
        again[1] == first[1] && again[3] == first[3],
        "a restored env does not replay"
    );
    assert!(
        again[0] != first[0] && again[2] != first[2],
        "an env that was not restored replayed"
    );
}

#[test]
fn a_snapshot_moves_to_another_env_and_to_a_single_env_batch() {
    let mut b = batch(config(ReferenceLaw::Section6), 3);
    run(&mut b, 15);
    let (blobs, records) = (states(&b), b.records.clone());
    let first = run(&mut b, 25);
    // Env 0's state in env 2 of the same batch, and in a batch of one: env 0's continuation.
    b.env.set_states(&[(2, &blobs[0])]).unwrap();
    b.records[2] = records[0];
    assert!(
        run(&mut b, 25)[2] == first[0],
        "env 0's snapshot does not replay in env 2"
    );
    let mut single = batch(config(ReferenceLaw::Section6), 1);
    single.env.set_states(&[(0, &blobs[0])]).unwrap();
    single.records[0] = records[0];
    assert!(
        run(&mut single, 25)[0] == first[0],
        "env 0's snapshot does not replay in a batch of one"
    );
}

fn refusal(b: &mut OwnedBatch, blobs: &[(usize, &[u8])]) -> String {
    let before = states(b);
    let e = b.env.set_states(blobs).unwrap_err();
    assert_eq!(states(b), before, "a refused restore changed an env ({e})");
    e.to_string()
}

#[test]
fn truncated_corrupt_and_foreign_blobs_are_refused_naming_why_and_change_nothing() {
    let mut b = batch(config(ReferenceLaw::Kz), 2);
    run(&mut b, 5);
    let good = b.env.get_state(0);
    run(&mut b, 5);
    let cut = &good[..good.len() - 1];
    let mut flipped = good.clone();
    *flipped.last_mut().unwrap() ^= 0x10;
    let mut format = good.clone();
    format[8] ^= 0x7f;
    let mut protocol = good.clone();
    protocol[12] ^= 0x7f;
    for (blob, why) in [
        (&good[..3], "not a linefollow state snapshot"),
        (&[0x42u8; 64][..], "not a linefollow state snapshot"),
        (&good[..20], "truncated"),
        (cut, "truncated"),
        (&flipped[..], "corrupt"),
        (&format[..], "snapshot format version"),
        (&protocol[..], "protocol version"),
    ] {
        let msg = refusal(&mut b, &[(1, blob)]);
        assert!(
            msg.contains("states[1]") && msg.contains(why),
            "expected `{why}`: {msg}"
        );
    }
    // A good blob with a bad one: neither is applied.
    let msg = refusal(&mut b, &[(0, &good), (1, cut)]);
    assert!(msg.contains("states[1]"), "{msg}");
    assert!(refusal(&mut b, &[(2, &good)]).contains("outside [0, 1]"));
    assert!(refusal(&mut b, &[(0, &good), (0, &good)]).contains("given twice"));
}

#[test]
fn a_blob_from_another_configuration_or_law_is_refused_naming_the_difference() {
    let theirs = |cfg: EnvConfig| batch(cfg, 1).env.get_state(0);
    let mut ours = batch(config(ReferenceLaw::Kz), 1);
    let mut small = config(ReferenceLaw::Kz);
    small.camera.width = 64;
    let msg = refusal(&mut ours, &[(0, &theirs(small))]);
    assert!(
        msg.contains("camera.width is 64 in the snapshot, 80 here"),
        "{msg}"
    );
    let mut track = config(ReferenceLaw::Kz);
    track.track = "circle:radius=0.8".parse().unwrap();
    let msg = refusal(&mut ours, &[(0, &theirs(track))]);
    assert!(msg.contains("track is") && msg.contains("circle"), "{msg}");
    let msg = refusal(&mut ours, &[(0, &theirs(config(ReferenceLaw::Paper)))]);
    assert!(msg.contains("reference_law"), "{msg}");
    let mut no_law = BatchEnv::new(config(ReferenceLaw::Kz), 1, 1, Path::new(".")).unwrap();
    no_law
        .apply(
            &[EnvCommand::Reset { seed: Some(1) }],
            &mut vec![0; 80 * 60],
            &mut [EnvRecord::default()],
        )
        .unwrap();
    let msg = refusal(&mut ours, &[(0, &no_law.get_state(0))]);
    assert!(
        msg.contains("reference_law is null in the snapshot"),
        "{msg}"
    );
}
