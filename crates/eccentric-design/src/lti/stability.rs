//! Stability verdicts with a stated tolerance: stable, marginal, unstable.
//!
//! Computed poles carry rounding: an undamped oscillator `1/(s² + 10⁶)` sampled by the
//! zero-order hold has `|z| − 1 = −1e-16`, and a test `|z| < 1` calls it stable. A pole
//! on the boundary to within [`MARGINAL_TOLERANCE`] gets its own verdict:
//!
//! * **discrete time**: with `τ =` [`MARGINAL_TOLERANCE`], *unstable* if some pole has
//!   `|z| > 1 + τ`, else *marginal* if some pole has `|z| ≥ 1 − τ`, else *stable*;
//! * **continuous time**: the same with the band `|Re p| ≤ τ ρ`, where `ρ = max |p_i|`
//!   is the spectral radius, i.e. the system's fastest time scale: *unstable* if some
//!   `Re p > τ ρ`, else *marginal* if some `Re p ≥ −τ ρ`, else *stable*. It is the
//!   discrete rule for the system sampled at `h = 1/ρ` (`|e^{ph}| − 1 ≈ Re p · h`).
//!   Every pole at the origin (`ρ = 0`, e.g. `1/s³`) is marginal; no pole at all (a
//!   static gain) is stable.
//!
//! Why `τ = 1e-9`: the computed poles of a well-conditioned system are within a few
//! `u ρ ≈ 1e-16 ρ` of the true ones, so the band leaves six to seven orders of
//! magnitude for ill-conditioned (non-normal, companion-form) poles before a pole on
//! the boundary could be pushed out of it; and a genuinely damped pole is called
//! marginal only if it decays more slowly than `1e-9` of the fastest time scale
//! (damping ratio below `1e-9` for an oscillator that is the fastest mode, a pole
//! within `1e-9` of the unit circle in discrete time, which the core crate's
//! repeated-squaring test cannot tell from the circle either: see
//! `eccentric::filter`). A repeated pole on the boundary (`1/s²`) is reported as
//! marginal too, although its response grows polynomially: the verdict separates
//! "decays" from "does not decay", and callers that need decay refuse both.

use nalgebra::Complex;

/// The band around the stability boundary within which a pole is *marginal*: `|z| − 1`
/// in discrete time, `Re p / ρ` in continuous time (see the module docs).
pub const MARGINAL_TOLERANCE: f64 = 1e-9;

/// Where the poles of a system lie with respect to the stability boundary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stability {
    /// Every pole strictly inside, by more than the tolerance: the response decays.
    Stable,
    /// No pole outside, and `pole` (the outermost) on the boundary to within the
    /// tolerance: the response does not decay.
    Marginal {
        /// The pole closest to (or on) the boundary.
        pole: Complex<f64>,
        /// Whether the poles are in `z` (discrete time) rather than `s`.
        discrete: bool,
    },
    /// `pole` (the outermost) beyond the boundary by more than the tolerance.
    Unstable {
        /// The pole furthest beyond the boundary.
        pole: Complex<f64>,
        /// Whether the poles are in `z` (discrete time) rather than `s`.
        discrete: bool,
    },
}

impl Stability {
    /// The verdict for continuous-time poles `p` (in 1/s).
    pub fn continuous(poles: &[Complex<f64>]) -> Self {
        let rho = poles.iter().fold(0.0f64, |m, p| m.max(p.norm()));
        let band = MARGINAL_TOLERANCE * rho;
        Self::classify(poles, |p| p.re, band, false)
    }

    /// The verdict for discrete-time poles `z`.
    pub fn discrete(poles: &[Complex<f64>]) -> Self {
        Self::classify(poles, |z| z.norm() - 1.0, MARGINAL_TOLERANCE, true)
    }

    fn classify(
        poles: &[Complex<f64>],
        distance: impl Fn(&Complex<f64>) -> f64,
        band: f64,
        discrete: bool,
    ) -> Self {
        let Some((pole, d)) = poles
            .iter()
            .map(|p| (*p, distance(p)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
        else {
            return Stability::Stable;
        };
        if d > band {
            Stability::Unstable { pole, discrete }
        } else if d >= -band {
            Stability::Marginal { pole, discrete }
        } else {
            Stability::Stable
        }
    }

    /// Whether the verdict is [`Stability::Stable`].
    pub fn is_stable(&self) -> bool {
        matches!(self, Stability::Stable)
    }
}

impl std::fmt::Display for Stability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let show = |p: &Complex<f64>| {
            if p.im == 0.0 {
                format!("{}", p.re)
            } else {
                format!(
                    "{} {} {}j",
                    p.re,
                    if p.im < 0.0 { "-" } else { "+" },
                    p.im.abs()
                )
            }
        };
        match self {
            Stability::Stable => write!(f, "stable"),
            Stability::Marginal {
                pole,
                discrete: false,
            } => write!(
                f,
                "marginally stable: the pole {} is on the imaginary axis to within {MARGINAL_TOLERANCE:e} of the spectral radius",
                show(pole)
            ),
            Stability::Marginal {
                pole,
                discrete: true,
            } => write!(
                f,
                "marginally stable: the pole {} (|z| − 1 = {:.1e}) is on the unit circle to within {MARGINAL_TOLERANCE:e}",
                show(pole),
                pole.norm() - 1.0
            ),
            Stability::Unstable {
                pole,
                discrete: false,
            } => write!(
                f,
                "unstable: the pole {} has a positive real part",
                show(pole)
            ),
            Stability::Unstable {
                pole,
                discrete: true,
            } => write!(
                f,
                "unstable: the pole {} lies outside the unit circle (|z| = {})",
                show(pole),
                pole.norm()
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> Complex<f64> {
        Complex::new(re, im)
    }

    #[test]
    fn continuous_verdicts_at_and_around_the_band() {
        assert_eq!(Stability::continuous(&[]), Stability::Stable);
        assert!(Stability::continuous(&[c(-1.0, 2.0), c(-1.0, -2.0)]).is_stable());
        // 1/(s² + 10⁶) with rounding in the real part, both signs: marginal.
        for re in [-1e-13, 0.0, 1e-13] {
            assert!(matches!(
                Stability::continuous(&[c(re, 1e3), c(re, -1e3)]),
                Stability::Marginal { .. }
            ));
        }
        // The band scales with the fastest pole: −1e-3 beside −1e7 is marginal, beside
        // −1e5 stable.
        assert!(matches!(
            Stability::continuous(&[c(-2e-3, 0.0), c(-1e7, 0.0)]),
            Stability::Marginal { .. }
        ));
        assert!(Stability::continuous(&[c(-2e-3, 0.0), c(-1e5, 0.0)]).is_stable());
        // All poles at the origin (1/s³).
        assert!(matches!(
            Stability::continuous(&[c(0.0, 0.0); 3]),
            Stability::Marginal { .. }
        ));
        // s⁴ + 1: (±1 ± j)/√2, unstable through the right-half-plane pair.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let v = Stability::continuous(&[c(h, h), c(h, -h), c(-h, h), c(-h, -h)]);
        assert!(matches!(v, Stability::Unstable { pole, .. } if pole.re == h));
        assert!(v.to_string().contains("positive real part"), "{v}");
    }

    #[test]
    fn discrete_verdicts_at_and_around_the_band() {
        assert_eq!(Stability::discrete(&[]), Stability::Stable);
        assert!(Stability::discrete(&[c(0.5, 0.5), c(0.0, 0.0)]).is_stable());
        let on = Complex::from_polar(1.0 - 1e-16, 1.0);
        let v = Stability::discrete(&[on, on.conj(), c(0.3, 0.0)]);
        assert!(matches!(v, Stability::Marginal { .. }), "{v}");
        assert!(v.to_string().contains("unit circle"), "{v}");
        assert!(Stability::discrete(&[c(1.0 - 1e-8, 0.0)]).is_stable());
        assert!(matches!(
            Stability::discrete(&[c(1.0 + 1e-10, 0.0)]),
            Stability::Marginal { .. }
        ));
        assert!(matches!(
            Stability::discrete(&[c(0.0, -1.0 - 1e-8)]),
            Stability::Unstable { .. }
        ));
    }

    proptest::proptest! {
        /// The continuous verdict depends on the poles' shape, not their time scale:
        /// scaling every pole by α > 0 (changing the unit of time) keeps it. And it
        /// is the discrete verdict of the system sampled at h = 1/ρ to first order:
        /// both agree away from the band.
        #[test]
        fn continuous_verdict_is_scale_free(
            res in proptest::collection::vec(-10.0f64..10.0, 1..8),
            ims in proptest::collection::vec(0.0f64..10.0, 1..8),
            alpha in 1e-6f64..1e6,
        ) {
            let poles: Vec<Complex<f64>> = res.iter().zip(&ims).map(|(r, i)| c(*r, *i)).collect();
            let scaled: Vec<Complex<f64>> = poles.iter().map(|p| p * alpha).collect();
            let kind = |s: Stability| std::mem::discriminant(&s);
            proptest::prop_assert_eq!(kind(Stability::continuous(&poles)), kind(Stability::continuous(&scaled)));
            let rho = poles.iter().fold(0.0f64, |m, p| m.max(p.norm()));
            let worst = poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
            if rho > 0.0 && worst.abs() > 1e-3 * rho {
                let sampled: Vec<Complex<f64>> = poles.iter().map(|p| (p / rho).exp()).collect();
                proptest::prop_assert_eq!(kind(Stability::continuous(&poles)), kind(Stability::discrete(&sampled)));
            }
        }
    }
}
