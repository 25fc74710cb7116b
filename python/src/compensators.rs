//! The core compensators as Python classes, stepped one sample at a time from a Python
//! control loop (a drive's own Python tools, a hardware-in-the-loop bench).
//!
//! One generic wrapper, [`Stepped`], holds a core configuration and its state and calls
//! them through the core's [`Compensator`] trait, as firmware does; everything the
//! Python classes share is written once, on it:
//!
//! * `update(…)` on the family's base class: [`VelocityCompensator`]
//!   (`update(velocity_ref, acceleration_ref, position, velocity)`) or
//!   [`OutputCompensator`] (`update(output, phase, frequency)`);
//! * on the common base [`PyCompensator`] (`eccentric.Compensator`): the attributes, one
//!   per telemetry [`Signal`] the core declares (`theta_hat`, …, the name `name_index`
//!   for a member of an indexed family) plus the state fields the binding adds with
//!   [`Exposed`] (`z1_hat`, …); `telemetry()`, `signals`, `mode`, `trigger`, `reset()`.
//!
//! A compensator added to the core therefore needs a class with a constructor (its
//! keyword arguments into the core's parameter struct and validated constructor), and,
//! if it has state worth reading beyond its telemetry, an [`Exposed`] impl.
//!
//! Invalid parameters raise `eccentric.ConfigError` (a `ValueError`) naming the
//! parameter, from the core's own validation.

use crate::errors::{config_error, config_error_at};
use eccentric::aec::{AecConfig, AecParams, AecState, ReversalHandling};
use eccentric::afc::{AfcState, Algorithm, LtvConfig, LtvState};
use eccentric::fault::{FaultKind, FaultState};
use eccentric::filter::{Prefiltered, PrefilteredState};
use eccentric::friction::{
    FrictionFeedforwardConfig, FrictionFeedforwardParams, FrictionFeedforwardState, LuGreParams,
    Stribeck,
};
use eccentric::harmonic_afc::{
    Design, HarmonicAfcConfig, HarmonicAfcParams, HarmonicAfcState, HoldCompensation, LoopModel,
    VelocityMeasurement,
};
use eccentric::lookup_table::{
    Interpolation, LookupTable as CoreTable, LookupTableConfig, LookupTableParams, LookupTableState,
};
use eccentric::pi::{PiConfig, PiParams, PiState};
use eccentric::repetitive::{
    FirstOrderModel, InnerLoop, IntervalModel, RepetitiveConfig, RepetitiveParams, RepetitiveState,
};
use eccentric::{
    AfcInput, Compensator, Measurement, Mode, Setpoint, Signal, Trigger, VelocityInput,
};
use eccentric_design::afc::{AFC_MAX_ORDER, AfcForm, AfcSpec, Discretization};
use eccentric_design::lti::TransferFunction;
use eccentric_sim::controller::column;
use pyo3::exceptions::{PyAttributeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A sample of either family.
#[derive(Debug, Clone, Copy)]
pub enum Input {
    /// Setpoint and measurement of a velocity loop.
    Velocity(VelocityInput<f64>),
    /// Measured output, phase and frequency of an output-cancellation loop.
    Output(AfcInput<f64>),
}

/// A compensator input that can be taken from an [`Input`].
pub trait FromInput: Sized {
    /// The input, if `input` is of this family.
    fn from_input(input: Input) -> Option<Self>;
}

impl FromInput for VelocityInput<f64> {
    fn from_input(input: Input) -> Option<Self> {
        match input {
            Input::Velocity(v) => Some(v),
            Input::Output(_) => None,
        }
    }
}

impl FromInput for AfcInput<f64> {
    fn from_input(input: Input) -> Option<Self> {
        match input {
            Input::Output(v) => Some(v),
            Input::Velocity(_) => None,
        }
    }
}

/// A state field readable from Python besides the telemetry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Num {
    /// A value.
    Float(f64),
    /// A count.
    Count(u64),
    /// A name, or `None` (the kind of the last refused sample).
    Text(Option<&'static str>),
}

/// The name of a fault kind, as `fault_kind` reads it: the last refused sample's reason
/// (kept after the compensator recovers; `None` if no sample was ever refused).
pub fn fault_kind_name(kind: Option<FaultKind>) -> Option<&'static str> {
    kind.map(|k| match k {
        FaultKind::NotFinite => "not_finite",
        FaultKind::OutOfRange => "out_of_range",
        FaultKind::Jump => "jump",
        FaultKind::Result => "result",
    })
}

/// The fault record's field besides its telemetry (`fault`, `faults`).
fn fault_field(fault: &FaultState<f64>, name: &str) -> Option<Num> {
    (name == "fault_kind").then_some(Num::Text(fault_kind_name(fault.last_kind)))
}

/// The state fields of a compensator that Python may read beyond its telemetry signals
/// (estimates the core does not report, counters).
pub trait Exposed: Compensator<f64> {
    /// Their names.
    const FIELDS: &'static [&'static str] = &[];
    /// Their names for this state (a wrapper adds its inner compensator's).
    fn field_names(state: &Self::State) -> Vec<&'static str> {
        let _ = state;
        Self::FIELDS.to_vec()
    }
    /// The field `name` of `state`.
    fn field(state: &Self::State, name: &str) -> Option<Num> {
        let _ = (state, name);
        None
    }
}

impl Exposed for AecConfig<f64> {
    const FIELDS: &'static [&'static str] = &["z1_hat", "phi_hat", "fault_kind"];
    fn field(state: &AecState<f64>, name: &str) -> Option<Num> {
        match name {
            "z1_hat" => Some(Num::Float(state.z1_hat)),
            "phi_hat" => Some(Num::Float(state.phi_hat)),
            _ => fault_field(&state.fault, name),
        }
    }
}

impl Exposed for PiConfig<f64> {
    const FIELDS: &'static [&'static str] = &["fault_kind"];
    fn field(state: &PiState<f64>, name: &str) -> Option<Num> {
        fault_field(&state.fault, name)
    }
}

impl Exposed for FrictionFeedforwardConfig<f64> {
    // Named like its telemetry (`feedforward_fault`, `feedforward_faults`), so that it
    // stays apart from the record of a compensator it is added to.
    const FIELDS: &'static [&'static str] = &["eta_hat", "feedforward_fault_kind"];
    fn field(state: &FrictionFeedforwardState<f64>, name: &str) -> Option<Num> {
        match name {
            "eta_hat" => Some(Num::Float(state.eta_hat)),
            "feedforward_fault_kind" => Some(Num::Text(fault_kind_name(state.fault.last_kind))),
            _ => None,
        }
    }
}

impl Exposed for RepetitiveConfig<f64, Vec<f64>> {
    const FIELDS: &'static [&'static str] = &["guard_count", "samples", "fault_kind"];
    fn field(state: &RepetitiveState<f64, Vec<f64>>, name: &str) -> Option<Num> {
        match name {
            "guard_count" => Some(Num::Count(u64::from(state.guard_count))),
            "samples" => Some(Num::Count(u64::from(state.samples))),
            _ => fault_field(&state.fault, name),
        }
    }
}

type AfcCore = eccentric::afc::AfcConfig<f64, AFC_MAX_ORDER>;

impl Exposed for AfcCore {
    const FIELDS: &'static [&'static str] = &["step", "fault_kind"];
    fn field(state: &AfcState<f64, AFC_MAX_ORDER>, name: &str) -> Option<Num> {
        match name {
            "step" => Some(Num::Float(state.step)),
            _ => fault_field(&state.fault, name),
        }
    }
}

impl Exposed for LtvConfig<f64, AFC_MAX_ORDER> {
    const FIELDS: &'static [&'static str] = &["fault_kind"];
    fn field(state: &LtvState<f64, AFC_MAX_ORDER>, name: &str) -> Option<Num> {
        fault_field(&state.fault, name)
    }
}

impl<C: Exposed> Exposed for Prefiltered<C, f64, AFC_MAX_ORDER> {
    fn field_names(state: &Self::State) -> Vec<&'static str> {
        let mut names = C::field_names(&state.inner);
        names.push("prefilter_fault_kind");
        names
    }
    fn field(state: &PrefilteredState<C::State, f64, AFC_MAX_ORDER>, name: &str) -> Option<Num> {
        match name {
            "prefilter_fault_kind" => Some(Num::Text(fault_kind_name(state.fault.last_kind))),
            _ => C::field(&state.inner, name),
        }
    }
}

/// What the Python classes need of a compensator, whatever its type.
pub trait Stepper: Send + Sync {
    /// One sample; `None` if `input` is not of the compensator's family.
    fn update(&mut self, input: Input) -> Option<f64>;
    /// Sets the mode for the next command.
    fn set_mode(&mut self, mode: Mode);
    /// The mode last set.
    fn mode(&self) -> Mode;
    /// Back to the initial state (keeping the mode).
    fn reset(&mut self);
    /// `(signal, value)` for each telemetry signal, in the core's order.
    fn telemetry(&self) -> Vec<(Signal, f64)>;
    /// A state field of [`Exposed`].
    fn field(&self, name: &str) -> Option<Num>;
    /// The names of the [`Exposed`] fields.
    fn field_names(&self) -> Vec<&'static str>;
    /// When the compensator must be called.
    fn trigger(&self) -> Trigger<f64>;
    /// A copy in the same state (for a wrapper that takes it as its inner compensator).
    fn clone_box(&self) -> Box<dyn Stepper>;
}

impl Clone for Box<dyn Stepper> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// A core configuration with its state (and its initial state, for `reset`).
#[derive(Clone)]
pub struct Stepped<C: Compensator<f64>> {
    config: C,
    state: C::State,
    initial: C::State,
    mode: Mode,
}

impl<C> Stepped<C>
where
    C: Compensator<f64>,
    C::State: Clone,
{
    /// `config` from `state`, in `mode`.
    pub fn new(config: C, state: C::State, mode: Mode) -> Self {
        let mut s = Self {
            initial: state.clone(),
            config,
            state,
            mode,
        };
        s.config.set_mode(&mut s.state, mode);
        s
    }
}

impl<C> Stepper for Stepped<C>
where
    C: Exposed + Clone + Send + Sync + 'static,
    C::State: Clone + Send + Sync + 'static,
    C::Input: FromInput,
{
    fn update(&mut self, input: Input) -> Option<f64> {
        let input = C::Input::from_input(input)?;
        Some(self.config.update(&mut self.state, input))
    }

    fn set_mode(&mut self, mode: Mode) {
        self.mode = mode;
        self.config.set_mode(&mut self.state, mode);
    }

    fn mode(&self) -> Mode {
        self.mode
    }

    fn reset(&mut self) {
        self.state = self.initial.clone();
        self.config.set_mode(&mut self.state, self.mode);
    }

    fn telemetry(&self) -> Vec<(Signal, f64)> {
        let mut out = Vec::new();
        self.config
            .telemetry(&self.state, &mut |s, v| out.push((*s, v)));
        out
    }

    fn field(&self, name: &str) -> Option<Num> {
        C::field(&self.state, name)
    }

    fn field_names(&self) -> Vec<&'static str> {
        C::field_names(&self.state)
    }

    fn trigger(&self) -> Trigger<f64> {
        self.config.trigger()
    }

    fn clone_box(&self) -> Box<dyn Stepper> {
        Box::new(self.clone())
    }
}

/// A signal's attribute name: `name`, or `name_index` for a member of a family (the
/// trace column's name).
fn attribute(signal: &Signal) -> String {
    column(signal).name.into_owned()
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Predictor => "predictor",
        Mode::Compensator => "compensator",
    }
}

fn parse_mode(py: Python<'_>, mode: &str) -> PyResult<Mode> {
    match mode {
        "predictor" => Ok(Mode::Predictor),
        "compensator" => Ok(Mode::Compensator),
        other => Err(config_error_at(
            py,
            "mode",
            &format!("`mode` must be \"predictor\" or \"compensator\", got {other:?}"),
        )),
    }
}

/// Every compensator: its telemetry as attributes, its mode, its trigger.
///
/// Attributes: one per telemetry signal (see `signals`) and the state fields listed in
/// `fields`, read at any time (the values after the last `update`).
#[pyclass(subclass, module = "eccentric", name = "Compensator")]
pub struct PyCompensator {
    inner: Box<dyn Stepper>,
    /// A PI's parameters (the loop model of a harmonic AFC built around it).
    pi: Option<PiParams<f64>>,
}

#[pymethods]
impl PyCompensator {
    /// `"predictor"` (learn, do not act: the AEC's s = 0) or `"compensator"` (s = 1).
    /// Compensators without a predictor mode ignore it. Takes effect from the next
    /// `update`, never moving the estimates.
    #[getter]
    fn mode(&self) -> &'static str {
        mode_name(self.inner.mode())
    }

    #[setter(mode)]
    fn set_mode_py(&mut self, py: Python<'_>, mode: &str) -> PyResult<()> {
        let mode = parse_mode(py, mode)?;
        self.inner.set_mode(mode);
        Ok(())
    }

    /// Back to the state the compensator was built with (the mode is kept).
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The telemetry: `{name: value}` in the core's order (the trace columns of
    /// `eccentric run`).
    fn telemetry<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (s, v) in self.inner.telemetry() {
            d.set_item(attribute(&s), v)?;
        }
        Ok(d)
    }

    /// `[(name, unit, description), …]` of the telemetry signals.
    #[getter]
    fn signals(&self) -> Vec<(String, &'static str, &'static str)> {
        self.inner
            .telemetry()
            .into_iter()
            .map(|(s, _)| (attribute(&s), s.unit, s.label))
            .collect()
    }

    /// The state fields readable as attributes besides the telemetry.
    #[getter]
    fn fields(&self) -> Vec<&'static str> {
        self.inner.field_names()
    }

    /// When to call `update`: `("period", h)`, every `h` seconds, or `("angle", Δθ)`,
    /// every `Δθ` radians of forward rotation.
    #[getter]
    fn trigger(&self) -> (&'static str, f64) {
        match self.inner.trigger() {
            Trigger::Period(h) => ("period", h),
            Trigger::Angle(a) => ("angle", a),
        }
    }

    fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        if let Some((_, v)) = self
            .inner
            .telemetry()
            .into_iter()
            .find(|(s, _)| attribute(s) == name)
        {
            return Ok(v.into_pyobject(py)?.into_any());
        }
        match self.inner.field(name) {
            Some(Num::Float(v)) => Ok(v.into_pyobject(py)?.into_any()),
            Some(Num::Count(n)) => Ok(n.into_pyobject(py)?.into_any()),
            Some(Num::Text(t)) => Ok(t.into_pyobject(py)?.into_any()),
            None => Err(PyAttributeError::new_err(format!(
                "this compensator has no attribute `{name}` (its telemetry: {})",
                self.signals()
                    .into_iter()
                    .map(|(n, ..)| n)
                    .chain(self.fields().into_iter().map(str::to_owned))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))),
        }
    }

    fn __dir__(slf: &Bound<'_, Self>) -> PyResult<Vec<String>> {
        let py = slf.py();
        let mut names: Vec<String> = py
            .get_type::<pyo3::types::PyAny>()
            .getattr("__dir__")?
            .call1((slf,))?
            .extract()?;
        let this = slf.borrow();
        names.extend(this.signals().into_iter().map(|(n, ..)| n));
        names.extend(this.fields().into_iter().map(str::to_owned));
        names.sort();
        names.dedup();
        Ok(names)
    }

    fn __repr__(slf: &Bound<'_, Self>) -> PyResult<String> {
        let class = slf.get_type().name()?.to_string();
        let this = slf.borrow();
        let values: Vec<String> = this
            .inner
            .telemetry()
            .into_iter()
            .map(|(s, v)| format!("{}={v}", attribute(&s)))
            .collect();
        Ok(format!(
            "<eccentric.{class} mode={:?} {}>",
            this.mode(),
            values.join(" ")
        ))
    }
}

fn family_error() -> PyErr {
    PyTypeError::new_err("this compensator takes the other family's input")
}

/// A velocity-loop compensator: `update(velocity_ref, acceleration_ref, position,
/// velocity) -> command`.
#[pyclass(extends = PyCompensator, subclass, module = "eccentric")]
pub struct VelocityCompensator;

#[pymethods]
impl VelocityCompensator {
    /// One sample: the reference velocity `v_d` (rad/s) and acceleration `dv_d/dt`
    /// (rad/s²), the measured shaft angle `x` (rad, unwrapped) and velocity `v` (rad/s).
    /// Returns the command `u` (N m, or the plant's input unit), to hold until the next
    /// sample.
    fn update(
        mut slf: PyRefMut<'_, Self>,
        velocity_ref: f64,
        acceleration_ref: f64,
        position: f64,
        velocity: f64,
    ) -> PyResult<f64> {
        let input = VelocityInput::new(
            Setpoint {
                velocity: velocity_ref,
                acceleration: acceleration_ref,
            },
            Measurement { position, velocity },
        );
        let base: &mut PyCompensator = slf.as_super();
        base.inner
            .update(Input::Velocity(input))
            .ok_or_else(family_error)
    }
}

/// An output-cancellation compensator (the AFC): `update(output, phase, frequency) ->
/// command`.
#[pyclass(extends = PyCompensator, subclass, module = "eccentric")]
pub struct OutputCompensator;

#[pymethods]
impl OutputCompensator {
    /// One sample: the measured output `y` (before the new command acts), the
    /// disturbance's known phase `α_d` (rad, wrapped or not) and frequency `ω_d`
    /// (rad/s). Returns the command `u`, to hold until the next sample.
    fn update(
        mut slf: PyRefMut<'_, Self>,
        output: f64,
        phase: f64,
        frequency: f64,
    ) -> PyResult<f64> {
        let base: &mut PyCompensator = slf.as_super();
        base.inner
            .update(Input::Output(AfcInput::new(output, phase, frequency)))
            .ok_or_else(family_error)
    }
}

fn velocity<S: Stepper + 'static>(s: S) -> PyClassInitializer<VelocityCompensator> {
    PyClassInitializer::from(PyCompensator {
        inner: Box::new(s),
        pi: None,
    })
    .add_subclass(VelocityCompensator)
}

fn output<S: Stepper + 'static>(s: S) -> PyClassInitializer<OutputCompensator> {
    PyClassInitializer::from(PyCompensator {
        inner: Box::new(s),
        pi: None,
    })
    .add_subclass(OutputCompensator)
}

/// The adaptive eccentricity compensator of Canudas de Wit & Praly (2000), eqs.
/// (26)–(30): learns a disturbance `Λ cos(ωx + Φ)` of unknown amplitude and frequency.
///
/// Parameters (SI units): `inertia` J (kg m²), `kv` (N m s/rad), `k0` (N m s/rad),
/// `k1` (N m/rad), `gamma` γ (1/(N² m² rad)), `sample_time` h (s), `substeps` (RK4 steps
/// a sample); initial estimates `theta_hat0` (θ̂ of ω², dimensionless), `z1_hat0`,
/// `z2_hat0` (N m); `reversal_speed` (rad/s) with `freeze_adaptation` and/or
/// `flip_on_reversal` for plants whose disturbance follows the sign of the velocity;
/// `mode` "predictor" (s = 0, the default) or "compensator" (s = 1). The paper's
/// simulation: `Aec(inertia=0.0022, kv=0.088, k0=1, k1=5, gamma=5, sample_time=1e-3)`.
#[pyclass(extends = VelocityCompensator, module = "eccentric")]
pub struct Aec;

#[pymethods]
impl Aec {
    #[new]
    #[pyo3(signature = (*, inertia, kv, k0, k1, gamma, sample_time, substeps=1, theta_hat0=0.0, z1_hat0=0.0, z2_hat0=0.0, reversal_speed=None, freeze_adaptation=false, flip_on_reversal=false, mode="predictor"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        inertia: f64,
        kv: f64,
        k0: f64,
        k1: f64,
        gamma: f64,
        sample_time: f64,
        substeps: u32,
        theta_hat0: f64,
        z1_hat0: f64,
        z2_hat0: f64,
        reversal_speed: Option<f64>,
        freeze_adaptation: bool,
        flip_on_reversal: bool,
        mode: &str,
    ) -> PyResult<PyClassInitializer<Self>> {
        let mode = parse_mode(py, mode)?;
        let config = AecConfig::new(AecParams {
            inertia,
            kv,
            k0,
            k1,
            gamma,
            sample_time,
            substeps,
        })
        .map_err(|e| config_error(py, &e))?;
        let config = match (reversal_speed, freeze_adaptation || flip_on_reversal) {
            (None, false) => config,
            (Some(speed), true) => config
                .with_reversal_handling(ReversalHandling {
                    speed,
                    freeze: freeze_adaptation,
                    flip: flip_on_reversal,
                })
                .map_err(|e| config_error(py, &e))?,
            (Some(_), false) => {
                return Err(config_error_at(
                    py,
                    "reversal_speed",
                    "`reversal_speed` is unused without freeze_adaptation=True or flip_on_reversal=True",
                ));
            }
            (None, true) => {
                return Err(config_error_at(
                    py,
                    "reversal_speed",
                    "freeze_adaptation and flip_on_reversal need `reversal_speed`, the half-width of the reversal band (rad/s)",
                ));
            }
        };
        for (field, v) in [
            ("theta_hat0", theta_hat0),
            ("z1_hat0", z1_hat0),
            ("z2_hat0", z2_hat0),
        ] {
            if !v.is_finite() {
                return Err(config_error(
                    py,
                    &eccentric::ConfigError::NotFinite { field },
                ));
            }
        }
        let state = AecState::with_estimates(theta_hat0, z1_hat0, z2_hat0);
        Ok(velocity(Stepped::new(config, state, mode)).add_subclass(Aec))
    }
}

/// The PI / P velocity regulator (the AEC paper's baseline, eq. (45)):
/// `u = sat(J dv_d/dt + kp e + ki ∫e dt)`, `e = v_d − v`, backward-Euler integrator with
/// conditional-integration anti-windup.
///
/// Parameters: `kp` (N m s/rad), `ki` (N m/rad; 0 for a P regulator), `sample_time` (s),
/// `inertia` of the acceleration feedforward (kg m²; 0, the default, for none),
/// `output_limit` (N m; infinity, the default, for none).
#[pyclass(extends = VelocityCompensator, module = "eccentric")]
pub struct Pi;

#[pymethods]
impl Pi {
    #[new]
    #[pyo3(signature = (*, kp, ki, sample_time, inertia=0.0, output_limit=f64::INFINITY))]
    fn new(
        py: Python<'_>,
        kp: f64,
        ki: f64,
        sample_time: f64,
        inertia: f64,
        output_limit: f64,
    ) -> PyResult<PyClassInitializer<Self>> {
        let params = PiParams {
            kp,
            ki,
            inertia,
            sample_time,
            output_limit,
        };
        let config = PiConfig::new(params).map_err(|e| config_error(py, &e))?;
        let stepped = Stepped::new(config, PiState::default(), Mode::Predictor);
        Ok(PyClassInitializer::from(PyCompensator {
            inner: Box::new(stepped),
            pi: Some(params),
        })
        .add_subclass(VelocityCompensator)
        .add_subclass(Pi))
    }
}

/// The LuGre friction feedforward `F̂(v_d)` of the AEC paper, eqs. (43)–(44): the
/// friction predicted from the reference velocity alone. Add its command to another
/// compensator's (`u = aec.update(…) + ff.update(…)`, eq. (42)).
///
/// Parameters: `sigma0` (N m/rad), `sigma1` (N m s/rad), `sigma2` (N m s/rad),
/// `coulomb` F_C (N m), optionally the Stribeck curve `static_friction` F_S (N m) with
/// `stribeck_velocity` v0 (rad/s), and `sample_time` (s). Table I without Stribeck:
/// `FrictionFeedforward(sigma0=260, sigma1=0.6, sigma2=0.011, coulomb=0.38,
/// sample_time=1e-3)`.
#[pyclass(extends = VelocityCompensator, module = "eccentric")]
pub struct FrictionFeedforward;

#[pymethods]
impl FrictionFeedforward {
    #[new]
    #[pyo3(signature = (*, sigma0, sigma1, sigma2, coulomb, sample_time, static_friction=None, stribeck_velocity=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        sigma0: f64,
        sigma1: f64,
        sigma2: f64,
        coulomb: f64,
        sample_time: f64,
        static_friction: Option<f64>,
        stribeck_velocity: Option<f64>,
    ) -> PyResult<PyClassInitializer<Self>> {
        let stribeck = match (static_friction, stribeck_velocity) {
            (None, None) => None,
            (Some(static_friction), Some(velocity)) => Some(Stribeck {
                static_friction,
                velocity,
            }),
            (Some(_), None) | (None, Some(_)) => {
                return Err(config_error_at(
                    py,
                    "stribeck_velocity",
                    "the Stribeck curve needs both `static_friction` and `stribeck_velocity`",
                ));
            }
        };
        let config = FrictionFeedforwardConfig::new(FrictionFeedforwardParams {
            model: LuGreParams {
                sigma0,
                sigma1,
                sigma2,
                coulomb,
                stribeck,
            },
            sample_time,
        })
        .map_err(|e| config_error(py, &e))?;
        Ok(velocity(Stepped::new(
            config,
            FrictionFeedforwardState::new(),
            Mode::Predictor,
        ))
        .add_subclass(FrictionFeedforward))
    }
}

/// The position-domain repetitive compensator of Wu, She & Cai: call `update` once
/// every `sample_angle` = `period / period_samples` radians of forward rotation (its
/// `trigger` is `("angle", Δθ)`), not every fixed period.
///
/// Parameters: the plant model `J dω/dt + D ω = B_u u` as `inertia` J (kg m²),
/// `damping` D (N m s/rad), `input_gain` B_u; `period_samples` L (samples per period
/// of the disturbance); `period` (rad, 2π by default); `k1_bar` (the K̄1 coefficients,
/// eq. (13); empty for K1 = 1) and `k2` (the FIR K2; empty for K2 = 0); `inner_loop`
/// "nonlinear" (eq. (7), with `interval` "held_speed" or "exact" and `min_speed`
/// rad/s) or "linear" (frozen at `standard_speed` rad/s); `output_limit`.
#[pyclass(extends = VelocityCompensator, module = "eccentric")]
pub struct Repetitive;

#[pymethods]
impl Repetitive {
    #[new]
    #[pyo3(signature = (*, inertia, damping, input_gain, period_samples, period=std::f64::consts::TAU, k1_bar=Vec::new(), k2=Vec::new(), inner_loop="nonlinear", interval="held_speed", min_speed=0.01, standard_speed=None, output_limit=f64::INFINITY))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        inertia: f64,
        damping: f64,
        input_gain: f64,
        period_samples: usize,
        period: f64,
        k1_bar: Vec<f64>,
        k2: Vec<f64>,
        inner_loop: &str,
        interval: &str,
        min_speed: f64,
        standard_speed: Option<f64>,
        output_limit: f64,
    ) -> PyResult<PyClassInitializer<Self>> {
        if !(period.is_finite() && period > 0.0) {
            return Err(config_error(
                py,
                &eccentric::ConfigError::NotPositive { field: "period" },
            ));
        }
        let inner_loop = match (inner_loop, standard_speed) {
            ("nonlinear", None) => InnerLoop::Nonlinear {
                interval: match interval {
                    "held_speed" => IntervalModel::HeldSpeed,
                    "exact" => IntervalModel::Exact,
                    other => {
                        return Err(config_error_at(
                            py,
                            "interval",
                            &format!(
                                "`interval` must be \"held_speed\" or \"exact\", got {other:?}"
                            ),
                        ));
                    }
                },
                min_speed,
            },
            ("linear", Some(standard_speed)) => InnerLoop::Linear { standard_speed },
            ("nonlinear", Some(_)) => {
                return Err(config_error_at(
                    py,
                    "standard_speed",
                    "`standard_speed` only applies to inner_loop=\"linear\"",
                ));
            }
            ("linear", None) => {
                return Err(config_error_at(
                    py,
                    "standard_speed",
                    "the linear design needs its `standard_speed` (rad/s)",
                ));
            }
            (other, _) => {
                return Err(config_error_at(
                    py,
                    "inner_loop",
                    &format!("`inner_loop` must be \"nonlinear\" or \"linear\", got {other:?}"),
                ));
            }
        };
        let config = RepetitiveConfig::new(RepetitiveParams {
            model: FirstOrderModel::from_physical(inertia, damping, input_gain),
            sample_angle: period / period_samples.max(1) as f64,
            period_samples,
            k1_bar,
            k2,
            inner_loop,
            output_limit,
        })
        .map_err(|e| {
            // The core names the model's coefficients; name the arguments given.
            match e.field() {
                core @ ("a" | "b" | "psi" | "sample_angle") => {
                    let field = match core {
                        "a" => "damping",
                        "sample_angle" => "period",
                        _ => "input_gain",
                    };
                    config_error_at(py, field, &format!("`{field}`: the model's {e}"))
                }
                _ => config_error(py, &e),
            }
        })?;
        let state = RepetitiveState::new(&config, vec![0.0; config.state_len()])
            .map_err(|e| config_error(py, &e))?;
        Ok(velocity(Stepped::new(config, state, Mode::Predictor)).add_subclass(Repetitive))
    }
}

fn discretization(py: Python<'_>, field: &str, name: &str) -> PyResult<Discretization> {
    match name {
        "tustin" => Ok(Discretization::Tustin),
        "zoh" => Ok(Discretization::Zoh),
        "foh" => Ok(Discretization::Foh),
        other => Err(config_error_at(
            py,
            field,
            &format!("`{field}` must be \"tustin\", \"zoh\" or \"foh\", got {other:?}"),
        )),
    }
}

fn transfer_function(
    py: Python<'_>,
    field: &str,
    num: &[f64],
    den: &[f64],
) -> PyResult<TransferFunction> {
    TransferFunction::new(num, den)
        .map_err(|e| config_error_at(py, field, &format!("{field}: {e}")))
}

/// Adaptive feedforward cancellation with an augmented error (Guo & Bodson): cancels
/// `θ_c cos α_d + θ_s sin α_d` of known phase `α_d` behind a stable plant `P(s)`.
///
/// Parameters: the plant estimate `P̂(s) = plant_num(s)/plant_den(s)` (coefficients,
/// highest power first; proper and stable), `gain` g (the paper's 100), `sample_time`
/// (s), `algorithm` "augmented_error" (eqs. (7)–(8)) or "gradient", `form` "adaptive"
/// (the parameters θ, eqs. (7)–(9)) or "ltv" (Theorem 1's LTV form, eqs. (16)–(17):
/// the same commands from the state x_c), `regressor_discretization` ("foh", "zoh" or
/// "tustin"), `command_lead` ℓ (s; h/2 by default), `theta0` θ(0), and an optional
/// `prefilter_num`/`prefilter_den` (P̂2⁻¹ between the law and the plant, sampled by
/// `prefilter_discretization`). The sampled models are those of `eccentric run`.
#[pyclass(extends = OutputCompensator, module = "eccentric")]
pub struct Afc;

#[pymethods]
impl Afc {
    #[new]
    #[pyo3(signature = (*, plant_num, plant_den, gain, sample_time, algorithm="augmented_error", form="adaptive", regressor_discretization="foh", command_lead=None, theta0=(0.0, 0.0), prefilter_num=None, prefilter_den=None, prefilter_discretization="tustin"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        plant_num: Vec<f64>,
        plant_den: Vec<f64>,
        gain: f64,
        sample_time: f64,
        algorithm: &str,
        form: &str,
        regressor_discretization: &str,
        command_lead: Option<f64>,
        theta0: (f64, f64),
        prefilter_num: Option<Vec<f64>>,
        prefilter_den: Option<Vec<f64>>,
        prefilter_discretization: &str,
    ) -> PyResult<PyClassInitializer<Self>> {
        let algorithm = match algorithm {
            "augmented_error" => Algorithm::AugmentedError,
            "gradient" => Algorithm::Gradient,
            other => {
                return Err(config_error_at(
                    py,
                    "algorithm",
                    &format!(
                        "`algorithm` must be \"augmented_error\" or \"gradient\", got {other:?}"
                    ),
                ));
            }
        };
        if !(sample_time.is_finite() && sample_time > 0.0) {
            // Checked before the plant estimate is sampled with it.
            return Err(config_error(
                py,
                &eccentric::ConfigError::NotPositive {
                    field: "sample_time",
                },
            ));
        }
        let form = match form {
            "adaptive" => AfcForm::Adaptive,
            "ltv" => AfcForm::Ltv,
            other => {
                return Err(config_error_at(
                    py,
                    "form",
                    &format!("`form` must be \"adaptive\" or \"ltv\", got {other:?}"),
                ));
            }
        };
        let prefilter = match (prefilter_num, prefilter_den) {
            (None, None) => None,
            (Some(n), Some(d)) => Some((
                transfer_function(py, "prefilter", &n, &d)?,
                discretization(py, "prefilter_discretization", prefilter_discretization)?,
            )),
            _ => {
                return Err(config_error_at(
                    py,
                    "prefilter",
                    "a prefilter needs both `prefilter_num` and `prefilter_den`",
                ));
            }
        };
        let spec = AfcSpec {
            algorithm,
            gain,
            sample_time,
            plant_estimate: transfer_function(py, "plant_estimate", &plant_num, &plant_den)?,
            prefilter,
            regressor_discretization: discretization(
                py,
                "regressor_discretization",
                regressor_discretization,
            )?,
            command_lead: command_lead.unwrap_or(sample_time / 2.0),
            form,
            theta0: [theta0.0, theta0.1],
        };
        let s = spec
            .sampled()
            .map_err(|e| config_error_at(py, e.field(), &e.to_string()))?;
        let (config, t0) = (s.config, s.theta0);
        let init = match (s.form, s.prefilter) {
            (AfcForm::Adaptive, None) => {
                output(Stepped::new(config, AfcState::new(t0), Mode::Predictor))
            }
            (AfcForm::Adaptive, Some(f)) => output(Stepped::new(
                Prefiltered::new(config, f),
                PrefilteredState::new(AfcState::new(t0)),
                Mode::Predictor,
            )),
            (AfcForm::Ltv, None) => output(Stepped::new(
                LtvConfig::new(config),
                LtvState::new(t0),
                Mode::Predictor,
            )),
            (AfcForm::Ltv, Some(f)) => output(Stepped::new(
                Prefiltered::new(LtvConfig::new(config), f),
                PrefilteredState::new(LtvState::new(t0)),
                Mode::Predictor,
            )),
        };
        Ok(init.add_subclass(Afc))
    }
}

/// A velocity compensator given from Python as the inner loop of a core wrapper (the
/// lookup table, the harmonic AFC): the wrapper calls it through the [`Compensator`]
/// trait, as firmware calls its PI; its state is a copy of the Python object's.
#[derive(Debug, Clone, Copy)]
pub struct Inner {
    trigger: Trigger<f64>,
}

impl Compensator<f64> for Inner {
    type Input = VelocityInput<f64>;
    type State = Box<dyn Stepper>;

    fn update(&self, state: &mut Box<dyn Stepper>, input: VelocityInput<f64>) -> f64 {
        // Only velocity compensators are accepted as `inner` (the constructors take a
        // `VelocityCompensator`), so the family always matches.
        state.update(Input::Velocity(input)).unwrap_or(f64::NAN)
    }

    fn trigger(&self) -> Trigger<f64> {
        self.trigger
    }

    fn set_mode(&self, state: &mut Box<dyn Stepper>, mode: Mode) {
        state.set_mode(mode);
    }

    fn telemetry(&self, state: &Box<dyn Stepper>, sink: &mut dyn FnMut(&Signal, f64)) {
        for (s, v) in state.telemetry() {
            sink(&s, v);
        }
    }
}

/// The inner compensator's configuration and a copy of its state, and its mode.
fn inner_of(inner: &PyCompensator) -> (Inner, Box<dyn Stepper>, Mode) {
    let state = inner.inner.clone_box();
    (
        Inner {
            trigger: state.trigger(),
        },
        state,
        inner.inner.mode(),
    )
}

type TableCore = LookupTableConfig<Inner, Vec<f64>, f64>;

impl Exposed for TableCore {
    fn field_names(state: &LookupTableState<Box<dyn Stepper>, f64>) -> Vec<&'static str> {
        let mut names = state.inner.field_names();
        names.push("table_fault_kind");
        names
    }
    fn field(state: &LookupTableState<Box<dyn Stepper>, f64>, name: &str) -> Option<Num> {
        match name {
            // The table's own record: the angle and speed it reads, checked before the
            // inner loop runs.
            "table_fault_kind" => Some(Num::Text(fault_kind_name(state.fault.last_kind))),
            _ => state.inner.field(name),
        }
    }
}

/// The most orders a [`HarmonicAfc`] adapts.
pub const HARMONIC_AFC_MAX_ORDERS: usize = 16;

type HarmonicCore = HarmonicAfcConfig<Inner, f64, HARMONIC_AFC_MAX_ORDERS>;

impl Exposed for HarmonicCore {
    fn field_names(
        state: &HarmonicAfcState<Box<dyn Stepper>, f64, HARMONIC_AFC_MAX_ORDERS>,
    ) -> Vec<&'static str> {
        let mut names = state.inner.field_names();
        names.push("afc_fault_kind");
        names
    }
    fn field(
        state: &HarmonicAfcState<Box<dyn Stepper>, f64, HARMONIC_AFC_MAX_ORDERS>,
        name: &str,
    ) -> Option<Num> {
        match name {
            // The AFC's own record: its whole input, checked before the inner loop runs.
            "afc_fault_kind" => Some(Num::Text(fault_kind_name(state.fault.last_kind))),
            _ => state.inner.field(name),
        }
    }
}

/// Lookup-table anticogging, as ODrive and moteus ship it: `u = C[e] + t(x + v ℓ)`, the
/// table's entry at the measured angle added to an inner speed loop's command (after its
/// output limit). Nothing adapts: the table is a calibration's.
///
/// Parameters: `table` the N entries `t_i` (N m; the *compensating* torque, `≈ −d(x_i)`
/// for the plant `J dv/dt = u + d(x)`), entry `i` at the angle `offset + i period/N`;
/// `inner` the speed loop (a `Pi`, or any velocity compensator: a copy of it, in its
/// current state and mode, is taken); `interpolation` "truncate" (ODrive's read,
/// `table[mod(trunc(u), N)]`), "nearest" or "linear" (moteus's); `period` P (rad, 2π);
/// `offset` x_0 (rad, the encoder zero the table was calibrated at); `lead` ℓ (s, 0 as
/// firmware reads; h/2 centres the read on the held interval). Attributes: `table_value`
/// (N m) and `table_bin`, then the inner compensator's (its fault record included).
#[pyclass(extends = VelocityCompensator, module = "eccentric")]
pub struct LookupTable;

#[pymethods]
impl LookupTable {
    #[new]
    #[pyo3(signature = (*, table, inner, interpolation="truncate", period=std::f64::consts::TAU, offset=0.0, lead=0.0))]
    fn new(
        py: Python<'_>,
        table: Vec<f64>,
        inner: PyRef<'_, VelocityCompensator>,
        interpolation: &str,
        period: f64,
        offset: f64,
        lead: f64,
    ) -> PyResult<PyClassInitializer<Self>> {
        let interpolation = match interpolation {
            "truncate" => Interpolation::Truncate,
            "nearest" => Interpolation::Nearest,
            "linear" => Interpolation::Linear,
            other => {
                return Err(config_error_at(
                    py,
                    "interpolation",
                    &format!(
                        "`interpolation` must be \"truncate\", \"nearest\" or \"linear\", got {other:?}"
                    ),
                ));
            }
        };
        let table = CoreTable::new(
            table,
            LookupTableParams {
                period,
                offset,
                interpolation,
                lead,
            },
        )
        .map_err(|e| config_error(py, &e))?;
        let (config, state, mode) = inner_of(inner.as_super());
        let core: TableCore = LookupTableConfig::new(config, table);
        Ok(
            velocity(Stepped::new(core, LookupTableState::new(state), mode))
                .add_subclass(LookupTable),
        )
    }
}

/// The harmonic AFC: Guo & Bodson's adaptive feedforward cancellation per order `k` of
/// the shaft angle (`α_k = k x`, `ω_k = k v`), behind a PI speed loop:
/// `u = C[e] − Σ_k Re(ĉ_k Q(ω_k) e^{jα_k})`, `ĉ_k = a_k − j b_k` estimating the
/// disturbance's `A_k cos kx + B_k sin kx` (N m).
///
/// Parameters: `orders` (1 to 16 distinct positive integers), `inner` the speed loop, an
/// `eccentric.Pi` (a copy of it is taken; its gains and sample time are the loop model's),
/// `inertia` J of the rotor (kg m²), `gain` g (1/s; `gain × len(orders) ≤ kp/inertia`),
/// `velocity` "exact" or "difference" (how the drive measures the speed), `design`
/// "sampled" (the sampled closed loop) or "continuous", `hold` "interval_average" or
/// "plain", `gain_per_radian` (1/rad; g_eff = min(g, gain_per_radian |v|)) and
/// `amplitude_limit` (N m per order). Attributes: `a_k`, `b_k` for each order,
/// `afc_feedforward`, `afc_error`, `afc_rate`, then the PI's (its fault record included).
#[pyclass(extends = VelocityCompensator, module = "eccentric")]
pub struct HarmonicAfc;

#[pymethods]
impl HarmonicAfc {
    #[new]
    #[pyo3(signature = (*, orders, inner, inertia, gain, velocity="exact", design="sampled", hold="interval_average", gain_per_radian=f64::INFINITY, amplitude_limit=f64::INFINITY))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        orders: Vec<u32>,
        inner: PyRef<'_, VelocityCompensator>,
        inertia: f64,
        gain: f64,
        velocity: &str,
        design: &str,
        hold: &str,
        gain_per_radian: f64,
        amplitude_limit: f64,
    ) -> PyResult<PyClassInitializer<Self>> {
        let choice = |field: &str, got: &str, names: &[&str]| {
            config_error_at(
                py,
                field,
                &format!("`{field}` must be one of {names:?}, got {got:?}"),
            )
        };
        let measurement = match velocity {
            "exact" => VelocityMeasurement::Exact,
            "difference" => VelocityMeasurement::Difference,
            other => return Err(choice("velocity", other, &["exact", "difference"])),
        };
        let design = match design {
            "sampled" => Design::Sampled,
            "continuous" => Design::Continuous,
            other => return Err(choice("design", other, &["sampled", "continuous"])),
        };
        let hold = match hold {
            "interval_average" => HoldCompensation::IntervalAverage,
            "plain" => HoldCompensation::Plain,
            other => return Err(choice("hold", other, &["interval_average", "plain"])),
        };
        let base: &PyCompensator = inner.as_super();
        let Some(pi) = base.pi else {
            return Err(config_error_at(
                py,
                "inner",
                "`inner` must be an eccentric.Pi: the AFC is designed on the PI's closed loop",
            ));
        };
        let (config, state, mode) = inner_of(base);
        let core: HarmonicCore = HarmonicAfcConfig::new(
            config,
            &orders,
            HarmonicAfcParams {
                model: LoopModel::from_pi(&pi, inertia, measurement),
                design,
                hold,
                gain,
                gain_per_radian,
                amplitude_limit,
            },
        )
        .map_err(|e| config_error(py, &e))?;
        Ok(
            self::velocity(Stepped::new(core, HarmonicAfcState::new(state), mode))
                .add_subclass(HarmonicAfc),
        )
    }
}
