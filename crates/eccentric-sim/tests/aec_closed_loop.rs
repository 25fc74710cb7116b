//! The AEC in closed loop: the paper's result, its generality, and its two
//! implementations checked against each other.

use eccentric::aec::{AecConfig, AecParams, ObserverInput, ObserverStates};
use eccentric_sim::aec_theory::{ContinuousAec, idx};
use eccentric_sim::metrics::{rms, value_at};
use eccentric_sim::ode::Rk4;
use eccentric_sim::scenario::Scenario;
use std::path::{Path, PathBuf};

fn repo_scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name)
}

fn paper_model() -> ContinuousAec {
    ContinuousAec::paper_simulation()
}

/// Section III with the paper's values: θ̂(10 s) within 10 % of 0.04, and the RMS error
/// over the last second at least 100× below the last second before compensation.
#[test]
fn paper_simulation_meets_its_claims() {
    let s = Scenario::from_file(&repo_scenario("aec-simulation.toml")).unwrap();
    let runs = s.run();
    let trace = &runs[0].result.trace;
    assert!(runs[0].result.stop.is_none());
    let theta = value_at(trace, "theta_hat", 10.0).unwrap();
    assert!((theta - 0.04).abs() <= 0.004, "θ̂(10) = {theta}");
    let before = rms(trace, "error", 4.0, 5.0).unwrap();
    let after = rms(trace, "error", 9.0, 10.0).unwrap();
    assert!(before / after >= 100.0, "before {before}, after {after}");
}

/// The sampled-data loop converges to the continuous loop at first order in h.
#[test]
fn sampled_loop_converges_to_the_continuous_loop() {
    let model = paper_model();
    let steps = 200_000;
    let mut q = model.initial_state(0.0, 0.0, 0.0);
    let mut cont = Vec::with_capacity(steps + 1);
    model.integrate(&mut q, 0.0, 6.0, steps, |_, st| {
        cont.push((st[idx::V], st[idx::THETA_HAT]))
    });
    let text = std::fs::read_to_string(repo_scenario("aec-simulation.toml")).unwrap();
    let gap = |h: f64| {
        let body = &text[..text.find("[metrics]").unwrap()];
        let t = body
            .replace("duration = 10.0", "duration = 6.0")
            .replace("sample_time = 0.001", &format!("sample_time = {h}"));
        let s = Scenario::from_toml(&t, Path::new("h.toml")).unwrap();
        let r = s.run_one(&s.controllers[0]);
        let th = r.trace.column("theta_hat").unwrap();
        let v = r.trace.column("velocity").unwrap();
        let mut worst: f64 = 0.0;
        for (k, tk) in r.trace.t().iter().enumerate() {
            let i = (tk / 6.0 * steps as f64).round() as usize;
            worst = worst.max((th[k] - cont[i].1).abs() / 0.04 + (v[k] - cont[i].0).abs() / 20.0);
        }
        worst
    };
    let gaps: Vec<f64> = [2e-3, 1e-3, 5e-4].map(gap).to_vec();
    for w in gaps.windows(2) {
        let ratio = w[0] / w[1];
        assert!((1.8..2.2).contains(&ratio), "ratio {ratio}: {gaps:?}");
    }
    assert!(gaps[2] < 0.02, "{gaps:?}");
}

/// The implementable form (26)–(30), in (v̂, ẑ1, ẑ2, φ̂) without acceleration, and the
/// analysis form (9)–(12) with (19), using the true acceleration, are the same system:
/// integrated side by side in continuous time they give the same θ̂.
#[test]
fn phi_coordinates_are_equivalent_to_the_acceleration_law() {
    let model = paper_model();
    let core = AecConfig::new(AecParams {
        inertia: model.inertia,
        kv: model.kv,
        k0: model.k0,
        k1: model.k1,
        gamma: model.gamma,
        sample_time: 1e-3,
        substeps: 1,
    })
    .unwrap();
    // Joint state: plant [x, v] and the core's observer [v̂, ẑ1, ẑ2, φ̂].
    let rhs = |t: f64, q: &[f64], dq: &mut [f64]| {
        let r = model.reference.at(t);
        let s = model.s(t);
        let (x, v) = (q[0], q[1]);
        let u = model.inertia * r.acceleration - model.kv * (v - r.velocity) - s * q[3];
        let d = core.derivatives(
            &ObserverStates {
                v_hat: q[2],
                z1_hat: q[3],
                z2_hat: q[4],
                phi_hat: q[5],
            },
            &ObserverInput {
                velocity: v,
                command: u,
                reference: r.velocity,
                s,
            },
        );
        dq[0] = v;
        dq[1] = (u + model.z(x).0) / model.inertia;
        dq[2] = d.v_hat;
        dq[3] = d.z1_hat;
        dq[4] = d.z2_hat;
        dq[5] = d.phi_hat;
    };
    let (t_end, steps) = (8.0, 160_000u32);
    let mut a = model.initial_state(0.02, 0.01, -0.05);
    let v0 = a[idx::V];
    let mut b = [a[0], a[1], a[2], a[3], a[4], core.theta_hat(0.0, 0.0, 0.0)];
    b[5] = 0.02 - model.inertia * model.gamma / 2.0 * v0 * v0 * -0.05;
    let mut rk = Rk4::new(6);
    let mut fa = |t: f64, q: &[f64], dq: &mut [f64]| model.derivatives(t, q, dq);
    let mut fb = rhs;
    let h = t_end / f64::from(steps);
    let mut worst: f64 = 0.0;
    for k in 0..steps {
        let t = f64::from(k) * h;
        rk.step(&mut fa, t, &mut a, h);
        rk.step(&mut fb, t, &mut b, h);
        let theta_b = core.theta_hat(b[5], b[4], b[1]);
        worst = worst.max((a[idx::THETA_HAT] - theta_b).abs());
        assert!((a[idx::V] - b[1]).abs() < 1e-7);
    }
    assert!(worst < 1e-8, "θ̂ differs by {worst:e}");
}

fn single_harmonic_scenario(
    amplitude: f64,
    frequency: f64,
    phase: f64,
    reference: &str,
    duration: f64,
    gamma: f64,
) -> Scenario {
    let text = format!(
        r#"name = "generality"
[simulation]
duration = {duration}
sample_time = 0.001
[plant]
type = "rigid"
inertia = 0.0022
[disturbance]
frequency = {frequency}
harmonics = [{{ amplitude = {amplitude}, phase = {phase} }}]
[reference]
{reference}
[[controller]]
name = "aec"
type = "aec"
kv = 0.088
k0 = 1.0
k1 = 5.0
gamma = {gamma}
compensate_after = 2.0
"#
    );
    Scenario::from_toml(&text, Path::new("generality.toml")).unwrap()
}

/// θ̂ → ω² for other disturbances and profiles. Mean θ̂ over the last two seconds within
/// 10 % of ω², and the tracking error well below its uncompensated level.
fn converges(s: &Scenario, omega: f64) {
    let r = s.run_one(&s.controllers[0]);
    assert!(r.stop.is_none(), "{:?}", r.stop);
    let t = r.trace.t();
    let th = r.trace.column("theta_hat").unwrap();
    let t_end = s.simulation.duration;
    let late: Vec<f64> = t
        .iter()
        .zip(th)
        .filter(|(tt, _)| **tt >= t_end - 2.0)
        .map(|(_, v)| *v)
        .collect();
    let mean = late.iter().sum::<f64>() / late.len() as f64;
    let w2 = omega * omega;
    assert!((mean - w2).abs() <= 0.1 * w2, "mean θ̂ = {mean}, ω² = {w2}");
    let before = rms(&r.trace, "error", 1.0, 2.0).unwrap();
    let after = rms(&r.trace, "error", t_end - 1.0, t_end).unwrap();
    assert!(
        after < 0.05 * before,
        "rms e before {before}, after {after}"
    );
}

#[test]
fn converges_on_a_profile_that_never_reverses() {
    // v_d = 15 + 5 sin(t) ≥ 10 rad/s, a disturbance of twice the paper's frequency.
    let s = single_harmonic_scenario(
        0.05,
        0.4,
        1.0,
        "type = \"sine\"\noffset = 15.0\namplitude = 5.0\nrate = 1.0",
        20.0,
        5.0,
    );
    converges(&s, 0.4);
}

#[test]
fn converges_on_a_profile_that_reverses() {
    // v_d = 12 cos(0.8 t): reverses every 3.9 s; a faster, stronger disturbance.
    let s = single_harmonic_scenario(
        0.15,
        0.5,
        -2.0,
        "type = \"sinusoid\"\namplitude = 12.0\nrate = 0.8",
        20.0,
        5.0,
    );
    converges(&s, 0.5);
}

#[test]
fn converges_at_constant_speed() {
    // At constant speed d(x(t)) is a sinusoid of time; ω is still identified.
    let s = single_harmonic_scenario(
        0.1,
        0.3,
        0.5,
        "type = \"constant\"\nvalue = 25.0",
        15.0,
        5.0,
    );
    converges(&s, 0.3);
}

/// Predictor mode leaves the command untouched: an AEC that never compensates issues,
/// sample for sample and bit for bit, the command of the P regulator with the same
/// feedforward, whatever its disturbance estimate.
#[test]
fn predictor_mode_is_the_p_regulator() {
    let base = std::fs::read_to_string(repo_scenario("aec-simulation.toml")).unwrap();
    let text = base.replace("compensate_after = 5.0", "compensate_after = inf")
        + "\n[[controller]]\nname = \"p\"\ntype = \"pi\"\nkp = 0.088\n";
    let s = Scenario::from_toml(&text, Path::new("p.toml")).unwrap();
    let runs = s.run();
    let (a, p) = (&runs[0].result.trace, &runs[1].result.trace);
    assert_eq!(a.column("u").unwrap(), p.column("u").unwrap());
    assert_eq!(a.column("velocity").unwrap(), p.column("velocity").unwrap());
    // ...while the AEC did learn something.
    let z1 = a.column("disturbance_estimate").unwrap();
    assert!(z1.iter().any(|v| v.abs() > 0.05));
}

/// RMS of the tracking error `v_d − v` of the continuous loop over `[t0, t1]` (RK4 at
/// 20 µs, the reference of `sampled_loop_converges_to_the_continuous_loop`).
fn continuous_late_rms(model: &ContinuousAec, t0: f64, t1: f64) -> f64 {
    let steps = (t1 / 20e-6).round() as usize;
    let mut q = model.initial_state(0.0, 0.0, 0.0);
    let (mut sum, mut n) = (0.0, 0usize);
    model.integrate(&mut q, 0.0, t1, steps, |t, st| {
        if t >= t0 {
            let e = model.reference.at(t).velocity - st[idx::V];
            sum += e * e;
            n += 1;
        }
    });
    (sum / n as f64).sqrt()
}

/// The Section III scenario's AEC run for `t1` seconds with the command lead `lead`, its
/// RMS error over `[t1 − 1, t1]`.
fn sampled_late_rms(lead: f64, integrator: eccentric::aec::Integrator, t1: f64) -> f64 {
    use eccentric_sim::scenario::{ControllerKind, ControllerSpec};
    let text = std::fs::read_to_string(repo_scenario("aec-simulation.toml")).unwrap();
    let body = &text[..text.find("[metrics]").unwrap()];
    let body = body.replace("duration = 10.0", &format!("duration = {t1}"));
    let s = Scenario::from_toml(&body, Path::new("late.toml")).unwrap();
    let c = &s.controllers[0];
    let ControllerKind::Aec {
        config,
        initial,
        compensate_after,
    } = &c.kind
    else {
        panic!("the scenario's first controller is the AEC");
    };
    let spec = ControllerSpec {
        name: c.name.clone(),
        kind: ControllerKind::Aec {
            config: config
                .with_command_lead(lead)
                .unwrap()
                .with_integrator(integrator),
            initial: *initial,
            compensate_after: *compensate_after,
        },
    };
    let r = s.run_one(&spec);
    assert!(r.stop.is_none());
    rms(&r.trace, "error", t1 - 1.0, t1).unwrap()
}

/// Issue 11, item 3: the command is held for one sample, half a sample of delay on the
/// disturbance estimate and the feedforward, which leaves the converged sampled loop's
/// error 11 times the continuous loop's (RMS over the last second of 40 s). Leading both
/// by h/2 (the estimate along the internal model (6), `ẑ1 + (h/2) v θ̂ ẑ2`, the
/// reference acceleration by its last difference) removes it to within 10 % (the
/// numbers are in docs/robustness.md).
#[test]
fn the_command_lead_cancels_most_of_the_hold_delay() {
    use eccentric::aec::Integrator;
    for t1 in [10.0, 40.0] {
        let continuous = continuous_late_rms(&paper_model(), t1 - 1.0, t1);
        for integrator in [Integrator::Rk4, Integrator::ExponentialTrapezoid] {
            let plain = sampled_late_rms(0.0, integrator, t1);
            let led = sampled_late_rms(0.5e-3, integrator, t1);
            println!(
                "{t1} s {integrator:?}: continuous {continuous:.3e}, sampled {plain:.3e} ({:.0}×), \
             with the lead {led:.3e} ({:.0}×)",
                plain / continuous,
                led / continuous
            );
            if t1 == 40.0 {
                // Converged: the hold leaves the sampled loop 11× the continuous loop's
                // error; with the lead it is within 10 % of it.
                assert!(plain > 5.0 * continuous, "{plain} vs {continuous}");
                assert!(
                    led < 1.1 * continuous,
                    "the lead: {led} against {continuous}"
                );
            }
            assert!(led < plain, "the lead: {led} against {plain}");
        }
    }
}

/// The Fig. 2 scenario's Dormand–Prince (one step an interval once the step has grown)
/// against the 10 RK4 substeps a sample it replaced (issue 9), both measured against RK4
/// with 200 substeps a sample. Both agree with the reference to rounding (about 1e-13
/// rad/s on the speed: the slow disturbance, 4 rad/s of phase a second, leaves nothing
/// for either to resolve), so the trace is required only to be as close as RK4's (within
/// a factor 2, the spread of rounding), and the two numbers the report prints to 12
/// digits, where the shipped integrator is the closer of the two.
#[test]
fn the_shipped_integrator_is_more_accurate_than_the_rk4_it_replaced() {
    use eccentric_sim::ode::Integrator;
    let s = Scenario::from_file(&repo_scenario("aec-simulation.toml")).unwrap();
    assert!(matches!(
        s.simulation.integrator,
        Integrator::DormandPrince { rtol, .. } if rtol == 1e-12
    ));
    let run = |integrator: Integrator| {
        let mut s = s.clone();
        s.simulation.integrator = integrator;
        let r = s.run_one(&s.controllers[0]);
        assert!(r.stop.is_none());
        r.trace
    };
    let shipped = run(s.simulation.integrator);
    let rk4 = run(Integrator::Rk4 { substeps: 10 });
    let reference = run(Integrator::Rk4 { substeps: 200 });
    let worst = |tr: &eccentric_sim::trace::TimeResponse, column: &str| -> f64 {
        let (a, b) = (
            tr.column(column).unwrap(),
            reference.column(column).unwrap(),
        );
        assert_eq!(a.len(), b.len());
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    let relative = |tr: &eccentric_sim::trace::TimeResponse, read: &dyn Fn(&_) -> f64| {
        let r = read(&reference);
        ((read(tr) - r) / r).abs()
    };
    let theta = |tr: &_| value_at(tr, "theta_hat", 10.0).unwrap();
    let error = |tr: &_| rms(tr, "error", 0.0, 10.0).unwrap();
    for column in ["velocity", "theta_hat", "u"] {
        let (new, old) = (worst(&shipped, column), worst(&rk4, column));
        eprintln!("{column}: dopri5 {new:.3e}, rk4 {old:.3e}");
        assert!(
            new <= 2.0 * old && new < 1e-12,
            "{column}: {new:e} against {old:e}"
        );
    }
    for (what, read) in [("θ̂(10 s)", &theta as &dyn Fn(&_) -> f64), ("RMS e", &error)] {
        let (new, old) = (relative(&shipped, read), relative(&rk4, read));
        eprintln!("{what}: dopri5 {new:.2e}, rk4 {old:.2e}");
        assert!(new <= old && new < 1e-12, "{what}: {new:e} against {old:e}");
    }
}
