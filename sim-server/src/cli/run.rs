//! `sim-server run`: a controller headless on a track, writing `metrics.json`, `trajectory.csv`,
//! `trajectory.png`, `lateral_error.png`, `speed.png` (the path coloured by the speed, where the
//! speed varies) and, on request, camera frames (PNG) or an animated GIF.

use super::{parse_seed, CliResult, Resolution};
use crate::runner::{run_closed_loop_watched, Sample, Summary};
use crate::track::Track;
use clap::ValueEnum;
use controllers::{
    ControllerSpec, FocusRule, Horizon, PaperOptions, PaperTuning, Perception, Recentre,
};
use protocol::{CameraModel, ConfigError, EnvConfig, ReferenceLaw, TrackSpec};
use serde_json::json;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ControllerArg {
    /// The paper's ω = k·Z at constant V0.
    Kz,
    /// Section 6: k adapted to the estimated curvature so that P sits on the line.
    Section6,
    /// The paper's full system: section 6 with camera pan, speed modulation (--v0 is the
    /// ceiling), an adaptive horizon (--horizon-m is the farthest) and the width check.
    Paper,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum PerceptionArg {
    /// Z from the camera frame (threshold the horizon row).
    Image,
    /// Z from the true geometry (tells control error from image-processing error).
    Exact,
}

/// The flags that set configuration values are `Option`s: the effective configuration is
/// `EnvConfig::default()`, then the `--config` file, then only the flags that were given.
/// Numbers may be negative on the command line, so the range check (not the parser) reports them.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// Track: straight, circle:radius=R, s-curve:radius=R, paper, random:seed=N (random: one drawn
    /// from the run's seed), or a .json/.toml file [default: the --config file's track, else paper].
    #[arg(long)]
    pub track: Option<TrackSpec>,
    /// Environment configuration file (JSON or TOML, the schema of `sim-server schema`); the flags below override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "kz")]
    pub controller: ControllerArg,
    /// Forward speed V0 (m/s) [default: the --config file's v0, else 0.2].
    #[arg(long, allow_negative_numbers = true)]
    pub v0: Option<f64>,
    /// Gain k (rad/s per m). Default: 4·V0/H², the critically damped family ϖ = σ²/4.
    #[arg(long, allow_negative_numbers = true)]
    pub k: Option<f64>,
    /// Horizon as a ground distance ahead of the rear axle (m); the nearest image row is used.
    #[arg(long, conflicts_with = "horizon_row", allow_negative_numbers = true)]
    pub horizon_m: Option<f64>,
    /// Horizon as an image row (0 = top).
    #[arg(long, allow_negative_numbers = true)]
    pub horizon_row: Option<u32>,
    /// The paper's σ = H/R (with --varpi and --radius, instead of --k and --horizon-m).
    #[arg(long, requires_all = ["varpi", "radius"], allow_negative_numbers = true)]
    pub sigma: Option<f64>,
    /// The paper's ϖ = V0/(k·R²).
    #[arg(long, requires_all = ["sigma", "radius"], allow_negative_numbers = true)]
    pub varpi: Option<f64>,
    /// The circle radius R that σ and ϖ refer to (m).
    #[arg(long, requires_all = ["sigma", "varpi"], allow_negative_numbers = true)]
    pub radius: Option<f64>,
    /// Grey level at or above which a pixel counts as line [default: halfway between the line and the ground].
    #[arg(long, allow_negative_numbers = true)]
    pub threshold: Option<u8>,
    #[arg(long, value_enum, default_value = "image")]
    pub perception: PerceptionArg,
    /// Simulated time (s).
    #[arg(long, default_value_t = 60.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// Control period (s) [default: the --config file's dt, else 1/25 s].
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,
    #[arg(long, default_value_t = 1, value_parser = parse_seed, allow_negative_numbers = true)]
    pub seed: u64,
    /// Camera resolution WIDTHxHEIGHT (same optics), e.g. 160x120.
    #[arg(long)]
    pub resolution: Option<Resolution>,
    /// Initial lateral offset of P from the line (m, left positive).
    #[arg(long, allow_negative_numbers = true)]
    pub start_offset_m: Option<f64>,
    /// Initial heading error (degrees).
    #[arg(long, allow_negative_numbers = true)]
    pub start_heading_deg: Option<f64>,
    /// Enable wheel-speed limits with this maximum wheel speed (m/s), with the --config file's axle (default 7.4 cm).
    #[arg(long, allow_negative_numbers = true)]
    pub max_wheel_speed: Option<f64>,
    /// Sensor noise: standard deviation of per-pixel noise (grey levels).
    #[arg(long, allow_negative_numbers = true)]
    pub noise_std: Option<f64>,
    /// Lighting changes per episode: gain jitter (fraction), offset jitter and shadow-ramp jitter (grey levels).
    #[arg(long, num_args = 3, value_names = ["GAIN", "OFFSET", "RAMP"], allow_negative_numbers = true)]
    pub lighting: Option<Vec<f64>>,
    /// The randomized world's preset: none (the clean world) or full (every item at its moderate
    /// value); the --config file's explicit items win over it [default: the --config file's, else none].
    #[arg(long)]
    pub randomization: Option<protocol::RandomizationPreset>,
    /// Output directory.
    #[arg(long, default_value = "runs/latest")]
    pub out: PathBuf,
    /// Save every N-th camera frame as PNG under OUT/frames/.
    #[arg(long, allow_negative_numbers = true)]
    pub frames_every: Option<usize>,
    /// Also write the saved frames as OUT/camera.gif (implies --frames-every 5 unless given).
    #[arg(long)]
    pub gif: bool,
    /// Write the episode's full picture at every step (the top view, the camera frame, the
    /// caption; 640 px wide, at the control rate) as a video: OUT.mp4 (needs ffmpeg) or OUT.gif.
    #[arg(long, value_name = "OUT.mp4|OUT.gif")]
    pub video: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub paper: PaperArgs,
}

/// The parts and settings of `--controller paper` (each part can be switched off alone).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct PaperArgs {
    /// paper: keep the camera straight ahead.
    #[arg(long)]
    pub no_pan: bool,
    /// paper: constant speed V0 instead of V from the curvature.
    #[arg(long)]
    pub no_speed_modulation: bool,
    /// paper: keep every bright run, whatever its width.
    #[arg(long)]
    pub no_width_check: bool,
    /// paper: always aim at --horizon-m instead of H = σ*/|c|.
    #[arg(long)]
    pub fixed_horizon: bool,
    /// paper: speed floor (m/s) [default: V0/10].
    #[arg(long)]
    pub v_min: Option<f64>,
    /// paper: lateral-acceleration bound of the speed modulation, V = √(a/|c|) (m/s²) [default: 0.15].
    #[arg(long)]
    pub lateral_accel: Option<f64>,
    /// paper: the σ = H·|c| the adaptive horizon aims at [default: 0.7].
    #[arg(long)]
    pub target_sigma: Option<f64>,
    /// paper: half-width of the focus rule's dead band (pixels from the centre column) [default: 8].
    #[arg(long)]
    pub pan_dead_band_px: Option<f64>,
    /// paper: re-centre by this fixed step (degrees) instead of proportionally.
    #[arg(long, conflicts_with = "pan_gain")]
    pub pan_step_deg: Option<f64>,
    /// paper: proportional re-centring, the fraction of the line's bearing turned per frame [default: 0.8].
    #[arg(long)]
    pub pan_gain: Option<f64>,
    /// The camera's pan range ±degrees [default: 90].
    #[arg(long)]
    pub pan_range_deg: Option<f64>,
    /// The camera's pan rate limit (degrees/s) [default: 360].
    #[arg(long)]
    pub pan_rate_deg_s: Option<f64>,
}

impl PaperArgs {
    pub fn tuning(&self) -> PaperTuning {
        let default = FocusRule::default();
        let focus = (self.pan_dead_band_px.is_some()
            || self.pan_step_deg.is_some()
            || self.pan_gain.is_some())
        .then(|| FocusRule {
            dead_band_px: self.pan_dead_band_px.unwrap_or(default.dead_band_px),
            recentre: match (self.pan_step_deg, self.pan_gain) {
                (Some(deg), _) => Recentre::Step(deg.to_radians()),
                (None, Some(g)) => Recentre::Proportional(g),
                (None, None) => default.recentre,
            },
        });
        PaperTuning {
            options: PaperOptions {
                pan: !self.no_pan,
                speed_modulation: !self.no_speed_modulation,
                width_check: !self.no_width_check,
                adaptive_horizon: !self.fixed_horizon,
            },
            v_min: self.v_min,
            lateral_accel: self.lateral_accel,
            target_sigma: self.target_sigma,
            focus,
        }
    }
}

/// What `metrics.json`'s `run_loop_steps_per_second` measures (written next to it).
pub const RUN_LOOP_MEASURES: &str = "steps per second of wall time of this run's whole loop on \
    one thread: the env step (render, record), the controller on the frame, and the trajectory \
    (and any kept frames) recorded every step; the env step alone is the `step` group of \
    `cargo bench -p sim-server --bench render` (the README's time per step)";

/// The longest run: its trajectory is kept in memory (80 bytes a step, 800 MB at this limit).
pub const MAX_RUN_STEPS: usize = 10_000_000;
/// The most memory the kept camera frames of one run may take.
pub const MAX_FRAME_BYTES: usize = 2 << 30;

/// The arguments of a plain `sim-server` with no subcommand.
pub fn default_args() -> RunArgs {
    use clap::Parser;
    #[derive(Parser)]
    struct Wrapper {
        #[command(flatten)]
        args: RunArgs,
    }
    Wrapper::parse_from(["run"]).args
}

impl RunArgs {
    /// The environment configuration these flags describe, and the folder relative track files are read from.
    pub fn env_config(&self) -> Result<(EnvConfig, PathBuf), Box<dyn std::error::Error>> {
        let (mut cfg, base_dir) = match &self.config {
            Some(path) => super::load_config_file(path)?,
            None => (EnvConfig::default(), PathBuf::from(".")),
        };
        if let Some(track) = &self.track {
            cfg.track = track.clone().into();
        }
        if let Some(v0) = self.v0 {
            cfg.v0 = v0;
        }
        if let Some(dt) = self.dt {
            cfg.dt = dt;
        }
        if let Some(res) = self.resolution {
            cfg.camera = CameraModel {
                width: res.width,
                height: res.height,
                ..cfg.camera
            };
        }
        if let Some(off) = self.start_offset_m {
            cfg.start.lateral_offset_m = off;
        }
        if let Some(deg) = self.start_heading_deg {
            cfg.start.heading_offset_rad = deg.to_radians();
        }
        if let Some(max) = self.max_wheel_speed {
            // The file's axle (or the default one) is kept: the flag sets the speed only.
            let limits = cfg.wheel_limits.take().unwrap_or_default();
            cfg.wheel_limits = Some(protocol::config::WheelLimits {
                max_wheel_speed: max,
                ..limits
            });
        }
        if let Some(std) = self.noise_std {
            cfg.sensor.noise_std = std;
        }
        if let Some(l) = &self.lighting {
            (
                cfg.sensor.gain_jitter,
                cfg.sensor.offset_jitter,
                cfg.sensor.ramp_jitter,
            ) = (l[0], l[1], l[2]);
        }
        if let Some(preset) = self.randomization {
            cfg.randomization.preset = preset;
        }
        if let Some(range) = self.paper.pan_range_deg {
            cfg.camera.pan.range_deg = range;
        }
        if let Some(rate) = self.paper.pan_rate_deg_s {
            cfg.camera.pan.rate_deg_s = rate;
        }
        // The configuration first: its errors name the field the user gave, before the
        // controller (built from it) reports a consequence under another name.
        cfg.validate()?;
        if cfg.track.specs().len() > 1 {
            return Err(ConfigError::new(
                "track",
                format!(
                    "is a list of {} tracks; a run drives one environment on one track: give one \
                     (--track, or a one-entry list); a list is for a batch (`serve`), where env i runs track[i % len]",
                    cfg.track.specs().len()
                ),
            )
            .into());
        }
        ConfigError::check_above("duration", self.duration, 0.0, 1e6)?;
        Ok((cfg, base_dir))
    }

    /// The number of control periods of the run, bounded so that the trajectory (and the kept
    /// frames) fit in memory; the error names `duration`/`dt` (or `frames_every`) and the limit.
    pub fn step_count(&self, cfg: &EnvConfig) -> Result<usize, ConfigError> {
        let steps = (self.duration / cfg.dt).round();
        if steps > MAX_RUN_STEPS as f64 {
            return Err(ConfigError::new(
                "duration",
                format!(
                    "{} s at dt = {} s is {steps:.0} steps, more than the limit of {MAX_RUN_STEPS} steps of one run (duration / dt); \
                     shorten --duration or lengthen --dt",
                    self.duration, cfg.dt
                ),
            ));
        }
        let steps = steps as usize;
        if let Some(every) = self.frames_every.or(self.gif.then_some(5)) {
            if every == 0 {
                return Err(ConfigError::new(
                    "frames_every",
                    "0 is outside the allowed range [1, steps]",
                ));
            }
            let bytes =
                (steps / every + 1) as f64 * cfg.camera.width as f64 * cfg.camera.height as f64;
            if bytes > MAX_FRAME_BYTES as f64 {
                return Err(ConfigError::new(
                    "frames_every",
                    format!("keeping every {every}-th of {steps} frames takes {:.1} GB, more than the limit of {:.1} GB; give a larger --frames-every", bytes / 1e9, MAX_FRAME_BYTES as f64 / 1e9),
                ));
            }
        }
        Ok(steps)
    }

    pub fn controller_spec(&self, cfg: &EnvConfig) -> ControllerSpec {
        ControllerSpec {
            kind: match self.controller {
                ControllerArg::Kz => ReferenceLaw::Kz,
                ControllerArg::Section6 => ReferenceLaw::Section6,
                ControllerArg::Paper => ReferenceLaw::Paper,
            },
            v0: cfg.v0,
            k: self.k,
            horizon: self
                .horizon_m
                .map(Horizon::Metres)
                .or(self.horizon_row.map(Horizon::Row)),
            sigma_varpi: self
                .sigma
                .zip(self.varpi)
                .zip(self.radius)
                .map(|((s, w), r)| (s, w, r)),
            threshold: self
                .threshold
                .unwrap_or_else(|| cfg.line.midpoint_threshold()),
            perception: match self.perception {
                PerceptionArg::Image => Perception::Image,
                PerceptionArg::Exact => Perception::Exact,
            },
            paper: self.paper.tuning(),
        }
    }
}

pub fn main(args: RunArgs) -> CliResult {
    let (mut cfg, base_dir) = args.env_config()?;
    let base_dir = base_dir.as_path();
    let mut policy = args.controller_spec(&cfg).build(&cfg)?;
    // The per-step exact Z of the records is measured at the controller's own horizon.
    cfg.reference_horizon_m = policy.horizon_m();
    let steps = args.step_count(&cfg)?;
    let frames_every = args.frames_every.or(args.gif.then_some(5));

    let bar = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(steps as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} simulating [{bar:40}] {pos}/{len} steps ({per_sec}, eta {eta})",
        )
        .unwrap()
        .progress_chars("=> "),
    );
    let mut video = args
        .video
        .as_deref()
        .map(|p| crate::view::video::RunVideo::new(p, args.seed, 640))
        .transpose()?;
    let started = std::time::Instant::now();
    let output = run_closed_loop_watched(
        cfg.clone(),
        base_dir,
        policy.as_mut(),
        steps,
        args.seed,
        frames_every,
        |i| {
            if i % 64 == 0 {
                bar.set_position(i as u64);
            }
        },
        |batch| {
            if let Some(v) = video.as_mut() {
                v.record(batch);
            }
        },
    )?;
    bar.finish_and_clear();
    if let Some(v) = video {
        v.finish()?;
    }
    let wall = started.elapsed().as_secs_f64();
    let track = &output.track;
    let spec = cfg.track.first();

    fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create --out {}: {e}", args.out.display()))?;
    let summary = Summary::of(&output);
    let controller = policy.describe();
    let paper = paper_parameters(
        spec,
        track,
        policy.horizon_m(),
        controller.get("k").and_then(|k| k.as_f64()),
        cfg.v0,
    );
    let metrics = json!({
        "track": spec.to_string(),
        // The seed of the random track run (drawn by the reset when the spec has none), else null.
        "track_seed": Some(output.last_record.track_seed).filter(|&s| s >= 0),
        "track_length_m": track.length(),
        "track_closed": track.is_closed(),
        "track_min_radius_m": Some(track.min_radius()).filter(|r| r.is_finite()),
        "track_inflection_points_m": track.inflection_points(),
        "controller": controller,
        "horizon_m": policy.horizon_m(),
        "k": controller.get("k"),
        "v0": cfg.v0,
        "paper_parameters": paper,
        "seed": args.seed,
        "duration_s": args.duration,
        "dt": cfg.dt,
        "environment": cfg,
        // What the last episode drew (`randomization.robot`; 0 when off).
        "robot_draws": { "slip": output.last_record.slip, "latency_steps": output.last_record.latency_steps },
        "ending": output.ending,
        "results": summary,
        "world": output.last_record.world,
        "wall_time_s": wall,
        // Not the env's step time (the step benchmark's): the whole loop of this run.
        "run_loop_steps_per_second": summary.steps as f64 / wall.max(1e-9),
        "run_loop_steps_per_second_measures": RUN_LOOP_MEASURES,
    });
    let metrics_path = args.out.join("metrics.json");
    fs::write(
        &metrics_path,
        serde_json::to_string_pretty(&metrics)? + "\n",
    )?;
    write_csv(&args.out.join("trajectory.csv"), &output.samples)?;
    let path: Vec<(f64, f64)> = output.samples.iter().map(|s| (s.x, s.y)).collect();
    let centre: Vec<(f64, f64)> = track
        .sample_centre_line(0.01)
        .iter()
        .map(|p| (p.x, p.y))
        .collect();
    let title = format!(
        "{} - {} (seed {})",
        spec,
        controller["controller"].as_str().unwrap_or("?"),
        args.seed
    );
    crate::plot::top_view_png(
        &args.out.join("trajectory.png"),
        &title,
        &centre,
        track.is_closed(),
        &[("P (rear axle)", &path, [200, 30, 30])],
    )?;
    let speeds: Vec<f64> = output.samples.iter().map(|s| s.v).collect();
    let (v_lo, v_hi) = crate::plot::charts::value_range(&speeds);
    let speed_note = if v_hi > v_lo {
        crate::plot::charts::top_view_by_value_png(
            &args.out.join("speed.png"),
            &format!("{title}: speed"),
            &centre,
            track.is_closed(),
            &path,
            &speeds,
            "speed (m/s)",
        )?;
        String::new()
    } else {
        // A constant speed is one colour on the path: the picture would say nothing.
        format!("; speed constant at {v_lo:.3} m/s, no speed.png")
    };
    let chart = LateralErrorChart::of(&title, &output.samples);
    crate::plot::line_chart_png(
        &args.out.join("lateral_error.png"),
        &chart.title,
        "time (s)",
        LateralErrorChart::Y_LABEL,
        &[("lateral error", &chart.points, [30, 30, 200])],
    )?;
    if frames_every.is_some() {
        write_frames(&args.out, &cfg.camera, &output.frames, args.gif)?;
    }
    let mut stdout = std::io::stdout().lock();
    writeln!(
        stdout,
        "{}: {} steps, mean |e| {:.2} mm, rms {:.2} mm, max {:.2} mm, progress {:.2} m{}, line lost {} times ({}){}; wrote {}",
        spec,
        summary.steps,
        summary.episode.mean_abs_error_m * 1e3,
        summary.episode.rms_error_m * 1e3,
        summary.episode.max_abs_error_m * 1e3,
        summary.progress_m,
        summary.laps.map_or(String::new(), |l| format!(" ({l:.2} laps)")),
        summary.line_lost_count,
        output.ending.describe(),
        speed_note,
        args.out.display()
    )?;
    Ok(())
}

/// `lateral_error.png`: the lateral error of P in mm (as every other figure) against time, titled
/// with the run, its axis saying which sign is left.
struct LateralErrorChart {
    title: String,
    /// (t in s, lateral error in mm).
    points: Vec<(f64, f64)>,
}

impl LateralErrorChart {
    const Y_LABEL: &'static str = "lateral error (mm, + = P left of the line)";

    fn of(run_title: &str, samples: &[Sample]) -> LateralErrorChart {
        LateralErrorChart {
            title: format!("{run_title}: lateral error of P"),
            points: samples
                .iter()
                .map(|s| (s.t, s.lateral_error * 1e3))
                .collect(),
        }
    }
}

/// σ = H/R and ϖ = V0/(kR²) where they are defined: for the circle's radius, else for the track's
/// smallest radius; on a circle with a fixed gain also the paper's prediction of the steady state.
fn paper_parameters(
    spec: &TrackSpec,
    track: &Track,
    horizon_m: f64,
    k: Option<f64>,
    v0: f64,
) -> serde_json::Value {
    // `left` is +1 when the circle's inside is left of the travel direction (anticlockwise).
    let (radius, on_circle, left) = match spec {
        TrackSpec::Circle { radius, clockwise } => {
            (*radius, true, if *clockwise { -1.0 } else { 1.0 })
        }
        _ => (track.min_radius(), false, 1.0),
    };
    if !radius.is_finite() {
        return serde_json::Value::Null;
    }
    let sigma = horizon_m / radius;
    let mut doc = json!({ "radius_m": radius, "radius_is": if on_circle { "the circle" } else { "the smallest radius of the track" }, "sigma": sigma });
    if let Some(k) = k {
        let varpi = v0 / (k * radius * radius);
        doc["varpi"] = json!(varpi);
        if let (true, Ok(a)) = (
            on_circle,
            crate::analysis::CircleAnalysis::new(sigma, varpi, None),
        ) {
            doc["predicted_op_distance_m"] = json!(a.op_distance(radius));
            // In the records' convention (positive left of the line): P inside by R − |OP|.
            doc["predicted_lateral_error_m"] = json!(-left * a.steady_lateral_error(radius));
        }
    }
    doc
}

/// `trajectory.csv`: one row per sample, the columns named after `Sample`'s fields.
fn write_csv(path: &Path, samples: &[Sample]) -> Result<(), Box<dyn std::error::Error>> {
    let mut out = csv::Writer::from_path(path)?;
    for s in samples {
        out.serialize(s)?;
    }
    out.flush()?;
    Ok(())
}

fn write_frames(
    out: &Path,
    camera: &CameraModel,
    frames: &[(usize, Vec<u8>)],
    gif: bool,
) -> CliResult {
    let dir = out.join("frames");
    fs::create_dir_all(&dir)?;
    let (w, h) = (camera.width, camera.height);
    for (step, data) in frames {
        let img =
            image::GrayImage::from_raw(w, h, data.clone()).ok_or("frame has the wrong size")?;
        img.save(dir.join(format!("frame_{step:06}.png")))?;
    }
    if gif {
        let file = fs::File::create(out.join("camera.gif"))?;
        let mut enc = image::codecs::gif::GifEncoder::new_with_speed(file, 10);
        enc.set_repeat(image::codecs::gif::Repeat::Infinite)?;
        for (_, data) in frames {
            let rgba: Vec<u8> = data.iter().flat_map(|&g| [g, g, g, 255]).collect();
            let img = image::RgbaImage::from_raw(w, h, rgba).ok_or("frame has the wrong size")?;
            enc.encode_frame(image::Frame::from_parts(
                img,
                0,
                0,
                image::Delay::from_numer_denom_ms(200, 1),
            ))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lateral_error_chart_is_in_mm_titled_with_the_run_and_says_which_sign_is_left() {
        let samples = [Sample {
            t: 0.5,
            lateral_error: 0.0123,
            ..Default::default()
        }];
        let chart = LateralErrorChart::of("paper - kz (seed 1)", &samples);
        assert_eq!(chart.points.len(), 1);
        assert!((chart.points[0].1 - 12.3).abs() < 1e-9 && chart.points[0].0 == 0.5);
        assert!(chart.title.starts_with("paper - kz (seed 1)"));
        assert!(
            LateralErrorChart::Y_LABEL.contains("mm")
                && LateralErrorChart::Y_LABEL.contains("+ = P left")
        );
    }
}
