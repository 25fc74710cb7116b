//! `[simulation]`: the run's duration, sample time and integrator.

use super::Check;
use super::required;
use crate::ode::Integrator;
use crate::scenario::source::{Document, FieldPath, ScenarioError};
use crate::simulate::Simulation;
use serde::Deserialize;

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
    Exact,
}

/// The most integration steps a run may take (RK4: samples × substeps; Dormand–Prince:
/// at least `duration / max_step`): about ten minutes of a simple plant on this machine.
pub(crate) const MAX_STEPS: f64 = 1e9;

/// The smallest relative tolerance of the adaptive integrator: 100 ε, below which no
/// step of f64 arithmetic can be accepted (scipy's `solve_ivp` raises it to the same).
pub(crate) const MIN_RTOL: f64 = 100.0 * f64::EPSILON;

pub(super) fn simulation(
    doc: &Document<'_>,
    ck: &Check<'_, '_>,
) -> Result<Simulation, ScenarioError> {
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
        name @ (IntegratorName::Rk4 | IntegratorName::Exact) => {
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
            // RK4's accuracy is set by its step; the exact step's only by the forcing's
            // rate times the step (see `ode::LinearExact`), so one a sample by default.
            let substeps = raw
                .substeps
                .unwrap_or(if name == IntegratorName::Rk4 { 10 } else { 1 });
            if substeps == 0 || substeps > 100_000 {
                return Err(doc.error(&p.key("substeps"), "must be between 1 and 100000"));
            }
            let steps = samples * f64::from(substeps);
            if steps > MAX_STEPS {
                return Err(doc.error(
                    &p.key("substeps"),
                    format!(
                        "duration/sample_time × substeps = {steps:.3e} integration steps is more than the {MAX_STEPS:e} a run may take"
                    ),
                ));
            }
            if name == IntegratorName::Rk4 {
                Integrator::Rk4 { substeps }
            } else {
                Integrator::LinearExact { substeps }
            }
        }
        name @ (IntegratorName::Dopri5 | IntegratorName::Etdrk4) => {
            if raw.substeps.is_some() {
                return Err(doc.error(
                    &p.key("substeps"),
                    "only applies to `integrator = \"rk4\"` or `\"exact\"`",
                ));
            }
            let rtol = ck.positive(&p.key("rtol"), raw.rtol.unwrap_or(1e-8))?;
            if rtol < MIN_RTOL {
                return Err(doc.error(
                    &p.key("rtol"),
                    format!(
                        "must be at least {MIN_RTOL:e} (100 × the f64 epsilon: no step can meet a tighter tolerance), got {rtol:e}"
                    ),
                ));
            }
            let atol = ck.positive(&p.key("atol"), raw.atol.unwrap_or(1e-10))?;
            let max_step = ck.positive(&p.key("max_step"), raw.max_step.unwrap_or(h))?;
            let steps = duration / max_step;
            if steps > MAX_STEPS {
                return Err(doc.error(
                    &p.key("max_step"),
                    format!(
                        "duration/max_step = {steps:.3e} integration steps is more than the {MAX_STEPS:e} a run may take (max_step ≥ {:e} s here)",
                        duration / MAX_STEPS
                    ),
                ));
            }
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
