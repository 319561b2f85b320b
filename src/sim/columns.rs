//! The engine's per-vehicle arrays from the vehicles' specs, in one pass:
//! a million specs are 112 MB, and a pass over them for each array took a
//! tenth of a million drivers' set-up.

use super::{road, Delay, Kind, VehicleSpec};
use crate::model::Model;

/// Every array `Sim::new` takes from the specs, vehicle `i` at index `i`.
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
    /// The columns of `vehicles` on a ring (`ring`) or a straight road, at
    /// step `dt`.
    pub(super) fn of(vehicles: &[VehicleSpec], ring: bool, dt: f64) -> Columns {
        let n = vehicles.len();
        let f64s = || Vec::with_capacity(n);
        let mut c = Columns {
            x: f64s(),
            v: f64s(),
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
        for (i, s) in vehicles.iter().enumerate() {
            let leader = road::leader(ring, n, i).map(|j| &vehicles[j]);
            c.x.push(s.x0);
            c.v.push(s.v0);
            c.kind.push(s.kind);
            c.length.push(s.length);
            c.leader_len.push(leader.map_or(0.0, |l| l.length));
            c.model.push(s.model.with_step(dt));
            c.constant_behind
                .push(s.model.constant_behind(leader.map(|l| &l.model)));
            c.delay.push(Delay::new(s.tau, dt));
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
