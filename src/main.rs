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
    /// Critical frequencies, the CAV condition and n* for one human sequence.
    Stability(cli::stability::StabilityArgs),
    /// Search the CAV gains that stabilise the most humans; write design.json.
    Design(cli::design::DesignArgs),
    /// Run a scenario over CAV penetration rates and seeds, in parallel.
    Sweep(cli::sweep::SweepArgs),
    /// Combine the folders of sweep shards into one sweep.
    Merge(cli::sweep::MergeArgs),
    /// Smooth raw NGSIM trajectories (sEMA) and report the |a| > 3 m/s^2 shares.
    Smooth(cli::smooth::SmoothArgs),
    /// Calibrate one human-driver model per leader-follower pair (GA) into an inventory.
    Calibrate(cli::calibrate::CalibrateArgs),
    /// Band-limited gains of followers over leaders, pooled, with a null and platoon chains.
    Spectra(cli::spectra::SpectraArgs),
    /// List leader-follower pairs of NGSIM trajectories or a pair file.
    Pairs(cli::pairs::PairsArgs),
    /// Co-simulation with SUMO: compare, couple, mirror, bench.
    Sumo(cli::sumo::SumoArgs),
    /// Check a CAV design in the nonlinear simulator: recorded-leader platoons, ring sweeps.
    Verify(cli::verify::VerifyArgs),
}

fn main() -> ExitCode {
    #[cfg(unix)]
    // SAFETY: setting a signal disposition before any thread starts
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    // a command that fails leaves no partial set of files (sweeps keep
    // their rows to resume; SUMO runs keep the trajectories recorded)
    use cavsim::data::write::staged;
    let res = match &cli.cmd {
        Cmd::Run(a) => staged(|| cli::run::execute(a)),
        Cmd::Check(a) => cli::run::check(a),
        Cmd::Bench(a) => cli::bench::execute(a),
        Cmd::Stability(a) => staged(|| cli::stability::execute(a)),
        Cmd::Design(a) => staged(|| cli::design::execute(a)),
        Cmd::Sweep(a) => cli::sweep::execute(a),
        Cmd::Merge(a) => staged(|| cli::sweep::merge(a)),
        Cmd::Smooth(a) => staged(|| cli::smooth::execute(a)),
        Cmd::Pairs(a) => staged(|| cli::pairs::execute(a)),
        Cmd::Spectra(a) => staged(|| cli::spectra::execute(a)),
        Cmd::Calibrate(a) => staged(|| cli::calibrate::execute(a)),
        Cmd::Sumo(a) => cli::sumo::execute(a),
        Cmd::Verify(a) => staged(|| cli::verify::execute(a)),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
