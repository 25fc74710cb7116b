//! `eccentric identify`: the flags, a progress bar, and the library's identification.

use super::Failure;
use anyhow::Context;
use eccentric_sim::identify::log::{Columns, Condition};
use eccentric_sim::identify::reference::read_reference;
use eccentric_sim::identify::report::{Export, OutputSpec, summary, write_identification};
use eccentric_sim::identify::{Options, Orders, identify_file};
use std::path::PathBuf;

/// The flags of `eccentric identify`.
#[derive(clap::Args)]
pub struct Args {
    /// The log (CSV with a header row).
    file: PathBuf,
    /// Column of the shaft angle (rad, unwrapped or wrapped; counts with --counts-per-rev).
    #[arg(long)]
    position: String,
    /// Column of the velocity (rad/s) [default: differentiate the position].
    #[arg(long)]
    velocity: Option<String>,
    /// Column of the torque or current the speed loop commanded.
    #[arg(long)]
    torque: String,
    /// Column of the time (s).
    #[arg(long)]
    time: Option<String>,
    /// Sample time (s), when the log has no time column.
    #[arg(long)]
    sample_time: Option<f64>,
    /// Multiplies the torque column (for example N m per A).
    #[arg(long, default_value_t = 1.0)]
    torque_constant: f64,
    /// The unit of the torque after --torque-constant, for labels.
    #[arg(long, default_value = "unit of the torque column")]
    unit: String,
    /// Inertia J (torque unit · s²/rad) [default: estimated from the log].
    #[arg(long)]
    inertia: Option<f64>,
    /// Encoder counts per revolution, when the position (and velocity) are in counts.
    #[arg(long)]
    counts_per_rev: Option<f64>,
    /// Fit these orders (comma-separated) instead of choosing them.
    #[arg(long, value_delimiter = ',', conflicts_with = "max_order")]
    orders: Option<Vec<u32>>,
    /// Choose orders among 1 … N.
    #[arg(long, default_value_t = 60)]
    max_order: u32,
    /// Family-wise error rate of the order selection.
    #[arg(long, default_value_t = 0.01)]
    alpha: f64,
    /// Keep only rows where COLUMN=VALUE (repeatable).
    #[arg(long = "where", value_name = "COLUMN=VALUE")]
    conditions: Vec<String>,
    /// Compare the parts of the log by the values of this column (e.g. an on/off flag).
    #[arg(long)]
    compare: Option<String>,
    /// First time kept (s).
    #[arg(long)]
    from: Option<f64>,
    /// Last time kept (s).
    #[arg(long)]
    to: Option<f64>,
    /// Drop rows with NaN or infinite values (counted) instead of refusing the log.
    #[arg(long)]
    skip_bad_rows: bool,
    /// Rows of table.csv and of the C header.
    #[arg(long, default_value_t = 3600)]
    bins: usize,
    /// Exports, comma-separated: odrive, moteus, c, scenario.
    #[arg(long, value_delimiter = ',')]
    export: Vec<String>,
    /// Do not run the AEC observer diagnostic.
    #[arg(long)]
    no_aec: bool,
    /// An earlier identify.json to set the harmonics beside, order by order.
    #[arg(long, value_name = "IDENTIFY_JSON")]
    reference: Option<PathBuf>,
    /// Output folder (created if needed; written only if everything succeeded).
    #[arg(long, short)]
    out: PathBuf,
    /// Do not print the summary.
    #[arg(long, short)]
    quiet: bool,
}

/// Runs `eccentric identify`.
pub fn run(a: &Args) -> Result<(), Failure> {
    let input = |m: String| Failure::Input(m);
    let mut o = Options::new(Columns {
        position: a.position.clone(),
        velocity: a.velocity.clone(),
        torque: a.torque.clone(),
        time: a.time.clone(),
    });
    o.log.sample_time = a.sample_time;
    o.log.torque_constant = a.torque_constant;
    o.log.counts_per_rev = a.counts_per_rev;
    o.log.conditions = a
        .conditions
        .iter()
        .map(|c| Condition::parse(c).map_err(|m| input(format!("--where: {m}"))))
        .collect::<Result<_, _>>()?;
    o.log.from = a.from;
    o.log.to = a.to;
    o.log.skip_bad_rows = a.skip_bad_rows;
    o.log.compare = a.compare.clone();
    o.inertia = a.inertia;
    o.aec = !a.no_aec;
    o.reference = match &a.reference {
        Some(p) => Some(read_reference(p).map_err(|m| input(format!("--reference: {m}")))?),
        None => None,
    };
    o.orders = match &a.orders {
        Some(v) => Orders::Given(v.clone()),
        None => Orders::Auto {
            max_order: a.max_order,
            alpha: a.alpha,
        },
    };
    if !(2..=1_000_000).contains(&a.bins) {
        return Err(input(format!(
            "--bins: must be 2 … 1000000, got {}",
            a.bins
        )));
    }
    let exports = a
        .export
        .iter()
        .map(|e| Export::parse(e).map_err(|m| input(format!("--export: {m}"))))
        .collect::<Result<Vec<_>, _>>()?;
    let size = std::fs::metadata(&a.file).map(|m| m.len()).unwrap_or(0);
    // A bar only for long files, and only on a terminal (indicatif hides it otherwise).
    let bar = (size > 16 << 20).then(|| {
        let b = indicatif::ProgressBar::new(size);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg} [{bar:40}] {bytes}/{total_bytes} {bytes_per_sec} eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_message("reading");
        b
    });
    let mut progress = |bytes: u64| {
        if let Some(b) = &bar {
            b.set_position(bytes);
        }
    };
    let start = std::time::Instant::now();
    let result = identify_file(&a.file, &o, &mut progress);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let id = result.map_err(|e| input(e.to_string()))?;
    let spec = OutputSpec {
        bins: a.bins,
        exports,
        unit: a.unit.clone(),
    };
    let written = write_identification(&id, &spec, &a.out).context("writing the outputs")?;
    if !a.quiet {
        print!("{}", summary(&id, &a.unit));
        println!(
            "identified in {:.2} s; wrote {} file(s) to {}",
            start.elapsed().as_secs_f64(),
            written.files.len(),
            a.out.display()
        );
    }
    Ok(())
}
