//! Eigenvalues of small dense real matrices: the shifted QR algorithm with balancing,
//! exceptional shifts and an iteration cap.
//!
//! nalgebra's Schur decomposition has neither balancing nor exceptional shifts, and
//! without a cap (`complex_eigenvalues`) it never returns on companion matrices such as
//! that of `s⁴ + 1`, an orthogonal permutation-like matrix on which the standard
//! Francis double shift (both shifts at 0, the eigenvalues of its trailing 2×2 block)
//! makes no progress. The steps here are those of the textbook algorithm (Golub & Van
//! Loan, *Matrix Computations*, §7.5; the same structure as LAPACK's `dgebal` +
//! `dgehrd` + `dlahqr`):
//!
//! 1. **Scaling** by a power of two so that the largest entry is in `[½, 1)` (exact),
//!    so no shift polynomial overflows.
//! 2. **Balancing** (Parlett & Reinsch): a diagonal similarity by powers of two (exact)
//!    that makes each row and column of the off-diagonal part of comparable norm. The
//!    QR algorithm's backward error is of the order of `u‖A‖`; balancing makes `‖A‖`
//!    as small as the similarity class allows, which is what turns the eigenvalues of
//!    a badly scaled companion matrix (coefficients from 1 to 1e-13) from `1e-6`
//!    accurate into `1e-15` accurate.
//! 3. **Hessenberg reduction** by Householder reflections (nalgebra), skipped for a
//!    matrix that is already upper Hessenberg (a companion matrix).
//! 4. **Implicit double-shift QR** (Francis) on the active diagonal block, with the
//!    conservative deflation criterion of Ahues & Tisseur (LAPACK Working Note 122),
//!    the standard shifts (the eigenvalues of the trailing 2×2 block; a real pair is
//!    replaced by the one closer to the corner, taken twice), and an **exceptional
//!    shift** after every [`EXCEPTIONAL_SHIFT_EVERY`] iterations without a deflation
//!    (alternately built from the bottom and the top of the block, as `dlahqr` does),
//!    which breaks the symmetry that stalls the standard shift.
//! 5. **A cap**: at most `ITERATIONS_PER_ORDER · max(10, n)` iterations without a
//!    deflation (LAPACK's `30 · max(10, n)`), after which the computation fails with
//!    [`LtiError::NoConvergence`] instead of looping. No matrix in the golden tests
//!    needs more than a few per eigenvalue.
//!
//! Only the eigenvalues are computed, so each QR step updates only the active block.
//! A 2×2 block is split by the closed form with scaling; a complex pair comes out as
//! exact conjugates `re ± j im`, a real eigenvalue with a zero imaginary part.

use super::LtiError;
use nalgebra::{Complex, DMatrix};

/// Iterations allowed without a deflation are `ITERATIONS_PER_ORDER · max(10, n)`.
pub const ITERATIONS_PER_ORDER: usize = 30;

/// An exceptional shift replaces the standard one after this many iterations without
/// a deflation (and after every further multiple).
pub const EXCEPTIONAL_SHIFT_EVERY: usize = 10;

/// The eigenvalues of a square real matrix, in no particular order; complex ones in
/// conjugate pairs. Refuses a non-square or non-finite matrix, and fails with
/// [`LtiError::NoConvergence`] rather than iterating without end.
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, LtiError> {
    let n = m.nrows();
    if m.ncols() != n {
        return Err(LtiError::Dimensions(format!(
            "eigenvalues of a non-square {}×{} matrix",
            n,
            m.ncols()
        )));
    }
    if !m.iter().all(|v| v.is_finite()) {
        return Err(LtiError::NotFinite);
    }
    if n == 0 {
        return Ok(Vec::new());
    }
    let amax = m.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if amax == 0.0 {
        return Ok(vec![Complex::new(0.0, 0.0); n]);
    }
    // Step 1: 2^-e with the largest entry in [1/2, 1).
    let e = exponent(amax) + 1;
    let mut a = m.map(|v| ldexp(v, -e));
    balance(&mut a);
    let h = if is_hessenberg(&a) || n <= 2 {
        a
    } else {
        nalgebra::linalg::Hessenberg::new(a).unpack_h()
    };
    let values = hessenberg_qr(h)?;
    Ok(values
        .into_iter()
        .map(|z| Complex::new(ldexp(z.re, e), ldexp(z.im, e)))
        .collect())
}

/// `e` with `2^e ≤ |x| < 2^(e+1)` for a finite non-zero `x`.
pub(super) fn exponent(x: f64) -> i32 {
    let bits = x.abs().to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    if biased == 0 {
        // Subnormal: scale up first.
        exponent(x * 2f64.powi(64)) - 64
    } else {
        biased - 1023
    }
}

/// `x · 2^e` without overflowing the intermediate power of two.
pub(super) fn ldexp(x: f64, e: i32) -> f64 {
    let mut x = x;
    let mut e = e;
    while e > 1000 {
        x *= 2f64.powi(1000);
        e -= 1000;
    }
    while e < -1000 {
        x *= 2f64.powi(-1000);
        e += 1000;
    }
    x * 2f64.powi(e)
}

fn is_hessenberg(a: &DMatrix<f64>) -> bool {
    let n = a.nrows();
    (0..n).all(|j| (j + 2..n).all(|i| a[(i, j)] == 0.0))
}

/// Parlett–Reinsch balancing by powers of two, in place (an exact similarity). Rows
/// and columns whose off-diagonal part is zero are left alone (their eigenvalue is
/// isolated already). At most 100 sweeps; each scale factor stays within `2^±100`.
fn balance(a: &mut DMatrix<f64>) {
    const RADIX: f64 = 2.0;
    const LIMIT: f64 = 1.2676506002282294e30; // 2^100
    let n = a.nrows();
    for _sweep in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += a[(j, i)].abs();
                    r += a[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let g = r / RADIX;
            while c < g && f < LIMIT {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            let g = r * RADIX;
            while c >= g && f > 1.0 / LIMIT {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                converged = false;
                for j in 0..n {
                    a[(i, j)] /= f;
                    a[(j, i)] *= f;
                }
            }
        }
        if converged {
            return;
        }
    }
}

/// Whether the subdiagonal entry `h[k, k−1]` is negligible (Ahues & Tisseur's test).
fn negligible(h: &DMatrix<f64>, k: usize, lo: usize, hi: usize) -> bool {
    let ulp = f64::EPSILON;
    let small = f64::MIN_POSITIVE * ((hi - lo + 1) as f64 / ulp);
    let sub = h[(k, k - 1)].abs();
    if sub <= small {
        return true;
    }
    let mut tst = h[(k - 1, k - 1)].abs() + h[(k, k)].abs();
    if tst == 0.0 {
        if k >= lo + 2 {
            tst += h[(k - 1, k - 2)].abs();
        }
        if k < hi {
            tst += h[(k + 1, k)].abs();
        }
    }
    if sub > ulp * tst {
        return false;
    }
    // The refinement: compare with the 2×2 block's own scale, which keeps the
    // deflation from throwing away entries that matter for small eigenvalues.
    let ab = sub.max(h[(k - 1, k)].abs());
    let ba = sub.min(h[(k - 1, k)].abs());
    let diff = (h[(k - 1, k - 1)] - h[(k, k)]).abs();
    let aa = h[(k, k)].abs().max(diff);
    let bb = h[(k, k)].abs().min(diff);
    let s = aa + ab;
    ba * (ab / s) <= small.max(ulp * (bb * (aa / s)))
}

/// The eigenvalues of an upper Hessenberg matrix (entries below the subdiagonal are
/// ignored) by the implicit double-shift QR algorithm.
fn hessenberg_qr(mut h: DMatrix<f64>) -> Result<Vec<Complex<f64>>, LtiError> {
    let n = h.nrows();
    for j in 0..n {
        for i in j + 2..n {
            h[(i, j)] = 0.0;
        }
    }
    let cap = ITERATIONS_PER_ORDER * n.max(10);
    let mut out = Vec::with_capacity(n);
    // The active block is [lo, i]; everything below i is done.
    let mut hi = n;
    let mut its = 0usize;
    while hi > 0 {
        let i = hi - 1;
        let mut lo = i;
        while lo > 0 {
            if negligible(&h, lo, 0, i) {
                h[(lo, lo - 1)] = 0.0;
                break;
            }
            lo -= 1;
        }
        if lo == i {
            out.push(Complex::new(h[(i, i)], 0.0));
            hi -= 1;
            its = 0;
            continue;
        }
        if lo + 1 == i {
            let (a, b) = eig2(h[(lo, lo)], h[(lo, i)], h[(i, lo)], h[(i, i)]);
            out.push(a);
            out.push(b);
            hi -= 2;
            its = 0;
            continue;
        }
        if its >= cap {
            return Err(LtiError::NoConvergence {
                order: n,
                iterations: its,
            });
        }
        its += 1;
        let (sum, prod) = if its.is_multiple_of(EXCEPTIONAL_SHIFT_EVERY) {
            // Exceptional shifts: a complex pair of modulus about the size of the
            // subdiagonal, placed next to a diagonal entry of the block.
            let (s, corner) = if (its / EXCEPTIONAL_SHIFT_EVERY) % 2 == 1 {
                (h[(i, i - 1)].abs() + h[(i - 1, i - 2)].abs(), h[(i, i)])
            } else {
                (
                    h[(lo + 1, lo)].abs() + h[(lo + 2, lo + 1)].abs(),
                    h[(lo, lo)],
                )
            };
            let h11 = 0.75 * s + corner;
            let h12 = -0.4375 * s;
            // The shift pair is the eigenvalues of [[h11, h12], [s, h11]].
            (2.0 * h11, h11 * h11 - h12 * s)
        } else {
            let (a, b) = eig2(h[(i - 1, i - 1)], h[(i - 1, i)], h[(i, i - 1)], h[(i, i)]);
            if a.im == 0.0 {
                // Two real shifts: the one closer to the corner, twice.
                let corner = h[(i, i)];
                let r = if (a.re - corner).abs() <= (b.re - corner).abs() {
                    a.re
                } else {
                    b.re
                };
                (2.0 * r, r * r)
            } else {
                (2.0 * a.re, a.re * a.re + a.im * a.im)
            }
        };
        francis_step(&mut h, lo, i, sum, prod);
    }
    Ok(out)
}

/// `H ← Pᵀ H P` on the block `[lo, hi]` for the double shift whose sum is `sum` and
/// product `prod`: the bulge made by the first column of `(H − σ₁I)(H − σ₂I)` is
/// chased down the block with 3×3 Householder reflections and a final 2×2 one.
fn francis_step(h: &mut DMatrix<f64>, lo: usize, hi: usize, sum: f64, prod: f64) {
    let (h00, h01, h10, h11, h21) = (
        h[(lo, lo)],
        h[(lo, lo + 1)],
        h[(lo + 1, lo)],
        h[(lo + 1, lo + 1)],
        h[(lo + 2, lo + 1)],
    );
    // The first column of the shift polynomial, scaled against under/overflow.
    let scale = h10.abs() + (h00 - sum / 2.0).abs() + h21.abs();
    let scale = if scale == 0.0 { 1.0 } else { scale };
    let h10s = h10 / scale;
    let mut x = h10s * h01 + h00 * (h00 / scale) - sum * (h00 / scale) + prod / scale;
    let mut y = h10s * (h00 + h11 - sum);
    let mut z = h10s * h21;
    for k in lo..=hi - 2 {
        let (tau, v1, v2, beta) = householder3(x, y, z);
        if tau != 0.0 {
            if k > lo {
                h[(k, k - 1)] = beta;
                h[(k + 1, k - 1)] = 0.0;
                h[(k + 2, k - 1)] = 0.0;
            }
            let first_col = if k > lo { k } else { lo };
            for j in first_col..=hi {
                let s = h[(k, j)] + v1 * h[(k + 1, j)] + v2 * h[(k + 2, j)];
                h[(k, j)] -= tau * s;
                h[(k + 1, j)] -= tau * s * v1;
                h[(k + 2, j)] -= tau * s * v2;
            }
            for r in lo..=(k + 3).min(hi) {
                let s = h[(r, k)] + v1 * h[(r, k + 1)] + v2 * h[(r, k + 2)];
                h[(r, k)] -= tau * s;
                h[(r, k + 1)] -= tau * s * v1;
                h[(r, k + 2)] -= tau * s * v2;
            }
        }
        x = h[(k + 1, k)];
        y = h[(k + 2, k)];
        if k + 3 <= hi {
            z = h[(k + 3, k)];
        }
    }
    // The last reflection acts on rows hi − 1 and hi only.
    let k = hi - 1;
    let (tau, v1, beta) = householder2(x, y);
    if tau != 0.0 {
        h[(k, k - 1)] = beta;
        h[(k + 1, k - 1)] = 0.0;
        for j in k..=hi {
            let s = h[(k, j)] + v1 * h[(k + 1, j)];
            h[(k, j)] -= tau * s;
            h[(k + 1, j)] -= tau * s * v1;
        }
        for r in lo..=hi {
            let s = h[(r, k)] + v1 * h[(r, k + 1)];
            h[(r, k)] -= tau * s;
            h[(r, k + 1)] -= tau * s * v1;
        }
    }
}

/// `I − τ [1, v1, v2]ᵀ [1, v1, v2]` maps `[x, y, z]` to `[β, 0, 0]`; `τ = 0` when
/// `y = z = 0` (nothing to do).
fn householder3(x: f64, y: f64, z: f64) -> (f64, f64, f64, f64) {
    let scale = x.abs().max(y.abs()).max(z.abs());
    if y == 0.0 && z == 0.0 || scale == 0.0 {
        return (0.0, 0.0, 0.0, x);
    }
    let (xs, ys, zs) = (x / scale, y / scale, z / scale);
    let norm = (xs * xs + ys * ys + zs * zs).sqrt();
    let beta = -norm.copysign(xs);
    let tau = (beta - xs) / beta;
    let d = xs - beta;
    (tau, ys / d, zs / d, beta * scale)
}

/// The two-component version of [`householder3`].
fn householder2(x: f64, y: f64) -> (f64, f64, f64) {
    let scale = x.abs().max(y.abs());
    if y == 0.0 || scale == 0.0 {
        return (0.0, 0.0, x);
    }
    let (xs, ys) = (x / scale, y / scale);
    let norm = xs.hypot(ys);
    let beta = -norm.copysign(xs);
    let tau = (beta - xs) / beta;
    (tau, ys / (xs - beta), beta * scale)
}

/// The eigenvalues of `[[a, b], [c, d]]`: `λ = d + p ± √(p² + bc)`, `p = (a − d)/2`,
/// with the discriminant scaled, the larger real root taken without cancellation and
/// the other from the product; a complex pair as `(a + d)/2 ± j √−(p² + bc)`.
pub(super) fn eig2(a: f64, b: f64, c: f64, d: f64) -> (Complex<f64>, Complex<f64>) {
    if c == 0.0 || b == 0.0 {
        return (Complex::new(a, 0.0), Complex::new(d, 0.0));
    }
    let p = 0.5 * (a - d);
    let bcmax = b.abs().max(c.abs());
    let bcmis = b.abs().min(c.abs()) * b.signum() * c.signum();
    let scale = p.abs().max(bcmax);
    let disc = (p / scale) * p + (bcmax / scale) * bcmis;
    if disc >= 0.0 {
        let z = p + (scale.sqrt() * disc.sqrt()).copysign(p);
        let l1 = d + z;
        let l2 = if z == 0.0 { d } else { d - (bcmax / z) * bcmis };
        (Complex::new(l1, 0.0), Complex::new(l2, 0.0))
    } else {
        let re = 0.5 * (a + d);
        let im = scale.sqrt() * (-disc).sqrt();
        (Complex::new(re, im), Complex::new(re, -im))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted(mut v: Vec<Complex<f64>>) -> Vec<Complex<f64>> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    /// Compares unordered eigenvalue lists by greedy nearest matching.
    fn assert_close(got: &[Complex<f64>], want: &[Complex<f64>], tol: f64) {
        assert_eq!(got.len(), want.len());
        let mut used = vec![false; got.len()];
        for w in want {
            let (k, dist) = got
                .iter()
                .enumerate()
                .filter(|(k, _)| !used[*k])
                .map(|(k, g)| (k, (g - w).norm()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            used[k] = true;
            assert!(
                dist <= tol * w.norm().max(1.0),
                "{w}: off by {dist:e} in {got:?}"
            );
        }
    }

    #[test]
    fn two_by_two_blocks_by_hand() {
        // [[0, −1e6], [1, 0]]: ±1000j exactly on the axis.
        let (a, b) = eig2(0.0, -1e6, 1.0, 0.0);
        assert_eq!(
            (a, b),
            (Complex::new(0.0, 1000.0), Complex::new(0.0, -1000.0))
        );
        // [[4, 1], [2, 3]]: 5 and 2.
        let v = sorted(vec![eig2(4.0, 1.0, 2.0, 3.0).0, eig2(4.0, 1.0, 2.0, 3.0).1]);
        assert_close(&v, &[Complex::new(2.0, 0.0), Complex::new(5.0, 0.0)], 1e-15);
        // Widely separated real roots of s² + 1e8 s + 1: −1e8 and −1e-8, each to full
        // relative precision (the small one from the product, not a difference).
        let (a, b) = eig2(-1e8, -1.0, 1.0, 0.0);
        let (big, small) = if a.re.abs() > b.re.abs() {
            (a, b)
        } else {
            (b, a)
        };
        assert!((big.re + 1e8).abs() < 1e-7);
        assert!((small.re + 1e-8).abs() < 1e-23, "{small}");
    }

    /// The matrices on which nalgebra's Schur iteration never converges: companion
    /// matrices of `sⁿ + 1` (roots `e^{jπ(2k+1)/n}`) and the nilpotent `1/s³` form.
    #[test]
    fn companion_matrices_of_even_polynomials_converge() {
        for n in [4usize, 6, 8, 10, 30] {
            let mut m = DMatrix::zeros(n, n);
            m[(0, n - 1)] = -1.0;
            for i in 1..n {
                m[(i, i - 1)] = 1.0;
            }
            let got = eigenvalues(&m).unwrap();
            let want: Vec<Complex<f64>> = (0..n)
                .map(|k| {
                    Complex::from_polar(1.0, std::f64::consts::PI * (2 * k + 1) as f64 / n as f64)
                })
                .collect();
            assert_close(&got, &want, 1e-13);
        }
        let mut nil = DMatrix::zeros(3, 3);
        nil[(1, 0)] = 1.0;
        nil[(2, 1)] = 1.0;
        assert_eq!(eigenvalues(&nil).unwrap(), vec![Complex::new(0.0, 0.0); 3]);
    }

    #[test]
    fn a_general_matrix_against_its_characteristic_roots() {
        // T diag-block(−1 ± 2j, 3, −0.5) T⁻¹ with a non-orthogonal T.
        let d = DMatrix::from_row_slice(
            4,
            4,
            &[
                -1.0, 2.0, 0.0, 0.0, -2.0, -1.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0, -0.5,
            ],
        );
        let t = DMatrix::from_row_slice(
            4,
            4,
            &[
                1.0, 2.0, 0.0, 1.0, 0.0, 1.0, 3.0, 0.0, 1.0, 0.0, 1.0, 2.0, 2.0, 1.0, 0.0, 1.0,
            ],
        );
        let m = &t * d * t.clone().try_inverse().unwrap();
        let want = [
            Complex::new(-1.0, 2.0),
            Complex::new(-1.0, -2.0),
            Complex::new(3.0, 0.0),
            Complex::new(-0.5, 0.0),
        ];
        assert_close(&eigenvalues(&m).unwrap(), &want, 1e-12);
    }

    #[test]
    fn refuses_what_it_cannot_do_and_handles_trivial_sizes() {
        assert!(matches!(
            eigenvalues(&DMatrix::zeros(2, 3)),
            Err(LtiError::Dimensions(_))
        ));
        let mut m = DMatrix::zeros(2, 2);
        m[(0, 1)] = f64::NAN;
        assert_eq!(eigenvalues(&m), Err(LtiError::NotFinite));
        assert!(eigenvalues(&DMatrix::zeros(0, 0)).unwrap().is_empty());
        assert_eq!(
            eigenvalues(&DMatrix::from_element(1, 1, -3.0)).unwrap(),
            vec![Complex::new(-3.0, 0.0)]
        );
        assert_eq!(
            eigenvalues(&DMatrix::zeros(3, 3)).unwrap(),
            vec![Complex::new(0.0, 0.0); 3]
        );
    }

    #[test]
    fn exponent_and_ldexp_are_exact() {
        for x in [1.0, 0.75, 3.0, 1e-310, 1e300, f64::MIN_POSITIVE] {
            let e = exponent(x);
            let m = ldexp(x, -e);
            assert!((1.0..2.0).contains(&m), "{x}: {m}");
            assert_eq!(ldexp(m, e), x);
        }
    }
}
