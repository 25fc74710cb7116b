//! # Anticogging tables calibrated in simulation, as the firmware calibrates them
//!
//! A lookup table ([`eccentric::lookup_table`]) is only as good as its calibration. This
//! module runs the two procedures drive firmware ships on a simulated plant, before a
//! scenario's reference starts, with the plant, the sensor and the loop the firmware
//! would have:
//!
//! * [`odrive`]: ODrive's `anticogging_calibration` (firmware 0.5.x): step through 3600
//!   bins in one direction under its cascaded position/velocity loop at 8 kHz, hold each
//!   until the position error and the velocity are under their thresholds, store the
//!   velocity integrator's torque. Read by truncation.
//! * [`moteus`]: mjbots' `compensate_cogging.py` with the firmware's histogram: run at a
//!   constant velocity backward and forward, average the command per bin (8 splits × 128
//!   bins) over both directions, store as int8 with the scale `max|avg|/127`. Read by
//!   linear interpolation.
//!
//! Each returns a [`Calibration`]: the table, how the firmware reads it, how long the
//! procedure took (simulated seconds), and the table's error against the true
//! disturbance ([`TableError`]). [`table_file`] saves and loads tables in the firmware's
//! formats.
//!
//! ## Sign
//!
//! A table holds the *compensating* torque `t(x) ≈ −d(x)` for a rotor `J dv/dt = u +
//! d(x)`: what both procedures measure (the torque that holds the rotor, or the mean
//! torque that drives it, against the cogging).

pub mod moteus;
pub mod odrive;
pub mod table_file;

use eccentric::lookup_table::{Interpolation, LookupTable, LookupTableParams};

/// Why a calibration could not run or did not finish.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// A parameter is out of its valid range.
    #[error("`{field}`: {reason}")]
    Invalid {
        /// The parameter.
        field: &'static str,
        /// The rule it breaks.
        reason: String,
    },
    /// The procedure did not finish within the simulated time allowed.
    #[error(
        "the calibration did not finish within {limit} s of simulated time ({done} of {bins} bins)"
    )]
    Timeout {
        /// The limit (s).
        limit: f64,
        /// Bins stored when it was stopped.
        done: usize,
        /// Bins to store.
        bins: usize,
    },
    /// The plant's state or command became non-finite or diverged.
    #[error("the plant diverged at t = {t} s during the calibration: {reason}")]
    Diverged {
        /// Simulated time (s).
        t: f64,
        /// What happened.
        reason: String,
    },
    /// The firmware's procedure itself fails (moteus: a bin never visited, or no cogging
    /// measured at all).
    #[error("the procedure failed: {0}")]
    Failed(String),
}

/// A calibrated table.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The compensating torque of each bin (N m), entry `i` at the angle `i · 2π/N`.
    pub table: Vec<f64>,
    /// How the firmware reads it.
    pub interpolation: Interpolation,
    /// The simulated duration of the procedure (s).
    pub time: f64,
    /// The table against the true disturbance, read as the firmware reads it.
    pub error: TableError,
}

impl Calibration {
    /// The table as the core's validated [`LookupTable`], read as the firmware reads it.
    pub fn lookup_table(&self) -> LookupTable<Vec<f64>, f64> {
        lookup_table(self.table.clone(), self.interpolation)
    }
}

/// A firmware-read table of finite entries (the calibrations never produce others).
fn lookup_table(table: Vec<f64>, interpolation: Interpolation) -> LookupTable<Vec<f64>, f64> {
    LookupTable::new(table, LookupTableParams::firmware(interpolation))
        .expect("a calibrated table is finite and not empty")
}

/// How far a table is from the disturbance it should cancel.
#[derive(Debug, Clone, PartialEq)]
pub struct TableError {
    /// RMS over one revolution of `t(x) + d(x)` (N m), the table read as the firmware
    /// reads it (sampled at 65 536 angles).
    pub rms: f64,
    /// `rms` over the RMS of `d`.
    pub relative: f64,
    /// Per order asked for: the table's coefficient over `−d`'s.
    pub orders: Vec<OrderFit>,
}

/// One order of a table against the disturbance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrderFit {
    /// The order (periods per revolution).
    pub order: u32,
    /// `|t_k| / |d_k|`: 1 for a table of the right amplitude.
    pub amplitude_ratio: f64,
    /// `∠t_k − ∠(−d_k)` (rad), in `(−π, π]`: 0 for a table in phase.
    pub phase_error: f64,
}

/// The error of `table` against the true disturbance `d(x)` (N m of the shaft angle in
/// rad), with the Fourier coefficient of each of `orders`.
pub fn table_error(
    table: &LookupTable<Vec<f64>, f64>,
    disturbance: &dyn Fn(f64) -> f64,
    orders: &[u32],
) -> TableError {
    const SAMPLES: usize = 1 << 16;
    let dx = std::f64::consts::TAU / SAMPLES as f64;
    let (mut e2, mut d2) = (0.0, 0.0);
    let mut coefficients = vec![(0.0f64, 0.0f64, 0.0f64, 0.0f64); orders.len()];
    for i in 0..SAMPLES {
        let x = (i as f64 + 0.5) * dx;
        let (t, d) = (table.read_at(x).value, disturbance(x));
        e2 += (t + d).powi(2);
        d2 += d * d;
        for (c, &k) in coefficients.iter_mut().zip(orders) {
            let (s, co) = (f64::from(k) * x).sin_cos();
            c.0 += t * co;
            c.1 += t * s;
            c.2 -= d * co;
            c.3 -= d * s;
        }
    }
    let rms = (e2 / SAMPLES as f64).sqrt();
    let d_rms = (d2 / SAMPLES as f64).sqrt();
    let orders = orders
        .iter()
        .zip(coefficients)
        .map(|(&order, (tc, ts, dc, ds))| {
            // a cos + b sin = Re((a − jb) e^{jkx}): compare the complex amplitudes.
            let (t_mag, d_mag) = (tc.hypot(ts), dc.hypot(ds));
            let t_arg = (-ts).atan2(tc);
            let d_arg = (-ds).atan2(dc);
            let mut phase = t_arg - d_arg;
            phase -= std::f64::consts::TAU * (phase / std::f64::consts::TAU).round();
            OrderFit {
                order,
                amplitude_ratio: t_mag / d_mag,
                phase_error: phase,
            }
        })
        .collect();
    TableError {
        rms,
        relative: if d_rms > 0.0 {
            rms / d_rms
        } else {
            f64::INFINITY
        },
        orders,
    }
}

/// The state of a velocity plant, integrated between control ticks with the command held:
/// what both procedures drive.
pub(crate) struct Rotor<'a> {
    plant: &'a dyn crate::plant::Plant,
    x: Vec<f64>,
    solver: crate::ode::Solver,
    t: f64,
    held: f64,
}

impl<'a> Rotor<'a> {
    pub(crate) fn new(
        plant: &'a dyn crate::plant::Plant,
        integrator: crate::ode::Integrator,
    ) -> Result<Self, CalibrationError> {
        if plant.kind() != crate::plant::PlantKind::Velocity {
            return Err(CalibrationError::Invalid {
                field: "plant",
                reason: "a table calibration needs a rotor (a velocity plant)".into(),
            });
        }
        let mut x = vec![0.0; plant.order()];
        plant.initial_state(&mut x);
        Ok(Self {
            plant,
            solver: crate::ode::Solver::new(integrator, x.len()),
            x,
            t: 0.0,
            held: 0.0,
        })
    }

    /// The true signals now (with the command held over the last interval).
    pub(crate) fn signals(&self) -> crate::plant::PlantSignals {
        self.plant.signals_held(self.t, &self.x, self.held)
    }

    /// Holds `u` until `t1`.
    pub(crate) fn advance(&mut self, u: f64, t1: f64) -> Result<(), CalibrationError> {
        let plant = self.plant;
        let mut f = |tt: f64, xx: &[f64], dx: &mut [f64]| plant.derivatives(tt, xx, u, dx);
        let diverged = |t: f64, reason: String| CalibrationError::Diverged { t, reason };
        if !u.is_finite() {
            return Err(diverged(self.t, format!("the command is {u}")));
        }
        self.solver
            .advance(&mut f, self.t, t1, &mut self.x)
            .map_err(|e| diverged(self.t, e.to_string()))?;
        if let Some(bad) = self.x.iter().find(|v| !v.is_finite() || v.abs() > 1e12) {
            return Err(diverged(t1, format!("a state reached {bad:e}")));
        }
        self.t = t1;
        self.held = u;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn d(x: f64) -> f64 {
        0.02 * (12.0 * x + 0.3).cos() + 0.01 * (18.0 * x - 1.1).cos()
    }

    #[test]
    fn a_perfect_table_has_no_error_and_a_shifted_one_the_predicted_error() {
        let n = 4096;
        let exact: Vec<f64> = (0..n)
            .map(|i| -d(i as f64 * std::f64::consts::TAU / n as f64))
            .collect();
        let e = table_error(&lookup_table(exact, Interpolation::Linear), &d, &[12, 18]);
        assert!(e.relative < 1e-3, "{e:?}");
        for o in &e.orders {
            assert!((o.amplitude_ratio - 1.0).abs() < 1e-3 && o.phase_error.abs() < 1e-3);
        }
        // A table of −1.1 d(x − 0.01): order k has ratio 1.1 and phase −0.01 k.
        let shifted: Vec<f64> = (0..n)
            .map(|i| -1.1 * d(i as f64 * std::f64::consts::TAU / n as f64 - 0.01))
            .collect();
        let e = table_error(&lookup_table(shifted, Interpolation::Linear), &d, &[12, 18]);
        for o in &e.orders {
            assert!((o.amplitude_ratio - 1.1).abs() < 1e-3, "{o:?}");
            assert!(
                (o.phase_error + 0.01 * f64::from(o.order)).abs() < 1e-3,
                "{o:?}"
            );
        }
        // |1.1 e^{−jkδ} − 1|² weighted by the amplitudes, over the RMS of d.
        let err = |a: f64, k: f64| a * a * (1.1f64.powi(2) + 1.0 - 2.2 * (0.01 * k).cos());
        let want =
            ((err(0.02, 12.0) + err(0.01, 18.0)) / (0.02f64.powi(2) + 0.01f64.powi(2))).sqrt();
        assert!(
            (e.relative - want).abs() < 1e-3 * want,
            "{} vs {want}",
            e.relative
        );
    }
}
