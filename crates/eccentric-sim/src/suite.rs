//! The benchmark suite: every scenario of a folder with every compensator it lists, into
//! one table (issue 12).
//!
//! Each (case, method) row reports, over the scenario's `late` window (`[metrics]`
//! windows; the last quarter of the run without one):
//!
//! * `rms`, `peak`: RMS and peak of the speed error `e = v_d − v` (rad/s), measured
//!   *between* the samples as well as at them: a time-sampled method's run is integrated
//!   in [`PIECES_PER_SAMPLE`] pieces an interval with the plant recorded at each, an
//!   angle-sampled one's at every integration step ([`simulate_between`]); the RMS is
//!   weighted by the time each point stands for. At the samples alone, a method that
//!   zeroes the error there (the harmonic AFC, the repetitive controller) would show the
//!   error it never sees as none;
//! * `reduction`: the RMS of the case's `pi` row over this row's (1 for the PI itself);
//! * `effort`: the RMS of the command `u` at the samples (N m);
//! * `calibration_s`: the simulated time of the table's calibration (empty otherwise);
//! * `settling_s`: after the case's change (a drift's start or a load step), how long
//!   until `|e|` stays below twice the late window's peak (empty without a change);
//! * `memory_bytes`: what a drive holds, from [`crate::scenario::ControllerKind::cost`];
//! * `ns_per_update`: the median wall time of one `update` of the compensator as the
//!   simulator calls it, measured here (5 batches of 20 000 calls on a steady sample after
//!   1 000 warm-up calls). A microbenchmark on a shared machine: compare rows of one run.
//!
//! The rows are sorted by case then by the scenario's order of methods; a run is
//! deterministic except for `ns_per_update`.

use crate::controller::Sample;
use crate::scenario::{ControllerSpec, PlantSpec, Scenario, ScenarioError};
use crate::simulate::simulate_between;
use crate::spectrum::order_spectrum;
use eccentric::{Measurement, Setpoint};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One (case, method) of the suite.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The scenario's name.
    pub case: String,
    /// The controller's name.
    pub method: String,
    /// Whether the run completed (else it stopped: diverged or stalled).
    pub completed: bool,
    /// RMS speed error over the late window (rad/s).
    pub rms: f64,
    /// Peak speed error over the late window (rad/s).
    pub peak: f64,
    /// The PI row's `rms` over this one's.
    pub reduction: f64,
    /// RMS command over the late window (N m).
    pub effort: f64,
    /// Simulated calibration time (s).
    pub calibration_s: Option<f64>,
    /// Settling after the case's change (s).
    pub settling_s: Option<f64>,
    /// Bytes a drive holds.
    pub memory_bytes: usize,
    /// Median wall time of one update (ns).
    pub ns_per_update: f64,
    /// The mean speed over the late window (rad/s).
    pub speed: f64,
    /// The residual's order spectrum over the late window: `(order, amplitude)`, orders
    /// 1–200, if the window holds a whole revolution of one direction.
    pub spectrum: Option<Vec<(f64, f64)>>,
}

/// Why the suite could not run.
#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    /// The folder could not be listed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The folder.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The folder holds no scenario.
    #[error("{}: no scenario (*.toml) in the folder", .0.display())]
    Empty(PathBuf),
}

/// The scenario files of `dir` (`*.toml`, not recursing), sorted by name.
pub fn scenario_files(dir: &Path) -> Result<Vec<PathBuf>, SuiteError> {
    let io = |source| SuiteError::Io {
        path: dir.to_owned(),
        source,
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(SuiteError::Empty(dir.to_owned()));
    }
    Ok(files)
}

/// Reads every scenario of `dir` (in parallel: the lookup tables calibrate as they are
/// read); the first invalid one (in file order) is the error.
pub fn load(dir: &Path) -> Result<Vec<Scenario>, SuiteError> {
    let files = scenario_files(dir)?;
    let read: Vec<Result<Scenario, ScenarioError>> =
        files.par_iter().map(|f| Scenario::from_file(f)).collect();
    read.into_iter()
        .map(|r| r.map_err(SuiteError::from))
        .collect()
}

/// The late window of a scenario: its `late` window, or the last quarter of the run.
pub fn late_window(s: &Scenario) -> (f64, f64) {
    s.windows
        .iter()
        .find(|w| w.name == "late")
        .map_or((0.75 * s.simulation.duration, s.simulation.duration), |w| {
            (w.start, w.end)
        })
}

/// Runs every (scenario, controller) pair in parallel; `tick` is called after each.
pub fn run(scenarios: &[Scenario], tick: &(dyn Fn() + Sync)) -> Vec<Row> {
    let pairs: Vec<(usize, usize)> = scenarios
        .iter()
        .enumerate()
        .flat_map(|(i, s)| (0..s.controllers.len()).map(move |j| (i, j)))
        .collect();
    let mut rows: Vec<(usize, usize, Row)> = pairs
        .par_iter()
        .map(|&(i, j)| {
            let row = case(&scenarios[i], &scenarios[i].controllers[j]);
            tick();
            (i, j, row)
        })
        .collect();
    rows.sort_by_key(|(i, j, _)| (*i, *j));
    let mut rows: Vec<Row> = rows.into_iter().map(|(_, _, r)| r).collect();
    for i in 0..rows.len() {
        let base = rows
            .iter()
            .find(|r| r.case == rows[i].case && r.method == "pi")
            .map(|r| r.rms);
        rows[i].reduction = base.map_or(f64::NAN, |b| b / rows[i].rms);
    }
    rows
}

/// Pieces each sample interval of a time-sampled method is measured in: the speed
/// between samples, where the command is held and the compensator cannot see. 4 divides
/// the suite's RK4 substeps, so the measured run takes the plain run's steps.
pub const PIECES_PER_SAMPLE: u32 = 4;

fn case(s: &Scenario, c: &ControllerSpec) -> Row {
    let mut k = c.kind.build();
    let (result, dense) = simulate_between(
        s.plant.plant(),
        &s.reference,
        s.sensor,
        k.as_mut(),
        &s.simulation,
        PIECES_PER_SAMPLE,
    );
    let (a, b) = late_window(s);
    // The command and its effort at the samples; the speed error between them too.
    let ts = result.trace.t();
    let u = result.trace.column("u").unwrap_or(&[]);
    let (ulo, uhi) = (
        ts.partition_point(|&tt| tt < a),
        ts.partition_point(|&tt| tt <= b),
    );
    let u_late = &u[ulo.min(u.len())..uhi.max(ulo).min(u.len())];
    let effort = (u_late.iter().map(|v| v * v).sum::<f64>() / u_late.len().max(1) as f64).sqrt();
    let trace = &dense;
    let t = trace.t();
    let col = |name: &str| trace.column(name).unwrap_or(&[]);
    let (e, x, v) = (col("error"), col("position"), col("velocity"));
    let lo = t.partition_point(|&tt| tt < a);
    let hi = t.partition_point(|&tt| tt <= b).max(lo);
    // Weighted by the time each point stands for (the angle-sampled methods' points are
    // their integration steps, not evenly spaced).
    let rms = |y: &[f64]| {
        let (mut sum, mut span) = (0.0, 0.0);
        for k in lo..hi.min(y.len()).min(t.len()).saturating_sub(1) {
            let dt = t[k + 1] - t[k];
            sum += y[k] * y[k] * dt;
            span += dt;
        }
        if span > 0.0 {
            (sum / span).sqrt()
        } else {
            f64::NAN
        }
    };
    let complete = result.stop.is_none() && hi > lo + 1;
    let peak = e[lo.min(e.len())..hi.min(e.len())]
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let change = match &s.plant {
        PlantSpec::Machine(m) => m.changes().first().copied(),
        _ => None,
    };
    let settling_s = change.map(|tc| {
        let last = (0..e.len().min(t.len()))
            .rev()
            .find(|&k| t[k] >= tc && e[k].abs() > 2.0 * peak);
        last.map_or(0.0, |k| t[k] - tc)
    });
    let spectrum = order_spectrum(&x[lo..hi.min(x.len())], &e[lo..hi.min(e.len())], 512)
        .ok()
        .map(|sp| {
            sp.orders
                .iter()
                .zip(&sp.amplitude)
                .filter(|(o, _)| **o >= 1.0 && **o <= 200.0)
                .map(|(o, a)| (*o, *a))
                .collect()
        });
    let speed = v[lo.min(v.len())..hi.min(v.len())].iter().sum::<f64>() / (hi - lo).max(1) as f64;
    let cost = c.kind.cost();
    Row {
        case: s.name.clone(),
        method: c.name.clone(),
        completed: complete,
        rms: if complete { rms(e) } else { f64::NAN },
        peak: if complete { peak } else { f64::NAN },
        reduction: f64::NAN,
        effort,
        calibration_s: cost.calibration_time,
        settling_s: if complete { settling_s } else { None },
        memory_bytes: cost.memory_bytes,
        ns_per_update: ns_per_update(c, speed),
        speed,
        spectrum,
    }
}

/// The median time of one update at a steady sample (module docs).
fn ns_per_update(c: &ControllerSpec, speed: f64) -> f64 {
    let mut k = c.kind.build();
    let h = 1e-3;
    let sample = |n: usize| {
        let t = n as f64 * h;
        Sample {
            t,
            measurement: Measurement {
                position: speed * t,
                velocity: speed,
            },
            setpoint: Setpoint {
                velocity: speed,
                acceleration: 0.0,
            },
            ..Sample::default()
        }
    };
    let mut n = 0;
    let mut sink = 0.0;
    for _ in 0..1000 {
        sink += k.update(&sample(n));
        n += 1;
    }
    let mut batches: Vec<f64> = (0..5)
        .map(|_| {
            let start = std::time::Instant::now();
            for _ in 0..20_000 {
                sink += k.update(&sample(n));
                n += 1;
            }
            start.elapsed().as_secs_f64() * 1e9 / 20_000.0
        })
        .collect();
    std::hint::black_box(sink);
    batches.sort_by(f64::total_cmp);
    batches[2]
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or(String::new(), |v| format!("{v:.digits$}"))
}

/// `suite.csv`: one row per (case, method), the columns of the module docs.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "case,method,completed,speed,rms,peak,reduction,effort,calibration_s,settling_s,memory_bytes,ns_per_update\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{:e},{:e},{},{:e},{},{},{},{:.1}",
            r.case,
            r.method,
            r.completed,
            r.speed,
            r.rms,
            r.peak,
            r.reduction,
            r.effort,
            opt(r.calibration_s, 3),
            opt(r.settling_s, 3),
            r.memory_bytes,
            r.ns_per_update
        );
    }
    s
}

fn reduction(r: &Row) -> String {
    if !r.completed {
        "stopped".into()
    } else if r.reduction >= 100.0 {
        format!("{:.0}", r.reduction)
    } else {
        format!("{:.2}", r.reduction)
    }
}

/// `suite.md`: the reduction table (cases × methods), then every row in full.
pub fn markdown(rows: &[Row]) -> String {
    let mut methods: Vec<&str> = Vec::new();
    let mut cases: Vec<&str> = Vec::new();
    for r in rows {
        if !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
        if !cases.contains(&r.case.as_str()) {
            cases.push(&r.case);
        }
    }
    let mut s = String::from(
        "# The suite\n\nReduction of the late-window RMS speed error against the PI alone (× ; \
         higher is better; `stopped`: the run diverged or stalled; empty: not run on that case), \
         and the PI's RMS error (rad/s):\n\n",
    );
    let _ = writeln!(
        s,
        "| case | PI rms (rad/s) | {} |",
        methods[1..].join(" | ")
    );
    let _ = writeln!(s, "|---|---|{}", "---|".repeat(methods.len() - 1));
    for c in &cases {
        let find = |m: &str| rows.iter().find(|r| r.case == *c && r.method == m);
        let pi = find("pi").map_or(String::new(), |r| format!("{:.3e}", r.rms));
        let cells: Vec<String> = methods[1..]
            .iter()
            .map(|m| find(m).map_or(String::new(), reduction))
            .collect();
        let _ = writeln!(s, "| {c} | {pi} | {} |", cells.join(" | "));
    }
    // What each method costs, the exact figures only (a timing per update is in the
    // rows below): the same in every case unless a case changes it, then the range.
    s.push_str(
        "\n## What each method costs\n\nMemory of the compensator's state and table (bytes) and the simulated time of its calibration (s); the measured time per update is in the rows below (a timing, it varies with the machine):\n\n| method | memory (B) | calibration (s) |\n|---|---|---|\n",
    );
    for m in &methods {
        let of = |value: &dyn Fn(&Row) -> Option<f64>| -> (f64, f64) {
            rows.iter()
                .filter(|r| r.method == *m)
                .filter_map(value)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                    (lo.min(x), hi.max(x))
                })
        };
        let span = |(lo, hi): (f64, f64), digits: usize| -> String {
            if lo > hi {
                "—".into()
            } else if lo == hi {
                format!("{lo:.digits$}")
            } else {
                format!("{lo:.digits$}–{hi:.digits$}")
            }
        };
        let memory = span(of(&|r: &Row| Some(r.memory_bytes as f64)), 0);
        let calibration = span(of(&|r: &Row| r.calibration_s), 1);
        let _ = writeln!(s, "| {m} | {memory} | {calibration} |");
    }
    s.push_str(
        "\n## Every row\n\n| case | method | rms (rad/s) | peak (rad/s) | reduction | effort (N m) | calibration (s) | settling (s) | memory (B) | ns/update |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.3e} | {:.3e} | {} | {:.3e} | {} | {} | {} | {:.0} |",
            r.case,
            r.method,
            r.rms,
            r.peak,
            reduction(r),
            r.effort,
            opt(r.calibration_s, 1),
            opt(r.settling_s, 3),
            r.memory_bytes,
            r.ns_per_update
        );
    }
    s
}

/// The ripple-by-speed chart (the constant-speed cases, named `speed-*`: RMS error
/// against speed, one line per method, log–log) and the residual order spectrum of
/// every method in `case`.
pub fn plots(rows: &[Row], case: &str) -> (crate::plot::PanelPlot, crate::plot::PanelPlot) {
    use crate::plot::{PanelPlot, Series};
    let mut methods: Vec<&str> = Vec::new();
    for r in rows {
        if !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
    }
    let by_speed: Vec<Series> = methods
        .iter()
        .map(|m| {
            let pts: Vec<&Row> = rows
                .iter()
                .filter(|r| r.method == *m && r.case.starts_with("speed-") && r.completed)
                .collect();
            Series {
                label: (*m).to_owned(),
                x: pts.iter().map(|r| r.speed.abs()).collect(),
                y: pts.iter().map(|r| r.rms).collect(),
            }
        })
        .collect();
    let spectra = methods
        .iter()
        .filter_map(|m| {
            let r = rows.iter().find(|r| r.case == case && r.method == *m)?;
            let sp = r.spectrum.as_ref()?;
            Some(Series {
                label: (*m).to_owned(),
                x: sp.iter().map(|p| p.0).collect(),
                y: sp.iter().map(|p| p.1.max(1e-12)).collect(),
            })
        })
        .collect();
    (
        PanelPlot {
            title: if by_speed.iter().any(|s| !s.x.is_empty()) {
                "Ripple by speed: late-window RMS speed error".into()
            } else {
                "Ripple by speed: no constant-speed case (speed-*) in this suite".into()
            },
            x_label: "speed (rad/s)".into(),
            y_label: "RMS error (rad/s)".into(),
            series: by_speed,
            log_x: true,
            log_y: true,
        },
        PanelPlot {
            title: format!("Residual order spectrum of the speed error, {case}"),
            x_label: "order (per revolution)".into(),
            y_label: "amplitude (rad/s)".into(),
            series: spectra,
            log_x: false,
            log_y: true,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_or_missing_folder_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        assert!(matches!(load(dir.path()), Err(SuiteError::Empty(_))));
        assert!(matches!(
            load(&dir.path().join("none")),
            Err(SuiteError::Io { .. })
        ));
        std::fs::write(dir.path().join("bad.toml"), "name = 3\n").unwrap();
        let e = load(dir.path()).unwrap_err().to_string();
        assert!(e.contains("bad.toml:1:"), "{e}");
    }
}
