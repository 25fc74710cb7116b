//! The AFC of the core crate ([`eccentric::afc`]) in the sampled-data loop.
//!
//! The sampled plant models and the core configuration come from the design crate
//! ([`eccentric_design::afc`]); here a [`SampledAfc`] is wrapped, as it ships, in the
//! generic [`Adapted`], which passes the measured output and the known phase `α_d` and
//! frequency ([`super::Sample::phase`], [`super::Sample::phase_rate`]) to the core and
//! returns `u = P̂2⁻¹[ū]` (or `ū`).

use super::{Adapted, Controller};
use eccentric::afc::{AfcState, LtvConfig, LtvState};
use eccentric::filter::{Prefiltered, PrefilteredState};
use eccentric_design::afc::{AfcForm, AfcSpec, AfcSpecError, SampledAfc};

/// The compensator of `spec` at its initial state, in the generic adapter.
pub fn build_afc(spec: &AfcSpec) -> Result<Box<dyn Controller>, AfcSpecError> {
    Ok(afc_controller(&spec.sampled()?))
}

/// The sampled AFC at its initial state: the core's parameter or LTV form, inside
/// the core's [`Prefiltered`] if there is a prefilter, in the generic [`Adapted`].
pub fn afc_controller(sampled: &SampledAfc) -> Box<dyn Controller> {
    let (config, theta0) = (sampled.config, sampled.theta0);
    match (sampled.form, sampled.prefilter) {
        (AfcForm::Adaptive, None) => Box::new(Adapted::new(config, AfcState::new(theta0))),
        (AfcForm::Adaptive, Some(f)) => Box::new(Adapted::new(
            Prefiltered::new(config, f),
            PrefilteredState::new(AfcState::new(theta0)),
        )),
        (AfcForm::Ltv, None) => {
            Box::new(Adapted::new(LtvConfig::new(config), LtvState::new(theta0)))
        }
        (AfcForm::Ltv, Some(f)) => Box::new(Adapted::new(
            Prefiltered::new(LtvConfig::new(config), f),
            PrefilteredState::new(LtvState::new(theta0)),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::disturbance::{Disturbance, FrequencyProfile, HarmonicSeries};
    use crate::ode::Integrator;
    use crate::plant::{Mass, TwoMassSpringDamper};
    use crate::reference::Reference;
    use crate::sensor::SensorConfig;
    use crate::simulate::{Simulation, simulate};
    use eccentric::afc::Algorithm;
    use eccentric_design::afc::Discretization;

    fn spec() -> AfcSpec {
        AfcSpec {
            algorithm: Algorithm::AugmentedError,
            gain: 100.0,
            sample_time: 1e-3,
            plant_estimate: TwoMassSpringDamper::paper(Mass::Second)
                .state_space()
                .unwrap()
                .transfer_function(0, 0)
                .unwrap(),
            prefilter: None,
            regressor_discretization: Discretization::Foh,
            command_lead: 0.5e-3,
            form: AfcForm::Adaptive,
            theta0: [0.0, 0.0],
        }
    }

    /// With P̂ = P and no disturbance, the estimate P̂[u] equals the plant's output at
    /// every sample (the exact sampled model, read before the update), for an arbitrary
    /// command: here the AFC's own, driven from θ(0) ≠ 0 by a disturbance-free plant.
    #[test]
    fn the_sampled_estimate_is_exact_for_the_held_command() {
        let mut s = spec();
        s.theta0 = [0.7, -0.4];
        s.gain = 1e-9; // θ barely moves: u is a sinusoid of fixed amplitude
        let mut c = build_afc(&s).unwrap();
        let plant = TwoMassSpringDamper::paper(Mass::Second)
            .plant(Disturbance::Time {
                profile: FrequencyProfile::Sinusoid {
                    offset: 18.0,
                    amplitude: -15.0,
                    rate: 1.25,
                    phase: 0.0,
                },
                // Zero amplitude: the phase is known, the disturbance absent.
                series: HarmonicSeries::single(0.0, 1.0, 0.0),
            })
            .unwrap();
        let sim = Simulation {
            duration: 3.0,
            sample_time: 1e-3,
            integrator: Integrator::Rk4 { substeps: 10 },
            divergence_threshold: 1e9,
        };
        let r = simulate(
            &plant,
            &Reference::Constant { value: 0.0 },
            SensorConfig::default(),
            &mut c,
            &sim,
        );
        let y = r.trace.column("y").unwrap();
        let est = r.trace.column("estimate").unwrap();
        let ymax = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let gap = y
            .iter()
            .zip(est)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(ymax > 0.1);
        assert!(
            gap < 1e-9 * ymax,
            "max |y − P̂[u]| = {gap:e}, max |y| = {ymax}"
        );
    }
}
