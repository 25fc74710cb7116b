//! The `eccentric` command as a user meets it: files written, exit codes, messages.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn eccentric(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_eccentric"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// `eccentric run FILE --out DIR EXTRA…`, which must succeed; its standard output.
fn run_into(file: &Path, dir: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "run",
        file.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = eccentric(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn run_writes_traces_metrics_and_plots() {
    let out = tempfile::tempdir().unwrap();
    let o = eccentric(&[
        "run",
        repo("scenarios/aec-simulation.toml").to_str().unwrap(),
        "--out",
        out.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        files_in(out.path()),
        [".eccentric-outputs", "aec.csv", "aec.png", "metrics.json"]
    );
    let csv = std::fs::read_to_string(out.path().join("aec.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.starts_with("t,position,velocity,reference,error,u,disturbance,"),
        "{header}"
    );
    assert!(
        header.contains(",disturbance_estimate,theta_hat"),
        "{header}"
    );
    assert_eq!(csv.lines().count(), 10_002, "header + 10 001 samples");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("metrics.json")).unwrap())
            .unwrap();
    let aec = &m["controllers"]["aec"];
    for q in [
        "max_abs_error",
        "mean_abs_error",
        "error_variance",
        "max_abs_u",
        "integral_u_squared",
        "mean_u",
        "u_variance",
    ] {
        assert!(aec["whole"][q].is_number(), "{q}");
        assert!(aec["windows"]["after"][q].is_number(), "{q}");
    }
    let theta = aec["final"]["theta_hat"].as_f64().unwrap();
    assert!((theta - 0.04).abs() < 0.004);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("max|error|") && stdout.contains("aec"),
        "{stdout}"
    );
}

/// `--figure none`: the CSV and `metrics.json` of the default run byte for byte, no
/// figure (an earlier run's PNG in the folder is removed as an output no longer written),
/// and with two controllers no `comparison.png` either.
#[test]
fn figure_none_writes_the_same_trace_and_metrics_without_a_figure() {
    let (with, without) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let file = repo("scenarios/aec-simulation.toml");
    run_into(&file, with.path(), &[]);
    run_into(&file, without.path(), &[]);
    let table = run_into(&file, without.path(), &["--figure", "none"]);
    assert_eq!(
        files_in(without.path()),
        [".eccentric-outputs", "aec.csv", "metrics.json"]
    );
    assert!(table.contains("wrote 2 file(s)"), "{table}");
    for f in ["aec.csv", "metrics.json"] {
        let read = |d: &Path| std::fs::read(d.join(f)).unwrap();
        assert!(read(with.path()) == read(without.path()), "{f} differs");
    }
    let two = tempfile::tempdir().unwrap();
    run_into(
        &repo("scenarios/afc-fig11.toml"),
        two.path(),
        &["--figure", "none", "-q"],
    );
    let files = files_in(two.path());
    assert!(
        files.iter().filter(|f| f.ends_with(".csv")).count() >= 2,
        "{files:?}"
    );
    assert!(!files.iter().any(|f| f.ends_with(".png")), "{files:?}");
}

/// `--trace none`: only `metrics.json` (an earlier run's CSV and figure in the folder are
/// removed as outputs no longer written), the same numbers as with the trace (the
/// variances to 1e-12 relative, the rest bit for bit), `error_orders` unavailable, and
/// the same summary table on stdout.
#[test]
fn trace_none_writes_only_the_metrics_and_the_same_numbers() {
    let (all, none) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let file = repo("scenarios/aec-simulation.toml");
    let run = |dir: &Path, extra: &[&str]| run_into(&file, dir, extra);
    let table_all = run(all.path(), &[]);
    // A traced run first in the folder: its CSV and PNG must go.
    run(none.path(), &[]);
    let table_none = run(none.path(), &["--trace", "none"]);
    assert_eq!(
        files_in(none.path()),
        [".eccentric-outputs", "metrics.json"]
    );
    // The summary table: every line but the last (the timing and the file count).
    let body = |s: &str| {
        s.lines()
            .rev()
            .skip(1)
            .map(str::to_owned)
            .collect::<Vec<_>>()
    };
    assert_eq!(body(&table_all), body(&table_none));
    assert!(table_none.contains("wrote 1 file(s)"), "{table_none}");

    let read = |d: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("metrics.json")).unwrap()).unwrap()
    };
    let (a, b) = (read(all.path()), read(none.path()));
    let (qa, qb) = (&a["controllers"]["aec"], &b["controllers"]["aec"]);
    assert_eq!(qa["samples"], qb["samples"]);
    assert_eq!(qa["samples"], 10_001);
    assert_eq!(qa["final"], qb["final"]);
    let mut windows = vec![("whole", &qa["whole"], &qb["whole"])];
    for (name, w) in qa["windows"].as_object().unwrap() {
        windows.push((name, w, &qb["windows"][name]));
    }
    assert_eq!(windows.len(), 3, "the whole run and two windows");
    for (name, wa, wb) in windows {
        // The traced run computes the spectrum (the whole run's reverses, so it gives
        // its own reason; the two windows list orders).
        assert!(
            wa["error_orders"]["strongest"].is_array() || name == "whole",
            "{name}: the traced run lists orders"
        );
        assert_ne!(wa["error_orders"], wb["error_orders"], "{name}");
        assert_eq!(
            wb["error_orders"]["unavailable"]
                .as_str()
                .unwrap_or_default(),
            "error_orders needs the whole trace: run with --trace all to compute it",
            "{name}"
        );
        let (oa, ob) = (wa.as_object().unwrap(), wb.as_object().unwrap());
        assert_eq!(
            oa.keys().collect::<Vec<_>>(),
            ob.keys().collect::<Vec<_>>(),
            "{name}"
        );
        for (q, va) in oa.iter().filter(|(q, _)| *q != "error_orders") {
            let (x, y) = (va.as_f64().unwrap(), ob[q].as_f64().unwrap());
            if q.ends_with("_variance") {
                assert!((x - y).abs() <= 1e-12 * x.abs(), "{name}.{q}: {x:e} {y:e}");
            } else {
                assert_eq!(x.to_bits(), y.to_bits(), "{name}.{q}: {x:e} {y:e}");
            }
        }
    }
}

#[test]
fn identical_runs_give_identical_files() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let file = repo("scenarios/aec-simulation.toml");
    for d in [&a, &b] {
        let o = eccentric(&[
            "run",
            file.to_str().unwrap(),
            "--out",
            d.path().to_str().unwrap(),
            "-q",
        ]);
        assert!(o.status.success());
    }
    let read = |d: &tempfile::TempDir| std::fs::read(d.path().join("aec.csv")).unwrap();
    assert_eq!(read(&a), read(&b));
}

/// Each kind of bad scenario: exit code 2, the file, line and field in the message, no
/// output files.
#[test]
fn bad_scenarios_are_refused_cleanly() {
    let good = std::fs::read_to_string(repo("scenarios/aec-simulation.toml")).unwrap();
    let cases = [
        (
            "inertia = 0.0022",
            "inertia = 0.0022\nmass = 3",
            "plant.mass",
            "unknown field",
        ),
        (
            "inertia = 0.0022",
            "inertia = \"big\"",
            "plant.inertia",
            "invalid type",
        ),
        ("gamma = 5.0\n", "", "controller[0].gamma", "missing field"),
        (
            "inertia = 0.0022",
            "inertia = -0.0022",
            "plant.inertia",
            "positive",
        ),
        (
            "sample_time = 0.001",
            "sample_time = 0",
            "simulation.sample_time",
            "positive",
        ),
        (
            "amplitude = 20.0",
            "amplitude = nan",
            "reference.amplitude",
            "finite",
        ),
    ];
    for (from, to, field, says) in cases {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("bad.toml");
        let text = good.replacen(from, to, 1);
        std::fs::write(&file, &text).unwrap();
        let out = dir.path().join("out");
        let o = eccentric(&[
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{field}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&format!("{}:", file.display())), "{err}");
        assert!(err.contains(field) && err.contains(says), "{err}");
        let line: usize = err.split(':').nth(2).unwrap().trim().parse().unwrap();
        assert!(line >= 1 && line <= text.lines().count(), "{err}");
        assert!(
            files_in(&out).is_empty(),
            "no output may be left: {:?}",
            files_in(&out)
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn a_missing_file_is_an_input_error() {
    let o = eccentric(&["run", "/nonexistent/x.toml", "--out", "/tmp/never"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/x.toml"));
}

#[test]
fn check_validates_without_running() {
    let o = eccentric(&[
        "check",
        repo("scenarios/aec-simulation.toml").to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("ok"));
}

#[test]
fn reproduce_writes_the_report() {
    let scen = tempfile::tempdir().unwrap();
    std::fs::copy(
        repo("scenarios/aec-simulation.toml"),
        scen.path().join("aec-simulation.toml"),
    )
    .unwrap();
    let out = tempfile::tempdir().unwrap();
    let o = eccentric(&[
        "reproduce",
        "--scenarios",
        scen.path().to_str().unwrap(),
        "--out",
        out.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = std::fs::read_to_string(out.path().join("report.md")).unwrap();
    assert!(report.contains("θ̂ converges"));
    assert!(report.contains("(aec-simulation/aec.png)"));
    assert!(out.path().join("aec-simulation/aec.png").exists());
    // Only Section III's scenario was given: its claims must all hold, and the other
    // papers' sections, none of whose scenarios ran, are left out.
    let section3 = report
        .split("\n## ")
        .find(|s| s.contains("Section III"))
        .expect("the Section III section");
    assert!(!section3.contains("❌"), "{section3}");
    assert!(!section3.contains("not measured"), "{section3}");
    assert_eq!(report.matches("\n## ").count(), 1, "{report}");
    assert!(!report.contains("not measured"), "{report}");
}

#[test]
fn reproduce_outside_the_repository_says_where_it_looked_and_exits_2() {
    let cwd = tempfile::tempdir().unwrap();
    let out = cwd.path().join("report");
    let o = Command::new(env!("CARGO_BIN_EXE_eccentric"))
        .args(["reproduce", "--out", out.to_str().unwrap()])
        .current_dir(cwd.path())
        .output()
        .expect("the binary runs");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("scenarios"), "{err}");
    assert!(err.contains("--scenarios DIR"), "{err}");
    assert!(
        !out.exists(),
        "nothing is written before the scenarios are found"
    );
}
