//! Reads the estimates of the `scaling` bench (`cargo bench -p eccentric-sim --bench
//! scaling`) from criterion's folder, prints the table of docs/performance.md's "How cost
//! grows" section (each point's mean and interval, each series' least-squares line and
//! how far from a line the points lie), and draws the figure.
//!
//! ```text
//! cargo run --release -p eccentric-sim --example scaling_figure -- [CRITERION_DIR] [PNG]
//! ```
//!
//! `CRITERION_DIR` defaults to `target/criterion`, `PNG` to `target/scaling.png`.

use eccentric_sim::plot::{PanelPlot, Series, write_png};
use std::path::{Path, PathBuf};

/// The bench's groups: criterion's folder name, the panel's title, the x axis.
const GROUPS: &[(&str, &str, &str)] = &[
    (
        "scaling_duration",
        "Duration (AEC, Sec. III)",
        "duration [s]",
    ),
    (
        "scaling_disturbance_harmonics",
        "Disturbance harmonics (AEC, 1 s)",
        "harmonics of d(x)",
    ),
    (
        "scaling_harmonic_afc_orders",
        "Harmonic AFC orders (drift, 1 s)",
        "orders adapted",
    ),
    (
        "scaling_afc_prefilter_order",
        "AFC prefilter order (Fig. 11, 1 s)",
        "prefilter order",
    ),
    (
        "scaling_repetitive_period",
        "Repetitive period L (Fig. 2, 2 s)",
        "L [samples/rev]",
    ),
];

/// One measured point: the parameter, criterion's mean and its 95 % interval (ns).
struct Point {
    x: f64,
    mean: f64,
    low: f64,
    high: f64,
}

fn read_points(dir: &Path) -> Result<Vec<Point>, String> {
    let mut points = Vec::new();
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Ok(x) = name.parse::<f64>() else {
            continue; // criterion's `report` folder
        };
        let file = entry.path().join("new/estimates.json");
        let text =
            std::fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", file.display()))?;
        let field = |path: &[&str]| {
            path.iter()
                .fold(&v["mean"], |v, k| &v[k])
                .as_f64()
                .ok_or_else(|| format!("{}: no mean.{}", file.display(), path.join(".")))
        };
        points.push(Point {
            x,
            mean: field(&["point_estimate"])?,
            low: field(&["confidence_interval", "lower_bound"])?,
            high: field(&["confidence_interval", "upper_bound"])?,
        });
    }
    points.sort_by(|a, b| a.x.total_cmp(&b.x));
    Ok(points)
}

/// The least-squares line `a + b x` through the points, and the largest relative
/// distance of a point from it.
fn fit(points: &[Point]) -> (f64, f64, f64) {
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.x).sum::<f64>() / n;
    let my = points.iter().map(|p| p.mean).sum::<f64>() / n;
    let sxy: f64 = points.iter().map(|p| (p.x - mx) * (p.mean - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.x - mx).powi(2)).sum();
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let a = my - b * mx;
    let worst = points
        .iter()
        .map(|p| ((a + b * p.x - p.mean) / p.mean).abs())
        .fold(0.0, f64::max);
    (a, b, worst)
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = PathBuf::from(args.first().map_or("target/criterion", String::as_str));
    let png = PathBuf::from(args.get(1).map_or("target/scaling.png", String::as_str));
    let mut panels = Vec::new();
    println!(
        "| group | series | x: mean [95 % interval] (ms) | fit a + b·x (ms) | largest deviation from the line |"
    );
    println!("|---|---|---|---|---|");
    for (group, title, x_label) in GROUPS {
        let mut series = Vec::new();
        for function in ["trace_all", "trace_none"] {
            let dir = root.join(group).join(function);
            if !dir.is_dir() {
                continue;
            }
            let points = read_points(&dir)?;
            if points.is_empty() {
                continue;
            }
            let (a, b, worst) = fit(&points);
            let cells: Vec<String> = points
                .iter()
                .map(|p| {
                    format!(
                        "{}: {:.3} [{:.3}, {:.3}]",
                        p.x,
                        p.mean * 1e-6,
                        p.low * 1e-6,
                        p.high * 1e-6
                    )
                })
                .collect();
            println!(
                "| `{group}` | {function} | {} | {:.3} + {:.4}·x | {:.1} % |",
                cells.join("; "),
                a * 1e-6,
                b * 1e-6,
                100.0 * worst
            );
            series.push(Series {
                label: function.replace('_', " "),
                x: points.iter().map(|p| p.x).collect(),
                y: points.iter().map(|p| p.mean * 1e-6).collect(),
            });
        }
        if !series.is_empty() {
            panels.push(PanelPlot {
                title: (*title).to_owned(),
                x_label: (*x_label).to_owned(),
                y_label: "run time [ms]".to_owned(),
                series,
                log_x: false,
                log_y: false,
            });
        }
    }
    if panels.is_empty() {
        return Err(format!(
            "{}: no estimates of the scaling bench (run `cargo bench -p eccentric-sim --bench scaling` first)",
            root.display()
        ));
    }
    write_png(
        &png,
        "How the cost of a run grows (criterion means)",
        &panels,
        2,
    )
    .map_err(|e| e.to_string())?;
    println!("\nwrote {}", png.display());
    Ok(())
}
