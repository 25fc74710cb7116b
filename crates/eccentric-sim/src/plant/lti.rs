//! Linear time-invariant plants in the sampled-data loop, and the two-mass-spring-damper
//! of the AFC paper (Fig. 8, eq. (18)).
//!
//! An [`LtiPlant`] has two inputs, the command `u` and the disturbance `d`, and one
//! output `y`:
//!
//! ```text
//! dx/dt = A x + B_u u + B_d d(t),   y = C x + D_u u + D_d d(t)
//! ```
//!
//! The disturbance adds to the force it drives, in the same sign convention as the
//! command: the AFC paper writes `y = P(s)[u − d]` (its eq. (6)), so its `d` is the
//! negative of the `disturbance` column here, and a compensator that cancels it
//! converges to `u = −disturbance` (see `docs/errata.md#afc-1`).
//!
//! Between samples the simulator integrates the state with the command held; at a
//! sample the output is read with the command of the interval that just ended
//! ([`crate::plant::Plant::signals_held`]), which is how a plant with direct feedthrough
//! (`D_u ≠ 0`, such as an acceleration output) is sampled without an algebraic loop.

use super::{Plant, PlantKind, PlantSignals};
use crate::disturbance::Disturbance;
use eccentric_design::lti::{LtiError, StateSpace, TransferFunction};
use nalgebra::DMatrix;

/// A continuous LTI plant with inputs `[u, d]` and output `y`.
#[derive(Debug, Clone, PartialEq)]
pub struct LtiPlant {
    system: StateSpace,
    disturbance: Disturbance,
    initial_state: Vec<f64>,
    // Row-major copies for the integrator's inner loop.
    a: Vec<f64>,
    b_u: Vec<f64>,
    b_d: Vec<f64>,
    c: Vec<f64>,
    d_u: f64,
    d_d: f64,
}

impl LtiPlant {
    /// A plant from a state-space model with two inputs (`u` then `d`) and one output,
    /// starting at `initial_state` (empty for zero).
    pub fn new(
        system: StateSpace,
        disturbance: Disturbance,
        initial_state: Vec<f64>,
    ) -> Result<Self, LtiError> {
        if system.inputs() != 2 || system.outputs() != 1 {
            return Err(LtiError::Dimensions(format!(
                "an LTI plant has inputs [u, d] and one output y; this model has {} inputs and {} outputs",
                system.inputs(),
                system.outputs()
            )));
        }
        let n = system.order();
        let initial_state = if initial_state.is_empty() {
            vec![0.0; n]
        } else if initial_state.len() == n {
            initial_state
        } else {
            return Err(LtiError::Dimensions(format!(
                "{} initial states for a plant of order {n}",
                initial_state.len()
            )));
        };
        if !initial_state.iter().all(|v| v.is_finite()) {
            return Err(LtiError::NotFinite);
        }
        let a = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| system.a()[(i, j)])
            .collect();
        let b_u = (0..n).map(|i| system.b()[(i, 0)]).collect();
        let b_d = (0..n).map(|i| system.b()[(i, 1)]).collect();
        let c = (0..n).map(|j| system.c()[(0, j)]).collect();
        let (d_u, d_d) = (system.d()[(0, 0)], system.d()[(0, 1)]);
        Ok(Self {
            system,
            disturbance,
            initial_state,
            a,
            b_u,
            b_d,
            c,
            d_u,
            d_d,
        })
    }

    /// `y = G(s)[u + d]`: a transfer function with the disturbance at its input.
    pub fn from_transfer_function(
        g: &TransferFunction,
        disturbance: Disturbance,
    ) -> Result<Self, LtiError> {
        let s = g.to_state_space()?;
        let two = |m: &DMatrix<f64>| DMatrix::from_fn(m.nrows(), 2, |i, _| m[(i, 0)]);
        let system = StateSpace::new(s.a().clone(), two(s.b()), s.c().clone(), two(s.d()))?;
        Self::new(system, disturbance, Vec::new())
    }

    /// The state-space model.
    pub fn system(&self) -> &StateSpace {
        &self.system
    }

    /// The disturbance.
    pub fn disturbance(&self) -> &Disturbance {
        &self.disturbance
    }

    /// The transfer function from the command `u` to `y`.
    pub fn command_path(&self) -> Result<TransferFunction, LtiError> {
        self.system.transfer_function(0, 0)
    }

    /// The transfer function from the disturbance `d` to `y`.
    pub fn disturbance_path(&self) -> Result<TransferFunction, LtiError> {
        self.system.transfer_function(1, 0)
    }

    fn output(&self, t: f64, x: &[f64], u: f64) -> (f64, f64) {
        let d = self.disturbance.value(t, 0.0);
        let y = self.c.iter().zip(x).map(|(c, x)| c * x).sum::<f64>() + self.d_u * u + self.d_d * d;
        (y, d)
    }
}

impl Plant for LtiPlant {
    fn order(&self) -> usize {
        self.system.order()
    }

    fn kind(&self) -> PlantKind {
        PlantKind::Output
    }

    fn initial_state(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.initial_state);
    }

    fn derivatives(&self, t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
        let n = x.len();
        let d = self.disturbance.value(t, 0.0);
        for (i, dxi) in dx.iter_mut().enumerate() {
            let row = &self.a[i * n..(i + 1) * n];
            *dxi = row.iter().zip(x).map(|(a, x)| a * x).sum::<f64>()
                + self.b_u[i] * u
                + self.b_d[i] * d;
        }
    }

    /// `A`: the disturbance is read at position 0 (an LTI plant has no shaft), so it is a
    /// function of time alone.
    fn linear_part(&self) -> Option<&[f64]> {
        Some(&self.a)
    }

    /// `B_u u + B_d d(t)`: the derivatives without the product `A · 0` (three of them a
    /// sample in the exact step). The sum `A·0 + B_u u + B_d d` of [`Plant::derivatives`]
    /// differs from it at most in the sign of an exact zero.
    fn forcing(&self, t: f64, u: f64, _zero: &[f64], dx: &mut [f64]) {
        let d = self.disturbance.value(t, 0.0);
        for ((dxi, bu), bd) in dx.iter_mut().zip(&self.b_u).zip(&self.b_d) {
            *dxi = bu * u + bd * d;
        }
    }

    /// The signals with no command applied; the simulator uses
    /// [`Plant::signals_held`].
    fn signals(&self, t: f64, x: &[f64]) -> PlantSignals {
        self.signals_held(t, x, 0.0)
    }

    fn signals_held(&self, t: f64, x: &[f64], u: f64) -> PlantSignals {
        let (y, d) = self.output(t, x, u);
        let (phase, phase_rate) = self.disturbance.phase(t, 0.0, 0.0);
        PlantSignals {
            position: 0.0,
            velocity: 0.0,
            output: y,
            disturbance: d,
            phase,
            phase_rate,
        }
    }

    fn nominal_inertia(&self) -> Option<f64> {
        None
    }
}

/// One of the two masses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mass {
    /// The mass attached to the ground (`m1`).
    First,
    /// The free mass (`m2`), where the disturbance acts.
    Second,
}

/// What is measured on the second mass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TwoMassOutput {
    /// Its displacement `x2` (m).
    Position,
    /// Its velocity `dx2/dt` (m/s).
    Velocity,
    /// Its acceleration `d²x2/dt²` (m/s²): the AFC paper's output.
    Acceleration,
}

/// The two-mass-spring-damper of the AFC paper's Fig. 8: ground —(k1, c1)— m1 —(k2, c2)—
/// m2, the disturbance force on m2, the command force on m1 or m2.
///
/// ```text
/// m1 ẍ1 = −k1 x1 − c1 ẋ1 + k2 (x2 − x1) + c2 (ẋ2 − ẋ1) + f1
/// m2 ẍ2 = −k2 (x2 − x1) − c2 (ẋ2 − ẋ1) + f2
/// ```
///
/// State `[x1, ẋ1, x2, ẋ2]`. With the paper's values (`m = 1`, `k = 100`, `c = 1`) and
/// the command on m2, the acceleration of m2 is `P(s) [u + d]` with eq. (18):
/// `P(s) = s² (s² + 2s + 200) / ((s² + 0.382s + 38.2)(s² + 2.618s + 261.8))`, the
/// denominator being exactly `s⁴ + 3s³ + 301s² + 200s + 10⁴` (tested; the printed factors
/// are rounded, and the model is the exact one: `docs/errata.md#afc-2`); with the
/// command on m1, `y = P(s) P2(s) [u] + P(s) [d]`, `P2(s) = (s + 100)/(s² + 2s + 200)`
/// (Fig. 13).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoMassSpringDamper {
    /// First mass (kg).
    pub m1: f64,
    /// Second mass (kg).
    pub m2: f64,
    /// Ground spring (N/m).
    pub k1: f64,
    /// Coupling spring (N/m).
    pub k2: f64,
    /// Ground damper (N s/m).
    pub c1: f64,
    /// Coupling damper (N s/m).
    pub c2: f64,
    /// Where the command acts.
    pub control: Mass,
    /// What is measured on the second mass.
    pub output: TwoMassOutput,
}

impl TwoMassSpringDamper {
    /// The paper's values: `m1 = m2 = 1`, `k1 = k2 = 100`, `c1 = c2 = 1`, the output the
    /// acceleration of the second mass.
    pub fn paper(control: Mass) -> Self {
        Self {
            m1: 1.0,
            m2: 1.0,
            k1: 100.0,
            k2: 100.0,
            c1: 1.0,
            c2: 1.0,
            control,
            output: TwoMassOutput::Acceleration,
        }
    }

    /// The state-space model with inputs `[u, d]` and the chosen output.
    pub fn state_space(&self) -> Result<StateSpace, LtiError> {
        let Self {
            m1,
            m2,
            k1,
            k2,
            c1,
            c2,
            ..
        } = *self;
        #[rustfmt::skip]
        let a = DMatrix::from_row_slice(4, 4, &[
            0.0, 1.0, 0.0, 0.0,
            -(k1 + k2) / m1, -(c1 + c2) / m1, k2 / m1, c2 / m1,
            0.0, 0.0, 0.0, 1.0,
            k2 / m2, c2 / m2, -k2 / m2, -c2 / m2,
        ]);
        let mut b = DMatrix::zeros(4, 2);
        match self.control {
            Mass::First => b[(1, 0)] = 1.0 / m1,
            Mass::Second => b[(3, 0)] = 1.0 / m2,
        }
        b[(3, 1)] = 1.0 / m2;
        let (c, d) = match self.output {
            TwoMassOutput::Position => (
                DMatrix::from_row_slice(1, 4, &[0.0, 0.0, 1.0, 0.0]),
                DMatrix::zeros(1, 2),
            ),
            TwoMassOutput::Velocity => (
                DMatrix::from_row_slice(1, 4, &[0.0, 0.0, 0.0, 1.0]),
                DMatrix::zeros(1, 2),
            ),
            TwoMassOutput::Acceleration => (a.rows(3, 1).into_owned(), b.rows(3, 1).into_owned()),
        };
        StateSpace::new(a, b, c, d)
    }

    /// The plant in the loop, with a disturbance on the second mass, starting at rest.
    pub fn plant(&self, disturbance: Disturbance) -> Result<LtiPlant, LtiError> {
        LtiPlant::new(self.state_space()?, disturbance, Vec::new())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{Controller, OpenLoop, Sample};
    use crate::disturbance::{FrequencyProfile, HarmonicSeries};
    use crate::ode::Integrator;
    use crate::reference::Reference;
    use crate::sensor::SensorConfig;
    use crate::simulate::{Simulation, simulate};
    use crate::trace::ColumnSpec;

    fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| (x - y).abs() <= tol * y.abs().max(1.0))
    }

    #[test]
    fn the_physical_model_reproduces_eq_18() {
        let sys = TwoMassSpringDamper::paper(Mass::Second)
            .state_space()
            .unwrap();
        let p = sys.transfer_function(0, 0).unwrap().normalized();
        assert!(
            close(p.num().coefficients(), &[1.0, 2.0, 200.0, 0.0, 0.0], 1e-12),
            "{p}"
        );
        assert!(
            close(
                p.den().coefficients(),
                &[1.0, 3.0, 301.0, 200.0, 10000.0],
                1e-12
            ),
            "{p}"
        );
        // The printed factors, to their printed precision.
        let printed = eccentric_design::lti::Polynomial::new(&[1.0, 0.382, 38.2]).mul(
            &eccentric_design::lti::Polynomial::new(&[1.0, 2.618, 261.8]),
        );
        assert!(
            close(p.den().coefficients(), printed.coefficients(), 1e-4),
            "{printed}"
        );
        // The disturbance enters at the same place: the same transfer function.
        let pd = sys.transfer_function(1, 0).unwrap().normalized();
        assert!(close(
            pd.num().coefficients(),
            p.num().coefficients(),
            1e-12
        ));
    }

    #[test]
    fn control_on_the_first_mass_is_p_times_p2() {
        let sys = TwoMassSpringDamper::paper(Mass::First)
            .state_space()
            .unwrap();
        let pu = sys.transfer_function(0, 0).unwrap();
        let pd = sys.transfer_function(1, 0).unwrap();
        let p2 = TransferFunction::new(&[1.0, 100.0], &[1.0, 2.0, 200.0]).unwrap();
        for w in [0.5, 3.0, 6.18, 16.18, 33.0, 100.0] {
            let want = pd.frequency_response(w) * p2.frequency_response(w);
            let got = pu.frequency_response(w);
            assert!(
                (got - want).norm() < 1e-10 * want.norm().max(1e-3),
                "ω = {w}"
            );
        }
        // No direct feedthrough from a force on the other mass.
        assert_eq!(sys.d()[(0, 0)], 0.0);
        assert_eq!(pu.relative_degree(), 1);
    }

    #[test]
    fn other_outputs_and_static_deflection() {
        // A static force F on m2 stretches both springs: x2 = F/k1 + F/k2.
        let mut m = TwoMassSpringDamper::paper(Mass::Second);
        m.k1 = 50.0;
        m.output = TwoMassOutput::Position;
        let dc = m.state_space().unwrap().dc_gain().unwrap();
        assert!((dc[(0, 1)] - (1.0 / 50.0 + 1.0 / 100.0)).abs() < 1e-14);
        m.output = TwoMassOutput::Velocity;
        assert!(m.state_space().unwrap().dc_gain().unwrap()[(0, 1)].abs() < 1e-14);
    }

    /// The forcing the exact step reads is the derivatives at the zero state, to the bit
    /// (an exact zero aside, whose sign may differ), for both controls and a disturbance
    /// with a swept frequency.
    #[test]
    fn the_forcing_is_the_derivatives_at_the_zero_state() {
        for mass in [Mass::First, Mass::Second] {
            let plant = TwoMassSpringDamper::paper(mass)
                .plant(Disturbance::Time {
                    profile: FrequencyProfile::Sinusoid {
                        offset: 18.0,
                        amplitude: -15.0,
                        rate: 1.25,
                        phase: 0.3,
                    },
                    series: HarmonicSeries::single(1.0, 1.0, -1.0),
                })
                .unwrap();
            let n = plant.order();
            let zero = vec![0.0; n];
            let (mut full, mut forcing) = (vec![0.0; n], vec![0.0; n]);
            for k in 0..200 {
                let t = 0.0137 * f64::from(k);
                let u = (0.7 * t).sin() * 3.0 - 1.0;
                plant.derivatives(t, &zero, u, &mut full);
                plant.forcing(t, u, &zero, &mut forcing);
                for (a, b) in full.iter().zip(&forcing) {
                    assert!(
                        a == b && (a.to_bits() == b.to_bits() || *a == 0.0),
                        "t = {t}"
                    );
                }
            }
        }
    }

    /// The open-loop plant in the sampled-data loop against the exact solution: a
    /// constant-frequency disturbance into P gives, after the transient, the sinusoid of
    /// amplitude |P(jω)| and phase ∠P(jω).
    #[test]
    fn steady_state_in_the_loop_is_the_frequency_response() {
        let omega = 10.0;
        let dist = Disturbance::Time {
            profile: FrequencyProfile::Constant { value: omega },
            series: HarmonicSeries::single(1.0, 1.0, 0.0),
        };
        let m = TwoMassSpringDamper::paper(Mass::Second);
        let plant = m.plant(dist).unwrap();
        let sim = Simulation {
            duration: 60.0,
            sample_time: 1e-3,
            integrator: Integrator::Rk4 { substeps: 4 },
            divergence_threshold: 1e9,
        };
        let r = simulate(
            &plant,
            &Reference::Constant { value: 0.0 },
            SensorConfig::default(),
            &mut OpenLoop,
            &sim,
        );
        let g = plant.disturbance_path().unwrap().frequency_response(omega);
        let t = r.trace.t();
        let y = r.trace.column("y").unwrap();
        let mut worst: f64 = 0.0;
        for k in (55_000..60_000).step_by(37) {
            let want = g.norm() * (omega * t[k] + g.arg()).cos();
            worst = worst.max((y[k] - want).abs());
        }
        // The slowest mode decays as e^{−0.191 t}: e^{−10.5} ≈ 3e-5 by t = 55 s.
        assert!(worst < 1e-3 * g.norm(), "worst {worst}, |P| = {}", g.norm());
        let phase = r.trace.column("disturbance").unwrap();
        assert!((phase[1000] - (omega * 1.0).cos()).abs() < 1e-12);
    }

    /// The feedthrough reads the command held over the last interval.
    #[test]
    fn the_output_is_sampled_before_the_new_command() {
        struct Steps;
        impl Controller for Steps {
            fn update(&mut self, s: &Sample) -> f64 {
                (s.t * 1000.0).round() // u_k = k
            }
            fn telemetry_columns(&self) -> &'static [ColumnSpec] {
                &[]
            }
            fn telemetry(&self, _: &mut [f64]) {}
        }
        // y = u + d through a pure gain (D = 1, no state).
        let g = TransferFunction::gain(1.0).unwrap();
        let plant = LtiPlant::from_transfer_function(&g, Disturbance::None).unwrap();
        assert_eq!(plant.order(), 0);
        let sim = Simulation {
            duration: 0.01,
            sample_time: 1e-3,
            integrator: Integrator::Rk4 { substeps: 1 },
            divergence_threshold: 1e9,
        };
        let r = simulate(
            &plant,
            &Reference::Constant { value: 0.0 },
            SensorConfig::default(),
            &mut Steps,
            &sim,
        );
        let y = r.trace.column("y").unwrap();
        let u = r.trace.column("u").unwrap();
        assert_eq!(y[0], 0.0);
        for k in 1..y.len() {
            assert_eq!(y[k], u[k - 1], "y at sample {k} shows u_(k-1)");
        }
    }

    #[test]
    fn refuses_a_model_with_the_wrong_shape() {
        let s = TwoMassSpringDamper::paper(Mass::Second)
            .state_space()
            .unwrap();
        let one = s.channel(0, 0).unwrap();
        assert!(matches!(
            LtiPlant::new(one, Disturbance::None, vec![]),
            Err(LtiError::Dimensions(_))
        ));
        assert!(matches!(
            LtiPlant::new(s.clone(), Disturbance::None, vec![0.0; 3]),
            Err(LtiError::Dimensions(_))
        ));
        assert_eq!(
            LtiPlant::new(s, Disturbance::None, vec![f64::NAN; 4]),
            Err(LtiError::NotFinite)
        );
    }
}
