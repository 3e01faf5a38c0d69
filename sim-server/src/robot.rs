//! The robot randomization at work (its configuration: `protocol::randomization_robot`): the
//! per-episode draws, the queue of actions waiting out the latency, wheel slip and per-step
//! actuator noise. Everything is drawn from the environment's own RNG, and nothing is drawn
//! for an item that is off, so with all items off the motion is bit-identical to the plain robot's.

use crate::sensor::standard_normal;
use protocol::randomization_robot::ResolvedRobot;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

/// An action on its way to the actuators: ω (rad/s), V (m/s, V0 if None), pan target (rad, None: hold).
#[derive(Clone, Copy, Debug, PartialEq, bincode::Encode, bincode::Decode)]
pub struct PendingAction {
    pub omega: f64,
    pub v: Option<f64>,
    pub pan: Option<f64>,
}

impl PendingAction {
    /// What the actuators do before the first action arrives: V0, straight ahead, pan held.
    pub const IDLE: PendingAction = PendingAction {
        omega: 0.0,
        v: None,
        pan: None,
    };
}

/// One robot's draws for the episode and the actions not yet applied.
#[derive(Clone, Debug, Default, PartialEq, bincode::Encode, bincode::Decode)]
pub struct RobotState {
    /// The episode's wheel-slip fraction.
    pub slip: f64,
    /// The episode's latency (control periods).
    pub latency: u32,
    /// The actions still waiting, oldest first (always `latency` of them).
    queue: VecDeque<PendingAction>,
}

impl RobotState {
    /// Draws a new episode's slip and latency; the queue starts full of idle actions.
    pub fn reset(&mut self, cfg: &ResolvedRobot, rng: &mut ChaCha8Rng) {
        self.slip = if cfg.slip > 0.0 {
            cfg.slip * rng.random::<f64>()
        } else {
            0.0
        };
        self.latency = if cfg.latency_max_steps > cfg.latency_min_steps {
            rng.random_range(cfg.latency_min_steps..=cfg.latency_max_steps)
        } else {
            cfg.latency_min_steps
        };
        self.queue.clear();
        self.queue.extend(std::iter::repeat_n(
            PendingAction::IDLE,
            self.latency as usize,
        ));
    }

    /// The action the actuators apply in this period: `action` joins the queue, the oldest leaves it.
    pub fn delay(&mut self, action: PendingAction) -> PendingAction {
        if self.queue.is_empty() {
            return action;
        }
        self.queue.push_back(action);
        self.queue.pop_front().unwrap_or(action)
    }

    /// The motion (V, ω) the robot makes for the applied command, after slip and noise.
    pub fn actuate(
        &self,
        cfg: &ResolvedRobot,
        v: f64,
        omega: f64,
        rng: &mut ChaCha8Rng,
    ) -> (f64, f64) {
        let grip = 1.0 - self.slip;
        let (mut v, mut omega) = (grip * v, grip * omega);
        if cfg.speed_noise_std > 0.0 || cfg.omega_noise_std > 0.0 {
            v += cfg.speed_noise_std * standard_normal(rng);
            omega += cfg.omega_noise_std * standard_normal(rng);
        }
        (v, omega)
    }

    /// Whether a restored state fits `cfg` (the queue holds the episode's latency, drawn in range).
    pub fn check(&self, cfg: &ResolvedRobot) -> Result<(), String> {
        let range = cfg.latency_min_steps..=cfg.latency_max_steps;
        if !range.contains(&self.latency) || self.queue.len() != self.latency as usize {
            return Err(format!(
                "latency {} with {} queued actions does not fit latency {range:?}",
                self.latency,
                self.queue.len()
            ));
        }
        if !(0.0..=cfg.slip).contains(&self.slip) {
            return Err(format!("slip {} is outside [0, {}]", self.slip, cfg.slip));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn action(omega: f64) -> PendingAction {
        PendingAction {
            omega,
            v: None,
            pan: None,
        }
    }

    #[test]
    fn an_action_applies_latency_periods_late_after_idle_ones() {
        let cfg = ResolvedRobot {
            latency_min_steps: 2,
            latency_max_steps: 2,
            ..Default::default()
        };
        let mut robot = RobotState::default();
        robot.reset(&cfg, &mut ChaCha8Rng::seed_from_u64(0));
        let applied: Vec<f64> = (1..=4)
            .map(|i| robot.delay(action(i as f64)).omega)
            .collect();
        assert_eq!(applied, vec![0.0, 0.0, 1.0, 2.0]);
        robot.check(&cfg).unwrap();
    }

    #[test]
    fn off_draws_nothing_and_changes_nothing() {
        let cfg = ResolvedRobot::default();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let before = rng.clone();
        let mut robot = RobotState::default();
        robot.reset(&cfg, &mut rng);
        assert_eq!(robot.delay(action(0.3)), action(0.3));
        assert_eq!(robot.actuate(&cfg, 0.2, 0.3, &mut rng), (0.2, 0.3));
        assert_eq!(rng, before, "an item that is off drew from the RNG");
    }

    #[test]
    fn slip_scales_the_motion_and_noise_has_its_spread() {
        let cfg = ResolvedRobot {
            slip: 0.4,
            omega_noise_std: 0.1,
            ..Default::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut robot = RobotState::default();
        robot.reset(&cfg, &mut rng);
        assert!(robot.slip > 0.0 && robot.slip <= 0.4);
        let omegas: Vec<f64> = (0..4000)
            .map(|_| robot.actuate(&cfg, 0.2, 1.0, &mut rng))
            .map(|(v, w)| {
                assert_eq!(v, 0.2 * (1.0 - robot.slip), "no speed noise configured");
                w
            })
            .collect();
        let mean = omegas.iter().sum::<f64>() / omegas.len() as f64;
        let std =
            (omegas.iter().map(|w| (w - mean).powi(2)).sum::<f64>() / omegas.len() as f64).sqrt();
        assert!((mean - (1.0 - robot.slip)).abs() < 0.01, "mean {mean}");
        assert!((std - 0.1).abs() < 0.01, "std {std}");
    }
}
