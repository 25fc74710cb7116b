//! `[[controller]] type = "aec"`: the adaptive eccentricity compensator, with an
//! optional friction feedforward.

use super::controller::{Controllers, SKIP, config_error, nominal_inertia};
use super::defaults::one;
use super::friction::{FrictionModelRaw, with_feedforward};
use crate::scenario::ControllerKind;
use crate::scenario::source::{FieldPath, ScenarioError};
use eccentric::aec::{AecConfig, AecParams, AecState, ReversalHandling};
use serde::Deserialize;
use toml::Spanned;
use toml::de::DeValue;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AecRaw {
    kv: f64,
    k0: f64,
    k1: f64,
    gamma: f64,
    inertia: Option<f64>,
    #[serde(default = "one")]
    substeps: u32,
    #[serde(default)]
    compensate_after: f64,
    #[serde(default)]
    theta_hat0: f64,
    #[serde(default)]
    z1_hat0: f64,
    #[serde(default)]
    z2_hat0: f64,
    #[serde(default)]
    friction_feedforward: bool,
    friction_model: Option<FrictionModelRaw>,
    reversal_speed: Option<f64>,
    #[serde(default)]
    freeze_adaptation: bool,
    #[serde(default)]
    flip_on_reversal: bool,
    #[serde(default)]
    command_lead: f64,
}

pub(super) fn parse(
    cx: &Controllers<'_, '_, '_>,
    cp: &FieldPath,
    item: &Spanned<DeValue<'_>>,
) -> Result<ControllerKind, ScenarioError> {
    let (ck, doc) = (cx.ck, cx.ck.doc);
    let config_error = |e| config_error(doc, cp, e);
    let r: AecRaw = doc.section(cp, item, SKIP)?;
    let inertia = nominal_inertia(doc, &cp.key("inertia"), cx.plant, r.inertia)?;
    let config = AecConfig::new(AecParams {
        inertia,
        kv: r.kv,
        k0: r.k0,
        k1: r.k1,
        gamma: r.gamma,
        sample_time: cx.sim.sample_time,
        substeps: r.substeps,
    })
    .map_err(config_error)?;
    let config = match (r.reversal_speed, r.freeze_adaptation || r.flip_on_reversal) {
        (None, false) => config,
        (Some(_), false) => {
            return Err(doc.error(
                &cp.key("reversal_speed"),
                "is unused without `freeze_adaptation = true` or `flip_on_reversal = true`",
            ));
        }
        (None, true) => {
            let which = if r.freeze_adaptation {
                "freeze_adaptation"
            } else {
                "flip_on_reversal"
            };
            return Err(doc.error(
                &cp.key(which),
                "needs `reversal_speed`, the half-width of the reversal band (rad/s)",
            ));
        }
        (Some(speed), true) => config
            .with_reversal_handling(ReversalHandling {
                speed,
                freeze: r.freeze_adaptation,
                flip: r.flip_on_reversal,
            })
            .map_err(config_error)?,
    };
    let config = config
        .with_command_lead(r.command_lead)
        .map_err(config_error)?;
    // `inf` is allowed: predictor mode for the whole run.
    let compensate_after = if r.compensate_after == f64::INFINITY {
        f64::INFINITY
    } else {
        ck.non_negative(&cp.key("compensate_after"), r.compensate_after)?
    };
    let initial = AecState::with_estimates(
        ck.finite(&cp.key("theta_hat0"), r.theta_hat0)?,
        ck.finite(&cp.key("z1_hat0"), r.z1_hat0)?,
        ck.finite(&cp.key("z2_hat0"), r.z2_hat0)?,
    );
    let kind = ControllerKind::Aec {
        config,
        initial,
        compensate_after,
    };
    with_feedforward(cx, cp, kind, r.friction_feedforward, r.friction_model)
}
