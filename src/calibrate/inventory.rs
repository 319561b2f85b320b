//! The model inventory file (`inventory.json`): per calibrated driver, the
//! model, its parameters and fit. Written by `cavsim calibrate`, read by
//! scenarios (`humans.inventory`) and by `cavsim stability` / `cavsim design`.
//! The format is documented in the README ("Files").

use crate::model::{Fvdm, Gains, Model};
use serde::{Deserialize, Serialize};
use std::path::Path;

pub const INVENTORY_FORMAT: &str = "cavsim-inventory/1";

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Inventory {
    /// Always `cavsim-inventory/1`.
    pub format: String,
    /// Seed of the run that produced the file.
    #[serde(default)]
    pub seed: u64,
    /// Free-form settings of the producing run (GA, smoothing, bounds, input).
    #[serde(default)]
    pub settings: serde_json::Value,
    pub entries: Vec<InventoryEntry>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct InventoryEntry {
    /// Identifier of the leader-follower pair.
    pub pair_id: String,
    #[serde(default)]
    pub follower_id: i64,
    #[serde(default)]
    pub leader_id: i64,
    #[serde(default)]
    pub first_frame: i64,
    #[serde(default)]
    pub frames: usize,
    /// The calibrated law; `{"model": "fvdm", "alpha": ..}` or `{"model": "idm", ..}`.
    pub params: Model,
    /// Reaction delay (s).
    #[serde(default)]
    pub tau: f64,
    #[serde(default)]
    pub f_mix: f64,
    #[serde(default)]
    pub f_rel: f64,
    #[serde(default)]
    pub f_abs: f64,
    #[serde(default)]
    pub generations: usize,
    /// Objective evaluations the optimiser used.
    #[serde(default)]
    pub evaluations: usize,
    /// Mean measured headway (front to front, m) and speed (m/s) of the pair.
    pub mean_headway: f64,
    #[serde(default)]
    pub mean_speed: f64,
    /// Length of the leader (m), for the gap of gap-based laws.
    #[serde(default = "default_len")]
    pub leader_length: f64,
    /// Linearised gains at `mean_headway` (docs/model.md, "Linearisation").
    pub gains: Gains,
    /// Validation error on the held-out part of the pair, when run with `--validate`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_mix_validation: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_rel_validation: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_abs_validation: Option<f64>,
    /// Frames calibrated on (the first ones) when validating; the rest are
    /// the validation part.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration_frames: Option<usize>,
    /// The fit's band dynamics against its pair's (docs/calibrate.md,
    /// "Dynamics"); absent in inventories written before it was measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamics: Option<super::dynamics::Dynamics>,
    /// With `--restarts K > 1`: every restart's fit within the tolerance of
    /// the best (the best among them), in restart order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ensemble: Vec<super::ensemble::Member>,
    /// Share of the ensemble's members that amplify long waves.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ensemble_unstable_share: Option<f64>,
}

fn default_len() -> f64 {
    4.5
}

impl Inventory {
    pub fn read(path: &Path) -> anyhow::Result<Inventory> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("{}: cannot read inventory: {e}", path.display()))?;
        let inv: Inventory = serde_json::from_str(&text).map_err(|e| {
            anyhow::anyhow!(
                "{}:{}:{}: not a valid inventory file: {e}",
                path.display(),
                e.line(),
                e.column()
            )
        })?;
        if inv.format != INVENTORY_FORMAT {
            anyhow::bail!(
                "{}: key `format`: expected \"{INVENTORY_FORMAT}\", found \"{}\"",
                path.display(),
                inv.format
            );
        }
        if inv.entries.is_empty() {
            anyhow::bail!(
                "{}: key `entries`: the inventory has no drivers",
                path.display()
            );
        }
        Ok(inv)
    }
}

impl InventoryEntry {
    /// Build an entry's gains field from its law at its mean headway.
    pub fn gains_for(model: &Model, mean_headway: f64, leader_length: f64) -> Gains {
        model.gains_at_headway(mean_headway, leader_length)
    }
}

/// Convenience constructors used in tests and examples.
pub fn fvdm_entry(id: &str, p: Fvdm, tau: f64, mean_headway: f64) -> InventoryEntry {
    let model = Model::Fvdm(p);
    InventoryEntry {
        pair_id: id.to_string(),
        follower_id: 0,
        leader_id: 0,
        first_frame: 0,
        frames: 0,
        params: model,
        tau,
        f_mix: 0.0,
        f_rel: 0.0,
        f_abs: 0.0,
        generations: 0,
        evaluations: 0,
        mean_headway,
        mean_speed: p.ov(mean_headway),
        leader_length: 4.5,
        gains: InventoryEntry::gains_for(&model, mean_headway, 4.5),
        f_mix_validation: None,
        f_rel_validation: None,
        f_abs_validation: None,
        calibration_frames: None,
        dynamics: None,
        ensemble: Vec::new(),
        ensemble_unstable_share: None,
    }
}
