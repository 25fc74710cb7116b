//! `[[controller]] type = "pi"`: the PI / P regulator, with an optional friction
//! feedforward.

use super::controller::{Controllers, SKIP, config_error, nominal_inertia};
use super::defaults::yes;
use super::friction::{FrictionModelRaw, with_feedforward};
use crate::scenario::ControllerKind;
use crate::scenario::source::{FieldPath, ScenarioError};
use eccentric::pi::{PiConfig, PiParams};
use serde::Deserialize;
use toml::Spanned;
use toml::de::DeValue;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PiRaw {
    kp: f64,
    #[serde(default)]
    ki: f64,
    inertia: Option<f64>,
    #[serde(default = "yes")]
    feedforward: bool,
    output_limit: Option<f64>,
    #[serde(default)]
    friction_feedforward: bool,
    friction_model: Option<FrictionModelRaw>,
}

pub(super) fn parse(
    cx: &Controllers<'_, '_, '_>,
    cp: &FieldPath,
    item: &Spanned<DeValue<'_>>,
) -> Result<ControllerKind, ScenarioError> {
    let doc = cx.ck.doc;
    let r: PiRaw = doc.section(cp, item, SKIP)?;
    let inertia = if r.feedforward {
        nominal_inertia(doc, &cp.key("inertia"), cx.plant, r.inertia)?
    } else {
        if r.inertia.is_some() {
            return Err(doc.error(&cp.key("inertia"), "is unused with `feedforward = false`"));
        }
        0.0
    };
    let config = PiConfig::new(PiParams {
        kp: r.kp,
        ki: r.ki,
        inertia,
        sample_time: cx.sim.sample_time,
        output_limit: r.output_limit.unwrap_or(f64::INFINITY),
    })
    .map_err(|e| config_error(doc, cp, e))?;
    let kind = ControllerKind::Pi { config };
    with_feedforward(cx, cp, kind, r.friction_feedforward, r.friction_model)
}
