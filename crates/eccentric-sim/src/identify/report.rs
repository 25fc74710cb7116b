//! What `eccentric identify` writes: `identify.json`, `table.csv`, `report.md` with its
//! figures, and the exports, all or nothing (through
//! [`crate::output::write_all_or_nothing`]).

use super::export;
use super::model::{Fit, Harmonic, NUISANCE_NAMES};
use super::reference::{Against, OrderAgainst};
use super::{Identification, estimate_json};
use crate::output::{OutputError, Written, io, write_all_or_nothing};
use crate::plot::{PanelPlot, PlotError, Series, register_font, write_png};
use plotters::prelude::*;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// An export format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Export {
    /// ODrive's 3600-entry cogging map (JSON).
    Odrive,
    /// moteus's 1024 `int8` entries and scale (`conf set` lines).
    Moteus,
    /// A C header.
    C,
    /// A scenario `[disturbance]` block.
    Scenario,
}

impl Export {
    /// Parses `odrive`, `moteus`, `c` or `scenario`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s.trim() {
            "odrive" => Ok(Export::Odrive),
            "moteus" => Ok(Export::Moteus),
            "c" => Ok(Export::C),
            "scenario" => Ok(Export::Scenario),
            other => Err(format!(
                "unknown export `{other}`; the exports are odrive, moteus, c, scenario"
            )),
        }
    }

    /// The file it writes.
    pub fn file(self) -> &'static str {
        match self {
            Export::Odrive => "odrive-cogging-map.json",
            Export::Moteus => "moteus-cogging.cfg",
            Export::C => "cogging_table.h",
            Export::Scenario => "disturbance.toml",
        }
    }
}

/// How to write the outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputSpec {
    /// Rows of `table.csv` (and of the C header).
    pub bins: usize,
    /// The exports.
    pub exports: Vec<Export>,
    /// The torque's unit, for labels.
    pub unit: String,
}

fn harmonic_json(h: &Harmonic) -> Value {
    json!({
        "order": h.order,
        "amplitude": h.amplitude,
        "phase": h.phase,
        "amplitude_ci": h.amplitude_ci,
        "phase_ci": h.phase_ci,
        "amplitude_se": h.amplitude_se,
        "phase_se": h.phase_se,
        "p_value": h.p_value,
    })
}

fn fit_json(f: &Fit) -> Value {
    let n = |i: usize| estimate_json(&f.nuisance[i]);
    json!({
        "harmonics": f.harmonics.iter().map(harmonic_json).collect::<Vec<_>>(),
        "offset": n(0),
        "friction": {
            "coulomb": n(1),
            "viscous_positive": n(2),
            "viscous_negative": n(3),
        },
        "residual_rms": f.residual_rms,
        "samples": f.samples,
        "blocks": f.blocks,
        "confidence": f.confidence,
    })
}

/// The content of `identify.json`.
pub fn identify_json(id: &Identification, unit: &str) -> Value {
    let mut v = fit_json(&id.fit);
    v["inertia"] = match id.inertia_given {
        Some(j) => json!({ "value": j, "given": true }),
        None => match &id.fit.nuisance[4] {
            Some(e) => json!({ "value": e.value, "se": e.se, "ci": e.ci, "given": false }),
            None => {
                json!({ "value": null, "given": false, "reason": "the log's acceleration does not determine it" })
            }
        },
    };
    v["revolutions"] = json!(id.coverage.revolutions());
    v["source"] = json!(id.source.display().to_string());
    v["unit"] = json!(unit);
    v["convention"] = json!(
        "d(x) = sum_k amplitude_k cos(order_k x + phase_k): the periodic part of the torque column (times the torque constant), what a feedforward adds; the simulator's plant disturbance (J dv/dt = u + d) is -d(x)"
    );
    v["torque_constant"] = json!(id.torque_constant);
    v["time"] = json!(id.coverage.t_range);
    v["mean_speed"] = json!(id.coverage.mean_speed);
    v["rows"] = json!({
        "read": id.read.rows_read,
        "selected": id.read.rows_selected,
        "skipped_bad": id.read.rows_skipped,
        "fitted": id.fit.samples,
    });
    v["selection"] = json!({
        "rule": id.selection.rule,
        "kept": id.selection.kept,
        "candidates": id.selection.candidates.iter().map(|h| json!({
            "order": h.order, "amplitude": h.amplitude, "amplitude_ci": h.amplitude_ci,
            "p_value": h.p_value, "floor": h.floor,
        })).collect::<Vec<_>>(),
    });
    v["aec"] = match &id.aec {
        Ok(a) => json!({
            "theta_hat": a.theta_hat, "order": a.order, "z1_rms": a.z1_rms, "fit_rms": a.fit_rms,
            "correlation": a.correlation, "rows": a.rows, "inertia": a.inertia,
            "k0": a.gains[0], "k1": a.gains[1], "gamma": a.gains[2], "substeps": a.substeps,
        }),
        Err(why) => json!({ "skipped": why }),
    };
    if let Some(c) = &id.comparison {
        v["comparison"] = json!({
            "column": c.column,
            "parts": c.parts.iter().map(|p| {
                let mut f = fit_json(&p.fit);
                f["value"] = json!(p.value);
                f["speed_ripple"] = json!(p.speed_ripple.iter().enumerate().map(|(i, a)| json!({ "order": i + 1, "amplitude": a })).collect::<Vec<_>>());
                f["revolutions"] = json!(p.coverage.revolutions());
                f
            }).collect::<Vec<_>>(),
        });
    }
    if let Some(r) = &id.reference {
        v["reference"] = json!({
            "path": r.path.display().to_string(),
            "source": r.source,
            "unit": r.unit,
            "orders": r.orders.iter().map(|o| json!({
                "order": o.order,
                "amplitude": o.here.map(|h| h.0),
                "reference_amplitude": o.there.map(|t| t.0),
                "ratio": o.ratio(),
                "phase_difference": o.phase_difference(),
                "intervals_overlap": o.overlap(),
            })).collect::<Vec<_>>(),
        });
    }
    v["warnings"] = json!(id.warnings);
    v
}

fn tick(v: f64) -> String {
    crate::plot::tick_label(v)
}

fn sig(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:.4e}")
    }
}

/// A summary for the terminal: the kept orders with intervals, the nuisance terms, the
/// AEC line and the comparison.
pub fn summary(id: &Identification, unit: &str) -> String {
    let mut s = String::new();
    let f = &id.fit;
    let _ = writeln!(
        s,
        "{}: {} rows, {:.2} revolutions, mean speed {:.3} rad/s, residual rms {} {unit}",
        id.source.display(),
        f.samples,
        id.coverage.revolutions(),
        id.coverage.mean_speed,
        sig(f.residual_rms)
    );
    let _ = writeln!(s, "orders: {}", id.selection.rule);
    let _ = writeln!(
        s,
        "{:>5} {:>11} {:>25} {:>8} {:>19}",
        "order",
        "amplitude",
        format!("{:.0} % interval", 100.0 * f.confidence),
        "phase",
        "interval"
    );
    for h in &f.harmonics {
        let _ = writeln!(
            s,
            "{:>5} {:>11} [{:>11}, {:>11}] {:>8.4} [{:>8.4}, {:>8.4}]",
            h.order,
            sig(h.amplitude),
            sig(h.amplitude_ci[0]),
            sig(h.amplitude_ci[1]),
            h.phase,
            h.phase_ci[0],
            h.phase_ci[1]
        );
    }
    for (i, name) in NUISANCE_NAMES.iter().enumerate() {
        if let Some(e) = f.nuisance[i] {
            let _ = writeln!(
                s,
                "{name:>17} {} [{}, {}]",
                sig(e.value),
                sig(e.ci[0]),
                sig(e.ci[1])
            );
        }
    }
    if let Some(j) = id.inertia_given {
        let _ = writeln!(s, "{:>17} {} (given)", "inertia", sig(j));
    }
    match &id.aec {
        Ok(a) => {
            let _ = writeln!(
                s,
                "AEC observer: θ̂ = {:.1} (order √θ̂ = {:.2}), rms(−ẑ1) = {} vs rms d(x) = {}, correlation {:.2}",
                a.theta_hat,
                a.order,
                sig(a.z1_rms),
                sig(a.fit_rms),
                a.correlation
            );
        }
        Err(why) => {
            let _ = writeln!(s, "AEC observer: skipped ({why})");
        }
    }
    if let Some(c) = &id.comparison {
        let _ = writeln!(
            s,
            "by {}: amplitude in the torque [{unit}] ({:.0} % interval), and in the speed [rad/s]",
            c.column,
            100.0 * f.confidence
        );
        let _ = write!(s, "{:>5}", "order");
        for p in &c.parts {
            let head = format!(
                "{} = {} ({:.1} rev)",
                c.column,
                p.value,
                p.coverage.revolutions()
            );
            let _ = write!(s, "  {head:>44}");
        }
        s.push('\n');
        let mut orders: Vec<u32> = f.harmonics.iter().map(|h| h.order).collect();
        orders.sort_unstable();
        for k in orders {
            let _ = write!(s, "{k:>5}");
            for p in &c.parts {
                let cell = match p.fit.harmonics.iter().find(|h| h.order == k) {
                    Some(h) => format!(
                        "{} [{}, {}] {:>10}",
                        sig(h.amplitude),
                        sig(h.amplitude_ci[0]),
                        sig(h.amplitude_ci[1]),
                        sig(p.speed_ripple.get(k as usize - 1).copied().unwrap_or(0.0))
                    ),
                    None => "-".into(),
                };
                let _ = write!(s, "  {cell:>44}");
            }
            s.push('\n');
        }
    }
    if let Some(r) = &id.reference {
        let _ = writeln!(s, "against {}: {}", r.path.display(), against_line(r));
    }
    for w in &id.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    s
}

fn gcd(a: u32, b: u32) -> u32 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// The orders, the first eight of them when there are more.
fn orders_list(orders: &[u32]) -> String {
    let v: Vec<String> = orders.iter().take(8).map(u32::to_string).collect();
    match orders.len() {
        n if n > 8 => format!("{} and {} more", v.join(", "), n - 8),
        _ => v.join(", "),
    }
}

/// The comparison with a reference in one sentence: how many orders both see, how far
/// their amplitudes and phases are apart.
fn against_line(r: &Against) -> String {
    let both: Vec<&OrderAgainst> = r.orders.iter().filter(|o| o.ratio().is_some()).collect();
    let only_here: Vec<u32> = r
        .orders
        .iter()
        .filter(|o| o.there.is_none())
        .map(|o| o.order)
        .collect();
    let only_there: Vec<u32> = r
        .orders
        .iter()
        .filter(|o| o.here.is_none())
        .map(|o| o.order)
        .collect();
    let mut s = format!("{} order(s) in both fits", both.len());
    if !both.is_empty() {
        let ratios = both.iter().filter_map(|o| o.ratio());
        let (lo, hi) = ratios.fold((f64::INFINITY, 0.0f64), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
        let phase = both
            .iter()
            .filter_map(|o| o.phase_difference())
            .fold(0.0f64, |m, x| m.max(x.abs()));
        let overlapping = both.iter().filter(|o| o.overlap() == Some(true)).count();
        let _ = write!(
            s,
            ", amplitude here/there {lo:.3} … {hi:.3} (intervals overlap at {overlapping} of {}), phases at most {phase:.3} rad apart",
            both.len()
        );
    }
    if !only_here.is_empty() {
        let _ = write!(s, "; only here: {}", orders_list(&only_here));
    }
    if !only_there.is_empty() {
        let _ = write!(s, "; only there: {}", orders_list(&only_there));
    }
    s
}

/// What the identification finds, in sentences computed from it: the orders that stand
/// out, their family, the ripple against the residual, what the comparison column
/// changes, and how a reference differs.
fn findings(id: &Identification, unit: &str) -> String {
    let f = &id.fit;
    let mut s = String::from("## What it finds\n\n");
    let h = &f.harmonics;
    // Chosen orders stand out of the noise by the rule; given ones are fitted whatever
    // they are, and an interval that reaches zero is said so.
    let clear: Vec<u32> = h
        .iter()
        .filter(|x| id.selection.chosen || x.amplitude_ci[0] > 0.0)
        .map(|x| x.order)
        .collect();
    if h.is_empty() {
        let _ = writeln!(
            s,
            "No order stands out of the noise ({}): the log shows no position-periodic torque that its residual (RMS {} {unit}) does not explain.\n",
            id.selection.rule,
            sig(f.residual_rms)
        );
    } else {
        let power: f64 = h.iter().map(|x| x.amplitude * x.amplitude).sum();
        let ripple = (power / 2.0).sqrt();
        if id.selection.chosen {
            let _ = write!(s, "{} order(s) stand out of the noise.", h.len());
        } else {
            let unclear: Vec<u32> = h
                .iter()
                .map(|x| x.order)
                .filter(|k| !clear.contains(k))
                .collect();
            let _ = write!(s, "{} order(s) fitted as given", h.len());
            if !unclear.is_empty() {
                let _ = write!(
                    s,
                    "; the amplitude interval of {} reaches zero (not distinguished from the noise)",
                    orders_list(&unclear)
                );
            }
            s.push('.');
        }
        let _ = write!(
            s,
            " The largest is order {} at {} {unit} ({:.0} % interval [{}, {}])",
            h[0].order,
            sig(h[0].amplitude),
            100.0 * f.confidence,
            sig(h[0].amplitude_ci[0]),
            sig(h[0].amplitude_ci[1])
        );
        let next: Vec<String> = h
            .iter()
            .skip(1)
            .take(2)
            .map(|x| format!("{} ({} {unit})", x.order, sig(x.amplitude)))
            .collect();
        if !next.is_empty() {
            let _ = write!(s, ", then {}", next.join(" and "));
        }
        let _ = writeln!(
            s,
            ". Together they are a ripple of RMS {} {unit} (√(Σ A²/2)), {:.2} times the residual's RMS ({} {unit}).\n",
            sig(ripple),
            ripple / f.residual_rms,
            sig(f.residual_rms)
        );
        if h.len() >= 2 {
            let g = gcd(h[0].order, h[1].order);
            if g > 1 {
                let family: Vec<u32> = h.iter().map(|x| x.order).filter(|k| k % g == 0).collect();
                let share: f64 = h
                    .iter()
                    .filter(|x| x.order % g == 0)
                    .map(|x| x.amplitude * x.amplitude)
                    .sum::<f64>()
                    / power;
                let _ = writeln!(
                    s,
                    "The two largest share the divisor {g}: {:.1} % of the ripple's power is in multiples of {g} (orders {}).\n",
                    100.0 * share,
                    orders_list(&family)
                );
            }
        }
    }
    if let Some(c) = &id.comparison
        && let Some((first, rest)) = c.parts.split_first()
    {
        let top: Vec<u32> = h.iter().take(3).map(|x| x.order).collect();
        let amplitude = |p: &super::Part, k: u32| {
            p.fit
                .harmonics
                .iter()
                .find(|x| x.order == k)
                .map(|x| x.amplitude)
        };
        let speed = |p: &super::Part, k: u32| p.speed_ripple.get(k as usize - 1).copied();
        for p in rest {
            let _ = write!(
                s,
                "From `{col} = {a}` to `{col} = {b}`:",
                col = c.column,
                a = first.value,
                b = p.value
            );
            let mut carried = true;
            let mut any = false;
            for &k in &top {
                let (Some(t0), Some(t1), Some(v0), Some(v1)) = (
                    amplitude(first, k),
                    amplitude(p, k),
                    speed(first, k),
                    speed(p, k),
                ) else {
                    continue;
                };
                any = true;
                // "Carried" only where the speed ripple at least halves while the torque
                // grows: a few per cent either way is not a compensation.
                carried &= t1 > t0 && v1 < 0.5 * v0;
                let _ = write!(
                    s,
                    " at order {k} the torque amplitude goes from {} to {} {unit} (×{:.2}) and the speed ripple from {} to {} rad/s (×{:.2});",
                    sig(t0),
                    sig(t1),
                    t1 / t0,
                    sig(v0),
                    sig(v1),
                    v1 / v0
                );
            }
            if any && carried {
                s.push_str(
                    " at each, the torque carries what the speed no longer shows, as a compensation in the torque does.",
                );
            }
            s.push_str("\n\n");
        }
    }
    if let Some(r) = &id.reference {
        let _ = write!(s, "Against `{}`: {}.", r.path.display(), against_line(r));
        if let Some(theirs) = r.unit.as_deref().filter(|u| *u != unit) {
            let _ = write!(
                s,
                " The units differ (`{theirs}` there, `{unit}` here): the ratios compare different units."
            );
        }
        s.push_str("\n\n");
    }
    s.push_str("## Harmonics\n\n");
    s
}

fn against_md(r: &Against, unit: &str) -> String {
    let mut s = format!("## Against `{}`\n\n", r.path.display());
    let _ = writeln!(
        s,
        "The reference identified `{}` (unit: {}; this log: {unit}). Ratio: amplitude here over there; phase difference: here minus there, wrapped to (−π, π], meaningful if both logs share the encoder's zero. A `—` is an order not in that identification's fit (neither chosen by its rule nor given).\n",
        r.source.as_deref().unwrap_or("an unrecorded log"),
        r.unit.as_deref().unwrap_or("not recorded"),
    );
    s.push_str("| order | amplitude here | interval | amplitude there | interval | ratio | phase difference [rad] | intervals overlap |\n|---:|---:|---|---:|---|---:|---:|---|\n");
    let cell = |x: Option<(f64, [f64; 2], f64)>| match x {
        Some((a, ci, _)) => format!("{} | [{}, {}]", sig(a), sig(ci[0]), sig(ci[1])),
        None => "— | —".into(),
    };
    for o in &r.orders {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            o.order,
            cell(o.here),
            cell(o.there),
            o.ratio().map_or("—".into(), |x| format!("{x:.3}")),
            o.phase_difference()
                .map_or("—".into(), |x| format!("{x:+.3}")),
            match o.overlap() {
                Some(true) => "yes",
                Some(false) => "no",
                None => "—",
            }
        );
    }
    s.push('\n');
    s
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// One spectrum panel: stems with intervals, the kept orders highlighted, the floor.
fn draw_spectrum<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    harmonics: &[Harmonic],
    kept: &[u32],
    y_max: f64,
    unit: &str,
) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| x.to_string();
    let kmax = harmonics.iter().map(|h| h.order).max().unwrap_or(1) as f64;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..kmax + 1.0, 0.0..y_max)
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc("order [cycles per revolution]")
        .y_desc(format!("amplitude [{unit}]"))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|x| e(&x))?;
    let blue = RGBColor(31, 119, 180);
    let red = RGBColor(214, 39, 40);
    let grey = RGBColor(120, 120, 120);
    for h in harmonics {
        let k = f64::from(h.order);
        let colour = if kept.contains(&h.order) { red } else { blue };
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(k, 0.0), (k, h.amplitude)],
                colour.stroke_width(2),
            )))
            .map_err(|x| e(&x))?;
        let lo = h.amplitude_ci[0].max(0.0);
        let hi = h.amplitude_ci[1];
        chart
            .draw_series([
                PathElement::new(vec![(k, lo), (k, hi)], BLACK.stroke_width(1)),
                PathElement::new(vec![(k - 0.25, lo), (k + 0.25, lo)], BLACK.stroke_width(1)),
                PathElement::new(vec![(k - 0.25, hi), (k + 0.25, hi)], BLACK.stroke_width(1)),
            ])
            .map_err(|x| e(&x))?;
    }
    let floor: Vec<(f64, f64)> = harmonics
        .iter()
        .map(|h| (f64::from(h.order), h.floor))
        .collect();
    chart
        .draw_series(
            floor
                .windows(2)
                .map(|w| PathElement::new(vec![w[0], w[1]], grey.stroke_width(1))),
        )
        .map_err(|x| e(&x))?
        .label("noise floor (selection threshold)")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(2)));
    chart
        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
        .map_err(|x| e(&x))?
        .label("order kept by the selection, with its interval")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], red.stroke_width(2)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|x| e(&x))?;
    Ok(())
}

fn spectrum_png(
    path: &Path,
    title: &str,
    panels: &[(String, &[Harmonic])],
    kept: &[u32],
    unit: &str,
) -> Result<(), PlotError> {
    register_font();
    let y_max = panels
        .iter()
        .flat_map(|(_, hs)| hs.iter().map(|h| h.amplitude_ci[1].max(h.floor)))
        .fold(0.0f64, f64::max)
        * 1.1;
    let y_max = if y_max > 0.0 { y_max } else { 1.0 };
    let n = panels.len().max(1) as u32;
    crate::plot::render_png(path, (900 * n, 540), |root| {
        root.fill(&WHITE).map_err(|x| plot_err(path, x))?;
        let (head, body) = root.split_vertically(50);
        head.titled(title, ("sans-serif", 24))
            .map_err(|x| plot_err(path, x))?;
        let areas = body.split_evenly((1, n as usize));
        for (area, (t, hs)) in areas.iter().zip(panels) {
            draw_spectrum(area, t, hs, kept, y_max, unit).map_err(|m| plot_err(path, m))?;
        }
        root.present().map_err(|x| plot_err(path, x))
    })
}

fn fit_png(path: &Path, id: &Identification, unit: &str) -> Result<(), PlotError> {
    let f = &id.folded;
    let residual: Vec<f64> = f.torque.iter().zip(&f.fit).map(|(a, b)| a - b).collect();
    let x_label = "angle x mod 2π [rad]".to_owned();
    let panels = vec![
        PanelPlot {
            title: "Torque folded on one revolution (nuisance terms removed) and the fit".into(),
            x_label: x_label.clone(),
            y_label: format!("[{unit}]"),
            series: vec![
                Series {
                    label: "mean torque per 0.5° bin".into(),
                    x: f.angle.clone(),
                    y: f.torque.clone(),
                },
                Series {
                    label: "fit d(x)".into(),
                    x: f.angle.clone(),
                    y: f.fit.clone(),
                },
            ],
            log_x: false,
            log_y: false,
        },
        PanelPlot {
            title: "Residual (folded torque − fit)".into(),
            x_label,
            y_label: format!("[{unit}]"),
            series: vec![Series {
                label: "residual".into(),
                x: f.angle.clone(),
                y: residual,
            }],
            log_x: false,
            log_y: false,
        },
    ];
    write_png(
        path,
        &format!("identify — {}", id.source.display()),
        &panels,
        1,
    )
}

fn report_md(id: &Identification, spec: &OutputSpec, files: &[PathBuf]) -> String {
    let unit = &spec.unit;
    let f = &id.fit;
    let mut s = String::new();
    let _ = writeln!(s, "# Identification of `{}`\n", id.source.display());
    let _ = writeln!(
        s,
        "{} rows fitted ({} read, {} selected), {:.2} revolutions, t = {:.3} … {:.3} s, mean speed {:.3} rad/s.\n",
        f.samples,
        id.read.rows_read,
        id.read.rows_selected,
        id.coverage.revolutions(),
        id.coverage.t_range[0],
        id.coverage.t_range[1],
        id.coverage.mean_speed
    );
    let _ = writeln!(
        s,
        "Model: `y = o + c·s + b_s·v + J dv/dt + Σ A_k cos(k x + φ_k) + e`, `y` the torque column × {} (unit: {unit}). `d(x) = Σ A_k cos(k x + φ_k)` is what a feedforward adds; the simulator's plant disturbance is `−d(x)`.\n",
        id.torque_constant
    );
    s.push_str(&findings(id, unit));
    let _ = writeln!(
        s,
        "Orders: {}. Intervals: {:.0} %, batch means over {} blocks (ν = {}).\n",
        id.selection.rule,
        100.0 * f.confidence,
        f.blocks,
        f.dof
    );
    let _ = writeln!(
        s,
        "| order | amplitude [{unit}] | interval | phase [rad] | interval | p-value |\n|---:|---:|---|---:|---|---:|"
    );
    for h in &f.harmonics {
        let _ = writeln!(
            s,
            "| {} | {} | [{}, {}] | {:.4} | [{:.4}, {:.4}] | {:.2e} |",
            h.order,
            sig(h.amplitude),
            sig(h.amplitude_ci[0]),
            sig(h.amplitude_ci[1]),
            h.phase,
            h.phase_ci[0],
            h.phase_ci[1],
            h.p_value
        );
    }
    s.push_str("\n| term | value | interval |\n|---|---:|---|\n");
    for (i, name) in NUISANCE_NAMES.iter().enumerate() {
        match f.nuisance[i] {
            Some(e) => {
                let _ = writeln!(
                    s,
                    "| {name} | {} | [{}, {}] |",
                    sig(e.value),
                    sig(e.ci[0]),
                    sig(e.ci[1])
                );
            }
            None if i == 4 && id.inertia_given.is_some() => {
                let _ = writeln!(
                    s,
                    "| inertia | {} | given |",
                    sig(id.inertia_given.unwrap_or(0.0))
                );
            }
            None => {
                let _ = writeln!(s, "| {name} | — | not determined by this log |");
            }
        }
    }
    let _ = writeln!(s, "\nResidual RMS {} {unit}.\n", sig(f.residual_rms));
    s.push_str("![order spectrum](order-spectrum.png)\n\n![fit](fit.png)\n\n");
    s.push_str("## AEC observer (Canudas de Wit & Praly, predictor mode)\n\n");
    match &id.aec {
        Ok(a) => {
            let _ = writeln!(
                s,
                "Run over {} rows with J = {}, k0 = {}, k1 = {}, γ = {} ({} RK4 substeps a row): θ̂ = {:.2}, so the dominant order √θ̂ = {:.2}; over the second half, rms(−ẑ1) = {} against rms d(x) = {}, correlation {:.3}.\n",
                a.rows,
                sig(a.inertia),
                sig(a.gains[0]),
                sig(a.gains[1]),
                sig(a.gains[2]),
                a.substeps,
                a.theta_hat,
                a.order,
                sig(a.z1_rms),
                sig(a.fit_rms),
                a.correlation
            );
        }
        Err(why) => {
            let _ = writeln!(s, "Skipped: {why}.\n");
        }
    }
    if let Some(c) = &id.comparison {
        let _ = writeln!(s, "## Comparison by `{}`\n", c.column);
        s.push_str("![spectra side by side](comparison-spectrum.png)\n\n");
        let top: Vec<u32> = f.harmonics.iter().take(6).map(|h| h.order).collect();
        s.push_str("| part | revolutions |");
        for k in &top {
            let _ = write!(s, " order {k} |");
        }
        s.push_str(" residual rms |\n|---|---:|");
        for _ in &top {
            s.push_str("---|");
        }
        s.push_str("---:|\n");
        for p in &c.parts {
            let _ = write!(
                s,
                "| {} = {} | {:.2} |",
                c.column,
                p.value,
                p.coverage.revolutions()
            );
            for k in &top {
                match p.fit.harmonics.iter().find(|h| h.order == *k) {
                    Some(h) => {
                        let _ = write!(
                            s,
                            " {} [{}, {}] |",
                            sig(h.amplitude),
                            sig(h.amplitude_ci[0]),
                            sig(h.amplitude_ci[1])
                        );
                    }
                    None => s.push_str(" — |"),
                }
            }
            let _ = writeln!(s, " {} |", sig(p.fit.residual_rms));
        }
        s.push_str(
            "\nSpeed ripple (amplitude of the order in the velocity column, rad/s):\n\n| part |",
        );
        for k in &top {
            let _ = write!(s, " order {k} |");
        }
        s.push_str("\n|---|");
        for _ in &top {
            s.push_str("---:|");
        }
        s.push('\n');
        for p in &c.parts {
            let _ = write!(s, "| {} = {} |", c.column, p.value);
            for k in &top {
                let r = p.speed_ripple.get(*k as usize - 1).copied().unwrap_or(0.0);
                let _ = write!(s, " {} |", sig(r));
            }
            s.push('\n');
        }
        s.push('\n');
    }
    if let Some(r) = &id.reference {
        s.push_str(&against_md(r, unit));
    }
    if !id.warnings.is_empty() {
        s.push_str("## Warnings\n\n");
        for w in &id.warnings {
            let _ = writeln!(s, "* {w}");
        }
        s.push('\n');
    }
    s.push_str("## Files\n\n");
    for file in files {
        let _ = writeln!(s, "* `{}`", file.display());
    }
    s
}

/// Writes every output into `dir`, all or nothing.
pub fn write_identification(
    id: &Identification,
    spec: &OutputSpec,
    dir: &Path,
) -> Result<Written, OutputError> {
    write_all_or_nothing(dir, "identify", |staging| {
        let mut files: Vec<PathBuf> = Vec::new();
        let mut put = |name: &str, text: String| -> Result<(), OutputError> {
            let p = staging.join(name);
            std::fs::write(&p, text).map_err(io(&p))?;
            files.push(PathBuf::from(name));
            Ok(())
        };
        let unit = &spec.unit;
        let source = id.source.display().to_string();
        put(
            "identify.json",
            serde_json::to_string_pretty(&identify_json(id, unit)).unwrap_or_default() + "\n",
        )?;
        put("table.csv", export::table_csv(&id.fit, spec.bins))?;
        for e in &spec.exports {
            let text = match e {
                Export::Odrive => export::odrive_json(&id.fit, unit),
                Export::Moteus => export::moteus_cfg(&id.fit, id.torque_constant),
                Export::C => export::c_header(&id.fit, spec.bins, unit, &source),
                Export::Scenario => export::disturbance_toml(&id.fit, unit, &source),
            };
            put(e.file(), text)?;
        }
        let kept = &id.selection.kept;
        spectrum_png(
            &staging.join("order-spectrum.png"),
            &format!("Order spectrum — {source}"),
            &[(
                "amplitude by order, with intervals".to_owned(),
                &id.selection.candidates,
            )],
            kept,
            unit,
        )?;
        files.push("order-spectrum.png".into());
        fit_png(&staging.join("fit.png"), id, unit)?;
        files.push("fit.png".into());
        if let Some(c) = &id.comparison {
            let panels: Vec<(String, &[Harmonic])> = c
                .parts
                .iter()
                .map(|p| {
                    (
                        format!("{} = {}", c.column, p.value),
                        p.fit.harmonics.as_slice(),
                    )
                })
                .collect();
            spectrum_png(
                &staging.join("comparison-spectrum.png"),
                &format!("Order spectra by {}", c.column),
                &panels,
                kept,
                unit,
            )?;
            files.push("comparison-spectrum.png".into());
        }
        let mut listed = files.clone();
        listed.push("report.md".into());
        let md = report_md(id, spec, &listed);
        let p = staging.join("report.md");
        std::fs::write(&p, md).map_err(io(&p))?;
        files.push("report.md".into());
        Ok(files)
    })
}
