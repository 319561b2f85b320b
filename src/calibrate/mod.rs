//! Calibration of human drivers against measured trajectories.

pub mod inventory;
