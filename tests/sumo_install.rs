//! Without SUMO and without a way to install it, the SUMO tests fail with
//! the reason (they skip only with CAVSIM_SKIP_SUMO=1), and the command line
//! says what is missing. Run in child processes with a bare PATH, an empty
//! project sumo folder (CAVSIM_SUMO_DIR) and no Python.
#![cfg(unix)]

mod sumo_support;

use std::path::Path;
use std::process::Command;

/// A PATH holding only what install.sh needs before it looks for Python.
fn bare_env(cmd: &mut Command, dir: &Path) {
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    for tool in ["sh", "dirname"] {
        let found = ["/bin", "/usr/bin"]
            .iter()
            .map(|d| Path::new(d).join(tool))
            .find(|p| p.exists())
            .unwrap();
        let _ = std::os::unix::fs::symlink(found, bin.join(tool));
    }
    let sumo_dir = dir.join("sumo");
    std::fs::create_dir_all(&sumo_dir).unwrap();
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("sumo/install.sh"),
        sumo_dir.join("install.sh"),
    )
    .unwrap();
    cmd.env("PATH", &bin)
        .env("CAVSIM_SUMO_DIR", &sumo_dir)
        .env("PYTHON", "/nonexistent/python3")
        .env_remove("SUMO_BINARY")
        .env_remove("SUMO_HOME")
        .env_remove("CAVSIM_SKIP_SUMO");
}

/// Runs only as the child of `missing_sumo_fails_the_sumo_tests`.
#[test]
fn probe_harness() {
    if std::env::var("CAVSIM_HARNESS_PROBE").is_err() {
        return;
    }
    let _ = sumo_support::sumo();
}

#[test]
fn missing_sumo_fails_the_sumo_tests() {
    let dir = tempfile::tempdir().unwrap();
    let me = std::env::current_exe().unwrap();
    let run = |skip: bool| {
        let mut cmd = Command::new(&me);
        cmd.args([
            "probe_harness",
            "--exact",
            "--nocapture",
            "--test-threads=1",
        ]);
        bare_env(&mut cmd, dir.path());
        cmd.env("CAVSIM_HARNESS_PROBE", "1");
        if skip {
            cmd.env("CAVSIM_SKIP_SUMO", "1");
        }
        let out = cmd.output().unwrap();
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        (out.status.success(), text)
    };
    let (ok, text) = run(false);
    assert!(!ok, "the harness must fail without SUMO:\n{text}");
    assert!(
        text.contains("missing and could not be installed"),
        "{text}"
    );
    assert!(text.contains("cannot install SUMO"), "{text}");
    assert!(text.contains("CAVSIM_SKIP_SUMO=1"), "{text}");
    let (ok, text) = run(true);
    assert!(ok, "CAVSIM_SKIP_SUMO=1 skips:\n{text}");
    assert!(text.contains("skipping"), "{text}");
}

#[test]
fn command_line_names_the_missing_sumo() {
    let dir = tempfile::tempdir().unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_cavsim"));
    cmd.args(["sumo", "compare"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/idm_ring.toml"))
        .arg("--out")
        .arg(dir.path().join("out"));
    bare_env(&mut cmd, dir.path());
    let out = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("SUMO not found") && err.contains("install.sh"),
        "{err}"
    );
    assert!(!dir.path().join("out").exists(), "no output without SUMO");

    let mut cmd = Command::new(env!("CARGO_BIN_EXE_cavsim"));
    cmd.args(["sumo", "compare"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/idm_ring.toml"))
        .args(["--sumo", "/nonexistent/sumo"]);
    bare_env(&mut cmd, dir.path());
    let err = String::from_utf8_lossy(&cmd.output().unwrap().stderr).into_owned();
    assert!(
        err.contains("--sumo /nonexistent/sumo: no such file"),
        "{err}"
    );
}

/// A relative `--sumo` names the binary from where cavsim was started,
/// although SUMO's runs happen in the output folder.
#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn a_relative_sumo_path_is_resolved_before_the_run() {
    let Some(s) = sumo_support::sumo() else {
        return;
    };
    let home = s.sumo.parent().unwrap().parent().unwrap();
    let rel = Path::new(s.sumo.parent().unwrap().file_name().unwrap()).join("sumo");
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(["sumo", "compare"])
        .arg(sumo_support::scenario("idm_ring.toml"))
        .arg("--sumo")
        .arg(&rel)
        .arg("--out")
        .arg(dir.path().join("out"))
        .current_dir(home)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "--sumo {}: {err}", rel.display());
    assert!(dir.path().join("out/comparison.json").exists());
}
