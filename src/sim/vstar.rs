//! The `v*` each CAV is given (docs/vstar.md): a constant, the ring-wide
//! mean speed, or the mean speed of the vehicles ahead as heard over V2V,
//! late and filtered. Shared by the engine and `sumo couple`, so that both
//! give a CAV the same number.

use super::history::Delay;
use crate::model::VStarSource;

/// The `v*` feed of every CAV of one run.
#[derive(Debug, Clone)]
pub struct VStarFeed {
    source: VStarSource,
    /// Indices of the CAVs.
    cavs: Vec<usize>,
    /// `Ahead` only: per CAV, the last `slots` raw measurements, CAV-major,
    /// newest at `head`; a run's delay is fixed, so one short ring per CAV.
    raw: Vec<f64>,
    slots: usize,
    head: usize,
    delay: Delay,
    /// The filter's state per CAV and its gain per step.
    filtered: Vec<f64>,
    gain: f64,
    primed: bool,
}

impl VStarFeed {
    /// The feed of the CAVs `cavs` stepping at `dt`.
    pub fn new(source: VStarSource, cavs: Vec<usize>, dt: f64) -> VStarFeed {
        let (delay, filter) = match source {
            VStarSource::Ahead { delay, filter, .. } => (delay, filter),
            _ => (0.0, 0.0),
        };
        let delay = Delay::new(delay, dt);
        let slots = delay.steps + 2;
        let m = cavs.len();
        VStarFeed {
            source,
            raw: vec![0.0; m * slots],
            slots,
            head: 0,
            delay,
            filtered: vec![0.0; m],
            // exact for a measurement held over the step (docs/vstar.md, Eq. V2)
            gain: if filter > 0.0 {
                1.0 - (-dt / filter).exp()
            } else {
                1.0
            },
            primed: false,
            cavs,
        }
    }

    pub fn source(&self) -> VStarSource {
        self.source
    }

    /// Write each CAV's `v*` for the current state into `out[i]`. `v` and
    /// `h` are the engine's speeds and front-to-front headways (vehicle `i`
    /// follows `i - 1`, vehicle 0 the last on a ring; `h[0]` is infinite on
    /// a straight road, which ends every look-ahead at the head). Called
    /// once per step, before the laws; without CAVs it does nothing.
    pub fn update(&mut self, v: &[f64], h: &[f64], out: &mut [f64]) {
        if self.cavs.is_empty() {
            return;
        }
        match self.source {
            VStarSource::Fixed { value } => self.cavs.iter().for_each(|&i| out[i] = value),
            VStarSource::MeanSpeed => {
                let mean = v.iter().sum::<f64>() / v.len() as f64;
                self.cavs.iter().for_each(|&i| out[i] = mean);
            }
            VStarSource::Ahead { count, range, .. } => self.ahead(v, h, count, range, out),
        }
    }

    fn ahead(&mut self, v: &[f64], h: &[f64], count: usize, range: f64, out: &mut [f64]) {
        let s = self.slots;
        self.head = if self.head + 1 == s { 0 } else { self.head + 1 };
        // the slots `k` steps back, the same for every CAV (`k < s`: no
        // division)
        let back = |k: usize| {
            if self.head >= k {
                self.head - k
            } else {
                self.head + s - k
            }
        };
        let d = self.delay;
        let (late0, late1) = (back(d.steps), back(d.steps + 1));
        for (c, &i) in self.cavs.iter().enumerate() {
            let m = heard(v, h, i, count, range);
            let ring = &mut self.raw[c * s..(c + 1) * s];
            if !self.primed {
                // before the first message arrives the CAV hears the
                // initial state, as the delayed laws perceive it (History::fill)
                ring.fill(m);
                self.filtered[c] = m;
            }
            ring[self.head] = m;
            let received = (1.0 - d.frac) * ring[late0] + d.frac * ring[late1];
            self.filtered[c] += self.gain * (received - self.filtered[c]);
            out[i] = self.filtered[c];
        }
        self.primed = true;
    }
}

/// The mean speed of at most `count` vehicles ahead of `i` whose front is
/// within `range` of its own (docs/vstar.md, Eq. V1); with none in range,
/// the CAV's own speed (so that its `v*` term vanishes). On a ring the
/// `n`-th vehicle ahead is `i` itself, one lap on: `count >= n` with
/// `range >= L` gives the ring-wide mean.
fn heard(v: &[f64], h: &[f64], i: usize, count: usize, range: f64) -> f64 {
    let n = v.len();
    let (mut sum, mut k, mut dist) = (0.0, 0, 0.0);
    let mut j = i;
    while k < count.min(n) {
        dist += h[j];
        // an infinite headway: nobody ahead, whatever the range
        if dist > range || !h[j].is_finite() {
            break;
        }
        // the ring's rule: on a straight road the head's infinite headway
        // has ended the walk before it could wrap
        j = super::road::leader(true, n, j).unwrap_or(j);
        sum += v[j];
        k += 1;
    }
    if k == 0 {
        v[i]
    } else {
        sum / k as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ahead(count: usize, range: f64, delay: f64, filter: f64) -> VStarSource {
        VStarSource::Ahead {
            count,
            range,
            delay,
            filter,
        }
    }

    #[test]
    fn whole_ring_in_range_is_the_ring_mean() {
        let v = [3.0, 5.0, 8.0, 1.0, 2.0];
        let h = [20.0; 5];
        let mean = v.iter().sum::<f64>() / 5.0;
        for i in 0..5 {
            assert!((heard(&v, &h, i, 5, 100.0) - mean).abs() < 1e-12);
            assert!((heard(&v, &h, i, 99, 1e9) - mean).abs() < 1e-12);
        }
        // one vehicle short of the lap leaves the CAV's own speed out
        let others = (mean * 5.0 - v[2]) / 4.0;
        assert!((heard(&v, &h, 2, 5, 99.0) - others).abs() < 1e-12);
    }

    #[test]
    fn one_ahead_is_the_leader_and_the_head_hears_nobody() {
        let v = [3.0, 5.0, 8.0];
        let h = [f64::INFINITY, 10.0, 12.0];
        assert_eq!(heard(&v, &h, 2, 1, 50.0), 5.0);
        assert_eq!(heard(&v, &h, 2, 5, 50.0), 4.0);
        // beyond the range: nobody, so its own speed
        assert_eq!(heard(&v, &h, 2, 5, 11.0), 8.0);
        assert_eq!(heard(&v, &h, 0, 5, 1e9), 3.0);
        assert_eq!(heard(&v, &h, 0, 5, f64::INFINITY), 3.0);
        assert_eq!(heard(&v, &h, 2, 5, f64::INFINITY), 4.0);
    }

    #[test]
    fn delay_and_filter_are_a_late_first_order_lag() {
        // a step of the leader's speed from 0 to 1 at step 1: heard 0.5 s
        // late at dt = 0.1, then relaxing as 1 - exp(-t / 2)
        let dt = 0.1;
        let mut feed = VStarFeed::new(ahead(1, 100.0, 0.5, 2.0), vec![1], dt);
        let h = [f64::INFINITY, 10.0];
        let mut out = [0.0; 2];
        feed.update(&[0.0, 0.0], &h, &mut out);
        assert_eq!(out[1], 0.0);
        for k in 1..=100 {
            feed.update(&[1.0, 0.0], &h, &mut out);
            // the step reaches the filter at k = 6, one step after the
            // initial state's last echo
            let steps_heard = (k as usize).saturating_sub(5) as f64;
            let want = 1.0 - (-steps_heard * dt / 2.0).exp();
            assert!(
                (out[1] - want).abs() < 1e-12,
                "step {k}: {} vs {want}",
                out[1]
            );
        }
    }

    #[test]
    fn a_fractional_delay_interpolates() {
        let mut feed = VStarFeed::new(ahead(1, 100.0, 0.15, 0.0), vec![1], 0.1);
        let h = [f64::INFINITY, 10.0];
        let mut out = [0.0; 2];
        for k in 0..5 {
            feed.update(&[k as f64, 0.0], &h, &mut out);
        }
        // heard at step 4: the leader's speed of t = 0.25 s, between 2 and 3
        assert!((out[1] - 2.5).abs() < 1e-12);
    }
}
