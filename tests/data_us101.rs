//! The raw US-101 extract: noise statistics, smoothing, output round trip
//! and the .txt reader.

use cavsim::data::ngsim::{read_trajectories, COLUMNS};
use cavsim::data::smooth::{smooth_all, write_trajectories};
use cavsim::data::{Format, Sema};
use std::path::Path;

const US101: &str = "tests/data/ngsim/us101_0750_veh200plus.csv";
const FT: f64 = 0.3048;

/// The v_Acc column (ft/s^2) read with the csv crate, not our reader.
fn v_acc_column() -> Vec<f64> {
    let mut rdr = csv::Reader::from_path(US101).unwrap();
    let h = rdr.headers().unwrap().clone();
    let col = h.iter().position(|c| c == "v_Acc").unwrap();
    rdr.records()
        .map(|r| r.unwrap()[col].trim().parse::<f64>().unwrap())
        .collect()
}

#[test]
fn raw_share_matches_the_file_and_smoothing_removes_it() {
    let truth = v_acc_column();
    let limit_ft = 3.0 / FT; // 9.843 ft/s^2
    let want = truth.iter().filter(|a| a.abs() > limit_ft).count() as f64 / truth.len() as f64;

    let mut rr = read_trajectories(Path::new(US101), Format::Auto, false, &|_| true).unwrap();
    assert_eq!(rr.format, Format::NgsimCsv);
    assert_eq!(rr.rows, truth.len());
    let samples = smooth_all(&mut rr.trajectories, &Sema::default(), 0.1);
    let sh = samples.shares(3.0);
    assert_eq!(sh.rows, truth.len());
    assert!((sh.column - want).abs() < 1e-12, "{} vs {want}", sh.column);
    // The raw data are noisy (the paper: over 11 % for the whole period).
    assert!(sh.column > 0.05, "{}", sh.column);
    assert!(sh.from_positions > sh.column);
    assert!(sh.smoothed < 0.01, "smoothed share {}", sh.smoothed);
}

#[test]
fn smoothed_file_keeps_format_columns_and_units() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("smoothed.csv");
    let mut rr = read_trajectories(Path::new(US101), Format::Auto, false, &|_| true).unwrap();
    smooth_all(&mut rr.trajectories, &Sema::default(), 0.1);
    write_trajectories(&out, &rr.trajectories, Format::NgsimCsv).unwrap();

    let mut a = csv::Reader::from_path(US101).unwrap();
    let mut b = csv::Reader::from_path(&out).unwrap();
    assert_eq!(a.headers().unwrap(), b.headers().unwrap());
    assert_eq!(b.headers().unwrap().len(), COLUMNS.len());
    let smoothed: Vec<_> = rr.trajectories.iter().flat_map(|t| t.rows.iter()).collect();
    let mut n = 0;
    for ((ra, rb), s) in a.records().zip(b.records()).zip(&smoothed) {
        let (ra, rb) = (ra.unwrap(), rb.unwrap());
        for c in 0..18 {
            let (x, y): (f64, f64) = (ra[c].parse().unwrap(), rb[c].parse().unwrap());
            match COLUMNS[c] {
                // Smoothed columns, written back in feet.
                "Local_Y" => assert!((y * FT - s.local_y).abs() < 1e-3),
                "v_Vel" => assert!((y * FT - s.v).abs() < 1e-3),
                "v_Acc" => assert!((y * FT - s.a).abs() < 1e-3),
                _ => assert!((x - y).abs() < 1e-6, "column {}: {x} vs {y}", COLUMNS[c]),
            }
        }
        n += 1;
    }
    assert_eq!(n, smoothed.len());
    // Smoothed positions stay within the raw noise of the raw ones (feet).
    let raw = read_trajectories(Path::new(US101), Format::Auto, false, &|_| true).unwrap();
    let back = read_trajectories(&out, Format::Auto, false, &|_| true).unwrap();
    for (r, s) in raw.trajectories.iter().zip(&back.trajectories) {
        for (p, q) in r.rows.iter().zip(&s.rows) {
            assert!((p.local_y - q.local_y).abs() < 3.0, "{p:?} vs {q:?}");
        }
    }
}

#[test]
fn txt_format_reads_like_csv() {
    let dir = tempfile::tempdir().unwrap();
    let txt = dir.path().join("us101.txt");
    let text = std::fs::read_to_string(US101).unwrap();
    // The official layout: no header, fields separated by runs of spaces.
    let body: String = text
        .lines()
        .skip(1)
        .map(|l| format!("{}   \n", l.replace(',', "    ")))
        .collect();
    std::fs::write(&txt, body).unwrap();
    let a = read_trajectories(Path::new(US101), Format::Auto, false, &|_| true).unwrap();
    let b = read_trajectories(&txt, Format::Auto, false, &|_| true).unwrap();
    assert_eq!(b.format, Format::NgsimTxt);
    assert_eq!(a.trajectories, b.trajectories);
    // Some copies of the .txt files carry the header line too.
    let with_header = dir.path().join("us101_header.txt");
    let header = text.lines().next().unwrap().replace(',', " ");
    std::fs::write(
        &with_header,
        format!("{header}\n{}", std::fs::read_to_string(&txt).unwrap()),
    )
    .unwrap();
    let h = read_trajectories(&with_header, Format::Auto, false, &|_| true).unwrap();
    assert_eq!(h.format, Format::NgsimTxt);
    assert_eq!(h.trajectories, a.trajectories);
    // Smoothed .txt output is again a .txt file without header.
    let out = dir.path().join("out.txt");
    write_trajectories(&out, &b.trajectories, Format::NgsimTxt).unwrap();
    let first = std::fs::read_to_string(&out).unwrap();
    assert!(first.starts_with("200 "));
    let c = read_trajectories(&out, Format::Auto, false, &|_| true).unwrap();
    assert_eq!(c.format, Format::NgsimTxt);
    assert_eq!(c.rows, a.rows);
}

#[test]
fn feet_become_metres() {
    let rr = read_trajectories(Path::new(US101), Format::Auto, false, &|_| true).unwrap();
    let r = rr.trajectories[0].rows[0];
    // 200,... first row of the extract: read the raw text independently.
    let text = std::fs::read_to_string(US101).unwrap();
    let f: Vec<f64> = text
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    assert_eq!(r.vehicle, f[0] as i64);
    assert!((r.local_y - f[5] * FT).abs() < 1e-12);
    assert!((r.length - f[8] * FT).abs() < 1e-12);
    assert!((r.v - f[11] * FT).abs() < 1e-12);
    assert!((r.a - f[12] * FT).abs() < 1e-12);
    assert!((r.space_headway - f[16] * FT).abs() < 1e-12);
    assert!((r.time_headway - f[17]).abs() < 1e-12);
}
