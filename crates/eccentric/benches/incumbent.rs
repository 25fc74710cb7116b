//! Cost of one `update` of the lookup table (ODrive's 3600-entry truncating read and
//! moteus's 1024-entry linear read, each over the PI) and of the harmonic AFC (three
//! orders over the PI), in f32 and f64. Inputs are precomputed (1000 samples of a speed
//! ramp cycled through) so that the benchmark measures `update` alone, by CPU time.

use criterion::{criterion_group, criterion_main};
use eccentric::harmonic_afc::HarmonicAfcState;
use eccentric::lookup_table::LookupTableState;
use eccentric::pi::PiState;
use eccentric::{Compensator, Float, VelocityInput};
use std::hint::black_box;

#[allow(dead_code)]
mod common;

use common::Bench;

fn run<T: Float, C: Compensator<T, Input = VelocityInput<T>>>(
    c: &mut Bench,
    name: &str,
    config: &C,
    mut state: C::State,
) {
    let inputs = common::incumbent_inputs::<T>();
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) % inputs.len();
            black_box(config.update(&mut state, black_box(inputs[k])))
        })
    });
}

fn lookup<T: Float>(c: &mut Bench, suffix: &str) {
    run(
        c,
        &format!("lookup_table_truncate_3600_{suffix}"),
        &common::lookup_truncate::<T>(),
        LookupTableState::new(PiState::default()),
    );
    run(
        c,
        &format!("lookup_table_linear_1024_{suffix}"),
        &common::lookup_linear::<T>(),
        LookupTableState::new(PiState::default()),
    );
}

fn harmonic<T: Float>(c: &mut Bench, suffix: &str) {
    run(
        c,
        &format!("harmonic_afc_3_orders_{suffix}"),
        &common::harmonic_afc::<T>(),
        HarmonicAfcState::new(PiState::default()),
    );
}

fn benches(c: &mut Bench) {
    lookup::<f32>(c, "f32");
    lookup::<f64>(c, "f64");
    harmonic::<f32>(c, "f32");
    harmonic::<f64>(c, "f64");
}

criterion_group! {
    name = incumbent;
    config = common::criterion();
    targets = benches
}
criterion_main!(incumbent);
