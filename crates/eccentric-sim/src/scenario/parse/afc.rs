//! `[[controller]] type = "afc"`: adaptive feedforward cancellation (Guo & Bodson), in
//! continuous-time terms ([`AfcSpec`]), sampled here into the core configuration.

use super::controller::{Controllers, SKIP};
use super::lti::{LTI_PLANT_TYPES, tf_value};
use crate::scenario::source::{FieldPath, ScenarioError};
use crate::scenario::{ControllerKind, PlantSpec};
use eccentric::afc::Algorithm;
use eccentric_design::afc::{AfcForm, AfcSpec, AfcSpecError, Discretization};
use serde::Deserialize;
use toml::Spanned;
use toml::de::DeValue;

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

/// `[[controller]] type = "afc"`.
pub(super) fn parse(
    cx: &Controllers<'_, '_, '_>,
    cp: &FieldPath,
    item: &Spanned<DeValue<'_>>,
) -> Result<ControllerKind, ScenarioError> {
    let (ck, doc, sim) = (cx.ck, cx.ck.doc, cx.sim);
    let raw: AfcRaw = doc.section(cp, item, &[SKIP, &["plant_estimate", "prefilter"]].concat())?;
    let PlantSpec::Lti { plant: lti, .. } = cx.plant else {
        return Err(doc.error(
            &cp.key("type"),
            format!(
                "an `afc` compensator regulates the output of an LTI plant (`{}`)",
                LTI_PLANT_TYPES.join("` or `")
            ),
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
    let sampled = spec.sampled().map_err(|e| {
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
        sampled: Box::new(sampled),
    })
}
