//! `eccentric suite` from the command line: a folder without constant-speed cases (whose
//! ripple-by-speed chart used to loop forever inside plotters), and a table whose
//! reduction column is computed from its own RMS column.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const CASE: &str = r#"name = "short-step"
description = "a load step at 1 s, 10 rad/s"

[simulation]
duration = 2
sample_time = 0.001
substeps = 4

[plant]
type = "rigid"
inertia = 0.0022

[disturbance]
frequency = 1.0
orders = [12, 18]
harmonics = [{ amplitude = 0.02, phase = 0.3 }, { amplitude = 0.01, phase = -1.1 }]
load = { time = 1.0, torque = -0.05 }

[reference]
type = "constant"
value = 10.0

[metrics]
windows = [{ name = "late", start = 1.5, end = 2.0 }]

[[controller]]
name = "pi"
type = "pi"
kp = 0.11
ki = 0.88

[[controller]]
name = "harmonic-afc"
type = "harmonic_afc"
orders = [12, 18]
gain = 8.0
gain_per_radian = 2.0
kp = 0.11
ki = 0.88
"#;

#[test]
fn a_suite_without_constant_speed_cases_finishes_and_its_reductions_are_computed() {
    let dir = tempfile::tempdir().unwrap();
    let cases = dir.path().join("cases");
    std::fs::create_dir(&cases).unwrap();
    std::fs::write(cases.join("short-step.toml"), CASE).unwrap();
    let out = dir.path().join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_eccentric"))
        .args([
            "suite",
            cases.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--quiet", "--spectrum-case", "short-step"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(120) {
            child.kill().unwrap();
            panic!("`eccentric suite` did not finish within two minutes");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "suite.md",
        "suite.csv",
        "ripple-by-speed.png",
        "residual-spectrum.png",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("suite.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let rms = |method: &str| -> f64 {
        let r = rows.iter().find(|r| r[col("method")] == method).unwrap();
        r[col("rms")].parse().unwrap()
    };
    let afc = rows
        .iter()
        .find(|r| r[col("method")] == "harmonic-afc")
        .unwrap();
    let reduction: f64 = afc[col("reduction")].parse().unwrap();
    let expected = rms("pi") / rms("harmonic-afc");
    assert!(
        (reduction - expected).abs() <= 1e-12 * expected,
        "{reduction} against {expected}"
    );
    // Not an empty agreement: the adaptive method does reject the two orders here.
    assert!(reduction > 5.0, "reduction {reduction}");
}
