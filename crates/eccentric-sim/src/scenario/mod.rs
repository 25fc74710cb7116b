//! Scenario files: TOML in, a validated, typed simulation out.
//!
//! A scenario is one plant, one disturbance, one reference, one sensor and one or more
//! compensators run on identical conditions. The format is documented field by field in
//! `docs/scenarios.md`; this module is its implementation. Every value is checked here,
//! before anything runs, and a bad one is refused with the file, line, column and field
//! path (`controller[1].kv`) in a [`ScenarioError`].
//!
//! Users' files must keep working as the format grows: fields are only ever added, with
//! defaults, never renamed.

mod parse;
mod source;

pub use source::{
    Document, FieldPath, MAX_INPUT_BYTES, ScenarioError, Segment, line_column, read_input,
};

use crate::calibration::setup::{PreparedTable, TableSource};
use crate::controller::{Adapted, Controller, OpenLoop, afc_controller};
use crate::machine::MachineRotor;
use crate::metrics::streaming::{Rows, Streamed};
use crate::plant::{
    EccentricRig, FirstOrderRotor, LtiPlant, Plant, PlantKind, RigidRotor, TwoMassSpringDamper,
};
use crate::reference::Reference;
use crate::sensor::SensorConfig;
use crate::simulate::{Simulated, Simulation, base_columns, simulate_into};
use crate::trace::{ColumnSpec, Record, TimeResponse};
use eccentric::ConfigError;
use eccentric::aec::{AecConfig, AecState};
use eccentric::fault::Plausibility;
use eccentric::friction::{
    FrictionCompensated, FrictionCompensatedState, FrictionFeedforwardConfig,
};
use eccentric::harmonic_afc::{HarmonicAfcConfig, HarmonicAfcState};
use eccentric::lookup_table::{LookupTableConfig, LookupTableState};
use eccentric::pi::{PiConfig, PiState};
use eccentric::repetitive::{RepetitiveConfig, RepetitiveState};
use eccentric_design::afc::{AfcSpec, SampledAfc};
use eccentric_design::repetitive::k1::K1Design;
use eccentric_design::repetitive::k2::{K2Design, Weight};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Scenario name (used for output folders).
    pub name: String,
    /// Free text describing the scenario.
    pub description: String,
    /// The file it was read from.
    pub source: PathBuf,
    /// Timing and integration.
    pub simulation: Simulation,
    /// The plant, with its disturbance and initial state.
    pub plant: PlantSpec,
    /// The velocity reference.
    pub reference: Reference,
    /// The sensor chain.
    pub sensor: SensorConfig,
    /// The compensators, each run on its own copy of the plant.
    pub controllers: Vec<ControllerSpec>,
    /// Named time windows over which metrics are also computed.
    pub windows: Vec<Window>,
    /// Plot panels (if the scenario overrides the default ones).
    pub panels: Option<Vec<Panel>>,
}

/// A plant model with its parameters.
#[derive(Debug, Clone)]
pub enum PlantSpec {
    /// `J dv/dt = u + d(x)`.
    Rigid(RigidRotor),
    /// The AEC paper's eccentric-wheel rig with LuGre friction (Section IV-A).
    Rig(EccentricRig),
    /// A linear time-invariant plant with inputs `[u, d]` and output `y`.
    Lti {
        /// The plant in the loop.
        plant: Box<LtiPlant>,
        /// What it was built from.
        model: LtiModel,
    },
    /// `J dω/dt + D ω = B_u u + B_v v1(θ)`, `ω = x + v2(θ)` (Wu, She & Cai, eq. (20)).
    FirstOrder(FirstOrderRotor),
    /// A rigid rotor whose disturbance drifts or which takes a load step
    /// (`[disturbance] drift`, `load`).
    Machine(MachineRotor),
}

/// The model an LTI plant was built from.
#[derive(Debug, Clone, PartialEq)]
pub enum LtiModel {
    /// The two-mass-spring-damper of the AFC paper's Fig. 8.
    TwoMass(TwoMassSpringDamper),
    /// `y = G(s)[u + d]`.
    TransferFunction(eccentric_design::lti::TransferFunction),
}

impl PlantSpec {
    /// The plant as a trait object.
    pub fn plant(&self) -> &dyn Plant {
        match self {
            PlantSpec::Rigid(p) => p,
            PlantSpec::Rig(p) => p,
            PlantSpec::Lti { plant, .. } => plant.as_ref(),
            PlantSpec::FirstOrder(p) => p,
            PlantSpec::Machine(p) => p,
        }
    }
}

/// One compensator of a scenario.
#[derive(Debug, Clone)]
pub struct ControllerSpec {
    /// Its name: the trace file is `<name>.csv`.
    pub name: String,
    /// Its type and validated configuration.
    pub kind: ControllerKind,
}

/// The columns of all the controllers' traces together: what a row of every trace of a
/// scenario costs, for the trace budget (`check`'s and the run's).
pub(crate) fn trace_columns(plant: &PlantSpec, controllers: &[ControllerSpec]) -> usize {
    let base = base_columns(plant.plant().kind()).len();
    controllers
        .iter()
        .map(|c| base + c.kind.telemetry_columns().len())
        .sum()
}

/// The compensator types a scenario can name.
#[derive(Debug, Clone)]
#[allow(
    clippy::large_enum_variant,
    reason = "built once per scenario, never in a loop; the core's AEC configuration holds its precomputed flow by value (no_std, Copy)"
)]
pub enum ControllerKind {
    /// The adaptive eccentricity compensator.
    Aec {
        /// Validated configuration.
        config: AecConfig<f64>,
        /// Initial estimates.
        initial: AecState<f64>,
        /// Time from which the estimate is subtracted (s).
        compensate_after: f64,
    },
    /// The PI / P regulator.
    Pi {
        /// Validated configuration.
        config: PiConfig<f64>,
    },
    /// No compensation (`u = 0`).
    OpenLoop,
    /// A compensator with the LuGre friction feedforward `F̂(v_d)` of the AEC paper's
    /// eqs. (42)–(44) added to its command (the core's [`FrictionCompensated`]). Build it
    /// with [`ControllerKind::with_friction_feedforward`], which validates it.
    WithFrictionFeedforward {
        /// The compensator (an AEC or a PI).
        inner: Box<ControllerKind>,
        /// The feedforward's validated model and sample time.
        feedforward: FrictionFeedforwardConfig<f64>,
    },
    /// Adaptive feedforward cancellation (Guo & Bodson).
    Afc {
        /// The compensator in continuous-time terms.
        spec: AfcSpec,
        /// Sampled and validated from `spec`.
        sampled: Box<SampledAfc>,
    },
    /// The position-domain repetitive compensator, sampled by angle.
    Repetitive {
        /// Validated configuration (with the designed `K̄1`, `K2`).
        config: RepetitiveConfig<f64, Vec<f64>>,
        /// A run with no angle sample for this long (s) stops as stalled.
        stall_timeout: f64,
        /// How `K1` and `K2` were obtained.
        design: Box<RepetitiveDesign>,
    },
    /// The incumbent: a lookup table added to the PI speed loop, calibrated (or loaded)
    /// when the scenario was read.
    LookupTable {
        /// The speed loop.
        pi: PiConfig<f64>,
        /// The check of the measured speed, applied by the composition before the table
        /// is read or the PI runs (so a refused speed moves neither).
        plausibility: Plausibility<f64>,
        /// Where the table came from.
        source: Box<TableSource>,
        /// The table, its calibration time and error, its persisted file.
        prepared: Box<PreparedTable>,
    },
    /// Guo & Bodson's AFC per order of the shaft angle behind the PI speed loop.
    HarmonicAfc {
        /// Validated configuration (up to [`HARMONIC_AFC_MAX_ORDERS`] orders).
        config: Box<HarmonicAfc>,
    },
}

/// The harmonic AFC of a scenario: over the PI, up to [`HARMONIC_AFC_MAX_ORDERS`] orders.
pub type HarmonicAfc = HarmonicAfcConfig<PiConfig<f64>, f64, HARMONIC_AFC_MAX_ORDERS>;

/// The most orders a scenario's harmonic AFC adapts.
pub const HARMONIC_AFC_MAX_ORDERS: usize = 16;

/// What a compensator costs to set up and to hold, for `metrics.json` and the suite.
#[derive(Debug, Clone, PartialEq)]
pub struct Cost {
    /// Simulated time of its calibration (s), if it has one.
    pub calibration_time: Option<f64>,
    /// The table's RMS error against the true disturbance (N m), if it has a table.
    pub table_rms_error: Option<f64>,
    /// That error over the disturbance's RMS.
    pub table_relative_error: Option<f64>,
    /// Bytes a drive holds for it in `f32`: configuration, state and table storage.
    pub memory_bytes: usize,
}

/// The designs behind a repetitive compensator's `K1` and `K2`, when the scenario asked
/// for them rather than giving coefficients.
#[derive(Debug, Clone, PartialEq)]
pub struct RepetitiveDesign {
    /// The least-squares `K1` design, if designed.
    pub k1: Option<K1Design>,
    /// The SOCP `K2` design, if designed (coefficients below 1e-8 are then set to 0).
    pub k2: Option<K2Design>,
    /// The weight `W̃` of the `K2` design.
    pub weight: Option<Weight>,
}

/// The lookup table over its PI with the speed check `plausibility`. The PI is sampled in
/// time, so the one check the composition refuses (a rate bound over an angle-triggered
/// inner) cannot apply.
fn table_config(
    pi: &PiConfig<f64>,
    plausibility: &Plausibility<f64>,
    table: &eccentric::lookup_table::LookupTable<Vec<f64>, f64>,
) -> LookupTableConfig<PiConfig<f64>, Vec<f64>, f64> {
    LookupTableConfig::new(*pi, table.clone())
        .with_plausibility(*plausibility)
        .expect("a PI sampled in time takes any validated check")
}

impl ControllerKind {
    /// The same compensator with the plausibility check `check` on the measurement it
    /// reads (issue 11, [`eccentric::fault`]): the speed for the AEC, the PI and the
    /// repetitive compensator, the measured output `y` for the AFC; for a compensator
    /// with the friction feedforward, the compensator it adds to (the feedforward reads
    /// only the reference, whose finiteness it always checks); for the lookup table, its
    /// speed loop's PI (the table's own angle and speed stay checked for finiteness); for
    /// the harmonic AFC, the composition, which refuses a sample before its PI sees it.
    /// `None` for the open loop, which reads nothing.
    pub fn with_plausibility(mut self, check: Plausibility<f64>) -> Option<Self> {
        match &mut self {
            ControllerKind::Aec { config, .. } => *config = config.with_plausibility(check),
            ControllerKind::Pi { config } => *config = config.with_plausibility(check),
            ControllerKind::OpenLoop => return None,
            ControllerKind::WithFrictionFeedforward { inner, .. } => {
                let taken = core::mem::replace(inner.as_mut(), ControllerKind::OpenLoop);
                **inner = taken.with_plausibility(check)?;
            }
            ControllerKind::Afc { sampled, .. } => {
                sampled.config = sampled.config.with_plausibility(check);
            }
            ControllerKind::Repetitive { config, .. } => {
                *config = config.clone().with_plausibility(check);
            }
            ControllerKind::LookupTable { plausibility, .. } => *plausibility = check,
            ControllerKind::HarmonicAfc { config } => {
                **config = config.with_plausibility(check);
            }
        }
        Some(self)
    }

    /// A fresh compensator in its initial state: the core configuration in the generic
    /// [`Adapted`] (the AEC switched from predictor to compensator at
    /// `compensate_after`, the repetitive compensator with its `stall_timeout`).
    pub fn build(&self) -> Box<dyn Controller> {
        match self {
            ControllerKind::Aec {
                config,
                initial,
                compensate_after,
            } => Box::new(Adapted::new(*config, *initial).compensating_after(*compensate_after)),
            ControllerKind::Pi { config } => Box::new(Adapted::new(*config, PiState::default())),
            ControllerKind::OpenLoop => Box::new(OpenLoop),
            ControllerKind::WithFrictionFeedforward { inner, feedforward } => {
                // Validated by `with_friction_feedforward` (the only documented way to
                // build this variant) with the same core constructor.
                const CHECKED: &str =
                    "a friction feedforward validated by `with_friction_feedforward`";
                match &**inner {
                    ControllerKind::Aec {
                        config,
                        initial,
                        compensate_after,
                    } => Box::new(
                        Adapted::new(
                            FrictionCompensated::new(*config, *feedforward).expect(CHECKED),
                            FrictionCompensatedState::new(*initial),
                        )
                        .compensating_after(*compensate_after),
                    ),
                    ControllerKind::Pi { config } => Box::new(Adapted::new(
                        FrictionCompensated::new(*config, *feedforward).expect(CHECKED),
                        FrictionCompensatedState::new(PiState::default()),
                    )),
                    _ => unreachable!("{CHECKED}: only around an AEC or a PI"),
                }
            }
            ControllerKind::Afc { sampled, .. } => afc_controller(sampled),
            ControllerKind::Repetitive {
                config,
                stall_timeout,
                ..
            } => {
                let buffer = vec![0.0; config.state_len()];
                let state = RepetitiveState::new(config, buffer)
                    .expect("a buffer of `state_len()` slots is the length the state needs");
                Box::new(Adapted::new(config.clone(), state).with_stall_timeout(*stall_timeout))
            }
            ControllerKind::LookupTable {
                pi,
                plausibility,
                prepared,
                ..
            } => Box::new(Adapted::new(
                table_config(pi, plausibility, &prepared.table),
                LookupTableState::new(PiState::default()),
            )),
            ControllerKind::HarmonicAfc { config } => Box::new(Adapted::new(
                **config,
                HarmonicAfcState::new(PiState::default()),
            )),
        }
    }

    /// Its set-up and memory cost. Memory is what a drive holds in `f32`: the core's
    /// configuration and state types at `f32` (`size_of`), plus a table's storage as the
    /// firmware keeps it; a harmonic AFC is counted with exactly its orders (the size at
    /// one and two orders gives the size per order). The AEC and the PI are counted as
    /// `f32` configurations too; the AFC and the repetitive compensator, whose sizes
    /// depend on their designs, at `f64` as the laboratory holds them.
    pub fn cost(&self) -> Cost {
        use std::mem::size_of;
        type Pi32 = PiConfig<f32>;
        type PiState32 = PiState<f32>;
        let pi = size_of::<Pi32>() + size_of::<PiState32>();
        let none = |memory_bytes| Cost {
            calibration_time: None,
            table_rms_error: None,
            table_relative_error: None,
            memory_bytes,
        };
        match self {
            ControllerKind::LookupTable { prepared, .. } => Cost {
                calibration_time: prepared.calibration_time,
                table_rms_error: Some(prepared.error.rms),
                table_relative_error: Some(prepared.error.relative),
                memory_bytes: size_of::<LookupTableConfig<Pi32, [f32; 0], f32>>()
                    + size_of::<LookupTableState<PiState32, f32>>()
                    + prepared.table_bytes,
            },
            ControllerKind::HarmonicAfc { config } => {
                let one = size_of::<HarmonicAfcConfig<Pi32, f32, 1>>()
                    + size_of::<HarmonicAfcState<PiState32, f32, 1>>();
                let two = size_of::<HarmonicAfcConfig<Pi32, f32, 2>>()
                    + size_of::<HarmonicAfcState<PiState32, f32, 2>>();
                none(one + (config.orders().len() - 1) * (two - one))
            }
            ControllerKind::Pi { .. } => none(pi),
            ControllerKind::OpenLoop => none(0),
            ControllerKind::Aec { .. } => {
                none(size_of::<AecConfig<f32>>() + size_of::<AecState<f32>>())
            }
            ControllerKind::WithFrictionFeedforward { inner, .. } => {
                none(inner.cost().memory_bytes + size_of::<FrictionFeedforwardConfig<f32>>())
            }
            ControllerKind::Afc { sampled, .. } => none(size_of_val(&**sampled)),
            ControllerKind::Repetitive { config, .. } => {
                none(size_of_val(config) + config.state_len() * size_of::<f64>())
            }
        }
    }

    /// `inner` with the friction feedforward added, validated by the core's
    /// [`FrictionCompensated::new`] (the feedforward must be sampled at the compensator's
    /// period, else an error on `sample_time`); only the AEC and the PI take one (else an
    /// error on `friction_feedforward`).
    pub fn with_friction_feedforward(
        inner: ControllerKind,
        feedforward: FrictionFeedforwardConfig<f64>,
    ) -> Result<Self, ConfigError> {
        fn check<C: eccentric::Compensator<f64, Input = eccentric::VelocityInput<f64>>>(
            inner: C,
            feedforward: FrictionFeedforwardConfig<f64>,
        ) -> Result<(), ConfigError> {
            FrictionCompensated::new(inner, feedforward).map(|_| ())
        }
        match &inner {
            ControllerKind::Aec { config, .. } => check(*config, feedforward)?,
            ControllerKind::Pi { config } => check(*config, feedforward)?,
            _ => {
                return Err(ConfigError::OutOfRange {
                    field: "friction_feedforward",
                    reason: "only the AEC and the PI take a friction feedforward",
                });
            }
        }
        Ok(ControllerKind::WithFrictionFeedforward {
            inner: Box::new(inner),
            feedforward,
        })
    }

    /// The compensator itself, without a feedforward wrapped around it.
    pub fn base(&self) -> &ControllerKind {
        match self {
            ControllerKind::WithFrictionFeedforward { inner, .. } => inner.base(),
            other => other,
        }
    }

    /// The telemetry columns this compensator writes: its core telemetry declarations.
    pub fn telemetry_columns(&self) -> Vec<ColumnSpec> {
        self.build().telemetry_columns().to_vec()
    }
}

/// A named time window for metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// Its name (a key in `metrics.json`).
    pub name: String,
    /// Start (s).
    pub start: f64,
    /// End (s).
    pub end: f64,
}

/// One plot panel: a set of columns drawn against time on one axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// Trace columns to draw.
    pub columns: Vec<String>,
}

/// The run of one compensator: its trace, or what another [`Record`] kept of it.
#[derive(Debug, Clone)]
pub struct Run<R = TimeResponse> {
    /// The compensator's name.
    pub controller: String,
    /// The trace and how the run ended.
    pub result: Simulated<R>,
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        let text = source::read_input(path, source::MAX_INPUT_BYTES).map_err(|message| {
            ScenarioError::Io {
                file: path.to_owned(),
                message,
            }
        })?;
        Self::from_toml(&text, path)
    }

    /// Validates a scenario given as TOML text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &Path) -> Result<Self, ScenarioError> {
        let doc = Document::parse(origin, text)?;
        parse::scenario(&doc, origin)
    }

    /// The columns each compensator's trace will have.
    pub fn columns(&self, controller: &ControllerSpec) -> Vec<ColumnSpec> {
        let mut c = base_columns(self.plant.plant().kind()).to_vec();
        c.extend(controller.kind.telemetry_columns());
        c
    }

    /// Whether the plant is a velocity or output-regulation plant.
    pub fn plant_kind(&self) -> PlantKind {
        self.plant.plant().kind()
    }

    /// Runs every compensator on its own copy of the plant, sensor and reference, in
    /// parallel. The result is the same, bit for bit, as running them one after another.
    pub fn run(&self) -> Vec<Run> {
        self.run_with(TimeResponse::default)
    }

    /// [`Scenario::run`], each compensator's rows handed to a record of its own made by
    /// `record` (a trace, [`Scenario::streamed`] metrics, or both).
    pub fn run_with<R: Record + Send>(&self, record: impl Fn() -> R + Sync) -> Vec<Run<R>> {
        self.controllers
            .par_iter()
            .map(|c| Run {
                controller: c.name.clone(),
                result: self.run_one_into(c, record()),
            })
            .collect()
    }

    /// Runs one compensator.
    pub fn run_one(&self, controller: &ControllerSpec) -> Simulated {
        self.run_one_into(controller, TimeResponse::default())
    }

    /// Runs one compensator into `record`, which stops the run once it holds
    /// [`Scenario::trace_row_limit`] rows (an angle-triggered run's rows are not known
    /// before it runs; a time-triggered one's were checked when the scenario was read).
    pub fn run_one_into<R: Record>(&self, controller: &ControllerSpec, record: R) -> Simulated<R> {
        let mut k = controller.kind.build();
        let run = simulate_into(
            self.plant.plant(),
            &self.reference,
            self.sensor,
            k.as_mut(),
            &self.simulation,
            crate::trace::Budgeted::new(record, self.trace_row_limit()),
        );
        Simulated {
            trace: run.trace.into_inner(),
            stop: run.stop,
        }
    }

    /// The most rows each controller's trace may keep: the scenario's traces are held at
    /// once (its compensators run in parallel), so every row of every controller counts
    /// against the 2 GiB of `parse::MAX_TRACE_BYTES`, as `check` counts a time-triggered
    /// run's.
    pub fn trace_row_limit(&self) -> usize {
        let columns = trace_columns(&self.plant, &self.controllers);
        (parse::MAX_TRACE_BYTES / (8.0 * columns.max(1) as f64)) as usize
    }

    /// Accumulators of the metrics over the whole run and each of the scenario's windows,
    /// in order, for a run that keeps no trace (see [`crate::metrics::streaming`]).
    pub fn streamed(&self, rows: Rows) -> Streamed {
        Streamed::new(self.windows.iter().map(|w| (w.start, w.end)), rows)
    }

    /// The compensator called `name`.
    pub fn controller(&self, name: &str) -> Option<&ControllerSpec> {
        self.controllers.iter().find(|c| c.name == name)
    }
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_afc;
