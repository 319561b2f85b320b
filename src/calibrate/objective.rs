//! The calibration objective: simulate one follower behind its measured
//! leader with the engine's own law (`Model::accel_with`, the path `Sim`
//! takes), delay line and update rule, and score
//! the simulated headways against the measured ones (docs/model.md, "Mixed
//! error"). Built once per pair; an evaluation allocates nothing.

use crate::data::PairTrace;
use crate::model::Model;
use crate::sim::{Delay, History, UpdateRule};
use serde::{Deserialize, Serialize};

/// Error of a collided run: larger than any error a non-colliding follower
/// reaches on real data (`F_mix` grows like `|s_sim - s_data| / s`, so 1,000
/// means a headway a thousand times off), finite, and graded by how early
/// the collision came so that the search still has a slope to follow.
pub const COLLISION_PENALTY: f64 = 1.0e3;

/// The three headway error measures of Kesting and Treiber (2008).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Errors {
    pub f_mix: f64,
    pub f_rel: f64,
    pub f_abs: f64,
    /// The simulated follower came closer than the leader's length.
    pub collided: bool,
}

impl Errors {
    fn penalty(k: usize, n: usize) -> Errors {
        let f = COLLISION_PENALTY * (2.0 - k as f64 / n as f64);
        Errors {
            f_mix: f,
            f_rel: f,
            f_abs: f,
            collided: true,
        }
    }
}

/// Reaction-delay scratch space for evaluations: one `History` for a single
/// vehicle, reused by every evaluation of a worker.
pub struct Workspace {
    hist: History,
    max_delay: Delay,
}

impl Workspace {
    pub fn new(max_tau: f64, dt: f64) -> Workspace {
        let max_delay = Delay::new(max_tau.max(0.0), dt);
        Workspace {
            hist: History::new(1, max_delay),
            max_delay,
        }
    }

    fn ensure(&mut self, d: Delay, dt: f64) {
        if d.steps > self.max_delay.steps {
            // only when a caller exceeds the declared maximum delay
            *self = Workspace::new((d.steps + 1) as f64 * dt, dt);
        }
    }
}

/// Candidates evaluated together by [`Objective::f_mix_batch`]. Two was
/// measured fastest (all-pairs calibration: 26 % faster than one at a time;
/// three about the same, four and eight slower than two).
pub const BATCH: usize = 2;

/// [`Workspace`] for [`Objective::f_mix_batch`]: one delay line per candidate.
pub struct BatchWorkspace {
    hist: History,
    max_delay: Delay,
}

impl BatchWorkspace {
    pub fn new(max_tau: f64, dt: f64) -> BatchWorkspace {
        let max_delay = Delay::new(max_tau.max(0.0), dt);
        BatchWorkspace {
            hist: History::new(BATCH, max_delay),
            max_delay,
        }
    }

    fn ensure(&mut self, d: &[Delay; BATCH], dt: f64) {
        let steps = d.iter().map(|d| d.steps).max().unwrap_or(0);
        if steps > self.max_delay.steps {
            *self = BatchWorkspace::new((steps + 1) as f64 * dt, dt);
        }
    }
}

/// One pair's measured data over frames `[start, end)`, prepared for fast
/// evaluation.
#[derive(Debug, Clone)]
pub struct Objective {
    pub dt: f64,
    pub leader_length: f64,
    pub rule: UpdateRule,
    /// Bounds on the follower's acceleration after the law (m/s^2),
    /// as `VehicleSpec::accel_min/max`; infinite = none.
    pub accel_min: f64,
    pub accel_max: f64,
    x0: f64,
    v0: f64,
    x_lead: Vec<f64>,
    v_lead: Vec<f64>,
    s_data: Vec<f64>,
    inv_abs: Vec<f64>,
    inv_sq: Vec<f64>,
    mean_abs: f64,
    mean_s: f64,
}

impl Objective {
    /// Frames `[start, end)` of `pair`; the follower starts from its measured
    /// position and speed at `start`.
    pub fn new(pair: &PairTrace, start: usize, end: usize, rule: UpdateRule) -> Objective {
        assert!(start + 2 <= end && end <= pair.len(), "segment too short");
        let s_data: Vec<f64> = (start..end).map(|k| pair.headway(k)).collect();
        Objective::from_parts(
            pair.dt,
            pair.leader_length,
            rule,
            pair.x_follower[start],
            pair.v_follower[start],
            pair.x_leader[start..end].to_vec(),
            pair.v_leader[start..end].to_vec(),
            s_data,
        )
    }

    #[allow(clippy::too_many_arguments)]
    pub fn from_parts(
        dt: f64,
        leader_length: f64,
        rule: UpdateRule,
        x0: f64,
        v0: f64,
        x_lead: Vec<f64>,
        v_lead: Vec<f64>,
        s_data: Vec<f64>,
    ) -> Objective {
        let n = s_data.len() as f64;
        let inv_abs = s_data.iter().map(|s| 1.0 / s.abs().max(1e-6)).collect();
        let inv_sq = s_data.iter().map(|s| 1.0 / (s * s).max(1e-12)).collect();
        let mean_abs = s_data.iter().map(|s| s.abs()).sum::<f64>() / n;
        let mean_s = s_data.iter().sum::<f64>() / n;
        Objective {
            dt,
            leader_length,
            rule,
            accel_min: f64::NEG_INFINITY,
            accel_max: f64::INFINITY,
            x0,
            v0,
            x_lead,
            v_lead,
            s_data,
            inv_abs,
            inv_sq,
            mean_abs,
            mean_s,
        }
    }

    pub fn len(&self) -> usize {
        self.s_data.len()
    }

    pub fn is_empty(&self) -> bool {
        self.s_data.is_empty()
    }

    /// Measured headways of the segment.
    pub fn s_data(&self) -> &[f64] {
        &self.s_data
    }

    /// Simulate the follower with `law` and reaction delay `tau`, calling
    /// `each(k, s_sim, v_sim)` for every frame `k >= 1`; returns the frame of the
    /// first collision, if any (the run stops there).
    #[inline(always)]
    fn run<F: FnMut(usize, f64, f64)>(
        &self,
        law: &Model,
        tau: f64,
        ws: &mut Workspace,
        each: F,
    ) -> Option<usize> {
        let d = Delay::new(tau.max(0.0), self.dt);
        ws.ensure(d, self.dt);
        let delayed = d.steps > 0 || d.frac > 0.0;
        // monomorphised per delay presence and update rule, as `Sim::step`
        match (delayed, self.rule) {
            (true, UpdateRule::Ballistic) => self.run_with::<true, true, F>(law, d, ws, each),
            (true, UpdateRule::Euler) => self.run_with::<true, false, F>(law, d, ws, each),
            (false, UpdateRule::Ballistic) => self.run_with::<false, true, F>(law, d, ws, each),
            (false, UpdateRule::Euler) => self.run_with::<false, false, F>(law, d, ws, each),
        }
    }

    #[inline(always)]
    fn run_with<const DELAYED: bool, const BALLISTIC: bool, F: FnMut(usize, f64, f64)>(
        &self,
        law: &Model,
        d: Delay,
        ws: &mut Workspace,
        mut each: F,
    ) -> Option<usize> {
        let n = self.len();
        let dt = self.dt;
        let ll = self.leader_length;
        let (mut x, mut v) = (self.x0, self.v0);
        if DELAYED {
            ws.hist
                .fill(&[self.x_lead[0] - x], &[v], &[self.v_lead[0] - v]);
        }
        let (lo, hi) = (self.accel_min, self.accel_max);
        // the law's parameter-only constant, once per run as in `Sim`
        let c = law.constant();
        // slices of the known length, so the loop's indexing needs no checks
        let (xl, vl) = (&self.x_lead[..n], &self.v_lead[..n]);
        for k in 0..n - 1 {
            let h = xl[k] - x;
            let dv = vl[k] - v;
            // the same order as `Sim::step`: store this step, then read tau back
            let (hp, vp, dvp) = if DELAYED {
                let slot = ws.hist.next_slot();
                ws.hist.write(slot, 0, h, v, dv);
                ws.hist.advance();
                ws.hist.delayed(0, d)
            } else {
                (h, v, dv)
            };
            // the engine's clamp (a NaN from the law becomes braking)
            let a = crate::sim::bound(law.accel_with(hp, hp - ll, vp, dvp, 0.0, c), lo, hi);
            let (x1, v1) = if BALLISTIC {
                crate::sim::integrate::ballistic(x, v, a, dt)
            } else {
                crate::sim::integrate::euler(x, v, a, dt)
            };
            x = x1;
            v = v1;
            let s = xl[k + 1] - x;
            // a NaN headway fails the comparison too: treated as a collision
            if s < ll || s.is_nan() {
                return Some(k + 1);
            }
            each(k + 1, s, v);
        }
        None
    }

    /// The three error measures of the simulated follower.
    pub fn evaluate(&self, law: &Model, tau: f64, ws: &mut Workspace) -> Errors {
        let (mut mix, mut rel, mut sq) = (0.0, 0.0, 0.0);
        let hit = self.run(law, tau, ws, |k, s, _| {
            let e = s - self.s_data[k];
            let e2 = e * e;
            mix += e2 * self.inv_abs[k];
            rel += e2 * self.inv_sq[k];
            sq += e2;
        });
        if let Some(k) = hit {
            return Errors::penalty(k, self.len());
        }
        let n = self.len() as f64;
        let out = Errors {
            f_mix: (mix / n / self.mean_abs).sqrt(),
            f_rel: (rel / n).sqrt(),
            f_abs: (sq / n).sqrt() / self.mean_s,
            collided: false,
        };
        if out.f_mix.is_finite() && out.f_rel.is_finite() && out.f_abs.is_finite() {
            out
        } else {
            Errors::penalty(0, self.len())
        }
    }

    /// Only `F_mix`, the GA's fitness.
    #[inline]
    pub fn f_mix(&self, law: &Model, tau: f64, ws: &mut Workspace) -> f64 {
        let mut mix = 0.0;
        let (sd, ia) = (&self.s_data[..self.len()], &self.inv_abs[..self.len()]);
        let hit = self.run(law, tau, ws, |k, s, _| {
            let e = s - sd[k];
            mix += e * e * ia[k];
        });
        self.mix_score(mix, hit)
    }

    /// `F_mix` from the sum of a run's weighted squared errors, or the
    /// penalty of its first collision (a non-finite score counts as one at
    /// the start).
    fn mix_score(&self, mix: f64, hit: Option<usize>) -> f64 {
        let n = self.len();
        if let Some(k) = hit {
            return Errors::penalty(k, n).f_mix;
        }
        let f = (mix / n as f64 / self.mean_abs).sqrt();
        if f.is_finite() {
            f
        } else {
            Errors::penalty(0, n).f_mix
        }
    }

    /// `F_mix` of `BATCH` candidates at once, each exactly as [`Objective::f_mix`]
    /// gives it (the same operations in the same order per candidate). The
    /// follower's step is one long chain of dependent operations; running
    /// independent candidates side by side lets the processor overlap their
    /// chains, which one candidate alone cannot.
    pub fn f_mix_batch(
        &self,
        laws: &[Model; BATCH],
        taus: &[f64; BATCH],
        ws: &mut BatchWorkspace,
    ) -> [f64; BATCH] {
        let d = taus.map(|t| Delay::new(t.max(0.0), self.dt));
        ws.ensure(&d, self.dt);
        let delayed = d.iter().any(|d| d.steps > 0 || d.frac > 0.0);
        let (mix, hit) = match (delayed, self.rule) {
            (true, UpdateRule::Ballistic) => self.batch_with::<true, true>(laws, &d, ws),
            (true, UpdateRule::Euler) => self.batch_with::<true, false>(laws, &d, ws),
            (false, UpdateRule::Ballistic) => self.batch_with::<false, true>(laws, &d, ws),
            (false, UpdateRule::Euler) => self.batch_with::<false, false>(laws, &d, ws),
        };
        std::array::from_fn(|l| self.mix_score(mix[l], (hit[l] != usize::MAX).then_some(hit[l])))
    }

    /// The candidates' runs of [`Objective::run_with`] interleaved step by step;
    /// returns the sums of `F_mix` and the frame of each candidate's first
    /// collision (`usize::MAX` for none). A collided candidate goes on being
    /// stepped (its state no longer counts) until every candidate has collided.
    #[inline(always)]
    fn batch_with<const DELAYED: bool, const BALLISTIC: bool>(
        &self,
        laws: &[Model; BATCH],
        d: &[Delay; BATCH],
        ws: &mut BatchWorkspace,
    ) -> ([f64; BATCH], [usize; BATCH]) {
        let n = self.len();
        let dt = self.dt;
        let ll = self.leader_length;
        let mut x = [self.x0; BATCH];
        let mut v = [self.v0; BATCH];
        if DELAYED {
            let h0 = self.x_lead[0] - self.x0;
            let dv0 = self.v_lead[0] - self.v0;
            ws.hist.fill(&[h0; BATCH], &v, &[dv0; BATCH]);
        }
        let (lo, hi) = (self.accel_min, self.accel_max);
        let c = laws.map(|m| m.constant());
        let (xl, vl) = (&self.x_lead[..n], &self.v_lead[..n]);
        let (sd, ia) = (&self.s_data[..n], &self.inv_abs[..n]);
        let mut mix = [0.0; BATCH];
        let mut hit = [usize::MAX; BATCH];
        let mut alive = BATCH;
        for k in 0..n - 1 {
            let (xk, vk, xk1) = (xl[k], vl[k], xl[k + 1]);
            let mut input = [(0.0, 0.0, 0.0); BATCH];
            if DELAYED {
                let slot = ws.hist.next_slot();
                for l in 0..BATCH {
                    ws.hist.write(slot, l, xk - x[l], v[l], vk - v[l]);
                }
                ws.hist.advance();
                for l in 0..BATCH {
                    input[l] = ws.hist.delayed(l, d[l]);
                }
            } else {
                for l in 0..BATCH {
                    input[l] = (xk - x[l], v[l], vk - v[l]);
                }
            }
            for l in 0..BATCH {
                let (hp, vp, dvp) = input[l];
                let a =
                    crate::sim::bound(laws[l].accel_with(hp, hp - ll, vp, dvp, 0.0, c[l]), lo, hi);
                let (x1, v1) = if BALLISTIC {
                    crate::sim::integrate::ballistic(x[l], v[l], a, dt)
                } else {
                    crate::sim::integrate::euler(x[l], v[l], a, dt)
                };
                x[l] = x1;
                v[l] = v1;
                let s = xk1 - x1;
                if hit[l] == usize::MAX {
                    if s < ll || s.is_nan() {
                        hit[l] = k + 1;
                        alive -= 1;
                    } else {
                        let e = s - sd[k + 1];
                        mix[l] += e * e * ia[k + 1];
                    }
                }
            }
            if alive == 0 {
                break;
            }
        }
        (mix, hit)
    }

    /// [`Objective::replay_speeds`] into `out` (length [`Objective::len`]),
    /// with the caller's workspace.
    pub fn replay_into(&self, law: &Model, tau: f64, ws: &mut Workspace, out: &mut [f64]) {
        out.fill(f64::NAN);
        out[0] = self.v0;
        self.run(law, tau, ws, |k, _, v| out[k] = v);
    }

    /// The measured leader's speeds of the segment.
    pub fn v_leader(&self) -> &[f64] {
        &self.v_lead
    }

    /// Simulated follower speeds of every frame (the first is the
    /// measured one); frames after a collision are NaN. This is the
    /// calibration's own run, so a fit's dynamics are judged on the follower
    /// it was scored on.
    pub fn replay_speeds(&self, law: &Model, tau: f64) -> Vec<f64> {
        let mut ws = Workspace::new(tau, self.dt);
        let mut out = vec![f64::NAN; self.len()];
        out[0] = self.v0;
        self.run(law, tau, &mut ws, |k, _, v| out[k] = v);
        out
    }

    /// Simulated headways of every frame (the first is the measured one);
    /// frames after a collision are NaN. For plots and tests.
    pub fn simulate(&self, law: &Model, tau: f64) -> Vec<f64> {
        let mut ws = Workspace::new(tau, self.dt);
        let mut out = vec![f64::NAN; self.len()];
        out[0] = self.x_lead[0] - self.x0;
        self.run(law, tau, &mut ws, |k, s, _| out[k] = s);
        out
    }
}
