//! # Anticogging tables in the firmware's formats: one reader and one writer per format
//!
//! A lookup table ([`eccentric::lookup_table`]) lives in drive firmware as its
//! configuration: ODrive keeps a `float[3600]` (`cogging_map`), moteus 1024 `int8` codes
//! and a `float` scale. `eccentric identify` exports an identified `d(x)` in these
//! formats, the simulated calibrations ([`crate::calibration`]) persist the tables they
//! measure in them, and a scenario's lookup table loads any of them (`calibration =
//! "file"`): this module is the one place the formats are written and read.
//!
//! Every table holds the *compensating* torque, the value the firmware adds to the
//! command: `t(x) ≈ −d_plant(x)` for the simulator's plant `J dv/dt = u + d_plant(x)`,
//! which is identify's `d(x)` (the periodic part of the logged torque). A reader returns
//! the table as `(angle, value)` samples: the angle (rad) the value belongs to, so that a
//! table read back lands where it was measured.
//!
//! | format | file | entries, angle of entry `i` | value |
//! |---|---|---|---|
//! | [`Format::Csv`] | `table.csv` | any number `N` of rows `angle,value` with a header; the angles the file gives | shortest `f64` text: exact |
//! | [`Format::Odrive`] | `odrive-cogging-map.json` | 3600 in index order, `cogging_map[i]` acting on `[i, i+1)/3600` of a turn; the sample is at the bin's middle, `2π(i + ½)/3600` | `f32` |
//! | [`Format::Moteus`] | `moteus-cogging.cfg` | 1024, `2π i/1024` (read by linear interpolation) | `int8` code × `motor.cogging_dq_scale` |
//!
//! **ODrive** (firmware 0.5.x, `Firmware/MotorControl/controller.cpp`): each control
//! cycle adds `cogging_map[mod((int)(pos_estimate · 3600), 3600)]` to the torque
//! setpoint, no interpolation. The JSON keeps the 3600 values with the unit and a
//! sentence on the indexing; the reader needs only `cogging_map`.
//!
//! **moteus** (`utils/compensate_cogging.py`, `fw/bldc_servo.cc`): the firmware adds
//! `scale · table[i]`, interpolated linearly between `i = ⌊1024 p⌋` and `i + 1`, to the q
//! current. The writer emits the `conf set motor.cogging_dq_scale …` and `conf set
//! motor.cogging_dq_comp.<i> …` lines and `conf write`, for `moteus_tool
//! --write-config`; the reader also takes the `KEY VALUE` lines `conf get` and a dumped
//! configuration print (other keys are skipped, so a whole configuration file is read).
//! The scale is read as written (the firmware rounds it to `float`, 6·10⁻⁸ relative).
//!
//! A file of a table is one of the three: [`read_file`] recognises it from its content
//! (a JSON object, a CSV header `angle,value`, or `motor.cogging_dq_*` lines) and reports
//! errors with the file and the line; [`write_file`] writes through `<path>.partial`,
//! renamed into place when complete, so a failed write never leaves a file that looks
//! complete. [`grid`] checks that samples lie on a table's uniform grid and returns the
//! entries in index order.

use std::f64::consts::TAU;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// An `(angle, value)` sample of a table: the angle (rad) and the compensating torque.
pub type Sample = (f64, f64);

/// Entries of ODrive's cogging map.
pub const ODRIVE_ENTRIES: usize = 3600;
/// Entries of moteus's cogging table.
pub const MOTEUS_ENTRIES: usize = 1024;

/// The indexing sentence of an ODrive map whose values are `d(x)` at the bins' middles
/// (what `eccentric identify` writes).
pub const ODRIVE_MIDPOINT_INDEXING: &str = "entry i is added to the torque setpoint while the encoder position is in [i, i+1)/3600 of a turn; its value is d(x) at the middle, 2π(i+½)/3600 rad";

/// The indexing sentence of an ODrive map measured as ODrive's own calibration measures
/// it: the torque that holds the rotor at each bin's start.
pub const ODRIVE_CALIBRATED_INDEXING: &str = "entry i is added to the torque setpoint while the encoder position is in [i, i+1)/3600 of a turn; its value is the holding torque measured at the bin's start, 2πi/3600 rad (ODrive's anticogging_calibration)";

/// Which firmware format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `table.csv`: `angle,value` rows with a header.
    Csv,
    /// ODrive's 3600 `float` values, as JSON.
    Odrive,
    /// moteus's `motor.cogging_dq_scale` and `motor.cogging_dq_comp.<i>` lines.
    Moteus,
}

impl Format {
    /// A short name for messages (`table.csv`, `ODrive map`, `moteus configuration`).
    pub fn name(self) -> &'static str {
        match self {
            Format::Csv => "table.csv",
            Format::Odrive => "ODrive map",
            Format::Moteus => "moteus configuration",
        }
    }
}

/// Why a table's text could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct ReadError {
    /// 1-based line (0 for the whole file).
    pub line: usize,
    /// What is wrong, naming the field or key.
    pub message: String,
}

fn err(line: usize, message: impl Into<String>) -> ReadError {
    ReadError {
        line,
        message: message.into(),
    }
}

/// `table.csv` of `samples`: the header `angle,value`, then one sample a line, each
/// number in the shortest text that reads back to the same `f64`.
pub fn table_csv(samples: &[Sample]) -> String {
    let mut s = String::with_capacity(samples.len() * 40 + 12);
    s.push_str("angle,value\n");
    let mut a = ryu::Buffer::new();
    let mut b = ryu::Buffer::new();
    for (x, v) in samples {
        let _ = writeln!(s, "{},{}", a.format(*x), b.format(*v));
    }
    s
}

/// Reads `table.csv` (header `angle,value`, then one sample a line; blank lines skipped).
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
        let parse = |s: &str, field: &str| {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(i + 1, format!("{field}: `{s}` is not a finite number")))
        };
        out.push((parse(a, "angle")?, parse(v, "value")?));
    }
    if out.is_empty() {
        return Err(err(0, "the table has no rows"));
    }
    Ok(out)
}

/// ODrive's map as JSON: the 3600 `f32` values in index order, with the `unit` of the
/// values and the sentence `indexing` that says what each entry is
/// ([`ODRIVE_MIDPOINT_INDEXING`], [`ODRIVE_CALIBRATED_INDEXING`]).
pub fn odrive_json(values: &[f32], unit: &str, indexing: &str) -> String {
    let v = serde_json::json!({
        "format": "ODrive 0.5 controller.config.anticogging.cogging_map",
        "entries": values.len(),
        "unit": unit,
        "indexing": indexing,
        "cogging_map": values,
    });
    serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
}

/// Reads an ODrive map JSON back: samples at the bins' middles, `2π(i + ½)/3600`.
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
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(0, format!("cogging_map[{i}] is not a finite number")))?;
            Ok((TAU * (i as f64 + 0.5) / ODRIVE_ENTRIES as f64, value))
        })
        .collect()
}

/// A table as moteus stores it.
#[derive(Debug, Clone, PartialEq)]
pub struct MoteusTable {
    /// `motor.cogging_dq_scale` (the value's unit per code).
    pub scale: f64,
    /// `motor.cogging_dq_comp`, 1024 codes.
    pub codes: Vec<i8>,
}

impl MoteusTable {
    /// The samples the firmware reads: `scale · code` at `2π i/1024`.
    pub fn samples(&self) -> Vec<Sample> {
        let n = self.codes.len() as f64;
        self.codes
            .iter()
            .enumerate()
            .map(|(i, &c)| (TAU * i as f64 / n, self.scale * f64::from(c)))
            .collect()
    }
}

/// The `conf set` lines that load `codes` and `scale` into moteus, then `conf write`.
pub fn moteus_cfg(scale: f64, codes: &[i8]) -> String {
    let mut s = String::with_capacity(codes.len() * 36 + 64);
    let mut b = ryu::Buffer::new();
    let _ = writeln!(s, "conf set motor.cogging_dq_scale {}", b.format(scale));
    for (i, v) in codes.iter().enumerate() {
        let _ = writeln!(s, "conf set motor.cogging_dq_comp.{i} {v}");
    }
    s.push_str("conf write\n");
    s
}

/// Reads moteus's table: `conf set KEY VALUE` or `KEY VALUE` lines of the keys
/// `motor.cogging_dq_scale` and `motor.cogging_dq_comp.<i>` (each exactly once; every
/// index 0 … 1023), skipping `conf write`, blank lines, `#` comments and other keys.
pub fn read_moteus_table(text: &str) -> Result<MoteusTable, ReadError> {
    let mut scale = None;
    let mut codes: Vec<Option<i8>> = vec![None; MOTEUS_ENTRIES];
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') || line == "conf write" {
            continue;
        }
        let mut w = line.split_whitespace().peekable();
        if w.peek() == Some(&"conf") {
            w.next();
            if w.next() != Some("set") {
                return Err(err(i + 1, format!("`{line}` is not `conf set KEY VALUE`")));
            }
        }
        let Some(key) = w.next() else { continue };
        if !key.starts_with("motor.cogging_dq_") {
            continue;
        }
        let (Some(value), None) = (w.next(), w.next()) else {
            return Err(err(i + 1, format!("`{key}` needs exactly one value")));
        };
        if key == "motor.cogging_dq_scale" {
            if scale.is_some() {
                return Err(err(i + 1, format!("`{key}` is given twice")));
            }
            scale = Some(
                value
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && *v >= 0.0)
                    .ok_or_else(|| {
                        err(
                            i + 1,
                            format!("`{key}`: `{value}` is not a finite scale ≥ 0"),
                        )
                    })?,
            );
        } else if let Some(idx) = key.strip_prefix("motor.cogging_dq_comp.") {
            let idx: usize = idx
                .parse()
                .ok()
                .filter(|k| *k < MOTEUS_ENTRIES)
                .ok_or_else(|| err(i + 1, format!("`{key}`: the index must be 0 … 1023")))?;
            if codes[idx].is_some() {
                return Err(err(i + 1, format!("`{key}` is given twice")));
            }
            codes[idx] = Some(
                value
                    .parse::<i8>()
                    .map_err(|_| err(i + 1, format!("`{key}`: `{value}` is not an int8")))?,
            );
        } else {
            return Err(err(i + 1, format!("unknown cogging key `{key}`")));
        }
    }
    let scale = scale.ok_or_else(|| err(0, "no motor.cogging_dq_scale"))?;
    let codes = codes
        .into_iter()
        .enumerate()
        .map(|(i, c)| c.ok_or_else(|| err(0, format!("motor.cogging_dq_comp.{i} is missing"))))
        .collect::<Result<Vec<i8>, _>>()?;
    Ok(MoteusTable { scale, codes })
}

/// Reads a moteus `.cfg` back into samples at `2π i/1024` (value `scale · table[i]`).
pub fn read_moteus_cfg(text: &str) -> Result<Vec<Sample>, ReadError> {
    read_moteus_table(text).map(|t| t.samples())
}

/// A table file as read: its format and its samples.
#[derive(Debug, Clone, PartialEq)]
pub struct TableFile {
    /// The format recognised.
    pub format: Format,
    /// The samples, in the file's order.
    pub samples: Vec<Sample>,
}

/// Why a table file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum TableFileError {
    /// A file-system operation failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The file's content is not a valid table.
    #[error("{}:{line}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 for the file as a whole).
        line: usize,
        /// What is wrong.
        message: String,
    },
}

impl TableFileError {
    fn invalid(path: &Path, e: ReadError) -> Self {
        TableFileError::Invalid {
            path: path.to_owned(),
            line: e.line,
            message: e.message,
        }
    }
}

/// Which format `text` is in, from its content: a JSON object (ODrive), a first line
/// `angle,value` (CSV), or any `motor.cogging_dq_` key (moteus).
pub fn detect(text: &str) -> Option<Format> {
    let first = text.lines().find(|l| !l.trim().is_empty())?;
    if first.trim_start().starts_with('{') {
        Some(Format::Odrive)
    } else if first.split(',').map(str::trim).eq(["angle", "value"]) {
        Some(Format::Csv)
    } else if text.contains("motor.cogging_dq_") {
        Some(Format::Moteus)
    } else {
        None
    }
}

/// The largest table file read: 64 MiB, about two million entries of `table.csv`.
pub const MAX_TABLE_BYTES: u64 = 64 << 20;

/// Reads a table file in whichever of the three formats it is.
pub fn read_file(path: &Path) -> Result<TableFile, TableFileError> {
    // Through the scenario's reader: a device or a FIFO named as a table must not hang
    // the run or fill the memory (issue 11).
    let text =
        crate::scenario::read_input(path, MAX_TABLE_BYTES).map_err(|m| TableFileError::Io {
            path: path.to_owned(),
            source: std::io::Error::other(m),
        })?;
    let format = detect(&text).ok_or_else(|| {
        TableFileError::invalid(
            path,
            err(
                1,
                "not a table: expected a table.csv (header `angle,value`), an ODrive map \
                 (JSON with `cogging_map`) or moteus configuration lines \
                 (`motor.cogging_dq_scale`, `motor.cogging_dq_comp.<i>`)",
            ),
        )
    })?;
    let samples = match format {
        Format::Csv => read_table_csv(&text),
        Format::Odrive => read_odrive_json(&text),
        Format::Moteus => read_moteus_cfg(&text),
    }
    .map_err(|e| TableFileError::invalid(path, e))?;
    Ok(TableFile { format, samples })
}

/// Writes `text` to `path` through `<path>.partial`, renamed into place when complete.
pub fn write_file(path: &Path, text: &str) -> Result<(), TableFileError> {
    let io = |p: &Path| {
        let p = p.to_owned();
        move |source| TableFileError::Io { path: p, source }
    };
    let mut partial = path.as_os_str().to_owned();
    partial.push(".partial");
    let partial = PathBuf::from(partial);
    if let Err(e) = std::fs::write(&partial, text) {
        let _ = std::fs::remove_file(&partial);
        return Err(io(&partial)(e));
    }
    std::fs::rename(&partial, path).map_err(|e| {
        let _ = std::fs::remove_file(&partial);
        io(path)(e)
    })
}

/// A table's entries on its uniform grid over one revolution.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The values in index order.
    pub entries: Vec<f64>,
    /// The angle of entry 0 (rad), in `[0, 2π/N)`; entry `i` is at `first + 2π i/N`.
    pub first: f64,
}

impl Grid {
    /// The spacing `Δ = 2π/N` (rad).
    pub fn spacing(&self) -> f64 {
        TAU / self.entries.len() as f64
    }
}

/// Checks that `samples` (in order) lie on a uniform grid of `N = samples.len()` points
/// over one revolution, `x_i = x_0 + 2π i/N` with `0 ≤ x_0 < 2π/N`, to `10⁻⁶` of the
/// spacing; the first sample off it is refused by its index (`line` is then the index
/// plus 2, the file's line for a table.csv).
pub fn grid(samples: &[Sample]) -> Result<Grid, ReadError> {
    let n = samples.len();
    if n == 0 {
        return Err(err(0, "the table has no entries"));
    }
    let dx = TAU / n as f64;
    let first = samples[0].0;
    let tolerance = 1e-6 * dx;
    if !(first > -tolerance && first < dx - tolerance) {
        return Err(err(
            2,
            format!("angle: the first entry must lie in [0, 2π/N) = [0, {dx}) rad, not {first}"),
        ));
    }
    for (i, (x, _)) in samples.iter().enumerate() {
        let want = first + i as f64 * dx;
        if (x - want).abs() > tolerance {
            return Err(err(
                i + 2,
                format!(
                    "angle: entry {i} of {n} must be at {want} rad (a uniform grid over one revolution), not {x}"
                ),
            ));
        }
    }
    Ok(Grid {
        entries: samples.iter().map(|(_, v)| *v).collect(),
        first: first.max(0.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn d(x: f64) -> f64 {
        0.02 * (12.0 * x + 0.3).cos() - 0.007 * (36.0 * x).sin()
    }

    fn samples(n: usize, first: f64) -> Vec<Sample> {
        (0..n)
            .map(|i| {
                let x = first + TAU * i as f64 / n as f64;
                (x, d(x))
            })
            .collect()
    }

    #[test]
    fn csv_round_trips_exactly() {
        for n in [1, 7, 1024] {
            let s = samples(n, 0.0);
            assert_eq!(read_table_csv(&table_csv(&s)).unwrap(), s);
        }
    }

    #[test]
    fn odrive_round_trips_to_float_at_the_bin_middles() {
        let s = samples(ODRIVE_ENTRIES, TAU / 7200.0);
        let values: Vec<f32> = s.iter().map(|(_, v)| *v as f32).collect();
        let back =
            read_odrive_json(&odrive_json(&values, "N m", ODRIVE_MIDPOINT_INDEXING)).unwrap();
        for ((x, v), (bx, bv)) in s.iter().zip(&back) {
            assert!((x - bx).abs() < 1e-12);
            assert_eq!(*bv, f64::from(*v as f32));
        }
        assert!(read_odrive_json("{\"cogging_map\": [1, 2]}").is_err());
        assert!(read_odrive_json("[1, 2]").is_err());
    }

    #[test]
    fn moteus_round_trips_and_reads_a_whole_dumped_configuration() {
        let t = MoteusTable {
            scale: 0.0123,
            codes: (0..MOTEUS_ENTRIES)
                .map(|i| (((i * 7) % 255) as i32 - 127) as i8)
                .collect(),
        };
        assert_eq!(
            read_moteus_table(&moteus_cfg(t.scale, &t.codes)).unwrap(),
            t
        );
        // `conf get` lines, reversed, among other keys of a configuration dump.
        let mut text = String::from("servo.pid_position.kp 4\nid.id 1\n# a comment\n");
        for line in moteus_cfg(t.scale, &t.codes).lines().rev() {
            if let Some(rest) = line.strip_prefix("conf set ") {
                text.push_str(rest);
                text.push('\n');
            }
        }
        assert_eq!(read_moteus_table(&text).unwrap(), t);
        let s = read_moteus_cfg(&text).unwrap();
        assert_eq!(s[1], (TAU / 1024.0, 0.0123 * -120.0));
    }

    #[test]
    fn bad_tables_name_the_line_and_the_field() {
        let line = |r: Result<Vec<Sample>, ReadError>| r.unwrap_err().line;
        assert_eq!(line(read_table_csv("x,y\n0,1\n")), 1);
        let e = read_table_csv("angle,value\n0,1\n3.1,nan\n").unwrap_err();
        assert_eq!(e.line, 3);
        assert!(e.message.starts_with("value:"), "{e}");
        assert_eq!(line(read_table_csv("angle,value\n0,1,2\n")), 2);
        assert_eq!(line(read_table_csv("angle,value\n")), 0);
        let m = |text: &str| read_moteus_table(text).unwrap_err();
        assert_eq!(m("motor.cogging_dq_comp.3 300\n").line, 1);
        assert_eq!(m("motor.cogging_dq_comp.1024 1\n").line, 1);
        assert_eq!(m("conf get motor.cogging_dq_scale 1\n").line, 1);
        assert_eq!(
            m("motor.cogging_dq_scale 0.1\nmotor.cogging_dq_scale 0.2\n").line,
            2
        );
        assert!(m("motor.cogging_dq_comp.0 1\n").message.contains("scale"));
        assert!(
            m("conf set motor.cogging_dq_scale 0.1\n")
                .message
                .contains("cogging_dq_comp.0 is missing")
        );
    }

    #[test]
    fn the_grid_is_checked_and_ordered() {
        let g = grid(&samples(360, 0.0)).unwrap();
        assert_eq!(g.entries.len(), 360);
        assert_eq!(g.first, 0.0);
        let half = grid(&samples(3600, TAU / 7200.0)).unwrap();
        assert!((half.first - TAU / 7200.0).abs() < 1e-15);
        let mut off = samples(100, 0.0);
        off[40].0 += 1e-3;
        assert_eq!(grid(&off).unwrap_err().line, 42);
        assert_eq!(grid(&samples(100, 0.07)).unwrap_err().line, 2);
        let mut short = samples(100, 0.0);
        short.pop();
        assert!(grid(&short).is_err(), "99 samples of a 100-point grid");
    }

    #[test]
    fn files_are_recognised_by_their_content() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("t.csv");
        write_file(&csv, &table_csv(&samples(16, 0.0))).unwrap();
        assert!(!dir.path().join("t.csv.partial").exists());
        let f = read_file(&csv).unwrap();
        assert_eq!((f.format, f.samples.len()), (Format::Csv, 16));
        let json = dir.path().join("map.json");
        let values = vec![0.5f32; ODRIVE_ENTRIES];
        write_file(
            &json,
            &odrive_json(&values, "A", ODRIVE_CALIBRATED_INDEXING),
        )
        .unwrap();
        assert_eq!(read_file(&json).unwrap().format, Format::Odrive);
        let cfg = dir.path().join("m.cfg");
        write_file(&cfg, &moteus_cfg(0.1, &[1; MOTEUS_ENTRIES])).unwrap();
        assert_eq!(read_file(&cfg).unwrap().format, Format::Moteus);
        let other = dir.path().join("x.txt");
        std::fs::write(&other, "hello\n").unwrap();
        let e = read_file(&other).unwrap_err().to_string();
        assert!(e.contains("x.txt:1: not a table"), "{e}");
        std::fs::write(&other, "angle,value\n0,x\n").unwrap();
        let e = read_file(&other).unwrap_err().to_string();
        assert!(e.contains("x.txt:2: value:"), "{e}");
        assert!(matches!(
            read_file(&dir.path().join("missing.csv")),
            Err(TableFileError::Io { .. })
        ));
        assert!(matches!(
            write_file(&dir.path().join("no-dir").join("t.csv"), "x"),
            Err(TableFileError::Io { .. })
        ));
    }
}
