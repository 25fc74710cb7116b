//! The AEC paper's diagnostic: its adaptive observer run offline over the log, a second
//! estimate of the disturbance that does not assume which orders are present.
//!
//! Canudas de Wit & Praly's compensator in predictor mode (`s = 0`) only observes: its
//! internal model `dz1/dt = v θ z2`, `dz2/dt = −v z1` learns `θ̂ → ω²` for a disturbance
//! `Λ cos(ωx + Φ)` and `ẑ1 → d`. Offline, the observer's eq. (27) must see the command
//! the plant actually got, so after each sample the state's held command is set to the
//! logged torque less the fitted offset and friction, `u_obs = y − o − c s − b_± v`
//! (the paper's friction feedforward is likewise kept out of the observer, eq. (42)).
//! `J` is the given inertia or, if it was estimated significantly above zero, the
//! estimate; without it the diagnostic is skipped.
//!
//! In the simulator's convention `J dv/dt = u + d_plant`, `ẑ1` estimates `d_plant`,
//! which is `−d(x)` of the fit (see the module docs of [`super`]); the report compares
//! `−ẑ1` with `d(x)`. With several orders the single-sinusoid model settles near the
//! dominant one: `√θ̂` is then that order.
//!
//! The gains are the paper's simulation values (`J = 0.0022`, `k0 = 1`, `k1 = 5`,
//! `γ = 5` for `Λ = 0.1`, `ω = 0.2` at `v = 20` rad/s, a disturbance of 4 rad/s) scaled
//! to this log: time by `σ = Ω/4` with `Ω = k_dom |v̄|` the dominant order's frequency,
//! `k0 ∝ Jσ`, `k1 ∝ Jσ²` (the observer's roots move with `σ`), and `γ` so that the
//! adaptation's relative rate `γ v Λ²/ω³` also scales with `σ`. The sample time is each
//! row's own interval; RK4 substeps keep the fastest observer root inside the stability
//! region with margin (`ρ h / m ≤ 1`).
//!
//! What it does (tests in `tests/identify_closed_loop.rs`): on a simulated PI log with
//! one order and a noise-free velocity, `√θ̂ = 4.00` for order 4 and `−ẑ1` follows `d(x)`
//! with correlation 0.9999. With 0.005 rad/s of noise on the velocity `ẑ1` still follows
//! (0.9998) but `θ̂` wanders (`√θ̂` = 3.7, 4.6, 2.9 after 30, 60, 90 s): the adaptation
//! law's `v²` terms and the loop's reaction to the noise bias it. On the real ODRI speed
//! log it diverges (after 1.7 s with anticogging off, 3.4 s with orders up to 200 in the
//! fit, 29 s with it on: the compensator refuses the step whose state would not be
//! finite, which is read here as the divergence; a ten times smaller
//! `γ` runs but locks onto order ≈ 75): the single-sinusoid observer needs a cleaner
//! signal than a current with broadband content and a shaft that nearly stalls. The
//! least-squares fit is the estimate to use; the observer is a check when it agrees.

use super::model::Fit;
use super::samples::AecRow;
use eccentric::aec::{AecConfig, AecParams, AecState};
use eccentric::fault::FaultKind;
use eccentric::{Compensator, Measurement, Mode, Setpoint, VelocityInput};

/// The AEC observer's result.
#[derive(Debug, Clone, PartialEq)]
pub struct AecDiagnostic {
    /// Final `θ̂` (estimate of `ω²`, `ω` in cycles per revolution).
    pub theta_hat: f64,
    /// `√θ̂`: the order the observer locked on.
    pub order: f64,
    /// RMS of `−ẑ1` over the last half of the rows.
    pub z1_rms: f64,
    /// RMS of the fit's `d(x)` over the same rows.
    pub fit_rms: f64,
    /// Correlation of `−ẑ1` with `d(x)` over the same rows.
    pub correlation: f64,
    /// Rows the observer ran over.
    pub rows: usize,
    /// The inertia used (unit of torque · s²/rad).
    pub inertia: f64,
    /// `k0`, `k1`, `γ` used.
    pub gains: [f64; 3],
    /// RK4 substeps per row.
    pub substeps: u32,
}

/// Runs the observer over `rows` with inertia `j` and the fit's friction; `None` with
/// the reason if it cannot run.
pub fn run(rows: &[AecRow], fit: &Fit, j: f64) -> Result<AecDiagnostic, String> {
    let dominant = fit
        .harmonics
        .iter()
        .max_by(|a, b| a.amplitude.total_cmp(&b.amplitude))
        .ok_or("no order was identified")?;
    let speed = rows.iter().map(|r| f64::from(r.v).abs()).sum::<f64>() / rows.len().max(1) as f64;
    let turns = rows
        .windows(2)
        .map(|w| (w[1].x - w[0].x).abs())
        .sum::<f64>()
        / std::f64::consts::TAU;
    if rows.len() < 100 || turns < 3.0 || speed <= 0.0 {
        return Err(format!(
            "the observer needs the shaft to turn (at least 3 revolutions of travel); these rows turn {turns:.2}"
        ));
    }
    let k = f64::from(dominant.order);
    let omega = k * speed;
    let sigma = omega / 4.0;
    let jp = 0.0022;
    let k0 = 1.0 * (j / jp) * sigma;
    let k1 = 5.0 * (j / jp) * sigma * sigma;
    let gamma =
        5.0 * sigma * (20.0 / speed) * (0.1 / dominant.amplitude).powi(2) * (k / 0.2).powi(3);
    // Fastest root of λ² + (k0/J)λ + k1/J.
    let (a, b) = (k0 / j, k1 / j);
    let disc = a * a - 4.0 * b;
    let rho = if disc >= 0.0 {
        (a + disc.sqrt()) / 2.0
    } else {
        b.sqrt()
    };
    let hmax = rows.windows(2).map(|w| w[1].t - w[0].t).fold(0.0, f64::max);
    let substeps = (rho * hmax).ceil().clamp(1.0, 1000.0) as u32;
    let offset = |i: usize| fit.nuisance[i].map_or(0.0, |e| e.value);
    let u_obs = |r: &AecRow| {
        let v = f64::from(r.v);
        let s = f64::from(r.dir);
        f64::from(r.torque)
            - offset(0)
            - offset(1) * s
            - if s > 0.0 { offset(2) * v } else { 0.0 }
            - if s < 0.0 { offset(3) * v } else { 0.0 }
    };
    let mut state = AecState::new(0.0);
    state.mode = Mode::Predictor;
    let make = |h: f64| {
        AecConfig::new(AecParams {
            inertia: j,
            kv: k0,
            k0,
            k1,
            gamma,
            sample_time: h,
            substeps,
        })
        .map_err(|e| format!("the scaled gains are invalid: {e}"))
    };
    // The configuration for each row's interval, rebuilt only when the interval changes.
    let (mut hc, mut c) = (hmax, make(hmax)?);
    let half = rows.len() / 2;
    let (mut zz, mut dd, mut zd) = (0.0, 0.0, 0.0);
    for (i, r) in rows.iter().enumerate() {
        let h = if i == 0 { hmax } else { r.t - rows[i - 1].t };
        if (hc - h).abs() > 1e-12 * h {
            (hc, c) = (h, make(h)?);
        }
        let v = f64::from(r.v);
        c.update(
            &mut state,
            VelocityInput::new(
                Setpoint {
                    velocity: v,
                    acceleration: 0.0,
                },
                Measurement {
                    position: r.x,
                    velocity: v,
                },
            ),
        );
        // The observer integrates the next interval with the command the plant got.
        state.last_command = u_obs(r);
        // The compensator refuses a step whose state would not be finite and holds the
        // last one (issue 11), so its state stays finite: offline, that refusal is the
        // observer diverging. A refused input (out of range, a jump) is reported as
        // such: the estimate would be of a held state.
        match (state.fault.active, state.fault.last_kind) {
            (true, Some(FaultKind::Result)) => {
                return Err(format!("the observer diverged at t = {} s", r.t));
            }
            (true, Some(kind)) => {
                return Err(format!(
                    "the observer refused the sample at t = {} s ({kind:?})",
                    r.t
                ));
            }
            _ => {}
        }
        if i >= half {
            let z = -state.z1_hat;
            let d = fit.disturbance(r.x);
            zz += z * z;
            dd += d * d;
            zd += z * d;
        }
    }
    let n = (rows.len() - half) as f64;
    Ok(AecDiagnostic {
        theta_hat: state.theta_hat,
        order: state.theta_hat.max(0.0).sqrt(),
        z1_rms: (zz / n).sqrt(),
        fit_rms: (dd / n).sqrt(),
        correlation: if zz > 0.0 && dd > 0.0 {
            zd / (zz * dd).sqrt()
        } else {
            0.0
        },
        rows: rows.len(),
        inertia: j,
        gains: [k0, k1, gamma],
        substeps,
    })
}
