//! `cavsim.Sim`: one simulation stepped from Python, its state read as
//! NumPy views of the engine's arrays and the CAVs' accelerations imposed
//! from outside ([`cavsim::sim::Sim::set_cav_accel`]).

use crate::{scenario_err, scenario_from};
use numpy::ndarray::ArrayView1;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

#[pyclass(module = "cavsim._cavsim")]
pub struct Sim {
    inner: cavsim::sim::Sim,
    seed: u64,
    name: String,
}

/// A read-only NumPy array over `data`, kept alive by `owner`. The engine's
/// arrays are allocated once at construction and never resized, so the
/// view stays valid while `owner` lives; it shows the current state.
fn view<'py>(data: &[f64], owner: &Bound<'py, Sim>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let a = ArrayView1::from(data);
    // SAFETY: `data` is a field of `owner`'s simulation, never reallocated
    let arr = unsafe { PyArray1::borrow_from_array(&a, owner.clone().into_any()) };
    let kw = PyDict::new(owner.py());
    kw.set_item("write", false)?;
    arr.call_method("setflags", (), Some(&kw))?;
    Ok(arr)
}

#[pymethods]
impl Sim {
    #[new]
    #[pyo3(signature = (kind, text, seed=None))]
    fn new(py: Python<'_>, kind: &str, text: &str, seed: Option<u64>) -> PyResult<Sim> {
        let sc = scenario_from(py, kind, text)?;
        let seed = seed.unwrap_or(sc.file().seed);
        let b = sc.build(seed).map_err(|e| scenario_err(py, &e))?;
        Ok(Sim {
            inner: b.sim,
            seed,
            name: sc.name,
        })
    }

    /// Advance `n` steps of `dt`.
    #[pyo3(signature = (n=1))]
    fn step(&mut self, py: Python<'_>, n: u64) {
        let sim = &mut self.inner;
        if n > 1000 {
            py.detach(|| (0..n).for_each(|_| sim.step()));
        } else {
            (0..n).for_each(|_| sim.step());
        }
    }

    /// The current state: time `t`, and read-only views (no copy) of the
    /// unwrapped front-bumper positions `x`, speeds `v`, accelerations of
    /// the last step `a` and headways `h` (front to front); `position` is
    /// `x` reduced onto the ring (a copy).
    fn state<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        let py = slf.py();
        let me = slf.borrow();
        let s = &me.inner;
        let d = PyDict::new(py);
        d.set_item("t", s.t)?;
        d.set_item("x", view(&s.x, slf)?)?;
        d.set_item("v", view(&s.v, slf)?)?;
        d.set_item("a", view(&s.a, slf)?)?;
        d.set_item("h", view(&s.h, slf)?)?;
        let pos: Vec<f64> = (0..s.n).map(|i| s.position(i)).collect();
        d.set_item("position", PyArray1::from_vec(py, pos))?;
        Ok(d)
    }

    /// Impose the CAVs' accelerations (m/s^2, one per CAV in index order)
    /// for the next step; clipped to each CAV's bounds. Raises ValueError
    /// for a wrong count or a value that is not finite.
    fn set_cav_accel(&mut self, accel: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let a = accel.as_slice()?;
        self.inner.set_cav_accel(a).map_err(PyValueError::new_err)
    }

    /// The `v*` each CAV was given in the last step (in index order).
    fn v_star(&self) -> Vec<f64> {
        let s = &self.inner;
        s.cav_indices().iter().map(|&i| s.v_star_of(i)).collect()
    }

    /// Each vehicle's acceleration bounds `(accel_min, accel_max)` (m/s^2).
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (0..self.inner.n).map(|i| self.inner.bounds(i)).unzip()
    }

    #[getter]
    fn cav_indices(&self) -> Vec<usize> {
        self.inner.cav_indices().to_vec()
    }

    #[getter]
    fn kinds(&self) -> Vec<&'static str> {
        self.inner.kind.iter().map(|k| k.as_str()).collect()
    }

    #[getter]
    fn n(&self) -> usize {
        self.inner.n
    }

    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }

    #[getter]
    fn t(&self) -> f64 {
        self.inner.t
    }

    #[getter]
    fn steps(&self) -> u64 {
        self.inner.steps
    }

    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// Collisions so far, as `(t, follower, leader)`.
    #[getter]
    fn collisions(&self) -> Vec<(f64, usize, usize)> {
        let c = &self.inner.collisions;
        c.iter().map(|c| (c.t, c.follower, c.leader)).collect()
    }
}
