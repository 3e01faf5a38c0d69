//! Closed-loop runs of a controller on one environment: the engine behind `sim-server run`
//! and the tests that check the paper's predictions.

use crate::env::{BatchEnv, EnvCommand, OwnedBatch, StepError};
use controllers::{Horizon, KzLaw, KzParams, Observation, Perception, Policy, Section6Law, Section6Params};
use protocol::{CameraModel, ConfigError, EnvConfig};
use serde::Serialize;
use std::path::Path;

/// Which controller, with its parameters as the user gave them.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSpec {
    pub kind: ControllerKind,
    pub v0: f64,
    /// The gain; for `Kz` either this or (σ, ϖ, R) must be given.
    pub k: Option<f64>,
    pub horizon: Option<Horizon>,
    /// The paper's dimensionless parameters for a circle of radius `radius`.
    pub sigma_varpi: Option<(f64, f64, f64)>,
    pub threshold: u8,
    pub perception: Perception,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    Kz,
    Section6,
}

impl ControllerSpec {
    /// The controller, resolved against the camera. Errors name the flag and its range.
    pub fn build(&self, camera: &CameraModel) -> Result<Box<dyn Policy>, ConfigError> {
        // The configuration's default horizon is the controller's default too.
        let horizon = self.horizon.unwrap_or(Horizon::Metres(EnvConfig::default().reference_horizon_m));
        match self.kind {
            ControllerKind::Kz => {
                let params = match (self.sigma_varpi, self.k) {
                    (Some(_), Some(_)) => return Err(ConfigError::new("k", "give either k or (sigma, varpi, radius), not both")),
                    (Some((sigma, varpi, radius)), None) => {
                        if self.horizon.is_some() {
                            return Err(ConfigError::new("horizon_m", "is set by sigma·radius; do not give it with sigma"));
                        }
                        KzParams::from_sigma_varpi(camera, sigma, varpi, radius, self.v0, self.threshold)?
                    }
                    (None, k) => {
                        let h = controllers::perception::HorizonRow::resolve(camera, horizon)?.distance_m();
                        if k.is_none() && !(self.v0 > 0.0) {
                            // The default gain follows from V0: name the value the user gave.
                            return Err(ConfigError::new("v0", format!("{} gives no default gain 4·V0/H² (it needs V0 > 0); give k", self.v0)));
                        }
                        let k = k.unwrap_or_else(|| KzParams::critically_damped_gain(self.v0, h));
                        KzParams::new(camera, k, self.v0, horizon, self.threshold)?
                    }
                };
                Ok(Box::new(KzLaw::new(params, camera, self.perception)))
            }
            ControllerKind::Section6 => {
                if self.k.is_some() || self.sigma_varpi.is_some() {
                    return Err(ConfigError::new("k", "the section-6 law sets its own gain from the curvature; do not give k or sigma/varpi"));
                }
                let params = Section6Params::new(camera, self.v0, horizon, self.threshold)?;
                Ok(Box::new(Section6Law::new(params, camera, self.perception)))
            }
        }
    }
}

/// One row of a trajectory (the columns of `trajectory.csv`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Sample {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub v: f64,
    pub omega: f64,
    /// Z measured by the controller on this frame (NaN when it lost the line).
    pub z_measured: f64,
    /// Z from the true geometry at the controller's horizon (NaN when the horizon misses the line in view).
    pub z_exact: f64,
    pub lateral_error: f64,
    pub progress: f64,
}

/// Why a run ended before its duration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ending {
    Completed,
    Terminated,
}

pub struct RunOutput {
    pub samples: Vec<Sample>,
    pub ending: Ending,
    /// Frames kept on request (every `keep_frames_every` steps), with their step index.
    pub frames: Vec<(usize, Vec<u8>)>,
}

/// Runs `policy` for `steps` control periods from a reset with `seed`. Stops early when the
/// environment terminates. The sample at index i is the state observed before action i.
pub fn run_closed_loop(
    config: EnvConfig,
    base_dir: &Path,
    policy: &mut dyn Policy,
    steps: usize,
    seed: u64,
    keep_frames_every: Option<usize>,
    mut on_step: impl FnMut(usize),
) -> Result<RunOutput, Box<dyn std::error::Error>> {
    let mut config = config;
    config.max_steps = 0; // the duration governs a run
    let mut batch = OwnedBatch::new(BatchEnv::new(config, 1, 1, base_dir)?);
    batch.apply(&[EnvCommand::Reset { seed: Some(seed) }])?;
    policy.reset();
    let mut samples = Vec::with_capacity(steps + 1);
    let mut frames = Vec::new();
    let mut crossings = Vec::new();
    let mut ending = Ending::Completed;
    for i in 0..=steps {
        let pose = batch.env.pose(0);
        let exact = batch.env.world().exact_view(&pose, policy.horizon_m(), &mut crossings);
        let action = policy.act(&Observation { frame: batch.frame(0), exact: Some(exact) });
        let r = batch.records[0];
        samples.push(Sample {
            t: r.time,
            x: r.x,
            y: r.y,
            theta: r.theta,
            v: action.v,
            omega: action.omega,
            z_measured: policy.last_measurement().unwrap_or(f64::NAN),
            z_exact: exact.z.unwrap_or(f64::NAN),
            lateral_error: r.lateral_error,
            progress: r.progress,
        });
        if let Some(every) = keep_frames_every {
            if i % every.max(1) == 0 {
                frames.push((i, batch.frame(0).to_vec()));
            }
        }
        if r.terminated != 0 {
            ending = Ending::Terminated;
            break;
        }
        if i == steps {
            break;
        }
        step(&mut batch, action.omega, action.v)?;
        on_step(i);
    }
    Ok(RunOutput { samples, ending, frames })
}

fn step(batch: &mut OwnedBatch, omega: f64, v: f64) -> Result<(), StepError> {
    batch.apply(&[EnvCommand::Step { omega, v: Some(v) }])
}

/// Summary statistics of a run (part of `metrics.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub steps: usize,
    pub simulated_s: f64,
    pub mean_abs_lateral_error_m: f64,
    pub rms_lateral_error_m: f64,
    pub max_abs_lateral_error_m: f64,
    /// Over the last quarter of the run: the steady state on a circle.
    pub steady_mean_lateral_error_m: f64,
    pub steady_max_abs_lateral_error_m: f64,
    pub progress_m: f64,
    /// Progress divided by the track length (closed tracks), else None.
    pub laps: Option<f64>,
    /// Times the controller lost the line (found → not found transitions).
    pub line_lost_count: usize,
    /// Steps with the line lost.
    pub line_lost_steps: usize,
    pub mean_abs_delta_omega: f64,
}

impl Summary {
    pub fn of(samples: &[Sample], track_length: Option<f64>) -> Summary {
        let n = samples.len().max(1) as f64;
        let abs = |s: &Sample| s.lateral_error.abs();
        let steady = &samples[samples.len() * 3 / 4..];
        let ns = steady.len().max(1) as f64;
        let mut lost_count = 0;
        let mut was_found = true;
        for s in samples {
            let found = !s.z_measured.is_nan();
            if was_found && !found {
                lost_count += 1;
            }
            was_found = found;
        }
        let progress = samples.last().map_or(0.0, |s| s.progress);
        Summary {
            steps: samples.len().saturating_sub(1),
            simulated_s: samples.last().map_or(0.0, |s| s.t),
            mean_abs_lateral_error_m: samples.iter().map(abs).sum::<f64>() / n,
            rms_lateral_error_m: (samples.iter().map(|s| s.lateral_error.powi(2)).sum::<f64>() / n).sqrt(),
            max_abs_lateral_error_m: samples.iter().map(abs).fold(0.0, f64::max),
            steady_mean_lateral_error_m: steady.iter().map(|s| s.lateral_error).sum::<f64>() / ns,
            steady_max_abs_lateral_error_m: steady.iter().map(abs).fold(0.0, f64::max),
            progress_m: progress,
            laps: track_length.map(|l| progress / l),
            line_lost_count: lost_count,
            line_lost_steps: samples.iter().filter(|s| s.z_measured.is_nan()).count(),
            mean_abs_delta_omega: samples.windows(2).map(|w| (w[1].omega - w[0].omega).abs()).sum::<f64>() / (n - 1.0).max(1.0),
        }
    }
}
