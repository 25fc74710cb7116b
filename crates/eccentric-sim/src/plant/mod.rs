//! Continuous-time plants `dx/dt = f(t, x, u)`.
//!
//! A plant owns its state layout, its initial condition and its disturbance; the
//! simulator integrates it between samples with the command held. What a plant exposes
//! at a sample is [`PlantSignals`]: the *true* values, which the [`crate::sensor`] turns
//! into what a drive would measure.

mod first_order;
mod lti;
mod rhs;
pub mod rig;
mod rigid;

pub use first_order::FirstOrderRotor;
pub use lti::{LtiPlant, Mass, TwoMassOutput, TwoMassSpringDamper};
pub(crate) use rhs::Held;
pub use rig::EccentricRig;
pub use rigid::RigidRotor;

/// What a plant's outputs are, which decides the trace layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantKind {
    /// A rotor whose velocity tracks a reference (trace: `t,position,velocity,...`).
    Velocity,
    /// A system whose output is regulated to zero (trace: `t,y,u,disturbance,...`).
    Output,
}

/// The true signals of a plant at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantSignals {
    /// Shaft angle (rad); 0 for plants without one.
    pub position: f64,
    /// Shaft velocity (rad/s); 0 for plants without one.
    pub velocity: f64,
    /// The regulated output `y` (the velocity for a rotor).
    pub output: f64,
    /// The disturbance acting on the plant, in the unit and sign convention of the
    /// command (`J dv/dt = u + d` for a rotor).
    pub disturbance: f64,
    /// Phase `α` of the disturbance's fundamental (rad).
    pub phase: f64,
    /// Rate `dα/dt` of that phase (rad/s).
    pub phase_rate: f64,
}

/// A continuous-time plant.
pub trait Plant: Send + Sync {
    /// Number of states.
    fn order(&self) -> usize;
    /// The trace layout this plant calls for.
    fn kind(&self) -> PlantKind;
    /// Writes the initial state into `x` (of length [`Plant::order`]).
    fn initial_state(&self, x: &mut [f64]);
    /// Writes `dx/dt = f(t, x, u)` into `dx`.
    fn derivatives(&self, t: f64, x: &[f64], u: f64, dx: &mut [f64]);
    /// The true signals at `(t, x)`.
    fn signals(&self, t: f64, x: &[f64]) -> PlantSignals;
    /// The stiff linear rates of the state at `(t, x)` (1/s): `λ_i ≥ 0` such that
    /// `dx_i/dt = −λ_i x_i + (terms that vary slowly)`, for the exponential integrator
    /// ([`crate::ode::ExponentialRk4`]). The default, all zero, declares nothing stiff.
    fn stiff_rates(&self, t: f64, x: &[f64], rates: &mut [f64]) {
        let _ = (t, x);
        rates.fill(0.0);
    }
    /// The constant matrix `A` (row-major, `n × n`) of a plant whose derivatives are
    /// `A x` plus terms of `t` and `u` alone, for the exact integrator
    /// ([`crate::ode::LinearExact`]). The default, `None`, declares the plant nonlinear
    /// (or its disturbance dependent on the state, as a position-periodic one is).
    fn linear_part(&self) -> Option<&[f64]> {
        None
    }
    /// The forcing `f(t, 0, u)` of a plant with a [`Plant::linear_part`] (its derivatives
    /// are `A x` plus this), into `dx`; `zero` is the zero state. The default evaluates
    /// [`Plant::derivatives`] there.
    fn forcing(&self, t: f64, u: f64, zero: &[f64], dx: &mut [f64]) {
        self.derivatives(t, zero, u, dx);
    }
    /// The shaft angle and speed at `(t, x)`, `(position, velocity)` of
    /// [`Plant::signals`]: all the angle-triggered loop needs at every integration step,
    /// so a plant whose other signals cost more (a disturbance to evaluate) can give
    /// these alone. The default calls [`Plant::signals`].
    fn motion(&self, t: f64, x: &[f64]) -> (f64, f64) {
        let s = self.signals(t, x);
        (s.position, s.velocity)
    }
    /// The true signals at `(t, x)` while the command `u` is held. A plant whose output
    /// depends directly on the command (direct feedthrough, such as an acceleration
    /// output) needs it; the simulator passes the command held over the interval that
    /// ends at `t` (0 at the first sample): the output is sampled just before the new
    /// command is applied. The default ignores `u` and calls [`Plant::signals`].
    fn signals_held(&self, t: f64, x: &[f64], u: f64) -> PlantSignals {
        let _ = u;
        self.signals(t, x)
    }
    /// The inertia a model-based compensator should assume by default (kg m²), if the
    /// plant has one.
    fn nominal_inertia(&self) -> Option<f64>;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::disturbance::{Disturbance, HarmonicSeries};

    /// `motion` is `(position, velocity)` of `signals`, bit for bit, for every rotor.
    #[test]
    fn motion_is_the_position_and_velocity_of_the_signals() {
        let series = |a, w, p| Disturbance::Position(HarmonicSeries::single(a, w, p));
        let plants: Vec<Box<dyn Plant>> = vec![
            Box::new(RigidRotor {
                inertia: 0.0022,
                disturbance: series(0.1, 0.2, 3.0),
                initial_position: 0.0,
                initial_velocity: 0.0,
            }),
            Box::new(FirstOrderRotor {
                inertia: 0.1,
                damping: 1.0,
                input_gain: 1.0,
                disturbance_gain: 1.0,
                input_disturbance: series(2.0, 1.0, 0.3),
                output_disturbance: series(0.5, 2.0, -1.0),
                initial_position: 0.0,
                initial_velocity: 0.0,
            }),
            Box::new(EccentricRig::table_i()),
        ];
        for p in &plants {
            let mut x = vec![0.0; p.order()];
            for (k, xi) in x.iter_mut().enumerate() {
                *xi = 0.37 + 1.3 * k as f64;
            }
            for t in [0.0, 0.4, 17.0] {
                let s = p.signals(t, &x);
                let (pos, vel) = p.motion(t, &x);
                assert_eq!(pos.to_bits(), s.position.to_bits());
                assert_eq!(vel.to_bits(), s.velocity.to_bits());
            }
        }
    }
}
