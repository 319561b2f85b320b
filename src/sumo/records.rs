//! Per-step states of a ring run (cavsim's or SUMO's) and what is computed
//! from them: the `summary.json` metrics, RMSEs, CSV and overlay plots.

use crate::report::plot::{self, Series};
use crate::sim::metrics::{Observer, Summary};
use crate::sim::run::drive;
use crate::sim::{road, RoadLayout};
use crate::sim::{Sim, State};
use serde::Serialize;
use std::convert::Infallible;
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
    let mut obs = Observer::new(&sim.state(), warmup);
    let mut rec = Records::default();
    let done: Result<(), Infallible> = drive(sim, (duration, interval), &mut obs, |sim, _, _| {
        rec.push_sim(sim);
        Ok(())
    });
    let Ok(()) = done;
    (obs.finish(&sim.state(), seed, duration), rec)
}

/// The `summary.json` metrics of recorded states, observed exactly as a
/// cavsim run is: each record as a `State` with the road, lengths and kinds
/// of `template` (the scenario's simulation).
pub fn summarize(
    template: &Sim,
    rec: &Records,
    layout: &RoadLayout,
    warmup: f64,
    interval: f64,
    seed: u64,
    duration: f64,
) -> Summary {
    let (n, dt) = (template.n, template.dt);
    let every = ((interval / dt).round() as u64).max(1);
    let base = template.state();
    let mut obs = Observer::new(&base, warmup);
    let (mut h, mut dv) = (vec![0.0; n], vec![0.0; n]);
    let (mut colliding, mut collisions) = (vec![false; n], Vec::new());
    for k in 0..rec.len() {
        let (x, v, t) = (&rec.x[k], &rec.v[k], rec.t[k]);
        for i in 0..n {
            let Some(l) = road::leader(layout.ring, n, i) else {
                // the head of a straight platoon has no leader
                (h[0], dv[0]) = (f64::INFINITY, 0.0);
                continue;
            };
            // a single vehicle on a ring follows itself one lap ahead
            h[i] = if n == 1 {
                layout.length
            } else {
                layout.headway(x[l], x[i])
            };
            dv[i] = v[l] - v[i];
            let log = &mut collisions;
            road::check_collision(base.leader_len[i], &mut colliding[i], log, n, i, h[i], t);
        }
        let (h, dv, collisions) = (&h[..], &dv[..], &collisions[..]);
        let state = State {
            t,
            x,
            v,
            h,
            dv,
            collisions,
            ..base
        };
        obs.every_step(&state);
        if ((t / dt).round() as u64).is_multiple_of(every) {
            obs.sample(&state);
        }
    }
    // the last record's state, or the template's with no records
    let state = match rec.len().checked_sub(1) {
        None => State {
            collisions: &[],
            ..base
        },
        Some(k) => State {
            t: rec.t[k],
            x: &rec.x[k],
            v: &rec.v[k],
            h: &h,
            dv: &dv,
            collisions: &collisions,
            ..base
        },
    };
    obs.finish(&state, seed, duration)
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

/// The record pairs `(k, j)` with `a.t[k]` and `b.t[j]` the same time
/// (to 1e-6 s), in time order: where two runs can be compared.
fn matched<'a>(a: &'a Records, b: &'a Records) -> impl Iterator<Item = (usize, usize)> + 'a {
    let mut j = 0;
    (0..a.len()).filter_map(move |k| {
        while j < b.len() && b.t[j] < a.t[k] - 1e-6 {
            j += 1;
        }
        (j < b.len() && (b.t[j] - a.t[k]).abs() <= 1e-6).then_some((k, j))
    })
}

/// Compare `a` and `b` at the times both recorded (matched to 1e-6 s).
/// Positions are compared along the ring (a lap apart is no difference).
pub fn agreement(a: &Records, b: &Records, layout: &RoadLayout) -> Agreement {
    let n = a.x.first().map_or(0, |x| x.len());
    let mut sv = vec![0.0; n];
    let mut sx = vec![0.0; n];
    let (mut mv, mut mx) = (0.0f64, 0.0f64);
    let mut count = 0usize;
    for (k, j) in matched(a, b) {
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

/// Speeds of a few vehicles from two runs (`a` thick, `b` thin on top), and
/// below them the difference `b - a` at the common times: where the runs
/// agree to far below a line's width the lower panel is what shows it.
/// Lines are thinned to about 600 points.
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
    let mut speeds = Vec::new();
    let mut diffs = Vec::new();
    let pairs: Vec<(usize, usize)> = matched(a.1, b.1).collect();
    let stride = (pairs.len() / 600).max(1);
    for &i in &show {
        for ((name, r), width) in [a, b].into_iter().zip([4, 1]) {
            let stride = (r.len() / 600).max(1);
            let pts = (0..r.len())
                .step_by(stride)
                .filter(|&k| r.v[k][i].is_finite())
                .map(|k| (r.t[k], r.v[k][i]))
                .collect();
            let mut s = Series::new(format!("{name}, vehicle {i}"), pts);
            s.width = width;
            speeds.push(s);
        }
        let d = pairs
            .iter()
            .step_by(stride)
            .map(|&(k, j)| (a.1.t[k], b.1.v[j][i] - a.1.v[k][i]))
            .filter(|p| p.1.is_finite())
            .collect();
        let mut s = Series::new(format!("vehicle {i}"), d);
        s.width = 2;
        diffs.push(s);
    }
    let dlabel = format!("speed difference {} - {} (m/s)", b.0, a.0);
    plot::panels(
        path,
        "time t (s)",
        &[
            (title, "speed v (m/s)", speeds),
            ("Difference", dlabel.as_str(), diffs),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn records(t: &[f64], v: impl Fn(f64) -> f64) -> Records {
        Records {
            t: t.to_vec(),
            x: t.iter().map(|_| vec![0.0; 2]).collect(),
            v: t.iter().map(|&t| vec![v(t), 2.0 * v(t)]).collect(),
        }
    }

    #[test]
    fn overlay_shows_the_difference_at_the_common_times() {
        // b is a shifted by 1e-9 m/s and recorded at every other time only
        let a = records(&[0.0, 0.1, 0.2, 0.3, 0.4], |t| 5.0 + t);
        let b = records(&[0.0, 0.2, 0.4], |t| 5.0 + t + 1e-9);
        let pairs: Vec<_> = matched(&a, &b).collect();
        assert_eq!(pairs, [(0, 0), (2, 1), (4, 2)]);
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("o.svg");
        overlay_plot(&path, "t", ("cavsim", &a), ("SUMO", &b)).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(
            svg.contains("speed difference SUMO - cavsim (m/s)"),
            "{svg}"
        );
        // the difference panel's axis resolves the 1e-9 offset
        assert!(svg.contains("e-9") || svg.contains("0.000000001"), "{svg}");
    }
}
