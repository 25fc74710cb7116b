//! Wu, She & Cai, *Elimination of position-dependent disturbances in constant-speed-
//! rotation control systems — a nonlinear repetitive control approach*: the designs of
//! Section 3, the simulations of Section 4 (Figs. 2–5), and a speed-range study the paper
//! does not give.
//!
//! Every number is measured here from the scenarios `rep-fig2` … `rep-fig5` and from
//! runs derived from them (the same plant, disturbance and compensators, at other speeds
//! or start conditions).

use super::Collector as Ctx;
use super::{
    Figure, Measured, Results, ScenarioResult, Section, figure_path, find_run, report_file,
};
use crate::claim::{ClaimSpec, Criterion, Measurement, Observation, percent};
use eccentric::repetitive::{InnerLoop, IntervalModel, RepetitiveConfig};
use eccentric_design::repetitive::k1::{ControlPenalty, K1Design, design_k1};
use eccentric_design::repetitive::k2::{K2Design, Weight, sensitivity, weighted_sensitivity};
use eccentric_design::repetitive::loop_poles::loop_radius;
use eccentric_sim::controller::{Controller, Sample, Trigger};
use eccentric_sim::disturbance::{Disturbance, HarmonicSeries};
use eccentric_sim::plant::FirstOrderRotor;
use eccentric_sim::plot::{PanelPlot, Series};
use eccentric_sim::reference::Reference;
use eccentric_sim::scenario::{ControllerKind, ControllerSpec, PlantSpec, Run, Scenario};
use eccentric_sim::simulate::{Simulated, Simulation, StopReason, simulate, simulate_dense};
use eccentric_sim::trace::{ColumnSpec, TimeResponse};
use rayon::prelude::*;
use std::f64::consts::TAU;
use std::fmt::Write as _;
use std::ops::Range;
use std::sync::{Arc, Mutex, OnceLock, PoisonError};

const FIG2: &str = "rep-fig2";
const FIG3: &str = "rep-fig3";
const FIG4: &str = "rep-fig4";
const FIG5: &str = "rep-fig5";
/// The scenarios this section reads.
pub(super) const SCENARIOS: &[&str] = &[FIG2, FIG3, FIG4, FIG5];
const PAPER: &str = "Wu Min, She Jinhua and Cai Zixing, “Elimination of position-dependent disturbances in constant-speed-rotation control systems — a nonlinear repetitive control approach”, Control Theory & Applications (1999)";

/// The speeds of the speed-range table (rad/s).
pub(crate) const TABLE_SPEEDS: &[f64] = &[
    1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0, 60.0,
    70.0, 80.0, 100.0,
];

/// Revolutions at speed before the disturbance is switched in, in the table's runs.
const SETTLE_REVS: f64 = 2.0;
/// Revolutions after the switch-in, in the table's runs.
pub(crate) const RUN_REVS: usize = 20;
/// "Rejected": every later revolution's largest error at the samples below this fraction
/// of the uncompensated error at that speed.
const REJECTED: f64 = 0.01;
/// "Reached" a new speed: the error at a sample within this fraction of it.
const REACHED: f64 = 0.01;
/// "Settled" after a start from rest: every later revolution's largest error at the
/// samples below this fraction of the speed.
const REST_SETTLED: f64 = 1e-3;
/// "Settled" after a step: the error within this fraction of the step for good.
const SETTLING: f64 = 0.02;
/// The samples over which the linear design's growth a sample is averaged (Fig. 4).
const GROWTH_SAMPLES: usize = 8;
/// The speeds (rad/s) at which the paper finds the linear design unstable (Fig. 4) …
const LINEAR_UNSTABLE: &[f64] = &[8.0];
/// … and stable (Fig. 3, the levels of the Fig. 2 profile).
const LINEAR_STABLE: &[f64] = &[20.0, 30.0, 40.0];
/// The band of table speeds (rad/s) the nonlinear design must track from rest in: Fig. 5's
/// 2 rad/s to Fig. 2's 40.
const TRACK_BAND: [f64; 2] = [2.0, 40.0];
/// The band of table speeds (rad/s) it is claimed to reject (21) in.
const REJECT_BAND: [f64; 2] = [4.0, 40.0];

/// `value ≤ limit` (on a [`Observation::Relative`], `≤ limit · |target|`), with `{high}`
/// in `rule` where the limit is printed.
fn at_most(limit: f64, rule: &'static str) -> Criterion {
    Criterion::InRange {
        low: f64::NEG_INFINITY,
        high: limit,
        rule: rule.into(),
    }
}

/// `value < bound` (on a [`Observation::Relative`], `< bound · |target|`), with `{bound}`
/// in `rule` where it is printed.
fn below(bound: f64, rule: &'static str) -> Criterion {
    Criterion::Below {
        bound,
        rule: rule.into(),
    }
}

/// `value < target` on an [`Observation::Relative`] of two measured quantities (a cost
/// against K2 = 0's, a speed against another design's): [`below`] with the target itself
/// as the bound, nothing of its own to print.
fn below_target(rule: &'static str) -> Criterion {
    below(1.0, rule)
}

/// `value ≤ target` on an [`Observation::Relative`], as [`below_target`].
fn at_most_target(rule: &'static str) -> Criterion {
    at_most(1.0, rule)
}

/// `value > bound`, with `{bound}` in `rule` where it is printed.
fn above(bound: f64, rule: &'static str) -> Criterion {
    Criterion::Above {
        bound,
        rule: rule.into(),
    }
}

/// A fact the measuring code looks for on the runs.
fn seen(rule: &'static str) -> Criterion {
    Criterion::Observed { rule: rule.into() }
}

/// `part` at each of the observations of an [`Observation::Each`] (every speed level,
/// every transient), and at one at least.
fn at_every(part: Criterion) -> Criterion {
    Criterion::Every {
        count: None,
        part: Box::new(part),
    }
}

/// A [`Criterion::All`].
fn all_of(parts: Vec<Criterion>, joiner: &'static str) -> Criterion {
    Criterion::All { parts, joiner }
}

/// A measurement of the parts of an [`all_of`], one observation each.
fn observed(parts: Vec<Observation>, ours: String) -> Measured<Measurement> {
    Ok(Measurement {
        observation: Observation::Each(parts),
        ours,
    })
}

/// `specs`, none measured, for `why`.
fn unmeasured_all(ctx: &mut Ctx<'_>, specs: impl IntoIterator<Item = ClaimSpec>, why: &str) {
    for spec in specs {
        ctx.claims.push(spec.judge(Err(why.to_owned())));
    }
}

/// A speed in a statement: the scenario's, where it could be read.
fn speed_text(w: Option<f64>) -> String {
    w.map_or("the scenario's speed".into(), |w| format!("{w} rad/s"))
}

/// A constant command sampled by angle: the rotor held open loop by the torque `D ω`.
struct Holding {
    u: f64,
    angle: f64,
}

impl Controller for Holding {
    fn update(&mut self, _s: &Sample) -> f64 {
        self.u
    }
    fn trigger(&self) -> Trigger {
        Trigger::Angle {
            angle: self.angle,
            stall_timeout: 2.0,
        }
    }
    fn telemetry_columns(&self) -> &'static [ColumnSpec] {
        &[]
    }
    fn telemetry(&self, _out: &mut [f64]) {}
}

/// How far past a sample's angle the shaft must be for a sample to count as taken after
/// it (rad): far above the rounding with which a sample lands on its angle and the switch
/// time on a sample (≈ 1e-12 rad in the table's runs), far below an interval `Δθ`.
const ANGLE_ROUNDING: f64 = 1e-9;

/// Row ranges of successive whole revolutions after a switch at `t_on`, anchored on the
/// angle: each range holds the `L` samples taken at the ends of one turn's intervals, the
/// first turn starting at the shaft angle `θ(t_on)`.
///
/// The angle, not the time, decides where the first turn starts because a switch-in is
/// often meant to land on a sample: the table's runs switch the disturbance in at
/// `t_on = 2 · 2π/ω`, when sample `2L` reaches `4π`, but the event location puts that
/// sample on `t_on` only to rounding (±1e-13 s), on one side at one speed and on the
/// other at the next. A sample at the switch's angle sees nothing of it (the disturbance
/// acts over the interval that follows), so it closes the turn before; the first turn
/// after the switch is the next `L` samples, whichever side of `t_on` the sample landed.
/// `θ(t_on)` is read between the samples around `t_on`; a sample within
/// [`ANGLE_ROUNDING`] of it counts as the switch's own.
pub(crate) fn revolutions(trace: &TimeResponse, t_on: f64) -> Vec<Range<usize>> {
    let t = trace.t();
    let Some(x) = trace.column("position") else {
        return Vec::new();
    };
    let Some(after) = t.iter().position(|&tt| tt >= t_on) else {
        return Vec::new();
    };
    let theta_on = match after.checked_sub(1) {
        Some(j) if t[after] > t[j] => {
            x[j] + (x[after] - x[j]) * ((t_on - t[j]) / (t[after] - t[j])).clamp(0.0, 1.0)
        }
        _ => x[after],
    };
    let from = after.saturating_sub(1);
    let Some(first) = x[from..]
        .iter()
        .position(|&xi| xi > theta_on + ANGLE_ROUNDING)
        .map(|k| from + k)
    else {
        return Vec::new();
    };
    let x0 = x[first];
    let mut out = Vec::new();
    let mut start = first;
    let mut m = 1.0;
    for (i, xi) in x.iter().enumerate().skip(first) {
        if *xi >= x0 + m * TAU - ANGLE_ROUNDING {
            out.push(start..i);
            start = i;
            m += 1.0;
        }
    }
    out
}

fn max_abs(col: &[f64], r: Range<usize>) -> f64 {
    col.get(r)
        .unwrap_or(&[])
        .iter()
        .fold(0.0, |m, v| m.max(v.abs()))
}

/// Largest `|error|` of a trace between two instants (both included).
fn max_error_between(trace: &TimeResponse, t0: f64, t1: f64) -> f64 {
    let t = trace.t();
    let e = trace.column("error").unwrap_or(&[]);
    t.iter()
        .zip(e)
        .filter(|(tt, _)| **tt >= t0 && **tt <= t1)
        .fold(0.0, |m, (_, v)| m.max(v.abs()))
}

/// The disturbance active from `t = 0`.
fn always(d: &Disturbance) -> Disturbance {
    match d {
        Disturbance::SwitchedPosition { series, .. } => Disturbance::Position(series.clone()),
        other => other.clone(),
    }
}

/// The series of a position disturbance.
fn series_of(d: &Disturbance) -> Option<&HarmonicSeries> {
    match d {
        Disturbance::SwitchedPosition { series, .. } | Disturbance::Position(series) => {
            Some(series)
        }
        Disturbance::None | Disturbance::Time { .. } => None,
    }
}

/// `d` switched in at `start`, its amplitudes scaled by `scale`.
fn switched_at(d: &Disturbance, start: f64, scale: f64) -> Disturbance {
    match series_of(d) {
        Some(s) => {
            let mut series = s.clone();
            for h in &mut series.harmonics {
                h.amplitude *= scale;
            }
            Disturbance::SwitchedPosition { series, start }
        }
        None => Disturbance::None,
    }
}

/// `max_θ |dv1/dθ|`, on a fine grid.
fn max_slope(s: &HarmonicSeries) -> f64 {
    (0..20_000)
        .map(|k| s.slope(TAU * k as f64 / 20_000.0 / s.frequency).abs())
        .fold(0.0, f64::max)
}

/// `min_θ v1(θ)`, on a fine grid.
fn min_value(s: &HarmonicSeries) -> f64 {
    (0..20_000)
        .map(|k| s.value(TAU * k as f64 / 20_000.0 / s.frequency))
        .fold(f64::INFINITY, f64::min)
}

/// The between-sample ripple a held command leaves: over an interval `τ = Δθ/ω` the
/// torque changes by `≈ (dv1/dθ) ω t`; a command that brings the speed back to the
/// reference at both ends leaves the parabola `(B_v/J)(dv1/dθ) ω τ²/8` in between, at
/// most `(B_v/J) max|dv1/dθ| Δθ²/(8 ω)`. `slope` is [`max_slope`] of the disturbance,
/// computed once by the caller (60 000 `sin`s; the table asks at each of its speeds).
fn between_estimate(plant: &FirstOrderRotor, slope: f64, dtheta: f64, w: f64) -> f64 {
    plant.disturbance_gain / plant.inertia * slope * dtheta * dtheta / (8.0 * w)
}

/// The uncompensated speed error at `speed`: the rotor held by the constant torque `D ω`
/// under the disturbance, in its periodic steady state, at the angle samples and between
/// them. `None` if the disturbance stalls or reverses the rotor.
pub(crate) fn uncompensated(
    plant: &FirstOrderRotor,
    disturbance: &Disturbance,
    speed: f64,
    angle: f64,
    sim: &Simulation,
) -> Option<(f64, f64)> {
    let mut p = plant.clone();
    p.initial_velocity = speed;
    p.initial_position = 0.0;
    p.input_disturbance = always(disturbance);
    let rev = TAU / speed;
    let mut s = *sim;
    s.duration = (8.0 * rev).max(2.0) + 1.5 * rev;
    let mut c = Holding {
        u: p.holding_command(speed),
        angle,
    };
    let (r, dense) = simulate_dense(
        &p,
        &Reference::Constant { value: speed },
        Default::default(),
        &mut c,
        &s,
    );
    if r.stop.is_some() {
        return None;
    }
    let revs = revolutions(&r.trace, 0.0);
    let last = revs.last()?.clone();
    let t = r.trace.t();
    let at_samples = max_abs(r.trace.column("error")?, last.clone());
    let between = max_error_between(dense.as_ref()?, t[last.start], t[last.end]);
    Some((at_samples, between))
}

/// One cell of the speed-range table.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Cell {
    /// Why the disturbance run stopped, if it did.
    pub stop: Option<StopReason>,
    /// Stable: completed, and the last revolution's error not above the first's.
    pub stable: bool,
    /// Largest |e| at the samples over the last revolution (rad/s).
    pub residual: f64,
    /// Largest |e| between the samples over the last revolution (rad/s).
    pub between: f64,
    /// Revolutions after the switch-in from which every revolution's error at the
    /// samples is below [`REJECTED`] of the uncompensated error.
    pub revs_to_reject: Option<usize>,
    /// Largest |e| at the samples in the first revolution after the switch-in.
    pub first_rev: f64,
    /// Started from rest without disturbance: the revolution from which every later one
    /// has its largest error at the samples below [`REST_SETTLED`] of the speed (`None`:
    /// never, or the run stopped).
    pub from_rest: Option<usize>,
    /// Why the run from rest stopped, if it did.
    pub from_rest_stop: Option<StopReason>,
}

/// `controller` at the constant `speed` from a flying start (plant and compensator at
/// rest at the speed); the disturbance, scaled, is switched in after [`SETTLE_REVS`]
/// revolutions. Returns the run, its dense trace and the switch-in time.
pub(crate) fn table_run(
    plant: &FirstOrderRotor,
    disturbance: &Disturbance,
    controller: &ControllerSpec,
    speed: f64,
    revs_after: usize,
    sim: &Simulation,
) -> (Simulated, Option<TimeResponse>, f64) {
    let rev = TAU / speed;
    let t_on = SETTLE_REVS * rev;
    let mut p = plant.clone();
    p.initial_velocity = speed;
    p.initial_position = 0.0;
    p.input_disturbance = switched_at(disturbance, t_on, 1.0);
    let mut s = *sim;
    s.duration = t_on + (revs_after as f64 + 0.5) * rev;
    let mut c = controller.kind.build();
    let (r, dense) = simulate_dense(
        &p,
        &Reference::Constant { value: speed },
        Default::default(),
        c.as_mut(),
        &s,
    );
    (r, dense, t_on)
}

/// Revolutions a run from rest lasts.
const REST_REVS: f64 = 8.0;

/// `controller` from rest to the constant `speed`, without disturbance, for
/// [`REST_REVS`] revolutions.
fn from_rest_run(
    plant: &FirstOrderRotor,
    controller: &ControllerSpec,
    speed: f64,
    sim: &Simulation,
) -> Simulated {
    let mut p = plant.clone();
    p.initial_velocity = 0.0;
    p.initial_position = 0.0;
    p.input_disturbance = Disturbance::None;
    p.output_disturbance = Disturbance::None;
    let mut s = *sim;
    s.duration = REST_REVS * TAU / speed + 0.5;
    let mut c = controller.kind.build();
    simulate(
        &p,
        &Reference::Constant { value: speed },
        Default::default(),
        c.as_mut(),
        &s,
    )
}

/// Evaluates a table cell from the disturbance run and the run from rest.
pub(crate) fn cell(
    result: &Simulated,
    dense: Option<&TimeResponse>,
    t_on: f64,
    uncompensated: f64,
    rest: &Simulated,
    speed: f64,
) -> Cell {
    let trace = &result.trace;
    let revs = revolutions(trace, t_on);
    let e = trace.column("error").unwrap_or(&[]);
    let t = trace.t();
    let per_rev: Vec<f64> = revs.iter().map(|r| max_abs(e, r.clone())).collect();
    let residual = per_rev.last().copied().unwrap_or(f64::NAN);
    let first_rev = per_rev.first().copied().unwrap_or(f64::NAN);
    let between = match (revs.last(), dense) {
        (Some(r), Some(d)) => max_error_between(d, t[r.start], t[r.end]),
        _ => f64::NAN,
    };
    let stop = result.stop.as_ref().map(|s| s.reason.clone());
    let stable = stop.is_none() && residual.is_finite() && residual <= first_rev.max(1e-12);
    let threshold = REJECTED * uncompensated;
    let revs_to_reject = if stop.is_none() {
        (0..per_rev.len())
            .find(|&n| per_rev[n..].iter().all(|&x| x < threshold))
            .map(|n| n + 1)
    } else {
        None
    };
    let rest_e = rest.trace.column("error").unwrap_or(&[]);
    let rest_per: Vec<f64> = revolutions(&rest.trace, 0.0)
        .into_iter()
        .map(|r| max_abs(rest_e, r))
        .collect();
    let from_rest = if rest.stop.is_none() && rest_per.len() as f64 >= REST_REVS - 1.0 {
        (0..rest_per.len())
            .find(|&n| rest_per[n..].iter().all(|&x| x < REST_SETTLED * speed))
            .map(|n| n + 1)
    } else {
        None
    };
    Cell {
        stop,
        stable,
        residual,
        between,
        revs_to_reject,
        first_rev,
        from_rest,
        from_rest_stop: rest.stop.as_ref().map(|s| s.reason.clone()),
    }
}

/// The values of a pure function of a fraction, each computed once though asked for from
/// several threads: a thread that asks for a value being computed waits for it.
struct Memo<T> {
    cells: Mutex<Vec<(u64, Arc<OnceLock<T>>)>>,
}

impl<T> Default for Memo<T> {
    fn default() -> Self {
        Memo {
            cells: Mutex::new(Vec::new()),
        }
    }
}

impl<T: Clone> Memo<T> {
    /// `f(x)`, computed on the first call for `x` (by its bits).
    fn get(&self, x: f64, f: impl FnOnce(f64) -> T) -> T {
        let cell = {
            let mut cells = self.cells.lock().unwrap_or_else(PoisonError::into_inner);
            match cells.iter().find(|(k, _)| *k == x.to_bits()) {
                Some((_, cell)) => Arc::clone(cell),
                None => {
                    let cell = Arc::new(OnceLock::new());
                    cells.push((x.to_bits(), Arc::clone(&cell)));
                    cell
                }
            }
        };
        cell.get_or_init(|| f(x)).clone()
    }
}

/// Bisection steps for the largest survived fraction of a disturbance.
const BISECTIONS: usize = 12;

/// The largest fraction in `[0, 1]` of a disturbance for which `survives` holds (1 if the
/// whole is survived), by [`BISECTIONS`] bisection steps.
fn largest_fraction(survives: &(dyn Fn(f64) -> bool + Sync)) -> f64 {
    if survives(1.0) {
        return 1.0;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        if survives(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The scenario's first-order plant.
fn first_order(s: &Scenario) -> Result<&FirstOrderRotor, String> {
    match &s.plant {
        PlantSpec::FirstOrder(p) => Ok(p),
        _ => Err(format!("scenario `{}` has no first_order plant", s.name)),
    }
}

/// The repetitive configuration of a controller spec.
fn repetitive_config(c: &ControllerSpec) -> Result<&RepetitiveConfig<f64, Vec<f64>>, String> {
    match &c.kind {
        ControllerKind::Repetitive { config, .. } => Ok(config),
        _ => Err(format!("controller `{}` is not repetitive", c.name)),
    }
}

/// The spec with the nonlinear inner loop switched to the exact interval model.
fn with_exact_interval(c: &ControllerSpec) -> Result<ControllerSpec, String> {
    let ControllerKind::Repetitive {
        config,
        stall_timeout,
        design,
    } = &c.kind
    else {
        return Err(format!("controller `{}` is not repetitive", c.name));
    };
    let mut p = config.params().clone();
    let InnerLoop::Nonlinear { min_speed, .. } = p.inner_loop else {
        return Err(format!("controller `{}` is not nonlinear", c.name));
    };
    p.inner_loop = InnerLoop::Nonlinear {
        interval: IntervalModel::Exact,
        min_speed,
    };
    let config = RepetitiveConfig::new(p).map_err(|e| e.to_string())?;
    Ok(ControllerSpec {
        name: format!("{}_exact", c.name),
        kind: ControllerKind::Repetitive {
            config,
            stall_timeout: *stall_timeout,
            design: design.clone(),
        },
    })
}

fn sci(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2e}")
    } else {
        "—".into()
    }
}

/// What stopped a run, briefly.
fn stop_word(reason: &StopReason) -> &'static str {
    match reason {
        StopReason::Reversed { .. } => "reversed",
        StopReason::Stalled { .. } => "stalled",
        _ => "diverged",
    }
}

/// A level of a steps reference: `[start, end)` and its speed.
fn levels(reference: &Reference, duration: f64) -> Vec<(f64, f64, f64)> {
    match reference {
        Reference::Steps { initial, steps } => {
            let mut out = Vec::new();
            let mut start = 0.0;
            let mut value = *initial;
            for &(t, v) in steps {
                out.push((start, t, value));
                start = t;
                value = v;
            }
            out.push((start, duration, value));
            out
        }
        Reference::Constant { value } => vec![(0.0, duration, *value)],
        _ => Vec::new(),
    }
}

pub(super) fn section(results: &Results) -> Section {
    let mut ctx = Ctx {
        results,
        claims: Vec::new(),
        figures: Vec::new(),
        notes: [
            include_str!("../notes/repetitive/01-sample-angle.md"),
            include_str!("../notes/repetitive/02-inner-loop.md"),
            include_str!("../notes/repetitive/03-outer-loop.md"),
            include_str!("../notes/repetitive/04-linear-design.md"),
            include_str!("../notes/repetitive/05-angle-sampling.md"),
            include_str!("../notes/repetitive/06-initial-conditions.md"),
        ]
        .map(|n| n.trim_end().to_owned())
        .into(),
    };
    design_claims(&mut ctx);
    fig2_claims(&mut ctx);
    fig3_claims(&mut ctx);
    fig4_claims(&mut ctx);
    fig5_claims(&mut ctx);
    table_claims(&mut ctx);
    Section {
        title: "Position-domain nonlinear repetitive control (Wu, She & Cai) — Sections 3–4, Figs. 2–5, and a speed-range study".into(),
        paper: PAPER.into(),
        scenarios: SCENARIOS.iter().map(|s| (*s).to_owned()).collect(),
        claims: ctx.claims,
        figures: ctx.figures,
        notes: ctx.notes,
    }
}

/// The claims of Sections 3.2.1–3.2.2 (and one beyond them), declared once.
fn design_specs() -> [ClaimSpec; 3] {
    [
        ClaimSpec {
            source: "Sec. 3.2.1, eqs. (12)–(15)".into(),
            statement: "K1 = 1 + (1 − λ)K̄1 with K̄1 of degree q = 11 minimising J1 for ρ = 1 \
                        meets the ripple-free conditions"
                .into(),
            paper: "finite error and control sequences for a step (no coefficients printed)".into(),
            criterion: all_of(
                vec![
                    at_most(1e-8, "error zero (≤ {high:e} rad/s) from sample q + 2 on"),
                    at_most(1e-8, "ũ constant (≤ {high:e}) from q + 1 on"),
                ],
                " and ",
            ),
        },
        ClaimSpec {
            source: "Sec. 3.2.2, eq. (19); Sec. 4".into(),
            statement: "with W̃ = 1, min ‖W̃(1 − λK2)‖∞ over stable K2 is 1, at K2 = 0".into(),
            paper: "W̃ = 1 used (value not printed; 1 by the maximum modulus principle, \
                    docs/errata.md#rep-4)"
                .into(),
            criterion: all_of(
                vec![
                    at_most(1e-6, "|value − 1| ≤ {high:e}"),
                    at_most(1e-6, "every |c_k| ≤ {high:e}"),
                ],
                " and ",
            ),
        },
        ClaimSpec {
            source: "beyond the paper: eq. (19) with a low-pass W̃".into(),
            statement: "a low-pass W̃ = (1 − a)/(1 − aλ) gives a K2 that beats K2 = 0 on J2, \
                        with feedback within the revolution"
                .into(),
            paper: "only W̃ = 1 is used".into(),
            criterion: all_of(
                vec![
                    below_target("J2 below K2 = 0's"),
                    at_most(
                        1e-4,
                        "within {high:e} of the analytic optimum |W̃(λ = 0)| = 1 − a",
                    ),
                ],
                " and ",
            ),
        },
    ]
}

/// Sections 3.2.1–3.2.2: the K1 and K2 designs of the scenarios.
fn design_claims(ctx: &mut Ctx<'_>) {
    let [k1_spec, k2_spec, lowpass_spec] = design_specs();
    let measured = k1_step(ctx.results).map(|step| {
        ctx.notes.push(k1_printed_note(&step.k1));
        k1_measurement(&step)
    });
    ctx.claims.push(k1_spec.judge(measured));
    ctx.claims.push(k2_spec.judge(k2_unit_weight(ctx.results)));
    match lowpass_design(ctx.results) {
        Err(why) => ctx.claims.push(lowpass_spec.judge(Err(why))),
        Ok(d) => {
            let curves = Sensitivities::of(&d);
            ctx.claims
                .push(lowpass_spec.judge(lowpass_measurement(&d, &curves)));
            lowpass_figure(ctx, &d, curves);
        }
    }
}

/// The designed K1 and what the simulated step of the exact-interval loop shows of it.
struct K1Step {
    /// The K1 design of `rep-fig2`'s nonlinear compensator.
    k1: K1Design,
    /// The degree q of K̄1.
    q: usize,
    /// Largest |e| from sample q + 2 on (rad/s).
    err_after: f64,
    /// Largest |ũ − 20| from sample q + 1 on (rad/s).
    ut_moves: f64,
    /// Largest difference of the first q + 2 error samples from 10·(1 − λK̄1) (rad/s).
    e_matches: f64,
}

/// The ripple-free conditions in the simulator: the exact-interval loop, from a flying
/// start at 10 rad/s, stepped to 20 rad/s, no disturbance.
fn k1_step(results: &Results) -> Result<K1Step, String> {
    let (res, _) = find_run(results, FIG2, "nonlinear")?;
    let spec = res
        .scenario
        .controller("nonlinear")
        .ok_or("no controller `nonlinear`")?;
    let ControllerKind::Repetitive { design, .. } = &spec.kind else {
        return Err("`nonlinear` is not repetitive".into());
    };
    let k1 = design.k1.clone().ok_or("K1 was given, not designed")?;
    let exact = with_exact_interval(spec)?;
    let plant = first_order(&res.scenario)?;
    let mut p = plant.clone();
    p.input_disturbance = Disturbance::None;
    p.initial_velocity = 10.0;
    let mut sim = res.scenario.simulation;
    sim.duration = 1.5;
    sim.integrator = eccentric_sim::ode::Integrator::Rk4 { substeps: 40 };
    let mut c = exact.kind.build();
    let r = simulate(
        &p,
        &Reference::Constant { value: 20.0 },
        Default::default(),
        c.as_mut(),
        &sim,
    );
    if let Some(s) = r.stop {
        return Err(s.reason.to_string());
    }
    let e = r.trace.column("error").ok_or("no error column")?;
    let ut = r.trace.column("u_tilde").ok_or("no u_tilde column")?;
    let q = k1.k1_bar.len() - 1;
    let err_after = max_abs(e, q + 2..e.len());
    let ut_moves = ut[q + 1..]
        .iter()
        .fold(0.0f64, |m, x| m.max((x - 20.0).abs()));
    let e_matches = e[..q + 2]
        .iter()
        .zip(&k1.error)
        .fold(0.0f64, |m, (a, b)| m.max((a - 10.0 * b).abs()));
    Ok(K1Step {
        k1,
        q,
        err_after,
        ut_moves,
        e_matches,
    })
}

/// Coefficients to four decimals, comma-separated.
fn coefficients(k: &[f64]) -> String {
    k.iter()
        .map(|k| format!("{k:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The note on how eq. (14) is read: what the printed form would have designed instead.
fn k1_printed_note(k1: &K1Design) -> String {
    let q = k1.k1_bar.len() - 1;
    let printed = design_k1(q, 1.0, ControlPenalty::Printed).ok();
    format!(
        "Eq. (14) prints Δũ = 1 − λ + (1 − λ)²K̄1 = (1 − λ)K1; on the linearised plant \
         ũ = K1 r, so for a step Δũ = (1 − λ)ũ = K1 = 1 + (1 − λ)K̄1. We read J1 (15) as \
         penalising the step-response error samples e_i and the command increments \
         Δũ_i = coefficients of K1 (`k1_penalty = \"step_increments\"`, used \
         throughout). The printed form penalises the differences of those increments: \
         for ρ = 1, q = 11 it gives K̄1 = [{}] (J1 = {:.4}) instead. With ρ = 1 the \
         derived design's first command step is K1(0) = 1 + k̄0 = {:.4} of the reference \
         step.",
        printed
            .as_ref()
            .map(|p| coefficients(&p.k1_bar))
            .unwrap_or_default(),
        printed.as_ref().map_or(f64::NAN, |p| p.cost),
        k1.k1[0]
    )
}

/// The K1 claim's measurement: the error and ũ settled after q + 2 and q + 1 samples.
fn k1_measurement(step: &K1Step) -> Measurement {
    let K1Step {
        k1,
        q,
        err_after,
        ut_moves,
        e_matches,
    } = step;
    Measurement {
        observation: Observation::Each(vec![
            Observation::Value(*err_after),
            Observation::Value(*ut_moves),
        ]),
        ours: format!(
            "K̄1 = [{}], J1 = {:.4}; K1(1) = {:.1e} − 1 … = 1; simulated step 10 → 20 rad/s \
             (exact-interval loop, no disturbance): error samples = 10·(1 − λK̄1) to \
             {:.1e}, |e| after q + 2 = {} samples ≤ {:.1e} rad/s, ũ constant after q + 1 \
             samples to {:.1e} rad/s",
            coefficients(&k1.k1_bar),
            k1.cost,
            k1.k1.iter().sum::<f64>() - 1.0,
            e_matches,
            q + 2,
            err_after,
            ut_moves
        ),
    }
}

/// K2 with W̃ = 1: the SOCP's optimum is 1 and every coefficient is zero.
fn k2_unit_weight(results: &Results) -> Measured<Measurement> {
    let (res, _) = find_run(results, FIG2, "nonlinear")?;
    let c = res
        .scenario
        .controller("nonlinear")
        .ok_or("no controller")?;
    let ControllerKind::Repetitive { design, config, .. } = &c.kind else {
        return Err("not repetitive".to_string());
    };
    let d = design.k2.clone().ok_or("K2 was given, not designed")?;
    let used = config.params().k2.clone();
    let largest = d.k2.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    observed(
        vec![
            Observation::Value((d.value_fine - 1.0).abs()),
            Observation::Value(largest),
        ],
        format!(
            "SOCP (Clarabel, FIR order {}, {} iterations): value {:.9} on the grid, \
             {:.9} on a grid 8× finer; largest |c_k| = {largest:.1e} (the compensator \
             uses K2 = {})",
            d.k2.len() - 1,
            d.iterations,
            d.value,
            d.value_fine,
            if used.is_empty() {
                "0".to_string()
            } else {
                format!("{used:?}")
            }
        ),
    )
}

/// The K2 designed with the low-pass W̃ (`rep-fig5`, `nonlinear_k2`).
struct LowPass {
    /// The SOCP design.
    d: K2Design,
    /// The weight W̃.
    w: Weight,
    /// The coefficients the compensator uses.
    k2: Vec<f64>,
    /// The samples per revolution L.
    l: usize,
}

/// The low-pass K2 design of `rep-fig5`, or why it cannot be read.
fn lowpass_design(results: &Results) -> Result<LowPass, String> {
    let (res, _) = find_run(results, FIG5, "nonlinear_k2")?;
    let c = res
        .scenario
        .controller("nonlinear_k2")
        .ok_or("no controller")?;
    let ControllerKind::Repetitive { design, config, .. } = &c.kind else {
        return Err("not repetitive".to_string());
    };
    Ok(LowPass {
        d: design.k2.clone().ok_or("K2 was given, not designed")?,
        w: design.weight.clone().ok_or("no weight")?,
        k2: config.params().k2.clone(),
        l: config.period_samples(),
    })
}

/// |S| over the frequency for K2 = 0 and the low-pass K2: shared by the claim and the
/// figure.
struct Sensitivities {
    /// The frequencies φ, 0 … π.
    phis: Vec<f64>,
    /// |S| with K2 = 0.
    s0: Vec<f64>,
    /// |S| with the low-pass K2.
    s1: Vec<f64>,
}

impl Sensitivities {
    /// Both sensitivities on 2001 frequencies from 0 to π.
    fn of(lp: &LowPass) -> Self {
        let phis: Vec<f64> = (0..=2000)
            .map(|k| std::f64::consts::PI * k as f64 / 2000.0)
            .collect();
        let s0 = phis.iter().map(|&p| sensitivity(&[], lp.l, p)).collect();
        let s1 = phis.iter().map(|&p| sensitivity(&lp.k2, lp.l, p)).collect();
        Sensitivities { phis, s0, s1 }
    }
}

/// The low-pass claim: J2 below K2 = 0's and at the analytic optimum, with |S| between the
/// first harmonics and at its peak.
fn lowpass_measurement(lp: &LowPass, curves: &Sensitivities) -> Measured<Measurement> {
    let LowPass { d, w, k2, l } = lp;
    let l = *l;
    let w0 = w.at(0.0).norm();
    let lambda0 = w.num[0] / w.den[0];
    let peak0 = curves.s0.iter().fold(0.0f64, |m, v| m.max(*v));
    let peak1 = curves.s1.iter().fold(0.0f64, |m, v| m.max(*v));
    // Between the first harmonics (orders 0.5, 1.5, 2.5): the attenuation.
    let mid = |order: f64| {
        let p = TAU * order / l as f64;
        (sensitivity(&[], l, p), sensitivity(k2, l, p))
    };
    let (a05, b05) = mid(0.5);
    let (a15, b15) = mid(1.5);
    observed(
        vec![
            Observation::Relative {
                value: d.value_fine,
                target: d.baseline,
            },
            Observation::Value((d.value_fine - lambda0).abs()),
        ],
        format!(
            "weight pole a = {:.2} (W̃(1) = {w0:.3}, W̃(0) = {lambda0:.3}); K2 = [{}]; \
             J2 = {:.5} (K2 = 0: {:.5}); |S| between harmonics 0 and 1 (order 0.5): \
             {:.3} vs {:.3} with K2 = 0, at order 1.5: {:.3} vs {:.3}; peak |S| {:.2} vs \
             {:.2} (the price, at high orders)",
            w.den.get(1).map_or(0.0, |x| -x),
            k2.iter()
                .map(|c| format!("{c:.5}"))
                .collect::<Vec<_>>()
                .join(", "),
            d.value_fine,
            d.baseline,
            b05,
            a05,
            b15,
            a15,
            peak1,
            peak0
        ),
    )
}

/// Figure: |S| and the weighted sensitivity of eq. (19), K2 = 0 against the low-pass K2.
fn lowpass_figure(ctx: &mut Ctx<'_>, lp: &LowPass, curves: Sensitivities) {
    let Sensitivities { phis, s0, s1 } = curves;
    let l = lp.l;
    let orders: Vec<f64> = phis.iter().map(|p| p * l as f64 / TAU).collect();
    let weighted: Vec<f64> = phis
        .iter()
        .map(|&p| weighted_sensitivity(&lp.w, &lp.k2, p))
        .collect();
    let weighted0: Vec<f64> = phis
        .iter()
        .map(|&p| weighted_sensitivity(&lp.w, &[], p))
        .collect();
    let panels = [
        PanelPlot {
            title: "Sensitivity |S| = |(1 − λ^L)(1 − λK2)|".into(),
            x_label: "frequency [harmonic order of the revolution]".into(),
            y_label: "|S| [-]".into(),
            series: vec![
                Series {
                    label: "K2 = 0 (W̃ = 1, the paper)".into(),
                    x: orders.clone(),
                    y: s0,
                },
                Series {
                    label: "K2 from the low-pass W̃".into(),
                    x: orders.clone(),
                    y: s1,
                },
            ],
            log_x: false,
            log_y: true,
        },
        PanelPlot {
            title: "Weighted sensitivity |W̃(1 − λK2)|, eq. (19)".into(),
            x_label: "frequency [harmonic order of the revolution]".into(),
            y_label: "magnitude [-]".into(),
            series: vec![
                Series {
                    label: "K2 = 0: |W̃| itself".into(),
                    x: orders.clone(),
                    y: weighted0,
                },
                Series {
                    label: "designed K2 (J2 = its maximum)".into(),
                    x: orders,
                    y: weighted,
                },
            ],
            log_x: false,
            log_y: false,
        },
    ];
    ctx.figure(
        "rep-k2-sensitivity.png",
        "Repetitive control: the K2 designs of eq. (19)",
        "K2 designs: the sensitivity |S| over the frequency (in harmonic orders of the revolution, 0 … L/2 = 18) is zero at every harmonic for both; the low-pass W̃ lowers it between the low harmonics and raises it at high orders",
        &panels,
        2,
    );
}

/// One speed level of the Fig. 2 run.
struct Level {
    /// The speed (rad/s).
    w: f64,
    /// Where the analysis starts: the step, or the disturbance's switch-in.
    start: f64,
    /// Largest |e| at the samples from the third revolution on.
    residual: f64,
    /// Largest |e| between the samples over the last revolution.
    between: f64,
    /// Largest |e| at the samples per revolution.
    per_rev: Vec<f64>,
    /// The uncompensated error at this speed (at the samples, between them).
    unc: Option<(f64, f64)>,
    /// Largest |e| at the samples over the last revolution.
    last_at: f64,
    /// The rows of the last whole revolution of the level.
    last: Range<usize>,
}

/// The Fig. 2 claims that do not depend on the speed levels, declared once: the start-up,
/// the ripple between the samples and the one-revolution delay.
fn fig2_specs() -> [ClaimSpec; 3] {
    [
        ClaimSpec {
            source: "Sec. 4, Fig. 2".into(),
            statement: "the speed is raised from 0 to 20 rad/s".into(),
            paper: "reaches 20 rad/s (nonlinear design: smaller overshoot, shorter response than \
                    the linear one)"
                .into(),
            criterion: all_of(
                vec![
                    at_most(REACHED, "within {high:%} % inside the first revolution"),
                    at_most(1e-9, "|e| ≤ {high:e} rad/s before the switch-in"),
                ],
                ", and ",
            ),
        },
        ClaimSpec {
            source: "Sec. 4, Fig. 2 (beyond the figure)".into(),
            statement: "the ripple between the samples remains: a command held over Δθ cannot \
                        follow the disturbance inside the interval"
                .into(),
            paper: "not discussed (the paper plots the samples)".into(),
            criterion: all_of(
                vec![
                    at_every(above(
                        100.0,
                        "between-sample ripple > {bound}× the residual at the samples",
                    )),
                    at_every(below(0.2, "within {bound:%} % of the parabola estimate")),
                    at_every(below_target("below the uncompensated ripple")),
                ],
                ", ",
            ),
        },
        ClaimSpec {
            source: "Sec. 3.2, eq. (11) with K2 = 0".into(),
            statement: "with K2 = 0 the loop corrects a disturbance only one revolution later"
                .into(),
            paper: "C2 = λ^{L−1}/(1 − λ^L): the speed reaches ũ after L − 1 samples".into(),
            criterion: all_of(
                vec![
                    at_most(1e-12, "ũ unchanged (≤ {high:e}) for L − 1 samples"),
                    above(1e-6, "then changed (> {bound:e})"),
                ],
                ", ",
            ),
        },
    ]
}

/// The Fig. 2 claim of one speed level (`None`: of every level, where none could be
/// measured).
fn level_spec(w: Option<f64>) -> ClaimSpec {
    ClaimSpec {
        source: "Sec. 4, Fig. 2".into(),
        statement: format!(
            "the disturbance (21) is rejected at {}",
            w.map_or("each speed".into(), |w| format!("{w} rad/s"))
        )
        .into(),
        paper: "rejected at each speed (figure)".into(),
        criterion: all_of(
            vec![below(
                REJECTED,
                "after two revolutions below {bound:%} % of the uncompensated error at that speed",
            )],
            "",
        ),
    }
}

/// The Fig. 2 run, checked and recorded again between the samples: what the Fig. 2 claims
/// are measured on.
struct Fig2Run<'r> {
    /// The scenario's result: its reference, its settings and its folder.
    res: &'r ScenarioResult,
    /// The nonlinear design's run.
    run: &'r Run,
    /// The plant.
    plant: &'r FirstOrderRotor,
    /// The sample angle Δθ (rad).
    angle: f64,
    /// The samples per revolution L.
    l: usize,
    /// When the disturbance is switched in (s).
    t_on: f64,
    /// The disturbance's harmonics.
    series: HarmonicSeries,
    /// The same run, recorded between the samples.
    dense: TimeResponse,
}

impl<'r> Fig2Run<'r> {
    /// The run's trace, one row per angle sample.
    fn trace(&self) -> &'r TimeResponse {
        &self.run.result.trace
    }

    /// The error at the samples (empty if the trace has none).
    fn error(&self) -> &'r [f64] {
        self.trace().column("error").unwrap_or(&[])
    }
}

/// The Fig. 2 run of the nonlinear design, re-run densely (deterministic, so the same run);
/// why it cannot be measured otherwise.
fn fig2_run(results: &Results) -> Result<Fig2Run<'_>, String> {
    let (res, run) = find_run(results, FIG2, "nonlinear")?;
    if let Some(stop) = &run.result.stop {
        return Err(format!(
            "the run stopped at t = {} s: {}",
            stop.t, stop.reason
        ));
    }
    let s = &res.scenario;
    let plant = first_order(s)?;
    let spec = s
        .controller("nonlinear")
        .ok_or("no controller `nonlinear`")?;
    let config = repetitive_config(spec)?;
    let angle = config.params().sample_angle;
    let l = config.period_samples();
    let Disturbance::SwitchedPosition { start, .. } = &plant.input_disturbance else {
        return Err("the disturbance is not switched in at a time".into());
    };
    let series = series_of(&plant.input_disturbance)
        .ok_or("no disturbance")?
        .clone();
    // The dense trace: the same run again (deterministic), recorded between samples.
    let mut c = spec.kind.build();
    let (again, dense) = simulate_dense(
        s.plant.plant(),
        &s.reference,
        s.sensor,
        c.as_mut(),
        &s.simulation,
    );
    if again.trace != run.result.trace {
        return Err("the dense re-run differs from the scenario's run".into());
    }
    let dense = dense.ok_or("no dense trace")?;
    Ok(Fig2Run {
        res,
        run,
        plant,
        angle,
        l,
        t_on: *start,
        series,
        dense,
    })
}

/// Fig. 2: the nonlinear design from rest to 20 rad/s, the disturbance switched in, 30
/// and 40 rad/s.
fn fig2_claims(ctx: &mut Ctx<'_>) {
    let [startup_spec, ripple_spec, delay_spec] = fig2_specs();
    let fig = match fig2_run(ctx.results) {
        Ok(v) => v,
        Err(why) => {
            unmeasured_all(
                ctx,
                [startup_spec, level_spec(None), ripple_spec, delay_spec],
                &why,
            );
            return;
        }
    };
    ctx.figures.push(Figure {
        caption: "Fig. 2 reproduced (`rep-fig2`, one point per angle sample): speed from rest \
                  to 20 rad/s, the disturbance (21) from t = 3 s, steps to 30 and 40 rad/s; the \
                  error; the disturbance; the commands u and ũ"
            .into(),
        path: figure_path(fig.res, "nonlinear.png"),
    });
    ctx.claims.push(startup_spec.judge(fig2_startup(&fig)));
    let level_rows = fig2_levels(&fig);
    if level_rows.is_empty() {
        let why = "no speed level lasts three revolutions after the switch-in";
        unmeasured_all(ctx, [level_spec(None), ripple_spec], why);
    } else {
        fig2_level_claims(ctx, &level_rows);
        ctx.claims
            .push(ripple_spec.judge(fig2_ripple(&fig, &level_rows)));
        fig2_rejection_figure(ctx, &fig, &level_rows);
    }
    ctx.claims.push(delay_spec.judge(fig2_delay(&fig)));
}

/// Start-up from rest: how close the first revolution's samples come to the first level,
/// and the error left over the last revolution before the switch-in.
fn fig2_startup(fig: &Fig2Run<'_>) -> Measured<Measurement> {
    let s = &fig.res.scenario;
    let (l, t_on) = (fig.l, fig.t_on);
    let trace = fig.trace();
    let t = trace.t();
    let e = fig.error();
    let revs0 = revolutions(trace, 0.0);
    let before = revolutions(trace, 0.0)
        .into_iter()
        .rfind(|r| t[r.end.min(t.len() - 1)] <= t_on);
    let r0 = levels(&s.reference, s.simulation.duration)
        .first()
        .map_or(f64::NAN, |l| l.2);
    let reach = e.iter().position(|x| x.abs() <= REACHED * r0);
    // The closest the first revolution's samples come to the level: within the band at
    // one of them is reaching it inside the first revolution.
    let closest = e.iter().take(l).fold(f64::INFINITY, |m, x| m.min(x.abs()));
    let steady = before.map_or(f64::NAN, |r| max_abs(e, r));
    observed(
        vec![
            Observation::Relative {
                value: closest,
                target: r0,
            },
            Observation::Value(steady),
        ],
        format!(
            "within {} of {r0} rad/s at sample {} (t = {:.3} s, {:.2} rad into the first of {} \
             revolutions before the switch-in); max |e| over the last revolution before it: {}",
            percent(REACHED),
            reach.map_or("—".into(), |i| i.to_string()),
            reach.map_or(f64::NAN, |i| t[i]),
            reach.map_or(f64::NAN, |i| trace
                .column("position")
                .map_or(f64::NAN, |x| x[i])),
            revs0
                .iter()
                .filter(|r| t[r.end.min(t.len() - 1)] <= t_on)
                .count(),
            sci(steady)
        ),
    )
}

/// Each speed level that lasts three revolutions after the switch-in (or its step): the
/// residual after two revolutions, at the samples and between them.
fn fig2_levels(fig: &Fig2Run<'_>) -> Vec<Level> {
    let s = &fig.res.scenario;
    let trace = fig.trace();
    let t = trace.t();
    let e = fig.error();
    let mut level_rows = Vec::new();
    for (t0, t1, w) in levels(&s.reference, s.simulation.duration) {
        let start = t0.max(fig.t_on);
        if start >= t1 {
            continue;
        }
        let revs: Vec<Range<usize>> = revolutions(trace, start)
            .into_iter()
            .filter(|r| t[r.end.min(t.len() - 1)] <= t1 + 1e-12)
            .collect();
        if revs.len() < 3 {
            continue;
        }
        let after2 = revs[2].start..revs.last().map_or(0, |r| r.end);
        let residual = max_abs(e, after2.clone());
        let last = revs.last().map_or(0..0, |r| r.clone());
        let last_at = max_abs(e, last.clone());
        let between = max_error_between(&fig.dense, t[last.start], t[last.end.min(t.len() - 1)]);
        let per_rev: Vec<f64> = revs.iter().map(|r| max_abs(e, r.clone())).collect();
        let unc = uncompensated(
            fig.plant,
            &fig.plant.input_disturbance,
            w,
            fig.angle,
            &s.simulation,
        );
        level_rows.push(Level {
            w,
            start,
            residual,
            between,
            per_rev,
            unc,
            last_at,
            last,
        });
    }
    level_rows
}

/// One claim per level: the residual at the samples after two revolutions, against the
/// uncompensated error at that speed.
fn fig2_level_claims(ctx: &mut Ctx<'_>, level_rows: &[Level]) {
    for Level {
        w,
        start,
        residual,
        per_rev,
        unc,
        ..
    } in level_rows
    {
        let measured = match unc {
            None => Err("the uncompensated rotor stalls at this speed".into()),
            Some((u_s, _)) => {
                let ratio = residual / u_s;
                observed(
                    vec![Observation::Value(ratio)],
                    format!(
                        "from t = {start:.2} s: max |e| at the samples per revolution {}; after \
                         two revolutions {} rad/s = {:.1e} of the uncompensated {:.3} rad/s \
                         (rotor held by D ω, at the samples)",
                        per_rev
                            .iter()
                            .take(5)
                            .map(|x| sci(*x))
                            .collect::<Vec<_>>()
                            .join(", "),
                        sci(*residual),
                        ratio,
                        u_s
                    ),
                )
            }
        };
        ctx.claims.push(level_spec(Some(*w)).judge(measured));
    }
}

/// The ripple between the samples over each level's last revolution: against the residual
/// at the samples, the parabola estimate and the uncompensated ripple.
fn fig2_ripple(fig: &Fig2Run<'_>, level_rows: &[Level]) -> Measured<Measurement> {
    let slope = max_slope(&fig.series);
    let mut over_residual = Vec::new();
    let mut from_estimate = Vec::new();
    let mut under_uncompensated = Vec::new();
    let mut parts = Vec::new();
    for Level {
        w,
        between,
        unc,
        last_at,
        ..
    } in level_rows
    {
        let est = between_estimate(fig.plant, slope, fig.angle, *w);
        let u_b = unc.map_or(f64::NAN, |u| u.1);
        over_residual.push(Observation::Relative {
            value: *between,
            target: *last_at,
        });
        from_estimate.push(Observation::Value((*between / est - 1.0).abs()));
        under_uncompensated.push(Observation::Relative {
            value: *between,
            target: u_b,
        });
        parts.push(format!(
            "{w} rad/s, last revolution of the level: {} rad/s between the samples \
             (estimate (B_v/J)·max|v1'|·Δθ²/(8ω) = {}; uncompensated {:.3}) vs {} at the \
             samples",
            sci(*between),
            sci(est),
            u_b,
            sci(*last_at)
        ));
    }
    observed(
        vec![
            Observation::Each(over_residual),
            Observation::Each(from_estimate),
            Observation::Each(under_uncompensated),
        ],
        parts.join("; "),
    )
}

/// Figure: error per revolution, and one revolution of the dense trace per level.
fn fig2_rejection_figure(ctx: &mut Ctx<'_>, fig: &Fig2Run<'_>, level_rows: &[Level]) {
    let t = fig.trace().t();
    let l = fig.l;
    let dense = &fig.dense;
    let mut rev_series = Vec::new();
    let mut dense_series = Vec::new();
    for Level {
        w, per_rev, last, ..
    } in level_rows
    {
        rev_series.push(Series {
            label: format!("{w} rad/s"),
            x: (1..=per_rev.len()).map(|k| k as f64).collect(),
            y: per_rev.clone(),
        });
        if let Some(r) = Some(last).filter(|r| !r.is_empty()) {
            let (ta, tb) = (t[r.start], t[r.end.min(t.len() - 1)]);
            let td = dense.t();
            let ed = dense.column("error").unwrap_or(&[]);
            let xd = dense.column("position").unwrap_or(&[]);
            // One whole revolution, by shaft angle (periodic: sorted, it is one curve).
            let mut pts: Vec<(f64, f64)> = td
                .iter()
                .zip(ed)
                .zip(xd)
                .filter(|((tt, _), _)| **tt >= ta && **tt < tb)
                .map(|((_, e), x)| (x.rem_euclid(TAU) * l as f64 / TAU, *e))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            dense_series.push(Series {
                label: format!("{w} rad/s, between samples"),
                x: pts.iter().map(|p| p.0).collect(),
                y: pts.iter().map(|p| p.1).collect(),
            });
        }
    }
    let panels = [
        PanelPlot {
            title: "Largest |e| at the samples, per revolution".into(),
            x_label: "revolution after the switch-in / the step".into(),
            y_label: "max |e| [rad/s]".into(),
            series: rev_series,
            log_x: false,
            log_y: true,
        },
        PanelPlot {
            title: "Error over the last revolution: 0 at the samples".into(),
            x_label: "shaft angle θ mod 2π [sample intervals Δθ]".into(),
            y_label: "e [rad/s]".into(),
            series: dense_series,
            log_x: false,
            log_y: false,
        },
    ];
    ctx.figure(
        "rep-fig2-rejection.png",
        "Fig. 2: rejection per revolution and the ripple between the samples",
        "Fig. 2: the error at the samples falls by orders of magnitude each revolution; what remains is the ripple between the samples (dense trace), which a command held over Δθ cannot remove",
        &panels,
        2,
    );
}

/// "One revolution later": ũ does not move for L − 1 samples after the disturbance.
fn fig2_delay(fig: &Fig2Run<'_>) -> Measured<Measurement> {
    let (l, t_on) = (fig.l, fig.t_on);
    let trace = fig.trace();
    let t = trace.t();
    let e = fig.error();
    let first = t.iter().position(|&tt| tt > t_on);
    match (trace.column("u_tilde"), first) {
        (None, _) => Err("the trace has no column `u_tilde`".into()),
        (Some(ut), Some(first)) if first > 0 => {
            let still = ut[first..(first + l - 1).min(ut.len())]
                .iter()
                .fold(0.0f64, |m, x| m.max((x - ut[first - 1]).abs()));
            let moved = ut
                .get(first + l - 1)
                .map_or(f64::NAN, |x| (x - ut[first - 1]).abs());
            let e_first = e[first.min(e.len() - 1)];
            observed(
                vec![Observation::Value(still), Observation::Value(moved)],
                format!(
                    "Fig. 2 run: first disturbed sample at t = {:.4} s (e = {:.3} rad/s); ũ stays \
                     within {:.1e} rad/s of its value for the next L − 1 = {} samples and moves \
                     by {:.3} rad/s at sample L (the inner loop alone acts meanwhile: it keeps \
                     the error at one interval's equivalent disturbance)",
                    t[first],
                    e_first,
                    still,
                    l - 1,
                    moved
                ),
            )
        }
        (Some(_), _) => Err("no sample after the switch-in, or none before it".into()),
    }
}

/// The transients of a run over a steps reference, from rest or a flying start: for the
/// start-up to the first level (ended at `t_on`, when the disturbance comes) and each
/// later step, `(from, to, overshoot beyond the new level in the step's direction,
/// settling time to |e| ≤ [`SETTLING`] of the step for good)`.
fn step_response(
    trace: &TimeResponse,
    reference: &Reference,
    duration: f64,
    t_on: f64,
) -> Vec<(f64, f64, f64, f64)> {
    let t = trace.t();
    let e = trace.column("error").unwrap_or(&[]);
    let w = trace.column("velocity").unwrap_or(&[]);
    let lv = levels(reference, duration);
    let mut segments = Vec::new();
    if let (Some(&(_, t1, to)), Some(&w0)) = (lv.first(), w.first())
        && (to - w0).abs() > 1e-9
    {
        segments.push((w0, to, 0.0, t1.min(t_on)));
    }
    for pair in lv.windows(2) {
        let (t0, t1, to) = pair[1];
        segments.push((pair[0].2, to, t0, t1));
    }
    segments
        .into_iter()
        .map(|(from, to, t0, t1)| {
            let band = SETTLING * (to - from).abs();
            let dir = (to - from).signum();
            let idx: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= t0 && t[i] < t1).collect();
            let over = idx.iter().fold(0.0f64, |m, &i| m.max(dir * (w[i] - to)));
            let last_out = idx.iter().rev().find(|&&i| e[i].abs() > band);
            let settle = last_out.map_or(0.0, |&i| t.get(i + 1).copied().unwrap_or(t1) - t0);
            (from, to, over, settle)
        })
        .collect()
}

fn step_text(a: &[(f64, f64, f64, f64)], b: &[(f64, f64, f64, f64)]) -> String {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            format!(
                "{} → {} rad/s: overshoot {:.3} (linear) vs {:.3} (nonlinear) rad/s, settling \
                 to {} of the step {:.3} s vs {:.3} s",
                x.0,
                x.1,
                x.2,
                y.2,
                percent(SETTLING),
                x.3,
                y.3
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// The transients of two runs compared, for an [`at_every`] [`at_most_target`]: each
/// overshoot and settling time of `b` against `a`'s.
fn transients(a: &[(f64, f64, f64, f64)], b: &[(f64, f64, f64, f64)]) -> Observation {
    Observation::Each(
        a.iter()
            .zip(b)
            .flat_map(|(x, y)| {
                [
                    Observation::Relative {
                        value: y.2,
                        target: x.2,
                    },
                    Observation::Relative {
                        value: y.3,
                        target: x.3,
                    },
                ]
            })
            .collect(),
    )
}

/// The Fig. 3 claims, declared once.
fn fig3_specs() -> [ClaimSpec; 4] {
    let not_above = |text| all_of(vec![at_every(at_most_target(text))], "");
    let nonlinear = "nonlinear overshoot and settling time not above the linear design's at \
                     every transient";
    [
        ClaimSpec {
            source: "Sec. 4, Fig. 3".into(),
            statement: "the linear design runs the Fig. 2 profile from rest".into(),
            paper: "Fig. 3 shows its response (the figure itself is not in our copy)".into(),
            criterion: all_of(vec![seen("the run completes")], ""),
        },
        ClaimSpec {
            source: "Sec. 4, Figs. 2–3".into(),
            statement: "the nonlinear design has smaller overshoots and a shorter response time \
                        than the linear design (with the disturbance, as in the figures)"
                .into(),
            paper: "\"both smaller overshoots during the transient response and also a shorter \
                    response time\""
                .into(),
            criterion: not_above(nonlinear),
        },
        ClaimSpec {
            source: "Sec. 4, Figs. 2–3 (without the disturbance)".into(),
            statement: "the same comparison with the disturbance removed: the designs' own \
                        transients"
                .into(),
            paper: "—".into(),
            criterion: not_above(nonlinear),
        },
        ClaimSpec {
            source: "Sec. 4, Figs. 2–3 (exact interval, beyond the paper)".into(),
            statement: "the nonlinear design with the exact interval model in place of eq. \
                        (23)'s Δθ/ω_i has smaller overshoots and a shorter response time than \
                        the linear design (with the disturbance)"
                .into(),
            paper: "—".into(),
            criterion: not_above(
                "overshoot and settling time not above the linear design's at every transient",
            ),
        },
    ]
}

/// Fig. 3: the linear design on the Fig. 2 profile, against the nonlinear.
fn fig3_claims(ctx: &mut Ctx<'_>) {
    let [runs_spec, disturbed_spec, undisturbed_spec, exact_spec] = fig3_specs();
    let result = (|| -> Result<_, String> {
        let (res, lin) = find_run(ctx.results, FIG3, "linear")?;
        let (_, nl) = find_run(ctx.results, FIG3, "nonlinear")?;
        let plant = first_order(&res.scenario)?;
        let t_on = match &plant.input_disturbance {
            Disturbance::SwitchedPosition { start, .. } => *start,
            _ => 0.0,
        };
        Ok((res, lin, nl, plant, t_on))
    })();
    let (res, lin, nl, plant, t_on) = match result {
        Ok(v) => v,
        Err(why) => {
            unmeasured_all(
                ctx,
                [runs_spec, disturbed_spec, undisturbed_spec, exact_spec],
                &why,
            );
            return;
        }
    };
    let s = &res.scenario;
    let u0 = lin
        .result
        .trace
        .column("u")
        .and_then(|u| u.first().copied());
    let runs = observed(
        vec![Observation::Fact(lin.result.stop.is_none())],
        match &lin.result.stop {
            Some(stop) => format!("stops at t = {:.4} s: {}", stop.t, stop.reason),
            None => format!(
                "completes; its first command is {:.1} N m: the frozen factors give u = (ũ − \
                 e^{{−10Δθ/20}}·0)/(1 − e^{{−10Δθ/20}}) ≈ 12 ũ at ω = 0, where the nonlinear \
                 design's (23) gives u → ũ = {:.1} N m",
                u0.unwrap_or(f64::NAN),
                nl.result
                    .trace
                    .column("u")
                    .and_then(|u| u.first().copied())
                    .unwrap_or(f64::NAN)
            ),
        },
    );
    ctx.claims.push(runs_spec.judge(runs));
    if let Some(stop) = lin.result.stop.as_ref().or(nl.result.stop.as_ref()) {
        let why = format!(
            "a design's run stopped at t = {} s: {}",
            stop.t, stop.reason
        );
        unmeasured_all(ctx, [disturbed_spec, undisturbed_spec, exact_spec], &why);
        return;
    }
    let a = step_response(&lin.result.trace, &s.reference, s.simulation.duration, t_on);
    let b = step_response(&nl.result.trace, &s.reference, s.simulation.duration, t_on);
    let measured = observed(vec![transients(&a, &b)], step_text(&a, &b));
    ctx.claims.push(disturbed_spec.judge(measured));
    // The same transients without the disturbance: the designs alone.
    let mut p = plant.clone();
    p.input_disturbance = Disturbance::None;
    let run = |name: &str| -> Measured<Simulated> {
        let spec = s
            .controller(name)
            .ok_or_else(|| format!("no controller `{name}`"))?;
        let mut c = spec.kind.build();
        let r = simulate(&p, &s.reference, s.sensor, c.as_mut(), &s.simulation);
        match &r.stop {
            Some(stop) => Err(format!(
                "the undisturbed `{name}` run stopped at t = {} s: {}",
                stop.t, stop.reason
            )),
            None => Ok(r),
        }
    };
    let measured = run("linear").and_then(|l| {
        let n = run("nonlinear")?;
        let a = step_response(&l.trace, &s.reference, s.simulation.duration, f64::INFINITY);
        let b = step_response(&n.trace, &s.reference, s.simulation.duration, f64::INFINITY);
        observed(vec![transients(&a, &b)], step_text(&a, &b))
    });
    ctx.claims.push(undisturbed_spec.judge(measured));
    let measured = find_run(ctx.results, FIG3, "nonlinear_exact").and_then(|(_, ex)| {
        if let Some(stop) = &ex.result.stop {
            return Err(format!(
                "the run stopped at t = {} s: {}",
                stop.t, stop.reason
            ));
        }
        let c = step_response(&ex.result.trace, &s.reference, s.simulation.duration, t_on);
        observed(
            vec![transients(&a, &c)],
            step_text(&a, &c).replace("(nonlinear)", "(nonlinear, exact interval)"),
        )
    });
    ctx.claims.push(exact_spec.judge(measured));
    ctx.figures.push(Figure {
        caption: "Fig. 3 (`rep-fig3`): the linear design (standard speed 20 rad/s), the \
                  nonlinear design, and the nonlinear design with the exact interval, on the \
                  Fig. 2 profile"
            .into(),
        path: figure_path(res, "comparison.png"),
    });
}

/// The Fig. 4 claims, declared once: the linear design at its speed `w` (rad/s, with its
/// standard speed `w0`) and the nonlinear one there, where the scenario could be read.
fn fig4_specs(speeds: Option<(f64, f64)>) -> [ClaimSpec; 2] {
    let w = speed_text(speeds.map(|s| s.0));
    [
        ClaimSpec {
            source: "Sec. 4, Fig. 4".into(),
            statement: match speeds {
                Some((w, w0)) => format!(
                    "the linear design (standard speed {w0} rad/s) cannot track {w} rad/s stably"
                ),
                None => format!("the linear design cannot track {w} stably"),
            }
            .into(),
            paper: "\"the system cannot track a reference input of 8 rad/s stably\"".into(),
            criterion: all_of(
                vec![
                    above(1.0, "spectral radius > {bound}"),
                    seen("the run stops (the shaft reverses or the loop diverges)"),
                ],
                " and ",
            ),
        },
        ClaimSpec {
            source: "Sec. 4, Fig. 4 (the nonlinear design)".into(),
            statement: format!("the nonlinear design tracks {w} stably and rejects (21) there")
                .into(),
            paper: "the nonlinear design is stable down to 2 rad/s".into(),
            criterion: all_of(
                vec![
                    seen("completes"),
                    below(
                        REJECTED,
                        "the error at the samples falls below {bound:%} % of the uncompensated error \
                         and stays there",
                    ),
                ],
                ", and ",
            ),
        },
    ]
}

/// Fig. 4: the linear design at 8 rad/s (the design of reference \[1\] as read in
/// `docs/errata.md#rep-5`; the runs' unprinted times and starts: `docs/errata.md#rep-6`).
fn fig4_claims(ctx: &mut Ctx<'_>) {
    let result = (|| -> Result<_, String> {
        let (res, lin) = find_run(ctx.results, FIG4, "linear")?;
        let (_, nl) = find_run(ctx.results, FIG4, "nonlinear")?;
        let s = &res.scenario;
        let plant = first_order(s)?;
        let spec = s.controller("linear").ok_or("no `linear`")?;
        let config = repetitive_config(spec)?;
        let p = config.params();
        let InnerLoop::Linear { standard_speed } = p.inner_loop else {
            return Err("`linear` is not the linear design".into());
        };
        let w = levels(&s.reference, s.simulation.duration)
            .first()
            .map_or(f64::NAN, |l| l.2);
        let (a, b, _, psi) = plant.state_space();
        let radius = loop_radius(
            a,
            b * psi,
            p.sample_angle,
            p.period_samples,
            &p.k2,
            Some(standard_speed),
            w,
        );
        let radius_nl = loop_radius(a, b * psi, p.sample_angle, p.period_samples, &p.k2, None, w);
        Ok((res, lin, nl, w, standard_speed, radius, radius_nl, plant))
    })();
    let (res, lin, nl, w, w0, radius, radius_nl, plant) = match result {
        Ok(v) => v,
        Err(why) => {
            unmeasured_all(ctx, fig4_specs(None), &why);
            return;
        }
    };
    let [linear_spec, nonlinear_spec] = fig4_specs(Some((w, w0)));
    let tr = &lin.result.trace;
    let e = tr.column("error").unwrap_or(&[]);
    let t_on = match &plant.input_disturbance {
        Disturbance::SwitchedPosition { start, .. } => *start,
        _ => 0.0,
    };
    let before = tr
        .t()
        .iter()
        .zip(e)
        .filter(|(t, _)| **t < t_on)
        .fold(0.0f64, |m, (_, v)| m.max(v.abs()));
    let after: Vec<f64> = tr
        .t()
        .iter()
        .zip(e)
        .filter(|(t, _)| **t >= t_on)
        .map(|(_, v)| v.abs())
        .collect();
    let growth = if after.len() >= GROWTH_SAMPLES {
        let n = after.len();
        (after[n - 1] / after[n - GROWTH_SAMPLES]).powf(1.0 / (GROWTH_SAMPLES - 1) as f64)
    } else {
        f64::NAN
    };
    let unstable = lin.result.stop.is_some();
    let measured = observed(
        vec![Observation::Value(radius), Observation::Fact(unstable)],
        format!(
            "small-signal loop poles at {w} rad/s: spectral radius {radius:.3} (nonlinear \
             design: {radius_nl:.1e}); simulated in equilibrium at {w} rad/s: max |e| {} until \
             the disturbance at t = {t_on} s, then |e| at the samples {} …, growing \
             ×{growth:.2} a sample over the last {GROWTH_SAMPLES}; {}",
            sci(before),
            after
                .iter()
                .take(GROWTH_SAMPLES)
                .map(|x| sci(*x))
                .collect::<Vec<_>>()
                .join(", "),
            lin.result
                .stop
                .as_ref()
                .map_or("completed".to_string(), |s| format!(
                    "stopped at t = {:.3} s: {}",
                    s.t, s.reason
                ))
        ),
    );
    ctx.claims.push(linear_spec.judge(measured));
    // The nonlinear design at 8 rad/s rejects (21).
    let s = &res.scenario;
    let angle = repetitive_config(s.controller("nonlinear").unwrap_or(&s.controllers[0]))
        .map_or(TAU / 36.0, |c| c.params().sample_angle);
    let unc = uncompensated(plant, &plant.input_disturbance, w, angle, &s.simulation);
    let tr = &nl.result.trace;
    let e = tr.column("error").unwrap_or(&[]);
    let revs = revolutions(tr, t_on);
    let per_rev: Vec<f64> = revs.iter().map(|r| max_abs(e, r.clone())).collect();
    let threshold = unc.map_or(f64::NAN, |u| REJECTED * u.0);
    let from = (0..per_rev.len()).find(|&n| per_rev[n..].iter().all(|&x| x < threshold));
    // Every revolution from some one on is below the threshold exactly when the last is.
    let measured = observed(
        vec![
            Observation::Fact(nl.result.stop.is_none()),
            Observation::Relative {
                value: per_rev.last().copied().unwrap_or(f64::NAN),
                target: unc.map_or(f64::NAN, |u| u.0),
            },
        ],
        format!(
            "{}; max |e| at the samples per revolution after the switch-in: {}; below {} of the \
             uncompensated {} from revolution {}",
            nl.result
                .stop
                .as_ref()
                .map_or("completed".to_string(), |s| s.reason.to_string()),
            per_rev
                .iter()
                .take(6)
                .map(|x| sci(*x))
                .collect::<Vec<_>>()
                .join(", "),
            percent(REJECTED),
            unc.map_or("—".into(), |u| format!("{:.3}", u.0)),
            from.map_or("—".into(), |n| (n + 1).to_string())
        ),
    );
    ctx.claims.push(nonlinear_spec.judge(measured));
    ctx.figures.push(Figure {
        caption: format!(
            "Fig. 4 (`rep-fig4`): the linear and nonlinear designs at {w} rad/s; the linear run \
             stops where the shaft reverses"
        ),
        path: figure_path(res, "comparison.png"),
    });
}

/// The Fig. 5 claims at the scenario's speed `w` (rad/s, where it could be read),
/// declared once.
fn fig5_specs(w: Option<f64>) -> [ClaimSpec; 4] {
    let w = speed_text(w);
    [
        ClaimSpec {
            source: "Sec. 4, Fig. 5".into(),
            statement: format!("the nonlinear design tracks {w} (started from rest)").into(),
            paper: "\"can even track a reference input of 2 rad/s stably\"".into(),
            criterion: all_of(
                vec![
                    at_most(1e-6, "|e| ≤ {high:e} rad/s before the disturbance"),
                    seen("the undisturbed run completes"),
                ],
                ", and ",
            ),
        },
        ClaimSpec {
            source: "Sec. 4, Fig. 5".into(),
            statement: format!(
                "with the full disturbance (21), the nonlinear design (K2 = 0) keeps {w}"
            )
            .into(),
            paper: "Fig. 5 shows stable tracking of 2 rad/s".into(),
            criterion: all_of(vec![seen("the run completes")], ""),
        },
        ClaimSpec {
            source: "Sec. 4, Fig. 5 (what the figure assumed)".into(),
            statement: "Fig. 5 must have been computed without the disturbance (21), or with a \
                        fraction of it small enough to survive the first, uncorrected revolution"
                .into(),
            paper: "the figure's disturbance is not stated".into(),
            criterion: all_of(
                vec![
                    seen("the full disturbance is not survived"),
                    seen("a smaller fraction is"),
                    seen("and the undisturbed run completes"),
                ],
                ", ",
            ),
        },
        ClaimSpec {
            source: "beyond the paper, Fig. 5".into(),
            statement: format!(
                "with K2 from the low-pass W̃ (feedback within the revolution) the rotor \
                 survives the full (21) at {w} and rejects it"
            )
            .into(),
            paper: "—".into(),
            criterion: all_of(
                vec![
                    seen("completes"),
                    below(
                        REJECTED,
                        "last revolution below {bound:%} % of the speed (the uncompensated rotor \
                         stalls: its error is the whole speed)",
                    ),
                ],
                ", ",
            ),
        },
    ]
}

/// Fig. 5: 2 rad/s. What the figure assumed, and the largest fraction of (21) survived
/// under the simulator's stall rule: `docs/errata.md#rep-7`.
fn fig5_claims(ctx: &mut Ctx<'_>) {
    let fig = match fig5_run(ctx.results) {
        Ok(v) => v,
        Err(why) => {
            unmeasured_all(ctx, fig5_specs(None), &why);
            return;
        }
    };
    let [tracks_spec, full_spec, assumed_spec, k2_spec] = fig5_specs(Some(fig.w));
    let clean = fig.scaled(0.0);
    ctx.claims
        .push(tracks_spec.judge(fig5_tracking(&fig, &clean)));
    ctx.claims.push(full_spec.judge(fig5_full(&fig)));
    let survived = fig5_survived(&fig);
    ctx.claims
        .push(assumed_spec.judge(fig5_assumed(&fig, &clean, &survived)));
    let (measured, k2_trace) = fig5_low_pass(ctx.results, fig.t_on, fig.w);
    ctx.claims.push(k2_spec.judge(measured));
    fig5_figure(ctx, &fig, [&clean, &survived.at_lo], survived.lo, k2_trace);
}

/// The Fig. 5 run of the nonlinear design (K2 = 0) and what is re-run from it.
struct Fig5Run<'r> {
    /// The scenario's result: its reference, sensor and settings.
    res: &'r ScenarioResult,
    /// The nonlinear design's run, with the full disturbance.
    nl: &'r Run,
    /// The plant.
    plant: &'r FirstOrderRotor,
    /// The nonlinear compensator.
    spec: ControllerSpec,
    /// When the disturbance is switched in (s).
    t_on: f64,
    /// The disturbance's harmonics.
    series: HarmonicSeries,
    /// The speed (rad/s).
    w: f64,
}

impl Fig5Run<'_> {
    /// The plant with the disturbance scaled by `scale` (switched in at the same time).
    fn plant_scaled(&self, scale: f64) -> FirstOrderRotor {
        let mut p = self.plant.clone();
        p.input_disturbance = switched_at(&self.plant.input_disturbance, self.t_on, scale);
        p
    }

    /// The scenario's run again with the disturbance scaled by `scale`.
    fn scaled(&self, scale: f64) -> Simulated {
        let s = &self.res.scenario;
        let p = self.plant_scaled(scale);
        let mut c = self.spec.kind.build();
        simulate(&p, &s.reference, s.sensor, c.as_mut(), &s.simulation)
    }

    /// The run with no stall timeout, reduced to what the two rules read of it: whether
    /// the rotor tracks again by the end, and whether it reversed.
    fn no_timeout(&self, scale: f64) -> (bool, bool) {
        let s = &self.res.scenario;
        let p = self.plant_scaled(scale);
        let mut spec = self.spec.clone();
        if let ControllerKind::Repetitive { stall_timeout, .. } = &mut spec.kind {
            *stall_timeout = f64::INFINITY;
        }
        let mut c = spec.kind.build();
        let r = simulate(&p, &s.reference, s.sensor, c.as_mut(), &s.simulation);
        let tracks_again = r.stop.is_none()
            && r.trace
                .column("error")
                .and_then(|e| e.last())
                .is_some_and(|e| e.abs() < REJECTED * self.w);
        let reversed = r
            .stop
            .is_some_and(|st| matches!(st.reason, StopReason::Reversed { .. }));
        (tracks_again, reversed)
    }

    /// The trough of the disturbance, as a command (N m).
    fn trough(&self) -> f64 {
        self.plant.disturbance_gain / self.plant.input_gain * min_value(&self.series)
    }
}

/// The Fig. 5 scenario's nonlinear run, plant, compensator and switch-in; why not.
fn fig5_run(results: &Results) -> Result<Fig5Run<'_>, String> {
    let (res, nl) = find_run(results, FIG5, "nonlinear")?;
    let s = &res.scenario;
    let plant = first_order(s)?;
    let spec = s.controller("nonlinear").ok_or("no `nonlinear`")?.clone();
    let Disturbance::SwitchedPosition { start, series } = &plant.input_disturbance else {
        return Err("the disturbance is not switched in at a time".into());
    };
    let w = levels(&s.reference, s.simulation.duration)
        .first()
        .map_or(f64::NAN, |l| l.2);
    Ok(Fig5Run {
        res,
        nl,
        plant,
        spec,
        t_on: *start,
        series: series.clone(),
        w,
    })
}

/// Tracking before the disturbance, and the same run without any.
fn fig5_tracking(fig: &Fig5Run<'_>, clean: &Simulated) -> Measured<Measurement> {
    let tr = &fig.nl.result.trace;
    let t = tr.t();
    let e = tr.column("error").unwrap_or(&[]);
    let before = revolutions(tr, 0.0)
        .into_iter()
        .rfind(|r| t[r.end.min(t.len() - 1)] <= fig.t_on);
    let tracked = before.map_or(f64::NAN, |r| max_abs(e, r));
    observed(
        vec![
            Observation::Value(tracked),
            Observation::Fact(clean.stop.is_none()),
        ],
        format!(
            "max |e| over the last revolution before the disturbance: {} rad/s; the same run \
             without any disturbance {}",
            sci(tracked),
            clean
                .stop
                .as_ref()
                .map_or("completes".to_string(), |s| s.reason.to_string())
        ),
    )
}

/// The full disturbance: does the rotor survive the first revolution, and where it stalls.
fn fig5_full(fig: &Fig5Run<'_>) -> Measured<Measurement> {
    let nl = fig.nl;
    let tr = &nl.result.trace;
    let t = tr.t();
    let w = fig.w;
    let holding = fig.plant.holding_command(w);
    let trough = fig.trough();
    let x_on = tr
        .column("position")
        .and_then(|x| t.iter().position(|&tt| tt >= fig.t_on).map(|i| x[i]));
    observed(
        vec![Observation::Fact(nl.result.stop.is_none())],
        format!(
            "D·ω = {holding} N m holds the speed, min v1 = {trough:.3} N m; with K2 = 0 nothing \
             but the inner loop reacts for a revolution, and its command tends to ũ ≈ {w} as ω \
             → 0: {}",
            match (&nl.result.stop, x_on) {
                (Some(stop), Some(x0)) => format!(
                    "the rotor does not survive the first revolution: {} (the angle of the \
                     stall, {:.3} rad into the revolution, is where v1 = −u)",
                    stop.reason,
                    tr.column("position")
                        .and_then(|x| x.last())
                        .map_or(f64::NAN, |x| (x - x0).rem_euclid(TAU))
                ),
                (Some(stop), None) => stop.reason.to_string(),
                (None, _) => "the rotor survives".into(),
            }
        ),
    )
}

/// The largest fraction of (21) survived under each of the three rules that end a run.
struct Survived {
    /// By the simulator's stall timeout (the verdict's rule).
    lo: f64,
    /// With no timeout, the rotor past the trough and tracking again by the end.
    lo_through: f64,
    /// When only a reversal ends the run.
    lo_reversal: f64,
    /// The stall rule's last survived run: the one the figure shows.
    at_lo: Arc<Simulated>,
}

/// What the paper must have assumed: the largest fraction of (21) that is survived.
/// "Survived" depends on the rule that ends a run, so it is measured under three: the
/// simulator's stall timeout (the verdict's rule), the rotor getting past the trough and
/// tracking again by the end of the run with no timeout (the limit of the stall rule as
/// its timeout grows), and a reversal alone ending the run (assumption A3 read literally,
/// under which a rotor that stops short of the next sample survives).
fn fig5_survived(fig: &Fig5Run<'_>) -> Survived {
    // The through and reversal rules bisect the same runs until their answers part (1,
    // 1/2, 3/4, … : most of their steps), and the stall rule's last survived run is the
    // one the figure shows: each run is made once.
    let with_timeout: Memo<Arc<Simulated>> = Memo::default();
    let without: Memo<(bool, bool)> = Memo::default();
    type Rule<'a> = &'a (dyn Fn(f64) -> bool + Sync);
    let stall_rule = |x: f64| {
        with_timeout
            .get(x, |x| Arc::new(fig.scaled(x)))
            .stop
            .is_none()
    };
    let through_rule = |x: f64| without.get(x, |x| fig.no_timeout(x)).0;
    let reversal_rule = |x: f64| !without.get(x, |x| fig.no_timeout(x)).1;
    let rules: [Rule<'_>; 3] = [&stall_rule, &through_rule, &reversal_rule];
    let fractions: Vec<f64> = rules
        .par_iter()
        .map(|rule| largest_fraction(*rule))
        .collect();
    let lo = fractions[0];
    Survived {
        lo,
        lo_through: fractions[1],
        lo_reversal: fractions[2],
        at_lo: with_timeout.get(lo, |x| Arc::new(fig.scaled(x))),
    }
}

/// The claim on what Fig. 5 assumed: the full (21) is not survived, a fraction is, and the
/// undisturbed run completes.
fn fig5_assumed(
    fig: &Fig5Run<'_>,
    clean: &Simulated,
    survived: &Survived,
) -> Measured<Measurement> {
    let s = &fig.res.scenario;
    let w = fig.w;
    let holding = fig.plant.holding_command(w);
    let trough = fig.trough();
    let Survived {
        lo,
        lo_through,
        lo_reversal,
        at_lo,
    } = survived;
    let lo = *lo;
    let stall_timeout = match &fig.spec.kind {
        ControllerKind::Repetitive { stall_timeout, .. } => *stall_timeout,
        _ => f64::NAN,
    };
    let rejected_lo = {
        let tr = &at_lo.trace;
        let e = tr.column("error").unwrap_or(&[]);
        let revs = revolutions(tr, fig.t_on);
        revs.last().map_or(f64::NAN, |r| max_abs(e, r.clone()))
    };
    observed(
        vec![
            Observation::Fact(fig.nl.result.stop.is_some()),
            Observation::Fact(lo > 0.0 && lo < 1.0 && at_lo.stop.is_none()),
            Observation::Fact(clean.stop.is_none()),
        ],
        format!(
            "largest fraction of (21) survived at {w} rad/s with K2 = 0 (bisection, \
             {BISECTIONS} steps), by the rule that ends a run: {:.1} % with the stall timeout \
             of {stall_timeout} s (trough {:.3} N m against D·ω = {holding} N m; the verdict's \
             rule); {:.2} % with no timeout, the rotor past the trough and tracking again (|e| \
             < {} of the speed) by t = {} s (the stall rule's limit as its timeout grows); \
             {:.1} % when only a reversal ends the run (A3 read literally: a rotor stopped \
             short of the next sample counts as surviving); at {:.1} % the last revolution's \
             max |e| = {} rad/s; without the disturbance the tracking is exact (claim above)",
            100.0 * lo,
            lo * trough,
            100.0 * lo_through,
            percent(REJECTED),
            s.simulation.duration,
            100.0 * lo_reversal,
            100.0 * lo,
            sci(rejected_lo)
        ),
    )
}

/// With the low-pass K2 (beyond the paper): the claim, and the run's trace for the figure.
fn fig5_low_pass(
    results: &Results,
    t_on: f64,
    w: f64,
) -> (Measured<Measurement>, Option<TimeResponse>) {
    let r = match find_run(results, FIG5, "nonlinear_k2") {
        Ok((_, r)) => r,
        Err(why) => return (Err(why), None),
    };
    let tr = &r.result.trace;
    let e = tr.column("error").unwrap_or(&[]);
    let revs = revolutions(tr, t_on);
    let per: Vec<f64> = revs.iter().map(|x| max_abs(e, x.clone())).collect();
    let measured = observed(
        vec![
            Observation::Fact(r.result.stop.is_none()),
            Observation::Relative {
                value: per.last().copied().unwrap_or(f64::NAN),
                target: w,
            },
        ],
        format!(
            "{}; max |e| per revolution after the switch-in: {}",
            r.result
                .stop
                .as_ref()
                .map_or("completes".to_string(), |s| s.reason.to_string()),
            per.iter().map(|x| sci(*x)).collect::<Vec<_>>().join(", ")
        ),
    );
    (measured, Some(r.result.trace.clone()))
}

/// Figure: the four runs (undisturbed, full with K2 = 0, the survived fraction, the
/// low-pass K2), speed and command.
fn fig5_figure(
    ctx: &mut Ctx<'_>,
    fig: &Fig5Run<'_>,
    [clean, at_lo]: [&Simulated; 2],
    lo: f64,
    k2_trace: Option<TimeResponse>,
) {
    let (w, t_on) = (fig.w, fig.t_on);
    let mut speed = Vec::new();
    let mut command = Vec::new();
    let runs: Vec<(String, TimeResponse)> = [
        Some((
            "no disturbance (what Fig. 5 shows)".to_string(),
            clean.trace.clone(),
        )),
        Some((
            "full (21), K2 = 0: stalls".to_string(),
            fig.nl.result.trace.clone(),
        )),
        Some((
            format!("{:.0} % of (21), K2 = 0", 100.0 * lo),
            at_lo.trace.clone(),
        )),
        k2_trace.map(|t| ("full (21), low-pass K2".to_string(), t)),
    ]
    .into_iter()
    .flatten()
    .collect();
    for (label, trace) in &runs {
        let t = trace.t().to_vec();
        speed.push(Series {
            label: label.clone(),
            x: t.clone(),
            y: trace.column("velocity").unwrap_or(&[]).to_vec(),
        });
        command.push(Series {
            label: label.clone(),
            x: t,
            y: trace.column("u").unwrap_or(&[]).to_vec(),
        });
    }
    let panels = [
        PanelPlot {
            title: format!("Speed at the samples ({w} rad/s, (21) from t = {t_on} s)"),
            x_label: "t [s]".into(),
            y_label: "ω [rad/s]".into(),
            series: speed,
            log_x: false,
            log_y: false,
        },
        PanelPlot {
            title: "Command u".into(),
            x_label: "t [s]".into(),
            y_label: "u [N m]".into(),
            series: command,
            log_x: false,
            log_y: false,
        },
    ];
    ctx.figure(
        "rep-fig5-both.png",
        "Fig. 5: 2 rad/s, with and without the disturbance (21)",
        "Fig. 5: at 2 rad/s the undisturbed tracking the paper shows, the stall under the full disturbance with K2 = 0, the largest fraction of (21) that K2 = 0 survives, and the low-pass K2 that survives and rejects the full one",
        &panels,
        2,
    );
}

/// The claims of the speed-range table, declared once.
fn table_specs() -> [ClaimSpec; 4] {
    let [track_low, track_high] = TRACK_BAND;
    let [reject_low, reject_high] = REJECT_BAND;
    [
        ClaimSpec {
            source: "Sec. 4, Figs. 3–4; speed-range table".into(),
            statement: "the linear design loses stability at low speed".into(),
            paper: "unstable at 8 rad/s, stable at 20–40 rad/s".into(),
            criterion: all_of(
                vec![
                    Criterion::Includes {
                        values: LINEAR_UNSTABLE.to_vec(),
                        rule: "unstable at {values} rad/s".into(),
                    },
                    Criterion::Includes {
                        values: LINEAR_STABLE.to_vec(),
                        rule: "stable at {values} rad/s".into(),
                    },
                    Criterion::SameMembers {
                        rule: "and the simulation agrees with the poles at every speed".into(),
                    },
                ],
                ", ",
            ),
        },
        ClaimSpec {
            source: "Sec. 4, Fig. 5; speed-range table".into(),
            statement: format!(
                "the nonlinear design tracks every constant reference from {track_low} to \
                 {track_high} rad/s"
            )
            .into(),
            paper: "tracks 2 rad/s (Fig. 5) and 20–40 rad/s (Fig. 2)".into(),
            criterion: all_of(
                vec![Criterion::Covers {
                    low: track_low,
                    high: track_high,
                    rule: "settles at every table speed in {low}–{high} rad/s".into(),
                }],
                "",
            ),
        },
        ClaimSpec {
            source: "Sec. 4; speed-range table".into(),
            statement: format!(
                "the nonlinear design rejects (21) at every constant speed from {reject_low} to \
                 {reject_high} rad/s"
            )
            .into(),
            paper: "rejected at 20, 30, 40 rad/s (Fig. 2)".into(),
            criterion: all_of(
                vec![Criterion::Covers {
                    low: reject_low,
                    high: reject_high,
                    rule: "every table speed in {low}–{high} rad/s".into(),
                }],
                "",
            ),
        },
        ClaimSpec {
            source: "beyond the paper; speed-range table".into(),
            statement: "a K2 designed for a low-pass W̃ (feedback within the revolution) widens \
                        the speed range where (21) is rejected"
                .into(),
            paper: "—".into(),
            criterion: all_of(
                vec![
                    below_target("rejects at a lower speed than K2 = 0"),
                    Criterion::Covers {
                        low: f64::NEG_INFINITY,
                        high: f64::INFINITY,
                        rule: "at every speed K2 = 0 rejects".into(),
                    },
                ],
                " and ",
            ),
        },
    ]
}

/// One constant speed of the speed-range table.
struct SpeedRow {
    /// The speed (rad/s).
    speed: f64,
    /// The uncompensated error (at the samples, between them); `None`: the rotor stalls.
    unc: Option<(f64, f64)>,
    /// Spectral radius of the linear design's small-signal loop at the speed.
    radius: f64,
    /// One cell per design, in the order of [`SpeedRange::names`].
    cells: Vec<Cell>,
}

/// The speed-range study, run: its rows, and what the table, the claims and the figure
/// need besides them.
struct SpeedRange {
    /// The designs compared, in the order of each row's cells.
    names: Vec<&'static str>,
    /// One row per table speed, slowest first.
    rows: Vec<SpeedRow>,
    /// The plant (for the estimate of the ripple between the samples).
    plant: FirstOrderRotor,
    /// Largest slope of the disturbance over the angle.
    slope: f64,
    /// The sample angle Δθ (rad).
    angle: f64,
}

impl SpeedRange {
    /// The parabola estimate of the ripple between the samples at `w`.
    fn estimate(&self, w: f64) -> f64 {
        between_estimate(&self.plant, self.slope, self.angle, w)
    }

    /// The speeds at which design `d`'s cell satisfies `pred`.
    fn speeds(&self, d: usize, pred: &dyn Fn(&Cell) -> bool) -> Vec<f64> {
        self.rows
            .iter()
            .filter(|r| pred(&r.cells[d]))
            .map(|r| r.speed)
            .collect()
    }

    /// Speeds as the claims print them: first–last, and how many of the table's.
    fn range(&self, v: &[f64]) -> String {
        match (v.first(), v.last()) {
            (Some(a), Some(b)) => {
                format!("{a}–{b} rad/s ({} of {} speeds)", v.len(), self.rows.len())
            }
            _ => "none".into(),
        }
    }

    /// The speeds at which design `d` is stable and rejects the disturbance.
    fn rejects(&self, d: usize) -> Vec<f64> {
        self.speeds(d, &|c: &Cell| c.stable && c.revs_to_reject.is_some())
    }
}

/// The speed-range study.
fn table_claims(ctx: &mut Ctx<'_>) {
    let study = match speed_range(ctx.results) {
        Ok(v) => v,
        Err(why) => {
            unmeasured_all(ctx, table_specs(), &why);
            return;
        }
    };
    let mut md = table_markdown(&study);
    write_table_csv(ctx, &study, &mut md);
    table_judge(ctx, &study);
    ctx.notes.push(md);
    table_figure(ctx, &study);
}

/// Runs the study on the Fig. 2 plant and settings: the linear design of Fig. 4, the
/// paper's nonlinear one, the low-pass K2 of Fig. 5 and the exact interval; why it
/// cannot be run otherwise.
fn speed_range(results: &Results) -> Result<SpeedRange, String> {
    let (r2, _) = find_run(results, FIG2, "nonlinear")?;
    let (r4, _) = find_run(results, FIG4, "linear")?;
    let (r5, _) = find_run(results, FIG5, "nonlinear_k2")?;
    let plant = first_order(&r2.scenario)?.clone();
    let nl = r2
        .scenario
        .controller("nonlinear")
        .ok_or("no nonlinear")?
        .clone();
    let designs = vec![
        (
            "linear (20 rad/s)",
            r4.scenario.controller("linear").ok_or("no linear")?.clone(),
        ),
        ("nonlinear, K2 = 0 (the paper)", nl.clone()),
        (
            "nonlinear, low-pass K2",
            r5.scenario
                .controller("nonlinear_k2")
                .ok_or("no nonlinear_k2")?
                .clone(),
        ),
        (
            "nonlinear, exact interval, K2 = 0",
            with_exact_interval(&nl)?,
        ),
    ];
    let sim = r2.scenario.simulation;
    let Some(series) = series_of(&plant.input_disturbance).cloned() else {
        return Err("the scenario has no position disturbance".into());
    };
    let slope = max_slope(&series);
    let angle = repetitive_config(&nl).map_or(TAU / 36.0, |c| c.params().sample_angle);
    let rows = speed_rows(&plant, &designs, &sim, angle);
    Ok(SpeedRange {
        names: designs.iter().map(|(name, _)| *name).collect(),
        rows,
        plant,
        slope,
        angle,
    })
}

/// Every table speed: the uncompensated error, the linear loop's radius, and each design
/// with the disturbance switched in and from rest.
fn speed_rows(
    plant: &FirstOrderRotor,
    designs: &[(&str, ControllerSpec)],
    sim: &Simulation,
    angle: f64,
) -> Vec<SpeedRow> {
    let dist = &plant.input_disturbance;
    let lin_cfg = repetitive_config(&designs[0].1)
        .ok()
        .map(|c| c.params().clone());
    let (a, b, _, psi) = plant.state_space();
    TABLE_SPEEDS
        .par_iter()
        .map(|&w| {
            // Every run of a row is independent: they go to the pool one by one, so that
            // the slowest row (1 rad/s: 1 ms steps for minutes of simulated time) does not
            // hold one core while the other idles.
            let (unc, runs): (_, Vec<_>) = rayon::join(
                || uncompensated(plant, dist, w, angle, sim),
                || {
                    designs
                        .par_iter()
                        .map(|(_, d)| {
                            rayon::join(
                                || table_run(plant, dist, d, w, RUN_REVS, sim),
                                || from_rest_run(plant, d, w, sim),
                            )
                        })
                        .collect()
                },
            );
            let u0 = unc.map_or(w, |u| u.0);
            let cells = runs
                .iter()
                .map(|((r, dense, t_on), rest)| cell(r, dense.as_ref(), *t_on, u0, rest, w))
                .collect();
            let radius = lin_cfg.as_ref().map_or(f64::NAN, |p| {
                let InnerLoop::Linear { standard_speed } = p.inner_loop else {
                    return f64::NAN;
                };
                loop_radius(
                    a,
                    b * psi,
                    p.sample_angle,
                    p.period_samples,
                    &p.k2,
                    Some(standard_speed),
                    w,
                )
            });
            SpeedRow {
                speed: w,
                unc,
                radius,
                cells,
            }
        })
        .collect()
}

/// A cell of the Markdown table: revolutions to reject and the residual, or why not.
fn cell_text(c: &Cell) -> String {
    match (&c.stop, c.revs_to_reject) {
        (Some(s), _) => format!("✗ {}", stop_word(s)),
        (None, Some(n)) if c.stable => format!("{n} rev · {}", sci(c.residual)),
        (None, _) if !c.stable => format!("✗ grows · {}", sci(c.residual)),
        (None, _) => format!("— · {}", sci(c.residual)),
    }
}

/// The Markdown table, with the paragraph that says how to read it.
fn table_markdown(study: &SpeedRange) -> String {
    let mut md = format!(
        "Speed-range study (not in the paper). Each run starts at the speed (plant and \
         compensator in equilibrium there), the disturbance (21) is switched in after \
         {SETTLE_REVS} revolutions, and the run lasts {RUN_REVS} more. A cell gives the \
         revolutions after the switch-in from which every revolution's largest error at the \
         samples stays below {} of the uncompensated error (the rotor held by D·ω, or the \
         whole speed where that rotor stalls), and the largest error at the samples over the \
         last revolution (rad/s); ✗ marks a run that stopped (the shaft reversed or stalled: \
         assumption A3) or whose error grew. \"rest\": started from rest without \
         disturbance, the revolution from which the error at the samples stays below {} of \
         the speed (✗: never within {REST_REVS} revolutions, or the run stopped). \
         \"between\": the largest error between the samples over the last revolution \
         (nonlinear, K2 = 0), against the estimate (B_v/J)·max|v1'|·Δθ²/(8ω). \
         \"ρ(linear)\": spectral radius of the linear design's small-signal loop.\n\n",
        percent(REJECTED),
        percent(REST_SETTLED),
    );
    let _ = write!(md, "| ω [rad/s] | uncompensated | ρ(linear) |");
    for name in &study.names {
        let _ = write!(md, " {name} | rest |");
    }
    let _ = writeln!(md, " between | estimate |");
    let _ = write!(md, "|---|---|---|");
    for _ in &study.names {
        let _ = write!(md, "---|---|");
    }
    let _ = writeln!(md, "---|---|");
    for r in &study.rows {
        let _ = write!(
            md,
            "| {} | {} | {:.3} |",
            r.speed,
            r.unc.map_or("stalls".into(), |u| format!("{:.3}", u.0)),
            r.radius
        );
        for c in &r.cells {
            let rest = match (c.from_rest, &c.from_rest_stop) {
                (Some(n), _) => format!("{n} rev"),
                (None, Some(s)) => format!("✗ {}", stop_word(s)),
                (None, None) => "✗".into(),
            };
            let _ = write!(md, " {} | {rest} |", cell_text(c));
        }
        let _ = writeln!(
            md,
            " {} | {} |",
            sci(r.cells.get(1).map_or(f64::NAN, |c| c.between)),
            sci(study.estimate(r.speed))
        );
    }
    md
}

/// Writes the table as CSV beside the report and points to it under the Markdown table
/// `md`; a note if it cannot be written.
fn write_table_csv(ctx: &mut Ctx<'_>, study: &SpeedRange, md: &mut String) {
    let mut csv =
        String::from("speed,uncompensated_at_samples,uncompensated_between,linear_radius");
    for name in &study.names {
        let n = name.replace([' ', ',', '(', ')', '='], "_");
        let _ = write!(
            csv,
            ",{n}_stopped,{n}_stable,{n}_revs_to_reject,{n}_residual,{n}_between,{n}_first_revolution,{n}_from_rest"
        );
    }
    csv.push('\n');
    for r in &study.rows {
        let _ = write!(
            csv,
            "{},{},{},{}",
            r.speed,
            r.unc.map_or(f64::NAN, |u| u.0),
            r.unc.map_or(f64::NAN, |u| u.1),
            r.radius
        );
        for c in &r.cells {
            let _ = write!(
                csv,
                ",{},{},{},{},{},{},{}",
                c.stop.as_ref().map_or("", stop_word),
                c.stable,
                c.revs_to_reject.map_or(String::new(), |n| n.to_string()),
                c.residual,
                c.between,
                c.first_rev,
                c.from_rest.map_or(String::new(), |n| n.to_string())
            );
        }
        csv.push('\n');
    }
    let (abs, rel) = report_file(ctx.results, "rep-speed-range.csv");
    match std::fs::write(&abs, csv) {
        Ok(()) => {
            let _ = write!(md, "\n(also as CSV: `{}`)\n", rel.display());
        }
        Err(e) => ctx
            .notes
            .push(format!("rep-speed-range.csv could not be written: {e}")),
    }
}

/// The claims judged on the table (linear stability, tracking, rejection, the low-pass
/// K2), and the note on the exact interval.
fn table_judge(ctx: &mut Ctx<'_>, study: &SpeedRange) {
    let rows = &study.rows;
    let all: Vec<f64> = rows.iter().map(|r| r.speed).collect();
    let subset = |members: &[f64], of: &[f64]| Observation::Members {
        members: members.to_vec(),
        of: of.to_vec(),
    };
    let [linear_spec, track_spec, reject_spec, k2_spec] = table_specs();
    let lin_stable = study.speeds(0, &|c: &Cell| c.stable);
    let lin_unstable: Vec<f64> = rows
        .iter()
        .filter(|r| !r.cells[0].stable)
        .map(|r| r.speed)
        .collect();
    let theory_unstable: Vec<f64> = rows
        .iter()
        .filter(|r| r.radius > 1.0)
        .map(|r| r.speed)
        .collect();
    let measured = observed(
        vec![
            subset(&lin_unstable, &all),
            subset(&lin_stable, &all),
            subset(&lin_unstable, &theory_unstable),
        ],
        format!(
            "stable (simulated) at {}; unstable at {}; small-signal spectral radius > 1 at {}",
            study.range(&lin_stable),
            lin_unstable
                .iter()
                .map(|w| w.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            theory_unstable
                .iter()
                .map(|w| w.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    );
    ctx.claims.push(linear_spec.judge(measured));
    let rest_ok = study.speeds(1, &|c: &Cell| c.from_rest.is_some());
    let [track_low, track_high] = TRACK_BAND;
    let (fastest, slowest) = rows
        .iter()
        .filter(|r| r.speed >= track_low && r.speed <= track_high)
        .filter_map(|r| r.cells[1].from_rest)
        .fold((usize::MAX, 0), |(a, b), n| (a.min(n), b.max(n)));
    let measured = observed(
        vec![subset(&rest_ok, &all)],
        format!(
            "started from rest without disturbance, settles (error at the samples below {} of \
             the speed from some revolution on, within {REST_REVS}) at {}, in {fastest}–{slowest} \
             revolutions (the echo of the start-up); the linear design from rest at {}",
            percent(REST_SETTLED),
            study.range(&rest_ok),
            study.range(&study.speeds(0, &|c: &Cell| c.from_rest.is_some()))
        ),
    );
    ctx.claims.push(track_spec.judge(measured));
    let rej = study.rejects(1);
    let (fewest, most) = rows
        .iter()
        .filter_map(|r| r.cells[1].revs_to_reject.filter(|_| r.cells[1].stable))
        .fold((usize::MAX, 0), |(a, b), n| (a.min(n), b.max(n)));
    let measured = observed(
        vec![subset(&rej, &all)],
        format!(
            "rejected (below {} of uncompensated, in {fewest}–{most} revolutions) at {}",
            percent(REJECTED),
            study.range(&rej)
        ),
    );
    ctx.claims.push(reject_spec.judge(measured));
    let rej_k2 = study.rejects(2);
    let lowest = |v: &[f64]| v.first().copied().unwrap_or(f64::INFINITY);
    // The first revolution after the switch-in at the band's lowest speed, with and
    // without the low-pass K2.
    let first_rev_at = |d: usize| {
        rows.iter()
            .find(|r| r.speed == REJECT_BAND[0])
            .map_or(f64::NAN, |r| r.cells[d].first_rev)
    };
    let measured = observed(
        vec![
            Observation::Relative {
                value: lowest(&rej_k2),
                target: lowest(&rej),
            },
            subset(&rej_k2, &rej),
        ],
        format!(
            "low-pass K2 rejects at {} against {} for K2 = 0; in the first revolution after the \
             switch-in the largest error at {} rad/s is {} with it against {} without",
            study.range(&rej_k2),
            study.range(&rej),
            REJECT_BAND[0],
            sci(first_rev_at(2)),
            sci(first_rev_at(1))
        ),
    );
    ctx.claims.push(k2_spec.judge(measured));
    let rej_exact = study.rejects(3);
    ctx.notes.push(format!(
        "The exact-interval inner loop (`interval = \"exact\"`: the interval the model needs \
         to turn Δθ while going from ω_i to ũ_i) makes ω_{{i+1}} = ũ_i exact without \
         disturbance (tested), but it does not widen the range: it rejects at {}, the paper's \
         Δθ/ω_i at {}.",
        study.range(&rej_exact),
        study.range(&rej)
    ));
}

/// Figure: the residual, the ripple, the revolutions to reject and the linear loop's
/// radius over the speed.
fn table_figure(ctx: &mut Ctx<'_>, study: &SpeedRange) {
    let rows = &study.rows;
    let all: Vec<f64> = rows.iter().map(|r| r.speed).collect();
    let mut res_series = Vec::new();
    let mut revs_series = Vec::new();
    for (d, name) in study.names.iter().enumerate() {
        let pts: Vec<(f64, f64, f64)> = rows
            .iter()
            .filter(|r| r.cells[d].stable)
            .map(|r| {
                (
                    r.speed,
                    r.cells[d].residual.max(1e-16),
                    r.cells[d].revs_to_reject.map_or(f64::NAN, |n| n as f64),
                )
            })
            .collect();
        res_series.push(Series {
            label: (*name).into(),
            x: pts.iter().map(|p| p.0).collect(),
            y: pts.iter().map(|p| p.1).collect(),
        });
        revs_series.push(Series {
            label: (*name).into(),
            x: pts.iter().map(|p| p.0).collect(),
            y: pts.iter().map(|p| p.2).collect(),
        });
    }
    let panels = [
        PanelPlot {
            title: "Largest |e| at the samples, last revolution".into(),
            x_label: "ω [rad/s]".into(),
            y_label: "max |e| [rad/s]".into(),
            series: res_series,
            log_x: true,
            log_y: true,
        },
        PanelPlot {
            title: "Uncompensated, and between the samples".into(),
            x_label: "ω [rad/s]".into(),
            y_label: "max |e| [rad/s]".into(),
            series: vec![
                Series {
                    label: "uncompensated (held by D·ω)".into(),
                    x: rows
                        .iter()
                        .filter(|r| r.unc.is_some())
                        .map(|r| r.speed)
                        .collect(),
                    y: rows.iter().filter_map(|r| r.unc.map(|u| u.0)).collect(),
                },
                Series {
                    label: "between samples, nonlinear".into(),
                    x: all.clone(),
                    y: rows.iter().map(|r| r.cells[1].between).collect(),
                },
                Series {
                    label: "estimate max|v1'|Δθ²/(8Jω)".into(),
                    x: all.clone(),
                    y: all.iter().map(|&w| study.estimate(w)).collect(),
                },
            ],
            log_x: true,
            log_y: true,
        },
        PanelPlot {
            title: format!("Revolutions to reject (21) below {}", percent(REJECTED)),
            x_label: "ω [rad/s]".into(),
            y_label: "revolutions [-]".into(),
            series: revs_series,
            log_x: true,
            log_y: false,
        },
        PanelPlot {
            title: "Linear design: small-signal spectral radius".into(),
            x_label: "ω [rad/s]".into(),
            y_label: "ρ [-]".into(),
            series: vec![
                Series {
                    label: "ρ of the loop".into(),
                    x: all.clone(),
                    y: rows.iter().map(|r| r.radius).collect(),
                },
                Series {
                    label: "stability limit ρ = 1".into(),
                    x: vec![all[0], all[all.len() - 1]],
                    y: vec![1.0, 1.0],
                },
            ],
            log_x: true,
            log_y: false,
        },
    ];
    ctx.figure(
        "rep-speed-range.png",
        "Speed-range study: the four designs from 1 to 100 rad/s",
        "Speed range: residual error at the samples (and between them) and revolutions to reject, for each design and constant speed; a design missing at a speed stopped or grew there",
        &panels,
        2,
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Asked for from the pool's threads at once, each fraction is computed once, and
    /// every caller gets its value.
    #[test]
    fn a_remembered_fraction_is_computed_once_however_many_threads_ask() {
        let memo: Memo<f64> = Memo::default();
        let calls = AtomicUsize::new(0);
        let xs = [1.0, 0.5, 0.75, 0.5, 1.0, 0.625, 0.75, 0.5, 1.0, 0.625];
        let got: Vec<f64> = xs
            .par_iter()
            .map(|&x| {
                memo.get(x, |x| {
                    calls.fetch_add(1, Ordering::SeqCst);
                    std::thread::sleep(std::time::Duration::from_millis(5));
                    2.0 * x
                })
            })
            .collect();
        assert_eq!(got, xs.map(|x| 2.0 * x));
        assert_eq!(calls.load(Ordering::SeqCst), 4);
    }

    fn scenario(name: &str) -> Scenario {
        Scenario::from_file(
            &Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../scenarios")
                .join(format!("{name}.toml")),
        )
        .unwrap()
    }

    /// The table's "between" column reads the dense trace, whose points between the span
    /// ends are interpolated at most `sample_time` apart: at the speeds where the spans
    /// are longest it is the maximum of a trace ten times denser to three digits, the
    /// printed ones (the samples themselves are the same: `sample_time` does not move the
    /// spans).
    #[test]
    fn the_ripple_between_the_samples_is_resolved_by_the_dense_trace() {
        let f2 = scenario(FIG2);
        let plant = first_order(&f2).unwrap().clone();
        let dist = plant.input_disturbance.clone();
        let nonlinear = f2.controller("nonlinear").unwrap();
        let mut fine = f2.simulation;
        fine.sample_time /= 10.0;
        for w in [3.0, 10.0] {
            let between = |sim: &Simulation| {
                let (r, dense, t_on) = table_run(&plant, &dist, nonlinear, w, RUN_REVS, sim);
                let rest = from_rest_run(&plant, nonlinear, w, sim);
                (
                    cell(&r, dense.as_ref(), t_on, w, &rest, w),
                    dense.map_or(0, |d| d.len()),
                )
            };
            let ((shipped, n), (finer, n_fine)) = (between(&f2.simulation), between(&fine));
            eprintln!(
                "{w} rad/s: {:.6e} ({n} rows) against {:.6e} ({n_fine} rows)",
                shipped.between, finer.between
            );
            assert_eq!(shipped.residual, finer.residual, "the samples are the same");
            assert!(n_fine > 5 * n / 2, "{n} against {n_fine} rows");
            assert!((shipped.between / finer.between - 1.0).abs() < 1e-3, "{w}");
        }
    }

    /// The speed-range study at four of its speeds.
    #[test]
    fn reduced_speed_range() {
        let f2 = scenario(FIG2);
        let f4 = scenario(FIG4);
        let f5 = scenario(FIG5);
        let plant = first_order(&f2).unwrap().clone();
        let dist = plant.input_disturbance.clone();
        let angle = TAU / 36.0;
        let cell_at = |spec: &ControllerSpec, w: f64| {
            let u0 = uncompensated(&plant, &dist, w, angle, &f2.simulation).map_or(w, |u| u.0);
            let (r, dense, t_on) = table_run(&plant, &dist, spec, w, RUN_REVS, &f2.simulation);
            let rest = from_rest_run(&plant, spec, w, &f2.simulation);
            cell(&r, dense.as_ref(), t_on, u0, &rest, w)
        };
        let linear = f4.controller("linear").unwrap();
        let nonlinear = f2.controller("nonlinear").unwrap();
        let k2 = f5.controller("nonlinear_k2").unwrap();
        // The linear design: unstable at 8 rad/s (the shaft reverses), stable at 20.
        let c = cell_at(linear, 8.0);
        assert!(!c.stable && matches!(c.stop, Some(StopReason::Reversed { .. })));
        assert!(cell_at(linear, 20.0).revs_to_reject.is_some());
        // The nonlinear design rejects at 4 and 40 rad/s within a few revolutions, down
        // to the rounding error at the samples; the ripple between them remains.
        for w in [4.0, 40.0] {
            let c = cell_at(nonlinear, w);
            assert!(c.stable, "{w}");
            assert!(c.revs_to_reject.is_some_and(|n| n <= 5), "{w}: {c:?}");
            assert!(c.residual < 1e-9, "{w}: {c:?}");
            let est = between_estimate(&plant, max_slope(series_of(&dist).unwrap()), angle, w);
            assert!(
                (c.between / est - 1.0).abs() < 0.2,
                "{w}: {} vs {est}",
                c.between
            );
            assert!(c.from_rest.is_some(), "{w}");
        }
        // 2 rad/s: K2 = 0 stalls in the first revolution; the low-pass K2 rejects.
        let c = cell_at(nonlinear, 2.0);
        assert!(matches!(c.stop, Some(StopReason::Stalled { .. })));
        let c = cell_at(k2, 2.0);
        assert!(c.stable && c.revs_to_reject.is_some(), "{c:?}");
    }

    #[test]
    fn levels_and_revolutions() {
        let r = Reference::Steps {
            initial: 20.0,
            steps: vec![(6.0, 30.0), (9.0, 40.0)],
        };
        assert_eq!(
            levels(&r, 12.0),
            vec![(0.0, 6.0, 20.0), (6.0, 9.0, 30.0), (9.0, 12.0, 40.0)]
        );
        // A trace at 36 samples a revolution: whole revolutions of 36 rows.
        let mut tr = TimeResponse::new(
            vec![
                ColumnSpec::new("t", "s", ""),
                ColumnSpec::new("position", "rad", ""),
            ],
            200,
        );
        for k in 0..200 {
            tr.push(&[k as f64 * 0.01, k as f64 * TAU / 36.0]);
        }
        // A switch at sample 10's time: that sample closes the turn before (it sees nothing
        // of the switch), so the first turn after it is the next 36 samples …
        let revs = revolutions(&tr, 0.1);
        assert_eq!(revs[0], 11..47);
        assert!(revs.iter().all(|r| r.len() == 36));
        assert_eq!(revs.len(), 5);
        // … whichever side of t_on the event location put that sample, to rounding (on
        // the time, the later side started the turn one sample later) …
        for off in [-1e-13, 1e-13] {
            assert_eq!(
                revolutions(&tr, 0.1 + off)[0],
                11..47,
                "t_on = 0.1 {off:+e}"
            );
        }
        // … and a switch between samples 10 and 11 starts it at sample 11 as well.
        assert_eq!(revolutions(&tr, 0.105)[0], 11..47);
        // From rest: sample 0 is the initial state, the first turn is samples 1–36.
        assert_eq!(revolutions(&tr, 0.0)[0], 1..37);
    }
}
