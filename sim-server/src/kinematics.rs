//! The unicycle ẋ = V cos θ, ẏ = V sin θ, θ̇ = ω, integrated exactly over a control period.
//!
//! V and ω are held constant during a period, so the robot moves on an arc: the update below is
//! the closed-form solution, with no error that depends on dt.

use protocol::config::WheelLimits;

/// Pose of P (rear-axle midpoint) in the world frame; θ is not wrapped.
#[derive(Clone, Copy, Debug, Default, PartialEq, bincode::Encode, bincode::Decode)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

/// sin(x)/x, accurate near 0.
#[inline]
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

impl Pose {
    /// The pose after moving for `dt` at constant `v` and `omega`: the chord of the arc,
    /// of length `v·dt·sinc(ω·dt/2)`, taken along the mid-period heading.
    #[inline]
    pub fn advance(self, v: f64, omega: f64, dt: f64) -> Pose {
        let half_turn = 0.5 * omega * dt;
        let chord = v * dt * sinc(half_turn);
        let (s, c) = (self.theta + half_turn).sin_cos();
        Pose {
            x: self.x + chord * c,
            y: self.y + chord * s,
            theta: self.theta + omega * dt,
        }
    }
}

/// Clip (v, ω) to the wheel-speed limits of a differential drive, scaling both wheels together
/// so the path's curvature is kept.
pub fn apply_wheel_limits(v: f64, omega: f64, limits: &WheelLimits) -> (f64, f64) {
    let half = 0.5 * limits.axle_m * omega;
    let fastest = (v - half).abs().max((v + half).abs());
    if fastest <= limits.max_wheel_speed {
        (v, omega)
    } else {
        let scale = limits.max_wheel_speed / fastest;
        (v * scale, omega * scale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_turn_stays_on_the_exact_circle_whatever_dt() {
        // Radius v/ω = 0.5 m, centre at (0, 0.5) for a start at the origin heading +x.
        for dt in [0.001, 0.04, 0.5] {
            let mut p = Pose::default();
            for _ in 0..(10.0 / dt) as usize {
                p = p.advance(0.2, 0.4, dt);
            }
            let r = (p.x.powi(2) + (p.y - 0.5).powi(2)).sqrt();
            assert!((r - 0.5).abs() < 1e-12, "dt {dt}: r {r}");
        }
    }

    #[test]
    fn straight_motion_when_omega_is_zero() {
        let p = Pose {
            x: 1.0,
            y: 2.0,
            theta: 0.3,
        }
        .advance(0.5, 0.0, 2.0);
        assert!(
            (p.x - (1.0 + 0.3f64.cos())).abs() < 1e-15
                && (p.y - (2.0 + 0.3f64.sin())).abs() < 1e-15
        );
    }

    #[test]
    fn wheel_limits_keep_curvature_and_cap_the_faster_wheel() {
        let lim = WheelLimits {
            axle_m: 0.074,
            max_wheel_speed: 0.2,
        };
        let (v, w) = apply_wheel_limits(0.2, 4.0, &lim);
        assert!(((v + 0.037 * w) - 0.2).abs() < 1e-12);
        assert!((w / v - 20.0).abs() < 1e-9);
        assert_eq!(apply_wheel_limits(0.1, 1.0, &lim), (0.1, 1.0));
    }
}
