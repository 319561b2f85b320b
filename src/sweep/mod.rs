//! Penetration-rate sweeps: one scenario over a grid of CAV shares and
//! seeds, rows appended as runs finish, resumable, shardable, mergeable.
//!
//! Files of a sweep folder: `sweep.json` (the manifest: scenario, its text's
//! hash, the grid), `sweep.csv` (one row per run), `sweep_summary.csv` (per
//! rate: mean, standard deviation and 95 % interval of every metric) and
//! `sweep.svg`.

use crate::model::VStarSource;
use crate::report::plot::{self, Series};
use crate::scenario::{Placement, Scenario};
use crate::sim::metrics::Summary;
use crate::sim::run::{run, RunSettings};
use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

pub mod lock;
mod rows;
pub use rows::{header, read_rows, row, Row, RowWriter};

/// The metrics of `summary.json` that become columns, in order.
pub const METRICS: [&str; 13] = [
    "vehicles",
    "cavs",
    "mean_speed",
    "speed_std",
    "min_speed",
    "max_speed",
    "min_headway",
    "min_ttc",
    "collisions",
    "stops",
    "amplification",
    "wave_speed_kmh",
    "flow_veh_h",
];

/// Times to collision above this are drawn at it in `sweep.svg` (s).
pub const TTC_CAP: f64 = 60.0;

/// What identifies a sweep: runs of different manifests are never mixed.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    pub format: String,
    pub scenario: String,
    /// FNV-1a hash of the scenario file's text.
    pub scenario_hash: String,
    pub rates: Vec<f64>,
    pub seeds: Vec<u64>,
    pub placement: Placement,
    /// SHA-256 of each file the scenario reads (inventory, design, leader
    /// trace), by its key: resume refuses a folder whose inputs changed.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub inputs: std::collections::BTreeMap<String, String>,
    /// The CAVs' `v*` when `--v-star` replaced the scenario's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_star: Option<VStarSource>,
}

/// One (rate, seed) of the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Job {
    pub index: usize,
    pub rate: f64,
    pub seed: u64,
}

/// Parse `0:1:0.1` (start:stop:step, stop included) or `0,0.05,0.1`.
pub fn parse_rates(s: &str) -> anyhow::Result<Vec<f64>> {
    let num = |x: &str| -> anyhow::Result<f64> {
        x.trim()
            .parse::<f64>()
            .with_context(|| format!("--penetration: `{x}` is not a number"))
    };
    let rates: Vec<f64> = if s.contains(':') {
        let p: Vec<&str> = s.split(':').collect();
        if p.len() != 3 {
            bail!("--penetration: expected start:stop:step, found `{s}`");
        }
        let (a, b, st) = (num(p[0])?, num(p[1])?, num(p[2])?);
        // rates are shares: the range must lie in [0, 1] before it is
        // expanded, and a step below 1e-6 would be a million runs per seed
        let unit = |x: f64| (0.0..=1.0).contains(&x);
        if !(unit(a) && unit(b) && b >= a && st >= 1e-6 && st.is_finite()) {
            bail!(
                "--penetration: need 0 <= start <= stop <= 1 and a step of at least 1e-6 in `{s}`"
            );
        }
        let n = ((b - a) / st + 1e-9).floor() as usize;
        // rounded to 1e-9 so that 0.1 * 3 is written as 0.3
        (0..=n)
            .map(|k| ((a + k as f64 * st) * 1e9).round() / 1e9)
            .collect()
    } else {
        s.split(',').map(num).collect::<anyhow::Result<_>>()?
    };
    if rates.is_empty() {
        bail!("--penetration: no rates in `{s}`");
    }
    for (i, r) in rates.iter().enumerate() {
        if !(0.0..=1.0).contains(r) {
            bail!("--penetration: rate {r} is outside [0, 1]");
        }
        if rates[..i].contains(r) {
            bail!(
                "--penetration: rate {r} is given twice in `{s}`; each would run every seed again"
            );
        }
    }
    Ok(rates)
}

/// Parse `I/N` (0 <= I < N).
pub fn parse_shard(s: &str) -> anyhow::Result<(usize, usize)> {
    let (i, n) = s
        .split_once('/')
        .with_context(|| format!("--shard: expected I/N, found `{s}`"))?;
    let (i, n): (usize, usize) = (
        i.trim()
            .parse()
            .with_context(|| format!("--shard: `{i}` is not a whole number"))?,
        n.trim()
            .parse()
            .with_context(|| format!("--shard: `{n}` is not a whole number"))?,
    );
    if n == 0 || i >= n {
        bail!("--shard: need 0 <= I < N, found {i}/{n}");
    }
    Ok((i, n))
}

pub fn fnv1a(text: &str) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

impl Manifest {
    /// The full grid in a fixed order: rates outer, seeds inner.
    pub fn jobs(&self) -> Vec<Job> {
        let mut v = Vec::with_capacity(self.rates.len() * self.seeds.len());
        for &rate in &self.rates {
            for &seed in &self.seeds {
                v.push(Job {
                    index: v.len(),
                    rate,
                    seed,
                });
            }
        }
        v
    }
}

/// The scenario for one grid point: CAV share and placement set by the sweep.
pub fn scenario_for(base: &Scenario, rate: f64, placement: Placement) -> anyhow::Result<Scenario> {
    Ok(base.with_penetration(rate, placement)?)
}

/// Run one grid point and return its summary (no files written).
pub fn run_job(base: &Scenario, placement: Placement, job: Job) -> anyhow::Result<Summary> {
    let sc = scenario_for(base, job.rate, placement)?;
    let mut b = sc.build(job.seed)?;
    let settings = RunSettings {
        duration: b.duration,
        warmup: b.warmup,
        interval: b.interval,
        record: false,
        seed: job.seed,
    };
    Ok(run(&mut b.sim, &settings, &mut |_| {}).0)
}

/// Two-sided 95 % Student-t quantile for `df` degrees of freedom, exact
/// (statrs's inverse CDF): a table with a ramp and 1.96 beyond 60 gave
/// intervals up to 2 % too narrow. `NaN` for `df = 0`.
pub fn t95(df: usize) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    match StudentsT::new(0.0, 1.0, df as f64) {
        Ok(t) => t.inverse_cdf(0.975),
        Err(_) => f64::NAN,
    }
}

/// Per rate and metric: `(n, mean, std, lo, hi)` over the seeds that have
/// a value (the t interval of the mean).
pub type Stats = BTreeMap<u64, Vec<(usize, f64, f64, f64, f64)>>;

pub fn summarise(rows: &[Row]) -> Stats {
    let mut by_rate: BTreeMap<u64, Vec<&Row>> = BTreeMap::new();
    for r in rows {
        by_rate.entry(r.rate.to_bits()).or_default().push(r);
    }
    by_rate
        .into_iter()
        .map(|(rate, rs)| {
            let stats = (0..METRICS.len())
                .map(|m| {
                    let xs: Vec<f64> = rs.iter().filter_map(|r| r.values[m]).collect();
                    let n = xs.len();
                    if n == 0 {
                        return (0, f64::NAN, f64::NAN, f64::NAN, f64::NAN);
                    }
                    let mean = xs.iter().sum::<f64>() / n as f64;
                    let sd = if n > 1 {
                        (xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64)
                            .sqrt()
                    } else {
                        0.0
                    };
                    let half = if n > 1 {
                        t95(n - 1) * sd / (n as f64).sqrt()
                    } else {
                        0.0
                    };
                    (n, mean, sd, mean - half, mean + half)
                })
                .collect();
            (rate, stats)
        })
        .collect()
}

/// Sort rows by (rate, seed), then write `sweep.csv`, `sweep_summary.csv`
/// and `sweep.svg` into `dir`.
pub fn finish(dir: &Path, rows: &mut [Row]) -> anyhow::Result<Stats> {
    rows.sort_by(|a, b| {
        a.rate
            .total_cmp(&b.rate)
            .then(a.seed.cmp(&b.seed))
            .then(a.placement.cmp(&b.placement))
    });
    let mut csv = header();
    csv.push('\n');
    for r in rows.iter() {
        csv.push_str(&r.text);
        csv.push('\n');
    }
    crate::report::write_atomic(&dir.join("sweep.csv"), csv.as_bytes())?;
    let stats = summarise(rows);
    let mut s = String::from("rate,runs,runs_with_collisions,collisions_total");
    for m in METRICS {
        s.push_str(&format!(",{m}_mean,{m}_std,{m}_ci95_lo,{m}_ci95_hi"));
    }
    s.push('\n');
    let f = |x: f64| {
        if x.is_finite() {
            format!("{x}")
        } else {
            String::new()
        }
    };
    for (rate, st) in &stats {
        let (runs, hit, total) = collision_counts(rows, *rate);
        s.push_str(&format!("{},{runs},{hit},{total}", f64::from_bits(*rate)));
        for &(_, mean, sd, lo, hi) in st {
            s.push_str(&format!(",{},{},{},{}", f(mean), f(sd), f(lo), f(hi)));
        }
        s.push('\n');
    }
    crate::report::write_atomic(&dir.join("sweep_summary.csv"), s.as_bytes())?;
    let series = |name: &str| -> Series {
        let m = METRICS.iter().position(|x| *x == name).unwrap();
        let mut se = Series::new(name, Vec::new());
        for (rate, st) in &stats {
            let (n, mean, _, lo, hi) = st[m];
            if n > 0 {
                let r = f64::from_bits(*rate);
                se.points.push((r, mean));
                se.band.push((r, lo, hi));
            }
        }
        se
    };
    // a run without any closing pair has no TTC: plotted at the cap
    let mut ttc = Series::new(format!("min_ttc (capped at {TTC_CAP} s)"), Vec::new());
    let m = METRICS.iter().position(|x| *x == "min_ttc").unwrap();
    let capped: Vec<Row> = rows
        .iter()
        .map(|r| {
            let mut r = r.clone();
            r.values[m] = Some(r.values[m].unwrap_or(TTC_CAP).min(TTC_CAP));
            r
        })
        .collect();
    for (rate, st) in summarise(&capped) {
        let (_, mean, _, lo, hi) = st[m];
        ttc.points.push((f64::from_bits(rate), mean));
        ttc.band.push((f64::from_bits(rate), lo, hi));
    }
    let named = |mut s: Series, what: &str| {
        s.name = format!("{what}: mean over the seeds, 95 % interval shaded");
        s
    };
    plot::panels(
        &dir.join("sweep.svg"),
        "CAV penetration rate (share of vehicles)",
        &[
            (
                "Speed standard deviation",
                "speed std (m/s)",
                vec![named(series("speed_std"), "speed std")],
            ),
            (
                "Minimum time to collision",
                "min TTC (s)",
                vec![named(ttc, &format!("min TTC (capped at {TTC_CAP} s)"))],
            ),
            (
                "Flow",
                "flow q (veh/h)",
                vec![named(series("flow_veh_h"), "flow")],
            ),
            (
                "Collisions per run (any is a failed run)",
                "collisions per run",
                vec![named(series("collisions"), "collisions")],
            ),
        ],
    )?;
    Ok(stats)
}

/// Of the rows at `rate` (bits): how many, how many recorded a collision,
/// and the collisions in all.
pub fn collision_counts(rows: &[Row], rate: u64) -> (usize, usize, u64) {
    let m = METRICS.iter().position(|x| *x == "collisions").unwrap();
    let at: Vec<f64> = rows
        .iter()
        .filter(|r| r.rate.to_bits() == rate)
        .map(|r| r.values[m].unwrap_or(0.0))
        .collect();
    let hit = at.iter().filter(|c| **c > 0.0).count();
    (at.len(), hit, at.iter().sum::<f64>() as u64)
}

/// The warning `sweep` and `merge` print when runs collided: how many, and
/// the first ten by rate and seed with their counts; `None` if none did.
pub fn collision_warning(rows: &[Row]) -> Option<String> {
    let m = METRICS.iter().position(|x| *x == "collisions").unwrap();
    let hit: Vec<&Row> = rows
        .iter()
        .filter(|r| r.values[m].is_some_and(|c| c > 0.0))
        .collect();
    if hit.is_empty() {
        return None;
    }
    let named: Vec<String> = hit
        .iter()
        .take(10)
        .map(|r| format!("rate {} seed {} ({})", r.rate, r.seed, r.values[m].unwrap()))
        .collect();
    Some(format!(
        "warning: {} of {} runs recorded collisions (vehicles overlapping their leaders): {}{}; \
         see the collisions column of sweep.csv",
        hit.len(),
        rows.len(),
        named.join(", "),
        if hit.len() > 10 { ", ..." } else { "" }
    ))
}

/// Read a sweep folder's manifest.
pub fn read_manifest(dir: &Path) -> anyhow::Result<Manifest> {
    let p = dir.join("sweep.json");
    let text = std::fs::read_to_string(&p)
        .with_context(|| format!("{}: not a sweep folder", p.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not a sweep manifest", p.display()))
}
