//! Reading a drive's log: CSV as drives and pandas write it, streamed row by row.
//!
//! A header row names the columns; fields are separated by commas with optional spaces;
//! lines starting with `#` are comments. Columns are picked by name. The file is read
//! once, in order, and never held in memory: each selected row goes straight to the
//! [`super::samples::Accumulator`] of its selection.
//!
//! * Position in rad, unwrapped or wrapped (a jump of more than π between two rows is
//!   taken as a wrap and removed), or in encoder counts with `counts_per_rev` (the
//!   velocity column is then in counts/s too).
//! * Time from a column (strictly increasing) or from a fixed sample time.
//! * Selection: every `column = value` condition (numbers compare as numbers, so `0`
//!   matches `0.0`), and `from ≤ t ≤ to`. A comparison column splits the rows meeting
//!   the other conditions by its value, each part with its own accumulator.
//!
//! Bad input is refused with the file, line and column: a missing column (with the
//! columns found), a field that is not a number, NaN or infinity (unless
//! `skip_bad_rows`, which drops and counts such rows), time that does not increase, an
//! empty or binary file.

use super::samples::{Accumulator, Row};
use std::collections::BTreeMap;
use std::f64::consts::{PI, TAU};
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Which columns hold what.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Columns {
    /// The shaft angle.
    pub position: String,
    /// The velocity (optional: else the angle is differentiated).
    pub velocity: Option<String>,
    /// The torque or current the speed loop commanded.
    pub torque: String,
    /// The time (else `sample_time` is used).
    pub time: Option<String>,
}

/// A `column = value` row condition.
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    /// The column.
    pub column: String,
    /// The value it must have.
    pub value: String,
}

impl Condition {
    /// Parses `COLUMN=VALUE` (spaces around either part are ignored).
    pub fn parse(text: &str) -> Result<Self, String> {
        let (c, v) = text
            .split_once('=')
            .ok_or_else(|| format!("`{text}`: a condition is COLUMN=VALUE"))?;
        let (c, v) = (c.trim(), v.trim());
        if c.is_empty() {
            return Err(format!("`{text}`: the column name is empty"));
        }
        Ok(Self {
            column: c.to_owned(),
            value: v.to_owned(),
        })
    }

    fn matches(&self, field: &str) -> bool {
        match (field.parse::<f64>(), self.value.parse::<f64>()) {
            (Ok(a), Ok(b)) => a == b,
            _ => field == self.value,
        }
    }
}

/// How to read a log.
#[derive(Debug, Clone, PartialEq)]
pub struct LogSpec {
    /// The columns.
    pub columns: Columns,
    /// Fixed sample time (s), when there is no time column.
    pub sample_time: Option<f64>,
    /// Multiplies the torque column (1: use it as it is).
    pub torque_constant: f64,
    /// Encoder counts per revolution, when the position is in counts.
    pub counts_per_rev: Option<f64>,
    /// Row conditions.
    pub conditions: Vec<Condition>,
    /// First time kept (s).
    pub from: Option<f64>,
    /// Last time kept (s).
    pub to: Option<f64>,
    /// Drop rows with NaN or infinite values instead of refusing the file.
    pub skip_bad_rows: bool,
    /// Column whose values split the rows into compared parts.
    pub compare: Option<String>,
}

/// Why a log could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LogError {
    /// The file could not be opened or read.
    #[error("{}: cannot read the log: {message}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The reason.
        message: String,
    },
    /// Bad content at a place in the file.
    #[error("{}:{line}:{column}: {message}", file.display())]
    At {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: u64,
        /// 1-based column (character) of the field.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// Bad content of the file as a whole.
    #[error("{}: {message}", file.display())]
    File {
        /// The file.
        file: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// What was read besides the rows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReadSummary {
    /// Data rows in the file.
    pub rows_read: u64,
    /// Rows dropped for NaN or infinite values (`skip_bad_rows`).
    pub rows_skipped: u64,
    /// Rows selected for the identification.
    pub rows_selected: u64,
    /// The header's column names.
    pub columns: Vec<String>,
}

/// Counts the bytes read and reports them every 4 MiB.
struct Counting<'p, R> {
    inner: R,
    read: u64,
    reported: u64,
    progress: &'p mut dyn FnMut(u64),
}

impl<R: Read> Read for Counting<'_, R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.read += n as u64;
        if self.read - self.reported >= 1 << 22 || n == 0 {
            self.reported = self.read;
            (self.progress)(self.read);
        }
        Ok(n)
    }
}

/// The 1-based character column where field `index` starts on the line at byte
/// `offset` of `file` (read again only to report an error).
fn field_column(file: &Path, offset: u64, index: usize) -> usize {
    let find = || -> std::io::Result<usize> {
        let mut f = std::fs::File::open(file)?;
        f.seek(SeekFrom::Start(offset))?;
        let mut line = String::new();
        BufReader::new(f).read_line(&mut line)?;
        let mut col = 1;
        let mut field = 0;
        let mut quoted = false;
        for ch in line.chars() {
            if field == index {
                if ch == ' ' || ch == '\t' {
                    col += 1;
                    continue;
                }
                return Ok(col);
            }
            match ch {
                '"' => quoted = !quoted,
                ',' if !quoted => field += 1,
                _ => {}
            }
            col += 1;
        }
        Ok(col)
    };
    find().unwrap_or(index + 1)
}

/// The parts of a comparison, by the value of the comparison column.
pub type Parts = BTreeMap<String, Accumulator>;

/// Most distinct values a comparison column may have.
pub const MAX_PARTS: usize = 8;

/// Reads `file`, feeding the selected rows to `main` and, with a comparison column, each
/// part's rows to the accumulator `new_part` makes for it. `progress` is called with the
/// bytes read so far.
pub fn read_log(
    file: &Path,
    spec: &LogSpec,
    main: &mut Accumulator,
    parts: &mut Parts,
    new_part: &mut dyn FnMut() -> Accumulator,
    progress: &mut dyn FnMut(u64),
) -> Result<ReadSummary, LogError> {
    let io = |e: std::io::Error| LogError::Io {
        file: file.to_owned(),
        message: e.to_string(),
    };
    let whole = |message: String| LogError::File {
        file: file.to_owned(),
        message,
    };
    // A device would be read for ever and a FIFO blocks at the open: only regular files
    // (a log is streamed, so it has no size cap).
    if !std::fs::metadata(file).map_err(io)?.is_file() {
        return Err(whole(
            "not a regular file (a device, a FIFO, a socket or a folder): only regular files are read"
                .into(),
        ));
    }
    let f = std::fs::File::open(file).map_err(io)?;
    let mut buffered = BufReader::with_capacity(1 << 16, f);
    {
        let head = buffered.fill_buf().map_err(io)?;
        if head.is_empty() {
            return Err(whole(
                "the file is empty: a CSV log with a header row is expected".into(),
            ));
        }
        let valid = match std::str::from_utf8(head) {
            Ok(_) => true,
            // A multi-byte character cut at the end of the buffer is not binary.
            Err(e) => e.error_len().is_none(),
        };
        if head.contains(&0) || !valid {
            return Err(whole(
                "the file is binary, not text: a CSV log with a header row is expected".into(),
            ));
        }
    }
    let counting = Counting {
        inner: buffered,
        read: 0,
        reported: 0,
        progress,
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .comment(Some(b'#'))
        .flexible(false)
        .buffer_capacity(1 << 16)
        .from_reader(counting);
    let csv_error = |e: csv::Error| match e.position() {
        Some(p) => LogError::At {
            file: file.to_owned(),
            line: p.line(),
            column: 1,
            message: match e.kind() {
                csv::ErrorKind::UnequalLengths {
                    expected_len, len, ..
                } => format!("this row has {len} fields, the header has {expected_len}"),
                csv::ErrorKind::Utf8 { .. } => "the row is not valid UTF-8 text".into(),
                _ => e.to_string(),
            },
        },
        None => LogError::File {
            file: file.to_owned(),
            message: e.to_string(),
        },
    };
    let header: Vec<String> = reader
        .headers()
        .map_err(csv_error)?
        .iter()
        .map(|h| h.trim().to_owned())
        .collect();
    if header.is_empty() || header.iter().all(String::is_empty) {
        return Err(whole("the file has no header row".into()));
    }
    let find = |name: &str, flag: &str| -> Result<usize, LogError> {
        header.iter().position(|h| h == name).ok_or_else(|| {
            whole(format!(
                "{flag}: no column `{name}`; the columns are {}",
                header
                    .iter()
                    .map(|h| format!("`{h}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })
    };
    let c = &spec.columns;
    let ix = find(&c.position, "--position")?;
    let iy = find(&c.torque, "--torque")?;
    let iv = c
        .velocity
        .as_deref()
        .map(|v| find(v, "--velocity"))
        .transpose()?;
    let it = c.time.as_deref().map(|v| find(v, "--time")).transpose()?;
    let conditions: Vec<(usize, &Condition)> = spec
        .conditions
        .iter()
        .map(|k| find(&k.column, "--where").map(|i| (i, k)))
        .collect::<Result<_, _>>()?;
    let icmp = spec
        .compare
        .as_deref()
        .map(|v| find(v, "--compare"))
        .transpose()?;
    let counts = spec.counts_per_rev.map(|n| TAU / n);
    let mut summary = ReadSummary {
        columns: header.clone(),
        ..Default::default()
    };
    let mut record = csv::ByteRecord::new();
    let mut previous_t: Option<f64> = None;
    let mut unwrap = 0.0;
    let mut previous_raw: Option<f64> = None;
    let mut main_last: Option<u64> = None;
    let mut part_last: BTreeMap<String, u64> = BTreeMap::new();
    let mut index: u64 = 0;
    loop {
        match reader.read_byte_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(csv_error(e)),
        }
        let pos = record.position().cloned();
        let (line, byte) = pos.map_or((0, 0), |p| (p.line(), p.byte()));
        let at = |i: usize, message: String| LogError::At {
            file: file.to_owned(),
            line,
            column: field_column(file, byte, i),
            message,
        };
        let text = |i: usize| -> Result<&str, LogError> {
            // Fields are trimmed here rather than by the reader, which would allocate a
            // new record for every row.
            std::str::from_utf8(record[i].trim_ascii())
                .map_err(|_| at(i, format!("`{}`: not valid UTF-8 text", header[i])))
        };
        // A number: refused if not one; `Ok(None)` if NaN or infinite and skipped.
        let number = |i: usize| -> Result<Option<f64>, LogError> {
            let s = text(i)?;
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Some(v)),
                Ok(_) if spec.skip_bad_rows => Ok(None),
                Ok(_) => Err(at(
                    i,
                    format!(
                        "`{}`: `{s}` is not finite (NaN or infinity); pass --skip-bad-rows to drop such rows",
                        header[i]
                    ),
                )),
                Err(_) => Err(at(i, format!("`{}`: `{s}` is not a number", header[i]))),
            }
        };
        summary.rows_read += 1;
        let this = index;
        index += 1;
        let x_raw = number(ix)?;
        let y = number(iy)?;
        let v = iv.map(number).transpose()?;
        let t = match it {
            Some(i) => number(i)?,
            None => Some(this as f64 * spec.sample_time.unwrap_or(1.0)),
        };
        let (Some(x_raw), Some(y), Some(t)) = (x_raw, y, t) else {
            summary.rows_skipped += 1;
            continue;
        };
        let v = match v {
            Some(None) => {
                summary.rows_skipped += 1;
                continue;
            }
            Some(Some(v)) => Some(v),
            None => None,
        };
        if let (Some(p), Some(i)) = (previous_t, it)
            && t <= p
        {
            return Err(at(
                i,
                format!(
                    "`{}`: the time does not increase ({t} after {p}); the rows must be in time order",
                    header[i]
                ),
            ));
        }
        previous_t = Some(t);
        let x_raw = counts.map_or(x_raw, |q| x_raw * q);
        if let Some(p) = previous_raw {
            let jump = x_raw - p;
            if jump.abs() > PI {
                unwrap -= TAU * (jump / TAU).round();
            }
        }
        previous_raw = Some(x_raw);
        let row = Row {
            t,
            x: x_raw + unwrap,
            v: v.map(|v| counts.map_or(v, |q| v * q)),
            torque: y * spec.torque_constant,
        };
        let in_window = spec.from.is_none_or(|f| t >= f) && spec.to.is_none_or(|e| t <= e);
        if !in_window {
            continue;
        }
        let mut others_ok = true;
        let mut all_ok = true;
        for (i, cond) in &conditions {
            let ok = cond.matches(text(*i)?);
            all_ok &= ok;
            if Some(*i) != icmp {
                others_ok &= ok;
            }
        }
        if all_ok {
            if main_last != this.checked_sub(1) {
                main.break_run();
            }
            main.push(row);
            main_last = Some(this);
            summary.rows_selected += 1;
        }
        if let (Some(i), true) = (icmp, others_ok) {
            let raw = text(i)?;
            let key = raw
                .parse::<f64>()
                .map_or_else(|_| raw.to_owned(), |v| v.to_string());
            if !parts.contains_key(&key) && parts.len() == MAX_PARTS {
                return Err(at(
                    i,
                    format!(
                        "--compare: `{}` has more than {MAX_PARTS} distinct values; it should be an on/off or mode column",
                        header[i]
                    ),
                ));
            }
            let last = part_last.get(&key).copied();
            let acc = parts.entry(key.clone()).or_insert_with(&mut *new_part);
            if last != this.checked_sub(1) {
                acc.break_run();
            }
            acc.push(row);
            part_last.insert(key, this);
        }
    }
    if summary.rows_read == 0 {
        return Err(whole("the file has a header but no data rows".into()));
    }
    Ok(summary)
}
