//! Canudas de Wit & Praly (2000), Section IV and the last observation of Section V: the
//! eccentric-wheel rig, Figs. 5–8 and Table II, in simulation of the modelled rig.
//!
//! The paper's experiments ran on a real rig; here they run on its model
//! ([`eccentric_sim::plant::EccentricRig`]): Table I's parameters, the LuGre friction whose level
//! follows the eccentric wheel's normal force, a 120 000-count encoder and the velocity
//! differentiated over the 1 ms sample. What the model cannot have (the rubber ring's
//! non-uniform deformation, unmodelled friction, the real rig's noise) is said claim by
//! claim. Every "ours" number is computed here from the traces or from the scenarios'
//! gains.
//!
//! Each group of claims is declared once as data (`*_claims`, a [`ClaimSpec`] per claim,
//! its threshold in its [`Criterion`]) and measured by a function that returns one
//! [`Measurement`] per claim, in the same order; [`group`] zips the two through
//! [`ClaimSpec::judge`]. Table II's 28 rows are declared by [`table2_claims`] from the
//! table's printed values ([`PAPER_TABLE2`]).

use super::claim::{ClaimSpec, Criterion, Measurement, Observation};
use super::{Claim, Figure, Measured, Results, ScenarioResult, Section, draw_figure, report_file};
use eccentric_sim::metrics::{Quantifiers, quantifiers};
use eccentric_sim::plant::EccentricRig;
use eccentric_sim::plot::{PanelPlot, Series};
use eccentric_sim::scenario::{ControllerKind, PlantSpec, Run, Scenario};
use eccentric_sim::trace::TimeResponse;
use std::fmt::Write as _;

const PAPER: &str = "C. Canudas de Wit and L. Praly, “Adaptive eccentricity compensation”, \
                     IEEE Trans. Control Systems Technology 8(5), 2000, Section IV";
const FIG5: &str = "aec-rig-fig5";
const FIG6: &str = "aec-rig-fig6";
const TABLE2: [&str; 4] = [
    "aec-rig-table2-vd1",
    "aec-rig-table2-vd2",
    "aec-rig-table2-vd3",
    "aec-rig-table2-vd4",
];
const PROFILES: [&str; 4] = [
    "v_d1 = 10",
    "v_d2 = 40",
    "v_d3 = 20 + 10 sin(0.78t)",
    "v_d4 = 40 + 10 sin(0.78t)",
];
const NO_FF: &str = "aec-rig-no-ff";
const REVERSAL: &str = "aec-rig-reversal";
/// The scenarios this section reads.
pub(super) const SCENARIOS: &[&str] = &[
    FIG5, FIG6, TABLE2[0], TABLE2[1], TABLE2[2], TABLE2[3], NO_FF, REVERSAL,
];

/// Table II as printed: `[profile][AEC, PI][quantifier]`, the quantifiers in the order of
/// [`QUANTIFIERS`]. The first column, printed "EAC", is the AEC (see
/// `docs/errata.md#aec-17`).
const PAPER_TABLE2: [[[f64; 7]; 2]; 4] = [
    [
        [0.4326, 0.0792, 0.0089, 0.5976, 469.0, 0.4819, 0.0023],
        [0.2834, 0.0956, 0.0134, 0.6190, 515.0, 0.5054, 0.0024],
    ],
    [
        [0.1452, 0.0402, 0.0017, 0.7165, 765.0, 0.6168, 0.0024],
        [0.4034, 0.1836, 0.0478, 0.7610, 850.0, 0.6499, 0.0026],
    ],
    [
        [0.1993, 0.0523, 0.0041, 0.7454, 666.0, 0.5726, 0.0053],
        [0.4204, 0.1356, 0.0280, 0.7520, 665.0, 0.5715, 0.0061],
    ],
    [
        [0.3538, 0.1039, 0.0143, 0.8237, 914.0, 0.6733, 0.0036],
        [0.5898, 0.2089, 0.0614, 0.8312, 933.0, 0.6802, 0.0039],
    ],
];

/// Table II's rows.
const QUANTIFIERS: [&str; 7] = [
    "max |e|",
    "mean |e|",
    "variance of e",
    "max |u|",
    "∫u² (Σ over 2000 samples)",
    "mean u",
    "variance of u",
];

/// Table II's rows that quantify the error (the others quantify the command).
const ERROR_ROWS: usize = 3;
/// Table II's row of the command's variance.
const U_VARIANCE_ROW: usize = 6;
/// Table II's row of `∫u²`.
const INTEGRAL_ROW: usize = 4;
/// Table II's row of the mean command.
const MEAN_U_ROW: usize = 5;

/// The number of samples Table II's "∫u²" sums over (see the claim that checks it, and
/// `docs/errata.md#aec-18`).
const TABLE2_SAMPLES: f64 = 2000.0;

/// The frequency at which the paper reads the gap between the sensitivities (Fig. 7); not
/// the disturbance's `ω · 40 = 7.74 rad/s` at 40 rad/s (see `docs/errata.md#aec-16`).
const FIG7_FREQUENCY: f64 = 4.8;

/// The dimensionless eccentricity frequency the paper states (Sec. IV-B.1, ω = 3/15; with
/// `n = 15.5` it is 0.1935, `docs/errata.md#aec-7`).
const PAPER_OMEGA: f64 = 0.2;

/// Table I's total inertia at the motor (kg m²), which the compensators use.
const TABLE1_J: f64 = 0.0022;

/// Fig. 5's uncompensated error as a fraction of v_d, as the paper reads it.
const FIG5_PAPER_ERROR: f64 = 0.12;

/// How much smaller max |e| is once the eccentricity is compensated: the paper's
/// "12 % to 1.5 %" of Fig. 5, which Fig. 6 is said to preserve.
const CANCELLATION: f64 = 8.0;

/// The RMS(ẑ1 − d) (N m) below which the run with the feedforward is taken as this
/// floor when the run without is compared to it: at the encoder's resolution a ratio of
/// two near-zero residuals says nothing.
const ZHAT_ERROR_FLOOR: f64 = 0.01;

/// The |θ̂| beyond which the adaptation has burst (ω² is 0.04; a θ̂ of 1 is a frequency
/// five times the eccentricity's).
const BURST_LIMIT: f64 = 1.0;

pub(super) fn section(results: &Results) -> Section {
    let mut out = Out::default();
    out.notes.extend(general_notes());
    // Some claims' text names a scenario's numbers; they are read even if a run
    // stopped, so that a claim reads the same measured or not.
    let amplitude_reading = fig5_amplitude_reading(results).ok();
    let fig5_speed = scenario(results, FIG5)
        .map(|r| r.scenario.reference.at(0.0).velocity)
        .ok();
    group(&mut out, rig_figures_claims(amplitude_reading), |_| {
        rig_figures(results)
    });
    group(&mut out, fig5_claims(fig5_speed), |o| fig5(results, o));
    group(&mut out, fig6_claims(), |o| fig6(results, o));
    group(&mut out, fig7_claims(), |o| fig7(results, o));
    group(&mut out, [table2_integral_claim()], |_| {
        Ok([table2_integral()])
    });
    group(&mut out, table2_claims(), |o| table2(results, o));
    group(&mut out, [integration_claim()], |_| {
        integration_check(results)
    });
    group(&mut out, no_feedforward_claims(), |o| {
        no_feedforward(results, o)
    });
    group(&mut out, reversal_claims(), |o| reversals(results, o));
    let scenarios = SCENARIOS.iter().map(|s| (*s).to_owned()).collect();
    Section {
        title: "Adaptive eccentricity compensation — Section IV, the eccentric-wheel rig \
                (Figs. 5–8, Table II)"
            .into(),
        paper: PAPER.into(),
        scenarios,
        claims: out.claims,
        figures: out.figures,
        notes: out.notes,
    }
}

/// What the claim groups add to the section.
#[derive(Default)]
struct Out {
    claims: Vec<Claim>,
    figures: Vec<Figure>,
    notes: Vec<String>,
}

impl Out {
    /// Draws a figure into the report folder and links it; a failure becomes a note.
    fn figure(
        &mut self,
        results: &Results,
        file: &str,
        title: &str,
        caption: &str,
        panels: &[PanelPlot],
        columns: usize,
    ) {
        match draw_figure(results, file, title, caption, panels, columns) {
            Ok(f) => self.figures.push(f),
            Err(note) => self.notes.push(note),
        }
    }
}

/// Judges a group of declared claims on what `measure` found, one measurement per claim
/// in the declared order (the array lengths agree by type); if the group cannot be
/// measured, every claim keeps its declared text and says why.
fn group<const N: usize>(
    out: &mut Out,
    specs: [ClaimSpec; N],
    measure: impl FnOnce(&mut Out) -> Measured<[Measurement; N]>,
) {
    let measured: [Measured<Measurement>; N] = match measure(out) {
        Ok(m) => m.map(Ok),
        Err(why) => std::array::from_fn(|_| Err(why.clone())),
    };
    out.claims
        .extend(specs.iter().zip(measured).map(|(spec, m)| spec.judge(m)));
}

/// A measurement: what the criterion judges and the "ours" text.
fn measurement(observation: Observation, ours: String) -> Measurement {
    Measurement { observation, ours }
}

/// The static notes, one Markdown file each under `notes/aec_rig/`.
fn general_notes() -> Vec<String> {
    [
        include_str!("../notes/aec_rig/01-what-is-reproduced.md"),
        include_str!("../notes/aec_rig/02-unprinted-parameters.md"),
        include_str!("../notes/aec_rig/03-misprints.md"),
        include_str!("../notes/aec_rig/04-gains.md"),
        include_str!("../notes/aec_rig/05-integration.md"),
        include_str!("../notes/aec_rig/06-errors.md"),
    ]
    .iter()
    .map(|n| n.trim_end().to_owned())
    .collect()
}

fn scenario<'r>(results: &'r Results, name: &str) -> Measured<&'r ScenarioResult> {
    results
        .get(name)
        .ok_or_else(|| format!("scenario `{name}` was not found under scenarios/"))
}

/// A run, whether or not it completed (a diverging run is a result here).
fn run<'r>(res: &'r ScenarioResult, controller: &str) -> Measured<&'r Run> {
    res.run(controller).ok_or_else(|| {
        format!(
            "scenario `{}` has no controller `{controller}`",
            res.scenario.name
        )
    })
}

/// A run that completed.
fn completed<'r>(res: &'r ScenarioResult, controller: &str) -> Measured<&'r TimeResponse> {
    let r = run(res, controller)?;
    if let Some(stop) = &r.result.stop {
        return Err(format!(
            "run `{}/{controller}` stopped at t = {} s: {}",
            res.scenario.name, stop.t, stop.reason
        ));
    }
    Ok(&r.result.trace)
}

fn rig(s: &Scenario) -> Measured<&EccentricRig> {
    match &s.plant {
        PlantSpec::Rig(r) => Ok(r),
        _ => Err(format!("scenario `{}` is not on the rig", s.name)),
    }
}

fn window(s: &Scenario, name: &str) -> Measured<(f64, f64)> {
    s.windows
        .iter()
        .find(|w| w.name == name)
        .map(|w| (w.start, w.end))
        .ok_or_else(|| format!("scenario `{}` has no metrics window `{name}`", s.name))
}

fn column<'t>(trace: &'t TimeResponse, name: &str) -> Measured<&'t [f64]> {
    trace
        .column(name)
        .ok_or_else(|| format!("the trace has no column `{name}`"))
}

/// `x − y` at the samples with `a ≤ t ≤ b`.
fn difference_in(trace: &TimeResponse, a: f64, b: f64, x: &str, y: &str) -> Measured<Vec<f64>> {
    let (x, y) = (column(trace, x)?, column(trace, y)?);
    Ok(trace
        .t()
        .iter()
        .zip(x.iter().zip(y))
        .filter(|(t, _)| **t >= a && **t <= b)
        .map(|(_, (x, y))| x - y)
        .collect())
}

/// Mean, standard deviation, min and max of a column over `[a, b]`.
#[derive(Debug, Clone, Copy)]
struct Stats {
    mean: f64,
    std: f64,
    min: f64,
    max: f64,
}

fn stats(trace: &TimeResponse, name: &str, a: f64, b: f64) -> Measured<Stats> {
    let x = column(trace, name)?;
    let v: Vec<f64> = trace
        .t()
        .iter()
        .zip(x)
        .filter(|(t, _)| **t >= a && **t <= b)
        .map(|(_, v)| *v)
        .collect();
    if v.is_empty() {
        return Err(format!("no sample of `{name}` in [{a}, {b}] s"));
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let std = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    Ok(Stats {
        mean,
        std,
        min: v.iter().copied().fold(f64::INFINITY, f64::min),
        max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    })
}

/// The error quantifiers computed from the *measured* velocity, as the paper had to:
/// `(max |e_m|, mean |e_m|, var e_m)` with `e_m = v_d − v_measured`.
fn measured_error(trace: &TimeResponse, a: f64, b: f64) -> Measured<(f64, f64, f64)> {
    let e = difference_in(trace, a, b, "reference", "velocity_measured")?;
    if e.is_empty() {
        return Err(format!("no sample in [{a}, {b}] s"));
    }
    let n = e.len() as f64;
    let mean = e.iter().sum::<f64>() / n;
    Ok((
        e.iter().fold(0.0, |m, x| m.max(x.abs())),
        e.iter().map(|x| x.abs()).sum::<f64>() / n,
        e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n,
    ))
}

/// `|T(jw)| = 1/|J jw + H(jw)|` for `H = kp + ki/(jw)`.
fn sensitivity(j: f64, kp: f64, ki: f64, w: f64) -> f64 {
    1.0 / (kp * kp + (j * w - ki / w).powi(2)).sqrt()
}

fn db(x: f64) -> f64 {
    20.0 * x.log10()
}

/// The gains of the Table II scenarios' compensators: `(J, k_v, k_P, k_I)`.
fn table2_gains(results: &Results) -> Measured<(f64, f64, f64, f64)> {
    let res = scenario(results, TABLE2[1])?;
    let find = |name: &str| {
        res.scenario
            .controller(name)
            .map(|c| c.kind.base())
            .ok_or_else(|| format!("scenario `{}` has no controller `{name}`", TABLE2[1]))
    };
    let ControllerKind::Aec { config, .. } = find("aec")? else {
        return Err("controller `aec` is not an AEC".into());
    };
    let ControllerKind::Pi { config: pi } = find("pi")? else {
        return Err("controller `pi` is not a PI".into());
    };
    let a = config.params();
    let p = pi.params();
    Ok((a.inertia, a.kv, p.kp, p.ki))
}

/// What Fig. 5's "12 % of v_d" would take: `(v_d, ω·v_d, Λ)` with
/// `Λ = 0.12·v_d/|T_AEC(jω v_d)|`, the amplitude whose uncompensated error is 12 % of v_d
/// through the AEC's P loop.
fn fig5_amplitude_reading(results: &Results) -> Measured<(f64, f64, f64)> {
    let res = scenario(results, FIG5)?;
    let w = rig(&res.scenario)?.frequency();
    let vd = res.scenario.reference.at(0.0).velocity;
    let (j, kv, _, _) = table2_gains(results)?;
    let w_vd = w * vd;
    Ok((
        vd,
        w_vd,
        FIG5_PAPER_ERROR * vd / sensitivity(j, kv, 0.0, w_vd),
    ))
}

/// The rig's figures: ω, J and the disturbance's amplitude. `reading` is
/// [`fig5_amplitude_reading`], where it is known.
fn rig_figures_claims(reading: Option<(f64, f64, f64)>) -> [ClaimSpec; 3] {
    // var u ≈ Λ²/2 for a compensator that cancels Λ cos(·).
    let implied = |p: usize| (2.0 * PAPER_TABLE2[p][0][U_VARIANCE_ROW]).sqrt();
    let twelve = match reading {
        Some((vd, w_vd, lambda)) => {
            format!("{FIG5_PAPER_ERROR}·{vd}/|T_AEC(j·{w_vd:.2})| = {lambda:.2} N m")
        }
        None => format!("{FIG5_PAPER_ERROR}·v_d/|T_AEC(jω·v_d)|"),
    };
    [
        ClaimSpec {
            source: "Sec. IV-A, eq. (39), Sec. IV-B.1".into(),
            statement: "the dimensionless eccentricity frequency at the motor is \
                        ω = 2R0/(n(r + R))"
                .into(),
            paper: format!("ω = 3/15 = {PAPER_OMEGA}").into(),
            criterion: Criterion::NearValue {
                target: PAPER_OMEGA,
                tolerance: 0.05,
                rule: "within {tolerance} % of {target} (the paper divides by 15, not n = 15.5)"
                    .into(),
            },
        },
        ClaimSpec {
            source: "Sec. IV-A, eq. (32), Table I".into(),
            statement: "the total inertia at the motor is J = J_m + J_l/n²".into(),
            paper: format!(
                "J = {TABLE1_J} kg m² (Table I), with J_m = 0.00196, J_l = 0.0125, n = 15.5"
            )
            .into(),
            criterion: Criterion::NearValue {
                target: TABLE1_J,
                tolerance: 0.02,
                rule: "Table I's J equals J_m + J_l/n² within {tolerance} % (the plant uses \
                       J_m + J_l/n², the compensators {target})"
                    .into(),
            },
        },
        ClaimSpec {
            source: "Sec. IV-A, eqs. (40)–(41); Table II".into(),
            statement: "the disturbance amplitude Λ = ε (F_C sign v + σ2 v) of the modelled rig \
                        (ε is not printed; chosen here)"
                .into(),
            paper: format!(
                "not printed. A compensator that cancels Λ cos(·) has var u ≈ Λ²/2: Table II's \
                 AEC var u at v_d1, v_d2 ({}, {}) imply Λ ≈ {:.3}, {:.3} N m; Fig. 5's \"12 % of \
                 v_d\" with k_v = J·40 would need Λ = {twelve}",
                PAPER_TABLE2[0][0][U_VARIANCE_ROW],
                PAPER_TABLE2[1][0][U_VARIANCE_ROW],
                implied(0),
                implied(1)
            )
            .into(),
            // A factor f either way: [1/f, f].
            criterion: Criterion::InRange {
                low: 1.0 / 2.0,
                high: 2.0,
                rule: "our var u at v_d1 and v_d2 within a factor {high} of Table II's".into(),
            },
        },
    ]
}

/// Measures [`rig_figures_claims`].
fn rig_figures(results: &Results) -> Measured<[Measurement; 3]> {
    let res = scenario(results, FIG5)?;
    let rig = rig(&res.scenario)?;
    let w = rig.frequency();
    let omega = measurement(
        Observation::Value(w),
        format!(
            "2·{R0}/({n}·({r} + {R})) = {w:.4} (ω̄ = {wl:.3} at the load), ω² = {w2:.4}",
            R0 = rig.cylinder_radius,
            n = rig.gear_ratio,
            r = rig.wheel_radius_min,
            R = rig.wheel_radius_max,
            wl = rig.load_frequency(),
            w2 = w * w
        ),
    );
    let j = rig.inertia();
    let inertia = measurement(
        Observation::Value(j),
        format!(
            "J_m + J_l/n² = {} + {}/{}² = {j:.6} kg m², {:.1} % below the printed J",
            rig.motor_inertia,
            rig.load_inertia,
            rig.gear_ratio,
            100.0 * (TABLE1_J - j) / TABLE1_J
        ),
    );
    // The disturbance amplitude: what Fig. 5's 12 % and Table II's variance of u imply
    // (the choice of ε: `docs/errata.md#aec-12`).
    let (jc, _, kp, ki) = table2_gains(results)?;
    let (_, _, lambda_12) = fig5_amplitude_reading(results)?;
    let eps = rig.modulation();
    let lambda_ours = rig.amplitude(30.0);
    let pi_40 = sensitivity(jc, kp, ki, w * 40.0);
    let mut ours_var = Vec::new();
    for name in TABLE2.iter().take(2) {
        let r = scenario(results, name)?;
        let (a, b) = window(&r.scenario, "table2")?;
        ours_var.push(quantifiers(completed(r, "aec")?, a, b).u_variance);
    }
    let ratios = ours_var
        .iter()
        .zip(PAPER_TABLE2)
        .map(|(v, paper)| v / paper[0][U_VARIANCE_ROW])
        .collect();
    let amplitude = measurement(
        Observation::Values(ratios),
        format!(
            "ε = {eps:.3}: Λ = {:.3} / {lambda_ours:.3} / {:.3} N m at 10 / 30 / 40 rad/s; our \
             AEC's var u = {:.4} (v_d1), {:.4} (v_d2). The 12 % reading (ε = {:.2}) would give \
             var u ≈ {:.3} and a PI error of ±{:.1} rad/s at 40 rad/s (Table II: max {:.2})",
            rig.amplitude(10.0),
            rig.amplitude(40.0),
            ours_var[0],
            ours_var[1],
            lambda_12 / rig.friction.steady_state_force(30.0),
            lambda_12 * lambda_12 / 2.0,
            pi_40 * lambda_12 / rig.friction.steady_state_force(30.0)
                * rig.friction.steady_state_force(40.0),
            PAPER_TABLE2[1][1][0],
        ),
    );
    Ok([omega, inertia, amplitude])
}

/// Fig. 5: the error before and after compensation, θ̂ and ẑ1's period; `speed` is the
/// scenario's v_d where it is known.
fn fig5_claims(speed: Option<f64>) -> [ClaimSpec; 4] {
    [
        ClaimSpec {
            source: "Sec. IV-B.1, Fig. 5".into(),
            statement: speed.map_or("the uncompensated error (predictor, s = 0)".into(), |vd| {
                format!("the uncompensated error at {vd} rad/s (predictor, s = 0)").into()
            }),
            paper: "about 12 % of v_d".into(),
            criterion: Criterion::InRange {
                low: 2.0,
                high: 15.0,
                rule: "of the paper's order: between {low} % and {high} % of v_d (see the \
                       amplitude claim for why not 12 %)"
                    .into(),
            },
        },
        ClaimSpec {
            source: "Sec. IV-B.1, Fig. 5".into(),
            statement: "compensating the eccentricity (s = 1 from t = 10 s) cancels the \
                        oscillation in the error"
                .into(),
            paper: "the error falls from about 12 % to 1.5 % of v_d (8×)".into(),
            criterion: Criterion::InRange {
                low: CANCELLATION,
                high: f64::INFINITY,
                rule: "max |e| at least {low}× smaller".into(),
            },
        },
        ClaimSpec {
            source: "Sec. IV-B.1, Fig. 5 (lower right)".into(),
            statement: "θ̂ converges (in average) to ω²".into(),
            paper: "≈ 0.055 on the rig (ω = 0.23); 0.04 in theory (ω = 0.2)".into(),
            criterion: Criterion::Near {
                tolerance: 0.10,
                rule: "within {tolerance} % of the geometric ω² = (2R0/(n(r+R)))²".into(),
            },
        },
        ClaimSpec {
            source: "Sec. IV-B.1".into(),
            statement: "ẑ1 is a sinusoid whose period gives ω".into(),
            paper: "ω = 2π/(vT) ≈ 0.2 from the period of ẑ1".into(),
            criterion: Criterion::Near {
                tolerance: 0.05,
                rule: "within {tolerance} % of the rig's ω".into(),
            },
        },
    ]
}

/// Measures [`fig5_claims`] and links the run's figure.
fn fig5(results: &Results, out: &mut Out) -> Measured<[Measurement; 4]> {
    let res = scenario(results, FIG5)?;
    let s = &res.scenario;
    let trace = completed(res, "aec")?;
    let rig = rig(s)?;
    let vd = s.reference.at(0.0).velocity;
    let (b0, b1) = window(s, "before")?;
    let (a0, a1) = window(s, "after")?;
    let before = quantifiers(trace, b0, b1);
    let after = quantifiers(trace, a0, a1);
    let (mb, _, _) = measured_error(trace, b0, b1)?;
    let (ma, _, _) = measured_error(trace, a0, a1)?;
    let pct = |x: f64| 100.0 * x / vd;
    out.figures.push(Figure {
        caption: "Fig. 5 reproduced on the modelled rig: tracking error, command, disturbance \
                  and ẑ1, θ̂ (v_d = 30 rad/s, compensation from t = 10 s)"
            .into(),
        path: res.dir.join("aec.png"),
    });
    let uncompensated = measurement(
        Observation::Value(pct(before.max_abs_error)),
        format!(
            "max |e| over [{b0}, {b1}] s = {:.3} rad/s = {:.1} % of v_d (RMS {:.1} %); from the \
             measured velocity {:.1} %",
            before.max_abs_error,
            pct(before.max_abs_error),
            pct(before.rms_error),
            pct(mb)
        ),
    );
    let ratio = before.max_abs_error / after.max_abs_error;
    let cancelled = measurement(
        Observation::Value(ratio),
        format!(
            "max |e| {:.2} % → {:.3} % of v_d over [{a0}, {a1}] s ({ratio:.0}×; RMS {:.0}×); from \
             the measured velocity {:.2} % → {:.2} % ({:.0}×, the encoder's quantisation is the \
             floor)",
            pct(before.max_abs_error),
            pct(after.max_abs_error),
            before.rms_error / after.rms_error,
            pct(mb),
            pct(ma),
            mb / ma
        ),
    );
    let th = stats(trace, "theta_hat", a0, a1)?;
    let w2 = rig.frequency().powi(2);
    let rel = (th.mean - w2).abs() / w2;
    let theta = measurement(
        Observation::Relative {
            value: th.mean,
            target: w2,
        },
        format!(
            "mean θ̂ over [{a0}, {a1}] s = {:.4} ± {:.4} (std); the modelled rig's ω² = {w2:.4} \
             ({:.1} % off). The rig's 0.055 comes from its rubber ring and is not in the model",
            th.mean,
            th.std,
            100.0 * rel
        ),
    );
    // The period of ẑ1 in angle, as the paper reads ω off Fig. 5: its formula, not its
    // `T = 1.6π` (see `docs/errata.md#aec-15`).
    let z1 = column(trace, "disturbance_estimate")?;
    let x = column(trace, "position")?;
    let t = trace.t();
    let mut crossings = Vec::new();
    for k in 1..t.len() {
        if t[k] < a0 || t[k] > a1 {
            continue;
        }
        if (z1[k - 1] < 0.0) != (z1[k] < 0.0) {
            let f = z1[k - 1] / (z1[k - 1] - z1[k]);
            crossings.push(x[k - 1] + f * (x[k] - x[k - 1]));
        }
    }
    if crossings.len() < 3 {
        return Err("ẑ1 crosses zero fewer than 3 times after compensation".into());
    }
    let half_periods = (crossings.len() - 1) as f64;
    let w_est =
        std::f64::consts::PI * half_periods / (crossings[crossings.len() - 1] - crossings[0]);
    let period = measurement(
        Observation::Relative {
            value: w_est,
            target: rig.frequency(),
        },
        format!(
            "{} zero crossings of ẑ1 over [{a0}, {a1}] s: ω = π·{half_periods:.0}/Δx = {w_est:.4}",
            crossings.len()
        ),
    );
    Ok([uncompensated, cancelled, theta, period])
}

/// Fig. 6: the time-varying velocity.
fn fig6_claims() -> [ClaimSpec; 2] {
    [
        ClaimSpec {
            source: "Sec. IV-B.2, Fig. 6 (lower right)".into(),
            statement: "under the time-varying velocity θ̂ tends to the value obtained at \
                        constant velocity"
                .into(),
            paper: "\"similar to the one obtained for constant velocity\"".into(),
            criterion: Criterion::Near {
                tolerance: 0.10,
                rule: "means within {tolerance} % of each other".into(),
            },
        },
        ClaimSpec {
            source: "Sec. IV-B.2, Fig. 6 (upper left)".into(),
            statement: "the global behaviour of Fig. 5 is preserved: compensation cancels the \
                        oscillation"
                .into(),
            paper: "\"the global system behavior is preserved\"".into(),
            criterion: Criterion::InRange {
                low: CANCELLATION,
                high: f64::INFINITY,
                rule: "at least {low}× smaller, as at constant speed".into(),
            },
        },
    ]
}

/// Measures [`fig6_claims`] and links the run's figure.
fn fig6(results: &Results, out: &mut Out) -> Measured<[Measurement; 2]> {
    let r5 = scenario(results, FIG5)?;
    let r6 = scenario(results, FIG6)?;
    let t5 = completed(r5, "aec")?;
    let t6 = completed(r6, "aec")?;
    let (a0, a1) = window(&r5.scenario, "after")?;
    let (c0, c1) = window(&r6.scenario, "after")?;
    let (b0, b1) = window(&r6.scenario, "before")?;
    out.figures.push(Figure {
        caption: "Fig. 6 reproduced: v_d = 30 + 10 sin(πt/2), compensation from t = 10 s".into(),
        path: r6.dir.join("aec.png"),
    });
    let th5 = stats(t5, "theta_hat", a0, a1)?;
    let th6 = stats(t6, "theta_hat", c0, c1)?;
    let rel = (th6.mean - th5.mean).abs() / th5.mean;
    let theta = measurement(
        Observation::Relative {
            value: th6.mean,
            target: th5.mean,
        },
        format!(
            "mean θ̂ over [{c0}, {c1}] s = {:.4} ± {:.4}; at 30 rad/s (Fig. 5) {:.4} ± {:.4}; \
             {:.1} % apart",
            th6.mean,
            th6.std,
            th5.mean,
            th5.std,
            100.0 * rel
        ),
    );
    let before = quantifiers(t6, b0, b1);
    let after = quantifiers(t6, c0, c1);
    let ratio = before.max_abs_error / after.max_abs_error;
    let cancelled = measurement(
        Observation::Value(ratio),
        format!(
            "max |e| {:.3} rad/s over [{b0}, {b1}] s → {:.4} rad/s over [{c0}, {c1}] s \
             ({ratio:.0}×)",
            before.max_abs_error, after.max_abs_error
        ),
    );
    Ok([theta, cancelled])
}

/// Fig. 7 and the reading of the gains it decides, and Fig. 8's frequency.
fn fig7_claims() -> [ClaimSpec; 3] {
    // What a reading of the gains must meet, each on a number that is below 1 when it
    // does: the sampled P loops' largest pole magnitude, the encoder's u noise over
    // Table II's least var u, and the gap between the sensitivities far above 40 rad/s.
    let reading = vec![
        Criterion::Below {
            bound: 1.0,
            rule: "the J-scaled reading is stable at 1 ms".into(),
        },
        Criterion::Below {
            bound: 1.0,
            rule: "keeps the encoder's u noise below Table II's var u".into(),
        },
        Criterion::Below {
            bound: 1.0,
            rule: "and has |T_AEC| ≈ |T_PI| (< {bound} dB) above 40 rad/s".into(),
        },
    ];
    [
        ClaimSpec {
            source: "Sec. IV-C, Fig. 7".into(),
            statement: format!(
                "at {FIG7_FREQUENCY} rad/s |T_PI| is below |T_AEC|, T = 1/(Js + H(s)) (45)"
            )
            .into(),
            paper: "about 8 dB".into(),
            criterion: Criterion::InRange {
                low: 6.0,
                high: 10.0,
                rule: "between {low} and {high} dB".into(),
            },
        },
        ClaimSpec {
            source: "Sec. IV-B/C, docs/errata.md#aec-14".into(),
            statement: "the printed gains k_v = 40, k_P = 50, k_I = 400 are J·40, J·50, J·400 \
                        (as k_v = J·40 in Section III)"
                .into(),
            paper: format!(
                "printed without J; Fig. 7: |T_AEC| > |T_PI| on [0, 40 rad/s], ≈ elsewhere; \
                 Table II: var u ≥ {}",
                table2_least_u_variance()
            )
            .into(),
            criterion: Criterion::All {
                parts: vec![
                    Criterion::All {
                        parts: reading.clone(),
                        joiner: ", ",
                    },
                    Criterion::Not {
                        part: Box::new(Criterion::All {
                            parts: reading,
                            joiner: ", ",
                        }),
                        rule: "the printed reading fails one of these".into(),
                    },
                ],
                joiner: "; ",
            },
        },
        // Marked ❌ on purpose: 4.8 rad/s is not ω · 40 (`docs/errata.md#aec-16`).
        ClaimSpec {
            source: "Sec. IV-C, Fig. 8".into(),
            statement: format!(
                "at v_d = 40 rad/s the disturbance's spectrum is concentrated at \
                 {FIG7_FREQUENCY} rad/s"
            )
            .into(),
            paper: format!("d(x(t)) = Λ cos({FIG7_FREQUENCY}t + Φ)").into(),
            criterion: Criterion::NearValue {
                target: FIG7_FREQUENCY,
                tolerance: 0.10,
                rule: "ω·40 within {tolerance} % of {target} rad/s".into(),
            },
        },
    ]
}

/// Table II's least variance of u.
fn table2_least_u_variance() -> f64 {
    PAPER_TABLE2
        .iter()
        .flat_map(|p| p.iter().map(|c| c[U_VARIANCE_ROW]))
        .fold(f64::INFINITY, f64::min)
}

/// Measures [`fig7_claims`] and draws Fig. 7.
fn fig7(results: &Results, out: &mut Out) -> Measured<[Measurement; 3]> {
    let (j, kv, kp, ki) = table2_gains(results)?;
    let res = scenario(results, TABLE2[1])?;
    let rig = rig(&res.scenario)?;
    let wf = FIG7_FREQUENCY;
    // The gains as the scenarios use them (J-scaled) and as printed (divided back by J).
    let (kv0, kp0, ki0) = (kv / j, kp / j, ki / j);
    let gap = |kv: f64, kp: f64, ki: f64, w: f64| {
        db(sensitivity(j, kv, 0.0, w)) - db(sensitivity(j, kp, ki, w))
    };
    let g_scaled = gap(kv, kp, ki, wf);
    let g_printed = gap(kv0, kp0, ki0, wf);
    let sensitivity_gap = measurement(
        Observation::Value(g_scaled),
        format!(
            "{g_scaled:.2} dB with the J-scaled gains (k_v = {kv:.3}, k_P = {kp:.3}, \
             k_I = {ki:.3}, J = {j}); {g_printed:.2} dB with the gains as printed (40, 50, 400): \
             at this frequency the two readings agree"
        ),
    );
    // What decides between the readings.
    let h = res.scenario.simulation.sample_time;
    let jp = rig.inertia();
    let pole = |k: f64| 1.0 - k * h / jp;
    let q = std::f64::consts::TAU / 120_000.0;
    let var_v = (q / h).powi(2) / 6.0;
    // The same variance measured on the Fig. 5 trace: v_measured − v at constant speed.
    let r5 = scenario(results, FIG5)?;
    let t5 = completed(r5, "aec")?;
    let (a0, a1) = window(&r5.scenario, "after")?;
    let diffs = difference_in(t5, a0, a1, "velocity_measured", "velocity")?;
    let n = diffs.len().max(1) as f64;
    let mean_d = diffs.iter().sum::<f64>() / n;
    let var_v_sim = diffs.iter().map(|d| (d - mean_d).powi(2)).sum::<f64>() / n;
    let table_var_u_min = table2_least_u_variance();
    let far = 100.0;
    let g_far_scaled = gap(kv, kp, ki, far);
    let g_far_printed = gap(kv0, kp0, ki0, far);
    // One observation per part of the reading's criterion, for each reading.
    let reading = |kv: f64, kp: f64, g_far: f64| {
        Observation::Each(vec![
            Observation::Value(pole(kv).abs().max(pole(kp).abs())),
            Observation::Value(kp * kp * var_v / table_var_u_min),
            Observation::Value(g_far.abs()),
        ])
    };
    let gains = measurement(
        Observation::Each(vec![
            reading(kv, kp, g_far_scaled),
            reading(kv0, kp0, g_far_printed),
        ]),
        format!(
            "sampled P-loop pole 1 − k h/J at h = 1 ms: {:.3} (J·40) vs {:.1} (40: unstable); u \
             noise from the encoder, k_P² (q/h)²/6 = {:.1e} vs {:.2} N² m² (velocity noise \
             variance (q/h)²/6 = {var_v:.2e}, measured on the Fig. 5 trace {var_v_sim:.2e}); gap \
             at {far} rad/s {g_far_scaled:.2} dB vs {g_far_printed:.2} dB (the J-scaled loop's \
             bandwidth k_v/J = {:.0} rad/s is the paper's 40 rad/s)",
            pole(kv),
            pole(kv0),
            kp * kp * var_v,
            kp0 * kp0 * var_v,
            kv / j
        ),
    );
    let w40 = rig.frequency() * 40.0;
    let spectrum = measurement(
        Observation::Value(w40),
        format!(
            "ω·40 = {w40:.2} rad/s with the rig's ω = {:.4} (9.4 rad/s with the paper's measured \
             θ̂ = 0.055); 4.8 rad/s would need ω = 0.12. The gap there is {:.2} dB",
            rig.frequency(),
            gap(kv, kp, ki, w40)
        ),
    );
    // The Bode plot.
    // 0.1 rad/s to 30 krad/s: the curves meet above k_v/J = 40 rad/s, left of the legend.
    let ws: Vec<f64> = (0..=550)
        .map(|i| 10f64.powf(-1.0 + 5.5 * f64::from(i) / 550.0))
        .collect();
    let curve = |label: &str, kp: f64, ki: f64| Series {
        label: label.to_owned(),
        x: ws.clone(),
        y: ws.iter().map(|&w| db(sensitivity(j, kp, ki, w))).collect(),
    };
    let marker = |lo: f64, hi: f64| Series {
        label: format!("{wf} rad/s"),
        x: vec![wf, wf],
        y: vec![lo, hi],
    };
    let panel = |title: &str, kv: f64, kp: f64, ki: f64| {
        let a = curve("T_AEC = 1/(Js + k_v)", kv, 0.0);
        let p = curve("T_PI = 1/(Js + k_P + k_I/s)", kp, ki);
        let lo =
            p.y.iter()
                .chain(&a.y)
                .copied()
                .fold(f64::INFINITY, f64::min);
        let hi =
            p.y.iter()
                .chain(&a.y)
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
        PanelPlot {
            title: title.to_owned(),
            x_label: "ω [rad/s]".into(),
            y_label: "|T(jω)| [dB re 1 rad/s per N m]".into(),
            series: vec![a, p, marker(lo, hi)],
            log_x: true,
            log_y: false,
        }
    };
    let panels = [
        panel(
            &format!("J-scaled gains (adopted): k_v = {kv:.3}, k_P = {kp:.2}, k_I = {ki:.2}"),
            kv,
            kp,
            ki,
        ),
        panel(
            &format!("Gains as printed: k_v = {kv0:.0}, k_P = {kp0:.0}, k_I = {ki0:.0}"),
            kv0,
            kp0,
            ki0,
        ),
    ];
    out.figure(
        results,
        "aec-rig-fig7.png",
        "Fig. 7: sensitivity functions, J = 0.0022",
        &format!(
            "Fig. 7 reproduced: |T_AEC| and |T_PI| (eq. (45)) for both readings of the gains; at \
             {wf} rad/s the gap is {g_scaled:.1} dB (J-scaled) and {g_printed:.1} dB (as printed)"
        ),
        &panels,
        2,
    );
    Ok([sensitivity_gap, gains, spectrum])
}

/// Our seven Table II quantifiers of one run over `[a, b]`, with `∫u²` as the paper's
/// sum over 2000 samples, `2000 · mean(u²)` (see `docs/errata.md#aec-18`).
fn table2_row(q: &Quantifiers) -> [f64; 7] {
    let mean_u2 = q.mean_u * q.mean_u + q.u_variance;
    [
        q.max_abs_error,
        q.mean_abs_error,
        q.error_variance,
        q.max_abs_u,
        TABLE2_SAMPLES * mean_u2,
        q.mean_u,
        q.u_variance,
    ]
}

fn fmt_q(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if x.abs() >= 100.0 {
        format!("{x:.0}")
    } else if x.abs() >= 0.01 {
        format!("{x:.4}")
    } else {
        format!("{x:.2e}")
    }
}

/// What Table II's "∫u²" row is, read from the table's own numbers.
fn table2_integral_claim() -> ClaimSpec {
    ClaimSpec {
        source: "Sec. IV-C, Table II".into(),
        statement: format!(
            "the row \"∫₀ᵀ u² dτ\" is Σ u_k² over N = {TABLE2_SAMPLES} logged samples, \
             N·(mean u² + var u)"
        )
        .into(),
        paper: PAPER_TABLE2
            .iter()
            .flatten()
            .map(|c| fmt_q(c[INTEGRAL_ROW]))
            .collect::<Vec<_>>()
            .join(", ")
            .into(),
        criterion: Criterion::InRange {
            low: 0.0,
            high: 0.5,
            rule: "all eight within {high} %".into(),
        },
    }
}

/// Measures [`table2_integral_claim`]: each ∫u² cell against N·(mean² + var) of its own
/// column, in percent.
fn table2_integral() -> Measurement {
    let deviations: Vec<f64> = PAPER_TABLE2
        .iter()
        .flatten()
        .map(|c| {
            let n_mean_u2 = TABLE2_SAMPLES * (c[MEAN_U_ROW] * c[MEAN_U_ROW] + c[U_VARIANCE_ROW]);
            100.0 * ((n_mean_u2 - c[INTEGRAL_ROW]).abs() / c[INTEGRAL_ROW])
        })
        .collect();
    let worst = deviations.iter().copied().fold(0.0, f64::max);
    measurement(
        Observation::Values(deviations),
        format!(
            "{TABLE2_SAMPLES}·(mean² + var) from Table II's own mean and variance rows matches \
             all eight within {worst:.2} %; with 1 ms samples ∫u² dt would be 1000× smaller per \
             second logged. Our ∫u² rows are {TABLE2_SAMPLES}·mean(u²) over the window"
        ),
    )
}

/// Table II's cells: one claim per profile and quantifier.
const TABLE2_CELLS: usize = TABLE2.len() * QUANTIFIERS.len();

/// Table II's rows, declared from the table as printed: profile by profile, one claim per
/// quantifier comparing our AEC/PI ratio with the paper's.
fn table2_claims() -> [ClaimSpec; TABLE2_CELLS] {
    std::array::from_fn(|k| table2_claim(k / QUANTIFIERS.len(), k % QUANTIFIERS.len()))
}

/// The claim of quantifier `i` at profile `p`. The paper finds the AEC's error below the
/// PI's at every profile but the slowest (at v_d1 = 10 rad/s its max |e| is above the
/// PI's: the two are comparable there), and the effort about the same.
fn table2_claim(p: usize, i: usize) -> ClaimSpec {
    let paper = PAPER_TABLE2[p];
    let criterion = if i < ERROR_ROWS && p == 0 {
        Criterion::InRange {
            low: 0.5,
            high: 2.0,
            rule: "comparable: AEC/PI between {low} and {high}".into(),
        }
    } else if i < ERROR_ROWS {
        Criterion::Below {
            bound: 1.0,
            rule: "AEC below PI".into(),
        }
    } else {
        // The variance of u, a second moment of a small residual, is the noisier.
        let tolerance = if i == U_VARIANCE_ROW { 0.15 } else { 0.10 };
        Criterion::NearValue {
            target: 1.0,
            tolerance,
            rule: "similar effort: AEC/PI within ±{tolerance} %".into(),
        }
    };
    ClaimSpec {
        source: format!("Table II, {}", PROFILES[p]).into(),
        statement: QUANTIFIERS[i].into(),
        paper: format!(
            "AEC {}, PI {} (AEC/PI {:.3})",
            fmt_q(paper[0][i]),
            fmt_q(paper[1][i]),
            paper[0][i] / paper[1][i]
        )
        .into(),
        criterion,
    }
}

/// Measures [`table2_claims`] (our AEC/PI ratio of each cell), writes the side-by-side
/// table and draws Fig. 8. The window is each scenario's `table2` (`docs/errata.md#aec-19`);
/// the PI has the friction feedforward, `pi_no_ff` not (`docs/errata.md#aec-20`).
fn table2(results: &Results, out: &mut Out) -> Measured<[Measurement; TABLE2_CELLS]> {
    let mut cells = Vec::with_capacity(TABLE2_CELLS);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Table II of the AEC paper beside the simulated rig\n\n\
         Generated by `eccentric reproduce`. The paper's values are Table II as printed (\"EAC\" is \
         the AEC). Ours are computed over each scenario's `table2` window; `e` uses the true \
         velocity, `e_m` the measured (differentiated encoder) velocity, which is what the \
         paper could compute. `∫u²` is 2000·mean(u²), the paper's convention (a sum over 2000 \
         samples); `∫u² dt` is the integral over our window. `pi_no_ff` is the PI without the \
         friction feedforward.\n"
    );
    for (p, name) in TABLE2.iter().enumerate() {
        let res = scenario(results, name)?;
        let (a, b) = window(&res.scenario, "table2")?;
        let aec = completed(res, "aec")?;
        let pi = completed(res, "pi")?;
        let qa = quantifiers(aec, a, b);
        let qp = quantifiers(pi, a, b);
        let ours = [table2_row(&qa), table2_row(&qp)];
        let ma = measured_error(aec, a, b)?;
        let mp = measured_error(pi, a, b)?;
        let measured = [[ma.0, ma.1, ma.2], [mp.0, mp.1, mp.2]];
        let paper = PAPER_TABLE2[p];
        for i in 0..QUANTIFIERS.len() {
            let ratio = ours[0][i] / ours[1][i];
            let mut ours_text = format!(
                "AEC {}, PI {} (AEC/PI {ratio:.3})",
                fmt_q(ours[0][i]),
                fmt_q(ours[1][i])
            );
            if i < ERROR_ROWS {
                let _ = write!(
                    ours_text,
                    "; from the measured velocity AEC {}, PI {}",
                    fmt_q(measured[0][i]),
                    fmt_q(measured[1][i])
                );
            }
            if i == INTEGRAL_ROW {
                let _ = write!(
                    ours_text,
                    "; ∫u² dt over the {:.1} s window: AEC {:.3}, PI {:.3}",
                    b - a,
                    qa.integral_u_squared,
                    qp.integral_u_squared
                );
            }
            cells.push(measurement(Observation::Value(ratio), ours_text));
        }
        // The side-by-side file.
        let no_ff = completed(res, "pi_no_ff").ok().map(|t| {
            let q = quantifiers(t, a, b);
            let m = measured_error(t, a, b).unwrap_or((f64::NAN, f64::NAN, f64::NAN));
            (table2_row(&q), m, q.integral_u_squared)
        });
        let _ = writeln!(
            md,
            "\n## {} rad/s (`scenarios/{name}.toml`, window [{a}, {b}] s)\n",
            PROFILES[p]
        );
        let _ = writeln!(
            md,
            "| quantifier | paper AEC | paper PI | ours AEC | ours PI | ours AEC, e_m | ours PI, \
             e_m | ours pi_no_ff |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
        for (i, qname) in QUANTIFIERS.iter().enumerate() {
            let m = |c: usize| {
                if i < ERROR_ROWS {
                    fmt_q(measured[c][i])
                } else {
                    "".into()
                }
            };
            let nf = no_ff
                .as_ref()
                .map_or("—".into(), |(row, _, _)| fmt_q(row[i]));
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {nf} |",
                qname.replace('|', "\\|"),
                fmt_q(paper[0][i]),
                fmt_q(paper[1][i]),
                fmt_q(ours[0][i]),
                fmt_q(ours[1][i]),
                m(0),
                m(1)
            );
        }
        let _ = writeln!(
            md,
            "| ∫u² dt over the window | | | {:.3} | {:.3} | | | {} |",
            qa.integral_u_squared,
            qp.integral_u_squared,
            no_ff
                .as_ref()
                .map_or("—".into(), |(_, _, i)| format!("{i:.3}"))
        );
        if p == 1 {
            fig8(results, out, aec, pi, b)?;
            // Table II's mean command against Table I's friction (`docs/errata.md#aec-21`).
            let rig = rig(&res.scenario)?;
            let friction = rig.friction.params();
            let v = 40.0;
            let f40 = rig.friction.steady_state_force(v);
            let (_, kv, _, _) = table2_gains(results)?;
            let paper_u = paper[0][MEAN_U_ROW];
            let paper_e = paper[0][1];
            out.notes.push(format!(
                "Mean command at {v} rad/s: Table II prints {paper_u} (AEC) and {} (PI), well \
                 below Table I's F_C + σ2·{v} = {f40:.3} N m, which our feedforward and plant \
                 share (ours: AEC {:.4}, PI {:.4}). The rig's viscous friction at {v} rad/s was \
                 then about ({paper_u} − {})/{v} = {:.4} N m s/rad, not {}; and a feedforward \
                 with Table I's σ2 would have left a {:.2} N m bias that the AEC's proportional \
                 part cannot supply with Table II's mean |e| = {paper_e:.2} (k_v·{paper_e:.2} = \
                 {:.4} N m). So the experiments' friction compensation was not Table I's model \
                 as printed. The `aec_inexact_ff` run of `{NO_FF}` shows what such a bias does \
                 to the AEC.",
                paper[1][MEAN_U_ROW],
                qa.mean_u,
                qp.mean_u,
                friction.coulomb,
                (paper_u - friction.coulomb) / v,
                friction.sigma2,
                f40 - paper_u,
                kv * paper_e,
            ));
        }
        if let Some((row, _, _)) = &no_ff {
            let whole_pi = quantifiers(pi, 0.0, res.scenario.simulation.duration);
            let whole_no = completed(res, "pi_no_ff")
                .map(|t| quantifiers(t, 0.0, res.scenario.simulation.duration))
                .ok();
            if p == 1
                && let Some(w) = whole_no
            {
                out.notes.push(format!(
                    "Which PI: the comparison uses the PI *with* the friction feedforward, eq. \
                     (42) with H(s) = k_P + k_I/s and s = 0, so that AEC and PI differ only in \
                     H(s) and ẑ1, which is what eq. (45) and Fig. 7 compare. Without it \
                     (`pi_no_ff`) the integrator absorbs the friction: at 40 rad/s its mean |e| \
                     over the window is {} (with: {}), but it starts with a {:.2} rad/s \
                     transient (with: {:.2}) while the integrator builds up 0.82 N m.",
                    fmt_q(row[1]),
                    fmt_q(ours[1][1]),
                    w.max_abs_error,
                    whole_pi.max_abs_error
                ));
            }
        }
    }
    let (abs_md, rel_md) = report_file(results, "aec-rig-table2.md");
    match std::fs::write(&abs_md, md) {
        Ok(()) => out.notes.push(format!(
            "Table II laid out in full beside the paper's, with the measured-velocity errors and \
             the PI without feedforward: [{}]({}).",
            rel_md.display(),
            rel_md.display()
        )),
        Err(e) => out
            .notes
            .push(format!("the Table II file could not be written: {e}")),
    }
    out.notes.push(
        include_str!("../notes/aec_rig/07-table2-in-simulation.md")
            .trim_end()
            .to_owned(),
    );
    let n = cells.len();
    cells
        .try_into()
        .map_err(|_| format!("{n} Table II cells measured, {TABLE2_CELLS} declared"))
}

/// Fig. 8: the AEC and the PI at 40 rad/s over the last 10 s of the run.
fn fig8(
    results: &Results,
    out: &mut Out,
    aec: &TimeResponse,
    pi: &TimeResponse,
    end: f64,
) -> Measured<()> {
    let from = end - 10.0;
    let series = |label: &str, tr: &TimeResponse, col: &str| tail(label, tr, col, from, |v| v);
    let panel = |title: &str, y_label: &str, series: Vec<Series>| PanelPlot {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: y_label.into(),
        series,
        log_x: false,
        log_y: false,
    };
    let measured = {
        let r = series("", aec, "reference")?;
        let m = series("", aec, "velocity_measured")?;
        Series {
            label: "v_d − v_measured".into(),
            y: r.y.iter().zip(&m.y).map(|(a, b)| a - b).collect(),
            x: r.x,
        }
    };
    let panels = [
        panel(
            "Velocity tracking error v_d − v, AEC and PI",
            "error [rad/s]",
            vec![series("PI", pi, "error")?, series("AEC", aec, "error")?],
        ),
        panel(
            "AEC alone: true and measured-velocity error",
            "error [rad/s]",
            vec![measured, series("v_d − v", aec, "error")?],
        ),
        panel(
            "Control input",
            "u [N m]",
            vec![series("PI", pi, "u")?, series("AEC", aec, "u")?],
        ),
        panel(
            "AEC: disturbance d and its estimate ẑ1",
            "[N m]",
            vec![
                series("d", aec, "disturbance")?,
                series("ẑ1", aec, "disturbance_estimate")?,
            ],
        ),
    ];
    out.figure(
        results,
        "aec-rig-fig8.png",
        "Fig. 8: AEC and PI on the rig at v_d = 40 rad/s",
        "Fig. 8 reproduced (Table II, v_d2 = 40 rad/s, the last 10 s): errors and commands of \
         the AEC and the PI; the AEC's error alone, from the true and from the measured velocity",
        &panels,
        2,
    );
    Ok(())
}

/// The plant integration against an independent method.
fn integration_claim() -> ClaimSpec {
    ClaimSpec {
        source: "implementation check".into(),
        statement: "the stiff rig (LuGre bristles relaxing at up to 34 000 1/s) is integrated \
                    accurately"
            .into(),
        paper: "—".into(),
        criterion: Criterion::Below {
            bound: 1e-6,
            rule: "below {bound:e} rad/s".into(),
        },
    }
}

/// The Table II v_d4 runs (30–50 rad/s, the stiffest) again with Dormand–Prince at a
/// tight tolerance, an independent method: the largest velocity difference.
fn integration_check(results: &Results) -> Measured<[Measurement; 1]> {
    use eccentric_sim::ode::Integrator;
    use rayon::prelude::*;
    let res = scenario(results, TABLE2[3])?;
    let mut s = res.scenario.clone();
    let was = s.simulation.integrator;
    s.simulation.integrator = Integrator::DormandPrince {
        rtol: 1e-12,
        atol: 1e-14,
        max_step: s.simulation.sample_time,
    };
    let differences = ["aec", "pi"]
        .par_iter()
        .map(|name| {
            let spec = s
                .controller(name)
                .ok_or_else(|| format!("no controller `{name}`"))?;
            let reference = s.run_one(spec);
            let run = completed(res, name)?;
            if reference.stop.is_some() {
                return Err(format!("the reference rerun of `{name}` stopped"));
            }
            let a = column(&reference.trace, "velocity")?;
            let b = column(run, "velocity")?;
            Ok(a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max))
        })
        .collect::<Measured<Vec<f64>>>()?;
    let worst = differences.into_iter().fold(0.0, f64::max);
    Ok([measurement(
        Observation::Value(worst),
        format!(
            "`{}` (AEC and PI, 40 s at 30–50 rad/s): {was:?} against Dormand–Prince at rtol \
             1e-12, largest velocity difference {worst:.1e} rad/s (the encoder's resolution per \
             sample is 0.052 rad/s)",
            TABLE2[3]
        ),
    )])
}

/// Sec. V's last observation: the AEC without friction compensation.
fn no_feedforward_claims() -> [ClaimSpec; 2] {
    // "At most twice", with the floor the comparison takes below ZHAT_ERROR_FLOOR.
    let twice = 2.0;
    [
        ClaimSpec {
            source: "Sec. V, last paragraph".into(),
            statement: "without friction compensation the estimate θ̂ oscillates strongly".into(),
            paper: "\"a high-oscillatory behavior on the estimate θ̂\" (drift, bursting)".into(),
            criterion: Criterion::InRange {
                low: 10.0,
                high: f64::INFINITY,
                rule: "the std of θ̂ without (and with the inexact) feedforward at least {low}× \
                       the one with it"
                    .into(),
            },
        },
        ClaimSpec {
            source: "Sec. V, last paragraph".into(),
            statement: "this does not change much the time profile of ẑ1".into(),
            paper: "\"this does not change much the time-profile of z1\"".into(),
            criterion: Criterion::All {
                parts: vec![
                    Criterion::Observed {
                        rule: "without F̂ the run completes".into(),
                    },
                    Criterion::InRange {
                        low: 0.0,
                        high: twice,
                        rule: format!(
                            "RMS(ẑ1 − d) is at most twice the one with F̂ (or {} N m)",
                            twice * ZHAT_ERROR_FLOOR
                        )
                        .into(),
                    },
                ],
                joiner: " and ",
            },
        },
    ]
}

/// Measures [`no_feedforward_claims`] and draws θ̂ of the three runs.
fn no_feedforward(results: &Results, out: &mut Out) -> Measured<[Measurement; 2]> {
    let res = scenario(results, NO_FF)?;
    let s = &res.scenario;
    let (p0, p1) = window(s, "predictor")?;
    let with = completed(res, "aec")?;
    let none = run(res, "aec_no_ff")?;
    let inexact = run(res, "aec_inexact_ff")?;
    let th_with = stats(with, "theta_hat", p0, p1)?;
    let th_none = stats(&none.result.trace, "theta_hat", p0, p1)?;
    let th_inexact = stats(&inexact.result.trace, "theta_hat", p0, p1)?;
    let ratio = th_none.std / th_with.std;
    let ratio_inexact = th_inexact.std / th_with.std;
    let oscillation = measurement(
        Observation::Values(vec![ratio, ratio_inexact]),
        format!(
            "θ̂ over [{p0}, {p1}] s (predictor, 30 rad/s): with F̂ {:.4} ± {:.4}; without F̂ \
             between {:.1} and {:.1} (std {:.2}, {ratio:.0}×); with F̂'s σ2 = 0.0059 (a 0.15 N m \
             bias) between {:.2} and {:.2} (std {:.3}, {ratio_inexact:.0}×)",
            th_with.mean,
            th_with.std,
            th_none.min,
            th_none.max,
            th_none.std,
            th_inexact.min,
            th_inexact.max,
            th_inexact.std
        ),
    );
    let stop = |r: &Run| {
        r.result.stop.as_ref().map_or("completed".to_owned(), |s| {
            format!("diverged at t = {:.2} s", s.t)
        })
    };
    let dist = |t: &TimeResponse| -> Measured<f64> {
        let z = column(t, "disturbance_estimate")?;
        let d = column(t, "disturbance")?;
        let v: Vec<f64> = t
            .t()
            .iter()
            .enumerate()
            .filter(|(_, tt)| **tt >= p0 && **tt <= p1)
            .map(|(k, _)| (z[k] - d[k]).powi(2))
            .collect();
        Ok((v.iter().sum::<f64>() / v.len().max(1) as f64).sqrt())
    };
    let (e_with, e_none, e_inexact) = (
        dist(with)?,
        dist(&none.result.trace)?,
        dist(&inexact.result.trace)?,
    );
    let profile = measurement(
        Observation::Each(vec![
            Observation::Fact(none.result.stop.is_none()),
            Observation::Value(e_none / e_with.max(ZHAT_ERROR_FLOOR)),
        ]),
        format!(
            "RMS(ẑ1 − d) over [{p0}, {p1}] s: with F̂ {e_with:.4} N m, without {e_none:.3} N m, \
             inexact {e_inexact:.3} N m (Λ = {:.3} N m). Switched to compensation at t = 10 s: \
             with F̂ {}, without {}, inexact {}",
            rig(s)?.amplitude(30.0),
            stop(run(res, "aec")?),
            stop(none),
            stop(inexact)
        ),
    );
    // θ̂ of the three, each on its own scale.
    let mut panels = Vec::new();
    for (name, title) in [
        ("aec", "with the friction feedforward"),
        ("aec_no_ff", "without friction compensation"),
        ("aec_inexact_ff", "inexact feedforward (σ2 = 0.0059)"),
    ] {
        let tr = &run(res, name)?.result.trace;
        let t = tr.t();
        let end = t.iter().position(|&x| x >= p1).unwrap_or(t.len());
        panels.push(PanelPlot {
            title: format!("θ̂, {title}"),
            x_label: "t [s]".into(),
            y_label: "θ̂ [-]".into(),
            series: vec![Series {
                label: name.into(),
                x: t[..end].to_vec(),
                y: column(tr, "theta_hat")?[..end].to_vec(),
            }],
            log_x: false,
            log_y: false,
        });
    }
    out.figure(
        results,
        "aec-rig-no-ff-theta.png",
        "θ̂ of the AEC at 30 rad/s (predictor mode)",
        &format!(
            "Sec. V: θ̂ in predictor mode (before compensation starts at {p1} s) with, without, \
             and with an inexact friction feedforward; note the scales"
        ),
        &panels,
        3,
    );
    out.notes.push(
        include_str!("../notes/aec_rig/08-without-friction-compensation.md")
            .trim_end()
            .to_owned(),
    );
    Ok([oscillation, profile])
}

/// First time at which `|θ̂|` exceeds `limit`, if any.
fn burst_time(trace: &TimeResponse, limit: f64) -> Measured<Option<f64>> {
    let th = column(trace, "theta_hat")?;
    Ok(trace
        .t()
        .iter()
        .zip(th)
        .find(|(_, x)| !x.is_finite() || x.abs() > limit)
        .map(|(t, _)| *t))
}

/// Velocity reversals: the AEC as printed and the two remedies.
fn reversal_claims() -> [ClaimSpec; 3] {
    [
        ClaimSpec {
            source: "Sec. IV-A (end)".into(),
            statement: "the velocity zero crossings are the conceptual problem: Λ follows \
                        sign(v) (41), which the internal model does not"
                .into(),
            paper: "\"the only conceptual problem lies on the velocity zero crossings\"; \
                    evaluated by experiments (not shown)"
                .into(),
            criterion: Criterion::Any {
                parts: vec![
                    Criterion::Observed {
                        rule: "the printed AEC bursts".into(),
                    },
                    // Our mean |e| over the PI's.
                    Criterion::Above {
                        bound: 1.0,
                        rule: "is worse than the PI over the last 20 s".into(),
                    },
                ],
                joiner: " or ",
            },
        },
        ClaimSpec {
            source: "our remedy (`flip_on_reversal`)".into(),
            statement: "changing the sign of ẑ1 and ẑ2 when the velocity crosses ±1 rad/s (as \
                        z1, z2 do by (41)) removes the problem"
                .into(),
            paper: "— (the paper proposes no remedy)".into(),
            criterion: Criterion::All {
                parts: vec![
                    Criterion::Observed {
                        rule: "no burst".into(),
                    },
                    // Our mean |e| over the PI's.
                    Criterion::Below {
                        bound: 1.0,
                        rule: "mean |e| over the last 20 s below the PI's".into(),
                    },
                    Criterion::Near {
                        tolerance: 0.15,
                        rule: "mean θ̂ within {tolerance} % of ω²".into(),
                    },
                ],
                joiner: ", ",
            },
        },
        ClaimSpec {
            source: "our remedy (`freeze_adaptation`)".into(),
            statement: "freezing the adaptation alone (θ̂ held while |v| < 1 rad/s) is not a \
                        remedy"
                .into(),
            paper: "—".into(),
            criterion: Criterion::Observed {
                rule: "the frozen AEC without flipping still bursts".into(),
            },
        },
    ]
}

/// Measures [`reversal_claims`] and draws θ̂ and the errors.
fn reversals(results: &Results, out: &mut Out) -> Measured<[Measurement; 3]> {
    let rv = reversal_run(results)?;
    let plain = rv.describe("aec")?;
    let freeze = rv.describe("aec_freeze")?;
    let flip = rv.describe("aec_flip")?;
    let both = rv.describe("aec_flip_freeze")?;
    let printed = reversal_printed(&rv, &plain);
    let flipped = reversal_flipped(&rv, &flip, &both, fig5_theta(results))?;
    let frozen = reversal_frozen(&freeze);
    let panels = reversal_panels(&rv)?;
    out.figure(
        results,
        "aec-rig-reversal.png",
        "Velocity reversals on the rig: v_d = 20 cos(πt/2)",
        "Reversals: θ̂ drifts and bursts unless ẑ1, ẑ2 follow the sign of v; errors of the AEC \
         as printed, and of the flipping AEC against the PI",
        &panels,
        2,
    );
    Ok([printed, flipped, frozen])
}

/// The reversal scenario and what every one of its runs is compared with.
struct ReversalRun<'r> {
    /// The scenario's result.
    res: &'r ScenarioResult,
    /// ω², what θ̂ should converge to.
    w2: f64,
    /// The late window (s).
    l0: f64,
    /// Its end (s).
    l1: f64,
    /// The PI's mean |e| over the late window (rad/s).
    pi_error: f64,
}

/// What one AEC run shows of the reversals.
struct Described {
    /// Its text in the "ours" column.
    text: String,
    /// Whether θ̂ burst (or the run diverged).
    burst: bool,
    /// Its mean |e| over the late window (NaN if the run stopped).
    late: f64,
}

/// The reversal scenario's rig, late window and PI run; why they cannot be read.
fn reversal_run(results: &Results) -> Measured<ReversalRun<'_>> {
    let res = scenario(results, REVERSAL)?;
    let s = &res.scenario;
    let rig = rig(s)?;
    let w2 = rig.frequency().powi(2);
    let (l0, l1) = window(s, "late")?;
    let pi = completed(res, "pi")?;
    let pi_error = quantifiers(pi, l0, l1).mean_abs_error;
    Ok(ReversalRun {
        res,
        w2,
        l0,
        l1,
        pi_error,
    })
}

impl ReversalRun<'_> {
    /// A run's text, whether θ̂ burst (or the run diverged), and its late mean |e|.
    fn describe(&self, name: &str) -> Measured<Described> {
        let (l0, l1) = (self.l0, self.l1);
        let limit = BURST_LIMIT;
        let r = run(self.res, name)?;
        let tr = &r.result.trace;
        let burst = burst_time(tr, limit)?;
        let late = if r.result.stop.is_none() {
            quantifiers(tr, l0, l1).mean_abs_error
        } else {
            f64::NAN
        };
        let th_end = stats(tr, "theta_hat", l0, l1)
            .map(|s| s.mean)
            .unwrap_or(f64::NAN);
        let text = match (&r.result.stop, burst) {
            (Some(stop), b) => format!(
                "`{name}`: θ̂ bursts (|θ̂| > {limit} at t = {:.1} s), the run diverges at t = \
                 {:.1} s",
                b.unwrap_or(stop.t),
                stop.t
            ),
            (None, Some(b)) => format!(
                "`{name}`: θ̂ bursts (|θ̂| > {limit} at t = {b:.1} s); mean |e| over [{l0}, {l1}] \
                 s = {late:.3}"
            ),
            (None, None) => format!(
                "`{name}`: no burst; mean |e| over [{l0}, {l1}] s = {late:.4}, mean θ̂ = \
                 {th_end:.4}"
            ),
        };
        Ok(Described {
            text,
            burst: burst.is_some() || r.result.stop.is_some(),
            late,
        })
    }

    /// A run's column from `from` on, clipped to ±`clip`, for the figure.
    fn clipped(&self, name: &str, col: &str, from: f64, clip: f64) -> Measured<Series> {
        let tr = &run(self.res, name)?.result.trace;
        tail(name, tr, col, from, |v| v.clamp(-clip, clip))
    }
}

/// Column `col` of `tr` from `from` on, each value through `map`, as a figure's series.
fn tail(
    label: &str,
    tr: &TimeResponse,
    col: &str,
    from: f64,
    map: impl Fn(f64) -> f64,
) -> Measured<Series> {
    let x = column(tr, col)?;
    let (t, y): (Vec<f64>, Vec<f64>) = tr
        .t()
        .iter()
        .zip(x)
        .filter(|(t, _)| **t >= from)
        .map(|(t, v)| (*t, map(*v)))
        .unzip();
    Ok(Series {
        label: label.into(),
        x: t,
        y,
    })
}

/// Fig. 5's mean θ̂ after convergence, the reference for the flipping AEC's (NaN if
/// missing).
fn fig5_theta(results: &Results) -> f64 {
    scenario(results, FIG5)
        .and_then(|r| completed(r, "aec").map(|t| (r, t)))
        .and_then(|(r, t)| {
            let (a, b) = window(&r.scenario, "after")?;
            stats(t, "theta_hat", a, b)
        })
        .map(|s| s.mean)
        .unwrap_or(f64::NAN)
}

/// The AEC as printed: it bursts, or does worse than the PI.
fn reversal_printed(rv: &ReversalRun<'_>, plain: &Described) -> Measurement {
    measurement(
        Observation::Each(vec![
            Observation::Fact(plain.burst),
            Observation::Value(plain.late / rv.pi_error),
        ]),
        format!(
            "v_d = 20 cos(πt/2) on the rig, the AEC as printed: {}. The PI: mean |e| = {:.3}",
            plain.text, rv.pi_error
        ),
    )
}

/// Flipping ẑ1, ẑ2 at reversals: no burst, better than the PI, θ̂ at ω².
fn reversal_flipped(
    rv: &ReversalRun<'_>,
    flip: &Described,
    both: &Described,
    fig5_theta: f64,
) -> Measured<Measurement> {
    let w2 = rv.w2;
    let th_flip = stats(
        &run(rv.res, "aec_flip")?.result.trace,
        "theta_hat",
        rv.l0,
        rv.l1,
    )?;
    Ok(measurement(
        Observation::Each(vec![
            Observation::Fact(!flip.burst && !both.burst),
            Observation::Value(flip.late / rv.pi_error),
            Observation::Relative {
                value: th_flip.mean,
                target: w2,
            },
        ]),
        format!(
            "{}; {}; θ̂ = {:.4} ± {:.4} vs ω² = {w2:.4} (Fig. 5: {fig5_theta:.4})",
            flip.text, both.text, th_flip.mean, th_flip.std
        ),
    ))
}

/// Freezing the adaptation alone: the AEC still bursts.
fn reversal_frozen(freeze: &Described) -> Measurement {
    measurement(
        Observation::Fact(freeze.burst),
        format!(
            "{}: θ̂ is spoiled after the reversal, while ẑ1 re-learns at speed, not inside \
             the band",
            freeze.text
        ),
    )
}

/// Figure: θ̂ of each AEC, and the errors of the flipping AEC and the PI.
fn reversal_panels(rv: &ReversalRun<'_>) -> Measured<Vec<PanelPlot>> {
    let (w2, l1) = (rv.w2, rv.l1);
    let omega = Series {
        label: "ω²".into(),
        x: vec![0.0, rv.res.scenario.simulation.duration],
        y: vec![w2, w2],
    };
    Ok(vec![
        PanelPlot {
            title: "θ̂ without flipping (clipped to ±2)".into(),
            x_label: "t [s]".into(),
            y_label: "θ̂ [-]".into(),
            series: vec![
                rv.clipped("aec", "theta_hat", 0.0, 2.0)?,
                rv.clipped("aec_freeze", "theta_hat", 0.0, 2.0)?,
            ],
            log_x: false,
            log_y: false,
        },
        PanelPlot {
            title: "θ̂ with flipping at reversals".into(),
            x_label: "t [s]".into(),
            y_label: "θ̂ [-]".into(),
            series: vec![
                rv.clipped("aec_flip", "theta_hat", 0.0, 2.0)?,
                rv.clipped("aec_flip_freeze", "theta_hat", 0.0, 2.0)?,
                omega,
            ],
            log_x: false,
            log_y: false,
        },
        PanelPlot {
            title: "Tracking error, the AEC as printed (clipped to ±5)".into(),
            x_label: "t [s]".into(),
            y_label: "error [rad/s]".into(),
            series: vec![rv.clipped("aec", "error", 0.0, 5.0)?],
            log_x: false,
            log_y: false,
        },
        PanelPlot {
            title: "Tracking error over the last 8 s: AEC with flipping vs PI".into(),
            x_label: "t [s]".into(),
            y_label: "error [rad/s]".into(),
            series: vec![
                rv.clipped("pi", "error", l1 - 8.0, 5.0)?,
                rv.clipped("aec_flip", "error", l1 - 8.0, 5.0)?,
            ],
            log_x: false,
            log_y: false,
        },
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Verdict;

    #[test]
    fn table_ii_s_rows_are_declared_from_the_printed_table() {
        let specs = table2_claims();
        let first = &specs[0];
        assert_eq!(first.source, "Table II, v_d1 = 10");
        assert_eq!(first.statement, "max |e|");
        assert_eq!(first.paper, "AEC 0.4326, PI 0.2834 (AEC/PI 1.526)");
        assert_eq!(
            first.criterion.describe(),
            "comparable: AEC/PI between 0.5 and 2"
        );
        // Profile v_d2, the variance of u: the last quantifier of the second profile.
        let var_u = &specs[QUANTIFIERS.len() + U_VARIANCE_ROW];
        assert_eq!(var_u.source, "Table II, v_d2 = 40");
        assert_eq!(var_u.paper, "AEC 2.40e-3, PI 2.60e-3 (AEC/PI 0.923)");
        assert_eq!(
            var_u.criterion.describe(),
            "similar effort: AEC/PI within ±15 %"
        );
        // The criteria state what Table II shows: the paper's own ratios meet them, row by
        // row (v_d1's max |e|, where the AEC's is above the PI's, as "comparable").
        for (k, spec) in specs.iter().enumerate() {
            let (p, i) = (k / QUANTIFIERS.len(), k % QUANTIFIERS.len());
            let ratio = PAPER_TABLE2[p][0][i] / PAPER_TABLE2[p][1][i];
            let verdict = spec.judge(Ok(measurement(Observation::Value(ratio), String::new())));
            assert_eq!(
                verdict.verdict,
                Verdict::Holds,
                "{} {}",
                spec.source,
                spec.statement
            );
        }
    }

    #[test]
    fn an_unmeasured_section_keeps_every_declared_claim_and_says_why() {
        let section = section(&Results::default());
        assert_eq!(
            section.claims.len(),
            3 + 4 + 2 + 3 + 1 + TABLE2_CELLS + 1 + 2 + 3
        );
        for c in &section.claims {
            assert_ne!(c.criterion, "—", "{}", c.statement);
            // Table II's ∫u² reading needs only the paper's numbers.
            if c.source == "Sec. IV-C, Table II" {
                assert_eq!(c.verdict, Verdict::Holds);
            } else {
                assert!(
                    matches!(&c.verdict, Verdict::NotMeasured(why) if why.contains("not found")),
                    "{}: {:?}",
                    c.statement,
                    c.verdict
                );
            }
        }
        // The notes that need no run are all there.
        assert_eq!(section.notes.len(), 6);
        assert!(section.notes.iter().all(|n| !n.ends_with('\n')));
    }
}
