//! `cavsim sumo bench`: coupled steps per second on IDM rings of N
//! vehicles (one CAV per 22), beside SUMO alone on the same ring (humans
//! only, no output) and beside SUMO's Python TraCI client running the same
//! loop (sumo/bench_traci.py).

use super::couple::{couple, CoupleOptions, CoupleOutput};
use super::files::{self, Driver, Options};
use super::locate::SumoInstall;
use super::process;
use super::traci::Client;
use super::xml;
use crate::model::Model;
use crate::scenario::Scenario;
use anyhow::{bail, Context};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Serialize)]
pub struct BenchRow {
    pub vehicles: usize,
    pub cavs: usize,
    pub edges: usize,
    pub steps: u64,
    pub repeats: usize,
    /// SUMO alone: its own `Duration` (load excluded) and the wall time.
    pub sumo_alone_steps_per_s: f64,
    pub sumo_alone_wall_s: f64,
    /// The coupled loop of `cavsim sumo couple` (medians over repeats).
    pub cavsim_steps_per_s: f64,
    /// The same with cavsim's own client (one message per step).
    pub cavsim_raw_steps_per_s: f64,
    pub python_steps_per_s: Option<f64>,
    /// Coupling cost per step beyond SUMO's own work (ms).
    pub cavsim_overhead_ms: f64,
    pub cavsim_raw_overhead_ms: f64,
    pub python_overhead_ms: Option<f64>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The benchmark ring: 230 m per 22 vehicles, IDM humans of idm_ring.toml.
pub fn bench_scenario(n: usize, steps: u64, cav: bool) -> String {
    let length = n as f64 * 230.0 / 22.0;
    let cavs = ((n as f64 / 22.0).round() as usize).max(1);
    let mut s = format!(
        "name = \"bench_{n}\"\nseed = 1\n[road]\ntype = \"ring\"\nlength = {length}\n\
         [time]\ndt = 0.1\nduration = {}\nwarmup = 0.0\n[vehicles]\ncount = {n}\nlength = 5.0\n\
         [initial]\nspacing = \"uniform\"\nspeed = \"equilibrium\"\nperturbation = {{ vehicle = 0, dx = 1.0 }}\n\
         [humans]\nmodel = \"idm\"\nparams = {{ v0 = 30.0, T = 1.0, a = 1.0, b = 1.5, s0 = 2.0, delta = 4.0 }}\n\
         [output]\nplots = false\n",
        steps as f64 * 0.1
    );
    if cav {
        s.push_str(&format!(
            "[cav]\ncount = {cavs}\ngains = {{ k1 = 0.05, k2 = 1.0, k3 = 0.5 }}\n"
        ));
    }
    s
}

fn sumo_duration(log: &Path) -> Option<f64> {
    let text = std::fs::read_to_string(log).ok()?;
    let after = text.split("Performance:").nth(1)?;
    let line = after
        .lines()
        .find(|l| l.trim_start().starts_with("Duration:"))?;
    let v = line
        .trim()
        .trim_start_matches("Duration:")
        .trim()
        .trim_end_matches('s');
    v.trim().parse::<f64>().ok()
}

/// The Python of sumo/.venv when present, else `python3`.
pub fn default_python() -> PathBuf {
    let p = super::locate::project_sumo_dir()
        .join(".venv")
        .join("bin")
        .join("python");
    if p.is_file() {
        p
    } else {
        PathBuf::from("python3")
    }
}

/// One ring size of the benchmark: its vehicles, steps, repeats and folder.
struct Case {
    n: usize,
    steps: u64,
    repeats: usize,
    dir: PathBuf,
}

pub fn bench(
    sumo: &SumoInstall,
    sizes: &[usize],
    steps: u64,
    repeats: usize,
    python: Option<&Path>,
    dir: &Path,
) -> anyhow::Result<Vec<BenchRow>> {
    let script = super::locate::project_sumo_dir().join("bench_traci.py");
    let mut rows = Vec::new();
    for &n in sizes {
        let case = Case {
            n,
            steps,
            repeats,
            dir: dir.join(format!("bench_{n}")),
        };
        std::fs::create_dir_all(&case.dir)?;
        let (alone, alone_wall) = sumo_alone(sumo, &case)?;
        let sc = Scenario::parse(
            &bench_scenario(n, steps, true),
            &case.dir.join("coupled.toml"),
        )?;
        let (ours, raw, last) = coupled(sumo, &sc, &case)?;
        let py = match python {
            Some(python) => python_traci(sumo, &sc, &last, python, &script, &case)?,
            None => Vec::new(),
        };
        let alone_sps = median(alone);
        let ours_sps = median(ours);
        let raw_sps = median(raw);
        let py_sps = (!py.is_empty()).then(|| median(py));
        let over = |sps: f64| 1000.0 * (1.0 / sps - 1.0 / alone_sps);
        rows.push(BenchRow {
            vehicles: n,
            cavs: last.run.cav_indices.len(),
            edges: last.layout.edges,
            steps,
            repeats,
            sumo_alone_steps_per_s: alone_sps,
            sumo_alone_wall_s: median(alone_wall),
            cavsim_steps_per_s: ours_sps,
            cavsim_raw_steps_per_s: raw_sps,
            python_steps_per_s: py_sps,
            cavsim_overhead_ms: over(ours_sps),
            cavsim_raw_overhead_ms: over(raw_sps),
            python_overhead_ms: py_sps.map(over),
        });
    }
    Ok(rows)
}

/// SUMO alone on the ring of humans, without output: steps per second by
/// its own `Duration` (load excluded), and the wall time, per repeat.
fn sumo_alone(sumo: &SumoInstall, case: &Case) -> anyhow::Result<(Vec<f64>, Vec<f64>)> {
    let (n, steps, d) = (case.n, case.steps, &case.dir);
    let sc = Scenario::parse(&bench_scenario(n, steps, false), &d.join("alone.toml"))?;
    let b = sc.build(1)?;
    let w = xml::write_inputs(
        &d.join("alone"),
        &sc.name,
        &b.sim,
        &vec![Driver::Sumo; n],
        &files::emergency_decels(&b.sim),
        sumo,
        &Options {
            end: steps as f64 * 0.1,
            fcd: false,
            emissions: false,
            precision: 8,
            seed: 1,
        },
    )?;
    let (mut alone, mut alone_wall) = (Vec::new(), Vec::new());
    for _ in 0..case.repeats {
        let t0 = Instant::now();
        process::run_plain(sumo, &w.cfg, Duration::from_secs(3600))?;
        alone_wall.push(t0.elapsed().as_secs_f64());
        let secs =
            sumo_duration(&w.dir.join("sumo.log")).context("no `Duration:` in SUMO's log")?;
        alone.push(steps as f64 / secs.max(1e-3));
    }
    Ok((alone, alone_wall))
}

/// The coupled loop of `cavsim sumo couple` with each TraCI client: steps
/// per second per repeat, and the last run (its files feed the Python run).
fn coupled(
    sumo: &SumoInstall,
    sc: &Scenario,
    case: &Case,
) -> anyhow::Result<(Vec<f64>, Vec<f64>, CoupleOutput)> {
    let d = &case.dir;
    let opt = CoupleOptions {
        sumo_compat: true,
        fcd: false,
        references: false,
        ..Default::default()
    };
    let mut ours = Vec::new();
    let mut raw = Vec::new();
    let mut last = None;
    for _ in 0..case.repeats {
        let r = couple(sc, &opt, sumo, &d.join("coupled"))?;
        ours.push(r.run.steps_per_second);
        last = Some(r);
        let opt_raw = CoupleOptions {
            client: Client::Raw,
            ..opt.clone()
        };
        raw.push(
            couple(sc, &opt_raw, sumo, &d.join("coupled_raw"))?
                .run
                .steps_per_second,
        );
    }
    Ok((ours, raw, last.unwrap()))
}

/// SUMO's Python TraCI client running the same loop on the coupled run's
/// files (sumo/bench_traci.py): steps per second per repeat.
fn python_traci(
    sumo: &SumoInstall,
    sc: &Scenario,
    last: &CoupleOutput,
    python: &Path,
    script: &Path,
    case: &Case,
) -> anyhow::Result<Vec<f64>> {
    let (n, steps, d) = (case.n, case.steps, &case.dir);
    let b = sc.build(1)?;
    let cavs = b.cav_indices.clone();
    let Model::Cav(c) = *b.sim.model(cavs[0]) else {
        bail!("bench scenario without a CAV")
    };
    let cfg = std::fs::canonicalize(&last.cfg)?;
    let spec = serde_json::json!({
        "sumo": sumo.sumo, "cfg": cfg,
        "sumo_home": sumo.home.clone().unwrap_or_default(),
        "n": n, "dt": 0.1, "length": last.layout.length, "edge_len": last.layout.edge_len,
        "phi": last.layout.phi, "k1": c.k1, "k2": c.k2, "k3": c.k3,
        "lambda2": c.lambda2, "lambda3": c.lambda3, "cavs": cavs, "steps": steps,
    });
    let spec_path = d.join("python_spec.json");
    crate::report::write_json(&spec_path, &spec)?;
    let spec_path = std::fs::canonicalize(&spec_path)?;
    let mut py = Vec::new();
    for _ in 0..case.repeats {
        let mut cmd = Command::new(python);
        cmd.arg(script).arg(&spec_path).current_dir(d);
        if let Some(h) = &sumo.home {
            cmd.env("SUMO_HOME", h);
        }
        let out = cmd
            .output()
            .with_context(|| format!("cannot run {}", python.display()))?;
        if !out.status.success() {
            bail!(
                "{} {} failed: {}",
                python.display(),
                script.display(),
                String::from_utf8_lossy(&out.stderr).trim()
            );
        }
        let line = String::from_utf8_lossy(&out.stdout);
        let j: serde_json::Value = serde_json::from_str(line.lines().last().unwrap_or(""))
            .with_context(|| format!("unexpected output of bench_traci.py: {line}"))?;
        let secs = j["loop_seconds"].as_f64().unwrap_or(f64::NAN);
        py.push(steps as f64 / secs);
    }
    Ok(py)
}
