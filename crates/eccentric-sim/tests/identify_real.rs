//! The shipped real logs (`data/odri-cogging/`, BSD 3-Clause) identified, and what
//! should hold of them checked.

use eccentric_sim::identify::export;
use eccentric_sim::identify::log::{Columns, Condition};
use eccentric_sim::identify::{Identification, Options, Orders, identify_file};
use std::path::PathBuf;

fn data(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/odri-cogging")
        .join(file)
}

fn options(velocity: bool) -> Options {
    let mut o = Options::new(Columns {
        position: "Position".into(),
        velocity: velocity.then(|| "Velocity".into()),
        torque: "Iq".into(),
        time: Some("Time".into()),
    });
    o.aec = false;
    o
}

fn amplitude(id: &Identification, k: u32) -> f64 {
    id.fit
        .harmonics
        .iter()
        .find(|h| h.order == k)
        .map_or(0.0, |h| h.amplitude)
}

#[test]
fn quasi_static_map_is_dominated_by_orders_18_and_12() {
    let id = identify_file(&data("stopped_data.csv"), &options(true), &mut |_| {}).unwrap();
    let top: Vec<u32> = id.fit.harmonics.iter().take(2).map(|h| h.order).collect();
    assert_eq!(top, vec![18, 12], "{:?}", id.selection.kept);
    // The data's README: about 0.043 A and 0.031 A, with 24, 36 and 48 below.
    let (a18, a12) = (amplitude(&id, 18), amplitude(&id, 12));
    assert!((0.038..0.048).contains(&a18), "{a18}");
    assert!((0.026..0.035).contains(&a12), "{a12}");
    for k in [24, 36] {
        assert!(
            id.selection.kept.contains(&k),
            "order {k}: {:?}",
            id.selection.kept
        );
        assert!(amplitude(&id, k) < a12);
    }
    // Held positions, forward then back: both directions, static friction of each sign.
    assert!(id.coverage.direction_rows[0] > 10_000 && id.coverage.direction_rows[1] > 10_000);
    let c = id.fit.nuisance[1].expect("the Coulomb term is determined");
    assert!(c.ci[0] > 0.0, "static friction opposes the motion: {c:?}");
    assert!((1.0..1.05).contains(&id.coverage.revolutions()));
    // The velocity column is zero throughout: no viscous or inertia term.
    assert!(id.fit.nuisance[2].is_none() && id.fit.nuisance[4].is_none());
}

#[test]
fn speed_log_anticogging_on_cuts_the_speed_ripple_and_carries_the_map_in_the_current() {
    let mut o = options(true);
    o.log.compare = Some("Function Activated".into());
    o.log.conditions = vec![Condition::parse("Function Activated=0").unwrap()];
    o.orders = Orders::Given(vec![12, 18, 24, 36]);
    let id = identify_file(&data("speed_test1.csv"), &o, &mut |_| {}).unwrap();
    let c = id.comparison.as_ref().unwrap();
    let part = |v: &str| c.parts.iter().find(|p| p.value == v).unwrap();
    let (off, on) = (part("0"), part("1"));
    assert!(off.coverage.revolutions() > 10.0 && on.coverage.revolutions() > 12.0);
    let ripple = |p: &eccentric_sim::identify::Part, k: usize| p.speed_ripple[k - 1];
    // With the table on, the speed ripple at the cogging orders falls: at 18 ninefold.
    assert!(
        ripple(on, 18) < ripple(off, 18) / 5.0,
        "{} vs {}",
        ripple(on, 18),
        ripple(off, 18)
    );
    assert!(
        ripple(on, 12) < ripple(off, 12),
        "{} vs {}",
        ripple(on, 12),
        ripple(off, 12)
    );
    // Off, the soft loop (k_p = 0.09) lets the speed ripple and barely fights it in the
    // current; on, the current carries the table's feedforward, which is the
    // quasi-static map's order 18 (same amplitude within 10 %, phase within 0.25 rad:
    // the map is what the table was made from).
    let amp = |p: &eccentric_sim::identify::Part, k: u32| {
        *p.fit.harmonics.iter().find(|h| h.order == k).unwrap()
    };
    assert!(amp(on, 18).amplitude > 4.0 * amp(off, 18).amplitude);
    let map = identify_file(&data("stopped_data.csv"), &options(true), &mut |_| {}).unwrap();
    let m18 = *map.fit.harmonics.iter().find(|h| h.order == 18).unwrap();
    let h = amp(on, 18);
    assert!(
        (h.amplitude / m18.amplitude - 1.0).abs() < 0.1,
        "{} vs {}",
        h.amplitude,
        m18.amplitude
    );
    assert!(
        export::wrap_pi(h.phase - m18.phase).abs() < 0.25,
        "{} vs {}",
        h.phase,
        m18.phase
    );
    // The off part's short reversals (the shaft stalls at the cogging peaks).
    assert!(id.coverage.direction_rows[1] > 0);
}

/// Up to order 60 (the default) 18 and 12 lead; above it the map is dominated by order
/// 72 (a multiple of 12, 18, 24 and 36) with its harmonic 144, four times order 18, and
/// the residual falls from 0.134 A to 0.032 A. The anticogging table holds it too: the
/// "on" part's current carries order 72 at the map's amplitude, and the table cuts the
/// order-72 speed ripple fourfold.
#[test]
fn above_order_60_order_72_dominates_both_logs() {
    let mut o = options(true);
    o.orders = Orders::Auto {
        max_order: 200,
        alpha: 0.01,
    };
    let map = identify_file(&data("stopped_data.csv"), &o, &mut |_| {}).unwrap();
    let top: Vec<u32> = map.fit.harmonics.iter().take(4).map(|h| h.order).collect();
    assert_eq!(top, vec![72, 18, 12, 144], "{:?}", map.selection.kept);
    let a72 = amplitude(&map, 72);
    assert!(a72 > 4.0 * amplitude(&map, 18), "{a72}");
    assert!(map.fit.residual_rms < 0.04, "{}", map.fit.residual_rms);
    o.log.compare = Some("Function Activated".into());
    o.log.conditions = vec![Condition::parse("Function Activated=0").unwrap()];
    let run = identify_file(&data("speed_test1.csv"), &o, &mut |_| {}).unwrap();
    assert_eq!(run.fit.harmonics[0].order, 72);
    let c = run.comparison.as_ref().unwrap();
    let (off, on) = (&c.parts[0], &c.parts[1]);
    assert_eq!((off.value.as_str(), on.value.as_str()), ("0", "1"));
    let on72 = on.fit.harmonics.iter().find(|h| h.order == 72).unwrap();
    assert!(
        (on72.amplitude / a72 - 1.0).abs() < 0.15,
        "{} vs {a72}",
        on72.amplitude
    );
    assert!(on.speed_ripple[71] < off.speed_ripple[71] / 3.0);
}

#[test]
fn real_exports_round_trip() {
    let id = identify_file(&data("stopped_data.csv"), &options(true), &mut |_| {}).unwrap();
    let m = export::read_moteus_cfg(&export::moteus_cfg(&id.fit, 1.0)).unwrap();
    let (scale, _) = export::moteus_table(&id.fit, 1.0);
    for (x, v) in m {
        assert!((v - id.disturbance(x)).abs() <= 0.5 * scale * (1.0 + 1e-12));
    }
    let t = export::read_table_csv(&export::table_csv(&id.fit, 3600)).unwrap();
    assert!(t.iter().all(|(x, v)| *v == id.disturbance(*x)));
}

/// The AEC paper's diagnostic on the speed log with anticogging off (README's example):
/// the single-sinusoid observer diverges there, and says so, rather than reporting the
/// state the compensator held once it refused the diverging step (`θ̂ = −1.3`, `−ẑ1`
/// two thousand times the fit's disturbance, before the observer's refusal was read).
#[test]
fn the_aec_observer_on_the_speed_log_reports_its_divergence() {
    let mut o = options(true);
    o.aec = true;
    o.orders = Orders::Auto {
        max_order: 200,
        alpha: 0.01,
    };
    o.log.conditions = vec![Condition::parse("Function Activated=0").unwrap()];
    let run = identify_file(&data("speed_test1.csv"), &o, &mut |_| {}).unwrap();
    let why = run
        .aec
        .as_ref()
        .expect_err("the observer diverges on this log");
    assert!(why.starts_with("the observer diverged at t = "), "{why}");
    let t: f64 = why
        .trim_start_matches("the observer diverged at t = ")
        .trim_end_matches(" s")
        .parse()
        .unwrap();
    assert!((1.0..10.0).contains(&t), "{why}");
}
