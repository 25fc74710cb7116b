//! The LTI toolkit against golden values from mpmath at 60 digits
//! (`tests/golden/lti_golden.json`, written by `tests/golden/lti_golden.py`, whose
//! header says how it was run and defines each condition number).
//!
//! Each quantity is checked to a tolerance `C · u · condition` (roots, matrices) or
//! `C · u · scale` (responses: the value times its condition number, so that a zero
//! response must come out exactly), with `u = 2⁻⁵³`, the condition number or scale
//! computed by the reference for that value, and the constant `C` stated below per
//! quantity; a root of multiplicity `m` to `C · u^{1/m} · condition`. Backward errors need no reference and are checked
//! absolutely. Run with `--nocapture` to see the worst ratio of each check.

use eccentric_design::lti::{
    DiscreteStateSpace, LtiError, Polynomial, Stability, StateSpace, TransferFunction,
};
use nalgebra::{Complex, DMatrix};
use serde::Deserialize;

const U: f64 = f64::EPSILON / 2.0;

/// Roots, poles and zeros of a polynomial of degree `n`:
/// `|r − r*| ≤ ROOTS_PER_DEGREE · n · u^{1/m} · cond` (Horner's rule, which decides
/// where Newton's polishing stops, errs by up to `2n u` relative).
const ROOTS_PER_DEGREE: f64 = 8.0;
/// The componentwise backward error of every computed root, `|p(r)| / Σ|a_j||r|^j`
/// (numpy's `roots` reaches 3e-13 on the cases).
const ROOT_BACKWARD_ERROR: f64 = 1e-13;
/// Eigenvalues of state spaces: `|λ − λ*| ≤ EIGENVALUES · u^{1/m} · cond`.
const EIGENVALUES: f64 = 64.0;
/// Frequency responses and DC gains (transfer functions and state spaces).
const RESPONSES: f64 = 64.0;
/// Zero-, first-order hold and Tustin matrices, normwise against the largest entry.
const DISCRETISATIONS: f64 = 64.0;
/// State space → transfer function: the frequency response of the result against
/// the state space's, relative, at most `max(1e-8, SS2TF · u · cond)`.
const SS2TF_FLOOR: f64 = 1e-8;
const SS2TF: f64 = 1024.0;

#[derive(Deserialize)]
struct Golden {
    marginal_tolerance: f64,
    polynomials: Vec<PolyCase>,
    transfer_functions: Vec<TfCase>,
    state_spaces: Vec<SsCase>,
}

#[derive(Deserialize)]
struct RootRef {
    value: [f64; 2],
    multiplicity: i32,
    condition: f64,
}

#[derive(Deserialize)]
struct PolyCase {
    name: String,
    coefficients: Vec<f64>,
    roots: Vec<RootRef>,
}

/// A reference value with its absolute error scale (the value times its condition).
#[derive(Deserialize)]
struct Value {
    value: [f64; 2],
    scale: f64,
}

#[derive(Deserialize)]
struct TfResponse {
    omega: f64,
    value: [f64; 2],
    scale: f64,
}

#[derive(Deserialize)]
struct Response {
    omega: f64,
    response: Vec<Vec<Value>>,
}

#[derive(Deserialize)]
struct Matrices {
    a: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
    c: Vec<Vec<f64>>,
    d: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
struct Discrete {
    #[serde(flatten)]
    m: Matrices,
    condition: f64,
    stability: String,
    frequency_response: Vec<Response>,
    dc_gain: Option<Vec<Vec<Value>>>,
    tf_scale: Option<Vec<f64>>,
}

#[derive(Deserialize)]
struct TfCase {
    name: String,
    num: Vec<f64>,
    den: Vec<f64>,
    sample_time: f64,
    poles: Vec<RootRef>,
    zeros: Vec<RootRef>,
    stability: String,
    frequency_response: Vec<TfResponse>,
    dc_gain: Option<f64>,
    realisation: Matrices,
    realisation_response: Vec<Response>,
    zoh: Discrete,
    foh: Discrete,
    tustin: Discrete,
}

#[derive(Deserialize)]
struct SsCase {
    name: String,
    #[serde(flatten)]
    m: Matrices,
    sample_time: f64,
    poles: Vec<RootRef>,
    stability: String,
    frequency_response: Vec<Response>,
    dc_gain: Option<Vec<Vec<Value>>>,
    tf_scale: Vec<Vec<Vec<f64>>>,
    zoh: Discrete,
    foh: Discrete,
    tustin: Discrete,
}

fn golden() -> Golden {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/lti_golden.json");
    serde_json::from_str(&std::fs::read_to_string(path).expect("the golden file is checked in"))
        .expect("the golden file parses")
}

fn c(v: [f64; 2]) -> Complex<f64> {
    Complex::new(v[0], v[1])
}

impl Matrices {
    /// The matrices with their shapes from `d` (p × m) and `a` (n × n), so that empty
    /// rows (order 0) are shaped right.
    fn dims(&self) -> (usize, usize, usize) {
        (self.a.len(), self.d[0].len(), self.d.len())
    }
    fn parts(&self) -> [DMatrix<f64>; 4] {
        let (n, m, p) = self.dims();
        let build =
            |rows: &[Vec<f64>], r: usize, k: usize| DMatrix::from_fn(r, k, |i, j| rows[i][j]);
        [
            build(&self.a, n, n),
            build(&self.b, n, m),
            build(&self.c, p, n),
            build(&self.d, p, m),
        ]
    }
    fn continuous(&self) -> StateSpace {
        let [a, b, c, d] = self.parts();
        StateSpace::new(a, b, c, d).unwrap()
    }
    fn discrete(&self, h: f64) -> DiscreteStateSpace {
        let [a, b, c, d] = self.parts();
        DiscreteStateSpace::new(a, b, c, d, h).unwrap()
    }
}

/// The worst ratio error / tolerance of a check, with the case it came from.
struct Worst {
    what: &'static str,
    ratio: f64,
    case: String,
    failures: Vec<String>,
}

impl Worst {
    fn new(what: &'static str) -> Self {
        Worst {
            what,
            ratio: 0.0,
            case: String::new(),
            failures: Vec::new(),
        }
    }
    fn check(&mut self, case: &str, err: f64, tol: f64, detail: impl FnOnce() -> String) {
        let ratio = if tol > 0.0 {
            err / tol
        } else if err == 0.0 {
            0.0
        } else {
            f64::INFINITY
        };
        if ratio > self.ratio || ratio.is_nan() {
            self.ratio = ratio;
            self.case = case.to_string();
        }
        if ratio.is_nan() || ratio > 1.0 {
            self.failures.push(format!(
                "{case}: {} (error {err:e}, tolerance {tol:e})",
                detail()
            ));
        }
    }
    fn finish(self) {
        println!(
            "{}: worst error / tolerance = {:.3e} ({})",
            self.what, self.ratio, self.case
        );
        assert!(
            self.failures.is_empty(),
            "{}: {} failures:\n{}",
            self.what,
            self.failures.len(),
            self.failures.join("\n")
        );
    }
}

/// Pairs computed values with reference values (greedy, nearest first) and checks
/// each against its tolerance.
fn match_values(worst: &mut Worst, case: &str, got: &[Complex<f64>], want: &[RootRef], scale: f64) {
    if got.len() != want.len() {
        worst.check(case, f64::INFINITY, 1.0, || {
            format!("{} values for {} references", got.len(), want.len())
        });
        return;
    }
    let mut used = vec![false; got.len()];
    for w in want {
        let target = c(w.value);
        let (k, dist) = got
            .iter()
            .enumerate()
            .filter(|(k, _)| !used[*k])
            .map(|(k, g)| (k, (g - target).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        used[k] = true;
        let tol = scale * U.powf(1.0 / w.multiplicity as f64) * w.condition;
        worst.check(case, dist, tol, || {
            format!("{target} computed as {}", got[k])
        });
    }
}

/// Double-double arithmetic for residuals: `p(r)` to about 1e-30 relative to
/// `Σ|a_j||r|^j`, so the backward error measured is the roots', not the evaluation's.
#[derive(Clone, Copy)]
struct Dd(f64, f64);

impl Dd {
    fn two_sum(a: f64, b: f64) -> Dd {
        let s = a + b;
        let bb = s - a;
        Dd(s, (a - (s - bb)) + (b - bb))
    }
    fn add(self, o: Dd) -> Dd {
        let s = Dd::two_sum(self.0, o.0);
        let lo = s.1 + self.1 + o.1;
        Dd::two_sum(s.0, lo)
    }
    fn mul(self, o: Dd) -> Dd {
        let p = self.0 * o.0;
        let e = self.0.mul_add(o.0, -p) + self.0 * o.1 + self.1 * o.0;
        Dd::two_sum(p, e)
    }
    fn neg(self) -> Dd {
        Dd(-self.0, -self.1)
    }
}

fn backward_error(coefficients: &[f64], r: Complex<f64>) -> f64 {
    let (mut re, mut im) = (Dd(0.0, 0.0), Dd(0.0, 0.0));
    let (xr, xi) = (Dd(r.re, 0.0), Dd(r.im, 0.0));
    let mut scale = 0.0;
    for a in coefficients {
        let nre = re.mul(xr).add(im.mul(xi).neg()).add(Dd(*a, 0.0));
        let nim = re.mul(xi).add(im.mul(xr));
        re = nre;
        im = nim;
        scale = scale * r.norm() + a.abs();
    }
    let value = (re.0 + re.1).hypot(im.0 + im.1);
    if scale == 0.0 { 0.0 } else { value / scale }
}

fn verdict(s: &Stability) -> &'static str {
    match s {
        Stability::Stable => "stable",
        Stability::Marginal { .. } => "marginal",
        Stability::Unstable { .. } => "unstable",
    }
}

#[test]
fn the_golden_file_uses_the_toolkit_tolerance() {
    assert_eq!(
        golden().marginal_tolerance,
        eccentric_design::lti::MARGINAL_TOLERANCE
    );
}

#[test]
fn polynomial_roots_against_mpmath() {
    let g = golden();
    let mut forward = Worst::new("polynomial roots, forward error");
    let mut backward = Worst::new("polynomial roots, backward error");
    for case in &g.polynomials {
        let p = Polynomial::new(&case.coefficients);
        let roots = p.roots().unwrap_or_else(|e| panic!("{}: {e}", case.name));
        let scale = ROOTS_PER_DEGREE * p.degree() as f64;
        match_values(&mut forward, &case.name, &roots, &case.roots, scale);
        for r in &roots {
            let be = backward_error(p.coefficients(), *r);
            backward.check(&case.name, be, ROOT_BACKWARD_ERROR, || format!("root {r}"));
        }
        // Real polynomial: the roots come in exact conjugate pairs.
        for r in roots.iter().filter(|r| r.im != 0.0) {
            assert!(
                roots.contains(&r.conj()),
                "{}: {r} without its conjugate",
                case.name
            );
        }
    }
    forward.finish();
    backward.finish();
}

#[test]
fn transfer_functions_against_mpmath() {
    let g = golden();
    let mut roots = Worst::new("transfer function poles and zeros");
    let mut response = Worst::new("transfer function frequency responses");
    for case in &g.transfer_functions {
        let tf = TransferFunction::new(&case.num, &case.den).unwrap();
        let name = &case.name;
        let per = |p: &Polynomial| ROOTS_PER_DEGREE * p.degree() as f64;
        match_values(
            &mut roots,
            name,
            &tf.poles().unwrap(),
            &case.poles,
            per(tf.den()),
        );
        match_values(
            &mut roots,
            name,
            &tf.zeros().unwrap(),
            &case.zeros,
            per(tf.num()),
        );
        assert_eq!(verdict(&tf.stability().unwrap()), case.stability, "{name}");
        assert_eq!(
            tf.is_stable().unwrap(),
            case.stability == "stable",
            "{name}"
        );
        for fr in &case.frequency_response {
            let got = tf.frequency_response(fr.omega);
            let want = c(fr.value);
            let tol = RESPONSES * U * fr.scale;
            response.check(name, (got - want).norm(), tol, || {
                format!("at {} rad/s", fr.omega)
            });
        }
        match case.dc_gain {
            Some(k) => response.check(name, (tf.dc_gain() - k).abs(), 2.0 * U * k.abs(), || {
                "DC gain".into()
            }),
            None => assert!(!tf.dc_gain().is_finite(), "{name}: a pole at the origin"),
        }
    }
    roots.finish();
    response.finish();
}

#[test]
fn realisations_are_the_documented_controllable_canonical_form() {
    for case in &golden().transfer_functions {
        let ss = TransferFunction::new(&case.num, &case.den)
            .unwrap()
            .to_state_space()
            .unwrap();
        let [a, b, c, d] = case.realisation.parts();
        assert_eq!(
            (ss.a(), ss.b(), ss.c(), ss.d()),
            (&a, &b, &c, &d),
            "{}",
            case.name
        );
    }
}

/// Checks `got` against a reference response matrix entry by entry.
fn check_response(
    worst: &mut Worst,
    case: &str,
    what: &str,
    got: &DMatrix<Complex<f64>>,
    want: &[Vec<Value>],
) {
    for (i, row) in want.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            let w = c(v.value);
            let tol = RESPONSES * U * v.scale;
            worst.check(case, (got[(i, j)] - w).norm(), tol, || {
                format!("{what} ({i}, {j})")
            });
        }
    }
}

fn to_complex(m: &DMatrix<f64>) -> DMatrix<Complex<f64>> {
    m.map(|v| Complex::new(v, 0.0))
}

#[test]
fn state_spaces_against_mpmath() {
    let g = golden();
    let mut poles = Worst::new("state-space poles");
    let mut response = Worst::new("state-space frequency responses and DC gains");
    for case in &g.state_spaces {
        let ss = case.m.continuous();
        let name = &case.name;
        match_values(
            &mut poles,
            name,
            &ss.poles().unwrap(),
            &case.poles,
            EIGENVALUES,
        );
        assert_eq!(verdict(&ss.stability().unwrap()), case.stability, "{name}");
        for fr in &case.frequency_response {
            let got = ss.frequency_response(fr.omega);
            check_response(
                &mut response,
                name,
                &format!("at {} rad/s", fr.omega),
                &got,
                &fr.response,
            );
        }
        match (&case.dc_gain, ss.dc_gain()) {
            (Some(want), Some(got)) => {
                check_response(&mut response, name, "DC gain", &to_complex(&got), want)
            }
            (None, got) => assert!(
                got.is_none_or(|m| m.iter().any(|v| !v.is_finite() || v.abs() > 1e12)),
                "{name}: a pole at the origin"
            ),
            (Some(_), None) => panic!("{name}: no DC gain computed"),
        }
    }
    poles.finish();
    response.finish();
}

/// Every continuous system of the golden file: the state spaces and the realisations
/// of the transfer functions, with their discretisations.
fn systems(g: &Golden) -> Vec<(&str, StateSpace, f64, [&Discrete; 3])> {
    let mut out = Vec::new();
    for case in &g.transfer_functions {
        out.push((
            case.name.as_str(),
            case.realisation.continuous(),
            case.sample_time,
            [&case.zoh, &case.foh, &case.tustin],
        ));
    }
    for case in &g.state_spaces {
        out.push((
            case.name.as_str(),
            case.m.continuous(),
            case.sample_time,
            [&case.zoh, &case.foh, &case.tustin],
        ));
    }
    out
}

#[test]
fn zoh_foh_and_tustin_against_mpmath() {
    let g = golden();
    let mut matrices = Worst::new("ZOH / FOH / Tustin matrices");
    let mut response = Worst::new("discrete frequency responses and DC gains");
    for (name, ss, h, refs) in systems(&g) {
        let ours = [
            ss.zoh(h).unwrap(),
            ss.foh(h).unwrap(),
            ss.tustin(h).unwrap(),
        ];
        for ((kind, d), want) in ["zoh", "foh", "tustin"].iter().zip(&ours).zip(refs) {
            let case = format!("{name} ({kind})");
            let [a, b, cc, dd] = want.m.parts();
            let biggest = [&a, &b, &cc, &dd]
                .iter()
                .flat_map(|m| m.iter())
                .fold(0.0f64, |m, v| m.max(v.abs()));
            let tol =
                DISCRETISATIONS * U * want.condition.max(1.0) * biggest.max(f64::MIN_POSITIVE);
            for (x, y) in [(d.a(), &a), (d.b(), &b), (d.c(), &cc), (d.d(), &dd)] {
                let err = (x - y).iter().fold(0.0f64, |m, v| m.max(v.abs()));
                matrices.check(&case, err, tol, || "matrices".into());
            }
            assert_eq!(
                verdict(&d.stability().unwrap()),
                want.stability,
                "{case} (ours)"
            );
            // The reference matrices themselves, through the discrete toolkit.
            let refd = want.m.discrete(h);
            assert_eq!(
                verdict(&refd.stability().unwrap()),
                want.stability,
                "{case}"
            );
            for fr in &want.frequency_response {
                let got = refd.frequency_response(fr.omega);
                check_response(
                    &mut response,
                    &case,
                    &format!("at {} rad/s", fr.omega),
                    &got,
                    &fr.response,
                );
            }
            match (&want.dc_gain, refd.dc_gain()) {
                (Some(w), Some(got)) => {
                    check_response(&mut response, &case, "DC gain", &to_complex(&got), w)
                }
                (None, got) => assert!(
                    got.is_none_or(|m| m.iter().any(|v| !v.is_finite() || v.abs() > 1e12)),
                    "{case}: a pole at z = 1"
                ),
                (Some(_), None) => panic!("{case}: no DC gain computed"),
            }
        }
    }
    matrices.finish();
    response.finish();
}

#[test]
fn state_space_to_transfer_function_against_the_state_space() {
    let g = golden();
    let mut cont = Worst::new("ss -> tf, continuous");
    let mut disc = Worst::new("ss -> tf, discrete (ZOH, FOH, Tustin matrices)");
    // The measure: the worst relative error of the response at order 7.
    let mut order7: f64 = 0.0;
    let mut order7_discrete: f64 = 0.0;
    let mut order7_points = 0;
    for case in &g.state_spaces {
        let ss = case.m.continuous();
        for (i, row) in case.tf_scale.iter().enumerate() {
            for (j, scales) in row.iter().enumerate() {
                let tf = ss.transfer_function(j, i).unwrap();
                for (fr, scale) in case.frequency_response.iter().zip(scales) {
                    let want = c(fr.response[i][j].value);
                    let got = tf.frequency_response(fr.omega);
                    let tol = (SS2TF_FLOOR * want.norm()).max(SS2TF * U * scale);
                    if ss.order() == 7 {
                        order7 = order7.max((got - want).norm() / want.norm());
                    }
                    cont.check(&case.name, (got - want).norm(), tol, || {
                        format!("channel ({j} → {i}) at {} rad/s: {got} vs {want}", fr.omega)
                    });
                }
            }
        }
    }
    for case in &g.transfer_functions {
        let tf = case
            .realisation
            .continuous()
            .transfer_function(0, 0)
            .unwrap();
        for fr in &case.realisation_response {
            let want = c(fr.response[0][0].value);
            let got = tf.frequency_response(fr.omega);
            let tol = SS2TF_FLOOR * want.norm();
            cont.check(&case.name, (got - want).norm(), tol, || {
                format!("at {} rad/s", fr.omega)
            });
        }
    }
    for (name, _, h, refs) in systems(&g) {
        for (kind, want) in ["zoh", "foh", "tustin"].iter().zip(refs) {
            let Some(scales) = &want.tf_scale else {
                continue;
            };
            let d = want.m.discrete(h);
            let tf = d.transfer_function(0, 0).unwrap();
            for (fr, scale) in want.frequency_response.iter().zip(scales) {
                let w = c(fr.response[0][0].value);
                let z = Complex::from_polar(1.0, fr.omega * h);
                let got = tf.eval(z);
                let tol = (SS2TF_FLOOR * w.norm()).max(SS2TF * U * scale);
                // Where the z-domain polynomials themselves allow it: with poles
                // clustered near z = 1 (fast sampling) even the exact coefficients
                // rounded to doubles lose everything at low frequency.
                if d.order() == 7 && U * scale <= 1e-10 * w.norm() {
                    order7_discrete = order7_discrete.max((got - w).norm() / w.norm());
                    order7_points += 1;
                }
                disc.check(&format!("{name} ({kind})"), (got - w).norm(), tol, || {
                    format!("at {} rad/s: {got} vs {w}", fr.omega)
                });
            }
        }
    }
    println!(
        "ss -> tf at order 7: worst relative error of the response {order7:.2e} (continuous), \
         {order7_discrete:.2e} (discrete, at the {order7_points} points where u times the exact \
         transfer function's condition is below 1e-10)"
    );
    assert!(order7 <= SS2TF_FLOOR, "order 7: {order7:e}");
    assert!(
        order7_discrete <= SS2TF_FLOOR,
        "order 7, discrete: {order7_discrete:e}"
    );
    cont.finish();
    disc.finish();
}

#[test]
fn every_error_says_what_failed() {
    // Not a golden value: the errors of the numerical routines name their cause.
    let e = LtiError::NoConvergence {
        order: 7,
        iterations: 300,
    };
    assert!(
        e.to_string().contains("7×7") && e.to_string().contains("300"),
        "{e}"
    );
    let huge = StateSpace::new(
        DMatrix::from_element(1, 1, -1e300),
        DMatrix::from_element(1, 1, 1.0),
        DMatrix::from_element(1, 1, 1.0),
        DMatrix::from_element(1, 1, 0.0),
    )
    .unwrap();
    let err = huge.zoh(1.0).unwrap_err();
    assert!(
        matches!(err, LtiError::OutOfRange(_)) && err.to_string().contains("exponential"),
        "{err}"
    );
    let overflow = Polynomial::new(&[1e-300, 1e300]).roots().unwrap_err();
    assert!(matches!(overflow, LtiError::OutOfRange(_)), "{overflow}");
}
