//! `update` must not allocate: a counting global allocator (the `allocation-counter`
//! crate) watches this thread while the compensators run thousands of samples.

use eccentric::aec::{AecConfig, AecParams, AecState, ReversalHandling};
use eccentric::friction::{
    FrictionCompensated, FrictionCompensatedState, FrictionFeedforwardConfig,
    FrictionFeedforwardParams, LuGreParams,
};
use eccentric::pi::{PiConfig, PiParams, PiState};
use eccentric::{Compensator, Measurement, Mode, Setpoint, VelocityInput};

/// Allocations made by this thread while `f` runs.
fn allocations_during(f: impl FnOnce()) -> u64 {
    allocation_counter::measure(f).count_total
}

#[test]
fn updates_do_not_allocate() {
    let aec = AecConfig::new(AecParams::<f64>::paper_simulation()).unwrap();
    let mut aec_state = AecState::new(0.0);
    let j = 0.0022;
    let pi = PiConfig::new(PiParams {
        kp: 50.0 * j,
        ki: 400.0 * j,
        inertia: j,
        sample_time: 1e-3,
        output_limit: 0.5,
    })
    .unwrap();
    let mut pi_state = PiState::default();
    // The rig's compensator: reversal handling on, and the friction feedforward.
    let aec_rig = AecConfig::new(AecParams::<f64>::paper_simulation())
        .unwrap()
        .with_reversal_handling(ReversalHandling {
            speed: 1.0,
            freeze: true,
            flip: true,
        })
        .unwrap();
    let ff = FrictionFeedforwardConfig::new(FrictionFeedforwardParams {
        model: LuGreParams::table_i(),
        sample_time: 1e-3,
    })
    .unwrap();
    let rig = FrictionCompensated::new(aec_rig, ff).unwrap();
    let mut rig_state = FrictionCompensatedState::new(AecState::new(0.0));
    // A rigid rotor J dv/dt = u + d(x), Euler-integrated, closes each loop so that the
    // compensators see consistent data.
    let (mut x_a, mut v_a, mut v_p) = (0.0f64, 20.0f64, 20.0f64);
    let d = |x: f64| 0.1 * (0.2 * x + 3.0).cos();
    let h = 1e-3;
    let mut sink = 0.0;
    let n = allocations_during(|| {
        for k in 0..10_000 {
            let t = k as f64 * h;
            if k == 5_000 {
                aec.set_mode(&mut aec_state, Mode::Compensator);
                rig.set_mode(&mut rig_state, Mode::Compensator);
            }
            let sp = Setpoint {
                velocity: 20.0 * (1.5 * t).cos(),
                acceleration: -30.0 * (1.5 * t).sin(),
            };
            let at_a = VelocityInput::new(
                sp,
                Measurement {
                    position: x_a,
                    velocity: v_a,
                },
            );
            let u_a = aec.update(&mut aec_state, at_a);
            let u_p = pi.update(
                &mut pi_state,
                VelocityInput::new(
                    sp,
                    Measurement {
                        position: 0.0,
                        velocity: v_p,
                    },
                ),
            );
            let u_r = rig.update(&mut rig_state, at_a);
            // The telemetry visitor does not allocate either.
            rig.telemetry(&rig_state, &mut |_, v| {
                std::hint::black_box(v);
            });
            sink += u_r;
            x_a += h * v_a;
            v_a += h / j * (u_a + d(x_a));
            v_p += h / j * (u_p + d(20.0 * t));
            sink += u_a + u_p;
        }
    });
    assert!(sink.is_finite());
    assert_eq!(n, 0, "update allocated {n} times");
    // The counter works: a Vec allocates.
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 64]))) > 0);
}
