//! The `cavsim` command line: a thin front end over the library.

use cavsim::cli;
use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "cavsim",
    version,
    about = "Mixed human/CAV traffic: calibrate, design, simulate, compare with SUMO"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario and write trajectories, summary and plots.
    Run(cli::run::RunArgs),
    /// Validate a scenario file.
    Check(cli::run::CheckArgs),
    /// Measure the engine's speed (vehicle-steps per second, one core).
    Bench(cli::bench::BenchArgs),
    /// Co-simulation with SUMO: compare, couple, mirror, bench.
    Sumo(cli::sumo::SumoArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let res = match &cli.cmd {
        Cmd::Run(a) => cli::run::execute(a),
        Cmd::Check(a) => cli::run::check(a),
        Cmd::Bench(a) => cli::bench::execute(a),
        Cmd::Sumo(a) => cli::sumo::execute(a),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
