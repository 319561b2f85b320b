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

/// Vehicle `i >= 1`'s headway `x[i-1] - x[i]` and speed difference
/// `v[i-1] - v[i]` to its leader `i - 1` (the ring's seam, vehicle 0, is the
/// step's own: `close_ring`).
#[inline(always)]
pub fn sense(x: &[f64], v: &[f64], i: usize) -> (f64, f64) {
    (x[i - 1] - x[i], v[i - 1] - v[i])
}

/// A vehicle whose headway fell below its leader's length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Collision {
    pub t: f64,
    pub follower: usize,
    pub leader: usize,
}

/// Record a collision when vehicle `i`'s headway first falls below its
/// leader's length `leader_len` (one event per overlap, not per step;
/// `was`: whether it overlapped at its last check).
#[inline(always)]
pub fn check_collision(
    leader_len: f64,
    was: &mut bool,
    collisions: &mut Vec<Collision>,
    n: usize,
    i: usize,
    h: f64,
    t: f64,
) {
    let hit = h < leader_len;
    if hit != *was {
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
        *was = hit;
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

    /// The layout of a run's road in SUMO, from its initial positions
    /// `x0`, lengths and steps to `end`: a ring of about 57 m edges with
    /// every front bumper clear of an edge start, or a straight road long
    /// enough for the head's whole run. `sumo` writes its network by it and
    /// `cavsim run --format fcd` its coordinates.
    pub fn for_run(
        topology: &Topology,
        x0: &[f64],
        lengths: &[f64],
        dt: f64,
        end: f64,
    ) -> RoadLayout {
        let lmax = lengths.iter().cloned().fold(0.0f64, f64::max);
        match topology {
            Topology::Ring { length } => {
                let mut layout = RoadLayout::new(*length);
                // keep every front bumper clear of an edge start, where SUMO
                // would put the rear of a just-inserted car on the previous edge
                layout.phi = layout.clear_phi(x0, lmax);
                layout
            }
            Topology::Straight { leader } => {
                // the last car's rear at 10 m; the head's distance over the
                // run (its profile integrated) plus room
                let xmin = x0.iter().cloned().fold(f64::INFINITY, f64::min);
                let phi = 10.0 + lmax - xmin;
                let steps = (end / dt).ceil() as u64;
                let travel: f64 = (0..=steps).map(|k| leader.speed(k as f64 * dt) * dt).sum();
                let xmax = x0.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                RoadLayout::straight(phi + xmax + travel + 200.0, phi)
            }
        }
    }

    /// An offset that keeps every front at least one car length past the
    /// start of its edge, when there is one (else the best found).
    fn clear_phi(&self, x0: &[f64], lmax: f64) -> f64 {
        let mut best = (f64::NEG_INFINITY, 0.0);
        let tries = 400;
        for j in 0..tries {
            let phi = self.edge_len * j as f64 / tries as f64;
            let l = RoadLayout {
                phi,
                ..self.clone()
            };
            let worst = x0
                .iter()
                .map(|&x| l.place(x).1)
                .fold(f64::INFINITY, f64::min);
            if worst > lmax + 0.1 {
                return phi;
            }
            if worst > best.0 {
                best = (worst, phi);
            }
        }
        best.1
    }

    /// Points of each edge's shape in the network cavsim writes for SUMO
    /// (`ring.edg.xml`): the edge runs from `point(k)` to `point(k + 1)`
    /// through `point(k + j / SHAPE_POINTS)`.
    pub const SHAPE_POINTS: usize = 16;

    /// The point `u` edges along the road in the coordinates of the node
    /// and edge files: on a ring the circle of circumference `length` about
    /// the origin, counter-clockwise from the positive x axis; straight, the
    /// x axis from 0.
    pub fn point(&self, u: f64) -> (f64, f64) {
        if self.ring {
            let r = self.length / (2.0 * std::f64::consts::PI);
            let a = 2.0 * std::f64::consts::PI * u / self.edges as f64;
            (r * a.cos(), r * a.sin())
        } else {
            (u * self.edge_len, 0.0)
        }
    }

    /// The lanes netconvert builds from the network cavsim writes.
    pub fn lane_shapes(&self) -> LaneShapes {
        LaneShapes::new(self)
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

/// SUMO's lane `e<k>_0` of each edge as netconvert builds it from the edge
/// shapes cavsim writes (`RoadLayout::point`): the polyline moved half a
/// default lane width (3.2 m) to the right, each inner vertex along its
/// bisector and each end square to its segment, in the network's
/// coordinates (netconvert shifts the shapes' smallest coordinate to 0). A
/// lane position maps to the same fraction of the polyline's length, as in
/// SUMO.
pub struct LaneShapes {
    layout: RoadLayout,
    lanes: Vec<Lane>,
}

/// One lane's vertices and the length along it to each.
type Lane = (Vec<(f64, f64)>, Vec<f64>);

impl LaneShapes {
    const HALF_LANE: f64 = 1.6;

    fn new(layout: &RoadLayout) -> LaneShapes {
        let m = RoadLayout::SHAPE_POINTS;
        let shift = if layout.ring {
            layout.length / (2.0 * std::f64::consts::PI)
        } else {
            0.0
        };
        let lanes = (0..layout.edges)
            .map(|k| {
                let p: Vec<(f64, f64)> = (0..=m)
                    .map(|j| layout.point(k as f64 + j as f64 / m as f64))
                    .collect();
                // right-hand unit normal of each segment
                let normal: Vec<(f64, f64)> = p
                    .windows(2)
                    .map(|w| {
                        let (dx, dy) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
                        let len = dx.hypot(dy);
                        (dy / len, -dx / len)
                    })
                    .collect();
                let v: Vec<(f64, f64)> = (0..=m)
                    .map(|j| {
                        let (a, b) = (normal[j.saturating_sub(1)], normal[j.min(m - 1)]);
                        // the miter of two unit normals: (a + b) / (1 + a.b)
                        let c = 1.0 + a.0 * b.0 + a.1 * b.1;
                        let o = Self::HALF_LANE / c;
                        (
                            p[j].0 + (a.0 + b.0) * o + shift,
                            p[j].1 + (a.1 + b.1) * o + shift,
                        )
                    })
                    .collect();
                let mut at = vec![0.0];
                for w in v.windows(2) {
                    let d = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
                    at.push(at.last().unwrap() + d);
                }
                (v, at)
            })
            .collect();
        LaneShapes {
            layout: layout.clone(),
            lanes,
        }
    }

    /// The point at `pos` of edge `k`'s lane (beyond its ends: on the
    /// first or last segment, extended).
    pub fn xy(&self, k: usize, pos: f64) -> (f64, f64) {
        let (v, at) = &self.lanes[k];
        let total = at[at.len() - 1];
        let d = pos / self.layout.edge_len * total;
        let j = at[1..at.len() - 1].partition_point(|&a| a <= d);
        let t = (d - at[j]) / (at[j + 1] - at[j]);
        let (p, q) = (v[j], v[j + 1]);
        (p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1))
    }

    /// A vehicle at cavsim position `x` of length `len` as SUMO's FCD
    /// gives it: its front's coordinates and its heading (degrees clockwise
    /// from north, from its rear to its front, as SUMO measures it).
    pub fn pose(&self, x: f64, len: f64) -> (f64, f64, f64) {
        let (k, pos) = self.layout.place(x);
        let (fx, fy) = self.xy(k, pos);
        let (kb, pb) = self.layout.place(x - len);
        let (bx, by) = self.xy(kb, pb);
        let angle = (90.0 - (fy - by).atan2(fx - bx).to_degrees()).rem_euclid(360.0);
        (fx, fy, angle)
    }
}
