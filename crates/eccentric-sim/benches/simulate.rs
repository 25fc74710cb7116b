//! Throughput of the sampled-data loop on the paper's Section III scenario.

use criterion::{Criterion, criterion_group, criterion_main};
use eccentric_sim::scenario::Scenario;
use std::hint::black_box;
use std::path::Path;

fn paper_scenario(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/aec-simulation.toml");
    let s = Scenario::from_file(&path).unwrap();
    let spec = s.controllers[0].clone();
    c.bench_function("aec_simulation_10s_run", |b| {
        b.iter(|| black_box(s.run_one(black_box(&spec))))
    });
    // Its trace written as `eccentric run` writes `aec.csv` (10 001 rows of 15 numbers),
    // into memory: the formatting alone, without the file system.
    let trace = s.run_one(&spec).trace;
    let mut text = Vec::with_capacity(4 << 20);
    c.bench_function("aec_simulation_10s_csv", |b| {
        b.iter(|| {
            text.clear();
            trace.write_csv(&mut text).unwrap();
            black_box(text.len())
        })
    });
    // The integrator the scenario shipped with before issue 9's second round.
    let mut rk4 = s.clone();
    rk4.simulation.integrator = eccentric_sim::ode::Integrator::Rk4 { substeps: 10 };
    c.bench_function("aec_simulation_10s_run_rk4x10", |b| {
        b.iter(|| black_box(rk4.run_one(black_box(&spec))))
    });
}

/// The rig's Fig. 5 scenario (30 s at 30 rad/s, LuGre friction, encoder): with its
/// exponential integrator, and for comparison with Dormand–Prince (the scenarios'
/// integrator before) and with 40 RK4 substeps a sample.
fn rig_scenario(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/aec-rig-fig5.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("integrator"))
        .unwrap()
        .to_owned();
    let tolerances = "rtol = 1e-12              # as every rig scenario: tight enough that the chaotic reversal runs reproduce\natol = 1e-14\n";
    assert!(text.contains(tolerances));
    for (name, text) in [
        ("aec_rig_fig5_30s_run_etdrk4", text.clone()),
        (
            "aec_rig_fig5_30s_run_dopri5",
            text.replace(&line, "integrator = \"dopri5\"")
                .replace(tolerances, ""),
        ),
        (
            "aec_rig_fig5_30s_run_rk4x40",
            text.replace(&line, "substeps = 40").replace(tolerances, ""),
        ),
    ] {
        let s = Scenario::from_toml(&text, &path).unwrap();
        let spec = s.controllers[0].clone();
        c.bench_function(name, |b| b.iter(|| black_box(s.run_one(black_box(&spec)))));
    }
}

criterion_group! {
    name = simulation;
    config = Criterion::default().sample_size(20);
    targets = paper_scenario, rig_scenario
}
criterion_main!(simulation);
