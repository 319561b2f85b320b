//! The measures taken after every step: whether each vehicle is stopped,
//! the first and last vehicles' speed ranges (a platoon's amplification),
//! and the run's stops, least headway and least time to collision. Minima
//! and a count do not depend on the order the vehicles are visited in, so
//! a threaded run splits them into chunks of vehicles with the same result
//! (docs/architecture.md, "Threads"), and the engine may take them in its
//! update pass instead of a pass of their own (a [`Watch`];
//! docs/architecture.md, "Measures in the update pass").

use super::State;

/// Closing speed below which a pair is not counted for the time to
/// collision (m/s): round-off in a uniform flow would give absurd TTCs.
pub const MIN_CLOSING_SPEED: f64 = 1e-3;
/// Speed below which a vehicle counts as stopped (m/s).
pub const STOP_SPEED: f64 = 0.1;

/// What every step adds to. Only the first and last vehicles' speed ranges
/// are kept: the amplification is the only measure made of ranges, and it
/// compares those two (a range for every vehicle was 32 bytes a
/// vehicle-step read and written for nothing).
pub(super) struct Extremes {
    pub(super) head: Range,
    pub(super) tail: Range,
    stopped: Vec<bool>,
    pub(super) run: Totals,
    /// What the vehicles of a watched step add (`watch`).
    step: Totals,
}

/// Where the engine puts a step's per-vehicle measures when it takes them
/// in its update pass: each vehicle's stopped flag of the last state
/// observed, renewed, and the totals the vehicles add to
/// ([`Totals::add`]).
pub(super) struct Watch<'w> {
    pub(super) stopped: &'w mut [bool],
    pub(super) seen: &'w mut Totals,
}

impl Watch<'_> {
    /// The same watch, borrowed for a shorter while.
    pub(super) fn reborrow(&mut self) -> Watch<'_> {
        Watch {
            stopped: &mut *self.stopped,
            seen: &mut *self.seen,
        }
    }

    /// Vehicle `i`'s measures ([`Totals::add`]).
    #[inline(always)]
    pub(super) fn add(&mut self, i: usize, vhd: [f64; 4]) {
        self.seen.add(vhd, &mut self.stopped[i]);
    }
}

/// The least and greatest speed seen (a NaN speed is ignored, as
/// `f64::min` and `f64::max` ignore it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Range {
    pub(super) min: f64,
    pub(super) max: f64,
}

impl Range {
    const NONE: Range = Range {
        min: f64::INFINITY,
        max: f64::NEG_INFINITY,
    };

    fn add(&mut self, v: f64) {
        self.min = self.min.min(v);
        self.max = self.max.max(v);
    }

    /// Half the range: the amplitude of the speed's oscillation.
    pub(super) fn amplitude(&self) -> f64 {
        0.5 * (self.max - self.min)
    }
}

/// The run-wide part: stops, least headway and least time to collision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Totals {
    pub(super) stops: usize,
    pub(super) min_h: f64,
    pub(super) min_ttc: f64,
}

impl Totals {
    pub(super) const NONE: Totals = Totals {
        stops: 0,
        min_h: f64::INFINITY,
        min_ttc: f64::INFINITY,
    };

    pub(super) fn join(self, o: Totals) -> Totals {
        Totals {
            stops: self.stops + o.stops,
            min_h: self.min_h.min(o.min_h),
            min_ttc: self.min_ttc.min(o.min_ttc),
        }
    }

    /// One vehicle's speed, headway, speed difference and leader's length
    /// `[v, h, dv, ll]`, its flag `stopped` of the last state observed
    /// renewed: a stop where it was moving, the headway where finite, and
    /// the time to collision where it closes in.
    #[inline(always)]
    pub(super) fn add(&mut self, [v, h, dv, ll]: [f64; 4], stopped: &mut bool) {
        let now = v < STOP_SPEED;
        if now && !*stopped {
            self.stops += 1;
        }
        *stopped = now;
        if h.is_finite() {
            self.min_h = self.min_h.min(h);
            let closing = -dv;
            if closing > MIN_CLOSING_SPEED {
                let gap = (h - ll).max(0.0);
                self.min_ttc = self.min_ttc.min(gap / closing);
            }
        }
    }
}

/// The vehicles `..len` of one chunk.
struct Part<'a> {
    v: &'a [f64],
    h: &'a [f64],
    dv: &'a [f64],
    leader_len: &'a [f64],
    stopped: &'a mut [bool],
}

/// Fewest vehicles a part is split below (as the engine's step).
const MIN_PART: usize = 10_000;

impl Extremes {
    pub(super) fn new(n: usize) -> Extremes {
        Extremes {
            head: Range::NONE,
            tail: Range::NONE,
            stopped: vec![false; n],
            run: Totals::NONE,
            step: Totals::NONE,
        }
    }

    /// Add the state `sim`, in `parts` chunks on rayon's pool; the first
    /// state observed counts no stop (a vehicle at rest from the start has
    /// not stopped).
    pub(super) fn observe(&mut self, sim: &State<'_>, first: bool, parts: usize) {
        let n = sim.n();
        let part = Part {
            v: &sim.v[..n],
            h: &sim.h[..n],
            dv: &sim.dv[..n],
            leader_len: &sim.leader_len[..n],
            stopped: &mut self.stopped[..n],
        };
        self.step = part.tally(parts);
        self.watched(sim, first);
    }

    /// Where the engine's next step puts its vehicles' measures; then
    /// [`Extremes::watched`] with the new state.
    pub(super) fn watch(&mut self) -> Watch<'_> {
        self.step = Totals::NONE;
        Watch {
            stopped: &mut self.stopped,
            seen: &mut self.step,
        }
    }

    /// Each vehicle's stopped flag of the last state observed.
    #[cfg(test)]
    pub(super) fn stopped(&self) -> &[bool] {
        &self.stopped
    }

    /// Add the state `sim`, whose vehicles' measures are taken (the first
    /// state observed counts no stop).
    pub(super) fn watched(&mut self, sim: &State<'_>, first: bool) {
        let n = sim.n();
        if n > 0 {
            self.head.add(sim.v[0]);
            self.tail.add(sim.v[n - 1]);
        }
        if first {
            self.step.stops = 0;
        }
        self.run = self.run.join(self.step);
    }
}

impl Part<'_> {
    fn tally(mut self, parts: usize) -> Totals {
        let n = self.v.len();
        if parts > 1 && n >= 2 * MIN_PART {
            let (a, b) = self.split(n * (parts / 2) / parts);
            let (ta, tb) = rayon::join(|| a.tally(parts / 2), || b.tally(parts - parts / 2));
            return ta.join(tb);
        }
        if cfg!(lanes4) && n >= 4 {
            // SAFETY: `avx` is compiled with the features its instructions
            // need wherever cfg `lanes4` is set
            unsafe { avx::scan(&mut self) }
        } else {
            self.scan()
        }
    }

    /// Every vehicle, one at a time.
    fn scan(&mut self) -> Totals {
        let mut t = Totals::NONE;
        for i in 0..self.v.len() {
            let vhd = [self.v[i], self.h[i], self.dv[i], self.leader_len[i]];
            t.add(vhd, &mut self.stopped[i]);
        }
        t
    }

    fn split(self, mid: usize) -> (Self, Self) {
        let (s0, s1) = self.stopped.split_at_mut(mid);
        let left = Part {
            v: &self.v[..mid],
            h: &self.h[..mid],
            dv: &self.dv[..mid],
            leader_len: &self.leader_len[..mid],
            stopped: s0,
        };
        let right = Part {
            v: &self.v[mid..],
            h: &self.h[mid..],
            dv: &self.dv[mid..],
            leader_len: &self.leader_len[mid..],
            stopped: s1,
        };
        (left, right)
    }
}

/// Without AVX2 and FMA: never called (cfg `lanes4` is not set).
#[cfg(not(lanes4))]
mod avx {
    pub(super) unsafe fn scan(_: &mut super::Part<'_>) -> super::Totals {
        unreachable!("the four-lane scan without AVX2")
    }
}

/// [`Totals::add`] four vehicles at a time: every lane's tests are the
/// scalar one's, and the minima are the same values, found lane by lane,
/// whose order does not change a minimum (of a +0 and a -0, the sign kept
/// may differ).
#[cfg(lanes4)]
pub(super) mod avx {
    use super::super::flags;
    use super::{Part, Totals, MIN_CLOSING_SPEED, STOP_SPEED};
    use std::arch::x86_64::*;

    /// The lanes' minima and the stops counted.
    pub(in super::super) struct Acc {
        min_h: __m256d,
        min_ttc: __m256d,
        stops: u32,
    }

    impl Acc {
        #[inline(always)]
        pub(in super::super) unsafe fn new() -> Acc {
            let inf = _mm256_set1_pd(f64::INFINITY);
            Acc {
                min_h: inf,
                min_ttc: inf,
                stops: 0,
            }
        }

        /// Vehicles `i..i + 4`, their flags in `stopped[i..i + 4]`: each
        /// lane [`Totals::add`] of `[v, h, dv, ll]`.
        #[inline(always)]
        pub(in super::super) unsafe fn add4(
            &mut self,
            stopped: &mut [bool],
            i: usize,
            [v, h, dv, ll]: [__m256d; 4],
        ) {
            let inf = _mm256_set1_pd(f64::INFINITY);
            let abs = _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX));
            // four flags as four bits: bit k vehicle i + k
            let now = _mm256_cmp_pd::<_CMP_LT_OQ>(v, _mm256_set1_pd(STOP_SPEED));
            let now = _mm256_movemask_pd(now) as u32;
            let cell = stopped[i..i + 4].as_mut_ptr() as *mut [u8; 4];
            let was = flags::to_bits(u32::from_le_bytes(cell.read_unaligned()));
            self.stops += (now & !was).count_ones();
            cell.write_unaligned(flags::to_bytes(now).to_le_bytes());
            let finite = _mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_and_pd(h, abs), inf);
            self.min_h = _mm256_min_pd(_mm256_blendv_pd(inf, h, finite), self.min_h);
            // -dv as Rust negates: the sign bit flipped
            let closing = _mm256_xor_pd(dv, _mm256_set1_pd(-0.0));
            let close = _mm256_set1_pd(MIN_CLOSING_SPEED);
            let counted = _mm256_and_pd(finite, _mm256_cmp_pd::<_CMP_GT_OQ>(closing, close));
            // (h - len).max(0.0): `0 > x ? 0 : x` (x is not NaN where counted)
            let gap = _mm256_max_pd(_mm256_setzero_pd(), _mm256_sub_pd(h, ll));
            let ttc = _mm256_div_pd(gap, closing);
            self.min_ttc = _mm256_min_pd(_mm256_blendv_pd(inf, ttc, counted), self.min_ttc);
        }

        #[inline(always)]
        pub(in super::super) unsafe fn totals(self) -> Totals {
            let least = |x: __m256d| {
                let mut l = [0.0; 4];
                _mm256_storeu_pd(l.as_mut_ptr(), x);
                l.into_iter().fold(f64::INFINITY, f64::min)
            };
            Totals {
                stops: self.stops as usize,
                min_h: least(self.min_h),
                min_ttc: least(self.min_ttc),
            }
        }
    }

    /// [`Part::scan`] of every vehicle, four at a time, the last four again
    /// where their count is not a multiple of four (a vehicle seen twice
    /// in a step changes nothing: a minimum seen twice is the same, and its
    /// stop was counted the first time).
    #[inline(always)]
    pub(super) unsafe fn scan(p: &mut Part<'_>) -> Totals {
        let n = p.v.len();
        assert!(n >= 4 && n <= p.stopped.len());
        assert!(n <= p.h.len() && n <= p.dv.len() && n <= p.leader_len.len());
        let at = |x: &[f64], i: usize| _mm256_loadu_pd(x.as_ptr().add(i));
        let mut acc = Acc::new();
        let mut next = 0;
        while next < n {
            // the last group ends at n, overlapping the one before
            let i = next.min(n - 4);
            next += 4;
            let vhd = [at(p.v, i), at(p.h, i), at(p.dv, i), at(p.leader_len, i)];
            acc.add4(p.stopped, i, vhd);
        }
        acc.totals()
    }
}

#[cfg(test)]
mod tests {
    use super::super::Topology;
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A value of `x`'s kind, or now and then one the scan must handle:
    /// NaN, an infinity, a zero of either sign or a threshold.
    fn odd(rng: &mut impl Rng, x: f64, edge: f64) -> f64 {
        match rng.random_range(0..40) {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => f64::NEG_INFINITY,
            3 => 0.0,
            4 => -0.0,
            5 => edge,
            _ => x,
        }
    }

    #[test]
    fn four_at_a_time_is_the_scalar_scan() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for n in [0, 3, 4, 5, 8, 22, 61, 1000] {
            let mut state = [Extremes::new(n), Extremes::new(n)];
            for step in 0..200 {
                let mut draw = |lo: f64, hi: f64, edge: f64| -> Vec<f64> {
                    (0..n)
                        .map(|_| {
                            let x = rng.random_range(lo..hi);
                            odd(&mut rng, x, edge)
                        })
                        .collect()
                };
                let v = draw(-0.5, 1.0, STOP_SPEED);
                let h = draw(-2.0, 30.0, 4.5);
                let dv = draw(-5.0, 5.0, -MIN_CLOSING_SPEED);
                let len = vec![4.5; n];
                let mut totals = [Totals::NONE; 2];
                for (k, (e, t)) in state.iter_mut().zip(&mut totals).enumerate() {
                    let mut part = Part {
                        v: &v,
                        h: &h,
                        dv: &dv,
                        leader_len: &len,
                        stopped: &mut e.stopped,
                    };
                    *t = if k == 0 { part.scan() } else { part.tally(1) };
                }
                let [a, b] = &state;
                assert_eq!(a.stopped, b.stopped, "n {n} step {step}");
                assert_eq!(totals[0], totals[1], "n {n} step {step}");
            }
        }
    }

    #[test]
    fn head_and_tail_ranges_are_the_speeds_seen() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let topology = Topology::Straight {
            leader: super::super::LeaderProfile::Constant { speed: 10.0 },
        };
        for n in [1, 2, 5, 22] {
            let mut e = Extremes::new(n);
            let (mut first, mut last) = (Vec::new(), Vec::new());
            for step in 0..300 {
                let v: Vec<f64> = (0..n)
                    .map(|_| {
                        let x = rng.random_range(-1.0..30.0);
                        odd(&mut rng, x, STOP_SPEED)
                    })
                    .collect();
                let z = vec![10.0; n];
                let state = State {
                    t: step as f64,
                    dt: 1.0,
                    topology: &topology,
                    x: &z,
                    v: &v,
                    h: &z,
                    dv: &z,
                    leader_len: &z,
                    kind: &[],
                    collisions: &[],
                };
                e.observe(&state, step == 0, 1);
                first.push(v[0]);
                last.push(v[n - 1]);
            }
            let range = |x: &[f64]| {
                let seen: Vec<f64> = x.iter().copied().filter(|v| !v.is_nan()).collect();
                let min = seen
                    .iter()
                    .copied()
                    .fold(f64::INFINITY, |a, b| if b < a { b } else { a });
                let max = seen
                    .iter()
                    .copied()
                    .fold(f64::NEG_INFINITY, |a, b| if b > a { b } else { a });
                Range { min, max }
            };
            assert_eq!(e.head, range(&first), "n {n}");
            assert_eq!(e.tail, range(&last), "n {n}");
        }
    }
}
