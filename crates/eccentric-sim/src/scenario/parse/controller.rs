//! `[[controller]]`: the compensators of a scenario, each dispatched on its `type` to
//! the parser of its own file, which builds its configuration through the core's
//! validated constructors.

use super::{
    Check, Dispatch, aec, afc, dispatch, harmonic_afc, lookup_table, open_loop, pi, repetitive,
    required,
};
use crate::scenario::source::{Document, FieldPath, ScenarioError};
use crate::scenario::{ControllerKind, ControllerSpec, PlantSpec};
use crate::sensor::SensorConfig;
use crate::simulate::Simulation;
use eccentric::fault::{Plausibility, PlausibilityParams};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use toml::Spanned;
use toml::de::DeValue;

/// What a compensator's parser may read besides its own table: the checks (and through
/// them the document), the run's timing and the plant.
pub(super) struct Controllers<'s, 'd, 'a> {
    /// The checks on numbers, and the document.
    pub ck: &'s Check<'d, 'a>,
    /// The run's timing (every configuration is sampled at its `sample_time`).
    pub sim: &'s Simulation,
    /// The plant (for defaults such as its inertia).
    pub plant: &'s PlantSpec,
    /// The sensor (what the loop measures: a calibration runs through it).
    pub sensor: &'s SensorConfig,
    /// The scenario file (paths in it are relative to its folder).
    pub origin: &'s Path,
}

impl Controllers<'_, '_, '_> {
    /// `path` relative to the scenario file's folder (as given if absolute).
    pub fn relative(&self, path: &str) -> PathBuf {
        self.origin
            .parent()
            .map_or_else(|| PathBuf::from(path), |d| d.join(path))
    }
}

/// A compensator parser: the `[[controller]]` table `item` at `cp`.
pub(super) type ControllerParser = fn(
    &Controllers<'_, '_, '_>,
    &FieldPath,
    &Spanned<DeValue<'_>>,
) -> Result<ControllerKind, ScenarioError>;

/// The compensator types, in the order an error lists them: one file each.
pub(super) const CONTROLLER_TYPES: Dispatch<ControllerParser> = &[
    ("aec", aec::parse),
    ("pi", pi::parse),
    ("open_loop", open_loop::parse),
    ("afc", afc::parse),
    ("repetitive", repetitive::parse),
    ("lookup_table", lookup_table::parse),
    ("harmonic_afc", harmonic_afc::parse),
];

/// Controller names the output folder already uses for its own files
/// (`comparison.png`, `metrics.json`), compared ignoring case.
pub(crate) const RESERVED_NAMES: &[&str] = &["comparison", "metrics"];

/// The longest scenario or controller name: names become file and folder names, and
/// `<name>.csv` must stay below the 255 bytes of a file name with room for the staging
/// folder's prefix.
pub(crate) const MAX_NAME_LEN: usize = 100;

/// The fields every `[[controller]]` table has besides its type's own.
pub(super) const SKIP: &[&str] = &["type", "name", "plausibility"];

/// `plausibility = { min, max, max_rate }`: the check of the measurement a compensator
/// reads ([`ControllerKind::with_plausibility`]); each bound defaults to none.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PlausibilityRaw {
    min: Option<f64>,
    max: Option<f64>,
    max_rate: Option<f64>,
}

/// The controller `kind` at `cp` with its table's `plausibility`, if it has one.
fn with_plausibility(
    doc: &Document<'_>,
    cp: &FieldPath,
    kind: ControllerKind,
) -> Result<ControllerKind, ScenarioError> {
    let pp = cp.key("plausibility");
    let Some(item) = doc.get(&pp) else {
        return Ok(kind);
    };
    let raw: PlausibilityRaw = doc.value(&pp, item)?;
    let check = Plausibility::new(PlausibilityParams {
        min: raw.min.unwrap_or(f64::NEG_INFINITY),
        max: raw.max.unwrap_or(f64::INFINITY),
        max_rate: raw.max_rate.unwrap_or(f64::INFINITY),
    })
    .map_err(|e| {
        // The core names the pair `plausible_range`; the file has two fields, and the one
        // at fault is the NaN, or else the upper bound that is not above the lower.
        let field = match e.field() {
            "plausible_range" if raw.min.is_some_and(f64::is_nan) => "min",
            "plausible_range" => "max",
            other => other,
        };
        // The message names the file's field, not the core's pair.
        let message = e
            .to_string()
            .replace("`plausible_range`", &format!("`{field}`"));
        doc.error(&pp.key(field), message)
    })?;
    kind.with_plausibility(check)
        .ok_or_else(|| doc.error(&pp, "the open loop reads no measurement to check"))
}

/// A compensator's own validation names its parameter: the error at that field of the
/// compensator's table (or at `simulation.sample_time`, which every configuration gets).
pub(super) fn config_error(
    doc: &Document<'_>,
    cp: &FieldPath,
    e: eccentric::ConfigError,
) -> ScenarioError {
    let field = match e.field() {
        "sample_time" => FieldPath::root("simulation").key("sample_time"),
        f => cp.key(f),
    };
    doc.error(&field, e.to_string())
}

/// The plant's inertia, for compensators that default to it.
pub(super) fn nominal_inertia(
    doc: &Document<'_>,
    path: &FieldPath,
    plant: &PlantSpec,
    given: Option<f64>,
) -> Result<f64, ScenarioError> {
    match given.or_else(|| plant.plant().nominal_inertia()) {
        Some(j) => Ok(j),
        None => Err(doc.error(
            path,
            "the plant has no inertia to default to: give `inertia`",
        )),
    }
}

pub(super) fn controllers(
    ck: &Check<'_, '_>,
    sim: &Simulation,
    plant: &PlantSpec,
    sensor: &SensorConfig,
    origin: &Path,
) -> Result<Vec<ControllerSpec>, ScenarioError> {
    let doc = ck.doc;
    let cx = Controllers {
        ck,
        sim,
        plant,
        sensor,
        origin,
    };
    let p = FieldPath::root("controller");
    let value = required(doc, &p)?;
    let DeValue::Array(items) = value.get_ref() else {
        return Err(doc.error(&p, "expected one or more `[[controller]]` tables"));
    };
    if items.is_empty() {
        return Err(doc.error(&p, "needs at least one controller"));
    }
    let mut names = BTreeSet::new();
    let mut out = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        let cp = p.index(i);
        let np = cp.key("name");
        let name: String = doc.value(
            &np,
            doc.get(&np)
                .ok_or_else(|| doc.error(&np, "missing field `name`"))?,
        )?;
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(doc.error(&np, "must be a non-empty name of letters, digits, `-` and `_` (it names the trace file)"));
        }
        if name.len() > MAX_NAME_LEN {
            return Err(doc.error(
                &np,
                format!(
                    "must be at most {MAX_NAME_LEN} characters (it names files), got {}",
                    name.len()
                ),
            ));
        }
        if RESERVED_NAMES.contains(&name.to_ascii_lowercase().as_str()) {
            return Err(doc.error(
                &np,
                format!(
                    "`{name}` is reserved: the run writes its own file of that name (reserved: {})",
                    RESERVED_NAMES.join(", ")
                ),
            ));
        }
        // Case-blind: on a case-insensitive file system `AEC.csv` overwrites `aec.csv`.
        if !names.insert(name.to_ascii_lowercase()) {
            return Err(doc.error(
                &np,
                format!("duplicate controller name `{name}` (names are compared ignoring case)"),
            ));
        }
        let (_, parse) = dispatch(doc, &cp, "controller type", CONTROLLER_TYPES)?;
        let kind = with_plausibility(doc, &cp, parse(&cx, &cp, item)?)?;
        out.push(ControllerSpec { name, kind });
    }
    Ok(out)
}
