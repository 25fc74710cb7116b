//! From logged rows to the model's columns: derivatives, direction of motion, and the
//! one-pass accumulation of the sufficient statistics.
//!
//! * **Velocity and acceleration.** Central differences over each row's neighbours
//!   (non-uniform steps allowed): `a_i = (v_{i+1} − v_{i−1})/(t_{i+1} − t_{i−1})`, and
//!   without a velocity column `v_i` likewise from the angle and `a_i` from the
//!   three-point second difference. The first and last row of each run of consecutive
//!   selected rows have no such neighbours and are left out.
//! * **Direction** `s_i`: the sign of the logged velocity where the log has a velocity
//!   column and it is not zero (the sign Coulomb friction follows); otherwise the sign of
//!   the last movement larger than `band` (hysteresis on the angle, so that encoder
//!   jitter at a standstill does not toggle it; 0 until the shaft has first moved that
//!   far). At a held position (a quasi-static map, whose velocity column is zero) it is
//!   the direction the shaft last came from, which sets the sign of static friction.
//! * **Columns** `z = [1, s, v̄·[s > 0], v̄·[s < 0], a]`; with the inertia given, `J a` is
//!   subtracted from the torque instead of fitted.
//! * **Closed-loop bias.** A speed loop's command reacts to the noise of the velocity it
//!   measured at that very sample (`u_k ∋ −k_p n_k`); regressing the command on `v_k`
//!   would pull the viscous coefficient towards `−k_p`, and with it steal from the
//!   harmonics the part of the speed ripple it multiplies (8 % of the amplitude in the
//!   PI test). So the friction columns use `v̄_k = (v_{k−1} + v_{k+1})/2` (a smooth
//!   velocity to `O(h²)`, without `n_k`), and the acceleration `(v_{k+1} − v_{k−1})/(2h)`
//!   does not contain `n_k` either. A drive that filters its velocity over several
//!   samples still leaves some of that correlation.

use super::moments::{Bins, Blocks, Exact, FINE_BITS, Moments, NUISANCE};
use std::f64::consts::TAU;

/// One row as read from the log, in SI units (`torque` after the torque constant).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Time (s).
    pub t: f64,
    /// Unwrapped angle (rad).
    pub x: f64,
    /// Velocity column (rad/s), if the log has one.
    pub v: Option<f64>,
    /// Torque (unit of the torque column times the torque constant).
    pub torque: f64,
}

/// A row kept for the AEC diagnostic (which needs the rows in order after the fit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AecRow {
    /// Time (s).
    pub t: f64,
    /// Angle (rad).
    pub x: f64,
    /// Velocity (rad/s).
    pub v: f32,
    /// Torque.
    pub torque: f32,
    /// Direction of motion.
    pub dir: i8,
}

/// What the accumulator saw besides the moments.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coverage {
    /// Rows accumulated.
    pub rows: u64,
    /// Smallest and largest angle (rad).
    pub x_range: [f64; 2],
    /// First and last time (s).
    pub t_range: [f64; 2],
    /// Mean of `|v|` (rad/s).
    pub mean_speed: f64,
    /// Rows moving forward and backward.
    pub direction_rows: [u64; 2],
}

impl Coverage {
    /// Revolutions spanned: `(max x − min x) / 2π`.
    pub fn revolutions(&self) -> f64 {
        if self.rows == 0 {
            0.0
        } else {
            (self.x_range[1] - self.x_range[0]) / TAU
        }
    }
}

/// Everything one pass collects.
pub struct Collected {
    /// Moments of all rows (fine bins).
    pub total: Moments,
    /// Moments of consecutive blocks (coarse bins).
    pub blocks: Vec<Moments>,
    /// The fine bins, for the folded plot.
    pub bins: Bins,
    /// Rows kept for the AEC diagnostic (the first ones, up to the cap).
    pub aec_rows: Vec<AecRow>,
    /// Coverage.
    pub coverage: Coverage,
    /// The speed ripple by order: `2|Σ (v_i − v̄) e^{ikx_i}|/N` for `k = 1 … K`, the
    /// amplitude of order `k` in the velocity (rad/s), from coarse bins.
    pub speed_ripple: Vec<f64>,
}

/// Accumulates rows of one selection.
pub struct Accumulator {
    kmax: usize,
    inertia: Option<f64>,
    band: f64,
    bins: Bins,
    blocks: Blocks,
    speed: Bins,
    window: [Option<Row>; 2],
    dir: f64,
    hi: f64,
    lo: f64,
    aec_cap: usize,
    aec_rows: Vec<AecRow>,
    rows: u64,
    x_range: [f64; 2],
    t_range: [f64; 2],
    speed_sum: f64,
    direction_rows: [u64; 2],
}

impl Accumulator {
    /// An accumulator for orders up to `kmax`, with the inertia given or not, the
    /// direction hysteresis `band` (rad), keeping up to `aec_cap` rows for the AEC.
    pub fn new(kmax: usize, inertia: Option<f64>, band: f64, aec_cap: usize) -> Self {
        Self {
            kmax,
            inertia,
            band,
            bins: Bins::new(FINE_BITS),
            blocks: Blocks::new(kmax),
            speed: Bins::new(super::moments::COARSE_BITS),
            window: [None, None],
            dir: 0.0,
            hi: f64::NEG_INFINITY,
            lo: f64::INFINITY,
            aec_cap,
            aec_rows: Vec::new(),
            rows: 0,
            x_range: [f64::INFINITY, f64::NEG_INFINITY],
            t_range: [f64::INFINITY, f64::NEG_INFINITY],
            speed_sum: 0.0,
            direction_rows: [0, 0],
        }
    }

    /// Ends a run of consecutive rows: the next row does not neighbour the last one.
    pub fn break_run(&mut self) {
        self.window = [None, None];
    }

    /// Adds the next row of the run.
    #[inline]
    pub fn push(&mut self, next: Row) {
        if let [Some(prev), Some(cur)] = self.window {
            self.emit(&prev, &cur, &next);
        }
        self.window = [self.window[1], Some(next)];
    }

    #[inline]
    fn emit(&mut self, prev: &Row, cur: &Row, next: &Row) {
        let dt = next.t - prev.t;
        // `vf` is the velocity of the friction columns: the neighbours' mean, so that the
        // noise of this sample's measurement, which a speed loop's command reacts to
        // (through k_p), does not enter them (see the module docs).
        let (v, vf, a) = match (prev.v, cur.v, next.v) {
            (Some(v0), Some(v1), Some(v2)) => (v1, 0.5 * (v0 + v2), (v2 - v0) / dt),
            _ => {
                let s0 = (cur.x - prev.x) / (cur.t - prev.t);
                let s1 = (next.x - cur.x) / (next.t - cur.t);
                let v = (next.x - prev.x) / dt;
                (v, v, 2.0 * (s1 - s0) / dt)
            }
        };
        let x = cur.x;
        // Direction: the sign of a logged, nonzero velocity; else (no velocity column,
        // or a held position) the angle's hysteresis.
        self.hi = self.hi.max(x);
        self.lo = self.lo.min(x);
        let logged = cur.v.filter(|v| *v != 0.0);
        if let Some(v) = logged {
            if v.signum() != self.dir {
                self.dir = v.signum();
                self.hi = x;
                self.lo = x;
            }
        } else if self.dir >= 0.0 && x < self.hi - self.band {
            self.dir = -1.0;
            self.hi = x;
            self.lo = x;
        } else if self.dir <= 0.0 && x > self.lo + self.band {
            self.dir = 1.0;
            self.hi = x;
            self.lo = x;
        }
        let s = self.dir;
        let z = [
            1.0,
            s,
            if s > 0.0 { vf } else { 0.0 },
            if s < 0.0 { vf } else { 0.0 },
            if self.inertia.is_some() { 0.0 } else { a },
        ];
        let y = cur.torque - self.inertia.map_or(0.0, |j| j * a);
        // x mod 2π without fmod (slow); the bins clamp the rounding at 2π.
        let xw = (x - TAU * (x / TAU).floor()).max(0.0);
        self.bins.add(xw, y, &z);
        self.blocks.add(xw, y, &z);
        self.speed.add(xw, v, &[0.0; NUISANCE]);
        if self.aec_rows.len() < self.aec_cap {
            self.aec_rows.push(AecRow {
                t: cur.t,
                x,
                v: v as f32,
                torque: cur.torque as f32,
                dir: s as i8,
            });
        }
        self.rows += 1;
        self.x_range = [self.x_range[0].min(x), self.x_range[1].max(x)];
        self.t_range = [self.t_range[0].min(cur.t), self.t_range[1].max(cur.t)];
        self.speed_sum += v.abs();
        if s > 0.0 {
            self.direction_rows[0] += 1;
        } else if s < 0.0 {
            self.direction_rows[1] += 1;
        }
    }

    /// Rows accumulated so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// The statistics of everything pushed.
    pub fn finish(mut self) -> Collected {
        let blocks = self.blocks.finish();
        let mut exact = Exact::default();
        for b in &blocks {
            exact.merge(&b.exact);
        }
        let total = Moments {
            spectra: self.bins.spectra(self.kmax),
            exact,
        };
        let coverage = Coverage {
            rows: self.rows,
            x_range: self.x_range,
            t_range: self.t_range,
            mean_speed: if self.rows > 0 {
                self.speed_sum / self.rows as f64
            } else {
                0.0
            },
            direction_rows: self.direction_rows,
        };
        let sv = self.speed.spectra(self.kmax);
        let n = sv.n[0].re;
        let mean = if n > 0.0 { sv.y[0].re / n } else { 0.0 };
        let speed_ripple = (1..=self.kmax)
            .map(|k| {
                if n > 0.0 {
                    2.0 * (sv.y[k] - sv.n[k] * mean).norm() / n
                } else {
                    0.0
                }
            })
            .collect();
        Collected {
            speed_ripple,
            total,
            blocks,
            bins: self.bins,
            aec_rows: self.aec_rows,
            coverage,
        }
    }
}

/// Which nuisance columns the fit should try, from what the log covers: the Coulomb
/// term only when both directions occur, each viscous term only when its direction
/// occurs, the acceleration only when the inertia is not given.
pub fn nuisance_candidates(coverage: &Coverage, inertia_given: bool) -> [bool; NUISANCE] {
    let [fwd, back] = coverage.direction_rows;
    [true, fwd > 0 && back > 0, fwd > 0, back > 0, !inertia_given]
}
