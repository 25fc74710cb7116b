//! The AEC and the PI on the simulated eccentric-wheel rig: reduced versions of the
//! runs behind the Section IV claims of `eccentric reproduce`, with the same criteria.

use eccentric_sim::metrics::quantifiers;
use eccentric_sim::plant::EccentricRig;
use eccentric_sim::scenario::{PlantSpec, Scenario};
use eccentric_sim::trace::TimeResponse;
use std::path::Path;

/// A repository scenario with some of its text replaced (each replacement must apply).
fn scenario(name: &str, edits: &[(&str, &str)]) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(format!("{name}.toml"));
    let mut text = std::fs::read_to_string(&path).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{name}: `{from}` not found");
        text = text.replace(from, to);
    }
    Scenario::from_toml(&text, &path).unwrap()
}

fn rig(s: &Scenario) -> &EccentricRig {
    match &s.plant {
        PlantSpec::Rig(r) => r,
        _ => panic!("a rig scenario"),
    }
}

fn run(s: &Scenario, controller: &str) -> TimeResponse {
    let r = s.run_one(s.controller(controller).unwrap());
    assert!(r.stop.is_none(), "{controller}: {:?}", r.stop);
    r.trace
}

fn mean(trace: &TimeResponse, col: &str, a: f64, b: f64) -> f64 {
    let x = trace.column(col).unwrap();
    let v: Vec<f64> = trace
        .t()
        .iter()
        .zip(x)
        .filter(|(t, _)| **t >= a && **t <= b)
        .map(|(_, v)| *v)
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// Fig. 5 in 12 s: the uncompensated error of the paper's order, at least 8× smaller
/// with compensation, θ̂ near ω², and ẑ1 estimating the trace's `disturbance` column.
#[test]
fn fig5_error_falls_and_theta_converges() {
    let s = scenario(
        "aec-rig-fig5",
        &[
            ("duration = 30.0", "duration = 12.0"),
            ("compensate_after = 10.0", "compensate_after = 5.0"),
            ("start = 5.0, end = 10.0", "start = 3.0, end = 5.0"),
            ("start = 20.0, end = 30.0", "start = 9.0, end = 12.0"),
        ],
    );
    let trace = run(&s, "aec");
    let before = quantifiers(&trace, 3.0, 5.0);
    let after = quantifiers(&trace, 9.0, 12.0);
    let pct = 100.0 * before.max_abs_error / 30.0;
    assert!((2.0..=15.0).contains(&pct), "uncompensated {pct} % of v_d");
    let ratio = before.max_abs_error / after.max_abs_error;
    assert!(ratio >= 8.0, "only {ratio}× smaller");
    let w2 = rig(&s).frequency().powi(2);
    let theta = mean(&trace, "theta_hat", 9.0, 12.0);
    assert!((theta - w2).abs() <= 0.1 * w2, "θ̂ = {theta}, ω² = {w2}");
    // ẑ1 estimates d = −ε cos(ωx + Φ) F, the `disturbance` column.
    let z = trace.column("disturbance_estimate").unwrap();
    let d = trace.column("disturbance").unwrap();
    let late: Vec<f64> = trace
        .t()
        .iter()
        .enumerate()
        .filter(|(_, t)| **t >= 9.0)
        .map(|(k, _)| (z[k] - d[k]).powi(2))
        .collect();
    let rms = (late.iter().sum::<f64>() / late.len() as f64).sqrt();
    let lambda = rig(&s).amplitude(30.0);
    assert!(rms < 0.1 * lambda, "RMS(ẑ1 − d) = {rms} for Λ = {lambda}");
    // F̂ is the steady friction at 30 rad/s.
    let f = mean(&trace, "friction_feedforward", 9.0, 12.0);
    assert!((f - 0.71).abs() < 1e-9, "F̂ = {f}");
}

/// Table II at 40 rad/s in 10 s: the AEC beats the PI on mean |e| and the variance of
/// e, with the same effort.
#[test]
fn aec_beats_pi_at_forty_rad_per_second() {
    let s = scenario(
        "aec-rig-table2-vd2",
        &[
            ("duration = 40.0", "duration = 10.0"),
            ("start = 15.834, end = 40.0", "start = 5.0, end = 10.0"),
        ],
    );
    let qa = quantifiers(&run(&s, "aec"), 5.0, 10.0);
    let qp = quantifiers(&run(&s, "pi"), 5.0, 10.0);
    assert!(
        qa.mean_abs_error < 0.5 * qp.mean_abs_error,
        "{qa:?} vs {qp:?}"
    );
    assert!(qa.error_variance < 0.5 * qp.error_variance);
    assert!((qa.mean_u / qp.mean_u - 1.0).abs() < 0.01);
    assert!((qa.u_variance / qp.u_variance - 1.0).abs() < 0.15);
    // The PI's error is set by |T_PI(jω·40)| Λ(40): a sinusoid of that amplitude.
    let r = rig(&s);
    let w = r.frequency() * 40.0;
    let (j, kp, ki) = (0.0022, 0.11, 0.88);
    let t_pi = 1.0 / (kp * kp + (j * w - ki / w).powi(2)).sqrt();
    let expected = t_pi * r.amplitude(40.0);
    assert!(
        (qp.max_abs_error / expected - 1.0).abs() < 0.1,
        "PI error {} vs |T_PI| Λ = {expected}",
        qp.max_abs_error
    );
}

/// The rig scenarios' exponential integrator against Dormand–Prince at rtol 1e-13, in
/// closed loop at 30–50 rad/s where the bristle state is stiffest, through the start
/// and the speed's sweeps: the encoder counts the same, so the runs agree to the
/// integration error.
#[test]
fn integrators_agree_in_closed_loop() {
    let edits = |integrator: &'static str| {
        [
            ("duration = 40.0", "duration = 2.0"),
            ("start = 15.834, end = 40.0", "start = 0.0, end = 2.0"),
            (
                "integrator = \"etdrk4\"\nrtol = 1e-12\natol = 1e-14",
                integrator,
            ),
        ]
    };
    let etd = scenario(
        "aec-rig-table2-vd4",
        &edits("integrator = \"etdrk4\"\nrtol = 1e-12\natol = 1e-14"),
    );
    let dp = scenario(
        "aec-rig-table2-vd4",
        &edits("integrator = \"dopri5\"\nrtol = 1e-13\natol = 1e-15"),
    );
    for c in ["aec", "pi"] {
        let a = run(&etd, c);
        let b = run(&dp, c);
        let va = a.column("velocity").unwrap();
        let vb = b.column("velocity").unwrap();
        let worst = va
            .iter()
            .zip(vb)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "{c}: velocities differ by {worst} rad/s");
    }
}

/// Reversals (v_d = 20 cos(πt/2)) in 16 s: the printed AEC's θ̂ drifts to 0 (the start
/// of the burst the report shows at ~38 s); flipping ẑ at reversals keeps it near ω²
/// and beats the PI; freezing alone does not help.
#[test]
fn flipping_at_reversals_keeps_theta() {
    let s = scenario(
        "aec-rig-reversal",
        &[
            ("duration = 60.0", "duration = 16.0"),
            ("start = 40.0, end = 60.0", "start = 12.0, end = 16.0"),
        ],
    );
    let w2 = rig(&s).frequency().powi(2);
    let plain = run(&s, "aec");
    let frozen = run(&s, "aec_freeze");
    let flip = run(&s, "aec_flip");
    let pi = run(&s, "pi");
    let th = |t: &TimeResponse| mean(t, "theta_hat", 12.0, 16.0);
    assert!(
        th(&plain).abs() < 0.25 * w2,
        "printed AEC θ̂ = {}",
        th(&plain)
    );
    assert!(
        th(&frozen).abs() < 0.25 * w2,
        "frozen AEC θ̂ = {}",
        th(&frozen)
    );
    assert!(
        (th(&flip) - w2).abs() < 0.15 * w2,
        "flipping AEC θ̂ = {}",
        th(&flip)
    );
    let e_flip = quantifiers(&flip, 12.0, 16.0).mean_abs_error;
    let e_pi = quantifiers(&pi, 12.0, 16.0).mean_abs_error;
    assert!(e_flip < 0.5 * e_pi, "flip {e_flip} vs PI {e_pi}");
}

/// Without friction compensation θ̂ swings far more than with it (Section V).
#[test]
fn without_feedforward_theta_oscillates() {
    let s = scenario(
        "aec-rig-no-ff",
        &[
            ("duration = 20.0", "duration = 6.0"),
            ("compensate_after = 10.0", "compensate_after = inf"),
            ("start = 5.0, end = 10.0", "start = 3.0, end = 6.0"),
        ],
    );
    let spread = |t: &TimeResponse| {
        let m = mean(t, "theta_hat", 3.0, 6.0);
        let x = t.column("theta_hat").unwrap();
        let v: Vec<f64> = t
            .t()
            .iter()
            .zip(x)
            .filter(|(tt, _)| **tt >= 3.0)
            .map(|(_, v)| (v - m).powi(2))
            .collect();
        (v.iter().sum::<f64>() / v.len() as f64).sqrt()
    };
    let with = spread(&run(&s, "aec"));
    let none = spread(&run(&s, "aec_no_ff"));
    let inexact = spread(&run(&s, "aec_inexact_ff"));
    assert!(none > 10.0 * with, "std θ̂: {none} without vs {with} with");
    assert!(inexact > 10.0 * with, "std θ̂: {inexact} inexact vs {with}");
}
