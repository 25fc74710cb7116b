//! The sign convention end to end: a rigid plant `J dv/dt = u + d_plant(x)` with a known
//! disturbance runs under a PI speed loop in the simulator, its trace is written as a
//! drive would log it, `identify` fits it, and the identified `d(x)` must be
//! `−d_plant(x)`; `disturbance.toml` built from it must give back `d_plant` in a new
//! scenario, which must run.

use eccentric_sim::identify::export;
use eccentric_sim::identify::log::Columns;
use eccentric_sim::identify::{Identification, Options, Orders, identify_file};
use eccentric_sim::scenario::Scenario;
use std::f64::consts::TAU;
use std::path::Path;

const J: f64 = 0.01;
/// `d_plant(x) = 0.2 cos(3x + 0.7) + 0.1 cos(8x − 0.3)` (N m).
const TRUTH: [(u32, f64, f64); 2] = [(3, 0.2, 0.7), (8, 0.1, -0.3)];

fn d_plant(x: f64) -> f64 {
    TRUTH
        .iter()
        .map(|&(k, a, p)| a * (f64::from(k) * x + p).cos())
        .sum()
}

fn scenario(disturbance: &str) -> String {
    format!(
        r#"
name = "identify-pi"
[simulation]
duration = 30.0
sample_time = 0.001
[plant]
type = "rigid"
inertia = {J}
{disturbance}
[reference]
type = "constant"
value = 6.0
[sensor]
velocity_noise = 0.005
seed = 3
[[controller]]
name = "pi"
type = "pi"
kp = 0.4
ki = 4.0
"#
    )
}

fn truth_block() -> String {
    let terms: Vec<String> = TRUTH
        .iter()
        .map(|(k, a, p)| format!("{{ order = {k}, amplitude = {a}, phase = {p} }}"))
        .collect();
    format!(
        "[disturbance]\nfrequency = 1.0\nharmonics = [{}]\n",
        terms.join(", ")
    )
}

fn identify(csv: &Path, inertia: f64) -> Identification {
    let mut o = Options::new(Columns {
        position: "position".into(),
        velocity: Some("velocity_measured".into()),
        torque: "u".into(),
        time: Some("t".into()),
    });
    o.inertia = Some(inertia);
    o.orders = Orders::Auto {
        max_order: 20,
        alpha: 0.01,
    };
    o.aec = false;
    identify_file(csv, &o, &mut |_| {}).expect("identifies")
}

#[test]
fn identified_disturbance_is_minus_the_plant_disturbance_and_runs_as_a_scenario() {
    let s = Scenario::from_toml(&scenario(&truth_block()), Path::new("pi.toml")).unwrap();
    let runs = s.run();
    let trace = &runs[0].result.trace;
    assert!(runs[0].result.stop.is_none());
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("log.csv");
    trace
        .write_csv(std::io::BufWriter::new(
            std::fs::File::create(&csv).unwrap(),
        ))
        .unwrap();
    let id = identify(&csv, J);
    // The true orders, and nothing else of any size (the sampled loop's small
    // intermodulation products are real content of the log, below 1 % of the largest).
    assert!(
        id.selection.kept.contains(&3) && id.selection.kept.contains(&8),
        "{:?}",
        id.selection.kept
    );
    for h in &id.fit.harmonics {
        if h.order != 3 && h.order != 8 {
            assert!(h.amplitude < 0.002, "order {} has {}", h.order, h.amplitude);
        }
    }
    // With J dv/dt in the model the loop's share of the ripple is accounted for: d is
    // −d_plant to the sampling's first order in ωh (ω = k·6 rad/s, h = 1 ms): the
    // central difference's acceleration is that of the mean of u_{k−1} and u_k, while
    // the row logs u_k (measured: 1.2 % at order 3 and 1.9 % at order 8 with the
    // exact velocity; the bound allows twice ωh for the noise).
    for &(k, a, p) in &TRUTH {
        let h = id.fit.harmonics.iter().find(|h| h.order == k).unwrap();
        let wh = f64::from(k) * 6.0 * 1e-3;
        assert!(
            (h.amplitude - a).abs() < 2.0 * wh * a,
            "order {k}: {} vs {a}",
            h.amplitude
        );
        let minus = export::wrap_pi(p + std::f64::consts::PI);
        assert!(
            export::wrap_pi(h.phase - minus).abs() < 2.0 * wh,
            "order {k}: phase {} vs −d_plant's {minus}",
            h.phase
        );
    }
    for i in 0..64 {
        let x = TAU * f64::from(i) / 64.0;
        assert!((id.disturbance(x) + d_plant(x)).abs() < 0.012, "x = {x}");
    }
    // Without the inertia term the command's ripple is what is fitted: the loop has
    // absorbed part of the disturbance into J dv/dt, so it comes out smaller.
    let without = identify(&csv, 0.0);
    let h3 = without.fit.harmonics.iter().find(|h| h.order == 3).unwrap();
    let h8 = without.fit.harmonics.iter().find(|h| h.order == 8).unwrap();
    assert!(
        h3.amplitude < 0.97 * 0.2 && h8.amplitude < 0.9 * 0.1,
        "{} {}",
        h3.amplitude,
        h8.amplitude
    );

    // disturbance.toml: accepted by the scenario parser, runs, and its disturbance is
    // the plant's.
    let block = export::disturbance_toml(&id.fit, "N m", "log.csv");
    let s2 = Scenario::from_toml(&scenario(&block), Path::new("from-identify.toml")).unwrap();
    let runs2 = s2.run();
    assert!(runs2[0].result.stop.is_none());
    let t2 = &runs2[0].result.trace;
    let (x2, d2) = (
        t2.column("position").unwrap(),
        t2.column("disturbance").unwrap(),
    );
    let worst = x2
        .iter()
        .zip(d2)
        .map(|(x, d)| (d - d_plant(*x)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.012, "largest difference from d_plant: {worst}");
}

/// The observer, run offline over the log of a noise-free velocity, learns the order
/// (θ̂ → 16) and `ẑ1 → d_plant`. (With the measured velocity's 0.005 rad/s noise θ̂
/// wanders instead: √θ̂ = 3.7, 4.6, 2.9 after 30, 60, 90 s, while ẑ1 still follows d
/// with correlation 0.9998: the adaptation law's v²-terms and the loop's reaction to
/// the noise bias it; docs/identify.md.)
#[test]
fn the_aec_observer_finds_the_dominant_order_of_a_simulated_log() {
    let block = "[disturbance]\nfrequency = 1.0\nharmonics = [{ order = 4, amplitude = 0.2, phase = 0.5 }]\n";
    let s = Scenario::from_toml(&scenario(block), Path::new("pi.toml")).unwrap();
    let runs = s.run();
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("log.csv");
    runs[0]
        .result
        .trace
        .write_csv(std::io::BufWriter::new(
            std::fs::File::create(&csv).unwrap(),
        ))
        .unwrap();
    let mut o = Options::new(Columns {
        position: "position".into(),
        velocity: Some("velocity".into()),
        torque: "u".into(),
        time: Some("t".into()),
    });
    o.inertia = Some(J);
    o.orders = Orders::Given(vec![4]);
    let id = identify_file(&csv, &o, &mut |_| {}).unwrap();
    let a = id.aec.as_ref().expect("the observer runs");
    assert!((a.order - 4.0).abs() < 0.04, "√θ̂ = {}", a.order);
    // −ẑ1 follows d(x) = −d_plant.
    assert!(a.correlation > 0.95, "correlation {}", a.correlation);
    assert!(
        (a.z1_rms / a.fit_rms - 1.0).abs() < 0.1,
        "{} vs {}",
        a.z1_rms,
        a.fit_rms
    );
}
