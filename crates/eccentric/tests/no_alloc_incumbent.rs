//! The lookup table and the harmonic AFC must not allocate in `update`: a counting global
//! allocator (the `allocation-counter` crate) watches this thread while both run 10 000
//! closed-loop samples on a rigid rotor with a three-order cogging torque.

use eccentric::harmonic_afc::{
    Design, HarmonicAfcConfig, HarmonicAfcParams, HarmonicAfcState, HoldCompensation, LoopModel,
    VelocityMeasurement,
};
use eccentric::lookup_table::{
    Interpolation, LookupTable, LookupTableConfig, LookupTableParams, LookupTableState,
};
use eccentric::pi::{PiConfig, PiParams, PiState};
use eccentric::{Compensator, Measurement, Setpoint, VelocityInput};

fn allocations_during(f: impl FnOnce()) -> u64 {
    allocation_counter::measure(f).count_total
}

const J: f64 = 0.0022;
const H: f64 = 1e-3;

fn cogging(x: f64) -> f64 {
    0.02 * (12.0 * x).cos() + 0.01 * (18.0 * x + 1.0).cos() + 0.005 * (36.0 * x - 0.5).cos()
}

#[test]
fn updates_do_not_allocate() {
    let pi_params = PiParams {
        kp: 50.0 * J,
        ki: 400.0 * J,
        inertia: J,
        sample_time: H,
        output_limit: 1.0,
    };
    let pi = PiConfig::new(pi_params).unwrap();
    // The table lives in a Vec built before the measurement, and in an array.
    let entries: Vec<f64> = (0..3600)
        .map(|i| -cogging(i as f64 * core::f64::consts::TAU / 3600.0))
        .collect();
    let vec_table = LookupTableConfig::new(
        pi,
        LookupTable::new(
            entries,
            LookupTableParams::latency_compensated(Interpolation::Linear, H),
        )
        .unwrap(),
    );
    let mut array = [0.0f64; 1024];
    for (i, v) in array.iter_mut().enumerate() {
        *v = -cogging(i as f64 * core::f64::consts::TAU / 1024.0);
    }
    let array_table = LookupTableConfig::new(
        pi,
        LookupTable::new(array, LookupTableParams::firmware(Interpolation::Truncate)).unwrap(),
    );
    let afc: HarmonicAfcConfig<_, f64, 4> = HarmonicAfcConfig::new(
        pi,
        &[12, 18, 36],
        HarmonicAfcParams {
            model: LoopModel::from_pi(&pi_params, J, VelocityMeasurement::Exact),
            design: Design::Sampled,
            hold: HoldCompensation::IntervalAverage,
            gain: 16.0,
            gain_per_radian: 1.0,
            amplitude_limit: 1.0,
        },
    )
    .unwrap();
    let mut s_vec = LookupTableState::new(PiState::default());
    let mut s_array = LookupTableState::new(PiState::default());
    let mut s_afc = HarmonicAfcState::new(PiState::default());
    // Three rotors, Euler-integrated, one per compensator.
    let mut rotors = [(0.0f64, 5.0f64); 3];
    let mut sink = 0.0;
    let n = allocations_during(|| {
        for k in 0..10_000 {
            let t = k as f64 * H;
            let setpoint = Setpoint {
                velocity: 5.0 + 20.0 * t,
                acceleration: 20.0,
            };
            for (i, (x, v)) in rotors.iter_mut().enumerate() {
                let input = VelocityInput {
                    setpoint,
                    measurement: Measurement {
                        position: *x,
                        velocity: *v,
                    },
                };
                let u = match i {
                    0 => vec_table.update(&mut s_vec, input),
                    1 => array_table.update(&mut s_array, input),
                    _ => afc.update(&mut s_afc, input),
                };
                sink += u;
                *x += H * *v;
                *v += H / J * (u + cogging(*x));
            }
        }
    });
    assert!(sink.is_finite());
    assert_eq!(n, 0, "update allocated {n} times");
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 64]))) > 0);
}
