//! The episode metrics, defined once: `BatchEnv` keeps an [`EpisodeStats`] per environment and
//! writes its figures into every record, so `sim-server run` (its `metrics.json`) and the Python
//! benchmark (which reads the final record) report the same numbers from the same code.
//!
//! Definitions, over an episode of T steps with states s₀ (the reset) … s_T:
//! - lateral error figures (mean |e|, RMS, max |e|) over the T + 1 states;
//! - effort: mean |ω_i − ω_{i−1}| over the T − 1 pairs of consecutive *applied* angular
//!   velocities (after the wheel limits), in rad/s per control period; 0 when T < 2;
//! - mean speed: mean applied forward speed over the T steps; 0 when T = 0;
//! - laps: progress / track length on closed tracks.

use protocol::EnvRecord;
use serde::Serialize;

/// Running sums of one episode.
#[derive(Clone, Copy, Debug, Default, PartialEq, bincode::Encode, bincode::Decode)]
pub struct EpisodeStats {
    states: u32,
    sum_abs_error: f64,
    sum_sq_error: f64,
    max_abs_error: f64,
    steps: u32,
    sum_speed: f64,
    sum_abs_delta_omega: f64,
    last_omega: f64,
}

/// The figures of an episode so far (SI units), as `metrics.json` and the benchmark name them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct EpisodeFigures {
    pub mean_abs_error_m: f64,
    pub rms_error_m: f64,
    pub max_abs_error_m: f64,
    pub effort: f64,
    pub mean_speed_m_s: f64,
}

impl EpisodeFigures {
    /// The figures an environment wrote into its record.
    pub fn of_record(r: &EnvRecord) -> EpisodeFigures {
        EpisodeFigures {
            mean_abs_error_m: r.mean_abs_error,
            rms_error_m: r.rms_error,
            max_abs_error_m: r.max_abs_error,
            effort: r.effort,
            mean_speed_m_s: r.mean_speed,
        }
    }
}

impl EpisodeStats {
    /// A state of the episode (the reset's included), with P's signed lateral error.
    pub fn observe_state(&mut self, lateral_error: f64) {
        let e = lateral_error.abs();
        self.states += 1;
        self.sum_abs_error += e;
        self.sum_sq_error += e * e;
        self.max_abs_error = self.max_abs_error.max(e);
    }

    /// A command applied during a step (forward speed, angular velocity, after the limits).
    pub fn observe_step(&mut self, v: f64, omega: f64) {
        if self.steps > 0 {
            self.sum_abs_delta_omega += (omega - self.last_omega).abs();
        }
        self.steps += 1;
        self.sum_speed += v;
        self.last_omega = omega;
    }

    pub fn figures(&self) -> EpisodeFigures {
        let states = self.states.max(1) as f64;
        EpisodeFigures {
            mean_abs_error_m: self.sum_abs_error / states,
            rms_error_m: (self.sum_sq_error / states).sqrt(),
            max_abs_error_m: self.max_abs_error,
            effort: if self.steps > 1 {
                self.sum_abs_delta_omega / (self.steps - 1) as f64
            } else {
                0.0
            },
            mean_speed_m_s: if self.steps > 0 {
                self.sum_speed / self.steps as f64
            } else {
                0.0
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_of_a_known_episode() {
        let mut s = EpisodeStats::default();
        s.observe_state(0.01);
        assert_eq!(s.figures().effort, 0.0);
        assert_eq!(s.figures().mean_speed_m_s, 0.0);
        for (e, w) in [(-0.03, 0.5), (0.02, -0.5)] {
            s.observe_step(0.2, w);
            s.observe_state(e);
        }
        let f = s.figures();
        assert!((f.mean_abs_error_m - 0.02).abs() < 1e-15);
        assert!((f.rms_error_m - ((1.0 + 9.0 + 4.0) / 3.0f64).sqrt() * 0.01).abs() < 1e-15);
        assert_eq!(f.max_abs_error_m, 0.03);
        assert_eq!(f.effort, 1.0, "one pair, |−0.5 − 0.5|");
        assert!((f.mean_speed_m_s - 0.2).abs() < 1e-15);
    }
}
