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
//! reflected form is used.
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
//! The reproduce report derives this choice.
//!
//! Table I also prints `J = 0.0022`, while `J_m + J_l/n² = 0.00196 + 0.0125/15.5² =
//! 0.002012` (8.5 % less). The plant uses eq. (32)'s `J_m + J_l/n²`; the rig scenarios
//! give the compensators Table I's `J = 0.0022`, as the paper's controllers had.
//!
//! ## Integration
//!
//! State `[x, v, η]`. The bristle state is stiff: it relaxes at `σ0|v|/g(v)`, 27 000 1/s
//! at 40 rad/s and 34 000 1/s at 50 rad/s, so RK4 needs steps below `2.78 g/(σ0|v|)`
//! (82 µs at 50 rad/s) to be stable, and a few times smaller to be accurate: 40 RK4
//! substeps per 1 ms sample (25 µs, `a·h ≤ 0.86`) at least. The rig's scenarios use
//! Dormand–Prince (`integrator = "dopri5"`), which is error-controlled and faster here;
//! the tests check RK4 and Dormand–Prince against each other, free and in closed loop.

use super::{Plant, PlantKind, PlantSignals};
use eccentric::friction::{LuGre, LuGreParams};

/// Indices of the rig's state vector.
pub mod state {
    /// Motor angle `x` (rad).
    pub const X: usize = 0;
    /// Motor velocity `v` (rad/s).
    pub const V: usize = 1;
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
    /// and `Φ = 0`, the Stribeck curve on, at rest at `x = 0`.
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

    /// Total inertia at the motor, `J = J_m + J_l / n²` (32).
    pub fn inertia(&self) -> f64 {
        self.motor_inertia + self.load_inertia / (self.gear_ratio * self.gear_ratio)
    }

    /// Wheel turns per load turn, `ω̄ = 2 R0 / (r + R)`.
    pub fn load_frequency(&self) -> f64 {
        2.0 * self.cylinder_radius / (self.wheel_radius_min + self.wheel_radius_max)
    }

    /// The dimensionless frequency at the motor, `ω = 2 R0 / (n (r + R))` (39).
    pub fn frequency(&self) -> f64 {
        self.load_frequency() / self.gear_ratio
    }

    /// Relative variation of the total normal force,
    /// `ε = k_S (R − r)/2 · (F_N/n) / (F_Nm + F_N/n)`.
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

impl Plant for EccentricRig {
    fn order(&self) -> usize {
        3
    }

    fn kind(&self) -> PlantKind {
        PlantKind::Velocity
    }

    fn initial_state(&self, x: &mut [f64]) {
        x[state::X] = self.initial_position;
        x[state::V] = self.initial_velocity;
        x[state::ETA] = self.friction.steady_state_eta(self.initial_velocity);
    }

    fn derivatives(&self, _t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
        let (pos, v, eta) = (x[state::X], x[state::V], x[state::ETA]);
        // `LuGre::force` evaluated with the bristle rate computed once (the Stribeck
        // curve's exponential is most of the cost): the same numbers, bit for bit.
        let rate = self.friction.eta_rate(eta, v);
        let p = self.friction.params();
        let force = p.sigma0 * eta + p.sigma1 * rate + p.sigma2 * v;
        dx[state::X] = v;
        dx[state::V] = (u - self.normal_force_ratio(pos) * force) / self.inertia();
        dx[state::ETA] = rate;
    }

    fn signals(&self, _t: f64, x: &[f64]) -> PlantSignals {
        let (pos, v, eta) = (x[state::X], x[state::V], x[state::ETA]);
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
        (x[state::X], x[state::V])
    }

    fn nominal_inertia(&self) -> Option<f64> {
        Some(self.inertia())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::{DormandPrince, Rk4};

    /// The figures the paper states for its rig.
    #[test]
    fn paper_figures_of_the_rig() {
        let rig = EccentricRig::table_i();
        // ω = 2 R0 / (n (r + R)) = 0.12 / (15.5 · 0.04) = 0.1935, "= 3/15 = 0.2" (39).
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
            let mut dx = [0.0; 3];
            rig.derivatives(0.0, &[x, v, eta], u, &mut dx);
            let f = rig.friction.force(eta, v);
            let s = rig.signals(0.0, &[x, v, eta]);
            assert!((j * dx[1] - (u - f + s.disturbance)).abs() < 1e-12);
            let lambda = 0.1 * f;
            let expected_d = -lambda * (rig.frequency() * x + 0.7).cos();
            assert!((s.disturbance - expected_d).abs() < 1e-15);
            assert_eq!(dx[0], v);
            assert_eq!(dx[2], rig.friction.eta_rate(eta, v));
            // Bit for bit the model's own torque.
            let torque = rig.friction_torque(x, eta, v);
            assert_eq!(dx[1].to_bits(), ((u - torque) / j).to_bits());
        }
    }

    /// Free run-down from 40 rad/s: the friction decelerates the rig, with the normal
    /// force's modulation in the deceleration. RK4 with 25 µs steps against
    /// Dormand–Prince at rtol 1e-10.
    #[test]
    fn rk4_at_forty_substeps_matches_dormand_prince() {
        let rig = EccentricRig {
            initial_velocity: 40.0,
            ..EccentricRig::table_i()
        };
        let u = 0.3; // less than the friction: the rig slows down and sticks
        let mut f = |t: f64, x: &[f64], dx: &mut [f64]| rig.derivatives(t, x, u, dx);
        let mut a = [0.0; 3];
        rig.initial_state(&mut a);
        let mut b = a;
        let mut rk4 = Rk4::new(3);
        let mut dp = DormandPrince::new(3, 1e-10, 1e-13, 1e-3);
        let h = 1e-3;
        let mut worst_v: f64 = 0.0;
        let mut crossed_low = false;
        for k in 0..400 {
            let (t0, t1) = (k as f64 * h, (k + 1) as f64 * h);
            rk4.advance(&mut f, t0, t1, &mut a, 40);
            dp.advance(&mut f, t0, t1, &mut b).unwrap();
            worst_v = worst_v.max((a[1] - b[1]).abs());
            crossed_low |= b[1] < 1.0;
        }
        assert!(
            crossed_low,
            "the run-down should reach low speed, v = {}",
            b[1]
        );
        assert!(
            worst_v < 1e-6,
            "RK4 and Dormand–Prince differ by {worst_v} rad/s"
        );
        // Steady sliding: the deceleration is the friction, F_C + σ2 v, times ρ(x).
        let mut dx = [0.0; 3];
        let x0 = [2.0, 30.0, rig.friction.steady_state_eta(30.0)];
        rig.derivatives(0.0, &x0, 0.0, &mut dx);
        let expected = -rig.normal_force_ratio(2.0) * 0.71 / rig.inertia();
        assert!((dx[1] - expected).abs() < 1e-9 * expected.abs());
    }
}
