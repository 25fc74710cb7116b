//! `K1`: ripple-free deadbeat tracking of a step (Wu, She & Cai, Section 3.2.1).
//!
//! ## What `K1` does
//!
//! On the linearised plant `P = λ` (`ω_{i+1} = ũ_i`, eq. (10)) the controller (11) gives,
//! without disturbance,
//!
//! ```text
//! ω = λ K1 r,      ũ = K1 r,      e = r − ω = (1 − λ K1) r.
//! ```
//!
//! The ripple-free conditions for a step `r = 1/(1 − λ)` are that the error `e` and the
//! transfer from `r` to `ũ` be finite polynomials in `λ`. With `K1` a polynomial the second
//! holds, and the first holds iff `1 − λK1` has the factor `1 − λ`, i.e. `K1(1) = 1`:
//! `K1 = 1 + (1 − λ)K̄1` (eq. (12)) with `K̄1 = Σ_{i=0}^{q} k̄_i λ^i` (eq. (13)). Then
//!
//! ```text
//! e  = (1 − λK1)/(1 − λ) = 1 − λ K̄1                                  degree q + 1   (14)
//! Δũ = (1 − λ) ũ        = K1 = 1 + (1 − λ) K̄1                       degree q + 1
//! ```
//!
//! so the step response settles in `q + 2` samples, with a constant command after `q + 1`.
//!
//! ## What `J1` penalises: the misprint in eq. (14)
//!
//! Eq. (14) prints `Δũ = 1 − λ + (1 − λ)² K̄1 = (1 − λ) K1`, one factor `1 − λ` more than
//! the derivation above gives for a step. The printed polynomial is the difference of
//! `K1` itself, the *impulse* response from `r` to `ũ`: it equals the second difference of
//! the step-response command (see `docs/errata.md#rep-3`). Two readings follow, both
//! offered by [`ControlPenalty`]:
//!
//! * [`ControlPenalty::StepIncrements`] (used by default and in the report): `J1` of
//!   eq. (15) penalises the step-response error samples `e_i` and the command's
//!   increments `Δũ_i = ũ_i − ũ_{i−1}` for that step, the coefficients of `K1`. This is
//!   what "moderately restricts the input–output error and the control input within the
//!   settling time" describes, and what the definitions around (14) give.
//! * [`ControlPenalty::Printed`]: the printed `(1 − λ) K1`, penalising the changes of the
//!   command increments (a smoother command).
//!
//! ## The least-squares problem
//!
//! Both residuals are affine in `k = (k̄_0 … k̄_q)`:
//!
//! ```text
//! e  = a_e + M_e k,    a_e = (1, 0, …, 0),           M_e = −(shift by one)
//! Δũ = a_u + M_u k,    a_u = (1, 0, …) [or (1, −1, 0, …)],  M_u = convolution by (1 − λ) [or (1 − λ)²]
//! J1 = ‖a_e + M_e k‖² + ρ² ‖a_u + M_u k‖²
//! ```
//!
//! minimised by the normal equations `(M_eᵀM_e + ρ² M_uᵀM_u) k = −(M_eᵀa_e + ρ² M_uᵀa_u)`.
//! `M_eᵀM_e = I`, so the matrix is symmetric positive definite for every `ρ` and is solved
//! by Cholesky (nalgebra). For `q = 0` the optimum is `k̄_0 = −ρ²/(1 + 2ρ²)` (increments) or
//! `−3ρ²/(1 + 6ρ²)` (printed), which the tests check.

use super::DesignError;
use nalgebra::{DMatrix, DVector};

/// Which command polynomial `J1` penalises (see the module docs and
/// `docs/errata.md#rep-3`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ControlPenalty {
    /// `Δũ = K1`: the increments of the step-response command (derived).
    #[default]
    StepIncrements,
    /// `Δũ = (1 − λ) K1`, as eq. (14) is printed.
    Printed,
}

/// A designed `K1`.
#[derive(Debug, Clone, PartialEq)]
pub struct K1Design {
    /// `k̄_0 … k̄_q`.
    pub k1_bar: Vec<f64>,
    /// `K1 = 1 + (1 − λ)K̄1`, coefficients of `λ^0 … λ^{q+1}`.
    pub k1: Vec<f64>,
    /// `e_0 … e_{q+1}`, the error for a unit step.
    pub error: Vec<f64>,
    /// The penalised command polynomial `Δũ_0 …`.
    pub command: Vec<f64>,
    /// `J1` at the optimum.
    pub cost: f64,
}

/// Coefficients of `a(λ) · b(λ)`.
pub fn convolve(a: &[f64], b: &[f64]) -> Vec<f64> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// `K1 = 1 + (1 − λ)K̄1`.
pub fn k1_of(k1_bar: &[f64]) -> Vec<f64> {
    let mut k1 = convolve(&[1.0, -1.0], k1_bar);
    if k1.is_empty() {
        k1.push(0.0);
    }
    k1[0] += 1.0;
    k1
}

/// The unit-step error `e = 1 − λK̄1` and the penalised command polynomial of `K̄1`.
pub fn responses(k1_bar: &[f64], penalty: ControlPenalty) -> (Vec<f64>, Vec<f64>) {
    let mut e = vec![1.0];
    e.extend(k1_bar.iter().map(|k| -k));
    let k1 = k1_of(k1_bar);
    let command = match penalty {
        ControlPenalty::StepIncrements => k1,
        ControlPenalty::Printed => convolve(&[1.0, -1.0], &k1),
    };
    (e, command)
}

/// `J1` of eq. (15) for a given `K̄1`.
pub fn cost(k1_bar: &[f64], rho: f64, penalty: ControlPenalty) -> f64 {
    let (e, c) = responses(k1_bar, penalty);
    e.iter().map(|x| x * x).sum::<f64>() + rho * rho * c.iter().map(|x| x * x).sum::<f64>()
}

/// The `K̄1` of degree `q` minimising `J1` for the weight `ρ` (eq. (15)).
pub fn design_k1(q: usize, rho: f64, penalty: ControlPenalty) -> Result<K1Design, DesignError> {
    if !(rho.is_finite() && rho >= 0.0) {
        return Err(DesignError::Invalid {
            field: "rho",
            reason: format!("must be a finite number ≥ 0, got {rho}"),
        });
    }
    if q > 1000 {
        return Err(DesignError::Invalid {
            field: "q",
            reason: format!("must be at most 1000, got {q}"),
        });
    }
    let n = q + 1;
    // Columns of the residuals: the response to k̄_j alone, minus the constant part.
    let (e0, c0) = responses(&vec![0.0; n], penalty);
    let mut rows_e = DMatrix::zeros(e0.len(), n);
    let mut rows_c = DMatrix::zeros(c0.len(), n);
    for j in 0..n {
        let mut unit = vec![0.0; n];
        unit[j] = 1.0;
        let (e, c) = responses(&unit, penalty);
        for (i, v) in e.iter().enumerate() {
            rows_e[(i, j)] = v - e0[i];
        }
        for (i, v) in c.iter().enumerate() {
            rows_c[(i, j)] = v - c0[i];
        }
    }
    let a_e = DVector::from_vec(e0);
    let a_c = DVector::from_vec(c0);
    let r2 = rho * rho;
    let normal = rows_e.transpose() * &rows_e + r2 * rows_c.transpose() * &rows_c;
    let rhs = -(rows_e.transpose() * a_e + r2 * rows_c.transpose() * a_c);
    let chol = normal.cholesky().ok_or_else(|| DesignError::Invalid {
        field: "rho",
        reason: "the normal equations are not positive definite".into(),
    })?;
    let k1_bar: Vec<f64> = chol.solve(&rhs).iter().copied().collect();
    let (error, command) = responses(&k1_bar, penalty);
    Ok(K1Design {
        k1: k1_of(&k1_bar),
        cost: cost(&k1_bar, rho, penalty),
        k1_bar,
        error,
        command,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn q_zero_matches_the_closed_form() {
        for rho in [0.0, 0.5, 1.0, 3.0] {
            let r2 = rho * rho;
            let d = design_k1(0, rho, ControlPenalty::StepIncrements).unwrap();
            assert!((d.k1_bar[0] + r2 / (1.0 + 2.0 * r2)).abs() < 1e-14, "{rho}");
            let p = design_k1(0, rho, ControlPenalty::Printed).unwrap();
            assert!((p.k1_bar[0] + 3.0 * r2 / (1.0 + 6.0 * r2)).abs() < 1e-14);
        }
        // ρ = 0: the fastest deadbeat, K1 = 1, one sample of error.
        let d = design_k1(5, 0.0, ControlPenalty::StepIncrements).unwrap();
        assert!(d.k1_bar.iter().all(|k| k.abs() < 1e-14));
        assert_eq!(d.cost, 1.0);
    }

    #[test]
    fn ripple_free_structure() {
        let d = design_k1(11, 1.0, ControlPenalty::StepIncrements).unwrap();
        assert_eq!(d.k1_bar.len(), 12);
        assert_eq!(d.k1.len(), 13);
        // K1(1) = 1: zero steady-state error; e is the finite polynomial 1 − λK̄1.
        assert!((d.k1.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        assert_eq!(d.error.len(), 13);
        assert_eq!(d.error[0], 1.0);
        // The step response (ω = λ K1 r) reaches 1 at sample q + 2 and stays.
        let step: Vec<f64> = (0..30).map(|i| d.k1.iter().take(i).sum::<f64>()).collect();
        for (i, w) in step.iter().enumerate() {
            let e_expected = d.error.get(i).copied().unwrap_or(0.0);
            assert!((1.0 - w - e_expected).abs() < 1e-14, "{i}");
        }
    }

    proptest! {
        /// The optimum: no perturbation of any coefficient lowers J1.
        #[test]
        fn no_perturbation_lowers_the_cost(q in 0usize..15, rho in 0.0f64..4.0, j in 0usize..15,
                                           delta in -0.1f64..0.1, printed in proptest::bool::ANY) {
            let penalty = if printed { ControlPenalty::Printed } else { ControlPenalty::StepIncrements };
            let d = design_k1(q, rho, penalty).unwrap();
            let mut k = d.k1_bar.clone();
            k[j % (q + 1)] += delta;
            prop_assert!(cost(&k, rho, penalty) >= d.cost - 1e-12);
        }
    }

    #[test]
    fn refuses_bad_parameters() {
        for rho in [-1.0, f64::NAN] {
            let e = design_k1(3, rho, ControlPenalty::StepIncrements).unwrap_err();
            assert!(matches!(e, DesignError::Invalid { field: "rho", .. }));
        }
    }
}
