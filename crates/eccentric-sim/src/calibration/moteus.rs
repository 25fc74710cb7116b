//! # moteus's cogging calibration, simulated as `compensate_cogging.py` runs it
//!
//! From mjbots' `utils/compensate_cogging.py`, `utils/histogram.py` and the firmware's
//! histogram (`fw/board_debug.cc`) and table read (`fw/bldc_servo.cc`):
//!
//! 1. Wait 3 s ("Ensure the motor can move freely"), power stage off.
//! 2. For the velocity `−speed`, then `+speed` (`speed = --speed / motor.poles` rev/s,
//!    `--speed 2`): command it in position mode with an acceleration limit of 4 rev/s²
//!    (`d pos nan v nan a4`), wait 2 s, then capture `--split-count` (8) histograms, the
//!    split `i` covering the positions `[i/8, (i+1)/8]` of a revolution, each for
//!    `int(--average-count / speed)` seconds (`--average-count 1`); then `d stop` (power
//!    stage off) and wait 2 s.
//! 3. A histogram is polled every millisecond (`PollMillisecond`): the first poll only
//!    clears it; afterwards the q current (here the command, the torque constant taken
//!    as 1) is summed into bin `clamp(int((x − m)/(M − m) · 128), 0, 127)` when the
//!    position `x ∈ [m, M]`, and `hend` divides by the counts (a bin never visited is
//!    NaN, and the script stops with "Compensation failed").
//! 4. The 8 × 128 = 1024 forward and reverse bin means are averaged,
//!    `avg_i = (fwd_i + rev_i)/2`; `scale = max(|max avg|, |min avg|)/127` and
//!    `cogging_dq_comp_i = int(avg_i/scale)` (truncation toward zero), stored as `int8`
//!    with the `float` scale.
//! 5. The firmware reads `table[i] · scale` by linear interpolation from the bin's start
//!    ([`Interpolation::Linear`]).
//!
//! The velocity loop: moteus runs a position PID (`kp e_x + kd e_v + ∫ki e_x`) tracking
//! the integrated velocity at its PWM rate. A speed PI `k_P e_v + k_I ∫e_v` is the same law
//! with `kd = k_P`, `kp = k_I`, `ki = 0`; the procedure here runs the scenario's own speed
//! controller at its own period, which is the loop the table will be used with. What
//! this loop does to the measurement is the procedure's main error: at a constant speed
//! the command answers the cogging through the loop's response `R(ω) = −C P_τ`
//! ([`eccentric::harmonic_afc::LoopModel::command_response`]), which is not `−1` at
//! `ω = k v`; backward the response is the conjugate, so the forward/reverse mean keeps
//! `−Re R(k|v|)` of each order's amplitude, and loses the phase. The half-bin read of
//! the bin means adds `k Δ/2`.

use super::{Calibration, CalibrationError, Rotor, lookup_table, table_error};
use crate::ode::Integrator;
use crate::plant::Plant;
use crate::sensor::{Sensor, SensorConfig};
use eccentric::lookup_table::Interpolation;
use eccentric::{Compensator, Measurement, Setpoint, Trigger, VelocityInput};
use std::f64::consts::TAU;

/// The table size of the firmware (`motor.cogging_dq_comp`).
pub const TABLE_SIZE: usize = 1024;
/// Bins of one firmware histogram (`kHistogramBinCount`).
pub const HISTOGRAM_BINS: usize = 128;

/// The procedure's settings, with the script's defaults from [`MoteusCalibration::script`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoteusCalibration {
    /// `motor.poles`: the number of magnet poles (14 on the mj5208).
    pub poles: u32,
    /// `--speed`: 2 (divided by `poles`: rev/s).
    pub speed: f64,
    /// `--average-count`: 1 (revolutions per split).
    pub average_count: u32,
    /// `--split-count`: 8 (times 128 bins must make 1024).
    pub split_count: u32,
    /// The acceleration limit of the velocity command (rev/s²): 4.
    pub accel_limit: f64,
    /// Wait before starting (s): 3.
    pub initial_wait: f64,
    /// Wait after each velocity command (s): 2.
    pub settle: f64,
    /// Wait after each stop (s): 2.
    pub stop_wait: f64,
    /// The histogram's polling period (s): 1 ms.
    pub poll_period: f64,
    /// RK4 steps of the plant per control tick.
    pub substeps: u32,
}

impl MoteusCalibration {
    /// `compensate_cogging.py`'s defaults for a motor with `poles` poles.
    pub fn script(poles: u32) -> Self {
        Self {
            poles,
            speed: 2.0,
            average_count: 1,
            split_count: 8,
            accel_limit: 4.0,
            initial_wait: 3.0,
            settle: 2.0,
            stop_wait: 2.0,
            poll_period: 1e-3,
            substeps: 10,
        }
    }

    /// The calibration speed (rev/s): `speed / poles`.
    pub fn speed_rev_s(&self) -> f64 {
        self.speed / f64::from(self.poles)
    }

    /// One split's capture (s): Python's `int(average_count / speed)`.
    pub fn sample_time(&self) -> f64 {
        (f64::from(self.average_count) / self.speed_rev_s()).trunc()
    }

    /// The whole procedure's duration (s), from its schedule.
    pub fn duration(&self) -> f64 {
        self.initial_wait
            + 2.0
                * (self.settle + f64::from(self.split_count) * self.sample_time() + self.stop_wait)
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), CalibrationError> {
        let bad = |field: &'static str, reason: &str| {
            Err(CalibrationError::Invalid {
                field,
                reason: reason.into(),
            })
        };
        if self.poles == 0 {
            return bad("poles", "must be at least 1");
        }
        if self.average_count == 0 {
            return bad("average_count", "must be at least 1");
        }
        if self.split_count == 0 || self.split_count as usize * HISTOGRAM_BINS != TABLE_SIZE {
            return bad(
                "split_count",
                "split_count × 128 histogram bins must make the firmware's 1024 entries (8)",
            );
        }
        for (field, v) in [
            ("speed", self.speed),
            ("accel_limit", self.accel_limit),
            ("poll_period", self.poll_period),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, "must be a positive finite number");
            }
        }
        for (field, v) in [
            ("initial_wait", self.initial_wait),
            ("settle", self.settle),
            ("stop_wait", self.stop_wait),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, "must be a finite number, not negative");
            }
        }
        if self.substeps == 0 {
            return bad("substeps", "must be at least 1");
        }
        Ok(())
    }
}

/// What the procedure produced besides the table.
#[derive(Debug, Clone, PartialEq)]
pub struct MoteusRun {
    /// The table, its read, duration and error.
    pub calibration: Calibration,
    /// `motor.cogging_dq_comp`.
    pub codes: Vec<i8>,
    /// `motor.cogging_dq_scale` (N m per code), as the firmware's `float` holds it.
    pub scale: f64,
    /// The forward run's 1024 bin means (N m).
    pub forward: Vec<f64>,
    /// The reverse run's 1024 bin means (N m).
    pub reverse: Vec<f64>,
}

impl MoteusRun {
    /// The table as moteus persists it: the `conf set` lines of the codes and the scale
    /// ([`crate::table_format::moteus_cfg`]); read back, it gives `code · scale` at
    /// `2π i/1024`, the table this run reads.
    pub fn cfg(&self) -> String {
        crate::table_format::moteus_cfg(self.scale, &self.codes)
    }
}

/// The table the firmware stores from the bin means: int8 codes and the scale, and the
/// values it reads, `code · scale` in `float`.
pub fn quantize(average: &[f64]) -> Result<(Vec<i8>, f64, Vec<f64>), CalibrationError> {
    let peak = average.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let scale = peak / 127.0;
    if !(scale.is_finite() && scale > 0.0) {
        return Err(CalibrationError::Failed(
            "no cogging was measured: every bin mean is zero (the script divides by a zero scale)"
                .into(),
        ));
    }
    // Python's int() truncates toward zero; |avg/scale| ≤ 127 so the cast is exact.
    let codes: Vec<i8> = average.iter().map(|v| (v / scale).trunc() as i8).collect();
    let scale32 = scale as f32;
    let values = codes
        .iter()
        .map(|&c| f64::from(f32::from(c) * scale32))
        .collect();
    Ok((codes, f64::from(scale32), values))
}

/// The state of one histogram (`board_debug.cc`).
struct Histogram {
    min: f64,
    max: f64,
    sums: [f64; HISTOGRAM_BINS],
    counts: [u16; HISTOGRAM_BINS],
    polls: u32,
}

impl Histogram {
    fn new(min: f64, max: f64) -> Self {
        Self {
            min,
            max,
            sums: [0.0; HISTOGRAM_BINS],
            counts: [0; HISTOGRAM_BINS],
            polls: 0,
        }
    }

    /// One millisecond poll with the position `x` (fraction of a revolution, in [0, 1))
    /// and the q current `y`.
    fn poll(&mut self, x: f64, y: f64) {
        if self.polls > 0 && x >= self.min && x <= self.max {
            let scaled = (x - self.min) / (self.max - self.min);
            let i = ((scaled * HISTOGRAM_BINS as f64) as i64).clamp(0, HISTOGRAM_BINS as i64 - 1)
                as usize;
            if self.counts[i] != u16::MAX {
                self.sums[i] += y;
                self.counts[i] += 1;
            }
        }
        self.polls += 1;
    }

    /// `hend`: the bin means (NaN where a bin saw nothing, as `0/0` in the firmware).
    fn means(&self) -> impl Iterator<Item = f64> + '_ {
        self.sums
            .iter()
            .zip(&self.counts)
            .map(|(s, &c)| if c == 0 { f64::NAN } else { s / f64::from(c) })
    }
}

/// Runs moteus's calibration on `plant` (a rotor, from its initial state at `t = 0`) under
/// the speed `controller` (restarted from `initial` at each velocity command), measured by
/// `sensor`, and compares the table with the true `disturbance(x)` at `orders`.
pub fn calibrate<C>(
    plant: &dyn Plant,
    controller: &C,
    initial: C::State,
    sensor: SensorConfig,
    settings: &MoteusCalibration,
    disturbance: &dyn Fn(f64) -> f64,
    orders: &[u32],
) -> Result<MoteusRun, CalibrationError>
where
    C: Compensator<f64, Input = VelocityInput<f64>>,
    C::State: Clone,
{
    settings.validate()?;
    let s = settings;
    let Trigger::Period(h) = controller.trigger() else {
        return Err(CalibrationError::Invalid {
            field: "controller",
            reason: "the speed controller must be sampled by time".into(),
        });
    };
    let poll_every = ((s.poll_period / h).round() as u64).max(1);
    let mut rotor = Rotor::new(
        plant,
        Integrator::Rk4 {
            substeps: s.substeps,
        },
    )?;
    let mut sensor = Sensor::new(sensor);
    let mut tick = 0u64;
    let time = |tick: u64| tick as f64 * h;
    // Holds `u` over one tick.
    let step = |rotor: &mut Rotor, tick: &mut u64, u: f64| -> Result<(), CalibrationError> {
        *tick += 1;
        rotor.advance(u, time(*tick))
    };
    // The power stage off (`d stop`, and before the start) for `duration` seconds.
    let coast = |rotor: &mut Rotor, sensor: &mut Sensor, tick: &mut u64, duration: f64| {
        let end = *tick + (duration / h).round() as u64;
        while *tick < end {
            sensor.measure(time(*tick), &rotor.signals());
            step(rotor, tick, 0.0)?;
        }
        Ok::<(), CalibrationError>(())
    };
    coast(&mut rotor, &mut sensor, &mut tick, s.initial_wait)?;
    let speed = s.speed_rev_s() * TAU;
    let accel = s.accel_limit * TAU;
    let mut runs = [vec![0.0; TABLE_SIZE], vec![0.0; TABLE_SIZE]];
    for (run, direction) in runs.iter_mut().zip([-1.0, 1.0]) {
        // `d pos nan v nan a4`: a fresh loop, the velocity ramped from where it is.
        let mut state = initial.clone();
        let start = tick;
        let v0 = rotor.signals().velocity;
        let target = direction * speed;
        let ramp = (target - v0).abs() / accel;
        let reference = |tick: u64| {
            let tau = time(tick - start);
            if tau < ramp {
                Setpoint {
                    velocity: v0 + (target - v0).signum() * accel * tau,
                    acceleration: (target - v0).signum() * accel,
                }
            } else {
                Setpoint {
                    velocity: target,
                    acceleration: 0.0,
                }
            }
        };
        let mut control = |rotor: &mut Rotor, sensor: &mut Sensor, tick: &mut u64| {
            let m = sensor.measure(time(*tick), &rotor.signals());
            let u = controller.update(
                &mut state,
                VelocityInput {
                    setpoint: reference(*tick),
                    measurement: Measurement {
                        position: m.position,
                        velocity: m.velocity,
                    },
                },
            );
            (m.position, u)
        };
        let settle_end = tick + (s.settle / h).round() as u64;
        while tick < settle_end {
            let (_, u) = control(&mut rotor, &mut sensor, &mut tick);
            step(&mut rotor, &mut tick, u)?;
        }
        for split in 0..s.split_count as usize {
            let n = f64::from(s.split_count);
            let mut histogram = Histogram::new(split as f64 / n, (split + 1) as f64 / n);
            let end = tick + (s.sample_time() / h).round() as u64;
            let mut since_poll = 0u64;
            while tick < end {
                let (x, u) = control(&mut rotor, &mut sensor, &mut tick);
                if since_poll.is_multiple_of(poll_every) {
                    let turns = x / TAU;
                    histogram.poll(turns - turns.floor(), u);
                }
                since_poll += 1;
                step(&mut rotor, &mut tick, u)?;
            }
            for (i, mean) in histogram.means().enumerate() {
                run[split * HISTOGRAM_BINS + i] = mean;
            }
        }
        coast(&mut rotor, &mut sensor, &mut tick, s.stop_wait)?;
    }
    let [reverse, forward] = runs;
    if let Some(i) = forward
        .iter()
        .zip(&reverse)
        .position(|(f, r)| !(f.is_finite() && r.is_finite()))
    {
        return Err(CalibrationError::Failed(format!(
            "bin {i} was never visited (\"Compensation failed. Ensure that PID values are set for smooth motion\")"
        )));
    }
    let average: Vec<f64> = forward
        .iter()
        .zip(&reverse)
        .map(|(f, r)| (f + r) / 2.0)
        .collect();
    let (codes, scale, values) = quantize(&average)?;
    let table = lookup_table(values.clone(), Interpolation::Linear);
    Ok(MoteusRun {
        calibration: Calibration {
            error: table_error(&table, disturbance, orders),
            table: values,
            interpolation: Interpolation::Linear,
            time: time(tick),
        },
        codes,
        scale,
        forward,
        reverse,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::disturbance::{Disturbance, Harmonic, HarmonicSeries};
    use crate::plant::RigidRotor;
    use eccentric::harmonic_afc::{LoopModel, VelocityMeasurement};
    use eccentric::pi::{PiConfig, PiParams, PiState};

    const J: f64 = 0.0022;

    /// The three-order cogging of the tests, its amplitudes times `scale`.
    fn rotor(scale: f64) -> RigidRotor {
        let h = |order, amplitude: f64, phase| Harmonic {
            order,
            amplitude: scale * amplitude,
            phase,
        };
        RigidRotor {
            inertia: J,
            disturbance: Disturbance::Position(HarmonicSeries::new(
                1.0,
                vec![h(12, 0.02, 0.3), h(18, 0.01, -1.1), h(36, 0.005, 2.0)],
            )),
            initial_position: 0.0,
            initial_velocity: 0.0,
        }
    }

    fn pi() -> (PiParams<f64>, PiConfig<f64>) {
        let p = PiParams {
            kp: 50.0 * J,
            ki: 400.0 * J,
            inertia: J,
            sample_time: 1e-3,
            output_limit: f64::INFINITY,
        };
        (p, PiConfig::new(p).unwrap())
    }

    #[test]
    fn the_schedule_is_the_scripts() {
        let s = MoteusCalibration::script(14);
        // 2/14 rev/s: int(7.000000000000001) = 7 s a split.
        assert_eq!(s.sample_time(), 7.0);
        assert_eq!(s.duration(), 3.0 + 2.0 * (2.0 + 8.0 * 7.0 + 2.0));
        let bad = MoteusCalibration {
            split_count: 4,
            ..s
        };
        assert!(matches!(
            bad.validate(),
            Err(CalibrationError::Invalid {
                field: "split_count",
                ..
            })
        ));
    }

    #[test]
    fn quantizes_as_the_script_does() {
        let (codes, scale, values) = quantize(&[0.5, -1.27, 0.999, -0.0001]).unwrap();
        assert!((scale - 0.01).abs() < 1e-9);
        // int() truncates toward zero: 0.999/0.01 = 99.9 → 99, −1.27/0.01 → −127.
        assert_eq!(codes, [50, -127, 99, 0]);
        assert!((values[2] - 0.99).abs() < 1e-6);
        assert!(matches!(
            quantize(&[0.0, 0.0]),
            Err(CalibrationError::Failed(_))
        ));
    }

    #[test]
    fn the_histogram_drops_its_first_poll_and_clamps_its_bins() {
        let mut h = Histogram::new(0.25, 0.5);
        h.poll(0.3, 100.0); // the first poll only clears
        h.poll(0.25, 1.0);
        h.poll(0.5, 2.0); // x = M lands in the last bin
        h.poll(0.6, 5.0); // outside the split
        let means: Vec<f64> = h.means().collect();
        assert_eq!(means[0], 1.0);
        assert_eq!(means[127], 2.0);
        assert!(means[1].is_nan());
    }

    fn run(scale: f64) -> MoteusRun {
        let plant = rotor(scale);
        let d = |x: f64| plant.disturbance.value(0.0, x);
        let (_, pi) = pi();
        calibrate(
            &plant,
            &pi,
            PiState::default(),
            SensorConfig::default(),
            &MoteusCalibration::script(14),
            &d,
            &[12, 18, 36],
        )
        .unwrap()
    }

    /// The table the linear theory predicts for the cogging of `rotor(scale)`: each bin
    /// mean is `Re(−Re R(k v) · (−c_k) · mean of e^{jkx} over the bin)` summed over the
    /// orders, then quantized as the script does. Returns its order fits.
    fn predicted(scale: f64) -> super::super::TableError {
        let (p, _) = pi();
        let model = LoopModel::from_pi(&p, J, VelocityMeasurement::Exact);
        let v = MoteusCalibration::script(14).speed_rev_s() * TAU;
        let plant = rotor(scale);
        let Disturbance::Position(series) = &plant.disturbance else {
            unreachable!()
        };
        let delta = TAU / TABLE_SIZE as f64;
        let average: Vec<f64> = (0..TABLE_SIZE)
            .map(|i| {
                let x = (i as f64 + 0.5) * delta;
                series
                    .harmonics
                    .iter()
                    .map(|h| {
                        let k = f64::from(h.order);
                        let gain = -model.command_response(k * v).re;
                        let half = k * delta / 2.0;
                        -gain * h.amplitude * (k * x + h.phase).cos() * half.sin() / half
                    })
                    .sum()
            })
            .collect();
        let (_, _, values) = quantize(&average).unwrap();
        let d = |x: f64| plant.disturbance.value(0.0, x);
        table_error(
            &lookup_table(values, Interpolation::Linear),
            &d,
            &[12, 18, 36],
        )
    }

    /// Against theory, in the linear regime (a small cogging, so the speed ripple does
    /// not distort the angle): the table is the forward/reverse mean of the loop's
    /// response, `−Re R(k v)` of each order of `−d`, averaged over each bin, read from the
    /// bin's start (a half-bin lead) and quantized; the procedure takes the script's
    /// schedule, 123 s for a 14-pole motor.
    #[test]
    fn the_table_keeps_the_real_part_of_the_loop_response() {
        let run = run(0.05);
        let c = &run.calibration;
        assert_eq!(c.time, 123.0);
        assert_eq!(c.time, MoteusCalibration::script(14).duration());
        let theory = predicted(0.05);
        for (o, want) in c.error.orders.iter().zip(&theory.orders) {
            assert!(
                (o.amplitude_ratio - want.amplitude_ratio).abs() < 4e-3,
                "order {}: ratio {} vs predicted {}",
                o.order,
                o.amplitude_ratio,
                want.amplitude_ratio
            );
            assert!(
                (o.phase_error - want.phase_error).abs() < 2e-3,
                "{o:?} vs {want:?}"
            );
        }
        assert!((c.error.relative - theory.relative).abs() < 0.05 * theory.relative);
        assert_eq!(run.codes.iter().map(|c| c.unsigned_abs()).max(), Some(127));
    }

    /// At the full amplitude the speed ripple is a quarter of the calibration speed and
    /// the angle is no longer linear in time: the linear theory still holds to about a
    /// percent of each order's amplitude, and orders 12 and 18 come out high (the loop's
    /// `Re R` peaks near crossover), order 36 low (past it).
    #[test]
    fn a_large_cogging_stays_near_the_linear_theory() {
        let c = run(1.0).calibration;
        let theory = predicted(1.0);
        for (o, want) in c.error.orders.iter().zip(&theory.orders) {
            assert!(
                (o.amplitude_ratio - want.amplitude_ratio).abs() < 0.015,
                "{o:?} vs {want:?}"
            );
            assert!(
                (o.phase_error - want.phase_error).abs() < 0.03,
                "{o:?} vs {want:?}"
            );
        }
        let ratios: Vec<f64> = c.error.orders.iter().map(|o| o.amplitude_ratio).collect();
        assert!(
            ratios[0] > 1.05 && ratios[1] > 1.02 && ratios[2] < 0.85,
            "{ratios:?}"
        );
        assert!((c.error.relative - theory.relative).abs() < 0.1 * theory.relative);
    }
}
