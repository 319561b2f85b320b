//! Smoothing whole NGSIM files: samples for the |a| > 3 m/s^2 shares and
//! the histograms, and writing the result in the input's format.

use super::ngsim::{write_row, Trajectory};
use super::read::Format;
use super::sema::Sema;
use super::write::AtomicWriter;
use std::path::Path;

/// Per-row speeds and accelerations three ways: the file's columns, the
/// derivatives of the raw positions, and after sEMA smoothing.
#[derive(Debug, Clone, Default)]
pub struct Samples {
    pub v_column: Vec<f64>,
    pub a_column: Vec<f64>,
    pub v_positions: Vec<f64>,
    pub a_positions: Vec<f64>,
    pub v_smoothed: Vec<f64>,
    pub a_smoothed: Vec<f64>,
}

/// Shares of rows with |a| > `limit`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AccelShares {
    pub limit: f64,
    pub rows: usize,
    pub column: f64,
    pub from_positions: f64,
    pub smoothed: f64,
}

/// Share of `xs` with |x| > `limit` (0 for an empty slice).
pub fn share_beyond(xs: &[f64], limit: f64) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    xs.iter().filter(|a| a.abs() > limit).count() as f64 / xs.len() as f64
}

impl Samples {
    pub fn shares(&self, limit: f64) -> AccelShares {
        AccelShares {
            limit,
            rows: self.a_column.len(),
            column: share_beyond(&self.a_column, limit),
            from_positions: share_beyond(&self.a_positions, limit),
            smoothed: share_beyond(&self.a_smoothed, limit),
        }
    }
}

/// Smooth every trajectory in place (positions, speeds, accelerations) and
/// collect the samples before and after.
pub fn smooth_all(trajs: &mut [Trajectory], sema: &Sema, dt: f64) -> Samples {
    let mut s = Samples::default();
    for t in trajs.iter_mut() {
        s.v_column.extend(t.rows.iter().map(|r| r.v));
        s.a_column.extend(t.rows.iter().map(|r| r.a));
        s.v_positions.extend(super::pairs::raw_speeds(t, dt));
        s.a_positions.extend(super::pairs::raw_accelerations(t, dt));
        *t = super::pairs::smooth_trajectory(t, sema, dt);
        s.v_smoothed.extend(t.rows.iter().map(|r| r.v));
        s.a_smoothed.extend(t.rows.iter().map(|r| r.a));
    }
    s
}

/// Write trajectories in `format` (NGSIM CSV with header, or `.txt`
/// without), in NGSIM units, atomically and without building the text in
/// memory.
pub fn write_trajectories(path: &Path, trajs: &[Trajectory], format: Format) -> anyhow::Result<()> {
    if !format.is_ngsim() {
        anyhow::bail!("cannot write trajectories as {format}");
    }
    let mut w = AtomicWriter::create(path)?;
    if format == Format::NgsimCsv {
        w.write_str(&super::ngsim::header_line())?;
    }
    let mut buf = String::with_capacity(1 << 16);
    for t in trajs {
        for r in &t.rows {
            write_row(&mut buf, r, format);
            if buf.len() > 60_000 {
                w.write_str(&buf)?;
                buf.clear();
            }
        }
    }
    w.write_str(&buf)?;
    w.finish()
}
