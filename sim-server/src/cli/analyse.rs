//! `sim-server analyse` (placeholder until it lands).

use super::CliResult;

#[derive(clap::Args, Debug, Clone)]
pub struct AnalyseArgs {}

pub fn main(_args: AnalyseArgs) -> CliResult {
    Err("`analyse` is not implemented yet".into())
}
