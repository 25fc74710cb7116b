//! The Rust errors as the Python exceptions of `eccentric._errors` (defined in Python,
//! so that they carry attributes and pickle like any exception).

use eccentric::ConfigError;
use eccentric_sim::identify::IdentifyError;
use eccentric_sim::identify::log::LogError;
use eccentric_sim::scenario::ScenarioError;
use eccentric_sim::sweep::SweepError;
use pyo3::prelude::*;

/// An instance of `eccentric._errors.<class>` built from `args`, as a `PyErr`.
fn raise<'py, A>(py: Python<'py>, class: &str, args: A) -> PyErr
where
    A: pyo3::call::PyCallArgs<'py>,
{
    match py
        .import("eccentric._errors")
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.call1(args))
    {
        Ok(exception) => PyErr::from_value(exception),
        Err(e) => e,
    }
}

/// `eccentric.ScenarioError(message, path, line, column, field, reason)`; `message` is
/// what the CLI prints after `error: `.
pub fn scenario_error(py: Python<'_>, e: &ScenarioError) -> PyErr {
    let message = e.to_string();
    match e {
        ScenarioError::Io { file, message: why } => raise(
            py,
            "ScenarioError",
            (
                message,
                file.display().to_string(),
                None::<usize>,
                None::<usize>,
                None::<String>,
                why.clone(),
            ),
        ),
        ScenarioError::Invalid {
            file,
            line,
            column,
            field,
            message: why,
        } => raise(
            py,
            "ScenarioError",
            (
                message,
                file.display().to_string(),
                *line,
                *column,
                field.clone(),
                why.clone(),
            ),
        ),
    }
}

/// `eccentric.SweepError(message)`, or the `ScenarioError` of the scenario itself.
pub fn sweep_error(py: Python<'_>, e: &SweepError) -> PyErr {
    match e {
        SweepError::Scenario(s) => scenario_error(py, s),
        other => raise(py, "SweepError", (other.to_string(),)),
    }
}

/// `eccentric.ConfigError(message, field)`, a `ValueError` naming the parameter.
pub fn config_error(py: Python<'_>, e: &ConfigError) -> PyErr {
    config_error_at(py, e.field(), &e.to_string())
}

/// `eccentric.ConfigError(message, field)` for a parameter refused by the binding
/// itself (an unknown mode, a missing pair of values).
pub fn config_error_at(py: Python<'_>, field: &str, message: &str) -> PyErr {
    raise(py, "ConfigError", (message.to_owned(), field.to_owned()))
}

/// The keyword of `eccentric.identify` for a flag of `eccentric identify`
/// (`--sample-time` → `sample_time`, `--from` → `from_`).
fn keyword(flag: &str) -> String {
    match flag.trim_start_matches('-') {
        "from" => "from_".to_owned(),
        "no-aec" => "aec".to_owned(),
        "where" => "where".to_owned(),
        f => f.replace('-', "_"),
    }
}

/// An identification refused: a bad option as `eccentric.ConfigError` naming the
/// keyword, a bad log as `eccentric.IdentifyError(message, path, line, column)`; the
/// message is the CLI's (with `source` for the file's name, where given: a DataFrame's
/// temporary file).
pub fn identify_error(
    py: Python<'_>,
    e: &IdentifyError,
    source: Option<&str>,
    file: &std::path::Path,
) -> PyErr {
    let name = |p: &std::path::Path| match source {
        Some(s) => s.to_owned(),
        None => p.display().to_string(),
    };
    let message = match source {
        Some(s) => e.to_string().replace(&file.display().to_string(), s),
        None => e.to_string(),
    };
    match e {
        IdentifyError::Option { flag, .. } => config_error_at(py, &keyword(flag), &message),
        IdentifyError::Log(LogError::At {
            file, line, column, ..
        }) => raise(
            py,
            "IdentifyError",
            (message, name(file), Some(*line), Some(*column)),
        ),
        IdentifyError::Log(LogError::Io { file, .. } | LogError::File { file, .. })
        | IdentifyError::Data { file, .. } => raise(
            py,
            "IdentifyError",
            (message, name(file), None::<u64>, None::<usize>),
        ),
    }
}
