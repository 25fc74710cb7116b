//! # LuGre friction, and the friction feedforward of the AEC test rig
//!
//! C. Canudas de Wit, H. Olsson, K. J. Åström and P. Lischinsky, *A new model for control
//! of systems with friction*, IEEE TAC 40(3), 1995 (the "LuGre" model); and its use in
//! C. Canudas de Wit and L. Praly, *Adaptive eccentricity compensation*, IEEE TCST 8(5),
//! 2000, Section IV, eqs. (34)–(38) and (43)–(44), whose equation numbers are quoted below.
//!
//! ## The model
//!
//! The friction torque `F` (N m) of a shaft turning at `v` (rad/s) is produced by the
//! average deflection `η` (rad) of the contact's bristles:
//!
//! ```text
//! dη/dt = v − σ0 |v| η / g(v)                                   (38)
//! F     = σ0 η + σ1 dη/dt + σ2 v                                (37)
//! g(v)  = F_C + (F_S − F_C) e^{−(v/v0)²}      (Stribeck curve, footnote 2)
//! ```
//!
//! `σ0` is the bristles' stiffness (N m/rad), `σ1` their damping (N m s/rad), `σ2` the
//! viscous coefficient (N m s/rad), `F_C` the Coulomb and `F_S` the static (stiction)
//! friction level (N m), `v0` the Stribeck velocity (rad/s). Without the Stribeck effect
//! `g(v) = F_C`, which is the AEC paper's choice in (34)/(38) ("for simplicity we just
//! use μ0").
//!
//! Sign convention: `F` opposes the motion; a plant with friction is
//! `J dv/dt = u − F` (32).
//!
//! ### Choices where the papers are misprinted
//!
//! * Footnote 2 of the AEC paper prints `g(v) = F_C + (F_S − F_C) e^{(v/v0)²}`, which
//!   grows without bound with the speed. The LuGre paper it cites has `e^{−(v/v0)²}`,
//!   which falls from `F_S` at rest to `F_C` in sliding; that is what is implemented
//!   (tested: `g(0) = F_S`, `g(v0) = F_C + (F_S − F_C)/e`, `g → F_C`;
//!   `docs/errata.md#aec-10`).
//! * Table I prints the units of `σ0` and `σ1` swapped (`σ0 = 260 N m s/rad`,
//!   `σ1 = 0.6 N m/rad`). From (37), `σ0 η` is a torque with `η` in rad, so `σ0` is a
//!   stiffness in N m/rad, and `σ1 dη/dt` one with `dη/dt` in rad/s, so `σ1` is a
//!   damping in N m s/rad. The values are used as printed, with the units corrected
//!   (`docs/errata.md#aec-9`).
//! * Eq. (44) prints the feedforward's bristle dynamics with `μ0` in the denominator,
//!   `dη̂/dt = v_d − σ0 |v_d| η̂ / μ0`. With the *un-normalised* `σ0` of (37)–(38) that
//!   mixes the normalised model (34) with the torque model (38): its steady state would
//!   be `F̂ = μ0 sign(v_d)`, not the Coulomb level. It is read as (38) with `F_C` (or, the
//!   same thing, as (34) with the normalised `σ̄0 / μ0 = σ0 / F_C`;
//!   `docs/errata.md#aec-11`).
//!
//! ## Properties (tested below)
//!
//! * **Steady state.** At constant `v ≠ 0`, `η → sign(v) g(v)/σ0` and
//!   `F → g(v) sign(v) + σ2 v`: Coulomb plus viscous friction, with the Stribeck dip at
//!   low speed ([`LuGre::steady_state_force`]).
//! * **Pre-sliding.** For motions much smaller than `F_C/σ0` (1.5 mrad with Table I)
//!   starting at rest, `η ≈ x` and `F ≈ σ0 x + (σ1 + σ2) v`: a spring with a damper.
//! * **Boundedness.** If `|η(0)| ≤ max(F_S, F_C)/σ0` then `|η(t)|` stays below it for
//!   every velocity signal ([`LuGre::eta_bound`]).
//! * **Dissipativity.** With the storage `W = σ0 η²/2`, `η dη/dt = η v − σ0|v|η²/g ≤ η v`:
//!   the map `v ↦ σ0 η` is dissipative. The map `v ↦ F` satisfies
//!   `F v = dW/dt + σ0 a η² + σ1 a η η̇ + σ1 η̇² + σ2 v²` with `a = σ0|v|/g(v)`, a
//!   quadratic form in `(η, η̇)` that is non-negative when `σ1 a ≤ 4 σ0`, that is for
//!   `|v| ≤ 4 g(v)/σ1` (2.5 rad/s with Table I): there `∫ F v dt ≥ W(T) − W(0)`.
//!   (Above it the constant-`σ1` model is not dissipative for every input; in steady
//!   sliding it dissipates `F_C|v| + σ2 v²`.)
//!
//! ## Stiffness and the discretisation of the feedforward
//!
//! The bristle state relaxes at the rate `a(v) = σ0 |v| / g(v)`: with Table I, 27 000 1/s
//! at 40 rad/s. An explicit step of `h = 1 ms` is far outside any explicit method's
//! stability region (forward Euler needs `h < 2/a = 73 µs` there). The feedforward
//! ([`FrictionFeedforwardConfig`]'s [`Compensator::update`]) therefore advances `η̂` over each sample
//! interval by the **exact solution of (44) for a velocity held constant** at the
//! interval's midpoint value `v_m = (v_{k−1} + v_k)/2` ([`LuGre::step`]):
//!
//! ```text
//! η_k = η_ss(v_m) + (η_{k−1} − η_ss(v_m)) e^{−a(v_m) h},   η_ss(v) = sign(v) g(v)/σ0
//! ```
//!
//! It is exact for constant velocity, unconditionally stable (the factor `e^{−a h}` is in
//! `[0, 1]` for every `h`), keeps `|η̂| ≤ max g/σ0` exactly (a convex combination of two
//! points inside the bound), and for a smooth velocity it is second order in `h` while
//! `a h` is small (tested); when `a h ≫ 1` it returns the steady state at `v_m` at once,
//! which is then what the continuous model does within microseconds. The feedforward is
//! then `F̂_k = σ0 η̂_k + σ1 (v_k − a(v_k) η̂_k) + σ2 v_k` (43).
//!
//! The simulator integrates the plant's friction (the same vector field,
//! [`LuGre::eta_rate`] and [`LuGre::force`]) with RK4 substeps small enough for the
//! stiffness, or Dormand–Prince.
//!
//! ## Initial state of the feedforward
//!
//! Eq. (44) sets `η̂(0) = 0`. For a drive that starts at rest (`v_d(0) = 0`) that is the
//! steady state `η_ss(0) = 0`. A run that *starts* at speed (`v_d(0) ≠ 0`, as the
//! simulator's scenarios do) would, with `η̂(0) = 0`, command `σ1 v_d(0)` (18 N m at
//! 30 rad/s with Table I) on its first sample. So the first call to `update` starts `η̂`
//! in its steady state `η_ss(v_d(0))`, which equals the paper's `η̂(0) = 0` whenever
//! `v_d(0) = 0`; [`FrictionFeedforwardState::with_eta`] gives any other start
//! (see `docs/errata.md#aec-12`).
//!
//! ## Using it with a compensator
//!
//! The AEC paper's control law with friction feedforward is
//! `u = J dv_d/dt − H(s)(v − v_d) + F̂ − s ẑ1` (42). The AEC's observer must see the
//! command *without* `F̂` (see [`crate::aec`]): add `F̂` outside the compensator,
//! as [`FrictionCompensated`] does.

use crate::compensator::{Compensator, Signal, Split, Trigger, VelocityInput};
use crate::fault::{FaultKind, FaultState, Plausibility, all_finite, fault_signals};
use crate::validate::{non_negative, positive};
use crate::{ConfigError, Float, Mode};

/// The Stribeck effect: the friction level `g(v)` falls from `F_S` at rest to `F_C`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stribeck<T> {
    /// Static (break-away) friction level `F_S` (N m), at least `F_C`. Table I: 0.42.
    pub static_friction: T,
    /// Stribeck velocity `v0` (rad/s). Table I: 0.01.
    pub velocity: T,
}

/// Parameters of a [`LuGre`] model, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LuGreParams<T> {
    /// Bristle stiffness `σ0` (N m/rad). Table I: 260 (printed with the unit of `σ1`).
    pub sigma0: T,
    /// Bristle damping `σ1` (N m s/rad). Table I: 0.6 (printed with the unit of `σ0`).
    pub sigma1: T,
    /// Viscous coefficient `σ2` (N m s/rad). Table I: 0.011.
    pub sigma2: T,
    /// Coulomb friction level `F_C` (N m). Table I: 0.38.
    pub coulomb: T,
    /// The Stribeck curve, or `None` for `g(v) = F_C` (the AEC paper's (38) and (44)).
    pub stribeck: Option<Stribeck<T>>,
}

impl<T: Float> LuGreParams<T> {
    /// The AEC rig's friction, Table I: `σ0 = 260`, `σ1 = 0.6`, `σ2 = 0.011`,
    /// `F_C = 0.38`, and the Stribeck curve with `F_S = 0.42`, `v0 = 0.01`.
    pub fn table_i() -> Self {
        Self {
            sigma0: T::of(260.0),
            sigma1: T::of(0.6),
            sigma2: T::of(0.011),
            coulomb: T::of(0.38),
            stribeck: Some(Stribeck {
                static_friction: T::of(0.42),
                velocity: T::of(0.01),
            }),
        }
    }

    /// The same parameters with `g(v) = F_C` (no Stribeck effect).
    pub fn without_stribeck(self) -> Self {
        Self {
            stribeck: None,
            ..self
        }
    }
}

/// A validated LuGre friction model: the vector field (37)–(38) and its exact step for
/// a constant velocity. Build it with [`LuGre::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LuGre<T> {
    params: LuGreParams<T>,
    /// `F_S − F_C` (0 without the Stribeck effect).
    excess: T,
    /// `1/v0²` (0 without the Stribeck effect).
    inv_v0_sq: T,
    /// `ln(MIN_POSITIVE)`: below it `e^x` is not a normal number.
    exp_floor: T,
}

impl<T: Float> LuGre<T> {
    /// Validates the parameters: `sigma0` and `coulomb` positive, `sigma1` and `sigma2`
    /// not negative, all finite; with the Stribeck effect `static_friction ≥ coulomb`
    /// and `stribeck_velocity` positive. The error names the field.
    pub fn new(params: LuGreParams<T>) -> Result<Self, ConfigError> {
        positive("sigma0", params.sigma0)?;
        non_negative("sigma1", params.sigma1)?;
        non_negative("sigma2", params.sigma2)?;
        let fc = positive("coulomb", params.coulomb)?;
        let (excess, inv_v0_sq) = match params.stribeck {
            None => (T::zero(), T::zero()),
            Some(s) => {
                let fs = positive("static_friction", s.static_friction)?;
                if fs < fc {
                    return Err(ConfigError::OutOfRange {
                        field: "static_friction",
                        reason: "the static friction level F_S must not be below the Coulomb level F_C",
                    });
                }
                let v0 = positive("stribeck_velocity", s.velocity)?;
                (fs - fc, T::one() / (v0 * v0))
            }
        };
        Ok(Self {
            params,
            excess,
            inv_v0_sq,
            exp_floor: T::min_positive_value().ln(),
        })
    }

    /// The validated parameters.
    pub fn params(&self) -> &LuGreParams<T> {
        &self.params
    }

    /// The friction level `g(v) = F_C + (F_S − F_C) e^{−(v/v0)²}` (N m); `F_C` without
    /// the Stribeck effect. The exponent is negative, against footnote 2's print (see
    /// `docs/errata.md#aec-10`).
    ///
    /// Past `(v/v0)² > −ln(MIN_POSITIVE)` (about 708 in f64, 87 in f32: 0.27 rad/s at
    /// the rig's `v0` of 0.01 rad/s) the exponential is below the smallest normal number
    /// and `F_C` is returned, which is what the sum rounds to there; `exp` itself takes
    /// its slow underflow path at such arguments, and a rig running at speed asks for
    /// this at every stage of every step.
    pub fn stribeck_curve(&self, v: T) -> T {
        let exponent = -(v * v) * self.inv_v0_sq;
        if exponent < self.exp_floor {
            return self.params.coulomb;
        }
        self.params.coulomb + self.excess * exponent.exp()
    }

    /// The bristles' relaxation rate `a(v) = σ0 |v| / g(v)` (1/s): the stiffness of (38).
    pub fn relaxation_rate(&self, v: T) -> T {
        self.params.sigma0 * v.abs() / self.stribeck_curve(v)
    }

    /// `dη/dt = v − σ0 |v| η / g(v)` (38), in rad/s.
    pub fn eta_rate(&self, eta: T, v: T) -> T {
        v - self.relaxation_rate(v) * eta
    }

    /// The friction torque `F = σ0 η + σ1 dη/dt + σ2 v` (37), in N m.
    pub fn force(&self, eta: T, v: T) -> T {
        let p = &self.params;
        p.sigma0 * eta + p.sigma1 * self.eta_rate(eta, v) + p.sigma2 * v
    }

    /// The bristle deflection in steady sliding at `v`: `sign(v) g(v)/σ0` (0 at rest).
    pub fn steady_state_eta(&self, v: T) -> T {
        signum0(v) * self.stribeck_curve(v) / self.params.sigma0
    }

    /// The friction in steady sliding at `v`: `g(v) sign(v) + σ2 v` (N m), 0 at rest.
    pub fn steady_state_force(&self, v: T) -> T {
        signum0(v) * self.stribeck_curve(v) + self.params.sigma2 * v
    }

    /// The bound `max(F_S, F_C)/σ0` (rad) that `|η|` never leaves once inside it.
    pub fn eta_bound(&self) -> T {
        (self.params.coulomb + self.excess) / self.params.sigma0
    }

    /// `η` after `dt` seconds at the constant velocity `v`, exactly:
    /// `η_ss + (η − η_ss) e^{−a(v) dt}`. Stable for every `dt ≥ 0`.
    pub fn step(&self, eta: T, v: T, dt: T) -> T {
        let eta_ss = self.steady_state_eta(v);
        // 1 − e^{−a dt}, accurate also when a dt is tiny (pre-sliding).
        let blend = -(-(self.relaxation_rate(v) * dt)).exp_m1();
        eta + (eta_ss - eta) * blend
    }
}

/// `sign(v)` with `sign(0) = 0`.
fn signum0<T: Float>(v: T) -> T {
    if v > T::zero() {
        T::one()
    } else if v < T::zero() {
        -T::one()
    } else {
        T::zero()
    }
}

/// Parameters of a [`FrictionFeedforwardConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionFeedforwardParams<T> {
    /// The friction model of the prediction (the paper: Table I without the Stribeck
    /// effect, eqs. (43)–(44)).
    pub model: LuGreParams<T>,
    /// Sample period `h` (s). The rig: 1 ms.
    pub sample_time: T,
}

/// The friction feedforward `F̂` of eqs. (43)–(44): the LuGre model driven by the
/// reference velocity `v_d`. Validated and immutable; build it with
/// [`FrictionFeedforwardConfig::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionFeedforwardConfig<T> {
    model: LuGre<T>,
    sample_time: T,
    plausibility: Plausibility<T>,
}

/// The feedforward's memory, public for telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrictionFeedforwardState<T> {
    /// Predicted bristle deflection `η̂` (rad).
    pub eta_hat: T,
    /// The last prediction `F̂` (N m).
    pub force: T,
    /// The reference velocity of the last sample (rad/s).
    pub last_velocity: T,
    /// False until the first sample: the first call starts `η̂` in steady state at
    /// `v_d(0)` (see the module docs).
    pub primed: bool,
    /// Refused reference samples (see [`crate::fault`]).
    pub fault: FaultState<T>,
}

impl<T: Float> FrictionFeedforwardState<T> {
    /// A state that starts in steady sliding at the first reference velocity.
    pub fn new() -> Self {
        Self::default()
    }

    /// A state with `η̂ = eta_hat` at the reference velocity `velocity`: the next sample
    /// integrates (44) from there. `with_eta(0, v_d(0))` is eq. (44) as printed.
    pub fn with_eta(eta_hat: T, velocity: T) -> Self {
        Self {
            eta_hat,
            force: T::zero(),
            last_velocity: velocity,
            primed: true,
            fault: FaultState::new(),
        }
    }
}

impl<T: Float> FrictionFeedforwardConfig<T> {
    /// Validates the model (see [`LuGre::new`]) and the sample time (positive, finite).
    pub fn new(params: FrictionFeedforwardParams<T>) -> Result<Self, ConfigError> {
        let model = LuGre::new(params.model)?;
        let sample_time = positive("sample_time", params.sample_time)?;
        Ok(Self {
            model,
            sample_time,
            plausibility: Plausibility::finite_only(),
        })
    }

    /// This configuration with the reference velocity checked by `plausibility` (see
    /// [`crate::fault`]); by default only a non-finite reference is refused.
    pub fn with_plausibility(self, plausibility: Plausibility<T>) -> Self {
        Self {
            plausibility,
            ..self
        }
    }

    /// The plausibility check of the reference velocity.
    pub fn plausibility(&self) -> &Plausibility<T> {
        &self.plausibility
    }

    /// The friction model.
    pub fn model(&self) -> &LuGre<T> {
        &self.model
    }

    /// The sample period (s).
    pub fn sample_time(&self) -> T {
        self.sample_time
    }

    /// Advances `η̂` from the last sample to this one and returns `F̂` (N m) for the
    /// reference velocity `v_d` (rad/s) of this sample. A refused reference (not finite,
    /// or implausible) or a non-finite result holds the last `F̂` and leaves `η̂` alone.
    fn predict(&self, state: &mut FrictionFeedforwardState<T>, reference_velocity: T) -> T {
        let vd = reference_velocity;
        let h = self.sample_time;
        if let Some(kind) = self.plausibility.check(&state.fault, vd, h) {
            state.fault.reject(kind, h);
            return state.force;
        }
        let m = &self.model;
        let eta_hat = if state.primed {
            let mid = (state.last_velocity + vd) * T::of(0.5);
            m.step(state.eta_hat, mid, h)
        } else {
            m.steady_state_eta(vd)
        };
        let force = m.force(eta_hat, vd);
        if !all_finite([eta_hat, force]) {
            state.fault.reject(FaultKind::Result, h);
            return state.force;
        }
        state.eta_hat = eta_hat;
        state.primed = true;
        state.last_velocity = vd;
        state.force = force;
        state.fault.accept(vd);
        force
    }
}

/// The feedforward's telemetry, in the order [`Compensator::telemetry`] reports it.
pub const FRICTION_FEEDFORWARD_SIGNALS: [Signal; 3] = [
    Signal::new("friction_feedforward", "N m", "friction feedforward F̂"),
    FEEDFORWARD_FAULT_SIGNALS[0],
    FEEDFORWARD_FAULT_SIGNALS[1],
];

/// The feedforward's fault record, named apart from the compensator it is added to.
pub const FEEDFORWARD_FAULT_SIGNALS: [Signal; 2] =
    fault_signals("feedforward_fault", "feedforward_faults");

/// A [`FrictionFeedforwardConfig`] with its state: `F̂` as one object.
pub type FrictionFeedforward<T> = Split<FrictionFeedforwardConfig<T>, FrictionFeedforwardState<T>>;

/// `F̂` as a velocity-loop compensator: it reads only the setpoint's velocity `v_d`
/// (eq. (44) is driven by the reference, not the measurement) and returns `F̂`, sampled
/// every `sample_time`.
impl<T: Float> Compensator<T> for FrictionFeedforwardConfig<T> {
    type Input = VelocityInput<T>;
    type State = FrictionFeedforwardState<T>;

    fn update(&self, state: &mut FrictionFeedforwardState<T>, input: VelocityInput<T>) -> T {
        self.predict(state, input.setpoint.velocity)
    }

    fn trigger(&self) -> Trigger<T> {
        Trigger::Period(self.sample_time)
    }

    fn telemetry(&self, state: &FrictionFeedforwardState<T>, sink: &mut dyn FnMut(&Signal, T)) {
        let values = [state.force, state.fault.flag(), state.fault.count_value()];
        for (signal, value) in FRICTION_FEEDFORWARD_SIGNALS.iter().zip(values) {
            sink(signal, value);
        }
    }
}

/// A velocity compensator with the friction feedforward added to its command,
/// `u = u_inner + F̂` (42): the configuration of the inner compensator and that of the
/// feedforward. Build it with [`FrictionCompensated::new`].
///
/// The inner compensator computes (and, for the AEC, integrates into its observer) its
/// own command only; `F̂` is added afterwards, which is what the AEC's observer needs.
/// Its telemetry is the inner compensator's signals followed by `friction_feedforward`;
/// [`Compensator::set_mode`] reaches the inner compensator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionCompensated<C, T> {
    inner: C,
    feedforward: FrictionFeedforwardConfig<T>,
}

/// The state of a [`FrictionCompensated`]: the inner compensator's and the feedforward's.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrictionCompensatedState<S, T> {
    /// The inner compensator's state.
    pub inner: S,
    /// The feedforward's state.
    pub feedforward: FrictionFeedforwardState<T>,
}

impl<S, T: Float> FrictionCompensatedState<S, T> {
    /// The inner compensator's state `inner`, with a feedforward that starts in steady
    /// sliding at the first reference velocity.
    pub fn new(inner: S) -> Self {
        Self {
            inner,
            feedforward: FrictionFeedforwardState::new(),
        }
    }
}

impl<T: Float, C: Compensator<T, Input = VelocityInput<T>>> FrictionCompensated<C, T> {
    /// Adds `feedforward` to `inner`. Both must be sampled together: `inner` must be
    /// triggered every [`FrictionFeedforwardConfig::sample_time`] (else a [`ConfigError`]
    /// on `sample_time`), since the feedforward integrates (44) over that period.
    pub fn new(inner: C, feedforward: FrictionFeedforwardConfig<T>) -> Result<Self, ConfigError> {
        match inner.trigger() {
            Trigger::Period(h) if h == feedforward.sample_time() => Ok(Self { inner, feedforward }),
            _ => Err(ConfigError::OutOfRange {
                field: "sample_time",
                reason: "the friction feedforward must be sampled at the period of the compensator it is added to",
            }),
        }
    }

    /// The inner compensator.
    pub fn inner(&self) -> &C {
        &self.inner
    }

    /// The feedforward.
    pub fn feedforward(&self) -> &FrictionFeedforwardConfig<T> {
        &self.feedforward
    }
}

impl<T: Float, C: Compensator<T, Input = VelocityInput<T>>> Compensator<T>
    for FrictionCompensated<C, T>
{
    type Input = VelocityInput<T>;
    type State = FrictionCompensatedState<C::State, T>;

    fn update(&self, state: &mut Self::State, input: VelocityInput<T>) -> T {
        let u = self.inner.update(&mut state.inner, input);
        u + self.feedforward.update(&mut state.feedforward, input)
    }

    fn trigger(&self) -> Trigger<T> {
        self.inner.trigger()
    }

    fn set_mode(&self, state: &mut Self::State, mode: Mode) {
        self.inner.set_mode(&mut state.inner, mode);
    }

    fn telemetry(&self, state: &Self::State, sink: &mut dyn FnMut(&Signal, T)) {
        self.inner.telemetry(&state.inner, sink);
        self.feedforward.telemetry(&state.feedforward, sink);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Measurement, Setpoint};
    use proptest::prelude::*;

    /// A sample with the reference velocity `vd`: all the feedforward reads.
    fn at<T: Float>(vd: T) -> VelocityInput<T> {
        VelocityInput::new(
            Setpoint {
                velocity: vd,
                acceleration: T::zero(),
            },
            Measurement::default(),
        )
    }

    fn model<T: Float>() -> LuGre<T> {
        LuGre::new(LuGreParams::table_i()).unwrap()
    }

    fn coulomb_only<T: Float>() -> LuGre<T> {
        LuGre::new(LuGreParams::table_i().without_stribeck()).unwrap()
    }

    /// RK4 of the continuous bristle state `dη/dt = eta_rate(η, v(t))` with `n` steps,
    /// together with the work integrals `∫ v F dt` and `∫ v σ0 η dt` as extra states.
    /// Returns `(η(t1), ∫ v F dt, ∫ v σ0 η dt)`.
    fn integrate(
        m: &LuGre<f64>,
        eta0: f64,
        v: impl Fn(f64) -> f64,
        t1: f64,
        n: usize,
    ) -> (f64, f64, f64) {
        let h = t1 / n as f64;
        let f = |t: f64, q: [f64; 3]| {
            let vt = v(t);
            [
                m.eta_rate(q[0], vt),
                vt * m.force(q[0], vt),
                vt * m.params().sigma0 * q[0],
            ]
        };
        let add =
            |q: [f64; 3], a: f64, d: [f64; 3]| [q[0] + a * d[0], q[1] + a * d[1], q[2] + a * d[2]];
        let mut q = [eta0, 0.0, 0.0];
        for k in 0..n {
            let t = k as f64 * h;
            let k1 = f(t, q);
            let k2 = f(t + h / 2.0, add(q, h / 2.0, k1));
            let k3 = f(t + h / 2.0, add(q, h / 2.0, k2));
            let k4 = f(t + h, add(q, h, k3));
            for i in 0..3 {
                q[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        (q[0], q[1], q[2])
    }

    #[test]
    fn refuses_each_invalid_parameter_by_name() {
        type Setter = fn(&mut LuGreParams<f64>, f64);
        let cases: [(&str, Setter, &[f64]); 6] = [
            ("sigma0", |p, x| p.sigma0 = x, &[0.0, -1.0, f64::NAN]),
            ("sigma1", |p, x| p.sigma1 = x, &[-1e-9, f64::INFINITY]),
            ("sigma2", |p, x| p.sigma2 = x, &[-1.0, f64::NAN]),
            ("coulomb", |p, x| p.coulomb = x, &[0.0, -0.1, f64::NAN]),
            (
                "static_friction",
                |p, x| p.stribeck.as_mut().unwrap().static_friction = x,
                &[0.3, 0.0, f64::NAN],
            ),
            (
                "stribeck_velocity",
                |p, x| p.stribeck.as_mut().unwrap().velocity = x,
                &[0.0, -0.01, f64::INFINITY],
            ),
        ];
        for (name, set, bad) in cases {
            for &x in bad {
                let mut p = LuGreParams::<f64>::table_i();
                set(&mut p, x);
                assert_eq!(LuGre::new(p).unwrap_err().field(), name, "{name} = {x}");
            }
        }
        // Zero damping and zero viscosity are valid models.
        let mut p = LuGreParams::<f64>::table_i();
        p.sigma1 = 0.0;
        p.sigma2 = 0.0;
        assert!(LuGre::new(p).is_ok());
        let bad_h = FrictionFeedforwardParams {
            model: LuGreParams::<f64>::table_i(),
            sample_time: 0.0,
        };
        assert_eq!(
            FrictionFeedforwardConfig::new(bad_h).unwrap_err().field(),
            "sample_time"
        );
    }

    /// Footnote 2 with the standard negative exponent: from F_S at rest to F_C.
    #[test]
    fn stribeck_curve_falls_from_static_to_coulomb() {
        let m = model::<f64>();
        assert_eq!(m.stribeck_curve(0.0), 0.42);
        let at_v0 = 0.38 + 0.04 / core::f64::consts::E;
        assert!((m.stribeck_curve(0.01) - at_v0).abs() < 1e-15);
        assert!((m.stribeck_curve(-0.01) - at_v0).abs() < 1e-15);
        assert_eq!(m.stribeck_curve(1.0), 0.38);
        let mut last = f64::INFINITY;
        for k in 0..100 {
            let g = m.stribeck_curve(k as f64 * 1e-3);
            assert!(g <= last && (0.38..=0.42).contains(&g));
            last = g;
        }
        assert_eq!(coulomb_only::<f64>().stribeck_curve(0.0), 0.38);
        // The steady-state friction shows the Stribeck dip: lowest near a few v0.
        let f = |v: f64| m.steady_state_force(v);
        assert!(f(0.001) > f(0.05) && f(0.05) < f(10.0));
        assert!((f(30.0) - (0.38 + 0.011 * 30.0)).abs() < 1e-15);
        assert!((f(-30.0) + 0.71).abs() < 1e-15);
        assert_eq!(f(0.0), 0.0);
    }

    /// Past the underflow of the exponential the curve returns `F_C` without calling
    /// `exp`: bit for bit what the formula gives, on both sides of the cut-off and for
    /// both precisions.
    fn stribeck_cut_off_is_the_formula<T: Float + core::fmt::Debug>() {
        let m = model::<T>();
        let v0 = T::of(0.01);
        let cut = (-T::min_positive_value().ln()).sqrt() * v0;
        for k in 0..200 {
            let v = cut * T::of(0.9 + 0.001 * f64::from(k));
            for v in [v, -v] {
                let formula = m.params.coulomb + m.excess * (-(v * v) / (v0 * v0)).exp();
                assert_eq!(m.stribeck_curve(v), formula, "v = {v:?}");
            }
        }
        assert_eq!(m.stribeck_curve(T::of(40.0)), m.params.coulomb);
    }

    #[test]
    fn stribeck_cut_off_is_the_formula_f32_f64() {
        stribeck_cut_off_is_the_formula::<f32>();
        stribeck_cut_off_is_the_formula::<f64>();
    }

    /// At constant velocity the continuous model settles to g(v) sign(v) + σ2 v.
    #[test]
    fn steady_state_is_coulomb_plus_viscous() {
        for m in [model::<f64>(), coulomb_only()] {
            for v in [-40.0, -2.0, -0.02, 0.005, 0.3, 10.0, 30.0] {
                // Thirty relaxation times, 200 RK4 steps per relaxation time.
                let t1 = 30.0 / m.relaxation_rate(v);
                let (eta, _, _) = integrate(&m, 0.0, |_| v, t1, 6000);
                let f = m.force(eta, v);
                let expected = m.stribeck_curve(v) * v.signum() + 0.011 * v;
                assert!(
                    (f - expected).abs() < 1e-4 * expected.abs(),
                    "v = {v}: F = {f}, expected {expected}"
                );
                assert!((eta - m.steady_state_eta(v)).abs() < 1e-4 * eta.abs());
            }
        }
    }

    /// The exact step matches the analytic solution and composes (two half steps are one
    /// step), for any step length: it is the flow of (38) at constant velocity.
    #[test]
    fn step_is_the_exact_flow_at_constant_velocity() {
        let m = model::<f64>();
        for v in [-50.0, -0.01, 0.0, 1e-4, 3.0, 40.0] {
            for h in [1e-6, 1e-4, 1e-3, 0.1] {
                let eta0 = 0.7 * m.eta_bound() * if v >= 0.0 { -1.0 } else { 1.0 };
                let a = m.relaxation_rate(v);
                let ss = m.steady_state_eta(v);
                let exact = ss + (eta0 - ss) * (-a * h).exp();
                let one = m.step(eta0, v, h);
                let two = m.step(m.step(eta0, v, h / 2.0), v, h / 2.0);
                let scale = m.eta_bound();
                assert!((one - exact).abs() < 1e-14 * scale, "v {v} h {h}");
                assert!((one - two).abs() < 1e-13 * scale, "v {v} h {h}");
            }
        }
        // At 40 rad/s the relaxation rate is ~27 000 1/s: forward Euler at 1 ms diverges,
        // the exact step lands on the steady state.
        let m = coulomb_only::<f64>();
        let a = m.relaxation_rate(40.0);
        assert!((a - 260.0 * 40.0 / 0.38).abs() < 1e-9);
        let mut euler: f64 = 0.0;
        for _ in 0..10 {
            euler += 1e-3 * m.eta_rate(euler, 40.0);
        }
        assert!(euler.abs() > 1e6 * m.eta_bound());
        let exact = m.step(0.0, 40.0, 1e-3);
        assert!((exact - 0.38 / 260.0).abs() < 1e-14);
    }

    /// Small motions from rest: a spring of stiffness σ0 with the damping σ1 + σ2.
    #[test]
    fn presliding_is_a_spring_with_damping() {
        let m = model::<f64>();
        let (amp, w) = (1e-5, 2.0); // 10 µrad ≪ F_C/σ0 = 1.5 mrad
        let x = |t: f64| amp * (w * t).sin();
        let v = |t: f64| amp * w * (w * t).cos();
        let n = 20_000;
        let h = 3.0 / n as f64;
        let mut eta: f64 = 0.0;
        let mut worst: f64 = 0.0;
        for k in 0..n {
            let t = k as f64 * h;
            // η ≈ x: the bristles follow the motion.
            let spring = 260.0 * x(t) + (0.6 + 0.011) * v(t);
            worst = worst.max((m.force(eta, v(t)) - spring).abs());
            let f = |t: f64, e: f64| m.eta_rate(e, v(t));
            let k1 = f(t, eta);
            let k2 = f(t + h / 2.0, eta + h / 2.0 * k1);
            let k3 = f(t + h / 2.0, eta + h / 2.0 * k2);
            let k4 = f(t + h, eta + h * k3);
            eta += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        let peak = 260.0 * amp;
        assert!(
            worst < 0.01 * peak,
            "deviation {worst} of a {peak} N m spring force"
        );
        // A large motion is not a spring: the force saturates at the friction level.
        let (eta_big, _, _) = integrate(&m, 0.0, |_| 1.0, 0.05, 5000);
        assert!(m.force(eta_big, 1.0) < 0.4 && 260.0 * 0.05 > 10.0);
    }

    proptest! {
        /// Boundedness: from inside max(F_S, F_C)/σ0, the exact step never leaves it,
        /// whatever the velocity sequence and the step lengths.
        #[test]
        fn eta_stays_bounded_under_the_exact_step(
            start in -1.0f64..=1.0,
            steps in proptest::collection::vec((-60.0f64..60.0, 0.0f64..0.01), 1..300),
        ) {
            let m = model::<f64>();
            let bound = m.eta_bound();
            let mut eta = start * bound;
            for (v, h) in steps {
                eta = m.step(eta, v, h);
                prop_assert!(eta.abs() <= bound * (1.0 + 1e-12), "η = {eta}, bound {bound}");
            }
        }

        /// Boundedness of the continuous model, and dissipativity of v ↦ σ0 η with the
        /// storage σ0 η²/2, along random smooth velocity signals (RK4, fine steps).
        #[test]
        fn continuous_model_is_bounded_and_dissipative(
            a in -3.0f64..3.0, b in -3.0f64..3.0, w in 0.5f64..20.0, start in -1.0f64..=1.0,
        ) {
            let m = model::<f64>();
            let bound = m.eta_bound();
            let v = move |t: f64| a * (w * t).sin() + b * (0.37 * w * t).cos();
            let eta0 = start * bound;
            let (eta, _, work_s) = integrate(&m, eta0, v, 2.0, 40_000);
            prop_assert!(eta.abs() <= bound * (1.0 + 1e-9));
            let stored = 0.5 * 260.0 * (eta * eta - eta0 * eta0);
            prop_assert!(work_s >= stored - 1e-9, "∫σ0ηv = {work_s} < ΔW = {stored}");
        }

        /// Dissipativity of v ↦ F where the model guarantees it, |v| ≤ 4 g(v)/σ1 (≈ 2.5
        /// rad/s with Table I): ∫ F v dt ≥ σ0 (η(T)² − η(0)²)/2.
        #[test]
        fn friction_torque_is_dissipative_below_the_sigma1_limit(
            a in -1.2f64..1.2, b in -1.2f64..1.2, w in 0.5f64..30.0, start in -1.0f64..=1.0,
        ) {
            let m = model::<f64>();
            let limit = 4.0 * 0.38 / 0.6;
            prop_assert!(a.abs() + b.abs() <= limit);
            let v = move |t: f64| a * (w * t).sin() + b * (1.9 * w * t + 0.3).cos();
            let eta0 = start * m.eta_bound();
            let (eta, work_f, _) = integrate(&m, eta0, v, 2.0, 40_000);
            let stored = 0.5 * 260.0 * (eta * eta - eta0 * eta0);
            prop_assert!(work_f >= stored - 1e-9, "∫Fv = {work_f} < ΔW = {stored}");
        }
    }

    /// In steady periodic sliding the friction takes (F_C|v| + σ2 v²) of power on
    /// average: the energy lost per cycle at 20 ± 10 rad/s.
    #[test]
    fn dissipates_coulomb_and_viscous_power_in_sliding() {
        let m = coulomb_only::<f64>();
        let v = |t: f64| 20.0 + 10.0 * t.sin();
        let period = core::f64::consts::TAU;
        let eta0 = m.steady_state_eta(v(0.0));
        let (_, work, _) = integrate(&m, eta0, v, period, 400_000);
        // ∫(0.38 v + 0.011 v²) dt over one period.
        let expected = 0.38 * 20.0 * period + 0.011 * (400.0 + 50.0) * period;
        assert!(
            (work - expected).abs() < 1e-4 * expected,
            "{work} vs {expected}"
        );
    }

    fn feedforward<T: Float>(stribeck: bool) -> FrictionFeedforwardConfig<T> {
        let model = LuGreParams::table_i();
        FrictionFeedforwardConfig::new(FrictionFeedforwardParams {
            model: if stribeck {
                model
            } else {
                model.without_stribeck()
            },
            sample_time: T::of(1e-3),
        })
        .unwrap()
    }

    #[test]
    fn feedforward_at_constant_speed_is_the_steady_friction() {
        let c = feedforward::<f64>(false);
        // Started in steady state: F̂ = F_C + σ2 v_d from the first sample.
        let mut s = FrictionFeedforwardState::new();
        for _ in 0..5 {
            let f = c.update(&mut s, at(30.0));
            assert!((f - 0.71).abs() < 1e-12, "{f}");
        }
        // Eq. (44) as printed, η̂(0) = 0 at 40 rad/s, would command σ0·0 + (σ1 + σ2)·40
        // at t = 0; one sample later (stable at 1 ms although a·h = 27) it is in steady
        // state.
        assert!((c.model().force(0.0, 40.0) - 0.611 * 40.0).abs() < 1e-12);
        let mut s = FrictionFeedforwardState::with_eta(0.0, 40.0);
        let f1 = c.update(&mut s, at(40.0));
        assert!((f1 - (0.38 + 0.44)).abs() < 1e-9, "{f1}");
        // Reverse: the sign follows v_d.
        let mut s = FrictionFeedforwardState::new();
        assert!((c.update(&mut s, at(-10.0)) + 0.49).abs() < 1e-12);
        // At rest from rest: no friction predicted.
        let mut s = FrictionFeedforwardState::new();
        assert_eq!(c.update(&mut s, at(0.0)), 0.0);
    }

    /// Error of the sampled feedforward against the continuous (44) driven by the same
    /// smooth v_d, integrated finely, at time `t1`.
    fn feedforward_error(h: f64) -> f64 {
        let model = LuGreParams::table_i();
        let c = FrictionFeedforwardConfig::new(FrictionFeedforwardParams {
            model,
            sample_time: h,
        })
        .unwrap();
        // In the Stribeck region (v/v0 from 0.5 to 3.5), so that η̂ keeps moving.
        let vd = |t: f64| 0.02 + 0.015 * (20.0 * t).sin();
        let t1 = 0.3;
        let n = (t1 / h).round() as usize;
        let mut s = FrictionFeedforwardState::with_eta(0.0, vd(0.0));
        let mut f = 0.0;
        for k in 1..=n {
            f = c.update(&mut s, at(vd(k as f64 * h)));
        }
        let m = LuGre::new(model).unwrap();
        let (eta, _, _) = integrate(&m, 0.0, vd, t1, 200_000);
        (f - m.force(eta, vd(t1))).abs()
    }

    #[test]
    fn feedforward_discretisation_is_second_order() {
        let e: [f64; 3] = [2e-3, 1e-3, 5e-4].map(feedforward_error);
        for w in e.windows(2) {
            let r = w[0] / w[1];
            assert!((3.3..4.8).contains(&r), "ratio {r}: {e:?}");
        }
        assert!(e[1] < 1e-7, "{e:?}");
    }

    fn precision_gap<T: Float>() -> f64 {
        let input = |t: f64| {
            let vd = 30.0 * (0.8 * t).sin();
            (vd, 24.0 * (0.8 * t).cos(), vd)
        };
        crate::testing::precision_gap(
            FrictionFeedforward::new(feedforward::<f64>(true), FrictionFeedforwardState::new()),
            FrictionFeedforward::new(feedforward::<T>(true), FrictionFeedforwardState::new()),
            8000,
            input,
        )
    }

    /// One generic check for f32 and f64, through two velocity reversals.
    #[test]
    fn f32_and_f64_agree() {
        assert_eq!(precision_gap::<f64>(), 0.0);
        let gap = precision_gap::<f32>();
        assert!(gap < 1e-4, "f32 F̂ deviates by {gap} N m");
    }

    /// The composition adds F̂ to the command and leaves the inner compensator exactly as
    /// it would be alone: the AEC's observer integrates its own command, not F̂.
    #[test]
    fn composition_adds_the_feedforward_outside_the_compensator() {
        use crate::aec::{Aec, AecConfig, AecParams, AecState};
        let config = AecConfig::new(AecParams::<f64>::paper_simulation()).unwrap();
        let mut alone = Aec::new(config, AecState::new(0.0));
        let composed = FrictionCompensated::new(config, feedforward::<f64>(false)).unwrap();
        let mut state = FrictionCompensatedState::new(AecState::new(0.0));
        let mut ff =
            FrictionFeedforward::new(feedforward::<f64>(false), FrictionFeedforwardState::new());
        for k in 0..3000 {
            let t = k as f64 * 1e-3;
            let sp = Setpoint {
                velocity: 30.0 + 10.0 * (1.5 * t).sin(),
                acceleration: 15.0 * (1.5 * t).cos(),
            };
            let m = Measurement {
                position: 30.0 * t,
                velocity: sp.velocity + 0.2 * (6.0 * t).cos(),
            };
            let input = VelocityInput::new(sp, m);
            let u_alone = alone.update(input);
            let f = ff.update(input);
            let u = composed.update(&mut state, input);
            assert_eq!(u, u_alone + f);
            assert_eq!(state.inner, alone.state);
        }
        assert!(state.inner.z1_hat.abs() > 1e-4);
    }

    /// The composition's mode reaches the inner compensator, and its telemetry is the
    /// inner compensator's signals followed by `friction_feedforward` with the value F̂
    /// and the feedforward's own fault record.
    #[test]
    fn composition_forwards_the_mode_and_appends_its_telemetry() {
        use crate::aec::{AEC_SIGNALS, AecConfig, AecParams, AecState};
        let config = AecConfig::new(AecParams::<f64>::paper_simulation()).unwrap();
        let composed = FrictionCompensated::new(config, feedforward::<f64>(false)).unwrap();
        let mut state = FrictionCompensatedState::new(AecState::new(0.0));
        composed.set_mode(&mut state, Mode::Compensator);
        assert_eq!(state.inner.mode, Mode::Compensator);
        let u = composed.update(&mut state, at(30.0));
        let mut names = std::vec::Vec::new();
        let mut values = std::vec::Vec::new();
        composed.telemetry(&state, &mut |s, v| {
            names.push(s.name);
            values.push(v);
        });
        let mut expected: std::vec::Vec<&str> = AEC_SIGNALS.iter().map(|s| s.name).collect();
        expected.extend([
            "friction_feedforward",
            "feedforward_fault",
            "feedforward_faults",
        ]);
        assert_eq!(names, expected);
        assert_eq!(values[values.len() - 3], state.feedforward.force);
        assert!((state.feedforward.force - 0.71).abs() < 1e-12);
        assert!(u.is_finite());
    }

    /// The feedforward must run at the inner compensator's period.
    #[test]
    fn composition_refuses_a_feedforward_sampled_at_another_period() {
        use crate::aec::{AecConfig, AecParams};
        let mut p = AecParams::<f64>::paper_simulation();
        p.sample_time = 2e-3;
        let config = AecConfig::new(p).unwrap();
        let e = FrictionCompensated::new(config, feedforward::<f64>(false)).unwrap_err();
        assert_eq!(e.field(), "sample_time");
    }

    /// The feedforward alone (it reads only the reference) and added to the robust AEC:
    /// with any corruption of the reference or of the measured velocity, every command is
    /// finite, and the composition recovers from the faults its parts can tell.
    fn composed_recovery<T: Float>(
        first: usize,
        faults: &[crate::testing::Corruption],
        corrupt_reference: bool,
    ) -> crate::testing::Recovery {
        use crate::aec::AecState;
        use crate::testing::{RigidPlant, corrupt_velocity, fault_recovery, robust_aec};
        let c = FrictionCompensated::new(robust_aec::<T>(), feedforward::<T>(false)).unwrap();
        let mut inner = AecState::with_estimates(T::of(0.04), T::of(0.1), T::zero());
        inner.mode = Mode::Compensator;
        fault_recovery(
            &c,
            FrictionCompensatedState::new(inner),
            RigidPlant::new(),
            |p, k| p.input(k),
            |input: VelocityInput<T>, c, before: VelocityInput<T>| {
                if corrupt_reference {
                    let mut out = input;
                    out.setpoint.velocity = T::of(c.apply(
                        input.setpoint.velocity.as_f64(),
                        before.setpoint.velocity.as_f64(),
                    ));
                    out
                } else {
                    corrupt_velocity(input, c, before)
                }
            },
            // The plant's friction: the steady sliding friction F̂ predicts (Coulomb and
            // viscous, Table I), so that the feedforward cancels it.
            |p, u| {
                let friction = 0.38 * p.v.signum() + 0.011 * p.v;
                p.advance(T::of(u.as_f64() - friction))
            },
            3000,
            first,
            faults,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]
        #[test]
        fn composition_commands_are_always_finite(
            (first, faults) in crate::testing::burst(500..1500, 80, crate::testing::anything()),
            reference in any::<bool>(),
        ) {
            prop_assert!(composed_recovery::<f64>(first, &faults, reference).finite);
            prop_assert!(composed_recovery::<f32>(first, &faults, reference).finite);
        }

        #[test]
        fn composition_recovers_from_refused_measurements(
            (first, faults) in crate::testing::burst(
                1500..2000, 20, crate::testing::recoverable(6.3, 100.0, 0.25)),
        ) {
            for r in [
                composed_recovery::<f64>(first, &faults, false),
                composed_recovery::<f32>(first, &faults, false),
            ] {
                prop_assert!(r.finite && r.recovery <= 500, "{r:?}");
            }
        }
    }

    /// A non-finite reference is refused: `F̂` and `η̂` are held, and the feedforward
    /// resumes at the next finite reference.
    #[test]
    fn a_non_finite_reference_holds_the_feedforward() {
        let c = feedforward::<f64>(true);
        let mut s = FrictionFeedforwardState::new();
        let f1 = c.update(&mut s, at(10.0));
        let eta = s.eta_hat;
        for bad in [f64::NAN, f64::INFINITY] {
            assert_eq!(c.update(&mut s, at(bad)), f1);
            assert_eq!(s.eta_hat, eta);
        }
        assert_eq!(s.fault.count, 2);
        assert!(c.update(&mut s, at(10.0)).is_finite());
        assert!(!s.fault.active);
    }
}
