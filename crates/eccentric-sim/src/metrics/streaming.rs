//! The quantifiers of [`super`] accumulated as a run goes, for a run that keeps no trace:
//! memory is constant in the run's duration (a few sums per window and the last row).
//!
//! Each quantifier is the batch function's arithmetic done in the batch function's order,
//! so the sums, maxima, means, RMS and `∫u² dt` are the batch values bit for bit:
//!
//! * `max |x|` folds `max(m, |x_k|)` from 0, as the batch fold does;
//! * `Σ |x_k|`, `Σ x_k²`, `Σ x_k` and `Σ u_k² Δ_k` add their terms in sample order from
//!   `−0.0` (where `f64`'s `Sum` starts), and the means divide by `N` at the end;
//! * the term `u_k² Δ_k` of `∫u² dt` waits for the next row, whose time bounds `Δ_k`
//!   (`Δ_k = min(t_{k+1}, end) − t_k`, the last row's command never applied).
//!
//! The variances cannot be: the batch function takes two passes (the mean first, then
//! `Σ (x_k − x̄)²`), and a stream sees each sample once. The stream instead sums
//! `d_k = x_k − K` and `d_k²` (`K` the window's first sample) in double-double arithmetic
//! (Dekker's exact sum and product: ~106 bits) and forms
//! `σ² = (Σ d² − (Σ d)²/N) / N` at the end. Shifting by `K` keeps the cancellation to
//! `(x̄ − K)²/σ²`, and the double-double sums carry that with 2⁻¹⁰⁶ of relative error, so
//! the result is correct to a few rounding errors of the batch two-pass value itself
//! (whose own error is `O(N ε)`): the two agree to 1e-12 relative whenever
//! `|x̄ − K|/σ < 10⁴`, far beyond any signal of the shipped scenarios (a property test
//! and the shipped scenarios check it). A window with a non-finite sample has a NaN
//! variance, as the batch function gives.

use super::Quantifiers;
use crate::trace::{ColumnSpec, Record};

/// Which rows a [`Streamed`] takes, to match the trace-based metrics it replaces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rows {
    /// Only the rows whose every value is finite, as `metrics.json` and the summary table
    /// do (the rows the CSV keeps, see [`crate::output`]); the others are counted.
    Finite,
    /// Every row, as a sweep's row does.
    All,
}

/// A double-double number `hi + lo`, `|lo| ≤ ulp(hi)/2`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Dd {
    hi: f64,
    lo: f64,
}

/// `a + b = s + e` exactly (Knuth's two-sum).
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// Veltkamp's split of `a` into two 26-bit halves, `a = hi + lo` exactly.
fn split(a: f64) -> (f64, f64) {
    let c = 134_217_729.0 * a; // 2^27 + 1
    let hi = c - (c - a);
    (hi, a - hi)
}

/// `a · b = p + e` exactly (Dekker's product; no fused multiply-add is assumed, which
/// would be a slow library call on a target without one).
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

impl Dd {
    const ZERO: Dd = Dd { hi: 0.0, lo: 0.0 };

    /// `self + (hi + lo)`, for a pair from [`two_sum`] or [`two_prod`].
    fn add(self, (hi, lo): (f64, f64)) -> Dd {
        let (s, e) = two_sum(self.hi, hi);
        let e = e + (self.lo + lo);
        let (hi, lo) = two_sum(s, e);
        Dd { hi, lo }
    }

    fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }

    /// `self · self`.
    fn square(self) -> Dd {
        let (p, e) = two_prod(self.hi, self.hi);
        Dd::ZERO.add((p, e + 2.0 * self.hi * self.lo))
    }

    /// `self / n`.
    fn div(self, n: f64) -> Dd {
        let q = self.hi / n;
        // The remainder self − q·n, exactly but for its own rounding.
        let (p, e) = two_prod(q, n);
        let r = ((self.hi - p) - e) + self.lo;
        Dd::ZERO.add((q, r / n))
    }
}

/// The running sums of one signal over one window.
#[derive(Debug, Clone, PartialEq)]
struct Moments {
    max_abs: f64,
    sum: f64,
    sum_abs: f64,
    sum_sq: f64,
    /// The shift `K` of the variance's sums (the first sample).
    shift: f64,
    shifted: Dd,
    shifted_sq: Dd,
    finite: bool,
}

impl Moments {
    fn new() -> Self {
        Self {
            max_abs: 0.0,
            sum: -0.0,
            sum_abs: -0.0,
            sum_sq: -0.0,
            shift: f64::NAN,
            shifted: Dd::ZERO,
            shifted_sq: Dd::ZERO,
            finite: true,
        }
    }

    fn add(&mut self, x: f64, first: bool) {
        self.max_abs = self.max_abs.max(x.abs());
        self.sum += x;
        self.sum_abs += x.abs();
        self.sum_sq += x * x;
        if !x.is_finite() {
            self.finite = false;
            return;
        }
        if first {
            self.shift = x;
        }
        // x − K exactly, as a normalised pair.
        let (hi, lo) = two_sum(x, -self.shift);
        self.shifted = self.shifted.add((hi, lo));
        let sq = Dd { hi, lo }.square();
        self.shifted_sq = self.shifted_sq.add((sq.hi, sq.lo));
    }

    /// Population variance of the `n` samples added.
    fn variance(&self, n: f64) -> f64 {
        if !self.finite {
            return f64::NAN;
        }
        let m = self.shifted.div(n);
        let (p, e) = two_prod(self.shifted.hi, m.hi);
        let s1m = Dd::ZERO.add((p, e + self.shifted.hi * m.lo + self.shifted.lo * m.hi));
        let minus = s1m.neg();
        let centred = self.shifted_sq.add((minus.hi, minus.lo)).div(n);
        // Rounding can leave a tiny negative value for a constant signal; the batch
        // two-pass sum of squares is never negative.
        centred.hi.max(0.0)
    }
}

/// The accumulators of one window `[start, end]`.
#[derive(Debug, Clone, PartialEq)]
struct Window {
    start: f64,
    end: f64,
    samples: usize,
    e: Moments,
    u: Moments,
    integral_u_squared: f64,
    /// Whether the previous row taken was inside the window: its `u² Δ` term is due.
    pending: bool,
}

impl Window {
    fn new(start: f64, end: f64) -> Self {
        Self {
            start,
            end,
            samples: 0,
            e: Moments::new(),
            u: Moments::new(),
            integral_u_squared: -0.0,
            pending: false,
        }
    }

    fn push(&mut self, t: f64, e: f64, u: f64, previous: Option<(f64, f64)>) {
        if let (true, Some((tp, up))) = (self.pending, previous) {
            self.integral_u_squared += up * up * (t.min(self.end) - tp).max(0.0);
        }
        self.pending = self.start <= t && t <= self.end;
        if self.pending {
            let first = self.samples == 0;
            self.e.add(e, first);
            self.u.add(u, first);
            self.samples += 1;
        }
    }

    fn quantifiers(&self, end: f64) -> Quantifiers {
        let nan = f64::NAN;
        if self.samples == 0 {
            return Quantifiers {
                start: self.start,
                end,
                samples: 0,
                max_abs_error: nan,
                mean_abs_error: nan,
                error_variance: nan,
                rms_error: nan,
                max_abs_u: nan,
                integral_u_squared: nan,
                mean_u: nan,
                u_variance: nan,
            };
        }
        let n = self.samples as f64;
        Quantifiers {
            start: self.start,
            end,
            samples: self.samples,
            max_abs_error: self.e.max_abs,
            mean_abs_error: self.e.sum_abs / n,
            error_variance: self.e.variance(n),
            rms_error: (self.e.sum_sq / n).sqrt(),
            max_abs_u: self.u.max_abs,
            integral_u_squared: self.integral_u_squared,
            mean_u: self.u.sum / n,
            u_variance: self.u.variance(n),
        }
    }
}

/// A [`Record`] that keeps the quantifiers of the whole run and of some windows, and the
/// last row, instead of the rows: the metrics of a run without its trace.
///
/// The whole run is the window `[0, t_last]`, `t_last` the time of the last row taken, as
/// the trace-based metrics define it; it is known only at the end, so its `∫u² dt` bounds
/// each interval by the next row alone (every row lies before the last).
#[derive(Debug, Clone, PartialEq)]
pub struct Streamed {
    rows: Rows,
    specs: Vec<ColumnSpec>,
    columns: [usize; 3],
    whole: Window,
    windows: Vec<Window>,
    previous: Option<(f64, f64)>,
    last: Vec<f64>,
    samples: usize,
    left_out: usize,
}

impl Streamed {
    /// Accumulators for the whole run and for each window `(start, end)`, taking `rows`.
    pub fn new(windows: impl IntoIterator<Item = (f64, f64)>, rows: Rows) -> Self {
        Self {
            rows,
            specs: Vec::new(),
            columns: [0; 3],
            whole: Window::new(0.0, f64::INFINITY),
            windows: windows
                .into_iter()
                .map(|(a, b)| Window::new(a, b))
                .collect(),
            previous: None,
            last: Vec::new(),
            samples: 0,
            left_out: 0,
        }
    }

    /// The columns of the run ([`Record::begin`]).
    pub fn specs(&self) -> &[ColumnSpec] {
        &self.specs
    }

    /// The name of the column treated as the error (see [`super::error_column`]).
    pub fn error_column(&self) -> &'static str {
        if self.specs.iter().any(|s| s.name == "error") {
            "error"
        } else {
            "y"
        }
    }

    /// The number of rows taken.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// The number of rows left out for a non-finite value ([`Rows::Finite`]).
    pub fn left_out(&self) -> usize {
        self.left_out
    }

    /// The time of the last row taken (0 if none), the end of the whole run's window.
    pub fn end(&self) -> f64 {
        self.last.first().copied().unwrap_or(0.0)
    }

    /// The quantifiers over the whole run, `[0, t_last]`.
    pub fn whole(&self) -> Quantifiers {
        self.whole.quantifiers(self.end())
    }

    /// The quantifiers over the `i`-th window given to [`Streamed::new`].
    pub fn window(&self, i: usize) -> Option<Quantifiers> {
        self.windows.get(i).map(|w| w.quantifiers(w.end))
    }

    /// The value of column `name` in the last row taken.
    pub fn last(&self, name: &str) -> Option<f64> {
        let i = self.specs.iter().position(|s| s.name == name)?;
        self.last.get(i).copied()
    }
}

impl Record for Streamed {
    fn keeps_rows(&self) -> bool {
        false
    }
    fn begin(&mut self, specs: Vec<ColumnSpec>, _rows: usize) {
        let find = |name: &str| specs.iter().position(|s| s.name == name);
        let e = find("error").or_else(|| find("y"));
        // Every trace the simulator records has these columns; a record without them
        // (no row is ever pushed then) reads NaN rather than a wrong column.
        self.columns = [
            find("t").unwrap_or(usize::MAX),
            e.unwrap_or(usize::MAX),
            find("u").unwrap_or(usize::MAX),
        ];
        self.specs = specs;
    }

    fn push(&mut self, row: &[f64]) {
        if self.rows == Rows::Finite && !row.iter().all(|v| v.is_finite()) {
            self.left_out += 1;
            return;
        }
        let [t, e, u] = self
            .columns
            .map(|i| row.get(i).copied().unwrap_or(f64::NAN));
        self.whole.push(t, e, u, self.previous);
        for w in &mut self.windows {
            w.push(t, e, u, self.previous);
        }
        self.previous = Some((t, u));
        self.last.clear();
        self.last.extend_from_slice(row);
        self.samples += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::quantifiers;
    use crate::trace::TimeResponse;
    use proptest::prelude::*;

    fn specs() -> Vec<ColumnSpec> {
        vec![
            ColumnSpec::new("t", "s", ""),
            ColumnSpec::new("error", "rad/s", ""),
            ColumnSpec::new("u", "N m", ""),
            ColumnSpec::new("theta_hat", "-", ""),
        ]
    }

    /// Whether `a` and `b` agree: bit for bit (NaN with NaN) or, with `tol > 0`, to `tol`
    /// relative.
    fn agree(a: f64, b: f64, tol: f64) -> bool {
        (a.is_nan() && b.is_nan()) || a == b || (a - b).abs() <= tol * a.abs().max(b.abs())
    }

    /// Streamed against the batch function over the trace it replaces: every quantifier
    /// but the variances bit for bit, the variances to 1e-12.
    fn check(rows: &[[f64; 4]], windows: &[(f64, f64)], mode: Rows) -> Result<(), TestCaseError> {
        let mut trace = TimeResponse::default();
        let mut s = Streamed::new(windows.iter().copied(), mode);
        trace.begin(specs(), rows.len());
        s.begin(specs(), rows.len());
        for r in rows {
            trace.push(r);
            s.push(r);
        }
        let (kept, left_out) = match mode {
            Rows::Finite => trace.finite_rows(),
            Rows::All => (std::borrow::Cow::Borrowed(&trace), 0),
        };
        prop_assert_eq!(s.samples(), kept.len());
        prop_assert_eq!(s.left_out(), left_out);
        let end = kept.t().last().copied().unwrap_or(0.0);
        let pairs = std::iter::once((quantifiers(&kept, 0.0, end), s.whole())).chain(
            windows
                .iter()
                .enumerate()
                .map(|(i, &(a, b))| (quantifiers(&kept, a, b), s.window(i).unwrap())),
        );
        for (batch, stream) in pairs {
            prop_assert_eq!(batch.samples, stream.samples);
            prop_assert_eq!(batch.start.to_bits(), stream.start.to_bits());
            prop_assert_eq!(batch.end.to_bits(), stream.end.to_bits());
            for (name, a, b, tol) in [
                ("max|e|", batch.max_abs_error, stream.max_abs_error, 0.0),
                ("mean|e|", batch.mean_abs_error, stream.mean_abs_error, 0.0),
                ("rms e", batch.rms_error, stream.rms_error, 0.0),
                ("max|u|", batch.max_abs_u, stream.max_abs_u, 0.0),
                (
                    "∫u²",
                    batch.integral_u_squared,
                    stream.integral_u_squared,
                    0.0,
                ),
                ("mean u", batch.mean_u, stream.mean_u, 0.0),
                ("var e", batch.error_variance, stream.error_variance, 1e-12),
                ("var u", batch.u_variance, stream.u_variance, 1e-12),
            ] {
                prop_assert!(agree(a, b, tol), "{}: batch {} stream {}", name, a, b);
                if tol == 0.0 && !a.is_nan() {
                    prop_assert_eq!(a.to_bits(), b.to_bits(), "{}", name);
                }
            }
        }
        let last = kept.column("theta_hat").and_then(|c| c.last()).copied();
        prop_assert!(agree(
            last.unwrap_or(f64::NAN),
            s.last("theta_hat").unwrap_or(f64::NAN),
            0.0
        ));
        Ok(())
    }

    /// Rows of a random signal: increasing times (steps that may repeat a time), an error
    /// and a command with an offset of up to 10³ times their spread (the cancellation the
    /// variance must survive), a few non-finite values.
    fn signal() -> impl Strategy<Value = Vec<[f64; 4]>> {
        (
            proptest::collection::vec(
                (
                    0.0..2e-3f64,
                    -1.0..1.0f64,
                    -1.0..1.0f64,
                    -1.0..1.0f64,
                    0..60u8,
                ),
                0..400,
            ),
            -1e3..1e3f64,
            -1e3..1e3f64,
            1e-6..1e2f64,
        )
            .prop_map(|(steps, e_offset, u_offset, scale)| {
                let mut t = 0.0;
                steps
                    .into_iter()
                    .map(|(dt, e, u, th, bad)| {
                        let row = [
                            t,
                            scale * (e_offset + e),
                            scale * (u_offset + u),
                            match bad {
                                0 => f64::NAN,
                                1 => f64::INFINITY,
                                _ => th,
                            },
                        ];
                        t += if bad == 2 { 0.0 } else { dt };
                        row
                    })
                    .collect()
            })
    }

    fn windows() -> impl Strategy<Value = Vec<(f64, f64)>> {
        proptest::collection::vec((-0.1..0.9f64, 0.0..0.5f64), 0..4)
            .prop_map(|w| w.into_iter().map(|(a, len)| (a, a + len)).collect())
    }

    proptest! {
        #[test]
        fn streamed_equals_the_batch_functions(
            rows in signal(),
            windows in windows(),
            all in any::<bool>(),
        ) {
            check(&rows, &windows, if all { Rows::All } else { Rows::Finite })?;
        }
    }

    #[test]
    fn hand_computed_values() {
        // The batch test's signal: the same numbers, without a trace.
        let rows: Vec<[f64; 4]> = [1.0, -3.0, 2.0, 0.0]
            .iter()
            .zip([0.5, 0.5, -1.0, 2.0])
            .enumerate()
            .map(|(k, (&e, u))| [k as f64 * 0.1, e, u, k as f64])
            .collect();
        let mut s = Streamed::new([(0.15, 0.25)], Rows::Finite);
        s.begin(specs(), 4);
        for r in &rows {
            s.push(r);
        }
        let q = s.whole();
        assert_eq!(
            (q.samples, q.max_abs_error, q.mean_abs_error),
            (4, 3.0, 1.5)
        );
        assert!((q.error_variance - 3.5).abs() < 1e-15);
        assert!((q.integral_u_squared - 0.15).abs() < 1e-15);
        assert!((q.u_variance - 4.5 / 4.0).abs() < 1e-15);
        let w = s.window(0).unwrap();
        // The one sample at t = 0.2: its command held to the window's end, 0.05 s.
        assert_eq!(w.samples, 1);
        assert!((w.integral_u_squared - 0.05).abs() < 1e-15);
        assert_eq!(w.error_variance, 0.0);
        assert_eq!(s.last("theta_hat"), Some(3.0));
    }

    /// The double-double sums keep the variance of a signal whose offset is 10⁷ times its
    /// spread, where plain one-pass sums of x and x² lose every digit.
    #[test]
    fn variance_survives_a_large_offset() {
        let n = 10_000;
        let x: Vec<f64> = (0..n).map(|k| 1e7 + (k as f64 * 0.37).sin()).collect();
        let mut m = Moments::new();
        for (k, &v) in x.iter().enumerate() {
            m.add(v, k == 0);
        }
        let mean = x.iter().sum::<f64>() / n as f64;
        let two_pass = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        let stream = m.variance(n as f64);
        assert!(
            ((stream - two_pass) / two_pass).abs() < 1e-9,
            "{stream} {two_pass}"
        );
        let (s1, s2) = (x.iter().sum::<f64>(), x.iter().map(|v| v * v).sum::<f64>());
        let naive = (s2 - s1 * s1 / n as f64) / n as f64;
        assert!(((naive - two_pass) / two_pass).abs() > 1e-3);
    }
}
