//! A large road's per-step measures taken in the engine's update pass (a
//! watched step, docs/architecture.md, "Measures in the update pass")
//! against the pass of their own after the step.

use super::extremes::Totals;
use super::metrics::Observer;
use super::tests::SUGIYAMA;
use super::{Sim, Topology};

/// Step `make()` twice over: measured by a pass after each step
/// ([`Observer::every_step`]) and in the step's update pass (a watched
/// step, as `run::drive`), with `threads` chunks on a pool of two; every
/// total, speed range and stopped flag must be equal after every step.
/// Returns the totals, for the caller to check the run had stops,
/// closing pairs and collisions to measure.
fn watched_as_scanned(
    make: impl Fn() -> Sim,
    (warmup, threads, steps): (f64, usize, usize),
) -> Totals {
    let (mut a, mut b) = (make(), make());
    b.set_threads(threads);
    let (mut oa, mut ob) = (
        Observer::new(&a.state(), warmup),
        Observer::new(&b.state(), warmup),
    );
    oa.every_step(&a.state());
    ob.every_step(&b.state());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| {
        for k in 0..steps {
            a.step();
            oa.every_step(&a.state());
            match ob.watch(b.next_t()) {
                Some(w) => {
                    b.step_watched(w);
                    ob.watched(&b.state());
                }
                None => {
                    b.step();
                    ob.every_step(&b.state());
                }
            }
            let (ea, eb) = (oa.extremes(), ob.extremes());
            assert_eq!(ea.run, eb.run, "step {k}");
            assert_eq!((ea.head, ea.tail), (eb.head, eb.tail), "step {k}");
            assert!(ea.stopped() == eb.stopped(), "step {k}");
        }
    });
    assert_eq!(a.x, b.x);
    oa.extremes().run
}

/// `n` delayed FVDM drivers at the Sugiyama ring's density, every
/// fifth one starting at a third of its speed.
fn crowded_ring(n: usize, tau: f64) -> Sim {
    let mut sim = super::tests::ring_of(n, n as f64 * 230.0 / 22.0, SUGIYAMA, tau, 0.5);
    for v in sim.v.iter_mut().step_by(5) {
        *v /= 3.0;
    }
    sim
}

/// `n` delayed FVDM drivers with the safety rule, 25 m apart behind a
/// head that brakes to a stop and starts again.
fn braking_platoon(n: usize) -> Sim {
    use super::{Kind, LeaderProfile, UpdateRule, VehicleSpec};
    use crate::model::SafeSpeed;
    let speed = SUGIYAMA.ov(25.0);
    let specs = (0..n)
        .map(|i| VehicleSpec {
            kind: Kind::Hdv,
            model: crate::model::Model::Fvdm(SUGIYAMA),
            tau: 0.25,
            length: 4.5,
            accel_min: -9.0,
            accel_max: 3.0,
            x0: -(i as f64) * 25.0,
            v0: speed,
        })
        .collect();
    let leader = LeaderProfile::Brake {
        speed,
        decel: 1.0,
        start: 2.0,
        duration: 20.0,
        recovery: Some(1.0),
    };
    let road = Topology::Straight { leader };
    let rule = UpdateRule::Ballistic;
    let mut sim = Sim::new(road, specs, 0.1, rule, crate::model::VStarSource::MeanSpeed);
    // the safety rule keeps them apart: closing pairs without overlaps
    sim.set_safety(vec![SafeSpeed::new(6.0, 6.0, 1.0, 0.25, 0.1); n]);
    sim
}

#[test]
fn watched_steps_measure_as_a_pass_after_the_step() {
    // 23 drivers (vector groups and a scalar tail), too close for their
    // delay: stop-and-go with collisions; observed from t = 0 and after
    // a warm-up
    let ring = || crowded_ring(23, 0.6);
    for warmup in [0.0, 20.0] {
        let t = watched_as_scanned(ring, (warmup, 1, 3000));
        assert!(t.stops > 10 && t.min_ttc < 1.0 && t.min_h < 4.0, "{t:?}");
    }
    // a straight platoon behind a head braking to a stop
    let t = watched_as_scanned(|| braking_platoon(30), (0.0, 1, 900));
    assert!(t.stops >= 30 && t.min_ttc > 0.0 && t.min_ttc < 2.0, "{t:?}");
    // a ring large enough for a threaded step, split three ways
    let big = || crowded_ring(20_011, 0.6);
    let t = watched_as_scanned(big, (0.0, 3, 200));
    assert!(t.stops > 100 && t.min_h < 4.0, "{t:?}");
}
