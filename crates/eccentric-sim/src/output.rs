//! Writing a scenario's results: one CSV per compensator, `metrics.json`, PNG figures,
//! and a terminal summary.
//!
//! Files are first written into a staging folder inside the output folder and moved into
//! place only when all of them are complete, so a failed run never leaves files behind
//! that look complete:
//!
//! * the staging folder is removed on every error, and any staging folder left by a run
//!   that was killed is removed by the next run into the same folder;
//! * the folder keeps a list of what the last run wrote ([`MANIFEST`]); a new run removes
//!   the files of that list it does not write again (a rerun with fewer controllers leaves
//!   no old CSV beside a `metrics.json` that does not list it);
//! * if moving the files in fails half-way, the files already moved are removed again;
//! * [`prepare_output_dir`], called before simulating, checks that the folder can be
//!   written and refuses one that holds files of the run's kinds (`.csv`, `.png`, `.json`,
//!   `.md`) that no earlier run listed, unless forced (then it removes them).
//!
//! Rows with a non-finite value (the divergent last row of a run that stopped) are left out
//! of the CSV, the metrics and the plots alike; `metrics.json` gives their number
//! (`rows_left_out`) beside the stop reason, so every number it holds is finite or `null`.

use crate::metrics::streaming::Streamed;
use crate::metrics::{Quantifiers, error_column, quantifiers};
use crate::plant::PlantKind;
use crate::plot::{PanelPlot, Series, write_png};
use crate::scenario::{Panel, Run, Scenario};
use crate::spectrum::order_spectrum;
use crate::trace::TimeResponse;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Why the outputs could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file-system operation failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path involved.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    /// The output folder holds files of the run's kinds that no earlier run listed.
    #[error(
        "{}: the folder holds files no earlier run of eccentric listed ({}); remove them, choose another folder or pass --force to replace them",
        dir.display(),
        files.join(", ")
    )]
    Stale {
        /// The folder.
        dir: PathBuf,
        /// The files found (at most a few are named).
        files: Vec<String>,
    },
    /// The output path exists and is not a folder.
    #[error("{}: exists and is not a folder", path.display())]
    NotADirectory {
        /// The path.
        path: PathBuf,
    },
}

/// The list of files the last run wrote into an output folder, one relative path a line.
pub const MANIFEST: &str = ".eccentric-outputs";

/// The extensions of the files a run writes; a folder holding such files unlisted in its
/// [`MANIFEST`] is refused by [`prepare_output_dir`] unless forced.
pub const OUTPUT_KINDS: &[&str] = &["csv", "png", "json", "md"];

const STAGING_PREFIX: &str = ".staging-";

fn read_manifest(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_to_string(dir.join(MANIFEST))
        .map(|t| {
            t.lines()
                .filter(|l| !l.is_empty())
                .map(PathBuf::from)
                .collect()
        })
        .unwrap_or_default()
}

/// Removes the staging folders and files that runs killed before they finished left in
/// `dir`.
fn remove_stale_staging(dir: &Path) -> Result<(), OutputError> {
    for entry in std::fs::read_dir(dir).map_err(io(dir))?.flatten() {
        if entry
            .file_name()
            .to_string_lossy()
            .starts_with(STAGING_PREFIX)
        {
            let p = entry.path();
            // A folder (a run's staging) or a file (a staging name taken by a file): either
            // would block every later run.
            let removed = if entry.file_type().is_ok_and(|t| t.is_dir()) {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
            removed.map_err(io(&p))?;
        }
    }
    Ok(())
}

/// Makes `dir` ready for a run, before anything is simulated: creates it if needed,
/// refuses a path that is not a folder or cannot be written (by creating and removing a
/// probe), removes staging folders left by killed runs, and refuses files of the run's
/// kinds ([`OUTPUT_KINDS`]) that no earlier run listed in the folder's [`MANIFEST`] —
/// unless `force`, which removes them.
pub fn prepare_output_dir(dir: &Path, force: bool) -> Result<(), OutputError> {
    if dir.exists() && !dir.is_dir() {
        return Err(OutputError::NotADirectory {
            path: dir.to_owned(),
        });
    }
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    remove_stale_staging(dir)?;
    let probe = dir.join(format!("{STAGING_PREFIX}probe-{}", std::process::id()));
    std::fs::create_dir(&probe).map_err(io(&probe))?;
    std::fs::write(probe.join("probe"), b"").map_err(io(&probe))?;
    std::fs::remove_dir_all(&probe).map_err(io(&probe))?;
    let listed = read_manifest(dir);
    let mut stale = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io(dir))?.flatten() {
        let p = entry.path();
        let ours = p.is_file()
            && p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| OUTPUT_KINDS.contains(&e));
        let name = PathBuf::from(entry.file_name());
        if ours && !listed.contains(&name) {
            stale.push(p);
        }
    }
    if stale.is_empty() {
        return Ok(());
    }
    if force {
        for p in &stale {
            std::fs::remove_file(p).map_err(io(p))?;
        }
        return Ok(());
    }
    stale.sort();
    let mut files: Vec<String> = stale
        .iter()
        .take(5)
        .map(|p| {
            p.file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    if stale.len() > 5 {
        files.push(format!("and {} more", stale.len() - 5));
    }
    Err(OutputError::Stale {
        dir: dir.to_owned(),
        files,
    })
}

/// Maps an I/O error to an [`OutputError`] naming `path`.
pub fn io(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_owned(),
        source,
    }
}

/// The five strongest orders of the error over `[start, end]` of a velocity plant's
/// trace, or why there are none (the rotation reverses, or less than a revolution).
fn error_orders(trace: &TimeResponse, start: f64, end: f64) -> Value {
    let (Some(x), Some(e)) = (trace.column("position"), trace.column("error")) else {
        return Value::Null;
    };
    let t = trace.t();
    let (a, b) = (
        t.partition_point(|&v| v < start),
        t.partition_point(|&v| v <= end),
    );
    match order_spectrum(&x[a..b], &e[a..b], 256) {
        Ok(s) => json!({
            "revolutions": s.revolutions,
            "strongest": s
                .strongest(5)
                .iter()
                .map(|(o, amp)| json!({ "order": o, "amplitude": amp }))
                .collect::<Vec<_>>(),
        }),
        Err(why) => json!({ "unavailable": why.to_string() }),
    }
}

/// Table II quantifiers over a window, with the error's strongest orders.
fn window_metrics(trace: &TimeResponse, start: f64, end: f64) -> Value {
    let mut v = json!(quantifiers(trace, start, end));
    let orders = error_orders(trace, start, end);
    if !orders.is_null() {
        v["error_orders"] = orders;
    }
    v
}

/// What `error_orders` says of a run that kept no trace: the order spectrum resamples
/// the error over the angle of the whole window, which a stream does not keep.
pub const ORDERS_NEED_THE_TRACE: &str =
    "error_orders needs the whole trace: run with --trace all to compute it";

/// What `metrics.json` says of one run, from its trace or its streamed metrics.
struct RunValues {
    samples: usize,
    left_out: usize,
    whole: Value,
    windows: serde_json::Map<String, Value>,
    last: serde_json::Map<String, Value>,
}

/// The metrics of one run: the whole run, each named window, and the last values of
/// the compensator's telemetry.
pub fn run_metrics(scenario: &Scenario, run: &Run) -> Value {
    let (trace, left_out) = run.result.trace.finite_rows();
    let trace = trace.as_ref();
    let t = trace.t();
    let end = t.last().copied().unwrap_or(0.0);
    let whole = window_metrics(trace, 0.0, end);
    let mut windows = serde_json::Map::new();
    for w in &scenario.windows {
        windows.insert(w.name.clone(), window_metrics(trace, w.start, w.end));
    }
    let mut last = serde_json::Map::new();
    let base = crate::simulate::base_columns(scenario.plant_kind()).len();
    for spec in &trace.specs()[base..] {
        if let Some(v) = trace.column(&spec.name).and_then(|c| c.last()) {
            last.insert(spec.name.to_string(), json!(v));
        }
    }
    let values = RunValues {
        samples: trace.len(),
        left_out,
        whole,
        windows,
        last,
    };
    run_value(scenario, &run.controller, run.result.stop.as_ref(), values)
}

/// [`run_metrics`] of a run that kept no trace, from its streamed metrics (made by
/// [`Scenario::streamed`] with [`crate::metrics::streaming::Rows::Finite`]): the same
/// keys and numbers (the variances to rounding, see [`crate::metrics::streaming`]), but
/// each window's `error_orders`, which needs the trace, says so
/// ([`ORDERS_NEED_THE_TRACE`]) instead of listing orders.
pub fn streamed_run_metrics(scenario: &Scenario, run: &Run<Streamed>) -> Value {
    let m = &run.result.trace;
    // The trace-based metrics list orders for a trace with an angle and an error.
    let orders = m.specs().iter().any(|s| s.name == "position") && m.error_column() == "error";
    let window = |q: Quantifiers| {
        let mut v = json!(q);
        if orders {
            v["error_orders"] = json!({ "unavailable": ORDERS_NEED_THE_TRACE });
        }
        v
    };
    let mut windows = serde_json::Map::new();
    for (i, w) in scenario.windows.iter().enumerate() {
        if let Some(q) = m.window(i) {
            windows.insert(w.name.clone(), window(q));
        }
    }
    let mut last = serde_json::Map::new();
    let base = crate::simulate::base_columns(scenario.plant_kind()).len();
    for spec in m.specs().iter().skip(base) {
        if let Some(v) = m.last(&spec.name) {
            last.insert(spec.name.to_string(), json!(v));
        }
    }
    let values = RunValues {
        samples: m.samples(),
        left_out: m.left_out(),
        whole: window(m.whole()),
        windows,
        last,
    };
    run_value(scenario, &run.controller, run.result.stop.as_ref(), values)
}

fn run_value(
    scenario: &Scenario,
    controller: &str,
    stop: Option<&crate::simulate::Stop>,
    v: RunValues,
) -> Value {
    let cost = scenario.controller(controller).map(|c| c.kind.cost());
    json!({
        "calibration_time_s": cost.as_ref().and_then(|c| c.calibration_time),
        "table_rms_error": cost.as_ref().and_then(|c| c.table_rms_error),
        "table_relative_error": cost.as_ref().and_then(|c| c.table_relative_error),
        "memory_bytes": cost.as_ref().map(|c| c.memory_bytes),
        "completed": stop.is_none(),
        "stopped_at": stop.map(|s| s.t),
        "stop_reason": stop.map(|s| s.reason.to_string()),
        "samples": v.samples,
        "rows_left_out": v.left_out,
        "whole": v.whole,
        "windows": v.windows,
        "final": v.last,
    })
}

/// The content of `metrics.json`.
pub fn metrics_json(scenario: &Scenario, runs: &[Run]) -> Value {
    let mut controllers = serde_json::Map::new();
    for r in runs {
        controllers.insert(r.controller.clone(), run_metrics(scenario, r));
    }
    let error = runs.first().map(|r| error_column(&r.result.trace));
    metrics_value(scenario, error, controllers)
}

/// [`metrics_json`] of runs that kept no trace (see [`streamed_run_metrics`]).
pub fn streamed_metrics_json(scenario: &Scenario, runs: &[Run<Streamed>]) -> Value {
    let mut controllers = serde_json::Map::new();
    for r in runs {
        controllers.insert(r.controller.clone(), streamed_run_metrics(scenario, r));
    }
    let error = runs.first().map(|r| r.result.trace.error_column());
    metrics_value(scenario, error, controllers)
}

fn metrics_value(
    scenario: &Scenario,
    error_column: Option<&str>,
    controllers: serde_json::Map<String, Value>,
) -> Value {
    json!({
        "scenario": scenario.name,
        "description": scenario.description,
        "source": scenario.source.display().to_string(),
        "duration": scenario.simulation.duration,
        "sample_time": scenario.simulation.sample_time,
        "error_column": error_column,
        "controllers": controllers,
    })
}

/// The default panels for a trace: the four of the AEC paper's Fig. 2 for a velocity
/// plant (velocity and reference, error, disturbance and its estimate, θ̂ or else the
/// command), and output, command, disturbance, internals for an output plant.
pub fn default_panels(kind: PlantKind, trace: &TimeResponse) -> Vec<Panel> {
    let has = |c: &str| trace.column(c).is_some();
    let panel = |title: &str, cols: &[&str]| Panel {
        title: title.to_owned(),
        columns: cols
            .iter()
            .filter(|c| has(c))
            .map(|c| (*c).to_owned())
            .collect(),
    };
    let mut panels = match kind {
        PlantKind::Velocity => vec![
            panel("Velocity and reference", &["velocity", "reference"]),
            panel("Tracking error", &["error"]),
            panel(
                "Disturbance and its estimate",
                &["disturbance", "disturbance_estimate"],
            ),
            if has("theta_hat") {
                panel("Frequency estimate θ̂ (→ ω²)", &["theta_hat"])
            } else {
                panel("Command", &["u"])
            },
        ],
        PlantKind::Output => {
            let base = crate::simulate::OUTPUT_COLUMNS.len();
            let internals: Vec<&str> = trace.specs()[base..].iter().map(|s| &*s.name).collect();
            let mut p = vec![
                panel("Output", &["y"]),
                panel("Command", &["u"]),
                panel("Disturbance", &["disturbance"]),
            ];
            if !internals.is_empty() {
                p.push(panel("Compensator internals", &internals));
            }
            p
        }
    };
    panels.retain(|p| !p.columns.is_empty());
    panels
}

fn y_label(trace: &TimeResponse, columns: &[String]) -> String {
    let specs: Vec<_> = columns.iter().filter_map(|c| trace.spec(c)).collect();
    match specs.as_slice() {
        [one] => format!("{} [{}]", one.name, one.unit),
        many => {
            let mut units: Vec<&str> = many.iter().map(|s| s.unit).collect();
            units.dedup();
            format!("[{}]", units.join(", "))
        }
    }
}

/// The panels of one trace, ready to draw: each line is the [`Series::reduced`] envelope
/// of its column, which draws the picture of the whole column.
pub fn trace_panels(trace: &TimeResponse, panels: &[Panel]) -> Vec<PanelPlot> {
    let t = trace.t();
    panels
        .iter()
        .map(|p| PanelPlot {
            title: p.title.clone(),
            x_label: "t [s]".to_owned(),
            y_label: y_label(trace, &p.columns),
            series: p
                .columns
                .iter()
                .filter_map(|c| {
                    let spec = trace.spec(c)?;
                    Some(Series::reduced(spec.label, t, trace.column(c)?))
                })
                .collect(),
            log_x: false,
            log_y: false,
        })
        .filter(|p| !p.series.is_empty())
        .collect()
}

/// Panels overlaying the compensators of a scenario: the error (or output), the
/// command, and θ̂ where some compensator has it (each line a [`Series::reduced`]
/// envelope, as in [`trace_panels`]).
pub fn comparison_panels(runs: &[Run]) -> Vec<PanelPlot> {
    let Some(first) = runs.first() else {
        return Vec::new();
    };
    let ecol = error_column(&first.result.trace);
    let mut cols = vec![(ecol, "Tracking error" as &str), ("u", "Command")];
    if ecol == "y" {
        cols[0].1 = "Output";
    }
    if runs
        .iter()
        .any(|r| r.result.trace.column("theta_hat").is_some())
    {
        cols.push(("theta_hat", "Frequency estimate θ̂"));
    }
    cols.iter()
        .map(|(c, title)| PanelPlot {
            title: (*title).to_owned(),
            x_label: "t [s]".to_owned(),
            y_label: first
                .result
                .trace
                .spec(c)
                .map_or_else(|| (*c).to_owned(), |s| format!("{} [{}]", s.name, s.unit)),
            series: runs
                .iter()
                .filter_map(|r| {
                    Some(Series::reduced(
                        r.controller.as_str(),
                        r.result.trace.t(),
                        r.result.trace.column(c)?,
                    ))
                })
                .collect(),
            log_x: false,
            log_y: false,
        })
        .collect()
}

/// The files written for one scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// The output folder.
    pub dir: PathBuf,
    /// Each file, relative to `dir`.
    pub files: Vec<PathBuf>,
}

/// Which figures [`write_outputs_with`] draws beside the traces and `metrics.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Figures {
    /// `<controller>.png` for each run, and `comparison.png` when there are several.
    #[default]
    Png,
    /// None: the CSVs and `metrics.json` alone. Drawing and compressing a figure is about
    /// 30 % of a short run's process (the Fig. 2 run: 22-24 ms CPU with it, 15-17 ms
    /// without), which a script that runs many scenarios and reads only the numbers need
    /// not pay.
    None,
}

/// Writes every output of `runs` into `dir` (created if needed): the traces,
/// `metrics.json` and the figures.
pub fn write_outputs(
    scenario: &Scenario,
    runs: &[Run],
    dir: &Path,
) -> Result<Written, OutputError> {
    write_outputs_with(scenario, runs, dir, Figures::Png)
}

/// [`write_outputs`] with the choice of figures.
pub fn write_outputs_with(
    scenario: &Scenario,
    runs: &[Run],
    dir: &Path,
    figures: Figures,
) -> Result<Written, OutputError> {
    write_all_or_nothing(dir, &scenario.name, |staging| {
        write_staged(scenario, runs, staging, figures)
    })
}

/// Creates `dir` if needed and lets `write` fill a fresh staging folder inside it
/// (named after `tag` and the process); the files `write` returns (relative paths) are
/// moved into `dir` only when it succeeded, so a failure leaves nothing that looks
/// complete.
pub fn write_all_or_nothing<E: From<OutputError>>(
    dir: &Path,
    tag: &str,
    write: impl FnOnce(&Path) -> Result<Vec<PathBuf>, E>,
) -> Result<Written, E> {
    if dir.exists() && !dir.is_dir() {
        return Err(OutputError::NotADirectory {
            path: dir.to_owned(),
        }
        .into());
    }
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    remove_stale_staging(dir)?;
    let staging = dir.join(format!("{STAGING_PREFIX}{tag}-{}", std::process::id()));
    std::fs::create_dir(&staging).map_err(io(&staging))?;
    let files = match write(&staging) {
        Ok(files) => files,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(e);
        }
    };
    let committed = commit(dir, &staging, &files);
    let _ = std::fs::remove_dir_all(&staging);
    committed?;
    Ok(Written {
        dir: dir.to_owned(),
        files,
    })
}

/// Moves the staged `files` into `dir`: first the manifest is cleared (so an interrupted
/// commit lists nothing), the files of the last run's manifest that are not written again
/// are removed, the new files moved in, and the new manifest written last. If a move fails,
/// the files already moved are removed again.
fn commit(dir: &Path, staging: &Path, files: &[PathBuf]) -> Result<(), OutputError> {
    let manifest = dir.join(MANIFEST);
    let old = read_manifest(dir);
    if manifest.exists() {
        std::fs::remove_file(&manifest).map_err(io(&manifest))?;
    }
    for f in old.iter().filter(|f| !files.contains(f)) {
        let p = dir.join(f);
        if p.is_file() {
            std::fs::remove_file(&p).map_err(io(&p))?;
        }
    }
    for (i, f) in files.iter().enumerate() {
        let (from, to) = (staging.join(f), dir.join(f));
        let moved = clear_name(&to).and_then(|()| std::fs::rename(&from, &to));
        if let Err(e) = moved {
            for done in &files[..i] {
                let _ = std::fs::remove_file(dir.join(done));
            }
            return Err(io(&to)(e));
        }
    }
    let list: String = files.iter().map(|f| format!("{}\n", f.display())).collect();
    let tmp = staging.join(MANIFEST);
    std::fs::write(&tmp, list).map_err(io(&tmp))?;
    std::fs::rename(&tmp, &manifest).map_err(io(&manifest))?;
    Ok(())
}

/// On Linux, removes the last run's regular file at `to`, so that the move is into a
/// free name, as in an empty folder: a rename over an existing file makes ext4
/// (`auto_da_alloc`) write the new file's blocks out inside the rename, 4 % of the AEC
/// run's CPU, for a crash-durability the commit does not promise (it never syncs). The
/// manifest is already cleared, so an interruption here leaves a folder that lists
/// nothing. Elsewhere the rename replaces the file itself (on Windows even one another
/// program holds open, whose removal would leave the name taken).
fn clear_name(to: &Path) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    if std::fs::symlink_metadata(to).is_ok_and(|m| m.is_file()) {
        return std::fs::remove_file(to);
    }
    let _ = to;
    Ok(())
}

fn write_staged(
    scenario: &Scenario,
    runs: &[Run],
    staging: &Path,
    figures: Figures,
) -> Result<Vec<PathBuf>, OutputError> {
    let mut files = Vec::new();
    let results: Vec<Result<Vec<PathBuf>, OutputError>> = {
        use rayon::prelude::*;
        runs.par_iter()
            .map(|r| {
                let mut out = Vec::new();
                let csv = PathBuf::from(format!("{}.csv", r.controller));
                let path = staging.join(&csv);
                let file = std::fs::File::create(&path).map_err(io(&path))?;
                let (trace, _) = r.result.trace.finite_rows();
                trace
                    .write_csv(std::io::BufWriter::new(file))
                    .map_err(io(&path))?;
                out.push(csv);
                if figures == Figures::None {
                    return Ok(out);
                }
                let trace = trace.as_ref();
                let panels = scenario
                    .panels
                    .clone()
                    .unwrap_or_else(|| default_panels(scenario.plant_kind(), trace));
                let png = PathBuf::from(format!("{}.png", r.controller));
                write_png(
                    &staging.join(&png),
                    &format!("{} — {}", scenario.name, r.controller),
                    &trace_panels(trace, &panels),
                    2,
                )?;
                out.push(png);
                Ok(out)
            })
            .collect()
    };
    for r in results {
        files.extend(r?);
    }
    if runs.len() > 1 && figures == Figures::Png {
        let png = PathBuf::from("comparison.png");
        write_png(
            &staging.join(&png),
            &format!("{} — comparison", scenario.name),
            &comparison_panels(runs),
            2,
        )?;
        files.push(png);
    }
    let json = PathBuf::from("metrics.json");
    let path = staging.join(&json);
    let text = serde_json::to_string_pretty(&metrics_json(scenario, runs)).map_err(|e| {
        OutputError::Io {
            path: path.clone(),
            source: e.into(),
        }
    })?;
    std::fs::write(&path, text + "\n").map_err(io(&path))?;
    files.push(json);
    Ok(files)
}

/// Writes `metrics.json` of runs that kept no trace into `dir` (created if needed), with
/// the same all-or-nothing staging as [`write_outputs`]. There is no CSV and no figure:
/// both are drawn from the trace.
pub fn write_streamed_outputs(
    scenario: &Scenario,
    runs: &[Run<Streamed>],
    dir: &Path,
) -> Result<Written, OutputError> {
    write_all_or_nothing(dir, &scenario.name, |staging| {
        let json = PathBuf::from("metrics.json");
        let path = staging.join(&json);
        let text =
            serde_json::to_string_pretty(&streamed_metrics_json(scenario, runs)).map_err(|e| {
                OutputError::Io {
                    path: path.clone(),
                    source: e.into(),
                }
            })?;
        std::fs::write(&path, text + "\n").map_err(io(&path))?;
        Ok(vec![json])
    })
}

fn row(name: &str, q: &Quantifiers, stop: Option<f64>) -> String {
    let mut s = format!(
        "{name:<16} {:>10.4e} {:>10.4e} {:>10.4e} {:>10.4e} {:>10.4e} {:>10.4e} {:>10.4e} {:>10.4e}",
        q.max_abs_error,
        q.mean_abs_error,
        q.error_variance,
        q.rms_error,
        q.max_abs_u,
        q.integral_u_squared,
        q.mean_u,
        q.u_variance
    );
    if let Some(t) = stop {
        let _ = write!(s, "  (stopped at t = {t} s)");
    }
    s
}

/// A plain-text summary of the Table II quantifiers, one line per compensator and
/// window.
pub fn summary_table(scenario: &Scenario, runs: &[Run]) -> String {
    let e = runs
        .first()
        .map_or("error", |r| error_column(&r.result.trace));
    let mut out = summary_header(scenario, e);
    for r in runs {
        let (trace, _) = r.result.trace.finite_rows();
        let trace = trace.as_ref();
        let end = trace.t().last().copied().unwrap_or(0.0);
        let windows = scenario
            .windows
            .iter()
            .map(|w| quantifiers(trace, w.start, w.end));
        summary_rows(&mut out, scenario, r, quantifiers(trace, 0.0, end), windows);
    }
    out
}

/// [`summary_table`] of runs that kept no trace, from their streamed metrics.
pub fn streamed_summary_table(scenario: &Scenario, runs: &[Run<Streamed>]) -> String {
    let e = runs
        .first()
        .map_or("error", |r| r.result.trace.error_column());
    let mut out = summary_header(scenario, e);
    for r in runs {
        let m = &r.result.trace;
        let windows = (0..scenario.windows.len()).filter_map(|i| m.window(i));
        summary_rows(&mut out, scenario, r, m.whole(), windows);
    }
    out
}

fn summary_rows<R>(
    out: &mut String,
    scenario: &Scenario,
    run: &Run<R>,
    whole: Quantifiers,
    windows: impl Iterator<Item = Quantifiers>,
) {
    let stop = run.result.stop.as_ref().map(|s| s.t);
    let _ = writeln!(out, "{}", row(&run.controller, &whole, stop));
    for (w, q) in scenario.windows.iter().zip(windows) {
        let _ = writeln!(out, "{}", row(&format!("  [{}]", w.name), &q, None));
    }
}

fn summary_header(scenario: &Scenario, e: &str) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "scenario {}", scenario.name);
    let _ = writeln!(
        out,
        "{:<16} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "controller",
        format!("max|{e}|"),
        format!("mean|{e}|"),
        format!("var {e}"),
        format!("rms {e}"),
        "max|u|",
        "∫u²dt",
        "mean u",
        "var u"
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_one(dir: &Path, text: &'static str) -> Result<Written, OutputError> {
        write_all_or_nothing(dir, "t", |staging| {
            std::fs::write(staging.join("a.csv"), text).map_err(io(staging))?;
            Ok(vec![PathBuf::from("a.csv")])
        })
    }

    fn staging_left(dir: &Path) -> Vec<String> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .filter(|n| n.starts_with(STAGING_PREFIX))
            .collect()
    }

    /// A rerun replaces the last run's file of the same name (removed first on Linux,
    /// replaced by the rename elsewhere): the new contents, listed, no staging left.
    #[test]
    fn a_rerun_replaces_a_file_of_the_same_name() {
        let dir = tempfile::tempdir().unwrap();
        write_one(dir.path(), "first\n").unwrap();
        write_one(dir.path(), "second\n").unwrap();
        let a = std::fs::read_to_string(dir.path().join("a.csv")).unwrap();
        assert_eq!(a, "second\n");
        assert_eq!(read_manifest(dir.path()), [PathBuf::from("a.csv")]);
        assert!(staging_left(dir.path()).is_empty());
    }

    /// What killed runs leave, a staging folder or a file under a staging name (the
    /// manifest's staging file of earlier versions), is removed by the next run's
    /// preparation, `--force` or not (a leftover file used to make every later run fail
    /// with "Not a directory").
    #[test]
    fn leftovers_of_killed_runs_do_not_block_the_folder() {
        let dir = tempfile::tempdir().unwrap();
        write_one(dir.path(), "first\n").unwrap();
        std::fs::create_dir_all(dir.path().join(format!("{STAGING_PREFIX}t-1/inner"))).unwrap();
        std::fs::write(
            dir.path().join(format!("{STAGING_PREFIX}manifest-1")),
            "a.csv\n",
        )
        .unwrap();
        prepare_output_dir(dir.path(), false).unwrap();
        assert!(staging_left(dir.path()).is_empty());
        write_one(dir.path(), "second\n").unwrap();
        assert_eq!(read_manifest(dir.path()), [PathBuf::from("a.csv")]);
    }

    /// A symbolic link at a file's name is replaced by the file; what it points to is
    /// left as it was.
    #[cfg(unix)]
    #[test]
    fn a_link_at_the_name_is_replaced_not_followed() {
        let dir = tempfile::tempdir().unwrap();
        let elsewhere = dir.path().join("elsewhere.txt");
        std::fs::write(&elsewhere, "keep\n").unwrap();
        std::os::unix::fs::symlink(&elsewhere, dir.path().join("a.csv")).unwrap();
        write_one(dir.path(), "new\n").unwrap();
        let a = dir.path().join("a.csv");
        assert!(!std::fs::symlink_metadata(&a).unwrap().is_symlink());
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "new\n");
        assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "keep\n");
    }

    /// After a good run, a rerun whose second file cannot take its name (a folder stands
    /// there) fails: the file it moved is removed again, the manifest lists nothing, and
    /// the folder in the way is left as it was.
    #[test]
    fn a_failed_move_leaves_nothing_listed() {
        let dir = tempfile::tempdir().unwrap();
        write_one(dir.path(), "first\n").unwrap();
        assert!(!read_manifest(dir.path()).is_empty());
        std::fs::create_dir_all(dir.path().join("b.csv/inside")).unwrap();
        let r: Result<_, OutputError> = write_all_or_nothing(dir.path(), "t", |staging| {
            for f in ["a.csv", "b.csv"] {
                std::fs::write(staging.join(f), "x\n").map_err(io(staging))?;
            }
            Ok(vec![PathBuf::from("a.csv"), PathBuf::from("b.csv")])
        });
        assert!(r.is_err());
        assert!(
            !dir.path().join("a.csv").exists(),
            "the moved file is removed"
        );
        assert!(read_manifest(dir.path()).is_empty());
        assert!(!dir.path().join(MANIFEST).exists());
        assert!(dir.path().join("b.csv/inside").is_dir());
        assert!(staging_left(dir.path()).is_empty());
    }
}
