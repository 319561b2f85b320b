//! The law pass: every vehicle's law into `a`, four at a time where four
//! FVDM drivers follow each other (model/fvdm4.rs; docs/architecture.md,
//! "Four laws at once"), each lane the scalar law to the last bit. Under
//! the safety rule the laws go raw into `a`, for the cap pass
//! (`sim/caps.rs`).

use super::history::{Delay, Lines};
use super::pass::Pass;
use super::{bound, bound4, bound4_inside};
use crate::model::four::{self, Laws4};
use crate::model::fvdm4::{self, Each4, Lanes4, Rows4};
use crate::model::idm4::{self, Gaps4};
use crate::model::{Fvdm, Idm, Model};

impl Pass<'_> {
    /// The laws of vehicles `from..` into `a`, in groups of four where the
    /// build has the four-lane law, bounded; with `RAW`, raw, for the cap
    /// pass (`Pass::accels`). A road of FVDM
    /// drivers and others (`Pass::mixed`) takes a loop of its own, which
    /// takes groups with strangers four at a time too (`group_mixed`): in
    /// the one loop of all roads, that code made the groups of one driver
    /// 8 % slower.
    #[inline(always)]
    pub(super) fn laws<const DELAYED: bool, const RAW: bool, const NOISE: bool>(
        &mut self,
        from: usize,
        lines: Option<Lines<'_>>,
    ) {
        if self.mixed {
            self.laws_in::<DELAYED, RAW, NOISE, true>(from, lines)
        } else {
            self.laws_in::<DELAYED, RAW, NOISE, false>(from, lines)
        }
    }

    #[inline(always)]
    fn laws_in<const DELAYED: bool, const RAW: bool, const NOISE: bool, const MIXED: bool>(
        &mut self,
        from: usize,
        lines: Option<Lines<'_>>,
    ) {
        let n = self.x.len();
        let mut i = from;
        if four::AVAILABLE {
            while i + 4 <= n {
                // a run of one driver: its groups read the parameters of its
                // first vehicle, not each its own (a large road no longer
                // streams arrays of equal values)
                let run = self.groups_of_run(i);
                if run >= 4 {
                    self.run_of_one::<DELAYED, RAW, NOISE>(i, i + run, lines);
                    i += run;
                    continue;
                }
                let done = self.group::<DELAYED, RAW, NOISE, false>(i, i, lines)
                    || (MIXED && self.group_mixed::<DELAYED, RAW, NOISE>(i, lines));
                if !done {
                    self.laws_of_four::<DELAYED, RAW, NOISE>(i, lines);
                }
                i += 4;
            }
            // the last four again rather than one at a time: a law reads
            // only its vehicle's inputs, so one done twice writes its value
            // again
            if i < n && n - from >= 4 && self.group_any::<DELAYED, RAW, NOISE>(n - 4, lines) {
                i = n;
            }
        }
        for k in i..n {
            self.a[k] = self.law::<DELAYED, RAW, NOISE>(k, lines);
        }
    }

    /// How many vehicles from `i` on are whole groups of four inside the run
    /// of one driver that `i` starts (0 to 3: none).
    #[inline(always)]
    pub(super) fn groups_of_run(&self, i: usize) -> usize {
        usize::from(self.runs[i]).min(self.x.len() - i) / 4 * 4
    }

    /// The laws of vehicles `i..i + 4` one at a time.
    #[inline(always)]
    fn laws_of_four<const DELAYED: bool, const RAW: bool, const NOISE: bool>(
        &mut self,
        i: usize,
        lines: Option<Lines<'_>>,
    ) {
        for k in i..i + 4 {
            self.a[k] = self.law::<DELAYED, RAW, NOISE>(k, lines);
        }
    }

    /// The groups of four of vehicles `p..end`, a run of one driver
    /// (`end - p` a multiple of four, at most `runs[p]`), with vehicle `p`'s
    /// parameters: the same bits as each vehicle's own.
    #[inline(always)]
    fn run_of_one<const DELAYED: bool, const RAW: bool, const NOISE: bool>(
        &mut self,
        p: usize,
        end: usize,
        lines: Option<Lines<'_>>,
    ) {
        let mut i = p;
        while i < end {
            if !self.group::<DELAYED, RAW, NOISE, true>(i, p, lines) {
                self.laws_of_four::<DELAYED, RAW, NOISE>(i, lines);
            }
            i += 4;
        }
    }

    /// [`Pass::group`] of vehicles `i..i + 4`, one driver's parameters read
    /// once where they are a run of one driver.
    #[inline(always)]
    fn group_any<const DELAYED: bool, const RAW: bool, const NOISE: bool>(
        &mut self,
        i: usize,
        lines: Option<Lines<'_>>,
    ) -> bool {
        if self.runs[i] >= 4 {
            self.group::<DELAYED, RAW, NOISE, true>(i, i, lines)
        } else {
            self.group::<DELAYED, RAW, NOISE, false>(i, i, lines)
        }
    }

    /// Vehicles `i..i + 4`'s laws into `a`, bounded (with `RAW`, raw), if
    /// [`Pass::law4`] takes them; with `ONE`, the four are one driver whose
    /// parameters are vehicle `p`'s (`i` inside `p`'s run), else `p` is `i`.
    #[inline(always)]
    fn group<const DELAYED: bool, const RAW: bool, const NOISE: bool, const ONE: bool>(
        &mut self,
        i: usize,
        p: usize,
        lines: Option<Lines<'_>>,
    ) -> bool {
        let Some(acc) = self.law4::<DELAYED, NOISE, ONE>(i, p, lines) else {
            return false;
        };
        let a = if RAW {
            acc
        } else {
            self.bound_group::<ONE>(i, p, acc)
        };
        self.a[i..i + 4].copy_from_slice(&a);
        true
    }

    /// Vehicles `i..i + 4`'s accelerations `acc` bounded; with `ONE`, by
    /// vehicle `p`'s bounds.
    #[inline(always)]
    pub(super) fn bound_group<const ONE: bool>(
        &self,
        i: usize,
        p: usize,
        acc: [f64; 4],
    ) -> [f64; 4] {
        let (lo, hi) = if ONE {
            ([self.a_lo[p]; 4], [self.a_hi[p]; 4])
        } else {
            (four(self.a_lo, i), four(self.a_hi, i))
        };
        // one driver's four (the bench ring): `bound`'s first case in every
        // lane, one mask for the four (`inside4`), which rarely fails; four
        // drivers of their own (drawn from an inventory), who brake at their
        // bounds in the jam, take `bound4`'s selects, as such a group would
        // mispredict the test
        if ONE {
            bound4_inside(acc, lo, hi)
        } else {
            bound4(acc, lo, hi)
        }
    }

    /// Vehicles `i..i + 4`'s laws into `a`, bounded (with `RAW`, raw),
    /// where [`Pass::mixed4`] takes them: the four-lane law, then the
    /// strangers' lanes each vehicle's own law.
    #[inline(always)]
    fn group_mixed<const DELAYED: bool, const RAW: bool, const NOISE: bool>(
        &mut self,
        i: usize,
        lines: Option<Lines<'_>>,
    ) -> bool {
        let Some((acc, strangers)) = self.mixed4::<DELAYED>(i, lines) else {
            return false;
        };
        let acc = self.noise4::<NOISE>(i, acc);
        let a = if RAW {
            acc
        } else {
            self.bound_group::<false>(i, i, acc)
        };
        self.a[i..i + 4].copy_from_slice(&a);
        for k in (0..4).filter(|k| strangers & 1 << k != 0) {
            self.a[i + k] = self.law::<DELAYED, RAW, NOISE>(i + k, lines);
        }
        true
    }

    /// The raw laws of vehicles `i..i + 4`, FVDM drivers of their own but
    /// for one or two strangers (CAVs in a mixed ring, say), and the lanes of
    /// the strangers, bit `k` lane `k`; `None` for other groups or where an
    /// exponential leaves the fast path. A stranger's lane computes the
    /// group's first FVDM driver's law on the stranger's inputs, a value
    /// [`Pass::group_mixed`] replaces by the stranger's own law: every
    /// lane's operations are its own, so the others' are those of four FVDM
    /// drivers, and the group costs one law of four and the strangers'
    /// rather than four laws one at a time.
    #[inline(always)]
    fn mixed4<const DELAYED: bool>(
        &self,
        i: usize,
        lines: Option<Lines<'_>>,
    ) -> Option<([f64; 4], u32)> {
        let group = &self.model[i..i + 4];
        let stand_in = group.iter().find_map(|m| match m {
            Model::Fvdm(law) => Some(law),
            _ => None,
        })?;
        let mut strangers = 0u32;
        let laws: [&Fvdm; 4] = std::array::from_fn(|k| match &group[k] {
            Model::Fvdm(law) => law,
            _ => {
                strangers |= 1 << k;
                stand_in
            }
        });
        if strangers == 0 || strangers.count_ones() > 2 {
            return None;
        }
        let offset: &[f64; 4] = self.constant_behind[i..i + 4].try_into().expect("four");
        let acc = self.inputs4::<DELAYED, false>(laws, (i, i), lines, offset)?;
        Some((acc, strangers))
    }

    /// Vehicle `k`'s law, bounded (with `RAW`, raw).
    #[inline(always)]
    fn law<const DELAYED: bool, const RAW: bool, const NOISE: bool>(
        &self,
        k: usize,
        lines: Option<Lines<'_>>,
    ) -> f64 {
        let acc = self.raw_law::<DELAYED, NOISE>(k, lines);
        if RAW {
            return acc;
        }
        bound(acc, self.a_lo[k], self.a_hi[k])
    }

    /// [`Pass::raw_law`] of vehicles `i..i + 4` at once, if all four are
    /// FVDM drivers whose exponentials take the fast path, or undelayed IDM
    /// drivers of exponent 4; `None` otherwise. With `ONE`, the four are one
    /// driver: its law, constant and delay.
    #[inline(always)]
    fn law4<const DELAYED: bool, const NOISE: bool, const ONE: bool>(
        &self,
        i: usize,
        p: usize,
        lines: Option<Lines<'_>>,
    ) -> Option<[f64; 4]> {
        let acc = match &self.model[p] {
            Model::Fvdm(law) => self.fvdm4::<DELAYED, ONE>(law, (i, p), lines),
            Model::Idm(law) if !DELAYED || lines.is_none() => self.idm4::<ONE>(law, i),
            _ => None,
        }?;
        Some(self.noise4::<NOISE>(i, acc))
    }

    /// With `NOISE`, vehicles `i..i + 4`'s noise terms added to their laws
    /// `acc`.
    #[inline(always)]
    fn noise4<const NOISE: bool>(&self, i: usize, mut acc: [f64; 4]) -> [f64; 4] {
        if NOISE {
            for (k, acc) in acc.iter_mut().enumerate() {
                *acc += self.xi[i + k];
            }
        }
        acc
    }

    /// [`Pass::law4`] of four FVDM drivers, the first one's law `law`.
    #[inline(always)]
    fn fvdm4<const DELAYED: bool, const ONE: bool>(
        &self,
        law: &Fvdm,
        (i, p): (usize, usize),
        lines: Option<Lines<'_>>,
    ) -> Option<[f64; 4]> {
        if ONE {
            let offset = &[self.constant_behind[p]; 4];
            return self.inputs4::<DELAYED, true>(law, (i, p), lines, offset);
        }
        let laws = match &self.model[i..i + 4] {
            [Model::Fvdm(a), Model::Fvdm(b), Model::Fvdm(c), Model::Fvdm(d)] => [a, b, c, d],
            _ => return None,
        };
        // borrowed, not copied by `four`: a copy costs 3 % more instructions
        let offset: &[f64; 4] = self.constant_behind[i..i + 4].try_into().expect("four");
        self.inputs4::<DELAYED, false>(laws, (i, i), lines, offset)
    }

    /// [`Pass::law4`] of four IDM drivers on their present inputs, the first
    /// one's law `law`.
    #[inline(always)]
    fn idm4<const ONE: bool>(&self, law: &Idm, i: usize) -> Option<[f64; 4]> {
        let (h, ll) = (four(self.h, i), four(self.leader_len, i));
        let x = Gaps4 {
            s: std::array::from_fn(|k| h[k] - ll[k]),
            v: four(self.v, i),
            dv: four(self.dv, i),
        };
        if ONE {
            return idm4::accel4(law, &x);
        }
        match &self.model[i..i + 4] {
            [Model::Idm(a), Model::Idm(b), Model::Idm(c), Model::Idm(d)] => {
                idm4::accel4([a, b, c, d], &x)
            }
            _ => None,
        }
    }

    /// [`Pass::law4`]'s laws `laws` from the four vehicles' (delayed)
    /// inputs; with `ONE`, all of vehicle `i`'s delay.
    #[inline(always)]
    fn inputs4<'l, const DELAYED: bool, const ONE: bool>(
        &self,
        laws: impl Laws4<'l, Fvdm>,
        (i, p): (usize, usize),
        lines: Option<Lines<'_>>,
        offset: &[f64; 4],
    ) -> Option<[f64; 4]> {
        let d = self.delay[p];
        match lines {
            // one delay for the four (one kind of driver), so one pair of rows
            Some(hs) if DELAYED && (ONE || self.delay[i + 1..i + 4].iter().all(|e| *e == d)) => {
                let a = hs.four(d.steps, i);
                let b = (d.frac != 0.0).then(|| (hs.four(d.steps + 1, i), d.frac));
                fvdm4::accel4_rows(laws, Rows4 { a, b, offset })
            }
            // each its own (drivers drawn from an inventory): four rows
            // from four places of each slot
            Some(hs) if DELAYED => {
                let d: &[Delay; 4] = self.delay[i..i + 4].try_into().expect("four");
                let (a, b) = hs.around4(i, d);
                let w = d.map(|d| d.frac);
                fvdm4::accel4_each(laws, Each4 { a, b, w, offset })
            }
            _ => {
                let x = Lanes4 {
                    h: four(self.h, i),
                    v: four(self.v, i),
                    dv: four(self.dv, i),
                    offset: *offset,
                };
                fvdm4::accel4(laws, &x)
            }
        }
    }
}

/// Vehicles `i..i + 4` of a per-vehicle array.
#[inline(always)]
pub(super) fn four(x: &[f64], i: usize) -> [f64; 4] {
    x[i..i + 4].try_into().expect("four")
}

#[cfg(test)]
mod tests {
    use super::super::tests::ring_of;
    use super::super::{bound, Kind, Sim, VehicleSpec};
    use crate::model::{CavController, Fvdm, Idm, Model, SafeSpeed};

    const LAW: Fvdm = crate::model::TEST_LAW;
    const IDM: Idm = crate::model::TEST_IDM;
    const CAV: CavController = CavController {
        k1: 0.2,
        k2: 0.5,
        k3: 0.1,
        lambda2: 1.0,
        lambda3: 6.0,
    };

    /// Every vehicle's law as the scalar loop computes it, from the state
    /// and delay lines the next step reads.
    fn scalar_laws(sim: &Sim, capped: &mut usize) -> Vec<f64> {
        (0..sim.n)
            .map(|i| {
                let (h, v, dv) = match &sim.hist {
                    Some(hs) => hs.delayed(i, sim.delay[i]),
                    None => (sim.h[i], sim.v[i], sim.dv[i]),
                };
                let s = h - sim.leader_len[i];
                // the CAVs' v* of the step (`VStarSource::MeanSpeed`)
                let v_star = sim.v.iter().sum::<f64>() / sim.n as f64;
                let a = sim.model[i].accel_with(h, s, v, dv, v_star, sim.constant_behind[i]);
                // the rule judges the present state
                let (h, v, dv) = (sim.h[i], sim.v[i], sim.dv[i]);
                let c = sim
                    .safety_of(i)
                    .cap(a, h - sim.leader_len[i], v, v + dv, sim.dt);
                *capped += usize::from(c != a);
                bound(c, sim.a_lo[i], sim.a_hi[i])
            })
            .collect()
    }

    #[test]
    fn the_four_lane_laws_are_the_scalar_ones() {
        // runs of drivers of one delay and law, of drivers each with their
        // own, IDM drivers and CAVs breaking the groups of four, a run of one IDM
        // driver (44-51) and four IDM drivers of their own (52-55)
        let base = ring_of(61, 61.0 * 11.0, LAW, 0.25, 0.5);
        let specs: Vec<VehicleSpec> = (0..61)
            .map(|i| {
                let mut law = LAW;
                let tau = match i {
                    0..=19 => 0.25,
                    20..=39 => 0.1 + 0.03 * (i % 7) as f64,
                    _ => 0.3,
                };
                if i >= 20 {
                    law.alpha = 0.8 + 0.05 * (i % 5) as f64;
                }
                let idm = |t| Model::Idm(Idm { t, ..IDM });
                let model = match i {
                    // CAVs among drivers of their own: one, two and three
                    // to a group of four (30, 33, 36-39, 40-43)
                    30 | 33 | 36 | 38 | 40..=42 => Model::Cav(CAV),
                    44..=51 => idm(IDM.t),
                    52..=55 => idm(0.9 + 0.1 * (i % 4) as f64),
                    _ if i % 13 == 12 => idm(IDM.t),
                    _ => Model::Fvdm(law),
                };
                VehicleSpec {
                    kind: if model.is_cav() { Kind::Cav } else { Kind::Hdv },
                    model,
                    tau,
                    length: 4.0,
                    accel_min: if (20..44).contains(&i) && i % 3 == 0 {
                        -3.0
                    } else {
                        f64::NEG_INFINITY
                    },
                    accel_max: f64::INFINITY,
                    x0: base.x[i],
                    v0: base.v[i],
                }
            })
            .collect();
        let undelayed: Vec<VehicleSpec> = specs
            .iter()
            .map(|s| VehicleSpec { tau: 0.0, ..*s })
            .collect();
        // the first twenty one driver (groups of one driver's parameters,
        // `runs`), with and without safety rules (one for those twenty,
        // others of their own after)
        let rule = |i: usize| match i {
            0..=19 => SafeSpeed::new(3.0, 3.0, 2.0, 0.25, 0.1),
            _ => SafeSpeed::new(2.0 + 0.1 * (i % 4) as f64, 3.0, 2.0, 0.3, 0.1),
        };
        for (specs, safety) in [
            (specs.clone(), false),
            (undelayed.clone(), false),
            (specs, true),
            (undelayed, true),
        ] {
            let ring = super::super::Topology::Ring { length: 671.0 };
            let mut sim = Sim::new(
                ring,
                specs,
                0.1,
                super::super::UpdateRule::Ballistic,
                crate::model::VStarSource::MeanSpeed,
            );
            if safety {
                sim.set_safety((0..61).map(rule).collect());
            }
            sim.prepare();
            assert!(sim.runs[0] >= 4 && sim.runs[16] == 4 && sim.runs[20] < 4);
            // the IDM run, but for the rules of their own
            assert_eq!(sim.runs[44], if safety { 1 } else { 8 });
            let mut capped = 0;
            for _ in 0..3000 {
                let want = scalar_laws(&sim, &mut capped);
                sim.step();
                for (i, w) in want.iter().enumerate() {
                    assert_eq!(sim.a[i].to_bits(), w.to_bits(), "vehicle {i} at {}", sim.t);
                }
            }
            // the rules bound (or, without, never did)
            assert_eq!(capped > 1000, safety, "{capped} laws capped");
        }
    }
}
