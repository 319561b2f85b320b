//! `sim::local::step_radius` against the engine itself: one delayed FVDM
//! follower, displaced slightly from its equilibrium behind a head at
//! constant speed, grows or decays by the predicted factor per step (the
//! linear regime, where the two are the same system).

use cavsim::model::{Fvdm, Model, VStarSource};
use cavsim::sim::leader::LeaderProfile;
use cavsim::sim::local::step_radius;
use cavsim::sim::road::Topology;
use cavsim::sim::{Kind, Sim, UpdateRule, VehicleSpec};

/// The follower's largest speed deviation over steps `[a, b)`.
fn deviation(sim: &mut Sim, v: f64, a: usize, b: usize, k: &mut usize) -> f64 {
    let mut m = 0.0f64;
    while *k < b {
        sim.step();
        *k += 1;
        if *k >= a {
            m = m.max((sim.v[1] - v).abs());
        }
    }
    m
}

fn measured_and_predicted(law: Fvdm, tau: f64, dt: f64, dx: f64) -> (f64, f64) {
    let v = 6.0;
    let h = law.ov_inverse(v).expect("an equilibrium at 6 m/s");
    let spec = |model, x0| VehicleSpec {
        kind: Kind::Hdv,
        model,
        tau,
        length: 4.5,
        accel_min: f64::NEG_INFINITY,
        accel_max: f64::INFINITY,
        x0,
        v0: v,
    };
    let specs = vec![spec(Model::Fvdm(law), 0.0), spec(Model::Fvdm(law), -h + dx)];
    let leader = LeaderProfile::Constant { speed: v };
    let mut sim = Sim::new(
        Topology::Straight { leader },
        specs,
        dt,
        UpdateRule::Ballistic,
        VStarSource::MeanSpeed,
    );
    let mut k = 0;
    // 10-15 s and 25-30 s: past the fast transients, far from any
    // nonlinearity (a growing 1e-9 m) and from rounding (a decaying 1e-2 m)
    let s = (5.0 / dt) as usize;
    let early = deviation(&mut sim, v, 2 * s, 3 * s, &mut k);
    let late = deviation(&mut sim, v, 5 * s, 6 * s, &mut k);
    let measured = (late / early).powf(1.0 / (3 * s) as f64);
    let g = Model::Fvdm(law).gains_at(h, 4.5, v, v);
    (measured, step_radius(g, tau, dt, UpdateRule::Ballistic))
}

#[test]
fn the_engine_grows_or_decays_by_the_predicted_factor_per_step() {
    // a stiff I-80 fit (the paper's bounds): within its delay margin, yet
    // unstable at 0.1 s
    let stiff = Fvdm {
        alpha: 9.26,
        beta: 1.10,
        v0: 13.6,
        m: 0.048,
        bf: 31.4,
        bc: 4.93,
    };
    let (m, p) = measured_and_predicted(stiff, 0.104, 0.1, 1e-9);
    assert!(
        p > 1.0 && (m - p).abs() < 2e-3,
        "measured {m}, predicted {p}"
    );
    // a soft one, and a delay between steps: stable, decaying as predicted
    let soft = Fvdm {
        alpha: 1.5,
        beta: 0.6,
        ..stiff
    };
    let (m, p) = measured_and_predicted(soft, 0.25, 0.1, 1e-2);
    assert!(
        p < 1.0 && (m - p).abs() < 2e-3,
        "measured {m}, predicted {p}"
    );
}
