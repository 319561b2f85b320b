//! Writes that fail part-way (a full disk, a file-size limit): the error
//! names the file, the exit is non-zero without a panic, and the output
//! folder is left without a partial set of files. A file-size limit
//! (RLIMIT_FSIZE, with SIGXFSZ ignored) stands in for a full disk: both
//! fail a write in the middle of an output.
#![cfg(target_os = "linux")]

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// cavsim with files limited to `bytes`.
fn limited(bytes: u64, args: &[&str], out: &Path) -> (bool, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cavsim"));
    c.args(args).arg("--out").arg(out);
    unsafe {
        c.pre_exec(move || {
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            let lim = libc::rlimit {
                rlim_cur: bytes,
                rlim_max: bytes,
            };
            libc::setrlimit(libc::RLIMIT_FSIZE, &lim);
            Ok(())
        });
    }
    let o = c.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!err.contains("panicked"), "{err}");
    (o.status.success(), err)
}

fn files_in(d: &Path) -> Vec<String> {
    let mut v = Vec::new();
    if let Ok(rd) = std::fs::read_dir(d) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                v.extend(files_in(&p));
            } else {
                v.push(p.display().to_string());
            }
        }
    }
    v.sort();
    v
}

/// Every limit either lets the whole set through or fails and leaves none,
/// naming the file it could not write; the smallest limits must fail.
fn all_or_nothing(args: &[&str], limits: &[u64]) {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full");
    let (ok, err) = limited(u64::MAX / 2, args, &full);
    assert!(ok, "{err}");
    let want = files_in(&full).len();
    let mut failed = 0;
    for &lim in limits {
        let out = dir.path().join(format!("lim{lim}"));
        let (ok, err) = limited(lim, args, &out);
        let got = files_in(&out);
        if ok {
            assert_eq!(got.len(), want, "limit {lim}: {got:?}");
            continue;
        }
        failed += 1;
        assert!(
            err.contains("cannot write") && err.contains(&out.display().to_string()),
            "limit {lim}: the error names the file: {err}"
        );
        assert!(
            got.is_empty(),
            "limit {lim}: a partial set was left: {got:?}"
        );
    }
    assert!(failed > 0, "no limit made {args:?} fail");
}

#[test]
fn a_run_that_cannot_write_leaves_no_partial_set() {
    let sc = repo().join("scenarios/sugiyama_ring.toml");
    let sc = sc.to_str().unwrap();
    all_or_nothing(&["run", sc], &[1_000, 20_000, 200_000, 2_000_000]);
}

#[test]
fn spectra_that_cannot_write_leave_no_partial_set() {
    let p = repo().join("tests/data/calibrate/i80_pairs_extract.csv");
    let p = p.to_str().unwrap();
    all_or_nothing(&["spectra", p], &[1_000, 4_000, 30_000, 100_000]);
}

#[test]
fn a_run_in_fcd_or_parquet_that_cannot_write_leaves_no_partial_set() {
    let sc = repo().join("scenarios/sugiyama_ring.toml");
    let sc = sc.to_str().unwrap();
    // the FCD file is streamed: limits below and within its size
    all_or_nothing(
        &["run", sc, "--format", "fcd"],
        &[1_000, 200_000, 2_000_000],
    );
    if cfg!(feature = "parquet") {
        all_or_nothing(
            &["run", sc, "--format", "parquet"],
            &[1_000, 100_000, 1_000_000],
        );
    }
}
