//! `cavsim spectra` as a user runs it: outputs on real pairs, and clear
//! errors with no output on bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/ngsim")
        .join(name)
}

fn spectra(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .arg("spectra")
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

#[test]
fn real_pairs_give_a_table_a_csv_row_per_pair_and_band_and_plots() {
    let tmp = tempfile::tempdir().unwrap();
    let input = data("i80_pairs_a_head8.csv");
    let out = spectra(
        &[input.to_str().unwrap(), "--out", "o", "--bootstrap", "200"],
        tmp.path(),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // 8 pairs, three shorter than 600 frames (README of the extract)
    assert!(
        text.contains("8 pairs read, 5 analysed, 3 skipped"),
        "{text}"
    );
    let csv = std::fs::read_to_string(tmp.path().join("o/spectra.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 5 * 3);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("o/spectra.json")).unwrap())
            .unwrap();
    assert_eq!(json["pooled"].as_array().unwrap().len(), 3);
    assert_eq!(json["settings"]["segment"], 60.0);
    assert!(tmp.path().join("o/gain_by_band.svg").exists());
    // the same seed gives the same intervals
    let again = spectra(
        &[input.to_str().unwrap(), "--out", "p", "--bootstrap", "200"],
        tmp.path(),
    );
    assert!(again.status.success());
    assert_eq!(
        std::fs::read(tmp.path().join("o/spectra.json")).unwrap(),
        std::fs::read(tmp.path().join("p/spectra.json")).unwrap()
    );
}

#[test]
fn bad_input_is_an_error_naming_the_file_and_line_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let head = std::fs::read_to_string(data("i80_pairs_a_head8.csv")).unwrap();
    let mut lines: Vec<String> = head.lines().take(700).map(String::from).collect();
    lines[300] = lines[300].replacen(",3,", ",x,", 1);
    std::fs::write(tmp.path().join("bad.csv"), lines.join("\n")).unwrap();
    let out = spectra(&["bad.csv", "--out", "o"], tmp.path());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("bad.csv: line 301, column 5 (lane_id)"),
        "{err}"
    );
    assert!(!tmp.path().join("o").exists());

    // too short for one segment: said, with the count, and nothing written
    let short: Vec<&str> = head.lines().take(400).collect();
    std::fs::write(tmp.path().join("short.csv"), short.join("\n")).unwrap();
    let out = spectra(&["short.csv", "--out", "o"], tmp.path());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("no pair holds one 60 s segment (1 pairs read)"),
        "{err}"
    );
    assert!(!tmp.path().join("o").exists());

    let out = spectra(&["short.csv", "--bands", "0.05-0.1"], tmp.path());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--bands: band 0.05-0.1 holds no frequency bin"),
        "{err}"
    );
}
