//! From the TOML document to a validated [`Scenario`].
//!
//! Each section is deserialised on its own (with `deny_unknown_fields`), so that serde's
//! errors keep their spans; sections with a `type` are dispatched by reading `type`
//! first. Then every value is range-checked, and the compensators' configurations are
//! built, so that their own validation errors are reported at their fields too.

mod lti;
mod repetitive;

use super::source::{Document, FieldPath, ScenarioError};
use super::{ControllerKind, ControllerSpec, Panel, PlantSpec, Scenario, Window};
use crate::disturbance::{Disturbance, Harmonic, HarmonicSeries};
use crate::ode::Integrator;
use crate::plant::{EccentricRig, RigidRotor};
use crate::reference::Reference;
use crate::sensor::{SensorConfig, VelocityEstimate};
use crate::simulate::{Simulation, base_columns};
use eccentric::aec::{AecConfig, AecParams, AecState, ReversalHandling};
use eccentric::friction::{
    FrictionFeedforwardConfig, FrictionFeedforwardParams, LuGre, LuGreParams, Stribeck,
};
use eccentric::pi::{PiConfig, PiParams};
use serde::Deserialize;
use std::collections::BTreeSet;
use std::path::Path;
use toml::Spanned;
use toml::de::DeValue;

const TOP_LEVEL: &[&str] = &[
    "name",
    "description",
    "simulation",
    "plant",
    "disturbance",
    "reference",
    "sensor",
    "controller",
    "metrics",
    "panel",
];

/// Checks on numbers, reporting at a field.
pub(super) struct Check<'d, 'a> {
    doc: &'d Document<'a>,
}

impl Check<'_, '_> {
    pub(super) fn finite(&self, path: &FieldPath, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self
                .doc
                .error(path, format!("must be a finite number, got {v}")))
        }
    }
    pub(super) fn positive(&self, path: &FieldPath, v: f64) -> Result<f64, ScenarioError> {
        let v = self.finite(path, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(self.doc.error(path, format!("must be positive, got {v}")))
        }
    }
    pub(super) fn non_negative(&self, path: &FieldPath, v: f64) -> Result<f64, ScenarioError> {
        let v = self.finite(path, v)?;
        if v >= 0.0 {
            Ok(v)
        } else {
            Err(self
                .doc
                .error(path, format!("must not be negative, got {v}")))
        }
    }
}

pub(super) fn required<'d, 'a>(
    doc: &'d Document<'a>,
    path: &FieldPath,
) -> Result<&'d Spanned<DeValue<'a>>, ScenarioError> {
    doc.get(path)
        .ok_or_else(|| doc.error(path, "missing required field"))
}

/// The `type` of a tagged section.
pub(super) fn type_of(doc: &Document<'_>, path: &FieldPath) -> Result<String, ScenarioError> {
    let p = path.key("type");
    let v = doc
        .get(&p)
        .ok_or_else(|| doc.error(&p, "missing field `type`"))?;
    doc.value::<String>(&p, v)
}

pub(super) fn scenario(doc: &Document<'_>, origin: &Path) -> Result<Scenario, ScenarioError> {
    for (k, _) in doc.root().iter() {
        if !TOP_LEVEL.contains(&k.get_ref().as_ref()) {
            return Err(doc.error(
                &FieldPath::root(k.get_ref()),
                format!(
                    "unknown field `{}`, expected one of {}",
                    k.get_ref(),
                    TOP_LEVEL.join(", ")
                ),
            ));
        }
    }
    let ck = Check { doc };
    let name_path = FieldPath::root("name");
    let name: String = doc.value(&name_path, required(doc, &name_path)?)?;
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(doc.error(
            &name_path,
            "must be a non-empty name of letters, digits, `-` and `_` (it names output folders)",
        ));
    }
    let description = match doc.get(&FieldPath::root("description")) {
        Some(v) => doc.value(&FieldPath::root("description"), v)?,
        None => String::new(),
    };
    let simulation = simulation(doc, &ck)?;
    // Output-regulation plants track nothing: their reference may be left out.
    let reference = if doc.get(&FieldPath::root("reference")).is_none() && lti::is_output_plant(doc)
    {
        Reference::Constant { value: 0.0 }
    } else {
        reference(doc, &ck, &FieldPath::root("reference"))?
    };
    let disturbance = disturbance(doc, &ck)?;
    let plant = plant(doc, &ck, disturbance, &reference)?;
    let sensor = sensor(doc, &ck)?;
    let controllers = controllers(doc, &ck, &simulation, &plant)?;
    let windows = windows(doc, &ck, &simulation)?;
    let panels = panels(doc, &plant, &controllers)?;
    Ok(Scenario {
        name,
        description,
        source: origin.to_owned(),
        simulation,
        plant,
        reference,
        sensor,
        controllers,
        windows,
        panels,
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SimulationRaw {
    duration: f64,
    sample_time: f64,
    #[serde(default)]
    integrator: IntegratorName,
    substeps: Option<u32>,
    rtol: Option<f64>,
    atol: Option<f64>,
    max_step: Option<f64>,
    divergence_threshold: Option<f64>,
}

#[derive(Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case")]
enum IntegratorName {
    #[default]
    Rk4,
    Dopri5,
    Etdrk4,
}

fn simulation(doc: &Document<'_>, ck: &Check<'_, '_>) -> Result<Simulation, ScenarioError> {
    let p = FieldPath::root("simulation");
    let raw: SimulationRaw = doc.section(&p, required(doc, &p)?, &[])?;
    let duration = ck.positive(&p.key("duration"), raw.duration)?;
    let h = ck.positive(&p.key("sample_time"), raw.sample_time)?;
    if h > duration {
        return Err(doc.error(&p.key("sample_time"), "must not exceed `duration`"));
    }
    let samples = duration / h;
    if samples > 5e7 {
        return Err(doc.error(
            &p.key("sample_time"),
            format!(
                "duration/sample_time = {samples:.3e} samples is more than the 5e7 a run may record"
            ),
        ));
    }
    if (samples - samples.round()).abs() > 1e-6 * samples.max(1.0) {
        return Err(doc.error(
            &p.key("duration"),
            format!("must be a whole number of sample times (duration/sample_time = {samples})"),
        ));
    }
    let integrator = match raw.integrator {
        IntegratorName::Rk4 => {
            for (k, v) in [
                ("rtol", raw.rtol),
                ("atol", raw.atol),
                ("max_step", raw.max_step),
            ] {
                if v.is_some() {
                    return Err(doc.error(
                        &p.key(k),
                        "only applies to `integrator = \"dopri5\"` or `\"etdrk4\"`",
                    ));
                }
            }
            let substeps = raw.substeps.unwrap_or(10);
            if substeps == 0 || substeps > 100_000 {
                return Err(doc.error(&p.key("substeps"), "must be between 1 and 100000"));
            }
            Integrator::Rk4 { substeps }
        }
        name @ (IntegratorName::Dopri5 | IntegratorName::Etdrk4) => {
            if raw.substeps.is_some() {
                return Err(doc.error(&p.key("substeps"), "only applies to `integrator = \"rk4\"`"));
            }
            let rtol = ck.positive(&p.key("rtol"), raw.rtol.unwrap_or(1e-8))?;
            let atol = ck.positive(&p.key("atol"), raw.atol.unwrap_or(1e-10))?;
            let max_step = ck.positive(&p.key("max_step"), raw.max_step.unwrap_or(h))?;
            if name == IntegratorName::Dopri5 {
                Integrator::DormandPrince {
                    rtol,
                    atol,
                    max_step,
                }
            } else {
                Integrator::ExponentialRk4 {
                    rtol,
                    atol,
                    max_step,
                }
            }
        }
    };
    let divergence_threshold = ck.positive(
        &p.key("divergence_threshold"),
        raw.divergence_threshold.unwrap_or(1e9),
    )?;
    Ok(Simulation {
        duration,
        sample_time: h,
        integrator,
        divergence_threshold,
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RigidRaw {
    inertia: f64,
    initial_velocity: Option<f64>,
    #[serde(default)]
    initial_position: f64,
}

fn plant(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    disturbance: Disturbance,
    reference: &Reference,
) -> Result<PlantSpec, ScenarioError> {
    let p = FieldPath::root("plant");
    let value = required(doc, &p)?;
    match type_of(doc, &p)?.as_str() {
        "rigid" => {
            let raw: RigidRaw = doc.section(&p, value, &["type"])?;
            let inertia = ck.positive(&p.key("inertia"), raw.inertia)?;
            let initial_velocity = ck.finite(
                &p.key("initial_velocity"),
                raw.initial_velocity.unwrap_or(reference.at(0.0).velocity),
            )?;
            let initial_position = ck.finite(&p.key("initial_position"), raw.initial_position)?;
            Ok(PlantSpec::Rigid(RigidRotor {
                inertia,
                disturbance,
                initial_position,
                initial_velocity,
            }))
        }
        "rig" => {
            if doc.get(&FieldPath::root("disturbance")).is_some() {
                return Err(doc.error(
                    &FieldPath::root("disturbance"),
                    "the rig makes its own disturbance (its eccentric wheel, see `k_s`, \
                     `wheel_normal_force`): remove `[disturbance]`",
                ));
            }
            let raw: RigRaw = doc.section(&p, value, &["type"])?;
            rig(doc, ck, &p, raw, reference).map(PlantSpec::Rig)
        }
        kind if lti::LTI_PLANT_TYPES.contains(&kind) => {
            lti::lti_plant(doc, ck, kind, value, disturbance)
        }
        "first_order" => repetitive::first_order_plant(doc, ck, &p, value, disturbance, reference),
        other => Err(doc.error(
            &p.key("type"),
            format!(
                "unknown plant type `{other}`, expected one of rigid, rig, two_mass, transfer_function, first_order"
            ),
        )),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RigRaw {
    motor_inertia: Option<f64>,
    load_inertia: Option<f64>,
    gear_ratio: Option<f64>,
    cylinder_radius: Option<f64>,
    wheel_radius_max: Option<f64>,
    wheel_radius_min: Option<f64>,
    k_s: Option<f64>,
    wheel_normal_force: Option<f64>,
    bearing_normal_force: Option<f64>,
    phase: Option<f64>,
    coulomb_friction: Option<f64>,
    sigma0: Option<f64>,
    sigma1: Option<f64>,
    sigma2: Option<f64>,
    stribeck: Option<bool>,
    static_friction: Option<f64>,
    stribeck_velocity: Option<f64>,
    initial_velocity: Option<f64>,
    #[serde(default)]
    initial_position: f64,
}

/// The scenario field of a LuGre parameter, from the core's name for it.
fn lugre_field(core: &str) -> &str {
    match core {
        "coulomb" => "coulomb_friction",
        other => other,
    }
}

fn rig(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    p: &FieldPath,
    raw: RigRaw,
    reference: &Reference,
) -> Result<EccentricRig, ScenarioError> {
    let d = EccentricRig::table_i();
    let dp = d.friction.params();
    let ds = dp.stribeck.expect("Table I has a Stribeck curve");
    let positive =
        |k: &str, v: Option<f64>, default: f64| ck.positive(&p.key(k), v.unwrap_or(default));
    let non_negative =
        |k: &str, v: Option<f64>, default: f64| ck.non_negative(&p.key(k), v.unwrap_or(default));
    let motor_inertia = positive("motor_inertia", raw.motor_inertia, d.motor_inertia)?;
    let load_inertia = non_negative("load_inertia", raw.load_inertia, d.load_inertia)?;
    let gear_ratio = positive("gear_ratio", raw.gear_ratio, d.gear_ratio)?;
    let cylinder_radius = positive("cylinder_radius", raw.cylinder_radius, d.cylinder_radius)?;
    let wheel_radius_max = positive("wheel_radius_max", raw.wheel_radius_max, d.wheel_radius_max)?;
    let wheel_radius_min = positive("wheel_radius_min", raw.wheel_radius_min, d.wheel_radius_min)?;
    if wheel_radius_min > wheel_radius_max {
        return Err(doc.error(
            &p.key("wheel_radius_min"),
            format!("must not exceed `wheel_radius_max` ({wheel_radius_max} m)"),
        ));
    }
    let k_s = non_negative("k_s", raw.k_s, d.k_s)?;
    let wheel_normal_force = non_negative(
        "wheel_normal_force",
        raw.wheel_normal_force,
        d.wheel_normal_force,
    )?;
    let bearing_normal_force = non_negative(
        "bearing_normal_force",
        raw.bearing_normal_force,
        d.bearing_normal_force,
    )?;
    if wheel_normal_force + bearing_normal_force <= 0.0 {
        return Err(doc.error(
            &p.key("bearing_normal_force"),
            "the mean normal force F_Nm + F_N/n must be positive",
        ));
    }
    let phase = ck.finite(&p.key("phase"), raw.phase.unwrap_or(d.phase))?;
    let stribeck = raw.stribeck.unwrap_or(true);
    if !stribeck {
        for (k, v) in [
            ("static_friction", raw.static_friction),
            ("stribeck_velocity", raw.stribeck_velocity),
        ] {
            if v.is_some() {
                return Err(doc.error(&p.key(k), "only applies with `stribeck = true`"));
            }
        }
    }
    let params = LuGreParams {
        sigma0: raw.sigma0.unwrap_or(dp.sigma0),
        sigma1: raw.sigma1.unwrap_or(dp.sigma1),
        sigma2: raw.sigma2.unwrap_or(dp.sigma2),
        coulomb: raw.coulomb_friction.unwrap_or(dp.coulomb),
        stribeck: stribeck.then(|| Stribeck {
            static_friction: raw.static_friction.unwrap_or(ds.static_friction),
            velocity: raw.stribeck_velocity.unwrap_or(ds.velocity),
        }),
    };
    let friction =
        LuGre::new(params).map_err(|e| doc.error(&p.key(lugre_field(e.field())), e.to_string()))?;
    let initial_velocity = ck.finite(
        &p.key("initial_velocity"),
        raw.initial_velocity.unwrap_or(reference.at(0.0).velocity),
    )?;
    let initial_position = ck.finite(&p.key("initial_position"), raw.initial_position)?;
    let rig = EccentricRig {
        motor_inertia,
        load_inertia,
        gear_ratio,
        cylinder_radius,
        wheel_radius_max,
        wheel_radius_min,
        k_s,
        wheel_normal_force,
        bearing_normal_force,
        phase,
        friction,
        initial_position,
        initial_velocity,
    };
    let eps = rig.modulation();
    if eps >= 1.0 {
        return Err(doc.error(
            &p.key("k_s"),
            format!(
                "the normal force would become negative: k_s (R − r)/2 · (F_N/n)/(F_Nm + F_N/n) = {eps} must be below 1"
            ),
        ));
    }
    Ok(rig)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FrictionModelRaw {
    coulomb_friction: Option<f64>,
    sigma0: Option<f64>,
    sigma1: Option<f64>,
    sigma2: Option<f64>,
    #[serde(default)]
    stribeck: bool,
    static_friction: Option<f64>,
    stribeck_velocity: Option<f64>,
}

/// The friction feedforward of a compensator, if `friction_feedforward = true`: its model
/// defaults to the rig's friction without the Stribeck curve (eqs. (43)–(44)).
fn friction_feedforward(
    doc: &Document<'_>,
    cp: &FieldPath,
    plant: &PlantSpec,
    sim: &Simulation,
    enabled: bool,
    model: Option<FrictionModelRaw>,
) -> Result<Option<FrictionFeedforwardConfig<f64>>, ScenarioError> {
    let mp = cp.key("friction_model");
    if !enabled {
        if model.is_some() {
            return Err(doc.error(&mp, "is unused without `friction_feedforward = true`"));
        }
        return Ok(None);
    }
    let m = model.unwrap_or(FrictionModelRaw {
        coulomb_friction: None,
        sigma0: None,
        sigma1: None,
        sigma2: None,
        stribeck: false,
        static_friction: None,
        stribeck_velocity: None,
    });
    if !m.stribeck {
        for (k, v) in [
            ("static_friction", m.static_friction),
            ("stribeck_velocity", m.stribeck_velocity),
        ] {
            if v.is_some() {
                return Err(doc.error(&mp.key(k), "only applies with `stribeck = true`"));
            }
        }
    }
    let plant_model = match plant {
        PlantSpec::Rig(r) => Some(*r.friction.params()),
        _ => None,
    };
    let pick = |k: &str, given: Option<f64>, from: fn(&LuGreParams<f64>) -> Option<f64>| {
        given
            .or_else(|| plant_model.as_ref().and_then(from))
            .ok_or_else(|| {
                doc.error(
                    &mp.key(k),
                    format!(
                        "the plant has no friction model to default to: give `friction_model.{k}`"
                    ),
                )
            })
    };
    let params = LuGreParams {
        coulomb: pick("coulomb_friction", m.coulomb_friction, |p| Some(p.coulomb))?,
        sigma0: pick("sigma0", m.sigma0, |p| Some(p.sigma0))?,
        sigma1: pick("sigma1", m.sigma1, |p| Some(p.sigma1))?,
        sigma2: pick("sigma2", m.sigma2, |p| Some(p.sigma2))?,
        stribeck: if m.stribeck {
            Some(Stribeck {
                static_friction: pick("static_friction", m.static_friction, |p| {
                    p.stribeck.map(|s| s.static_friction)
                })?,
                velocity: pick("stribeck_velocity", m.stribeck_velocity, |p| {
                    p.stribeck.map(|s| s.velocity)
                })?,
            })
        } else {
            None
        },
    };
    FrictionFeedforwardConfig::new(FrictionFeedforwardParams {
        model: params,
        sample_time: sim.sample_time,
    })
    .map(Some)
    .map_err(|e| {
        let field = match e.field() {
            "sample_time" => FieldPath::root("simulation").key("sample_time"),
            f => mp.key(lugre_field(f)),
        };
        doc.error(&field, e.to_string())
    })
}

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
struct HarmonicRaw {
    amplitude: f64,
    #[serde(default)]
    phase: f64,
    order: Option<u32>,
}

fn disturbance(doc: &Document<'_>, ck: &Check<'_, '_>) -> Result<Disturbance, ScenarioError> {
    let p = FieldPath::root("disturbance");
    let Some(value) = doc.get(&p) else {
        return Ok(Disturbance::None);
    };
    if let Some(d) = lti::time_disturbance(doc, ck, &p, value)? {
        return Ok(d);
    }
    let raw: DisturbanceRaw = doc.section(&p, value, &[])?;
    let Domain::Position = raw.domain;
    position_series(doc, ck, &p, raw.frequency, &raw.harmonics, raw.start)
}

/// The `harmonics` array at `p.harmonics`: at least one term, orders ≥ 1 (default: the
/// index + 1), finite amplitudes and phases.
fn harmonics(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    p: &FieldPath,
    raw: &[HarmonicRaw],
) -> Result<Vec<Harmonic>, ScenarioError> {
    if raw.is_empty() {
        return Err(doc.error(&p.key("harmonics"), "needs at least one harmonic"));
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
fn position_series(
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
struct ConstantRaw {
    value: f64,
}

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

fn reference(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    p: &FieldPath,
) -> Result<Reference, ScenarioError> {
    let value = required(doc, p)?;
    let kind = type_of(doc, p)?;
    let skip = &["type"];
    Ok(match kind.as_str() {
        "constant" => {
            let r: ConstantRaw = doc.section(p, value, skip)?;
            Reference::Constant {
                value: ck.finite(&p.key("value"), r.value)?,
            }
        }
        "sinusoid" | "sine" => {
            let r: SinusoidRaw = doc.section(p, value, skip)?;
            let (offset, amplitude, rate, phase) = (
                ck.finite(&p.key("offset"), r.offset)?,
                ck.finite(&p.key("amplitude"), r.amplitude)?,
                ck.finite(&p.key("rate"), r.rate)?,
                ck.finite(&p.key("phase"), r.phase)?,
            );
            if kind == "sine" {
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
            }
        }
        "steps" => {
            let r: StepsRaw = doc.section(p, value, skip)?;
            let mut steps = Vec::with_capacity(r.steps.len());
            let mut last = f64::NEG_INFINITY;
            for (i, s) in r.steps.iter().enumerate() {
                let sp = p.key("steps").index(i);
                let time = ck.finite(&sp.key("time"), s.time)?;
                if time <= last {
                    return Err(
                        doc.error(&sp.key("time"), "step times must be strictly increasing")
                    );
                }
                last = time;
                steps.push((time, ck.finite(&sp.key("value"), s.value)?));
            }
            Reference::Steps {
                initial: ck.finite(&p.key("initial"), r.initial)?,
                steps,
            }
        }
        "ramp" => {
            let r: RampRaw = doc.section(p, value, skip)?;
            let start = ck.finite(&p.key("start"), r.start)?;
            let stop = match r.stop {
                Some(s) => ck.finite(&p.key("stop"), s)?,
                None => f64::INFINITY,
            };
            if stop <= start {
                return Err(doc.error(&p.key("stop"), "must be after `start`"));
            }
            Reference::Ramp {
                offset: ck.finite(&p.key("offset"), r.offset)?,
                slope: ck.finite(&p.key("slope"), r.slope)?,
                start,
                stop,
            }
        }
        "sum" => {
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
                .map(|i| reference(doc, ck, &cp.index(i)))
                .collect::<Result<Vec<_>, _>>()?;
            Reference::Sum(parts)
        }
        other => {
            return Err(doc.error(
                &p.key("type"),
                format!(
                    "unknown reference type `{other}`, expected one of constant, sinusoid, sine, steps, ramp, sum"
                ),
            ));
        }
    })
}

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

fn sensor(doc: &Document<'_>, ck: &Check<'_, '_>) -> Result<SensorConfig, ScenarioError> {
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
}

fn one() -> u32 {
    1
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PiRaw {
    kp: f64,
    #[serde(default)]
    ki: f64,
    inertia: Option<f64>,
    #[serde(default = "yes")]
    feedforward: bool,
    output_limit: Option<f64>,
    #[serde(default)]
    friction_feedforward: bool,
    friction_model: Option<FrictionModelRaw>,
}

fn yes() -> bool {
    true
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EmptyRaw {}

/// The plant's inertia, for compensators that default to it.
fn nominal_inertia(
    doc: &Document<'_>,
    path: &FieldPath,
    plant: &PlantSpec,
    given: Option<f64>,
) -> Result<f64, ScenarioError> {
    match given.or_else(|| plant.plant().nominal_inertia()) {
        Some(j) => Ok(j),
        None => Err(doc.error(
            path,
            "the plant has no inertia to default to: give `inertia`",
        )),
    }
}

fn controllers(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    sim: &Simulation,
    plant: &PlantSpec,
) -> Result<Vec<ControllerSpec>, ScenarioError> {
    let p = FieldPath::root("controller");
    let value = required(doc, &p)?;
    let DeValue::Array(items) = value.get_ref() else {
        return Err(doc.error(&p, "expected one or more `[[controller]]` tables"));
    };
    if items.is_empty() {
        return Err(doc.error(&p, "needs at least one controller"));
    }
    let mut names = BTreeSet::new();
    let mut out = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        let cp = p.index(i);
        let np = cp.key("name");
        let name: String = doc.value(
            &np,
            doc.get(&np)
                .ok_or_else(|| doc.error(&np, "missing field `name`"))?,
        )?;
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(doc.error(&np, "must be a non-empty name of letters, digits, `-` and `_` (it names the trace file)"));
        }
        if !names.insert(name.clone()) {
            return Err(doc.error(&np, format!("duplicate controller name `{name}`")));
        }
        let skip = &["type", "name"];
        // A compensator's own validation names its parameter; map it to the field.
        let config_error = |e: eccentric::ConfigError| {
            let field = match e.field() {
                "sample_time" => FieldPath::root("simulation").key("sample_time"),
                f => cp.key(f),
            };
            doc.error(&field, e.to_string())
        };
        // The AEC and the PI take an optional friction feedforward around them.
        let with_feedforward = |kind: ControllerKind, enabled, model| match friction_feedforward(
            doc, &cp, plant, sim, enabled, model,
        )? {
            Some(ff) => ControllerKind::with_friction_feedforward(kind, ff)
                .ok_or_else(|| doc.error(&cp.key("friction_feedforward"), "is not available here")),
            None => Ok(kind),
        };
        let kind = match type_of(doc, &cp)?.as_str() {
            "aec" => {
                let r: AecRaw = doc.section(&cp, item, skip)?;
                let inertia = nominal_inertia(doc, &cp.key("inertia"), plant, r.inertia)?;
                let config = AecConfig::new(AecParams {
                    inertia,
                    kv: r.kv,
                    k0: r.k0,
                    k1: r.k1,
                    gamma: r.gamma,
                    sample_time: sim.sample_time,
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
                with_feedforward(kind, r.friction_feedforward, r.friction_model)?
            }
            "pi" => {
                let r: PiRaw = doc.section(&cp, item, skip)?;
                let inertia = if r.feedforward {
                    nominal_inertia(doc, &cp.key("inertia"), plant, r.inertia)?
                } else {
                    if r.inertia.is_some() {
                        return Err(
                            doc.error(&cp.key("inertia"), "is unused with `feedforward = false`")
                        );
                    }
                    0.0
                };
                let config = PiConfig::new(PiParams {
                    kp: r.kp,
                    ki: r.ki,
                    inertia,
                    sample_time: sim.sample_time,
                    output_limit: r.output_limit.unwrap_or(f64::INFINITY),
                })
                .map_err(config_error)?;
                let kind = ControllerKind::Pi { config };
                with_feedforward(kind, r.friction_feedforward, r.friction_model)?
            }
            "open_loop" => {
                let _: EmptyRaw = doc.section(&cp, item, skip)?;
                ControllerKind::OpenLoop
            }
            "afc" => lti::afc_controller(doc, ck, &cp, item, sim, plant)?,
            "repetitive" => repetitive::repetitive_controller(doc, ck, &cp, item, plant)?,
            other => {
                return Err(doc.error(
                    &cp.key("type"),
                    format!(
                        "unknown controller type `{other}`, expected one of aec, pi, open_loop, afc, repetitive"
                    ),
                ));
            }
        };
        out.push(ControllerSpec { name, kind });
    }
    Ok(out)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MetricsRaw {
    #[serde(default)]
    windows: Vec<WindowRaw>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WindowRaw {
    name: String,
    start: f64,
    end: f64,
}

fn windows(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
    sim: &Simulation,
) -> Result<Vec<Window>, ScenarioError> {
    let p = FieldPath::root("metrics");
    let Some(value) = doc.get(&p) else {
        return Ok(Vec::new());
    };
    let raw: MetricsRaw = doc.section(&p, value, &[])?;
    let mut names = BTreeSet::new();
    let mut out = Vec::new();
    for (i, w) in raw.windows.into_iter().enumerate() {
        let wp = p.key("windows").index(i);
        if w.name.is_empty() || w.name == "whole" || !names.insert(w.name.clone()) {
            return Err(doc.error(
                &wp.key("name"),
                "must be a non-empty, unique name other than `whole`",
            ));
        }
        let start = ck.non_negative(&wp.key("start"), w.start)?;
        let end = ck.finite(&wp.key("end"), w.end)?;
        if end <= start {
            return Err(doc.error(&wp.key("end"), "must be after `start`"));
        }
        if end > sim.duration * (1.0 + 1e-12) {
            return Err(doc.error(
                &wp.key("end"),
                format!("is beyond the run's duration ({} s)", sim.duration),
            ));
        }
        out.push(Window {
            name: w.name,
            start,
            end,
        });
    }
    Ok(out)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PanelRaw {
    title: String,
    columns: Vec<String>,
}

fn panels(
    doc: &Document<'_>,
    plant: &PlantSpec,
    controllers: &[ControllerSpec],
) -> Result<Option<Vec<Panel>>, ScenarioError> {
    let p = FieldPath::root("panel");
    let Some(value) = doc.get(&p) else {
        return Ok(None);
    };
    let DeValue::Array(items) = value.get_ref() else {
        return Err(doc.error(&p, "expected one or more `[[panel]]` tables"));
    };
    let mut known: BTreeSet<&str> = base_columns(plant.plant().kind())
        .iter()
        .map(|c| c.name)
        .collect();
    for c in controllers {
        known.extend(c.kind.telemetry_columns().iter().map(|c| c.name));
    }
    let mut out = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let pp = p.index(i);
        let raw: PanelRaw = doc.section(&pp, item, &[])?;
        if raw.columns.is_empty() {
            return Err(doc.error(&pp.key("columns"), "needs at least one column"));
        }
        for (j, c) in raw.columns.iter().enumerate() {
            if c == "t" || !known.contains(c.as_str()) {
                return Err(doc.error(
                    &pp.key("columns").index(j),
                    format!(
                        "unknown column `{c}`, expected one of {}",
                        known
                            .iter()
                            .filter(|k| **k != "t")
                            .copied()
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
        }
        out.push(Panel {
            title: raw.title,
            columns: raw.columns,
        });
    }
    Ok(Some(out))
}
