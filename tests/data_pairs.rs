//! Pair extraction on a hand-built NGSIM file with a missing frame, lane
//! changes, a change of leader and a leader with a gap.

use cavsim::data::{load_pairs, PairOptions};
use std::fmt::Write as _;
use std::path::Path;

const FT: f64 = 0.3048;

/// One 18-column CSV row; positions in feet, 10 ft/s for everyone.
fn row(out: &mut String, veh: i64, frame: i64, lane: i64, pre: i64, y0: f64) {
    let y = y0 + 1.0 * (frame - 100) as f64; // 10 ft/s at 0.1 s frames
    let _ = writeln!(
        out,
        "{veh},{frame},31,{},5.0,{y:.3},0,0,15.0,6.0,2,10.000,0.000,{lane},{pre},0,0,0",
        1_118_846_980_000 + frame * 100
    );
}

fn hand_built() -> String {
    let mut s = String::from(
        "Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,v_Length,v_Width,v_Class,v_Vel,v_Acc,Lane_ID,Preceding,Following,Space_Headway,Time_Headway\n",
    );
    for f in 100..=130 {
        row(&mut s, 1, f, 2, 0, 200.0); // leader in lane 2
        row(&mut s, 3, f, 3, 0, 250.0); // leader in lane 3
    }
    for f in 100..=130 {
        match f {
            100..=110 => row(&mut s, 2, f, 2, 1, 150.0), // run A: 11 frames
            111 => {}                                    // missing frame
            112..=120 => row(&mut s, 2, f, 2, 1, 150.0), // run B: 9 frames
            121..=125 => row(&mut s, 2, f, 3, 3, 150.0), // lane change: run C behind 3
            _ => row(&mut s, 2, f, 2, 1, 150.0),         // back in lane 2: run D
        }
    }
    // Vehicle 6 misses frame 115: its follower 5's run breaks there.
    for f in 100..=130 {
        row(&mut s, 5, f, 4, 6, 100.0);
        if f != 115 {
            row(&mut s, 6, f, 4, 0, 180.0);
        }
    }
    // Vehicle 7 names a leader in another lane: never a pair.
    for f in 100..=105 {
        row(&mut s, 7, f, 5, 1, 50.0);
    }
    s
}

#[test]
fn finds_exactly_the_expected_runs() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hand.csv");
    std::fs::write(&path, hand_built()).unwrap();
    let opts = PairOptions {
        min_frames: 1,
        smoothing: None,
        ..PairOptions::default()
    };
    let (pairs, report) = load_pairs(&path, &opts).unwrap();
    let got: Vec<(i64, i64, i64, i64, usize)> = pairs
        .iter()
        .map(|p| (p.follower_id, p.leader_id, p.lane, p.first_frame, p.len()))
        .collect();
    let mut got_sorted = got.clone();
    got_sorted.sort();
    assert_eq!(
        got_sorted,
        vec![
            (2, 1, 2, 100, 11),
            (2, 1, 2, 112, 9),
            (2, 1, 2, 126, 5),
            (2, 3, 3, 121, 5),
            (5, 6, 4, 100, 15),
            (5, 6, 4, 116, 15),
        ]
    );
    assert_eq!(report.pairs_found, 6);
    // Positions in metres, front bumpers: headway includes the leader length.
    let b = pairs.iter().find(|p| p.first_frame == 112).unwrap();
    assert!((b.headway(0) - 50.0 * FT).abs() < 1e-9);
    assert!((b.leader_length - 15.0 * FT).abs() < 1e-12);
    assert!((b.v_follower[3] - 10.0 * FT).abs() < 1e-12);
    assert!((b.t[0] - 11.2).abs() < 1e-9);
    for p in &pairs {
        for k in 1..p.len() {
            assert!((p.t[k] - p.t[k - 1] - 0.1).abs() < 1e-9);
        }
    }

    // min_frames drops the short runs; smoothing does not change them.
    let opts = PairOptions {
        min_frames: 10,
        ..PairOptions::default()
    };
    let (pairs, _) = load_pairs(&path, &opts).unwrap();
    let mut got: Vec<(i64, i64, usize)> = pairs
        .iter()
        .map(|p| (p.follower_id, p.first_frame, p.len()))
        .collect();
    got.sort();
    assert_eq!(got, vec![(2, 100, 11), (5, 100, 15), (5, 116, 15)]);
    // Constant speed: smoothing leaves positions and speeds as they were.
    for p in &pairs {
        for k in 0..p.len() {
            assert!((p.v_follower[k] - 10.0 * FT).abs() < 1e-9);
            assert!(p.a_leader[k].abs() < 1e-7);
        }
    }
}

#[test]
fn us101_extract_pairs_by_preceding_and_lane() {
    let opts = PairOptions {
        min_frames: 300,
        ..PairOptions::default()
    };
    let (pairs, report) = load_pairs(
        Path::new("tests/data/ngsim/us101_0750_veh200plus.csv"),
        &opts,
    )
    .unwrap();
    assert!(report.smoothed);
    assert_eq!(report.vehicles, 24);
    assert!(!pairs.is_empty());
    for p in &pairs {
        assert!(p.len() >= 300);
        for k in 0..p.len() {
            // Front-to-front headway exceeds the leader's length: no overlap.
            assert!(p.headway(k) > p.leader_length, "{} at {k}", p.pair_id);
        }
    }
}

#[test]
fn raw_headway_equals_the_files_space_headway() {
    // Independent truth: the file's Space_Headway (ft, front to front) of
    // the follower at each frame, read with the csv crate.
    let path = "tests/data/ngsim/us101_0750_veh200plus.csv";
    let mut rdr = csv::Reader::from_path(path).unwrap();
    let mut sh = std::collections::HashMap::new();
    for r in rdr.records() {
        let r = r.unwrap();
        let key: (i64, i64) = (r[0].parse().unwrap(), r[1].parse().unwrap());
        sh.insert(key, r[16].parse::<f64>().unwrap());
    }
    let opts = PairOptions {
        min_frames: 1,
        smoothing: None,
        ..PairOptions::default()
    };
    let (pairs, _) = load_pairs(Path::new(path), &opts).unwrap();
    let mut n = 0;
    for p in &pairs {
        for k in 0..p.len() {
            let s = sh[&(p.follower_id, p.first_frame + k as i64)];
            assert!(
                (p.headway(k) - s * FT).abs() < 0.006 * FT,
                "{} {k}",
                p.pair_id
            );
            n += 1;
        }
    }
    assert!(n > 8000, "{n}");
}
