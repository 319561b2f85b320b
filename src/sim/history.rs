//! Reaction delays: a ring buffer of the perceived inputs `(h, v, dv)` of
//! every vehicle, read back `tau` seconds late with linear interpolation.

/// Ring buffer of `cap` past steps for `n` vehicles, slot-major so that
/// writing one step touches contiguous memory.
#[derive(Debug, Clone)]
pub struct History {
    n: usize,
    cap: usize,
    /// Slot holding the most recent step.
    head: usize,
    h: Vec<f64>,
    v: Vec<f64>,
    dv: Vec<f64>,
}

/// A delay of `tau` seconds at step `dt` split into whole steps and the
/// interpolation weight of the older one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Delay {
    pub steps: usize,
    pub frac: f64,
}

impl Delay {
    pub fn new(tau: f64, dt: f64) -> Delay {
        let r = tau / dt;
        // snap values within rounding of an integer, so tau = 0.3 at dt = 0.1 is 3 steps
        let k = (r + 1e-9).floor();
        let frac = (r - k).max(0.0);
        Delay {
            steps: k as usize,
            frac: if frac < 1e-9 { 0.0 } else { frac },
        }
    }
}

impl History {
    /// A buffer deep enough for the largest delay in `delays`.
    pub fn new(n: usize, max_delay: Delay) -> History {
        let cap = max_delay.steps + 2;
        History {
            n,
            cap,
            head: 0,
            h: vec![0.0; n * cap],
            v: vec![0.0; n * cap],
            dv: vec![0.0; n * cap],
        }
    }

    /// Fill every slot with the current inputs: before t = 0 the road is
    /// taken to have been in its initial state.
    pub fn fill(&mut self, h: &[f64], v: &[f64], dv: &[f64]) {
        for s in 0..self.cap {
            let o = s * self.n;
            self.h[o..o + self.n].copy_from_slice(h);
            self.v[o..o + self.n].copy_from_slice(v);
            self.dv[o..o + self.n].copy_from_slice(dv);
        }
    }

    /// Store this step's inputs as the newest slot.
    #[inline]
    pub fn push(&mut self, h: &[f64], v: &[f64], dv: &[f64]) {
        self.head = if self.head + 1 == self.cap {
            0
        } else {
            self.head + 1
        };
        let o = self.head * self.n;
        self.h[o..o + self.n].copy_from_slice(h);
        self.v[o..o + self.n].copy_from_slice(v);
        self.dv[o..o + self.n].copy_from_slice(dv);
    }

    #[inline(always)]
    fn slot(&self, back: usize) -> usize {
        let s = self.head + self.cap - back;
        if s >= self.cap {
            s - self.cap
        } else {
            s
        }
    }

    /// Inputs of vehicle `i` delayed by `d`: the two stored steps around
    /// `t - tau`, linearly interpolated.
    #[inline(always)]
    pub fn delayed(&self, i: usize, d: Delay) -> (f64, f64, f64) {
        let a = self.slot(d.steps) * self.n + i;
        if d.frac == 0.0 {
            return (self.h[a], self.v[a], self.dv[a]);
        }
        let b = self.slot(d.steps + 1) * self.n + i;
        let w = d.frac;
        (
            self.h[a] + w * (self.h[b] - self.h[a]),
            self.v[a] + w * (self.v[b] - self.v[a]),
            self.dv[a] + w * (self.dv[b] - self.dv[a]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_split() {
        assert_eq!(
            Delay::new(0.0, 0.1),
            Delay {
                steps: 0,
                frac: 0.0
            }
        );
        assert_eq!(
            Delay::new(0.3, 0.1),
            Delay {
                steps: 3,
                frac: 0.0
            }
        );
        let d = Delay::new(0.25, 0.1);
        assert_eq!(d.steps, 2);
        assert!((d.frac - 0.5).abs() < 1e-12);
    }

    #[test]
    fn delayed_state_is_interpolation_of_stored_states() {
        // one vehicle whose inputs at step k are known functions of k
        let dt = 0.1;
        let d = Delay::new(0.25, dt);
        let mut hist = History::new(1, d);
        let f = |k: usize| (10.0 + k as f64, 2.0 * k as f64, -(k as f64).powi(2));
        let (h0, v0, dv0) = f(0);
        hist.fill(&[h0], &[v0], &[dv0]);
        for k in 1..50 {
            let (h, v, dv) = f(k);
            hist.push(&[h], &[v], &[dv]);
            if k >= 3 {
                // t - tau = (k - 2.5) dt: halfway between steps k-2 and k-3
                let (a, b) = (f(k - 2), f(k - 3));
                let got = hist.delayed(0, d);
                assert!((got.0 - 0.5 * (a.0 + b.0)).abs() < 1e-12);
                assert!((got.1 - 0.5 * (a.1 + b.1)).abs() < 1e-12);
                assert!((got.2 - 0.5 * (a.2 + b.2)).abs() < 1e-12);
            }
            // tau = 0 reads the current step
            assert_eq!(hist.delayed(0, Delay::new(0.0, dt)), (h, v, dv));
        }
    }
}
