//! # Saving and loading anticogging tables in the firmware's formats
//!
//! Firmware persists its table: ODrive in its configuration (`cogging_map`, 3600 `float`
//! values, loaded at start-up with `anticogging.pre_calibrated` once the index is found),
//! moteus in its configuration as 1024 `int8` codes and a `float` scale. Three formats:
//!
//! * [`Format::Csv`]: `angle,value` with a header, one row per entry: the entry's angle
//!   (rad, `i · 2π/N`) and its compensating torque (N m). Any number of entries; the
//!   angles must be the uniform grid from 0 (that is what makes it a table).
//! * [`Format::Odrive`]: ODrive's map as a dump of `get_anticogging_value(i)` for
//!   `i = 0 … 3599` gives it: one value per line, in index order, written as `float`
//!   (the firmware's type; values round to `f32` on saving).
//! * [`Format::Moteus`]: moteus's configuration lines as `conf get`/`conf enumerate` print
//!   them and `conf set` takes them: `motor.cogging_dq_scale <float>` and
//!   `motor.cogging_dq_comp.<i> <int8>` for `i = 0 … 1023`; other lines (a whole dumped
//!   configuration) are ignored. The value is `code · scale` in `float`, the torque
//!   constant taken as 1 (the simulator's command is a torque).
//!
//! Reading reports the file, the line and what is wrong; writing goes to `<path>.partial`
//! and is renamed into place when complete, so a failed write never leaves a file that
//! looks complete.
//!
//! `eccentric identify` (another branch) writes exporters of the same three formats; the
//! two modules are to be merged into one.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// ODrive's map size.
pub const ODRIVE_BINS: usize = 3600;
/// moteus's table size.
pub const MOTEUS_BINS: usize = 1024;

/// Which firmware format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `angle,value` rows with a header.
    Csv,
    /// ODrive's 3600 `float` values, one per line.
    Odrive,
    /// moteus's `motor.cogging_dq_scale` and `motor.cogging_dq_comp.<i>` lines.
    Moteus,
}

/// Why a table could not be read or written.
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
    /// The file's content is invalid.
    #[error("{}:{line}: {field}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 for the file as a whole).
        line: usize,
        /// The offending column or key.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The table cannot be written in this format.
    #[error("{}: cannot write this table as {format:?}: {message}", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// The format.
        format: Format,
        /// Why.
        message: String,
    },
}

impl TableFileError {
    /// The line of an [`TableFileError::Invalid`] error.
    pub fn line(&self) -> Option<usize> {
        match self {
            TableFileError::Invalid { line, .. } => Some(*line),
            _ => None,
        }
    }
}

/// A table as moteus stores it.
#[derive(Debug, Clone, PartialEq)]
pub struct MoteusTable {
    /// `motor.cogging_dq_comp`.
    pub codes: Vec<i8>,
    /// `motor.cogging_dq_scale` (N m per code).
    pub scale: f32,
}

impl MoteusTable {
    /// The values the firmware reads, `code · scale` in `float`.
    pub fn values(&self) -> Vec<f64> {
        self.codes
            .iter()
            .map(|&c| f64::from(f32::from(c) * self.scale))
            .collect()
    }
}

fn invalid(path: &Path, line: usize, field: &str, message: impl Into<String>) -> TableFileError {
    TableFileError::Invalid {
        path: path.to_owned(),
        line,
        field: field.to_owned(),
        message: message.into(),
    }
}

/// Writes `text` to `path` through `<path>.partial`.
fn write_atomically(path: &Path, text: &str) -> Result<(), TableFileError> {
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
    std::fs::rename(&partial, path).map_err(io(path))
}

/// Writes a table of compensating torques (N m, entry `i` at `i · 2π/N`) in `format`.
/// ODrive's format needs exactly 3600 entries; moteus's needs a [`MoteusTable`]
/// ([`write_moteus`]).
pub fn write(path: &Path, format: Format, table: &[f64]) -> Result<(), TableFileError> {
    let unsupported = |message: &str| TableFileError::Unsupported {
        path: path.to_owned(),
        format,
        message: message.into(),
    };
    if table.is_empty() || table.iter().any(|v| !v.is_finite()) {
        return Err(unsupported("the table must have finite entries"));
    }
    let mut text = String::new();
    match format {
        Format::Csv => {
            text.push_str("angle,value\n");
            let n = table.len() as f64;
            for (i, v) in table.iter().enumerate() {
                let angle = i as f64 * std::f64::consts::TAU / n;
                let _ = writeln!(
                    text,
                    "{},{}",
                    ryu::Buffer::new().format(angle),
                    ryu::Buffer::new().format(*v)
                );
            }
        }
        Format::Odrive => {
            if table.len() != ODRIVE_BINS {
                return Err(unsupported("ODrive's map has exactly 3600 entries"));
            }
            for v in table {
                let _ = writeln!(text, "{}", ryu::Buffer::new().format(*v as f32));
            }
        }
        Format::Moteus => {
            return Err(unsupported(
                "a moteus table is int8 codes and a scale: quantize it and use write_moteus",
            ));
        }
    }
    write_atomically(path, &text)
}

/// Writes moteus's configuration lines for `table`.
pub fn write_moteus(path: &Path, table: &MoteusTable) -> Result<(), TableFileError> {
    if table.codes.len() != MOTEUS_BINS || !(table.scale.is_finite() && table.scale > 0.0) {
        return Err(TableFileError::Unsupported {
            path: path.to_owned(),
            format: Format::Moteus,
            message: "moteus's table has exactly 1024 codes and a positive finite scale".into(),
        });
    }
    let mut text = format!(
        "motor.cogging_dq_scale {}\n",
        ryu::Buffer::new().format(table.scale)
    );
    for (i, c) in table.codes.iter().enumerate() {
        let _ = writeln!(text, "motor.cogging_dq_comp.{i} {c}");
    }
    write_atomically(path, &text)
}

fn read_text(path: &Path) -> Result<String, TableFileError> {
    std::fs::read_to_string(path).map_err(|source| TableFileError::Io {
        path: path.to_owned(),
        source,
    })
}

/// Reads a table in `format` and returns its compensating torques (N m).
pub fn read(path: &Path, format: Format) -> Result<Vec<f64>, TableFileError> {
    match format {
        Format::Csv => read_csv(path),
        Format::Odrive => read_odrive(path),
        Format::Moteus => Ok(read_moteus(path)?.values()),
    }
}

fn parse_finite(path: &Path, line: usize, field: &str, text: &str) -> Result<f64, TableFileError> {
    let v: f64 = text.trim().parse().map_err(|_| {
        invalid(
            path,
            line,
            field,
            format!("`{}` is not a number", text.trim()),
        )
    })?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(path, line, field, "must be finite"))
    }
}

fn read_csv(path: &Path) -> Result<Vec<f64>, TableFileError> {
    let text = read_text(path)?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, header)) if header.split(',').map(str::trim).eq(["angle", "value"]) => {}
        Some((i, _)) => return Err(invalid(path, i + 1, "header", "expected `angle,value`")),
        None => return Err(invalid(path, 0, "table", "the file is empty")),
    }
    let mut rows = Vec::new();
    for (i, line) in lines {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != 2 {
            return Err(invalid(
                path,
                i + 1,
                "row",
                "expected two columns, `angle,value`",
            ));
        }
        let angle = parse_finite(path, i + 1, "angle", cells[0])?;
        let value = parse_finite(path, i + 1, "value", cells[1])?;
        rows.push((i + 1, angle, value));
    }
    if rows.is_empty() {
        return Err(invalid(path, 0, "table", "no rows"));
    }
    let n = rows.len() as f64;
    for (k, &(line, angle, _)) in rows.iter().enumerate() {
        let want = k as f64 * std::f64::consts::TAU / n;
        if (angle - want).abs() > 1e-6 * (1.0 + want) {
            return Err(invalid(
                path,
                line,
                "angle",
                format!(
                    "row {k} of {n} must be at {want} rad (a uniform grid from 0), not {angle}"
                ),
            ));
        }
    }
    Ok(rows.into_iter().map(|(_, _, v)| v).collect())
}

fn read_odrive(path: &Path) -> Result<Vec<f64>, TableFileError> {
    let text = read_text(path)?;
    let mut values = Vec::with_capacity(ODRIVE_BINS);
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        if values.len() == ODRIVE_BINS {
            return Err(invalid(path, i + 1, "cogging_map", "more than 3600 values"));
        }
        let field = format!("cogging_map[{}]", values.len());
        // The firmware's type: a value written from an f64 rounds to the nearest float.
        let v = parse_finite(path, i + 1, &field, line)? as f32;
        values.push(f64::from(v));
    }
    if values.len() != ODRIVE_BINS {
        return Err(invalid(
            path,
            0,
            "cogging_map",
            format!("{} values, ODrive's map has 3600", values.len()),
        ));
    }
    Ok(values)
}

/// Reads moteus's configuration lines.
pub fn read_moteus(path: &Path) -> Result<MoteusTable, TableFileError> {
    let text = read_text(path)?;
    let mut scale: Option<f32> = None;
    let mut codes: Vec<Option<i8>> = vec![None; MOTEUS_BINS];
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let (Some(key), value) = (words.next(), words.next()) else {
            continue;
        };
        let value = || value.ok_or_else(|| invalid(path, i + 1, key, "has no value"));
        if key == "motor.cogging_dq_scale" {
            let v = parse_finite(path, i + 1, key, value()?)?;
            if v <= 0.0 {
                return Err(invalid(path, i + 1, key, "must be positive"));
            }
            scale = Some(v as f32);
        } else if let Some(index) = key.strip_prefix("motor.cogging_dq_comp.") {
            let index: usize = index
                .parse()
                .ok()
                .filter(|&j| j < MOTEUS_BINS)
                .ok_or_else(|| invalid(path, i + 1, key, "the index must be 0 to 1023"))?;
            let code: i8 = value()?
                .parse()
                .map_err(|_| invalid(path, i + 1, key, "must be an integer from −128 to 127"))?;
            codes[index] = Some(code);
        }
    }
    let scale = scale.ok_or_else(|| invalid(path, 0, "motor.cogging_dq_scale", "is missing"))?;
    let codes = codes
        .into_iter()
        .enumerate()
        .map(|(j, c)| {
            c.ok_or_else(|| invalid(path, 0, &format!("motor.cogging_dq_comp.{j}"), "is missing"))
        })
        .collect::<Result<Vec<i8>, _>>()?;
    Ok(MoteusTable { codes, scale })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| 0.02 * (12.0 * i as f64 * std::f64::consts::TAU / n as f64 + 0.3).cos())
            .collect()
    }

    #[test]
    fn csv_round_trips_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("table.csv");
        for n in [1, 7, 1024] {
            write(&p, Format::Csv, &table(n)).unwrap();
            assert_eq!(read(&p, Format::Csv).unwrap(), table(n));
        }
        assert!(!dir.path().join("table.csv.partial").exists());
    }

    #[test]
    fn odrive_round_trips_to_float() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cogging_map.txt");
        let t = table(ODRIVE_BINS);
        write(&p, Format::Odrive, &t).unwrap();
        let back = read(&p, Format::Odrive).unwrap();
        for (a, b) in t.iter().zip(&back) {
            assert_eq!(*b, f64::from(*a as f32));
        }
        assert!(matches!(
            write(&p, Format::Odrive, &table(100)),
            Err(TableFileError::Unsupported { .. })
        ));
    }

    #[test]
    fn moteus_round_trips_codes_and_scale_inside_a_whole_configuration() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("moteus.cfg");
        let m = MoteusTable {
            codes: (0..MOTEUS_BINS)
                .map(|i| ((i * 7) % 255) as i32 - 127)
                .map(|c| c as i8)
                .collect(),
            scale: 0.0123,
        };
        write_moteus(&p, &m).unwrap();
        assert_eq!(read_moteus(&p).unwrap(), m);
        // Embedded among other configuration lines, in any order.
        let mut text = String::from("servo.pid_position.kp 4\nid.id 1\n");
        text.push_str(
            &std::fs::read_to_string(&p)
                .unwrap()
                .lines()
                .rev()
                .collect::<Vec<_>>()
                .join("\n"),
        );
        std::fs::write(&p, text).unwrap();
        assert_eq!(read_moteus(&p).unwrap(), m);
        assert_eq!(
            read(&p, Format::Moteus).unwrap()[1],
            f64::from(-120.0f32 * 0.0123f32)
        );
    }

    #[test]
    fn bad_files_name_the_line_and_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.csv");
        let check = |text: &str, format: Format, line: usize, field: &str| {
            std::fs::write(&p, text).unwrap();
            match read(&p, format) {
                Err(TableFileError::Invalid {
                    line: l, field: f, ..
                }) => {
                    assert_eq!((l, f.as_str()), (line, field), "{text:?}");
                }
                other => panic!("{text:?}: {other:?}"),
            }
        };
        check("x,y\n0,1\n", Format::Csv, 1, "header");
        check("angle,value\n0,1\n3.14159,nan\n", Format::Csv, 3, "value");
        check("angle,value\n0,1\n3.0,2\n", Format::Csv, 3, "angle");
        check("angle,value\n0,1,2\n", Format::Csv, 2, "row");
        check("angle,value\n", Format::Csv, 0, "table");
        check("0.1\nabc\n", Format::Odrive, 2, "cogging_map[1]");
        check("0.1\n0.2\n", Format::Odrive, 0, "cogging_map");
        check(
            "motor.cogging_dq_comp.3 300\n",
            Format::Moteus,
            1,
            "motor.cogging_dq_comp.3",
        );
        check(
            "motor.cogging_dq_comp.1024 1\n",
            Format::Moteus,
            1,
            "motor.cogging_dq_comp.1024",
        );
        check(
            "motor.cogging_dq_comp.0 1\n",
            Format::Moteus,
            0,
            "motor.cogging_dq_scale",
        );
        check(
            "motor.cogging_dq_scale 0.1\n",
            Format::Moteus,
            0,
            "motor.cogging_dq_comp.0",
        );
        let missing = dir.path().join("missing.csv");
        assert!(matches!(
            read(&missing, Format::Csv),
            Err(TableFileError::Io { .. })
        ));
        let e = format!("{}", {
            std::fs::write(&p, "angle,value\n0,x\n").unwrap();
            read(&p, Format::Csv).unwrap_err()
        });
        assert!(e.contains("t.csv:2: value:"), "{e}");
    }

    #[test]
    fn a_failed_write_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no-such-dir").join("t.csv");
        assert!(matches!(
            write(&p, Format::Csv, &table(4)),
            Err(TableFileError::Io { .. })
        ));
        assert!(!p.exists());
        assert!(matches!(
            write(&dir.path().join("t.csv"), Format::Csv, &[f64::NAN]),
            Err(TableFileError::Unsupported { .. })
        ));
    }
}
