//! # Identification: from a drive's log to the machine's position-periodic disturbance
//!
//! A drive engineer has a log of their machine: angle, speed and the torque (or
//! current) the speed loop put out. [`identify_file`] fits to the torque column
//!
//! ```text
//! y = o + c·s + b_s·v + J dv/dt + d(x) + e,     d(x) = Σ_k A_k cos(k x + φ_k)
//! ```
//!
//! (offset, Coulomb and viscous friction per direction `s`, inertia, and the
//! position-periodic part), with confidence intervals that allow for correlated
//! residuals, chooses the orders `k` by a stated rule when they are not given, checks
//! the fit with the AEC observer, and exports `d(x)` as the tables firmware loads.
//! One module per step: [`log`] reads and selects the rows, [`samples`] turns them into
//! the model's columns, [`moments`] gathers the sufficient statistics in one pass,
//! [`model`] fits and gives the intervals, [`select`] picks the orders, [`aec`] runs the
//! observer, [`reference`] sets the result beside an earlier one, [`export`] writes and
//! reads the tables, [`report`] writes the report.
//!
//! ## Sign convention
//!
//! `d(x)` is the position-periodic part **of the logged torque**: what a feedforward
//! adds to the command to cancel the ripple (what ODrive's and moteus's tables hold).
//! The simulator's plant is `J dv/dt = u + d_plant(x)`, the disturbance acting *with*
//! the command; at steady speed the loop's command is `u ≈ −d_plant(x) + friction`, so
//!
//! ```text
//! d_plant(x) = −d(x)        (disturbance.toml: amplitude A_k, phase φ_k + π)
//! ```
//!
//! With the inertia term in the model the identity is exact at any loop gain: the
//! plant gives `u = J dv/dt + F(v) − d_plant(x)`, so a stiff or a soft loop, which only
//! shares the ripple differently between `u` and `J dv/dt`, identifies the same `d`.
//! Without it (`J` neither given nor identifiable) `d` is the command's ripple, which
//! is `−d_plant` attenuated by the loop's sensitivity at `k·v`. Tested by simulating a
//! rigid plant with a known disturbance under PI, logging it and identifying it.
//!
//! ## Statistics
//!
//! One pass, `O(1)` work per row: the sufficient statistics come from binning the angle
//! with a first-order correction (relative error below 2·10⁻⁵ at order 120, see
//! [`moments`]); the least squares is solved with nalgebra on the `(5 + 2K)`-square
//! normal equations; the covariance is a batch-means sandwich with 20–40 blocks and
//! Student and F quantiles ([`model`]); orders are selected by Holm–Bonferroni
//! ([`select`]).
//!
//! ## The two real logs (`data/odri-cogging/`)
//!
//! What the fit finds in the shipped files (asserted by `tests/identify_real.rs`; the
//! README shows the command and its output):
//!
//! * **`stopped_data.csv`, the quasi-static map** (one revolution forward and back at
//!   held positions, 31 664 rows). Up to order 60 (the default), 18 and 12 lead,
//!   0.0421 A [0.0366, 0.0477] and 0.0305 A [0.0263, 0.0347], then 24 (0.0186 A) and
//!   36 (0.0138 A), as the data's README says; static friction of either sign,
//!   0.038 A, goes into the Coulomb term (the direction being the one each held
//!   position was approached from). Up to order 200 the map is dominated by **order
//!   72**, 0.183 A [0.182, 0.184], with its harmonic 144 (0.028 A); 72 is a multiple of
//!   12, 18, 24 and 36, and with it the residual falls from 0.134 A to 0.032 A.
//! * **`speed_test1.csv`, speed control at 6.28 rad/s** (`k_p = 0.09`), anticogging
//!   off for 15 s and on for 15 s. *Off*, the soft loop lets the cogging through to the
//!   speed: the shaft nearly stalls at the cogging peaks (it even runs backwards for a
//!   moment in 10 % of the samples, and its mean speed is 4.7 rad/s), the speed ripple is
//!   0.38 rad/s at order 18 and 2.7 rad/s at 72, and the current carries little ripple
//!   (0.011 A at 18, 0.062 A at 72; fits up to order 200). *On*, the current carries
//!   the table's feedforward: 0.0428 A at order 18 with phase −1.45 rad (the map:
//!   0.0418 A at −1.40 rad) and 0.196 A at 72 (the map: 0.183 A); the speed ripple falls
//!   ninefold at 18 (to 0.042 rad/s), tenfold at 24, fourfold at 72, and only by 7 % at
//!   12.
//!
//! So the two logs measure different things and need not agree: the map is the current
//! that *holds* the rotor against cogging and static friction, the running log's current
//! is what a soft speed loop commanded, which off is mostly absorbed by the rotor's
//! inertia (`J dv/dt`, the shaft's speed ripple) and on is the table itself. Adding
//! `J dv/dt` (estimated at 1.5·10⁻⁴ A s²/rad) does not recover the map from the "off"
//! part: the differentiated velocity of a nearly stalling shaft is noisy and delayed,
//! and stick–slip is not the model's friction. The estimated viscous terms come out
//! negative (−0.07 A s/rad), the mark of a closed loop (see [`samples`]) and of
//! stick–slip; they are reported, not trusted. The AEC observer diverges on this log
//! (see [`aec`]).

pub mod aec;
pub mod export;
pub mod log;
pub mod model;
pub mod moments;
pub mod reference;
pub mod report;
pub mod samples;
pub mod select;

use log::{Columns, LogError, LogSpec, Parts, ReadSummary, read_log};
use model::{Estimate, Fit, FitError, FitRequest, Harmonic, fit};
use samples::{Accumulator, Collected, Coverage, nuisance_candidates};
use std::path::{Path, PathBuf};

/// Which orders to fit.
#[derive(Debug, Clone, PartialEq)]
pub enum Orders {
    /// These orders (cycles per revolution).
    Given(Vec<u32>),
    /// Chosen among `1 … max_order` by Holm–Bonferroni at family-wise level `alpha`.
    Auto {
        /// The highest order tested.
        max_order: u32,
        /// Family-wise error rate.
        alpha: f64,
    },
}

/// Everything [`identify_file`] needs besides the file.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// How to read the log.
    pub log: LogSpec,
    /// The inertia `J` (torque unit · s²/rad), or `None` to estimate it.
    pub inertia: Option<f64>,
    /// The orders.
    pub orders: Orders,
    /// Hysteresis of the direction of motion (rad).
    pub reversal_band: f64,
    /// Two-sided confidence level of the intervals.
    pub confidence: f64,
    /// Run the AEC observer diagnostic.
    pub aec: bool,
    /// An earlier identification to set the harmonics beside ([`reference`]).
    pub reference: Option<reference::Reference>,
}

impl Options {
    /// Options with the defaults: the inertia estimated, orders chosen up to 60 at
    /// `α = 0.01`, a 1 mrad direction band, 95 % intervals, the AEC diagnostic on.
    pub fn new(columns: Columns) -> Self {
        Self {
            log: LogSpec {
                columns,
                sample_time: None,
                torque_constant: 1.0,
                counts_per_rev: None,
                conditions: Vec::new(),
                from: None,
                to: None,
                skip_bad_rows: false,
                compare: None,
            },
            inertia: None,
            orders: Orders::Auto {
                max_order: 60,
                alpha: 0.01,
            },
            reversal_band: 1e-3,
            confidence: 0.95,
            aec: true,
            reference: None,
        }
    }

    fn max_order(&self) -> u32 {
        match &self.orders {
            Orders::Given(o) => o.iter().copied().max().unwrap_or(1),
            Orders::Auto { max_order, .. } => *max_order,
        }
    }
}

/// Why a log could not be identified. Every variant is bad input (exit code 2).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    /// The file or its content.
    #[error(transparent)]
    Log(#[from] LogError),
    /// An option.
    #[error("{flag}: {message}")]
    Option {
        /// The flag.
        flag: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The selected rows do not support the fit.
    #[error("{}: {message}", file.display())]
    Data {
        /// The file.
        file: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// How the orders were chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// The rule, in words.
    pub rule: String,
    /// The full fit over every candidate order (for the spectrum), when chosen
    /// automatically.
    pub candidates: Vec<Harmonic>,
    /// The orders kept.
    pub kept: Vec<u32>,
    /// Whether the orders were chosen by the rule (else given with `--orders`, and kept
    /// whether they stand out of the noise or not).
    pub chosen: bool,
}

/// One part of a comparison (rows with one value of the comparison column).
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    /// The value.
    pub value: String,
    /// Its fit over the candidate orders (all of `1 … K`, or the given ones).
    pub fit: Fit,
    /// What it covers.
    pub coverage: Coverage,
    /// Its speed ripple by order (rad/s, index `k − 1`).
    pub speed_ripple: Vec<f64>,
}

/// A comparison of parts of the log.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The column.
    pub column: String,
    /// The parts, by value.
    pub parts: Vec<Part>,
}

/// The folded torque on one revolution, for the plot.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Folded {
    /// Bin centres (rad).
    pub angle: Vec<f64>,
    /// Mean of the torque less the nuisance part, per bin.
    pub torque: Vec<f64>,
    /// The fitted `d(x)` at the bin centres.
    pub fit: Vec<f64>,
}

/// The result of an identification.
#[derive(Debug, Clone, PartialEq)]
pub struct Identification {
    /// The log.
    pub source: PathBuf,
    /// The fit with the kept orders, harmonics sorted by amplitude, largest first.
    pub fit: Fit,
    /// How the orders were chosen.
    pub selection: Selection,
    /// Whether the inertia was given (else estimated, in `fit.nuisance[4]`).
    pub inertia_given: Option<f64>,
    /// What the selected rows cover.
    pub coverage: Coverage,
    /// The speed ripple by order (rad/s, index `k − 1`).
    pub speed_ripple: Vec<f64>,
    /// What was read.
    pub read: ReadSummary,
    /// The folded torque.
    pub folded: Folded,
    /// The AEC diagnostic, or why it did not run.
    pub aec: Result<aec::AecDiagnostic, String>,
    /// The comparison, if asked for.
    pub comparison: Option<Comparison>,
    /// The harmonics beside a reference identification's, if one was given.
    pub reference: Option<reference::Against>,
    /// The torque constant applied.
    pub torque_constant: f64,
    /// Warnings for the user.
    pub warnings: Vec<String>,
}

impl Identification {
    /// `d(x)`.
    pub fn disturbance(&self, x: f64) -> f64 {
        self.fit.disturbance(x)
    }

    /// The inertia used or estimated.
    pub fn inertia(&self) -> Option<f64> {
        self.inertia_given
            .or_else(|| self.fit.nuisance[4].map(|e| e.value))
    }
}

/// Rows kept in memory for the AEC diagnostic.
pub const AEC_ROWS: usize = 1_000_000;

fn check_options(o: &Options, csv: bool) -> Result<(), IdentifyError> {
    let bad = |flag, message: String| Err(IdentifyError::Option { flag, message });
    let l = &o.log;
    match (l.columns.time.is_some(), l.sample_time) {
        _ if !csv => {}
        (true, Some(_)) => {
            return bad(
                "--sample-time",
                "give either --time or --sample-time, not both".into(),
            );
        }
        (false, None) => {
            return bad(
                "--time",
                "give the time column (--time) or the sample time (--sample-time)".into(),
            );
        }
        (false, Some(h)) if !(h.is_finite() && h > 0.0) => {
            return bad("--sample-time", format!("must be positive, got {h}"));
        }
        _ => {}
    }
    if !(l.torque_constant.is_finite() && l.torque_constant != 0.0) {
        return bad(
            "--torque-constant",
            format!("must be a non-zero number, got {}", l.torque_constant),
        );
    }
    if let Some(n) = l.counts_per_rev
        && !(n.is_finite() && n > 0.0)
    {
        return bad("--counts-per-rev", format!("must be positive, got {n}"));
    }
    if let Some(j) = o.inertia
        && !(j.is_finite() && j >= 0.0)
    {
        return bad("--inertia", format!("must be zero or positive, got {j}"));
    }
    if let (Some(a), Some(b)) = (l.from, l.to)
        && a >= b
    {
        return bad("--to", format!("must be after --from ({a}), got {b}"));
    }
    if !(o.reversal_band.is_finite() && o.reversal_band > 0.0) {
        return bad(
            "--reversal-band",
            format!("must be positive, got {}", o.reversal_band),
        );
    }
    if !(o.confidence > 0.0 && o.confidence < 1.0) {
        return bad(
            "--confidence",
            format!("must be between 0 and 1, got {}", o.confidence),
        );
    }
    match &o.orders {
        Orders::Given(v) => {
            if v.is_empty() {
                return bad("--orders", "needs at least one order".into());
            }
            if let Some(k) = v.iter().find(|k| **k == 0 || **k > 1000) {
                return bad(
                    "--orders",
                    format!("orders are 1 … 1000 cycles per revolution, got {k}"),
                );
            }
            let mut s = v.clone();
            s.sort_unstable();
            s.dedup();
            if s.len() != v.len() {
                return bad("--orders", "an order is given twice".into());
            }
        }
        Orders::Auto { max_order, alpha } => {
            if *max_order == 0 || *max_order > 1000 {
                return bad("--max-order", format!("must be 1 … 1000, got {max_order}"));
            }
            if !(*alpha > 0.0 && *alpha < 1.0) {
                return bad("--alpha", format!("must be between 0 and 1, got {alpha}"));
            }
        }
    }
    Ok(())
}

fn fit_collected(
    c: &Collected,
    orders: &[u32],
    o: &Options,
    floor_level: f64,
    file: &Path,
) -> Result<Fit, IdentifyError> {
    let req = FitRequest {
        orders,
        nuisance: nuisance_candidates(&c.coverage, o.inertia.is_some()),
        confidence: o.confidence,
        floor_level,
        angles: c.bins.occupied(),
    };
    fit(&c.total, &c.blocks, &req).map_err(|e: FitError| IdentifyError::Data {
        file: file.to_owned(),
        message: e.to_string(),
    })
}

fn check_coverage(c: &Coverage, file: &Path, what: &str) -> Result<(), IdentifyError> {
    let data = |message: String| IdentifyError::Data {
        file: file.to_owned(),
        message,
    };
    if c.rows == 0 {
        return Err(data(format!("{what} leaves no rows to fit")));
    }
    let turns = c.revolutions();
    if turns < 1.0 {
        return Err(data(format!(
            "{what} covers {turns:.3} revolutions of position; at least one is needed (better three)"
        )));
    }
    Ok(())
}

/// The rows of the folded plot: `bins` equal bins of the fine bins' sums.
fn folded(c: &Collected, fit: &Fit, bins: usize) -> Folded {
    let mut n = vec![0.0; bins];
    let mut y = vec![0.0; bins];
    let fine = c.bins.len();
    for (i, (_, count, sy, sz)) in c.bins.folded().enumerate() {
        let b = i * bins / fine;
        n[b] += count;
        y[b] += sy - fit.nuisance_value(&sz);
    }
    let mut out = Folded::default();
    for b in 0..bins {
        if n[b] > 0.0 {
            let x = (b as f64 + 0.5) * std::f64::consts::TAU / bins as f64;
            out.angle.push(x);
            out.torque.push(y[b] / n[b]);
            out.fit.push(fit.disturbance(x));
        }
    }
    out
}

/// Identifies the log at `path`; `progress` is called with the bytes read so far.
pub fn identify_file(
    path: &Path,
    o: &Options,
    progress: &mut dyn FnMut(u64),
) -> Result<Identification, IdentifyError> {
    check_options(o, true)?;
    let kmax = o.max_order() as usize;
    let cap = if o.aec { AEC_ROWS } else { 0 };
    let mut main = Accumulator::new(kmax, o.inertia, o.reversal_band, cap);
    let mut parts = Parts::new();
    let mut make_part = || Accumulator::new(kmax, o.inertia, o.reversal_band, 0);
    let read = read_log(
        path,
        &o.log,
        &mut main,
        &mut parts,
        &mut make_part,
        progress,
    )?;
    conclude(path, o, main, parts, read)
}

/// Identifies rows given in memory (one run of consecutive rows, already in SI units:
/// the torque constant, counts and selection are not applied); `source` names them.
pub fn identify_rows(
    rows: impl IntoIterator<Item = samples::Row>,
    o: &Options,
    source: &Path,
) -> Result<Identification, IdentifyError> {
    check_options(o, false)?;
    let kmax = o.max_order() as usize;
    let cap = if o.aec { AEC_ROWS } else { 0 };
    let mut main = Accumulator::new(kmax, o.inertia, o.reversal_band, cap);
    let mut n = 0;
    for r in rows {
        main.push(r);
        n += 1;
    }
    let read = ReadSummary {
        rows_read: n,
        rows_selected: n,
        ..Default::default()
    };
    conclude(source, o, main, Parts::new(), read)
}

fn conclude(
    path: &Path,
    o: &Options,
    main: Accumulator,
    parts: Parts,
    read: ReadSummary,
) -> Result<Identification, IdentifyError> {
    let what = if o.log.conditions.is_empty() && o.log.from.is_none() && o.log.to.is_none() {
        "the log".to_owned()
    } else {
        "the selection (--where, --from, --to)".to_owned()
    };
    let collected = main.finish();
    check_coverage(&collected.coverage, path, &what)?;
    let mut warnings = Vec::new();
    let turns = collected.coverage.revolutions();
    if turns < 3.0 {
        warnings.push(format!(
            "the rows cover {turns:.2} revolutions: at least three give steadier estimates"
        ));
    }
    if read.rows_skipped > 0 {
        warnings.push(format!(
            "{} rows with NaN or infinite values were dropped",
            read.rows_skipped
        ));
    }
    let candidates: Vec<u32> = match &o.orders {
        Orders::Given(v) => v.clone(),
        Orders::Auto { max_order, .. } => (1..=*max_order).collect(),
    };
    let (alpha, rule) = match &o.orders {
        Orders::Given(_) => (0.01, "orders given (--orders)".to_owned()),
        Orders::Auto { max_order, alpha } => (
            *alpha,
            format!(
                "Holm–Bonferroni over orders 1–{max_order} (each order's amplitude against its noise floor in the full fit, batch-means covariance), family-wise α = {alpha}"
            ),
        ),
    };
    let floor_level = alpha / candidates.len() as f64;
    let full = fit_collected(&collected, &candidates, o, floor_level, path)?;
    let kept = match &o.orders {
        Orders::Given(v) => v.clone(),
        Orders::Auto { alpha, .. } => select::holm(&full.harmonics, *alpha),
    };
    let mut final_fit = if matches!(o.orders, Orders::Given(_)) {
        full.clone()
    } else {
        fit_collected(&collected, &kept, o, floor_level, path)?
    };
    if kept.is_empty() {
        warnings.push("no order stands above the noise: d(x) = 0".into());
    }
    final_fit
        .harmonics
        .sort_by(|a, b| b.amplitude.total_cmp(&a.amplitude));
    let folded = folded(&collected, &final_fit, 720);
    let inertia = o.inertia.or_else(|| {
        final_fit.nuisance[4]
            .filter(|e| e.value > 0.0 && e.ci[0] > 0.0)
            .map(|e| e.value)
    });
    let aec = if !o.aec {
        Err("--no-aec was given".into())
    } else {
        match inertia {
            Some(j) if j > 0.0 => aec::run(&collected.aec_rows, &final_fit, j),
            _ => Err(
                "needs the inertia: give --inertia, or a log whose acceleration determines it"
                    .into(),
            ),
        }
    };
    let comparison = match &o.log.compare {
        None => None,
        Some(column) => {
            let mut out = Vec::new();
            for (value, acc) in parts {
                let c = acc.finish();
                let label = format!("the part {column} = {value}");
                check_coverage(&c.coverage, path, &label)?;
                let mut f = fit_collected(&c, &candidates, o, floor_level, path)?;
                f.harmonics.sort_by_key(|h| h.order);
                out.push(Part {
                    value,
                    fit: f,
                    coverage: c.coverage,
                    speed_ripple: c.speed_ripple,
                });
            }
            Some(Comparison {
                column: column.clone(),
                parts: out,
            })
        }
    };
    let against = o
        .reference
        .as_ref()
        .map(|r| reference::against(&final_fit, r));
    let mut full_sorted = full;
    full_sorted.harmonics.sort_by_key(|h| h.order);
    Ok(Identification {
        source: path.to_owned(),
        fit: final_fit,
        selection: Selection {
            rule,
            candidates: full_sorted.harmonics,
            kept,
            chosen: matches!(o.orders, Orders::Auto { .. }),
        },
        inertia_given: o.inertia,
        coverage: collected.coverage,
        speed_ripple: collected.speed_ripple.clone(),
        read,
        folded,
        aec,
        comparison,
        reference: against,
        torque_constant: o.log.torque_constant,
        warnings,
    })
}

/// An estimate as JSON: `{value, se, ci}` or `null`.
pub(crate) fn estimate_json(e: &Option<Estimate>) -> serde_json::Value {
    match e {
        Some(e) => serde_json::json!({ "value": e.value, "se": e.se, "ci": e.ci }),
        None => serde_json::Value::Null,
    }
}

#[cfg(test)]
mod tests;
