//! Speed work must not change a pixel: closed-loop rollouts on several tracks, resolutions, line
//! styles, laws (the paper's pans the camera) and sensor settings, hashed frame by frame and record
//! by record, against pinned hashes (CHANGELOG.md records when and why each was renewed; the two
//! `randomization full` rollouts pin the read noise read from its table in raster order,
//! `tests/randomization.rs` pins its statistics; the track fields `track_seed` and `track_index`
//! are left out of the record hash and checked apart). A failure here means a frame or a record
//! changed; if that is ever done on purpose,
//! the paper-prediction tests must pass and the change be documented before the hashes are renewed
//! (`LINEFOLLOW_PRINT_GOLDEN=1 cargo test -p sim-server --test golden_frames -- --nocapture`).

use protocol::config::{LineStyle, ReferenceLaw, SensorConfig};
use protocol::randomization::{RandomizationConfig, RandomizationPreset};
use protocol::{CameraModel, EnvConfig, EnvRecord};
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use std::path::Path;

struct Case {
    name: &'static str,
    config: EnvConfig,
    /// CRC-32 of every frame, then of every record, in step order.
    frames_crc: u32,
    records_crc: u32,
}

const ENVS: usize = 3;

fn config(track: &str, (w, h): (u32, u32), law: ReferenceLaw) -> EnvConfig {
    let mut cfg = EnvConfig {
        track: track.parse().unwrap(),
        camera: CameraModel::with_resolution(w, h),
        max_steps: 120,
        reference_law: law,
        ..Default::default()
    };
    cfg.start.lateral_std_m = 0.015;
    cfg.start.heading_std_rad = 0.15;
    cfg.start.random_progress = true;
    cfg
}

fn noisy() -> SensorConfig {
    SensorConfig {
        noise_std: 6.0,
        gain_jitter: 0.2,
        offset_jitter: 10.0,
        ramp_jitter: 20.0,
    }
}

fn cases() -> Vec<Case> {
    let example = concat!(env!("CARGO_MANIFEST_DIR"), "/tracks/example.json");
    let mut dark = config("circle:radius=0.6", (320, 240), ReferenceLaw::Section6);
    dark.line = LineStyle {
        width_m: 0.05,
        line_level: 25,
        ground_level: 200,
    };
    let mut low_camera = config("s-curve:radius=0.5", (160, 120), ReferenceLaw::Kz);
    // A shallow tilt puts the horizon inside the image: sky rows and the band's far end.
    low_camera.camera.tilt_deg = 20.0;
    low_camera.camera.mount_height_m = 0.12;
    low_camera.reference_horizon_m = 0.4;
    let mut noisy_random = config("random:seed=4", (160, 120), ReferenceLaw::Section6);
    noisy_random.sensor = noisy();
    let mut noisy_paper = config("paper", (80, 60), ReferenceLaw::Paper);
    noisy_paper.sensor = noisy();
    let mut wide_file = config(example, (80, 60), ReferenceLaw::Kz);
    wide_file.line.width_m = 0.12;
    // The randomized world's frames, full preset.
    let full = |track: &str, res: (u32, u32), law: ReferenceLaw| EnvConfig {
        randomization: RandomizationConfig::preset(RandomizationPreset::Full),
        ..config(track, res, law)
    };
    vec![
        Case {
            name: "paper 320x240 kz, randomization full",
            config: full("paper", (320, 240), ReferenceLaw::Kz),
            frames_crc: 0x7ef8513a,
            records_crc: 0xb7340400,
        },
        Case {
            name: "random 80x60 section6, randomization full",
            config: full("random:seed=4", (80, 60), ReferenceLaw::Section6),
            frames_crc: 0x9ef2c93f,
            records_crc: 0xbff4b16f,
        },
        Case {
            name: "paper 320x240 kz",
            config: config("paper", (320, 240), ReferenceLaw::Kz),
            frames_crc: 0xf48ae28f,
            records_crc: 0x811667a3,
        },
        Case {
            name: "paper 320x240 paper law (pan)",
            config: config("paper", (320, 240), ReferenceLaw::Paper),
            frames_crc: 0xfc9cd2b2,
            records_crc: 0xe58c62dc,
        },
        Case {
            name: "paper 80x60 paper law, noisy",
            config: noisy_paper,
            frames_crc: 0xbba277b5,
            records_crc: 0x643dd634,
        },
        Case {
            name: "random 160x120 section6, noisy",
            config: noisy_random,
            frames_crc: 0x78e14ce4,
            records_crc: 0x6782bab7,
        },
        Case {
            name: "circle 320x240 dark wide line",
            config: dark,
            frames_crc: 0x0dd903c4,
            records_crc: 0xd4decfe9,
        },
        Case {
            name: "s-curve 160x120 horizon in view",
            config: low_camera,
            // Its envs reach the track's end, which now ends the episode (`end_of_track`):
            // with that rule off, frames and records are the old 0xd569a882, 0xd45fcd64.
            frames_crc: 0x56c7694a,
            records_crc: 0xfd999065,
        },
        Case {
            name: "file track 80x60 wide line",
            config: wide_file,
            frames_crc: 0x09888199,
            records_crc: 0x63c6e1c6,
        },
        Case {
            name: "straight 640x480 kz",
            config: config("straight", (640, 480), ReferenceLaw::Kz),
            frames_crc: 0x619900fe,
            records_crc: 0xf024d339,
        },
    ]
}

/// Runs `ENVS` environments for `steps` steps under the reference law with a deterministic
/// weave added to ω (so poses leave the line, lose it and come back), resetting each when it ends.
/// What a rollout went through, so the test can check that it covers what it claims to.
#[derive(Default)]
struct Seen {
    panned: bool,
    line_lost: bool,
    ended: bool,
}

fn rollout(cfg: &EnvConfig, steps: usize, seen: &mut Seen) -> (u32, u32) {
    let mut env =
        BatchEnv::new(cfg.clone(), ENVS, 2, Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap();
    env.set_reference(Some(&controllers::ControllerSpec::reference(
        env.config(),
        None,
    )))
    .unwrap();
    let mut b = OwnedBatch::new(env);
    let (mut frames, mut records) = (crc32fast::Hasher::new(), crc32fast::Hasher::new());
    let mut absorb = |b: &OwnedBatch| {
        frames.update(&b.frames);
        for r in &b.records {
            // The record as it was before the track fields: one track, so they are known.
            let bytes = EnvRecord::to_bytes(r);
            let at = std::mem::offset_of!(EnvRecord, track_seed);
            records.update(&bytes[..at]);
            records.update(&bytes[at + 16..]);
            assert_eq!(r.track_index, 0);
            let seed = match cfg.track.first() {
                protocol::TrackSpec::Random { seed: Some(s), .. } => *s as i64,
                _ => -1,
            };
            assert_eq!(r.track_seed, seed);
            seen.panned |= r.pan != 0.0;
            seen.line_lost |= r.line_visible == 0;
            seen.ended |= r.terminated != 0 || r.truncated != 0;
        }
    };
    b.apply(
        &(0..ENVS as u64)
            .map(|i| EnvCommand::Reset {
                seed: Some(100 + i),
            })
            .collect::<Vec<_>>(),
    )
    .unwrap();
    absorb(&b);
    for k in 0..steps {
        let commands: Vec<EnvCommand> = b
            .records
            .iter()
            .enumerate()
            .map(|(i, r)| {
                if r.terminated != 0 || r.truncated != 0 {
                    EnvCommand::Reset { seed: None }
                } else {
                    let weave = 0.6 * ((k as f64) * 0.11 + i as f64).sin();
                    let pan = r.reference_pan.is_finite().then_some(r.reference_pan);
                    EnvCommand::Step {
                        omega: r.reference_omega + weave,
                        v: r.reference_v.is_finite().then_some(r.reference_v),
                        pan,
                    }
                }
            })
            .collect();
        b.apply(&commands).unwrap();
        absorb(&b);
    }
    (frames.finalize(), records.finalize())
}

#[test]
fn frames_and_records_are_bit_identical_to_the_pre_speed_work_code() {
    let print = std::env::var_os("LINEFOLLOW_PRINT_GOLDEN").is_some();
    let mut failures = Vec::new();
    let mut seen = Seen::default();
    for case in cases() {
        let steps = if case.config.camera.width > 320 {
            60
        } else {
            300
        };
        let (frames, records) = rollout(&case.config, steps, &mut seen);
        if print {
            println!(
                "{:?}: frames_crc: {frames:#010x}, records_crc: {records:#010x}",
                case.name
            );
        }
        if (frames, records) != (case.frames_crc, case.records_crc) {
            failures.push(format!("{}: frames {frames:#010x} (golden {:#010x}), records {records:#010x} (golden {:#010x})", case.name, case.frames_crc, case.records_crc));
        }
    }
    assert!(
        seen.panned && seen.line_lost && seen.ended,
        "the rollouts no longer pan the camera, lose the line and end episodes"
    );
    assert!(
        failures.is_empty(),
        "output changed:\n{}",
        failures.join("\n")
    );
}
