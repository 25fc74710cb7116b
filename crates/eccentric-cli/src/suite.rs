//! `eccentric suite DIR --out OUT`: every scenario of DIR with every compensator it lists,
//! in parallel with a progress bar, into OUT/suite.md, OUT/suite.csv and two figures
//! (the library's [`eccentric_sim::suite`]).

use super::Failure;
use anyhow::Context;
use eccentric_sim::suite;
use std::path::{Path, PathBuf};

/// The flags of `eccentric suite`.
#[derive(clap::Args)]
pub struct Args {
    /// The folder of scenarios (`*.toml`).
    dir: PathBuf,
    /// Output folder (created if needed; written only if everything succeeded).
    #[arg(long, short)]
    out: PathBuf,
    /// The case whose residual order spectrum is drawn.
    #[arg(long, default_value = "speed-010")]
    spectrum_case: String,
    /// Do not print the table.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(args: &Args) -> Result<(), Failure> {
    let start = std::time::Instant::now();
    let scenarios = suite::load(&args.dir).map_err(|e| match e {
        suite::SuiteError::Io { .. } => Failure::Other(e.into()),
        other => Failure::Input(other.to_string()),
    })?;
    let total: usize = scenarios.iter().map(|s| s.controllers.len()).sum();
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "suite [{bar:40}] {pos}/{len} cases×methods, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    if args.quiet {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let rows = suite::run(&scenarios, &|| bar.inc(1));
    bar.finish_and_clear();
    let md = suite::markdown(&rows);
    let (by_speed, spectrum) = suite::plots(&rows, &args.spectrum_case);
    let out: &Path = &args.out;
    eccentric_sim::output::write_all_or_nothing::<eccentric_sim::output::OutputError>(
        out,
        "suite",
        |staging| {
            let put = |name: &str, text: &str| {
                let p = staging.join(name);
                std::fs::write(&p, text).map_err(eccentric_sim::output::io(&p))
            };
            put("suite.md", &md)?;
            put("suite.csv", &suite::csv(&rows))?;
            let figures = [
                ("ripple-by-speed.png", by_speed),
                ("residual-spectrum.png", spectrum),
            ];
            let mut files = vec![PathBuf::from("suite.md"), PathBuf::from("suite.csv")];
            for (name, panel) in figures {
                let title = panel.title.clone();
                eccentric_sim::plot::write_png(&staging.join(name), &title, &[panel], 1)?;
                files.push(PathBuf::from(name));
            }
            Ok(files)
        },
    )
    .context("writing the suite")?;
    if !args.quiet {
        print!("{md}");
        println!(
            "ran {} scenario(s), {} run(s) in {:.1} s; wrote {}",
            scenarios.len(),
            rows.len(),
            start.elapsed().as_secs_f64(),
            out.display()
        );
    }
    Ok(())
}
