//! Reaction delays: a ring buffer of the perceived inputs `(h, v, dv)` of
//! every vehicle, read back `tau` seconds late with linear interpolation.

/// Ring buffer of past steps for `n` vehicles. Slot-major, and within a
/// slot each vehicle's `[h, v, dv]` together, so one delayed read touches
/// one cache line per slot. The slot count is a power of two (index by
/// mask) with one spare slot, so the engine can write the new step while
/// vehicles still read the old ones.
#[derive(Debug, Clone)]
pub struct History {
    n: usize,
    mask: usize,
    /// Slot holding the most recent step.
    head: usize,
    data: Vec<[f64; 3]>,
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
    /// A buffer deep enough for `max_delay`.
    pub fn new(n: usize, max_delay: Delay) -> History {
        // two slots for the interpolation, one being written
        let cap = (max_delay.steps + 3).next_power_of_two();
        History {
            n,
            mask: cap - 1,
            head: 0,
            data: vec![[0.0; 3]; n * cap],
        }
    }

    /// Fill every slot with the current inputs: before t = 0 the road is
    /// taken to have been in its initial state.
    pub fn fill(&mut self, h: &[f64], v: &[f64], dv: &[f64]) {
        for s in 0..=self.mask {
            for i in 0..self.n {
                self.data[s * self.n + i] = [h[i], v[i], dv[i]];
            }
        }
    }

    /// Store a whole step's inputs as the newest slot.
    pub fn push(&mut self, h: &[f64], v: &[f64], dv: &[f64]) {
        let next = self.next_slot();
        for i in 0..self.n {
            self.data[next * self.n + i] = [h[i], v[i], dv[i]];
        }
        self.advance();
    }

    /// The slot the next step goes into (not read by any delay).
    #[inline(always)]
    pub fn next_slot(&self) -> usize {
        (self.head + 1) & self.mask
    }

    /// Write vehicle `i`'s inputs into `slot` (from [`History::next_slot`]).
    #[inline(always)]
    pub fn write(&mut self, slot: usize, i: usize, h: f64, v: f64, dv: f64) {
        self.data[slot * self.n + i] = [h, v, dv];
    }

    /// Make the next slot the newest, once all vehicles are written.
    #[inline(always)]
    pub fn advance(&mut self) {
        self.head = self.next_slot();
    }

    /// Inputs of vehicle `i` delayed by `d`: the two stored steps around
    /// `t - tau`, linearly interpolated (exactly the newer one when `frac = 0`).
    #[inline(always)]
    pub fn delayed(&self, i: usize, d: Delay) -> (f64, f64, f64) {
        let a = self.data[(self.head.wrapping_sub(d.steps) & self.mask) * self.n + i];
        if d.frac == 0.0 {
            return (a[0], a[1], a[2]);
        }
        let b = self.data[(self.head.wrapping_sub(d.steps + 1) & self.mask) * self.n + i];
        let w = d.frac;
        (
            a[0] + w * (b[0] - a[0]),
            a[1] + w * (b[1] - a[1]),
            a[2] + w * (b[2] - a[2]),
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
