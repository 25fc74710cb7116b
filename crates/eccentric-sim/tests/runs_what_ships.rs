//! The laboratory runs what ships: every scenario's traces, produced through the one
//! generic adapter (`controller::Adapted` over `eccentric::Compensator`), are bit for bit
//! those of a second, hand-written loop that calls the core's configurations directly,
//! composes them by hand (the friction feedforward added to the command, the AFC's
//! prefilter stepped on its output) and writes the telemetry from the state fields in
//! the order and under the column names, units and labels the laboratory has always
//! written. So the trace files of every scenario keep their header and their bytes.

use eccentric::aec::{AecConfig, AecState};
use eccentric::afc::{AfcConfig, AfcState, LtvConfig, LtvState};
use eccentric::filter::StateSpaceFilter;
use eccentric::friction::{FrictionFeedforwardConfig, FrictionFeedforwardState};
use eccentric::harmonic_afc::HarmonicAfcState;
use eccentric::lookup_table::{LookupTableConfig, LookupTableState};
use eccentric::pi::{PiConfig, PiState};
use eccentric::repetitive::{RepetitiveConfig, RepetitiveState};
use eccentric::{AfcInput, Compensator, FaultKind, FaultState, Mode, VelocityInput};
use eccentric_design::afc::{AFC_MAX_ORDER, AfcForm};
use eccentric_sim::controller::{Controller, Sample, Trigger};
use eccentric_sim::scenario::{ControllerKind, HarmonicAfc, Scenario};
use eccentric_sim::simulate::{Simulated, simulate};
use eccentric_sim::trace::{ColumnSpec, TimeResponse};
use std::path::Path;

// The fault record every compensator reports (issue 11), spelled out here rather than
// read from the core, so that a change of the core's columns is caught.
const FAULT: ColumnSpec = ColumnSpec::new("fault", "-", "last sample refused (1) or accepted (0)");
const FAULTS: ColumnSpec = ColumnSpec::new("faults", "-", "samples refused so far");
const AEC_COLUMNS: &[ColumnSpec] = &[
    ColumnSpec::new("disturbance_estimate", "N m", "estimate ẑ1"),
    ColumnSpec::new("theta_hat", "-", "estimate θ̂ of ω²"),
    ColumnSpec::new("z2_hat", "N m", "estimate ẑ2"),
    ColumnSpec::new("v_hat", "rad/s", "estimate v̂"),
    ColumnSpec::new("s", "-", "mode s"),
    FAULT,
    FAULTS,
];
const PI_COLUMNS: &[ColumnSpec] = &[
    ColumnSpec::new("integral", "N m", "integral term"),
    ColumnSpec::new("saturated", "-", "output clamped"),
    FAULT,
    FAULTS,
];
const FRICTION_COLUMN: ColumnSpec =
    ColumnSpec::new("friction_feedforward", "N m", "friction feedforward F̂");
const AFC_COLUMNS: &[ColumnSpec] = &[
    ColumnSpec::new("theta_c", "-", "θ_c"),
    ColumnSpec::new("theta_s", "-", "θ_s"),
    ColumnSpec::new("adaptation_error", "-", "error adapted on (e_a or y)"),
    ColumnSpec::new("wf_c", "-", "filtered regressor w_F,c"),
    ColumnSpec::new("wf_s", "-", "filtered regressor w_F,s"),
    ColumnSpec::new("estimate", "-", "P̂[ū]"),
    ColumnSpec::new("u_bar", "-", "law output ū"),
    ColumnSpec::new("omega_d", "rad/s", "disturbance frequency ω_d"),
    FAULT,
    FAULTS,
];
const AFC_LTV_COLUMNS: &[ColumnSpec] = &[
    ColumnSpec::new("theta_c", "-", "θ_c = (Rᵀx_c)_1"),
    ColumnSpec::new("theta_s", "-", "θ_s = (Rᵀx_c)_2"),
    ColumnSpec::new("adaptation_error", "-", "error adapted on (e_a or y)"),
    ColumnSpec::new("x_c1", "-", "LTV state x_c,1"),
    ColumnSpec::new("x_c2", "-", "LTV state x_c,2"),
    ColumnSpec::new("b_1", "-", "B = R w_F, 1"),
    ColumnSpec::new("b_2", "-", "B = R w_F, 2"),
    ColumnSpec::new("u_bar", "-", "law output ū"),
    ColumnSpec::new("omega_d", "rad/s", "disturbance frequency ω_d"),
    FAULT,
    FAULTS,
];
const REPETITIVE_COLUMNS: &[ColumnSpec] = &[
    ColumnSpec::new("u_tilde", "rad/s", "outer-loop command ũ"),
    ColumnSpec::new("memory", "rad/s", "repetitive memory m"),
    ColumnSpec::new("d_hat", "rad/s", "prediction error d̂ = ω − ũ(prev)"),
    ColumnSpec::new("interval", "s", "predicted interval τ"),
    ColumnSpec::new("phi", "-", "factor e^(Aτ)"),
    ColumnSpec::new("guarded", "-", "A3 guard active"),
    FAULT,
    FAULTS,
];

const TABLE_COLUMNS: &[ColumnSpec] = &[
    ColumnSpec::new(
        "table_value",
        "N m",
        "table value t(x) added to the command",
    ),
    ColumnSpec::new("table_bin", "-", "table entry read"),
    ColumnSpec::new(
        "table_fault",
        "-",
        "last sample refused (1) or accepted (0)",
    ),
    ColumnSpec::new("table_faults", "-", "samples refused so far"),
];
const HARMONIC_AFC_COLUMNS: &[ColumnSpec] = &[
    ColumnSpec::new("afc_feedforward", "N m", "AFC feedforward"),
    ColumnSpec::new("afc_error", "rad/s", "error y adapted on"),
    ColumnSpec::new("afc_rate", "1/s", "adaptation rate g_eff"),
    ColumnSpec::new("afc_fault", "-", "last sample refused (1) or accepted (0)"),
    ColumnSpec::new("afc_faults", "-", "samples refused so far"),
];

/// A command prefilter: the filter, its state, and its own record of refused commands
/// (a non-finite command is held, as issue 11 asks).
type Filter = (
    StateSpaceFilter<f64, AFC_MAX_ORDER>,
    [f64; AFC_MAX_ORDER],
    FaultState<f64>,
    f64,
);
type Feedforward = (
    FrictionFeedforwardConfig<f64>,
    FrictionFeedforwardState<f64>,
);

/// The core called directly, one arm per compensator.
enum Direct {
    Aec {
        config: AecConfig<f64>,
        state: AecState<f64>,
        compensate_after: f64,
        feedforward: Option<Feedforward>,
    },
    Pi {
        config: PiConfig<f64>,
        state: PiState<f64>,
        feedforward: Option<Feedforward>,
    },
    OpenLoop,
    Afc {
        config: AfcConfig<f64, AFC_MAX_ORDER>,
        state: AfcState<f64, AFC_MAX_ORDER>,
        prefilter: Option<Filter>,
        u_bar: f64,
        omega: f64,
    },
    AfcLtv {
        config: LtvConfig<f64, AFC_MAX_ORDER>,
        state: LtvState<f64, AFC_MAX_ORDER>,
        prefilter: Option<Filter>,
        u_bar: f64,
        omega: f64,
    },
    Repetitive {
        config: RepetitiveConfig<f64, Vec<f64>>,
        state: RepetitiveState<f64, Vec<f64>>,
        stall_timeout: f64,
    },
    /// The incumbent: the PI with the table's value added (the composition ships in the
    /// core, so it is called, not re-composed; its columns are spelled out).
    Table {
        config: Box<LookupTableConfig<PiConfig<f64>, Vec<f64>, f64>>,
        state: LookupTableState<PiState<f64>, f64>,
    },
    HarmonicAfc {
        config: Box<HarmonicAfc>,
        state: Box<
            HarmonicAfcState<
                PiState<f64>,
                f64,
                { eccentric_sim::scenario::HARMONIC_AFC_MAX_ORDERS },
            >,
        >,
    },
}

/// The hand-composed compensator and its columns.
struct Oracle {
    direct: Direct,
    columns: Vec<ColumnSpec>,
}

fn with_feedforward(columns: &[ColumnSpec], ff: &Option<Feedforward>) -> Vec<ColumnSpec> {
    let mut c = columns.to_vec();
    if ff.is_some() {
        c.push(FRICTION_COLUMN);
        c.push(ColumnSpec::new(
            "feedforward_fault",
            "-",
            "last sample refused (1) or accepted (0)",
        ));
        c.push(ColumnSpec::new(
            "feedforward_faults",
            "-",
            "samples refused so far",
        ));
    }
    c
}

impl Oracle {
    fn new(kind: &ControllerKind) -> Self {
        Self::with(kind, None)
    }

    fn with(kind: &ControllerKind, feedforward: Option<Feedforward>) -> Self {
        let (direct, columns) = match kind {
            ControllerKind::Aec {
                config,
                initial,
                compensate_after,
            } => {
                let columns = with_feedforward(AEC_COLUMNS, &feedforward);
                let direct = Direct::Aec {
                    config: *config,
                    state: *initial,
                    compensate_after: *compensate_after,
                    feedforward,
                };
                (direct, columns)
            }
            ControllerKind::Pi { config } => {
                let columns = with_feedforward(PI_COLUMNS, &feedforward);
                let direct = Direct::Pi {
                    config: *config,
                    state: PiState::default(),
                    feedforward,
                };
                (direct, columns)
            }
            ControllerKind::WithFrictionFeedforward { inner, feedforward } => {
                return Self::with(inner, Some((*feedforward, FrictionFeedforwardState::new())));
            }
            ControllerKind::OpenLoop => (Direct::OpenLoop, Vec::new()),
            ControllerKind::LookupTable {
                pi,
                plausibility,
                prepared,
                ..
            } => (
                Direct::Table {
                    config: Box::new(
                        LookupTableConfig::new(*pi, prepared.table.clone())
                            .with_plausibility(*plausibility)
                            .unwrap(),
                    ),
                    state: LookupTableState::new(PiState::default()),
                },
                [TABLE_COLUMNS, PI_COLUMNS].concat(),
            ),
            ControllerKind::HarmonicAfc { config } => {
                // a_k, b_k of each order, in the configuration's order, then the rest.
                let mut columns = Vec::new();
                for &k in config.orders() {
                    let (a, b) = (format!("a_{k}"), format!("b_{k}"));
                    columns.push(ColumnSpec {
                        name: a.into(),
                        unit: "N m",
                        label: "cosine coefficient a_k",
                    });
                    columns.push(ColumnSpec {
                        name: b.into(),
                        unit: "N m",
                        label: "sine coefficient b_k",
                    });
                }
                columns.extend_from_slice(HARMONIC_AFC_COLUMNS);
                columns.extend_from_slice(PI_COLUMNS);
                let direct = Direct::HarmonicAfc {
                    config: config.clone(),
                    state: Box::new(HarmonicAfcState::new(PiState::default())),
                };
                (direct, columns)
            }
            ControllerKind::Afc { sampled, .. } => {
                let prefilter = sampled
                    .prefilter
                    .map(|f| (f, [0.0; AFC_MAX_ORDER], FaultState::new(), 0.0));
                let with_prefilter = |columns: &[ColumnSpec]| {
                    let mut c = columns.to_vec();
                    if sampled.prefilter.is_some() {
                        c.push(ColumnSpec::new(
                            "prefilter_fault",
                            "-",
                            "last sample refused (1) or accepted (0)",
                        ));
                        c.push(ColumnSpec::new(
                            "prefilter_faults",
                            "-",
                            "samples refused so far",
                        ));
                    }
                    c
                };
                match sampled.form {
                    AfcForm::Adaptive => (
                        Direct::Afc {
                            config: sampled.config,
                            state: AfcState::new(sampled.theta0),
                            prefilter,
                            u_bar: 0.0,
                            omega: 0.0,
                        },
                        with_prefilter(AFC_COLUMNS),
                    ),
                    AfcForm::Ltv => (
                        Direct::AfcLtv {
                            config: LtvConfig::new(sampled.config),
                            state: LtvState::new(sampled.theta0),
                            prefilter,
                            u_bar: 0.0,
                            omega: 0.0,
                        },
                        with_prefilter(AFC_LTV_COLUMNS),
                    ),
                }
            }
            ControllerKind::Repetitive {
                config,
                stall_timeout,
                ..
            } => {
                let state = RepetitiveState::new(config, vec![0.0; config.state_len()]).unwrap();
                let direct = Direct::Repetitive {
                    config: config.clone(),
                    state,
                    stall_timeout: *stall_timeout,
                };
                (direct, REPETITIVE_COLUMNS.to_vec())
            }
        };
        Self { direct, columns }
    }
}

fn filtered(prefilter: &mut Option<Filter>, u_bar: f64) -> f64 {
    match prefilter {
        None => u_bar,
        Some((f, x, fault, last)) => {
            if !u_bar.is_finite() {
                fault.reject(FaultKind::NotFinite, 0.0);
                return *last;
            }
            *last = f.step(x, u_bar);
            fault.accept(u_bar);
            *last
        }
    }
}

fn prefilter_faults(prefilter: &Option<Filter>) -> Vec<f64> {
    prefilter
        .iter()
        .flat_map(|(_, _, fault, _)| [fault.flag(), fault.count_value()])
        .collect()
}

fn plus_feedforward(
    u: f64,
    feedforward: &mut Option<Feedforward>,
    input: VelocityInput<f64>,
) -> f64 {
    match feedforward {
        None => u,
        Some((c, s)) => u + c.update(s, input),
    }
}

impl Controller for Oracle {
    fn update(&mut self, sample: &Sample) -> f64 {
        let velocity = VelocityInput::new(sample.setpoint, sample.measurement);
        let afc = AfcInput::new(sample.output, sample.phase, sample.phase_rate);
        match &mut self.direct {
            Direct::Aec {
                config,
                state,
                compensate_after,
                feedforward,
            } => {
                state.mode = if sample.t >= *compensate_after {
                    Mode::Compensator
                } else {
                    Mode::Predictor
                };
                let u = config.update(state, velocity);
                plus_feedforward(u, feedforward, velocity)
            }
            Direct::Pi {
                config,
                state,
                feedforward,
            } => {
                let u = config.update(state, velocity);
                plus_feedforward(u, feedforward, velocity)
            }
            Direct::OpenLoop => 0.0,
            Direct::Afc {
                config,
                state,
                prefilter,
                u_bar,
                omega,
            } => {
                *omega = sample.phase_rate;
                *u_bar = config.update(state, afc);
                filtered(prefilter, *u_bar)
            }
            Direct::AfcLtv {
                config,
                state,
                prefilter,
                u_bar,
                omega,
            } => {
                *omega = sample.phase_rate;
                *u_bar = config.update(state, afc);
                filtered(prefilter, *u_bar)
            }
            Direct::Repetitive { config, state, .. } => config.update(state, velocity),
            Direct::Table { config, state } => config.update(state, velocity),
            Direct::HarmonicAfc { config, state } => config.update(state, velocity),
        }
    }

    fn trigger(&self) -> Trigger {
        match &self.direct {
            Direct::Repetitive {
                config,
                stall_timeout,
                ..
            } => Trigger::Angle {
                angle: config.params().sample_angle,
                stall_timeout: *stall_timeout,
            },
            _ => Trigger::Time,
        }
    }

    fn telemetry_columns(&self) -> &[ColumnSpec] {
        &self.columns
    }

    fn telemetry(&self, out: &mut [f64]) {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        let faults = |f: &eccentric::FaultState<f64>| [f.flag(), f.count_value()];
        let force = |ff: &Option<Feedforward>| {
            ff.as_ref()
                .map(|(_, s)| [s.force, s.fault.flag(), s.fault.count_value()])
                .into_iter()
                .flatten()
        };
        let mut values: Vec<f64> = match &self.direct {
            Direct::Aec {
                state, feedforward, ..
            } => {
                let s = state;
                let mut v = vec![s.z1_hat, s.theta_hat, s.z2_hat, s.v_hat, s.mode.s()];
                v.extend(faults(&s.fault));
                v.extend(force(feedforward));
                v
            }
            Direct::Pi {
                state, feedforward, ..
            } => {
                let mut v = vec![state.integral, flag(state.saturated)];
                v.extend(faults(&state.fault));
                v.extend(force(feedforward));
                v
            }
            Direct::OpenLoop => vec![],
            Direct::Afc {
                state,
                u_bar,
                omega,
                prefilter,
                ..
            } => {
                let s = state;
                let mut v = vec![
                    s.theta[0],
                    s.theta[1],
                    s.error,
                    s.filtered_regressor[0],
                    s.filtered_regressor[1],
                    s.estimate,
                    *u_bar,
                    *omega,
                    s.fault.flag(),
                    s.fault.count_value(),
                ];
                v.extend(prefilter_faults(prefilter));
                v
            }
            Direct::AfcLtv {
                state,
                u_bar,
                omega,
                prefilter,
                ..
            } => {
                let (s, th) = (state, state.theta());
                let mut v = vec![
                    th[0],
                    th[1],
                    s.error,
                    s.x_c[0],
                    s.x_c[1],
                    s.b[0],
                    s.b[1],
                    *u_bar,
                    *omega,
                    s.fault.flag(),
                    s.fault.count_value(),
                ];
                v.extend(prefilter_faults(prefilter));
                v
            }
            Direct::Repetitive { state, .. } => {
                let s = state;
                vec![
                    s.u_tilde,
                    s.memory,
                    s.d_hat,
                    s.interval,
                    s.phi,
                    flag(s.guarded),
                    s.fault.flag(),
                    s.fault.count_value(),
                ]
            }
            Direct::Table { state, .. } => {
                let mut v = vec![state.table_value, state.bin as f64];
                v.extend(faults(&state.fault));
                v.extend([state.inner.integral, flag(state.inner.saturated)]);
                v.extend(faults(&state.inner.fault));
                v
            }
            Direct::HarmonicAfc { config, state } => {
                let mut v: Vec<f64> = state.coefficients[..config.orders().len()]
                    .iter()
                    .flatten()
                    .copied()
                    .collect();
                v.extend([state.feedforward, state.error, state.rate]);
                v.extend(faults(&state.fault));
                v.extend([state.inner.integral, flag(state.inner.saturated)]);
                v.extend(faults(&state.inner.fault));
                v
            }
        };
        values.truncate(out.len());
        out.copy_from_slice(&values);
    }
}

fn csv(trace: &TimeResponse) -> Vec<u8> {
    let mut out = Vec::new();
    trace.write_csv(&mut out).unwrap();
    out
}

fn scenario(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name);
    Scenario::from_file(&path).unwrap()
}

/// The brief's example: the AEC paper's simulation, through the adapter over `AecConfig`.
#[test]
fn the_aec_simulation_is_the_core_called_directly() {
    let s = scenario("aec-simulation.toml");
    let c = &s.controllers[0];
    let ours = s.run_one(c);
    let direct = assert_is_the_core(&s, c, &ours);
    assert!(ours.stop.is_none());
    assert_eq!(ours.trace.len(), 10_001);
    assert_eq!(ours, direct, "bit for bit");
    // The switch at compensate_after = 5 s went through set_mode: s = 0, then 1.
    let mode = ours.trace.column("s").unwrap();
    assert_eq!((mode[4999], mode[5000]), (0.0, 1.0));
}

/// The scenario files of `scenarios/<folder>`, sorted; at least `least` of them.
fn scenario_files(folder: &str, least: usize) -> Vec<std::path::PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(folder);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= least, "{files:?}");
    files
}

/// `ours` is the run of `c`'s core compensators called directly, by the oracle: the same
/// header (names, units, labels), the same CSV bytes and the same stop. Returns the
/// oracle's run.
fn assert_is_the_core(
    s: &Scenario,
    c: &eccentric_sim::scenario::ControllerSpec,
    ours: &Simulated,
) -> Simulated {
    let mut oracle = Oracle::new(&c.kind);
    let direct = simulate(
        s.plant.plant(),
        &s.reference,
        s.sensor,
        &mut oracle,
        &s.simulation,
    );
    let what = format!("{} / {}", s.name, c.name);
    assert_eq!(ours.trace.specs(), direct.trace.specs(), "{what}");
    assert_eq!(ours.stop, direct.stop, "{what}");
    assert!(
        csv(&ours.trace) == csv(&direct.trace),
        "{what}: CSV differs"
    );
    direct
}

/// Every scenario shipped, every compensator: the same header (names, units, labels) and
/// the same CSV bytes, and the same stop.
#[test]
fn every_scenario_trace_is_the_core_called_directly() {
    let mut runs = 0;
    for file in scenario_files("", 16) {
        let s = Scenario::from_file(&file).unwrap();
        for (c, ours) in s.controllers.iter().zip(s.run()) {
            assert_is_the_core(&s, c, &ours.result);
            runs += 1;
        }
    }
    assert!(runs >= 40, "{runs} runs");
}

/// The suite's scenarios (scenarios/suite/): the incumbent's lookup table, each
/// calibration, and the harmonic AFC, through the adapter, are the core called directly.
/// Only those controllers: the others are the paper scenarios' kinds, checked above.
#[test]
fn every_suite_table_and_harmonic_afc_is_the_core_called_directly() {
    let (mut tables, mut afcs) = (0, 0);
    for file in scenario_files("suite", 14) {
        let s = Scenario::from_file(&file).unwrap();
        for c in &s.controllers {
            match c.kind {
                ControllerKind::LookupTable { .. } => tables += 1,
                ControllerKind::HarmonicAfc { .. } => afcs += 1,
                _ => continue,
            }
            assert_is_the_core(&s, c, &s.run_one(c));
        }
    }
    assert!(
        tables >= 40 && afcs >= 14,
        "{tables} tables, {afcs} harmonic AFCs"
    );
}
