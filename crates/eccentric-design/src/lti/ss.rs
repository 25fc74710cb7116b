//! Continuous-time state space `dx/dt = A x + B u`, `y = C x + D u`.

use super::eig::eigenvalues;
use super::{DiscreteStateSpace, LtiError, Stability, TransferFunction, ss2tf};
use nalgebra::{Complex, DMatrix};

/// A continuous-time LTI system with `n` states, `m` inputs and `p` outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    d: DMatrix<f64>,
}

impl StateSpace {
    /// From the four matrices; refuses inconsistent shapes and non-finite entries.
    pub fn new(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        d: DMatrix<f64>,
    ) -> Result<Self, LtiError> {
        let n = a.nrows();
        if a.ncols() != n
            || b.nrows() != n
            || c.ncols() != n
            || d.nrows() != c.nrows()
            || d.ncols() != b.ncols()
        {
            return Err(LtiError::Dimensions(format!(
                "A is {}×{}, B {}×{}, C {}×{}, D {}×{}",
                a.nrows(),
                a.ncols(),
                b.nrows(),
                b.ncols(),
                c.nrows(),
                c.ncols(),
                d.nrows(),
                d.ncols()
            )));
        }
        if ![&a, &b, &c, &d]
            .iter()
            .all(|m| m.iter().all(|v| v.is_finite()))
        {
            return Err(LtiError::NotFinite);
        }
        Ok(Self { a, b, c, d })
    }

    /// `A`.
    pub fn a(&self) -> &DMatrix<f64> {
        &self.a
    }
    /// `B`.
    pub fn b(&self) -> &DMatrix<f64> {
        &self.b
    }
    /// `C`.
    pub fn c(&self) -> &DMatrix<f64> {
        &self.c
    }
    /// `D`.
    pub fn d(&self) -> &DMatrix<f64> {
        &self.d
    }

    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }
    /// Number of inputs.
    pub fn inputs(&self) -> usize {
        self.b.ncols()
    }
    /// Number of outputs.
    pub fn outputs(&self) -> usize {
        self.c.nrows()
    }

    /// The eigenvalues of `A` (balanced shifted QR with an iteration cap: see
    /// [`super::eig`]).
    pub fn poles(&self) -> Result<Vec<Complex<f64>>, LtiError> {
        eigenvalues(&self.a)
    }

    /// Where the poles lie: stable, marginal (on the imaginary axis to within
    /// [`super::MARGINAL_TOLERANCE`] of the spectral radius) or unstable; see
    /// [`Stability`].
    pub fn stability(&self) -> Result<Stability, LtiError> {
        Ok(Stability::continuous(&self.poles()?))
    }

    /// Whether [`StateSpace::stability`] is [`Stability::Stable`].
    pub fn is_stable(&self) -> Result<bool, LtiError> {
        Ok(self.stability()?.is_stable())
    }

    /// `G(jω) = C (jωI − A)⁻¹ B + D`, outputs × inputs.
    pub fn frequency_response(&self, omega: f64) -> DMatrix<Complex<f64>> {
        self.eval(Complex::new(0.0, omega))
    }

    /// `G(s)` at a complex `s` (NaN entries at a pole).
    pub fn eval(&self, s: Complex<f64>) -> DMatrix<Complex<f64>> {
        let n = self.order();
        let m = DMatrix::<Complex<f64>>::identity(n, n) * s - self.a.map(|v| Complex::new(v, 0.0));
        let b = self.b.map(|v| Complex::new(v, 0.0));
        let c = self.c.map(|v| Complex::new(v, 0.0));
        let d = self.d.map(|v| Complex::new(v, 0.0));
        if n == 0 {
            return d;
        }
        match m.lu().solve(&b) {
            Some(x) => c * x + d,
            None => DMatrix::from_element(
                self.outputs(),
                self.inputs(),
                Complex::new(f64::NAN, f64::NAN),
            ),
        }
    }

    /// `G(0) = D − C A⁻¹ B`; `None` if `A` is singular (a pole at the origin).
    pub fn dc_gain(&self) -> Option<DMatrix<f64>> {
        if self.order() == 0 {
            return Some(self.d.clone());
        }
        let x = self.a.clone().lu().solve(&self.b)?;
        Some(&self.d - &self.c * x)
    }

    /// The subsystem from input `input` to output `output`.
    pub fn channel(&self, input: usize, output: usize) -> Result<StateSpace, LtiError> {
        if input >= self.inputs() || output >= self.outputs() {
            return Err(LtiError::Dimensions(format!(
                "channel ({input} → {output}) of a {}-input {}-output system",
                self.inputs(),
                self.outputs()
            )));
        }
        StateSpace::new(
            self.a.clone(),
            self.b.columns(input, 1).into_owned(),
            self.c.rows(output, 1).into_owned(),
            DMatrix::from_element(1, 1, self.d[(output, input)]),
        )
    }

    /// The transfer function from input `input` to output `output`, through the
    /// controller-Hessenberg form and a division-free recursion for the numerator and
    /// `den = det(sI − A)` ([`super::ss2tf`]; stable where Faddeev–LeVerrier is not).
    /// A controllable canonical form and integer-valued models give their polynomials
    /// exactly. Uncontrollable or unobservable modes stay as common factors.
    pub fn transfer_function(
        &self,
        input: usize,
        output: usize,
    ) -> Result<TransferFunction, LtiError> {
        let ch = self.channel(input, output)?;
        let b: Vec<f64> = ch.b.iter().copied().collect();
        let c: Vec<f64> = ch.c.iter().copied().collect();
        let (num, den) = ss2tf::siso(&ch.a, &b, &c, ch.d[(0, 0)]);
        TransferFunction::from_polynomials(num, den)
    }

    /// The zero-order-hold equivalent at sample time `h`: the input is held constant
    /// over each interval, and the discrete system is exact at the samples,
    ///
    /// ```text
    /// Φ = e^{A h},  Γ = ∫₀ʰ e^{A τ} dτ B,  C and D unchanged,
    /// ```
    ///
    /// both read from one matrix exponential (nalgebra's Padé scaling and squaring):
    /// `exp([[A, B], [0, 0]] h) = [[Φ, Γ], [0, I]]`. A static gain (order 0) is its
    /// own equivalent. Fails with [`LtiError::OutOfRange`] where the exponential
    /// cannot be computed (see [`MAX_EXPONENT_NORM`]).
    pub fn zoh(&self, h: f64) -> Result<DiscreteStateSpace, LtiError> {
        check_sample_time(h)?;
        if let Some(gain) = self.static_equivalent(h)? {
            return Ok(gain);
        }
        let (n, m) = (self.order(), self.inputs());
        let mut big = DMatrix::<f64>::zeros(n + m, n + m);
        big.view_mut((0, 0), (n, n)).copy_from(&(&self.a * h));
        big.view_mut((0, n), (n, m)).copy_from(&(&self.b * h));
        let e = expm(&big)?;
        let phi = e.view((0, 0), (n, n)).into_owned();
        let gamma = e.view((0, n), (n, m)).into_owned();
        DiscreteStateSpace::new(phi, gamma, self.c.clone(), self.d.clone(), h)
    }

    /// The first-order-hold (triangle-hold) equivalent at sample time `h`: exact at the
    /// samples when the input is interpolated linearly between them, so `O(h²)` for a
    /// smooth input (scipy's `cont2discrete(…, method = "foh")`). With
    /// `exp([[A h, B h, 0], [0, 0, I], [0, 0, 0]]) = [[Φ, Γ1, Γ2], [0, I, I], [0, 0, I]]`,
    /// `Γ1 = ∫₀ʰ e^{A(h−τ)} B dτ`, `Γ2 = ∫₀ʰ e^{A(h−τ)} B τ/h dτ`, the state
    /// `ξ_k = x_k − Γ2 u_k` gives the causal form
    ///
    /// ```text
    /// ξ_{k+1} = Φ ξ_k + (Γ1 − Γ2 + Φ Γ2) u_k,   y_k = C ξ_k + (D + C Γ2) u_k.
    /// ```
    ///
    /// The output at `t_k` needs `u_k`: the system has feedthrough even when `D = 0`.
    /// A static gain (order 0) is its own equivalent.
    pub fn foh(&self, h: f64) -> Result<DiscreteStateSpace, LtiError> {
        check_sample_time(h)?;
        if let Some(gain) = self.static_equivalent(h)? {
            return Ok(gain);
        }
        let (n, m) = (self.order(), self.inputs());
        let mut big = DMatrix::<f64>::zeros(n + 2 * m, n + 2 * m);
        big.view_mut((0, 0), (n, n)).copy_from(&(&self.a * h));
        big.view_mut((0, n), (n, m)).copy_from(&(&self.b * h));
        big.view_mut((n, n + m), (m, m))
            .copy_from(&DMatrix::identity(m, m));
        let e = expm(&big)?;
        let phi = e.view((0, 0), (n, n)).into_owned();
        let g1 = e.view((0, n), (n, m)).into_owned();
        let g2 = e.view((0, n + m), (n, m)).into_owned();
        let b = &g1 - &g2 + &phi * &g2;
        let d = &self.d + &self.c * &g2;
        DiscreteStateSpace::new(phi, b, self.c.clone(), d, h)
    }

    /// The Tustin (bilinear) equivalent at sample time `h`: `s ← (2/h)(z − 1)/(z + 1)`,
    /// so that `G_d(e^{jωh}) = G(j (2/h) tan(ωh/2))` exactly. With `M = I − A h/2`:
    ///
    /// ```text
    /// A_d = M⁻¹ (I + A h/2),  B_d = M⁻¹ B h,  C_d = C M⁻¹,  D_d = D + C M⁻¹ B h/2
    /// ```
    ///
    /// (scipy's `cont2discrete(…, method = "bilinear")`). Refuses a system with a pole
    /// at `2/h`. A static gain (order 0) is its own equivalent.
    pub fn tustin(&self, h: f64) -> Result<DiscreteStateSpace, LtiError> {
        check_sample_time(h)?;
        if let Some(gain) = self.static_equivalent(h)? {
            return Ok(gain);
        }
        let n = self.order();
        let i = DMatrix::<f64>::identity(n, n);
        let m = &i - &self.a * (h / 2.0);
        let lu = m.clone().lu();
        let ad = lu
            .solve(&(&i + &self.a * (h / 2.0)))
            .ok_or(LtiError::Singular)?;
        let bd = lu.solve(&(&self.b * h)).ok_or(LtiError::Singular)?;
        let m_inv = lu.try_inverse().ok_or(LtiError::Singular)?;
        let cd = &self.c * &m_inv;
        let dd = &self.d + &self.c * &bd * 0.5;
        DiscreteStateSpace::new(ad, bd, cd, dd, h)
    }

    /// For a system without states, `y = D u` at every instant whatever the hold: the
    /// discrete system with the same (empty) matrices and `D`.
    fn static_equivalent(&self, h: f64) -> Result<Option<DiscreteStateSpace>, LtiError> {
        if self.order() != 0 {
            return Ok(None);
        }
        DiscreteStateSpace::new(
            self.a.clone(),
            self.b.clone(),
            self.c.clone(),
            self.d.clone(),
            h,
        )
        .map(Some)
    }
}

/// The largest one-norm of the matrix (`‖[[A, B], [0, 0]] h‖₁` for the holds) whose
/// exponential is computed. nalgebra's scaling and squaring takes about
/// `log₂(‖M‖₁ / 4.25)` squarings and the norms of powers up to `M¹⁰` along the way:
/// below `1e25` that is at most 80 squarings and no overflow; above it the sample time
/// is some 10²⁵ times the system's fastest time scale, and the request is refused
/// rather than run into overflowing norm estimates (an unbounded squaring count).
pub const MAX_EXPONENT_NORM: f64 = 1e25;

/// The largest column sum of `|M|`, the norm [`MAX_EXPONENT_NORM`] bounds.
pub fn one_norm(m: &DMatrix<f64>) -> f64 {
    (0..m.ncols())
        .map(|j| m.column(j).iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// `e^M` (nalgebra's Padé scaling and squaring), with the norm checked beforehand and
/// the result checked finite.
pub fn expm(m: &DMatrix<f64>) -> Result<DMatrix<f64>, LtiError> {
    let norm = one_norm(m);
    if norm.is_nan() || norm > MAX_EXPONENT_NORM {
        return Err(LtiError::OutOfRange(format!(
            "the matrix exponential of a matrix with one-norm {norm:e} (A and B times the sample time) exceeds the supported {MAX_EXPONENT_NORM:e}"
        )));
    }
    let e = m.exp();
    if !e.iter().all(|v| v.is_finite()) {
        return Err(LtiError::OutOfRange(format!(
            "the matrix exponential overflows (one-norm of A and B times the sample time: {norm:e})"
        )));
    }
    Ok(e)
}

pub(super) fn check_sample_time(h: f64) -> Result<(), LtiError> {
    if h.is_finite() && h > 0.0 {
        Ok(())
    } else {
        Err(LtiError::SampleTime(h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::Polynomial;

    fn m(rows: usize, cols: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(rows, cols, v)
    }

    #[test]
    fn refuses_inconsistent_shapes() {
        let e = StateSpace::new(
            m(2, 2, &[0.0; 4]),
            m(1, 1, &[1.0]),
            m(1, 2, &[1.0; 2]),
            m(1, 1, &[0.0]),
        );
        assert!(matches!(e, Err(LtiError::Dimensions(_))));
        let e = StateSpace::new(
            m(1, 1, &[f64::NAN]),
            m(1, 1, &[1.0]),
            m(1, 1, &[1.0]),
            m(1, 1, &[0.0]),
        );
        assert_eq!(e, Err(LtiError::NotFinite));
    }

    /// The double integrator 1/s²: Φ = [[1, h], [0, 1]], Γ = [h²/2, h] by hand.
    #[test]
    fn zoh_of_the_double_integrator_by_hand() {
        let ss = StateSpace::new(
            m(2, 2, &[0.0, 1.0, 0.0, 0.0]),
            m(2, 1, &[0.0, 1.0]),
            m(1, 2, &[1.0, 0.0]),
            m(1, 1, &[0.0]),
        )
        .unwrap();
        let h = 0.1;
        let d = ss.zoh(h).unwrap();
        let want_phi = [1.0, h, 0.0, 1.0];
        for (k, w) in want_phi.iter().enumerate() {
            assert!((d.a()[(k / 2, k % 2)] - w).abs() < 1e-15);
        }
        assert!((d.b()[(0, 0)] - h * h / 2.0).abs() < 1e-15);
        assert!((d.b()[(1, 0)] - h).abs() < 1e-15);
    }

    /// The first-order lag a/(s + a): Φ = e^{−ah}, Γ·C = 1 − e^{−ah}; an undamped
    /// oscillator: Φ is the rotation by ω h.
    #[test]
    fn zoh_of_a_lag_and_an_oscillator_by_hand() {
        let (a, h) = (3.0, 0.05);
        let lag = TransferFunction::new(&[a], &[1.0, a])
            .unwrap()
            .to_state_space()
            .unwrap();
        let d = lag.zoh(h).unwrap();
        assert!((d.a()[(0, 0)] - (-a * h).exp()).abs() < 1e-15);
        assert!((d.b()[(0, 0)] * d.c()[(0, 0)] - (1.0 - (-a * h).exp())).abs() < 1e-15);
        let w = 7.0;
        let osc = StateSpace::new(
            m(2, 2, &[0.0, w, -w, 0.0]),
            m(2, 1, &[0.0, 1.0]),
            m(1, 2, &[1.0, 0.0]),
            m(1, 1, &[0.0]),
        )
        .unwrap();
        let d = osc.zoh(h).unwrap();
        let (s, c) = (w * h).sin_cos();
        let want = [c, s, -s, c];
        for (k, v) in want.iter().enumerate() {
            assert!((d.a()[(k / 2, k % 2)] - v).abs() < 1e-14);
        }
        // Γ = ∫₀ʰ [sin ωτ, cos ωτ] dτ = [(1 − cos ωh)/ω, sin ωh / ω].
        assert!((d.b()[(0, 0)] - (1.0 - c) / w).abs() < 1e-14);
        assert!((d.b()[(1, 0)] - s / w).abs() < 1e-14);
    }

    fn two_mass() -> StateSpace {
        TransferFunction::new(
            &[1.0, 2.0, 200.0, 0.0, 0.0],
            &[1.0, 3.0, 301.0, 200.0, 10000.0],
        )
        .unwrap()
        .to_state_space()
        .unwrap()
    }

    #[test]
    fn discretisations_map_poles_and_keep_the_dc_gain() {
        let lag = TransferFunction::new(&[2.0, 6.0], &[1.0, 3.0, 10.0])
            .unwrap()
            .to_state_space()
            .unwrap();
        for sys in [lag, two_mass()] {
            let h = 1e-2;
            let dc = sys.dc_gain().unwrap()[(0, 0)];
            let mut pc = sys.poles().unwrap();
            let zoh = sys.zoh(h).unwrap();
            let tus = sys.tustin(h).unwrap();
            assert!((zoh.dc_gain().unwrap()[(0, 0)] - dc).abs() < 1e-10);
            assert!((tus.dc_gain().unwrap()[(0, 0)] - dc).abs() < 1e-10);
            // ZOH: z = e^{p h}; Tustin: z = (1 + p h/2)/(1 − p h/2).
            let key = |z: &Complex<f64>| (z.re, z.im);
            let sort =
                |v: &mut Vec<Complex<f64>>| v.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
            for (map, disc) in [
                (
                    Box::new(|p: Complex<f64>| (p * h).exp())
                        as Box<dyn Fn(Complex<f64>) -> Complex<f64>>,
                    &zoh,
                ),
                (
                    Box::new(|p: Complex<f64>| (1.0 + p * h / 2.0) / (1.0 - p * h / 2.0)),
                    &tus,
                ),
            ] {
                let mut want: Vec<Complex<f64>> = pc.iter().map(|p| map(*p)).collect();
                let mut got = disc.poles().unwrap();
                sort(&mut want);
                sort(&mut got);
                for (a, b) in got.iter().zip(&want) {
                    assert!((a - b).norm() < 1e-10, "{a} vs {b}");
                }
                assert!(disc.is_stable().unwrap());
            }
            sort(&mut pc);
        }
    }

    #[test]
    fn tustin_matches_the_warped_frequency_response() {
        let sys = two_mass();
        let h = 1e-3;
        let d = sys.tustin(h).unwrap();
        for w in [1.0, 6.18, 16.18, 33.0, 1000.0] {
            let warped = 2.0 / h * (w * h / 2.0).tan();
            let a = d.frequency_response(w)[(0, 0)];
            let b = sys.frequency_response(warped)[(0, 0)];
            assert!(
                (a - b).norm() < 1e-9 * b.norm().max(1.0),
                "ω = {w}: {a} vs {b}"
            );
        }
    }

    /// The ZOH equivalent at low frequency: its strictly proper part is the continuous
    /// one delayed half a sample, `G_d(e^{jωh}) − D = (G(jω) − D) e^{−jωh/2} (1 + O((ωh)²
    /// + (|p|h)²))`, while the feedthrough `D` of a held input acts at once.
    #[test]
    fn zoh_frequency_response_is_the_response_delayed_half_a_sample() {
        let sys = two_mass();
        let h = 1e-3;
        let d = sys.zoh(h).unwrap();
        let dd = sys.d()[(0, 0)];
        for w in [1.0, 6.18, 16.18, 33.0] {
            let a = d.frequency_response(w)[(0, 0)] - dd;
            let b =
                (sys.frequency_response(w)[(0, 0)] - dd) * Complex::from_polar(1.0, -w * h / 2.0);
            let scale = (w.max(16.2) * h).powi(2);
            assert!(
                (a - b).norm() < 2.0 * scale * b.norm(),
                "ω = {w}: {a} vs {b}"
            );
            // The half-sample delay itself is visible: without it the gap is O(ωh).
            let undelayed = sys.frequency_response(w)[(0, 0)] - dd;
            assert!((a - undelayed).norm() > 0.2 * w * h * undelayed.norm());
        }
    }

    /// FOH by hand for the integrator 1/s: a ramp input is integrated exactly, so
    /// y_{k+1} = y_k + h (u_k + u_{k+1})/2 (the trapezoidal rule); Φ = 1, Γ1 = h,
    /// Γ2 = h/2: B = h/2 + h/2·1 = h, D = h/2.
    #[test]
    fn foh_of_the_integrator_by_hand_and_exact_on_ramps() {
        let int = StateSpace::new(
            m(1, 1, &[0.0]),
            m(1, 1, &[1.0]),
            m(1, 1, &[1.0]),
            m(1, 1, &[0.0]),
        )
        .unwrap();
        let h = 0.2;
        let d = int.foh(h).unwrap();
        assert!((d.a()[(0, 0)] - 1.0).abs() < 1e-15);
        assert!((d.b()[(0, 0)] - h).abs() < 1e-15);
        assert!((d.d()[(0, 0)] - h / 2.0).abs() < 1e-15);
        // A lag driven by a ramp from rest: exact at the samples, unlike the ZOH.
        let (a, h) = (3.0, 0.1);
        let lag = TransferFunction::new(&[a], &[1.0, a])
            .unwrap()
            .to_state_space()
            .unwrap();
        let exact = |t: f64| t - (1.0 - (-a * t).exp()) / a; // response of a/(s+a) to u = t
        let u = DMatrix::from_fn(30, 1, |k, _| k as f64 * h);
        let y_foh = lag.foh(h).unwrap().simulate(&[0.0], &u);
        let y_zoh = lag.zoh(h).unwrap().simulate(&[0.0], &u);
        for k in 0..30 {
            let t = k as f64 * h;
            assert!((y_foh[(k, 0)] - exact(t)).abs() < 1e-13, "FOH at {t}");
        }
        assert!(
            (y_zoh[(29, 0)] - exact(2.9)).abs() > 1e-2,
            "ZOH lags by half a sample"
        );
        // Poles and DC gain are those of the ZOH.
        let (z, f) = (two_mass().zoh(1e-3).unwrap(), two_mass().foh(1e-3).unwrap());
        assert!((z.dc_gain().unwrap()[(0, 0)] - f.dc_gain().unwrap()[(0, 0)]).abs() < 1e-12);
        assert_eq!(z.a(), f.a());
    }

    #[test]
    fn mimo_channels_and_dc_gain() {
        // Two inputs into one first-order state: dx/dt = −2x + u1 + 3 u2, y = x + 0.5 u2.
        let ss = StateSpace::new(
            m(1, 1, &[-2.0]),
            m(1, 2, &[1.0, 3.0]),
            m(1, 1, &[1.0]),
            m(1, 2, &[0.0, 0.5]),
        )
        .unwrap();
        let dc = ss.dc_gain().unwrap();
        assert!((dc[(0, 0)] - 0.5).abs() < 1e-15 && (dc[(0, 1)] - 2.0).abs() < 1e-15);
        let g = ss.transfer_function(1, 0).unwrap();
        // (3 + 0.5 (s + 2)) / (s + 2) = (0.5 s + 4)/(s + 2)
        assert_eq!(g.num().coefficients(), &[0.5, 4.0]);
        assert_eq!(g.den().coefficients(), &[1.0, 2.0]);
        assert!(ss.channel(2, 0).is_err());
        assert!(ss.zoh(0.0).is_err() && ss.tustin(f64::NAN).is_err() && ss.foh(-1.0).is_err());
    }

    /// A static gain (order 0) through every discretisation: the panic of issue 11
    /// (Tustin solved a 0×0 LU) and the same path for ZOH and FOH.
    #[test]
    fn static_gains_pass_through_every_discretisation() {
        let siso = TransferFunction::gain(2.5)
            .unwrap()
            .to_state_space()
            .unwrap();
        let mimo = StateSpace::new(
            DMatrix::zeros(0, 0),
            DMatrix::zeros(0, 2),
            DMatrix::zeros(1, 0),
            m(1, 2, &[2.5, -1.0]),
        )
        .unwrap();
        for sys in [siso, mimo] {
            for d in [
                sys.zoh(1e-3).unwrap(),
                sys.foh(1e-3).unwrap(),
                sys.tustin(1e-3).unwrap(),
            ] {
                assert_eq!(d.order(), 0);
                assert_eq!(d.d(), sys.d());
                assert_eq!(d.frequency_response(10.0), sys.frequency_response(10.0));
                assert_eq!(d.stability().unwrap(), Stability::Stable);
                assert_eq!(d.dc_gain().unwrap(), *sys.d());
            }
        }
    }

    /// Undamped oscillators sample to poles on the unit circle to rounding
    /// (`|z| − 1 ≈ −1e-16`), which a test `|z| < 1` called stable.
    #[test]
    fn undamped_oscillators_sample_to_marginal() {
        let fast = TransferFunction::new(&[1.0], &[1.0, 0.0, 1e6])
            .unwrap()
            .to_state_space()
            .unwrap();
        let slow = TransferFunction::new(&[1.0], &[1.0, 0.0, 1.0])
            .unwrap()
            .to_state_space()
            .unwrap();
        let h = 1e-3;
        for d in [
            fast.zoh(h).unwrap(),
            fast.foh(h).unwrap(),
            slow.tustin(h).unwrap(),
        ] {
            let v = d.stability().unwrap();
            assert!(
                matches!(v, Stability::Marginal { discrete: true, .. }),
                "{v}"
            );
            assert!(!d.is_stable().unwrap());
        }
        assert!(matches!(
            fast.stability().unwrap(),
            Stability::Marginal {
                discrete: false,
                ..
            }
        ));
        // Damped a little more than the tolerance: stable, continuous and sampled.
        let damped = TransferFunction::new(&[1.0], &[1.0, 2e-3, 1.0])
            .unwrap()
            .to_state_space()
            .unwrap();
        assert!(damped.is_stable().unwrap() && damped.tustin(h).unwrap().is_stable().unwrap());
    }

    /// The companion forms on which nalgebra's Schur iteration fails, and `1/s³`.
    #[test]
    fn companion_forms_and_the_triple_integrator_have_poles() {
        for den in [
            vec![1.0, 0.0, 0.0, 0.0, 1.0],
            vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0],
            vec![1.0, 0.0, 1.0, 0.0, 1.0],
        ] {
            let ss = TransferFunction::new(&[1.0], &den)
                .unwrap()
                .to_state_space()
                .unwrap();
            let poles = ss.poles().unwrap();
            assert_eq!(poles.len(), den.len() - 1);
            let p = Polynomial::new(&den);
            for z in &poles {
                assert!(p.eval(*z).norm() < 1e-13, "{z} is not a root of {p}");
            }
            assert!(matches!(
                ss.stability().unwrap(),
                Stability::Unstable { .. }
            ));
        }
        let triple = TransferFunction::new(&[1.0], &[1.0, 0.0, 0.0, 0.0])
            .unwrap()
            .to_state_space()
            .unwrap();
        assert!(matches!(
            triple.stability().unwrap(),
            Stability::Marginal { .. }
        ));
    }

    /// Order 7 over a wide band (a real pole at 0.1 rad/s, ζ = 0.01 at 1, 55 and
    /// 3000 rad/s), a mildly non-normal realisation, strictly proper and biproper: the
    /// transfer function's response is the state space's to 1e-9 (Faddeev–LeVerrier's
    /// was off by 7.8e-3 on this system).
    #[test]
    fn transfer_function_of_an_order_7_wide_band_system() {
        let zeta: f64 = 0.01;
        let mut modal = DMatrix::zeros(7, 7);
        modal[(0, 0)] = -0.1;
        for (k, w) in [1.0, 55.0, 3000.0].iter().enumerate() {
            let (re, im) = (-zeta * w, w * (1.0 - zeta * zeta).sqrt());
            let i = 1 + 2 * k;
            modal[(i, i)] = re;
            modal[(i + 1, i + 1)] = re;
            modal[(i, i + 1)] = im;
            modal[(i + 1, i)] = -im;
        }
        let t = DMatrix::from_fn(7, 7, |i, j| match j as isize - i as isize {
            0 => 1.0,
            1 => 0.5,
            _ => 0.0,
        });
        let ti = t.clone().try_inverse().unwrap();
        let a = &t * modal * &ti;
        let b = &t * DMatrix::from_fn(7, 1, |i, _| 1.0 + i as f64 / 7.0);
        let c = DMatrix::from_fn(1, 7, |_, j| (j as f64).cos()) * &ti;
        for d in [0.0, 2.0] {
            let ss = StateSpace::new(a.clone(), b.clone(), c.clone(), m(1, 1, &[d])).unwrap();
            let g = ss.transfer_function(0, 0).unwrap();
            for w in [0.01, 0.1, 1.0, 3.0, 55.0, 300.0, 2999.0, 3000.0, 1e4, 1e5] {
                let want = ss.frequency_response(w)[(0, 0)];
                let got = g.frequency_response(w);
                assert!(
                    (got - want).norm() <= 1e-9 * want.norm(),
                    "d = {d}, ω = {w}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn the_matrix_exponential_refuses_what_it_cannot_compute() {
        let fast = StateSpace::new(
            m(1, 1, &[-1e30]),
            m(1, 1, &[1.0]),
            m(1, 1, &[1.0]),
            m(1, 1, &[0.0]),
        )
        .unwrap();
        assert!(matches!(fast.zoh(1.0), Err(LtiError::OutOfRange(_))));
        assert!(matches!(fast.foh(1.0), Err(LtiError::OutOfRange(_))));
        // Fast but within range: e^{−1e9 · 1e-3} underflows to 0, as it should.
        let ok = StateSpace::new(
            m(1, 1, &[-1e9]),
            m(1, 1, &[1e9]),
            m(1, 1, &[1.0]),
            m(1, 1, &[0.0]),
        )
        .unwrap();
        let d = ok.zoh(1e-3).unwrap();
        assert_eq!(d.a()[(0, 0)], 0.0);
        assert!((d.b()[(0, 0)] - 1.0).abs() < 1e-12);
        // Unstable and fast: the exponential overflows, refused rather than inf.
        let blow = StateSpace::new(
            m(1, 1, &[1e5]),
            m(1, 1, &[1.0]),
            m(1, 1, &[1.0]),
            m(1, 1, &[0.0]),
        )
        .unwrap();
        assert!(matches!(blow.zoh(1.0), Err(LtiError::OutOfRange(_))));
    }
}
