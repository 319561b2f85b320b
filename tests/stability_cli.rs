//! The `stability` and `design` commands end to end: outputs, the
//! design file read back by a scenario, and clear errors on bad input.
mod common;

use std::path::Path;
use std::process::Command;

fn cavsim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(args)
        .output()
        .expect("run cavsim")
}

const INV: &str = "tests/data/inventory_small.json";

#[test]
fn design_writes_a_file_a_scenario_can_read() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("design.json");
    let plots = dir.path().join("plots");
    let r = cavsim(&[
        "design",
        "--inventory",
        INV,
        "--grid",
        "8",
        "--freqs",
        "80",
        "--humans",
        "20",
        "--report-draws",
        "10",
        "--seed",
        "4",
        "--out",
        out.to_str().unwrap(),
        "--plots",
        plots.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    for k in ["k1", "k2", "k3"] {
        assert!(j["gains"][k].as_f64().unwrap() >= 0.0);
    }
    assert_eq!(j["seed"], 4);
    assert_eq!(j["settings"]["grid"], 8);
    assert!(j["eq33"].as_f64().unwrap() >= 0.0);
    assert!(j["n_stable"].as_f64().is_some() && j["eta"].as_f64() == Some(2.0));
    for f in [
        "heatmap_n_stable_k1_k2.svg",
        "heatmap_n_se_k2_k3.svg",
        "transfer.svg",
        "counts.svg",
    ] {
        assert!(plots.join(f).exists(), "{f}");
    }
    // a scenario's [cav] design reads the gains
    let sc = dir.path().join("ring.toml");
    std::fs::write(
        &sc,
        r#"
name = "ring_with_designed_cav"
[road]
type = "ring"
length = 400.0
[time]
dt = 0.1
duration = 10.0
[vehicles]
count = 20
[initial]
spacing = "uniform"
speed = "equilibrium"
[humans]
model = "fvdm"
params = { alpha = 1.0, beta = 0.3, v0 = 10.0, m = 0.12, bf = 18.0, bc = 4.0 }
[cav]
count = 1
design = "design.json"
"#,
    )
    .unwrap();
    let s = cavsim::scenario::Scenario::load(&sc).unwrap();
    let b = s.build(1).unwrap();
    let i = b.cav_indices[0];
    match b.sim.model(i) {
        cavsim::model::Model::Cav(c) => {
            assert_eq!(c.k2, j["gains"]["k2"].as_f64().unwrap());
            assert_eq!(c.k3, j["gains"]["k3"].as_f64().unwrap());
        }
        m => panic!("not a CAV: {m:?}"),
    }
}

#[test]
fn stability_prints_both_critical_frequencies_and_the_counts() {
    let r = cavsim(&[
        "stability",
        "--inventory",
        INV,
        "--gains",
        "0,1.5,1",
        "--humans",
        "30",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let s = String::from_utf8_lossy(&r.stdout);
    assert!(s.contains("w0 Eq.29") && s.contains("w0 exact"));
    assert!(s.contains("Eq. 33 = 5.2500 >= 0"), "{s}");
    assert!(s.contains("n*_stable = ") && s.contains("n*_s/e = "));
    // Eq. 33 violated is reported as such
    let r = cavsim(&["stability", "--inventory", INV, "--gains", "2,0.1,0"]);
    assert!(String::from_utf8_lossy(&r.stdout).contains("VIOLATED"));
}

#[test]
fn bad_input_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.json");
    let outs = out.to_str().unwrap();
    let err = |args: &[&str]| {
        let r = cavsim(args);
        assert!(!r.status.success(), "{args:?} succeeded");
        String::from_utf8_lossy(&r.stderr).into_owned()
    };
    let e = err(&["design", "--inventory", "no/such.json", "--out", outs]);
    assert!(e.contains("no/such.json"), "{e}");
    let e = err(&["stability", "--inventory", INV, "--gains", "1,2"]);
    assert!(e.contains("--gains") && e.contains("three"), "{e}");
    let e = err(&["design", "--inventory", INV, "--eta=-1", "--out", outs]);
    assert!(e.contains("--eta"), "{e}");
    let d = |extra: &[&str]| {
        let mut a = vec!["design", "--inventory", INV, "--out", outs];
        a.extend_from_slice(extra);
        err(&a)
    };
    let e = d(&["--v-star", r#"source = "ahead", count = 2, range = 50"#]);
    assert!(e.contains("--v-star") && e.contains("--objective"), "{e}");
    let e = d(&[
        "--objective",
        "heard",
        "--v-star",
        r#"source = "ahead", count = 2"#,
    ]);
    assert!(e.contains("--v-star") && e.contains("range"), "{e}");
    let e = d(&[
        "--objective",
        "heard",
        "--v-star",
        r#"source = "mean_speed""#,
    ]);
    assert!(e.contains("constant in the linear theory"), "{e}");
    let e = d(&["--objective", "variance", "--noise", "0.2"]);
    assert!(e.contains("--noise"), "{e}");
    let e = d(&["--speeds", "3,-5"]);
    assert!(e.contains("--speeds") && e.contains("-5"), "{e}");
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, r#"{"format": "cavsim-inventory/1", "entries": [{"pair_id": "a", "params": {"model": "fvdm", "alpha": 1.0}, "mean_headway": 10.0, "gains": {"k1": 1, "k2": 1, "k3": 0}}]}"#).unwrap();
    let e = err(&[
        "design",
        "--inventory",
        bad.to_str().unwrap(),
        "--out",
        outs,
    ]);
    assert!(
        e.contains("bad.json:1:") && e.contains("missing field"),
        "{e}"
    );
    assert!(!Path::new(outs).exists(), "no output on error");
}

#[test]
fn drivers_that_cannot_reach_the_common_speed_are_left_out_and_counted() {
    use crate::common::fvdm_entry;
    use cavsim::inventory::{Inventory, INVENTORY_FORMAT};
    use cavsim::model::Fvdm;
    let law = |v0| Fvdm {
        alpha: 2.0,
        beta: 0.5,
        v0,
        m: 0.15,
        bf: 10.0,
        bc: 7.0,
    };
    // V(h) = v0 (tanh(m (h - bf)) - tanh(m (bc - bf))) < v0 (1 + 0.42): with
    // v0 = 3 m/s no headway gives 5 m/s, with v0 = 10 m/s one does
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("inv.json");
    let inv = Inventory {
        format: INVENTORY_FORMAT.into(),
        seed: 0,
        settings: serde_json::Value::Null,
        entries: vec![
            fvdm_entry("slow", law(3.0), 0.0, 12.0),
            fvdm_entry("fast", law(10.0), 0.0, 12.0),
        ],
    };
    std::fs::write(&path, serde_json::to_string(&inv).unwrap()).unwrap();
    let r = cavsim(&[
        "stability",
        "--inventory",
        path.to_str().unwrap(),
        "--speed",
        "5",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(
        err.contains("1 of 2 drivers have no equilibrium at 5 m/s"),
        "{err}"
    );
    assert!(err.contains("first slow"), "{err}");
    // when nobody reaches it, an error that says so
    let r = cavsim(&[
        "stability",
        "--inventory",
        path.to_str().unwrap(),
        "--speed",
        "30",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success());
    assert!(err.contains("no driver has an equilibrium"), "{err}");
}

/// An inventory's drivers are checked as a scenario's laws are: each bad
/// entry is refused with its index, pair and key.
#[test]
fn inventory_entries_out_of_range_are_refused_with_their_key() {
    use crate::common::fvdm_entry;
    use cavsim::inventory::{Inventory, INVENTORY_FORMAT};
    use cavsim::model::{CavController, Fvdm, Model};
    let good = Fvdm {
        alpha: 2.0,
        beta: 0.5,
        v0: 10.0,
        m: 0.15,
        bf: 10.0,
        bc: 7.0,
    };
    let dir = tempfile::tempdir().unwrap();
    let run = |bad: cavsim::inventory::InventoryEntry| {
        let path = dir.path().join("inv.json");
        let inv = Inventory {
            format: INVENTORY_FORMAT.into(),
            seed: 0,
            settings: serde_json::Value::Null,
            entries: vec![fvdm_entry("ok", good, 0.2, 12.0), bad],
        };
        std::fs::write(&path, serde_json::to_string(&inv).unwrap()).unwrap();
        let r = cavsim(&["stability", "--inventory", path.to_str().unwrap()]);
        assert!(!r.status.success());
        String::from_utf8_lossy(&r.stderr).into_owned()
    };
    let mut e = fvdm_entry("bad", good, 0.2, 12.0);
    e.params = Model::Fvdm(Fvdm {
        alpha: -5.0,
        ..good
    });
    let err = run(e);
    assert!(
        err.contains("key `entries[1].params.alpha` (pair bad): must be finite and > 0, found -5"),
        "{err}"
    );
    let err = run(fvdm_entry("late", good, -1.0, 12.0));
    assert!(
        err.contains("`entries[1].tau` (pair late): must be in [0, 10] s"),
        "{err}"
    );
    let mut e = fvdm_entry("cav", good, 0.2, 12.0);
    e.params = Model::Cav(CavController {
        k1: 0.0,
        k2: 0.5,
        k3: 0.5,
        lambda2: 0.0,
        lambda3: 8.0,
    });
    let err = run(e);
    assert!(
        err.contains("`entries[1].params.model`") && err.contains("not a human's law"),
        "{err}"
    );
}
