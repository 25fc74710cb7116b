//! Periodic disturbances as harmonic series.
//!
//! A position-dependent disturbance is `d(x) = Σ_k Λ_k cos(n_k ω x + Φ_k)`, where `x` is
//! the shaft angle (rad), `ω` the dimensionless fundamental frequency (disturbance
//! periods per radian of shaft, times 2π: `ω = 1` repeats once a revolution, the AEC
//! paper's `ω = 0.2` once every five revolutions), `n_k` the harmonic order, `Λ_k` the
//! amplitude (N m) and `Φ_k` the phase (rad).
//!
//! Sine terms are cosine terms with `Φ − π/2`: `a sin(y) = a cos(y − π/2)`.
//!
//! A *time-domain* disturbance ([`Disturbance::Time`]) is the same series of a known
//! phase `α(t) = ∫₀ᵗ ω_d(τ) dτ` instead of the shaft angle: `d(t) = Σ_k Λ_k cos(n_k α(t)
//! + Φ_k)`, the disturbance of the AFC paper's eq. (1), whose frequency `ω_d(t)`
//! ([`FrequencyProfile`]) is known and may vary quickly. The phase is computed in closed
//! form, so that the compensator is given the exact `α_d(t_k)` at each sample.

/// One term `Λ cos(n ω x + Φ)` of a [`HarmonicSeries`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    /// Harmonic order `n` (1 is the fundamental).
    pub order: u32,
    /// Amplitude `Λ` (in the unit of the disturbance, N m for a torque).
    pub amplitude: f64,
    /// Phase `Φ` (rad).
    pub phase: f64,
}

/// `d(x) = Σ Λ_k cos(n_k ω x + Φ_k)`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HarmonicSeries {
    /// Fundamental frequency `ω` (rad of disturbance phase per rad of argument).
    pub frequency: f64,
    /// The terms.
    pub harmonics: Vec<Harmonic>,
}

impl HarmonicSeries {
    /// A single cosine `Λ cos(ω x + Φ)`, the AEC paper's eq. (2).
    pub fn single(amplitude: f64, frequency: f64, phase: f64) -> Self {
        Self {
            frequency,
            harmonics: vec![Harmonic {
                order: 1,
                amplitude,
                phase,
            }],
        }
    }

    /// `d(x)`.
    pub fn value(&self, x: f64) -> f64 {
        self.harmonics
            .iter()
            .map(|h| h.amplitude * (f64::from(h.order) * self.frequency * x + h.phase).cos())
            .sum()
    }

    /// `dd/dx`.
    pub fn slope(&self, x: f64) -> f64 {
        self.harmonics
            .iter()
            .map(|h| {
                let k = f64::from(h.order) * self.frequency;
                -h.amplitude * k * (k * x + h.phase).sin()
            })
            .sum()
    }

    /// `∫₀ˣ d(ξ) dξ`, the work the disturbance does over a rotation from 0 to `x`.
    pub fn integral(&self, x: f64) -> f64 {
        self.harmonics
            .iter()
            .map(|h| {
                let k = f64::from(h.order) * self.frequency;
                h.amplitude / k * ((k * x + h.phase).sin() - h.phase.sin())
            })
            .sum()
    }

    /// The largest possible `|d|`: the sum of the amplitudes.
    pub fn peak_bound(&self) -> f64 {
        self.harmonics.iter().map(|h| h.amplitude.abs()).sum()
    }
}

/// A known disturbance frequency `ω_d(t)` (rad/s) with its phase `α(t) = ∫₀ᵗ ω_d`, in
/// closed form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FrequencyProfile {
    /// `ω_d = value`.
    Constant {
        /// Frequency (rad/s).
        value: f64,
    },
    /// `ω_d = offset + amplitude · cos(rate · t + phase)`, so
    /// `α = offset · t + (amplitude / rate) (sin(rate · t + phase) − sin(phase))`
    /// (`amplitude · cos(phase) · t` when `rate = 0`).
    Sinusoid {
        /// Mean frequency (rad/s).
        offset: f64,
        /// Swing (rad/s); negative to start at the bottom of the sweep with `phase = 0`.
        amplitude: f64,
        /// Angular rate of the sweep (rad/s).
        rate: f64,
        /// Phase of the sweep (rad).
        phase: f64,
    },
    /// `ω_d = start + slope · t`, so `α = start · t + slope · t² / 2`.
    Linear {
        /// Frequency at `t = 0` (rad/s).
        start: f64,
        /// Rate of change (rad/s²).
        slope: f64,
    },
}

impl FrequencyProfile {
    /// `ω_d(t)` (rad/s).
    pub fn frequency(&self, t: f64) -> f64 {
        match *self {
            FrequencyProfile::Constant { value } => value,
            FrequencyProfile::Sinusoid {
                offset,
                amplitude,
                rate,
                phase,
            } => offset + amplitude * (rate * t + phase).cos(),
            FrequencyProfile::Linear { start, slope } => start + slope * t,
        }
    }

    /// `α(t) = ∫₀ᵗ ω_d(τ) dτ` (rad).
    pub fn phase(&self, t: f64) -> f64 {
        match *self {
            FrequencyProfile::Constant { value } => value * t,
            FrequencyProfile::Sinusoid {
                offset,
                amplitude,
                rate,
                phase,
            } => {
                if rate == 0.0 {
                    (offset + amplitude * phase.cos()) * t
                } else {
                    offset * t + amplitude / rate * ((rate * t + phase).sin() - phase.sin())
                }
            }
            FrequencyProfile::Linear { start, slope } => start * t + 0.5 * slope * t * t,
        }
    }

    /// The smallest and largest `ω_d` over `[0, duration]`.
    pub fn range(&self, duration: f64) -> (f64, f64) {
        match *self {
            FrequencyProfile::Constant { value } => (value, value),
            FrequencyProfile::Linear { .. } => {
                let (a, b) = (self.frequency(0.0), self.frequency(duration));
                (a.min(b), a.max(b))
            }
            FrequencyProfile::Sinusoid { rate, phase, .. } => {
                // Extremes at the ends or where rate·t + phase is a multiple of π.
                let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                let mut visit = |t: f64| {
                    let w = self.frequency(t);
                    lo = lo.min(w);
                    hi = hi.max(w);
                };
                visit(0.0);
                visit(duration);
                if rate != 0.0 {
                    let pi = core::f64::consts::PI;
                    let (a, b) = (phase, rate * duration + phase);
                    let (a, b) = (a.min(b), a.max(b));
                    let mut k = (a / pi).ceil();
                    while k * pi <= b && k - (a / pi).ceil() < 1e6 {
                        visit((k * pi - phase) / rate);
                        k += 1.0;
                    }
                }
                (lo, hi)
            }
        }
    }
}

/// The disturbance acting on a rotor plant.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Disturbance {
    /// No disturbance.
    #[default]
    None,
    /// A function of the shaft angle.
    Position(HarmonicSeries),
    /// A function of a known phase `α(t)`: `d(t) = series(α(t))`, with `series.frequency`
    /// multiplying the phase (1 for the fundamental at `ω_d`).
    Time {
        /// The frequency `ω_d(t)` and, in closed form, the phase `α(t)`.
        profile: FrequencyProfile,
        /// The harmonic series, evaluated at `α(t)`.
        series: HarmonicSeries,
    },
    /// A function of the shaft angle, switched in at time `start` (zero before): the
    /// repetitive-control paper's Fig. 2 adds its disturbance once the speed is steady.
    SwitchedPosition {
        /// The disturbance once switched in.
        series: HarmonicSeries,
        /// Time it is switched in (s).
        start: f64,
    },
}

impl Disturbance {
    /// The disturbance at time `t` and shaft angle `x`.
    pub fn value(&self, t: f64, x: f64) -> f64 {
        match self {
            Disturbance::None => 0.0,
            Disturbance::Position(s) => s.value(x),
            Disturbance::Time { profile, series } => series.value(profile.phase(t)),
            Disturbance::SwitchedPosition { series, start } => {
                if t >= *start {
                    series.value(x)
                } else {
                    0.0
                }
            }
        }
    }

    /// Phase of the fundamental, `α = ω x`, and its rate `dα/dt = ω v`: what a
    /// compensator with a known disturbance frequency is given. For a time-domain
    /// disturbance, `(ω α(t), ω ω_d(t))` with `ω = series.frequency`.
    pub fn phase(&self, t: f64, x: f64, v: f64) -> (f64, f64) {
        match self {
            Disturbance::None => (0.0, 0.0),
            Disturbance::Position(s) | Disturbance::SwitchedPosition { series: s, .. } => {
                (s.frequency * x, s.frequency * v)
            }
            Disturbance::Time { profile, series } => (
                series.frequency * profile.phase(t),
                series.frequency * profile.frequency(t),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn series() -> HarmonicSeries {
        HarmonicSeries {
            frequency: 0.7,
            harmonics: vec![
                Harmonic {
                    order: 1,
                    amplitude: 2.0,
                    phase: -core::f64::consts::FRAC_PI_2,
                },
                Harmonic {
                    order: 2,
                    amplitude: 1.0,
                    phase: 0.3,
                },
                Harmonic {
                    order: 3,
                    amplitude: 0.5,
                    phase: 1.1,
                },
            ],
        }
    }

    #[test]
    fn a_switched_disturbance_is_zero_before_its_start() {
        let d = Disturbance::SwitchedPosition {
            series: series(),
            start: 2.0,
        };
        assert_eq!(d.value(1.999, 0.7), 0.0);
        assert_eq!(d.value(2.0, 0.7), series().value(0.7));
        assert_eq!(d.phase(0.0, 3.0, 2.0), (0.7 * 3.0, 0.7 * 2.0));
    }

    #[test]
    fn a_sine_is_a_shifted_cosine() {
        let s = HarmonicSeries {
            frequency: 1.0,
            harmonics: vec![Harmonic {
                order: 1,
                amplitude: 2.0,
                phase: -core::f64::consts::FRAC_PI_2,
            }],
        };
        for x in [0.0, 0.4, 2.0, -5.0] {
            assert!((s.value(x) - 2.0 * f64::sin(x)).abs() < 1e-14);
        }
    }

    #[test]
    fn the_phase_is_the_integral_of_the_frequency() {
        let profiles = [
            FrequencyProfile::Constant { value: 7.0 },
            FrequencyProfile::Sinusoid {
                offset: 18.0,
                amplitude: -15.0,
                rate: 1.2566370614359172,
                phase: 0.0,
            },
            FrequencyProfile::Sinusoid {
                offset: 2.0,
                amplitude: 1.0,
                rate: 0.0,
                phase: 0.5,
            },
            FrequencyProfile::Linear {
                start: 3.0,
                slope: 1.5,
            },
        ];
        for p in profiles {
            assert_eq!(p.phase(0.0), 0.0);
            // Composite Simpson over [0, 7] with 7000 panels.
            let n = 7000;
            let h = 7.0 / n as f64;
            let mut acc = p.frequency(0.0) + p.frequency(7.0);
            for k in 1..n {
                let w = if k % 2 == 1 { 4.0 } else { 2.0 };
                acc += w * p.frequency(k as f64 * h);
            }
            let integral = acc * h / 3.0;
            assert!((p.phase(7.0) - integral).abs() < 1e-9, "{p:?}");
            // And the derivative of the phase is the frequency.
            for t in [0.3, 2.0, 6.5] {
                let e = 1e-5;
                let fd = (p.phase(t + e) - p.phase(t - e)) / (2.0 * e);
                assert!((fd - p.frequency(t)).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn sweep_range_and_time_disturbance() {
        let p = FrequencyProfile::Sinusoid {
            offset: 18.0,
            amplitude: -15.0,
            rate: core::f64::consts::TAU / 5.0,
            phase: 0.0,
        };
        let (lo, hi) = p.range(30.0);
        assert!((lo - 3.0).abs() < 1e-12 && (hi - 33.0).abs() < 1e-12);
        let (lo, hi) = p.range(1.0);
        assert!((lo - 3.0).abs() < 1e-12 && (hi - p.frequency(1.0)).abs() < 1e-12);
        let d = Disturbance::Time {
            profile: p,
            series: HarmonicSeries::single(2.0, 1.0, -1.0),
        };
        for t in [0.0, 1.3, 17.2] {
            let a = p.phase(t);
            assert!((d.value(t, 123.0) - 2.0 * (a - 1.0).cos()).abs() < 1e-12);
            assert_eq!(d.phase(t, 5.0, 5.0), (a, p.frequency(t)));
        }
    }

    proptest! {
        #[test]
        fn slope_and_integral_are_consistent_with_value(x in -50.0f64..50.0) {
            let s = series();
            let h = 1e-5;
            let fd = (s.value(x + h) - s.value(x - h)) / (2.0 * h);
            prop_assert!((fd - s.slope(x)).abs() < 1e-6);
            let fi = (s.integral(x + h) - s.integral(x - h)) / (2.0 * h);
            prop_assert!((fi - s.value(x)).abs() < 1e-6);
            prop_assert!(s.value(x).abs() <= s.peak_bound() + 1e-12);
        }

        #[test]
        fn series_is_periodic(x in -50.0f64..50.0) {
            let s = series();
            let period = 2.0 * core::f64::consts::PI / s.frequency;
            prop_assert!((s.value(x) - s.value(x + period)).abs() < 1e-9);
        }
    }
}
