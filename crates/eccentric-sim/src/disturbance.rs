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
///
/// ## Evaluation: one `sin_cos` for the whole series
///
/// A series of several terms is evaluated from the rotation `z = e^{iωx}` alone (one
/// [`crate::trig::sin_cos`], a quarter of the C library's instructions at shaft angles):
/// `z^n = cos nωx + i sin nωx` by successive products (as the sum goes when the orders
/// are `1, 2, …, m` in turn, from a table up to order 8 otherwise) and by binary powers
/// above, and
///
/// ```text
/// Λ cos(nωx + Φ) = (Λ cos Φ) cos nωx − (Λ sin Φ) sin nωx,
/// ```
///
/// with `cos Φ` and `sin Φ` computed once, when the series is built
/// ([`HarmonicSeries::new`]). The simulators evaluate the disturbance at every stage of
/// every integration step, where a `cos` per term was most of their time (issue 9). The
/// rounding differs from the term-by-term `cos`, not the accuracy: `z^n` carries the
/// rounding of `ωx` multiplied by `n`, as `cos(nωx + Φ)` carries the rounding of `nωx`
/// (tested against an evaluation in double-double arithmetic). A single term takes the
/// [`crate::trig::sin_cos`] of its own argument `nωx` and the same rotation by `Φ`.
///
/// The fields stay public (scenario transforms scale the amplitudes in place); the cached
/// `cos Φ`, `sin Φ` remember the order and phase they were computed for, and a term whose
/// order or phase was changed after construction is evaluated term by term, so a stale
/// cache is never used.
#[derive(Clone, Default)]
pub struct HarmonicSeries {
    /// Fundamental frequency `ω` (rad of disturbance phase per rad of argument).
    pub frequency: f64,
    /// The terms.
    pub harmonics: Vec<Harmonic>,
    /// `(n, Φ, cos Φ, sin Φ)` of each term as built.
    rotations: Vec<PhaseRotation>,
    /// The largest order as built.
    max_order: u32,
    /// Whether the terms as built are the orders `1, 2, …, m` in turn, each once (the
    /// repetitive-control paper's (21)): their powers of `e^{iθ}` are then taken as the
    /// sum goes, without a table.
    in_turn: bool,
}

/// A term's phase as a rotation, with the order and phase it was computed from.
#[derive(Debug, Clone, Copy)]
struct PhaseRotation {
    order: u32,
    phase: f64,
    cos: f64,
    sin: f64,
}

impl PhaseRotation {
    fn of(h: &Harmonic) -> Self {
        let (sin, cos) = h.phase.sin_cos();
        Self {
            order: h.order,
            phase: h.phase,
            cos,
            sin,
        }
    }

    fn matches(&self, h: &Harmonic) -> bool {
        self.order == h.order && self.phase.to_bits() == h.phase.to_bits()
    }
}

impl PartialEq for HarmonicSeries {
    fn eq(&self, other: &Self) -> bool {
        self.frequency == other.frequency && self.harmonics == other.harmonics
    }
}

impl core::fmt::Debug for HarmonicSeries {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("HarmonicSeries")
            .field("frequency", &self.frequency)
            .field("harmonics", &self.harmonics)
            .finish()
    }
}

/// Up to this order the powers of `e^{iθ}` are built one by one, a complex product each
/// (the repetitive-control paper's three harmonics: two products); higher orders, such
/// as cogging at 12, 18 and 36 a revolution, take binary powers.
const SEQUENTIAL_ORDERS: usize = 8;

/// `(cos nθ, sin nθ)` from `(cos θ, sin θ)`, by binary powers of `e^{iθ}`.
fn rotation_power(c: f64, s: f64, n: u32) -> (f64, f64) {
    let (mut rc, mut rs) = (1.0, 0.0);
    let (mut bc, mut bs) = (c, s);
    let mut n = n;
    while n > 0 {
        if n & 1 == 1 {
            (rc, rs) = (rc * bc - rs * bs, rc * bs + rs * bc);
        }
        n >>= 1;
        if n > 0 {
            (bc, bs) = (bc * bc - bs * bs, 2.0 * bc * bs);
        }
    }
    (rc, rs)
}

impl HarmonicSeries {
    /// `Σ Λ_k cos(n_k ω x + Φ_k)` with the terms' phase rotations computed once.
    pub fn new(frequency: f64, harmonics: Vec<Harmonic>) -> Self {
        let rotations = harmonics.iter().map(PhaseRotation::of).collect();
        let max_order = harmonics.iter().map(|h| h.order).max().unwrap_or(0);
        let in_turn = harmonics
            .iter()
            .enumerate()
            .all(|(k, h)| h.order as usize == k + 1);
        Self {
            frequency,
            harmonics,
            rotations,
            max_order,
            in_turn,
        }
    }

    /// `Σ Λ_k cos(n_k ω x + Φ_k)` from `(n_k, Λ_k, Φ_k)`: order, amplitude, phase (rad).
    pub fn from_terms(frequency: f64, terms: &[(u32, f64, f64)]) -> Self {
        Self::new(
            frequency,
            terms
                .iter()
                .map(|&(order, amplitude, phase)| Harmonic {
                    order,
                    amplitude,
                    phase,
                })
                .collect(),
        )
    }

    /// A single cosine `Λ cos(ω x + Φ)`, the AEC paper's eq. (2).
    pub fn single(amplitude: f64, frequency: f64, phase: f64) -> Self {
        Self::new(
            frequency,
            vec![Harmonic {
                order: 1,
                amplitude,
                phase,
            }],
        )
    }

    /// `d(x)`.
    pub fn value(&self, x: f64) -> f64 {
        if let ([h], [r]) = (self.harmonics.as_slice(), self.rotations.as_slice())
            && r.matches(h)
        {
            // One term (eq. (2) of the AEC paper, the AFC's sinusoid): its own
            // argument, not a power of the fundamental's rotation.
            let (s, c) = crate::trig::sin_cos(f64::from(h.order) * self.frequency * x);
            return h.amplitude * (r.cos * c - r.sin * s);
        }
        if self.harmonics.len() < 2 || self.rotations.len() != self.harmonics.len() {
            return self.value_term_by_term(x);
        }
        let (s1, c1) = crate::trig::sin_cos(self.frequency * x);
        let mut sum = 0.0;
        // Above the table's orders the in-turn products would round differently from
        // the binary powers the series has always used there: those keep them.
        if self.in_turn && self.max_order as usize <= SEQUENTIAL_ORDERS {
            // The table's powers, z^n = z^{n−1} z from z = e^{iθ}, as the sum reaches them
            // (the product after the last term, which nothing reads, is not made).
            let mut z = (c1, s1);
            let mut terms = self.harmonics.iter().zip(&self.rotations);
            if let Some((h, r)) = terms.next() {
                if !r.matches(h) {
                    return self.value_term_by_term(x);
                }
                sum += h.amplitude * (r.cos * z.0 - r.sin * z.1);
            }
            for (h, r) in terms {
                z = (z.0 * c1 - z.1 * s1, z.0 * s1 + z.1 * c1);
                if !r.matches(h) {
                    return self.value_term_by_term(x);
                }
                sum += h.amplitude * (r.cos * z.0 - r.sin * z.1);
            }
            return sum;
        }
        if self.max_order as usize <= SEQUENTIAL_ORDERS {
            let mut powers = [(1.0, 0.0); SEQUENTIAL_ORDERS + 1];
            let mut z = (c1, s1);
            for p in powers.iter_mut().take(self.max_order as usize + 1).skip(1) {
                *p = z;
                z = (z.0 * c1 - z.1 * s1, z.0 * s1 + z.1 * c1);
            }
            for (h, r) in self.harmonics.iter().zip(&self.rotations) {
                // A matching term has the order it was built with: within the table.
                if !r.matches(h) {
                    return self.value_term_by_term(x);
                }
                let (cn, sn) = powers[h.order as usize];
                sum += h.amplitude * (r.cos * cn - r.sin * sn);
            }
            return sum;
        }
        for (h, r) in self.harmonics.iter().zip(&self.rotations) {
            if !r.matches(h) {
                return self.value_term_by_term(x);
            }
            let (cn, sn) = rotation_power(c1, s1, h.order);
            sum += h.amplitude * (r.cos * cn - r.sin * sn);
        }
        sum
    }

    /// `d(x)` with one `cos` per term.
    pub fn value_term_by_term(&self, x: f64) -> f64 {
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
    /// `ω_d(t)` (rad/s), the second of [`FrequencyProfile::phase_and_frequency`].
    pub fn frequency(&self, t: f64) -> f64 {
        match *self {
            FrequencyProfile::Sinusoid {
                offset,
                amplitude,
                rate,
                phase,
            } => offset + amplitude * crate::trig::sin_cos(rate * t + phase).1,
            _ => self.phase_and_frequency(t).1,
        }
    }

    /// `α(t) = ∫₀ᵗ ω_d(τ) dτ` (rad).
    pub fn phase(&self, t: f64) -> f64 {
        self.phase_and_frequency(t).0
    }

    /// `(α(t), ω_d(t))`, the sweep's `sin` and `cos` from one [`crate::trig::sin_cos`]
    /// (a sample of the AFC's loop asks for both; the library's `sin` and `cos` were
    /// 10 % of the instructions of its Fig. 11 run). The sweep's phase `φ` goes through
    /// the same `sin_cos`, so that `α(0) = 0` exactly and, at `rate = 0`, `α = ω_d t`.
    pub fn phase_and_frequency(&self, t: f64) -> (f64, f64) {
        match *self {
            FrequencyProfile::Constant { value } => (value * t, value),
            FrequencyProfile::Sinusoid {
                offset,
                amplitude,
                rate,
                phase,
            } => {
                let (s, c) = crate::trig::sin_cos(rate * t + phase);
                let (s0, c0) = crate::trig::sin_cos(phase);
                let alpha = if rate == 0.0 {
                    (offset + amplitude * c0) * t
                } else {
                    offset * t + amplitude / rate * (s - s0)
                };
                (alpha, offset + amplitude * c)
            }
            FrequencyProfile::Linear { start, slope } => {
                (start * t + 0.5 * slope * t * t, start + slope * t)
            }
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
            Disturbance::Time { profile, series } => {
                let (alpha, omega) = profile.phase_and_frequency(t);
                (series.frequency * alpha, series.frequency * omega)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn series() -> HarmonicSeries {
        HarmonicSeries::new(
            0.7,
            vec![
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
        )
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
        let s = HarmonicSeries::single(2.0, 1.0, -core::f64::consts::FRAC_PI_2);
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
                offset: 18.0,
                amplitude: -15.0,
                rate: 1.2566370614359172,
                phase: 1.02,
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
            // The sweep's phase goes through one `sin_cos`: α(0) is exactly 0 whatever
            // φ, `frequency` is `phase_and_frequency`'s second to the bit, and a sweep at
            // rate 0 has α = ω_d t.
            assert_eq!(p.phase(0.0), 0.0, "{p:?}");
            for t in [0.0, 0.3, 2.0, 6.5, 29.9] {
                let (a, w) = p.phase_and_frequency(t);
                assert_eq!(p.frequency(t).to_bits(), w.to_bits(), "{p:?} at {t}");
                if let FrequencyProfile::Sinusoid { rate: 0.0, .. } = p {
                    assert_eq!(a.to_bits(), (w * t).to_bits(), "{p:?} at {t}");
                }
            }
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

    /// Double-double arithmetic (about 106 bits), for a reference evaluation of a series.
    #[derive(Debug, Clone, Copy)]
    struct Dd(f64, f64);

    impl Dd {
        fn quick(s: f64, e: f64) -> Self {
            let hi = s + e;
            Dd(hi, e - (hi - s))
        }
        fn add(self, o: Dd) -> Dd {
            let s = self.0 + o.0;
            let b = s - self.0;
            let e = (self.0 - (s - b)) + (o.0 - b) + self.1 + o.1;
            Dd::quick(s, e)
        }
        fn mul(self, o: Dd) -> Dd {
            let p = self.0 * o.0;
            let e = self.0.mul_add(o.0, -p) + (self.0 * o.1 + self.1 * o.0);
            Dd::quick(p, e)
        }
        fn scale(self, k: f64) -> Dd {
            self.mul(Dd(k, 0.0))
        }
        /// `cos` by argument reduction with a double-double `2π` and the Taylor series.
        fn cos(self) -> Dd {
            let tau = Dd(core::f64::consts::TAU, 2.449_293_598_294_706_4e-16);
            let k = (self.0 / tau.0).round();
            let r = self.add(tau.scale(-k));
            let r2 = r.mul(r);
            let (mut term, mut sum) = (Dd(1.0, 0.0), Dd(1.0, 0.0));
            for j in 1..40 {
                let d = f64::from(2 * j - 1) * f64::from(2 * j);
                term = term.mul(r2).scale(-1.0);
                let q = term.0 / d;
                term = Dd::quick(q, ((-q).mul_add(d, term.0) + term.1) / d);
                sum = sum.add(term);
            }
            sum
        }
    }

    /// The series in double-double arithmetic from its `f64` parameters and argument.
    fn reference_value(s: &HarmonicSeries, x: f64) -> f64 {
        s.harmonics
            .iter()
            .map(|h| {
                let arg = Dd(f64::from(h.order), 0.0)
                    .mul(Dd(s.frequency, 0.0))
                    .mul(Dd(x, 0.0))
                    .add(Dd(h.phase, 0.0));
                arg.cos().scale(h.amplitude)
            })
            .fold(Dd(0.0, 0.0), Dd::add)
            .0
    }

    #[test]
    fn the_double_double_reference_is_a_cosine() {
        for x in [0.0, 0.3, 1.0, 2.5, -4.0, 100.0, 1234.5] {
            let c = Dd(x, 0.0).cos().0;
            assert!((c - x.cos()).abs() <= 2e-16 * (1.0 + x.abs()), "{x}: {c}");
        }
        assert_eq!(Dd(0.0, 0.0).cos().0, 1.0);
    }

    /// The one-`sin_cos` evaluation is as accurate as the term-by-term `cos` against a
    /// double-double reference, over the arguments the simulations reach (shaft angles
    /// of up to thousands of radians) and orders up to 36.
    #[test]
    fn the_rotation_evaluation_is_as_accurate_as_term_by_term() {
        let cogging =
            HarmonicSeries::from_terms(1.0, &[(12, 0.02, 0.3), (18, 0.01, -1.1), (36, 0.005, 2.0)]);
        let rep = HarmonicSeries::new(
            1.0,
            (1..=3)
                .map(|order| Harmonic {
                    order,
                    amplitude: [2.0, 1.0, 0.5][order as usize - 1],
                    phase: -core::f64::consts::FRAC_PI_2,
                })
                .collect(),
        );
        for (s, span) in [(series(), 3000.0), (rep, 3000.0), (cogging, 500.0)] {
            let (mut fast, mut direct) = (Vec::new(), Vec::new());
            // A fixed, irregular set of arguments in [−span, span].
            let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
            for _ in 0..4000 {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let x = span * ((state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0);
                let r = reference_value(&s, x);
                fast.push((s.value(x) - r).abs());
                direct.push((s.value_term_by_term(x) - r).abs());
            }
            let rms = |e: &[f64]| (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt();
            let max = |e: &[f64]| e.iter().copied().fold(0.0, f64::max);
            let bound = s.peak_bound() * f64::EPSILON * 64.0 * span;
            assert!(max(&fast) < bound, "{} vs {bound}", max(&fast));
            assert!(
                rms(&fast) <= 1.25 * rms(&direct),
                "rms {} vs {}",
                rms(&fast),
                rms(&direct)
            );
            assert!(
                max(&fast) <= 1.5 * max(&direct),
                "max {} vs {}",
                max(&fast),
                max(&direct)
            );
            eprintln!(
                "rms {:.3e} vs {:.3e}, max {:.3e} vs {:.3e}",
                rms(&fast),
                rms(&direct),
                max(&fast),
                max(&direct)
            );
        }
    }

    #[test]
    fn a_term_changed_after_construction_is_not_evaluated_from_a_stale_cache() {
        let mut s = series();
        s.harmonics[1].phase = 0.9;
        s.harmonics[2].order = 4;
        for x in [0.0, 0.5, -3.0, 40.0] {
            assert_eq!(s.value(x), s.value_term_by_term(x));
        }
        // Amplitudes are read live: scaling them keeps the one-`sin_cos` evaluation.
        let mut t = series();
        for h in &mut t.harmonics {
            h.amplitude *= 3.0;
        }
        for x in [0.0, 0.5, -3.0, 40.0] {
            assert!((t.value(x) - 3.0 * series().value(x)).abs() < 1e-14);
        }
        assert_eq!(t, HarmonicSeries::new(t.frequency, t.harmonics.clone()));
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
