//! `[plant]`: the dispatch on its `type`, and the `rigid` and `rig` plants (the LTI
//! plants are in `lti`, the `first_order` rotor in `first_order`).

use super::{Check, Dispatch, dispatch, first_order, lti, required};
use crate::disturbance::Disturbance;
use crate::plant::{EccentricRig, RigidRotor};
use crate::reference::Reference;
use crate::scenario::PlantSpec;
use crate::scenario::source::{Document, FieldPath, ScenarioError};
use eccentric::friction::{LuGre, LuGreParams, Stribeck};
use serde::Deserialize;
use toml::Spanned;
use toml::de::DeValue;

/// A `[plant]` parser: the section at `path` of type `kind`, with the scenario's
/// disturbance (moved into the plant) and reference (which sets the default initial
/// velocity).
pub(super) type PlantParser = fn(
    &Check<'_, '_>,
    &FieldPath,
    &str,
    &Spanned<DeValue<'_>>,
    Disturbance,
    &Reference,
) -> Result<PlantSpec, ScenarioError>;

/// The plant types, in the order an error lists them.
pub(super) const PLANT_TYPES: Dispatch<PlantParser> = &[
    ("rigid", rigid),
    ("rig", rig),
    ("two_mass", lti::lti_plant),
    ("transfer_function", lti::lti_plant),
    ("first_order", first_order::first_order_plant),
];

pub(super) fn plant(
    ck: &Check<'_, '_>,
    disturbance: Disturbance,
    reference: &Reference,
) -> Result<PlantSpec, ScenarioError> {
    let doc = ck.doc;
    let p = FieldPath::root("plant");
    let value = required(doc, &p)?;
    let (kind, parse) = dispatch(doc, &p, "plant type", PLANT_TYPES)?;
    parse(ck, &p, &kind, value, disturbance, reference)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RigidRaw {
    inertia: f64,
    initial_velocity: Option<f64>,
    #[serde(default)]
    initial_position: f64,
}

fn rigid(
    ck: &Check<'_, '_>,
    p: &FieldPath,
    _kind: &str,
    value: &Spanned<DeValue<'_>>,
    disturbance: Disturbance,
    reference: &Reference,
) -> Result<PlantSpec, ScenarioError> {
    let doc = ck.doc;
    let raw: RigidRaw = doc.section(p, value, &["type"])?;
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

fn rig(
    ck: &Check<'_, '_>,
    p: &FieldPath,
    _kind: &str,
    value: &Spanned<DeValue<'_>>,
    _disturbance: Disturbance,
    reference: &Reference,
) -> Result<PlantSpec, ScenarioError> {
    let doc = ck.doc;
    if doc.get(&FieldPath::root("disturbance")).is_some() {
        return Err(doc.error(
            &FieldPath::root("disturbance"),
            "the rig makes its own disturbance (its eccentric wheel, see `k_s`, \
             `wheel_normal_force`): remove `[disturbance]`",
        ));
    }
    let raw: RigRaw = doc.section(p, value, &["type"])?;
    rig_from(doc, ck, p, raw, reference).map(PlantSpec::Rig)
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
pub(super) fn lugre_field(core: &str) -> &str {
    match core {
        "coulomb" => "coulomb_friction",
        other => other,
    }
}

fn rig_from(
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
