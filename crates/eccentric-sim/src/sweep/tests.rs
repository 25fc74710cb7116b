use super::*;
use crate::output::run_metrics;
use proptest::prelude::*;

/// The AEC paper's Fig. 2 scenario, shortened to 0.5 s (with its windows inside it).
const FIG2: &str = include_str!("../../../../scenarios/aec-simulation.toml");

fn short() -> String {
    FIG2.replace("duration = 10.0", "duration = 0.5")
        .replace("start = 4.0, end = 5.0", "start = 0.1, end = 0.2")
        .replace("start = 9.0, end = 10.0", "start = 0.4, end = 0.5")
}

fn axes(specs: &[&str]) -> Vec<Axis> {
    specs.iter().map(|s| Axis::parse(s).unwrap()).collect()
}

fn grid(specs: &[&str], seeds: Option<u64>) -> Result<Grid, SweepError> {
    Grid::new(&short(), Path::new("fig2.toml"), axes(specs), seeds)
}

#[test]
fn points_are_nested_loops_in_the_order_given() {
    let g = grid(
        &["controller.aec.gamma=1,2", "reference.amplitude=5:15:5"],
        Some(2),
    )
    .unwrap();
    assert_eq!(g.len(), 12);
    let mut seen = Vec::new();
    for gamma in [1, 2] {
        for amplitude in [5, 10, 15] {
            for seed in [0, 1] {
                seen.push((gamma, amplitude, seed));
            }
        }
    }
    for (i, (gamma, amplitude, seed)) in seen.into_iter().enumerate() {
        let p = g.point(i);
        assert_eq!(
            p.values,
            [Value::Integer(gamma), Value::Integer(amplitude)],
            "{i}"
        );
        assert_eq!(p.seed, Some(seed));
        let s = g.scenario(&p).unwrap();
        assert_eq!(s.sensor.seed, seed);
        match &s.controllers[0].kind {
            crate::scenario::ControllerKind::Aec { config, .. } => {
                assert_eq!(config.params().gamma, gamma as f64)
            }
            other => panic!("{other:?}"),
        }
    }
    assert_eq!(
        g.columns().header()[..6],
        [
            "point",
            "controller.aec.gamma",
            "reference.amplitude",
            "seed",
            "controller",
            "completed"
        ]
    );
}

#[test]
fn refuses_each_kind_of_bad_input_naming_it() {
    let cases: [(&[&str], Option<u64>, &str); 8] = [
        (
            &["controller.aec.gammma=1,2"],
            None,
            "--set controller.aec.gammma=1: point 0 (controller.aec.gammma=1): fig2.toml:",
        ),
        (
            &["controller.lqr.gamma=1"],
            None,
            "--set controller.lqr.gamma: no `controller` is named `lqr`",
        ),
        (
            &["reference.amplitude.x=1"],
            None,
            "is a float, it has no fields",
        ),
        (
            &["controller.aec.gamma=1,abc"],
            None,
            "--set controller.aec.gamma=abc: `controller[0].gamma` is a float in the scenario, `abc` is a string",
        ),
        (
            &["controller.aec.substeps=1.5"],
            None,
            "--set controller.aec.substeps=1.5: point 0",
        ),
        (
            &["controller.aec.gamma=1", "controller.aec.gamma=2"],
            None,
            "is given twice",
        ),
        (
            &["sensor.seed=1,2"],
            Some(3),
            "cannot be swept together with --seeds",
        ),
        (&[], Some(0), "--seeds 0: needs at least one seed"),
    ];
    for (specs, seeds, needle) in cases {
        let e = grid(specs, seeds).unwrap_err().to_string();
        assert!(e.contains(needle), "{specs:?}: {e}");
    }
    // A value the scenario refuses is named by its axis, at its point.
    let g = grid(&["controller.aec.k1=5,-1", "reference.amplitude=1,2"], None).unwrap();
    let e = g.validate(0..g.len()).unwrap_err().to_string();
    assert!(
        e.starts_with("--set controller.aec.k1=-1: point 2 (controller.aec.k1=-1, reference.amplitude=1): fig2.toml:"),
        "{e}"
    );
    assert!(
        e.ends_with("controller[0].k1: `k1` must be positive"),
        "{e}"
    );
    // Only the points asked for are checked.
    assert!(g.validate(0..2).is_ok());
    // A point that changes the columns is refused.
    // Points whose rows would have other columns are refused (here: the feedforward
    // adds a telemetry signal).
    let with_ff = short().replace(
        "compensate_after = 5.0",
        "compensate_after = 5.0\nfriction_feedforward = true\nfriction_model = { coulomb_friction = 0.38, sigma0 = 260.0, sigma1 = 0.6, sigma2 = 0.011 }",
    );
    let plain = Scenario::from_toml(&short(), Path::new("a.toml")).unwrap();
    let ff = Scenario::from_toml(&with_ff, Path::new("b.toml")).unwrap();
    let e = Columns::of(&ff, &[], false)
        .difference(&Columns::of(&plain, &[], false))
        .unwrap();
    assert!(
        e.contains("friction_feedforward") && e.contains("telemetry"),
        "{e}"
    );
    assert!(
        Columns::of(&plain, &[], false)
            .difference(&Columns::of(&plain, &[], false))
            .is_none()
    );
    for (spec, needle) in [
        ("0/4", "between 1 and 4"),
        ("5/4", "between 1 and 4"),
        ("1/0", "at least 1"),
        ("3", "expected k/n"),
        ("a/4", "not a shard number"),
    ] {
        let e = Shard::parse(spec).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("--shard {spec}: ")) && e.contains(needle),
            "{e}"
        );
    }
}

#[test]
fn rows_hold_what_metrics_json_holds() {
    let g = grid(&["controller.aec.gamma=2"], None).unwrap();
    let p = g.point(0);
    let s = g.scenario(&p).unwrap();
    let rows = point_rows(&s, g.columns(), &p, None).unwrap();
    let runs = s.run();
    let want = run_metrics(&s, &runs[0]);
    let header = g.columns().header();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].len(), header.len());
    let mut checked = 0;
    for (name, cell) in header.iter().zip(&rows[0]) {
        let json = match name.split_once('.') {
            Some(("whole", q)) => &want["whole"][q],
            Some(("windows", rest)) => {
                let (w, q) = rest.split_once('.').unwrap();
                &want["windows"][w][q]
            }
            Some(("final", s)) => &want["final"][s],
            _ => continue,
        };
        let Cell::Float(v) = cell else {
            panic!("{name}: {cell:?}")
        };
        // The row's metrics are streamed: the variances agree with the trace's two-pass
        // values to rounding (crate::metrics::streaming), everything else bit for bit.
        let want = json.as_f64().unwrap();
        if name.ends_with("_variance") {
            assert!((v - want).abs() <= 1e-12 * want.abs(), "{name}: {v} {want}");
        } else {
            assert_eq!(*v, want, "{name}");
        }
        checked += 1;
    }
    // Every quantifier of the three windows, and every final telemetry value (the AEC's
    // estimates and its fault record).
    let finals = want["final"].as_object().map_or(0, |m| m.len());
    assert!(finals >= 7, "{finals}");
    assert_eq!(checked, 8 * 3 + finals);
    assert_eq!(rows[0][2], Cell::Text("aec".into()));
    assert_eq!(rows[0][3], Cell::Flag(true));
    assert_eq!(rows[0][6], Cell::Count(want["samples"].as_u64().unwrap()));
}

/// A point's rows do not depend on whether its traces are written, and the trace written
/// beside them is the plain run's, byte for byte: the row and the trace come from one run
/// whose rows go to both records.
#[test]
fn rows_are_the_same_with_and_without_traces() {
    let g = grid(&["controller.aec.gamma=1,4"], Some(2)).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    for i in 0..g.len() {
        let p = g.point(i);
        let s = g.scenario(&p).unwrap();
        let dir = tmp.path().join(i.to_string());
        let without = point_rows(&s, g.columns(), &p, None).unwrap();
        let with = point_rows(&s, g.columns(), &p, Some(&dir)).unwrap();
        // Debug text: a NaN cell compares equal to itself there.
        assert_eq!(format!("{without:?}"), format!("{with:?}"), "point {i}");
        let mut plain = Vec::new();
        s.run_one(&s.controllers[0])
            .trace
            .write_csv(&mut plain)
            .unwrap();
        assert_eq!(
            std::fs::read(dir.join("aec.csv")).unwrap(),
            plain,
            "point {i}"
        );
    }
}

/// The quantifier names are the fields of `Quantifiers` but its window bounds and count.
#[test]
fn quantifier_columns_are_the_quantifiers() {
    let q = serde_json::to_value(crate::metrics::Quantifiers {
        start: 0.0,
        end: 0.0,
        samples: 0,
        max_abs_error: 0.0,
        mean_abs_error: 0.0,
        error_variance: 0.0,
        rms_error: 0.0,
        max_abs_u: 0.0,
        integral_u_squared: 0.0,
        mean_u: 0.0,
        u_variance: 0.0,
    })
    .unwrap();
    let keys: Vec<&str> = q
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .filter(|k| !["start", "end", "samples"].contains(k))
        .collect();
    assert_eq!(keys, QUANTIFIERS);
}

fn csv_rows(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join(CSV))
        .unwrap()
        .lines()
        .map(str::to_owned)
        .collect()
}

/// Same grid, same bytes, on one thread or two; the shards' rows concatenated are the
/// whole grid's, and `merge` rebuilds its folder (traces included).
#[test]
fn shards_tile_the_sweep_and_merge_back() {
    let g = grid(
        &["controller.aec.gamma=1:4:1", "reference.amplitude=10,20"],
        None,
    )
    .unwrap();
    g.validate(0..g.len()).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let on = |threads: usize, dir: &Path, shard: Shard, traces: bool| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run(&g, shard, dir, traces, &|| {}).unwrap())
    };
    let whole = tmp.path().join("whole");
    let s = on(2, &whole, Shard::WHOLE, true);
    assert_eq!((s.points, s.rows, s.stopped), (0..8, 8, 0));
    let one = tmp.path().join("one");
    on(1, &one, Shard::WHOLE, false);
    assert_eq!(
        std::fs::read(whole.join(CSV)).unwrap(),
        std::fs::read(one.join(CSV)).unwrap()
    );
    let all = csv_rows(&whole);
    let mut joined = vec![all[0].clone()];
    let mut dirs = Vec::new();
    for k in [3, 1, 2] {
        let d = tmp.path().join(format!("shard{k}"));
        on(2, &d, Shard { index: k, count: 3 }, true);
        dirs.push(d);
    }
    for d in [&dirs[1], &dirs[2], &dirs[0]] {
        let rows = csv_rows(d);
        assert_eq!(rows[0], all[0]);
        joined.extend(rows[1..].iter().cloned());
    }
    assert_eq!(joined, all);
    let merged = tmp.path().join("merged");
    let m = merge(&dirs, &merged).unwrap();
    assert_eq!((m.shards, m.rows), (3, 8));
    assert_eq!(
        std::fs::read(merged.join(CSV)).unwrap(),
        std::fs::read(whole.join(CSV)).unwrap()
    );
    let trace = |d: &Path| std::fs::read(d.join(TRACES).join("5").join("aec.csv")).unwrap();
    assert_eq!(trace(&merged), trace(&whole));
    // An incomplete set of shards is refused, naming the missing points.
    let e = merge(&dirs[..2], &tmp.path().join("bad"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("points 2 to 4 are in none of the folders") || e.contains("are in none"),
        "{e}"
    );
    let e = merge(&[dirs[0].clone(), dirs[0].clone()], &tmp.path().join("bad"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("already in another folder") || e.contains("none of the folders"),
        "{e}"
    );
    // Shards of another grid are refused.
    let other = grid(
        &["controller.aec.gamma=1:4:1", "reference.amplitude=10,30"],
        None,
    )
    .unwrap();
    let od = tmp.path().join("other");
    run(&other, Shard { index: 1, count: 3 }, &od, true, &|| {}).unwrap();
    let e = merge(
        &[od, dirs[1].clone(), dirs[2].clone()],
        &tmp.path().join("bad"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("not shards of the same sweep"), "{e}");
}

#[test]
fn points_text_keeps_the_file_and_writes_the_values() {
    let g = grid(&["reference.amplitude=7.5"], Some(1)).unwrap();
    let text = g.point_text(&g.point(0)).unwrap();
    assert!(text.starts_with(&short()[..200]));
    assert!(text.contains("amplitude = 7.5\n"));
    assert!(text.ends_with("[sensor]\nseed = 0\n"), "{text}");
    let again = point_text(
        g.text(),
        &[("reference.amplitude", &Value::Float(7.5))],
        Some(0),
    )
    .unwrap();
    assert_eq!(again, text);
}

proptest! {
    /// The shards 1…n tile 0…len in order, each within one point of len/n.
    #[test]
    fn shards_tile_the_points(len in 0usize..10_000, n in 1usize..64) {
        let mut next = 0;
        for k in 1..=n {
            let r = Shard { index: k, count: n }.range(len);
            prop_assert_eq!(r.start, next);
            prop_assert!(r.len() == len / n || r.len() == len / n + 1);
            next = r.end;
        }
        prop_assert_eq!(next, len);
    }
}
