//! `eccentric sweep` and `eccentric sweep-merge` as a user meets them: exit codes,
//! messages, and shards whose union is the whole sweep.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn eccentric(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_eccentric"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// The Fig. 2 scenario shortened to 0.5 s, written into `dir`.
fn short_fig2(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/aec-simulation.toml"),
    )
    .unwrap()
    .replace("duration = 10.0", "duration = 0.5")
    .replace("start = 4.0, end = 5.0", "start = 0.1, end = 0.2")
    .replace("start = 9.0, end = 10.0", "start = 0.4, end = 0.5");
    let path = dir.join("fig2.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn bad_input_exits_2_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    let file = short_fig2(tmp.path());
    let f = file.to_str().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    for (args, message) in [
        (
            vec!["--set", "controller.aec.gammma=1,2"],
            "error: --set controller.aec.gammma=1: point 0 (controller.aec.gammma=1): ",
        ),
        (
            vec!["--set", "plant.inertia=heavy"],
            "error: --set plant.inertia=heavy: `plant.inertia` is a float in the scenario, `heavy` is a string",
        ),
        (
            vec!["--set", "reference.amplitude=5:40:0"],
            "error: --set reference.amplitude=5:40:0: the range `5:40:0` has a step of 0",
        ),
        (
            vec!["--shard", "0/4"],
            "error: --shard 0/4: the shard number must be between 1 and 4",
        ),
        (
            vec!["--shard", "5/4"],
            "error: --shard 5/4: the shard number must be between 1 and 4",
        ),
        (
            vec!["--set", "controller.pi.kp=1"],
            "error: --set controller.pi.kp: no `controller` is named `pi` (the names are aec)",
        ),
        (
            vec!["--set", "controller.aec.gamma=5,-1"],
            "error: --set controller.aec.gamma=-1: point 1 (controller.aec.gamma=-1): ",
        ),
    ] {
        let mut all = vec!["sweep", f, "--out", o];
        all.extend(args.iter().copied());
        let r = eccentric(&all);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", stderr(&r));
        assert!(stderr(&r).starts_with(message), "{args:?}: {}", stderr(&r));
        assert!(!out.join("sweep.csv").exists(), "{args:?} wrote a file");
    }
}

#[test]
fn shards_concatenated_are_the_whole_sweep_and_merge_into_it() {
    let tmp = tempfile::tempdir().unwrap();
    let file = short_fig2(tmp.path());
    let f = file.to_str().unwrap();
    let sets = [
        "--set",
        "controller.aec.gamma=1,2,5",
        "--set",
        "reference.amplitude=5:20:5",
        "--seeds",
        "2",
    ];
    let dir = |name: &str| tmp.path().join(name);
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec!["sweep", f, "--out", out.to_str().unwrap(), "-q"];
        args.extend(sets);
        args.extend(extra);
        let r = eccentric(&args);
        assert!(r.status.success(), "{}", stderr(&r));
        // The scenario has no noise: the seeds are said to change nothing.
        assert!(
            stderr(&r).contains("every seed gives the same run"),
            "{}",
            stderr(&r)
        );
    };
    run(&dir("whole"), &[]);
    let whole = std::fs::read_to_string(dir("whole").join("sweep.csv")).unwrap();
    let lines: Vec<&str> = whole.lines().collect();
    assert_eq!(lines.len(), 1 + 3 * 4 * 2);
    assert!(
        lines[0].starts_with("point,controller.aec.gamma,reference.amplitude,seed,controller,")
    );
    assert!(
        lines[1].starts_with("0,1,5,0,aec,true,,,501,"),
        "{}",
        lines[1]
    );
    let mut joined = vec![lines[0].to_owned()];
    let mut shards = Vec::new();
    for k in 1..=4 {
        let d = dir(&format!("shard{k}"));
        run(&d, &["--shard", &format!("{k}/4")]);
        let text = std::fs::read_to_string(d.join("sweep.csv")).unwrap();
        let mut l = text.lines();
        assert_eq!(l.next(), Some(lines[0]));
        joined.extend(l.map(str::to_owned));
        shards.push(d);
    }
    assert_eq!(joined, lines);
    let merged = dir("merged");
    let mut args = vec!["sweep-merge", "--out", merged.to_str().unwrap()];
    let names: Vec<String> = shards
        .iter()
        .rev()
        .map(|d| d.display().to_string())
        .collect();
    args.extend(names.iter().map(String::as_str));
    let r = eccentric(&args);
    assert!(r.status.success(), "{}", stderr(&r));
    assert_eq!(
        std::fs::read_to_string(merged.join("sweep.csv")).unwrap(),
        whole
    );
    // Three of four shards are refused with the missing points.
    let r = eccentric(&[
        "sweep-merge",
        "--out",
        dir("bad").to_str().unwrap(),
        &names[0],
        &names[1],
        &names[3],
    ]);
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(
        stderr(&r).contains("are in none of the folders"),
        "{}",
        stderr(&r)
    );
}

#[test]
fn trace_all_writes_each_runs_trace() {
    let tmp = tempfile::tempdir().unwrap();
    let file = short_fig2(tmp.path());
    let out = tmp.path().join("out");
    let r = eccentric(&[
        "sweep",
        file.to_str().unwrap(),
        "--set",
        "controller.aec.gamma=1:10:1",
        "--trace",
        "all",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        stdout.starts_with("swept 10 point(s) of 10 (shard 1/1): 10 run(s) in "),
        "{stdout}"
    );
    let t = std::fs::read_to_string(out.join("traces/3/aec.csv")).unwrap();
    assert_eq!(t.lines().count(), 502);
    // The same trace as `eccentric run` of the scenario with gamma = 4.
    let four = tmp.path().join("four.toml");
    std::fs::write(
        &four,
        std::fs::read_to_string(&file)
            .unwrap()
            .replace("gamma = 5.0", "gamma = 4"),
    )
    .unwrap();
    let single = tmp.path().join("single");
    let r = eccentric(&[
        "run",
        four.to_str().unwrap(),
        "--out",
        single.to_str().unwrap(),
        "-q",
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert_eq!(std::fs::read_to_string(single.join("aec.csv")).unwrap(), t);
}

/// `--seeds` repeats each point over noise seeds: on a noisy sensor each seed is its own
/// run (different rows), and the same command gives the same file.
#[test]
fn seeds_give_their_own_runs_and_the_same_file_twice() {
    let tmp = tempfile::tempdir().unwrap();
    let file = short_fig2(tmp.path());
    let noisy = std::fs::read_to_string(&file).unwrap() + "\n[sensor]\nvelocity_noise = 0.01\n";
    std::fs::write(&file, noisy).unwrap();
    let sweep = |out: &Path| {
        let r = eccentric(&[
            "sweep",
            file.to_str().unwrap(),
            "--set",
            "controller.aec.gamma=2,5",
            "--seeds",
            "3",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(r.status.success(), "{}", stderr(&r));
        std::fs::read_to_string(out.join("sweep.csv")).unwrap()
    };
    let csv = sweep(&tmp.path().join("a"));
    assert_eq!(csv, sweep(&tmp.path().join("b")), "deterministic");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 6, "2 points × 3 seeds");
    for point in rows.chunks(3) {
        let seeds: Vec<&str> = point.iter().map(|r| r[col("seed")]).collect();
        assert_eq!(seeds, ["0", "1", "2"]);
        let rms: Vec<&str> = point.iter().map(|r| r[col("whole.rms_error")]).collect();
        assert!(
            rms[0] != rms[1] && rms[1] != rms[2] && rms[0] != rms[2],
            "{rms:?}"
        );
    }
}
