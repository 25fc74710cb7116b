use super::*;
use crate::Split;
use crate::pi::{PiConfig, PiParams, PiState};
use crate::testing;
use crate::{Measurement, Setpoint};
use proptest::prelude::*;
use std::vec::Vec;

const J: f64 = 0.0022;
const H: f64 = 1e-3;

fn pi_params<T: Float>() -> PiParams<T> {
    PiParams {
        kp: T::of(50.0 * J),
        ki: T::of(400.0 * J),
        inertia: T::of(J),
        sample_time: T::of(H),
        output_limit: T::infinity(),
    }
}

fn pi<T: Float>() -> PiConfig<T> {
    PiConfig::new(pi_params()).unwrap()
}

fn model<T: Float>(velocity: VelocityMeasurement) -> LoopModel<T> {
    LoopModel::from_pi(&pi_params(), T::of(J), velocity)
}

fn params<T: Float>(design: Design, hold: HoldCompensation, gain: f64) -> HarmonicAfcParams<T> {
    HarmonicAfcParams {
        model: model(VelocityMeasurement::Exact),
        design,
        hold,
        gain: T::of(gain),
        gain_per_radian: T::infinity(),
        amplitude_limit: T::infinity(),
    }
}

type Afc<T> = HarmonicAfcConfig<PiConfig<T>, T, 4>;

fn afc<T: Float>(orders: &[u32], p: HarmonicAfcParams<T>) -> Afc<T> {
    HarmonicAfcConfig::new(pi(), orders, p).unwrap()
}

fn input<T: Float>(x: f64, v: f64, vd: f64) -> VelocityInput<T> {
    VelocityInput {
        setpoint: Setpoint {
            velocity: T::of(vd),
            acceleration: T::zero(),
        },
        measurement: Measurement {
            position: T::of(x),
            velocity: T::of(v),
        },
    }
}

fn c(re: f64, im: f64) -> Complex<f64> {
    Complex::new(re, im)
}

#[test]
fn refuses_bad_parameters_by_name() {
    let good = params::<f64>(Design::Sampled, HoldCompensation::IntervalAverage, 10.0);
    let new = |orders: &[u32], p| HarmonicAfcConfig::<_, f64, 3>::new(pi(), orders, p);
    assert!(new(&[12, 18, 36], good).is_ok());
    for orders in [&[][..], &[12, 18, 36, 48][..], &[0][..], &[12, 12][..]] {
        assert_eq!(
            new(orders, good).unwrap_err().field(),
            "orders",
            "{orders:?}"
        );
    }
    type Setter = fn(&mut HarmonicAfcParams<f64>, f64);
    let fields: [(&str, Setter); 6] = [
        ("inertia", |p, x| p.model.inertia = x),
        ("kp", |p, x| p.model.kp = x),
        ("sample_time", |p, x| p.model.sample_time = x),
        ("gain", |p, x| p.gain = x),
        ("gain_per_radian", |p, x| p.gain_per_radian = x),
        ("amplitude_limit", |p, x| p.amplitude_limit = x),
    ];
    for (name, set) in fields {
        for bad in [0.0, -1.0, f64::NAN] {
            let mut p = good;
            set(&mut p, bad);
            assert_eq!(new(&[12], p).unwrap_err().field(), name, "{name} = {bad}");
        }
    }
    let mut p = good;
    p.model.ki = -1.0;
    assert_eq!(new(&[12], p).unwrap_err().field(), "ki");
    // k_P h / J > 2: the P part alone puts a pole outside the unit circle.
    let mut p = good;
    p.model.kp = 2.5 * J / H;
    assert_eq!(new(&[12], p).unwrap_err().field(), "kp");
    // Above the speed loop's bandwidth k_P/J = 50 s⁻¹, counting every order.
    let mut p = good;
    p.gain = 51.0;
    assert_eq!(new(&[12], p).unwrap_err().field(), "gain");
    p.gain = 17.0;
    assert!(new(&[12, 18], p).is_ok());
    assert_eq!(new(&[12, 18, 36], p).unwrap_err().field(), "gain");
    // A model at another period than the inner PI.
    let mut p = good;
    p.model.sample_time = 2e-3;
    assert_eq!(new(&[12], p).unwrap_err().field(), "sample_time");
    // Infinity is allowed where the docs say so.
    let mut p = good;
    p.gain_per_radian = f64::INFINITY;
    p.amplitude_limit = f64::INFINITY;
    assert!(new(&[12], p).is_ok());
}

#[test]
fn loop_stability_is_decided_by_the_poles() {
    // P loop with exact velocity: pole 1 − k_P h/J, stable iff k_P h/J < 2.
    for (kp_ratio, stable) in [(1.9, true), (2.1, false)] {
        let m = LoopModel {
            inertia: J,
            kp: kp_ratio * J / H,
            ki: 0.0,
            sample_time: H,
            velocity: VelocityMeasurement::Exact,
        };
        assert_eq!(m.validate().is_ok(), stable, "{kp_ratio}");
    }
    // With a difference of angles the P loop's poles are the roots of
    // z² + (b k_P − 1) z + b k_P, b = h/(2J): unstable once b k_P ≥ 1.
    for (bkp, stable) in [(0.95, true), (1.05, false)] {
        let m = LoopModel {
            inertia: J,
            kp: bkp * 2.0 * J / H,
            ki: 0.0,
            sample_time: H,
            velocity: VelocityMeasurement::Difference,
        };
        assert_eq!(m.validate().is_ok(), stable, "{bkp}");
    }
    assert!(
        model::<f64>(VelocityMeasurement::Difference)
            .validate()
            .is_ok()
    );
}

/// A second implementation of the sampled loop: the rigid rotor integrated exactly over
/// each hold, the PI through the trait, a held command or a continuous torque injected.
/// Returns the steady-state complex amplitudes of the measured velocity and of the PI's
/// command at `ω`, fitted by least squares.
fn simulate_loop(
    omega: f64,
    velocity: VelocityMeasurement,
    held: bool,
) -> (Complex<f64>, Complex<f64>) {
    let p = pi::<f64>();
    let mut s = PiState::default();
    let (mut x, mut v, mut x_prev) = (0.0f64, 0.0f64, 0.0f64);
    let jw = c(0.0, omega);
    let theta = omega * H;
    let (n_skip, n_fit) = (30_000, 4000);
    let (mut a, mut b) = ([[0.0f64; 2]; 2], [[0.0f64; 2]; 2]);
    for n in 0..n_skip + n_fit {
        let t = n as f64 * H;
        let vm = match velocity {
            VelocityMeasurement::Exact => v,
            VelocityMeasurement::Difference if n > 0 => (x - x_prev) / H,
            VelocityMeasurement::Difference => v,
        };
        let u_pi = Compensator::update(&p, &mut s, input(0.0, vm, 0.0));
        if n >= n_skip {
            let basis = [(omega * t).cos(), -(omega * t).sin()];
            for i in 0..2 {
                for k in 0..2 {
                    a[i][k] += basis[i] * basis[k];
                }
                b[0][i] += basis[i] * vm;
                b[1][i] += basis[i] * u_pi;
            }
        }
        let e = (jw * t).exp();
        let (mut u, mut dv, mut dx) = (u_pi, 0.0, 0.0);
        if held {
            u += e.re;
        } else {
            dv = (e * ((c(0.0, theta)).exp() - 1.0) / jw).re / J;
            dx = (e * ((c(0.0, theta)).exp() - 1.0 - c(0.0, theta)) / (jw * jw)).re / J;
        }
        x_prev = x;
        x += v * H + 0.5 * H * H * u / J + dx;
        v += H * u / J + dv;
    }
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let solve = |r: [f64; 2]| {
        c(
            (r[0] * a[1][1] - r[1] * a[0][1]) / det,
            (a[0][0] * r[1] - a[1][0] * r[0]) / det,
        )
    };
    (solve(b[0]), solve(b[1]))
}

/// The closed-form responses against the simulated loop, for both velocity measurements,
/// below and above the Nyquist frequency.
#[test]
fn loop_responses_match_a_simulation_of_the_sampled_loop() {
    for velocity in [VelocityMeasurement::Exact, VelocityMeasurement::Difference] {
        let m = model::<f64>(velocity);
        for omega in [3.0, 12.0, 60.0, 400.0, 1500.0, 2600.0, 4100.0] {
            let (y_held, _) = simulate_loop(omega, velocity, true);
            let (y_dist, u_dist) = simulate_loop(omega, velocity, false);
            let close = |got: Complex<f64>, want: Complex<f64>, what: &str| {
                assert!(
                    (got - want).norm() <= 1e-7 * want.norm().max(1e-6),
                    "{velocity:?} ω = {omega} {what}: simulated {got}, closed form {want}"
                );
            };
            close(y_held, m.held_response(omega), "P_u");
            close(y_dist, m.disturbance_response(omega), "P_τ");
            close(u_dist, m.command_response(omega), "−C P_τ");
        }
    }
}

#[test]
fn responses_are_regular_where_their_factors_are_not() {
    for velocity in [VelocityMeasurement::Exact, VelocityMeasurement::Difference] {
        let m = model::<f64>(velocity);
        // Standstill: the integrator rejects a constant torque entirely.
        assert_eq!(m.held_response(0.0).norm(), 0.0);
        assert_eq!(m.disturbance_response(0.0).norm(), 0.0);
        assert!((m.command_response(0.0) + 1.0).norm() < 1e-12);
        // Nyquist, where a difference of angles cannot see a held command.
        let nyquist = core::f64::consts::PI / H;
        assert!(m.disturbance_response(nyquist).norm().is_finite());
        if velocity == VelocityMeasurement::Difference {
            assert!(m.held_response(nyquist).norm() < 1e-12);
        }
    }
    let q = model::<f64>(VelocityMeasurement::Exact).interval_average(1e-9);
    assert!((q - 1.0).norm() < 1e-12);
    // Exact velocity: the interval-averaged held command acts as the disturbance does.
    let m = model::<f64>(VelocityMeasurement::Exact);
    for omega in [5.0, 700.0, 3000.0] {
        let lhs = m.interval_average(omega) * m.held_response(omega);
        assert!((lhs - m.disturbance_response(omega)).norm() < 1e-12 * lhs.norm());
    }
}

/// The true disturbance of the surrogate: `Σ Re(c_k e^{j k v0 t})`.
struct Surrogate {
    orders: Vec<u32>,
    truth: Vec<Complex<f64>>,
    v0: f64,
}

impl Surrogate {
    fn three_orders(v0: f64) -> Self {
        Self {
            orders: vec![12, 18, 36],
            truth: vec![c(0.02, -0.01), c(-0.006, 0.008), c(0.004, 0.003)],
            v0,
        }
    }

    /// The linear loop: the rotor integrated exactly over each hold against the continuous
    /// disturbance at the nominal phase `k v0 t`, the AFC given the nominal angle `v0 t`
    /// and the true velocity. Returns `|ĉ_k − c_k|` for every sample and order.
    fn run<T: Float, const M: usize>(
        &self,
        afc: &HarmonicAfcConfig<PiConfig<T>, T, M>,
        n: usize,
    ) -> Vec<Vec<f64>> {
        self.run_towards(afc, n, &self.truth)
    }

    /// The same, measuring the distance to `target` instead of the true coefficients.
    fn run_towards<T: Float, const M: usize>(
        &self,
        afc: &HarmonicAfcConfig<PiConfig<T>, T, M>,
        n: usize,
        target: &[Complex<f64>],
    ) -> Vec<Vec<f64>> {
        let mut s = HarmonicAfcState::new(PiState::default());
        let mut v = self.v0;
        let mut errors = Vec::with_capacity(n);
        for step in 0..n {
            let t = step as f64 * H;
            let u = afc.update(&mut s, input(self.v0 * t, v, self.v0)).as_f64();
            let mut dv = H * u / J;
            for (&k, &ck) in self.orders.iter().zip(&self.truth) {
                let jw = c(0.0, f64::from(k) * self.v0);
                dv += (ck * (jw * t).exp() * ((jw * H).exp() - 1.0) / jw).re / J;
            }
            v += dv;
            errors.push(
                s.coefficients
                    .iter()
                    .zip(target)
                    .map(|(ab, ck)| (c(ab[0].as_f64(), -ab[1].as_f64()) - ck).norm())
                    .collect(),
            );
            if !v.is_finite() || v.abs() > 1e6 {
                break;
            }
        }
        errors
    }
}

/// The slope of `ln e` against time over samples `[from, to)` (least squares).
fn decay_rate(errors: &[f64], from: usize, to: usize) -> f64 {
    let (mut sx, mut sy, mut sxx, mut sxy, mut m) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (k, e) in errors.iter().enumerate().take(to).skip(from) {
        let (x, y) = (k as f64 * H, e.ln());
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        m += 1.0;
    }
    -(m * sxy - sx * sy) / (m * sxx - sx * sx)
}

/// Against the averaged error dynamics: on the linear loop with an exact model every
/// order's error decays at `λ = −ln(1 − μ/2)/h`, `μ = 1 − e^{−g h}`, and the estimates
/// converge to the disturbance's own coefficients.
#[test]
fn every_order_converges_at_the_averaged_rate_to_the_true_coefficients() {
    let gain = 8.0;
    let mu = -(-gain * H).exp_m1();
    let predicted = -(1.0 - mu / 2.0).ln() / H;
    for v0 in [20.0, 60.0] {
        let plant = Surrogate::three_orders(v0);
        let a = afc::<f64>(
            &plant.orders,
            params(Design::Sampled, HoldCompensation::IntervalAverage, gain),
        );
        let errors = plant.run(&a, 8000);
        for (i, ck) in plant.truth.iter().enumerate() {
            let e: Vec<f64> = errors.iter().map(|row| row[i]).collect();
            let rate = decay_rate(&e, 500, 2500);
            assert!(
                (rate - predicted).abs() < 0.05 * predicted,
                "v0 = {v0}, order {}: fitted {rate} 1/s, averaging predicts {predicted} 1/s",
                plant.orders[i]
            );
            assert!(
                e[7999] < 1e-8 * ck.norm(),
                "order {}: {}",
                plant.orders[i],
                e[7999]
            );
        }
    }
}

/// The plain regressor converges to the coefficients rotated by half a sample and scaled
/// by the hold's sinc, as the fixed point `c P_τ/(Q P_u)` says.
#[test]
fn the_plain_regressor_converges_to_the_predicted_fixed_point() {
    let plant = Surrogate::three_orders(40.0);
    let a = afc::<f64>(
        &plant.orders,
        params(Design::Sampled, HoldCompensation::Plain, 8.0),
    );
    let mut s = HarmonicAfcState::new(PiState::default());
    let mut v = plant.v0;
    for step in 0..8000 {
        let t = step as f64 * H;
        let u = a.update(&mut s, input(plant.v0 * t, v, plant.v0));
        let mut dv = H * u / J;
        for (&k, &ck) in plant.orders.iter().zip(&plant.truth) {
            let jw = c(0.0, f64::from(k) * plant.v0);
            dv += (ck * (jw * t).exp() * ((jw * H).exp() - 1.0) / jw).re / J;
        }
        v += dv;
    }
    let m = model::<f64>(VelocityMeasurement::Exact);
    for (i, (&k, &ck)) in plant.orders.iter().zip(&plant.truth).enumerate() {
        let omega = f64::from(k) * plant.v0;
        let want = ck * m.interval_average(omega);
        let got = c(s.coefficients[i][0], -s.coefficients[i][1]);
        assert!(
            (got - want).norm() < 1e-8 * ck.norm(),
            "order {k}: {got} vs {want}"
        );
        assert!((got - ck).norm() > 1e-3 * ck.norm(), "the bias is visible");
    }
}

/// The continuous design diverges once `k v h` passes about π, where the hold's lag turns
/// the averaged factor's real part negative; the sampled design converges on both sides.
#[test]
fn the_continuous_design_diverges_beyond_the_nyquist_speed() {
    let order = 36u32;
    let continuous = afc::<f64>(
        &[order],
        params(Design::Continuous, HoldCompensation::Plain, 4.0),
    );
    let m = model::<f64>(VelocityMeasurement::Exact);
    let re_r = |v: f64| {
        let w = f64::from(order) * v;
        (m.held_response(w) / continuous.design_response(w)).re
    };
    // The first speed above which Re r < 0, by bisection.
    let (mut lo, mut hi) = (10.0, 150.0);
    assert!(re_r(lo) > 0.0 && re_r(hi) < 0.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if re_r(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    let theta = f64::from(order) * lo * H;
    assert!(
        (theta - core::f64::consts::PI).abs() < 0.1 * core::f64::consts::PI,
        "threshold k v h = {theta}"
    );
    let sampled = afc::<f64>(
        &[order],
        params(Design::Sampled, HoldCompensation::Plain, 4.0),
    );
    for (factor, continuous_converges) in [(0.9, true), (1.1, false)] {
        let plant = Surrogate {
            orders: vec![order],
            truth: vec![c(0.004, 0.003)],
            v0: factor * lo,
        };
        // The plain regressor's fixed point `c Q` (previous test): measure against it.
        let w = f64::from(order) * plant.v0;
        let target = [plant.truth[0] * m.interval_average(w)];
        let initial = target[0].norm();
        let last = |errors: Vec<Vec<f64>>| errors.last().unwrap()[0];
        let e_cont = last(plant.run_towards(&continuous, 20_000, &target));
        let e_samp = last(plant.run_towards(&sampled, 20_000, &target));
        assert!(e_samp < 1e-6 * initial, "sampled at {factor}: {e_samp}");
        if continuous_converges {
            assert!(e_cont < 0.5 * initial, "continuous at {factor}: {e_cont}");
        } else {
            assert!(e_cont > 10.0 * initial, "continuous at {factor}: {e_cont}");
        }
    }
}

/// A seeded standard normal sequence (xorshift64* and Box–Muller), for the noise test.
struct Gaussian(u64);

impl Gaussian {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn next(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (core::f64::consts::TAU * u2).cos()
    }
}

/// Against the noise formula of the module docs: white noise on the measured velocity
/// leaves each coefficient with `E|φ|² ≈ μ |S|² σ²/(|G|² (1 − μ/4))`.
#[test]
fn coefficient_noise_matches_the_formula() {
    let (v0, sigma, gain) = (20.0, 0.05, 8.0);
    let plant = Surrogate::three_orders(v0);
    let a = afc::<f64>(
        &plant.orders,
        params(Design::Sampled, HoldCompensation::IntervalAverage, gain),
    );
    let mut s = HarmonicAfcState::new(PiState::default());
    let mut noise = Gaussian(0x9E37_79B9_7F4A_7C15);
    let mut v = v0;
    let (skip, n) = (3000, 200_000);
    let mut sums = [0.0f64; 3];
    for step in 0..skip + n {
        let t = step as f64 * H;
        let u = a.update(&mut s, input(v0 * t, v + sigma * noise.next(), v0));
        let mut dv = H * u / J;
        for (&k, &ck) in plant.orders.iter().zip(&plant.truth) {
            let jw = c(0.0, f64::from(k) * v0);
            dv += (ck * (jw * t).exp() * ((jw * H).exp() - 1.0) / jw).re / J;
        }
        v += dv;
        if step >= skip {
            for (i, ck) in plant.truth.iter().enumerate() {
                sums[i] += (c(s.coefficients[i][0], -s.coefficients[i][1]) - ck).norm_sqr();
            }
        }
    }
    let m = model::<f64>(VelocityMeasurement::Exact);
    let mu = -(-gain * H).exp_m1();
    for (i, &k) in plant.orders.iter().enumerate() {
        let w = f64::from(k) * v0;
        let z = c(0.0, w * H).exp();
        // S = 1/(1 + C G_u), C = k_P + k_I h z/(z − 1), G_u = (h/J)/(z − 1).
        let pi_z = z * (400.0 * J * H) / (z - 1.0) + 50.0 * J;
        let sensitivity = 1.0 / (pi_z * (H / J) / (z - 1.0) + 1.0);
        let gk = m.interval_average(w) * m.held_response(w);
        let want = mu * sensitivity.norm_sqr() * sigma * sigma / (gk.norm_sqr() * (1.0 - mu / 4.0));
        let got = sums[i] / n as f64;
        assert!(
            (got / want - 1.0).abs() < 0.1,
            "order {k}: E|φ|² = {got:e}, formula {want:e}"
        );
    }
}

#[test]
fn one_sample_by_hand() {
    let p = HarmonicAfcParams {
        hold: HoldCompensation::IntervalAverage,
        gain_per_radian: 2.0,
        ..params::<f64>(Design::Sampled, HoldCompensation::IntervalAverage, 24.0)
    };
    let a = afc::<f64>(&[12, 18], p);
    let mut s = HarmonicAfcState::new(PiState::default());
    s.coefficients[0] = [0.01, -0.02];
    s.coefficients[1] = [0.003, 0.004];
    let (x, v, vd) = (7.3, 9.0, 8.8);
    let u = a.update(&mut s, input(x, v, vd));
    let y = v - vd;
    let g = 18.0f64.min(24.0); // 2/rad · 9 rad/s
    let mu = 1.0 - (-g * H).exp();
    let m = model::<f64>(VelocityMeasurement::Exact);
    let xw = x - core::f64::consts::TAU * (x / core::f64::consts::TAU).round();
    let mut ff = 0.0;
    for (i, (k, old)) in [(12.0, c(0.01, 0.02)), (18.0, c(0.003, -0.004))]
        .into_iter()
        .enumerate()
    {
        let w = k * v;
        let q = m.interval_average(w);
        let gk = q * m.held_response(w);
        let delta2 = (1e-6 / (50.0 * J)).powi(2);
        let rot = c(0.0, k * xw).exp();
        let new = old + rot.conj() * gk.conj() * (mu * y / (gk.norm_sqr() + delta2));
        assert!((c(s.coefficients[i][0], -s.coefficients[i][1]) - new).norm() < 1e-15);
        ff -= (new * q * rot).re;
    }
    let u_pi = Compensator::update(&pi::<f64>(), &mut PiState::default(), input(x, v, vd));
    assert!((s.feedforward - ff).abs() < 1e-15);
    assert!((u - (u_pi + ff)).abs() < 1e-15);
    assert_eq!((s.error, s.rate), (y, g));
}

/// At standstill nothing is learnt and the feedforward is `−Σ a_k cos kx + b_k sin kx`;
/// the rate follows the schedule.
#[test]
fn the_schedule_freezes_the_coefficients_at_standstill() {
    let p = HarmonicAfcParams {
        gain_per_radian: 0.5,
        ..params::<f64>(Design::Sampled, HoldCompensation::IntervalAverage, 20.0)
    };
    let a = afc::<f64>(&[12, 18], p);
    assert_eq!(a.rate(0.0), 0.0);
    assert_eq!(a.rate(-10.0), 5.0);
    assert_eq!(a.rate(100.0), 20.0);
    let mut s = HarmonicAfcState::new(PiState::default());
    s.coefficients = [[0.02, -0.01], [0.005, 0.007], [0.0; 2], [0.0; 2]];
    let before = s.coefficients;
    let x = 1.234;
    a.update(&mut s, input(x, 0.0, 0.3));
    assert_eq!(s.coefficients, before);
    let want = -(0.02 * (12.0 * x).cos() - 0.01 * (12.0 * x).sin())
        - (0.005 * (18.0 * x).cos() + 0.007 * (18.0 * x).sin());
    assert!((s.feedforward - want).abs() < 1e-15);
}

#[test]
fn projection_bounds_every_order() {
    let p = HarmonicAfcParams {
        amplitude_limit: 0.05,
        ..params::<f64>(Design::Sampled, HoldCompensation::IntervalAverage, 16.0)
    };
    let a = afc::<f64>(&[12, 18, 36], p);
    let mut s = HarmonicAfcState::new(PiState::default());
    for k in 0..2000 {
        let t = k as f64 * H;
        // An error at order 12's frequency: its coefficient grows until the bound.
        a.update(&mut s, input(5.0 * t, 5.0, 5.0 - 3.0 * (60.0 * t).cos()));
        for [ak, bk] in &s.coefficients[..3] {
            assert!(ak.hypot(*bk) <= 0.05 * (1.0 + 1e-12));
        }
    }
    assert!(
        s.coefficients[0][0].hypot(s.coefficients[0][1]) > 0.049,
        "the bound is reached"
    );
}

#[test]
fn telemetry_reports_every_coefficient_by_order() {
    let a = afc::<f64>(
        &[12, 36],
        params(Design::Sampled, HoldCompensation::IntervalAverage, 5.0),
    );
    let mut s = HarmonicAfcState::new(PiState::default());
    a.update(&mut s, input(0.3, 4.0, 4.5));
    let signals = testing::telemetry(&a, &s);
    let names: Vec<(&str, Option<u32>)> = signals.iter().map(|(s, _)| (s.name, s.index)).collect();
    assert_eq!(
        names,
        [
            ("a", Some(12)),
            ("b", Some(12)),
            ("a", Some(36)),
            ("b", Some(36)),
            ("afc_feedforward", None),
            ("afc_error", None),
            ("afc_rate", None),
            ("afc_fault", None),
            ("afc_faults", None),
            ("integral", None),
            ("saturated", None),
            ("fault", None),
            ("faults", None),
        ]
    );
    let values: Vec<f64> = signals.iter().map(|(_, v)| *v).collect();
    assert_eq!(
        values[..7],
        [
            s.coefficients[0][0],
            s.coefficients[0][1],
            s.coefficients[1][0],
            s.coefficients[1][1],
            s.feedforward,
            s.error,
            s.rate,
        ]
    );
    assert_eq!(a.orders(), [12, 36]);
    assert_eq!(a.trigger(), Trigger::Period(H));
}

fn precision_gap<T: Float>() -> f64 {
    let p64 = HarmonicAfcParams {
        gain_per_radian: 1.0,
        ..params::<f64>(Design::Sampled, HoldCompensation::IntervalAverage, 16.0)
    };
    let pt = HarmonicAfcParams {
        gain_per_radian: T::one(),
        ..params::<T>(Design::Sampled, HoldCompensation::IntervalAverage, 16.0)
    };
    let reference = afc::<f64>(&[12, 18, 36], p64);
    let candidate = afc::<T>(&[12, 18, 36], pt);
    let rs = HarmonicAfcState::new(PiState::default());
    let cs = HarmonicAfcState::new(PiState::default());
    testing::precision_gap_of(
        &mut Split::new(reference, rs),
        &mut Split::new(candidate, cs),
        4000,
        |k| {
            let t = k as f64 * H;
            let v = 10.0 + 5.0 * t;
            let x = 10.0 * t + 2.5 * t * t;
            let ripple = 0.02 * (12.0 * x).cos() + 0.01 * (18.0 * x + 1.0).sin();
            input(x, v + ripple, v)
        },
    )
}

#[test]
fn f32_and_f64_agree() {
    assert_eq!(precision_gap::<f64>(), 0.0);
    let gap = precision_gap::<f32>();
    assert!(gap < 1e-4, "f32 command deviates by {gap} N m");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Never a non-finite command, for any finite inputs, gains and designs.
    #[test]
    fn finite_command_for_finite_inputs(
        gain in 1e-3f64..16.6,
        per_radian in 1e-3f64..1e3,
        which in 0usize..4,
        samples in proptest::collection::vec(
            (-1e7f64..1e7, -1e4f64..1e4, -1e4f64..1e4), 1..200),
    ) {
        let design = if which % 2 == 0 { Design::Sampled } else { Design::Continuous };
        let hold = if which / 2 == 0 { HoldCompensation::IntervalAverage } else { HoldCompensation::Plain };
        let p = HarmonicAfcParams {
            gain_per_radian: per_radian as f32,
            amplitude_limit: f32::INFINITY,
            ..params::<f32>(design, hold, gain)
        };
        let a = afc::<f32>(&[12, 18, 36], p);
        let mut s = HarmonicAfcState::new(PiState::default());
        for (x, v, vd) in samples {
            let u = a.update(&mut s, input(x, v, vd));
            prop_assert!(u.is_finite(), "u = {u}");
        }
    }
}

/// The AFC of the robustness tests on the AEC paper's rigid plant: orders 1 and 2 at a
/// modest gain, the coefficients bounded by 1 N m, the robust speed check on the AFC and on
/// its PI (or neither).
fn robust<T: Float>(checked: bool) -> Afc<T> {
    let p = HarmonicAfcParams {
        amplitude_limit: T::one(),
        gain_per_radian: T::one(),
        ..params::<T>(Design::Sampled, HoldCompensation::IntervalAverage, 10.0)
    };
    if checked {
        let pi = pi::<T>().with_plausibility(testing::robust_speed_check());
        HarmonicAfcConfig::new(pi, &[1, 2], p)
            .unwrap()
            .with_plausibility(testing::robust_speed_check())
    } else {
        afc(&[1, 2], p)
    }
}

/// Closed loop through [`testing::fault_recovery`]: the corruption applied to the measured
/// velocity (`target` 0), the angle (1) or both (2).
fn recovery<T: Float>(
    checked: bool,
    target: usize,
    first: usize,
    faults: &[testing::Corruption],
) -> testing::Recovery {
    testing::rigid_motion_recovery(
        &robust::<T>(checked),
        HarmonicAfcState::new(PiState::default()),
        target,
        first,
        faults,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Any reading of the angle and the velocity, f32 and f64, default and robust: every
    /// command is finite.
    #[test]
    fn every_command_is_finite(
        (first, faults) in testing::burst(500..1500, 80, testing::anything()),
        target in 0usize..3,
    ) {
        for checked in [false, true] {
            for r in [
                recovery::<f64>(checked, target, first, &faults),
                recovery::<f32>(checked, target, first, &faults),
            ] {
                prop_assert!(r.finite, "{checked}: {r:?}");
            }
        }
    }

    /// Faults the check tells and errors it cannot, on the velocity: back within 1 % of
    /// the fault-free command within 0.5 s of the end of the faults, f32 and f64.
    #[test]
    fn recovers_from_any_fault_burst(
        (first, faults) in testing::burst(
            1000..2000, 20, testing::recoverable(6.3, 100.0, 0.25)),
    ) {
        for r in [
            recovery::<f64>(true, 0, first, &faults),
            recovery::<f32>(true, 0, first, &faults),
        ] {
            prop_assert!(r.finite && r.recovery <= 500, "{r:?}");
        }
    }

    /// A burst of non-finite angles: refused, held, back to the fault-free run.
    #[test]
    fn recovers_from_non_finite_angles(
        (first, faults) in testing::burst(1000..2000, 20, prop_oneof![
            Just(testing::Corruption::Nan),
            any::<bool>().prop_map(testing::Corruption::Infinite),
        ]),
    ) {
        for r in [
            recovery::<f64>(true, 1, first, &faults),
            recovery::<f32>(true, 1, first, &faults),
        ] {
            prop_assert!(r.finite && r.recovery <= 500, "{r:?}");
        }
    }
}

/// One NaN velocity, one NaN angle, one +10⁴ rad/s glitch (refused by the rate bound):
/// the coefficients and the inner PI are untouched, the command held, every refusal
/// counted; the next good sample adapts again.
#[test]
fn a_bad_sample_is_refused_and_leaves_the_coefficients_alone() {
    let a = robust::<f64>(true);
    let mut s = HarmonicAfcState::new(PiState::default());
    let mut u = 0.0;
    for k in 0..100 {
        let x = 0.02 * k as f64;
        u = a.update(&mut s, input(x, 20.0 + 0.1 * (3.0 * x).sin(), 20.0));
    }
    let before = s;
    assert!(before.coefficients[0] != [0.0; 2]);
    for bad in [
        input(2.0, f64::NAN, 20.0),
        input(f64::NAN, 20.0, 20.0),
        input(2.0, 1e4, 20.0),
        input(2.0, 20.0, f64::INFINITY),
    ] {
        assert_eq!(a.update(&mut s, bad), u);
        assert_eq!(s.coefficients, before.coefficients);
        assert_eq!(s.inner, before.inner);
    }
    assert_eq!((s.fault.count, s.fault.active), (4, true));
    assert_eq!(s.fault.last_kind, Some(FaultKind::NotFinite));
    let next = a.update(&mut s, input(2.0, 20.05, 20.0));
    assert!(next.is_finite() && !s.fault.active);
    assert!(s.coefficients != before.coefficients);
}
