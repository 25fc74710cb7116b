//! Automatic order selection: which orders are really in the log.
//!
//! **The rule.** Fit every order `k = 1 … K` together (with the nuisance terms), test
//! each `H₀: A_k = 0` by its amplitude against its noise floor, `A_k²/(2σ̂_k²)` with
//! `σ̂_k²` the mean batch-means variance of `(α_k, β_k)`, against `F(2, ν)` (see
//! [`super::model`]), and keep the
//! orders that the Holm–Bonferroni step-down procedure rejects at family-wise level `α`
//! (default 0.01): sort the p-values `p_(1) ≤ … ≤ p_(K)` and keep orders while
//! `p_(i) ≤ α/(K − i + 1)`. Then refit with the kept orders only.
//!
//! Holm controls the probability of keeping *any* order that is not there at `α`, for
//! any dependence between the tests, so pure noise comes back with no harmonic in at
//! least `1 − α` of logs (tested over seeded noise realisations, with correlated
//! noise). An order is found when its amplitude is a few standard errors above the
//! noise floor, the amplitude the rule needs, drawn in the order spectrum.

use super::model::Harmonic;

/// The orders kept by Holm–Bonferroni at family-wise level `alpha`, ascending.
pub fn holm(harmonics: &[Harmonic], alpha: f64) -> Vec<u32> {
    let mut by_p: Vec<&Harmonic> = harmonics.iter().collect();
    by_p.sort_by(|a, b| a.p_value.total_cmp(&b.p_value));
    let k = by_p.len();
    let mut kept: Vec<u32> = by_p
        .iter()
        .enumerate()
        .take_while(|(i, h)| h.p_value <= alpha / (k - i) as f64)
        .map(|(_, h)| h.order)
        .collect();
    kept.sort_unstable();
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    fn h(order: u32, p_value: f64) -> Harmonic {
        Harmonic {
            order,
            amplitude: 1.0,
            phase: 0.0,
            amplitude_ci: [0.0, 2.0],
            phase_ci: [-1.0, 1.0],
            amplitude_se: 0.5,
            phase_se: 0.5,
            cos: 1.0,
            sin: 0.0,
            p_value,
            floor: 0.1,
        }
    }

    #[test]
    fn holm_steps_down_and_stops_at_the_first_acceptance() {
        // α = 0.05, K = 4: thresholds 0.0125, 0.01667, 0.025, 0.05.
        let hs = [h(1, 0.04), h(2, 0.001), h(3, 0.015), h(4, 0.03)];
        assert_eq!(holm(&hs, 0.05), vec![2, 3]);
        // Bonferroni alone would keep only order 2; Holm keeps 3 as well.
        let all = [h(1, 0.001), h(2, 0.002), h(3, 0.003)];
        assert_eq!(holm(&all, 0.01), vec![1, 2, 3]);
        assert!(holm(&[h(5, 0.2)], 0.05).is_empty());
    }
}
