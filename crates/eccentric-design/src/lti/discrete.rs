//! Discrete-time state space `x_{k+1} = A x_k + B u_k`, `y_k = C x_k + D u_k`, and the
//! bridge to the core crate's fixed-size filters.

use super::eig::eigenvalues;
use super::ss::check_sample_time;
use super::{LtiError, Stability, TransferFunction, ss2tf};
use eccentric::filter::{StateSpaceFilter, StateSpaceParams};
use nalgebra::{Complex, DMatrix};

/// A discrete-time LTI system sampled every `dt` seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteStateSpace {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    d: DMatrix<f64>,
    dt: f64,
}

impl DiscreteStateSpace {
    /// From the four matrices and the sample time; refuses inconsistent shapes,
    /// non-finite entries and a non-positive sample time.
    pub fn new(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        d: DMatrix<f64>,
        dt: f64,
    ) -> Result<Self, LtiError> {
        check_sample_time(dt)?;
        // The shape and finiteness rules are those of the continuous system.
        let ss = super::StateSpace::new(a, b, c, d)?;
        Ok(Self {
            a: ss.a().clone(),
            b: ss.b().clone(),
            c: ss.c().clone(),
            d: ss.d().clone(),
            dt,
        })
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
    /// Sample time (s).
    pub fn dt(&self) -> f64 {
        self.dt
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

    /// Where the poles lie: stable, marginal (`||z| − 1| ≤`
    /// [`super::MARGINAL_TOLERANCE`]) or unstable; see [`Stability`].
    pub fn stability(&self) -> Result<Stability, LtiError> {
        Ok(Stability::discrete(&self.poles()?))
    }

    /// Whether every pole lies inside the unit circle by more than the marginal
    /// tolerance ([`DiscreteStateSpace::stability`] is [`Stability::Stable`]).
    pub fn is_stable(&self) -> Result<bool, LtiError> {
        Ok(self.stability()?.is_stable())
    }

    /// `G(e^{jω dt}) = C (e^{jω dt} I − A)⁻¹ B + D`, outputs × inputs.
    pub fn frequency_response(&self, omega: f64) -> DMatrix<Complex<f64>> {
        let n = self.order();
        let z = Complex::from_polar(1.0, omega * self.dt);
        let d = self.d.map(|v| Complex::new(v, 0.0));
        if n == 0 {
            return d;
        }
        let m = DMatrix::<Complex<f64>>::identity(n, n) * z - self.a.map(|v| Complex::new(v, 0.0));
        match m.lu().solve(&self.b.map(|v| Complex::new(v, 0.0))) {
            Some(x) => self.c.map(|v| Complex::new(v, 0.0)) * x + d,
            None => DMatrix::from_element(
                self.outputs(),
                self.inputs(),
                Complex::new(f64::NAN, f64::NAN),
            ),
        }
    }

    /// The steady-state gain `C (I − A)⁻¹ B + D`; `None` if `A` has an eigenvalue at 1.
    pub fn dc_gain(&self) -> Option<DMatrix<f64>> {
        let n = self.order();
        if n == 0 {
            return Some(self.d.clone());
        }
        let m = DMatrix::<f64>::identity(n, n) - &self.a;
        let x = m.lu().solve(&self.b)?;
        Some(&self.c * x + &self.d)
    }

    /// The transfer function in `z` from input `input` to output `output`, as
    /// polynomials in descending powers of `z` (same construction as the continuous
    /// [`super::StateSpace::transfer_function`]: the controller-Hessenberg form, see
    /// [`super::ss2tf`]).
    pub fn transfer_function(
        &self,
        input: usize,
        output: usize,
    ) -> Result<TransferFunction, LtiError> {
        if input >= self.inputs() || output >= self.outputs() {
            return Err(LtiError::Dimensions(format!(
                "channel ({input} → {output}) of a {}-input {}-output system",
                self.inputs(),
                self.outputs()
            )));
        }
        let b: Vec<f64> = self.b.column(input).iter().copied().collect();
        let c: Vec<f64> = self.c.row(output).iter().copied().collect();
        let (num, den) = ss2tf::siso(&self.a, &b, &c, self.d[(output, input)]);
        TransferFunction::from_polynomials(num, den)
    }

    /// The same system with its output read *before* the input of the sample is
    /// applied: `y_k = C x_k + D u_{k−1}`.
    ///
    /// A sampled-data loop measures the output at `t_k` and only then computes and
    /// applies the new command, so a plant with direct feedthrough `D` shows, at `t_k`,
    /// the command held over `[t_{k−1}, t_k)`. The model is augmented with the previous
    /// input as extra states:
    ///
    /// ```text
    /// [x; u_prev]_{k+1} = [[A, 0], [0, 0]] [x; u_prev]_k + [B; I] u_k,
    /// y_k = [C, D] [x; u_prev]_k
    /// ```
    ///
    /// which is strictly proper (`D = 0`) with one more state per input. A system that
    /// is already strictly proper is returned unchanged.
    pub fn output_before_update(&self) -> DiscreteStateSpace {
        if self.d.iter().all(|v| *v == 0.0) {
            return self.clone();
        }
        let (n, m, p) = (self.order(), self.inputs(), self.outputs());
        let mut a = DMatrix::zeros(n + m, n + m);
        a.view_mut((0, 0), (n, n)).copy_from(&self.a);
        let mut b = DMatrix::zeros(n + m, m);
        b.view_mut((0, 0), (n, m)).copy_from(&self.b);
        b.view_mut((n, 0), (m, m))
            .copy_from(&DMatrix::identity(m, m));
        let mut c = DMatrix::zeros(p, n + m);
        c.view_mut((0, 0), (p, n)).copy_from(&self.c);
        c.view_mut((0, n), (p, m)).copy_from(&self.d);
        DiscreteStateSpace {
            a,
            b,
            c,
            d: DMatrix::zeros(p, m),
            dt: self.dt,
        }
    }

    /// Simulates from `x0` for the input sequence `u` (one row per sample, one column
    /// per input) and returns the outputs, one row per sample.
    pub fn simulate(&self, x0: &[f64], u: &DMatrix<f64>) -> DMatrix<f64> {
        let mut x = nalgebra::DVector::from_column_slice(x0);
        let mut y = DMatrix::zeros(u.nrows(), self.outputs());
        for k in 0..u.nrows() {
            let uk = u.row(k).transpose();
            let yk = &self.c * &x + &self.d * &uk;
            y.row_mut(k).copy_from(&yk.transpose());
            x = &self.a * &x + &self.b * &uk;
        }
        y
    }

    /// The SISO system as a core-crate filter of order `N`, zero-padded: the padded
    /// states have zero rows and columns in `A` and zero entries in `B` and `C`, so they
    /// never move and change nothing. Refuses a MIMO system, an order above `N`, and a
    /// system the filter's own validation refuses (unstable, not finite).
    pub fn to_filter<const N: usize>(&self) -> Result<StateSpaceFilter<f64, N>, LtiError> {
        if self.inputs() != 1 || self.outputs() != 1 {
            return Err(LtiError::Dimensions(format!(
                "a filter is single-input single-output, this system has {} inputs and {} outputs",
                self.inputs(),
                self.outputs()
            )));
        }
        let n = self.order();
        if n > N {
            return Err(LtiError::TooLarge { order: n, max: N });
        }
        let mut p = StateSpaceParams::<f64, N>::default();
        for i in 0..n {
            for j in 0..n {
                p.a[i][j] = self.a[(i, j)];
            }
            p.b[i] = self.b[(i, 0)];
            p.c[i] = self.c[(0, i)];
        }
        p.d = self.d[(0, 0)];
        StateSpaceFilter::new(p).map_err(|e| LtiError::Filter(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::StateSpace;

    fn m(rows: usize, cols: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(rows, cols, v)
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
    fn output_before_update_delays_the_feedthrough_only() {
        let d = two_mass().zoh(1e-3).unwrap();
        let e = d.output_before_update();
        assert_eq!(e.order(), 5);
        assert!(e.d().iter().all(|v| *v == 0.0));
        // Same response, with y_k = C x_k + D u_{k−1}: compare impulse responses.
        let n = 50;
        let mut u = DMatrix::zeros(n, 1);
        u[(0, 0)] = 1.0;
        let ya = d.simulate(&[0.0; 4], &u);
        let yb = e.simulate(&[0.0; 5], &u);
        let dd = d.d()[(0, 0)];
        for k in 0..n {
            // ya_k = C x_k + D u_k ; yb_k = C x_k + D u_{k−1}
            let u_prev = if k == 1 { 1.0 } else { 0.0 };
            let want = ya[(k, 0)] - dd * u[(k, 0)] + dd * u_prev;
            assert!((yb[(k, 0)] - want).abs() < 1e-14, "{k}");
        }
        // Frequency response: the D part gains a factor z⁻¹.
        for w in [1.0, 20.0] {
            let z = Complex::from_polar(1.0, w * 1e-3);
            let want = d.frequency_response(w)[(0, 0)] - dd + dd / z;
            assert!((e.frequency_response(w)[(0, 0)] - want).norm() < 1e-12);
        }
        // A strictly proper system is left alone.
        let sp = TransferFunction::new(&[1.0], &[1.0, 1.0])
            .unwrap()
            .to_state_space()
            .unwrap()
            .zoh(0.1)
            .unwrap();
        assert_eq!(sp.output_before_update(), sp);
    }

    #[test]
    fn discrete_transfer_function_of_a_hand_computed_zoh() {
        // ZOH of a/(s+a): G(z) = (1 − e^{−ah}) / (z − e^{−ah}).
        let (a, h) = (2.0, 0.1);
        let d = TransferFunction::new(&[a], &[1.0, a])
            .unwrap()
            .to_state_space()
            .unwrap()
            .zoh(h)
            .unwrap();
        let g = d.transfer_function(0, 0).unwrap().normalized();
        let e = (-a * h).exp();
        assert!((g.num().coefficients()[0] - (1.0 - e)).abs() < 1e-15);
        assert!((g.den().coefficients()[1] + e).abs() < 1e-15);
    }

    #[test]
    fn filter_bridge_pads_and_agrees() {
        let d = two_mass().zoh(1e-3).unwrap().output_before_update();
        let f = d.to_filter::<8>().unwrap();
        assert!(f.is_strictly_proper());
        let mut x = [0.0; 8];
        let n = 400;
        let u = DMatrix::from_fn(n, 1, |k, _| (0.05 * k as f64).sin());
        let y = d.simulate(&[0.0; 5], &u);
        for k in 0..n {
            let yf = f.step(&mut x, u[(k, 0)]);
            assert!((yf - y[(k, 0)]).abs() < 1e-13);
        }
        assert!((f.dc_gain() - d.dc_gain().unwrap()[(0, 0)]).abs() < 1e-12);
        assert_eq!(
            d.to_filter::<4>().unwrap_err(),
            LtiError::TooLarge { order: 5, max: 4 }
        );
        let unstable = DiscreteStateSpace::new(
            m(1, 1, &[1.5]),
            m(1, 1, &[1.0]),
            m(1, 1, &[1.0]),
            m(1, 1, &[0.0]),
            0.1,
        )
        .unwrap();
        assert!(matches!(
            unstable.to_filter::<2>(),
            Err(LtiError::Filter(_))
        ));
        assert!(!unstable.is_stable().unwrap());
    }
}
