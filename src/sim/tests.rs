use super::*;
use crate::model::{Fvdm, SafeSpeed};

/// The FVDM drivers of Sugiyama's ring (scenarios/sugiyama_ring.toml),
/// unstable at its density.
pub(crate) const SUGIYAMA: Fvdm = Fvdm {
    alpha: 1.5,
    beta: 0.2,
    v0: 10.0,
    m: 0.15,
    bf: 10.0,
    bc: 7.0,
};

pub(crate) fn ring_of(n: usize, length: f64, law: Fvdm, tau: f64, dx: f64) -> Sim {
    let h = length / n as f64;
    let v = law.ov(h);
    let specs = (0..n)
        .map(|i| VehicleSpec {
            kind: Kind::Hdv,
            model: Model::Fvdm(law),
            tau,
            length: 4.0,
            accel_min: f64::NEG_INFINITY,
            accel_max: f64::INFINITY,
            x0: -(i as f64) * h + if i == 0 { dx } else { 0.0 },
            v0: v,
        })
        .collect();
    Sim::new(
        Topology::Ring { length },
        specs,
        0.1,
        UpdateRule::Ballistic,
        VStarSource::MeanSpeed,
    )
}

#[test]
fn equilibrium_ring_stays_at_equilibrium() {
    // linearly stable parameters (V'(h*) = 1.19 < alpha/2 + beta = 1.5), with
    // a delay; an unstable ring would amplify round-off instead
    let law = Fvdm {
        alpha: 2.0,
        beta: 0.5,
        v0: 8.0,
        m: 0.15,
        bf: 10.0,
        bc: 5.0,
    };
    let mut sim = ring_of(22, 230.0, law, 0.25, 0.0);
    let h0 = sim.h.clone();
    for _ in 0..100_000 {
        sim.step();
    }
    for (a, b) in sim.h.iter().zip(&h0) {
        assert!((a - b).abs() < 1e-9, "headway drifted {a} vs {b}");
    }
    assert!(sim.collisions.is_empty());
}

#[test]
fn collisions_are_recorded_and_state_stays_finite() {
    // a vehicle placed on top of its leader
    let law = Fvdm {
        alpha: 2.0,
        beta: 0.5,
        v0: 8.0,
        m: 0.15,
        bf: 10.0,
        bc: 5.0,
    };
    let mut sim = ring_of(10, 100.0, law, 0.0, 7.0);
    for _ in 0..1000 {
        sim.step();
    }
    assert!(!sim.collisions.is_empty());
    assert_eq!(sim.collisions[0].t, 0.0);
    assert_eq!(sim.collisions[0].leader, 9);
    assert!(sim.x.iter().chain(&sim.v).all(|x| x.is_finite()));
    assert!(sim.v.iter().all(|&v| v >= 0.0));
}

#[test]
fn bound4_is_bound_in_every_lane() {
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    let accs = [nan, -inf, -20.0, -9.0, -3.0, -0.0, 0.0, 5.0, 7.5, inf];
    let los = [nan, -inf, -9.0, -3.0, 6.0];
    let his = [nan, inf, 2.0, 5.0, -5.0];
    let mut cases = Vec::new();
    for &a in &accs {
        for &lo in &los {
            for &hi in &his {
                cases.push((a, lo, hi));
            }
        }
    }
    // every case in every lane, beside each other case
    let mut insides = 0;
    for (j, c) in cases.chunks(3).enumerate() {
        for shift in 0..4 {
            let lane = |k: usize| c[(k + shift + j) % c.len()];
            let (a, lo, hi) = (
                std::array::from_fn(|k| lane(k).0),
                std::array::from_fn(|k| lane(k).1),
                std::array::from_fn(|k| lane(k).2),
            );
            let got = bound4(a, lo, hi);
            // bound's first case in each lane, as inside_lanes4 finds it
            let lanes: u32 = (0..4)
                .map(|k| u32::from(a[k] >= lo[k] && a[k] <= hi[k]) << k)
                .sum();
            assert_eq!(inside_lanes4(a, lo, hi), lanes, "{a:?} in {lo:?}, {hi:?}");
            let first = lanes == 0b1111;
            insides += usize::from(first);
            let one_mask = bound4_inside(a, lo, hi).map(f64::to_bits);
            assert_eq!(one_mask, got.map(f64::to_bits), "{a:?} in {lo:?}, {hi:?}");
            for (k, g) in got.iter().enumerate() {
                let (a, lo, hi) = lane(k);
                assert_eq!(
                    g.to_bits(),
                    bound(a, lo, hi).to_bits(),
                    "{a} in [{lo}, {hi}]"
                );
            }
        }
    }
    // groups of four inside their bounds, and groups with one outside
    assert!(
        insides > 0 && insides < cases.len(),
        "{insides} groups inside"
    );
}

/// Rules and noise set for some vehicles in place are those set for every
/// vehicle at once, the others without: the same terms and steps to the bit.
#[test]
fn rules_and_noise_of_some_vehicles_are_those_of_all() {
    let law = crate::model::TEST_LAW;
    let some: Vec<usize> = (0..30).filter(|i| i % 3 != 1).collect();
    let rule = |i: usize, tau: f64| SafeSpeed::new(3.0 + 0.1 * i as f64, 4.0, 1.5, tau, 0.1);
    let noise = |i: usize| driver::Noise {
        sigma: 0.1 + 0.01 * i as f64,
        tau: 2.0,
    };
    let mut parts = ring_of(30, 330.0, law, 0.35, 0.5);
    let mut whole = ring_of(30, 330.0, law, 0.35, 0.5);
    parts.set_safety_of(some.iter().copied(), rule);
    parts.set_noise_of(some.iter().copied(), noise, 9);
    let chosen = |i: &usize| some.contains(i);
    whole.set_safety(
        (0..30)
            .map(|i| match chosen(&i) {
                true => rule(i, whole.delay_of(i)),
                false => SafeSpeed::none(),
            })
            .collect(),
    );
    let off = driver::Noise {
        sigma: 0.0,
        tau: 1.0,
    };
    let all: Vec<_> = (0..30)
        .map(|i| if chosen(&i) { noise(i) } else { off })
        .collect();
    whole.set_noise(&all, 9);
    assert!(parts.noise_of(3) != 0.0 && parts.noise_of(1) == 0.0);
    for _ in 0..200 {
        for i in 0..30 {
            assert_eq!(parts.safety_of(i), whole.safety_of(i), "vehicle {i}");
            assert_eq!(parts.noise_of(i).to_bits(), whole.noise_of(i).to_bits());
            assert_eq!(parts.v[i].to_bits(), whole.v[i].to_bits());
        }
        parts.step();
        whole.step();
    }
}

/// Delay-line entries stored past the caches (sim/stream.rs) are the
/// plain stores' to the bit: a Sugiyama ring whose jam grows from a 0.5 m
/// displacement, 61 vehicles on one thread and 20,001 on two, each with
/// its lines forced onto that path against the same ring without.
#[test]
fn delay_lines_past_the_caches_are_the_plain_ones() {
    let law = SUGIYAMA;
    for (n, threads, steps) in [(61, 1, 3000), (20_001, 2, 60)] {
        let length = 230.0 / 22.0 * n as f64;
        let mut plain = ring_of(n, length, law, 0.25, 0.5);
        let mut past = ring_of(n, length, law, 0.25, 0.5);
        past.hist.as_mut().expect("delayed").stream_anyway();
        for sim in [&mut plain, &mut past] {
            sim.set_threads(threads);
            for _ in 0..steps {
                sim.step();
            }
        }
        let bits = |s: &Sim| {
            [&s.x, &s.v, &s.h, &s.dv].map(|c| c.iter().map(|x| x.to_bits()).collect::<Vec<u64>>())
        };
        assert_eq!(bits(&plain), bits(&past), "{n} vehicles");
        // the jam has grown: a wrong entry would have changed the road
        let spread = |s: &Sim| s.v.iter().fold(0.0f64, |m, v| m.max(*v)) - s.v[0].min(s.v[1]);
        assert!(spread(&plain) > 0.01, "{n}: {}", spread(&plain));
    }
}
