//! Driving a [`Sim`] through a run: sampling, metrics, progress.

use super::metrics::{Observer, Summary};
use super::Sim;
use std::convert::Infallible;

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

/// The one driving loop of every run (`cavsim run`, and the cavsim side
/// of `sumo compare`, `couple` and `mirror`): step to `duration`, observe
/// every step and sample every `interval` (rounded to whole steps), and
/// call `each` with the state after step `k` (0: the initial state) and
/// whether it was sampled. An error from `each` ends the run.
pub fn drive<E>(
    sim: &mut Sim,
    (duration, interval): (f64, f64),
    obs: &mut Observer,
    mut each: impl FnMut(&Sim, u64, bool) -> Result<(), E>,
) -> Result<(), E> {
    let total = (duration / sim.dt).round() as u64;
    let every = ((interval / sim.dt).round() as u64).max(1);
    obs.every_step(&sim.state());
    obs.sample(&sim.state());
    each(sim, 0, true)?;
    // steps to the next sample, counted down: a 64-bit remainder every step
    // cost a 22-car run with its measures 2-3 %
    let mut to_sample = every;
    for k in 1..=total {
        // the per-step measures taken in the step's update pass; no watch
        // in the warm-up, which is not observed
        match obs.watch(sim.next_t()) {
            Some(watch) => {
                sim.step_watched(watch);
                obs.watched(&sim.state());
            }
            None => sim.step(),
        }
        to_sample -= 1;
        let sampled = to_sample == 0;
        if sampled {
            to_sample = every;
            obs.sample(&sim.state());
        }
        each(sim, k, sampled)?;
    }
    Ok(())
}

/// Run to `duration`, sampling every `interval` (rounded to whole steps),
/// and report progress as a fraction in [0, 1] about 100 times.
pub fn run(sim: &mut Sim, s: &RunSettings, progress: &mut dyn FnMut(f64)) -> (Summary, Trajectory) {
    let total = (s.duration / sim.dt).round() as u64;
    let tick = (total / 100).max(1);
    let mut to_tick = tick;
    let mut obs = Observer::new(&sim.state(), s.warmup);
    obs.set_threads(sim.threads());
    let mut traj = Trajectory::default();
    let done: Result<(), Infallible> = drive(
        sim,
        (s.duration, s.interval),
        &mut obs,
        |sim, k, sampled| {
            if sampled && s.record {
                traj.record(sim);
            }
            if k > 0 {
                to_tick -= 1;
                if to_tick == 0 {
                    to_tick = tick;
                    progress(k as f64 / total as f64);
                }
            }
            Ok(())
        },
    );
    let Ok(()) = done;
    (obs.finish(&sim.state(), s.seed, s.duration), traj)
}
