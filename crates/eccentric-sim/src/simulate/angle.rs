//! The angle-triggered sampled-data loop.
//!
//! A compensator whose [`Controller::trigger`] is [`Trigger::Angle`] is sampled every
//! `Δθ` of shaft rotation, at the angles `θ_k = θ(0) + k Δθ` (computed as `k · Δθ`, so they
//! never drift), and its command is held between samples.
//!
//! ## How a sample lands on its angle: event location in time
//!
//! The plant is integrated in *time*, as in the time-triggered loop, in steps of
//!
//! ```text
//! h = min(τ̂, sample_time) / substeps,    τ̂ = 2Δθ / (v + √(v² + 2 a Δθ))
//! ```
//!
//! (then kept within `[10⁻⁴ sample_time, sample_time]`), where `τ̂` is the time the next
//! `Δθ` takes at the present speed `v` and acceleration `a` (`v/|a|`, the time to stop, if
//! the shaft would stop first; `sample_time` if it neither turns nor accelerates), so that
//! an interval between two samples takes about `substeps` steps whatever the speed, a start
//! from rest included. `sample_time` caps `τ̂` before the division: when an interval takes
//! longer than `sample_time` (a short period `L` at low speed, or a start from rest) a step
//! is `sample_time / substeps`, not `sample_time`. That makes such runs cost a floor of
//! `substeps / sample_time` steps a second whatever `L` (docs/performance.md, "How cost
//! grows"); RK4's accuracy is set by its step, and the rule keeps it.
//!
//! An adaptive integrator (Dormand–Prince, exponential RK4) meets its own tolerance
//! whatever span it is handed, so for it the cap applies after the division:
//! `h = min(τ̂ / 10, max(max_step, sample_time))`, ten spans an interval (the dense
//! trace's points between the samples), each divided as the tolerance requires. At low
//! speed that is up to ten times fewer spans than RK4's rule; the shipped angle-sampled
//! scenarios use Dormand–Prince at rtol 1e-12 and are more accurate for it than with RK4
//! (tested in `tests/repetitive_closed_loop.rs`). `max_step` (the integrator's largest
//! step, `sample_time` unless the scenario sets it) bounds the spans as well as the
//! steps: a span shorter than the solver's own step cuts the step short. At 2 rad/s, where
//! an interval of 10° lasts 87 ms and Dormand–Prince's own step at rtol 1e-12 is about
//! 2 ms, the 1 ms default made every step a span's; `rep-fig5` sets 10 ms and takes 40 466
//! steps instead of 83 144 for the rotor that tracks, 4 328 instead of 20 085 for the one
//! that stalls, as close to tight integrations as they are to one another (tested in
//! `tests/repetitive_closed_loop.rs`). After each step the angle is compared
//! with the next target; when a step crosses it, the crossing instant `t*` is located by
//! Newton's method on `s ↦ θ(t_j + s) − θ_k` (the derivative is the speed), safeguarded by
//! bisection in `[0, h]`, where `θ(t_j + s)` is one integrator step of length `s` from the
//! step's start. The sample is taken at the state of that step: it lies on `θ_k` to
//! `max(1e-12, 8 ε |θ_k|)` rad, and its time and state carry the integrator's own error
//! (RK4: `O(h⁴)` globally; tested against the closed-form solution of a first-order
//! plant). The alternative, integrating with the angle as the independent variable
//! (`dx/dθ = f/ω`), lands exactly but is singular at `ω = 0`, where a rotor starts and
//! where a stalling one ends; event location in time integrates through both.
//!
//! ## Assumption A3
//!
//! The position domain needs the shaft to turn forward. The loop stops, and says why in
//! [`Simulated::stop`], when
//!
//! * the speed becomes negative (the shaft reverses): [`StopReason::Reversed`];
//! * no sample has come for the trigger's `stall_timeout` seconds (the shaft stopped or
//!   crawls): [`StopReason::Stalled`], at exactly `stall_timeout` after the last sample
//!   (the span that would pass that instant ends there). A3 itself only excludes a
//!   reversal; the stall rule is ours, and what it does to Fig. 5 is
//!   `docs/errata.md#rep-7`.
//!
//! A run may start at rest (`v = 0`): the first sample is at `t = 0`, and the command it
//! gives must set the shaft turning. Divergence (a non-finite or too large command or
//! state) and integrator failures stop the run as in the time-triggered loop. A run that
//! reaches `duration` between two samples ends there without a stop; its last row is the
//! last angle sample.
//!
//! ## The dense trace
//!
//! [`super::simulate_dense`] also records the plant at the end of every integration step
//! (and at every sample): the speed *between* samples, where a compensator sampled `L`
//! times a revolution cannot act. A span longer than `sample_time` (possible when
//! `max_step` is above it) gets rows inside it too, at most `sample_time` apart, from the
//! cubic Hermite interpolant of its ends' states and derivatives, so that the trace is as
//! dense as with `sample_time` spans while the integration, and every sample, is the one
//! the run without a dense trace takes (tested against the closed form from rest). Its
//! `velocity_measured` column holds the last sample's measurement.

use super::{Simulated, Simulation, Stop, StopReason, base_columns, base_row, sample_at};
use crate::controller::{Controller, Trigger};
use crate::ode::{Integrator, Solver};
use crate::plant::{Plant, PlantKind};
use crate::reference::Reference;
use crate::sensor::{Sensor, SensorConfig};
use crate::trace::{Record, TimeResponse};

/// How the integration towards the next angle ended.
enum Leg {
    Sample,
    End,
    Stopped(Stop),
}

/// The time the shaft will take to turn `angle` from `(t, x)` at its present speed `v` and
/// acceleration `a` (the positive root of `½ a τ² + v τ = angle`; `v/|a|`, the time to
/// stop, if it will stop first), at most `cap`. `a` is the derivative of the speed along
/// `dx/dt` (`dx = f(t, x, u)`, given), by a forward difference.
#[allow(clippy::too_many_arguments)]
fn step(
    plant: &dyn Plant,
    t: f64,
    x: &[f64],
    v: f64,
    probe: &mut [f64],
    dx: &[f64],
    angle: f64,
    cap: f64,
) -> f64 {
    let delta = 1e-7 * cap;
    for ((p, xi), di) in probe.iter_mut().zip(x).zip(dx.iter()) {
        *p = xi + delta * di;
    }
    let a = (plant.motion(t + delta, probe).1 - v) / delta;
    let disc = v * v + 2.0 * a * angle;
    let tau = if disc >= 0.0 && v + disc.sqrt() > 0.0 {
        2.0 * angle / (v + disc.sqrt())
    } else if v > 0.0 && a < 0.0 {
        v / -a
    } else {
        cap
    };
    if tau.is_finite() && tau > 0.0 {
        tau.min(cap)
    } else {
        cap
    }
}

/// Rows of the dense trace strictly inside a span longer than `spacing`, at most
/// `spacing` apart, from the cubic Hermite interpolant of its two ends' states and
/// derivatives (the plant's right-hand side under the held command): an error of at most
/// `h⁴/384 · max|x⁗|` over a span of `h`, of order 1e-6 rad/s for `rep-fig2`'s rotor in
/// its 10 ms spans at 1 rad/s, where the ripple between the samples it shows is 1e-2 to
/// 1e-1 rad/s (the speed-range table's maximum between the samples agrees with a trace
/// ten times denser to 1.4e-5 and 1.3e-4 relative at 3 and 10 rad/s; tested there).
struct SpanFill<'a> {
    plant: &'a dyn Plant,
    reference: &'a Reference,
    spacing: f64,
    /// The derivative at the span's end.
    dx_end: Vec<f64>,
    /// An interpolated state.
    state: Vec<f64>,
}

impl SpanFill<'_> {
    /// Fills the span from `(t0, x0)`, whose derivative is `dx0`, to `(t1, x1)` under the
    /// held `u`; `known` is the derivative at `(t1, x1)` if the solver holds it.
    #[allow(clippy::too_many_arguments)]
    fn fill(
        &mut self,
        dense: &mut TimeResponse,
        u: f64,
        measured: &crate::sensor::Measured,
        (t0, x0, dx0): (f64, &[f64], &[f64]),
        (t1, x1): (f64, &[f64]),
        known: Option<&[f64]>,
    ) {
        let h = t1 - t0;
        if h.is_nan() || h <= self.spacing {
            return;
        }
        match known {
            Some(d) => self.dx_end.copy_from_slice(d),
            None => self.plant.derivatives(t1, x1, u, &mut self.dx_end),
        }
        let m = (h / self.spacing).ceil();
        let kind = self.plant.kind();
        for j in 1..m as usize {
            let s = j as f64 / m;
            let (s2, s3) = (s * s, s * s * s);
            let (h00, h10) = (2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s);
            let (h01, h11) = (3.0 * s2 - 2.0 * s3, s3 - s2);
            for (i, xi) in self.state.iter_mut().enumerate() {
                *xi = h00 * x0[i] + h10 * h * dx0[i] + h01 * x1[i] + h11 * h * self.dx_end[i];
            }
            let t = t0 + s * h;
            let signals = self.plant.signals(t, &self.state);
            let r = self.reference.at(t).velocity;
            dense.push(base_row(kind, t, &signals, r, u, measured).as_slice());
        }
    }
}

/// Runs an angle-triggered compensator. `dense`, if given, receives the plant at every
/// integration step, and between the ends of a span longer than `sample_time` at most
/// `sample_time` apart (see [`SpanFill`]).
pub(super) fn run<R: Record>(
    plant: &dyn Plant,
    reference: &Reference,
    sensor: SensorConfig,
    controller: &mut dyn Controller,
    sim: &Simulation,
    mut trace: R,
    mut dense: Option<&mut TimeResponse>,
) -> Simulated<R> {
    let (angle, stall_timeout) = match controller.trigger() {
        Trigger::Angle {
            angle,
            stall_timeout,
        } => (angle, stall_timeout),
        Trigger::Time => (f64::NAN, f64::NAN),
    };
    let kind = plant.kind();
    let base = base_columns(kind);
    let mut specs = base.to_vec();
    specs.extend_from_slice(controller.telemetry_columns());
    let telemetry_len = specs.len() - base.len();
    trace.begin(specs, 1024);
    if !(angle > 0.0 && angle.is_finite()) || kind != PlantKind::Velocity {
        return Simulated {
            trace,
            stop: Some(Stop {
                t: 0.0,
                reason: StopReason::AngleSamplingUnavailable,
            }),
        };
    }

    let n = plant.order();
    let mut x = vec![0.0; n];
    plant.initial_state(&mut x);
    let mut sensor = Sensor::new(sensor);
    let (integrator, per_interval) = match sim.integrator {
        Integrator::Rk4 { substeps } => (Integrator::Rk4 { substeps: 1 }, substeps.max(1)),
        adaptive @ (Integrator::DormandPrince { .. } | Integrator::ExponentialRk4 { .. }) => {
            (adaptive, 10)
        }
        // No rotor declares a linear part (its disturbance depends on the angle): the
        // first span stops the run with the integrator's reason.
        Integrator::LinearExact { substeps } => {
            (Integrator::LinearExact { substeps: 1 }, substeps.max(1))
        }
    };
    let mut solver = Solver::new(integrator, n);
    // Only RK4 is stateless between calls: Dormand–Prince carries its step size, so for
    // it the located sample is integrated again from the step's start, as it always was.
    let reuse_trial = matches!(solver, Solver::Rk4 { .. });
    // RK4's steps are capped at `sample_time / substeps` (its accuracy is set by the step);
    // an adaptive solver meets its tolerance within whatever span it is given, so its spans
    // are capped at its own largest step, `max_step` (`sample_time` by default, and never
    // less: a shorter `max_step` only divides the spans).
    let span_max = match sim.integrator {
        Integrator::DormandPrince { max_step, .. }
        | Integrator::ExponentialRk4 { max_step, .. } => max_step.max(sim.sample_time),
        _ => sim.sample_time,
    };
    let cap = if reuse_trial {
        sim.sample_time
    } else {
        span_max * f64::from(per_interval)
    };
    let mut start = vec![0.0; n];
    let mut trial = vec![0.0; n];
    let mut best_state = vec![0.0; n];
    let mut probe = vec![0.0; n];
    let mut dx = vec![0.0; n];
    let mut fill = SpanFill {
        plant,
        reference,
        spacing: sim.sample_time,
        dx_end: vec![0.0; n],
        state: vec![0.0; n],
    };
    let mut row = vec![0.0; base.len() + telemetry_len];
    let limit = sim.divergence_threshold;
    let end = sim.duration;
    let theta0 = plant.signals(0.0, &x).position;
    let mut t = 0.0;
    let mut k: u64 = 0;
    let mut stop = None;

    loop {
        // The sample: sense, compute, record.
        let truth = plant.signals(t, &x);
        let (sample, measured) = sample_at(t, &truth, &mut sensor, reference);
        let setpoint = sample.setpoint;
        let u = controller.update(&sample);
        let (head, tail) = row.split_at_mut(base.len());
        head.copy_from_slice(base_row(kind, t, &truth, setpoint.velocity, u, &measured).as_slice());
        controller.telemetry(tail);
        trace.push(&row);
        if let Some(d) = dense.as_deref_mut() {
            d.push(base_row(kind, t, &truth, setpoint.velocity, u, &measured).as_slice());
        }
        if !u.is_finite() || u.abs() > limit {
            stop = Some(Stop {
                t,
                reason: StopReason::CommandDiverged { u },
            });
            break;
        }
        // The rows of an angle-sampled run follow the speed, which `check` cannot know:
        // the budget is enforced here (issue 11: a fast shaft grew a trace past 3 GB).
        if trace.full() {
            stop = Some(Stop {
                t,
                reason: StopReason::TraceBudget { rows: k + 1 },
            });
            break;
        }

        // Integrate to the next angle.
        let target = theta0 + (k + 1) as f64 * angle;
        let tol = 1e-12f64.max(8.0 * f64::EPSILON * target.abs());
        let t_sample = t;
        let t_stall = t_sample + stall_timeout;
        let mut f = crate::plant::Held { plant, u };
        // The speed at (t, x), carried from one step's end to the next step's start.
        let mut v = truth.velocity;
        // Within the interval the held command, and so the right-hand side, stays: a span
        // after the first starts from the derivative the solver's last stage left at the
        // span's end (the same evaluation, bit for bit, when that stage was at exactly
        // `t`), which saves one evaluation of the plant in seven for Dormand–Prince.
        let mut first_span = true;
        let leg = loop {
            if t >= end {
                break Leg::End;
            }
            match solver.derivative_at_end(t).filter(|_| !first_span) {
                Some(d) => dx.copy_from_slice(d),
                None => plant.derivatives(t, &x, u, &mut dx),
            }
            first_span = false;
            let h = step(plant, t, &x, v, &mut probe, &dx, angle, cap) / f64::from(per_interval);
            // The floor keeps a shaft that coasts to a stop from taking ever shorter steps.
            let h = h.clamp(1e-4 * sim.sample_time, span_max);
            // A stall is declared at exactly `stall_timeout` after the last sample, not at
            // the end of whichever span first passes it (spans are up to `max_step` long).
            let t1 = (t + h).min(end).min(t_stall);
            let h = t1 - t;
            start.copy_from_slice(&x);
            let t0 = t;
            // `dx` is f(t0, start), from `step`: every integration from the step's start
            // begins with it.
            if let Err(e) = solver.advance_with_derivative(&mut f, t0, t1, &mut x, &dx) {
                break Leg::Stopped(Stop {
                    t: t0,
                    reason: StopReason::Integrator(e),
                });
            }
            t = t1;
            if let Some(bad) = x.iter().find(|v| !v.is_finite() || v.abs() > limit) {
                break Leg::Stopped(Stop {
                    t,
                    reason: StopReason::StateDiverged { value: *bad },
                });
            }
            let (position, velocity) = plant.motion(t, &x);
            if position >= target {
                // Locate the crossing in (t0, t1].
                let theta_start = plant.motion(t0, &start).0;
                let (mut lo, mut hi) = (0.0, h);
                let span = position - theta_start;
                let mut s = if span > 0.0 {
                    (h * (target - theta_start) / span).clamp(0.0, h)
                } else {
                    h
                };
                let mut best: Option<(f64, f64)> = None;
                for _ in 0..80 {
                    trial.copy_from_slice(&start);
                    if s > 0.0
                        && solver
                            .advance_with_derivative(&mut f, t0, t0 + s, &mut trial, &dx)
                            .is_err()
                    {
                        break;
                    }
                    let (theta, speed) = plant.motion(t0 + s, &trial);
                    let miss = theta - target;
                    if best.is_none_or(|(_, m)| miss.abs() < m.abs()) {
                        best = Some((s, miss));
                        best_state.copy_from_slice(&trial);
                    }
                    if miss.abs() <= tol {
                        break;
                    }
                    if miss > 0.0 {
                        hi = s;
                    } else {
                        lo = s;
                    }
                    let newton = s - miss / speed;
                    s = if newton.is_finite() && newton > lo && newton < hi {
                        newton
                    } else {
                        0.5 * (lo + hi)
                    };
                    if hi - lo <= 4.0 * f64::EPSILON * t0.abs().max(1e-300) {
                        break;
                    }
                }
                match best {
                    Some((s_best, _)) if reuse_trial => {
                        // RK4 is deterministic and stateless: the best trial is the state
                        // at t0 + s_best.
                        x.copy_from_slice(&best_state);
                        t = t0 + s_best;
                    }
                    _ => {
                        let (s_best, _) = best.unwrap_or((h, 0.0));
                        x.copy_from_slice(&start);
                        if s_best > 0.0 {
                            let _ = solver.advance_with_derivative(
                                &mut f,
                                t0,
                                t0 + s_best,
                                &mut x,
                                &dx,
                            );
                        }
                        t = t0 + s_best;
                    }
                }
                if let Some(d) = dense.as_deref_mut() {
                    fill.fill(d, u, &measured, (t0, &start, &dx), (t, &x), None);
                }
                break Leg::Sample;
            }
            v = velocity;
            if velocity < 0.0 {
                break Leg::Stopped(Stop {
                    t,
                    reason: StopReason::Reversed {
                        t,
                        velocity,
                        position,
                        since_sample: position - (target - angle),
                        sample: k,
                    },
                });
            }
            if let Some(d) = dense.as_deref_mut() {
                let known = solver.derivative_at_end(t);
                fill.fill(d, u, &measured, (t0, &start, &dx), (t, &x), known);
                let s1 = plant.signals(t, &x);
                d.push(base_row(kind, t, &s1, reference.at(t).velocity, u, &measured).as_slice());
            }
            if t >= t_stall {
                break Leg::Stopped(Stop {
                    t,
                    reason: StopReason::Stalled {
                        timeout: stall_timeout,
                        sample: k,
                        sample_time: t_sample,
                        position,
                        target,
                        velocity,
                    },
                });
            }
        };
        match leg {
            Leg::Sample => k += 1,
            Leg::End => break,
            Leg::Stopped(s) => {
                stop = Some(s);
                break;
            }
        }
    }
    Simulated { trace, stop }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::Controller;
    use crate::controller::Sample;
    use crate::disturbance::Disturbance;
    use crate::plant::FirstOrderRotor;
    use crate::simulate::{simulate, simulate_dense};
    use crate::trace::ColumnSpec;

    const DTHETA: f64 = core::f64::consts::TAU / 36.0;

    /// A constant command, sampled by angle.
    struct Hold(f64);
    impl Controller for Hold {
        fn update(&mut self, _s: &Sample) -> f64 {
            self.0
        }
        fn trigger(&self) -> Trigger {
            Trigger::Angle {
                angle: DTHETA,
                stall_timeout: 1.0,
            }
        }
        fn telemetry_columns(&self) -> &'static [ColumnSpec] {
            &[]
        }
        fn telemetry(&self, _out: &mut [f64]) {}
    }

    fn rotor(initial_velocity: f64) -> FirstOrderRotor {
        FirstOrderRotor {
            inertia: 0.1,
            damping: 1.0,
            input_gain: 1.0,
            disturbance_gain: 1.0,
            input_disturbance: Disturbance::None,
            output_disturbance: Disturbance::None,
            initial_position: 0.0,
            initial_velocity,
        }
    }

    fn sim(substeps: u32, duration: f64) -> Simulation {
        Simulation {
            duration,
            sample_time: 0.1,
            integrator: Integrator::Rk4 { substeps },
            divergence_threshold: 1e9,
        }
    }

    /// `θ(t) = w∞ (t − (1 − e^{−10 t})/10)` from rest under a constant command `w∞`: the
    /// instant it reaches `θ`, by Newton's method.
    fn analytic_time(w_inf: f64, theta: f64) -> f64 {
        let mut t = theta / w_inf + 0.1;
        for _ in 0..100 {
            let f = w_inf * (t - (1.0 - (-10.0 * t).exp()) / 10.0) - theta;
            let df = w_inf * (1.0 - (-10.0 * t).exp());
            t -= f / df;
        }
        t
    }

    /// Largest error of the sample instants against the closed form, from rest.
    fn sample_time_error(substeps: u32) -> (f64, f64, usize) {
        let r = simulate(
            &rotor(0.0),
            &Reference::Constant { value: 0.0 },
            SensorConfig::default(),
            &mut Hold(5.0),
            &sim(substeps, 2.0),
        );
        assert!(r.stop.is_none(), "{:?}", r.stop);
        let t = r.trace.t();
        let x = r.trace.column("position").unwrap();
        let mut worst_t: f64 = 0.0;
        let mut worst_x: f64 = 0.0;
        for k in 1..t.len() {
            worst_x = worst_x.max((x[k] - k as f64 * DTHETA).abs());
            worst_t = worst_t.max((t[k] - analytic_time(5.0, k as f64 * DTHETA)).abs());
        }
        (worst_t, worst_x, t.len())
    }

    #[test]
    fn samples_land_on_their_angles_at_the_right_instants() {
        let errors: Vec<(f64, f64, usize)> = [4, 8, 16, 32].map(sample_time_error).to_vec();
        for (et, ex, n) in &errors {
            // Every sample is on its angle, to the location tolerance.
            assert!(*ex <= 1e-11, "angle error {ex}");
            // 2 s from rest at up to 5 rad/s: about 50 samples, the first at t = 0.
            assert!((45..60).contains(n), "{n} samples");
            assert!(*et < 1e-4);
        }
        // The instants carry RK4's fourth-order error.
        for w in errors.windows(2) {
            let order = (w[0].0 / w[1].0).log2();
            assert!((3.6..4.6).contains(&order), "order {order}: {errors:?}");
        }
        assert!(errors[3].0 < 1e-9, "{errors:?}");
    }

    /// A record with a budget stops the run at its last row with the reason, and the
    /// rows before it are the unbudgeted run's; running sums are never stopped.
    #[test]
    fn a_budgeted_trace_stops_the_run_at_its_budget() {
        use crate::trace::{Budgeted, Record, TimeResponse};
        fn run<R: Record>(record: R) -> super::super::Simulated<R> {
            super::super::simulate_into(
                &rotor(0.0),
                &Reference::Constant { value: 0.0 },
                SensorConfig::default(),
                &mut Hold(5.0),
                &sim(8, 2.0),
                record,
            )
        }
        let free = run(Budgeted::new(TimeResponse::default(), usize::MAX));
        assert!(free.stop.is_none());
        let capped = run(Budgeted::new(TimeResponse::default(), 10));
        let stop = capped.stop.expect("must stop");
        assert_eq!(stop.reason, StopReason::TraceBudget { rows: 10 });
        let (free, capped) = (free.trace.into_inner(), capped.trace.into_inner());
        assert_eq!(capped.len(), 10);
        assert_eq!(capped.t(), &free.t()[..10]);
        assert_eq!(stop.t, free.t()[9]);
        let streamed = crate::metrics::streaming::Streamed::new(
            std::iter::empty(),
            crate::metrics::streaming::Rows::All,
        );
        assert!(run(Budgeted::new(streamed, 10)).stop.is_none());
    }

    #[test]
    fn a_reversing_shaft_stops_the_run_and_says_so() {
        let r = simulate(
            &rotor(3.0),
            &Reference::Constant { value: 0.0 },
            SensorConfig::default(),
            &mut Hold(-5.0),
            &sim(10, 5.0),
        );
        let stop = r.stop.expect("must stop");
        assert!(
            matches!(stop.reason, StopReason::Reversed { .. }),
            "{}",
            stop.reason
        );
        assert!(stop.violates_a3());
        assert!(
            stop.reason
                .to_string()
                .starts_with("assumption A3 violated: the shaft reversed at t = 0.04")
        );
        // ω(t) = −5 + 8 e^{−10t} crosses zero at t = ln(8/5)/10 = 47 ms.
        let t0 = (8.0f64 / 5.0).ln() / 10.0;
        assert!(stop.t > t0 && stop.t < t0 + 2e-3, "{} vs {t0}", stop.t);
    }

    #[test]
    fn a_stalling_shaft_stops_after_the_timeout() {
        // u = 0 from 5 rad/s: the shaft coasts 0.5 rad, not reaching the third angle.
        let r = simulate(
            &rotor(5.0),
            &Reference::Constant { value: 0.0 },
            SensorConfig::default(),
            &mut Hold(0.0),
            &sim(10, 5.0),
        );
        let stop = r.stop.expect("must stop");
        let StopReason::Stalled {
            timeout, sample, ..
        } = &stop.reason
        else {
            panic!("{}", stop.reason)
        };
        assert_eq!((*timeout, *sample), (1.0, 2));
        assert!(stop.violates_a3());
        assert!(stop.reason.to_string().starts_with(
            "assumption A3 violated: the shaft stalled: no angle sample for 1 s after sample 2 at t = "
        ));
        assert_eq!(r.trace.len(), 3, "samples at 0, Δθ, 2Δθ");
        let t = r.trace.t();
        // At the timeout itself, not at the end of the span that passes it.
        assert!(
            (stop.t - t[2] - 1.0).abs() <= 1e-12,
            "{} after {}",
            stop.t,
            t[2]
        );
    }

    /// Spans longer than `sample_time` (`max_step` above it) get interpolated rows: from
    /// rest under a constant command the speed is `w∞ (1 − e^{−10 t})`, and every dense row
    /// is within the cubic Hermite bound `h⁴/384 · max|v⁗|` (`v⁗ ≤ 10⁴ w∞`) of it, while
    /// the rows at the samples are those of the run without a dense trace.
    #[test]
    fn long_spans_are_filled_by_their_hermite_interpolant() {
        let w_inf = 5.0;
        let s = Simulation {
            duration: 2.0,
            sample_time: 1e-3,
            integrator: Integrator::DormandPrince {
                rtol: 1e-12,
                atol: 1e-13,
                max_step: 0.02,
            },
            divergence_threshold: 1e9,
        };
        let reference = Reference::Constant { value: 0.0 };
        let plain = simulate(
            &rotor(0.0),
            &reference,
            SensorConfig::default(),
            &mut Hold(w_inf),
            &s,
        );
        let (r, dense) = simulate_dense(
            &rotor(0.0),
            &reference,
            SensorConfig::default(),
            &mut Hold(w_inf),
            &s,
        );
        let dense = dense.expect("angle-triggered");
        assert_eq!(r.trace.column("velocity"), plain.trace.column("velocity"));
        assert_eq!(r.trace.t(), plain.trace.t());
        let (t, v) = (dense.t(), dense.column("velocity").unwrap());
        assert!(
            t.windows(2)
                .all(|w| w[1] > w[0] && w[1] - w[0] <= 1e-3 + 1e-12)
        );
        // Spans of up to 20 ms (τ̂/10 at 0.87 rad/s and below): the interpolant's bound.
        let bound = 0.02f64.powi(4) / 384.0 * 1e4 * w_inf + 1e-9;
        let worst = t
            .iter()
            .zip(v)
            .map(|(t, v)| (v - w_inf * (1.0 - (-10.0 * t).exp())).abs())
            .fold(0.0, f64::max);
        assert!(worst <= bound, "{worst:e} against {bound:e}");
        assert!(dense.len() > 1900, "{} rows in 2 s", dense.len());
    }

    #[test]
    fn the_dense_trace_fills_the_intervals() {
        let (r, dense) = simulate_dense(
            &rotor(10.0),
            &Reference::Constant { value: 10.0 },
            SensorConfig::default(),
            &mut Hold(10.0),
            &sim(10, 1.0),
        );
        let dense = dense.expect("angle-triggered");
        let (t, td) = (r.trace.t(), dense.t());
        assert!(td.windows(2).all(|w| w[1] > w[0]));
        // About `substeps` steps an interval, and every sample instant is in it.
        let per = dense.len() as f64 / r.trace.len() as f64;
        assert!((8.0..12.0).contains(&per), "{per}");
        for tk in t {
            assert!(td.iter().any(|x| x == tk));
        }
        // Constant speed: Δθ/ω between samples.
        for w in t.windows(2) {
            assert!((w[1] - w[0] - DTHETA / 10.0).abs() < 1e-9);
        }
    }
}
