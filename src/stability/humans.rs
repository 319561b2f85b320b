//! The human drivers of the analysis, taken from an inventory.

use crate::calibrate::inventory::{Inventory, InventoryEntry};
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
pub fn humans_or_skipped(
    inv: &Inventory,
    source: GainSource,
) -> anyhow::Result<(Vec<Human>, Vec<Skipped>)> {
    let (mut humans, mut skipped) = (Vec::new(), Vec::new());
    for (i, e) in inv.entries.iter().enumerate() {
        match human_from_entry(i, e, source)? {
            Ok(h) => humans.push(h),
            Err(reason) => skipped.push(Skipped {
                pair_id: e.pair_id.clone(),
                reason,
            }),
        }
    }
    Ok((humans, skipped))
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
/// `pool` (the order behind the CAV is the draw order).
pub fn draw_sequence(pool: &[Human], n: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    (0..n).map(|_| rng.random_range(0..pool.len())).collect()
}

/// `draws` independent sequences from one seed.
pub fn draw_many(pool: &[Human], n: usize, draws: usize, seed: u64) -> Vec<Vec<usize>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..draws)
        .map(|_| draw_sequence(pool, n, &mut rng))
        .collect()
}
