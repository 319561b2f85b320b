//! Shared helpers of the tests: the calibration data, inventory entries.
#![allow(dead_code)]

use cavsim::data::{load_pairs, PairOptions, PairTrace};
use cavsim::inventory::InventoryEntry;
use cavsim::model::{Fvdm, Model};
use std::path::PathBuf;

pub fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/calibrate")
        .join(name)
}

/// Every pair of a test file, through the data module's loader.
pub fn read_pairs(name: &str) -> Vec<PairTrace> {
    let opts = PairOptions {
        min_frames: 1,
        ..PairOptions::default()
    };
    load_pairs(&data(name), &opts).unwrap().0
}

/// An inventory entry of an FVDM driver at `mean_headway` with its gains
/// there, the fit fields zero.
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
