//! `eccentric`: run scenario files, reproduce the papers.
//!
//! ```text
//! eccentric run FILE --out DIR        traces, metrics.json and plots of one scenario
//! eccentric reproduce [--out DIR]     every paper scenario, and report.md with the claims
//! eccentric check FILE...             validate scenario files without running them
//! eccentric sweep FILE --set P=V… --out DIR   a parameter grid, one row of metrics per run
//! eccentric sweep-merge DIR… --out DIR   join the shards of a sweep
//! eccentric identify LOG.csv ... --out DIR   a drive log's periodic disturbance (docs/identify.md)
//! eccentric suite DIR --out OUT       every scenario × every compensator into one table
//! ```
//!
//! Exit codes: 0 success, 2 invalid input (a scenario file or the command line), 1 any
//! other failure (for example a file that cannot be written).
#![forbid(unsafe_code)]

use clap::{Parser, Subcommand, ValueEnum};
use eccentric_reproduce::{ReproduceError, Verdict};
use eccentric_sim::metrics::streaming::Rows;
use eccentric_sim::output::{
    Figures, OutputError, prepare_output_dir, streamed_summary_table, summary_table,
    write_outputs_with, write_streamed_outputs,
};
use eccentric_sim::scenario::{Run, Scenario, ScenarioError};
use eccentric_sim::simulate::{Simulated, Stop};
use eccentric_sim::trace::{Progress, TimeResponse};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

mod sweep;

#[derive(Parser)]
#[command(
    name = "eccentric",
    version,
    about = "Reject position-dependent periodic disturbances: simulate compensators from scenario files and reproduce their papers"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one scenario: DIR/<controller>.csv, DIR/metrics.json, DIR/<controller>.png.
    Run {
        /// The scenario file (TOML; see docs/scenarios.md).
        file: PathBuf,
        /// Output folder (created if needed).
        #[arg(long, short)]
        out: PathBuf,
        /// Do not print the summary table.
        #[arg(long, short)]
        quiet: bool,
        /// Replace files of the run's kinds (.csv, .png, .json, .md) in the output folder
        /// that no earlier run listed (without it the folder is refused).
        #[arg(long)]
        force: bool,
        /// `none`: keep no trace; write only metrics.json (no CSV, no figure), its
        /// metrics accumulated as the run goes, in memory constant in the duration.
        #[arg(long, value_enum, default_value = "all")]
        trace: sweep::TraceChoice,
        /// `none`: draw no figure; write the CSVs and metrics.json only (a figure is
        /// drawn from the trace: with `--trace none` there is none either way).
        #[arg(long, value_enum, default_value = "png")]
        figure: FigureChoice,
    },
    /// Run every scenario under the scenarios folder and write DIR/report.md with each
    /// paper claim, the paper's value, ours and whether it holds.
    Reproduce {
        /// Output folder (created if needed).
        #[arg(long, short, default_value = "report")]
        out: PathBuf,
        /// Folder of scenario files [default: ./scenarios, in the working directory].
        #[arg(long)]
        scenarios: Option<PathBuf>,
        /// Replace files of the run's kinds in the output folders that no earlier run
        /// listed (without it such a folder is refused).
        #[arg(long)]
        force: bool,
    },
    /// Validate scenario files without running them.
    Check {
        /// The scenario files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Run a scenario over a grid of field values (and noise seeds), in parallel:
    /// DIR/sweep.csv, one row of metrics per run (docs/sweep.md).
    Sweep(sweep::SweepArgs),
    /// Join the output folders of a sweep's shards into one.
    SweepMerge(sweep::MergeArgs),
    /// Identify the position-periodic disturbance in a drive's log (CSV): orders,
    /// amplitudes and phases with intervals, report and firmware tables (docs/identify.md).
    Identify(Box<identify::Args>),
    /// Run every scenario of a folder with every compensator it lists into one table:
    /// OUT/suite.md, OUT/suite.csv and figures (README, "The suite").
    Suite(suite::Args),
}

mod identify;
mod suite;

/// A failure and its exit code.
enum Failure {
    /// Bad input: exit code 2.
    Input(String),
    /// Anything else: exit code 1.
    Other(anyhow::Error),
}

impl From<ScenarioError> for Failure {
    fn from(e: ScenarioError) -> Self {
        Failure::Input(e.to_string())
    }
}

impl From<ReproduceError> for Failure {
    fn from(e: ReproduceError) -> Self {
        if e.is_input() {
            Failure::Input(e.to_string())
        } else {
            Failure::Other(e.into())
        }
    }
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Other(e)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            file,
            out,
            quiet,
            force,
            trace,
            figure,
        } => run(&file, &out, quiet, force, trace, figure),
        Command::Reproduce {
            out,
            scenarios,
            force,
        } => reproduce(&out, scenarios, force),
        Command::Check { files } => check(&files),
        Command::Sweep(args) => sweep::sweep(args),
        Command::SweepMerge(args) => sweep::sweep_merge(args),
        Command::Identify(args) => identify::run(&args),
        Command::Suite(args) => suite::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
        Err(Failure::Other(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

/// A failure to prepare or write an output folder: a folder that holds unlisted files is
/// the user's to resolve (exit 2), anything else exit 1. The message is rendered once
/// (the I/O error's text is part of it, not repeated as its source).
fn output_failure(context: &str, e: OutputError) -> Failure {
    match e {
        OutputError::Stale { .. } | OutputError::NotADirectory { .. } => {
            Failure::Input(format!("{context}: {e}"))
        }
        e => Failure::Other(anyhow::anyhow!("{context}: {e}")),
    }
}

/// Which figures `eccentric run` draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum FigureChoice {
    /// `<controller>.png` for each controller, and `comparison.png` when there are several.
    Png,
    /// No figure.
    None,
}

fn run(
    file: &Path,
    out: &Path,
    quiet: bool,
    force: bool,
    trace: sweep::TraceChoice,
    figure: FigureChoice,
) -> Result<(), Failure> {
    let scenario = Scenario::from_file(file)?;
    // Before simulating: a folder that cannot be written fails now, not after the run.
    prepare_output_dir(out, force).map_err(|e| output_failure("preparing the output folder", e))?;
    let start = Instant::now();
    let clock = AtomicU64::new(0);
    let (table, files, stops) = if trace == sweep::TraceChoice::None {
        let runs = with_progress(&scenario, &clock, quiet, || {
            scenario.run_with(|| Progress::new(scenario.streamed(Rows::Finite), &clock))
        });
        let written = write_streamed_outputs(&scenario, &runs, out)
            .map_err(|e| output_failure("writing the outputs", e))?;
        (
            streamed_summary_table(&scenario, &runs),
            written.files.len(),
            stops(&runs),
        )
    } else {
        let runs = with_progress(&scenario, &clock, quiet, || {
            scenario.run_with(|| Progress::new(TimeResponse::default(), &clock))
        });
        let figures = match figure {
            FigureChoice::Png => Figures::Png,
            FigureChoice::None => Figures::None,
        };
        let written = write_outputs_with(&scenario, &runs, out, figures)
            .map_err(|e| output_failure("writing the outputs", e))?;
        (
            summary_table(&scenario, &runs),
            written.files.len(),
            stops(&runs),
        )
    };
    if !quiet {
        print!("{table}");
        println!(
            "ran {} controller(s) in {:.2} s; wrote {files} file(s) to {}",
            stops.len(),
            start.elapsed().as_secs_f64(),
            out.display()
        );
    }
    for (controller, stop) in &stops {
        if let Some(stop) = stop {
            eprintln!(
                "warning: `{controller}` stopped at t = {} s: {}",
                stop.t, stop.reason
            );
        }
    }
    Ok(())
}

/// Runs `runs` (the scenario's compensators, each reporting its simulated time into
/// `clock`) with a progress bar on a terminal once it has taken a second: the simulated
/// time of all runs against their total, and an estimate of what is left. A long run
/// (hours of simulated time at a fine step are allowed) then shows that it moves.
fn with_progress<'c, R: eccentric_sim::trace::Record>(
    scenario: &Scenario,
    clock: &'c AtomicU64,
    quiet: bool,
    runs: impl FnOnce() -> Vec<Run<Progress<'c, R>>>,
) -> Vec<Run<R>> {
    let total = scenario.simulation.duration * scenario.controllers.len() as f64;
    let done = AtomicBool::new(false);
    let runs = std::thread::scope(|scope| {
        if !quiet {
            scope.spawn(|| {
                let start = Instant::now();
                let wait = |until: std::time::Duration| {
                    while start.elapsed() < until {
                        if done.load(Ordering::Relaxed) {
                            return false;
                        }
                        std::thread::sleep(std::time::Duration::from_millis(50));
                    }
                    true
                };
                if !wait(std::time::Duration::from_secs(1)) {
                    return;
                }
                let bar = indicatif::ProgressBar::new((total * 1e6) as u64);
                bar.set_style(
                    indicatif::ProgressStyle::with_template(
                        "run [{bar:40}] {percent:>3} % of the simulated time, eta {eta}",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                while !done.load(Ordering::Relaxed) {
                    bar.set_position(clock.load(Ordering::Relaxed));
                    std::thread::sleep(std::time::Duration::from_millis(100));
                }
                bar.finish_and_clear();
            });
        }
        let runs = runs();
        done.store(true, Ordering::Relaxed);
        runs
    });
    runs.into_iter()
        .map(|r| Run {
            controller: r.controller,
            result: Simulated {
                trace: r.result.trace.into_inner(),
                stop: r.result.stop,
            },
        })
        .collect()
}

/// Each run's compensator and how its run ended, with or without a trace.
fn stops<R>(runs: &[Run<R>]) -> Vec<(String, Option<Stop>)> {
    runs.iter()
        .map(|r| (r.controller.clone(), r.result.stop.clone()))
        .collect()
}

fn check(files: &[PathBuf]) -> Result<(), Failure> {
    let mut errors = Vec::new();
    for f in files {
        match Scenario::from_file(f) {
            Ok(s) => println!(
                "{}: ok ({}, {} controller(s))",
                f.display(),
                s.name,
                s.controllers.len()
            ),
            Err(e) => errors.push(e.to_string()),
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(Failure::Input(errors.join("\nerror: ")))
    }
}

fn reproduce(out: &Path, scenarios: Option<PathBuf>, force: bool) -> Result<(), Failure> {
    let dir = eccentric_reproduce::scenario_dir(scenarios.as_deref())?;
    let r = eccentric_reproduce::reproduce(&dir, out, force, |t| {
        println!(
            "ran {:<28} {} controller(s) in {:6.2} s",
            t.name, t.controllers, t.seconds
        );
    })?;
    println!("time: scenarios run in {:.2} s", r.run_seconds);
    println!(
        "time: traces, metrics and figures written in {:.2} s",
        r.write_seconds
    );
    for (title, dt) in &r.section_seconds {
        println!("time: section in {dt:6.2} s: {title}");
    }
    println!(
        "{} of {} claims hold; report written to {} in {:.1} s",
        r.holds(),
        r.claims().count(),
        r.report.display(),
        r.seconds
    );
    for c in r.claims() {
        let v = match &c.verdict {
            Verdict::Holds => continue,
            Verdict::Fails => "does not hold".to_owned(),
            Verdict::NotMeasured(w) => format!("not measured ({w})"),
        };
        println!("  {}: {} — {v}", c.source, c.statement);
    }
    Ok(())
}
