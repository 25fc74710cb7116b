//! `eccentric sweep` and `eccentric sweep-merge`: the command-line face of
//! `eccentric_sim::sweep` (options, the progress bar, the summary line).

use crate::Failure;
use anyhow::Context;
use clap::{Args, ValueEnum};
use eccentric_sim::sweep::{self, Axis, Grid, MergeError, RunError, Shard, SweepError};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::time::Instant;

/// Which traces a run or a sweep keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum TraceChoice {
    /// No trace: the metrics are accumulated as the run goes, in memory constant in its
    /// duration (the default of `sweep`).
    None,
    /// Every run's trace (the default of `run`; `sweep` writes them under DIR/traces/).
    All,
}

/// `eccentric sweep`.
#[derive(Debug, Args)]
pub(crate) struct SweepArgs {
    /// The scenario file (TOML; see docs/scenarios.md).
    file: PathBuf,
    /// PATH=VALUES: a field and its values, a comma-separated list of TOML values and
    /// ranges start:stop:step (controller.aec.gamma=1,2,5 reference.amplitude=5:40:5);
    /// repeat for a grid. A controller is named by its name (docs/sweep.md).
    #[arg(long = "set", value_name = "PATH=VALUES")]
    sets: Vec<String>,
    /// Repeat every point over N noise seeds (sensor.seed = the scenario's seed + 0 … N−1).
    #[arg(long, value_name = "N")]
    seeds: Option<u64>,
    /// Write every run's trace too.
    #[arg(long, value_enum, default_value = "none")]
    trace: TraceChoice,
    /// Run only the k-th of n slices of the grid (1 ≤ k ≤ n).
    #[arg(long, value_name = "k/n")]
    shard: Option<String>,
    /// Output folder: DIR/sweep.csv, DIR/sweep.json (created if needed).
    #[arg(long, short)]
    out: PathBuf,
    /// Print no progress bar and no summary.
    #[arg(long, short)]
    quiet: bool,
}

/// `eccentric sweep-merge`.
#[derive(Debug, Args)]
pub(crate) struct MergeArgs {
    /// The shards' output folders.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// The folder of the merged sweep.
    #[arg(long, short)]
    out: PathBuf,
}

impl From<SweepError> for Failure {
    fn from(e: SweepError) -> Self {
        Failure::Input(e.to_string())
    }
}

pub(crate) fn sweep(args: SweepArgs) -> Result<(), Failure> {
    let axes = args
        .sets
        .iter()
        .map(|s| {
            Axis::parse(s).map_err(|message| SweepError::Set {
                spec: s.clone(),
                message,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let shard = match &args.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::WHOLE,
    };
    let grid = Grid::from_file(&args.file, axes, args.seeds)?;
    if args.seeds.is_some() && !grid.seeds_matter() {
        eprintln!("warning: the scenario's sensor adds no noise: every seed gives the same run");
    }
    let points = shard.range(grid.len());
    grid.validate(points.clone())?;
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(points.len() as u64).with_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{wide_bar}] {pos}/{len} points ({per_sec}, ETA {eta})",
            )
            .context("the progress bar's template")?,
        )
    };
    let start = Instant::now();
    let summary = sweep::run(
        &grid,
        shard,
        &args.out,
        args.trace == TraceChoice::All,
        &|| bar.inc(1),
    )
    .map_err(|e| match e {
        RunError::Point(e) => Failure::from(e),
        io => Failure::Other(anyhow::Error::new(io).context("writing the sweep")),
    })?;
    bar.finish_and_clear();
    if !args.quiet {
        let secs = start.elapsed().as_secs_f64();
        let threads = rayon::current_num_threads();
        println!(
            "swept {} point(s) of {} (shard {shard}): {} run(s) in {secs:.2} s, {:.1} runs/s on {threads} thread(s); {} stopped early; wrote {}",
            summary.points.len(),
            grid.len(),
            summary.rows,
            summary.rows as f64 / secs.max(1e-9),
            summary.stopped,
            summary.csv.display()
        );
    }
    Ok(())
}

pub(crate) fn sweep_merge(args: MergeArgs) -> Result<(), Failure> {
    let merged = sweep::merge(&args.dirs, &args.out).map_err(|e| match e {
        MergeError::Input(m) => Failure::Input(m),
        io => Failure::Other(anyhow::Error::new(io).context("merging the sweeps")),
    })?;
    println!(
        "merged {} shard(s): {} row(s) into {}",
        merged.shards,
        merged.rows,
        merged.csv.display()
    );
    Ok(())
}
