//! The AFC of Guo & Bodson in the sampled-data loop, on the paper's scenarios: reduced
//! versions of the claims `eccentric reproduce` reports.

use eccentric_design::afc::{AfcForm, AfcSpec, Discretization};
use eccentric_sim::afc_theory::ContinuousAfc;
use eccentric_sim::controller::build_afc;
use eccentric_sim::metrics::rms;
use eccentric_sim::ode::Integrator;
use eccentric_sim::scenario::{ControllerKind, PlantSpec, Scenario};
use eccentric_sim::simulate::{Simulated, Simulation, simulate};
use std::path::Path;

fn scenario(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/{name}.toml"));
    Scenario::from_file(&path).unwrap()
}

fn spec(s: &Scenario, name: &str) -> AfcSpec {
    match &s.controller(name).unwrap().kind {
        ControllerKind::Afc { spec, .. } => spec.clone(),
        _ => panic!("not an AFC"),
    }
}

fn run_spec(s: &Scenario, spec: &AfcSpec, sim: &Simulation) -> Simulated {
    let mut c = build_afc(spec).unwrap();
    simulate(s.plant.plant(), &s.reference, s.sensor, &mut c, sim)
}

fn with_duration(s: &Scenario, duration: f64) -> Simulation {
    Simulation {
        duration,
        ..s.simulation
    }
}

fn late(r: &Simulated, a: f64, b: f64) -> f64 {
    rms(&r.trace, "y", a, b).unwrap()
}

fn continuous(s: &Scenario, spec: &AfcSpec) -> ContinuousAfc {
    let PlantSpec::Lti { plant, .. } = &s.plant else {
        panic!()
    };
    ContinuousAfc::new(
        plant.system(),
        plant.disturbance(),
        &spec.plant_estimate,
        None,
        spec.gain,
        spec.algorithm,
    )
    .unwrap()
}

/// Fig. 11 on the first 12 s: the gradient diverges, the augmented error leaves less
/// than 1 % of the open-loop output over [8, 12] s and its θ reaches θ*.
#[test]
fn fig11_gradient_diverges_augmented_error_cancels() {
    let s = scenario("afc-fig11");
    let sim = with_duration(&s, 12.0);
    let open = {
        let mut c = s.controller("open_loop").unwrap().kind.build();
        simulate(s.plant.plant(), &s.reference, s.sensor, c.as_mut(), &sim)
    };
    let ol = late(&open, 8.0, 12.0);
    assert!(ol > 1.0, "open loop RMS {ol}");
    let ae = run_spec(&s, &spec(&s, "augmented_error"), &sim);
    assert!(ae.stop.is_none());
    let ratio = late(&ae, 8.0, 12.0) / ol;
    assert!(
        ratio < 0.01,
        "augmented error leaves {ratio} of the open loop"
    );
    let ts = continuous(&s, &spec(&s, "augmented_error"))
        .nominal_parameters()
        .unwrap();
    let th = (
        *ae.trace.column("theta_c").unwrap().last().unwrap(),
        *ae.trace.column("theta_s").unwrap().last().unwrap(),
    );
    assert!(
        (th.0 - ts[0]).hypot(th.1 - ts[1]) < 1e-3,
        "θ = {th:?}, θ* = {ts:?}"
    );
    let gr = run_spec(&s, &spec(&s, "gradient"), &sim);
    let stop = gr.stop.expect("the gradient law must diverge");
    assert!(stop.t < 8.0, "diverged only at {}", stop.t);
}

/// Theorem 1: the LTV form, run as its own closed loop, gives the same command.
#[test]
fn ltv_form_gives_the_same_command_in_closed_loop() {
    let s = scenario("afc-fig11");
    let sim = with_duration(&s, 6.0);
    let a = spec(&s, "augmented_error");
    let mut b = a.clone();
    b.form = AfcForm::Ltv;
    let (ra, rb) = (run_spec(&s, &a, &sim), run_spec(&s, &b, &sim));
    let (ua, ub) = (ra.trace.column("u").unwrap(), rb.trace.column("u").unwrap());
    let umax = ua.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let gap = ua
        .iter()
        .zip(ub)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert_eq!(ua.len(), ub.len());
    assert!(gap < 1e-10 * umax, "max |Δu| = {gap:e}");
}

/// The sampled loop converges to the continuous-time loop at first order in h.
#[test]
fn sampled_loop_converges_to_the_continuous_loop() {
    let s = scenario("afc-fig11");
    let base = spec(&s, "augmented_error");
    let horizon = 1.5;
    let m = continuous(&s, &base);
    let mut x = m.initial_state([0.0, 0.0]);
    let step: f64 = 2.5e-5;
    let stride = (5e-3 / step).round() as usize;
    let (mut ct, mut cth) = (Vec::new(), Vec::new());
    let mut k = 0;
    m.integrate(
        &mut x,
        0.0,
        horizon,
        (horizon / step) as usize,
        1e9,
        |t, x| {
            if k % stride == 0 {
                let l = m.layout();
                ct.push(t);
                cth.push([x[l.theta()], x[l.theta() + 1]]);
            }
            k += 1;
        },
    );
    let gaps: Vec<f64> = [2e-3, 1e-3, 5e-4]
        .iter()
        .map(|&h| {
            let mut sp = base.clone();
            sp.sample_time = h;
            sp.command_lead = h / 2.0;
            let sim = Simulation {
                duration: horizon,
                sample_time: h,
                integrator: Integrator::Rk4 {
                    substeps: ((h / 1e-4).round() as u32).max(1),
                },
                divergence_threshold: 1e9,
            };
            let r = run_spec(&s, &sp, &sim);
            let (a, b) = (
                r.trace.column("theta_c").unwrap(),
                r.trace.column("theta_s").unwrap(),
            );
            ct.iter()
                .zip(&cth)
                .map(|(t, th)| {
                    let k = (t / h).round() as usize;
                    (a[k] - th[0]).hypot(b[k] - th[1])
                })
                .fold(0.0, f64::max)
        })
        .collect();
    for w in gaps.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (1.6..2.6).contains(&ratio),
            "halving h: ratio {ratio} ({gaps:?})"
        );
    }
}

/// What is left at h = 1 ms is the hold's feedthrough, |D| |θ*| ω_d h/2; the naive
/// sampling (ZOH regressor model, no lead) leaves more than twice as much.
#[test]
fn the_residual_is_the_hold_and_the_naive_sampling_is_worse() {
    let s = scenario("afc-fig11");
    let sim = s.simulation;
    let base = spec(&s, "augmented_error");
    let good = late(&run_spec(&s, &base, &sim), 20.0, 30.0);
    let mut naive = base.clone();
    naive.regressor_discretization = Discretization::Zoh;
    naive.command_lead = 0.0;
    let bad = late(&run_spec(&s, &naive, &sim), 20.0, 30.0);
    // The hold's share: ω_d(t) = 18 − 15 cos(2πt/5), |θ*| = 1, |D| = 1, over [20, 30] s.
    let n = 10_000;
    let floor = ((0..n)
        .map(|k| {
            let t = 20.0 + 10.0 * k as f64 / n as f64;
            let w = 18.0 - 15.0 * (std::f64::consts::TAU * t / 5.0).cos();
            (w * 0.5e-3).powi(2) / 2.0
        })
        .sum::<f64>()
        / n as f64)
        .sqrt();
    assert!(
        (good / floor - 1.0).abs() < 0.25,
        "residual {good:e}, hold {floor:e}"
    );
    assert!(bad > 2.0 * good, "naive {bad:e} vs {good:e}");
}

/// Fig. 12 on 15 s: σ = 1000 and 100 stay below 5 % of the open loop, σ = 10 diverges.
#[test]
fn fig12_robustness_and_breakdown() {
    let s = scenario("afc-fig12");
    let sim = with_duration(&s, 15.0);
    let f11 = scenario("afc-fig11");
    let open = {
        let mut c = f11.controller("open_loop").unwrap().kind.build();
        simulate(
            f11.plant.plant(),
            &f11.reference,
            f11.sensor,
            c.as_mut(),
            &sim,
        )
    };
    let ol = late(&open, 10.0, 15.0);
    for name in ["sigma_1000", "sigma_100"] {
        let r = run_spec(&s, &spec(&s, name), &sim);
        assert!(r.stop.is_none(), "{name} stopped");
        let ratio = late(&r, 10.0, 15.0) / ol;
        assert!(ratio < 0.05, "{name}: {ratio}");
    }
    let r = run_spec(&s, &spec(&s, "sigma_10"), &sim);
    assert!(r.stop.is_some(), "σ = 10 should diverge");
}

/// Fig. 14 on 12 s: control on the first mass through the approximate inverse.
#[test]
fn fig14_control_on_the_first_mass() {
    let s = scenario("afc-fig14");
    let runs = Scenario {
        simulation: with_duration(&s, 12.0),
        ..s.clone()
    }
    .run();
    let get = |n: &str| &runs.iter().find(|r| r.controller == n).unwrap().result;
    let ratio = late(get("augmented_error"), 8.0, 12.0) / late(get("open_loop"), 8.0, 12.0);
    assert!(ratio < 0.05, "{ratio}");
    let header: Vec<&str> = get("augmented_error")
        .trace
        .specs()
        .iter()
        .map(|c| &*c.name)
        .collect();
    assert_eq!(
        &header[..6],
        ["t", "y", "u", "disturbance", "theta_c", "theta_s"]
    );
    assert!(header.contains(&"u_bar"));
}

/// The shipped AFC scenarios integrate their LTI plant exactly (issue 9): the matrix
/// exponential for the state, three-point Gauss–Legendre quadrature for the disturbance
/// (`ode::LinearExact`, three evaluations a sample). Over Fig. 11's first 5 s, the
/// augmented-error loop's output, command and θ at every sample are closer to a tight
/// reference than the Dormand–Prince at rtol 1e-13, atol 1e-16 that the scenarios had
/// (and than the RK4 with 10 substeps before it): RK4 with 100 substeps a millisecond
/// (truncation error 10⁴ times below 10 substeps'), which shares nothing with either.
/// The shipped step and the Dormand–Prince it replaced also agree with a second
/// reference, Dormand–Prince at rtol 3e-14, atol 1e-17, to below 1e-13 (the shipped
/// step within 4e-14); that one cannot order them: it is the replaced run's method,
/// whose error pattern the two Dormand–Prince runs share at its tolerance (on `y`,
/// 3.5e-14 against 2.8e-14 since the sweep's phase is on `trig::sin_cos`: the floor).
#[test]
fn the_shipped_integrator_is_more_accurate_than_the_dormand_prince_it_replaced() {
    let mut s = scenario("afc-fig11");
    assert_eq!(
        s.simulation.integrator,
        Integrator::LinearExact { substeps: 1 }
    );
    s.simulation.duration = 5.0;
    let c = s
        .controllers
        .iter()
        .find(|c| c.name == "augmented_error")
        .unwrap()
        .clone();
    let run = |integrator: Integrator| {
        let mut s = s.clone();
        s.simulation.integrator = integrator;
        let r = s.run_one(&c);
        assert!(r.stop.is_none());
        r
    };
    let dopri5 = |rtol: f64, atol: f64| Integrator::DormandPrince {
        rtol,
        atol,
        max_step: 1e-3,
    };
    let shipped = run(s.simulation.integrator);
    let replaced = run(dopri5(1e-13, 1e-16));
    let rk4 = run(Integrator::Rk4 { substeps: 10 });
    let references = [
        run(Integrator::Rk4 { substeps: 100 }),
        run(dopri5(3e-14, 1e-17)),
    ];
    let worst = |r: &Simulated, reference: &Simulated, column: &str| -> f64 {
        let (a, b) = (
            r.trace.column(column).unwrap(),
            reference.trace.column(column).unwrap(),
        );
        assert_eq!(a.len(), b.len());
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    for (k, reference) in references.iter().enumerate() {
        for column in ["y", "u", "theta_c", "theta_s"] {
            let new = worst(&shipped, reference, column);
            let (old, older) = (
                worst(&replaced, reference, column),
                worst(&rk4, reference, column),
            );
            eprintln!("{column}: exact {new:.3e}, dopri5 {old:.3e}, rk4 {older:.3e}");
            if k == 0 {
                assert!(
                    new < old && old < older,
                    "{column}: {new:e}, {old:e}, {older:e}"
                );
                assert!(new < 1e-13, "{column}: {new:e}");
            } else {
                assert!(new < 4e-14 && old < 1e-13, "{column}: {new:e}, {old:e}");
            }
        }
    }
}
