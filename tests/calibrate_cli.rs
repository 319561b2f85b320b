//! `cavsim calibrate` end to end: reproducibility across thread counts,
//! the inventory the scenarios read, and clear errors on bad input.

mod common;

use cavsim::inventory::Inventory;
use std::path::Path;
use std::process::Command;

fn cavsim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(args)
        .output()
        .expect("cannot run cavsim")
}

fn extract() -> String {
    common::data("i80_pairs_extract.csv").display().to_string()
}

/// A short GA (few generations) on the four pairs of the extract.
fn calibrate(out: &Path, extra: &[&str]) -> std::process::Output {
    let input = extract();
    let out = out.display().to_string();
    let mut args = vec![
        "calibrate",
        input.as_str(),
        "--generations",
        "15",
        "--out",
        out.as_str(),
    ];
    args.extend_from_slice(extra);
    cavsim(&args)
}

#[test]
fn same_seed_gives_the_same_inventory_whatever_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let p1 = dir.path().join("one.json");
    let p2 = dir.path().join("two.json");
    let p3 = dir.path().join("three.json");
    let p4 = dir.path().join("other_seed.json");
    for (p, threads, seed) in [
        (&p1, "1", "5"),
        (&p2, "2", "5"),
        (&p3, "3", "5"),
        (&p4, "2", "6"),
    ] {
        let o = calibrate(p, &["--threads", threads, "--seed", seed, "--validate"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let read = |p: &Path| std::fs::read_to_string(p).unwrap();
    assert_eq!(read(&p1), read(&p2));
    assert_eq!(read(&p1), read(&p3));
    // the seed does matter, and is recorded
    assert_ne!(read(&p1), read(&p4));
    let inv = Inventory::read(&p1).unwrap();
    assert_eq!(inv.seed, 5);
    assert_eq!(inv.entries.len(), 4);
    let e = &inv.entries[0];
    assert_eq!(e.pair_id, "0500pm-0515pm_f755_l751_00001");
    assert_eq!((e.follower_id, e.leader_id, e.frames), (755, 751, 750));
    assert!(e.f_mix > 0.0 && e.f_mix < 1.0, "{}", e.f_mix);
    assert!(e.f_mix_validation.is_some());
    assert_eq!(e.calibration_frames, Some(525));
}

#[test]
fn inventory_fields_are_consistent_and_plots_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("inv.json");
    let plots = dir.path().join("plots");
    let pair = "0515pm-0530pm_f903_l898_00005";
    let o = calibrate(
        &out,
        &[
            "--model",
            "ovm",
            "--tau",
            "0.3",
            "--plots",
            plots.to_str().unwrap(),
            "--pair",
            pair,
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line = String::from_utf8_lossy(&o.stdout);
    assert!(
        line.starts_with("calibrated 4 pairs (ovm, tau = 0.3 s, de, seed 1)"),
        "{line}"
    );
    assert!(
        line.contains("F_mix median") && line.contains("90th percentile"),
        "{line}"
    );
    let inv = Inventory::read(&out).unwrap();
    let pairs = common::read_pairs("i80_pairs_extract.csv");
    for (e, p) in inv.entries.iter().zip(&pairs) {
        assert_eq!(e.params.name(), "ovm");
        assert_eq!(e.tau, 0.3);
        let hm = (0..p.len()).map(|k| p.headway(k)).sum::<f64>() / p.len() as f64;
        assert!((e.mean_headway - hm).abs() < 1e-6);
        // gains at the mean headway: k1 = alpha V'(h), k2 = alpha, k3 = beta = 0
        let cavsim::model::Model::Fvdm(f) = e.params else {
            panic!()
        };
        assert!((e.gains.k1 - f.alpha * f.ov_deriv(hm)).abs() < 1e-9);
        assert_eq!((e.gains.k2, e.gains.k3), (f.alpha, 0.0));
        // DE (the default) scores its whole population every generation
        assert!(e.generations <= 15 && e.evaluations <= 50 + 50 * 15);
    }
    // a scenario draws its humans from the inventory
    let scenario = dir.path().join("ring.toml");
    std::fs::write(
        &scenario,
        "name = \"ring\"\nseed = 1\n[road]\ntype = \"ring\"\nlength = 230.0\n\
         [time]\ndt = 0.1\nduration = 10.0\n[vehicles]\ncount = 10\nlength = 4.5\n\
         [humans]\ninventory = \"inv.json\"\n",
    )
    .unwrap();
    let o = cavsim(&["check", scenario.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let id = pair;
    for f in [
        format!("ga_{id}.svg"),
        format!("headway_{id}.svg"),
        "f_mix.svg".into(),
    ] {
        let text = std::fs::read_to_string(plots.join(&f)).unwrap();
        assert!(text.starts_with("<svg"), "{f}");
    }
}

#[test]
fn bad_input_gives_clear_errors_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("inv.json");
    let fails = |o: std::process::Output, needle: &str| {
        assert!(!o.status.success());
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(needle), "expected `{needle}` in: {e}");
        assert!(!e.contains("panicked"), "{e}");
    };
    fails(
        cavsim(&[
            "calibrate",
            "/nonexistent/pairs.csv",
            "--out",
            out.to_str().unwrap(),
        ]),
        "/nonexistent/pairs.csv",
    );
    fails(
        calibrate(&out, &["--pair", "no-such-pair"]),
        "--pair no-such-pair",
    );
    fails(calibrate(&out, &["--bound", "gamma=1,2"]), "key `gamma`");
    fails(calibrate(&out, &["--bound", "alpha=3"]), "NAME=LO,HI");
    fails(calibrate(&out, &["--tau=-1"]), "--tau");
    let bounds = dir.path().join("bounds.toml");
    std::fs::write(&bounds, "[fvdm]\nalpha = [1, 10]\n[idm]\nbeta = [0, 1]\n").unwrap();
    fails(
        calibrate(&out, &["--bounds", bounds.to_str().unwrap()]),
        "bounds.toml [idm]: key `beta`",
    );
    fails(
        calibrate(&out, &["--min-frames", "5000"]),
        "no leader-follower pair with at least 5000 frames",
    );
    assert!(!out.exists());
}

#[test]
fn bounds_file_restricts_the_search() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("inv.json");
    let bounds = dir.path().join("bounds.json");
    std::fs::write(
        &bounds,
        r#"{"fvdm": {"alpha": [2, 2.5], "tau": [0.2, 0.4], "m": {"lo": 0.01, "hi": 0.2, "log": true}}}"#,
    )
    .unwrap();
    let o = calibrate(
        &out,
        &[
            "--bounds",
            bounds.to_str().unwrap(),
            "--bound",
            "beta=1,1.5",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for e in Inventory::read(&out).unwrap().entries {
        let cavsim::model::Model::Fvdm(f) = e.params else {
            panic!()
        };
        assert!((2.0..=2.5).contains(&f.alpha), "{}", f.alpha);
        assert!((1.0..=1.5).contains(&f.beta), "{}", f.beta);
        assert!((0.01..=0.2 + 1e-12).contains(&f.m), "{}", f.m);
        assert!((0.2..=0.4).contains(&e.tau), "{}", e.tau);
    }
}

#[test]
fn raw_ngsim_input_is_smoothed_and_the_smoothing_recorded() {
    // the data readers' raw US-101 test extract (tests/data/ngsim)
    let raw =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ngsim/us101_0750_veh200plus.csv");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("inv.json");
    let o = cavsim(&[
        "calibrate",
        raw.to_str().unwrap(),
        "--min-frames",
        "300",
        "--generations",
        "10",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let inv = Inventory::read(&out).unwrap();
    assert!(!inv.entries.is_empty());
    assert!(inv.entries.iter().all(|e| e.frames >= 300));
    let s = &inv.settings["smoothing"];
    assert_eq!(
        (s["t_x"].as_f64(), s["t_v"].as_f64(), s["t_a"].as_f64()),
        (Some(0.5), Some(1.0), Some(4.0))
    );
    assert_eq!(inv.settings["input_format"][0], "ngsim-csv");
}

#[test]
fn require_stable_keeps_every_fit_within_its_delay_margin() {
    use cavsim::stability::critical::delay_margin;
    let dir = tempfile::tempdir().unwrap();
    let count_unstable = |inv: &Inventory| {
        inv.entries
            .iter()
            .filter(|e| e.tau >= delay_margin(e.gains))
            .count()
    };
    // the paper's bounds alone give locally unstable fits on these pairs
    let free = dir.path().join("free.json");
    let input = extract();
    let run = |out: &Path, extra: &[&str]| {
        let out = out.display().to_string();
        let mut args = vec![
            "calibrate",
            input.as_str(),
            "--generations",
            "200",
            "--out",
            out.as_str(),
        ];
        args.extend_from_slice(extra);
        cavsim(&args)
    };
    let o = run(&free, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let inv_free = Inventory::read(&free).unwrap();
    assert!(
        count_unstable(&inv_free) > 0,
        "the check below could not fail"
    );
    let stable = dir.path().join("stable.json");
    let o = run(&stable, &["--require-stable"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let inv = Inventory::read(&stable).unwrap();
    assert_eq!(inv.entries.len(), inv_free.entries.len());
    assert_eq!(count_unstable(&inv), 0);
    assert!(inv
        .entries
        .iter()
        .all(|e| e.f_mix.is_finite() && e.f_mix < 1.0));
    assert_eq!(
        inv.settings["require_stable"],
        serde_json::Value::Bool(true)
    );
}

#[test]
fn the_gain_term_pulls_the_fits_dynamics_towards_the_datas() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, extra: &[&str]| -> Inventory {
        let p = dir.path().join(name);
        // the helper's 15 generations, on wide bounds where the gains can move
        let mut args = vec!["--bound", "alpha=0.05,10", "--bound", "beta=0,10"];
        args.extend_from_slice(extra);
        let r = calibrate(&p, &args);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        Inventory::read(&p).unwrap()
    };
    let mix = run("mix.json", &[]);
    // weight 0: the same search, candidate for candidate
    let zero = run(
        "zero.json",
        &["--objective", "mix+gain", "--gain-weight", "0"],
    );
    for (a, b) in mix.entries.iter().zip(&zero.entries) {
        assert_eq!((a.params, a.tau, a.f_mix), (b.params, b.tau, b.f_mix));
    }
    // a heavy weight: the replayed band gains move towards the measured ones
    let gain = run(
        "gain.json",
        &["--objective", "mix+gain", "--gain-weight", "2"],
    );
    let mismatch = |inv: &Inventory| -> f64 {
        inv.entries
            .iter()
            .filter_map(|e| e.dynamics.as_ref())
            .map(|d| {
                let m = d.model.as_ref().unwrap();
                d.data
                    .bands
                    .iter()
                    .zip(&m.bands)
                    .map(|(a, b)| (a.gain.ln() - b.gain.ln()).powi(2))
                    .sum::<f64>()
            })
            .sum()
    };
    let (before, after) = (mismatch(&mix), mismatch(&gain));
    assert!(
        after < 0.5 * before,
        "log-gain mismatch {before} with mix, {after} with mix+gain"
    );
    assert_eq!(gain.settings["objective"], "mix+gain");
}

#[test]
fn restarts_give_the_same_ensemble_whatever_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, extra: &[&str]| -> (Inventory, String) {
        let p = dir.path().join(name);
        let r = calibrate(&p, extra);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        (
            Inventory::read(&p).unwrap(),
            String::from_utf8_lossy(&r.stdout).into_owned(),
        )
    };
    let (one, text) = run("one.json", &["--restarts", "4", "--threads", "1"]);
    let (two, _) = run("two.json", &["--restarts", "4", "--threads", "2"]);
    assert_eq!(one.entries, two.entries);
    assert!(
        text.contains("ensembles (4 restarts, members within 5 % of the best)"),
        "{text}"
    );
    for e in &one.entries {
        // the driver is the ensemble's best, and every member is within 5 %
        let best = e
            .ensemble
            .iter()
            .map(|m| m.objective)
            .fold(f64::INFINITY, f64::min);
        assert!(e
            .ensemble
            .iter()
            .any(|m| m.params == e.params && m.tau == e.tau));
        assert!(e.ensemble.iter().all(|m| m.objective <= best * 1.05));
        assert!(!e.ensemble.is_empty() && e.ensemble.len() <= 4);
        let unstable = e.ensemble.iter().filter(|m| m.long_wave_unstable).count();
        assert_eq!(
            e.ensemble_unstable_share,
            Some(unstable as f64 / e.ensemble.len() as f64)
        );
    }
    // restart 0 is the run without restarts: one restart changes nothing
    let (plain, _) = run("plain.json", &[]);
    let (single, _) = run("single.json", &["--restarts", "1"]);
    assert_eq!(plain.entries, single.entries);
    assert!(plain.entries.iter().all(|e| e.ensemble.is_empty()));
    // and the restarts really differ from each other
    assert!(
        one.entries
            .iter()
            .any(|e| e.ensemble.len() < 4
                || e.ensemble.windows(2).any(|w| w[0].params != w[1].params))
    );
}

/// Without --pair the plots show a fit that keeps its delay within its
/// delay margin (the inventory's own verdict) and say which; a pair forced
/// with --pair whose fit is beyond its margin is flagged in the legend.
#[test]
fn plots_show_a_sound_fit_by_default_and_flag_an_unsound_one() {
    let dir = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ngsim/i80_pairs_a_head8.csv");
    let inv = dir.path().join("inv.json");
    let plots = dir.path().join("p");
    let o = cavsim(&[
        "calibrate",
        data.to_str().unwrap(),
        "--out",
        inv.to_str().unwrap(),
        "--plots",
        plots.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let inv = Inventory::read(&inv).unwrap();
    let within =
        |e: &cavsim::inventory::InventoryEntry| e.dynamics.as_ref().unwrap().within_delay_margin;
    let shown = inv
        .entries
        .iter()
        .find(|e| plots.join(format!("headway_{}.svg", e.pair_id)).exists())
        .expect("a headway plot");
    assert!(
        within(shown),
        "{} is beyond its delay margin",
        shown.pair_id
    );
    assert!(
        err.contains(&format!("plots: pair {}", shown.pair_id)),
        "{err}"
    );

    let Some(bad) = inv.entries.iter().find(|e| !within(e)) else {
        panic!("the extract's first fit was beyond its margin; the data changed?");
    };
    let plots2 = dir.path().join("p2");
    let o = cavsim(&[
        "calibrate",
        data.to_str().unwrap(),
        "--out",
        dir.path().join("inv2.json").to_str().unwrap(),
        "--plots",
        plots2.to_str().unwrap(),
        "--pair",
        &bad.pair_id,
    ]);
    assert!(o.status.success());
    let svg = std::fs::read_to_string(plots2.join(format!("headway_{}.svg", bad.pair_id))).unwrap();
    assert!(
        svg.contains("beyond its delay margin"),
        "no flag in the legend"
    );
}
