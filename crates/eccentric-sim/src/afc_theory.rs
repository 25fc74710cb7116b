//! The AFC loop of Guo & Bodson in continuous time, integrated finely: the reference the
//! sampled implementation is checked against, and the setting of Lemma 1.
//!
//! States: the plant `x` (inputs `[u, d]`), the three copies of `P̂` that give
//! `w_F = P̂[w]` and `P̂[ū]`, the optional prefilter (`u = P̂2⁻¹[ū]`, Fig. 13), and
//! `θ`. With `α = α_d(t)` computed in closed form from the frequency profile:
//!
//! ```text
//! w = [cos α, sin α],  ū = wᵀθ,  u = prefilter[ū] (or ū),
//! y = C x + D_u u + D_d d(t),   w_F = P̂[w],   e = y + w_Fᵀθ − P̂[ū]  (or e = y),
//! dθ/dt = −g w_F e
//! ```
//!
//! integrated by classical RK4 with a fixed step ([`ContinuousAfc::integrate`]) or by
//! adaptive Dormand–Prince 5(4) between output instants
//! ([`ContinuousAfc::integrate_adaptive`], what the reproduction uses: at rtol 1e-13 it
//! is as close to a 2.5 µs RK4 reference as RK4 at 20 µs is, both at the rounding
//! floor, in about a seventh of the time; tested). With `P̂` equal to the plant's path
//! from `ū` to `y` and zero initial conditions, `e = w_Fᵀ(θ − θ*)` along the solution
//! (the paper's eq. (10)), so `‖θ − θ*‖` never increases (Lemma 1).

use crate::disturbance::{Disturbance, FrequencyProfile, HarmonicSeries};
use crate::ode::{DormandPrince, Rk4};
use eccentric::afc::Algorithm;
use eccentric_design::lti::{LtiError, StateSpace, TransferFunction};

/// A dense matrix in row-major order, for allocation-free products in the inner loop.
#[derive(Debug, Clone, PartialEq)]
struct Dense {
    rows: usize,
    cols: usize,
    v: Vec<f64>,
}

impl Dense {
    fn of(m: &nalgebra::DMatrix<f64>) -> Self {
        Self {
            rows: m.nrows(),
            cols: m.ncols(),
            v: (0..m.nrows())
                .flat_map(|i| (0..m.ncols()).map(move |j| (i, j)))
                .map(|(i, j)| m[(i, j)])
                .collect(),
        }
    }
    /// `out += self · x`.
    fn mul_add(&self, x: &[f64], out: &mut [f64]) {
        // Four columns (the paper's plant and its estimate, the loop's every evaluation):
        // the same products summed in the same order as the general loop's `sum` (from
        // −0.0, Rust's neutral element), written out so that the compiler sees the length.
        if let (4, Ok(x)) = (self.cols, <&[f64; 4]>::try_from(x)) {
            for (o, row) in out.iter_mut().zip(self.v.chunks_exact(4)).take(self.rows) {
                *o += -0.0 + row[0] * x[0] + row[1] * x[1] + row[2] * x[2] + row[3] * x[3];
            }
            return;
        }
        for (i, o) in out.iter_mut().enumerate().take(self.rows) {
            let row = &self.v[i * self.cols..(i + 1) * self.cols];
            *o += row.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
        }
    }
    fn at(&self, i: usize, j: usize) -> f64 {
        self.v[i * self.cols + j]
    }
}

/// A SISO continuous system in dense form.
#[derive(Debug, Clone, PartialEq)]
struct Siso {
    a: Dense,
    b: Vec<f64>,
    c: Vec<f64>,
    d: f64,
}

impl Siso {
    fn of(g: &TransferFunction) -> Result<Self, LtiError> {
        let s = g.to_state_space()?;
        Ok(Self {
            a: Dense::of(s.a()),
            b: (0..s.order()).map(|i| s.b()[(i, 0)]).collect(),
            c: (0..s.order()).map(|j| s.c()[(0, j)]).collect(),
            d: s.d()[(0, 0)],
        })
    }
    fn n(&self) -> usize {
        self.b.len()
    }
    fn output(&self, x: &[f64], u: f64) -> f64 {
        self.c.iter().zip(x).map(|(c, x)| c * x).sum::<f64>() + self.d * u
    }
    fn deriv(&self, x: &[f64], u: f64, dx: &mut [f64]) {
        for (o, b) in dx.iter_mut().zip(&self.b) {
            *o = b * u;
        }
        self.a.mul_add(x, dx);
    }
}

/// The continuous-time loop.
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuousAfc {
    plant_a: Dense,
    plant_b: Dense,
    plant_c: Vec<f64>,
    plant_d: [f64; 2],
    estimate: Siso,
    prefilter: Option<Siso>,
    profile: FrequencyProfile,
    series: HarmonicSeries,
    gain: f64,
    algorithm: Algorithm,
}

/// Offsets of the blocks of the state vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Plant order.
    pub plant: usize,
    /// `P̂` order.
    pub estimate: usize,
    /// Prefilter order (0 without one).
    pub prefilter: usize,
}

impl Layout {
    /// Total number of states.
    pub fn len(&self) -> usize {
        self.plant + 3 * self.estimate + self.prefilter + 2
    }
    /// Whether there is no state (never: θ is always there).
    pub fn is_empty(&self) -> bool {
        false
    }
    /// Index of `θ_c` (`θ_s` follows).
    pub fn theta(&self) -> usize {
        self.len() - 2
    }
}

/// The terms of [`ContinuousAfc::eval`] that depend on the time alone.
#[derive(Debug, Clone, Copy)]
struct TimeTerms {
    t: f64,
    /// `sin α(t)`, `cos α(t)`.
    s: f64,
    c: f64,
    /// `d(t)`.
    d: f64,
}

/// The signals of the loop at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoopSignals {
    /// Output `y`.
    pub y: f64,
    /// Command `u` into the plant.
    pub u: f64,
    /// Law output `ū = wᵀθ`.
    pub u_bar: f64,
    /// Filtered regressor.
    pub wf: [f64; 2],
    /// The error adapted on.
    pub error: f64,
    /// `θ`.
    pub theta: [f64; 2],
}

impl ContinuousAfc {
    /// The loop of `plant` (inputs `[u, d]`, output `y`) with a time-domain
    /// disturbance, the estimate `P̂`, an optional prefilter, gain and law.
    pub fn new(
        plant: &StateSpace,
        disturbance: &Disturbance,
        estimate: &TransferFunction,
        prefilter: Option<&TransferFunction>,
        gain: f64,
        algorithm: Algorithm,
    ) -> Result<Self, String> {
        let Disturbance::Time { profile, series } = disturbance else {
            return Err("the continuous AFC loop needs a time-domain disturbance".into());
        };
        if plant.inputs() != 2 || plant.outputs() != 1 {
            return Err("the plant must have inputs [u, d] and one output".into());
        }
        Ok(Self {
            plant_a: Dense::of(plant.a()),
            plant_b: Dense::of(plant.b()),
            plant_c: (0..plant.order()).map(|j| plant.c()[(0, j)]).collect(),
            plant_d: [plant.d()[(0, 0)], plant.d()[(0, 1)]],
            estimate: Siso::of(estimate).map_err(|e| e.to_string())?,
            prefilter: prefilter
                .map(Siso::of)
                .transpose()
                .map_err(|e| e.to_string())?,
            profile: *profile,
            series: series.clone(),
            gain,
            algorithm,
        })
    }

    /// The state layout.
    pub fn layout(&self) -> Layout {
        Layout {
            plant: self.plant_c.len(),
            estimate: self.estimate.n(),
            prefilter: self.prefilter.as_ref().map_or(0, Siso::n),
        }
    }

    /// The initial state: everything zero except `θ(0)`.
    pub fn initial_state(&self, theta0: [f64; 2]) -> Vec<f64> {
        let l = self.layout();
        let mut x = vec![0.0; l.len()];
        x[l.theta()] = theta0[0];
        x[l.theta() + 1] = theta0[1];
        x
    }

    /// The nominal parameters: `θ*` such that `wᵀθ* = −d` (the command that cancels the
    /// disturbance), for a single-harmonic fundamental `Λ cos(α + Φ)`. The minus sign is the
    /// crate's `y = P[u + d]` against the paper's `y = P[u − d]` (see
    /// `docs/errata.md#afc-1`).
    pub fn nominal_parameters(&self) -> Option<[f64; 2]> {
        match self.series.harmonics.as_slice() {
            [h] if h.order == 1 && self.series.frequency == 1.0 => {
                Some([-h.amplitude * h.phase.cos(), h.amplitude * h.phase.sin()])
            }
            _ => None,
        }
    }

    /// The signals at `(t, x)`; with `dx`, also the derivatives.
    pub fn eval(&self, t: f64, x: &[f64], dx: Option<&mut [f64]>) -> LoopSignals {
        self.eval_at(&self.time_terms(t), x, dx)
    }

    /// What depends on the time alone: the phase, its sine and cosine, the disturbance.
    fn time_terms(&self, t: f64) -> TimeTerms {
        let alpha = self.profile.phase(t);
        let (s, c) = crate::trig::sin_cos(alpha);
        TimeTerms {
            t,
            s,
            c,
            d: self.series.value(alpha),
        }
    }

    /// [`ContinuousAfc::eval`] with the time's terms computed.
    fn eval_at(&self, tt: &TimeTerms, x: &[f64], dx: Option<&mut [f64]>) -> LoopSignals {
        let l = self.layout();
        let (xp, rest) = x.split_at(l.plant);
        let (xc, rest) = rest.split_at(l.estimate);
        let (xs, rest) = rest.split_at(l.estimate);
        let (xu, rest) = rest.split_at(l.estimate);
        let (xf, th) = rest.split_at(l.prefilter);
        let theta = [th[0], th[1]];
        let (s, c, d) = (tt.s, tt.c, tt.d);
        let u_bar = c * theta[0] + s * theta[1];
        let u = match &self.prefilter {
            Some(f) => f.output(xf, u_bar),
            None => u_bar,
        };
        let y = self.plant_c.iter().zip(xp).map(|(a, b)| a * b).sum::<f64>()
            + self.plant_d[0] * u
            + self.plant_d[1] * d;
        let e = &self.estimate;
        let wf = [e.output(xc, c), e.output(xs, s)];
        let error = match self.algorithm {
            Algorithm::AugmentedError => {
                y + wf[0] * theta[0] + wf[1] * theta[1] - e.output(xu, u_bar)
            }
            Algorithm::Gradient => y,
        };
        if let Some(dx) = dx {
            let (dp, rest) = dx.split_at_mut(l.plant);
            let (dc, rest) = rest.split_at_mut(l.estimate);
            let (ds, rest) = rest.split_at_mut(l.estimate);
            let (du, rest) = rest.split_at_mut(l.estimate);
            let (df, dth) = rest.split_at_mut(l.prefilter);
            for (i, o) in dp.iter_mut().enumerate() {
                *o = self.plant_b.at(i, 0) * u + self.plant_b.at(i, 1) * d;
            }
            self.plant_a.mul_add(xp, dp);
            e.deriv(xc, c, dc);
            e.deriv(xs, s, ds);
            e.deriv(xu, u_bar, du);
            if let Some(f) = &self.prefilter {
                f.deriv(xf, u_bar, df);
            }
            dth[0] = -self.gain * wf[0] * error;
            dth[1] = -self.gain * wf[1] * error;
        }
        LoopSignals {
            y,
            u,
            u_bar,
            wf,
            error,
            theta,
        }
    }

    /// `f(t, x)` for an integrator starting at `t0`. A Runge–Kutta method's stages often
    /// share their time (RK4's second and third; a step's last stage and the next step's
    /// first): the time's terms (three transcendental functions) are kept from one
    /// evaluation to the next at the same `t`, bit for bit what they would be computed
    /// again.
    fn rhs(&self, t0: f64) -> impl FnMut(f64, &[f64], &mut [f64]) + '_ {
        let mut last = self.time_terms(t0);
        move |t, x, dx| {
            if t.to_bits() != last.t.to_bits() {
                last = self.time_terms(t);
            }
            self.eval_at(&last, x, Some(dx));
        }
    }

    /// Integrates from `t0` to `t1` in `steps` RK4 steps, calling `visit(t, x)` at the
    /// start and after every step; stops early (returning the time reached) if a state
    /// exceeds `limit` in magnitude or becomes non-finite.
    pub fn integrate(
        &self,
        x: &mut [f64],
        t0: f64,
        t1: f64,
        steps: usize,
        limit: f64,
        mut visit: impl FnMut(f64, &[f64]),
    ) -> Option<f64> {
        let mut rk = Rk4::new(x.len());
        let h = (t1 - t0) / steps as f64;
        let mut f = self.rhs(t0);
        visit(t0, x);
        for k in 0..steps {
            let t = t0 + k as f64 * h;
            rk.step(&mut f, t, x, h);
            let t = t0 + (k + 1) as f64 * h;
            visit(t, x);
            if x.iter().any(|v| !v.is_finite() || v.abs() > limit) {
                return Some(t);
            }
        }
        None
    }

    /// Integrates from `t0` to `t1` by adaptive Dormand–Prince 5(4) (relative tolerance
    /// `rtol`, absolute `1e-3 · rtol`), calling `visit(t, x)` at `t0` and at the
    /// `outputs` equally spaced instants after it, the last at `t1`; stops early
    /// (returning the output instant reached) if a state exceeds `limit` in magnitude or
    /// becomes non-finite there, or if the solver cannot meet the tolerance (a state
    /// growing without bound). The step adapts between outputs, never across one, so
    /// each visited state is the solution at its instant to the tolerance.
    #[allow(clippy::too_many_arguments)]
    pub fn integrate_adaptive(
        &self,
        x: &mut [f64],
        t0: f64,
        t1: f64,
        outputs: usize,
        rtol: f64,
        limit: f64,
        mut visit: impl FnMut(f64, &[f64]),
    ) -> Option<f64> {
        let h = (t1 - t0) / outputs as f64;
        let mut dp = DormandPrince::new(x.len(), rtol, 1e-3 * rtol, h);
        let mut f = self.rhs(t0);
        visit(t0, x);
        for k in 0..outputs {
            let (a, b) = (t0 + k as f64 * h, t0 + (k + 1) as f64 * h);
            let failed = dp.advance(&mut f, a, b, x).is_err();
            if failed || x.iter().any(|v| !v.is_finite() || v.abs() > limit) {
                return Some(b);
            }
            visit(b, x);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Mass, TwoMassSpringDamper};

    fn disturbance() -> Disturbance {
        Disturbance::Time {
            profile: FrequencyProfile::Sinusoid {
                offset: 18.0,
                amplitude: -15.0,
                rate: core::f64::consts::TAU / 5.0,
                phase: 0.0,
            },
            series: HarmonicSeries::single(1.0, 1.0, -1.0),
        }
    }

    /// The four-column product is the general loop's, bit for bit, signed zeros
    /// included (fixed seed, entries of every sign and scale, exact zeros among them).
    #[test]
    fn the_four_column_product_is_the_general_one_bit_for_bit() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            match seed % 7 {
                0 => 0.0,
                1 => -0.0,
                k => {
                    (seed >> 11) as f64 / (1u64 << 53) as f64
                        * 10f64.powi(k as i32 - 4)
                        * if seed & 1 == 0 { 1.0 } else { -1.0 }
                }
            }
        };
        for _ in 0..2000 {
            let m = Dense {
                rows: 4,
                cols: 4,
                v: (0..16).map(|_| next()).collect(),
            };
            let x: Vec<f64> = (0..4).map(|_| next()).collect();
            let init: Vec<f64> = (0..4).map(|_| next()).collect();
            let mut fast = init.clone();
            m.mul_add(&x, &mut fast);
            let mut general = init.clone();
            for (i, o) in general.iter_mut().enumerate() {
                *o += m.v[i * 4..(i + 1) * 4]
                    .iter()
                    .zip(&x)
                    .map(|(a, b)| a * b)
                    .sum::<f64>();
            }
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&fast), bits(&general), "{m:?} · {x:?} + {init:?}");
        }
    }

    fn paper_loop(algorithm: Algorithm) -> ContinuousAfc {
        let plant = TwoMassSpringDamper::paper(Mass::Second)
            .state_space()
            .unwrap();
        let p = plant.transfer_function(0, 0).unwrap();
        ContinuousAfc::new(&plant, &disturbance(), &p, None, 100.0, algorithm).unwrap()
    }

    /// Lemma 1 along the continuous loop of Fig. 11: ‖θ − θ*‖ never increases (beyond
    /// the integration error), and e = w_Fᵀ(θ − θ*) holds along the solution.
    #[test]
    fn lemma1_along_the_continuous_loop() {
        let m = paper_loop(Algorithm::AugmentedError);
        let ts = m.nominal_parameters().unwrap();
        let mut x = m.initial_state([0.0, 0.0]);
        let mut last = f64::INFINITY;
        let (mut worst_increase, mut worst_identity) = (0.0f64, 0.0f64);
        let stop = m.integrate(&mut x, 0.0, 3.0, 150_000, 1e9, |t, x| {
            let s = m.eval(t, x, None);
            let phi = [s.theta[0] - ts[0], s.theta[1] - ts[1]];
            let n = phi[0].hypot(phi[1]);
            worst_increase = worst_increase.max(n - last);
            last = n;
            let ideal = s.wf[0] * phi[0] + s.wf[1] * phi[1];
            worst_identity = worst_identity.max((s.error - ideal).abs());
        });
        assert!(stop.is_none());
        assert!(worst_increase < 1e-12, "‖φ‖ rose by {worst_increase:e}");
        assert!(
            worst_identity < 1e-9,
            "e − w_Fᵀφ reached {worst_identity:e}"
        );
        assert!(last < 0.05, "‖φ(3 s)‖ = {last}");
    }

    /// `integrate` keeps the time's terms between evaluations at the same time: the
    /// trajectory is, bit for bit, that of RK4 on `eval`, which computes them each time.
    #[test]
    fn integrate_is_rk4_on_eval_bit_for_bit() {
        let m = paper_loop(Algorithm::AugmentedError);
        let mut a = m.initial_state([0.0, 0.0]);
        let mut b = a.clone();
        let steps = 5_000;
        let (t0, t1) = (0.3, 1.3);
        m.integrate(&mut a, t0, t1, steps, 1e9, |_, _| {});
        let mut rk = Rk4::new(b.len());
        let mut f = |t: f64, x: &[f64], dx: &mut [f64]| {
            m.eval(t, x, Some(dx));
        };
        let h = (t1 - t0) / steps as f64;
        for k in 0..steps {
            rk.step(&mut f, t0 + k as f64 * h, &mut b, h);
        }
        assert!(a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()));
        assert!(a.iter().any(|v| *v != 0.0));
    }

    /// The adaptive integration the reproduction uses is as accurate as the 20 µs RK4
    /// it replaced: against RK4 at 2.5 µs (truncation error 8⁴ = 4096 times below the
    /// 20 µs one's) over 3 s of Fig. 11's augmented-error loop; and the gradient law
    /// diverges under it too.
    #[test]
    fn the_adaptive_integration_is_as_close_to_a_fine_reference_as_rk4_at_20_us() {
        let m = paper_loop(Algorithm::AugmentedError);
        let (t1, outputs) = (3.0, 3_000);
        let run_rk4 = |steps: usize| {
            let mut x = m.initial_state([0.0, 0.0]);
            let mut at = Vec::new();
            let stride = steps / outputs;
            let mut k = 0usize;
            m.integrate(&mut x, 0.0, t1, steps, 1e9, |_, x| {
                if k.is_multiple_of(stride) {
                    at.push(x.to_vec());
                }
                k += 1;
            });
            at
        };
        let fine = run_rk4(1_200_000);
        let coarse = run_rk4(150_000);
        let mut adaptive = Vec::new();
        let stop = m.integrate_adaptive(
            &mut m.initial_state([0.0, 0.0]),
            0.0,
            t1,
            outputs,
            1e-13,
            1e9,
            |_, x| adaptive.push(x.to_vec()),
        );
        assert!(stop.is_none());
        assert_eq!((adaptive.len(), coarse.len()), (fine.len(), fine.len()));
        let th = m.layout().theta();
        let worst = |a: &[Vec<f64>]| {
            a.iter()
                .zip(&fine)
                .map(|(p, q)| (p[th] - q[th]).hypot(p[th + 1] - q[th + 1]))
                .fold(0.0, f64::max)
        };
        let (ours, rk4) = (worst(&adaptive), worst(&coarse));
        // Both are at the rounding floor of the reference's 1.2 M steps (1.5e-13 and
        // 1.8e-13 with the library's `sin_cos` in the sweep's phase, about 1.8e-13 each
        // with `trig::sin_cos`), where they differ by rounding alone: the adaptive run's
        // error is asked to be at most 10 % above RK4's, in about a seventh of its time.
        assert!(
            ours <= 1.1 * rk4,
            "adaptive {ours:e} against RK4 at 20 µs {rk4:e}"
        );
        assert!(ours < 3e-13, "{ours:e}");

        let g = paper_loop(Algorithm::Gradient);
        let mut x = g.initial_state([0.0, 0.0]);
        let stop = g.integrate_adaptive(&mut x, 0.0, 8.0, 8_000, 1e-13, 1e6, |_, _| {});
        assert!(stop.is_some(), "the gradient law should diverge within 8 s");
    }

    /// The paper's Fig. 11 in continuous time: the gradient law diverges.
    #[test]
    fn the_continuous_gradient_diverges() {
        let m = paper_loop(Algorithm::Gradient);
        let mut x = m.initial_state([0.0, 0.0]);
        let stop = m.integrate(&mut x, 0.0, 8.0, 400_000, 1e6, |_, _| {});
        assert!(stop.is_some(), "the gradient law should diverge within 8 s");
    }

    #[test]
    fn nominal_parameters_cancel_the_disturbance() {
        let m = paper_loop(Algorithm::AugmentedError);
        let ts = m.nominal_parameters().unwrap();
        for t in [0.0, 0.7, 3.3] {
            let x = m.initial_state(ts);
            let s = m.eval(t, &x, None);
            let d = disturbance().value(t, 0.0);
            assert!((s.u + d).abs() < 1e-12);
        }
    }
}
