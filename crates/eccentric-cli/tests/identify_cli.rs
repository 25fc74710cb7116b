//! `eccentric identify` as a user meets it: the outputs of a real log, and every kind of
//! bad input refused with exit code 2, a message naming the place, and nothing written.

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

#[test]
fn identifies_the_shared_speed_log_with_every_export_and_the_scenario_runs() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("id");
    let o = eccentric(&[
        "identify",
        repo("data/odri-cogging/speed_test1.csv").to_str().unwrap(),
        "--position",
        "Position",
        "--velocity",
        "Velocity",
        "--torque",
        "Iq",
        "--time",
        "Time",
        "--where",
        "Function Activated=0",
        "--compare",
        "Function Activated",
        "--export",
        "odrive,moteus,c,scenario",
        "--unit",
        "A",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        files_in(&dir),
        [
            ".eccentric-outputs",
            "cogging_table.h",
            "comparison-spectrum.png",
            "disturbance.toml",
            "fit.png",
            "identify.json",
            "moteus-cogging.cfg",
            "odrive-cogging-map.json",
            "order-spectrum.png",
            "report.md",
            "table.csv"
        ]
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("identify.json")).unwrap()).unwrap();
    let h = json["harmonics"].as_array().unwrap();
    assert_eq!(h[0]["order"], 18, "the largest first");
    let amps: Vec<f64> = h.iter().map(|x| x["amplitude"].as_f64().unwrap()).collect();
    assert!(amps.windows(2).all(|w| w[0] >= w[1]));
    for key in ["amplitude_ci", "phase_ci"] {
        assert_eq!(h[0][key].as_array().unwrap().len(), 2);
    }
    for key in [
        "offset",
        "friction",
        "inertia",
        "residual_rms",
        "samples",
        "revolutions",
    ] {
        assert!(!json[key].is_null(), "{key}");
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("table.csv"))
            .unwrap()
            .lines()
            .count(),
        3601
    );
    let png = std::fs::read(dir.join("order-spectrum.png")).unwrap();
    assert!(png.len() > 20_000, "a drawn figure, {} bytes", png.len());

    // `eccentric run` of a scenario built from disturbance.toml.
    let block = std::fs::read_to_string(dir.join("disturbance.toml")).unwrap();
    let scenario = format!(
        "name = \"from-identify\"\n[simulation]\nduration = 2.0\nsample_time = 0.001\n\
         [plant]\ntype = \"rigid\"\ninertia = 0.00015\n{block}\n\
         [reference]\ntype = \"constant\"\nvalue = 6.28\n\
         [[controller]]\nname = \"pi\"\ntype = \"pi\"\nkp = 0.09\nki = 0.5\n"
    );
    let file = out.path().join("from-identify.toml");
    std::fs::write(&file, scenario).unwrap();
    let run_dir = out.path().join("run");
    let r = eccentric(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        run_dir.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(files_in(&run_dir).contains(&"pi.csv".to_owned()));
}

/// `eccentric identify` of the shipped ODRI log `log` (its columns, in A, no AEC) into
/// `out` with `extra` flags.
fn identify_odri(log: &str, out: &Path, extra: &[&str]) -> Output {
    let log = repo(&format!("data/odri-cogging/{log}"));
    let mut args = vec![
        "identify",
        log.to_str().unwrap(),
        "--position",
        "Position",
        "--velocity",
        "Velocity",
        "--torque",
        "Iq",
        "--time",
        "Time",
        "--unit",
        "A",
        "--no-aec",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    eccentric(&args)
}

/// The two real logs against each other: the quasi-static map identified, then the speed
/// log with the authors' table on set beside it (`--reference`). The table was made from
/// such a map, so where both see an order clearly the current carries the map's
/// amplitude (README: order 18 at 0.042 A in both) at nearly its phase.
#[test]
fn the_speed_log_with_the_table_on_carries_the_map_s_cogging() {
    let out = tempfile::tempdir().unwrap();
    let map = out.path().join("map");
    let o = identify_odri("stopped_data.csv", &map, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let reference = map.join("identify.json");
    let on = out.path().join("on");
    let o = identify_odri(
        "speed_test1.csv",
        &on,
        &[
            "--where",
            "Function Activated=1",
            "--reference",
            reference.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(on.join("identify.json")).unwrap()).unwrap();
    let orders = json["reference"]["orders"].as_array().unwrap();
    let at = |k: u64| orders.iter().find(|o| o["order"] == k).unwrap();
    for k in [18, 36] {
        let ratio = at(k)["ratio"].as_f64().unwrap();
        let phase = at(k)["phase_difference"].as_f64().unwrap();
        assert!((0.9..1.1).contains(&ratio), "order {k}: ratio {ratio}");
        assert!(phase.abs() < 0.3, "order {k}: phase difference {phase}");
        assert_eq!(at(k)["intervals_overlap"], true, "order {k}");
    }
    assert_eq!(json["reference"]["unit"], "A");
    let report = std::fs::read_to_string(on.join("report.md")).unwrap();
    for part in ["## What it finds", "## Against `", "| 18 | "] {
        assert!(report.contains(part), "{part}");
    }

    // Orders given with --orders are fitted whatever they are: the report says which
    // ones the noise does not tell from zero rather than that they stand out.
    let given = out.path().join("given");
    let o = identify_odri("stopped_data.csv", &given, &["--orders", "18,97"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = std::fs::read_to_string(given.join("report.md")).unwrap();
    assert!(
        report.contains("2 order(s) fitted as given; the amplitude interval of 97 reaches zero"),
        "{report}"
    );

    // A reference that is not an identify.json: exit 2, its place named, nothing written.
    let bad = out.path().join("bad.json");
    std::fs::write(&bad, "{\"harmonics\": [{\"order\": 0}]}").unwrap();
    let refused = out.path().join("refused");
    let o = identify_odri(
        "stopped_data.csv",
        &refused,
        &["--reference", bad.to_str().unwrap()],
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--reference")
            && err.contains("bad.json")
            && err.contains("harmonics[0].order"),
        "{err}"
    );
    assert!(!refused.exists());
}

/// Runs identify on `text` (as `log.csv`) with `extra` flags and the usual columns;
/// checks exit code 2, no output folder, and that stderr contains each of `expect`.
fn refused(text: &[u8], extra: &[&str], expect: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let log = tmp.path().join("log.csv");
    std::fs::write(&log, text).unwrap();
    let out = tmp.path().join("out");
    let mut args = vec![
        "identify",
        log.to_str().unwrap(),
        "--position",
        "x",
        "--torque",
        "u",
        "--out",
        out.to_str().unwrap(),
        "--time",
        "t",
    ];
    args.extend_from_slice(extra);
    let o = eccentric(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
    assert!(!out.exists(), "nothing may be written");
    for e in expect {
        assert!(err.contains(e), "`{e}` not in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

/// A log of `turns` revolutions at 1000 rows a revolution with one harmonic.
fn good_log(turns: f64) -> String {
    let mut s = String::from("# a comment line\nt, x, u, mode\n");
    let n = (turns * 1000.0) as usize;
    for i in 0..n {
        let x = std::f64::consts::TAU * i as f64 / 1000.0;
        let _ = std::fmt::Write::write_fmt(
            &mut s,
            format_args!(
                "{}, {x}, {}, {}\n",
                i as f64 * 1e-3,
                (6.0 * x).cos() * 0.1,
                i % 2
            ),
        );
    }
    s
}

#[test]
fn a_good_small_log_with_comments_and_spaces_is_accepted() {
    let tmp = tempfile::tempdir().unwrap();
    let log = tmp.path().join("log.csv");
    std::fs::write(&log, good_log(5.0)).unwrap();
    let out = tmp.path().join("out");
    let o = eccentric(&[
        "identify",
        log.to_str().unwrap(),
        "--position",
        "x",
        "--torque",
        "u",
        "--time",
        "t",
        "--max-order",
        "10",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.lines().any(|l| l.trim_start().starts_with("6 ")),
        "{stdout}"
    );
}

/// `text` with field `field` (0-based) of 1-based line `line` replaced by `value`.
fn with_field(text: &str, line: usize, field: usize, value: &str) -> String {
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            if i + 1 == line {
                let mut f: Vec<&str> = l.split(", ").collect();
                f[field] = value;
                f.join(", ")
            } else {
                l.to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

#[test]
fn bad_input_is_refused_with_its_place_and_nothing_is_written() {
    let good = good_log(5.0);
    // A missing column, with the columns found.
    refused(
        good.as_bytes(),
        &["--velocity", "speed"],
        &["--velocity", "no column `speed`", "`t`, `x`, `u`, `mode`"],
    );
    // A non-number: file:line:column.
    let bad = with_field(&good, 6, 1, "abc");
    refused(
        bad.as_bytes(),
        &[],
        &["log.csv:6:8", "`x`: `abc", "is not a number"],
    );
    // NaN: refused with the line, or dropped and counted with --skip-bad-rows.
    let nan = with_field(&good, 6, 1, "NaN");
    refused(
        nan.as_bytes(),
        &[],
        &["log.csv:6:8", "not finite", "--skip-bad-rows"],
    );
    let tmp = tempfile::tempdir().unwrap();
    let log = tmp.path().join("log.csv");
    std::fs::write(&log, &nan).unwrap();
    let o = eccentric(&[
        "identify",
        log.to_str().unwrap(),
        "--position",
        "x",
        "--torque",
        "u",
        "--time",
        "t",
        "--skip-bad-rows",
        "--max-order",
        "10",
        "--out",
        tmp.path().join("o").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stdout)
            .contains("1 rows with NaN or infinite values were dropped")
    );
    // Time not increasing.
    let back = with_field(&good, 7, 0, "0.001");
    refused(
        back.as_bytes(),
        &[],
        &["log.csv:7:1", "the time does not increase"],
    );
    // Empty and binary files.
    refused(b"", &[], &["the file is empty"]);
    refused(&[0x89, b'P', b'N', b'G', 0, 0, 1, 2, 3], &[], &["binary"]);
    refused(b"t,x,u\n", &[], &["no data rows"]);
    // A row with a missing field.
    let short: String = good
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 5 {
                l.split_once(", ").unwrap().1.to_owned() + "\n"
            } else {
                l.to_owned() + "\n"
            }
        })
        .collect();
    refused(short.as_bytes(), &[], &["log.csv:6:", "fields"]);
    // A selection that leaves no rows.
    refused(good.as_bytes(), &["--where", "mode=7"], &["leaves no rows"]);
    refused(good.as_bytes(), &["--from", "100"], &["leaves no rows"]);
    // Less than one revolution.
    refused(
        good_log(0.6).as_bytes(),
        &[],
        &["covers 0.597 revolutions", "at least one", "better three"],
    );
    // Too many orders for the data: 40 distinct angles, orders up to 30.
    let mut coarse = String::from("t,x,u\n");
    for i in 0..4000 {
        let x = std::f64::consts::TAU * f64::from(i % 40) / 40.0
            + std::f64::consts::TAU * f64::from(i / 40);
        coarse.push_str(&format!("{},{x},{}\n", f64::from(i) * 1e-3, x.cos()));
    }
    refused(
        coarse.as_bytes(),
        &["--max-order", "30"],
        &["too many orders for the data"],
    );
    // Options.
    refused(
        good.as_bytes(),
        &["--sample-time", "0.001"],
        &["--sample-time", "not both"],
    );
    refused(good.as_bytes(), &["--max-order", "0"], &["--max-order"]);
    refused(good.as_bytes(), &["--orders", "3,0"], &["--orders"]);
    refused(
        good.as_bytes(),
        &["--export", "vesc"],
        &["--export", "unknown export `vesc`"],
    );
    refused(
        good.as_bytes(),
        &["--where", "mode"],
        &["--where", "COLUMN=VALUE"],
    );
}
