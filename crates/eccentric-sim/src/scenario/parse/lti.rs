//! `[plant] type = "two_mass" | "transfer_function"`: the LTI plants of the AFC paper,
//! and the transfer-function values that the AFC's fields also take.

use super::Check;
use crate::disturbance::Disturbance;
use crate::plant::{LtiPlant, Mass, TwoMassOutput, TwoMassSpringDamper};
use crate::reference::Reference;
use crate::scenario::source::{Document, FieldPath, ScenarioError};
use crate::scenario::{LtiModel, PlantSpec};
use eccentric_design::lti::TransferFunction;
use serde::Deserialize;
use toml::Spanned;
use toml::de::DeValue;

/// The `type`s of `[plant]` handled here.
pub(super) const LTI_PLANT_TYPES: &[&str] = &["two_mass", "transfer_function"];

/// Whether `[plant]` names an output-regulation plant (whose reference may be omitted).
pub(super) fn is_output_plant(doc: &Document<'_>) -> bool {
    let p = FieldPath::root("plant").key("type");
    matches!(doc.get(&p).map(|v| v.get_ref()), Some(DeValue::String(s)) if LTI_PLANT_TYPES.contains(&s.as_ref()))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TwoMassRaw {
    m1: f64,
    m2: f64,
    k1: f64,
    k2: f64,
    c1: f64,
    c2: f64,
    #[serde(default)]
    control: MassName,
    #[serde(default)]
    output: OutputName,
    initial_state: Option<Vec<f64>>,
}

#[derive(Deserialize, Default)]
#[serde(rename_all = "snake_case")]
enum MassName {
    Mass1,
    #[default]
    Mass2,
}

#[derive(Deserialize, Default)]
#[serde(rename_all = "snake_case")]
enum OutputName {
    Position,
    Velocity,
    #[default]
    Acceleration,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TfPlantRaw {
    num: Vec<f64>,
    den: Vec<f64>,
    initial_state: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TfRaw {
    num: Vec<f64>,
    den: Vec<f64>,
}

/// A transfer function from `num` and `den` at `path`, every coefficient checked.
fn tf_from(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    path: &FieldPath,
    num: &[f64],
    den: &[f64],
) -> Result<TransferFunction, ScenarioError> {
    for (key, coefs) in [("num", num), ("den", den)] {
        if coefs.is_empty() {
            return Err(doc.error(&path.key(key), "needs at least one coefficient"));
        }
        for (i, c) in coefs.iter().enumerate() {
            ck.finite(&path.key(key).index(i), *c)?;
        }
    }
    TransferFunction::new(num, den).map_err(|e| doc.error(&path.key("den"), e.to_string()))
}

/// `[plant]` of an LTI type.
pub(super) fn lti_plant(
    ck: &Check<'_, '_>,
    p: &FieldPath,
    kind: &str,
    value: &Spanned<DeValue<'_>>,
    disturbance: Disturbance,
    _reference: &Reference,
) -> Result<PlantSpec, ScenarioError> {
    let doc = ck.doc;
    if let Disturbance::Position(_) = disturbance {
        return Err(doc.error(
            &FieldPath::root("disturbance").key("domain"),
            format!(
                "a `{kind}` plant has no shaft angle for a position-domain disturbance: use `domain = \"time\"`"
            ),
        ));
    }
    let (model, initial) = match kind {
        "two_mass" => {
            let r: TwoMassRaw = doc.section(p, value, &["type"])?;
            let m = TwoMassSpringDamper {
                m1: ck.positive(&p.key("m1"), r.m1)?,
                m2: ck.positive(&p.key("m2"), r.m2)?,
                k1: ck.non_negative(&p.key("k1"), r.k1)?,
                k2: ck.non_negative(&p.key("k2"), r.k2)?,
                c1: ck.non_negative(&p.key("c1"), r.c1)?,
                c2: ck.non_negative(&p.key("c2"), r.c2)?,
                control: match r.control {
                    MassName::Mass1 => Mass::First,
                    MassName::Mass2 => Mass::Second,
                },
                output: match r.output {
                    OutputName::Position => TwoMassOutput::Position,
                    OutputName::Velocity => TwoMassOutput::Velocity,
                    OutputName::Acceleration => TwoMassOutput::Acceleration,
                },
            };
            (LtiModel::TwoMass(m), r.initial_state)
        }
        _ => {
            let r: TfPlantRaw = doc.section(p, value, &["type"])?;
            let g = tf_from(doc, ck, p, &r.num, &r.den)?;
            if !g.is_proper() {
                return Err(doc.error(
                    &p.key("num"),
                    format!("{g} is improper (more zeros than poles)"),
                ));
            }
            (LtiModel::TransferFunction(g), r.initial_state)
        }
    };
    let initial = initial.unwrap_or_default();
    for (i, v) in initial.iter().enumerate() {
        ck.finite(&p.key("initial_state").index(i), *v)?;
    }
    let built = match &model {
        LtiModel::TwoMass(m) => m
            .state_space()
            .and_then(|s| LtiPlant::new(s, disturbance, initial)),
        LtiModel::TransferFunction(g) => LtiPlant::from_transfer_function(g, disturbance)
            .and_then(|pl| LtiPlant::new(pl.system().clone(), pl.disturbance().clone(), initial)),
    };
    let plant = built.map_err(|e| doc.error(p, e.to_string()))?;
    Ok(PlantSpec::Lti {
        plant: Box::new(plant),
        model,
    })
}

/// One factor of a transfer-function value.
fn tf_factor(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    path: &FieldPath,
    value: &Spanned<DeValue<'_>>,
    plant: &LtiPlant,
) -> Result<TransferFunction, ScenarioError> {
    match value.get_ref() {
        DeValue::String(s) => {
            let g = match s.as_ref() {
                "plant" => plant.command_path(),
                "disturbance_path" => plant.disturbance_path(),
                other => {
                    return Err(doc.error(
                        path,
                        format!(
                            "unknown transfer function `{other}`, expected `plant`, `disturbance_path` or {{ num = […], den = […] }}"
                        ),
                    ));
                }
            };
            g.map_err(|e| doc.error(path, e.to_string()))
        }
        DeValue::Table(_) => {
            let r: TfRaw = doc.section(path, value, &[])?;
            tf_from(doc, ck, path, &r.num, &r.den)
        }
        other => Err(doc.error(
            path,
            format!(
                "expected `plant`, `disturbance_path`, {{ num = […], den = […] }} or an array of them, found {}",
                other.type_str()
            ),
        )),
    }
}

/// A transfer-function value: one factor, or an array of factors (their product).
pub(super) fn tf_value(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    path: &FieldPath,
    value: &Spanned<DeValue<'_>>,
    plant: &LtiPlant,
) -> Result<TransferFunction, ScenarioError> {
    let DeValue::Array(items) = value.get_ref() else {
        return tf_factor(doc, ck, path, value, plant);
    };
    if items.is_empty() {
        return Err(doc.error(path, "needs at least one factor"));
    }
    let mut g = tf_factor(doc, ck, &path.index(0), &items[0], plant)?;
    for (i, item) in items.iter().enumerate().skip(1) {
        g = g.series(&tf_factor(doc, ck, &path.index(i), item, plant)?);
    }
    Ok(g)
}
