//! Transfer functions from scenario files that used to hang or panic (issue 11): each
//! run under a deadline, so that a hang fails the test instead of stalling it.

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Far above what any of these takes (well under a second); a hang is killed here.
const DEADLINE: Duration = Duration::from_secs(60);

struct Run {
    code: Option<i32>,
    stderr: String,
}

fn eccentric(args: &[&str]) -> Run {
    let mut child = Command::new(env!("CARGO_BIN_EXE_eccentric"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            let mut stderr = String::new();
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut stderr)
                .unwrap();
            return Run {
                code: status.code(),
                stderr,
            };
        }
        if start.elapsed() > DEADLINE {
            child.kill().ok();
            child.wait().ok();
            panic!(
                "`eccentric {}` did not return within {DEADLINE:?}",
                args.join(" ")
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// An output plant `y = G(s)[u + d]` with a time-domain disturbance, then `extra`.
fn scenario(den: &str, extra: &str) -> String {
    format!(
        r#"name = "lti-edge"

[simulation]
duration = 0.2
sample_time = 0.001

[plant]
type = "transfer_function"
num = [1.0]
den = {den}

[disturbance]
domain = "time"
harmonics = [{{ amplitude = 1.0, phase = 0.0 }}]

[disturbance.frequency]
type = "constant"
value = 10.0

[[controller]]
name = "open_loop"
type = "open_loop"
{extra}"#
    )
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// `den = [1, 0, 0, 0, 1]` hung `check` forever, as the plant (through the default
/// estimate `plant_estimate = "plant"`) and as an explicit estimate. Its poles are
/// `(±1 ± j)/√2`: unstable, so the AFC refuses it, naming the field.
#[test]
fn s4_plus_1_as_a_plant_estimate_is_refused_promptly() {
    let dir = tempfile::tempdir().unwrap();
    let afc = "\n[[controller]]\nname = \"afc\"\ntype = \"afc\"\ngain = 10.0\n";
    let as_plant = write(dir.path(), "plant.toml", &scenario("[1, 0, 0, 0, 1]", afc));
    let explicit = format!("{afc}plant_estimate = {{ num = [1.0], den = [1, 0, 0, 0, 1] }}\n");
    let as_estimate = write(
        dir.path(),
        "estimate.toml",
        &scenario("[1.0, 2.0, 1.0]", &explicit),
    );
    for file in [&as_plant, &as_estimate] {
        let r = eccentric(&["check", file]);
        assert_eq!(r.code, Some(2), "{file}: {}", r.stderr);
        assert!(
            r.stderr.contains("controller[1].plant_estimate")
                && r.stderr.contains("not stable")
                && r.stderr.contains("positive real part"),
            "{}",
            r.stderr
        );
    }
    // s³⁰ + 1, the largest of the issue's even denominators.
    let mut den = vec!["0"; 31];
    den[0] = "1";
    den[30] = "1";
    let high = write(
        dir.path(),
        "s30.toml",
        &scenario(&format!("[{}]", den.join(", ")), afc),
    );
    let r = eccentric(&["check", &high]);
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(
        r.stderr.contains("controller[1].plant_estimate"),
        "{}",
        r.stderr
    );
}

/// A plant is a model to simulate, not a filter to run: an unstable or marginal
/// plant (here s⁴ + 1) is accepted by `check` (docs/scenarios.md says so) and runs
/// open loop; only the AFC's own filters must be stable.
#[test]
fn an_unstable_plant_alone_is_accepted_and_runs() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "plant.toml", &scenario("[1, 0, 0, 0, 1]", ""));
    let r = eccentric(&["check", &file]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let out = dir.path().join("out");
    let r = eccentric(&["run", &file, "--out", out.to_str().unwrap()]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(out.join("open_loop.csv").exists());
}

/// Poles on the imaginary axis to rounding: `1/(s² + 10⁶)` as an estimate was
/// "stable" when its computed real part came out negative. Now marginal, refused.
#[test]
fn a_marginal_plant_estimate_is_refused_with_its_verdict() {
    let dir = tempfile::tempdir().unwrap();
    let extra = "\n[[controller]]\nname = \"afc\"\ntype = \"afc\"\ngain = 10.0\n\
                 plant_estimate = { num = [1.0], den = [1.0, 0.0, 1e6] }\n";
    let file = write(
        dir.path(),
        "marginal.toml",
        &scenario("[1.0, 2.0, 1.0]", extra),
    );
    let r = eccentric(&["check", &file]);
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(
        r.stderr.contains("controller[1].plant_estimate") && r.stderr.contains("marginally stable"),
        "{}",
        r.stderr
    );
}

/// A static-gain prefilter `{ num = [2.5], den = [1.0] }` with Tustin panicked
/// (exit 101) in `StateSpace::tustin` on a 0×0 system; it is a valid prefilter, so it
/// checks and runs, with every discretisation.
#[test]
fn a_static_gain_prefilter_checks_and_runs_with_every_discretisation() {
    let dir = tempfile::tempdir().unwrap();
    for how in ["tustin", "zoh", "foh"] {
        let extra = format!(
            "\n[[controller]]\nname = \"afc\"\ntype = \"afc\"\ngain = 10.0\n\
             prefilter = {{ num = [2.5], den = [1.0] }}\nprefilter_discretization = \"{how}\"\n"
        );
        let file = write(
            dir.path(),
            &format!("static-{how}.toml"),
            &scenario("[1.0, 2.0, 1.0]", &extra),
        );
        let r = eccentric(&["check", &file]);
        assert_eq!(r.code, Some(0), "{how}: {}", r.stderr);
        let out = dir.path().join(format!("out-{how}"));
        let r = eccentric(&["run", &file, "--out", out.to_str().unwrap()]);
        assert_eq!(r.code, Some(0), "{how}: {}", r.stderr);
        let csv = std::fs::read_to_string(out.join("afc.csv")).unwrap();
        assert!(csv.lines().count() > 100, "{how}: a trace was written");
    }
}
