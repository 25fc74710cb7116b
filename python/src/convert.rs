//! Python values to and from the Rust ones: a dict to TOML, a Python scalar to a sweep
//! value, a sweep cell to a Python object.

use eccentric_sim::sweep::{Cell, Value};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// A Python value as TOML: dicts as tables, lists and tuples as arrays, and `bool`,
/// `int`, `float`, `str`. Anything else is a `TypeError` naming its key path.
pub fn to_toml(value: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    if let Ok(d) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!("{at}: a key of a scenario table must be a str"))
            })?;
            let path = if at.is_empty() {
                key.clone()
            } else {
                format!("{at}.{key}")
            };
            table.insert(key, to_toml(&v, &path)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for (i, v) in value.try_iter()?.enumerate() {
            out.push(to_toml(&v?, &format!("{at}[{i}]"))?);
        }
        return Ok(toml::Value::Array(out));
    }
    scalar(value)
        .map(|v| match v {
            Value::Integer(i) => toml::Value::Integer(i),
            Value::Float(f) => toml::Value::Float(f),
            Value::Boolean(b) => toml::Value::Boolean(b),
            Value::String(s) => toml::Value::String(s),
        })
        .map_err(|_| {
            PyTypeError::new_err(format!(
                "{at}: {} cannot be written in a scenario (use dict, list, bool, int, float or str)",
                value
                    .get_type()
                    .name()
                    .map_or_else(|_| "this value".into(), |n| n.to_string())
            ))
        })
}

/// A Python `bool`, `int`, `float` or `str` as a sweep value (numpy scalars too, through
/// `__index__` and `__float__`).
pub fn scalar(value: &Bound<'_, PyAny>) -> PyResult<Value> {
    // `bool` before `int`: in Python a bool is an int.
    if value.is_instance_of::<PyBool>() {
        return Ok(Value::Boolean(value.extract()?));
    }
    if value.is_instance_of::<PyInt>() {
        return Ok(Value::Integer(value.extract()?));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(Value::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(Value::String(value.extract()?));
    }
    if value.hasattr("__index__")? {
        return Ok(Value::Integer(value.call_method0("__index__")?.extract()?));
    }
    if value.hasattr("__float__")? {
        return Ok(Value::Float(value.call_method0("__float__")?.extract()?));
    }
    Err(PyTypeError::new_err("expected a bool, int, float or str"))
}

/// A sweep value as a Python object.
pub fn value_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        Value::Float(f) => f.into_pyobject(py)?.into_any(),
        Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::String(s) => s.into_pyobject(py)?.into_any(),
    })
}

/// A row's cell as a Python object (`None` for an empty cell).
pub fn cell_to_py<'py>(py: Python<'py>, c: &Cell) -> PyResult<Bound<'py, PyAny>> {
    Ok(match c {
        Cell::Empty => py.None().into_bound(py),
        Cell::Count(n) => n.into_pyobject(py)?.into_any(),
        Cell::Float(f) => f.into_pyobject(py)?.into_any(),
        Cell::Flag(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Cell::Text(s) => s.into_pyobject(py)?.into_any(),
        Cell::Value(v) => value_to_py(py, v)?,
    })
}
