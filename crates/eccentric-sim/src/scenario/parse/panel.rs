//! `[[panel]]`: plot panels, each a set of trace columns that must exist.

use crate::scenario::source::{Document, FieldPath, ScenarioError};
use crate::scenario::{ControllerSpec, Panel, PlantSpec};
use crate::simulate::base_columns;
use serde::Deserialize;
use std::collections::BTreeSet;
use toml::de::DeValue;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PanelRaw {
    title: String,
    columns: Vec<String>,
}

pub(super) fn panels(
    doc: &Document<'_>,
    plant: &PlantSpec,
    controllers: &[ControllerSpec],
) -> Result<Option<Vec<Panel>>, ScenarioError> {
    let p = FieldPath::root("panel");
    let Some(value) = doc.get(&p) else {
        return Ok(None);
    };
    let DeValue::Array(items) = value.get_ref() else {
        return Err(doc.error(&p, "expected one or more `[[panel]]` tables"));
    };
    let mut known: BTreeSet<String> = base_columns(plant.plant().kind())
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    for c in controllers {
        known.extend(
            c.kind
                .telemetry_columns()
                .into_iter()
                .map(|c| c.name.into_owned()),
        );
    }
    let mut out = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let pp = p.index(i);
        let raw: PanelRaw = doc.section(&pp, item, &[])?;
        if raw.columns.is_empty() {
            return Err(doc.error(&pp.key("columns"), "needs at least one column"));
        }
        for (j, c) in raw.columns.iter().enumerate() {
            if c == "t" || !known.contains(c.as_str()) {
                return Err(doc.error(
                    &pp.key("columns").index(j),
                    format!(
                        "unknown column `{c}`, expected one of {}",
                        known
                            .iter()
                            .filter(|k| *k != "t")
                            .map(String::as_str)
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
        }
        out.push(Panel {
            title: raw.title,
            columns: raw.columns,
        });
    }
    Ok(Some(out))
}
