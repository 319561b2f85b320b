//! The Rust side of the Gymnasium environments (python/cavsim/envs.py):
//! `num_envs` independent episodes of one scenario, stepped in one call and
//! across cores (rayon), each observing its CAVs and imposing their
//! accelerations. A single environment is the same core with one episode,
//! so a vectorised run and single runs share every line that computes.

use crate::{scenario_err, scenario_from};
use cavsim::scenario::Scenario;
use cavsim::sim::Sim;
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rayon::prelude::*;

/// Per CAV: own speed, headway (front to front), leader speed, `v*`.
const OBS: usize = 4;

/// The reward's weights: `mean_speed - speed_std - fuel - collision`
/// terms, each times its weight (python/cavsim/envs.py documents them).
#[derive(Clone, Copy)]
struct Weights {
    mean_speed: f64,
    speed_std: f64,
    fuel: f64,
    collision: f64,
}

struct Episode {
    sim: Sim,
    seed: u64,
    steps: u64,
    collisions: usize,
    done: bool,
}

/// SplitMix64: the next episode's seed from the last one's, when a reset
/// names none (the same rule in single and vectorised environments).
fn next_seed(seed: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[pyclass(module = "cavsim._cavsim")]
pub struct EnvCore {
    sc: Scenario,
    eps: Vec<Episode>,
    warmup: u64,
    length: u64,
    substeps: u32,
    weights: Weights,
    stop_on_collision: bool,
    cavs: Vec<usize>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// The last step's actions, one row per episode.
    acts: Vec<f64>,
}

impl EnvCore {
    /// A new episode for `seed`: drawn, then driven by the scenario's own
    /// laws through the warm-up.
    fn episode(&self, seed: u64) -> Result<Episode, cavsim::scenario::ScenarioError> {
        let mut sim = self.sc.build(seed)?.sim;
        for _ in 0..self.warmup {
            sim.step();
        }
        let collisions = sim.collisions.len();
        Ok(Episode {
            sim,
            seed,
            steps: 0,
            collisions,
            done: false,
        })
    }

    /// An episode's step, or its new start when it ended in the last one.
    fn step_episode(&self, e: &mut Episode, accel: &[f64]) -> Result<(f64, bool, bool), String> {
        if e.done {
            *e = self.episode(next_seed(e.seed)).map_err(|x| x.to_string())?;
            return Ok((0.0, false, false));
        }
        self.advance(e, accel)
    }

    /// The actions of a step into `acts`: a contiguous float64 or float32
    /// NumPy array (read without a copy), else any sequence of numbers.
    fn read_actions(&mut self, a: &Bound<'_, PyAny>) -> PyResult<()> {
        let want = self.eps.len() * self.cavs.len();
        self.acts.clear();
        if let Ok(arr) = a.cast::<PyArrayDyn<f64>>() {
            // SAFETY: read at once, while the GIL is held
            if let Ok(s) = unsafe { arr.as_slice() } {
                self.acts.extend_from_slice(s);
            }
        } else if let Ok(arr) = a.cast::<PyArrayDyn<f32>>() {
            // SAFETY: as above
            if let Ok(s) = unsafe { arr.as_slice() } {
                self.acts.extend(s.iter().map(|&x| x as f64));
            }
        }
        if self.acts.is_empty() {
            let np = a.py().import("numpy")?;
            let flat = np.call_method1("ravel", (a,))?;
            self.acts = flat.call_method0("tolist")?.extract()?;
        }
        if self.acts.len() != want {
            return Err(PyValueError::new_err(format!(
                "{} actions, expected {want} ({} environments x {} CAVs)",
                self.acts.len(),
                self.eps.len(),
                self.cavs.len()
            )));
        }
        Ok(())
    }

    fn observe(cavs: &[usize], sim: &Sim, out: &mut [f32]) {
        for (k, &i) in cavs.iter().enumerate() {
            let lead = sim.leader_of(i).unwrap_or(i);
            let o = &mut out[k * OBS..(k + 1) * OBS];
            o[0] = sim.v[i] as f32;
            o[1] = sim.h[i] as f32;
            o[2] = sim.v[lead] as f32;
            o[3] = sim.v_star_of(i) as f32;
        }
    }

    /// One environment step of episode `e`: `substeps` engine steps with
    /// `accel` imposed; returns (reward, terminated, truncated).
    fn advance(&self, e: &mut Episode, accel: &[f64]) -> Result<(f64, bool, bool), String> {
        for _ in 0..self.substeps {
            e.sim.set_cav_accel(accel)?;
            e.sim.step();
        }
        e.steps += 1;
        let s = &e.sim;
        let n = s.n as f64;
        let mean = s.v.iter().sum::<f64>() / n;
        let var = s.v.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
        // tractive power per unit mass (W/kg), a fuel proxy
        let fuel =
            s.v.iter()
                .zip(&s.a)
                .map(|(v, a)| v * a.max(0.0))
                .sum::<f64>()
                / n;
        let hits = s.collisions.len() - e.collisions;
        e.collisions = s.collisions.len();
        let w = self.weights;
        let reward = w.mean_speed * mean
            - w.speed_std * var.sqrt()
            - w.fuel * fuel
            - w.collision * hits as f64;
        let terminated = self.stop_on_collision && hits > 0;
        let truncated = e.steps >= self.length;
        e.done = terminated || truncated;
        Ok((reward, terminated, truncated))
    }
}

type StepOut<'py> = (
    Bound<'py, PyArray3<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
);

#[pymethods]
impl EnvCore {
    /// `num_envs` episodes of a scenario (`kind`, `text` as for `run`):
    /// `warmup` s under the scenario's laws, then `length` environment
    /// steps of `substeps` engine steps each.
    #[new]
    #[pyo3(signature = (kind, text, num_envs, warmup, length, substeps, weights, stop_on_collision))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        kind: &str,
        text: &str,
        num_envs: usize,
        warmup: f64,
        length: u64,
        substeps: u32,
        weights: (f64, f64, f64, f64),
        stop_on_collision: bool,
    ) -> PyResult<EnvCore> {
        let sc = scenario_from(py, kind, text)?;
        if num_envs == 0 || length == 0 || substeps == 0 {
            return Err(PyValueError::new_err(
                "num_envs, the episode length and substeps must be at least 1",
            ));
        }
        if !(warmup >= 0.0 && warmup.is_finite()) {
            return Err(PyValueError::new_err("warmup must be finite and >= 0"));
        }
        let probe = sc.build(sc.file().seed).map_err(|e| scenario_err(py, &e))?;
        let cavs = probe.sim.cav_indices().to_vec();
        if cavs.is_empty() {
            return Err(PyValueError::new_err(
                "the scenario has no CAV to control (add a [cav] section)",
            ));
        }
        let (lo, hi): (Vec<f64>, Vec<f64>) = cavs.iter().map(|&i| probe.sim.bounds(i)).unzip();
        if lo.iter().chain(&hi).any(|b| !b.is_finite()) {
            return Err(PyValueError::new_err(
                "the CAVs need finite bounds (cav.accel_min and cav.accel_max) to form the action space",
            ));
        }
        let (mean_speed, speed_std, fuel, collision) = weights;
        let mut core = EnvCore {
            warmup: (warmup / probe.sim.dt).round() as u64,
            sc,
            eps: Vec::new(),
            length,
            substeps,
            weights: Weights {
                mean_speed,
                speed_std,
                fuel,
                collision,
            },
            stop_on_collision,
            cavs,
            lo,
            hi,
            acts: Vec::new(),
        };
        let first = core
            .episode(core.sc.file().seed)
            .map_err(|e| scenario_err(py, &e))?;
        core.eps.push(first);
        for k in 1..num_envs {
            let e = core.episode(core.sc.file().seed + k as u64);
            core.eps.push(e.map_err(|e| scenario_err(py, &e))?);
        }
        Ok(core)
    }

    /// Start new episodes: `seeds[k]` for episode `k`, or, where `None`,
    /// the seed that follows its last one. Returns the observations.
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        if seeds.len() != self.eps.len() {
            return Err(PyValueError::new_err("one seed (or None) per environment"));
        }
        let me = &*self;
        let fresh: Vec<_> = py.detach(|| {
            seeds
                .par_iter()
                .zip(&me.eps)
                .map(|(s, e)| me.episode(s.unwrap_or_else(|| next_seed(e.seed))))
                .collect()
        });
        for (k, e) in fresh.into_iter().enumerate() {
            self.eps[k] = e.map_err(|e| scenario_err(py, &e))?;
        }
        Ok(self.observations(py))
    }

    /// One step of every episode with `actions[k, j]` the acceleration of
    /// episode `k`'s CAV `j` (a float32 or float64 array of `num_envs *
    /// cavs` values, any shape). An episode that ended in the last call
    /// starts anew instead (seed: the next of its last), its reward 0 and
    /// both flags false (Gymnasium's next-step autoreset).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<StepOut<'py>> {
        self.read_actions(actions)?;
        let (m, e) = (self.cavs.len(), self.eps.len());
        let mut obs = vec![0f32; e * m * OBS];
        let mut out = vec![(0.0, false, false); e];
        let mut eps = std::mem::take(&mut self.eps);
        let me = &*self;
        let res = py.detach(|| {
            // one task per core, not per episode, and none below 32
            // episodes a task: an episode step is about half a microsecond,
            // less than waking a thread (16 episodes stepped 2.2 times
            // faster on one thread than on two)
            let tasks = rayon::current_num_threads().min(e / 32).max(1);
            let per = e.div_ceil(tasks);
            eps.par_chunks_mut(per)
                .zip(obs.par_chunks_mut(per * m * OBS))
                .zip(out.par_chunks_mut(per))
                .enumerate()
                .try_for_each(|(c, ((eps, obs), out))| {
                    for (j, ep) in eps.iter_mut().enumerate() {
                        let k = c * per + j;
                        out[j] = me.step_episode(ep, &me.acts[k * m..(k + 1) * m])?;
                        Self::observe(&me.cavs, &ep.sim, &mut obs[j * m * OBS..(j + 1) * m * OBS]);
                    }
                    Ok::<(), String>(())
                })
        });
        self.eps = eps;
        res.map_err(PyValueError::new_err)?;
        let obs = Array3::from_shape_vec((e, m, OBS), obs).expect("sized above");
        Ok((
            obs.into_pyarray(py),
            PyArray1::from_iter(py, out.iter().map(|o| o.0)),
            PyArray1::from_iter(py, out.iter().map(|o| o.1)),
            PyArray1::from_iter(py, out.iter().map(|o| o.2)),
        ))
    }

    /// [`EnvCore::step`] of a single environment: `(observation, reward,
    /// terminated, truncated)` as one episode's array and Python scalars.
    fn step1<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray2<f32>>, f64, bool, bool)> {
        self.read_actions(actions)?;
        let m = self.cavs.len();
        let mut eps = std::mem::take(&mut self.eps);
        let r = self.step_episode(&mut eps[0], &self.acts[..m]);
        self.eps = eps;
        let (reward, term, trunc) = r.map_err(PyValueError::new_err)?;
        let mut obs = Array2::<f32>::zeros((m, OBS));
        let buf = obs.as_slice_mut().expect("a fresh array is contiguous");
        Self::observe(&self.cavs, &self.eps[0].sim, buf);
        Ok((obs.into_pyarray(py), reward, term, trunc))
    }

    /// Every episode's observations, shape `(num_envs, cavs, 4)`.
    fn observations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f32>> {
        let m = self.cavs.len();
        let arr = PyArray3::<f32>::zeros(py, [self.eps.len(), m, OBS], false);
        {
            let mut w = arr.readwrite();
            let buf = w.as_slice_mut().expect("a fresh array is contiguous");
            for (k, e) in self.eps.iter().enumerate() {
                Self::observe(&self.cavs, &e.sim, &mut buf[k * m * OBS..(k + 1) * m * OBS]);
            }
        }
        arr
    }

    /// Per episode: its seed, steps taken, collisions since its start,
    /// mean and std of the speeds now.
    fn info(&self) -> Vec<(u64, u64, usize, f64, f64)> {
        self.eps
            .iter()
            .map(|e| {
                let v = &e.sim.v;
                let n = v.len() as f64;
                let mean = v.iter().sum::<f64>() / n;
                let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
                (e.seed, e.steps, e.sim.collisions.len(), mean, var.sqrt())
            })
            .collect()
    }

    /// The CAVs' acceleration bounds (m/s^2), in index order.
    #[getter]
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (self.lo.clone(), self.hi.clone())
    }

    #[getter]
    fn cav_indices(&self) -> Vec<usize> {
        self.cavs.clone()
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.eps.len()
    }

    #[getter]
    fn dt(&self) -> f64 {
        self.eps[0].sim.dt * self.substeps as f64
    }

    /// Vehicles per episode, their count and the ring's length (None on a
    /// straight road).
    #[getter]
    fn vehicles(&self) -> usize {
        self.eps[0].sim.n
    }

    #[getter]
    fn ring_length(&self) -> Option<f64> {
        match self.sc.file().road {
            cavsim::scenario::Road::Ring { length } => Some(length),
            cavsim::scenario::Road::Straight => None,
        }
    }
}
