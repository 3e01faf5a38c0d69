//! `sim-server serve`: serve a batch of environments over iceoryx2 shared memory.

use super::{CliResult, Resolution};
use crate::env::BatchEnv;
use crate::service::{self, ExitReason, ServeOptions};
use controllers::ControllerSpec;
use protocol::{CameraModel, ConfigError, EnvConfig, TrackSpec};
use std::path::PathBuf;
use std::time::Duration;

#[derive(clap::Args, Debug, Clone)]
pub struct ServeArgs {
    /// Instance name: the services are `linefollow/NAME/...`, so servers of different names run side by side.
    #[arg(long)]
    pub name: String,
    /// Number of environments stepped together.
    #[arg(long, default_value_t = 1)]
    pub num_envs: usize,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// The environment configuration as a JSON document (unknown keys are errors).
    #[arg(long, conflicts_with = "config")]
    pub config_json: Option<String>,
    /// The environment configuration as a JSON or TOML file.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override the track (`circle:radius=0.8`, `paper`, `random` for one drawn per episode, ...);
    /// given more than once, a list: env i runs the (i mod count)-th.
    #[arg(long)]
    pub track: Vec<TrackSpec>,
    /// Override the camera resolution WIDTHxHEIGHT, e.g. 80x60 (the camera geometry is kept).
    #[arg(long)]
    pub resolution: Option<Resolution>,
    /// Busy-poll this many microseconds for the next request before blocking (0: block at once).
    #[arg(long, default_value_t = 0)]
    pub spin_us: u64,
    /// Exit when this process is gone (the client that started the server).
    #[arg(long)]
    pub client_pid: Option<u32>,
    /// Gain k of the reference law when it is k·Z (`reference_law = "kz"`), whose ω every record
    /// carries as `reference_omega` [default: 4·V0/H² at the config's `reference_horizon_m`, as `sim-server run` uses].
    #[arg(long, allow_negative_numbers = true)]
    pub reference_k: Option<f64>,
    /// Do not compute the reference law (`reference_omega` is NaN).
    #[arg(long)]
    pub no_reference: bool,
    /// Print nothing when ready.
    #[arg(long)]
    pub quiet: bool,
}

/// The effective configuration of `serve` (file or JSON, then the flag overrides), validated.
pub fn effective_config(
    args: &ServeArgs,
) -> Result<(EnvConfig, PathBuf), Box<dyn std::error::Error>> {
    let cwd = std::env::current_dir()?;
    let (mut cfg, base_dir) = match (&args.config_json, &args.config) {
        (Some(text), _) => (EnvConfig::from_json(text)?, cwd),
        (None, Some(path)) => super::load_config_file(path)?,
        (None, None) => (EnvConfig::default(), cwd),
    };
    match args.track.as_slice() {
        [] => {}
        [one] => cfg.track = one.clone().into(),
        many => cfg.track = many.to_vec().into(),
    }
    if let Some(res) = args.resolution {
        cfg.camera = CameraModel {
            width: res.width,
            height: res.height,
            ..cfg.camera
        };
    }
    cfg.validate()?;
    Ok((cfg, base_dir))
}

pub fn main(args: ServeArgs) -> CliResult {
    let (cfg, base_dir) = effective_config(&args)?;
    let reference = (!args.no_reference).then(|| ControllerSpec::reference(&cfg, args.reference_k));
    let mut env = BatchEnv::new(cfg, args.num_envs, args.threads, &base_dir)?;
    env.set_reference(reference.as_ref()).map_err(|e| {
        if e.field == "k" {
            ConfigError::new("reference_k", e.message)
        } else {
            e
        }
    })?;
    let opts = ServeOptions {
        name: args.name.clone(),
        spin: Duration::from_micros(args.spin_us),
        client_pid: args.client_pid,
        verbose: !args.quiet,
    };
    let why = service::serve(env, &opts)?;
    if !args.quiet {
        match why {
            ExitReason::Closed => eprintln!("sim-server: `{}` closed by its client", args.name),
            ExitReason::Signal => eprintln!("sim-server: `{}` stopped by a signal", args.name),
            ExitReason::ClientGone(why) => eprintln!("sim-server: `{}` stopping: {why}", args.name),
        }
    }
    Ok(())
}
