//! `cavsim run` and `cavsim check`.

use super::progress::Progress;
use crate::report::formats::TrajectoryFormat;
use crate::report::run_output::write_run;
use crate::scenario::Scenario;
use crate::sim::run::{run, RunSettings};
use anyhow::Context;
use std::path::{Path, PathBuf};

/// The README's main example, compiled in so that `cavsim run` works on a
/// fresh machine without any file.
pub const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/sugiyama_ring.toml");

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Scenario file (TOML); default: the embedded scenarios/sugiyama_ring.toml.
    pub scenario: Option<PathBuf>,
    /// Output folder; default: out/<scenario name>/.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seed of every random draw (default: the scenario's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Print summary.json on stdout (the rest goes to stderr).
    #[arg(long)]
    pub json: bool,
    /// Also write view.html, the run animated (needs the trajectories).
    #[arg(long)]
    pub view: bool,
    /// Trajectory file: csv (trajectories.csv), fcd (SUMO's FCD XML,
    /// trajectories.fcd.xml) or parquet (trajectories.parquet; needs the
    /// `parquet` feature).
    #[arg(long, default_value = "csv", value_parser = TrajectoryFormat::parser())]
    pub format: TrajectoryFormat,
    /// Step roads of at least 20,000 vehicles on this many threads; the
    /// run is the same whatever the count.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    pub threads: u16,
}

#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
}

/// The result of one scenario run, as `cavsim run` reports it.
pub struct RunResult {
    pub summary: crate::sim::metrics::Summary,
    /// What summary.json holds.
    pub json: serde_json::Value,
    pub out: PathBuf,
}

pub fn execute(args: &RunArgs) -> anyhow::Result<()> {
    if args.view && args.format != TrajectoryFormat::Csv {
        anyhow::bail!("--view reads trajectories.csv: it needs --format csv");
    }
    let out = crate::data::write::staged(|| execute_run(args))?;
    if args.view {
        let page = out.join("view.html");
        let frames = crate::data::write::staged(|| crate::report::view::write_view(&out, &page))?;
        eprintln!("wrote {} ({frames} frames)", page.display());
    }
    Ok(())
}

/// The run and its files; returns the output folder.
fn execute_run(args: &RunArgs) -> anyhow::Result<PathBuf> {
    let json = super::json::JsonOut::start(args.json)?;
    let sc = match &args.scenario {
        Some(p) => Scenario::load(p)?,
        None => {
            let name = "<embedded>/sugiyama_ring.toml";
            crate::data::provenance::record_bytes(name, DEFAULT_SCENARIO.as_bytes());
            Scenario::parse(DEFAULT_SCENARIO, Path::new(name))?
        }
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| super::default_out(&sc.name));
    let threads = usize::from(args.threads);
    let res = super::on_threads((threads > 1).then_some(threads), || {
        run_scenario(&sc, (args.seed, threads), &out, true, args.format)
    })??;
    let s = &res.summary;
    println!(
        "{}: {} vehicles ({} CAV), {} s: mean speed {:.3} m/s, speed std {:.3} m/s, min headway {:.2} m, collisions {}, stops {}{}{}",
        sc.name,
        s.vehicles,
        s.cavs,
        s.duration,
        s.mean_speed,
        s.speed_std,
        s.min_headway,
        s.collisions,
        s.stops,
        s.wave_speed_kmh.map(|w| format!(", jam wave {w:.1} km/h")).unwrap_or_default(),
        s.amplification.map(|a| format!(", amplification {a:.3}")).unwrap_or_default(),
    );
    println!("wrote {}", res.out.display());
    if let Some(w) = collision_warning(&sc.name, s) {
        eprintln!("{w}");
    }
    json.print(&res.json)?;
    Ok(res.out)
}

/// The warning `run` prints when its run collided, naming it.
pub fn collision_warning(name: &str, s: &crate::sim::metrics::Summary) -> Option<String> {
    (s.collisions > 0).then(|| {
        format!(
            "warning: run {name} (seed {}) recorded {} collisions{}; see collision_events in summary.json",
            s.seed,
            s.collisions,
            if s.humans_overlap {
                ", human drivers overlapping their leaders"
            } else {
                ""
            }
        )
    })
}

/// Build, run and write one scenario for one seed, stepped on `threads`.
pub fn run_scenario(
    sc: &Scenario,
    (seed, threads): (Option<u64>, usize),
    out: &Path,
    show_progress: bool,
    format: TrajectoryFormat,
) -> anyhow::Result<RunResult> {
    let seed = seed.unwrap_or(sc.file().seed);
    let mut b = sc.build(seed)?;
    b.sim.set_threads(threads);
    let settings = RunSettings {
        duration: b.duration,
        warmup: b.warmup,
        interval: b.interval,
        record: b.trajectories,
        seed,
    };
    let mut bar = show_progress.then(|| Progress::new(1000, &sc.name));
    let (summary, traj) = run(&mut b.sim, &settings, &mut |f| {
        if let Some(p) = bar.as_mut() {
            p.set((f * 1000.0) as u64)
        }
    });
    if let Some(p) = bar {
        p.finish();
    }
    let extra = run_extra(sc, &b);
    let json = write_run(out, &b.sim, &summary, extra, &traj, b.plots, format)
        .with_context(|| format!("writing results to {}", out.display()))?;
    Ok(RunResult {
        summary,
        json,
        out: out.to_path_buf(),
    })
}

/// The keys summary.json adds to the run's summary: the scenario, its road
/// and the CAVs' places.
pub fn run_extra(sc: &Scenario, b: &crate::scenario::Instance) -> serde_json::Value {
    let road = match sc.file().road {
        crate::scenario::Road::Ring { length } => {
            serde_json::json!({"type": "ring", "length": length})
        }
        crate::scenario::Road::Straight => serde_json::json!({"type": "straight"}),
    };
    serde_json::json!({
        "scenario": sc.name,
        "scenario_file": sc.path.display().to_string(),
        "road": road,
        "vehicle_length": sc.file().vehicles.length,
        "cav_indices": b.cav_indices,
        "update": b.sim.rule,
    })
}

pub fn check(args: &CheckArgs) -> anyhow::Result<()> {
    let sc = Scenario::load(&args.scenario)?;
    // a build also checks what only a draw can reveal (e.g. equilibria)
    sc.build(sc.file().seed)?;
    println!(
        "{}: ok ({} vehicles, {} CAV)",
        args.scenario.display(),
        sc.vehicle_count(),
        sc.cav_count()
    );
    Ok(())
}
