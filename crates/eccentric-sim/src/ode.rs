//! Ordinary differential equation solvers for the continuous-time plants.
//!
//! Two integrators, both written here because the crates that offer them either pull a
//! second linear-algebra stack or allocate at every step:
//!
//! * [`Rk4`] — the classical fourth-order Runge–Kutta method with a fixed step: local
//!   error `O(h⁵)`, global error `O(h⁴)` (tested below). The sampled-data loop uses it
//!   with a fixed number of substeps per sample, so that each sample lands exactly on
//!   its time.
//! * [`DormandPrince`] — the embedded 5(4) pair of Dormand & Prince (1980) with
//!   first-same-as-last evaluation and the standard step-size controller, for stiff-ish
//!   plants (LuGre friction) where a fixed step would have to be very small everywhere.
//!
//! A system is a closure `f(t, x, dx)` writing `dx/dt` into `dx`. Scratch space is
//! allocated once, when the solver is built.

use thiserror::Error;

/// A right-hand side `dx/dt = f(t, x)`.
pub trait Rhs {
    /// Writes `f(t, x)` into `dx`.
    fn eval(&mut self, t: f64, x: &[f64], dx: &mut [f64]);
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
            steps: 0,
            rejected: 0,
        }
    }

    /// Accepted and rejected steps so far.
    pub fn step_counts(&self) -> (u64, u64) {
        (self.steps, self.rejected)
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

    // The stages combine seven arrays element by element; indices read clearest.
    #[allow(clippy::needless_range_loop)]
    fn integrate(
        &mut self,
        f: &mut impl Rhs,
        t0: f64,
        t1: f64,
        x: &mut [f64],
    ) -> Result<(), OdeError> {
        let n = x.len();
        let mut t = t0;
        while t < t1 {
            let mut h = self.h.min(self.max_step);
            let last = t + h >= t1 || (t1 - (t + h)) < 1e-12 * t1.abs().max(1.0);
            if last {
                h = t1 - t;
            }
            if !self.fsal_valid {
                let (k0, _) = self.k.split_at_mut(1);
                f.eval(t, x, &mut k0[0]);
            }
            for s in 1..7 {
                for i in 0..n {
                    let mut acc = x[i];
                    for (j, a) in A[s].iter().enumerate().take(s) {
                        acc += h * a * self.k[j][i];
                    }
                    self.tmp[i] = acc;
                }
                let (_, rest) = self.k.split_at_mut(s);
                f.eval(t + C[s] * h, &self.tmp, &mut rest[0]);
                if s == 6 {
                    self.next.copy_from_slice(&self.tmp);
                }
            }
            let mut err = 0.0;
            for i in 0..n {
                let mut e = 0.0;
                for (s, es) in E.iter().enumerate() {
                    e += es * self.k[s][i];
                }
                let scale = self.atol + self.rtol * x[i].abs().max(self.next[i].abs());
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
            let factor = if err == 0.0 {
                5.0
            } else {
                (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
            };
            if err <= 1.0 {
                t = if last { t1 } else { t + h };
                x.copy_from_slice(&self.next);
                // FSAL: the seventh stage is f at the new point.
                let (k0, rest) = self.k.split_at_mut(1);
                k0[0].copy_from_slice(&rest[5]);
                self.fsal_valid = true;
                self.steps += 1;
                if !last || factor < 1.0 {
                    self.h = h * factor;
                }
            } else {
                self.rejected += 1;
                self.fsal_valid = true;
                self.h = h * factor;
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
