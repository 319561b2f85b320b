//! `cavsim pairs`: leader-follower pairs from NGSIM trajectories (smoothed
//! first) or from a pair file.

/// `println!` that does not panic when stdout is a closed pipe (`| head`).
macro_rules! emit {
    ($($t:tt)*) => {
        crate::cli::smooth::emit_line(&format!($($t)*))?
    };
}

use super::smooth::{pick_vehicle, ReadArgs};
use crate::data::ngsim::read_trajectories;
use crate::data::pairs::smooth_trajectory;
use crate::data::read::NGSIM_DT;
use crate::data::{load_pairs, Format, PairOptions, PairTrace, Sema};
use crate::report::plot::{self, Series};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct PairsArgs {
    /// NGSIM trajectories (CSV or .txt) or a pair file.
    pub input: PathBuf,
    /// Keep pairs with at least this many frames (0.1 s each).
    #[arg(long, default_value_t = 600)]
    pub min_frames: usize,
    /// Write the list of pairs as CSV here (instead of only printing it).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the pairs' trajectories in the pair format (feet, as the
    /// I-80 pair files) here; `load_pairs` reads it back.
    #[arg(long)]
    pub traces: Option<PathBuf>,
    /// Pair the raw positions, without sEMA smoothing.
    #[arg(long)]
    pub no_smooth: bool,
    /// Draw one example pair's speed and acceleration, raw against smoothed.
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// With --plots: the follower of the example pair (default: the
    /// follower of the longest pair).
    #[arg(long, requires = "plots")]
    pub vehicle: Option<i64>,
    #[command(flatten)]
    pub read: ReadArgs,
}

/// One line of the list.
pub fn summary_row(p: &PairTrace) -> (f64, f64) {
    let n = p.len().max(1) as f64;
    let mean_h = (0..p.len()).map(|k| p.headway(k)).sum::<f64>() / n;
    let mean_v = p.v_follower.iter().sum::<f64>() / n;
    (mean_h, mean_v)
}

pub fn list_csv(pairs: &[PairTrace]) -> String {
    let mut s = String::from(
        "pair_id,follower,leader,lane,first_frame,last_frame,frames,mean_headway_m,mean_speed_mps\n",
    );
    for p in pairs {
        let (h, v) = summary_row(p);
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{:.3},{:.3}",
            p.pair_id,
            p.follower_id,
            p.leader_id,
            p.lane,
            p.first_frame,
            p.first_frame + p.len() as i64 - 1,
            p.len(),
            h,
            v
        );
    }
    s
}

pub fn execute(args: &PairsArgs) -> anyhow::Result<()> {
    let sema = args.read.sema()?;
    let opts = PairOptions {
        format: args.read.format,
        min_frames: args.min_frames,
        smoothing: (!args.no_smooth).then_some(sema),
        skip_bad: args.read.skip_bad,
    };
    let (pairs, report) = load_pairs(&args.input, &opts)?;
    emit!("{report}");
    print_list(&pairs)?;
    if let Some(out) = &args.out {
        crate::report::write_atomic(out, list_csv(&pairs).as_bytes())?;
        emit!("wrote {}", out.display());
    }
    if let Some(path) = &args.traces {
        let text = crate::data::pairfile::write_pairs(&pairs, &[]);
        crate::report::write_atomic(path, text.as_bytes())?;
        emit!("wrote {}", path.display());
    }
    if let Some(dir) = &args.plots {
        if !report.format.is_ngsim() {
            anyhow::bail!(
                "{}: --plots compares raw with smoothed trajectories and needs NGSIM input",
                args.input.display()
            );
        }
        let pair = example_pair(&pairs, args.vehicle)?;
        plot_pair(args, report.format, &sema, pair, dir)?;
    }
    Ok(())
}

/// The list on stdout, one line per pair.
fn print_list(pairs: &[PairTrace]) -> anyhow::Result<()> {
    emit!(
        "{:>8} {:>8} {:>5} {:>8} {:>8} {:>6} {:>10} {:>9}",
        "follower",
        "leader",
        "lane",
        "first",
        "last",
        "frames",
        "headway_m",
        "speed_m/s"
    );
    for p in pairs {
        let (h, v) = summary_row(p);
        emit!(
            "{:>8} {:>8} {:>5} {:>8} {:>8} {:>6} {:>10.2} {:>9.2}",
            p.follower_id,
            p.leader_id,
            p.lane,
            p.first_frame,
            p.first_frame + p.len() as i64 - 1,
            p.len(),
            h,
            v
        );
    }
    Ok(())
}

/// The pair drawn by --plots: the longest kept pair with follower
/// `vehicle`, or else the longest of all.
fn example_pair(pairs: &[PairTrace], vehicle: Option<i64>) -> anyhow::Result<&PairTrace> {
    match vehicle {
        Some(id) => pairs
            .iter()
            .filter(|p| p.follower_id == id)
            .max_by_key(|p| p.len())
            .ok_or_else(|| {
                anyhow::anyhow!("no kept pair has follower {id} (try a smaller --min-frames)")
            }),
        None => pairs
            .iter()
            .max_by_key(|p| p.len())
            .ok_or_else(|| anyhow::anyhow!("no pairs to plot (try a smaller --min-frames)")),
    }
}

/// Speed and acceleration of both vehicles of `pair` over its frames, the
/// raw NGSIM columns against the smoothed trajectories, drawn into `dir`.
fn plot_pair(
    args: &PairsArgs,
    format: Format,
    sema: &Sema,
    pair: &PairTrace,
    dir: &Path,
) -> anyhow::Result<()> {
    let (f, l) = (pair.follower_id, pair.leader_id);
    let rr = read_trajectories(&args.input, format, args.read.skip_bad, &|r| {
        r.vehicle == f || r.vehicle == l
    })?;
    let range = (pair.first_frame, pair.first_frame + pair.len() as i64 - 1);
    let mut speed = Vec::new();
    let mut accel = Vec::new();
    for (role, id) in [("follower", f), ("leader", l)] {
        let i = pick_vehicle(&rr.trajectories, Some(id), &args.input)?;
        let raw = &rr.trajectories[i];
        let sm = smooth_trajectory(raw, sema, NGSIM_DT);
        let pts = |t: &crate::data::ngsim::Trajectory, a: bool| -> Vec<(f64, f64)> {
            t.rows
                .iter()
                .filter(|r| r.frame >= range.0 && r.frame <= range.1)
                .map(|r| (r.frame as f64 * NGSIM_DT, if a { r.a } else { r.v }))
                .collect()
        };
        speed.push(Series::new(
            format!("{role} {id} raw (v_Vel)"),
            pts(raw, false),
        ));
        speed.push(Series::new(
            format!("{role} {id} smoothed"),
            pts(&sm, false),
        ));
        accel.push(Series::new(
            format!("{role} {id} raw (v_Acc)"),
            pts(raw, true),
        ));
        accel.push(Series::new(format!("{role} {id} smoothed"), pts(&sm, true)));
    }
    let stem = format!("pair_f{f}_l{l}");
    plot::lines(
        &dir.join(format!("{stem}_speed.svg")),
        &format!("Pair {f} behind {l}: speed, raw against smoothed"),
        "time t (s)",
        "speed v (m/s)",
        &speed,
    )?;
    plot::lines(
        &dir.join(format!("{stem}_accel.svg")),
        &format!("Pair {f} behind {l}: acceleration, raw against smoothed"),
        "time t (s)",
        "acceleration a (m/s^2)",
        &accel,
    )?;
    emit!(
        "plots of pair follower {f} / leader {l} (frames {}-{}) in {}",
        range.0,
        range.1,
        dir.display()
    );
    Ok(())
}
