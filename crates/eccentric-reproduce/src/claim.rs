//! A paper's claim declared once, as data: where in the paper, the statement, the
//! paper's value and a [`Criterion`] that writes its own text and decides the verdict on
//! what a section's Rust function measured.
//!
//! A section declares each claim in one place ([`ClaimSpec`]), measures it (an
//! [`Observation`] and the "ours" text), and [`ClaimSpec::judge`] makes the report row: the
//! criterion column is [`Criterion::describe`], the verdict [`Criterion::holds`], so the
//! threshold cannot be typed once in prose and again in code, and a claim that could not
//! be measured keeps its declared text.

use crate::{Claim, Measured, Verdict};
use std::borrow::Cow;

/// A number as the report prints it in a criterion: the shortest decimal, with the
/// floating-point noise of `0.1 × 100` rounded away.
fn num(x: f64) -> String {
    let r = (x * 1e9).round() / 1e9;
    format!("{r}")
}

/// How a measured observation is judged. Each variant's text parts are the words around
/// its numbers; the numbers themselves appear once, here.
#[derive(Debug, Clone, PartialEq)]
pub enum Criterion {
    /// `|value − target| ≤ tolerance · |target|`, on [`Observation::Relative`]:
    /// "within 10 % of ω² at the end of the run".
    WithinRelative {
        /// The relative tolerance (0.10 for 10 %).
        tolerance: f64,
        /// The target's name.
        of: &'static str,
        /// Where or when it is measured.
        when: &'static str,
    },
    /// `value ≥ ratio`, on [`Observation::Value`]: "at least 100× smaller over the last
    /// second".
    AtLeastRatio {
        /// The least ratio.
        ratio: f64,
        /// What the ratio compares ("smaller").
        comparison: &'static str,
        /// Where or when it is measured.
        when: &'static str,
    },
    /// `value ≤ fraction · target`, on [`Observation::Relative`]: "below 5 % of Λ over
    /// the last second".
    BelowFraction {
        /// The fraction (0.05 for 5 %).
        fraction: f64,
        /// The reference's name.
        of: &'static str,
        /// Where or when it is measured.
        when: &'static str,
    },
    /// `value ≤ fraction`, on [`Observation::Value`] holding the largest increase as a
    /// fraction of the initial value: "no increase beyond 1e-9 of V(0) within a mode".
    NoIncreaseBeyond {
        /// The largest relative increase tolerated.
        fraction: f64,
        /// The reference's name.
        of: &'static str,
        /// Where it applies.
        scope: &'static str,
    },
    /// Exactly `count` values, each in `[low, high)`, on [`Observation::Values`]: a
    /// convergence order read from successive ratios.
    RatiosWithin {
        /// The least ratio.
        low: f64,
        /// The bound the ratios stay below.
        high: f64,
        /// How many ratios must have been measured.
        count: usize,
        /// What the ratios show ("first order: each halving of h halves the gap").
        rule: &'static str,
        /// Why, after the numbers.
        remark: &'static str,
    },
}

impl Criterion {
    /// The criterion as the report's "criterion" column states it.
    pub fn describe(&self) -> String {
        match self {
            Criterion::WithinRelative {
                tolerance,
                of,
                when,
            } => format!("within {} % of {of} {when}", num(100.0 * tolerance)),
            Criterion::AtLeastRatio {
                ratio,
                comparison,
                when,
            } => format!("at least {}× {comparison} {when}", num(*ratio)),
            Criterion::BelowFraction { fraction, of, when } => {
                format!("below {} % of {of} {when}", num(100.0 * fraction))
            }
            Criterion::NoIncreaseBeyond {
                fraction,
                of,
                scope,
            } => format!("no increase beyond {fraction:e} of {of} {scope}"),
            Criterion::RatiosWithin {
                low,
                high,
                rule,
                remark,
                ..
            } => format!("{rule} (ratio {}–{}); {remark}", num(*low), num(*high)),
        }
    }

    /// Whether `observation` meets the criterion. A NaN never does. `None` if the
    /// observation is not of the kind the criterion judges (a section's bug, reported as
    /// not measured rather than as a verdict).
    pub fn holds(&self, observation: &Observation) -> Option<bool> {
        use Observation::{Relative, Value, Values};
        Some(match (self, observation) {
            (Criterion::WithinRelative { tolerance, .. }, Relative { value, target }) => {
                (value - target).abs() <= tolerance * target.abs()
            }
            (Criterion::AtLeastRatio { ratio, .. }, Value(v)) => *v >= *ratio,
            (Criterion::BelowFraction { fraction, .. }, Relative { value, target }) => {
                *value <= fraction * target
            }
            (Criterion::NoIncreaseBeyond { fraction, .. }, Value(v)) => *v <= *fraction,
            (
                Criterion::RatiosWithin {
                    low, high, count, ..
                },
                Values(v),
            ) => v.len() == *count && v.iter().all(|r| (*low..*high).contains(r)),
            _ => return None,
        })
    }
}

/// What a section's function measured, for a [`Criterion`] to judge.
#[derive(Debug, Clone, PartialEq)]
pub enum Observation {
    /// One number.
    Value(f64),
    /// A number and the reference it is compared to.
    Relative {
        /// The measured value.
        value: f64,
        /// The reference (a true value, a scale).
        target: f64,
    },
    /// Several numbers (ratios, one per refinement).
    Values(Vec<f64>),
}

/// A measurement: the observation the verdict is decided on and the "ours" column.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// What the criterion judges.
    pub observation: Observation,
    /// The numbers, as the report prints them.
    pub ours: String,
}

/// A claim of a paper, declared once.
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimSpec {
    /// Where in the paper (`Sec. III, Fig. 2`).
    pub source: Cow<'static, str>,
    /// The statement.
    pub statement: Cow<'static, str>,
    /// The paper's value or qualitative result.
    pub paper: Cow<'static, str>,
    /// How the measurement is judged.
    pub criterion: Criterion,
}

impl ClaimSpec {
    /// The report row: the declared text, the criterion's own text and its verdict on
    /// `measured`, or, if it could not be measured, why.
    pub fn judge(&self, measured: Measured<Measurement>) -> Claim {
        let (ours, verdict) = match measured {
            Ok(m) => {
                let verdict = match self.criterion.holds(&m.observation) {
                    Some(ok) => Verdict::from(ok),
                    None => Verdict::NotMeasured(format!(
                        "the observation {:?} is not what the criterion judges",
                        m.observation
                    )),
                };
                (m.ours, verdict)
            }
            Err(why) => ("—".to_owned(), Verdict::NotMeasured(why)),
        };
        Claim {
            source: self.source.clone().into_owned(),
            statement: self.statement.clone().into_owned(),
            paper: self.paper.clone().into_owned(),
            ours,
            criterion: self.criterion.describe(),
            verdict,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_criterion_s_text_carries_the_number_it_judges_by() {
        let c = Criterion::WithinRelative {
            tolerance: 0.10,
            of: "ω²",
            when: "at the end of the run",
        };
        assert_eq!(c.describe(), "within 10 % of ω² at the end of the run");
        let rel = |value| Observation::Relative {
            value,
            target: 0.04,
        };
        assert_eq!(c.holds(&rel(0.0439)), Some(true));
        assert_eq!(c.holds(&rel(0.0441)), Some(false));
        assert_eq!(c.holds(&rel(f64::NAN)), Some(false));
        assert_eq!(c.holds(&Observation::Value(0.04)), None);
        let c = Criterion::BelowFraction {
            fraction: 0.05,
            of: "Λ",
            when: "over the last second",
        };
        assert_eq!(c.describe(), "below 5 % of Λ over the last second");
        let c = Criterion::NoIncreaseBeyond {
            fraction: 1e-9,
            of: "V(0)",
            scope: "within a mode",
        };
        assert_eq!(
            c.describe(),
            "no increase beyond 1e-9 of V(0) within a mode"
        );
        assert_eq!(c.holds(&Observation::Value(2e-9)), Some(false));
        let c = Criterion::RatiosWithin {
            low: 1.7,
            high: 2.3,
            count: 2,
            rule: "r",
            remark: "x",
        };
        assert_eq!(c.describe(), "r (ratio 1.7–2.3); x");
        assert_eq!(c.holds(&Observation::Values(vec![2.0, 1.9])), Some(true));
        assert_eq!(c.holds(&Observation::Values(vec![2.0])), Some(false));
        assert_eq!(c.holds(&Observation::Values(vec![2.0, 2.3])), Some(false));
    }

    #[test]
    fn an_unmeasured_claim_keeps_its_declared_text_and_criterion() {
        let spec = ClaimSpec {
            source: "Sec. X".into(),
            statement: "s".into(),
            paper: "p".into(),
            criterion: Criterion::AtLeastRatio {
                ratio: 100.0,
                comparison: "smaller",
                when: "over the last second",
            },
        };
        let c = spec.judge(Err("no run".into()));
        assert_eq!(c.verdict, Verdict::NotMeasured("no run".into()));
        assert_eq!(c.criterion, "at least 100× smaller over the last second");
        let c = spec.judge(Ok(Measurement {
            observation: Observation::Value(99.9),
            ours: "99.9×".into(),
        }));
        assert_eq!((c.verdict, c.ours.as_str()), (Verdict::Fails, "99.9×"));
    }
}
