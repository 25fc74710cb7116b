//! # PI / P velocity regulator
//!
//! The linear baseline of Canudas de Wit & Praly, Section IV-C: `u = J dv_d/dt + H(s) e`
//! with `e = v_d − v` and `H(s) = k_P + k_I/s` (eq. (45) writes `u = −H(s)(v − v_d)`).
//! With `k_I = 0` it is the P regulator that forms the linear part of the AEC.
//!
//! Under this regulator the disturbance reaches the velocity through the sensitivity
//! `T(s) = 1/(J s + H(s))` (45): a PI attenuates slow disturbances (small `T` at low
//! frequency), which is why the paper finds it competitive with the AEC at low speed.
//!
//! Table II's PI is read as eq. (42) with `H(s) = k_P + k_I/s`: it has the same friction
//! feedforward `F̂` as the AEC, added outside this regulator (`FrictionCompensated`); the
//! paper does not say (see `docs/errata.md#aec-20`).
//!
//! ## Discretisation
//!
//! Sampled every `h` seconds, with a backward-Euler integrator so that the current error
//! acts without an extra sample of delay:
//!
//! ```text
//! i_k = i_{k−1} + k_I h e_k
//! u_k = sat( J a_d,k + k_P e_k + i_k )
//! ```
//!
//! which is `H(z) = k_P + k_I h z/(z − 1)`, first-order accurate against `H(s)` (its
//! frequency response differs from `k_P + k_I/(jω)` by `O(ωh)`).
//!
//! ## Output limit and anti-windup
//!
//! The command is clamped to `±output_limit`. While clamped, the integrator is frozen if
//! integrating the current error would push the command further into the limit
//! (conditional integration, "clamping"); it still integrates an error that pulls the
//! command back. So the integrator holds at the value it had when the limit was reached
//! and the regulator leaves saturation as soon as the error changes sign.
//!
//! ## Bad measurements
//!
//! A measured velocity that is not finite, or implausible by the configured
//! [`Plausibility`] ([`PiConfig::with_plausibility`]; by default only NaN and ±∞ are
//! refused), is refused for that sample ([`crate::fault`]): the last command is held,
//! the integrator untouched, [`PiState::fault`] counts it. A non-finite setpoint or a
//! result that would not be finite (an integrator overflowing) is refused the same way.
//! Before this, a NaN error made `max(−limit)` return the full negative limit for good
//! (`f64::max` ignores NaN) and, without a limit, one infinite sample made every later
//! command infinite.
//!
//! ## Stable range
//!
//! On the rigid plant `J dv/dt = u` with a zero-order hold, the P loop's discrete pole is
//! `1 − k_P h / J`: it needs `k_P h / J < 2` (and `< 1` for no ringing). The paper's
//! `k_P = 50 J`, `h = 1` ms gives 0.05.

use crate::compensator::{Compensator, Signal, Split, Trigger, VelocityInput};
use crate::fault::{FAULT_SIGNALS, FaultKind, FaultState, Plausibility, all_finite};
use crate::validate::{non_negative, positive};
use crate::{ConfigError, Float};

/// Parameters of a [`PiConfig`], in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiParams<T> {
    /// Proportional gain `k_P` (N m s/rad).
    pub kp: T,
    /// Integral gain `k_I` (N m/rad); 0 makes a P regulator.
    pub ki: T,
    /// Inertia of the acceleration feedforward `J dv_d/dt` (kg m²); 0 disables it.
    pub inertia: T,
    /// Sample period `h` (s).
    pub sample_time: T,
    /// Largest command magnitude (N m); `T::infinity()` for none.
    pub output_limit: T,
}

/// A validated, immutable PI configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiConfig<T> {
    params: PiParams<T>,
    plausibility: Plausibility<T>,
}

/// The regulator's memory.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PiState<T> {
    /// Integral term `i_k` (N m).
    pub integral: T,
    /// Whether the last command was clamped.
    pub saturated: bool,
    /// The last command returned, held when a sample is refused.
    pub last_command: T,
    /// Refused samples (see [`crate::fault`]).
    pub fault: FaultState<T>,
}

/// The PI's telemetry, in the order [`Compensator::telemetry`] reports it.
pub const PI_SIGNALS: [Signal; 4] = [
    Signal::new("integral", "N m", "integral term"),
    Signal::new("saturated", "-", "output clamped"),
    FAULT_SIGNALS[0],
    FAULT_SIGNALS[1],
];

impl<T: Float> PiConfig<T> {
    /// Validates the parameters: `kp` and `sample_time` positive, `ki` and `inertia` not
    /// negative, all finite; `output_limit` positive (infinity allowed).
    pub fn new(params: PiParams<T>) -> Result<Self, ConfigError> {
        positive("kp", params.kp)?;
        non_negative("ki", params.ki)?;
        non_negative("inertia", params.inertia)?;
        positive("sample_time", params.sample_time)?;
        let limit = params.output_limit;
        if limit.is_nan() {
            return Err(ConfigError::NotFinite {
                field: "output_limit",
            });
        }
        if limit <= T::zero() {
            return Err(ConfigError::NotPositive {
                field: "output_limit",
            });
        }
        Ok(Self {
            params,
            plausibility: Plausibility::finite_only(),
        })
    }

    /// The validated parameters.
    pub fn params(&self) -> &PiParams<T> {
        &self.params
    }

    /// This configuration with the measured velocity checked by `plausibility` (range in
    /// rad/s, rate in rad/s²; see [`crate::fault`]).
    pub fn with_plausibility(self, plausibility: Plausibility<T>) -> Self {
        Self {
            plausibility,
            ..self
        }
    }

    /// The plausibility check of the measured velocity.
    pub fn plausibility(&self) -> &Plausibility<T> {
        &self.plausibility
    }
}

/// A [`PiConfig`] with its [`PiState`].
pub type Pi<T> = Split<PiConfig<T>, PiState<T>>;

/// The PI as a velocity-loop compensator, sampled every `sample_time`; it has no
/// predictor mode ([`Compensator::set_mode`] does nothing).
impl<T: Float> Compensator<T> for PiConfig<T> {
    type Input = VelocityInput<T>;
    type State = PiState<T>;

    fn update(&self, state: &mut PiState<T>, input: VelocityInput<T>) -> T {
        let VelocityInput {
            setpoint,
            measurement,
        } = input;
        let p = &self.params;
        let h = p.sample_time;
        let v = measurement.velocity;
        let refused = if !all_finite([setpoint.velocity, setpoint.acceleration]) {
            Some(FaultKind::NotFinite)
        } else {
            self.plausibility.check(&state.fault, v, h)
        };
        if let Some(kind) = refused {
            state.fault.reject(kind, h);
            return state.last_command;
        }
        let e = setpoint.velocity - v;
        let base = p.inertia * setpoint.acceleration + p.kp * e;
        let candidate = state.integral + p.ki * h * e;
        let unclamped = base + candidate;
        let limit = p.output_limit;
        let winds_up =
            (unclamped > limit && e > T::zero()) || (unclamped < -limit && e < T::zero());
        let integral = if winds_up { state.integral } else { candidate };
        let raw = base + integral;
        let u = raw.max(-limit).min(limit);
        if !all_finite([integral, u]) {
            state.fault.reject(FaultKind::Result, h);
            return state.last_command;
        }
        state.integral = integral;
        state.saturated = u != raw;
        state.last_command = u;
        state.fault.accept(v);
        u
    }

    fn trigger(&self) -> Trigger<T> {
        Trigger::Period(self.params.sample_time)
    }

    fn telemetry(&self, state: &PiState<T>, sink: &mut dyn FnMut(&Signal, T)) {
        let saturated = if state.saturated { T::one() } else { T::zero() };
        let values = [
            state.integral,
            saturated,
            state.fault.flag(),
            state.fault.count_value(),
        ];
        for (signal, value) in PI_SIGNALS.iter().zip(values) {
            sink(signal, value);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Measurement, Setpoint};
    use proptest::prelude::*;

    fn params<T: Float>() -> PiParams<T> {
        let j = T::of(0.0022);
        PiParams {
            kp: j * T::of(50.0),
            ki: j * T::of(400.0),
            inertia: j,
            sample_time: T::of(1e-3),
            output_limit: T::infinity(),
        }
    }

    fn at(v: f64) -> Measurement<f64> {
        Measurement {
            position: 0.0,
            velocity: v,
        }
    }

    #[test]
    fn refuses_invalid_parameters() {
        let mut p = params::<f64>();
        p.kp = 0.0;
        assert_eq!(PiConfig::new(p).unwrap_err().field(), "kp");
        let mut p = params::<f64>();
        p.ki = -1.0;
        assert_eq!(PiConfig::new(p).unwrap_err().field(), "ki");
        let mut p = params::<f64>();
        p.output_limit = 0.0;
        assert_eq!(PiConfig::new(p).unwrap_err().field(), "output_limit");
        let mut p = params::<f64>();
        p.output_limit = f64::NAN;
        assert_eq!(PiConfig::new(p).unwrap_err().field(), "output_limit");
        let mut p = params::<f64>();
        p.sample_time = f64::INFINITY;
        assert_eq!(PiConfig::new(p).unwrap_err().field(), "sample_time");
    }

    #[test]
    fn integrates_a_constant_error_exactly() {
        let p = params::<f64>();
        let c = PiConfig::new(p).unwrap();
        let mut s = PiState::default();
        let sp = Setpoint {
            velocity: 1.0,
            acceleration: 0.0,
        };
        for k in 1..=100 {
            let u = c.update(&mut s, VelocityInput::new(sp, at(0.5)));
            let expected_i = p.ki * p.sample_time * 0.5 * k as f64;
            assert!((s.integral - expected_i).abs() < 1e-15);
            assert!((u - (p.kp * 0.5 + expected_i)).abs() < 1e-15);
        }
    }

    #[test]
    fn p_regulator_is_feedforward_plus_proportional() {
        let mut p = params::<f64>();
        p.ki = 0.0;
        let c = PiConfig::new(p).unwrap();
        let mut s = PiState::default();
        let sp = Setpoint {
            velocity: 3.0,
            acceleration: 10.0,
        };
        let u = c.update(&mut s, VelocityInput::new(sp, at(1.0)));
        assert_eq!(u, p.inertia * 10.0 + p.kp * 2.0);
        assert_eq!(s.integral, 0.0);
    }

    /// Against a regulator without anti-windup, the clamped one leaves saturation at once
    /// when the error reverses.
    #[test]
    fn anti_windup_holds_the_integrator_in_saturation() {
        let mut p = params::<f64>();
        p.output_limit = 0.2;
        let c = PiConfig::new(p).unwrap();
        let mut s = PiState::default();
        let sp = Setpoint {
            velocity: 10.0,
            acceleration: 0.0,
        };
        // A large error for 1 s: the command saturates.
        for _ in 0..1000 {
            let u = c.update(&mut s, VelocityInput::new(sp, at(0.0)));
            assert!(u <= 0.2);
        }
        assert!(s.saturated);
        // The integrator stopped where the limit was reached (kp*e alone is 1.1 > 0.2,
        // so it never integrated at all).
        assert_eq!(s.integral, 0.0);
        // A small negative error: out of saturation on the first sample.
        let u = c.update(&mut s, VelocityInput::new(sp, at(10.1)));
        assert!(!s.saturated && u < 0.0, "u = {u}");
    }

    /// Closed loop on the exactly discretised rigid plant with a constant disturbance:
    /// the integrator removes the steady-state error (internal model of a constant).
    #[test]
    fn rejects_a_constant_disturbance_in_closed_loop() {
        let p = params::<f64>();
        let c = PiConfig::new(p).unwrap();
        let mut s = PiState::default();
        let sp = Setpoint {
            velocity: 10.0,
            acceleration: 0.0,
        };
        let (j, h, d) = (0.0022, 1e-3, -0.3);
        let mut v = 10.0;
        for _ in 0..20_000 {
            let u = c.update(&mut s, VelocityInput::new(sp, at(v)));
            v += h / j * (u + d);
        }
        assert!((v - 10.0).abs() < 1e-9, "v = {v}");
        assert!((s.integral + d).abs() < 1e-9);
    }

    fn f32_gap<T: Float>() -> f64 {
        let a = Pi::new(PiConfig::new(params::<f64>()).unwrap(), PiState::default());
        let b = Pi::new(PiConfig::new(params::<T>()).unwrap(), PiState::default());
        crate::testing::precision_gap(a, b, 3000, |t| {
            (
                20.0 * t.cos(),
                -20.0 * t.sin(),
                20.0 * t.cos() + 0.3 * (7.0 * t).sin(),
            )
        })
    }

    #[test]
    fn f32_and_f64_agree() {
        assert_eq!(f32_gap::<f64>(), 0.0);
        assert!(f32_gap::<f32>() < 1e-5);
    }

    proptest! {
        /// The command never exceeds the limit, whatever the inputs.
        #[test]
        fn command_respects_the_limit(
            limit in 1e-3f64..10.0,
            errors in proptest::collection::vec(-100.0f64..100.0, 1..200),
        ) {
            let mut p = params::<f64>();
            p.output_limit = limit;
            let c = PiConfig::new(p).unwrap();
            let mut s = PiState::default();
            for e in errors {
                let u = c.update(&mut s, VelocityInput::new(Setpoint { velocity: e, acceleration: 0.0 }, at(0.0)));
                prop_assert!(u.abs() <= limit);
            }
        }
    }

    fn limited<T: Float>(limit: f64, checked: bool) -> PiConfig<T> {
        let mut p = params::<T>();
        p.output_limit = T::of(limit);
        let c = PiConfig::new(p).unwrap();
        if checked {
            c.with_plausibility(crate::testing::robust_speed_check())
        } else {
            c
        }
    }

    fn recovery<T: Float>(
        c: &PiConfig<T>,
        first: usize,
        faults: &[crate::testing::Corruption],
    ) -> crate::testing::Recovery {
        use crate::testing::{RigidPlant, corrupt_velocity, fault_recovery};
        fault_recovery(
            c,
            PiState::default(),
            RigidPlant::new(),
            |p, k| p.input(k),
            corrupt_velocity,
            |p, u| p.advance(u),
            3000,
            first,
            faults,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// Any input, f32 and f64, with and without a limit and a check: every command is
        /// finite and within the limit (issue 11: NaN used to command the full negative
        /// limit for good, and ∞ without a limit ∞ for good).
        #[test]
        fn every_command_is_finite_and_within_the_limit(
            (first, faults) in crate::testing::burst(500..1500, 80, crate::testing::anything()),
        ) {
            for (limit, checked) in [(f64::INFINITY, false), (0.3, false), (0.3, true)] {
                for r in [
                    recovery(&limited::<f64>(limit, checked), first, &faults),
                    recovery(&limited::<f32>(limit, checked), first, &faults),
                ] {
                    // (0.3 in f32 is 0.30000001.)
                    prop_assert!(r.finite && r.max_abs <= limit * (1.0 + 1e-7), "{limit}: {r:?}");
                }
            }
        }

        /// Bursts of faults the check tells and errors it cannot: back within 1 % of the
        /// fault-free command within 0.3 s of the end of the faults.
        #[test]
        fn recovers_from_any_fault_burst(
            (first, faults) in crate::testing::burst(
                1000..2000, 20, crate::testing::recoverable(6.3, 100.0, 0.25)),
        ) {
            for r in [
                recovery(&limited::<f64>(0.3, true), first, &faults),
                recovery(&limited::<f32>(0.3, true), first, &faults),
            ] {
                prop_assert!(r.finite && r.recovery <= 300, "{r:?}");
            }
        }
    }

    /// The faults of issue 11: one NaN measurement, with a limit and without.
    #[test]
    fn a_nan_is_refused_and_the_command_held() {
        for limit in [0.2, f64::INFINITY] {
            let c = limited::<f64>(limit, false);
            let mut s = PiState::default();
            let sp = Setpoint {
                velocity: 10.0,
                acceleration: 0.0,
            };
            let u1 = c.update(&mut s, VelocityInput::new(sp, at(9.9)));
            let before = s;
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let u = c.update(&mut s, VelocityInput::new(sp, at(bad)));
                assert_eq!(u, u1, "{limit}: held");
                assert_eq!(s.integral, before.integral);
            }
            assert_eq!((s.fault.count, s.fault.active), (3, true));
            let u = c.update(&mut s, VelocityInput::new(sp, at(9.9)));
            assert!(u.is_finite() && u > 0.0 && !s.fault.active);
        }
    }
}
