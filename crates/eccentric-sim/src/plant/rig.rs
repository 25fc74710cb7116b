//! The eccentric-wheel test rig of the AEC paper, Section IV-A, eqs. (31)–(41).
//!
//! A motor (inertia `J_m`) drives, through a gearbox of ratio `n`, a load cylinder
//! (inertia `J_l`, radius `R0`). A wheel whose radius varies between `r` and `R` rolls
//! on the cylinder, pressed on it by the force `F_N`; its rubber ring is compressed more
//! where the wheel's radius is larger, so the normal force on the load varies with the
//! load angle `x_l = x/n` (31):
//!
//! ```text
//! F_N^load = F_N [1 + k_S (R − r)/2 · cos(ω̄ x_l + Φ)],   ω̄ = 2 R0 / (r + R)
//! ```
//!
//! (`ω̄` wheel turns per load turn, times 2π: 3 with Table I). The motor's bearing
//! friction is proportional to the total normal force, reflected to the motor side,
//! times the normalised LuGre friction (33)–(34); with the LuGre parameters `σ0, σ1, σ2,
//! F_C` of the torque model (36)–(38) at the *mean* normal force
//! `N̄ = F_Nm + F_N/n`, the plant is
//!
//! ```text
//! dx/dt = v
//! J dv/dt = u − ρ(x) F(η, v)                          (32)–(33)
//! dη/dt = v − σ0 |v| η / g(v)                         (38)
//! F     = σ0 η + σ1 dη/dt + σ2 v                      (37)
//! ρ(x)  = 1 + ε cos(ω x + Φ),   ε = k_S (R − r)/2 · (F_N/n) / (F_Nm + F_N/n)
//! J     = J_m + J_l / n²,        ω = ω̄ / n = 2 R0 / (n (r + R))          (39)
//! ```
//!
//! which is (35), `J dv/dt = u − F − Λ cos(ωx + Φ)`, with the amplitude
//! `Λ = ε F(η, v) ≈ ε (g(v) sign(v) + σ2 v)` (40)–(41): it follows the friction level, and
//! so the *sign of the velocity*. The normal force `F_N^load` is divided by `n` in (36)
//! (the load-side contact reflected to the motor shaft) though not in (33); the
//! reflected form is used (see `docs/errata.md#aec-8`).
//!
//! The trace's `disturbance` column is the position-dependent part in the convention
//! `J dv/dt = u + d` of the compensators, `d = −ε cos(ωx + Φ) F(η, v)`, so that after
//! the friction `F` is cancelled the AEC's `ẑ1` estimates exactly this column.
//!
//! ## Parameters the paper does not give
//!
//! Table I gives the friction, the inertias, `n` and the wheel's radii; `k_S`, `F_N`,
//! `F_Nm` (and so `ε`) are not printed. Only `ε` matters. The defaults, `k_S = 200 1/m`
//! (a rubber ring whose force is proportional to its compression, pre-compressed by
//! 5 mm), `F_N = 155 N` and `F_Nm = 10 N` (the wheel carries half the mean normal
//! force), give `ε = 0.1`, so `Λ ≈ 0.071 N m` at 30 rad/s and 0.082 N m at 40 rad/s:
//! the size that Table II's variance of `u` at constant speed implies (a compensator
//! that cancels `Λ cos(·)` has `var u ≈ Λ²/2 ≈ 0.0024 N² m²`, so `Λ ≈ 0.07 N m`).
//! The reproduce report derives this choice (and `docs/errata.md#aec-12` why not
//! Fig. 5's "12 %").
//!
//! Table I also prints `J = 0.0022`, while `J_m + J_l/n² = 0.00196 + 0.0125/15.5² =
//! 0.002012` (8.5 % less). The plant uses eq. (32)'s `J_m + J_l/n²`; the rig scenarios
//! give the compensators Table I's `J = 0.0022`, as the paper's controllers had (see
//! `docs/errata.md#aec-6`).
//!
//! ## Integration
//!
//! The bristle state is stiff: it relaxes at `a(v) = σ0|v|/g(v)`, 27 000 1/s at 40 rad/s
//! and 34 000 1/s at 50 rad/s, so RK4 needs steps below `2.78/a` (82 µs at 50 rad/s) to
//! be stable, and a few times smaller to be accurate: 40 RK4 substeps per 1 ms sample
//! (25 µs, `a·h ≤ 0.86`) at least; Dormand–Prince, error-controlled, still takes about
//! ten steps a millisecond there, held at its own stability limit.
//!
//! Two things make the stiffness harmless. The state is `[x, p, η]` with the momentum
//! `p = J v + ρ(x) σ1 η` in place of `v`: since `F = σ0 η + σ1 dη/dt + σ2 v`,
//!
//! ```text
//! dp/dt = u − ρ(x) (σ0 η + σ2 v) + σ1 ρ'(x) v η,     v = (p − ρ(x) σ1 η) / J
//! ```
//!
//! has no `dη/dt` in it: the fast bristle mode, which in `[x, v, η]` drives `dv/dt`
//! through `σ1 a η / J` (8·10⁶ 1/s² at 40 rad/s), stays in `η` alone. And at speed the
//! bristles sit at their steady deflection `η_ss = sign(v) g(v)/σ0`, where
//! `dη/dt = v − a(v) η` vanishes for every `v` of that sign (`g` is constant once
//! `|v| ≫ v0 = 0.01 rad/s`). The plant declares `a(v)` as the stiff rate of `η`
//! ([`Plant::stiff_rates`]); the exponential integrator (`integrator = "etdrk4"`,
//! [`crate::ode::ExponentialRk4`]) then integrates `η` exactly at its fixed point and the
//! rest, smooth, with steps up to the 1 ms sample, and refines its step where the speed
//! crosses zero. The tests check it, and RK4, against Dormand–Prince at a tight
//! tolerance, free and in closed loop.

use super::{Plant, PlantKind, PlantSignals};
use eccentric::friction::{LuGre, LuGreParams};

/// Indices of the rig's state vector.
pub mod state {
    /// Motor angle `x` (rad).
    pub const X: usize = 0;
    /// Momentum `p = J v + ρ(x) σ1 η` (N m s): the velocity with the bristles' damping
    /// force folded in (see the module's *Integration*).
    pub const P: usize = 1;
    /// Bristle deflection `η` (rad).
    pub const ETA: usize = 2;
}

/// The eccentric-wheel rig, all values on the motor side unless noted.
#[derive(Debug, Clone, PartialEq)]
pub struct EccentricRig {
    /// Motor inertia `J_m` (kg m²). Table I: 0.00196.
    pub motor_inertia: f64,
    /// Load cylinder inertia `J_l` (kg m²), on the load side. Table I: 0.0125.
    pub load_inertia: f64,
    /// Gear ratio `n` (motor turns per load turn). Table I: 15.5.
    pub gear_ratio: f64,
    /// Load cylinder radius `R0` (m). Table I: 0.06.
    pub cylinder_radius: f64,
    /// Largest wheel radius `R` (m). Table I: 0.021.
    pub wheel_radius_max: f64,
    /// Smallest wheel radius `r` (m). Table I: 0.019.
    pub wheel_radius_min: f64,
    /// Rubber ring's linear deformation constant `k_S` (1/m). Not in the paper: 200.
    pub k_s: f64,
    /// Force `F_N` pressing the wheel on the cylinder (N). Not in the paper: 155.
    pub wheel_normal_force: f64,
    /// Mean normal force `F_Nm` on the motor's bearings (N). Not in the paper: 10.
    pub bearing_normal_force: f64,
    /// Phase `Φ` of the normal-force variation (rad).
    pub phase: f64,
    /// The bearing friction at the mean normal force (Table I).
    pub friction: LuGre<f64>,
    /// Initial motor angle (rad).
    pub initial_position: f64,
    /// Initial motor velocity (rad/s); the bristles start in steady sliding at it.
    pub initial_velocity: f64,
}

impl EccentricRig {
    /// The rig of Table I, with this module's choices for `k_S`, `F_N`, `F_Nm` (`ε = 0.1`)
    /// and `Φ = 0`, the Stribeck curve on, at rest at `x = 0` (see `docs/errata.md#aec-12`).
    pub fn table_i() -> Self {
        Self {
            motor_inertia: 0.00196,
            load_inertia: 0.0125,
            gear_ratio: 15.5,
            cylinder_radius: 0.06,
            wheel_radius_max: 0.021,
            wheel_radius_min: 0.019,
            k_s: 200.0,
            wheel_normal_force: 155.0,
            bearing_normal_force: 10.0,
            phase: 0.0,
            friction: LuGre::new(LuGreParams::table_i()).expect("Table I is a valid model"),
            initial_position: 0.0,
            initial_velocity: 0.0,
        }
    }

    /// Total inertia at the motor, `J = J_m + J_l / n²` (32): 0.002012, not Table I's
    /// printed 0.0022 (see `docs/errata.md#aec-6`).
    pub fn inertia(&self) -> f64 {
        self.motor_inertia + self.load_inertia / (self.gear_ratio * self.gear_ratio)
    }

    /// Wheel turns per load turn, `ω̄ = 2 R0 / (r + R)`.
    pub fn load_frequency(&self) -> f64 {
        2.0 * self.cylinder_radius / (self.wheel_radius_min + self.wheel_radius_max)
    }

    /// The dimensionless frequency at the motor, `ω = 2 R0 / (n (r + R))` (39): 3/15.5 =
    /// 0.1935, not the printed "3/15 = 0.2" (see `docs/errata.md#aec-7`).
    pub fn frequency(&self) -> f64 {
        self.load_frequency() / self.gear_ratio
    }

    /// Relative variation of the total normal force,
    /// `ε = k_S (R − r)/2 · (F_N/n) / (F_Nm + F_N/n)`: `F_N` reflected by `1/n` as in (36)
    /// and (40) (see `docs/errata.md#aec-8`).
    pub fn modulation(&self) -> f64 {
        let wheel = self.wheel_normal_force / self.gear_ratio;
        self.k_s * (self.wheel_radius_max - self.wheel_radius_min) / 2.0 * wheel
            / (self.bearing_normal_force + wheel)
    }

    /// `ρ(x) = 1 + ε cos(ω x + Φ)`: the normal force relative to its mean.
    pub fn normal_force_ratio(&self, x: f64) -> f64 {
        1.0 + self.modulation() * (self.frequency() * x + self.phase).cos()
    }

    /// The disturbance's amplitude in steady sliding at `v`, eq. (41):
    /// `Λ = ε (g(v) sign(v) + σ2 v)` (N m), signed like `v`.
    pub fn amplitude(&self, v: f64) -> f64 {
        self.modulation() * self.friction.steady_state_force(v)
    }

    /// The total friction torque `ρ(x) F(η, v)` (N m).
    pub fn friction_torque(&self, x: f64, eta: f64, v: f64) -> f64 {
        self.normal_force_ratio(x) * self.friction.force(eta, v)
    }

    /// The position-dependent part of the torque in the convention `J dv/dt = u + d`:
    /// `d = −ε cos(ωx + Φ) F(η, v)` (N m).
    pub fn disturbance(&self, x: f64, eta: f64, v: f64) -> f64 {
        -(self.normal_force_ratio(x) - 1.0) * self.friction.force(eta, v)
    }
}

impl EccentricRig {
    /// `(ρ(x), dρ/dx)`.
    fn ratio_and_slope(&self, x: f64) -> (f64, f64) {
        let w = self.frequency();
        let eps = self.modulation();
        let (s, c) = crate::trig::sin_cos(w * x + self.phase);
        (1.0 + eps * c, -eps * w * s)
    }

    /// The velocity `v = (p − ρ(x) σ1 η) / J` of the state `[x, p, η]`.
    pub fn velocity(&self, q: &[f64]) -> f64 {
        let rho = self.normal_force_ratio(q[state::X]);
        (q[state::P] - rho * self.friction.params().sigma1 * q[state::ETA]) / self.inertia()
    }

    /// The state `[x, p, η]` at angle `x`, velocity `v` and bristle deflection `η`.
    pub fn state_of(&self, x: f64, v: f64, eta: f64) -> [f64; 3] {
        let rho = self.normal_force_ratio(x);
        [
            x,
            self.inertia() * v + rho * self.friction.params().sigma1 * eta,
            eta,
        ]
    }
}

impl Plant for EccentricRig {
    fn order(&self) -> usize {
        3
    }

    fn kind(&self) -> PlantKind {
        PlantKind::Velocity
    }

    fn initial_state(&self, x: &mut [f64]) {
        let eta = self.friction.steady_state_eta(self.initial_velocity);
        x.copy_from_slice(&self.state_of(self.initial_position, self.initial_velocity, eta));
    }

    fn derivatives(&self, _t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
        let (pos, momentum, eta) = (x[state::X], x[state::P], x[state::ETA]);
        let (rho, slope) = self.ratio_and_slope(pos);
        let p = self.friction.params();
        let v = (momentum - rho * p.sigma1 * eta) / self.inertia();
        dx[state::X] = v;
        dx[state::P] = u - rho * (p.sigma0 * eta + p.sigma2 * v) + p.sigma1 * slope * v * eta;
        dx[state::ETA] = self.friction.eta_rate(eta, v);
    }

    fn stiff_rates(&self, _t: f64, x: &[f64], rates: &mut [f64]) {
        rates.fill(0.0);
        rates[state::ETA] = self.friction.relaxation_rate(self.velocity(x));
    }

    fn signals(&self, _t: f64, x: &[f64]) -> PlantSignals {
        let (pos, v, eta) = (x[state::X], self.velocity(x), x[state::ETA]);
        let w = self.frequency();
        PlantSignals {
            position: pos,
            velocity: v,
            output: v,
            disturbance: self.disturbance(pos, eta, v),
            phase: w * pos,
            phase_rate: w * v,
        }
    }

    fn motion(&self, _t: f64, x: &[f64]) -> (f64, f64) {
        (x[state::X], self.velocity(x))
    }

    fn nominal_inertia(&self) -> Option<f64> {
        Some(self.inertia())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::DormandPrince;

    /// The figures the paper states for its rig.
    #[test]
    fn paper_figures_of_the_rig() {
        let rig = EccentricRig::table_i();
        // ω = 2 R0 / (n (r + R)) = 0.12 / (15.5 · 0.04) = 0.1935, "= 3/15 = 0.2" (39)
        // (`docs/errata.md#aec-7`).
        assert!((rig.load_frequency() - 3.0).abs() < 1e-12);
        assert!((rig.frequency() - 0.12 / 0.62).abs() < 1e-15);
        assert!((rig.frequency() - 0.2).abs() < 0.01);
        // J = J_m + J_l / n² (32): 0.002012, 8.5 % below Table I's printed 0.0022.
        let j = 0.00196 + 0.0125 / (15.5 * 15.5);
        assert!((rig.inertia() - j).abs() < 1e-18);
        assert!((rig.inertia() - 0.0020120).abs() < 1e-7);
        assert!(((0.0022 - rig.inertia()) / 0.0022 - 0.0855).abs() < 1e-3);
        // The chosen normal-force modulation and the amplitudes it gives (41).
        assert!((rig.modulation() - 0.1).abs() < 1e-15);
        assert!((rig.amplitude(30.0) - 0.1 * (0.38 + 0.011 * 30.0)).abs() < 1e-15);
        assert!((rig.amplitude(-30.0) + 0.071).abs() < 1e-15);
        // The disturbance repeats every 1/ω = 5.17 motor turns.
        assert!((1.0 / rig.frequency() - 5.1667).abs() < 1e-3);
    }

    /// The plant is (35): J dv/dt = u − F − Λ cos(ωx + Φ) with Λ = ε F, and the
    /// `disturbance` signal is the position-dependent part, so that u + d − F is J dv/dt.
    /// In the momentum coordinates: `dp/dt = J dv/dt + d(ρσ1η)/dt`, checked against a
    /// central difference of `v` along the flow.
    #[test]
    fn the_model_is_friction_plus_the_position_dependent_part() {
        let rig = EccentricRig {
            phase: 0.7,
            ..EccentricRig::table_i()
        };
        let j = rig.inertia();
        for (x, v, eta_frac, u) in [
            (0.0, 30.0, 1.0, 0.5),
            (3.1, -12.0, -0.4, -0.2),
            (17.0, 0.003, 0.2, 0.41),
        ] {
            let eta = eta_frac * rig.friction.eta_bound();
            let q = rig.state_of(x, v, eta);
            assert!((rig.velocity(&q) - v).abs() < 1e-14 * v.abs().max(1.0));
            let mut dq = [0.0; 3];
            rig.derivatives(0.0, &q, u, &mut dq);
            let f = rig.friction.force(eta, v);
            let s = rig.signals(0.0, &q);
            assert!((s.velocity - v).abs() < 1e-14 * v.abs().max(1.0));
            let lambda = 0.1 * f;
            let expected_d = -lambda * (rig.frequency() * x + 0.7).cos();
            assert!((s.disturbance - expected_d).abs() < 1e-15);
            assert!((dq[0] - v).abs() < 1e-14 * v.abs().max(1.0));
            assert_eq!(dq[2], rig.friction.eta_rate(eta, s.velocity));
            // dv/dt along the flow, by a central difference of v(q).
            let h = 1e-7;
            let step = |sign: f64| -> f64 {
                let moved: Vec<f64> = q.iter().zip(&dq).map(|(a, b)| a + sign * h * b).collect();
                rig.velocity(&moved)
            };
            let accel = (step(1.0) - step(-1.0)) / (2.0 * h);
            let expected = (u - f + s.disturbance) / j;
            assert!(
                (accel - expected).abs() <= 1e-6 * expected.abs().max(1.0),
                "dv/dt {accel} vs {expected}"
            );
        }
    }

    /// Free run-down from 40 rad/s into sticking, for an integrator: the largest velocity
    /// difference against Dormand–Prince at rtol 1e-13, sampled every 1 ms, while the
    /// rig slides (above 1 rad/s) and over the whole run.
    fn run_down_against_dormand_prince(mut solver: crate::ode::Solver) -> (f64, f64) {
        let rig = EccentricRig {
            initial_velocity: 40.0,
            ..EccentricRig::table_i()
        };
        let u = 0.3; // less than the friction: the rig slows down and sticks
        let mut f = crate::plant::Held { plant: &rig, u };
        let mut a = [0.0; 3];
        rig.initial_state(&mut a);
        let mut b = a;
        let mut dp = DormandPrince::new(3, 1e-13, 1e-16, 1e-3);
        let h = 1e-3;
        let (mut sliding, mut worst): (f64, f64) = (0.0, 0.0);
        let mut crossed_low = false;
        for k in 0..400 {
            let (t0, t1) = (k as f64 * h, (k + 1) as f64 * h);
            solver.advance(&mut f, t0, t1, &mut a).unwrap();
            dp.advance(&mut f, t0, t1, &mut b).unwrap();
            let (va, vb) = (rig.velocity(&a), rig.velocity(&b));
            worst = worst.max((va - vb).abs());
            if vb > 1.0 {
                sliding = worst;
            }
            crossed_low |= vb < 1.0;
        }
        assert!(crossed_low, "the run-down should reach low speed");
        (sliding, worst)
    }

    /// RK4 with 25 µs steps, the fewest it is accurate with.
    #[test]
    fn rk4_at_forty_substeps_matches_dormand_prince() {
        let rk4 = crate::ode::Solver::new(crate::ode::Integrator::Rk4 { substeps: 40 }, 3);
        let (_, worst) = run_down_against_dormand_prince(rk4);
        assert!(
            worst < 1e-6,
            "RK4 and Dormand–Prince differ by {worst} rad/s"
        );
        // Steady sliding: the deceleration is the friction, F_C + σ2 v, times ρ(x).
        let rig = EccentricRig::table_i();
        let mut dq = [0.0; 3];
        let q = rig.state_of(2.0, 30.0, rig.friction.steady_state_eta(30.0));
        rig.derivatives(0.0, &q, 0.0, &mut dq);
        let r = rig.normal_force_ratio(2.0);
        // dp/dt = −ρ (σ0 η_ss + σ2 v) + σ1 ρ' v η_ss, and at steady state that is J dv/dt
        // + σ1 ρ' v η_ss (η does not move).
        let expected = -r * 0.71
            + 0.6
                * (-0.1 * rig.frequency() * (rig.frequency() * 2.0).sin())
                * 30.0
                * rig.friction.steady_state_eta(30.0);
        assert!((dq[1] - expected).abs() < 1e-9 * expected.abs());
    }

    /// The scenarios' exponential integrator, at their tolerance, with steps up to the
    /// 1 ms sample: as accurate as Dormand–Prince at rtol 1e-13 while the rig slides,
    /// and to a few nanoradians per second through the sticking, where the speed crosses
    /// the Stribeck curve's 0.01 rad/s scale within microseconds.
    #[test]
    fn the_exponential_integrator_matches_dormand_prince() {
        let etd = crate::ode::Solver::new(
            crate::ode::Integrator::ExponentialRk4 {
                rtol: 1e-12,
                atol: 1e-14,
                max_step: 1e-3,
            },
            3,
        );
        let (sliding, worst) = run_down_against_dormand_prince(etd);
        assert!(sliding < 1e-11, "sliding: {sliding:e} rad/s");
        assert!(
            worst < 1e-8,
            "ETDRK4 and Dormand–Prince differ by {worst:e} rad/s"
        );
    }

    /// At speed the bristles sit at their steady deflection, which the exponential
    /// integrator keeps exactly, and its step is not held at a stability limit.
    #[test]
    fn at_speed_the_exponential_integrator_takes_the_sample_as_one_step() {
        let rig = EccentricRig {
            initial_velocity: 40.0,
            ..EccentricRig::table_i()
        };
        let mut f = crate::plant::Held {
            plant: &rig,
            u: rig.friction.steady_state_force(40.0),
        };
        let mut q = [0.0; 3];
        rig.initial_state(&mut q);
        let mut e = crate::ode::ExponentialRk4::new(3, 1e-12, 1e-14, 1e-3);
        for k in 0..1000 {
            e.advance(&mut f, k as f64 * 1e-3, (k + 1) as f64 * 1e-3, &mut q)
                .unwrap();
        }
        // About two steps a millisecond at this tolerance (one at rtol 1e-8), against
        // Dormand–Prince's ten at its stability limit.
        let (steps, _, evaluations) = e.counts();
        assert!(steps < 2500 && evaluations < 10_000, "{:?}", e.counts());
        let eta_ss = rig.friction.steady_state_eta(40.0);
        assert!(
            (q[state::ETA] - eta_ss).abs() <= 1e-15,
            "{}",
            q[state::ETA] - eta_ss
        );
    }
}
