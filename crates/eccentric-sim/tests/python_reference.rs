//! The Rust closed loops the Python package's `LookupTable` and `HarmonicAfc` are checked
//! against (`python/tests/test_compensators.py`): the simulator's sampled-data loop of a
//! rigid rotor with a two-order cogging torque, a PI speed loop, and the core's table or
//! harmonic AFC around it, each through the simulator's one adapter ([`Adapted`]), with one
//! corrupted sample (a NaN reference velocity) to exercise the fault record. (Not a NaN
//! measurement: the table and the harmonic AFC read the measured angle and velocity
//! themselves, outside the PI's check, and pass a NaN on to the command.)
//!
//! With `ECCENTRIC_PYTHON_REFERENCE=DIR` the traces are written to `DIR/<name>.csv`
//! (the simulator's CSV: the inputs the compensator saw, its commands and telemetry),
//! which the pytest replays through the Python classes, bit for bit. Without it, the
//! loops are checked here against what they must do (the table and the AFC both reduce
//! the PI's ripple; the bad sample is refused once and the loop goes on).

use eccentric::harmonic_afc::{
    Design, HarmonicAfcConfig, HarmonicAfcParams, HarmonicAfcState, HoldCompensation, LoopModel,
    VelocityMeasurement,
};
use eccentric::lookup_table::{
    Interpolation, LookupTable, LookupTableConfig, LookupTableParams, LookupTableState,
};
use eccentric::pi::{PiConfig, PiParams, PiState};
use eccentric::{Compensator, VelocityInput};
use eccentric_sim::controller::{Adapted, Controller, Sample};
use eccentric_sim::disturbance::{Disturbance, HarmonicSeries};
use eccentric_sim::metrics::rms;
use eccentric_sim::ode::Integrator;
use eccentric_sim::plant::RigidRotor;
use eccentric_sim::reference::Reference;
use eccentric_sim::sensor::SensorConfig;
use eccentric_sim::simulate::{Simulation, simulate};
use eccentric_sim::trace::{ColumnSpec, TimeResponse};
use std::f64::consts::TAU;

/// The loop's constants; the pytest repeats them (and checks them against the trace).
const J: f64 = 0.0022;
const H: f64 = 1e-3;
const SPEED: f64 = 10.0;
const DURATION: f64 = 1.5;
/// `(order, A_k, Φ_k)` of `d = Σ A_k cos(k x + Φ_k)` (N m, rad).
const COGGING: [(u32, f64, f64); 2] = [(12, 0.02, 0.3), (18, 0.01, -1.1)];
/// Entries of the table (`−d` at the entries' angles, read linearly as moteus does).
const ENTRIES: usize = 256;
/// The sample whose reference velocity is replaced by NaN.
const BAD_SAMPLE: usize = 700;

fn disturbance(x: f64) -> f64 {
    COGGING
        .iter()
        .map(|&(k, a, p)| a * (f64::from(k) * x + p).cos())
        .sum()
}

fn pi_params() -> PiParams<f64> {
    PiParams {
        kp: 50.0 * J,
        ki: 400.0 * J,
        inertia: J,
        sample_time: H,
        output_limit: f64::INFINITY,
    }
}

fn pi() -> PiConfig<f64> {
    PiConfig::new(pi_params()).expect("valid PI")
}

/// A controller whose sample number `BAD_SAMPLE` has a NaN reference velocity: a
/// trajectory generator's division by zero, as a drive would pass it on.
struct Glitch<C> {
    inner: C,
    samples: usize,
}

impl<C: Controller> Controller for Glitch<C> {
    fn update(&mut self, s: &Sample) -> f64 {
        let mut s = *s;
        if self.samples == BAD_SAMPLE {
            s.setpoint.velocity = f64::NAN;
        }
        self.samples += 1;
        self.inner.update(&s)
    }
    fn telemetry_columns(&self) -> &[ColumnSpec] {
        self.inner.telemetry_columns()
    }
    fn telemetry(&self, out: &mut [f64]) {
        self.inner.telemetry(out)
    }
}

fn run<C>(config: C, state: C::State) -> TimeResponse
where
    C: Compensator<f64, Input = VelocityInput<f64>> + Send,
    C::State: Send,
{
    let plant = RigidRotor {
        inertia: J,
        disturbance: Disturbance::Position(HarmonicSeries::from_terms(1.0, &COGGING)),
        initial_position: 0.0,
        initial_velocity: SPEED,
    };
    let mut controller = Glitch {
        inner: Adapted::new(config, state),
        samples: 0,
    };
    let sim = Simulation {
        duration: DURATION,
        sample_time: H,
        integrator: Integrator::Rk4 { substeps: 1 },
        divergence_threshold: 1e9,
    };
    let r = simulate(
        &plant,
        &Reference::Constant { value: SPEED },
        SensorConfig::default(),
        &mut controller,
        &sim,
    );
    assert!(r.stop.is_none(), "{:?}", r.stop);
    r.trace
}

fn table() -> LookupTableConfig<PiConfig<f64>, Vec<f64>, f64> {
    let entries = (0..ENTRIES)
        .map(|i| -disturbance(i as f64 * TAU / ENTRIES as f64))
        .collect();
    let table = LookupTable::new(
        entries,
        LookupTableParams::latency_compensated(Interpolation::Linear, H),
    )
    .expect("valid table");
    LookupTableConfig::new(pi(), table)
}

fn afc() -> HarmonicAfcConfig<PiConfig<f64>, f64, 4> {
    let orders: Vec<u32> = COGGING.iter().map(|c| c.0).collect();
    HarmonicAfcConfig::new(
        pi(),
        &orders,
        HarmonicAfcParams {
            model: LoopModel::from_pi(&pi_params(), J, VelocityMeasurement::Exact),
            design: Design::Sampled,
            hold: HoldCompensation::IntervalAverage,
            gain: 8.0,
            gain_per_radian: 2.0,
            amplitude_limit: 1.0,
        },
    )
    .expect("valid AFC")
}

fn traces() -> [(&'static str, TimeResponse); 3] {
    [
        ("pi", run(pi(), PiState::default())),
        (
            "lookup_table",
            run(table(), LookupTableState::new(PiState::default())),
        ),
        (
            "harmonic_afc",
            run(afc(), HarmonicAfcState::new(PiState::default())),
        ),
    ]
}

#[test]
fn the_reference_loops_reject_the_cogging_and_survive_the_bad_sample() {
    let traces = traces();
    for (name, trace) in &traces {
        // The sample is refused once, by whichever layer checks it first (the harmonic
        // AFC checks its whole input before its speed loop runs; the table leaves the
        // setpoint to the PI): the fault counts of all layers add up to one.
        let counters: Vec<&[f64]> = trace
            .specs()
            .iter()
            .filter(|c| c.name.ends_with("faults"))
            .map(|c| trace.column(&c.name).expect("listed"))
            .collect();
        assert!(!counters.is_empty(), "{name}: a fault count");
        let total = |k: usize| counters.iter().map(|c| c[k]).sum::<f64>();
        assert_eq!(total(BAD_SAMPLE - 1), 0.0, "{name}");
        assert_eq!(total(trace.len() - 1), 1.0, "{name}: one refused sample");
        assert!(
            trace.column("u").unwrap().iter().all(|u| u.is_finite()),
            "{name}"
        );
    }
    let late = |t: &TimeResponse| rms(t, "error", 1.0, DURATION).unwrap();
    let pi = late(&traces[0].1);
    // The exact table (sampled at 256 points, read linearly, half a period ahead) leaves
    // the hold's ripple and its interpolation error; the AFC, after a second of
    // adaptation at g = 8 s⁻¹ (e^{-4} of the error left), most of the PI's.
    assert!(late(&traces[1].1) < 0.2 * pi, "table");
    assert!(late(&traces[2].1) < 0.5 * pi, "afc");
    if let Some(dir) = std::env::var_os("ECCENTRIC_PYTHON_REFERENCE") {
        let dir = std::path::PathBuf::from(dir);
        std::fs::create_dir_all(&dir).expect("the reference folder");
        for (name, trace) in &traces {
            let file = std::fs::File::create(dir.join(format!("{name}.csv"))).expect("a file");
            trace
                .write_csv(std::io::BufWriter::new(file))
                .expect("written");
        }
    }
}
