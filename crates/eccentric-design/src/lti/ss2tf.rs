//! State space to transfer function for one channel, through the controller-Hessenberg
//! form (replaces Faddeev–LeVerrier, whose power-sum recursion loses everything at
//! order 7: a frequency response off by 2 on a lightly damped system, by 6·10⁴ on a
//! biproper one).
//!
//! For `G(s) = c (sI − A)⁻¹ b + d`:
//!
//! 1. **Reduction.** A similarity `T` with `T b = β e₁` and `H = T A T⁻¹` upper
//!    Hessenberg, `c̃ = c T⁻¹`, built from stabilised elementary transformations
//!    (Gaussian elimination with partial pivoting, EISPACK's `elmhes`): each step swaps
//!    the largest entry into the pivot position and subtracts multiples `|m| ≤ 1` of
//!    it. Unlike Householder reflections, a column that already has one non-zero entry
//!    is left exactly as it is and small-integer models stay integer, so a controllable
//!    canonical form (already Hessenberg with `b = e₁`) and the two-mass plant of the
//!    AFC paper come back with their exact coefficients.
//! 2. **Polynomials without division.** With `q_k(s) = det(sI − H[k.., k..])` the
//!    characteristic polynomials of the trailing principal submatrices (`q_n = 1`),
//!    expanding along the first row (La Budde's method, run from the bottom):
//!
//!    ```text
//!    q_k = (s − h_kk) q_{k+1} − Σ_{j>k} h_kj (h_{k+1,k} ⋯ h_{j,j−1}) q_{j+1},
//!    ```
//!
//!    and the first column of `adj(sI − H)` is `x_j = (h_{1,0} ⋯ h_{j,j−1}) q_{j+1}`
//!    (check: `(sI − H) x = q_0 e₁`), so
//!
//!    ```text
//!    den = q_0 = det(sI − A),   num = β Σ_j c̃_j (h_{1,0} ⋯ h_{j,j−1}) q_{j+1} + d · den.
//!    ```
//!
//!    The numerator is formed directly, not as the difference `det(sI − A + bc) −
//!    det(sI − A)` of two monic polynomials (python-control / scipy's `ss2tf`), which
//!    cancels in exactly the cases where the numerator is small. A zero subdiagonal
//!    (an uncontrollable part) zeroes the products, so uncontrollable and unobservable
//!    modes stay in both polynomials as common factors.
//!
//! Measured against mpmath (`tests/golden/lti_golden.py`, `tests/lti_golden.rs`): at
//! order 7 (lightly damped with ζ = 0.01, biproper; modal, rotated, badly scaled and
//! wide-band realisations up to 10⁴ rad/s) the frequency response of the result
//! agrees with the state space's to 2.2e-12 relative in continuous time, where
//! Faddeev–LeVerrier was off by 0.5; sampled, to 1.2e-10 (Faddeev–LeVerrier: 3.6e-8)
//! wherever the z-domain polynomials can carry that accuracy at all. Sampled fast
//! (`h = 1 ms`, poles clustered at `z = 1`) they cannot: the *exact* coefficients,
//! rounded to doubles, already lose everything at a thousandth of the Nyquist
//! frequency, and the result stays within a few `u` times that condition number.
//! Prefer the state space (or second-order sections) for such filters.

use super::Polynomial;
use nalgebra::DMatrix;

/// `(num, den)` of `c (sI − A)⁻¹ b + d` in descending powers, `den` monic of degree `n`.
/// The matrices must be finite and of consistent sizes (checked by the callers).
pub(super) fn siso(a: &DMatrix<f64>, b: &[f64], c: &[f64], d: f64) -> (Polynomial, Polynomial) {
    let n = a.nrows();
    if n == 0 {
        return (Polynomial::constant(d), Polynomial::constant(1.0));
    }
    let mut h = a.clone();
    let mut b = b.to_vec();
    let mut c = c.to_vec();
    controller_hessenberg(&mut h, &mut b, &mut c);
    let beta = b[0];
    // q[k] in ascending powers (q[k][i] is the coefficient of s^i), degree n − k.
    let mut q: Vec<Vec<f64>> = vec![Vec::new(); n + 1];
    q[n] = vec![1.0];
    for k in (0..n).rev() {
        let mut acc = vec![0.0; n - k + 1];
        for (i, v) in q[k + 1].iter().enumerate() {
            acc[i + 1] += v;
            acc[i] -= h[(k, k)] * v;
        }
        let mut prod = 1.0;
        for j in k + 1..n {
            prod *= h[(j, j - 1)];
            let w = h[(k, j)] * prod;
            if w != 0.0 {
                for (i, v) in q[j + 1].iter().enumerate() {
                    acc[i] -= w * v;
                }
            }
        }
        q[k] = acc;
    }
    let mut num = vec![0.0; n + 1];
    let mut prod = beta;
    for j in 0..n {
        if j > 0 {
            prod *= h[(j, j - 1)];
        }
        let w = c[j] * prod;
        if w != 0.0 {
            for (i, v) in q[j + 1].iter().enumerate() {
                num[i] += w * v;
            }
        }
    }
    if d != 0.0 {
        for (i, v) in q[0].iter().enumerate() {
            num[i] += d * v;
        }
    }
    let descending = |v: &[f64]| Polynomial::new(&v.iter().rev().copied().collect::<Vec<_>>());
    (descending(&num), descending(&q[0]))
}

/// In place: `A ← T A T⁻¹` upper Hessenberg, `b ← T b = β e₁`, `c ← c T⁻¹`, by row
/// swaps and eliminations with partial pivoting (each applied as a similarity).
fn controller_hessenberg(a: &mut DMatrix<f64>, b: &mut [f64], c: &mut [f64]) {
    let n = a.nrows();
    let swap = |a: &mut DMatrix<f64>, b: &mut [f64], c: &mut [f64], i: usize, j: usize| {
        if i != j {
            a.swap_rows(i, j);
            a.swap_columns(i, j);
            b.swap(i, j);
            c.swap(i, j);
        }
    };
    // Row i −= m · row p, then column p += m · column i (the inverse from the right).
    let eliminate =
        |a: &mut DMatrix<f64>, b: &mut [f64], c: &mut [f64], p: usize, i: usize, m: f64| {
            for j in 0..n {
                let v = a[(p, j)];
                a[(i, j)] -= m * v;
            }
            b[i] -= m * b[p];
            for r in 0..n {
                let v = a[(r, i)];
                a[(r, p)] += m * v;
            }
            c[p] += m * c[i];
        };
    // The first entry of largest magnitude, if it is not zero.
    let pivot = |v: &mut dyn Iterator<Item = (usize, f64)>| {
        v.fold(None, |best: Option<(usize, f64)>, (i, x)| match best {
            Some((_, y)) if x.abs() <= y.abs() => best,
            _ if x == 0.0 => best,
            _ => Some((i, x)),
        })
    };
    // b → β e₁.
    if let Some((p, _)) = pivot(&mut b.iter().copied().enumerate()) {
        swap(a, b, c, 0, p);
        for i in 1..n {
            if b[i] != 0.0 {
                let m = b[i] / b[0];
                eliminate(a, b, c, 0, i, m);
                b[i] = 0.0;
            }
        }
    }
    // Column k below the subdiagonal → 0.
    for k in 0..n.saturating_sub(2) {
        let Some((p, _)) = pivot(&mut (k + 1..n).map(|i| (i, a[(i, k)]))) else {
            continue;
        };
        swap(a, b, c, k + 1, p);
        for i in k + 2..n {
            if a[(i, k)] != 0.0 {
                let m = a[(i, k)] / a[(k + 1, k)];
                eliminate(a, b, c, k + 1, i, m);
                a[(i, k)] = 0.0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Complex;

    /// `c (sI − A)⁻¹ b + d` by a direct solve.
    fn direct(a: &DMatrix<f64>, b: &[f64], c: &[f64], d: f64, s: Complex<f64>) -> Complex<f64> {
        let n = a.nrows();
        let m = DMatrix::<Complex<f64>>::identity(n, n) * s - a.map(|v| Complex::new(v, 0.0));
        let x = m
            .lu()
            .solve(&nalgebra::DVector::from_iterator(
                n,
                b.iter().map(|v| Complex::new(*v, 0.0)),
            ))
            .unwrap();
        x.iter().zip(c).map(|(x, c)| x * c).sum::<Complex<f64>>() + d
    }

    #[test]
    fn the_two_mass_plant_comes_back_exact() {
        // [x1, ẋ1, x2, ẋ2], m = 1, k = 100, c = 1; force on m2, output its acceleration.
        #[rustfmt::skip]
        let a = DMatrix::from_row_slice(4, 4, &[
            0.0, 1.0, 0.0, 0.0,
            -200.0, -2.0, 100.0, 1.0,
            0.0, 0.0, 0.0, 1.0,
            100.0, 1.0, -100.0, -1.0,
        ]);
        let (num, den) = siso(&a, &[0.0, 0.0, 0.0, 1.0], &[100.0, 1.0, -100.0, -1.0], 1.0);
        assert_eq!(num.coefficients(), &[1.0, 2.0, 200.0, 0.0, 0.0]);
        assert_eq!(den.coefficients(), &[1.0, 3.0, 301.0, 200.0, 10000.0]);
    }

    #[test]
    fn uncontrollable_and_unobservable_modes_stay_as_common_factors() {
        // diag(−1, −2, −3) with b = [1, 0, 1], c = [1, 1, 0]: only the mode −1 is both
        // reachable and observed; G = 1/(s + 1), kept over (s+1)(s+2)(s+3).
        let a = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![-1.0, -2.0, -3.0]));
        let (num, den) = siso(&a, &[1.0, 0.0, 1.0], &[1.0, 1.0, 0.0], 0.0);
        assert_eq!(den.coefficients(), &[1.0, 6.0, 11.0, 6.0]);
        assert_eq!(num.coefficients(), &[1.0, 5.0, 6.0]);
        // No input at all: the numerator is d · den.
        let (num, den) = siso(&a, &[0.0; 3], &[1.0, 1.0, 1.0], 2.0);
        assert_eq!(num, den.scale(2.0));
    }

    #[test]
    fn agrees_with_a_direct_solve_on_a_dense_system() {
        #[rustfmt::skip]
        let a = DMatrix::from_row_slice(5, 5, &[
            -1.0, 2.0, 0.5, 0.0, 1.0,
            -3.0, -0.2, 1.0, 2.0, 0.0,
            0.7, 0.0, -4.0, 1.5, -1.0,
            0.0, -2.5, 0.3, -0.1, 2.0,
            1.0, 0.0, 0.0, -3.0, -2.0,
        ]);
        let b = [0.3, -1.0, 0.0, 2.0, 0.5];
        let c = [1.0, 0.0, -0.7, 0.2, 1.1];
        for d in [0.0, 0.8] {
            let (num, den) = siso(&a, &b, &c, d);
            assert_eq!(den.degree(), 5);
            assert_eq!(den.leading(), 1.0);
            for w in [0.0, 0.1, 1.0, 3.0, 30.0] {
                let s = Complex::new(0.0, w);
                let want = direct(&a, &b, &c, d, s);
                let got = num.eval(s) / den.eval(s);
                assert!(
                    (got - want).norm() < 1e-13 * want.norm(),
                    "{w}: {got} vs {want}"
                );
            }
        }
    }

    proptest::proptest! {
        /// For any small dense system, the transfer function's response is the state
        /// space's, far from the poles (|s| = 10 beyond the spectral radius bound of
        /// a matrix with entries in [−1, 1] and n ≤ 6, where both are well conditioned).
        #[test]
        fn the_transfer_function_has_the_state_space_response(
            n in 1usize..7,
            entries in proptest::collection::vec(-1.0f64..1.0, 49 + 7 + 7),
            d in -2.0f64..2.0,
            w in 10.0f64..100.0,
        ) {
            let a = DMatrix::from_fn(n, n, |i, j| entries[i * 7 + j]);
            let b: Vec<f64> = entries[49..49 + n].to_vec();
            let c: Vec<f64> = entries[56..56 + n].to_vec();
            let (num, den) = siso(&a, &b, &c, d);
            proptest::prop_assert_eq!(den.degree(), n);
            let s = Complex::new(0.0, w);
            let want = direct(&a, &b, &c, d, s);
            let got = num.eval(s) / den.eval(s);
            let scale = want.norm().max(c.iter().map(|v| v.abs()).sum::<f64>() / w);
            proptest::prop_assert!((got - want).norm() <= 1e-12 * scale, "{} vs {}", got, want);
        }
    }
}
