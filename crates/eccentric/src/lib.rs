//! # eccentric — compensators for position-dependent periodic disturbances
//!
//! Eccentric rolls and wheels, cogging, and bearing or gear friction that varies with
//! angle all produce a torque that is a periodic function of the shaft *position*, not of
//! time. This crate holds the compensators that reject it, written to run inside motor
//! control firmware:
//!
//! * [`aec`] — the adaptive eccentricity compensator of Canudas de Wit & Praly (2000),
//!   an adaptive observer with a velocity-dependent internal model that learns a
//!   disturbance of unknown amplitude *and unknown frequency*.
//! * [`pi`] — the PI / P velocity regulator the paper compares against.
//! * [`afc`] — adaptive feedforward cancellation with an augmented error (Guo & Bodson):
//!   cancels a sinusoid of known, rapidly varying frequency at the output of a stable LTI
//!   plant, stable for any adaptation gain when the plant model is exact; with its
//!   linear time-varying equivalent (Theorem 1) and the plain gradient it is compared to.
//! * [`filter`] — fixed-size discrete state-space filters (the AFC's plant estimate), and
//!   [`filter::Prefiltered`], a filter on any compensator's command.
//! * [`friction`] — the LuGre friction model and the friction feedforward `F̂` that the
//!   paper adds to either compensator on its test rig (eqs. (42)–(44)).
//! * [`repetitive`] — the position-domain nonlinear repetitive controller of Wu, She &
//!   Cai: sampled every `Δθ` of rotation, an input–output linearising inner loop and a
//!   two-degree-of-freedom repetitive outer loop that cancels a disturbance periodic in
//!   the shaft angle at any speed.
//!
//! Everything here is `no_std`, allocation-free and generic over `f32` and `f64`
//! (through [`Float`]). Each compensator is split, as in quartiq's `idsp`, into an
//! immutable configuration validated from physical units at construction (an invalid
//! gain is a [`ConfigError`], never a panic) and a plain state struct whose fields are
//! public for telemetry, and every one is called the same way, through the
//! [`Compensator`] trait ([`compensator`] explains it): [`Compensator::update`] takes one
//! sample and returns the command (no allocation, no panic, no I/O), and
//! [`Compensator::telemetry`] names and reports the internals. Compensators of one family
//! (the velocity loop: AEC, PI, friction feedforward, repetitive) are interchangeable
//! behind it; compositions ([`friction::FrictionCompensated`], [`filter::Prefiltered`])
//! are compensators too. [`Split`] keeps a configuration and its state as one object.
//!
//! ## Sign conventions shared by all velocity compensators
//!
//! The plant is `J dv/dt = u + d(x)`: `u` is the commanded torque (N m), `d` the
//! disturbance torque acting *with* the command, `x` the shaft angle (rad), `v = dx/dt`
//! (rad/s). The tracking error is `e = v_d − v` ([`Setpoint::velocity`] minus
//! [`Measurement::velocity`]). A disturbance estimate `ẑ1` estimates `d`, so
//! compensation *subtracts* it from the command.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod aec;
pub mod afc;
pub mod compensator;
pub mod fault;
pub mod filter;
pub mod friction;
pub mod pi;
pub mod repetitive;

mod float;
mod validate;

pub use compensator::{AfcInput, Compensator, Signal, Split, Trigger, VelocityInput};
pub use fault::{FaultKind, FaultState, Plausibility, PlausibilityParams};
pub use float::Float;

/// What the compensator should track at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Setpoint<T> {
    /// Desired velocity `v_d` (rad/s).
    pub velocity: T,
    /// Desired acceleration `dv_d/dt` (rad/s²), used for the inertia feedforward `J dv_d/dt`.
    pub acceleration: T,
}

/// What a drive measures at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement<T> {
    /// Shaft angle `x` (rad), unwrapped (it does not reset each revolution).
    pub position: T,
    /// Shaft velocity `v` (rad/s), as the drive estimates it (for example a position
    /// difference over one sample).
    pub velocity: T,
}

/// Predictor or compensator operation of an adaptive observer (the paper's `s`).
///
/// The observer learns in both modes; only in [`Mode::Compensator`] is its disturbance
/// estimate subtracted from the command. Switching never changes the observer states,
/// so it can be done at run time without a jump in them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// `s = 0`: predict the disturbance (diagnostics), leave the command untouched.
    #[default]
    Predictor,
    /// `s = 1`: predict and cancel the disturbance.
    Compensator,
}

impl Mode {
    /// The paper's selector `s`: 0 for the predictor, 1 for the compensator.
    pub fn s<T: Float>(self) -> T {
        match self {
            Mode::Predictor => T::zero(),
            Mode::Compensator => T::one(),
        }
    }
}

/// Why a configuration was refused.
///
/// `field` is the name of the offending parameter, spelled as in the parameter structs
/// (and in scenario files), so that a front end can point at it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ConfigError {
    /// The value is NaN or infinite.
    #[error("`{field}` must be a finite number")]
    NotFinite {
        /// The parameter's name.
        field: &'static str,
    },
    /// The value must be strictly positive.
    #[error("`{field}` must be positive")]
    NotPositive {
        /// The parameter's name.
        field: &'static str,
    },
    /// The value must not be negative.
    #[error("`{field}` must not be negative")]
    Negative {
        /// The parameter's name.
        field: &'static str,
    },
    /// The value is outside the range in which the discretisation is stable or meaningful.
    #[error("`{field}` is out of range: {reason}")]
    OutOfRange {
        /// The parameter's name.
        field: &'static str,
        /// The rule that was broken.
        reason: &'static str,
    },
}

impl ConfigError {
    /// The name of the parameter that was refused.
    pub fn field(&self) -> &'static str {
        match *self {
            ConfigError::NotFinite { field }
            | ConfigError::NotPositive { field }
            | ConfigError::Negative { field }
            | ConfigError::OutOfRange { field, .. } => field,
        }
    }
}

/// Test helpers shared by the compensators' unit tests.
#[cfg(test)]
pub(crate) mod testing {
    use crate::{Compensator, Float, Measurement, Setpoint, Split, VelocityInput};

    /// Runs the same velocity-loop compensator in `f64` (`reference`) and in `T`
    /// (`candidate`) over `n` samples of 1 ms, with `(v_d, dv_d/dt, v) = input(t)`, and
    /// returns the largest difference of their commands. For `T = f64` it must be exactly 0.
    pub(crate) fn precision_gap<T, R, C>(
        mut reference: Split<R, R::State>,
        mut candidate: Split<C, C::State>,
        n: usize,
        input: impl Fn(f64) -> (f64, f64, f64),
    ) -> f64
    where
        T: Float,
        R: Compensator<f64, Input = VelocityInput<f64>>,
        C: Compensator<T, Input = VelocityInput<T>>,
    {
        let mut worst: f64 = 0.0;
        for k in 0..n {
            let (vd, ad, v) = input(k as f64 * 1e-3);
            let u64 = reference.update(VelocityInput::new(
                Setpoint {
                    velocity: vd,
                    acceleration: ad,
                },
                Measurement {
                    position: 0.0,
                    velocity: v,
                },
            ));
            let ut: T = candidate.update(VelocityInput::new(
                Setpoint {
                    velocity: T::of(vd),
                    acceleration: T::of(ad),
                },
                Measurement {
                    position: T::zero(),
                    velocity: T::of(v),
                },
            ));
            worst = worst.max((u64 - ut.as_f64()).abs());
        }
        worst
    }
}

/// The README's Rust examples, compiled and run as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
struct ReadmeDoctests;
