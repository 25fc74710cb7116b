//! The position-domain repetitive compensator in closed loop with angle-triggered
//! sampling: the exact linearisation of the inner loop, the ripple-free `K1`, and the
//! scenario files.

use eccentric::repetitive::{
    FirstOrderModel, InnerLoop, IntervalModel, RepetitiveConfig, RepetitiveParams, RepetitiveState,
};
use eccentric_sim::controller::Adapted;

/// The core's repetitive compensator over a `Vec` buffer, in the generic adapter.
type RepetitiveController = Adapted<RepetitiveConfig<f64, Vec<f64>>>;
use eccentric_design::repetitive::k1::{ControlPenalty, design_k1};
use eccentric_sim::disturbance::{Disturbance, HarmonicSeries};
use eccentric_sim::ode::Integrator;
use eccentric_sim::plant::FirstOrderRotor;
use eccentric_sim::reference::Reference;
use eccentric_sim::scenario::Scenario;
use eccentric_sim::simulate::{Simulated, Simulation, simulate};
use std::f64::consts::TAU;
use std::path::Path;

fn rotor(inertia: f64, damping: f64, input_gain: f64, w0: f64) -> FirstOrderRotor {
    FirstOrderRotor {
        inertia,
        damping,
        input_gain,
        disturbance_gain: 1.0,
        input_disturbance: Disturbance::None,
        output_disturbance: Disturbance::None,
        initial_position: 0.0,
        initial_velocity: w0,
    }
}

fn compensator(
    p: &FirstOrderRotor,
    interval: IntervalModel,
    k1_bar: Vec<f64>,
    k2: Vec<f64>,
) -> RepetitiveController {
    let config = RepetitiveConfig::new(RepetitiveParams {
        model: FirstOrderModel::from_physical(p.inertia, p.damping, p.input_gain),
        sample_angle: TAU / 36.0,
        period_samples: 36,
        k1_bar,
        k2,
        inner_loop: InnerLoop::Nonlinear {
            interval,
            min_speed: 0.01,
        },
        output_limit: f64::INFINITY,
    })
    .unwrap();
    let state = RepetitiveState::new(&config, vec![0.0; config.state_len()]).unwrap();
    Adapted::new(config, state).with_stall_timeout(1.0)
}

fn run(p: &FirstOrderRotor, r: &Reference, c: &mut RepetitiveController, t: f64) -> Simulated {
    let sim = Simulation {
        duration: t,
        sample_time: 2e-3,
        integrator: Integrator::Rk4 { substeps: 40 },
        divergence_threshold: 1e9,
    };
    let out = simulate(p, r, Default::default(), c, &sim);
    assert!(out.stop.is_none(), "{:?}", out.stop);
    out
}

/// Largest `|ω_{i+1} − ũ_i|` over a run, relative to `max(1, |ũ_i|)`.
fn one_step_mismatch(out: &Simulated) -> f64 {
    let w = out.trace.column("velocity").unwrap();
    let ut = out.trace.column("u_tilde").unwrap();
    (0..w.len() - 1)
        .map(|i| (w[i + 1] - ut[i]).abs() / ut[i].abs().max(1.0))
        .fold(0.0, f64::max)
}

/// A reference that sweeps the speed over two decades, up and down, in steps.
fn sweep() -> Reference {
    Reference::Steps {
        initial: 3.0,
        steps: vec![
            (1.5, 12.0),
            (2.5, 60.0),
            (3.0, 25.0),
            (3.5, 2.0),
            (6.5, 7.0),
        ],
    }
}

#[test]
fn the_exact_inner_loop_makes_the_next_speed_the_outer_command_at_any_speed() {
    // Eq. (7) with the exact interval, exact model, no disturbance: ω_{i+1} = ũ_i, for
    // the paper's plant, an undamped one (A = 0) and a different gain, with a K2 that
    // moves ũ at every sample.
    let k1_bar = design_k1(11, 1.0, ControlPenalty::StepIncrements)
        .unwrap()
        .k1_bar;
    for p in [
        rotor(0.1, 1.0, 1.0, 3.0),
        rotor(0.05, 0.0, 2.0, 3.0),
        rotor(0.4, 2.5, 0.5, 3.0),
    ] {
        let mut c = compensator(&p, IntervalModel::Exact, k1_bar.clone(), vec![0.5, -0.2]);
        let out = run(&p, &sweep(), &mut c, 8.0);
        assert!(out.trace.len() > 400, "{} samples", out.trace.len());
        let worst = one_step_mismatch(&out);
        assert!(
            worst < 1e-9,
            "J = {}: |ω_(i+1) − ũ_i| up to {worst:e}",
            p.inertia
        );
    }
}

#[test]
fn eq_23_held_speed_interval_is_exact_only_at_constant_speed() {
    let p = rotor(0.1, 1.0, 1.0, 3.0);
    let k1_bar = design_k1(11, 1.0, ControlPenalty::StepIncrements)
        .unwrap()
        .k1_bar;
    // (A steep fall, such as the sweep's 25 → 2 rad/s, reverses the shaft: the predicted
    // interval Δθ/ω_i is far shorter than the real one, and the braking torque is held
    // too long. The report's speed-range study starts its runs at speed.)
    let gentle = Reference::Steps {
        initial: 3.0,
        steps: vec![(1.5, 12.0), (2.5, 30.0), (3.0, 20.0)],
    };
    let mut c = compensator(&p, IntervalModel::HeldSpeed, k1_bar.clone(), vec![]);
    let out = run(&p, &gentle, &mut c, 4.0);
    // While the speed changes, Δθ/ω_i is not the interval, and ω_{i+1} misses ũ_i ...
    let during = one_step_mismatch(&out);
    assert!(during > 1e-3, "{during:e}");
    // ... but once the speed is constant, the interval is exact (the repetitive memory
    // has also learnt the start-up echo by then).
    let mut c = compensator(&p, IntervalModel::HeldSpeed, k1_bar, vec![]);
    let out = run(&p, &Reference::Constant { value: 3.0 }, &mut c, 3.0);
    assert!(one_step_mismatch(&out) < 1e-9);
}

#[test]
fn k1_is_ripple_free_in_the_simulated_loop() {
    // A step 10 → 20 rad/s through the exact-interval loop: the error samples are the
    // coefficients of 10·(1 − λK̄1) and zero after q + 2 samples; ũ is constant from q + 1.
    let d = design_k1(11, 1.0, ControlPenalty::StepIncrements).unwrap();
    let q = d.k1_bar.len() - 1;
    let p = rotor(0.1, 1.0, 1.0, 10.0);
    let mut c = compensator(&p, IntervalModel::Exact, d.k1_bar.clone(), vec![]);
    let out = run(&p, &Reference::Constant { value: 20.0 }, &mut c, 1.0);
    let e = out.trace.column("error").unwrap();
    let ut = out.trace.column("u_tilde").unwrap();
    for (i, ei) in e.iter().enumerate() {
        let expected = 10.0 * d.error.get(i).copied().unwrap_or(0.0);
        assert!((ei - expected).abs() < 1e-9, "e[{i}] = {ei} vs {expected}");
    }
    assert!(
        e[q + 1].abs() > 1e-6,
        "the error reaches zero at q + 2, not before"
    );
    assert!(ut[q + 1..].iter().all(|u| (u - 20.0).abs() < 1e-9));
    assert!((ut[q] - 20.0).abs() > 1e-6);
}

fn scenario(name: &str) -> Scenario {
    Scenario::from_file(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios")
            .join(name),
    )
    .unwrap()
}

/// The shipped angle-sampled scenarios integrate with adaptive Dormand–Prince at
/// rtol 1e-12 (issue 9): against a tight reference (Dormand–Prince at rtol 1e-13 with
/// steps of at most 10 µs), Fig. 2's start from rest, switch-in and first reference step
/// come out more than a hundred times closer than with the RK4 the scenarios had
/// (10 steps of at most 0.1 ms an interval), at every angle sample: the speed 1.2e-9 rad/s
/// from the reference against 6.2e-5, the command 1.4e-8 against 7.4e-4 N m, the sample
/// instants 5.7e-11 against 3.9e-8 s.
#[test]
fn the_shipped_integrator_is_more_accurate_than_the_rk4_it_replaced() {
    let mut s = scenario("rep-fig2.toml");
    assert!(matches!(
        s.simulation.integrator,
        Integrator::DormandPrince { rtol, .. } if rtol == 1e-12
    ));
    s.simulation.duration = 7.0;
    let run = |integrator: Integrator| {
        let mut s = s.clone();
        s.simulation.integrator = integrator;
        let r = s.run_one(&s.controllers[0]);
        assert!(r.stop.is_none());
        r
    };
    let shipped = run(s.simulation.integrator);
    let rk4 = run(Integrator::Rk4 { substeps: 10 });
    let reference = run(Integrator::DormandPrince {
        rtol: 1e-13,
        atol: 1e-14,
        max_step: 1e-5,
    });
    let worst = |r: &Simulated, column: &str| -> f64 {
        let (a, b) = (
            r.trace.column(column).unwrap(),
            reference.trace.column(column).unwrap(),
        );
        assert_eq!(a.len(), b.len(), "one row per angle sample in each");
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    for column in ["velocity", "u", "t"] {
        let (new, old) = (worst(&shipped, column), worst(&rk4, column));
        eprintln!("{column}: dopri5 {new:.3e}, rk4 {old:.3e}");
        assert!(new < 1e-2 * old, "{column}: {new:e} against {old:e}");
    }
    assert!(worst(&shipped, "velocity") < 1e-8);
}

/// `rep-fig5` lets Dormand–Prince take steps, and the angle loop spans, of up to 10 ms
/// (`max_step`) instead of the 1 ms default (`sample_time`), which cut every step short at
/// 2 rad/s (issue 9): 40 466 steps instead of 83 144 for the rotor that tracks, 4 328
/// instead of 20 085 for the one that stalls. What that does to the trajectory is at the
/// level a tight integration resolves: near the trough the rotor crawls, where an angle
/// sample's instant is the location tolerance over a small speed, and three integrations
/// at rtol 3e-14 (steps and spans capped at 0.1, 1 and 10 ms) disagree among themselves
/// at the angle samples by 2.9e-9 rad/s (tracking) and 6.7e-10 rad/s (stalling); the
/// shipped and the replaced settings are within 1.5 times that of each of them (2.6e-9
/// and 2.8e-9; 8.2e-10 and 6.8e-10), and so is the stall's instant (1.1e-10 s).
#[test]
fn longer_spans_for_the_slow_rotor_stay_within_what_tight_integrations_resolve() {
    let mut s = scenario("rep-fig5.toml");
    let Integrator::DormandPrince {
        rtol,
        atol,
        max_step,
    } = s.simulation.integrator
    else {
        panic!("rep-fig5 integrates with dopri5");
    };
    assert_eq!((rtol, atol, max_step), (1e-12, 1e-13, 0.01));
    // The switch-in at 16 s, the stall at 18.4 s, and 12 s of rejection after them.
    s.simulation.duration = 30.0;
    let run = |name: &str, rtol: f64, atol: f64, max_step: f64| {
        let mut s = s.clone();
        s.simulation.integrator = Integrator::DormandPrince {
            rtol,
            atol,
            max_step,
        };
        s.run_one(s.controller(name).unwrap())
    };
    let worst = |a: &Simulated, b: &Simulated, column: &str| -> f64 {
        let (a, b) = (
            a.trace.column(column).unwrap(),
            b.trace.column(column).unwrap(),
        );
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    let stop_t = |r: &Simulated| r.stop.as_ref().map_or(0.0, |s| s.t);
    for name in ["nonlinear_k2", "nonlinear"] {
        let stalls = name == "nonlinear";
        let shipped = run(name, rtol, atol, max_step);
        let replaced = run(name, rtol, atol, s.simulation.sample_time);
        let tight: Vec<Simulated> = [1e-4, 1e-3, 1e-2]
            .map(|m| run(name, 3e-14, 1e-15, m))
            .into();
        for r in tight.iter().chain([&shipped, &replaced]) {
            assert_eq!(r.stop.is_some(), stalls, "{name}: {:?}", r.stop);
            assert_eq!(
                r.trace.len(),
                tight[0].trace.len(),
                "{name}: the same samples"
            );
        }
        for column in ["velocity", "u", "t"] {
            let spread = (0..3)
                .flat_map(|i| (i + 1..3).map(move |j| (i, j)))
                .map(|(i, j)| worst(&tight[i], &tight[j], column))
                .fold(0.0, f64::max);
            let off = |r: &Simulated| {
                tight
                    .iter()
                    .map(|t| worst(r, t, column))
                    .fold(0.0, f64::max)
            };
            let (new, old) = (off(&shipped), off(&replaced));
            eprintln!(
                "{name} {column}: tight among themselves {spread:.3e}; from them 10 ms {new:.3e}, 1 ms {old:.3e}"
            );
            assert!(
                new <= 1.5 * spread && old <= 1.5 * spread,
                "{name} {column}: {new:e}, {old:e} against {spread:e}"
            );
        }
        if stalls {
            let spread = tight.iter().map(stop_t).fold(f64::NEG_INFINITY, f64::max)
                - tight.iter().map(stop_t).fold(f64::INFINITY, f64::min);
            let off = |r: &Simulated| {
                tight
                    .iter()
                    .map(|t| (stop_t(r) - stop_t(t)).abs())
                    .fold(0.0, f64::max)
            };
            eprintln!(
                "stall instant: tight among themselves {spread:.3e}; from them 10 ms {:.3e}, 1 ms {:.3e}",
                off(&shipped),
                off(&replaced)
            );
            assert!(off(&shipped) <= 1.5 * spread.max(1e-12));
        }
    }
}

#[test]
fn the_scenario_files_run_one_row_per_angle_sample() {
    let s = scenario("rep-fig2.toml");
    let runs = s.run();
    let trace = &runs[0].result.trace;
    assert!(runs[0].result.stop.is_none());
    let names: Vec<&str> = trace.specs().iter().map(|c| &*c.name).collect();
    assert_eq!(
        &names[..7],
        [
            "t",
            "position",
            "velocity",
            "reference",
            "error",
            "u",
            "disturbance"
        ]
    );
    let x = trace.column("position").unwrap();
    for (k, xk) in x.iter().enumerate() {
        assert!(
            (xk - k as f64 * TAU / 36.0).abs() < 1e-9,
            "row {k}: θ = {xk}"
        );
    }
    // The linear design at 8 rad/s stops (A3), the nonlinear one completes.
    let s = scenario("rep-fig4.toml");
    for r in s.run() {
        let stopped = r.result.stop.as_ref().is_some_and(|s| s.violates_a3());
        assert_eq!(stopped, r.controller == "linear", "{}", r.controller);
    }
    // 2 rad/s with the full disturbance: K2 = 0 stalls, the low-pass K2 survives.
    let s = scenario("rep-fig5.toml");
    for r in s.run() {
        let stalled = r.result.stop.as_ref().is_some_and(|s| s.violates_a3());
        assert_eq!(stalled, r.controller == "nonlinear", "{}", r.controller);
    }
}

#[test]
fn an_output_disturbance_is_rejected_too() {
    // v2(θ) = 0.5 sin θ + 0.2 cos 2θ on the speed (eq. (1)'s second line), from t = 1 s at
    // 10 rad/s: the sampled error falls to the rounding level in a few revolutions.
    let mut p = rotor(0.1, 1.0, 1.0, 10.0);
    let series = HarmonicSeries::new(
        1.0,
        vec![
            eccentric_sim::disturbance::Harmonic {
                order: 1,
                amplitude: 0.5,
                phase: -std::f64::consts::FRAC_PI_2,
            },
            eccentric_sim::disturbance::Harmonic {
                order: 2,
                amplitude: 0.2,
                phase: 0.0,
            },
        ],
    );
    p.output_disturbance = Disturbance::SwitchedPosition { series, start: 1.0 };
    let k1_bar = design_k1(11, 1.0, ControlPenalty::StepIncrements)
        .unwrap()
        .k1_bar;
    let mut c = compensator(&p, IntervalModel::HeldSpeed, k1_bar, vec![]);
    let out = run(
        &p,
        &Reference::Constant { value: 10.0 },
        &mut c,
        1.0 + 8.0 * TAU / 10.0,
    );
    let t = out.trace.t();
    let e = out.trace.column("error").unwrap();
    let first = (0..t.len()).filter(|&i| t[i] >= 1.0 && t[i] < 1.0 + TAU / 10.0);
    let first_rev = first.map(|i| e[i].abs()).fold(0.0, f64::max);
    let last = (0..t.len()).filter(|&i| t[i] > t[t.len() - 1] - TAU / 10.0);
    let last_rev = last.map(|i| e[i].abs()).fold(0.0, f64::max);
    assert!(first_rev > 0.1, "{first_rev}");
    assert!(last_rev < 1e-9, "{last_rev}");
}
