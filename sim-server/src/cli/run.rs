//! `sim-server run` (placeholder until it lands).

use super::CliResult;

#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {}

pub fn main(_args: RunArgs) -> CliResult {
    Err("`run` is not implemented yet".into())
}

/// The arguments of a plain `sim-server` with no subcommand.
pub fn default_args() -> RunArgs {
    RunArgs {}
}
