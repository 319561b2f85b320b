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

/// The routes vehicles drive, and which one a vehicle on an edge starts on
/// (docs/sumo.md, "Routes"). On a ring, route `j` runs `2M` edges from edge
/// `jM` (wrapping) and a rerouter on edge `jM` gives it to every vehicle
/// entering there, so a vehicle always has at least `M` edges of route ahead
/// (SUMO looks ahead along the route and brakes for its end): `M` is the
/// whole ring when it is shorter than 3 km, else 3 km of edges. The files and
/// SUMO's insertion grow linearly with the ring; one lap from every edge
/// grew as its square. On a straight road one route, the road once.
pub(super) struct Routes {
    edges: usize,
    ring: bool,
    /// Edges from one route's start to the next's (`M`).
    stride: usize,
}

impl Routes {
    pub(super) fn new(layout: &RoadLayout) -> Routes {
        let three_km = (3000.0 / layout.edge_len).ceil() as usize;
        Routes {
            edges: layout.edges,
            ring: layout.ring,
            stride: if layout.ring {
                three_km.clamp(1, layout.edges)
            } else {
                layout.edges
            },
        }
    }

    pub(super) fn count(&self) -> usize {
        self.edges.div_ceil(self.stride)
    }

    /// Route `j`'s id, first edge (where its rerouter sits) and edges.
    pub(super) fn route(&self, j: usize) -> (String, usize, String) {
        let first = j * self.stride;
        let len = if self.ring {
            2 * self.stride
        } else {
            self.edges
        };
        let edges = (0..len)
            .map(|i| format!("e{}", (first + i) % self.edges))
            .collect::<Vec<_>>()
            .join(" ");
        (format!("r{j}"), first, edges)
    }

    /// The route a vehicle on edge `k` departs on, and `k`'s index in it
    /// (`departEdge`).
    pub(super) fn start(&self, k: usize) -> (String, usize) {
        let j = k / self.stride;
        (format!("r{j}"), k - j * self.stride)
    }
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
        // a short ring: one route of two laps
        let r = Routes::new(&l);
        assert_eq!(r.count(), 1);
        let (id, first, edges) = r.route(0);
        let edges: Vec<&str> = edges.split(' ').collect();
        assert_eq!((id.as_str(), first, edges.len()), ("r0", 0, 72));
        assert_eq!((edges[35], edges[36], edges[71]), ("e35", "e0", "e35"));
        assert_eq!(r.start(35), ("r0".to_string(), 35));
    }

    #[test]
    fn long_rings_get_routes_of_three_km_with_a_lap_ahead() {
        // 20,000 vehicles at the Sugiyama density: 3,636 edges of 57.5 m
        let l = RoadLayout::new(209_090.9);
        let r = Routes::new(&l);
        let m = (3000.0 / l.edge_len).ceil() as usize;
        assert_eq!(r.count(), l.edges.div_ceil(m));
        let mut total = 0;
        for j in 0..r.count() {
            let (_, first, edges) = r.route(j);
            let edges: Vec<&str> = edges.split(' ').collect();
            assert_eq!(edges[0], format!("e{first}"));
            total += edges.len();
        }
        // linear: two edges of route per edge of road
        assert!(total <= 2 * (l.edges + m), "{total}");
        // every vehicle departs with at least m edges of its route ahead,
        // and its route's successor starts where the rerouter sits
        for k in 0..l.edges {
            let (id, at) = r.start(k);
            let j: usize = id[1..].parse().unwrap();
            let (_, first, edges) = r.route(j);
            assert_eq!((first + at) % l.edges, k);
            assert!(edges.split(' ').count() - at >= m);
            let next_first = ((j + 1) % r.count()) * m;
            assert!(edges.split(' ').any(|e| e == format!("e{next_first}")));
        }
    }

    #[test]
    fn small_rings_keep_four_edges() {
        let l = RoadLayout::new(100.0);
        assert_eq!(l.edges, 4);
        assert_eq!(l.edge_len, 25.0);
    }
}
