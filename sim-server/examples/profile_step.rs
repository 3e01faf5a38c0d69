//! Steps one environment under its reference law for a fixed number of steps, for instruction
//! counts that do not depend on the machine's load:
//! `valgrind --tool=callgrind target/release/examples/profile_step 80 60 20000` (a fourth argument
//! `full`: under `randomization="full"`; `full-ITEM[,ITEM...]`, e.g. `full-camera.k1_jitter,camera.k2_jitter`:
//! the full preset with those items off; or an item's name, e.g. `ground.texture_contrast`: that item alone
//! at its `"full"` value).

use protocol::randomization::{RandomizationConfig, RandomizationPreset};
use protocol::{CameraModel, EnvConfig};
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use std::path::Path;

fn main() {
    const USAGE: &str = "usage: profile_step WIDTH HEIGHT STEPS [full | ITEM]";
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let world = if args.len() == 4 { args.pop() } else { None };
    let randomization = match world.as_deref() {
        None => RandomizationConfig::default(),
        Some("full") => RandomizationConfig::preset(RandomizationPreset::Full),
        Some(item) if item.starts_with("full-") => {
            // The full preset with some items (family.item, comma-separated) set to 0.
            let mut cfg = RandomizationConfig::preset(RandomizationPreset::Full);
            for item in item["full-".len()..].split(',') {
                let (family, name) = item
                    .split_once('.')
                    .expect("full-FAMILY.ITEM[,FAMILY.ITEM...]");
                let set = match family {
                    "line" => cfg.line.set(name, 0.0),
                    "ground" => cfg.ground.set(name, 0.0),
                    "camera" => cfg.camera.set(name, 0.0),
                    _ => false,
                };
                assert!(set, "no item {family}.{name}");
            }
            cfg
        }
        Some(item) => {
            RandomizationConfig::each_item_alone()
                .into_iter()
                .find(|(name, _)| name == item)
                .unwrap_or_else(|| panic!("no item {item}"))
                .1
        }
    };
    let args: Vec<u64> = args.iter().map(|a| a.parse().expect(USAGE)).collect();
    let [w, h, steps] = args[..] else {
        panic!("{USAGE}")
    };
    let cfg = EnvConfig {
        camera: CameraModel::with_resolution(w as u32, h as u32),
        max_steps: 0,
        randomization,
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
    let mut resets = 0;
    for _ in 0..steps {
        let r = batch.records[0];
        let cmd = if r.terminated != 0 {
            resets += 1;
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
    println!(
        "{steps} steps at {w}x{h}, {resets} resets, final progress {:.3} m",
        batch.records[0].progress
    );
}
