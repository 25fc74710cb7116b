//! Issue 11, item 2: hours of f32 operation at 1 kHz. The AEC in closed loop on the rigid
//! plant `J dv/dt = u + 0.1 cos(0.2 x)` at 20 rad/s, read by a 2¹⁶-count encoder, with
//! the velocity computed two ways by the caller:
//!
//! * from the difference of the raw counter ([`eccentric::position::EncoderConfig`]):
//!   exact integer arithmetic, the same quantisation (0.096 rad/s per count and sample)
//!   at any run time;
//! * naively, from an unwrapped f32 angle, `(x_k − x_{k−1})/h`: the angle's spacing grows
//!   with it (0.002 rad at 20 min, 0.06 rad at 10 h), and the velocity's quantisation
//!   with it (2 rad/s at 20 min, 62 rad/s at 10 h).
//!
//! `twenty_minutes_*` runs in CI (1.2 million samples, a few seconds in a debug build)
//! and already separates the two; `ten_hours_*` is the full 36-million-sample run,
//! `#[ignore]`d, for `cargo test --release -- --ignored` (about 2 s there).

use eccentric::aec::{AecConfig, AecParams, AecState};
use eccentric::position::{EncoderConfig, EncoderParams, EncoderState};
use eccentric::{Compensator, Measurement, Mode, Setpoint, VelocityInput};

const COUNTS: u32 = 1 << 16;
const H: f64 = 1e-3;

/// How the caller turns the encoder into a velocity.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Caller {
    /// Difference of counts.
    Counts,
    /// Difference of an unwrapped f32 angle.
    UnwrappedF32,
}

/// The RMS tracking error over the last minute and the final θ̂ after `samples` samples.
fn run(caller: Caller, samples: u64) -> (f64, f32) {
    let config = AecConfig::new(AecParams::<f32>::paper_simulation()).unwrap();
    let mut state = AecState::with_estimates(0.04, 0.1, 0.0);
    config.set_mode(&mut state, Mode::Compensator);
    let encoder = EncoderConfig::new(EncoderParams {
        counts_per_revolution: COUNTS,
        sample_time: 1e-3f32,
    })
    .unwrap();
    let mut reading = EncoderState::default();
    let per_count = core::f64::consts::TAU / f64::from(COUNTS);
    let (j, vd) = (0.0022, 20.0);
    let (mut x, mut v) = (0.0f64, vd);
    let mut last_angle = 0.0f32;
    let (mut sum, mut n) = (0.0, 0u64);
    let window = samples.saturating_sub(60_000);
    for k in 0..samples {
        let total = (x / per_count).floor() as u64;
        let counter = total as u32; // the hardware counter wraps at 2³²
        let from_counts = encoder.read(&mut reading, counter);
        let angle = (total as f64 * per_count) as f32;
        let velocity = match caller {
            Caller::Counts => from_counts.velocity,
            Caller::UnwrappedF32 if k == 0 => 0.0,
            Caller::UnwrappedF32 => (angle - last_angle) / 1e-3,
        };
        last_angle = angle;
        let velocity = if k == 0 { vd as f32 } else { velocity };
        let input = VelocityInput::new(
            Setpoint {
                velocity: vd as f32,
                acceleration: 0.0,
            },
            Measurement {
                position: from_counts.position,
                velocity,
            },
        );
        let u = f64::from(config.update(&mut state, input));
        // The plant, one Euler step a sample (its accuracy is not under test).
        let a = (u + 0.1 * (0.2 * x).cos()) / j;
        x += v * H;
        v += a * H;
        if k >= window {
            sum += (vd - v) * (vd - v);
            n += 1;
        }
    }
    ((sum / n as f64).sqrt(), state.theta_hat)
}

fn compare(samples: u64) -> ((f64, f32), (f64, f32)) {
    let counts = run(Caller::Counts, samples);
    let naive = run(Caller::UnwrappedF32, samples);
    println!(
        "{} h: counts: RMS e {:.3e} rad/s, θ̂ {}; unwrapped f32: RMS e {:.3e} rad/s, θ̂ {}",
        samples as f64 * H / 3600.0,
        counts.0,
        counts.1,
        naive.0,
        naive.1
    );
    (counts, naive)
}

#[test]
fn twenty_minutes_of_f32_operation() {
    // Measured: counts 1.96e-3 rad/s and θ̂ 0.0366; unwrapped 2.4e-2 rad/s, θ̂ 0.096.
    let (counts, naive) = compare(1_200_000);
    assert!(counts.0 < 3e-3, "counts: {counts:?}");
    assert!((counts.1 - 0.04).abs() < 0.008, "counts: θ̂ = {}", counts.1);
    assert!(naive.0 > 5.0 * counts.0, "unwrapped f32: {naive:?}");
}

#[test]
#[ignore = "36 million samples: run with `cargo test --release -- --ignored`"]
fn ten_hours_of_f32_operation() {
    // Measured: counts 1.96e-3 rad/s (as after 20 min) and θ̂ 0.0348 (the encoder's
    // quantisation noise moves θ̂ by ±15 % at constant speed); unwrapped: the loop
    // diverges (RMS e 1.9e17 rad/s).
    let (counts, naive) = compare(36_000_000);
    assert!(counts.0 < 3e-3, "counts: {counts:?}");
    assert!((counts.1 - 0.04).abs() < 0.008, "counts: θ̂ = {}", counts.1);
    assert!(naive.0 > 100.0 * counts.0, "unwrapped f32: {naive:?}");
}
