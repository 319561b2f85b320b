//! `cavsim spectra`: do followers amplify their leaders' speed oscillations?
//! Band-limited gains of every pair, pooled with intervals, beside a null
//! reference, and along recorded platoons (docs/spectra.md).

/// `println!` that does not panic when stdout is a closed pipe (`| head`).
macro_rules! emit {
    ($($t:tt)*) => {
        crate::cli::smooth::emit_line(&format!($($t)*))?
    };
}

use super::smooth::ReadArgs;
use crate::data::{load_pairs, PairOptions, PairTrace};
use crate::report::plot::{self, Series};
use crate::spectra::survey::{survey, Pooled, Survey};
use crate::spectra::{Band, Detrend, Settings, Window};
use anyhow::{bail, Context};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct SpectraArgs {
    /// Pair files or raw NGSIM trajectories (smoothed and paired first).
    #[arg(required = true)]
    pub input: Vec<PathBuf>,
    /// Frequency bands (rad/s), LO-HI separated by commas.
    #[arg(long, default_value = "0.05-0.2,0.2-0.5,0.5-1.0")]
    pub bands: String,
    /// Welch segment length (s).
    #[arg(long, default_value_t = 60.0)]
    pub segment: f64,
    /// Overlap of consecutive segments, in [0, 1).
    #[arg(long, default_value_t = 0.5)]
    pub overlap: f64,
    /// Taper of each Welch segment: hann (low leakage) or rect (none).
    #[arg(long, value_enum, default_value_t = Window::Hann)]
    pub window: Window,
    /// What is removed from each segment before the taper.
    #[arg(long, value_enum, default_value_t = Detrend::Mean)]
    pub detrend: Detrend,
    /// Largest follower lag searched and removed before the spectra (s; 0: none).
    #[arg(long, default_value_t = 5.0)]
    pub align: f64,
    /// Keep the few-segment bias of the coherent gain.
    #[arg(long)]
    pub no_debias: bool,
    /// Delay of the null reference (the leader against itself this much later, s).
    #[arg(long, default_value_t = 1.5)]
    pub null_delay: f64,
    /// Bootstrap resamples of the pooled intervals.
    #[arg(long, default_value_t = 2000)]
    pub bootstrap: usize,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output folder (spectra.csv, spectra.json, plots).
    #[arg(long, default_value = "out/spectra")]
    pub out: PathBuf,
    /// Compare an inventory's fitted drivers with the data instead: each
    /// driver is replayed behind its pair's leader (found by pair id in the
    /// inputs) and the same band figures are pooled, data beside model.
    #[arg(long)]
    pub inventory: Option<PathBuf>,
    /// Do not draw the plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Do not smooth raw NGSIM input.
    #[arg(long)]
    pub no_smooth: bool,
    #[command(flatten)]
    pub read: ReadArgs,
    /// Print spectra.json (or spectra_inventory.json) on stdout (the report
    /// goes to stderr).
    #[arg(long)]
    pub json: bool,
}

/// `LO-HI,LO-HI,...` as bands.
pub fn parse_bands(s: &str) -> anyhow::Result<Vec<Band>> {
    s.split(',')
        .map(|b| {
            let err = || {
                anyhow::anyhow!(
                    "--bands {s}: expected LO-HI,LO-HI (rad/s), e.g. 0.05-0.2,0.2-0.5; found `{b}`"
                )
            };
            let (lo, hi) = b.trim().split_once('-').ok_or_else(err)?;
            Ok(Band {
                lo: lo.trim().parse().map_err(|_| err())?,
                hi: hi.trim().parse().map_err(|_| err())?,
            })
        })
        .collect()
}

pub fn settings(a: &SpectraArgs) -> anyhow::Result<Settings> {
    if a.bootstrap == 0 {
        bail!("--bootstrap: at least one resample is needed");
    }
    Ok(Settings {
        bands: parse_bands(&a.bands)?,
        segment: a.segment,
        overlap: a.overlap,
        window: a.window,
        detrend: a.detrend,
        null_delay: a.null_delay,
        align: a.align,
        debias: !a.no_debias,
        bootstrap: a.bootstrap,
        seed: a.seed,
    })
}

/// Every pair of `inputs`, in order (no length filter: the analysis counts
/// the pairs too short for its segments).
pub fn read_all(
    inputs: &[PathBuf],
    read: &ReadArgs,
    no_smooth: bool,
) -> anyhow::Result<Vec<PairTrace>> {
    let opts = PairOptions {
        format: read.format,
        min_frames: 1,
        smoothing: if no_smooth { None } else { Some(read.sema()?) },
        skip_bad: read.skip_bad,
    };
    let mut pairs = Vec::new();
    for path in inputs {
        let (p, report) = load_pairs(path, &opts)?;
        if p.is_empty() {
            bail!("{}: no leader-follower pair ({report})", path.display());
        }
        eprintln!("{report}");
        pairs.extend(p);
    }
    Ok(pairs)
}

pub fn execute(a: &SpectraArgs) -> anyhow::Result<()> {
    let json = super::json::JsonOut::start(a.json)?;
    let s = settings(a)?;
    let pairs = read_all(&a.input, &a.read, a.no_smooth)?;
    if let Some(inv) = &a.inventory {
        return json.print(&inventory(inv, &pairs, &s, &a.out, !a.no_plots)?);
    }
    let sv = survey(&pairs, &s)?;
    if sv.rows.is_empty() {
        bail!(
            "no pair holds one {} s segment ({} pairs read); use --segment with a shorter length",
            s.segment,
            sv.pairs_read
        );
    }
    emit!(
        "{} pairs read, {} analysed, {} skipped (shorter than one {} s segment)",
        sv.pairs_read,
        sv.rows.len(),
        sv.skipped_short,
        s.segment
    );
    emit!("{}", pooled_table(&sv.pooled, Some(&sv.null)));
    emit!("{}", chains_text(&sv));
    let doc = write_outputs(&a.out, &sv, !a.no_plots)?;
    emit!("wrote {}", a.out.display());
    json.print(&doc)
}

/// The pooled table, with the null's gain and ratio beside the data's.
pub fn pooled_table(data: &[Pooled], null: Option<&[Pooled]>) -> String {
    let mut t = format!(
        "{:<12} {:>5}  {:<22} {:<22} {:<22}",
        "band rad/s", "pairs", "gain H1 [95 %]", "std ratio R [95 %]", "coherence [95 %]"
    );
    if null.is_some() {
        let _ = write!(t, "  {:<22} {:<22}", "null gain", "null ratio");
    }
    for (i, p) in data.iter().enumerate() {
        let _ = write!(
            t,
            "\n{:<12} {:>5}  {:<22} {:<22} {:<22}",
            p.band.label(),
            p.gain.n,
            p.gain.to_string(),
            p.ratio.to_string(),
            p.coherence.to_string()
        );
        if let Some(n) = null.and_then(|n| n.get(i)) {
            let _ = write!(
                t,
                "  {:<22} {:<22}",
                n.gain.to_string(),
                n.ratio.to_string()
            );
        }
    }
    t
}

fn chains_text(sv: &Survey) -> String {
    let c = &sv.chains;
    if c.is_empty() {
        return "no platoon chains (pairs continuing each other for one segment)".into();
    }
    let longest = c.iter().map(|c| c.vehicles.len()).max().unwrap_or(0);
    let mut t = format!(
        "{} platoon chains of 3 to {longest} vehicles; band speed std along the platoon over the head's [95 %]:",
        c.len()
    );
    for g in &sv.growth {
        let along: Vec<String> = g.along.iter().map(|i| format!("{i} (n={})", i.n)).collect();
        let _ = write!(
            t,
            "\n  {:<10} per link {}; position 1..: {}",
            g.band.label(),
            g.link_ratio,
            along.join(", ")
        );
    }
    t
}

/// Write spectra.csv, spectra.json and the plots; returns what spectra.json
/// holds.
fn write_outputs(dir: &Path, sv: &Survey, plots: bool) -> anyhow::Result<serde_json::Value> {
    // the JSON keeps everything but the per-pair rows, which the CSV holds
    let json = serde_json::json!({
        "format": "cavsim-spectra/1",
        "settings": sv.settings,
        "pairs_read": sv.pairs_read,
        "pairs_analysed": sv.rows.len(),
        "skipped_short": sv.skipped_short,
        "pooled": sv.pooled,
        "null": sv.null,
        "chains": sv.chains,
        "growth": sv.growth,
    });
    // everything is rendered before the first file is written
    let csv = rows_csv(sv);
    let json = crate::report::with_provenance(&json)?;
    let text = serde_json::to_string_pretty(&json).context("cannot encode spectra.json")? + "\n";
    crate::report::write_atomic(&dir.join("spectra.csv"), csv.as_bytes())?;
    crate::report::write_atomic(&dir.join("spectra.json"), text.as_bytes())?;
    if plots {
        plot_gains(&dir.join("gain_by_band.svg"), &sv.pooled, &sv.null)?;
        if !sv.chains.is_empty() {
            plot_chains(&dir.join("std_along_chains.svg"), sv)?;
        }
    }
    Ok(json)
}

fn rows_csv(sv: &Survey) -> String {
    let mut s = String::from(
        "pair_id,band_lo,band_hi,frames,segments,lag_s,leader_std,follower_std,gain,ratio,coherence,null_gain,null_ratio,null_coherence\n",
    );
    for r in &sv.rows {
        for (b, (d, n)) in sv
            .settings
            .bands
            .iter()
            .zip(r.stats.bands.iter().zip(&r.null.bands))
        {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{:.1},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5}",
                r.pair_id,
                b.lo,
                b.hi,
                r.stats.frames,
                r.stats.segments,
                r.stats.lag,
                d.leader_std,
                d.follower_std,
                d.gain,
                d.ratio,
                d.coherence,
                n.gain,
                n.ratio,
                n.coherence
            );
        }
    }
    s
}

fn centre(b: &Band) -> f64 {
    (b.lo * b.hi).sqrt()
}

fn with_band(
    name: &str,
    ps: &[Pooled],
    f: fn(&Pooled) -> crate::spectra::pool::Interval,
) -> Series {
    let mut s = Series::new(
        name,
        ps.iter()
            .map(|p| (centre(&p.band), f(p).estimate))
            .collect(),
    );
    s.band = ps
        .iter()
        .map(|p| (centre(&p.band), f(p).lo, f(p).hi))
        .collect();
    s
}

fn plot_gains(path: &Path, data: &[Pooled], null: &[Pooled]) -> anyhow::Result<()> {
    plot::lines(
        path,
        "Follower over leader speed, per band (95 % intervals over pairs)",
        "band centre, angular frequency w (rad/s)",
        "follower over leader (-)",
        &[
            with_band("coherent gain H1", data, |p| p.gain),
            with_band("std ratio R", data, |p| p.ratio),
            with_band("null (leader delayed): gain", null, |p| p.gain),
            Series::new(
                "neutral",
                data.iter().map(|p| (centre(&p.band), 1.0)).collect(),
            ),
        ],
    )
}

fn plot_chains(path: &Path, sv: &Survey) -> anyhow::Result<()> {
    let series: Vec<Series> = sv
        .growth
        .iter()
        .map(|g| {
            let pts = std::iter::once((0.0, 1.0, 1.0, 1.0))
                .chain(
                    g.along
                        .iter()
                        .enumerate()
                        .map(|(i, a)| ((i + 1) as f64, a.estimate, a.lo, a.hi)),
                )
                .filter(|p| p.1.is_finite());
            let pts: Vec<_> = pts.collect();
            let mut s = Series::new(
                format!("{} rad/s", g.band.label()),
                pts.iter().map(|p| (p.0, p.1)).collect(),
            );
            s.band = pts.iter().map(|p| (p.0, p.2, p.3)).collect();
            s
        })
        .collect();
    plot::lines(
        path,
        "Band speed std along recorded platoons, over the head's (95 % intervals over chains)",
        "position behind the head (vehicles)",
        "band speed std over the head's (-)",
        &series,
    )
}

/// `--inventory`: every driver's replayed dynamics against its pair's.
fn inventory(
    path: &Path,
    pairs: &[PairTrace],
    s: &Settings,
    out: &Path,
    plots: bool,
) -> anyhow::Result<serde_json::Value> {
    use crate::calibrate::dynamics::{compare, dynamics};
    let inv = crate::inventory::Inventory::read(path)?;
    let rule: crate::sim::UpdateRule = inv
        .settings
        .get("rule")
        .map(|r| serde_json::from_value(r.clone()))
        .transpose()
        .with_context(|| {
            format!(
                "{}: key `settings.rule`: not an update rule",
                path.display()
            )
        })?
        .unwrap_or(crate::sim::UpdateRule::Ballistic);
    let by_id: std::collections::HashMap<&str, &PairTrace> =
        pairs.iter().map(|p| (p.pair_id.as_str(), p)).collect();
    let mut missing = Vec::new();
    let mut rows = Vec::new();
    for e in &inv.entries {
        let Some(p) = by_id.get(e.pair_id.as_str()) else {
            missing.push(e.pair_id.as_str());
            continue;
        };
        if let Some(d) = dynamics(p, &e.params, e.tau, rule, s)? {
            rows.push((e.pair_id.clone(), d));
        }
    }
    if !missing.is_empty() {
        bail!(
            "{}: {} of its {} drivers have no pair in the inputs (first: {}); give the files it was calibrated from",
            path.display(),
            missing.len(),
            inv.entries.len(),
            missing[0]
        );
    }
    let ds: Vec<_> = rows.iter().map(|r| &r.1).collect();
    let c = compare(&ds, s);
    emit!(
        "{}: {} drivers, {} with a segment of {} s\n{c}",
        path.display(),
        inv.entries.len(),
        ds.len(),
        s.segment
    );
    let json = serde_json::json!({
        "format": "cavsim-spectra-inventory/1",
        "inventory": path.display().to_string(),
        "settings": s,
        "comparison": c,
        "drivers": rows.iter().map(|(id, d)| serde_json::json!({"pair_id": id, "dynamics": d})).collect::<Vec<_>>(),
    });
    let json = crate::report::with_provenance(&json)?;
    let text = serde_json::to_string_pretty(&json).context("cannot encode the comparison")? + "\n";
    crate::report::write_atomic(&out.join("spectra_inventory.json"), text.as_bytes())?;
    if plots {
        plot_data_vs_model(&out.join("data_vs_model.svg"), &c)?;
    }
    emit!("wrote {}", out.join("spectra_inventory.json").display());
    Ok(json)
}

/// The data's band gains beside the replayed drivers' (results/dynamics.md).
fn plot_data_vs_model(
    path: &Path,
    c: &crate::calibrate::dynamics::Comparison,
) -> anyhow::Result<()> {
    plot::lines(
        path,
        "Followers over leaders per band: data and calibrated drivers (95 % intervals)",
        "band centre, angular frequency w (rad/s)",
        "coherent gain H1 (-)",
        &[
            with_band("data", &c.data, |p| p.gain),
            with_band("calibrated drivers, replayed", &c.model, |p| p.gain),
            Series::new(
                "neutral",
                c.data.iter().map(|p| (centre(&p.band), 1.0)).collect(),
            ),
        ],
    )
}
