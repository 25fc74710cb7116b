//! Ordinary differential equation solvers for the continuous-time plants.
//!
//! Four integrators, written here because the crates that offer them either pull a
//! second linear-algebra stack or allocate at every step:
//!
//! * [`Rk4`] — the classical fourth-order Runge–Kutta method with a fixed step: local
//!   error `O(h⁵)`, global error `O(h⁴)` (tested below). The sampled-data loop uses it
//!   with a fixed number of substeps per sample, so that each sample lands exactly on
//!   its time.
//! * [`DormandPrince`] — the embedded 5(4) pair of Dormand & Prince (1980) with
//!   first-same-as-last evaluation and the standard step-size controller: the general
//!   adaptive method, and the tight reference the others are checked against. On a
//!   stiff plant it is held at its stability limit (`|λ| h ≲ 3.3`).
//! * [`ExponentialRk4`] — the exponential RK4 of Cox & Matthews (2002) with an
//!   embedded third-order estimate, for plants that declare a stiff linear rate per
//!   state ([`Rhs::stiff_rates`]): the stiff part is integrated exactly, so the step
//!   follows the slow dynamics (the rig's LuGre bristles, relaxing at 27 000 1/s).
//! * [`LinearExact`] — for a linear time-invariant system that declares its matrix
//!   ([`Rhs::linear_part`]): the matrix exponential for the state and three-point
//!   Gauss–Legendre quadrature of the time-varying forcing, order 6, three evaluations
//!   a step and no step-size control (the AFC paper's two-mass plant).
//!
//! A system is a closure `f(t, x, dx)` writing `dx/dt` into `dx`, or any [`Rhs`].
//! Scratch space is allocated once, when the solver is built.

use thiserror::Error;

mod linear;

pub use linear::{LENGTH_TOLERANCE, LinearExact};

/// A right-hand side `dx/dt = f(t, x)`.
pub trait Rhs {
    /// Writes `f(t, x)` into `dx`.
    fn eval(&mut self, t: f64, x: &[f64], dx: &mut [f64]);

    /// The stiff linear rates `λ_i ≥ 0` at `(t, x)`: `dx_i/dt = −λ_i x_i + N_i(t, x)` with
    /// `N_i` not stiff, for the exponential integrator ([`ExponentialRk4`]), which holds
    /// them over a step. The default, all zero, says nothing is stiff.
    fn stiff_rates(&mut self, t: f64, x: &[f64], rates: &mut [f64]) {
        let _ = (t, x);
        rates.fill(0.0);
    }

    /// The constant matrix `A` (row-major, `n × n`) when `f(t, x) = A x + f(t, 0)`: the
    /// system is linear and time-invariant in the state, whatever its forcing `f(t, 0)`
    /// does in time. For the exact integrator ([`LinearExact`]); the default, `None`,
    /// declares nothing.
    fn linear_part(&self) -> Option<&[f64]> {
        None
    }

    /// The forcing `f(t, 0)` of a system with a [`Rhs::linear_part`], into `dx`; `zero` is
    /// the zero state. The default evaluates `f` there; a system that knows its forcing
    /// apart from `A x` can skip the product with the zero state.
    fn forcing(&mut self, t: f64, zero: &[f64], dx: &mut [f64]) {
        self.eval(t, zero, dx);
    }
}

impl<F: FnMut(f64, &[f64], &mut [f64])> Rhs for F {
    fn eval(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        self(t, x, dx)
    }
}

/// Why an integration stopped.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OdeError {
    /// The adaptive controller asked for a step below the smallest allowed.
    #[error(
        "step size fell below {min_step:e} s at t = {t} s (the system may be too stiff or singular)"
    )]
    StepTooSmall {
        /// Time reached.
        t: f64,
        /// The floor that was hit.
        min_step: f64,
    },
    /// The state became NaN or infinite.
    #[error("the state became non-finite at t = {t} s")]
    NonFinite {
        /// Time reached.
        t: f64,
    },
    /// The exact integrator was given a system that declares no constant `A`.
    #[error(
        "the exact integrator needs a linear time-invariant plant (dx/dt = A x + g(t)); this one is not"
    )]
    NotLinear,
    /// A matrix exponential of the exact integrator is out of range.
    #[error(
        "the matrix exponential of A times the step (one-norm {norm:e}) is beyond the supported {max:e}: the step is too long for the plant's fastest mode",
        max = eccentric_design::lti::MAX_EXPONENT_NORM
    )]
    Exponential {
        /// One-norm of `A` times the step.
        norm: f64,
    },
}

/// Classical fixed-step Runge–Kutta of order 4.
#[derive(Debug, Clone)]
pub struct Rk4 {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk4 {
    /// Scratch for a system of `n` states.
    pub fn new(n: usize) -> Self {
        Self {
            k1: vec![0.0; n],
            k2: vec![0.0; n],
            k3: vec![0.0; n],
            k4: vec![0.0; n],
            tmp: vec![0.0; n],
        }
    }

    /// One step of length `h` from `(t, x)`; `x` is overwritten with the state at `t + h`.
    pub fn step(&mut self, f: &mut impl Rhs, t: f64, x: &mut [f64], h: f64) {
        f.eval(t, x, &mut self.k1);
        self.later_stages(f, t, x, h);
    }

    /// [`Rk4::step`] from a state whose derivative `dx0 = f(t, x)` the caller has already
    /// evaluated: the same result, bit for bit, with one evaluation fewer.
    pub fn step_with_derivative(
        &mut self,
        f: &mut impl Rhs,
        t: f64,
        x: &mut [f64],
        dx0: &[f64],
        h: f64,
    ) {
        self.k1.copy_from_slice(dx0);
        self.later_stages(f, t, x, h);
    }

    /// Stages 2–4 and the update, with `k1` in place.
    fn later_stages(&mut self, f: &mut impl Rhs, t: f64, x: &mut [f64], h: f64) {
        axpy(&mut self.tmp, x, 0.5 * h, &self.k1);
        f.eval(t + 0.5 * h, &self.tmp, &mut self.k2);
        axpy(&mut self.tmp, x, 0.5 * h, &self.k2);
        f.eval(t + 0.5 * h, &self.tmp, &mut self.k3);
        axpy(&mut self.tmp, x, h, &self.k3);
        f.eval(t + h, &self.tmp, &mut self.k4);
        let ks = self.k1.iter().zip(&self.k2).zip(&self.k3).zip(&self.k4);
        for (xi, (((a, b), c), d)) in x.iter_mut().zip(ks) {
            *xi += h / 6.0 * (a + 2.0 * b + 2.0 * c + d);
        }
    }

    /// `steps` equal steps from `t0` to `t1`.
    pub fn advance(&mut self, f: &mut impl Rhs, t0: f64, t1: f64, x: &mut [f64], steps: u32) {
        let h = (t1 - t0) / f64::from(steps);
        for j in 0..steps {
            self.step(f, t0 + f64::from(j) * h, x, h);
        }
    }
}

/// The standard step-size controller's factor `clamp(0.9 · err^(−p), 0.2, 5)` for an
/// error norm `err ≥ 0` (finite), `p = 1/(q + 1)` for an embedded estimate of order `q`.
///
/// The power is skipped where the clamp's upper bound decides the factor: `0.9 err^(−p)`
/// exceeds 5 for every `err < (0.9/5)^(1/p)` (1.9·10⁻⁴ for `p = 1/5`, 1.05·10⁻³ for
/// `p = 1/4`), so below `saturated_below`, about half that, the factor is 5 exactly and
/// no bit changes (tested). A sample-bounded step (one step a millisecond at rtol 1e-12)
/// often has such an error, and `pow` was 3 % of `eccentric reproduce`.
fn controller_factor(err: f64, p: f64, saturated_below: f64) -> f64 {
    if err < saturated_below {
        5.0
    } else {
        (0.9 * err.powf(-p)).clamp(0.2, 5.0)
    }
}

/// [`controller_factor`]'s shortcut for Dormand–Prince (`p = 1/5`).
const DOPRI_SATURATED_BELOW: f64 = 1e-4;
/// [`controller_factor`]'s shortcut for ETDRK4's third-order estimate (`p = 1/4`).
const ETDRK4_SATURATED_BELOW: f64 = 5e-4;

/// Below this error the factor is at least 1: `0.9 err^(−1/5) ≥ 1` for every
/// `err ≤ 0.9⁵ = 0.59049`, and 0.59 keeps a margin of 8·10⁻⁴ relative, far beyond
/// `pow`'s rounding (tested). The last step of a span, cut short to end it, keeps the
/// solver's step for the next span unless the factor is below 1, so there the power
/// is taken only above this error: a span shorter than the solver's step (a sampled
/// loop at 1 ms, the dense trace) ends every step that way, and `pow` was 3 % of
/// `eccentric reproduce`'s time.
const DOPRI_GROWS_BELOW: f64 = 0.59;
/// The same for ETDRK4: `0.9 err^(−1/4) ≥ 1` for `err ≤ 0.9⁴ = 0.6561`.
const ETDRK4_GROWS_BELOW: f64 = 0.656;

/// An adaptive method's step-size control: [`controller_factor`]'s exponent and
/// shortcut, and the error below which the factor cannot shrink the step.
struct StepControl {
    p: f64,
    saturated_below: f64,
    grows_below: f64,
}

/// Dormand–Prince 5(4).
const DOPRI_CONTROL: StepControl = StepControl {
    p: 0.2,
    saturated_below: DOPRI_SATURATED_BELOW,
    grows_below: DOPRI_GROWS_BELOW,
};
/// ETDRK4 with its third-order estimate.
const ETDRK4_CONTROL: StepControl = StepControl {
    p: 0.25,
    saturated_below: ETDRK4_SATURATED_BELOW,
    grows_below: ETDRK4_GROWS_BELOW,
};

impl StepControl {
    /// The factor for the next try after a step of error `err`.
    fn factor(&self, err: f64) -> f64 {
        controller_factor(err, self.p, self.saturated_below)
    }

    /// The solver's next step after an accepted step `h` of error `err`, or `None` to
    /// keep its step as it was. A span's `last` step, cut short to end the span, keeps
    /// the step it cut short unless the error asks for a smaller one, which it cannot
    /// below `grows_below`: there the factor (a `pow`) is not computed.
    fn after_accepted(&self, h: f64, err: f64, last: bool) -> Option<f64> {
        if last && err < self.grows_below {
            return None;
        }
        let factor = self.factor(err);
        (!last || factor < 1.0).then_some(h * factor)
    }
}

/// `out = x + a · k`.
fn axpy(out: &mut [f64], x: &[f64], a: f64, k: &[f64]) {
    for ((o, xi), ki) in out.iter_mut().zip(x).zip(k) {
        *o = xi + a * ki;
    }
}

// Dormand–Prince 5(4) tableau.
const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Fifth-order weights minus the embedded fourth-order ones.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// Adaptive Dormand–Prince 5(4) with error-per-step control.
///
/// A step is accepted when the weighted RMS of the error estimate,
/// `‖e_i / (atol + rtol · max(|x_i|, |x_new,i|))‖`, is at most 1; the next step is
/// `h · clamp(0.9 · err^(−1/5), 0.2, 5)`. The last accepted step size carries over to the
/// next call, so a simulation that calls [`DormandPrince::advance`] once per sample does
/// not restart the controller each time.
#[derive(Debug, Clone)]
pub struct DormandPrince {
    k: [Vec<f64>; 7],
    tmp: Vec<f64>,
    next: Vec<f64>,
    rtol: f64,
    atol: f64,
    max_step: f64,
    min_step: f64,
    h: f64,
    fsal_valid: bool,
    /// The time at which the first-same-as-last stage `k[0]` was evaluated by the last
    /// accepted step (NaN when none is held).
    fsal_time: f64,
    steps: u64,
    rejected: u64,
}

impl DormandPrince {
    /// Scratch for `n` states with the given tolerances and largest step (s).
    pub fn new(n: usize, rtol: f64, atol: f64, max_step: f64) -> Self {
        Self {
            k: std::array::from_fn(|_| vec![0.0; n]),
            tmp: vec![0.0; n],
            next: vec![0.0; n],
            rtol,
            atol,
            max_step,
            min_step: 1e-14,
            h: max_step.min(1e-4),
            fsal_valid: false,
            fsal_time: f64::NAN,
            steps: 0,
            rejected: 0,
        }
    }

    /// Accepted and rejected steps so far.
    pub fn step_counts(&self) -> (u64, u64) {
        (self.steps, self.rejected)
    }

    /// `f(t, x)` at the end of the last call, if its last stage was evaluated at exactly
    /// `t` (the end of the span, unless the span's end rounded differently): what a
    /// caller holding the same right-hand side would evaluate next, bit for bit.
    pub fn derivative_at_end(&self, t: f64) -> Option<&[f64]> {
        (self.fsal_valid && self.fsal_time == t).then_some(&self.k[0][..])
    }

    /// Integrates from `t0` to exactly `t1`, overwriting `x`.
    ///
    /// The right-hand side may change between calls (a held command), so the
    /// first-same-as-last stage is not reused across calls.
    pub fn advance(
        &mut self,
        f: &mut impl Rhs,
        t0: f64,
        t1: f64,
        x: &mut [f64],
    ) -> Result<(), OdeError> {
        self.fsal_valid = false;
        self.integrate(f, t0, t1, x)
    }

    /// [`DormandPrince::advance`] from a state whose derivative `dx0 = f(t0, x)` the
    /// caller has already evaluated: the same result, bit for bit, with one evaluation
    /// fewer.
    pub fn advance_with_derivative(
        &mut self,
        f: &mut impl Rhs,
        t0: f64,
        t1: f64,
        x: &mut [f64],
        dx0: &[f64],
    ) -> Result<(), OdeError> {
        self.k[0].copy_from_slice(dx0);
        self.fsal_valid = true;
        self.integrate(f, t0, t1, x)
    }

    /// Integrates on stage vectors of the state's size: on the stack for the small
    /// systems that most runs integrate (a rotor's two states, the rig's three), where
    /// the loops over a known length unroll and the stage sums lose their per-element
    /// bookkeeping (about 1.4 thousand instructions a step at two states, against the
    /// plant's six evaluations); on the scratch vectors otherwise. Both run the same
    /// code, [`DormandPrince::integrate_on`]: the same sums in the same order, so the
    /// same bits.
    fn integrate(
        &mut self,
        f: &mut impl Rhs,
        t0: f64,
        t1: f64,
        x: &mut [f64],
    ) -> Result<(), OdeError> {
        match x.len() {
            1 => self.integrate_fixed::<1>(f, t0, t1, x),
            2 => self.integrate_fixed::<2>(f, t0, t1, x),
            3 => self.integrate_fixed::<3>(f, t0, t1, x),
            4 => self.integrate_fixed::<4>(f, t0, t1, x),
            _ => self.integrate_on_vectors(f, t0, t1, x),
        }
    }

    /// [`DormandPrince::integrate`] on the scratch vectors whatever the size.
    fn integrate_on_vectors(
        &mut self,
        f: &mut impl Rhs,
        t0: f64,
        t1: f64,
        x: &mut [f64],
    ) -> Result<(), OdeError> {
        let mut stages = Stages {
            k: core::mem::take(&mut self.k),
            tmp: core::mem::take(&mut self.tmp),
            next: core::mem::take(&mut self.next),
        };
        let result = self.integrate_on(&mut stages, f, t0, t1, x);
        self.k = stages.k;
        self.tmp = stages.tmp;
        self.next = stages.next;
        result
    }

    fn integrate_fixed<const N: usize>(
        &mut self,
        f: &mut impl Rhs,
        t0: f64,
        t1: f64,
        x: &mut [f64],
    ) -> Result<(), OdeError> {
        let mut stages = Stages {
            k: [[0.0; N]; 7],
            tmp: [0.0; N],
            next: [0.0; N],
        };
        // The first stage is what carries between calls (first same as last).
        stages.k[0].copy_from_slice(&self.k[0]);
        let result = self.integrate_on(&mut stages, f, t0, t1, x);
        self.k[0].copy_from_slice(&stages.k[0]);
        result
    }

    // The stages combine seven arrays element by element; indices read clearest.
    #[allow(clippy::needless_range_loop)]
    fn integrate_on<B: AsRef<[f64]> + AsMut<[f64]>>(
        &mut self,
        st: &mut Stages<B>,
        f: &mut impl Rhs,
        t0: f64,
        t1: f64,
        x: &mut [f64],
    ) -> Result<(), OdeError> {
        let n = x.len();
        let mut t = t0;
        self.fsal_time = f64::NAN;
        while t < t1 {
            let mut h = self.h.min(self.max_step);
            let last = t + h >= t1 || (t1 - (t + h)) < 1e-12 * t1.abs().max(1.0);
            if last {
                h = t1 - t;
            }
            if !self.fsal_valid {
                f.eval(t, x, st.k[0].as_mut());
            }
            for s in 1..7 {
                // Stage by stage over whole arrays (the same sums in the same order as
                // element by element, so bit for bit the same), which the compiler
                // compiles without a bounds check per term.
                let tmp = &mut st.tmp.as_mut()[..n];
                tmp.copy_from_slice(x);
                for (a, kj) in A[s].iter().zip(&st.k).take(s) {
                    let ha = h * a;
                    for (t, k) in tmp.iter_mut().zip(&kj.as_ref()[..n]) {
                        *t += ha * k;
                    }
                }
                let (_, rest) = st.k.split_at_mut(s);
                f.eval(t + C[s] * h, st.tmp.as_ref(), rest[0].as_mut());
                if s == 6 {
                    st.next.as_mut().copy_from_slice(st.tmp.as_ref());
                }
            }
            let next = st.next.as_ref();
            let mut err = 0.0;
            for i in 0..n {
                let mut e = 0.0;
                for (s, es) in E.iter().enumerate() {
                    e += es * st.k[s].as_ref()[i];
                }
                let scale = self.atol + self.rtol * x[i].abs().max(next[i].abs());
                err += (h * e / scale).powi(2);
            }
            let err = (err / n.max(1) as f64).sqrt();
            if !err.is_finite() {
                if h <= self.min_step {
                    return Err(OdeError::NonFinite { t });
                }
                self.h = h * 0.1;
                self.rejected += 1;
                // k[0] still holds f(t, x): only the later stages were overwritten.
                self.fsal_valid = true;
                continue;
            }
            if err <= 1.0 {
                self.fsal_time = t + C[6] * h;
                t = if last { t1 } else { t + h };
                x.copy_from_slice(next);
                // FSAL: the seventh stage is f at the new point.
                let (k0, rest) = st.k.split_at_mut(1);
                k0[0].as_mut().copy_from_slice(rest[5].as_ref());
                self.fsal_valid = true;
                self.steps += 1;
                if let Some(next) = DOPRI_CONTROL.after_accepted(h, err, last) {
                    self.h = next;
                }
            } else {
                self.rejected += 1;
                self.fsal_valid = true;
                self.h = h * DOPRI_CONTROL.factor(err);
                if self.h < self.min_step {
                    return Err(OdeError::StepTooSmall {
                        t,
                        min_step: self.min_step,
                    });
                }
            }
        }
        Ok(())
    }
}

/// Dormand–Prince's stage vectors for one call: arrays for a small system, the solver's
/// scratch vectors otherwise.
struct Stages<B> {
    k: [B; 7],
    tmp: B,
    next: B,
}

/// The exponential fourth-order Runge–Kutta method of Cox & Matthews (2002, "ETDRK4"),
/// with the stiff linear part diagonal and held over each step, and an embedded
/// third-order estimate for an adaptive step.
///
/// With `L = −diag(λ_i)` from [`Rhs::stiff_rates`] at the step's start and
/// `N(t, x) = f(t, x) − L x`, one step of length `h` is, component by component
/// (`z = L_ii h`, `φ1(z) = (e^z − 1)/z`, `φ2 = (e^z − 1 − z)/z²`,
/// `φ3 = (e^z − 1 − z − z²/2)/z³`):
///
/// ```text
/// a = e^{z/2} x + (h/2) φ1(z/2) N(t, x)
/// b = e^{z/2} x + (h/2) φ1(z/2) N(t + h/2, a)
/// c = e^{z/2} a + (h/2) φ1(z/2) (2 N(t + h/2, b) − N(t, x))
/// x(t + h) ≈ e^z x + h [(φ1 − 3φ2 + 4φ3) N_x + 2 (φ2 − 2φ3)(N_a + N_b) + (4φ3 − φ2) N_c]
/// ```
///
/// A component with `λ = 0` is advanced by the classical RK4 exactly (the weights tend
/// to `h/6, h/3, h/3, h/6`), so for a right-hand side without stiff rates this is
/// [`Rk4`] (to rounding). A stiff component is integrated exactly while `N` is constant
/// — a bristle state at its steady deflection stays there — and stably however large
/// `λ h`. (A stiff component *driven* away from its fixed point loses order in the
/// stiff limit, as Cox–Matthews' method does: the method suits states that sit at a
/// slowly moving equilibrium, as the rig's bristles do at speed.)
///
/// **Step control.** The error is estimated from one more evaluation, at the new state:
/// `e_i = w_i (N_c − N(t + h, x(t + h)))_i` with `w_i` the last weight (`h/6` for a
/// non-stiff component, where this is the embedded third-order formula
/// `(k1 + 2k2 + 2k3 + k5)/6` of classical RK4 with `k5 = f(t + h, x(t + h))`); a step is
/// accepted when `‖e_i / (atol + rtol max(|x_i|, |x_new,i|))‖_RMS ≤ 1`, and the next step
/// is `h · clamp(0.9 err^(−1/4), 0.2, 5)`, at most `max_step`. The extra evaluation is
/// the next step's first stage, so a step costs four evaluations once the step size
/// has settled, five when it ends a call (the sampled loop's command changes there).
/// The last accepted step carries over between calls.
#[derive(Debug, Clone)]
pub struct ExponentialRk4 {
    rates: Vec<f64>,
    /// Per component: `e^{z/2}`, `(h/2) φ1(z/2)`, `e^z` and the three final weights.
    coef: Vec<[f64; 6]>,
    /// `f(t, x)` at the step's start.
    f0: Vec<f64>,
    nx: Vec<f64>,
    na: Vec<f64>,
    nb: Vec<f64>,
    nc: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    next: Vec<f64>,
    fnext: Vec<f64>,
    /// The time at which `f0` was evaluated as the last accepted step's `fnext` (NaN when
    /// none is held).
    f0_time: f64,
    rtol: f64,
    atol: f64,
    max_step: f64,
    min_step: f64,
    h: f64,
    steps: u64,
    rejected: u64,
    evaluations: u64,
}

/// `(φ1, φ2, φ3)(z)` for `z ≤ 0`: by their Taylor series near 0, where the closed forms
/// cancel, and by the closed forms elsewhere.
#[cfg(test)]
fn phi123(z: f64) -> (f64, f64, f64) {
    phi123_from(z, z.exp_m1())
}

/// [`phi123`] with `e^z − 1` given (used only where `|z| ≥ 0.5`, by the closed forms).
fn phi123_from(z: f64, em1: f64) -> (f64, f64, f64) {
    if z == 0.0 {
        (1.0, 0.5, 1.0 / 6.0)
    } else if z.abs() < 0.5 {
        // φ_k(z) = Σ_j z^j / (j + k)!; 14 terms reach ε at |z| = 0.5.
        let (mut p1, mut p2, mut p3) = (0.0, 0.0, 0.0);
        let mut term = 1.0; // z^j / j!
        for j in 0..14 {
            let jf = f64::from(j);
            p1 += term / (jf + 1.0);
            p2 += term / ((jf + 1.0) * (jf + 2.0));
            p3 += term / ((jf + 1.0) * (jf + 2.0) * (jf + 3.0));
            term *= z / (jf + 1.0);
        }
        (p1, p2, p3)
    } else {
        let p1 = em1 / z;
        let p2 = (em1 - z) / (z * z);
        let p3 = (em1 - z - 0.5 * z * z) / (z * z * z);
        (p1, p2, p3)
    }
}

impl ExponentialRk4 {
    /// Scratch for `n` states with the given tolerances and largest step (s).
    pub fn new(n: usize, rtol: f64, atol: f64, max_step: f64) -> Self {
        let v = || vec![0.0; n];
        Self {
            rates: v(),
            coef: vec![[0.0; 6]; n],
            f0: v(),
            nx: v(),
            na: v(),
            nb: v(),
            nc: v(),
            a: v(),
            b: v(),
            c: v(),
            next: v(),
            fnext: v(),
            f0_time: f64::NAN,
            rtol,
            atol,
            max_step,
            min_step: 1e-14,
            // As Dormand–Prince: a first step short enough to see an initial layer.
            h: max_step.min(1e-4),
            steps: 0,
            rejected: 0,
            evaluations: 0,
        }
    }

    /// The method with the fixed step `h` (no tolerance rejects a step), for a fixed
    /// step's order and cost.
    pub fn fixed_step(n: usize, h: f64) -> Self {
        Self {
            h,
            ..Self::new(n, f64::INFINITY, f64::INFINITY, h)
        }
    }

    /// Accepted steps, rejected steps and evaluations of `f` so far.
    pub fn counts(&self) -> (u64, u64, u64) {
        (self.steps, self.rejected, self.evaluations)
    }

    /// `f(t, x)` at the end of the last call, as [`DormandPrince::derivative_at_end`].
    pub fn derivative_at_end(&self, t: f64) -> Option<&[f64]> {
        (self.f0_time == t).then_some(&self.f0[..])
    }

    /// Integrates from `t0` to exactly `t1`, overwriting `x`.
    pub fn advance(
        &mut self,
        f: &mut impl Rhs,
        t0: f64,
        t1: f64,
        x: &mut [f64],
    ) -> Result<(), OdeError> {
        f.eval(t0, x, &mut self.f0);
        self.evaluations += 1;
        self.integrate(f, t0, t1, x)
    }

    /// [`ExponentialRk4::advance`] from a state whose derivative `dx0 = f(t0, x)` the
    /// caller has already evaluated: the same result, bit for bit, with one evaluation
    /// fewer.
    pub fn advance_with_derivative(
        &mut self,
        f: &mut impl Rhs,
        t0: f64,
        t1: f64,
        x: &mut [f64],
        dx0: &[f64],
    ) -> Result<(), OdeError> {
        self.f0.copy_from_slice(dx0);
        self.integrate(f, t0, t1, x)
    }

    /// The steps from `t0` to `t1`, `f0` holding `f(t0, x)`.
    fn integrate(
        &mut self,
        f: &mut impl Rhs,
        t0: f64,
        t1: f64,
        x: &mut [f64],
    ) -> Result<(), OdeError> {
        let mut t = t0;
        self.f0_time = f64::NAN;
        while t < t1 {
            let mut h = self.h.min(self.max_step);
            let last = t + h >= t1 || (t1 - (t + h)) < 1e-12 * t1.abs().max(1.0);
            if last {
                h = t1 - t;
            }
            f.stiff_rates(t, x, &mut self.rates);
            self.stages(f, t, x, h);
            let err = self.error_norm(x);
            if !err.is_finite() {
                if h <= self.min_step {
                    return Err(OdeError::NonFinite { t });
                }
                self.h = h * 0.1;
                self.rejected += 1;
                continue;
            }
            if err <= 1.0 {
                // `stages` evaluated `fnext` at `t + h`.
                self.f0_time = t + h;
                t = if last { t1 } else { t + h };
                x.copy_from_slice(&self.next);
                // The error estimate's evaluation is the next step's first stage.
                self.f0.copy_from_slice(&self.fnext);
                self.steps += 1;
                if let Some(next) = ETDRK4_CONTROL.after_accepted(h, err, last) {
                    self.h = next;
                }
            } else {
                self.rejected += 1;
                self.h = h * ETDRK4_CONTROL.factor(err);
                if self.h < self.min_step {
                    return Err(OdeError::StepTooSmall {
                        t,
                        min_step: self.min_step,
                    });
                }
            }
        }
        Ok(())
    }

    /// `N = f + λ x` at `(t, y)` into `out`.
    fn nonlinear(f: &mut impl Rhs, rates: &[f64], t: f64, y: &[f64], out: &mut [f64]) {
        f.eval(t, y, out);
        for ((o, r), yi) in out.iter_mut().zip(rates).zip(y) {
            *o += r * yi;
        }
    }

    /// One step of length `h` from `(t, x)` with the rates in `rates`: the new state
    /// into `next`, `f` there into `fnext`.
    // Stage arithmetic across several arrays; indices read clearest.
    #[allow(clippy::needless_range_loop)]
    fn stages(&mut self, f: &mut impl Rhs, t: f64, x: &[f64], h: f64) {
        let n = x.len();
        for (c, &r) in self.coef.iter_mut().zip(&self.rates) {
            *c = if r == 0.0 {
                // The limit of the weights below: classical RK4.
                [1.0, 0.5 * h, 1.0, h / 6.0, h / 3.0, h / 6.0]
            } else {
                let z = -r * h;
                // φ1 by expm1 has no cancellation: only φ2, φ3 need the series. One
                // transcendental a component: e^z = (e^{z/2})² and
                // e^z − 1 = (e^{z/2} − 1)(e^{z/2} + 1), a product of a small number and
                // one in [1, 2] for z ≤ 0, so no cancellation either (and no underflow
                // of `exp` itself, whose slow path a very stiff component used to take).
                let half = (0.5 * z).exp_m1();
                let e_half = half + 1.0;
                let (p1, p2, p3) = phi123_from(z, half * (half + 2.0));
                [
                    e_half,
                    h * half / z,
                    e_half * e_half,
                    h * (p1 - 3.0 * p2 + 4.0 * p3),
                    h * 2.0 * (p2 - 2.0 * p3),
                    h * (4.0 * p3 - p2),
                ]
            };
        }
        let half = t + 0.5 * h;
        for i in 0..n {
            self.nx[i] = self.f0[i] + self.rates[i] * x[i];
            self.a[i] = self.coef[i][0] * x[i] + self.coef[i][1] * self.nx[i];
        }
        Self::nonlinear(f, &self.rates, half, &self.a, &mut self.na);
        for i in 0..n {
            self.b[i] = self.coef[i][0] * x[i] + self.coef[i][1] * self.na[i];
        }
        Self::nonlinear(f, &self.rates, half, &self.b, &mut self.nb);
        for i in 0..n {
            let c = &self.coef[i];
            self.c[i] = c[0] * self.a[i] + c[1] * (2.0 * self.nb[i] - self.nx[i]);
        }
        Self::nonlinear(f, &self.rates, t + h, &self.c, &mut self.nc);
        for i in 0..n {
            let c = &self.coef[i];
            self.next[i] = c[2] * x[i]
                + c[3] * self.nx[i]
                + c[4] * (self.na[i] + self.nb[i])
                + c[5] * self.nc[i];
        }
        f.eval(t + h, &self.next, &mut self.fnext);
        self.evaluations += 4;
    }

    /// The weighted RMS of the error estimate `w (N_c − N(t + h, x_new))`.
    // Five arrays element by element; indices read clearest.
    #[allow(clippy::needless_range_loop)]
    fn error_norm(&self, x: &[f64]) -> f64 {
        let mut sum = 0.0;
        for i in 0..x.len() {
            let n_new = self.fnext[i] + self.rates[i] * self.next[i];
            let e = self.coef[i][5] * (self.nc[i] - n_new);
            let scale = self.atol + self.rtol * x[i].abs().max(self.next[i].abs());
            sum += (e / scale).powi(2);
        }
        (sum / x.len().max(1) as f64).sqrt()
    }
}

/// Which integrator advances the plant between samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Fixed-step RK4 with this many steps per sample interval.
    Rk4 {
        /// Steps per sample interval (at least 1).
        substeps: u32,
    },
    /// Adaptive Dormand–Prince 5(4).
    DormandPrince {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
        /// Largest step (s).
        max_step: f64,
    },
    /// Adaptive exponential RK4 ([`ExponentialRk4`]), for plants that declare their
    /// stiff rates.
    ExponentialRk4 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
        /// Largest step (s).
        max_step: f64,
    },
    /// The exact step of a linear time-invariant plant ([`LinearExact`]), for plants
    /// that declare their matrix.
    LinearExact {
        /// Steps per sample interval (at least 1).
        substeps: u32,
    },
}

impl Default for Integrator {
    fn default() -> Self {
        Integrator::Rk4 { substeps: 10 }
    }
}

/// An [`Integrator`] with its scratch space, sized for one system.
#[derive(Debug, Clone)]
pub enum Solver {
    /// Fixed-step RK4.
    Rk4 {
        /// Scratch.
        rk4: Rk4,
        /// Steps per call.
        substeps: u32,
    },
    /// Adaptive Dormand–Prince.
    DormandPrince(DormandPrince),
    /// Adaptive exponential RK4.
    ExponentialRk4(ExponentialRk4),
    /// The exact linear step.
    LinearExact(LinearExact),
}

impl Solver {
    /// Scratch for `n` states.
    pub fn new(integrator: Integrator, n: usize) -> Self {
        match integrator {
            Integrator::Rk4 { substeps } => Solver::Rk4 {
                rk4: Rk4::new(n),
                substeps: substeps.max(1),
            },
            Integrator::DormandPrince {
                rtol,
                atol,
                max_step,
            } => Solver::DormandPrince(DormandPrince::new(n, rtol, atol, max_step)),
            Integrator::ExponentialRk4 {
                rtol,
                atol,
                max_step,
            } => Solver::ExponentialRk4(ExponentialRk4::new(n, rtol, atol, max_step)),
            Integrator::LinearExact { substeps } => {
                Solver::LinearExact(LinearExact::new(n, substeps))
            }
        }
    }

    /// `f(t, x)` as the last call's final stage evaluated it, when that stage was at
    /// exactly `t` and `x` is the state the call returned, for a caller whose right-hand
    /// side has not changed since (the angle loop's spans within one sample interval).
    /// RK4 and the exact linear step keep no such stage.
    pub fn derivative_at_end(&self, t: f64) -> Option<&[f64]> {
        match self {
            Solver::Rk4 { .. } | Solver::LinearExact(_) => None,
            Solver::DormandPrince(dp) => dp.derivative_at_end(t),
            Solver::ExponentialRk4(e) => e.derivative_at_end(t),
        }
    }

    /// Integrates from `t0` to `t1`.
    pub fn advance(
        &mut self,
        f: &mut impl Rhs,
        t0: f64,
        t1: f64,
        x: &mut [f64],
    ) -> Result<(), OdeError> {
        match self {
            Solver::Rk4 { rk4, substeps } => {
                rk4.advance(f, t0, t1, x, *substeps);
                if x.iter().all(|v| v.is_finite()) {
                    Ok(())
                } else {
                    Err(OdeError::NonFinite { t: t1 })
                }
            }
            Solver::DormandPrince(dp) => dp.advance(f, t0, t1, x),
            Solver::ExponentialRk4(e) => e.advance(f, t0, t1, x),
            Solver::LinearExact(e) => e.advance(f, t0, t1, x),
        }
    }

    /// [`Solver::advance`] from a state whose derivative `dx0 = f(t0, x)` the caller has
    /// already evaluated: the same result, bit for bit, with one evaluation fewer.
    pub fn advance_with_derivative(
        &mut self,
        f: &mut impl Rhs,
        t0: f64,
        t1: f64,
        x: &mut [f64],
        dx0: &[f64],
    ) -> Result<(), OdeError> {
        match self {
            Solver::Rk4 { rk4, substeps } => {
                let h = (t1 - t0) / f64::from(*substeps);
                rk4.step_with_derivative(f, t0, x, dx0, h);
                for j in 1..*substeps {
                    rk4.step(f, t0 + f64::from(j) * h, x, h);
                }
                if x.iter().all(|v| v.is_finite()) {
                    Ok(())
                } else {
                    Err(OdeError::NonFinite { t: t1 })
                }
            }
            Solver::DormandPrince(dp) => dp.advance_with_derivative(f, t0, t1, x, dx0),
            Solver::ExponentialRk4(e) => e.advance_with_derivative(f, t0, t1, x, dx0),
            // The step evaluates the forcing at its nodes, not the derivative at its start.
            Solver::LinearExact(e) => e.advance(f, t0, t1, x),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Undamped oscillator x'' = −ω² x, exact solution cos(ωt).
    fn oscillator(w: f64) -> impl FnMut(f64, &[f64], &mut [f64]) {
        move |_t, x, dx| {
            dx[0] = x[1];
            dx[1] = -w * w * x[0];
        }
    }

    fn rk4_error(steps: u32) -> f64 {
        let w = 3.0;
        let mut f = oscillator(w);
        let mut x = [1.0, 0.0];
        Rk4::new(2).advance(&mut f, 0.0, 2.0, &mut x, steps);
        ((x[0] - (2.0 * w).cos()).powi(2) + (x[1] + w * (2.0 * w).sin()).powi(2)).sqrt()
    }

    /// Dormand–Prince on stage arrays (a system of up to four states) is the same
    /// integration as on the scratch vectors, bit for bit: over calls that carry the
    /// first-same-as-last stage, calls from a derivative given, a rejected step and a
    /// step the span's end shortens. (Against the single implementation before the
    /// arrays, the check is `eccentric reproduce`'s outputs, byte-identical.)
    #[test]
    fn dormand_prince_on_arrays_is_dormand_prince_on_vectors() {
        fn check<const N: usize>() {
            // A forced nonlinear chain: x_i' = −(i + 1) x_i + sin(t + x_{i+1}) + u.
            let mut f = |t: f64, x: &[f64], dx: &mut [f64]| {
                for i in 0..x.len() {
                    let next = x[(i + 1) % x.len()];
                    dx[i] = -((i + 1) as f64) * x[i] + (3.0 * t + next).sin() + 0.5;
                }
            };
            let mut stack = DormandPrince::new(N, 1e-9, 1e-12, 0.5);
            let mut heap = stack.clone();
            let mut xs = [0.3; N];
            let mut xh = [0.3; N];
            let mut dx = [0.0; N];
            let mut carried = 0;
            for k in 0..40 {
                let (t0, t1) = (0.137 * f64::from(k), 0.137 * f64::from(k + 1));
                if k % 3 == 0 {
                    f(t0, &xs, &mut dx);
                    stack
                        .advance_with_derivative(&mut f, t0, t1, &mut xs, &dx)
                        .unwrap();
                    heap.k[0].copy_from_slice(&dx);
                    heap.fsal_valid = true;
                } else {
                    stack.fsal_valid = false;
                    stack.integrate(&mut f, t0, t1, &mut xs).unwrap();
                    heap.fsal_valid = false;
                }
                heap.integrate_on_vectors(&mut f, t0, t1, &mut xh).unwrap();
                assert_eq!(
                    xs.map(f64::to_bits),
                    xh.map(f64::to_bits),
                    "N = {N}, k = {k}"
                );
                let end = stack.derivative_at_end(t1).map(<[f64]>::to_vec);
                assert_eq!(end, heap.derivative_at_end(t1).map(<[f64]>::to_vec));
                carried += usize::from(end.is_some());
                assert_eq!(stack.step_counts(), heap.step_counts());
                assert_eq!(stack.h.to_bits(), heap.h.to_bits());
            }
            assert!(stack.step_counts().1 > 0, "a step was rejected");
            assert!(
                carried > 30,
                "the last stage carried at {carried} of 40 ends"
            );
        }
        check::<1>();
        check::<2>();
        check::<3>();
        check::<4>();
    }

    /// The controller's shortcut is the formula bit for bit, on either side of the
    /// thresholds and at zero (where the formula's `0^(−p) = ∞` clamps to 5 as well).
    #[test]
    fn the_controller_factor_is_the_formula() {
        for (p, below) in [(0.2, DOPRI_SATURATED_BELOW), (0.25, ETDRK4_SATURATED_BELOW)] {
            let formula = |err: f64| (0.9 * err.powf(-p)).clamp(0.2, 5.0);
            let mut err = 1e-300;
            while err < 1e6 {
                assert_eq!(
                    controller_factor(err, p, below).to_bits(),
                    formula(err).to_bits(),
                    "p = {p}, err = {err:e}"
                );
                err *= 1.01;
            }
            assert_eq!(controller_factor(0.0, p, below), 5.0);
            assert_eq!(formula(0.0), 5.0);
            // The threshold sits well inside the saturated range.
            assert!(0.9 * (1.5 * below).powf(-p) > 5.0);
        }
    }

    /// The step after an accepted one is the rule written in full, `h · factor` unless a
    /// span's last step would grow, bit for bit, on either side of the growth bound.
    #[test]
    fn the_step_after_an_accepted_one_is_the_full_rule() {
        for control in [&DOPRI_CONTROL, &ETDRK4_CONTROL] {
            let mut err = 1e-12;
            while err <= 1.0 {
                for last in [false, true] {
                    let factor = controller_factor(err, control.p, control.saturated_below);
                    let full = (!last || factor < 1.0).then_some(1e-3 * factor);
                    assert_eq!(
                        control.after_accepted(1e-3, err, last).map(f64::to_bits),
                        full.map(f64::to_bits),
                        "p = {}, err = {err:e}, last = {last}",
                        control.p
                    );
                }
                err *= 1.001;
            }
        }
    }

    /// Below the `GROWS_BELOW` errors the factor the last step of a span skips is at
    /// least 1 (so it would not have been read), densely up to the bound and at it; just
    /// above the exact bound `0.9^(1/p)` it is below 1, so the bounds are not loose by
    /// more than their stated margin.
    #[test]
    fn below_the_growth_bounds_the_factor_does_not_shrink_the_step() {
        for (p, below, grows, exact) in [
            (
                0.2,
                DOPRI_SATURATED_BELOW,
                DOPRI_GROWS_BELOW,
                0.9f64.powi(5),
            ),
            (
                0.25,
                ETDRK4_SATURATED_BELOW,
                ETDRK4_GROWS_BELOW,
                0.9f64.powi(4),
            ),
        ] {
            let n = 1_000_000;
            for i in 0..=n {
                let err = grows * i as f64 / n as f64;
                assert!(
                    controller_factor(err, p, below) >= 1.0,
                    "p = {p}, err = {err}"
                );
            }
            assert!(controller_factor(grows.next_down(), p, below) >= 1.0);
            assert!(grows < exact && exact - grows < 1e-3 * exact);
            assert!(controller_factor(exact * (1.0 + 1e-12), p, below) < 1.0);
        }
    }

    #[test]
    fn rk4_is_fourth_order() {
        let errs: Vec<f64> = [50, 100, 200, 400].iter().map(|&n| rk4_error(n)).collect();
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!((3.9..4.1).contains(&order), "order {order} from {errs:?}");
        }
    }

    #[test]
    fn rk4_is_exact_for_cubics() {
        // x' = 3t², x(0) = 0: RK4 (Simpson's rule here) integrates it exactly.
        let mut f = |t: f64, _x: &[f64], dx: &mut [f64]| dx[0] = 3.0 * t * t;
        let mut x = [0.0];
        Rk4::new(1).advance(&mut f, 0.0, 1.7, &mut x, 3);
        assert!((x[0] - 1.7f64.powi(3)).abs() < 1e-13);
    }

    #[test]
    fn dormand_prince_meets_its_tolerance() {
        for rtol in [1e-4, 1e-7, 1e-10] {
            let w = 3.0;
            let mut f = oscillator(w);
            let mut x = [1.0, 0.0];
            let mut dp = DormandPrince::new(2, rtol, rtol * 1e-3, 1.0);
            // Many short calls, as the sampled-data loop makes.
            for k in 0..200 {
                dp.advance(&mut f, k as f64 * 0.01, (k + 1) as f64 * 0.01, &mut x)
                    .unwrap();
            }
            let err = (x[0] - (2.0 * w).cos()).abs();
            assert!(err < 50.0 * rtol, "rtol {rtol}: error {err}");
        }
    }

    #[test]
    fn dormand_prince_takes_few_steps_on_a_stiff_decay_once_settled() {
        // x' = −1e4 (x − cos t): the solution follows cos t after a fast transient.
        let mut f = |t: f64, x: &[f64], dx: &mut [f64]| dx[0] = -1e4 * (x[0] - t.cos());
        let mut x = [0.0];
        let mut dp = DormandPrince::new(1, 1e-6, 1e-9, 1e-2);
        dp.advance(&mut f, 0.0, 1.0, &mut x).unwrap();
        let expected = (1e8 * 1.0f64.cos() + 1e4 * 1.0f64.sin()) / (1e8 + 1.0);
        assert!((x[0] - expected).abs() < 1e-5, "{} vs {expected}", x[0]);
        let (steps, _) = dp.step_counts();
        assert!(steps < 10_000, "{steps} steps");
    }

    /// Handing the solvers the first derivative changes nothing but the count of
    /// evaluations.
    #[test]
    fn a_known_first_derivative_gives_the_same_step_bit_for_bit() {
        let integrators = [
            Integrator::Rk4 { substeps: 3 },
            Integrator::DormandPrince {
                rtol: 1e-9,
                atol: 1e-12,
                max_step: 0.01,
            },
            Integrator::ExponentialRk4 {
                rtol: 1e-9,
                atol: 1e-12,
                max_step: 0.01,
            },
        ];
        for integrator in integrators {
            let calls = std::cell::Cell::new(0u32);
            let mut f = |t: f64, x: &[f64], dx: &mut [f64]| {
                calls.set(calls.get() + 1);
                dx[0] = x[1];
                dx[1] = -9.0 * x[0] + t.sin();
            };
            let (mut a, mut b) = ([1.0, 0.5], [1.0, 0.5]);
            let (mut sa, mut sb) = (Solver::new(integrator, 2), Solver::new(integrator, 2));
            let mut dx0 = [0.0; 2];
            for k in 0..50 {
                let (t0, t1) = (k as f64 * 0.03, (k + 1) as f64 * 0.03);
                calls.set(0);
                sa.advance(&mut f, t0, t1, &mut a).unwrap();
                let plain = calls.get();
                f(t0, &b, &mut dx0);
                calls.set(0);
                sb.advance_with_derivative(&mut f, t0, t1, &mut b, &dx0)
                    .unwrap();
                assert_eq!(calls.get() + 1, plain, "{integrator:?}");
                assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{integrator:?}");
            }
        }
    }

    /// A forced pendulum `θ'' = −sin θ + 0.3 cos 1.7t`: nonlinear and time-dependent.
    fn pendulum(t: f64, x: &[f64], dx: &mut [f64]) {
        dx[0] = x[1];
        dx[1] = -x[0].sin() + 0.3 * (1.7 * t).cos();
    }

    fn pendulum_reference(t1: f64) -> [f64; 2] {
        let mut x = [1.0, 0.0];
        let mut dp = DormandPrince::new(2, 1e-13, 1e-15, 1e-2);
        dp.advance(&mut pendulum, 0.0, t1, &mut x).unwrap();
        x
    }

    #[test]
    fn the_phi_functions_are_continuous_where_the_series_hands_over() {
        for z in [-0.5f64, -0.4999999999] {
            let (a, b, c) = phi123(z);
            let em1 = z.exp_m1();
            assert!((a - em1 / z).abs() < 1e-15);
            assert!((b - (em1 - z) / (z * z)).abs() < 1e-14);
            assert!((c - (em1 - z - 0.5 * z * z) / (z * z * z)).abs() < 1e-13);
        }
        assert_eq!(phi123(0.0), (1.0, 0.5, 1.0 / 6.0));
    }

    /// The derivative an adaptive solver hands back at a span's end is the evaluation the
    /// caller would make there, bit for bit, and only at that time.
    #[test]
    fn the_derivative_at_a_span_s_end_is_the_right_hand_side_there() {
        let check = |solver: &mut Solver| {
            let mut x = [1.0, 0.0];
            let mut t = 0.0;
            for k in 1..=20 {
                let t1 = 0.0137 * f64::from(k);
                solver.advance(&mut pendulum, t, t1, &mut x).unwrap();
                t = t1;
                let mut f = [0.0; 2];
                pendulum(t, &x, &mut f);
                assert_eq!(solver.derivative_at_end(t), Some(&f[..]), "at {t}");
                assert_eq!(solver.derivative_at_end(t + 1e-9), None);
            }
        };
        check(&mut Solver::new(
            Integrator::DormandPrince {
                rtol: 1e-10,
                atol: 1e-12,
                max_step: 0.1,
            },
            2,
        ));
        check(&mut Solver::new(
            Integrator::ExponentialRk4 {
                rtol: 1e-10,
                atol: 1e-12,
                max_step: 0.1,
            },
            2,
        ));
        let mut rk4 = Solver::new(Integrator::Rk4 { substeps: 3 }, 2);
        let mut x = [1.0, 0.0];
        rk4.advance(&mut pendulum, 0.0, 0.1, &mut x).unwrap();
        assert_eq!(rk4.derivative_at_end(0.1), None);
    }

    /// Without stiff rates the exponential method is classical RK4.
    #[test]
    fn exponential_rk4_without_stiff_rates_is_rk4() {
        let (mut a, mut b) = ([1.0, 0.0], [1.0, 0.0]);
        Rk4::new(2).advance(&mut pendulum, 0.0, 3.0, &mut a, 60);
        let mut e = ExponentialRk4::fixed_step(2, 0.05);
        e.advance(&mut pendulum, 0.0, 3.0, &mut b).unwrap();
        assert_eq!(e.counts().0, 60);
        assert!((a[0] - b[0]).abs() < 1e-14 && (a[1] - b[1]).abs() < 1e-14);
    }

    /// The rig's structure in two states: a stiff component relaxing, at a rate that
    /// depends on the slow one, to a fixed point (`dx/dt = λ(y)(½ − x)`, λ = 10⁴ to
    /// 2·10⁴, declared), and a slow, nonlinear, forced component that depends on it
    /// (`dy/dt = −y + x² + sin 3t`), as the rig's bristles sit at their steady deflection
    /// while the speed varies.
    struct StiffPair;
    impl Rhs for StiffPair {
        fn eval(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = 1e4 * (1.0 + x[1] * x[1]) * (0.5 - x[0]);
            dx[1] = -x[1] + x[0] * x[0] + (3.0 * t).sin();
        }
        fn stiff_rates(&mut self, _t: f64, x: &[f64], rates: &mut [f64]) {
            rates[0] = 1e4 * (1.0 + x[1] * x[1]);
            rates[1] = 0.0;
        }
    }

    /// At `λ h` from 500 down to 30 the exponential method is stable and, against
    /// Dormand–Prince at rtol 1e-13, fourth order; explicit RK4 would need `λ h < 2.8`.
    /// (With a stiff component *driven* away from a fixed point, Cox–Matthews' method
    /// loses order in the stiff limit, to about 1 in such a test: it suits states that
    /// sit at a moving equilibrium only slowly, as the rig's bristles do at speed.)
    #[test]
    fn exponential_rk4_integrates_a_stiff_system_with_long_steps() {
        let mut reference = [0.5, 1.0];
        let mut dp = DormandPrince::new(2, 1e-13, 1e-15, 1e-3);
        dp.advance(&mut StiffPair, 0.0, 2.0, &mut reference)
            .unwrap();
        let errors: Vec<f64> = [40u32, 80, 160, 320]
            .iter()
            .map(|&steps| {
                let mut x = [0.5, 1.0];
                let mut e = ExponentialRk4::fixed_step(2, 2.0 / f64::from(steps));
                e.advance(&mut StiffPair, 0.0, 2.0, &mut x).unwrap();
                assert_eq!(e.counts().0, u64::from(steps));
                (x[0] - reference[0]).abs().max((x[1] - reference[1]).abs())
            })
            .collect();
        for w in errors.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!((3.5..4.5).contains(&order), "order {order}: {errors:?}");
        }
        assert!(errors[3] < 1e-9, "{errors:?}");
    }

    /// A stiff component at the fixed point of its rate stays there exactly, whatever the
    /// step: the property that keeps the rig's bristles at their steady deflection.
    #[test]
    fn exponential_rk4_keeps_a_stiff_steady_state() {
        struct Relax;
        impl Rhs for Relax {
            fn eval(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
                dx[0] = -3e4 * (x[0] - 0.25);
            }
            fn stiff_rates(&mut self, _t: f64, _x: &[f64], rates: &mut [f64]) {
                rates[0] = 3e4;
            }
        }
        let mut x = [0.25];
        let mut e = ExponentialRk4::new(1, 1e-10, 1e-12, 0.1);
        e.advance(&mut Relax, 0.0, 1.0, &mut x).unwrap();
        assert!((x[0] - 0.25).abs() <= 4.0 * f64::EPSILON * 0.25, "{}", x[0]);
        // From a first step of 0.1 ms up to λh = 3000 (the largest allowed), none
        // rejected: the error estimate is zero at the fixed point.
        let (steps, rejected, _) = e.counts();
        assert!(steps < 20 && rejected == 0, "{:?}", e.counts());
        // And from elsewhere it relaxes to it at once.
        let mut x = [1.0];
        ExponentialRk4::fixed_step(1, 0.1)
            .advance(&mut Relax, 0.0, 1.0, &mut x)
            .unwrap();
        assert!((x[0] - 0.25).abs() < 1e-15, "{}", x[0]);
    }

    #[test]
    fn exponential_rk4_meets_its_tolerance() {
        let reference = pendulum_reference(2.0);
        for rtol in [1e-5, 1e-8, 1e-10] {
            let mut x = [1.0, 0.0];
            let mut e = ExponentialRk4::new(2, rtol, rtol * 1e-2, 1.0);
            // Many short calls, as the sampled-data loop makes.
            for k in 0..200 {
                e.advance(
                    &mut pendulum,
                    k as f64 * 0.01,
                    (k + 1) as f64 * 0.01,
                    &mut x,
                )
                .unwrap();
            }
            let err = (x[0] - reference[0]).abs();
            assert!(err < 20.0 * rtol, "rtol {rtol}: error {err}");
        }
    }

    /// The stiff pair at a tolerance: the step grows far beyond the stability limit of
    /// an explicit method (`λ h` reaches hundreds), and the result stays accurate.
    #[test]
    fn exponential_rk4_steps_are_not_limited_by_stiffness() {
        let mut reference = [0.9, 1.0];
        let mut dp = DormandPrince::new(2, 1e-12, 1e-14, 1.0);
        dp.advance(&mut StiffPair, 0.0, 2.0, &mut reference)
            .unwrap();
        let mut x = [0.9, 1.0];
        let mut e = ExponentialRk4::new(2, 1e-8, 1e-10, 1.0);
        e.advance(&mut StiffPair, 0.0, 2.0, &mut x).unwrap();
        assert!((x[1] - reference[1]).abs() < 1e-7, "{x:?} vs {reference:?}");
        let (steps, _, _) = e.counts();
        assert!(
            steps * 50 < dp.step_counts().0,
            "{steps} vs {:?}",
            dp.step_counts()
        );
    }

    #[test]
    fn non_finite_state_is_an_error() {
        let mut f = |_t: f64, x: &[f64], dx: &mut [f64]| dx[0] = x[0] * x[0];
        let mut x = [1.0];
        let mut s = Solver::new(Integrator::Rk4 { substeps: 1 }, 1);
        // x' = x² blows up at t = 1.
        let mut failed = false;
        for k in 0..200 {
            if s.advance(&mut f, k as f64 * 0.01, (k + 1) as f64 * 0.01, &mut x)
                .is_err()
            {
                failed = true;
                break;
            }
        }
        assert!(failed);
    }
}
