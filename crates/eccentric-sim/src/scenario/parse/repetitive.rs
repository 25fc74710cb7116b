//! `[[controller]] type = "repetitive"`: the position-domain repetitive compensator (Wu,
//! She & Cai), with `K1` and `K2` given or designed.

use super::EmptyRaw;
use super::controller::{Controllers, SKIP as CONTROLLER_SKIP};
use super::defaults::one;
use super::{Dispatch, dispatch};
use crate::scenario::source::{Document, FieldPath, ScenarioError};
use crate::scenario::{ControllerKind, PlantSpec, RepetitiveDesign};
use eccentric::repetitive::{
    FirstOrderModel, InnerLoop, IntervalModel, RepetitiveConfig, RepetitiveParams,
};
use eccentric_design::repetitive::k1::{ControlPenalty, K1Design, design_k1};
use eccentric_design::repetitive::k2::{K2Design, Weight, design_k2};
use serde::Deserialize;
use toml::Spanned;
use toml::de::DeValue;

#[derive(Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case")]
enum InnerLoopName {
    #[default]
    Nonlinear,
    Linear,
}

#[derive(Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case")]
enum IntervalName {
    #[default]
    HeldSpeed,
    Exact,
}

#[derive(Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case")]
enum PenaltyName {
    #[default]
    StepIncrements,
    Printed,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RepetitiveRaw {
    period_samples: usize,
    period: Option<f64>,
    #[serde(default)]
    inner_loop: InnerLoopName,
    standard_speed: Option<f64>,
    interval: Option<IntervalName>,
    min_speed: Option<f64>,
    inertia: Option<f64>,
    damping: Option<f64>,
    input_gain: Option<f64>,
    rho: Option<f64>,
    q: Option<usize>,
    k1_penalty: Option<PenaltyName>,
    k1_bar: Option<Vec<f64>>,
    k2: Option<Vec<f64>>,
    k2_order: Option<usize>,
    weight: Option<toml::Value>,
    grid: Option<usize>,
    output_limit: Option<f64>,
    stall_timeout: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LowPassRaw {
    pole: f64,
    #[serde(default = "one")]
    order: u32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RationalRaw {
    num: Vec<f64>,
    den: Vec<f64>,
}

/// A weight parser: the `weight` table at `wp` of type `kind`.
type WeightParser =
    fn(&Document<'_>, &FieldPath, &str, &Spanned<DeValue<'_>>) -> Result<Weight, ScenarioError>;

/// The weight types, in the order an error lists them.
const WEIGHT_TYPES: Dispatch<WeightParser> = &[
    ("one", one_weight),
    ("low_pass", low_pass),
    ("low_pass_with_zero", low_pass),
    ("rational", rational),
];

/// The `weight` of the `K2` design: `W̃ = 1` unless given.
fn weight(doc: &Document<'_>, wp: &FieldPath) -> Result<Weight, ScenarioError> {
    let Some(value) = doc.get(wp) else {
        return Ok(Weight::one());
    };
    let (kind, parse) = dispatch(doc, wp, "weight type", WEIGHT_TYPES)?;
    parse(doc, wp, &kind, value)
}

const SKIP: &[&str] = &["type"];

fn one_weight(
    doc: &Document<'_>,
    wp: &FieldPath,
    _kind: &str,
    value: &Spanned<DeValue<'_>>,
) -> Result<Weight, ScenarioError> {
    let _: EmptyRaw = doc.section(wp, value, SKIP)?;
    Ok(Weight::one())
}

/// `low_pass` or `low_pass_with_zero`.
fn low_pass(
    doc: &Document<'_>,
    wp: &FieldPath,
    kind: &str,
    value: &Spanned<DeValue<'_>>,
) -> Result<Weight, ScenarioError> {
    let r: LowPassRaw = doc.section(wp, value, SKIP)?;
    if !(r.pole.is_finite() && (0.0..1.0).contains(&r.pole)) {
        return Err(doc.error(
            &wp.key("pole"),
            format!("must be in [0, 1), got {}", r.pole),
        ));
    }
    if r.order == 0 || r.order > 8 {
        return Err(doc.error(&wp.key("order"), "must be between 1 and 8"));
    }
    Ok(if kind == "low_pass" {
        Weight::low_pass(r.pole, r.order)
    } else {
        Weight::low_pass_with_zero(r.pole, r.order)
    })
}

fn rational(
    doc: &Document<'_>,
    wp: &FieldPath,
    _kind: &str,
    value: &Spanned<DeValue<'_>>,
) -> Result<Weight, ScenarioError> {
    let r: RationalRaw = doc.section(wp, value, SKIP)?;
    Ok(Weight {
        num: r.num,
        den: r.den,
    })
}

/// Coefficients the convex solver returns as zero to its tolerance are zero.
const SNAP: f64 = 1e-8;

/// The largest `(k2_order + 1) × grid` of a K2 design: about 10 s of design.
pub(crate) const MAX_K2_DESIGN: usize = 120_000;

pub(super) fn parse(
    cx: &Controllers<'_, '_, '_>,
    cp: &FieldPath,
    item: &Spanned<DeValue<'_>>,
) -> Result<ControllerKind, ScenarioError> {
    let (ck, doc, plant) = (cx.ck, cx.ck.doc, cx.plant);
    let r: RepetitiveRaw = doc.section(cp, item, CONTROLLER_SKIP)?;
    let key = |k: &str| cp.key(k);
    let conflict = |field: &str, with: &str| {
        doc.error(
            &key(field),
            format!("cannot be given together with `{with}`"),
        )
    };
    // The model: by default the plant's own.
    let physical = match plant {
        PlantSpec::FirstOrder(p) => Some((p.inertia, p.damping, p.input_gain)),
        // Other rotors: their inertia, no linear damping, unit input gain; plants without
        // an inertia need the model given explicitly.
        other => other.plant().nominal_inertia().map(|j| (j, 0.0, 1.0)),
    };
    let (j0, d0, b0) = physical.unwrap_or((f64::NAN, f64::NAN, f64::NAN));
    let inertia = ck.positive(&key("inertia"), r.inertia.unwrap_or(j0))?;
    let damping = ck.non_negative(&key("damping"), r.damping.unwrap_or(d0))?;
    let input_gain = ck.nonzero(&key("input_gain"), r.input_gain.unwrap_or(b0))?;
    let model = FirstOrderModel::from_physical(inertia, damping, input_gain);

    if r.period_samples < 2 || r.period_samples > 100_000 {
        return Err(doc.error(&key("period_samples"), "must be between 2 and 100000"));
    }
    let period = ck.positive(&key("period"), r.period.unwrap_or(core::f64::consts::TAU))?;
    let sample_angle = period / r.period_samples as f64;

    let inner_loop = match r.inner_loop {
        InnerLoopName::Nonlinear => {
            if r.standard_speed.is_some() {
                return Err(doc.error(
                    &key("standard_speed"),
                    "only applies to `inner_loop = \"linear\"`",
                ));
            }
            InnerLoop::Nonlinear {
                interval: match r.interval.unwrap_or_default() {
                    IntervalName::HeldSpeed => IntervalModel::HeldSpeed,
                    IntervalName::Exact => IntervalModel::Exact,
                },
                min_speed: ck.positive(&key("min_speed"), r.min_speed.unwrap_or(0.01))?,
            }
        }
        InnerLoopName::Linear => {
            for (f, v) in [
                ("interval", r.interval.is_some()),
                ("min_speed", r.min_speed.is_some()),
            ] {
                if v {
                    return Err(doc.error(&key(f), "only applies to `inner_loop = \"nonlinear\"`"));
                }
            }
            let Some(w0) = r.standard_speed else {
                return Err(doc.error(
                    &key("standard_speed"),
                    "the linear design needs its `standard_speed` (rad/s)",
                ));
            };
            InnerLoop::Linear {
                standard_speed: ck.positive(&key("standard_speed"), w0)?,
            }
        }
    };

    // K1: given, or designed from (ρ, q).
    let (k1_bar, k1_design) = match &r.k1_bar {
        Some(k) => {
            for (f, v) in [
                ("rho", r.rho.is_some()),
                ("q", r.q.is_some()),
                ("k1_penalty", r.k1_penalty.is_some()),
            ] {
                if v {
                    return Err(conflict(f, "k1_bar"));
                }
            }
            for (i, c) in k.iter().enumerate() {
                ck.finite(&key("k1_bar").index(i), *c)?;
            }
            (k.clone(), None::<K1Design>)
        }
        None => {
            let rho = ck.non_negative(&key("rho"), r.rho.unwrap_or(1.0))?;
            let q = r.q.unwrap_or(11);
            if q > 1000 {
                return Err(doc.error(&key("q"), "must be at most 1000"));
            }
            let penalty = match r.k1_penalty.unwrap_or_default() {
                PenaltyName::StepIncrements => ControlPenalty::StepIncrements,
                PenaltyName::Printed => ControlPenalty::Printed,
            };
            let d =
                design_k1(q, rho, penalty).map_err(|e| doc.error(&key("rho"), e.to_string()))?;
            (d.k1_bar.clone(), Some(d))
        }
    };

    // K2: given, or designed from the weight.
    let (k2, k2_design, weight_used) = match &r.k2 {
        Some(k) => {
            for (f, v) in [
                ("k2_order", r.k2_order.is_some()),
                ("weight", r.weight.is_some()),
                ("grid", r.grid.is_some()),
            ] {
                if v {
                    return Err(conflict(f, "k2"));
                }
            }
            for (i, c) in k.iter().enumerate() {
                ck.finite(&key("k2").index(i), *c)?;
            }
            (k.clone(), None::<K2Design>, None)
        }
        None => {
            let w = weight(doc, &key("weight"))?;
            let order = r.k2_order.unwrap_or(10);
            let grid = r.grid.unwrap_or(512);
            // The design is a linear programme of (order + 1) variables and 3 · grid
            // constraints; its time and memory grow with the product (measured: 6.6 s and
            // 30 MB at 51 × 2000, 118 s and 220 MB at 201 × 5000).
            if (order.saturating_add(1)).saturating_mul(grid) > MAX_K2_DESIGN {
                let field = if r.grid.is_some() { "grid" } else { "k2_order" };
                return Err(doc.error(
                    &key(field),
                    format!(
                        "(k2_order + 1) × grid = {} is more than the {MAX_K2_DESIGN} a K2 design may take",
                        (order.saturating_add(1)).saturating_mul(grid)
                    ),
                ));
            }
            let d = design_k2(&w, order, grid).map_err(|e| {
                let field = match &e {
                    eccentric_design::repetitive::DesignError::Invalid { field, .. } => *field,
                    eccentric_design::repetitive::DesignError::Solver(_) => "weight",
                };
                doc.error(&key(field), e.to_string())
            })?;
            let mut k2: Vec<f64> =
                d.k2.iter()
                    .map(|c| if c.abs() < SNAP { 0.0 } else { *c })
                    .collect();
            while k2.last() == Some(&0.0) {
                k2.pop();
            }
            (k2, Some(d), Some(w))
        }
    };

    let output_limit = match r.output_limit {
        Some(l) => ck.positive(&key("output_limit"), l)?,
        None => f64::INFINITY,
    };
    // The 1 s default decides the report's Fig. 5 fraction (see `docs/errata.md#rep-7`).
    let stall_timeout = ck.positive(&key("stall_timeout"), r.stall_timeout.unwrap_or(1.0))?;
    let config = RepetitiveConfig::new(RepetitiveParams {
        model,
        sample_angle,
        period_samples: r.period_samples,
        k1_bar,
        k2,
        inner_loop,
        output_limit,
    })
    .map_err(|e| {
        let field = match e.field() {
            "a" => "damping",
            "b" | "psi" => "input_gain",
            "sample_angle" => "period",
            f => f,
        };
        doc.error(&key(field), e.to_string())
    })?;
    Ok(ControllerKind::Repetitive {
        config,
        stall_timeout,
        design: Box::new(RepetitiveDesign {
            k1: k1_design,
            k2: k2_design,
            weight: weight_used,
        }),
    })
}

#[cfg(test)]
mod tests {
    use crate::scenario::{ControllerKind, PlantSpec, Scenario, ScenarioError};
    use eccentric::repetitive::InnerLoop;
    use std::path::Path;

    const BASE: &str = r#"name = "rep"

[simulation]
duration = 2.0
sample_time = 0.001

[plant]
type = "first_order"
inertia = 0.1
damping = 1.0

[disturbance]
frequency = 1.0
start = 0.5
harmonics = [{ amplitude = 2.0, phase = -1.5707963267948966 }]

[reference]
type = "constant"
value = 20.0

[[controller]]
name = "nonlinear"
type = "repetitive"
period_samples = 36
"#;

    fn parse(text: &str) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml(text, Path::new("rep.toml"))
    }

    #[track_caller]
    fn refused(extra: &str, field: &str, says: &str) {
        let text = format!("{BASE}{extra}\n");
        let e = parse(&text).expect_err("must be refused");
        assert_eq!(e.field(), Some(field), "{e}");
        // The error is on the added line that holds the field (or its inline table).
        let keys: Vec<&str> = field.split('.').skip(1).collect();
        let skip = BASE.lines().count();
        let line = text
            .lines()
            .enumerate()
            .skip(skip)
            .find(|(_, l)| keys.iter().any(|k| l.trim_start().starts_with(k)))
            .map(|(i, _)| i + 1)
            // A missing field is reported at its table.
            .or_else(|| {
                text.lines()
                    .position(|l| l.starts_with("[[controller]]"))
                    .map(|i| i + 1)
            });
        assert_eq!(e.line(), line, "{e}");
        assert!(e.to_string().contains(says), "`{e}` should say `{says}`");
    }

    #[test]
    fn accepts_the_defaults_and_designs_k1_and_k2() {
        let s = parse(BASE).unwrap();
        let PlantSpec::FirstOrder(p) = &s.plant else {
            panic!("first_order plant")
        };
        assert_eq!((p.inertia, p.damping, p.input_gain), (0.1, 1.0, 1.0));
        assert_eq!(p.initial_velocity, 20.0, "starts at the reference");
        let ControllerKind::Repetitive {
            config,
            stall_timeout,
            design,
        } = &s.controllers[0].kind
        else {
            panic!("repetitive")
        };
        let q = config.params();
        assert!((q.sample_angle - std::f64::consts::TAU / 36.0).abs() < 1e-15);
        assert_eq!(q.k1_bar.len(), 12, "q = 11 by default");
        assert!(q.k2.is_empty(), "W̃ = 1 gives K2 = 0");
        assert!((design.k2.as_ref().unwrap().value_fine - 1.0).abs() < 1e-6);
        assert_eq!(*stall_timeout, 1.0);
        assert!(matches!(q.inner_loop, InnerLoop::Nonlinear { .. }));
    }

    #[test]
    fn a_low_pass_weight_gives_its_k2() {
        let s = parse(&format!(
            "{BASE}weight = {{ type = \"low_pass\", pole = 0.6 }}\nk2_order = 3\n"
        ))
        .unwrap();
        let ControllerKind::Repetitive { config, .. } = &s.controllers[0].kind else {
            panic!()
        };
        let k2 = &config.params().k2;
        assert!((k2[0] - 0.6).abs() < 1e-4, "{k2:?}");
    }

    #[test]
    fn refuses_bad_fields_at_their_line() {
        refused(
            "inner_loop = \"linear\"",
            "controller[0].standard_speed",
            "standard_speed",
        );
        refused(
            "standard_speed = 20.0",
            "controller[0].standard_speed",
            "only applies",
        );
        refused(
            "inner_loop = \"linear\"\nstandard_speed = 20.0\ninterval = \"exact\"",
            "controller[0].interval",
            "only applies",
        );
        refused("k1_bar = [0.1]\nrho = 2.0", "controller[0].rho", "k1_bar");
        refused("k2 = [0.1]\nk2_order = 2", "controller[0].k2_order", "k2");
        refused(
            "weight = { type = \"low_pass\", pole = 1.5 }",
            "controller[0].weight.pole",
            "[0, 1)",
        );
        refused(
            "weight = { type = \"bessel\" }",
            "controller[0].weight.type",
            "unknown weight type",
        );
        refused(
            "weight = { type = \"rational\", num = [1.0], den = [1.0, -2.0] }",
            "controller[0].weight",
            "unstable",
        );
        refused("min_speed = 0.0", "controller[0].min_speed", "positive");
        refused(
            "stall_timeout = -1.0",
            "controller[0].stall_timeout",
            "positive",
        );
        refused("rho = -1.0", "controller[0].rho", "negative");
        refused("lambda = 3.0", "controller[0].lambda", "unknown field");
        refused("k2_order = 4\ngrid = 5", "controller[0].grid", "between");
    }

    #[test]
    fn refuses_bad_plant_and_disturbance_fields() {
        let e = parse(&BASE.replace("damping = 1.0", "damping = -1.0")).unwrap_err();
        assert_eq!(e.field(), Some("plant.damping"));
        let e = parse(&BASE.replace("start = 0.5", "start = -0.5")).unwrap_err();
        assert_eq!(e.field(), Some("disturbance.start"));
        let e = parse(&BASE.replace("period_samples = 36", "period_samples = 1")).unwrap_err();
        assert_eq!(e.field(), Some("controller[0].period_samples"));
        let e = parse(&BASE.replace(
            "damping = 1.0",
            "damping = 1.0\noutput_disturbance = { frequency = 0.0, harmonics = [{ amplitude = 1.0 }] }",
        ))
        .unwrap_err();
        assert_eq!(e.field(), Some("plant.output_disturbance.frequency"));
    }
}
