//! Exports of the identified `d(x)` in the forms firmware loads, and their readers.
//!
//! Every table holds `d(x)`, the periodic part of the torque column: the value a
//! feedforward *adds* to the command (see [`super`] for the sign). The readers turn a
//! file back into `(angle, value)` samples, so that a lookup-table compensator can load
//! them (`calibration = "file"`); each round-trips to the format's quantisation (tested).
//!
//! | export | file | entries, angle of entry `i` | value |
//! |---|---|---|---|
//! | table | `table.csv` | `--bins` rows `angle,value`, `2π i/N` | `d(x)`, shortest `f64` text (exact) |
//! | ODrive | `odrive-cogging-map.json` | 3600, acting on `[i, i+1)/3600` of a turn, so `2π(i + ½)/3600` | `f32` |
//! | moteus | `moteus-cogging.cfg` | 1024, `2π i/1024` (interpolated linearly between entries) | `int8` times `motor.cogging_dq_scale` |
//! | C | `cogging_table.h` | `--bins`, `2π i/N` | `float` |
//! | scenario | `disturbance.toml` | the harmonics | the simulator's `d_plant = −d(x)` |
//!
//! **ODrive** (firmware 0.5.x, `odriverobotics/ODrive`, `Firmware/MotorControl/controller.cpp`
//! and `controller.hpp`): `controller.config.anticogging.cogging_map` is a `float[3600]`;
//! each control cycle adds `cogging_map[floor(pos_estimate / (1/3600)) mod 3600]` to the
//! torque setpoint (`pos_estimate` in turns of the motor's encoder; no interpolation),
//! in N m since 0.5 (in A, indexed by encoder counts, before). The firmware fills the map
//! by its own calibration and keeps it in NVM with `save_configuration()`
//! (`docs/anticogging.md`: v0.5.1+, loaded at start-up with `pre_calibrated = True`);
//! stock odrivetool reads an entry with `axis.controller.get_anticogging_value(index)`
//! but has no call to write one, so loading a map needs a firmware with such a setter.
//! The JSON keeps the 3600 values in index order with the unit and the indexing.
//!
//! **moteus** (`mjbots/moteus`, `utils/compensate_cogging.py` and `fw/bldc_servo.cc`):
//! `motor.cogging_dq_comp` is `int8_t[1024]` and `motor.cogging_dq_scale` a float; the
//! firmware adds `scale · table[i]`, interpolated linearly between `i = ⌊1024 p⌋` and
//! `i + 1` (`p ∈ [0, 1)` the commutation encoder's fraction of a turn), to the q-axis
//! current in A. The tool sets `scale = max|value|/127` and `table[i] = int(value/scale)`
//! and writes them with `conf set motor.cogging_dq_scale …`, `conf set
//! motor.cogging_dq_comp.<i> …`, then `conf write`; the exported `.cfg` has those lines,
//! to send with `moteus_tool -t ID --write-config moteus-cogging.cfg`. Here `table[i]`
//! is rounded to the nearest integer (error ≤ scale/2) rather than truncated, and the
//! value is `d(x)` divided by `--torque-constant` (moteus wants amperes: give the torque
//! constant when the log is in N m, and none when it is a current already).

use super::model::Fit;
use std::f64::consts::TAU;
use std::fmt::Write as _;

/// An `(angle, value)` sample of `d(x)`.
pub type Sample = (f64, f64);

/// Entries of ODrive's cogging map.
pub const ODRIVE_ENTRIES: usize = 3600;
/// Entries of moteus's cogging table.
pub const MOTEUS_ENTRIES: usize = 1024;

/// Why an export could not be read back.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct ReadError {
    /// 1-based line (0 for the whole file).
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

fn err(line: usize, message: impl Into<String>) -> ReadError {
    ReadError {
        line,
        message: message.into(),
    }
}

/// `table.csv`: `angle,value`, `n` rows, angle `2π i/n`.
pub fn table_csv(fit: &Fit, n: usize) -> String {
    let mut s = String::with_capacity(n * 40);
    s.push_str("angle,value\n");
    let mut a = ryu::Buffer::new();
    let mut b = ryu::Buffer::new();
    for i in 0..n {
        let x = TAU * i as f64 / n as f64;
        let _ = writeln!(s, "{},{}", a.format(x), b.format(fit.disturbance(x)));
    }
    s
}

/// Reads `table.csv` (header `angle,value`, then one sample a line).
pub fn read_table_csv(text: &str) -> Result<Vec<Sample>, ReadError> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.split(',').map(str::trim).eq(["angle", "value"]) => {}
        _ => return Err(err(1, "the header must be `angle,value`")),
    }
    let mut out = Vec::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let mut f = line.split(',').map(str::trim);
        let (Some(a), Some(v), None) = (f.next(), f.next(), f.next()) else {
            return Err(err(i + 1, "a row is `angle,value`"));
        };
        let parse = |s: &str| {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(i + 1, format!("`{s}` is not a finite number")))
        };
        out.push((parse(a)?, parse(v)?));
    }
    if out.is_empty() {
        return Err(err(0, "the table has no rows"));
    }
    Ok(out)
}

/// ODrive's map as JSON: 3600 `f32` values in index order.
pub fn odrive_json(fit: &Fit, unit: &str) -> String {
    let values: Vec<f32> = (0..ODRIVE_ENTRIES)
        .map(|i| fit.disturbance(TAU * (i as f64 + 0.5) / ODRIVE_ENTRIES as f64) as f32)
        .collect();
    let v = serde_json::json!({
        "format": "ODrive 0.5 controller.config.anticogging.cogging_map",
        "entries": ODRIVE_ENTRIES,
        "unit": unit,
        "indexing": "entry i is added to the torque setpoint while the encoder position is in [i, i+1)/3600 of a turn; its value is d(x) at the middle, 2π(i+½)/3600 rad",
        "cogging_map": values,
    });
    serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
}

/// Reads the ODrive JSON back: samples at `2π(i + ½)/3600`.
pub fn read_odrive_json(text: &str) -> Result<Vec<Sample>, ReadError> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| err(e.line(), e.to_string()))?;
    let map = v
        .get("cogging_map")
        .and_then(|m| m.as_array())
        .ok_or_else(|| err(0, "no `cogging_map` array"))?;
    if map.len() != ODRIVE_ENTRIES {
        return Err(err(
            0,
            format!(
                "`cogging_map` has {} entries, ODrive's has {ODRIVE_ENTRIES}",
                map.len()
            ),
        ));
    }
    map.iter()
        .enumerate()
        .map(|(i, e)| {
            let value = e
                .as_f64()
                .ok_or_else(|| err(0, format!("cogging_map[{i}] is not a number")))?;
            Ok((TAU * (i as f64 + 0.5) / ODRIVE_ENTRIES as f64, value))
        })
        .collect()
}

/// moteus's scale and `int8` table for `d(x)/torque_constant`.
pub fn moteus_table(fit: &Fit, torque_constant: f64) -> (f64, Vec<i8>) {
    let values: Vec<f64> = (0..MOTEUS_ENTRIES)
        .map(|i| fit.disturbance(TAU * i as f64 / MOTEUS_ENTRIES as f64) / torque_constant)
        .collect();
    let peak = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let scale = peak / 127.0;
    let table = values
        .iter()
        .map(|v| {
            if scale > 0.0 {
                (v / scale).round().clamp(-127.0, 127.0) as i8
            } else {
                0
            }
        })
        .collect();
    (scale, table)
}

/// The `conf set` lines that load the table into moteus.
pub fn moteus_cfg(fit: &Fit, torque_constant: f64) -> String {
    let (scale, table) = moteus_table(fit, torque_constant);
    let mut s = String::with_capacity(MOTEUS_ENTRIES * 36);
    let mut b = ryu::Buffer::new();
    let _ = writeln!(s, "conf set motor.cogging_dq_scale {}", b.format(scale));
    for (i, v) in table.iter().enumerate() {
        let _ = writeln!(s, "conf set motor.cogging_dq_comp.{i} {v}");
    }
    s.push_str("conf write\n");
    s
}

/// Reads a moteus `.cfg` back into samples at `2π i/1024` (value `scale · table[i]`).
pub fn read_moteus_cfg(text: &str) -> Result<Vec<Sample>, ReadError> {
    let mut scale = None;
    let mut table: Vec<Option<i8>> = vec![None; MOTEUS_ENTRIES];
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line == "conf write" {
            continue;
        }
        let mut w = line.split_whitespace();
        let (Some("conf"), Some("set"), Some(key), Some(value), None) =
            (w.next(), w.next(), w.next(), w.next(), w.next())
        else {
            return Err(err(i + 1, format!("`{line}` is not `conf set KEY VALUE`")));
        };
        if key == "motor.cogging_dq_scale" {
            scale = Some(
                value
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| err(i + 1, "the scale is not a finite number"))?,
            );
        } else if let Some(idx) = key.strip_prefix("motor.cogging_dq_comp.") {
            let idx: usize = idx
                .parse()
                .ok()
                .filter(|k| *k < MOTEUS_ENTRIES)
                .ok_or_else(|| err(i + 1, format!("`{key}`: the index must be 0 … 1023")))?;
            table[idx] = Some(
                value
                    .parse::<i8>()
                    .map_err(|_| err(i + 1, format!("`{value}` is not an int8")))?,
            );
        }
    }
    let scale = scale.ok_or_else(|| err(0, "no motor.cogging_dq_scale"))?;
    table
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let v = v.ok_or_else(|| err(0, format!("motor.cogging_dq_comp.{i} is missing")))?;
            Ok((TAU * i as f64 / MOTEUS_ENTRIES as f64, scale * f64::from(v)))
        })
        .collect()
}

/// A C header with `d(x)` at `n` angles `2π i/n`.
pub fn c_header(fit: &Fit, n: usize, unit: &str, source: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "/* Position-periodic disturbance d(x) identified by `eccentric identify` from {source}."
    );
    let _ = writeln!(
        s,
        " * Entry i is d(2*pi*i/{n}) in {unit}: the value a feedforward adds to the command."
    );
    let _ = writeln!(
        s,
        " * d(x) = sum_k A_k cos(k x + phi_k), x the shaft angle in rad. */"
    );
    s.push_str("#ifndef ECCENTRIC_COGGING_TABLE_H\n#define ECCENTRIC_COGGING_TABLE_H\n\n");
    let _ = writeln!(s, "#define ECCENTRIC_COGGING_TABLE_SIZE {n}");
    let _ = writeln!(
        s,
        "static const float eccentric_cogging_table[ECCENTRIC_COGGING_TABLE_SIZE] = {{"
    );
    let mut b = ryu::Buffer::new();
    for i in 0..n {
        let v = fit.disturbance(TAU * i as f64 / n as f64) as f32;
        let text = b.format(v);
        let text = if text.contains(['.', 'e', 'E']) {
            text.to_owned()
        } else {
            format!("{text}.0")
        };
        let _ = writeln!(s, "    {text}f,");
    }
    s.push_str("};\n\n#endif\n");
    s
}

/// `disturbance.toml`: a scenario `[disturbance]` block with the plant's disturbance
/// `d_plant(x) = −d(x) = Σ A_k cos(k x + φ_k + π)`.
pub fn disturbance_toml(fit: &Fit, unit: &str, source: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Identified by `eccentric identify` from {source}.");
    let _ = writeln!(
        s,
        "# The plant's disturbance in the simulator's convention J dv/dt = u + d(x):"
    );
    let _ = writeln!(
        s,
        "# d_plant(x) = -(identified periodic part of the torque), amplitudes in {unit}."
    );
    s.push_str("[disturbance]\nfrequency = 1.0\nharmonics = [\n");
    let mut a = ryu::Buffer::new();
    let mut p = ryu::Buffer::new();
    for h in &fit.harmonics {
        let phase = wrap_pi(h.phase + std::f64::consts::PI);
        let _ = writeln!(
            s,
            "    {{ order = {}, amplitude = {}, phase = {} }},",
            h.order,
            a.format(h.amplitude),
            p.format(phase)
        );
    }
    s.push_str("]\n");
    s
}

/// An angle in `(−π, π]`.
pub fn wrap_pi(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > std::f64::consts::PI { w - TAU } else { w }
}

/// Reads a `disturbance.toml` (or any scenario with a position-domain `[disturbance]`)
/// back into the identified `d(x)`, sampled at `n` angles `2π i/n`: the negative of the
/// plant's disturbance the block describes.
pub fn read_disturbance_toml(text: &str, n: usize) -> Result<Vec<Sample>, ReadError> {
    #[derive(serde::Deserialize)]
    struct Term {
        amplitude: f64,
        #[serde(default)]
        phase: f64,
        order: Option<u32>,
    }
    #[derive(serde::Deserialize)]
    struct Block {
        frequency: f64,
        harmonics: Vec<Term>,
    }
    #[derive(serde::Deserialize)]
    struct File {
        disturbance: Block,
    }
    let f: File = toml::from_str(text).map_err(|e| {
        let line = e.span().map_or(0, |s| {
            text[..s.start.min(text.len())].lines().count().max(1)
        });
        err(line, e.message().to_owned())
    })?;
    let d = f.disturbance;
    Ok((0..n)
        .map(|i| {
            let x = TAU * i as f64 / n as f64;
            let plant: f64 = d
                .harmonics
                .iter()
                .enumerate()
                .map(|(j, h)| {
                    let k = f64::from(h.order.unwrap_or(j as u32 + 1));
                    h.amplitude * (k * d.frequency * x + h.phase).cos()
                })
                .sum();
            (x, -plant)
        })
        .collect())
}
