//! The engine's per-vehicle arrays from a road's fleet, in one pass over
//! its vehicles: what follows from a driver alone (its law with the step,
//! its law's constant, its delay) is computed once a driver and copied.

use super::{road, Delay, Fleet, Kind};
use crate::model::Model;

/// Every array `Sim::new` takes from the fleet, vehicle `i` at index `i`.
pub(super) struct Columns {
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub kind: Vec<Kind>,
    pub length: Vec<f64>,
    pub leader_len: Vec<f64>,
    /// The laws with the engine's step (`Model::with_step`).
    pub model: Vec<Model>,
    /// `Model::constant_behind` of each law behind its leader's, as given.
    pub constant_behind: Vec<f64>,
    pub delay: Vec<Delay>,
    pub a_lo: Vec<f64>,
    pub a_hi: Vec<f64>,
    /// The CAVs' indices, in vehicle order.
    pub cavs: Vec<usize>,
    /// How many vehicles follow the FVDM.
    pub fvdm: usize,
}

impl Columns {
    /// The columns of `fleet` on a ring (`ring`) or a straight road, at
    /// step `dt`.
    pub(super) fn of(fleet: &Fleet, ring: bool, dt: f64) -> Columns {
        let n = fleet.len();
        let f64s = || Vec::with_capacity(n);
        let mut c = Columns {
            x: fleet.x0.clone(),
            v: fleet.v0.clone(),
            kind: Vec::with_capacity(n),
            length: f64s(),
            leader_len: f64s(),
            model: Vec::with_capacity(n),
            constant_behind: f64s(),
            delay: Vec::with_capacity(n),
            a_lo: f64s(),
            a_hi: f64s(),
            cavs: Vec::new(),
            fvdm: 0,
        };
        let d = &fleet.drivers;
        // each driver's law with the step, its own constant (the FVDM's a
        // `tanh`) and its delay
        let law: Vec<Model> = d.iter().map(|s| s.model.with_step(dt)).collect();
        let own: Vec<f64> = d.iter().map(|s| s.model.constant()).collect();
        let delay: Vec<Delay> = d.iter().map(|s| Delay::new(s.tau, dt)).collect();
        for i in 0..n {
            let k = fleet.of[i] as usize;
            let s = &d[k];
            let leader = road::leader(ring, n, i).map(|j| fleet.spec(j));
            c.kind.push(s.kind);
            c.length.push(s.length);
            c.leader_len.push(leader.map_or(0.0, |l| l.length));
            c.model.push(law[k]);
            c.constant_behind.push(
                s.model
                    .constant_behind_or(leader.map(|l| &l.model), || own[k]),
            );
            c.delay.push(delay[k]);
            c.a_lo.push(s.accel_min);
            c.a_hi.push(s.accel_max);
            if s.kind == Kind::Cav {
                c.cavs.push(i);
            }
            c.fvdm += usize::from(matches!(s.model, Model::Fvdm(_)));
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Fvdm, Idm, Krauss};
    use crate::sim::VehicleSpec;

    /// Each vehicle's arrays are its own spec's, its constant the one its
    /// law has behind its leader's, whether its driver is shared or its
    /// own: Krauss drivers behind Krauss, IDM and FVDM leaders, on a ring.
    #[test]
    fn columns_are_each_vehicles_own() {
        let fvdm = |m| {
            Model::Fvdm(Fvdm {
                alpha: 0.5,
                beta: 0.2,
                v0: 10.0,
                m,
                bf: 10.0,
                bc: 2.0,
            })
        };
        let idm = Model::Idm(Idm {
            v0: 30.0,
            t: 1.5,
            a: 1.0,
            b: 1.7,
            s0: 2.0,
            delta: 4.0,
        });
        let krauss = Model::Krauss(Krauss::new(2.6, 4.5, 1.0, 2.5, 30.0));
        let laws = [krauss, fvdm(0.1), krauss, idm, krauss, krauss, fvdm(-0.0)];
        let specs: Vec<VehicleSpec> = (0..laws.len() * 3)
            .map(|i| VehicleSpec {
                kind: Kind::Hdv,
                model: laws[i / 3],
                tau: 0.1 * (i / 2 % 2) as f64,
                length: 4.0 + (i / 4 % 2) as f64,
                accel_min: -9.0,
                accel_max: 3.0,
                x0: -10.0 * i as f64,
                v0: 1.0 + i as f64,
            })
            .collect();
        let fleet = Fleet::from_specs(specs.clone());
        assert!(fleet.drivers.len() < specs.len());
        let c = Columns::of(&fleet, true, 0.1);
        let n = specs.len();
        for (i, s) in specs.iter().enumerate() {
            let leader = &specs[(i + n - 1) % n];
            let want = s.model.constant_behind(Some(&leader.model));
            assert_eq!(c.constant_behind[i].to_bits(), want.to_bits(), "{i}");
            assert_eq!(c.model[i], s.model.with_step(0.1));
            assert_eq!(c.delay[i], Delay::new(s.tau, 0.1));
            assert_eq!((c.x[i], c.v[i], c.length[i]), (s.x0, s.v0, s.length));
            assert_eq!(c.leader_len[i], leader.length);
        }
        assert_eq!(c.fvdm, 6);
    }
}
