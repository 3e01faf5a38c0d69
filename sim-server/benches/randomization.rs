//! The cost of each item of the randomized world, against the clean step in the same run.
//!
//! Each case is one whole headless control step at 320×240 on one core (advance the robot,
//! render, the reference law's record) on the paper track, turning a little faster than the line
//! so the picture moves; `clean` has every item off, `full` is `randomization = "full"`, the
//! others each item alone at its `full` value (`RandomizationConfig::each_item_alone`).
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

/// Total time and iterations of each case, for the ratios printed afterwards.
static TOTALS: Mutex<BTreeMap<String, (Duration, u64)>> = Mutex::new(BTreeMap::new());

fn cases() -> Vec<(String, RandomizationConfig)> {
    let mut cases = vec![("clean".to_string(), RandomizationConfig::default()), ("full".to_string(), RandomizationConfig::preset(RandomizationPreset::Full))];
    cases.extend(RandomizationConfig::each_item_alone());
    cases
}

fn steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("randomized_step_320x240");
    for (name, randomization) in cases() {
        let cfg = EnvConfig { randomization, max_steps: 400, ..Default::default() };
        let mut batch = OwnedBatch::new(BatchEnv::new(cfg, 1, 1, Path::new(".")).unwrap());
        batch.apply(&[EnvCommand::Reset { seed: Some(1) }]).unwrap();
        group.bench_function(&name, |b| {
            b.iter_custom(|iters| {
                let start = Instant::now();
                for _ in 0..iters {
                    let r = batch.records[0];
                    let command = if r.terminated != 0 || r.truncated != 0 { EnvCommand::Reset { seed: None } } else { EnvCommand::Step { omega: 0.3, v: None, pan: None } };
                    batch.apply(&[command]).unwrap();
                }
                let elapsed = start.elapsed();
                let mut totals = TOTALS.lock().unwrap();
                let entry = totals.entry(name.clone()).or_default();
                entry.0 += elapsed;
                entry.1 += iters;
                elapsed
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
    let mean_us = |name: &str| totals.get(name).map(|(d, n)| d.as_secs_f64() * 1e6 / *n as f64);
    let Some(clean) = mean_us("clean") else { return };
    println!();
    println!("{:<36} {:>10} {:>8}", "case (320x240, one core)", "us/step", "x clean");
    for (name, _) in cases() {
        if let Some(us) = mean_us(&name) {
            println!("{name:<36} {us:>10.2} {:>8.2}", us / clean);
        }
    }
    if let Some(full) = mean_us("full") {
        println!("full / clean = {:.2} (target <= 4)", full / clean);
    }
}
