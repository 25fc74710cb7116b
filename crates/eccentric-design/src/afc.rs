//! The AFC's sampled plant models: from the continuous-time description of Guo &
//! Bodson's compensator to the core crate's configuration ([`eccentric::afc`]).
//!
//! An [`AfcSpec`] states the compensator in continuous-time terms, as the paper does:
//! the plant estimate `P̂(s)` as a transfer function, the adaptation gain `g`, the
//! law, and optionally a prefilter between the adaptive law's output `ū` and the plant
//! (the approximate inverse `P̂2⁻¹(s)` of the paper's Fig. 13). [`AfcSpec::sampled`]
//! samples them:
//!
//! * `P̂` for the held command by the zero-order hold (exact for it) read before the
//!   update ([`DiscreteStateSpace::output_before_update`]), so that with `P̂ = P` the
//!   estimate `P̂[u]` is exactly the plant's response to the held command at the
//!   samples, and the algebraic loop of a plant with feedthrough never arises;
//! * `P̂` for the smooth regressor by the first-order hold (default; `O(h²)`) or the
//!   zero-order hold (which leaves an `O(h)` bias in the augmented error: kept for
//!   comparison);
//! * the prefilter by Tustin (default: its frequency response is matched without the
//!   extra half-sample delay of a ZOH equivalent) or by the zero-order hold.
//!
//! Both are padded to the fixed order [`AFC_MAX_ORDER`] of the core filter. The result,
//! a [`SampledAfc`], is the core configuration in the parameter form ([`AfcConfig`]) or
//! the LTV form (`eccentric::afc::LtvConfig`), with the sampled prefilter for the core's
//! `eccentric::filter::Prefiltered` around it: what a firmware build compiles in, and
//! what the laboratory's adapter (`eccentric_sim::controller::afc_controller`) runs.

use crate::lti::{DiscreteStateSpace, LtiError, Stability, TransferFunction};
use eccentric::afc::{AfcConfig, AfcParams, Algorithm};
use eccentric::filter::StateSpaceFilter;

/// The largest order of the sampled plant estimate and of the prefilter.
pub const AFC_MAX_ORDER: usize = 10;

/// How a continuous-time filter is sampled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Discretization {
    /// Tustin (bilinear).
    Tustin,
    /// Zero-order hold.
    Zoh,
    /// First-order (triangle) hold.
    Foh,
}

/// Which of the two equivalent implementations runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AfcForm {
    /// The adaptive parameters `θ` (eqs. (7)–(9)).
    #[default]
    Adaptive,
    /// The linear time-varying compensator of Theorem 1 (eqs. (16)–(17)).
    Ltv,
}

/// An AFC in continuous-time terms.
#[derive(Debug, Clone, PartialEq)]
pub struct AfcSpec {
    /// The adaptation law.
    pub algorithm: Algorithm,
    /// The adaptation gain `g`.
    pub gain: f64,
    /// The sample period (s).
    pub sample_time: f64,
    /// The plant estimate `P̂(s)`: proper and stable.
    pub plant_estimate: TransferFunction,
    /// An optional filter from the law's output `ū` to the command `u`, and how it is
    /// sampled: proper and stable.
    pub prefilter: Option<(TransferFunction, Discretization)>,
    /// How `P̂` is sampled for the regressor (first-order hold recommended).
    pub regressor_discretization: Discretization,
    /// Lead `ℓ` (s) of the command's phase, `u_k = w(α_k + ω_k ℓ)ᵀθ` (`h/2` recommended).
    pub command_lead: f64,
    /// Parameter form or LTV form.
    pub form: AfcForm,
    /// Initial parameters `θ(0)`.
    pub theta0: [f64; 2],
}

/// Why an [`AfcSpec`] could not be built; each names the parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AfcSpecError {
    /// The plant estimate cannot be sampled into a stable filter.
    #[error("plant_estimate: {0}")]
    PlantEstimate(String),
    /// The prefilter cannot be sampled into a stable filter.
    #[error("prefilter: {0}")]
    Prefilter(String),
    /// The core refused a parameter.
    #[error("{0}")]
    Config(eccentric::ConfigError),
}

impl AfcSpecError {
    /// The name of the offending parameter (`plant_estimate`, `prefilter`, `gain`, …).
    pub fn field(&self) -> &'static str {
        match self {
            AfcSpecError::PlantEstimate(_) => "plant_estimate",
            AfcSpecError::Prefilter(_) => "prefilter",
            AfcSpecError::Config(e) => e.field(),
        }
    }
}

/// Samples a continuous filter, checking it is proper and stable.
fn sample(g: &TransferFunction, h: f64, how: Discretization) -> Result<DiscreteStateSpace, String> {
    if !g.is_proper() {
        return Err(format!(
            "{g} is improper (more zeros than poles): it cannot be realised"
        ));
    }
    // A marginal filter (a pole on the imaginary axis or the unit circle to within
    // `lti::MARGINAL_TOLERANCE`) would not forget its initial state: refused like an
    // unstable one.
    match g.stability() {
        Ok(Stability::Stable) => {}
        Ok(verdict) => return Err(format!("{g} is not stable ({verdict})")),
        Err(e) => return Err(format!("the poles of {g} could not be computed: {e}")),
    }
    let ss = g.to_state_space().map_err(|e| e.to_string())?;
    let d = match how {
        Discretization::Zoh => ss.zoh(h),
        Discretization::Foh => ss.foh(h),
        Discretization::Tustin => ss.tustin(h),
    }
    .map_err(|e| e.to_string())?;
    match d.stability() {
        Ok(Stability::Stable) => Ok(d),
        Ok(verdict) => Err(format!("{g} sampled at {h} s is not stable ({verdict})")),
        Err(e) => Err(format!(
            "the poles of {g} sampled at {h} s could not be computed: {e}"
        )),
    }
}

fn filter(d: &DiscreteStateSpace) -> Result<StateSpaceFilter<f64, AFC_MAX_ORDER>, String> {
    d.to_filter::<AFC_MAX_ORDER>().map_err(|e| match e {
        LtiError::TooLarge { order, max } => {
            format!("sampled order {order} exceeds the largest supported order {max}")
        }
        other => other.to_string(),
    })
}

impl AfcSpec {
    /// `P̂` sampled by the zero-order hold, its output read before the update (order
    /// `n + 1` if `P̂` is biproper, `n` otherwise).
    pub fn sampled_estimate(&self) -> Result<DiscreteStateSpace, AfcSpecError> {
        sample(&self.plant_estimate, self.sample_time, Discretization::Zoh)
            .map(|d| d.output_before_update())
            .map_err(AfcSpecError::PlantEstimate)
    }

    /// `P̂` sampled for the regressor.
    pub fn sampled_regressor_estimate(&self) -> Result<DiscreteStateSpace, AfcSpecError> {
        sample(
            &self.plant_estimate,
            self.sample_time,
            self.regressor_discretization,
        )
        .map_err(AfcSpecError::PlantEstimate)
    }

    /// The core configuration.
    pub fn config(&self) -> Result<AfcConfig<f64, AFC_MAX_ORDER>, AfcSpecError> {
        let estimate = filter(&self.sampled_estimate()?).map_err(AfcSpecError::PlantEstimate)?;
        let regressor =
            filter(&self.sampled_regressor_estimate()?).map_err(AfcSpecError::PlantEstimate)?;
        AfcConfig::new(AfcParams {
            plant_estimate: estimate,
            regressor_estimate: regressor,
            gain: self.gain,
            sample_time: self.sample_time,
            algorithm: self.algorithm,
            command_lead: self.command_lead,
        })
        .map_err(AfcSpecError::Config)
    }

    /// Samples and validates the compensator: the core configuration, the sampled
    /// prefilter, the form and `θ(0)`.
    pub fn sampled(&self) -> Result<SampledAfc, AfcSpecError> {
        let config = self.config()?;
        let prefilter = match &self.prefilter {
            None => None,
            Some((g, how)) => {
                let d = sample(g, self.sample_time, *how).map_err(AfcSpecError::Prefilter)?;
                Some(filter(&d).map_err(AfcSpecError::Prefilter)?)
            }
        };
        if !self.theta0.iter().all(|v| v.is_finite()) {
            return Err(AfcSpecError::Config(eccentric::ConfigError::NotFinite {
                field: "theta0",
            }));
        }
        Ok(SampledAfc {
            config,
            prefilter,
            form: self.form,
            theta0: self.theta0,
        })
    }
}

/// An [`AfcSpec`] sampled and validated: what the core runs.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledAfc {
    /// The core configuration (of both forms).
    pub config: AfcConfig<f64, AFC_MAX_ORDER>,
    /// The sampled prefilter `P̂2⁻¹`, if any.
    pub prefilter: Option<StateSpaceFilter<f64, AFC_MAX_ORDER>>,
    /// Which form runs.
    pub form: AfcForm,
    /// Initial parameters `θ(0)`.
    pub theta0: [f64; 2],
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eq. (18) of Guo & Bodson, the paper's plant estimate.
    fn spec() -> AfcSpec {
        AfcSpec {
            algorithm: Algorithm::AugmentedError,
            gain: 100.0,
            sample_time: 1e-3,
            plant_estimate: TransferFunction::new(
                &[1.0, 2.0, 200.0, 0.0, 0.0],
                &[1.0, 3.0, 301.0, 200.0, 10000.0],
            )
            .unwrap(),
            prefilter: None,
            regressor_discretization: Discretization::Foh,
            command_lead: 0.5e-3,
            form: AfcForm::Adaptive,
            theta0: [0.0, 0.0],
        }
    }

    /// Eq. (18) is biproper: read before the update, its zero-order hold gains a state
    /// (the held feedthrough, a pole at 0) and loses its feedthrough; the other poles
    /// are `e^{p h}` of the continuous poles `p`, as sampling maps them.
    #[test]
    fn samples_the_paper_s_estimate_with_the_poles_sampling_maps() {
        let s = spec();
        let held = s.sampled_estimate().unwrap();
        assert_eq!(held.order(), 5);
        assert_eq!(held.d()[(0, 0)], 0.0);
        let mut want: Vec<_> = s
            .plant_estimate
            .poles()
            .unwrap()
            .iter()
            .map(|p| (p * s.sample_time).exp())
            .collect();
        want.push(nalgebra::Complex::new(0.0, 0.0));
        let got = held.poles().unwrap();
        for w in &want {
            let nearest = got
                .iter()
                .map(|g| (g - w).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest < 1e-9,
                "pole {w} of the sampled estimate: off by {nearest:e}"
            );
        }
        assert!(s.sampled().unwrap().prefilter.is_none());
    }

    #[test]
    fn refuses_bad_specs_by_field() {
        let mut s = spec();
        s.plant_estimate = TransferFunction::new(&[1.0], &[1.0, -1.0]).unwrap();
        assert_eq!(s.sampled().unwrap_err().field(), "plant_estimate");
        s.plant_estimate = TransferFunction::new(&[1.0, 0.0], &[1.0]).unwrap();
        assert_eq!(s.sampled().unwrap_err().field(), "plant_estimate");
        let mut s = spec();
        s.prefilter = Some((
            TransferFunction::new(&[1.0, 0.0, 0.0], &[1.0, 1.0]).unwrap(),
            Discretization::Tustin,
        ));
        assert_eq!(s.sampled().unwrap_err().field(), "prefilter");
        let mut s = spec();
        s.gain = -1.0;
        assert_eq!(s.sampled().unwrap_err().field(), "gain");
        let mut s = spec();
        s.plant_estimate = TransferFunction::new(&[1.0], &[1.0; 12]).unwrap();
        let e = s.sampled().unwrap_err();
        assert_eq!(e.field(), "plant_estimate");
        let mut s = spec();
        s.theta0 = [f64::NAN, 0.0];
        assert_eq!(s.sampled().unwrap_err().field(), "theta0");
        let mut s = spec();
        s.command_lead = -1.0;
        assert_eq!(s.sampled().unwrap_err().field(), "command_lead");
    }
}
