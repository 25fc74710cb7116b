//! From the TOML document to a validated [`Scenario`].
//!
//! Each section is deserialised on its own (with `deny_unknown_fields`), so that serde's
//! errors keep their spans; sections with a `type` are dispatched by reading `type`
//! first, through a table of the type names and their parsers ([`Dispatch`]) from which
//! an unknown type's "expected one of …" list is written. Then every value is
//! range-checked, and the compensators' configurations are built through the core's
//! validated constructors, so that their own validation errors are reported at their
//! fields too.
//!
//! One file per section (`simulation`, `plant`, `disturbance`, `reference`, `sensor`,
//! `controller`, `metrics`, `panel`), per plant family that has its own fields (`lti`,
//! `first_order`) and per compensator type (`aec`, `pi`, `open_loop`, `afc`,
//! `repetitive`, `lookup_table`, `harmonic_afc`, and the `friction` feedforward the AEC and the PI take); the serde
//! defaults they share are in `defaults`.

mod aec;
mod afc;
mod controller;
mod defaults;
mod disturbance;
mod first_order;
mod friction;
mod harmonic_afc;
mod lookup_table;
mod lti;
mod metrics;
mod open_loop;
mod panel;
mod pi;
mod plant;
mod reference;
mod repetitive;
mod sensor;
mod simulation;

use super::Scenario;
use super::source::{Document, FieldPath, ScenarioError};
use crate::reference::Reference;
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;
use toml::de::DeValue;

const TOP_LEVEL: &[&str] = &[
    "name",
    "description",
    "simulation",
    "plant",
    "disturbance",
    "reference",
    "sensor",
    "controller",
    "metrics",
    "panel",
];

/// Checks on numbers, reporting at a field (and the document they report in).
pub(super) struct Check<'d, 'a> {
    doc: &'d Document<'a>,
}

impl Check<'_, '_> {
    pub(super) fn finite(&self, path: &FieldPath, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self
                .doc
                .error(path, format!("must be a finite number, got {v}")))
        }
    }
    pub(super) fn positive(&self, path: &FieldPath, v: f64) -> Result<f64, ScenarioError> {
        let v = self.finite(path, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(self.doc.error(path, format!("must be positive, got {v}")))
        }
    }
    pub(super) fn non_negative(&self, path: &FieldPath, v: f64) -> Result<f64, ScenarioError> {
        let v = self.finite(path, v)?;
        if v >= 0.0 {
            Ok(v)
        } else {
            Err(self
                .doc
                .error(path, format!("must not be negative, got {v}")))
        }
    }
    pub(super) fn nonzero(&self, path: &FieldPath, v: f64) -> Result<f64, ScenarioError> {
        let v = self.finite(path, v)?;
        if v == 0.0 {
            Err(self.doc.error(path, "must not be zero"))
        } else {
            Ok(v)
        }
    }
}

pub(super) fn required<'d, 'a>(
    doc: &'d Document<'a>,
    path: &FieldPath,
) -> Result<&'d Spanned<DeValue<'a>>, ScenarioError> {
    doc.get(path)
        .ok_or_else(|| doc.error(path, "missing required field"))
}

/// The `type` of a tagged section.
pub(super) fn type_of(doc: &Document<'_>, path: &FieldPath) -> Result<String, ScenarioError> {
    let p = path.key("type");
    let v = doc
        .get(&p)
        .ok_or_else(|| doc.error(&p, "missing field `type`"))?;
    doc.value::<String>(&p, v)
}

/// A dispatch table: the names a section's `type` may take, each with its parser, in
/// the order an error lists them.
pub(super) type Dispatch<F> = &'static [(&'static str, F)];

/// The names of a dispatch table, as an error lists them (`a, b, c`).
pub(super) fn names<F>(table: Dispatch<F>) -> String {
    table
        .iter()
        .map(|(name, _)| *name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The `type` of the section at `path` and its parser from `table`; an unknown type is
/// refused at `path.type` with the table's names (`what` names the kind of section:
/// `"plant type"`).
pub(super) fn dispatch<F: Copy>(
    doc: &Document<'_>,
    path: &FieldPath,
    what: &str,
    table: Dispatch<F>,
) -> Result<(String, F), ScenarioError> {
    let kind = type_of(doc, path)?;
    match table.iter().find(|(name, _)| *name == kind) {
        Some((_, parse)) => Ok((kind, *parse)),
        None => Err(doc.error(
            &path.key("type"),
            format!("unknown {what} `{kind}`, expected one of {}", names(table)),
        )),
    }
}

/// A numeric constant: `{ value = … }` (a constant reference or frequency profile).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ConstantRaw {
    value: f64,
}

/// A table that takes no field but its `type`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EmptyRaw {}

/// The most memory the traces of one scenario may take (the compensators run in
/// parallel, so all of them are held at once): 2 GiB.
pub(crate) const MAX_TRACE_BYTES: f64 = 2.0 * (1u64 << 30) as f64;

/// Refuses a scenario whose traces would not fit [`MAX_TRACE_BYTES`]: one row of 8-byte
/// values per sample, `duration / sample_time + 1` rows (exact for a time-sampled
/// compensator; for an angle-sampled one the rows depend on the speed, and the estimate
/// counts it as if time-sampled).
fn trace_budget(
    doc: &Document<'_>,
    simulation: &crate::simulate::Simulation,
    plant: &crate::scenario::PlantSpec,
    controllers: &[crate::scenario::ControllerSpec],
) -> Result<(), ScenarioError> {
    let rows = simulation.duration / simulation.sample_time + 1.0;
    let columns = crate::scenario::trace_columns(plant, controllers);
    let bytes = rows * columns as f64 * 8.0;
    if bytes > MAX_TRACE_BYTES {
        return Err(doc.error(
            &FieldPath::root("simulation").key("sample_time"),
            format!(
                "the traces would take {:.2} GiB ({rows:.3e} rows × {columns} columns over all controllers), more than the {} GiB a run may hold: lengthen sample_time, shorten duration or run fewer controllers",
                bytes / (1u64 << 30) as f64,
                MAX_TRACE_BYTES / (1u64 << 30) as f64
            ),
        ));
    }
    Ok(())
}

pub(super) fn scenario(doc: &Document<'_>, origin: &Path) -> Result<Scenario, ScenarioError> {
    for (k, _) in doc.root().iter() {
        if !TOP_LEVEL.contains(&k.get_ref().as_ref()) {
            return Err(doc.error(
                &FieldPath::root(k.get_ref()),
                format!(
                    "unknown field `{}`, expected one of {}",
                    k.get_ref(),
                    TOP_LEVEL.join(", ")
                ),
            ));
        }
    }
    let ck = Check { doc };
    let name_path = FieldPath::root("name");
    let name: String = doc.value(&name_path, required(doc, &name_path)?)?;
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(doc.error(
            &name_path,
            "must be a non-empty name of letters, digits, `-` and `_` (it names output folders)",
        ));
    }
    if name.len() > controller::MAX_NAME_LEN {
        return Err(doc.error(
            &name_path,
            format!(
                "must be at most {} characters (it names output folders), got {}",
                controller::MAX_NAME_LEN,
                name.len()
            ),
        ));
    }
    let description = match doc.get(&FieldPath::root("description")) {
        Some(v) => doc.value(&FieldPath::root("description"), v)?,
        None => String::new(),
    };
    let simulation = simulation::simulation(doc, &ck)?;
    // Output-regulation plants track nothing: their reference may be left out.
    let reference = if doc.get(&FieldPath::root("reference")).is_none() && lti::is_output_plant(doc)
    {
        Reference::Constant { value: 0.0 }
    } else {
        reference::reference(&ck, &FieldPath::root("reference"))?
    };
    let (disturbance, machine) = disturbance::disturbance(doc, &ck, origin)?;
    let plant = machine.apply(doc, plant::plant(&ck, disturbance, &reference)?)?;
    if let crate::ode::Integrator::LinearExact { substeps } = simulation.integrator {
        let at = FieldPath::root("simulation").key("integrator");
        let Some(a) = plant.plant().linear_part() else {
            return Err(doc.error(
                &at,
                "`exact` integrates a linear time-invariant plant (`type = \"two_mass\"` or `\"transfer_function\"`); this plant is not one: use \"rk4\", \"dopri5\" or \"etdrk4\"",
            ));
        };
        // The one-norm of A L, the largest exponential the step computes.
        let n = plant.plant().order();
        let step = simulation.sample_time / f64::from(substeps.max(1));
        let norm =
            eccentric_design::lti::one_norm(&nalgebra::DMatrix::from_row_slice(n, n, a)) * step;
        if norm > eccentric_design::lti::MAX_EXPONENT_NORM {
            return Err(doc.error(
                &at,
                format!(
                    "the step's matrix exponential, of A times sample_time/substeps (one-norm {norm:e}), is beyond the supported {:e}: more substeps, or another integrator",
                    eccentric_design::lti::MAX_EXPONENT_NORM
                ),
            ));
        }
    }
    let sensor = sensor::sensor(&ck)?;
    let controllers = controller::controllers(&ck, &simulation, &plant, &sensor, origin)?;
    trace_budget(doc, &simulation, &plant, &controllers)?;
    let windows = metrics::windows(&ck, &simulation)?;
    let panels = panel::panels(doc, &plant, &controllers)?;
    Ok(Scenario {
        name,
        description,
        source: origin.to_owned(),
        simulation,
        plant,
        reference,
        sensor,
        controllers,
        windows,
        panels,
    })
}

#[cfg(test)]
mod tests {
    use super::controller::CONTROLLER_TYPES;
    use super::lti::LTI_PLANT_TYPES;
    use super::plant::PLANT_TYPES;
    use super::*;
    use crate::scenario::tests::DESIGN_EXAMPLE;

    fn error_of(text: &str) -> String {
        Scenario::from_toml(text, Path::new("test.toml"))
            .expect_err("must be refused")
            .to_string()
    }

    /// An unknown type is refused with the dispatch table's names, so that a type added
    /// to the table is added to the message; the lists are those the parser always gave.
    #[test]
    fn unknown_types_list_the_dispatch_table() {
        assert_eq!(
            names(CONTROLLER_TYPES),
            "aec, pi, open_loop, afc, repetitive, lookup_table, harmonic_afc"
        );
        assert_eq!(
            names(PLANT_TYPES),
            "rigid, rig, two_mass, transfer_function, first_order"
        );
        let e = error_of(&DESIGN_EXAMPLE.replacen("type = \"aec\"", "type = \"lqr\"", 1));
        assert!(
            e.ends_with(&format!(
                "controller[0].type: unknown controller type `lqr`, expected one of {}",
                names(CONTROLLER_TYPES)
            )),
            "{e}"
        );
        let e = error_of(&DESIGN_EXAMPLE.replacen("type = \"rigid\"", "type = \"flexible\"", 1));
        assert!(
            e.ends_with(&format!(
                "plant.type: unknown plant type `flexible`, expected one of {}",
                names(PLANT_TYPES)
            )),
            "{e}"
        );
        let e = error_of(&DESIGN_EXAMPLE.replacen("type = \"sinusoid\"", "type = \"chirp\"", 1));
        assert!(
            e.ends_with(
                "reference.type: unknown reference type `chirp`, expected one of constant, sinusoid, sine, steps, ramp, sum"
            ),
            "{e}"
        );
    }

    /// Every name in the tables reaches its parser (the error, if any, is that parser's,
    /// never an unknown type), and the output plants are plant types.
    #[test]
    fn every_table_entry_is_dispatched() {
        for (name, _) in CONTROLLER_TYPES {
            let text = DESIGN_EXAMPLE.replacen("type = \"aec\"", &format!("type = \"{name}\""), 1);
            if let Err(e) = Scenario::from_toml(&text, Path::new("test.toml")) {
                assert!(!e.to_string().contains("unknown controller type"), "{e}");
            }
        }
        for (name, _) in PLANT_TYPES {
            let text =
                DESIGN_EXAMPLE.replacen("type = \"rigid\"", &format!("type = \"{name}\""), 1);
            if let Err(e) = Scenario::from_toml(&text, Path::new("test.toml")) {
                assert!(!e.to_string().contains("unknown plant type"), "{e}");
            }
        }
        for kind in LTI_PLANT_TYPES {
            assert!(PLANT_TYPES.iter().any(|(name, _)| name == kind), "{kind}");
        }
    }
}
