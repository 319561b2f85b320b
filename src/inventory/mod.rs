//! The model inventory file (`inventory.json`): per calibrated driver, the
//! model, its parameters and fit, its dynamics against its pair and its
//! ensemble of fits. Written by `cavsim calibrate`, read by scenarios
//! (`humans.inventory`) and by `cavsim stability` / `cavsim design`; a
//! module of its own so that its readers need not depend on the
//! calibration. The format is documented in docs/calibrate.md ("The
//! inventory file").

use crate::model::{check_law, Gains, Model, MAX_REACTION_DELAY};
use crate::spectra::{self, RecordStats};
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
    pub dynamics: Option<Dynamics>,
    /// With `--restarts K > 1`: every restart's fit within the tolerance of
    /// the best (the best among them), in restart order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ensemble: Vec<Member>,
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
        crate::data::provenance::record_bytes(&path.display().to_string(), text.as_bytes());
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
        for (k, e) in inv.entries.iter().enumerate() {
            e.check().map_err(|(key, m)| {
                anyhow::anyhow!(
                    "{}: key `entries[{k}].{key}` (pair {}): {m}",
                    path.display(),
                    e.pair_id
                )
            })?;
        }
        Ok(inv)
    }
}

/// A driver's law and delay as a scenario will run them: a human's law
/// with its parameters in range (model/params.rs) and a delay in
/// `[0, MAX_REACTION_DELAY]`.
fn check_driver(law: &Model, tau: f64) -> Result<(), (String, String)> {
    check_law(law).map_err(|(k, m)| (format!("params.{k}"), m))?;
    if !(0.0..=MAX_REACTION_DELAY).contains(&tau) {
        let m = format!("must be in [0, {MAX_REACTION_DELAY}] s, found {tau}");
        return Err(("tau".into(), m));
    }
    Ok(())
}

impl InventoryEntry {
    /// The entry's drivers (its fit and its ensemble's) and the geometry a
    /// scenario reads, as `(key, what is wrong)`.
    fn check(&self) -> Result<(), (String, String)> {
        check_driver(&self.params, self.tau)?;
        for (j, m) in self.ensemble.iter().enumerate() {
            check_driver(&m.params, m.tau)
                .map_err(|(k, msg)| (format!("ensemble[{j}].{k}"), msg))?;
        }
        for (k, x) in [
            ("mean_headway", self.mean_headway),
            ("leader_length", self.leader_length),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return Err((k.into(), format!("must be finite and > 0, found {x}")));
            }
        }
        Ok(())
    }
}

impl InventoryEntry {
    /// Build an entry's gains field from its law at its mean headway.
    pub fn gains_for(model: &Model, mean_headway: f64, leader_length: f64) -> Gains {
        model.gains_at_headway(mean_headway, leader_length)
    }
}

/// A driver's dynamics, data against model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dynamics {
    pub bands: Vec<spectra::Band>,
    /// The measured follower against its leader.
    pub data: RecordStats,
    /// The replayed follower against the same leader; `None` when it
    /// collided or the record holds no segment.
    pub model: Option<RecordStats>,
    /// The law's linearisation at the pair's mean headway amplifies long
    /// waves (`Gains::long_wave_unstable`).
    pub long_wave_unstable: bool,
    /// `Gains::delay_margin` there (s), and whether the fitted delay is below it.
    pub delay_margin: f64,
    pub within_delay_margin: bool,
    /// The law linearised at its own equilibrium for the 10th, 50th and
    /// 90th percentiles of the follower's measured speed.
    #[serde(default)]
    pub operating_points: Vec<OperatingPoint>,
}

/// A driver's linear verdict at one speed of its own record.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OperatingPoint {
    pub speed: f64,
    /// Equilibrium headway (m); `None` when the law never reaches the speed.
    pub headway: Option<f64>,
    pub long_wave_unstable: Option<bool>,
    pub within_delay_margin: Option<bool>,
}

/// One fit of an ensemble.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Member {
    pub restart: usize,
    pub params: Model,
    pub tau: f64,
    /// The searched objective's value (`F_mix`, or `F_mix` plus the gain term).
    pub objective: f64,
    pub f_mix: f64,
    /// At the pair's mean headway, as the entry's own fields.
    pub long_wave_unstable: bool,
    pub within_delay_margin: bool,
}
