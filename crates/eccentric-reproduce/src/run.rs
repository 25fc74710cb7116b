//! `eccentric reproduce` as a library call: find the scenario folder, validate every
//! file, run them in parallel, write their outputs and `report.md`.
//!
//! The binary only parses its flags, prints and maps [`ReproduceError`] to an exit code;
//! everything here is tested without spawning it.

use crate::{Claim, Results, ScenarioResult, Section, Verdict, render_markdown, sections_timed};
use eccentric_sim::output::{
    OUTPUT_KINDS, OutputError, io, prepare_output_dir, write_all_or_nothing, write_outputs,
};
use eccentric_sim::scenario::{Run, Scenario, ScenarioError};
use rayon::prelude::*;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The folder looked for when no `--scenarios` folder is given, relative to the working
/// directory.
pub const DEFAULT_SCENARIO_DIR: &str = "scenarios";

/// Why a reproduction could not be completed.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    /// No scenario folder: neither the given one nor `./scenarios` exists.
    #[error(
        "no scenario folder at {} (looked {}); run from the repository's root or pass --scenarios DIR",
        looked.display(),
        if *given { "where --scenarios points" } else { "in the working directory" }
    )]
    NoScenarioFolder {
        /// The folder looked for (absolute where the working directory is known).
        looked: PathBuf,
        /// Whether it came from `--scenarios`.
        given: bool,
    },
    /// The folder holds no `*.toml`.
    #[error("no scenario file (*.toml) in {}", .0.display())]
    NoScenarioFile(PathBuf),
    /// A scenario file is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// Two files use one scenario name (their outputs would overwrite each other).
    #[error("{}: name: scenario name `{name}` is used by another file in {}", file.display(), dir.display())]
    DuplicateName {
        /// The second file with the name.
        file: PathBuf,
        /// The name.
        name: String,
        /// The scenario folder.
        dir: PathBuf,
    },
    /// The scenario folder could not be listed.
    #[error("reading the scenario folder {}: {source}", dir.display())]
    ReadDir {
        /// The folder.
        dir: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A scenario's traces, metrics or plots could not be written.
    #[error("writing the outputs of {scenario}: {source}")]
    Output {
        /// The scenario.
        scenario: String,
        /// The cause.
        source: OutputError,
    },
    /// An output folder is not one this tool may write into (a file, or a folder with
    /// files no earlier run listed, without `force`), or the report could not be staged.
    #[error("{context}: {source}")]
    Folder {
        /// What was being done.
        context: &'static str,
        /// The cause.
        source: OutputError,
    },
    /// The report could not be written.
    #[error("writing {}: {source}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

impl ReproduceError {
    /// Whether the error is the user's input (a scenario folder or file): exit code 2.
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            ReproduceError::NoScenarioFolder { .. }
                | ReproduceError::NoScenarioFile(_)
                | ReproduceError::Scenario(_)
                | ReproduceError::DuplicateName { .. }
                | ReproduceError::Folder {
                    source: OutputError::Stale { .. } | OutputError::NotADirectory { .. },
                    ..
                }
        )
    }
}

/// The scenario folder: `given` if any, else [`DEFAULT_SCENARIO_DIR`]; a relative path
/// is relative to the working directory, and is returned as it was given so that the
/// outputs (`metrics.json`'s `source`) name the files the way the user did.
///
/// There is deliberately no fallback to the source tree the binary was built from: a
/// report must say which files it measured, and an installed binary has no source tree.
pub fn scenario_dir(given: Option<&Path>) -> Result<PathBuf, ReproduceError> {
    let dir = given.unwrap_or(Path::new(DEFAULT_SCENARIO_DIR)).to_owned();
    if dir.is_dir() {
        return Ok(dir);
    }
    let looked = match std::env::current_dir() {
        Ok(cwd) if dir.is_relative() => cwd.join(&dir),
        _ => dir,
    };
    Err(ReproduceError::NoScenarioFolder {
        looked,
        given: given.is_some(),
    })
}

/// One scenario's run, as reported while the reproduction proceeds.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioTiming {
    /// The scenario's name.
    pub name: String,
    /// How many compensators it ran.
    pub controllers: usize,
    /// Wall-clock seconds of its runs.
    pub seconds: f64,
}

/// A finished reproduction.
#[derive(Debug, Clone)]
pub struct Reproduction {
    /// The report's sections, with every claim and verdict.
    pub sections: Vec<Section>,
    /// Where `report.md` was written.
    pub report: PathBuf,
    /// Wall-clock seconds from the first run to the written report.
    pub seconds: f64,
    /// Wall-clock seconds of the scenarios' runs (in parallel across scenarios).
    pub run_seconds: f64,
    /// Wall-clock seconds of writing the traces, metrics and figures (overlapping the
    /// sections).
    pub write_seconds: f64,
    /// Each section's title and the wall-clock seconds it took to measure (the sections
    /// run in parallel, so these overlap).
    pub section_seconds: Vec<(String, f64)>,
}

impl Reproduction {
    /// Every claim, in report order.
    pub fn claims(&self) -> impl Iterator<Item = &Claim> {
        self.sections.iter().flat_map(|s| &s.claims)
    }

    /// How many claims hold.
    pub fn holds(&self) -> usize {
        self.claims()
            .filter(|c| c.verdict == Verdict::Holds)
            .count()
    }
}

/// Runs every `*.toml` in `scenarios` (all validated before any is run), writes each
/// scenario's outputs to `out/<name>/` and the report to `out/report.md` (through a
/// temporary file, so a failed run leaves no half-written report). `progress` is called
/// once per scenario, in name order, as its outputs are written.
///
/// Every output folder is checked before anything is simulated
/// ([`prepare_output_dir`]): a folder holding files of the outputs' kinds that no earlier
/// run listed in its manifest is refused unless `force` (which removes them).
pub fn reproduce(
    scenarios: &Path,
    out: &Path,
    force: bool,
    mut progress: impl FnMut(&ScenarioTiming),
) -> Result<Reproduction, ReproduceError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(scenarios)
        .map_err(|source| ReproduceError::ReadDir {
            dir: scenarios.to_owned(),
            source,
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(ReproduceError::NoScenarioFile(scenarios.to_owned()));
    }
    // Parsed in parallel: a repetitive controller's K2 is designed by the convex solver
    // as its scenario is read (8 designs, about a quarter of a second in all). The first
    // file in name order that fails is the one reported, as when read one by one.
    let parsed: Vec<Scenario> = files
        .par_iter()
        .map(|f| Scenario::from_file(f))
        .collect::<Vec<_>>()
        .into_iter()
        .collect::<Result<_, _>>()?;
    let mut names = BTreeSet::new();
    for s in &parsed {
        if !names.insert(s.name.clone()) {
            return Err(ReproduceError::DuplicateName {
                file: s.source.clone(),
                name: s.name.clone(),
                dir: scenarios.to_owned(),
            });
        }
    }
    let folder = |context| move |source| ReproduceError::Folder { context, source };
    let started = std::time::SystemTime::now();
    prepare_output_dir(out, force).map_err(folder("preparing the output folder"))?;
    for s in &parsed {
        prepare_output_dir(&out.join(&s.name), force)
            .map_err(folder("preparing the output folder"))?;
    }
    let start = Instant::now();
    let done: Vec<(Scenario, Vec<Run>, f64)> = parsed
        .into_par_iter()
        .map(|s| {
            let t0 = Instant::now();
            let runs = s.run();
            let dt = t0.elapsed().as_secs_f64();
            (s, runs, dt)
        })
        .collect();
    let ran = start.elapsed().as_secs_f64();
    let mut results = Results {
        out_dir: out.to_owned(),
        ..Default::default()
    };
    let mut timings = Vec::with_capacity(done.len());
    for (s, runs, seconds) in done {
        timings.push(ScenarioTiming {
            name: s.name.clone(),
            controllers: runs.len(),
            seconds,
        });
        let sub = PathBuf::from(&s.name);
        results.scenarios.insert(
            s.name.clone(),
            ScenarioResult {
                scenario: s,
                runs,
                dir: sub,
            },
        );
    }
    let write_err = |path: &Path| {
        let path = path.to_owned();
        move |source| ReproduceError::Write { path, source }
    };
    std::fs::create_dir_all(out).map_err(write_err(out))?;
    // The sections read the runs, not the files: the writing of the traces and figures
    // (in parallel across scenarios) and the measuring of the claims proceed side by side.
    let ((written, write_seconds), timed) = rayon::join(
        || {
            let t0 = Instant::now();
            let w = results
                .scenarios
                .par_iter()
                .map(|(name, r)| {
                    write_outputs(&r.scenario, &r.runs, &out.join(&r.dir)).map_err(|source| {
                        ReproduceError::Output {
                            scenario: name.clone(),
                            source,
                        }
                    })
                })
                .collect::<Result<Vec<_>, _>>();
            (w, t0.elapsed().as_secs_f64())
        },
        || sections_timed(&results),
    );
    written?;
    for t in &timings {
        progress(t);
    }
    let section_seconds = timed.iter().map(|(s, dt)| (s.title.clone(), *dt)).collect();
    let secs: Vec<Section> = timed.into_iter().map(|(s, _)| s).collect();
    let md = render_markdown(&secs, &results);
    let report = out.join("report.md");
    // The report's figures are drawn into `out` while it is measured. They are moved
    // into the report's staging and committed with it, so that they are listed as this
    // run's own: committed apart, a rerun into the folder removed them as the last run's
    // leftovers (its manifest listed them, the report's commit did not).
    let figures: Vec<PathBuf> = std::fs::read_dir(out)
        .map_err(write_err(out))?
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
        .filter(|name| name != Path::new("report.md"))
        .collect();
    write_all_or_nothing(out, "report", |staging| {
        let p = staging.join("report.md");
        std::fs::write(&p, md).map_err(io(&p))?;
        let mut files = vec![PathBuf::from("report.md")];
        for f in &figures {
            let (from, to) = (out.join(f), staging.join(f));
            std::fs::rename(&from, &to).map_err(io(&from))?;
            files.push(f.clone());
        }
        Ok::<_, OutputError>(files)
    })
    .map_err(folder("writing the report"))?;
    Ok(Reproduction {
        sections: secs,
        report,
        seconds: start.elapsed().as_secs_f64(),
        run_seconds: ran,
        write_seconds,
        section_seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn repo(p: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
    }

    #[test]
    fn a_missing_scenario_folder_is_an_input_error_naming_where_it_looked() {
        // `cargo test` runs in the crate's folder, which has no `scenarios/`.
        let e = scenario_dir(None).unwrap_err();
        let msg = e.to_string();
        let looked = std::env::current_dir().unwrap().join("scenarios");
        assert!(msg.contains(&looked.display().to_string()), "{msg}");
        assert!(msg.contains("in the working directory"), "{msg}");
        assert!(msg.contains("--scenarios"), "{msg}");
        assert!(e.is_input());
        let tmp = tempfile::tempdir().unwrap();
        let missing = tmp.path().join("elsewhere");
        let e = scenario_dir(Some(&missing)).unwrap_err();
        assert!(
            e.to_string().contains(&missing.display().to_string()),
            "{e}"
        );
        assert!(e.to_string().contains("where --scenarios points"), "{e}");
        assert_eq!(scenario_dir(Some(tmp.path())).unwrap(), tmp.path());
    }

    #[test]
    fn an_empty_folder_and_a_duplicate_name_are_input_errors() {
        let dir = tempfile::tempdir().unwrap();
        let out = tempfile::tempdir().unwrap();
        let e = reproduce(dir.path(), out.path(), false, |_| {}).unwrap_err();
        assert!(matches!(e, ReproduceError::NoScenarioFile(_)) && e.is_input());
        for f in ["a.toml", "b.toml"] {
            std::fs::copy(repo("scenarios/aec-simulation.toml"), dir.path().join(f)).unwrap();
        }
        let e = reproduce(dir.path(), out.path(), false, |_| {}).unwrap_err();
        assert!(matches!(e, ReproduceError::DuplicateName { .. }) && e.is_input());
        assert!(e.to_string().contains("b.toml"), "{e}");
        assert!(!out.path().join("report.md").exists());
    }

    #[test]
    fn one_section_s_scenario_gives_that_section_with_every_claim_holding() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::copy(
            repo("scenarios/aec-simulation.toml"),
            dir.path().join("aec-simulation.toml"),
        )
        .unwrap();
        let out = tempfile::tempdir().unwrap();
        let mut seen = Vec::new();
        let r = reproduce(dir.path(), out.path(), false, |t| seen.push(t.name.clone())).unwrap();
        assert_eq!(seen, ["aec-simulation"]);
        assert_eq!(r.sections.len(), 1);
        assert!(r.claims().count() > 0);
        assert_eq!(r.holds(), r.claims().count());
        let md = std::fs::read_to_string(&r.report).unwrap();
        assert!(md.contains("(aec-simulation/aec.png)"));
        assert!(!out.path().join(".report.md.partial").exists());
        // A rerun into the same folder writes the same files (it used to remove the
        // figures drawn beside the report as the last run's leftovers).
        let files = |d: &Path| {
            let mut v: Vec<String> = std::fs::read_dir(d)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            v.sort();
            v
        };
        let first = files(out.path());
        assert!(
            first.contains(&"aec-simulation-theory.png".to_owned()),
            "{first:?}"
        );
        reproduce(dir.path(), out.path(), false, |_| {}).unwrap();
        assert_eq!(files(out.path()), first);
        let manifest =
            std::fs::read_to_string(out.path().join(eccentric_sim::output::MANIFEST)).unwrap();
        assert!(manifest.lines().any(|l| l == "aec-simulation-theory.png"));
    }
}
