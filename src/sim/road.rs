//! The road, defined once: who follows whom, where a collision begins, and
//! how the road is cut into edges for SUMO (docs/architecture.md, "The
//! road"). The engine, the scenario's placement, the CAVs' `v*`, SUMO's
//! look-ahead, `sumo couple` and the SUMO writers all read it here.
//!
//! Vehicle `i` follows vehicle `i - 1`. On a ring vehicle 0 follows vehicle
//! `n - 1`; on a straight road vehicle 0 is the head and drives its profile.
//! The engine keeps positions unwrapped (the ring's seam adds its length
//! once, at vehicle 0), so its headways are plain differences; positions
//! read back from SUMO are reduced onto `[0, L)` and take
//! [`RoadLayout::headway`].

use super::LeaderProfile;
use serde::Serialize;

/// A closed ring of `length` m, or a straight road behind a head that
/// drives `leader`.
#[derive(Debug, Clone, PartialEq)]
pub enum Topology {
    Ring { length: f64 },
    Straight { leader: LeaderProfile },
}

impl Topology {
    pub fn is_ring(&self) -> bool {
        matches!(self, Topology::Ring { .. })
    }
}

/// The vehicle that `i` of `n` follows: `i - 1`; vehicle 0 follows the last
/// on a ring and nobody on a straight road.
#[inline(always)]
pub fn leader(ring: bool, n: usize, i: usize) -> Option<usize> {
    match i {
        0 if ring => Some(n - 1),
        0 => None,
        _ => Some(i - 1),
    }
}

/// A vehicle whose headway fell below its leader's length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Collision {
    pub t: f64,
    pub follower: usize,
    pub leader: usize,
}

/// Record a collision when vehicle `i`'s headway first falls below its
/// leader's length `leader_len` (one event per overlap, not per step).
#[inline(always)]
pub fn check_collision(
    leader_len: f64,
    in_collision: &mut [bool],
    collisions: &mut Vec<Collision>,
    n: usize,
    i: usize,
    h: f64,
    t: f64,
) {
    let hit = h < leader_len;
    if hit != in_collision[i] {
        if hit {
            // only vehicles with a leader are checked (never a straight
            // road's head), so the ring's rule names it
            let leader = leader(true, n, i).unwrap_or(0);
            collisions.push(Collision {
                t,
                follower: i,
                leader,
            });
        }
        in_collision[i] = hit;
    }
}

/// How the road is cut into edges and where cavsim's coordinate 0 lies on
/// it.
#[derive(Debug, Clone)]
pub struct RoadLayout {
    /// A closed ring (positions wrap), else a straight road.
    pub ring: bool,
    pub length: f64,
    pub edges: usize,
    pub edge_len: f64,
    /// cavsim position `x` sits at SUMO ring coordinate `x + phi`.
    pub phi: f64,
}

impl RoadLayout {
    /// About 57 m per edge and at least 4 edges: SUMO's cost grows with the
    /// number of vehicles per lane (docs/sumo.md, "SUMO's cost per vehicle per lane").
    pub fn new(length: f64) -> RoadLayout {
        let edges = ((length / 57.5).round() as usize).max(4);
        RoadLayout {
            ring: true,
            length,
            edges,
            edge_len: length / edges as f64,
            phi: 0.0,
        }
    }

    /// A straight road of `length` m in edges of about 500 m; cavsim
    /// position `x` is at `x + phi` along it.
    pub fn straight(length: f64, phi: f64) -> RoadLayout {
        let edges = ((length / 500.0).ceil() as usize).max(1);
        RoadLayout {
            ring: false,
            length,
            edges,
            edge_len: length / edges as f64,
            phi,
        }
    }

    /// Edge index and front-bumper lane position of cavsim position `x`.
    pub fn place(&self, x: f64) -> (usize, f64) {
        let s = if self.ring {
            (x + self.phi).rem_euclid(self.length)
        } else {
            x + self.phi
        };
        let k = ((s / self.edge_len).floor() as usize).min(self.edges - 1);
        (k, s - k as f64 * self.edge_len)
    }

    /// cavsim position (on a ring reduced onto `[0, L)`) of a vehicle at
    /// `pos` on edge `e<k>`.
    pub fn ring_pos(&self, edge: usize, pos: f64) -> f64 {
        let x = edge as f64 * self.edge_len + pos - self.phi;
        if self.ring {
            x.rem_euclid(self.length)
        } else {
            x
        }
    }

    /// The edge index of a road id `e<k>` (or a lane id `e<k>_0`).
    pub fn edge_index(&self, road: &str) -> Option<usize> {
        let rest = road.strip_prefix('e')?;
        let num = rest.split('_').next()?;
        num.parse::<usize>().ok().filter(|&k| k < self.edges)
    }

    /// Signed difference `a - b` of two positions; on a ring the shorter
    /// way round, in `[-L/2, L/2)`.
    pub fn diff(&self, a: f64, b: f64) -> f64 {
        if self.ring {
            (a - b + 0.5 * self.length).rem_euclid(self.length) - 0.5 * self.length
        } else {
            a - b
        }
    }

    /// Headway (front to front) of a vehicle at `x` behind a leader at `lead`.
    pub fn headway(&self, lead: f64, x: f64) -> f64 {
        if self.ring {
            self.diff(lead, x).rem_euclid(self.length)
        } else {
            lead - x
        }
    }
}
