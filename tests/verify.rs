//! `cavsim verify`: the recorded-leader replay measures what the linear
//! theory predicts for a sinusoidal "record" (an independent truth), and
//! the critical penetration of a sweep is read as documented.

use cavsim::scenario::Scenario;
use cavsim::spectra::Band;
use cavsim::stability::tf::hdv_t;
use cavsim::stability::{CavGains, Hearing};
use cavsim::verify::platoon::{analyser, replay, Settings};
use std::path::Path;

const V: f64 = 8.0;
const AMP: f64 = 0.05;
const W: f64 = 0.5;

/// CAV right behind the head, then three identical delayed FVDM drivers;
/// no noise, no safety rule (a linear check), a small step.
fn scenario() -> Scenario {
    let text = r#"
name = "verify_test"
[road]
type = "straight"
[time]
dt = 0.01
duration = 10.0
[vehicles]
count = 4
[initial]
spacing = "equilibrium"
[leader]
profile = "constant"
speed = 8.0
[humans]
model = "fvdm"
tau = 0.3
params = { alpha = 1.2, beta = 0.3, v0 = 10.0, m = 0.12, bf = 15.0, bc = 6.0 }
[cav]
count = 1
gains = { k1 = 0.2, k2 = 0.5, k3 = 0.3 }
v_star = { source = "ahead", count = 1, range = 500.0 }
"#;
    Scenario::parse(text, Path::new("verify_test.toml")).unwrap()
}

fn settings() -> Settings {
    Settings {
        draws: 1,
        band: Band { lo: 0.2, hi: 1.0 },
        lag_per_vehicle: 5.0,
        segment: 8.0 * std::f64::consts::PI / W,
        bootstrap: 100,
        seed: 1,
    }
}

#[test]
fn a_sine_record_gives_the_linear_theorys_ratios_with_and_without_the_cav() {
    let sc = scenario();
    // a 1,200 s "record" at NGSIM's 0.1 s frames
    let t: Vec<f64> = (0..12_000).map(|k| k as f64 * 0.1).collect();
    let v: Vec<f64> = t.iter().map(|t| V + AMP * (W * t).sin()).collect();
    let s = settings();
    let an = analyser(&s, 0.1).unwrap();
    let r = replay(&sc, "sine", &t, &v, 1, &s, &an).unwrap().unwrap();
    // the linear theory: every human has the same gains at the head's speed
    let built = sc.build(1).unwrap();
    let sim = &built.sim;
    let model = *sim.model(2);
    let h = model.equilibrium_headway(V, 4.5, V).unwrap();
    let g = model.gains_at(h, 4.5, V, V);
    let th = hdv_t(g, 0.3, W).norm();
    let ta = CavGains::new(0.2, 0.5, 0.3, 0.0)
        .t_with(
            W,
            &Hearing::Leader {
                delay: 0.0,
                filter: 0.0,
            },
        )
        .norm();
    assert!(
        th > 1.0,
        "the drivers should amplify at w = {W}: |T| = {th}"
    );
    let close = |got: f64, want: f64, what: &str| {
        assert!(
            (got / want - 1.0).abs() < 0.01,
            "{what}: replay {got}, theory {want}"
        );
    };
    close(r.cav_ratio, ta, "CAV");
    for k in 0..3 {
        close(
            r.without_cav[k],
            th.powi(k as i32 + 1),
            &format!("human {} without", k + 1),
        );
    }
    // with the CAV the third human is gone (its slot is the CAV's)
    for k in 0..2 {
        close(
            r.with_cav[k],
            ta * th.powi(k as i32 + 1),
            &format!("human {} with", k + 1),
        );
    }
    assert_eq!(r.collisions_with + r.collisions_without, 0);
}

#[test]
fn a_platoon_started_near_a_standstill_keeps_its_safe_gaps() {
    // a law whose equilibrium at a crawl is closer than its safety rule
    // allows: without the starting floor every driver would brake at once
    let text = r#"
[road]
type = "straight"
[time]
dt = 0.05
duration = 20.0
[vehicles]
count = 5
[initial]
spacing = "equilibrium"
[leader]
profile = "constant"
speed = 0.01
[humans]
model = "fvdm"
tau = 0.5
params = { alpha = 1.2, beta = 0.3, v0 = 10.0, m = 0.12, bf = 2.0, bc = 6.0 }
accel_min = -6.0
safety = { decel = 6.0, leader_decel = 5.0, min_gap = 3.0 }
"#;
    let sc = Scenario::parse(text, Path::new("crawl.toml")).unwrap();
    let mut b = sc.build(1).unwrap();
    let v = 0.01_f64;
    // Eq. S1 at u = v_l = v with tau = 0.5, theta = dt
    let floor = 4.5 + 3.0 + v * (0.5 + 0.05) + v * v * (0.5_f64 / 6.0 - 0.5 / 5.0).max(0.0);
    let law = b.sim.model(1).equilibrium_headway(v, 4.5, v).unwrap();
    assert!(
        law < floor,
        "the law's own start {law} m should be below the floor {floor} m"
    );
    for i in 1..b.sim.n {
        assert!(
            b.sim.h[i] >= floor - 1e-12,
            "vehicle {i}: headway {}",
            b.sim.h[i]
        );
    }
    for _ in 0..400 {
        b.sim.step();
    }
    assert!(b.sim.collisions.is_empty());
}
