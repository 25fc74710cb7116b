//! `identify`: a drive log's position-periodic disturbance, through the same library
//! calls as `eccentric identify` (`crates/eccentric-cli/src/identify.rs`): the options
//! into [`Options`], [`identify_file`], and `identify.json`'s content from
//! [`identify_json`]; with `out`, every file the CLI writes ([`write_identification`]).
//!
//! A pandas DataFrame is written to a CSV file by the Python half first (so that the
//! selection, comparison, counts and torque constant are applied by the one reader).

use crate::errors::{config_error_at, identify_error};
use eccentric_sim::identify::log::{Columns, Condition};
use eccentric_sim::identify::reference::read_reference;
use eccentric_sim::identify::report::{Export, OutputSpec, identify_json, write_identification};
use eccentric_sim::identify::{Options, Orders, identify_file};
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;
use std::path::PathBuf;

/// The rows of `table.csv` the CLI accepts (`--bins`).
const BINS: std::ops::RangeInclusive<usize> = 2..=1_000_000;

/// Identifies the log at `path` and returns `identify.json` as JSON text; `source`, if
/// given, replaces the file's name in the result (a DataFrame's temporary file). Wrapped
/// by `eccentric.identify`, which documents the arguments (the CLI's flags).
#[pyfunction]
#[pyo3(signature = (path, *, position, torque, velocity=None, time=None, sample_time=None, torque_constant=1.0, unit="unit of the torque column".to_owned(), inertia=None, counts_per_rev=None, orders=None, max_order=60, alpha=0.01, conditions=Vec::new(), compare=None, from_=None, to=None, skip_bad_rows=false, aec=true, bins=3600, export=Vec::new(), reference=None, out=None, source=None))]
#[allow(clippy::too_many_arguments)]
pub fn identify(
    py: Python<'_>,
    path: PathBuf,
    position: String,
    torque: String,
    velocity: Option<String>,
    time: Option<String>,
    sample_time: Option<f64>,
    torque_constant: f64,
    unit: String,
    inertia: Option<f64>,
    counts_per_rev: Option<f64>,
    orders: Option<Vec<u32>>,
    max_order: u32,
    alpha: f64,
    conditions: Vec<String>,
    compare: Option<String>,
    from_: Option<f64>,
    to: Option<f64>,
    skip_bad_rows: bool,
    aec: bool,
    bins: usize,
    export: Vec<String>,
    reference: Option<PathBuf>,
    out: Option<PathBuf>,
    source: Option<String>,
) -> PyResult<String> {
    let mut o = Options::new(Columns {
        position,
        velocity,
        torque,
        time,
    });
    o.log.sample_time = sample_time;
    o.log.torque_constant = torque_constant;
    o.log.counts_per_rev = counts_per_rev;
    o.log.conditions = conditions
        .iter()
        .map(|c| Condition::parse(c).map_err(|m| config_error_at(py, "where", &m)))
        .collect::<PyResult<_>>()?;
    o.log.from = from_;
    o.log.to = to;
    o.log.skip_bad_rows = skip_bad_rows;
    o.log.compare = compare;
    o.inertia = inertia;
    o.aec = aec;
    o.reference = match reference {
        Some(p) => Some(read_reference(&p).map_err(|m| config_error_at(py, "reference", &m))?),
        None => None,
    };
    o.orders = match orders {
        Some(v) => Orders::Given(v),
        None => Orders::Auto { max_order, alpha },
    };
    if !BINS.contains(&bins) {
        return Err(config_error_at(
            py,
            "bins",
            &format!("`bins` must be 2 … 1000000, got {bins}"),
        ));
    }
    let exports = export
        .iter()
        .map(|e| Export::parse(e).map_err(|m| config_error_at(py, "export", &m)))
        .collect::<PyResult<Vec<_>>>()?;
    let result = py.detach(|| identify_file(&path, &o, &mut |_| {}));
    let mut id = result.map_err(|e| identify_error(py, &e, source.as_deref(), &path))?;
    if let Some(s) = source {
        id.source = PathBuf::from(s);
    }
    if let Some(dir) = out {
        let spec = OutputSpec {
            bins,
            exports,
            unit: unit.clone(),
        };
        py.detach(|| write_identification(&id, &spec, &dir))
            .map_err(|e| PyOSError::new_err(format!("writing the outputs: {e}")))?;
    }
    serde_json::to_string(&identify_json(&id, &unit)).map_err(|e| PyOSError::new_err(e.to_string()))
}
