//! Disturbances as machines have them, composed around a rigid rotor's harmonic series:
//! an amplitude that drifts (temperature, load: a step or a ramp of its scale over time)
//! and a load torque step.
//!
//! [`MachineRotor`] is the rigid rotor `J dv/dt = u + s(t) d(x) + τ_L(t)`, with `d(x)` the
//! rotor's own disturbance ([`crate::disturbance::Disturbance`], unchanged), `s(t)` the
//! [`Drift`] of its scale (1 without) and `τ_L(t)` the [`LoadStep`] (0 without). It adds
//! `(s(t) − 1) d(x) + τ_L(t)` to the rotor's own derivatives, so the series is evaluated
//! by the rotor's code alone and any change to it carries over.

use crate::plant::{Plant, PlantKind, PlantSignals, RigidRotor};

/// The scale `s(t)` of a drifting disturbance's amplitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drift {
    /// `s = 1` before `time`, `scale` from then on.
    Step {
        /// When (s).
        time: f64,
        /// The scale after it.
        scale: f64,
    },
    /// `s = 1` before `start`, then linear to `scale` at `end`, `scale` after.
    Ramp {
        /// Start (s).
        start: f64,
        /// End (s), after `start`.
        end: f64,
        /// The scale at and after `end`.
        scale: f64,
    },
}

impl Drift {
    /// `s(t)`.
    pub fn scale(&self, t: f64) -> f64 {
        match *self {
            Drift::Step { time, scale } => {
                if t >= time {
                    scale
                } else {
                    1.0
                }
            }
            Drift::Ramp { start, end, scale } => {
                let a = ((t - start) / (end - start)).clamp(0.0, 1.0);
                1.0 + a * (scale - 1.0)
            }
        }
    }

    /// When the change starts and when it is complete (s).
    pub fn span(&self) -> (f64, f64) {
        match *self {
            Drift::Step { time, .. } => (time, time),
            Drift::Ramp { start, end, .. } => (start, end),
        }
    }
}

/// A load torque `τ_L` switched in at `time`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadStep {
    /// When (s).
    pub time: f64,
    /// The torque (N m), in the disturbance's sign convention (it adds to `u`).
    pub torque: f64,
}

impl LoadStep {
    /// `τ_L(t)`.
    pub fn torque(&self, t: f64) -> f64 {
        if t >= self.time { self.torque } else { 0.0 }
    }
}

/// A rigid rotor whose disturbance drifts and which takes a load step (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct MachineRotor {
    /// The rotor with its disturbance `d(x)`.
    pub rotor: RigidRotor,
    /// The drift of `d`'s scale, if any.
    pub drift: Option<Drift>,
    /// The load step, if any.
    pub load: Option<LoadStep>,
}

impl MachineRotor {
    /// What is added to the rotor's own disturbance at `(t, x)`.
    fn extra(&self, t: f64, x: f64) -> f64 {
        let drift = self.drift.map_or(0.0, |d| {
            (d.scale(t) - 1.0) * self.rotor.disturbance.value(t, x)
        });
        drift + self.load.map_or(0.0, |l| l.torque(t))
    }

    /// When conditions change (s): the drift's start and the load step, in order.
    pub fn changes(&self) -> Vec<f64> {
        let mut c: Vec<f64> = self
            .drift
            .map(|d| d.span().0)
            .into_iter()
            .chain(self.load.map(|l| l.time))
            .collect();
        c.sort_by(f64::total_cmp);
        c
    }
}

impl Plant for MachineRotor {
    fn order(&self) -> usize {
        self.rotor.order()
    }
    fn kind(&self) -> PlantKind {
        PlantKind::Velocity
    }
    fn initial_state(&self, x: &mut [f64]) {
        self.rotor.initial_state(x)
    }
    fn derivatives(&self, t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
        self.rotor.derivatives(t, x, u + self.extra(t, x[0]), dx)
    }
    fn signals(&self, t: f64, x: &[f64]) -> PlantSignals {
        let s = self.rotor.signals(t, x);
        PlantSignals {
            disturbance: s.disturbance + self.extra(t, x[0]),
            ..s
        }
    }
    fn nominal_inertia(&self) -> Option<f64> {
        self.rotor.nominal_inertia()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::disturbance::{Disturbance, HarmonicSeries};

    fn machine() -> MachineRotor {
        MachineRotor {
            rotor: RigidRotor {
                inertia: 0.5,
                disturbance: Disturbance::Position(HarmonicSeries::single(0.2, 12.0, 0.3)),
                initial_position: 0.0,
                initial_velocity: 1.0,
            },
            drift: Some(Drift::Ramp {
                start: 1.0,
                end: 3.0,
                scale: 1.3,
            }),
            load: Some(LoadStep {
                time: 2.0,
                torque: -0.05,
            }),
        }
    }

    /// `J dv/dt = u + s(t) d(x) + τ_L(t)` against the formula, before, during and after.
    #[test]
    fn the_rotor_feels_the_scaled_series_and_the_load() {
        let m = machine();
        let d = |x: f64| 0.2 * (12.0 * x + 0.3).cos();
        for (t, s, load) in [(0.5, 1.0, 0.0), (2.0, 1.15, -0.05), (9.0, 1.3, -0.05)] {
            let x = [0.7, 2.0];
            let mut dx = [0.0; 2];
            m.derivatives(t, &x, 0.1, &mut dx);
            let want = (0.1 + s * d(0.7) + load) / 0.5;
            assert!((dx[1] - want).abs() < 1e-12, "{t}: {} vs {want}", dx[1]);
            assert_eq!(dx[0], 2.0);
            let sig = m.signals(t, &x);
            assert!((sig.disturbance - (s * d(0.7) + load)).abs() < 1e-12);
        }
        assert_eq!(m.changes(), vec![1.0, 2.0]);
        let step = Drift::Step {
            time: 4.0,
            scale: 0.5,
        };
        assert_eq!((step.scale(3.999), step.scale(4.0)), (1.0, 0.5));
    }
}
