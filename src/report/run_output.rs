//! The files of `cavsim run`: its trajectories (`formats`), summary.json, time_space.svg,
//! speeds.svg and, on a straight road, std_along_platoon.svg.

use super::formats::TrajectoryFormat;
use super::plot::{self, Series};
use crate::sim::metrics::Summary;
use crate::sim::run::Trajectory;
use crate::sim::{Kind, Sim, Topology};
use anyhow::Context;
use std::path::Path;

/// Everything `cavsim run` writes into `dir`.
pub fn write_run(
    dir: &Path,
    sim: &Sim,
    summary: &Summary,
    extra: serde_json::Value,
    traj: &Trajectory,
    plots: bool,
    format: TrajectoryFormat,
) -> anyhow::Result<serde_json::Value> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    super::remove_stale_temps(dir);
    let json = summary_json(sim, summary, extra)?;
    if !traj.is_empty() {
        super::formats::write_trajectories(dir, format, traj, sim, summary.duration)?;
    }
    let json = super::with_provenance(&json)?;
    super::write_json(&dir.join("summary.json"), &json)?;
    if plots && !traj.is_empty() {
        write_plots(dir, sim, traj)?;
    }
    // from the summary, so written without trajectories too
    if let (true, Some(stds)) = (plots, &summary.std_along_platoon) {
        std_along_platoon_svg(&dir.join("std_along_platoon.svg"), stds)?;
    }
    Ok(json)
}

/// What summary.json holds before its provenance: the summary, `extra`'s
/// keys and the first 1000 collisions (also the Python package's
/// `cavsim.run`, so that both report the same figures).
pub fn summary_json(
    sim: &Sim,
    summary: &Summary,
    extra: serde_json::Value,
) -> anyhow::Result<serde_json::Value> {
    let mut json = serde_json::to_value(summary)?;
    if let (Some(obj), serde_json::Value::Object(more)) = (json.as_object_mut(), extra) {
        for (k, v) in more {
            obj.insert(k, v);
        }
        let col: Vec<serde_json::Value> = sim
            .collisions
            .iter()
            .take(1000)
            .map(|c| serde_json::json!({"t": c.t, "follower": c.follower, "leader": c.leader}))
            .collect();
        obj.insert("collision_events".into(), col.into());
    }
    Ok(json)
}

/// Each vehicle's speed std after warm-up against its position behind the
/// head (summary.json, `std_along_platoon`).
pub fn std_along_platoon_svg(path: &Path, stds: &[f64]) -> anyhow::Result<()> {
    let pts = stds
        .iter()
        .enumerate()
        .map(|(i, &s)| (i as f64, s))
        .collect();
    plot::lines(
        path,
        "Speed std along the platoon (after warm-up)",
        "position behind the head",
        "speed std (m/s)",
        &[Series::new("", pts)],
    )
}

pub fn write_plots(dir: &Path, sim: &Sim, traj: &Trajectory) -> anyhow::Result<()> {
    let vmax = traj.v.iter().cloned().fold(0.0f64, f64::max).max(1e-3);
    // time-space: one polyline per vehicle, broken where a ring position
    // wraps; thinned to about 40k segments
    let n = sim.n;
    let samples = traj.len() / n;
    let stride = (traj.len() / 40_000).max(1);
    let wrap = match sim.topology {
        Topology::Ring { length } => length / 2.0,
        Topology::Straight { .. } => f64::INFINITY,
    };
    let mut segs = Vec::with_capacity(traj.len() / stride + n);
    for i in 0..n {
        let mut k = 0;
        while k + stride < samples {
            let (p, q) = (k * n + i, (k + stride) * n + i);
            if (traj.x[q] - traj.x[p]).abs() < wrap {
                segs.push((
                    (traj.t[p], traj.x[p]),
                    (traj.t[q], traj.x[q]),
                    0.5 * (traj.v[p] + traj.v[q]),
                ));
            }
            k += stride;
        }
    }
    let ylabel = match sim.topology {
        Topology::Ring { .. } => "position on the ring x (m)",
        Topology::Straight { .. } => "position x (m)",
    };
    plot::colored_segments(
        &dir.join("time_space.svg"),
        "Time-space diagram",
        ("time t (s)", ylabel, "speed v (m/s)"),
        &segs,
        (0.0, vmax),
    )?;
    plot::lines(
        &dir.join("speeds.svg"),
        "Speeds",
        "time t (s)",
        "speed v (m/s)",
        &speed_series(sim, traj),
    )
}

/// The mean speed of all vehicles with their range shaded, and three of
/// them (the CAVs first) drawn alone: a dozen overlaid oscillations read as
/// noise.
fn speed_series(sim: &Sim, traj: &Trajectory) -> Vec<Series> {
    let n = sim.n;
    let mut show: Vec<usize> = (0..n)
        .filter(|&i| sim.kind[i] == Kind::Cav)
        .take(2)
        .collect();
    for i in [0, n / 3, 2 * n / 3] {
        if show.len() < 3 && !show.contains(&i) && i < n {
            show.push(i);
        }
    }
    let mut all = Series::new(format!("mean of all {n} (shaded: min to max)"), Vec::new());
    let mut one: Vec<Series> = show
        .iter()
        .map(|&i| {
            let who = match sim.kind[i] {
                Kind::Cav => "CAV",
                Kind::Hdv => "human",
            };
            Series::new(format!("vehicle {i} ({who})"), Vec::new())
        })
        .collect();
    let mut k = 0;
    while k < traj.len() {
        // the rows of one time
        let t = traj.t[k];
        let (mut lo, mut hi, mut sum, mut m) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0);
        while k < traj.len() && traj.t[k] == t {
            let v = traj.v[k];
            (lo, hi, sum, m) = (lo.min(v), hi.max(v), sum + v, m + 1);
            if let Some(j) = show.iter().position(|&i| i == traj.id[k] as usize) {
                one[j].points.push((t, v));
            }
            k += 1;
        }
        all.points.push((t, sum / m as f64));
        all.band.push((t, lo, hi));
    }
    let mut series = vec![all];
    series.append(&mut one);
    series
}
