//! The robot-side randomization: wheel slip, actuator noise and action latency, each off by
//! default, each drawn from the environment's own RNG (per episode or per step), so the same
//! seed gives the same motion whatever the number of environments.
//!
//! Like the world's items, every item is an `Option`: `None` takes the preset's value (off, or
//! [`RobotRandomization::FULL`] under the `"full"` preset), an explicit value wins over it.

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
    /// The largest per-episode wheel-slip fraction: the robot makes (1 − s) of the commanded motion, s ~ U[0, slip] (full: 0.1).
    #[schemars(transform = limits::ROBOT_SLIP.in_schema())]
    pub slip: Option<f64>,
    /// Standard deviation of the per-step noise added to the forward speed (m/s; full: 0.01).
    #[schemars(transform = limits::ROBOT_SPEED_NOISE_STD.in_schema())]
    pub speed_noise_std: Option<f64>,
    /// Standard deviation of the per-step noise added to the angular velocity (rad/s; full: 0.1).
    #[schemars(transform = limits::ROBOT_OMEGA_NOISE_STD.in_schema())]
    pub omega_noise_std: Option<f64>,
    /// The fewest control periods an action waits before the actuators apply it (full: 0).
    #[schemars(transform = limits::ROBOT_LATENCY_STEPS.in_schema())]
    pub latency_min_steps: Option<u32>,
    /// The most control periods an action waits; the episode's latency is drawn in min..=max (full: 2).
    #[schemars(transform = limits::ROBOT_LATENCY_STEPS.in_schema())]
    pub latency_max_steps: Option<u32>,
}

/// The robot items in force (0: off).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ResolvedRobot {
    pub slip: f64,
    pub speed_noise_std: f64,
    pub omega_noise_std: f64,
    pub latency_min_steps: u32,
    pub latency_max_steps: u32,
}

impl ResolvedRobot {
    /// True when the robot moves exactly as commanded (nothing is drawn then).
    pub fn is_off(&self) -> bool {
        *self == Self::default()
    }
}

impl RobotRandomization {
    /// The values of the `"full"` preset.
    pub const FULL: ResolvedRobot = ResolvedRobot {
        slip: 0.1,
        speed_noise_std: 0.01,
        omega_noise_std: 0.1,
        latency_min_steps: 0,
        latency_max_steps: 2,
    };

    /// Each explicit value over the preset's (`full`: the `"full"` preset, else every item off).
    pub fn resolve(&self, full: bool) -> ResolvedRobot {
        let base = if full {
            Self::FULL
        } else {
            ResolvedRobot::default()
        };
        ResolvedRobot {
            slip: self.slip.unwrap_or(base.slip),
            speed_noise_std: self.speed_noise_std.unwrap_or(base.speed_noise_std),
            omega_noise_std: self.omega_noise_std.unwrap_or(base.omega_noise_std),
            latency_min_steps: self.latency_min_steps.unwrap_or(base.latency_min_steps),
            latency_max_steps: self.latency_max_steps.unwrap_or(base.latency_max_steps),
        }
    }

    /// Checks every value given, and the latency range in force, naming fields under `prefix`
    /// (e.g. `randomization.robot`).
    pub fn validate(&self, prefix: &str, full: bool) -> Result<(), ConfigError> {
        let check = |bounds: crate::bounds::Bounds, item: &str, value: Option<f64>| {
            value.map_or(Ok(()), |v| bounds.check(&format!("{prefix}.{item}"), v))
        };
        check(limits::ROBOT_SLIP, "slip", self.slip)?;
        check(
            limits::ROBOT_SPEED_NOISE_STD,
            "speed_noise_std",
            self.speed_noise_std,
        )?;
        check(
            limits::ROBOT_OMEGA_NOISE_STD,
            "omega_noise_std",
            self.omega_noise_std,
        )?;
        check(
            limits::ROBOT_LATENCY_STEPS,
            "latency_min_steps",
            self.latency_min_steps.map(f64::from),
        )?;
        check(
            limits::ROBOT_LATENCY_STEPS,
            "latency_max_steps",
            self.latency_max_steps.map(f64::from),
        )?;
        let r = self.resolve(full);
        if r.latency_min_steps > r.latency_max_steps {
            // Named after the max: the latency range's upper end is what falls short.
            return Err(ConfigError::new(
                format!("{prefix}.latency_max_steps"),
                format!(
                    "{} is below {prefix}.latency_min_steps ({}): the range must be min <= max",
                    r.latency_max_steps, r.latency_min_steps
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn off_by_default_explicit_values_win_over_the_preset() {
        assert!(RobotRandomization::default().resolve(false).is_off());
        assert_eq!(
            RobotRandomization::default().resolve(true),
            RobotRandomization::FULL
        );
        let no_slip = RobotRandomization {
            slip: Some(0.0),
            ..Default::default()
        };
        assert_eq!(
            no_slip.resolve(true),
            ResolvedRobot {
                slip: 0.0,
                ..RobotRandomization::FULL
            }
        );
        RobotRandomization::default().validate("r", true).unwrap();
    }

    #[test]
    fn a_reversed_latency_range_or_a_value_out_of_range_names_the_field() {
        let bad = RobotRandomization {
            latency_min_steps: Some(3),
            latency_max_steps: Some(1),
            ..Default::default()
        };
        let e = bad.validate("randomization.robot", false).unwrap_err();
        assert_eq!(e.field, "randomization.robot.latency_max_steps");
        assert!(e.message.contains("min <= max"), "{e}");
        // A min of 3 alone is above the max in force (0 off, 2 under the full preset).
        let min_only = RobotRandomization {
            latency_min_steps: Some(3),
            ..Default::default()
        };
        assert!(min_only.validate("r", false).is_err() && min_only.validate("r", true).is_err());
        let max_only = RobotRandomization {
            latency_max_steps: Some(3),
            ..Default::default()
        };
        assert!(max_only.validate("r", false).is_ok() && max_only.validate("r", true).is_ok());
        let e = RobotRandomization {
            slip: Some(0.9),
            ..Default::default()
        }
        .validate("randomization.robot", false)
        .unwrap_err();
        assert_eq!(e.field, "randomization.robot.slip");
    }
}
