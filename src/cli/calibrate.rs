//! `cavsim calibrate`: fit one human-driver model per leader-follower pair
//! and write the model inventory.

use super::calibrate_plots;
use crate::calibrate::optim::Optimizer;
use crate::calibrate::space::{Bound, ModelKind, ParamSpace, Tau};
use crate::calibrate::{self, ObjectiveKind, PairOutcome, Settings};
use crate::cli::progress::Progress;
use crate::data::{load_pairs, Format, PairOptions, Sema};
use crate::sim::UpdateRule;
use anyhow::{bail, Context};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct CalibrateArgs {
    /// NGSIM trajectories (raw, smoothed first) or pair files; the pairs of
    /// several files are calibrated together, in the order given.
    #[arg(required = true)]
    pub input: Vec<PathBuf>,
    /// Model to fit.
    #[arg(long, value_enum, default_value_t = ModelKind::Fvdm)]
    pub model: ModelKind,
    /// Use only pairs with at least this many frames (600 = 60 s, as the paper).
    #[arg(long, default_value_t = 600)]
    pub min_frames: usize,
    /// Seed of the run (each pair's random stream derives from it and the
    /// pair's position in the input).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Inventory file to write.
    #[arg(long, default_value = "out/inventory.json")]
    pub out: PathBuf,
    /// Folder for plots (GA progress and headways of one pair, F_mix distribution).
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// Pair plotted with --plots (default: the first).
    #[arg(long)]
    pub pair: Option<String>,
    /// Calibrate on the first part of each pair and report the error on the rest.
    #[arg(long)]
    pub validate: bool,
    /// Keep every fit locally stable: reject parameter sets whose delay is at
    /// or beyond the delay margin of their linearised law at the pair's mean
    /// headway (such a driver oscillates ever more behind a steady leader).
    #[arg(long)]
    pub require_stable: bool,
    /// Fraction of each pair calibrated on with --validate.
    #[arg(long, default_value_t = 0.7)]
    pub validate_fraction: f64,
    /// Fix the reaction delay (s) instead of calibrating it (0: no delay).
    #[arg(long)]
    pub tau: Option<f64>,
    /// Upper bound of a calibrated reaction delay (s).
    #[arg(long, default_value_t = 2.0)]
    pub tau_max: f64,
    /// Bounds file (TOML or .json): tables [fvdm], [ovm], [idm] of `name = [lo, hi]`.
    #[arg(long)]
    pub bounds: Option<PathBuf>,
    /// One bound, NAME=LO,HI (repeatable; applied after --bounds).
    #[arg(long = "bound", value_name = "NAME=LO,HI")]
    pub bound: Vec<String>,
    /// Optimiser (default: differential evolution, which fits lower than
    /// the paper's GA on the I-80 pairs; docs/calibrate.md).
    #[arg(long, value_enum)]
    pub optimizer: Option<Optimizer>,
    /// The paper's calibration: its genetic algorithm and GA settings (the
    /// default bounds are the paper's).
    #[arg(long, conflicts_with_all = ["optimizer", "population", "generations", "stall", "bounds", "bound", "objective"])]
    pub paper: bool,
    /// What a fit minimises: the paper's F_mix, or F_mix plus the weighted
    /// band log-gain mismatch of the replayed follower (docs/calibrate.md).
    #[arg(long, value_enum, default_value_t = ObjectiveKind::Mix)]
    pub objective: ObjectiveKind,
    /// Independent seeded fits per pair; the best is the driver, and every
    /// fit within --ensemble-tolerance of it joins the driver's ensemble.
    #[arg(long, default_value_t = 1)]
    pub restarts: usize,
    /// Relative objective tolerance of an ensemble member over the best fit.
    #[arg(long, default_value_t = 0.05)]
    pub ensemble_tolerance: f64,
    /// Weight of the gain term of --objective mix+gain.
    #[arg(long, default_value_t = 0.25)]
    pub gain_weight: f64,
    /// Update rule of the simulated follower.
    #[arg(long, value_enum, default_value_t = Rule::Ballistic)]
    pub update: Rule,
    /// Population size.
    #[arg(long, default_value_t = 50)]
    pub population: usize,
    /// Maximum generations.
    #[arg(long, default_value_t = 1000)]
    pub generations: usize,
    /// Stop after this many generations without a better best.
    #[arg(long, default_value_t = 100)]
    pub stall: usize,
    /// Calibrate only the first N pairs.
    #[arg(long)]
    pub limit: Option<usize>,
    /// Worker threads (default: all cores). Does not change the result.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Input format (default: detected).
    #[arg(long, value_enum, default_value_t = Format::Auto)]
    pub format: Format,
    /// Do not smooth raw NGSIM input.
    #[arg(long)]
    pub no_smooth: bool,
    /// Skip malformed input rows instead of failing.
    #[arg(long)]
    pub skip_bad: bool,
    /// Print the inventory as JSON on stdout (the report goes to stderr).
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Rule {
    Ballistic,
    Euler,
}

fn parse_bound(s: &str) -> anyhow::Result<(String, Bound)> {
    let err = || anyhow::anyhow!("--bound {s}: expected NAME=LO,HI, e.g. --bound alpha=1,10");
    let (name, range) = s.split_once('=').ok_or_else(err)?;
    let (lo, hi) = range.split_once(',').ok_or_else(err)?;
    let lo: f64 = lo.trim().parse().map_err(|_| err())?;
    let hi: f64 = hi.trim().parse().map_err(|_| err())?;
    Ok((name.trim().to_string(), Bound { lo, hi, log: false }))
}

/// The run's settings from the command line (bounds file and flags checked).
pub fn settings(args: &CalibrateArgs) -> anyhow::Result<Settings> {
    if let Some(t) = args.tau {
        if !(t.is_finite() && t >= 0.0) {
            bail!("--tau: must be a delay >= 0 s, found {t}");
        }
    }
    let mut space = ParamSpace::new(args.model, args.tau);
    if args.tau.is_none() {
        space.set_bound(
            "tau",
            Bound {
                lo: 0.0,
                hi: args.tau_max,
                log: false,
            },
            "--tau-max",
        )?;
    }
    if let Some(p) = &args.bounds {
        space.apply_file(p)?;
    }
    for b in &args.bound {
        let (name, mut bound) = parse_bound(b)?;
        if let Some((_, old)) = space.bounds.iter().find(|(n, _)| *n == name) {
            bound.log = old.log;
        }
        space.set_bound(&name, bound, "--bound")?;
    }
    if args.population < 4 {
        bail!("--population: need at least 4, found {}", args.population);
    }
    if args.validate && !(args.validate_fraction > 0.0 && args.validate_fraction < 1.0) {
        bail!(
            "--validate-fraction: must be in (0, 1), found {}",
            args.validate_fraction
        );
    }
    let mut s = Settings::new(space, args.seed);
    s.ga.population = args.population;
    s.ga.max_generations = args.generations;
    s.ga.stall_generations = args.stall;
    s.optimizer = match (args.paper, args.optimizer) {
        (true, _) => Optimizer::Ga,
        (false, o) => o.unwrap_or(Optimizer::De),
    };
    s.rule = match args.update {
        Rule::Ballistic => UpdateRule::Ballistic,
        Rule::Euler => UpdateRule::Euler,
    };
    s.validate = args.validate.then_some(args.validate_fraction);
    s.require_stable = args.require_stable;
    if !(args.gain_weight.is_finite() && args.gain_weight >= 0.0) {
        bail!(
            "--gain-weight: must be a weight >= 0, found {}",
            args.gain_weight
        );
    }
    if args.restarts == 0 {
        bail!("--restarts: at least one fit per pair is needed");
    }
    if !(args.ensemble_tolerance.is_finite() && args.ensemble_tolerance >= 0.0) {
        bail!(
            "--ensemble-tolerance: must be >= 0, found {}",
            args.ensemble_tolerance
        );
    }
    s.restarts = args.restarts;
    s.ensemble_tolerance = args.ensemble_tolerance;
    s.objective = args.objective;
    s.gain_weight = args.gain_weight;
    Ok(s)
}

pub fn execute(args: &CalibrateArgs) -> anyhow::Result<()> {
    let json = super::json::JsonOut::start(args.json)?;
    let settings = settings(args)?;
    let opts = PairOptions {
        format: args.format,
        min_frames: args.min_frames,
        smoothing: if args.no_smooth {
            None
        } else {
            Some(Sema::default())
        },
        skip_bad: args.skip_bad,
    };
    let (pairs, reports) = load_inputs(args, &opts)?;
    let inputs = args
        .input
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let plotted = match &args.pair {
        Some(id) => Some(
            pairs
                .iter()
                .position(|p| &p.pair_id == id)
                .with_context(|| format!("--pair {id}: no such pair in {inputs}"))?,
        ),
        None => None,
    };
    let start = Instant::now();
    let outcomes = calibrate_pairs(&pairs, &settings, args.threads)?;
    let elapsed = start.elapsed().as_secs_f64();
    let smoothed = reports.iter().any(|r| r.smoothed);
    let extra = serde_json::json!({
        "input": args.input.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "input_format": reports.iter().map(|r| r.format.name()).collect::<Vec<_>>(),
        "min_frames": args.min_frames,
        "limit": args.limit,
        "smoothing": if smoothed { serde_json::to_value(opts.smoothing).unwrap_or_default() } else { serde_json::Value::Null },
        "pairs_in_input": reports.iter().map(|r| r.pairs_found).collect::<Vec<_>>(),
        "headway": "front to front, s = x_leader_data - x_follower_sim",
    });
    let inv = calibrate::inventory(
        outcomes.iter().map(|o| o.entry.clone()).collect(),
        &settings,
        extra,
    );
    crate::report::write_json(&args.out, &inv)?;
    let verdicts = calibrate_plots::verdicts(&outcomes, &pairs, &settings);
    if let Some(dir) = &args.plots {
        let k =
            plotted.unwrap_or_else(|| calibrate_plots::plotted_by_default(&outcomes, &verdicts));
        calibrate_plots::plots(dir, &pairs[k], &outcomes[k], &outcomes, &settings)?;
    }
    println!("{}", summary(&outcomes, &settings, elapsed, &args.out));
    println!("{}", step_check(&verdicts));
    if settings.restarts > 1 {
        println!("{}", ensemble_summary(&inv.entries, &settings));
    }
    let ds: Vec<_> = inv
        .entries
        .iter()
        .filter_map(|e| e.dynamics.as_ref())
        .collect();
    if !ds.is_empty() {
        println!(
            "dynamics, data against the fitted drivers replayed behind their leaders (95 % intervals over drivers):\n{}",
            calibrate::dynamics::compare(&ds, &settings.spectra)
        );
    }
    json.print(&inv)
}

/// The pairs of every input in order (the first `--limit`); each input needs one.
fn load_inputs(
    args: &CalibrateArgs,
    opts: &PairOptions,
) -> anyhow::Result<(Vec<crate::data::PairTrace>, Vec<crate::data::LoadReport>)> {
    let mut pairs = Vec::new();
    let mut reports = Vec::new();
    for path in &args.input {
        let (p, report) = load_pairs(path, opts)?;
        if p.is_empty() {
            bail!(
                "{}: no leader-follower pair with at least {} frames ({report})",
                path.display(),
                args.min_frames
            );
        }
        pairs.extend(p);
        reports.push(report);
    }
    if let Some(n) = args.limit {
        pairs.truncate(n.max(1));
    }
    Ok((pairs, reports))
}

/// Every pair's fit, with a progress bar; the thread count does not change it.
fn calibrate_pairs(
    pairs: &[crate::data::PairTrace],
    settings: &Settings,
    threads: Option<usize>,
) -> anyhow::Result<Vec<PairOutcome>> {
    let results = super::on_threads(threads, || {
        let progress = Mutex::new(Progress::new(pairs.len() as u64, "calibrating"));
        let indexed: Vec<(usize, &crate::data::PairTrace)> = pairs.iter().enumerate().collect();
        let out = calibrate::calibrate_all(&indexed, settings, &|| {
            if let Ok(mut p) = progress.lock() {
                p.inc(1);
            }
        });
        if let Ok(p) = progress.into_inner() {
            p.finish();
        }
        out
    })?;
    results.into_iter().collect()
}

/// How much the restarts agree: ensemble sizes, and drivers whose members
/// disagree on long-wave stability.
pub fn ensemble_summary(entries: &[crate::inventory::InventoryEntry], s: &Settings) -> String {
    let sizes: Vec<f64> = entries.iter().map(|e| e.ensemble.len() as f64).collect();
    let split = entries
        .iter()
        .filter(|e| {
            let u = crate::calibrate::ensemble::unstable_share(&e.ensemble);
            u > 0.0 && u < 1.0
        })
        .count();
    let flips = entries
        .iter()
        .filter(|e| {
            e.ensemble.iter().any(|m| {
                m.long_wave_unstable != e.dynamics.as_ref().is_some_and(|d| d.long_wave_unstable)
            })
        })
        .count();
    format!(
        "ensembles ({} restarts, members within {} % of the best): median size {}, min {}; members disagree on long-wave stability for {split} of {} drivers ({flips} have a member that differs from the best fit)",
        s.restarts,
        100.0 * s.ensemble_tolerance,
        calibrate::quantile(&sizes, 0.5),
        sizes.iter().cloned().fold(f64::INFINITY, f64::min),
        entries.len()
    )
}

/// How many fits are stable as the differential equation (delay within the
/// margin) but not as the calibration steps them (docs/calibrate.md,
/// "Stable at the step").
fn step_check(v: &[calibrate_plots::Verdict]) -> String {
    let within = v.iter().filter(|v| v.within).count();
    let unstable = v.iter().filter(|v| v.within && v.radius >= 1.0).count();
    format!(
        "local stability at the pairs' mean headways: {} of {} fits beyond their delay margin; of the {within} within it, {unstable} unstable at the simulation step (growth factor per step >= 1)",
        v.len() - within,
        v.len()
    )
}

/// The run's one-line summary.
pub fn summary(out: &[PairOutcome], s: &Settings, secs: f64, path: &Path) -> String {
    let f: Vec<f64> = out.iter().map(|o| o.entry.f_mix).collect();
    let tau = match s.space.tau {
        Tau::Free { lo, hi } => format!("tau in [{lo}, {hi}] s"),
        Tau::Fixed { value } => format!("tau = {value} s"),
    };
    let mut line = format!(
        "calibrated {} pairs ({}, {tau}, {}, seed {}) in {secs:.1} s: F_mix median {:.4}, 90th percentile {:.4}",
        out.len(),
        s.space.model.name(),
        s.optimizer.name(),
        s.seed,
        calibrate::quantile(&f, 0.5),
        calibrate::quantile(&f, 0.9)
    );
    if s.validate.is_some() {
        let v: Vec<f64> = out
            .iter()
            .filter_map(|o| o.entry.f_mix_validation)
            .collect();
        line += &format!(
            "; validation median {:.4}, 90th percentile {:.4}",
            calibrate::quantile(&v, 0.5),
            calibrate::quantile(&v, 0.9)
        );
    }
    let collided = out.iter().filter(|o| o.entry.f_mix >= 1e3).count();
    if collided > 0 {
        line += &format!("; {collided} pairs without a collision-free fit");
    }
    line + &format!(" -> {}", path.display())
}
