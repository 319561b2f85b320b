//! One step's pass over the vehicles: every law, then every update (the
//! engine's hot loop, monomorphised per delay, update rule, safety rule and
//! noise; docs/safety.md).

use super::driver::capped;
use super::external::External;
use super::extremes::{Totals, Watch};
use super::history::Lines;
use super::road::{self, check_collision};
use super::{integrate, lanes, update4, Collision, Delay, History, UpdateRule};
use crate::model::{Model, SafeSpeed};

/// The slices one step works on.
pub(super) struct Pass<'a> {
    pub(super) x: &'a mut [f64],
    pub(super) v: &'a mut [f64],
    pub(super) a: &'a mut [f64],
    pub(super) h: &'a mut [f64],
    pub(super) dv: &'a mut [f64],
    pub(super) leader_len: &'a [f64],
    pub(super) model: &'a [Model],
    pub(super) constant_behind: &'a [f64],
    pub(super) delay: &'a [Delay],
    pub(super) a_lo: &'a [f64],
    pub(super) a_hi: &'a [f64],
    /// Each vehicle's safety rule and current noise term (`driver`).
    pub(super) safety: &'a [SafeSpeed],
    pub(super) xi: &'a [f64],
    /// Runs of one kind of driver (sim/runs.rs).
    pub(super) runs: &'a [u8],
    /// Whether FVDM drivers share the road with drivers of other laws
    /// (`laws`).
    pub(super) mixed: bool,
    pub(super) v_star: &'a [f64],
    pub(super) dt: f64,
}

/// Where a step's headway checks go: whether each vehicle was overlapping
/// its leader, the new collisions, and the time they begin; and its
/// measures, if the step is watched.
pub(super) struct Hits<'a> {
    pub(super) in_collision: &'a mut [bool],
    pub(super) collisions: &'a mut Vec<Collision>,
    pub(super) t_new: f64,
    pub(super) watch: Option<Watch<'a>>,
}

/// A way of running a step's passes, generic in the loop's variant, so
/// that one table ([`dispatch`]) picks the monomorphised loop for all.
pub(super) trait Variant {
    fn go<const DELAYED: bool, const BALLISTIC: bool, const CAP: bool, const NOISE: bool>(self);
}

/// Run `v` as the loop for a delay line's presence, update rule, safety
/// rule (`cap`) and noise (`noisy`), so the loop carries no per-vehicle
/// branch on any. Noise runs cap too (some drivers may have a rule); rules
/// without noise skip the noise term.
#[inline(always)]
pub(super) fn dispatch(
    delayed: bool,
    rule: UpdateRule,
    (cap, noisy): (bool, bool),
    v: impl Variant,
) {
    use UpdateRule::{Ballistic, Euler};
    match (delayed, rule) {
        (true, Ballistic) if noisy => v.go::<true, true, true, true>(),
        (true, Euler) if noisy => v.go::<true, false, true, true>(),
        (false, Ballistic) if noisy => v.go::<false, true, true, true>(),
        (false, Euler) if noisy => v.go::<false, false, true, true>(),
        (true, Ballistic) if cap => v.go::<true, true, true, false>(),
        (true, Euler) if cap => v.go::<true, false, true, false>(),
        (false, Ballistic) if cap => v.go::<false, true, true, false>(),
        (false, Euler) if cap => v.go::<false, false, true, false>(),
        (true, Ballistic) => v.go::<true, true, false, false>(),
        (true, Euler) => v.go::<true, false, false, false>(),
        (false, Ballistic) => v.go::<false, true, false, false>(),
        (false, Euler) => v.go::<false, false, false, false>(),
    }
}

/// The one-thread step: [`Pass::run`] with its hook, `WATCHED` or not.
struct Seq<'p, 'a, 'h, F, const WATCHED: bool> {
    pass: &'p mut Pass<'a>,
    first: usize,
    hist: Option<&'h mut History>,
    hits: Hits<'h>,
    between: F,
}

impl<F: FnOnce(lanes::ViewIn<'_>), const W: bool> Variant for Seq<'_, '_, '_, F, W> {
    #[inline(always)]
    fn go<const DELAYED: bool, const BALLISTIC: bool, const CAP: bool, const NOISE: bool>(self) {
        let Seq {
            pass,
            first,
            hist,
            hits,
            between,
        } = self;
        pass.run::<DELAYED, BALLISTIC, CAP, NOISE, W>(first, hist, hits, between)
    }
}

impl<'a> Pass<'a> {
    /// [`Pass::run`] with SUMO's look-ahead between laws and updates, out of
    /// line so that the normal runs' code does not change.
    #[inline(never)]
    pub(super) fn run_viewed(
        mut self,
        first: usize,
        (hist, hits): (Option<&mut History>, Hits<'_>),
        rule: UpdateRule,
        see: impl Fn(lanes::ViewIn<'_>),
    ) -> Self {
        // SUMO's drivers have no cavsim safety rule or noise: raw laws
        self.run_hooked(first, (hist, hits), rule, (false, false), &see);
        self
    }

    /// [`Pass::run_any`] with the CAVs' accelerations imposed between laws
    /// and updates, out of line so that the normal runs' code does not
    /// change.
    #[inline(never)]
    pub(super) fn run_imposed(
        mut self,
        first: usize,
        (hist, hits): (Option<&mut History>, Hits<'_>),
        rule: UpdateRule,
        flags: (bool, bool),
        external: &External,
    ) -> Self {
        let impose = |st: lanes::ViewIn<'_>| external.impose(st);
        self.run_hooked(first, (hist, hits), rule, flags, impose);
        self
    }

    /// [`Pass::run_any`] of a hooked step (out of line), watched if `hits`
    /// carries a watch.
    #[inline(always)]
    fn run_hooked(
        &mut self,
        first: usize,
        on: (Option<&mut History>, Hits<'_>),
        rule: UpdateRule,
        flags: (bool, bool),
        between: impl FnOnce(lanes::ViewIn<'_>),
    ) {
        if on.1.watch.is_some() {
            self.run_any::<true>(first, on, rule, flags, between)
        } else {
            self.run_any::<false>(first, on, rule, flags, between)
        }
    }

    /// [`Pass::run`] in the loop for the delay, update rule and flags
    /// ([`dispatch`]), with the measures if `WATCHED`.
    #[inline(always)]
    pub(super) fn run_any<const WATCHED: bool>(
        &mut self,
        first: usize,
        (hist, hits): (Option<&mut History>, Hits<'_>),
        rule: UpdateRule,
        flags: (bool, bool),
        between: impl FnOnce(lanes::ViewIn<'_>),
    ) {
        let delayed = hist.is_some();
        let seq = Seq::<_, WATCHED> {
            pass: self,
            first,
            hist,
            hits,
            between,
        };
        dispatch(delayed, rule, flags, seq)
    }

    /// The same pass, borrowed for a shorter while.
    pub(super) fn reborrow(&mut self) -> Pass<'_> {
        Pass {
            x: &mut *self.x,
            v: &mut *self.v,
            a: &mut *self.a,
            h: &mut *self.h,
            dv: &mut *self.dv,
            ..*self
        }
    }

    /// The two halves of the vehicles, `..mid` and `mid..`, each indexed
    /// from 0 (a threaded step's chunks).
    pub(super) fn split_at(self, mid: usize) -> (Pass<'a>, Pass<'a>) {
        let (x0, x1) = self.x.split_at_mut(mid);
        let (v0, v1) = self.v.split_at_mut(mid);
        let (a0, a1) = self.a.split_at_mut(mid);
        let (h0, h1) = self.h.split_at_mut(mid);
        let (dv0, dv1) = self.dv.split_at_mut(mid);
        let half = |(x, v, a, h, dv), at: usize, to: usize| Pass {
            x,
            v,
            a,
            h,
            dv,
            leader_len: &self.leader_len[at..to],
            model: &self.model[at..to],
            constant_behind: &self.constant_behind[at..to],
            delay: &self.delay[at..to],
            a_lo: &self.a_lo[at..to],
            a_hi: &self.a_hi[at..to],
            safety: &self.safety[at..to],
            xi: &self.xi[at..to],
            runs: &self.runs[at..to],
            mixed: self.mixed,
            v_star: &self.v_star[at..to],
            dt: self.dt,
        };
        let n = self.leader_len.len();
        (
            half((x0, v0, a0, h0, dv0), 0, mid),
            half((x1, v1, a1, h1, dv1), mid, n),
        )
    }

    /// The law of vehicle `i` from its (delayed) inputs; with `NOISE`, plus
    /// its noise; neither capped nor bounded (`laws`).
    #[inline(always)]
    pub(super) fn raw_law<const DELAYED: bool, const NOISE: bool>(
        &self,
        i: usize,
        hist: Option<Lines<'_>>,
    ) -> f64 {
        let (hd, vd, dvd) = match hist {
            Some(hs) if DELAYED => hs.delayed(i, self.delay[i]),
            _ => (self.h[i], self.v[i], self.dv[i]),
        };
        let ll = self.leader_len[i];
        let acc = self.model[i].accel_with(
            hd,
            hd - ll,
            vd,
            dvd,
            self.v_star[i],
            self.constant_behind[i],
        );
        if NOISE {
            return acc + self.xi[i];
        }
        acc
    }

    /// Vehicle `i`'s law `acc` capped by its safety rule, which judges the
    /// present `h[i]`, `v[i]` and `dv[i]` rather than the law's delayed view
    /// (docs/safety.md, "What the rule sees"): the laws run before any
    /// update, so these are still the present ones.
    #[inline(always)]
    pub(super) fn cap(&self, i: usize, acc: f64) -> f64 {
        let (h, v, dv) = (self.h[i], self.v[i], self.dv[i]);
        capped(
            &self.safety[i],
            acc,
            [h, v, dv, self.leader_len[i]],
            self.dt,
        )
    }

    /// Two passes: every law first (independent iterations, so the
    /// processor overlaps their exponentials; with `CAP`, then every cap,
    /// `Pass::accels`), then every update, with
    /// vehicle `i >= 1` getting its new headway right after its update (its
    /// leader `i - 1` being already updated), and its measures if
    /// `WATCHED` (the watch in `hits`; a constant, so that the plain pass
    /// has no trace of it).
    #[inline(always)]
    pub(super) fn run<
        const DELAYED: bool,
        const BALLISTIC: bool,
        const CAP: bool,
        const NOISE: bool,
        const WATCHED: bool,
    >(
        &mut self,
        first: usize,
        hist: Option<&mut History>,
        hits: Hits<'_>,
        between: impl FnOnce(lanes::ViewIn<'_>),
    ) {
        let n = self.x.len();
        let lines = hist.as_deref().map(|hs| hs.lines(0));
        self.accels::<DELAYED, CAP, NOISE>(first, lines);
        // between the laws and the updates: SUMO's look-ahead, if any (slices
        // only, so the pass itself does not escape the loops)
        between(lanes::ViewIn {
            x: self.x,
            v: self.v,
            h: self.h,
            dv: self.dv,
            model: self.model,
            a_lo: self.a_lo,
            a_hi: self.a_hi,
            leader_len: self.leader_len,
            safety: self.safety,
            dt: self.dt,
            a: self.a,
        });
        let slot = hist.as_ref().map(|hs| hs.next_slot()).unwrap_or(0);
        // every slice cut to `n` here, so that the loop needs no bounds check
        // whatever the compiler knows of the pass
        let (x, v, a) = (&mut self.x[..n], &mut self.v[..n], &self.a[..n]);
        let (h, dv, ll) = (&mut self.h[..n], &mut self.dv[..n], &self.leader_len[..n]);
        let mut watch = if WATCHED { hits.watch } else { None };
        if first == 0 {
            update_at::<BALLISTIC>([x, v], a, self.dt, 0);
        }
        // a watched step keeps plain stores (sim/stream.rs)
        let stream = !WATCHED && hist.as_deref().is_some_and(History::streams);
        let out = update4::Sensed {
            h,
            dv,
            leader_len: ll,
            in_collision: &mut hits.in_collision[..n],
            collisions: &mut *hits.collisions,
            rows: hist.filter(|_| DELAYED).map(|hs| hs.row_mut(slot)),
            stream,
            stopped: watch.as_mut().map(|w| &mut *w.stopped),
            base: 0,
            n,
            t_new: hits.t_new,
        };
        let seen = updates_from::<BALLISTIC, WATCHED>([x, v], a, self.dt, out);
        if let Some(w) = watch {
            *w.seen = w.seen.join(seen);
        }
    }
}

/// The updates of `out`'s vehicles from its index 1 on, index 0 already
/// updated (a chunk's first vehicle, whose leader may not be), each with
/// its new headway, speed difference, collision check, delay-line entry
/// and, if `out.stopped`, measures: four at a time, then one by one. The
/// update pass of a one-thread step, and of each chunk of a threaded one
/// (sim/parallel.rs). Returns what the vehicles add to the measures.
#[inline(always)]
pub(super) fn updates_from<const BALLISTIC: bool, const WATCHED: bool>(
    [x, v]: [&mut [f64]; 2],
    a: &[f64],
    dt: f64,
    mut out: update4::Sensed<'_>,
) -> Totals {
    let n = x.len();
    if n < 2 {
        return Totals::NONE;
    }
    let u = update4::Updates {
        x: &mut *x,
        v: &mut *v,
        a,
        out: out.reborrow(),
        dt,
    };
    let (from, mut seen) = update4::updates::<BALLISTIC, WATCHED>(u, 1);
    for j in from..n {
        update_at::<BALLISTIC>([x, v], a, dt, j);
        sense_at::<WATCHED>([x, v], &mut out, j, &mut seen);
    }
    seen
}

/// Vehicle `j` of `out`, its leader `j - 1` updated: its new headway and
/// speed difference, collision check, delay-line entry and, with `WATCHED`
/// and `out.stopped`, what it adds to the measures `seen`.
#[inline(always)]
pub(super) fn sense_at<const WATCHED: bool>(
    [x, v]: [&[f64]; 2],
    out: &mut update4::Sensed<'_>,
    j: usize,
    seen: &mut Totals,
) {
    let (hj, dvj) = road::sense(x, v, j);
    (out.h[j], out.dv[j]) = (hj, dvj);
    let (ll, i) = (out.leader_len[j], out.base + j);
    check_collision(
        ll,
        &mut out.in_collision[j],
        out.collisions,
        out.n,
        i,
        hj,
        out.t_new,
    );
    if let Some(rows) = out.rows.as_deref_mut() {
        rows[j] = [hj, v[j], dvj];
    }
    if let Some(stopped) = out.stopped.as_deref_mut().filter(|_| WATCHED) {
        seen.add([v[j], hj, dvj, ll], &mut stopped[j]);
    }
}

/// Vehicle `i`'s new position and speed in `[x, v]` from its acceleration
/// `a[i]`, by the update rule (sim/integrate.rs).
#[inline(always)]
pub(super) fn update_at<const BALLISTIC: bool>(
    [x, v]: [&mut [f64]; 2],
    a: &[f64],
    dt: f64,
    i: usize,
) {
    let v1 = v[i] + a[i] * dt;
    (x[i], v[i]) = if BALLISTIC {
        integrate::ballistic_to(x[i], v[i], a[i], v1, dt)
    } else {
        integrate::euler_to(x[i], v1, dt)
    };
}
