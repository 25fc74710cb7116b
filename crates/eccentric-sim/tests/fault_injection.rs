//! Fault injection in the laboratory (issue 11): each compensator of the shipped
//! scenarios, made robust by its plausibility check and bounded adaptation, runs through
//! an encoder glitch, a dropout, NaN measurements and a saturated sensor; the faulty run
//! is compared with the fault-free run of the same compensator and the recovery time
//! measured. The numbers are in docs/robustness.md.
//!
//! The checks are set from the fault-free run, as a drive's commissioning would: the
//! plausible range is ±10 times the largest measured value, the largest rate 10 times the
//! largest change between two samples divided by the sample period.
//!
//! Recovery: with `u_c` the fault-free command and `u_f` the faulty one, each averaged
//! over the last 20 samples (the encoder's quantisation noise, which any perturbation
//! reshuffles, is not a failure to recover), the run has recovered at the first sample
//! after which `|u_f − u_c| ≤ 0.01 max |u_c|` to the end of the run (the maximum over the
//! samples after the fault); the recovery time is from the end of the fault to that
//! sample.

use eccentric::friction::{FrictionCompensated, FrictionCompensatedState};
use eccentric::pi::PiState;
use eccentric::repetitive::RepetitiveState;
use eccentric::{Plausibility, PlausibilityParams};
use eccentric_design::afc::SampledAfc;
use eccentric_sim::controller::{Adapted, Controller, Sample, Trigger, afc_controller};
use eccentric_sim::scenario::{ControllerKind, Scenario};
use eccentric_sim::simulate::simulate;
use eccentric_sim::trace::ColumnSpec;
use std::path::Path;

/// What is corrupted, and how (over the fault's window, but the glitch).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fault {
    /// The window's first sample off by this much (an encoder miscount).
    Glitch(f64),
    /// The last value before the fault repeated (a lost sample stream).
    Dropout,
    /// NaN.
    Nan,
    /// Pinned at this value (a saturated sensor).
    Saturated(f64),
}

/// A controller whose measured velocity (or output, for the AFC) is corrupted over
/// `[from, to)`.
struct Faulty {
    inner: Box<dyn Controller>,
    fault: Option<Fault>,
    from: f64,
    to: f64,
    output: bool,
    before: Option<f64>,
    /// Whether the one-sample glitch has been applied.
    glitched: bool,
}

impl Controller for Faulty {
    fn update(&mut self, sample: &Sample) -> f64 {
        let mut s = *sample;
        let value = if self.output {
            &mut s.output
        } else {
            &mut s.measurement.velocity
        };
        let during = s.t >= self.from && s.t < self.to;
        if !during {
            self.before = Some(*value);
        }
        if let (Some(fault), true) = (self.fault, during) {
            *value = match fault {
                // An encoder miscount spoils one sample only.
                Fault::Glitch(d) if !self.glitched => {
                    self.glitched = true;
                    *value + d
                }
                Fault::Glitch(_) => *value,
                Fault::Dropout => self.before.unwrap_or(*value),
                Fault::Nan => f64::NAN,
                Fault::Saturated(rail) => rail,
            };
        }
        self.inner.update(&s)
    }
    fn trigger(&self) -> Trigger {
        self.inner.trigger()
    }
    fn telemetry_columns(&self) -> &[ColumnSpec] {
        self.inner.telemetry_columns()
    }
    fn telemetry(&self, out: &mut [f64]) {
        self.inner.telemetry(out)
    }
}

fn scenario(name: &str, duration: Option<(&str, &str)>) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name);
    let text = std::fs::read_to_string(&path).unwrap();
    // The metrics windows are the reproductions', not this test's.
    let text = &text[..text.find("[metrics]").unwrap_or(text.len())];
    let text = match duration {
        Some((from, to)) => text.replace(from, to),
        None => text.to_string(),
    };
    Scenario::from_toml(&text, &path).unwrap()
}

/// The plausibility check set from a fault-free run's column (see the module docs).
fn calibrated(values: &[f64], h: f64, angle_triggered: bool) -> Plausibility<f64> {
    let peak = values.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let step = values
        .windows(2)
        .fold(0.0f64, |m, w| m.max((w[1] - w[0]).abs()));
    let (min, max) = if angle_triggered {
        (0.0, 10.0 * peak)
    } else {
        (-10.0 * peak, 10.0 * peak)
    };
    Plausibility::new(PlausibilityParams {
        min,
        max,
        max_rate: 10.0 * step.max(1e-3 * peak) / h,
    })
    .unwrap()
}

/// The compensator `kind` with the check `p` and its bounded adaptation.
fn robust(kind: &ControllerKind, p: Plausibility<f64>) -> Box<dyn Controller> {
    match kind {
        ControllerKind::Aec {
            config,
            initial,
            compensate_after,
        } => Box::new(
            Adapted::new(
                config
                    .with_plausibility(p)
                    .with_theta_range(0.0, 1.0)
                    .unwrap(),
                *initial,
            )
            .compensating_after(*compensate_after),
        ),
        ControllerKind::WithFrictionFeedforward { inner, feedforward } => match &**inner {
            ControllerKind::Pi { config } => Box::new(Adapted::new(
                FrictionCompensated::new(config.with_plausibility(p), *feedforward).unwrap(),
                FrictionCompensatedState::new(PiState::default()),
            )),
            ControllerKind::Aec {
                config,
                initial,
                compensate_after,
            } => Box::new(
                Adapted::new(
                    FrictionCompensated::new(
                        config
                            .with_plausibility(p)
                            .with_theta_range(0.0, 1.0)
                            .unwrap(),
                        *feedforward,
                    )
                    .unwrap(),
                    FrictionCompensatedState::new(*initial),
                )
                .compensating_after(*compensate_after),
            ),
            _ => unreachable!("the shipped feedforwards wrap a PI or an AEC"),
        },
        ControllerKind::Afc { sampled, .. } => afc_controller(&SampledAfc {
            config: sampled
                .config
                .with_plausibility(p)
                .with_theta_bound(1e3)
                .unwrap(),
            ..(**sampled).clone()
        }),
        ControllerKind::Repetitive {
            config,
            stall_timeout,
            ..
        } => {
            let c = config.clone().with_plausibility(p);
            let state = RepetitiveState::new(&c, vec![0.0; c.state_len()]).unwrap();
            Box::new(Adapted::new(c, state).with_stall_timeout(*stall_timeout))
        }
        // The incumbent and the multi-harmonic AFC take the check through the
        // scenario's own builder (the composition refuses a sample before its PI sees it).
        ControllerKind::LookupTable { .. } | ControllerKind::HarmonicAfc { .. } => kind
            .clone()
            .with_plausibility(p)
            .expect("both read the speed")
            .build(),
        _ => unreachable!("not a compensator of this test"),
    }
}

/// The command averaged over the last `SMOOTH` samples: the rig's encoder quantises the
/// velocity, and a perturbation reshuffles which counts the two runs see, a difference
/// of noise that is not a failure to recover.
const SMOOTH: usize = 20;

fn smooth(u: &[f64]) -> Vec<f64> {
    (0..u.len())
        .map(|k| {
            let w = &u[k.saturating_sub(SMOOTH - 1)..=k];
            w.iter().sum::<f64>() / w.len() as f64
        })
        .collect()
}

/// Runs controller `name` of `s` fault-free and with each fault over `[from, from +
/// length)`; returns, per fault, the recovery time (s) and whether every command was
/// finite.
fn recovery_times(
    s: &Scenario,
    name: &str,
    output: bool,
    from: f64,
    length: f64,
) -> Vec<(Fault, f64)> {
    recovery_times_of(s, name, output, from, length, true, false)
}

/// [`recovery_times`], with the compensator `protected` by its check and bounds, or as
/// the scenario builds it (only non-finite values refused); `by_angle` compares the
/// faulty run's command with the clean run's at the same shaft angle rather than at the
/// same instant (for a shaft that turns one way only): a fault that delays the shaft by
/// `δx` shifts every later command of a position-periodic compensation by `δx`, which is
/// not a failure to recover (on the cogging rotor, a 20 ms NaN leaves `δx` = 8e-4 rad and
/// the same speed error to four digits, but 2 % of the command at the same instant).
fn recovery_times_of(
    s: &Scenario,
    name: &str,
    output: bool,
    from: f64,
    length: f64,
    protected: bool,
    by_angle: bool,
) -> Vec<(Fault, f64)> {
    let spec = s.controller(name).unwrap();
    let h = s.simulation.sample_time;
    // Calibrate on a fault-free run of the scenario's own compensator.
    let base = s.run_one(spec);
    let column = if output { "y" } else { "velocity" };
    let angle = matches!(spec.kind, ControllerKind::Repetitive { .. });
    let values = base.trace.column(column).unwrap();
    let h_sample = if angle {
        // The angle samples' shortest interval.
        base.trace
            .t()
            .windows(2)
            .fold(f64::INFINITY, |m, w| m.min(w[1] - w[0]))
    } else {
        h
    };
    let check = calibrated(values, h_sample, angle);
    let range = check.params().max;
    let run = |fault: Option<Fault>| {
        let mut c = Faulty {
            inner: if protected {
                robust(&spec.kind, check)
            } else {
                spec.kind.build()
            },
            fault,
            from,
            to: from + length,
            output,
            before: None,
            glitched: false,
        };
        let r = simulate(
            s.plant.plant(),
            &s.reference,
            s.sensor,
            &mut c,
            &s.simulation,
        );
        assert!(
            r.stop.is_none() || !protected,
            "{name} {fault:?}: {:?}",
            r.stop
        );
        r.trace
    };
    let clean = run(None);
    let faults = [
        Fault::Glitch(0.5 * range),
        Fault::Dropout,
        Fault::Nan,
        Fault::Saturated(1.5 * range),
    ];
    faults
        .into_iter()
        .map(|fault| {
            let f = run(Some(fault));
            let finite = f.column("u").unwrap().iter().all(|u| u.is_finite());
            assert!(finite || !protected, "{name} {fault:?}");
            let clean_u = clean.column("u").unwrap();
            let aligned: Vec<f64> = if by_angle {
                let (xc, xf) = (
                    clean.column("position").unwrap(),
                    f.column("position").unwrap(),
                );
                xf.iter()
                    .map(|&x| {
                        let i = xc.partition_point(|&p| p < x).clamp(1, xc.len() - 1);
                        let w = (x - xc[i - 1]) / (xc[i] - xc[i - 1]);
                        clean_u[i - 1] + w.clamp(0.0, 1.0) * (clean_u[i] - clean_u[i - 1])
                    })
                    .collect()
            } else {
                clean_u.to_vec()
            };
            let (uc, uf) = (smooth(&aligned), smooth(f.column("u").unwrap()));
            let t = f.t();
            let n = uc.len().min(uf.len());
            let Some(end) = t[..n].iter().position(|&tk| tk >= from + length) else {
                return (fault, f64::INFINITY);
            };
            let scale = uc[end..n].iter().fold(0.0f64, |m, u| m.max(u.abs()));
            let last_bad = (end..n)
                .rev()
                .find(|&k| (uf[k] - uc[k]).abs() > 0.01 * scale);
            let time = match last_bad {
                None => 0.0,
                Some(k) if k + 1 < n => t[k + 1] - t[end],
                Some(_) => f64::INFINITY,
            };
            let how = if protected { "protected" } else { "as shipped" };
            println!(
                "{name} ({how}): {fault:?} for {length} s at {from} s: recovered in {time:.4} s"
            );
            (fault, time)
        })
        .collect()
}

#[test]
fn aec_recovers_from_every_fault() {
    let s = scenario("aec-simulation.toml", None);
    for (fault, t) in recovery_times(&s, "aec", false, 7.0, 0.02) {
        assert!(t <= 1.0, "{fault:?}: {t} s");
    }
    // The test can fail: as shipped (only non-finite values refused) the glitch and the
    // saturated sensor enter the observer and the command is still off at the end.
    for (fault, t) in recovery_times_of(&s, "aec", false, 7.0, 0.02, false, false) {
        if matches!(fault, Fault::Glitch(_) | Fault::Saturated(_)) {
            assert!(t > 1.0, "{fault:?}: {t} s unprotected");
        }
    }
}

#[test]
fn pi_and_aec_with_friction_feedforward_recover_on_the_rig() {
    let s = scenario(
        "aec-rig-table2-vd2.toml",
        Some(("duration = 40.0", "duration = 14.0")),
    );
    for name in ["pi", "aec"] {
        for (fault, t) in recovery_times(&s, name, false, 12.0, 0.02) {
            assert!(t <= 1.5, "{name} {fault:?}: {t} s");
        }
    }
}

#[test]
fn afc_recovers_from_every_fault() {
    let s = scenario(
        "afc-fig11.toml",
        Some(("duration = 30.0", "duration = 12.0")),
    );
    for (fault, t) in recovery_times(&s, "augmented_error", true, 10.0, 0.02) {
        assert!(t <= 1.5, "{fault:?}: {t} s");
    }
}

#[test]
fn repetitive_recovers_from_every_fault() {
    let s = scenario("rep-fig3.toml", None);
    for (fault, t) in recovery_times(&s, "nonlinear", false, 5.0, 0.02) {
        assert!(t <= 3.0, "{fault:?}: {t} s");
    }
}

/// The cogging rotor of the suite (three orders at 10 rad/s, a 50 rad/s PI), with the
/// incumbent reading an exact table from a file and the harmonic AFC.
const COGGING: &str = r#"name = "cogging-faults"
[simulation]
duration = 8.0
sample_time = 0.001
substeps = 4
[plant]
type = "rigid"
inertia = 0.0022
[disturbance]
frequency = 1.0
orders = [12, 18, 36]
harmonics = [
  { amplitude = 0.02, phase = 0.3 },
  { amplitude = 0.01, phase = -1.1 },
  { amplitude = 0.005, phase = 2.0 },
]
[reference]
type = "constant"
value = 10.0
[[controller]]
name = "pi"
type = "pi"
kp = 0.11
ki = 0.88
[[controller]]
name = "table"
type = "lookup_table"
calibration = "file"
table = "table.csv"
interpolation = "linear"
[[controller]]
name = "harmonic-afc"
type = "harmonic_afc"
orders = [12, 18, 36]
gain = 8.0
gain_per_radian = 2.0
kp = 0.11
ki = 0.88
"#;

#[test]
fn lookup_table_and_harmonic_afc_recover_from_every_fault() {
    let dir = tempfile::tempdir().unwrap();
    // The feedforward that cancels the plant's disturbance: minus it, at 3600 angles.
    let terms = [(12.0, 0.02, 0.3), (18.0, 0.01, -1.1), (36.0, 0.005, 2.0)];
    let mut table = String::from("angle,value\n");
    for i in 0..3600 {
        let x = std::f64::consts::TAU * f64::from(i) / 3600.0;
        let d: f64 = terms.iter().map(|(k, a, p)| a * (k * x + p).cos()).sum();
        table.push_str(&format!("{x},{}\n", -d));
    }
    std::fs::write(dir.path().join("table.csv"), table).unwrap();
    let path = dir.path().join("cogging.toml");
    let s = Scenario::from_toml(COGGING, &path).unwrap();
    for name in ["table", "harmonic-afc"] {
        for (fault, t) in recovery_times_of(&s, name, false, 4.0, 0.02, true, true) {
            assert!(t <= 1.5, "{name} {fault:?}: {t} s");
        }
    }
}
