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

use super::{
    Claim, Figure, Measured, Results, ScenarioResult, Section, Verdict, draw_figure, report_file,
};
use eccentric_sim::metrics::{Quantifiers, quantifiers};
use eccentric_sim::plant::EccentricRig;
use eccentric_sim::plot::{PanelPlot, Series};
use eccentric_sim::scenario::{ControllerKind, PlantSpec, Run, Scenario};
use eccentric_sim::trace::TimeResponse;
use std::fmt::Write as _;

const PAPER: &str = "C. Canudas de Wit and L. Praly, “Adaptive eccentricity compensation”, IEEE Trans. Control Systems Technology 8(5), 2000, Section IV";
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
/// [`QUANTIFIERS`].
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

/// The number of samples Table II's "∫u²" sums over (see the claim that checks it).
const TABLE2_SAMPLES: f64 = 2000.0;

/// The frequency at which the paper reads the gap between the sensitivities (Fig. 7).
const FIG7_FREQUENCY: f64 = 4.8;

pub(super) fn section(results: &Results) -> Section {
    let mut out = Out::default();
    out.notes.extend(general_notes());
    group(
        &mut out,
        "Sec. IV-A, eqs. (32), (39)",
        "the rig's figures",
        |o| rig_figures(results, o),
    );
    group(&mut out, "Sec. IV-B.1, Fig. 5", "Fig. 5", |o| {
        fig5(results, o)
    });
    group(&mut out, "Sec. IV-B.2, Fig. 6", "Fig. 6", |o| {
        fig6(results, o)
    });
    group(&mut out, "Sec. IV-C, Fig. 7, eq. (45)", "Fig. 7", |o| {
        fig7(results, o)
    });
    group(&mut out, "Sec. IV-C, Table II", "Table II", |o| {
        table2(results, o)
    });
    group(
        &mut out,
        "implementation check",
        "the plant integration",
        |o| integration_check(results, o),
    );
    group(
        &mut out,
        "Sec. V, last paragraph",
        "friction compensation",
        |o| no_feedforward(results, o),
    );
    group(
        &mut out,
        "Sec. IV-A, velocity reversals",
        "reversals",
        |o| reversals(results, o),
    );
    let scenarios = SCENARIOS.iter().map(|s| (*s).to_owned()).collect();
    Section {
        title: "Adaptive eccentricity compensation — Section IV, the eccentric-wheel rig (Figs. 5–8, Table II)".into(),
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

/// Runs one group of claims; if it cannot be measured, one row says why.
fn group(out: &mut Out, source: &str, what: &str, f: impl FnOnce(&mut Out) -> Measured<()>) {
    if let Err(why) = f(out) {
        out.claims.push(Claim {
            source: source.to_owned(),
            statement: format!("the claims on {what}"),
            paper: "—".into(),
            ours: "—".into(),
            criterion: "—".into(),
            verdict: Verdict::NotMeasured(why),
        });
    }
}

fn general_notes() -> Vec<String> {
    vec![
        "What is reproduced: the experiments of Section IV rerun on the *model* of the rig \
         (plant type `rig`, eqs. (31)–(41)), not on the rig. The model has Table I's friction, \
         inertias, gear ratio and radii, LuGre friction proportional to the normal force that the \
         eccentric wheel modulates (so the disturbance's amplitude follows sign(v), eq. (41)), \
         a 120 000-count encoder and the velocity differentiated over the 1 ms sample. It has no \
         other noise, no unmodelled friction and a purely sinusoidal normal-force variation; the \
         paper attributes its ẑ1's imperfections to the rubber ring's non-uniform deformation."
            .into(),
        "Parameters the paper does not give: k_S, F_N and F_Nm (only ε = k_S(R−r)/2·(F_N/n)/(F_Nm + F_N/n) \
         matters; the defaults k_S = 200 1/m, F_N = 155 N, F_Nm = 10 N give ε = 0.1, chosen from \
         Table II's variance of u, see the claim); the phase Φ = 0; the initial state (the plant in \
         steady sliding at v_d(0), the observer at θ̂ = ẑ1 = ẑ2 = 0, the feedforward's η̂ in steady \
         state at v_d(0), which is eq. (44)'s η̂(0) = 0 for a drive starting at rest)."
            .into(),
        "Misprints read: Table I's units of σ0 and σ1 are swapped (σ0 = 260 N m/rad is the \
         stiffness, σ1 = 0.6 N m s/rad the damping); footnote 2's exponent is e^{−(v/v0)²} (the \
         plant has the Stribeck curve, F_S = 0.42, v0 = 0.01 rad/s; the feedforward, like eq. (44), \
         does not); eq. (44)'s μ0 is F_C (else F̂ would settle at μ0 sign v_d); the encoder's \
         resolution is 2π/120000 = 52.4 µrad, not 0.52 µrad."
            .into(),
        "Gains: k_v = 40, k_P = 50, k_I = 400 are read as J·40, J·50, J·400 with J = 0.0022 \
         (0.088, 0.11, 0.88; the Fig. 7 claims check this reading); k0 = 1, k1 = 5, γ = 2. The \
         compensators use Table I's J = 0.0022, the plant J_m + J_l/n² = 0.002012."
            .into(),
        "Integration: the bristle state is stiff (σ0|v|/F_C = 27 000 1/s at 40 rad/s); the rig \
         scenarios integrate the plant in momentum coordinates with the exponential RK4 of \
         Cox & Matthews (`etdrk4`, rtol 1e-12, atol 1e-14, steps ≤ 1 ms), which holds the \
         bristles exactly at their steady deflection at speed, checked against \
         Dormand–Prince at rtol 1e-12 below (docs/performance.md). The feedforward \
         integrates (44) exactly for the velocity held over each sample."
            .into(),
        "Errors: `error` is v_d − v with the true velocity; the paper could only compute v_d minus \
         the *measured* (differentiated) velocity, which carries the encoder's quantisation noise \
         (one count per sample is 0.052 rad/s). Where it matters both are given."
            .into(),
    ]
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

fn rig_figures(results: &Results, out: &mut Out) -> Measured<()> {
    let res = scenario(results, FIG5)?;
    let rig = rig(&res.scenario)?;
    let w = rig.frequency();
    out.claims.push(Claim {
        source: "Sec. IV-A, eq. (39), Sec. IV-B.1".into(),
        statement: "the dimensionless eccentricity frequency at the motor is ω = 2R0/(n(r + R))"
            .into(),
        paper: "ω = 3/15 = 0.2".into(),
        ours: format!(
            "2·{R0}/({n}·({r} + {R})) = {w:.4} (ω̄ = {wl:.3} at the load), ω² = {w2:.4}",
            R0 = rig.cylinder_radius,
            n = rig.gear_ratio,
            r = rig.wheel_radius_min,
            R = rig.wheel_radius_max,
            wl = rig.load_frequency(),
            w2 = w * w
        ),
        criterion: "within 5 % of 0.2 (the paper divides by 15, not n = 15.5)".into(),
        verdict: Verdict::from((w - 0.2).abs() <= 0.01),
    });
    let j = rig.inertia();
    let printed = 0.0022;
    out.claims.push(Claim {
        source: "Sec. IV-A, eq. (32), Table I".into(),
        statement: "the total inertia at the motor is J = J_m + J_l/n²".into(),
        paper: "J = 0.0022 kg m² (Table I), with J_m = 0.00196, J_l = 0.0125, n = 15.5".into(),
        ours: format!(
            "J_m + J_l/n² = {} + {}/{}² = {j:.6} kg m², {:.1} % below the printed J",
            rig.motor_inertia,
            rig.load_inertia,
            rig.gear_ratio,
            100.0 * (printed - j) / printed
        ),
        criterion: "Table I's J equals J_m + J_l/n² within 2 % (the plant uses J_m + J_l/n², the compensators 0.0022)".into(),
        verdict: Verdict::from((j - printed).abs() <= 0.02 * printed),
    });
    // The disturbance amplitude: what Fig. 5's 12 % and Table II's variance of u imply.
    let (jc, kv, kp, ki) = table2_gains(results)?;
    let w30 = w * 30.0;
    let t_aec_30 = sensitivity(jc, kv, 0.0, w30);
    let lambda_12 = 0.12 * 30.0 / t_aec_30;
    let eps = rig.modulation();
    let lambda_ours = rig.amplitude(30.0);
    let implied: Vec<f64> = [0, 1]
        .iter()
        .map(|&p| (2.0 * PAPER_TABLE2[p][0][6]).sqrt())
        .collect();
    let pi_40 = sensitivity(jc, kp, ki, w * 40.0);
    let mut ours_var = Vec::new();
    for (p, name) in TABLE2.iter().enumerate().take(2) {
        let r = scenario(results, name)?;
        let (a, b) = window(&r.scenario, "table2")?;
        let q = quantifiers(completed(r, "aec")?, a, b);
        ours_var.push((p, q.u_variance));
    }
    let within = ours_var
        .iter()
        .all(|(p, v)| (0.5..=2.0).contains(&(v / PAPER_TABLE2[*p][0][6])));
    out.claims.push(Claim {
        source: "Sec. IV-A, eqs. (40)–(41); Table II".into(),
        statement: "the disturbance amplitude Λ = ε (F_C sign v + σ2 v) of the modelled rig (ε is not printed; chosen here)".into(),
        paper: format!(
            "not printed. A compensator that cancels Λ cos(·) has var u ≈ Λ²/2: Table II's AEC var u at v_d1, v_d2 (0.0023, 0.0024) imply Λ ≈ {:.3}, {:.3} N m; Fig. 5's \"12 % of v_d\" with k_v = J·40 would need Λ = 0.12·30/|T_AEC(j·{w30:.2})| = {lambda_12:.2} N m",
            implied[0], implied[1]
        ),
        ours: format!(
            "ε = {eps:.3}: Λ = {:.3} / {lambda_ours:.3} / {:.3} N m at 10 / 30 / 40 rad/s; our AEC's var u = {:.4} (v_d1), {:.4} (v_d2). The 12 % reading (ε = {:.2}) would give var u ≈ {:.3} and a PI error of ±{:.1} rad/s at 40 rad/s (Table II: max 0.40)",
            rig.amplitude(10.0),
            rig.amplitude(40.0),
            ours_var[0].1,
            ours_var[1].1,
            lambda_12 / rig.friction.steady_state_force(30.0),
            lambda_12 * lambda_12 / 2.0,
            pi_40 * lambda_12 / rig.friction.steady_state_force(30.0) * rig.friction.steady_state_force(40.0),
        ),
        criterion: "our var u at v_d1 and v_d2 within a factor 2 of Table II's".into(),
        verdict: Verdict::from(within),
    });
    Ok(())
}

fn fig5(results: &Results, out: &mut Out) -> Measured<()> {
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
        caption: "Fig. 5 reproduced on the modelled rig: tracking error, command, disturbance and ẑ1, θ̂ (v_d = 30 rad/s, compensation from t = 10 s)".into(),
        path: res.dir.join("aec.png"),
    });
    out.claims.push(Claim {
        source: "Sec. IV-B.1, Fig. 5".into(),
        statement: format!("the uncompensated error at {vd} rad/s (predictor, s = 0)"),
        paper: "about 12 % of v_d".into(),
        ours: format!(
            "max |e| over [{b0}, {b1}] s = {:.3} rad/s = {:.1} % of v_d (RMS {:.1} %); from the measured velocity {:.1} %",
            before.max_abs_error,
            pct(before.max_abs_error),
            pct(before.rms_error),
            pct(mb)
        ),
        criterion: "of the paper's order: between 2 % and 15 % of v_d (see the amplitude claim for why not 12 %)".into(),
        verdict: Verdict::from((2.0..=15.0).contains(&pct(before.max_abs_error))),
    });
    let ratio = before.max_abs_error / after.max_abs_error;
    out.claims.push(Claim {
        source: "Sec. IV-B.1, Fig. 5".into(),
        statement: "compensating the eccentricity (s = 1 from t = 10 s) cancels the oscillation in the error".into(),
        paper: "the error falls from about 12 % to 1.5 % of v_d (8×)".into(),
        ours: format!(
            "max |e| {:.2} % → {:.3} % of v_d over [{a0}, {a1}] s ({ratio:.0}×; RMS {:.0}×); from the measured velocity {:.2} % → {:.2} % ({:.0}×, the encoder's quantisation is the floor)",
            pct(before.max_abs_error),
            pct(after.max_abs_error),
            before.rms_error / after.rms_error,
            pct(mb),
            pct(ma),
            mb / ma
        ),
        criterion: "max |e| at least 8× smaller".into(),
        verdict: Verdict::from(ratio >= 8.0),
    });
    let th = stats(trace, "theta_hat", a0, a1)?;
    let w2 = rig.frequency().powi(2);
    let rel = (th.mean - w2).abs() / w2;
    out.claims.push(Claim {
        source: "Sec. IV-B.1, Fig. 5 (lower right)".into(),
        statement: "θ̂ converges (in average) to ω²".into(),
        paper: "≈ 0.055 on the rig (ω = 0.23); 0.04 in theory (ω = 0.2)".into(),
        ours: format!(
            "mean θ̂ over [{a0}, {a1}] s = {:.4} ± {:.4} (std); the modelled rig's ω² = {w2:.4} ({:.1} % off). The rig's 0.055 comes from its rubber ring and is not in the model",
            th.mean, th.std, 100.0 * rel
        ),
        criterion: "within 10 % of the geometric ω² = (2R0/(n(r+R)))²".into(),
        verdict: Verdict::from(rel <= 0.10),
    });
    // The period of ẑ1 in angle, as the paper reads ω off Fig. 5.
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
    let rel_w = (w_est - rig.frequency()).abs() / rig.frequency();
    out.claims.push(Claim {
        source: "Sec. IV-B.1".into(),
        statement: "ẑ1 is a sinusoid whose period gives ω".into(),
        paper: "ω = 2π/(vT) ≈ 0.2 from the period of ẑ1".into(),
        ours: format!(
            "{} zero crossings of ẑ1 over [{a0}, {a1}] s: ω = π·{half_periods:.0}/Δx = {w_est:.4}",
            crossings.len()
        ),
        criterion: "within 5 % of the rig's ω".into(),
        verdict: Verdict::from(rel_w <= 0.05),
    });
    Ok(())
}

fn fig6(results: &Results, out: &mut Out) -> Measured<()> {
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
    out.claims.push(Claim {
        source: "Sec. IV-B.2, Fig. 6 (lower right)".into(),
        statement: "under the time-varying velocity θ̂ tends to the value obtained at constant velocity".into(),
        paper: "\"similar to the one obtained for constant velocity\"".into(),
        ours: format!(
            "mean θ̂ over [{c0}, {c1}] s = {:.4} ± {:.4}; at 30 rad/s (Fig. 5) {:.4} ± {:.4}; {:.1} % apart",
            th6.mean,
            th6.std,
            th5.mean,
            th5.std,
            100.0 * rel
        ),
        criterion: "means within 10 % of each other".into(),
        verdict: Verdict::from(rel <= 0.10),
    });
    let before = quantifiers(t6, b0, b1);
    let after = quantifiers(t6, c0, c1);
    let ratio = before.max_abs_error / after.max_abs_error;
    out.claims.push(Claim {
        source: "Sec. IV-B.2, Fig. 6 (upper left)".into(),
        statement: "the global behaviour of Fig. 5 is preserved: compensation cancels the oscillation".into(),
        paper: "\"the global system behavior is preserved\"".into(),
        ours: format!(
            "max |e| {:.3} rad/s over [{b0}, {b1}] s → {:.4} rad/s over [{c0}, {c1}] s ({ratio:.0}×)",
            before.max_abs_error, after.max_abs_error
        ),
        criterion: "at least 8× smaller, as at constant speed".into(),
        verdict: Verdict::from(ratio >= 8.0),
    });
    Ok(())
}

fn fig7(results: &Results, out: &mut Out) -> Measured<()> {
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
    out.claims.push(Claim {
        source: "Sec. IV-C, Fig. 7".into(),
        statement: format!("at {wf} rad/s |T_PI| is below |T_AEC|, T = 1/(Js + H(s)) (45)"),
        paper: "about 8 dB".into(),
        ours: format!(
            "{g_scaled:.2} dB with the J-scaled gains (k_v = {kv:.3}, k_P = {kp:.3}, k_I = {ki:.3}, J = {j}); {g_printed:.2} dB with the gains as printed (40, 50, 400): at this frequency the two readings agree"
        ),
        criterion: "between 6 and 10 dB".into(),
        verdict: Verdict::from((6.0..=10.0).contains(&g_scaled)),
    });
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
    let table_var_u_min = PAPER_TABLE2
        .iter()
        .flat_map(|p| p.iter().map(|c| c[6]))
        .fold(f64::INFINITY, f64::min);
    let far = 100.0;
    let g_far_scaled = gap(kv, kp, ki, far);
    let g_far_printed = gap(kv0, kp0, ki0, far);
    let scaled_ok = pole(kv).abs() < 1.0
        && pole(kp).abs() < 1.0
        && kp * kp * var_v < table_var_u_min
        && g_far_scaled.abs() < 1.0;
    let printed_fails = pole(kv0).abs() >= 1.0
        || kp0 * kp0 * var_v >= table_var_u_min
        || g_far_printed.abs() >= 1.0;
    out.claims.push(Claim {
        source: "Sec. IV-B/C, docs/errata.md#aec-14".into(),
        statement: "the printed gains k_v = 40, k_P = 50, k_I = 400 are J·40, J·50, J·400 (as k_v = J·40 in Section III)".into(),
        paper: "printed without J; Fig. 7: |T_AEC| > |T_PI| on [0, 40 rad/s], ≈ elsewhere; Table II: var u ≥ 0.0023".into(),
        ours: format!(
            "sampled P-loop pole 1 − k h/J at h = 1 ms: {:.3} (J·40) vs {:.1} (40: unstable); u noise from the encoder, k_P² (q/h)²/6 = {:.1e} vs {:.2} N² m² (velocity noise variance (q/h)²/6 = {var_v:.2e}, measured on the Fig. 5 trace {var_v_sim:.2e}); gap at {far} rad/s {g_far_scaled:.2} dB vs {g_far_printed:.2} dB (the J-scaled loop's bandwidth k_v/J = {:.0} rad/s is the paper's 40 rad/s)",
            pole(kv),
            pole(kv0),
            kp * kp * var_v,
            kp0 * kp0 * var_v,
            kv / j
        ),
        criterion: "the J-scaled reading is stable at 1 ms, keeps the encoder's u noise below Table II's var u, and has |T_AEC| ≈ |T_PI| (< 1 dB) above 40 rad/s; the printed reading fails one of these".into(),
        verdict: Verdict::from(scaled_ok && printed_fails),
    });
    let w40 = rig.frequency() * 40.0;
    out.claims.push(Claim {
        source: "Sec. IV-C, Fig. 8".into(),
        statement: "at v_d = 40 rad/s the disturbance's spectrum is concentrated at 4.8 rad/s".into(),
        paper: "d(x(t)) = Λ cos(4.8t + Φ)".into(),
        ours: format!(
            "ω·40 = {w40:.2} rad/s with the rig's ω = {:.4} (9.4 rad/s with the paper's measured θ̂ = 0.055); 4.8 rad/s would need ω = 0.12. The gap there is {:.2} dB",
            rig.frequency(),
            gap(kv, kp, ki, w40)
        ),
        criterion: "ω·40 within 10 % of 4.8 rad/s".into(),
        verdict: Verdict::from((w40 - 4.8).abs() <= 0.48),
    });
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
            "Fig. 7 reproduced: |T_AEC| and |T_PI| (eq. (45)) for both readings of the gains; at {wf} rad/s the gap is {g_scaled:.1} dB (J-scaled) and {g_printed:.1} dB (as printed)"
        ),
        &panels,
        2,
    );
    Ok(())
}

/// Our seven Table II quantifiers of one run over `[a, b]`, with `∫u²` as the paper's
/// sum over 2000 samples, `2000 · mean(u²)`.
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

fn table2(results: &Results, out: &mut Out) -> Measured<()> {
    // Table II's ∫u² column against N·(mean² + var) with N = 2000, from the paper's numbers.
    let worst = PAPER_TABLE2
        .iter()
        .flat_map(|p| p.iter())
        .map(|c| {
            let n_mean_u2 = TABLE2_SAMPLES * (c[5] * c[5] + c[6]);
            (n_mean_u2 - c[4]).abs() / c[4]
        })
        .fold(0.0, f64::max);
    out.claims.push(Claim {
        source: "Sec. IV-C, Table II".into(),
        statement: "the row \"∫₀ᵀ u² dτ\" is Σ u_k² over N = 2000 logged samples, N·(mean u² + var u)".into(),
        paper: "469, 515, 765, 850, 666, 665, 914, 933".into(),
        ours: format!(
            "2000·(mean² + var) from Table II's own mean and variance rows matches all eight within {:.2} %; with 1 ms samples ∫u² dt would be 1000× smaller per second logged. Our ∫u² rows are 2000·mean(u²) over the window",
            100.0 * worst
        ),
        criterion: "all eight within 0.5 %".into(),
        verdict: Verdict::from(worst <= 0.005),
    });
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
        for (i, qname) in QUANTIFIERS.iter().enumerate() {
            let ratio = ours[0][i] / ours[1][i];
            let paper_ratio = paper[0][i] / paper[1][i];
            let error_row = i < 3;
            let (criterion, ok) = if error_row && p == 0 {
                (
                    "comparable: AEC/PI between 0.5 and 2".to_owned(),
                    (0.5..=2.0).contains(&ratio),
                )
            } else if error_row {
                ("AEC below PI".to_owned(), ratio < 1.0)
            } else if i == 6 {
                (
                    "similar effort: AEC/PI within ±15 %".to_owned(),
                    (ratio - 1.0).abs() <= 0.15,
                )
            } else {
                (
                    "similar effort: AEC/PI within ±10 %".to_owned(),
                    (ratio - 1.0).abs() <= 0.10,
                )
            };
            let mut ours_text = format!(
                "AEC {}, PI {} (AEC/PI {ratio:.3})",
                fmt_q(ours[0][i]),
                fmt_q(ours[1][i])
            );
            if error_row {
                let _ = write!(
                    ours_text,
                    "; from the measured velocity AEC {}, PI {}",
                    fmt_q(measured[0][i]),
                    fmt_q(measured[1][i])
                );
            }
            if i == 4 {
                let _ = write!(
                    ours_text,
                    "; ∫u² dt over the {:.1} s window: AEC {:.3}, PI {:.3}",
                    b - a,
                    qa.integral_u_squared,
                    qp.integral_u_squared
                );
            }
            out.claims.push(Claim {
                source: format!("Table II, {}", PROFILES[p]),
                statement: (*qname).to_owned(),
                paper: format!(
                    "AEC {}, PI {} (AEC/PI {paper_ratio:.3})",
                    fmt_q(paper[0][i]),
                    fmt_q(paper[1][i])
                ),
                ours: ours_text,
                criterion,
                verdict: Verdict::from(ok),
            });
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
            "| quantifier | paper AEC | paper PI | ours AEC | ours PI | ours AEC, e_m | ours PI, e_m | ours pi_no_ff |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
        for (i, qname) in QUANTIFIERS.iter().enumerate() {
            let m = |c: usize| {
                if i < 3 {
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
            let rig = rig(&res.scenario)?;
            let f40 = rig.friction.steady_state_force(40.0);
            out.notes.push(format!(
                "Mean command at 40 rad/s: Table II prints 0.6168 (AEC) and 0.6499 (PI), well below Table I's F_C + σ2·40 = {f40:.3} N m, which our feedforward and plant share (ours: AEC {:.4}, PI {:.4}). The rig's viscous friction at 40 rad/s was then about (0.6168 − 0.38)/40 = 0.0059 N m s/rad, not 0.011; and a feedforward with Table I's σ2 would have left a 0.2 N m bias that the AEC's proportional part cannot supply with Table II's mean |e| = 0.04 (k_v·0.04 = 0.0035 N m). So the experiments' friction compensation was not Table I's model as printed. The `aec_inexact_ff` run of `{NO_FF}` shows what such a bias does to the AEC.",
                qa.mean_u, qp.mean_u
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
                        "Which PI: the comparison uses the PI *with* the friction feedforward, eq. (42) with H(s) = k_P + k_I/s and s = 0, so that AEC and PI differ only in H(s) and ẑ1, which is what eq. (45) and Fig. 7 compare. Without it (`pi_no_ff`) the integrator absorbs the friction: at 40 rad/s its mean |e| over the window is {} (with: {}), but it starts with a {:.2} rad/s transient (with: {:.2}) while the integrator builds up 0.82 N m.",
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
            "Table II laid out in full beside the paper's, with the measured-velocity errors and the PI without feedforward: [{}]({}).",
            rel_md.display(),
            rel_md.display()
        )),
        Err(e) => out.notes.push(format!("the Table II file could not be written: {e}")),
    }
    out.notes.push(
        "Table II in simulation: the AEC is far better than the PI at every profile, v_d1 included, \
         by more than the paper found. On the modelled rig the disturbance is exactly of the AEC's \
         model (one harmonic whose amplitude follows the friction level) and the friction \
         feedforward is exact, so the AEC's residual error is set by the encoder's quantisation; the \
         real rig's residual (Table II: AEC mean |e| 0.04–0.10 rad/s) came from what the model \
         does not have. The PI's errors are of the paper's size (its disturbance rejection is \
         linear and set by |T_PI|): with ε chosen from Table II's var u they come out within a \
         factor 2 of the paper's."
            .into(),
    );
    Ok(())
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
    let series = |label: &str, tr: &TimeResponse, col: &str| -> Measured<Series> {
        let x = column(tr, col)?;
        let (t, y): (Vec<f64>, Vec<f64>) = tr
            .t()
            .iter()
            .zip(x)
            .filter(|(t, _)| **t >= from)
            .map(|(t, v)| (*t, *v))
            .unzip();
        Ok(Series {
            label: label.into(),
            x: t,
            y,
        })
    };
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
    out.figure(results, "aec-rig-fig8.png", "Fig. 8: AEC and PI on the rig at v_d = 40 rad/s", "Fig. 8 reproduced (Table II, v_d2 = 40 rad/s, the last 10 s): errors and commands of the AEC and the PI; the AEC's error alone, from the true and from the measured velocity", &panels, 2);
    Ok(())
}

/// The Table II v_d4 runs (30–50 rad/s, the stiffest) again with Dormand–Prince at a
/// tight tolerance, an independent method: the largest velocity difference.
fn integration_check(results: &Results, out: &mut Out) -> Measured<()> {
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
    out.claims.push(Claim {
        source: "implementation check".into(),
        statement: "the stiff rig (LuGre bristles relaxing at up to 34 000 1/s) is integrated accurately".into(),
        paper: "—".into(),
        ours: format!(
            "`{}` (AEC and PI, 40 s at 30–50 rad/s): {was:?} against Dormand–Prince at rtol 1e-12, largest velocity difference {worst:.1e} rad/s (the encoder's resolution per sample is 0.052 rad/s)",
            TABLE2[3]
        ),
        criterion: "below 1e-6 rad/s".into(),
        verdict: Verdict::from(worst < 1e-6),
    });
    Ok(())
}

fn no_feedforward(results: &Results, out: &mut Out) -> Measured<()> {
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
    out.claims.push(Claim {
        source: "Sec. V, last paragraph".into(),
        statement: "without friction compensation the estimate θ̂ oscillates strongly".into(),
        paper: "\"a high-oscillatory behavior on the estimate θ̂\" (drift, bursting)".into(),
        ours: format!(
            "θ̂ over [{p0}, {p1}] s (predictor, 30 rad/s): with F̂ {:.4} ± {:.4}; without F̂ between {:.1} and {:.1} (std {:.2}, {ratio:.0}×); with F̂'s σ2 = 0.0059 (a 0.15 N m bias) between {:.2} and {:.2} (std {:.3}, {ratio_inexact:.0}×)",
            th_with.mean,
            th_with.std,
            th_none.min,
            th_none.max,
            th_none.std,
            th_inexact.min,
            th_inexact.max,
            th_inexact.std
        ),
        criterion: "the std of θ̂ without (and with the inexact) feedforward at least 10× the one with it".into(),
        verdict: Verdict::from(ratio >= 10.0 && ratio_inexact >= 10.0),
    });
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
    let ok = none.result.stop.is_none() && e_none <= 2.0 * e_with.max(0.01);
    out.claims.push(Claim {
        source: "Sec. V, last paragraph".into(),
        statement: "this does not change much the time profile of ẑ1".into(),
        paper: "\"this does not change much the time-profile of z1\"".into(),
        ours: format!(
            "RMS(ẑ1 − d) over [{p0}, {p1}] s: with F̂ {e_with:.4} N m, without {e_none:.3} N m, inexact {e_inexact:.3} N m (Λ = {:.3} N m). Switched to compensation at t = 10 s: with F̂ {}, without {}, inexact {}",
            rig(s)?.amplitude(30.0),
            stop(run(res, "aec")?),
            stop(none),
            stop(inexact)
        ),
        criterion: "without F̂ the run completes and RMS(ẑ1 − d) is at most twice the one with F̂ (or 0.02 N m)".into(),
        verdict: Verdict::from(ok),
    });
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
    out.figure(results, "aec-rig-no-ff-theta.png", "θ̂ of the AEC at 30 rad/s (predictor mode)", &format!("Sec. V: θ̂ in predictor mode (before compensation starts at {p1} s) with, without, and with an inexact friction feedforward; note the scales"), &panels, 3);
    out.notes.push(
        "Without friction compensation the observer sees the friction's mean (0.71 N m at 30 rad/s) as \
         part of the disturbance; the internal model (6)–(7) has no constant mode except at θ̂ = 0, so \
         θ̂ and ẑ2 drift, and once compensation is on the loop diverges. An integrator (a constant \
         state) in the internal model, or a projection of θ̂, would make the AEC robust to a residual \
         bias; neither is in the paper and neither is implemented."
            .into(),
    );
    Ok(())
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

fn reversals(results: &Results, out: &mut Out) -> Measured<()> {
    let res = scenario(results, REVERSAL)?;
    let s = &res.scenario;
    let rig = rig(s)?;
    let w2 = rig.frequency().powi(2);
    let (l0, l1) = window(s, "late")?;
    let limit = 1.0;
    let pi = completed(res, "pi")?;
    let q_pi = quantifiers(pi, l0, l1);
    let describe = |name: &str| -> Measured<(String, bool, f64)> {
        let r = run(res, name)?;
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
                "`{name}`: θ̂ bursts (|θ̂| > {limit} at t = {:.1} s), the run diverges at t = {:.1} s",
                b.unwrap_or(stop.t),
                stop.t
            ),
            (None, Some(b)) => format!(
                "`{name}`: θ̂ bursts (|θ̂| > {limit} at t = {b:.1} s); mean |e| over [{l0}, {l1}] s = {late:.3}"
            ),
            (None, None) => format!(
                "`{name}`: no burst; mean |e| over [{l0}, {l1}] s = {late:.4}, mean θ̂ = {th_end:.4}"
            ),
        };
        Ok((text, burst.is_some() || r.result.stop.is_some(), late))
    };
    let (plain, plain_burst, plain_late) = describe("aec")?;
    let (freeze, freeze_burst, _) = describe("aec_freeze")?;
    let (flip, flip_burst, flip_late) = describe("aec_flip")?;
    let (both, both_burst, _) = describe("aec_flip_freeze")?;
    let fig5_theta = scenario(results, FIG5)
        .and_then(|r| completed(r, "aec").map(|t| (r, t)))
        .and_then(|(r, t)| {
            let (a, b) = window(&r.scenario, "after")?;
            stats(t, "theta_hat", a, b)
        })
        .map(|s| s.mean)
        .unwrap_or(f64::NAN);
    out.claims.push(Claim {
        source: "Sec. IV-A (end)".into(),
        statement: "the velocity zero crossings are the conceptual problem: Λ follows sign(v) (41), which the internal model does not".into(),
        paper: "\"the only conceptual problem lies on the velocity zero crossings\"; evaluated by experiments (not shown)".into(),
        ours: format!(
            "v_d = 20 cos(πt/2) on the rig, the AEC as printed: {plain}. The PI: mean |e| = {:.3}",
            q_pi.mean_abs_error
        ),
        criterion: "the printed AEC bursts or is worse than the PI over the last 20 s".into(),
        verdict: Verdict::from(plain_burst || plain_late > q_pi.mean_abs_error),
    });
    let th_flip = stats(&run(res, "aec_flip")?.result.trace, "theta_hat", l0, l1)?;
    let rel = (th_flip.mean - w2).abs() / w2;
    out.claims.push(Claim {
        source: "our remedy (`flip_on_reversal`)".into(),
        statement: "changing the sign of ẑ1 and ẑ2 when the velocity crosses ±1 rad/s (as z1, z2 do by (41)) removes the problem".into(),
        paper: "— (the paper proposes no remedy)".into(),
        ours: format!(
            "{flip}; {both}; θ̂ = {:.4} ± {:.4} vs ω² = {w2:.4} (Fig. 5: {fig5_theta:.4})",
            th_flip.mean, th_flip.std
        ),
        criterion: "no burst, mean |e| over the last 20 s below the PI's, mean θ̂ within 15 % of ω²".into(),
        verdict: Verdict::from(
            !flip_burst && !both_burst && flip_late < q_pi.mean_abs_error && rel <= 0.15,
        ),
    });
    out.claims.push(Claim {
        source: "our remedy (`freeze_adaptation`)".into(),
        statement: "freezing the adaptation alone (θ̂ held while |v| < 1 rad/s) is not a remedy".into(),
        paper: "—".into(),
        ours: format!("{freeze}: θ̂ is spoiled after the reversal, while ẑ1 re-learns at speed, not inside the band"),
        criterion: "the frozen AEC without flipping still bursts".into(),
        verdict: Verdict::from(freeze_burst),
    });
    // Figure: θ̂ of each AEC, and the errors of the flipping AEC and the PI.
    let series = |name: &str, col: &str, from: f64, clip: f64| -> Measured<Series> {
        let tr = &run(res, name)?.result.trace;
        let x = column(tr, col)?;
        let (t, y): (Vec<f64>, Vec<f64>) = tr
            .t()
            .iter()
            .zip(x)
            .filter(|(t, _)| **t >= from)
            .map(|(t, v)| (*t, v.clamp(-clip, clip)))
            .unzip();
        Ok(Series {
            label: name.into(),
            x: t,
            y,
        })
    };
    let omega = Series {
        label: "ω²".into(),
        x: vec![0.0, s.simulation.duration],
        y: vec![w2, w2],
    };
    let panels = vec![
        PanelPlot {
            title: "θ̂ without flipping (clipped to ±2)".into(),
            x_label: "t [s]".into(),
            y_label: "θ̂ [-]".into(),
            series: vec![
                series("aec", "theta_hat", 0.0, 2.0)?,
                series("aec_freeze", "theta_hat", 0.0, 2.0)?,
            ],
            log_x: false,
            log_y: false,
        },
        PanelPlot {
            title: "θ̂ with flipping at reversals".into(),
            x_label: "t [s]".into(),
            y_label: "θ̂ [-]".into(),
            series: vec![
                series("aec_flip", "theta_hat", 0.0, 2.0)?,
                series("aec_flip_freeze", "theta_hat", 0.0, 2.0)?,
                omega,
            ],
            log_x: false,
            log_y: false,
        },
        PanelPlot {
            title: "Tracking error, the AEC as printed (clipped to ±5)".into(),
            x_label: "t [s]".into(),
            y_label: "error [rad/s]".into(),
            series: vec![series("aec", "error", 0.0, 5.0)?],
            log_x: false,
            log_y: false,
        },
        PanelPlot {
            title: "Tracking error over the last 8 s: AEC with flipping vs PI".into(),
            x_label: "t [s]".into(),
            y_label: "error [rad/s]".into(),
            series: vec![
                series("pi", "error", l1 - 8.0, 5.0)?,
                series("aec_flip", "error", l1 - 8.0, 5.0)?,
            ],
            log_x: false,
            log_y: false,
        },
    ];
    out.figure(results, "aec-rig-reversal.png", "Velocity reversals on the rig: v_d = 20 cos(πt/2)", "Reversals: θ̂ drifts and bursts unless ẑ1, ẑ2 follow the sign of v; errors of the AEC as printed, and of the flipping AEC against the PI", &panels, 2);
    Ok(())
}
