//! The AEC closed loop in continuous time, in the coordinates of the paper's *analysis*,
//! as a second implementation to check the sampled compensator against.
//!
//! The core crate's compensator runs eqs. (26)–(30), which need no acceleration. Here
//! the same loop is written with eqs. (9)–(12) and the adaptation law (19),
//! `dθ̂/dt = −γ v ẑ2 (ẑ1 − z1)`, which uses the true disturbance `z1 = d(x)` (known in
//! a simulation, equivalently `J dv/dt − u`). The paper proves the two equivalent; the
//! tests check it, and check that the Lyapunov function
//!
//! ```text
//! V = ½ [ J k1 (ṽ² + s e²) + z̃1² + ω² z̃2² + γ⁻¹ θ̃² ]
//! ```
//!
//! does not increase along the trajectories (with `dV/dt = −k0 k1 ṽ² − s k_v k1 e²`).
//! The printed error equations (14), (15), (17), (18) are garbled; the ones this rests on
//! are derived again in `docs/errata.md#aec-2`.
//!
//! State `[x, v, v̂, ẑ1, ẑ2, θ̂]`, plant `J dv/dt = u + Λ cos(ωx + Φ)`.

use crate::ode::Rk4;
use crate::reference::Reference;

/// Plant, disturbance and gains of the continuous loop.
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuousAec {
    /// Inertia `J` (kg m²), of plant and model alike.
    pub inertia: f64,
    /// Disturbance amplitude `Λ` (N m).
    pub amplitude: f64,
    /// Dimensionless frequency `ω`.
    pub frequency: f64,
    /// Phase `Φ` (rad).
    pub phase: f64,
    /// `k_v`.
    pub kv: f64,
    /// `k0`.
    pub k0: f64,
    /// `k1`.
    pub k1: f64,
    /// `γ`.
    pub gamma: f64,
    /// Time from which `s = 1` (s).
    pub compensate_after: f64,
    /// The velocity reference.
    pub reference: Reference,
}

/// Indices of the state vector.
pub mod idx {
    /// Angle `x`.
    pub const X: usize = 0;
    /// Velocity `v`.
    pub const V: usize = 1;
    /// `v̂`.
    pub const V_HAT: usize = 2;
    /// `ẑ1`.
    pub const Z1_HAT: usize = 3;
    /// `ẑ2`.
    pub const Z2_HAT: usize = 4;
    /// `θ̂`.
    pub const THETA_HAT: usize = 5;
}

impl ContinuousAec {
    /// The paper's Section III loop: `J = 0.0022`, `Λ = 0.1`, `ω = 0.2`, `Φ = 3`,
    /// `k_v = 40 J`, `k0 = 1`, `k1 = 5`, `γ = 5`, `v_d = 20 cos(πt/2)`, compensation from 5 s.
    pub fn paper_simulation() -> Self {
        Self {
            inertia: 0.0022,
            amplitude: 0.1,
            frequency: 0.2,
            phase: 3.0,
            kv: 0.0022 * 40.0,
            k0: 1.0,
            k1: 5.0,
            gamma: 5.0,
            compensate_after: 5.0,
            reference: Reference::Sinusoid {
                offset: 0.0,
                amplitude: 20.0,
                rate: core::f64::consts::FRAC_PI_2,
                phase: 0.0,
            },
        }
    }

    /// The selector `s` at time `t`.
    pub fn s(&self, t: f64) -> f64 {
        if t >= self.compensate_after { 1.0 } else { 0.0 }
    }

    /// The true `(z1, z2)` of eqs. (4)–(5) at angle `x`.
    pub fn z(&self, x: f64) -> (f64, f64) {
        let a = self.frequency * x + self.phase;
        (
            self.amplitude * a.cos(),
            -self.amplitude / self.frequency * a.sin(),
        )
    }

    /// The control law (12).
    pub fn command(&self, t: f64, state: &[f64]) -> f64 {
        let r = self.reference.at(t);
        self.inertia * r.acceleration
            - self.kv * (state[idx::V] - r.velocity)
            - self.s(t) * state[idx::Z1_HAT]
    }

    /// The closed-loop right-hand side.
    pub fn derivatives(&self, t: f64, q: &[f64], dq: &mut [f64]) {
        let (j, k0, k1) = (self.inertia, self.k0, self.k1);
        let (x, v, v_hat, z1h, z2h, th) = (q[0], q[1], q[2], q[3], q[4], q[5]);
        let r = self.reference.at(t);
        let s = self.s(t);
        let u = self.command(t, q);
        let (z1, _) = self.z(x);
        dq[idx::X] = v;
        dq[idx::V] = (u + z1) / j;
        dq[idx::V_HAT] = (u + z1h - k0 * (v_hat - v)) / j;
        dq[idx::Z1_HAT] = v * th * z2h - k1 * (v_hat - v) - s * k1 * (r.velocity - v);
        dq[idx::Z2_HAT] = -v * z1h;
        dq[idx::THETA_HAT] = -self.gamma * v * z2h * (z1h - z1);
    }

    /// The Lyapunov function `V` at `(t, state)`, whose derivative along the flow is that
    /// of the re-derived eq. (18) (see `docs/errata.md#aec-2`).
    pub fn lyapunov(&self, t: f64, q: &[f64]) -> f64 {
        let (z1, z2) = self.z(q[idx::X]);
        let e = self.reference.at(t).velocity - q[idx::V];
        let vt = q[idx::V_HAT] - q[idx::V];
        let (z1t, z2t) = (q[idx::Z1_HAT] - z1, q[idx::Z2_HAT] - z2);
        let tht = q[idx::THETA_HAT] - self.frequency * self.frequency;
        0.5 * (self.inertia * self.k1 * (vt * vt + self.s(t) * e * e)
            + z1t * z1t
            + self.frequency * self.frequency * z2t * z2t
            + tht * tht / self.gamma)
    }

    /// The initial state of the paper's simulation: plant at the reference, `v̂ = v`,
    /// and the given initial estimates.
    pub fn initial_state(&self, theta_hat: f64, z1_hat: f64, z2_hat: f64) -> [f64; 6] {
        let v0 = self.reference.at(0.0).velocity;
        [0.0, v0, v0, z1_hat, z2_hat, theta_hat]
    }

    /// Integrates with `steps` RK4 steps from `t0` to `t1`, calling `visit(t, state)` at
    /// every step (including the first).
    pub fn integrate(
        &self,
        state: &mut [f64; 6],
        t0: f64,
        t1: f64,
        steps: usize,
        mut visit: impl FnMut(f64, &[f64]),
    ) {
        let mut rk4 = Rk4::new(6);
        let h = (t1 - t0) / steps as f64;
        let mut f = |t: f64, q: &[f64], dq: &mut [f64]| self.derivatives(t, q, dq);
        visit(t0, state);
        for k in 0..steps {
            let t = t0 + k as f64 * h;
            rk4.step(&mut f, t, state, h);
            visit(t + h, state);
        }
    }
}

/// The largest increase of `V` between successive steps of a fine integration of the
/// paper's Section III loop, relative to `V(0)`, over `[0, t_end]`, within each mode
/// (`V` jumps up by `½ J k1 e²` when `s` switches on, which Theorem 1 does not exclude).
pub fn lyapunov_worst_increase(model: &ContinuousAec, t_end: f64, steps: usize) -> (f64, f64, f64) {
    lyapunov_worst_increase_visiting(model, t_end, steps, |_, _, _| {})
}

/// [`lyapunov_worst_increase`], with `visit(t, state, V)` called at every step of the
/// same integration: a caller that also wants the trajectory (the report's figure of θ̂
/// and `V`) reads it from this one pass instead of integrating the loop a second time.
pub fn lyapunov_worst_increase_visiting(
    model: &ContinuousAec,
    t_end: f64,
    steps: usize,
    mut visit: impl FnMut(f64, &[f64], f64),
) -> (f64, f64, f64) {
    let mut q = model.initial_state(0.0, 0.0, 0.0);
    let v0 = model.lyapunov(0.0, &q);
    let mut prev: Option<(f64, f64)> = None;
    let mut worst: f64 = f64::NEG_INFINITY;
    let mut last = v0;
    model.integrate(&mut q, 0.0, t_end, steps, |t, s| {
        let v = model.lyapunov(t, s);
        visit(t, s, v);
        if let Some((tp, vp)) = prev
            && model.s(tp) == model.s(t)
        {
            worst = worst.max(v - vp);
        }
        prev = Some((t, v));
        last = v;
    });
    (worst / v0, v0, last)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lyapunov_function_never_increases() {
        let model = ContinuousAec::paper_simulation();
        let (worst, v0, v_end) = lyapunov_worst_increase(&model, 10.0, 200_000);
        assert!(worst <= 1e-12, "V increased by {worst:e} of V(0)");
        assert!(v_end < v0, "V must decrease overall: {v0} -> {v_end}");
    }

    #[test]
    fn lyapunov_derivative_matches_the_paper() {
        // dV/dt = −k0 k1 ṽ² − s k_v k1 e², checked by central differences along the flow.
        let model = ContinuousAec::paper_simulation();
        let mut q = model.initial_state(0.01, 0.02, -0.1);
        q[idx::V_HAT] += 0.3;
        let mut rk4 = Rk4::new(6);
        let mut f = |t: f64, x: &[f64], dx: &mut [f64]| model.derivatives(t, x, dx);
        let h = 1e-6;
        for t0 in [1.0, 6.0] {
            let mut a = q;
            rk4.advance(&mut f, 0.0, t0, &mut a, (t0 * 20_000.0) as u32);
            let mut b = a;
            let mut c = a;
            rk4.step(&mut f, t0, &mut b, h);
            rk4.step(&mut f, t0, &mut c, -h);
            let numeric = (model.lyapunov(t0 + h, &b) - model.lyapunov(t0 - h, &c)) / (2.0 * h);
            let e = model.reference.at(t0).velocity - a[idx::V];
            let vt = a[idx::V_HAT] - a[idx::V];
            let analytic =
                -model.k0 * model.k1 * vt * vt - model.s(t0) * model.kv * model.k1 * e * e;
            assert!(
                (numeric - analytic).abs() <= 1e-6 * analytic.abs().max(1e-9),
                "t = {t0}: {numeric} vs {analytic}"
            );
        }
    }
}
