//! The critical CAV penetration of a small ring, predicted by the linear
//! theory and simulated, both computed here (docs/verify.md, "Critical
//! penetration"):
//!
//! 1. `cavsim design` on the string-unstable test inventory
//!    (tests/data/inventory_small.json) gives the gains and `n*`; the
//!    prediction is `1 / (1 + n*)`.
//! 2. A ring of humans drawn from the same inventory, at the design's
//!    operating speed, with CAVs driving the designed gains under the
//!    design's `v*` assumption (a constant), is swept over the CAV share.
//! 3. `cavsim verify ring` reads the simulated critical share (mean speed
//!    std below a threshold) with its bootstrap interval.
//! 4. The two must agree within the tolerance stated at `tolerance rule`
//!    below; the test prints both and the intervals.
//!
//! Nothing about the figures is hard-coded: the threshold is a fraction of
//! the simulated human-only ring's speed std, the rates come from the
//! design's range, and the tolerance is the two discretisations (one CAV
//! of the ring, one human of `n*`).

use cavsim::inventory::Inventory;
use cavsim::sweep::{read_rows, METRICS};
use cavsim::verify::critical::predicted;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Vehicles on the ring: small, yet a CAV more or less moves the share by
/// only 1/40.
const VEHICLES: usize = 40;
/// The design's operating speed (m/s); every driver of the inventory has an
/// equilibrium there (tests/data/inventory_small.README.md).
const SPEED: f64 = 8.0;
/// Step (s). The ballistic step adds half a step to every delay
/// (results/design.md, section 1), which makes the ring measurably less
/// stable at dt = 0.05 (critical share about 0.22) than at 0.01 (about
/// 0.19); 0.025 divides every delay of the inventory (0.25-0.4 s) and adds
/// only 12.5 ms to them.
const DT: f64 = 0.025;
/// Seeds per rate: each seed draws its own humans and their order.
const SEEDS: usize = 12;
/// A ring counts as stabilised when its mean speed std over the seeds is
/// below this fraction of the human-only ring's (which jams).
const THRESHOLD_FRACTION: f64 = 0.1;

fn cavsim(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "cavsim {args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn out_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("cavsim_critical_ring_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The ring: `VEHICLES` humans drawn from `inventory` (CAVs replace some of
/// them in the sweep), its length the inventory's mean equilibrium headway
/// at `speed` times the vehicle count, so that the drawn humans start (and,
/// on average over draws, stay) at the design's operating point.
fn scenario(inventory: &Path, design: &Path, speed: f64, length: f64) -> String {
    format!(
        r#"# Written by tests/critical_ring.rs: the ring on which the critical CAV share
# of `cavsim design` (on the same inventory, at {speed} m/s) is simulated.
name = "critical_ring"
seed = 1

[road]
type = "ring"
# {VEHICLES} times the inventory's mean equilibrium headway at {speed} m/s
length = {length}

[time]
dt = {DT}
duration = 900.0
# 600 s for a growing wave to reach its amplitude or a damped one to die out
warmup = 600.0

[vehicles]
count = {VEHICLES}
length = 4.5

[initial]
# every vehicle at its own equilibrium headway for the design speed, rescaled
# to close the ring
spacing = "equilibrium"
speed = {speed}
# the disturbance: vehicle 1, a human at every rate (vehicle 0 is the first
# CAV), 0.5 m ahead, as in scenarios/sugiyama_ring.toml
perturbation = {{ vehicle = 1, dx = 0.5 }}

[humans]
inventory = "{inventory}"
# deterministic drivers (no noise). The safety rule is a cap that does not
# bind near the equilibrium, so it leaves the linear theory intact: when this
# test was written, every run of the sweep that stayed near equilibrium had
# the same speed std with the rule and without it, and the runs that jammed
# jammed in both. Without it the jammed rings (low shares) collide, and an
# overlapping run is no valid study of traffic.
safety = {{ decel = 6.0, leader_decel = 6.0, min_gap = 1.0 }}

[cav]
penetration = 0.0
placement = "uniform"
design = "{design}"
# the design's objective (`paper`, the default) takes v* as a given constant,
# the speed of the uniform flow (docs/stability.md, "Where v* comes from"):
# the analysed system is a CAV with v* fixed at the design speed
v_star = {{ source = "fixed", value = {speed} }}
safety = {{ decel = 6.0, leader_decel = 6.0, min_gap = 1.0 }}

[output]
trajectories = false
plots = false
"#,
        inventory = s(inventory),
        design = s(design),
    )
}

#[test]
fn the_predicted_critical_share_agrees_with_the_simulated_ring() {
    let start = std::time::Instant::now();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let inventory = root.join("tests/data/inventory_small.json");
    let dir = out_dir();

    // 1. The design. `--speed`: each human's gains at its equilibrium for the
    // operating speed, the uniform flow of the ring. `--draws 20
    // --percentile 50`: the ring draws fresh humans for every seed, so its
    // prediction is the n* of a typical draw; a single design draw scores the
    // one sequence it was optimised on (8 humans on this inventory, above the
    // 90th percentile of fresh draws, results/design.md). `--grid 20` keeps it
    // to seconds: the refinement then reaches the same k1 = 0 ridge.
    let design = dir.join("design.json");
    let speed_arg = SPEED.to_string();
    cavsim(&[
        "design",
        "--inventory",
        s(&inventory),
        "--speed",
        &speed_arg,
        "--draws",
        "20",
        "--percentile",
        "50",
        "--grid",
        "20",
        "--seed",
        "1",
        "--out",
        s(&design),
    ]);
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&design).unwrap()).unwrap();
    // the operating point and the v* assumption, from the design itself
    let speed = d["gain_source"]["speed"].as_f64().unwrap();
    assert_eq!(d["settings"]["hearing"]["v_star"], "constant", "{d}");
    let pred = predicted(&design).unwrap();
    let n_star = pred.score;

    // 2. The ring.
    let inv = Inventory::read(&inventory).unwrap();
    let headways: Vec<f64> = inv
        .entries
        .iter()
        .map(|e| {
            e.params
                .equilibrium_headway(speed, e.leader_length, speed)
                .expect("every driver has an equilibrium at the design speed")
        })
        .collect();
    let length = VEHICLES as f64 * headways.iter().sum::<f64>() / headways.len() as f64;
    let ring = dir.join("critical_ring.toml");
    std::fs::write(&ring, scenario(&inventory, &design, speed, length)).unwrap();
    cavsim(&["check", s(&ring)]);

    // 3. The sweep: every CAV count from none to the upper end of the
    // design's predicted range (the 10th percentile of n* over its draws),
    // so that each rate is a whole number of CAVs.
    let top = pred
        .rate_range_stable
        .map_or(0.5, |[_, hi]| hi)
        .max(pred.rate)
        .min(1.0);
    let m_max = ((top * VEHICLES as f64).ceil() as usize).clamp(2, VEHICLES);
    let rates: Vec<String> = (0..=m_max)
        .map(|m| (m as f64 / VEHICLES as f64).to_string())
        .collect();
    let sweep = dir.join("sweep");
    let seeds = SEEDS.to_string();
    cavsim(&[
        "sweep",
        s(&ring),
        "--penetration",
        &rates.join(","),
        "--seeds",
        &seeds,
        "--out",
        s(&sweep),
    ]);
    let rows = read_rows(&sweep.join("sweep.csv"), false).unwrap();
    assert_eq!(rows.len(), (m_max + 1) * SEEDS);
    let col = |name: &str| METRICS.iter().position(|m| *m == name).unwrap();
    let collided: Vec<String> = rows
        .iter()
        .filter(|r| r.values[col("collisions")].unwrap_or(0.0) > 0.0)
        .map(|r| format!("rate {} seed {}", r.rate, r.seed))
        .collect();
    assert!(collided.is_empty(), "runs with collisions: {collided:?}");
    let human_only: Vec<f64> = rows
        .iter()
        .filter(|r| r.rate == 0.0)
        .map(|r| r.values[col("speed_std")].unwrap())
        .collect();
    let human_std = human_only.iter().sum::<f64>() / human_only.len() as f64;
    let threshold = THRESHOLD_FRACTION * human_std;
    let threshold_arg = format!("{threshold:.4}");
    let verify = dir.join("verify_ring.json");
    let printed = cavsim(&[
        "verify",
        "ring",
        s(&sweep),
        "--design",
        s(&design),
        "--threshold",
        &threshold_arg,
        "--json",
        s(&verify),
    ]);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&verify).unwrap()).unwrap();
    let sim = &v["simulated"];
    let (estimate, lo, hi) = (
        sim["estimate"].as_f64(),
        sim["lo"].as_f64(),
        sim["hi"].as_f64(),
    );

    // 4. The tolerance rule. Simulated: the bootstrap interval widened by one
    // rate step (one CAV of the ring), since the crossing is interpolated
    // between whole CAV counts. Predicted: n* +- one human, since n* counts
    // whole humans (its fraction only ranks ties), i.e. the shares
    // 1 / (2 + n*) to 1 / n*. They agree when the two intervals overlap.
    let step = 1.0 / VEHICLES as f64;
    let pred_iv = [1.0 / (2.0 + n_star), (1.0 / n_star.max(1e-9)).min(1.0)];
    let per_rate: Vec<String> = (0..=m_max)
        .map(|m| {
            let r = m as f64 / VEHICLES as f64;
            let xs: Vec<f64> = rows
                .iter()
                .filter(|row| row.rate == r)
                .map(|row| row.values[col("speed_std")].unwrap())
                .collect();
            let stable = xs.iter().filter(|x| **x < threshold).count();
            format!(
                "{r:.3}: {:.3} m/s ({stable}/{} seeds below)",
                xs.iter().sum::<f64>() / xs.len() as f64,
                xs.len()
            )
        })
        .collect();
    eprintln!("{printed}");
    eprintln!(
        "design (k1, k2, k3) = ({:.3}, {:.3}, {:.3}) at {speed} m/s, v* fixed; ring of {VEHICLES} vehicles, {length:.1} m, dt {DT} s, {SEEDS} seeds",
        pred.gains[0], pred.gains[1], pred.gains[2]
    );
    eprintln!("mean speed std per CAV share:\n  {}", per_rate.join("\n  "));
    eprintln!(
        "threshold {threshold:.3} m/s = {THRESHOLD_FRACTION} x the human-only ring's {human_std:.3} m/s"
    );
    eprintln!(
        "predicted 1/(1+n*) = {:.3} (n* = {n_star:.2}; n* +- 1: [{:.3}, {:.3}]; draws' p90-p10: {:?})",
        pred.rate, pred_iv[0], pred_iv[1], pred.rate_range_stable
    );
    let f3 = |x: Option<f64>| x.map_or("none".to_string(), |x| format!("{x:.3}"));
    eprintln!(
        "simulated {} [{}, {}] (bootstrap over seeds), widened by one CAV ({step}) for the check",
        f3(estimate),
        f3(lo),
        f3(hi)
    );
    eprintln!("took {:.1} s", start.elapsed().as_secs_f64());

    assert!(
        human_only.iter().all(|x| *x > threshold),
        "the human-only ring must jam in every seed for there to be a critical share: {human_only:?}"
    );
    let (Some(lo), Some(hi)) = (lo, hi) else {
        panic!("the simulated ring does not reliably fall below {threshold} m/s: {sim}");
    };
    let sim_iv = [lo - step, hi + step];
    assert!(
        pred_iv[0] <= sim_iv[1] && sim_iv[0] <= pred_iv[1],
        "predicted share {:.3} (n* +- 1: [{:.3}, {:.3}]) and simulated {:.3} (widened: [{:.3}, {:.3}]) disagree",
        pred.rate,
        pred_iv[0],
        pred_iv[1],
        estimate.unwrap_or(f64::NAN),
        sim_iv[0],
        sim_iv[1]
    );
    let _ = std::fs::remove_dir_all(&dir);
}
