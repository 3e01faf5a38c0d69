//! The robot randomization (`randomization.robot`): each item changes the motion when on and
//! nothing when off, and the same seeds give the same motion whatever the batch size.

use protocol::randomization_robot::RobotRandomization;
use protocol::{EnvConfig, EnvRecord};
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use sim_server::kinematics::Pose;
use std::path::Path;

fn config(robot: RobotRandomization) -> EnvConfig {
    let mut cfg = EnvConfig {
        track: "circle:radius=0.8".parse().unwrap(),
        max_steps: 0,
        ..Default::default()
    };
    (cfg.camera.width, cfg.camera.height) = (80, 60);
    cfg.randomization.robot = robot;
    cfg
}

/// The commanded ω of step t (a slow weave, so a delay shows).
fn omega_at(t: usize) -> f64 {
    0.25 + 0.3 * (t as f64 * 0.3).sin()
}

/// Resets with `seeds` and drives every env with the same open-loop commands: every record.
fn drive(
    robot: &RobotRandomization,
    seeds: &[u64],
    threads: usize,
    steps: usize,
) -> Vec<Vec<EnvRecord>> {
    let n = seeds.len();
    let mut b =
        OwnedBatch::new(BatchEnv::new(config(robot.clone()), n, threads, Path::new(".")).unwrap());
    b.apply(
        &seeds
            .iter()
            .map(|&s| EnvCommand::Reset { seed: Some(s) })
            .collect::<Vec<_>>(),
    )
    .unwrap();
    let mut out = vec![vec![b.records[0]]; n];
    (0..n).for_each(|i| out[i][0] = b.records[i]);
    for t in 0..steps {
        b.apply(&vec![
            EnvCommand::Step {
                omega: omega_at(t),
                v: None,
                pan: None
            };
            n
        ])
        .unwrap();
        (0..n).for_each(|i| out[i].push(b.records[i]));
    }
    out
}

fn bytes(records: &[EnvRecord]) -> Vec<u8> {
    records.iter().flat_map(EnvRecord::to_bytes).collect()
}

fn pose(r: &EnvRecord) -> Pose {
    Pose {
        x: r.x,
        y: r.y,
        theta: r.theta,
    }
}

#[test]
fn off_the_robot_moves_exactly_as_commanded() {
    let dt = EnvConfig::default().dt;
    let off = drive(&RobotRandomization::default(), &[3], 1, 60).remove(0);
    for (t, pair) in off.windows(2).enumerate() {
        let (before, after) = (&pair[0], &pair[1]);
        assert_eq!(
            (after.v, after.omega),
            (0.2, omega_at(t)),
            "step {t}: the command is applied at once"
        );
        assert_eq!((after.v_actual, after.omega_actual), (after.v, after.omega));
        assert_eq!(
            pose(after),
            pose(before).advance(after.v, after.omega, dt),
            "step {t}: the pose is the plain unicycle's"
        );
        assert_eq!((after.slip, after.latency_steps), (0.0, 0));
    }
    // Zeros spelled out are the default: nothing is drawn, the same bits come out.
    let zeros = RobotRandomization {
        slip: Some(0.0),
        speed_noise_std: Some(0.0),
        omega_noise_std: Some(0.0),
        latency_min_steps: Some(0),
        latency_max_steps: Some(0),
    };
    assert_eq!(bytes(&drive(&zeros, &[3], 1, 60)[0]), bytes(&off));
}

#[test]
fn each_item_changes_the_motion_when_on() {
    let dt = EnvConfig::default().dt;
    let off = bytes(&drive(&RobotRandomization::default(), &[3], 1, 60)[0]);
    let items = [
        (
            "slip",
            RobotRandomization {
                slip: Some(0.3),
                ..Default::default()
            },
        ),
        (
            "speed_noise_std",
            RobotRandomization {
                speed_noise_std: Some(0.02),
                ..Default::default()
            },
        ),
        (
            "omega_noise_std",
            RobotRandomization {
                omega_noise_std: Some(0.2),
                ..Default::default()
            },
        ),
        (
            "latency",
            RobotRandomization {
                latency_min_steps: Some(2),
                latency_max_steps: Some(2),
                ..Default::default()
            },
        ),
    ];
    for (name, robot) in items.clone() {
        let on = drive(&robot, &[3], 1, 60).remove(0);
        assert_ne!(bytes(&on), off, "{name} on did not change the motion");
        for (t, pair) in on.windows(2).enumerate() {
            // Whatever the item, the pose follows the motion the record reports.
            assert_eq!(
                pose(&pair[1]),
                pose(&pair[0]).advance(pair[1].v_actual, pair[1].omega_actual, dt),
                "{name}, step {t}"
            );
        }
    }
    let slip = drive(&items[0].1, &[3], 1, 5).remove(0);
    let s = slip[1].slip;
    assert!(
        s > 0.0 && s <= 0.3 && slip.iter().all(|r| r.slip == s),
        "one slip per episode, in range"
    );
    assert_eq!(slip[1].v_actual, (1.0 - s) * 0.2);
    let late = drive(&items[3].1, &[3], 1, 10).remove(0);
    assert!(late[1..].iter().all(|r| r.latency_steps == 2));
    assert_eq!(
        (late[1].omega, late[2].omega),
        (0.0, 0.0),
        "no action has arrived yet: straight ahead"
    );
    for t in 2..10 {
        assert_eq!(
            late[t + 1].omega,
            omega_at(t - 2),
            "the action of step {} applies at step {t}",
            t - 2
        );
    }
}

#[test]
fn latency_is_drawn_per_episode_within_its_range() {
    let robot = RobotRandomization {
        latency_min_steps: Some(1),
        latency_max_steps: Some(4),
        ..Default::default()
    };
    let drawn: Vec<u32> = drive(&robot, &(0..40).collect::<Vec<_>>(), 2, 1)
        .iter()
        .map(|r| r[0].latency_steps)
        .collect();
    assert!(drawn.iter().all(|l| (1..=4).contains(l)), "{drawn:?}");
    assert!(
        (1..=4).all(|l| drawn.contains(&l)),
        "every latency in range is drawn: {drawn:?}"
    );
}

#[test]
fn with_every_item_on_a_batch_of_one_matches_each_env_of_a_batch_of_eight() {
    let robot = RobotRandomization {
        slip: Some(0.2),
        speed_noise_std: Some(0.01),
        omega_noise_std: Some(0.1),
        latency_min_steps: Some(0),
        latency_max_steps: Some(3),
    };
    let seeds = [3, 1, 4, 1, 5, 9, 2, 6];
    let batch = drive(&robot, &seeds, 4, 80);
    for (i, &seed) in seeds.iter().enumerate() {
        assert_eq!(
            bytes(&drive(&robot, &[seed], 1, 80)[0]),
            bytes(&batch[i]),
            "env {i} (seed {seed}) differs between N = 1 and N = 8"
        );
    }
    assert_ne!(
        bytes(&batch[0]),
        bytes(&batch[1]),
        "different seeds draw different motions"
    );
}

#[test]
fn run_reports_the_items_and_the_episode_draws_in_metrics_json() {
    let dir = std::env::temp_dir().join(format!(
        "linefollow-robot-randomization-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("c.json");
    std::fs::write(&file, r#"{"randomization": {"robot": {"slip": 0.3, "latency_min_steps": 2, "latency_max_steps": 2}}}"#).unwrap();
    let out = dir.join("out");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_sim-server"))
        .args([
            "run",
            "--quiet",
            "--duration",
            "0.4",
            "--track",
            "circle:radius=0.8",
            "--config",
        ])
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(
        metrics["environment"]["randomization"]["robot"]["slip"],
        0.3
    );
    let slip = metrics["robot_draws"]["slip"].as_f64().unwrap();
    assert!(slip > 0.0 && slip <= 0.3, "{metrics}");
    assert_eq!(metrics["robot_draws"]["latency_steps"], 2);
    let _ = std::fs::remove_dir_all(&dir);
}
