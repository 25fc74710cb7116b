//! Against another log: this identification's harmonics beside those of an earlier
//! `identify.json` (the quasi-static map of the same motor, say, or the same machine a
//! month ago), order by order.
//!
//! The question a drive engineer asks of two logs is whether they see the same cogging:
//! the same orders, the same amplitudes and phases. For each order in either fit (the
//! orders its rule kept, or those given with `--orders`), [`against`] gives the two amplitudes with their intervals, their ratio, the
//! phase difference wrapped to `(−π, π]`, and whether the two amplitude intervals
//! overlap (a difference that the two fits' own uncertainty does not explain when they
//! do not). The phases compare only if both logs share the encoder's zero and the sign
//! of the angle; the units only if both used the same torque constant (the reference's
//! unit is reported beside).

use super::model::Fit;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// One harmonic of the reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceHarmonic {
    /// Cycles per revolution.
    pub order: u32,
    /// `A_k`.
    pub amplitude: f64,
    /// Its confidence interval.
    pub amplitude_ci: [f64; 2],
    /// `φ_k` (rad).
    pub phase: f64,
}

/// An earlier identification, read from its `identify.json`.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// The file it was read from.
    pub path: PathBuf,
    /// The log it identified (`source`), if recorded.
    pub source: Option<String>,
    /// Its unit (`unit`), if recorded.
    pub unit: Option<String>,
    /// Its harmonics, as listed (largest first).
    pub harmonics: Vec<ReferenceHarmonic>,
}

/// An order of either identification, with the other's value where it has one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrderAgainst {
    /// Cycles per revolution.
    pub order: u32,
    /// `(A_k, interval, φ_k)` in this identification, if its fit has the order.
    pub here: Option<(f64, [f64; 2], f64)>,
    /// The same in the reference.
    pub there: Option<(f64, [f64; 2], f64)>,
}

impl OrderAgainst {
    /// `A_here / A_there`, when both have the order.
    pub fn ratio(&self) -> Option<f64> {
        match (self.here, self.there) {
            (Some(h), Some(t)) => Some(h.0 / t.0),
            _ => None,
        }
    }

    /// `φ_here − φ_there` wrapped to `(−π, π]`, when both have the order.
    pub fn phase_difference(&self) -> Option<f64> {
        match (self.here, self.there) {
            (Some(h), Some(t)) => Some(wrap(h.2 - t.2)),
            _ => None,
        }
    }

    /// Whether the two amplitude intervals overlap, when both have the order.
    pub fn overlap(&self) -> Option<bool> {
        match (self.here, self.there) {
            (Some(h), Some(t)) => Some(h.1[0] <= t.1[1] && t.1[0] <= h.1[1]),
            _ => None,
        }
    }
}

/// This identification against a reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Against {
    /// The reference file.
    pub path: PathBuf,
    /// The reference's log, if recorded.
    pub source: Option<String>,
    /// The reference's unit, if recorded.
    pub unit: Option<String>,
    /// Every order of either fit: this identification's first, largest first,
    /// then the reference's others in its order.
    pub orders: Vec<OrderAgainst>,
}

fn wrap(a: f64) -> f64 {
    let t = core::f64::consts::TAU;
    let r = a - t * (a / t).round();
    if r <= -core::f64::consts::PI {
        r + t
    } else {
        r
    }
}

/// Reads the harmonics of an `identify.json`. Errors name the file and the field
/// (`harmonics[2].phase`), or the line and column of a syntax error.
pub fn read_reference(path: &Path) -> Result<Reference, String> {
    let at = |m: String| format!("{}: {m}", path.display());
    let text = crate::scenario::read_input(path, crate::scenario::MAX_INPUT_BYTES).map_err(at)?;
    let v: Value = serde_json::from_str(&text).map_err(|e| {
        format!(
            "{}:{}:{}: not JSON: {e}",
            path.display(),
            e.line(),
            e.column()
        )
    })?;
    let list = v
        .get("harmonics")
        .and_then(Value::as_array)
        .ok_or_else(|| at("`harmonics`: missing or not a list (is it an identify.json?)".into()))?;
    let mut harmonics = Vec::with_capacity(list.len());
    for (i, h) in list.iter().enumerate() {
        let number = |key: &str| -> Result<f64, String> {
            h.get(key)
                .and_then(Value::as_f64)
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    at(format!(
                        "`harmonics[{i}].{key}`: missing or not a finite number"
                    ))
                })
        };
        let order = h
            .get("order")
            .and_then(Value::as_u64)
            .and_then(|k| u32::try_from(k).ok())
            .filter(|&k| k >= 1)
            .ok_or_else(|| {
                at(format!(
                    "`harmonics[{i}].order`: missing or not an order ≥ 1"
                ))
            })?;
        let ci = h
            .get("amplitude_ci")
            .and_then(Value::as_array)
            .and_then(|a| match a.as_slice() {
                [lo, hi] => Some([lo.as_f64()?, hi.as_f64()?]),
                _ => None,
            })
            .filter(|c| c[0].is_finite() && c[1].is_finite() && c[0] <= c[1])
            .ok_or_else(|| {
                at(format!(
                    "`harmonics[{i}].amplitude_ci`: missing or not an interval [lo, hi]"
                ))
            })?;
        if harmonics
            .iter()
            .any(|g: &ReferenceHarmonic| g.order == order)
        {
            return Err(at(format!(
                "`harmonics[{i}].order`: order {order} is listed twice"
            )));
        }
        let amplitude = number("amplitude")?;
        if amplitude <= 0.0 {
            return Err(at(format!(
                "`harmonics[{i}].amplitude`: must be positive (a ratio is taken to it), got {amplitude}"
            )));
        }
        harmonics.push(ReferenceHarmonic {
            order,
            amplitude,
            amplitude_ci: ci,
            phase: number("phase")?,
        });
    }
    let text_of = |key: &str| v.get(key).and_then(Value::as_str).map(str::to_owned);
    Ok(Reference {
        path: path.to_path_buf(),
        source: text_of("source"),
        unit: text_of("unit"),
        harmonics,
    })
}

/// The fit's harmonics beside the reference's.
pub fn against(fit: &Fit, reference: &Reference) -> Against {
    let there = |k: u32| {
        reference
            .harmonics
            .iter()
            .find(|h| h.order == k)
            .map(|h| (h.amplitude, h.amplitude_ci, h.phase))
    };
    let mut orders: Vec<OrderAgainst> = fit
        .harmonics
        .iter()
        .map(|h| OrderAgainst {
            order: h.order,
            here: Some((h.amplitude, h.amplitude_ci, h.phase)),
            there: there(h.order),
        })
        .collect();
    for h in &reference.harmonics {
        if !orders.iter().any(|o| o.order == h.order) {
            orders.push(OrderAgainst {
                order: h.order,
                here: None,
                there: Some((h.amplitude, h.amplitude_ci, h.phase)),
            });
        }
    }
    Against {
        path: reference.path.clone(),
        source: reference.source.clone(),
        unit: reference.unit.clone(),
        orders,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_wrap_into_the_half_open_interval() {
        let pi = core::f64::consts::PI;
        assert_eq!(wrap(pi), pi);
        assert_eq!(wrap(-pi), pi);
        assert!((wrap(3.0 * pi / 2.0) + pi / 2.0).abs() < 1e-15);
        assert!((wrap(-0.1 - 4.0 * pi) + 0.1).abs() < 1e-14);
    }

    fn order(here: Option<f64>, there: Option<f64>) -> OrderAgainst {
        let h = |a: f64| (a, [0.9 * a, 1.1 * a], 0.0);
        OrderAgainst {
            order: 3,
            here: here.map(h),
            there: there.map(h),
        }
    }

    #[test]
    fn ratio_and_overlap_need_both_sides() {
        assert_eq!(order(Some(2.0), Some(1.0)).ratio(), Some(2.0));
        assert_eq!(order(Some(2.0), Some(1.0)).overlap(), Some(false));
        assert_eq!(order(Some(1.05), Some(1.0)).overlap(), Some(true));
        assert_eq!(order(Some(2.0), None).ratio(), None);
        assert_eq!(order(None, Some(2.0)).overlap(), None);
    }

    #[test]
    fn a_bad_reference_is_refused_naming_the_field() {
        let dir = std::env::temp_dir().join(format!("eccentric-ref-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let case = |name: &str, text: &str| {
            let p = dir.join(name);
            std::fs::write(&p, text).unwrap();
            read_reference(&p).unwrap_err()
        };
        let e = case("syntax.json", "{\n  \"harmonics\": [\n");
        assert!(e.contains("syntax.json:3:"), "{e}");
        let e = case("none.json", "{}");
        assert!(e.contains("`harmonics`"), "{e}");
        let e = case(
            "phase.json",
            r#"{"harmonics": [{"order": 2, "amplitude": 1, "amplitude_ci": [0.9, 1.1]}]}"#,
        );
        assert!(e.contains("`harmonics[0].phase`"), "{e}");
        let e = case(
            "twice.json",
            r#"{"harmonics": [{"order": 2, "amplitude": 1, "amplitude_ci": [0.9, 1.1], "phase": 0},
                              {"order": 2, "amplitude": 1, "amplitude_ci": [0.9, 1.1], "phase": 0}]}"#,
        );
        assert!(
            e.contains("`harmonics[1].order`: order 2 is listed twice"),
            "{e}"
        );
        let e = case(
            "zero.json",
            r#"{"harmonics": [{"order": 2, "amplitude": 0, "amplitude_ci": [0, 0.1], "phase": 0}]}"#,
        );
        assert!(
            e.contains("`harmonics[0].amplitude`: must be positive"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
