//! # Adaptive eccentricity compensator (AEC)
//!
//! C. Canudas de Wit and L. Praly, *Adaptive eccentricity compensation*, IEEE Trans.
//! Control Systems Technology 8(5), 2000. Equation numbers below are the paper's.
//!
//! ## Problem
//!
//! The plant is `J dv/dt = u + d(x)`, `v = dx/dt` (1), with a position-dependent
//! disturbance `d(x) = Λ cos(ω x + Φ)` (2) of unknown amplitude `Λ`, unknown
//! *dimensionless* frequency `ω` (cycles of disturbance per radian of shaft, times 2π)
//! and unknown phase `Φ`.
//!
//! ## Internal model
//!
//! With `z1 = Λ cos(ωx + Φ)` (4) and `z2 = −(Λ/ω) sin(ωx + Φ)` (5), differentiating along
//! the motion gives a *velocity-dependent* linear model in which the unknown frequency
//! enters only through `θ = ω²`:
//!
//! ```text
//! dz1/dt = v ω² z2        (6)
//! dz2/dt = −v z1          (7)
//! d      = z1             (8)
//! ```
//!
//! ## The compensator, in the coordinates that need no acceleration (26)–(30)
//!
//! ```text
//! u        = J dv_d/dt − k_v (v − v_d) − s ẑ1                                  (26)
//! J dv̂/dt  = u + ẑ1 − k0 (v̂ − v)                                               (27)
//! dẑ1/dt   = v (φ̂ + (Jγ/2) v² ẑ2) ẑ2 − k1 (v̂ − v) − s k1 (v_d − v)             (28)
//! dẑ2/dt   = −v ẑ1                                                             (29)
//! dφ̂/dt    = −γ v [ ẑ2 (ẑ1 + u) − (J/2) v² ẑ1 ]                                (30)
//! θ̂        = φ̂ + (Jγ/2) v² ẑ2                                                  (25)
//! ```
//!
//! `s` is the [`Mode`]: 0 for the predictor (the observer learns, the command ignores
//! it), 1 for the compensator. The adaptation law the paper analyses,
//! `dθ̂/dt = −γ v ẑ2 (ẑ1 − z1)` (19), would need the acceleration (`z1 = J dv/dt − u`);
//! the change of coordinates (25) removes it, and this implementation never measures or
//! differentiates the acceleration.
//!
//! Two misprints of the printed paper are corrected here (`docs/errata.md#aec-1`,
//! `docs/errata.md#aec-3`): eq. (27) is printed with `J dv/dt` on its left, it is the
//! observer `J dv̂/dt`; eq. (30) is printed with `σ/2`, it is `J/2` by eq. (25).
//!
//! ## Stability
//!
//! Theorem 1: for any `k_v, k0, k1, γ > 0`, all signals stay bounded and the tracking
//! error `e = v_d − v` and the prediction error `ẑ1 − z1` tend to zero, with the Lyapunov
//! function
//!
//! ```text
//! V = ½ [ J k1 (ṽ² + s e²) + z̃1² + ω² z̃2² + γ⁻¹ θ̃² ],   dV/dt = −k0 k1 ṽ² − s k_v k1 e² ≤ 0
//! ```
//!
//! (`ṽ = v̂ − v`, `z̃ = ẑ − z`, `θ̃ = θ̂ − ω²`). `θ̂ → ω²` needs persistent excitation: the
//! shaft must keep turning. Nothing in the theory needs the sign of the velocity, so the
//! compensator works through velocity reversals. The observer's (v̂, ẑ1) pair has the
//! characteristic polynomial `λ² + (k0/J) λ + k1/J`; its slow root (≈ `k1/k0` for
//! `k0² ≫ 4 J k1`) sets how fast `ẑ1` locks on.
//!
//! ## Discretisation
//!
//! The compensator is sampled every `h = sample_time` seconds. At sample `k` it first
//! integrates the observer (27)–(30) over the past interval `[t_{k−1}, t_k]` and then
//! computes the command (26) from the states at `t_k`:
//!
//! * the command `u_{k−1}` is held over the interval, which is exactly what the zero-order
//!   hold fed the plant;
//! * the measured velocity and the reference are interpolated *linearly* between their
//!   samples at `t_{k−1}` and `t_k` (so no sample is extrapolated, and no delay is added);
//! * the interval is integrated in `substeps` steps of `h/substeps` by one of two
//!   [`Integrator`]s:
//!   * [`Integrator::Rk4`] (the default): classical Runge–Kutta on the whole field, four
//!     serial evaluations of (27)–(30) a step, error `O((h/m)⁴)`;
//!   * [`Integrator::ExponentialTrapezoid`]: the `(v̂, ẑ1)` pair is linear with constant
//!     coefficients, `d/dt (v̂, ẑ1) = A (v̂, ẑ1) + f`, `A = [[−k0/J, 1/J], [−k1, 0]]`,
//!     driven by `f = ((u + k0 v)/J, k1 v − s k1 (v_d − v) + v θ̂ ẑ2)`; its exact flow
//!     for a forcing linear over the step, `x₁ = Φ x₀ + G0 f₀ + G1 f₁` with
//!     `Φ = e^{A dt}` and `G0`, `G1` from the exponential of the augmented matrix, is
//!     computed once at construction. The rest is slow: `ẑ2` by the trapezoidal rule on
//!     (29), and `θ̂` — not `φ̂`, whose rate has `v³` terms that cancel against those of
//!     `(Jγ/2) v² ẑ2` — by the trapezoidal rule on
//!     `dθ̂/dt = −γ v ẑ2 (ẑ1 + u) + 2 (Jγ/2) v v̇ ẑ2`, which is (25) with (29)–(30) along
//!     the interpolated velocity (`v̇` its slope); the coupling term `v θ̂ ẑ2` at the end
//!     of the step takes an Euler predictor of `ẑ2` and `θ̂`. It is second order, like
//!     the interpolation, so the discrete observer's error against the continuous one
//!     is the same: within 5 % of RK4's at `h` = 4 ms and below it at 1–2 ms (tested),
//!     with one evaluation of the nonlinear terms at each end of the step instead of four
//!     serial ones. It changes the rig's reproduced numbers in their third digit
//!     (within the discretisation's own error; no verdict), which is why it is not yet
//!     the default.
//!
//! ### The single step
//!
//! The common case of the exponential step — one substep, no reversal handling, the
//! previous sample accepted — has its own path, built for latency (issue 9; measured in
//! `docs/performance.md`). It computes the same step with:
//!
//! * the flow's two rows written by columns, `x_i = Σ_j C_s[j][i] y_j` over
//!   `y = (v̂, ẑ1, u, v0, v1, n0, n1, v0 − v_d0, v1 − v_d1)`, one table `C_s` per mode
//!   computed at construction (the mode terms `s k1 G` are the last two columns; the
//!   predictor's are zero), so the mode costs no branch;
//! * `θ̂` carried from the last sample as it is, instead of recomputed from `φ̂` by (25)
//!   and back (`φ̂` is still stored, `θ̂ − (Jγ/2) v² ẑ2`), which also saves the
//!   cancellation of the two large terms of (25);
//! * (29) and the trapezoid of `θ̂` regrouped as
//!   `ẑ2₁ = (ẑ2₀ − (dt/2) v0 ẑ1₀) − ((dt/2) v1) ẑ1₁` and
//!   `θ̂₁ = (θ̂₀ + (dt/2) dθ̂₀) + ((dt/2) v1) ẑ2₁ (2 (Jγ/2) v̇ − γ (ẑ1₁ + u))`, so that
//!   `ẑ1₁`, the last value of the step to be ready, passes through few operations;
//! * the general path's checks in one branch: the results' sum must be finite (a
//!   non-finite input makes the command non-finite), and, if the plausibility check
//!   bounds anything, the range and rate comparisons. A sample that fails any of them is
//!   handed to the general path unchanged, which refuses it exactly as before.
//!
//! The regrouping changes results at rounding level only: against the general path,
//! sample by sample through injected faults, within 1.5 machine epsilons of the size of
//! each quantity (tested in f32 and f64).
//!
//! The linear interpolation of a smooth velocity has an `O(h²)` error, so the discrete
//! observer follows the continuous observer driven by the same signals to `O(h²)` with
//! either integrator (tested). In closed loop the command itself is held, a half-sample
//! delay that any sampled controller has, so the sampled loop differs from the
//! continuous-time loop by `O(h)` (tested in the simulator), unless the command is led.
//!
//! The velocity interpolation also means `φ̂` integrates (30) with the acceleration of the
//! interpolant; (25) is then evaluated with the sampled `v_k`, which keeps `θ̂` consistent
//! with (19) to the same order.
//!
//! ### The command lead
//!
//! The command of sample `k` acts over `[t_k, t_{k+1}]`; computed from the states at
//! `t_k`, it is half a sample late on average, and on the converged Section III loop that
//! leaves the sampled loop's tracking error 11 times the continuous loop's (RMS over the
//! last second of 40 s: 8.2e-4 against 7.3e-5 rad/s). [`AecConfig::with_command_lead`]
//! evaluates the two terms that move within the interval a lead `ℓ` ahead, `ℓ = h/2`
//! centring them on it, as the AFC does with its phase:
//!
//! ```text
//! u_k = J (a_d,k + ℓ (a_d,k − a_d,k−1)/h) − k_v (v_k − v_d,k) − s (ẑ1 + ℓ v_k θ̂ ẑ2)
//! ```
//!
//! the disturbance estimate along the internal model (6) (`dz1/dt = v ω² z2`) and the
//! reference acceleration by its last difference. On the same loop the error is then
//! within 6 % of the continuous loop's (7.7e-5 rad/s; tested in the simulator). The
//! observer integrates the command actually held, so (27)–(30) and Theorem 1 are
//! untouched: the lead changes only which command the plant receives, by `O(h)`.
//!
//! ## Bad measurements and bounded adaptation
//!
//! A sample is refused ([`crate::fault`]) when the reference is not finite, or the
//! measured velocity fails the configuration's [`Plausibility`] check (by default only
//! NaN and ±∞; [`AecConfig::with_plausibility`] adds a speed range and an acceleration
//! bound), or the new states would not be finite: the last command is held, the states
//! stay as they were, [`AecState::fault`] counts it. The next accepted sample integrates
//! the observer over the whole time since the last accepted one (the command really was
//! held over it; the velocity is interpolated linearly across the gap), up to
//! [`MAX_CATCH_UP`] intervals, beyond which the time is skipped; a long fault thus costs
//! a phase error of the internal model of `ω v` times the skipped time, which the
//! observer corrects at the rate of its slow root.
//!
//! [`AecConfig::with_theta_range`] projects `θ̂` onto `[θ_min, θ_max]` at every sample
//! (and resets `φ̂` by (25) so that the two agree). Projection is the standard bounded
//! adaptation of the literature, and it keeps Theorem 1: if `ω² ∈ [θ_min, θ_max]`, the
//! projected estimate is never farther from `ω²` than the unprojected one
//! (`|Proj(θ̂) − ω²| ≤ |θ̂ − ω²|`, the interval being convex), so the `γ⁻¹ θ̃²` term of `V`
//! can only fall at a projection and `dV/dt ≤ 0` holds between them; if `ω²` is outside
//! the interval the guarantee is lost (θ̂ sticks at the bound). `θ = ω² ≥ 0` always, so
//! `θ_min = 0` is safe; `θ_max` is the largest number of disturbance cycles per radian,
//! squared, that the machine can have. Without it, an accepted glitch drives `θ̂` where
//! the adaptation never brings it back (issue 11: `θ̂ = 72.6` for 0.04 after a
//! +200 rad/s sample).
//!
//! ### Stable range of the discretisation
//!
//! The fastest root of the (v̂, ẑ1) pair, of modulus `ρ = max(|λ|)` from the polynomial
//! above, must lie in RK4's stability region: [`AecConfig::new`] refuses
//! `ρ h / substeps > 2.5` (the region reaches −2.785 on the real axis). (The exponential
//! step integrates that pair exactly and would not need the bound; it is kept, so that
//! the choice of integrator never changes which configurations are accepted.) For accuracy the
//! internal model's oscillation per substep, `ω |v| h / substeps`, should also stay well
//! below 1; that depends on the unknown `ω` and is the user's to check (at the paper's
//! `ω = 0.2`, `|v| ≤ 20` rad/s, `h = 1` ms it is 0.004).
//!
//! ## Initialisation
//!
//! The paper gives no initial conditions. The first call to `update` sets `v̂` to the
//! measured velocity (so the observer starts without a velocity error) and converts the
//! initial `θ̂` of [`AecState`] into `φ̂` with that velocity; the first command is then
//! computed without integrating anything (see `docs/errata.md#aec-5`).
//!
//! ## Velocity reversals on plants whose disturbance follows the sign of the velocity
//!
//! On the paper's rig the eccentricity acts through friction, so its amplitude follows
//! the friction level: `Λ ≈ k_S (R − r)/2 · (F_N/n) μ0 sign(v)` (41). At a velocity
//! reversal `z1` and `z2` change sign within the bristles' pre-sliding motion, which
//! the internal model (6)–(7) cannot do; the paper names these zero crossings "the only
//! conceptual problem". After each reversal the observer re-learns (at the rate of its
//! slow root, ≈ `k1/k0`), and while `ẑ1` is wrong the adaptation (30) drives `θ̂` away
//! from `ω²`; with frequent reversals this accumulates until `θ̂` bursts (measured on the
//! simulated rig; see the reproduce report).
//!
//! [`AecConfig::with_reversal_handling`] switches on, for such plants, either or both of:
//!
//! * **freeze**: while the measured speed is below [`ReversalHandling::speed`] at either
//!   end of a sample interval, `θ̂` is held (the observer's `v̂, ẑ1, ẑ2` keep running with
//!   the held `θ̂`, and `φ̂` is reset to `θ̂ − (Jγ/2) v² ẑ2` so that (25) returns it);
//! * **flip**: when the measured velocity leaves the band `±speed` on the other side from
//!   where it entered it, `ẑ1` and `ẑ2` change sign (as `z1`, `z2` do by (41)), with
//!   `θ̂` kept. The band is a hysteresis: quantisation noise around zero cannot toggle it.
//!
//! Both are off by default: on the rigid plant (1)–(2), where `Λ` does not depend on
//! `v`, the theory needs neither, and flipping would be wrong there.
//!
//! ## Friction feedforward
//!
//! On a plant with friction the paper adds a feedforward `F̂` to (26) (eq. (42)). Add it
//! outside this compensator: the observer must see the command *without* `F̂`, which is
//! the torque left to accelerate the inertia once friction is cancelled, and that is
//! precisely the command this type returns and integrates.
//! [`crate::friction::FrictionCompensated`] composes the two that way.

use crate::compensator::{Compensator, Signal, Split, Trigger, VelocityInput};
use crate::fault::{FAULT_SIGNALS, FaultKind, FaultState, Plausibility, all_finite};
use crate::validate::{non_negative, positive};
use crate::{ConfigError, Float, Measurement, Mode, Setpoint};

/// Physical parameters of an [`AecConfig`], in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AecParams<T> {
    /// Model inertia `J` (kg m²), used in the feedforward, the observer and the adaptation.
    pub inertia: T,
    /// Velocity feedback gain `k_v` (N m s/rad). The paper's simulation: `J · 40`.
    pub kv: T,
    /// Observer velocity-error injection `k0` (N m s/rad). Paper: 1.
    pub k0: T,
    /// Observer disturbance-error injection `k1` (N m/rad). Paper: 5.
    pub k1: T,
    /// Adaptation gain `γ` (1/(N² m² rad)). Paper: 5 in simulation, 2 on the rig.
    pub gamma: T,
    /// Sample period `h` (s). Paper's rig: 1 ms.
    pub sample_time: T,
    /// RK4 steps per sample for the observer (1 is enough at the paper's values).
    pub substeps: u32,
}

impl<T: Float> AecParams<T> {
    /// The values of the paper's Section III simulation: `J = 0.0022`, `k_v = J·40`,
    /// `k0 = 1`, `k1 = 5`, `γ = 5`, sampled at 1 ms with one RK4 step a sample.
    pub fn paper_simulation() -> Self {
        let inertia = T::of(0.0022);
        Self {
            inertia,
            kv: inertia * T::of(40.0),
            k0: T::one(),
            k1: T::of(5.0),
            gamma: T::of(5.0),
            sample_time: T::of(1e-3),
            substeps: 1,
        }
    }
}

/// What the compensator does at velocity reversals (see the module docs); off unless
/// set with [`AecConfig::with_reversal_handling`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReversalHandling<T> {
    /// Half-width of the reversal band of the measured velocity (rad/s), positive.
    pub speed: T,
    /// Hold `θ̂` while the speed is inside the band.
    pub freeze: bool,
    /// Change the sign of `ẑ1` and `ẑ2` when the velocity crosses the band.
    pub flip: bool,
}

/// A validated, immutable AEC configuration. Build it with [`AecConfig::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AecConfig<T> {
    params: AecParams<T>,
    /// `Jγ/2`, the coefficient of the change of coordinates (25).
    c: T,
    /// Substep length `h / substeps`.
    dt: T,
    /// Optional handling of velocity reversals.
    reversal: Option<ReversalHandling<T>>,
    /// The discretisation of the observer.
    integrator: Integrator,
    /// The exact flow of the linear `(v̂, ẑ1)` pair over one substep.
    linear: LinearFlow<T>,
    /// The check of the measured velocity.
    plausibility: Plausibility<T>,
    /// The projection interval of `θ̂`, `[θ_min, θ_max]`.
    theta_range: (T, T),
    /// Lead `ℓ` (s) of the disturbance estimate in the command (item A3).
    command_lead: T,
    /// Whether the configuration allows the single-step path of [`AecConfig::sample`]:
    /// the exponential step with one substep and no reversal handling.
    plain: bool,
    /// Whether the plausibility check bounds the range or the rate (else it refuses only
    /// non-finite values).
    bounded: bool,
}

/// How the observer (27)–(30) is integrated over a sample interval (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// The classical fourth-order Runge–Kutta method on the whole field (4 serial
    /// evaluations of (27)–(30) per substep). The default: every shipped result was
    /// computed with it.
    #[default]
    Rk4,
    /// The linear `(v̂, ẑ1)` pair by its exact flow, `θ̂` and `ẑ2` by the trapezoidal rule
    /// with an Euler predictor: second order like the whole discretisation, as accurate
    /// as RK4 against the continuous observer (tested), at about a third of the
    /// latency (see `docs/performance.md`).
    ExponentialTrapezoid,
}

/// `x(t + dt) = Φ x(t) + G0 f(t) + G1 f(t + dt)`: the exact solution over one substep of
/// `dx/dt = A x + f` for `x = (v̂, ẑ1)`, `A = [[−k0/J, 1/J], [−k1, 0]]` and a forcing `f`
/// linear in time, with `f = ((u + k0 v)/J, k1 v + s k1 (v − v_d) + n)`, `n = v θ̂ ẑ2`,
/// expanded: row `i` of the flow is
/// `Φ_i x + k_i · (u, v0, v1, n0, n1) + s m_i · (v0 − v_d0, v1 − v_d1)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LinearFlow<T> {
    phi: [[T; 2]; 2],
    rows: [[T; 5]; 2],
    mode_rows: [[T; 2]; 2],
    /// The same coefficients by columns, for each mode `s` (0, 1): `columns[s][j][i]`
    /// multiplies the `j`-th of `(v̂, ẑ1, u, v0, v1, n0, n1, v0 − v_d0, v1 − v_d1)` in
    /// row `i` (the last two are `s m_i`).
    columns: Aligned<[[[T; 2]; 9]; 2]>,
    half_dt: T,
    two_c_over_dt: T,
}

/// A value on a 16-byte boundary: an f64 pair of `LinearFlow::columns` is then an
/// aligned operand that SSE2 arithmetic takes from memory, without a separate load.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(16))]
struct Aligned<T>(T);

/// At most this many sample intervals are integrated at once after refused samples; the
/// time of a longer fault beyond them is skipped (see the module docs).
pub const MAX_CATCH_UP: u32 = 8;

/// The estimates of the observer and the sample it last saw.
///
/// Every field is public so that telemetry can read it at every sample. Changing
/// [`AecState::mode`] between samples switches predictor and compensator; nothing else
/// needs to be written by hand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AecState<T> {
    /// Velocity estimate `v̂` (rad/s).
    pub v_hat: T,
    /// Disturbance estimate `ẑ1` (N m): the estimate of `d(x)`.
    pub z1_hat: T,
    /// Quadrature estimate `ẑ2` (N m), estimating `−(Λ/ω) sin(ωx + Φ)`.
    pub z2_hat: T,
    /// Adaptation state `φ̂ = θ̂ − (Jγ/2) v² ẑ2` (25).
    pub phi_hat: T,
    /// Frequency estimate `θ̂` (dimensionless), estimating `ω²`; updated at every sample.
    pub theta_hat: T,
    /// Operation mode used for the *next* command.
    pub mode: Mode,
    /// False until the first sample has been seen (see the module docs on initialisation).
    pub primed: bool,
    /// Measured velocity at the last sample (rad/s).
    pub last_velocity: T,
    /// Reference velocity at the last sample (rad/s).
    pub last_reference: T,
    /// Reference acceleration at the last sample (rad/s²), for the command lead.
    pub last_acceleration: T,
    /// Command returned at the last sample (N m), held until this sample.
    pub last_command: T,
    /// Mode the last command was computed in.
    pub last_mode: Mode,
    /// Direction of motion with the hysteresis of [`ReversalHandling::speed`]: +1, −1, or
    /// 0 before the speed first left the band (kept at the sign of the last nonzero
    /// velocity when no reversal handling is configured).
    pub direction: T,
    /// Whether `θ̂` was held over the last interval ([`ReversalHandling::freeze`]).
    pub adaptation_frozen: bool,
    /// Whether `θ̂` was projected onto [`AecConfig::theta_range`] at the last sample.
    pub theta_projected: bool,
    /// Refused samples (see [`crate::fault`]).
    pub fault: FaultState<T>,
}

impl<T: Float> AecState<T> {
    /// A state with the initial frequency estimate `θ̂(0) = theta_hat` and no disturbance
    /// estimate, in predictor mode.
    pub fn new(theta_hat: T) -> Self {
        Self::with_estimates(theta_hat, T::zero(), T::zero())
    }

    /// A state with initial estimates `θ̂(0)`, `ẑ1(0)`, `ẑ2(0)`, in predictor mode.
    pub fn with_estimates(theta_hat: T, z1_hat: T, z2_hat: T) -> Self {
        Self {
            v_hat: T::zero(),
            z1_hat,
            z2_hat,
            phi_hat: T::zero(),
            theta_hat,
            mode: Mode::Predictor,
            primed: false,
            last_velocity: T::zero(),
            last_reference: T::zero(),
            last_acceleration: T::zero(),
            last_command: T::zero(),
            last_mode: Mode::Predictor,
            direction: T::zero(),
            adaptation_frozen: false,
            theta_projected: false,
            fault: FaultState::new(),
        }
    }

    /// The disturbance estimate `ẑ1` (N m).
    pub fn disturbance_estimate(&self) -> T {
        self.z1_hat
    }
}

/// The AEC's telemetry, in the order [`Compensator::telemetry`] reports it.
pub const AEC_SIGNALS: [Signal; 7] = [
    Signal::new("disturbance_estimate", "N m", "estimate ẑ1"),
    Signal::new("theta_hat", "-", "estimate θ̂ of ω²"),
    Signal::new("z2_hat", "N m", "estimate ẑ2"),
    Signal::new("v_hat", "rad/s", "estimate v̂"),
    Signal::new("s", "-", "mode s"),
    FAULT_SIGNALS[0],
    FAULT_SIGNALS[1],
];

impl<T: Float> Default for AecState<T> {
    fn default() -> Self {
        Self::new(T::zero())
    }
}

/// The continuously evolving part of the observer, `(v̂, ẑ1, ẑ2, φ̂)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ObserverStates<T> {
    /// `v̂` (rad/s).
    pub v_hat: T,
    /// `ẑ1` (N m).
    pub z1_hat: T,
    /// `ẑ2` (N m).
    pub z2_hat: T,
    /// `φ̂` (dimensionless).
    pub phi_hat: T,
}

impl<T: Float> ObserverStates<T> {
    fn axpy(self, a: T, d: Self) -> Self {
        Self {
            v_hat: self.v_hat + a * d.v_hat,
            z1_hat: self.z1_hat + a * d.z1_hat,
            z2_hat: self.z2_hat + a * d.z2_hat,
            phi_hat: self.phi_hat + a * d.phi_hat,
        }
    }
}

/// The signals that drive the observer at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ObserverInput<T> {
    /// Shaft velocity `v` (rad/s).
    pub velocity: T,
    /// Command `u` acting on the model `J dv/dt = u + d` (N m).
    pub command: T,
    /// Reference velocity `v_d` (rad/s).
    pub reference: T,
    /// The selector `s` (0 or 1).
    pub s: T,
}

impl<T: Float> AecConfig<T> {
    /// Validates the parameters.
    ///
    /// Every gain, the inertia and the sample time must be finite and positive; `substeps`
    /// must be between 1 and 1000; and the observer's fastest root must lie in RK4's
    /// stability region (see the module docs), else the offending field is named in a
    /// [`ConfigError`].
    pub fn new(params: AecParams<T>) -> Result<Self, ConfigError> {
        let inertia = positive("inertia", params.inertia)?;
        positive("kv", params.kv)?;
        let k0 = positive("k0", params.k0)?;
        let k1 = positive("k1", params.k1)?;
        let gamma = positive("gamma", params.gamma)?;
        let h = positive("sample_time", params.sample_time)?;
        if params.substeps == 0 || params.substeps > 1000 {
            return Err(ConfigError::OutOfRange {
                field: "substeps",
                reason: "must be between 1 and 1000",
            });
        }
        let dt = h / T::of(f64::from(params.substeps));
        let rho = observer_spectral_radius(inertia, k0, k1);
        if rho.is_nan() || rho * dt > T::of(2.5) {
            return Err(ConfigError::OutOfRange {
                field: "k0",
                reason: "the observer's fastest root times sample_time/substeps exceeds 2.5, \
                         outside RK4's stability region: raise substeps or lower k0/inertia",
            });
        }
        Ok(Self {
            params,
            c: inertia * gamma / T::of(2.0),
            dt,
            reversal: None,
            integrator: Integrator::default(),
            linear: LinearFlow::new(
                inertia.as_f64(),
                k0.as_f64(),
                k1.as_f64(),
                gamma.as_f64(),
                dt.as_f64(),
            ),
            plausibility: Plausibility::finite_only(),
            theta_range: (T::neg_infinity(), T::infinity()),
            command_lead: T::zero(),
            plain: false,
            bounded: false,
        }
        .refreshed())
    }

    /// This configuration with `plain` and `bounded` recomputed from the fields they
    /// depend on.
    fn refreshed(self) -> Self {
        let plain = self.integrator == Integrator::ExponentialTrapezoid
            && self.params.substeps == 1
            && self.reversal.is_none();
        let bounded = self.plausibility.is_bounded();
        Self {
            plain,
            bounded,
            ..self
        }
    }

    /// This configuration with the observer integrated by `integrator`.
    pub fn with_integrator(self, integrator: Integrator) -> Self {
        Self { integrator, ..self }.refreshed()
    }

    /// The observer's discretisation.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// This configuration with the measured velocity checked by `plausibility` (range in
    /// rad/s, rate in rad/s²; see [`crate::fault`] and the module docs).
    pub fn with_plausibility(self, plausibility: Plausibility<T>) -> Self {
        Self {
            plausibility,
            ..self
        }
        .refreshed()
    }

    /// The plausibility check of the measured velocity.
    pub fn plausibility(&self) -> &Plausibility<T> {
        &self.plausibility
    }

    /// This configuration with `θ̂` projected onto `[min, max]` at every sample (see the
    /// module docs). `min < max`, neither NaN (infinite bounds allowed); else a
    /// [`ConfigError`] on `theta_range`.
    pub fn with_theta_range(self, min: T, max: T) -> Result<Self, ConfigError> {
        if min.is_nan() || max.is_nan() {
            return Err(ConfigError::NotFinite {
                field: "theta_range",
            });
        }
        if min >= max {
            return Err(ConfigError::OutOfRange {
                field: "theta_range",
                reason: "the lower bound must be below the upper bound",
            });
        }
        Ok(Self {
            theta_range: (min, max),
            ..self
        })
    }

    /// The projection interval of `θ̂` (`(−∞, ∞)` unless set).
    pub fn theta_range(&self) -> (T, T) {
        self.theta_range
    }

    /// This configuration with the disturbance estimate in the command led by `lead`
    /// seconds (`h/2` centres the held command on its interval; see the module docs).
    /// At least 0 and finite, else a [`ConfigError`] on `command_lead`.
    pub fn with_command_lead(self, lead: T) -> Result<Self, ConfigError> {
        let command_lead = non_negative("command_lead", lead)?;
        Ok(Self {
            command_lead,
            ..self
        })
    }

    /// The lead of the disturbance estimate in the command (s); 0 unless set.
    pub fn command_lead(&self) -> T {
        self.command_lead
    }

    /// This configuration with the reversal handling `reversal` (see the module docs).
    /// `speed` must be finite and positive (the error names `reversal_speed`).
    pub fn with_reversal_handling(
        self,
        reversal: ReversalHandling<T>,
    ) -> Result<Self, ConfigError> {
        positive("reversal_speed", reversal.speed)?;
        Ok(Self {
            reversal: Some(reversal),
            ..self
        }
        .refreshed())
    }

    /// The reversal handling, if any.
    pub fn reversal_handling(&self) -> Option<&ReversalHandling<T>> {
        self.reversal.as_ref()
    }

    /// The validated parameters.
    pub fn params(&self) -> &AecParams<T> {
        &self.params
    }

    /// `θ̂` from the adaptation state, eq. (25): `θ̂ = φ̂ + (Jγ/2) v² ẑ2`.
    pub fn theta_hat(&self, phi_hat: T, z2_hat: T, velocity: T) -> T {
        phi_hat + self.c * velocity * velocity * z2_hat
    }

    /// The continuous-time right-hand side of the observer, eqs. (27)–(30).
    ///
    /// Exposed so that a reference solution, a Lyapunov check or a different integrator
    /// can use exactly the vector field that [`Compensator::update`] integrates.
    pub fn derivatives(
        &self,
        q: &ObserverStates<T>,
        input: &ObserverInput<T>,
    ) -> ObserverStates<T> {
        self.field(q, input, None)
    }

    /// Eqs. (27)–(30); with `held = Some(θ)`, (28) uses `θ̂ = θ` and `φ̂` is not moved.
    fn field(
        &self,
        q: &ObserverStates<T>,
        input: &ObserverInput<T>,
        held: Option<T>,
    ) -> ObserverStates<T> {
        let AecParams {
            inertia,
            k0,
            k1,
            gamma,
            ..
        } = self.params;
        let v = input.velocity;
        let u = input.command;
        let theta_hat = held.unwrap_or_else(|| self.theta_hat(q.phi_hat, q.z2_hat, v));
        let half = T::of(0.5);
        ObserverStates {
            v_hat: (u + q.z1_hat - k0 * (q.v_hat - v)) / inertia,
            z1_hat: v * theta_hat * q.z2_hat
                - k1 * (q.v_hat - v)
                - input.s * k1 * (input.reference - v),
            z2_hat: -v * q.z1_hat,
            phi_hat: match held {
                Some(_) => T::zero(),
                None => {
                    -gamma * v * (q.z2_hat * (q.z1_hat + u) - half * inertia * v * v * q.z1_hat)
                }
            },
        }
    }

    /// One sample (see [`Compensator::update`]): checks the sample, integrates the
    /// observer over the interval since the last accepted sample, then returns the
    /// command (26) for the next one; a refused sample holds the last command.
    ///
    /// A plain configuration, one interval after an accepted sample, takes
    /// [`AecConfig::single_step`]; anything it does not accept takes the general path,
    /// which classifies the fault exactly as before.
    #[inline]
    fn sample(
        &self,
        state: &mut AecState<T>,
        setpoint: &Setpoint<T>,
        measurement: &Measurement<T>,
    ) -> T {
        if self.plain
            && state.primed
            && state.fault.primed
            && state.fault.consecutive == 0
            && let Some(u) = self.single_step(state, setpoint, measurement)
        {
            return u;
        }
        self.sample_general(state, setpoint, measurement)
    }

    /// The sample of a plain configuration (see `plain`) one interval after an accepted
    /// sample: the same step as [`AecConfig::exponential_trapezoid`] with `θ̂` carried
    /// itself rather than through `φ̂` (see the module docs), every input and result
    /// checked by one branch. `None`, with the state untouched, when any check fails.
    #[inline]
    fn single_step(
        &self,
        state: &mut AecState<T>,
        setpoint: &Setpoint<T>,
        measurement: &Measurement<T>,
    ) -> Option<T> {
        let flow = &self.linear;
        let p = &self.params;
        let (h, dt, half_dt, c, gamma) = (p.sample_time, self.dt, flow.half_dt, self.c, p.gamma);
        let (w0, w1) = (state.last_velocity, measurement.velocity);
        let (r0, r1) = (state.last_reference, setpoint.velocity);
        let (v_hat, z1, z2, th0) = (state.v_hat, state.z1_hat, state.z2_hat, state.theta_hat);
        let u = state.last_command;
        let slope2 = flow.two_c_over_dt * (w1 - w0);
        let dth0 = w0 * z2 * (slope2 - gamma * (z1 + u));
        let z2p = z2 - dt * w0 * z1;
        let th1 = th0 + dt * dth0;
        let (n0, n1) = (w0 * th0 * z2, w1 * th1 * z2p);
        // The rows of exponential_trapezoid by columns, the mode selecting the table (no
        // branch), the two rows two lanes of the same operations. The tracking errors
        // are formed first: a lane-wise product of a state field would be loaded wider
        // than the field was stored, which stalls the next update (see
        // docs/performance.md).
        let (e0, e1) = (w0 - r0, w1 - r1);
        let col = &flow.columns.0[usize::from(state.last_mode == Mode::Compensator)];
        let row = |i: usize| {
            (col[0][i] * v_hat + col[1][i] * z1 + col[2][i] * u)
                + (col[3][i] * w0 + col[4][i] * w1)
                + (col[7][i] * e0 + col[8][i] * e1)
                + (col[5][i] * n0 + col[6][i] * n1)
        };
        let (v_new, z1_new) = (row(0), row(1));
        // (29) and θ̂ by the trapezoidal rule, regrouped so that ẑ1 at the end of the
        // step, the last value to be ready, passes through few operations.
        let hw1 = half_dt * w1;
        let z2_new = (z2 - half_dt * w0 * z1) - hw1 * z1_new;
        let mut theta = (th0 + half_dt * dth0) + hw1 * z2_new * (slope2 - gamma * (z1_new + u));
        let mut phi = theta - c * w1 * w1 * z2_new;
        let (lo, hi) = self.theta_range;
        let projected = theta < lo || theta > hi;
        if projected {
            theta = theta.max(lo).min(hi);
            phi = theta - c * w1 * w1 * z2_new;
        }
        let direction = if w1 > T::zero() {
            T::one()
        } else if w1 < T::zero() {
            -T::one()
        } else {
            state.direction
        };
        let lead = self.command_lead;
        let ad = setpoint.acceleration;
        let (estimate, ad_led) = if lead > T::zero() {
            let jerk = (ad - state.last_acceleration) / h;
            (z1_new + lead * w1 * theta * z2_new, ad + lead * jerk)
        } else {
            (z1_new, ad)
        };
        let u_new = p.inertia * ad_led - p.kv * e1 - state.mode.s::<T>() * estimate;
        // The general path's checks, in one branch. A sum is finite only if every term is
        // (a NaN or an infinity makes it NaN or infinite), and `0 · sum` is then 0 (see
        // `all_finite`); a finite sum that overflows only sends the sample to the general
        // path. The inputs need no term of their own: a non-finite `v`, `v_d` or `a_d`
        // makes the command non-finite (nothing between them and it divides by them, and
        // a product of ∞ and 0 is NaN).
        // The range and rate comparisons are false for a NaN; an unbounded check refuses
        // nothing else.
        let sum = ((u_new + v_new) + (z1_new + z2_new)) + (phi + theta);
        let plausible = !self.bounded || {
            let fault = &state.fault;
            let check = self.plausibility.params();
            let allowed = check.max_rate * (fault.elapsed + h);
            w1 >= check.min && w1 <= check.max && (w1 - fault.last_good).abs() <= allowed
        };
        let accepted = T::zero() * sum == T::zero() && plausible;
        if !accepted {
            return None;
        }
        state.v_hat = v_new;
        state.z1_hat = z1_new;
        state.z2_hat = z2_new;
        state.phi_hat = phi;
        state.theta_hat = theta;
        state.adaptation_frozen = false;
        state.theta_projected = projected;
        state.direction = direction;
        state.last_velocity = w1;
        state.last_reference = r1;
        state.last_acceleration = ad;
        state.last_command = u_new;
        state.last_mode = state.mode;
        state.fault.accept(w1);
        Some(u_new)
    }

    /// [`AecConfig::sample`] for every configuration and state: the reference for
    /// [`AecConfig::single_step`]. Not inlined: it would make every call save the
    /// registers that only this path needs.
    #[inline(never)]
    fn sample_general(
        &self,
        state: &mut AecState<T>,
        setpoint: &Setpoint<T>,
        measurement: &Measurement<T>,
    ) -> T {
        let h = self.params.sample_time;
        let v = measurement.velocity;
        let vd = setpoint.velocity;
        let refused = if !all_finite([vd, setpoint.acceleration]) {
            Some(FaultKind::NotFinite)
        } else {
            self.plausibility.check(&state.fault, v, h)
        };
        if let Some(kind) = refused {
            state.fault.reject(kind, h);
            return state.last_command;
        }
        let c = self.c;
        let band = self.reversal.map_or(T::zero(), |r| r.speed);
        let mut held = None;
        let mut frozen = state.adaptation_frozen;
        let mut q = if state.primed {
            let freeze = self.reversal.is_some_and(|r| r.freeze)
                && (v.abs() < band || state.last_velocity.abs() < band);
            held = freeze.then_some(state.theta_hat);
            frozen = freeze;
            let intervals = state.fault.consecutive.saturating_add(1).min(MAX_CATCH_UP);
            let mut q = self.integrate(state, v, vd, held, intervals);
            if let Some(theta) = held {
                q.phi_hat = theta - c * v * v * q.z2_hat;
            }
            q
        } else {
            ObserverStates {
                v_hat: v,
                z1_hat: state.z1_hat,
                z2_hat: state.z2_hat,
                phi_hat: state.theta_hat - c * v * v * state.z2_hat,
            }
        };
        // (25); a held θ̂ is kept exactly, not recomputed through φ̂.
        let mut theta = held.unwrap_or_else(|| self.theta_hat(q.phi_hat, q.z2_hat, v));
        // Projection onto [θ_min, θ_max] (see the module docs).
        let (lo, hi) = self.theta_range;
        let projected = theta < lo || theta > hi;
        if projected {
            theta = theta.max(lo).min(hi);
            q.phi_hat = theta - c * v * v * q.z2_hat;
        }
        let direction = if v > band {
            T::one()
        } else if v < -band {
            -T::one()
        } else {
            state.direction
        };
        let reversed = state.direction != T::zero() && direction != state.direction;
        if reversed && self.reversal.is_some_and(|r| r.flip) {
            q.z1_hat = -q.z1_hat;
            q.z2_hat = -q.z2_hat;
            q.phi_hat = theta - c * v * v * q.z2_hat;
        }
        let s: T = state.mode.s();
        let p = &self.params;
        // With a lead ℓ, the estimate and the feedforward a lead ahead: the estimate by
        // the internal model (6), dẑ1/dt ≈ v θ̂ ẑ2, the reference acceleration by its
        // last difference.
        let lead = self.command_lead;
        let ad = setpoint.acceleration;
        let (estimate, ad) = if lead > T::zero() {
            let jerk = if state.primed {
                (ad - state.last_acceleration) / h
            } else {
                T::zero()
            };
            (q.z1_hat + lead * v * theta * q.z2_hat, ad + lead * jerk)
        } else {
            (q.z1_hat, ad)
        };
        let u = p.inertia * ad - p.kv * (v - vd) - s * estimate;
        if !all_finite([q.v_hat, q.z1_hat, q.z2_hat, q.phi_hat, theta, u]) {
            state.fault.reject(FaultKind::Result, h);
            return state.last_command;
        }
        state.v_hat = q.v_hat;
        state.z1_hat = q.z1_hat;
        state.z2_hat = q.z2_hat;
        state.phi_hat = q.phi_hat;
        state.theta_hat = theta;
        state.primed = true;
        state.adaptation_frozen = frozen;
        state.theta_projected = projected;
        state.direction = direction;
        state.last_velocity = v;
        state.last_reference = vd;
        state.last_acceleration = setpoint.acceleration;
        state.last_command = u;
        state.last_mode = state.mode;
        state.fault.accept(v);
        u
    }

    /// The observer integrated from the last accepted sample to this one, `intervals`
    /// sample periods, with the held command and linearly interpolated signals.
    fn integrate(
        &self,
        state: &AecState<T>,
        v1: T,
        vd1: T,
        held: Option<T>,
        intervals: u32,
    ) -> ObserverStates<T> {
        let q = ObserverStates {
            v_hat: state.v_hat,
            z1_hat: state.z1_hat,
            z2_hat: state.z2_hat,
            phi_hat: state.phi_hat,
        };
        let (v0, vd0) = (state.last_velocity, state.last_reference);
        let u = state.last_command;
        let compensating = state.last_mode == Mode::Compensator;
        let s: T = state.last_mode.s();
        match self.integrator {
            Integrator::ExponentialTrapezoid if intervals == 1 && self.params.substeps == 1 => {
                self.exponential_trapezoid(q, [v0, v1], [vd0, vd1], u, compensating, held)
            }
            Integrator::ExponentialTrapezoid => {
                let m = self.params.substeps * intervals;
                let inv_m = T::one() / T::of(f64::from(m));
                let (dv, dvd) = ((v1 - v0) * inv_m, (vd1 - vd0) * inv_m);
                let mut q = q;
                let (mut w, mut r) = (v0, vd0);
                for j in 1..=m {
                    let (w1, r1) = if j == m {
                        (v1, vd1)
                    } else {
                        let f = T::of(f64::from(j));
                        (v0 + dv * f, vd0 + dvd * f)
                    };
                    q = self.exponential_trapezoid(q, [w, w1], [r, r1], u, compensating, held);
                    (w, r) = (w1, r1);
                }
                q
            }
            Integrator::Rk4 => self.rk4(q, [v0, v1], [vd0, vd1], u, s, held, intervals),
        }
    }

    /// One substep of the default discretisation (see the module docs) from `q` at the
    /// velocities `w = [w0, w1]` and references `r` at its two ends.
    #[inline]
    fn exponential_trapezoid(
        &self,
        q: ObserverStates<T>,
        w: [T; 2],
        r: [T; 2],
        u: T,
        compensating: bool,
        held: Option<T>,
    ) -> ObserverStates<T> {
        let flow = &self.linear;
        let (dt, half_dt, c, gamma) = (self.dt, flow.half_dt, self.c, self.params.gamma);
        let [w0, w1] = w;
        let ObserverStates {
            v_hat,
            z1_hat: z1,
            z2_hat: z2,
            phi_hat: phi,
        } = q;
        // θ̂ = φ̂ + c v² ẑ2 moves slowly: along the interpolated velocity (slope
        // w' = (w1 − w0)/dt) and with dẑ2/dt = −v ẑ1, (25) and (30) give
        // dθ̂/dt = −γ v ẑ2 (ẑ1 + u) + 2 c v w' ẑ2, free of the v³ terms that make φ̂ fast.
        let slope2 = flow.two_c_over_dt * (w1 - w0);
        let theta_rate = |w: T, z1: T, z2: T| w * z2 * (slope2 - gamma * (z1 + u));
        let (th0, dth0) = match held {
            Some(theta) => (theta, T::zero()),
            None => (phi + c * w0 * w0 * z2, theta_rate(w0, z1, z2)),
        };
        // Euler predictor of ẑ2 and θ̂ at the end, for the coupling term v θ̂ ẑ2 of (28).
        let z2p = z2 - dt * w0 * z1;
        let th1 = th0 + dt * dth0;
        let (n0, n1) = (w0 * th0 * z2, w1 * th1 * z2p);
        // The exact flow of the linear pair, its forcing expanded (LinearFlow::new).
        let (e0, e1) = (w0 - r[0], w1 - r[1]);
        let pair = |i: usize| {
            let k = &flow.rows[i];
            let base = (flow.phi[i][0] * v_hat + flow.phi[i][1] * z1 + k[0] * u)
                + (k[1] * w0 + k[2] * w1)
                + (k[3] * n0 + k[4] * n1);
            if compensating {
                let m = &flow.mode_rows[i];
                base + (m[0] * e0 + m[1] * e1)
            } else {
                base
            }
        };
        let (v_new, z1_new) = (pair(0), pair(1));
        // (29) and θ̂ by the trapezoidal rule; φ̂ back from θ̂ by (25).
        let z2_new = z2 - half_dt * (w0 * z1 + w1 * z1_new);
        let phi_new = match held {
            Some(_) => phi,
            None => {
                let theta = th0 + half_dt * (dth0 + theta_rate(w1, z1_new, z2_new));
                theta - c * w1 * w1 * z2_new
            }
        };
        ObserverStates {
            v_hat: v_new,
            z1_hat: z1_new,
            z2_hat: z2_new,
            phi_hat: phi_new,
        }
    }

    /// RK4 over the span with the held command and linearly interpolated signals.
    #[allow(clippy::too_many_arguments)]
    fn rk4(
        &self,
        mut q: ObserverStates<T>,
        w: [T; 2],
        r: [T; 2],
        u: T,
        s: T,
        held: Option<T>,
        intervals: u32,
    ) -> ObserverStates<T> {
        let [v0, v1] = w;
        let [vd0, vd1] = r;
        let m = self.params.substeps * intervals;
        let inv_m = T::one() / T::of(f64::from(m));
        let half = T::of(0.5);
        let input_at = |fraction: T| ObserverInput {
            velocity: v0 + (v1 - v0) * fraction,
            command: u,
            reference: vd0 + (vd1 - vd0) * fraction,
            s,
        };
        let dt = self.dt;
        for j in 0..m {
            let f0 = T::of(f64::from(j)) * inv_m;
            let fm = f0 + half * inv_m;
            let f1 = f0 + inv_m;
            let (a, mid, b) = (input_at(f0), input_at(fm), input_at(f1));
            let k1 = self.field(&q, &a, held);
            let k2 = self.field(&q.axpy(half * dt, k1), &mid, held);
            let k3 = self.field(&q.axpy(half * dt, k2), &mid, held);
            let k4 = self.field(&q.axpy(dt, k3), &b, held);
            let sixth = dt / T::of(6.0);
            q = q
                .axpy(sixth, k1)
                .axpy(T::of(2.0) * sixth, k2)
                .axpy(T::of(2.0) * sixth, k3)
                .axpy(sixth, k4);
        }
        q
    }
}

impl<T: Float> LinearFlow<T> {
    /// `Φ`, `G0`, `G1` over `dt`, computed in f64 from the matrix exponential of the
    /// augmented system `d/dt (x, p, q) = (A x + p, q, 0)`, whose flow over `dt` is
    /// `[[Φ, Γ0, Γq], [0, I, dt I], [0, 0, I]]`; then `G1 = Γq/dt`, `G0 = Γ0 − G1`, and
    /// the forcing expanded into the rows.
    fn new(inertia: f64, k0: f64, k1: f64, gamma: f64, dt: f64) -> Self {
        let mut e = [[0.0f64; 6]; 6];
        e[0][0] = -k0 / inertia;
        e[0][1] = 1.0 / inertia;
        e[1][0] = -k1;
        for i in 0..2 {
            e[i][2 + i] = 1.0;
            e[2 + i][4 + i] = 1.0;
        }
        for row in &mut e {
            for x in row.iter_mut() {
                *x *= dt;
            }
        }
        let x = expm(&e);
        let mut rows = [[T::zero(); 5]; 2];
        let mut mode_rows = [[T::zero(); 2]; 2];
        let mut phi = [[T::zero(); 2]; 2];
        for i in 0..2 {
            phi[i] = [T::of(x[i][0]), T::of(x[i][1])];
            let g1 = [x[i][4] / dt, x[i][5] / dt];
            let g0 = [x[i][2] - g1[0], x[i][3] - g1[1]];
            rows[i] = [
                (g0[0] + g1[0]) / inertia,
                g0[0] * k0 / inertia + g0[1] * k1,
                g1[0] * k0 / inertia + g1[1] * k1,
                g0[1],
                g1[1],
            ]
            .map(T::of);
            mode_rows[i] = [k1 * g0[1], k1 * g1[1]].map(T::of);
        }
        let mut columns = [[[T::zero(); 2]; 9]; 2];
        for (s, table) in columns.iter_mut().enumerate() {
            let s = s as f64;
            for i in 0..2 {
                let g1 = [x[i][4] / dt, x[i][5] / dt];
                let g0 = [x[i][2] - g1[0], x[i][3] - g1[1]];
                let all = [
                    x[i][0],
                    x[i][1],
                    (g0[0] + g1[0]) / inertia,
                    g0[0] * k0 / inertia + g0[1] * k1,
                    g1[0] * k0 / inertia + g1[1] * k1,
                    g0[1],
                    g1[1],
                    s * k1 * g0[1],
                    s * k1 * g1[1],
                ];
                for (column, value) in table.iter_mut().zip(all) {
                    column[i] = T::of(value);
                }
            }
        }
        Self {
            phi,
            rows,
            mode_rows,
            columns: Aligned(columns),
            half_dt: T::of(0.5 * dt),
            two_c_over_dt: T::of(inertia * gamma / dt),
        }
    }
}

/// The matrix exponential of a 6×6 matrix by scaling and squaring of its Taylor series
/// (the argument is scaled until its infinity norm is below 1/2; 20 terms then leave a
/// truncation error below 1e-25 relative).
#[allow(clippy::needless_range_loop)]
fn expm(a: &[[f64; 6]; 6]) -> [[f64; 6]; 6] {
    let norm = a
        .iter()
        .map(|row| row.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let mut squarings = 0;
    let mut scale = 1.0;
    while norm * scale > 0.5 && squarings < 200 {
        scale *= 0.5;
        squarings += 1;
    }
    let mul = |x: &[[f64; 6]; 6], y: &[[f64; 6]; 6]| {
        let mut z = [[0.0f64; 6]; 6];
        for i in 0..6 {
            for j in 0..6 {
                z[i][j] = (0..6).map(|k| x[i][k] * y[k][j]).sum();
            }
        }
        z
    };
    let mut m = *a;
    for row in &mut m {
        for x in row.iter_mut() {
            *x *= scale;
        }
    }
    // Horner: I + M (I + M/2 (I + M/3 (…))).
    let mut acc = [[0.0f64; 6]; 6];
    for k in (1..=20).rev() {
        let mut t = mul(&m, &acc);
        for i in 0..6 {
            for j in 0..6 {
                t[i][j] /= k as f64;
            }
            t[i][i] += 1.0;
        }
        acc = t;
    }
    for _ in 0..squarings {
        acc = mul(&acc, &acc);
    }
    acc
}

/// Largest root modulus of `λ² + (k0/J) λ + k1/J`, the observer's (v̂, ẑ1) pair.
fn observer_spectral_radius<T: Float>(inertia: T, k0: T, k1: T) -> T {
    let a = k0 / inertia;
    let b = k1 / inertia;
    let disc = a * a - T::of(4.0) * b;
    if disc >= T::zero() {
        (a + disc.sqrt()) * T::of(0.5)
    } else {
        b.sqrt()
    }
}

/// An [`AecConfig`] together with its [`AecState`]: the compensator as one object.
pub type Aec<T> = Split<AecConfig<T>, AecState<T>>;

/// The AEC as a velocity-loop compensator: [`Compensator::update`] integrates the observer
/// (27)–(30) over the last interval and returns the command (26); [`Compensator::set_mode`]
/// sets `s` for the next command.
impl<T: Float> Compensator<T> for AecConfig<T> {
    type Input = VelocityInput<T>;
    type State = AecState<T>;

    fn update(&self, state: &mut AecState<T>, input: VelocityInput<T>) -> T {
        self.sample(state, &input.setpoint, &input.measurement)
    }

    fn trigger(&self) -> Trigger<T> {
        Trigger::Period(self.params.sample_time)
    }

    fn set_mode(&self, state: &mut AecState<T>, mode: Mode) {
        state.mode = mode;
    }

    fn telemetry(&self, state: &AecState<T>, sink: &mut dyn FnMut(&Signal, T)) {
        let values = [
            state.z1_hat,
            state.theta_hat,
            state.z2_hat,
            state.v_hat,
            state.mode.s(),
            state.fault.flag(),
            state.fault.count_value(),
        ];
        for (signal, value) in AEC_SIGNALS.iter().zip(values) {
            sink(signal, value);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn config<T: Float>() -> AecConfig<T> {
        AecConfig::new(AecParams::paper_simulation()).unwrap()
    }

    fn setpoint<T: Float>(t: f64) -> Setpoint<T> {
        let w = core::f64::consts::FRAC_PI_2;
        Setpoint {
            velocity: T::of(20.0 * (w * t).cos()),
            acceleration: T::of(-20.0 * w * (w * t).sin()),
        }
    }

    #[test]
    fn refuses_each_invalid_parameter_by_name() {
        let good = AecParams::<f64>::paper_simulation();
        type Setter = fn(&mut AecParams<f64>, f64);
        let fields: [(&str, Setter); 6] = [
            ("inertia", |p, x| p.inertia = x),
            ("kv", |p, x| p.kv = x),
            ("k0", |p, x| p.k0 = x),
            ("k1", |p, x| p.k1 = x),
            ("gamma", |p, x| p.gamma = x),
            ("sample_time", |p, x| p.sample_time = x),
        ];
        for (name, set) in fields {
            for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
                let mut p = good;
                set(&mut p, bad);
                let err = AecConfig::new(p).unwrap_err();
                assert_eq!(err.field(), name, "{name} = {bad}");
            }
        }
        let mut p = good;
        p.substeps = 0;
        assert_eq!(AecConfig::new(p).unwrap_err().field(), "substeps");
    }

    #[test]
    fn refuses_an_observer_too_fast_for_the_step_and_accepts_more_substeps() {
        let mut p = AecParams::<f64>::paper_simulation();
        p.k0 = 10.0; // fast root 10/0.0022 = 4545 1/s, times 1 ms = 4.5
        assert_eq!(AecConfig::new(p).unwrap_err().field(), "k0");
        p.substeps = 2;
        assert!(AecConfig::new(p).is_ok());
    }

    #[test]
    fn spectral_radius_matches_the_roots() {
        // λ² + 5λ + 6 = (λ+2)(λ+3); λ² + 2λ + 5 has |λ| = √5.
        assert!((observer_spectral_radius(1.0f64, 5.0, 6.0) - 3.0).abs() < 1e-12);
        assert!((observer_spectral_radius(1.0f64, 2.0, 5.0) - 5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn first_sample_initialises_the_observer_at_the_measurement() {
        let c = config::<f64>();
        let mut s = AecState::with_estimates(0.03, 0.0, 0.2);
        let m = Measurement {
            position: 0.0,
            velocity: 7.0,
        };
        c.update(&mut s, VelocityInput::new(setpoint(0.0), m));
        assert_eq!(s.v_hat, 7.0);
        // θ̂ is kept; φ̂ absorbs the change of coordinates.
        assert!((s.theta_hat - 0.03).abs() < 1e-15);
        let cc = 0.0022 * 5.0 / 2.0;
        assert!((s.phi_hat - (0.03 - cc * 49.0 * 0.2)).abs() < 1e-15);
    }

    /// Runs `n` samples of a fixed synthetic velocity trace through the compensator.
    fn run<T: Float>(c: &AecConfig<T>, s: &mut AecState<T>, n: usize, switch_at: usize) -> T {
        let mut u = T::zero();
        for k in 0..n {
            let t = k as f64 * 1e-3;
            if k == switch_at {
                s.mode = Mode::Compensator;
            }
            let sp = setpoint::<T>(t);
            let m = Measurement {
                position: T::zero(),
                velocity: sp.velocity + T::of(0.1 * (3.0 * t).sin()),
            };
            u = c.update(s, VelocityInput::new(sp, m));
        }
        u
    }

    #[test]
    fn switching_mode_does_not_move_the_states() {
        let c = config::<f64>();
        let mut a = AecState::new(0.0);
        let mut b = AecState::new(0.0);
        // Both see 2000 identical samples; b switches on the last one.
        run(&c, &mut a, 2000, usize::MAX);
        run(&c, &mut b, 2000, 1999);
        assert_eq!(a.z1_hat, b.z1_hat);
        assert_eq!(a.z2_hat, b.z2_hat);
        assert_eq!(a.phi_hat, b.phi_hat);
        assert_eq!(a.v_hat, b.v_hat);
        assert_eq!(a.theta_hat, b.theta_hat);
        // ...while the command differs by exactly the estimate.
        let sp = setpoint::<f64>(2.0);
        let m = Measurement {
            position: 0.0,
            velocity: 1.0,
        };
        let (mut a2, mut b2) = (a, b);
        let ua = c.update(&mut a2, VelocityInput::new(sp, m));
        let ub = c.update(&mut b2, VelocityInput::new(sp, m));
        assert!(a2.z1_hat.abs() > 1e-6, "the estimate must be non-trivial");
        // a2 and b2 integrated the last interval with different s, so compare each
        // against its own estimate.
        assert_eq!(
            ua,
            0.0022 * sp.acceleration - c.params().kv * (1.0 - sp.velocity)
        );
        assert_eq!(
            ub,
            0.0022 * sp.acceleration - c.params().kv * (1.0 - sp.velocity) - b2.z1_hat
        );
    }

    proptest! {
        /// Predictor mode: the command does not depend on the disturbance estimate, bit for bit.
        #[test]
        fn predictor_command_ignores_the_estimate(
            z1 in -10.0f64..10.0, z1b in -10.0f64..10.0, z2 in -10.0f64..10.0,
            v in -50.0f64..50.0, vd in -50.0f64..50.0, ad in -100.0f64..100.0,
            prev in -50.0f64..50.0,
        ) {
            let c = config::<f64>();
            let mut a = AecState::with_estimates(0.04, z1, z2);
            let mut b = AecState::with_estimates(0.04, z1b, z2);
            let sp = Setpoint { velocity: vd, acceleration: ad };
            let m0 = Measurement { position: 0.0, velocity: prev };
            let m = Measurement { position: 0.0, velocity: v };
            let ua0 = c.update(&mut a, VelocityInput::new(sp, m0));
            let ub0 = c.update(&mut b, VelocityInput::new(sp, m0));
            prop_assert_eq!(ua0, ub0);
            let ua = c.update(&mut a, VelocityInput::new(sp, m));
            let ub = c.update(&mut b, VelocityInput::new(sp, m));
            prop_assert_eq!(ua, ub);
        }

        /// Any non-positive gain is refused, and the error names it.
        #[test]
        fn non_positive_gains_are_refused(x in -1e6f64..=0.0, which in 0usize..4) {
            let mut p = AecParams::<f64>::paper_simulation();
            let name = match which { 0 => { p.kv = x; "kv" } 1 => { p.k0 = x; "k0" }
                                     2 => { p.k1 = x; "k1" } _ => { p.gamma = x; "gamma" } };
            prop_assert_eq!(AecConfig::new(p).unwrap_err().field(), name);
        }
    }

    /// A smooth velocity trajectory and a command that really is piecewise constant, so
    /// that the only discretisation errors are the velocity interpolation and RK4.
    fn velocity(t: f64) -> f64 {
        20.0 * (core::f64::consts::FRAC_PI_2 * t).cos() + 3.0 * (5.0 * t).sin()
    }
    fn held_command(k: usize, h: f64) -> f64 {
        let t = k as f64 * h;
        0.1 * (2.0 * t).cos() - 0.05
    }

    /// Error of the sampled observer at `t_end` against a very finely integrated
    /// continuous observer fed the exact velocity and the same held command.
    fn observer_error<T: Float>(h: f64, t_end: f64, integrator: Integrator) -> f64 {
        let mut p = AecParams::<T>::paper_simulation();
        p.sample_time = T::of(h);
        let c = AecConfig::new(p).unwrap().with_integrator(integrator);
        let n = (t_end / h).round() as usize;
        let mut s = AecState::<T>::with_estimates(T::of(0.01), T::of(0.05), T::of(-0.1));
        for k in 0..=n {
            let t = k as f64 * h;
            let sp = Setpoint {
                velocity: T::of(velocity(t)),
                acceleration: T::zero(),
            };
            let m = Measurement {
                position: T::zero(),
                velocity: T::of(velocity(t)),
            };
            c.update(&mut s, VelocityInput::new(sp, m));
            // Override the command with the test's held command (same value the
            // reference solution holds over [t_k, t_k+1]).
            s.last_command = T::of(held_command(k, h));
        }
        // Reference: 2000 RK4 steps per sample, exact velocity, in f64.
        let cref = AecConfig::new(AecParams::<f64> {
            sample_time: h,
            ..AecParams::paper_simulation()
        })
        .unwrap();
        let v0 = velocity(0.0);
        let mut q = ObserverStates {
            v_hat: v0,
            z1_hat: 0.05,
            z2_hat: -0.1,
            phi_hat: 0.01 - cref.c * v0 * v0 * -0.1,
        };
        let fine = 2000;
        let dt = h / fine as f64;
        for k in 0..n {
            let u = held_command(k, h);
            for j in 0..fine {
                let t = k as f64 * h + j as f64 * dt;
                let inp = |t: f64| ObserverInput {
                    velocity: velocity(t),
                    command: u,
                    reference: velocity(t),
                    s: 0.0,
                };
                let k1 = cref.derivatives(&q, &inp(t));
                let k2 = cref.derivatives(&q.axpy(dt / 2.0, k1), &inp(t + dt / 2.0));
                let k3 = cref.derivatives(&q.axpy(dt / 2.0, k2), &inp(t + dt / 2.0));
                let k4 = cref.derivatives(&q.axpy(dt, k3), &inp(t + dt));
                q = q
                    .axpy(dt / 6.0, k1)
                    .axpy(dt / 3.0, k2)
                    .axpy(dt / 3.0, k3)
                    .axpy(dt / 6.0, k4);
            }
        }
        let e = [
            (s.z1_hat.as_f64() - q.z1_hat) / 0.1,
            (s.z2_hat.as_f64() - q.z2_hat) / 0.5,
            (s.phi_hat.as_f64() - q.phi_hat) / 0.01,
        ];
        e.iter().map(|x| x * x).sum::<f64>().sqrt()
    }

    /// The sampled observer converges to the continuous one at second order in `h`,
    /// with either discretisation.
    #[test]
    fn observer_discretisation_is_second_order() {
        let t_end = 0.64;
        for integrator in [Integrator::ExponentialTrapezoid, Integrator::Rk4] {
            let errors: [f64; 3] =
                [4e-3, 2e-3, 1e-3].map(|h| observer_error::<f64>(h, t_end, integrator));
            for w in errors.windows(2) {
                let ratio = w[0] / w[1];
                assert!(
                    (3.3..4.8).contains(&ratio),
                    "{integrator:?}: halving h should divide the error by ~4, got {ratio} ({errors:?})"
                );
            }
            assert!(errors[2] < 1e-3, "{integrator:?}: {errors:?}");
        }
    }

    /// The default discretisation is as accurate as RK4 on the whole field: at each h
    /// its error against the continuous observer is within 5 % of RK4's (both are
    /// dominated by the linear interpolation of the velocity), and the two agree with
    /// each other far below that error.
    #[test]
    fn exponential_trapezoid_is_as_accurate_as_rk4() {
        for h in [4e-3, 2e-3, 1e-3] {
            let fast = observer_error::<f64>(h, 0.64, Integrator::ExponentialTrapezoid);
            let rk4 = observer_error::<f64>(h, 0.64, Integrator::Rk4);
            std::println!("h = {h}: exponential-trapezoid {fast:e}, RK4 {rk4:e}");
            assert!(fast <= 1.05 * rk4, "h = {h}: {fast} vs RK4 {rk4}");
        }
    }

    /// The same algorithm in `T` against f64, through the crate's generic helper.
    fn precision_gap<T: Float>() -> f64 {
        let a = Aec::new(config::<f64>(), AecState::new(0.0));
        let b = Aec::new(config::<T>(), AecState::new(T::zero()));
        crate::testing::precision_gap(a, b, 5000, |t| {
            let sp = setpoint::<f64>(t);
            (sp.velocity, sp.acceleration, velocity(t))
        })
    }

    #[test]
    fn f32_and_f64_agree() {
        assert_eq!(precision_gap::<f64>(), 0.0);
        let gap = precision_gap::<f32>();
        assert!(gap < 1e-3, "f32 command deviates by {gap} N m");
    }

    fn with_reversal<T: Float>(freeze: bool, flip: bool) -> AecConfig<T> {
        config::<T>()
            .with_reversal_handling(ReversalHandling {
                speed: T::one(),
                freeze,
                flip,
            })
            .unwrap()
    }

    /// A velocity that reverses at t = 1 s, with a quantisation-like dither of ±0.06 rad/s
    /// that makes it cross zero several times near the reversal.
    fn reversing(k: usize) -> f64 {
        let t = k as f64 * 1e-3;
        let dither = if k.is_multiple_of(3) { 0.06 } else { -0.06 };
        8.0 * (1.0 - t) + dither
    }

    /// Runs `n` samples of [`reversing`] through a compensator, returning the states after
    /// each sample.
    fn states(c: &AecConfig<f64>, n: usize) -> std::vec::Vec<AecState<f64>> {
        let mut s = AecState::with_estimates(0.03, 0.05, -0.2);
        s.mode = Mode::Compensator;
        (0..n)
            .map(|k| {
                let v = reversing(k);
                let sp = Setpoint {
                    velocity: v,
                    acceleration: -8.0,
                };
                let m = Measurement {
                    position: 0.0,
                    velocity: v + 0.02,
                };
                c.update(&mut s, VelocityInput::new(sp, m));
                s
            })
            .collect()
    }

    #[test]
    fn reversal_handling_validates_its_speed() {
        for bad in [0.0, -1.0, f64::NAN] {
            let r = ReversalHandling {
                speed: bad,
                freeze: true,
                flip: false,
            };
            let e = config::<f64>().with_reversal_handling(r).unwrap_err();
            assert_eq!(e.field(), "reversal_speed");
        }
        assert!(config::<f64>().reversal_handling().is_none());
    }

    /// With neither option the handling changes nothing, bit for bit.
    #[test]
    fn reversal_handling_without_options_is_inert() {
        let a = states(&config(), 2000);
        let b = states(&with_reversal(false, false), 2000);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(
                (x.z1_hat, x.z2_hat, x.theta_hat, x.v_hat),
                (y.z1_hat, y.z2_hat, y.theta_hat, y.v_hat)
            );
        }
        assert_eq!(a.last().unwrap().direction, -1.0);
    }

    /// Freeze: inside the band θ̂ is held exactly, outside it adapts.
    #[test]
    fn freeze_holds_theta_inside_the_band() {
        let s = states(&with_reversal(true, false), 2000);
        let mut held = 0;
        for k in 1..s.len() {
            let (v0, v1) = (reversing(k - 1) + 0.02, reversing(k) + 0.02);
            if v0.abs() < 1.0 || v1.abs() < 1.0 {
                assert!(s[k].adaptation_frozen);
                assert_eq!(s[k].theta_hat, s[k - 1].theta_hat, "sample {k}");
                held += 1;
            } else {
                assert!(!s[k].adaptation_frozen);
            }
        }
        assert!(held > 200, "{held} samples in the band");
        assert_ne!(
            s[100].theta_hat, s[0].theta_hat,
            "θ̂ adapts outside the band"
        );
    }

    /// Flip: the estimates change sign exactly once per reversal, however often the
    /// dithered velocity crosses zero, and θ̂ is kept.
    #[test]
    fn flip_negates_the_estimates_once_per_reversal() {
        let plain = states(&config(), 2000);
        let flip = states(&with_reversal(false, true), 2000);
        let zero_crossings = (1..2000)
            .filter(|&k| (reversing(k - 1) + 0.02).signum() != (reversing(k) + 0.02).signum())
            .count();
        assert!(
            zero_crossings > 3,
            "the dither should cross zero repeatedly"
        );
        let mut flips = 0;
        for k in 0..2000 {
            if flip[k].direction != plain[k].direction {
                continue;
            }
            let first_diff = flip[k].z1_hat != plain[k].z1_hat;
            if first_diff && flips == 0 {
                // The sample of the flip: same integration, then negated.
                assert_eq!(flip[k].z1_hat, -plain[k].z1_hat);
                assert_eq!(flip[k].z2_hat, -plain[k].z2_hat);
                assert_eq!(flip[k].theta_hat, plain[k].theta_hat);
                assert!(reversing(k) + 0.02 < -1.0, "flips on leaving the band");
                flips += 1;
            }
        }
        assert_eq!(flips, 1);
        let dirs: std::vec::Vec<f64> = flip.iter().map(|s| s.direction).collect();
        let changes = dirs.windows(2).filter(|w| w[0] != w[1]).count();
        assert_eq!(changes, 1, "hysteresis: one change of direction");
    }

    fn reversal_gap<T: Float>() -> f64 {
        let a = Aec::new(with_reversal::<f64>(true, true), AecState::new(0.0));
        let b = Aec::new(with_reversal::<T>(true, true), AecState::new(T::zero()));
        crate::testing::precision_gap(a, b, 5000, |t| {
            let sp = setpoint::<f64>(t);
            (sp.velocity, sp.acceleration, velocity(t))
        })
    }

    #[test]
    fn f32_and_f64_agree_with_reversal_handling() {
        assert_eq!(reversal_gap::<f64>(), 0.0);
        let gap = reversal_gap::<f32>();
        assert!(gap < 1e-3, "f32 command deviates by {gap} N m");
    }
    use crate::testing::robust_aec as robust;

    /// Closed loop on the rigid plant from converged estimates (θ̂ = ω², ẑ1 = d(0)),
    /// with the faults of `faults` from sample `first` on.
    fn recovery<T: Float>(
        c: &AecConfig<T>,
        first: usize,
        faults: &[crate::testing::Corruption],
    ) -> crate::testing::Recovery {
        use crate::testing::{RigidPlant, corrupt_velocity, fault_recovery};
        let mut s = AecState::with_estimates(T::of(0.04), T::of(0.1), T::zero());
        s.mode = Mode::Compensator;
        fault_recovery(
            c,
            s,
            RigidPlant::new(),
            |p, k| p.input(k),
            corrupt_velocity,
            |p, u| p.advance(u),
            6000,
            first,
            faults,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]
        /// Any input at all, in bursts of up to 80 samples, f32 and f64, with the default
        /// (unbounded) configuration and the robust one: every command is finite.
        #[test]
        fn every_command_is_finite_whatever_the_input(
            (first, faults) in crate::testing::burst(500..1500, 80, crate::testing::anything()),
        ) {
            for r in [
                recovery(&config::<f64>(), first, &faults),
                recovery(&config::<f32>(), first, &faults),
                recovery(&robust::<f64>(), first, &faults),
                recovery(&robust::<f32>(), first, &faults),
            ] {
                prop_assert!(r.finite, "a command was not finite");
            }
        }

        /// Bursts of up to 20 samples of the faults the check can tell (NaN, ±∞, ±1e30,
        /// glitches of 6–10⁴ rad/s, a sensor pinned beyond ±100 rad/s) mixed with the
        /// errors it cannot (a stale dropout, glitches below 0.25 rad/s), f32 and f64:
        /// within 0.5 s of the end of the faults the command is back within 1 % of the
        /// fault-free run's (the metric of `testing::fault_recovery`).
        #[test]
        fn recovers_from_any_fault_burst(
            (first, faults) in crate::testing::burst(
                2000..3000, 20, crate::testing::recoverable(6.3, 100.0, 0.25)),
        ) {
            for (name, r) in [
                ("f64", recovery(&robust::<f64>(), first, &faults)),
                ("f32", recovery(&robust::<f32>(), first, &faults)),
            ] {
                prop_assert!(r.finite, "{name}: a command was not finite");
                prop_assert!(r.recovery <= 500, "{name}: recovered after {} samples", r.recovery);
            }
        }
    }

    /// The faults of issue 11, sample by sample: without a range, a +200 rad/s glitch
    /// leaves θ̂ far from ω² (here 0.009 for 0.04, in the issue's run 72.6) and a +10⁴
    /// one sends it to an absurd value (before: NaN); one NaN used to make every later
    /// command NaN, the defaults refuse it; with the plausibility check every glitch is
    /// refused, and the projection alone keeps θ̂ in its interval.
    #[test]
    fn one_bad_sample_no_longer_poisons_the_compensator() {
        use crate::testing::Corruption::{Glitch, Nan};
        let theta_after = |c: &AecConfig<f64>, fault| {
            let mut s = AecState::with_estimates(0.04, 0.1, 0.0);
            s.mode = Mode::Compensator;
            let mut p = crate::testing::RigidPlant::new();
            let mut u_last = 0.0;
            for k in 0..4000 {
                let mut input = p.input::<f64>(k);
                if k == 1000 {
                    input.measurement.velocity =
                        crate::testing::Corruption::apply(fault, input.measurement.velocity, 0.0);
                }
                u_last = c.update(&mut s, input);
                p.advance(u_last);
            }
            (s.theta_hat, u_last, s.fault.count)
        };
        let unprotected = config::<f64>();
        let (theta, _, _) = theta_after(&unprotected, Glitch(200.0));
        assert!(
            (theta - 0.04).abs() > 0.02,
            "θ̂ = {theta} after +200 rad/s, unprotected"
        );
        // Finite but absurd: the defaults refuse only non-finite values.
        let (theta, u, _) = theta_after(&unprotected, Glitch(1e4));
        assert!(theta.abs() > 1e6 && u.is_finite(), "θ̂ = {theta}");
        // The default refuses the NaN and recovers.
        let (theta, u, faults) = theta_after(&unprotected, Nan);
        assert!(
            u.is_finite() && (theta - 0.04).abs() < 0.01 && faults == 1,
            "{theta} {u}"
        );
        for glitch in [200.0, 1e4, -1e30] {
            let (theta, u, faults) = theta_after(&robust(), Glitch(glitch));
            assert_eq!(faults, 1, "the glitch {glitch} is refused");
            assert!(
                u.is_finite() && (theta - 0.04).abs() < 0.01,
                "{glitch}: θ̂ = {theta}"
            );
        }
        // The projection alone bounds θ̂ when the glitch is accepted.
        let projected = config::<f64>().with_theta_range(0.0, 1.0).unwrap();
        let (theta, u, _) = theta_after(&projected, Glitch(200.0));
        assert!(u.is_finite() && (0.0..=1.0).contains(&theta), "{theta}");
    }

    /// The configurations of the single-step path's tests: plain, with the command lead,
    /// with a projection interval narrow enough to act, and the robust one (range, rate,
    /// projection).
    fn plain_configs<T: Float>() -> [AecConfig<T>; 4] {
        let et = |c: AecConfig<T>| c.with_integrator(Integrator::ExponentialTrapezoid);
        [
            et(config()),
            et(config()).with_command_lead(T::of(0.5e-3)).unwrap(),
            et(config())
                .with_theta_range(T::of(0.0), T::of(0.0395))
                .unwrap(),
            et(robust()),
        ]
    }

    /// Runs the closed loop of the fault tests with every configuration of
    /// [`plain_configs`] and, from the state before each sample, compares the update
    /// (which takes the single-step path where it can) with the general path it
    /// replaces: the fault record, the flags and the held values exactly, the estimates
    /// and the command to `tol` machine epsilons of the size of their terms. Faults of
    /// every kind are injected (in predictor and compensator mode), so both the refusals
    /// and the return to the single-step path after them are covered. Returns the largest
    /// deviation seen in epsilons and how many samples took the single-step path.
    fn single_step_against_general<T: Float>(tol: f64) -> (f64, usize) {
        use crate::testing::{Corruption, RigidPlant};
        let faults: [(usize, Corruption); 8] = [
            (300, Corruption::Nan),
            (301, Corruption::Glitch(200.0)),
            (700, Corruption::Infinite(true)),
            (1500, Corruption::Huge(false)),
            (1800, Corruption::Glitch(200.0)),
            (1801, Corruption::Glitch(-150.0)),
            (1802, Corruption::Stale),
            (2500, Corruption::Saturated(150.0)),
        ];
        let eps = T::epsilon().as_f64();
        let mut worst = 0.0f64;
        let mut fast = 0;
        for c in plain_configs::<T>() {
            let mut s = AecState::with_estimates(T::of(0.03), T::of(0.05), T::zero());
            let mut p = RigidPlant::new();
            let mut before = p.input::<T>(0).measurement.velocity;
            let mut amplitude = [0.0f64; 7];
            for k in 0..3000 {
                if k == 1000 {
                    s.mode = Mode::Compensator;
                }
                let clean = p.input::<T>(k);
                let mut input = clean;
                // The configurations without a range accept the finite faults, as they
                // must, and the loop does not survive those; they get the others.
                let bounded = c.plausibility().is_bounded();
                let survivable = |f: &Corruption| {
                    bounded || matches!(f, Corruption::Nan | Corruption::Infinite(_))
                };
                let fault = faults.iter().find(|(at, f)| *at == k && survivable(f));
                if let Some(&(_, fault)) = fault {
                    let v = fault.apply(clean.measurement.velocity.as_f64(), before.as_f64());
                    input.measurement.velocity = T::of(v);
                }
                before = clean.measurement.velocity;
                let mut probe = s;
                if c.single_step(&mut probe, &input.setpoint, &input.measurement)
                    .is_some()
                {
                    fast += 1;
                }
                let mut general = s;
                let ug = c.sample_general(&mut general, &input.setpoint, &input.measurement);
                let u = c.update(&mut s, input);
                assert_eq!(s.fault, general.fault, "sample {k}");
                assert_eq!(
                    (s.primed, s.mode, s.last_mode, s.direction),
                    (
                        general.primed,
                        general.mode,
                        general.last_mode,
                        general.direction
                    ),
                    "sample {k}"
                );
                assert_eq!(
                    (s.adaptation_frozen, s.theta_projected),
                    (general.adaptation_frozen, general.theta_projected),
                    "sample {k}"
                );
                assert_eq!(
                    (s.last_velocity, s.last_reference, s.last_acceleration),
                    (
                        general.last_velocity,
                        general.last_reference,
                        general.last_acceleration
                    ),
                    "sample {k}"
                );
                // θ̂ and φ̂ are related by (25), whose terms are larger than either.
                let coupling = (c.c * s.last_velocity * s.last_velocity * s.z2_hat).abs();
                let pairs = [
                    (u, ug, T::zero()),
                    (s.last_command, general.last_command, T::zero()),
                    (s.v_hat, general.v_hat, T::zero()),
                    (s.z1_hat, general.z1_hat, T::zero()),
                    (s.z2_hat, general.z2_hat, T::zero()),
                    (s.theta_hat, general.theta_hat, coupling),
                    (s.phi_hat, general.phi_hat, coupling),
                ];
                for (i, (a, b, extra)) in pairs.into_iter().enumerate() {
                    let (a, b) = (a.as_f64(), b.as_f64());
                    // Near a zero crossing, the rounding of a sum is that of its terms,
                    // of the size of the signal's amplitude so far.
                    amplitude[i] = amplitude[i].max(a.abs()).max(b.abs());
                    let scale = amplitude[i] + extra.as_f64() + f64::MIN_POSITIVE;
                    let deviation = (a - b).abs() / scale / eps;
                    assert!(
                        deviation <= tol,
                        "sample {k}, value {i}: {a} against {b}, {deviation} epsilons"
                    );
                    worst = worst.max(deviation);
                }
                p.advance(u);
            }
            assert!(s.fault.count >= 2, "{} refused", s.fault.count);
        }
        (worst, fast)
    }

    /// The single-step path computes the general path's step to rounding, refuses what
    /// it refuses, and is the one taken on healthy samples.
    #[test]
    fn single_step_matches_the_general_path() {
        for (name, (worst, fast)) in [
            ("f64", single_step_against_general::<f64>(8.0)),
            ("f32", single_step_against_general::<f32>(8.0)),
        ] {
            std::println!("{name}: largest deviation {worst} epsilons, {fast} single steps");
            assert!(
                fast > 4 * 2980,
                "{name}: {fast} samples on the single-step path"
            );
        }
    }

    #[test]
    fn refuses_a_bad_projection_interval_and_lead() {
        let c = config::<f64>();
        assert_eq!(
            c.with_theta_range(1.0, 0.0).unwrap_err().field(),
            "theta_range"
        );
        assert_eq!(
            c.with_theta_range(f64::NAN, 1.0).unwrap_err().field(),
            "theta_range"
        );
        assert_eq!(
            c.with_command_lead(-1e-3).unwrap_err().field(),
            "command_lead"
        );
        assert!(c.with_theta_range(f64::NEG_INFINITY, 0.5).is_ok());
    }
}
