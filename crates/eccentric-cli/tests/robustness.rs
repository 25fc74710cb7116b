//! Issue 11 from the command line: inputs that used to hang or exhaust memory, limits that
//! name their field, and output folders that never hold a run that looks complete but
//! is not. Each test fails on the code before the fix it names.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn eccentric(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_eccentric"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Runs with a deadline: a hang is a failure, not a stuck test.
fn eccentric_within(args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_eccentric"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            child.kill().unwrap();
            panic!(
                "`eccentric {}` did not return within {limit:?}",
                args.join(" ")
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A short AEC scenario (0.5 s) with `extra` appended and `replace` pairs applied.
const BASE: &str = r#"name = "robust"

[simulation]
duration = 0.5
sample_time = 0.001

[plant]
type = "rigid"
inertia = 0.0022

[disturbance]
frequency = 0.2
harmonics = [{ amplitude = 0.1, phase = 3.0 }]

[reference]
type = "sinusoid"
offset = 0.0
amplitude = 20.0
rate = 1.5707963267948966
phase = 0.0

[[controller]]
name = "aec"
type = "aec"
kv = 0.088
k0 = 1.0
k1 = 5.0
gamma = 5.0
"#;

const PI: &str = r#"
[[controller]]
name = "pi"
type = "pi"
kp = 0.11
ki = 0.88
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// `check` on `text`: exit 2 and an error at `file:line:col: field:` mentioning `what`.
fn refused(text: &str, field: &str, what: &str) {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "s.toml", text);
    let o = eccentric_within(&["check", f.to_str().unwrap()], Duration::from_secs(60));
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    let prefix = format!("{}:", f.display());
    assert!(e.contains(&prefix), "{e}");
    let located = e.lines().any(|l| {
        let Some(at) = l.find(&prefix) else {
            return false;
        };
        let mut parts = l[at + prefix.len()..].splitn(3, ':');
        let number = |p: Option<&str>| p.is_some_and(|n| n.parse::<usize>().is_ok());
        number(parts.next())
            && number(parts.next())
            && parts
                .next()
                .is_some_and(|r| r.starts_with(&format!(" {field}: ")))
    });
    assert!(located, "expected file:line:col: {field}: … in {e}");
    assert!(e.contains(what), "expected `{what}` in {e}");
}

#[test]
fn devices_and_fifos_are_refused_at_once() {
    let o = eccentric_within(&["check", "/dev/urandom"], Duration::from_secs(20));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo.toml");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        let o = eccentric_within(&["check", fifo.to_str().unwrap()], Duration::from_secs(20));
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
    }
    let o = eccentric_within(
        &["check", dir.path().to_str().unwrap()],
        Duration::from_secs(20),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("a directory"), "{}", stderr(&o));
}

/// The files a scenario names (a disturbance file, a lookup table) and the scenario a
/// sweep reads go through the same reader as the scenario itself: a device or a FIFO
/// there used to block `check` or fill the memory.
#[test]
fn files_a_scenario_names_and_sweep_inputs_are_refused_when_not_regular() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo");
    let has_fifo = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success());
    let mut names = vec!["/dev/urandom".to_owned()];
    if has_fifo {
        names.push(fifo.to_str().unwrap().to_owned());
    }
    for name in &names {
        let disturbance = BASE.replace(
            "frequency = 0.2\nharmonics = [{ amplitude = 0.1, phase = 3.0 }]",
            &format!("file = \"{name}\""),
        );
        let table = format!(
            "{BASE}\n[[controller]]\nname = \"lt\"\ntype = \"lookup_table\"\nkp = 0.1\nki = 1.0\n\
             calibration = \"file\"\ntable = \"{name}\"\n"
        );
        for (case, text, field) in [
            ("disturbance", disturbance, "disturbance.file"),
            ("table", table, ".table"),
        ] {
            let f = write(dir.path(), &format!("{case}.toml"), &text);
            let o = eccentric_within(&["check", f.to_str().unwrap()], Duration::from_secs(20));
            assert_eq!(o.status.code(), Some(2), "{case} {name}: {}", stderr(&o));
            let e = stderr(&o);
            assert!(e.contains(field) && e.contains("not a regular file"), "{e}");
        }
        let out = dir.path().join("sweep");
        let o = eccentric_within(
            &[
                "sweep",
                name,
                "--set",
                "simulation.duration=0.1",
                "--out",
                out.to_str().unwrap(),
            ],
            Duration::from_secs(20),
        );
        assert_eq!(o.status.code(), Some(2), "sweep {name}: {}", stderr(&o));
        assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
        assert!(!out.exists());
    }
}

#[test]
fn an_input_file_beyond_the_size_cap_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = BASE.to_owned();
    text.push('#');
    text.push_str(&"x".repeat(17 << 20));
    let f = write(dir.path(), "big.toml", &text);
    let o = eccentric_within(&["check", f.to_str().unwrap()], Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("larger than the 16777216 bytes"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn scenario_limits_name_their_field() {
    let many: Vec<String> = (0..1001)
        .map(|_| "{ amplitude = 0.1, phase = 0.0 }".to_owned())
        .collect();
    refused(
        &BASE.replace(
            "harmonics = [{ amplitude = 0.1, phase = 3.0 }]",
            &format!("harmonics = [{}]", many.join(", ")),
        ),
        "disturbance.harmonics",
        "1000",
    );
    let dopri = |extra: &str| {
        BASE.replace(
            "sample_time = 0.001\n",
            &format!("sample_time = 0.001\nintegrator = \"dopri5\"\n{extra}\n"),
        )
    };
    refused(&dopri("max_step = 1e-300"), "simulation.max_step", "1e9");
    refused(
        &dopri("rtol = 1e-300\natol = 1e-300"),
        "simulation.rtol",
        "at least",
    );
    refused(
        &BASE
            .replace(
                "sample_time = 0.001\n",
                "sample_time = 0.001\nsubsteps = 100000\n",
            )
            .replace("duration = 0.5", "duration = 20000.0"),
        "simulation.substeps",
        "integration steps",
    );
    // 5·10⁷ samples of 9 columns for two controllers: 6.7 GiB.
    refused(
        &format!("{BASE}{PI}").replace("duration = 0.5", "duration = 50000.0"),
        "simulation.sample_time",
        "GiB",
    );
    let repetitive = r#"name = "k2"

[simulation]
duration = 1.0
sample_time = 0.001

[plant]
type = "first_order"
inertia = 0.1
damping = 1.0
initial_velocity = 0.0

[disturbance]
frequency = 1.0
harmonics = [{ amplitude = 1.0, phase = 0.0 }]

[reference]
type = "constant"
value = 2.0

[[controller]]
name = "rep"
type = "repetitive"
period_samples = 36
rho = 1.0
q = 11
weight = { type = "low_pass", pole = 0.8, order = 1 }
k2_order = 200
grid = 5000
"#;
    refused(repetitive, "controller[0].grid", "(k2_order + 1) × grid");
}

#[test]
fn reserved_and_overlong_names_are_refused_by_check() {
    refused(
        &BASE.replace("name = \"aec\"", "name = \"comparison\""),
        "controller[0].name",
        "reserved",
    );
    refused(
        &BASE.replace("name = \"aec\"", "name = \"Metrics\""),
        "controller[0].name",
        "reserved",
    );
    let long = "a".repeat(300);
    refused(
        &BASE.replace("name = \"aec\"", &format!("name = \"{long}\"")),
        "controller[0].name",
        "at most 100",
    );
    refused(
        &BASE.replace("name = \"robust\"", &format!("name = \"{long}\"")),
        "name",
        "at most 100",
    );
    refused(
        &format!("{BASE}{}", PI.replace("\"pi\"\ntype", "\"AEC\"\ntype")),
        "controller[1].name",
        "ignoring case",
    );
}

#[test]
fn an_output_path_that_is_a_file_fails_before_simulating_and_says_so_once() {
    let dir = tempfile::tempdir().unwrap();
    // A run long enough (20 s of simulated time at 10 µs) that failing after it shows.
    let slow = BASE
        .replace("duration = 0.5", "duration = 20.0")
        .replace("sample_time = 0.001", "sample_time = 0.00001");
    let f = write(dir.path(), "s.toml", &slow);
    let file_out = write(dir.path(), "taken", "x");
    let start = Instant::now();
    let o = eccentric(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        file_out.to_str().unwrap(),
    ]);
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "{:?}",
        start.elapsed()
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.matches("not a folder").count(), 1, "{e}");
    let o = eccentric(&["run", f.to_str().unwrap(), "--out", "/proc/eccentric-out"]);
    assert!(start.elapsed() < Duration::from_secs(10));
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.lines().count(), 1, "the reason once: {e}");
}

#[test]
fn stale_files_are_refused_without_force_and_replaced_with_it() {
    let dir = tempfile::tempdir().unwrap();
    let two = write(dir.path(), "two.toml", &format!("{BASE}{PI}"));
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    write(&out, "old.csv", "t,u\n0,1\n");
    let o = eccentric(&[
        "run",
        two.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("old.csv") && stderr(&o).contains("--force"));
    assert_eq!(files_in(&out), ["old.csv"], "nothing written");
    let o = eccentric(&[
        "run",
        two.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
        "--force",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        files_in(&out),
        [
            ".eccentric-outputs",
            "aec.csv",
            "aec.png",
            "comparison.png",
            "metrics.json",
            "pi.csv",
            "pi.png"
        ]
    );
    // A rerun with fewer controllers: the files only the first run wrote are gone.
    let one = write(dir.path(), "one.toml", BASE);
    let o = eccentric(&[
        "run",
        one.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        files_in(&out),
        [".eccentric-outputs", "aec.csv", "aec.png", "metrics.json"]
    );
}

#[test]
fn staging_left_by_a_killed_run_is_removed_by_the_next() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "s.toml", BASE);
    let out = dir.path().join("out");
    std::fs::create_dir_all(out.join(".staging-robust-99999")).unwrap();
    write(&out.join(".staging-robust-99999"), "aec.csv", "t,u\n0,");
    let o = eccentric(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        files_in(&out).iter().all(|f| !f.starts_with(".staging")),
        "{:?}",
        files_in(&out)
    );
}

/// A run that diverges: its last row (u = NaN or ±∞) is left out of the CSV and counted in
/// metrics.json, and no number in either is non-finite.
#[test]
fn a_divergent_run_writes_no_non_finite_value() {
    let dir = tempfile::tempdir().unwrap();
    // Two harmonics of 1e308 sum to +∞ in the first row's disturbance; the state then
    // overflows and the run stops.
    let text = BASE.replace(
        "harmonics = [{ amplitude = 0.1, phase = 3.0 }]",
        "harmonics = [{ amplitude = 1e308, phase = 0.0 }, { amplitude = 1e308, phase = 0.0 }]",
    );
    let f = write(dir.path(), "s.toml", &text);
    let out = dir.path().join("out");
    let o = eccentric_within(
        &[
            "run",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ],
        Duration::from_secs(60),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("aec.csv")).unwrap();
    let lower = csv.to_ascii_lowercase();
    assert!(!lower.contains("nan") && !lower.contains("inf"), "{csv}");
    let text = std::fs::read_to_string(out.join("metrics.json")).unwrap();
    let m: serde_json::Value = serde_json::from_str(&text).unwrap();
    let aec = &m["controllers"]["aec"];
    assert_eq!(aec["completed"], false);
    assert!(aec["rows_left_out"].as_u64().unwrap() >= 1, "{text}");
    assert_eq!(
        aec["samples"].as_u64().unwrap() as usize,
        csv.lines().count() - 1
    );
    // The statistics are over the same rows: all numbers, or all null.
    let whole = &aec["whole"];
    let numbers = [
        "max_abs_u",
        "mean_u",
        "u_variance",
        "max_abs_error",
        "mean_abs_error",
    ]
    .iter()
    .filter(|q| whole[**q].is_number())
    .count();
    assert!(numbers == 5 || numbers == 0, "{whole}");
}

#[test]
fn identify_refuses_a_device_at_once() {
    let out = tempfile::tempdir().unwrap();
    let o = eccentric_within(
        &[
            "identify",
            "/dev/urandom",
            "--position",
            "p",
            "--torque",
            "t",
            "--sample-time",
            "0.001",
            "--out",
            out.path().to_str().unwrap(),
        ],
        Duration::from_secs(20),
    );
    assert_ne!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
}
