//! cavsim: microscopic mixed-traffic simulation with calibrated human drivers
//! and CAV controller design for string stability.

pub mod calibrate;
pub mod cli;
pub mod data;
pub mod inventory;
pub mod model;
pub mod report;
pub mod scenario;
pub mod sim;
pub mod spectra;
pub mod stability;
pub mod sumo;
pub mod sweep;
pub mod verify;
