//! The reference laws the server serves per frame are the very laws `sim-server run` drives:
//! replaying the served ω (with its V and pan) gives `run`'s ω sequence bit for bit, and the same episode figures.

use clap::Parser;
use controllers::ControllerSpec;
use protocol::{EnvConfig, Perception, ReferenceLaw};
use sim_server::cli::run::RunArgs;
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use sim_server::metrics::EpisodeFigures;
use sim_server::runner::{run_closed_loop, Summary};
use std::path::Path;

const SEED: u64 = 3;

#[derive(Parser)]
struct RunCommand {
    #[command(flatten)]
    args: RunArgs,
}
const STEPS: usize = 600;

fn config(law: ReferenceLaw) -> EnvConfig {
    config_perceiving(law, Perception::Image)
}

fn config_perceiving(law: ReferenceLaw, perception: Perception) -> EnvConfig {
    let mut cfg = EnvConfig {
        track: "paper".parse().unwrap(),
        reference_law: law,
        reference_perception: perception,
        max_steps: 0,
        ..Default::default()
    };
    cfg.start.lateral_std_m = 0.02;
    cfg.start.heading_std_rad = 0.1;
    cfg.sensor = protocol::config::SensorConfig {
        noise_std: 10.0,
        gain_jitter: 0.2,
        offset_jitter: 10.0,
        ramp_jitter: 30.0,
    };
    cfg
}

/// Environment `at` of a batch of three (the others on other seeds), driven by its served reference ω:
/// the ω of every state and the last record.
fn served(cfg: &EnvConfig, at: usize) -> (Vec<f64>, protocol::EnvRecord) {
    let (omegas, last, lost) = served_until_lost(cfg, at);
    assert!(!lost, "the law lost the line: pick an easier case");
    (omegas, last)
}

/// As [`served`], stopping where env `at` loses the line (the flag says whether it did).
fn served_until_lost(cfg: &EnvConfig, at: usize) -> (Vec<f64>, protocol::EnvRecord, bool) {
    let mut env = BatchEnv::new(cfg.clone(), 3, 2, Path::new(".")).unwrap();
    env.set_reference(Some(&ControllerSpec::reference(cfg, None)))
        .unwrap();
    let mut b = OwnedBatch::new(env);
    let mut seeds = [SEED + 10, SEED + 20, SEED + 30];
    seeds[at] = SEED;
    b.apply(&seeds.map(|s| EnvCommand::Reset { seed: Some(s) }))
        .unwrap();
    let mut omegas = vec![b.records[at].reference_omega];
    for _ in 0..STEPS {
        // The law's V and pan too (the paper law modulates both; the others ask for V0 and hold the pan).
        let commands: Vec<EnvCommand> = b
            .records
            .iter()
            .map(|r| EnvCommand::Step {
                omega: r.reference_omega,
                v: Some(r.reference_v),
                pan: Some(r.reference_pan),
            })
            .collect();
        b.apply(&commands).unwrap();
        if b.records[at].terminated != 0 {
            return (omegas, b.records[at], true);
        }
        omegas.push(b.records[at].reference_omega);
    }
    (omegas, b.records[at], false)
}

#[test]
fn served_reference_omega_equals_run_controller_omega_bit_for_bit() {
    for (law, perception) in ReferenceLaw::ALL
        .into_iter()
        .flat_map(|law| Perception::ALL.map(|p| (law, p)))
    {
        let cfg = config_perceiving(law, perception);
        // `sim-server run --controller LAW --perception P` with its defaults, as the command line
        // resolves them.
        let args = RunCommand::try_parse_from([
            "run",
            "--controller",
            law.name(),
            "--perception",
            perception.name(),
        ])
        .unwrap()
        .args;
        let mut policy = args.controller_spec(&cfg).build(&cfg).unwrap();
        let run = run_closed_loop(
            cfg.clone(),
            Path::new("."),
            policy.as_mut(),
            STEPS,
            SEED,
            None,
            |_| {},
        )
        .unwrap();
        let run_omegas: Vec<u64> = run.samples.iter().map(|s| s.omega.to_bits()).collect();
        let (served_omegas, last) = served(&cfg, 1);
        let served_omegas: Vec<u64> = served_omegas.iter().map(|w| w.to_bits()).collect();
        assert_eq!(run_omegas.len(), STEPS + 1);
        let first_difference = run_omegas
            .iter()
            .zip(&served_omegas)
            .position(|(a, b)| a != b);
        assert_eq!(
            first_difference,
            None,
            "{} ({}): the served ω departs from run's",
            law.name(),
            perception.name()
        );
        assert!(
            served_omegas
                .iter()
                .any(|&w| f64::from_bits(w).abs() > 0.05),
            "{}: the law must actually steer",
            law.name()
        );
        // The same episode, so the same figures in run's summary and in the served record.
        assert_eq!(Summary::of(&run).episode, EpisodeFigures::of_record(&last));
        assert_eq!(Summary::of(&run).progress_m, last.progress);
    }
}

#[test]
fn the_two_laws_serve_different_omegas() {
    let (kz, _) = served(&config(ReferenceLaw::Kz), 0);
    let (s6, _) = served(&config(ReferenceLaw::Section6), 0);
    assert!(
        kz.iter().zip(&s6).any(|(a, b)| a != b),
        "reference_law changed nothing"
    );
}

/// The same config under white patches, crossing and parallel lines (suite v3's `distractors`).
fn with_distractors(mut cfg: EnvConfig) -> EnvConfig {
    cfg.randomization.line.crossing_rate_per_m = Some(0.5);
    cfg.randomization.line.distractor_rate_per_m = Some(0.5);
    cfg.randomization.line.patch_rate_per_m = Some(0.5);
    cfg
}

#[test]
fn exact_perception_reference_is_blind_to_distractors_and_image_perception_is_not() {
    for law in ReferenceLaw::ALL {
        let exact = config_perceiving(law, Perception::Exact);
        let (clean, _) = served(&exact, 0);
        let (distracted, _) = served(&with_distractors(exact), 0);
        assert_eq!(
            clean.iter().map(|w| w.to_bits()).collect::<Vec<_>>(),
            distracted.iter().map(|w| w.to_bits()).collect::<Vec<_>>(),
            "{}: exact perception saw the distractors",
            law.name()
        );
    }
    // The control: the frame-reading law does see them, so the distractors are in view.
    let image = config(ReferenceLaw::Section6);
    let (clean, _) = served(&image, 0);
    let (distracted, _, lost) = served_until_lost(&with_distractors(image), 0);
    assert!(lost || clean.iter().zip(&distracted).any(|(a, b)| a != b));
}
