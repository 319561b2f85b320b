//! Runs of one kind of driver (docs/architecture.md, "Runs of one
//! driver"): `runs[i]` counts the vehicles from `i` on (at most 255) whose
//! FVDM or IDM law, law constant, delay, bounds, leader length and safety
//! rule are vehicle `i`'s to the bit. The groups of four inside a run read
//! the run's first vehicle's parameters, broadcast to the lanes, instead of
//! gathering four each (the same values, so the same bits): the other
//! vehicles' 104 bytes of law, constant, delay, bounds and leader length,
//! and 48 of safety rule, are not read.

use super::Delay;
use crate::model::{Model, SafeSpeed};

/// One vehicle's parameters for [`runs`], but its law.
pub(super) struct Driver<'a> {
    pub constant: f64,
    pub delay: Delay,
    pub bounds: (f64, f64),
    pub leader_len: f64,
    pub safety: &'a SafeSpeed,
}

/// An FVDM or IDM law's kind and parameters; `None` for any other law
/// (never grouped).
fn law(m: &Model) -> Option<(u8, [f64; 6])> {
    matches!(m, Model::Fvdm(_) | Model::Idm(_)).then(|| m.parameters())
}

/// What else a vehicle's law pass reads besides its state.
fn rest(d: &Driver<'_>) -> [f64; 5] {
    [
        d.constant,
        d.delay.frac,
        d.bounds.0,
        d.bounds.1,
        d.leader_len,
    ]
}

/// Whether `a` and `b` are the same bits, one by one: built as arrays of
/// bits and compared as blocks, the keys went through the stack, and the
/// wide reloads waited for the narrow stores (a tenth of a million drivers'
/// set-up).
pub(super) fn bits_eq<const N: usize>(a: [f64; N], b: [f64; N]) -> bool {
    a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Whether two laws are one FVDM or IDM law, to the bit.
fn same_law(a: &Model, b: &Model) -> bool {
    match (law(a), law(b)) {
        (Some((ka, la)), Some((kb, lb))) => ka == kb && bits_eq(la, lb),
        _ => false,
    }
}

/// Whether two drivers of one law have the same constants, delays, bounds,
/// leader lengths and rules, to the bit.
fn same_rest(a: &Driver<'_>, b: &Driver<'_>) -> bool {
    a.delay.steps == b.delay.steps
        && bits_eq(rest(a), rest(b))
        && a.safety.bits() == b.safety.bits()
}

/// `runs[i]` for vehicles `0..n`, vehicle `i` described by `driver(i)`,
/// its law `law(i)`: the laws alone first, so that drivers drawn from an
/// inventory are told apart without reading the rest.
pub(super) fn runs<'a>(
    n: usize,
    law: impl Fn(usize) -> &'a Model,
    driver: impl Fn(usize) -> Driver<'a>,
) -> Vec<u8> {
    let mut runs = vec![1u8; n];
    let Some(last) = n.checked_sub(1) else {
        return runs;
    };
    // vehicle i + 1's driver, when the step before read it
    let mut next: Option<Driver<'a>> = None;
    for i in (0..last).rev() {
        if !same_law(law(i), law(i + 1)) {
            next = None;
            continue;
        }
        let (me, after) = (driver(i), next.take().unwrap_or_else(|| driver(i + 1)));
        if same_rest(&me, &after) {
            runs[i] = runs[i + 1].saturating_add(1);
        }
        next = Some(me);
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::TEST_LAW;

    fn driver<'a>(
        model: &'a Model,
        tau_steps: usize,
        safety: &'a SafeSpeed,
    ) -> (&'a Model, Driver<'a>) {
        let d = Driver {
            constant: 0.5,
            delay: Delay {
                steps: tau_steps,
                frac: 0.0,
            },
            bounds: (-9.0, f64::INFINITY),
            leader_len: 4.5,
            safety,
        };
        (model, d)
    }

    #[test]
    fn a_run_ends_where_any_parameter_changes() {
        let law = Model::Fvdm(TEST_LAW);
        let other = Model::Fvdm(crate::model::Fvdm {
            v0: TEST_LAW.v0 + 1.0,
            ..TEST_LAW
        });
        let (off, on) = (SafeSpeed::none(), SafeSpeed::new(3.0, 3.0, 2.0, 0.5, 0.1));
        let idm = Model::Idm(crate::model::TEST_IDM);
        // an IDM of the FVDM's six numbers: another law all the same
        let twin = Model::Idm(crate::model::Idm {
            v0: TEST_LAW.alpha,
            t: TEST_LAW.beta,
            a: TEST_LAW.v0,
            b: TEST_LAW.m,
            s0: TEST_LAW.bf,
            delta: TEST_LAW.bc,
        });
        // 0-2 one driver; 3 another delay; 4-5 another rule; 6 another
        // law; 7-8 IDM; 9-10 the first driver again; 11 its IDM twin
        let ds = [
            driver(&law, 2, &off),
            driver(&law, 2, &off),
            driver(&law, 2, &off),
            driver(&law, 3, &off),
            driver(&law, 2, &on),
            driver(&law, 2, &on),
            driver(&other, 2, &on),
            driver(&idm, 2, &on),
            driver(&idm, 2, &on),
            driver(&law, 2, &off),
            driver(&law, 2, &off),
            driver(&twin, 2, &off),
        ];
        let got = runs(ds.len(), |i| ds[i].0, |i| Driver { ..ds[i].1 });
        assert_eq!(got, [3, 2, 1, 1, 2, 1, 1, 2, 1, 2, 1, 1]);
        assert!(runs(0, |i| ds[i].0, |i| Driver { ..ds[i].1 }).is_empty());
    }

    #[test]
    fn a_long_run_saturates() {
        let (law, off) = (Model::Fvdm(TEST_LAW), SafeSpeed::none());
        let got = runs(600, |_| &law, |_| driver(&law, 2, &off).1);
        assert_eq!(got[0], 255);
        assert_eq!(got[600 - 255], 255);
        assert_eq!(got[599], 1);
        assert_eq!(got[590], 10);
    }
}
