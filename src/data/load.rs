//! One entry point for calibration: leader-follower pairs from any supported
//! file, in SI units.

use super::read::{BadRows, Format, NGSIM_DT};
use super::sema::Sema;
use super::PairTrace;
use std::path::{Path, PathBuf};

/// How to read pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct PairOptions {
    /// File format; `Auto` detects it.
    pub format: Format,
    /// Keep pairs with at least this many frames (600 = 60 s, as the paper).
    pub min_frames: usize,
    /// sEMA applied to raw NGSIM trajectories before pairing; `None` pairs
    /// the raw positions (with speeds and accelerations from the file).
    /// Pair files are reconstructed (already smooth) and used as given.
    pub smoothing: Option<Sema>,
    /// Skip malformed rows (counted in the report) instead of failing.
    pub skip_bad: bool,
}

impl Default for PairOptions {
    fn default() -> Self {
        PairOptions {
            format: Format::Auto,
            min_frames: 600,
            smoothing: Some(Sema::default()),
            skip_bad: false,
        }
    }
}

/// What [`load_pairs`] read (serializable, to record with results).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LoadReport {
    pub path: PathBuf,
    /// The resolved format.
    pub format: Format,
    /// Valid data rows read.
    pub rows: usize,
    /// Vehicles (NGSIM input) or pairs in the file (pair input).
    pub vehicles: usize,
    pub bad: BadRows,
    /// Pairs found before the `min_frames` filter.
    pub pairs_found: usize,
    /// Pairs returned.
    pub pairs_kept: usize,
    /// Whether sEMA smoothing was applied.
    pub smoothed: bool,
}

impl std::fmt::Display for LoadReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ({}): {} rows, {} {}, {} pairs found, {} kept; {}{}",
            self.path.display(),
            self.format,
            self.rows,
            self.vehicles,
            if self.format == Format::Pairs {
                "pairs in file"
            } else {
                "vehicles"
            },
            self.pairs_found,
            self.pairs_kept,
            self.bad,
            if self.smoothed { "; sEMA smoothed" } else { "" }
        )
    }
}

/// Leader-follower pairs from `path`, in SI units with front-bumper
/// positions (headway = `x_leader - x_follower` includes the leader's
/// length). Raw NGSIM input is converted from feet, smoothed (sEMA) and
/// paired; pair-format input is returned as given, split at any missing
/// frame. Both are filtered by `min_frames`.
pub fn load_pairs(path: &Path, opts: &PairOptions) -> anyhow::Result<(Vec<PairTrace>, LoadReport)> {
    if let Some(s) = &opts.smoothing {
        s.validate()?;
    }
    let format = super::read::resolve_format(path, opts.format)?;
    let mut report = LoadReport {
        path: path.to_path_buf(),
        format,
        rows: 0,
        vehicles: 0,
        bad: BadRows::default(),
        pairs_found: 0,
        pairs_kept: 0,
        smoothed: false,
    };
    let pairs = match format {
        Format::Pairs => {
            let pf = super::pairfile::read_pair_file(path, opts.skip_bad)?;
            report.rows = pf.rows;
            report.bad = pf.bad;
            report.vehicles = pf.pairs.len();
            report.pairs_found = pf.pairs.len();
            pf.pairs
                .into_iter()
                .filter(|p| p.len() >= opts.min_frames.max(1))
                .collect::<Vec<_>>()
        }
        _ => {
            let rr = super::ngsim::read_trajectories(path, format, opts.skip_bad, &|_| true)?;
            report.rows = rr.rows;
            report.bad = rr.bad;
            report.vehicles = rr.trajectories.len();
            let trajs = match &opts.smoothing {
                Some(s) => {
                    report.smoothed = true;
                    // One trajectory at a time, so that raw and smoothed
                    // copies of the whole file never coexist.
                    rr.trajectories
                        .into_iter()
                        .map(|t| super::pairs::smooth_trajectory(&t, s, NGSIM_DT))
                        .collect()
                }
                None => rr.trajectories,
            };
            let all = super::pairs::extract_pairs(&trajs, 1, NGSIM_DT);
            report.pairs_found = all.len();
            all.into_iter()
                .filter(|p| p.len() >= opts.min_frames.max(1))
                .collect()
        }
    };
    report.pairs_kept = pairs.len();
    Ok((pairs, report))
}
