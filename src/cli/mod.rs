//! The command implementations behind `main.rs`, one file per command.

pub mod bench;
pub mod progress;
pub mod run;
pub mod sumo;
