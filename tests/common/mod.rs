//! Shared helpers of the calibration tests.
#![allow(dead_code)]

use cavsim::data::PairTrace;
use std::path::PathBuf;

const FT: f64 = 0.3048;

pub fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/calibrate")
        .join(name)
}

/// A minimal reader of the I-80 pair CSV (feet), for test inputs only.
pub fn read_pairs(name: &str) -> Vec<PairTrace> {
    let mut rd = csv::Reader::from_path(data(name)).unwrap();
    let hdr = rd.headers().unwrap().clone();
    let col = |n: &str| hdr.iter().position(|h| h == n).unwrap();
    let (id, fo, le, la, t) = (
        col("pair_id"),
        col("follower_id"),
        col("leader_id"),
        col("lane_id"),
        col("t"),
    );
    let c = [
        col("x_follower"),
        col("v_follower"),
        col("a_follower"),
        col("x_leader"),
        col("v_leader"),
        col("a_leader"),
    ];
    let ll = col("leader_length");
    let mut out: Vec<PairTrace> = Vec::new();
    for r in rd.records() {
        let r = r.unwrap();
        let f = |i: usize| r[i].trim().parse::<f64>().unwrap();
        if out.last().map(|p| p.pair_id != r[id]).unwrap_or(true) {
            out.push(PairTrace {
                pair_id: r[id].to_string(),
                follower_id: f(fo) as i64,
                leader_id: f(le) as i64,
                lane: f(la) as i64,
                first_frame: (f(t) / 0.1).round() as i64,
                dt: 0.1,
                t: vec![],
                x_follower: vec![],
                v_follower: vec![],
                a_follower: vec![],
                x_leader: vec![],
                v_leader: vec![],
                a_leader: vec![],
                leader_length: f(ll) * FT,
            });
        }
        let p = out.last_mut().unwrap();
        p.t.push(f(t));
        p.x_follower.push(f(c[0]) * FT);
        p.v_follower.push(f(c[1]) * FT);
        p.a_follower.push(f(c[2]) * FT);
        p.x_leader.push(f(c[3]) * FT);
        p.v_leader.push(f(c[4]) * FT);
        p.a_leader.push(f(c[5]) * FT);
    }
    out
}
