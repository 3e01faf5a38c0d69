//! Closed-loop runs of a controller on one environment: the engine behind `sim-server run`
//! and the tests that check the paper's predictions.

use crate::env::{BatchEnv, EnvCommand, OwnedBatch};
use crate::metrics::EpisodeFigures;
use crate::track::Track;
use controllers::{Observation, Policy};
use protocol::{EnvConfig, EnvRecord};
use serde::Serialize;
use std::path::Path;

/// One row of a trajectory (the columns of `trajectory.csv`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Sample {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub v: f64,
    pub omega: f64,
    /// The camera's pan angle on this frame (rad, left positive).
    pub pan: f64,
    /// Z measured by the controller on this frame (NaN when it lost the line).
    pub z_measured: f64,
    /// Z from the true geometry at the controller's horizon (NaN when the horizon misses the line in view).
    pub z_exact: f64,
    pub lateral_error: f64,
    pub progress: f64,
}

/// How a run ended (`metrics.json`'s `ending`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Ending {
    /// It ran its whole duration.
    Completed,
    /// The environment terminated it: the line lost, or P too far from it.
    Terminated,
    /// P reached the end of an open track: the line is done (a completion, not a loss).
    EndOfTrack,
}

impl Ending {
    /// The ending as the summary line says it.
    pub fn describe(self) -> &'static str {
        match self {
            Ending::Completed => "completed",
            Ending::Terminated => "terminated",
            Ending::EndOfTrack => "reached the end of the track",
        }
    }
}

pub struct RunOutput {
    pub samples: Vec<Sample>,
    pub ending: Ending,
    /// The environment's record of the last state (its episode figures cover the whole run).
    pub last_record: EnvRecord,
    /// Frames kept on request (every `keep_frames_every` steps), with their step index.
    pub frames: Vec<(usize, Vec<u8>)>,
    /// The track the run ran (a random track without a seed: the one the reset drew).
    pub track: Track,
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
    on_step: impl FnMut(usize),
) -> Result<RunOutput, Box<dyn std::error::Error>> {
    run_closed_loop_watched(
        config,
        base_dir,
        policy,
        steps,
        seed,
        keep_frames_every,
        on_step,
        |_| {},
    )
}

/// [`run_closed_loop`], with `watch` shown the batch at every observed state (the reset's
/// first, then after each step), as `sim-server run --video` draws it.
#[allow(clippy::too_many_arguments)]
pub fn run_closed_loop_watched(
    config: EnvConfig,
    base_dir: &Path,
    policy: &mut dyn Policy,
    steps: usize,
    seed: u64,
    keep_frames_every: Option<usize>,
    mut on_step: impl FnMut(usize),
    mut watch: impl FnMut(&OwnedBatch),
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
        let exact = batch.env.exact_view(0, policy.horizon_m(), &mut crossings);
        let pan = batch.env.pan(0);
        let action = policy.act(&Observation {
            frame: batch.frame(0),
            exact: Some(exact),
            pan,
        });
        let r = batch.records[0];
        watch(&batch);
        samples.push(Sample {
            t: r.time,
            x: r.x,
            y: r.y,
            theta: r.theta,
            v: action.v,
            omega: action.omega,
            pan,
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
            ending = if r.end_of_track != 0 {
                Ending::EndOfTrack
            } else {
                Ending::Terminated
            };
            break;
        }
        if i == steps {
            break;
        }
        batch.apply(&[EnvCommand::Step {
            omega: action.omega,
            v: Some(action.v),
            pan: action.pan,
        }])?;
        on_step(i);
    }
    Ok(RunOutput {
        samples,
        ending,
        last_record: batch.records[0],
        frames,
        track: batch.env.track(0).clone(),
    })
}

/// Summary statistics of a run (the `results` of `metrics.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub steps: usize,
    pub duration_s: f64,
    /// The environment's episode figures (`crate::metrics`), the benchmark's too.
    #[serde(flatten)]
    pub episode: EpisodeFigures,
    pub progress_m: f64,
    /// Progress divided by the track length (closed tracks), else None.
    pub laps: Option<f64>,
    /// Over the last quarter of the run: the steady state on a circle.
    pub steady_mean_lateral_error_m: f64,
    pub steady_max_abs_lateral_error_m: f64,
    /// Times the controller lost the line (found → not found transitions of its measurement).
    /// At the end of an open track the line leaves the view before P gets there: the samples
    /// from that last loss to the end are not counted (the line ended, it was not lost).
    pub line_lost_count: usize,
    /// Steps with the line lost to the controller (the same samples left out).
    pub line_lost_steps: usize,
}

impl Summary {
    pub fn of(run: &RunOutput) -> Summary {
        let samples = &run.samples;
        let r = &run.last_record;
        let steady = &samples[samples.len() * 3 / 4..];
        let ns = steady.len().max(1) as f64;
        let counted = match run.ending {
            Ending::EndOfTrack => {
                let last_found = samples.iter().rposition(|s| !s.z_measured.is_nan());
                last_found.map_or(&samples[..], |i| &samples[..=i])
            }
            Ending::Completed | Ending::Terminated => &samples[..],
        };
        let mut lost_count = 0;
        let mut was_found = true;
        for s in counted {
            let found = !s.z_measured.is_nan();
            if was_found && !found {
                lost_count += 1;
            }
            was_found = found;
        }
        Summary {
            steps: r.step as usize,
            duration_s: r.time,
            episode: EpisodeFigures::of_record(r),
            progress_m: r.progress,
            laps: Some(r.laps).filter(|l| !l.is_nan()),
            steady_mean_lateral_error_m: steady.iter().map(|s| s.lateral_error).sum::<f64>() / ns,
            steady_max_abs_lateral_error_m: steady
                .iter()
                .map(|s| s.lateral_error.abs())
                .fold(0.0, f64::max),
            line_lost_count: lost_count,
            line_lost_steps: counted.iter().filter(|s| s.z_measured.is_nan()).count(),
        }
    }
}
