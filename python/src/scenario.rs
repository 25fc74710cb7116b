//! `run` and `check`: a scenario from a file or TOML text, validated as the CLI does,
//! run with the GIL released, its traces returned as the bytes of `f64` columns (which
//! the Python half wraps as numpy arrays without a copy).

use crate::convert::to_toml;
use crate::errors::scenario_error;
use eccentric_sim::output::{Figures, metrics_json, write_outputs_with};
use eccentric_sim::scenario::Scenario;
use pyo3::exceptions::{PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyByteArray;
use std::path::{Path, PathBuf};

/// Reads `source`: a file if `is_path`, else TOML text named `origin` in errors.
fn load(py: Python<'_>, source: &str, is_path: bool, origin: &str) -> PyResult<Scenario> {
    let parsed = if is_path {
        Scenario::from_file(Path::new(source))
    } else {
        Scenario::from_toml(source, Path::new(origin))
    };
    parsed.map_err(|e| scenario_error(py, &e))
}

/// One compensator's trace: its name, its column names and, per column, its values as
/// native-endian `f64` bytes (a `bytearray`, so that `numpy.frombuffer` gives a writable
/// array over it). Not the `numpy` crate: its `ndarray` turns on features of shared
/// dependencies (`matrixmultiply`'s `cgemm`), which would make CI compile the simulator
/// a second time for the package instead of reusing the main job's build.
type Trace<'py> = (String, Vec<String>, Vec<Bound<'py, PyByteArray>>);

fn column_bytes<'py>(py: Python<'py>, values: &[f64]) -> Bound<'py, PyByteArray> {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_ne_bytes()).collect();
    PyByteArray::new(py, &bytes)
}
/// One compensator's stop: its name, and the time and reason if it stopped early.
type StopInfo = (String, Option<(f64, String)>);

/// Runs a scenario (every compensator, in parallel, the GIL released) and returns
/// `(traces, metrics_json, stops)`; with `out`, also writes the files `eccentric run
/// --out` writes (with `figure = "none"`, those of `--figure none`). Wrapped by
/// `eccentric.run`.
#[pyfunction]
#[pyo3(signature = (source, is_path, origin, out=None, figure="png"))]
pub fn run<'py>(
    py: Python<'py>,
    source: &str,
    is_path: bool,
    origin: &str,
    out: Option<PathBuf>,
    figure: &str,
) -> PyResult<(Vec<Trace<'py>>, String, Vec<StopInfo>)> {
    let figures = match figure {
        "png" => Figures::Png,
        "none" => Figures::None,
        other => {
            return Err(PyValueError::new_err(format!(
                "figure: {other:?} is not one of \"png\", \"none\""
            )));
        }
    };
    let scenario = load(py, source, is_path, origin)?;
    let (runs, written) = py.detach(|| {
        let runs = scenario.run();
        let written = out.as_deref().map(|dir| {
            write_outputs_with(&scenario, &runs, dir, figures).map_err(|e| e.to_string())
        });
        (runs, written)
    });
    if let Some(Err(e)) = written {
        return Err(PyOSError::new_err(format!("writing the outputs: {e}")));
    }
    let metrics = serde_json::to_string(&metrics_json(&scenario, &runs))
        .map_err(|e| PyOSError::new_err(e.to_string()))?;
    let mut traces = Vec::with_capacity(runs.len());
    let mut stops = Vec::with_capacity(runs.len());
    for r in runs {
        let trace = &r.result.trace;
        let names = trace.specs().iter().map(|s| s.name.to_string()).collect();
        let columns = trace
            .specs()
            .iter()
            .map(|s| column_bytes(py, trace.column(&s.name).unwrap_or(&[])))
            .collect();
        stops.push((
            r.controller.clone(),
            r.result.stop.as_ref().map(|s| (s.t, s.reason.to_string())),
        ));
        traces.push((r.controller, names, columns));
    }
    Ok((traces, metrics, stops))
}

/// Validates a scenario without running it; raises `eccentric.ScenarioError`.
#[pyfunction]
pub fn check(py: Python<'_>, source: &str, is_path: bool, origin: &str) -> PyResult<()> {
    load(py, source, is_path, origin).map(|_| ())
}

/// A scenario given as a dict, written as TOML text (the scenario format is TOML; a dict
/// is its tables).
#[pyfunction]
pub fn toml_from_dict(scenario: &Bound<'_, PyAny>) -> PyResult<String> {
    match to_toml(scenario, "")? {
        toml::Value::Table(t) => {
            toml::to_string(&t).map_err(|e| PyTypeError::new_err(e.to_string()))
        }
        _ => Err(PyTypeError::new_err("a scenario dict must be a dict")),
    }
}
