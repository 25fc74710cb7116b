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
//! * [`lookup_table`] — table anticogging as ODrive and moteus read their tables (the
//!   incumbent), over any velocity compensator, optionally read half a sample ahead.
//! * [`harmonic_afc`] — Guo & Bodson's AFC per order in the position domain
//!   (`α = k x`, `ω = k v`), several orders at once behind the speed loop, designed online
//!   on the sampled closed loop.
//! * [`fault`] — the plausibility check and fault record every compensator uses to refuse
//!   a NaN, infinite or implausible sample (holding its command, leaving its states
//!   alone) and to return to normal by itself.
//! * [`position`] — encoder counts to a wrapped angle and a velocity by count difference,
//!   and an integer angle trigger: what a caller needs to run for hours in `f32`.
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
pub mod harmonic_afc;
pub mod lookup_table;
pub mod pi;
pub mod position;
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

/// Test helpers shared by the compensators' unit tests, written against the
/// [`Compensator`] trait so that one helper serves every compensator.
#[cfg(test)]
pub(crate) mod testing {
    use crate::{Compensator, Float, Measurement, Setpoint, Signal, Split, VelocityInput};
    use proptest::prelude::*;

    /// How one sample of a measured signal is corrupted in the fault-injection tests.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub(crate) enum Corruption {
        /// NaN.
        Nan,
        /// `+∞` or `−∞`.
        Infinite(bool),
        /// A huge value, `±10³⁰`.
        Huge(bool),
        /// The true value plus an encoder glitch.
        Glitch(f64),
        /// A dropout that reads 0.
        Zero,
        /// A dropout that repeats the value of the sample before the fault.
        Stale,
        /// A saturated sensor: the value pinned at `±rail`, with the sign of the truth.
        Saturated(f64),
        /// Any value at all (NaN and infinities included).
        Value(f64),
    }

    impl Corruption {
        /// The corrupted reading of `x`; `before` is the value before the fault.
        pub(crate) fn apply(self, x: f64, before: f64) -> f64 {
            match self {
                Corruption::Nan => f64::NAN,
                Corruption::Infinite(up) => {
                    if up {
                        f64::INFINITY
                    } else {
                        f64::NEG_INFINITY
                    }
                }
                Corruption::Huge(up) => {
                    if up {
                        1e30
                    } else {
                        -1e30
                    }
                }
                Corruption::Glitch(d) => x + d,
                Corruption::Zero => 0.0,
                Corruption::Stale => before,
                Corruption::Saturated(rail) => {
                    if x < 0.0 {
                        -rail
                    } else {
                        rail
                    }
                }
                Corruption::Value(v) => v,
            }
        }
    }

    /// Any reading at all: the kinds of fault, and arbitrary values (any `f64`, NaN and
    /// infinities included).
    pub(crate) fn anything() -> impl Strategy<Value = Corruption> {
        prop_oneof![
            Just(Corruption::Nan),
            any::<bool>().prop_map(Corruption::Infinite),
            any::<bool>().prop_map(Corruption::Huge),
            (-1e6f64..1e6).prop_map(Corruption::Glitch),
            Just(Corruption::Zero),
            Just(Corruption::Stale),
            (0.0f64..1e3).prop_map(Corruption::Saturated),
            any::<f64>().prop_map(Corruption::Value),
        ]
    }

    /// The faults a plausibility check with the rate bound `allowed` per burst (the rate
    /// times the longest burst) and the range `±range` can tell from the truth — NaN,
    /// ±∞, ±10³⁰, glitches larger than `allowed`, a sensor pinned at a rail beyond the
    /// range — and the plausible errors it cannot, which must do no lasting harm: a
    /// dropout repeating the last value, glitches below `small`.
    pub(crate) fn recoverable(
        allowed: f64,
        range: f64,
        small: f64,
    ) -> impl Strategy<Value = Corruption> {
        let big = (allowed..1e4, any::<bool>())
            .prop_map(|(d, up)| Corruption::Glitch(if up { d } else { -d }));
        prop_oneof![
            Just(Corruption::Nan),
            any::<bool>().prop_map(Corruption::Infinite),
            any::<bool>().prop_map(Corruption::Huge),
            big,
            (-small..small).prop_map(Corruption::Glitch),
            Just(Corruption::Stale),
            (1.01 * range..10.0 * range).prop_map(Corruption::Saturated),
        ]
    }

    /// A burst of faults: its first sample in `first`, one corruption per sample.
    pub(crate) fn burst<S: Strategy<Value = Corruption>>(
        first: core::ops::Range<usize>,
        max_len: usize,
        kinds: S,
    ) -> impl Strategy<Value = (usize, std::vec::Vec<Corruption>)> {
        (first, proptest::collection::vec(kinds, 1..max_len))
    }

    /// What a fault-injection run measured (see [`fault_recovery`]).
    #[derive(Debug, Clone, Copy)]
    pub(crate) struct Recovery {
        /// Whether every command of the faulty run was finite.
        pub finite: bool,
        /// The largest `|u|` of the faulty run.
        pub max_abs: f64,
        /// Samples from the end of the faults until the faulty run's command stays
        /// within 1 % of the fault-free run's (`usize::MAX` if it never does).
        pub recovery: usize,
    }

    /// Runs a compensator twice in the same closed loop, once fault-free and once with
    /// the measurements of samples `first..first + faults.len()` corrupted, and measures
    /// the recovery.
    ///
    /// The metric: with `u_c(k)` the fault-free command and `u_f(k)` the faulty one, and
    /// `scale = max_{k ≥ end} |u_c(k)|` over the samples after the faults (`end`), the
    /// faulty run has recovered at sample `k*` if `|u_f(k) − u_c(k)| ≤ 0.01 · scale` for
    /// every `k ≥ k*` to the end of the run; [`Recovery::recovery`] is `k* − end`.
    ///
    /// `plant` starts in its initial state; `read(plant, k)` is the clean input of sample
    /// `k`, `corrupt(input, c, before)` applies a corruption (`before` is the clean input
    /// of the sample before the faults), `advance(plant, u)` holds `u` over one sample.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn fault_recovery<T, C, P>(
        config: &C,
        state: C::State,
        plant: P,
        read: impl Fn(&P, usize) -> C::Input,
        corrupt: impl Fn(C::Input, Corruption, C::Input) -> C::Input,
        advance: impl Fn(&mut P, T),
        n: usize,
        first: usize,
        faults: &[Corruption],
    ) -> Recovery
    where
        T: Float,
        C: Compensator<T>,
        C::State: Clone,
        P: Clone,
    {
        let run = |faulty: bool| {
            let mut s = state.clone();
            let mut p = plant.clone();
            let mut before = read(&p, 0);
            let mut out = std::vec::Vec::with_capacity(n);
            for k in 0..n {
                let clean = read(&p, k);
                if k + 1 == first {
                    before = clean;
                }
                let input = match k.checked_sub(first).and_then(|i| faults.get(i)) {
                    Some(&c) if faulty => corrupt(clean, c, before),
                    _ => clean,
                };
                let u = config.update(&mut s, input);
                out.push(u.as_f64());
                advance(&mut p, u);
            }
            out
        };
        let clean = run(false);
        let faulty = run(true);
        let end = (first + faults.len()).min(n);
        let scale = clean[end..].iter().fold(0.0f64, |m, u| m.max(u.abs()));
        let mut recovery = 0;
        for k in (end..n).rev() {
            // A NaN difference is a failure too.
            let gap = (faulty[k] - clean[k]).abs();
            if gap.is_nan() || gap > 0.01 * scale {
                recovery = if k + 1 == n { usize::MAX } else { k + 1 - end };
                break;
            }
        }
        Recovery {
            finite: faulty.iter().all(|u| u.is_finite()),
            max_abs: faulty.iter().fold(0.0f64, |m, u| m.max(u.abs())),
            recovery,
        }
    }

    /// The rigid plant `J dv/dt = u + 0.1 cos(0.2 x)` of the AEC paper (J = 0.0022),
    /// integrated by 10 Euler substeps a 1 ms sample, tracking `v_d = 20 cos(1.5 t)`.
    #[derive(Debug, Clone, Copy)]
    pub(crate) struct RigidPlant {
        /// Angle (rad).
        pub x: f64,
        /// Velocity (rad/s).
        pub v: f64,
    }

    impl RigidPlant {
        /// At rest at the reference's initial speed.
        pub(crate) fn new() -> Self {
            Self { x: 0.0, v: 20.0 }
        }

        /// The velocity-loop input of sample `k`: reference and measurement.
        pub(crate) fn input<T: Float>(&self, k: usize) -> VelocityInput<T> {
            let t = k as f64 * 1e-3;
            VelocityInput::new(
                Setpoint {
                    velocity: T::of(20.0 * (1.5 * t).cos()),
                    acceleration: T::of(-30.0 * (1.5 * t).sin()),
                },
                Measurement {
                    position: T::of(self.x),
                    velocity: T::of(self.v),
                },
            )
        }

        /// Holds `u` for one sample.
        pub(crate) fn advance<T: Float>(&mut self, u: T) {
            let (j, h) = (0.0022, 1e-3 / 10.0);
            for _ in 0..10 {
                let a = (u.as_f64() + 0.1 * (0.2 * self.x).cos()) / j;
                self.x += self.v * h;
                self.v += a * h;
            }
        }
    }

    /// The AEC of the robustness tests: the paper's simulation values, a plausible speed
    /// range of ±100 rad/s, at most 300 rad/s² (the rigid plant's largest acceleration is
    /// about 120 rad/s²), and θ̂ projected onto [0, 1] (θ = ω² ≥ 0; 1 is one radian of
    /// disturbance phase per radian of shaft).
    pub(crate) fn robust_aec<T: Float>() -> crate::aec::AecConfig<T> {
        use crate::aec::{AecConfig, AecParams};
        AecConfig::new(AecParams::paper_simulation())
            .unwrap()
            .with_plausibility(robust_speed_check())
            .with_theta_range(T::zero(), T::one())
            .unwrap()
    }

    /// The speed check of the robustness tests: ±100 rad/s, 300 rad/s².
    pub(crate) fn robust_speed_check<T: Float>() -> crate::fault::Plausibility<T> {
        crate::fault::Plausibility::new(crate::fault::PlausibilityParams {
            min: T::of(-100.0),
            max: T::of(100.0),
            max_rate: T::of(300.0),
        })
        .unwrap()
    }

    /// A velocity-loop input with its measured velocity corrupted by `c`.
    pub(crate) fn corrupt_velocity<T: Float>(
        input: VelocityInput<T>,
        c: Corruption,
        before: VelocityInput<T>,
    ) -> VelocityInput<T> {
        let mut out = input;
        out.measurement.velocity = T::of(c.apply(
            input.measurement.velocity.as_f64(),
            before.measurement.velocity.as_f64(),
        ));
        out
    }

    /// [`fault_recovery`] of an angle-reading velocity compensator on the [`RigidPlant`]
    /// (3000 samples), the faults applied by [`corrupt_motion`] to the velocity (`target`
    /// 0), the angle (1) or both (2).
    pub(crate) fn rigid_motion_recovery<T, C>(
        config: &C,
        state: C::State,
        target: usize,
        first: usize,
        faults: &[Corruption],
    ) -> Recovery
    where
        T: Float,
        C: Compensator<T, Input = VelocityInput<T>>,
        C::State: Clone,
    {
        fault_recovery(
            config,
            state,
            RigidPlant::new(),
            |p, k| p.input(k),
            corrupt_motion(target),
            |p, u| p.advance(u),
            3000,
            first,
            faults,
        )
    }

    /// Which measured signal a fault corrupts: the velocity (`0`), the angle (`1`), or
    /// both (`2`). The angle-reading compensators (the lookup table, the harmonic AFC)
    /// are tested on all three.
    pub(crate) fn corrupt_motion<T: Float>(
        target: usize,
    ) -> impl Fn(VelocityInput<T>, Corruption, VelocityInput<T>) -> VelocityInput<T> {
        move |input, c, before| {
            let mut out = input;
            if target != 1 {
                out = corrupt_velocity(out, c, before);
            }
            if target != 0 {
                out.measurement.position = T::of(c.apply(
                    input.measurement.position.as_f64(),
                    before.measurement.position.as_f64(),
                ));
            }
            out
        }
    }

    /// The same sample in `f64` and in `T`.
    pub(crate) fn convert<T: Float>(input: &VelocityInput<f64>) -> VelocityInput<T> {
        VelocityInput {
            setpoint: Setpoint {
                velocity: T::of(input.setpoint.velocity),
                acceleration: T::of(input.setpoint.acceleration),
            },
            measurement: Measurement {
                position: T::of(input.measurement.position),
                velocity: T::of(input.measurement.velocity),
            },
        }
    }

    /// Runs the same velocity-loop compensator in `f64` (`reference`) and in `T`
    /// (`candidate`) over `n` samples with the sample `input(k)` (given in `f64`, rounded
    /// to `T` for the candidate), and returns the largest difference of their commands.
    /// For `T = f64` it must be exactly 0.
    pub(crate) fn precision_gap_of<T, R, C>(
        reference: &mut Split<R, R::State>,
        candidate: &mut Split<C, C::State>,
        n: usize,
        input: impl Fn(usize) -> VelocityInput<f64>,
    ) -> f64
    where
        T: Float,
        R: Compensator<f64, Input = VelocityInput<f64>>,
        C: Compensator<T, Input = VelocityInput<T>>,
    {
        let mut worst: f64 = 0.0;
        for k in 0..n {
            let sample = input(k);
            let u64 = reference.update(sample);
            let ut: T = candidate.update(convert::<T>(&sample));
            worst = worst.max((u64 - ut.as_f64()).abs());
        }
        worst
    }

    /// [`precision_gap_of`] over samples of 1 ms at position 0, with
    /// `(v_d, dv_d/dt, v) = input(t)`.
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
        precision_gap_of(&mut reference, &mut candidate, n, |k| {
            let (vd, ad, v) = input(k as f64 * 1e-3);
            VelocityInput::new(
                Setpoint {
                    velocity: vd,
                    acceleration: ad,
                },
                Measurement {
                    position: 0.0,
                    velocity: v,
                },
            )
        })
    }

    /// Every telemetry signal of a compensator, in the order it reports them.
    pub(crate) fn telemetry<T: Float, C: Compensator<T>>(
        config: &C,
        state: &C::State,
    ) -> std::vec::Vec<(Signal, T)> {
        let mut out = std::vec::Vec::new();
        config.telemetry(state, &mut |s, v| out.push((*s, v)));
        out
    }
}

/// The README's Rust examples, compiled and run as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
struct ReadmeDoctests;
