//! Rendering and control-step cost at 80×60, 160×120 and 320×240, each against a memset of the
//! same buffer measured in the same run (the machine is shared: ratios are what counts).
//!
//! Per resolution:
//! - `memset_hot` / `render_hot`: fill / render one buffer over and over (it stays in L1/L2);
//! - `memset_cold` / `render_cold`: the same into a 512 MiB pool of frames, one after the other,
//!   as the server writes a batch (each frame goes out to memory): the write-bandwidth bound;
//! - `step`: one whole environment step as the server runs it (the reference k·Z law on, one
//!   env, one thread): advance, render, sensor, projection, exact Z, the law, the record.
//!
//! `fixed/step 16x12` is the step at a 16×12 camera (the paper's 4:3 view, 12 rows): nearly all of
//! it is the per-env work that does not scale with the pixels; the summary also gives that work as
//! `step − render_hot` per resolution.
//!
//! Times are this thread's CPU time (the machine is shared: preemption is not counted, cache
//! contention still is). Run with `cargo bench -p sim-server --bench render`; the table is printed
//! at the end.

use criterion::{criterion_group, Criterion};
use protocol::{CameraModel, EnvConfig};
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use sim_server::kinematics::Pose;
use sim_server::render::{RenderScratch, Renderer};
use sim_server::track::Track;
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;
use std::sync::Mutex;
use std::time::Duration;

const RESOLUTIONS: [(u32, u32); 3] = [(80, 60), (160, 120), (320, 240)];
/// Larger than every cache level of the machine (L3 included), so a frame written here is written to memory.
const COLD_POOL_BYTES: usize = 512 << 20;

/// Total time and iterations seen by criterion for each benchmark, to print ratios afterwards.
static TOTALS: Mutex<BTreeMap<String, (Duration, u64)>> = Mutex::new(BTreeMap::new());

/// This thread's CPU time: on a shared machine, time spent descheduled is not counted (wall time
/// there measured the other jobs as much as the code).
fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid out-pointer; CLOCK_THREAD_CPUTIME_ID exists on every Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

fn timed(name: String, iters: u64, mut body: impl FnMut(u64)) -> Duration {
    let start = thread_cpu_time();
    for i in 0..iters {
        body(i);
    }
    let elapsed = thread_cpu_time() - start;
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

fn res_name((w, h): (u32, u32)) -> String {
    format!("{w}x{h}")
}

fn frame(c: &mut Criterion) {
    let cfg = EnvConfig::default();
    let track = Track::from_spec(cfg.track.first(), Path::new(".")).unwrap();
    // A pose on the first bend, where the line crosses the view as an arc.
    let (p, heading, _) = track.pose_at(1.2);
    let pose = |i: u64| Pose {
        x: p.x,
        y: p.y + (i % 7) as f64 * 1e-4,
        theta: heading,
    };
    let mut pool = vec![1u8; COLD_POOL_BYTES];
    for (w, h) in RESOLUTIONS {
        let res = res_name((w, h));
        let renderer = Renderer::new(&CameraModel::with_resolution(w, h), &cfg.line);
        let fl = renderer.frame_len();
        let frames_in_pool = COLD_POOL_BYTES / fl;
        let mut buf = vec![0u8; fl];
        let mut scratch = RenderScratch::default();
        let mut group = c.benchmark_group(format!("frame_{res}"));
        group.bench_function("memset_hot", |b| {
            b.iter_custom(|iters| {
                timed(format!("memset_hot {res}"), iters, |i| {
                    buf.fill(black_box(i as u8));
                    black_box(&buf);
                })
            })
        });
        let mut next = 0usize;
        group.bench_function("memset_cold", |b| {
            b.iter_custom(|iters| {
                timed(format!("memset_cold {res}"), iters, |i| {
                    let frame = &mut pool[next * fl..(next + 1) * fl];
                    next = (next + 1) % frames_in_pool;
                    frame.fill(black_box(i as u8));
                    black_box(frame);
                })
            })
        });
        group.bench_function("render_hot", |b| {
            b.iter_custom(|iters| {
                timed(format!("render_hot {res}"), iters, |i| {
                    black_box(renderer.render(&track, black_box(&pose(i)), &mut buf, &mut scratch));
                })
            })
        });
        group.bench_function("render_cold", |b| {
            b.iter_custom(|iters| {
                timed(format!("render_cold {res}"), iters, |i| {
                    let frame = &mut pool[next * fl..(next + 1) * fl];
                    next = (next + 1) % frames_in_pool;
                    black_box(renderer.render(&track, black_box(&pose(i)), frame, &mut scratch));
                })
            })
        });
        group.finish();
    }
}

/// One env stepped under its own reference law (as `sim-server serve` runs it), reset when it ends.
fn bench_step(c: &mut Criterion, group: &str, name: String, camera: CameraModel) {
    let cfg = EnvConfig {
        camera,
        max_steps: 0,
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
    let mut group = c.benchmark_group(group);
    group.bench_function(name.clone(), |b| {
        b.iter_custom(|iters| {
            timed(name.clone(), iters, |_| {
                let r = batch.records[0];
                let cmd = if r.terminated != 0 {
                    EnvCommand::Reset { seed: Some(1) }
                } else {
                    EnvCommand::Step {
                        omega: r.reference_omega,
                        v: None,
                        pan: None,
                    }
                };
                batch.apply(&[cmd]).unwrap();
            })
        })
    });
    group.finish();
}

fn step(c: &mut Criterion) {
    for res in RESOLUTIONS {
        bench_step(
            c,
            "step",
            format!("step {}", res_name(res)),
            CameraModel::with_resolution(res.0, res.1),
        );
    }
    bench_step(
        c,
        "fixed",
        "step 16x12".into(),
        CameraModel::with_resolution(16, 12),
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(20);
    targets = frame, step
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    println!();
    println!(
        "{:>8} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>9} {:>9}",
        "res", "memset", "render", "memset", "render", "ratio", "ratio", "step", "step -"
    );
    println!(
        "{:>8} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>9} {:>9}",
        "", "hot us", "hot us", "cold us", "cold us", "hot", "cold", "us", "render us"
    );
    for res in RESOLUTIONS.map(res_name) {
        let m = |what: &str| mean_ns(&format!("{what} {res}")) / 1e3;
        let (mh, rh, mc, rc, st) = (
            m("memset_hot"),
            m("render_hot"),
            m("memset_cold"),
            m("render_cold"),
            m("step"),
        );
        println!(
            "{res:>8} {mh:>9.3} {rh:>9.3} {mc:>9.3} {rc:>9.3} {:>8.2} {:>8.2} {st:>9.3} {:>9.3}",
            rh / mh,
            rc / mc,
            st - rh
        );
    }
    println!();
    println!(
        "per-env fixed work: the whole step at 16x12 {:.3} us (target <= 0.5)",
        mean_ns("step 16x12") / 1e3
    );
    println!("targets: render 320x240 <= 3x memset, render 80x60 < 1 us, step 80x60 <= 1.5 us, step 320x240 <= 6 us");
}
