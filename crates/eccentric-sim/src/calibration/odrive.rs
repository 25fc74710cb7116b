//! # ODrive's anticogging calibration, simulated as firmware 0.5.x runs it
//!
//! From ODrive's firmware (`Firmware/MotorControl/controller.cpp`, `encoder.cpp`, 0.5.x),
//! every control tick (`current_meas_period`, 125 µs on an ODrive v3 at 8 kHz):
//!
//! 1. **Encoder** (`Encoder::update`): the incremental count (`cpr`, 8192 by default) goes
//!    through the PLL, in counts:
//!    ```text
//!    pos_est += h vel_est
//!    δ = count − ⌊pos_est⌋
//!    pos_est += h k_p δ,   vel_est += h k_i δ,     k_p = 2 bandwidth, k_i = k_p²/4
//!    |vel_est| < h k_i / 2  ⇒  vel_est = 0          (snap to zero)
//!    ```
//!    (`bandwidth` 1000 rad/s by default; the firmware refuses `h k_p ≥ 1`, and so does
//!    [`OdriveCalibration::validate`]).
//! 2. **Calibration step** (`Controller::anticogging_calibration`): if
//!    `|input_pos − pos_est| ≤ calib_pos_threshold / cpr` and
//!    `|vel_est| < calib_vel_threshold / cpr` (turns; both thresholds 1 by default, so one
//!    count and one count per second), store `cogging_map[index++] = vel_integrator_torque`;
//!    while `index < 3600`, `input_pos = index / 3600` turns (position control,
//!    `INPUT_MODE_PASSTHROUGH`: the setpoint jumps to the next bin).
//! 3. **Control law** (`Controller::update`): `vel_des = pos_gain (pos_setpoint − pos_est)`
//!    clamped to `±vel_limit`, `torque = vel_gain (vel_des − vel_est) +
//!    vel_integrator_torque` clamped to `±torque_limit`, then the integrator
//!    `+= vel_integrator_gain h (vel_des − vel_est)` (or `× 0.99` while clamped).
//! 4. The torque is held until the next tick.
//!
//! The table is read by truncation ([`Interpolation::Truncate`]). The velocity
//! threshold is the slow part: below `h k_i/2` (62.5 counts/s at 8 kHz) the PLL snaps the
//! velocity to exactly 0, so "under one count per second" means "the PLL has seen no
//! count change long enough to snap", and each bin waits for the loop to settle on a
//! count. How long that takes depends on the loop's tuning and on the encoder.
//!
//! Differences from the firmware, all deliberate: the arithmetic is `f64` (the firmware's
//! `float` adds rounding of ~1e-7 turn); the torque acts at once (no current loop); the
//! map is added to nothing during the procedure (as in the firmware, whose map is not
//! valid until the procedure ends); gain scheduling and the overspeed check, off by
//! default, are left out.

use super::{Calibration, CalibrationError, Rotor, lookup_table, table_error};
use crate::ode::Integrator;
use crate::plant::Plant;
use crate::sensor::{Sensor, SensorConfig};
use eccentric::lookup_table::Interpolation;
use std::f64::consts::TAU;

/// The procedure's settings, with the firmware's defaults from [`OdriveCalibration::firmware`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdriveCalibration {
    /// Control tick `h` (s): 125 µs on an ODrive v3 (8 kHz).
    pub control_period: f64,
    /// Number of bins (the firmware's map has 3600).
    pub bins: usize,
    /// `pos_gain` (1/s): 20 (turn/s)/turn.
    pub pos_gain: f64,
    /// `vel_gain` (N m s/rad).
    pub vel_gain: f64,
    /// `vel_integrator_gain` (N m/rad).
    pub vel_integrator_gain: f64,
    /// `vel_limit` (rad/s): 2 turn/s.
    pub vel_limit: f64,
    /// The torque limit (N m); `f64::INFINITY` for none.
    pub torque_limit: f64,
    /// Encoder counts per revolution: 8192.
    pub cpr: u64,
    /// PLL bandwidth (rad/s): 1000.
    pub encoder_bandwidth: f64,
    /// `calib_pos_threshold` (counts): 1.
    pub calib_pos_threshold: f64,
    /// `calib_vel_threshold` (counts/s): 1.
    pub calib_vel_threshold: f64,
    /// Standard deviation of the angle noise before the encoder (rad).
    pub position_noise: f64,
    /// Seed of the noise.
    pub seed: u64,
    /// RK4 steps of the plant per tick.
    pub substeps: u32,
    /// Closed-loop position control at angle 0 before the procedure starts (s): the
    /// drive is holding the rotor when `start_anticogging_calibration` is called, so the
    /// integrator already balances the cogging at the first bin. Not counted in the
    /// calibration time.
    pub pre_hold: f64,
    /// Simulated time after which the procedure is abandoned (s).
    pub max_time: f64,
}

impl OdriveCalibration {
    /// ODrive's defaults with the given velocity-loop gains (ODrive's own defaults, 1/6
    /// and 2/6 N m per turn/s, are tuned for its D5065 motor; a scenario passes its PI's
    /// `k_P`, `k_I`).
    pub fn firmware(vel_gain: f64, vel_integrator_gain: f64) -> Self {
        Self {
            control_period: 125e-6,
            bins: 3600,
            pos_gain: 20.0,
            vel_gain,
            vel_integrator_gain,
            vel_limit: 2.0 * TAU,
            torque_limit: f64::INFINITY,
            cpr: 8192,
            encoder_bandwidth: 1000.0,
            calib_pos_threshold: 1.0,
            calib_vel_threshold: 1.0,
            position_noise: 0.0,
            seed: 0,
            substeps: 2,
            pre_hold: 1.0,
            max_time: 3600.0,
        }
    }

    /// Checks every field; the PLL as the firmware does (`h k_p < 1`).
    pub fn validate(&self) -> Result<(), CalibrationError> {
        let bad = |field: &'static str, reason: &str| {
            Err(CalibrationError::Invalid {
                field,
                reason: reason.into(),
            })
        };
        let positive = [
            ("control_period", self.control_period),
            ("pos_gain", self.pos_gain),
            ("vel_gain", self.vel_gain),
            ("encoder_bandwidth", self.encoder_bandwidth),
            ("calib_pos_threshold", self.calib_pos_threshold),
            ("calib_vel_threshold", self.calib_vel_threshold),
            ("max_time", self.max_time),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, "must be a positive finite number");
            }
        }
        for (field, v) in [
            ("vel_integrator_gain", self.vel_integrator_gain),
            ("position_noise", self.position_noise),
            ("pre_hold", self.pre_hold),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, "must be a finite number, not negative");
            }
        }
        for (field, v) in [
            ("vel_limit", self.vel_limit),
            ("torque_limit", self.torque_limit),
        ] {
            if v.is_nan() || v <= 0.0 {
                return bad(field, "must be positive (infinity for none)");
            }
        }
        if self.bins == 0 {
            return bad("bins", "must be at least 1");
        }
        if self.cpr < 4 {
            return bad("cpr", "must be at least 4 counts per revolution");
        }
        if self.substeps == 0 {
            return bad("substeps", "must be at least 1");
        }
        if self.control_period * 2.0 * self.encoder_bandwidth >= 1.0 {
            return bad(
                "encoder_bandwidth",
                "the PLL is unstable in discrete time (control_period · 2 · encoder_bandwidth ≥ 1), \
                 which the firmware refuses (ERROR_UNSTABLE_GAIN)",
            );
        }
        Ok(())
    }
}

/// ODrive's encoder PLL, in counts (module docs).
#[derive(Debug, Clone, Copy)]
struct Pll {
    kp: f64,
    ki: f64,
    h: f64,
    pos: f64,
    vel: f64,
}

impl Pll {
    fn update(&mut self, count: i64) {
        self.pos += self.h * self.vel;
        let delta = (count - self.pos.floor() as i64) as f64;
        self.pos += self.h * self.kp * delta;
        self.vel += self.h * self.ki * delta;
        if self.vel.abs() < 0.5 * self.h * self.ki {
            self.vel = 0.0;
        }
    }
}

/// Runs ODrive's calibration on `plant` (a rotor, from its initial state at `t = 0`), and
/// compares the table with the true `disturbance(x)` at `orders`.
pub fn calibrate(
    plant: &dyn Plant,
    settings: &OdriveCalibration,
    disturbance: &dyn Fn(f64) -> f64,
    orders: &[u32],
) -> Result<Calibration, CalibrationError> {
    settings.validate()?;
    let s = settings;
    let h = s.control_period;
    let mut rotor = Rotor::new(
        plant,
        Integrator::Rk4 {
            substeps: s.substeps,
        },
    )?;
    let mut sensor = Sensor::new(SensorConfig {
        encoder_counts: Some(s.cpr),
        position_noise: s.position_noise,
        seed: s.seed,
        ..SensorConfig::default()
    });
    let q = TAU / s.cpr as f64;
    let count = |sensor: &mut Sensor, rotor: &Rotor, t: f64| {
        (sensor.measure(t, &rotor.signals()).position / q).round() as i64
    };
    let kp = 2.0 * s.encoder_bandwidth;
    let first = count(&mut sensor, &rotor, 0.0);
    let mut pll = Pll {
        kp,
        ki: 0.25 * kp * kp,
        h,
        // At rest on its first count, as after the encoder's own calibration.
        pos: first as f64,
        vel: 0.0,
    };
    let mut map = vec![0.0; s.bins];
    let mut index = 0usize;
    let mut input_pos = 0.0; // rad
    let mut integrator = 0.0;
    let hold = (s.pre_hold / h).round() as u64;
    let ticks = hold + (s.max_time / h).ceil() as u64;
    for n in 0..ticks {
        let t = n as f64 * h;
        // 1. The encoder.
        if n > 0 {
            pll.update(count(&mut sensor, &rotor, t));
        }
        let (pos_est, vel_est) = (pll.pos * q, pll.vel * q);
        // 2. The calibration step, with the thresholds in counts.
        if n >= hold
            && (input_pos - pos_est).abs() <= s.calib_pos_threshold * q
            && pll.vel.abs() < s.calib_vel_threshold
        {
            map[index] = integrator;
            index += 1;
            if index == s.bins {
                let table = lookup_table(map.clone(), Interpolation::Truncate);
                return Ok(Calibration {
                    error: table_error(&table, disturbance, orders),
                    table: map,
                    interpolation: Interpolation::Truncate,
                    time: (n - hold) as f64 * h,
                });
            }
        }
        input_pos = index as f64 * TAU / s.bins as f64;
        // 3. The control law.
        let vel_des = (s.pos_gain * (input_pos - pos_est)).clamp(-s.vel_limit, s.vel_limit);
        let v_err = vel_des - vel_est;
        let raw = s.vel_gain * v_err + integrator;
        let torque = raw.clamp(-s.torque_limit, s.torque_limit);
        if torque != raw {
            integrator *= 0.99;
        } else {
            integrator += s.vel_integrator_gain * h * v_err;
        }
        // 4. Held until the next tick.
        rotor.advance(torque, (n + 1) as f64 * h)?;
    }
    Err(CalibrationError::Timeout {
        limit: s.max_time,
        done: index,
        bins: s.bins,
    })
}

/// The map as ODrive persists it (`controller.config.anticogging.cogging_map`, `float`),
/// as JSON ([`crate::table_format::odrive_json`]), or `None` unless the table has ODrive's
/// 3600 entries. Entry `i` is the torque that held the rotor at the bin's start and acts
/// on `[i, i+1)/3600` of a turn; read back with the truncating read, whose bins the
/// reader centres on its samples at `2π(i + ½)/3600`, it lands on the same bins.
pub fn map_json(calibration: &Calibration) -> Option<String> {
    (calibration.table.len() == crate::table_format::ODRIVE_ENTRIES).then(|| {
        let values: Vec<f32> = calibration.table.iter().map(|&v| v as f32).collect();
        crate::table_format::odrive_json(
            &values,
            "N m",
            crate::table_format::ODRIVE_CALIBRATED_INDEXING,
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::disturbance::{Disturbance, HarmonicSeries};
    use crate::plant::RigidRotor;

    fn rotor() -> RigidRotor {
        RigidRotor {
            inertia: 0.0022,
            disturbance: Disturbance::Position(HarmonicSeries::from_terms(
                1.0,
                &[(12, 0.02, 0.3), (18, 0.01, -1.1), (36, 0.005, 2.0)],
            )),
            initial_position: 0.0,
            initial_velocity: 0.0,
        }
    }

    #[test]
    fn refuses_what_the_firmware_refuses() {
        let ok = OdriveCalibration::firmware(0.11, 0.88);
        assert!(ok.validate().is_ok());
        // 1 kHz with the default 1000 rad/s bandwidth: h k_p = 2.
        let slow = OdriveCalibration {
            control_period: 1e-3,
            ..ok
        };
        let field = |e: CalibrationError| match e {
            CalibrationError::Invalid { field, .. } => field,
            other => panic!("{other}"),
        };
        assert_eq!(field(slow.validate().unwrap_err()), "encoder_bandwidth");
        for (f, bad) in [
            (
                "pos_gain",
                OdriveCalibration {
                    pos_gain: 0.0,
                    ..ok
                },
            ),
            ("bins", OdriveCalibration { bins: 0, ..ok }),
            ("cpr", OdriveCalibration { cpr: 2, ..ok }),
            (
                "torque_limit",
                OdriveCalibration {
                    torque_limit: f64::NAN,
                    ..ok
                },
            ),
            (
                "vel_integrator_gain",
                OdriveCalibration {
                    vel_integrator_gain: -1.0,
                    ..ok
                },
            ),
        ] {
            assert_eq!(field(bad.validate().unwrap_err()), f);
        }
    }

    /// With thresholds nothing can miss, the state machine stores one bin per tick and
    /// finishes after exactly `bins` ticks, storing the integrator each time.
    #[test]
    fn stores_one_bin_per_tick_when_the_thresholds_always_hold() {
        let s = OdriveCalibration {
            calib_pos_threshold: 1e9,
            calib_vel_threshold: 1e9,
            bins: 360,
            pre_hold: 0.0,
            ..OdriveCalibration::firmware(0.11, 0.88)
        };
        let d = |x: f64| rotor().disturbance.value(0.0, x);
        let c = calibrate(&rotor(), &s, &d, &[12]).unwrap();
        assert_eq!(c.time, 359.0 * s.control_period);
        assert_eq!(
            c.table[0], 0.0,
            "the integrator starts at zero without a pre-hold"
        );
        assert!(c.table.iter().all(|v| v.is_finite()));
    }

    /// The firmware's procedure on a rigid rotor: the map holds −d at each bin's start,
    /// to within what the encoder resolves, and the truncating read then leaves the
    /// half-bin lag at each order. Slow in debug builds: 8 kHz for minutes of simulated
    /// time; run it in release (`cargo test --release`).
    #[test]
    fn the_map_holds_the_cogging_at_each_bin() {
        let plant = rotor();
        let d = |x: f64| plant.disturbance.value(0.0, x);
        let s = OdriveCalibration::firmware(50.0 * 0.0022, 400.0 * 0.0022);
        let c = calibrate(&plant, &s, &d, &[12, 18, 36]).unwrap();
        // Against −d at the bins' angles. When a bin is stored the PLL's estimate is within
        // a count of the target and the rotor within a count of the estimate, so
        // |x − x_i| ≤ 2 counts; and the command still holds the proportional term
        // vel_gain · pos_gain · (x_i − pos_est), up to one count's worth: the integrator
        // stored is −d(x) − that term.
        let q = TAU / 8192.0;
        let slope = 0.02 * 12.0 + 0.01 * 18.0 + 0.005 * 36.0;
        let bound = 2.0 * q * slope + s.vel_gain * s.pos_gain * q;
        let mut worst: f64 = 0.0;
        for (i, v) in c.table.iter().enumerate() {
            let x = i as f64 * TAU / 3600.0;
            worst = worst.max((v + d(x)).abs());
        }
        assert!(
            worst <= bound * 1.05,
            "worst {worst} N m, bound {bound} N m"
        );
        assert!(
            worst > 0.3 * bound,
            "the bound is not loose: {worst} vs {bound}"
        );
        // The table is a delayed copy of −d: every order lags by the same angle, half a
        // bin from the truncating read and the rest because the thresholds test the
        // position and the velocity, not the integrator: each bin is stored while the
        // integrator still converges from the last one (the loop's slow integral mode,
        // about 0.13 s here, against about 60 ms a bin), a lag of a few bins.
        let bin = TAU / 3600.0;
        let shifts: Vec<f64> = c
            .error
            .orders
            .iter()
            .map(|o| -o.phase_error / f64::from(o.order) / bin)
            .collect();
        let mean = shifts.iter().sum::<f64>() / shifts.len() as f64;
        for (o, shift) in c.error.orders.iter().zip(&shifts) {
            assert!(
                (shift - mean).abs() < 0.15 * mean,
                "{o:?}: {shift} bins vs {mean}"
            );
            assert!((o.amplitude_ratio - 1.0).abs() < 0.03, "{o:?}");
        }
        assert!(mean > 0.5 && mean < 6.0, "{mean} bins");
        // The procedure's duration on this plant (golden value, this model: 212.9 s).
        assert!((c.time - 212.9).abs() < 0.05 * 212.9, "{} s", c.time);
    }

    /// At 1 kHz the firmware's PLL must be slower (`h · 2 · bandwidth < 1`); with 250 rad/s
    /// the procedure takes about as long as at 8 kHz (golden value, this model: 242.6 s):
    /// the velocity threshold waits for the PLL to snap to zero, not for a count to hold
    /// still over a sample.
    #[test]
    fn at_one_kilohertz_with_a_slower_pll() {
        let plant = rotor();
        let d = |x: f64| plant.disturbance.value(0.0, x);
        let s = OdriveCalibration {
            control_period: 1e-3,
            encoder_bandwidth: 250.0,
            ..OdriveCalibration::firmware(50.0 * 0.0022, 400.0 * 0.0022)
        };
        let c = calibrate(&plant, &s, &d, &[12, 18, 36]).unwrap();
        assert!((c.time - 242.6).abs() < 0.05 * 242.6, "{} s", c.time);
        assert!(c.error.relative < 0.1, "{:?}", c.error);
    }
}
