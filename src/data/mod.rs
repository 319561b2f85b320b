//! Measured trajectories: readers, smoothing and leader-follower pairs.
//! Everything here is in SI units (m, s, m/s); feet are converted at the reader.

pub mod load;
pub mod ngsim;
pub mod pairfile;
pub mod pairs;
pub mod provenance;
pub mod read;
pub mod sema;
pub mod smooth;
pub mod trace;
pub mod write;

pub use load::{load_pairs, LoadReport, PairOptions};
pub use read::{BadKind, BadRows, Format, RowError};
pub use sema::Sema;

/// One leader-follower pair over consecutive frames, in SI units. This is
/// what calibration consumes, whatever file it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct PairTrace {
    pub pair_id: String,
    pub follower_id: i64,
    pub leader_id: i64,
    /// `-1` when unknown.
    pub lane: i64,
    /// Recording period (pair files' `period` column; empty when unknown).
    /// Vehicle ids are unique within a period only.
    pub period: String,
    pub first_frame: i64,
    /// Frame interval (s), 0.1 for NGSIM.
    pub dt: f64,
    /// Time of each frame (s).
    pub t: Vec<f64>,
    /// Front-bumper positions (m), speeds (m/s) and accelerations (m/s^2).
    pub x_follower: Vec<f64>,
    pub v_follower: Vec<f64>,
    pub a_follower: Vec<f64>,
    pub x_leader: Vec<f64>,
    pub v_leader: Vec<f64>,
    pub a_leader: Vec<f64>,
    /// Leader length (m).
    pub leader_length: f64,
}

impl PairTrace {
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Measured headway (front to front) at frame `k`.
    pub fn headway(&self, k: usize) -> f64 {
        self.x_leader[k] - self.x_follower[k]
    }
}
