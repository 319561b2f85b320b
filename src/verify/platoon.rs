//! Recorded-leader platoon replay (docs/verify.md, "Recorded leaders"):
//! every recorded leader drives a straight platoon of drawn drivers, once
//! with the scenario's CAV right behind it and once without; the band-limited
//! speed std of each human over the leader's is pooled over leaders and draws.

use crate::scenario::{Placement, Scenario};
use crate::sim::LeaderProfile;
use crate::spectra::pool::{pooled, stream, Interval, Mean};
use crate::spectra::{best_lag, Analyser, Band, Settings as SpectraSettings};
use anyhow::{bail, Context};
use serde::Serialize;

/// How the replay is run and measured; every field is recorded.
#[derive(Debug, Clone, Serialize)]
pub struct Settings {
    /// Human draws per recorded leader: seeds `seed`, `seed + 1`, ...
    /// continued across leaders, so that no two runs share their drivers.
    pub draws: usize,
    /// The band of the speed std (rad/s).
    pub band: Band,
    /// Seconds the head holds its last recorded speed after the record, per
    /// human in the platoon: the time the record takes to reach the last.
    pub lag_per_vehicle: f64,
    /// Welch segment (s) of the band std.
    pub segment: f64,
    pub bootstrap: usize,
    /// First seed of the drivers' draws (the scenario's) and of the intervals.
    pub seed: u64,
}

/// One recorded leader with one draw of drivers, with and without the CAV.
#[derive(Debug, Clone, Serialize)]
pub struct Replay {
    pub pair_id: String,
    pub seed: u64,
    /// The head's band std (m/s).
    pub head_std: f64,
    /// The CAV's band std over the head's.
    pub cav_ratio: f64,
    /// Each human's band std over the head's, front to back, with the CAV
    /// ahead of them and without.
    pub with_cav: Vec<f64>,
    pub without_cav: Vec<f64>,
    pub collisions_with: usize,
    pub collisions_without: usize,
}

/// One platoon run: each vehicle's speed at every frame, and collisions.
struct Run {
    speeds: Vec<Vec<f64>>,
    collisions: usize,
}

/// `sc` with its head driving the recorded speeds `v` at times `t`.
fn behind_record(
    sc: &Scenario,
    t: &[f64],
    v: &[f64],
    followers: usize,
) -> anyhow::Result<Scenario> {
    let leader = LeaderProfile::Trace {
        t: t.iter().map(|x| x - t[0]).collect(),
        v: v.to_vec(),
        file: String::new(),
    };
    Ok(sc.with_leader(leader, followers)?)
}

/// The platoon `sc` (its head on a record of `frames` frames `dt_rec`
/// apart) for `frames` frames; speeds sampled every frame.
fn drive(sc: &Scenario, seed: u64, dt_rec: f64, frames: usize) -> anyhow::Result<Run> {
    let mut b = sc.build(seed)?;
    let sim = &mut b.sim;
    let every = (dt_rec / sim.dt).round() as u64;
    if every == 0 || ((every as f64) * sim.dt - dt_rec).abs() > 1e-9 * dt_rec {
        bail!(
            "the record's frame interval {dt_rec} s is not a whole number of the scenario's steps ({} s)",
            sim.dt
        );
    }
    let mut speeds = vec![Vec::with_capacity(frames); sim.n];
    for f in 0..frames {
        if f > 0 {
            for _ in 0..every {
                sim.step();
            }
        }
        for (i, s) in speeds.iter_mut().enumerate() {
            s.push(sim.v[i]);
        }
    }
    Ok(Run {
        speeds,
        collisions: sim.collisions.len(),
    })
}

/// Band std of every vehicle behind the head over the head's, each vehicle
/// measured over the record's length shifted by its lag behind the head
/// (at most the frames after the record), so that the back of the platoon is measured over
/// the disturbance and not the steady start.
fn ratios(run: &Run, len: usize, an: &Analyser) -> Option<(f64, Vec<f64>)> {
    let head = &run.speeds[0];
    let max = head.len() - len;
    let std = |x: &[f64]| an.analyse(x, x).map(|r| r.bands[0].leader_std);
    let head_std = std(&head[..len])?;
    let mut out = Vec::with_capacity(run.speeds.len() - 1);
    for s in &run.speeds[1..] {
        let lag = best_lag(head, s, max);
        out.push(std(&s[lag..lag + len])? / head_std);
    }
    Some((head_std, out))
}

/// One leader and one draw: the platoon with the scenario's CAV and the
/// same drivers without it (the CAV's slot removed, so the `k`-th human is
/// the same driver in both), measured by `an` (see [`analyser`]).
pub fn replay(
    sc: &Scenario,
    pair_id: &str,
    t: &[f64],
    v: &[f64],
    seed: u64,
    s: &Settings,
    an: &Analyser,
) -> anyhow::Result<Option<Replay>> {
    let followers = sc.file().vehicles.count;
    let dt_rec = t[1] - t[0];
    // the head holds its last speed until the record has reached the back
    let frames = v.len() + (s.lag_per_vehicle * followers as f64 / dt_rec).ceil() as usize;
    let with_cav = behind_record(sc, t, v, followers)?;
    // the same humans without the CAV: one vehicle fewer
    let bare = behind_record(sc, t, v, followers - 1)?.without_cavs()?;
    let ctx = || format!("pair {pair_id}");
    let with = drive(&with_cav, seed, dt_rec, frames).with_context(ctx)?;
    let without = drive(&bare, seed, dt_rec, frames).with_context(ctx)?;
    let (Some((head_std, w)), Some((_, wo))) =
        (ratios(&with, v.len(), an), ratios(&without, v.len(), an))
    else {
        return Ok(None);
    };
    Ok(Some(Replay {
        pair_id: pair_id.to_string(),
        seed,
        head_std,
        cav_ratio: w[0],
        with_cav: w[1..].to_vec(),
        without_cav: wo,
        collisions_with: with.collisions,
        collisions_without: without.collisions,
    }))
}

/// The band-std measure at frame interval `dt`.
pub fn analyser(s: &Settings, dt: f64) -> anyhow::Result<Analyser> {
    let sp = SpectraSettings {
        bands: vec![s.band],
        segment: s.segment,
        align: 0.0,
        ..SpectraSettings::default()
    };
    let seg = sp.segments(dt)?;
    Ok(Analyser::new(&sp, seg, dt))
}

/// Each human position's pooled ratios: with the CAV, without, and the
/// paired effect (with over without), geometric means over the replays
/// with bootstrap intervals.
#[derive(Debug, Clone, Serialize)]
pub struct Position {
    /// 1 for the first human behind the head (behind the CAV, when there is one).
    pub human: usize,
    pub with_cav: Interval,
    pub without_cav: Interval,
    pub effect: Interval,
}

#[derive(Debug, Clone, Serialize)]
pub struct Pooled {
    pub replays: usize,
    pub leaders: usize,
    pub cav: Interval,
    pub positions: Vec<Position>,
    pub collisions_with: usize,
    pub collisions_without: usize,
}

/// Pool the replays position by position.
pub fn pool(reps: &[Replay], s: &Settings) -> Pooled {
    let n = reps.iter().map(|r| r.with_cav.len()).min().unwrap_or(0);
    let mut fig = 0u64;
    let mut interval = |xs: Vec<f64>| {
        fig += 1;
        pooled(&xs, Mean::Geometric, s.bootstrap, &mut stream(s.seed, fig))
    };
    let cav = interval(reps.iter().map(|r| r.cav_ratio).collect());
    let positions = (0..n)
        .map(|k| Position {
            human: k + 1,
            with_cav: interval(reps.iter().map(|r| r.with_cav[k]).collect()),
            without_cav: interval(reps.iter().map(|r| r.without_cav[k]).collect()),
            effect: interval(
                reps.iter()
                    .map(|r| r.with_cav[k] / r.without_cav[k])
                    .collect(),
            ),
        })
        .collect();
    let mut ids: Vec<&str> = reps.iter().map(|r| r.pair_id.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    Pooled {
        replays: reps.len(),
        leaders: ids.len(),
        cav,
        positions,
        collisions_with: reps.iter().map(|r| r.collisions_with).sum(),
        collisions_without: reps.iter().map(|r| r.collisions_without).sum(),
    }
}

/// Checks of the platoon scenario before any run: a straight road with
/// one CAV right behind the head, and at least one human behind it.
pub fn check_scenario(sc: &Scenario) -> anyhow::Result<()> {
    let p = sc.path.display();
    if sc.is_ring() {
        bail!("{p}: road: the replay needs a straight road (a recorded head)");
    }
    if sc.cav_count() != 1 {
        bail!(
            "{p}: cav: the replay needs exactly one CAV (right behind the head), found {}",
            sc.cav_count()
        );
    }
    if sc
        .file()
        .cav
        .as_ref()
        .is_some_and(|c| c.placement != Placement::Uniform)
    {
        bail!("{p}: cav.placement: the replay puts the CAV right behind the head: use \"uniform\"");
    }
    if sc.file().vehicles.count < 2 {
        bail!("{p}: vehicles.count: the replay needs the CAV and at least one human");
    }
    Ok(())
}
