//! # Harmonic AFC: Guo & Bodson's adaptive feedforward cancellation, per order, in the position domain
//!
//! A position-periodic disturbance (cogging) is a sum of orders
//!
//! ```text
//! J dv/dt = u + d(x),    d(x) = Σ_k A_k cos(k x) + B_k sin(k x) = Σ_k Re(c_k e^{j k x}),   c_k = A_k − j B_k
//! ```
//!
//! (`k` an integer number of periods per revolution). Seen from time, order `k` is a
//! sinusoid of known phase `α_k = k x` and known, varying frequency `ω_k = k v`: the case
//! Guo & Bodson's eq. (1) was built for, with `θ* = (A_k, B_k)` (see [`crate::afc`] for
//! the single-sinusoid AFC on an LTI plant). Here one AFC per order runs behind the speed
//! loop, from the measured angle and speed, for up to `M` orders (a const generic: no
//! allocation).
//!
//! ## Structure
//!
//! [`HarmonicAfcConfig`] wraps an inner velocity compensator `C` (the PI) and subtracts a
//! feedforward from its command:
//!
//! ```text
//! u = C[e] − Σ_k Re( ĉ_k Q(ω_k) e^{j α_k} ),    ĉ_k = a_k − j b_k
//! ```
//!
//! so with `Q = 1` the feedforward is `−Σ a_k cos α_k + b_k sin α_k`: `a_k`, `b_k` estimate
//! `A_k`, `B_k`, the disturbance's own coefficients, and are reported as telemetry
//! (signals `a` and `b` indexed by the order).
//!
//! ## The plant the AFC cancels through: the closed, sampled speed loop
//!
//! The AFC's output `y = v_m − v_d` (measured velocity minus reference, `−e`) responds to
//! its feedforward through the closed speed loop, which the AFC must be designed on
//! ([`LoopModel`]: the rotor's inertia `J`, the PI's gains and sample time, and how the
//! velocity is measured). Sampled every `h` with a zero-order hold, the PI of
//! [`crate::pi`], `C(z) = k_P + k_I h z/(z − 1)`, acts on the measured error. With
//! `a = h/J` and `z = e^{jωh}`, the rotor seen at the samples is
//!
//! ```text
//! held command → measured velocity:    G_u(z) = a/(z − 1)                 (exact velocity)
//!                                      G_u(z) = (a/2)(z + 1)/(z (z − 1))  (difference of angles, (x_n − x_{n−1})/h)
//! continuous torque Re(T e^{jωt}) → measured velocity at the samples:
//!                                      G_τ(ω) = M(ω)/(jωJ),  M = 1  or  M = e^{−jωh/2} sinc(ωh/2)
//! ```
//!
//! (exact: the integrator's steady-state sampled response to a sinusoid is `1/(jωJ)`, and
//! a difference of angles is the interval's mean velocity), and the closed loop
//! ([`LoopModel::held_response`], [`LoopModel::disturbance_response`]):
//!
//! ```text
//! P_u(ω) = G_u/(1 + C G_u),    P_τ(ω) = G_τ/(1 + C G_u)    at z = e^{jωh}
//! ```
//!
//! Both are evaluated in closed form, with the factors arranged so that nothing is
//! singular at `ω = 0` or at the Nyquist frequency: the online "design" is a few complex
//! products per order and sample, no filter state, no allocation.
//!
//! ## Hold compensation `Q` ([`HoldCompensation`])
//!
//! The feedforward is held over `[t_n, t_n + h)` while the disturbance turns with the
//! shaft. [`HoldCompensation::IntervalAverage`] makes each held value the mean of the
//! order over that interval:
//!
//! ```text
//! Q(ω) = (e^{jωh} − 1)/(jωh) = e^{jωh/2} · sin(ωh/2)/(ωh/2)
//! ```
//!
//! the regressor evaluated at `x + v h/2` (the phase `e^{jωh/2}`) with the amplitude of a
//! sample-and-hold (the sinc). With an exact velocity, `Q P_u = P_τ` exactly: the held
//! feedforward acts at the samples as the disturbance does, so the estimates are unbiased,
//! `ĉ_k → c_k`. [`HoldCompensation::Plain`] uses `Q = 1`, the regressor at `x`.
//!
//! ## The adaptation: inverse gain, phase advance, per order
//!
//! At each sample, with `y_n`, `α_k = k x_n`, `ω_k = k v_n` (measured):
//!
//! ```text
//! ĉ_k ← ĉ_k + μ y_n e^{−jα_k} · conj(G_k)/(|G_k|² + δ²),     μ = 1 − e^{−g_eff h}
//! g_eff = min(gain, gain_per_radian · |v_n|)
//! ```
//!
//! then the command with the new `ĉ_k`. This is the paper's law (8) with its filtered
//! regressor `w_F = P̂[w]` replaced by its steady state at the order's current frequency,
//! `Re(G_k e^{jα_k})` and its quadrature: that is exact for the rotating regressor at a
//! constant speed, and needs no filter state, so the design can follow the speed sample by
//! sample. With it `P̂[u] = w_Fᵀθ` up to the transient of `θ`, so the augmented error
//! `e_a = y + w_Fᵀθ − P̂[u]` reduces to `y`; and the gradient direction `w_F` is replaced by
//! the inverse `w_F/|G_k|²`, which makes the convergence rate the same for every order.
//! `G_k` is the design model of how `y` responds to a coefficient error ([`Design`]):
//!
//! * [`Design::Sampled`]: `G_k = Q(ω_k) P_u(ω_k)`, the loop as the drive samples it;
//! * [`Design::Continuous`]: `G_k = 1/(jωJ + k_P + k_I/(jω))`, the textbook design on the
//!   continuous loop, which ignores the hold, the PI's discretisation and the velocity
//!   measurement (kept to show where it fails).
//!
//! `conj(G)/|G|²` is `1/G`: a phase advance of `−∠G` and an inverse gain `1/|G|`, computed
//! online at each order's current frequency (the `δ² = (10⁻⁶/k_P)²` only keeps it finite
//! where the loop cannot see an order at all: `|G| → 0` at standstill, where the PI's
//! integrator rejects the disturbance, and where `k v h` is a multiple of `2π`). The step
//! `μ = 1 − e^{−g_eff h}` is `g_eff h` to first order and below 1 for every gain, as in
//! [`crate::afc`].
//!
//! ## Averaged error dynamics
//!
//! At a constant speed, with the parameter error `φ_k = ĉ_k − ĉ_k*` and adaptation slow
//! against the loop, `y = −Σ_k Re(G_true,k φ_k e^{jα_k})` and averaging the update over
//! `α` (the terms in `e^{−2jα_k}` and `e^{j(α_m − α_k)}` average out) leaves
//!
//! ```text
//! φ_k,n+1 = (1 − (μ/2) r_k) φ_k,n,      r_k = G_true,k / G_k
//! ```
//!
//! * **Sampled design, exact model**: `r_k = 1` for every order at every speed: the error
//!   decays at the same rate `λ = −ln(1 − μ/2)/h ≈ g_eff/2` (s⁻¹) whatever the loop's
//!   gain and phase at `ω_k`. This is what "inverse gain" buys: without it (the plain
//!   gradient, `conj(G)`), order `k` would converge at `g |P(ω_k)|²/2`, decades apart
//!   across orders and speeds.
//! * **Continuous design**: `r_k = Q P_u/P_c`; the error converges only where
//!   `Re r_k > 0`. With `Q = 1` the hold alone lags by `ωh/2`, and the error diverges once
//!   `k v h` exceeds about `π` (on the tests' loop, `J = 0.0022`, `k_P = 50 J`,
//!   `k_I = 400 J`, 1 ms: order 36 above 86.4 rad/s, `k v h = 0.99 π`; tested).
//!
//! The fixed point zeroes `y` at every sample (the regressor is an internal model of each
//! order, Theorem 1 of the paper): `ĉ_k* = c_k P_τ/(Q P_u)`, which is `c_k` (unbiased) for
//! an exact velocity with [`HoldCompensation::IntervalAverage`], `c_k e^{jωh/2}
//! sinc(ωh/2)` with [`HoldCompensation::Plain`], and `c_k tan(ωh/2)/(ωh/2)` with a
//! differenced velocity and the interval average (the held command's effect on a
//! difference of angles vanishes at the Nyquist frequency, where no bounded command
//! cancels the order at the samples). With an exact velocity the held staircase that
//! zeroes `y` at every sample is unique (its interval means must cancel the
//! disturbance's), so the ripple left between samples is the same for either `Q`: the
//! *hold floor*, the velocity that the zero-mean residual torque moves within each period,
//! which no held command that zeroes the samples can remove. The hold compensation
//! changes what the coefficients converge to, not the command. (Measured in the
//! laboratory, `tests/incumbent_closed_loop.rs`: the AFC's continuous RMS error is that
//! floor to within 1 % from 1 to 100 rad/s, with either `Q`.)
//!
//! ## Measurement noise
//!
//! White noise of variance `σ²` on the measured velocity reaches `y` through the loop's
//! sensitivity `S = 1/(1 + C G_u)` and leaves each coefficient with
//!
//! ```text
//! E|ĉ_k − ĉ_k*|² ≈ μ |S(ω_k)|² σ² / (|G_k|² (1 − μ/4))
//! ```
//!
//! (tested): the inverse gain that equalises the convergence rates also amplifies the
//! noise where the loop attenuates an order (`|G_k|` small: high orders at high speed).
//! Where the ripple is below the noise, lower `gain`.
//!
//! ## Stable gain range
//!
//! The per-sample map of the quasi-static model, `w ← w − μ Re w` on `w = G φ e^{jα}`, is
//! non-expansive for `0 < μ ≤ 2`, so for every gain (`μ < 1`). What limits the gain is
//! that the loop is not quasi-static: `y` answers a change of the feedforward through the
//! closed speed loop's own dynamics, and every order adapts on the same `y`. At a
//! constant speed the loop of rotor, PI and AFC is linear and time-invariant in the
//! rotating coordinates `ψ_k = ĉ_k e^{jα_k}`, and its spectral radius decides stability
//! exactly (`eccentric-sim`, `tests/harmonic_afc_theory.rs`). Measured there, for
//! `k_P` from 25 J to 200 J (`k_I = 400 J`, 1 ms), at every speed from 5 to 100 rad/s:
//!
//! * the largest stable gain is `g_max ≈ (1.0 … 1.5) k_P/J` for one order, the speed
//!   loop's bandwidth, and about `g_max/K` for `K` orders (three orders: 17.2 s⁻¹ at
//!   `k_P = 50 J`), above `k_P/(J K)` in every case;
//! * with `gain · K` up to half of `k_P/J`, the slowest mode decays at the averaged rate
//!   `λ` to within 1 % from 10 rad/s up.
//!
//! [`HarmonicAfcConfig::new`] therefore refuses `gain · K > k_P/J` (field `gain`).
//! The averaging also needs the adaptation slow against the conjugate term at `2 ω_k` and
//! the other orders at `|ω_k − ω_m| = |k − m| |v|`: `g_eff/2 ≪ min(2k, |k − m|) |v|`. At
//! 1 rad/s orders 12 and 18 are only 6 rad/s apart and couple: there the exact rate
//! departs from `λ` by 10 % at `g = 2` s⁻¹.
//!
//! Scheduling the gain with the speed, `g_eff = min(gain, gain_per_radian · |v|)`, turns
//! the second condition into one per radian of rotation, `gain_per_radian/2 ≪ min(2k,
//! |k − m|)`, the same at every speed: the orders are a fixed distance apart in the
//! position domain. It also freezes the coefficients through a reversal (at `v = 0`
//! nothing is learnt and the feedforward keeps cancelling `d(x)` from the angle).
//!
//! Through a speed ramp, the inner PI's acceleration feedforward `J dv_d/dt` (its
//! `inertia`) keeps the ramp out of `y`; without it the PI's tracking lag enters `y` and
//! the adaptation.
//!
//! ## Projection
//!
//! Each `|ĉ_k|` is held within [`HarmonicAfcParams::amplitude_limit`] (the classic
//! parameter projection of adaptive control). Projection onto a disc containing `ĉ_k*` is
//! non-expansive, `|Proj(ĉ) − ĉ*| ≤ |ĉ − ĉ*|`, so the averaged contraction above holds
//! through it whenever `|ĉ_k*| ≤ limit`.
//!
//! ## Bad measurements
//!
//! The steps of [`crate::fault`], before the inner compensator runs: a sample whose
//! measured velocity is not finite or implausible by the configured [`Plausibility`]
//! ([`HarmonicAfcConfig::with_plausibility`]; by default only NaN and ±∞ are refused), or
//! whose angle or setpoint is not finite, is refused as a whole — no coefficient moves, the
//! inner compensator is not updated, the last command is held, and
//! [`HarmonicAfcState::fault`] counts it. So is a sample whose coefficients or feedforward
//! would not be finite ([`FaultKind::Result`]; before, such an order's update was dropped
//! alone and the others kept). Without a check, an encoder glitch of `Δv` moves each
//! coefficient by at most `μ |Δv| / |G_k|` in one sample, which the averaged dynamics then
//! forget at the rate `λ`; with a rate bound it is refused. A refused sample teaches the
//! coefficients nothing, so the time of a fault is simply lost to the adaptation.

use crate::compensator::{Compensator, Signal, Trigger, VelocityInput};
use crate::fault::{FaultKind, FaultState, Plausibility, all_finite, fault_signals};
use crate::filter::{StateSpaceFilter, StateSpaceParams};
use crate::validate::{non_negative, positive};
use crate::{ConfigError, Float, Mode};
use num_complex::Complex;

/// How the drive measures the velocity the speed loop and the AFC see.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VelocityMeasurement {
    /// The velocity at the sample instant (a tachometer, or an observer without lag).
    #[default]
    Exact,
    /// The difference of two sampled angles over the period, `(x_n − x_{n−1})/h`.
    Difference,
}

/// Which loop the per-order phase advance and inverse gain are computed from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Design {
    /// The sampled closed loop, as the drive runs it (hold, discrete PI, measurement).
    #[default]
    Sampled,
    /// The continuous closed loop `1/(jωJ + k_P + k_I/(jω))`: ignores the sampling.
    Continuous,
}

/// How the held feedforward accounts for the hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HoldCompensation {
    /// Each held value is the order's mean over the interval it is held over:
    /// `Q = e^{jωh/2} sinc(ωh/2)`.
    #[default]
    IntervalAverage,
    /// The regressor at the sampled angle, `Q = 1`.
    Plain,
}

/// The closed speed loop the AFC cancels through: a rigid rotor under the PI of
/// [`crate::pi`] (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopModel<T> {
    /// Inertia `J` of the rotor (kg m²).
    pub inertia: T,
    /// The PI's proportional gain `k_P` (N m s/rad).
    pub kp: T,
    /// The PI's integral gain `k_I` (N m/rad); 0 for a P regulator.
    pub ki: T,
    /// Sample period `h` (s).
    pub sample_time: T,
    /// How the velocity is measured.
    pub velocity: VelocityMeasurement,
}

impl<T: Float> LoopModel<T> {
    /// The loop of a PI with these parameters on a rotor of inertia `inertia`.
    pub fn from_pi(pi: &crate::pi::PiParams<T>, inertia: T, velocity: VelocityMeasurement) -> Self {
        Self {
            inertia,
            kp: pi.kp,
            ki: pi.ki,
            sample_time: pi.sample_time,
            velocity,
        }
    }

    /// Validates the parameters and the stability of the modelled loop.
    fn validate(&self) -> Result<(), ConfigError> {
        positive("inertia", self.inertia)?;
        positive("kp", self.kp)?;
        non_negative("ki", self.ki)?;
        positive("sample_time", self.sample_time)?;
        let a = (self.sample_time / self.inertia).as_f64();
        let (kp, kih) = (self.kp.as_f64(), (self.ki * self.sample_time).as_f64());
        // The monic characteristic polynomial D(z) of the loop (module docs), as
        // [c_{n−1}, …, c_0]; its roots are the closed-loop poles.
        let mut coefficients = [0.0f64; 3];
        let degree = match (self.velocity, kih > 0.0) {
            (VelocityMeasurement::Exact, true) => {
                coefficients[..2].copy_from_slice(&[-2.0 + a * kp + a * kih, 1.0 - a * kp]);
                2
            }
            (VelocityMeasurement::Exact, false) => {
                coefficients[0] = a * kp - 1.0;
                1
            }
            (VelocityMeasurement::Difference, true) => {
                let b = a / 2.0;
                coefficients = [-2.0 + b * (kp + kih), 1.0 + b * kih, -b * kp];
                3
            }
            (VelocityMeasurement::Difference, false) => {
                let b = a / 2.0;
                coefficients[..2].copy_from_slice(&[-1.0 + b * kp, b * kp]);
                2
            }
        };
        // Its companion matrix (padded with a zero state) through the filter's Schur
        // test: stable iff every root is strictly inside the unit circle.
        let mut companion = StateSpaceParams::<f64, 3>::default();
        for (j, c) in coefficients[..degree].iter().enumerate() {
            companion.a[0][j] = -c;
        }
        for i in 1..degree {
            companion.a[i][i - 1] = 1.0;
        }
        let finite = coefficients.iter().all(|c| c.is_finite());
        if !finite || StateSpaceFilter::new(companion).is_err() {
            return Err(ConfigError::OutOfRange {
                field: "kp",
                reason: "the modelled closed speed loop is unstable (a pole on or outside the unit circle)",
            });
        }
        Ok(())
    }

    /// The pieces shared by the responses at `ω` (rad/s): `(D, C_n, C_d, G_n, S, z)` with
    /// `P_u = G_n C_d / D`, `C = C_n / C_d`, `S = (z − 1)/(jωh)`.
    fn pieces(&self, omega: T) -> Pieces<T> {
        let half = omega * self.sample_time * T::of(0.5);
        let (s, c) = half.sin_cos();
        self.pieces_at(half, Complex::new(c, s))
    }

    /// [`LoopModel::pieces`] from `ωh/2` and `e^{jωh/2}` (which the AFC gets for every
    /// order from one `sin_cos`, as a power).
    fn pieces_at(&self, half: T, e_half: Complex<T>) -> Pieces<T> {
        let h = self.sample_time;
        let a = h / self.inertia;
        let z = e_half * e_half;
        let one = Complex::new(T::one(), T::zero());
        let sinc = sinc(half, e_half.im);
        let s_avg = e_half.scale(sinc);
        let (cn, cd) = if self.ki > T::zero() {
            ((z - one).scale(self.kp) + z.scale(self.ki * h), z - one)
        } else {
            (Complex::new(self.kp, T::zero()), one)
        };
        let (gn, gd) = match self.velocity {
            VelocityMeasurement::Exact => (Complex::new(a, T::zero()), z - one),
            VelocityMeasurement::Difference => ((z + one).scale(a * T::of(0.5)), z * (z - one)),
        };
        Pieces {
            d: gd * cd + gn * cn,
            cn,
            cd,
            gn,
            s_avg,
            z,
            a,
        }
    }

    /// `P_u(ω)`: the measured velocity's steady-state response, at the samples, to a
    /// held command `Re(e^{jωt_n})` ((rad/s)/(N m)).
    pub fn held_response(&self, omega: T) -> Complex<T> {
        let p = self.pieces(omega);
        p.gn * p.cd / p.d
    }

    /// `P_τ(ω)`: the measured velocity's steady-state response, at the samples, to a
    /// continuous torque `Re(e^{jωt})` acting on the rotor ((rad/s)/(N m)).
    pub fn disturbance_response(&self, omega: T) -> Complex<T> {
        let p = self.pieces(omega);
        // P_τ = G_τ G_d C_d / D with G_τ G_d = a S (exact) or a S M z (difference).
        let mut n = p.s_avg.scale(p.a) * p.cd;
        if self.velocity == VelocityMeasurement::Difference {
            n = n * p.s_avg.conj() * p.z;
        }
        n / p.d
    }

    /// The PI command's steady-state response, at the samples, to a continuous torque
    /// `Re(e^{jωt})`: `−C P_τ` (at low frequency `−1`: the loop opposes the torque).
    pub fn command_response(&self, omega: T) -> Complex<T> {
        let p = self.pieces(omega);
        let mut n = p.s_avg.scale(p.a) * p.cn;
        if self.velocity == VelocityMeasurement::Difference {
            n = n * p.s_avg.conj() * p.z;
        }
        -(n / p.d)
    }

    /// The continuous loop's response `1/(jωJ + k_P + k_I/(jω))`.
    pub fn continuous_response(&self, omega: T) -> Complex<T> {
        let jw = Complex::new(T::zero(), omega);
        if self.ki > T::zero() {
            jw / (jw * jw.scale(self.inertia)
                + jw.scale(self.kp)
                + Complex::new(self.ki, T::zero()))
        } else {
            Complex::new(T::one(), T::zero())
                / (jw.scale(self.inertia) + Complex::new(self.kp, T::zero()))
        }
    }

    /// The hold compensation `Q(ω) = (e^{jωh} − 1)/(jωh)`.
    pub fn interval_average(&self, omega: T) -> Complex<T> {
        self.pieces(omega).s_avg
    }
}

/// See [`LoopModel::pieces`].
struct Pieces<T> {
    d: Complex<T>,
    cn: Complex<T>,
    cd: Complex<T>,
    gn: Complex<T>,
    s_avg: Complex<T>,
    z: Complex<T>,
    a: T,
}

/// `sin(u)/u` given `s = sin u`, exact to rounding near 0.
fn sinc<T: Float>(u: T, s: T) -> T {
    if u.abs() < T::of(1e-4) {
        T::one() - u * u / T::of(6.0)
    } else {
        s / u
    }
}

/// `x − 2π round(x/2π)`.
fn wrap<T: Float>(x: T) -> T {
    let tau = T::TAU();
    let w = x - tau * (x / tau).round();
    if w.is_finite() { w } else { T::zero() }
}

/// Parameters of a [`HarmonicAfcConfig`], in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarmonicAfcParams<T> {
    /// The closed speed loop the AFC is designed on.
    pub model: LoopModel<T>,
    /// Which loop the phase advance and inverse gain come from.
    pub design: Design,
    /// How the held feedforward accounts for the hold.
    pub hold: HoldCompensation,
    /// Largest adaptation rate `g` (s⁻¹): the averaged error decays at about `g/2`.
    pub gain: T,
    /// Adaptation rate per radian of rotation (rad⁻¹): `g_eff = min(gain,
    /// gain_per_radian · |v|)`; `T::infinity()` for none.
    pub gain_per_radian: T,
    /// Largest `|ĉ_k|` of each order (N m); `T::infinity()` for none.
    pub amplitude_limit: T,
}

/// A validated, immutable harmonic AFC over an inner velocity compensator, for up to `M`
/// orders. Build it with [`HarmonicAfcConfig::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarmonicAfcConfig<C, T, const M: usize> {
    inner: C,
    params: HarmonicAfcParams<T>,
    orders: [u32; M],
    count: usize,
    /// `δ²` of the regularised inverse.
    delta2: T,
    plausibility: Plausibility<T>,
}

/// The state: the inner compensator's, the coefficients, and the last sample's values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarmonicAfcState<S, T, const M: usize> {
    /// The inner compensator's state.
    pub inner: S,
    /// `(a_k, b_k)` of each configured order, in the configuration's order: the
    /// estimates of the disturbance's `A_k`, `B_k` (N m).
    pub coefficients: [[T; 2]; M],
    /// The feedforward added to the last command, `−Σ Re(ĉ_k Q e^{jα_k})` (N m).
    pub feedforward: T,
    /// The error adapted on at the last sample, `y = v_m − v_d` (rad/s).
    pub error: T,
    /// The adaptation rate `g_eff` of the last sample (s⁻¹).
    pub rate: T,
    /// The last command returned, held when a sample is refused (N m).
    pub command: T,
    /// Samples refused by the AFC (see [`crate::fault`]); the inner compensator keeps its
    /// own record.
    pub fault: FaultState<T>,
}

impl<S, T: Float, const M: usize> HarmonicAfcState<S, T, M> {
    /// Zero coefficients around the inner compensator's initial state.
    pub fn new(inner: S) -> Self {
        Self {
            inner,
            coefficients: [[T::zero(); 2]; M],
            feedforward: T::zero(),
            error: T::zero(),
            rate: T::zero(),
            command: T::zero(),
            fault: FaultState::new(),
        }
    }
}

/// The coefficient signals, reported once per configured order with the order as index.
pub const HARMONIC_AFC_COEFFICIENT_SIGNALS: [Signal; 2] = [
    Signal::new("a", "N m", "cosine coefficient a_k"),
    Signal::new("b", "N m", "sine coefficient b_k"),
];

/// The AFC's fault record, named apart from the inner compensator's.
pub const AFC_FAULT_SIGNALS: [Signal; 2] = fault_signals("afc_fault", "afc_faults");

/// The other signals, reported after the coefficients and before the inner compensator's.
pub const HARMONIC_AFC_SIGNALS: [Signal; 5] = [
    Signal::new("afc_feedforward", "N m", "AFC feedforward"),
    Signal::new("afc_error", "rad/s", "error y adapted on"),
    Signal::new("afc_rate", "1/s", "adaptation rate g_eff"),
    AFC_FAULT_SIGNALS[0],
    AFC_FAULT_SIGNALS[1],
];

impl<C, T, const M: usize> HarmonicAfcConfig<C, T, M>
where
    T: Float,
    C: Compensator<T, Input = VelocityInput<T>>,
{
    /// Validates the orders (1 to `M` distinct positive integers, named `orders`), the loop
    /// model (`inertia`, `kp`, `ki`, `sample_time`, and its stability, named `kp`), that
    /// the inner compensator runs at the model's `sample_time`, `gain` (positive, and
    /// `gain` × the number of orders at most `kp/inertia`: the stable range in the module
    /// docs), `gain_per_radian` and `amplitude_limit` (positive; infinity allowed).
    pub fn new(
        inner: C,
        orders: &[u32],
        params: HarmonicAfcParams<T>,
    ) -> Result<Self, ConfigError> {
        if orders.is_empty() || orders.len() > M {
            return Err(ConfigError::OutOfRange {
                field: "orders",
                reason: "must list between 1 and the configuration's maximum number of orders",
            });
        }
        for (i, &k) in orders.iter().enumerate() {
            if k == 0 {
                return Err(ConfigError::OutOfRange {
                    field: "orders",
                    reason: "orders must be positive integers",
                });
            }
            if orders[..i].contains(&k) {
                return Err(ConfigError::OutOfRange {
                    field: "orders",
                    reason: "orders must be distinct",
                });
            }
        }
        params.model.validate()?;
        let h = params.model.sample_time;
        match inner.trigger() {
            Trigger::Period(p) if ((p - h) / h).abs() <= T::of(1e-6) => {}
            _ => {
                return Err(ConfigError::OutOfRange {
                    field: "sample_time",
                    reason: "the inner compensator must be sampled every sample_time seconds",
                });
            }
        }
        positive("gain", params.gain)?;
        let bandwidth = params.model.kp / params.model.inertia;
        if params.gain * T::of(orders.len() as f64) > bandwidth {
            return Err(ConfigError::OutOfRange {
                field: "gain",
                reason: "gain × the number of orders must not exceed the speed loop's bandwidth \
                         kp/inertia: the loop of rotor, PI and AFC is unstable above it",
            });
        }
        for (field, value) in [
            ("gain_per_radian", params.gain_per_radian),
            ("amplitude_limit", params.amplitude_limit),
        ] {
            if value.is_nan() {
                return Err(ConfigError::NotFinite { field });
            }
            if value <= T::zero() {
                return Err(ConfigError::NotPositive { field });
            }
        }
        let mut list = [0u32; M];
        list[..orders.len()].copy_from_slice(orders);
        let delta = T::of(1e-6) / params.model.kp;
        Ok(Self {
            inner,
            params,
            orders: list,
            count: orders.len(),
            delta2: delta * delta,
            plausibility: Plausibility::finite_only(),
        })
    }

    /// This configuration with the measured velocity checked by `plausibility` (range in
    /// rad/s, rate in rad/s²; see [`crate::fault`]) before anything is updated.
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

impl<C, T: Float, const M: usize> HarmonicAfcConfig<C, T, M> {
    /// The inner compensator.
    pub fn inner(&self) -> &C {
        &self.inner
    }

    /// The validated parameters.
    pub fn params(&self) -> &HarmonicAfcParams<T> {
        &self.params
    }

    /// The configured orders.
    pub fn orders(&self) -> &[u32] {
        &self.orders[..self.count]
    }

    /// The adaptation rate at the speed `v`: `min(gain, gain_per_radian · |v|)`.
    pub fn rate(&self, v: T) -> T {
        let scheduled = self.params.gain_per_radian * v.abs();
        if scheduled < self.params.gain {
            scheduled
        } else {
            self.params.gain
        }
    }

    /// The design model `G_k` at the order frequency `ω` (rad/s).
    pub fn design_response(&self, omega: T) -> Complex<T> {
        self.design(omega).0
    }

    /// `Q(ω)`: the factor of the held feedforward.
    pub fn hold_factor(&self, omega: T) -> Complex<T> {
        self.design(omega).1
    }

    /// `(G_k, Q)` at `ω`, from one evaluation of the loop's factors.
    fn design(&self, omega: T) -> (Complex<T>, Complex<T>) {
        let half = omega * self.params.model.sample_time * T::of(0.5);
        let (s, c) = half.sin_cos();
        self.design_at(omega, half, Complex::new(c, s))
    }

    /// [`HarmonicAfcConfig::design`] given `ωh/2` and `e^{jωh/2}`.
    fn design_at(&self, omega: T, half: T, e_half: Complex<T>) -> (Complex<T>, Complex<T>) {
        let m = &self.params.model;
        let one = Complex::new(T::one(), T::zero());
        match (self.params.design, self.params.hold) {
            (Design::Sampled, hold) => {
                let p = m.pieces_at(half, e_half);
                let q = match hold {
                    HoldCompensation::IntervalAverage => p.s_avg,
                    HoldCompensation::Plain => one,
                };
                (q * p.gn * p.cd / p.d, q)
            }
            (Design::Continuous, HoldCompensation::IntervalAverage) => (
                m.continuous_response(omega),
                e_half.scale(sinc(half, e_half.im)),
            ),
            (Design::Continuous, HoldCompensation::Plain) => (m.continuous_response(omega), one),
        }
    }
}

impl<C, T, const M: usize> Compensator<T> for HarmonicAfcConfig<C, T, M>
where
    T: Float,
    C: Compensator<T, Input = VelocityInput<T>>,
{
    type Input = VelocityInput<T>;
    type State = HarmonicAfcState<C::State, T, M>;

    fn update(&self, state: &mut Self::State, input: VelocityInput<T>) -> T {
        let m = input.measurement;
        let h = self.params.model.sample_time;
        let sp = input.setpoint;
        let refused = if !all_finite([m.position, sp.velocity, sp.acceleration]) {
            Some(FaultKind::NotFinite)
        } else {
            self.plausibility.check(&state.fault, m.velocity, h)
        };
        if let Some(kind) = refused {
            state.fault.reject(kind, h);
            return state.command;
        }
        let y = m.velocity - input.setpoint.velocity;
        let g = self.rate(m.velocity);
        let mu = -(-g * self.params.model.sample_time).exp_m1();
        // One sin_cos each for the angle and for half a sample of rotation; every order's
        // e^{jkx} and e^{jkvh/2} are their powers (exponentiation by squaring: a relative
        // error of about k ulps, against a sin_cos per order).
        let (sx, cx) = wrap(m.position).sin_cos();
        let unit_angle = Complex::new(cx, sx);
        let half_turn = m.velocity * self.params.model.sample_time * T::of(0.5);
        let (sh, ch) = half_turn.sin_cos();
        let unit_half = Complex::new(ch, sh);
        let limit = self.params.amplitude_limit;
        let mut feedforward = T::zero();
        // Computed aside, committed only if all of it is finite.
        let mut coefficients = state.coefficients;
        for (&k, coefficient) in self.orders[..self.count]
            .iter()
            .zip(coefficients.iter_mut())
        {
            let kt = T::of(f64::from(k));
            let omega = kt * m.velocity;
            let rotation = unit_angle.powu(k);
            let (design, hold) = self.design_at(omega, kt * half_turn, unit_half.powu(k));
            let old = Complex::new(coefficient[0], -coefficient[1]);
            let step = rotation.conj()
                * design
                    .conj()
                    .scale(mu * y / (design.norm_sqr() + self.delta2));
            let mut new = old + step;
            let norm2 = new.norm_sqr();
            if norm2 > limit * limit {
                new = new.scale(limit / norm2.sqrt());
            }
            *coefficient = [new.re, -new.im];
            feedforward = feedforward - (new * hold * rotation).re;
        }
        let finite = coefficients[..self.count]
            .iter()
            .all(|&[a, b]| all_finite([a, b]));
        if !(finite && all_finite([feedforward, y])) {
            state.fault.reject(FaultKind::Result, h);
            return state.command;
        }
        let u = self.inner.update(&mut state.inner, input);
        let command = u + feedforward;
        if !command.is_finite() {
            // Only an inner compensator that returned a non-finite command gets here.
            state.fault.reject(FaultKind::Result, h);
            return state.command;
        }
        state.coefficients = coefficients;
        state.error = y;
        state.rate = g;
        state.feedforward = feedforward;
        state.command = command;
        state.fault.accept(m.velocity);
        command
    }

    fn trigger(&self) -> Trigger<T> {
        self.inner.trigger()
    }

    fn set_mode(&self, state: &mut Self::State, mode: Mode) {
        self.inner.set_mode(&mut state.inner, mode);
    }

    fn telemetry(&self, state: &Self::State, sink: &mut dyn FnMut(&Signal, T)) {
        for (&k, [a, b]) in self.orders[..self.count].iter().zip(&state.coefficients) {
            sink(&HARMONIC_AFC_COEFFICIENT_SIGNALS[0].indexed(k), *a);
            sink(&HARMONIC_AFC_COEFFICIENT_SIGNALS[1].indexed(k), *b);
        }
        sink(&HARMONIC_AFC_SIGNALS[0], state.feedforward);
        sink(&HARMONIC_AFC_SIGNALS[1], state.error);
        sink(&HARMONIC_AFC_SIGNALS[2], state.rate);
        sink(&HARMONIC_AFC_SIGNALS[3], state.fault.flag());
        sink(&HARMONIC_AFC_SIGNALS[4], state.fault.count_value());
        self.inner.telemetry(&state.inner, sink);
    }
}

#[cfg(test)]
mod tests;
