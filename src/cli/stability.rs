//! `cavsim stability`: critical frequencies of the inventory's humans, the
//! CAV condition (Eq. 33) and `n*_stable`, `n*_s/e` of one drawn sequence.

use crate::inventory::Inventory;
use crate::stability::humans::{draw_many, humans_or_skipped};
use crate::stability::platoon::{Band, FreqGrid, PlatoonTable, PoolTable};
use crate::stability::{delay_margin, w0_exact, w0_no_delay, CavGains, GainSource, Hearing, Human};
use anyhow::Context;
use std::path::PathBuf;

/// Where the humans' gains come from, shared by `stability` and `design`.
#[derive(clap::Args, Debug, Clone)]
pub struct GainArgs {
    /// Inventory file (`inventory.json`, from `cavsim calibrate`).
    #[arg(long)]
    pub inventory: PathBuf,
    /// Recompute every human's gains at this common equilibrium headway (m)
    /// instead of using the inventory's gains (taken at each mean headway).
    #[arg(long, conflicts_with = "speed")]
    pub headway: Option<f64>,
    /// Recompute every human's gains at its own equilibrium headway for this
    /// common speed (m/s): a uniform flow at `v*`.
    #[arg(long)]
    pub speed: Option<f64>,
    /// Draw every human from its driver's calibration ensemble (an inventory
    /// from `calibrate --restarts K`): a driver, then one of its members.
    #[arg(long)]
    pub ensemble: bool,
}

impl GainArgs {
    pub fn source(&self) -> anyhow::Result<GainSource> {
        Ok(match (self.headway, self.speed) {
            (Some(h), _) => {
                if !(h > 0.0 && h.is_finite()) {
                    anyhow::bail!("--headway: must be a positive number of metres, found {h}");
                }
                GainSource::Headway { headway: h }
            }
            (None, Some(v)) => {
                if !(v >= 0.0 && v.is_finite()) {
                    anyhow::bail!("--speed: must be >= 0 m/s, found {v}");
                }
                GainSource::Speed { speed: v }
            }
            (None, None) => GainSource::Inventory,
        })
    }

    /// The inventory's humans with their gains, without the locally
    /// unstable ones (returned apart by pair id): beyond its delay margin a
    /// driver oscillates with growing amplitude even behind a steady leader,
    /// and its frequency response describes no steady state.
    pub fn pool(&self) -> anyhow::Result<(Vec<Human>, Vec<String>)> {
        let inv = Inventory::read(&self.inventory)?;
        let (all, skipped) = humans_or_skipped(&inv, self.source()?, self.ensemble)
            .with_context(|| format!("{}", self.inventory.display()))?;
        if let (false, GainSource::Speed { speed }) = (skipped.is_empty(), self.source()?) {
            eprintln!(
                "{}: {} of {} drivers have no equilibrium at {speed} m/s (their equilibrium speed never reaches it) and are left out, first {}",
                self.inventory.display(),
                skipped.len(),
                inv.entries.len(),
                skipped[0].pair_id
            );
        }
        if all.is_empty() {
            anyhow::bail!(
                "{}: no driver has an equilibrium at these gains' operating point; nothing to analyse",
                self.inventory.display()
            );
        }
        let (pool, out): (Vec<Human>, Vec<Human>) =
            all.into_iter().partition(|h| h.tau < delay_margin(h.gains));
        let excluded: Vec<String> = out.into_iter().map(|h| h.pair_id).collect();
        if !excluded.is_empty() {
            eprintln!(
                "{}: {} of {} drivers are locally unstable (tau beyond the delay margin) and are left out",
                self.inventory.display(),
                excluded.len(),
                excluded.len() + pool.len()
            );
        }
        if pool.is_empty() {
            anyhow::bail!(
                "{}: every driver is locally unstable at these gains; nothing to analyse",
                self.inventory.display()
            );
        }
        Ok((pool, excluded))
    }
}

#[derive(clap::Args, Debug)]
pub struct StabilityArgs {
    #[command(flatten)]
    pub humans_from: GainArgs,
    /// CAV gains `k1,k2,k3`.
    #[arg(long, value_delimiter = ',', conflicts_with = "design")]
    pub gains: Option<Vec<f64>>,
    /// Take the CAV gains from a `design.json` of `cavsim design`.
    #[arg(long)]
    pub design: Option<PathBuf>,
    /// CAV time headway `lambda2` (s) of its target `h*(v) = lambda2 v + lambda3`.
    #[arg(long, default_value_t = 0.0)]
    pub lambda2: f64,
    /// `eta = Delta / beta_d` of the headway bounds (Eq. 39-40).
    #[arg(long, default_value_t = 2.0)]
    pub eta: f64,
    /// Humans behind the CAV.
    #[arg(long, default_value_t = 100)]
    pub humans: usize,
    /// Seed of the drawn sequence.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Frequencies in the band.
    #[arg(long, default_value_t = 400)]
    pub freqs: usize,
    /// Frequency band of the counts: union = (0, max_i w0_i], every frequency at
    /// which some human amplifies; eq30 = (0, min_i w0_i], only where all do (Eq. 30).
    #[arg(long, value_enum, default_value_t = Band::Union)]
    pub band: Band,
    /// `paper`: the CAV's v* constant; `heard`: heard as --v-star says
    /// (as in `cavsim design`).
    #[arg(long, value_enum, default_value_t = super::Objective::Paper)]
    pub objective: super::Objective,
    /// For `--objective heard`: the keys of a scenario's cav.v_star.
    #[arg(long, value_name = "KEYS")]
    pub v_star: Option<String>,
    /// Print the drivers, band and CAV measures as JSON on stdout (the
    /// report goes to stderr).
    #[arg(long)]
    pub json: bool,
}

/// `--eta`: a positive, finite number.
pub fn check_eta(eta: f64) -> anyhow::Result<()> {
    if !(eta > 0.0 && eta.is_finite()) {
        anyhow::bail!("--eta: must be a positive number, found {eta}");
    }
    Ok(())
}

pub fn execute(args: &StabilityArgs) -> anyhow::Result<()> {
    let json = super::json::JsonOut::start(args.json)?;
    check_eta(args.eta)?;
    if args.humans == 0 || args.humans > 100_000 {
        anyhow::bail!("--humans: must be in [1, 100000], found {}", args.humans);
    }
    if args.freqs == 0 {
        anyhow::bail!("--freqs: must be at least 1");
    }
    let (pool, excluded) = args.humans_from.pool()?;
    let gains = cav_gains(args)?;
    let seq = draw_many(&pool, args.humans, 1, args.seed).remove(0);
    println!(
        "inventory {}: {} drivers; gains: {}",
        args.humans_from.inventory.display(),
        pool.len(),
        match args.humans_from.source()? {
            GainSource::Inventory => "from the inventory (each at its mean headway)".to_string(),
            GainSource::Headway { headway } => format!("recomputed at headway {headway} m"),
            GainSource::Speed { speed } => format!("recomputed at equilibrium for {speed} m/s"),
        }
    );
    if !excluded.is_empty() {
        println!("left out as locally unstable: {}", excluded.join(" "));
    }
    let (used, drivers) = print_drivers(&pool, &seq);
    let seq_humans: Vec<Human> = used.iter().map(|&e| pool[e].clone()).collect();
    let eq30 = FreqGrid::band_top(&seq_humans, Band::Eq30);
    let union = FreqGrid::band_top(&seq_humans, Band::Union);
    println!(
        "w0_H (Eq. 30, min over the sequence) = {eq30:.4} rad/s; union band top = {union:.4} rad/s"
    );
    let cav = match gains {
        Some(g) => print_cav_measures(args, &pool, &seq, g)?,
        None => {
            println!("(no --gains or --design: CAV measures skipped)");
            serde_json::Value::Null
        }
    };
    json.print(&serde_json::json!({
        "inventory": args.humans_from.inventory.display().to_string(),
        "humans": args.humans,
        "seed": args.seed,
        "excluded": excluded,
        "drivers": drivers,
        "w0_eq30": eq30,
        "band_top_union": union,
        "cav": cav,
    }))
}

/// The CAV's gains from --gains or --design, if either is given.
fn cav_gains(args: &StabilityArgs) -> anyhow::Result<Option<[f64; 3]>> {
    let gains = match (&args.gains, &args.design) {
        (Some(g), _) if g.len() != 3 => {
            anyhow::bail!("--gains: expected three values k1,k2,k3, found {}", g.len())
        }
        (Some(g), _) => Some([g[0], g[1], g[2]]),
        (None, Some(p)) => {
            let g = crate::scenario::read_design(p).map_err(|m| anyhow::anyhow!(m))?;
            Some([g.k1, g.k2, g.k3])
        }
        (None, None) => None,
    };
    if let Some(g) = gains {
        if g.iter().any(|x| !x.is_finite()) {
            anyhow::bail!("--gains: every gain must be a finite number, found {g:?}");
        }
    }
    Ok(gains)
}

/// One line per driver of the drawn sequence `seq` (indices into `pool`):
/// its gains, critical frequencies, delay margin and count in the
/// sequence. Returns the drivers used, in pool order, and their rows.
fn print_drivers(pool: &[Human], seq: &[usize]) -> (Vec<usize>, Vec<serde_json::Value>) {
    println!(
        "{:>12} {:>6} {:>8} {:>8} {:>8} {:>8} {:>10} {:>10} {:>9} {:>7}",
        "driver", "tau", "headway", "k1", "k2", "k3", "w0 Eq.29", "w0 exact", "tau max", "in seq"
    );
    let mut used: Vec<usize> = seq.to_vec();
    used.sort_unstable();
    used.dedup();
    let mut rows = Vec::new();
    for &e in &used {
        let h = &pool[e];
        let margin = delay_margin(h.gains);
        let count = seq.iter().filter(|&&s| s == e).count();
        rows.push(serde_json::json!({
            "driver": h.pair_id, "tau": h.tau, "headway": h.headway,
            "k1": h.gains.k1, "k2": h.gains.k2, "k3": h.gains.k3,
            "w0_eq29": w0_no_delay(h.gains), "w0_exact": w0_exact(h.gains, h.tau),
            "delay_margin": margin, "in_sequence": count, "locally_unstable": h.tau >= margin,
        }));
        println!(
            "{:>12} {:>6.3} {:>8.2} {:>8.4} {:>8.4} {:>8.4} {:>10.4} {:>10.4} {:>9.3} {:>7}{}",
            h.pair_id,
            h.tau,
            h.headway,
            h.gains.k1,
            h.gains.k2,
            h.gains.k3,
            w0_no_delay(h.gains),
            w0_exact(h.gains, h.tau),
            margin,
            count,
            if h.tau >= margin {
                "  LOCALLY UNSTABLE: tau beyond the delay margin"
            } else {
                ""
            }
        );
    }
    (used, rows)
}

/// The CAV condition (Eq. 33) of gains `g`, then `n*_stable` and `n*_s/e`
/// of the sequence `seq` behind that CAV.
fn print_cav_measures(
    args: &StabilityArgs,
    pool: &[Human],
    seq: &[usize],
    g: [f64; 3],
) -> anyhow::Result<serde_json::Value> {
    let cav = CavGains::new(g[0], g[1], g[2], args.lambda2);
    let e33 = cav.condition();
    if e33 >= 0.0 {
        println!(
            "CAV gains {g:?}, lambda2 {}: Eq. 33 = {e33:.4} >= 0, |T_A| <= 1 at every w",
            args.lambda2
        );
    } else {
        println!(
            "CAV gains {g:?}, lambda2 {}: Eq. 33 = {e33:.4} < 0: VIOLATED, |T_A| > 1 for w < {:.4} rad/s",
            args.lambda2,
            (-e33).sqrt()
        );
    }
    let grid = FreqGrid::for_pool(pool, args.band, args.freqs);
    let table = PlatoonTable::new(&PoolTable::new(pool, grid), seq);
    let hearing = super::hearing(args.objective, args.v_star.as_deref())?;
    let m = table.measures_heard(&cav, args.eta, &hearing);
    if hearing != Hearing::Constant {
        println!(
            "v* heard from the leader ({hearing:?}): T_A = (k1 + k3 s + k2 s F) / (s^2 + K s + k1)"
        );
    }
    let sat = |n: usize| {
        if n == args.humans {
            " (every drawn human: at least this)"
        } else {
            ""
        }
    };
    println!(
        "sequence of {} humans (seed {}): n*_stable = {}{} (worst w {:.4} rad/s), n*_s/e = {}{} (eta {}, worst w {:.4} rad/s)",
        args.humans,
        args.seed,
        m.n_stable,
        sat(m.n_stable),
        m.w_stable,
        m.n_se,
        sat(m.n_se),
        args.eta,
        m.w_se
    );
    Ok(serde_json::json!({
        "gains": g, "lambda2": args.lambda2, "eq33": e33, "eta": args.eta,
        "n_stable": m.n_stable, "w_stable": m.w_stable, "n_se": m.n_se, "w_se": m.w_se,
    }))
}
