//! The measures taken after every step: each vehicle's speed range and
//! whether it is stopped, and the run's stops, least headway and least time
//! to collision. Minima, maxima and a count do not depend on the order the
//! vehicles are visited in, so a threaded run splits them into chunks of
//! vehicles with the same result (docs/architecture.md, "Threads").

use super::State;

/// Closing speed below which a pair is not counted for the time to
/// collision (m/s): round-off in a uniform flow would give absurd TTCs.
pub const MIN_CLOSING_SPEED: f64 = 1e-3;
/// Speed below which a vehicle counts as stopped (m/s).
pub const STOP_SPEED: f64 = 0.1;

/// What every step adds to.
pub(super) struct Extremes {
    pub(super) vmin: Vec<f64>,
    pub(super) vmax: Vec<f64>,
    stopped: Vec<bool>,
    pub(super) run: Totals,
}

/// The run-wide part: stops, least headway and least time to collision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Totals {
    pub(super) stops: usize,
    pub(super) min_h: f64,
    pub(super) min_ttc: f64,
}

impl Totals {
    const NONE: Totals = Totals {
        stops: 0,
        min_h: f64::INFINITY,
        min_ttc: f64::INFINITY,
    };

    fn join(self, o: Totals) -> Totals {
        Totals {
            stops: self.stops + o.stops,
            min_h: self.min_h.min(o.min_h),
            min_ttc: self.min_ttc.min(o.min_ttc),
        }
    }
}

/// The vehicles `..len` of one chunk.
struct Part<'a> {
    v: &'a [f64],
    h: &'a [f64],
    dv: &'a [f64],
    leader_len: &'a [f64],
    vmin: &'a mut [f64],
    vmax: &'a mut [f64],
    stopped: &'a mut [bool],
}

/// Fewest vehicles a part is split below (as the engine's step).
const MIN_PART: usize = 10_000;

impl Extremes {
    pub(super) fn new(n: usize) -> Extremes {
        Extremes {
            vmin: vec![f64::INFINITY; n],
            vmax: vec![f64::NEG_INFINITY; n],
            stopped: vec![false; n],
            run: Totals::NONE,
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
            vmin: &mut self.vmin[..n],
            vmax: &mut self.vmax[..n],
            stopped: &mut self.stopped[..n],
        };
        self.run = self.run.join(part.observe(first, parts));
    }
}

impl Part<'_> {
    fn observe(self, first: bool, parts: usize) -> Totals {
        let n = self.v.len();
        if parts > 1 && n >= 2 * MIN_PART {
            let (a, b) = self.split(n * (parts / 2) / parts);
            let (ta, tb) = rayon::join(
                || a.observe(first, parts / 2),
                || b.observe(first, parts - parts / 2),
            );
            return ta.join(tb);
        }
        let mut t = Totals::NONE;
        for i in 0..n {
            let v = self.v[i];
            self.vmin[i] = self.vmin[i].min(v);
            self.vmax[i] = self.vmax[i].max(v);
            let stopped = v < STOP_SPEED;
            if stopped && !self.stopped[i] && !first {
                t.stops += 1;
            }
            self.stopped[i] = stopped;
            let h = self.h[i];
            if h.is_finite() {
                t.min_h = t.min_h.min(h);
                let closing = -self.dv[i];
                if closing > MIN_CLOSING_SPEED {
                    let gap = (h - self.leader_len[i]).max(0.0);
                    t.min_ttc = t.min_ttc.min(gap / closing);
                }
            }
        }
        t
    }

    fn split(self, mid: usize) -> (Self, Self) {
        let (vmin0, vmin1) = self.vmin.split_at_mut(mid);
        let (vmax0, vmax1) = self.vmax.split_at_mut(mid);
        let (s0, s1) = self.stopped.split_at_mut(mid);
        let left = Part {
            v: &self.v[..mid],
            h: &self.h[..mid],
            dv: &self.dv[..mid],
            leader_len: &self.leader_len[..mid],
            vmin: vmin0,
            vmax: vmax0,
            stopped: s0,
        };
        let right = Part {
            v: &self.v[mid..],
            h: &self.h[mid..],
            dv: &self.dv[mid..],
            leader_len: &self.leader_len[mid..],
            vmin: vmin1,
            vmax: vmax1,
            stopped: s1,
        };
        (left, right)
    }
}
