//! The cost of each item of the randomized world, against the clean step in the same run.
//!
//! Each case is one whole headless control step at 320×240 on one core (advance the robot,
//! render, the record) on the paper track, steered by the k·Z law the server runs on each frame;
//! `clean` has every item off, `full` is `randomization = "full"`, the others each item alone at
//! its `full` value (`RandomizationConfig::each_item_alone`). Only the steps are timed: the
//! resets (which draw an episode's world) are timed apart and printed as their own column.
//!
//! Run with `cargo bench -p sim-server --bench randomization`; the ratios to `clean` are printed
//! at the end (target: `full` at most 4 × `clean`).

use criterion::{criterion_group, Criterion};
use protocol::{EnvConfig, RandomizationConfig, RandomizationPreset};
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Total step time and steps, and total reset time and resets, of each case.
static TOTALS: Mutex<BTreeMap<String, (Duration, u64, Duration, u64)>> =
    Mutex::new(BTreeMap::new());

fn cases() -> Vec<(String, RandomizationConfig)> {
    let mut cases = vec![
        ("clean".to_string(), RandomizationConfig::default()),
        (
            "full".to_string(),
            RandomizationConfig::preset(RandomizationPreset::Full),
        ),
    ];
    cases.extend(RandomizationConfig::each_item_alone());
    cases
}

fn steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("randomized_step_320x240");
    for (name, randomization) in cases() {
        let cfg = EnvConfig {
            randomization,
            max_steps: 1000,
            ..Default::default()
        };
        let mut env = BatchEnv::new(cfg, 1, 1, Path::new(".")).unwrap();
        env.set_reference(Some(&controllers::ControllerSpec::reference(
            env.config(),
            None,
        )))
        .unwrap();
        let mut batch = OwnedBatch::new(env);
        batch.apply(&[EnvCommand::Reset { seed: Some(1) }]).unwrap();
        group.bench_function(&name, |b| {
            b.iter_custom(|iters| {
                let (mut stepping, mut resetting, mut resets) = (Duration::ZERO, Duration::ZERO, 0);
                for _ in 0..iters {
                    let r = batch.records[0];
                    if r.terminated != 0 || r.truncated != 0 {
                        let start = Instant::now();
                        batch.apply(&[EnvCommand::Reset { seed: None }]).unwrap();
                        resetting += start.elapsed();
                        resets += 1;
                    }
                    let omega = if r.reference_omega.is_finite() {
                        r.reference_omega
                    } else {
                        0.0
                    };
                    let start = Instant::now();
                    batch
                        .apply(&[EnvCommand::Step {
                            omega,
                            v: None,
                            pan: None,
                        }])
                        .unwrap();
                    stepping += start.elapsed();
                }
                let mut totals = TOTALS.lock().unwrap();
                let entry = totals.entry(name.clone()).or_default();
                entry.0 += stepping;
                entry.1 += iters;
                entry.2 += resetting;
                entry.3 += resets;
                stepping
            })
        });
    }
    group.finish();
}

criterion_group!(benches, steps);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    let totals = TOTALS.lock().unwrap();
    let mean_us = |name: &str| {
        totals
            .get(name)
            .map(|(d, n, _, _)| d.as_secs_f64() * 1e6 / *n as f64)
    };
    let reset_us = |name: &str| {
        totals
            .get(name)
            .filter(|t| t.3 > 0)
            .map(|(_, _, d, n)| d.as_secs_f64() * 1e6 / *n as f64)
    };
    let Some(clean) = mean_us("clean") else {
        return;
    };
    println!();
    println!(
        "{:<36} {:>10} {:>8} {:>12}",
        "case (320x240, one core)", "us/step", "x clean", "us/reset"
    );
    for (name, _) in cases() {
        if let Some(us) = mean_us(&name) {
            let reset = reset_us(&name).map_or("-".to_string(), |r| format!("{r:.0}"));
            println!("{name:<36} {us:>10.2} {:>8.2} {reset:>12}", us / clean);
        }
    }
    if let Some(full) = mean_us("full") {
        println!("full / clean = {:.2} (target <= 4)", full / clean);
    }
}
