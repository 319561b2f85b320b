//! Recovery: a follower synthesised by the engine from known FVDM parameters
//! (tau = 0.5 s) behind real I-80 leaders, observed with measurement noise,
//! is calibrated back to the noise level, and its identifiable parameters
//! come back.

mod common;

use cavsim::calibrate::objective::{Objective, Workspace};
use cavsim::calibrate::space::{ModelKind, ParamSpace};
use cavsim::calibrate::{calibrate_pair, Settings};
use cavsim::data::PairTrace;
use cavsim::model::{Fvdm, Model, VStarSource};
use cavsim::sim::{Kind, LeaderProfile, Sim, Topology, UpdateRule, VehicleSpec};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const TRUTH: Fvdm = Fvdm {
    alpha: 1.2,
    beta: 1.1,
    v0: 10.0,
    m: 0.1,
    bf: 20.0,
    bc: 5.0,
};
const TAU: f64 = 0.5;
/// Standard deviation of the position noise on the follower (m).
const NOISE: f64 = 0.3;

/// The measured leader of `real`, and a follower driven by `TRUTH` behind it,
/// starting in equilibrium, with Gaussian position noise.
fn synthesise(real: &PairTrace, seed: u64) -> PairTrace {
    let dt = real.dt;
    let n = real.len();
    let ts: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    let v_l0 = real.v_leader[0];
    let h0 = TRUTH.ov_inverse(v_l0).unwrap();
    let spec = |x0, v0| VehicleSpec {
        kind: Kind::Hdv,
        model: Model::Fvdm(TRUTH),
        tau: TAU,
        length: real.leader_length,
        accel_min: f64::NEG_INFINITY,
        accel_max: f64::INFINITY,
        x0,
        v0,
    };
    let leader = LeaderProfile::Trace {
        t: ts,
        v: real.v_leader.clone(),
        file: String::new(),
    };
    let x_l0 = real.x_leader[0];
    let mut sim = Sim::new(
        Topology::Straight { leader },
        vec![spec(x_l0, v_l0), spec(x_l0 - h0, v_l0)],
        dt,
        UpdateRule::Ballistic,
        VStarSource::MeanSpeed,
    );
    let mut p = real.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, NOISE).unwrap();
    for k in 0..n {
        p.x_leader[k] = sim.x[0];
        p.v_leader[k] = sim.v[0];
        p.x_follower[k] = sim.x[1] + noise.sample(&mut rng);
        p.v_follower[k] = sim.v[1];
        sim.step();
    }
    assert!(sim.collisions.is_empty());
    p
}

#[test]
fn fvdm_with_delay_is_recovered_from_noisy_data() {
    let real = common::read_pairs("i80_pairs_extract.csv");
    for (i, r) in real.iter().enumerate().take(2) {
        let pair = synthesise(r, 100 + i as u64);
        let settings = Settings::new(ParamSpace::new(ModelKind::Fvdm, None), 42);
        let out = calibrate_pair(&pair, i, &settings).unwrap();
        let e = &out.entry;
        // the error of the true parameters is the noise level
        let obj = Objective::new(&pair, 0, pair.len(), UpdateRule::Ballistic);
        let truth = obj.evaluate(&Model::Fvdm(TRUTH), TAU, &mut Workspace::new(TAU, pair.dt));
        let Model::Fvdm(got) = e.params else {
            panic!("not an FVDM")
        };
        eprintln!(
            "pair {i}: F_mix {:.5} (truth {:.5}), tau {:.3}, {got:?}, {} generations",
            e.f_mix, truth.f_mix, e.tau, e.generations
        );
        assert!(
            e.f_mix <= 1.05 * truth.f_mix,
            "{} vs {}",
            e.f_mix,
            truth.f_mix
        );
        // cannot fit the noise itself
        assert!(
            e.f_mix >= 0.8 * truth.f_mix,
            "{} vs {}",
            e.f_mix,
            truth.f_mix
        );
        // identifiable: the delay, the two sensitivities, and the optimal
        // velocity over the headways the follower actually drove at
        assert!((e.tau - TAU).abs() < 0.1, "tau {}", e.tau);
        assert!(
            (got.alpha / TRUTH.alpha - 1.0).abs() < 0.25,
            "alpha {}",
            got.alpha
        );
        assert!(
            (got.beta / TRUTH.beta - 1.0).abs() < 0.25,
            "beta {}",
            got.beta
        );
        let mut hs: Vec<f64> = (0..pair.len()).map(|k| pair.headway(k)).collect();
        hs.sort_by(f64::total_cmp);
        for q in [0.1, 0.5, 0.9] {
            let h = hs[(q * (hs.len() - 1) as f64) as usize];
            let (a, b) = (got.ov(h), TRUTH.ov(h));
            assert!((a - b).abs() < 0.05 * b.max(1.0), "V({h:.1}) = {a} vs {b}");
        }
    }
}
