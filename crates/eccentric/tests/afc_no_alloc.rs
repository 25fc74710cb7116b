//! The AFC's `update` (both forms) must not allocate: a counting global allocator (the
//! `allocation-counter` crate) watches this thread while they run a closed loop.

use eccentric::afc::{AfcConfig, AfcParams, AfcState, Algorithm, LtvConfig, LtvState};
use eccentric::filter::{StateSpaceFilter, StateSpaceParams};
use eccentric::{AfcInput, Compensator};

fn filter(d: f64) -> StateSpaceFilter<f64, 2> {
    // A lightly damped resonance, z² − 1.99 z + 0.995.
    StateSpaceFilter::new(StateSpaceParams {
        a: [[1.99, -0.995], [1.0, 0.0]],
        b: [1.0, 0.0],
        c: [0.002, 0.001],
        d,
    })
    .unwrap()
}

#[test]
fn afc_updates_do_not_allocate() {
    let config = AfcConfig::new(AfcParams {
        plant_estimate: filter(0.0),
        regressor_estimate: filter(0.0015),
        gain: 100.0,
        sample_time: 1e-3,
        algorithm: Algorithm::AugmentedError,
        command_lead: 0.5e-3,
    })
    .unwrap();
    let mut a = AfcState::<f64, 2>::default();
    let ltv = LtvConfig::new(config);
    let mut b = LtvState::<f64, 2>::new([0.0, 0.0]);
    let plant = filter(0.0);
    let mut x = [0.0; 2];
    let mut sink = 0.0;
    let n = allocation_counter::measure(|| {
        for k in 0..10_000 {
            let t = k as f64 * 1e-3;
            let (alpha, omega) = (
                18.0 * t - 2.4 * (6.0 * t).sin(),
                18.0 - 14.4 * (6.0 * t).cos(),
            );
            let y = plant.output(&x, 0.0);
            let input = AfcInput::new(y, alpha, omega);
            let u = config.update(&mut a, input);
            sink += ltv.update(&mut b, input);
            plant.advance(&mut x, u - (alpha - 1.0).cos());
        }
    })
    .count_total;
    assert!(sink.is_finite());
    assert_eq!(n, 0, "update allocated {n} times");
}
