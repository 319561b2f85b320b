//! Per-step states of a ring run (cavsim's or SUMO's) and what is computed
//! from them: the `summary.json` metrics, RMSEs, CSV and overlay plots.

use crate::report::plot::{self, Series};
use crate::sim::metrics::{Observer, Summary};
use crate::sim::Sim;
use crate::sim::{road, RoadLayout};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// States at times `t[k]`: ring positions on `[0, L)` and speeds,
/// `[record][vehicle]`.
#[derive(Debug, Clone, Default)]
pub struct Records {
    pub t: Vec<f64>,
    pub x: Vec<Vec<f64>>,
    pub v: Vec<Vec<f64>>,
}

impl Records {
    pub fn push_sim(&mut self, sim: &Sim) {
        self.t.push(sim.t);
        self.x.push((0..sim.n).map(|i| sim.position(i)).collect());
        self.v.push(sim.v.clone());
    }

    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// `t,id,x,v` for every record.
    pub fn csv(&self) -> String {
        let mut s = String::with_capacity(self.len() * self.x.first().map_or(0, |x| x.len()) * 32);
        s.push_str("t,id,x,v\n");
        for k in 0..self.len() {
            for i in 0..self.x[k].len() {
                let _ = writeln!(
                    s,
                    "{:.3},{},{:.9},{:.9}",
                    self.t[k], i, self.x[k][i], self.v[k][i]
                );
            }
        }
        s
    }
}

/// Step a cavsim run to `duration`, recording every step; returns its
/// summary (speed statistics sampled every `interval`, as `cavsim run`).
pub fn run_cavsim(
    sim: &mut Sim,
    duration: f64,
    warmup: f64,
    interval: f64,
    seed: u64,
) -> (Summary, Records) {
    let total = (duration / sim.dt).round() as u64;
    let every = ((interval / sim.dt).round() as u64).max(1);
    let mut obs = Observer::new(sim, warmup);
    let mut rec = Records::default();
    obs.every_step(sim);
    obs.sample(sim);
    rec.push_sim(sim);
    for k in 1..=total {
        sim.step();
        obs.every_step(sim);
        if k.is_multiple_of(every) {
            obs.sample(sim);
        }
        rec.push_sim(sim);
    }
    (obs.finish(sim, seed, duration), rec)
}

/// The `summary.json` metrics of recorded states, computed by loading them
/// into `template` (the scenario's simulation, for lengths and topology)
/// and observing them exactly as a cavsim run is observed.
pub fn summarize(
    template: &mut Sim,
    rec: &Records,
    layout: &RoadLayout,
    warmup: f64,
    interval: f64,
    seed: u64,
    duration: f64,
) -> Summary {
    let n = template.n;
    let dt = template.dt;
    let every = ((interval / dt).round() as u64).max(1);
    template.collisions.clear();
    let mut obs = Observer::new(template, warmup);
    let mut colliding = vec![false; n];
    let leader_len: Vec<f64> = (0..n).map(|i| template.leader_len(i)).collect();
    for k in 0..rec.len() {
        let sim = &mut *template;
        sim.t = rec.t[k];
        sim.x.copy_from_slice(&rec.x[k]);
        sim.v.copy_from_slice(&rec.v[k]);
        #[allow(clippy::needless_range_loop)]
        for i in 0..n {
            let Some(l) = road::leader(layout.ring, n, i) else {
                // the head of a straight platoon has no leader
                sim.h[0] = f64::INFINITY;
                sim.dv[0] = 0.0;
                continue;
            };
            let h = layout.headway(sim.x[l], sim.x[i]);
            // a single vehicle on a ring follows itself one lap ahead
            sim.h[i] = if n == 1 { layout.length } else { h };
            sim.dv[i] = sim.v[l] - sim.v[i];
            let log = &mut sim.collisions;
            road::check_collision(&leader_len, &mut colliding, log, n, i, sim.h[i], sim.t);
        }
        obs.every_step(sim);
        let step = (rec.t[k] / dt).round() as u64;
        if step.is_multiple_of(every) {
            obs.sample(sim);
        }
    }
    obs.finish(template, seed, duration)
}

/// Agreement of two runs over all vehicles and common times.
#[derive(Debug, Clone, Serialize)]
pub struct Agreement {
    pub records: usize,
    pub speed_rmse: f64,
    pub position_rmse: f64,
    pub speed_max_abs: f64,
    pub position_max_abs: f64,
    pub per_vehicle: Vec<VehicleAgreement>,
}

#[derive(Debug, Clone, Serialize)]
pub struct VehicleAgreement {
    pub id: usize,
    pub speed_rmse: f64,
    pub position_rmse: f64,
}

/// Compare `a` and `b` at the times both recorded (matched to 1e-6 s).
/// Positions are compared along the ring (a lap apart is no difference).
pub fn agreement(a: &Records, b: &Records, layout: &RoadLayout) -> Agreement {
    let n = a.x.first().map_or(0, |x| x.len());
    let mut sv = vec![0.0; n];
    let mut sx = vec![0.0; n];
    let (mut mv, mut mx) = (0.0f64, 0.0f64);
    let mut count = 0usize;
    let mut j = 0;
    for k in 0..a.len() {
        while j < b.len() && b.t[j] < a.t[k] - 1e-6 {
            j += 1;
        }
        if j >= b.len() || (b.t[j] - a.t[k]).abs() > 1e-6 {
            continue;
        }
        for i in 0..n {
            let dv = a.v[k][i] - b.v[j][i];
            let dx = layout.diff(a.x[k][i], b.x[j][i]);
            let (dv, dx) = if dv.is_finite() && dx.is_finite() {
                (dv, dx)
            } else {
                // a vehicle missing on one side counts as a large error
                (f64::INFINITY, f64::INFINITY)
            };
            sv[i] += dv * dv;
            sx[i] += dx * dx;
            mv = mv.max(dv.abs());
            mx = mx.max(dx.abs());
        }
        count += 1;
    }
    let c = count.max(1) as f64;
    let per_vehicle = (0..n)
        .map(|i| VehicleAgreement {
            id: i,
            speed_rmse: (sv[i] / c).sqrt(),
            position_rmse: (sx[i] / c).sqrt(),
        })
        .collect();
    let all = (c * n.max(1) as f64).max(1.0);
    Agreement {
        records: count,
        speed_rmse: (sv.iter().sum::<f64>() / all).sqrt(),
        position_rmse: (sx.iter().sum::<f64>() / all).sqrt(),
        speed_max_abs: mv,
        position_max_abs: mx,
        per_vehicle,
    }
}

/// Speeds of a few vehicles from two runs in one plot (`a` solid, `b`
/// marked by its label), thinned to about 600 points per line.
pub fn overlay_plot(
    path: &Path,
    title: &str,
    a: (&str, &Records),
    b: (&str, &Records),
) -> anyhow::Result<()> {
    let n = a.1.x.first().map_or(0, |x| x.len());
    let show: Vec<usize> = if n <= 3 {
        (0..n).collect()
    } else {
        vec![0, n / 3, 2 * n / 3]
    };
    let mut series = Vec::new();
    for &i in &show {
        for (name, r) in [a, b] {
            let stride = (r.len() / 600).max(1);
            let pts = (0..r.len())
                .step_by(stride)
                .filter(|&k| r.v[k][i].is_finite())
                .map(|k| (r.t[k], r.v[k][i]))
                .collect();
            series.push(Series::new(format!("{name} v{i}"), pts));
        }
    }
    plot::lines(path, title, "time (s)", "speed (m/s)", &series)
}
