//! Each kind of malformed row: the error names file, line and column; with
//! skip_bad the rows are skipped and counted by kind.

use cavsim::data::ngsim::read_trajectories;
use cavsim::data::pairfile::read_pair_file;
use cavsim::data::{BadKind, Format, RowError};
use std::path::{Path, PathBuf};
use std::process::Command;

const HEADER: &str = "Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,v_Length,v_Width,v_Class,v_Vel,v_Acc,Lane_ID,Preceding,Following,Space_Headway,Time_Headway";

fn good(veh: i64, frame: i64) -> String {
    format!(
        "{veh},{frame},10,1118846980{frame:03},16.0,{}.5,6451137.6,1873344.9,14.5,4.9,2,40.0,0.0,2,0,0,0.0,0.0",
        frame * 4
    )
}

/// A CSV file whose line 1 is the header and line `k` the `k-1`-th row.
fn write(dir: &Path, name: &str, rows: &[String]) -> PathBuf {
    let p = dir.join(name);
    let mut s = format!("{HEADER}\n");
    for r in rows {
        s.push_str(r);
        s.push('\n');
    }
    std::fs::write(&p, s).unwrap();
    p
}

fn expect(path: &Path, line: usize, column: usize, kind: BadKind) {
    let err = read_trajectories(path, Format::Auto, false, &|_| true)
        .err()
        .expect("malformed input must fail");
    let e = err.downcast_ref::<RowError>().expect("a RowError");
    assert_eq!((e.line, e.column, e.kind), (line, column, kind), "{e}");
    let msg = err.to_string();
    assert!(msg.contains(&path.display().to_string()), "{msg}");
    assert!(msg.contains(&format!("line {line}")), "{msg}");
    assert!(msg.contains(&format!("column {column}")), "{msg}");
}

fn base() -> Vec<String> {
    vec![
        good(1, 10),
        good(1, 11),
        good(2, 10),
        good(1, 12),
        good(2, 11),
    ]
}

#[test]
fn each_kind_names_line_and_column() {
    let dir = tempfile::tempdir().unwrap();

    let mut rows = base();
    rows[2] = good(2, 10).rsplit_once(',').unwrap().0.to_string(); // 17 columns
    expect(
        &write(dir.path(), "short.csv", &rows),
        4,
        18,
        BadKind::WrongColumnCount,
    );

    let mut rows = base();
    rows[2] = format!("{},7", good(2, 10)); // 19 columns
    expect(
        &write(dir.path(), "long.csv", &rows),
        4,
        19,
        BadKind::WrongColumnCount,
    );

    let mut rows = base();
    rows[3] = good(1, 12).replacen("48.5", "4x8.5", 1); // Local_Y
    expect(
        &write(dir.path(), "nan.csv", &rows),
        5,
        6,
        BadKind::NotANumber,
    );

    let mut rows = base();
    rows[1] = good(1, 11).replacen(",2,0,0,", ",2,zero,0,", 1); // Preceding
    expect(
        &write(dir.path(), "int.csv", &rows),
        3,
        15,
        BadKind::NotANumber,
    );

    let mut rows = base();
    rows[3] = good(1, 9); // vehicle 1: 10, 11, then 9
    expect(
        &write(dir.path(), "order.csv", &rows),
        5,
        2,
        BadKind::OutOfOrder,
    );

    let mut rows = base();
    rows[4] = good(2, 10); // vehicle 2: 10 twice
    expect(
        &write(dir.path(), "dup.csv", &rows),
        6,
        2,
        BadKind::Duplicate,
    );
}

#[test]
fn txt_errors_too() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.txt");
    let rows: Vec<String> = [good(1, 10), good(1, 11), good(1, 11)]
        .iter()
        .map(|r| r.replace(',', "  "))
        .collect();
    std::fs::write(&p, rows.join("\n")).unwrap();
    expect(&p, 3, 2, BadKind::Duplicate);
}

#[test]
fn skip_bad_counts_by_kind() {
    let dir = tempfile::tempdir().unwrap();
    let rows = vec![
        good(1, 10),
        good(1, 11),
        "1,12,10".to_string(),            // wrong count
        good(1, 12).replace("40.0", "?"), // not a number
        good(1, 12),
        good(1, 12), // duplicate
        good(1, 8),  // out of order
        good(1, 13),
    ];
    let p = write(dir.path(), "mixed.csv", &rows);
    let rr = read_trajectories(&p, Format::Auto, true, &|_| true).unwrap();
    assert_eq!(rr.rows, 4);
    for k in BadKind::ALL {
        assert_eq!(rr.bad.count(k), 1, "{k:?}");
    }
    let frames: Vec<i64> = rr.trajectories[0].rows.iter().map(|r| r.frame).collect();
    assert_eq!(frames, vec![10, 11, 12, 13]);
    let shown = rr.bad.to_string();
    assert!(shown.starts_with("4 malformed rows skipped"), "{shown}");
}

#[test]
fn pair_file_errors() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("tests/data/ngsim/i80_pairs_a_head8.csv").unwrap();
    let lines: Vec<&str> = text.lines().take(6).collect();
    // Lines 2-6 are one pair at t = 134.4, 134.5, ... s; line 5 repeats the
    // time of line 4 (duplicate) or of line 2 (out of order).
    let cases: [(usize, String, usize, BadKind); 4] = [
        (
            3,
            lines[2].rsplit_once(',').unwrap().0.to_string(),
            15,
            BadKind::WrongColumnCount,
        ),
        (
            4,
            lines[3].replacen(",3,", ",three,", 1),
            5,
            BadKind::NotANumber,
        ),
        (5, lines[3].to_string(), 6, BadKind::Duplicate),
        (5, lines[1].to_string(), 6, BadKind::OutOfOrder),
    ];
    for (i, (line, replacement, column, kind)) in cases.into_iter().enumerate() {
        let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
        l[line - 1] = replacement;
        let p = dir.path().join(format!("p{i}.csv"));
        std::fs::write(&p, l.join("\n")).unwrap();
        let err = read_pair_file(&p, false).err().expect("must fail");
        let e = err.downcast_ref::<RowError>().expect("a RowError");
        assert_eq!((e.line, e.column, e.kind), (line, column, kind), "{e}");
        let ok = read_pair_file(&p, true).unwrap();
        assert_eq!(ok.bad.count(kind), 1);
        assert_eq!(ok.rows, 4);
    }
}

#[test]
fn cli_fails_cleanly_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let mut rows = base();
    rows[3] = good(1, 12).replacen("48.5", "4x8.5", 1);
    let p = write(dir.path(), "nan.csv", &rows);
    let out = dir.path().join("out.csv");
    let r = Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args([
            "smooth",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("line 5, column 6 (Local_Y)"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);

    let r = Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args([
            "smooth",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--skip-bad",
        ])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let so = String::from_utf8_lossy(&r.stdout);
    assert!(
        so.contains("1 malformed rows skipped (not a number: 1)"),
        "{so}"
    );
    assert!(out.exists());
}

#[test]
fn byte_order_mark_is_ignored() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bom.csv");
    std::fs::write(
        &p,
        format!("\u{feff}{HEADER}\n{}\n{}\n", good(1, 10), good(1, 11)),
    )
    .unwrap();
    let rr = read_trajectories(&p, Format::Auto, false, &|_| true).unwrap();
    assert_eq!((rr.format, rr.rows), (Format::NgsimCsv, 2));
}
