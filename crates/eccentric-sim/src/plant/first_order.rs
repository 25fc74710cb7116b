//! The damped rotor of the repetitive-control paper (Wu, She & Cai, Section 4):
//! `J dω/dt + D ω = B_u u + B_v v1(θ)` (eq. (20)), with an output disturbance `v2(θ)`.
//!
//! In the paper's state-space form (1), with the state `x` the undisturbed speed:
//!
//! ```text
//! dx/dt = A x + B u + Γ v1(θ),    A = −D/J,  B = B_u/J,  Γ = B_v/J
//! ω     = Ψ x + v2(θ),            Ψ = 1
//! dθ/dt = ω                                                            (3)
//! ```
//!
//! Section 4's `J = 0.1`, `D = 1`, `B_u = B_v = 1` is eq. (22): `A = −10`, `B = Γ = 10`,
//! `Ψ = 1`. The shaft turns at the output speed `ω`, as eq. (3) has it: `v2` is a speed
//! component that moves the shaft (it is not a sensor error). The
//! [`crate::plant::PlantSignals::disturbance`] column is `v1` expressed as a command, `(B_v/B_u) v1`, so
//! that `u + disturbance` is the torque that drives the rotor.

use super::{Plant, PlantKind, PlantSignals};
use crate::disturbance::Disturbance;

/// `J dω/dt + D ω = B_u u + B_v v1(θ)`, `ω = x + v2(θ)`; state `[θ, x]`.
#[derive(Debug, Clone, PartialEq)]
pub struct FirstOrderRotor {
    /// Inertia `J` (kg m²).
    pub inertia: f64,
    /// Viscous damping `D` (N m s/rad).
    pub damping: f64,
    /// Command gain `B_u` (N m per unit of command; 1 when `u` is a torque).
    pub input_gain: f64,
    /// Disturbance gain `B_v` (N m per unit of `v1`).
    pub disturbance_gain: f64,
    /// The input disturbance `v1(θ)` (unit of the command).
    pub input_disturbance: Disturbance,
    /// The output disturbance `v2(θ)` (rad/s).
    pub output_disturbance: Disturbance,
    /// Initial angle `θ(0)` (rad).
    pub initial_position: f64,
    /// Initial speed `ω(0)` (rad/s); the state starts at `x(0) = ω(0) − v2(θ(0))`.
    pub initial_velocity: f64,
}

impl FirstOrderRotor {
    /// `(A, B, Γ, Ψ)` of eq. (1).
    pub fn state_space(&self) -> (f64, f64, f64, f64) {
        (
            -self.damping / self.inertia,
            self.input_gain / self.inertia,
            self.disturbance_gain / self.inertia,
            1.0,
        )
    }

    /// The command that holds the constant speed `ω` without disturbance: `D ω / B_u`.
    pub fn holding_command(&self, speed: f64) -> f64 {
        self.damping * speed / self.input_gain
    }
}

impl Plant for FirstOrderRotor {
    fn order(&self) -> usize {
        2
    }

    fn kind(&self) -> PlantKind {
        PlantKind::Velocity
    }

    fn initial_state(&self, x: &mut [f64]) {
        x[0] = self.initial_position;
        x[1] = self.initial_velocity - self.output_disturbance.value(0.0, x[0]);
    }

    fn derivatives(&self, t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
        let (a, b, gamma, psi) = self.state_space();
        dx[0] = psi * x[1] + self.output_disturbance.value(t, x[0]);
        dx[1] = a * x[1] + b * u + gamma * self.input_disturbance.value(t, x[0]);
    }

    fn signals(&self, t: f64, x: &[f64]) -> PlantSignals {
        let omega = x[1] + self.output_disturbance.value(t, x[0]);
        let (phase, phase_rate) = self.input_disturbance.phase(t, x[0], omega);
        PlantSignals {
            position: x[0],
            velocity: omega,
            output: omega,
            disturbance: self.disturbance_gain / self.input_gain
                * self.input_disturbance.value(t, x[0]),
            phase,
            phase_rate,
        }
    }

    fn motion(&self, t: f64, x: &[f64]) -> (f64, f64) {
        (x[0], x[1] + self.output_disturbance.value(t, x[0]))
    }

    fn nominal_inertia(&self) -> Option<f64> {
        Some(self.inertia)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::disturbance::HarmonicSeries;

    fn paper() -> FirstOrderRotor {
        FirstOrderRotor {
            inertia: 0.1,
            damping: 1.0,
            input_gain: 1.0,
            disturbance_gain: 1.0,
            input_disturbance: Disturbance::None,
            output_disturbance: Disturbance::None,
            initial_position: 0.0,
            initial_velocity: 0.0,
        }
    }

    #[test]
    fn section_4_is_eq_22() {
        assert_eq!(paper().state_space(), (-10.0, 10.0, 10.0, 1.0));
    }

    #[test]
    fn derivatives_are_eq_20() {
        let mut p = paper();
        p.input_disturbance = Disturbance::Position(HarmonicSeries::single(2.0, 1.0, 0.0));
        p.output_disturbance = Disturbance::Position(HarmonicSeries::single(0.5, 2.0, 0.0));
        let x = [0.3, 7.0];
        let mut dx = [0.0; 2];
        p.derivatives(0.0, &x, 1.5, &mut dx);
        let v1 = 2.0 * 0.3f64.cos();
        let v2 = 0.5 * 0.6f64.cos();
        // J dx/dt = −D x + B_u u + B_v v1
        assert!((0.1 * dx[1] - (-7.0 + 1.5 + v1)).abs() < 1e-12);
        assert!((dx[0] - (7.0 + v2)).abs() < 1e-12);
        let s = p.signals(0.0, &x);
        assert!((s.velocity - (7.0 + v2)).abs() < 1e-12);
        assert!((s.disturbance - v1).abs() < 1e-12);
        let mut x0 = [0.0; 2];
        p.initial_velocity = 3.0;
        p.initial_state(&mut x0);
        assert!((p.signals(0.0, &x0).velocity - 3.0).abs() < 1e-15);
        assert_eq!(p.holding_command(20.0), 20.0);
    }
}
