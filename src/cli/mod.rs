//! The command implementations behind `main.rs`, one file per command.

pub mod bench;
pub mod calibrate;
pub mod design;
pub mod pairs;
pub mod progress;
pub mod run;
pub mod smooth;
pub mod spectra;
pub mod stability;
pub mod sumo;
pub mod sweep;
