//! Driving a [`Sim`] through a run: sampling, metrics, progress.

use super::metrics::{Observer, Summary};
use super::Sim;

/// Samples of every vehicle at the output times, column-wise.
#[derive(Debug, Default, Clone)]
pub struct Trajectory {
    pub t: Vec<f64>,
    pub id: Vec<u32>,
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
    pub h: Vec<f64>,
}

impl Trajectory {
    fn record(&mut self, sim: &Sim) {
        for i in 0..sim.n {
            self.t.push(sim.t);
            self.id.push(i as u32);
            self.x.push(sim.position(i));
            self.v.push(sim.v[i]);
            self.a.push(sim.a[i]);
            self.h.push(sim.h[i]);
        }
    }

    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

pub struct RunSettings {
    pub duration: f64,
    pub warmup: f64,
    /// Sampling interval of the speed statistics and trajectories (s).
    pub interval: f64,
    pub record: bool,
    pub seed: u64,
}

/// Run to `duration`, sampling every `interval` (rounded to whole steps),
/// and report progress as a fraction in [0, 1] about 100 times.
pub fn run(sim: &mut Sim, s: &RunSettings, progress: &mut dyn FnMut(f64)) -> (Summary, Trajectory) {
    let total = (s.duration / sim.dt).round() as u64;
    let every = ((s.interval / sim.dt).round() as u64).max(1);
    let tick = (total / 100).max(1);
    let mut obs = Observer::new(sim, s.warmup);
    let mut traj = Trajectory::default();
    obs.every_step(sim);
    obs.sample(sim);
    if s.record {
        traj.record(sim);
    }
    for k in 1..=total {
        sim.step();
        obs.every_step(sim);
        if k % every == 0 {
            obs.sample(sim);
            if s.record {
                traj.record(sim);
            }
        }
        if k % tick == 0 {
            progress(k as f64 / total as f64);
        }
    }
    (obs.finish(sim, s.seed, s.duration), traj)
}
