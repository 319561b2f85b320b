//! The coupled loop of `cavsim sumo couple` (docs/sumo.md): every step,
//! read the states SUMO reports, command the CAVs (and a straight platoon's
//! head) over TraCI, and step SUMO; `mirror` reads the states the same way.

use super::files::{self, Driver};
use super::link::{SimCounts, VehState};
use super::records::Records;
use super::traci::Session;
use crate::model::Model;
use crate::sim::{bound, Delay, History, RoadLayout, VStarFeed};
use anyhow::bail;
use std::time::Instant;

/// Speed mode 0: SUMO enforces none of its checks on a commanded speed.
pub const SPEED_MODE: i32 = 0;

/// What the coupled loop needs, fixed before it starts: the road, the
/// vehicles and who moves them, and the CAVs' laws, bounds, delay and `v*`
/// as cavsim would apply them.
pub(super) struct Plan<'a> {
    sim: &'a crate::sim::Sim,
    layout: &'a RoadLayout,
    ids: Vec<String>,
    cavs: &'a [usize],
    drivers: &'a [Driver],
    /// A straight platoon's head profile, driven over TraCI.
    head: Option<&'a crate::sim::LeaderProfile>,
    law: Vec<Option<Model>>,
    a_lo: f64,
    a_hi: f64,
    delay: Delay,
    v_star: crate::model::VStarSource,
    pub(super) dt: f64,
    pub(super) total: u64,
}

impl<'a> Plan<'a> {
    pub(super) fn new(
        sim: &'a crate::sim::Sim,
        layout: &'a RoadLayout,
        cavs: &'a [usize],
        drivers: &'a [Driver],
        head: Option<&'a crate::sim::LeaderProfile>,
        duration: f64,
    ) -> Plan<'a> {
        let n = sim.n;
        // every CAV of a scenario has the same delay and bounds
        let ((a_lo, a_hi), delay) = match cavs.first() {
            Some(&c) => (sim.bounds(c), sim.delay(c)),
            None => ((f64::NEG_INFINITY, f64::INFINITY), Delay::new(0.0, sim.dt)),
        };
        Plan {
            sim,
            layout,
            ids: (0..n).map(files::vid).collect(),
            cavs,
            drivers,
            head,
            law: (0..n)
                .map(|i| sim.model(i).is_cav().then(|| *sim.model(i)))
                .collect(),
            a_lo,
            a_hi,
            delay,
            v_star: sim.v_star_source(),
            dt: sim.dt,
            total: (duration / sim.dt).round() as u64,
        }
    }

    /// Headways and speed differences of every vehicle from the positions
    /// and speeds SUMO reported (the head of a straight platoon has none).
    fn perceive(&self, x: &[f64], v: &[f64], h: &mut [f64], dv: &mut [f64]) {
        for i in 0..x.len() {
            // who follows whom is the engine's rule (`Sim::leader_of`)
            (h[i], dv[i]) = match self.sim.leader_of(i) {
                None => (f64::INFINITY, 0.0),
                // a lone car on a ring follows itself, a lap ahead
                Some(l) if l == i => (self.layout.length, 0.0),
                Some(l) => (self.layout.headway(x[l], x[i]), v[l] - v[i]),
            };
        }
    }

    /// The speed CAV `i` is commanded: its law on the delayed view, its
    /// safety layer on the present gap (cav.safety) and its bounds with the
    /// engine's NaN fallback (`sim::bound`), one Euler step ahead.
    fn cav_target(&self, i: usize, hist: &History, now: [&[f64]; 3], v_star: f64) -> f64 {
        let ([h, v, dv], sim, dt) = (now, self.sim, self.dt);
        let (hi, vi, dvi) = hist.delayed(i, self.delay);
        let m = self.law[i].as_ref().unwrap();
        let a = m.accel(hi, hi - sim.leader_len(i), vi, dvi, v_star);
        let s_now = h[i] - sim.leader_len(i);
        let a = sim.safety_of(i).cap(a, s_now, v[i], v[i] + dv[i], dt);
        (v[i] + bound(a, self.a_lo, self.a_hi) * dt).max(0.0)
    }
}

/// What the loop has recorded, kept when it fails.
pub(super) struct Progress {
    pub(super) rec: Records,
    /// SUMO's collision and teleport counts, summed over the steps.
    pub(super) counts: (i64, i64),
    pub(super) min_seen: usize,
}

/// The coupled run: insert and subscribe, then every step read the states,
/// command the CAVs (and a straight platoon's head) and step SUMO. Returns
/// the loop's wall time.
pub(super) fn drive(p: &Plan, session: &mut Session, run: &mut Progress) -> anyhow::Result<f64> {
    let (n, dt, ids) = (p.sim.n, p.dt, &p.ids);
    let first = session.insert_and_subscribe(ids)?;
    session.call("subscribing", |l| l.subscribe_simulation())?;
    for i in (0..n).filter(|&i| p.drivers[i] == Driver::Traci) {
        session.call("setting the speed mode", |l| {
            l.set_speed_mode(&ids[i], SPEED_MODE)
        })?;
    }
    let (mut x, mut v) = (vec![0.0; n], vec![0.0; n]);
    let (mut h, mut dv) = (vec![0.0; n], vec![0.0; n]);
    let mut hist: Option<History> = None;
    let mut feed = VStarFeed::new(p.v_star, p.cavs.to_vec(), dt);
    let mut v_star = vec![0.0; n];
    // cavsim's position of a straight platoon's head
    let mut head_x: Option<f64> = None;
    let t0 = Instant::now();
    for k in 0..=p.total {
        let seen = read_states(
            session,
            p.layout,
            ids,
            (k == 0).then_some(&first[..]),
            &mut x,
            &mut v,
        );
        run.min_seen = run.min_seen.min(seen);
        let head_speed = match p.head {
            Some(profile) => Some(place_head(
                p,
                session,
                &first,
                profile,
                k,
                &mut head_x,
                &mut x,
            )?),
            None => None,
        };
        run.rec.t.push(k as f64 * dt);
        run.rec.x.push(x.clone());
        run.rec.v.push(v.clone());
        if seen < n {
            let lost: Vec<&str> = (0..n)
                .filter(|&i| x[i].is_nan())
                .map(|i| ids[i].as_str())
                .collect();
            bail!(
                "at t = {:.2} s SUMO no longer reports {} on the road",
                k as f64 * dt,
                lost.join(", ")
            );
        }
        if k == p.total {
            break;
        }
        p.perceive(&x, &v, &mut h, &mut dv);
        let hist = hist.get_or_insert_with(|| {
            let mut hh = History::new(n, p.delay);
            hh.fill(&h, &v, &dv);
            hh
        });
        hist.push(&h, &v, &dv);
        feed.update(&v, &h, &mut v_star);
        if let Some(v1) = head_speed {
            session.call("setting the head's speed", |l| l.set_speed(&ids[0], v1))?;
        }
        for &i in p.cavs {
            let target = p.cav_target(i, hist, [&h, &v, &dv], v_star[i]);
            session.call("setting a CAV's speed", |l| l.set_speed(&ids[i], target))?;
        }
        session.call(
            &format!("at step {} (t = {:.2} s)", k + 1, k as f64 * dt),
            |l| l.step().map(|_| ()),
        )?;
        let c: SimCounts = session.link.counts();
        run.counts.0 += c.colliding as i64;
        run.counts.1 += c.teleporting as i64;
    }
    Ok(t0.elapsed().as_secs_f64())
}

/// A straight platoon's head: cavsim moves it by the trapezoid rule (exact
/// for its piecewise-linear speed), SUMO by `v' dt`; before the followers
/// plan the step, the head is put where cavsim has it (moveTo on its lane),
/// so that they see cavsim's state. Returns the head's speed for the step.
fn place_head(
    p: &Plan,
    session: &mut Session,
    first: &[VehState],
    profile: &crate::sim::LeaderProfile,
    k: u64,
    head_x: &mut Option<f64>,
    x: &mut [f64],
) -> anyhow::Result<f64> {
    let (layout, dt, id) = (p.layout, p.dt, &p.ids[0]);
    let target = *head_x.get_or_insert(x[0]);
    let err = layout.diff(target, x[0]);
    if err.abs() > 1e-9 {
        let st = match session.link.vehicle(id) {
            Some(st) => st,
            None => first[0].clone(),
        };
        let pos = st.lane_pos + err;
        // a correction that would cross an edge boundary waits one step
        if (0.0..layout.edge_len).contains(&pos) {
            let lane = format!("{}_0", st.road);
            session.call("moving the head", |l| l.move_to(id, &lane, pos))?;
            x[0] = target;
        }
    }
    let v1 = profile.speed((k + 1) as f64 * dt);
    *head_x = Some(target + 0.5 * (profile.speed(k as f64 * dt) + v1) * dt);
    Ok(v1)
}

/// Ring position and speed of every vehicle from the last subscription
/// results (or `first` before any); returns how many were present.
pub(crate) fn read_states(
    s: &Session,
    layout: &RoadLayout,
    ids: &[String],
    first: Option<&[VehState]>,
    x: &mut [f64],
    v: &mut [f64],
) -> usize {
    let mut seen = 0;
    for (i, id) in ids.iter().enumerate() {
        let st = match first {
            Some(f) => Some(f[i].clone()),
            None => s.link.vehicle(id),
        };
        match st.and_then(|st| layout.edge_index(&st.road).map(|e| (e, st))) {
            Some((e, st)) => {
                x[i] = layout.ring_pos(e, st.lane_pos);
                v[i] = st.speed;
                seen += 1;
            }
            None => {
                x[i] = f64::NAN;
                v[i] = f64::NAN;
            }
        }
    }
    seen
}
