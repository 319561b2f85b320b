//! The speed std along a straight platoon (`std_along_platoon` in
//! summary.json, README "What a run writes"): zero in uniform flow, the
//! analytic steady state behind a sinusoidal head, the stationary variance
//! of one noisy linear follower, and null on a ring.

use cavsim::scenario::Scenario;
use cavsim::sim::metrics::Summary;
use cavsim::sim::run::{run, RunSettings};
use std::path::Path;
use std::process::Command;

// FVDM driver without delay; at the head's 5 m/s its equilibrium headway is
// h* = bf + atanh(5 / v0 + tanh(m (bc - bf))) / m
const ALPHA: f64 = 1.0;
const BETA: f64 = 0.5;
const V0: f64 = 10.0;
const M: f64 = 0.12;
const BF: f64 = 15.0;
const BC: f64 = 6.0;

/// A straight platoon of `count` such drivers behind the given `[leader]`.
fn platoon(count: usize, leader: &str, extra_humans: &str, time: &str) -> String {
    format!(
        r#"name = "std_platoon"
seed = 3
[road]
type = "straight"
[time]
{time}
[vehicles]
count = {count}
length = 4.5
[initial]
spacing = "equilibrium"
[leader]
{leader}
[humans]
model = "fvdm"
tau = 0.0
params = {{ alpha = {ALPHA}, beta = {BETA}, v0 = {V0}, m = {M}, bf = {BF}, bc = {BC} }}
{extra_humans}
[output]
trajectories = false
plots = false
"#
    )
}

fn summary_of(text: &str) -> Summary {
    let sc = Scenario::parse(text, Path::new("p.toml")).unwrap();
    let mut b = sc.build(sc.file().seed).unwrap();
    let s = RunSettings {
        duration: b.duration,
        warmup: b.warmup,
        interval: b.interval,
        record: false,
        seed: b.seed,
    };
    run(&mut b.sim, &s, &mut |_| {}).0
}

/// `k1 = alpha V'(h*)` at 5 m/s (the law's only non-constant gain).
fn k1_at_5() -> f64 {
    let y = 5.0 / V0 + (M * (BC - BF)).tanh();
    ALPHA * V0 * M * (1.0 - y * y)
}

#[test]
fn uniform_flow_has_no_speed_spread() {
    let text = platoon(
        25,
        "profile = \"constant\"\nspeed = 5.0",
        "safety = { decel = 6.0 }",
        "dt = 0.1\nduration = 200.0\nwarmup = 50.0",
    );
    let s = summary_of(&text);
    let stds = s
        .std_along_platoon
        .expect("a straight road has the measure");
    assert_eq!(stds.len(), 26, "the head and 25 followers");
    for (i, sd) in stds.iter().enumerate() {
        assert!(*sd < 1e-9, "position {i}: std {sd} in uniform flow");
    }
}

#[test]
fn sinusoidal_head_gives_the_linear_steady_state() {
    // head 5 + 0.2 sin(2 pi t / 20): its std is 0.2 / sqrt(2) (sampled over
    // whole periods, plus one end sample at sin = 0); follower 1's is that
    // times |T(jw)|, T(s) = (beta s + k1) / (s^2 + (alpha + beta) s + k1)
    let (amp, period) = (0.2, 20.0);
    let text = platoon(
        1,
        &format!("profile = \"sine\"\nspeed = 5.0\namplitude = {amp}\nperiod = {period}"),
        "",
        "dt = 0.01\nduration = 600.0\nwarmup = 200.0",
    );
    let stds = summary_of(&text).std_along_platoon.unwrap();
    let samples: f64 = 801.0;
    let head = amp * ((samples - 1.0) / 2.0 / samples).sqrt();
    assert!(
        (stds[0] - head).abs() < 1e-6 * head,
        "head {} vs {head}",
        stds[0]
    );
    let w = 2.0 * std::f64::consts::PI / period;
    let k1 = k1_at_5();
    let num = (k1 * k1 + BETA * BETA * w * w).sqrt();
    let den = ((k1 - w * w).powi(2) + ((ALPHA + BETA) * w).powi(2)).sqrt();
    let follower = head * num / den;
    assert!(
        (stds[1] - follower).abs() < 0.002 * follower,
        "follower {} vs linear {follower} (|T| = {})",
        stds[1],
        num / den
    );
}

/// Stationary speed variance of a linear follower behind a constant head,
/// driven by OU acceleration noise: `u = s / (s^2 + K s + k1) xi`, with
/// `S_xi(w) = 2 sigma^2 tau / (1 + w^2 tau^2)`, so
/// `var u = (1 / pi) int_0^inf |H(jw)|^2 S_xi(w) dw` (Simpson, `w = tan(th)`).
fn linear_follower_variance(k1: f64, kk: f64, sigma: f64, tau: f64) -> f64 {
    let f = |th: f64| {
        let w = th.tan();
        let jac = 1.0 + w * w;
        let h2 = w * w / ((k1 - w * w).powi(2) + (kk * w).powi(2));
        h2 * 2.0 * sigma * sigma * tau / (1.0 + w * w * tau * tau) * jac
    };
    let n = 200_000;
    let (a, b) = (0.0, std::f64::consts::FRAC_PI_2 - 1e-9);
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        s += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0 / std::f64::consts::PI
}

#[test]
fn one_noisy_follower_has_the_stationary_linear_variance() {
    let (sigma, tau) = (0.05, 2.0);
    let text = platoon(
        1,
        "profile = \"constant\"\nspeed = 5.0",
        &format!("noise = {{ sigma = {sigma}, tau = {tau} }}"),
        "dt = 0.02\nduration = 40100.0\nwarmup = 100.0",
    );
    let stds = summary_of(&text).std_along_platoon.unwrap();
    assert_eq!(stds[0], 0.0, "the head follows its profile exactly");
    let truth = linear_follower_variance(k1_at_5(), ALPHA + BETA, sigma, tau).sqrt();
    // the estimate's own error over 40,000 s is below 1 % (a correlation
    // time of a few seconds); 3 % leaves room for dt = 0.02 s
    assert!(
        (stds[1] - truth).abs() < 0.03 * truth,
        "simulated {} vs linear theory {truth}",
        stds[1]
    );
}

fn cavsim_run(scenario: &Path, out: &Path, seed: &str) {
    let o = Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(["--seed", seed])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn run_writes_the_measure_and_its_plot_on_a_straight_road_only() {
    let tmp = tempfile::tempdir().unwrap();
    let text = platoon(
        4,
        "profile = \"constant\"\nspeed = 5.0",
        "noise = { sigma = 0.2, tau = 2.0 }",
        "dt = 0.1\nduration = 300.0\nwarmup = 100.0",
    )
    .replace("plots = false", "plots = true");
    let sc = tmp.path().join("straight.toml");
    std::fs::write(&sc, text).unwrap();
    let out = tmp.path().join("straight");
    cavsim_run(&sc, &out, "5");
    let j = read_json(&out.join("summary.json"));
    let stds = j["std_along_platoon"].as_array().expect("an array");
    assert_eq!(stds.len(), 5, "count + 1 entries: {j}");
    assert_eq!(stds[0].as_f64(), Some(0.0));
    assert!(stds[1..].iter().all(|s| s.as_f64().unwrap() > 0.0), "{j}");
    assert!(out.join("std_along_platoon.svg").exists());
    // a ring (the embedded default) has no platoon order
    let ring = tmp.path().join("ring");
    let o = Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(["run", "--out"])
        .arg(&ring)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = read_json(&ring.join("summary.json"));
    assert!(j["std_along_platoon"].is_null(), "{j}");
    assert!(!ring.join("std_along_platoon.svg").exists());
}

#[test]
fn variance_propagation_matches_a_noisy_delayed_platoon() {
    use cavsim::model::{Fvdm, Gains, Model};
    use cavsim::stability::variance::{VarianceSettings, VarianceTable};
    use cavsim::stability::Human;
    // four delayed noisy followers behind a constant head: the theory's
    // S_n = |T_n|^2 S_(n-1) + |G_n|^2 S_xi with S_0 = 0 (docs/stability.md)
    let (sigma, tau_n, tau) = (0.05, 2.0, 0.3);
    let text = platoon(
        4,
        "profile = \"constant\"\nspeed = 5.0",
        &format!("noise = {{ sigma = {sigma}, tau = {tau_n} }}"),
        "dt = 0.02\nduration = 40100.0\nwarmup = 100.0",
    )
    .replace("tau = 0.0", &format!("tau = {tau}"));
    let stds = summary_of(&text).std_along_platoon.unwrap();
    let law = Fvdm {
        alpha: ALPHA,
        beta: BETA,
        v0: V0,
        m: M,
        bf: BF,
        bc: BC,
    };
    let h = Human {
        entry: 0,
        pair_id: "linear".into(),
        gains: Gains {
            k1: k1_at_5(),
            k2: ALPHA,
            k3: BETA,
        },
        tau,
        headway: 0.0,
        model: Model::Fvdm(law),
    };
    let humans = vec![&h; 4];
    let s = VarianceSettings {
        band: [1e-4, 40.0],
        head_std: 0.0,
        sigma,
        tau_n,
        ratio: 1.0,
        points: 200_000,
    };
    let var = VarianceTable::new(&humans, &s).variances(&vec![0.0; 200_000]);
    for n in 1..=4 {
        let truth = var[n].sqrt();
        eprintln!(
            "follower {n}: simulated std {:.5}, propagated {truth:.5}",
            stds[n]
        );
        // the estimate's own error over 40,000 s is about 1 %; 3 % leaves
        // room for dt = 0.02 s
        assert!(
            (stds[n] - truth).abs() < 0.03 * truth,
            "follower {n}: {} vs {truth}",
            stds[n]
        );
    }
    // and the spread grows along the platoon: each follower adds its own
    assert!(var[4] > var[1]);
}
