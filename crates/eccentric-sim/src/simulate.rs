//! The sampled-data loop.
//!
//! At each sample `t_k = k h` (computed as `k · h`, so times never drift):
//!
//! 1. the plant's true signals at `t_k` go through the [`Sensor`]; they are sampled
//!    before the new command is applied, so a plant with direct feedthrough shows the
//!    command `u_{k−1}` held over the last interval ([`Plant::signals_held`]; 0 at
//!    `k = 0`);
//! 2. the reference is evaluated at `t_k`;
//! 3. the compensator turns the [`Sample`] into the command `u_k`;
//! 4. the row `t_k`, true signals, `u_k` and the compensator's telemetry is recorded;
//! 5. the plant is integrated from `t_k` to `t_{k+1}` with `u_k` held (zero-order hold),
//!    by the chosen [`Integrator`].
//!
//! The last row is at `t_N = duration`; its command is recorded but never applied.
//!
//! A run stops early, and says why in [`Simulated::stop`], if the command or the state
//! becomes non-finite or exceeds `divergence_threshold` in magnitude, or if the
//! integrator fails: an unstable loop is a result to report, not a crash.
//!
//! A compensator that asks to be sampled by angle ([`Trigger::Angle`]) runs in the
//! angle-triggered loop of the [`angle`] module instead: one sample every `Δθ` of
//! rotation, located in time as an event, and the checks of assumption A3 (the shaft
//! turns forward).

pub mod angle;

use crate::controller::{Controller, Sample, Trigger};
use crate::ode::{Integrator, OdeError, Solver};
use crate::plant::{Plant, PlantKind, PlantSignals};
use crate::reference::Reference;
use crate::sensor::{Measured, Sensor, SensorConfig};
use crate::trace::{ColumnSpec, Record, TimeResponse};

/// Timing and integration settings of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Simulation {
    /// Length of the run (s).
    pub duration: f64,
    /// Compensator sample period `h` (s); for an angle-triggered compensator, the
    /// longest integration step between its samples.
    pub sample_time: f64,
    /// How the plant is integrated between samples.
    pub integrator: Integrator,
    /// A run whose command or state exceeds this magnitude is stopped as diverged.
    pub divergence_threshold: f64,
}

impl Simulation {
    /// Number of sample intervals, `round(duration / sample_time)`.
    pub fn intervals(&self) -> usize {
        (self.duration / self.sample_time).round() as usize
    }
}

/// Why a run ended before its duration.
#[derive(Debug, Clone, PartialEq)]
pub struct Stop {
    /// Time of the last recorded sample (s).
    pub t: f64,
    /// What happened.
    pub reason: StopReason,
}

impl Stop {
    /// Whether the run stopped because the shaft reversed or stalled under an
    /// angle-triggered compensator (assumption A3 of the position domain).
    pub fn violates_a3(&self) -> bool {
        self.reason.violates_a3()
    }
}

/// What stopped a run; its [`Display`](std::fmt::Display) is the sentence the reports
/// and `metrics.json` print.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    /// The command became non-finite or exceeded the divergence threshold.
    CommandDiverged {
        /// The command (N m, or the plant's unit).
        u: f64,
    },
    /// A state of the plant became non-finite or exceeded the divergence threshold.
    StateDiverged {
        /// The offending state's value.
        value: f64,
    },
    /// The integrator failed.
    Integrator(OdeError),
    /// An angle-triggered compensator on a plant without a shaft angle, or with a sample
    /// angle that is not a positive, finite number.
    AngleSamplingUnavailable,
    /// Assumption A3: the shaft turned backwards under an angle-triggered compensator.
    Reversed {
        /// When the negative speed was seen (s).
        t: f64,
        /// The speed then (rad/s).
        velocity: f64,
        /// The angle then (rad).
        position: f64,
        /// The angle turned since the last angle sample (rad).
        since_sample: f64,
        /// The index of the last angle sample.
        sample: u64,
    },
    /// Assumption A3: no angle sample came within the stall timeout.
    Stalled {
        /// The timeout (s).
        timeout: f64,
        /// The index of the last angle sample.
        sample: u64,
        /// Its time (s).
        sample_time: f64,
        /// The angle reached (rad).
        position: f64,
        /// The angle of the next sample (rad).
        target: f64,
        /// The speed then (rad/s).
        velocity: f64,
    },
    /// The trace reached its budget of rows (see [`crate::trace::Budgeted`]).
    TraceBudget {
        /// The rows kept.
        rows: u64,
    },
}

impl StopReason {
    /// Whether the shaft reversed or stalled under an angle-triggered compensator
    /// (assumption A3 of the position domain).
    pub fn violates_a3(&self) -> bool {
        matches!(
            self,
            StopReason::Reversed { .. } | StopReason::Stalled { .. }
        )
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::CommandDiverged { u } => write!(f, "the command diverged (u = {u:e})"),
            StopReason::StateDiverged { value } => {
                write!(f, "the plant state diverged (a state reached {value:e})")
            }
            StopReason::Integrator(e) => write!(f, "{e}"),
            StopReason::AngleSamplingUnavailable => f.write_str(
                "angle-triggered sampling needs a rotor plant and a positive, finite sample angle",
            ),
            StopReason::Reversed {
                t,
                velocity,
                position,
                since_sample,
                sample,
            } => write!(
                f,
                "assumption A3 violated: the shaft reversed at t = {t:.6} s (v = {velocity:.3e} rad/s, θ = {position:.6} rad, {since_sample:.4} rad after angle sample {sample})"
            ),
            StopReason::Stalled {
                timeout,
                sample,
                sample_time,
                position,
                target,
                velocity,
            } => write!(
                f,
                "assumption A3 violated: the shaft stalled: no angle sample for {timeout} s after sample {sample} at t = {sample_time:.6} s (θ = {position:.6} rad of the next {target:.6} rad, v = {velocity:.3e} rad/s)"
            ),
            StopReason::TraceBudget { rows } => write!(
                f,
                "the trace reached its budget of {rows} rows (the scenario's traces may take 2 GiB in all): shorten `simulation.duration`, or sample the angle less often"
            ),
        }
    }
}

/// The result of [`simulate`] (a trace) or [`simulate_into`] (what the [`Record`] kept).
#[derive(Debug, Clone, PartialEq)]
pub struct Simulated<R = TimeResponse> {
    /// The recorded samples (up to the stop, if any).
    pub trace: R,
    /// Set if the run ended early.
    pub stop: Option<Stop>,
}

/// Base columns of a velocity plant, before the compensator's telemetry.
pub const VELOCITY_COLUMNS: &[ColumnSpec] = &[
    ColumnSpec::new("t", "s", "time"),
    ColumnSpec::new("position", "rad", "shaft angle x"),
    ColumnSpec::new("velocity", "rad/s", "velocity v"),
    ColumnSpec::new("reference", "rad/s", "reference v_d"),
    ColumnSpec::new("error", "rad/s", "error e = v_d − v"),
    ColumnSpec::new("u", "N m", "command u"),
    ColumnSpec::new("disturbance", "N m", "disturbance d"),
    ColumnSpec::new("velocity_measured", "rad/s", "measured velocity"),
];

/// Base columns of an output-regulation plant.
pub const OUTPUT_COLUMNS: &[ColumnSpec] = &[
    ColumnSpec::new("t", "s", "time"),
    ColumnSpec::new("y", "-", "output y"),
    ColumnSpec::new("u", "-", "command u"),
    ColumnSpec::new("disturbance", "-", "disturbance d"),
];

/// The base columns for a plant kind.
pub fn base_columns(kind: PlantKind) -> &'static [ColumnSpec] {
    match kind {
        PlantKind::Velocity => VELOCITY_COLUMNS,
        PlantKind::Output => OUTPUT_COLUMNS,
    }
}

/// What the compensator receives at `t`: the plant's true signals through the sensor, the
/// reference, and the disturbance's known phase.
fn sample_at(
    t: f64,
    truth: &PlantSignals,
    sensor: &mut Sensor,
    reference: &Reference,
) -> (Sample, Measured) {
    let measured = sensor.measure(t, truth);
    let sample = Sample {
        t,
        measurement: eccentric::Measurement {
            position: measured.position,
            velocity: measured.velocity,
        },
        setpoint: reference.at(t),
        output: measured.output,
        phase: truth.phase,
        phase_rate: truth.phase_rate,
    };
    (sample, measured)
}

/// The base columns of one row, laid out as [`base_columns`] says for the plant kind.
struct BaseRow {
    values: [f64; 8],
    len: usize,
}

impl BaseRow {
    fn as_slice(&self) -> &[f64] {
        &self.values[..self.len]
    }
}

/// The base columns at `t`: the true signals, the reference velocity `r`, the command.
fn base_row(
    kind: PlantKind,
    t: f64,
    truth: &PlantSignals,
    r: f64,
    u: f64,
    m: &Measured,
) -> BaseRow {
    match kind {
        PlantKind::Velocity => BaseRow {
            values: [
                t,
                truth.position,
                truth.velocity,
                r,
                r - truth.velocity,
                u,
                truth.disturbance,
                m.velocity,
            ],
            len: VELOCITY_COLUMNS.len(),
        },
        PlantKind::Output => BaseRow {
            values: [t, truth.output, u, truth.disturbance, 0.0, 0.0, 0.0, 0.0],
            len: OUTPUT_COLUMNS.len(),
        },
    }
}

/// Runs one compensator on one plant, sampled by time or by angle as its
/// [`Controller::trigger`] asks.
pub fn simulate(
    plant: &dyn Plant,
    reference: &Reference,
    sensor: SensorConfig,
    controller: &mut dyn Controller,
    sim: &Simulation,
) -> Simulated {
    simulate_into(
        plant,
        reference,
        sensor,
        controller,
        sim,
        TimeResponse::default(),
    )
}

/// [`simulate`], each row handed to `record` instead of a trace (the same rows, in the
/// same order).
pub fn simulate_into<R: Record>(
    plant: &dyn Plant,
    reference: &Reference,
    sensor: SensorConfig,
    controller: &mut dyn Controller,
    sim: &Simulation,
    record: R,
) -> Simulated<R> {
    if let Trigger::Angle { .. } = controller.trigger() {
        return angle::run(plant, reference, sensor, controller, sim, record, None);
    }
    sampled_by_time(plant, reference, sensor, controller, sim, record, None)
}

/// The time-triggered loop. With `dense = Some((trace, m))`, each sample interval is
/// integrated as `m` equal pieces and the plant's base columns are recorded at every
/// piece's end (and at every sample), the command held: the speed between samples, which
/// the compensator never sees. The pieces change the integration (each piece is advanced
/// as the whole interval would be), so a dense run is its own run, not the plain run with
/// more rows.
fn sampled_by_time<R: Record>(
    plant: &dyn Plant,
    reference: &Reference,
    sensor: SensorConfig,
    controller: &mut dyn Controller,
    sim: &Simulation,
    mut trace: R,
    mut dense: Option<(&mut TimeResponse, u32)>,
) -> Simulated<R> {
    let kind = plant.kind();
    let base = base_columns(kind);
    let mut specs = base.to_vec();
    specs.extend_from_slice(controller.telemetry_columns());
    let telemetry_len = specs.len() - base.len();
    let steps = sim.intervals();
    trace.begin(specs, steps + 1);

    let n = plant.order();
    let mut x = vec![0.0; n];
    plant.initial_state(&mut x);
    let mut sensor = Sensor::new(sensor);
    let mut solver = Solver::new(sim.integrator, n);
    let mut row = vec![0.0; base.len() + telemetry_len];
    let h = sim.sample_time;
    let limit = sim.divergence_threshold;
    let mut stop = None;
    let mut held = 0.0;

    for k in 0..=steps {
        let t = k as f64 * h;
        let truth = plant.signals_held(t, &x, held);
        let (sample, measured) = sample_at(t, &truth, &mut sensor, reference);
        let u = controller.update(&sample);
        let (head, tail) = row.split_at_mut(base.len());
        head.copy_from_slice(
            base_row(kind, t, &truth, sample.setpoint.velocity, u, &measured).as_slice(),
        );
        controller.telemetry(tail);
        trace.push(&row);
        if let Some((d, _)) = dense.as_mut() {
            d.push(&row[..base.len()]);
        }

        if !u.is_finite() || u.abs() > limit {
            stop = Some(Stop {
                t,
                reason: StopReason::CommandDiverged { u },
            });
            break;
        }
        if k == steps {
            break;
        }
        held = u;
        let mut f = crate::plant::Held { plant, u };
        let t1 = (k + 1) as f64 * h;
        let advanced = match dense.as_mut() {
            None => solver.advance(&mut f, t, t1, &mut x),
            Some((d, m)) => (1..=*m).try_for_each(|j| {
                let a = t + f64::from(j - 1) * h / f64::from(*m);
                let b = if j == *m {
                    t1
                } else {
                    t + f64::from(j) * h / f64::from(*m)
                };
                solver.advance(&mut f, a, b, &mut x)?;
                if j < *m {
                    let s1 = plant.signals_held(b, &x, u);
                    d.push(
                        base_row(kind, b, &s1, reference.at(b).velocity, u, &measured).as_slice(),
                    );
                }
                Ok(())
            }),
        };
        if let Err(e) = advanced {
            stop = Some(Stop {
                t,
                reason: StopReason::Integrator(e),
            });
            break;
        }
        if let Some(bad) = x.iter().find(|v| !v.is_finite() || v.abs() > limit) {
            stop = Some(Stop {
                t,
                reason: StopReason::StateDiverged { value: *bad },
            });
            break;
        }
    }
    Simulated { trace, stop }
}

/// A run with the speed between samples: for a time-triggered compensator, each sample
/// interval integrated in `pieces` equal parts with the plant's base columns recorded at
/// each (see `sampled_by_time`; `pieces = 1` is the plain run); for an angle-triggered
/// one, at every integration step (as [`simulate_dense`]). The dense trace holds the
/// samples' rows too.
pub fn simulate_between(
    plant: &dyn Plant,
    reference: &Reference,
    sensor: SensorConfig,
    controller: &mut dyn Controller,
    sim: &Simulation,
    pieces: u32,
) -> (Simulated, TimeResponse) {
    let rows = (sim.intervals() + 1).saturating_mul(pieces.max(1) as usize);
    let mut dense = TimeResponse::new(base_columns(plant.kind()).to_vec(), rows);
    let r = if let Trigger::Angle { .. } = controller.trigger() {
        angle::run(
            plant,
            reference,
            sensor,
            controller,
            sim,
            TimeResponse::default(),
            Some(&mut dense),
        )
    } else {
        // RK4's substeps are shared among the pieces, so that `pieces` dividing
        // `substeps` takes the plain run's steps at the plain run's points.
        let pieces = pieces.max(1);
        let mut per_piece = *sim;
        if let crate::ode::Integrator::Rk4 { substeps } = sim.integrator {
            per_piece.integrator = crate::ode::Integrator::Rk4 {
                substeps: substeps.div_ceil(pieces).max(1),
            };
        }
        sampled_by_time(
            plant,
            reference,
            sensor,
            controller,
            &per_piece,
            TimeResponse::default(),
            Some((&mut dense, pieces)),
        )
    };
    (r, dense)
}

/// [`simulate`], and for an angle-triggered compensator also the dense trace: the plant's
/// base columns at every integration step, between the samples (see [`angle`]). A
/// time-triggered compensator has no dense trace (`None`).
pub fn simulate_dense(
    plant: &dyn Plant,
    reference: &Reference,
    sensor: SensorConfig,
    controller: &mut dyn Controller,
    sim: &Simulation,
) -> (Simulated, Option<TimeResponse>) {
    if let Trigger::Angle { .. } = controller.trigger() {
        let mut dense = TimeResponse::new(base_columns(plant.kind()).to_vec(), 4096);
        let r = angle::run(
            plant,
            reference,
            sensor,
            controller,
            sim,
            TimeResponse::default(),
            Some(&mut dense),
        );
        (r, Some(dense))
    } else {
        (simulate(plant, reference, sensor, controller, sim), None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{Controller, OpenLoop};
    use crate::disturbance::{Disturbance, HarmonicSeries};
    use crate::plant::RigidRotor;
    use crate::trace::ColumnSpec;

    fn sim(h: f64, duration: f64, substeps: u32) -> Simulation {
        Simulation {
            duration,
            sample_time: h,
            integrator: Integrator::Rk4 { substeps },
            divergence_threshold: 1e12,
        }
    }

    /// A constant command `u0` from a given time on.
    struct Constant(f64);
    impl Controller for Constant {
        fn update(&mut self, s: &Sample) -> f64 {
            if s.t >= 0.5 { self.0 } else { -self.0 }
        }
        fn telemetry_columns(&self) -> &'static [ColumnSpec] {
            &[]
        }
        fn telemetry(&self, _out: &mut [f64]) {}
    }

    #[test]
    fn zero_order_hold_matches_the_exact_solution() {
        // J dv/dt = u with u = −u0 on [0, 0.5), +u0 after: v and x are piecewise
        // polynomials, integrated exactly by RK4 whatever the substeps.
        let plant = RigidRotor {
            inertia: 0.5,
            disturbance: Disturbance::None,
            initial_position: 1.0,
            initial_velocity: 2.0,
        };
        let r = simulate(
            &plant,
            &Reference::Constant { value: 0.0 },
            SensorConfig::default(),
            &mut Constant(0.3),
            &sim(0.01, 1.0, 1),
        );
        assert!(r.stop.is_none());
        let t = r.trace.t();
        let v = r.trace.column("velocity").unwrap();
        let x = r.trace.column("position").unwrap();
        assert_eq!(t.len(), 101);
        for k in 0..t.len() {
            let tk = t[k];
            let a = 0.3 / 0.5;
            let (ve, xe) = if tk <= 0.5 {
                (2.0 - a * tk, 1.0 + 2.0 * tk - 0.5 * a * tk * tk)
            } else {
                let (v5, x5) = (2.0 - a * 0.5, 1.0 + 1.0 - 0.5 * a * 0.25);
                let s = tk - 0.5;
                (v5 + a * s, x5 + v5 * s + 0.5 * a * s * s)
            };
            assert!((v[k] - ve).abs() < 1e-12, "v at {tk}");
            assert!((x[k] - xe).abs() < 1e-12, "x at {tk}");
        }
    }

    /// With u = 0 the rotor in the potential of d(x) = Λ cos(ωx + Φ) conserves
    /// E = ½ J v² − (Λ/ω) sin(ωx + Φ). The energy error of the loop shows RK4's order.
    fn energy_drift(substeps: u32) -> f64 {
        let (j, l, w, p) = (0.0022, 0.1, 0.2, 3.0);
        let plant = RigidRotor {
            inertia: j,
            disturbance: Disturbance::Position(HarmonicSeries::single(l, w, p)),
            initial_position: 0.0,
            initial_velocity: 20.0,
        };
        let r = simulate(
            &plant,
            &Reference::Constant { value: 0.0 },
            SensorConfig::default(),
            &mut OpenLoop,
            &sim(1e-2, 2.0, substeps),
        );
        let x = r.trace.column("position").unwrap();
        let v = r.trace.column("velocity").unwrap();
        let energy = |k: usize| 0.5 * j * v[k] * v[k] - l / w * (w * x[k] + p).sin();
        let e0 = energy(0);
        (0..x.len())
            .map(|k| (energy(k) - e0).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn loop_integration_is_fourth_order() {
        let drifts: Vec<f64> = [1, 2, 4, 8].iter().map(|&m| energy_drift(m)).collect();
        for w in drifts.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!((3.7..4.3).contains(&order), "order {order}: {drifts:?}");
        }
        assert!(drifts[3] < 1e-9);
    }

    #[test]
    fn a_diverging_run_stops_and_says_why() {
        struct Bad;
        impl Controller for Bad {
            fn update(&mut self, s: &Sample) -> f64 {
                if s.t > 0.05 { f64::NAN } else { 0.0 }
            }
            fn telemetry_columns(&self) -> &'static [ColumnSpec] {
                &[]
            }
            fn telemetry(&self, _out: &mut [f64]) {}
        }
        let plant = RigidRotor {
            inertia: 1.0,
            disturbance: Disturbance::None,
            initial_position: 0.0,
            initial_velocity: 0.0,
        };
        let r = simulate(
            &plant,
            &Reference::Constant { value: 0.0 },
            SensorConfig::default(),
            &mut Bad,
            &sim(0.01, 1.0, 1),
        );
        let stop = r.stop.expect("must stop");
        assert!((stop.t - 0.06).abs() < 1e-12);
        assert!(matches!(stop.reason, StopReason::CommandDiverged { u } if u.is_nan()));
        assert_eq!(stop.reason.to_string(), "the command diverged (u = NaN)");
        assert_eq!(r.trace.len(), 7);
    }

    /// With `pieces` dividing the RK4 substeps, the between-sample run takes the plain
    /// run's steps: its samples are the plain run's rows (to the rounding of the piece
    /// boundaries), and it records `pieces` rows an interval.
    #[test]
    fn the_between_sample_run_is_the_plain_run_with_more_rows() {
        let plant = RigidRotor {
            inertia: 0.1,
            disturbance: Disturbance::Position(HarmonicSeries::single(0.2, 3.0, 0.3)),
            initial_position: 0.0,
            initial_velocity: 2.0,
        };
        let reference = Reference::Constant { value: 2.0 };
        let s = sim(1e-3, 0.5, 4);
        let mut a = OpenLoop;
        let plain = simulate(&plant, &reference, SensorConfig::default(), &mut a, &s);
        let mut b = OpenLoop;
        let (r, dense) =
            simulate_between(&plant, &reference, SensorConfig::default(), &mut b, &s, 4);
        assert_eq!(dense.len(), 4 * (plain.trace.len() - 1) + 1);
        let (vp, vd) = (
            plain.trace.column("velocity").unwrap(),
            dense.column("velocity").unwrap(),
        );
        for (k, v) in vp.iter().enumerate() {
            assert!(
                (v - vd[4 * k]).abs() <= 1e-12 * v.abs().max(1.0),
                "sample {k}"
            );
        }
        assert_eq!(r.trace.len(), plain.trace.len());
    }

    #[test]
    fn runs_are_deterministic() {
        let plant = RigidRotor {
            inertia: 0.0022,
            disturbance: Disturbance::Position(HarmonicSeries::single(0.1, 0.2, 3.0)),
            initial_position: 0.0,
            initial_velocity: 20.0,
        };
        let sensor = SensorConfig {
            velocity_noise: 0.01,
            seed: 7,
            ..Default::default()
        };
        let run = || {
            simulate(
                &plant,
                &Reference::Constant { value: 20.0 },
                sensor,
                &mut Constant(0.01),
                &sim(1e-3, 1.0, 4),
            )
        };
        assert_eq!(run(), run());
    }
}
