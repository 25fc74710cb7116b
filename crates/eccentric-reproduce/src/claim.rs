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
    // --- the general criteria, shared by the sections ---
    /// `low ≤ value ≤ high` on [`Observation::Value`], or for every value of a non-empty
    /// [`Observation::Values`]; an open side is `±∞`. On [`Observation::Relative`] the
    /// bounds are fractions of the measured target: `low·|target| ≤ value ≤
    /// high·|target|` ("below 1 % of the open loop's"). The text is `rule` with `{low}`
    /// and `{high}` where the bounds are printed (see `fill`): "between {low} and {high}
    /// dB".
    InRange {
        /// The least value that holds.
        low: f64,
        /// The largest value that holds.
        high: f64,
        /// The text, with the bounds' places marked.
        rule: Cow<'static, str>,
    },
    /// `value < bound`, strictly, on [`Observation::Value`], every value of a non-empty
    /// [`Observation::Values`], or on [`Observation::Relative`] as `value < bound·|target|`
    /// (as for [`Criterion::InRange`]); `{bound}` in `rule` prints it: "below {bound:e}
    /// rad/s", "below {bound:%} % of open loop".
    Below {
        /// The bound the value stays under.
        bound: f64,
        /// The text, with the bound's place marked.
        rule: Cow<'static, str>,
    },
    /// `value > bound`, strictly, on the same observations as [`Criterion::Below`].
    Above {
        /// The bound the value exceeds.
        bound: f64,
        /// The text, with the bound's place marked.
        rule: Cow<'static, str>,
    },
    /// `|value − target| ≤ tolerance · |target|` on [`Observation::Relative`], the target
    /// measured; `{tolerance}` in `rule` prints it in percent: "within {tolerance} % of the
    /// rig's ω".
    Near {
        /// The relative tolerance (0.05 for 5 %).
        tolerance: f64,
        /// The text, with the tolerance's place marked.
        rule: Cow<'static, str>,
    },
    /// `|value − target| ≤ tolerance · |target|` on [`Observation::Value`], the target
    /// declared (a paper's number); `{target}` and `{tolerance}` (in percent) in `rule`
    /// print them: "within {tolerance} % of {target}".
    NearValue {
        /// The value aimed at.
        target: f64,
        /// The relative tolerance (0.10 for 10 %).
        tolerance: f64,
        /// The text, with the numbers' places marked.
        rule: Cow<'static, str>,
    },
    /// A qualitative fact, on [`Observation::Fact`]: holds if the measuring code observed
    /// it ("the run bursts", decided on the trace), with `rule` saying what was looked for.
    Observed {
        /// What must have been observed.
        rule: Cow<'static, str>,
    },
    /// Every part holds, on [`Observation::Each`] (one observation per part, in order);
    /// the text is the parts' texts joined by `joiner`.
    All {
        /// The criteria that must all hold.
        parts: Vec<Criterion>,
        /// What goes between the parts' texts (", ", " and ").
        joiner: &'static str,
    },
    /// At least one part holds, on [`Observation::Each`] as for [`Criterion::All`].
    Any {
        /// The criteria of which one must hold.
        parts: Vec<Criterion>,
        /// What goes between the parts' texts (" or ").
        joiner: &'static str,
    },
    /// `part` fails on a measured observation, with `rule` as the text ("the printed
    /// reading fails one of these"). An observation holding a NaN is not measured well
    /// enough to fail, so `Not` does not hold on it either.
    Not {
        /// The criterion that must fail.
        part: Box<Criterion>,
        /// The text.
        rule: Cow<'static, str>,
    },
    /// The values of a non-empty [`Observation::Values`] span `[low, high]`: their least
    /// is within `tolerance` of `low` and their largest within `tolerance` of `high`
    /// (strictly). The tolerance is the reading's rounding, not part of the claim, so it
    /// is not printed; `{low}` and `{high}` in `rule` print the ends: "spans [{low},
    /// {high}] rad/s".
    Spans {
        /// The least value the range must reach.
        low: f64,
        /// The largest.
        high: f64,
        /// How far a measured end may be from the stated one.
        tolerance: f64,
        /// The text, with the ends' places marked.
        rule: Cow<'static, str>,
    },
    /// `part` holds for each of several observations of the same thing (at every speed
    /// level, for every sample time): on [`Observation::Values`], each value as an
    /// [`Observation::Value`]; on [`Observation::Each`], each observation. There must be at
    /// least one, and exactly `count` if it is given, so that a measurement the section
    /// lost fails the claim rather than passing it. The text is the part's.
    Every {
        /// How many observations there must be, if the claim names a number.
        count: Option<usize>,
        /// The criterion each observation must meet.
        part: Box<Criterion>,
    },
    /// Each of `values` is a member, on [`Observation::Members`]; `{values}` in `rule`
    /// lists them: "stable at {values} rad/s" is "stable at 20, 30 and 40 rad/s".
    Includes {
        /// The values that must be members.
        values: Vec<f64>,
        /// The text, with the list's place marked.
        rule: Cow<'static, str>,
    },
    /// Every point of the grid in `[low, high]` is a member, on [`Observation::Members`]
    /// (with `±∞`, every point of it); `{low}` and `{high}` in `rule` print the band:
    /// "every table speed in {low}–{high} rad/s".
    Covers {
        /// The band's lower end.
        low: f64,
        /// Its upper end.
        high: f64,
        /// The text, with the band's ends marked.
        rule: Cow<'static, str>,
    },
    /// The members are the grid's points, no more and no fewer, on
    /// [`Observation::Members`]: "the simulation agrees with the poles at every speed".
    SameMembers {
        /// The text.
        rule: Cow<'static, str>,
    },
}

/// `rule` with each `{name}` of `numbers` replaced by the number as [`num`] prints it,
/// each `{name:e}` by its exponent form (`1e-6`) and each `{name:%}` by the number in
/// percent (`0.05` as `5`): the number is written once, in the criterion, and the text
/// cannot state another.
fn fill(rule: &str, numbers: &[(&str, f64)]) -> String {
    numbers.iter().fold(rule.to_owned(), |text, (name, x)| {
        text.replace(&format!("{{{name}:e}}"), &format!("{x:e}"))
            .replace(&format!("{{{name}:%}}"), &num(100.0 * x))
            .replace(&format!("{{{name}}}"), &num(*x))
    })
}

/// `values` in words, as [`num`] prints each: `20, 30 and 40`.
fn listed(values: &[f64]) -> String {
    let v: Vec<String> = values.iter().map(|x| num(*x)).collect();
    match v.split_last() {
        None => String::new(),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
    }
}

/// `x` in percent as a criterion prints it (`0.01` as `1 %`), for an "ours" text that
/// quotes a criterion's number.
pub fn percent(x: f64) -> String {
    format!("{} %", num(100.0 * x))
}

/// `ok(value, scale)` of one value, of every value of a non-empty list (scale 1), or of
/// a value relative to its measured target (scale `|target|`); `None` for another kind.
fn each_value(observation: &Observation, ok: impl Fn(f64, f64) -> bool) -> Option<bool> {
    match observation {
        Observation::Value(v) => Some(ok(*v, 1.0)),
        Observation::Relative { value, target } => Some(ok(*value, target.abs())),
        Observation::Values(v) => Some(!v.is_empty() && v.iter().all(|x| ok(*x, 1.0))),
        _ => None,
    }
}

/// `bound` as a fraction of `scale`; an open side stays open whatever the scale (`∞ · 0`
/// would be NaN and fail every value).
fn scaled(bound: f64, scale: f64) -> f64 {
    if bound.is_infinite() {
        bound
    } else {
        bound * scale
    }
}

/// The verdicts of `part` on each of `observation`'s instances (see [`Criterion::Every`]);
/// `None` if `observation` is not a list or `part` cannot judge an instance.
fn every(part: &Criterion, observation: &Observation) -> Option<Vec<bool>> {
    match observation {
        Observation::Values(v) => v
            .iter()
            .map(|x| part.holds(&Observation::Value(*x)))
            .collect(),
        Observation::Each(v) => v.iter().map(|o| part.holds(o)).collect(),
        _ => None,
    }
}

/// The parts' verdicts on the observations, one each; `None` if the counts differ or a
/// part cannot judge its observation.
fn each_part(parts: &[Criterion], observation: &Observation) -> Option<Vec<bool>> {
    let Observation::Each(observations) = observation else {
        return None;
    };
    if observations.len() != parts.len() {
        return None;
    }
    parts
        .iter()
        .zip(observations)
        .map(|(c, o)| c.holds(o))
        .collect()
}

/// Whether a number of `observation`, at any depth, is NaN.
fn has_nan(observation: &Observation) -> bool {
    match observation {
        Observation::Value(v) => v.is_nan(),
        Observation::Relative { value, target } => value.is_nan() || target.is_nan(),
        Observation::Values(v) => v.iter().any(|x| x.is_nan()),
        Observation::Fact(_) => false,
        Observation::Members { members, of } => members.iter().chain(of).any(|x| x.is_nan()),
        Observation::Each(v) => v.iter().any(has_nan),
    }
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
            // --- the general criteria, shared by the sections ---
            Criterion::InRange { low, high, rule }
            | Criterion::Covers { low, high, rule }
            | Criterion::Spans {
                low, high, rule, ..
            } => fill(rule, &[("low", *low), ("high", *high)]),
            Criterion::Below { bound, rule } | Criterion::Above { bound, rule } => {
                fill(rule, &[("bound", *bound)])
            }
            Criterion::Near { tolerance, rule } => fill(rule, &[("tolerance", 100.0 * tolerance)]),
            Criterion::NearValue {
                target,
                tolerance,
                rule,
            } => fill(
                rule,
                &[("target", *target), ("tolerance", 100.0 * tolerance)],
            ),
            Criterion::Observed { rule }
            | Criterion::Not { rule, .. }
            | Criterion::SameMembers { rule } => rule.clone().into_owned(),
            Criterion::Includes { values, rule } => rule.replace("{values}", &listed(values)),
            Criterion::All { parts, joiner } | Criterion::Any { parts, joiner } => parts
                .iter()
                .map(Criterion::describe)
                .collect::<Vec<_>>()
                .join(joiner),
            Criterion::Every { part, .. } => part.describe(),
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
            // --- the general criteria, shared by the sections ---
            (Criterion::InRange { low, high, .. }, o) => {
                return each_value(o, |v, s| scaled(*low, s) <= v && v <= scaled(*high, s));
            }
            (Criterion::Below { bound, .. }, o) => {
                return each_value(o, |v, s| v < scaled(*bound, s));
            }
            (Criterion::Above { bound, .. }, o) => {
                return each_value(o, |v, s| v > scaled(*bound, s));
            }
            (Criterion::Near { tolerance, .. }, Relative { value, target }) => {
                (value - target).abs() <= tolerance * target.abs()
            }
            (
                Criterion::NearValue {
                    target, tolerance, ..
                },
                Value(v),
            ) => (v - target).abs() <= tolerance * target.abs(),
            (Criterion::Observed { .. }, Observation::Fact(seen)) => *seen,
            (Criterion::All { parts, .. }, o) => each_part(parts, o)?.iter().all(|ok| *ok),
            (Criterion::Any { parts, .. }, o) => each_part(parts, o)?.iter().any(|ok| *ok),
            // A NaN or an empty list is no measurement, and so no evidence that `part` fails.
            (Criterion::Not { part, .. }, o) => {
                !part.holds(o)?
                    && !has_nan(o)
                    && !matches!(o, Observation::Values(v) if v.is_empty())
            }
            (
                Criterion::Spans {
                    low,
                    high,
                    tolerance,
                    ..
                },
                Values(v),
            ) => {
                let least = v.iter().copied().fold(f64::INFINITY, f64::min);
                let largest = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                !v.is_empty()
                    && !has_nan(observation)
                    && (least - low).abs() < *tolerance
                    && (largest - high).abs() < *tolerance
            }
            (Criterion::Includes { values, .. }, Observation::Members { members, .. }) => {
                !values.is_empty() && values.iter().all(|x| members.contains(x))
            }
            // An empty grid or a NaN in it covers nothing: a claim cannot hold vacuously.
            (Criterion::Covers { low, high, .. }, o @ Observation::Members { members, of }) => {
                !of.is_empty()
                    && !has_nan(o)
                    && of
                        .iter()
                        .filter(|x| (*low..=*high).contains(*x))
                        .all(|x| members.contains(x))
            }
            (Criterion::SameMembers { .. }, Observation::Members { members, of }) => {
                !of.is_empty()
                    && members.iter().all(|x| of.contains(x))
                    && of.iter().all(|x| members.contains(x))
            }
            (Criterion::Every { count, part }, o) => {
                let each = every(part, o)?;
                !each.is_empty()
                    && count.is_none_or(|n| each.len() == n)
                    && each.iter().all(|ok| *ok)
            }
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
    // --- the general criteria, shared by the sections ---
    /// Whether a qualitative fact was observed on the traces.
    Fact(bool),
    /// One observation per part of a [`Criterion::All`] or [`Criterion::Any`], in order,
    /// or one per instance of a [`Criterion::Every`].
    Each(Vec<Observation>),
    /// The points of a grid (the speeds of a table) at which something held, and the
    /// grid, for [`Criterion::Includes`], [`Criterion::Covers`] and
    /// [`Criterion::SameMembers`].
    Members {
        /// Where it held.
        members: Vec<f64>,
        /// The grid.
        of: Vec<f64>,
    },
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

    // --- the general criteria ---
    #[test]
    fn a_range_prints_its_bounds_where_the_rule_marks_them_and_judges_by_them() {
        let c = Criterion::InRange {
            low: 2.0,
            high: 15.0,
            rule: "between {low} % and {high} % of v_d".into(),
        };
        assert_eq!(c.describe(), "between 2 % and 15 % of v_d");
        assert_eq!(c.holds(&Observation::Value(2.0)), Some(true));
        assert_eq!(c.holds(&Observation::Value(15.0)), Some(true));
        assert_eq!(c.holds(&Observation::Value(15.01)), Some(false));
        assert_eq!(c.holds(&Observation::Value(f64::NAN)), Some(false));
        // Every value of a list, and an empty list is not a measurement that holds.
        assert_eq!(c.holds(&Observation::Values(vec![3.0, 14.0])), Some(true));
        assert_eq!(c.holds(&Observation::Values(vec![3.0, 1.0])), Some(false));
        assert_eq!(c.holds(&Observation::Values(vec![])), Some(false));
        assert_eq!(c.holds(&Observation::Fact(true)), None);
        let c = Criterion::InRange {
            low: 8.0,
            high: f64::INFINITY,
            rule: "at least {low}× smaller".into(),
        };
        assert_eq!(c.describe(), "at least 8× smaller");
        assert_eq!(c.holds(&Observation::Value(1e300)), Some(true));
        assert_eq!(c.holds(&Observation::Value(7.99)), Some(false));
    }

    #[test]
    fn strict_bounds_exclude_the_bound_and_print_it_in_the_form_asked_for() {
        let c = Criterion::Below {
            bound: 1e-6,
            rule: "below {bound:e} rad/s".into(),
        };
        assert_eq!(c.describe(), "below 1e-6 rad/s");
        assert_eq!(c.holds(&Observation::Value(9e-7)), Some(true));
        assert_eq!(c.holds(&Observation::Value(1e-6)), Some(false));
        assert_eq!(c.holds(&Observation::Value(f64::NAN)), Some(false));
        let c = Criterion::Above {
            bound: 1.0,
            rule: "above {bound}".into(),
        };
        assert_eq!(c.describe(), "above 1");
        assert_eq!(c.holds(&Observation::Value(1.0)), Some(false));
        assert_eq!(c.holds(&Observation::Value(1.5)), Some(true));
        // A rule without a mark is printed as written.
        let c = Criterion::Below {
            bound: 1.0,
            rule: "AEC below PI".into(),
        };
        assert_eq!(c.describe(), "AEC below PI");
    }

    #[test]
    fn nearness_prints_its_tolerance_in_percent_and_its_declared_target() {
        let c = Criterion::Near {
            tolerance: 0.15,
            rule: "mean θ̂ within {tolerance} % of ω²".into(),
        };
        assert_eq!(c.describe(), "mean θ̂ within 15 % of ω²");
        let rel = |value| Observation::Relative {
            value,
            target: 0.04,
        };
        assert_eq!(c.holds(&rel(0.0459)), Some(true));
        assert_eq!(c.holds(&rel(0.0339)), Some(false));
        assert_eq!(c.holds(&Observation::Value(0.04)), None);
        let c = Criterion::NearValue {
            target: 0.0022,
            tolerance: 0.02,
            rule: "within {tolerance} % (the compensators {target})".into(),
        };
        assert_eq!(c.describe(), "within 2 % (the compensators 0.0022)");
        assert_eq!(c.holds(&Observation::Value(0.002012)), Some(false));
        assert_eq!(c.holds(&Observation::Value(0.00218)), Some(true));
        assert_eq!(c.holds(&Observation::Value(f64::NAN)), Some(false));
    }

    #[test]
    fn compound_criteria_join_their_parts_text_and_judge_part_by_part() {
        let parts = vec![
            Criterion::Observed {
                rule: "no burst".into(),
            },
            Criterion::Below {
                bound: 1.0,
                rule: "below the PI's".into(),
            },
        ];
        let all = Criterion::All {
            parts: parts.clone(),
            joiner: ", ",
        };
        let any = Criterion::Any {
            parts,
            joiner: " or ",
        };
        assert_eq!(all.describe(), "no burst, below the PI's");
        assert_eq!(any.describe(), "no burst or below the PI's");
        let obs = |seen, ratio| {
            Observation::Each(vec![Observation::Fact(seen), Observation::Value(ratio)])
        };
        assert_eq!(all.holds(&obs(true, 0.5)), Some(true));
        assert_eq!(all.holds(&obs(false, 0.5)), Some(false));
        assert_eq!(all.holds(&obs(true, 2.0)), Some(false));
        assert_eq!(any.holds(&obs(false, 0.5)), Some(true));
        assert_eq!(any.holds(&obs(false, 2.0)), Some(false));
        // One observation per part, each of the kind its part judges.
        assert_eq!(
            all.holds(&Observation::Each(vec![Observation::Fact(true)])),
            None
        );
        assert_eq!(
            all.holds(&Observation::Each(vec![
                Observation::Value(0.5),
                Observation::Value(0.5)
            ])),
            None
        );
        assert_eq!(all.holds(&Observation::Value(0.5)), None);
        let not = Criterion::Not {
            part: Box::new(Criterion::Below {
                bound: 1.0,
                rule: "stable".into(),
            }),
            rule: "the printed reading fails".into(),
        };
        assert_eq!(not.describe(), "the printed reading fails");
        assert_eq!(not.holds(&Observation::Value(23.8)), Some(true));
        assert_eq!(not.holds(&Observation::Value(0.9)), Some(false));
        // A NaN fails the part but is no evidence that the reading fails.
        assert_eq!(not.holds(&Observation::Value(f64::NAN)), Some(false));
    }

    #[test]
    fn a_bound_relative_to_a_measured_target_prints_in_percent_and_scales_by_the_target() {
        let c = Criterion::Below {
            bound: 0.01,
            rule: "late RMS below {bound:%} % of open loop".into(),
        };
        assert_eq!(c.describe(), "late RMS below 1 % of open loop");
        let rel = |value, target| Observation::Relative { value, target };
        assert_eq!(c.holds(&rel(0.0199, 2.0)), Some(true));
        assert_eq!(c.holds(&rel(0.02, 2.0)), Some(false));
        // The target's sign does not turn the bound over.
        assert_eq!(c.holds(&rel(0.0199, -2.0)), Some(true));
        assert_eq!(c.holds(&rel(f64::NAN, 2.0)), Some(false));
        assert_eq!(c.holds(&rel(0.0, f64::NAN)), Some(false));
        let c = Criterion::InRange {
            low: f64::NEG_INFINITY,
            high: 1e-9,
            rule: "no increase beyond {high:e} ‖φ(0)‖".into(),
        };
        assert_eq!(c.describe(), "no increase beyond 1e-9 ‖φ(0)‖");
        assert_eq!(c.holds(&rel(1e-9, 1.0)), Some(true));
        assert_eq!(c.holds(&rel(2.1e-9, 2.0)), Some(false));
        // An open side stays open on a zero target (∞ · 0 is not a bound).
        assert_eq!(c.holds(&rel(0.0, 0.0)), Some(true));
        let c = Criterion::InRange {
            low: 0.05,
            high: f64::INFINITY,
            rule: "not good (above {low:%} % of open loop, or unstable)".into(),
        };
        assert_eq!(
            c.describe(),
            "not good (above 5 % of open loop, or unstable)"
        );
        assert_eq!(c.holds(&Observation::Value(f64::INFINITY)), Some(true));
        assert_eq!(c.holds(&Observation::Value(0.0499)), Some(false));
        // The percent form rounds away the floating-point noise of 100 · x.
        let c = Criterion::Below {
            bound: 1e-4,
            rule: "within {bound:%} %".into(),
        };
        assert_eq!(c.describe(), "within 0.01 %");
    }

    #[test]
    fn a_span_needs_both_ends_reached_to_the_reading_s_rounding() {
        let c = Criterion::Spans {
            low: 3.0,
            high: 33.0,
            tolerance: 1e-6,
            rule: "spans [{low}, {high}] rad/s".into(),
        };
        assert_eq!(c.describe(), "spans [3, 33] rad/s");
        let values = |v: &[f64]| Observation::Values(v.to_vec());
        assert_eq!(c.holds(&values(&[3.0, 33.0 - 1e-7])), Some(true));
        // The ends are the least and the largest, in whatever order they come.
        assert_eq!(c.holds(&values(&[18.0, 33.0, 3.0])), Some(true));
        assert_eq!(c.holds(&values(&[3.0, 32.99])), Some(false));
        assert_eq!(c.holds(&values(&[2.9, 33.0])), Some(false));
        assert_eq!(c.holds(&values(&[3.0])), Some(false));
        assert_eq!(c.holds(&values(&[])), Some(false));
        assert_eq!(c.holds(&values(&[3.0, f64::NAN, 33.0])), Some(false));
        assert_eq!(c.holds(&Observation::Value(3.0)), None);
    }

    #[test]
    fn every_instance_must_hold_and_a_declared_count_must_be_met() {
        let c = Criterion::Every {
            count: Some(2),
            part: Box::new(Criterion::Below {
                bound: 0.05,
                rule: "both below {bound:%} % of open loop".into(),
            }),
        };
        assert_eq!(c.describe(), "both below 5 % of open loop");
        let values = |v: &[f64]| Observation::Values(v.to_vec());
        assert_eq!(c.holds(&values(&[0.01, 0.04])), Some(true));
        assert_eq!(c.holds(&values(&[0.01, f64::INFINITY])), Some(false));
        // One lost measurement fails the claim, though what is left holds.
        assert_eq!(c.holds(&values(&[0.01])), Some(false));
        assert_eq!(c.holds(&values(&[0.01, 0.02, 0.03])), Some(false));
        // Instances of another kind: each judged as the part judges it.
        let rel = |value| Observation::Relative { value, target: 1.0 };
        assert_eq!(
            c.holds(&Observation::Each(vec![rel(0.01), rel(0.02)])),
            Some(true)
        );
        assert_eq!(
            c.holds(&Observation::Each(vec![rel(0.01), rel(0.2)])),
            Some(false)
        );
        // A failing instance does not hide a later one of the wrong kind.
        assert_eq!(
            c.holds(&Observation::Each(vec![rel(0.2), Observation::Fact(true)])),
            None
        );
        let any_count = Criterion::Every {
            count: None,
            part: Box::new(Criterion::Observed {
                rule: "completes".into(),
            }),
        };
        let facts =
            |v: &[bool]| Observation::Each(v.iter().map(|f| Observation::Fact(*f)).collect());
        assert_eq!(any_count.holds(&facts(&[true, true, true])), Some(true));
        assert_eq!(any_count.holds(&facts(&[true, false])), Some(false));
        // None observed shows nothing.
        assert_eq!(any_count.holds(&facts(&[])), Some(false));
        assert_eq!(any_count.holds(&Observation::Fact(true)), None);
    }

    #[test]
    fn set_criteria_judge_the_grid_points_at_which_something_held() {
        let grid = vec![2.0, 4.0, 8.0, 20.0, 30.0, 40.0, 100.0];
        let at = |members: &[f64]| Observation::Members {
            members: members.to_vec(),
            of: grid.clone(),
        };
        let c = Criterion::Includes {
            values: vec![20.0, 30.0, 40.0],
            rule: "stable at {values} rad/s".into(),
        };
        assert_eq!(c.describe(), "stable at 20, 30 and 40 rad/s");
        assert_eq!(c.holds(&at(&[20.0, 30.0, 40.0])), Some(true));
        assert_eq!(c.holds(&at(&[20.0, 40.0, 100.0])), Some(false));
        assert_eq!(c.holds(&Observation::Values(vec![20.0])), None);
        let c = Criterion::Includes {
            values: vec![8.0],
            rule: "unstable at {values} rad/s".into(),
        };
        assert_eq!(c.describe(), "unstable at 8 rad/s");
        let c = Criterion::Covers {
            low: 4.0,
            high: 40.0,
            rule: "every table speed in {low}–{high} rad/s".into(),
        };
        assert_eq!(c.describe(), "every table speed in 4–40 rad/s");
        // The band's ends are in it; points outside it do not matter.
        assert_eq!(c.holds(&at(&[4.0, 8.0, 20.0, 30.0, 40.0])), Some(true));
        assert_eq!(c.holds(&at(&[4.0, 8.0, 20.0, 30.0])), Some(false));
        let sub = |members: &[f64], of: &[f64]| Observation::Members {
            members: members.to_vec(),
            of: of.to_vec(),
        };
        let all = Criterion::Covers {
            low: f64::NEG_INFINITY,
            high: f64::INFINITY,
            rule: "at every speed K2 = 0 rejects".into(),
        };
        assert_eq!(all.describe(), "at every speed K2 = 0 rejects");
        assert_eq!(all.holds(&sub(&[2.0, 4.0, 8.0], &[4.0, 8.0])), Some(true));
        assert_eq!(all.holds(&sub(&[2.0, 4.0], &[4.0, 8.0])), Some(false));
        let same = Criterion::SameMembers {
            rule: "agrees".into(),
        };
        assert_eq!(same.holds(&sub(&[1.0, 2.0], &[2.0, 1.0])), Some(true));
        assert_eq!(same.holds(&sub(&[1.0, 2.0], &[1.0])), Some(false));
        assert_eq!(same.holds(&sub(&[1.0], &[1.0, 2.0])), Some(false));
        assert_eq!(percent(0.001), "0.1 %");
    }

    #[test]
    fn an_empty_or_nan_measurement_never_holds_vacuously() {
        let members = |members: Vec<f64>, of: Vec<f64>| Observation::Members { members, of };
        let covers = Criterion::Covers {
            low: 0.0,
            high: f64::INFINITY,
            rule: "every speed".into(),
        };
        assert_eq!(covers.holds(&members(vec![], vec![])), Some(false));
        assert_eq!(
            covers.holds(&members(vec![1.0], vec![1.0, f64::NAN])),
            Some(false)
        );
        assert_eq!(
            covers.holds(&members(vec![1.0, 2.0], vec![1.0, 2.0])),
            Some(true)
        );
        let same = Criterion::SameMembers {
            rule: "at every speed".into(),
        };
        assert_eq!(same.holds(&members(vec![], vec![])), Some(false));
        assert_eq!(same.holds(&members(vec![3.0], vec![3.0])), Some(true));
        let includes = Criterion::Includes {
            values: vec![],
            rule: "stable at {values}".into(),
        };
        assert_eq!(includes.holds(&members(vec![1.0], vec![1.0])), Some(false));
        // `Not` of a list criterion on a lost (empty) list is not a measured failure.
        let not = Criterion::Not {
            part: Box::new(Criterion::Below {
                bound: 1.0,
                rule: "small".into(),
            }),
            rule: "not small".into(),
        };
        assert_eq!(not.holds(&Observation::Values(vec![])), Some(false));
        assert_eq!(not.holds(&Observation::Values(vec![2.0])), Some(true));
    }
}
