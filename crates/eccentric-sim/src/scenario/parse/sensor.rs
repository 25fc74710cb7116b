//! `[sensor]`: what the compensators measure (encoder, velocity estimate, noise).

use super::Check;
use crate::scenario::source::{FieldPath, ScenarioError};
use crate::sensor::{SensorConfig, VelocityEstimate};
use serde::Deserialize;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorRaw {
    encoder_counts: Option<u64>,
    #[serde(default)]
    velocity: VelocityName,
    #[serde(default)]
    position_noise: f64,
    #[serde(default)]
    velocity_noise: f64,
    #[serde(default)]
    output_noise: f64,
    #[serde(default)]
    seed: u64,
}

#[derive(Deserialize, Default)]
#[serde(rename_all = "snake_case")]
enum VelocityName {
    #[default]
    Exact,
    Difference,
}

pub(super) fn sensor(ck: &Check<'_, '_>) -> Result<SensorConfig, ScenarioError> {
    let doc = ck.doc;
    let p = FieldPath::root("sensor");
    let Some(value) = doc.get(&p) else {
        return Ok(SensorConfig::default());
    };
    let raw: SensorRaw = doc.section(&p, value, &[])?;
    if raw.encoder_counts == Some(0) {
        return Err(doc.error(&p.key("encoder_counts"), "must be at least 1"));
    }
    Ok(SensorConfig {
        encoder_counts: raw.encoder_counts,
        velocity: match raw.velocity {
            VelocityName::Exact => VelocityEstimate::Exact,
            VelocityName::Difference => VelocityEstimate::Difference,
        },
        position_noise: ck.non_negative(&p.key("position_noise"), raw.position_noise)?,
        velocity_noise: ck.non_negative(&p.key("velocity_noise"), raw.velocity_noise)?,
        output_noise: ck.non_negative(&p.key("output_noise"), raw.output_noise)?,
        seed: raw.seed,
    })
}
