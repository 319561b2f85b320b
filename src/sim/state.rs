//! What an observer reads of a run at one time: a borrowed view of the
//! engine's arrays, or of states read back from SUMO, so that both are
//! measured by the same code (`metrics::Observer`).

use super::{Collision, Kind, Sim, Topology};

/// The state of every vehicle at time `t`, vehicle `i` behind `i - 1`.
#[derive(Clone, Copy)]
pub struct State<'a> {
    pub t: f64,
    pub dt: f64,
    pub topology: &'a Topology,
    /// Front bumpers: unwrapped from the engine, on `[0, L)` from SUMO.
    pub x: &'a [f64],
    pub v: &'a [f64],
    /// Front-to-front headways and speed differences (leader minus own);
    /// a straight road's head has an infinite headway.
    pub h: &'a [f64],
    pub dv: &'a [f64],
    pub leader_len: &'a [f64],
    pub kind: &'a [Kind],
    /// Every collision so far.
    pub collisions: &'a [Collision],
}

impl State<'_> {
    pub fn n(&self) -> usize {
        self.x.len()
    }

    /// Position for output: reduced onto `[0, L)` on a ring.
    pub fn position(&self, i: usize) -> f64 {
        match self.topology {
            Topology::Ring { length } => self.x[i].rem_euclid(*length),
            Topology::Straight { .. } => self.x[i],
        }
    }
}

impl Sim {
    /// The current state, for observers.
    pub fn state(&self) -> State<'_> {
        State {
            t: self.t,
            dt: self.dt,
            topology: &self.topology,
            x: &self.x,
            v: &self.v,
            h: &self.h,
            dv: &self.dv,
            leader_len: &self.leader_len,
            kind: &self.kind,
            collisions: &self.collisions,
        }
    }
}
