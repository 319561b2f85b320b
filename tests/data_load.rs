//! `load_pairs` on the committed I-80 pair extract, checked against the
//! file's own `spacing` and `dv` columns read independently.

use cavsim::data::{load_pairs, Format, PairOptions};
use std::collections::HashMap;
use std::path::Path;

const PAIRS: &str = "tests/data/ngsim/i80_pairs_a_head8.csv";
const FT: f64 = 0.3048;

#[test]
fn pair_file_gives_long_pairs_in_si() {
    let (pairs, report) = load_pairs(Path::new(PAIRS), &PairOptions::default()).unwrap();
    assert_eq!(report.format, Format::Pairs);
    assert_eq!(report.rows, 5564);
    assert_eq!(report.pairs_found, 8);
    // 750, 842, 906, 651, 661 frames are >= 600.
    let lens: Vec<usize> = pairs.iter().map(|p| p.len()).collect();
    assert_eq!(lens, vec![750, 842, 906, 651, 661]);
    let p = &pairs[0];
    assert_eq!(p.pair_id, "0500pm-0515pm_f755_l751_00001");
    assert_eq!((p.follower_id, p.leader_id, p.lane), (755, 751, 3));
    assert!((p.dt - 0.1).abs() < 1e-12);
    assert!((p.t[0] - 134.4).abs() < 1e-9);
    assert!((p.leader_length - 13.9 * FT).abs() < 1e-12);
    assert!((p.x_follower[0] - 78.23662 * FT).abs() < 1e-9);

    // Independent truth: the file's spacing (net gap, ft) and dv (v_f - v_l).
    let mut rdr = csv::Reader::from_path(PAIRS).unwrap();
    let mut truth: HashMap<String, Vec<(f64, f64)>> = HashMap::new();
    for rec in rdr.records() {
        let rec = rec.unwrap();
        truth
            .entry(rec[0].to_string())
            .or_default()
            .push((rec[13].parse().unwrap(), rec[14].parse().unwrap()));
    }
    for p in &pairs {
        let t = &truth[&p.pair_id];
        assert_eq!(t.len(), p.len());
        for (k, &(spacing, dv)) in t.iter().enumerate() {
            // headway (front to front) = spacing + leader length
            assert!((p.headway(k) - (spacing * FT + p.leader_length)).abs() < 1e-4);
            // the paper's dv = v_leader - v_follower = -(file dv)
            assert!(((p.v_leader[k] - p.v_follower[k]) + dv * FT).abs() < 1e-4);
        }
    }
}

#[test]
fn min_frames_filters() {
    let opts = PairOptions {
        min_frames: 1,
        ..PairOptions::default()
    };
    let (pairs, report) = load_pairs(Path::new(PAIRS), &opts).unwrap();
    assert_eq!(pairs.len(), 8);
    assert_eq!(report.pairs_kept, 8);
}

#[test]
fn report_serializes() {
    let (_, report) = load_pairs(Path::new(PAIRS), &PairOptions::default()).unwrap();
    let v = serde_json::to_value(&report).unwrap();
    assert_eq!(v["format"], "pairs");
    assert_eq!(v["pairs_kept"], 5);
    assert_eq!(v["bad"]["total"], 0);
    assert_eq!(v["bad"]["duplicate"]["count"], 0);
}
