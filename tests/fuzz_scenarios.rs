//! Hostile scenario files: mutations of the shipped scenarios (a number set
//! to 0, -1, NaN, an infinity or a huge value; a value of the wrong type; a
//! section removed), drawn from a fixed seed. `cavsim check` and a short
//! `cavsim run` of each must end cleanly: no panic, no hang past the time
//! limit, and, when the run succeeds, finite measures in `summary.json`.
//! README, "Testing": what the fuzz covers.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use toml::Value;

const MUTATIONS: usize = 300;
const SEED: u64 = 15;
/// Wall time one `check` or `run` may take.
const LIMIT: Duration = Duration::from_secs(20);
/// Longest simulated time kept from a shipped scenario (s), so that the
/// unmutated runs stay short.
const MAX_DURATION: f64 = 60.0;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped scenarios cavsim runs by itself (SUMO's are run too: their
/// humans are cavsim laws), shortened, with side files made absolute.
fn bases() -> Vec<(String, Value)> {
    let dir = root().join("scenarios");
    let mut out = Vec::new();
    let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
    names.sort_by_key(|e| e.path());
    for e in names {
        let p = e.path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let mut v: Value = std::fs::read_to_string(&p).unwrap().parse().unwrap();
        absolute_paths(&mut v, &dir);
        if let Some(t) = v.get_mut("time").and_then(|t| t.as_table_mut()) {
            let d = t.get("duration").and_then(Value::as_float).unwrap_or(0.0);
            if d > MAX_DURATION {
                t.insert("duration".into(), Value::Float(MAX_DURATION));
                t.insert("warmup".into(), Value::Float(MAX_DURATION / 2.0));
            }
        }
        out.push((p.file_stem().unwrap().to_string_lossy().into_owned(), v));
    }
    out
}

/// Side-file references (`inventory`, `design`, `file`) resolved against
/// the scenarios folder, so that a mutation written elsewhere finds them.
fn absolute_paths(v: &mut Value, dir: &Path) {
    if let Value::Table(t) = v {
        for (k, x) in t.iter_mut() {
            match x {
                Value::String(s) if ["inventory", "design", "file"].contains(&k.as_str()) => {
                    *s = dir.join(&*s).display().to_string();
                }
                _ => absolute_paths(x, dir),
            }
        }
    }
}

/// Paths of every number in `v`, as key lists.
fn numbers(v: &Value, at: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Table(t) => {
            for (k, x) in t {
                at.push(k.clone());
                numbers(x, at, out);
                at.pop();
            }
        }
        Value::Integer(_) | Value::Float(_) => out.push(at.clone()),
        _ => {}
    }
}

fn get_mut<'a>(v: &'a mut Value, path: &[String]) -> &'a mut Value {
    path.iter().fold(v, |v, k| v.get_mut(k).unwrap())
}

/// One mutation of `base`, and what it did (for the failure message).
fn mutate(base: &Value, rng: &mut ChaCha8Rng) -> (Value, String) {
    let mut v = base.clone();
    let mut paths = Vec::new();
    numbers(&v, &mut Vec::new(), &mut paths);
    let kind = rng.random_range(0..10);
    if kind == 9 || paths.is_empty() {
        // a section removed
        let keys: Vec<String> = v.as_table().unwrap().keys().cloned().collect();
        let k = &keys[rng.random_range(0..keys.len())];
        v.as_table_mut().unwrap().remove(k);
        return (v, format!("removed `{k}`"));
    }
    let path = &paths[rng.random_range(0..paths.len())];
    let slot = get_mut(&mut v, path);
    let new = match (kind, &*slot) {
        (8, _) => Value::String("x".into()),
        (_, Value::Integer(_)) => {
            Value::Integer([0, -1, 1 << 40, i64::MAX][rng.random_range(0..4)])
        }
        _ => Value::Float(
            [
                0.0,
                -1.0,
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                1e12,
                1e300,
                1e-300,
            ][rng.random_range(0..8)],
        ),
    };
    let what = format!("{} = {new}", path.join("."));
    *slot = new;
    (v, what)
}

/// Run `cavsim args`, killed past `LIMIT`: `(exit code, stderr)`, or an
/// error saying what went wrong.
fn cavsim(args: &[&str]) -> Result<(Option<i32>, String), String> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
            if err.contains("panicked") {
                return Err(format!("panicked: {err}"));
            }
            return Ok((status.code(), err));
        }
        if t0.elapsed() > LIMIT {
            child.kill().unwrap();
            child.wait().unwrap();
            return Err(format!("still running after {LIMIT:?}"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A successful run's measures must be numbers (JSON has no NaN: serde
/// writes a non-finite float as null).
fn check_summary(dir: &Path) -> Result<(), String> {
    let text = std::fs::read_to_string(dir.join("summary.json"))
        .map_err(|e| format!("exit 0 without summary.json: {e}"))?;
    let s: serde_json::Value = serde_json::from_str(&text).unwrap();
    for k in [
        "mean_speed",
        "speed_std",
        "min_speed",
        "max_speed",
        "flow_veh_h",
    ] {
        if !s[k].as_f64().is_some_and(f64::is_finite) {
            return Err(format!("exit 0 with {k} = {}", s[k]));
        }
    }
    Ok(())
}

/// One mutated file through `check` and `run`.
fn try_one(path: &Path, out: &Path) -> Result<(), String> {
    let p = path.to_str().unwrap();
    let (check, err) = cavsim(&["check", p])?;
    let (run, run_err) = cavsim(&["run", p, "--out", out.to_str().unwrap()])?;
    if check != Some(0) && !err.contains("error") {
        return Err(format!("check failed without an error message: {err}"));
    }
    match run {
        Some(0) => check_summary(out),
        Some(_) if run_err.contains("error") => Ok(()),
        code => Err(format!(
            "run ended with {code:?} and no error message: {run_err}"
        )),
    }
}

#[test]
fn mutated_scenarios_end_cleanly() {
    let bases = bases();
    assert!(bases.len() >= 10, "{} shipped scenarios", bases.len());
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let mut failures = Vec::new();
    for k in 0..MUTATIONS {
        let (name, base) = &bases[k % bases.len()];
        let (v, what) = mutate(base, &mut rng);
        let path = dir.path().join(format!("m{k}.toml"));
        std::fs::write(&path, toml::to_string(&v).unwrap()).unwrap();
        let out = dir.path().join(format!("out{k}"));
        if let Err(e) = try_one(&path, &out) {
            let first = e.lines().take(3).collect::<Vec<_>>().join(" | ");
            failures.push(format!("{name}: {what}: {first}"));
        }
        let _ = std::fs::remove_dir_all(&out);
    }
    assert!(
        failures.is_empty(),
        "{} of {MUTATIONS} mutations:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
