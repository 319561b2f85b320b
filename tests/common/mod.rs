//! Shared helpers of the calibration tests.
#![allow(dead_code)]

use cavsim::data::{load_pairs, PairOptions, PairTrace};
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
