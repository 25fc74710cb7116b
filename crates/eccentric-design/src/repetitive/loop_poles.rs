//! Small-signal poles of the repetitive loop at a constant speed: why the linear design
//! fails away from its standard speed, and why the nonlinear one does not.
//!
//! ## The plant about a constant speed
//!
//! Sampled every `Δθ`, the first-order plant `dy/dt = A y + β u` at the constant speed
//! `ω` (held by `u = −A ω/β`) linearises to
//!
//! ```text
//! δω_{i+1} = φ δω_i + γ δu_i,     φ = e^{Aτ},  γ = β g(τ),  τ = Δθ/ω.
//! ```
//!
//! The interval `τ` also moves with the perturbation, but its effect is multiplied by
//! `ω_i − (−βu_i/A)`, which vanishes at the equilibrium: it is second order.
//!
//! ## The inner loops about that speed
//!
//! An inner loop `u = (ũ − E ω)/G` linearises to `δu = (δũ − k_ω δω)/G`:
//!
//! * the linear design freezes `E = φ0`, `G = γ0` at the standard speed: `k_ω = φ0` (the
//!   reading of the paper's reference \[1\], `docs/errata.md#rep-5`);
//! * the nonlinear one recomputes `E(ω) = e^{AΔθ/ω}`, `G(ω) = β g(Δθ/ω)`; the derivative
//!   terms `E'ω` and `(1 − E)ω G'/G` cancel (`(1 − E)/g = −A`), leaving `k_ω = E = φ`,
//!   `G = γ`.
//!
//! The outer loop then sees `δω = κ λ/(1 − aλ) δũ` with `κ = γ/G`, `a = φ − γ k_ω/G`:
//! `κ = 1`, `a = 0` (the design model `λ`) for the nonlinear loop at *every* speed, and
//! for the linear loop only at `ω = ω0`. With (11) the closed loop's characteristic
//! polynomial is
//!
//! ```text
//! (1 − λ^L)(1 − λK2)(1 − aλ) + κ λ (λ^{L−1} + (1 − λ^L) K2),
//! ```
//!
//! whose roots in `z = 1/λ` are the loop's poles; [`spectral_radius`] is the largest
//! modulus (eigenvalues of the companion matrix, nalgebra). The linear design's inner
//! loop alone has its pole at `z = a`, which leaves the unit disc (`a < −1`) below
//! `φ = 2φ0 − 1`, i.e. below about half the standard speed (9.5 rad/s for 20 rad/s).

use super::k1::convolve;
use nalgebra::DMatrix;

/// `(φ, γ)` of the plant `dy/dt = A y + β u` sampled every `dtheta` at the constant
/// `speed`.
pub fn plant_at(a: f64, beta: f64, dtheta: f64, speed: f64) -> (f64, f64) {
    let tau = dtheta / speed;
    let z = a * tau;
    let g = if z == 0.0 { tau } else { z.exp_m1() / a };
    (z.exp(), beta * g)
}

/// The characteristic polynomial (coefficients of `λ^0 …`) of the loop (11) around
/// `δω = κλ/(1 − aλ) δũ`.
pub fn characteristic(k2: &[f64], period_samples: usize, kappa: f64, a: f64) -> Vec<f64> {
    let l = period_samples;
    let mut rep = vec![0.0; l + 1];
    rep[0] = 1.0;
    rep[l] -= 1.0;
    let mut one_minus = vec![1.0];
    one_minus.extend(k2.iter().map(|c| -c));
    let q = convolve(&rep, &one_minus);
    let mut p = convolve(&q, &[1.0, -a]);
    // κ λ (λ^{L−1} + (1 − λ^L) K2)
    let mut c2 = vec![0.0; l];
    c2[l - 1] = 1.0;
    let rk2 = convolve(&rep, if k2.is_empty() { &[0.0] } else { k2 });
    if c2.len() < rk2.len() {
        c2.resize(rk2.len(), 0.0);
    }
    for (i, v) in rk2.iter().enumerate() {
        c2[i] += v;
    }
    for (i, v) in c2.iter().enumerate() {
        if p.len() < i + 2 {
            p.resize(i + 2, 0.0);
        }
        p[i + 1] += kappa * v;
    }
    p
}

/// Largest `|z|` over the roots of `Σ c_i z^{N−i}` (the poles of a characteristic
/// polynomial `Σ c_i λ^i` with `c_0 ≠ 0`).
pub fn spectral_radius(char_lambda: &[f64]) -> f64 {
    let scale = char_lambda.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    let mut c: Vec<f64> = char_lambda.to_vec();
    while c.len() > 1 && c.last().is_some_and(|x| x.abs() <= 1e-14 * scale) {
        c.pop();
    }
    let n = c.len() - 1;
    if n == 0 {
        return 0.0;
    }
    // Companion matrix of z^n + (c1/c0) z^{n−1} + … + cn/c0.
    let mut m = DMatrix::<f64>::zeros(n, n);
    for j in 0..n {
        m[(0, j)] = -c[j + 1] / c[0];
    }
    for i in 1..n {
        m[(i, i - 1)] = 1.0;
    }
    m.complex_eigenvalues()
        .iter()
        .fold(0.0, |r, z| r.max(z.norm()))
}

/// The spectral radius of the repetitive loop at the constant `speed`, with the inner
/// loop frozen at `standard_speed` (the linear design) or, if `None`, recomputed at
/// every sample (the nonlinear design).
pub fn loop_radius(
    a: f64,
    beta: f64,
    dtheta: f64,
    period_samples: usize,
    k2: &[f64],
    standard_speed: Option<f64>,
    speed: f64,
) -> f64 {
    let (phi, gamma) = plant_at(a, beta, dtheta, speed);
    let (e, g) = match standard_speed {
        Some(w0) => plant_at(a, beta, dtheta, w0),
        None => (phi, gamma),
    };
    let kappa = gamma / g;
    let a_eff = phi - gamma * e / g;
    spectral_radius(&characteristic(k2, period_samples, kappa, a_eff))
}

#[cfg(test)]
mod tests {
    use super::*;

    const DTHETA: f64 = core::f64::consts::TAU / 36.0;

    #[test]
    fn roots_of_a_known_polynomial() {
        // (1 − 0.5λ)(1 + 0.8λ) → poles 0.5 and −0.8.
        let p = convolve(&[1.0, -0.5], &[1.0, 0.8]);
        assert!((spectral_radius(&p) - 0.8).abs() < 1e-12);
        assert_eq!(spectral_radius(&[1.0]), 0.0);
    }

    #[test]
    fn the_nominal_loop_is_deadbeat() {
        // κ = 1, a = 0: the characteristic polynomial is 1, all poles at 0.
        for k2 in [vec![], vec![0.6, -0.2]] {
            let p = characteristic(&k2, 36, 1.0, 0.0);
            assert!((p[0] - 1.0).abs() < 1e-15);
            assert!(p[1..].iter().all(|c| c.abs() < 1e-15), "{p:?}");
        }
    }

    #[test]
    fn nonlinear_is_deadbeat_at_every_speed_linear_only_at_its_own() {
        for w in [1.0, 8.0, 20.0, 100.0] {
            assert!(loop_radius(-10.0, 10.0, DTHETA, 36, &[], None, w) < 1e-6);
        }
        assert!(loop_radius(-10.0, 10.0, DTHETA, 36, &[], Some(20.0), 20.0) < 1e-6);
        // At 8 rad/s the frozen inner loop's pole a = φ − γφ0/γ0 is below −1.
        let (phi, gamma) = plant_at(-10.0, 10.0, DTHETA, 8.0);
        let (p0, g0) = plant_at(-10.0, 10.0, DTHETA, 20.0);
        assert!(phi - gamma * p0 / g0 < -1.0);
        assert!(loop_radius(-10.0, 10.0, DTHETA, 36, &[], Some(20.0), 8.0) > 1.0);
    }

    #[test]
    fn the_inner_pole_leaves_the_disc_at_phi_equal_2_phi0_minus_1() {
        let (p0, _) = plant_at(-10.0, 10.0, DTHETA, 20.0);
        // φ = 2φ0 − 1  ⇔  ω = −10 Δθ / ln(2φ0 − 1) ≈ 9.54 rad/s.
        let w_edge = -10.0 * DTHETA / (2.0 * p0 - 1.0).ln();
        assert!((w_edge - 9.54).abs() < 0.01, "{w_edge}");
        let a_at = |w: f64| {
            let (phi, gamma) = plant_at(-10.0, 10.0, DTHETA, w);
            let (e, g) = plant_at(-10.0, 10.0, DTHETA, 20.0);
            phi - gamma * e / g
        };
        assert!((a_at(w_edge) + 1.0).abs() < 1e-9);
    }
}
