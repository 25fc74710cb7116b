//! A run that keeps no trace gives the metrics of one that does: every compensator of
//! every shipped scenario (the papers' and the benchmark suite's) run once, each row
//! handed both to a trace and to the streaming accumulators, and `metrics.json`'s two
//! versions compared number by number.

use eccentric_sim::metrics::streaming::{Rows, Streamed};
use eccentric_sim::output::{ORDERS_NEED_THE_TRACE, run_metrics, streamed_run_metrics};
use eccentric_sim::scenario::{Run, Scenario};
use eccentric_sim::simulate::Simulated;
use eccentric_sim::trace::TimeResponse;
use serde_json::Value;
use std::path::Path;

/// Compares the trace's metrics `a` with the stream's `b` under `path`: the same keys and
/// values, every number bit for bit but the variances (to `1e-12` relative);
/// `error_orders` must say that it needs the trace.
fn compare(a: &Value, b: &Value, path: &str, numbers: &mut usize) {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(
                x.keys().collect::<Vec<_>>(),
                y.keys().collect::<Vec<_>>(),
                "{path}"
            );
            for (k, v) in x {
                if k == "error_orders" {
                    assert_eq!(y[k]["unavailable"], ORDERS_NEED_THE_TRACE, "{path}.{k}");
                    continue;
                }
                compare(v, &y[k], &format!("{path}.{k}"), numbers);
            }
        }
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            if path.ends_with("_variance") {
                assert!(
                    x == y || (x - y).abs() <= 1e-12 * x.abs().max(y.abs()),
                    "{path}: trace {x:e}, stream {y:e}"
                );
            } else {
                // Everything but the variances is the batch arithmetic in the batch order.
                assert_eq!(
                    x.to_bits(),
                    y.to_bits(),
                    "{path}: trace {x:e}, stream {y:e}"
                );
            }
            *numbers += 1;
        }
        _ => assert_eq!(a, b, "{path}"),
    }
}

#[test]
fn streamed_metrics_are_the_traces_on_every_shipped_scenario() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let mut files: Vec<_> = [dir.clone(), dir.join("suite")]
        .iter()
        .flat_map(|d| std::fs::read_dir(d).unwrap().flatten())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    // The papers' 16 scenarios and the benchmark suite's 14.
    assert!(files.len() >= 30, "{files:?}");
    let (mut runs, mut numbers) = (0, 0);
    for file in &files {
        let s = Scenario::from_file(file).unwrap();
        for both in s.run_with(|| (TimeResponse::default(), s.streamed(Rows::Finite))) {
            let (trace, streamed) = both.result.trace;
            let stop = both.result.stop;
            let traced = Run {
                controller: both.controller.clone(),
                result: Simulated {
                    trace,
                    stop: stop.clone(),
                },
            };
            let streamed: Run<Streamed> = Run {
                controller: both.controller,
                result: Simulated {
                    trace: streamed,
                    stop,
                },
            };
            let name = format!("{}/{}", s.name, traced.controller);
            compare(
                &run_metrics(&s, &traced),
                &streamed_run_metrics(&s, &streamed),
                &name,
                &mut numbers,
            );
            runs += 1;
        }
    }
    // Every compensator of every scenario, and for each some 30 numbers at least.
    assert!(runs >= 40, "{runs} runs");
    assert!(numbers >= 30 * runs, "{numbers} numbers");
}
