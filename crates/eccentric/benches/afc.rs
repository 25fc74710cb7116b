//! Cost of one AFC `update` (parameter form and LTV form), f32 and f64, with a plant
//! estimate of order 5 (the ZOH model of eq. (18) read before the update) and order 10
//! (the laboratory's padded size).

use criterion::{criterion_group, criterion_main};
use eccentric::afc::{AfcState, LtvConfig, LtvState};
use eccentric::{AfcInput, Compensator, Float};
use std::hint::black_box;

#[path = "common/mod.rs"]
#[allow(dead_code)]
mod common;
use common::{Bench, afc_config as config, afc_inputs as inputs};

fn adaptive<T: Float, const N: usize>(c: &mut Bench, name: &str) {
    let config = config::<T, N>();
    let mut state = AfcState::<T, N>::default();
    let inputs = inputs::<T>();
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) % inputs.len();
            let (y, a, w) = inputs[k];
            black_box(config.update(&mut state, black_box(AfcInput::new(y, a, w))))
        })
    });
}

fn ltv<T: Float, const N: usize>(c: &mut Bench, name: &str) {
    let config = LtvConfig::new(config::<T, N>());
    let mut state = LtvState::<T, N>::new([T::zero(); 2]);
    let inputs = inputs::<T>();
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) % inputs.len();
            let (y, a, w) = inputs[k];
            black_box(config.update(&mut state, black_box(AfcInput::new(y, a, w))))
        })
    });
}

fn benches(c: &mut Bench) {
    adaptive::<f32, 5>(c, "afc_update_f32_order5");
    adaptive::<f64, 5>(c, "afc_update_f64_order5");
    adaptive::<f64, 10>(c, "afc_update_f64_order10");
    ltv::<f32, 5>(c, "afc_ltv_update_f32_order5");
    ltv::<f64, 5>(c, "afc_ltv_update_f64_order5");
}

criterion_group! {
    name = afc;
    config = common::criterion();
    targets = benches
}
criterion_main!(afc);
