//! The engine against independent truth: the linear stability threshold of
//! the FVDM on a ring, equilibria, and the scenario front end.
mod common;

use cavsim::model::{Fvdm, Model, SafeSpeed, VStarSource};
use cavsim::sim::{Kind, Sim, Topology, UpdateRule, VehicleSpec};
use num_complex::Complex64;
use std::path::Path;
use std::process::Command;

fn ring(n: usize, h: f64, law: Fvdm, tau: f64, eps: f64, dt: f64) -> Sim {
    let v = law.ov(h);
    let specs = (0..n)
        .map(|i| VehicleSpec {
            kind: Kind::Hdv,
            model: Model::Fvdm(law),
            tau,
            length: 4.5,
            accel_min: f64::NEG_INFINITY,
            accel_max: f64::INFINITY,
            x0: -(i as f64) * h + if i == 0 { eps } else { 0.0 },
            v0: v,
        })
        .collect();
    Sim::new(
        Topology::Ring {
            length: h * n as f64,
        },
        specs,
        dt,
        UpdateRule::Ballistic,
        VStarSource::MeanSpeed,
    )
}

/// Amplitude of the headway pattern's longest-wave mode (one wave around
/// the ring), the last one to lose stability.
fn mode1(sim: &Sim) -> f64 {
    let n = sim.n as f64;
    let (mut re, mut im) = (0.0, 0.0);
    for (i, h) in sim.h.iter().enumerate() {
        let th = 2.0 * std::f64::consts::PI * i as f64 / n;
        re += h * th.cos();
        im += h * th.sin();
    }
    re.hypot(im)
}

fn headway_std(sim: &Sim) -> f64 {
    let m = sim.h.iter().sum::<f64>() / sim.n as f64;
    (sim.h.iter().map(|h| (h - m) * (h - m)).sum::<f64>() / sim.n as f64).sqrt()
}

/// Growth factor of the longest-wave mode of a 1 mm perturbation between
/// 200 s and 1200 s.
fn growth(n: usize, h: f64, law: Fvdm) -> f64 {
    let mut sim = ring(n, h, law, 0.0, 1e-3, 0.1);
    for _ in 0..2000 {
        sim.step();
    }
    let a = mode1(&sim);
    for _ in 0..10_000 {
        sim.step();
    }
    mode1(&sim) / a
}

/// Largest real part over the ring's modes `theta = 2 pi j / n` of the
/// linearised FVDM, `lambda^2 + lambda (alpha + beta (1 - z)) + alpha V' (1 - z) = 0`
/// with `z = exp(-i theta)`: an independent (continuous-time) statement of
/// the finite ring's stability.
fn max_growth_rate(n: usize, alpha: f64, beta: f64, vp: f64) -> f64 {
    (1..n)
        .map(|j| {
            let th = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
            let one_z = Complex64::new(1.0, 0.0) - Complex64::from_polar(1.0, -th);
            let b = alpha + beta * one_z;
            let c = alpha * vp * one_z;
            let d = (b * b - 4.0 * c).sqrt();
            ((-b + d) / 2.0).re.max(((-b - d) / 2.0).re)
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn ring_stability_threshold_matches_linear_theory() {
    // (law without alpha, equilibrium headway); alpha is searched
    let cases = [
        (
            Fvdm {
                alpha: 0.0,
                beta: 0.2,
                v0: 10.0,
                m: 0.15,
                bf: 10.0,
                bc: 7.0,
            },
            230.0 / 22.0,
        ),
        (
            Fvdm {
                alpha: 0.0,
                beta: 0.0,
                v0: 8.0,
                m: 0.3,
                bf: 12.0,
                bc: 5.0,
            },
            12.5,
        ),
        (
            Fvdm {
                alpha: 0.0,
                beta: 0.5,
                v0: 15.0,
                m: 0.1,
                bf: 20.0,
                bc: 6.0,
            },
            18.0,
        ),
    ];
    let n = 60;
    for (law, h) in cases {
        let vp = law.ov_deriv(h);
        // V'(h*) = alpha/2 + beta  <=>  alpha_c = 2 (V' - beta)
        let alpha_c = 2.0 * (vp - law.beta);
        assert!(alpha_c > 0.0);
        let with = |alpha: f64| Fvdm { alpha, ..law };
        // on either side of the threshold: decays above alpha_c, grows below
        assert!(
            growth(n, h, with(1.1 * alpha_c)) < 1.0,
            "{law:?} should be stable"
        );
        assert!(
            growth(n, h, with(0.9 * alpha_c)) > 1.0,
            "{law:?} should be unstable"
        );
        // the boundary by bisection on alpha
        let (mut lo, mut hi) = (0.9 * alpha_c, 1.1 * alpha_c);
        for _ in 0..10 {
            let mid = 0.5 * (lo + hi);
            if growth(n, h, with(mid)) > 1.0 {
                lo = mid
            } else {
                hi = mid
            }
        }
        let alpha_sim = 0.5 * (lo + hi);
        let rel = (alpha_sim - alpha_c).abs() / alpha_c;
        assert!(
            rel < 0.03,
            "{law:?}: simulated threshold {alpha_sim} vs theory {alpha_c} ({rel})"
        );
        // and the finite ring's exact modes agree with the simulation's side
        assert!(max_growth_rate(n, 1.02 * alpha_sim, law.beta, vp) < 0.0);
        assert!(max_growth_rate(n, 0.98 * alpha_sim, law.beta, vp) > 0.0);
    }
}

#[test]
fn reaction_delay_destabilises() {
    // stable without delay (V' = 1.49 < alpha/2 + beta = 1.7), unstable with 0.6 s
    let law = Fvdm {
        alpha: 3.0,
        beta: 0.2,
        v0: 10.0,
        m: 0.15,
        bf: 10.0,
        bc: 7.0,
    };
    let h = 230.0 / 22.0;
    let run = |tau: f64| {
        let mut sim = ring(22, h, law, tau, 1e-3, 0.1);
        for _ in 0..1000 {
            sim.step();
        }
        let a = headway_std(&sim);
        for _ in 0..2000 {
            sim.step();
        }
        headway_std(&sim) / a
    };
    assert!(run(0.0) < 1.0);
    assert!(run(0.6) > 1.0);
}

fn cavsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cavsim"))
}

#[test]
fn every_bad_scenario_fails_with_its_message() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 15);
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let expect = text
            .lines()
            .next()
            .unwrap()
            .strip_prefix("# expect: ")
            .expect("first line: # expect: ...");
        let out = cavsim().arg("check").arg(&f).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{}: {err}", f.display());
        assert!(
            err.contains(expect.trim()),
            "{}: expected `{expect}` in `{err}`",
            f.display()
        );
        assert!(
            err.contains(&*f.file_name().unwrap().to_string_lossy()),
            "error names the file: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn shipped_scenarios_are_valid() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let out = cavsim().arg("check").arg(&p).output().unwrap();
            assert!(
                out.status.success(),
                "{}: {}",
                p.display(),
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
}

#[test]
fn sugiyama_jams_and_one_cav_prevents_it() {
    let tmp = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let run = |name: &str| -> serde_json::Value {
        let out_dir = tmp.path().join(name);
        let out = cavsim()
            .args(["run"])
            .arg(root.join(format!("scenarios/{name}.toml")))
            .arg("--out")
            .arg(&out_dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        for f in [
            "trajectories.csv",
            "summary.json",
            "time_space.svg",
            "speeds.svg",
        ] {
            assert!(out_dir.join(f).exists(), "{f} missing");
        }
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap()
    };
    let jam = run("sugiyama_ring");
    assert!(jam["stops"].as_u64().unwrap() > 0, "{jam}");
    assert!(jam["speed_std"].as_f64().unwrap() > 1.0);
    assert_eq!(jam["collisions"].as_u64(), Some(0));
    // the jam travels upstream
    assert!(jam["wave_speed_kmh"].as_f64().unwrap() < 0.0);
    let cav = run("ring_one_cav");
    assert_eq!(cav["stops"].as_u64(), Some(0), "{cav}");
    assert!(cav["speed_std"].as_f64().unwrap() < 0.1);
    assert!(cav["wave_speed_kmh"].is_null());
}

#[test]
fn trajectories_csv_is_consistent_with_the_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = cavsim()
        .arg("run")
        .arg(root.join("scenarios/platoon_brake.toml"))
        .arg("--out")
        .arg(tmp.path())
        .arg("--seed")
        .arg("11")
        .output()
        .unwrap();
    assert!(out.status.success());
    let mut rdr = csv::Reader::from_path(tmp.path().join("trajectories.csv")).unwrap();
    assert_eq!(
        rdr.headers().unwrap(),
        vec!["t", "id", "kind", "x", "v", "a", "headway"]
    );
    let mut min_h = f64::INFINITY;
    let mut kinds = std::collections::BTreeSet::new();
    for r in rdr.records() {
        let r = r.unwrap();
        kinds.insert(r[2].to_string());
        if !r[6].is_empty() {
            min_h = min_h.min(r[6].parse::<f64>().unwrap());
        }
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["seed"].as_u64(), Some(11));
    // every-step minimum is at most the sampled one
    assert!(s["min_headway"].as_f64().unwrap() <= min_h + 1e-9);
    assert_eq!(kinds.into_iter().collect::<Vec<_>>(), vec!["cav", "hdv"]);
}

const BASE: &str = r#"
seed = 5
[road]
type = "ring"
length = 230.0
[time]
dt = 0.1
duration = 20.0
[vehicles]
count = 22
[humans]
model = "fvdm"
params = { alpha = 1.5, beta = 0.2, v0 = { dist = "normal", mean = 10.0, std = 0.5, min = 5.0 }, m = 0.15, bf = 10.0, bc = 7.0 }
[humans.behind_cav]
count = 2
params = { bc = 9.0 }
tau = 0.8
[cav]
count = 3
placement = "random"
gains = { k1 = 0.0, k2 = 0.5, k3 = 0.1 }
"#;

#[test]
fn humans_behind_a_cav_get_their_own_parameters() {
    use cavsim::scenario::Scenario;
    let sc = Scenario::parse(BASE, Path::new("inline.toml")).unwrap();
    for seed in 0..10 {
        let b = sc.build(seed).unwrap();
        let n = b.sim.n;
        let cav = |i: usize| b.sim.kind[i] == Kind::Cav;
        for i in 0..n {
            if cav(i) {
                continue;
            }
            // distance (in vehicles) to the nearest CAV ahead
            let ahead = (1..=n).find(|d| cav((i + n - d) % n)).unwrap();
            let Model::Fvdm(p) = b.sim.model(i) else {
                panic!()
            };
            if ahead <= 2 {
                assert_eq!(p.bc, 9.0, "seed {seed} vehicle {i}");
            } else {
                assert_eq!(p.bc, 7.0, "seed {seed} vehicle {i}");
            }
        }
        // the same seed draws the same road
        let again = sc.build(seed).unwrap();
        assert_eq!(again.cav_indices, b.cav_indices);
        assert_eq!(again.sim.x, b.sim.x);
    }
}

#[test]
fn humans_drawn_from_an_inventory() {
    use crate::common::fvdm_entry;
    use cavsim::inventory::{Inventory, INVENTORY_FORMAT};
    use cavsim::scenario::Scenario;
    let tmp = tempfile::tempdir().unwrap();
    let laws: Vec<(Fvdm, f64)> = (0..4)
        .map(|k| {
            (
                Fvdm {
                    alpha: 1.0 + 0.5 * k as f64,
                    beta: 0.2,
                    v0: 10.0,
                    m: 0.15,
                    bf: 10.0,
                    bc: 7.0,
                },
                0.1 * k as f64,
            )
        })
        .collect();
    let inv = Inventory {
        format: INVENTORY_FORMAT.into(),
        seed: 0,
        settings: serde_json::Value::Null,
        entries: laws
            .iter()
            .enumerate()
            .map(|(k, (l, tau))| fvdm_entry(&format!("p{k}"), *l, *tau, 12.0))
            .collect(),
    };
    std::fs::write(
        tmp.path().join("inv.json"),
        serde_json::to_string(&inv).unwrap(),
    )
    .unwrap();
    let text = BASE
        .replace(
            "model = \"fvdm\"\nparams = { alpha = 1.5, beta = 0.2, v0 = { dist = \"normal\", mean = 10.0, std = 0.5, min = 5.0 }, m = 0.15, bf = 10.0, bc = 7.0 }",
            "inventory = \"inv.json\"",
        )
        .replace("[humans.behind_cav]\ncount = 2\nparams = { bc = 9.0 }\ntau = 0.8\n", "");
    let path = tmp.path().join("s.toml");
    std::fs::write(&path, &text).unwrap();
    let sc = Scenario::load(&path).unwrap();
    let b = sc.build(1).unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for i in 0..b.sim.n {
        if let Model::Fvdm(p) = b.sim.model(i) {
            let k = laws
                .iter()
                .position(|(l, _)| l == p)
                .expect("every human is an inventory entry");
            assert!((b.sim.delay_of(i) - laws[k].1).abs() < 1e-12, "{i}");
            seen.insert(k);
        }
    }
    assert!(seen.len() >= 3, "19 draws from 4 entries: {seen:?}");
    // with overrides behind the CAVs: those humans their entry's law but
    // bc = 9 and a delay of 0.8 s, the others their entry's law and delay
    let behind = text.replace(
        "[cav]",
        "[humans.behind_cav]\ncount = 2\nparams = { bc = 9.0 }\ntau = 0.8\n[cav]",
    );
    std::fs::write(&path, &behind).unwrap();
    let b = Scenario::load(&path).unwrap().build(1).unwrap();
    let (n, cav) = (b.sim.n, |i: usize| b.sim.kind[i] == Kind::Cav);
    for i in (0..n).filter(|&i| !cav(i)) {
        let Model::Fvdm(p) = *b.sim.model(i) else {
            panic!("vehicle {i}")
        };
        let near = (1..=2).any(|d| cav((i + n - d) % n));
        let entry = |p: &Fvdm| laws.iter().position(|(l, _)| l == p);
        let (k, tau) = if near {
            (entry(&Fvdm { bc: 7.0, ..p }), 0.8)
        } else {
            let k = entry(&p);
            (k, laws[k.expect("an entry")].1)
        };
        assert!(k.is_some() && p.bc == if near { 9.0 } else { 7.0 }, "{i}");
        assert!((b.sim.delay_of(i) - tau).abs() < 1e-12, "vehicle {i}");
    }
    // a fixed safety table: each human the rule of its own delay; a drawn
    // one: a rule of its own, whoever its driver
    let rules = |table: &str| {
        let with = text.replace("[cav]", &format!("safety = {table}\n[cav]"));
        std::fs::write(&path, &with).unwrap();
        let b = Scenario::load(&path).unwrap().build(1).unwrap();
        let humans = (0..b.sim.n).filter(|&i| b.sim.kind[i] == Kind::Hdv);
        let r: Vec<_> = humans
            .map(|i| (b.sim.delay_of(i), b.sim.safety_of(i).bits()))
            .collect();
        r
    };
    for (delay, rule) in rules("{ decel = 6.0, leader_decel = 7.0, min_gap = 1.5 }") {
        assert_eq!(rule, SafeSpeed::new(6.0, 7.0, 1.5, delay, 0.1).bits());
    }
    let drawn = rules("{ decel = { dist = \"uniform\", low = 5.0, high = 7.0 } }");
    let distinct: std::collections::BTreeSet<_> = drawn.iter().map(|r| r.1).collect();
    assert_eq!(distinct.len(), drawn.len());
}

#[test]
fn leader_trace_from_csv_drives_the_head() {
    use cavsim::scenario::Scenario;
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(
        tmp.path().join("lead.csv"),
        "t,v\n0,10\n10,10\n15,5\n40,5\n",
    )
    .unwrap();
    let text = r#"
[road]
type = "straight"
[time]
dt = 0.1
duration = 40.0
[vehicles]
count = 3
[leader]
profile = "trace"
file = "lead.csv"
[humans]
model = "idm"
params = { v0 = 15.0, T = 1.2, a = 1.0, b = 1.5, s0 = 2.0 }
"#;
    let path = tmp.path().join("s.toml");
    std::fs::write(&path, text).unwrap();
    let sc = Scenario::load(&path).unwrap();
    let mut b = sc.build(0).unwrap();
    let mut dist = 0.0;
    for _ in 0..400 {
        let x0 = b.sim.x[0];
        b.sim.step();
        dist += b.sim.x[0] - x0;
    }
    // exact integral of the trace: 10*10 + (10+5)/2*5 + 5*25
    assert!((dist - 262.5).abs() < 1e-9, "{dist}");
    assert!((b.sim.v[0] - 5.0).abs() < 1e-12);
    // a broken trace is a clear error with file and line
    std::fs::write(tmp.path().join("lead.csv"), "t,v\n0,10\n1,x\n").unwrap();
    let e = Scenario::load(&path).unwrap_err().to_string();
    assert!(e.contains("lead.csv:3: column `v` is not a number"), "{e}");
}

#[test]
fn stable_only_skips_drivers_beyond_their_delay_margin() {
    use crate::common::fvdm_entry;
    use cavsim::inventory::{Inventory, INVENTORY_FORMAT};
    use cavsim::scenario::Scenario;
    let tmp = tempfile::tempdir().unwrap();
    let law = Fvdm {
        alpha: 2.0,
        beta: 0.5,
        v0: 10.0,
        m: 0.15,
        bf: 10.0,
        bc: 7.0,
    };
    // the same law without delay and with 3 s, far beyond its margin
    // (atan2(K w_c, k1) / w_c < 1 s for these gains)
    let entries = vec![
        fvdm_entry("ok", law, 0.0, 12.0),
        fvdm_entry("late", law, 3.0, 12.0),
    ];
    let inv = Inventory {
        format: INVENTORY_FORMAT.into(),
        seed: 0,
        settings: serde_json::Value::Null,
        entries,
    };
    std::fs::write(
        tmp.path().join("inv.json"),
        serde_json::to_string(&inv).unwrap(),
    )
    .unwrap();
    let text = "[road]\ntype = \"ring\"\nlength = 230.0\n[time]\ndt = 0.1\nduration = 10.0\n[vehicles]\ncount = 22\n[humans]\ninventory = \"inv.json\"\nSTABLE\n";
    let build = |stable: bool| {
        let p = tmp.path().join("s.toml");
        std::fs::write(
            &p,
            text.replace("STABLE", if stable { "stable_only = true" } else { "" }),
        )
        .unwrap();
        Scenario::load(&p).unwrap().build(3).unwrap()
    };
    let all = build(false);
    let stable = build(true);
    let delayed =
        |b: &cavsim::scenario::Instance| (0..b.sim.n).filter(|&i| b.sim.delay_of(i) > 0.0).count();
    assert!(
        delayed(&all) > 0,
        "22 draws of two entries include the late one"
    );
    assert_eq!(delayed(&stable), 0);
}

#[test]
fn run_without_a_file_uses_the_embedded_sugiyama_ring() {
    let tmp = tempfile::tempdir().unwrap();
    let out = cavsim()
        .arg("run")
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let dir = tmp.path().join("out/sugiyama_ring");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    // the same run as the shipped file
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out2 = cavsim()
        .arg("run")
        .arg(root.join("scenarios/sugiyama_ring.toml"))
        .arg("--out")
        .arg(tmp.path().join("file"))
        .output()
        .unwrap();
    assert!(out2.status.success());
    let s2: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(tmp.path().join("file/summary.json")).unwrap(),
    )
    .unwrap();
    for k in [
        "mean_speed",
        "speed_std",
        "stops",
        "wave_speed_kmh",
        "min_headway",
    ] {
        assert_eq!(s[k], s2[k], "{k}");
    }
    // no temporary files are left behind
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp"), "{name}");
    }
}
