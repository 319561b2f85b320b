//! `cavsim smooth` and `cavsim pairs` end to end on the committed extracts.

use cavsim::data::read::detect_from_line;
use cavsim::data::{load_pairs, Format, PairOptions};
use std::path::Path;
use std::process::Command;

const US101: &str = "tests/data/ngsim/us101_0750_veh200plus.csv";
const I80: &str = "tests/data/ngsim/i80_pairs_a_head8.csv";

fn cavsim(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn smooth_prints_three_shares_and_draws() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.csv");
    let plots = dir.path().join("plots");
    let (ok, so, se) = cavsim(&[
        "smooth",
        US101,
        "--out",
        out.to_str().unwrap(),
        "--plots",
        plots.to_str().unwrap(),
        "--vehicle",
        "220",
    ]);
    assert!(ok, "{se}");
    assert!(
        so.contains("v_Acc column 9.74 %, from raw positions 16.25 %"),
        "{so}"
    );
    for f in [
        "speed_hist.svg",
        "accel_hist.svg",
        "vehicle_220_speed.svg",
        "vehicle_220_accel.svg",
    ] {
        let svg = std::fs::read_to_string(plots.join(f)).unwrap();
        assert!(svg.contains("<svg"), "{f}");
    }
    // The output is again a valid NGSIM CSV with the same rows.
    let (pairs_raw, _) = load_pairs(
        Path::new(US101),
        &PairOptions {
            min_frames: 300,
            ..PairOptions::default()
        },
    )
    .unwrap();
    let (pairs_sm, rep) = load_pairs(
        &out,
        &PairOptions {
            min_frames: 300,
            smoothing: None,
            ..PairOptions::default()
        },
    )
    .unwrap();
    assert_eq!(rep.format, Format::NgsimCsv);
    assert_eq!(rep.rows, 11012);
    // Pairing the smoothed file unsmoothed gives the pairs of smoothing the raw file
    // (up to the 3-decimal rounding in feet of the written file).
    assert_eq!(pairs_raw.len(), pairs_sm.len());
    for (a, b) in pairs_raw.iter().zip(&pairs_sm) {
        assert_eq!(
            (a.follower_id, a.leader_id, a.len()),
            (b.follower_id, b.leader_id, b.len())
        );
        for k in 0..a.len() {
            assert!((a.headway(k) - b.headway(k)).abs() < 1e-3);
            assert!((a.v_follower[k] - b.v_follower[k]).abs() < 1e-3);
        }
    }
    // Vehicle not in the file: a clear error.
    let (ok, _, se) = cavsim(&[
        "smooth",
        US101,
        "--out",
        out.to_str().unwrap(),
        "--plots",
        plots.to_str().unwrap(),
        "--vehicle",
        "9999",
    ]);
    assert!(!ok);
    assert!(se.contains("no vehicle 9999"), "{se}");
}

#[test]
fn pairs_lists_writes_and_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let list = dir.path().join("list.csv");
    let traces = dir.path().join("traces.csv");
    let (ok, so, se) = cavsim(&[
        "pairs",
        US101,
        "--min-frames",
        "300",
        "--out",
        list.to_str().unwrap(),
        "--traces",
        traces.to_str().unwrap(),
    ]);
    assert!(ok, "{se}");
    let (direct, _) = load_pairs(
        Path::new(US101),
        &PairOptions {
            min_frames: 300,
            ..PairOptions::default()
        },
    )
    .unwrap();
    let text = std::fs::read_to_string(&list).unwrap();
    assert_eq!(text.lines().count(), direct.len() + 1);
    assert!(text.starts_with(
        "pair_id,follower,leader,lane,first_frame,last_frame,frames,mean_headway_m,mean_speed_mps"
    ));
    assert!(so.contains(&format!("{} kept", direct.len())), "{so}");
    // The traces file is a pair file that load_pairs reads back.
    let (back, rep) = load_pairs(
        &traces,
        &PairOptions {
            min_frames: 1,
            ..PairOptions::default()
        },
    )
    .unwrap();
    assert_eq!(rep.format, Format::Pairs);
    assert_eq!(back.len(), direct.len());
    for (a, b) in direct.iter().zip(&back) {
        assert_eq!(a.pair_id, b.pair_id);
        assert_eq!(a.len(), b.len());
        assert!((a.leader_length - b.leader_length).abs() < 1e-5);
        for k in 0..a.len() {
            assert!((a.headway(k) - b.headway(k)).abs() < 1e-5);
            assert!((a.t[k] - b.t[k]).abs() < 1e-5);
        }
    }
    // Pair files: the pairs as given.
    let (ok, so, _) = cavsim(&["pairs", I80]);
    assert!(ok);
    assert!(so.contains("8 pairs found, 5 kept"), "{so}");
}

#[test]
fn detection_and_override() {
    assert_eq!(
        detect_from_line("Vehicle_ID,Frame_ID,Total_Frames"),
        Format::NgsimCsv
    );
    assert_eq!(
        detect_from_line("2,13,437,1118846980200,16.467"),
        Format::NgsimCsv
    );
    assert_eq!(
        detect_from_line("   2    13   437 1118846980200 16.467"),
        Format::NgsimTxt
    );
    assert_eq!(
        detect_from_line("pair_id,period,follower_id"),
        Format::Pairs
    );
    // Forcing a wrong format gives a clear error, not garbage.
    let (ok, _, se) = cavsim(&["pairs", US101, "--format", "ngsim-txt"]);
    assert!(!ok);
    assert!(
        se.contains("line 1: the header has 1 columns, the NGSIM format has 18"),
        "{se}"
    );
    let (ok, _, se) = cavsim(&["pairs", US101, "--format", "pairs"]);
    assert!(!ok);
    assert!(se.contains("the header has no column 'pair_id'"), "{se}");
    let (ok, _, se) = cavsim(&["smooth", I80]);
    assert!(!ok);
    assert!(se.contains("pair files are already smooth"), "{se}");
}
