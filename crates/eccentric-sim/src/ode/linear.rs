//! The exact step of a linear time-invariant system with a time-varying forcing.
//!
//! For `dx/dt = A x + g(t)` with `A` constant, the variation-of-constants formula
//!
//! ```text
//! x(t + L) = e^{A L} x(t) + ∫₀^L e^{A (L − s)} g(t + s) ds
//! ```
//!
//! is exact. The homogeneous part is one matrix product; the integral is taken by
//! three-point Gauss–Legendre quadrature, nodes `c = 1/2 ∓ √15/10, 1/2` and weights
//! `5/18, 8/18, 5/18`, with the three matrices `L wᵢ e^{A (1 − cᵢ) L}` computed once
//! for the step length. The rule is exact for an integrand polynomial of degree 5 in
//! `s`, so a step errs by
//!
//! ```text
//! L⁷ (3!)⁴ / (7 · (6!)³) · max |d⁶/ds⁶ e^{A(L−s)} g(t+s)|  ≈  5·10⁻⁷ L⁷ Ω⁶ |g|
//! ```
//!
//! where `Ω` bounds the rates of the integrand (the forcing's frequency plus `A`'s
//! spectral radius), and the method is of order 6 globally (tested). For the AFC
//! paper's Fig. 11 (`L = 1 ms`; `Ω` at most 50 rad/s, the disturbance's top 33 rad/s
//! plus the plant's 16.2) that is at most 8·10⁻¹⁵ of the step's increment `L |g|`
//! (6·10⁻¹⁶ with the disturbance's 33 rad/s alone), the level of the step's rounding;
//! for the held command, a constant forcing whose `Ω` is `A`'s alone, 9·10⁻¹⁸. Where `Ω L`
//! is not small, substeps divide `L`.
//!
//! The forcing `g(t) = f(t, 0)` is read from the right-hand side itself
//! ([`Rhs::forcing`], which evaluates `f` at the zero state unless the system gives it
//! directly, as an LTI plant does), so any [`Rhs`] that declares its constant `A`
//! ([`Rhs::linear_part`]) can be integrated:
//! three evaluations a step (a sine and a cosine each for a sinusoidal disturbance)
//! against Dormand–Prince's seven or more (it restarts at every sample, where the held
//! command changes), and no step-size control at all.
//!
//! The matrices belong to one step length. A span that differs from it by less than
//! [`LENGTH_TOLERANCE`] (relative) reuses them: the sample instants `k h` rounded to
//! doubles differ from the nominal grid by a few ulps of `t` (3.6·10⁻¹⁵ s at 30 s, a
//! relative 4·10⁻¹² of a 1 ms interval), and the step is taken over the nominal length,
//! the interval the instants stand for. A span outside the tolerance (a last partial
//! interval, another sample time) computes its own.

use super::{OdeError, Rhs};
use nalgebra::DMatrix;

/// Gauss–Legendre nodes on `[0, 1]`.
const NODES: [f64; 3] = [
    0.5 - 0.387_298_334_620_741_7, // √15 / 10
    0.5,
    0.5 + 0.387_298_334_620_741_7,
];
/// Their weights.
const WEIGHTS: [f64; 3] = [5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0];

/// The relative difference of a span from the step length the matrices were computed
/// for below which they are reused (see the module docs).
pub const LENGTH_TOLERANCE: f64 = 1e-9;

/// The exact linear step with Gauss–Legendre quadrature of the forcing (module docs).
#[derive(Debug, Clone)]
pub struct LinearExact {
    n: usize,
    substeps: u32,
    /// The `A` the matrices were computed from (row-major), to recompute them if the
    /// system changes.
    a: Vec<f64>,
    /// The step length of the matrices (NaN: none computed yet).
    length: f64,
    /// `e^{A L}`, row-major.
    flow: Vec<f64>,
    /// `L wᵢ e^{A (1 − cᵢ) L}`, row-major, one per node.
    nodes: [Vec<f64>; 3],
    zero: Vec<f64>,
    forcing: Vec<f64>,
    next: Vec<f64>,
    evaluations: u64,
    preparations: u64,
}

impl LinearExact {
    /// Scratch for `n` states, each span integrated in `substeps` equal steps.
    pub fn new(n: usize, substeps: u32) -> Self {
        Self {
            n,
            substeps: substeps.max(1),
            a: Vec::new(),
            length: f64::NAN,
            flow: vec![0.0; n * n],
            nodes: std::array::from_fn(|_| vec![0.0; n * n]),
            zero: vec![0.0; n],
            forcing: vec![0.0; n],
            next: vec![0.0; n],
            evaluations: 0,
            preparations: 0,
        }
    }

    /// Evaluations of the right-hand side so far (three a step), and how many times the
    /// matrices were computed.
    pub fn counts(&self) -> (u64, u64) {
        (self.evaluations, self.preparations)
    }

    /// Integrates from `t0` to `t1`, overwriting `x`.
    pub fn advance(
        &mut self,
        f: &mut impl Rhs,
        t0: f64,
        t1: f64,
        x: &mut [f64],
    ) -> Result<(), OdeError> {
        let n = self.n;
        let Some(a) = f.linear_part() else {
            return Err(OdeError::NotLinear);
        };
        if a.len() != n * n || x.len() != n {
            return Err(OdeError::NotLinear);
        }
        let m = self.substeps;
        let length = (t1 - t0) / f64::from(m);
        // The NaN of "none computed yet" compares false, so it recomputes.
        let reusable = (length - self.length).abs() <= LENGTH_TOLERANCE * self.length.abs();
        if !reusable || a != self.a {
            self.prepare(a, length)?;
        }
        let length = self.length;
        for j in 0..m {
            let t = t0 + f64::from(j) * length;
            // x ← e^{AL} x + Σ L wᵢ e^{A(1−cᵢ)L} g(t + cᵢ L).
            mat_vec(&self.flow, x, &mut self.next);
            for (c, node) in NODES.iter().zip(&self.nodes) {
                f.forcing(t + c * length, &self.zero, &mut self.forcing);
                for (out, row) in self.next.iter_mut().zip(node.chunks_exact(n.max(1))) {
                    *out += dot(row, &self.forcing);
                }
            }
            self.evaluations += NODES.len() as u64;
            x.copy_from_slice(&self.next);
        }
        if x.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(OdeError::NonFinite { t: t1 })
        }
    }

    /// The flow and node matrices of steps of `length` for `a` (row-major `n × n`).
    fn prepare(&mut self, a: &[f64], length: f64) -> Result<(), OdeError> {
        let n = self.n;
        let a_matrix = DMatrix::from_row_slice(n, n, a);
        // The holds' exponential, with its bound on the norm and its finite check.
        let exp = |tau: f64| {
            let m = &a_matrix * tau;
            eccentric_design::lti::expm(&m).map_err(|_| OdeError::Exponential {
                norm: eccentric_design::lti::one_norm(&m),
            })
        };
        let row_major = |m: &DMatrix<f64>, scale: f64, out: &mut [f64]| {
            for i in 0..n {
                for j in 0..n {
                    out[i * n + j] = scale * m[(i, j)];
                }
            }
        };
        row_major(&exp(length)?, 1.0, &mut self.flow);
        for ((c, w), node) in NODES.iter().zip(WEIGHTS).zip(&mut self.nodes) {
            row_major(&exp((1.0 - c) * length)?, length * w, node);
        }
        self.a.clear();
        self.a.extend_from_slice(a);
        self.length = length;
        self.preparations += 1;
        Ok(())
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// `out = M x`, `M` row-major; a static system (no state) has nothing to compute, and
/// `chunks_exact` refuses a length of 0.
fn mat_vec(m: &[f64], x: &[f64], out: &mut [f64]) {
    for (o, row) in out.iter_mut().zip(m.chunks_exact(x.len().max(1))) {
        *o = dot(row, x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::DormandPrince;

    /// A damped oscillator forced by a chirp, `A` declared.
    struct Forced {
        a: [f64; 4],
    }

    impl Forced {
        fn new() -> Self {
            // x'' + 2ζω x' + ω² x = cos(3t + t²/2), ω = 16, ζ = 0.05.
            let (w, z) = (16.0, 0.05);
            Self {
                a: [0.0, 1.0, -w * w, -2.0 * z * w],
            }
        }
    }

    impl Rhs for Forced {
        fn eval(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
            let g = (3.0 * t + 0.5 * t * t).cos();
            dx[0] = self.a[0] * x[0] + self.a[1] * x[1];
            dx[1] = self.a[2] * x[0] + self.a[3] * x[1] + g;
        }

        fn linear_part(&self) -> Option<&[f64]> {
            Some(&self.a)
        }
    }

    fn exact_error(steps: u32) -> f64 {
        let mut reference = [0.3, -1.0];
        let mut dp = DormandPrince::new(2, 1e-14, 1e-16, 1e-3);
        dp.advance(&mut Forced::new(), 0.0, 2.0, &mut reference)
            .unwrap();
        let mut x = [0.3, -1.0];
        let mut s = LinearExact::new(2, steps);
        s.advance(&mut Forced::new(), 0.0, 2.0, &mut x).unwrap();
        (x[0] - reference[0]).hypot(x[1] - reference[1])
    }

    /// Global order 6 against a tight Dormand–Prince reference, in the range where the
    /// error is truncation rather than rounding.
    #[test]
    fn the_step_is_sixth_order_in_the_forcing() {
        let errs: Vec<f64> = [40, 80, 160].iter().map(|&m| exact_error(m)).collect();
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!((5.7..6.5).contains(&order), "order {order} from {errs:?}");
        }
        // And small already at 200 steps over the 2 s (10 ms each, Ω L ≈ 0.3).
        assert!(exact_error(200) < 1e-11, "{:e}", exact_error(200));
    }

    /// Unforced, the step is the matrix exponential: the undamped oscillator returns to
    /// its start after one period to rounding, whatever the step count.
    #[test]
    fn the_homogeneous_step_is_the_exponential() {
        let w = 2.0;
        let a = [0.0, 1.0, -w * w, 0.0];
        struct Free([f64; 4]);
        impl Rhs for Free {
            fn eval(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
                dx[0] = self.0[0] * x[0] + self.0[1] * x[1];
                dx[1] = self.0[2] * x[0] + self.0[3] * x[1];
            }
            fn linear_part(&self) -> Option<&[f64]> {
                Some(&self.0)
            }
        }
        let period = std::f64::consts::TAU / w;
        for steps in [1, 3] {
            let mut x = [1.0, 0.0];
            let mut s = LinearExact::new(2, steps);
            s.advance(&mut Free(a), 0.0, period, &mut x).unwrap();
            assert!((x[0] - 1.0).abs() < 1e-14 && x[1].abs() < 1e-13, "{x:?}");
        }
    }

    /// A constant forcing over short steps is integrated to rounding: `x' = −x + 1` from 0
    /// is `1 − e^{−t}` (the quadrature's error, about 5·10⁻²¹ a step here, is far below
    /// the 100 ε that rounding accumulates at a contraction of e^{−0.01} a step).
    #[test]
    fn a_held_input_is_exact() {
        struct Lag([f64; 1]);
        impl Rhs for Lag {
            fn eval(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
                dx[0] = self.0[0] * x[0] + 1.0;
            }
            fn linear_part(&self) -> Option<&[f64]> {
                Some(&self.0)
            }
        }
        let mut s = LinearExact::new(1, 1);
        let mut x = [0.0];
        let mut f = Lag([-1.0]);
        for k in 0..1000 {
            s.advance(&mut f, 0.01 * f64::from(k), 0.01 * f64::from(k + 1), &mut x)
                .unwrap();
        }
        let exact = -(-10.0f64).exp_m1();
        assert!((x[0] - exact).abs() < 1e-13, "{} {exact}", x[0]);
        // One set of matrices for the 1000 intervals of nominally equal length.
        assert_eq!(s.counts(), (3000, 1));
        // A span of another length computes its own.
        s.advance(&mut f, 10.0, 10.5, &mut x).unwrap();
        assert_eq!(s.counts(), (3003, 2));
    }

    /// A static system (a transfer function of order 0: no state) steps without a
    /// panic, its empty matrices and all.
    #[test]
    fn a_system_without_states_steps() {
        struct Static;
        impl Rhs for Static {
            fn eval(&mut self, _t: f64, _x: &[f64], _dx: &mut [f64]) {}
            fn linear_part(&self) -> Option<&[f64]> {
                Some(&[])
            }
        }
        let mut x: [f64; 0] = [];
        let mut s = LinearExact::new(0, 2);
        s.advance(&mut Static, 0.0, 0.01, &mut x).unwrap();
        assert_eq!(s.counts(), (6, 1));
    }

    /// A right-hand side that declares no `A` is refused, not integrated wrongly.
    #[test]
    fn a_system_without_a_linear_part_is_refused() {
        let mut f = |_t: f64, x: &[f64], dx: &mut [f64]| dx[0] = -x[0] * x[0];
        let mut x = [1.0];
        let r = LinearExact::new(1, 1).advance(&mut f, 0.0, 1.0, &mut x);
        assert_eq!(r, Err(OdeError::NotLinear));
        assert_eq!(x, [1.0]);
    }

    /// An exponential beyond the supported norm is an error, not a hang.
    #[test]
    fn an_exponential_out_of_range_is_an_error() {
        struct Huge([f64; 1]);
        impl Rhs for Huge {
            fn eval(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
                dx[0] = self.0[0] * x[0];
            }
            fn linear_part(&self) -> Option<&[f64]> {
                Some(&self.0)
            }
        }
        let mut x = [1.0];
        let r = LinearExact::new(1, 1).advance(&mut Huge([1e30]), 0.0, 1.0, &mut x);
        assert!(matches!(r, Err(OdeError::Exponential { .. })), "{r:?}");
    }
}
