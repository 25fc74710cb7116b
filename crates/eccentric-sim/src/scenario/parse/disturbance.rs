//! `[disturbance]`: a harmonic series of the shaft angle (`domain = "position"`, the
//! default), switched in at `start` if given, or of a known phase in time
//! (`domain = "time"`, for the AFC's LTI plants).
//!
//! A position series may also list its `orders` (`orders = [12, 18, 36]`, one a harmonic),
//! come from a `file` (the `disturbance.toml` that `eccentric identify` writes, its
//! amplitudes times `scale`), and, on a rigid rotor, drift (`drift`, a step or ramp of its
//! scale) and take a load step (`load`): [`Machine`], applied by [`Machine::apply`] around
//! the rotor ([`crate::machine::MachineRotor`]).

use super::{Check, ConstantRaw, Dispatch, dispatch, names, required};
use crate::disturbance::{Disturbance, FrequencyProfile, Harmonic, HarmonicSeries};
use crate::machine::{Drift, LoadStep, MachineRotor};
use crate::scenario::PlantSpec;
use crate::scenario::source::{Document, FieldPath, MAX_INPUT_BYTES, ScenarioError, read_input};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::Spanned;
use toml::de::DeValue;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DisturbanceRaw {
    #[serde(default)]
    domain: Domain,
    frequency: Option<f64>,
    harmonics: Option<Vec<HarmonicRaw>>,
    start: Option<f64>,
    orders: Option<Vec<u32>>,
    file: Option<String>,
    scale: Option<f64>,
    drift: Option<DriftRaw>,
    load: Option<LoadRaw>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, tag = "type", rename_all = "snake_case")]
enum DriftRaw {
    Step { time: f64, scale: f64 },
    Ramp { start: f64, end: f64, scale: f64 },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LoadRaw {
    time: f64,
    torque: f64,
}

/// The drift and load of a `[disturbance]`, applied around a rigid rotor.
#[derive(Debug, Clone, Default)]
pub(super) struct Machine {
    drift: Option<Drift>,
    load: Option<LoadStep>,
}

impl Machine {
    /// `plant` with the drift and load, or `plant` itself without them; refused at the
    /// field unless the plant is a rigid rotor.
    pub(super) fn apply(
        self,
        doc: &Document<'_>,
        plant: PlantSpec,
    ) -> Result<PlantSpec, ScenarioError> {
        if self.drift.is_none() && self.load.is_none() {
            return Ok(plant);
        }
        match plant {
            PlantSpec::Rigid(rotor) => Ok(PlantSpec::Machine(MachineRotor {
                rotor,
                drift: self.drift,
                load: self.load,
            })),
            _ => {
                let field = if self.drift.is_some() {
                    "drift"
                } else {
                    "load"
                };
                Err(doc.error(
                    &FieldPath::root("disturbance").key(field),
                    "needs a rigid rotor (`plant.type = \"rigid\"`)",
                ))
            }
        }
    }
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
    origin: &Path,
) -> Result<(Disturbance, Machine), ScenarioError> {
    let p = FieldPath::root("disturbance");
    let Some(value) = doc.get(&p) else {
        return Ok((Disturbance::None, Machine::default()));
    };
    if let Some(d) = time_disturbance(doc, ck, &p, value)? {
        return Ok((d, Machine::default()));
    }
    let raw: DisturbanceRaw = doc.section(&p, value, &[])?;
    let Domain::Position = raw.domain;
    let machine = Machine {
        drift: raw
            .drift
            .map(|d| drift(ck, &p.key("drift"), d))
            .transpose()?,
        load: raw
            .load
            .map(|l| {
                let lp = p.key("load");
                Ok::<_, ScenarioError>(LoadStep {
                    time: ck.non_negative(&lp.key("time"), l.time)?,
                    torque: ck.finite(&lp.key("torque"), l.torque)?,
                })
            })
            .transpose()?,
    };
    let series = match raw.file {
        Some(file) => {
            for (field, given) in [
                ("frequency", raw.frequency.is_some()),
                ("harmonics", raw.harmonics.is_some()),
                ("orders", raw.orders.is_some()),
            ] {
                if given {
                    return Err(doc.error(&p.key(field), "is given by `file`"));
                }
            }
            let scale = ck.finite(&p.key("scale"), raw.scale.unwrap_or(1.0))?;
            from_file(doc, &p.key("file"), origin, &file, scale, raw.start)?
        }
        None => {
            if raw.scale.is_some() {
                return Err(doc.error(&p.key("scale"), "is unused without `file`"));
            }
            let frequency = raw
                .frequency
                .ok_or_else(|| doc.error(&p.key("frequency"), "missing required field"))?;
            let mut harmonics = raw
                .harmonics
                .ok_or_else(|| doc.error(&p.key("harmonics"), "missing required field"))?;
            if let Some(orders) = raw.orders {
                if orders.len() != harmonics.len() {
                    return Err(doc.error(
                        &p.key("orders"),
                        format!(
                            "lists {} orders for {} harmonics: one order a harmonic",
                            orders.len(),
                            harmonics.len()
                        ),
                    ));
                }
                for (i, (h, k)) in harmonics.iter_mut().zip(orders).enumerate() {
                    if h.order.is_some_and(|o| o != k) {
                        return Err(doc.error(
                            &p.key("harmonics").index(i).key("order"),
                            format!("disagrees with `orders[{i}]` = {k}"),
                        ));
                    }
                    h.order = Some(k);
                }
            }
            position_series(doc, ck, &p, frequency, &harmonics, raw.start)?
        }
    };
    Ok((series, machine))
}

fn drift(ck: &Check<'_, '_>, p: &FieldPath, d: DriftRaw) -> Result<Drift, ScenarioError> {
    Ok(match d {
        DriftRaw::Step { time, scale } => Drift::Step {
            time: ck.non_negative(&p.key("time"), time)?,
            scale: ck.finite(&p.key("scale"), scale)?,
        },
        DriftRaw::Ramp { start, end, scale } => {
            let start = ck.non_negative(&p.key("start"), start)?;
            let end = ck.finite(&p.key("end"), end)?;
            if end <= start {
                return Err(ck.doc.error(&p.key("end"), "must be after `start`"));
            }
            Drift::Ramp {
                start,
                end,
                scale: ck.finite(&p.key("scale"), scale)?,
            }
        }
    })
}

/// The `[disturbance]` of another file (a `disturbance.toml` from `eccentric identify`),
/// its amplitudes times `scale`; its errors name that file, line and field.
fn from_file(
    doc: &Document<'_>,
    fp: &FieldPath,
    origin: &Path,
    file: &str,
    scale: f64,
    start: Option<f64>,
) -> Result<Disturbance, ScenarioError> {
    let path = origin
        .parent()
        .map_or_else(|| PathBuf::from(file), |d| d.join(file));
    let text = read_input(&path, MAX_INPUT_BYTES)
        .map_err(|e| doc.error(fp, format!("cannot read {}: {e}", path.display())))?;
    let inner = Document::parse(&path, &text)?;
    let ick = Check { doc: &inner };
    let p = FieldPath::root("disturbance");
    let value = required(&inner, &p)?;
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct FileRaw {
        frequency: f64,
        harmonics: Vec<HarmonicRaw>,
    }
    let raw: FileRaw = inner.section(&p, value, &[])?;
    let mut harmonics = raw.harmonics;
    for h in &mut harmonics {
        h.amplitude *= scale;
    }
    let Disturbance::Position(series) =
        position_series(&inner, &ick, &p, raw.frequency, &harmonics, None)?
    else {
        unreachable!("a series without `start` is a position disturbance")
    };
    Ok(match start {
        None => Disturbance::Position(series),
        Some(start) => Disturbance::SwitchedPosition {
            series,
            start: Check { doc }
                .non_negative(&FieldPath::root("disturbance").key("start"), start)?,
        },
    })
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
    let series = HarmonicSeries::new(
        ck.positive(&p.key("frequency"), frequency)?,
        harmonics(doc, ck, p, raw)?,
    );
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
        series: HarmonicSeries::new(1.0, harmonics),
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
