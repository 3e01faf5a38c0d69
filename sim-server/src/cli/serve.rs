//! `sim-server serve` (placeholder until it lands).

use super::CliResult;

#[derive(clap::Args, Debug, Clone)]
pub struct ServeArgs {}

pub fn main(_args: ServeArgs) -> CliResult {
    Err("`serve` is not implemented yet".into())
}
