//! `cavsim sweep` and `cavsim merge`.

use super::progress::Progress;
use crate::model::VStarSource;
use crate::scenario::{Placement, Scenario};
use crate::sweep::{self, Manifest, Row, RowWriter};
use anyhow::{bail, Context};
use rayon::prelude::*;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// Scenario file (TOML) with a [cav] section giving the CAVs' gains.
    pub scenario: PathBuf,
    /// CAV shares: start:stop:step (stop included) or a list 0,0.05,0.1.
    #[arg(long, default_value = "0:1:0.1")]
    pub penetration: String,
    /// Seeds per rate: the scenario's seed, seed+1, ...
    #[arg(long, default_value_t = 20)]
    pub seeds: u64,
    /// Where the CAVs go on the ring: evenly spaced, at random places (drawn
    /// per seed) or in one block of consecutive vehicles at a random start.
    #[arg(long, value_enum, default_value = "uniform")]
    pub placement: PlacementArg,
    /// Output folder; default: out/<scenario name>_sweep/.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only share I of N of the grid (0 <= I < N), for array jobs.
    #[arg(long)]
    pub shard: Option<String>,
    /// Replace the scenario's `cav.v_star` by these keys of the inline
    /// table, e.g. 'source = "mean_speed"' or 'source = "ahead", count = 10,
    /// range = 200' (docs/vstar.md); recorded in sweep.json.
    #[arg(long, value_name = "KEYS")]
    pub v_star: Option<String>,
    /// Print the per-rate summary (and sweep.json) as JSON on stdout (the
    /// table goes to stderr).
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum PlacementArg {
    Uniform,
    Random,
    Clustered,
}

impl From<PlacementArg> for Placement {
    fn from(p: PlacementArg) -> Placement {
        match p {
            PlacementArg::Uniform => Placement::Uniform,
            PlacementArg::Random => Placement::Random,
            PlacementArg::Clustered => Placement::Clustered,
        }
    }
}

#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// Sweep folders (shards) to combine.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Folder of the combined sweep (sweep.json, sweep.csv, summary, plot);
    /// refused if it holds another sweep.
    #[arg(long)]
    pub out: PathBuf,
}

/// The hash of each side file, by scenario key (those the scenario's
/// readers recorded).
fn input_hashes(sc: &Scenario) -> anyhow::Result<std::collections::BTreeMap<String, String>> {
    sc.side_files()
        .into_iter()
        .map(|(key, p)| {
            let h = crate::data::provenance::hash_of(&p).map_err(|m| anyhow::anyhow!(m))?;
            Ok((key.to_string(), h))
        })
        .collect()
}

/// The first side file whose hash differs between two manifests of the
/// same scenario text.
fn changed_input(old: &Manifest, new: &Manifest) -> Option<String> {
    if old.scenario_hash != new.scenario_hash {
        return None;
    }
    new.inputs
        .iter()
        .find(|(k, h)| old.inputs.get(*k) != Some(h))
        .map(|(k, _)| k.clone())
}

/// A new folder gets the manifest; an old one must hold the same sweep,
/// on the same versions of its input files.
fn check_or_write_manifest(out: &Path, manifest: &Manifest) -> anyhow::Result<()> {
    let mpath = out.join("sweep.json");
    if mpath.exists() {
        let old = sweep::read_manifest(out)?;
        if let Some(key) = changed_input(&old, manifest) {
            let why = if old.inputs.is_empty() {
                "records no hash of its input files (an older cavsim wrote it), so its rows may come from another"
            } else {
                "was run on another"
            };
            bail!(
                "{}: {why} version of the scenario's {key} file; use another --out",
                mpath.display()
            );
        }
        if old != *manifest {
            bail!(
                "{}: holds a different sweep (scenario, grid or placement differ); use another --out",
                mpath.display()
            );
        }
    } else {
        crate::report::write_json(&mpath, manifest)?;
    }
    Ok(())
}

pub fn execute(args: &SweepArgs) -> anyhow::Result<()> {
    let json = super::json::JsonOut::start(args.json)?;
    let mut text = std::fs::read_to_string(&args.scenario)
        .with_context(|| format!("cannot read {}", args.scenario.display()))?;
    crate::data::provenance::record_bytes(&args.scenario.display().to_string(), text.as_bytes());
    let v_star = match &args.v_star {
        Some(keys) => Some(override_v_star(&args.scenario, &mut text, keys)?),
        None => None,
    };
    let sc = Scenario::parse(&text, &args.scenario)?;
    let placement: Placement = args.placement.into();
    sweep::scenario_for(&sc, 0.0, placement)?;
    if args.seeds == 0 || args.seeds > 100_000 {
        anyhow::bail!("--seeds: must be in [1, 100000], found {}", args.seeds);
    }
    let manifest = Manifest {
        format: "cavsim-sweep/1".into(),
        scenario: sc.name.clone(),
        scenario_hash: sweep::fnv1a(&text),
        rates: sweep::parse_rates(&args.penetration)?,
        seeds: (0..args.seeds).map(|k| sc.file().seed + k).collect(),
        placement,
        inputs: input_hashes(&sc)?,
        v_star,
    };
    let shard = args.shard.as_deref().map(sweep::parse_shard).transpose()?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| super::default_out(format!("{}_sweep", sc.name)));
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let _lock = sweep::lock::FolderLock::take(&out, "sweep")?;
    crate::report::remove_stale_temps(&out);
    check_or_write_manifest(&out, &manifest)?;
    let csv = out.join("sweep.csv");
    let existing = sweep::read_rows(&csv, true)?;
    let done: HashSet<_> = existing.iter().map(|r| r.key()).collect();
    let pname = serde_json::to_value(placement)?
        .as_str()
        .unwrap()
        .to_string();
    let todo: Vec<sweep::Job> = manifest
        .jobs()
        .into_iter()
        .filter(|j| shard.is_none_or(|(i, n)| j.index % n == i))
        .filter(|j| !done.contains(&(j.rate.to_bits(), j.seed, pname.clone())))
        .collect();
    let mine = manifest
        .jobs()
        .iter()
        .filter(|j| shard.is_none_or(|(i, n)| j.index % n == i))
        .count();
    if !existing.is_empty() {
        eprintln!(
            "{}: {} of {} runs already present, skipping them",
            csv.display(),
            mine - todo.len(),
            mine
        );
    }
    let writer = Mutex::new(RowWriter::open(&csv)?);
    let bar = Mutex::new(Progress::new(todo.len() as u64, "sweep"));
    let t0 = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()?;
    pool.install(|| {
        todo.par_iter().try_for_each(|job| -> anyhow::Result<()> {
            let s = sweep::run_job(&sc, placement, *job)?;
            let line = sweep::row(job.rate, job.seed, placement, &s);
            writer.lock().unwrap().append(&line)?;
            bar.lock().unwrap().inc(1);
            Ok(())
        })
    })?;
    bar.into_inner().unwrap().finish();
    drop(writer);
    let secs = t0.elapsed().as_secs_f64();
    let mut rows = sweep::read_rows(&csv, false)?;
    let stats = sweep::finish(&out, &mut rows)?;
    print_table(&stats, &rows);
    println!(
        "{} runs in {secs:.2} s ({} rows in {}); summary: {}",
        todo.len(),
        rows.len(),
        csv.display(),
        out.join("sweep_summary.csv").display()
    );
    if let Some(w) = sweep::collision_warning(&rows) {
        eprintln!("{w}");
    }
    json.print(&summary_json(&manifest, &stats, &rows, &out))
}

/// The sweep's result for `--json`: the manifest, and per rate the runs,
/// collisions and each measure's `n, mean, std` and 95 % interval (the
/// content of sweep_summary.csv).
fn summary_json(m: &Manifest, stats: &sweep::Stats, rows: &[Row], out: &Path) -> serde_json::Value {
    let rates: Vec<serde_json::Value> = stats
        .iter()
        .map(|(rate, s)| {
            let (runs, hit, total) = sweep::collision_counts(rows, *rate);
            let measures: serde_json::Map<String, serde_json::Value> = sweep::METRICS
                .iter()
                .zip(s)
                .map(|(name, &(n, mean, std, lo, hi))| {
                    // serde_json writes a non-finite number as null
                    let v = serde_json::json!({"n": n, "mean": mean, "std": std, "ci95": [lo, hi]});
                    (name.to_string(), v)
                })
                .collect();
            serde_json::json!({
                "rate": f64::from_bits(*rate),
                "runs": runs,
                "runs_with_collisions": hit,
                "collisions_total": total,
                "measures": measures,
            })
        })
        .collect();
    serde_json::json!({"sweep": m, "out": out.display().to_string(), "rates": rates})
}

/// Set `cav.v_star` of the scenario `text` to the inline table `keys`
/// (checked on its own first, so that its errors name the option).
fn override_v_star(path: &Path, text: &mut String, keys: &str) -> anyhow::Result<VStarSource> {
    let src = super::parse_v_star("--v-star", keys)?;
    let mut doc: toml::Table = toml::from_str(text)
        .map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e.message().trim()))?;
    let cav = doc
        .get_mut("cav")
        .and_then(|c| c.as_table_mut())
        .with_context(|| format!("{}: --v-star needs a [cav] section", path.display()))?;
    cav.insert("v_star".into(), toml::Value::try_from(src)?);
    *text = toml::to_string(&doc)?;
    Ok(src)
}

fn print_table(stats: &sweep::Stats, rows: &[Row]) {
    let col = |n: &str| sweep::METRICS.iter().position(|m| *m == n).unwrap();
    let (sd, ttc, fl, st) = (
        col("speed_std"),
        col("min_ttc"),
        col("flow_veh_h"),
        col("stops"),
    );
    println!(
        "{:>6} {:>5} {:>16} {:>14} {:>12} {:>10} {:>18}",
        "rate", "runs", "speed_std m/s", "min_ttc s", "flow veh/h", "stops", "collisions (runs)"
    );
    for (rate, s) in stats {
        let (_, hit, total) = sweep::collision_counts(rows, *rate);
        println!(
            "{:>6.3} {:>5} {:>9.3} ± {:<5.3} {:>14} {:>12.0} {:>10.1} {:>18}",
            f64::from_bits(*rate),
            s[sd].0,
            s[sd].1,
            (s[sd].4 - s[sd].1).max(0.0),
            if s[ttc].0 > 0 {
                format!("{:.2}", s[ttc].1)
            } else {
                "-".into()
            },
            s[fl].1,
            s[st].1,
            format!("{total} ({hit})")
        );
    }
}

/// Whether a row is one of the manifest's runs (`placement`: the
/// manifest's, as rows spell it).
fn in_grid(m: &Manifest, placement: &str, r: &Row) -> bool {
    m.rates.iter().any(|x| x.to_bits() == r.rate.to_bits())
        && m.seeds.contains(&r.seed)
        && r.placement == placement
}

pub fn merge(args: &MergeArgs) -> anyhow::Result<()> {
    let first = sweep::read_manifest(&args.dirs[0])?;
    let mut rows: Vec<Row> = Vec::new();
    let mut seen = std::collections::HashMap::new();
    let placement = serde_json::to_value(first.placement)?
        .as_str()
        .unwrap_or_default()
        .to_string();
    for d in &args.dirs {
        let m = sweep::read_manifest(d)?;
        if m != first {
            bail!(
                "{} and {} are shards of different sweeps (scenario, grid or placement differ): refusing to merge",
                args.dirs[0].display(),
                d.display()
            );
        }
        let csv = d.join("sweep.csv");
        crate::data::provenance::record_file(&csv);
        for r in sweep::read_rows(&csv, false)? {
            let at = || {
                format!(
                    "{}: the row at rate {}, seed {}",
                    csv.display(),
                    r.rate,
                    r.seed
                )
            };
            if !in_grid(&first, &placement, &r) {
                bail!(
                    "{} is outside the sweep's grid (rates, seeds, placement of sweep.json)",
                    at()
                );
            }
            match seen.get(&r.key()) {
                Some(text) if *text != r.text => {
                    bail!(
                        "{} differs from the same run in another shard: refusing to merge",
                        at()
                    )
                }
                Some(_) => {}
                None => {
                    seen.insert(r.key(), r.text.clone());
                    rows.push(r);
                }
            }
        }
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let _lock = sweep::lock::FolderLock::take(&args.out, "merge")?;
    check_or_write_manifest(&args.out, &first)?;
    let stats = sweep::finish(&args.out, &mut rows)?;
    print_table(&stats, &rows);
    let total = first.rates.len() * first.seeds.len();
    println!(
        "merged {} of {total} runs into {}",
        rows.len(),
        args.out.display()
    );
    if let Some(w) = sweep::collision_warning(&rows) {
        eprintln!("{w}");
    }
    if rows.len() < total {
        eprintln!(
            "warning: {} runs of the grid are missing",
            total - rows.len()
        );
    }
    Ok(())
}
