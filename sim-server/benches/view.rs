//! The cost of one episode picture (`sim_server::view::draw`) beside the step it shows, both
//! measured in this run (the machine is shared: ratios are what counts), and the rasterizer
//! choice on a simple scene: tiny-skia's anti-aliased paths against plotters drawn at 3× and
//! averaged down (how `plot/` anti-aliases).
//!
//! - `step clean` / `step full`: one env step on the paper track under its reference law, in the
//!   clean world and under `randomization = full`;
//! - `picture clean 640` / `picture full 640` / `picture full 1280`: one picture of that env;
//! - `scene tiny-skia` / `scene plotters 3x`: a 640×320 band, five dots and a polyline.
//!
//! Times are this thread's CPU time. Run with `cargo bench -p sim-server --bench view`; the
//! table is printed at the end.

use criterion::{criterion_group, Criterion};
use protocol::RandomizationPreset;
use protocol::{EnvConfig, EnvRecord};
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use sim_server::view::{self, Framing, Shown};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;
use std::sync::Mutex;
use std::time::Duration;

static TOTALS: Mutex<BTreeMap<String, (Duration, u64)>> = Mutex::new(BTreeMap::new());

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

fn timed(name: &str, iters: u64, mut body: impl FnMut(u64)) -> Duration {
    let start = thread_cpu_time();
    for i in 0..iters {
        body(i);
    }
    let elapsed = thread_cpu_time() - start;
    let mut totals = TOTALS.lock().unwrap();
    let entry = totals.entry(name.to_string()).or_default();
    entry.0 += elapsed;
    entry.1 += iters;
    elapsed
}

fn mean_us(name: &str) -> f64 {
    let totals = TOTALS.lock().unwrap();
    let (d, n) = totals[name];
    d.as_nanos() as f64 / n as f64 / 1e3
}

/// One env on the paper track under its reference law, 50 steps in (a trail behind it).
fn batch(preset: RandomizationPreset) -> OwnedBatch {
    let mut cfg = EnvConfig {
        track: "paper".parse().unwrap(),
        max_steps: 0,
        ..Default::default()
    };
    cfg.randomization.preset = preset;
    let mut env = BatchEnv::new(cfg, 1, 1, Path::new(".")).unwrap();
    env.set_reference(Some(&controllers::ControllerSpec::reference(
        env.config(),
        None,
    )))
    .unwrap();
    let mut batch = OwnedBatch::new(env);
    batch.apply(&[EnvCommand::Reset { seed: Some(1) }]).unwrap();
    for _ in 0..50 {
        step_once(&mut batch);
    }
    batch
}

fn step_once(batch: &mut OwnedBatch) {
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
}

fn picture(batch: &OwnedBatch, width: u32) -> view::Picture {
    let record: EnvRecord = batch.records[0];
    let shown = Shown {
        frame: batch.frame(0),
        record: &record,
        seed: Some(1),
        track_name: "paper",
    };
    view::draw(
        batch.env.config(),
        &batch.env.watch(0),
        &shown,
        width,
        Framing::Follow,
    )
    .unwrap()
}

fn episode(c: &mut Criterion) {
    let mut group = c.benchmark_group("view");
    for (label, preset) in [
        ("clean", RandomizationPreset::None),
        ("full", RandomizationPreset::Full),
    ] {
        let mut b = batch(preset);
        let name = format!("step {label}");
        group.bench_function(&name, |bench| {
            bench.iter_custom(|iters| timed(&name, iters, |_| step_once(&mut b)))
        });
        let widths: &[u32] = if label == "full" {
            &[640, 1280]
        } else {
            &[640]
        };
        for &w in widths {
            let name = format!("picture {label} {w}");
            group.bench_function(&name, |bench| {
                bench.iter_custom(|iters| {
                    timed(&name, iters, |_| {
                        black_box(picture(&b, w));
                    })
                })
            });
        }
    }
    group.finish();
}

const SCENE: (u32, u32) = (640, 320);

fn scene_points() -> Vec<(f32, f32)> {
    (0..60)
        .map(|i| {
            let t = i as f32 / 59.0;
            (40.0 + 560.0 * t, 160.0 + 100.0 * (t * 6.0).sin())
        })
        .collect()
}

fn scene_tiny_skia() -> Vec<u8> {
    use tiny_skia::{FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};
    let mut pixmap = Pixmap::new(SCENE.0, SCENE.1).unwrap();
    pixmap.fill(tiny_skia::Color::from_rgba8(40, 40, 40, 255));
    let mut paint = Paint::default(); // anti-aliased: its default
    let pts = scene_points();
    // The band: the polyline offset ±6 px vertically.
    let mut pb = PathBuilder::new();
    pb.move_to(pts[0].0, pts[0].1 - 6.0);
    pts.iter().for_each(|p| pb.line_to(p.0, p.1 - 6.0));
    pts.iter().rev().for_each(|p| pb.line_to(p.0, p.1 + 6.0));
    pb.close();
    paint.set_color_rgba8(230, 230, 230, 255);
    pixmap.fill_path(
        &pb.finish().unwrap(),
        &paint,
        FillRule::Winding,
        Transform::identity(),
        None,
    );
    paint.set_color_rgba8(40, 130, 255, 230);
    let mut pb = PathBuilder::new();
    pb.move_to(pts[0].0, pts[0].1 + 30.0);
    pts.iter().for_each(|p| pb.line_to(p.0, p.1 + 30.0));
    let stroke = Stroke {
        width: 2.0,
        ..Stroke::default()
    };
    pixmap.stroke_path(
        &pb.finish().unwrap(),
        &paint,
        &stroke,
        Transform::identity(),
        None,
    );
    paint.set_color_rgba8(240, 40, 200, 255);
    for i in 0..5 {
        let c = PathBuilder::from_circle(100.0 + 100.0 * i as f32, 60.0, 5.0).unwrap();
        pixmap.fill_path(&c, &paint, FillRule::Winding, Transform::identity(), None);
    }
    pixmap.data().to_vec()
}

fn scene_plotters() -> Vec<u8> {
    use plotters::prelude::*;
    const S: u32 = 3;
    let (w, h) = (SCENE.0 * S, SCENE.1 * S);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&RGBColor(40, 40, 40)).unwrap();
        let s = S as f32;
        let pts = scene_points();
        let px = |p: &(f32, f32), dy: f32| (((p.0) * s) as i32, ((p.1 + dy) * s) as i32);
        let mut band: Vec<(i32, i32)> = pts.iter().map(|p| px(p, -6.0)).collect();
        band.extend(pts.iter().rev().map(|p| px(p, 6.0)));
        root.draw(&Polygon::new(band, RGBColor(230, 230, 230).filled()))
            .unwrap();
        let line: Vec<(i32, i32)> = pts.iter().map(|p| px(p, 30.0)).collect();
        root.draw(&PathElement::new(
            line,
            RGBColor(40, 130, 255).stroke_width(2 * S),
        ))
        .unwrap();
        for i in 0..5 {
            root.draw(&Circle::new(
                (((100 + 100 * i) * S) as i32, (60 * S) as i32),
                5 * S,
                RGBColor(240, 40, 200).filled(),
            ))
            .unwrap();
        }
        root.present().unwrap();
    }
    let img = image::RgbImage::from_raw(w, h, buf).unwrap();
    image::imageops::resize(
        &img,
        SCENE.0,
        SCENE.1,
        image::imageops::FilterType::Triangle,
    )
    .into_raw()
}

fn rasterizers(c: &mut Criterion) {
    let mut group = c.benchmark_group("scene");
    group.bench_function("tiny-skia", |b| {
        b.iter_custom(|iters| {
            timed("scene tiny-skia", iters, |_| {
                black_box(scene_tiny_skia());
            })
        })
    });
    group.bench_function("plotters 3x", |b| {
        b.iter_custom(|iters| {
            timed("scene plotters 3x", iters, |_| {
                black_box(scene_plotters());
            })
        })
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(20);
    targets = episode, rasterizers
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    println!();
    println!(
        "{:>8} {:>10} {:>14} {:>8}",
        "world", "step us", "picture us", "ratio"
    );
    for label in ["clean", "full"] {
        let (s, p) = (
            mean_us(&format!("step {label}")),
            mean_us(&format!("picture {label} 640")),
        );
        println!("{label:>8} {s:>10.2} {p:>14.1} {:>8.1}", p / s);
    }
    println!("picture full 1280: {:.1} us", mean_us("picture full 1280"));
    let (t, p) = (mean_us("scene tiny-skia"), mean_us("scene plotters 3x"));
    println!(
        "simple scene 640x320: tiny-skia {t:.1} us, plotters at 3x + downscale {p:.1} us ({:.1}x)",
        p / t
    );
    println!("target: a 640 px picture <= 2000 us on one core");
}
