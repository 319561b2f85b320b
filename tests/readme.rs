//! The README's quick start and whole pass work as written: each command of
//! the two marked blocks runs in a fresh folder (on the extracts in
//! tests/data standing in for the full NGSIM files), computes, and writes
//! the file its `# -> PATH` comment names, under `out/`; none writes into
//! the committed `results/`.

mod sumo_support;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The lines of the first `sh` block after `marker`.
fn block(readme: &str, marker: &str) -> Vec<String> {
    let at = readme
        .find(marker)
        .unwrap_or_else(|| panic!("README has no {marker}"));
    let rest = &readme[at..];
    let start = rest.find("```sh\n").unwrap() + 6;
    let end = start + rest[start..].find("```").unwrap();
    rest[start..end].lines().map(str::to_string).collect()
}

/// Size and modification time of every file under `dir`.
fn snapshot(dir: &Path, into: &mut BTreeMap<PathBuf, (u64, std::time::SystemTime)>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        let m = std::fs::metadata(&p).unwrap();
        if m.is_dir() {
            snapshot(&p, into);
        } else {
            into.insert(p, (m.len(), m.modified().unwrap()));
        }
    }
}

/// The command of a README line, with the path its comment promises.
fn parse(line: &str, data: &Path) -> Option<(Vec<String>, String)> {
    let line = line.trim();
    if line.is_empty() || line.starts_with('#') || line.starts_with("D=") {
        return None;
    }
    let (cmd, promise) = line
        .split_once("# -> ")
        .expect("every command names its output");
    let cmd = cmd.replace("$D", &data.display().to_string());
    let cmd = cmd.replacen("cargo run --release --", "cavsim", 1);
    let words: Vec<String> = cmd.split_whitespace().map(str::to_string).collect();
    assert_eq!(words[0], "cavsim", "{line}");
    Some((words[1..].to_vec(), promise.trim().to_string()))
}

fn stand_in_data(dir: &Path) -> PathBuf {
    let d = dir.join("ngsim");
    std::fs::create_dir_all(&d).unwrap();
    let t = repo().join("tests/data");
    for (name, file) in [
        (
            "us101_0750-0805_raw_head.csv",
            "ngsim/us101_0750_veh200plus.csv",
        ),
        ("i80_pairs_a.csv", "ngsim/i80_pairs_a_head8.csv"),
        ("i80_pairs_b.csv", "calibrate/i80_pairs_extract.csv"),
    ] {
        std::os::unix::fs::symlink(t.join(file), d.join(name)).unwrap();
    }
    d
}

#[test]
#[cfg(unix)]
fn the_readme_commands_compute_and_write_where_it_says() {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let mut lines = block(&readme, "<!-- quick-start -->");
    lines.extend(block(&readme, "<!-- whole-pass -->"));
    let dir = tempfile::tempdir().unwrap();
    let data = stand_in_data(dir.path());
    let work = dir.path().join("clone");
    std::fs::create_dir_all(&work).unwrap();
    // the shipped scenarios and the reference results they read, as in a clone
    for d in ["scenarios", "results"] {
        std::os::unix::fs::symlink(repo().join(d), work.join(d)).unwrap();
    }
    let mut before = BTreeMap::new();
    snapshot(&repo().join("results"), &mut before);
    let skip_sumo = std::env::var("CAVSIM_SKIP_SUMO").as_deref() == Ok("1");
    let mut ran = 0;
    for line in &lines {
        let Some((args, promise)) = parse(line, &data) else {
            continue;
        };
        if args[0] == "sumo" && (skip_sumo || sumo_support::sumo().is_none()) {
            eprintln!("CAVSIM_SKIP_SUMO=1: not running `{line}`");
            continue;
        }
        let out = work.join(&promise);
        assert!(!out.exists(), "{promise} exists before `{line}`");
        let o = Command::new(env!("CARGO_BIN_EXE_cavsim"))
            .args(&args)
            .current_dir(&work)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "`{line}` failed:\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(promise.starts_with("out/"), "{line}");
        assert!(out.is_file(), "`{line}` did not write {promise}");
        ran += 1;
    }
    assert!(ran >= 7, "only {ran} commands found in the README blocks");
    let mut after = BTreeMap::new();
    snapshot(&repo().join("results"), &mut after);
    assert!(before == after, "a README command wrote into results/");
}
