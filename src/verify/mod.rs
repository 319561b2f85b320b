//! A CAV design checked in the nonlinear simulator (docs/verify.md): the
//! recorded leaders of real pairs driving platoons of calibrated drivers
//! with and without the CAV (`platoon`), and the critical penetration of a
//! ring sweep against the linear theory's prediction (`critical`).

pub mod critical;
pub mod platoon;

use crate::data::PairTrace;
use crate::scenario::Scenario;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Every pair's recorded leader with `s.draws` draws of drivers, in
/// parallel; replays too short for one Welch segment are left out (their
/// count is returned). `progress` gets the fraction done.
pub fn replay_all(
    sc: &Scenario,
    pairs: &[PairTrace],
    s: &platoon::Settings,
    progress: &(dyn Fn(f64) + Sync),
) -> anyhow::Result<(Vec<platoon::Replay>, usize)> {
    platoon::check_scenario(sc)?;
    let Some(dt) = pairs.first().map(|p| p.dt) else {
        anyhow::bail!("no pair to replay");
    };
    if let Some(p) = pairs.iter().find(|p| p.dt != dt) {
        anyhow::bail!(
            "pair {}: frames {} s apart, the others {dt} s: one frame interval per run",
            p.pair_id,
            p.dt
        );
    }
    let an = platoon::analyser(s, dt)?;
    let jobs: Vec<(usize, usize)> = (0..pairs.len())
        .flat_map(|p| (0..s.draws).map(move |d| (p, d)))
        .collect();
    let done = AtomicUsize::new(0);
    let out: Vec<Option<platoon::Replay>> = jobs
        .par_iter()
        .map(|&(p, d)| {
            let pair = &pairs[p];
            let seed = s.seed + (p * s.draws + d) as u64;
            let r = platoon::replay(sc, &pair.pair_id, &pair.t, &pair.v_leader, seed, s, &an);
            progress(done.fetch_add(1, Ordering::Relaxed) as f64 / jobs.len() as f64);
            r
        })
        .collect::<anyhow::Result<_>>()?;
    let short = out.iter().filter(|r| r.is_none()).count();
    Ok((out.into_iter().flatten().collect(), short))
}
