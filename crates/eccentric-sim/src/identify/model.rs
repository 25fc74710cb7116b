//! The model, its least-squares fit (nalgebra) and the confidence intervals.
//!
//! ```text
//! y_i = o + c·s_i + b₊·v_i·[s_i > 0] + b₋·v_i·[s_i < 0] + J·a_i + Σ_k (α_k cos k x_i + β_k sin k x_i) + e_i
//! ```
//!
//! `y` is the torque column (times the torque constant), `s_i = ±1` the direction of
//! motion, `v` the velocity, `a` its derivative, `x` the angle. `α_k cos kx + β_k sin kx
//! = A_k cos(kx + φ_k)` with `A_k = √(α_k² + β_k²)`, `φ_k = atan2(−β_k, α_k)`.
//!
//! Columns that the log cannot separate from the ones before them (in the order above)
//! are left out and reported as `None`: the Coulomb term when the shaft turns one way
//! only (it is then part of the offset), the viscous terms at a speed that never
//! changes, `J` when the acceleration is zero. A harmonic that cannot be separated
//! is an error (too many orders for the data). The test is the Schur complement of the
//! column in the scaled normal matrix, `d_j / A_jj < 10⁻⁸`.
//!
//! ## Intervals: batch means
//!
//! The residual of a drive log is correlated (the loop, the current ripple, unmodelled
//! dynamics), so the textbook `σ²(XᵀX)⁻¹` is too narrow. The covariance is the sandwich
//! `A⁻¹ S A⁻¹`, `A = XᵀX`, with the long-run variance of the score `S` estimated by
//! batch means over `M` consecutive blocks of equal length (20 ≤ M ≤ 40):
//!
//! ```text
//! g_m = X_mᵀ(y_m − X_m β̂),   S = M/(M−1) Σ_m (g_m − ḡ)(g_m − ḡ)ᵀ
//! ```
//!
//! which holds for any residual correlation shorter than a block (a block is a twentieth
//! to a fortieth of the log). With `M` blocks the estimate has `ν = M − 1` degrees of
//! freedom, so intervals use Student's `t_ν`.
//!
//! The test of an order is its amplitude against its noise floor,
//! `F = A²/(2σ̂²)` with `σ̂² = (V_αα + V_ββ)/2` the mean variance of its two
//! coefficients, against `F(2, ν)` (exact when the coefficients' noise is isotropic, as
//! at steady speed; conservative in its degrees of freedom). Hotelling's `T² = γᵀV⁻¹γ`
//! with the full 2×2 covariance was tried first and rejected: from 20–40 blocks the 2×2
//! estimate is now and then nearly singular, and `T²` then called an order significant
//! (p = 8·10⁻⁸) whose amplitude was 1.7 standard errors from zero (order 30 of the ODRI
//! speed log). Amplitude and phase intervals are the delta
//! method's, `A ± t·se(A)`, `φ ± t·se(φ)`: accurate when the amplitude is several
//! standard errors (below that the amplitude interval is too optimistic near zero, and
//! the phase is undetermined).

use super::moments::{Moments, NUISANCE};
use nalgebra::{DMatrix, DVector};

/// Names of the nuisance parameters, in the order of the model's columns.
pub const NUISANCE_NAMES: [&str; NUISANCE] = [
    "offset",
    "coulomb",
    "viscous_positive",
    "viscous_negative",
    "inertia",
];

/// A scalar estimate with its standard error and confidence interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its standard error.
    pub se: f64,
    /// The confidence interval.
    pub ci: [f64; 2],
}

/// One identified order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    /// Cycles per revolution.
    pub order: u32,
    /// `A_k` (unit of the torque).
    pub amplitude: f64,
    /// `φ_k` (rad) in `(−π, π]`.
    pub phase: f64,
    /// Confidence interval of the amplitude.
    pub amplitude_ci: [f64; 2],
    /// Confidence interval of the phase (may extend past ±π).
    pub phase_ci: [f64; 2],
    /// Standard error of the amplitude.
    pub amplitude_se: f64,
    /// Standard error of the phase (rad).
    pub phase_se: f64,
    /// `α_k`, the cosine coefficient.
    pub cos: f64,
    /// `β_k`, the sine coefficient.
    pub sin: f64,
    /// p-value of `A_k = 0` (the amplitude against its noise floor, `F(2, ν)`).
    pub p_value: f64,
    /// The amplitude this order would need to be detected by the selection rule at its
    /// standard error (the noise floor of the order spectrum).
    pub floor: f64,
}

impl Harmonic {
    /// `A_k cos(k x + φ_k)`.
    pub fn value(&self, x: f64) -> f64 {
        self.amplitude * (f64::from(self.order) * x + self.phase).cos()
    }
}

/// The fitted model.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// Orders in the sequence they were given.
    pub harmonics: Vec<Harmonic>,
    /// Offset, Coulomb, viscous (+, −), inertia; `None` where the log does not determine
    /// them (or, for the inertia, where it was given).
    pub nuisance: [Option<Estimate>; NUISANCE],
    /// Root mean square of the residual.
    pub residual_rms: f64,
    /// Rows fitted.
    pub samples: u64,
    /// Blocks of the batch-means covariance.
    pub blocks: usize,
    /// Degrees of freedom of the covariance (`blocks − 1`).
    pub dof: usize,
    /// Two-sided confidence level of the intervals.
    pub confidence: f64,
}

impl Fit {
    /// The position-periodic part `d(x) = Σ A_k cos(k x + φ_k)`.
    pub fn disturbance(&self, x: f64) -> f64 {
        self.harmonics.iter().map(|h| h.value(x)).sum()
    }

    /// The nuisance part of the model at a row (direction `s`, velocity, acceleration).
    pub fn nuisance_value(&self, z: &[f64; NUISANCE]) -> f64 {
        self.nuisance
            .iter()
            .zip(z)
            .map(|(e, z)| e.map_or(0.0, |e| e.value * z))
            .sum()
    }
}

/// Why a fit failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// An order cannot be told apart from the others with this log.
    #[error(
        "too many orders for the data: order {order} cannot be separated from the other columns \
         (the log has {angles} distinct angle bins and {rows} rows; ask for fewer or lower orders)"
    )]
    TooManyOrders {
        /// The order.
        order: u32,
        /// Occupied angle bins.
        angles: usize,
        /// Rows.
        rows: u64,
    },
    /// Fewer blocks than the covariance needs.
    #[error(
        "too few rows for the interval estimate: {rows} rows give {blocks} blocks, at least {needed} are needed"
    )]
    TooFewBlocks {
        /// Rows.
        rows: u64,
        /// Blocks formed.
        blocks: usize,
        /// Blocks needed.
        needed: usize,
    },
}

/// A column of the model: a nuisance term or the cosine/sine of an order.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Column {
    Nuisance(usize),
    Cos(u32),
    Sin(u32),
}

fn cross(m: &Moments, a: Column, b: Column) -> f64 {
    use Column::*;
    let s = &m.spectra;
    let n = |k: i64| s.count(k);
    match (a, b) {
        (Nuisance(i), Nuisance(j)) => m.exact.zz(i, j),
        (Nuisance(i), Cos(k)) | (Cos(k), Nuisance(i)) => s.z[i][k as usize].re,
        (Nuisance(i), Sin(k)) | (Sin(k), Nuisance(i)) => s.z[i][k as usize].im,
        (Cos(j), Cos(k)) => {
            let (j, k) = (i64::from(j), i64::from(k));
            0.5 * (n(j - k).re + n(j + k).re)
        }
        (Sin(j), Sin(k)) => {
            let (j, k) = (i64::from(j), i64::from(k));
            0.5 * (n(j - k).re - n(j + k).re)
        }
        (Cos(j), Sin(k)) | (Sin(k), Cos(j)) => {
            // cos(jx) sin(kx) = ½[sin((k+j)x) + sin((k−j)x)]
            let (j, k) = (i64::from(j), i64::from(k));
            0.5 * (n(k + j).im + n(k - j).im)
        }
    }
}

fn with_y(m: &Moments, a: Column) -> f64 {
    match a {
        Column::Nuisance(i) => m.exact.zy[i],
        Column::Cos(k) => m.spectra.y[k as usize].re,
        Column::Sin(k) => m.spectra.y[k as usize].im,
    }
}

fn normal_equations(m: &Moments, cols: &[Column]) -> (DMatrix<f64>, DVector<f64>) {
    let p = cols.len();
    let a = DMatrix::from_fn(p, p, |i, j| cross(m, cols[i], cols[j]));
    let b = DVector::from_fn(p, |i, _| with_y(m, cols[i]));
    (a, b)
}

/// Keeps the columns, in order, whose Schur complement in the scaled normal matrix
/// exceeds `tol`; returns the kept indices and the first dropped harmonic, if any.
fn independent(a: &DMatrix<f64>, cols: &[Column], tol: f64) -> (Vec<usize>, Option<u32>) {
    let mut kept: Vec<usize> = Vec::new();
    // Rows of the Cholesky factor of the kept, scaled columns.
    let mut l: Vec<Vec<f64>> = Vec::new();
    let scale: Vec<f64> = (0..cols.len())
        .map(|i| {
            let d = a[(i, i)];
            if d > 0.0 { 1.0 / d.sqrt() } else { 0.0 }
        })
        .collect();
    for j in 0..cols.len() {
        if scale[j] == 0.0 {
            if let Column::Cos(k) | Column::Sin(k) = cols[j] {
                return (kept, Some(k));
            }
            continue;
        }
        let mut w = Vec::with_capacity(kept.len());
        for (r, &i) in kept.iter().enumerate() {
            let mut v = a[(i, j)] * scale[i] * scale[j];
            for c in 0..r {
                v -= l[r][c] * w[c];
            }
            w.push(v / l[r][r]);
        }
        let d = 1.0 - w.iter().map(|x| x * x).sum::<f64>();
        if d > tol {
            w.push(d.sqrt());
            l.push(w);
            kept.push(j);
        } else if let Column::Cos(k) | Column::Sin(k) = cols[j] {
            return (kept, Some(k));
        }
    }
    (kept, None)
}

/// `P(|T| ≤ t)` for Student's t with `nu ≥ 1` degrees of freedom (Abramowitz & Stegun
/// 26.7.3–26.7.4, the finite series for integer `ν`).
pub fn student_t_central(t: f64, nu: usize) -> f64 {
    let theta = (t.abs() / (nu as f64).sqrt()).atan();
    let (s, c) = theta.sin_cos();
    let c2 = c * c;
    if nu % 2 == 1 {
        let mut sum = 0.0;
        if nu > 1 {
            let mut term = c;
            sum = term;
            let mut k = 1;
            while 2 * k + 1 < nu {
                term *= c2 * (2 * k) as f64 / (2 * k + 1) as f64;
                sum += term;
                k += 1;
            }
        }
        std::f64::consts::FRAC_2_PI * (theta + s * sum)
    } else {
        let mut term = 1.0;
        let mut sum = 1.0;
        let mut k = 1;
        while 2 * k < nu {
            term *= c2 * (2 * k - 1) as f64 / (2 * k) as f64;
            sum += term;
            k += 1;
        }
        s * sum
    }
}

/// The two-sided quantile `t` with `P(|T| ≤ t) = level`, by bisection.
pub fn student_t_quantile(level: f64, nu: usize) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    while student_t_central(hi, nu) < level {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if student_t_central(mid, nu) < level {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-13 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// `P(F > f)` for the `F(2, m)` distribution: `(1 + 2f/m)^{−m/2}`.
pub fn f2_survival(f: f64, m: f64) -> f64 {
    if f <= 0.0 {
        1.0
    } else {
        (1.0 + 2.0 * f / m).powf(-m / 2.0)
    }
}

/// The `F(2, m)` value exceeded with probability `p`.
pub fn f2_quantile_upper(p: f64, m: f64) -> f64 {
    (p.powf(-2.0 / m) - 1.0) * m / 2.0
}

/// What the fit is asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct FitRequest<'a> {
    /// The orders to fit.
    pub orders: &'a [u32],
    /// Which nuisance columns are candidates.
    pub nuisance: [bool; NUISANCE],
    /// Two-sided confidence level, for example 0.95.
    pub confidence: f64,
    /// Per-order significance used for the noise floor (the selection rule's level).
    pub floor_level: f64,
    /// Occupied fine angle bins (for the error message).
    pub angles: usize,
}

/// Fits the model to the whole log's `total` moments with the batch-means covariance
/// from `blocks`.
pub fn fit(total: &Moments, blocks: &[Moments], req: &FitRequest<'_>) -> Result<Fit, FitError> {
    let rows = total.exact.n as u64;
    if blocks.len() < super::moments::MIN_BLOCKS {
        return Err(FitError::TooFewBlocks {
            rows,
            blocks: blocks.len(),
            needed: super::moments::MIN_BLOCKS,
        });
    }
    let mut cols: Vec<Column> = (0..NUISANCE)
        .filter(|&i| req.nuisance[i])
        .map(Column::Nuisance)
        .collect();
    for &k in req.orders {
        cols.push(Column::Cos(k));
        cols.push(Column::Sin(k));
    }
    let (a_all, _) = normal_equations(total, &cols);
    let (kept, dropped) = independent(&a_all, &cols, 1e-8);
    if let Some(order) = dropped {
        return Err(FitError::TooManyOrders {
            order,
            angles: req.angles,
            rows,
        });
    }
    let cols: Vec<Column> = kept.iter().map(|&i| cols[i]).collect();
    let p = cols.len();
    let (a, b) = normal_equations(total, &cols);
    // Scaled for conditioning: Â = D A D, D = diag(A)^{-1/2}.
    let d = DVector::from_fn(p, |i, _| 1.0 / a[(i, i)].sqrt());
    let a_hat = DMatrix::from_fn(p, p, |i, j| a[(i, j)] * d[i] * d[j]);
    // The kept columns are independent by construction (their Schur complements
    // exceed 10⁻⁸), so this succeeds; a failure is reported, not a panic.
    let Some(chol) = a_hat.clone().cholesky() else {
        return Err(FitError::TooManyOrders {
            order: req.orders.iter().copied().max().unwrap_or(0),
            angles: req.angles,
            rows,
        });
    };
    let b_hat = b.component_mul(&d);
    let beta = chol.solve(&b_hat).component_mul(&d);
    let rss = (total.exact.yy - beta.dot(&b)).max(0.0);
    let residual_rms = (rss / total.exact.n).sqrt();
    // Batch means of the scores.
    let scores: Vec<DVector<f64>> = blocks
        .iter()
        .map(|m| {
            let (am, bm) = normal_equations(m, &cols);
            bm - am * &beta
        })
        .collect();
    let mcount = scores.len() as f64;
    let mean = scores.iter().fold(DVector::zeros(p), |acc, g| acc + g) / mcount;
    let a_inv_hat = chol.inverse();
    let a_inv = DMatrix::from_fn(p, p, |i, j| a_inv_hat[(i, j)] * d[i] * d[j]);
    // c_m = A⁻¹(g_m − ḡ): the covariance is M/(M−1) Σ c_m c_mᵀ.
    let c: Vec<DVector<f64>> = scores.iter().map(|g| &a_inv * (g - &mean)).collect();
    let factor = mcount / (mcount - 1.0);
    let cov = |i: usize, j: usize| factor * c.iter().map(|v| v[i] * v[j]).sum::<f64>();
    let nu = scores.len() - 1;
    let t = student_t_quantile(req.confidence, nu);
    let mut nuisance = [None; NUISANCE];
    for (idx, col) in cols.iter().enumerate() {
        if let Column::Nuisance(i) = col {
            let se = cov(idx, idx).sqrt();
            let value = beta[idx];
            nuisance[*i] = Some(Estimate {
                value,
                se,
                ci: [value - t * se, value + t * se],
            });
        }
    }
    let fcrit = f2_quantile_upper(req.floor_level, nu as f64);
    let mut harmonics = Vec::with_capacity(req.orders.len());
    for &k in req.orders {
        let ic = cols.iter().position(|c| *c == Column::Cos(k)).unwrap_or(0);
        let is = ic + 1;
        let (alpha, beta_k) = (beta[ic], beta[is]);
        let (vaa, vab, vbb) = (cov(ic, ic), cov(ic, is), cov(is, is));
        let amp = alpha.hypot(beta_k);
        let phase = (-beta_k).atan2(alpha);
        let (ga, gb) = (alpha / amp, beta_k / amp);
        let var_amp = ga * ga * vaa + 2.0 * ga * gb * vab + gb * gb * vbb;
        let (ha, hb) = (beta_k / (amp * amp), -alpha / (amp * amp));
        let var_phase = ha * ha * vaa + 2.0 * ha * hb * vab + hb * hb * vbb;
        let (se_a, se_p) = (var_amp.max(0.0).sqrt(), var_phase.max(0.0).sqrt());
        // The amplitude against its noise floor: F = A²/(2σ̂²), σ̂² the mean variance of
        // the two coefficients, against F(2, ν) (see the module docs for why not
        // Hotelling's T² with the full 2×2 covariance).
        let mean_var = (vaa + vbb) / 2.0;
        let nuf = nu as f64;
        let f = if mean_var > 0.0 {
            amp * amp / (2.0 * mean_var)
        } else {
            f64::INFINITY
        };
        let p_value = f2_survival(f, nuf);
        let floor = (mean_var * 2.0 * fcrit).sqrt();
        harmonics.push(Harmonic {
            order: k,
            amplitude: amp,
            phase,
            amplitude_ci: [amp - t * se_a, amp + t * se_a],
            phase_ci: [phase - t * se_p, phase + t * se_p],
            amplitude_se: se_a,
            phase_se: se_p,
            cos: alpha,
            sin: beta_k,
            p_value,
            floor,
        });
    }
    Ok(Fit {
        harmonics,
        nuisance,
        residual_rms,
        samples: rows,
        blocks: scores.len(),
        dof: nu,
        confidence: req.confidence,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn student_t_matches_tables() {
        // Two-sided 95 % points (any statistics table).
        for (nu, t) in [
            (1, 12.706204736),
            (2, 4.302652730),
            (10, 2.228138852),
            (19, 2.093024054),
            (30, 2.042272456),
            (39, 2.022690901),
        ] {
            let q = student_t_quantile(0.95, nu);
            assert!((q - t).abs() < 1e-8 * t, "nu={nu}: {q} vs {t}");
        }
        // ν → ∞ approaches the normal: 1.959964 at ν = 100 000 within 1e-4.
        assert!((student_t_quantile(0.95, 100_000) - 1.959964).abs() < 1e-4);
    }

    #[test]
    fn f2_quantile_inverts_survival() {
        for m in [5.0, 18.0, 38.0] {
            for p in [0.5, 0.05, 1e-4] {
                let f = f2_quantile_upper(p, m);
                assert!((f2_survival(f, m) - p).abs() < 1e-12 * p.max(1e-3));
            }
        }
    }
}
