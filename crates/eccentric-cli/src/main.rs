//! `eccentric`: run scenario files, reproduce the papers.
//!
//! ```text
//! eccentric run FILE --out DIR        traces, metrics.json and plots of one scenario
//! eccentric reproduce [--out DIR]     every paper scenario, and report.md with the claims
//! eccentric check FILE...             validate scenario files without running them
//! eccentric identify LOG.csv ... --out DIR   a drive log's periodic disturbance (docs/identify.md)
//! ```
//!
//! Exit codes: 0 success, 2 invalid input (a scenario file or the command line), 1 any
//! other failure (for example a file that cannot be written).
#![forbid(unsafe_code)]

use anyhow::Context;
use clap::{Parser, Subcommand};
use eccentric_sim::output::{
    OUTPUT_KINDS, OutputError, add_to_manifest, prepare_output_dir, summary_table,
    write_all_or_nothing, write_outputs,
};
use eccentric_sim::reproduce::{Results, ScenarioResult, Verdict, render_markdown, sections};
use eccentric_sim::scenario::{Scenario, ScenarioError};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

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
    },
    /// Run every scenario under the scenarios folder and write DIR/report.md with each
    /// paper claim, the paper's value, ours and whether it holds.
    Reproduce {
        /// Output folder (created if needed).
        #[arg(long, short, default_value = "report")]
        out: PathBuf,
        /// Folder of scenario files [default: ./scenarios, else the repository's].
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
    /// Identify the position-periodic disturbance in a drive's log (CSV): orders,
    /// amplitudes and phases with intervals, report and firmware tables (docs/identify.md).
    Identify(Box<identify::Args>),
}

mod identify;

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
        } => run(&file, &out, quiet, force),
        Command::Reproduce {
            out,
            scenarios,
            force,
        } => reproduce(&out, scenarios, force),
        Command::Check { files } => check(&files),
        Command::Identify(args) => identify::run(&args),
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

fn run(file: &Path, out: &Path, quiet: bool, force: bool) -> Result<(), Failure> {
    let scenario = Scenario::from_file(file)?;
    // Before simulating: a folder that cannot be written fails now, not after the run.
    prepare_output_dir(out, force).map_err(|e| output_failure("preparing the output folder", e))?;
    let start = Instant::now();
    let runs = scenario.run();
    let written = write_outputs(&scenario, &runs, out)
        .map_err(|e| output_failure("writing the outputs", e))?;
    if !quiet {
        print!("{}", summary_table(&scenario, &runs));
        println!(
            "ran {} controller(s) in {:.2} s; wrote {} file(s) to {}",
            runs.len(),
            start.elapsed().as_secs_f64(),
            written.files.len(),
            out.display()
        );
    }
    for r in &runs {
        if let Some(stop) = &r.result.stop {
            eprintln!(
                "warning: `{}` stopped at t = {} s: {}",
                r.controller, stop.t, stop.reason
            );
        }
    }
    Ok(())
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

fn scenario_dir(given: Option<PathBuf>) -> PathBuf {
    given.unwrap_or_else(|| {
        let here = PathBuf::from("scenarios");
        if here.is_dir() {
            here
        } else {
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
        }
    })
}

fn reproduce(out: &Path, scenarios: Option<PathBuf>, force: bool) -> Result<(), Failure> {
    let dir = scenario_dir(scenarios);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .with_context(|| format!("reading the scenario folder {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Failure::Input(format!(
            "no scenario file (*.toml) in {}",
            dir.display()
        )));
    }
    // Validate everything before running anything.
    let parsed: Vec<Scenario> = files
        .iter()
        .map(|f| Scenario::from_file(f))
        .collect::<Result<_, _>>()?;
    let mut names = std::collections::BTreeSet::new();
    for s in &parsed {
        if !names.insert(s.name.clone()) {
            return Err(Failure::Input(format!(
                "{}: name: scenario name `{}` is used by another file in {}",
                s.source.display(),
                s.name,
                dir.display()
            )));
        }
    }
    let started = std::time::SystemTime::now();
    // Every output folder checked before anything is simulated.
    prepare_output_dir(out, force).map_err(|e| output_failure("preparing the output folder", e))?;
    for s in &parsed {
        prepare_output_dir(&out.join(&s.name), force)
            .map_err(|e| output_failure("preparing the output folder", e))?;
    }
    let start = Instant::now();
    let done: Vec<(Scenario, Vec<eccentric_sim::scenario::Run>, f64)> = parsed
        .into_par_iter()
        .map(|s| {
            let t0 = Instant::now();
            let runs = s.run();
            let dt = t0.elapsed().as_secs_f64();
            (s, runs, dt)
        })
        .collect();
    let mut results = Results {
        out_dir: out.to_owned(),
        ..Default::default()
    };
    for (s, runs, dt) in done {
        let sub = PathBuf::from(&s.name);
        write_outputs(&s, &runs, &out.join(&sub))
            .map_err(|e| output_failure(&format!("writing the outputs of {}", s.name), e))?;
        println!(
            "ran {:<28} {} controller(s) in {dt:6.2} s",
            s.name,
            runs.len()
        );
        results.scenarios.insert(
            s.name.clone(),
            ScenarioResult {
                scenario: s,
                runs,
                dir: sub,
            },
        );
    }
    let secs = sections(&results);
    let md = render_markdown(&secs, &results);
    let report = out.join("report.md");
    write_all_or_nothing(out, "report", |staging| {
        let p = staging.join("report.md");
        std::fs::write(&p, md).map_err(eccentric_sim::output::io(&p))?;
        Ok::<_, OutputError>(vec![PathBuf::from("report.md")])
    })
    .map_err(|e| output_failure("writing the report", e))?;
    // The report's figures are drawn into `out` while it is rendered: list them too, so
    // that the next run into this folder knows them as its own.
    let figures: Vec<PathBuf> = std::fs::read_dir(out)
        .with_context(|| format!("reading {}", out.display()))?
        .flatten()
        .filter(|e| {
            let p = e.path();
            p.is_file()
                && p.extension()
                    .and_then(|x| x.to_str())
                    .is_some_and(|x| OUTPUT_KINDS.contains(&x))
                && e.metadata()
                    .and_then(|m| m.modified())
                    .is_ok_and(|m| m >= started)
        })
        .map(|e| PathBuf::from(e.file_name()))
        .collect();
    add_to_manifest(out, &figures).map_err(|e| output_failure("writing the report", e))?;
    let claims: Vec<_> = secs.iter().flat_map(|s| &s.claims).collect();
    let holds = claims
        .iter()
        .filter(|c| c.verdict == Verdict::Holds)
        .count();
    println!(
        "{} of {} claims hold; report written to {} in {:.1} s",
        holds,
        claims.len(),
        report.display(),
        start.elapsed().as_secs_f64()
    );
    for c in claims.iter().filter(|c| c.verdict != Verdict::Holds) {
        let v = match &c.verdict {
            Verdict::Fails => "does not hold".to_owned(),
            Verdict::NotMeasured(w) => format!("not measured ({w})"),
            Verdict::Holds => unreachable!(),
        };
        println!("  {}: {} — {v}", c.source, c.statement);
    }
    Ok(())
}
