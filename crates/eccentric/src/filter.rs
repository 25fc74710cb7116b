//! # Small discrete state-space filters
//!
//! A single-input single-output, linear time-invariant discrete filter of order `N`,
//!
//! ```text
//! x_{k+1} = A x_k + B u_k
//! y_k     = C x_k + D u_k
//! ```
//!
//! sized at compile time (`N` is a const generic), so that a compensator can own one
//! without allocating: the adaptive feedforward cancellation of [`crate::afc`] uses it
//! for its plant estimate `P̂`. The configuration ([`StateSpaceFilter`]) is immutable
//! and validated; the state is a plain `[T; N]` owned by the caller, one per signal the
//! filter is applied to.
//!
//! ## A filter on a compensator's command
//!
//! [`Prefiltered`] wraps any [`Compensator`] and passes its command `ū` through a filter
//! `F` before it reaches the plant, `u_k = F[ū]_k`: the approximate plant inverse
//! `P̂2⁻¹` between the AFC's law and a plant with a second resonance (Guo & Bodson,
//! Fig. 13). The filter has the inner compensator's trigger and is stepped once a sample
//! with that sample's `ū_k`; with feedthrough (`D ≠ 0`) the filtered command reacts within
//! the sample. The inner compensator knows nothing of the filter: any model it keeps of
//! the path from its command to the measured output (the AFC's `P̂`) must include `F`.
//!
//! The inner compensator checks its own input ([`crate::fault`]); the composition checks
//! the inner command: one that is not finite (from a compensator that does not protect
//! itself) and a filter output that would not be finite are refused, the last filtered
//! command held and the filter state untouched, counted in [`PrefilteredState::fault`]
//! and reported as `prefilter_fault` / `prefilter_faults` after the inner telemetry.
//!
//! ## Where the matrices come from
//!
//! The laboratory crate (`eccentric-sim`, module `lti`) builds them from a
//! continuous-time transfer function with a zero-order hold (through the matrix
//! exponential) or the Tustin transform, and pads a filter of lower order with zeros: a
//! padded state has a zero row and column in `A`, zero entries in `B` and `C`, never
//! moves and changes nothing, and the filter computes only the states before the padding
//! ([`StateSpaceFilter::active_order`]). A filter can also be written by hand.
//!
//! ## Validation
//!
//! [`StateSpaceFilter::new`] refuses a non-finite entry (naming `a`, `b`, `c` or `d`)
//! and a filter that is not asymptotically stable (naming `a`): every eigenvalue of `A`
//! must lie strictly inside the unit circle, `ρ(A) < 1`. The test squares `A`
//! repeatedly: since `ρ(A)^(2^j) = ρ(A^(2^j)) ≤ ‖A^(2^j)‖∞`, a power whose infinity norm
//! is below 1 proves `ρ(A) < 1`, and if `ρ(A) ≥ 1` no power ever has one. Up to 64
//! squarings are tried (powers up to `2^64`). Rounding grows the relative error of the
//! `2^j`-th power like `2^j` times the machine epsilon, so an eigenvalue at `1 − ε` is
//! recognised as stable for `ε` down to about `1e-12` (a filter closer to the circle is
//! marginal in `f64` anyway and may be refused). The lightly damped plant of the AFC
//! paper sampled at 1 ms, `ρ = 0.99981`, is decided in about 17 squarings. Unlike a
//! test on the coefficients of the characteristic polynomial (Jury, Schur–Cohn), it is
//! not fooled by clustered eigenvalues. It runs in `f64` on the filter's own entries (an
//! `f32` filter is checked as it will run).

use crate::compensator::{Compensator, Signal, Trigger};
use crate::fault::{FaultKind, FaultState, fault_signals};
use crate::{ConfigError, Float, Mode};

/// The matrices of a [`StateSpaceFilter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateSpaceParams<T, const N: usize> {
    /// State matrix `A` (row-major: `a[i][j]` multiplies `x_j` in the update of `x_i`).
    pub a: [[T; N]; N],
    /// Input vector `B`.
    pub b: [T; N],
    /// Output vector `C`.
    pub c: [T; N],
    /// Direct feedthrough `D`.
    pub d: T,
}

impl<T: Float, const N: usize> Default for StateSpaceParams<T, N> {
    /// The zero filter (`y = 0`).
    fn default() -> Self {
        Self {
            a: [[T::zero(); N]; N],
            b: [T::zero(); N],
            c: [T::zero(); N],
            d: T::zero(),
        }
    }
}

/// A validated, stable, discrete SISO state-space filter of order `N`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateSpaceFilter<T, const N: usize> {
    params: StateSpaceParams<T, N>,
    /// The states before the zero padding (see [`Self::active_order`]).
    active: usize,
}

impl<T: Float, const N: usize> StateSpaceFilter<T, N> {
    /// Validates the matrices: all entries finite, and `A` Schur stable (all eigenvalues
    /// strictly inside the unit circle).
    pub fn new(params: StateSpaceParams<T, N>) -> Result<Self, ConfigError> {
        let finite = |field: &'static str, ok: bool| {
            if ok {
                Ok(())
            } else {
                Err(ConfigError::NotFinite { field })
            }
        };
        finite("a", params.a.iter().flatten().all(|v| v.is_finite()))?;
        finite("b", params.b.iter().all(|v| v.is_finite()))?;
        finite("c", params.c.iter().all(|v| v.is_finite()))?;
        finite("d", params.d.is_finite())?;
        let mut a = [[0.0f64; N]; N];
        for (row, src) in a.iter_mut().zip(&params.a) {
            for (v, s) in row.iter_mut().zip(src) {
                *v = s.as_f64();
            }
        }
        if !schur_stable(&a) {
            return Err(ConfigError::OutOfRange {
                field: "a",
                reason: "the filter is not stable: an eigenvalue of A is on or outside the unit circle",
            });
        }
        let active = active_order(&params);
        Ok(Self { params, active })
    }

    /// The matrices.
    pub fn params(&self) -> &StateSpaceParams<T, N> {
        &self.params
    }

    /// The order `N` (including any zero padding).
    pub const fn order(&self) -> usize {
        N
    }

    /// The order without the zero padding: the states `x_i`, `i ≥ active_order()`, all
    /// have a zero row and column in `A` and zero entries in `B` and `C`, so they stay
    /// zero and never reach the output. [`Self::output`] and [`Self::advance`] compute
    /// only the first `active_order()` states (and hold the others at zero): a filter
    /// padded from order 5 to 10 costs a quarter of the multiplications of the full
    /// `A x` (the AFC of the paper's Fig. 11, its plant estimate of order 5 in the
    /// laboratory's filters of order 10: 1.7 → 1.3 thousand instructions an update, see
    /// docs/performance.md). The result is the full product's: the skipped terms are
    /// products with exact zeros.
    pub const fn active_order(&self) -> usize {
        self.active
    }

    /// Whether `D = 0`: the output at a sample does not depend on the input at that
    /// sample.
    pub fn is_strictly_proper(&self) -> bool {
        self.params.d == T::zero()
    }

    /// `y = C x + D u`.
    pub fn output(&self, x: &[T; N], u: T) -> T {
        if self.active == N {
            return self.output_full(x, u);
        }
        self.output_padded(x, u)
    }

    #[inline(never)]
    fn output_padded(&self, x: &[T; N], u: T) -> T {
        match self.active {
            0 => self.output_block::<0>(x, u),
            1 => self.output_block::<1>(x, u),
            2 => self.output_block::<2>(x, u),
            3 => self.output_block::<3>(x, u),
            4 => self.output_block::<4>(x, u),
            5 => self.output_block::<5>(x, u),
            6 => self.output_block::<6>(x, u),
            7 => self.output_block::<7>(x, u),
            8 => self.output_block::<8>(x, u),
            _ => self.output_full(x, u),
        }
    }

    /// `x ← A x + B u`.
    pub fn advance(&self, x: &mut [T; N], u: T) {
        if self.active == N {
            return self.advance_full(x, u);
        }
        self.advance_padded(x, u)
    }

    #[inline(never)]
    fn advance_padded(&self, x: &mut [T; N], u: T) {
        match self.active {
            0 => self.advance_block::<0>(x, u),
            1 => self.advance_block::<1>(x, u),
            2 => self.advance_block::<2>(x, u),
            3 => self.advance_block::<3>(x, u),
            4 => self.advance_block::<4>(x, u),
            5 => self.advance_block::<5>(x, u),
            6 => self.advance_block::<6>(x, u),
            7 => self.advance_block::<7>(x, u),
            8 => self.advance_block::<8>(x, u),
            _ => self.advance_full(x, u),
        }
    }

    // The full products, for an unpadded filter and for padded orders above 8 (whose
    // padded terms are exact zeros). Written without the blocks' `take(N)`, which the
    // compiler does not see through: `output_block::<N>` and `advance_block::<N>` in
    // their place cost 1817 instructions an AFC update at order 10 against 1715.
    #[inline]
    fn output_full(&self, x: &[T; N], u: T) -> T {
        let mut y = self.params.d * u;
        for (ci, xi) in self.params.c.iter().zip(x) {
            y = y + *ci * *xi;
        }
        y
    }

    #[inline]
    fn advance_full(&self, x: &mut [T; N], u: T) {
        let old = *x;
        for ((xi, row), bi) in x.iter_mut().zip(&self.params.a).zip(&self.params.b) {
            let mut v = *bi * u;
            for (aij, xj) in row.iter().zip(&old) {
                v = v + *aij * *xj;
            }
            *xi = v;
        }
    }

    // The active block's size is a constant in each of these (the padded orders up to 8
    // each have their own copy): loops of constant length, which the compiler unrolls,
    // where a loop to the run-time order would cost a counter and a branch a term.
    fn output_block<const M: usize>(&self, x: &[T; N], u: T) -> T {
        let mut y = self.params.d * u;
        for (ci, xi) in self.params.c.iter().zip(x).take(M) {
            y = y + *ci * *xi;
        }
        y
    }

    fn advance_block<const M: usize>(&self, x: &mut [T; N], u: T) {
        let old = *x;
        let rows = x.iter_mut().zip(&self.params.a).zip(&self.params.b);
        for ((xi, row), bi) in rows.take(M) {
            let mut v = *bi * u;
            for (aij, xj) in row.iter().zip(&old).take(M) {
                v = v + *aij * *xj;
            }
            *xi = v;
        }
        // What the full product gives a padded state (for finite inputs).
        for xi in x.iter_mut().skip(M) {
            *xi = T::zero();
        }
    }

    /// One sample: returns `y_k = C x_k + D u_k` and advances `x` to `x_{k+1}`.
    pub fn step(&self, x: &mut [T; N], u: T) -> T {
        let y = self.output(x, u);
        self.advance(x, u);
        y
    }

    /// The steady-state gain `C (I − A)⁻¹ B + D` (computed in `f64`; `A` is stable, so
    /// `I − A` is invertible).
    // Gaussian elimination reads best with indices.
    #[allow(clippy::needless_range_loop)]
    pub fn dc_gain(&self) -> f64 {
        let p = &self.params;
        // Solve (I − A) v = B by Gaussian elimination with partial pivoting.
        let mut m = [[0.0f64; N]; N];
        let mut v = [0.0f64; N];
        for i in 0..N {
            for j in 0..N {
                m[i][j] = if i == j { 1.0 } else { 0.0 } - p.a[i][j].as_f64();
            }
            v[i] = p.b[i].as_f64();
        }
        for col in 0..N {
            let pivot = (col..N)
                .max_by(|&r, &s| m[r][col].abs().total_cmp(&m[s][col].abs()))
                .unwrap_or(col);
            m.swap(col, pivot);
            v.swap(col, pivot);
            let diag = m[col][col];
            for r in col + 1..N {
                let f = m[r][col] / diag;
                for j in col..N {
                    m[r][j] -= f * m[col][j];
                }
                v[r] -= f * v[col];
            }
        }
        for i in (0..N).rev() {
            let mut s = v[i];
            for j in i + 1..N {
                s -= m[i][j] * v[j];
            }
            v[i] = s / m[i][i];
        }
        p.c.iter().zip(&v).map(|(c, x)| c.as_f64() * x).sum::<f64>() + p.d.as_f64()
    }
}

/// The number of leading states outside the zero padding: the smallest `k` such that
/// every state `i ≥ k` has a zero row and column in `A` and zero `B` and `C` entries.
fn active_order<T: Float, const N: usize>(p: &StateSpaceParams<T, N>) -> usize {
    let zero = T::zero();
    let padded = |i: usize| {
        p.b[i] == zero
            && p.c[i] == zero
            && p.a[i].iter().all(|v| *v == zero)
            && p.a.iter().all(|row| row[i] == zero)
    };
    (0..N).rev().find(|&i| !padded(i)).map_or(0, |i| i + 1)
}

/// A compensator whose command passes through a [`StateSpaceFilter`] before it reaches the
/// plant, `u = F[ū]` (see the module docs): the inner compensator's configuration and the
/// filter. Its input, trigger, mode and telemetry are the inner compensator's (the
/// filtered command is the command itself).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prefiltered<C, T, const N: usize> {
    inner: C,
    filter: StateSpaceFilter<T, N>,
}

/// The state of a [`Prefiltered`]: the inner compensator's and the filter's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrefilteredState<S, T, const N: usize> {
    /// The inner compensator's state.
    pub inner: S,
    /// The filter's state.
    pub filter: [T; N],
    /// The last filtered command, held when the inner command is refused.
    pub last_command: T,
    /// Refused inner commands.
    pub fault: FaultState<T>,
}

/// The telemetry a [`Prefiltered`] appends to its inner compensator's.
pub const PREFILTER_FAULT_SIGNALS: [Signal; 2] =
    fault_signals("prefilter_fault", "prefilter_faults");

impl<S, T: Float, const N: usize> PrefilteredState<S, T, N> {
    /// The inner compensator's state `inner`, with the filter at rest.
    pub fn new(inner: S) -> Self {
        Self {
            inner,
            filter: [T::zero(); N],
            last_command: T::zero(),
            fault: FaultState::new(),
        }
    }
}

impl<C, T: Float, const N: usize> Prefiltered<C, T, N> {
    /// `inner` with its command filtered by `filter` (both already validated).
    pub const fn new(inner: C, filter: StateSpaceFilter<T, N>) -> Self {
        Self { inner, filter }
    }

    /// The inner compensator.
    pub fn inner(&self) -> &C {
        &self.inner
    }

    /// The filter.
    pub fn filter(&self) -> &StateSpaceFilter<T, N> {
        &self.filter
    }
}

impl<T: Float, C: Compensator<T>, const N: usize> Compensator<T> for Prefiltered<C, T, N> {
    type Input = C::Input;
    type State = PrefilteredState<C::State, T, N>;

    fn update(&self, state: &mut Self::State, input: C::Input) -> T {
        let command = self.inner.update(&mut state.inner, input);
        let y = self.filter.output(&state.filter, command);
        let mut next = state.filter;
        self.filter.advance(&mut next, command);
        // The interval a refused command spans is one trigger of the inner compensator;
        // the record has no rate check, so its value does not matter.
        let none = T::zero();
        if !command.is_finite() {
            state.fault.reject(FaultKind::NotFinite, none);
            return state.last_command;
        }
        if !(y.is_finite() && next.iter().all(|x| x.is_finite())) {
            state.fault.reject(FaultKind::Result, none);
            return state.last_command;
        }
        state.filter = next;
        state.last_command = y;
        state.fault.accept(command);
        y
    }

    fn trigger(&self) -> Trigger<T> {
        self.inner.trigger()
    }

    fn set_mode(&self, state: &mut Self::State, mode: Mode) {
        self.inner.set_mode(&mut state.inner, mode);
    }

    fn telemetry(&self, state: &Self::State, sink: &mut dyn FnMut(&Signal, T)) {
        self.inner.telemetry(&state.inner, sink);
        sink(&PREFILTER_FAULT_SIGNALS[0], state.fault.flag());
        sink(&PREFILTER_FAULT_SIGNALS[1], state.fault.count_value());
    }
}

/// Whether every eigenvalue of `a` lies strictly inside the unit circle (see the
/// module docs: repeated squaring until a power has an infinity norm below ½).
pub fn schur_stable<const N: usize>(a: &[[f64; N]; N]) -> bool {
    if N == 0 {
        return true;
    }
    let norm = |m: &[[f64; N]; N]| {
        m.iter()
            .map(|row| row.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let mut m = *a;
    for _ in 0..=64 {
        let n = norm(&m);
        if !n.is_finite() || n > 1e150 {
            return false;
        }
        if n < 0.5 {
            return true;
        }
        let mut sq = [[0.0f64; N]; N];
        for (row, src) in sq.iter_mut().zip(&m) {
            for (j, v) in row.iter_mut().enumerate() {
                *v = src.iter().zip(&m).map(|(x, r)| x * r[j]).sum();
            }
        }
        m = sq;
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn first_order<T: Float>(pole: f64, gain: f64) -> StateSpaceFilter<T, 1> {
        StateSpaceFilter::new(StateSpaceParams {
            a: [[T::of(pole)]],
            b: [T::one()],
            c: [T::of(gain)],
            d: T::zero(),
        })
        .unwrap()
    }

    #[test]
    fn refuses_non_finite_entries_by_name() {
        let good = StateSpaceParams::<f64, 2> {
            a: [[0.5, 0.1], [0.0, 0.2]],
            b: [1.0, 0.0],
            c: [1.0, 1.0],
            d: 0.0,
        };
        assert!(StateSpaceFilter::new(good).is_ok());
        let mut p = good;
        p.a[1][0] = f64::NAN;
        assert_eq!(StateSpaceFilter::new(p).unwrap_err().field(), "a");
        let mut p = good;
        p.b[1] = f64::INFINITY;
        assert_eq!(StateSpaceFilter::new(p).unwrap_err().field(), "b");
        let mut p = good;
        p.c[0] = f64::NEG_INFINITY;
        assert_eq!(StateSpaceFilter::new(p).unwrap_err().field(), "c");
        let mut p = good;
        p.d = f64::NAN;
        assert_eq!(StateSpaceFilter::new(p).unwrap_err().field(), "d");
    }

    /// `T · blockdiag(r R(θ), x) · T⁻¹` with a non-normal `T`: eigenvalues `r e^{±jθ}`, `x`.
    fn similar(r: f64, th: f64, x: f64) -> [[f64; 3]; 3] {
        let d = [
            [r * th.cos(), -r * th.sin(), 0.0],
            [r * th.sin(), r * th.cos(), 0.0],
            [0.0, 0.0, x],
        ];
        // T = [[1, 3, −2], [0, 1, 5], [0, 0, 1]], T⁻¹ = [[1, −3, 17], [0, 1, −5], [0, 0, 1]].
        let t = [[1.0, 3.0, -2.0], [0.0, 1.0, 5.0], [0.0, 0.0, 1.0]];
        let ti = [[1.0, -3.0, 17.0], [0.0, 1.0, -5.0], [0.0, 0.0, 1.0]];
        let mul = |a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]| {
            let mut c = [[0.0; 3]; 3];
            for i in 0..3 {
                for j in 0..3 {
                    c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
                }
            }
            c
        };
        mul(&mul(&t, &d), &ti)
    }

    #[test]
    fn stability_boundary_is_the_unit_circle() {
        // Lightly damped oscillators just inside and just outside the circle, and a
        // pole exactly on it.
        for (r, stable) in [(0.99999, true), (1.00001, false), (1.0, false), (0.0, true)] {
            let th = 0.006f64;
            let a = [[r * th.cos(), -r * th.sin()], [r * th.sin(), r * th.cos()]];
            assert_eq!(schur_stable(&a), stable, "r = {r}");
        }
        assert!(schur_stable(&similar(0.999, 0.3, -0.999)));
        assert!(!schur_stable(&similar(0.999, 0.3, -1.001)));
        assert!(!schur_stable(&similar(1.0 + 1e-9, 2.0, 0.5)));
        // The empty filter is stable.
        assert!(schur_stable::<0>(&[]));
    }

    /// Ten clustered eigenvalues near 1 (the case that fools coefficient tests): a
    /// lower-triangular chain with diagonal 0.999, 0.998, … 0.990.
    #[test]
    fn clustered_eigenvalues_near_one_are_stable() {
        let mut a = [[0.0; 10]; 10];
        for i in 0..10 {
            a[i][i] = 0.999 - 0.001 * i as f64;
            if i > 0 {
                a[i][i - 1] = 0.01;
            }
        }
        assert!(schur_stable(&a));
        a[9][9] = 1.0;
        assert!(!schur_stable(&a));
    }

    #[test]
    fn refuses_an_unstable_filter() {
        let p = StateSpaceParams::<f32, 1> {
            a: [[1.0]],
            b: [1.0],
            c: [1.0],
            d: 0.0,
        };
        let e = StateSpaceFilter::new(p).unwrap_err();
        assert_eq!(e.field(), "a");
    }

    proptest! {
        /// The verdict agrees with the eigenvalues of random non-normal matrices built
        /// from known eigenvalues.
        #[test]
        fn stability_agrees_with_known_eigenvalues(
            r1 in 0.0f64..1.5, th in 0.0f64..3.1, x in -1.5f64..1.5,
        ) {
            let inside = r1 < 1.0 && x.abs() < 1.0;
            // Stay away from the boundary, where rounding decides.
            prop_assume!((r1 - 1.0).abs() > 1e-6 && (x.abs() - 1.0).abs() > 1e-6);
            prop_assert_eq!(schur_stable(&similar(r1, th, x)), inside);
        }

        /// The filter is linear: the response to a sum is the sum of the responses.
        #[test]
        fn filter_is_linear(u in proptest::collection::vec(-10.0f64..10.0, 20),
                            v in proptest::collection::vec(-10.0f64..10.0, 20)) {
            let f = StateSpaceFilter::new(StateSpaceParams::<f64, 2> {
                a: [[1.2, -0.5], [1.0, 0.0]],
                b: [1.0, 0.0],
                c: [0.3, 0.2],
                d: 0.1,
            }).unwrap();
            let (mut xu, mut xv, mut xs) = ([0.0; 2], [0.0; 2], [0.0; 2]);
            for (a, b) in u.iter().zip(&v) {
                let yu = f.step(&mut xu, *a);
                let yv = f.step(&mut xv, *b);
                let ys = f.step(&mut xs, a + b);
                prop_assert!((ys - yu - yv).abs() < 1e-9);
            }
        }
    }

    /// Impulse response of a first-order filter against its closed form `g p^{k−1}`, and
    /// the DC gain `g / (1 − p)`; f32 and f64 through one helper.
    fn first_order_response<T: Float>() -> f64 {
        let (p, g) = (0.8, 0.5);
        let f = first_order::<T>(p, g);
        let mut x = [T::zero()];
        let mut worst: f64 = 0.0;
        for k in 0..30 {
            let u = if k == 0 { T::one() } else { T::zero() };
            let y = f.step(&mut x, u).as_f64();
            let want = if k == 0 { 0.0 } else { g * p.powi(k - 1) };
            worst = worst.max((y - want).abs());
        }
        assert!((f.dc_gain() - g / (1.0 - p)).abs() < 1e-6);
        worst
    }

    #[test]
    fn impulse_response_and_dc_gain_f32_f64() {
        assert!(first_order_response::<f64>() < 1e-15);
        assert!(first_order_response::<f32>() < 1e-6);
    }

    #[test]
    fn dc_gain_is_the_steady_state() {
        // Second order with a zero and feedthrough; run a unit step to steady state.
        let f = StateSpaceFilter::new(StateSpaceParams::<f64, 2> {
            a: [[1.5, -0.7], [1.0, 0.0]],
            b: [1.0, 0.0],
            c: [0.4, -0.1],
            d: 0.25,
        })
        .unwrap();
        let mut x = [0.0; 2];
        let mut y = 0.0;
        for _ in 0..2000 {
            y = f.step(&mut x, 1.0);
        }
        assert!((y - f.dc_gain()).abs() < 1e-12, "{y} vs {}", f.dc_gain());
        // (0.4 − 0.1)/(1 − 1.5 + 0.7) + 0.25 = 0.3/0.2 + 0.25
        assert!((f.dc_gain() - 1.75).abs() < 1e-12);
        assert!(!f.is_strictly_proper());
    }

    /// The prefiltered command is the filter's response to the inner command, sample for
    /// sample, and the inner compensator runs exactly as alone (a PI inside, f32 and f64
    /// through one helper).
    fn prefiltered_gap<T: Float>() -> f64 {
        use crate::pi::{PiConfig, PiParams, PiState};
        use crate::{Measurement, Setpoint, VelocityInput};
        let pi = PiConfig::new(PiParams {
            kp: T::of(0.11),
            ki: T::of(0.88),
            inertia: T::of(0.0022),
            sample_time: T::of(1e-3),
            output_limit: T::infinity(),
        })
        .unwrap();
        let f = StateSpaceFilter::new(StateSpaceParams::<T, 2> {
            a: [[T::of(1.5), T::of(-0.7)], [T::one(), T::zero()]],
            b: [T::one(), T::zero()],
            c: [T::of(0.4), T::of(-0.1)],
            d: T::of(0.25),
        })
        .unwrap();
        let composed = Prefiltered::new(pi, f);
        assert_eq!(composed.trigger(), Trigger::Period(T::of(1e-3)));
        let mut state = PrefilteredState::new(PiState::default());
        let mut alone = PiState::default();
        let mut x = [T::zero(); 2];
        let mut worst: f64 = 0.0;
        for k in 0..500 {
            let t = k as f64 * 1e-3;
            let input = VelocityInput::new(
                Setpoint {
                    velocity: T::of(10.0 * (3.0 * t).sin()),
                    acceleration: T::of(30.0 * (3.0 * t).cos()),
                },
                Measurement {
                    position: T::zero(),
                    velocity: T::of(9.0 * (3.0 * t).sin()),
                },
            );
            let u = composed.update(&mut state, input);
            let bar = pi.update(&mut alone, input);
            // By hand: y = C x + D ū, then x ← A x + B ū.
            let p = f.params();
            let want = p.c[0] * x[0] + p.c[1] * x[1] + p.d * bar;
            x = [p.a[0][0] * x[0] + p.a[0][1] * x[1] + p.b[0] * bar, x[0]];
            assert_eq!(state.inner, alone);
            worst = worst.max((u - want).abs().as_f64());
        }
        let mut names = std::vec::Vec::new();
        composed.telemetry(&state, &mut |s, _| names.push(s.name));
        assert_eq!(
            names,
            [
                "integral",
                "saturated",
                "fault",
                "faults",
                "prefilter_fault",
                "prefilter_faults"
            ]
        );
        worst
    }

    #[test]
    fn prefiltered_command_is_the_filtered_inner_command() {
        assert!(prefiltered_gap::<f64>() < 1e-12);
        assert!(prefiltered_gap::<f32>() < 1e-4);
    }

    /// A dense stable filter of order `M` from the seed's entries, padded with zeros to `N`
    /// states, and the same filter unpadded.
    fn padded_pair<T: Float, const M: usize, const N: usize>(
        entries: &[f64],
    ) -> (StateSpaceFilter<T, M>, StateSpaceFilter<T, N>) {
        let mut small = StateSpaceParams::<T, M>::default();
        let mut big = StateSpaceParams::<T, N>::default();
        let mut e = entries.iter().cycle();
        let mut next = |scale: f64| T::of(scale * e.next().copied().unwrap_or(0.5));
        // Entries of A below 0.9 / M in magnitude: ‖A‖∞ < 0.9, so the filter is stable.
        for i in 0..M {
            for j in 0..M {
                small.a[i][j] = next(0.9 / M as f64);
                big.a[i][j] = small.a[i][j];
            }
            small.b[i] = next(1.0);
            small.c[i] = next(1.0);
            big.b[i] = small.b[i];
            big.c[i] = small.c[i];
        }
        small.d = next(1.0);
        big.d = small.d;
        (
            StateSpaceFilter::new(small).unwrap(),
            StateSpaceFilter::new(big).unwrap(),
        )
    }

    /// The padded filter computes its active block only: its outputs are the unpadded
    /// filter's bit for bit, and its padded states stay exactly zero.
    fn padded_runs_as_unpadded<T: Float, const M: usize, const N: usize>(
        entries: &[f64],
        inputs: &[f64],
    ) {
        let (small, big) = padded_pair::<T, M, N>(entries);
        assert_eq!(small.active_order(), M);
        assert_eq!(big.active_order(), M);
        assert_eq!(big.order(), N);
        let (mut xs, mut xb) = ([T::zero(); M], [T::zero(); N]);
        for (k, &u) in inputs.iter().enumerate() {
            let u = T::of(u);
            let (ys, yb) = (small.step(&mut xs, u), big.step(&mut xb, u));
            assert_eq!(ys.as_f64().to_bits(), yb.as_f64().to_bits(), "sample {k}");
            assert_eq!(xs[..], xb[..M], "sample {k}");
            assert!(xb[M..].iter().all(|x| *x == T::zero()), "sample {k}");
        }
    }

    #[test]
    fn active_order_is_the_order_before_the_zero_padding() {
        let mut p = StateSpaceParams::<f64, 4>::default();
        assert_eq!(StateSpaceFilter::new(p).unwrap().active_order(), 0);
        p.a[0][0] = 0.5;
        assert_eq!(StateSpaceFilter::new(p).unwrap().active_order(), 1);
        // A zero state before a non-zero one is not padding: only the tail is skipped.
        p.c[2] = 1.0;
        assert_eq!(StateSpaceFilter::new(p).unwrap().active_order(), 3);
        // A state read by an earlier one (a column entry) is active.
        let mut p = StateSpaceParams::<f64, 4>::default();
        p.a[0][3] = 0.1;
        assert_eq!(StateSpaceFilter::new(p).unwrap().active_order(), 4);
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 64,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_f11e),
            ..ProptestConfig::default()
        })]

        #[test]
        fn a_padded_filter_runs_as_the_unpadded_one(
            entries in proptest::collection::vec(-1.0f64..1.0, 31),
            inputs in proptest::collection::vec(-10.0f64..10.0, 40),
        ) {
            padded_runs_as_unpadded::<f64, 1, 10>(&entries, &inputs);
            padded_runs_as_unpadded::<f64, 5, 10>(&entries, &inputs);
            padded_runs_as_unpadded::<f64, 8, 10>(&entries, &inputs);
            // Beyond the copies of constant size: the full loops, with exact zeros.
            padded_runs_as_unpadded::<f64, 9, 10>(&entries, &inputs);
            padded_runs_as_unpadded::<f32, 3, 10>(&entries, &inputs);
            padded_runs_as_unpadded::<f32, 5, 6>(&entries, &inputs);
        }
    }

    /// A compensator that does not protect itself: its command is its input's velocity.
    struct Raw;
    impl Compensator<f64> for Raw {
        type Input = f64;
        type State = ();
        fn update(&self, _: &mut (), input: f64) -> f64 {
            input
        }
        fn trigger(&self) -> Trigger<f64> {
            Trigger::Period(1e-3)
        }
        fn telemetry(&self, _: &(), _: &mut dyn FnMut(&Signal, f64)) {}
    }

    /// The composition refuses a non-finite inner command: the filtered command is held,
    /// the filter state untouched, and the next finite command is filtered as if the
    /// refused ones had not come.
    #[test]
    fn prefiltered_refuses_a_non_finite_inner_command() {
        let f = first_order::<f64>(0.5, 1.0);
        let c = Prefiltered::new(Raw, f);
        let mut s = PrefilteredState::new(());
        let mut alone = [0.0];
        let mut want = 0.0;
        for (k, x) in [1.0, 2.0, f64::NAN, f64::INFINITY, 3.0, 1e308, -1e308, 4.0]
            .into_iter()
            .enumerate()
        {
            let y = c.update(&mut s, x);
            if x.is_finite() {
                want = f.step(&mut alone, x);
            }
            assert_eq!(y, want, "sample {k}");
        }
        assert_eq!(s.fault.count, 2);
    }
}
