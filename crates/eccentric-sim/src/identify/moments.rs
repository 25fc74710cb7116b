//! Sufficient statistics of the harmonic regression, gathered in one pass over the log.
//!
//! The model's regressors are the nuisance columns `z` (offset, Coulomb, viscous per
//! direction, acceleration) and `cos(kx)`, `sin(kx)` for `k = 1 … K`. The normal
//! equations need `ZᵀZ`, `Zᵀy`, `yᵀy` (kept exactly, per row), and the cross products
//! with the harmonics, which are all low-order Fourier sums over the rows:
//!
//! ```text
//! Σ_i q_i e^{i k x_i},   q ∈ {1, y, z_1 … z_5},   k = 0 … K (2K for q = 1)
//! ```
//!
//! (`cos_j cos_k = ½[cos((j−k)x) + cos((j+k)x)]` and so on, so `HᵀH` is the spectrum of
//! the count alone.) Computing them per row costs `O(K·p)`; instead each row is added
//! into a bin of the angle `x mod 2π` (`B` bins of width `Δ = 2π/B`, centres `x_b`),
//! keeping per bin both `Σ q_i` and `Σ δ_i q_i`, `δ_i = x_i − x_b ∈ [−Δ/2, Δ/2)`. Then
//!
//! ```text
//! Σ_i q_i e^{ikx_i} = Σ_b e^{ikx_b} (Σ q_i + ik Σ δ_i q_i) + r,   |r| ≤ (kΔ/2)²/2 · Σ|q_i|
//! ```
//!
//! (first-order Taylor expansion of `e^{ikδ}`), and the bin sums over all `b` are a real
//! FFT of length `B` (the `realfft` crate). With the fit's `B = 2¹⁶` and `K = 60` the
//! relative error of the count spectrum at its highest order `2K` is below 1.7·10⁻⁵, of
//! the others below 4.2·10⁻⁶ (tested against the exact per-row sums). Per row the cost is
//! one bin update and the exact nuisance products: no trigonometric function at all.
//!
//! The confidence intervals need the same statistics per block of consecutive rows
//! ([`Blocks`]): coarser bins (`B = 2¹²`, relative error below 4.2·10⁻³ at order 2K,
//! used only for the variance of the scores), summed into between
//! [`MIN_BLOCKS`] and `2·MIN_BLOCKS` blocks of equal length by doubling.

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};
use std::f64::consts::TAU;
use std::sync::Arc;

/// Number of nuisance columns: offset, Coulomb, viscous (positive), viscous (negative),
/// acceleration.
pub const NUISANCE: usize = 5;
/// Quantities binned: the count, the torque, the nuisance columns.
const QUANTITIES: usize = 2 + NUISANCE;
/// Values per bin: each quantity and its δ-weighted sum.
const WIDTH: usize = 2 * QUANTITIES;
/// log₂ of the fit's bin count.
pub const FINE_BITS: u32 = 16;
/// log₂ of the blocks' bin count.
pub const COARSE_BITS: u32 = 12;
/// The fewest blocks the interval estimate uses (it keeps between this and twice as many).
pub const MIN_BLOCKS: usize = 20;
/// Rows of a block before the first doubling.
const FIRST_BLOCK_ROWS: usize = 32;

/// Exact per-row sums of the nuisance columns and the torque.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Exact {
    /// Rows.
    pub n: f64,
    /// `ZᵀZ`.
    pub zz: [[f64; NUISANCE]; NUISANCE],
    /// `Zᵀy`.
    pub zy: [f64; NUISANCE],
    /// `yᵀy`.
    pub yy: f64,
}

impl Exact {
    #[inline]
    fn add(&mut self, y: f64, z: &[f64; NUISANCE]) {
        self.n += 1.0;
        self.yy += y * y;
        for i in 0..NUISANCE {
            self.zy[i] += z[i] * y;
            for j in i..NUISANCE {
                self.zz[i][j] += z[i] * z[j];
            }
        }
    }

    /// Adds `other`'s rows.
    pub fn merge(&mut self, other: &Exact) {
        self.n += other.n;
        self.yy += other.yy;
        for i in 0..NUISANCE {
            self.zy[i] += other.zy[i];
            for j in 0..NUISANCE {
                self.zz[i][j] += other.zz[i][j];
            }
        }
    }

    /// `ZᵀZ[i][j]` for any `i, j` (only the upper triangle is accumulated).
    pub fn zz(&self, i: usize, j: usize) -> f64 {
        if i <= j { self.zz[i][j] } else { self.zz[j][i] }
    }
}

/// The Fourier sums `Σ q_i e^{ikx_i}` of the count (`k = 0 … 2K`), the torque and the
/// nuisance columns (`k = 0 … K`).
#[derive(Debug, Clone, PartialEq)]
pub struct Spectra {
    /// Of the count.
    pub n: Vec<Complex<f64>>,
    /// Of the torque.
    pub y: Vec<Complex<f64>>,
    /// Of each nuisance column.
    pub z: [Vec<Complex<f64>>; NUISANCE],
}

impl Spectra {
    fn zeros(kmax: usize) -> Self {
        let v = vec![Complex::new(0.0, 0.0); kmax + 1];
        Self {
            n: vec![Complex::new(0.0, 0.0); 2 * kmax + 1],
            y: v.clone(),
            z: std::array::from_fn(|_| v.clone()),
        }
    }

    fn merge(&mut self, other: &Spectra) {
        let add = |a: &mut [Complex<f64>], b: &[Complex<f64>]| {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        };
        add(&mut self.n, &other.n);
        add(&mut self.y, &other.y);
        for j in 0..NUISANCE {
            add(&mut self.z[j], &other.z[j]);
        }
    }

    /// `Σ e^{imx_i}` for any integer `m` (negative orders by conjugation).
    pub fn count(&self, m: i64) -> Complex<f64> {
        let c = self.n[m.unsigned_abs() as usize];
        if m < 0 { c.conj() } else { c }
    }
}

/// Everything the fit needs from a set of rows; additive over disjoint sets.
#[derive(Debug, Clone, PartialEq)]
pub struct Moments {
    /// The harmonic sums.
    pub spectra: Spectra,
    /// The exact nuisance sums.
    pub exact: Exact,
}

impl Moments {
    /// No rows, for orders up to `kmax`.
    pub fn zeros(kmax: usize) -> Self {
        Self {
            spectra: Spectra::zeros(kmax),
            exact: Exact::default(),
        }
    }

    /// Adds `other`'s rows.
    pub fn merge(&mut self, other: &Moments) {
        self.spectra.merge(&other.spectra);
        self.exact.merge(&other.exact);
    }
}

/// A real FFT of one length with its buffers.
struct Plan {
    fft: Arc<dyn RealToComplex<f64>>,
    input: Vec<f64>,
    output: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl Plan {
    fn new(len: usize) -> Self {
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(len);
        Self {
            input: fft.make_input_vec(),
            output: fft.make_output_vec(),
            scratch: fft.make_scratch_vec(),
            fft,
        }
    }

    /// `Σ_b v_b e^{−2πi kb/B}` for `k = 0 … B/2`, of the column `col` of `data`.
    fn transform(&mut self, data: &[[f64; WIDTH]], col: usize) -> &[Complex<f64>] {
        for (x, d) in self.input.iter_mut().zip(data) {
            *x = d[col];
        }
        // The buffers come from the plan itself, so processing cannot fail.
        let _ = self
            .fft
            .process_with_scratch(&mut self.input, &mut self.output, &mut self.scratch);
        &self.output
    }
}

/// Per-bin sums over the angle.
pub struct Bins {
    data: Vec<[f64; WIDTH]>,
    scale: f64,
    width: f64,
    plan: Plan,
}

impl Bins {
    /// `2^bits` bins.
    pub fn new(bits: u32) -> Self {
        let len = 1usize << bits;
        Self {
            data: vec![[0.0; WIDTH]; len],
            scale: len as f64 / TAU,
            width: TAU / len as f64,
            plan: Plan::new(len),
        }
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// Whether there is no bin (never: at least one).
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Adds a row at the wrapped angle `xw ∈ [0, 2π)`.
    #[inline]
    pub fn add(&mut self, xw: f64, y: f64, z: &[f64; NUISANCE]) {
        let last = self.data.len() - 1;
        let b = ((xw * self.scale) as usize).min(last);
        let delta = xw - (b as f64 + 0.5) * self.width;
        let d = &mut self.data[b];
        d[0] += 1.0;
        d[1] += delta;
        d[2] += y;
        d[3] += delta * y;
        for j in 0..NUISANCE {
            d[4 + 2 * j] += z[j];
            d[5 + 2 * j] += delta * z[j];
        }
    }

    /// Sums of the count and the torque per bin, with the bin centres.
    pub fn folded(&self) -> impl Iterator<Item = (f64, f64, f64, [f64; NUISANCE])> + '_ {
        self.data.iter().enumerate().map(|(b, d)| {
            (
                (b as f64 + 0.5) * self.width,
                d[0],
                d[2],
                std::array::from_fn(|j| d[4 + 2 * j]),
            )
        })
    }

    /// Number of bins holding at least one row.
    pub fn occupied(&self) -> usize {
        self.data.iter().filter(|d| d[0] > 0.0).count()
    }

    /// Empties every bin.
    pub fn clear(&mut self) {
        self.data.iter_mut().for_each(|d| *d = [0.0; WIDTH]);
    }

    /// The Fourier sums up to order `kmax` (`2 kmax` for the count); `2 kmax` must not
    /// exceed half the number of bins.
    pub fn spectra(&mut self, kmax: usize) -> Spectra {
        let mut s = Spectra::zeros(kmax);
        let half = self.width / 2.0;
        // Σ_b v_b e^{+ikx_b}, x_b = (b + ½)Δ, is e^{ikΔ/2} times the conjugate of the
        // forward FFT; the δ-weighted sums add their first-order term i k Σ δ q.
        let mut column = |q: usize, len: usize, out: &mut Vec<Complex<f64>>| {
            let values: Vec<Complex<f64>> = self.plan.transform(&self.data, 2 * q)[..len].to_vec();
            let deltas = &self.plan.transform(&self.data, 2 * q + 1)[..len];
            for k in 0..len {
                let kf = k as f64;
                let shift = Complex::from_polar(1.0, kf * half);
                out[k] = shift * (values[k].conj() + Complex::new(0.0, kf) * deltas[k].conj());
            }
        };
        column(0, 2 * kmax + 1, &mut s.n);
        column(1, kmax + 1, &mut s.y);
        for j in 0..NUISANCE {
            column(2 + j, kmax + 1, &mut s.z[j]);
        }
        s
    }
}

/// The statistics of consecutive blocks of rows, for the batch-means covariance.
pub struct Blocks {
    bins: Bins,
    exact: Exact,
    rows: usize,
    block_rows: usize,
    kmax: usize,
    closed: Vec<Moments>,
}

impl Blocks {
    /// Blocks for orders up to `kmax`.
    pub fn new(kmax: usize) -> Self {
        Self {
            bins: Bins::new(COARSE_BITS),
            exact: Exact::default(),
            rows: 0,
            block_rows: FIRST_BLOCK_ROWS,
            kmax,
            closed: Vec::with_capacity(2 * MIN_BLOCKS + 1),
        }
    }

    /// Adds a row.
    #[inline]
    pub fn add(&mut self, xw: f64, y: f64, z: &[f64; NUISANCE]) {
        self.bins.add(xw, y, z);
        self.exact.add(y, z);
        self.rows += 1;
        if self.rows == self.block_rows {
            self.close();
        }
    }

    fn close(&mut self) {
        let m = Moments {
            spectra: self.bins.spectra(self.kmax),
            exact: self.exact,
        };
        self.closed.push(m);
        self.bins.clear();
        self.exact = Exact::default();
        self.rows = 0;
        if self.closed.len() == 2 * MIN_BLOCKS {
            let old = std::mem::take(&mut self.closed);
            for pair in old.chunks(2) {
                let mut a = pair[0].clone();
                if let Some(b) = pair.get(1) {
                    a.merge(b);
                }
                self.closed.push(a);
            }
            self.block_rows *= 2;
        }
    }

    /// The blocks: the last, partial one is kept when it holds at least half a block's
    /// rows and otherwise added to the one before.
    pub fn finish(mut self) -> Vec<Moments> {
        if self.rows > 0 {
            let partial = Moments {
                spectra: self.bins.spectra(self.kmax),
                exact: self.exact,
            };
            match self.closed.last_mut() {
                Some(last) if 2 * self.rows < self.block_rows => last.merge(&partial),
                _ => self.closed.push(partial),
            }
        }
        self.closed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact per-row Fourier sums, the second implementation the binned ones are
    /// checked against.
    fn exact_sum(x: &[f64], q: &[f64], k: usize) -> Complex<f64> {
        x.iter()
            .zip(q)
            .map(|(x, q)| Complex::from_polar(*q, k as f64 * x))
            .sum()
    }

    #[test]
    fn binned_spectra_match_the_exact_sums_within_the_stated_bound() {
        // Irregular angles over several revolutions and a torque with content.
        let n = 20_000;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 * 1e-3;
                6.0 * t + 0.3 * (1.7 * t).sin() + 1e-4 * ((i * 7919) % 13) as f64
            })
            .collect();
        let y: Vec<f64> = x
            .iter()
            .map(|x| 0.2 + (18.0 * x + 0.4).cos() + 0.3 * (60.0 * x).sin())
            .collect();
        for bits in [COARSE_BITS, FINE_BITS] {
            let mut bins = Bins::new(bits);
            for (x, y) in x.iter().zip(&y) {
                bins.add(x.rem_euclid(TAU), *y, &[1.0, 0.0, 0.0, 0.0, 0.0]);
            }
            let kmax = 60;
            let s = bins.spectra(kmax);
            let width = TAU / (1usize << bits) as f64;
            let ones = vec![1.0; n];
            for k in [0usize, 1, 12, 18, 60, 97, 120] {
                let bound = (k as f64 * width / 2.0).powi(2) / 2.0 * n as f64;
                let e = (s.n[k] - exact_sum(&x, &ones, k)).norm();
                assert!(
                    e <= bound + 1e-7 * n as f64,
                    "count k={k} bits={bits}: {e} > {bound}"
                );
                if k <= kmax {
                    let l1: f64 = y.iter().map(|v| v.abs()).sum();
                    let bound = (k as f64 * width / 2.0).powi(2) / 2.0 * l1;
                    let e = (s.y[k] - exact_sum(&x, &y, k)).norm();
                    assert!(
                        e <= bound + 1e-7 * l1,
                        "torque k={k} bits={bits}: {e} > {bound}"
                    );
                    let e = (s.z[0][k] - exact_sum(&x, &ones, k)).norm();
                    assert!(
                        e <= (k as f64 * width / 2.0).powi(2) / 2.0 * n as f64 + 1e-7 * n as f64
                    );
                }
            }
        }
    }

    #[test]
    fn blocks_partition_the_rows_and_add_up_to_the_whole() {
        let kmax = 4;
        let mut blocks = Blocks::new(kmax);
        let mut whole = Exact::default();
        let rows = 5_000;
        for i in 0..rows {
            let x = (i as f64 * 0.01).rem_euclid(TAU);
            let z = [1.0, 1.0, i as f64 * 1e-3, 0.0, 0.5];
            blocks.add(x, x.sin(), &z);
            whole.add(x.sin(), &z);
        }
        let b = blocks.finish();
        assert!(
            (MIN_BLOCKS..=2 * MIN_BLOCKS + 1).contains(&b.len()),
            "{}",
            b.len()
        );
        let mut sum = Moments::zeros(kmax);
        for m in &b {
            sum.merge(m);
        }
        assert_eq!(sum.exact.n, rows as f64);
        assert!((sum.exact.yy - whole.yy).abs() < 1e-9 * whole.yy);
        assert!((sum.exact.zz[2][2] - whole.zz[2][2]).abs() < 1e-9 * whole.zz[2][2]);
        // Equal block lengths except the last.
        let sizes: Vec<f64> = b.iter().map(|m| m.exact.n).collect();
        let first = sizes[0];
        assert!(
            sizes[..sizes.len() - 1].iter().all(|s| *s == first),
            "{sizes:?}"
        );
        assert!(sum.spectra.n[0].re == rows as f64);
    }
}
