//! Rendering and control-step throughput, each against a baseline measured in the same run.
//!
//! - `frame/memset` fills the 320×240 frame buffer with one value: the floor for writing a frame.
//! - `frame/render_paper_track` renders the same buffer from a pose on the paper track.
//! - `control_step/*` is one whole control step on one core: advance the robot, render, measure
//!   the horizon row and apply ω = k·Z.
//!
//! Run with `cargo bench -p sim-server --bench render`; the ratios are printed at the end.

use criterion::{criterion_group, Criterion};
use controllers::{Horizon, KzLaw, KzParams, Observation, Perception, Policy};
use protocol::{CameraModel, EnvConfig};
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use sim_server::kinematics::Pose;
use sim_server::render::{RenderScratch, Renderer};
use sim_server::track::Track;
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Total time and iterations seen by criterion for each benchmark, to print ratios afterwards.
static TOTALS: Mutex<BTreeMap<&'static str, (Duration, u64)>> = Mutex::new(BTreeMap::new());

fn timed(name: &'static str, iters: u64, mut body: impl FnMut(u64)) -> Duration {
    let start = Instant::now();
    for i in 0..iters {
        body(i);
    }
    let elapsed = start.elapsed();
    let mut totals = TOTALS.lock().unwrap();
    let entry = totals.entry(name).or_default();
    entry.0 += elapsed;
    entry.1 += iters;
    elapsed
}

fn mean_ns(name: &str) -> f64 {
    let totals = TOTALS.lock().unwrap();
    let (d, n) = totals[name];
    d.as_nanos() as f64 / n as f64
}

fn frame(c: &mut Criterion) {
    let cfg = EnvConfig::default();
    let track = Track::from_spec(&cfg.track, Path::new(".")).unwrap();
    let renderer = Renderer::new(&cfg.camera, &cfg.line);
    let mut buf = vec![0u8; renderer.frame_len()];
    let mut scratch = RenderScratch::default();
    let mut group = c.benchmark_group("frame");
    group.bench_function("memset", |b| {
        b.iter_custom(|iters| timed("memset", iters, |i| {
            buf.fill(black_box(i as u8));
            black_box(&buf);
        }))
    });
    // A pose on the first bend, where the line crosses the view as an arc.
    let (p, heading, _) = track.pose_at(1.2);
    group.bench_function("render_paper_track", |b| {
        b.iter_custom(|iters| timed("render", iters, |i| {
            let pose = Pose { x: p.x, y: p.y + (i % 7) as f64 * 1e-4, theta: heading };
            black_box(renderer.render(&track, black_box(&pose), &mut buf, &mut scratch));
        }))
    });
    group.finish();
}

fn control_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("control_step");
    for (name, camera) in [("control_320x240", CameraModel::default()), ("control_80x60", CameraModel::with_resolution(80, 60))] {
        let cfg = EnvConfig { camera: camera.clone(), max_steps: 0, ..Default::default() };
        let mut batch = OwnedBatch::new(BatchEnv::new(cfg, 1, 1, Path::new(".")).unwrap());
        batch.apply(&[EnvCommand::Reset { seed: Some(1) }]).unwrap();
        let params = KzParams::new(&camera, 12.8, 0.2, Horizon::Metres(0.25), 128).unwrap();
        let mut law = KzLaw::new(params, &camera, Perception::Image);
        group.bench_function(name, |b| {
            b.iter_custom(|iters| timed(name, iters, |_| {
                let action = law.act(&Observation { frame: batch.frame(0), exact: None, pan: 0.0 });
                batch.apply(&[EnvCommand::Step { omega: action.omega, v: None, pan: None }]).unwrap();
                if batch.records[0].terminated != 0 {
                    batch.apply(&[EnvCommand::Reset { seed: Some(1) }]).unwrap();
                }
            }))
        });
    }
    group.finish();
}

criterion_group!(benches, frame, control_step);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    let (memset, render) = (mean_ns("memset"), mean_ns("render"));
    println!();
    println!("render 320x240 frame: {:.2} us, memset of the same buffer: {:.2} us, ratio {:.2} (target <= 3)", render / 1e3, memset / 1e3, render / memset);
    for name in ["control_320x240", "control_80x60"] {
        println!("{name}: {:.2} us per step = {:.0} steps/s on one core (target >= 30000 at 320x240)", mean_ns(name) / 1e3, 1e9 / mean_ns(name));
    }
}
