//! `[reference]`: the velocity reference `v_d(t)`, by its `type`.

use super::{Check, ConstantRaw, Dispatch, dispatch, required};
use crate::reference::Reference;
use crate::scenario::source::{FieldPath, ScenarioError};
use serde::Deserialize;
use toml::Spanned;
use toml::de::DeValue;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SinusoidRaw {
    #[serde(default)]
    offset: f64,
    amplitude: f64,
    rate: f64,
    #[serde(default)]
    phase: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StepsRaw {
    #[serde(default)]
    initial: f64,
    steps: Vec<StepRaw>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StepRaw {
    time: f64,
    value: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RampRaw {
    #[serde(default)]
    offset: f64,
    slope: f64,
    #[serde(default)]
    start: f64,
    stop: Option<f64>,
}

/// A reference parser: the table at `p` of type `kind`.
type ReferenceParser =
    fn(&Check<'_, '_>, &FieldPath, &str, &Spanned<DeValue<'_>>) -> Result<Reference, ScenarioError>;

/// The reference types, in the order an error lists them.
const REFERENCE_TYPES: Dispatch<ReferenceParser> = &[
    ("constant", constant),
    ("sinusoid", sinusoid),
    ("sine", sinusoid),
    ("steps", steps),
    ("ramp", ramp),
    ("sum", sum),
];

/// The reference at `p` (the scenario's `[reference]`, or a component of a `sum`).
pub(super) fn reference(ck: &Check<'_, '_>, p: &FieldPath) -> Result<Reference, ScenarioError> {
    let value = required(ck.doc, p)?;
    let (kind, parse) = dispatch(ck.doc, p, "reference type", REFERENCE_TYPES)?;
    parse(ck, p, &kind, value)
}

const SKIP: &[&str] = &["type"];

fn constant(
    ck: &Check<'_, '_>,
    p: &FieldPath,
    _kind: &str,
    value: &Spanned<DeValue<'_>>,
) -> Result<Reference, ScenarioError> {
    let r: ConstantRaw = ck.doc.section(p, value, SKIP)?;
    Ok(Reference::Constant {
        value: ck.finite(&p.key("value"), r.value)?,
    })
}

/// `sinusoid` (`offset + amplitude cos(rate t + phase)`) or `sine` (with `sin`).
fn sinusoid(
    ck: &Check<'_, '_>,
    p: &FieldPath,
    kind: &str,
    value: &Spanned<DeValue<'_>>,
) -> Result<Reference, ScenarioError> {
    let r: SinusoidRaw = ck.doc.section(p, value, SKIP)?;
    let (offset, amplitude, rate, phase) = (
        ck.finite(&p.key("offset"), r.offset)?,
        ck.finite(&p.key("amplitude"), r.amplitude)?,
        ck.finite(&p.key("rate"), r.rate)?,
        ck.finite(&p.key("phase"), r.phase)?,
    );
    Ok(if kind == "sine" {
        Reference::Sine {
            offset,
            amplitude,
            rate,
            phase,
        }
    } else {
        Reference::Sinusoid {
            offset,
            amplitude,
            rate,
            phase,
        }
    })
}

fn steps(
    ck: &Check<'_, '_>,
    p: &FieldPath,
    _kind: &str,
    value: &Spanned<DeValue<'_>>,
) -> Result<Reference, ScenarioError> {
    let doc = ck.doc;
    let r: StepsRaw = doc.section(p, value, SKIP)?;
    let mut steps = Vec::with_capacity(r.steps.len());
    let mut last = f64::NEG_INFINITY;
    for (i, s) in r.steps.iter().enumerate() {
        let sp = p.key("steps").index(i);
        let time = ck.finite(&sp.key("time"), s.time)?;
        if time <= last {
            return Err(doc.error(&sp.key("time"), "step times must be strictly increasing"));
        }
        last = time;
        steps.push((time, ck.finite(&sp.key("value"), s.value)?));
    }
    Ok(Reference::Steps {
        initial: ck.finite(&p.key("initial"), r.initial)?,
        steps,
    })
}

fn ramp(
    ck: &Check<'_, '_>,
    p: &FieldPath,
    _kind: &str,
    value: &Spanned<DeValue<'_>>,
) -> Result<Reference, ScenarioError> {
    let doc = ck.doc;
    let r: RampRaw = doc.section(p, value, SKIP)?;
    let start = ck.finite(&p.key("start"), r.start)?;
    let stop = match r.stop {
        Some(s) => ck.finite(&p.key("stop"), s)?,
        None => f64::INFINITY,
    };
    if stop <= start {
        return Err(doc.error(&p.key("stop"), "must be after `start`"));
    }
    Ok(Reference::Ramp {
        offset: ck.finite(&p.key("offset"), r.offset)?,
        slope: ck.finite(&p.key("slope"), r.slope)?,
        start,
        stop,
    })
}

fn sum(
    ck: &Check<'_, '_>,
    p: &FieldPath,
    _kind: &str,
    value: &Spanned<DeValue<'_>>,
) -> Result<Reference, ScenarioError> {
    let doc = ck.doc;
    let DeValue::Table(t) = value.get_ref() else {
        return Err(doc.error(p, "expected a table"));
    };
    for (k, _) in t.iter() {
        if k.get_ref() != "type" && k.get_ref() != "components" {
            return Err(doc.error(
                &p.key(k.get_ref()),
                format!("unknown field `{}`, expected `components`", k.get_ref()),
            ));
        }
    }
    let cp = p.key("components");
    let Some(DeValue::Array(items)) = doc.get(&cp).map(|v| v.get_ref()) else {
        return Err(doc.error(&cp, "a `sum` needs `components`, an array of references"));
    };
    if items.is_empty() {
        return Err(doc.error(&cp, "needs at least one component"));
    }
    let parts = (0..items.len())
        .map(|i| reference(ck, &cp.index(i)))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Reference::Sum(parts))
}
