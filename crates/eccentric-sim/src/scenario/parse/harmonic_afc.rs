//! `[[controller]] type = "harmonic_afc"`: Guo & Bodson's AFC, one per order of the shaft
//! angle, behind the scenario's PI speed loop ([`eccentric::harmonic_afc`]). The loop it
//! cancels through is designed here from the scenario: the rotor's inertia, the PI's gains
//! and the sample time, and the velocity the sensor gives (exact, or the angle's
//! difference over a sample).

use super::controller::{Controllers, SKIP, config_error, nominal_inertia};
use super::defaults::yes;
use crate::scenario::source::{FieldPath, ScenarioError};
use crate::scenario::{ControllerKind, HARMONIC_AFC_MAX_ORDERS};
use crate::sensor::VelocityEstimate;
use eccentric::harmonic_afc::{
    Design, HarmonicAfcConfig, HarmonicAfcParams, HoldCompensation, LoopModel, VelocityMeasurement,
};
use eccentric::pi::{PiConfig, PiParams};
use serde::Deserialize;
use toml::Spanned;
use toml::de::DeValue;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct HarmonicAfcRaw {
    kp: f64,
    #[serde(default)]
    ki: f64,
    inertia: Option<f64>,
    #[serde(default = "yes")]
    feedforward: bool,
    output_limit: Option<f64>,
    orders: Vec<u32>,
    gain: f64,
    gain_per_radian: Option<f64>,
    amplitude_limit: Option<f64>,
    #[serde(default)]
    design: DesignName,
    #[serde(default)]
    hold: HoldName,
}

#[derive(Deserialize, Default)]
#[serde(rename_all = "snake_case")]
enum DesignName {
    #[default]
    Sampled,
    Continuous,
}

#[derive(Deserialize, Default)]
#[serde(rename_all = "snake_case")]
enum HoldName {
    #[default]
    IntervalAverage,
    Plain,
}

pub(super) fn parse(
    cx: &Controllers<'_, '_, '_>,
    cp: &FieldPath,
    item: &Spanned<DeValue<'_>>,
) -> Result<ControllerKind, ScenarioError> {
    let doc = cx.ck.doc;
    let r: HarmonicAfcRaw = doc.section(cp, item, SKIP)?;
    // The loop model needs the rotor's inertia even without the PI's feedforward.
    let inertia = nominal_inertia(doc, &cp.key("inertia"), cx.plant, r.inertia)?;
    let params = PiParams {
        kp: r.kp,
        ki: r.ki,
        inertia: if r.feedforward { inertia } else { 0.0 },
        sample_time: cx.sim.sample_time,
        output_limit: r.output_limit.unwrap_or(f64::INFINITY),
    };
    let pi = PiConfig::new(params).map_err(|e| config_error(doc, cp, e))?;
    let velocity = match cx.sensor.velocity {
        VelocityEstimate::Exact => VelocityMeasurement::Exact,
        VelocityEstimate::Difference => VelocityMeasurement::Difference,
    };
    let config = HarmonicAfcConfig::<_, f64, HARMONIC_AFC_MAX_ORDERS>::new(
        pi,
        &r.orders,
        HarmonicAfcParams {
            model: LoopModel::from_pi(&params, inertia, velocity),
            design: match r.design {
                DesignName::Sampled => Design::Sampled,
                DesignName::Continuous => Design::Continuous,
            },
            hold: match r.hold {
                HoldName::IntervalAverage => HoldCompensation::IntervalAverage,
                HoldName::Plain => HoldCompensation::Plain,
            },
            gain: r.gain,
            gain_per_radian: r.gain_per_radian.unwrap_or(f64::INFINITY),
            amplitude_limit: r.amplitude_limit.unwrap_or(f64::INFINITY),
        },
    )
    .map_err(|e| {
        if e.field() == "orders" && r.orders.len() > HARMONIC_AFC_MAX_ORDERS {
            doc.error(
                &cp.key("orders"),
                format!(
                    "at most {HARMONIC_AFC_MAX_ORDERS} orders, got {}",
                    r.orders.len()
                ),
            )
        } else {
            config_error(doc, cp, e)
        }
    })?;
    Ok(ControllerKind::HarmonicAfc {
        config: Box::new(config),
    })
}
