//! A fitted driver's replayed dynamics (the calibration's own simulation)
//! against the same driver run by the engine through `cavsim run`, behind a
//! recorded leader given as a speed trace.

mod common;

use cavsim::calibrate::dynamics::{dynamics, replay};
use cavsim::data::PairTrace;
use cavsim::model::{Fvdm, Model};
use cavsim::sim::UpdateRule;
use cavsim::spectra::{self, Settings};
use std::process::Command;

const LAW: Fvdm = Fvdm {
    alpha: 1.2,
    beta: 1.0,
    v0: 12.0,
    m: 0.1,
    bf: 12.0,
    bc: 7.0,
};
const TAU: f64 = 0.65;

/// `(x, v)` of vehicles 0 and 1 at every step of a run's trajectories.csv.
fn read_run(path: &std::path::Path) -> [(Vec<f64>, Vec<f64>); 2] {
    let text = std::fs::read_to_string(path).unwrap();
    let mut out = [(vec![], vec![]), (vec![], vec![])];
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let id: usize = f[1].parse().unwrap();
        out[id].0.push(f[3].parse().unwrap());
        out[id].1.push(f[4].parse().unwrap());
    }
    out
}

#[test]
fn the_replayed_follower_is_the_engines_follower_behind_a_trace_leader() {
    let real = common::read_pairs("i80_pairs_extract.csv").swap_remove(0);
    let n = real.len();
    let tmp = tempfile::tempdir().unwrap();
    let mut lead = String::from("t,v\n");
    for (k, v) in real.v_leader.iter().enumerate() {
        lead += &format!("{:.1},{v}\n", k as f64 * 0.1);
    }
    std::fs::write(tmp.path().join("lead.csv"), lead).unwrap();
    let scenario = format!(
        r#"name = "replay"
[road]
type = "straight"
[time]
dt = 0.1
duration = {:.1}
[vehicles]
count = 1
[initial]
spacing = 14.0
speed = "equilibrium"
[leader]
profile = "trace"
file = "lead.csv"
[humans]
model = "fvdm"
tau = {TAU}
params = {{ alpha = {}, beta = {}, v0 = {}, m = {}, bf = {}, bc = {} }}
[output]
interval = 0.1
plots = false
"#,
        (n - 1) as f64 * 0.1,
        LAW.alpha,
        LAW.beta,
        LAW.v0,
        LAW.m,
        LAW.bf,
        LAW.bc
    );
    std::fs::write(tmp.path().join("s.toml"), scenario).unwrap();
    let out = tmp.path().join("run");
    let st = Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(["run", "s.toml", "--out", out.to_str().unwrap()])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let [(xl, vl), (xf, vf)] = read_run(&out.join("trajectories.csv"));
    assert_eq!(vf.len(), n);
    // the run as a pair: its leader, and its follower as the "measured" one
    let pair = PairTrace {
        pair_id: "run".into(),
        t: (0..n).map(|k| k as f64 * 0.1).collect(),
        x_follower: xf,
        v_follower: vf.clone(),
        a_follower: vec![0.0; n],
        x_leader: xl,
        v_leader: vl.clone(),
        a_leader: vec![0.0; n],
        leader_length: 4.5,
        ..real
    };
    let law = Model::Fvdm(LAW);
    let v = replay(&pair, &law, TAU, UpdateRule::Ballistic);
    let worst = v
        .iter()
        .zip(&vf)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    // the trajectories are printed to 1e-6; the follower really moves
    assert!(worst < 1e-4, "replay and engine differ by {worst} m/s");
    assert!(
        vf.iter().cloned().fold(0.0, f64::max) - vf.iter().cloned().fold(f64::INFINITY, f64::min)
            > 3.0
    );
    // so its band figures are the engine run's
    let s = Settings::default();
    let d = dynamics(&pair, &law, TAU, UpdateRule::Ballistic, &s)
        .unwrap()
        .unwrap();
    let seg = s.segments(0.1).unwrap();
    let engine = spectra::analyse(&vl, &vf, 0.1, &s, &seg).unwrap();
    let model = d.model.unwrap();
    for (m, e) in model.bands.iter().zip(&engine.bands) {
        assert!(
            (m.gain - e.gain).abs() < 1e-4 && (m.ratio - e.ratio).abs() < 1e-4,
            "{m:?} vs {e:?}"
        );
    }
    // and equal to the data's here, since the data are that same run
    assert_eq!(d.data, engine);
}
