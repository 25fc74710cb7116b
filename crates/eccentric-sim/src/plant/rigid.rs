//! The rigid rotor `J dv/dt = u + d(x)`, `dx/dt = v` (AEC paper, eq. (1)).

use super::{Plant, PlantKind, PlantSignals};
use crate::disturbance::Disturbance;

/// A rigid rotor of inertia `J` driven by the torque `u` and the disturbance `d(x)`.
///
/// State `[x, v]`: angle (rad) and velocity (rad/s).
#[derive(Debug, Clone, PartialEq)]
pub struct RigidRotor {
    /// Inertia `J` (kg m²).
    pub inertia: f64,
    /// The disturbance torque `d` (N m).
    pub disturbance: Disturbance,
    /// Initial angle (rad).
    pub initial_position: f64,
    /// Initial velocity (rad/s).
    pub initial_velocity: f64,
}

impl Plant for RigidRotor {
    fn order(&self) -> usize {
        2
    }

    fn kind(&self) -> PlantKind {
        PlantKind::Velocity
    }

    fn initial_state(&self, x: &mut [f64]) {
        x[0] = self.initial_position;
        x[1] = self.initial_velocity;
    }

    fn derivatives(&self, t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
        dx[0] = x[1];
        dx[1] = (u + self.disturbance.value(t, x[0])) / self.inertia;
    }

    fn signals(&self, t: f64, x: &[f64]) -> PlantSignals {
        let (phase, phase_rate) = self.disturbance.phase(t, x[0], x[1]);
        PlantSignals {
            position: x[0],
            velocity: x[1],
            output: x[1],
            disturbance: self.disturbance.value(t, x[0]),
            phase,
            phase_rate,
        }
    }

    fn motion(&self, _t: f64, x: &[f64]) -> (f64, f64) {
        (x[0], x[1])
    }

    fn nominal_inertia(&self) -> Option<f64> {
        Some(self.inertia)
    }
}
