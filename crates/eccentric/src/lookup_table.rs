//! # Lookup-table anticogging: the incumbent, as ODrive and moteus ship it
//!
//! Drive firmware cancels cogging with a table calibrated once: the torque that holds
//! (ODrive) or drives (moteus) the rotor at each angle is stored, and added to the
//! command of the speed loop at run time. Nothing adapts; what the table is worth depends
//! on how well it was calibrated, how it is read, and whether the machine still matches
//! it.
//!
//! ## The compensator
//!
//! A [`LookupTableConfig`] wraps any velocity-loop compensator `C` (the PI, in firmware)
//! and adds the table's value at the measured angle to its command:
//!
//! ```text
//! u = C[e] + t(x_r),    x_r = x + v ℓ
//! ```
//!
//! with `x`, `v` the measured angle and velocity and `ℓ` the read lead
//! ([`LookupTableParams::lead`]; 0 as firmware does). The table is added after the inner
//! compensator's output limit, as moteus adds `q_comp_A` to its limited current (ODrive
//! adds it before its torque limit; without a limit the two agree).
//!
//! ## The table
//!
//! `N` entries `t_0 … t_{N−1}` in a caller-provided buffer (`&[T]`, `[T; N]`, a `Vec`:
//! anything `AsRef<[T]>`), over one period `P` of the angle ([`LookupTableParams::period`],
//! `2π` for a table per revolution). Entry `i` belongs to the angle
//!
//! ```text
//! x_i = x_0 + i Δ,    Δ = P / N,    x_0 = offset
//! ```
//!
//! The table holds the *compensating* torque, `t(x) ≈ −d(x)` for the plant
//! `J dv/dt = u + d(x)` (the sign every calibration produces: the torque the loop needs to
//! hold or drive the rotor against the cogging).
//!
//! ## How the table is read ([`Interpolation`])
//!
//! With `u = (x_r − x_0) / Δ` (bins, unwrapped):
//!
//! * [`Interpolation::Truncate`], ODrive's read (`Controller::update`, firmware 0.5.x):
//!   `cogging_map[mod((int)(pos_estimate · 3600), 3600)]`, the position in turns,
//!   unwrapped; C's cast truncates toward zero, then a Euclidean modulo wraps it:
//!   `i = mod(trunc(u), N)`. For a non-negative angle this is the bin the angle falls in;
//!   for a negative one it is one bin later (`u ∈ (−1, 0)` reads entry 0, not `N − 1`), as
//!   the firmware does. ODrive's calibration stores at entry `i` the torque at the bin's
//!   *start* `x_i`, so this read lags the table by half a bin on average: a phase error of
//!   `k Δ / 2` at order `k` (3 % of the order-36 amplitude at `N = 3600`).
//! * [`Interpolation::Nearest`]: the entry whose angle is nearest, `i = mod(⌊u + ½⌋, N)`
//!   (error `≤ max|t′| Δ/2`, no mean lag).
//! * [`Interpolation::Linear`], moteus's read (`bldc_servo.cc`): with the angle wrapped to
//!   `w = u mod N ∈ [0, N)`, `i = min(N − 1, ⌊w⌋)`, `f = w − i` and
//!   `t = t_i + (t_{(i+1) mod N} − t_i) f` (error `≤ max|t″| Δ²/8` for a table sampled at
//!   its angles). moteus's calibration (`compensate_cogging.py`) stores the *mean* of bin
//!   `[x_i, x_{i+1})`, centred at `x_i + Δ/2`, and this read treats it as the value at
//!   `x_i`: a half-bin lead, `k Δ / 2` at order `k` (11 % of the order-36 amplitude at
//!   `N = 1024`).
//!
//! ## The hold: why a table's benefit falls with speed
//!
//! The command is held for one sample period `h` after the sample that read the table,
//! while the disturbance keeps turning with the shaft: over the hold its mean is
//! `d(x + v h/2)`, but the table was read at `x`. At order `k` the residual torque is
//! `|1 − e^{−j k v h / 2}| = 2 |sin(k v h / 4)|` of the order's amplitude: a read at `x`
//! (ℓ = 0, the firmware) can never reduce order `k` by more than `1 / (2 |sin(k v h/4)|)`
//! (about 2.6× for order 36 at 50 rad/s and 1 ms). Reading at `x + v h/2` (ℓ = `h/2`)
//! matches the mean to second order; [`LookupTableParams::latency_compensated`] sets it.
//!
//! ## Encoder zero
//!
//! `offset` is the angle, in the frame the drive measures today, of the table's entry 0.
//! A table calibrated with one encoder zero and used after a reboot without an index
//! pulse, when the zero has moved by `δ` (the measured angle reads `δ` less than at
//! calibration), is aligned again by `offset = −δ`; left at 0 it is misaligned by `δ`,
//! which at order `k` leaves `2 |sin(k δ/2)|` of the amplitude (more than the disturbance
//! itself once `k δ > π/3`).
//!
//! ## Bad measurements
//!
//! The table has no memory, but it reads the measured angle (and, with a lead, the
//! velocity): a NaN angle would read an arbitrary entry, and a glitch a wrong one. The
//! composition therefore runs the steps of [`crate::fault`] before its inner compensator:
//! a sample whose angle or velocity is not finite, or whose velocity is implausible by the
//! configured [`Plausibility`] ([`LookupTableConfig::with_plausibility`]; by default only
//! NaN and ±∞ are refused), is refused as a whole — the inner compensator is not updated,
//! the last command (inner command plus table value) is held, and
//! [`LookupTableState::fault`] counts it. A command that would not be finite (an inner
//! compensator that returned one) is not passed on either: the last command is held
//! ([`FaultKind::Result`]). The
//! next plausible sample is processed normally: the table returns to normal at once (it
//! keeps nothing), the inner compensator as its own module says.
//!
//! ## Validation
//!
//! [`LookupTable::new`] refuses an empty table, one of more than `2^24` entries (beyond
//! which `f32` cannot index every bin exactly), a non-finite entry (all named `table`),
//! a non-positive or non-finite `period`, a non-finite `offset` and a negative or
//! non-finite `lead`.

use crate::compensator::{Compensator, Signal, Trigger, VelocityInput};
use crate::fault::{FaultKind, FaultState, Plausibility, all_finite, fault_signals};
use crate::validate::{finite, non_negative, positive};
use crate::{ConfigError, Float, Mode};

/// How the table is read between its entries (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Interpolation {
    /// ODrive: the entry `mod(trunc(u), N)`, truncating toward zero as C's cast does.
    #[default]
    Truncate,
    /// The entry nearest the angle, `mod(⌊u + ½⌋, N)`.
    Nearest,
    /// moteus: linear interpolation between entry `⌊u⌋` and the next, wrapping at `N`.
    Linear,
}

/// How a table is laid out and read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LookupTableParams<T> {
    /// The angle `P` the table spans (rad); `2π` for one revolution.
    pub period: T,
    /// The measured angle `x_0` of entry 0 (rad): the encoder zero the table was
    /// calibrated at, in today's frame.
    pub offset: T,
    /// How the table is read between entries.
    pub interpolation: Interpolation,
    /// Read lead `ℓ` (s): the table is read at `x + v ℓ`. 0 as firmware does; `h/2`
    /// centres the read on the interval the command is held over.
    pub lead: T,
}

impl<T: Float> LookupTableParams<T> {
    /// A table per revolution read as the firmware reads it: period `2π`, offset 0, no
    /// lead.
    pub fn firmware(interpolation: Interpolation) -> Self {
        Self {
            period: T::TAU(),
            offset: T::zero(),
            interpolation,
            lead: T::zero(),
        }
    }

    /// The same, read half a sample period ahead (`ℓ = h/2`) to compensate the hold.
    pub fn latency_compensated(interpolation: Interpolation, sample_time: T) -> Self {
        Self {
            lead: sample_time * T::of(0.5),
            ..Self::firmware(interpolation)
        }
    }
}

/// One read of the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading<T> {
    /// The table's value (N m).
    pub value: T,
    /// The entry read ([`Interpolation::Linear`]: the left one of the pair).
    pub bin: usize,
}

/// A validated table with the way it is read. Build it with [`LookupTable::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LookupTable<B, T> {
    table: B,
    params: LookupTableParams<T>,
    /// `N / P` (bins per radian).
    bins_per_radian: T,
}

/// The largest table: `2^24` entries, the last integer `f32` holds exactly.
pub const MAX_ENTRIES: usize = 1 << 24;

impl<B: AsRef<[T]>, T: Float> LookupTable<B, T> {
    /// Validates the table and its layout (see the module docs).
    pub fn new(table: B, params: LookupTableParams<T>) -> Result<Self, ConfigError> {
        let entries = table.as_ref();
        if entries.is_empty() {
            return Err(ConfigError::OutOfRange {
                field: "table",
                reason: "must have at least one entry",
            });
        }
        if entries.len() > MAX_ENTRIES {
            return Err(ConfigError::OutOfRange {
                field: "table",
                reason: "more than 2^24 entries cannot all be indexed in f32",
            });
        }
        if entries.iter().any(|v| !v.is_finite()) {
            return Err(ConfigError::NotFinite { field: "table" });
        }
        let period = positive("period", params.period)?;
        finite("offset", params.offset)?;
        non_negative("lead", params.lead)?;
        let bins_per_radian = T::of(entries.len() as f64) / period;
        if !bins_per_radian.is_finite() {
            return Err(ConfigError::OutOfRange {
                field: "period",
                reason: "too small for the number of entries",
            });
        }
        Ok(Self {
            table,
            params,
            bins_per_radian,
        })
    }

    /// The entries.
    pub fn entries(&self) -> &[T] {
        self.table.as_ref()
    }

    /// The buffer the entries live in.
    pub fn buffer(&self) -> &B {
        &self.table
    }

    /// The layout.
    pub fn params(&self) -> &LookupTableParams<T> {
        &self.params
    }

    /// The number of entries `N`.
    pub fn len(&self) -> usize {
        self.entries().len()
    }

    /// Always false: a validated table has at least one entry.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The angle `x_i` of entry `i` (rad), in the measured frame.
    pub fn angle(&self, i: usize) -> T {
        self.params.offset + T::of(i as f64) / self.bins_per_radian
    }

    /// The table read at the measured angle `position` (rad) while turning at `velocity`
    /// (rad/s): at `position + velocity · lead`.
    pub fn read(&self, position: T, velocity: T) -> Reading<T> {
        self.read_at(position + velocity * self.params.lead)
    }

    /// The table read at the angle `x` (rad), without lead.
    pub fn read_at(&self, x: T) -> Reading<T> {
        let entries = self.entries();
        let u = (x - self.params.offset) * self.bins_per_radian;
        match self.params.interpolation {
            Interpolation::Truncate => {
                // C's cast: toward zero.
                let bin = self.wrap(u.to_i64());
                Reading {
                    value: entries[bin],
                    bin,
                }
            }
            Interpolation::Nearest => {
                let bin = self.wrap(floor(u + T::of(0.5)));
                Reading {
                    value: entries[bin],
                    bin,
                }
            }
            Interpolation::Linear => {
                let i = floor(u);
                let left = self.wrap(i);
                let right = if left + 1 == entries.len() {
                    0
                } else {
                    left + 1
                };
                // In [0, 1) but for rounding of a large unwrapped angle (in f32); moteus's
                // wrapped fraction is in [0, 1) by construction, so clamp rather than
                // extrapolate.
                let f = match i {
                    Some(i) => (u - T::of(i as f64)).max(T::zero()).min(T::one()),
                    None => T::zero(),
                };
                let (a, b) = (entries[left], entries[right]);
                Reading {
                    value: a + (b - a) * f,
                    bin: left,
                }
            }
        }
    }

    /// The entry of bin number `k` (any sign): the Euclidean `k mod N`; an angle too large
    /// for an `i64` of bins (never a finite angle of a real shaft) reads entry 0.
    fn wrap(&self, k: Option<i64>) -> usize {
        match k {
            // `rem_euclid` is in [0, N) and N ≤ 2^24 fits every integer type here.
            Some(k) => k.rem_euclid(self.len() as i64) as usize,
            None => 0,
        }
    }
}

/// `⌊u⌋` as an integer, `None` where it does not fit an `i64` (or `u` is not finite).
fn floor<T: Float>(u: T) -> Option<i64> {
    let t = u.to_i64()?;
    Some(if T::of(t as f64) > u { t - 1 } else { t })
}

/// A velocity-loop compensator with a lookup table added to its command. Build it with
/// [`LookupTableConfig::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LookupTableConfig<C, B, T> {
    inner: C,
    table: LookupTable<B, T>,
    plausibility: Plausibility<T>,
}

/// The state: the inner compensator's, and the last read for telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LookupTableState<S, T> {
    /// The inner compensator's state.
    pub inner: S,
    /// The table's value added to the last command (N m).
    pub table_value: T,
    /// The entry read at the last sample.
    pub bin: usize,
    /// The last command returned, held when a sample is refused (N m).
    pub last_command: T,
    /// Samples refused by the composition (see [`crate::fault`]); the inner compensator
    /// keeps its own record.
    pub fault: FaultState<T>,
}

impl<S, T: Float> LookupTableState<S, T> {
    /// The state around the inner compensator's initial state.
    pub fn new(inner: S) -> Self {
        Self {
            inner,
            table_value: T::zero(),
            bin: 0,
            last_command: T::zero(),
            fault: FaultState::new(),
        }
    }
}

/// The composition's fault record, named apart from the inner compensator's.
pub const TABLE_FAULT_SIGNALS: [Signal; 2] = fault_signals("table_fault", "table_faults");

/// The table's telemetry, reported before the inner compensator's.
pub const LOOKUP_TABLE_SIGNALS: [Signal; 4] = [
    Signal::new(
        "table_value",
        "N m",
        "table value t(x) added to the command",
    ),
    Signal::new("table_bin", "-", "table entry read"),
    TABLE_FAULT_SIGNALS[0],
    TABLE_FAULT_SIGNALS[1],
];

impl<C, B, T> LookupTableConfig<C, B, T>
where
    T: Float,
    B: AsRef<[T]>,
    C: Compensator<T, Input = VelocityInput<T>>,
{
    /// Adds a validated table to an inner compensator.
    pub fn new(inner: C, table: LookupTable<B, T>) -> Self {
        Self {
            inner,
            table,
            plausibility: Plausibility::finite_only(),
        }
    }

    /// This composition with the measured velocity checked by `plausibility` (range in
    /// rad/s, rate in rad/s²; see [`crate::fault`]) before the inner compensator runs. A
    /// rate bound needs the time between samples: it is refused (field `max_rate`) over an
    /// inner compensator triggered by angle.
    pub fn with_plausibility(self, plausibility: Plausibility<T>) -> Result<Self, ConfigError> {
        if plausibility.params().max_rate < T::infinity()
            && !matches!(self.inner.trigger(), Trigger::Period(_))
        {
            return Err(ConfigError::OutOfRange {
                field: "max_rate",
                reason: "a rate bound needs an inner compensator sampled in time",
            });
        }
        Ok(Self {
            plausibility,
            ..self
        })
    }

    /// The plausibility check of the measured velocity.
    pub fn plausibility(&self) -> &Plausibility<T> {
        &self.plausibility
    }

    /// The inner compensator.
    pub fn inner(&self) -> &C {
        &self.inner
    }

    /// The table.
    pub fn table(&self) -> &LookupTable<B, T> {
        &self.table
    }
}

impl<C, B, T> Compensator<T> for LookupTableConfig<C, B, T>
where
    T: Float,
    B: AsRef<[T]>,
    C: Compensator<T, Input = VelocityInput<T>>,
{
    type Input = VelocityInput<T>;
    type State = LookupTableState<C::State, T>;

    fn update(&self, state: &mut Self::State, input: VelocityInput<T>) -> T {
        let m = input.measurement;
        // Time since the last sample, for the rate check (only over a periodic inner
        // compensator, see `with_plausibility`).
        let h = match self.inner.trigger() {
            Trigger::Period(h) => h,
            Trigger::Angle(_) => T::zero(),
        };
        let refused = if !all_finite([m.position]) {
            Some(FaultKind::NotFinite)
        } else {
            self.plausibility.check(&state.fault, m.velocity, h)
        };
        if let Some(kind) = refused {
            state.fault.reject(kind, h);
            return state.last_command;
        }
        // The entries are finite, so only an inner compensator without its own check can
        // make the sum non-finite; its state is its own business, the command is held.
        let u = self.inner.update(&mut state.inner, input);
        let r = self.table.read(m.position, m.velocity);
        let command = u + r.value;
        if !command.is_finite() {
            state.fault.reject(FaultKind::Result, h);
            return state.last_command;
        }
        state.table_value = r.value;
        state.bin = r.bin;
        state.last_command = command;
        state.fault.accept(m.velocity);
        command
    }

    fn trigger(&self) -> Trigger<T> {
        self.inner.trigger()
    }

    fn set_mode(&self, state: &mut Self::State, mode: Mode) {
        self.inner.set_mode(&mut state.inner, mode);
    }

    fn telemetry(&self, state: &Self::State, sink: &mut dyn FnMut(&Signal, T)) {
        sink(&LOOKUP_TABLE_SIGNALS[0], state.table_value);
        sink(&LOOKUP_TABLE_SIGNALS[1], T::of(state.bin as f64));
        sink(&LOOKUP_TABLE_SIGNALS[2], state.fault.flag());
        sink(&LOOKUP_TABLE_SIGNALS[3], state.fault.count_value());
        self.inner.telemetry(&state.inner, sink);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Split;
    use crate::pi::{PiConfig, PiParams, PiState};
    use crate::testing;
    use crate::{Measurement, Setpoint};
    use core::f64::consts::TAU;
    use proptest::prelude::*;
    use std::vec::Vec;

    const J: f64 = 0.0022;
    const H: f64 = 1e-3;

    fn pi<T: Float>() -> PiConfig<T> {
        PiConfig::new(PiParams {
            kp: T::of(50.0 * J),
            ki: T::of(400.0 * J),
            inertia: T::of(J),
            sample_time: T::of(H),
            output_limit: T::infinity(),
        })
        .unwrap()
    }

    /// A three-order cogging torque `d(x)` (N m) and the table sampling `−d` at its angles.
    fn cogging(x: f64) -> f64 {
        0.02 * (12.0 * x + 0.3).cos()
            + 0.01 * (18.0 * x - 1.1).cos()
            + 0.005 * (36.0 * x + 2.0).cos()
    }

    fn sampled<T: Float>(n: usize) -> Vec<T> {
        (0..n)
            .map(|i| T::of(-cogging(i as f64 * TAU / n as f64)))
            .collect()
    }

    fn table<T: Float>(n: usize, interpolation: Interpolation) -> LookupTable<Vec<T>, T> {
        LookupTable::new(sampled(n), LookupTableParams::firmware(interpolation)).unwrap()
    }

    fn input<T: Float>(x: f64, v: f64, vd: f64) -> VelocityInput<T> {
        VelocityInput {
            setpoint: Setpoint {
                velocity: T::of(vd),
                acceleration: T::zero(),
            },
            measurement: Measurement {
                position: T::of(x),
                velocity: T::of(v),
            },
        }
    }

    #[test]
    fn refuses_bad_tables_and_layouts_by_name() {
        let p = LookupTableParams::<f64>::firmware(Interpolation::Linear);
        let empty: [f64; 0] = [];
        assert_eq!(LookupTable::new(empty, p).unwrap_err().field(), "table");
        assert_eq!(
            LookupTable::new([0.0, f64::NAN], p).unwrap_err().field(),
            "table"
        );
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let q = LookupTableParams { period: bad, ..p };
            assert_eq!(LookupTable::new([0.0], q).unwrap_err().field(), "period");
        }
        for bad in [f64::NAN, f64::INFINITY] {
            let q = LookupTableParams { offset: bad, ..p };
            assert_eq!(LookupTable::new([0.0], q).unwrap_err().field(), "offset");
        }
        for bad in [-1e-3, f64::NAN] {
            let q = LookupTableParams { lead: bad, ..p };
            assert_eq!(LookupTable::new([0.0], q).unwrap_err().field(), "lead");
        }
        let q = LookupTableParams {
            period: 1e-320,
            ..p
        };
        assert_eq!(LookupTable::new([0.0; 8], q).unwrap_err().field(), "period");
    }

    /// ODrive's read, case by case, against its C expression
    /// `mod((int)(pos · 3600), 3600)` with the position in turns.
    #[test]
    fn truncate_reads_as_odrive_does() {
        let n = 3600;
        let entries: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let t = LookupTable::new(
            entries,
            LookupTableParams::firmware(Interpolation::Truncate),
        )
        .unwrap();
        let odrive = |turns: f64| {
            let c_int = (turns * 3600.0) as i64; // truncation toward zero, as C's cast
            c_int.rem_euclid(3600) as usize
        };
        for turns in [
            0.0,
            0.4 / 3600.0,
            0.99 / 3600.0,
            1.0 / 3600.0,
            0.5,
            0.9999,
            1.0,
            3.25,
            -0.3 / 3600.0,
            -1.3 / 3600.0,
            -0.5,
            -7.1234,
        ] {
            let r = t.read_at(turns * TAU);
            assert_eq!(r.bin, odrive(turns), "{turns} turns");
            assert_eq!(r.value, odrive(turns) as f64);
        }
        // The asymmetry the cast makes: just below zero reads entry 0, not N − 1.
        assert_eq!(t.read_at(-1e-6).bin, 0);
        assert_eq!(t.read_at(-TAU * 1.5 / 3600.0).bin, 3599);
    }

    #[test]
    fn nearest_reads_the_closest_entry() {
        let t = LookupTable::new(
            [10.0, 11.0, 12.0, 13.0],
            LookupTableParams::firmware(Interpolation::Nearest),
        )
        .unwrap();
        let q = TAU / 4.0;
        assert_eq!(t.read_at(0.49 * q).bin, 0);
        assert_eq!(t.read_at(0.51 * q).bin, 1);
        assert_eq!(t.read_at(3.6 * q).bin, 0); // wraps
        assert_eq!(t.read_at(-0.4 * q).bin, 0);
        assert_eq!(t.read_at(-0.6 * q).value, 13.0);
    }

    /// moteus's read, against its C++ lambda in `bldc_servo.cc` (position as a fraction of
    /// a revolution in [0, 1)).
    #[test]
    fn linear_reads_as_moteus_does() {
        let entries: Vec<f64> = (0..1024).map(|i| ((i * 37) % 101) as f64 - 50.0).collect();
        let t = LookupTable::new(
            entries.clone(),
            LookupTableParams::firmware(Interpolation::Linear),
        )
        .unwrap();
        let moteus = |p: f64| {
            let size = entries.len();
            let left = (size - 1).min((size as f64 * p) as usize);
            let right = (left + 1) % size;
            let frac = (p - left as f64 / size as f64) * size as f64;
            (entries[right] - entries[left]) * frac + entries[left]
        };
        for p in [0.0, 0.25, 0.5 / 1024.0, 0.3141, 1023.5 / 1024.0, 0.999_999] {
            let r = t.read_at(p * TAU);
            assert!(
                (r.value - moteus(p)).abs() < 1e-9,
                "{p}: {} vs {}",
                r.value,
                moteus(p)
            );
            // Unwrapped angles read the same as their fraction.
            let r2 = t.read_at(p * TAU + 5.0 * TAU);
            assert!((r2.value - r.value).abs() < 1e-8);
            let r3 = t.read_at(p * TAU - 3.0 * TAU);
            assert!((r3.value - r.value).abs() < 1e-8);
        }
        // At the entries' own angles it returns the entries.
        for i in [0, 1, 511, 1023] {
            assert!((t.read_at(t.angle(i)).value - entries[i]).abs() < 1e-9);
        }
    }

    /// Against theory: on a table sampled from a smooth function the truncating and
    /// nearest reads converge at first order in the bin width, the linear read at second
    /// order (error bounds `max|f′|Δ`, `max|f′|Δ/2`, `max|f″|Δ²/8`).
    #[test]
    fn read_errors_converge_at_the_orders_theory_gives() {
        let worst = |n: usize, interpolation: Interpolation| {
            let t = table::<f64>(n, interpolation);
            (0..20_000)
                .map(|k| {
                    let x = k as f64 * TAU / 20_000.0 + 1e-7;
                    (t.read_at(x).value + cogging(x)).abs()
                })
                .fold(0.0, f64::max)
        };
        // max|d′| ≤ 0.02·12 + 0.01·18 + 0.005·36 = 0.6, max|d″| ≤ 2.88 + 3.24 + 6.48.
        let (d1, d2) = (0.6, 12.6);
        for n in [512, 1024, 2048] {
            let dx = TAU / n as f64;
            assert!(worst(n, Interpolation::Truncate) <= d1 * dx);
            assert!(worst(n, Interpolation::Nearest) <= d1 * dx / 2.0);
            assert!(worst(n, Interpolation::Linear) <= d2 * dx * dx / 8.0);
        }
        let ratio = |i| worst(1024, i) / worst(2048, i);
        assert!((1.8..2.2).contains(&ratio(Interpolation::Truncate)));
        assert!((1.8..2.2).contains(&ratio(Interpolation::Nearest)));
        assert!((3.6..4.4).contains(&ratio(Interpolation::Linear)));
    }

    #[test]
    fn offset_and_lead_shift_the_read() {
        let base = table::<f64>(360, Interpolation::Linear);
        let shifted = LookupTable::new(
            sampled::<f64>(360),
            LookupTableParams {
                offset: 0.37,
                lead: 2e-3,
                ..LookupTableParams::firmware(Interpolation::Linear)
            },
        )
        .unwrap();
        for x in [0.0, 1.0, -2.5, 40.0] {
            let v = 25.0;
            let a = shifted.read(x, v).value;
            let b = base.read_at(x + v * 2e-3 - 0.37).value;
            assert!((a - b).abs() < 1e-12, "{a} {b}");
        }
        assert!((shifted.angle(0) - 0.37).abs() < 1e-15);
        assert!((shifted.angle(90) - (0.37 + TAU / 4.0)).abs() < 1e-12);
        let lc = LookupTableParams::<f64>::latency_compensated(Interpolation::Linear, H);
        assert_eq!(lc.lead, H / 2.0);
    }

    /// The command is the inner compensator's plus the table's, exactly; the state and
    /// the telemetry say what was added.
    #[test]
    fn adds_the_table_to_the_inner_command() {
        let c = LookupTableConfig::new(pi::<f64>(), table::<f64>(1024, Interpolation::Linear));
        let mut s = LookupTableState::new(PiState::default());
        let mut plain = PiState::default();
        for k in 0..50 {
            let x = 0.013 * k as f64;
            let i = input::<f64>(x, 13.0 + 0.1 * k as f64, 13.0);
            let u = c.update(&mut s, i);
            let u_pi = Compensator::update(&pi::<f64>(), &mut plain, i);
            let t = c.table().read(x, 13.0 + 0.1 * k as f64);
            assert_eq!(u, u_pi + t.value);
            assert_eq!((s.table_value, s.bin), (t.value, t.bin));
        }
        let signals = testing::telemetry(&c, &s);
        let names: Vec<&str> = signals.iter().map(|(s, _)| s.name).collect();
        assert_eq!(
            names,
            [
                "table_value",
                "table_bin",
                "table_fault",
                "table_faults",
                "integral",
                "saturated",
                "fault",
                "faults"
            ]
        );
        assert_eq!(signals[0].1, s.table_value);
        assert_eq!(signals[1].1, s.bin as f64);
        assert_eq!(signals[4].1, s.inner.integral);
        assert_eq!(c.trigger(), Trigger::Period(H));
    }

    /// Closed loop on the exactly sampled rigid rotor at a constant speed, the cogging
    /// integrated exactly over each hold: the firmware read leaves the hold's lag, the
    /// latency-compensated read removes it to second order.
    #[test]
    fn latency_compensation_removes_the_hold_lag_in_closed_loop() {
        // `None`: the PI alone.
        let rms = |params: Option<LookupTableParams<f64>>, v0: f64| {
            let t = LookupTable::new(
                sampled::<f64>(3600),
                params.unwrap_or(LookupTableParams::firmware(Interpolation::Nearest)),
            )
            .unwrap();
            let c = LookupTableConfig::new(pi::<f64>(), t);
            let mut s = LookupTableState::new(PiState::default());
            let mut plain = PiState::default();
            let (mut x, mut v) = (0.0, v0);
            let (mut sum, mut m) = (0.0, 0);
            let fine = 50;
            for k in 0..6000 {
                let u = match params {
                    Some(_) => c.update(&mut s, input(x, v, v0)),
                    None => Compensator::update(&pi::<f64>(), &mut plain, input(x, v, v0)),
                };
                for _ in 0..fine {
                    let dt = H / fine as f64;
                    let a = (u + cogging(x)) / J;
                    x += v * dt + 0.5 * a * dt * dt;
                    v += a * dt;
                }
                if k >= 3000 {
                    sum += (v - v0).powi(2);
                    m += 1;
                }
            }
            (sum / m as f64).sqrt()
        };
        let v0 = 50.0;
        let none = rms(None, v0);
        let firmware = rms(
            Some(LookupTableParams::firmware(Interpolation::Nearest)),
            v0,
        );
        let lead = rms(
            Some(LookupTableParams::latency_compensated(
                Interpolation::Nearest,
                H,
            )),
            v0,
        );
        assert!(firmware < none, "{firmware} {none}");
        assert!(lead < firmware / 5.0, "lead {lead}, firmware {firmware}");
    }

    fn f32_gap<T: Float>() -> f64 {
        let reference =
            LookupTableConfig::new(pi::<f64>(), table::<f64>(1024, Interpolation::Linear));
        let candidate = LookupTableConfig::new(pi::<T>(), table::<T>(1024, Interpolation::Linear));
        let rs = LookupTableState::new(PiState::default());
        let cs = LookupTableState::new(PiState::default());
        testing::precision_gap_of(
            &mut Split::new(reference, rs),
            &mut Split::new(candidate, cs),
            3000,
            |k| {
                let t = k as f64 * H;
                input(3.0 * t + 0.2 * t * t, 3.0 + 0.4 * t, 3.0 + 0.4 * t + 0.01)
            },
        )
    }

    #[test]
    fn f32_and_f64_agree() {
        assert_eq!(f32_gap::<f64>(), 0.0);
        assert!(f32_gap::<f32>() < 1e-4, "{}", f32_gap::<f32>());
    }

    #[test]
    fn reads_from_arrays_and_slices() {
        let array = [1.0f32, 2.0, 3.0];
        let from_array =
            LookupTable::new(array, LookupTableParams::firmware(Interpolation::Truncate)).unwrap();
        let from_slice = LookupTable::new(
            &array[..],
            LookupTableParams::firmware(Interpolation::Truncate),
        )
        .unwrap();
        assert_eq!(from_array.read_at(2.5).value, from_slice.read_at(2.5).value);
        assert_eq!(from_array.len(), 3);
        assert!(!from_array.is_empty());
    }

    proptest! {
        /// Never a non-finite command, a bin in range, for any finite inputs.
        #[test]
        fn finite_command_for_finite_inputs(
            n in 1usize..5000,
            which in 0usize..3,
            offset in -1e3f64..1e3,
            lead in 0.0f64..1e-2,
            samples in proptest::collection::vec(
                (-1e7f64..1e7, -1e4f64..1e4, -1e4f64..1e4), 1..100),
        ) {
            let interpolation = [Interpolation::Truncate, Interpolation::Nearest, Interpolation::Linear][which];
            let entries: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
            let t = LookupTable::new(entries, LookupTableParams {
                period: core::f32::consts::TAU, offset: offset as f32, interpolation, lead: lead as f32,
            }).unwrap();
            let c = LookupTableConfig::new(pi::<f32>(), t);
            let mut s = LookupTableState::new(PiState::default());
            for (x, v, vd) in samples {
                let u = c.update(&mut s, input(x, v, vd));
                prop_assert!(u.is_finite());
                prop_assert!(s.bin < n);
                prop_assert!(s.table_value.abs() <= 1.0);
            }
        }
    }

    /// The composition of the robustness tests on the AEC paper's rigid plant
    /// (`d = 0.1 cos(0.2 x)`): a PI and a 360-entry table of `−d` over its period `10π`,
    /// with the robust speed check on both, or with the defaults.
    fn robust<T: Float>(checked: bool) -> LookupTableConfig<PiConfig<T>, Vec<T>, T> {
        let period = 10.0 * core::f64::consts::PI;
        let entries = (0..360)
            .map(|i| T::of(-0.1 * (0.2 * i as f64 * period / 360.0).cos()))
            .collect();
        let t = LookupTable::new(
            entries,
            LookupTableParams {
                period: T::of(period),
                ..LookupTableParams::firmware(Interpolation::Linear)
            },
        )
        .unwrap();
        if checked {
            let pi = pi::<T>().with_plausibility(testing::robust_speed_check());
            LookupTableConfig::new(pi, t)
                .with_plausibility(testing::robust_speed_check())
                .unwrap()
        } else {
            LookupTableConfig::new(pi::<T>(), t)
        }
    }

    /// Closed loop through [`testing::fault_recovery`], the corruption applied to the
    /// measured velocity, to the angle, or to both.
    fn recovery<T: Float>(
        checked: bool,
        target: usize,
        first: usize,
        faults: &[testing::Corruption],
    ) -> testing::Recovery {
        testing::rigid_motion_recovery(
            &robust::<T>(checked),
            LookupTableState::new(PiState::default()),
            target,
            first,
            faults,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// Any reading of the angle and the velocity, f32 and f64, default and robust:
        /// every command is finite (a NaN angle used to read an arbitrary entry, a NaN
        /// velocity with a lead the same).
        #[test]
        fn every_command_is_finite(
            (first, faults) in testing::burst(500..1500, 80, testing::anything()),
            target in 0usize..3,
        ) {
            for checked in [false, true] {
                for r in [
                    recovery::<f64>(checked, target, first, &faults),
                    recovery::<f32>(checked, target, first, &faults),
                ] {
                    prop_assert!(r.finite, "{checked}: {r:?}");
                }
            }
        }

        /// Faults the check tells and errors it cannot, on the velocity: back within 1 %
        /// of the fault-free command within 0.3 s (the PI's own bound), f32 and f64.
        #[test]
        fn recovers_from_any_fault_burst(
            (first, faults) in testing::burst(
                1000..2000, 20, testing::recoverable(6.3, 100.0, 0.25)),
        ) {
            for r in [
                recovery::<f64>(true, 0, first, &faults),
                recovery::<f32>(true, 0, first, &faults),
            ] {
                prop_assert!(r.finite && r.recovery <= 300, "{r:?}");
            }
        }

        /// A burst of non-finite angles: refused, held, and the run returns to the
        /// fault-free one.
        #[test]
        fn recovers_from_non_finite_angles(
            (first, faults) in testing::burst(1000..2000, 20, prop_oneof![
                Just(testing::Corruption::Nan),
                any::<bool>().prop_map(testing::Corruption::Infinite),
            ]),
        ) {
            for r in [
                recovery::<f64>(true, 1, first, &faults),
                recovery::<f32>(true, 1, first, &faults),
            ] {
                prop_assert!(r.finite && r.recovery <= 300, "{r:?}");
            }
        }
    }

    /// One NaN angle and one NaN velocity: the whole composition holds its command, the
    /// inner PI is not updated, the record counts both, and the next sample is normal.
    #[test]
    fn a_non_finite_angle_or_velocity_is_refused_and_the_command_held() {
        for lead in [0.0, H / 2.0] {
            let t = LookupTable::new(
                sampled::<f64>(1024),
                LookupTableParams {
                    lead,
                    ..LookupTableParams::firmware(Interpolation::Linear)
                },
            )
            .unwrap();
            let c = LookupTableConfig::new(pi::<f64>(), t);
            let mut s = LookupTableState::new(PiState::default());
            let u1 = c.update(&mut s, input(0.3, 10.0, 10.5));
            let before = s;
            assert_eq!(c.update(&mut s, input(f64::NAN, 10.0, 10.5)), u1);
            assert_eq!(c.update(&mut s, input(0.31, f64::INFINITY, 10.5)), u1);
            assert_eq!((s.inner, s.table_value), (before.inner, before.table_value));
            assert_eq!((s.fault.count, s.fault.active), (2, true));
            assert_eq!(s.fault.last_kind, Some(FaultKind::NotFinite));
            let u = c.update(&mut s, input(0.32, 10.0, 10.5));
            assert!(u.is_finite() && u != u1 && !s.fault.active);
        }
    }

    /// A rate bound needs a time between samples.
    #[test]
    fn a_rate_bound_over_an_angle_triggered_inner_is_refused() {
        #[derive(Debug, Clone, Copy)]
        struct ByAngle;
        impl Compensator<f64> for ByAngle {
            type Input = VelocityInput<f64>;
            type State = ();
            fn update(&self, _: &mut (), _: VelocityInput<f64>) -> f64 {
                0.0
            }
            fn trigger(&self) -> Trigger<f64> {
                Trigger::Angle(0.1)
            }
            fn telemetry(&self, _: &(), _: &mut dyn FnMut(&Signal, f64)) {}
        }
        let c = LookupTableConfig::new(ByAngle, table::<f64>(16, Interpolation::Nearest));
        let e = c
            .clone()
            .with_plausibility(testing::robust_speed_check())
            .unwrap_err();
        assert_eq!(e.field(), "max_rate");
        let range =
            crate::fault::Plausibility::new(crate::fault::PlausibilityParams::range(-100.0, 100.0))
                .unwrap();
        assert!(c.with_plausibility(range).is_ok());
    }
}
