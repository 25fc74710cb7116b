//! Guo & Bodson, augmented-error AFC: Section V (Figs. 9–14), Lemma 1 and Theorem 1.
//!
//! The section's claims are declared once, as data, in [`claims`]. Five groups measure
//! them, each on its own scenario and in parallel (the longest reruns the 20 µs
//! continuous-time references): each returns one [`Measurement`] per claim of the group,
//! in the declared order, and draws its figures; [`section`] judges every claim with
//! [`ClaimSpec::judge`], so a claim whose scenario is missing keeps its declared text.

use crate::claim::{ClaimSpec, Criterion, Measurement, Observation};
use crate::{Figure, Measured, Results, ScenarioResult, Section, draw_figure};
use eccentric_design::afc::{AfcForm, AfcSpec, Discretization};
use eccentric_design::lti::{Polynomial, TransferFunction};
use eccentric_sim::afc_theory::ContinuousAfc;
use eccentric_sim::controller::build_afc;
use eccentric_sim::disturbance::{Disturbance, FrequencyProfile};
use eccentric_sim::metrics::rms;
use eccentric_sim::ode::Integrator;
use eccentric_sim::plant::{LtiPlant, Mass, TwoMassSpringDamper};
use eccentric_sim::plot::{PanelPlot, Series};
use eccentric_sim::scenario::{ControllerKind, LtiModel, PlantSpec, Run, Scenario};
use eccentric_sim::simulate::{Simulated, Simulation, simulate};
use eccentric_sim::trace::TimeResponse;
use rayon::prelude::*;

const FIG11: &str = "afc-fig11";
const FIG12: &str = "afc-fig12";
const FIG14: &str = "afc-fig14";
/// The scenarios this section reads.
pub(super) const SCENARIOS: &[&str] = &[FIG11, FIG12, FIG14];
const PAPER: &str = "X. Guo and M. Bodson, “Adaptive cancellation of a sinusoidal \
                     disturbance with rapidly varying frequency using an augmented error \
                     algorithm”";

/// Output spacing of the continuous-time reference integrations (s): the instants at
/// which a divergence is detected and Lemma 1's ‖φ‖ is read.
const CONTINUOUS_OUTPUT: f64 = 1e-3;
/// Relative tolerance of those integrations (adaptive Dormand–Prince 5(4), the step
/// chosen between outputs): as close to a fine RK4 reference as the 20 µs RK4 they
/// replaced, both at the rounding floor, in about a seventh of the time (issue 9;
/// `afc_theory`'s test).
const CONTINUOUS_RTOL: f64 = 1e-13;
/// How the reports name that integration.
const CONTINUOUS_TEXT: &str = "Dormand–Prince, rtol 1e-13, read every 1 ms";

/// One σ of the robustness sweep: σ, the late RMS over the open loop's (a completed run)
/// and the time the run diverged (one that stopped).
type SweepPoint = (f64, Option<f64>, Option<f64>);

/// The σ of the robustness sweep (Fig. 12 and beyond): the paper names only 1000 and 100
/// (see `docs/errata.md#afc-5`).
const SIGMAS: [f64; 16] = [
    1000.0, 500.0, 300.0, 200.0, 150.0, 100.0, 70.0, 50.0, 30.0, 20.0, 15.0, 10.0, 5.0, 3.0, 2.0,
    1.0,
];

/// "Good performance" in Fig. 12 (%): a late RMS below this fraction of the open loop's.
/// The claims' criteria, the sweep's "good down to" and the figure's line all read it.
const GOOD_PERCENT: f64 = 5.0;
/// [`GOOD_PERCENT`] as a fraction (`5 / 100` rounds to the same double as `0.05`).
const GOOD: f64 = GOOD_PERCENT / 100.0;

/// The sample times at which the residual is compared with the hold's prediction (s).
const HOLD_SAMPLE_TIMES: [f64; 2] = [1e-3, 5e-4];
/// The sample times at which the sampled loop is compared with the continuous one (s).
const CONVERGENCE_SAMPLE_TIMES: [f64; 3] = [2e-3, 1e-3, 5e-4];

/// The section's notes: static text, one Markdown file each.
const NOTES: [&str; 4] = [
    include_str!("../notes/afc/01-frequency-profile.md"),
    include_str!("../notes/afc/02-disturbance-sign.md"),
    include_str!("../notes/afc/03-sampling.md"),
    include_str!("../notes/afc/04-pseudo-gradient.md"),
];

fn pct(x: f64) -> String {
    format!("{:.2} %", 100.0 * x)
}

/// The late window: the scenario's window `late`, else the last third of the run.
fn late_window(s: &Scenario) -> (f64, f64) {
    s.windows.iter().find(|w| w.name == "late").map_or_else(
        || (2.0 * s.simulation.duration / 3.0, s.simulation.duration),
        |w| (w.start, w.end),
    )
}

fn run<'r>(res: &'r ScenarioResult, name: &str) -> Measured<&'r Run> {
    res.run(name).ok_or_else(|| {
        format!(
            "scenario `{}` has no controller `{name}`",
            res.scenario.name
        )
    })
}

fn completed<'r>(res: &'r ScenarioResult, name: &str) -> Measured<&'r TimeResponse> {
    let r = run(res, name)?;
    match &r.result.stop {
        Some(stop) => Err(format!(
            "`{}/{name}` stopped at t = {:.3} s: {}",
            res.scenario.name, stop.t, stop.reason
        )),
        None => Ok(&r.result.trace),
    }
}

fn late_rms(trace: &TimeResponse, (a, b): (f64, f64)) -> Measured<f64> {
    rms(trace, "y", a, b).ok_or_else(|| "the trace has no samples in the late window".into())
}

fn lti(s: &Scenario) -> Measured<(&LtiPlant, &LtiModel)> {
    match &s.plant {
        PlantSpec::Lti { plant, model } => Ok((plant, model)),
        _ => Err(format!("scenario `{}` does not have an LTI plant", s.name)),
    }
}

fn profile(plant: &LtiPlant) -> Measured<FrequencyProfile> {
    match plant.disturbance() {
        Disturbance::Time { profile, .. } => Ok(*profile),
        _ => Err("the disturbance is not a time-domain disturbance".into()),
    }
}

fn spec<'s>(s: &'s Scenario, name: &str) -> Measured<&'s AfcSpec> {
    match s.controller(name).map(|c| &c.kind) {
        Some(ControllerKind::Afc { spec, .. }) => Ok(spec),
        Some(_) => Err(format!("controller `{name}` of `{}` is not an AFC", s.name)),
        None => Err(format!("scenario `{}` has no controller `{name}`", s.name)),
    }
}

/// Runs `spec` on the scenario's plant with `sim`.
fn simulate_spec(s: &Scenario, spec: &AfcSpec, sim: &Simulation) -> Measured<Simulated> {
    let mut c = build_afc(spec).map_err(|e| e.to_string())?;
    Ok(simulate(
        s.plant.plant(),
        &s.reference,
        s.sensor,
        &mut c,
        sim,
    ))
}

/// The scenario's timing with another sample time (the plant's integration kept: RK4's step
/// length, or the adaptive integrator's tolerances).
fn resampled(s: &Scenario, h: f64, duration: f64) -> Simulation {
    let mut sim = s.simulation;
    let ratio = h / sim.sample_time;
    sim.sample_time = h;
    sim.duration = duration;
    if let Integrator::Rk4 { substeps } = &mut sim.integrator {
        *substeps = ((f64::from(*substeps) * ratio).round() as u32).max(1);
    }
    sim
}

fn continuous(s: &Scenario, spec: &AfcSpec) -> Measured<ContinuousAfc> {
    let (plant, _) = lti(s)?;
    ContinuousAfc::new(
        plant.system(),
        plant.disturbance(),
        &spec.plant_estimate,
        spec.prefilter.as_ref().map(|p| &p.0),
        spec.gain,
        spec.algorithm,
    )
}

/// When the continuous-time loop of controller `name` diverges over the scenario's
/// duration (a state beyond its divergence threshold), if it does.
fn continuous_divergence(s: &Scenario, name: &str) -> Measured<Option<f64>> {
    let spec = spec(s, name)?;
    let m = continuous(s, spec)?;
    let mut x = m.initial_state(spec.theta0);
    let outputs = (s.simulation.duration / CONTINUOUS_OUTPUT).round() as usize;
    Ok(m.integrate_adaptive(
        &mut x,
        0.0,
        s.simulation.duration,
        outputs,
        CONTINUOUS_RTOL,
        s.simulation.divergence_threshold,
        |_, _| {},
    ))
}

/// Max |y| over consecutive bins of `bin` seconds: (bin centres, maxima).
fn envelope(trace: &TimeResponse, bin: f64) -> (Vec<f64>, Vec<f64>) {
    let (t, y) = (trace.t(), trace.column("y").unwrap_or(&[]));
    let mut out_t = Vec::new();
    let mut out_y: Vec<f64> = Vec::new();
    let mut current = usize::MAX;
    for (ti, yi) in t.iter().zip(y) {
        let b = (ti / bin).floor() as usize;
        if b != current {
            current = b;
            out_t.push((b as f64 + 0.5) * bin);
            out_y.push(0.0);
        }
        let last = out_y.len() - 1;
        out_y[last] = out_y[last].max(yi.abs());
    }
    (out_t, out_y)
}

/// Least-squares line `y = a x + b`: `(a, b, R²)`.
fn fit_line(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    let a = sxy / sxx;
    (a, my - a * mx, (sxy * sxy) / (sxx * syy))
}

fn series(label: &str, x: Vec<f64>, y: Vec<f64>) -> Series {
    Series {
        label: label.into(),
        x,
        y,
    }
}

fn panel(title: &str, y_label: &str, log_y: bool, series: Vec<Series>) -> PanelPlot {
    PanelPlot {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: y_label.into(),
        series,
        log_x: false,
        log_y,
    }
}

fn column(trace: &TimeResponse, name: &str) -> Vec<f64> {
    trace.column(name).map(<[f64]>::to_vec).unwrap_or_default()
}

/// What one group of claims drew while measuring: its figures, and the notes that say
/// why a figure could not be drawn.
struct Part<'r> {
    results: &'r Results,
    figures: Vec<Figure>,
    notes: Vec<String>,
}

impl Part<'_> {
    /// Draws `panels` into `file` in the report folder and links it, or notes why not.
    fn figure(
        &mut self,
        file: &str,
        title: &str,
        caption: &str,
        panels: &[PanelPlot],
        columns: usize,
    ) {
        match draw_figure(self.results, file, title, caption, panels, columns) {
            Ok(f) => self.figures.push(f),
            Err(note) => self.notes.push(note),
        }
    }
}

/// Every claim of a group not measured, for the same reason.
fn unmeasured<const N: usize>(why: &str) -> [Measured<Measurement>; N] {
    std::array::from_fn(|_| Err(why.to_owned()))
}

fn missing(scenario: &str) -> String {
    format!("scenario `{scenario}` was not found under scenarios/")
}

pub(super) fn section(results: &Results) -> Section {
    let present: Vec<&str> = SCENARIOS
        .iter()
        .copied()
        .filter(|n| results.get(n).is_some())
        .collect();
    let (fig11, fig12, fig14) = (results.get(FIG11), results.get(FIG12), results.get(FIG14));
    // The two-mass model names its masses, springs and dampers in eq. (18)'s statement.
    let two_mass =
        fig11
            .and_then(|res| lti(&res.scenario).ok())
            .and_then(|(_, model)| match model {
                LtiModel::TwoMass(m) => Some(m),
                _ => None,
            });
    let specs = claims(two_mass);
    // The groups of claims are independent (each reruns its own loops, the longest the
    // 20 µs continuous-time references): measured in parallel, gathered in this order,
    // which is the order of `claims`.
    type Group<'r> = Box<dyn Fn(&mut Part<'r>) -> Vec<Measured<Measurement>> + Send + Sync + 'r>;
    let groups: Vec<Group<'_>> = vec![
        Box::new(move |part| match fig11 {
            Some(res) => plant_claims(part, res).into(),
            None => unmeasured::<3>(&missing(FIG11)).into(),
        }),
        Box::new(move |part| match fig11 {
            Some(res) => fig11_claims(part, res).into(),
            None => unmeasured::<3>(&missing(FIG11)).into(),
        }),
        Box::new(move |part| match fig11 {
            Some(res) => theory_claims(part, res).into(),
            None => unmeasured::<3>(&missing(FIG11)).into(),
        }),
        Box::new(move |part| match fig12 {
            Some(res) => fig12_claims(part, res, fig11).into(),
            None => unmeasured::<2>(&missing(FIG12)).into(),
        }),
        Box::new(move |part| match fig14 {
            Some(res) => fig14_claims(part, res).into(),
            None => unmeasured::<1>(&missing(FIG14)).into(),
        }),
    ];
    let parts: Vec<(Vec<Measured<Measurement>>, Part<'_>)> = groups
        .par_iter()
        .map(|group| {
            let mut part = Part {
                results,
                figures: Vec::new(),
                notes: Vec::new(),
            };
            let measured = group(&mut part);
            (measured, part)
        })
        .collect();
    let mut measured = Vec::with_capacity(specs.len());
    let mut figures = Vec::new();
    let mut notes: Vec<String> = NOTES.iter().map(|n| n.trim_end().to_owned()).collect();
    for (m, part) in parts {
        measured.extend(m);
        figures.extend(part.figures);
        notes.extend(part.notes);
    }
    // Each group returns as many measurements as it has claims (its array type), so the
    // two lists are the same length; were they not, no declared claim would be dropped.
    let mut measured = measured.into_iter();
    let claims = specs
        .iter()
        .map(|spec| {
            spec.judge(measured.next().unwrap_or_else(|| {
                Err("the section measured fewer claims than it declares".into())
            }))
        })
        .collect();
    Section {
        title: "Augmented-error adaptive feedforward cancellation — Section V (Figs. 9–14), \
                Lemma 1, Theorem 1"
            .into(),
        paper: PAPER.into(),
        scenarios: present.into_iter().map(str::to_owned).collect(),
        claims,
        figures,
        notes,
    }
}

/// A late RMS below `fraction` of the open loop's, the bound printed as a percentage.
fn late_rms_below(fraction: f64) -> Criterion {
    Criterion::Below {
        bound: fraction,
        rule: "late RMS below {bound:%} % of open loop".into(),
    }
}

/// The section's claims, declared once, in the order the groups measure them; `plant`
/// (Fig. 11's two-mass model) names its parameters in eq. (18)'s statement where known.
fn claims(plant: Option<&TwoMassSpringDamper>) -> [ClaimSpec; 12] {
    [
        // Eq. (18), the disturbance profile (Fig. 9) and the open loop (Fig. 10).
        ClaimSpec {
            source: "Sec. V, eq. (18)".into(),
            statement: plant.map_or(
                "the two-mass system has the transfer function (18)".into(),
                |m| {
                    format!(
                        "the two-mass-spring-damper with m1 = {}, m2 = {}, k1 = {}, k2 = {}, \
                         c1 = {}, c2 = {}, output the second mass's acceleration, control on \
                         the second mass, has the transfer function (18)",
                        m.m1, m.m2, m.k1, m.k2, m.c1, m.c2
                    )
                    .into()
                },
            ),
            paper: "P(s) = s²(s² + 2s + 200) / ((s² + 0.382s + 38.2)(s² + 2.618s + 261.8))".into(),
            criterion: Criterion::All {
                parts: vec![
                    Criterion::Below {
                        bound: 1e-9,
                        rule: "numerator exact to {bound:e}".into(),
                    },
                    Criterion::Below {
                        bound: 1e-4,
                        rule: "denominator within {bound:%} % of the printed, rounded factors"
                            .into(),
                    },
                ],
                joiner: "; ",
            },
        },
        ClaimSpec {
            source: "Sec. V, Fig. 9".into(),
            statement: "the disturbance frequency changes quickly between 3 and 33 rad/s".into(),
            paper: "ω_d(t) between 3 and 33 rad/s (profile not printed)".into(),
            criterion: Criterion::Spans {
                low: 3.0,
                high: 33.0,
                tolerance: 1e-6,
                rule: "spans [{low}, {high}] rad/s".into(),
            },
        },
        ClaimSpec {
            source: "Sec. V, Fig. 10".into(),
            statement: "the open-loop output (no compensation) is the disturbance filtered by \
                        the stable plant"
                .into(),
            paper: "Fig. 10: a bounded output of amplitude about 3".into(),
            // The run's completing is checked where it is measured: a run that stopped
            // leaves the claim not measured.
            criterion: Criterion::Below {
                bound: 0.0,
                rule: "all poles in the open left half-plane and the run completes".into(),
            },
        },
        // Fig. 11.
        ClaimSpec {
            source: "Sec. V, Fig. 11 (top)".into(),
            statement: "with all initial conditions zero and g = 100, the pseudo-gradient \
                        algorithm makes the system unstable (P is not SPR)"
                .into(),
            paper: "unstable, although the open-loop system is stable".into(),
            criterion: Criterion::All {
                parts: vec![
                    Criterion::Observed {
                        rule: "both the sampled and the continuous-time loops diverge".into(),
                    },
                    Criterion::Above {
                        bound: 0.0,
                        rule: "with a positive fitted growth rate".into(),
                    },
                ],
                joiner: ", ",
            },
        },
        ClaimSpec {
            source: "Sec. V, Fig. 11 (bottom)".into(),
            statement: "with all initial conditions zero and g = 100, the augmented error \
                        algorithm drives the output to zero"
                .into(),
            paper: "y → 0".into(),
            criterion: late_rms_below(0.01),
        },
        ClaimSpec {
            source: "implementation check".into(),
            statement: "what the augmented error leaves at the samples is the zero-order \
                        hold: P has feedthrough, so y(t_k) shows the command of the last \
                        interval, centred half a sample earlier"
                .into(),
            paper: "(continuous time: y → 0)".into(),
            criterion: Criterion::Every {
                count: Some(HOLD_SAMPLE_TIMES.len()),
                part: Box::new(Criterion::Below {
                    bound: 0.25,
                    rule: "measured residual within {bound:%} % of the hold's, and halving with h"
                        .into(),
                }),
            },
        },
        // Lemma 1, the sampling, Theorem 1, on Fig. 11's loop.
        ClaimSpec {
            source: "Sec. II, Lemma 1 and eq. (10)".into(),
            statement: "with P̂ = P, the parameter error φ = θ − θ* obeys dφ/dt = −g w_F \
                        w_Fᵀ φ: ‖φ(t)‖ ≤ ‖φ(0)‖, and φ → 0 exponentially when w_F is \
                        persistently exciting"
                .into(),
            paper: "‖φ(t)‖ ≤ ‖φ(0)‖; exponential convergence under PE".into(),
            criterion: Criterion::All {
                parts: vec![
                    Criterion::InRange {
                        low: f64::NEG_INFINITY,
                        high: 1e-9,
                        rule: "no increase beyond {high:e} ‖φ(0)‖,".into(),
                    },
                    Criterion::Below {
                        bound: 0.0,
                        rule: "a negative slope".into(),
                    },
                    Criterion::InRange {
                        low: 0.8,
                        high: f64::INFINITY,
                        rule: "with R² ≥ {low}".into(),
                    },
                ],
                joiner: " ",
            },
        },
        ClaimSpec {
            source: "implementation check".into(),
            statement: "the sampled augmented-error loop converges to the paper's \
                        continuous-time loop as the sample time shrinks"
                .into(),
            paper: "the paper's algorithm is continuous-time".into(),
            criterion: Criterion::Every {
                count: Some(CONVERGENCE_SAMPLE_TIMES.len() - 1),
                part: Box::new(Criterion::InRange {
                    low: 1.6,
                    high: 2.6,
                    rule: "first order (the θ step is explicit): each halving of h divides the \
                           gap by {low}–{high}"
                        .into(),
                }),
            },
        },
        ClaimSpec {
            source: "Sec. IV, Theorem 1, eqs. (16)–(17)".into(),
            statement: "the AFC with augmented error is equivalent to the LTV compensator \
                        dx_c/dt = (A_d − g B Bᵀ) x_c − g B (y − P̂[u]), u = [0 1] x_c, \
                        B = R w_F, which contains the internal model A_d"
                .into(),
            paper: "equivalent (x_c = R θ)".into(),
            criterion: Criterion::All {
                parts: vec![
                    Criterion::InRange {
                        low: f64::NEG_INFINITY,
                        high: 1e-9,
                        rule: "equal to rounding: below {high:e} of max |u|".into(),
                    },
                    Criterion::Observed {
                        rule: "sample for sample".into(),
                    },
                ],
                joiner: ", ",
            },
        },
        // Fig. 12.
        ClaimSpec {
            source: "Sec. V, Fig. 12".into(),
            statement: "with P̂ = σ/(s + σ) · P, good performance is obtained for σ ≥ 100 \
                        (σ = 1000 and σ = 100)"
                .into(),
            paper: "good performance for σ = 1000 and 100".into(),
            criterion: Criterion::Every {
                count: Some(2),
                part: Box::new(Criterion::Below {
                    bound: GOOD,
                    rule: "both below {bound:%} % of open loop".into(),
                }),
            },
        },
        ClaimSpec {
            source: "Sec. V, Fig. 12".into(),
            statement: "for smaller σ (σ = 10, σ = 1) the performance is not good: where \
                        does it break down?"
                .into(),
            paper: "good performance only if σ is large enough (σ ≥ 100)".into(),
            criterion: Criterion::Every {
                count: Some(2),
                part: Box::new(Criterion::InRange {
                    low: GOOD,
                    high: f64::INFINITY,
                    rule: "σ = 10 and σ = 1 are not good (above {low:%} % of open loop, or \
                           unstable)"
                        .into(),
                }),
            },
        },
        // Figs. 13–14.
        ClaimSpec {
            source: "Sec. V, Figs. 13–14".into(),
            statement: "with the control on the first mass and the approximate inverse \
                        1000/(s + 1000) · P2⁻¹(s) in front of the plant, the augmented error \
                        algorithm (P̂ = P) greatly suppresses the output"
                .into(),
            paper: "the plant output is greatly suppressed compared with the open loop \
                    (Fig. 10)"
                .into(),
            criterion: late_rms_below(0.05),
        },
    ]
}

/// Eq. (18), the disturbance profile (Fig. 9) and the open loop (Fig. 10): the first
/// three of [`claims`].
fn plant_claims(out: &mut Part<'_>, res: &ScenarioResult) -> [Measured<Measurement>; 3] {
    let s = &res.scenario;
    let eq18 = (|| -> Measured<Measurement> {
        let (plant, model) = lti(s)?;
        let LtiModel::TwoMass(m) = model else {
            return Err("the plant is not the two-mass-spring-damper".into());
        };
        if m.control != Mass::Second {
            return Err("the control does not act on the second mass".into());
        }
        let p = plant
            .command_path()
            .map_err(|e| e.to_string())?
            .normalized();
        let num_paper = [1.0, 2.0, 200.0, 0.0, 0.0];
        let den_paper =
            Polynomial::new(&[1.0, 0.382, 38.2]).mul(&Polynomial::new(&[1.0, 2.618, 261.8]));
        let num_gap = p
            .num()
            .coefficients()
            .iter()
            .zip(num_paper)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
            + (p.num().coefficients().len() as f64 - 5.0).abs();
        let den_gap = p
            .den()
            .coefficients()
            .iter()
            .zip(den_paper.coefficients())
            .map(|(a, b)| (a - b).abs() / b.abs())
            .fold(0.0, f64::max);
        let mut quads: Vec<(f64, f64)> = p
            .poles()
            .map_err(|e| e.to_string())?
            .iter()
            .filter(|z| z.im > 0.0)
            .map(|z| (-2.0 * z.re, z.norm_sqr()))
            .collect();
        quads.sort_by(|a, b| a.1.total_cmp(&b.1));
        let factors: Vec<String> = quads
            .iter()
            .map(|(a, b)| format!("(s² + {a:.5} s + {b:.4})"))
            .collect();
        Ok(Measurement {
            observation: Observation::Each(vec![
                Observation::Value(num_gap),
                Observation::Value(den_gap),
            ]),
            ours: format!(
                "built from the masses, springs and dampers: P(s) = ({}) / ({}) = s²(s² + 2s + \
                 200) / {}; largest gap to the printed numerator {num_gap:.1e}, to the printed \
                 factors' product {:.3} % (their rounding)",
                p.num(),
                p.den(),
                factors.join(""),
                100.0 * den_gap
            ),
        })
    })();

    let fig9 = (|| -> Measured<Measurement> {
        let (plant, _) = lti(s)?;
        let p = profile(plant)?;
        let (lo, hi) = p.range(s.simulation.duration);
        let n = 10_000;
        let dt = s.simulation.duration / n as f64;
        let max_rate = (0..n)
            .map(|k| ((p.frequency((k + 1) as f64 * dt) - p.frequency(k as f64 * dt)) / dt).abs())
            .fold(0.0, f64::max);
        Ok(Measurement {
            observation: Observation::Values(vec![lo, hi]),
            ours: format!(
                "ω_d(t) = 18 − 15 cos(2πt/5 s): range [{lo:.3}, {hi:.3}] rad/s over the run, \
                 |dω_d/dt| up to {max_rate:.1} rad/s²; at the low end the frequency doubles \
                 within 0.4 of its own period"
            ),
        })
    })();

    let fig10 = (|| -> Measured<Measurement> {
        let (plant, _) = lti(s)?;
        let trace = completed(res, "open_loop")?;
        let poles = plant.system().poles().map_err(|e| e.to_string())?;
        let slowest = poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
        let w = late_window(s);
        let r = late_rms(trace, w)?;
        let peak = trace
            .column("y")
            .map_or(0.0, |y| y.iter().fold(0.0, |m: f64, v| m.max(v.abs())));
        Ok(Measurement {
            observation: Observation::Value(slowest),
            ours: format!(
                "poles' largest real part {slowest:.3} 1/s (stable); RMS y over [{:.0}, {:.0}] \
                 s = {r:.4}, peak |y| = {peak:.3}",
                w.0, w.1
            ),
        })
    })();

    // Figs. 9 and 10.
    if let (Ok((plant, _)), Ok(trace)) = (lti(s), completed(res, "open_loop"))
        && let Ok(p) = profile(plant)
    {
        let t = trace.t().to_vec();
        let w: Vec<f64> = t.iter().map(|&tt| p.frequency(tt)).collect();
        let panels = [
            panel(
                "Disturbance force d(t) on the second mass",
                "d [N]",
                false,
                vec![series(
                    "d(t) = cos(α_d − 1)",
                    t.clone(),
                    column(trace, "disturbance"),
                )],
            ),
            panel(
                "Disturbance frequency ω_d(t)",
                "ω_d [rad/s]",
                false,
                vec![series("ω_d = 18 − 15 cos(2πt/5)", t.clone(), w)],
            ),
            panel(
                "Open-loop output (Fig. 10)",
                "y [m/s²]",
                false,
                vec![series("y, u = 0", t, column(trace, "y"))],
            ),
        ];
        out.figure(
            "afc-fig9-10.png",
            "AFC, Figs. 9–10: disturbance, its frequency, open-loop output",
            "Figs. 9–10 reproduced: the disturbance and its frequency profile (our choice, not \
             printed), and the open-loop acceleration of the second mass",
            &panels,
            3,
        );
    }
    [eq18, fig9, fig10]
}

/// Growth of a diverging run: (rate 1/s, R², start of the fit, end) of ln max|y| per
/// 0.1 s bin, from the first bin above ten times `reference` to the end.
fn growth(trace: &TimeResponse, reference: f64) -> Option<(f64, f64, f64, f64)> {
    let (bt, by) = envelope(trace, 0.1);
    let first = by.iter().position(|v| *v > 10.0 * reference)?;
    let x: Vec<f64> = bt[first..].to_vec();
    let y: Vec<f64> = by[first..].iter().map(|v| v.ln()).collect();
    if x.len() < 3 {
        return None;
    }
    let (a, _, r2) = fit_line(&x, &y);
    Some((a, r2, x[0], *x.last()?))
}

/// Fig. 11: the gradient's instability, the augmented error's cancellation and what
/// the sampling leaves of it.
fn fig11_claims(out: &mut Part<'_>, res: &ScenarioResult) -> [Measured<Measurement>; 3] {
    let w = late_window(&res.scenario);
    let open = completed(res, "open_loop").and_then(|t| late_rms(t, w).map(|r| (t, r)));
    let grad = fig11_gradient(res, w, &open);
    let ae = fig11_augmented(res, w, &open);
    let floor = fig11_floor(res, w, &open);
    if let (Ok((ol_trace, _)), Some(g), Ok(ae)) = (
        open.clone(),
        res.run("gradient"),
        completed(res, "augmented_error"),
    ) {
        fig11_figure(out, w, ol_trace, &g.result.trace, ae);
    }
    [grad, ae, floor]
}

/// The open loop over Fig. 11's late window: its trace and its late RMS.
type OpenLoop<'r> = Measured<(&'r TimeResponse, f64)>;

/// Largest |y| of a trace (0 without the column).
fn peak_y(trace: &TimeResponse) -> f64 {
    trace
        .column("y")
        .map_or(0.0, |y| y.iter().fold(0.0, |m: f64, v| m.max(v.abs())))
}

/// The gradient goes unstable: the sampled loop stops, its growth rate, and whether the
/// continuous-time loop diverges too.
fn fig11_gradient(
    res: &ScenarioResult,
    w: (f64, f64),
    open: &OpenLoop<'_>,
) -> Measured<Measurement> {
    let s = &res.scenario;
    let (ol_trace, _) = open.clone()?;
    let ol_peak = peak_y(ol_trace);
    let r = run(res, "gradient")?;
    let Some(stop) = &r.result.stop else {
        // The sampled loop did not diverge: the claim fails whatever the continuous
        // loop does, and there is no growth to fit.
        let late = late_rms(&r.result.trace, w)?;
        return Ok(Measurement {
            observation: Observation::Each(vec![
                Observation::Fact(false),
                Observation::Value(f64::NAN),
            ]),
            ours: format!("the run completed; late RMS y = {late:.3e}"),
        });
    };
    let (rate, r2, a, b) = growth(&r.result.trace, ol_peak).ok_or("no growth phase found")?;
    // The continuous-time loop, to show the instability is the algorithm's.
    let cont_stop = continuous_divergence(s, "gradient")?;
    Ok(Measurement {
        // The sampled loop diverged (it stopped); whether both did is the continuous
        // loop's answer.
        observation: Observation::Each(vec![
            Observation::Fact(cont_stop.is_some()),
            Observation::Value(rate),
        ]),
        ours: format!(
            "sampled loop: {} at t = {:.2} s; max|y| per 0.1 s grows as e^(λt), λ = \
             {rate:.1} 1/s (doubling every {:.0} ms; fit over [{a:.2}, {b:.2}] s, R² = \
             {r2:.2}; the growth comes in bursts as ω_d sweeps); continuous-time loop \
             ({CONTINUOUS_TEXT}): {}",
            stop.reason,
            stop.t,
            1e3 * std::f64::consts::LN_2 / rate,
            match cont_stop {
                Some(t) => format!(
                    "diverges too (a state above {:.0e} at t = {t:.2} s)",
                    s.simulation.divergence_threshold
                ),
                None => "stays bounded".into(),
            }
        ),
    })
}

/// The augmented error drives the output to zero and θ to θ*.
fn fig11_augmented(
    res: &ScenarioResult,
    w: (f64, f64),
    open: &OpenLoop<'_>,
) -> Measured<Measurement> {
    let s = &res.scenario;
    let (_, ol) = open.clone()?;
    let trace = completed(res, "augmented_error")?;
    let r = late_rms(trace, w)?;
    let ratio = r / ol;
    let spec = spec(s, "augmented_error")?;
    let m = continuous(s, spec)?;
    let ts = m
        .nominal_parameters()
        .ok_or("the disturbance is not a single fundamental")?;
    let th = [column(trace, "theta_c"), column(trace, "theta_s")];
    let k = th[0].len().saturating_sub(1);
    let gap = (th[0][k] - ts[0]).hypot(th[1][k] - ts[1]);
    Ok(Measurement {
        observation: Observation::Relative {
            value: r,
            target: ol,
        },
        ours: format!(
            "late RMS y = {r:.2e} = {} of open loop ({ol:.3}); θ({:.0} s) = ({:.4}, \
             {:.4}), ‖θ − θ*‖ = {gap:.1e}",
            pct(ratio),
            s.simulation.duration,
            th[0][k],
            th[1][k]
        ),
    })
}

/// The late RMS the hold predicts at sample time `h`: the feedthrough shows u_{k−1},
/// centred half a sample before t_k, |D| |θ*| ω_d h/2 in amplitude, over the late window.
fn hold_predicted(d_u: f64, ts: [f64; 2], p: &FrequencyProfile, h: f64, w: (f64, f64)) -> f64 {
    let n = 20_000;
    let ms: f64 = (0..n)
        .map(|k| {
            let t = w.0 + (w.1 - w.0) * k as f64 / n as f64;
            let a = d_u.abs() * ts[0].hypot(ts[1]) * p.frequency(t) * h / 2.0;
            a * a / 2.0
        })
        .sum::<f64>()
        / n as f64;
    ms.sqrt()
}

/// What is left: the hold, and what the discretisation choices buy.
fn fig11_floor(res: &ScenarioResult, w: (f64, f64), open: &OpenLoop<'_>) -> Measured<Measurement> {
    let s = &res.scenario;
    let (_, ol) = open.clone()?;
    let spec0 = spec(s, "augmented_error")?;
    let (plant, _) = lti(s)?;
    let p = profile(plant)?;
    let m = continuous(s, spec0)?;
    let ts = m
        .nominal_parameters()
        .ok_or("the disturbance is not a single fundamental")?;
    let d_u = plant.system().d()[(0, 0)];
    let mut rows = Vec::new();
    let mut deviations = Vec::new();
    for h in HOLD_SAMPLE_TIMES {
        let sim = resampled(s, h, s.simulation.duration);
        let mut sp = spec0.clone();
        sp.sample_time = h;
        sp.command_lead = h / 2.0;
        let tr = simulate_spec(s, &sp, &sim)?;
        if tr.stop.is_some() {
            return Err(format!("the run at h = {h} s stopped"));
        }
        let got = late_rms(&tr.trace, w)?;
        let predicted = hold_predicted(d_u, ts, &p, h, w);
        deviations.push((got / predicted - 1.0).abs());
        rows.push(format!(
            "h = {} ms: {} of open loop, the hold predicts {}",
            h * 1e3,
            pct(got / ol),
            pct(predicted / ol)
        ));
    }
    let mut naive = spec0.clone();
    naive.regressor_discretization = Discretization::Zoh;
    naive.command_lead = 0.0;
    let tr = simulate_spec(s, &naive, &s.simulation)?;
    let naive_ratio = match &tr.stop {
        None => pct(late_rms(&tr.trace, w)? / ol),
        Some(st) => format!("diverged at {:.2} s", st.t),
    };
    Ok(Measurement {
        observation: Observation::Values(deviations),
        ours: format!(
            "{}; with the naive sampling (regressor filtered by the ZOH model, command at \
             α_k without lead) the late RMS is {naive_ratio}",
            rows.join("; ")
        ),
    })
}

/// The fitted exponential over the gradient's growth phase, for the envelope panel.
fn fitted_growth(gradient: &TimeResponse, ol_trace: &TimeResponse) -> Option<Series> {
    let (rate, _, a, b) = growth(gradient, peak_y(ol_trace))?;
    let (bt, by) = envelope(gradient, 0.1);
    let first = bt.iter().position(|t| *t >= a)?;
    let x: Vec<f64> = bt[first..].to_vec();
    let y: Vec<f64> = by[first..].iter().map(|v| v.ln()).collect();
    let (_, c, _) = fit_line(&x, &y);
    Some(series(
        "fitted e^(λt)",
        vec![a, b],
        vec![(rate * a + c).exp(), (rate * b + c).exp()],
    ))
}

/// Figure: the gradient's envelope against the open loop, the augmented error's output,
/// its parameters and its last 2 s.
fn fig11_figure(
    out: &mut Part<'_>,
    w: (f64, f64),
    ol_trace: &TimeResponse,
    gradient: &TimeResponse,
    ae: &TimeResponse,
) {
    let (et, ey) = envelope(gradient, 0.1);
    let (ot, oy) = envelope(ol_trace, 0.1);
    let mut grad_series = vec![
        series("gradient, max |y| per 0.1 s", et, ey),
        series("open loop, max |y| per 0.1 s", ot, oy),
    ];
    if let Some(fitted) = fitted_growth(gradient, ol_trace) {
        grad_series.push(fitted);
    }
    let t = ae.t().to_vec();
    let panels = [
        panel(
            "Pseudo-gradient, g = 100 (Fig. 11 top): |y| envelope, log scale",
            "max |y| [m/s²]",
            true,
            grad_series,
        ),
        panel(
            "Augmented error, g = 100 (Fig. 11 bottom)",
            "y [m/s²]",
            false,
            vec![series("augmented error", t.clone(), column(ae, "y"))],
        ),
        panel(
            "Augmented error: parameters θ",
            "θ [N]",
            false,
            vec![
                series("θ_c", t.clone(), column(ae, "theta_c")),
                series("θ_s", t, column(ae, "theta_s")),
            ],
        ),
        panel("Augmented error, the last 2 s (zoom)", "y [m/s²]", false, {
            let end = w.1;
            let start = ae.t().partition_point(|x| *x < end - 2.0);
            vec![series(
                "y",
                ae.t()[start..].to_vec(),
                column(ae, "y")[start..].to_vec(),
            )]
        }),
    ];
    out.figure(
        "afc-fig11.png",
        "AFC, Fig. 11: pseudo-gradient vs augmented error, g = 100",
        "Fig. 11 reproduced: the pseudo-gradient diverges (log envelope, with the fitted \
         exponential), the augmented error cancels the disturbance; θ converges to θ* = \
         (−0.540, −0.841)",
        &panels,
        2,
    );
}

/// Lemma 1, exponential convergence, Theorem 1 and the discretisation, on Fig. 11's loop.
fn theory_claims(out: &mut Part<'_>, res: &ScenarioResult) -> [Measured<Measurement>; 3] {
    let s = &res.scenario;
    let spec0 = match spec(s, "augmented_error") {
        Ok(spec0) => spec0,
        Err(why) => return unmeasured(&why),
    };
    let mut plots = TheoryPlots::default();
    let lemma = lemma_claim(s, spec0, &mut plots);
    if let Some(sampled) = sampled_distance(res, spec0) {
        plots.lemma.push(sampled);
    }
    let conv = convergence_claim(s, spec0, &mut plots);
    let ltv = ltv_claim(res, spec0, &mut plots);
    theory_figure(out, plots);
    [lemma, conv, ltv]
}

/// What the theory claims draw, gathered as they are measured (a step that fails part way
/// keeps what it drew).
#[derive(Default)]
struct TheoryPlots {
    /// ‖θ − θ*‖ of the continuous loop and the sampled one.
    lemma: Vec<Series>,
    /// θ_c per sample time (0: the continuous loop): `(h, t, θ_c)`.
    conv: Vec<(f64, Vec<f64>, Vec<f64>)>,
    /// The difference of the two forms' commands.
    ltv: Vec<Series>,
}

/// Lemma 1 along the continuous loop: ‖φ‖ never increases, and falls exponentially.
fn lemma_claim(s: &Scenario, spec0: &AfcSpec, plots: &mut TheoryPlots) -> Measured<Measurement> {
    let m = continuous(s, spec0)?;
    let ts = m
        .nominal_parameters()
        .ok_or("the disturbance is not a single fundamental")?;
    let mut x = m.initial_state(spec0.theta0);
    let outputs = (s.simulation.duration / CONTINUOUS_OUTPUT).round() as usize;
    let mut last = f64::INFINITY;
    let (mut worst, mut first, mut pts_t, mut pts_n) =
        (f64::NEG_INFINITY, f64::NAN, Vec::new(), Vec::new());
    let mut k = 0usize;
    let stop = m.integrate_adaptive(
        &mut x,
        0.0,
        s.simulation.duration,
        outputs,
        CONTINUOUS_RTOL,
        1e9,
        |t, x| {
            let l = m.layout();
            let n = (x[l.theta()] - ts[0]).hypot(x[l.theta() + 1] - ts[1]);
            if first.is_nan() {
                first = n;
            }
            worst = worst.max(n - last);
            last = n;
            if k.is_multiple_of(10) {
                pts_t.push(t);
                pts_n.push(n);
            }
            k += 1;
        },
    );
    if stop.is_some() {
        return Err("the continuous loop diverged".into());
    }
    // Exponential convergence: fit ln‖φ‖ while it is above 1e-10.
    let upto = pts_n.iter().position(|n| *n < 1e-10).unwrap_or(pts_n.len());
    let ln: Vec<f64> = pts_n[..upto].iter().map(|v| v.ln()).collect();
    let (rate, _, r2) = fit_line(&pts_t[..upto], &ln);
    plots
        .lemma
        .push(series("continuous loop", pts_t.clone(), pts_n.clone()));
    Ok(Measurement {
        observation: Observation::Each(vec![
            Observation::Relative {
                value: worst,
                target: first,
            },
            Observation::Value(rate),
            Observation::Value(r2),
        ]),
        ours: format!(
            "continuous loop of Fig. 11 ({CONTINUOUS_TEXT}): ‖φ‖ from {first:.3} to \
             {last:.1e} at {:.0} s; largest increase between readings {:.1e} (relative \
             to ‖φ(0)‖); fitted \
             ln‖φ‖ slope −{:.2} 1/s (R² = {r2:.2}) over [0, {:.1}] s",
            s.simulation.duration,
            worst.max(0.0) / first,
            -rate,
            pts_t.get(upto.saturating_sub(1)).copied().unwrap_or(0.0)
        ),
    })
}

/// ‖θ − θ*‖ of the sampled loop (h = 1 ms), for the Lemma 1 panel.
fn sampled_distance(res: &ScenarioResult, spec0: &AfcSpec) -> Option<Series> {
    let trace = completed(res, "augmented_error").ok()?;
    let ts = continuous(&res.scenario, spec0)
        .ok()
        .and_then(|m| m.nominal_parameters())?;
    let n: Vec<f64> = column(trace, "theta_c")
        .iter()
        .zip(column(trace, "theta_s"))
        .map(|(a, b)| (a - ts[0]).hypot(b - ts[1]))
        .collect();
    Some(series("sampled loop, h = 1 ms", trace.t().to_vec(), n))
}

/// The sampled loop converges to the continuous one as the sample time shrinks.
fn convergence_claim(
    s: &Scenario,
    spec0: &AfcSpec,
    plots: &mut TheoryPlots,
) -> Measured<Measurement> {
    let horizon = 5.0;
    let m = continuous(s, spec0)?;
    let mut x = m.initial_state(spec0.theta0);
    let outputs = (horizon / CONTINUOUS_OUTPUT).round() as usize;
    let (mut ct, mut cth) = (Vec::new(), Vec::new());
    let stride = (1e-2 / CONTINUOUS_OUTPUT).round() as usize;
    let mut k = 0usize;
    m.integrate_adaptive(
        &mut x,
        0.0,
        horizon,
        outputs,
        CONTINUOUS_RTOL,
        1e9,
        |t, x| {
            if k.is_multiple_of(stride) {
                let l = m.layout();
                ct.push(t);
                cth.push([x[l.theta()], x[l.theta() + 1]]);
            }
            k += 1;
        },
    );
    let mut gaps = Vec::new();
    for h in CONVERGENCE_SAMPLE_TIMES {
        let mut sp = spec0.clone();
        sp.sample_time = h;
        sp.command_lead = h / 2.0;
        let tr = simulate_spec(s, &sp, &resampled(s, h, horizon))?;
        let (tc, ts_) = (column(&tr.trace, "theta_c"), column(&tr.trace, "theta_s"));
        let gap = ct
            .iter()
            .zip(&cth)
            .filter_map(|(t, th)| {
                let k = (t / h).round() as usize;
                (k < tc.len()).then(|| (tc[k] - th[0]).hypot(ts_[k] - th[1]))
            })
            .fold(0.0, f64::max);
        plots.conv.push((h, tr.trace.t().to_vec(), tc));
        gaps.push((h, gap));
    }
    plots
        .conv
        .push((0.0, ct.clone(), cth.iter().map(|v| v[0]).collect()));
    let (text, ratios) = crate::refinement(&gaps);
    Ok(Measurement {
        ours: format!("max over [0, {horizon}] s of ‖θ_sampled − θ_continuous‖: {text}"),
        observation: Observation::Values(ratios),
    })
}

/// Theorem 1: the LTV form, run as its own closed loop, gives the same command.
fn ltv_claim(
    res: &ScenarioResult,
    spec0: &AfcSpec,
    plots: &mut TheoryPlots,
) -> Measured<Measurement> {
    let s = &res.scenario;
    let ae = completed(res, "augmented_error")?;
    let mut sp = spec0.clone();
    sp.form = AfcForm::Ltv;
    let tr = simulate_spec(s, &sp, &s.simulation)?;
    if tr.stop.is_some() {
        return Err("the LTV run stopped".into());
    }
    let (ua, ub) = (column(ae, "u"), column(&tr.trace, "u"));
    let umax = ua.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
    let du: Vec<f64> = ua.iter().zip(&ub).map(|(a, b)| (a - b).abs()).collect();
    let worst = du.iter().fold(0.0, |m: f64, v| m.max(*v));
    let (ta, tb) = (column(ae, "theta_c"), column(&tr.trace, "theta_c"));
    let th_gap = ta
        .iter()
        .zip(&tb)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    // max |Δu| per 0.1 s (bins where the two agree exactly are left out of the log plot).
    let mut env_t = Vec::new();
    let mut env_y = Vec::new();
    for (chunk_t, chunk) in ae.t().chunks(100).zip(du.chunks(100)) {
        env_t.push(chunk_t[0]);
        env_y.push(chunk.iter().fold(0.0, |m: f64, v| m.max(*v)));
    }
    plots.ltv = vec![series("max |u_adaptive − u_LTV| per 0.1 s", env_t, env_y)];
    Ok(Measurement {
        observation: Observation::Each(vec![
            Observation::Relative {
                value: worst,
                target: umax,
            },
            Observation::Fact(ua.len() == ub.len()),
        ]),
        ours: format!(
            "the two forms run as separate closed loops on Fig. 11 ({} samples each): max \
             |u_adaptive − u_LTV| = {worst:.1e} ({:.1e} of max |u|); max |θ_c − (Rᵀx_c)_1| \
             = {th_gap:.1e}",
            ua.len(),
            worst / umax
        ),
    })
}

/// Figure: one panel per theory claim that drew something.
fn theory_figure(out: &mut Part<'_>, plots: TheoryPlots) {
    let TheoryPlots {
        lemma: lemma_plot,
        conv: conv_plot,
        ltv: ltv_plot,
    } = plots;
    let mut panels = Vec::new();
    if !lemma_plot.is_empty() {
        panels.push(panel(
            "Lemma 1: ‖θ − θ*‖, log scale",
            "‖θ − θ*‖ [N]",
            true,
            lemma_plot,
        ));
    }
    if !conv_plot.is_empty() {
        panels.push(panel(
            "θ_c of the sampled loops and the continuous loop",
            "θ_c [N]",
            false,
            conv_plot
                .into_iter()
                .map(|(h, t, y)| {
                    series(
                        &if h > 0.0 {
                            format!("sampled, h = {} ms", h * 1e3)
                        } else {
                            "continuous".into()
                        },
                        t,
                        y,
                    )
                })
                .collect(),
        ));
    }
    if !ltv_plot.is_empty() {
        panels.push(panel(
            "Theorem 1: command of the parameter form minus the LTV form",
            "|Δu| [N]",
            true,
            ltv_plot,
        ));
    }
    if !panels.is_empty() {
        out.figure(
            "afc-theory.png",
            "AFC: Lemma 1, sampling, Theorem 1",
            "Lemma 1 (‖θ − θ*‖ never increases; continuous loop, and the sampled loop down to \
             its hold floor), the sampled loops against the continuous loop, and the LTV \
             form's command against the parameter form's",
            &panels,
            3,
        );
    }
}

/// Fig. 12: the robustness to P̂ = σ/(s + σ) · P, and the sweep of σ that finds where
/// it breaks down.
fn fig12_claims(
    out: &mut Part<'_>,
    res: &ScenarioResult,
    fig11: Option<&ScenarioResult>,
) -> [Measured<Measurement>; 2] {
    let s = &res.scenario;
    let w = late_window(s);
    // The open loop of Fig. 10 (same plant and disturbance), run here if absent.
    let ol = (|| -> Measured<f64> {
        if let Some(Ok(t)) = fig11.map(|r| completed(r, "open_loop")) {
            return late_rms(t, w);
        }
        let mut c = eccentric_sim::controller::OpenLoop;
        let r = simulate(
            s.plant.plant(),
            &s.reference,
            s.sensor,
            &mut c,
            &s.simulation,
        );
        late_rms(&r.trace, w)
    })();
    let ol = match ol {
        Ok(v) => v,
        Err(why) => return unmeasured(&why),
    };
    let describe = |name: &str| -> Measured<(String, Option<f64>)> {
        let r = run(res, name)?;
        Ok(match &r.result.stop {
            Some(st) => (format!("diverges (at t = {:.1} s)", st.t), None),
            None => {
                let v = late_rms(&r.result.trace, w)? / ol;
                (pct(v), Some(v))
            }
        })
    };
    // A diverged run's residual is unbounded: judged as infinite.
    let residual = |v: Option<f64>| v.unwrap_or(f64::INFINITY);
    let good = (|| -> Measured<Measurement> {
        let (a, ra) = describe("sigma_1000")?;
        let (b, rb) = describe("sigma_100")?;
        Ok(Measurement {
            observation: Observation::Values(vec![residual(ra), residual(rb)]),
            ours: format!("late RMS y relative to open loop: σ = 1000: {a}; σ = 100: {b}"),
        })
    })();

    // Where it breaks down: the sweep of σ, on the same plant and disturbance.
    let mut sweep_pts: Vec<SweepPoint> = Vec::new();
    let bad = (|| -> Measured<Measurement> {
        let (c, rc) = describe("sigma_10")?;
        let (d, rd) = describe("sigma_1")?;
        let base = spec(s, "sigma_100")?;
        let (plant, _) = lti(s)?;
        let p = plant.command_path().map_err(|e| e.to_string())?;
        // The σ are independent runs: spread over the cores, kept in their order.
        let points: Vec<Measured<SweepPoint>> = SIGMAS
            .par_iter()
            .map(|&sigma| {
                let mut sp = base.clone();
                sp.plant_estimate = TransferFunction::new(&[sigma], &[1.0, sigma])
                    .map_err(|e| e.to_string())?
                    .series(&p);
                let r = simulate_spec(s, &sp, &s.simulation)?;
                Ok(match &r.stop {
                    Some(st) => (sigma, None, Some(st.t)),
                    None => (sigma, Some(late_rms(&r.trace, w)? / ol), None),
                })
            })
            .collect();
        for point in points {
            sweep_pts.push(point?);
        }
        let is_good = |v: &Option<f64>| v.is_some_and(|x| x < GOOD);
        let smallest_good = sweep_pts
            .iter()
            .take_while(|(_, v, _)| is_good(v))
            .last()
            .map(|p| p.0);
        let first_bad = sweep_pts.iter().find(|(_, v, _)| !is_good(v));
        let list: Vec<String> = sweep_pts
            .iter()
            .map(|(sg, v, st)| match (v, st) {
                (Some(v), _) => format!("{sg}: {}", pct(*v)),
                (None, Some(t)) => format!("{sg}: diverges at {t:.1} s"),
                _ => format!("{sg}: —"),
            })
            .collect();
        // Is the divergence the algorithm's? The continuous-time loop at σ = 10.
        let cstop = continuous_divergence(s, "sigma_10")?;
        Ok(Measurement {
            observation: Observation::Values(vec![residual(rc), residual(rd)]),
            ours: format!(
                "σ = 10: {c}; σ = 1: {d}. Sweep (late RMS / open loop): {}. Good (< \
                 {GOOD_PERCENT} %) down to σ = {}, {}; the continuous-time loop at σ = 10 {}",
                list.join(", "),
                smallest_good.map_or("—".into(), |v| format!("{v}")),
                first_bad.map_or("never breaks down".into(), |(sg, v, _)| match v {
                    Some(v) => format!("at σ = {sg} the residual is {}", pct(*v)),
                    None => format!("from σ = {sg} the loop diverges"),
                }),
                match cstop {
                    Some(t) => format!(
                        "diverges too (at t = {t:.1} s): the breakdown is the algorithm's, not \
                         the sampling's"
                    ),
                    None =>
                        "stays bounded: the sampled loop's breakdown there is the sampling's".into(),
                }
            ),
        })
    })();

    // Fig. 12 figure.
    let mut env = Vec::new();
    for name in ["sigma_1000", "sigma_100", "sigma_10", "sigma_1"] {
        if let Some(r) = res.run(name) {
            let (t, y) = envelope(&r.result.trace, 0.1);
            env.push(series(&format!("σ = {}", &name[6..]), t, y));
        }
    }
    let mut panels = vec![panel(
        "Fig. 12: max |y| per 0.1 s, log scale",
        "max |y| [m/s²]",
        true,
        env,
    )];
    if let Some(r) = res.run("sigma_100") {
        let t = r.result.trace.t().to_vec();
        panels.push(panel(
            "σ = 100: output",
            "y [m/s²]",
            false,
            vec![series("σ = 100", t, column(&r.result.trace, "y"))],
        ));
    }
    let good_pts: Vec<(f64, f64)> = sweep_pts
        .iter()
        .filter_map(|(s, v, _)| v.map(|v| (*s, 100.0 * v)))
        .collect();
    if !good_pts.is_empty() {
        let lo = good_pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let hi = good_pts.iter().map(|p| p.0).fold(0.0, f64::max);
        panels.push(PanelPlot {
            title: "Late RMS y / open loop vs σ (smaller σ diverge)".into(),
            x_label: "σ [rad/s]".into(),
            y_label: "late RMS / open loop [%]".into(),
            series: vec![
                series(
                    "completed runs",
                    good_pts.iter().map(|p| p.0).collect(),
                    good_pts.iter().map(|p| p.1).collect(),
                ),
                series(
                    &format!("{GOOD_PERCENT} %"),
                    vec![lo, hi],
                    vec![GOOD_PERCENT, GOOD_PERCENT],
                ),
            ],
            log_x: true,
            log_y: false,
        });
    }
    out.figure(
        "afc-fig12.png",
        "AFC, Fig. 12: robustness to P̂ = σ/(s+σ)·P",
        "Fig. 12 reproduced: output envelopes for σ = 1000, 100, 10, 1 (σ = 10 and 1 \
         diverge), the output at σ = 100, and the residual over a sweep of σ",
        &panels,
        3,
    );
    [good, bad]
}

/// Figs. 13–14: the control on the first mass, through the approximate inverse of P2.
fn fig14_claims(out: &mut Part<'_>, res: &ScenarioResult) -> [Measured<Measurement>; 1] {
    let s = &res.scenario;
    let w = late_window(s);
    let c = (|| -> Measured<Measurement> {
        let ol_t = completed(res, "open_loop")?;
        let ol = late_rms(ol_t, w)?;
        let tr = completed(res, "augmented_error")?;
        let r = late_rms(tr, w)?;
        let sp = spec(s, "augmented_error")?;
        let (plant, model) = lti(s)?;
        let LtiModel::TwoMass(m) = model else {
            return Err("the plant is not the two-mass system".into());
        };
        if m.control != Mass::First {
            return Err("the control does not act on the first mass".into());
        }
        let pre = sp.prefilter.as_ref().ok_or("no prefilter")?;
        // The command path seen by the algorithm: P P2 P̂2⁻¹ against P̂.
        let through = plant
            .command_path()
            .map_err(|e| e.to_string())?
            .series(&pre.0);
        let worst = [3.0f64, 10.0, 20.0, 33.0]
            .iter()
            .map(|&wv| {
                (through.frequency_response(wv) / sp.plant_estimate.frequency_response(wv))
                    .arg()
                    .abs()
                    .to_degrees()
            })
            .fold(0.0, f64::max);
        let umax = column(tr, "u").iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        Ok(Measurement {
            observation: Observation::Relative {
                value: r,
                target: ol,
            },
            ours: format!(
                "late RMS y = {r:.2e} = {} of open loop ({ol:.3}); the command path seen by the \
                 algorithm, P·P2·P̂2⁻¹, is within {worst:.1}° of P̂ at 3–33 rad/s; max |u| = \
                 {umax:.1} (the inverse's gain 1000 at high frequency)",
                pct(r / ol)
            ),
        })
    })();
    if let (Ok(ol), Ok(ae)) = (
        completed(res, "open_loop"),
        completed(res, "augmented_error"),
    ) {
        let t = ae.t().to_vec();
        let panels = [
            panel(
                "Open loop (as Fig. 10)",
                "y [m/s²]",
                false,
                vec![series("open loop", ol.t().to_vec(), column(ol, "y"))],
            ),
            panel(
                "Augmented error, control on the first mass (Fig. 14)",
                "y [m/s²]",
                false,
                vec![series("augmented error", t.clone(), column(ae, "y"))],
            ),
            panel(
                "Command on the first mass and the law's output ū",
                "[N]",
                false,
                vec![
                    series("u = P̂2⁻¹[ū]", t.clone(), column(ae, "u")),
                    series("ū", t, column(ae, "u_bar")),
                ],
            ),
        ];
        out.figure(
            "afc-fig14.png",
            "AFC, Figs. 13–14: control on the first mass",
            "Fig. 14 reproduced: the output with the control on the first mass through the \
             approximate inverse of P2, against the open loop",
            &panels,
            3,
        );
    }
    [c]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Verdict;

    #[test]
    fn every_declared_claim_is_reported_when_its_scenario_is_missing() {
        let section = section(&Results::default());
        let specs = claims(None);
        assert_eq!(section.claims.len(), specs.len());
        for (claim, spec) in section.claims.iter().zip(&specs) {
            assert_eq!(claim.statement, spec.statement);
            assert_eq!(claim.criterion, spec.criterion.describe());
            assert!(
                matches!(&claim.verdict, Verdict::NotMeasured(why)
                    if why.ends_with("was not found under scenarios/")),
                "{claim:?}"
            );
        }
        assert!(section.figures.is_empty());
        assert_eq!(section.notes.len(), NOTES.len());
    }

    #[test]
    fn the_notes_are_one_list_item_each() {
        for note in NOTES {
            let note = note.trim_end();
            assert!(note.len() > 100, "{note}");
            assert!(
                !note.contains('\n'),
                "a note must stay one report line: {note}"
            );
        }
    }

    /// The criterion column as the report printed it before the claims became data.
    #[test]
    fn the_criteria_write_the_report_s_text() {
        let texts: Vec<String> = claims(None)
            .iter()
            .map(|c| c.criterion.describe())
            .collect();
        assert_eq!(
            texts,
            [
                "numerator exact to 1e-9; denominator within 0.01 % of the printed, rounded \
                 factors",
                "spans [3, 33] rad/s",
                "all poles in the open left half-plane and the run completes",
                "both the sampled and the continuous-time loops diverge, with a positive fitted \
                 growth rate",
                "late RMS below 1 % of open loop",
                "measured residual within 25 % of the hold's, and halving with h",
                "no increase beyond 1e-9 ‖φ(0)‖, a negative slope with R² ≥ 0.8",
                "first order (the θ step is explicit): each halving of h divides the gap by \
                 1.6–2.6",
                "equal to rounding: below 1e-9 of max |u|, sample for sample",
                "both below 5 % of open loop",
                "σ = 10 and σ = 1 are not good (above 5 % of open loop, or unstable)",
                "late RMS below 5 % of open loop",
            ]
        );
    }
}
