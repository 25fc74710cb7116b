//! Real polynomials in descending powers (numpy's and python-control's order).

use super::LtiError;
use super::eig::{eigenvalues, exponent, ldexp};
use nalgebra::{Complex, DMatrix};

/// `p(s) = a_n sⁿ + … + a_1 s + a_0`, stored as `[a_n, …, a_0]` with no leading zeros
/// (the zero polynomial is `[0]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Polynomial {
    coefficients: Vec<f64>,
}

impl Polynomial {
    /// From coefficients in descending powers; leading zeros are dropped.
    pub fn new(coefficients: &[f64]) -> Self {
        let first = coefficients.iter().position(|c| *c != 0.0);
        let coefficients = match first {
            Some(i) => coefficients[i..].to_vec(),
            None => vec![0.0],
        };
        Self { coefficients }
    }

    /// The constant polynomial `c`.
    pub fn constant(c: f64) -> Self {
        Self::new(&[c])
    }

    /// `∏ (s − r_i)` for roots closed under conjugation (complex roots come in pairs);
    /// the imaginary parts of the product's coefficients, rounding residue, are dropped.
    pub fn from_roots(roots: &[Complex<f64>]) -> Self {
        let mut c = vec![Complex::new(1.0, 0.0)];
        for r in roots {
            let mut next = vec![Complex::new(0.0, 0.0); c.len() + 1];
            for (i, ci) in c.iter().enumerate() {
                next[i] += ci;
                next[i + 1] -= ci * r;
            }
            c = next;
        }
        Self::new(&c.iter().map(|z| z.re).collect::<Vec<_>>())
    }

    /// The coefficients, highest power first.
    pub fn coefficients(&self) -> &[f64] {
        &self.coefficients
    }

    /// The degree (0 for constants, including zero).
    pub fn degree(&self) -> usize {
        self.coefficients.len() - 1
    }

    /// Whether this is the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.coefficients == [0.0]
    }

    /// The leading coefficient `a_n`.
    pub fn leading(&self) -> f64 {
        self.coefficients[0]
    }

    /// `p(s)` at a complex `s` (Horner).
    pub fn eval(&self, s: Complex<f64>) -> Complex<f64> {
        self.coefficients
            .iter()
            .fold(Complex::new(0.0, 0.0), |acc, c| acc * s + c)
    }

    /// `p(x)` at a real `x`.
    pub fn eval_real(&self, x: f64) -> f64 {
        self.coefficients.iter().fold(0.0, |acc, c| acc * x + c)
    }

    /// `p · q`.
    pub fn mul(&self, q: &Polynomial) -> Polynomial {
        let mut c = vec![0.0; self.coefficients.len() + q.coefficients.len() - 1];
        for (i, a) in self.coefficients.iter().enumerate() {
            for (j, b) in q.coefficients.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Polynomial::new(&c)
    }

    /// `p + q`.
    pub fn add(&self, q: &Polynomial) -> Polynomial {
        let n = self.coefficients.len().max(q.coefficients.len());
        let mut c = vec![0.0; n];
        for (k, a) in self.coefficients.iter().rev().enumerate() {
            c[n - 1 - k] += a;
        }
        for (k, b) in q.coefficients.iter().rev().enumerate() {
            c[n - 1 - k] += b;
        }
        Polynomial::new(&c)
    }

    /// `k · p`.
    pub fn scale(&self, k: f64) -> Polynomial {
        Polynomial::new(&self.coefficients.iter().map(|c| k * c).collect::<Vec<_>>())
    }

    /// The roots: zero roots exactly (trailing zero coefficients), the others as the
    /// eigenvalues of the balanced companion matrix ([`super::eig`]: Parlett–Reinsch
    /// balancing, shifted QR with exceptional shifts and an iteration cap), as numpy's
    /// `roots` does with LAPACK. Empty for a constant. Complex roots come in exact
    /// conjugate pairs, real roots with a zero imaginary part.
    ///
    /// Before the companion matrix is formed, `s = 2^k t` with `2^k` about the largest
    /// `|a_j / a_n|^{1/j}` (a bound on the roots' size), so its entries are at most
    /// about 1 whatever the coefficients' range; the scaling by a power of two is
    /// exact. Each eigenvalue is then polished by a few guarded Newton steps on the
    /// coefficients themselves (see `polish`), which brings the componentwise backward
    /// error of every root to a few `u` (at most 1e-13, checked on every golden case in
    /// `tests/lti_golden.rs`, against numpy's 3e-13).
    ///
    /// Fails with [`LtiError::NotFinite`] for a non-finite coefficient,
    /// [`LtiError::NoConvergence`] if the QR iteration reaches its cap, and
    /// [`LtiError::OutOfRange`] if a root overflows.
    pub fn roots(&self) -> Result<Vec<Complex<f64>>, LtiError> {
        if !self.coefficients.iter().all(|c| c.is_finite()) {
            return Err(LtiError::NotFinite);
        }
        let mut c: &[f64] = &self.coefficients;
        let mut roots = Vec::new();
        while c.len() > 1 && c[c.len() - 1] == 0.0 {
            roots.push(Complex::new(0.0, 0.0));
            c = &c[..c.len() - 1];
        }
        let n = c.len() - 1;
        if n == 0 {
            return Ok(roots);
        }
        if n == 1 {
            let r = -c[1] / c[0];
            if !r.is_finite() {
                return Err(LtiError::OutOfRange(format!(
                    "the root of {self} overflows"
                )));
            }
            roots.push(Complex::new(r, 0.0));
            return Ok(roots);
        }
        // Mantissa in [1, 2) and exponent of each coefficient: the monic, scaled
        // coefficients a_j / (a_n 2^{k j}) are formed without overflow.
        let split = |x: f64| {
            let e = exponent(x);
            (ldexp(x, -e), e)
        };
        let (m0, e0) = split(c[0]);
        let k = (1..=n)
            .filter(|&j| c[j] != 0.0)
            .map(|j| {
                let (_, ej) = split(c[j]);
                // ceil((ej − e0 + 1) / j): |a_j / a_n| < 2^{ej − e0 + 1}.
                (ej - e0 + 1).div_euclid(j as i32)
                    + i32::from((ej - e0 + 1).rem_euclid(j as i32) != 0)
            })
            .max()
            .unwrap_or(0);
        let mut m = DMatrix::<f64>::zeros(n, n);
        for j in 1..=n {
            if c[j] != 0.0 {
                let (mj, ej) = split(c[j]);
                m[(0, j - 1)] = -ldexp(mj / m0, ej - e0 - k * j as i32);
            }
        }
        for i in 1..n {
            m[(i, i - 1)] = 1.0;
        }
        let mut z = Vec::with_capacity(n);
        for t in eigenvalues(&m)? {
            let r = Complex::new(ldexp(t.re, k), ldexp(t.im, k));
            if !(r.re.is_finite() && r.im.is_finite()) {
                return Err(LtiError::OutOfRange(format!("a root of {self} overflows")));
            }
            z.push(r);
        }
        let mut polished = z.clone();
        for (i, zi) in z.iter().enumerate() {
            if zi.im < 0.0 {
                continue; // the conjugate of a root with a positive imaginary part
            }
            let guard = 0.5
                * z.iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, zj)| (zj - zi).norm())
                    .fold(f64::INFINITY, f64::min);
            let better = polish(c, *zi, guard);
            if zi.im == 0.0 || better.im > 0.0 {
                polished[i] = better;
                if zi.im > 0.0
                    && let Some(j) = (0..z.len()).find(|&j| z[j] == zi.conj())
                {
                    polished[j] = better.conj();
                }
            }
        }
        roots.extend(polished);
        Ok(roots)
    }
}

/// At most this many Newton steps polish each root from the companion matrix.
const POLISH_STEPS: usize = 10;

/// Newton's method `s ← s − p(s)/p'(s)` from an eigenvalue of the companion matrix,
/// on the coefficients `a` themselves: the companion eigenvalues are backward stable
/// for the *matrix*, i.e. for a normwise perturbation of the coefficients, and a few
/// Newton steps bring each root to where `|p(s)|` is at the rounding level of its own
/// evaluation, a componentwise backward error of a few `u` (what makes the roots of
/// `s³⁰ + 1` and of badly scaled polynomials accurate to their condition). For
/// `|s| > 1` the step is computed from the reversed polynomial `q(w) = wⁿ p(1/w)` at
/// `w = 1/s`, `p/p' = s q / (n q − w q')`, so no power of a large root overflows. A
/// step is taken only while it lowers the scaled residual and is shorter than `guard`
/// (half the distance to the nearest other root), so a root never wanders off to a
/// neighbour; at most [`POLISH_STEPS`] steps.
fn polish(a: &[f64], s0: Complex<f64>, guard: f64) -> Complex<f64> {
    let n = a.len() - 1;
    let zero = Complex::new(0.0, 0.0);
    // (the Newton step p/p', the residual |p| relative to Σ|a_j||s|^j)
    let step = |s: Complex<f64>| -> (Complex<f64>, f64) {
        let horner = |coefs: &mut dyn Iterator<Item = &f64>, x: Complex<f64>| {
            let (mut p, mut dp, mut bound) = (zero, zero, 0.0);
            let r = x.norm();
            for c in coefs {
                dp = dp * x + p;
                p = p * x + c;
                bound = bound * r + c.abs();
            }
            (p, dp, bound)
        };
        if s.norm() <= 1.0 {
            let (p, dp, bound) = horner(&mut a.iter(), s);
            (p / dp, p.norm() / bound)
        } else {
            let w = s.inv();
            let (q, dq, bound) = horner(&mut a.iter().rev(), w);
            (s * q / (q * n as f64 - w * dq), q.norm() / bound)
        }
    };
    let mut s = s0;
    let (mut delta, mut residual) = step(s);
    for _ in 0..POLISH_STEPS {
        // Comparisons false on NaN: a non-finite step or residual stops the polishing.
        let worth_a_step = residual > 2.0 * n as f64 * f64::EPSILON && delta.norm() < guard;
        if !worth_a_step {
            break;
        }
        let next = s - delta;
        let (dn, rn) = step(next);
        let improves = rn < residual;
        if !improves {
            break;
        }
        (s, delta, residual) = (next, dn, rn);
    }
    s
}

impl std::fmt::Display for Polynomial {
    /// `s^2 + 2 s + 200`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.degree();
        let mut first = true;
        for (i, c) in self.coefficients.iter().enumerate() {
            let power = n - i;
            if *c == 0.0 && n != 0 {
                continue;
            }
            let (sign, mag) = if *c < 0.0 { ("-", -c) } else { ("+", *c) };
            if first {
                if sign == "-" {
                    write!(f, "-")?;
                }
            } else {
                write!(f, " {sign} ")?;
            }
            first = false;
            let coef = if mag == 1.0 && power > 0 {
                String::new()
            } else {
                format!("{mag}")
            };
            match power {
                0 => write!(f, "{}", if coef.is_empty() { "1".into() } else { coef })?,
                1 => write!(f, "{coef}{}s", if coef.is_empty() { "" } else { " " })?,
                p => write!(f, "{coef}{}s^{p}", if coef.is_empty() { "" } else { " " })?,
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_and_evaluation() {
        let p = Polynomial::new(&[0.0, 1.0, 2.0, 200.0]);
        assert_eq!(p.coefficients(), &[1.0, 2.0, 200.0]);
        assert_eq!(p.degree(), 2);
        assert_eq!(p.eval_real(2.0), 208.0);
        let q = Polynomial::new(&[1.0, 100.0]);
        assert_eq!(p.mul(&q).coefficients(), &[1.0, 102.0, 400.0, 20000.0]);
        assert_eq!(p.add(&q).coefficients(), &[1.0, 3.0, 300.0]);
        assert_eq!(p.scale(0.0).coefficients(), &[0.0]);
        assert!(p.scale(0.0).is_zero());
        let z = p.eval(Complex::new(0.0, 10.0));
        assert_eq!(z, Complex::new(100.0, 20.0));
        assert_eq!(p.to_string(), "s^2 + 2 s + 200");
        assert_eq!(Polynomial::new(&[-1.0, 0.0, 0.5]).to_string(), "-s^2 + 0.5");
        assert_eq!(Polynomial::constant(0.0).to_string(), "0");
    }

    #[test]
    fn roots_round_trip() {
        // s^2 (s^2 + 2s + 200)(s + 3): roots 0, 0, −1 ± j√199, −3.
        let p = Polynomial::new(&[1.0, 2.0, 200.0])
            .mul(&Polynomial::new(&[1.0, 3.0]))
            .mul(&Polynomial::new(&[1.0, 0.0, 0.0]));
        let mut r = p.roots().unwrap();
        r.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        let w = 199f64.sqrt();
        let want = [
            Complex::new(-3.0, 0.0),
            Complex::new(-1.0, -w),
            Complex::new(-1.0, w),
            Complex::new(0.0, 0.0),
            Complex::new(0.0, 0.0),
        ];
        assert_eq!(r.len(), 5);
        for (a, b) in r.iter().zip(&want) {
            assert!((a - b).norm() < 1e-10, "{a} vs {b}");
        }
        let back = Polynomial::from_roots(&r);
        for (a, b) in back.coefficients().iter().zip(p.coefficients()) {
            assert!((a - b).abs() < 1e-9 * b.abs().max(1.0), "{back} vs {p}");
        }
        assert!(Polynomial::constant(4.0).roots().unwrap().is_empty());
    }

    /// `|p(r)| / Σ|a_j||r|^{n−j}` evaluated in f64 (its own error is at most `2n u`).
    fn residual(p: &Polynomial, r: Complex<f64>) -> f64 {
        let bound = p
            .coefficients()
            .iter()
            .fold(0.0, |acc, c| acc * r.norm() + c.abs());
        p.eval(r).norm() / bound
    }

    /// The even polynomials on which the unshifted companion QR never returned
    /// (issue 11): each returns its roots, `sⁿ = −c` on the circle of radius `c^{1/n}`.
    #[test]
    fn even_polynomials_return_their_roots() {
        for (coefs, radius) in [
            (vec![1.0, 0.0, 0.0, 0.0, 1.0], 1.0),
            (vec![2.0, 0.0, 0.0, 0.0, 2.0], 1.0),
            (vec![1.0, 0.0, 0.0, 0.0, 16.0], 2.0),
        ] {
            let p = Polynomial::new(&coefs);
            let r = p.roots().unwrap();
            assert_eq!(r.len(), 4);
            for z in &r {
                assert!((z.norm() - radius).abs() < 1e-15 * radius, "{p}: {z}");
                // The arguments are the odd multiples of π/4.
                let k = (z.arg() / std::f64::consts::FRAC_PI_4).round() as i64;
                assert!(
                    k % 2 != 0 && (z.arg() - k as f64 * std::f64::consts::FRAC_PI_4).abs() < 1e-15
                );
            }
        }
        for n in [6usize, 8, 10, 30] {
            for sign in [1.0, -1.0] {
                let mut c = vec![0.0; n + 1];
                c[0] = 1.0;
                c[n] = sign;
                let p = Polynomial::new(&c);
                let r = p.roots().unwrap();
                assert_eq!(r.len(), n);
                for z in &r {
                    assert!(
                        (z.powi(n as i32) + sign).norm() < 1e-13 * n as f64,
                        "{p}: {z}"
                    );
                }
            }
        }
        // s⁴ + s² + 1 = (s² + s + 1)(s² − s + 1): e^{±jπ/3}, e^{±j2π/3}.
        let r = Polynomial::new(&[1.0, 0.0, 1.0, 0.0, 1.0]).roots().unwrap();
        for z in &r {
            assert!(
                (z.norm() - 1.0).abs() < 1e-15 && (z.re.abs() - 0.5).abs() < 1e-15,
                "{z}"
            );
        }
    }

    /// Coefficients from 1 down to 1e-10: ∏(s + 10^{−k}), k = 0..4, each root to a
    /// relative 1e-12 (without balancing and polishing the smallest was off by 1e-6).
    #[test]
    fn graded_roots_are_accurate_relative_to_themselves() {
        let want: Vec<f64> = (0..5).map(|k| -(10f64.powi(-k))).collect();
        let p = Polynomial::from_roots(
            &want
                .iter()
                .map(|r| Complex::new(*r, 0.0))
                .collect::<Vec<_>>(),
        );
        let mut got: Vec<f64> = p.roots().unwrap().iter().map(|z| z.re).collect();
        got.sort_by(f64::total_cmp);
        let mut want = want;
        want.sort_by(f64::total_cmp);
        for (g, w) in got.iter().zip(&want) {
            assert!(((g - w) / w).abs() < 1e-12, "{g} vs {w}");
        }
    }

    #[test]
    fn refuses_non_finite_and_overflowing_coefficients() {
        assert_eq!(
            Polynomial::new(&[1.0, f64::NAN]).roots(),
            Err(LtiError::NotFinite)
        );
        assert!(matches!(
            Polynomial::new(&[1e-300, 1e300]).roots(),
            Err(LtiError::OutOfRange(_))
        ));
        assert!(matches!(
            Polynomial::new(&[1e-300, 1e300, 1.0]).roots(),
            Err(LtiError::OutOfRange(_))
        ));
        // Extreme but representable: 1e-300 s² + s + 1 has roots −1 and about −1e300.
        let r = Polynomial::new(&[1e-300, 1.0, 1.0]).roots().unwrap();
        assert!(
            r.iter().any(|z| (z.re + 1.0).abs() < 1e-15 && z.im == 0.0),
            "{r:?}"
        );
        assert!(
            r.iter().any(|z| (z.re / -1e300 - 1.0).abs() < 1e-15),
            "{r:?}"
        );
    }

    proptest::proptest! {
        /// For any conjugate-closed set of roots, the computed roots of the rounded
        /// product are as many, come in exact conjugate pairs, and are roots of it to
        /// the rounding of their own evaluation (componentwise backward error ≤ 4n u).
        #[test]
        fn computed_roots_are_roots(
            real in proptest::collection::vec(-50.0f64..50.0, 0..6),
            pairs in proptest::collection::vec((-50.0f64..50.0, 0.01f64..50.0), 0..6),
            lead in 0.01f64..100.0,
        ) {
            let mut want: Vec<Complex<f64>> = real.iter().map(|r| Complex::new(*r, 0.0)).collect();
            for (re, im) in &pairs {
                want.push(Complex::new(*re, *im));
                want.push(Complex::new(*re, -*im));
            }
            let p = Polynomial::from_roots(&want).scale(lead);
            let got = p.roots().unwrap();
            proptest::prop_assert_eq!(got.len(), p.degree());
            for z in &got {
                proptest::prop_assert!(z.im == 0.0 || got.contains(&z.conj()));
                let n = p.degree() as f64;
                proptest::prop_assert!(residual(&p, *z) <= 4.0 * n * f64::EPSILON, "{} at {}", p, z);
            }
        }
    }
}
