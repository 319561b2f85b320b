//! String stability of a CAV followed by human drivers, and the design of
//! the CAV's gains (docs/model.md, "Linearisation", "The CAV controller",
//! "Platoon measures").
//!
//! - [`tf`]: the transfer functions `T_i(jw)` (delayed human) and `T_A(jw)`
//!   (CAV), their magnitudes, and the CAV condition (Eq. 33).
//! - [`critical`]: critical frequencies, no delay (Eq. 29) and exact with
//!   delay, and the delay margin of local stability.
//! - [`platoon`]: `n_stable(w)`, `n_s/e(w)`, `n*_stable`, `n*_s/e` for an
//!   ordered sequence of humans behind the CAV, over a frequency grid.
//! - [`humans`]: humans from an inventory, with their gains taken from the
//!   file or recomputed at an equilibrium.
//! - [`variance`]: speed variance along a platoon of noisy humans (the
//!   variance objective).
//! - [`design`]: the gain search (grid, then local refinement).
//! - [`design_report`]: what the search reports (`design.json`).

pub mod critical;
pub mod design;
pub mod design_report;
pub mod humans;
pub mod platoon;
pub mod tf;
pub mod variance;

pub use critical::{delay_margin, w0_exact, w0_no_delay};
pub use humans::{draw_sequence, GainSource, Human};
pub use platoon::{FreqGrid, Measures, PlatoonTable};
pub use tf::{cav_condition, CavGains, Hearing};
