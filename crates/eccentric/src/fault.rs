//! # Surviving bad input: one plausibility check and one fault record for every compensator
//!
//! A drive's measurements fail: an encoder miscounts (a one-sample velocity glitch), a
//! sensor drops out (a stale or zero value), an ADC saturates (a value pinned at a rail),
//! a division upstream returns NaN. Without protection one such sample poisons a
//! compensator for good: a NaN enters an integrator and every later command is NaN; a
//! glitch of `+10⁴ rad/s` drives an adaptive estimate so far that it never comes back.
//!
//! Every compensator of this crate therefore runs the same three steps at each sample:
//!
//! 1. **Plausibility of the measurement** ([`Plausibility::check`]): a measurement that is
//!    NaN or infinite, outside a configured plausible range `[min, max]`, or that moved
//!    from the last *accepted* measurement by more than a configured rate allows
//!    (`|x_k − x_last| > max_rate · Δt`, with `Δt` the time since that accepted sample)
//!    is refused.
//! 2. **Finite result**: the compensator computes its new state aside; if any of it is not
//!    finite, the sample is refused too ([`FaultKind::Result`]).
//! 3. **Commit or hold**: a refused sample leaves every state of the compensator untouched
//!    and returns the command of the last good sample (held, as the zero-order hold would
//!    hold it anyway); it counts in [`FaultState::count`] and sets [`FaultState::active`],
//!    both reported as telemetry ([`fault_signals`]). The next plausible sample is
//!    processed normally: the compensator returns to normal by itself.
//!
//! The rate check widens with the time since the last accepted sample (`Δt` grows by one
//! period per refused sample), so a real change of the signal that respects the
//! configured rate is always accepted eventually: after a dropout of `n` samples the
//! signal may have moved by `max_rate (n + 1) h`. The price is that a glitch *accepted*
//! as the very first sample (nothing to compare with) is only left behind once
//! `max_rate · Δt` reaches it; configure the range to catch that case.
//!
//! ## Defaults keep every result
//!
//! [`Plausibility::finite_only`] (the default of every compensator) refuses only NaN and
//! ±∞: the range is `(−∞, ∞)` and the rate unbounded. On finite input it changes nothing,
//! bit for bit, which is why the paper reproductions are unchanged by it. Range and rate
//! are the user's to configure, from the machine: the plausible speed range of a drive
//! (a few times its rated speed) and the largest acceleration its torque can produce
//! (`max |u + d| / J`, plus the velocity estimator's noise per sample divided by the
//! sample time).
//!
//! ## What a rejection costs a compensator
//!
//! The compensator sees nothing during a fault: the time of the refused samples is lost
//! to it. A compensator integrating over the sample interval (the AEC) integrates, at the
//! next good sample, the interval since the last good one (up to a cap, see
//! [`crate::aec`]); a repetitive memory skips the refused slots. Each module says what it
//! does, and `docs/robustness.md` gives the measured recovery times.

use crate::compensator::Signal;
use crate::{ConfigError, Float};

/// What a plausible measurement must satisfy, in the measurement's own unit. See the
/// module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlausibilityParams<T> {
    /// Smallest plausible value (`−∞` for no lower bound).
    pub min: T,
    /// Largest plausible value (`+∞` for no upper bound).
    pub max: T,
    /// Largest plausible rate of change (unit per second; for a velocity, the largest
    /// acceleration in rad/s²), `+∞` for no jump check. Positive.
    pub max_rate: T,
}

impl<T: Float> PlausibilityParams<T> {
    /// No range and no rate: only NaN and ±∞ are refused.
    pub fn finite_only() -> Self {
        Self {
            min: T::neg_infinity(),
            max: T::infinity(),
            max_rate: T::infinity(),
        }
    }

    /// The range `[min, max]`, without a rate check.
    pub fn range(min: T, max: T) -> Self {
        Self {
            min,
            max,
            ..Self::finite_only()
        }
    }

    /// This check with the rate bound `max_rate` added.
    pub fn with_max_rate(self, max_rate: T) -> Self {
        Self { max_rate, ..self }
    }
}

impl<T: Float> Default for PlausibilityParams<T> {
    fn default() -> Self {
        Self::finite_only()
    }
}

/// A validated plausibility check. Build it with [`Plausibility::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plausibility<T> {
    params: PlausibilityParams<T>,
}

/// Why a sample was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// The measurement (or another input) was NaN or infinite.
    NotFinite,
    /// The measurement was outside `[min, max]`.
    OutOfRange,
    /// The measurement moved by more than `max_rate · Δt` from the last accepted one.
    Jump,
    /// The inputs were plausible, but the new state would not have been finite.
    Result,
}

impl FaultKind {
    /// A numeric code for telemetry: 1 not finite, 2 out of range, 3 jump, 4 result.
    pub const fn code(self) -> u8 {
        match self {
            FaultKind::NotFinite => 1,
            FaultKind::OutOfRange => 2,
            FaultKind::Jump => 3,
            FaultKind::Result => 4,
        }
    }
}

/// The fault record a compensator keeps beside its state: public for telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultState<T> {
    /// The last accepted measurement (meaningful once [`FaultState::primed`]).
    pub last_good: T,
    /// Time (s) of the samples refused since the last accepted one (0 right after an
    /// accepted sample): the rate check allows `max_rate · (elapsed + Δt)`.
    pub elapsed: T,
    /// Whether the last sample was refused.
    pub active: bool,
    /// Why the last refused sample was refused.
    pub last_kind: Option<FaultKind>,
    /// Samples refused in all (saturating).
    pub count: u32,
    /// Samples refused since the last accepted one.
    pub consecutive: u32,
    /// Whether a measurement has been accepted yet.
    pub primed: bool,
}

impl<T: Float> FaultState<T> {
    /// No sample seen yet.
    pub fn new() -> Self {
        Self {
            last_good: T::zero(),
            elapsed: T::zero(),
            active: false,
            last_kind: None,
            count: 0,
            consecutive: 0,
            primed: false,
        }
    }

    /// Records an accepted sample whose measurement was `x`.
    pub fn accept(&mut self, x: T) {
        self.last_good = x;
        self.elapsed = T::zero();
        self.active = false;
        self.consecutive = 0;
        self.primed = true;
    }

    /// Records a refused sample, `dt` seconds after the previous one.
    pub fn reject(&mut self, kind: FaultKind, dt: T) {
        self.active = true;
        self.last_kind = Some(kind);
        self.count = self.count.saturating_add(1);
        self.consecutive = self.consecutive.saturating_add(1);
        // A rate bound in f32 must not stop widening: `elapsed` stays finite (a refused
        // `dt` that is not finite counts as nothing).
        if dt.is_finite() {
            self.elapsed = self.elapsed + dt;
        }
    }

    /// [`FaultState::active`] as a number (1 or 0), for telemetry.
    pub fn flag(&self) -> T {
        if self.active { T::one() } else { T::zero() }
    }

    /// [`FaultState::count`] as a number, for telemetry.
    pub fn count_value(&self) -> T {
        T::of(f64::from(self.count))
    }
}

impl<T: Float> Plausibility<T> {
    /// Validates the check. `min` and `max` must not be NaN and `min < max` (else
    /// `plausible_range`); `max_rate` must be positive (infinity allowed; else
    /// `max_rate`).
    pub fn new(params: PlausibilityParams<T>) -> Result<Self, ConfigError> {
        let PlausibilityParams { min, max, max_rate } = params;
        if min.is_nan() || max.is_nan() {
            return Err(ConfigError::NotFinite {
                field: "plausible_range",
            });
        }
        if min >= max {
            return Err(ConfigError::OutOfRange {
                field: "plausible_range",
                reason: "the lower bound must be below the upper bound",
            });
        }
        if max_rate.is_nan() {
            return Err(ConfigError::NotFinite { field: "max_rate" });
        }
        if max_rate <= T::zero() {
            return Err(ConfigError::NotPositive { field: "max_rate" });
        }
        Ok(Self { params })
    }

    /// Refuses only NaN and ±∞: the default of every compensator.
    pub fn finite_only() -> Self {
        Self {
            params: PlausibilityParams::finite_only(),
        }
    }

    /// The validated parameters.
    pub fn params(&self) -> &PlausibilityParams<T> {
        &self.params
    }

    /// Whether the range or the rate is bounded (else only non-finite values are refused).
    pub fn is_bounded(&self) -> bool {
        let p = &self.params;
        p.min > T::neg_infinity() || p.max < T::infinity() || p.max_rate < T::infinity()
    }

    /// Why `x`, measured `dt` seconds after the previous sample, is implausible given the
    /// record `state`; `None` if it is plausible. Changes nothing.
    pub fn check(&self, state: &FaultState<T>, x: T, dt: T) -> Option<FaultKind> {
        let p = &self.params;
        if !x.is_finite() {
            return Some(FaultKind::NotFinite);
        }
        if x < p.min || x > p.max {
            return Some(FaultKind::OutOfRange);
        }
        if state.primed && p.max_rate < T::infinity() {
            let allowed = p.max_rate * (state.elapsed + dt);
            if (x - state.last_good).abs() > allowed {
                return Some(FaultKind::Jump);
            }
        }
        None
    }
}

impl<T: Float> Default for Plausibility<T> {
    fn default() -> Self {
        Self::finite_only()
    }
}

/// The two telemetry signals of a fault record: the flag (1 while the last sample was
/// refused) and the count of refused samples, under the names given (distinct names
/// let a composition report the records of its parts side by side).
pub const fn fault_signals(flag: &'static str, count: &'static str) -> [Signal; 2] {
    [
        Signal::new(flag, "-", "last sample refused (1) or accepted (0)"),
        Signal::new(count, "-", "samples refused so far"),
    ]
}

/// The fault signals of a single compensator: `fault` and `faults`.
pub const FAULT_SIGNALS: [Signal; 2] = fault_signals("fault", "faults");

/// Whether every value is finite, without a branch per value: `0 · x` is (±)0 for a
/// finite `x` and NaN for NaN or ±∞, and a sum of zeros is 0 while any NaN makes it NaN.
#[inline]
pub(crate) fn all_finite<T: Float, const N: usize>(values: [T; N]) -> bool {
    values.iter().fold(T::zero(), |acc, &v| acc + T::zero() * v) == T::zero()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checked<T: Float>(min: f64, max: f64, rate: f64) -> Plausibility<T> {
        Plausibility::new(PlausibilityParams {
            min: T::of(min),
            max: T::of(max),
            max_rate: T::of(rate),
        })
        .unwrap()
    }

    #[test]
    fn refuses_bad_parameters_by_name() {
        let bad = |min: f64, max: f64, rate: f64| {
            Plausibility::new(PlausibilityParams {
                min,
                max,
                max_rate: rate,
            })
            .unwrap_err()
            .field()
        };
        assert_eq!(bad(f64::NAN, 1.0, 1.0), "plausible_range");
        assert_eq!(bad(1.0, 1.0, 1.0), "plausible_range");
        assert_eq!(bad(2.0, 1.0, 1.0), "plausible_range");
        assert_eq!(bad(0.0, 1.0, 0.0), "max_rate");
        assert_eq!(bad(0.0, 1.0, f64::NAN), "max_rate");
        assert!(Plausibility::new(PlausibilityParams::<f64>::finite_only()).is_ok());
        assert!(!Plausibility::<f32>::finite_only().is_bounded());
        assert!(checked::<f64>(-1.0, 1.0, f64::INFINITY).is_bounded());
    }

    /// Each kind of fault in f32 and f64, and the widening of the rate bound.
    fn classifies<T: Float>() {
        let p = checked::<T>(-100.0, 100.0, 1000.0);
        let h = T::of(1e-3);
        let mut s = FaultState::<T>::new();
        assert_eq!(p.check(&s, T::nan(), h), Some(FaultKind::NotFinite));
        assert_eq!(p.check(&s, T::infinity(), h), Some(FaultKind::NotFinite));
        assert_eq!(p.check(&s, T::of(101.0), h), Some(FaultKind::OutOfRange));
        // Nothing accepted yet: no jump check.
        assert_eq!(p.check(&s, T::of(50.0), h), None);
        s.accept(T::of(50.0));
        // 1000 rad/s² · 1 ms = 1 rad/s allowed.
        assert_eq!(p.check(&s, T::of(50.9), h), None);
        assert_eq!(p.check(&s, T::of(51.5), h), Some(FaultKind::Jump));
        s.reject(FaultKind::Jump, h);
        // One refused sample later, 2 rad/s are allowed.
        assert_eq!(p.check(&s, T::of(51.5), h), None);
        assert_eq!((s.count, s.consecutive, s.flag()), (1, 1, T::one()));
        s.accept(T::of(51.5));
        assert_eq!((s.count, s.consecutive, s.flag()), (1, 0, T::zero()));
        assert_eq!(s.elapsed, T::zero());
        let f = Plausibility::<T>::finite_only();
        assert_eq!(f.check(&s, T::of(-1e30), h), None);
        assert_eq!(
            f.check(&s, T::neg_infinity(), h),
            Some(FaultKind::NotFinite)
        );
    }

    #[test]
    fn classifies_each_fault_in_f32_and_f64() {
        classifies::<f32>();
        classifies::<f64>();
    }

    #[test]
    fn all_finite_tells_every_non_finite_value() {
        assert!(all_finite([1.0f64, -1e308, 0.0, f64::MIN_POSITIVE]));
        assert!(all_finite::<f32, 0>([]));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(!all_finite([1.0, bad, 2.0]), "{bad}");
            assert!(!all_finite([bad as f32]), "{bad}");
        }
        // Opposite infinities do not cancel.
        assert!(!all_finite([f64::INFINITY, f64::NEG_INFINITY]));
    }

    #[test]
    fn codes_are_distinct() {
        let kinds = [
            FaultKind::NotFinite,
            FaultKind::OutOfRange,
            FaultKind::Jump,
            FaultKind::Result,
        ];
        for (i, a) in kinds.iter().enumerate() {
            for b in &kinds[i + 1..] {
                assert_ne!(a.code(), b.code());
            }
        }
    }
}
