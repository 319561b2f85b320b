//! Co-simulation with SUMO over TraCI (`cavsim sumo compare|couple|mirror`):
//! finding SUMO, writing its input files, running it as a child process,
//! and the three modes. Background: sumo-notes (ring construction, SUMO's
//! IDM step, TraCI semantics); user documentation: docs/sumo.md.

pub mod bench;
pub mod compare;
pub mod couple;
pub mod fcd;
pub mod files;
pub mod locate;
pub mod mirror;
pub mod process;
pub mod raw;
pub mod records;
pub mod traci;
