//! The robot-side randomization: wheel slip, actuator noise and action latency, each off by
//! default, each drawn from the environment's own RNG (per episode or per step), so the same
//! seed gives the same motion whatever the number of environments.

use crate::bounds::limits;
use crate::error::ConfigError;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// How the commanded (V, ω) become the robot's motion. The actuators receive the action
/// `latency` control periods late (`latency` drawn per episode, uniformly in
/// `latency_min_steps..=latency_max_steps`; until then they hold V0 and ω = 0), after the wheel
/// limits; the wheels then slip by a per-episode fraction `s`, drawn uniformly in `[0, slip]`, and
/// per-step noise is added: `V' = (1 − s)·V + speed_noise_std·n₁`, `ω' = (1 − s)·ω + omega_noise_std·n₂`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct RobotRandomization {
    /// The largest per-episode wheel-slip fraction: the robot makes (1 − s) of the commanded motion, s ~ U[0, slip].
    #[schemars(transform = limits::ROBOT_SLIP.in_schema())]
    pub slip: f64,
    /// Standard deviation of the per-step noise added to the forward speed (m/s).
    #[schemars(transform = limits::ROBOT_SPEED_NOISE_STD.in_schema())]
    pub speed_noise_std: f64,
    /// Standard deviation of the per-step noise added to the angular velocity (rad/s).
    #[schemars(transform = limits::ROBOT_OMEGA_NOISE_STD.in_schema())]
    pub omega_noise_std: f64,
    /// The fewest control periods an action waits before the actuators apply it.
    #[schemars(transform = limits::ROBOT_LATENCY_STEPS.in_schema())]
    pub latency_min_steps: u32,
    /// The most control periods an action waits (the episode's latency is drawn in min..=max).
    #[schemars(transform = limits::ROBOT_LATENCY_STEPS.in_schema())]
    pub latency_max_steps: u32,
}

impl RobotRandomization {
    /// True when the robot moves exactly as commanded (nothing is drawn then).
    pub fn is_off(&self) -> bool {
        *self == Self::default()
    }

    /// Checks every field, naming it under `prefix` (e.g. `randomization.robot`).
    pub fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        limits::ROBOT_SLIP.check(&format!("{prefix}.slip"), self.slip)?;
        limits::ROBOT_SPEED_NOISE_STD.check(&format!("{prefix}.speed_noise_std"), self.speed_noise_std)?;
        limits::ROBOT_OMEGA_NOISE_STD.check(&format!("{prefix}.omega_noise_std"), self.omega_noise_std)?;
        limits::ROBOT_LATENCY_STEPS.check(&format!("{prefix}.latency_min_steps"), self.latency_min_steps as f64)?;
        limits::ROBOT_LATENCY_STEPS.check(&format!("{prefix}.latency_max_steps"), self.latency_max_steps as f64)?;
        if self.latency_min_steps > self.latency_max_steps {
            // Named after the max: the latency range's upper end is what falls short.
            return Err(ConfigError::new(
                &format!("{prefix}.latency_max_steps"),
                format!("{} is below {prefix}.latency_min_steps ({}): the range must be min <= max", self.latency_max_steps, self.latency_min_steps),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn off_by_default_and_a_reversed_latency_range_names_the_field() {
        assert!(RobotRandomization::default().is_off());
        RobotRandomization::default().validate("r").unwrap();
        let bad = RobotRandomization { latency_min_steps: 3, latency_max_steps: 1, ..Default::default() };
        let e = bad.validate("randomization.robot").unwrap_err();
        assert_eq!(e.field, "randomization.robot.latency_max_steps");
        assert!(e.message.contains("min <= max"), "{e}");
        let e = RobotRandomization { slip: 0.9, ..Default::default() }.validate("randomization.robot").unwrap_err();
        assert_eq!(e.field, "randomization.robot.slip");
    }
}
