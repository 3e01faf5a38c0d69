//! `sim-server`: run the reference controller headless, analyse the paper's equilibrium, or serve a batch over iceoryx2.

use clap::{Parser, Subcommand};
use sim_server::cli;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "sim-server",
    version,
    about = "Vision-based line-following simulator (Coulaud et al., IFAC 2005)"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a controller headless on a track; write its files to --out.
    ///
    /// The files: metrics.json (every parameter used, the results and how the run ended),
    /// trajectory.csv (one row per step), trajectory.png (the path seen from above),
    /// lateral_error.png (the lateral error of P in mm against time) and speed.png (the path
    /// coloured by the speed; written only where the speed varies, e.g. --controller paper: for a
    /// constant speed the summary line says so instead). On request: frames/frame_NNNNNN.png
    /// (--frames-every) and camera.gif (--gif).
    Run(Box<cli::run::RunArgs>),
    /// Equilibrium, Jacobian, margins and the phase plane of the closed loop on a circle (JSON).
    Analyse(cli::analyse::AnalyseArgs),
    /// Serve a batch of environments over iceoryx2 shared memory.
    Serve(cli::serve::ServeArgs),
    /// Print the JSON schema of the environment configuration (every field's type, default, range and doc).
    Schema,
}

fn main() -> ExitCode {
    let parsed = Cli::parse();
    let result = match parsed.command {
        None => cli::run::main(cli::run::default_args()),
        Some(Command::Run(args)) => cli::run::main(*args),
        Some(Command::Analyse(args)) => cli::analyse::main(args),
        Some(Command::Serve(args)) => cli::serve::main(args),
        Some(Command::Schema) => cli::schema::main(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
