//! The vehicles' equilibrium headways at a common speed, and the common
//! speed at which their mean fills a ring. The search evaluates each
//! distinct law once per speed tried, not each vehicle: a million vehicles
//! drawn from an inventory of 172 fits are 172 laws.

use crate::model::{fingerprint, Model};
use crate::sim::{road, Fleet};
use rustc_hash::FxHashMap;

/// The vehicles' equilibrium headways at a common speed, before their
/// placement.
pub(super) struct Equilibria<'a> {
    pub(super) fleet: &'a Fleet,
    pub(super) ring: bool,
    /// A fixed `v*` is the CAVs' target speed whatever the common speed.
    pub(super) fixed_vstar: Option<f64>,
    /// `class[i]`: vehicles of one class have the same headway at every
    /// speed (the same law behind a leader of the same length); `reps[c]`
    /// is the first of class `c`.
    class: Vec<u32>,
    reps: Vec<usize>,
    /// `size[c]`: the vehicles of class `c`.
    size: Vec<usize>,
}

/// The law of vehicle `i` and its leader's length, if it has an equilibrium
/// headway: not the head of a straight platoon, nor a CAV without a target
/// headway or a gap term.
fn subject(fleet: &Fleet, ring: bool, i: usize) -> Option<(&Model, f64)> {
    let lead = road::leader(ring, fleet.len(), i)?;
    match &fleet.spec(i).model {
        Model::Cav(c) if c.lambda3.is_nan() || c.k1 == 0.0 => None,
        m => Some((m, fleet.spec(lead).length)),
    }
}

/// A fingerprint of a law and leader length: equal for equal ones (a zero's
/// sign dropped, as `==` drops it), from the parameters' bits, not from an
/// evaluation of the law (a `tanh` a vehicle took a tenth of a million
/// drivers' set-up).
fn print((m, l): (&Model, f64)) -> u64 {
    let (kind, p) = m.parameters();
    fingerprint(kind, p.iter().chain([&l]).map(|x| (x + 0.0).to_bits()))
}

/// The class of vehicles without an equilibrium headway.
const NONE: u32 = u32::MAX;

impl<'a> Equilibria<'a> {
    pub(super) fn new(fleet: &'a Fleet, ring: bool, fixed_vstar: Option<f64>) -> Self {
        let n = fleet.len();
        // candidates by a cheap fingerprint, confirmed by equality; past 64
        // candidates of one print (laws with NaN parameters equal nothing)
        // a vehicle opens a class of its own, which costs only speed. The
        // print is a float's bits, so Fx's one multiply hashes it well
        // enough, where SipHash took a sixth of a million drivers' set-up
        let mut by_print: FxHashMap<u64, Vec<u32>> = FxHashMap::default();
        let (mut class, mut reps) = (Vec::with_capacity(n), Vec::new());
        // the class of the vehicle before, which a run of one kind of driver
        // shares without a lookup
        let mut last: Option<((&Model, f64), u32)> = None;
        // each driver's class behind a leader of the length (its bits) it
        // was last seen behind: a fleet of 172 drivers finds nearly every
        // vehicle's class here, with no print or lookup
        let mut seen: Vec<(u64, u32)> = vec![(0, NONE); fleet.drivers.len()];
        for i in 0..n {
            let Some(me) = subject(fleet, ring, i) else {
                class.push(NONE);
                continue;
            };
            let (d, leader) = (fleet.of[i] as usize, me.1.to_bits());
            if seen[d].1 != NONE && seen[d].0 == leader {
                class.push(seen[d].1);
                continue;
            }
            if let Some((_, c)) = last.filter(|(them, _)| *them == me) {
                class.push(c);
                seen[d] = (leader, c);
                continue;
            }
            let print = print(me);
            let known = by_print.entry(print).or_default();
            let same = known
                .iter()
                .find(|&&c| subject(fleet, ring, reps[c as usize]) == Some(me));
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
            seen[d] = (leader, c);
            last = Some((me, c));
        }
        let mut size = vec![0; reps.len()];
        for &c in &class {
            if c != NONE {
                size[c as usize] += 1;
            }
        }
        Equilibria {
            fleet,
            ring,
            fixed_vstar,
            class,
            reps,
            size,
        }
    }

    /// Equilibrium headway of vehicle `i` at common speed `v`, if it has
    /// one ([`subject`]).
    pub(super) fn headway(&self, i: usize, v: f64) -> Option<f64> {
        let (m, l) = subject(self.fleet, self.ring, i)?;
        m.equilibrium_headway(v, l, self.fixed_vstar.unwrap_or(v))
    }

    /// Each class's equilibrium headway at `v`; `None` marks a class
    /// without one at this speed.
    fn per_class(&self, v: f64) -> Vec<Option<f64>> {
        self.reps.iter().map(|&r| self.headway(r, v)).collect()
    }

    /// Every vehicle's equilibrium headway at `v`, if it has one, in
    /// vehicle order: each class's law evaluated once.
    pub(super) fn headways(&self, v: f64) -> impl Iterator<Item = Option<f64>> + '_ {
        let per = self.per_class(v);
        self.class
            .iter()
            .map(move |&k| per.get(k as usize).copied().flatten())
    }

    /// The mean equilibrium headway at `v` over the vehicles that have one,
    /// summed in vehicle order (the same bits as evaluating every vehicle).
    pub(super) fn mean(&self, v: f64) -> Option<f64> {
        let (terms, count) = self.terms(&self.per_class(v));
        self.ordered_mean(&terms, count)
    }

    /// The mean of the classes' `terms` ([`Equilibria::terms`]) over
    /// `count` vehicles, summed in vehicle order.
    fn ordered_mean(&self, terms: &[f64], count: usize) -> Option<f64> {
        // a vehicle without a headway adds 0, which leaves a positive sum's
        // bits as skipping it would
        let mut s = 0.0;
        for &k in &self.class {
            s += terms[k.min(self.reps.len() as u32) as usize];
        }
        (count > 0).then(|| s / count as f64)
    }

    /// Each class's term of the sum (0 without a headway, and for `NONE`
    /// last) and how many vehicles have a headway.
    fn terms(&self, per: &[Option<f64>]) -> (Vec<f64>, usize) {
        let mut terms: Vec<f64> = per.iter().map(|h| h.unwrap_or(0.0)).collect();
        terms.push(0.0);
        let count = per
            .iter()
            .zip(&self.size)
            .filter(|(h, _)| h.is_some())
            .map(|(_, &k)| k)
            .sum();
        (terms, count)
    }

    /// Means at the speeds `vs` that compare with `target` as
    /// [`Equilibria::mean`]'s do (`None`: no vehicle has a headway), and
    /// whether they took a pass over every vehicle. A speed's mean is the
    /// classes' weighted sum when that is farther from `target` than the two
    /// sums can differ, else the sum in vehicle order. Each sum is within `n
    /// eps` times the sum of magnitudes of the exact one (Higham, Accuracy
    /// and Stability of Numerical Algorithms, eq. 4.4), so the bound below
    /// covers both with a margin; a bisection for `target` then takes the
    /// same path as with the vehicle-order sum alone, to the last bit. The
    /// speeds that need the vehicle-order sum share one pass.
    pub(super) fn means_near(&self, vs: &[f64], target: f64) -> (Vec<Option<f64>>, bool) {
        let per: Vec<_> = vs.iter().map(|&v| self.terms(&self.per_class(v))).collect();
        let mut out = Vec::with_capacity(vs.len());
        let mut ordered = Vec::new();
        for (j, (terms, count)) in per.iter().enumerate() {
            out.push(match self.weighted(terms, *count) {
                Some((mean, bound)) if (mean - target).abs() > bound => Some(mean),
                Some(_) => {
                    ordered.push(j);
                    None
                }
                None => None,
            });
        }
        for chunk in ordered.chunks(LANES) {
            let table: Vec<&[f64]> = chunk.iter().map(|&j| &per[j].0[..]).collect();
            for (&j, s) in chunk.iter().zip(self.ordered_sums(&table)) {
                out[j] = Some(s / per[j].1 as f64);
            }
        }
        (out, !ordered.is_empty())
    }

    /// The classes' weighted mean of `terms` over `count` vehicles and the
    /// bound on its difference from the vehicle-order one; `None` without
    /// a vehicle.
    fn weighted(&self, terms: &[f64], count: usize) -> Option<(f64, f64)> {
        if count == 0 {
            return None;
        }
        let (mut s, mut abs) = (0.0, 0.0);
        for (t, &k) in terms.iter().zip(&self.size) {
            s += t * k as f64;
            abs += t.abs() * k as f64;
        }
        let c = count as f64;
        let bound = 4.0 * (self.class.len() as f64 + 2.0) * f64::EPSILON * abs / c;
        Some((s / c, bound))
    }

    /// [`Equilibria::ordered_mean`]'s sums of up to [`LANES`] sets of
    /// terms in one pass: lane `j` adds set `j`'s terms in vehicle order,
    /// the same additions in the same order, so the same bits. One sum's
    /// additions wait on each other; sixteen lanes are four independent
    /// vector additions a vehicle.
    fn ordered_sums(&self, sets: &[&[f64]]) -> Vec<f64> {
        let classes = self.reps.len() + 1;
        let mut table = vec![[0.0; LANES]; classes];
        for (j, terms) in sets.iter().enumerate() {
            for (row, &t) in table.iter_mut().zip(terms.iter()) {
                row[j] = t;
            }
        }
        let mut s = [0.0; LANES];
        for &k in &self.class {
            let row = &table[(k as usize).min(classes - 1)];
            for (s, t) in s.iter_mut().zip(row) {
                *s += t;
            }
        }
        s[..sets.len()].to_vec()
    }
}

/// Speeds whose vehicle-order sums share one pass: four halvings ahead.
const LANES: usize = 16;

/// The mean equilibrium headway at several speeds at once, and whether
/// those took a pass over every vehicle ([`solve_speed`] then looks
/// further ahead).
pub(super) trait Means {
    fn means(&self, vs: &[f64]) -> (Vec<Option<f64>>, bool);
}

impl<F: Fn(f64) -> Option<f64>> Means for F {
    fn means(&self, vs: &[f64]) -> (Vec<Option<f64>>, bool) {
        (vs.iter().map(|&v| self(v)).collect(), false)
    }
}

/// [`Equilibria::means_near`] for one target.
pub(super) struct Near<'e, 'a> {
    pub(super) eq: &'e Equilibria<'a>,
    pub(super) target: f64,
}

impl Means for Near<'_, '_> {
    fn means(&self, vs: &[f64]) -> (Vec<Option<f64>>, bool) {
        self.eq.means_near(vs, self.target)
    }
}

/// The common speed at which the mean equilibrium headway equals `target`,
/// by bisection (the headway grows with speed for every law here). Falls
/// back to the ends of the speed range when no such speed exists. Each
/// halving stops once the interval is down to adjacent doubles, where more
/// would change nothing.
pub(super) fn solve_speed(means: impl Means, target: f64) -> f64 {
    let mean_eq = |v: f64| means.means(&[v]).0[0];
    let (lo, mut hi) = (0.0f64, 0.0f64);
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
    bisect(&means, target, (lo, hi))
}

/// Halves `(lo, hi)` towards `target`, at most 200 times. Once a mean
/// takes a pass over every vehicle, the means of the next four halvings,
/// on every path they may take, come from one pass; the path taken is the
/// one halving by halving would take, with the same means.
fn bisect(means: &impl Means, target: f64, (mut lo, mut hi): (f64, f64)) -> f64 {
    let (mut left, mut depth) = (200, 1);
    while left > 0 {
        let d = depth.min(left);
        // node j's interval and midpoint; its halves are nodes 2j+1 (the
        // lower) and 2j+2
        let nodes = (1usize << d) - 1;
        let mut span = vec![(lo, hi); nodes];
        let mut mids = vec![0.0; nodes];
        for j in 0..nodes {
            let (l, h) = span[j];
            mids[j] = 0.5 * (l + h);
            if 2 * j + 2 < nodes {
                (span[2 * j + 1], span[2 * j + 2]) = ((l, mids[j]), (mids[j], h));
            }
        }
        let (at, costly) = means.means(&mids);
        depth = if costly { 4 } else { 1 };
        let mut j = 0;
        for _ in 0..d {
            let mid = mids[j];
            if mid <= lo || mid >= hi {
                return 0.5 * (lo + hi);
            }
            left -= 1;
            match at[j] {
                Some(h) if h < target => (lo, j) = (mid, 2 * j + 2),
                _ => (hi, j) = (mid, 2 * j + 1),
            }
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Fvdm;
    use crate::sim::{Kind, VehicleSpec};

    /// 100,003 vehicles of 7 laws in a pseudo-random order, lengths 4 and 5 m.
    fn specs() -> Vec<VehicleSpec> {
        let law = |k: usize| {
            Model::Fvdm(Fvdm {
                alpha: 0.5 + 0.1 * k as f64,
                beta: 0.2,
                v0: 6.0 + k as f64,
                m: 0.1 + 0.01 * k as f64,
                bf: 10.0 + k as f64,
                bc: 4.0 + 0.3 * k as f64,
            })
        };
        let mut z = 12345u64;
        (0..100_003)
            .map(|_| {
                z = z
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let k = (z >> 33) as usize;
                VehicleSpec {
                    kind: Kind::Hdv,
                    model: law(k % 7),
                    tau: 0.0,
                    length: 4.0 + (k / 7 % 2) as f64,
                    accel_min: f64::NEG_INFINITY,
                    accel_max: f64::INFINITY,
                    x0: 0.0,
                    v0: 0.0,
                }
            })
            .collect()
    }

    /// The vehicles of [`specs`] as a fleet of a driver each, and as one of
    /// their 14 drivers (law and length), each shared by many vehicles.
    fn fleets() -> [Fleet; 2] {
        let specs = specs();
        let mut shared = Fleet::with_capacity(specs.len());
        let mut drivers: Vec<VehicleSpec> = Vec::new();
        for s in &specs {
            let d = match drivers.iter().position(|d| d == s) {
                Some(d) => d,
                None => {
                    drivers.push(s.clone());
                    shared.add_driver(s.clone())
                }
            };
            shared.push(d, s.x0, s.v0);
        }
        assert_eq!(shared.drivers.len(), 14);
        [Fleet::from_specs(specs), shared]
    }

    /// Means that go through `f`.
    struct Counted<F>(F);

    impl<F: Fn(&[f64]) -> (Vec<Option<f64>>, bool)> Means for Counted<F> {
        fn means(&self, vs: &[f64]) -> (Vec<Option<f64>>, bool) {
            (self.0)(vs)
        }
    }

    /// The shortcut of `means_near`, and its four halvings from one pass,
    /// leave the bisection's answer unchanged
    /// to the last bit, for targets across the range and right at a mean.
    #[test]
    fn the_classes_shortcut_finds_the_vehicle_order_speed() {
        let [own, shared] = fleets();
        let solved =
            [&own, &shared].map(|f| solve_speed(|v| Equilibria::new(f, true, None).mean(v), 12.5));
        assert_eq!(solved[0].to_bits(), solved[1].to_bits());
        let eq = Equilibria::new(&shared, true, None);
        assert_eq!(eq.reps.len(), 14);
        let at = eq.mean(3.7).unwrap();
        for target in [8.0, 12.5, 17.0, 25.0, 40.0, at, at * (1.0 + 1e-15)] {
            let exact = solve_speed(|v| eq.mean(v), target);
            let widest = std::cell::Cell::new(0);
            let near = Near { eq: &eq, target };
            let counted = |vs: &[f64]| {
                widest.set(widest.get().max(vs.len()));
                near.means(vs)
            };
            let quick = solve_speed(Counted(counted), target);
            assert_eq!(exact.to_bits(), quick.to_bits(), "target {target}");
            // the vehicle-order sums were needed, and shared a pass
            assert_eq!(widest.get(), 15, "target {target}");
        }
        assert!((solve_speed(|v| eq.mean(v), at) - 3.7).abs() < 1e-9);
    }

    /// Means that never compare (NaN) halve towards 0 for the 200 halvings
    /// allowed, then stop; with the vehicle-order sums' look-ahead too.
    #[test]
    fn the_bisection_stops_after_200_halvings() {
        let halvings = |costly: bool| {
            let calls = std::cell::Cell::new(0);
            let v = solve_speed(
                Counted(|vs: &[f64]| {
                    calls.set(calls.get() + 1);
                    (vec![Some(f64::NAN); vs.len()], costly)
                }),
                10.0,
            );
            (v, calls.get())
        };
        let (plain, calls) = halvings(false);
        // 200 halvings of [0, hi), hi the largest speed tried (292 m/s),
        // and the midpoint: one halving more or fewer is a factor of 2
        let unit = 0.5f64.powi(201);
        assert!(plain > 200.0 * unit && plain < 300.0 * unit, "{plain}");
        assert!(calls > 200, "{calls} calls");
        let (ahead, fewer) = halvings(true);
        assert_eq!(ahead.to_bits(), plain.to_bits());
        // 200 halvings one a call, against one and then four a call (51)
        assert_eq!(calls - fewer, 200 - 51, "{fewer} calls against {calls}");
    }

    /// Every vehicle's headway from its class is its own law's.
    #[test]
    fn headways_by_class_are_each_vehicles_own() {
        for fleet in fleets() {
            let eq = Equilibria::new(&fleet, true, None);
            assert_eq!(eq.reps.len(), 14);
            let by_class: Vec<Option<f64>> = eq.headways(4.2).collect();
            assert_eq!(by_class.len(), fleet.len());
            for (i, h) in by_class.iter().enumerate() {
                assert_eq!(*h, eq.headway(i, 4.2), "vehicle {i}");
            }
        }
    }
}
