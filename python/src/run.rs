//! `cavsim.run`: one scenario run, its summary as summary.json has it and
//! its trajectories as NumPy arrays.

use crate::{runtime_err, scenario_err, scenario_from};
use cavsim::sim::run::RunSettings;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Run a scenario: `(summary JSON text, trajectory columns)`. `seed`
/// overrides the scenario's; `trajectories` its `output.trajectories`.
#[pyfunction]
#[pyo3(signature = (kind, text, seed=None, trajectories=None))]
pub fn run<'py>(
    py: Python<'py>,
    kind: &str,
    text: &str,
    seed: Option<u64>,
    trajectories: Option<bool>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let sc = scenario_from(py, kind, text)?;
    let seed = seed.unwrap_or(sc.file().seed);
    let mut b = sc.build(seed).map_err(|e| scenario_err(py, &e))?;
    let settings = RunSettings {
        duration: b.duration,
        warmup: b.warmup,
        interval: b.interval,
        record: trajectories.unwrap_or(b.trajectories),
        seed,
    };
    let (summary, traj) = py.detach(|| cavsim::sim::run::run(&mut b.sim, &settings, &mut |_| {}));
    let extra = cavsim::cli::run::run_extra(&sc, &b);
    let json = cavsim::report::run_output::summary_json(&b.sim, &summary, extra)
        .and_then(|j| cavsim::report::with_provenance(&j))
        .map_err(runtime_err)?;
    let cols = PyDict::new(py);
    cols.set_item("t", PyArray1::from_vec(py, traj.t))?;
    cols.set_item("id", PyArray1::from_vec(py, traj.id))?;
    cols.set_item("x", PyArray1::from_vec(py, traj.x))?;
    cols.set_item("v", PyArray1::from_vec(py, traj.v))?;
    cols.set_item("a", PyArray1::from_vec(py, traj.a))?;
    cols.set_item("h", PyArray1::from_vec(py, traj.h))?;
    let text = serde_json::to_string(&json).map_err(|e| runtime_err(e.into()))?;
    Ok((text, cols))
}
