//! The friction feedforward an `aec` or `pi` compensator takes (`friction_feedforward`,
//! `friction_model`): the LuGre feedforward of the AEC paper's eqs. (42)–(44).

use super::controller::{Controllers, config_error};
use super::plant::lugre_field;
use crate::scenario::source::{Document, FieldPath, ScenarioError};
use crate::scenario::{ControllerKind, PlantSpec};
use crate::simulate::Simulation;
use eccentric::friction::{
    FrictionFeedforwardConfig, FrictionFeedforwardParams, LuGreParams, Stribeck,
};
use serde::Deserialize;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FrictionModelRaw {
    coulomb_friction: Option<f64>,
    sigma0: Option<f64>,
    sigma1: Option<f64>,
    sigma2: Option<f64>,
    #[serde(default)]
    stribeck: bool,
    static_friction: Option<f64>,
    stribeck_velocity: Option<f64>,
}

/// The friction feedforward of a compensator, if `friction_feedforward = true`: its model
/// defaults to the rig's friction without the Stribeck curve (eqs. (43)–(44)).
pub(super) fn friction_feedforward(
    doc: &Document<'_>,
    cp: &FieldPath,
    plant: &PlantSpec,
    sim: &Simulation,
    enabled: bool,
    model: Option<FrictionModelRaw>,
) -> Result<Option<FrictionFeedforwardConfig<f64>>, ScenarioError> {
    let mp = cp.key("friction_model");
    if !enabled {
        if model.is_some() {
            return Err(doc.error(&mp, "is unused without `friction_feedforward = true`"));
        }
        return Ok(None);
    }
    let m = model.unwrap_or(FrictionModelRaw {
        coulomb_friction: None,
        sigma0: None,
        sigma1: None,
        sigma2: None,
        stribeck: false,
        static_friction: None,
        stribeck_velocity: None,
    });
    if !m.stribeck {
        for (k, v) in [
            ("static_friction", m.static_friction),
            ("stribeck_velocity", m.stribeck_velocity),
        ] {
            if v.is_some() {
                return Err(doc.error(&mp.key(k), "only applies with `stribeck = true`"));
            }
        }
    }
    let plant_model = match plant {
        PlantSpec::Rig(r) => Some(*r.friction.params()),
        _ => None,
    };
    let pick = |k: &str, given: Option<f64>, from: fn(&LuGreParams<f64>) -> Option<f64>| {
        given
            .or_else(|| plant_model.as_ref().and_then(from))
            .ok_or_else(|| {
                doc.error(
                    &mp.key(k),
                    format!(
                        "the plant has no friction model to default to: give `friction_model.{k}`"
                    ),
                )
            })
    };
    let params = LuGreParams {
        coulomb: pick("coulomb_friction", m.coulomb_friction, |p| Some(p.coulomb))?,
        sigma0: pick("sigma0", m.sigma0, |p| Some(p.sigma0))?,
        sigma1: pick("sigma1", m.sigma1, |p| Some(p.sigma1))?,
        sigma2: pick("sigma2", m.sigma2, |p| Some(p.sigma2))?,
        stribeck: if m.stribeck {
            Some(Stribeck {
                static_friction: pick("static_friction", m.static_friction, |p| {
                    p.stribeck.map(|s| s.static_friction)
                })?,
                velocity: pick("stribeck_velocity", m.stribeck_velocity, |p| {
                    p.stribeck.map(|s| s.velocity)
                })?,
            })
        } else {
            None
        },
    };
    FrictionFeedforwardConfig::new(FrictionFeedforwardParams {
        model: params,
        sample_time: sim.sample_time,
    })
    .map(Some)
    .map_err(|e| {
        let field = match e.field() {
            "sample_time" => FieldPath::root("simulation").key("sample_time"),
            f => mp.key(lugre_field(f)),
        };
        doc.error(&field, e.to_string())
    })
}

/// `kind` with the friction feedforward around it if `enabled` (validated by the core's
/// composition), else `kind` itself (and then `model` must be absent).
pub(super) fn with_feedforward(
    cx: &Controllers<'_, '_, '_>,
    cp: &FieldPath,
    kind: ControllerKind,
    enabled: bool,
    model: Option<FrictionModelRaw>,
) -> Result<ControllerKind, ScenarioError> {
    match friction_feedforward(cx.ck.doc, cp, cx.plant, cx.sim, enabled, model)? {
        Some(ff) => ControllerKind::with_friction_feedforward(kind, ff)
            .map_err(|e| config_error(cx.ck.doc, cp, e)),
        None => Ok(kind),
    }
}
