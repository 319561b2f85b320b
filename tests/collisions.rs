//! Collisions are never hidden: `run` and `sweep` warn and name the runs,
//! `summary.json` flags overlapping humans, `sweep_summary.csv` and
//! `sweep.svg` carry the counts.

use std::path::{Path, PathBuf};
use std::process::Command;

fn cavsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cavsim"))
}

/// An unstable ring of delayed FVDM drivers whose raw law drives into the
/// jam (tests/safety.rs shows it collides), with or without the rule.
fn ring(dir: &Path, safety: &str) -> PathBuf {
    let text = format!(
        r#"name = "crash_ring"
seed = 5
[road]
type = "ring"
length = 230.0
[time]
dt = 0.1
duration = 200.0
warmup = 100.0
[vehicles]
count = 22
length = 4.5
[initial]
spacing = "uniform"
perturbation = {{ vehicle = 0, dx = 2.0 }}
[humans]
model = "fvdm"
tau = 0.4
params = {{ alpha = 1.0, beta = 0.2, v0 = 10.0, m = 0.15, bf = 10.0, bc = 7.0 }}
safety = {safety}
[cav]
penetration = 0.0
gains = {{ k1 = 0.0, k2 = 0.5, k3 = 0.1 }}
[output]
trajectories = false
plots = false
"#
    );
    let p = dir.join("crash_ring.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn run_warns_and_flags_overlapping_humans() {
    let tmp = tempfile::tempdir().unwrap();
    for (safety, crash) in [("\"none\"", true), ("{ decel = 6.0 }", false)] {
        let out = tmp.path().join("out");
        let o = cavsim()
            .arg("run")
            .arg(ring(tmp.path(), safety))
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        let s = summary(&out);
        let n = s["collisions"].as_u64().unwrap();
        assert_eq!(s["humans_overlap"].as_bool().unwrap(), crash, "{s}");
        assert_eq!(n > 0, crash);
        let warned = err.contains("warning: run crash_ring (seed 5) recorded")
            && err.contains(&format!("{n} collisions"));
        assert_eq!(warned, crash, "{err}");
    }
}

#[test]
fn sweep_names_the_runs_with_collisions_and_counts_them() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sweep");
    let o = cavsim()
        .arg("sweep")
        .arg(ring(tmp.path(), "\"none\""))
        .args(["--penetration", "0,0.5", "--seeds", "2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    let table = String::from_utf8_lossy(&o.stdout);
    // the per-run counts, read back from sweep.csv
    let rows = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let head: Vec<&str> = rows.lines().next().unwrap().split(',').collect();
    let c = head.iter().position(|h| *h == "collisions").unwrap();
    let mut human_only = 0;
    for line in rows.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let n: u64 = f[c].parse().unwrap();
        if f[0] == "0" {
            assert!(n > 0, "{line}");
            human_only += n;
            let name = format!("rate 0 seed {} ({n})", f[1]);
            assert!(err.contains(&name), "{name} not in {err}");
        }
    }
    assert!(err.contains("warning: ") && err.contains("runs recorded collisions"));
    // the summary carries runs with collisions and the total per rate
    let summary = std::fs::read_to_string(out.join("sweep_summary.csv")).unwrap();
    let head: Vec<&str> = summary.lines().next().unwrap().split(',').collect();
    let (r, t) = (
        head.iter()
            .position(|h| *h == "runs_with_collisions")
            .unwrap(),
        head.iter().position(|h| *h == "collisions_total").unwrap(),
    );
    let zero: Vec<&str> = summary.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(zero[0], "0");
    assert_eq!(zero[r], "2");
    assert_eq!(zero[t].parse::<u64>().unwrap(), human_only);
    // the printed table and the plot show them too
    assert!(table.contains("collisions (runs)"));
    assert!(table.contains(&format!("{human_only} (2)")), "{table}");
    let svg = std::fs::read_to_string(out.join("sweep.svg")).unwrap();
    assert!(svg.contains("Collisions per run"));
}
