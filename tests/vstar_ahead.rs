//! `v* = ahead` (docs/vstar.md) in the engine: the two limits the issue
//! names, the ring-wide mean and the leader's speed, and a local `v*` that
//! changes the run.

use cavsim::scenario::{Instance, Scenario};
use std::path::Path;

/// An unstable heterogeneous ring of 22 (a jam forms) with three CAVs.
fn ring(v_star: &str) -> String {
    format!(
        r#"
seed = 3
[road]
type = "ring"
length = 230.0
[time]
dt = 0.1
duration = 200.0
[vehicles]
count = 22
[initial]
perturbation = {{ vehicle = 4, dx = 1.0 }}
[humans]
model = "fvdm"
tau = {{ dist = "uniform", low = 0.0, high = 0.3 }}
params = {{ alpha = 1.2, beta = 0.2, v0 = 10.0, m = 0.15, bf = 10.0, bc = 7.0 }}
[cav]
count = 3
gains = {{ k1 = 0.0, k2 = 0.5, k3 = 0.1 }}
v_star = {v_star}
"#
    )
}

fn build(text: &str) -> Instance {
    let sc = Scenario::parse(text, Path::new("inline.toml")).unwrap();
    sc.build(sc.file().seed).unwrap()
}

#[test]
fn the_whole_ring_in_range_is_the_ring_wide_mean() {
    let mut mean = build(&ring(r#"{ source = "mean_speed" }"#));
    let mut ahead = build(&ring(r#"{ source = "ahead", count = 22, range = 1000.0 }"#));
    for _ in 0..2000 {
        mean.sim.step();
        ahead.sim.step();
        for &c in &mean.cav_indices {
            // the same sum in another order
            let (a, b) = (mean.sim.v_star_of(c), ahead.sim.v_star_of(c));
            assert!((a - b).abs() < 1e-9, "t = {}: {a} vs {b}", mean.sim.t);
        }
    }
    let spread = |b: &Instance| {
        let m = b.sim.v.iter().sum::<f64>() / 22.0;
        b.sim.v.iter().map(|v| (v - m).abs()).fold(0.0, f64::max)
    };
    assert!((spread(&mean) - spread(&ahead)).abs() < 1e-6);
}

#[test]
fn one_vehicle_ahead_without_delay_or_filter_is_the_leader() {
    let mut b = build(&ring(r#"{ source = "ahead", count = 1, range = 500.0 }"#));
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for _ in 0..2000 {
        let before = b.sim.v.clone();
        b.sim.step();
        for &c in &b.cav_indices {
            let leader = b.sim.leader_of(c).unwrap();
            assert_eq!(b.sim.v_star_of(c), before[leader]);
            lo = lo.min(b.sim.v_star_of(c));
            hi = hi.max(b.sim.v_star_of(c));
        }
    }
    // the v* varied: the CAVs heard the perturbation travel
    assert!(hi - lo > 0.1, "v* stayed in [{lo}, {hi}]");
}

#[test]
fn a_local_v_star_is_not_the_ring_mean() {
    let mut mean = build(&ring(r#"{ source = "mean_speed" }"#));
    let mut local = build(&ring(
        r#"{ source = "ahead", count = 3, range = 100.0, delay = 0.5, filter = 2.0 }"#,
    ));
    let mut diff = 0.0f64;
    for _ in 0..2000 {
        mean.sim.step();
        local.sim.step();
        let c = local.cav_indices[0];
        diff = diff.max((mean.sim.v_star_of(c) - local.sim.v_star_of(c)).abs());
    }
    assert!(
        diff > 0.05,
        "the local v* never departed from the mean: {diff}"
    );
}
