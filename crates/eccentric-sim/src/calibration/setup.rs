//! A scenario's lookup table, from its calibration to the table it runs with.
//!
//! `[[controller]] type = "lookup_table"` names where the table comes from: one of the two
//! firmware procedures, simulated on the scenario's own rotor before the reference starts
//! ([`super::odrive`], [`super::moteus`]), or a file in a firmware format
//! ([`crate::table_format`]). Then, as a drive does after a reboot:
//!
//! 1. **persistence**: the table is saved in its firmware's format (ODrive's `float` map,
//!    moteus's `int8` codes and scale; a file is used as read) and loaded back, so that
//!    the run uses what the firmware would have stored (ODrive's entries rounded to `f32`);
//! 2. **the read**: the firmware's (`lead = 0`) or the latency-compensated one
//!    (`lead = h/2`, [`LookupTableParams::latency_compensated`]);
//! 3. **the encoder zero**: a zero that moved by `δ` since the calibration (a reboot
//!    without an index pulse) reads entry `i` at the measured angle `x_i + δ`: the
//!    table's `offset` grows by `δ`.
//!
//! A file's samples lie on a uniform grid `x_i = x_0 + iΔ`; linear and nearest reads put
//! entry `i` at `x_i`; the truncating read applies entry `i` over the bin
//! `[x_i − Δ/2, x_i + Δ/2)`, centred on its sample (ODrive's JSON places its samples at
//! the bins' middles, so its bins start at 0 as the firmware's do).

use super::moteus::{self, MoteusCalibration};
use super::odrive::{self, OdriveCalibration};
use super::{CalibrationError, TableError, table_error};
use crate::plant::RigidRotor;
use crate::sensor::SensorConfig;
use crate::table_format::{self, Format, TableFileError};
use eccentric::lookup_table::{Interpolation, LookupTable, LookupTableParams};
use eccentric::pi::{PiConfig, PiState};
use std::path::PathBuf;

/// Where a table comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum TableSource {
    /// ODrive's `anticogging_calibration`.
    Odrive(OdriveCalibration),
    /// moteus's `compensate_cogging.py`.
    Moteus(MoteusCalibration),
    /// A `table.csv`, ODrive map or moteus configuration.
    File(PathBuf),
}

/// How the table is read in use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableUse {
    /// The read between entries; `None` for the firmware's (ODrive truncates, moteus
    /// interpolates; a file by its format: an ODrive map truncated, else linear).
    pub interpolation: Option<Interpolation>,
    /// Read at `x + v h/2` instead of `x`.
    pub latency_compensated: bool,
    /// The encoder zero's shift since the calibration (rad).
    pub zero_shift: f64,
    /// Save the table in its firmware format and load it back before use.
    pub persist: bool,
}

/// The table a scenario runs with, and what it cost.
#[derive(Debug, Clone, PartialEq)]
pub struct PreparedTable {
    /// The validated table, laid out and read as [`TableUse`] asked.
    pub table: LookupTable<Vec<f64>, f64>,
    /// The simulated duration of the calibration (s); `None` for a file.
    pub calibration_time: Option<f64>,
    /// The table as used (with its zero shift) against the true disturbance.
    pub error: TableError,
    /// The bytes the firmware stores the table in: `f32` entries, or moteus's `int8`
    /// codes and its `f32` scale.
    pub table_bytes: usize,
    /// The persisted file: its conventional name and text (`None` for a file source).
    pub persisted: Option<(String, String)>,
}

/// Why a table could not be prepared.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The calibration failed.
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    /// The file could not be read.
    #[error(transparent)]
    File(#[from] TableFileError),
    /// The file's samples are not a table, or the table is invalid.
    #[error("{0}")]
    Table(String),
}

/// Runs the calibration (or reads the file), persists and reloads the table, and lays it
/// out for use. The calibrations run on `rotor` at rest at angle 0 (its disturbance as
/// at `t → ∞`, switched in), under the scenario's speed controller `pi` (ODrive's
/// procedure takes its gains for `vel_gain`, `vel_integrator_gain`) and, for moteus,
/// the scenario's `sensor`.
pub fn prepare(
    source: &TableSource,
    use_: &TableUse,
    rotor: &RigidRotor,
    pi: &PiConfig<f64>,
    sensor: SensorConfig,
    sample_time: f64,
) -> Result<PreparedTable, SetupError> {
    let at_rest = RigidRotor {
        initial_position: 0.0,
        initial_velocity: 0.0,
        ..rotor.clone()
    };
    let truth = |x: f64| rotor.disturbance.value(f64::INFINITY, x);
    let orders = disturbance_orders(rotor);
    // A calibration is a pure function of its inputs, and the slow part of reading a
    // scenario: the suite's cases share their rotor and loop, so each procedure runs once.
    let key = format!(
        "{source:?}|{at_rest:?}|{pi:?}|{sensor:?}|{}|{sample_time}",
        use_.persist
    );
    let cached = CACHE
        .lock()
        .ok()
        .and_then(|c| c.get(&key).cloned())
        .filter(|_| !matches!(source, TableSource::File(_)));
    let (entries, first, firmware_read, time, table_bytes, persisted) = match cached {
        Some(c) => c,
        None => {
            let c = measure(source, use_, &at_rest, pi, sensor, &truth, &orders)?;
            if !matches!(source, TableSource::File(_))
                && let Ok(mut cache) = CACHE.lock()
            {
                cache.insert(key, c.clone());
            }
            c
        }
    };
    let interpolation = use_.interpolation.unwrap_or(firmware_read);
    let n = entries.len().max(1) as f64;
    let spacing = std::f64::consts::TAU / n;
    // A file's truncated bins are centred on their samples; a calibrated table's entries
    // are the bins' own (their first angle is 0 and the procedure's read is theirs).
    let centre = match (source, interpolation) {
        (TableSource::File(_), Interpolation::Truncate) => -0.5 * spacing,
        (_, Interpolation::Truncate) if firmware_read != Interpolation::Truncate => -0.5 * spacing,
        _ => 0.0,
    };
    let mut params = if use_.latency_compensated {
        LookupTableParams::latency_compensated(interpolation, sample_time)
    } else {
        LookupTableParams::firmware(interpolation)
    };
    params.offset = first + centre + use_.zero_shift;
    let table = LookupTable::new(entries, params)
        .map_err(|e| SetupError::Table(format!("the table is invalid: {e}")))?;
    let error = table_error(&table, &truth, &orders);
    Ok(PreparedTable {
        table,
        calibration_time: time,
        error,
        table_bytes,
        persisted,
    })
}

/// What a source gives before the read is laid out: the entries, their first angle, the
/// firmware's read, the calibration time, the stored bytes and the persisted file.
type Measured = (
    Vec<f64>,
    f64,
    Interpolation,
    Option<f64>,
    usize,
    Option<(String, String)>,
);

/// The calibrations already run in this process, by their inputs.
static CACHE: std::sync::LazyLock<std::sync::Mutex<std::collections::HashMap<String, Measured>>> =
    std::sync::LazyLock::new(Default::default);

fn measure(
    source: &TableSource,
    use_: &TableUse,
    at_rest: &RigidRotor,
    pi: &PiConfig<f64>,
    sensor: SensorConfig,
    truth: &dyn Fn(f64) -> f64,
    orders: &[u32],
) -> Result<Measured, SetupError> {
    Ok(match source {
        TableSource::Odrive(settings) => {
            let c = odrive::calibrate(at_rest, settings, truth, orders)?;
            let bytes = c.table.len() * 4;
            let text = odrive::map_json(&c);
            let entries = match (&text, use_.persist) {
                (Some(text), true) => reload(text, "odrive-cogging-map.json")?.0,
                // A map of another size is not ODrive's: it persists as f32 values.
                (None, true) => c.table.iter().map(|&v| f64::from(v as f32)).collect(),
                (_, false) => c.table.clone(),
            };
            let persisted = text.map(|t| ("odrive-cogging-map.json".to_owned(), t));
            (
                entries,
                0.0,
                c.interpolation,
                Some(c.time),
                bytes,
                persisted,
            )
        }
        TableSource::Moteus(settings) => {
            let run = moteus::calibrate(
                at_rest,
                pi,
                PiState::default(),
                sensor,
                settings,
                truth,
                orders,
            )?;
            let text = run.cfg();
            let entries = if use_.persist {
                reload(&text, "moteus-cogging.cfg")?.0
            } else {
                run.calibration.table.clone()
            };
            let bytes = run.codes.len() + 4;
            (
                entries,
                0.0,
                run.calibration.interpolation,
                Some(run.calibration.time),
                bytes,
                Some(("moteus-cogging.cfg".to_owned(), text)),
            )
        }
        TableSource::File(path) => {
            let file = table_format::read_file(path)?;
            let grid = table_format::grid(&file.samples).map_err(|e| {
                SetupError::Table(format!("{}:{}: {}", path.display(), e.line, e.message))
            })?;
            let read = match file.format {
                Format::Odrive => Interpolation::Truncate,
                Format::Csv | Format::Moteus => Interpolation::Linear,
            };
            let bytes = match file.format {
                Format::Moteus => grid.entries.len() + 4,
                Format::Csv | Format::Odrive => grid.entries.len() * 4,
            };
            (grid.entries, grid.first, read, None, bytes, None)
        }
    })
}

/// The entries of a persisted table read back (and their first angle).
fn reload(text: &str, name: &str) -> Result<(Vec<f64>, f64), SetupError> {
    let bad = |line: usize, message: String| SetupError::Table(format!("{name}:{line}: {message}"));
    let samples = match table_format::detect(text) {
        Some(Format::Odrive) => table_format::read_odrive_json(text),
        Some(Format::Moteus) => table_format::read_moteus_cfg(text),
        Some(Format::Csv) => table_format::read_table_csv(text),
        None => return Err(bad(1, "not a table".into())),
    }
    .map_err(|e| bad(e.line, e.message))?;
    let grid = table_format::grid(&samples).map_err(|e| bad(e.line, e.message))?;
    Ok((grid.entries, grid.first))
}

/// The orders of a rotor's position disturbance (for the table's per-order error).
pub fn disturbance_orders(rotor: &RigidRotor) -> Vec<u32> {
    use crate::disturbance::Disturbance;
    match &rotor.disturbance {
        Disturbance::Position(s) | Disturbance::SwitchedPosition { series: s, .. } => {
            s.harmonics.iter().map(|h| h.order).collect()
        }
        Disturbance::None | Disturbance::Time { .. } => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::disturbance::{Disturbance, HarmonicSeries};
    use eccentric::pi::PiParams;

    const J: f64 = 0.0022;

    fn rotor() -> RigidRotor {
        RigidRotor {
            inertia: J,
            disturbance: Disturbance::Position(HarmonicSeries::from_terms(
                1.0,
                &[(12, 0.02, 0.3), (18, 0.01, -1.1)],
            )),
            initial_position: 0.0,
            initial_velocity: 0.0,
        }
    }

    fn pi() -> PiConfig<f64> {
        PiConfig::new(PiParams {
            kp: 50.0 * J,
            ki: 400.0 * J,
            inertia: J,
            sample_time: 1e-3,
            output_limit: f64::INFINITY,
        })
        .unwrap()
    }

    fn use_(interpolation: Option<Interpolation>, zero_shift: f64) -> TableUse {
        TableUse {
            interpolation,
            latency_compensated: false,
            zero_shift,
            persist: true,
        }
    }

    /// An exact table of −d in a file, read back in every layout: its error is that of the
    /// read alone, and a zero shift costs what the misalignment predicts.
    #[test]
    fn a_file_table_lands_where_it_was_sampled_and_a_shift_costs_its_misalignment() {
        let dir = tempfile::tempdir().unwrap();
        let r = rotor();
        let n = 3600;
        let samples: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let x = std::f64::consts::TAU * i as f64 / n as f64;
                (x, -r.disturbance.value(0.0, x))
            })
            .collect();
        let path = dir.path().join("table.csv");
        table_format::write_file(&path, &table_format::table_csv(&samples)).unwrap();
        let source = TableSource::File(path);
        let sensor = SensorConfig::default();
        // A centred step read errs by a uniform shift of ±Δ/2: order k keeps
        // k Δ/√12 of its amplitude (RMS), to first order.
        let dx = std::f64::consts::TAU / n as f64;
        let step = |k: f64| (k * dx).powi(2) / 12.0;
        let stepped = ((0.02f64.powi(2) * step(12.0) + 0.01f64.powi(2) * step(18.0))
            / (0.02f64.powi(2) + 0.01f64.powi(2)))
        .sqrt();
        for (read, want, tolerance) in [
            (Interpolation::Linear, 0.0, 1e-4),
            (Interpolation::Nearest, stepped, 0.02 * stepped),
            (Interpolation::Truncate, stepped, 0.02 * stepped),
        ] {
            let p = prepare(&source, &use_(Some(read), 0.0), &r, &pi(), sensor, 1e-3).unwrap();
            assert!(
                (p.error.relative - want).abs() < tolerance,
                "{read:?}: {} vs {want}",
                p.error.relative
            );
            assert_eq!((p.table_bytes, p.calibration_time), (4 * n, None));
        }
        // Shifted by δ: order k keeps |e^{−jkδ} − 1| = 2|sin(kδ/2)| of its amplitude.
        let delta = 0.05;
        let p = prepare(&source, &use_(None, delta), &r, &pi(), sensor, 1e-3).unwrap();
        let lost = |a: f64, k: f64| (a * 2.0 * (k * delta / 2.0).sin()).powi(2);
        let want =
            ((lost(0.02, 12.0) + lost(0.01, 18.0)) / (0.02f64.powi(2) + 0.01f64.powi(2))).sqrt();
        assert!(
            (p.error.relative - want).abs() < 1e-3 * want,
            "{} vs {want}",
            p.error.relative
        );
        // A missing file names itself.
        let e = prepare(
            &TableSource::File(dir.path().join("none.csv")),
            &use_(None, 0.0),
            &r,
            &pi(),
            sensor,
            1e-3,
        )
        .unwrap_err();
        assert!(e.to_string().contains("none.csv"), "{e}");
    }

    /// moteus's procedure persisted as its configuration lines and loaded back is the
    /// table the procedure produced (the codes and scale are what it stores).
    #[test]
    fn a_persisted_moteus_table_is_the_calibrated_one() {
        let r = rotor();
        let settings = MoteusCalibration::script(14);
        let sensor = SensorConfig::default();
        let with = prepare(
            &TableSource::Moteus(settings),
            &use_(None, 0.0),
            &r,
            &pi(),
            sensor,
            1e-3,
        )
        .unwrap();
        let without = prepare(
            &TableSource::Moteus(settings),
            &TableUse {
                persist: false,
                ..use_(None, 0.0)
            },
            &r,
            &pi(),
            sensor,
            1e-3,
        )
        .unwrap();
        // The firmware multiplies code and scale in f32; read back, they multiply in f64.
        for (a, b) in with.table.entries().iter().zip(without.table.entries()) {
            assert!((a - b).abs() <= 1e-6 * b.abs(), "{a} vs {b}");
        }
        assert_eq!(with.table_bytes, 1028);
        assert_eq!(with.calibration_time, Some(settings.duration()));
        let (name, text) = with.persisted.unwrap();
        assert_eq!(name, "moteus-cogging.cfg");
        assert!(text.starts_with("conf set motor.cogging_dq_scale "));
    }
}
