//! Parameter sweeps: a scenario run over the Cartesian grid of some of its fields'
//! values, optionally repeated over noise seeds, one row of metrics per run.
//!
//! A [`Grid`] is a scenario file and its [`Axis`]es (`--set controller.aec.gamma=1,2,5`:
//! a field path and its values, see [`set`] and `path`) and, optionally, a number of
//! noise [`Seeds`]. Its points are numbered `0 … len − 1` in a fixed order: the first
//! axis varies slowest, the seed fastest (nested loops in the order the axes are given).
//! Each point is the scenario file with the point's values written into it (the rest of
//! the file unchanged), parsed and validated like any scenario, so a point is refused
//! exactly as a hand-edited file would be, with the field named.
//!
//! A *run* is the simulation of one compensator of a point (the scenario runs each on
//! its own copy of the plant), and gives one [`Row`]: the point's number and values, the
//! compensator, how the run ended, and its metrics — the Table II quantifiers over the
//! whole run and each window, and the compensator's telemetry at the last sample, as
//! `metrics.json` has them (see [`Columns`]). Every point of a grid must have the same
//! compensators, windows and telemetry, so that every row has the same columns.
//!
//! [`run`] validates nothing: call [`Grid::validate`] first, for every point that will
//! run, so that a bad value is refused before any simulation starts. It then streams the
//! rows into `sweep.csv` in point order, simulating a block of points in parallel at a
//! time and keeping only their rows: memory does not grow with the number of runs. The
//! output is the same, byte for byte, whatever the number of threads.
//!
//! A [`Shard`] `k/n` is the `k`-th of `n` contiguous, nearly equal slices of the points:
//! the shards' rows, concatenated in shard order, are the rows of the whole grid
//! ([`merge`] joins their folders, checking that they tile the grid).

mod merge;
mod path;
pub mod set;

pub use merge::{MergeError, merge};
pub use set::{Axis, MAX_AXIS_VALUES, Value};

use crate::metrics::streaming::{Rows, Streamed};
use crate::scenario::{Run, Scenario, ScenarioError};
use crate::trace::TimeResponse;
use rayon::prelude::*;
use serde_json::json;
use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml_edit::DocumentMut;

/// The most points a grid may have.
pub const MAX_POINTS: usize = 1_000_000_000;

/// The Table II quantifiers written for the whole run and for each window, in order
/// (the fields of [`crate::metrics::Quantifiers`] but its window bounds and count).
pub const QUANTIFIERS: [&str; 8] = [
    "max_abs_error",
    "mean_abs_error",
    "error_variance",
    "rms_error",
    "max_abs_u",
    "integral_u_squared",
    "mean_u",
    "u_variance",
];

/// The name of the file of rows in a sweep's folder.
pub const CSV: &str = "sweep.csv";
/// The name of the file that describes a sweep's folder (the grid, the shard, the rows).
pub const MANIFEST: &str = "sweep.json";
/// The folder of traces in a sweep's folder (`--trace all`).
pub const TRACES: &str = "traces";

/// Why a sweep was refused. Each names what is wrong: the `--set`, `--seeds` or
/// `--shard` option, or the point and (when it can be told) the axis whose value the
/// scenario refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    /// An axis is malformed, or its path or values do not fit the scenario.
    #[error("--set {spec}: {message}")]
    Set {
        /// The option as given (`controller.aec.gamma=1,2`), or its path.
        spec: String,
        /// What is wrong.
        message: String,
    },
    /// The number of seeds is not usable.
    #[error("--seeds {count}: {message}")]
    Seeds {
        /// The number given.
        count: u64,
        /// What is wrong.
        message: String,
    },
    /// The shard is malformed or out of range.
    #[error("--shard {spec}: {message}")]
    Shard {
        /// The option as given.
        spec: String,
        /// What is wrong.
        message: String,
    },
    /// The scenario file itself is invalid.
    #[error(transparent)]
    Scenario(ScenarioError),
    /// The scenario refused a point.
    #[error("{}point {index} ({parameters}): {error}", axis.as_ref().map(|a| format!("{a}: ")).unwrap_or_default())]
    Point {
        /// The point's number.
        index: usize,
        /// Its values (`controller.aec.gamma=-1, seed=3`).
        parameters: String,
        /// The option whose value the refused field holds (`--set controller.aec.gamma=-1`,
        /// `--seeds (seed=3)`), when the error is at an axis's field.
        axis: Option<String>,
        /// The scenario's error for the point.
        error: Box<ScenarioError>,
    },
    /// A point whose rows would have other columns than the grid's first point.
    #[error("point {index} ({parameters}): {message}")]
    Columns {
        /// The point's number.
        index: usize,
        /// Its values.
        parameters: String,
        /// What differs.
        message: String,
    },
    /// The grid as a whole is not usable (too many points, an axis given twice).
    #[error("{0}")]
    Grid(String),
}

/// The `k`-th of `n` slices of a grid (1-based, as `--shard k/n` writes it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// `k`, from 1 to `count`.
    pub index: usize,
    /// `n`, at least 1.
    pub count: usize,
}

impl Shard {
    /// The whole grid, `1/1`.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Parses `k/n` with `1 ≤ k ≤ n`.
    pub fn parse(spec: &str) -> Result<Self, SweepError> {
        let err = |message: String| SweepError::Shard {
            spec: spec.to_owned(),
            message,
        };
        let (k, n) = spec
            .split_once('/')
            .ok_or_else(|| err("expected k/n, the k-th of n shards (for example 3/8)".into()))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| err(format!("`{k}` is not a shard number")))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| err(format!("`{n}` is not a number of shards")))?;
        if n == 0 {
            return Err(err("the number of shards must be at least 1".into()));
        }
        if k == 0 || k > n {
            return Err(err(format!(
                "the shard number must be between 1 and {n} (shards are numbered from 1)"
            )));
        }
        Ok(Shard { index: k, count: n })
    }

    /// The points of this shard of a grid of `len` points:
    /// `[⌊(k−1)·len/n⌋, ⌊k·len/n⌋)`. The shards `1 … n` tile `0 … len` in order.
    pub fn range(&self, len: usize) -> Range<usize> {
        let at = |k: usize| (k as u128 * len as u128 / self.count as u128) as usize;
        at(self.index - 1)..at(self.index)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The noise seeds a grid repeats each point over: `first, first + 1, …`, written into
/// `sensor.seed` (`first` is the scenario's own seed, 0 by default).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Seeds {
    /// How many.
    pub count: u64,
    /// The first.
    pub first: u64,
}

/// The field the seeds are written into.
const SEED_PATH: &str = "sensor.seed";

/// One point of a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Its number, `0 … len − 1`.
    pub index: usize,
    /// The value of each axis, in the order of the axes.
    pub values: Vec<Value>,
    /// The noise seed, if the grid has seeds.
    pub seed: Option<u64>,
}

/// The columns of a sweep's rows.
///
/// `point`, one column per axis (named by its path), `seed` (with seeds), `controller`,
/// `completed`, `stopped_at` (s), `stop_reason`, `samples`, then `whole.<q>` for the
/// eight [`QUANTIFIERS`] over the whole run, `windows.<name>.<q>` for each window of the
/// scenario, and `final.<signal>` for the telemetry of every compensator of the scenario
/// (empty for a compensator that does not have the signal).
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    parameters: Vec<String>,
    seed: bool,
    controllers: Vec<String>,
    windows: Vec<String>,
    finals: Vec<String>,
}

impl Columns {
    /// The columns of the rows of `scenario`'s runs, with these axis paths.
    pub fn of(scenario: &Scenario, parameters: &[String], seed: bool) -> Self {
        let mut finals: Vec<String> = Vec::new();
        for c in &scenario.controllers {
            for col in c.kind.telemetry_columns() {
                if !finals.iter().any(|f| *f == col.name) {
                    finals.push(col.name.into_owned());
                }
            }
        }
        Self {
            parameters: parameters.to_vec(),
            seed,
            controllers: scenario
                .controllers
                .iter()
                .map(|c| c.name.clone())
                .collect(),
            windows: scenario.windows.iter().map(|w| w.name.clone()).collect(),
            finals,
        }
    }

    /// The header row.
    pub fn header(&self) -> Vec<String> {
        let mut h = vec!["point".to_owned()];
        h.extend(self.parameters.iter().cloned());
        if self.seed {
            h.push("seed".into());
        }
        for c in [
            "controller",
            "completed",
            "stopped_at",
            "stop_reason",
            "samples",
        ] {
            h.push(c.into());
        }
        h.extend(QUANTIFIERS.iter().map(|q| format!("whole.{q}")));
        for w in &self.windows {
            h.extend(QUANTIFIERS.iter().map(|q| format!("windows.{w}.{q}")));
        }
        h.extend(self.finals.iter().map(|s| format!("final.{s}")));
        h
    }

    /// How these columns differ from `other`'s, if they do.
    fn difference(&self, other: &Columns) -> Option<String> {
        let list = |v: &[String]| v.join(", ");
        if self.controllers != other.controllers {
            return Some(format!(
                "its controllers are [{}], the grid's first point has [{}]: every point must run the same controllers",
                list(&self.controllers),
                list(&other.controllers)
            ));
        }
        if self.windows != other.windows {
            return Some(format!(
                "its metrics windows are [{}], the grid's first point has [{}]",
                list(&self.windows),
                list(&other.windows)
            ));
        }
        (self.finals != other.finals).then(|| {
            format!(
                "its telemetry is [{}], the grid's first point has [{}]: every point's rows must have the same columns",
                list(&self.finals),
                list(&other.finals)
            )
        })
    }
}

/// One cell of a row.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// No value (a stop reason of a completed run, a signal the compensator lacks).
    Empty,
    /// A count or a number (the point, the samples, the seed).
    Count(u64),
    /// A measured value, printed in the shortest form that reads back to the same `f64`.
    Float(f64),
    /// A flag.
    Flag(bool),
    /// Text (the controller's name, the stop reason).
    Text(String),
    /// An axis value.
    Value(Value),
}

impl Cell {
    fn write(&self, out: &mut String) {
        out.clear();
        match self {
            Cell::Empty => {}
            Cell::Count(n) => {
                let _ = write!(out, "{n}");
            }
            Cell::Float(v) => out.push_str(ryu::Buffer::new().format(*v)),
            Cell::Flag(b) => {
                let _ = write!(out, "{b}");
            }
            Cell::Text(s) => out.push_str(s),
            Cell::Value(v) => {
                let _ = write!(out, "{v}");
            }
        }
    }
}

/// One row: the cells of [`Columns::header`], in order.
pub type Row = Vec<Cell>;

/// The rows of one run of a compensator (see [`Columns`]).
///
/// The metrics are accumulated as the run goes ([`crate::metrics::streaming`], every row
/// taken as the sweep always took them, see [`Rows::All`]): a sweep's memory does not grow
/// with the runs' duration, and its rows are the same with or without `--trace all`.
fn run_row(columns: &Columns, point: &Point, run: &Run<Streamed>, windows: usize) -> Row {
    let mut row = vec![Cell::Count(point.index as u64)];
    row.extend(point.values.iter().cloned().map(Cell::Value));
    if let Some(seed) = point.seed {
        row.push(Cell::Count(seed));
    }
    let m = &run.result.trace;
    let stop = run.result.stop.as_ref();
    row.push(Cell::Text(run.controller.clone()));
    row.push(Cell::Flag(stop.is_none()));
    row.push(stop.map_or(Cell::Empty, |s| Cell::Float(s.t)));
    row.push(stop.map_or(Cell::Empty, |s| Cell::Text(s.reason.to_string())));
    row.push(Cell::Count(m.samples() as u64));
    let mut push_quantifiers = |q: crate::metrics::Quantifiers| {
        row.extend(
            [
                q.max_abs_error,
                q.mean_abs_error,
                q.error_variance,
                q.rms_error,
                q.max_abs_u,
                q.integral_u_squared,
                q.mean_u,
                q.u_variance,
            ]
            .map(Cell::Float),
        );
    };
    push_quantifiers(m.whole());
    for q in (0..windows).filter_map(|i| m.window(i)) {
        push_quantifiers(q);
    }
    for s in &columns.finals {
        row.push(m.last(s).map_or(Cell::Empty, Cell::Float));
    }
    row
}

/// Runs every compensator of a point's scenario and returns their rows, in the
/// scenario's order; with `traces`, writes each trace as `<traces>/<controller>.csv`.
pub fn point_rows(
    scenario: &Scenario,
    columns: &Columns,
    point: &Point,
    traces: Option<&Path>,
) -> std::io::Result<Vec<Row>> {
    let mut rows = Vec::with_capacity(scenario.controllers.len());
    let windows = scenario.windows.len();
    for c in &scenario.controllers {
        let streamed = scenario.streamed(Rows::All);
        let result = match traces {
            None => scenario.run_one_into(c, streamed),
            Some(dir) => {
                let r = scenario.run_one_into(c, (TimeResponse::default(), streamed));
                std::fs::create_dir_all(dir)?;
                let file = std::fs::File::create(dir.join(format!("{}.csv", c.name)))?;
                r.trace.0.write_csv(std::io::BufWriter::new(file))?;
                crate::simulate::Simulated {
                    trace: r.trace.1,
                    stop: r.stop,
                }
            }
        };
        let run = Run {
            controller: c.name.clone(),
            result,
        };
        rows.push(run_row(columns, point, &run, windows));
    }
    Ok(rows)
}

/// The scenario text of a point: `base` with each `(path, value)` written into it, and
/// the seed into `sensor.seed`.
pub fn point_text(
    base: &str,
    assignments: &[(&str, &Value)],
    seed: Option<u64>,
) -> Result<String, SweepError> {
    let mut doc: DocumentMut = base.parse().map_err(|e: toml_edit::TomlError| {
        SweepError::Grid(format!("the scenario is not valid TOML: {e}"))
    })?;
    write_point(&mut doc, assignments, seed)?;
    Ok(doc.to_string())
}

fn write_point(
    doc: &mut DocumentMut,
    assignments: &[(&str, &Value)],
    seed: Option<u64>,
) -> Result<(), SweepError> {
    let seed = seed.map(|s| Value::Integer(s as i64));
    for (p, v) in assignments
        .iter()
        .copied()
        .chain(seed.as_ref().map(|s| (SEED_PATH, s)))
    {
        path::write(doc, p, v).map_err(|message| SweepError::Set {
            spec: format!("{p}={v}"),
            message,
        })?;
    }
    Ok(())
}

/// A scenario and the grid of its points (see the module docs).
#[derive(Debug, Clone)]
pub struct Grid {
    origin: PathBuf,
    text: String,
    base: DocumentMut,
    axes: Vec<Axis>,
    /// Each axis's field in the scenario errors' notation (`controller[0].gamma`).
    fields: Vec<String>,
    seeds: Option<Seeds>,
    len: usize,
    columns: Columns,
    /// Whether the scenario's sensor adds noise (else every seed gives the same run).
    noisy: bool,
}

impl Grid {
    /// Reads a scenario file and builds its grid (see [`Grid::new`]).
    pub fn from_file(file: &Path, axes: Vec<Axis>, seeds: Option<u64>) -> Result<Self, SweepError> {
        let text =
            crate::scenario::read_input(file, crate::scenario::MAX_INPUT_BYTES).map_err(|e| {
                SweepError::Scenario(ScenarioError::Io {
                    file: file.to_owned(),
                    message: e,
                })
            })?;
        Self::new(&text, file, axes, seeds)
    }

    /// The grid of `axes` (and `seeds` noise seeds) over the scenario `text` read from
    /// `origin`. Checks the scenario, each axis's path (it must lead to a value, through
    /// controllers and windows that exist) and its values' types against the value the
    /// file has there, the seeds, and the grid's size; and builds the first point, whose
    /// compensators, windows and telemetry set the columns. The other points are checked
    /// by [`Grid::validate`].
    pub fn new(
        text: &str,
        origin: &Path,
        axes: Vec<Axis>,
        seeds: Option<u64>,
    ) -> Result<Self, SweepError> {
        let scenario = Scenario::from_toml(text, origin).map_err(SweepError::Scenario)?;
        let base: DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
            SweepError::Grid(format!("the scenario is not valid TOML: {e}"))
        })?;
        let mut fields = Vec::with_capacity(axes.len());
        for (i, axis) in axes.iter().enumerate() {
            let err = |message: String| SweepError::Set {
                spec: axis.path.clone(),
                message,
            };
            if axes[..i].iter().any(|a| a.path == axis.path) {
                return Err(err("is given twice".into()));
            }
            if seeds.is_some() && axis.path == SEED_PATH {
                return Err(err(
                    "cannot be swept together with --seeds, which sets it".into()
                ));
            }
            let mut scratch = base.clone();
            let written = path::write(&mut scratch, &axis.path, &axis.values[0]).map_err(err)?;
            if let Some(previous) = written.previous {
                let numeric = |k: &str| k == "an integer" || k == "a float";
                for v in &axis.values {
                    if v.kind() != previous && !(numeric(v.kind()) && numeric(previous)) {
                        return Err(SweepError::Set {
                            spec: format!("{}={v}", axis.path),
                            message: format!(
                                "`{}` is {previous} in the scenario, `{v}` is {}",
                                written.field,
                                v.kind()
                            ),
                        });
                    }
                }
            }
            fields.push(written.field);
        }
        let seeds = match seeds {
            None => None,
            Some(0) => {
                return Err(SweepError::Seeds {
                    count: 0,
                    message: "needs at least one seed".into(),
                });
            }
            Some(count) => {
                let first = scenario.sensor.seed;
                if first
                    .checked_add(count - 1)
                    .is_none_or(|last| last > i64::MAX as u64)
                {
                    return Err(SweepError::Seeds {
                        count,
                        message: format!(
                            "the seeds from the scenario's {first} would leave TOML's integers"
                        ),
                    });
                }
                fields.push(SEED_PATH.to_owned());
                Some(Seeds { count, first })
            }
        };
        let mut len: usize = 1;
        for n in axes
            .iter()
            .map(|a| a.values.len())
            .chain(seeds.map(|s| usize::try_from(s.count).unwrap_or(usize::MAX)))
        {
            len = len
                .checked_mul(n)
                .filter(|&l| l <= MAX_POINTS)
                .ok_or_else(|| {
                    SweepError::Grid(format!("the grid has more than {MAX_POINTS} points"))
                })?;
        }
        let noisy = {
            let s = &scenario.sensor;
            s.position_noise > 0.0 || s.velocity_noise > 0.0 || s.output_noise > 0.0
        };
        let paths: Vec<String> = axes.iter().map(|a| a.path.clone()).collect();
        let mut grid = Self {
            origin: origin.to_owned(),
            text: text.to_owned(),
            base,
            axes,
            fields,
            seeds,
            len,
            columns: Columns::of(&scenario, &paths, seeds.is_some()),
            noisy,
        };
        let first = grid.scenario(&grid.point(0))?;
        grid.columns = Columns::of(&first, &paths, seeds.is_some());
        Ok(grid)
    }

    /// The number of points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the grid has no point (never: every axis has a value).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The file the scenario was read from.
    pub fn origin(&self) -> &Path {
        &self.origin
    }

    /// The scenario text the points are made from.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The axes.
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// The seeds, if any.
    pub fn seeds(&self) -> Option<Seeds> {
        self.seeds
    }

    /// Whether the seeds change anything: false when the scenario's sensor adds no
    /// noise (every seed then gives the same run).
    pub fn seeds_matter(&self) -> bool {
        self.noisy
    }

    /// The columns of the rows.
    pub fn columns(&self) -> &Columns {
        &self.columns
    }

    /// The point numbered `index` (`index < len`; a larger one is taken modulo `len`).
    pub fn point(&self, index: usize) -> Point {
        let mut rest = index % self.len.max(1);
        let seed = self.seeds.map(|s| {
            let n = usize::try_from(s.count).unwrap_or(usize::MAX);
            let k = rest % n;
            rest /= n;
            s.first + k as u64
        });
        let mut values = vec![Value::Boolean(false); self.axes.len()];
        for (slot, axis) in values.iter_mut().zip(&self.axes).rev() {
            let n = axis.values.len();
            *slot = axis.values[rest % n].clone();
            rest /= n;
        }
        Point {
            index,
            values,
            seed,
        }
    }

    /// The point's values as `path=value, …, seed=s`, for messages.
    pub fn describe(&self, point: &Point) -> String {
        let mut parts: Vec<String> = self
            .axes
            .iter()
            .zip(&point.values)
            .map(|(a, v)| format!("{}={v}", a.path))
            .collect();
        if let Some(s) = point.seed {
            parts.push(format!("seed={s}"));
        }
        parts.join(", ")
    }

    /// The point's `(path, value)` pairs.
    pub fn assignments<'a>(&'a self, point: &'a Point) -> Vec<(&'a str, &'a Value)> {
        self.axes
            .iter()
            .map(|a| a.path.as_str())
            .zip(&point.values)
            .collect()
    }

    /// The scenario text of a point.
    pub fn point_text(&self, point: &Point) -> Result<String, SweepError> {
        let mut doc = self.base.clone();
        write_point(&mut doc, &self.assignments(point), point.seed)?;
        Ok(doc.to_string())
    }

    /// The validated scenario of a point; an error names the point and, when the
    /// refused field is an axis's, the axis and its value.
    pub fn scenario(&self, point: &Point) -> Result<Scenario, SweepError> {
        let text = self.point_text(point)?;
        Scenario::from_toml(&text, &self.origin).map_err(|error| {
            let field = error.field().unwrap_or("");
            let on = |f: &str| {
                f == field
                    || (!field.is_empty()
                        && (f.starts_with(&format!("{field}."))
                            || f.starts_with(&format!("{field}["))))
            };
            let axis = self.fields.iter().position(|f| on(f)).map(|i| {
                match self.axes.get(i).zip(point.values.get(i)) {
                    Some((a, v)) => format!("--set {}={v}", a.path),
                    None => format!("--seeds (seed={})", point.seed.unwrap_or(0)),
                }
            });
            SweepError::Point {
                index: point.index,
                parameters: self.describe(point),
                axis,
                error: Box::new(error),
            }
        })
    }

    /// Checks one point: its scenario, and that its rows have the grid's columns.
    pub fn check(&self, point: &Point) -> Result<Scenario, SweepError> {
        let scenario = self.scenario(point)?;
        let paths: Vec<String> = self.axes.iter().map(|a| a.path.clone()).collect();
        let columns = Columns::of(&scenario, &paths, self.seeds.is_some());
        if let Some(message) = columns.difference(&self.columns) {
            return Err(SweepError::Columns {
                index: point.index,
                parameters: self.describe(point),
                message,
            });
        }
        Ok(scenario)
    }

    /// Checks every point of `points` (in parallel), before any runs; the error is
    /// that of the lowest-numbered bad point.
    pub fn validate(&self, points: Range<usize>) -> Result<(), SweepError> {
        match points
            .into_par_iter()
            .find_map_first(|i| self.check(&self.point(i)).err())
        {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// A short fingerprint of the scenario text (FNV-1a, 64 bits), so that shards of
    /// different scenarios are not merged.
    pub fn fingerprint(&self) -> String {
        fingerprint(&self.text)
    }
}

fn fingerprint(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Why a sweep could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A file-system operation failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path involved.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A point was refused (call [`Grid::validate`] first to have this before any run).
    #[error(transparent)]
    Point(#[from] SweepError),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.to_owned(),
        source,
    }
}

/// What [`run`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// The points run.
    pub points: Range<usize>,
    /// The rows written.
    pub rows: usize,
    /// The runs that stopped early (diverged, or broke assumption A3).
    pub stopped: usize,
    /// `DIR/sweep.csv`.
    pub csv: PathBuf,
}

/// Where a point's traces go: `<traces>/<point>`, zero-padded to the width of the
/// largest point number so that the folders sort in point order.
pub fn trace_folder(traces: &Path, grid_len: usize, index: usize) -> PathBuf {
    let width = grid_len.saturating_sub(1).max(1).to_string().len();
    traces.join(format!("{index:0width$}"))
}

/// Runs the points of `shard` and writes `dir/sweep.csv` (one row per run, in point
/// order), `dir/sweep.json` (the grid, the shard, the columns and the number of rows)
/// and, with `traces`, each run's trace as `dir/traces/<point>/<controller>.csv`.
/// `progress` is called once per finished point. Files are written under temporary
/// names and renamed into place at the end: a failed sweep leaves no file that looks
/// complete.
pub fn run(
    grid: &Grid,
    shard: Shard,
    dir: &Path,
    traces: bool,
    progress: &(dyn Fn() + Sync),
) -> Result<Summary, RunError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let pid = std::process::id();
    let partial_csv = dir.join(format!(".{CSV}.partial-{pid}"));
    let partial_traces = dir.join(format!(".{TRACES}.partial-{pid}"));
    let result = write_rows(
        grid,
        shard,
        &partial_csv,
        traces.then_some(partial_traces.as_path()),
        progress,
    );
    let cleanup = || {
        let _ = std::fs::remove_file(&partial_csv);
        let _ = std::fs::remove_dir_all(&partial_traces);
    };
    let (rows, stopped) = match result {
        Ok(r) => r,
        Err(e) => {
            cleanup();
            return Err(e);
        }
    };
    let points = shard.range(grid.len());
    let manifest = json!({
        "scenario": grid.origin.display().to_string(),
        "scenario_fingerprint": grid.fingerprint(),
        "axes": grid.axes.iter().map(|a| json!({
            "path": a.path,
            "values": a.values.iter().map(ToString::to_string).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "seeds": grid.seeds.map(|s| json!({ "count": s.count, "first": s.first })),
        "points": grid.len(),
        "shard": { "index": shard.index, "count": shard.count },
        "first": points.start,
        "end": points.end,
        "rows": rows,
        "traces": traces,
        "columns": grid.columns.header(),
    });
    let finish = || -> Result<(), RunError> {
        let final_traces = dir.join(TRACES);
        if traces {
            if final_traces.exists() {
                std::fs::remove_dir_all(&final_traces).map_err(io(&final_traces))?;
            }
            std::fs::create_dir_all(&partial_traces).map_err(io(&partial_traces))?;
            std::fs::rename(&partial_traces, &final_traces).map_err(io(&final_traces))?;
        }
        let csv = dir.join(CSV);
        std::fs::rename(&partial_csv, &csv).map_err(io(&csv))?;
        write_manifest(dir, &manifest)
    };
    if let Err(e) = finish() {
        cleanup();
        return Err(e);
    }
    Ok(Summary {
        points,
        rows,
        stopped,
        csv: dir.join(CSV),
    })
}

/// Writes `dir/sweep.json` through a temporary file.
pub(crate) fn write_manifest(dir: &Path, manifest: &serde_json::Value) -> Result<(), RunError> {
    let path = dir.join(MANIFEST);
    let tmp = dir.join(format!(".{MANIFEST}.partial-{}", std::process::id()));
    let text = serde_json::to_string_pretty(manifest).map_err(|e| RunError::Io {
        path: path.clone(),
        source: e.into(),
    })?;
    std::fs::write(&tmp, text + "\n").map_err(io(&tmp))?;
    std::fs::rename(&tmp, &path).map_err(io(&path))
}

/// Streams the rows of the shard's points into `csv`, a block of points at a time.
fn write_rows(
    grid: &Grid,
    shard: Shard,
    csv: &Path,
    traces: Option<&Path>,
    progress: &(dyn Fn() + Sync),
) -> Result<(usize, usize), RunError> {
    let file = std::fs::File::create(csv).map_err(io(csv))?;
    let mut w = csv::Writer::from_writer(std::io::BufWriter::new(file));
    let csv_err = |e: csv::Error| RunError::Io {
        path: csv.to_owned(),
        source: std::io::Error::other(e),
    };
    w.write_record(grid.columns.header()).map_err(csv_err)?;
    let points = shard.range(grid.len());
    // Enough points per block that the threads rarely wait for the block's last run.
    let block = rayon::current_num_threads().max(1) * 32;
    let (mut rows, mut stopped) = (0, 0);
    let mut cell = String::new();
    let mut start = points.start;
    while start < points.end {
        let end = (start + block).min(points.end);
        let done: Vec<Result<Vec<Row>, RunError>> = (start..end)
            .into_par_iter()
            .map(|i| {
                let point = grid.point(i);
                let scenario = grid.scenario(&point)?;
                let folder = traces.map(|t| trace_folder(t, grid.len(), i));
                let rows = point_rows(&scenario, &grid.columns, &point, folder.as_deref())
                    .map_err(|source| RunError::Io {
                        path: folder.clone().unwrap_or_default(),
                        source,
                    })?;
                progress();
                Ok(rows)
            })
            .collect();
        for point_rows in done {
            for row in point_rows? {
                if matches!(row.get(grid.stop_column()), Some(Cell::Flag(false))) {
                    stopped += 1;
                }
                for c in &row {
                    c.write(&mut cell);
                    w.write_field(&cell).map_err(csv_err)?;
                }
                w.write_record(None::<&[u8]>).map_err(csv_err)?;
                rows += 1;
            }
        }
        start = end;
    }
    w.flush().map_err(io(csv))?;
    let file = w
        .into_inner()
        .map_err(|e| io(csv)(std::io::Error::other(e.to_string())))?;
    file.into_inner()
        .map_err(|e| io(csv)(e.into_error()))?
        .sync_all()
        .map_err(io(csv))?;
    Ok((rows, stopped))
}

impl Grid {
    /// The index of the `completed` column.
    fn stop_column(&self) -> usize {
        1 + self.axes.len() + usize::from(self.seeds.is_some()) + 1
    }
}

#[cfg(test)]
mod tests;
