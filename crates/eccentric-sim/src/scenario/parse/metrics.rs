//! `[metrics]`: the named time windows over which metrics are also computed.

use super::Check;
use crate::scenario::Window;
use crate::scenario::source::{FieldPath, ScenarioError};
use crate::simulate::Simulation;
use serde::Deserialize;
use std::collections::BTreeSet;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MetricsRaw {
    #[serde(default)]
    windows: Vec<WindowRaw>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WindowRaw {
    name: String,
    start: f64,
    end: f64,
}

pub(super) fn windows(ck: &Check<'_, '_>, sim: &Simulation) -> Result<Vec<Window>, ScenarioError> {
    let doc = ck.doc;
    let p = FieldPath::root("metrics");
    let Some(value) = doc.get(&p) else {
        return Ok(Vec::new());
    };
    let raw: MetricsRaw = doc.section(&p, value, &[])?;
    let mut names = BTreeSet::new();
    let mut out = Vec::new();
    for (i, w) in raw.windows.into_iter().enumerate() {
        let wp = p.key("windows").index(i);
        if w.name.is_empty() || w.name == "whole" || !names.insert(w.name.clone()) {
            return Err(doc.error(
                &wp.key("name"),
                "must be a non-empty, unique name other than `whole`",
            ));
        }
        let start = ck.non_negative(&wp.key("start"), w.start)?;
        let end = ck.finite(&wp.key("end"), w.end)?;
        if end <= start {
            return Err(doc.error(&wp.key("end"), "must be after `start`"));
        }
        if end > sim.duration * (1.0 + 1e-12) {
            return Err(doc.error(
                &wp.key("end"),
                format!("is beyond the run's duration ({} s)", sim.duration),
            ));
        }
        out.push(Window {
            name: w.name,
            start,
            end,
        });
    }
    Ok(out)
}
