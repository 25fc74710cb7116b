//! Performance quantifiers: the seven of the AEC paper's Table II, and helpers.
//!
//! Over the samples whose time lies in a window `[start, end]` (both ends included):
//!
//! | quantifier | definition |
//! |---|---|
//! | `max_abs_error` | `max |e_k|` |
//! | `mean_abs_error` | `(1/N) Σ |e_k|` |
//! | `error_variance` | `(1/N) Σ (e_k − ē)²` (population variance, `ē` the mean of e) |
//! | `max_abs_u` | `max |u_k|` |
//! | `integral_u_squared` | `∫ u² dt`, exact for the held command: `Σ u_k² Δ_k`, `Δ_k` the part of `[t_k, t_{k+1})` inside the window |
//! | `mean_u` | `(1/N) Σ u_k` |
//! | `u_variance` | `(1/N) Σ (u_k − ū)²` |
//!
//! plus `rms_error = √((1/N) Σ e_k²)`. A window without a sample has every quantifier
//! NaN (`null` in `metrics.json`). The output writer computes them over the rows it writes
//! (the finite ones, see [`crate::output`]), so every statistic sees the same samples. The error is the `error` column (`v_d − v`) of a
//! velocity plant and the output `y` of an output-regulation plant.

pub mod streaming;

use crate::trace::TimeResponse;
use serde::Serialize;

/// The Table II quantifiers over one window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quantifiers {
    /// Window start (s).
    pub start: f64,
    /// Window end (s).
    pub end: f64,
    /// Number of samples in the window.
    pub samples: usize,
    /// `max |e|`.
    pub max_abs_error: f64,
    /// `mean |e|`.
    pub mean_abs_error: f64,
    /// Variance of `e`.
    pub error_variance: f64,
    /// RMS of `e`.
    pub rms_error: f64,
    /// `max |u|`.
    pub max_abs_u: f64,
    /// `∫ u² dt`.
    pub integral_u_squared: f64,
    /// Mean of `u`.
    pub mean_u: f64,
    /// Variance of `u`.
    pub u_variance: f64,
}

/// Name of the column treated as the error: `error` if present, else `y`.
pub fn error_column(trace: &TimeResponse) -> &'static str {
    if trace.column("error").is_some() {
        "error"
    } else {
        "y"
    }
}

/// Indices of the samples with `start ≤ t ≤ end`.
fn window(t: &[f64], start: f64, end: f64) -> std::ops::Range<usize> {
    let a = t.partition_point(|&x| x < start);
    let b = t.partition_point(|&x| x <= end);
    a..b.max(a)
}

/// Mean and population variance.
fn mean_var(x: &[f64]) -> (f64, f64) {
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var)
}

/// The quantifiers of `trace` over `[start, end]`.
///
/// # Panics
/// If the trace lacks the `t`, `u` or error column (every trace the simulator writes has
/// them).
pub fn quantifiers(trace: &TimeResponse, start: f64, end: f64) -> Quantifiers {
    let t = trace.t();
    let e = trace
        .column(error_column(trace))
        .expect("trace has an error column");
    let u = trace.column("u").expect("trace has a u column");
    let r = window(t, start, end);
    let (es, us) = (&e[r.clone()], &u[r.clone()]);
    let (_, error_variance) = mean_var(es);
    let (mean_u, u_variance) = mean_var(us);
    if es.is_empty() {
        // No sample: every statistic is undefined alike (`null` in JSON), rather than
        // maxima of 0 beside means of NaN.
        return Quantifiers {
            start,
            end,
            samples: 0,
            max_abs_error: f64::NAN,
            mean_abs_error: f64::NAN,
            error_variance: f64::NAN,
            rms_error: f64::NAN,
            max_abs_u: f64::NAN,
            integral_u_squared: f64::NAN,
            mean_u: f64::NAN,
            u_variance: f64::NAN,
        };
    }
    let n = es.len() as f64;
    let integral_u_squared = r
        .clone()
        .filter(|&k| k + 1 < t.len())
        .map(|k| u[k] * u[k] * (t[k + 1].min(end) - t[k]).max(0.0))
        .sum();
    Quantifiers {
        start,
        end,
        samples: es.len(),
        max_abs_error: es.iter().fold(0.0, |m, v| m.max(v.abs())),
        mean_abs_error: es.iter().map(|v| v.abs()).sum::<f64>() / n,
        error_variance,
        rms_error: (es.iter().map(|v| v * v).sum::<f64>() / n).sqrt(),
        max_abs_u: us.iter().fold(0.0, |m, v| m.max(v.abs())),
        integral_u_squared,
        mean_u,
        u_variance,
    }
}

/// RMS of a column over `[start, end]`.
pub fn rms(trace: &TimeResponse, column: &str, start: f64, end: f64) -> Option<f64> {
    let x = trace.column(column)?;
    let r = window(trace.t(), start, end);
    let s = &x[r];
    (!s.is_empty()).then(|| (s.iter().map(|v| v * v).sum::<f64>() / s.len() as f64).sqrt())
}

/// Value of a column at the sample nearest to time `t`.
pub fn value_at(trace: &TimeResponse, column: &str, t: f64) -> Option<f64> {
    let x = trace.column(column)?;
    let times = trace.t();
    let i = times.partition_point(|&s| s < t);
    let best = [i.saturating_sub(1), i.min(times.len().saturating_sub(1))]
        .into_iter()
        .min_by(|&a, &b| (times[a] - t).abs().total_cmp(&(times[b] - t).abs()))?;
    x.get(best).copied()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::ColumnSpec;

    fn trace(e: &[f64], u: &[f64], h: f64) -> TimeResponse {
        let mut r = TimeResponse::new(
            vec![
                ColumnSpec::new("t", "s", ""),
                ColumnSpec::new("error", "rad/s", ""),
                ColumnSpec::new("u", "N m", ""),
            ],
            e.len(),
        );
        for k in 0..e.len() {
            r.push(&[k as f64 * h, e[k], u[k]]);
        }
        r
    }

    #[test]
    fn hand_computed_values() {
        let r = trace(&[1.0, -3.0, 2.0, 0.0], &[0.5, 0.5, -1.0, 2.0], 0.1);
        let q = quantifiers(&r, 0.0, 1.0);
        assert_eq!(q.samples, 4);
        assert_eq!(q.max_abs_error, 3.0);
        assert_eq!(q.mean_abs_error, 1.5);
        // mean e = 0; variance = (1 + 9 + 4 + 0)/4
        assert!((q.error_variance - 3.5).abs() < 1e-15);
        assert!((q.rms_error - 3.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(q.max_abs_u, 2.0);
        // ∫u²: 0.25·0.1 + 0.25·0.1 + 1·0.1, the last sample is never applied.
        assert!((q.integral_u_squared - 0.15).abs() < 1e-15);
        assert_eq!(q.mean_u, 0.5);
        assert!((q.u_variance - (0.0 + 0.0 + 2.25 + 2.25) / 4.0).abs() < 1e-15);
    }

    #[test]
    fn windows_include_both_ends() {
        let r = trace(&[1.0, 2.0, 3.0, 4.0, 5.0], &[0.0; 5], 1.0);
        let q = quantifiers(&r, 1.0, 3.0);
        assert_eq!(q.samples, 3);
        assert_eq!(q.max_abs_error, 4.0);
        assert_eq!(rms(&r, "error", 4.0, 4.0), Some(5.0));
        assert_eq!(value_at(&r, "error", 2.4), Some(3.0));
        assert_eq!(value_at(&r, "error", 2.6), Some(4.0));
        assert_eq!(value_at(&r, "error", 99.0), Some(5.0));
    }

    #[test]
    fn integral_of_a_constant_command_is_exact() {
        let r = trace(&[0.0; 1001], &[0.7; 1001], 1e-3);
        let q = quantifiers(&r, 0.0, 1.0);
        assert!((q.integral_u_squared - 0.49).abs() < 1e-12);
        let q = quantifiers(&r, 0.25, 0.75);
        assert!((q.integral_u_squared - 0.49 * 0.5).abs() < 1e-12);
    }
}
