//! `eccentric._eccentric`: the native half of the Python package `eccentric`.
//!
//! The package's public API is `eccentric/__init__.py`, which wraps these functions
//! (turning traces into pandas DataFrames, sweep points into picklable objects) and
//! re-exports the compensator classes. One file per concept:
//!
//! * [`scenario`] — `run` and `check` of a scenario file, TOML text or dict;
//! * [`sweep`] — the points of a parameter grid, and the rows of one point;
//! * [`compensators`] — the core compensators as classes stepped from Python;
//! * [`errors`] and [`convert`] — Python's exceptions and values for the Rust ones.
//!
//! * [`identify`] — a drive log's periodic disturbance, `identify.json` as the CLI's;
#![forbid(unsafe_code)]

pub mod compensators;
pub mod convert;
pub mod errors;
pub mod identify;
pub mod scenario;
pub mod sweep;

use pyo3::prelude::*;

/// The native part of `eccentric` (use the package `eccentric`, not this module).
#[pymodule]
mod _eccentric {
    #[pymodule_export]
    use super::compensators::{
        Aec, Afc, FrictionFeedforward, HarmonicAfc, LookupTable, OutputCompensator, Pi,
        PyCompensator, Repetitive, VelocityCompensator,
    };
    #[pymodule_export]
    use super::identify::identify;
    #[pymodule_export]
    use super::scenario::{check, run, toml_from_dict};
    #[pymodule_export]
    use super::sweep::{sweep_point_rows, sweep_point_text, sweep_points};

    use pyo3::prelude::*;

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        m.add("__version__", env!("CARGO_PKG_VERSION"))
    }
}
