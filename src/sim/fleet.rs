//! A road's vehicles as the distinct drivers among them and, per vehicle,
//! its driver and start: a million vehicles drawn from 172 fits are 172
//! specs and 20 bytes a vehicle, not a million specs of 112 bytes, and what
//! follows from a driver alone (its law's constant, its delay, its safety
//! rule) is computed once a driver.

use super::runs::bits_eq;
use super::VehicleSpec;

/// The vehicles of a road, vehicle `i` driven by `drivers[of[i]]` and
/// starting at `x0[i]` with speed `v0[i]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Fleet {
    /// The drivers; their `x0` and `v0` are not read.
    pub drivers: Vec<VehicleSpec>,
    pub of: Vec<u32>,
    pub x0: Vec<f64>,
    pub v0: Vec<f64>,
}

/// Whether two specs are the same driver, to the bit (their starts aside):
/// laws that differ only in a zero's sign are two drivers, as their
/// constants may differ.
fn same_driver(a: &VehicleSpec, b: &VehicleSpec) -> bool {
    let (ka, pa) = a.model.parameters();
    let (kb, pb) = b.model.parameters();
    let rest = |s: &VehicleSpec| [s.tau, s.length, s.accel_min, s.accel_max];
    a.kind == b.kind && ka == kb && bits_eq(pa, pb) && bits_eq(rest(a), rest(b))
}

impl Fleet {
    /// An empty fleet with room for `n` vehicles.
    pub fn with_capacity(n: usize) -> Fleet {
        Fleet {
            drivers: Vec::new(),
            of: Vec::with_capacity(n),
            x0: Vec::with_capacity(n),
            v0: Vec::with_capacity(n),
        }
    }

    /// The fleet of `specs`, vehicle `i` at index `i`: a vehicle the same
    /// driver as the one before it shares its driver.
    pub fn from_specs(specs: Vec<VehicleSpec>) -> Fleet {
        let mut f = Fleet::with_capacity(specs.len());
        for s in specs {
            let same = f.drivers.last().is_some_and(|d| same_driver(d, &s));
            if !same {
                f.drivers.push(s.clone());
            }
            f.push(f.drivers.len() - 1, s.x0, s.v0);
        }
        f
    }

    /// Add a driver; its index.
    pub fn add_driver(&mut self, spec: VehicleSpec) -> usize {
        self.drivers.push(spec);
        self.drivers.len() - 1
    }

    /// Add a vehicle driven by driver `d`, starting at `x0` with speed `v0`.
    pub fn push(&mut self, d: usize, x0: f64, v0: f64) {
        debug_assert!(d < self.drivers.len());
        self.of.push(d as u32);
        self.x0.push(x0);
        self.v0.push(v0);
    }

    pub fn len(&self) -> usize {
        self.of.len()
    }

    pub fn is_empty(&self) -> bool {
        self.of.is_empty()
    }

    /// Vehicle `i`'s driver (its `x0` and `v0` not its start: see
    /// [`Fleet::x0`]).
    #[inline]
    pub fn spec(&self, i: usize) -> &VehicleSpec {
        &self.drivers[self.of[i] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Fvdm, Model};
    use crate::sim::Kind;

    fn spec(m: f64, x0: f64) -> VehicleSpec {
        VehicleSpec {
            kind: Kind::Hdv,
            model: Model::Fvdm(Fvdm {
                alpha: 0.5,
                beta: 0.2,
                v0: 10.0,
                m,
                bf: 10.0,
                bc: 2.0,
            }),
            tau: 0.3,
            length: 4.5,
            accel_min: -9.0,
            accel_max: f64::INFINITY,
            x0,
            v0: 1.0,
        }
    }

    /// Neighbours of one driver share it, whatever their starts; a zero of
    /// the other sign is another driver; every vehicle keeps its own spec.
    #[test]
    fn specs_become_drivers_and_back() {
        let specs = vec![
            spec(0.1, 0.0),
            spec(0.1, -10.0),
            spec(0.0, -20.0),
            spec(-0.0, -30.0),
            spec(0.1, -40.0),
        ];
        let f = Fleet::from_specs(specs.clone());
        assert_eq!(f.of, [0, 0, 1, 2, 3]);
        for (i, s) in specs.iter().enumerate() {
            let d = f.spec(i);
            assert_eq!((d.model, d.tau), (s.model, s.tau));
            assert_eq!((f.x0[i], f.v0[i]), (s.x0, s.v0));
        }
    }
}
