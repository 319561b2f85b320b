//! The engine's per-vehicle arrays from the vehicles' specs, in one pass:
//! a million specs are 112 MB, and a pass over them for each array took a
//! tenth of a million drivers' set-up.

use super::{road, Delay, Kind, VehicleSpec};
use crate::model::{fingerprint, Model};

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
        let mut own = Constants::new(n);
        for (i, s) in vehicles.iter().enumerate() {
            let leader = road::leader(ring, n, i).map(|j| &vehicles[j]);
            c.x.push(s.x0);
            c.v.push(s.v0);
            c.kind.push(s.kind);
            c.length.push(s.length);
            c.leader_len.push(leader.map_or(0.0, |l| l.length));
            c.model.push(s.model.with_step(dt));
            c.constant_behind.push(
                s.model
                    .constant_behind_or(leader.map(|l| &l.model), || own.of(&s.model)),
            );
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

/// [`Model::constant`] of each distinct law once: the FVDM's is a `tanh`,
/// which for a million drivers drawn from 172 fits was a tenth of their
/// set-up. A direct-mapped table keyed by the law's kind and parameter bits:
/// a law is a function of those, so a hit is the constant to the last bit
/// (and laws that differ only in a zero's sign miss, and compute their own).
/// Large roads get up to [`Constants::MAX_SLOTS`] slots: with 512, about a
/// quarter of 172 fits shared a slot with another and, drawn in random
/// order, evicted each other (a tenth of the vehicles took a `tanh`).
struct Constants {
    slots: Vec<Option<(Key, f64)>>,
    /// How far a fingerprint is shifted to index `slots`.
    shift: u32,
    /// The slot of the last law, which a run of one driver hits.
    last: usize,
}

type Key = (u8, [u64; 6]);

impl Constants {
    const MAX_SLOTS: usize = 1 << 13;

    /// A table for `n` vehicles: a slot each, up to [`Self::MAX_SLOTS`].
    fn new(n: usize) -> Constants {
        let slots = n.next_power_of_two().clamp(64, Self::MAX_SLOTS);
        Constants {
            slots: vec![None; slots],
            shift: 64 - slots.trailing_zeros(),
            last: 0,
        }
    }

    fn of(&mut self, m: &Model) -> f64 {
        let (kind, p) = m.parameters();
        // compared word by word: a key built as an array on the stack and
        // compared as blocks waits on store forwarding
        let hit = |slot: &Option<(Key, f64)>| match slot {
            Some(((k, bits), c))
                if *k == kind && bits.iter().zip(&p).all(|(b, x)| *b == x.to_bits()) =>
            {
                Some(*c)
            }
            _ => None,
        };
        if let Some(c) = hit(&self.slots[self.last]) {
            return c;
        }
        let key: Key = (kind, p.map(f64::to_bits));
        self.last = self.index(&key);
        if let Some(c) = hit(&self.slots[self.last]) {
            return c;
        }
        let c = m.constant();
        self.slots[self.last] = Some((key, c));
        c
    }

    /// The key's fingerprint's top bits.
    fn index(&self, (kind, bits): &Key) -> usize {
        (fingerprint(*kind, bits.iter().copied()) >> self.shift) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Fvdm, Krauss};

    /// Remembered constants are each law's own, to the bit: many laws
    /// sharing slots, repeated, and two that differ only in a zero's sign.
    #[test]
    fn remembered_constants_are_each_laws_own() {
        let law = |k: usize, m: f64| Fvdm {
            alpha: 0.5,
            beta: 0.2,
            v0: 10.0,
            m,
            bf: 10.0 + 0.01 * k as f64,
            bc: 2.0 + k as f64,
        };
        let mut laws: Vec<Model> = (0..2000)
            .map(|k| Model::Fvdm(law(k % 1300, 0.1 + 0.001 * k as f64)))
            .collect();
        laws.extend([0.0, -0.0].map(|m| Model::Fvdm(law(1, m))));
        laws.push(Model::Krauss(Krauss::new(2.6, 4.5, 1.0, 2.5, 30.0)));
        // 64 slots for 2,003 laws: most share one
        let mut memo = Constants::new(1);
        for _ in 0..2 {
            for m in &laws {
                assert_eq!(memo.of(m).to_bits(), m.constant().to_bits(), "{m:?}");
            }
        }
        let zeros = &laws[2000..2002];
        assert_ne!(zeros[0].constant().to_bits(), zeros[1].constant().to_bits());
    }
}
