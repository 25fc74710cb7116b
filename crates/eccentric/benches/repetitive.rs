//! Cost of one `update` of the repetitive compensator (L = 36, q = 11), in f32 and f64,
//! for each inner loop.

use criterion::{criterion_group, criterion_main};
use eccentric::repetitive::{InnerLoop, IntervalModel, RepetitiveState};
use eccentric::{Compensator, Float};
use std::hint::black_box;

#[path = "common/mod.rs"]
#[allow(dead_code)]
mod common;
use common::{Bench, repetitive_config, repetitive_inputs};

fn bench<T: Float>(c: &mut Bench, name: &str, inner_loop: InnerLoop<T>, k2: &[f64]) {
    let config = repetitive_config(inner_loop, k2);
    let mut state = RepetitiveState::new(&config, vec![T::zero(); config.state_len()]).unwrap();
    // Precomputed so that the benchmark measures `update` alone.
    let inputs = repetitive_inputs::<T>();
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) % inputs.len();
            black_box(config.update(&mut state, black_box(inputs[k])))
        })
    });
}

fn held<T: Float>(min_speed: f64) -> InnerLoop<T> {
    InnerLoop::Nonlinear {
        interval: IntervalModel::HeldSpeed,
        min_speed: T::of(min_speed),
    }
}

fn exact<T: Float>(min_speed: f64) -> InnerLoop<T> {
    InnerLoop::Nonlinear {
        interval: IntervalModel::Exact,
        min_speed: T::of(min_speed),
    }
}

fn benches(c: &mut Bench) {
    bench::<f32>(c, "repetitive_held_speed_f32", held(0.01), &[]);
    bench::<f64>(c, "repetitive_held_speed_f64", held(0.01), &[]);
    bench::<f64>(
        c,
        "repetitive_held_speed_k2_f64",
        held(0.01),
        &[0.8, 0.1, -0.05, 0.02],
    );
    bench::<f32>(c, "repetitive_exact_f32", exact(0.01), &[]);
    bench::<f64>(c, "repetitive_exact_f64", exact(0.01), &[]);
    bench::<f64>(
        c,
        "repetitive_linear_f64",
        InnerLoop::Linear {
            standard_speed: 20.0,
        },
        &[],
    );
}

criterion_group! {
    name = compensators;
    config = common::criterion();
    targets = benches
}
criterion_main!(compensators);
