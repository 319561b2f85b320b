//! Reader benchmark: rows per second of the streaming NGSIM reader, and of
//! grouping into trajectories, with the peak memory of each pass.
//!
//! `cargo bench --bench ngsim_read [-- FILE]`. Without FILE, a synthetic
//! file of about 1.2 million rows (the size of an official 15-minute file)
//! is made once in the temp folder from 110 copies of the committed US-101
//! extract, with shifted vehicle IDs.

use cavsim::data::ngsim::{read_trajectories, NgsimReader};
use cavsim::data::Format;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

const EXTRACT: &str = "tests/data/ngsim/us101_0750_veh200plus.csv";
const COPIES: i64 = 110;

fn synthetic() -> PathBuf {
    let path = std::env::temp_dir().join("cavsim_ngsim_bench_1.2M.csv");
    if path.exists() {
        return path;
    }
    let text = std::fs::read_to_string(EXTRACT).expect("run from the crate root");
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let rows: Vec<(i64, &str)> = lines
        .map(|l| {
            let (id, rest) = l.split_once(',').unwrap();
            (id.parse().unwrap(), rest)
        })
        .collect();
    let tmp = path.with_extension("tmp");
    let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp).unwrap());
    writeln!(w, "{header}").unwrap();
    for c in 0..COPIES {
        for (id, rest) in &rows {
            writeln!(w, "{},{rest}", id + 1000 * c).unwrap();
        }
    }
    w.flush().unwrap();
    drop(w);
    std::fs::rename(&tmp, &path).unwrap();
    path
}

/// Peak resident memory of this process so far (MB), from /proc.
fn peak_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<f64>().ok())
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

fn best_of<F: FnMut() -> usize>(reps: usize, mut f: F) -> (usize, f64) {
    let mut best = f64::INFINITY;
    let mut rows = 0;
    for _ in 0..reps {
        let t = Instant::now();
        rows = f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    (rows, best)
}

fn main() {
    let arg = std::env::args().skip(1).find(|a| !a.starts_with("--"));
    let path = arg.map(PathBuf::from).unwrap_or_else(synthetic);
    let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0) as f64;
    println!(
        "file {} ({:.1} MB); peak memory before reading {:.1} MB",
        path.display(),
        bytes / 1e6,
        peak_mb()
    );
    let report = |what: &str, rows: usize, secs: f64, bytes: f64| {
        println!(
            "{what:<42} {rows:>9} rows  {:>6.3} s  {:>5.2} M rows/s  {:>6.1} MB/s  peak {:>7.1} MB",
            secs,
            rows as f64 / secs / 1e6,
            bytes / secs / 1e6,
            peak_mb()
        );
    };
    let p: &Path = &path;
    let (rows, s) = best_of(3, || {
        let mut r = NgsimReader::open(p, Format::Auto, false).unwrap();
        let mut n = 0;
        let mut sum = 0.0;
        while let Some(row) = r.next_row().unwrap() {
            n += 1;
            sum += row.local_y;
        }
        std::hint::black_box(sum);
        n
    });
    report("streaming reader (rows dropped)", rows, s, bytes);
    let (rows, s) = best_of(3, || {
        let rr = read_trajectories(p, Format::Auto, false, &|r| r.vehicle % 100 == 0).unwrap();
        std::hint::black_box(rr.trajectories.len());
        rr.rows
    });
    report("trajectories, 1 % of vehicles kept", rows, s, bytes);
    let (rows, s) = best_of(3, || {
        let rr = read_trajectories(p, Format::Auto, false, &|_| true).unwrap();
        std::hint::black_box(rr.trajectories.len());
        rr.rows
    });
    report("trajectories, all kept", rows, s, bytes);

    // The official whitespace layout (no header), made from the CSV.
    if std::env::args().skip(1).all(|a| a.starts_with("--")) {
        let txt = std::env::temp_dir().join("cavsim_ngsim_bench_1.2M.txt");
        if !txt.exists() {
            let text = std::fs::read_to_string(&path).unwrap();
            let body: String = text
                .lines()
                .skip(1)
                .map(|l| format!("{}\n", l.replace(',', "   ")))
                .collect();
            std::fs::write(&txt, body).unwrap();
        }
        let t: &Path = &txt;
        let (rows, s) = best_of(3, || {
            let mut r = NgsimReader::open(t, Format::Auto, false).unwrap();
            let mut n = 0;
            while let Some(row) = r.next_row().unwrap() {
                n += 1;
                std::hint::black_box(row.local_y);
            }
            n
        });
        let tb = std::fs::metadata(t).map(|m| m.len()).unwrap_or(0) as f64;
        report("streaming reader, .txt layout", rows, s, tb);
    }
}
