//! The simulator's view of a compensator: one [`Sample`] in, one command out, and its
//! internals as named telemetry columns.
//!
//! The compensators themselves live in the `no_std` core crate and know nothing of the
//! simulator. One generic adapter, [`Adapted`], runs any of them through the core's
//! [`eccentric::Compensator`] trait, exactly as firmware calls them: the laboratory tests
//! what ships. [`build_afc`] takes the AFC's sampled models and core configuration from
//! the design crate (`eccentric_design::afc::AfcSpec`) and wraps them in that adapter.

mod adapted;
mod afc;

pub use adapted::{Adapted, CoreTrigger, DEFAULT_STALL_TIMEOUT, FromSample, column, columns};
pub use afc::{afc_controller, build_afc};

use crate::trace::ColumnSpec;
use eccentric::{Measurement, Setpoint};

/// Everything a compensator may use at one sample. Each compensator reads only what a
/// real one would have.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// Sample time (s).
    pub t: f64,
    /// Measured angle and velocity.
    pub measurement: Measurement<f64>,
    /// Reference velocity and acceleration.
    pub setpoint: Setpoint<f64>,
    /// Measured regulated output `y` (output plants).
    pub output: f64,
    /// Known phase of the disturbance's fundamental (rad), for compensators given it.
    pub phase: f64,
    /// Known rate of that phase (rad/s).
    pub phase_rate: f64,
}

/// When the simulator samples a compensator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trigger {
    /// Every `Simulation::sample_time` seconds.
    Time,
    /// Every `angle` radians of shaft rotation, from the initial angle on (the shaft must
    /// turn forward: assumption A3 of the repetitive-control paper).
    Angle {
        /// `Δθ` (rad).
        angle: f64,
        /// A run in which no sample comes for this long (s) stops as stalled.
        stall_timeout: f64,
    },
}

/// A compensator inside the sampled-data loop.
pub trait Controller: Send {
    /// Processes one sample and returns the command.
    fn update(&mut self, sample: &Sample) -> f64;
    /// When to sample it: by default every `sample_time` seconds.
    fn trigger(&self) -> Trigger {
        Trigger::Time
    }
    /// The telemetry columns, in the order [`Controller::telemetry`] writes them.
    fn telemetry_columns(&self) -> &[ColumnSpec];
    /// Writes the current telemetry into `out` (of length `telemetry_columns().len()`).
    fn telemetry(&self, out: &mut [f64]);
}

/// A boxed controller is a controller (a scenario builds its compensators as
/// `Box<dyn Controller>`).
impl<C: Controller + ?Sized> Controller for Box<C> {
    fn update(&mut self, sample: &Sample) -> f64 {
        (**self).update(sample)
    }
    fn trigger(&self) -> Trigger {
        (**self).trigger()
    }
    fn telemetry_columns(&self) -> &[ColumnSpec] {
        (**self).telemetry_columns()
    }
    fn telemetry(&self, out: &mut [f64]) {
        (**self).telemetry(out)
    }
}

/// No compensation: the command is always zero (the open-loop baseline).
#[derive(Debug, Clone, Copy, Default)]
pub struct OpenLoop;

impl Controller for OpenLoop {
    fn update(&mut self, _sample: &Sample) -> f64 {
        0.0
    }

    fn telemetry_columns(&self) -> &[ColumnSpec] {
        &[]
    }

    fn telemetry(&self, _out: &mut [f64]) {}
}
