//! The command line's definition and dispatch, in the library so that
//! completions, manual pages and the help test see the same commands.

use clap::{CommandFactory, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "cavsim",
    version,
    about = "Mixed human/CAV traffic: calibrate, design, simulate, compare with SUMO"
)]
pub struct Cli {
    #[command(subcommand)]
    pub cmd: Cmd,
}

#[derive(Subcommand)]
pub enum Cmd {
    /// Run a scenario and write trajectories, summary and plots.
    Run(super::run::RunArgs),
    /// Validate a scenario file.
    Check(super::run::CheckArgs),
    /// Measure the engine's speed (vehicle-steps per second, one core).
    Bench(super::bench::BenchArgs),
    /// Critical frequencies, the CAV condition and n* for one human sequence.
    Stability(super::stability::StabilityArgs),
    /// Search the CAV gains that stabilise the most humans; write design.json.
    Design(super::design::DesignArgs),
    /// Run a scenario over CAV penetration rates and seeds, in parallel.
    Sweep(super::sweep::SweepArgs),
    /// Combine the folders of sweep shards into one sweep.
    Merge(super::sweep::MergeArgs),
    /// Smooth raw NGSIM trajectories (sEMA) and report the |a| > 3 m/s^2 shares.
    Smooth(super::smooth::SmoothArgs),
    /// Calibrate one human-driver model per leader-follower pair (GA) into an inventory.
    Calibrate(super::calibrate::CalibrateArgs),
    /// Band-limited gains of followers over leaders, pooled, with a null and platoon chains.
    Spectra(super::spectra::SpectraArgs),
    /// List leader-follower pairs of NGSIM trajectories or a pair file.
    Pairs(super::pairs::PairsArgs),
    /// Co-simulation with SUMO: compare, couple, mirror, bench.
    Sumo(super::sumo::SumoArgs),
    /// Check a CAV design in the nonlinear simulator: recorded-leader platoons, ring sweeps.
    Verify(super::verify::VerifyArgs),
    /// Write view.html: the run animated (ring or platoon) beside its time-space diagram.
    View(super::view::ViewArgs),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    Completions(CompletionsArgs),
    /// Write the manual pages (roff) of cavsim and each command.
    Man(ManArgs),
}

#[derive(clap::Args, Debug)]
pub struct CompletionsArgs {
    /// The shell, e.g. `cavsim completions bash > ~/.local/share/bash-completion/completions/cavsim`.
    pub shell: clap_complete::Shell,
}

#[derive(clap::Args, Debug)]
pub struct ManArgs {
    /// Folder for cavsim.1 and cavsim-COMMAND.1 (read with `man -l cavsim.1`).
    #[arg(long, default_value = "out/man")]
    pub out: std::path::PathBuf,
}

/// Run the command `cli` names.
pub fn dispatch(cli: &Cli) -> anyhow::Result<()> {
    // a command that fails leaves no partial set of files (sweeps keep
    // their rows to resume; SUMO runs keep the trajectories recorded)
    use crate::data::write::staged;
    match &cli.cmd {
        // staged inside: `--view` reads the files the run placed
        Cmd::Run(a) => super::run::execute(a),
        Cmd::Check(a) => super::run::check(a),
        Cmd::Bench(a) if a.cost => super::bench_cost::execute(a),
        Cmd::Bench(a) => super::bench::execute(a),
        Cmd::Stability(a) => staged(|| super::stability::execute(a)),
        Cmd::Design(a) => staged(|| super::design::execute(a)),
        Cmd::Sweep(a) => super::sweep::execute(a),
        Cmd::Merge(a) => staged(|| super::sweep::merge(a)),
        Cmd::Smooth(a) => staged(|| super::smooth::execute(a)),
        Cmd::Pairs(a) => staged(|| super::pairs::execute(a)),
        Cmd::Spectra(a) => staged(|| super::spectra::execute(a)),
        Cmd::Calibrate(a) => staged(|| super::calibrate::execute(a)),
        Cmd::Sumo(a) => super::sumo::execute(a),
        Cmd::Verify(a) => staged(|| super::verify::execute(a)),
        Cmd::View(a) => staged(|| super::view::execute(a)),
        Cmd::Completions(a) => completions(a),
        Cmd::Man(a) => staged(|| man(a)),
    }
}

fn completions(a: &CompletionsArgs) -> anyhow::Result<()> {
    clap_complete::generate(
        a.shell,
        &mut Cli::command(),
        "cavsim",
        &mut std::io::stdout(),
    );
    Ok(())
}

/// cavsim.1 and a page per command (`cavsim-sumo-couple.1` for nested ones).
fn man(a: &ManArgs) -> anyhow::Result<()> {
    fn pages(cmd: &clap::Command, name: &str, out: &std::path::Path) -> anyhow::Result<usize> {
        let cmd = cmd.clone().name(name.to_string());
        let mut buf = Vec::new();
        clap_mangen::Man::new(cmd.clone()).render(&mut buf)?;
        crate::report::write_atomic(&out.join(format!("{name}.1")), &buf)?;
        let mut n = 1;
        for sub in cmd.get_subcommands().filter(|s| s.get_name() != "help") {
            n += pages(sub, &format!("{name}-{}", sub.get_name()), out)?;
        }
        Ok(n)
    }
    let mut cmd = Cli::command();
    cmd.build();
    let n = pages(&cmd, "cavsim", &a.out)?;
    eprintln!("wrote {n} manual pages to {}", a.out.display());
    Ok(())
}
