//! `cavsim sumo compare` against real SUMO on the IDM ring.

mod sumo_support;

use cavsim::scenario::Scenario;
use cavsim::sumo::compare::compare;
use sumo_support::*;

/// Tolerance of results/sumo.md: SUMO's FCD is written with 8 decimals
/// (rounding 5e-9); the runs must agree to 1e-7 m/s and 1e-7 m.
const TOL: f64 = 1e-7;

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn compat_matches_sumo_on_the_stop_and_go_ring() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    let sc = Scenario::load(&scenario("idm_ring.toml")).unwrap();
    let r = compare(&sc, None, true, &sumo, dir.path()).unwrap();
    let c = &r.comparison;
    assert_eq!(c.records, 3001, "every step from 0 to 300 s compared");
    assert_eq!(
        (c.sumo_vehicles_min, c.sumo_vehicles_max),
        (22, 22),
        "the ring is closed"
    );
    assert!(
        c.speed_rmse < TOL && c.speed_max_abs < 2.0 * TOL,
        "speed {c:?}"
    );
    assert!(
        c.position_rmse < TOL && c.position_max_abs < 2.0 * TOL,
        "position {c:?}"
    );
    // the perturbation grew into a stop-and-go wave in both
    assert!(
        c.sumo.stops > 10 && c.cavsim.stops > 10,
        "{} {}",
        c.sumo.stops,
        c.cavsim.stops
    );
    assert!(c.sumo.speed_std > 1.0);
    assert_eq!(c.sumo.stops, c.cavsim.stops);
    // comparison.json carries the fields the issue asks for
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("comparison.json")).unwrap())
            .unwrap();
    for k in [
        "speed_rmse",
        "position_rmse",
        "sumo_version",
        "cavsim",
        "sumo",
        "per_vehicle",
    ] {
        assert!(j.get(k).is_some(), "comparison.json lacks {k}");
    }
    assert_eq!(j["sumo_version"], sumo.version.as_str());
    // SUMO's positions wrap around the ring: vehicle 0 drives several laps
    let fcd = std::fs::read_to_string(dir.path().join("sumo_trajectories.csv")).unwrap();
    let xs: Vec<f64> = fcd
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(1) == Some("0"))
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    let wraps = xs.windows(2).filter(|w| w[1] < w[0] - 100.0).count();
    assert!((3..=6).contains(&wraps), "{wraps} laps");
    assert!(xs.iter().all(|&x| (0.0..230.0).contains(&x)));
    // the SUMO files are there for sumo-gui
    for f in [
        "idm_ring.sumocfg",
        "ring.net.xml",
        "ring.rou.xml",
        "ring.add.xml",
        "fcd.xml",
    ] {
        assert!(dir.path().join("sumo").join(f).is_file(), "{f}");
    }
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn compat_matches_sumo_on_the_uniform_ring() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    // from rest, no perturbation: all accelerate to the equilibrium speed
    let p = scenario_variant(dir.path(), "idm_ring.toml", |t| {
        t.replace("perturbation = { vehicle = 0, dx = 1.0 }", "")
            .replace("speed = \"equilibrium\"", "speed = 0.0")
    });
    let sc = Scenario::load(&p).unwrap();
    let r = compare(&sc, None, true, &sumo, dir.path()).unwrap();
    let c = &r.comparison;
    assert!(c.speed_rmse < TOL && c.position_rmse < TOL, "{c:?}");
    // IDM equilibrium for a 5.4545 m gap: s0 + v T = s sqrt(1 - (v/v0)^4)
    assert!(
        (c.sumo.mean_speed - 3.454).abs() < 2e-3,
        "{}",
        c.sumo.mean_speed
    );
    assert!(c.sumo.speed_std < 1e-4);
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn ballistic_difference_is_reported() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    let sc = Scenario::load(&scenario("idm_ring.toml")).unwrap();
    let r = compare(&sc, None, false, &sumo, dir.path()).unwrap();
    let c = &r.comparison;
    assert!(!c.sumo_compat);
    // a different integrator on an unstable ring: the runs part ways
    assert!(c.speed_rmse > 0.1, "{}", c.speed_rmse);
    assert!(c.speed_rmse.is_finite() && c.position_rmse.is_finite());
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn refuses_humans_sumo_does_not_have() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    let sc = Scenario::load(&scenario("sugiyama_ring.toml")).unwrap();
    let err = compare(&sc, None, true, &sumo, dir.path())
        .unwrap_err()
        .to_string();
    assert!(err.contains("FVDM") && err.contains("mirror"), "{err}");
    assert!(!dir.path().join("comparison.json").exists());
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn refuses_humans_with_a_reaction_delay() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    let p = scenario_variant(dir.path(), "idm_ring.toml", |t| {
        t.replace("model = \"idm\"", "model = \"idm\"\ntau = 0.5")
    });
    let sc = Scenario::load(&p).unwrap();
    let err = compare(&sc, None, true, &sumo, dir.path())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("humans.tau") && err.contains("mirror"),
        "{err}"
    );
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn refuses_humans_with_cavsims_safety_rule_or_noise() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    for extra in [
        "safety = { decel = 6.0 }",
        "noise = { sigma = 0.1, tau = 2.0 }",
    ] {
        let p = scenario_variant(dir.path(), "idm_ring.toml", |t| {
            t.replace("safety = \"none\"", extra)
        });
        let sc = Scenario::load(&p).unwrap();
        let err = compare(&sc, None, true, &sumo, dir.path())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("humans.safety") && err.contains("mirror"),
            "{err}"
        );
    }
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn per_vehicle_parameters_map_to_their_own_types() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    // desired time gaps drawn per vehicle (seeded): one vType each
    let p = scenario_variant(dir.path(), "idm_ring.toml", |t| {
        t.replace(
            "T = 1.0,",
            "T = { dist = \"normal\", mean = 1.0, std = 0.2, min = 0.6, max = 1.5 },",
        )
    });
    let sc = Scenario::load(&p).unwrap();
    let r = compare(&sc, None, true, &sumo, dir.path()).unwrap();
    let rou = std::fs::read_to_string(dir.path().join("sumo/ring.rou.xml")).unwrap();
    assert_eq!(rou.matches("<vType").count(), 22);
    let c = &r.comparison;
    assert!(c.speed_rmse < TOL && c.position_rmse < TOL, "{c:?}");
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn compat_matches_sumo_on_a_straight_platoon() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    let sc = Scenario::load(&straight_idm(dir.path(), "")).unwrap();
    let r = compare(&sc, None, true, &sumo, &dir.path().join("out")).unwrap();
    let c = &r.comparison;
    assert_eq!((c.vehicles, c.records), (11, 1201));
    assert_eq!(c.sumo_vehicles_min, 11);
    // the states come over TraCI in full precision here
    assert!(c.speed_rmse < 1e-9 && c.position_rmse < 1e-8, "{c:?}");
    // the braking wave reached the followers
    assert!(c.sumo.min_speed < 6.0, "{}", c.sumo.min_speed);
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn compat_matches_sumo_krauss_on_the_ring() {
    // SUMO's default model, natively in SUMO: one car pushed to 2.65 m
    // behind its leader (0.15 m past minGap), so that it brakes beyond decel
    // by SUMO's emergency rule (1.2 times the deceleration that stops it
    // behind its leader's stopping point: 4.66 m/s^2 here; with 1.0 the runs
    // differ by 1.6e-2 m/s), and the ring settles back
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    let p = scenario_variant(dir.path(), "krauss_ring.toml", |t| {
        t.replace("dx = 1.0", "dx = 2.8")
            .replace("warmup = 150.0", "warmup = 0.0")
    });
    let sc = Scenario::load(&p).unwrap();
    let r = compare(&sc, None, true, &sumo, &dir.path().join("out")).unwrap();
    let c = &r.comparison;
    assert_eq!((c.vehicles, c.records), (22, 3001));
    assert_eq!((c.sumo_vehicles_min, c.sumo_vehicles_max), (22, 22));
    assert!(
        c.speed_rmse < TOL && c.speed_max_abs < 2.0 * TOL,
        "speed {c:?}"
    );
    assert!(
        c.position_rmse < TOL && c.position_max_abs < 2.0 * TOL,
        "position {c:?}"
    );
    // the disturbance was real: someone slowed well below the flow's speed
    assert!(c.sumo.min_speed < 2.0, "{}", c.sumo.min_speed);
    assert_eq!(c.cavsim.collisions, 0);
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn compat_matches_sumo_krauss_behind_a_hard_braking_head() {
    // the head brakes at 6 m/s^2, beyond the followers' decel of 4.5: the
    // safe speed's emergency branch decides their braking
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    let p = straight_platoon(
        dir.path(),
        "krauss_platoon",
        r#"model = "krauss"
params = { accel = 2.6, decel = 4.5, tau = 1.0, minGap = 2.5, maxSpeed = 30.0 }
accel_min = -9.0"#,
        r#"profile = "brake"
speed = 14.0
decel = 6.0
start = 20.0
duration = 2.0
recovery = 1.0"#,
        "",
    );
    let sc = Scenario::load(&p).unwrap();
    let r = compare(&sc, None, true, &sumo, &dir.path().join("out")).unwrap();
    let c = &r.comparison;
    assert_eq!((c.vehicles, c.records), (11, 1201));
    assert!(c.speed_rmse < 1e-9 && c.position_rmse < 1e-8, "{c:?}");
    assert!(c.sumo.min_speed < 3.0, "{}", c.sumo.min_speed);
    // without SUMO's update the difference shows
    let b = compare(&sc, None, false, &sumo, &dir.path().join("ballistic")).unwrap();
    assert!(b.comparison.speed_rmse > 1e-4, "{:?}", b.comparison);
}

/// The largest speed difference over the run between SUMO's records and
/// cavsim's compat update *without* SUMO's lane look-ahead (leader only).
fn leader_only_gap(p: &std::path::Path, dir: &std::path::Path) -> f64 {
    let sc = Scenario::load(p).unwrap();
    let sc = cavsim::sumo::compat::apply_sumo_compat(&sc).unwrap();
    let mut b = sc.build(sc.file().seed).unwrap();
    let n = b.sim.n;
    let text = std::fs::read_to_string(dir.join("sumo_trajectories.csv")).unwrap();
    let speeds: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(3).unwrap().parse().unwrap())
        .collect();
    assert_eq!(speeds.len() % n, 0);
    let mut worst = 0.0f64;
    for rec in speeds.chunks(n) {
        for (vc, vs) in b.sim.v.iter().zip(rec) {
            worst = worst.max((vc - vs).abs());
        }
        b.sim.step();
    }
    worst
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn compat_sees_past_the_leader_as_sumo_does() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    // T and a both drawn per vehicle: from t = 267 s one driver reacts to the
    // rear-most car of the next lane rather than to its own leader
    let p = scenario_variant(dir.path(), "idm_ring.toml", |t| {
        t.replace(
            "T = 1.0,",
            "T = { dist = \"normal\", mean = 1.0, std = 0.2, min = 0.6, max = 1.5 },",
        )
        .replace(
            "a = 1.0,",
            "a = { dist = \"uniform\", low = 0.8, high = 1.5 },",
        )
    });
    let sc = Scenario::load(&p).unwrap();
    let r = compare(&sc, None, true, &sumo, dir.path()).unwrap();
    let c = &r.comparison;
    assert!(
        c.speed_rmse < TOL && c.speed_max_abs < 2.0 * TOL,
        "speed {c:?}"
    );
    assert!(c.position_rmse < TOL && c.position_max_abs < 2.0 * TOL);
    // the leader-only law is off by more than SUMO's rounding here
    let gap = leader_only_gap(&p, dir.path());
    assert!(gap > 1e-5, "leader-only differs by only {gap}");
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn compat_matches_sumo_in_a_fast_stop_and_go_ring() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    // 30 vehicles on 400 m (7 edges), weak accelerations and short time
    // gaps, 600 s: vehicles leave the jam at up to 12 m/s and see past their
    // leader, sometimes two lanes on; leaders drop out of view; stopped cars
    // start only above SUMO's 1e-5 m/s threshold
    let p = scenario_variant(dir.path(), "idm_ring.toml", |t| {
        t.replace("length = 230.0", "length = 400.0")
            .replace("count = 22", "count = 30")
            .replace("duration = 300.0", "duration = 600.0")
            .replace("dx = 1.0", "dx = 5.0")
            .replace(
                "T = 1.0,",
                "T = { dist = \"normal\", mean = 1.0, std = 0.3, min = 0.4, max = 2.0 },",
            )
            .replace(
                "a = 1.0,",
                "a = { dist = \"uniform\", low = 0.3, high = 0.8 },",
            )
    });
    let sc = Scenario::load(&p).unwrap();
    let r = compare(&sc, None, true, &sumo, dir.path()).unwrap();
    let c = &r.comparison;
    assert_eq!((c.records, c.sumo_vehicles_min), (6001, 30));
    assert!(c.sumo.stops > 100, "{}", c.sumo.stops);
    assert!(
        c.speed_rmse < TOL && c.speed_max_abs < 2.0 * TOL,
        "speed {c:?}"
    );
    assert!(c.position_rmse < TOL && c.position_max_abs < 4.0 * TOL);
    let gap = leader_only_gap(&p, dir.path());
    assert!(gap > 1e-2, "leader-only differs by only {gap}");
}
