//! The safety rule (docs/safety.md): a platoon braking to a stop behind a
//! head at its maximum deceleration, uniform flow and small perturbations,
//! and the schema default.

use cavsim::scenario::Scenario;
use cavsim::sim::Sim;
use std::path::Path;

/// Ten delayed FVDM followers (tau = 1 s) behind a head that brakes at
/// 6 m/s^2 from 15 m/s to a stop at t = 10 s and stays stopped.
fn braking_platoon(safety: &str) -> String {
    format!(
        r#"
[road]
type = "straight"
[time]
dt = 0.05
duration = 60.0
[vehicles]
count = 10
length = 4.5
[initial]
spacing = "equilibrium"
[leader]
profile = "brake"
speed = 15.0
decel = 6.0
start = 10.0
duration = 1000.0
[humans]
model = "fvdm"
tau = 1.0
params = {{ alpha = 1.2, beta = 0.4, v0 = 12.0, m = 0.1, bf = 18.0, bc = 6.0 }}
accel_min = -9.0
safety = {safety}
"#
    )
}

fn run_to_end(text: &str) -> Sim {
    run_for(text, f64::INFINITY)
}

/// Run for `seconds` or the scenario's duration, whichever is shorter.
fn run_for(text: &str, seconds: f64) -> Sim {
    let sc = Scenario::parse(text, Path::new("inline.toml")).unwrap();
    let mut b = sc.build(sc.file().seed).unwrap();
    let steps = (b.duration.min(seconds) / b.sim.dt).round() as usize;
    for _ in 0..steps {
        b.sim.step();
    }
    b.sim
}

#[test]
fn braking_platoon_stops_behind_its_leaders_only_with_the_rule() {
    let raw = run_to_end(&braking_platoon("\"none\""));
    assert!(
        raw.collisions.len() >= 5,
        "the raw delayed law should drive into its leaders: {:?}",
        raw.collisions
    );
    let safe = run_to_end(&braking_platoon(
        "{ decel = 6.0, leader_decel = 6.0, min_gap = 1.0 }",
    ));
    assert!(safe.collisions.is_empty(), "{:?}", safe.collisions);
    for i in 1..safe.n {
        // stopped, and behind its (stopped) leader with room to spare
        assert!(safe.v[i] < 1e-9, "vehicle {i} still moves at {}", safe.v[i]);
        let gap = safe.h[i] - safe.leader_len(i);
        assert!(gap > 0.0, "vehicle {i}: gap {gap}");
        assert!(safe.x[i] < safe.x[i - 1]);
    }
}

/// A ring of 22 FVDM drivers on 230 m, `m = 0.15`, `bf = 10`, with
/// `(alpha, beta, v0, bc)`, the delay and the displacement of vehicle 0.
fn ring(law: (f64, f64, f64, f64), tau: f64, dx: f64, safety: &str) -> String {
    let (alpha, beta, v0, bc) = law;
    format!(
        r#"
[road]
type = "ring"
length = 230.0
[time]
dt = 0.1
duration = 200.0
[vehicles]
count = 22
length = 4.5
[initial]
spacing = "uniform"
perturbation = {{ vehicle = 0, dx = {dx} }}
[humans]
model = "fvdm"
tau = {tau}
params = {{ alpha = {alpha}, beta = {beta}, v0 = {v0}, m = 0.15, bf = 10.0, bc = {bc} }}
safety = {safety}
"#
    )
}

#[test]
fn uniform_flow_and_small_perturbations_are_untouched() {
    let rule = "{ decel = 6.0, min_gap = 1.0 }";
    // uniform flow and a perturbed ring, linearly stable with a delay
    // (V'(h*) = 1.19 < alpha/2 + beta = 1.5, src/sim/tests.rs) and without
    // (Sugiyama's, alpha = 3), and the unstable Sugiyama ring while its
    // small perturbation still grows linearly: bit for bit the
    // raw law
    let (stable, sugiyama) = ((2.0, 0.5, 8.0, 5.0), (1.5, 0.2, 10.0, 7.0));
    for (law, tau, dx, t) in [
        (stable, 0.25, 0.0, 200.0),
        (stable, 0.25, 0.5, 200.0),
        ((3.0, 0.2, 10.0, 7.0), 0.0, 0.5, 200.0),
        (sugiyama, 0.0, 1e-3, 60.0),
        (sugiyama, 0.3, 1e-6, 20.0),
    ] {
        let raw = run_for(&ring(law, tau, dx, "\"none\""), t);
        let mean = raw.h.iter().sum::<f64>() / raw.n as f64;
        let dev = raw.h.iter().map(|h| (h - mean).abs()).fold(0.0, f64::max);
        assert!(dev < 0.1, "{law:?} tau {tau}: no longer small ({dev} m)");
        let safe = run_for(&ring(law, tau, dx, rule), t);
        assert!(!safe.safety_of(3).is_none());
        assert_eq!(raw.x, safe.x, "{law:?} tau {tau} dx {dx}");
        assert_eq!(raw.v, safe.v);
    }
}

#[test]
fn the_rule_binds_in_a_jam_and_keeps_it_collision_free() {
    // the unstable ring with a visible disturbance and a delay: its raw
    // law collides in the jam; with the rule the jam forms without a crash
    let raw = run_to_end(&ring((1.0, 0.2, 10.0, 7.0), 0.4, 2.0, "\"none\""));
    assert!(!raw.collisions.is_empty());
    let safe = run_to_end(&ring(
        (1.0, 0.2, 10.0, 7.0),
        0.4,
        2.0,
        "{ decel = 6.0, min_gap = 1.0 }",
    ));
    assert!(safe.collisions.is_empty(), "{:?}", safe.collisions);
    assert_ne!(raw.x, safe.x);
}

#[test]
fn safety_defaults_to_none_and_every_shipped_scenario_chooses() {
    // the decision (scenario/realism.rs): no key, raw laws
    let sc = Scenario::parse(
        &ring((1.5, 0.2, 10.0, 7.0), 0.0, 0.5, "\"none\""),
        Path::new("a.toml"),
    )
    .unwrap();
    let text = ring((1.5, 0.2, 10.0, 7.0), 0.0, 0.5, "\"none\"").replace("safety = \"none\"", "");
    let implicit = Scenario::parse(&text, Path::new("b.toml")).unwrap();
    assert_eq!(sc.file().humans.safety, implicit.file().humans.safety);
    let sim = implicit.build(1).unwrap().sim;
    assert!((0..sim.n).all(|i| sim.safety_of(i).is_none()));
    // shipped scenarios set it explicitly: off only where SUMO's humans
    // are compared, on everywhere else
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let sumo = [
        "idm_ring.toml",
        "idm_ring_one_cav.toml",
        "krauss_ring.toml",
        "ring_i80_idm.toml",
    ];
    let mut seen = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(
            text.contains("\nsafety = "),
            "{name} does not set humans.safety"
        );
        let built = Scenario::load(&p).unwrap().build(1).unwrap().sim;
        let human = (0..built.n).find(|&i| !built.model(i).is_cav()).unwrap();
        let off = built.safety_of(human).is_none();
        assert_eq!(off, sumo.contains(&name.as_str()), "{name}");
        seen += 1;
    }
    assert!(seen >= 8);
}

/// The braking platoon with vehicle 3 a gap-free CAV (k1 = 0) that brakes
/// at most 6 m/s^2, with or without its safety layer.
fn braking_platoon_with_cav(cav_safety: &str) -> String {
    braking_platoon("{ decel = 6.0, leader_decel = 6.0, min_gap = 1.0 }")
        .replace("tau = 1.0", "tau = 0.3")
        + &format!(
            r#"
[cav]
count = 1
placement = "uniform"
gains = {{ k1 = 0.0, k2 = 0.3, k3 = 0.2 }}
v_star = {{ source = "fixed", value = 15.0 }}
accel_min = -6.0
safety = {cav_safety}
"#
        )
}

#[test]
fn a_cav_with_the_rule_stops_behind_its_leader_and_without_it_collides() {
    let raw = run_to_end(&braking_platoon_with_cav("\"none\""));
    let cav = (0..raw.n).find(|&i| raw.model(i).is_cav()).unwrap();
    assert!(
        raw.collisions.iter().any(|c| c.follower == cav),
        "a v*-tracking CAV should not stop for its leader: {:?}",
        raw.collisions
    );
    let safe = run_to_end(&braking_platoon_with_cav(
        "{ decel = 6.0, leader_decel = 6.0, min_gap = 1.0 }",
    ));
    assert!(safe.collisions.is_empty(), "{:?}", safe.collisions);
    assert!(safe.v[cav] < 1e-6 && safe.h[cav] > safe.leader_len(cav));
}

/// The braking platoon with drivers of a long delay (2 s, as some I-80
/// fits have): 2 s after the head has stopped they still perceive it
/// moving. A rule that judged by those stale perceptions let such drivers
/// accelerate into stopped leaders (docs/safety.md, "What the rule sees").
#[test]
fn drivers_with_a_long_delay_stop_behind_their_leaders_with_the_rule() {
    let text = braking_platoon("{ decel = 6.0, leader_decel = 6.0, min_gap = 1.0 }")
        .replace("tau = 1.0", "tau = 2.0");
    let raw = run_to_end(&text.replace(
        "safety = { decel = 6.0, leader_decel = 6.0, min_gap = 1.0 }",
        "safety = \"none\"",
    ));
    assert!(raw.collisions.len() >= 5, "{:?}", raw.collisions);
    let safe = run_to_end(&text);
    assert!(safe.collisions.is_empty(), "{:?}", safe.collisions);
}
