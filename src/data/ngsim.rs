//! The standard 18-column NGSIM trajectory format, as CSV with its header or
//! as the official whitespace-separated `.txt`: a streaming reader (rows in
//! SI units), grouping into per-vehicle trajectories, and a writer that puts
//! rows back in the input's format and units.

use super::read::{BadKind, BadRows, Format, Lines, RowError, FT};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::io::BufRead;
use std::path::{Path, PathBuf};

/// Column names in file order.
pub const COLUMNS: [&str; 18] = [
    "Vehicle_ID",
    "Frame_ID",
    "Total_Frames",
    "Global_Time",
    "Local_X",
    "Local_Y",
    "Global_X",
    "Global_Y",
    "v_Length",
    "v_Width",
    "v_Class",
    "v_Vel",
    "v_Acc",
    "Lane_ID",
    "Preceding",
    "Following",
    "Space_Headway",
    "Time_Headway",
];

/// One row, converted to SI: lengths in m, speeds in m/s, accelerations in
/// m/s^2 (`Time_Headway` stays in s, `Global_Time` in ms).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NgsimRow {
    pub vehicle: i64,
    pub frame: i64,
    pub total_frames: i64,
    pub global_time: i64,
    pub local_x: f64,
    /// Longitudinal position of the front bumper.
    pub local_y: f64,
    pub global_x: f64,
    pub global_y: f64,
    pub length: f64,
    pub width: f64,
    pub class: i64,
    pub v: f64,
    pub a: f64,
    pub lane: i64,
    /// Leader's vehicle ID in the same lane, 0 for none.
    pub preceding: i64,
    pub following: i64,
    /// Front to front (m).
    pub space_headway: f64,
    pub time_headway: f64,
}

/// Which columns are integers (parsed as such, written without decimals).
const IS_INT: [bool; 18] = [
    true, true, true, true, false, false, false, false, false, false, true, false, false, true,
    true, true, false, false,
];

/// A streaming reader of NGSIM rows. Holds only the current line and the
/// last frame of each vehicle seen (for the order checks).
pub struct NgsimReader<R> {
    lines: Lines<R>,
    path: PathBuf,
    csv: bool,
    skip_bad: bool,
    /// Malformed rows skipped so far (only with `skip_bad`).
    pub bad: BadRows,
    /// Rows returned so far.
    pub rows: usize,
    /// Last frame of every vehicle but the current one...
    last_frame: HashMap<i64, i64>,
    /// ... which is kept here: files are sorted by vehicle, so this spares
    /// a hash lookup per row.
    current: Option<(i64, i64)>,
    started: bool,
}

impl NgsimReader<std::io::BufReader<std::fs::File>> {
    /// Open `path` in `format` (`Auto` detects it).
    pub fn open(path: &Path, format: Format, skip_bad: bool) -> anyhow::Result<Self> {
        let format = super::read::resolve_format(path, format)?;
        if !format.is_ngsim() {
            anyhow::bail!(
                "{}: format {format} is not an NGSIM trajectory format",
                path.display()
            );
        }
        Ok(NgsimReader::new(
            super::read::open(path)?,
            path,
            format,
            skip_bad,
        ))
    }
}

impl<R: BufRead> NgsimReader<R> {
    /// `format` must be `NgsimCsv` or `NgsimTxt`.
    pub fn new(input: R, path: &Path, format: Format, skip_bad: bool) -> Self {
        NgsimReader {
            lines: Lines::new(input, path),
            path: path.to_path_buf(),
            csv: format == Format::NgsimCsv,
            skip_bad,
            bad: BadRows::default(),
            rows: 0,
            last_frame: HashMap::new(),
            current: None,
            started: false,
        }
    }

    /// The next valid row, `Ok(None)` at the end. A malformed row is an
    /// error, or skipped and counted with `skip_bad`.
    pub fn next_row(&mut self) -> anyhow::Result<Option<NgsimRow>> {
        loop {
            let csv = self.csv;
            let first = !self.started;
            let Some((line_no, line)) = self.lines.next_bytes()? else {
                return Ok(None);
            };
            if line.iter().all(u8::is_ascii_whitespace) {
                continue;
            }
            self.started = true;
            // A header: a first line whose first field is not a number (the
            // CSV has one; some copies of the .txt files do too).
            if first {
                let fields = || {
                    line.split(move |&c| {
                        if csv {
                            c == b','
                        } else {
                            c.is_ascii_whitespace()
                        }
                    })
                    .filter(move |f| csv || !f.is_empty())
                };
                let f0 = fields().next().unwrap_or(b"");
                if super::read::parse_f64_bytes(f0).is_none() {
                    let n = fields().count();
                    if n != COLUMNS.len() {
                        anyhow::bail!(
                            "{}: line {line_no}: the header has {n} columns, the NGSIM format has {} ({})",
                            self.path.display(),
                            COLUMNS.len(),
                            COLUMNS.join(",")
                        );
                    }
                    continue;
                }
            }
            let res = parse_line(line, csv).and_then(|row| self.check_order(&row).map(|_| row));
            match res {
                Ok(row) => {
                    self.set_last(row.vehicle, row.frame);
                    self.rows += 1;
                    return Ok(Some(row));
                }
                Err((column, kind, message)) => {
                    let e = RowError {
                        path: self.path.clone(),
                        line: line_no,
                        column,
                        column_name: COLUMNS.get(column - 1).unwrap_or(&"extra").to_string(),
                        kind,
                        message,
                    };
                    if self.skip_bad {
                        self.bad.add(&e);
                    } else {
                        return Err(e.into());
                    }
                }
            }
        }
    }

    fn last_of(&self, vehicle: i64) -> Option<i64> {
        match self.current {
            Some((v, f)) if v == vehicle => Some(f),
            _ => self.last_frame.get(&vehicle).copied(),
        }
    }

    fn set_last(&mut self, vehicle: i64, frame: i64) {
        match self.current {
            Some((v, _)) if v == vehicle => {}
            Some((v, f)) => {
                self.last_frame.insert(v, f);
            }
            None => {}
        }
        self.current = Some((vehicle, frame));
    }

    fn check_order(&self, row: &NgsimRow) -> Result<(), FieldError> {
        if let Some(last) = self.last_of(row.vehicle) {
            if row.frame == last {
                return Err((
                    2,
                    BadKind::Duplicate,
                    format!("vehicle {} has frame {} twice", row.vehicle, row.frame),
                ));
            }
            if row.frame < last {
                return Err((
                    2,
                    BadKind::OutOfOrder,
                    format!(
                        "frame {} of vehicle {} comes after its frame {} (frames must increase)",
                        row.frame, row.vehicle, last
                    ),
                ));
            }
        }
        Ok(())
    }
}

impl<R: BufRead> Iterator for NgsimReader<R> {
    type Item = anyhow::Result<NgsimRow>;
    fn next(&mut self) -> Option<Self::Item> {
        self.next_row().transpose()
    }
}

type FieldError = (usize, BadKind, String);

/// Split and parse one data line in one pass over its bytes. Errors carry
/// the 1-based column; a wrong column count wins over a bad number (a short
/// row would otherwise show up as a bad number in a shifted column).
fn parse_line(line: &[u8], csv: bool) -> Result<NgsimRow, FieldError> {
    let mut vals = [0.0f64; 18];
    let mut ints = [0i64; 18];
    let mut n = 0usize;
    let mut first_err: Option<FieldError> = None;
    let mut handle = |field: &[u8]| {
        let i = n;
        n += 1;
        if i >= 18 || first_err.is_some() {
            return;
        }
        let ok = if IS_INT[i] {
            super::read::parse_i64_bytes(field)
                .map(|v| ints[i] = v)
                .is_some()
        } else {
            super::read::parse_f64_bytes(field)
                .map(|v| vals[i] = v)
                .is_some()
        };
        if !ok {
            let what = if IS_INT[i] { "an integer" } else { "a number" };
            first_err = Some((
                i + 1,
                BadKind::NotANumber,
                format!("'{}' is not {what}", String::from_utf8_lossy(field).trim()),
            ));
        }
    };
    if csv {
        line.split(|&c| c == b',').for_each(&mut handle);
    } else {
        line.split(u8::is_ascii_whitespace)
            .filter(|f| !f.is_empty())
            .for_each(&mut handle);
    }
    if n != 18 {
        let column = if n < 18 { n + 1 } else { 19 };
        return Err((
            column,
            BadKind::WrongColumnCount,
            format!("expected 18 columns, found {n}"),
        ));
    }
    if let Some(e) = first_err {
        return Err(e);
    }
    Ok(NgsimRow {
        vehicle: ints[0],
        frame: ints[1],
        total_frames: ints[2],
        global_time: ints[3],
        local_x: vals[4] * FT,
        local_y: vals[5] * FT,
        global_x: vals[6] * FT,
        global_y: vals[7] * FT,
        length: vals[8] * FT,
        width: vals[9] * FT,
        class: ints[10],
        v: vals[11] * FT,
        a: vals[12] * FT,
        lane: ints[13],
        preceding: ints[14],
        following: ints[15],
        space_headway: vals[16] * FT,
        time_headway: vals[17],
    })
}

/// One vehicle's rows in frame order (frames may have gaps).
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub vehicle: i64,
    pub rows: Vec<NgsimRow>,
}

impl Trajectory {
    /// Index of `frame`, if the vehicle has it.
    pub fn index_of(&self, frame: i64) -> Option<usize> {
        let first = self.rows.first()?.frame;
        // Fast path: no gaps before `frame`.
        let guess = frame - first;
        if guess >= 0
            && (guess as usize) < self.rows.len()
            && self.rows[guess as usize].frame == frame
        {
            return Some(guess as usize);
        }
        self.rows.binary_search_by_key(&frame, |r| r.frame).ok()
    }

    /// Index ranges of runs of consecutive frames.
    pub fn segments(&self) -> Vec<std::ops::Range<usize>> {
        let mut out = Vec::new();
        let mut start = 0;
        for k in 1..=self.rows.len() {
            if k == self.rows.len() || self.rows[k].frame != self.rows[k - 1].frame + 1 {
                if k > start {
                    out.push(start..k);
                }
                start = k;
            }
        }
        out
    }
}

/// The whole file as trajectories, in order of first appearance; `keep`
/// chooses which vehicles to hold (memory is bounded by those kept).
pub struct ReadResult {
    pub trajectories: Vec<Trajectory>,
    pub rows: usize,
    pub bad: BadRows,
    pub format: Format,
}

/// Read an NGSIM file into per-vehicle trajectories.
pub fn read_trajectories(
    path: &Path,
    format: Format,
    skip_bad: bool,
    keep: &dyn Fn(&NgsimRow) -> bool,
) -> anyhow::Result<ReadResult> {
    let format = super::read::resolve_format(path, format)?;
    let mut reader = NgsimReader::open(path, format, skip_bad)?;
    let mut index: HashMap<i64, usize> = HashMap::new();
    let mut trajectories: Vec<Trajectory> = Vec::new();
    let mut last: Option<(i64, usize)> = None;
    while let Some(row) = reader.next_row()? {
        if !keep(&row) {
            continue;
        }
        // Rows come sorted by vehicle: look the index up only on a change.
        let i = match last {
            Some((v, i)) if v == row.vehicle => i,
            _ => *index.entry(row.vehicle).or_insert_with(|| {
                trajectories.push(Trajectory {
                    vehicle: row.vehicle,
                    rows: Vec::new(),
                });
                trajectories.len() - 1
            }),
        };
        last = Some((row.vehicle, i));
        trajectories[i].rows.push(row);
    }
    Ok(ReadResult {
        trajectories,
        rows: reader.rows,
        bad: reader.bad,
        format,
    })
}

/// Append `row` to `out` in `format`'s layout and NGSIM units (feet).
pub fn write_row(out: &mut String, row: &NgsimRow, format: Format) {
    let sep = if format == Format::NgsimTxt { " " } else { "," };
    let f = |v: f64| v / FT;
    let _ = write!(
        out,
        "{}{sep}{}{sep}{}{sep}{}{sep}{:.3}{sep}{:.3}{sep}{:.3}{sep}{:.3}{sep}{:.3}{sep}{:.3}{sep}{}{sep}{:.3}{sep}{:.3}{sep}{}{sep}{}{sep}{}{sep}{:.3}{sep}{:.3}",
        row.vehicle,
        row.frame,
        row.total_frames,
        row.global_time,
        f(row.local_x),
        f(row.local_y),
        f(row.global_x),
        f(row.global_y),
        f(row.length),
        f(row.width),
        row.class,
        f(row.v),
        f(row.a),
        row.lane,
        row.preceding,
        row.following,
        f(row.space_headway),
        row.time_headway,
    );
    out.push('\n');
}

/// The CSV header line (with its newline).
pub fn header_line() -> String {
    let mut s = COLUMNS.join(",");
    s.push('\n');
    s
}
