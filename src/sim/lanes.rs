//! SUMO's view of the road, for `--sumo-compat` only: which vehicles a SUMO
//! driver reacts to. Measured against SUMO 1.15 and 1.28 (results/sumo.md,
//! "lane look-ahead"); the normal engine never uses it.
//!
//! A SUMO vehicle does not react to its leader alone. It walks its route lane
//! by lane, from its own lane on, and on each lane it reacts to the *rear-most*
//! vehicle that has a part on that lane (its own lane: the vehicle ahead, if its
//! rear is still on it); the car-following law is applied to each of them, with
//! the bumper gap to that vehicle's rear and that vehicle's speed, and the
//! lowest speed wins. The lane after the own one is always looked at; further
//! lanes while the distance seen (to the end of the lane just looked at) is at
//! most `maxV dt + brakeGap(maxV)` (`maxV = min(v + a dt, v0)`, `brakeGap` the
//! Euler braking distance at `b` plus `maxV T`), or the lanes after the own one
//! sum to at most five vehicle lengths, and the speed so far is above
//! `1e-4 dt`; never past the route's end. A vehicle with nothing in view drives
//! the free-road law. Then a speed of at most `1e-4 dt` m/s becomes 0.
//!
//! Behind a fast leader a slow vehicle further ahead can therefore bind (a
//! stop-and-go wave with small desired time gaps), and a leader further away
//! than the view is not seen at all.

use super::{bound, road, Kind, RoadLayout};
use crate::model::{brake_gap_euler, Model, SafeSpeed};

/// The state one step's look-ahead reads (slices of the engine's arrays).
pub(super) struct ViewIn<'b> {
    pub x: &'b [f64],
    pub v: &'b [f64],
    pub h: &'b [f64],
    pub dv: &'b [f64],
    pub model: &'b [Model],
    pub a_lo: &'b [f64],
    pub a_hi: &'b [f64],
    pub leader_len: &'b [f64],
    /// Each vehicle's safety rule, which the laws have already passed.
    pub safety: &'b [SafeSpeed],
    pub dt: f64,
    /// The laws' accelerations, replaced by SUMO's.
    pub a: &'b mut [f64],
}

/// Gap that stands for "nothing ahead" (m): SUMO's free-road IDM uses 1e6.
const FREE_GAP: f64 = 1e6;

/// SUMO's lanes are the layout's edges (one lane each).
impl RoadLayout {
    /// Replace the law's acceleration `a[i]` of every SUMO-driven vehicle
    /// (human, IDM) by the one SUMO's look-ahead gives, from the current state.
    #[inline(never)]
    pub(super) fn constrain(&self, p: ViewIn<'_>, length: &[f64], kind: &[Kind], first: usize) {
        let n = p.x.len();
        let dt = p.dt;
        let eps_speed = 1e-4 * dt;
        for i in first..n {
            if kind[i] != Kind::Hdv {
                continue;
            }
            let Model::Idm(m) = p.model[i] else { continue };
            let vi = p.v[i];
            let (e, pos) = self.place(p.x[i]);
            let seen0 = self.edge_len - pos;
            let lanes_ahead = if self.ring {
                self.edges - 1
            } else {
                self.edges - 1 - e
            };
            let vmax = (vi + m.a * dt).min(m.v0);
            // SUMO's `brakeGap`: the Euler braking distance plus `maxV T`
            let dist = vmax * dt + (brake_gap_euler(vmax, m.b, dt) + vmax * m.t);
            let look_min = 5.0 * length[i];
            // the walk ahead: vehicle j at front distance d from i's front
            let leader = |j: usize| road::leader(self.ring, n, j);
            // speeds relative to i by the speed differences of the current
            // state (a straight road's head has already moved on in `v`)
            let mut j = leader(i);
            let mut d = p.h[i];
            let mut rel = p.dv[i];
            let mut best = f64::INFINITY;
            'lanes: for k in 0..=lanes_ahead {
                let start = if k == 0 {
                    0.0
                } else {
                    seen0 + (k - 1) as f64 * self.edge_len
                };
                let end = seen0 + k as f64 * self.edge_len;
                // the first vehicle whose front is past the lane's start
                let jj = loop {
                    match j {
                        Some(jj) if jj != i && d <= start => {
                            d += p.h[jj];
                            rel += p.dv[jj];
                            j = leader(jj);
                        }
                        Some(jj) if jj != i => break jj,
                        _ => break 'lanes,
                    }
                };
                let back = d - length[jj];
                if back < end {
                    let acc = m.accel(back, vi, rel);
                    best = best.min(acc);
                }
                let planned = (vi + best * dt).max(0.0);
                if k >= 1
                    && (k as f64) * self.edge_len > look_min
                    && (end > dist || planned <= eps_speed)
                {
                    break;
                }
            }
            if best == f64::INFINITY {
                best = m.accel(FREE_GAP, vi, 0.0);
            }
            let mut a = bound(best, p.a_lo[i], p.a_hi[i]);
            if vi + a * dt <= eps_speed {
                // SUMO does not start or keep creeping below this speed
                a = -vi / dt;
                if vi + a * dt > 0.0 {
                    a = a.next_down();
                }
            }
            p.a[i] = a;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Idm, VStarSource};
    use crate::sim::{Sim, Topology, UpdateRule, VehicleSpec};

    fn idm(t: f64, a: f64) -> Idm {
        Idm {
            v0: 30.0,
            t,
            a,
            b: 1.5,
            s0: 2.0,
            delta: 4.0,
        }
    }

    /// Vehicles on a ring at `(x, v)`, vehicle `i` behind `i - 1`.
    fn ring(length: f64, state: &[(f64, f64)], law: Idm) -> Sim {
        let specs = state
            .iter()
            .map(|&(x0, v0)| VehicleSpec {
                kind: Kind::Hdv,
                model: Model::Idm(law),
                tau: 0.0,
                length: 5.0,
                accel_min: -9.0,
                accel_max: f64::INFINITY,
                x0,
                v0,
            })
            .collect();
        Sim::new(
            Topology::Ring { length },
            specs,
            0.1,
            UpdateRule::Euler,
            VStarSource::MeanSpeed,
        )
    }

    fn view(length: f64, edges: usize) -> RoadLayout {
        RoadLayout {
            ring: true,
            length,
            edges,
            edge_len: length / edges as f64,
            phi: 0.0,
        }
    }

    #[test]
    fn euler_brake_gap_sums_the_steps() {
        // 1 m/s braking at 1.5 m/s^2 in steps of 0.1 s: speeds 0.85, 0.7, ...,
        // 0.1 over 6 steps, plus v T
        let direct: f64 = (1..=6).map(|k| (1.0 - 0.15 * k as f64) * 0.1).sum();
        assert!((brake_gap_euler(1.0, 1.5, 0.1) + 0.5 * 1.0 - (direct + 0.5)).abs() < 1e-12);
    }

    #[test]
    fn only_the_rear_most_car_of_a_lane_within_view_counts() {
        // 4 lanes of 100 m. Vehicle 2 at 90 m, 8 m/s; its leader 1 at 110 m,
        // 12 m/s (rear at 105 m, lane 1); vehicle 0 stopped at 190 m, also on
        // lane 1 but not its rear-most car. The view (27 m at 8 m/s) ends
        // with lane 1, so vehicle 0 is not seen although it would bind.
        let law = idm(0.6, 0.8);
        let mut s = ring(400.0, &[(190.0, 0.0), (110.0, 12.0), (90.0, 8.0)], law);
        s.set_lane_view(Some(view(400.0, 4)));
        let to_leader = law.accel(15.0, 8.0, 4.0);
        let to_stopped = law.accel(95.0, 8.0, -8.0);
        assert!(to_stopped < to_leader);
        s.step();
        assert_eq!(s.a[2], to_leader);
    }

    #[test]
    fn the_view_reaches_further_at_speed() {
        // vehicle 2 at 95 m (5 m before its lane's end) at 20 m/s: the view
        // is about 147 m, so lane 2 (from 105 m ahead) is seen, and the
        // stopped vehicle 0 at 260 m, its rear-most car, binds behind the
        // leader 1 at 150 m driving 25 m/s
        let law = idm(0.6, 0.8);
        let st = [(260.0, 0.0), (150.0, 25.0), (95.0, 20.0)];
        let to_leader = law.accel(50.0, 20.0, 5.0);
        let to_stopped = law.accel(160.0, 20.0, -20.0);
        assert!(to_stopped < to_leader);
        let mut s = ring(400.0, &st, law);
        s.set_lane_view(Some(view(400.0, 4)));
        s.step();
        assert_eq!(s.a[2], to_stopped);
        // without the view only the leader counts
        let mut s = ring(400.0, &st, law);
        s.step();
        assert_eq!(s.a[2], to_leader);
    }

    #[test]
    fn short_lanes_are_looked_past_for_five_car_lengths() {
        // lanes of 20 m. Vehicle 2 at 55 m (5 m before its lane's end) at
        // 3 m/s: its view is 5.2 m, but one lane after its own (20 m) is less
        // than five car lengths, so the next lane is looked at too. Its leader
        // 1 at 72 m (rear on the next lane) drives 14 m/s; vehicle 0 stopped
        // at 90 m is the rear-most car of the lane after, and binds.
        let law = idm(0.6, 0.8);
        let st = [(90.0, 0.0), (72.0, 14.0), (55.0, 3.0)];
        let to_leader = law.accel(12.0, 3.0, 11.0);
        let to_stopped = law.accel(30.0, 3.0, -3.0);
        assert!(to_stopped < to_leader);
        let mut s = ring(200.0, &st, law);
        s.set_lane_view(Some(view(200.0, 10)));
        s.step();
        assert_eq!(s.a[2], to_stopped);
    }

    #[test]
    fn a_leader_out_of_view_leaves_the_free_road() {
        // 4 lanes of 100 m; vehicle 1 at 10 m at 5 m/s, its leader 0 at 250 m
        // (lane 2; lane 1 empty): lane 1 ends 190 m ahead, beyond the view
        let law = idm(1.0, 1.0);
        let mut s = ring(400.0, &[(250.0, 5.0), (10.0, 5.0)], law);
        s.set_lane_view(Some(view(400.0, 4)));
        s.step();
        assert_eq!(s.a[1], law.accel(FREE_GAP, 5.0, 0.0));
        let mut s = ring(400.0, &[(250.0, 5.0), (10.0, 5.0)], law);
        s.step();
        assert!(s.a[1] < law.accel(FREE_GAP, 5.0, 0.0) - 5e-4);
    }

    #[test]
    fn no_creeping_below_the_speed_threshold() {
        // stopped 2.00005 m behind a stopped car: the IDM gives
        // a (1 - (2/2.00005)^2) dt = 5e-6 m/s, which SUMO keeps at 0
        let law = idm(1.0, 1.0);
        let st = [(50.0, 0.0), (50.0 - 5.0 - 2.00005, 0.0)];
        let mut s = ring(400.0, &st, law);
        s.set_lane_view(Some(view(400.0, 4)));
        s.step();
        assert_eq!(s.v[1], 0.0);
        let mut s = ring(400.0, &st, law);
        s.step();
        assert!(s.v[1] > 4e-6);
    }
}
