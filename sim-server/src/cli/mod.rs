//! The subcommands of the `sim-server` binary, one module each.

pub mod analyse;
pub mod run;
pub mod serve;

/// What a subcommand returns: errors are printed as `error: ...` and exit with status 2.
pub type CliResult = Result<(), Box<dyn std::error::Error>>;
