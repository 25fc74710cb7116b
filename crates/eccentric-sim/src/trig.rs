//! `sin x` and `cos x` together, for the plants' position-periodic terms.
//!
//! The simulators evaluate a harmonic disturbance at every stage of every integration
//! step, one `sin_cos` of the shaft angle each ([`crate::disturbance::HarmonicSeries`],
//! and the rig's normal force `ρ(x)` with its slope, [`crate::plant::EccentricRig`]);
//! the C library's `sincos` took 137–226 instructions a call there (callgrind; it saves
//! and restores the rounding mode each call), a fifth of `eccentric reproduce`. The shaft
//! angles are moderate (a few thousand radians in the longest run), where a short
//! reduction is exact enough:
//!
//! ```text
//! k = nearest integer to x · 2/π,    r = ((x − k P1) − k P2) − k P3 ∈ [−π/4, π/4]
//! ```
//!
//! with `P1 + P2 + P3 = π/2` to about 1e-37, `P1` and `P2` of 33 significant bits (so
//! that `k P1` and `k P2` are exact for `|k| < 2²⁰`, and `x − k P1` is exact by Sterbenz's
//! lemma), then the Taylor polynomials of `sin r` (to `r¹⁵`) and `cos r` (to `r¹⁶`), whose
//! first omitted terms are below `6·10⁻¹⁷ |r|` and about `2.0·10⁻¹⁸` on `|r| ≤ π/4`, and
//! the quadrant `k mod 4`. The constants are `π/2` split from its decimal expansion in
//! exact rational arithmetic, the coefficients `±1/n!` rounded once. Beyond `|x| = 2²⁰`
//! and for a non-finite `x` the library's `sin_cos` is used; `±0` gives `(±0, 1)`, the
//! library's values, with the sign kept. Of the crates, `libm`'s `sincos` (a port of
//! musl's) was measured: 127 instructions a call in `rep-fig5`, 1 % of that run saved,
//! against this one's 4 %.
//!
//! **Accuracy.** Within 1.2·10⁻¹⁶ (a unit in the last place of a value near 1) of the
//! library's values, which are within about half a unit of the truth, for `|x| ≤ 10⁴`
//! (the longest shipped run turns about 1.5 thousand radians); within 2.3·10⁻¹⁶ up to
//! `2²⁰`, where the rounding of `r`'s second difference adds a unit (a reduction in
//! double-double arithmetic would remove it; no run needs it). Tested over a million
//! arguments a scale with a fixed seed, near the multiples of `π/4` where the quadrants
//! meet (up to ±3142 rad), and at the range's ends. The values differ from the library's
//! in the last bit now and then, so a simulation's traces differ from a build with the
//! library's `sin_cos` in their last digits, not in their accuracy.

/// `π/2` to 33 significant bits.
const PIO2_1: f64 = 1.5707963267341256;
/// The next 33 bits of `π/2`.
const PIO2_2: f64 = 6.077100506303966e-11;
/// The rest of `π/2`, rounded.
const PIO2_3: f64 = 2.0222662487959506e-21;
/// `1.5 · 2⁵²`: `(y + SHIFT) − SHIFT` is `y` rounded to the nearest integer for
/// `|y| < 2⁵¹`.
const SHIFT: f64 = 6_755_399_441_055_744.0;
/// The largest `|x|` reduced here: `|k| ≤ 2²⁰ · 2/π < 2²⁰`.
const RANGE: f64 = 1_048_576.0;

/// `(sin x, cos x)`, in about a quarter of the C library's instructions for `|x| ≤ 2²⁰`
/// (the module's note gives the method and its accuracy).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // The polynomial would give `sin(−0) = +0`: a zero is its own sine, exactly.
    if x == 0.0 {
        return (x, 1.0);
    }
    // A NaN goes to the library too.
    if x.abs() > RANGE || x.is_nan() {
        return x.sin_cos();
    }
    let k = (x * core::f64::consts::FRAC_2_PI + SHIFT) - SHIFT;
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    let z = r * r;
    let s = r + r * z * sin_tail(z);
    let c = 1.0 - (0.5 * z - z * z * cos_tail(z));
    // `k` is an integer below 2²⁰ in magnitude: the cast is exact.
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// `(sin r − r)/r³` as a polynomial in `z = r²`: `−1/3! + z/5! − … − z⁶/15!`.
#[inline]
fn sin_tail(z: f64) -> f64 {
    const S: [f64; 7] = [
        -1.0 / 6.0,
        1.0 / 120.0,
        -1.0 / 5040.0,
        1.0 / 362_880.0,
        -1.0 / 39_916_800.0,
        1.0 / 6_227_020_800.0,
        -1.0 / 1_307_674_368_000.0,
    ];
    estrin(&S, z)
}

/// `(cos r − 1 + r²/2)/r⁴` as a polynomial in `z = r²`: `1/4! − z/6! + … + z⁶/16!`.
#[inline]
fn cos_tail(z: f64) -> f64 {
    const C: [f64; 7] = [
        1.0 / 24.0,
        -1.0 / 720.0,
        1.0 / 40_320.0,
        -1.0 / 3_628_800.0,
        1.0 / 479_001_600.0,
        -1.0 / 87_178_291_200.0,
        1.0 / 20_922_789_888_000.0,
    ];
    estrin(&C, z)
}

/// `p[0] + p[1] z + … + p[6] z⁶` by Estrin's scheme: the pairs `p[2i] + p[2i+1] z` at
/// once, then combined with `z²` and `z⁴`. Three multiply–add levels deep instead of
/// Horner's six: an integration step waits for each evaluation of its right-hand side,
/// so the polynomial's latency, not its instruction count, is what the caller sees
/// (the terms beyond the first two are below `z²/5! ≤ 3.2·10⁻³` of the sum, so the
/// order of the additions moves the tail by far less than a unit of the result; the
/// result itself, rounded once more, differs from Horner's by a unit for about 1 %
/// of arguments, equally close to the library's).
#[inline]
fn estrin(p: &[f64; 7], z: f64) -> f64 {
    let z2 = z * z;
    let z4 = z2 * z2;
    let a = p[0] + p[1] * z;
    let b = p[2] + p[3] * z;
    let c = p[4] + p[5] * z;
    (a + z2 * b) + z4 * (c + z2 * p[6])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The largest difference from the library's `sin_cos` over `xs`.
    fn worst(xs: impl Iterator<Item = f64>) -> (f64, f64) {
        let mut w = (0.0f64, f64::NAN);
        for x in xs {
            let (s, c) = sin_cos(x);
            let (rs, rc) = x.sin_cos();
            let d = (s - rs).abs().max((c - rc).abs());
            if d > w.0 {
                w = (d, x);
            }
        }
        w
    }

    #[test]
    fn within_a_unit_in_the_last_place_of_the_library_over_a_million_arguments() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        // Shaft angles of every scale: up to 10 and 10⁴ rad (the longest shipped run
        // turns about 1.5 thousand), and to the range's end, where the reduction's rounding
        // is a unit of `r` more.
        for (scale, bound) in [(10.0, 1.2e-16), (1e4, 1.2e-16), (RANGE, 2.3e-16)] {
            let (d, x) = worst((0..1_000_000).map(|_| rng.random_range(-scale..=scale)));
            assert!(d <= bound, "{d:e} at x = {x}");
        }
    }

    #[test]
    fn where_the_quadrants_meet_and_at_the_ends_of_the_range() {
        let near = (-4000..=4000).flat_map(|k| {
            let q = f64::from(k) * core::f64::consts::FRAC_PI_4;
            [q.next_down(), q, q.next_up(), q + 1e-9, q - 1e-9]
        });
        let (d, x) = worst(near.chain([
            0.0,
            -0.0,
            1e-300,
            RANGE,
            -RANGE,
            RANGE.next_down(),
            core::f64::consts::FRAC_PI_2 * 667_544.0,
        ]));
        assert!(d <= 2.3e-16, "{d:e} at x = {x}");
        for z in [0.0f64, -0.0] {
            let (s, c) = sin_cos(z);
            assert_eq!((s.to_bits(), c), (z.to_bits(), 1.0), "the sign of {z}");
        }
    }

    #[test]
    fn beyond_the_range_and_for_non_finite_arguments_the_library_decides() {
        for x in [
            RANGE.next_up(),
            -2e6,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            let (s, c) = sin_cos(x);
            let (rs, rc) = x.sin_cos();
            assert_eq!(
                (s.to_bits(), c.to_bits()),
                (rs.to_bits(), rc.to_bits()),
                "{x}"
            );
        }
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
    }

    /// The split of `π/2`: `P1`, `P2` of 33 significant bits, and their sum with `P3`
    /// `π/2` to far below a unit of `f64`.
    #[test]
    fn the_split_of_half_pi() {
        for p in [PIO2_1, PIO2_2] {
            assert_eq!(
                p.to_bits() & ((1 << 20) - 1),
                0,
                "{p:e} has more than 33 bits"
            );
        }
        assert_eq!(PIO2_1 + PIO2_2, core::f64::consts::FRAC_PI_2);
        // The tail below f64's π/2, as FRAC_PI_2 leaves it: π/2 − fl(π/2) ≈ 6.123e-17.
        let tail = (PIO2_1 - core::f64::consts::FRAC_PI_2) + PIO2_2 + PIO2_3;
        assert!((tail - 6.123_233_995_736_766e-17).abs() < 1e-30, "{tail:e}");
    }
}
