//! The lookup table (calibrated as ODrive and moteus calibrate it, read as their firmware
//! reads it and latency-compensated) and the harmonic AFC in closed loop on a rigid rotor
//! with a three-order cogging torque under the PI speed loop, 1 ms hold: ripple by speed,
//! through a ramp and a reversal, with the amplitude drifting +30 % and the encoder zero
//! shifted. Run with `--release -- --nocapture` to print the figures.

use eccentric::harmonic_afc::{
    Design, HarmonicAfcConfig, HarmonicAfcParams, HarmonicAfcState, HoldCompensation, LoopModel,
    VelocityMeasurement,
};
use eccentric::lookup_table::{
    Interpolation, LookupTable, LookupTableConfig, LookupTableParams, LookupTableState,
};
use eccentric::pi::{PiConfig, PiParams, PiState};
use eccentric::{Compensator, VelocityInput};
use eccentric_sim::calibration::{moteus, odrive};
use eccentric_sim::controller::{Controller, Sample};
use eccentric_sim::disturbance::{Disturbance, Harmonic, HarmonicSeries};
use eccentric_sim::metrics::rms;
use eccentric_sim::ode::Integrator;
use eccentric_sim::plant::{Plant, PlantKind, PlantSignals, RigidRotor};
use eccentric_sim::reference::Reference;
use eccentric_sim::sensor::{SensorConfig, VelocityEstimate};
use eccentric_sim::simulate::{Simulation, simulate};
use eccentric_sim::trace::{ColumnSpec, TimeResponse};
use std::f64::consts::TAU;
use std::sync::OnceLock;

const J: f64 = 0.0022;
const H: f64 = 1e-3;
const ORDERS: [u32; 3] = [12, 18, 36];
/// `(A_k, Φ_k)` of `d = Σ A_k cos(k x + Φ_k)` (N m, rad).
const COGGING: [(f64, f64); 3] = [(0.02, 0.3), (0.01, -1.1), (0.005, 2.0)];
const SPEEDS: [f64; 7] = [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0];

fn series(scale: f64) -> HarmonicSeries {
    HarmonicSeries::new(
        1.0,
        ORDERS
            .iter()
            .zip(COGGING)
            .map(|(&order, (amplitude, phase))| Harmonic {
                order,
                amplitude: scale * amplitude,
                phase,
            })
            .collect(),
    )
}

fn truth(x: f64) -> f64 {
    series(1.0).value(x)
}

fn rotor(v0: f64) -> RigidRotor {
    RigidRotor {
        inertia: J,
        disturbance: Disturbance::Position(series(1.0)),
        initial_position: 0.0,
        initial_velocity: v0,
    }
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
    PiConfig::new(pi_params()).unwrap()
}

/// How many trace rows per compensator sample: the loop is simulated at `h/FINE` with the
/// compensator sampled (and its command held) every `h`, so that the trace sees the
/// velocity between samples too. A compensator can zero the error at its samples and
/// still leave a ripple between them; a metric on the samples alone would not see it.
const FINE: usize = 10;

/// Any velocity compensator inside the simulator's loop, sampled every `FINE` rows of the
/// trace; with `difference`, it differences the measured angle itself over `h` (the
/// sensor then runs with an exact velocity at the fine rate). Its state is read after the
/// run.
struct Adapter<C: Compensator<f64, Input = VelocityInput<f64>>> {
    config: C,
    state: C::State,
    difference: bool,
    calls: usize,
    held: f64,
    last_position: Option<f64>,
}

impl<C: Compensator<f64, Input = VelocityInput<f64>>> Adapter<C> {
    fn new(config: C, state: C::State, difference: bool) -> Self {
        Self {
            config,
            state,
            difference,
            calls: 0,
            held: 0.0,
            last_position: None,
        }
    }
}

impl<C> Controller for Adapter<C>
where
    C: Compensator<f64, Input = VelocityInput<f64>> + Send,
    C::State: Send,
{
    fn update(&mut self, s: &Sample) -> f64 {
        if self.calls.is_multiple_of(FINE) {
            let mut measurement = s.measurement;
            if self.difference {
                if let Some(x0) = self.last_position {
                    measurement.velocity = (measurement.position - x0) / H;
                }
                self.last_position = Some(measurement.position);
            }
            self.held = self.config.update(
                &mut self.state,
                VelocityInput {
                    setpoint: s.setpoint,
                    measurement,
                },
            );
        }
        self.calls += 1;
        self.held
    }
    fn telemetry_columns(&self) -> &'static [ColumnSpec] {
        &[]
    }
    fn telemetry(&self, _out: &mut [f64]) {}
}

/// The rigid rotor with its cogging amplitude scaled by `scale(t)`: a drift.
struct Drifting {
    rotor: RigidRotor,
    scale: fn(f64) -> f64,
}

impl Plant for Drifting {
    fn order(&self) -> usize {
        2
    }
    fn kind(&self) -> PlantKind {
        PlantKind::Velocity
    }
    fn initial_state(&self, x: &mut [f64]) {
        self.rotor.initial_state(x)
    }
    fn derivatives(&self, t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
        dx[0] = x[1];
        dx[1] = (u + (self.scale)(t) * truth(x[0])) / J;
    }
    fn signals(&self, t: f64, x: &[f64]) -> PlantSignals {
        PlantSignals {
            disturbance: (self.scale)(t) * truth(x[0]),
            ..self.rotor.signals(t, x)
        }
    }
    fn nominal_inertia(&self) -> Option<f64> {
        Some(J)
    }
}

fn run(
    plant: &dyn Plant,
    reference: &Reference,
    sensor: SensorConfig,
    controller: &mut dyn Controller,
    duration: f64,
) -> TimeResponse {
    let sim = Simulation {
        duration,
        sample_time: H / FINE as f64,
        integrator: Integrator::Rk4 { substeps: 1 },
        divergence_threshold: 1e9,
    };
    let r = simulate(plant, reference, sensor, controller, &sim);
    assert!(r.stop.is_none(), "{:?}", r.stop);
    r.trace
}

/// The tables both procedures calibrate on this rotor (computed once).
struct Tables {
    odrive: Vec<f64>,
    odrive_time: f64,
    odrive_error: f64,
    moteus: Vec<f64>,
    moteus_time: f64,
    moteus_error: f64,
    moteus_ratios: Vec<f64>,
}

fn tables() -> &'static Tables {
    static TABLES: OnceLock<Tables> = OnceLock::new();
    TABLES.get_or_init(|| {
        let plant = rotor(0.0);
        let o = odrive::calibrate(
            &plant,
            &odrive::OdriveCalibration::firmware(50.0 * J, 400.0 * J),
            &truth,
            &ORDERS,
        )
        .unwrap();
        let m = moteus::calibrate(
            &plant,
            &pi(),
            PiState::default(),
            SensorConfig::default(),
            &moteus::MoteusCalibration::script(14),
            &truth,
            &ORDERS,
        )
        .unwrap();
        Tables {
            odrive_time: o.time,
            odrive_error: o.error.relative,
            odrive: o.table,
            moteus_time: m.calibration.time,
            moteus_error: m.calibration.error.relative,
            moteus_ratios: m
                .calibration
                .error
                .orders
                .iter()
                .map(|o| o.amplitude_ratio)
                .collect(),
            moteus: m.calibration.table,
        }
    })
}

/// A compensator of the comparison.
#[derive(Clone)]
enum Method {
    Pi,
    Table(Vec<f64>, LookupTableParams<f64>),
    Afc(HarmonicAfcParams<f64>),
}

fn afc_params(velocity: VelocityMeasurement) -> HarmonicAfcParams<f64> {
    HarmonicAfcParams {
        model: LoopModel::from_pi(&pi_params(), J, velocity),
        design: Design::Sampled,
        hold: HoldCompensation::IntervalAverage,
        // Half the stable bound k_P/(J K) = 16.7 s⁻¹ for three orders (harmonic_afc docs).
        gain: 8.0,
        gain_per_radian: 2.0,
        amplitude_limit: 1.0,
    }
}

fn odrive_table(lead: bool) -> Method {
    let p = if lead {
        LookupTableParams::latency_compensated(Interpolation::Truncate, H)
    } else {
        LookupTableParams::firmware(Interpolation::Truncate)
    };
    Method::Table(tables().odrive.clone(), p)
}

fn moteus_table(lead: bool) -> Method {
    let p = if lead {
        LookupTableParams::latency_compensated(Interpolation::Linear, H)
    } else {
        LookupTableParams::firmware(Interpolation::Linear)
    };
    Method::Table(tables().moteus.clone(), p)
}

/// The exact table, `−d` at 3600 bin starts, read by truncation (firmware) or nearest.
fn ideal_table(lead: bool) -> Method {
    let entries: Vec<f64> = (0..3600).map(|i| -truth(i as f64 * TAU / 3600.0)).collect();
    let p = if lead {
        LookupTableParams::latency_compensated(Interpolation::Nearest, H)
    } else {
        LookupTableParams::firmware(Interpolation::Nearest)
    };
    Method::Table(entries, p)
}

/// Runs `method` and returns the trace and, for the AFC, its final coefficients. The
/// sensor's encoder is applied at every row; with `difference` the compensator
/// differences the measured angle over its own period.
fn run_method(
    method: &Method,
    plant: &dyn Plant,
    reference: &Reference,
    sensor: SensorConfig,
    duration: f64,
) -> (TimeResponse, Option<[[f64; 2]; 4]>) {
    let difference = sensor.velocity == VelocityEstimate::Difference;
    let sensor = SensorConfig {
        velocity: VelocityEstimate::Exact,
        ..sensor
    };
    match method {
        Method::Pi => {
            let mut c = Adapter::new(pi(), PiState::default(), difference);
            (run(plant, reference, sensor, &mut c, duration), None)
        }
        Method::Table(entries, params) => {
            let config =
                LookupTableConfig::new(pi(), LookupTable::new(entries.clone(), *params).unwrap());
            let mut c = Adapter::new(
                config,
                LookupTableState::new(PiState::default()),
                difference,
            );
            (run(plant, reference, sensor, &mut c, duration), None)
        }
        Method::Afc(params) => {
            let config: HarmonicAfcConfig<_, f64, 4> =
                HarmonicAfcConfig::new(pi(), &ORDERS, *params).unwrap();
            let mut c = Adapter::new(
                config,
                HarmonicAfcState::new(PiState::default()),
                difference,
            );
            let trace = run(plant, reference, sensor, &mut c, duration);
            (trace, Some(c.state.coefficients))
        }
    }
}

/// The constant-speed run at `v0`: settle 12 s, then the RMS error over one revolution
/// (at least 1 s).
fn ripple(method: &Method, v0: f64, sensor: SensorConfig, offset: f64) -> f64 {
    let method = match method {
        Method::Table(e, p) => Method::Table(e.clone(), LookupTableParams { offset, ..*p }),
        m => m.clone(),
    };
    let window = (TAU / v0).max(1.0);
    let end = 12.0 + window;
    let (trace, _) = run_method(
        &method,
        &rotor(v0),
        &Reference::Constant { value: v0 },
        sensor,
        end,
    );
    rms(&trace, "error", 12.0, end).unwrap()
}

/// Reductions against the PI alone at every speed.
fn reductions(method: &Method, sensor: SensorConfig, offset: f64) -> Vec<f64> {
    SPEEDS
        .iter()
        .map(|&v| ripple(&Method::Pi, v, sensor, 0.0) / ripple(method, v, sensor, offset))
        .collect()
}

/// The ripple no held command can remove: with the command held over each sample period
/// and equal to the disturbance's mean over it (what zeroes the error at every sample),
/// the residual torque has zero mean in each period and moves the velocity within it by
/// `(1/J) ∫ (d − d̄)`. For order `k` at `ω = k v` that is `Re(c e^{jωt_n} F(τ))/J` with
/// `F(τ) = (e^{jωτ} − 1)/(jω) − τ (e^{jωh} − 1)/(jωh)`; over the phases of the samples its
/// mean square is `|c|² |F|²/(2 J²)`, averaged here over the trace's `FINE` rows of a
/// period, and the orders add in power.
fn hold_floor(v: f64) -> f64 {
    let power: f64 = ORDERS
        .iter()
        .zip(COGGING)
        .map(|(&k, (a, _))| {
            let w = f64::from(k) * v;
            let mean = ((w * H).sin() / (w * H), (1.0 - (w * H).cos()) / (w * H));
            let f2: f64 = (0..FINE)
                .map(|j| {
                    let tau = j as f64 * H / FINE as f64;
                    // (e^{jωτ} − 1)/(jω) = (sin ωτ + j(1 − cos ωτ))/ω
                    let re = (w * tau).sin() / w - tau * mean.0;
                    let im = (1.0 - (w * tau).cos()) / w - tau * mean.1;
                    re * re + im * im
                })
                .sum::<f64>()
                / FINE as f64;
            a * a * f2 / (2.0 * J * J)
        })
        .sum();
    power.sqrt()
}

fn print_row(name: &str, values: &[f64]) {
    let cells: Vec<String> = values
        .iter()
        .map(|v| {
            if v.abs() >= 0.01 {
                format!("{v:.3}")
            } else {
                format!("{v:.3e}")
            }
        })
        .collect();
    println!("| {name} | {} |", cells.join(" | "));
}

fn afc_coefficient_error(c: &[[f64; 2]; 4], scale: f64) -> f64 {
    // a cos + b sin = A cos(kx + Φ): a = A cos Φ, b = −A sin Φ.
    c.iter()
        .zip(COGGING)
        .map(|([a, b], (amp, phase))| {
            let (ta, tb) = (scale * amp * phase.cos(), -scale * amp * phase.sin());
            (a - ta).hypot(b - tb) / (scale * amp)
        })
        .fold(0.0, f64::max)
}

/// Ripple by speed: every method's reduction of the late RMS speed error against the PI
/// alone, at 1 to 100 rad/s.
#[test]
fn ripple_by_speed() {
    let exact = SensorConfig::default();
    let t = tables();
    println!(
        "ODrive calibration: {:.1} s, table error {:.1} %; moteus: {:.1} s, table error {:.1} %, order ratios {:?}",
        t.odrive_time,
        100.0 * t.odrive_error,
        t.moteus_time,
        100.0 * t.moteus_error,
        t.moteus_ratios
    );
    let header: Vec<String> = SPEEDS.iter().map(|v| format!("{v} rad/s")).collect();
    println!("| method | {} |", header.join(" | "));
    let pi_rms: Vec<f64> = SPEEDS
        .iter()
        .map(|&v| ripple(&Method::Pi, v, exact, 0.0))
        .collect();
    print_row("PI: RMS error (rad/s)", &pi_rms);
    let rows = [
        ("exact table, firmware read", ideal_table(false)),
        ("exact table, read at x + v h/2", ideal_table(true)),
        ("ODrive-calibrated, firmware read", odrive_table(false)),
        ("ODrive-calibrated, read at x + v h/2", odrive_table(true)),
        ("moteus-calibrated, firmware read", moteus_table(false)),
        ("moteus-calibrated, read at x + v h/2", moteus_table(true)),
        (
            "harmonic AFC",
            Method::Afc(afc_params(VelocityMeasurement::Exact)),
        ),
    ];
    let mut results = Vec::new();
    for (name, m) in &rows {
        let r = reductions(m, exact, 0.0);
        print_row(name, &r);
        results.push(r);
    }
    let [
        exact_fw,
        exact_lead,
        odrive_fw,
        odrive_lead,
        moteus_fw,
        moteus_lead,
        afc,
    ] = results.try_into().unwrap();
    // The firmware read's benefit falls with speed (the hold); at 100 rad/s little is left.
    assert!(exact_fw[0] > 10.0 && exact_fw[6] < 2.0, "{exact_fw:?}");
    for w in exact_fw.windows(2).skip(2) {
        assert!(w[1] < w[0], "falls with speed: {exact_fw:?}");
    }
    // Reading half a sample ahead keeps far more of it at speed. (moteus's table carries
    // a half-bin lead of its own, k π/1024, which offsets part of the hold's lag k v h/2
    // below about 10 rad/s: there its firmware read is the better one.)
    for i in 3..7 {
        assert!(
            exact_lead[i] > 2.0 * exact_fw[i],
            "{exact_lead:?} vs {exact_fw:?}"
        );
        assert!(
            odrive_lead[i] > odrive_fw[i],
            "{odrive_lead:?} vs {odrive_fw:?}"
        );
    }
    for i in 4..7 {
        assert!(
            moteus_lead[i] > moteus_fw[i],
            "{moteus_lead:?} vs {moteus_fw:?}"
        );
    }
    // The calibrated tables are capped by their calibration errors at low speed.
    assert!(odrive_fw[0] < exact_fw[0] && moteus_fw[0] < exact_fw[0]);
    // The AFC rejects the three orders at every speed from 1 to 100 rad/s, down to the
    // ripple no held command can remove (it zeroes the error at the samples, and leaves
    // the hold's floor between them).
    let floor: Vec<f64> = SPEEDS.iter().map(|&v| hold_floor(v)).collect();
    let afc_rms: Vec<f64> = pi_rms.iter().zip(&afc).map(|(p, r)| p / r).collect();
    print_row("hold floor: RMS error (rad/s)", &floor);
    print_row(
        "harmonic AFC: RMS error over the hold floor",
        &afc_rms
            .iter()
            .zip(&floor)
            .map(|(a, f)| a / f)
            .collect::<Vec<_>>(),
    );
    for (v, r) in SPEEDS.iter().zip(&afc) {
        assert!(*r > 6.0, "AFC at {v} rad/s: {r}×");
    }
    for (v, (a, f)) in SPEEDS.iter().zip(afc_rms.iter().zip(&floor)) {
        assert!(
            (a / f - 1.0).abs() < 0.03,
            "AFC at {v} rad/s: {} of the floor",
            a / f
        );
    }
    // The staircase that zeroes the error at every sample is unique, so the plain
    // regressor (at x, not x + v h/2) lands on the same one: the same ripple.
    let plain = Method::Afc(HarmonicAfcParams {
        hold: HoldCompensation::Plain,
        ..afc_params(VelocityMeasurement::Exact)
    });
    let plain_rms: Vec<f64> = [3, 5, 6]
        .iter()
        .map(|&i| ripple(&plain, SPEEDS[i], exact, 0.0) / afc_rms[i])
        .collect();
    print_row(
        "harmonic AFC, plain regressor: RMS over the interval-average one's (10, 50, 100 rad/s)",
        &plain_rms,
    );
    assert!(
        plain_rms.iter().all(|r| (r - 1.0).abs() < 0.03),
        "{plain_rms:?}"
    );
}

/// With encoder quantisation and a differenced velocity (8192 counts), the AFC designed on
/// that measurement still rejects the orders.
#[test]
fn quantised_encoder_and_differenced_velocity() {
    let sensor = SensorConfig {
        encoder_counts: Some(8192),
        velocity: VelocityEstimate::Difference,
        ..SensorConfig::default()
    };
    println!("| 8192 counts, differenced velocity | reduction at 10 and 50 rad/s |");
    for (name, m) in [
        ("moteus-calibrated, firmware read", moteus_table(false)),
        ("moteus-calibrated, read at x + v h/2", moteus_table(true)),
        (
            "harmonic AFC (difference model)",
            Method::Afc(afc_params(VelocityMeasurement::Difference)),
        ),
    ] {
        let r: Vec<f64> = [10.0, 50.0]
            .iter()
            .map(|&v| ripple(&Method::Pi, v, sensor, 0.0) / ripple(&m, v, sensor, 0.0))
            .collect();
        print_row(name, &r);
        if let Method::Afc(_) = m {
            // The differenced count is noisy (q/h ≈ 0.77 rad/s a count at 1 ms): at 10 rad/s
            // the AFC still removes most of the ripple; at 50 rad/s the ripple is below the
            // noise it adapts on, and the AFC's coefficient noise (∝ √(g h)/|G_k|, large
            // where the loop attenuates) costs more than it removes.
            assert!(r[0] > 3.0, "{r:?}");
            assert!(r[1] < 1.5, "{r:?}");
        }
    }
}

/// An encoder zero shifted by 0.05 rad since calibration (a reboot without an index):
/// the table is misaligned, and order `k` keeps `2 |sin(k δ/2)|` of its amplitude.
#[test]
fn encoder_zero_shift() {
    let exact = SensorConfig::default();
    let r = reductions(&odrive_table(true), exact, 0.05);
    print_row(
        "ODrive-calibrated, read at x + v h/2, zero shifted 0.05 rad",
        &r,
    );
    let fw = reductions(&odrive_table(false), exact, 0.05);
    print_row(
        "ODrive-calibrated, firmware read, zero shifted 0.05 rad",
        &fw,
    );
    // At low speed the loop and the table's own errors matter little: the misalignment
    // leaves Σ A_k² 4 sin²(k δ/2) of the disturbance's power.
    let left: f64 = ORDERS
        .iter()
        .zip(COGGING)
        .map(|(&k, (a, _))| a * a * 4.0 * (f64::from(k) * 0.025).sin().powi(2))
        .sum::<f64>();
    let all: f64 = COGGING.iter().map(|(a, _)| a * a).sum();
    let predicted = (all / left).sqrt();
    println!("predicted reduction at low speed, from the misalignment alone: {predicted:.3}");
    assert!(
        r[0] < 1.5 * predicted && r[0] > 0.5 * predicted,
        "{r:?} vs {predicted}"
    );
    assert!(r.iter().all(|&x| x < 2.0), "{r:?}");
}

/// A speed ramp from 1 to 100 rad/s and a reversal through zero: the AFC's coefficients
/// stay on the disturbance's (the PI's acceleration feedforward keeps the ramp out of the
/// error, the speed-scheduled gain freezes them at standstill).
#[test]
fn ramp_and_reversal() {
    let exact = SensorConfig::default();
    let ramp = Reference::Ramp {
        offset: 1.0,
        slope: 5.0,
        start: 12.0,
        stop: 12.0 + 99.0 / 5.0,
    };
    let reversal = Reference::Sinusoid {
        offset: 0.0,
        amplitude: 20.0,
        rate: std::f64::consts::FRAC_PI_2,
        phase: 0.0,
    };
    let afc = Method::Afc(afc_params(VelocityMeasurement::Exact));
    for (name, reference, v0, duration, window) in [
        ("ramp 1 → 100 rad/s", &ramp, 1.0, 32.0, (13.0, 31.8)),
        ("reversals ±20 rad/s", &reversal, 20.0, 24.0, (12.0, 24.0)),
    ] {
        let mut row = Vec::new();
        let (pi_trace, _) = run_method(&Method::Pi, &rotor(v0), reference, exact, duration);
        let base = rms(&pi_trace, "error", window.0, window.1).unwrap();
        for m in [odrive_table(false), odrive_table(true), afc.clone()] {
            let (trace, coefficients) = run_method(&m, &rotor(v0), reference, exact, duration);
            row.push(base / rms(&trace, "error", window.0, window.1).unwrap());
            if let Some(c) = coefficients {
                let e = afc_coefficient_error(&c, 1.0);
                println!(
                    "{name}: AFC coefficients within {:.2} % of the disturbance's",
                    100.0 * e
                );
                assert!(e < 0.05, "{name}: {e}");
            }
        }
        print_row(&format!("{name}: ODrive fw / ODrive lead / AFC"), &row);
        assert!(row[2] > 10.0 && row[2] > row[0], "{name}: {row:?}");
    }
}

/// The cogging amplitude drifts +30 % (10 → 15 s) at 10 rad/s: a table calibrated before
/// keeps at most `1.3/0.3` of its benefit, the AFC adapts.
#[test]
fn amplitude_drift() {
    let plant = Drifting {
        rotor: rotor(10.0),
        scale: |t| 1.0 + 0.3 * ((t - 10.0) / 5.0).clamp(0.0, 1.0),
    };
    let exact = SensorConfig::default();
    let reference = Reference::Constant { value: 10.0 };
    let (pi_trace, _) = run_method(&Method::Pi, &plant, &reference, exact, 30.0);
    let base = rms(&pi_trace, "error", 25.0, 30.0).unwrap();
    let mut row = Vec::new();
    for m in [
        ideal_table(true),
        odrive_table(true),
        moteus_table(true),
        Method::Afc(afc_params(VelocityMeasurement::Exact)),
    ] {
        let (trace, coefficients) = run_method(&m, &plant, &reference, exact, 30.0);
        row.push(base / rms(&trace, "error", 25.0, 30.0).unwrap());
        if let Some(c) = coefficients {
            let e = afc_coefficient_error(&c, 1.3);
            println!(
                "after the drift the AFC's coefficients are within {:.2} % of 1.3 d",
                100.0 * e
            );
            assert!(e < 0.02, "{e}");
        }
    }
    print_row(
        "+30 % drift at 10 rad/s: exact / ODrive / moteus tables (lead), AFC",
        &row,
    );
    // An exact table keeps at most 1.3/0.3 of its benefit; a calibrated one is off the
    // other way or this (moteus's orders 12 and 18 came out 4–8 % high, which helps once
    // the cogging grows, ODrive's lag hurts).
    assert!(row[0] < 1.3 / 0.3 * 1.05, "{row:?}");
    assert!(row[1] < row[0] && row[2] < 1.3 / 0.22, "{row:?}");
    assert!(row[3] > 100.0, "{row:?}");
}
