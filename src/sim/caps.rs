//! The cap pass: under the safety rule, every vehicle's raw law in `a`
//! capped by its rule and bounded, four at a time (model/safety4.rs), after
//! the law pass (docs/architecture.md, "The cap pass").

use super::history::Lines;
use super::laws::four;
use super::pass::Pass;
use super::{bound, bound4_inside, inside_lanes4};
use crate::model::four;
use crate::model::safety4::{self, Cap4, Rules4};
use crate::model::SafeSpeed;

impl Pass<'_> {
    /// The accelerations of vehicles `from..` into `a`: their laws, and
    /// with `CAP` the laws raw, then capped and bounded by [`Pass::caps`].
    #[inline(always)]
    pub(super) fn accels<const DELAYED: bool, const CAP: bool, const NOISE: bool>(
        &mut self,
        from: usize,
        lines: Option<Lines<'_>>,
    ) {
        self.laws::<DELAYED, CAP, NOISE>(from, lines);
        if CAP {
            self.caps(from);
        }
    }

    /// The raw laws in `a` of vehicles `from..` capped by their rules and
    /// bounded: a run of one driver's groups with its rule and bounds read
    /// once, other groups with four rules, the last vehicles one at a time.
    #[inline(always)]
    fn caps(&mut self, from: usize) {
        let n = self.a.len();
        let mut i = from;
        if four::AVAILABLE {
            while i + 4 <= n {
                let run = self.groups_of_run(i);
                if run >= 4 {
                    self.caps_of_run(i, i + run);
                    i += run;
                    continue;
                }
                let rules: &[SafeSpeed; 4] = self.safety[i..i + 4].try_into().expect("four");
                let acc = self.cap4(rules, i, four(self.leader_len, i));
                let a = self.bound_group::<false>(i, i, acc);
                self.a[i..i + 4].copy_from_slice(&a);
                i += 4;
            }
        }
        for k in i..n {
            self.a[k] = bound(self.cap(k, self.a[k]), self.a_lo[k], self.a_hi[k]);
        }
    }

    /// [`Pass::caps`] of the groups of vehicles `p..end`, a run of one
    /// driver (`end - p` a multiple of four), with vehicle `p`'s rule,
    /// leader length and bounds: the same bits as each vehicle's own.
    #[inline(always)]
    fn caps_of_run(&mut self, p: usize, end: usize) {
        // copies and slices of their own, so that the stores to `a` leave
        // the constants and the arrays' addresses in registers and the loop
        // needs no bounds check
        let rule = self.safety[p];
        let ll = [self.leader_len[p]; 4];
        let (lo, hi) = ([self.a_lo[p]; 4], [self.a_hi[p]; 4]);
        // the cap's division by `b` as a corrected product (model/safety4.rs)
        let step = (self.dt, Some(1.0 / rule.decel()));
        let (h, v, dv) = (&self.h[p..end], &self.v[p..end], &self.dv[p..end]);
        let groups = self.a[p..end].chunks_exact_mut(4).zip(h.chunks_exact(4));
        for ((a, h), (v, dv)) in groups.zip(v.chunks_exact(4).zip(dv.chunks_exact(4))) {
            let x = cap_inputs(a, [h, v, dv], ll);
            // one test for the group the rule allows inside its bounds
            // (`bound`'s first case), whose laws stand as they are
            let stands = |allowed| allowed & inside_lanes4(x.a, lo, hi) == 0b1111;
            let Some(acc) = safety4::cap4_unless(&rule, &x, step, stands) else {
                continue;
            };
            a.copy_from_slice(&bound4_inside(acc, lo, hi));
        }
    }

    /// [`Pass::cap`] of the raw laws in `a` of vehicles `i..i + 4`, behind
    /// leaders of lengths `ll`.
    #[inline(always)]
    fn cap4<'r>(&self, rules: impl Rules4<'r>, i: usize, ll: [f64; 4]) -> [f64; 4] {
        safety4::cap4(rules, &self.cap_inputs(i, ll), self.dt)
    }

    /// The cap's inputs of vehicles `i..i + 4` behind leaders of lengths
    /// `ll` ([`cap_inputs`]).
    #[inline(always)]
    fn cap_inputs(&self, i: usize, ll: [f64; 4]) -> Cap4 {
        let (h, v, dv) = (&self.h[i..i + 4], &self.v[i..i + 4], &self.dv[i..i + 4]);
        cap_inputs(&self.a[i..i + 4], [h, v, dv], ll)
    }
}

/// The cap's inputs of four vehicles: their raw laws `a` and the present
/// gaps, speeds and leader speeds from `[h, v, dv]`, behind leaders of
/// lengths `ll`. The rules judge the present `h`, `v` and `dv`, which the
/// laws run before any update leave as they are (docs/safety.md, "What the
/// rule sees").
#[inline(always)]
fn cap_inputs(a: &[f64], [h, v, dv]: [&[f64]; 3], ll: [f64; 4]) -> Cap4 {
    let four = |x: &[f64]| -> [f64; 4] { x.try_into().expect("four") };
    let (h, v, dv) = (four(h), four(v), four(dv));
    Cap4 {
        a: four(a),
        s: std::array::from_fn(|k| h[k] - ll[k]),
        v,
        vl: std::array::from_fn(|k| v[k] + dv[k]),
    }
}
