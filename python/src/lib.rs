//! `cavsim._cavsim`, the Rust side of the Python package `cavsim`
//! (python/cavsim/ wraps it). Scenarios are parsed and validated by the
//! library's own [`Scenario`], so a bad key raises the message the CLI
//! prints; runs reuse `cavsim run`'s summary code, so their figures are
//! summary.json's.

mod env;
mod run;
mod sim;

use cavsim::scenario::{Scenario, ScenarioError as LibError};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::path::Path;

/// As the `cavsim` binary: large blocks on transparent huge pages.
#[global_allocator]
static ALLOC: cavsim::sim::HugePages = cavsim::sim::HugePages;

pyo3::create_exception!(
    _cavsim,
    ScenarioError,
    PyValueError,
    "A scenario that does not parse or validate; `key` names the key (or \
     `line:column`), `file` the file, as in the CLI's message."
);

/// A scenario error as a Python `ScenarioError` with `file` and `key`.
pub(crate) fn scenario_err(py: Python<'_>, e: &LibError) -> PyErr {
    let err = ScenarioError::new_err(e.to_string());
    let v = err.value(py);
    // attributes of a fresh exception object: setting them cannot fail
    let _ = v.setattr("key", e.at.clone());
    let _ = v.setattr("file", e.file.display().to_string());
    let _ = v.setattr("message", e.msg.clone());
    err
}

/// Any other error (reading, writing) as a `RuntimeError` with its chain.
pub(crate) fn runtime_err(e: anyhow::Error) -> PyErr {
    pyo3::exceptions::PyRuntimeError::new_err(format!("{e:#}"))
}

/// The scenario a Python argument names: `kind` is `path` (a file),
/// `toml` (scenario text) or `json` (a dict, as JSON text, turned into
/// TOML so that the file's validation applies unchanged).
pub(crate) fn scenario_from(py: Python<'_>, kind: &str, text: &str) -> PyResult<Scenario> {
    let parsed = match kind {
        "path" => Scenario::load(Path::new(text)),
        "toml" => Scenario::parse(text, Path::new("<string>")),
        "json" => from_json(text),
        _ => {
            return Err(PyValueError::new_err(format!(
                "unknown scenario kind {kind}"
            )))
        }
    };
    parsed.map_err(|e| scenario_err(py, &e))
}

fn from_json(text: &str) -> Result<Scenario, LibError> {
    let name = Path::new("<dict>");
    let fail = |msg: String| LibError {
        file: name.to_path_buf(),
        at: None,
        msg,
    };
    let value: toml::Value =
        serde_json::from_str(text).map_err(|e| fail(format!("not a scenario table: {e}")))?;
    let toml = toml::to_string(&value).map_err(|e| fail(format!("not a scenario table: {e}")))?;
    Scenario::parse(&toml, name).map_err(|mut e| {
        // a type error is located in the TOML made from the dict, whose
        // line numbers mean nothing to the caller: name the key instead
        let line = e.at.as_deref().and_then(|a| a.split_once(':'));
        let line = line.and_then(|(l, _)| l.parse::<usize>().ok());
        if let Some(key) = line.and_then(|n| key_at(&toml, n)) {
            e.at = Some(key);
        }
        e
    })
}

/// The dotted key that line `n` (from 1) of generated TOML sets: its
/// table's header and its own key.
fn key_at(toml: &str, n: usize) -> Option<String> {
    let lines: Vec<&str> = toml.lines().collect();
    let (key, _) = lines.get(n.checked_sub(1)?)?.split_once('=')?;
    let key = key.trim().trim_matches('"');
    let table = lines[..n - 1]
        .iter()
        .rev()
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').to_string());
    Some(match table {
        Some(t) => format!("{t}.{key}"),
        None => key.to_string(),
    })
}

/// A scenario as a dict (JSON text): `kind` and `text` as in
/// [`scenario_from`], with the file's syntax checked but not its schema.
#[pyfunction]
fn scenario_dict(py: Python<'_>, kind: &str, text: &str) -> PyResult<String> {
    let (body, file) = match kind {
        "path" => (
            std::fs::read_to_string(text).map_err(|e| {
                pyo3::exceptions::PyOSError::new_err(format!("cannot read {text}: {e}"))
            })?,
            text,
        ),
        _ => (text.to_string(), "<string>"),
    };
    let value: toml::Value = toml::from_str(&body).map_err(|e| {
        let err = LibError {
            file: file.into(),
            at: None,
            msg: e.message().trim().to_string(),
        };
        scenario_err(py, &err)
    })?;
    serde_json::to_string(&value).map_err(|e| runtime_err(e.into()))
}

/// Check a scenario (parse, validate, and draw it for its seed, as
/// `cavsim check` does).
#[pyfunction]
fn check(py: Python<'_>, kind: &str, text: &str) -> PyResult<()> {
    let sc = scenario_from(py, kind, text)?;
    sc.build(sc.file().seed)
        .map_err(|e| scenario_err(py, &e))
        .map(|_| ())
}

/// The embedded default scenarios, by name.
#[pyfunction]
fn embedded(name: &str) -> PyResult<&'static str> {
    match name {
        "sugiyama_ring" => Ok(cavsim::cli::run::DEFAULT_SCENARIO),
        "ring_one_cav" => Ok(include_str!("../../scenarios/ring_one_cav.toml")),
        "platoon_sine" => Ok(include_str!("../../scenarios/platoon_sine.toml")),
        _ => Err(PyValueError::new_err(format!(
            "no embedded scenario {name}"
        ))),
    }
}

/// Run a `cavsim` command in this process, as the binary would with
/// `args` (without the program name); its files are its result. A
/// scenario error raises `ScenarioError`, bad arguments `ValueError` with
/// clap's message, any other failure `RuntimeError`.
#[pyfunction]
fn command(py: Python<'_>, args: Vec<String>) -> PyResult<()> {
    use clap::Parser;
    let argv = std::iter::once("cavsim".to_string()).chain(args);
    let cli = cavsim::cli::app::Cli::try_parse_from(argv)
        .map_err(|e| PyValueError::new_err(e.render().to_string()))?;
    py.detach(|| cavsim::cli::app::dispatch(&cli))
        .map_err(|e| match e.downcast_ref::<LibError>() {
            Some(se) => scenario_err(py, se),
            None => runtime_err(e),
        })
}

#[pymodule]
fn _cavsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(scenario_dict, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(command, m)?)?;
    m.add_function(wrap_pyfunction!(embedded, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_class::<sim::Sim>()?;
    m.add_class::<env::EnvCore>()?;
    Ok(())
}
