//! The points of a parameter grid for Python (to map with Dask or Ray), and the rows of
//! one point: the rows `eccentric sweep` writes into `sweep.csv`.

use crate::convert::{cell_to_py, scalar, value_to_py};
use crate::errors::{scenario_error, sweep_error};
use eccentric_sim::sweep::{self, Axis, Columns, Grid, Shard, SweepError, Value};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::path::Path;

/// One axis from Python: a CLI-style spec string (`"1,2,5"`, `"5:40:5"`) or an iterable
/// of scalars.
fn axis(py: Python<'_>, path: &str, values: &Bound<'_, PyAny>) -> PyResult<Axis> {
    let parsed = if let Ok(s) = values.cast::<PyString>() {
        let spec = format!("{path}={}", s.to_str()?);
        Axis::parse(&spec).map_err(|message| SweepError::Set { spec, message })
    } else {
        let mut out = Vec::new();
        for v in values.try_iter()? {
            out.push(scalar(&v?)?);
        }
        Axis::new(path, out).map_err(|message| SweepError::Set {
            spec: path.to_owned(),
            message,
        })
    };
    parsed.map_err(|e| sweep_error(py, &e))
}

/// A point as `(index, values, seed)`.
type PointTuple<'py> = (usize, Vec<Bound<'py, PyAny>>, Option<u64>);

/// The points of the grid of `axes` over the scenario `text` (from `origin`), with
/// `seeds` noise seeds, in `shard` (`(k, n)`), each validated as `eccentric sweep`
/// validates them. Returns `(header, paths, points)`. Wrapped by `eccentric.sweep`.
#[pyfunction]
#[pyo3(signature = (text, origin, axes, seeds=None, shard=None))]
pub fn sweep_points<'py>(
    py: Python<'py>,
    text: &str,
    origin: &str,
    axes: Vec<(String, Bound<'py, PyAny>)>,
    seeds: Option<u64>,
    shard: Option<(usize, usize)>,
) -> PyResult<(Vec<String>, Vec<String>, Vec<PointTuple<'py>>)> {
    let axes = axes
        .iter()
        .map(|(p, v)| axis(py, p, v))
        .collect::<PyResult<Vec<_>>>()?;
    let shard = match shard {
        None => Shard::WHOLE,
        Some((k, n)) => Shard::parse(&format!("{k}/{n}")).map_err(|e| sweep_error(py, &e))?,
    };
    let paths = axes.iter().map(|a| a.path.clone()).collect();
    let grid = py
        .detach(|| {
            let grid = Grid::new(text, Path::new(origin), axes, seeds)?;
            grid.validate(shard.range(grid.len()))?;
            Ok::<_, SweepError>(grid)
        })
        .map_err(|e| sweep_error(py, &e))?;
    let mut points = Vec::new();
    for i in shard.range(grid.len()) {
        let p = grid.point(i);
        let values = p
            .values
            .iter()
            .map(|v| value_to_py(py, v))
            .collect::<PyResult<_>>()?;
        points.push((p.index, values, p.seed));
    }
    Ok((grid.columns().header(), paths, points))
}

/// Runs one point (the scenario `text` with `assignments` and `seed` written into it)
/// and returns its rows as dicts with the columns of `sweep.csv`. Wrapped by
/// `eccentric.SweepPoint.run`.
#[pyfunction]
#[pyo3(signature = (text, origin, index, assignments, seed=None))]
pub fn sweep_point_rows<'py>(
    py: Python<'py>,
    text: &str,
    origin: &str,
    index: usize,
    assignments: Vec<(String, Bound<'py, PyAny>)>,
    seed: Option<u64>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let values: Vec<(String, Value)> = assignments
        .iter()
        .map(|(p, v)| Ok((p.clone(), scalar(v)?)))
        .collect::<PyResult<_>>()?;
    let pairs: Vec<(&str, &Value)> = values.iter().map(|(p, v)| (p.as_str(), v)).collect();
    let point_text = sweep::point_text(text, &pairs, seed).map_err(|e| sweep_error(py, &e))?;
    let scenario = eccentric_sim::scenario::Scenario::from_toml(&point_text, Path::new(origin))
        .map_err(|e| scenario_error(py, &e))?;
    let paths: Vec<String> = values.iter().map(|(p, _)| p.clone()).collect();
    let columns = Columns::of(&scenario, &paths, seed.is_some());
    let point = sweep::Point {
        index,
        values: values.into_iter().map(|(_, v)| v).collect(),
        seed,
    };
    let rows = py
        .detach(|| sweep::point_rows(&scenario, &columns, &point, None))
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))?;
    let header = columns.header();
    rows.iter()
        .map(|row| {
            let d = PyDict::new(py);
            for (name, cell) in header.iter().zip(row) {
                d.set_item(name, cell_to_py(py, cell)?)?;
            }
            Ok(d)
        })
        .collect()
}

/// The scenario text of a point: `text` with `assignments` and `seed` written into it.
#[pyfunction]
#[pyo3(signature = (text, assignments, seed=None))]
pub fn sweep_point_text(
    py: Python<'_>,
    text: &str,
    assignments: Vec<(String, Bound<'_, PyAny>)>,
    seed: Option<u64>,
) -> PyResult<String> {
    let values: Vec<(String, Value)> = assignments
        .iter()
        .map(|(p, v)| Ok((p.clone(), scalar(v)?)))
        .collect::<PyResult<_>>()?;
    let pairs: Vec<(&str, &Value)> = values.iter().map(|(p, v)| (p.as_str(), v)).collect();
    sweep::point_text(text, &pairs, seed).map_err(|e| sweep_error(py, &e))
}
