//! The allowed range of every numeric configuration value, defined once: `validate` checks
//! against these constants and the JSON schema (`minimum`, `exclusiveMinimum`, `maximum`) is
//! written from them, so the Python client's messages quote the very same ranges.

use crate::error::ConfigError;
use schemars::Schema;

/// `[lo, hi]`, or `(lo, hi]` when `lo_open`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub lo: f64,
    pub hi: f64,
    pub lo_open: bool,
}

impl Bounds {
    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            hi,
            lo_open: false,
        }
    }

    /// `(lo, hi]`: strictly above `lo`.
    pub const fn above(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            hi,
            lo_open: true,
        }
    }

    /// The value must be finite and inside; the error names `field` and the range.
    pub fn check(&self, field: &str, value: f64) -> Result<(), ConfigError> {
        if self.lo_open {
            ConfigError::check_above(field, value, self.lo, self.hi)
        } else {
            ConfigError::check_range(field, value, self.lo, self.hi)
        }
    }
}

impl Bounds {
    /// Writes the range into a field's schema: `#[schemars(transform = limits::DT.in_schema())]`.
    pub fn in_schema(self) -> impl FnMut(&mut Schema) {
        move |schema: &mut Schema| {
            let (lo_key, stale) = if self.lo_open {
                ("exclusiveMinimum", "minimum")
            } else {
                ("minimum", "exclusiveMinimum")
            };
            // An integer field gets integer bounds (`8`, not `8.0`).
            let integer = match schema.get("type") {
                Some(serde_json::Value::Array(types)) => types.iter().any(|t| t == "integer"), // optional: ["integer", "null"]
                t => t.and_then(|t| t.as_str()) == Some("integer"),
            };
            let bound = |x: f64| {
                if integer {
                    serde_json::Value::from(x as i64)
                } else {
                    x.into()
                }
            };
            schema.remove(stale);
            schema.insert(lo_key.into(), bound(self.lo));
            schema.insert("maximum".into(), bound(self.hi));
        }
    }
}

/// The ranges of the `EnvConfig` fields, named after their dotted paths.
pub mod limits {
    use super::Bounds;

    pub const CAMERA_PIXELS: Bounds = Bounds::closed(8.0, 4096.0);
    pub const CAMERA_MOUNT_HEIGHT_M: Bounds = Bounds::above(0.0, 10.0);
    pub const CAMERA_MOUNT_FORWARD_M: Bounds = Bounds::closed(-10.0, 10.0);
    pub const CAMERA_TILT_DEG: Bounds = Bounds::above(0.0, 90.0);
    pub const CAMERA_HFOV_DEG: Bounds = Bounds::closed(1.0, 170.0);
    pub const PAN_RANGE_DEG: Bounds = Bounds::closed(0.0, 170.0);
    pub const PAN_RATE_DEG_S: Bounds = Bounds::closed(0.0, 1e4);
    pub const LINE_WIDTH_M: Bounds = Bounds::above(0.0, 1.0);
    /// Not down to 0: at dt = 5e-324 the reward's v0·dt underflows to 0 and the reward is NaN.
    pub const DT: Bounds = Bounds::closed(1e-6, 1.0);
    pub const V0: Bounds = Bounds::closed(-5.0, 5.0);
    pub const WHEEL_AXLE_M: Bounds = Bounds::above(0.0, 10.0);
    pub const WHEEL_MAX_SPEED: Bounds = Bounds::above(0.0, 100.0);
    /// The paper law's own range for its lateral-acceleration bound (m/s²).
    pub const REFERENCE_LATERAL_ACCEL: Bounds = Bounds::above(0.0, 100.0);
    pub const REWARD_WEIGHT: Bounds = Bounds::closed(-1e6, 1e6);
    pub const LOST_TIMEOUT_S: Bounds = Bounds::above(0.0, 1e6);
    /// Not down to 0: the reward divides the lateral error by it (1e-200 gave a reward of −inf).
    pub const MAX_LATERAL_M: Bounds = Bounds::closed(1e-3, 1e3);
    pub const START_LATERAL_OFFSET_M: Bounds = Bounds::closed(-1.0, 1.0);
    pub const START_HEADING_OFFSET_RAD: Bounds = Bounds::closed(-3.2, 3.2);
    pub const START_LATERAL_STD_M: Bounds = Bounds::closed(0.0, 1.0);
    pub const START_HEADING_STD_RAD: Bounds = Bounds::closed(0.0, 3.2);
    pub const NOISE_STD: Bounds = Bounds::closed(0.0, 100.0);
    pub const GAIN_JITTER: Bounds = Bounds::closed(0.0, 0.9);
    pub const GREY_JITTER: Bounds = Bounds::closed(0.0, 255.0);
    // `randomization.robot` (protocol/src/randomization_robot.rs).
    pub const ROBOT_SLIP: Bounds = Bounds::closed(0.0, 0.5);
    pub const ROBOT_SPEED_NOISE_STD: Bounds = Bounds::closed(0.0, 1.0);
    pub const ROBOT_OMEGA_NOISE_STD: Bounds = Bounds::closed(0.0, 5.0);
    /// At most 25 periods: a second at the paper's 25 frames per second.
    pub const ROBOT_LATENCY_STEPS: Bounds = Bounds::closed(0.0, 25.0);
    /// Radial distortion of the lens (see `CameraModel::undistort`); the lens must also stay
    /// monotonic over the image, which `validate` checks with the field of view.
    pub const LENS_K1: Bounds = Bounds::closed(-0.5, 0.5);
    pub const LENS_K2: Bounds = Bounds::closed(-0.2, 0.2);
    // The randomized world (`randomization.*`).
    pub const RELATIVE_JITTER: Bounds = Bounds::closed(0.0, 0.9);
    pub const RATE_PER_M: Bounds = Bounds::closed(0.0, 20.0);
    pub const GAP_LENGTH_M: Bounds = Bounds::closed(0.0, 1.0);
    pub const FRACTION: Bounds = Bounds::closed(0.0, 1.0);
    pub const HEIGHT_JITTER_M: Bounds = Bounds::closed(0.0, 0.1);
    pub const ANGLE_JITTER_DEG: Bounds = Bounds::closed(0.0, 30.0);
    pub const K1_JITTER: Bounds = Bounds::closed(0.0, 0.5);
    pub const K2_JITTER: Bounds = Bounds::closed(0.0, 0.2);
    pub const EXPOSURE_MS: Bounds = Bounds::closed(0.0, 100.0);
    pub const EXPOSURE_STOPS: Bounds = Bounds::closed(0.0, 4.0);
    pub const GAIN_DB: Bounds = Bounds::closed(0.0, 40.0);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_and_closed_lower_bounds_differ_at_the_bound() {
        assert!(Bounds::closed(0.0, 1.0).check("x", 0.0).is_ok());
        assert_eq!(
            Bounds::above(0.0, 1.0).check("x", 0.0).unwrap_err().field,
            "x"
        );
        assert!(Bounds::above(0.0, 1.0).check("x", f64::NAN).is_err());
    }
}
