//! The vehicles' equilibrium headways at a common speed, and the common
//! speed at which their mean fills a ring. The search evaluates each
//! distinct law once per speed tried, not each vehicle: a million vehicles
//! drawn from an inventory of 172 fits are 172 laws.

use crate::model::Model;
use crate::sim::{road, VehicleSpec};
use std::collections::HashMap;

/// The vehicles' equilibrium headways at a common speed, before their
/// placement.
pub(super) struct Equilibria<'a> {
    pub(super) specs: &'a [VehicleSpec],
    pub(super) ring: bool,
    /// A fixed `v*` is the CAVs' target speed whatever the common speed.
    pub(super) fixed_vstar: Option<f64>,
    /// `class[i]`: vehicles of one class have the same headway at every
    /// speed (the same law behind a leader of the same length); `reps[c]`
    /// is the first of class `c`.
    class: Vec<u32>,
    reps: Vec<usize>,
}

/// The law of vehicle `i` and its leader's length, if it has an equilibrium
/// headway: not the head of a straight platoon, nor a CAV without a target
/// headway or a gap term.
fn subject(specs: &[VehicleSpec], ring: bool, i: usize) -> Option<(&Model, f64)> {
    let lead = road::leader(ring, specs.len(), i)?;
    match &specs[i].model {
        Model::Cav(c) if c.lambda3.is_nan() || c.k1 == 0.0 => None,
        m => Some((m, specs[lead].length)),
    }
}

/// The class of vehicles without an equilibrium headway.
const NONE: u32 = u32::MAX;

impl<'a> Equilibria<'a> {
    pub(super) fn new(specs: &'a [VehicleSpec], ring: bool, fixed_vstar: Option<f64>) -> Self {
        let n = specs.len();
        // candidates by a cheap fingerprint, confirmed by equality; past 64
        // candidates of one print (laws with NaN parameters equal nothing)
        // a vehicle opens a class of its own, which costs only speed
        let mut by_print: HashMap<u64, Vec<u32>> = HashMap::new();
        let (mut class, mut reps) = (Vec::with_capacity(n), Vec::new());
        for i in 0..n {
            let Some(me) = subject(specs, ring, i) else {
                class.push(NONE);
                continue;
            };
            let (m, l) = me;
            let print =
                m.accel(20.0, 20.0 - l, 5.0, 0.3, 5.0).to_bits() ^ l.to_bits().rotate_left(17);
            let known = by_print.entry(print).or_default();
            let same = known
                .iter()
                .find(|&&c| subject(specs, ring, reps[c as usize]) == Some(me));
            let c = match same {
                Some(&c) => c,
                None => {
                    reps.push(i);
                    let c = reps.len() as u32 - 1;
                    if known.len() < 64 {
                        known.push(c);
                    }
                    c
                }
            };
            class.push(c);
        }
        Equilibria {
            specs,
            ring,
            fixed_vstar,
            class,
            reps,
        }
    }

    /// Equilibrium headway of vehicle `i` at common speed `v`, if it has
    /// one ([`subject`]).
    pub(super) fn headway(&self, i: usize, v: f64) -> Option<f64> {
        let (m, l) = subject(self.specs, self.ring, i)?;
        m.equilibrium_headway(v, l, self.fixed_vstar.unwrap_or(v))
    }

    /// The mean equilibrium headway at `v` over the vehicles that have one,
    /// summed in vehicle order (the same bits as evaluating every vehicle).
    pub(super) fn mean(&self, v: f64) -> Option<f64> {
        let per: Vec<Option<f64>> = self.reps.iter().map(|&r| self.headway(r, v)).collect();
        let mut s = 0.0;
        let mut c = 0;
        for &k in &self.class {
            if let Some(h) = per.get(k as usize).copied().flatten() {
                s += h;
                c += 1;
            }
        }
        (c > 0).then(|| s / c as f64)
    }
}

/// The common speed at which the mean equilibrium headway equals `target`,
/// by bisection (the headway grows with speed for every law here). Falls
/// back to the ends of the speed range when no such speed exists. Each
/// halving stops once the interval is down to adjacent doubles, where more
/// would change nothing.
pub(super) fn solve_speed(mean_eq: impl Fn(f64) -> Option<f64>, target: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    // largest speed with a defined mean headway
    let mut probe = 1.0;
    while probe < 200.0 && mean_eq(probe).is_some() {
        hi = probe;
        probe *= 1.5;
    }
    let mut step = probe - hi;
    for _ in 0..60 {
        step *= 0.5;
        if hi + step == hi {
            break;
        }
        if mean_eq(hi + step).is_some() {
            hi += step;
        }
    }
    match (mean_eq(lo), mean_eq(hi)) {
        (Some(h0), _) if h0 >= target => return 0.0,
        (_, Some(h1)) if h1 <= target => return hi,
        (None, _) => return 0.0,
        _ => {}
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        match mean_eq(mid) {
            Some(h) if h < target => lo = mid,
            _ => hi = mid,
        }
    }
    0.5 * (lo + hi)
}
