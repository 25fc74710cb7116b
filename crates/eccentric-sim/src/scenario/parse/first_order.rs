//! `[plant] type = "first_order"`: the rotor `J dω/dt + D ω = B_u u + B_v v1(θ)`,
//! `ω = x + v2(θ)` of Wu, She & Cai (eq. (20)).

use super::Check;
use super::defaults::unit;
use super::disturbance::{HarmonicRaw, position_series};
use crate::disturbance::Disturbance;
use crate::plant::FirstOrderRotor;
use crate::reference::Reference;
use crate::scenario::PlantSpec;
use crate::scenario::source::{Document, FieldPath, ScenarioError};
use serde::Deserialize;
use toml::Spanned;
use toml::de::DeValue;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FirstOrderRaw {
    inertia: f64,
    damping: f64,
    #[serde(default = "unit")]
    input_gain: f64,
    #[serde(default = "unit")]
    disturbance_gain: f64,
    initial_velocity: Option<f64>,
    #[serde(default)]
    initial_position: f64,
    output_disturbance: Option<SeriesRaw>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SeriesRaw {
    frequency: f64,
    harmonics: Vec<HarmonicRaw>,
    start: Option<f64>,
}

/// A harmonic series at `p` (the checks of `[disturbance]`).
fn series(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    p: &FieldPath,
    raw: &SeriesRaw,
) -> Result<Disturbance, ScenarioError> {
    position_series(doc, ck, p, raw.frequency, &raw.harmonics, raw.start)
}

pub(super) fn first_order_plant(
    ck: &Check<'_, '_>,
    p: &FieldPath,
    _kind: &str,
    value: &Spanned<DeValue<'_>>,
    disturbance: Disturbance,
    reference: &Reference,
) -> Result<PlantSpec, ScenarioError> {
    let doc = ck.doc;
    let raw: FirstOrderRaw = doc.section(p, value, &["type"])?;
    let output_disturbance = match &raw.output_disturbance {
        Some(s) => series(doc, ck, &p.key("output_disturbance"), s)?,
        None => Disturbance::None,
    };
    Ok(PlantSpec::FirstOrder(FirstOrderRotor {
        inertia: ck.positive(&p.key("inertia"), raw.inertia)?,
        damping: ck.non_negative(&p.key("damping"), raw.damping)?,
        input_gain: ck.nonzero(&p.key("input_gain"), raw.input_gain)?,
        disturbance_gain: ck.finite(&p.key("disturbance_gain"), raw.disturbance_gain)?,
        input_disturbance: disturbance,
        output_disturbance,
        initial_position: ck.finite(&p.key("initial_position"), raw.initial_position)?,
        initial_velocity: ck.finite(
            &p.key("initial_velocity"),
            raw.initial_velocity.unwrap_or(reference.at(0.0).velocity),
        )?,
    }))
}
