//! Continuous-time SISO transfer functions `G(s) = num(s) / den(s)`.

use super::{LtiError, Polynomial, Stability, StateSpace};
use nalgebra::{Complex, DMatrix};

/// `G(s) = num(s) / den(s)`, polynomials in descending powers of `s`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    num: Polynomial,
    den: Polynomial,
}

impl TransferFunction {
    /// From coefficient lists (descending powers, python-control's `tf(num, den)`).
    ///
    /// Refuses non-finite coefficients and a zero denominator. The ratio is kept as
    /// given (common factors are not cancelled).
    pub fn new(num: &[f64], den: &[f64]) -> Result<Self, LtiError> {
        Self::from_polynomials(Polynomial::new(num), Polynomial::new(den))
    }

    /// From polynomials.
    pub fn from_polynomials(num: Polynomial, den: Polynomial) -> Result<Self, LtiError> {
        if !num
            .coefficients()
            .iter()
            .chain(den.coefficients())
            .all(|c| c.is_finite())
        {
            return Err(LtiError::NotFinite);
        }
        if den.is_zero() {
            return Err(LtiError::ZeroDenominator);
        }
        Ok(Self { num, den })
    }

    /// A constant gain.
    pub fn gain(k: f64) -> Result<Self, LtiError> {
        Self::new(&[k], &[1.0])
    }

    /// The numerator.
    pub fn num(&self) -> &Polynomial {
        &self.num
    }

    /// The denominator.
    pub fn den(&self) -> &Polynomial {
        &self.den
    }

    /// The same function with a monic denominator.
    pub fn normalized(&self) -> Self {
        let k = 1.0 / self.den.leading();
        Self {
            num: self.num.scale(k),
            den: self.den.scale(k),
        }
    }

    /// `G(s)` at a complex `s`.
    pub fn eval(&self, s: Complex<f64>) -> Complex<f64> {
        self.num.eval(s) / self.den.eval(s)
    }

    /// `G(jω)`.
    pub fn frequency_response(&self, omega: f64) -> Complex<f64> {
        self.eval(Complex::new(0.0, omega))
    }

    /// `G(0)` (infinite or NaN if `G` has a pole at the origin).
    pub fn dc_gain(&self) -> f64 {
        self.num.eval_real(0.0) / self.den.eval_real(0.0)
    }

    /// Roots of the denominator ([`Polynomial::roots`]).
    pub fn poles(&self) -> Result<Vec<Complex<f64>>, LtiError> {
        self.den.roots()
    }

    /// Roots of the numerator (none for the zero function).
    pub fn zeros(&self) -> Result<Vec<Complex<f64>>, LtiError> {
        if self.num.is_zero() {
            Ok(Vec::new())
        } else {
            self.num.roots()
        }
    }

    /// `deg den − deg num` (0 for a biproper function; negative if improper). The zero
    /// function has relative degree `deg den`.
    pub fn relative_degree(&self) -> isize {
        self.den.degree() as isize - self.num.degree() as isize
    }

    /// Whether `deg num ≤ deg den`.
    pub fn is_proper(&self) -> bool {
        self.relative_degree() >= 0
    }

    /// Where the poles lie: stable, marginal (on the imaginary axis to within
    /// [`super::MARGINAL_TOLERANCE`] of the spectral radius) or unstable; see
    /// [`Stability`]. Common factors of `num` and `den` are not cancelled, so a
    /// cancelled unstable pole still makes the function unstable.
    pub fn stability(&self) -> Result<Stability, LtiError> {
        Ok(Stability::continuous(&self.poles()?))
    }

    /// Whether every pole is in the open left half-plane by more than the marginal
    /// tolerance ([`TransferFunction::stability`] is [`Stability::Stable`]).
    pub fn is_stable(&self) -> Result<bool, LtiError> {
        Ok(self.stability()?.is_stable())
    }

    /// The series connection `self · other`.
    pub fn series(&self, other: &TransferFunction) -> TransferFunction {
        TransferFunction {
            num: self.num.mul(&other.num),
            den: self.den.mul(&other.den),
        }
    }

    /// A state-space realisation in controllable canonical form (python-control's
    /// `tf2ss` convention up to the ordering of the states): with the denominator made
    /// monic, `den = sⁿ + a_1 sⁿ⁻¹ + … + a_n` and `num = b_0 sⁿ + … + b_n`,
    ///
    /// ```text
    /// A = [[−a_1 … −a_n], [1 0 … 0], …, [0 … 1 0]],  B = [1 0 … 0]ᵀ,
    /// D = b_0,  C_i = b_i − b_0 a_i.
    /// ```
    ///
    /// Refuses an improper function.
    pub fn to_state_space(&self) -> Result<StateSpace, LtiError> {
        if !self.is_proper() {
            return Err(LtiError::Improper);
        }
        let g = self.normalized();
        let n = g.den.degree();
        let a_coef = &g.den.coefficients()[1..];
        // Numerator padded to n + 1 coefficients.
        let mut b = vec![0.0; n + 1 - g.num.coefficients().len()];
        b.extend_from_slice(g.num.coefficients());
        let d = b[0];
        let mut a = DMatrix::zeros(n, n);
        for j in 0..n {
            a[(0, j)] = -a_coef[j];
        }
        for i in 1..n {
            a[(i, i - 1)] = 1.0;
        }
        let mut bb = DMatrix::zeros(n, 1);
        if n > 0 {
            bb[(0, 0)] = 1.0;
        }
        let c = DMatrix::from_fn(1, n, |_, j| b[j + 1] - d * a_coef[j]);
        StateSpace::new(a, bb, c, DMatrix::from_element(1, 1, d))
    }
}

impl std::fmt::Display for TransferFunction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({}) / ({})", self.num, self.den)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_mass() -> TransferFunction {
        // Eq. (18): s²(s² + 2s + 200) / (s⁴ + 3s³ + 301s² + 200s + 10000).
        TransferFunction::new(
            &[1.0, 2.0, 200.0, 0.0, 0.0],
            &[1.0, 3.0, 301.0, 200.0, 10000.0],
        )
        .unwrap()
    }

    #[test]
    fn refuses_bad_coefficients() {
        assert_eq!(
            TransferFunction::new(&[1.0], &[0.0, 0.0]),
            Err(LtiError::ZeroDenominator)
        );
        assert_eq!(
            TransferFunction::new(&[f64::NAN], &[1.0]),
            Err(LtiError::NotFinite)
        );
        let improper = TransferFunction::new(&[1.0, 0.0, 0.0], &[1.0, 1.0]).unwrap();
        assert!(!improper.is_proper());
        assert_eq!(improper.to_state_space().unwrap_err(), LtiError::Improper);
    }

    #[test]
    fn frequency_response_at_known_points() {
        // 1/(s+1) at ω = 1: 1/(1+j), |G| = 1/√2, ∠G = −45°.
        let g = TransferFunction::new(&[1.0], &[1.0, 1.0]).unwrap();
        let z = g.frequency_response(1.0);
        assert!((z.norm() - 0.5f64.sqrt()).abs() < 1e-15);
        assert!((z.arg() + core::f64::consts::FRAC_PI_4).abs() < 1e-15);
        // The two-mass plant: zero DC gain (double zero at the origin), unit gain at
        // high frequency, and the value at ω = 10 by hand:
        // num = −100(−100 + 200 + 20j) = −10000 − 2000j,
        // den = 10⁴ − 3000j − 30100 + 2000j + 10000 = −10100 − 1000j.
        let p = two_mass();
        assert_eq!(p.dc_gain(), 0.0);
        assert!((p.frequency_response(1e6).norm() - 1.0).abs() < 1e-5);
        let want = Complex::new(-10000.0, -2000.0) / Complex::new(-10100.0, -1000.0);
        assert!((p.frequency_response(10.0) - want).norm() < 1e-14);
        assert_eq!(p.relative_degree(), 0);
    }

    #[test]
    fn poles_of_the_two_mass_plant_are_the_printed_factors() {
        // (s² + 0.382s + 38.2)(s² + 2.618s + 261.8), to the printed precision.
        let p = two_mass();
        assert!(p.is_stable().unwrap());
        let mut wn2: Vec<(f64, f64)> = p
            .poles()
            .unwrap()
            .iter()
            .filter(|z| z.im > 0.0)
            .map(|z| (-2.0 * z.re, z.norm_sqr()))
            .collect();
        wn2.sort_by(|a, b| a.1.total_cmp(&b.1));
        assert_eq!(wn2.len(), 2);
        for ((two_zeta_wn, wn_sq), (a, b)) in wn2.iter().zip([(0.382, 38.2), (2.618, 261.8)]) {
            assert!((two_zeta_wn - a).abs() < 5e-4, "{two_zeta_wn} vs {a}");
            assert!((wn_sq - b).abs() < 5e-2, "{wn_sq} vs {b}");
        }
    }

    #[test]
    fn realisation_has_the_same_response() {
        for g in [
            two_mass(),
            TransferFunction::new(&[3.0, 1.0], &[2.0, 5.0, 4.0]).unwrap(),
            TransferFunction::gain(2.5).unwrap(),
        ] {
            let ss = g.to_state_space().unwrap();
            for w in [0.0, 0.3, 6.18, 16.0, 100.0] {
                let a = g.frequency_response(w);
                let b = ss.frequency_response(w)[(0, 0)];
                assert!(
                    (a - b).norm() < 1e-10 * a.norm().max(1.0),
                    "{g} at {w}: {a} vs {b}"
                );
            }
            let back = ss.transfer_function(0, 0).unwrap().normalized();
            let g = g.normalized();
            for (x, y) in back.num().coefficients().iter().zip(g.num().coefficients()) {
                assert!((x - y).abs() < 1e-9 * y.abs().max(1.0), "{back} vs {g}");
            }
            assert_eq!(
                back.den().coefficients().len(),
                g.den().coefficients().len()
            );
        }
    }

    #[test]
    fn series_multiplies() {
        let a = TransferFunction::new(&[1000.0], &[1.0, 1000.0]).unwrap();
        let p = two_mass();
        let s = a.series(&p);
        for w in [1.0, 10.0, 33.0] {
            let want = a.frequency_response(w) * p.frequency_response(w);
            assert!((s.frequency_response(w) - want).norm() < 1e-12);
        }
        assert_eq!(s.relative_degree(), 1);
    }
}
