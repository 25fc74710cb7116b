//! Canudas de Wit & Praly (2000), Section III: the simulation of Fig. 2.

use crate::claim::{ClaimSpec, Criterion, Measurement, Observation};
use crate::{Figure, Measured, Results, Section, completed_run, draw_figure, figure_path};
use eccentric_sim::aec_theory::{ContinuousAec, idx, lyapunov_worst_increase_visiting};
use eccentric_sim::disturbance::Disturbance;
use eccentric_sim::metrics::{rms, value_at};
use eccentric_sim::plot::{PanelPlot, Series};
use eccentric_sim::scenario::{ControllerKind, PlantSpec, Scenario};
use eccentric_sim::trace::TimeResponse;

const SCENARIO: &str = "aec-simulation";
/// The scenarios this section reads.
pub(super) const SCENARIOS: &[&str] = &[SCENARIO];
const CONTROLLER: &str = "aec";
const PAPER: &str = "C. Canudas de Wit and L. Praly, “Adaptive eccentricity compensation”, IEEE Trans. Control Systems Technology 8(5), 2000";

/// The continuous-time loop of the scenario, for the theory checks.
fn continuous_model(s: &Scenario) -> Measured<ContinuousAec> {
    let PlantSpec::Rigid(p) = &s.plant else {
        return Err("the theory applies to the rigid plant".into());
    };
    let Disturbance::Position(series) = &p.disturbance else {
        return Err("the scenario has no position-dependent disturbance".into());
    };
    let [h] = series.harmonics.as_slice() else {
        return Err("the theory applies to a single harmonic".into());
    };
    let c = s
        .controller(CONTROLLER)
        .ok_or_else(|| format!("no controller `{CONTROLLER}`"))?;
    let ControllerKind::Aec {
        config,
        compensate_after,
        ..
    } = &c.kind
    else {
        return Err(format!("controller `{CONTROLLER}` is not an AEC"));
    };
    let k = config.params();
    Ok(ContinuousAec {
        inertia: p.inertia,
        amplitude: h.amplitude,
        frequency: series.frequency * f64::from(h.order),
        phase: h.phase,
        kv: k.kv,
        k0: k.k0,
        k1: k.k1,
        gamma: k.gamma,
        compensate_after: *compensate_after,
        reference: s.reference.clone(),
    })
}

pub(super) fn section(results: &Results) -> Section {
    let mut figures = Vec::new();
    // The static notes, one Markdown file each under `notes/aec_simulation/`.
    let mut notes: Vec<String> = [
        include_str!("../notes/aec_simulation/01-initial-conditions.md"),
        include_str!("../notes/aec_simulation/02-reference-reading.md"),
        include_str!("../notes/aec_simulation/03-observer-and-misprints.md"),
        include_str!("../notes/aec_simulation/04-sampling.md"),
    ]
    .iter()
    .map(|n| n.trim_end().to_owned())
    .collect();
    // The model is read from the scenario even if its run stopped, so that every claim's
    // text (some name the scenario's ω² and switch-on time) is the same measured or not.
    let model = results
        .get(SCENARIO)
        .ok_or_else(|| format!("scenario `{SCENARIO}` was not found under scenarios/"))
        .and_then(|res| continuous_model(&res.scenario));
    let specs = claims(model.as_ref().ok());
    let measured = completed_run(results, SCENARIO, CONTROLLER)
        .and_then(|(res, run)| Ok((res, run, model.clone()?)));
    let observations: [Measured<Measurement>; 6] = match measured {
        Err(why) => std::array::from_fn(|_| Err(why.clone())),
        Ok((res, run, model)) => {
            figures.push(Figure {
                caption: "Fig. 2 reproduced: velocity and reference, tracking error, disturbance and its estimate ẑ1, θ̂".into(),
                path: figure_path(res, &format!("{CONTROLLER}.png")),
            });
            let (observations, theory) = measure(&res.scenario, &run.result.trace, &model);
            match draw_figure(
                results,
                "aec-simulation-theory.png",
                "AEC, Section III: theory checks",
                "Theorem 1: V(t) non-increasing within each mode (it jumps when s switches on at 5 s); θ̂ of the sampled and the continuous loop",
                &theory,
                2,
            ) {
                Ok(f) => figures.push(f),
                Err(note) => notes.push(note),
            }
            observations.map(Ok)
        }
    };
    let claims = specs
        .iter()
        .zip(observations)
        .map(|(spec, m)| spec.judge(m))
        .collect();
    Section {
        title: "Adaptive eccentricity compensation — Section III, simulation (Fig. 2)".into(),
        paper: PAPER.into(),
        scenarios: vec![SCENARIO.into()],
        claims,
        figures,
        notes,
    }
}

/// The section's claims, declared once; `model` (the scenario's continuous loop) names
/// ω² and the switch-on time where it is known.
fn claims(model: Option<&ContinuousAec>) -> [ClaimSpec; 6] {
    let omega2 = model.map(|m| m.frequency * m.frequency);
    [
        ClaimSpec {
            source: "Sec. III, Fig. 2 (lower right)".into(),
            statement: "θ̂ converges to its true value ω²".into(),
            paper: omega2.map_or("θ̂ → ω²".into(), |w| {
                format!("θ̂ → ω² = {w:.4}").into()
            }),
            criterion: Criterion::WithinRelative {
                tolerance: 0.10,
                of: "ω²",
                when: "at the end of the run",
            },
        },
        ClaimSpec {
            source: "Sec. III, Fig. 2 (upper right)".into(),
            statement: model.map_or(
                "the tracking error falls once compensation starts".into(),
                |m| {
                    format!(
                        "the tracking error falls once compensation starts at t = {} s",
                        m.compensate_after
                    )
                    .into()
                },
            ),
            paper: "\"substantial improvements can be observed with eccentricity compensation\""
                .into(),
            criterion: Criterion::AtLeastRatio {
                ratio: 100.0,
                comparison: "smaller",
                when: "over the last second",
            },
        },
        ClaimSpec {
            source: "Sec. III, Fig. 2 (lower left)".into(),
            statement: "the eccentricity estimate ẑ1 converges fast to the true disturbance z1"
                .into(),
            paper: "\"a fast convergence of the eccentricity estimated to its true value\"".into(),
            criterion: Criterion::BelowFraction {
                fraction: 0.05,
                of: "Λ",
                when: "over the last second",
            },
        },
        ClaimSpec {
            source: "Sec. II, Theorem 1, eqs. (17)–(19)".into(),
            statement: "V = ½[J k1(ṽ² + s e²) + z̃1² + ω² z̃2² + γ⁻¹θ̃²] never increases".into(),
            paper: "dV/dt = −k0 k1 ṽ² − s k_v k1 e² ≤ 0".into(),
            criterion: Criterion::NoIncreaseBeyond {
                fraction: 1e-9,
                of: "V(0)",
                scope: "within a mode",
            },
        },
        ClaimSpec {
            source: "implementation check".into(),
            statement: "the sampled compensator (eqs. 26–30, no acceleration) converges to the \
                        continuous loop (eqs. 9–12 and 19, with the true acceleration) as the \
                        sample time shrinks"
                .into(),
            paper: "the two forms are equivalent (change of coordinates (25)); the paper \
                    simulates in continuous time"
                .into(),
            criterion: Criterion::RatiosWithin {
                low: 1.7,
                high: 2.3,
                count: SAMPLE_TIMES.len() - 1,
                rule: "first order: each halving of h halves the gap",
                remark: "the held command is a half-sample delay",
            },
        },
        ClaimSpec {
            source: "implementation check (issue 11)".into(),
            statement: "with the command led by half a sample (`command_lead = h/2`: the \
                        estimate and the feedforward centred on the held interval), the \
                        sampled loop's error at its samples is the continuous loop's at the \
                        same instants"
                .into(),
            paper: "the paper simulates in continuous time (no hold)".into(),
            criterion: Criterion::WithinRelative {
                tolerance: 0.10,
                of: "the continuous loop's RMS error",
                when: "over the last second",
            },
        },
    ]
}

/// The sample times the sampled loop is compared to the continuous one at (s): the paper
/// gives none, and this shows the scenario's 1 ms does not matter (see
/// `docs/errata.md#aec-5`).
const SAMPLE_TIMES: [f64; 3] = [1e-3, 5e-4, 2.5e-4];

/// Measures [`claims`] on the run's `trace`, in their order, and the theory figure's
/// panels.
fn measure(
    s: &Scenario,
    trace: &TimeResponse,
    model: &ContinuousAec,
) -> ([Measurement; 6], [PanelPlot; 2]) {
    let t_end = s.simulation.duration;
    let omega2 = model.frequency * model.frequency;
    let theta_end = value_at(trace, "theta_hat", t_end).unwrap_or(f64::NAN);
    let rel = (theta_end - omega2).abs() / omega2;
    let theta = Measurement {
        observation: Observation::Relative {
            value: theta_end,
            target: omega2,
        },
        ours: format!(
            "θ̂({t_end} s) = {theta_end:.4} ({:.1} % from ω²)",
            100.0 * rel
        ),
    };
    let c = model.compensate_after;
    let before = rms(trace, "error", (c - 1.0).max(0.0), c).unwrap_or(f64::NAN);
    let after = rms(trace, "error", t_end - 1.0, t_end).unwrap_or(f64::NAN);
    let ratio = before / after;
    let error = Measurement {
        observation: Observation::Value(ratio),
        ours: format!(
            "RMS e over [{:.0}, {c}] s = {before:.4} rad/s; over [{:.0}, {t_end}] s = {after:.2e} rad/s; {ratio:.0}× smaller",
            (c - 1.0).max(0.0),
            t_end - 1.0
        ),
    };
    let mismatch: Vec<f64> = trace
        .column("disturbance_estimate")
        .zip(trace.column("disturbance"))
        .map(|(a, b)| a.iter().zip(b).map(|(x, y)| x - y).collect())
        .unwrap_or_default();
    let t = trace.t();
    let late: Vec<f64> = t
        .iter()
        .zip(&mismatch)
        .filter(|(tt, _)| **tt >= t_end - 1.0)
        .map(|(_, m)| *m)
        .collect();
    let rms_mismatch = (late.iter().map(|m| m * m).sum::<f64>() / late.len().max(1) as f64).sqrt();
    let estimate = Measurement {
        observation: Observation::Relative {
            value: rms_mismatch,
            target: model.amplitude,
        },
        ours: format!(
            "RMS(ẑ1 − z1) over the last second = {rms_mismatch:.2e} N m = {:.2} % of Λ = {}",
            100.0 * rms_mismatch / model.amplitude,
            model.amplitude
        ),
    };
    // Theorem 1 along a finely integrated continuous trajectory, and the same pass's
    // θ̂ and V for the figure and the comparison with the sampled loop (the error
    // equations behind it: `docs/errata.md#aec-2`).
    let steps = (t_end * 20_000.0).round() as usize;
    let mut series_t = Vec::new();
    let mut series_theta = Vec::new();
    let mut series_v = Vec::new();
    let stride = 200;
    let mut k = 0usize;
    let mut theta_cont = f64::NAN;
    // The continuous loop's tracking error over the last second at the sample instants,
    // where the sampled loop's is measured.
    let (mut late_sum, mut late_n) = (0.0, 0usize);
    let h = s.simulation.sample_time;
    let (worst, v0, v_end) = lyapunov_worst_increase_visiting(model, t_end, steps, |tt, st, v| {
        if k.is_multiple_of(stride) {
            series_t.push(tt);
            series_theta.push(st[idx::THETA_HAT]);
            series_v.push(v);
        }
        theta_cont = st[idx::THETA_HAT];
        if tt >= t_end - 1.0 && ((tt / h).round() * h - tt).abs() < 1e-6 * h {
            let e = model.reference.at(tt).velocity - st[idx::V];
            late_sum += e * e;
            late_n += 1;
        }
        k += 1;
    });
    let continuous_rms = (late_sum / late_n.max(1) as f64).sqrt();
    let lyapunov = Measurement {
        observation: Observation::Value(worst),
        ours: format!(
            "continuous loop, RK4 at 50 µs: V(0) = {v0:.3e}, V({t_end} s) = {v_end:.3e}, largest step-to-step increase {:.1e} of V(0)",
            worst.max(0.0)
        ),
    };
    // The sampled loop against the continuous one, at each sample time.
    let gaps: Vec<(f64, f64)> = SAMPLE_TIMES
        .iter()
        .filter_map(|&h| {
            let tr = resampled_run(s, h)?;
            let th = tr.column("theta_hat")?;
            let tt = tr.t();
            let gap = series_t
                .iter()
                .zip(&series_theta)
                .filter_map(|(tc, vc)| {
                    let k = (tc / h).round() as usize;
                    (k < tt.len()).then(|| (th[k] - vc).abs())
                })
                .fold(0.0, f64::max);
            Some((h, gap))
        })
        .collect();
    let (text, ratios) = crate::refinement(&gaps);
    let order = Measurement {
        ours: format!(
            "max over the run of |θ̂_sampled − θ̂_continuous|: {text}; θ̂(10 s): sampled at 1 ms {theta_end:.5}, continuous {theta_cont:.5}"
        ),
        observation: Observation::Values(ratios),
    };
    let led = led_run(s)
        .and_then(|tr| rms(&tr, "error", t_end - 1.0, t_end))
        .unwrap_or(f64::NAN);
    let lead = Measurement {
        observation: Observation::Relative {
            value: led,
            target: continuous_rms,
        },
        ours: format!(
            "RMS e at the samples over [{:.0}, {t_end}] s: continuous loop {continuous_rms:.3e} rad/s; sampled at {} ms {after:.3e} ({:.2}×); with the lead {led:.3e} ({:.2}×)",
            t_end - 1.0,
            1e3 * s.simulation.sample_time,
            after / continuous_rms,
            led / continuous_rms
        ),
    };
    let sampled_theta = trace
        .column("theta_hat")
        .map(<[f64]>::to_vec)
        .unwrap_or_default();
    let panels = [
        PanelPlot {
            title: "Lyapunov function V along the continuous loop (log scale)".into(),
            x_label: "t [s]".into(),
            y_label: "V [-]".into(),
            series: vec![Series {
                label: "V(t)".into(),
                x: series_t.clone(),
                y: series_v,
            }],
            log_x: false,
            log_y: true,
        },
        PanelPlot {
            title: "θ̂: sampled compensator vs continuous loop".into(),
            x_label: "t [s]".into(),
            y_label: "θ̂ [-]".into(),
            series: vec![
                Series {
                    label: "sampled, 1 ms".into(),
                    x: t.to_vec(),
                    y: sampled_theta,
                },
                Series {
                    label: "continuous".into(),
                    x: series_t,
                    y: series_theta,
                },
                Series {
                    label: "ω²".into(),
                    x: vec![0.0, t_end],
                    y: vec![omega2, omega2],
                },
            ],
            log_x: false,
            log_y: false,
        },
    ];
    ([theta, error, estimate, lyapunov, order, lead], panels)
}

/// The scenario's AEC run again with its command led by half a sample.
fn led_run(s: &Scenario) -> Option<TimeResponse> {
    let lead = 0.5 * s.simulation.sample_time;
    rerun_aec(s, |config| config.with_command_lead(lead).ok())
}

/// The scenario's AEC run again with sample time `h` (the plant integrated as finely).
fn resampled_run(s: &Scenario, h: f64) -> Option<TimeResponse> {
    use eccentric::aec::{AecConfig, AecParams};
    let mut s = s.clone();
    let ratio = s.simulation.sample_time / h;
    s.simulation.sample_time = h;
    if let eccentric_sim::ode::Integrator::Rk4 { substeps } = &mut s.simulation.integrator {
        *substeps = ((f64::from(*substeps) * ratio).round() as u32).max(1);
    }
    rerun_aec(&s, |config| {
        AecConfig::new(AecParams {
            sample_time: h,
            ..*config.params()
        })
        .ok()
    })
}

/// The scenario's AEC run on `s` with its configuration replaced by `change`'s, the
/// initial state and switch-on kept; `None` if there is no AEC, `change` refuses, or the
/// run stops.
fn rerun_aec(
    s: &Scenario,
    change: impl FnOnce(eccentric::aec::AecConfig<f64>) -> Option<eccentric::aec::AecConfig<f64>>,
) -> Option<TimeResponse> {
    let c = s.controller(CONTROLLER)?.clone();
    let ControllerKind::Aec {
        config,
        initial,
        compensate_after,
    } = c.kind
    else {
        return None;
    };
    let spec = eccentric_sim::scenario::ControllerSpec {
        name: c.name,
        kind: ControllerKind::Aec {
            config: change(config)?,
            initial,
            compensate_after,
        },
    };
    let r = s.run_one(&spec);
    r.stop.is_none().then_some(r.trace)
}
