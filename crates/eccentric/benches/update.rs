//! Cost of one `update` of each compensator, in f32 and f64.

use criterion::{criterion_group, criterion_main};
use eccentric::aec::{AecConfig, AecParams, Integrator};
use eccentric::friction::{
    FrictionFeedforwardConfig, FrictionFeedforwardParams, FrictionFeedforwardState, LuGreParams,
};
use eccentric::pi::{PiConfig, PiParams, PiState};
use eccentric::{Compensator, Float, Measurement, Setpoint, VelocityInput};
use std::hint::black_box;

#[path = "common/mod.rs"]
#[allow(dead_code)]
mod common;
use common::{Bench, aec_closed_loop};

fn aec<T: Float>(c: &mut Bench, name: &str, integrator: Integrator) {
    let config = AecConfig::new(AecParams::<T>::paper_simulation())
        .unwrap()
        .with_integrator(integrator);
    let (start, inputs) = aec_closed_loop(&config, 2000, 1000);
    let mut state = start;
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            k += 1;
            if k == inputs.len() {
                // Back to the start of the record (once every 1000 updates).
                k = 0;
                state = start;
            }
            black_box(config.update(&mut state, black_box(inputs[k])))
        })
    });
    assert_eq!(
        state.fault.count, 0,
        "{name}: the replayed loop must stay healthy"
    );
}

fn pi<T: Float>(c: &mut Bench, name: &str) {
    let j = T::of(0.0022);
    let config = PiConfig::new(PiParams {
        kp: j * T::of(50.0),
        ki: j * T::of(400.0),
        inertia: j,
        sample_time: T::of(1e-3),
        output_limit: T::of(1.0),
    })
    .unwrap();
    let mut state = PiState::default();
    let input = VelocityInput::new(
        Setpoint {
            velocity: T::of(20.0),
            acceleration: T::zero(),
        },
        Measurement {
            position: T::zero(),
            velocity: T::of(19.5),
        },
    );
    c.bench_function(name, |b| {
        b.iter(|| black_box(config.update(&mut state, black_box(input))))
    });
}

fn friction_feedforward<T: Float>(c: &mut Bench, name: &str) {
    let config = FrictionFeedforwardConfig::new(FrictionFeedforwardParams {
        model: LuGreParams::<T>::table_i(),
        sample_time: T::of(1e-3),
    })
    .unwrap();
    let mut state = FrictionFeedforwardState::new();
    // A reference through a reversal and the Stribeck region, precomputed.
    let inputs: Vec<VelocityInput<T>> = (0..1000)
        .map(|k| {
            let velocity = T::of(30.0 * (f64::from(k) * 1e-3 * 6.0).cos());
            VelocityInput::new(
                Setpoint {
                    velocity,
                    acceleration: T::zero(),
                },
                Measurement::default(),
            )
        })
        .collect();
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) % inputs.len();
            black_box(config.update(&mut state, black_box(inputs[k])))
        })
    });
}

fn benches(c: &mut Bench) {
    aec::<f32>(c, "aec_update_f32", Integrator::ExponentialTrapezoid);
    aec::<f64>(c, "aec_update_f64", Integrator::ExponentialTrapezoid);
    aec::<f32>(c, "aec_update_rk4_f32", Integrator::Rk4);
    aec::<f64>(c, "aec_update_rk4_f64", Integrator::Rk4);
    pi::<f32>(c, "pi_update_f32");
    pi::<f64>(c, "pi_update_f64");
    friction_feedforward::<f32>(c, "friction_feedforward_update_f32");
    friction_feedforward::<f64>(c, "friction_feedforward_update_f64");
}

criterion_group! {
    name = compensators;
    config = common::criterion();
    targets = benches
}
criterion_main!(compensators);
