//! `--json`: each command prints one JSON document on stdout, and it (like
//! every JSON file written) records the cavsim version and the SHA-256 of
//! each input file, checked here against a hash of the file computed here.

mod sumo_support;

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn sha(p: &Path) -> String {
    let d = Sha256::digest(std::fs::read(p).unwrap());
    let hex: String = d.iter().map(|b| format!("{b:02x}")).collect();
    format!("sha256:{hex}")
}

/// Run cavsim with `args` in `dir`; stdout must be one JSON document.
fn json_of(dir: &Path, args: &[&str]) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{args:?}: {err}");
    let text = String::from_utf8(o.stdout).unwrap();
    serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{args:?}: stdout is not one JSON document ({e}):\n{text}"))
}

/// The version and the hash of each of `inputs`, under the path as given.
fn check_provenance(v: &serde_json::Value, inputs: &[&Path]) {
    let p = &v["provenance"];
    assert_eq!(p["cavsim_version"], env!("CARGO_PKG_VERSION"), "{p}");
    for f in inputs {
        let key = f.display().to_string();
        assert_eq!(p["inputs"][&key], sha(f), "{key} in {p}");
    }
}

#[test]
fn run_sweep_and_the_analysis_commands_print_one_json_document() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = repo().join("scenarios/ring_one_cav.toml");
    let v = json_of(d, &["run", sc.to_str().unwrap(), "--json", "--out", "r"]);
    check_provenance(&v, &[&sc]);
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("r/summary.json")).unwrap()).unwrap();
    assert_eq!(v, file, "--json prints what summary.json holds");

    let sw = repo().join("scenarios/sweep_ring.toml");
    let v = json_of(
        d,
        &[
            "sweep",
            sw.to_str().unwrap(),
            "--penetration",
            "0,0.5",
            "--seeds",
            "2",
            "--json",
            "--out",
            "s",
        ],
    );
    check_provenance(&v, &[&sw]);
    assert_eq!(v["rates"].as_array().unwrap().len(), 2);
    assert_eq!(v["rates"][1]["runs"], 2);
    assert!(
        v["rates"][0]["measures"]["speed_std"]["mean"]
            .as_f64()
            .unwrap()
            > 0.0
    );

    let pairs = repo().join("tests/data/calibrate/i80_pairs_extract.csv");
    let v = json_of(
        d,
        &[
            "calibrate",
            pairs.to_str().unwrap(),
            "--limit",
            "1",
            "--json",
            "--out",
            "inv.json",
        ],
    );
    check_provenance(&v, &[&pairs]);
    assert_eq!(v["entries"].as_array().unwrap().len(), 1);

    let inv = repo().join("tests/data/inventory_small.json");
    let v = json_of(
        d,
        &[
            "design",
            "--inventory",
            inv.to_str().unwrap(),
            "--grid",
            "10",
            "--json",
            "--out",
            "d.json",
        ],
    );
    check_provenance(&v, &[&inv]);
    assert!(v["gains"]["k2"].as_f64().is_some(), "{v}");

    let v = json_of(
        d,
        &[
            "stability",
            "--inventory",
            inv.to_str().unwrap(),
            "--gains",
            "0,0.5,0.1",
            "--json",
        ],
    );
    check_provenance(&v, &[&inv]);
    assert!(v["cav"]["n_stable"].as_u64().is_some(), "{v}");
    assert!(!v["drivers"].as_array().unwrap().is_empty());

    let v = json_of(
        d,
        &["spectra", pairs.to_str().unwrap(), "--json", "--out", "sp"],
    );
    check_provenance(&v, &[&pairs]);
    assert_eq!(v["format"], "cavsim-spectra/1");
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn sumo_compare_prints_its_comparison() {
    let Some(sumo) = sumo_support::sumo() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let sc = repo().join("scenarios/idm_ring.toml");
    let bin = sumo.sumo.display().to_string();
    let v = json_of(
        dir.path(),
        &[
            "sumo",
            "compare",
            sc.to_str().unwrap(),
            "--sumo-compat",
            "--json",
            "--out",
            "c",
            "--sumo",
            &bin,
        ],
    );
    check_provenance(&v, &[&sc]);
    assert!(v["speed_rmse"].as_f64().unwrap() < 1e-6, "{v}");
}
