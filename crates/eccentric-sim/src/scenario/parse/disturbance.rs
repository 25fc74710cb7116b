//! `[disturbance]`: a harmonic series of the shaft angle (`domain = "position"`, the
//! default), switched in at `start` if given, or of a known phase in time
//! (`domain = "time"`, for the AFC's LTI plants).

use super::{Check, ConstantRaw, Dispatch, dispatch, names, required};
use crate::disturbance::{Disturbance, FrequencyProfile, Harmonic, HarmonicSeries};
use crate::scenario::source::{Document, FieldPath, ScenarioError};
use serde::Deserialize;
use toml::Spanned;
use toml::de::DeValue;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DisturbanceRaw {
    #[serde(default)]
    domain: Domain,
    frequency: f64,
    harmonics: Vec<HarmonicRaw>,
    start: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(rename_all = "snake_case")]
enum Domain {
    #[default]
    Position,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct HarmonicRaw {
    pub(super) amplitude: f64,
    #[serde(default)]
    pub(super) phase: f64,
    pub(super) order: Option<u32>,
}

pub(super) fn disturbance(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
) -> Result<Disturbance, ScenarioError> {
    let p = FieldPath::root("disturbance");
    let Some(value) = doc.get(&p) else {
        return Ok(Disturbance::None);
    };
    if let Some(d) = time_disturbance(doc, ck, &p, value)? {
        return Ok(d);
    }
    let raw: DisturbanceRaw = doc.section(&p, value, &[])?;
    let Domain::Position = raw.domain;
    position_series(doc, ck, &p, raw.frequency, &raw.harmonics, raw.start)
}

/// The most terms of a `harmonics` array.
pub(crate) const MAX_HARMONICS: usize = 1000;

/// The `harmonics` array at `p.harmonics`: at least one term, orders ≥ 1 (default: the
/// index + 1), finite amplitudes and phases.
pub(super) fn harmonics(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    p: &FieldPath,
    raw: &[HarmonicRaw],
) -> Result<Vec<Harmonic>, ScenarioError> {
    if raw.is_empty() {
        return Err(doc.error(&p.key("harmonics"), "needs at least one harmonic"));
    }
    if raw.len() > MAX_HARMONICS {
        return Err(doc.error(
            &p.key("harmonics"),
            format!(
                "{} harmonics is more than the {MAX_HARMONICS} a disturbance may have (each is evaluated at every integration step)",
                raw.len()
            ),
        ));
    }
    raw.iter()
        .enumerate()
        .map(|(i, h)| {
            let hp = p.key("harmonics").index(i);
            let order = h.order.unwrap_or(i as u32 + 1);
            if order == 0 {
                return Err(doc.error(&hp.key("order"), "must be at least 1"));
            }
            Ok(Harmonic {
                order,
                amplitude: ck.finite(&hp.key("amplitude"), h.amplitude)?,
                phase: ck.finite(&hp.key("phase"), h.phase)?,
            })
        })
        .collect()
}

/// A position-domain harmonic series at `p`, switched in at `start` if given.
pub(super) fn position_series(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    p: &FieldPath,
    frequency: f64,
    raw: &[HarmonicRaw],
    start: Option<f64>,
) -> Result<Disturbance, ScenarioError> {
    let series = HarmonicSeries {
        frequency: ck.positive(&p.key("frequency"), frequency)?,
        harmonics: harmonics(doc, ck, p, raw)?,
    };
    Ok(match start {
        None => Disturbance::Position(series),
        Some(start) => Disturbance::SwitchedPosition {
            series,
            start: ck.non_negative(&p.key("start"), start)?,
        },
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TimeDisturbanceRaw {
    harmonics: Vec<HarmonicRaw>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FrequencySinusoidRaw {
    offset: f64,
    amplitude: f64,
    rate: f64,
    #[serde(default)]
    phase: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LinearRaw {
    start: f64,
    slope: f64,
}

/// `[disturbance]` with `domain = "time"`, or `None` if the domain is `position` (or
/// absent); an unknown domain is an error here.
fn time_disturbance(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    p: &FieldPath,
    value: &Spanned<DeValue<'_>>,
) -> Result<Option<Disturbance>, ScenarioError> {
    let dp = p.key("domain");
    let domain = match doc.get(&dp) {
        None => return Ok(None),
        Some(v) => doc.value::<String>(&dp, v)?,
    };
    match domain.as_str() {
        "position" => return Ok(None),
        "time" => {}
        other => {
            return Err(doc.error(
                &dp,
                format!("unknown domain `{other}`, expected `position` or `time`"),
            ));
        }
    }
    let raw: TimeDisturbanceRaw = doc.section(p, value, &["domain", "frequency"])?;
    let harmonics = harmonics(doc, ck, p, &raw.harmonics)?;
    let fp = p.key("frequency");
    let fv = required(doc, &fp)?;
    if !matches!(fv.get_ref(), DeValue::Table(_)) {
        return Err(doc.error(
            &fp,
            format!(
                "in the time domain `frequency` is the profile ω_d(t): a table with a `type` ({})",
                names(FREQUENCY_PROFILES)
            ),
        ));
    }
    let (_, parse) = dispatch(doc, &fp, "frequency profile", FREQUENCY_PROFILES)?;
    let profile = parse(ck, &fp, fv)?;
    Ok(Some(Disturbance::Time {
        profile,
        series: HarmonicSeries {
            frequency: 1.0,
            harmonics,
        },
    }))
}

/// A parser of the time-domain frequency profile `ω_d(t)` at a path.
type ProfileParser = fn(
    &Check<'_, '_>,
    &FieldPath,
    &Spanned<DeValue<'_>>,
) -> Result<FrequencyProfile, ScenarioError>;

/// The frequency profiles, in the order an error lists them.
const FREQUENCY_PROFILES: Dispatch<ProfileParser> = &[
    ("constant", constant_profile),
    ("sinusoid", sinusoid_profile),
    ("linear", linear_profile),
];

fn constant_profile(
    ck: &Check<'_, '_>,
    fp: &FieldPath,
    fv: &Spanned<DeValue<'_>>,
) -> Result<FrequencyProfile, ScenarioError> {
    let r: ConstantRaw = ck.doc.section(fp, fv, &["type"])?;
    Ok(FrequencyProfile::Constant {
        value: ck.finite(&fp.key("value"), r.value)?,
    })
}

fn sinusoid_profile(
    ck: &Check<'_, '_>,
    fp: &FieldPath,
    fv: &Spanned<DeValue<'_>>,
) -> Result<FrequencyProfile, ScenarioError> {
    let r: FrequencySinusoidRaw = ck.doc.section(fp, fv, &["type"])?;
    Ok(FrequencyProfile::Sinusoid {
        offset: ck.finite(&fp.key("offset"), r.offset)?,
        amplitude: ck.finite(&fp.key("amplitude"), r.amplitude)?,
        rate: ck.finite(&fp.key("rate"), r.rate)?,
        phase: ck.finite(&fp.key("phase"), r.phase)?,
    })
}

fn linear_profile(
    ck: &Check<'_, '_>,
    fp: &FieldPath,
    fv: &Spanned<DeValue<'_>>,
) -> Result<FrequencyProfile, ScenarioError> {
    let r: LinearRaw = ck.doc.section(fp, fv, &["type"])?;
    Ok(FrequencyProfile::Linear {
        start: ck.finite(&fp.key("start"), r.start)?,
        slope: ck.finite(&fp.key("slope"), r.slope)?,
    })
}
