//! One adapter from the core's [`Compensator`] trait to the simulator's [`Controller`].
//!
//! [`Adapted`] holds a core configuration and its state, exactly as firmware would, and
//! at each [`Sample`]
//!
//! 1. switches the mode at the laboratory's switch time, if one is set
//!    ([`Adapted::compensating_after`]: predictor before, compensator from then on, through
//!    [`Compensator::set_mode`]);
//! 2. builds the compensator's input from the sample ([`FromSample`]: the setpoint and
//!    the measurement for the velocity loop, the measured output and the known phase for
//!    the AFC), so that each compensator reads only what a real one would;
//! 3. calls [`Compensator::update`] and returns its command.
//!
//! Its trace columns are the compensator's own telemetry declarations ([`Signal`]), in
//! the order [`Compensator::telemetry`] reports them; a signal with an index is named
//! `name_index`. Its trigger is the compensator's: [`CoreTrigger::Period`] runs in the
//! time-triggered loop, sampled every `Simulation::sample_time` (the configuration must
//! have been built with that period; the scenario parser builds every configuration from
//! `simulation.sample_time`), and [`CoreTrigger::Angle`] in the angle-triggered loop, with
//! the laboratory's stall timeout ([`Adapted::with_stall_timeout`]).

use super::{Controller, Sample, Trigger};
use crate::trace::ColumnSpec;
use eccentric::{AfcInput, Compensator, Mode, Signal, VelocityInput};
use std::borrow::Cow;

/// The core's trigger, as the core names it.
pub use eccentric::Trigger as CoreTrigger;

/// The stall timeout (s) of an angle-triggered compensator unless set otherwise: the
/// scenario files' default `stall_timeout`.
pub const DEFAULT_STALL_TIMEOUT: f64 = 1.0;

/// A compensator input the simulator can build from its [`Sample`].
pub trait FromSample {
    /// The input a drive would give the compensator at this sample.
    fn from_sample(sample: &Sample) -> Self;
}

impl FromSample for VelocityInput<f64> {
    fn from_sample(sample: &Sample) -> Self {
        VelocityInput::new(sample.setpoint, sample.measurement)
    }
}

impl FromSample for AfcInput<f64> {
    fn from_sample(sample: &Sample) -> Self {
        AfcInput::new(sample.output, sample.phase, sample.phase_rate)
    }
}

/// The trace column of a telemetry signal: its name (`name_index` for a member of an
/// indexed family), unit and label.
pub fn column(signal: &Signal) -> ColumnSpec {
    let name = match signal.index {
        None => Cow::Borrowed(signal.name),
        Some(i) => Cow::Owned(format!("{}_{i}", signal.name)),
    };
    ColumnSpec {
        name,
        unit: signal.unit,
        label: signal.label,
    }
}

/// The trace columns of a compensator's telemetry in `state`.
pub fn columns<C: Compensator<f64>>(config: &C, state: &C::State) -> Vec<ColumnSpec> {
    let mut out = Vec::new();
    config.telemetry(state, &mut |signal, _| out.push(column(signal)));
    out
}

/// A core compensator in the sampled-data loop (see the module docs).
pub struct Adapted<C: Compensator<f64>> {
    config: C,
    state: C::State,
    columns: Vec<ColumnSpec>,
    compensate_after: Option<f64>,
    stall_timeout: f64,
}

impl<C: Compensator<f64>> Adapted<C> {
    /// The compensator `config` starting from `state`, its mode left as `state` has it,
    /// with the [`DEFAULT_STALL_TIMEOUT`].
    pub fn new(config: C, state: C::State) -> Self {
        let columns = columns(&config, &state);
        Self {
            config,
            state,
            columns,
            compensate_after: None,
            stall_timeout: DEFAULT_STALL_TIMEOUT,
        }
    }

    /// Predictor mode before `t_on` seconds, compensator mode from `t_on` on (0 for
    /// always, infinity for never), set at every sample through [`Compensator::set_mode`].
    pub fn compensating_after(self, t_on: f64) -> Self {
        Self {
            compensate_after: Some(t_on),
            ..self
        }
    }

    /// For an angle-triggered compensator: a run in which no sample comes for `timeout`
    /// seconds stops as stalled.
    pub fn with_stall_timeout(self, timeout: f64) -> Self {
        Self {
            stall_timeout: timeout,
            ..self
        }
    }

    /// The configuration.
    pub fn config(&self) -> &C {
        &self.config
    }

    /// The state, as the last sample left it.
    pub fn state(&self) -> &C::State {
        &self.state
    }
}

impl<C> Clone for Adapted<C>
where
    C: Compensator<f64> + Clone,
    C::State: Clone,
{
    fn clone(&self) -> Self {
        Self {
            config: self.config.clone(),
            state: self.state.clone(),
            columns: self.columns.clone(),
            compensate_after: self.compensate_after,
            stall_timeout: self.stall_timeout,
        }
    }
}

impl<C> std::fmt::Debug for Adapted<C>
where
    C: Compensator<f64> + std::fmt::Debug,
    C::State: std::fmt::Debug,
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Adapted")
            .field("config", &self.config)
            .field("state", &self.state)
            .field("compensate_after", &self.compensate_after)
            .field("stall_timeout", &self.stall_timeout)
            .finish()
    }
}

impl<C> Controller for Adapted<C>
where
    C: Compensator<f64> + Send,
    C::State: Send,
    C::Input: FromSample,
{
    fn update(&mut self, sample: &Sample) -> f64 {
        if let Some(t_on) = self.compensate_after {
            let mode = if sample.t >= t_on {
                Mode::Compensator
            } else {
                Mode::Predictor
            };
            self.config.set_mode(&mut self.state, mode);
        }
        self.config
            .update(&mut self.state, C::Input::from_sample(sample))
    }

    fn trigger(&self) -> Trigger {
        match self.config.trigger() {
            CoreTrigger::Period(_) => Trigger::Time,
            CoreTrigger::Angle(angle) => Trigger::Angle {
                angle,
                stall_timeout: self.stall_timeout,
            },
        }
    }

    fn telemetry_columns(&self) -> &[ColumnSpec] {
        &self.columns
    }

    fn telemetry(&self, out: &mut [f64]) {
        let mut slots = out.iter_mut();
        self.config.telemetry(&self.state, &mut |_, value| {
            if let Some(slot) = slots.next() {
                *slot = value;
            }
        });
        debug_assert!(
            slots.next().is_none(),
            "fewer telemetry values than columns"
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use eccentric::aec::{AEC_SIGNALS, AecConfig, AecParams, AecState};
    use eccentric::pi::{PiConfig, PiParams, PiState};
    use eccentric::{Measurement, Setpoint};

    /// A compensator with an indexed family of signals, to check the column names.
    #[derive(Clone)]
    struct Harmonics;
    const A: Signal = Signal::new("a", "N m", "cosine coefficient");
    impl Compensator<f64> for Harmonics {
        type Input = VelocityInput<f64>;
        type State = [f64; 2];
        fn update(&self, state: &mut [f64; 2], input: VelocityInput<f64>) -> f64 {
            state[0] += input.setpoint.velocity;
            state[1] -= input.measurement.velocity;
            state[0] + state[1]
        }
        fn trigger(&self) -> CoreTrigger<f64> {
            CoreTrigger::Angle(0.25)
        }
        fn telemetry(&self, state: &[f64; 2], sink: &mut dyn FnMut(&Signal, f64)) {
            sink(&A.indexed(1), state[0]);
            sink(&A.indexed(12), state[1]);
        }
    }

    fn sample(t: f64, vd: f64, v: f64) -> Sample {
        Sample {
            t,
            setpoint: Setpoint {
                velocity: vd,
                acceleration: 0.0,
            },
            measurement: Measurement {
                position: 0.0,
                velocity: v,
            },
            ..Default::default()
        }
    }

    #[test]
    fn columns_come_from_the_core_telemetry() {
        let aec = Adapted::new(
            AecConfig::new(AecParams::<f64>::paper_simulation()).unwrap(),
            AecState::new(0.0),
        );
        let names: Vec<&str> = aec.telemetry_columns().iter().map(|c| &*c.name).collect();
        let declared: Vec<&str> = AEC_SIGNALS.iter().map(|s| s.name).collect();
        assert_eq!(names, declared);
        assert_eq!(aec.telemetry_columns()[1].label, AEC_SIGNALS[1].label);
        let h = Adapted::new(Harmonics, [0.0; 2]).with_stall_timeout(3.0);
        let names: Vec<&str> = h.telemetry_columns().iter().map(|c| &*c.name).collect();
        assert_eq!(names, ["a_1", "a_12"]);
        assert_eq!(
            h.trigger(),
            Trigger::Angle {
                angle: 0.25,
                stall_timeout: 3.0
            }
        );
        assert_eq!(aec.trigger(), Trigger::Time);
    }

    #[test]
    fn telemetry_writes_the_values_in_column_order() {
        let mut h = Adapted::new(Harmonics, [0.0; 2]);
        let u = h.update(&sample(0.0, 2.0, 0.5));
        assert_eq!(u, 1.5);
        let mut out = [0.0; 2];
        h.telemetry(&mut out);
        assert_eq!(out, [2.0, -0.5]);
    }

    /// The switch time sets the mode through the trait: predictor before, compensator
    /// from `t_on` on; without one the state's own mode is kept.
    #[test]
    fn the_switch_time_sets_the_mode() {
        let config = AecConfig::new(AecParams::<f64>::paper_simulation()).unwrap();
        let mut c = Adapted::new(config, AecState::new(0.0)).compensating_after(0.002);
        let mut modes = Vec::new();
        for k in 0..4 {
            c.update(&sample(k as f64 * 1e-3, 20.0, 19.0));
            modes.push(c.state().last_mode);
        }
        use Mode::{Compensator as On, Predictor as Off};
        assert_eq!(modes, [Off, Off, On, On]);
        let mut s = AecState::new(0.0);
        s.mode = Mode::Compensator;
        let mut kept = Adapted::new(config, s);
        kept.update(&sample(0.0, 20.0, 19.0));
        assert_eq!(kept.state().last_mode, Mode::Compensator);
    }

    /// The adapter adds nothing: its commands and telemetry are those of the core called
    /// directly with the same inputs.
    #[test]
    fn commands_are_the_core_commands() {
        let config = PiConfig::new(PiParams {
            kp: 0.11,
            ki: 0.88,
            inertia: 0.0022,
            sample_time: 1e-3,
            output_limit: 0.05,
        })
        .unwrap();
        let mut adapted = Adapted::new(config, PiState::default());
        let mut state = PiState::default();
        let mut out = [0.0; 4];
        for k in 0..300 {
            let s = sample(k as f64 * 1e-3, 20.0, 19.0 + 0.01 * k as f64);
            let want = config.update(&mut state, VelocityInput::from_sample(&s));
            assert_eq!(adapted.update(&s).to_bits(), want.to_bits());
            adapted.telemetry(&mut out);
            assert_eq!(
                out,
                [
                    state.integral,
                    f64::from(u8::from(state.saturated)),
                    f64::from(u8::from(state.fault.active)),
                    f64::from(state.fault.count)
                ]
            );
        }
    }
}
