//! The repetitive compensator's `update` must not allocate: its delay lines live in a
//! buffer given at construction. A counting global allocator (`allocation-counter`)
//! watches this thread while it runs a closed loop of thousands of angle samples.

use eccentric::repetitive::{
    FirstOrderModel, InnerLoop, IntervalModel, RepetitiveConfig, RepetitiveParams, RepetitiveState,
};
use eccentric::{Compensator, Measurement, Setpoint, VelocityInput};

#[test]
fn update_does_not_allocate() {
    let dtheta = core::f64::consts::TAU / 36.0;
    let k1_bar = [-0.382, -0.146, -0.056, -0.021, -0.008, -0.003];
    let k2 = [0.8];
    for inner_loop in [
        InnerLoop::Nonlinear {
            interval: IntervalModel::HeldSpeed,
            min_speed: 0.01,
        },
        InnerLoop::Nonlinear {
            interval: IntervalModel::Exact,
            min_speed: 0.01,
        },
        InnerLoop::Linear {
            standard_speed: 20.0,
        },
    ] {
        let config = RepetitiveConfig::new(RepetitiveParams {
            model: FirstOrderModel::from_physical(0.1, 1.0, 1.0),
            sample_angle: dtheta,
            period_samples: 36,
            k1_bar: &k1_bar[..],
            k2: &k2[..],
            inner_loop,
            output_limit: f64::INFINITY,
        })
        .unwrap();
        // 2·36 + 7 + 1 = 80 slots, on the stack.
        let mut state = RepetitiveState::new(&config, [0.0f64; 80]).unwrap();
        // The position-domain model of the rotor, ω_{i+1} = e^{−10τ}ω_i + (1 − e^{−10τ})(u + d),
        // with τ = Δθ/ω_i, closes the loop.
        let mut w = 20.0f64;
        let mut sink = 0.0;
        let n = allocation_counter::measure(|| {
            for i in 0..10_000 {
                let theta = i as f64 * dtheta;
                let d = 0.5 * theta.sin();
                let u = config.update(
                    &mut state,
                    VelocityInput::new(
                        Setpoint {
                            velocity: 20.0,
                            acceleration: 0.0,
                        },
                        Measurement {
                            position: theta,
                            velocity: w,
                        },
                    ),
                );
                let e = (-10.0 * dtheta / w.max(0.1)).exp();
                w = e * w + (1.0 - e) * (u + d);
                sink += u;
            }
        })
        .count_total;
        assert!(sink.is_finite());
        assert_eq!(n, 0, "update allocated {n} times");
    }
}
