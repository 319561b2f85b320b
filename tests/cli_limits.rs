//! Numbers on the command line that would exhaust memory or time are
//! refused before any work, with the option, its range and the value.

use std::path::Path;
use std::process::Command;

fn refused(args: &[&str], message: &str) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(args)
        .current_dir(root)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded");
    assert!(err.contains(message), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
}

#[test]
fn huge_counts_and_scales_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = |name: &str| dir.path().join(name).display().to_string();
    let inv = "tests/data/inventory_small.json";
    refused(
        &[
            "sweep",
            "scenarios/sweep_ring.toml",
            "--seeds",
            "100000000000",
            "--out",
            &out("s"),
        ],
        "--seeds: must be in [1, 100000], found 100000000000",
    );
    refused(
        &[
            "design",
            "--inventory",
            inv,
            "--grid",
            "100000",
            "--out",
            &out("d.json"),
        ],
        "--grid: must be in [2, 200], found 100000",
    );
    refused(
        &["stability", "--inventory", inv, "--humans", "1000000000"],
        "--humans: must be in [1, 100000], found 1000000000",
    );
    refused(
        &[
            "smooth",
            "--t-a",
            "1e308",
            "tests/data/ngsim/us101_0750_veh200plus.csv",
            "--out",
            &out("s.csv"),
        ],
        "smoothing time T_a = ",
    );
    assert!(!dir.path().join("s").exists() && !dir.path().join("d.json").exists());
}
