//! One step's pass over the vehicles: every law, then every update (the
//! engine's hot loop, monomorphised per delay, update rule, safety rule and
//! noise; docs/safety.md).

use super::external::External;
use super::road::check_collision;
use super::{bound, integrate, lanes, Collision, Delay, History, UpdateRule};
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
    pub(super) in_collision: &'a mut [bool],
    pub(super) collisions: &'a mut Vec<Collision>,
    /// Each vehicle's safety rule and current noise term (`driver`).
    pub(super) safety: &'a [SafeSpeed],
    pub(super) xi: &'a [f64],
    pub(super) v_star: &'a [f64],
    pub(super) dt: f64,
    pub(super) t_new: f64,
}

impl Pass<'_> {
    /// [`Pass::run`] with SUMO's look-ahead between laws and updates, out of
    /// line so that the normal runs' code does not change.
    #[inline(never)]
    pub(super) fn run_viewed(
        mut self,
        first: usize,
        hist: Option<&mut History>,
        rule: UpdateRule,
        see: impl Fn(lanes::ViewIn<'_>),
    ) -> Self {
        // SUMO's drivers have no cavsim safety rule or noise: raw laws
        match (hist, rule) {
            (Some(hs), UpdateRule::Ballistic) => {
                self.run::<true, true, false, false>(first, Some(hs), &see)
            }
            (Some(hs), UpdateRule::Euler) => {
                self.run::<true, false, false, false>(first, Some(hs), &see)
            }
            (None, UpdateRule::Ballistic) => {
                self.run::<false, true, false, false>(first, None, &see)
            }
            (None, UpdateRule::Euler) => self.run::<false, false, false, false>(first, None, &see),
        }
        self
    }

    /// [`Pass::run_any`] with the CAVs' accelerations imposed between laws
    /// and updates, out of line so that the normal runs' code does not
    /// change.
    #[inline(never)]
    pub(super) fn run_imposed(
        mut self,
        first: usize,
        hist: Option<&mut History>,
        rule: UpdateRule,
        flags: (bool, bool),
        external: &External,
    ) -> Self {
        self.run_any(first, hist, rule, flags, |st| external.impose(st));
        self
    }

    /// [`Pass::run`] monomorphised per delay presence, update rule, safety
    /// rule (`cap`) and noise (`noisy`), so the loop carries no per-vehicle
    /// branch on any. Noise runs cap too (some drivers may have a rule);
    /// rules without noise skip the noise term.
    #[inline(always)]
    pub(super) fn run_any(
        &mut self,
        first: usize,
        hist: Option<&mut History>,
        rule: UpdateRule,
        (cap, noisy): (bool, bool),
        between: impl FnOnce(lanes::ViewIn<'_>),
    ) {
        use UpdateRule::{Ballistic, Euler};
        match (hist, rule) {
            (Some(hs), Ballistic) if noisy => {
                self.run::<true, true, true, true>(first, Some(hs), between)
            }
            (Some(hs), Euler) if noisy => {
                self.run::<true, false, true, true>(first, Some(hs), between)
            }
            (None, Ballistic) if noisy => self.run::<false, true, true, true>(first, None, between),
            (None, Euler) if noisy => self.run::<false, false, true, true>(first, None, between),
            (Some(hs), Ballistic) if cap => {
                self.run::<true, true, true, false>(first, Some(hs), between)
            }
            (Some(hs), Euler) if cap => {
                self.run::<true, false, true, false>(first, Some(hs), between)
            }
            (None, Ballistic) if cap => self.run::<false, true, true, false>(first, None, between),
            (None, Euler) if cap => self.run::<false, false, true, false>(first, None, between),
            (Some(hs), Ballistic) => self.run::<true, true, false, false>(first, Some(hs), between),
            (Some(hs), Euler) => self.run::<true, false, false, false>(first, Some(hs), between),
            (None, Ballistic) => self.run::<false, true, false, false>(first, None, between),
            (None, Euler) => self.run::<false, false, false, false>(first, None, between),
        }
    }

    /// The law of vehicle `i` from its (delayed) inputs; with `NOISE`, plus
    /// its noise; with `CAP`, capped by its safety rule.
    #[inline(always)]
    fn law<const DELAYED: bool, const CAP: bool, const NOISE: bool>(
        &self,
        i: usize,
        hist: Option<&History>,
    ) -> f64 {
        let (hd, vd, dvd) = match hist {
            Some(hs) if DELAYED => hs.delayed(i, self.delay[i]),
            _ => (self.h[i], self.v[i], self.dv[i]),
        };
        let ll = self.leader_len[i];
        let mut acc = self.model[i].accel_with(
            hd,
            hd - ll,
            vd,
            dvd,
            self.v_star[i],
            self.constant_behind[i],
        );
        if NOISE {
            acc += self.xi[i];
        }
        if CAP {
            // capped and bounded in the update pass (`capped_update`)
            return acc;
        }
        bound(acc, self.a_lo[i], self.a_hi[i])
    }

    /// Update of vehicle `i` from its raw law in `a[i]`, capped by its
    /// safety rule and then bounded. Run in the update pass, just before
    /// `i`'s update: `h[i]`, `v[i]` and `dv[i]` are still the present ones,
    /// which the rule judges rather than the law's delayed view
    /// (docs/safety.md, "What the rule sees"). When neither the rule nor the
    /// bounds bind (uniform flow), the law stands and the speed the test
    /// computed is the update's: `cap` and `bound` would return `a` as it is.
    #[inline(always)]
    fn capped_update<const BALLISTIC: bool>(&mut self, i: usize, ll: f64) {
        let (v, a, dt) = (self.v[i], self.a[i], self.dt);
        let s = self.h[i] - ll;
        let vl = v + self.dv[i];
        let (lo, hi) = (self.a_lo[i], self.a_hi[i]);
        let u = v + a * dt;
        let rule = &self.safety[i];
        let r = rule.room(s, v, vl);
        // the room formed once, for the test and, in the quarter of a jam's
        // vehicle-steps where the rule binds, for the cap
        if !(rule.allows_in(u, r) && a >= lo && a <= hi) {
            self.a[i] = bound(rule.cap_in(a, u, r, v, dt), lo, hi);
            return self.update::<BALLISTIC>(i);
        }
        self.update_to::<BALLISTIC>(i, u);
    }

    /// Vehicle `i`'s update, capped or not.
    #[inline(always)]
    fn any_update<const BALLISTIC: bool, const CAP: bool>(&mut self, i: usize, ll: f64) {
        if CAP {
            self.capped_update::<BALLISTIC>(i, ll)
        } else {
            self.update::<BALLISTIC>(i)
        }
    }

    /// Update of vehicle `i` with the acceleration already in `a[i]`.
    #[inline(always)]
    fn update<const BALLISTIC: bool>(&mut self, i: usize) {
        self.update_to::<BALLISTIC>(i, self.v[i] + self.a[i] * self.dt);
    }

    /// [`Pass::update`] given the unclamped new speed `v + a dt`.
    #[inline(always)]
    fn update_to<const BALLISTIC: bool>(&mut self, i: usize, v1: f64) {
        let (xi, vi) = if BALLISTIC {
            integrate::ballistic_to(self.x[i], self.v[i], self.a[i], v1, self.dt)
        } else {
            integrate::euler_to(self.x[i], v1, self.dt)
        };
        self.x[i] = xi;
        self.v[i] = vi;
    }

    /// Two passes: every law first (independent iterations, so the
    /// processor overlaps their exponentials), then every update, with
    /// vehicle `i >= 1` getting its new headway right after its update (its
    /// leader `i - 1` being already updated).
    #[inline(always)]
    pub(super) fn run<
        const DELAYED: bool,
        const BALLISTIC: bool,
        const CAP: bool,
        const NOISE: bool,
    >(
        &mut self,
        first: usize,
        mut hist: Option<&mut History>,
        between: impl FnOnce(lanes::ViewIn<'_>),
    ) {
        let n = self.x.len();
        for i in first..n {
            self.a[i] = self.law::<DELAYED, CAP, NOISE>(i, hist.as_deref());
        }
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
            dt: self.dt,
            a: self.a,
        });
        let slot = hist.as_ref().map(|hs| hs.next_slot()).unwrap_or(0);
        if first == 0 {
            self.any_update::<BALLISTIC, CAP>(0, self.leader_len[0]);
        }
        for i in 1..n {
            // read once for the safety test and the collision check
            let ll = self.leader_len[i];
            self.any_update::<BALLISTIC, CAP>(i, ll);
            let (xi, vi) = (self.x[i], self.v[i]);
            let hi = self.x[i - 1] - xi;
            let dvi = self.v[i - 1] - vi;
            self.h[i] = hi;
            self.dv[i] = dvi;
            check_collision(ll, self.in_collision, self.collisions, n, i, hi, self.t_new);
            if DELAYED {
                if let Some(hs) = hist.as_deref_mut() {
                    hs.write(slot, i, hi, vi, dvi);
                }
            }
        }
    }
}
