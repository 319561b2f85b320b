//! The pair format (`i80_pairs_*.csv`): one row per leader-follower pair
//! per frame, in feet. Columns are found by their header names.

use super::read::{BadKind, BadRows, Lines, RowError, FT, NGSIM_DT};
use super::PairTrace;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::io::BufRead;
use std::path::Path;

/// Columns the reader needs (others, such as `period`, `spacing` and `dv`,
/// are optional and recomputed on output).
pub const REQUIRED: [&str; 12] = [
    "pair_id",
    "follower_id",
    "leader_id",
    "lane_id",
    "t",
    "x_follower",
    "v_follower",
    "a_follower",
    "x_leader",
    "v_leader",
    "a_leader",
    "leader_length",
];

/// The columns written by [`write_pairs`], as in the input files.
pub const COLUMNS: [&str; 15] = [
    "pair_id",
    "period",
    "follower_id",
    "leader_id",
    "lane_id",
    "t",
    "x_follower",
    "v_follower",
    "a_follower",
    "x_leader",
    "v_leader",
    "a_leader",
    "leader_length",
    "spacing",
    "dv",
];

/// Pairs read from a pair file, with the period of each (empty if absent).
pub struct PairFile {
    pub pairs: Vec<PairTrace>,
    pub periods: Vec<String>,
    pub rows: usize,
    pub bad: BadRows,
}

/// Read a pair file. Rows of one pair need not be contiguous but their
/// times must increase; a time gap (a missing frame) splits a pair into
/// runs named `<pair_id>#2`, `#3`, ...
pub fn read_pair_file(path: &Path, skip_bad: bool) -> anyhow::Result<PairFile> {
    read_pairs_from(super::read::open(path)?, path, skip_bad)
}

struct Acc {
    trace: PairTrace,
    period: String,
}

pub fn read_pairs_from<R: BufRead>(
    input: R,
    path: &Path,
    skip_bad: bool,
) -> anyhow::Result<PairFile> {
    let mut lines = Lines::new(input, path);
    let (header_line, header): (usize, Vec<String>) = loop {
        match lines.next_line()? {
            None => anyhow::bail!("{}: the file is empty", path.display()),
            Some((_, l)) if l.trim().is_empty() => continue,
            Some((n, l)) => break (n, l.split(',').map(|s| s.trim().to_string()).collect()),
        }
    };
    let col = |name: &str| header.iter().position(|h| h.eq_ignore_ascii_case(name));
    let mut idx = [0usize; 12];
    for (i, name) in REQUIRED.iter().enumerate() {
        idx[i] = col(name).ok_or_else(|| {
            anyhow::anyhow!(
                "{}: line {header_line}: the header has no column '{name}' (needed: {})",
                path.display(),
                REQUIRED.join(",")
            )
        })?;
    }
    let period_col = col("period");
    let ncols = header.len();
    let mut bad = BadRows::default();
    let mut index: HashMap<String, usize> = HashMap::new();
    let mut acc: Vec<Acc> = Vec::new();
    let mut rows = 0;
    while let Some((line_no, line)) = lines.next_line()? {
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let err = |column: usize, kind: BadKind, message: String| RowError {
            path: path.to_path_buf(),
            line: line_no,
            column,
            column_name: header
                .get(column - 1)
                .cloned()
                .unwrap_or_else(|| "extra".into()),
            kind,
            message,
        };
        let res: Result<(), RowError> = (|| {
            if fields.len() != ncols {
                return Err(err(
                    fields.len().min(ncols) + 1,
                    BadKind::WrongColumnCount,
                    format!("expected {ncols} columns, found {}", fields.len()),
                ));
            }
            let num = |i: usize| -> Result<f64, RowError> {
                let c = idx[i];
                super::read::parse_f64(fields[c]).ok_or_else(|| {
                    err(
                        c + 1,
                        BadKind::NotANumber,
                        format!("'{}' is not a number", fields[c]),
                    )
                })
            };
            let int = |i: usize| -> Result<i64, RowError> {
                let c = idx[i];
                super::read::parse_i64(fields[c]).ok_or_else(|| {
                    err(
                        c + 1,
                        BadKind::NotANumber,
                        format!("'{}' is not an integer", fields[c]),
                    )
                })
            };
            let follower = int(1)?;
            let leader = int(2)?;
            let lane = int(3)?;
            let t = num(4)?;
            let vals = [
                num(5)?,
                num(6)?,
                num(7)?,
                num(8)?,
                num(9)?,
                num(10)?,
                num(11)?,
            ];
            let id = fields[idx[0]];
            if let Some(&i) = index.get(id) {
                let last = *acc[i].trace.t.last().expect("a pair has rows");
                let tcol = idx[4] + 1;
                if (t - last).abs() < 1e-6 {
                    return Err(err(
                        tcol,
                        BadKind::Duplicate,
                        format!("pair {id} has time {t} twice"),
                    ));
                }
                if t < last {
                    return Err(err(
                        tcol,
                        BadKind::OutOfOrder,
                        format!("time {t} of pair {id} comes after its time {last} (times must increase)"),
                    ));
                }
            }
            let i = match index.get(id) {
                Some(&i) => i,
                None => {
                    index.insert(id.to_string(), acc.len());
                    acc.push(Acc {
                        trace: PairTrace {
                            pair_id: id.to_string(),
                            follower_id: follower,
                            leader_id: leader,
                            lane,
                            period: period_col
                                .map(|c| fields[c].to_string())
                                .unwrap_or_default(),
                            first_frame: (t / NGSIM_DT).round() as i64,
                            dt: NGSIM_DT,
                            t: Vec::new(),
                            x_follower: Vec::new(),
                            v_follower: Vec::new(),
                            a_follower: Vec::new(),
                            x_leader: Vec::new(),
                            v_leader: Vec::new(),
                            a_leader: Vec::new(),
                            leader_length: vals[6] * FT,
                        },
                        period: period_col
                            .map(|c| fields[c].to_string())
                            .unwrap_or_default(),
                    });
                    acc.len() - 1
                }
            };
            let p = &mut acc[i].trace;
            p.t.push(t);
            p.x_follower.push(vals[0] * FT);
            p.v_follower.push(vals[1] * FT);
            p.a_follower.push(vals[2] * FT);
            p.x_leader.push(vals[3] * FT);
            p.v_leader.push(vals[4] * FT);
            p.a_leader.push(vals[5] * FT);
            Ok(())
        })();
        match res {
            Ok(()) => rows += 1,
            Err(e) if skip_bad => bad.add(&e),
            Err(e) => return Err(e.into()),
        }
    }
    let mut pairs = Vec::new();
    let mut periods = Vec::new();
    for a in acc {
        for p in split_at_gaps(a.trace) {
            pairs.push(p);
            periods.push(a.period.clone());
        }
    }
    Ok(PairFile {
        pairs,
        periods,
        rows,
        bad,
    })
}

/// Split a pair where consecutive times are more than 1.5 frames apart.
fn split_at_gaps(p: PairTrace) -> Vec<PairTrace> {
    let n = p.t.len();
    let mut cuts = vec![0];
    for k in 1..n {
        if p.t[k] - p.t[k - 1] > 1.5 * p.dt {
            cuts.push(k);
        }
    }
    if cuts.len() == 1 {
        return vec![p];
    }
    cuts.push(n);
    cuts.windows(2)
        .enumerate()
        .map(|(j, w)| {
            let r = w[0]..w[1];
            PairTrace {
                pair_id: if j == 0 {
                    p.pair_id.clone()
                } else {
                    format!("{}#{}", p.pair_id, j + 1)
                },
                first_frame: (p.t[w[0]] / p.dt).round() as i64,
                t: p.t[r.clone()].to_vec(),
                x_follower: p.x_follower[r.clone()].to_vec(),
                v_follower: p.v_follower[r.clone()].to_vec(),
                a_follower: p.a_follower[r.clone()].to_vec(),
                x_leader: p.x_leader[r.clone()].to_vec(),
                v_leader: p.v_leader[r.clone()].to_vec(),
                a_leader: p.a_leader[r].to_vec(),
                ..p.clone()
            }
        })
        .collect()
}

/// Write pairs in the pair format (feet, as the input files), with
/// `spacing = x_leader - x_follower - leader_length` and
/// `dv = v_follower - v_leader` (the files' sign convention).
pub fn write_pairs(pairs: &[PairTrace], periods: &[String]) -> String {
    let mut s = COLUMNS.join(",");
    s.push('\n');
    for (i, p) in pairs.iter().enumerate() {
        let period = periods.get(i).map(String::as_str).unwrap_or("");
        for k in 0..p.len() {
            let f = |v: f64| v / FT;
            let _ = writeln!(
                s,
                "{},{},{},{},{},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5}",
                p.pair_id,
                period,
                p.follower_id,
                p.leader_id,
                p.lane,
                p.t[k],
                f(p.x_follower[k]),
                f(p.v_follower[k]),
                f(p.a_follower[k]),
                f(p.x_leader[k]),
                f(p.v_leader[k]),
                f(p.a_leader[k]),
                f(p.leader_length),
                f(p.x_leader[k] - p.x_follower[k] - p.leader_length),
                f(p.v_follower[k] - p.v_leader[k]),
            );
        }
    }
    s
}
