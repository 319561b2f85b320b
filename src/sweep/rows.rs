//! `sweep.csv`, one row per run: rate, seed, placement, then the
//! [`METRICS`] (README, "Penetration-rate sweeps"); rows are appended whole, so an
//! interrupted sweep loses at most its last line.

use super::METRICS;
use crate::scenario::Placement;
use crate::sim::metrics::Summary;
use anyhow::{bail, Context};
use std::io::Write;
use std::path::Path;

pub fn header() -> String {
    let mut h = String::from("rate,seed,placement");
    for m in METRICS {
        h.push(',');
        h.push_str(m);
    }
    h
}

fn fmt_opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v}")).unwrap_or_default()
}

/// One CSV row (no newline): rate, seed, placement, then [`METRICS`];
/// an absent metric (`null` in summary.json) is an empty field.
pub fn row(rate: f64, seed: u64, placement: Placement, s: &Summary) -> String {
    let p = serde_json::to_value(placement).unwrap();
    let fields = [
        format!("{}", s.vehicles),
        format!("{}", s.cavs),
        format!("{}", s.mean_speed),
        format!("{}", s.speed_std),
        format!("{}", s.min_speed),
        format!("{}", s.max_speed),
        format!("{}", s.min_headway),
        fmt_opt(s.min_ttc),
        format!("{}", s.collisions),
        format!("{}", s.stops),
        fmt_opt(s.amplification),
        fmt_opt(s.wave_speed_kmh),
        format!("{}", s.flow_veh_h),
    ];
    format!("{rate},{seed},{},{}", p.as_str().unwrap(), fields.join(","))
}

/// A parsed row: its key and its text.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub rate: f64,
    pub seed: u64,
    pub placement: String,
    pub values: Vec<Option<f64>>,
    pub text: String,
}

impl Row {
    pub fn key(&self) -> (u64, u64, String) {
        (self.rate.to_bits(), self.seed, self.placement.clone())
    }
}

/// Read `sweep.csv`, ignoring a last line cut off by an interruption (no
/// newline), which is removed from the file so appends start clean.
pub fn read_rows(path: &Path, truncate_partial: bool) -> anyhow::Result<Vec<Row>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    let complete = match text.rfind('\n') {
        Some(p) => &text[..=p],
        None => "",
    };
    if truncate_partial && complete.len() < text.len() {
        let f = std::fs::OpenOptions::new().write(true).open(path)?;
        f.set_len(complete.len() as u64)?;
    }
    let mut rows = Vec::new();
    for (k, line) in complete.lines().enumerate() {
        if k == 0 {
            if line != header() {
                bail!(
                    "{}:1: not a sweep file of this version (header differs)",
                    path.display()
                );
            }
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 3 + METRICS.len() {
            bail!(
                "{}:{}: expected {} fields, found {}",
                path.display(),
                k + 1,
                3 + METRICS.len(),
                f.len()
            );
        }
        let bad = |c: usize| {
            anyhow::anyhow!(
                "{}:{}: field {} is not a finite number",
                path.display(),
                k + 1,
                c + 1
            )
        };
        let mut values = Vec::with_capacity(METRICS.len());
        for (c, x) in f[3..].iter().enumerate() {
            values.push(if x.is_empty() {
                None
            } else {
                // a sweep writes finite numbers or leaves the field empty
                let v = x.parse::<f64>().map_err(|_| bad(c + 3))?;
                Some(
                    Some(v)
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| bad(c + 3))?,
                )
            });
        }
        rows.push(Row {
            rate: f[0].parse().map_err(|_| bad(0))?,
            seed: f[1].parse().map_err(|_| bad(1))?,
            placement: f[2].to_string(),
            values,
            text: line.to_string(),
        });
    }
    Ok(rows)
}

/// Appends whole rows, one `write` each, so an interruption loses at most
/// the row being written (and `read_rows` drops that partial line).
pub struct RowWriter {
    file: std::fs::File,
}

impl RowWriter {
    pub fn open(path: &Path) -> anyhow::Result<RowWriter> {
        let new = !path.exists() || std::fs::metadata(path)?.len() == 0;
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        if new {
            file.write_all(format!("{}\n", header()).as_bytes())?;
        }
        Ok(RowWriter { file })
    }

    pub fn append(&mut self, line: &str) -> anyhow::Result<()> {
        self.file.write_all(format!("{line}\n").as_bytes())?;
        self.file.flush()?;
        Ok(())
    }
}
