//! Shared pieces of the streaming readers: formats, malformed-row kinds and
//! their counts, and the error that names file, line and column.

use std::fmt;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

/// Feet to metres (exact, international foot).
pub const FT: f64 = 0.3048;

/// NGSIM frame interval (s).
pub const NGSIM_DT: f64 = 0.1;

/// Input file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Default, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Format {
    /// Detect from the first line (header, separator).
    #[default]
    Auto,
    /// The 18-column NGSIM format as CSV (with or without its header).
    NgsimCsv,
    /// The official whitespace-separated NGSIM `.txt` (no header).
    NgsimTxt,
    /// One row per leader-follower pair per frame (`i80_pairs_*.csv`).
    Pairs,
}

impl Format {
    pub fn name(self) -> &'static str {
        match self {
            Format::Auto => "auto",
            Format::NgsimCsv => "ngsim-csv",
            Format::NgsimTxt => "ngsim-txt",
            Format::Pairs => "pairs",
        }
    }

    pub fn is_ngsim(self) -> bool {
        matches!(self, Format::NgsimCsv | Format::NgsimTxt)
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Buffered reader over a file, with a large buffer: reading is the hot loop.
pub fn open(path: &Path) -> anyhow::Result<BufReader<std::fs::File>> {
    super::provenance::record_file(path);
    let f = std::fs::File::open(path)
        .map_err(|e| anyhow::anyhow!("cannot open {}: {e}", path.display()))?;
    Ok(BufReader::with_capacity(1 << 20, f))
}

/// Guess the format from the first non-empty line.
pub fn detect_format(path: &Path) -> anyhow::Result<Format> {
    let mut r = open(path)?;
    let mut line = String::new();
    loop {
        line.clear();
        let n = r
            .read_line(&mut line)
            .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
        if n == 0 {
            anyhow::bail!("{}: the file is empty", path.display());
        }
        if !line.trim().is_empty() {
            break;
        }
    }
    Ok(detect_from_line(&line))
}

/// The format a first line suggests.
pub fn detect_from_line(line: &str) -> Format {
    let line = line.trim_start_matches('\u{feff}');
    let first = line.split([',', ' ', '\t']).next().unwrap_or("").trim();
    if first.eq_ignore_ascii_case("pair_id") {
        Format::Pairs
    } else if line.contains(',') {
        Format::NgsimCsv
    } else {
        Format::NgsimTxt
    }
}

/// Resolve `Auto` by looking at the file.
pub fn resolve_format(path: &Path, format: Format) -> anyhow::Result<Format> {
    match format {
        Format::Auto => detect_format(path),
        f => Ok(f),
    }
}

/// The kinds of malformed rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BadKind {
    WrongColumnCount,
    NotANumber,
    OutOfOrder,
    Duplicate,
}

impl BadKind {
    pub const ALL: [BadKind; 4] = [
        BadKind::WrongColumnCount,
        BadKind::NotANumber,
        BadKind::OutOfOrder,
        BadKind::Duplicate,
    ];

    pub fn label(self) -> &'static str {
        match self {
            BadKind::WrongColumnCount => "wrong column count",
            BadKind::NotANumber => "not a number",
            BadKind::OutOfOrder => "frame out of order",
            BadKind::Duplicate => "duplicate frame",
        }
    }

    /// Name in JSON output.
    pub fn key(self) -> &'static str {
        match self {
            BadKind::WrongColumnCount => "wrong_column_count",
            BadKind::NotANumber => "not_a_number",
            BadKind::OutOfOrder => "out_of_order",
            BadKind::Duplicate => "duplicate",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// A malformed row: where it is and what is wrong.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{}: line {line}, column {column} ({column_name}): {message}", path.display())]
pub struct RowError {
    pub path: PathBuf,
    /// 1-based line number in the file.
    pub line: usize,
    /// 1-based column number.
    pub column: usize,
    pub column_name: String,
    pub kind: BadKind,
    pub message: String,
}

/// How many rows were skipped, by kind, with the first example of each.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BadRows {
    pub counts: [usize; 4],
    pub first: [Option<String>; 4],
}

impl BadRows {
    pub fn add(&mut self, e: &RowError) {
        let i = e.kind.index();
        self.counts[i] += 1;
        if self.first[i].is_none() {
            self.first[i] = Some(e.to_string());
        }
    }

    pub fn count(&self, kind: BadKind) -> usize {
        self.counts[kind.index()]
    }

    pub fn total(&self) -> usize {
        self.counts.iter().sum()
    }
}

/// As `{"total": n, "<kind>": {"count": n, "first": "message"}, ...}`.
impl serde::Serialize for BadRows {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(5))?;
        m.serialize_entry("total", &self.total())?;
        for k in BadKind::ALL {
            m.serialize_entry(
                k.key(),
                &serde_json::json!({"count": self.count(k), "first": self.first[k.index()]}),
            )?;
        }
        m.end()
    }
}

impl fmt::Display for BadRows {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.total() == 0 {
            return f.write_str("no malformed rows");
        }
        write!(f, "{} malformed rows skipped (", self.total())?;
        let mut sep = "";
        for k in BadKind::ALL {
            if self.count(k) > 0 {
                write!(f, "{sep}{}: {}", k.label(), self.count(k))?;
                sep = ", ";
            }
        }
        f.write_str(")")
    }
}

/// Reads lines into a reused byte buffer, counting them; strips the line end.
pub struct Lines<R> {
    input: R,
    pub buf: Vec<u8>,
    pub line_no: usize,
    path: PathBuf,
}

impl<R: BufRead> Lines<R> {
    pub fn new(input: R, path: &Path) -> Self {
        Lines {
            input,
            buf: Vec::with_capacity(256),
            line_no: 0,
            path: path.to_path_buf(),
        }
    }

    /// Next line's bytes (without its end) with its 1-based number, or
    /// `None` at the end of the file.
    pub fn next_bytes(&mut self) -> anyhow::Result<Option<(usize, &[u8])>> {
        self.buf.clear();
        let n = self.input.read_until(b'\n', &mut self.buf).map_err(|e| {
            anyhow::anyhow!(
                "cannot read {} after line {}: {e}",
                self.path.display(),
                self.line_no
            )
        })?;
        if n == 0 {
            return Ok(None);
        }
        self.line_no += 1;
        let mut end = self.buf.len();
        while end > 0 && matches!(self.buf[end - 1], b'\n' | b'\r') {
            end -= 1;
        }
        // A UTF-8 byte order mark (some spreadsheet exports) is not data.
        let start = if self.line_no == 1 && self.buf.starts_with(b"\xEF\xBB\xBF") {
            3.min(end)
        } else {
            0
        };
        Ok(Some((self.line_no, &self.buf[start..end])))
    }

    /// Next line as text; invalid UTF-8 is an error naming the line.
    pub fn next_line(&mut self) -> anyhow::Result<Option<(usize, &str)>> {
        let path = self.path.clone();
        match self.next_bytes()? {
            None => Ok(None),
            Some((n, b)) => std::str::from_utf8(b)
                .map(|s| Some((n, s)))
                .map_err(|e| anyhow::anyhow!("{}: line {n}: not UTF-8 text ({e})", path.display())),
        }
    }
}

/// Parse a float field; `None` for non-numbers and non-finite values.
#[inline]
pub fn parse_f64(s: &str) -> Option<f64> {
    let v: f64 = s.trim().parse().ok()?;
    v.is_finite().then_some(v)
}

/// Parse an integer field, accepting `12.0` as written by some exports.
#[inline]
pub fn parse_i64(s: &str) -> Option<i64> {
    let s = s.trim();
    if let Ok(v) = s.parse::<i64>() {
        return Some(v);
    }
    let v = parse_f64(s)?;
    (v.fract() == 0.0 && v.abs() < 9.0e15).then_some(v as i64)
}

/// Powers of ten exactly representable as f64.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

fn trim_bytes(s: &[u8]) -> &[u8] {
    let mut a = 0;
    let mut b = s.len();
    while a < b && s[a].is_ascii_whitespace() {
        a += 1;
    }
    while b > a && s[b - 1].is_ascii_whitespace() {
        b -= 1;
    }
    &s[a..b]
}

/// Parse a float from bytes. Plain decimals (`-12.345`) take a fast path
/// that gives the same, correctly rounded value as `str::parse` (an exact
/// integer mantissa below 2^53 divided by an exact power of ten); anything
/// else (exponents, long mantissas) falls back to `parse_f64`.
#[inline]
pub fn parse_f64_bytes(s: &[u8]) -> Option<f64> {
    let s = trim_bytes(s);
    let (neg, digits) = match s.first() {
        Some(b'-') => (true, &s[1..]),
        Some(b'+') => (false, &s[1..]),
        _ => (false, s),
    };
    let mut m: u64 = 0;
    let mut frac = 0usize;
    let mut dot = false;
    let mut any = false;
    for &c in digits {
        match c {
            b'0'..=b'9' => {
                m = match m
                    .checked_mul(10)
                    .and_then(|v| v.checked_add((c - b'0') as u64))
                {
                    Some(v) => v,
                    None => return slow_f64(s),
                };
                any = true;
                if dot {
                    frac += 1;
                }
            }
            b'.' if !dot => dot = true,
            _ => return slow_f64(s),
        }
    }
    if !any {
        return None;
    }
    if m >= (1u64 << 53) || frac >= POW10.len() {
        return slow_f64(s);
    }
    let v = if frac == 0 {
        m as f64
    } else {
        m as f64 / POW10[frac]
    };
    Some(if neg { -v } else { v })
}

#[cold]
fn slow_f64(s: &[u8]) -> Option<f64> {
    parse_f64(std::str::from_utf8(s).ok()?)
}

/// Parse an integer from bytes, accepting `12.0` as `parse_i64` does.
#[inline]
pub fn parse_i64_bytes(s: &[u8]) -> Option<i64> {
    let s = trim_bytes(s);
    let (neg, digits) = match s.first() {
        Some(b'-') => (true, &s[1..]),
        Some(b'+') => (false, &s[1..]),
        _ => (false, s),
    };
    if digits.is_empty() || digits.len() > 18 || !digits.iter().all(u8::is_ascii_digit) {
        return parse_i64(std::str::from_utf8(s).ok()?);
    }
    let v = digits
        .iter()
        .fold(0i64, |acc, &c| acc * 10 + (c - b'0') as i64);
    Some(if neg { -v } else { v })
}
