//! Run-level measures, collected outside the stepping loop.

use super::extremes::{Extremes, Watch};
pub use super::extremes::{MIN_CLOSING_SPEED, STOP_SPEED};
use super::modes::{ring_modes, MODES};
use super::{State, Topology};
use serde::Serialize;

/// Speed standard deviation above which a ring is said to carry a jam
/// wave whose speed is then estimated (m/s).
pub const JAM_SPEED_STD: f64 = 0.5;

/// What `summary.json` reports about a run (README, "Outputs").
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    pub seed: u64,
    pub vehicles: usize,
    pub cavs: usize,
    pub duration: f64,
    pub warmup: f64,
    pub dt: f64,
    pub mean_speed: f64,
    pub speed_std: f64,
    pub min_speed: f64,
    pub max_speed: f64,
    pub min_headway: f64,
    /// Minimum time to collision over closing pairs (s); null if no pair closed.
    pub min_ttc: Option<f64>,
    pub collisions: usize,
    /// Whether a human ever overlapped its leader (a collision whose
    /// follower is human-driven): such a run is not a valid study of
    /// human traffic.
    pub humans_overlap: bool,
    pub stops: usize,
    pub amplification: Option<f64>,
    pub wave_speed_kmh: Option<f64>,
    /// Flow past a fixed point (veh/h): density times mean speed.
    pub flow_veh_h: f64,
    /// Straight road: each vehicle's speed standard deviation over the
    /// sampled times (m/s), head (position 0) first; null on a ring or
    /// without a sample after warm-up.
    pub std_along_platoon: Option<Vec<f64>>,
}

/// Accumulates the measures after warm-up.
pub struct Observer {
    warmup: f64,
    count: u64,
    sum_v: f64,
    sum_v2: f64,
    min_v: f64,
    max_v: f64,
    /// What every step adds to.
    extremes: Extremes,
    /// Chunks the per-step measures are split into (`set_threads`).
    threads: usize,
    /// The jam wave's fit, fed each sample's first `MODES` spatial Fourier
    /// modes of the speed field on a ring (bounded memory however long the
    /// run).
    wave: [ModeFit; MODES],
    first_obs: bool,
    /// Straight road: per vehicle, the sums of `v - shift` and its square
    /// over the samples, shifted by the first sampled speed so that a
    /// nearly constant speed keeps its small variance.
    per_vehicle: Option<PerVehicle>,
}

/// Sums behind each vehicle's speed variance (a ring leaves them off).
struct PerVehicle {
    samples: u64,
    shift: Vec<f64>,
    sum: Vec<f64>,
    sum2: Vec<f64>,
}

impl PerVehicle {
    fn new(n: usize) -> PerVehicle {
        PerVehicle {
            samples: 0,
            shift: vec![0.0; n],
            sum: vec![0.0; n],
            sum2: vec![0.0; n],
        }
    }

    fn add(&mut self, v: &[f64]) {
        if self.samples == 0 {
            self.shift.copy_from_slice(v);
        }
        self.samples += 1;
        for (i, &vi) in v.iter().enumerate() {
            let d = vi - self.shift[i];
            self.sum[i] += d;
            self.sum2[i] += d * d;
        }
    }

    /// Population standard deviation of each vehicle's sampled speeds.
    fn stds(&self) -> Vec<f64> {
        let c = self.samples.max(1) as f64;
        self.sum
            .iter()
            .zip(&self.sum2)
            .map(|(s, s2)| {
                let m = s / c;
                (s2 / c - m * m).max(0.0).sqrt()
            })
            .collect()
    }
}

impl Observer {
    pub fn new(sim: &State<'_>, warmup: f64) -> Observer {
        Observer {
            warmup,
            count: 0,
            sum_v: 0.0,
            sum_v2: 0.0,
            min_v: f64::INFINITY,
            max_v: f64::NEG_INFINITY,
            extremes: Extremes::new(sim.n()),
            threads: 1,
            wave: [ModeFit::default(); MODES],
            first_obs: true,
            per_vehicle: match sim.topology {
                Topology::Straight { .. } => Some(PerVehicle::new(sim.n())),
                Topology::Ring { .. } => None,
            },
        }
    }

    fn active(&self, sim: &State<'_>) -> bool {
        sim.t >= self.warmup - 1e-9
    }

    /// Split the per-step measures of large roads into `threads` chunks on
    /// rayon's pool (the same figures whatever the count).
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.max(1);
    }

    /// A state's extremes, stops and time to collision, in a pass of their
    /// own: the initial state, and states not stepped under a watch (SUMO's
    /// records, `sumo::records`; a step given [`Observer::watch`]'s watch
    /// takes them in its update pass).
    pub fn every_step(&mut self, sim: &State<'_>) {
        if !self.active(sim) {
            return;
        }
        let first = self.first_obs;
        self.first_obs = false;
        self.extremes.observe(sim, first, self.threads);
    }

    /// Where the engine's step to `t_new` puts the new state's per-vehicle
    /// measures, if that state is observed; [`Observer::watched`] then adds
    /// the state. Equal to [`Observer::every_step`] after the step, with the
    /// measures taken in the step's update pass instead of a pass of their
    /// own (`run::drive`; docs/architecture.md, "Measures in the update
    /// pass").
    pub(super) fn watch(&mut self, t_new: f64) -> Option<Watch<'_>> {
        (t_new >= self.warmup - 1e-9).then(|| self.extremes.watch())
    }

    /// What every step added to.
    #[cfg(test)]
    pub(super) fn extremes(&self) -> &Extremes {
        &self.extremes
    }

    /// The state after a step given [`Observer::watch`]'s watch.
    pub(super) fn watched(&mut self, sim: &State<'_>) {
        debug_assert!(self.active(sim));
        let first = self.first_obs;
        self.first_obs = false;
        self.extremes.watched(sim, first);
    }

    /// Called at output sampling times: the speed statistics.
    pub fn sample(&mut self, sim: &State<'_>) {
        if !self.active(sim) {
            return;
        }
        // in locals: kept in fields, they were stored and reloaded at
        // every vehicle
        let (mut sum_v, mut sum_v2) = (self.sum_v, self.sum_v2);
        let (mut min_v, mut max_v) = (self.min_v, self.max_v);
        let mut s = 0.0;
        for &v in sim.v {
            sum_v += v;
            sum_v2 += v * v;
            min_v = min_v.min(v);
            max_v = max_v.max(v);
            s += v;
        }
        (self.sum_v, self.sum_v2) = (sum_v, sum_v2);
        (self.min_v, self.max_v) = (min_v, max_v);
        self.count += sim.n() as u64;
        if let Some(p) = self.per_vehicle.as_mut() {
            p.add(&sim.v[..sim.n()]);
        }
        if let Topology::Ring { length } = *sim.topology {
            let mean = s / sim.n() as f64;
            let n = sim.n();
            let m = ring_modes(&sim.x[..n], &sim.v[..n], mean, length);
            for (fit, mk) in self.wave.iter_mut().zip(m) {
                fit.add(sim.t, mk);
            }
        }
    }

    pub fn finish(self, sim: &State<'_>, seed: u64, duration: f64) -> Summary {
        let c = self.count.max(1) as f64;
        let mean = self.sum_v / c;
        let var = (self.sum_v2 / c - mean * mean).max(0.0);
        let std = var.sqrt();
        let amplification = match sim.topology {
            Topology::Straight { .. } if sim.n() > 1 => {
                let a0 = self.extremes.head.amplitude();
                (a0 > 0.0).then(|| self.extremes.tail.amplitude() / a0)
            }
            _ => None,
        };
        let (wave, flow) = match sim.topology {
            Topology::Ring { length } => {
                let wave = if std > JAM_SPEED_STD {
                    wave_speed(&self.wave, *length).map(|w| w * 3.6)
                } else {
                    None
                };
                (wave, sim.n() as f64 / length * mean * 3600.0)
            }
            Topology::Straight { .. } => {
                let span = sim.x[0] - sim.x[sim.n() - 1];
                let density = if span > 0.0 {
                    (sim.n() - 1) as f64 / span
                } else {
                    0.0
                };
                (None, density * mean * 3600.0)
            }
        };
        Summary {
            seed,
            vehicles: sim.n(),
            cavs: sim.kind.iter().filter(|k| **k == super::Kind::Cav).count(),
            duration,
            warmup: self.warmup,
            dt: sim.dt,
            mean_speed: mean,
            speed_std: std,
            min_speed: self.min_v,
            max_speed: self.max_v,
            min_headway: self.extremes.run.min_h,
            min_ttc: (self.extremes.run.min_ttc.is_finite()).then_some(self.extremes.run.min_ttc),
            collisions: sim.collisions.len(),
            humans_overlap: sim
                .collisions
                .iter()
                .any(|c| sim.kind[c.follower] == super::Kind::Hdv),
            stops: self.extremes.run.stops,
            amplification,
            wave_speed_kmh: wave,
            flow_veh_h: flow,
            std_along_platoon: self
                .per_vehicle
                .as_ref()
                .filter(|p| p.samples > 0)
                .map(PerVehicle::stds),
        }
    }
}

/// One mode's share of the jam-wave fit, sample by sample: its summed
/// amplitude, its phase unwrapped, and the least-squares slope of that
/// phase over time (Welford's co-moments, so no sample is kept).
#[derive(Debug, Clone, Copy, Default)]
struct ModeFit {
    power: f64,
    n: f64,
    prev: f64,
    offset: f64,
    mean_t: f64,
    mean_p: f64,
    c_tt: f64,
    c_tp: f64,
}

impl ModeFit {
    fn add(&mut self, t: f64, (c, s): (f64, f64)) {
        use std::f64::consts::PI;
        self.power += c.hypot(s);
        let p = s.atan2(c);
        if self.n > 0.0 {
            let d = p - self.prev;
            if d > PI {
                self.offset -= 2.0 * PI;
            } else if d < -PI {
                self.offset += 2.0 * PI;
            }
        }
        self.prev = p;
        let y = p + self.offset;
        self.n += 1.0;
        let dt = t - self.mean_t;
        self.mean_t += dt / self.n;
        self.mean_p += (y - self.mean_p) / self.n;
        self.c_tt += dt * (t - self.mean_t);
        self.c_tp += dt * (y - self.mean_p);
    }
}

/// Road-frame speed of the jam pattern (m/s). If the speed field is
/// `mean + A cos(k theta - phi)` with `theta = 2 pi x / L`, its `k`-th
/// Fourier mode `sum (v_i - mean) exp(i k theta_i)` has phase `phi`. The
/// pattern moves rigidly, so the least-squares slope of the unwrapped phase
/// of the strongest mode, times `L / (2 pi k)`, is the wave speed (negative:
/// upstream). With `k` jams on the ring the `k`-th mode dominates.
fn wave_speed(fits: &[ModeFit; MODES], length: f64) -> Option<f64> {
    use std::f64::consts::PI;
    if fits[0].n < 10.0 {
        return None;
    }
    let k = (0..MODES).max_by(|&a, &b| fits[a].power.total_cmp(&fits[b].power))?;
    let f = &fits[k];
    (f.c_tt > 0.0).then(|| f.c_tp / f.c_tt * length / (2.0 * PI * (k + 1) as f64))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_modes_equal_each_mode_evaluated_alone() {
        let length = 2300.0;
        // positions over several laps and behind the origin, speeds around 5
        let x: Vec<f64> = (0..220).map(|i| -4000.0 + 47.3 * i as f64).collect();
        let v: Vec<f64> = (0..220).map(|i| 5.0 + (0.37 * i as f64).sin()).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let got = ring_modes(&x, &v, mean, length);
        for (k, g) in got.iter().enumerate() {
            let (mut c, mut s) = (0.0, 0.0);
            for (&x, &v) in x.iter().zip(&v) {
                let a = (k + 1) as f64 * 2.0 * std::f64::consts::PI * x.rem_euclid(length) / length;
                c += (v - mean) * a.cos();
                s += (v - mean) * a.sin();
            }
            assert!(
                (g.0 - c).abs() < 1e-12 && (g.1 - s).abs() < 1e-12,
                "mode {k}: {g:?} against ({c}, {s})"
            );
        }
    }
    use std::f64::consts::PI;

    /// The fit from every sample kept (two-pass regression): the
    /// streaming [`wave_speed`] must give the same to rounding.
    fn wave_speed_stored(modes: &[(f64, [(f64, f64); MODES])], length: f64) -> Option<f64> {
        use std::f64::consts::PI;
        if modes.len() < 10 {
            return None;
        }
        let power = |k: usize| modes.iter().map(|m| m.1[k].0.hypot(m.1[k].1)).sum::<f64>();
        let k = (0..MODES).max_by(|&a, &b| power(a).total_cmp(&power(b)))?;
        let phase: Vec<(f64, f64)> = modes
            .iter()
            .map(|m| (m.0, m.1[k].1.atan2(m.1[k].0)))
            .collect();
        let mut unwrapped = Vec::with_capacity(phase.len());
        let mut offset = 0.0;
        let mut prev = phase[0].1;
        for &(t, p) in &phase {
            let d = p - prev;
            if d > PI {
                offset -= 2.0 * PI;
            } else if d < -PI {
                offset += 2.0 * PI;
            }
            prev = p;
            unwrapped.push((t, p + offset));
        }
        let n = unwrapped.len() as f64;
        let mt = unwrapped.iter().map(|p| p.0).sum::<f64>() / n;
        let mp = unwrapped.iter().map(|p| p.1).sum::<f64>() / n;
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for &(t, p) in &unwrapped {
            sxy += (t - mt) * (p - mp);
            sxx += (t - mt) * (t - mt);
        }
        (sxx > 0.0).then(|| sxy / sxx * length / (2.0 * PI * (k + 1) as f64))
    }

    fn streamed(modes: &[(f64, [(f64, f64); MODES])], length: f64) -> Option<f64> {
        let mut fits = [ModeFit::default(); MODES];
        for (t, m) in modes {
            for (f, mk) in fits.iter_mut().zip(m) {
                f.add(*t, *mk);
            }
        }
        wave_speed(&fits, length)
    }

    #[test]
    fn wave_speed_of_rigid_patterns() {
        // one and two jams moving upstream at 5 m/s on a 230 m ring, sampled every 0.5 s
        let length = 230.0;
        for (jams, c) in [(1usize, -5.0), (2, -5.0), (1, 3.0)] {
            let modes: Vec<_> = (0..400)
                .map(|s| {
                    let t = s as f64 * 0.5;
                    let mut m = [(0.0, 0.0); MODES];
                    for i in 0..40 {
                        let x = (i as f64 * length / 40.0 + 2.0 * t).rem_euclid(length);
                        let v = 5.0 + 3.0 * (jams as f64 * 2.0 * PI * (x - c * t) / length).cos();
                        let th = 2.0 * PI * x / length;
                        for (k, mk) in m.iter_mut().enumerate() {
                            mk.0 += (v - 5.0) * ((k + 1) as f64 * th).cos();
                            mk.1 += (v - 5.0) * ((k + 1) as f64 * th).sin();
                        }
                    }
                    (t, m)
                })
                .collect();
            let w = streamed(&modes, length).unwrap();
            assert!((w - c).abs() < 0.05, "{jams} jams: {w} vs {c}");
            let kept = wave_speed_stored(&modes, length).unwrap();
            assert!((w - kept).abs() < 1e-9 * kept.abs(), "{w} against {kept}");
        }
    }

    #[test]
    fn per_vehicle_std_is_the_population_std() {
        // vehicle 0 alternates 30 +- 1e-4 (std 1e-4, lost without the shift
        // in a plain sum of squares of 900), vehicle 1 runs 1, 2, 3, 4
        let mut p = PerVehicle::new(2);
        for k in 0..4 {
            let v0 = 30.0 + if k % 2 == 0 { 1e-4 } else { -1e-4 };
            p.add(&[v0, (k + 1) as f64]);
        }
        let s = p.stds();
        assert!((s[0] - 1e-4).abs() < 1e-12, "{}", s[0]);
        assert!((s[1] - 1.25f64.sqrt()).abs() < 1e-12, "{}", s[1]);
    }
}
