//! # One interface for every compensator
//!
//! Every compensator in this crate is split, as quartiq's `idsp` splits its filters
//! (`SplitProcess` / `Split`), into
//!
//! * a **configuration** — validated once from physical units, immutable, shared (`&self`);
//! * a **state** — a plain struct the configuration mutates at each sample, with public
//!   fields for telemetry;
//!
//! and implements [`Compensator`] on the configuration. The sample a compensator takes is
//! its [`Compensator::Input`]: one input type per *family*, so that compensators of the
//! same family are interchangeable behind the trait:
//!
//! | family | input | compensators |
//! |---|---|---|
//! | velocity loop | [`VelocityInput`]: setpoint and measurement | AEC, PI, friction feedforward, repetitive, lookup table, harmonic AFC |
//! | output cancellation | [`AfcInput`]: measured output, known phase and frequency | AFC (both forms) |
//!
//! and declares when it must be called ([`Compensator::trigger`]): every fixed period,
//! or every fixed angle of rotation (the position-domain repetitive controller).
//!
//! A firmware control loop written against the trait takes any compensator of its
//! family; swapping one for another changes the line that builds the configuration and
//! nothing else:
//!
//! ```
//! use eccentric::aec::{AecConfig, AecParams, AecState};
//! use eccentric::{Compensator, Measurement, Setpoint, VelocityInput};
//!
//! /// One control-interrupt tick, for any velocity-loop compensator.
//! fn tick<C: Compensator<f32, Input = VelocityInput<f32>>>(
//!     config: &C,
//!     state: &mut C::State,
//!     velocity: f32,
//! ) -> f32 {
//!     let input = VelocityInput {
//!         setpoint: Setpoint { velocity: 20.0, acceleration: 0.0 },
//!         measurement: Measurement { position: 0.0, velocity },
//!     };
//!     config.update(state, input)
//! }
//!
//! let config = AecConfig::new(AecParams::<f32>::paper_simulation()).unwrap();
//! let mut state = AecState::new(0.0);
//! let u = tick(&config, &mut state, 19.5);
//! assert!(u.is_finite());
//! ```
//!
//! [`Split`] owns a configuration and a state together, for callers that prefer one
//! object (the role of idsp's `Split`); each compensator module names its pair
//! (`aec::Aec<T> = Split<AecConfig<T>, AecState<T>>`, …).
//!
//! Compositions are compensators too: their configuration holds the parts'
//! configurations, their state the parts' states, and they forward the trigger, the mode
//! and the telemetry. [`crate::friction::FrictionCompensated`] adds the friction
//! feedforward to a velocity-loop compensator's command; [`crate::filter::Prefiltered`]
//! passes any compensator's command through a filter (the AFC's `P̂2⁻¹`).
//!
//! ## Telemetry
//!
//! Each compensator declares, beside its state, the [`Signal`]s it exposes (name, unit,
//! description) and [`Compensator::telemetry`] reports them with their current values in
//! a fixed order. The laboratory builds its trace columns from these declarations, and
//! firmware can stream the same values under the same names.

use crate::{Float, Measurement, Mode, Setpoint};

/// When a compensator must be called.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trigger<T> {
    /// Every `period` seconds (the sample time `h`).
    Period(T),
    /// Every `angle` radians of shaft rotation (an encoder event), forward only.
    Angle(T),
}

/// One telemetry signal: what a compensator exposes of its internals.
///
/// `index` distinguishes the members of a family of signals whose number is only known
/// from the configuration (for example one coefficient per harmonic order): a front end
/// names such a signal `name_index` (`a_12`, `b_12`, …).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Signal {
    /// Short name, usable as a CSV column (`theta_hat`).
    pub name: &'static str,
    /// Unit (`"N m"`, `"rad/s"`, `"-"` for dimensionless).
    pub unit: &'static str,
    /// A short human description, for legends (`"estimate θ̂ of ω²"`).
    pub label: &'static str,
    /// Index within a family of signals (a harmonic order), or `None`.
    pub index: Option<u32>,
}

impl Signal {
    /// A signal without an index.
    pub const fn new(name: &'static str, unit: &'static str, label: &'static str) -> Self {
        Self {
            name,
            unit,
            label,
            index: None,
        }
    }

    /// The same signal, member `index` of its family.
    pub const fn indexed(self, index: u32) -> Self {
        Self {
            index: Some(index),
            ..self
        }
    }
}

/// The sample of a velocity-loop compensator: what to track, and what the drive measured.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityInput<T> {
    /// Reference velocity and acceleration.
    pub setpoint: Setpoint<T>,
    /// Measured angle and velocity.
    pub measurement: Measurement<T>,
}

impl<T> VelocityInput<T> {
    /// The sample made of `setpoint` and `measurement`.
    pub const fn new(setpoint: Setpoint<T>, measurement: Measurement<T>) -> Self {
        Self {
            setpoint,
            measurement,
        }
    }
}

/// The sample of an output-cancellation compensator (the AFC): the regulated output
/// measured before the update, and the disturbance's known phase and frequency.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AfcInput<T> {
    /// Measured output `y`.
    pub output: T,
    /// Known phase `α_d` of the disturbance (rad; wrapped or not).
    pub phase: T,
    /// Known frequency `ω_d = dα_d/dt` (rad/s).
    pub frequency: T,
}

impl<T> AfcInput<T> {
    /// The sample made of the measured `output`, the `phase` and the `frequency`.
    pub const fn new(output: T, phase: T, frequency: T) -> Self {
        Self {
            output,
            phase,
            frequency,
        }
    }
}

/// A compensator: an immutable configuration that turns one input sample into one
/// command, mutating a separate state.
///
/// Implementations never allocate, never panic and do no I/O in [`Compensator::update`].
pub trait Compensator<T: Float> {
    /// The sample the compensator takes (its family's input type).
    type Input: Copy;
    /// The state the configuration mutates.
    type State;

    /// Processes one sample and returns the command.
    fn update(&self, state: &mut Self::State, input: Self::Input) -> T;

    /// When the compensator must be called.
    fn trigger(&self) -> Trigger<T>;

    /// Switches between predicting (learning without acting) and compensating, for the
    /// compensators that distinguish the two (the AEC's `s`); the others ignore it. The
    /// switch takes effect from the next command and never moves the estimates.
    fn set_mode(&self, state: &mut Self::State, mode: Mode) {
        let _ = (state, mode);
    }

    /// Reports every telemetry signal with its current value, in a fixed order (the same
    /// signals in the same order at every call, for a given configuration).
    fn telemetry(&self, state: &Self::State, sink: &mut dyn FnMut(&Signal, T));
}

/// A configuration together with its state, as one object (idsp's `Split`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Split<C, S> {
    /// The configuration.
    pub config: C,
    /// The state, readable at every sample.
    pub state: S,
}

impl<C, S> Split<C, S> {
    /// Pairs a configuration with a state.
    pub const fn new(config: C, state: S) -> Self {
        Self { config, state }
    }

    /// Processes one sample and returns the command.
    pub fn update<T: Float>(&mut self, input: C::Input) -> T
    where
        C: Compensator<T, State = S>,
    {
        self.config.update(&mut self.state, input)
    }

    /// When the compensator must be called.
    pub fn trigger<T: Float>(&self) -> Trigger<T>
    where
        C: Compensator<T, State = S>,
    {
        self.config.trigger()
    }

    /// Switches predictor / compensator (see [`Compensator::set_mode`]).
    pub fn set_mode<T: Float>(&mut self, mode: Mode)
    where
        C: Compensator<T, State = S>,
    {
        self.config.set_mode(&mut self.state, mode);
    }

    /// Reports the telemetry (see [`Compensator::telemetry`]).
    pub fn telemetry<T: Float>(&self, sink: &mut dyn FnMut(&Signal, T))
    where
        C: Compensator<T, State = S>,
    {
        self.config.telemetry(&self.state, sink);
    }
}
