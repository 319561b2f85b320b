//! `cavsim verify`: a CAV design checked in the nonlinear simulator
//! (docs/verify.md).

use super::progress::Progress;
use crate::data::load::{load_pairs, PairOptions};
use crate::report::plot::{lines, Series};
use crate::report::{write_atomic, write_json};
use crate::scenario::Scenario;
use crate::spectra::pool::Interval;
use crate::spectra::Band;
use crate::verify::{self, critical, platoon};
use anyhow::{bail, Context};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

#[derive(clap::Args, Debug)]
pub struct VerifyArgs {
    #[command(subcommand)]
    pub what: What,
}

#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// Recorded leaders drive a straight platoon of the scenario's drivers,
    /// with its CAV right behind the head and without it.
    Platoon(PlatoonArgs),
    /// The critical penetration of a finished ring sweep against the one
    /// predicted from a design's n*.
    Ring(RingArgs),
}

#[derive(clap::Args, Debug)]
pub struct PlatoonArgs {
    /// Straight-road scenario with one CAV (uniform placement) and its
    /// humans (inventory, safety rule, noise); its [leader] is replaced by
    /// each recorded leader.
    pub scenario: PathBuf,
    /// Pair files or raw NGSIM files whose leaders drive the platoon.
    #[arg(long, required = true, num_args = 1..)]
    pub pairs: Vec<PathBuf>,
    /// Shortest record used (frames).
    #[arg(long, default_value_t = 600)]
    pub min_frames: usize,
    /// Human draws per recorded leader.
    #[arg(long, default_value_t = 2)]
    pub draws: usize,
    /// Band of the speed std: LO-HI (rad/s).
    #[arg(long, default_value = "0.05-1")]
    pub band: String,
    /// Welch segment of the band std (s).
    #[arg(long, default_value_t = 60.0)]
    pub segment: f64,
    /// Seconds per human the head holds its last speed after the record.
    #[arg(long, default_value_t = 3.0)]
    pub lag_per_vehicle: f64,
    /// Bootstrap resamples of the intervals.
    #[arg(long, default_value_t = 2000)]
    pub bootstrap: usize,
    /// Output folder; default: out/verify/<scenario name>/.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
pub struct RingArgs {
    /// A sweep folder of `cavsim sweep` (sweep.csv) on a ring with the design's gains.
    pub sweep: PathBuf,
    /// The design.json whose n* predicts the critical share.
    #[arg(long)]
    pub design: PathBuf,
    /// Speed std (m/s) below which the ring counts as stabilised.
    #[arg(long, default_value_t = 0.5)]
    pub threshold: f64,
    /// Bootstrap resamples of the intervals.
    #[arg(long, default_value_t = 2000)]
    pub bootstrap: usize,
    /// Seed of the bootstrap resampling.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the comparison as JSON here as well.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

pub fn execute(a: &VerifyArgs) -> anyhow::Result<()> {
    match &a.what {
        What::Platoon(p) => execute_platoon(p),
        What::Ring(r) => execute_ring(r),
    }
}

/// One band in `cavsim spectra`'s syntax (`LO-HI`, rad/s).
fn parse_band(s: &str) -> anyhow::Result<Band> {
    match super::spectra::parse_bands(s).as_deref() {
        Ok(&[b]) if b.lo.is_finite() && b.hi.is_finite() && 0.0 < b.lo && b.lo < b.hi => Ok(b),
        _ => bail!("--band {s}: expected one band LO-HI with 0 < LO < HI (rad/s)"),
    }
}

fn settings(p: &PlatoonArgs, seed: u64) -> anyhow::Result<platoon::Settings> {
    if p.draws == 0 {
        bail!("--draws: must be at least 1");
    }
    if !(p.lag_per_vehicle.is_finite() && p.lag_per_vehicle >= 0.0) {
        bail!(
            "--lag-per-vehicle: must be a duration >= 0 s, found {}",
            p.lag_per_vehicle
        );
    }
    if p.bootstrap == 0 {
        bail!("--bootstrap: must be at least 1");
    }
    Ok(platoon::Settings {
        draws: p.draws,
        band: parse_band(&p.band)?,
        lag_per_vehicle: p.lag_per_vehicle,
        segment: p.segment,
        bootstrap: p.bootstrap,
        seed,
    })
}

fn execute_platoon(p: &PlatoonArgs) -> anyhow::Result<()> {
    let sc = Scenario::load(&p.scenario)?;
    let s = settings(p, sc.file().seed)?;
    let opts = PairOptions {
        min_frames: p.min_frames,
        ..PairOptions::default()
    };
    let mut pairs = Vec::new();
    for f in &p.pairs {
        pairs.extend(load_pairs(f, &opts)?.0);
    }
    if pairs.is_empty() {
        bail!("--pairs: no pair of at least {} frames", p.min_frames);
    }
    let out = p
        .out
        .clone()
        .unwrap_or_else(|| super::default_out("verify").join(&sc.name));
    let start = std::time::Instant::now();
    let bar = Mutex::new(Progress::new(1000, "verify platoon"));
    let tick = |f: f64| bar.lock().unwrap().set((f * 1000.0) as u64);
    let (reps, short) = verify::replay_all(&sc, &pairs, &s, &tick)?;
    bar.into_inner().unwrap().finish();
    if reps.is_empty() {
        bail!("no replay was long enough for one {} s segment", s.segment);
    }
    let pooled = platoon::pool(&reps, &s);
    write_platoon(&out, &sc, p, &s, &reps, &pooled, short)?;
    print!("{}", platoon_table(&pooled));
    eprintln!(
        "{} replays ({} leaders x {} draws{}) in {:.1} s; wrote {}",
        reps.len(),
        pooled.leaders,
        s.draws,
        if short > 0 {
            format!(", {short} too short")
        } else {
            String::new()
        },
        start.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

fn fmt_iv(i: &Interval) -> String {
    format!("{:.3} [{:.3}, {:.3}]", i.estimate, i.lo, i.hi)
}

fn platoon_table(p: &platoon::Pooled) -> String {
    let mut t = format!(
        "band speed std over the head's (geometric mean [95 % bootstrap], {} replays, {} leaders)\nCAV: {}\n",
        p.replays,
        p.leaders,
        fmt_iv(&p.cav)
    );
    t.push_str("human  with CAV                without CAV             with / without\n");
    for q in &p.positions {
        let _ = writeln!(
            t,
            "{:>5}  {:<22}  {:<22}  {}",
            q.human,
            fmt_iv(&q.with_cav),
            fmt_iv(&q.without_cav),
            fmt_iv(&q.effect)
        );
    }
    let _ = writeln!(
        t,
        "collisions: {} with the CAV, {} without",
        p.collisions_with, p.collisions_without
    );
    t
}

fn write_platoon(
    out: &Path,
    sc: &Scenario,
    p: &PlatoonArgs,
    s: &platoon::Settings,
    reps: &[platoon::Replay],
    pooled: &platoon::Pooled,
    short: usize,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let report = serde_json::json!({
        "format": "cavsim-verify-platoon/1",
        "scenario": sc.path.display().to_string(),
        "pairs": p.pairs.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
        "min_frames": p.min_frames,
        "settings": s,
        "too_short": short,
        "pooled": pooled,
    });
    write_json(&out.join("verify_platoon.json"), &report)?;
    let mut csv = String::from("pair_id,seed,head_std,cav_ratio,human,with_cav,without_cav,collisions_with,collisions_without\n");
    for r in reps {
        for (k, (w, wo)) in r.with_cav.iter().zip(&r.without_cav).enumerate() {
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{w},{wo},{},{}",
                r.pair_id,
                r.seed,
                r.head_std,
                r.cav_ratio,
                k + 1,
                r.collisions_with,
                r.collisions_without
            );
        }
    }
    write_atomic(&out.join("replays.csv"), csv.as_bytes())?;
    let series = |name: &str, f: fn(&platoon::Position) -> &Interval| {
        let mut s = Series::new(
            name,
            pooled
                .positions
                .iter()
                .map(|q| (q.human as f64, f(q).estimate))
                .collect(),
        );
        s.band = pooled
            .positions
            .iter()
            .map(|q| (q.human as f64, f(q).lo, f(q).hi))
            .collect();
        s
    };
    lines(
        &out.join("along_platoon.svg"),
        &format!("Recorded leaders, band {}-{} rad/s", s.band.lo, s.band.hi),
        "position behind the head (vehicles; the CAV included when there is one)",
        "band speed std over the head's (-)",
        &[
            series("with the CAV", |q| &q.with_cav),
            series("without", |q| &q.without_cav),
        ],
    )
}

fn execute_ring(r: &RingArgs) -> anyhow::Result<()> {
    if !(r.threshold.is_finite() && r.threshold > 0.0) {
        bail!(
            "--threshold: must be a speed std > 0 m/s, found {}",
            r.threshold
        );
    }
    let csv = r.sweep.join("sweep.csv");
    crate::data::provenance::record_file(&csv);
    let rows = crate::sweep::read_rows(&csv, false)?;
    if rows.is_empty() {
        bail!("{}: no sweep.csv rows", r.sweep.display());
    }
    let sim = critical::simulated(&rows, r.threshold, r.bootstrap.max(1), r.seed);
    let pred = critical::predicted(&r.design)?;
    let opt = |x: Option<f64>| x.map_or("none".to_string(), |v| format!("{v:.3}"));
    println!(
        "critical penetration (speed std < {} m/s):\n  simulated {} [{}, {}] over {} seeds (no rate below in {:.0} % of the resamples)\n  predicted 1/(1+n*) = {:.3} (n* = {:.1}; draws' n*_stable: {}, n*_s/e: {})",
        r.threshold,
        opt(sim.estimate),
        opt(sim.lo),
        opt(sim.hi),
        sim.seeds,
        100.0 * sim.never_below,
        pred.rate,
        pred.score,
        range_text(pred.rate_range_stable),
        range_text(pred.rate_range_se),
    );
    if let (Some(h), Some(c)) = (sim.flow_human_only, sim.flow_at_critical) {
        println!("  flow: {h:.0} veh/h human-only, {c:.0} veh/h at the critical share");
    }
    if let Some(j) = &r.json {
        let v = serde_json::json!({
            "format": "cavsim-verify-ring/1",
            "sweep": r.sweep.display().to_string(),
            "simulated": sim,
            "predicted": pred,
        });
        write_json(j, &v)?;
    }
    Ok(())
}

fn range_text(r: Option<[f64; 2]>) -> String {
    r.map_or("-".to_string(), |[a, b]| format!("{a:.3}-{b:.3}"))
}
