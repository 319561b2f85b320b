//! Reaction delays: a ring buffer of the perceived inputs `(h, v, dv)` of
//! every vehicle, read back `tau` seconds late with linear interpolation.

/// Ring buffer of past steps for `n` vehicles. Slot-major, and within a
/// slot each vehicle's `[h, v, dv]` together, so one delayed read touches
/// one cache line per slot. As many slots as the longest delay needs and
/// no spare: a step writes each vehicle's new entry over its oldest, which
/// only its own law reads, and every law runs before any update. A read
/// finds its slot in `rows`, renewed once a step, so the count need not be
/// a power of two (9 slots a vehicle, not 16, for the I-80 drivers' delays
/// up to 0.78 s).
#[derive(Debug, Clone)]
pub struct History {
    n: usize,
    /// Slot count.
    cap: usize,
    /// Slot holding the most recent step.
    head: usize,
    /// `rows[k]`: where the slot `k` steps before the newest begins.
    rows: Vec<usize>,
    data: Vec<[f64; 3]>,
    /// [`History::streams`].
    stream: bool,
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

    /// The delay in seconds at step `dt`.
    pub fn seconds(self, dt: f64) -> f64 {
        (self.steps as f64 + self.frac) * dt
    }
}

impl History {
    /// A buffer deep enough for `max_delay`.
    pub fn new(n: usize, max_delay: Delay) -> History {
        // the newest and the two around the longest delay: lags 0 to
        // steps + 1, the oldest written over by the next step
        let cap = max_delay.steps + 2;
        let mut hist = History {
            n,
            cap,
            head: 0,
            rows: vec![0; cap],
            // a quarter of a gigabyte for a million vehicles
            data: vec![[0.0; 3]; n * cap],
            stream: n * cap * std::mem::size_of::<[f64; 3]>() >= super::stream::STREAM_FROM,
        };
        hist.renew_rows();
        hist
    }

    /// Whether steps store their entries past the caches: lines this
    /// large are evicted before a delay reads them back (sim/stream.rs).
    pub fn streams(&self) -> bool {
        self.stream
    }

    /// Store past the caches whatever the size, to test that path.
    #[cfg(test)]
    pub(super) fn stream_anyway(&mut self) {
        self.stream = true;
    }

    /// `rows` for the present `head`.
    fn renew_rows(&mut self) {
        let (cap, head, n) = (self.cap, self.head, self.n);
        for (k, row) in self.rows.iter_mut().enumerate() {
            *row = (head + cap - k) % cap * n;
        }
    }

    /// Fill every slot with the current inputs: before t = 0 the road is
    /// taken to have been in its initial state.
    pub fn fill(&mut self, h: &[f64], v: &[f64], dv: &[f64]) {
        for s in 0..self.cap {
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
        if self.head + 1 == self.cap {
            0
        } else {
            self.head + 1
        }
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
        // the slot k back from the new head is k - 1 back from the old one,
        // and the oldest is the new head
        self.rows.rotate_right(1);
    }

    /// Inputs of vehicle `i` delayed by `d` ([`Lines::delayed`]).
    #[inline(always)]
    pub fn delayed(&self, i: usize, d: Delay) -> (f64, f64, f64) {
        self.lines(0).delayed(i, d)
    }

    /// The delay lines of vehicles `from..`, read-only, indexed from 0: a
    /// chunk of a threaded step reads through its own.
    #[inline(always)]
    pub fn lines(&self, from: usize) -> Lines<'_> {
        Lines {
            data: &self.data[from..],
            rows: &self.rows,
            width: self.n - from,
        }
    }

    /// Every vehicle's entry in `slot`, to be written (a threaded step
    /// splits it between its chunks).
    pub fn row_mut(&mut self, slot: usize) -> &mut [[f64; 3]] {
        &mut self.data[slot * self.n..(slot + 1) * self.n]
    }
}

/// Four vehicles' newer and older stored steps ([`Lines::around4`]).
pub type RowPairs4<'a> = ([&'a [f64; 3]; 4], [&'a [f64; 3]; 4]);

/// A read-only view of the delay lines from one vehicle on
/// ([`History::lines`]).
#[derive(Debug, Clone, Copy)]
pub struct Lines<'a> {
    data: &'a [[f64; 3]],
    rows: &'a [usize],
    /// Vehicles of a slot in the view: `data` ends `width` entries past
    /// the largest entry of `rows`, where the last slot begins.
    width: usize,
}

impl<'a> Lines<'a> {
    /// The same lines from vehicle `from` of this view on.
    pub fn from(self, from: usize) -> Lines<'a> {
        Lines {
            data: &self.data[from..],
            width: self.width - from,
            ..self
        }
    }

    /// The stored inputs of vehicles `i..i + 4`, `back` steps before the
    /// newest.
    #[inline(always)]
    pub fn four(&self, back: usize, i: usize) -> &'a [[f64; 3]; 4] {
        let at = self.rows[back] + i;
        self.data[at..at + 4].try_into().expect("four rows")
    }

    /// The two stored steps around each of vehicles `i..i + 4`'s delays
    /// `d`, the newer ones first ([`Lines::delayed`] of each, unweighted).
    #[inline(always)]
    pub fn around4(&self, i: usize, d: &[Delay; 4]) -> RowPairs4<'a> {
        // written out: `array::from_fn` here is not inlined
        let (rows, data) = (self.rows, self.data);
        let s = d.map(|d| d.steps);
        // one test for the eight reads instead of two each (a tenth of a
        // ring of inventory drivers' instructions): every step named is in
        // `rows`, and vehicle `i + 3` in every slot
        let inside = s
            .iter()
            .fold(i + 3 < self.width, |ok, &s| ok & (s + 1 < rows.len()));
        assert!(inside, "a delay beyond the delay lines");
        // SAFETY: `back <= s[k] + 1 < rows.len()`, and `rows[back] + i + k`
        // is below the largest entry of `rows` plus `width`, the end of
        // `data`
        let row = |k: usize, back: usize| unsafe {
            data.get_unchecked(*rows.get_unchecked(back) + i + k)
        };
        (
            [row(0, s[0]), row(1, s[1]), row(2, s[2]), row(3, s[3])],
            [
                row(0, s[0] + 1),
                row(1, s[1] + 1),
                row(2, s[2] + 1),
                row(3, s[3] + 1),
            ],
        )
    }

    /// Inputs of vehicle `i` delayed by `d`: the two stored steps around
    /// `t - tau`, linearly interpolated (exactly the newer one when `frac = 0`).
    #[inline(always)]
    pub fn delayed(&self, i: usize, d: Delay) -> (f64, f64, f64) {
        let a = self.data[self.rows[d.steps] + i];
        if d.frac == 0.0 {
            return (a[0], a[1], a[2]);
        }
        let b = self.data[self.rows[d.steps + 1] + i];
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

    /// Over many laps of a buffer whose slot count is no power of two, each
    /// of three vehicles with its own delay (the longest sizing the buffer)
    /// reads its inputs of `tau` ago, interpolated, also through a view of
    /// the vehicles from the second on.
    #[test]
    fn every_delay_reads_its_past_over_many_laps() {
        let dt = 0.1;
        let taus = [0.78, 0.25, 0.4];
        let delays = taus.map(|t| Delay::new(t, dt));
        let mut hist = History::new(3, delays[0]);
        assert_eq!(hist.cap, 9);
        let f = |k: usize, i: usize| {
            let k = k as f64 + 100.0 * i as f64;
            (k, 2.0 * k, -0.5 * k)
        };
        let row = |k| {
            let r: [(f64, f64, f64); 3] = [f(k, 0), f(k, 1), f(k, 2)];
            let col = |c: fn(&(f64, f64, f64)) -> f64| r.iter().map(c).collect::<Vec<_>>();
            (col(|x| x.0), col(|x| x.1), col(|x| x.2))
        };
        let (h, v, dv) = row(0);
        hist.fill(&h, &v, &dv);
        for k in 1..200 {
            let (h, v, dv) = row(k);
            hist.push(&h, &v, &dv);
            for (i, (&tau, &d)) in taus.iter().zip(&delays).enumerate() {
                // inputs are linear in k, so the interpolation is exact;
                // before step 0 they are those of step 0
                let b = (k as f64 - tau / dt).max(0.0) + 100.0 * i as f64;
                let want = (b, 2.0 * b, -0.5 * b);
                let got = hist.delayed(i, d);
                let via = if i >= 1 {
                    hist.lines(1).delayed(i - 1, d)
                } else {
                    got
                };
                for (g, w) in [(got.0, want.0), (got.1, want.1), (got.2, want.2)] {
                    assert!((g - w).abs() < 1e-9, "k {k} vehicle {i}: {g} against {w}");
                }
                assert_eq!(got, via);
            }
        }
    }

    /// Four vehicles' rows of their own delays are the rows `delayed`
    /// interpolates, for every group of a view of the vehicles from the
    /// second on, up to the last four; a delay deeper than the lines stops.
    #[test]
    fn rows_of_four_delays_are_each_vehicles_own() {
        let dt = 0.1;
        let taus = [0.0, 0.25, 0.5, 0.78, 0.1, 0.3, 0.65];
        let delays: Vec<Delay> = taus.iter().map(|&t| Delay::new(t, dt)).collect();
        let mut hist = History::new(taus.len(), Delay::new(0.78, dt));
        let state = |k: usize, i: usize| (k as f64 + 10.0 * i as f64, k as f64 * 0.5, i as f64);
        let col = |k: usize, c: usize| -> Vec<f64> {
            let s = |i| state(k, i);
            (0..taus.len())
                .map(|i| [s(i).0, s(i).1, s(i).2][c])
                .collect()
        };
        hist.fill(&col(0, 0), &col(0, 1), &col(0, 2));
        for k in 1..40 {
            hist.push(&col(k, 0), &col(k, 1), &col(k, 2));
            let view = hist.lines(1);
            for j in 0..=taus.len() - 1 - 4 {
                let d: [Delay; 4] = delays[1 + j..5 + j].try_into().unwrap();
                let (a, b) = view.around4(j, &d);
                for l in 0..4 {
                    let want = view.delayed(j + l, Delay { frac: 0.0, ..d[l] });
                    assert_eq!((a[l][0], a[l][1], a[l][2]), want);
                    let older = Delay {
                        steps: d[l].steps + 1,
                        frac: 0.0,
                    };
                    assert_eq!((b[l][0], b[l][1], b[l][2]), view.delayed(j + l, older));
                }
            }
        }
        let deep = [Delay {
            steps: 9,
            frac: 0.0,
        }; 4];
        let lines = hist.lines(0);
        assert!(std::panic::catch_unwind(|| lines.around4(0, &deep)).is_err());
        let fine = [Delay {
            steps: 0,
            frac: 0.0,
        }; 4];
        assert!(std::panic::catch_unwind(|| lines.around4(4, &fine)).is_err());
    }
}
