//! The papers' claims, measured.
//!
//! `eccentric reproduce` runs every scenario under `scenarios/`, then hands the results to
//! each paper's module here. A module turns the paper's statements into [`Claim`]s: the
//! statement, the paper's value, ours (computed from the traces, never typed in), and
//! whether it holds by a criterion the claim states. [`render_markdown`] lays them out
//! as `report.md`.
//!
//! Each paper has its own submodule, so that adding a paper adds a file.

mod aec_rig;
mod aec_simulation;
mod afc;
pub mod claim;
mod repetitive;
mod run;

pub use run::{
    DEFAULT_SCENARIO_DIR, ReproduceError, Reproduction, ScenarioTiming, reproduce, scenario_dir,
};

use eccentric_sim::scenario::{Run, Scenario};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Whether a claim held.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// Our measurement meets the stated criterion.
    Holds,
    /// It does not.
    Fails,
    /// It could not be measured (a scenario is missing or a run stopped early).
    NotMeasured(String),
}

impl Verdict {
    /// `Holds` if `ok`, else `Fails`.
    pub fn from(ok: bool) -> Self {
        if ok { Verdict::Holds } else { Verdict::Fails }
    }
}

/// One claim of a paper and what we measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// Where in the paper (`Sec. III, Fig. 2`).
    pub source: String,
    /// The statement, in the paper's words or close to them.
    pub statement: String,
    /// The paper's value or qualitative result.
    pub paper: String,
    /// Ours, measured, with the numbers.
    pub ours: String,
    /// The criterion applied to decide `verdict`.
    pub criterion: String,
    /// The verdict.
    pub verdict: Verdict,
}

/// A figure to link from the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Caption.
    pub caption: String,
    /// Path relative to the report.
    pub path: PathBuf,
}

/// The claims of one paper (or one part of it).
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// Heading.
    pub title: String,
    /// The paper, as a citation.
    pub paper: String,
    /// Scenario files this section used.
    pub scenarios: Vec<String>,
    /// The claims.
    pub claims: Vec<Claim>,
    /// Figures.
    pub figures: Vec<Figure>,
    /// Choices made where the paper is silent or wrong, and other remarks.
    pub notes: Vec<String>,
}

/// One scenario's results and where they were written.
#[derive(Debug, Clone)]
pub struct ScenarioResult {
    /// The scenario.
    pub scenario: Scenario,
    /// Its runs.
    pub runs: Vec<Run>,
    /// Its output folder, relative to the report.
    pub dir: PathBuf,
}

impl ScenarioResult {
    /// The run of the compensator called `name`.
    pub fn run(&self, name: &str) -> Option<&Run> {
        self.runs.iter().find(|r| r.controller == name)
    }
}

/// All scenario results of a `reproduce`, by scenario name.
#[derive(Debug, Clone, Default)]
pub struct Results {
    /// By scenario name.
    pub scenarios: BTreeMap<String, ScenarioResult>,
    /// The report's folder, where claim modules may write extra figures.
    pub out_dir: PathBuf,
}

impl Results {
    /// The results of scenario `name`.
    pub fn get(&self, name: &str) -> Option<&ScenarioResult> {
        self.scenarios.get(name)
    }
}

/// A section's claims, figures and notes, gathered while its claims are measured.
pub(crate) struct Collector<'r> {
    /// The results the claims are measured on.
    pub(crate) results: &'r Results,
    /// The claims so far.
    pub(crate) claims: Vec<Claim>,
    /// The figures so far.
    pub(crate) figures: Vec<Figure>,
    /// The notes so far.
    pub(crate) notes: Vec<String>,
}

impl Collector<'_> {
    /// Draws `panels` into `file` in the report folder and links it; if it cannot be
    /// drawn, a note says so.
    pub(crate) fn figure(
        &mut self,
        file: &str,
        title: &str,
        caption: &str,
        panels: &[eccentric_sim::plot::PanelPlot],
        columns: usize,
    ) {
        match draw_figure(self.results, file, title, caption, panels, columns) {
            Ok(f) => self.figures.push(f),
            Err(note) => self.notes.push(note),
        }
    }
}

/// Draws `panels` into `file` in the report folder: the figure to link, or the note
/// that says why it could not be drawn.
/// The gaps of a refinement study (`(h, gap)` a sample time, finest last) as the report
/// prints them, "1.23e-4 at h = 1 ms, …; ratios 2.01, …", and the ratios of successive
/// gaps, on which a convergence claim is judged.
pub(crate) fn refinement(gaps: &[(f64, f64)]) -> (String, Vec<f64>) {
    let ratios: Vec<f64> = gaps.windows(2).map(|w| w[0].1 / w[1].1).collect();
    let text = format!(
        "{}; ratios {}",
        gaps.iter()
            .map(|(h, g)| format!("{g:.2e} at h = {} ms", h * 1e3))
            .collect::<Vec<_>>()
            .join(", "),
        ratios
            .iter()
            .map(|r| format!("{r:.2}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    (text, ratios)
}

pub(crate) fn draw_figure(
    results: &Results,
    file: &str,
    title: &str,
    caption: &str,
    panels: &[eccentric_sim::plot::PanelPlot],
    columns: usize,
) -> Result<Figure, String> {
    let (abs, rel) = report_file(results, file);
    eccentric_sim::plot::write_png(&abs, title, panels, columns)
        .map(|()| Figure {
            caption: caption.into(),
            path: rel,
        })
        .map_err(|e| format!("figure {file} could not be drawn: {e}"))
}

/// Why a claim could not be measured: `Err` carries the reason.
pub(crate) type Measured<T> = Result<T, String>;

/// The run `controller` of scenario `scenario`, completed or not.
pub(crate) fn find_run<'r>(
    results: &'r Results,
    scenario: &str,
    controller: &str,
) -> Measured<(&'r ScenarioResult, &'r Run)> {
    let s = results
        .get(scenario)
        .ok_or_else(|| format!("scenario `{scenario}` was not found under scenarios/"))?;
    let r = s
        .run(controller)
        .ok_or_else(|| format!("scenario `{scenario}` has no controller `{controller}`"))?;
    Ok((s, r))
}

/// The run `controller` of scenario `scenario`, completed.
pub(crate) fn completed_run<'r>(
    results: &'r Results,
    scenario: &str,
    controller: &str,
) -> Measured<(&'r ScenarioResult, &'r Run)> {
    let (s, r) = find_run(results, scenario, controller)?;
    if let Some(stop) = &r.result.stop {
        return Err(format!(
            "run `{scenario}/{controller}` stopped at t = {} s: {}",
            stop.t, stop.reason
        ));
    }
    Ok((s, r))
}

/// Every paper's sections, evaluated on `results`.
///
/// A section none of whose scenarios was run (`eccentric reproduce --scenarios DIR` over
/// a folder without them) is left out of the report, and not computed.
pub fn sections(results: &Results) -> Vec<Section> {
    sections_timed(results)
        .into_iter()
        .map(|(s, _)| s)
        .collect()
}

/// [`sections`], each with the wall time it took to measure (s).
///
/// The sections are independent of one another, so they are measured in parallel (and
/// each spreads its own extra runs over the cores); the order of the result, and every
/// claim in it, is the same as measuring them one after another. A section's time is
/// its own wall time, which overlaps the others'.
pub fn sections_timed(results: &Results) -> Vec<(Section, f64)> {
    use rayon::prelude::*;
    type Paper = (&'static [&'static str], fn(&Results) -> Section);
    const PAPERS: [Paper; 4] = [
        (aec_simulation::SCENARIOS, aec_simulation::section),
        (aec_rig::SCENARIOS, aec_rig::section),
        (afc::SCENARIOS, afc::section),
        (repetitive::SCENARIOS, repetitive::section),
    ];
    PAPERS
        .par_iter()
        .filter(|(names, _)| names.iter().any(|n| results.get(n).is_some()))
        .map(|(_, section)| {
            let start = std::time::Instant::now();
            let s = section(results);
            (s, start.elapsed().as_secs_f64())
        })
        .collect()
}

fn escape(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// Renders the report.
pub fn render_markdown(sections: &[Section], results: &Results) -> String {
    let mut md = String::new();
    let all: Vec<&Claim> = sections.iter().flat_map(|s| &s.claims).collect();
    let holds = all.iter().filter(|c| c.verdict == Verdict::Holds).count();
    let fails = all.iter().filter(|c| c.verdict == Verdict::Fails).count();
    let _ = writeln!(md, "# eccentric — reproduction report\n");
    let _ = writeln!(
        md,
        "Generated by `eccentric reproduce` from {} scenario file(s). Every number in the \
         \"ours\" column is computed from the simulated traces written beside this report.\n",
        results.scenarios.len()
    );
    let _ = writeln!(
        md,
        "**{} claims: {holds} hold, {fails} do not, {} could not be measured.**\n",
        all.len(),
        all.len() - holds - fails
    );
    for s in sections {
        let _ = writeln!(md, "## {}\n", s.title);
        let _ = writeln!(md, "*{}*\n", s.paper);
        if !s.scenarios.is_empty() {
            let list: Vec<String> = s
                .scenarios
                .iter()
                .map(|n| format!("`scenarios/{n}.toml`"))
                .collect();
            let _ = writeln!(md, "Scenarios: {}\n", list.join(", "));
        }
        let _ = writeln!(
            md,
            "| where | claim | paper | ours (measured) | criterion | holds |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|");
        for c in &s.claims {
            let verdict = match &c.verdict {
                Verdict::Holds => "✅ yes".to_owned(),
                Verdict::Fails => "❌ no".to_owned(),
                Verdict::NotMeasured(why) => format!("⚠️ not measured: {}", escape(why)),
            };
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} |",
                escape(&c.source),
                escape(&c.statement),
                escape(&c.paper),
                escape(&c.ours),
                escape(&c.criterion),
                verdict
            );
        }
        let _ = writeln!(md);
        for f in &s.figures {
            let _ = writeln!(md, "![{}]({})\n", f.caption, f.path.display());
            let _ = writeln!(md, "*{}*\n", f.caption);
        }
        if !s.notes.is_empty() {
            let _ = writeln!(md, "Notes:\n");
            for n in &s.notes {
                let _ = writeln!(md, "- {n}");
            }
            let _ = writeln!(md);
        }
    }
    md
}

/// Path of a run's figure relative to the report.
pub(crate) fn figure_path(result: &ScenarioResult, file: &str) -> PathBuf {
    result.dir.join(file)
}

/// Relative path of `file` inside the report folder.
pub(crate) fn report_file(results: &Results, file: &str) -> (PathBuf, PathBuf) {
    (results.out_dir.join(file), Path::new(file).to_owned())
}
