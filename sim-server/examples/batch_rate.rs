//! Batch steps per second of N environments on T threads (for comparing thread hand-off settings):
//! `target/release/examples/batch_rate 80 60 1024 2 3` (width, height, N, threads, seconds).

use protocol::{CameraModel, EnvConfig};
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use std::path::Path;
use std::time::Instant;

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("usage: batch_rate W H N THREADS SECONDS"))
        .collect();
    let [w, h, n, threads, secs] = args[..] else {
        panic!("usage: batch_rate W H N THREADS SECONDS")
    };
    let cfg = EnvConfig {
        camera: CameraModel::with_resolution(w as u32, h as u32),
        max_steps: 0,
        ..Default::default()
    };
    let mut env = BatchEnv::new(cfg, n as usize, threads as usize, Path::new(".")).unwrap();
    env.set_reference(Some(&controllers::ControllerSpec::reference(
        env.config(),
        None,
    )))
    .unwrap();
    let mut batch = OwnedBatch::new(env);
    let resets: Vec<EnvCommand> = (0..n as u64)
        .map(|i| EnvCommand::Reset { seed: Some(i) })
        .collect();
    batch.apply(&resets).unwrap();
    let mut commands = Vec::with_capacity(n as usize);
    let (start, mut steps) = (Instant::now(), 0u64);
    while start.elapsed().as_secs_f64() < secs {
        commands.clear();
        commands.extend(batch.records.iter().map(EnvCommand::follow_reference));
        batch.apply(&commands).unwrap();
        steps += 1;
    }
    let dt = start.elapsed().as_secs_f64();
    println!(
        "{w}x{h} N={n} threads={threads}: {:.0} batch steps/s, {:.0} env-steps/s",
        steps as f64 / dt,
        steps as f64 * n / dt
    );
}
