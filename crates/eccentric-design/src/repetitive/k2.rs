//! `K2`: the weighted sensitivity of eq. (19), by second-order-cone programming.
//!
//! ## The problem
//!
//! On the linearised plant `P = λ` the equivalent disturbance `v` (eq. (16)) reaches the
//! speed through `S = (1 + P C2)⁻¹ = (1 − λ^L)(1 − λ K2)` (eq. (17)). The factor
//! `1 − λ^L` is fixed by the internal model: it vanishes at every harmonic of the
//! revolution. `K2 ∈ RH∞` shapes the rest, by minimising (eqs. (18)–(19))
//!
//! ```text
//! J2 = ‖W S‖∞ = ‖W̃ (1 − λ K2)‖∞,      W = W̃/(1 − λ^L).
//! ```
//!
//! Here `K2` is an FIR filter `K2(λ) = Σ_{k=0}^{n} c_k λ^k` (stable for any coefficients)
//! and the supremum is taken on a grid `φ_m = π m/(M − 1)`, `m = 0 … M − 1`, of the upper
//! half of the unit circle, `λ = e^{−jφ}` (real coefficients: the lower half mirrors it).
//! At each `φ_m`, `W̃_m (1 − e^{−jφ_m} K2(e^{−jφ_m}))` is affine in `c`, so
//!
//! ```text
//! minimise t   subject to   ‖(Re, Im) of W̃_m (1 − Σ_k c_k e^{−j(k+1)φ_m})‖₂ ≤ t,   m = 0 … M − 1,
//! ```
//!
//! `M` second-order cones of dimension 3, solved by the interior-point solver Clarabel.
//! The sup over the whole circle is then checked on a grid eight times finer
//! ([`K2Design::value_fine`]).
//!
//! ## What to expect
//!
//! * `W̃ = 1`: `f = 1 − λK2` is analytic in the disc with `f(0) = 1`, so by the maximum
//!   modulus principle `‖f‖∞ ≥ 1`, with equality for `K2 = 0`. On the grid the same
//!   holds exactly: the grid and its mirror are `2(M − 1)` equally spaced points, over
//!   which the mean of a polynomial of degree `< 2(M − 1)` is its value at 0, here 1;
//!   so the optimum is 1 and, a polynomial of degree `n + 1` vanishing at more than
//!   `n + 1` points being zero, `K2 = 0`. The paper's design (`W̃ = 1`) therefore has
//!   no feedback within a revolution.
//! * `W̃ = ((1 − a)/(1 − aλ))^p`, a low-pass of DC gain 1 ([`Weight::low_pass`]): the
//!   optimum is `|W̃(0)| = (1 − a)^p`, reached by `1 − λK2 = (1 − aλ)^p` (for `p = 1`,
//!   `K2 = a`), against `‖W̃‖∞ = 1` for `K2 = 0`. The sensitivity then falls by `(1 − a)^p`
//!   at the low harmonics' neighbourhood and rises to `(1 + a)^p` at the Nyquist angle:
//!   the waterbed of the discrete Bode integral, `∫ log|1 − λK2| dφ ≥ 0`.
//! * A weight with zeros on the unit circle (e.g. [`Weight::low_pass_with_zero`], zero at
//!   `λ = −1`) has no FIR optimum; the design trades the order `n` against the value.

use super::DesignError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::SecondOrderConeT,
};
use nalgebra::Complex;
use std::sync::{Arc, Mutex, OnceLock, PoisonError};

/// A rational weight `W̃(λ) = num(λ)/den(λ)`, polynomials in `λ` (coefficients of
/// `λ^0, λ^1, …`).
#[derive(Debug, Clone, PartialEq)]
pub struct Weight {
    /// Numerator coefficients.
    pub num: Vec<f64>,
    /// Denominator coefficients (`den(0) ≠ 0`; its roots outside the unit disc for a
    /// stable weight).
    pub den: Vec<f64>,
}

/// Value of the polynomial `p(λ)` at `λ`.
pub fn poly_at(p: &[f64], lambda: Complex<f64>) -> Complex<f64> {
    p.iter()
        .rev()
        .fold(Complex::new(0.0, 0.0), |acc, &c| acc * lambda + c)
}

impl Weight {
    /// `W̃ = 1`, the paper's choice.
    pub fn one() -> Self {
        Self {
            num: vec![1.0],
            den: vec![1.0],
        }
    }

    /// `((1 − a)/(1 − aλ))^p`: a low-pass of order `p`, unit gain at DC, pole `1/a` in `λ`
    /// (`z = a`), `0 ≤ a < 1`.
    pub fn low_pass(a: f64, order: u32) -> Self {
        let mut num = vec![1.0];
        let mut den = vec![1.0];
        for _ in 0..order {
            num = super::k1::convolve(&num, &[1.0 - a]);
            den = super::k1::convolve(&den, &[1.0, -a]);
        }
        Self { num, den }
    }

    /// `((1 − a)/(1 − aλ))^p · (1 + λ)/2`: the low-pass with a zero at the Nyquist angle.
    pub fn low_pass_with_zero(a: f64, order: u32) -> Self {
        let mut w = Self::low_pass(a, order);
        w.num = super::k1::convolve(&w.num, &[0.5, 0.5]);
        w
    }

    /// `W̃(e^{−jφ})`.
    pub fn at(&self, phi: f64) -> Complex<f64> {
        let l = Complex::new(phi.cos(), -phi.sin());
        poly_at(&self.num, l) / poly_at(&self.den, l)
    }

    /// Whether the weight is finite and its denominator has no root in the closed unit
    /// disc (checked on the circle and at `λ = 0` by the argument principle on a grid).
    fn check(&self) -> Result<(), DesignError> {
        let bad = |reason: &str| DesignError::Invalid {
            field: "weight",
            reason: reason.to_owned(),
        };
        if self.num.is_empty() || self.den.is_empty() {
            return Err(bad(
                "numerator and denominator need at least one coefficient",
            ));
        }
        if self.num.iter().chain(&self.den).any(|c| !c.is_finite()) {
            return Err(bad("coefficients must be finite"));
        }
        if self.den[0] == 0.0 {
            return Err(bad("the denominator must not vanish at λ = 0"));
        }
        // Winding number of den(e^{jφ}) around 0: the number of its roots in the disc.
        let n = 4096;
        let mut winding = 0.0;
        let mut prev = poly_at(&self.den, Complex::new(1.0, 0.0));
        for m in 1..=n {
            let phi = core::f64::consts::TAU * m as f64 / n as f64;
            let cur = poly_at(&self.den, Complex::new(phi.cos(), phi.sin()));
            if cur.norm() < 1e-12 {
                return Err(bad("the denominator vanishes on the unit circle"));
            }
            winding += (cur / prev).arg();
            prev = cur;
        }
        if (winding / core::f64::consts::TAU).round() != 0.0 {
            return Err(bad(
                "the weight is unstable: its denominator has a root in the unit disc",
            ));
        }
        Ok(())
    }
}

/// A designed `K2`.
#[derive(Debug, Clone, PartialEq)]
pub struct K2Design {
    /// `c_0 … c_n`.
    pub k2: Vec<f64>,
    /// `J2 = max_m |W̃(1 − λK2)|` on the design grid.
    pub value: f64,
    /// The same on a grid eight times finer: the sup over the circle, to the grid.
    pub value_fine: f64,
    /// `‖W̃‖∞` on the fine grid: the value of `K2 = 0`.
    pub baseline: f64,
    /// Interior-point iterations.
    pub iterations: u32,
}

/// `|W̃(1 − λK2)|` at `λ = e^{−jφ}`.
pub fn weighted_sensitivity(weight: &Weight, k2: &[f64], phi: f64) -> f64 {
    let l = Complex::new(phi.cos(), -phi.sin());
    (weight.at(phi) * (Complex::new(1.0, 0.0) - l * poly_at(k2, l))).norm()
}

/// `|S| = |(1 − λ^L)(1 − λK2)|` at `λ = e^{−jφ}`: the speed's response to the equivalent
/// disturbance (eq. (17)).
pub fn sensitivity(k2: &[f64], period_samples: usize, phi: f64) -> f64 {
    let l = Complex::new(phi.cos(), -phi.sin());
    let one = Complex::new(1.0, 0.0);
    ((one - l.powu(period_samples as u32)) * (one - l * poly_at(k2, l))).norm()
}

fn sup_on_grid(weight: &Weight, k2: &[f64], points: usize) -> f64 {
    (0..points)
        .map(|m| {
            let phi = core::f64::consts::PI * m as f64 / (points - 1) as f64;
            weighted_sensitivity(weight, k2, phi)
        })
        .fold(0.0, f64::max)
}

/// How many distinct designs [`design_k2`] remembers.
pub const REMEMBERED: usize = 32;

/// A design's inputs and its result, computed once.
type Remembered = (
    (Weight, usize, usize),
    Arc<OnceLock<Result<K2Design, DesignError>>>,
);

/// The designs made so far in this process, the most recent last.
static DESIGNS: Mutex<Vec<Remembered>> = Mutex::new(Vec::new());

/// The FIR `K2` of order `order` (`order + 1` coefficients) minimising
/// `‖W̃(1 − λK2)‖∞` on a grid of `grid` points of `[0, π]`.
///
/// The design is a pure function of its inputs and takes a conic programme of
/// `3 · grid` constraints (about 0.2 G instructions at the default 10 × 512), while the
/// controllers of a scenario folder mostly share one weight: `eccentric reproduce` read
/// eight repetitive controllers with two distinct designs, the suite thirteen with one. So
/// the last [`REMEMBERED`] distinct designs are kept for the process and handed out again,
/// equal to a fresh design (tested); two threads asking for the same design at once wait
/// for one computation.
pub fn design_k2(weight: &Weight, order: usize, grid: usize) -> Result<K2Design, DesignError> {
    let key = (weight.clone(), order, grid);
    let cell = {
        let mut designs = DESIGNS.lock().unwrap_or_else(PoisonError::into_inner);
        match designs.iter().position(|(k, _)| *k == key) {
            Some(i) => {
                let hit = designs.remove(i);
                let cell = Arc::clone(&hit.1);
                designs.push(hit);
                cell
            }
            None => {
                if designs.len() == REMEMBERED {
                    designs.remove(0);
                }
                let cell = Arc::new(OnceLock::new());
                designs.push((key, Arc::clone(&cell)));
                cell
            }
        }
    };
    cell.get_or_init(|| design_k2_afresh(weight, order, grid))
        .clone()
}

/// [`design_k2`] computed, not remembered.
fn design_k2_afresh(weight: &Weight, order: usize, grid: usize) -> Result<K2Design, DesignError> {
    weight.check()?;
    if order > 200 {
        return Err(DesignError::Invalid {
            field: "k2_order",
            reason: format!("must be at most 200, got {order}"),
        });
    }
    if grid < 2 * (order + 2) || grid > 100_000 {
        return Err(DesignError::Invalid {
            field: "grid",
            reason: format!(
                "must be between 2·(k2_order + 2) = {} and 100000, got {grid}",
                2 * (order + 2)
            ),
        });
    }
    let nc = order + 1;
    let nvar = nc + 1; // t, c_0 … c_n
    let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::with_capacity(3 * grid);
    for m in 0..grid {
        let phi = core::f64::consts::PI * m as f64 / (grid - 1) as f64;
        let w = weight.at(phi);
        let r0 = 3 * m;
        // s0 = t
        rows.push(r0);
        cols.push(0);
        vals.push(-1.0);
        b.push(0.0);
        // s1 = Re W(1 − Σ c_k λ^{k+1}) = wr − Σ c_k (wr cos + wi sin)((k+1)φ)
        // s2 = Im … = wi + Σ c_k (wr sin − wi cos)((k+1)φ)
        b.push(w.re);
        b.push(w.im);
        for k in 0..nc {
            let a = (k + 1) as f64 * phi;
            let (c, s) = (a.cos(), a.sin());
            rows.push(r0 + 1);
            cols.push(1 + k);
            vals.push(w.re * c + w.im * s);
            rows.push(r0 + 2);
            cols.push(1 + k);
            vals.push(-(w.re * s - w.im * c));
        }
    }
    let a = CscMatrix::new_from_triplets(3 * grid, nvar, rows, cols, vals);
    let p = CscMatrix::zeros((nvar, nvar));
    let mut q = vec![0.0; nvar];
    q[0] = 1.0;
    let cones = vec![SecondOrderConeT(3); grid];
    let settings = DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
        .map_err(|e| DesignError::Solver(format!("{e:?}")))?;
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        other => return Err(DesignError::Solver(format!("status {other:?}"))),
    }
    let k2: Vec<f64> = sol.x[1..].to_vec();
    Ok(K2Design {
        value: sup_on_grid(weight, &k2, grid),
        value_fine: sup_on_grid(weight, &k2, 8 * (grid - 1) + 1),
        baseline: sup_on_grid(weight, &[], 8 * (grid - 1) + 1),
        iterations: sol.iterations,
        k2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_remembered_design_is_the_fresh_one_and_inputs_are_not_confused() {
        let a = Weight::low_pass(0.7, 1);
        let b = Weight::low_pass(0.7, 2);
        let first = design_k2(&a, 4, 64).unwrap();
        assert_eq!(first, design_k2_afresh(&a, 4, 64).unwrap());
        assert_eq!(design_k2(&a, 4, 64).unwrap(), first);
        // Each input of the key gives its own design.
        for (w, order, grid) in [(&b, 4, 64), (&a, 5, 64), (&a, 4, 80)] {
            let d = design_k2(w, order, grid).unwrap();
            assert_eq!(d, design_k2_afresh(w, order, grid).unwrap());
            assert_ne!(d, first, "{w:?} {order} {grid}");
        }
        // Errors are remembered as errors.
        assert_eq!(design_k2(&a, 4, 4), design_k2_afresh(&a, 4, 4));
        assert!(design_k2(&a, 4, 4).is_err());
    }

    #[test]
    fn the_remembered_designs_are_bounded() {
        for i in 0..2 * REMEMBERED {
            let pole = 0.1 + 0.8 * i as f64 / (2 * REMEMBERED) as f64;
            design_k2(&Weight::low_pass(pole, 1), 2, 16).unwrap();
        }
        assert!(DESIGNS.lock().unwrap().len() <= REMEMBERED);
    }

    #[test]
    fn unit_weight_gives_k2_zero_and_the_value_one() {
        for order in [0, 3, 10] {
            let d = design_k2(&Weight::one(), order, 256).unwrap();
            assert_eq!(d.k2.len(), order + 1);
            assert!(d.k2.iter().all(|c| c.abs() < 1e-6), "{:?}", d.k2);
            assert!((d.value - 1.0).abs() < 1e-6, "{}", d.value);
            assert!((d.value_fine - 1.0).abs() < 1e-6);
            assert!((d.baseline - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn first_order_low_pass_gives_the_analytic_optimum() {
        // Optimum |W̃(0)| = 1 − a, reached by K2 = a; K2 = 0 gives ‖W̃‖∞ = 1.
        for a in [0.3, 0.6, 0.9] {
            let d = design_k2(&Weight::low_pass(a, 1), 6, 512).unwrap();
            assert!((d.k2[0] - a).abs() < 1e-4, "a = {a}: {:?}", d.k2);
            assert!(d.k2[1..].iter().all(|c| c.abs() < 1e-4), "{:?}", d.k2);
            assert!((d.value_fine - (1.0 - a)).abs() < 1e-5, "{}", d.value_fine);
            assert!((d.baseline - 1.0).abs() < 1e-12);
        }
        // Second order: 1 − λK2 = (1 − aλ)², K2 = 2a − a²λ.
        let a = 0.7;
        let d = design_k2(&Weight::low_pass(a, 2), 4, 512).unwrap();
        assert!((d.k2[0] - 2.0 * a).abs() < 1e-4 && (d.k2[1] + a * a).abs() < 1e-4);
        assert!((d.value_fine - (1.0 - a) * (1.0 - a)).abs() < 1e-5);
    }

    #[test]
    fn a_weight_with_a_nyquist_zero_improves_with_the_order() {
        let w = Weight::low_pass_with_zero(0.7, 1);
        let values: Vec<f64> = [0, 2, 6, 12]
            .iter()
            .map(|&n| design_k2(&w, n, 512).unwrap().value_fine)
            .collect();
        assert!(values.windows(2).all(|v| v[1] <= v[0] + 1e-6), "{values:?}");
        // Above the bound |W̃(0)| = 0.15 (not reachable by an FIR), below K2 = 0's 1.
        assert!(
            values[3] > 0.15 && values[3] < 0.9 * values[0],
            "{values:?}"
        );
    }

    #[test]
    fn refuses_unstable_or_malformed_weights() {
        let unstable = Weight {
            num: vec![1.0],
            den: vec![1.0, -2.0], // root λ = 0.5
        };
        assert!(design_k2(&unstable, 2, 64).is_err());
        let on_circle = Weight {
            num: vec![1.0],
            den: vec![1.0, 1.0],
        };
        assert!(design_k2(&on_circle, 2, 64).is_err());
        assert!(design_k2(&Weight::one(), 2, 4).is_err());
    }

    #[test]
    fn the_sensitivity_vanishes_at_the_harmonics() {
        for k in 0..=18 {
            let phi = core::f64::consts::TAU * k as f64 / 36.0;
            assert!(sensitivity(&[0.6, -0.1], 36, phi) < 1e-12);
        }
        assert!((sensitivity(&[], 36, core::f64::consts::PI / 36.0) - 2.0).abs() < 1e-12);
    }
}
