//! `[[controller]] type = "lookup_table"`: the incumbent, a table added to the scenario's
//! PI speed loop, calibrated on the scenario's own rotor before the reference starts
//! (ODrive's or moteus's procedure) or loaded from a firmware file
//! ([`crate::calibration::setup`]).

use super::controller::{Controllers, SKIP, config_error, nominal_inertia};
use super::defaults::yes;
use crate::calibration::moteus::{MoteusCalibration, TABLE_SIZE};
use crate::calibration::odrive::OdriveCalibration;
use crate::calibration::setup::{TableSource, TableUse, prepare};
use crate::machine::MachineRotor;
use crate::scenario::source::{FieldPath, ScenarioError};
use crate::scenario::{ControllerKind, PlantSpec};
use eccentric::fault::Plausibility;
use eccentric::lookup_table::Interpolation;
use eccentric::pi::{PiConfig, PiParams};
use serde::Deserialize;
use toml::Spanned;
use toml::de::DeValue;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LookupTableRaw {
    kp: Option<f64>,
    ki: Option<f64>,
    inertia: Option<f64>,
    #[serde(default = "yes")]
    feedforward: bool,
    output_limit: Option<f64>,
    calibration: CalibrationName,
    bins: Option<usize>,
    table: Option<String>,
    interpolation: Option<InterpolationName>,
    #[serde(default)]
    latency_compensated: bool,
    #[serde(default)]
    zero_shift: f64,
    #[serde(default = "yes")]
    persist: bool,
    control_period: Option<f64>,
    encoder_bandwidth: Option<f64>,
    cpr: Option<u64>,
    poles: Option<u32>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case")]
enum CalibrationName {
    Odrive,
    Moteus,
    File,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum InterpolationName {
    Truncate,
    Nearest,
    Linear,
}

/// The gains of the speed loop the table rides on: this entry's `kp` (and `ki`, 0 if
/// absent), or, when it gives neither, those of the scenario's first `type = "pi"`
/// controller, so that the table and the PI it is compared with share one loop.
fn speed_loop_gains(
    doc: &crate::scenario::source::Document<'_>,
    cp: &FieldPath,
    r: &LookupTableRaw,
) -> Result<(f64, f64), ScenarioError> {
    match (r.kp, r.ki) {
        (Some(kp), ki) => return Ok((kp, ki.unwrap_or(0.0))),
        (None, Some(_)) => {
            return Err(doc.error(&cp.key("kp"), "missing: `ki` is given, so give `kp` too"));
        }
        (None, None) => {}
    }
    let controllers = FieldPath::root("controller");
    let count = match doc.get(&controllers).map(|v| v.get_ref()) {
        Some(DeValue::Array(a)) => a.len(),
        _ => 0,
    };
    for i in 0..count {
        let at = controllers.index(i);
        let is_pi = doc
            .get(&at.key("type"))
            .is_some_and(|t| matches!(t.get_ref(), DeValue::String(s) if s == "pi"));
        if !is_pi {
            continue;
        }
        let gain = |key: &str| -> Result<Option<f64>, ScenarioError> {
            let path = at.key(key);
            doc.get(&path)
                .map(|v| doc.value::<f64>(&path, v))
                .transpose()
        };
        let Some(kp) = gain("kp")? else {
            continue;
        };
        return Ok((kp, gain("ki")?.unwrap_or(0.0)));
    }
    Err(doc.error(
        &cp.key("kp"),
        "missing: give the speed loop's gains (`kp`, `ki`) here, or a `type = \"pi\"` controller in the scenario whose gains the table rides on",
    ))
}

/// The pole count moteus's script divides its speed by, unless given (the docs' motor).
const DEFAULT_POLES: u32 = 14;

pub(super) fn parse(
    cx: &Controllers<'_, '_, '_>,
    cp: &FieldPath,
    item: &Spanned<DeValue<'_>>,
) -> Result<ControllerKind, ScenarioError> {
    let (ck, doc) = (cx.ck, cx.ck.doc);
    let r: LookupTableRaw = doc.section(cp, item, SKIP)?;
    // A drifting or loaded rotor is calibrated as it is before the change.
    let (PlantSpec::Rigid(rotor) | PlantSpec::Machine(MachineRotor { rotor, .. })) = cx.plant
    else {
        return Err(doc.error(
            &cp.key("type"),
            "a lookup table is calibrated on a rigid rotor: `plant.type = \"rigid\"`",
        ));
    };
    let inertia = if r.feedforward {
        nominal_inertia(doc, &cp.key("inertia"), cx.plant, r.inertia)?
    } else {
        0.0
    };
    let (kp, ki) = speed_loop_gains(doc, cp, &r)?;
    let pi = PiConfig::new(PiParams {
        kp,
        ki,
        inertia,
        sample_time: cx.sim.sample_time,
        output_limit: r.output_limit.unwrap_or(f64::INFINITY),
    })
    .map_err(|e| config_error(doc, cp, e))?;
    let unused = |field: &str, why: &str| -> Result<(), ScenarioError> {
        Err(doc.error(&cp.key(field), format!("is unused {why}")))
    };
    let odrive_fields = [
        ("control_period", r.control_period.is_some()),
        ("encoder_bandwidth", r.encoder_bandwidth.is_some()),
        ("cpr", r.cpr.is_some()),
    ];
    let source = match r.calibration {
        CalibrationName::Odrive => {
            if r.poles.is_some() {
                unused("poles", "by ODrive's calibration")?;
            }
            let mut s = OdriveCalibration::firmware(kp, ki);
            s.bins = r.bins.unwrap_or(s.bins);
            s.control_period = r.control_period.unwrap_or(s.control_period);
            s.encoder_bandwidth = r.encoder_bandwidth.unwrap_or(s.encoder_bandwidth);
            s.cpr = r.cpr.unwrap_or(s.cpr);
            s.validate().map_err(|e| {
                let field = match &e {
                    crate::calibration::CalibrationError::Invalid { field, .. } => *field,
                    _ => "calibration",
                };
                doc.error(&cp.key(field), e.to_string())
            })?;
            TableSource::Odrive(s)
        }
        CalibrationName::Moteus => {
            for (field, given) in odrive_fields {
                if given {
                    unused(field, "by moteus's calibration")?;
                }
            }
            if let Some(b) = r.bins.filter(|&b| b != TABLE_SIZE) {
                return Err(doc.error(
                    &cp.key("bins"),
                    format!("moteus's table has {TABLE_SIZE} entries, not {b}"),
                ));
            }
            let s = MoteusCalibration::script(r.poles.unwrap_or(DEFAULT_POLES));
            s.validate()
                .map_err(|e| doc.error(&cp.key("poles"), e.to_string()))?;
            TableSource::Moteus(s)
        }
        CalibrationName::File => {
            for (field, given) in odrive_fields
                .into_iter()
                .chain([("poles", r.poles.is_some()), ("bins", r.bins.is_some())])
            {
                if given {
                    unused(
                        field,
                        "with `calibration = \"file\"` (the file sets the table)",
                    )?;
                }
            }
            let Some(path) = &r.table else {
                return Err(doc.error(
                    &cp.key("table"),
                    "`calibration = \"file\"` needs `table`, the path of a table.csv, an ODrive map or a moteus configuration",
                ));
            };
            TableSource::File(cx.relative(path))
        }
    };
    if r.table.is_some() && r.calibration != CalibrationName::File {
        unused("table", "unless `calibration = \"file\"`")?;
    }
    if r.bins == Some(0) {
        return Err(doc.error(&cp.key("bins"), "must be at least 1"));
    }
    let use_ = TableUse {
        interpolation: r.interpolation.map(|i| match i {
            InterpolationName::Truncate => Interpolation::Truncate,
            InterpolationName::Nearest => Interpolation::Nearest,
            InterpolationName::Linear => Interpolation::Linear,
        }),
        latency_compensated: r.latency_compensated,
        zero_shift: ck.finite(&cp.key("zero_shift"), r.zero_shift)?,
        persist: r.persist,
    };
    let field = if r.calibration == CalibrationName::File {
        "table"
    } else {
        "calibration"
    };
    let prepared = prepare(&source, &use_, rotor, &pi, *cx.sensor, cx.sim.sample_time)
        .map_err(|e| doc.error(&cp.key(field), e.to_string()))?;
    Ok(ControllerKind::LookupTable {
        pi,
        plausibility: Plausibility::finite_only(),
        source: Box::new(source),
        prepared: Box::new(prepared),
    })
}
