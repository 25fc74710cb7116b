//! Throughput of the sampled-data loop on the AFC paper's Fig. 11 scenario (30 s at
//! 1 ms, the two-mass plant, the augmented error law with its order-5 models padded to
//! order 10): the plant by the scenario's own integrator (the exact LTI step since
//! issue 9), and by the Dormand–Prince at rtol 1e-13, atol 1e-16 that it replaced.

use criterion::{Criterion, criterion_group, criterion_main};
use eccentric_sim::ode::Integrator;
use eccentric_sim::scenario::Scenario;
use std::hint::black_box;
use std::path::Path;

fn fig11(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/afc-fig11.toml");
    let s = Scenario::from_file(&path).unwrap();
    let spec = s.controller("augmented_error").unwrap().clone();
    c.bench_function("afc_fig11_augmented_error_30s_run", |b| {
        b.iter(|| black_box(s.run_one(black_box(&spec))))
    });
    let mut dopri5 = s.clone();
    dopri5.simulation.integrator = Integrator::DormandPrince {
        rtol: 1e-13,
        atol: 1e-16,
        max_step: s.simulation.sample_time,
    };
    c.bench_function("afc_fig11_augmented_error_30s_run_dopri5", |b| {
        b.iter(|| black_box(dopri5.run_one(black_box(&spec))))
    });
}

criterion_group! {
    name = simulation;
    config = Criterion::default().sample_size(10);
    targets = fig11
}
criterion_main!(simulation);
