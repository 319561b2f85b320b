//! The human drivers of the analysis, taken from an inventory.

use crate::inventory::{Inventory, InventoryEntry};
use crate::model::{Gains, Model};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Where a human's linearised gains come from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "source", rename_all = "snake_case")]
pub enum GainSource {
    /// The `gains` stored in the inventory (at each entry's mean headway).
    Inventory,
    /// Recomputed from the parameters at one common headway (m).
    Headway { headway: f64 },
    /// Recomputed from the parameters at each driver's own equilibrium
    /// headway for this common speed (m/s): a uniform flow at `v*`.
    Speed { speed: f64 },
}

/// One human of the analysis: gains, delay, and where it came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Human {
    /// Index of the entry in the inventory.
    pub entry: usize,
    pub pair_id: String,
    pub gains: Gains,
    pub tau: f64,
    /// Headway (m) at which the gains hold.
    pub headway: f64,
    /// The law, for simulation.
    #[serde(skip)]
    pub model: Model,
}

/// Every inventory entry as a [`Human`], with the gains from `source`.
/// Errors name the entry when an equilibrium does not exist.
pub fn humans_from_inventory(inv: &Inventory, source: GainSource) -> anyhow::Result<Vec<Human>> {
    inv.entries
        .iter()
        .enumerate()
        .map(|(i, e)| human_from_entry(i, e, source)?.map_err(anyhow::Error::msg))
        .collect()
}

/// A driver left out of an analysis at a common speed, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    pub pair_id: String,
    pub reason: String,
}

/// [`humans_from_inventory`], but a driver with no equilibrium at the
/// common speed (its optimal velocity never reaches it) is left out and
/// returned apart instead of failing the whole analysis
/// (docs/stability.md, "Operating points").
/// With `ensemble`, each driver contributes every member of its
/// calibration ensemble (all with the driver's `entry`, named
/// `<pair_id>#<restart>`), and [`draw_sequence`] draws a driver, then a member.
pub fn humans_or_skipped(
    inv: &Inventory,
    source: GainSource,
    ensemble: bool,
) -> anyhow::Result<(Vec<Human>, Vec<Skipped>)> {
    let (mut humans, mut skipped) = (Vec::new(), Vec::new());
    for (i, e) in inv.entries.iter().enumerate() {
        let fits = if ensemble {
            members_of(i, e)?
        } else {
            vec![e.clone()]
        };
        for f in &fits {
            match human_from_entry(i, f, source)? {
                Ok(h) => humans.push(h),
                Err(reason) => skipped.push(Skipped {
                    pair_id: f.pair_id.clone(),
                    reason,
                }),
            }
        }
    }
    Ok((humans, skipped))
}

/// Entry `i`'s ensemble members as entries of their own.
fn members_of(i: usize, e: &InventoryEntry) -> anyhow::Result<Vec<InventoryEntry>> {
    if e.ensemble.is_empty() {
        anyhow::bail!(
            "entries[{i}] ({}): key `ensemble`: missing; calibrate with --restarts K (K > 1) to draw from ensembles",
            e.pair_id
        );
    }
    Ok(e.ensemble
        .iter()
        .map(|m| InventoryEntry {
            pair_id: format!("{}#{}", e.pair_id, m.restart),
            params: m.params,
            tau: m.tau,
            gains: m.params.gains_at_headway(e.mean_headway, e.leader_length),
            ensemble: Vec::new(),
            ensemble_unstable_share: None,
            dynamics: None,
            ..e.clone()
        })
        .collect())
}

/// The human of entry `i`; the inner error is a missing equilibrium (a
/// property of the law at that speed), the outer one a broken entry.
fn human_from_entry(
    i: usize,
    e: &InventoryEntry,
    source: GainSource,
) -> anyhow::Result<Result<Human, String>> {
    if e.params.is_cav() {
        anyhow::bail!(
            "entries[{i}] ({}): key `params`: a CAV law is not a human driver",
            e.pair_id
        );
    }
    if !(e.tau >= 0.0 && e.tau.is_finite()) {
        anyhow::bail!(
            "entries[{i}] ({}): key `tau`: must be >= 0, found {}",
            e.pair_id,
            e.tau
        );
    }
    let l = e.leader_length;
    let (headway, gains) = match source {
        GainSource::Inventory => (e.mean_headway, e.gains),
        GainSource::Headway { headway } => {
            let v = e.params.equilibrium_speed(headway, l, 0.0);
            (headway, e.params.gains_at(headway, l, v, v))
        }
        GainSource::Speed { speed } => match e.params.equilibrium_headway(speed, l, speed) {
            Some(h) => (h, e.params.gains_at(h, l, speed, speed)),
            None => {
                return Ok(Err(format!(
                    "entries[{i}] ({}): no equilibrium headway at {speed} m/s for this law (its equilibrium speed never reaches it)",
                    e.pair_id
                )))
            }
        },
    };
    for (k, x) in [("k1", gains.k1), ("k2", gains.k2), ("k3", gains.k3)] {
        if !x.is_finite() {
            anyhow::bail!("entries[{i}] ({}): key `gains.{k}`: not finite", e.pair_id);
        }
    }
    Ok(Ok(Human {
        entry: i,
        pair_id: e.pair_id.clone(),
        gains,
        tau: e.tau,
        headway,
        model: e.params,
    }))
}

/// An ordered sequence of `n` humans drawn uniformly with replacement from
/// `pool` (the order behind the CAV is the draw order). When several humans
/// share an `entry` (a driver's ensemble), a driver is drawn uniformly and
/// then one of its members, so every driver weighs the same; a driver of one
/// fit takes a single draw, so without ensembles this is one draw per position.
pub fn draw_sequence(pool: &[Human], n: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    draw_from(&drivers(pool), n, rng)
}

/// `draws` independent sequences from one seed.
pub fn draw_many(pool: &[Human], n: usize, draws: usize, seed: u64) -> Vec<Vec<usize>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let groups = drivers(pool);
    (0..draws)
        .map(|_| draw_from(&groups, n, &mut rng))
        .collect()
}

/// The pool's drivers: runs of consecutive humans with the same `entry`.
fn drivers(pool: &[Human]) -> Vec<std::ops::Range<usize>> {
    let mut groups: Vec<std::ops::Range<usize>> = Vec::new();
    for (k, h) in pool.iter().enumerate() {
        match groups.last_mut() {
            Some(g) if pool[g.start].entry == h.entry => g.end = k + 1,
            _ => groups.push(k..k + 1),
        }
    }
    groups
}

fn draw_from(groups: &[std::ops::Range<usize>], n: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    (0..n)
        .map(|_| {
            let g = groups[rng.random_range(0..groups.len())].clone();
            if g.len() == 1 {
                g.start
            } else {
                rng.random_range(g)
            }
        })
        .collect()
}
