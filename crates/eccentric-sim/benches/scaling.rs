//! How the cost of a run grows (issue 9, goal 4): run time against the duration, the
//! number of disturbance harmonics, the number of orders a harmonic AFC adapts, the order
//! of the augmented-error AFC's prefilter, the repetitive period `L`, with and without a
//! trace. Each point is a shipped scenario with one field changed; docs/performance.md
//! ("How cost grows") tabulates the estimates and the `scaling_figure` example draws them.
//!
//! Short settings (10 samples, flat sampling, 1 s of measurement a point) keep the whole
//! bench to a few minutes on the shared 2-core machine: the figures are for the shape of
//! the growth, not for the last per cent.

use criterion::{BenchmarkId, Criterion, SamplingMode, criterion_group, criterion_main};
use eccentric_sim::metrics::streaming::Rows;
use eccentric_sim::scenario::Scenario;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;
use toml_edit::{DocumentMut, Item, value};

fn scenario_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name)
}

/// A shipped scenario's text, its `[simulation]` duration set, its metric windows
/// replaced by one over the last tenth of the run (the shipped windows may lie beyond a
/// shortened run; one window of the same share keeps the points alike), and `edit`
/// applied.
fn edited(name: &str, duration: f64, edit: impl FnOnce(&mut DocumentMut)) -> Scenario {
    let path = scenario_path(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let mut doc: DocumentMut = text.parse().unwrap();
    doc["simulation"]["duration"] = value(duration);
    let mut late = toml_edit::InlineTable::new();
    late.insert("name", "late".into());
    late.insert("start", (0.9 * duration).into());
    late.insert("end", duration.into());
    doc["metrics"]["windows"] = value([late].into_iter().collect::<toml_edit::Array>());
    edit(&mut doc);
    Scenario::from_toml(&doc.to_string(), &path).unwrap_or_else(|e| panic!("{name} edited: {e}"))
}

/// The `[[controller]]` table called `name`.
fn controller<'a>(doc: &'a mut DocumentMut, name: &str) -> &'a mut toml_edit::Table {
    doc["controller"]
        .as_array_of_tables_mut()
        .unwrap()
        .iter_mut()
        .find(|t| t.get("name").and_then(Item::as_str) == Some(name))
        .unwrap()
}

/// Times one compensator of `s` with its trace and, where `streamed`, without. A run that
/// stopped early would time less work than its point claims, so each point is run once
/// first and must complete.
fn bench_point(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    s: &Scenario,
    controller: &str,
    x: impl std::fmt::Display + Copy,
    streamed: bool,
) {
    let spec = s.controller(controller).unwrap().clone();
    let once = s.run_one(&spec);
    assert!(
        once.stop.is_none(),
        "{controller} at {x} stopped: {:?}",
        once.stop
    );
    g.bench_with_input(BenchmarkId::new("trace_all", x), &spec, |b, spec| {
        b.iter(|| black_box(s.run_one(black_box(spec))))
    });
    if streamed {
        g.bench_with_input(BenchmarkId::new("trace_none", x), &spec, |b, spec| {
            b.iter(|| black_box(s.run_one_into(black_box(spec), s.streamed(Rows::Finite))))
        });
    }
}

/// Criterion's flat sampling (the same number of iterations in every sample): a 100 s
/// run takes a sizeable part of a second, and the linear ramp of iterations would take
/// 55 of them.
fn group<'a>(
    c: &'a mut Criterion,
    name: &str,
) -> criterion::BenchmarkGroup<'a, criterion::measurement::WallTime> {
    let mut g = c.benchmark_group(name);
    g.sampling_mode(SamplingMode::Flat);
    g
}

/// The AEC paper's Section III scenario (h = 1 ms; its plant by 10 RK4 substeps until issue
/// 9's second round, by `dopri5` since) for 1, 10 and 100 s,
/// with and without the trace: the cost a sample, and what the trace adds to it.
fn duration(c: &mut Criterion) {
    let mut g = group(c, "scaling_duration");
    for d in [1u32, 10, 100] {
        let s = edited("aec-simulation.toml", f64::from(d), |_| {});
        bench_point(&mut g, &s, "aec", d, true);
    }
    g.finish();
}

/// The same scenario, 1 s, its position-domain disturbance a series of `n` harmonics
/// (orders 1 … n, amplitudes 0.1/k): the plant evaluates the series at each stage.
fn disturbance_harmonics(c: &mut Criterion) {
    let mut g = group(c, "scaling_disturbance_harmonics");
    for n in [1usize, 4, 16] {
        let s = edited("aec-simulation.toml", 1.0, |doc| {
            let mut harmonics = toml_edit::Array::new();
            for k in 1..=n {
                let mut h = toml_edit::InlineTable::new();
                h.insert("amplitude", (0.1 / k as f64).into());
                h.insert("order", (k as i64).into());
                h.insert("phase", 0.0.into());
                harmonics.push(h);
            }
            doc["disturbance"]["harmonics"] = value(harmonics);
        });
        bench_point(&mut g, &s, "aec", n, false);
    }
    g.finish();
}

/// The suite's drift scenario, 1 s, its harmonic AFC adapting orders 1 … n (16 is the
/// scenario format's limit); the gain 1/s keeps `gain · n ≤ kp/J` for every n.
fn afc_harmonics(c: &mut Criterion) {
    let mut g = group(c, "scaling_harmonic_afc_orders");
    for n in [1i64, 4, 16] {
        let s = edited("suite/drift.toml", 1.0, |doc| {
            let t = controller(doc, "harmonic-afc");
            t["orders"] = value((1..=n).collect::<toml_edit::Array>());
            t["gain"] = value(1.0);
        });
        bench_point(&mut g, &s, "harmonic-afc", n, false);
    }
    g.finish();
}

/// The AFC paper's Fig. 11 scenario, 1 s, the augmented-error AFC with a prefilter of
/// order n (a static gain for 0, else n first-order lags at 1000 rad/s, unit DC gain).
fn afc_prefilter_order(c: &mut Criterion) {
    let mut g = group(c, "scaling_afc_prefilter_order");
    for n in [0usize, 1, 4, 10] {
        let s = edited("afc-fig11.toml", 1.0, |doc| {
            let t = controller(doc, "augmented_error");
            let mut stages = toml_edit::Array::new();
            let lag = |num: f64, den: &[f64]| {
                let mut f = toml_edit::InlineTable::new();
                f.insert(
                    "num",
                    [num].into_iter().collect::<toml_edit::Array>().into(),
                );
                f.insert(
                    "den",
                    den.iter().copied().collect::<toml_edit::Array>().into(),
                );
                f
            };
            if n == 0 {
                stages.push(lag(1.0, &[1.0]));
            }
            for _ in 0..n {
                stages.push(lag(1000.0, &[1.0, 1000.0]));
            }
            t["prefilter"] = value(stages);
        });
        bench_point(&mut g, &s, "augmented_error", n, false);
    }
    g.finish();
}

/// The repetitive paper's Fig. 2 scenario, 2 s from rest to 20 rad/s, with `L` samples a
/// revolution: `L` times as many angle samples a second.
fn repetitive_period(c: &mut Criterion) {
    let mut g = group(c, "scaling_repetitive_period");
    for l in [16i64, 64, 256, 1024] {
        let s = edited("rep-fig2.toml", 2.0, |doc| {
            controller(doc, "nonlinear")["period_samples"] = value(l);
        });
        bench_point(&mut g, &s, "nonlinear", l, true);
    }
    g.finish();
}

criterion_group! {
    name = scaling;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    targets = duration, disturbance_harmonics, afc_harmonics, afc_prefilter_order,
        repetitive_period
}
criterion_main!(scaling);
