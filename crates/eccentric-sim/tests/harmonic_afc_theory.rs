//! The harmonic AFC's stable gain range, from the exact closed loop at a constant speed.
//!
//! At a constant speed `v0` with an exact velocity, the sampled loop of the rigid rotor,
//! the PI and the harmonic AFC is linear and time-invariant in the rotating coordinates
//! `ψ_k = ĉ_k e^{jα_k}` of each order: with the deviation `y_n = v_n − v_d`,
//!
//! ```text
//! i_n      = i_{n−1} − k_I h y_n                    (the PI's integrator, backward Euler)
//! ψ'_k     = ψ_k + μ y_n conj(G_k)/(|G_k|² + δ²)    (the update, ĉ_{k,n+1} e^{jα_{k,n}})
//! u_n      = −k_P y_n + i_n − Σ_k Re(Q_k ψ'_k)
//! v_{n+1}  = v_n + (h/J) u_n,    ψ_{k,n+1} = e^{jω_k h} ψ'_k
//! ```
//!
//! so its spectral radius decides stability exactly, and `−ln ρ / h` is the slowest decay
//! rate. These tests measure it against the averaged rate `λ = −ln(1 − μ/2)/h` and find
//! the largest stable gain.

use eccentric::harmonic_afc::{LoopModel, VelocityMeasurement};
use nalgebra::Complex;
use nalgebra::DMatrix;

const J: f64 = 0.0022;
const H: f64 = 1e-3;
const KI: f64 = 400.0 * J;

fn model(kp: f64) -> LoopModel<f64> {
    LoopModel {
        inertia: J,
        kp,
        ki: KI,
        sample_time: H,
        velocity: VelocityMeasurement::Exact,
    }
}

/// The transition matrix of the loop (PI gain `kp`) at `v0` with `orders` and adaptation
/// rate `g`.
fn transition(kp: f64, v0: f64, orders: &[u32], g: f64) -> DMatrix<f64> {
    let m = model(kp);

    let n = 2 + 2 * orders.len();
    let mu = -(-g * H).exp_m1();
    let delta2 = (1e-6 / kp).powi(2);
    // Row vectors of y_n, u_n and ψ'_k as linear functions of the state
    // [v, i_{n−1}, Re ψ_1, Im ψ_1, …].
    let mut y = vec![0.0; n];
    y[0] = 1.0;
    let mut i_n = vec![0.0; n];
    i_n[1] = 1.0;
    i_n[0] = -KI * H;
    let mut u: Vec<f64> = (0..n).map(|j| -kp * y[j] + i_n[j]).collect();
    let mut next = DMatrix::<f64>::zeros(n, n);
    for (idx, &k) in orders.iter().enumerate() {
        let w = f64::from(k) * v0;
        let q = m.interval_average(w);
        let gk = q * m.held_response(w);
        let step = gk.conj() * (mu / (gk.norm_sqr() + delta2));
        let (re, im) = (2 + 2 * idx, 3 + 2 * idx);
        // ψ' = ψ + step · y, as (re, im) rows.
        let mut psi_re = vec![0.0; n];
        let mut psi_im = vec![0.0; n];
        psi_re[re] = 1.0;
        psi_im[im] = 1.0;
        for j in 0..n {
            psi_re[j] += step.re * y[j];
            psi_im[j] += step.im * y[j];
        }
        // u −= Re(q ψ') = q.re ψ'.re − q.im ψ'.im
        for j in 0..n {
            u[j] -= q.re * psi_re[j] - q.im * psi_im[j];
        }
        // ψ_{n+1} = e^{jωh} ψ'
        let r = Complex::cis(w * H);
        for j in 0..n {
            next[(re, j)] = r.re * psi_re[j] - r.im * psi_im[j];
            next[(im, j)] = r.im * psi_re[j] + r.re * psi_im[j];
        }
    }
    for j in 0..n {
        next[(0, j)] = y[j] + H / J * u[j];
        next[(1, j)] = i_n[j];
    }
    next
}

fn spectral_radius(a: &DMatrix<f64>) -> f64 {
    a.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// The largest `g` (s⁻¹) below `hi` at which the loop is stable, by bisection.
fn largest_stable_gain(kp: f64, v0: f64, orders: &[u32], hi: f64) -> f64 {
    let stable = |g| spectral_radius(&transition(kp, v0, orders, g)) < 1.0;
    let (mut lo, mut hi) = (1e-3, hi);
    assert!(stable(lo));
    if stable(hi) {
        return hi;
    }
    for _ in 0..50 {
        let mid = (lo * hi).sqrt();
        if stable(mid) { lo = mid } else { hi = mid }
    }
    lo
}

/// The slowest decay rate of the loop (s⁻¹), `−ln ρ / h`.
fn slowest_rate(kp: f64, v0: f64, orders: &[u32], g: f64) -> f64 {
    -spectral_radius(&transition(kp, v0, orders, g)).ln() / H
}

/// The averaged rate `λ = −ln(1 − μ/2)/h`.
fn averaged_rate(g: f64) -> f64 {
    let mu = -(-g * H).exp_m1();
    -(1.0 - mu / 2.0).ln() / H
}

/// The transition matrix is right: without the AFC (`g → 0`) its slowest modes are the
/// PI loop's, the roots of `(z − 1)² + (h/J)(k_P (z − 1) + k_I h z)`, and the orders'
/// marginal rotations `e^{jωh}`.
#[test]
fn without_adaptation_the_modes_are_the_loops() {
    let kp = 50.0 * J;
    let a = transition(kp, 10.0, &[12], 0.0);
    let mut moduli: Vec<f64> = a.complex_eigenvalues().iter().map(|z| z.norm()).collect();
    moduli.sort_by(f64::total_cmp);
    let (b, c) = (-2.0 + H / J * (kp + KI * H), 1.0 - H / J * kp);
    let disc: f64 = b * b - 4.0 * c;
    let roots = [(-b - disc.sqrt()) / 2.0, (-b + disc.sqrt()) / 2.0];
    assert!(
        (moduli[0] - roots[0].abs().min(roots[1].abs())).abs() < 1e-9,
        "{moduli:?} {roots:?}"
    );
    assert!((moduli[1] - roots[0].abs().max(roots[1].abs())).abs() < 1e-9);
    assert!((moduli[2] - 1.0).abs() < 1e-12 && (moduli[3] - 1.0).abs() < 1e-12);
}

/// The stable range the core's docs state and its validation enforces: for one order
/// the largest stable gain is 1.0 to 1.5 times the speed loop's bandwidth `k_P/J`, and
/// about a third of that (within 20 %) for three orders, at every speed from 5 to
/// 100 rad/s.
#[test]
fn the_largest_stable_gain_is_the_loop_bandwidth_shared_by_the_orders() {
    for kp_over_j in [25.0, 50.0, 100.0, 200.0] {
        let kp = kp_over_j * J;
        for v0 in [5.0, 10.0, 20.0, 50.0, 100.0] {
            let one = largest_stable_gain(kp, v0, &[12], 1e4);
            let three = largest_stable_gain(kp, v0, &[12, 18, 36], 1e4);
            println!(
                "k_P = {kp_over_j} J, {v0} rad/s: g_max {one:.2} (one order), {three:.2} (three)"
            );
            assert!(
                one > kp_over_j && one < 1.5 * kp_over_j,
                "{kp_over_j} J at {v0}: {one}"
            );
            assert!(three > kp_over_j / 3.0, "{kp_over_j} J at {v0}: {three}");
            assert!((three * 3.0 / one - 1.0).abs() < 0.2, "{one} vs {three}");
        }
    }
}

/// With `gain × orders` up to half the bound the exact slowest rate is the averaged one:
/// within 1 % from 10 rad/s up; at 1 rad/s orders 12 and 18 are 6 rad/s apart and couple
/// (10 % at 2 s⁻¹).
#[test]
fn the_slowest_mode_decays_at_the_averaged_rate() {
    let kp = 50.0 * J;
    let orders = [12, 18, 36];
    for g in [2.0, 8.0, 16.0 / 3.0] {
        for v0 in [10.0, 20.0, 50.0, 100.0] {
            let (exact, averaged) = (slowest_rate(kp, v0, &orders, g), averaged_rate(g));
            println!(
                "g = {g:.2}, {v0} rad/s: slowest rate {exact:.4} 1/s, averaged {averaged:.4} 1/s"
            );
            assert!(
                (exact / averaged - 1.0).abs() < 0.01,
                "g {g} v0 {v0}: {exact} vs {averaged}"
            );
        }
    }
    let coupled = slowest_rate(kp, 1.0, &orders, 2.0) / averaged_rate(2.0);
    println!("1 rad/s, g = 2: {coupled:.3} of the averaged rate");
    assert!(coupled > 1.02 && coupled < 1.2, "{coupled}");
}
