//! The calibration objective: error measures against a hand-computed case,
//! and the simulated follower against the engine's own `Sim`.

mod common;

use cavsim::calibrate::objective::{Objective, Workspace, COLLISION_PENALTY};
use cavsim::model::{Fvdm, Idm, Model, VStarSource};
use cavsim::sim::{Kind, LeaderProfile, Sim, Topology, UpdateRule, VehicleSpec};

/// FVDM whose optimal velocity at h = 30 m is exactly (to rounding) 10 m/s.
fn at_equilibrium() -> Model {
    let (m, bf, bc) = (0.1, 20.0, 5.0);
    let v0 = 10.0 / ((m * (30.0f64 - bf)).tanh() - (m * (bc - bf)).tanh());
    Model::Fvdm(Fvdm {
        alpha: 1.0,
        beta: 0.5,
        v0,
        m,
        bf,
        bc,
    })
}

#[test]
fn error_measures_match_hand_computation() {
    // Leader at a constant 10 m/s, 30 m ahead of a follower starting at its
    // equilibrium speed: the simulated headway stays 30 m, so
    // s_sim - s_data = 0, 2, -2, 5, 0, -10 for the measured headways below.
    let dt = 0.1;
    let s_data = vec![30.0, 28.0, 32.0, 25.0, 30.0, 40.0];
    let x_lead: Vec<f64> = (0..6).map(|k| 30.0 + 10.0 * k as f64 * dt).collect();
    let v_lead = vec![10.0; 6];
    // By hand, with mean(s) = 185/6:
    // F_mix = sqrt((4/28 + 4/32 + 25/25 + 100/40) / 6 / (185/6))  = 0.142712281765780
    // F_rel = sqrt(((2/28)^2 + (2/32)^2 + (5/25)^2 + (10/40)^2) / 6) = 0.136325768422754
    // F_abs = sqrt((4 + 4 + 25 + 100) / 6) / (185/6)               = 0.152696723154871
    for rule in [UpdateRule::Ballistic, UpdateRule::Euler] {
        for tau in [0.0, 0.35, 1.2] {
            let obj = Objective::from_parts(
                dt,
                4.5,
                rule,
                0.0,
                10.0,
                x_lead.clone(),
                v_lead.clone(),
                s_data.clone(),
            );
            let mut ws = Workspace::new(2.0, dt);
            let e = obj.evaluate(&at_equilibrium(), tau, &mut ws);
            assert!(!e.collided);
            assert!((e.f_mix - 0.142712281765780).abs() < 1e-9, "{e:?}");
            assert!((e.f_rel - 0.136325768422754).abs() < 1e-9, "{e:?}");
            assert!((e.f_abs - 0.152696723154871).abs() < 1e-9, "{e:?}");
            assert_eq!(obj.f_mix(&at_equilibrium(), tau, &mut ws), e.f_mix);
            let sim = obj.simulate(&at_equilibrium(), tau);
            assert!(sim.iter().all(|s| (s - 30.0).abs() < 1e-9), "{sim:?}");
        }
    }
}

#[test]
fn collisions_and_degenerate_laws_give_large_finite_errors() {
    // The leader stands still 30 m ahead; a follower that ignores it
    // (V = 30 m/s everywhere, beta = 0 ... large v0, tiny m) runs into it.
    let dt = 0.1;
    let n = 200;
    let obj = Objective::from_parts(
        dt,
        4.5,
        UpdateRule::Ballistic,
        0.0,
        20.0,
        vec![30.0; n],
        vec![0.0; n],
        vec![30.0; n],
    );
    let mut ws = Workspace::new(2.0, dt);
    let blind = Model::Fvdm(Fvdm {
        alpha: 1.0,
        beta: 0.0,
        v0: 30.0,
        m: 1e-5,
        bf: -1e6,
        bc: -2e6,
    });
    let e = obj.evaluate(&blind, 0.0, &mut ws);
    assert!(e.collided);
    assert!(e.f_mix > COLLISION_PENALTY && e.f_mix <= 2.0 * COLLISION_PENALTY);
    // a later collision (slower start) scores better, so the search has a slope
    let slow = Objective::from_parts(
        dt,
        4.5,
        UpdateRule::Ballistic,
        0.0,
        2.0,
        vec![30.0; n],
        vec![0.0; n],
        vec![30.0; n],
    );
    let late = slow.evaluate(&blind, 0.0, &mut ws);
    assert!(late.collided && late.f_mix < e.f_mix, "{late:?} {e:?}");
    // degenerate laws: no NaN whatever the output of the law
    let degenerate = [
        Model::Idm(Idm {
            v0: 0.0,
            t: 1.0,
            a: 0.0,
            b: 0.0,
            s0: 2.0,
            delta: 4.0,
        }),
        Model::Fvdm(Fvdm {
            alpha: f64::NAN,
            beta: 1.0,
            v0: 10.0,
            m: 0.1,
            bf: 20.0,
            bc: 5.0,
        }),
        Model::Fvdm(Fvdm {
            alpha: 1e300,
            beta: 1e300,
            v0: 1e300,
            m: 10.0,
            bf: 0.1,
            bc: 0.1,
        }),
    ];
    for law in degenerate {
        for tau in [0.0, 0.25] {
            let e = obj.evaluate(&law, tau, &mut ws);
            assert!(
                e.f_mix.is_finite() && e.f_rel.is_finite() && e.f_abs.is_finite(),
                "{law:?}: {e:?}"
            );
            assert!(obj.f_mix(&law, tau, &mut ws).is_finite());
        }
    }
}

/// The objective's follower is the engine's follower: simulate the same
/// leader and follower with `Sim` (straight road, the head driving the
/// measured speed trace) and compare every headway.
#[test]
fn simulated_follower_matches_the_engine() {
    let pair = &common::read_pairs("i80_pairs_extract.csv")[0];
    let dt = pair.dt;
    let n = pair.len();
    let ts: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    let laws = [
        Model::Fvdm(Fvdm {
            alpha: 1.2,
            beta: 1.0,
            v0: 10.0,
            m: 0.1,
            bf: 20.0,
            bc: 5.0,
        }),
        Model::Idm(Idm {
            v0: 25.0,
            t: 1.2,
            a: 1.5,
            b: 2.0,
            s0: 2.0,
            delta: 4.0,
        }),
    ];
    for law in laws {
        for rule in [UpdateRule::Ballistic, UpdateRule::Euler] {
            for tau in [0.0, 0.5, 0.35] {
                let spec = |model, x0, v0| VehicleSpec {
                    kind: Kind::Hdv,
                    model,
                    tau,
                    length: pair.leader_length,
                    accel_min: f64::NEG_INFINITY,
                    accel_max: f64::INFINITY,
                    x0,
                    v0,
                };
                let leader = LeaderProfile::Trace {
                    t: ts.clone(),
                    v: pair.v_leader.clone(),
                    file: String::new(),
                };
                let mut sim = Sim::new(
                    Topology::Straight { leader },
                    vec![
                        spec(law, pair.x_leader[0], pair.v_leader[0]),
                        spec(law, pair.x_follower[0], pair.v_follower[0]),
                    ],
                    dt,
                    rule,
                    VStarSource::MeanSpeed,
                );
                let (mut xl, mut vl, mut h) = (vec![], vec![], vec![]);
                for _ in 0..n {
                    xl.push(sim.x[0]);
                    vl.push(sim.v[0]);
                    h.push(sim.h[1]);
                    sim.step();
                }
                assert!(sim.collisions.is_empty());
                let obj = Objective::from_parts(
                    dt,
                    pair.leader_length,
                    rule,
                    pair.x_follower[0],
                    pair.v_follower[0],
                    xl,
                    vl,
                    h.clone(),
                );
                let s = obj.simulate(&law, tau);
                for k in 0..n {
                    assert!(
                        (s[k] - h[k]).abs() < 1e-9,
                        "{} {rule:?} tau {tau} frame {k}: {} vs {}",
                        law.name(),
                        s[k],
                        h[k]
                    );
                }
                let mut ws = Workspace::new(tau, dt);
                assert!(obj.evaluate(&law, tau, &mut ws).f_mix < 1e-9);
            }
        }
    }
}

#[test]
fn candidates_evaluated_in_a_batch_score_exactly_as_alone() {
    use cavsim::calibrate::objective::{BatchWorkspace, BATCH};
    use cavsim::calibrate::space::{ModelKind, ParamSpace};
    use rand::{Rng, SeedableRng};
    let pair = &common::read_pairs("i80_pairs_extract.csv")[0];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    // a follower that ignores its leader collides: a batch mixes collided and not
    let blind = Model::Fvdm(Fvdm {
        alpha: 1.0,
        beta: 0.0,
        v0: 30.0,
        m: 1e-5,
        bf: -1e6,
        bc: -2e6,
    });
    for rule in [UpdateRule::Ballistic, UpdateRule::Euler] {
        let obj = Objective::new(pair, 0, pair.len(), rule);
        // a batch workspace shallower than some delays: it must grow
        let mut batch = BatchWorkspace::new(0.5, pair.dt);
        let mut ws = Workspace::new(2.0, pair.dt);
        for kind in [ModelKind::Fvdm, ModelKind::Ovm, ModelKind::Idm] {
            let sp = ParamSpace::new(kind, None);
            for round in 0..40 {
                let mut cands: Vec<(Model, f64)> = (0..BATCH)
                    .map(|_| {
                        let u: Vec<f64> = (0..sp.dim()).map(|_| rng.random()).collect();
                        sp.decode(&u)
                    })
                    .collect();
                match round % 4 {
                    0 => cands[0].1 = 0.0,
                    1 => cands[BATCH - 1] = (blind, 0.3),
                    2 => cands.iter_mut().for_each(|c| c.1 = 0.0),
                    _ => {}
                }
                let laws = std::array::from_fn(|l| cands[l].0);
                let taus = std::array::from_fn(|l| cands[l].1);
                let got = obj.f_mix_batch(&laws, &taus, &mut batch);
                for (l, (law, tau)) in cands.iter().enumerate() {
                    let alone = obj.f_mix(law, *tau, &mut ws);
                    assert_eq!(
                        got[l].to_bits(),
                        alone.to_bits(),
                        "{kind:?} {rule:?} candidate {l}: {law:?} tau {tau}"
                    );
                }
            }
        }
    }
}
