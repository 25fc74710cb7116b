//! Synthetic logs with known truth: the fit, its intervals and the order selection are
//! checked against the parameters the log was made from.

use super::export;
use super::log::Columns;
use super::samples::Row;
use super::*;
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::f64::consts::TAU;

/// The truth a synthetic log is made from.
#[derive(Clone)]
struct Truth {
    /// `(order, amplitude, phase)` of `d(x)`.
    harmonics: Vec<(u32, f64, f64)>,
    offset: f64,
    /// Coulomb levels: `o + c` forward, `o − c` backward are what is determined.
    coulomb: f64,
    viscous: [f64; 2],
    inertia: f64,
}

impl Truth {
    fn d(&self, x: f64) -> f64 {
        self.harmonics
            .iter()
            .map(|&(k, a, p)| a * (f64::from(k) * x + p).cos())
            .sum()
    }
}

/// A speed profile: `x(t)`, `v(t)`, `a(t)` in closed form.
#[derive(Clone, Copy)]
enum Profile {
    /// `v = v0`.
    Constant(f64),
    /// `v = v0 + dv sin(w t)`.
    Varying(f64, f64, f64),
}

impl Profile {
    fn at(self, t: f64) -> (f64, f64, f64) {
        match self {
            Profile::Constant(v) => (v * t, v, 0.0),
            Profile::Varying(v0, dv, w) => (
                v0 * t + dv / w * (1.0 - (w * t).cos()),
                v0 + dv * (w * t).sin(),
                dv * w * (w * t).cos(),
            ),
        }
    }
}

/// AR(1) noise `e_i = ρ e_{i−1} + σ√(1−ρ²) w_i` (stationary standard deviation `σ`).
fn ar1(seed: u64, n: usize, sigma: f64, rho: f64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let w = Normal::new(0.0, sigma * (1.0 - rho * rho).sqrt()).expect("valid");
    let mut e = Normal::new(0.0, sigma).expect("valid").sample(&mut rng);
    (0..n)
        .map(|_| {
            e = rho * e + w.sample(&mut rng);
            e
        })
        .collect()
}

fn log(truth: &Truth, profile: Profile, n: usize, h: f64, noise: &[f64]) -> Vec<Row> {
    (0..n)
        .map(|i| {
            let t = i as f64 * h;
            let (x, v, a) = profile.at(t);
            let s = v.signum();
            let friction = truth.coulomb * s
                + if s > 0.0 {
                    truth.viscous[0] * v
                } else {
                    truth.viscous[1] * v
                };
            Row {
                t,
                x,
                v: Some(v),
                torque: truth.offset + friction + truth.inertia * a + truth.d(x) + noise[i],
            }
        })
        .collect()
}

fn options(orders: Orders, inertia: Option<f64>) -> Options {
    let mut o = Options::new(Columns::default());
    o.orders = orders;
    o.inertia = inertia;
    o.aec = false;
    o
}

fn covers(ci: [f64; 2], truth: f64) -> bool {
    ci[0] <= truth && truth <= ci[1]
}

fn phase_covers(ci: [f64; 2], truth: f64) -> bool {
    // The truth, moved by whole turns next to the interval's centre.
    let mid = 0.5 * (ci[0] + ci[1]);
    let t = truth + TAU * ((mid - truth) / TAU).round();
    covers(ci, t)
}

fn harmonic(id: &Identification, k: u32) -> model::Harmonic {
    *id.fit
        .harmonics
        .iter()
        .find(|h| h.order == k)
        .unwrap_or_else(|| panic!("order {k} not fitted: {:?}", id.selection.kept))
}

#[test]
fn constant_speed_log_comes_back_within_its_intervals() {
    let truth = Truth {
        harmonics: vec![(3, 0.05, 0.4), (7, 0.02, -1.0), (18, 0.01, 2.5)],
        offset: 0.1,
        coulomb: 0.0,
        viscous: [0.0, 0.0],
        inertia: 0.0,
    };
    let n = 30_000;
    let noise = ar1(7, n, 0.02, 0.9);
    let rows = log(&truth, Profile::Constant(20.0), n, 1e-3, &noise);
    let id = identify_rows(
        rows,
        &options(
            Orders::Auto {
                max_order: 40,
                alpha: 0.01,
            },
            Some(0.0),
        ),
        Path::new("synthetic"),
    )
    .unwrap();
    assert_eq!(
        id.selection.kept,
        vec![3, 7, 18],
        "realistic noise: the true orders"
    );
    for &(k, a, p) in &truth.harmonics {
        let h = harmonic(&id, k);
        assert!(
            covers(h.amplitude_ci, a),
            "order {k}: {:?} vs {a}",
            h.amplitude_ci
        );
        assert!(
            phase_covers(h.phase_ci, p),
            "order {k}: {:?} vs {p}",
            h.phase_ci
        );
    }
    // Largest first.
    assert_eq!(id.fit.harmonics[0].order, 3);
    let o = id.fit.nuisance[0].unwrap();
    assert!(covers(o.ci, truth.offset), "{o:?}");
}

#[test]
fn varying_speed_both_directions_friction_and_inertia_come_back() {
    // v = 2 + 14 sin(0.25 t): turns both ways, so both Coulomb levels and both viscous
    // slopes are determined, and the acceleration determines J.
    let truth = Truth {
        harmonics: vec![(6, 0.04, 1.2), (11, 0.015, -0.3)],
        offset: 0.03,
        coulomb: 0.08,
        viscous: [0.004, 0.006],
        inertia: 0.02,
    };
    let n = 120_000;
    let noise = ar1(11, n, 0.01, 0.7);
    let profile = Profile::Varying(2.0, 14.0, 0.25);
    let rows = log(&truth, profile, n, 1e-3, &noise);
    let id = identify_rows(
        rows,
        &options(Orders::Given(vec![6, 11]), None),
        Path::new("synthetic"),
    )
    .unwrap();
    let f = &id.fit;
    let [o, c, bp, bn, j] = f.nuisance.map(|e| e.expect("determined"));
    assert!(covers(bp.ci, truth.viscous[0]), "{bp:?}");
    assert!(covers(bn.ci, truth.viscous[1]), "{bn:?}");
    assert!(covers(j.ci, truth.inertia), "{j:?}");
    assert!(covers(o.ci, truth.offset), "{o:?}");
    assert!(covers(c.ci, truth.coulomb), "{c:?}");
    for &(k, a, p) in &truth.harmonics {
        let h = harmonic(&id, k);
        assert!(
            covers(h.amplitude_ci, a),
            "order {k}: {:?} vs {a}",
            h.amplitude_ci
        );
        assert!(
            phase_covers(h.phase_ci, p),
            "order {k}: {:?} vs {p}",
            h.phase_ci
        );
    }
    assert!(id.coverage.direction_rows[0] > 0 && id.coverage.direction_rows[1] > 0);
}

#[test]
fn ninety_five_percent_intervals_cover_the_truth_about_95_percent_of_the_time() {
    // Strongly correlated noise (AR(1), ρ = 0.95: the i.i.d. interval would be about
    // six times too narrow) over 150 seeded realisations, four intervals each.
    let truth = Truth {
        harmonics: vec![(2, 0.03, 0.7), (9, 0.02, -2.0)],
        offset: 0.0,
        coulomb: 0.0,
        viscous: [0.0, 0.0],
        inertia: 0.0,
    };
    let n = 12_000;
    let (mut hit, mut total) = (0, 0);
    for seed in 0..150 {
        let noise = ar1(1000 + seed, n, 0.03, 0.95);
        let rows = log(&truth, Profile::Constant(25.0), n, 1e-3, &noise);
        let id = identify_rows(
            rows,
            &options(Orders::Given(vec![2, 9]), Some(0.0)),
            Path::new("s"),
        )
        .unwrap();
        for &(k, a, p) in &truth.harmonics {
            let h = harmonic(&id, k);
            hit += usize::from(covers(h.amplitude_ci, a));
            hit += usize::from(phase_covers(h.phase_ci, p));
            total += 2;
        }
    }
    let rate = hit as f64 / total as f64;
    // 600 intervals: the binomial standard deviation at 95 % is 0.9 %.
    assert!(
        (0.92..=0.975).contains(&rate),
        "coverage {rate} over {total}"
    );
}

#[test]
fn pure_noise_gives_no_harmonics() {
    let truth = Truth {
        harmonics: vec![],
        offset: 0.2,
        coulomb: 0.0,
        viscous: [0.0, 0.0],
        inertia: 0.0,
    };
    let n = 10_000;
    let mut false_positives = 0;
    let seeds = 60;
    for seed in 0..seeds {
        let noise = ar1(5000 + seed, n, 0.05, 0.8);
        let rows = log(&truth, Profile::Constant(15.0), n, 1e-3, &noise);
        let id = identify_rows(
            rows,
            &options(
                Orders::Auto {
                    max_order: 30,
                    alpha: 0.01,
                },
                Some(0.0),
            ),
            Path::new("s"),
        )
        .unwrap();
        if !id.selection.kept.is_empty() {
            false_positives += 1;
        }
    }
    // Family-wise α = 0.01: about 0.6 of 60 expected; 4 would be far in the tail
    // (binomial P(X ≥ 4) ≈ 3·10⁻³).
    assert!(
        false_positives <= 3,
        "{false_positives} of {seeds} noise logs gave harmonics"
    );
}

#[test]
fn binned_fit_matches_the_exact_least_squares_at_60_orders() {
    // The second implementation: the dense normal equations with exact regressors.
    let truth = Truth {
        harmonics: (1..=60)
            .map(|k| (k, 0.01 / f64::from(k).sqrt(), 0.1 * f64::from(k)))
            .collect(),
        offset: 0.05,
        coulomb: 0.0,
        viscous: [0.0, 0.0],
        inertia: 0.0,
    };
    let n = 20_000;
    let noise = ar1(3, n, 0.01, 0.5);
    let profile = Profile::Varying(9.0, 3.0, 0.7);
    let rows = log(&truth, profile, n, 1e-3, &noise);
    let orders: Vec<u32> = (1..=60).collect();
    let id = identify_rows(
        rows.clone(),
        &options(Orders::Given(orders.clone()), Some(0.0)),
        Path::new("s"),
    )
    .unwrap();
    // Dense: columns 1, v (viscous, one direction) and cos/sin of each order, over the
    // rows the accumulator keeps (all but the first and last).
    let inner = &rows[1..rows.len() - 1];
    let p = 2 + 2 * orders.len();
    let x = DMatrix::from_fn(inner.len(), p, |i, j| {
        let r = inner[i];
        match j {
            0 => 1.0,
            1 => r.v.unwrap_or(0.0),
            _ => {
                let k = f64::from(orders[(j - 2) / 2]);
                if (j - 2) % 2 == 0 {
                    (k * r.x).cos()
                } else {
                    (k * r.x).sin()
                }
            }
        }
    });
    let y = DVector::from_fn(inner.len(), |i, _| inner[i].torque);
    let beta = (x.transpose() * &x)
        .cholesky()
        .unwrap()
        .solve(&(x.transpose() * y));
    let mut worst: f64 = 0.0;
    for (i, &k) in orders.iter().enumerate() {
        let h = harmonic(&id, k);
        let err = (h.cos - beta[2 + 2 * i]).hypot(h.sin - beta[3 + 2 * i]);
        worst = worst.max(err);
    }
    // The binning's relative error is below 2·10⁻⁵ of the data's magnitude; the
    // coefficients differ by far less than their standard errors (≈ 3·10⁻⁴ here).
    assert!(worst < 2e-6, "largest coefficient difference {worst}");
    let o = id.fit.nuisance[0].unwrap().value;
    assert!((o - beta[0]).abs() < 1e-5, "{o} vs {}", beta[0]);
}

#[test]
fn exports_round_trip_to_their_quantisation() {
    let truth = Truth {
        harmonics: vec![(12, 0.03, -1.7), (18, 0.043, -1.4), (36, 0.014, -1.8)],
        offset: 0.0,
        coulomb: 0.0,
        viscous: [0.0, 0.0],
        inertia: 0.0,
    };
    let n = 8_000;
    let noise = ar1(9, n, 0.002, 0.0);
    let rows = log(&truth, Profile::Constant(TAU), n, 1e-3, &noise);
    let id = identify_rows(
        rows,
        &options(Orders::Given(vec![12, 18, 36]), Some(0.0)),
        Path::new("s"),
    )
    .unwrap();
    let d = |x: f64| id.disturbance(x);
    // table.csv: exact (shortest round-trip text).
    let table = export::read_table_csv(&export::table_csv(&id.fit, 3600)).unwrap();
    assert_eq!(table.len(), 3600);
    for (x, v) in &table {
        assert_eq!(v.to_bits(), d(*x).to_bits());
    }
    // ODrive: f32.
    let od = export::read_odrive_json(&export::odrive_json(&id.fit, "A")).unwrap();
    assert_eq!(od.len(), export::ODRIVE_ENTRIES);
    for (x, v) in &od {
        assert!(
            (v - d(*x)).abs() <= 1e-7 * d(*x).abs().max(1e-3),
            "{v} vs {}",
            d(*x)
        );
    }
    assert!(
        (od[1].0 - od[0].0 - TAU / 3600.0).abs() < 1e-12 && (od[0].0 - TAU / 7200.0).abs() < 1e-15
    );
    // moteus: int8 times the scale, rounded: within half a step.
    for kt in [1.0, 0.05] {
        let (scale, _) = export::moteus_table(&id.fit, kt);
        let m = export::read_moteus_cfg(&export::moteus_cfg(&id.fit, kt)).unwrap();
        assert_eq!(m.len(), export::MOTEUS_ENTRIES);
        let peak = m.iter().fold(0.0f64, |a, (_, v)| a.max(v.abs()));
        assert!(
            (peak - 127.0 * scale).abs() < 1e-12,
            "the peak uses the full int8 range"
        );
        for (x, v) in &m {
            assert!(
                (v - d(*x) / kt).abs() <= 0.5 * scale * (1.0 + 1e-12),
                "{v} vs {}",
                d(*x) / kt
            );
        }
    }
    // disturbance.toml: the harmonics, exactly, with the plant's sign.
    let back =
        export::read_disturbance_toml(&export::disturbance_toml(&id.fit, "A", "s"), 720).unwrap();
    for (x, v) in &back {
        assert!((v - d(*x)).abs() < 1e-12, "{v} vs {}", d(*x));
    }
    // The C header holds the same floats as the table.
    let h = export::c_header(&id.fit, 16, "A", "s");
    let values: Vec<f32> = h
        .lines()
        .filter_map(|l| l.trim().strip_suffix("f,"))
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(values.len(), 16);
    for (i, v) in values.iter().enumerate() {
        assert_eq!(*v, d(TAU * i as f64 / 16.0) as f32);
    }
    // Readers refuse what is not their format.
    assert!(export::read_table_csv("x,y\n1,2\n").is_err());
    assert!(export::read_moteus_cfg("conf set motor.cogging_dq_scale 0.1\n").is_err());
    assert!(export::read_odrive_json("{\"cogging_map\": [1, 2]}").is_err());
}

#[test]
fn too_many_orders_for_the_data_is_refused() {
    // Forty distinct angles cannot carry orders up to 30 (61 columns).
    let rows: Vec<Row> = (0..4000)
        .map(|i| {
            let x = TAU * f64::from((i % 40) as u16) / 40.0 + TAU * f64::from((i / 40) as u16);
            Row {
                t: f64::from(i as u16) * 1e-3,
                x,
                v: Some(0.0),
                torque: x.cos(),
            }
        })
        .collect();
    let e = identify_rows(
        rows,
        &options(
            Orders::Auto {
                max_order: 30,
                alpha: 0.01,
            },
            Some(0.0),
        ),
        Path::new("s"),
    )
    .unwrap_err();
    assert!(e.to_string().contains("too many orders"), "{e}");
}
