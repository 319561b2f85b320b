//! The SUMO input files of a scenario, written with quick-xml into one
//! folder so that a user can open the `.sumocfg` in `sumo-gui`:
//! `ring.nod.xml`, `ring.edg.xml` (-> `ring.net.xml` by netconvert),
//! `ring.add.xml` (routes, and on a ring the rerouters), `ring.rou.xml`
//! (types and vehicles) and `<name>.sumocfg`. Ring construction: docs/sumo.md,
//! "Ring construction". A straight road is a line of edges long enough for
//! the whole run.

use crate::sim::{RoadLayout, Sim};
use anyhow::bail;
use std::path::PathBuf;

/// A lap from edge `k` (ring), or the rest of the road from it.
pub(super) fn lap_from(layout: &RoadLayout, k: usize) -> String {
    let n = if layout.ring {
        layout.edges
    } else {
        layout.edges - k
    };
    (0..n)
        .map(|j| format!("e{}", (k + j) % layout.edges))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Who moves a vehicle in SUMO.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Driver {
    /// SUMO's own car-following model (IDM or Krauss) drives it.
    Sumo,
    /// cavsim sets its speed (or position) over TraCI every step.
    Traci,
}

/// What to write besides the network and vehicles.
#[derive(Debug, Clone)]
pub struct Options {
    pub end: f64,
    pub fcd: bool,
    pub emissions: bool,
    /// Digits of SUMO's output files.
    pub precision: u32,
    pub seed: u64,
}

/// The files written, and how they map onto the scenario.
#[derive(Debug, Clone)]
pub struct Written {
    pub dir: PathBuf,
    pub cfg: PathBuf,
    pub layout: RoadLayout,
    pub fcd: Option<PathBuf>,
    pub emissions: Option<PathBuf>,
    /// The emergency deceleration given to each vehicle type (m/s^2).
    pub emergency_decel: Vec<f64>,
}

/// SUMO's default emergency deceleration of a passenger car (m/s^2).
pub const DEFAULT_EMERGENCY_DECEL: f64 = 9.0;

/// Vehicle id in SUMO of cavsim vehicle `i`.
pub fn vid(i: usize) -> String {
    format!("v{i}")
}

/// Where the scenario's road lies in SUMO (`RoadLayout::for_run`, which
/// `cavsim run --format fcd` shares).
pub fn layout_for(sim: &Sim, drivers: &[Driver], opt: &Options) -> anyhow::Result<RoadLayout> {
    if !sim.topology.is_ring() && drivers.first() == Some(&Driver::Sumo) {
        bail!(
            "on a straight road SUMO cannot drive the platoon's head: it must be moved over TraCI"
        );
    }
    Ok(RoadLayout::for_run(
        &sim.topology,
        &sim.x,
        &sim.length,
        sim.dt,
        opt.end,
    ))
}

/// The emergency deceleration of each vehicle: minus its lower acceleration
/// bound when finite, else SUMO's default.
pub fn emergency_decels(sim: &Sim) -> Vec<f64> {
    let pick = |lo: f64| {
        if lo.is_finite() && lo < 0.0 {
            -lo
        } else {
            DEFAULT_EMERGENCY_DECEL
        }
    };
    (0..sim.n).map(|i| pick(sim.bounds(i).0)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_places_and_recovers_positions() {
        let mut l = RoadLayout::new(2090.909090909091);
        assert_eq!(l.edges, 36);
        l.phi = 3.25;
        for k in 0..2000 {
            let x = -(k as f64) * 10.454545454545455 + 0.3;
            let (e, pos) = l.place(x);
            assert!(e < l.edges && (0.0..l.edge_len).contains(&pos));
            let back = l.ring_pos(e, pos);
            assert!(l.diff(back, x.rem_euclid(l.length)).abs() < 1e-9);
        }
        assert_eq!(l.edge_index("e35_0"), Some(35));
        assert_eq!(l.edge_index("e36"), None);
        assert_eq!(l.edge_index(":n1_0"), None);
        // the shorter way round
        assert!((l.diff(1.0, l.length - 1.0) - 2.0).abs() < 1e-12);
        assert_eq!(lap_from(&l, 35).split(' ').next(), Some("e35"));
        assert_eq!(lap_from(&l, 35).split(' ').nth(1), Some("e0"));
    }

    #[test]
    fn small_rings_keep_four_edges() {
        let l = RoadLayout::new(100.0);
        assert_eq!(l.edges, 4);
        assert_eq!(l.edge_len, 25.0);
    }
}
