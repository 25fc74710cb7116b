//! What the compensator sees: sampled, quantised, differentiated, noisy measurements.
//!
//! A drive measures the shaft angle with an encoder and estimates the velocity from it.
//! The [`Sensor`] reproduces that chain at each sample:
//!
//! 1. the true angle plus optional Gaussian noise (`position_noise`, rad);
//! 2. quantised to whole encoder counts, `floor(x / q) · q` with `q = 2π / counts`;
//! 3. the velocity, either the true one ([`VelocityEstimate::Exact`]) or the difference of
//!    two successive measured angles over the sample interval
//!    ([`VelocityEstimate::Difference`]), which is the average velocity over the last
//!    interval, that is the velocity half a sample ago plus `O(h²)`;
//! 4. plus optional Gaussian noise (`velocity_noise`, rad/s).
//!
//! The regulated output `y` of an output plant gets `output_noise`.
//!
//! On the first sample there is no previous angle; the difference estimate then reports
//! the true velocity (a drive that was already running when logging started), which
//! avoids a start-up spike that no real drive would show.
//!
//! The noise comes from a ChaCha8 generator seeded by `seed`, so runs are repeatable bit
//! for bit, and every controller of a scenario sees the same noise sequence.

use crate::plant::PlantSignals;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// How the velocity is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VelocityEstimate {
    /// The plant's true velocity (an ideal tachometer).
    #[default]
    Exact,
    /// Backward difference of the measured angle over one sample.
    Difference,
}

/// Sensor settings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorConfig {
    /// Encoder counts per revolution; `None` for an unquantised angle.
    pub encoder_counts: Option<u64>,
    /// Velocity estimate.
    pub velocity: VelocityEstimate,
    /// Standard deviation of the angle noise (rad), added before quantisation.
    pub position_noise: f64,
    /// Standard deviation of the velocity noise (rad/s).
    pub velocity_noise: f64,
    /// Standard deviation of the output noise (unit of `y`).
    pub output_noise: f64,
    /// Seed of the noise generator.
    pub seed: u64,
}

/// What the compensator receives at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measured {
    /// Measured angle (rad).
    pub position: f64,
    /// Measured or estimated velocity (rad/s).
    pub velocity: f64,
    /// Measured output `y`.
    pub output: f64,
}

/// A sensor with its memory (last angle) and noise generator.
#[derive(Debug, Clone)]
pub struct Sensor {
    config: SensorConfig,
    rng: ChaCha8Rng,
    last: Option<(f64, f64)>,
}

impl Sensor {
    /// A sensor at its initial state.
    pub fn new(config: SensorConfig) -> Self {
        Self {
            config,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            last: None,
        }
    }

    /// The settings.
    pub fn config(&self) -> &SensorConfig {
        &self.config
    }

    fn gaussian(&mut self, std: f64) -> f64 {
        if std > 0.0 {
            let z: f64 = StandardNormal.sample(&mut self.rng);
            std * z
        } else {
            0.0
        }
    }

    /// The measurement at time `t` of a plant whose true signals are `true_signals`.
    pub fn measure(&mut self, t: f64, true_signals: &PlantSignals) -> Measured {
        let c = self.config;
        let mut position = true_signals.position + self.gaussian(c.position_noise);
        if let Some(counts) = c.encoder_counts {
            // One count is 2π/counts: 52.4 µrad for the AEC rig's 120 000, not the paper's
            // "0.52 µrad" (see `docs/errata.md#aec-13`).
            let q = core::f64::consts::TAU / counts as f64;
            position = (position / q).floor() * q;
        }
        let velocity = match (c.velocity, self.last) {
            (VelocityEstimate::Difference, Some((t0, x0))) if t > t0 => (position - x0) / (t - t0),
            _ => true_signals.velocity,
        };
        self.last = Some((t, position));
        Measured {
            position,
            velocity: velocity + self.gaussian(c.velocity_noise),
            output: true_signals.output + self.gaussian(c.output_noise),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, v: f64) -> PlantSignals {
        PlantSignals {
            position: x,
            velocity: v,
            output: v,
            ..Default::default()
        }
    }

    #[test]
    fn quantises_to_whole_counts() {
        let mut s = Sensor::new(SensorConfig {
            encoder_counts: Some(120_000),
            ..Default::default()
        });
        let q = core::f64::consts::TAU / 120_000.0;
        // Resolution of the paper's encoder: 52 µrad ("0.52 µrad" in the paper is a misprint
        // for 2π/120000 = 52.4 µrad; see `docs/errata.md#aec-13`).
        assert!((q - 52.36e-6).abs() < 1e-8);
        let m = s.measure(0.0, &at(10.5 * q, 0.0));
        assert!((m.position - 10.0 * q).abs() < 1e-15);
        let m = s.measure(0.0, &at(-0.5 * q, 0.0));
        assert!((m.position + q).abs() < 1e-15);
    }

    #[test]
    fn difference_is_the_average_velocity_over_the_interval() {
        let mut s = Sensor::new(SensorConfig {
            velocity: VelocityEstimate::Difference,
            ..Default::default()
        });
        let h = 1e-3;
        // x(t) = t³: the backward difference at t is (t³ − (t−h)³)/h.
        let first = s.measure(0.0, &at(0.0, 7.0));
        assert_eq!(
            first.velocity, 7.0,
            "first sample reports the true velocity"
        );
        for k in 1..10 {
            let t = k as f64 * h;
            let m = s.measure(t, &at(t.powi(3), 3.0 * t * t));
            let expected = (t.powi(3) - (t - h).powi(3)) / h;
            assert!((m.velocity - expected).abs() < 1e-9);
        }
    }

    #[test]
    fn encoder_quantisation_bounds_the_velocity_error() {
        let counts = 120_000u64;
        let q = core::f64::consts::TAU / counts as f64;
        let h = 1e-3;
        let mut s = Sensor::new(SensorConfig {
            encoder_counts: Some(counts),
            velocity: VelocityEstimate::Difference,
            ..Default::default()
        });
        let v = 30.0;
        let mut worst: f64 = 0.0;
        for k in 0..1000 {
            let t = k as f64 * h;
            let m = s.measure(t, &at(v * t + 0.123, v));
            worst = worst.max((m.velocity - v).abs());
        }
        // One count per sample at most: q/h = 0.052 rad/s.
        assert!(worst <= q / h + 1e-9, "worst {worst}");
        assert!(worst > 0.5 * q / h, "quantisation should be visible");
    }

    #[test]
    fn noise_is_seeded_and_has_the_requested_spread() {
        let cfg = SensorConfig {
            velocity_noise: 0.5,
            seed: 42,
            ..Default::default()
        };
        let mut a = Sensor::new(cfg);
        let mut b = Sensor::new(cfg);
        let mut sum2 = 0.0;
        let n = 20_000;
        for k in 0..n {
            let ma = a.measure(k as f64, &at(0.0, 1.0));
            let mb = b.measure(k as f64, &at(0.0, 1.0));
            assert_eq!(ma, mb);
            sum2 += (ma.velocity - 1.0).powi(2);
        }
        let std = (sum2 / n as f64).sqrt();
        assert!((std - 0.5).abs() < 0.02, "std {std}");
        let mut c = Sensor::new(SensorConfig { seed: 43, ..cfg });
        assert_ne!(
            c.measure(0.0, &at(0.0, 1.0)),
            Sensor::new(cfg).measure(0.0, &at(0.0, 1.0))
        );
    }
}
