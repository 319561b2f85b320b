//! `cavsim sweep` / `cavsim merge`: equality with plain runs, resumption,
//! sharding, and the CAV count rule.

use cavsim::scenario::{Placement, Scenario};
use std::path::{Path, PathBuf};
use std::process::Command;

fn cavsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cavsim"))
}

/// The shipped sweep scenario, shortened to keep the test quick.
fn short_scenario(dir: &Path) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("scenarios/sweep_ring.toml"))
        .unwrap()
        .replace("duration = 600.0", "duration = 120.0")
        .replace("warmup = 300.0", "warmup = 60.0");
    let p = dir.join("sweep_short.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn sweep(sc: &Path, out: &Path, extra: &[&str]) -> String {
    let o = sweep_output(sc, out, extra);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The test grid's sweep of `sc` into `out`, whatever its outcome.
fn sweep_output(sc: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    cavsim()
        .arg("sweep")
        .arg(sc)
        .args([
            "--penetration",
            "0,0.1,0.5",
            "--seeds",
            "3",
            "--placement",
            "random",
            "--out",
        ])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

#[test]
fn one_go_shards_and_resume_give_identical_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let sc = short_scenario(tmp.path());
    let one = tmp.path().join("one");
    sweep(&sc, &one, &[]);
    let rows = read(&one.join("sweep.csv"));
    assert_eq!(rows.lines().count(), 1 + 9);

    // two shards, merged
    let (s0, s1, merged) = (
        tmp.path().join("s0"),
        tmp.path().join("s1"),
        tmp.path().join("merged"),
    );
    sweep(&sc, &s0, &["--shard", "0/2"]);
    sweep(&sc, &s1, &["--shard", "1/2"]);
    assert_eq!(
        read(&s0.join("sweep.csv")).lines().count() + read(&s1.join("sweep.csv")).lines().count(),
        2 + 9
    );
    let o = cavsim()
        .arg("merge")
        .arg(&s0)
        .arg(&s1)
        .arg("--out")
        .arg(&merged)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(read(&merged.join("sweep.csv")), rows);
    assert_eq!(
        read(&merged.join("sweep_summary.csv")),
        read(&one.join("sweep_summary.csv"))
    );

    // interrupted: four whole rows and half of the fifth survive, then resume
    let res = tmp.path().join("resumed");
    std::fs::create_dir_all(&res).unwrap();
    std::fs::copy(one.join("sweep.json"), res.join("sweep.json")).unwrap();
    let lines: Vec<&str> = rows.lines().collect();
    let cut = format!(
        "{}\n{}",
        lines[..5].join("\n"),
        &lines[5][..lines[5].len() / 2]
    );
    std::fs::write(res.join("sweep.csv"), cut).unwrap();
    let msg = sweep(&sc, &res, &[]);
    assert!(msg.contains("4 of 9 runs already present"), "{msg}");
    assert_eq!(read(&res.join("sweep.csv")), rows);

    // a shard of another sweep is refused
    let other = tmp.path().join("other");
    let o = cavsim()
        .arg("sweep")
        .arg(&sc)
        .args([
            "--penetration",
            "0,0.2",
            "--seeds",
            "3",
            "--placement",
            "random",
            "--out",
        ])
        .arg(&other)
        .output()
        .unwrap();
    assert!(o.status.success());
    let o = cavsim()
        .arg("merge")
        .arg(&one)
        .arg(&other)
        .arg("--out")
        .arg(tmp.path().join("bad"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("different sweeps"));
}

#[test]
fn penetration_zero_equals_a_plain_run() {
    let tmp = tempfile::tempdir().unwrap();
    let sc = short_scenario(tmp.path());
    let out = tmp.path().join("sw");
    sweep(&sc, &out, &[]);
    let rows = read(&out.join("sweep.csv"));
    for seed in [100u64, 101, 102] {
        let run_dir = tmp.path().join(format!("run{seed}"));
        let o = cavsim()
            .arg("run")
            .arg(&sc)
            .arg("--seed")
            .arg(seed.to_string())
            .arg("--out")
            .arg(&run_dir)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s: serde_json::Value =
            serde_json::from_str(&read(&run_dir.join("summary.json"))).unwrap();
        let row = rows
            .lines()
            .find(|l| l.starts_with(&format!("0,{seed},")))
            .unwrap();
        let fields: Vec<&str> = row.split(',').collect();
        for (k, name) in cavsim::sweep::METRICS.iter().enumerate() {
            let want = &s[*name];
            let got = fields[3 + k];
            if want.is_null() {
                assert_eq!(got, "", "{name}");
            } else {
                let w = want.as_f64().unwrap();
                assert_eq!(got.parse::<f64>().unwrap(), w, "seed {seed} {name}");
            }
        }
    }
}

#[test]
fn cav_count_follows_the_rate_and_the_placement() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let base = Scenario::load(&root.join("scenarios/sweep_ring.toml")).unwrap();
    for (rate, want) in [
        (0.0, 0),
        (0.05, 1),
        (0.1, 2),
        (0.25, 6),
        (0.5, 11),
        (0.99, 22),
        (1.0, 22),
    ] {
        // nearest integer of rate * 22 (0.05 * 22 = 1.1 -> 1, 0.25 * 22 = 5.5 -> 6)
        for placement in [Placement::Uniform, Placement::Random, Placement::Clustered] {
            let sc = cavsim::sweep::scenario_for(&base, rate, placement).unwrap();
            for seed in 0..5 {
                let b = sc.build(seed).unwrap();
                let idx = &b.cav_indices;
                assert_eq!(idx.len(), want, "rate {rate}");
                let kinds = b
                    .sim
                    .kind
                    .iter()
                    .filter(|k| **k == cavsim::sim::Kind::Cav)
                    .count();
                assert_eq!(kinds, want);
                if want > 1 && want < 22 {
                    let gaps: Vec<usize> = (0..want)
                        .map(|k| (idx[(k + 1) % want] + 22 - idx[k]) % 22)
                        .collect();
                    match placement {
                        // evenly spread: gaps differ by at most one
                        Placement::Uniform => {
                            assert!(
                                gaps.iter().max().unwrap() - gaps.iter().min().unwrap() <= 1,
                                "{idx:?}"
                            )
                        }
                        // one block: all gaps 1 but the one closing the ring
                        Placement::Clustered => {
                            assert_eq!(gaps.iter().filter(|g| **g != 1).count(), 1, "{idx:?}")
                        }
                        Placement::Random => {}
                    }
                }
            }
        }
    }
}

#[test]
fn v_star_option_equals_editing_the_file_and_is_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let sc = short_scenario(dir.path());
    let keys = r#"source = "ahead", count = 3, range = 60.0, delay = 0.3, filter = 1.0"#;
    let edited = dir.path().join("edited.toml");
    let text = read(&sc).replace(
        r#"v_star = { source = "mean_speed" }"#,
        &format!("v_star = {{ {keys} }}"),
    );
    assert!(text.contains("ahead"));
    std::fs::write(&edited, text).unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    sweep(&sc, &a, &["--v-star", keys]);
    sweep(&edited, &b, &[]);
    let rows = |d: &Path| {
        let mut l: Vec<String> = read(&d.join("sweep.csv"))
            .lines()
            .map(String::from)
            .collect();
        l.sort();
        l
    };
    assert_eq!(rows(&a), rows(&b));
    let m: serde_json::Value = serde_json::from_str(&read(&a.join("sweep.json"))).unwrap();
    assert_eq!(m["v_star"]["source"], "ahead");
    assert_eq!(m["v_star"]["count"], 3);
    // and the option's own errors name it
    let o = cavsim()
        .args(["sweep"])
        .arg(&sc)
        .args(["--v-star", r#"source = "ahead", count = 3"#, "--out"])
        .arg(dir.path().join("c"))
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("--v-star") && e.contains("range"),
        "{e}"
    );
}

#[test]
fn bad_rate_lists_are_refused_before_anything_runs() {
    use cavsim::sweep::parse_rates;
    assert_eq!(
        parse_rates("0:1:0.25").unwrap(),
        vec![0.0, 0.25, 0.5, 0.75, 1.0]
    );
    assert_eq!(parse_rates("0,0.1").unwrap(), vec![0.0, 0.1]);
    for (bad, says) in [
        ("0:inf:1", "stop <= 1"),
        ("0:1:1e-12", "step of at least 1e-6"),
        ("0:1:nan", "step"),
        ("0,0.5,0.5", "given twice"),
        ("0,1.5", "outside [0, 1]"),
    ] {
        let e = parse_rates(bad).unwrap_err().to_string();
        assert!(
            e.contains("--penetration") && e.contains(says),
            "{bad}: {e}"
        );
    }
}

/// A scenario's variants are validated again: a share outside [0, 1] or a
/// scenario without CAVs is refused, and the original is left as it was.
#[test]
fn variants_are_validated_again() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let base = Scenario::load(&root.join("scenarios/sweep_ring.toml")).unwrap();
    let e = base.with_penetration(1.5, Placement::Uniform).unwrap_err();
    assert!(
        e.to_string()
            .contains("key `cav.penetration`: must be in [0, 1], found 1.5"),
        "{e}"
    );
    let bare = base.without_cavs().unwrap();
    assert_eq!(bare.cav_count(), 0);
    assert_eq!(
        bare.build(1).unwrap().sim.n,
        22,
        "the CAVs' places go to humans"
    );
    let e = bare.with_penetration(0.5, Placement::Uniform).unwrap_err();
    assert!(
        e.to_string()
            .contains("key `cav`: a sweep needs a [cav] section"),
        "{e}"
    );
    let e = base.with_sumo_compat(-9.0).unwrap_err();
    assert!(e.to_string().contains("key `humans.accel_min`"), "{e}");
    assert_eq!(base.file().cav.as_ref().unwrap().penetration, Some(0.0));
}

/// A folder held by a live process is refused, one left by a process that
/// is gone is taken over, and a finished sweep releases its folder.
#[test]
fn a_held_folder_is_refused_and_a_stale_lock_taken_over() {
    let dir = tempfile::tempdir().unwrap();
    let sc = short_scenario(dir.path());
    let out = dir.path().join("held");
    std::fs::create_dir_all(&out).unwrap();
    let lock = out.join(cavsim::sweep::lock::LOCK_FILE);
    // this test's own process is alive
    std::fs::write(&lock, std::process::id().to_string()).unwrap();
    let o = cavsim()
        .arg("sweep")
        .arg(&sc)
        .args(["--penetration", "0", "--seeds", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains(&format!(
            "the folder is held by process {}",
            std::process::id()
        )),
        "{err}"
    );
    assert!(
        !out.join("sweep.csv").exists(),
        "nothing written into a held folder"
    );
    // a finished process's pid: its lock is stale
    let mut gone = Command::new("true").spawn().unwrap();
    let pid = gone.id();
    gone.wait().unwrap();
    std::fs::write(&lock, pid.to_string()).unwrap();
    sweep(&sc, &out, &[]);
    assert!(out.join("sweep.csv").exists());
    assert!(!lock.exists(), "the sweep released its folder");
}

/// `merge` refuses rows it cannot trust: outside the grid, a run whose
/// shards disagree, a field that is not a finite number.
#[test]
fn merge_refuses_rows_outside_the_grid_conflicts_and_nan() {
    let dir = tempfile::tempdir().unwrap();
    let sc = short_scenario(dir.path());
    let a = dir.path().join("a");
    sweep(&sc, &a, &[]);
    let csv = read(&a.join("sweep.csv"));
    let lines: Vec<&str> = csv.lines().collect();
    let merge = |b_rows: &str| {
        let b = dir.path().join("b");
        let _ = std::fs::remove_dir_all(&b);
        std::fs::create_dir_all(&b).unwrap();
        std::fs::copy(a.join("sweep.json"), b.join("sweep.json")).unwrap();
        std::fs::write(b.join("sweep.csv"), format!("{}\n{b_rows}\n", lines[0])).unwrap();
        let o = cavsim()
            .arg("merge")
            .arg(&a)
            .arg(&b)
            .arg("--out")
            .arg(dir.path().join("m"))
            .output()
            .unwrap();
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    // the same run with another value
    let row = lines[1];
    let mut f: Vec<String> = row.split(',').map(String::from).collect();
    let k = f.len() - 1;
    f[k] = "12345".into();
    let err = merge(&f.join(","));
    assert!(
        err.contains("differs from the same run in another shard"),
        "{err}"
    );
    // a rate the grid does not hold
    f[0] = "0.77".into();
    let err = merge(&f.join(","));
    assert!(err.contains("is outside the sweep's grid"), "{err}");
    // NaN in a field
    let mut f: Vec<String> = row.split(',').map(String::from).collect();
    f[4] = "NaN".into();
    let err = merge(&f.join(","));
    assert!(err.contains("is not a finite number"), "{err}");
}

/// Resume checks the scenario's side files, not only its text: an edited
/// inventory is refused by name, and the manifest records its SHA-256.
#[test]
fn resume_refuses_an_edited_inventory() {
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let inv = dir.path().join("inv.json");
    std::fs::copy(root.join("tests/data/inventory_small.json"), &inv).unwrap();
    let text = read(&short_scenario(dir.path()));
    let (i, j) = (text.find("[humans]").unwrap(), text.find("[cav]").unwrap());
    let sc = dir.path().join("inv_ring.toml");
    std::fs::write(
        &sc,
        format!(
            "{}[humans]\ninventory = \"inv.json\"\nsafety = {{ decel = 6.0, leader_decel = 6.0, min_gap = 1.0 }}\n\n{}",
            &text[..i],
            &text[j..]
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    sweep(&sc, &out, &[]);
    let manifest = read(&out.join("sweep.json"));
    let want = cavsim::data::provenance::sha256_file(&inv).unwrap();
    assert!(
        want.starts_with("sha256:") && manifest.contains(&want),
        "{manifest}"
    );
    assert!(
        sweep(&sc, &out, &[]).contains("9 of 9 runs already present"),
        "an unchanged input resumes"
    );

    let mut bytes = std::fs::read(&inv).unwrap();
    bytes.extend_from_slice(b"\n");
    std::fs::write(&inv, bytes).unwrap();
    let o = sweep_output(&sc, &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("another version of the scenario's humans.inventory file"),
        "{err}"
    );
}
