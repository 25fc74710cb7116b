//! # Position-domain nonlinear repetitive control
//!
//! Wu Min, She Jinhua and Cai Zixing, *Elimination of position-dependent disturbances in
//! constant-speed-rotation control systems — a nonlinear repetitive control approach*.
//! Equation numbers below are the paper's.
//!
//! ## Problem
//!
//! A rotation system `dx/dt = A x + B u + Γ v1(θ)`, `ω = Ψ x + v2(θ)` (1) is disturbed by
//! `v1`, `v2`, periodic functions of the shaft angle `θ` (`dθ/dt = ω`, eq. (3)). Sampled
//! every `Δθ` radians of rotation rather than every `T` seconds, the disturbances become
//! periodic sequences of period `L = 2π/Δθ` samples (for a once-a-revolution period), and
//! a repetitive controller `1/(1 − λ^L)` can cancel them at *any* speed. The price is
//! that the sampled plant is nonlinear: the time between two samples is
//! `∫_{θ_i}^{θ_{i+1}} dθ/ω(θ)`, which depends on the speed (eq. (4)).
//!
//! This module is written for the first-order plant the paper simulates: scalar `A`,
//! `B`, `Ψ` (the general `(A, B, Ψ)` of eq. (1) with a one-dimensional state, which meets
//! the paper's assumptions A1, all zeros stable (it has none), and A2, relative degree
//! one). With `y = Ψ x` the undisturbed speed, `dy/dt = A y + β u`, `β = Ψ B`. Section 4's plant
//! `J dω/dt + D ω = B_u u + B_v v1` is `A = −D/J = −10`, `B = B_u/J = 10`, `Ψ = 1`
//! (eq. (22)); [`FirstOrderModel::from_physical`] builds it.
//!
//! ## The inner loop: input–output linearisation, eq. (7)
//!
//! Over one sample interval of length `τ_i = t_{i+1} − t_i` with the command `u_i` held,
//!
//! ```text
//! y_{i+1} = e^{A τ_i} y_i + β g(τ_i) u_i,      g(τ) = ∫_0^τ e^{A s} ds = (e^{Aτ} − 1)/A
//! ```
//!
//! so the input transformation (7)
//!
//! ```text
//! u_i = (ũ_i − e^{A τ_i} ω_i) / (β g(τ_i))                                        (7)
//! ```
//!
//! makes `ω_{i+1} = ũ_i + v_i` (eq. (9)): the plant seen by the outer loop is the pure
//! one-sample delay `P = λ` (eq. (10)), whatever the speed. For eq. (22) this is eq. (23),
//! `u_i = (ũ_i − e^{−10 τ_i} ω_i)/(1 − e^{−10 τ_i})` (the printed (23) drops the `A` in
//! the first exponential; `docs/errata.md#rep-2`). The speed-dependent factors `e^{Aτ_i}` and
//! `g(τ_i)` are recomputed at every sample. `τ_i` itself depends on the speed over the
//! coming interval, which is not known when `u_i` is computed; [`IntervalModel`] says how
//! it is predicted:
//!
//! * [`IntervalModel::HeldSpeed`] — eq. (23)'s `τ_i ≈ Δθ/ω_i`, the paper's choice. It is
//!   exact when the speed does not change over the interval (`ũ_i = ω_i`), and its error
//!   grows with the commanded speed change `ũ_i − ω_i` (first order in it). A steep fall
//!   (in the simulator, a reference step from 25 to 2 rad/s on the paper's plant)
//!   predicts an interval far shorter than the real one, holds the braking command too
//!   long and can reverse the shaft; from rest, the first interval is far longer than
//!   predicted, and the repetitive memory replays the mismatch one revolution later (an
//!   echo that decays by one to two orders of magnitude a revolution).
//! * [`IntervalModel::Exact`] — the interval the model itself takes to turn `Δθ` while its
//!   speed follows the exponential path from `ω_i` to `ũ_i` under a constant command:
//!   the root of
//!
//!   ```text
//!   F(τ) = ω_i g(τ) + (ũ_i − e^{Aτ} ω_i) h(τ)/g(τ) − Δθ = 0,   h(τ) = ∫_0^τ g(s) ds,
//!   ```
//!
//!   found by Newton's method (`F'(τ) = ũ_i − e^{Aτ}(ũ_i − ω_i) h/g²`) safeguarded by
//!   bisection inside the bracket `[Δθ/max(ω_i, ũ_i), Δθ/min(ω_i, ũ_i)]`, which contains
//!   the root because the path's speed stays between its ends. With it, (7) is exact for
//!   the undisturbed model: `ω_{i+1} = ũ_i` to rounding at any speed (tested in the
//!   simulator with angle-triggered sampling).
//!
//! `g` and `h` are evaluated as `τ·φ1(Aτ)` and `τ²·φ2(Aτ)` with `φ1(z) = (e^z − 1)/z`
//! (through `exp_m1`) and `φ2(z) = (e^z − 1 − z)/z²` (a Taylor series for `|z| < 1/2`), so
//! there is no cancellation at high speed or for `A = 0`.
//!
//! ### The linear design it is compared with
//!
//! The paper's reference \[1\] linearises the position-domain model at one standard speed
//! `ω0`: about the equilibrium `u = ω = ω0` the model (4) linearises to the ordinary
//! zero-order-hold model with the fixed interval `τ0 = Δθ/ω0`. [`InnerLoop::Linear`] is
//! that design in the paper's two-loop form: (7) with the factors frozen at `τ0`, followed
//! by the same outer loop. (A repetitive controller designed directly for the linear
//! plant `P0 = β g(τ0) λ/(1 − e^{Aτ0} λ)` by the coprime factorisation `N = λ`,
//! `D = (1 − e^{Aτ0}λ)/(β g(τ0))` is the same controller.) Away from `ω0` the loop seen by
//! the outer controller is no longer `λ`; below about half the standard speed it is
//! unstable (the simulator's report measures where). This reading of \[1\] is ours (see
//! `docs/errata.md#rep-5`).
//!
//! ## The outer loop: repetitive control, eq. (11)
//!
//! With `P = λ = N D⁻¹`, `N = λ`, `D = 1`, `X = λ^{L−1}`, `Y' = 1` (eq. (10)), every
//! stabilising two-degree-of-freedom controller `ũ = C1 r − C2 ω` containing the internal
//! model `1/(1 − λ^L)` is
//!
//! ```text
//! (1 − λ^L)(1 − λ K2) ũ = K1 r − (λ^{L−1} + (1 − λ^L) K2) ω,      K1, K2 ∈ RH∞     (11)
//! ```
//!
//! and on the linearised plant `ω = λ ũ + d` it gives
//!
//! ```text
//! ω = λ K1 r + (1 − λ^L)(1 − λ K2) d,      ũ = K1 r   (for d = 0)
//! ```
//!
//! (the sensitivity `S = (1 − λ^L)(1 − λ K2)` of eqs. (17)–(19)). Here `λ` is the
//! one-sample delay (`λ = z⁻¹`). The implementation writes (11) as a disturbance
//! observer and a repetitive memory:
//!
//! ```text
//! d̂_i = ω_i − ũ_{i−1}                          one-step prediction error (= d_i on P = λ)
//! m_i = m_{i−L} + (K1 r)_i − ω_{i−L+1}          (1 − λ^L) m = K1 r − λ^{L−1} ω
//! ũ_i = m_i − (K2 d̂)_i                          m = ũ + K2 (ω − λ ũ)
//! ```
//!
//! which is (11) exactly (substitute `m` and `d̂`). `K1 = 1 + (1 − λ)K̄1` (eq. (12)), so
//! `(K1 r)_i = r_i + Σ_k k̄_k (r_{i−k} − r_{i−k−1})`; `K̄1` is a polynomial (eq. (13)) and
//! `K2` a polynomial (an FIR filter, `K2(λ) = Σ_k c_k λ^k`, a subset of `RH∞` that
//! contains the optimum of eq. (19) with `W̃ = 1`, `K2 = 0`). Both are designed offline
//! (the simulator's `design` module: least squares for `K̄1`, a second-order-cone program
//! for `K2`) and given here as coefficients. With `K2 = 0` the speed is fed back only
//! through `ω_{i−L+1}`: a disturbance is corrected one revolution after it appears.
//!
//! ## Memory and initialisation
//!
//! The delay lines (the repetitive memory `m` and the past speeds, `L` samples each, the
//! last `q + 2` references and the last `n` values of `d̂`) live in one buffer of length
//! [`RepetitiveConfig::state_len`] that the caller provides ([`RepetitiveState::new`]): a
//! `[T; N]` array in firmware, a `Vec` in the laboratory. `update` never allocates.
//!
//! The paper gives no initial conditions. The first `update` fills the delay lines as if
//! the loop had been at rest at the first measured speed `ω_0` (past speeds, references,
//! memory and `ũ` all equal to `ω_0`, `d̂ = 0`), so a reference that starts away from
//! `ω_0` is a step that `K1` shapes (see `docs/errata.md#rep-6`).
//!
//! ## Assumption A3 and faults
//!
//! The position domain exists only while the shaft turns one way (A3); the factor
//! `e^{AΔθ/ω}` is undefined at `ω = 0`. The nonlinear inner loop never divides by the
//! measured speed: it uses `max(ω_i, ω_min)` (`min_speed`) to predict the interval, and
//! clamps a commanded speed `ũ_i < ω_min` to `ω_min` in the exact interval model; each
//! such sample sets [`RepetitiveState::guarded`] and counts in
//! [`RepetitiveState::guard_count`]. As `ω → 0+` the factor `e^{AΔθ/ω} → 0` and the
//! command tends to `ũ_i/β g` (for eq. (22): `u → ũ`), so the guard is continuous. A
//! non-finite measurement or reference never enters the delay lines and
//! [`RepetitiveState::fault`] counts it ([`crate::fault`], shared by every compensator):
//! the sample is computed as if the speed had read the reference, `ω_i := r_i` (the last
//! finite reference if `r_i` is not finite) — what the converged loop reads, so the
//! memory's periodic feedforward goes on while the sensor is not believed, and in the
//! converged loop a refused sample changes the command only by the tracking error it
//! did not see. Holding the last command instead (as this did before) is a constant
//! command for as long as the fault lasts: a burst of refusals with a few plausible
//! samples between them made the inner loop answer each accepted sample, taken after a
//! gap, with a larger command (11.9, 40.2, then −65.6 against 16–24 fault-free), and the
//! last one, held, ran the shaft backwards out of the plausible range, where every sample
//! was refused and the command held for good (`a_long_interleaved_nan_burst_recovers`).
//! A non-finite result (overflow) holds the previous command. The command is therefore
//! always finite. `output_limit` clamps it (the memory is not protected against windup
//! while clamped; the paper has no limit).
//!
//! With a plausibility check ([`RepetitiveConfig::with_plausibility`]: the plausible
//! speed range, and the largest acceleration times the predicted interval `τ` of the last
//! sample as the largest jump), an implausible speed is refused the same way; and the
//! repetitive memory `m` (a speed: the target `ũ` plus the `K2` correction) is projected
//! onto that range at each sample. Without it, a single sample of `−10³⁰` rad/s enters the
//! speed line and, one period later, the memory, where the pure delay `m_i = m_{i−L} + …`
//! keeps it for good; with the range it is refused, and whatever is accepted cannot wind
//! the memory beyond the range. The projection changes nothing on the linearised loop
//! while `m` stays inside it (every shipped scenario), so the sensitivity
//! `(1 − λ^L)(1 − λK2)` of the analysis is unchanged there.
//!
//! A simulator or drive that samples by angle must also notice when no sample comes
//! (the shaft stalled or reversed): that is outside this type, which only sees samples.

use crate::compensator::{Compensator, Signal, Split, Trigger, VelocityInput};
use crate::fault::{FAULT_SIGNALS, FaultKind, FaultState, Plausibility};
use crate::validate::{finite, positive};
use crate::{ConfigError, Float, Measurement, Setpoint};
use core::marker::PhantomData;

/// The first-order plant `dy/dt = A y + β u` seen by the inner loop, `y = Ψ x` the
/// undisturbed speed (rad/s) and `β = Ψ B`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrderModel<T> {
    /// `A` (1/s); `−D/J` for a damped rotor. Any sign.
    pub a: T,
    /// `B` (rad/s² per unit of command); `B_u/J` for a damped rotor.
    pub b: T,
    /// `Ψ`, the output map `ω = Ψ x` (1 when the state is the speed).
    pub psi: T,
}

impl<T: Float> FirstOrderModel<T> {
    /// `J dω/dt + D ω = B_u u`: `A = −D/J`, `B = B_u/J`, `Ψ = 1`.
    ///
    /// Section 4's `J = 0.1`, `D = 1`, `B_u = 1` gives eq. (22), `A = −10`, `B = 10`.
    pub fn from_physical(inertia: T, damping: T, input_gain: T) -> Self {
        Self {
            a: -damping / inertia,
            b: input_gain / inertia,
            psi: T::one(),
        }
    }

    /// `β = Ψ B`, the gain from the command to `dy/dt`.
    pub fn beta(&self) -> T {
        self.psi * self.b
    }
}

/// How the inner loop predicts the time the next `Δθ` of rotation will take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IntervalModel {
    /// `τ_i = Δθ/ω_i`: the speed held over the interval (eq. (23), the paper's choice).
    #[default]
    HeldSpeed,
    /// The model's own interval along its exponential speed path from `ω_i` to `ũ_i`:
    /// exact linearisation of the undisturbed model.
    Exact,
}

/// The inner loop: which linearisation turns `ũ` into the command `u`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InnerLoop<T> {
    /// Eq. (7) with the speed-dependent factors recomputed at every sample.
    Nonlinear {
        /// How the interval is predicted.
        interval: IntervalModel,
        /// `ω_min` (rad/s): speeds below it (zero, negative) are taken as `ω_min` in the
        /// interval prediction (assumption A3 guard).
        min_speed: T,
    },
    /// The linear design: eq. (7) with the factors frozen at a standard speed (the reading
    /// of the paper's reference \[1\], `docs/errata.md#rep-5`).
    Linear {
        /// The standard speed `ω0` (rad/s); the paper compares against 20 rad/s.
        standard_speed: T,
    },
}

/// Parameters of a [`RepetitiveConfig`]. `C` holds coefficients: `&[T]`, `[T; N]` or
/// `Vec<T>`.
#[derive(Debug, Clone, PartialEq)]
pub struct RepetitiveParams<T, C> {
    /// The plant model of the inner loop.
    pub model: FirstOrderModel<T>,
    /// `Δθ` (rad): the compensator is sampled every `Δθ` of rotation. Paper: `2π/36`
    /// (the printed 0.008727 rad is a misprint, `docs/errata.md#rep-1`).
    pub sample_angle: T,
    /// `L`: samples per period of the disturbance (at least 2). Paper: 36.
    pub period_samples: usize,
    /// `k̄_0 … k̄_q` of `K̄1` (eq. (13)); `K1 = 1 + (1 − λ)K̄1`. Empty: `K1 = 1`.
    pub k1_bar: C,
    /// `c_0 … c_n` of the FIR `K2(λ) = Σ c_k λ^k`. Empty: `K2 = 0` (the optimum of (19)
    /// with `W̃ = 1`).
    pub k2: C,
    /// The inner loop.
    pub inner_loop: InnerLoop<T>,
    /// Largest `|u|`; `T::infinity()` for none.
    pub output_limit: T,
}

/// A validated, immutable configuration of the repetitive compensator.
///
/// `C` holds the coefficients (as in [`RepetitiveParams`]); `S` is the storage of the
/// state's delay lines ([`RepetitiveState`]): a `[T; N]` array in firmware, a `Vec<T>`
/// in the laboratory, by default the same type as `C`. It is part of the configuration's
/// type because the configuration determines its state's type (see [`Compensator`]);
/// it is usually inferred from [`RepetitiveState::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct RepetitiveConfig<T, C, S = C> {
    params: RepetitiveParams<T, C>,
    beta: T,
    /// `(τ0, e^{Aτ0}, g(τ0))` of the linear design.
    frozen: Option<(T, T, T)>,
    /// The check of the measured speed (range in rad/s, rate in rad/s²).
    plausibility: Plausibility<T>,
    storage: PhantomData<fn() -> S>,
}

/// What the inner loop computed at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InnerLoopOutput<T> {
    /// The command `u_i`, before `output_limit`.
    pub u: T,
    /// The predicted interval `τ_i` (s).
    pub interval: T,
    /// `e^{A τ_i}`.
    pub phi: T,
    /// Whether the A3 guard replaced a speed by `min_speed`.
    pub guarded: bool,
}

/// The compensator's memory and the internals of its last sample.
///
/// The buffer holds the four delay lines back to back: the memory `m` (`L` values), the
/// past speeds (`L`), the past references (`k1_bar.len() + 1`) and the past `d̂`
/// (`k2.len()`); the heads are the slot of each where the next sample is written. Both
/// are private, so that the buffer always has the length its configuration needs (build
/// the state with [`RepetitiveState::new`]); the public fields are telemetry.
#[derive(Debug, Clone, PartialEq)]
pub struct RepetitiveState<T, S> {
    /// The delay lines.
    buffer: S,
    /// Next write slot of `m`, `ω`, `r`, `d̂`.
    heads: [usize; 4],
    /// Whether the first sample has initialised the delay lines.
    pub primed: bool,
    /// `ũ_i` (rad/s): the speed the inner loop was asked to reach at the next sample.
    pub u_tilde: T,
    /// `m_i` (rad/s), the repetitive memory's output.
    pub memory: T,
    /// `d̂_i = ω_i − ũ_{i−1}` (rad/s), the one-step prediction error.
    pub d_hat: T,
    /// The last command `u_i`.
    pub u: T,
    /// The predicted interval `τ_i` (s).
    pub interval: T,
    /// `e^{A τ_i}`.
    pub phi: T,
    /// Whether the A3 guard acted at the last sample.
    pub guarded: bool,
    /// Samples at which the A3 guard acted (saturating).
    pub guard_count: u32,
    /// Refused samples: an input or result not finite, or an implausible speed.
    pub fault: FaultState<T>,
    /// Samples processed (saturating).
    pub samples: u32,
}

/// `(e^z − 1)/z`, 1 at 0.
fn phi1<T: Float>(z: T) -> T {
    if z == T::zero() {
        T::one()
    } else {
        z.exp_m1() / z
    }
}

/// `(e^z − 1 − z)/z²`, ½ at 0; Taylor series `Σ z^k/(k+2)!` for `|z| < 1/2`.
fn phi2<T: Float>(z: T) -> T {
    if z.abs() < T::of(0.5) {
        // Horner from the 15th term: 0.5^15/17! ≈ 1e-19.
        let mut acc = T::zero();
        let mut k = 15u32;
        loop {
            let kk = f64::from(k);
            // term ratio: c_k = 1/(k+2)!, acc = c_k + z acc ...
            acc = T::one() + z * acc / T::of(kk + 3.0);
            if k == 0 {
                break;
            }
            k -= 1;
        }
        acc * T::of(0.5)
    } else {
        (z.exp_m1() - z) / (z * z)
    }
}

/// `g(τ) = ∫_0^τ e^{As} ds`.
fn g_of<T: Float>(a: T, tau: T) -> T {
    tau * phi1(a * tau)
}

/// The model's interval to turn `dtheta` from speed `y0` to speed `y1` (both > 0).
fn exact_interval<T: Float>(a: T, y0: T, y1: T, dtheta: T) -> T {
    let (lo0, hi0) = if y0 < y1 { (y0, y1) } else { (y1, y0) };
    if hi0 == lo0 {
        return dtheta / y0;
    }
    let mut lo = dtheta / hi0;
    let mut hi = dtheta / lo0;
    let mut tau = (T::of(2.0) * dtheta / (y0 + y1)).max(lo).min(hi);
    let tol = T::epsilon() * T::of(4.0);
    for _ in 0..60 {
        let z = a * tau;
        let e = z.exp();
        let g = tau * phi1(z);
        let h = tau * tau * phi2(z);
        let f = y0 * g + (y1 - e * y0) * h / g - dtheta;
        if f == T::zero() {
            return tau;
        }
        if f > T::zero() {
            hi = tau;
        } else {
            lo = tau;
        }
        let df = y1 - e * (y1 - y0) * h / (g * g);
        let newton = tau - f / df;
        let next = if newton.is_finite() && newton > lo && newton < hi {
            newton
        } else {
            (lo + hi) * T::of(0.5)
        };
        let done = (next - tau).abs() <= tol * tau || hi - lo <= tol * hi;
        tau = next;
        if done {
            break;
        }
    }
    tau
}

impl<T: Float, C: AsRef<[T]>, S> RepetitiveConfig<T, C, S> {
    /// Validates the parameters. Each error names its field: `a`, `b` and `psi` finite
    /// with `Ψ B ≠ 0` (`b`); `sample_angle` positive; `period_samples` at least 2;
    /// `k1_bar`, `k2` finite; `min_speed` or `standard_speed` positive; for an unstable
    /// model (`A > 0`), `A Δθ / min_speed ≤ 80` (`min_speed`), so that `e^{Aτ}` cannot
    /// overflow even in `f32`; `output_limit` positive (infinity allowed).
    pub fn new(params: RepetitiveParams<T, C>) -> Result<Self, ConfigError> {
        let m = params.model;
        finite("a", m.a)?;
        finite("b", m.b)?;
        finite("psi", m.psi)?;
        let beta = m.beta();
        if beta == T::zero() || !beta.is_finite() {
            return Err(ConfigError::OutOfRange {
                field: "b",
                reason: "the input gain Ψ B must be non-zero (the linearisation condition)",
            });
        }
        let dtheta = positive("sample_angle", params.sample_angle)?;
        if params.period_samples < 2 {
            return Err(ConfigError::OutOfRange {
                field: "period_samples",
                reason: "the repetitive controller needs at least 2 samples a period",
            });
        }
        for &k in params.k1_bar.as_ref() {
            finite("k1_bar", k)?;
        }
        for &k in params.k2.as_ref() {
            finite("k2", k)?;
        }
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
        let frozen = match params.inner_loop {
            InnerLoop::Nonlinear { min_speed, .. } => {
                let min_speed = positive("min_speed", min_speed)?;
                if m.a > T::zero() && m.a * dtheta / min_speed > T::of(80.0) {
                    return Err(ConfigError::OutOfRange {
                        field: "min_speed",
                        reason: "too small for this unstable model: A·sample_angle/min_speed must not exceed 80",
                    });
                }
                None
            }
            InnerLoop::Linear { standard_speed } => {
                let w0 = positive("standard_speed", standard_speed)?;
                let tau0 = dtheta / w0;
                if (m.a * tau0).abs() > T::of(80.0) {
                    return Err(ConfigError::OutOfRange {
                        field: "standard_speed",
                        reason: "A·sample_angle/standard_speed must not exceed 80 in magnitude",
                    });
                }
                Some((tau0, (m.a * tau0).exp(), g_of(m.a, tau0)))
            }
        };
        Ok(Self {
            params,
            beta,
            frozen,
            plausibility: Plausibility::finite_only(),
            storage: PhantomData,
        })
    }

    /// This configuration with the measured speed checked by `plausibility` and the
    /// repetitive memory projected onto its range (see the module docs).
    pub fn with_plausibility(self, plausibility: Plausibility<T>) -> Self {
        Self {
            plausibility,
            ..self
        }
    }

    /// The plausibility check of the measured speed.
    pub fn plausibility(&self) -> &Plausibility<T> {
        &self.plausibility
    }

    /// The validated parameters.
    pub fn params(&self) -> &RepetitiveParams<T, C> {
        &self.params
    }

    /// `L`.
    pub fn period_samples(&self) -> usize {
        self.params.period_samples
    }

    fn lens(&self) -> [usize; 4] {
        let l = self.params.period_samples;
        [
            l,
            l,
            self.params.k1_bar.as_ref().len() + 1,
            self.params.k2.as_ref().len(),
        ]
    }

    /// The length of the buffer [`RepetitiveState::new`] needs:
    /// `2L + (k1_bar.len() + 1) + k2.len()`.
    pub fn state_len(&self) -> usize {
        self.lens().iter().sum()
    }

    /// The inner loop alone: the command that makes the model's speed reach `u_tilde` at
    /// the next sample, from the measured speed `omega` (eq. (7)).
    pub fn inner_loop(&self, u_tilde: T, omega: T) -> InnerLoopOutput<T> {
        let a = self.params.model.a;
        let dtheta = self.params.sample_angle;
        match (self.params.inner_loop, self.frozen) {
            (_, Some((tau0, e0, g0))) => InnerLoopOutput {
                u: (u_tilde - e0 * omega) / (self.beta * g0),
                interval: tau0,
                phi: e0,
                guarded: false,
            },
            (
                InnerLoop::Nonlinear {
                    interval,
                    min_speed,
                },
                None,
            ) => {
                let low = omega.is_nan() || omega < min_speed;
                let y0 = if low { min_speed } else { omega };
                match interval {
                    IntervalModel::HeldSpeed => {
                        let tau = dtheta / y0;
                        let e = (a * tau).exp();
                        InnerLoopOutput {
                            u: (u_tilde - e * omega) / (self.beta * g_of(a, tau)),
                            interval: tau,
                            phi: e,
                            guarded: low,
                        }
                    }
                    IntervalModel::Exact => {
                        let low_target = u_tilde.is_nan() || u_tilde < min_speed;
                        let y1 = if low_target { min_speed } else { u_tilde };
                        let tau = exact_interval(a, y0, y1, dtheta);
                        let e = (a * tau).exp();
                        InnerLoopOutput {
                            u: (y1 - e * y0) / (self.beta * g_of(a, tau)),
                            interval: tau,
                            phi: e,
                            guarded: low || low_target,
                        }
                    }
                }
            }
            // `frozen` is set exactly for the linear design.
            (InnerLoop::Linear { .. }, None) => InnerLoopOutput::default(),
        }
    }

    /// One angle sample (see the [`Compensator`] impl).
    fn sample(
        &self,
        state: &mut RepetitiveState<T, S>,
        setpoint: &Setpoint<T>,
        measurement: &Measurement<T>,
    ) -> T
    where
        S: AsRef<[T]> + AsMut<[T]>,
    {
        state.samples = state.samples.saturating_add(1);
        let r = setpoint.velocity;
        let w = measurement.velocity;
        // The time since the last sample is only predicted: τ of the last sample.
        let dt = state.interval;
        let refused = if r.is_finite() {
            self.plausibility.check(&state.fault, w, dt)
        } else {
            Some(FaultKind::NotFinite)
        };
        let lens = self.lens();
        let [lm, lw, lr, _] = lens;
        let offsets = [0, lm, lm + lw, lm + lw + lr];
        // A refused sample is replaced by what the converged loop would read: the
        // reference (the last finite one if this one is not). See `substitute`.
        let (r, w) = match refused {
            None => (r, w),
            Some(kind) => {
                state.fault.reject(kind, dt);
                if !state.primed {
                    return state.u;
                }
                let r = if r.is_finite() {
                    r
                } else {
                    let hr = state.heads[2];
                    let last = lm + lw + (hr + lr - 1) % lr;
                    state
                        .buffer
                        .as_ref()
                        .get(last)
                        .copied()
                        .unwrap_or(T::zero())
                };
                (r, r)
            }
        };
        if !state.primed {
            let buf = state.buffer.as_mut();
            for (j, slot) in buf.iter_mut().enumerate() {
                *slot = if j < offsets[3] { w } else { T::zero() };
            }
            state.u_tilde = w;
            state.primed = true;
        }
        let heads = state.heads;
        let buf = state.buffer.as_ref();
        let at = |line: usize, back: usize| -> T {
            let len = lens[line];
            if len == 0 {
                return T::zero();
            }
            let idx = offsets[line] + (heads[line] + len - back % len) % len;
            buf.get(idx).copied().unwrap_or(T::zero())
        };
        // d̂_i = ω_i − ũ_{i−1}.
        let d_hat = w - state.u_tilde;
        // (K1 r)_i = r_i + Σ k̄_k (r_{i−k} − r_{i−k−1}); r_i is not yet in its line.
        let r_back = |k: usize| if k == 0 { r } else { at(2, k) };
        let mut k1r = r;
        for (k, &kb) in self.params.k1_bar.as_ref().iter().enumerate() {
            k1r = k1r + kb * (r_back(k) - r_back(k + 1));
        }
        // m_i = m_{i−L} + (K1 r)_i − ω_{i−L+1}.
        let m_old = at(0, 0);
        let w_old = at(1, lw - 1);
        let memory = m_old + k1r - w_old;
        // Projection onto the plausible speed range (a no-op without one).
        let range = self.plausibility.params();
        let memory = if memory < range.min || memory > range.max {
            memory.max(range.min).min(range.max)
        } else {
            memory
        };
        // ũ_i = m_i − Σ c_k d̂_{i−k}.
        let d_back = |k: usize| if k == 0 { d_hat } else { at(3, k) };
        let mut k2d = T::zero();
        for (k, &c) in self.params.k2.as_ref().iter().enumerate() {
            k2d = k2d + c * d_back(k);
        }
        let u_tilde = memory - k2d;
        let inner = self.inner_loop(u_tilde, w);
        let limit = self.params.output_limit;
        let u = inner.u.max(-limit).min(limit);
        if !(memory.is_finite() && u_tilde.is_finite() && u.is_finite()) {
            if refused.is_none() {
                state.fault.reject(FaultKind::Result, dt);
            }
            self.skip(state, r);
            return state.u;
        }
        self.push(state, [memory, w, r, d_hat]);
        state.u_tilde = u_tilde;
        state.memory = memory;
        state.d_hat = d_hat;
        state.u = u;
        state.interval = inner.interval;
        state.phi = inner.phi;
        state.guarded = inner.guarded;
        if inner.guarded {
            state.guard_count = state.guard_count.saturating_add(1);
        }
        if refused.is_none() {
            state.fault.accept(w);
        }
        u
    }
}

impl<T: Float, C: AsRef<[T]>, S: AsRef<[T]> + AsMut<[T]>> RepetitiveConfig<T, C, S> {
    /// Writes this sample's `m`, `ω`, `r`, `d̂` into the delay lines and advances them.
    fn push(&self, state: &mut RepetitiveState<T, S>, values: [T; 4]) {
        let lens = self.lens();
        let [lm, lw, lr, _] = lens;
        let offsets = [0, lm, lm + lw, lm + lw + lr];
        let heads = state.heads;
        let buf = state.buffer.as_mut();
        for (line, value) in values.into_iter().enumerate() {
            let len = lens[line];
            if len == 0 {
                continue;
            }
            if let Some(slot) = buf.get_mut(offsets[line] + heads[line] % len) {
                *slot = value;
            }
            state.heads[line] = (heads[line] + 1) % len;
        }
    }

    /// A sample whose result is not finite still marks `Δθ` of rotation: the delay lines
    /// advance, so that they stay aligned with the shaft angle, with values that change
    /// nothing — the memory keeps its slot (`m_i = m_{i−L}`), the speed is taken as the
    /// target `ũ` (no tracking error to correct one period later), `d̂ = 0`, and the
    /// reference is the last one when this one is not finite — and the previous command
    /// is held. Before the first sample nothing is aligned yet and nothing moves.
    fn skip(&self, state: &mut RepetitiveState<T, S>, r: T) {
        if !state.primed {
            return;
        }
        let [lm, lw, lr, _] = self.lens();
        let [hm, _, hr, _] = state.heads;
        let buf = state.buffer.as_ref();
        // m_{i−L} is the slot about to be written; the last reference is one back.
        let m_old = buf.get(hm).copied().unwrap_or(T::zero());
        let r_last = if r.is_finite() {
            r
        } else {
            buf.get(lm + lw + (hr + lr - 1) % lr)
                .copied()
                .unwrap_or(T::zero())
        };
        self.push(state, [m_old, state.u_tilde, r_last, T::zero()]);
    }
}

impl<T: Float, S: AsRef<[T]> + AsMut<[T]>> RepetitiveState<T, S> {
    /// A state over `buffer`, which must have exactly [`RepetitiveConfig::state_len`]
    /// elements (else `ConfigError` on `buffer`). Its contents are overwritten at the
    /// first sample.
    pub fn new<C: AsRef<[T]>>(
        config: &RepetitiveConfig<T, C, S>,
        buffer: S,
    ) -> Result<Self, ConfigError> {
        if buffer.as_ref().len() != config.state_len() {
            return Err(ConfigError::OutOfRange {
                field: "buffer",
                reason: "its length must be RepetitiveConfig::state_len()",
            });
        }
        Ok(Self {
            buffer,
            heads: [0; 4],
            primed: false,
            u_tilde: T::zero(),
            memory: T::zero(),
            d_hat: T::zero(),
            u: T::zero(),
            interval: T::zero(),
            phi: T::zero(),
            guarded: false,
            guard_count: 0,
            fault: FaultState::new(),
            samples: 0,
        })
    }

    /// The delay lines (see the type's docs), read-only.
    pub fn buffer(&self) -> &S {
        &self.buffer
    }

    /// The next write slot of each delay line (`m`, `ω`, `r`, `d̂`).
    pub fn heads(&self) -> [usize; 4] {
        self.heads
    }
}

/// A [`RepetitiveConfig`] with its [`RepetitiveState`].
pub type Repetitive<T, C, S> = Split<RepetitiveConfig<T, C, S>, RepetitiveState<T, S>>;

/// The repetitive compensator's telemetry, in the order [`Compensator::telemetry`]
/// reports it.
pub const REPETITIVE_SIGNALS: [Signal; 8] = [
    Signal::new("u_tilde", "rad/s", "outer-loop command ũ"),
    Signal::new("memory", "rad/s", "repetitive memory m"),
    Signal::new("d_hat", "rad/s", "prediction error d̂ = ω − ũ(prev)"),
    Signal::new("interval", "s", "predicted interval τ"),
    Signal::new("phi", "-", "factor e^(Aτ)"),
    Signal::new("guarded", "-", "A3 guard active"),
    FAULT_SIGNALS[0],
    FAULT_SIGNALS[1],
];

/// The repetitive compensator as a velocity-loop compensator triggered by angle
/// ([`Trigger::Angle`]): call it once every `sample_angle` of rotation, not every fixed
/// period. [`Compensator::update`] takes the reference `r_i = setpoint.velocity` and the
/// measured speed `ω_i = measurement.velocity` and returns the command `u_i` to hold until
/// the next sample, `Δθ` of rotation later; it is always finite.
impl<T: Float, C: AsRef<[T]>, S: AsRef<[T]> + AsMut<[T]>> Compensator<T>
    for RepetitiveConfig<T, C, S>
{
    type Input = VelocityInput<T>;
    type State = RepetitiveState<T, S>;

    fn update(&self, state: &mut RepetitiveState<T, S>, input: VelocityInput<T>) -> T {
        self.sample(state, &input.setpoint, &input.measurement)
    }

    fn trigger(&self) -> Trigger<T> {
        Trigger::Angle(self.params.sample_angle)
    }

    fn telemetry(&self, state: &RepetitiveState<T, S>, sink: &mut dyn FnMut(&Signal, T)) {
        let guarded = if state.guarded { T::one() } else { T::zero() };
        let values = [
            state.u_tilde,
            state.memory,
            state.d_hat,
            state.interval,
            state.phi,
            guarded,
            state.fault.flag(),
            state.fault.count_value(),
        ];
        for (signal, value) in REPETITIVE_SIGNALS.iter().zip(values) {
            sink(signal, value);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const TAU: f64 = core::f64::consts::TAU;

    fn params<T: Float>(
        k1_bar: Vec<T>,
        k2: Vec<T>,
        inner_loop: InnerLoop<T>,
    ) -> RepetitiveParams<T, Vec<T>> {
        RepetitiveParams {
            model: FirstOrderModel::from_physical(T::of(0.1), T::one(), T::one()),
            sample_angle: T::of(TAU / 36.0),
            period_samples: 36,
            k1_bar,
            k2,
            inner_loop,
            output_limit: T::infinity(),
        }
    }

    fn nonlinear<T: Float>(interval: IntervalModel) -> InnerLoop<T> {
        InnerLoop::Nonlinear {
            interval,
            min_speed: T::of(0.01),
        }
    }

    fn k1_bar_example<T: Float>() -> Vec<T> {
        [-0.3, -0.2, 0.1, -0.05].iter().map(|&x| T::of(x)).collect()
    }

    fn k2_example<T: Float>() -> Vec<T> {
        [0.6, -0.2, 0.1].iter().map(|&x| T::of(x)).collect()
    }

    fn config<T: Float>(k2: Vec<T>) -> RepetitiveConfig<T, Vec<T>> {
        RepetitiveConfig::new(params(
            k1_bar_example(),
            k2,
            nonlinear(IntervalModel::HeldSpeed),
        ))
        .unwrap()
    }

    fn state<T: Float>(c: &RepetitiveConfig<T, Vec<T>>) -> RepetitiveState<T, Vec<T>> {
        RepetitiveState::new(c, vec![T::zero(); c.state_len()]).unwrap()
    }

    #[test]
    fn eq_22_from_the_physical_parameters() {
        let m = FirstOrderModel::from_physical(0.1f64, 1.0, 1.0);
        assert_eq!((m.a, m.b, m.psi), (-10.0, 10.0, 1.0));
    }

    #[test]
    fn refuses_each_invalid_parameter_by_name() {
        let good = params::<f64>(vec![0.1], vec![0.2], nonlinear(IntervalModel::Exact));
        let check = |p: RepetitiveParams<f64, Vec<f64>>, field: &str| {
            assert_eq!(
                RepetitiveConfig::<f64, Vec<f64>>::new(p)
                    .unwrap_err()
                    .field(),
                field
            );
        };
        let mut p = good.clone();
        p.model.a = f64::NAN;
        check(p, "a");
        let mut p = good.clone();
        p.model.b = 0.0;
        check(p, "b");
        let mut p = good.clone();
        p.model.psi = f64::INFINITY;
        check(p, "psi");
        for bad in [0.0, -1.0, f64::NAN] {
            let mut p = good.clone();
            p.sample_angle = bad;
            check(p, "sample_angle");
        }
        let mut p = good.clone();
        p.period_samples = 1;
        check(p, "period_samples");
        let mut p = good.clone();
        p.k1_bar = vec![0.0, f64::NAN];
        check(p, "k1_bar");
        let mut p = good.clone();
        p.k2 = vec![f64::INFINITY];
        check(p, "k2");
        let mut p = good.clone();
        p.inner_loop = InnerLoop::Nonlinear {
            interval: IntervalModel::HeldSpeed,
            min_speed: 0.0,
        };
        check(p, "min_speed");
        let mut p = good.clone();
        p.model.a = 10.0;
        p.inner_loop = InnerLoop::Nonlinear {
            interval: IntervalModel::HeldSpeed,
            min_speed: 0.01,
        };
        check(p, "min_speed");
        let mut p = good.clone();
        p.inner_loop = InnerLoop::Linear {
            standard_speed: -20.0,
        };
        check(p, "standard_speed");
        let mut p = good.clone();
        p.output_limit = 0.0;
        check(p, "output_limit");
        let c = RepetitiveConfig::new(good).unwrap();
        assert_eq!(c.state_len(), 36 + 36 + 2 + 1);
        assert_eq!(
            RepetitiveState::new(&c, vec![0.0; 3]).unwrap_err().field(),
            "buffer"
        );
    }

    #[test]
    fn taylor_and_closed_forms_of_phi2_agree() {
        for z in [-0.49f64, -0.1, 1e-6, 0.3, 0.4999] {
            let direct = (z.exp_m1() - z) / (z * z);
            assert!((phi2(z) - direct).abs() < 1e-9, "{z}");
        }
        assert_eq!(phi2(0.0f64), 0.5);
        assert_eq!(phi1(0.0f64), 1.0);
        // Across the switch at |z| = 1/2 the two branches meet to rounding.
        let (a, b) = (phi2(0.5f64 - 1e-15), phi2(0.5f64));
        assert!((a - b).abs() < 1e-14);
    }

    /// Speed at `τ` and angle turned of `dy/dt = A y + c` from `y0`, in closed form.
    fn model_path(a: f64, c: f64, y0: f64, tau: f64) -> (f64, f64) {
        let e = (a * tau).exp();
        let g = tau * phi1(a * tau);
        let h = tau * tau * phi2(a * tau);
        (e * y0 + c * g, y0 * g + c * h)
    }

    proptest! {
        /// The exact interval: the model path from ω_i under the command of (7) turns
        /// exactly Δθ and arrives at ũ_i.
        #[test]
        fn exact_interval_turns_the_sample_angle_and_arrives_at_the_target(
            y0 in 0.05f64..200.0, y1 in 0.05f64..200.0, a in -50.0f64..5.0,
        ) {
            let dtheta = TAU / 36.0;
            let tau = exact_interval(a, y0, y1, dtheta);
            let c = (y1 - (a * tau).exp() * y0) / g_of(a, tau);
            let (y, theta) = model_path(a, c, y0, tau);
            prop_assert!((y - y1).abs() <= 1e-9 * y1.max(1.0), "speed {y} vs {y1}");
            prop_assert!((theta - dtheta).abs() <= 1e-12, "angle {theta}");
        }

        /// The inner loop of (7) at any speed: the command takes the undisturbed model
        /// to ũ over the predicted interval (for HeldSpeed, when that interval is right,
        /// i.e. ũ = ω; for Exact, always).
        #[test]
        fn linearisation_reaches_the_target_on_the_model(
            w in 0.02f64..300.0, ut in 0.02f64..300.0,
        ) {
            let c: RepetitiveConfig<f64, Vec<f64>> = RepetitiveConfig::new(params::<f64>(vec![], vec![], nonlinear(IntervalModel::Exact))).unwrap();
            let out = c.inner_loop(ut, w);
            let (y, theta) = model_path(-10.0, 10.0 * out.u, w, out.interval);
            prop_assert!((y - ut).abs() <= 1e-9 * ut.max(1.0));
            prop_assert!((theta - TAU / 36.0).abs() <= 1e-12);
            let held: RepetitiveConfig<f64, Vec<f64>> = RepetitiveConfig::new(params::<f64>(vec![], vec![], nonlinear(IntervalModel::HeldSpeed))).unwrap();
            let out = held.inner_loop(w, w);
            let (y, theta) = model_path(-10.0, 10.0 * out.u, w, out.interval);
            prop_assert!((y - w).abs() <= 1e-9 * w.max(1.0));
            prop_assert!((theta - TAU / 36.0).abs() <= 1e-12 * w.max(1.0));
            // Holding the speed costs the damping torque D ω.
            prop_assert!((out.u - w).abs() <= 1e-9 * w.max(1.0));
        }

        /// Assumption A3 guard: whatever the speed and reference (zero, reversed, huge,
        /// non-finite), the command is finite.
        #[test]
        fn the_command_is_always_finite(
            ws in proptest::collection::vec(prop_oneof![
                -1e6f64..1e6, Just(0.0), Just(-0.0), Just(f64::NAN), Just(f64::INFINITY),
                Just(f64::NEG_INFINITY), Just(1e300), Just(-1e300), Just(1e-300)], 1..80),
            r in prop_oneof![-100.0f64..100.0, Just(f64::NAN), Just(0.0)],
            which in 0usize..3,
        ) {
            let inner = match which {
                0 => nonlinear(IntervalModel::HeldSpeed),
                1 => nonlinear(IntervalModel::Exact),
                _ => InnerLoop::Linear { standard_speed: 20.0 },
            };
            let c = RepetitiveConfig::new(params::<f64>(k1_bar_example(), k2_example(), inner)).unwrap();
            let mut s = state(&c);
            for w in ws {
                let u = c.update(&mut s, VelocityInput::new(Setpoint { velocity: r, acceleration: 0.0 },
                                 Measurement { position: 0.0, velocity: w }));
                prop_assert!(u.is_finite(), "u = {u} at ω = {w}");
                prop_assert!(s.buffer.iter().all(|x| x.is_finite()));
            }
        }
    }

    /// The general first-order `(A, B, Ψ)`: with `y = Ψ x`, (7) divides by `Ψ B`.
    fn general_model_reaches_its_target<T: Float>(tol: f64) {
        for (a, b, psi) in [(-4.0, 3.0, 2.5), (0.0, 1.5, 0.5), (2.0, -1.0, 3.0)] {
            for interval in [IntervalModel::HeldSpeed, IntervalModel::Exact] {
                let c: RepetitiveConfig<T, Vec<T>> = RepetitiveConfig::new(RepetitiveParams {
                    model: FirstOrderModel {
                        a: T::of(a),
                        b: T::of(b),
                        psi: T::of(psi),
                    },
                    sample_angle: T::of(TAU / 36.0),
                    period_samples: 36,
                    k1_bar: Vec::<T>::new(),
                    k2: Vec::new(),
                    inner_loop: InnerLoop::Nonlinear {
                        interval,
                        min_speed: T::of(0.5),
                    },
                    output_limit: T::infinity(),
                })
                .unwrap();
                let (w, ut) = (
                    7.0,
                    if interval == IntervalModel::Exact {
                        11.0
                    } else {
                        7.0
                    },
                );
                let out = c.inner_loop(T::of(ut), T::of(w));
                let (y, theta) = model_path(a, psi * b * out.u.as_f64(), w, out.interval.as_f64());
                assert!((y - ut).abs() < tol * ut, "{a} {b} {psi}: {y} vs {ut}");
                assert!((theta - TAU / 36.0).abs() < tol, "{theta}");
            }
        }
    }

    #[test]
    fn the_inner_loop_is_written_for_any_first_order_model() {
        general_model_reaches_its_target::<f64>(1e-10);
        general_model_reaches_its_target::<f32>(2e-4);
    }

    #[test]
    fn the_guard_is_continuous_as_the_speed_falls_to_zero() {
        let c: RepetitiveConfig<f64, Vec<f64>> = RepetitiveConfig::new(params::<f64>(
            vec![],
            vec![],
            nonlinear(IntervalModel::HeldSpeed),
        ))
        .unwrap();
        // As ω → 0+, e^{AΔθ/ω} → 0 and u → ũ (eq. (23)).
        let small = c.inner_loop(5.0, 0.02);
        assert!(!small.guarded);
        assert!((small.u - 5.0).abs() < 1e-12);
        for w in [0.0, -3.0, f64::MIN_POSITIVE] {
            let out = c.inner_loop(5.0, w);
            assert!(out.guarded, "ω = {w}");
            assert!((out.u - 5.0).abs() < 1e-12);
            assert!((out.interval - TAU / 36.0 / 0.01).abs() < 1e-9);
        }
    }

    /// A second implementation of (11): the closed loop on the linearised plant
    /// `ω = λ ũ + d` by polynomial algebra, `ω = λ K1 r + (1 − λ^L)(1 − λ K2) d`.
    fn convolve(a: &[f64], b: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; a.len() + b.len() - 1];
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                out[i + j] += x * y;
            }
        }
        out
    }

    fn filter(poly: &[f64], x: &[f64]) -> Vec<f64> {
        (0..x.len())
            .map(|i| {
                poly.iter()
                    .enumerate()
                    .filter(|(k, _)| *k <= i)
                    .map(|(k, p)| p * x[i - k])
                    .sum()
            })
            .collect()
    }

    /// Runs the core's outer loop on `ω_{i+1} = ũ_i + d_i` exactly (the inner loop is
    /// bypassed: the test drives the outer loop's `ũ` directly into the delay model).
    fn outer_loop_response<T: Float>(k2: &[f64], r: &[f64], d: &[f64]) -> Vec<f64> {
        let c = RepetitiveConfig::new(params::<T>(
            k1_bar_example(),
            k2.iter().map(|&x| T::of(x)).collect(),
            nonlinear(IntervalModel::HeldSpeed),
        ))
        .unwrap();
        let mut s = state(&c);
        let mut w = 0.0f64;
        let mut out = Vec::new();
        for i in 0..r.len() {
            out.push(w);
            c.update(
                &mut s,
                VelocityInput::new(
                    Setpoint {
                        velocity: T::of(r[i]),
                        acceleration: T::zero(),
                    },
                    Measurement {
                        position: T::zero(),
                        velocity: T::of(w),
                    },
                ),
            );
            w = s.u_tilde.as_f64() + d[i];
        }
        out
    }

    fn check_against_polynomials<T: Float>(tol: f64) {
        let l = 36;
        let n = 200;
        let r: Vec<f64> = (0..n).map(|i| if i >= 5 { 3.0 } else { 0.0 }).collect();
        let d: Vec<f64> = (0..n)
            .map(|i| {
                let th = TAU * i as f64 / l as f64;
                if i >= 40 {
                    0.7 * th.sin() + 0.2 * (3.0 * th).cos()
                } else {
                    0.0
                }
            })
            .collect();
        for k2 in [vec![], k2_example()] {
            let got = outer_loop_response::<T>(&k2, &r, &d);
            // ω = λ K1 r + (1 − λ^L)(1 − λ K2) d, with d entering as ω_{i+1} = ũ_i + d_i,
            // i.e. the output disturbance is λ d.
            let kb = k1_bar_example::<f64>();
            let k1 = {
                let mut p = vec![1.0];
                p.resize(kb.len() + 1, 0.0);
                let diff = convolve(&[1.0, -1.0], &kb);
                for (i, x) in diff.iter().enumerate() {
                    p[i] += x;
                }
                p
            };
            let mut rep = vec![0.0; l + 1];
            rep[0] = 1.0;
            rep[l] = -1.0;
            let mut one_minus = vec![1.0];
            one_minus.extend(k2.iter().map(|c| -c));
            let sens = convolve(&rep, &one_minus);
            let mut lk1 = vec![0.0];
            lk1.extend(&k1);
            let mut ls = vec![0.0];
            ls.extend(&sens);
            let expected: Vec<f64> = filter(&lk1, &r)
                .iter()
                .zip(filter(&ls, &d))
                .map(|(a, b)| a + b)
                .collect();
            for i in 0..n {
                assert!(
                    (got[i] - expected[i]).abs() <= tol,
                    "K2 = {k2:?}, sample {i}: {} vs {}",
                    got[i],
                    expected[i]
                );
            }
        }
    }

    #[test]
    fn the_outer_loop_is_eq_11_in_f64_and_f32() {
        check_against_polynomials::<f64>(1e-12);
        check_against_polynomials::<f32>(2e-4);
    }

    #[test]
    fn a_periodic_disturbance_is_cancelled_after_one_period_with_k2_zero() {
        // With K2 = 0, S = 1 − λ^L: the error is d for one period, then exactly 0.
        let l = 36;
        let n = 4 * l;
        // (The test drives the delay model from rest, so the reference is 0 here.)
        let r = vec![0.0; n];
        let d: Vec<f64> = (0..n)
            .map(|i| 0.5 * (TAU * i as f64 / l as f64).sin())
            .collect();
        let w = outer_loop_response::<f64>(&[], &r, &d);
        for i in 1..n {
            let e = w[i];
            if i <= l {
                assert!((e - d[i - 1]).abs() < 1e-12, "{i}");
            } else {
                assert!(e.abs() < 1e-12, "{i}: {e}");
            }
        }
    }

    #[test]
    fn the_linear_design_uses_the_frozen_factors() {
        let c: RepetitiveConfig<f64, Vec<f64>> = RepetitiveConfig::new(params::<f64>(
            vec![],
            vec![],
            InnerLoop::Linear {
                standard_speed: 20.0,
            },
        ))
        .unwrap();
        let tau0 = TAU / 36.0 / 20.0;
        let e0 = (-10.0 * tau0).exp();
        for w in [3.0, 20.0, 80.0] {
            let out = c.inner_loop(25.0, w);
            assert!((out.interval - tau0).abs() < 1e-15);
            assert!((out.u - (25.0 - e0 * w) / (1.0 - e0)).abs() < 1e-9);
        }
        // At the standard speed it equals the nonlinear eq. (23).
        let nl: RepetitiveConfig<f64, Vec<f64>> = RepetitiveConfig::new(params::<f64>(
            vec![],
            vec![],
            nonlinear(IntervalModel::HeldSpeed),
        ))
        .unwrap();
        assert!((nl.inner_loop(25.0, 20.0).u - c.inner_loop(25.0, 20.0).u).abs() < 1e-9);
    }

    /// A refused sample is the sample that read the reference: the same command, the
    /// same delay lines and estimates, bit for bit; only the fault record differs. With
    /// a non-finite reference, the last finite one stands in for both.
    #[test]
    fn a_refused_sample_is_computed_as_if_the_speed_read_the_reference() {
        let c = config::<f64>(k2_example());
        let sp = |r| Setpoint {
            velocity: r,
            acceleration: 0.0,
        };
        let m = |w| Measurement {
            position: 0.0,
            velocity: w,
        };
        let mut s = state(&c);
        for (k, w) in [9.0, 9.4, 9.9, 10.3].into_iter().enumerate() {
            c.update(&mut s, VelocityInput::new(sp(10.0 + 0.1 * k as f64), m(w)));
        }
        let last_r = 10.3;
        for (r, w, read) in [
            (10.5, f64::NAN, 10.5),
            (10.5, f64::INFINITY, 10.5),
            (f64::NAN, 9.0, last_r),
        ] {
            let mut refused = s.clone();
            let mut read_r = s.clone();
            let u = c.update(&mut refused, VelocityInput::new(sp(r), m(w)));
            let u_ref = c.update(&mut read_r, VelocityInput::new(sp(read), m(read)));
            assert_eq!(u.to_bits(), u_ref.to_bits(), "r {r} w {w}");
            assert_eq!(refused.buffer, read_r.buffer);
            assert_eq!(refused.heads, read_r.heads);
            assert_eq!(
                (refused.u_tilde, refused.memory, refused.d_hat),
                (read_r.u_tilde, read_r.memory, read_r.d_hat)
            );
            assert_eq!(refused.fault.count, s.fault.count + 1);
            // The refused value is not taken as the last good one.
            assert_eq!(refused.fault.last_good, s.fault.last_good);
        }
        // Before the first sample nothing is aligned: nothing moves, the command is 0.
        let mut fresh = state(&c);
        assert_eq!(
            c.update(&mut fresh, VelocityInput::new(sp(10.0), m(f64::NAN))),
            0.0
        );
        assert_eq!(fresh.heads, [0; 4]);
    }

    /// In the converged loop a refused sample costs only the tracking error it did not
    /// see: at constant speed the converged loop tracks the reference, so a burst of ten
    /// NaN changes the commands by less than 1e-6 of their size. The old rule (hold the
    /// last command) held one value through a burst while the fault-free command swings
    /// between 16.4 and 23.6 each revolution to cancel the disturbance.
    #[test]
    fn refusals_in_the_converged_loop_change_almost_nothing() {
        let faults = [crate::testing::Corruption::Nan; 10];
        let c = robust::<f64>(true);
        let run = |faulty: bool| {
            let mut s = state(&c);
            let mut p = AnglePlant { omega: 20.0, i: 0 };
            let mut out = Vec::new();
            for k in 0..1800 {
                let mut input = p.input::<f64>();
                if faulty && (1500..1510).contains(&k) {
                    input.measurement.velocity =
                        faults[k - 1500].apply(input.measurement.velocity, 0.0);
                }
                let u = c.update(&mut s, input);
                out.push(u);
                p.advance(u);
            }
            out
        };
        let (clean, faulty) = (run(false), run(true));
        let scale = clean[1500..].iter().fold(0.0f64, |m, u| m.max(u.abs()));
        let gap = clean
            .iter()
            .zip(&faulty)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(gap <= 1e-6 * scale, "gap {gap:e} of {scale}");
    }

    #[test]
    fn output_limit_clamps_the_command() {
        let mut p = params::<f64>(vec![], vec![], nonlinear(IntervalModel::HeldSpeed));
        p.output_limit = 1.5;
        let c = RepetitiveConfig::new(p).unwrap();
        let mut s = state(&c);
        let u = c.update(
            &mut s,
            VelocityInput::new(
                Setpoint {
                    velocity: 30.0,
                    acceleration: 0.0,
                },
                Measurement {
                    position: 0.0,
                    velocity: 10.0,
                },
            ),
        );
        assert_eq!(u, 1.5);
    }

    #[test]
    fn works_on_a_caller_provided_array() {
        let c = RepetitiveConfig::new(RepetitiveParams {
            model: FirstOrderModel::from_physical(0.1f32, 1.0, 1.0),
            sample_angle: (TAU / 36.0) as f32,
            period_samples: 36,
            k1_bar: &[-0.3f32, -0.1][..],
            k2: &[][..],
            inner_loop: InnerLoop::Nonlinear {
                interval: IntervalModel::HeldSpeed,
                min_speed: 0.01,
            },
            output_limit: f32::INFINITY,
        })
        .unwrap();
        assert_eq!(c.state_len(), 75);
        let state = RepetitiveState::new(&c, [0.0f32; 75]).unwrap();
        let mut r = Repetitive::new(c, state);
        assert_eq!(r.trigger(), Trigger::Angle((TAU / 36.0) as f32));
        let u = r.update(VelocityInput::new(
            Setpoint {
                velocity: 20.0,
                acceleration: 0.0,
            },
            Measurement {
                position: 0.0,
                velocity: 19.0,
            },
        ));
        assert!(u.is_finite());
        assert!((r.state.u_tilde - (19.0 + 0.7 * 1.0)).abs() < 1e-5);
    }

    /// The sampled plant of eq. (22) in the position domain, exact for a speed held over
    /// each interval: `ω_{i+1} = e^{Aτ} ω_i + β g(τ) u_i + d_i`, `τ = Δθ/ω_i`, with a
    /// disturbance `d_i = 0.3 sin(2π i/L)` periodic in the angle.
    #[derive(Debug, Clone, Copy)]
    struct AnglePlant {
        omega: f64,
        i: usize,
    }

    impl AnglePlant {
        fn input<T: Float>(&self) -> VelocityInput<T> {
            VelocityInput::new(
                Setpoint {
                    velocity: T::of(20.0),
                    acceleration: T::zero(),
                },
                Measurement {
                    position: T::zero(),
                    velocity: T::of(self.omega),
                },
            )
        }

        fn advance<T: Float>(&mut self, u: T) {
            let tau = TAU / 36.0 / self.omega.max(0.5);
            let d = 0.3 * (TAU * self.i as f64 / 36.0).sin();
            self.omega =
                (-10.0 * tau).exp() * self.omega + 10.0 * g_of(-10.0, tau) * u.as_f64() + d;
            self.i += 1;
        }
    }

    /// The robust configuration: speeds in [0, 100] rad/s, at most 2000 rad/s² (times the
    /// predicted interval, about 9 ms at 20 rad/s, as the largest jump), a limit of 100.
    /// The rate must bound the plant's real acceleration under the compensator's own
    /// commands (`|dω/dt| ≤ 10 ω + 10 |u|`, up to 2000 here): a tighter one refuses the
    /// plant's real response to a correction. Before refused samples were read as the
    /// reference, that ran the shaft backwards at 200 rad/s²; it now recovers there too
    /// (docs/robustness.md), but a bound below the real rate still discards good samples.
    fn robust<T: Float>(checked: bool) -> RepetitiveConfig<T, Vec<T>> {
        let mut p = params(
            k1_bar_example(),
            k2_example(),
            nonlinear(IntervalModel::HeldSpeed),
        );
        p.output_limit = T::of(100.0);
        let c = RepetitiveConfig::new(p).unwrap();
        if !checked {
            return c;
        }
        c.with_plausibility(
            Plausibility::new(crate::fault::PlausibilityParams {
                min: T::zero(),
                max: T::of(100.0),
                max_rate: T::of(2000.0),
            })
            .unwrap(),
        )
    }

    fn recovery<T: Float>(
        c: &RepetitiveConfig<T, Vec<T>>,
        first: usize,
        faults: &[crate::testing::Corruption],
    ) -> crate::testing::Recovery {
        crate::testing::fault_recovery(
            c,
            state(c),
            AnglePlant { omega: 20.0, i: 0 },
            |p, _| p.input(),
            crate::testing::corrupt_velocity,
            |p, u| p.advance(u),
            2000,
            first,
            faults,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// Any speed at all, f32 and f64, with and without the check: every command is
        /// finite and within the limit.
        #[test]
        fn every_command_is_finite_and_within_the_limit(
            (first, faults) in crate::testing::burst(100..800, 80, crate::testing::anything()),
        ) {
            for checked in [false, true] {
                for r in [
                    recovery(&robust::<f64>(checked), first, &faults),
                    recovery(&robust::<f32>(checked), first, &faults),
                ] {
                    prop_assert!(r.finite && r.max_abs <= 100.0, "{r:?}");
                }
            }
        }

        /// Faults the check tells (NaN, ±∞, ±1e30, glitches beyond 400 rad/s — the
        /// allowance after 20 refused samples —, a sensor pinned beyond 100 rad/s) and
        /// errors it cannot (stale dropouts, glitches below 0.05 rad/s): within 10
        /// revolutions (360 samples) of the end of the faults the command is back within
        /// 1 % of the fault-free run's.
        #[test]
        fn recovers_from_any_fault_burst(
            (first, faults) in crate::testing::burst(
                500..1000, 20, crate::testing::recoverable(400.0, 100.0, 0.05)),
        ) {
            for r in [
                recovery(&robust::<f64>(true), first, &faults),
                recovery(&robust::<f32>(true), first, &faults),
            ] {
                prop_assert!(r.finite && r.recovery <= 360, "{r:?}");
            }
        }
    }

    /// Found by the property above under another seed: a burst of 14 samples, mostly NaN
    /// with three plausible samples between them. While refused samples held the last
    /// command, the loop never recovered: each accepted sample, after a gap the inner loop
    /// did not model, drew a larger command (11.9, 40.2, −65.6), the last one, held, ran
    /// the shaft backwards out of the plausible range, and every later sample was refused
    /// (docs/robustness.md). With the refused sample read as the reference it recovers
    /// within ten revolutions as the property demands.
    #[test]
    fn a_long_interleaved_nan_burst_recovers() {
        use crate::testing::Corruption::{Glitch, Nan};
        let faults = [
            Nan,
            Nan,
            Nan,
            Nan,
            Nan,
            Glitch(0.009013053221574804),
            Nan,
            Nan,
            Glitch(0.0),
            Nan,
            Nan,
            Glitch(0.0),
            Nan,
            Nan,
        ];
        let r = recovery(&robust::<f64>(true), 535, &faults);
        assert!(r.finite && r.recovery <= 360, "{r:?}");
    }

    /// Issue 11: one speed sample of −10³⁰ corrupted the memory for good. With a range it
    /// is refused; the memory stays inside the range whatever is accepted.
    #[test]
    fn a_huge_sample_no_longer_corrupts_the_memory() {
        use crate::testing::Corruption::Huge;
        let bad = recovery(&robust::<f64>(false), 500, &[Huge(false)]);
        assert!(bad.recovery == usize::MAX, "unprotected: {bad:?}");
        let good = recovery(&robust::<f64>(true), 500, &[Huge(false)]);
        // One period and the K2 filter's tail: the held command's effect on the plant
        // is learnt and replayed once, as (1 − λ^L)(1 − λK2) predicts.
        assert!(good.recovery <= 72, "refused: {good:?}");
        let c = robust::<f64>(true);
        let mut s = state(&c);
        let mut p = AnglePlant { omega: 20.0, i: 0 };
        for k in 0..400 {
            let mut input = p.input::<f64>();
            // A sensor reading far below the truth but within the rate for a while.
            if k >= 100 {
                input.measurement.velocity = 0.5;
            }
            let u = c.update(&mut s, input);
            p.advance(u);
            assert!(s.buffer.iter().take(36).all(|m| (0.0..=100.0).contains(m)));
        }
    }
}
