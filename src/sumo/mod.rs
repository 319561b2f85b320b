//! Co-simulation with SUMO over TraCI (`cavsim sumo compare|couple|mirror`):
//! finding SUMO, writing its input files, running it as a child process,
//! and the three modes. User documentation, and the measured SUMO facts
//! the code relies on (ring construction, SUMO's IDM step, TraCI): docs/sumo.md.

pub mod bench;
pub mod compare;
pub mod compat;
pub mod couple;
pub mod drive;
pub mod export;
pub mod fcd;
pub mod files;
pub mod link;
pub mod locate;
pub mod mirror;
pub mod process;
pub mod raw;
pub mod records;
pub mod traci;
pub mod xml;
