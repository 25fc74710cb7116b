//! # Angles that do not decay with run time: encoder counts in, wrapped angle and velocity out
//!
//! A drive that keeps the shaft angle as an unwrapped `f32` loses precision as the shaft
//! turns: the spacing of `f32` values near `x` is about `x · 1.2e-7`, so after 10 h at
//! 20 rad/s (`x = 7.2·10⁵` rad) the angle is known to 0.06 rad, and a velocity computed as
//! the difference of two such angles over 1 ms is quantised to 62 rad/s. The AEC fed such
//! a velocity loses its disturbance estimate within minutes and its `θ̂` reaches NaN after
//! about 4 h (issue 11); an angle-sampled compensator whose next sample angle is
//! accumulated in `f32` (`next += Δθ`) drifts by 7 % after 10 h, because `Δθ = 0.1745`
//! rounds to a multiple of that spacing.
//!
//! The cure is to never form a large floating-point angle:
//!
//! * **velocity** from the *difference of counts*: [`EncoderConfig::read`] takes the raw
//!   counter of an incremental encoder (a free-running `u32` that wraps, as a timer in
//!   encoder mode does), subtracts the last reading with wrapping integer arithmetic —
//!   exact at any run time, and correct across the counter's wrap as long as the shaft
//!   turns less than 2³¹ counts between two samples — and scales the count difference:
//!   `v_k = (c_k − c_{k−1}) · (2π/N) / h`;
//! * **angle** wrapped to one revolution, `[0, 2π)`, from the count within the
//!   revolution (an integer in `[0, N)`), so its precision is that of one revolution
//!   forever: what [`crate::afc`] takes as its phase, and what an angle-indexed table
//!   needs;
//! * **angle triggers** counted in integers: [`AngleTrigger`] fires every `N/L` counts of
//!   rotation (`L` samples a revolution) by accumulating `L · Δc` against `N`, exactly,
//!   without any threshold in floating point.
//!
//! The AEC needs only the velocity; the AFC takes the phase wrapped (it wraps the phase
//! increment itself); the repetitive compensator needs to be called every `Δθ = 2π/L`,
//! which [`AngleTrigger`] decides. A caller that has a floating-point angle only (a
//! resolver) should wrap it at every sample and difference the wrapped values with
//! `wrap(x_k − x_{k−1})` into `[−π, π)`: the error of each difference is then that of
//! one revolution, not that of the run.

use crate::{ConfigError, Float, Measurement};

/// The encoder and its sampling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncoderParams<T> {
    /// Counts per revolution `N` (for a quadrature encoder, four times its lines).
    pub counts_per_revolution: u32,
    /// Sample period `h` (s) of the velocity difference.
    pub sample_time: T,
}

/// A validated encoder reading. Build it with [`EncoderConfig::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncoderConfig<T> {
    params: EncoderParams<T>,
    /// `2π/N` (rad per count).
    radians_per_count: T,
    /// `2π/(N h)`: rad/s per count of difference.
    velocity_per_count: T,
}

/// The last reading: public for telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EncoderState {
    /// The raw counter at the last sample.
    pub last_counter: u32,
    /// The count within the revolution, in `[0, N)`.
    pub count_in_revolution: u32,
    /// Whole revolutions turned (wrapping `i64`: never reached in practice).
    pub revolutions: i64,
    /// Whether a reading has been taken.
    pub primed: bool,
}

impl<T: Float> EncoderConfig<T> {
    /// Validates the encoder: `counts_per_revolution` at least 1, `sample_time`
    /// positive and finite.
    pub fn new(params: EncoderParams<T>) -> Result<Self, ConfigError> {
        if params.counts_per_revolution == 0 {
            return Err(ConfigError::NotPositive {
                field: "counts_per_revolution",
            });
        }
        let h = crate::validate::positive("sample_time", params.sample_time)?;
        let n = f64::from(params.counts_per_revolution);
        let radians_per_count = core::f64::consts::TAU / n;
        Ok(Self {
            params,
            radians_per_count: T::of(radians_per_count),
            velocity_per_count: T::of(radians_per_count / h.as_f64()),
        })
    }

    /// The validated parameters.
    pub fn params(&self) -> &EncoderParams<T> {
        &self.params
    }

    /// One sample of the raw `counter`: the wrapped angle in `[0, 2π)` and the velocity
    /// from the count difference since the last sample (0 at the first).
    pub fn read(&self, state: &mut EncoderState, counter: u32) -> Measurement<T> {
        let n = self.params.counts_per_revolution;
        // Two's-complement difference: exact across the counter's wrap.
        let delta = if state.primed {
            counter.wrapping_sub(state.last_counter) as i32
        } else {
            0
        };
        if !state.primed {
            state.count_in_revolution = counter % n;
            state.primed = true;
        } else {
            let within = i64::from(state.count_in_revolution) + i64::from(delta);
            let n64 = i64::from(n);
            state.revolutions = state.revolutions.wrapping_add(within.div_euclid(n64));
            state.count_in_revolution = within.rem_euclid(n64) as u32;
        }
        state.last_counter = counter;
        Measurement {
            position: T::of(f64::from(state.count_in_revolution)) * self.radians_per_count,
            velocity: T::of(f64::from(delta)) * self.velocity_per_count,
        }
    }
}

/// Decides when an angle-sampled compensator must be called: every `N/L` counts of
/// forward rotation, `L` samples a revolution, in integer arithmetic (see the module
/// docs). Reverse motion is counted back: the trigger fires again only once the shaft has
/// made up for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AngleTrigger {
    counts_per_revolution: u32,
    samples_per_revolution: u32,
}

/// The trigger's memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AngleTriggerState {
    /// `L ·` counts since the last sample, in `[0, N)` while turning forward (negative
    /// after a reversal).
    pub accumulated: i64,
    /// Samples fired in all.
    pub fired: u64,
}

impl AngleTrigger {
    /// `samples_per_revolution = L` samples every `counts_per_revolution = N` counts;
    /// both at least 1 (else a [`ConfigError`] naming the field).
    pub fn new(
        counts_per_revolution: u32,
        samples_per_revolution: u32,
    ) -> Result<Self, ConfigError> {
        if counts_per_revolution == 0 {
            return Err(ConfigError::NotPositive {
                field: "counts_per_revolution",
            });
        }
        if samples_per_revolution == 0 {
            return Err(ConfigError::NotPositive {
                field: "samples_per_revolution",
            });
        }
        Ok(Self {
            counts_per_revolution,
            samples_per_revolution,
        })
    }

    /// The sample angle `Δθ = 2π/L` (rad).
    pub fn sample_angle<T: Float>(&self) -> T {
        T::TAU() / T::of(f64::from(self.samples_per_revolution))
    }

    /// Adds `delta` counts of rotation (the difference of two counter readings) and
    /// returns how many samples are due (usually 0 or 1; more if the counter moved by
    /// more than `N/L` counts since the last call).
    pub fn advance(&self, state: &mut AngleTriggerState, delta: i32) -> u32 {
        let n = i64::from(self.counts_per_revolution);
        state.accumulated += i64::from(delta) * i64::from(self.samples_per_revolution);
        let due = state.accumulated.div_euclid(n).max(0);
        state.accumulated -= due * n;
        state.fired = state.fired.wrapping_add(due as u64);
        due as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_bad_parameters_by_name() {
        let bad = EncoderConfig::<f32>::new(EncoderParams {
            counts_per_revolution: 0,
            sample_time: 1e-3,
        });
        assert_eq!(bad.unwrap_err().field(), "counts_per_revolution");
        let bad = EncoderConfig::<f64>::new(EncoderParams {
            counts_per_revolution: 4096,
            sample_time: 0.0,
        });
        assert_eq!(bad.unwrap_err().field(), "sample_time");
        assert_eq!(
            AngleTrigger::new(4096, 0).unwrap_err().field(),
            "samples_per_revolution"
        );
    }

    /// Across the counter's wrap, forward and backward, the difference and the angle
    /// within the revolution are exact.
    #[test]
    fn wraps_the_counter_and_the_revolution() {
        let c = EncoderConfig::<f64>::new(EncoderParams {
            counts_per_revolution: 1000,
            sample_time: 1e-3,
        })
        .unwrap();
        let mut s = EncoderState::default();
        let start = u32::MAX - 5;
        let m0 = c.read(&mut s, start);
        assert_eq!(m0.velocity, 0.0);
        let m = c.read(&mut s, start.wrapping_add(10));
        let per_count = core::f64::consts::TAU / 1000.0;
        assert!((m.velocity - 10.0 * per_count / 1e-3).abs() < 1e-9);
        let m = c.read(&mut s, start.wrapping_add(3));
        assert!((m.velocity + 7.0 * per_count / 1e-3).abs() < 1e-9);
        assert!(m.position >= 0.0 && m.position < core::f64::consts::TAU);
        let expected = (u64::from(start) + 3) % (1u64 << 32) % 1000;
        assert_eq!(u64::from(s.count_in_revolution), expected);
    }

    /// The drift: a sample threshold accumulated in f32 (`next += Δθ`) against
    /// the integer trigger, over 10 h at 20 rad/s read every 1 ms from a 2¹⁷-count
    /// encoder (36 million samples): the f32 threshold is several percent off, the
    /// integer one exact.
    #[test]
    fn ten_hours_of_angle_triggers_do_not_drift() {
        let n: u32 = 1 << 17;
        let l: u32 = 36;
        let trigger = AngleTrigger::new(n, l).unwrap();
        let mut state = AngleTriggerState::default();
        let dtheta = trigger.sample_angle::<f32>();
        let (mut next32, mut fired32) = (dtheta, 0u64);
        let per_count = core::f64::consts::TAU / f64::from(n);
        let counts_per_sample = 20.0 * 1e-3 / per_count;
        let mut counter: u32 = 0;
        let mut total: u64 = 0;
        for k in 1..=36_000_000u64 {
            let now = (k as f64 * counts_per_sample) as u64;
            let delta = (now - total) as i32;
            total = now;
            counter = counter.wrapping_add(delta as u32);
            trigger.advance(&mut state, delta);
            // The naive caller: the angle and the next sample angle in f32.
            let x = (total as f64 * per_count) as f32;
            while x >= next32 {
                next32 += dtheta;
                fired32 += 1;
            }
        }
        assert_eq!(u64::from(counter), total % (1 << 32));
        let exact_fired = total * u64::from(l) / u64::from(n);
        assert_eq!(state.fired, exact_fired, "the integer trigger is exact");
        let drift = (fired32 as f64 - exact_fired as f64) / exact_fired as f64;
        std::println!(
            "10 h: {exact_fired} samples due, the f32 threshold fired {fired32} ({drift:+.4})"
        );
        assert!(drift.abs() > 0.03, "the f32 threshold drifts: {drift}");
    }
}
