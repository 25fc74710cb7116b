//! # Adaptive feedforward cancellation (AFC) with an augmented error
//!
//! X. Guo and M. Bodson, *Adaptive cancellation of a sinusoidal disturbance with rapidly
//! varying frequency using an augmented error algorithm*. Equation numbers below are
//! the paper's.
//!
//! ## Problem
//!
//! A stable LTI plant `P(s)` is perturbed by a sinusoid of known, possibly fast-varying,
//! frequency and unknown, constant coefficients:
//!
//! ```text
//! d(t) = θ_c* cos α_d(t) + θ_s* sin α_d(t),   dα_d/dt = ω_d(t)        (1)
//! y    = P(s)[u − d]                                                  (6)
//! ```
//!
//! (the paper's sign: the command cancels the disturbance when `u = d`). The
//! compensator is a feedforward of the known regressor:
//!
//! ```text
//! w   = [cos α_d, sin α_d]ᵀ                                            (4)
//! u   = wᵀ θ                                                          (2), (9)
//! ```
//!
//! ## The two adaptation laws
//!
//! [`Algorithm::AugmentedError`], eqs. (7)–(8), with the filtered regressor
//! `w_F = P̂(s)[w]` and the augmented error:
//!
//! ```text
//! e_a    = y + w_Fᵀ θ − P̂(s)[u]                                       (8)
//! dθ/dt  = −g w_F e_a                                                 (8)
//! ```
//!
//! With `P̂ = P`, `e_a = w_Fᵀ(θ − θ*)`, so the parameter error `φ = θ − θ*` obeys
//! `dφ/dt = −g w_F w_Fᵀ φ` (10): by Lemma 1 `‖φ‖` never increases, and it converges
//! exponentially if `w_F` is persistently exciting, *whatever the gain `g > 0`* and
//! whether or not `P` is strictly positive real.
//!
//! [`Algorithm::Gradient`]: the plain filtered-regressor gradient `dθ/dt = −g w_F y`,
//! the comparison of the paper's Fig. 11. The paper calls it the "pseudo-gradient
//! algorithm of \[4\]" without printing it, and \[4\] is not available to us; this is the
//! gradient of `y²/2` in which `∂y/∂θ` is replaced by the filtered regressor, our reading
//! of "pseudo", not necessarily \[4\]'s algorithm letter for letter
//! (`docs/errata.md#afc-4`). It differs from the augmented error law only in adapting on
//! `y` rather than `e_a`: it ignores that `θ` moves, and is unstable at high gain on a plant
//! that is not strictly positive real, such as the two-mass system of eq. (18).
//!
//! ## The LTV equivalent (Theorem 1, eqs. (16)–(17))
//!
//! With `R(α) = [[sin α, −cos α], [cos α, sin α]]` and `x_c = R θ`, the compensator is the
//! linear time-varying system
//!
//! ```text
//! dx_c/dt = A_c x_c − g B (y − P̂[u]),   u = [0 1] x_c
//! A_c = A_d − g B Bᵀ,   A_d = [[0, ω_d], [−ω_d, 0]],   B = R w_F           (16), (17)
//! ```
//!
//! which contains the internal model `A_d` of the disturbance. [`LtvConfig`] implements
//! this form as a second, independent computation (its state [`LtvState`] is `x_c`, never
//! `θ`); it gives the same command as [`AfcConfig`] sample for sample, to
//! rounding (tested), because the two discretisations below are the same map in two
//! coordinate systems.
//!
//! ## Sampling (how the algebraic loop is resolved)
//!
//! The paper is continuous-time and gives no sample time or discretisation; this section
//! is the choice made (see `docs/errata.md#afc-6`).
//!
//! The compensator runs every `h` seconds; its command is held (zero-order hold) until
//! the next sample. The output `y_k` it receives at `t_k` is measured *before* the new
//! command is applied, so it reflects the command `u_{k−1}` held over the last interval.
//! This matters for a plant with direct feedthrough (eq. (18) has relative degree 0:
//! `y` is an acceleration): `y(t_k⁻) = C x(t_k) + D u_{k−1} + …`, and no algebraic loop
//! arises.
//!
//! `P̂` is given twice, sampled for the two kinds of signal it filters:
//!
//! * [`AfcParams::plant_estimate`], for `P̂[u]`: the command really is held, so its
//!   exact sampled model is the zero-order-hold equivalent of `P̂`, read before the
//!   update (the feedthrough delayed one sample), a filter with `D = 0`
//!   ([`AfcConfig::new`] refuses `D ≠ 0`; the laboratory's
//!   `lti::DiscreteStateSpace::output_before_update` builds it). With `P̂ = P`,
//!   `y_k − P̂[u]_k` is then exactly the response to the disturbance alone;
//! * [`AfcParams::regressor_estimate`], for `w_F = P̂[w]`: the regressor
//!   `w(t) = [cos α_d(t), sin α_d(t)]` is smooth, not held, and the disturbance reaches
//!   the plant unheld. Its first-order-hold (triangle-hold) equivalent, exact for a
//!   regressor linear between samples, gives `w_F(t_k)` to `O(h²)` (`w_F,k = Ĉ ξ_k +
//!   D̂' w_k`, with feedthrough). A zero-order-hold model here would add an `O(h)`
//!   mismatch to `e_a` (the held regressor lags the disturbance by half a sample), which
//!   the adaptation turns into an `O(h)` parameter error wherever `|w_F|` is small.
//!
//! The held command is evaluated at the phase of the middle of the interval it is held
//! over, `u_k = w(α_k + ω_k ℓ)ᵀ θ` with the lead `ℓ = h/2` ([`AfcParams::command_lead`]),
//! which removes the half-sample delay of the hold to second order; this is where the
//! frequency `ω_d` is used. `ℓ = 0` gives the plain `u_k = w(α_k)ᵀθ`; a drive that applies
//! its command one sample late would use `ℓ = 3h/2`.
//!
//! At sample `k`, with `y_k`, `α_k` and `ω_k`:
//!
//! 1. `w_F,k = F(ξ_k, w(α_k))` (the regressor model's output), `P̂[u]_k = Ĉ x̂_k`;
//! 2. `ε_k = e_a,k = y_k + w_F,kᵀ θ_k − P̂[u]_k` (augmented error) or `ε_k = y_k` (gradient);
//! 3. `θ_{k+1} = θ_k − κ_k w_F,k ε_k`,  `κ_k = (1 − e^{−g h |w_F,k|²}) / |w_F,k|²`;
//! 4. `u_k = w(α_k + ω_k ℓ)ᵀ θ_{k+1}`;
//! 5. the models advance: `ξ` with `w(α_k)`, `x̂` with the held `u_k`.
//!
//! Step 3 is the exact solution over one interval of `dθ/dt = −g w_F (w_Fᵀθ + c)` with
//! `w_F` and `c = ε − w_Fᵀθ` frozen at their sampled values. Its step size is `κ = g h` to
//! first order (`κ = g h (1 − x/2 + O(x²))`, `x = g h |w_F|²`), so the discrete laws
//! are consistent with (8) and the gradient law: like an explicit Euler step, `θ`
//! follows the continuous-time algorithm to **first order in `h`**, while the plant
//! state, `P̂[u]` and `w_F` are second order (tested in the laboratory against a
//! continuous-time simulation). Unlike the forward-Euler step `g h`, which diverges once
//! `g h |w_F|² > 2`, it is stable for every `g h`: when the plant and the models agree
//! (`y_k − P̂[u]_k = −w_F,kᵀθ*`), `φ_{k+1} = (I − κ_k w_F,k w_F,kᵀ) φ_k`, whose eigenvalues
//! are `1` and `e^{−g h |w_F|²} ∈ (0, 1)`, so `‖φ_{k+1}‖ ≤ ‖φ_k‖` at every sample:
//! **Lemma 1 holds in discrete time** (tested). This matters on the paper's plant: at
//! `g = 100`, `h = 1 ms` and the first resonance (`|P| ≈ 12`), `g h |w_F|² ≈ 14`.
//!
//! What no discretisation removes: with a held command, a plant with feedthrough shows
//! at each sample the command of the last interval, whose mid-point is half a sample
//! old; the residual at the samples is about `|D| ω_d (h/2) |θ*|`, 1.6 % of the
//! disturbance at 33 rad/s and 1 ms.
//!
//! The LTV form is discretised the same way, as two exact flows: over the interval the
//! adaptation part `dx_c/dt = −g B (Bᵀ x_c + v)` with `B`, `v = y − P̂[u]` frozen, whose
//! solution is `x_c − κ B (Bᵀx_c + v)` (`|B| = |w_F|`, `R` is a rotation), then the
//! internal model `dx_c/dt = A_d x_c`, whose transition matrix is exactly the rotation
//! `Φ(t_{k+1}, t_k) = [[cos Δ, sin Δ], [−sin Δ, cos Δ]]`, `Δ = α_{k+1} − α_k = ∫ ω_d dt`.
//! Since `R(α_{k+1}) R(α_k)ᵀ = Φ(t_{k+1}, t_k)`, `x_c,k = R(α_k) θ_k` at every sample,
//! and the command is the internal model's output a lead ahead,
//! `u_k = [0 1] Φ(ω_k ℓ) x_c = w(α_k + ω_k ℓ)ᵀ θ`.
//!
//! ## What the compensator needs at each sample
//!
//! The output `y_k`, the phase `α_k` and the frequency `ω_k`. The phase carries
//! `∫ω_d dt` exactly over each interval; the frequency only sets the command's lead. The
//! phase may be given wrapped (for example to `[−π, π)`, advisable in `f32`, where `sin`
//! and `cos` of a large unwrapped phase lose precision): the LTV form wraps the phase
//! increment, which needs `|ω_d| h < π`.
//!
//! ## Gains
//!
//! Any `g > 0` is stable with an exact plant model. The rate of convergence is about
//! `g |P̂(jω_d)|² / 2` per second at a constant frequency (the mean of `g w_F w_Fᵀ`),
//! capped at about `1/h` by the sampling.

use crate::compensator::{AfcInput, Compensator, Signal, Split, Trigger};
use crate::fault::{FAULT_SIGNALS, FaultKind, FaultState, Plausibility, all_finite};
use crate::filter::StateSpaceFilter;
use crate::validate::{non_negative, positive};
use crate::{ConfigError, Float};

/// Which adaptation law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Algorithm {
    /// `dθ/dt = −g w_F e_a`, `e_a = y + w_Fᵀθ − P̂[u]`, eqs. (7)–(8).
    #[default]
    AugmentedError,
    /// `dθ/dt = −g w_F y`: the filtered-regressor (pseudo-)gradient of Fig. 11.
    Gradient,
}

/// Parameters of an [`AfcConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AfcParams<T, const N: usize> {
    /// `P̂` for the held command: its zero-order-hold equivalent read before the update
    /// (`D = 0`; see the module docs), of order `N` (zero padding allowed).
    pub plant_estimate: StateSpaceFilter<T, N>,
    /// `P̂` for the smooth regressor: its first-order-hold equivalent (any `D`).
    pub regressor_estimate: StateSpaceFilter<T, N>,
    /// Adaptation gain `g` (s⁻¹ per (unit of y / unit of u)²; the paper's: 100).
    pub gain: T,
    /// Sample period `h` (s).
    pub sample_time: T,
    /// The adaptation law.
    pub algorithm: Algorithm,
    /// Lead `ℓ` (s) of the command's phase: `u_k = w(α_k + ω_k ℓ)ᵀθ`; `h/2` centres the
    /// held command on its interval (not in the paper, `docs/errata.md#afc-6`). At least 0.
    pub command_lead: T,
}

/// A validated, immutable AFC configuration. Build it with [`AfcConfig::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AfcConfig<T, const N: usize> {
    params: AfcParams<T, N>,
    /// `g h`.
    gh: T,
    /// The check of the measured output.
    plausibility: Plausibility<T>,
    /// The radius `R` of the ball `‖θ‖ ≤ R` that `θ` is projected onto (∞: none).
    theta_bound: T,
    /// The leakage `σ` (1/s) and its factor over one sample, `e^{−σh}`.
    leakage: (T, T),
}

/// The state of the compensator in the parameter form (eqs. (7)–(9)).
///
/// Every field is public for telemetry. The values of the last sample are those the last
/// call to [`Compensator::update`] used or produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AfcState<T, const N: usize> {
    /// `θ = (θ_c, θ_s)`: after a call, the parameters of the command just returned.
    pub theta: [T; 2],
    /// States of the regressor model driven by `cos α_d` and `sin α_d`.
    pub regressor_states: [[T; N]; 2],
    /// State of the command model driven by the held command `u`.
    pub command_state: [T; N],
    /// `w_F = P̂[w]` at the last sample.
    pub filtered_regressor: [T; 2],
    /// `P̂[u]` at the last sample.
    pub estimate: T,
    /// The error adapted on at the last sample: `e_a` (augmented error) or `y` (gradient).
    pub error: T,
    /// The step `κ` of the last sample (≈ `g h`).
    pub step: T,
    /// The command `u` returned at the last sample.
    pub command: T,
    /// The frequency `ω_d` of the last sample (rad/s).
    pub frequency: T,
    /// Refused samples (see [`crate::fault`]).
    pub fault: FaultState<T>,
}

/// The parameter form's telemetry, in the order [`Compensator::telemetry`] reports it.
/// (`ū` is the law's output, the command before any prefilter, eq. (9).)
pub const AFC_SIGNALS: [Signal; 10] = [
    Signal::new("theta_c", "-", "θ_c"),
    Signal::new("theta_s", "-", "θ_s"),
    Signal::new("adaptation_error", "-", "error adapted on (e_a or y)"),
    Signal::new("wf_c", "-", "filtered regressor w_F,c"),
    Signal::new("wf_s", "-", "filtered regressor w_F,s"),
    Signal::new("estimate", "-", "P̂[ū]"),
    Signal::new("u_bar", "-", "law output ū"),
    Signal::new("omega_d", "rad/s", "disturbance frequency ω_d"),
    FAULT_SIGNALS[0],
    FAULT_SIGNALS[1],
];

impl<T: Float, const N: usize> AfcState<T, N> {
    /// A state with initial parameters `θ(0)` and all filter states zero (the paper's
    /// Fig. 11 starts from `θ = 0`).
    pub fn new(theta: [T; 2]) -> Self {
        Self {
            theta,
            regressor_states: [[T::zero(); N]; 2],
            command_state: [T::zero(); N],
            filtered_regressor: [T::zero(); 2],
            estimate: T::zero(),
            error: T::zero(),
            step: T::zero(),
            command: T::zero(),
            frequency: T::zero(),
            fault: FaultState::new(),
        }
    }
}

impl<T: Float, const N: usize> Default for AfcState<T, N> {
    fn default() -> Self {
        Self::new([T::zero(); 2])
    }
}

/// The state of the compensator in the LTV form of Theorem 1 (eqs. (16)–(17)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LtvState<T, const N: usize> {
    /// `x_c = R(α_d) θ` after the last sample's adaptation; `u = x_c[1]`. Set at the first
    /// sample from [`LtvState::theta0`] and that sample's phase.
    pub x_c: [T; 2],
    /// The initial parameters `θ(0)`, rotated into `x_c` at the first sample (the
    /// rotation `R(α_d)` needs the first phase).
    pub theta0: [T; 2],
    /// States of the regressor model driven by `cos α_d` and `sin α_d`.
    pub regressor_states: [[T; N]; 2],
    /// State of the command model driven by the held command `u`.
    pub command_state: [T; N],
    /// `B = R w_F` at the last sample.
    pub b: [T; 2],
    /// `v = y − P̂[u]` (augmented error) or `y` (gradient) at the last sample.
    pub input: T,
    /// The error adapted on at the last sample: `e_a = Bᵀx_c + v` or `y`.
    pub error: T,
    /// The command `u` returned at the last sample.
    pub command: T,
    /// The frequency `ω_d` of the last sample (rad/s).
    pub frequency: T,
    /// The phase `α_d` of the last sample (rad).
    pub last_phase: T,
    /// False until the first sample (which has no phase increment to rotate by).
    pub primed: bool,
    /// Refused samples (see [`crate::fault`]).
    pub fault: FaultState<T>,
}

/// The LTV form's telemetry, in the order [`Compensator::telemetry`] reports it.
pub const LTV_SIGNALS: [Signal; 11] = [
    Signal::new("theta_c", "-", "θ_c = (Rᵀx_c)_1"),
    Signal::new("theta_s", "-", "θ_s = (Rᵀx_c)_2"),
    Signal::new("adaptation_error", "-", "error adapted on (e_a or y)"),
    Signal::new("x_c1", "-", "LTV state x_c,1"),
    Signal::new("x_c2", "-", "LTV state x_c,2"),
    Signal::new("b_1", "-", "B = R w_F, 1"),
    Signal::new("b_2", "-", "B = R w_F, 2"),
    Signal::new("u_bar", "-", "law output ū"),
    Signal::new("omega_d", "rad/s", "disturbance frequency ω_d"),
    FAULT_SIGNALS[0],
    FAULT_SIGNALS[1],
];

impl<T: Float, const N: usize> LtvState<T, N> {
    /// The state equivalent to parameters `θ(0)`: the first sample sets
    /// `x_c = R(α_0) θ(0)` with its phase `α_0`.
    pub fn new(theta: [T; 2]) -> Self {
        Self {
            x_c: [T::zero(); 2],
            theta0: theta,
            regressor_states: [[T::zero(); N]; 2],
            command_state: [T::zero(); N],
            b: [T::zero(); 2],
            input: T::zero(),
            error: T::zero(),
            command: T::zero(),
            frequency: T::zero(),
            last_phase: T::zero(),
            primed: false,
            fault: FaultState::new(),
        }
    }

    /// The parameters this state corresponds to, `θ = R(α_d)ᵀ x_c` at the last sample's
    /// phase (`θ(0)` before the first sample).
    pub fn theta(&self) -> [T; 2] {
        if !self.primed {
            return self.theta0;
        }
        let (s, c) = self.last_phase.sin_cos();
        let [x1, x2] = self.x_c;
        // Rᵀ = [[sin, cos], [−cos, sin]]
        [s * x1 + c * x2, -c * x1 + s * x2]
    }
}

impl<T: Float, const N: usize> Default for LtvState<T, N> {
    fn default() -> Self {
        Self::new([T::zero(); 2])
    }
}

/// `R(α) v`, `R(α) = [[sin α, −cos α], [cos α, sin α]]` (eq. (17)).
fn rotate_r<T: Float>(alpha: T, v: [T; 2]) -> [T; 2] {
    let (s, c) = alpha.sin_cos();
    [s * v[0] - c * v[1], c * v[0] + s * v[1]]
}

/// The transition matrix of `A_d` over a phase increment `Δ`,
/// `Φ = [[cos Δ, sin Δ], [−sin Δ, cos Δ]]`, applied to `x`.
fn transition<T: Float>(delta: T, x: [T; 2]) -> [T; 2] {
    let (s, c) = delta.sin_cos();
    [c * x[0] + s * x[1], -s * x[0] + c * x[1]]
}

/// `x − 2π round(x / 2π)`: the equivalent angle in `[−π, π]`.
fn wrap<T: Float>(x: T) -> T {
    let tau = T::TAU();
    x - tau * (x / tau).round()
}

impl<T: Float, const N: usize> AfcConfig<T, N> {
    /// Validates the parameters: `gain` and `sample_time` finite and positive,
    /// `command_lead` finite and not negative, and the command model strictly proper in
    /// discrete time (`D = 0`, named `plant_estimate`: sample it read before the
    /// update, see the module docs). The filters themselves were validated (finite,
    /// stable) when they were built.
    pub fn new(params: AfcParams<T, N>) -> Result<Self, ConfigError> {
        let g = positive("gain", params.gain)?;
        let h = positive("sample_time", params.sample_time)?;
        non_negative("command_lead", params.command_lead)?;
        if !params.plant_estimate.is_strictly_proper() {
            return Err(ConfigError::OutOfRange {
                field: "plant_estimate",
                reason: "the sampled plant estimate must have D = 0: the output measured at a \
                         sample reflects the command held before it (delay the feedthrough one sample)",
            });
        }
        let gh = g * h;
        if !gh.is_finite() {
            return Err(ConfigError::NotFinite { field: "gain" });
        }
        Ok(Self {
            params,
            gh,
            plausibility: Plausibility::finite_only(),
            theta_bound: T::infinity(),
            leakage: (T::zero(), T::one()),
        })
    }

    /// This configuration with the measured output checked by `plausibility` (see
    /// [`crate::fault`]); by default only a non-finite output is refused.
    pub fn with_plausibility(self, plausibility: Plausibility<T>) -> Self {
        Self {
            plausibility,
            ..self
        }
    }

    /// The plausibility check of the measured output.
    pub fn plausibility(&self) -> &Plausibility<T> {
        &self.plausibility
    }

    /// This configuration with `θ` projected onto the ball `‖θ‖ ≤ bound` after every
    /// adaptation step (see the module docs). Positive (infinity: none), else a
    /// [`ConfigError`] on `theta_bound`.
    pub fn with_theta_bound(self, bound: T) -> Result<Self, ConfigError> {
        if bound.is_nan() {
            return Err(ConfigError::NotFinite {
                field: "theta_bound",
            });
        }
        if bound <= T::zero() {
            return Err(ConfigError::NotPositive {
                field: "theta_bound",
            });
        }
        Ok(Self {
            theta_bound: bound,
            ..self
        })
    }

    /// The bound on `‖θ‖` (∞ unless set).
    pub fn theta_bound(&self) -> T {
        self.theta_bound
    }

    /// This configuration with the leakage (σ-modification) `dθ/dt = … − σ θ`, `σ` in
    /// 1/s (see the module docs). Finite and not negative, else a [`ConfigError`] on
    /// `leakage`.
    pub fn with_leakage(self, sigma: T) -> Result<Self, ConfigError> {
        let sigma = non_negative("leakage", sigma)?;
        Ok(Self {
            leakage: (sigma, (-sigma * self.params.sample_time).exp()),
            ..self
        })
    }

    /// The leakage `σ` (1/s); 0 unless set.
    pub fn leakage(&self) -> T {
        self.leakage.0
    }

    /// Refuses a sample whose output is implausible or whose phase or frequency is not
    /// finite; `None` if it is acceptable.
    fn refuse(&self, fault: &FaultState<T>, input: &AfcInput<T>) -> Option<FaultKind> {
        if !all_finite([input.phase, input.frequency]) {
            return Some(FaultKind::NotFinite);
        }
        self.plausibility
            .check(fault, input.output, self.params.sample_time)
    }

    /// The bounded adaptation: the leakage over one sample, then the projection onto
    /// the ball `‖x‖ ≤ R` (for `θ`, or for `x_c = R(α)θ`, which has the same norm).
    fn bound(&self, x: [T; 2]) -> [T; 2] {
        let (sigma, factor) = self.leakage;
        let x = if sigma > T::zero() {
            [x[0] * factor, x[1] * factor]
        } else {
            x
        };
        let r = self.theta_bound;
        let norm2 = x[0] * x[0] + x[1] * x[1];
        if norm2 > r * r {
            let scale = r / norm2.sqrt();
            [x[0] * scale, x[1] * scale]
        } else {
            x
        }
    }

    /// The validated parameters.
    pub fn params(&self) -> &AfcParams<T, N> {
        &self.params
    }

    /// The step `κ = (1 − e^{−g h |w_F|²}) / |w_F|²` for `|w_F|² = norm2` (→ `g h` as
    /// `norm2 → 0`).
    pub fn step_size(&self, norm2: T) -> T {
        let x = self.gh * norm2;
        if x > T::epsilon() {
            -(-x).exp_m1() / norm2
        } else {
            // 1 − e^{−x} = x (1 − x/2 + …): the ratio is gh to within rounding.
            self.gh * (T::one() - x * T::of(0.5))
        }
    }

    /// The filtered regressor `w_F = P̂[w]` (for the regressor `w` of this sample) and
    /// `P̂[u]` at the current sample.
    fn filter_outputs(&self, xi: &[[T; N]; 2], xu: &[T; N], w: [T; 2]) -> ([T; 2], T) {
        let f = &self.params.regressor_estimate;
        // The command model has D = 0 (validated): its output needs no input.
        (
            [f.output(&xi[0], w[0]), f.output(&xi[1], w[1])],
            self.params.plant_estimate.output(xu, T::zero()),
        )
    }

    /// Advances the models with this sample's regressor and the command held from now.
    fn advance_filters(&self, xi: &mut [[T; N]; 2], xu: &mut [T; N], u: T, w: [T; 2]) {
        let f = &self.params.regressor_estimate;
        f.advance(&mut xi[0], w[0]);
        f.advance(&mut xi[1], w[1]);
        self.params.plant_estimate.advance(xu, u);
    }
}

/// An [`AfcConfig`] together with its [`AfcState`]: the parameter form as one object.
pub type Afc<T, const N: usize> = Split<AfcConfig<T, N>, AfcState<T, N>>;

/// The parameter form (eqs. (7)–(9)), an output-cancellation compensator sampled every
/// `sample_time`: the input's `output` is `y` measured at this sample (before the new
/// command is applied), `phase` the disturbance phase `α_d` (rad), `frequency` its rate
/// `ω_d` (rad/s); the result is the command `u` to hold until the next sample.
impl<T: Float, const N: usize> Compensator<T> for AfcConfig<T, N> {
    type Input = AfcInput<T>;
    type State = AfcState<T, N>;

    fn update(&self, state: &mut AfcState<T, N>, input: AfcInput<T>) -> T {
        let h = self.params.sample_time;
        if let Some(kind) = self.refuse(&state.fault, &input) {
            state.fault.reject(kind, h);
            return state.command;
        }
        let AfcInput {
            output,
            phase,
            frequency,
        } = input;
        let (s, c) = phase.sin_cos();
        let (wf, estimate) =
            self.filter_outputs(&state.regressor_states, &state.command_state, [c, s]);
        let [th_c, th_s] = state.theta;
        let error = match self.params.algorithm {
            Algorithm::AugmentedError => output + wf[0] * th_c + wf[1] * th_s - estimate,
            Algorithm::Gradient => output,
        };
        let kappa = self.step_size(wf[0] * wf[0] + wf[1] * wf[1]);
        let theta = self.bound([th_c - kappa * wf[0] * error, th_s - kappa * wf[1] * error]);
        let (sl, cl) = (phase + frequency * self.params.command_lead).sin_cos();
        let u = cl * theta[0] + sl * theta[1];
        let mut xi = state.regressor_states;
        let mut xu = state.command_state;
        self.advance_filters(&mut xi, &mut xu, u, [c, s]);
        let filters_finite = xi.iter().flatten().chain(&xu).all(|x| x.is_finite());
        if !(filters_finite && all_finite([theta[0], theta[1], error, u])) {
            state.fault.reject(FaultKind::Result, h);
            return state.command;
        }
        state.regressor_states = xi;
        state.command_state = xu;
        state.theta = theta;
        state.filtered_regressor = wf;
        state.estimate = estimate;
        state.error = error;
        state.step = kappa;
        state.command = u;
        state.frequency = frequency;
        state.fault.accept(output);
        u
    }

    fn trigger(&self) -> Trigger<T> {
        Trigger::Period(self.params.sample_time)
    }

    fn telemetry(&self, state: &AfcState<T, N>, sink: &mut dyn FnMut(&Signal, T)) {
        let values = [
            state.theta[0],
            state.theta[1],
            state.error,
            state.filtered_regressor[0],
            state.filtered_regressor[1],
            state.estimate,
            state.command,
            state.frequency,
            state.fault.flag(),
            state.fault.count_value(),
        ];
        for (signal, value) in AFC_SIGNALS.iter().zip(values) {
            sink(signal, value);
        }
    }
}

/// The LTV form of Theorem 1 (eqs. (16)–(17)) of an [`AfcConfig`]: the same parameters,
/// the same inputs and command, computed from the state `x_c` ([`LtvState`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LtvConfig<T, const N: usize> {
    config: AfcConfig<T, N>,
}

impl<T: Float, const N: usize> LtvConfig<T, N> {
    /// The LTV form of `config`.
    pub const fn new(config: AfcConfig<T, N>) -> Self {
        Self { config }
    }

    /// The parameter form's configuration (the validated parameters).
    pub fn config(&self) -> &AfcConfig<T, N> {
        &self.config
    }
}

impl<T: Float, const N: usize> From<AfcConfig<T, N>> for LtvConfig<T, N> {
    fn from(config: AfcConfig<T, N>) -> Self {
        Self::new(config)
    }
}

/// An [`LtvConfig`] together with its [`LtvState`]: the LTV form as one object.
pub type AfcLtv<T, const N: usize> = Split<LtvConfig<T, N>, LtvState<T, N>>;

/// The LTV form, with the inputs and command of [`AfcConfig`]'s [`Compensator`] impl.
impl<T: Float, const N: usize> Compensator<T> for LtvConfig<T, N> {
    type Input = AfcInput<T>;
    type State = LtvState<T, N>;

    fn update(&self, state: &mut LtvState<T, N>, input: AfcInput<T>) -> T {
        let this = &self.config;
        let h = this.params.sample_time;
        if let Some(kind) = this.refuse(&state.fault, &input) {
            state.fault.reject(kind, h);
            return state.command;
        }
        let AfcInput {
            output,
            phase,
            frequency,
        } = input;
        // The internal model over the last interval: x_c ← Φ(t_k, t_{k−1}) x_c.
        // At the first sample, x_c = R(α_0) θ(0) instead.
        let x_c = if state.primed {
            transition(wrap(phase - state.last_phase), state.x_c)
        } else {
            rotate_r(phase, state.theta0)
        };
        let (s, c) = phase.sin_cos();
        let (wf, estimate) =
            this.filter_outputs(&state.regressor_states, &state.command_state, [c, s]);
        let b = rotate_r(phase, wf);
        let [x1, x2] = x_c;
        let (input, error) = match this.params.algorithm {
            Algorithm::AugmentedError => {
                let v = output - estimate;
                (v, b[0] * x1 + b[1] * x2 + v)
            }
            Algorithm::Gradient => (output, output),
        };
        let kappa = this.step_size(b[0] * b[0] + b[1] * b[1]);
        let x_c = this.bound([x1 - kappa * b[0] * error, x2 - kappa * b[1] * error]);
        // u = [0 1] Φ(ω ℓ) x_c: the internal model's output a lead ahead.
        let u = transition(frequency * this.params.command_lead, x_c)[1];
        let mut xi = state.regressor_states;
        let mut xu = state.command_state;
        this.advance_filters(&mut xi, &mut xu, u, [c, s]);
        let filters_finite = xi.iter().flatten().chain(&xu).all(|x| x.is_finite());
        if !(filters_finite && all_finite([x_c[0], x_c[1], error, u])) {
            state.fault.reject(FaultKind::Result, h);
            return state.command;
        }
        state.x_c = x_c;
        state.regressor_states = xi;
        state.command_state = xu;
        state.b = b;
        state.input = input;
        state.error = error;
        state.command = u;
        state.frequency = frequency;
        state.last_phase = phase;
        state.primed = true;
        state.fault.accept(output);
        u
    }

    fn trigger(&self) -> Trigger<T> {
        Trigger::Period(self.config.params.sample_time)
    }

    fn telemetry(&self, state: &LtvState<T, N>, sink: &mut dyn FnMut(&Signal, T)) {
        let theta = state.theta();
        let values = [
            theta[0],
            theta[1],
            state.error,
            state.x_c[0],
            state.x_c[1],
            state.b[0],
            state.b[1],
            state.command,
            state.frequency,
            state.fault.flag(),
            state.fault.count_value(),
        ];
        for (signal, value) in LTV_SIGNALS.iter().zip(values) {
            sink(signal, value);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::StateSpaceParams;
    use proptest::prelude::*;

    const H: f64 = 1e-3;

    /// `Φ`, `Γ1`, `Γ2` of 400 / (s² + 4 s + 400) (a resonance at 20 rad/s whose phase
    /// turns through 180°: not positive real) at h = 1 ms, by fine Euler integration of
    /// `dΦ/dτ = AΦ`, `dΓ1/dτ = AΓ1 + B`, `dΓ2/dτ = AΓ2 + B τ/h` (accuracy is irrelevant:
    /// the tests use these discrete models as the truth).
    fn sampled() -> ([[f64; 2]; 2], [f64; 2], [f64; 2]) {
        let m = 2000;
        let dt = H / m as f64;
        let a = [[0.0, 1.0], [-400.0, -4.0]];
        let b = [0.0, 400.0];
        let mut phi = [[1.0, 0.0], [0.0, 1.0]];
        let (mut g1, mut g2) = ([0.0; 2], [0.0; 2]);
        for j in 0..m {
            let tau = j as f64 * dt;
            let (p, q1, q2) = (phi, g1, g2);
            for i in 0..2 {
                for c in 0..2 {
                    phi[i][c] = p[i][c] + dt * (a[i][0] * p[0][c] + a[i][1] * p[1][c]);
                }
                g1[i] = q1[i] + dt * (a[i][0] * q1[0] + a[i][1] * q1[1] + b[i]);
                g2[i] = q2[i] + dt * (a[i][0] * q2[0] + a[i][1] * q2[1] + b[i] * tau / H);
            }
        }
        (phi, g1, g2)
    }

    /// The zero-order-hold model (`y = x`, no feedthrough: already strictly proper).
    fn command_model<T: Float>() -> StateSpaceFilter<T, 2> {
        let (phi, g1, _) = sampled();
        let t = T::of;
        StateSpaceFilter::new(StateSpaceParams {
            a: [[t(phi[0][0]), t(phi[0][1])], [t(phi[1][0]), t(phi[1][1])]],
            b: [t(g1[0]), t(g1[1])],
            c: [T::one(), T::zero()],
            d: T::zero(),
        })
        .unwrap()
    }

    /// The first-order-hold model: `B' = Γ1 − Γ2 + ΦΓ2`, `D' = CΓ2`.
    fn regressor_model<T: Float>() -> StateSpaceFilter<T, 2> {
        let (phi, g1, g2) = sampled();
        let t = T::of;
        let b = [
            g1[0] - g2[0] + phi[0][0] * g2[0] + phi[0][1] * g2[1],
            g1[1] - g2[1] + phi[1][0] * g2[0] + phi[1][1] * g2[1],
        ];
        StateSpaceFilter::new(StateSpaceParams {
            a: [[t(phi[0][0]), t(phi[0][1])], [t(phi[1][0]), t(phi[1][1])]],
            b: [t(b[0]), t(b[1])],
            c: [T::one(), T::zero()],
            d: t(g2[0]),
        })
        .unwrap()
    }

    fn params<T: Float>(gain: f64, algorithm: Algorithm) -> AfcParams<T, 2> {
        AfcParams {
            plant_estimate: command_model(),
            regressor_estimate: regressor_model(),
            gain: T::of(gain),
            sample_time: T::of(H),
            algorithm,
            command_lead: T::of(H / 2.0),
        }
    }

    fn config<T: Float>(gain: f64, algorithm: Algorithm) -> AfcConfig<T, 2> {
        AfcConfig::new(params(gain, algorithm)).unwrap()
    }

    /// Frequency of a sweep between `lo` and `hi` rad/s with period `period`, and its
    /// phase: `ω = mid − dev cos(ν t)`, `α = mid t − (dev/ν) sin(ν t)`.
    fn sweep(t: f64, lo: f64, hi: f64, period: f64) -> (f64, f64) {
        let (mid, dev, nu) = (
            0.5 * (lo + hi),
            0.5 * (hi - lo),
            core::f64::consts::TAU / period,
        );
        (
            mid * t - dev / nu * (nu * t).sin(),
            mid - dev * (nu * t).cos(),
        )
    }

    /// A discrete plant that agrees with the models: `y_k = G[u]_k − F[w]_kᵀθ*`, with
    /// `G` the command model driven by the held command and `F` the regressor model
    /// driven by the regressor (the disturbance `wᵀθ*` enters like `−u`, as in (6)).
    #[derive(Clone)]
    struct ExactPlant<T: Float> {
        g: StateSpaceFilter<T, 2>,
        f: StateSpaceFilter<T, 2>,
        xg: [T; 2],
        xf: [[T; 2]; 2],
        theta_star: [f64; 2],
    }

    impl<T: Float> ExactPlant<T> {
        fn new(theta_star: [f64; 2]) -> Self {
            Self {
                g: command_model(),
                f: regressor_model(),
                xg: [T::zero(); 2],
                xf: [[T::zero(); 2]; 2],
                theta_star,
            }
        }
        /// The output at a sample with phase `alpha`, before the new command.
        fn output(&self, alpha: f64) -> T {
            let (s, c) = alpha.sin_cos();
            let wf = [
                self.f.output(&self.xf[0], T::of(c)).as_f64(),
                self.f.output(&self.xf[1], T::of(s)).as_f64(),
            ];
            let d = wf[0] * self.theta_star[0] + wf[1] * self.theta_star[1];
            self.g.output(&self.xg, T::zero()) - T::of(d)
        }
        /// Holds `u` over the next interval.
        fn advance(&mut self, alpha: f64, u: T) {
            let (s, c) = alpha.sin_cos();
            self.f.advance(&mut self.xf[0], T::of(c));
            self.f.advance(&mut self.xf[1], T::of(s));
            self.g.advance(&mut self.xg, u);
        }
    }

    /// Closed loop on the exact plant: returns ‖θ_k − θ*‖ at every sample.
    fn exact_loop<T: Float>(
        c: &AfcConfig<T, 2>,
        theta_star: [f64; 2],
        theta0: [f64; 2],
        profile: impl Fn(f64) -> (f64, f64),
        n: usize,
    ) -> Vec<f64> {
        let mut plant = ExactPlant::<T>::new(theta_star);
        let mut s = AfcState::new([T::of(theta0[0]), T::of(theta0[1])]);
        let err = |s: &AfcState<T, 2>| {
            (s.theta[0].as_f64() - theta_star[0]).hypot(s.theta[1].as_f64() - theta_star[1])
        };
        let mut norms = Vec::with_capacity(n + 1);
        norms.push(err(&s));
        for k in 0..n {
            let (alpha, omega) = profile(k as f64 * H);
            let y = plant.output(alpha);
            let u = c.update(&mut s, AfcInput::new(y, T::of(alpha), T::of(omega)));
            plant.advance(alpha, u);
            norms.push(err(&s));
        }
        norms
    }

    #[test]
    fn refuses_bad_parameters_by_name() {
        let good = params::<f64>(100.0, Algorithm::AugmentedError);
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let mut p = good;
            p.gain = bad;
            assert_eq!(AfcConfig::new(p).unwrap_err().field(), "gain");
            let mut p = good;
            p.sample_time = bad;
            assert_eq!(AfcConfig::new(p).unwrap_err().field(), "sample_time");
        }
        for bad in [-1e-3, f64::NAN] {
            let mut p = good;
            p.command_lead = bad;
            assert_eq!(AfcConfig::new(p).unwrap_err().field(), "command_lead");
        }
        let mut p = good;
        p.plant_estimate = regressor_model(); // D ≠ 0
        assert_eq!(AfcConfig::new(p).unwrap_err().field(), "plant_estimate");
        let mut p = good;
        p.gain = 1e308;
        p.sample_time = 1e10;
        assert_eq!(AfcConfig::new(p).unwrap_err().field(), "gain");
    }

    #[test]
    fn step_size_is_the_exact_frozen_solution() {
        let c = config::<f64>(100.0, Algorithm::AugmentedError);
        let gh = 0.1;
        assert!((c.step_size(0.0) - gh).abs() < 1e-15);
        assert!((c.step_size(1e-20) - gh).abs() < 1e-15);
        for n2 in [1e-6, 0.3, 1.0, 140.0] {
            let want = -(-gh * n2).exp_m1() / n2;
            assert!(
                (c.step_size(n2) - want).abs() < 1e-14 * want.max(1.0),
                "{n2}"
            );
        }
        // Small gh|w|²: κ = gh(1 − x/2 + x²/6 …)
        let x: f64 = 1e-6;
        assert!((c.step_size(x / gh) - gh * (1.0 - x / 2.0)).abs() < gh * x * x / 5.0);
    }

    /// Lemma 1 in discrete time: with models that agree with the plant the parameter
    /// error norm never increases, for any gain, sweep and initial condition; f32 and
    /// f64 through one helper.
    fn lemma1_worst_increase<T: Float>(gain: f64, theta_star: [f64; 2], theta0: [f64; 2]) -> f64 {
        let c = config::<T>(gain, Algorithm::AugmentedError);
        let norms = exact_loop(&c, theta_star, theta0, |t| sweep(t, 3.0, 33.0, 2.0), 4000);
        norms
            .windows(2)
            .map(|w| (w[1] - w[0]) / norms[0])
            .fold(f64::NEG_INFINITY, f64::max)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn lemma1_norm_never_increases(
            gain in 0.1f64..1e4,
            ts in proptest::array::uniform2(-3.0f64..3.0),
            t0 in proptest::array::uniform2(-3.0f64..3.0),
        ) {
            prop_assume!((ts[0] - t0[0]).hypot(ts[1] - t0[1]) > 0.1);
            let w64 = lemma1_worst_increase::<f64>(gain, ts, t0);
            prop_assert!(w64 <= 1e-12, "f64: relative increase {w64}");
            let w32 = lemma1_worst_increase::<f32>(gain, ts, t0);
            prop_assert!(w32 <= 1e-4, "f32: relative increase {w32}");
        }
    }

    /// Exponential convergence under persistent excitation, at the rate averaging
    /// predicts: at a constant frequency ω the mean of g w_F w_Fᵀ is g|P̂(jω)|²/2 I.
    #[test]
    fn exponential_convergence_at_the_averaged_rate() {
        let omega = 15.0;
        let gain = 0.2;
        let c = config::<f64>(gain, Algorithm::AugmentedError);
        let n = 20_000; // 20 s
        let norms = exact_loop(&c, [1.0, -0.5], [0.0, 0.0], |t| (omega * t, omega), n);
        let mag2 = 400.0f64.powi(2) / ((400.0 - omega * omega).powi(2) + (4.0 * omega).powi(2));
        let predicted = gain * mag2 / 2.0;
        // Fit ln‖φ‖ over [5, 15] s (after the filter transients).
        let (mut sx, mut sy, mut sxx, mut sxy, mut m) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for k in (5000..15_000).step_by(10) {
            let (x, y) = (k as f64 * H, norms[k].ln());
            sx += x;
            sy += y;
            sxx += x * x;
            sxy += x * y;
            m += 1.0;
        }
        let rate = -(m * sxy - sx * sy) / (m * sxx - sx * sx);
        assert!(
            (rate - predicted).abs() < 0.05 * predicted,
            "fitted rate {rate} 1/s, averaging predicts {predicted} 1/s"
        );
        assert!(norms.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-12)));
    }

    /// The law corrects θ only along w_F.
    #[test]
    fn theta_moves_only_along_the_filtered_regressor() {
        let c = config::<f64>(50.0, Algorithm::AugmentedError);
        let mut s = AfcState::<f64, 2>::new([0.3, -0.2]);
        for k in 0..50 {
            let before = s.theta;
            c.update(
                &mut s,
                AfcInput::new((k as f64 * 0.1).sin(), k as f64 * 0.02, 20.0),
            );
            let d = [s.theta[0] - before[0], s.theta[1] - before[1]];
            let wf = s.filtered_regressor;
            assert!((d[0] * wf[1] - d[1] * wf[0]).abs() < 1e-15);
        }
        assert_ne!(s.theta, [0.3, -0.2]);
    }

    /// One sample of each law against a hand computation, from hand-set filter states.
    #[test]
    fn one_sample_by_hand() {
        let dprime = regressor_model::<f64>().params().d;
        assert!(dprime > 0.0);
        for alg in [Algorithm::AugmentedError, Algorithm::Gradient] {
            let c = config::<f64>(100.0, alg);
            let mut s = AfcState::<f64, 2>::new([0.4, 0.1]);
            s.regressor_states = [[0.5, 0.0], [-0.25, 0.0]];
            s.command_state = [0.2, 0.0];
            let (y, alpha, omega) = (0.3, 1.1, 20.0);
            let u = c.update(&mut s, AfcInput::new(y, alpha, omega));
            let wf = [0.5 + dprime * alpha.cos(), -0.25 + dprime * alpha.sin()];
            let e = match alg {
                Algorithm::AugmentedError => y + wf[0] * 0.4 + wf[1] * 0.1 - 0.2,
                Algorithm::Gradient => y,
            };
            let n2 = wf[0] * wf[0] + wf[1] * wf[1];
            let kappa = (1.0 - (-0.1 * n2).exp()) / n2;
            let th = [0.4 - kappa * wf[0] * e, 0.1 - kappa * wf[1] * e];
            assert!((s.filtered_regressor[0] - wf[0]).abs() < 1e-15);
            assert!((s.error - e).abs() < 1e-15);
            assert!((s.theta[0] - th[0]).abs() < 1e-15 && (s.theta[1] - th[1]).abs() < 1e-15);
            // The command is evaluated half a sample ahead: α + ω h/2.
            let lead = alpha + omega * H / 2.0;
            assert!((u - (lead.cos() * th[0] + lead.sin() * th[1])).abs() < 1e-15);
        }
    }

    /// Drives the parameter form and the LTV form in the same closed loop (both see the
    /// output produced by the parameter form's commands) and returns the largest gap
    /// between their commands and between θ and Rᵀx_c, relative to the largest command
    /// and parameter norm (the gradient law diverges on this plant at this gain).
    fn ltv_gap<T: Float>(alg: Algorithm, theta0: [f64; 2], wrapped: bool) -> (f64, f64) {
        let c = config::<T>(100.0, alg);
        let th0 = [T::of(theta0[0]), T::of(theta0[1])];
        let profile = |k: usize| sweep(k as f64 * H, 3.0, 33.0, 1.5);
        let feed = |k: usize| {
            let (a, w) = profile(k);
            (if wrapped { wrap(a) } else { a }, w)
        };
        let mut a = AfcState::<T, 2>::new(th0);
        let ltv = LtvConfig::new(c);
        let mut b = LtvState::<T, 2>::new(th0);
        let (mut du, mut dth, mut umax, mut thmax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let mut plant = ExactPlant::<T>::new([0.8, -0.3]);
        for k in 0..6000 {
            let (alpha, omega) = feed(k);
            let y = plant.output(profile(k).0);
            let ua = c.update(&mut a, AfcInput::new(y, T::of(alpha), T::of(omega)));
            let ub = ltv.update(&mut b, AfcInput::new(y, T::of(alpha), T::of(omega)));
            plant.advance(profile(k).0, ua);
            umax = umax.max(ua.as_f64().abs());
            du = du.max((ua.as_f64() - ub.as_f64()).abs());
            let tb = b.theta();
            thmax = thmax.max(a.theta[0].as_f64().hypot(a.theta[1].as_f64()));
            dth = dth.max(
                (a.theta[0].as_f64() - tb[0].as_f64())
                    .abs()
                    .max((a.theta[1].as_f64() - tb[1].as_f64()).abs()),
            );
        }
        (du / umax, dth / thmax)
    }

    #[test]
    fn ltv_form_gives_the_same_command() {
        for alg in [Algorithm::AugmentedError, Algorithm::Gradient] {
            for wrapped in [false, true] {
                let (du, dth) = ltv_gap::<f64>(alg, [0.2, -0.7], wrapped);
                assert!(du < 1e-12 && dth < 1e-12, "{alg:?} f64: {du} {dth}");
                let (du, dth) = ltv_gap::<f32>(alg, [0.2, -0.7], wrapped);
                assert!(du < 2e-4 && dth < 2e-4, "{alg:?} f32: {du} {dth}");
            }
        }
    }

    #[test]
    fn wrap_maps_into_minus_pi_pi_and_keeps_the_angle() {
        let pi = core::f64::consts::PI;
        for x in [0.0, 1.0, -1.0, 3.0 * pi + 0.1, -7.0 * pi - 0.2, 1e4] {
            let w = wrap(x);
            assert!(w.abs() <= pi + 1e-12, "{x} → {w}");
            assert!((w.cos() - x.cos()).abs() < 1e-9 && (w.sin() - x.sin()).abs() < 1e-9);
        }
    }

    /// The gradient law at the paper's high gain diverges on this non-positive-real
    /// plant, while the augmented error law converges: the paper's Fig. 11 in miniature,
    /// at a constant frequency above the resonance.
    #[test]
    fn gradient_diverges_where_augmented_error_converges() {
        let omega = 30.0;
        let run = |alg| {
            let c = config::<f64>(100.0, alg);
            let mut plant = ExactPlant::<f64>::new([-1.0, 0.0]);
            let mut s = AfcState::<f64, 2>::default();
            let mut late: f64 = 0.0;
            for k in 0..20_000 {
                let a = omega * k as f64 * H;
                let y = plant.output(a);
                let u = c.update(&mut s, AfcInput::new(y, a, omega));
                plant.advance(a, u);
                if !y.is_finite() || y.abs() > 1e6 {
                    return f64::INFINITY;
                }
                if k >= 15_000 {
                    late = late.max(y.abs());
                }
            }
            late
        };
        let ae = run(Algorithm::AugmentedError);
        let gr = run(Algorithm::Gradient);
        // What remains is second order in h: the held mid-interval command against the
        // disturbance interpolated linearly, (ωh)² |P| ≈ 7e-4 at most.
        assert!(ae < 1e-4, "augmented error: late |y| = {ae}");
        assert!(gr > 1e3, "gradient: late |y| = {gr}");
    }

    /// The LTV state rotates θ(0) into x_c with the phase of its first sample, whatever
    /// that phase: started at α_0 = 1.7 rad, both forms give the same commands and
    /// telemetry θ from the first sample on (and θ(0) before it).
    #[test]
    fn ltv_state_starts_from_theta0_at_the_first_phase() {
        let c = config::<f64>(100.0, Algorithm::AugmentedError);
        let ltv = LtvConfig::from(c);
        let th0 = [0.2, -0.7];
        let mut a = AfcState::<f64, 2>::new(th0);
        let mut b = LtvState::<f64, 2>::new(th0);
        assert_eq!(b.theta(), th0);
        let mut plant = ExactPlant::<f64>::new([0.8, -0.3]);
        for k in 0..500 {
            let (alpha, omega) = (1.7 + 20.0 * k as f64 * H, 20.0);
            let y = plant.output(alpha);
            let ua = c.update(&mut a, AfcInput::new(y, alpha, omega));
            let ub = ltv.update(&mut b, AfcInput::new(y, alpha, omega));
            plant.advance(alpha, ua);
            assert!((ua - ub).abs() < 1e-12, "sample {k}: {ua} vs {ub}");
            let tb = b.theta();
            assert!((a.theta[0] - tb[0]).abs() < 1e-12 && (a.theta[1] - tb[1]).abs() < 1e-12);
        }
    }

    /// The telemetry reports the declared signals, in order, with the state's values.
    #[test]
    fn telemetry_reports_the_declared_signals() {
        let c = config::<f64>(100.0, Algorithm::AugmentedError);
        let mut s = AfcState::<f64, 2>::new([0.4, 0.1]);
        let u = c.update(&mut s, AfcInput::new(0.3, 1.1, 20.0));
        let mut got = Vec::new();
        c.telemetry(&s, &mut |signal, v| got.push((*signal, v)));
        let want = [
            s.theta[0],
            s.theta[1],
            s.error,
            s.filtered_regressor[0],
            s.filtered_regressor[1],
            s.estimate,
            u,
            20.0,
            0.0,
            0.0,
        ];
        assert_eq!(got.len(), AFC_SIGNALS.len());
        for ((signal, v), (declared, w)) in got.iter().zip(AFC_SIGNALS.iter().zip(want)) {
            assert_eq!((signal, *v), (declared, w));
        }
        let ltv = LtvConfig::new(c);
        let mut b = LtvState::<f64, 2>::new([0.4, 0.1]);
        let ub = ltv.update(&mut b, AfcInput::new(0.3, 1.1, 20.0));
        let mut names = Vec::new();
        let mut values = Vec::new();
        ltv.telemetry(&b, &mut |signal, v| {
            names.push(signal.name);
            values.push(v);
        });
        let declared: Vec<&str> = LTV_SIGNALS.iter().map(|s| s.name).collect();
        assert_eq!(names, declared);
        assert_eq!(values[7], ub);
        assert_eq!(values[8], 20.0);
    }

    /// The AFC of the robustness tests: the output's plausible range ±100 with at most
    /// 5000 per second (the exact plant's output moves by at most about 1.2 a sample), and
    /// `‖θ‖ ≤ 10` (the disturbance here has `‖θ*‖ = 0.85`).
    fn robust<T: Float>(alg: Algorithm) -> AfcConfig<T, 2> {
        let check = crate::fault::Plausibility::new(crate::fault::PlausibilityParams {
            min: T::of(-100.0),
            max: T::of(100.0),
            max_rate: T::of(5000.0),
        })
        .unwrap();
        config::<T>(100.0, alg)
            .with_plausibility(check)
            .with_theta_bound(T::of(10.0))
            .unwrap()
    }

    /// The closed loop on the exact plant, `θ* = (0.8, −0.3)` at 20 rad/s, from θ = θ*,
    /// with the outputs of samples `first…` corrupted, for either form.
    fn recovery<T: Float, C>(
        c: &C,
        state: C::State,
        first: usize,
        faults: &[crate::testing::Corruption],
    ) -> crate::testing::Recovery
    where
        C: Compensator<T, Input = AfcInput<T>>,
        C::State: Clone,
    {
        #[derive(Clone)]
        struct Loop<T: Float>(ExactPlant<T>, usize);
        let alpha = |k: usize| 20.0 * k as f64 * H;
        crate::testing::fault_recovery(
            c,
            state,
            Loop(ExactPlant::<T>::new([0.8, -0.3]), 0),
            |p: &Loop<T>, k| {
                AfcInput::new(p.0.output(alpha(k)), T::of(wrap(alpha(k))), T::of(20.0))
            },
            |input, corruption, before| AfcInput {
                output: T::of(corruption.apply(input.output.as_f64(), before.output.as_f64())),
                ..input
            },
            |p, u| {
                p.0.advance(alpha(p.1), u);
                p.1 += 1;
            },
            4000,
            first,
            faults,
        )
    }

    fn both_forms<T: Float>(
        c: AfcConfig<T, 2>,
        first: usize,
        faults: &[crate::testing::Corruption],
    ) -> [crate::testing::Recovery; 2] {
        let theta = [T::of(0.8), T::of(-0.3)];
        [
            recovery(&c, AfcState::new(theta), first, faults),
            recovery(&LtvConfig::new(c), LtvState::new(theta), first, faults),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]
        /// Any output at all, both forms, f32 and f64, default and robust: every command
        /// is finite.
        #[test]
        fn every_command_is_finite_whatever_the_output(
            (first, faults) in crate::testing::burst(500..1500, 80, crate::testing::anything()),
        ) {
            let alg = Algorithm::AugmentedError;
            for r in both_forms(config::<f64>(100.0, alg), first, &faults)
                .into_iter()
                .chain(both_forms(config::<f32>(100.0, alg), first, &faults))
                .chain(both_forms(robust::<f64>(alg), first, &faults))
                .chain(both_forms(robust::<f32>(alg), first, &faults))
            {
                prop_assert!(r.finite, "{r:?}");
            }
        }

        /// Faults the check tells and errors it cannot: both forms, f32 and f64, back
        /// within 1 % of the fault-free command within 0.5 s.
        #[test]
        fn recovers_from_any_fault_burst(
            (first, faults) in crate::testing::burst(
                1000..2000, 20, crate::testing::recoverable(150.0, 100.0, 0.01)),
        ) {
            let alg = Algorithm::AugmentedError;
            for r in both_forms(robust::<f64>(alg), first, &faults)
                .into_iter()
                .chain(both_forms(robust::<f32>(alg), first, &faults))
            {
                prop_assert!(r.finite && r.recovery <= 500, "{r:?}");
            }
        }
    }

    /// Issue 11: after one output of 10³⁰ the parameters stayed near 2.8e28 for good.
    /// Refused by a range; accepted but projected onto the ball, or leaked, θ returns.
    #[test]
    fn a_huge_output_no_longer_ruins_theta() {
        let run = |c: &AfcConfig<f64, 2>| {
            let mut plant = ExactPlant::<f64>::new([0.8, -0.3]);
            let mut s = AfcState::<f64, 2>::new([0.8, -0.3]);
            let mut peak: f64 = 0.0;
            for k in 0..20_000 {
                let a = 20.0 * k as f64 * H;
                let y = if k == 1000 { 1e30 } else { plant.output(a) };
                let u = c.update(&mut s, AfcInput::new(y, a, 20.0));
                plant.advance(a, u);
                peak = peak.max(s.theta[0].hypot(s.theta[1]));
            }
            ((s.theta[0] - 0.8).hypot(s.theta[1] + 0.3), peak)
        };
        let alg = Algorithm::AugmentedError;
        let (err, peak) = run(&config(100.0, alg));
        assert!(err > 1e20 && peak > 1e20, "unprotected: {err}");
        let (err, _) = run(&robust(alg));
        assert!(err < 1e-6, "refused: {err}");
        let bounded = config(100.0, alg).with_theta_bound(10.0).unwrap();
        let (err, peak) = run(&bounded);
        // Back at the rate of the law (Lemma 1 holds through the projection).
        assert!(
            err < 1e-2 && peak <= 10.0 + 1e-12,
            "projected: {err} {peak}"
        );
        // Leakage alone decays θ like e^{−σt}: from 2.8e28 that takes ln(2.8e28)/σ = 13 s
        // at σ = 5 1/s, and leaves the bias of the leakage (a shrunk θ*).
        let leaky = config(100.0, alg).with_leakage(5.0).unwrap();
        let (err, _) = run(&leaky);
        assert!(err < 0.5, "leakage: {err}");
    }

    /// Leakage trades the exactness of Lemma 1 for boundedness: at a constant frequency
    /// the parameters settle at θ* shrunk by about ρ/(ρ + σ), ρ the averaged rate
    /// g|P̂(jω)|²/2 of the law.
    #[test]
    fn leakage_shrinks_the_parameters_as_averaging_predicts() {
        let (omega, gain, sigma) = (15.0, 0.2, 0.5);
        let c = config::<f64>(gain, Algorithm::AugmentedError)
            .with_leakage(sigma)
            .unwrap();
        let mut plant = ExactPlant::<f64>::new([1.0, 0.0]);
        let mut s = AfcState::<f64, 2>::default();
        let mut mean = [0.0; 2];
        let n = 40_000;
        for k in 0..n {
            let a = omega * k as f64 * H;
            let y = plant.output(a);
            let u = c.update(&mut s, AfcInput::new(y, a, omega));
            plant.advance(a, u);
            if k >= n / 2 {
                mean[0] += s.theta[0] / (n / 2) as f64;
                mean[1] += s.theta[1] / (n / 2) as f64;
            }
        }
        let mag2 = 400.0f64.powi(2) / ((400.0 - omega * omega).powi(2) + (4.0 * omega).powi(2));
        let rho = gain * mag2 / 2.0;
        let shrink = mean[0].hypot(mean[1]);
        assert!(
            (shrink - rho / (rho + sigma)).abs() < 0.05,
            "|θ| = {shrink}, predicted {}",
            rho / (rho + sigma)
        );
    }

    #[test]
    fn refuses_bad_bounds() {
        let c = config::<f64>(100.0, Algorithm::AugmentedError);
        assert_eq!(c.with_theta_bound(0.0).unwrap_err().field(), "theta_bound");
        assert_eq!(
            c.with_theta_bound(f64::NAN).unwrap_err().field(),
            "theta_bound"
        );
        assert_eq!(c.with_leakage(-1.0).unwrap_err().field(), "leakage");
        assert!(c.with_theta_bound(f64::INFINITY).is_ok());
    }
}
