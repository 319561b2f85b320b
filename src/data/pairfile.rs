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

/// The header: every column's name, and where the needed ones and
/// `period` are.
struct Header {
    names: Vec<String>,
    /// The column of each of [`REQUIRED`].
    idx: [usize; 12],
    period: Option<usize>,
}

/// Where a row is, to name it in its errors.
struct RowAt<'a> {
    path: &'a Path,
    line: usize,
    header: &'a [String],
}

impl RowAt<'_> {
    /// An error in 1-based `column` of this row.
    fn error(&self, column: usize, kind: BadKind, message: String) -> RowError {
        RowError {
            path: self.path.to_path_buf(),
            line: self.line,
            column,
            column_name: self
                .header
                .get(column - 1)
                .cloned()
                .unwrap_or_else(|| "extra".into()),
            kind,
            message,
        }
    }
}

/// One row's values, as in the file (feet).
struct Row<'a> {
    id: &'a str,
    period: Option<&'a str>,
    follower: i64,
    leader: i64,
    lane: i64,
    t: f64,
    /// Follower's x, v, a; leader's x, v, a; the leader's length.
    vals: [f64; 7],
}

/// The pairs read so far, in the order they first appear.
#[derive(Default)]
struct Pairs {
    index: HashMap<String, usize>,
    acc: Vec<Acc>,
}

pub fn read_pairs_from<R: BufRead>(
    input: R,
    path: &Path,
    skip_bad: bool,
) -> anyhow::Result<PairFile> {
    let mut lines = Lines::new(input, path);
    let header = read_header(&mut lines, path)?;
    let mut bad = BadRows::default();
    let mut acc = Pairs::default();
    let mut rows = 0;
    while let Some((line_no, line)) = lines.next_line()? {
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let at = RowAt {
            path,
            line: line_no,
            header: &header.names,
        };
        let res = parse_row(&header, &fields, &at).and_then(|row| acc.add(&row, &header, &at));
        match res {
            Ok(()) => rows += 1,
            Err(e) if skip_bad => bad.add(&e),
            Err(e) => return Err(e.into()),
        }
    }
    let (pairs, periods) = acc.finish();
    Ok(PairFile {
        pairs,
        periods,
        rows,
        bad,
    })
}

/// The first non-empty line, with every column of [`REQUIRED`] in it.
fn read_header<R: BufRead>(lines: &mut Lines<R>, path: &Path) -> anyhow::Result<Header> {
    let (header_line, names): (usize, Vec<String>) = loop {
        match lines.next_line()? {
            None => anyhow::bail!("{}: the file is empty", path.display()),
            Some((_, l)) if l.trim().is_empty() => continue,
            Some((n, l)) => break (n, l.split(',').map(|s| s.trim().to_string()).collect()),
        }
    };
    let col = |name: &str| names.iter().position(|h| h.eq_ignore_ascii_case(name));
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
    let period = col("period");
    Ok(Header { names, idx, period })
}

/// The values of one row, checked for the header's column count and for
/// numbers where numbers belong (the first bad column is reported).
fn parse_row<'a>(h: &Header, fields: &[&'a str], at: &RowAt) -> Result<Row<'a>, RowError> {
    let ncols = h.names.len();
    if fields.len() != ncols {
        return Err(at.error(
            fields.len().min(ncols) + 1,
            BadKind::WrongColumnCount,
            format!("expected {ncols} columns, found {}", fields.len()),
        ));
    }
    let num = |i: usize| -> Result<f64, RowError> {
        let c = h.idx[i];
        super::read::parse_f64(fields[c]).ok_or_else(|| {
            at.error(
                c + 1,
                BadKind::NotANumber,
                format!("'{}' is not a number", fields[c]),
            )
        })
    };
    let int = |i: usize| -> Result<i64, RowError> {
        let c = h.idx[i];
        super::read::parse_i64(fields[c]).ok_or_else(|| {
            at.error(
                c + 1,
                BadKind::NotANumber,
                format!("'{}' is not an integer", fields[c]),
            )
        })
    };
    Ok(Row {
        follower: int(1)?,
        leader: int(2)?,
        lane: int(3)?,
        t: num(4)?,
        vals: [
            num(5)?,
            num(6)?,
            num(7)?,
            num(8)?,
            num(9)?,
            num(10)?,
            num(11)?,
        ],
        id: fields[h.idx[0]],
        period: h.period.map(|c| fields[c]),
    })
}

impl Pairs {
    /// Append `row` to its pair (a new one at its first row); a time not
    /// after the pair's last is an error.
    fn add(&mut self, row: &Row, h: &Header, at: &RowAt) -> Result<(), RowError> {
        let (id, t) = (row.id, row.t);
        if let Some(&i) = self.index.get(id) {
            let last = *self.acc[i].trace.t.last().expect("a pair has rows");
            let tcol = h.idx[4] + 1;
            if (t - last).abs() < 1e-6 {
                return Err(at.error(
                    tcol,
                    BadKind::Duplicate,
                    format!("pair {id} has time {t} twice"),
                ));
            }
            if t < last {
                return Err(at.error(
                    tcol,
                    BadKind::OutOfOrder,
                    format!(
                        "time {t} of pair {id} comes after its time {last} (times must increase)"
                    ),
                ));
            }
        }
        let i = match self.index.get(id) {
            Some(&i) => i,
            None => {
                self.index.insert(id.to_string(), self.acc.len());
                self.acc.push(Acc {
                    trace: PairTrace {
                        pair_id: id.to_string(),
                        follower_id: row.follower,
                        leader_id: row.leader,
                        lane: row.lane,
                        period: row.period.map(str::to_string).unwrap_or_default(),
                        first_frame: (t / NGSIM_DT).round() as i64,
                        dt: NGSIM_DT,
                        t: Vec::new(),
                        x_follower: Vec::new(),
                        v_follower: Vec::new(),
                        a_follower: Vec::new(),
                        x_leader: Vec::new(),
                        v_leader: Vec::new(),
                        a_leader: Vec::new(),
                        leader_length: row.vals[6] * FT,
                    },
                    period: row.period.map(str::to_string).unwrap_or_default(),
                });
                self.acc.len() - 1
            }
        };
        let (p, v) = (&mut self.acc[i].trace, &row.vals);
        p.t.push(t);
        p.x_follower.push(v[0] * FT);
        p.v_follower.push(v[1] * FT);
        p.a_follower.push(v[2] * FT);
        p.x_leader.push(v[3] * FT);
        p.v_leader.push(v[4] * FT);
        p.a_leader.push(v[5] * FT);
        Ok(())
    }

    /// Every pair cut at its time gaps, each part with its pair's period.
    fn finish(self) -> (Vec<PairTrace>, Vec<String>) {
        let mut pairs = Vec::new();
        let mut periods = Vec::new();
        for a in self.acc {
            for p in split_at_gaps(a.trace) {
                pairs.push(p);
                periods.push(a.period.clone());
            }
        }
        (pairs, periods)
    }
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
