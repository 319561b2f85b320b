//! `cavsim verify` end to end on the pair extract in tests/data, and its
//! errors: each names the option, file or key and exits non-zero.

use std::path::PathBuf;
use std::process::{Command, Output};

fn cavsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(args)
        .output()
        .unwrap()
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cavsim_verify_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

const PAIRS: &str = "tests/data/ngsim/i80_pairs_a_head8.csv";

#[test]
fn the_shipped_platoon_check_runs_on_recorded_leaders() {
    let out = out_dir("platoon");
    let o = cavsim(&[
        "verify",
        "platoon",
        "scenarios/verify_platoon_i80.toml",
        "--pairs",
        PAIRS,
        "--min-frames",
        "300",
        "--draws",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("verify_platoon.json")).unwrap())
            .unwrap();
    let p = &v["pooled"];
    let replays = p["replays"].as_u64().unwrap();
    assert!(replays > 0);
    // one row per replay and human position: the CAV and 10 humans, or the 10 alone
    let rows = std::fs::read_to_string(out.join("replays.csv")).unwrap();
    assert_eq!(rows.lines().count() as u64, 1 + replays * 10);
    assert_eq!(p["positions"].as_array().unwrap().len(), 10);
    for q in p["positions"].as_array().unwrap() {
        let e = &q["with_cav"];
        let (lo, est, hi) = (
            e["lo"].as_f64().unwrap(),
            e["estimate"].as_f64().unwrap(),
            e["hi"].as_f64().unwrap(),
        );
        assert!(lo <= est && est <= hi && est > 0.0, "{q}");
    }
    assert!(out.join("along_platoon.svg").exists());
    let _ = std::fs::remove_dir_all(&out);
}

fn fails_with(args: &[&str], want: &str) {
    let o = cavsim(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} should fail");
    assert!(err.contains(want), "{args:?}: `{err}` should say `{want}`");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_input_is_refused_with_a_clear_error() {
    fails_with(
        &[
            "verify",
            "platoon",
            "scenarios/ring_i80.toml",
            "--pairs",
            PAIRS,
        ],
        "scenarios/ring_i80.toml: road: the replay needs a straight road",
    );
    fails_with(
        &[
            "verify",
            "platoon",
            "scenarios/platoon_sine.toml",
            "--pairs",
            PAIRS,
        ],
        "cav: the replay needs exactly one CAV (right behind the head), found 2",
    );
    let s = "scenarios/verify_platoon_i80.toml";
    fails_with(
        &["verify", "platoon", s, "--pairs", PAIRS, "--band", "1-0.5"],
        "--band 1-0.5: expected one band LO-HI with 0 < LO < HI",
    );
    fails_with(
        &["verify", "platoon", s, "--pairs", PAIRS, "--draws", "0"],
        "--draws: must be at least 1",
    );
    fails_with(
        &["verify", "platoon", s, "--pairs", "no/such.csv"],
        "no/such.csv",
    );
    fails_with(
        &[
            "verify",
            "platoon",
            s,
            "--pairs",
            PAIRS,
            "--min-frames",
            "100000",
        ],
        "--pairs: no pair of at least 100000 frames",
    );
    let empty = out_dir("empty");
    std::fs::create_dir_all(&empty).unwrap();
    fails_with(
        &[
            "verify",
            "ring",
            empty.to_str().unwrap(),
            "--design",
            "results/design/design.json",
        ],
        "no sweep.csv rows",
    );
    fails_with(
        &[
            "verify",
            "ring",
            "results/sweep_ring_sweep",
            "--design",
            "scenarios/ring_i80.toml",
        ],
        "scenarios/ring_i80.toml: not JSON",
    );
    let _ = std::fs::remove_dir_all(&empty);
}
