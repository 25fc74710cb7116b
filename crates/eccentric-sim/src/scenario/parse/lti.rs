//! Scenario sections for LTI plants, time-domain disturbances and the AFC (Guo &
//! Bodson): `[plant] type = "two_mass" | "transfer_function"`,
//! `[disturbance] domain = "time"`, `[[controller]] type = "afc"`.

use super::{Check, ConstantRaw, HarmonicRaw, harmonics, required, type_of};
use crate::controller::{AfcForm, AfcSpec, AfcSpecError, Discretization};
use crate::disturbance::{Disturbance, FrequencyProfile, HarmonicSeries};
use crate::lti::TransferFunction;
use crate::plant::{LtiPlant, Mass, TwoMassOutput, TwoMassSpringDamper};
use crate::scenario::source::{Document, FieldPath, ScenarioError};
use crate::scenario::{ControllerKind, LtiModel, PlantSpec};
use crate::simulate::Simulation;
use eccentric::afc::Algorithm;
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
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    kind: &str,
    value: &Spanned<DeValue<'_>>,
    disturbance: Disturbance,
) -> Result<PlantSpec, ScenarioError> {
    let p = FieldPath::root("plant");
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
            let r: TwoMassRaw = doc.section(&p, value, &["type"])?;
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
            let r: TfPlantRaw = doc.section(&p, value, &["type"])?;
            let g = tf_from(doc, ck, &p, &r.num, &r.den)?;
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
    let plant = built.map_err(|e| doc.error(&p, e.to_string()))?;
    Ok(PlantSpec::Lti {
        plant: Box::new(plant),
        model,
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TimeDisturbanceRaw {
    harmonics: Vec<HarmonicRaw>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SinusoidRaw {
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
pub(super) fn time_disturbance(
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
            "in the time domain `frequency` is the profile ω_d(t): a table with a `type` \
             (constant, sinusoid, linear)",
        ));
    }
    let skip = &["type"];
    let profile = match type_of(doc, &fp)?.as_str() {
        "constant" => {
            let r: ConstantRaw = doc.section(&fp, fv, skip)?;
            FrequencyProfile::Constant {
                value: ck.finite(&fp.key("value"), r.value)?,
            }
        }
        "sinusoid" => {
            let r: SinusoidRaw = doc.section(&fp, fv, skip)?;
            FrequencyProfile::Sinusoid {
                offset: ck.finite(&fp.key("offset"), r.offset)?,
                amplitude: ck.finite(&fp.key("amplitude"), r.amplitude)?,
                rate: ck.finite(&fp.key("rate"), r.rate)?,
                phase: ck.finite(&fp.key("phase"), r.phase)?,
            }
        }
        "linear" => {
            let r: LinearRaw = doc.section(&fp, fv, skip)?;
            FrequencyProfile::Linear {
                start: ck.finite(&fp.key("start"), r.start)?,
                slope: ck.finite(&fp.key("slope"), r.slope)?,
            }
        }
        other => {
            return Err(doc.error(
                &fp.key("type"),
                format!("unknown frequency profile `{other}`, expected one of constant, sinusoid, linear"),
            ));
        }
    };
    Ok(Some(Disturbance::Time {
        profile,
        series: HarmonicSeries::new(1.0, harmonics),
    }))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AfcRaw {
    #[serde(default)]
    algorithm: AlgorithmName,
    gain: f64,
    #[serde(default)]
    form: FormName,
    prefilter_discretization: Option<DiscretizationName>,
    #[serde(default = "foh")]
    regressor_discretization: DiscretizationName,
    command_lead: Option<f64>,
    theta0: Option<Vec<f64>>,
}

fn foh() -> DiscretizationName {
    DiscretizationName::Foh
}

#[derive(Deserialize, Default)]
#[serde(rename_all = "snake_case")]
enum AlgorithmName {
    #[default]
    AugmentedError,
    Gradient,
}

#[derive(Deserialize, Default)]
#[serde(rename_all = "snake_case")]
enum FormName {
    #[default]
    Adaptive,
    Ltv,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum DiscretizationName {
    Tustin,
    Zoh,
    Foh,
}

impl From<DiscretizationName> for Discretization {
    fn from(d: DiscretizationName) -> Self {
        match d {
            DiscretizationName::Tustin => Discretization::Tustin,
            DiscretizationName::Zoh => Discretization::Zoh,
            DiscretizationName::Foh => Discretization::Foh,
        }
    }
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
fn tf_value(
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

/// `[[controller]] type = "afc"`.
pub(super) fn afc_controller(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    cp: &FieldPath,
    item: &Spanned<DeValue<'_>>,
    sim: &Simulation,
    plant: &PlantSpec,
) -> Result<ControllerKind, ScenarioError> {
    let raw: AfcRaw = doc.section(cp, item, &["type", "name", "plant_estimate", "prefilter"])?;
    let PlantSpec::Lti { plant: lti, .. } = plant else {
        return Err(doc.error(
            &cp.key("type"),
            "an `afc` compensator regulates the output of an LTI plant (`two_mass` or `transfer_function`)",
        ));
    };
    let ep = cp.key("plant_estimate");
    let plant_estimate = match doc.get(&ep) {
        Some(v) => tf_value(doc, ck, &ep, v, lti)?,
        None => lti
            .command_path()
            .map_err(|e| doc.error(&ep, e.to_string()))?,
    };
    let pp = cp.key("prefilter");
    let prefilter = match (doc.get(&pp), raw.prefilter_discretization) {
        (Some(v), how) => Some((
            tf_value(doc, ck, &pp, v, lti)?,
            how.map_or(Discretization::Tustin, Discretization::from),
        )),
        (None, Some(_)) => {
            return Err(doc.error(
                &cp.key("prefilter_discretization"),
                "only applies with a `prefilter`",
            ));
        }
        (None, None) => None,
    };
    let tp = cp.key("theta0");
    let theta0 = match raw.theta0 {
        None => [0.0, 0.0],
        Some(v) => {
            let [a, b] = v.as_slice() else {
                return Err(doc.error(&tp, format!("needs two values [θ_c, θ_s], got {}", v.len())));
            };
            [ck.finite(&tp.index(0), *a)?, ck.finite(&tp.index(1), *b)?]
        }
    };
    let spec = AfcSpec {
        algorithm: match raw.algorithm {
            AlgorithmName::AugmentedError => Algorithm::AugmentedError,
            AlgorithmName::Gradient => Algorithm::Gradient,
        },
        gain: ck.positive(&cp.key("gain"), raw.gain)?,
        sample_time: sim.sample_time,
        plant_estimate,
        prefilter,
        regressor_discretization: raw.regressor_discretization.into(),
        command_lead: match raw.command_lead {
            None => sim.sample_time / 2.0,
            Some(l) => ck.non_negative(&cp.key("command_lead"), l)?,
        },
        form: match raw.form {
            FormName::Adaptive => AfcForm::Adaptive,
            FormName::Ltv => AfcForm::Ltv,
        },
        theta0,
    };
    let controller = spec.build().map_err(|e| {
        let field = match &e {
            AfcSpecError::Config(c) if c.field() == "sample_time" => {
                FieldPath::root("simulation").key("sample_time")
            }
            other => cp.key(other.field()),
        };
        doc.error(&field, e.to_string())
    })?;
    Ok(ControllerKind::Afc {
        spec,
        controller: Box::new(controller),
    })
}
