//! Shared by the SUMO tests: find SUMO or install it (sumo/install.sh,
//! serialised by its lock file; once per test binary). A missing SUMO that
//! cannot be installed FAILS the test; only CAVSIM_SKIP_SUMO=1 skips.

#![allow(dead_code)]

use cavsim::sumo::locate::{self, SumoInstall};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

pub fn sumo() -> Option<SumoInstall> {
    if std::env::var("CAVSIM_SKIP_SUMO").as_deref() == Ok("1") {
        eprintln!("CAVSIM_SKIP_SUMO=1: skipping a test that needs SUMO");
        return None;
    }
    static FOUND: OnceLock<Result<SumoInstall, String>> = OnceLock::new();
    let found = FOUND.get_or_init(|| {
        let r = locate::find_or_install(None).map_err(|e| format!("{e:#}"));
        // which SUMO the tests ran against ($SUMO_BINARY selects another)
        if let Ok(s) = &r {
            eprintln!("SUMO tests use {}", s.describe());
        }
        r
    });
    match found {
        Ok(s) => Some(s.clone()),
        Err(e) => panic!(
            "this test needs SUMO, which is missing and could not be installed: {e}\n\
             (set CAVSIM_SKIP_SUMO=1 to skip the SUMO tests)"
        ),
    }
}

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn scenario(name: &str) -> PathBuf {
    repo().join("scenarios").join(name)
}

/// A scenario from text, written to `dir` (for variants of the shipped ones).
pub fn scenario_variant(dir: &Path, from: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(scenario(from)).unwrap();
    let p = dir.join(from);
    std::fs::write(&p, edit(text)).unwrap();
    p
}

/// A straight platoon of 10 IDM drivers behind a head that brakes at
/// 2 m/s^2 for 3 s at t = 20 s and recovers in 5 s; `extra` is appended.
pub fn straight_idm(dir: &Path, extra: &str) -> PathBuf {
    straight_platoon(
        dir,
        "straight_idm",
        r#"model = "idm"
params = { v0 = 30.0, T = 1.0, a = 1.0, b = 1.5, s0 = 2.0, delta = 4.0 }"#,
        r#"profile = "brake"
speed = 10.0
decel = 2.0
start = 20.0
duration = 3.0
recovery = 5.0"#,
        extra,
    )
}

/// A straight platoon of 10 cars of 5 m at equilibrium, 120 s at dt = 0.1 s,
/// with the given `[humans]` and `[leader]` tables; `extra` is appended.
pub fn straight_platoon(
    dir: &Path,
    name: &str,
    humans: &str,
    leader: &str,
    extra: &str,
) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    let text = format!(
        r#"name = "{name}"
seed = 1
[road]
type = "straight"
[time]
dt = 0.1
duration = 120.0
[vehicles]
count = 10
length = 5.0
[initial]
spacing = "equilibrium"
[humans]
{humans}
[leader]
{leader}
{extra}"#
    );
    std::fs::write(&p, text).unwrap();
    p
}
