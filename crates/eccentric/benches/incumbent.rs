//! Cost of one `update` of the lookup table (ODrive's 3600-entry truncating read and
//! moteus's 1024-entry linear read, each over the PI) and of the harmonic AFC (three
//! orders over the PI), in f32 and f64. Inputs are precomputed (1000 samples of a speed
//! ramp cycled through) so that the benchmark measures `update` alone.

use criterion::{Criterion, criterion_group, criterion_main};
use eccentric::harmonic_afc::{
    Design, HarmonicAfcConfig, HarmonicAfcParams, HarmonicAfcState, HoldCompensation, LoopModel,
    VelocityMeasurement,
};
use eccentric::lookup_table::{
    Interpolation, LookupTable, LookupTableConfig, LookupTableParams, LookupTableState,
};
use eccentric::pi::{PiConfig, PiParams, PiState};
use eccentric::{Compensator, Float, Measurement, Setpoint, VelocityInput};
use std::hint::black_box;

fn pi_params<T: Float>() -> PiParams<T> {
    let j = T::of(0.0022);
    PiParams {
        kp: j * T::of(50.0),
        ki: j * T::of(400.0),
        inertia: j,
        sample_time: T::of(1e-3),
        output_limit: T::of(1.0),
    }
}

fn inputs<T: Float>() -> Vec<VelocityInput<T>> {
    (0..1000)
        .map(|k| {
            let t = f64::from(k) * 1e-3;
            let v = 10.0 + 40.0 * t;
            let x = 10.0 * t + 20.0 * t * t;
            VelocityInput {
                setpoint: Setpoint {
                    velocity: T::of(v),
                    acceleration: T::of(40.0),
                },
                measurement: Measurement {
                    position: T::of(x),
                    velocity: T::of(v + 0.01 * (12.0 * x).cos()),
                },
            }
        })
        .collect()
}

fn run<T: Float, C: Compensator<T, Input = VelocityInput<T>>>(
    c: &mut Criterion,
    name: &str,
    config: &C,
    mut state: C::State,
) {
    let inputs = inputs::<T>();
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) % inputs.len();
            black_box(config.update(&mut state, black_box(inputs[k])))
        })
    });
}

fn table<T: Float>(n: usize) -> Vec<T> {
    (0..n)
        .map(|i| T::of(0.02 * (12.0 * i as f64 * core::f64::consts::TAU / n as f64).cos()))
        .collect()
}

fn lookup<T: Float>(c: &mut Criterion, suffix: &str) {
    let pi = PiConfig::new(pi_params::<T>()).unwrap();
    let odrive = LookupTableConfig::new(
        pi,
        LookupTable::new(
            table::<T>(3600),
            LookupTableParams::firmware(Interpolation::Truncate),
        )
        .unwrap(),
    );
    run(
        c,
        &format!("lookup_table_truncate_3600_{suffix}"),
        &odrive,
        LookupTableState::new(PiState::default()),
    );
    let moteus = LookupTableConfig::new(
        pi,
        LookupTable::new(
            table::<T>(1024),
            LookupTableParams::latency_compensated(Interpolation::Linear, T::of(1e-3)),
        )
        .unwrap(),
    );
    run(
        c,
        &format!("lookup_table_linear_1024_{suffix}"),
        &moteus,
        LookupTableState::new(PiState::default()),
    );
}

fn harmonic<T: Float>(c: &mut Criterion, suffix: &str) {
    let p = pi_params::<T>();
    let afc: HarmonicAfcConfig<_, T, 4> = HarmonicAfcConfig::new(
        PiConfig::new(p).unwrap(),
        &[12, 18, 36],
        HarmonicAfcParams {
            model: LoopModel::from_pi(&p, p.inertia, VelocityMeasurement::Exact),
            design: Design::Sampled,
            hold: HoldCompensation::IntervalAverage,
            gain: T::of(16.0),
            gain_per_radian: T::one(),
            amplitude_limit: T::one(),
        },
    )
    .unwrap();
    run(
        c,
        &format!("harmonic_afc_3_orders_{suffix}"),
        &afc,
        HarmonicAfcState::new(PiState::default()),
    );
}

fn benches(c: &mut Criterion) {
    lookup::<f32>(c, "f32");
    lookup::<f64>(c, "f64");
    harmonic::<f32>(c, "f32");
    harmonic::<f64>(c, "f64");
}

criterion_group!(incumbent, benches);
criterion_main!(incumbent);
