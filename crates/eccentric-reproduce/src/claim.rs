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
    // --- afc section ---
    /// One number against `bound`, on [`Observation::Value`], or on
    /// [`Observation::Relative`] as the fraction `value / |target|`: the text is
    /// `{subject} {bound}{tail}`, the bound printed as `shown` says (with
    /// [`Shown::InWords`] the words state it: "a negative slope" for `< 0`).
    Compare {
        /// The words before the bound, the relation's among them ("late RMS below").
        subject: &'static str,
        /// How the quantity must stand to the bound.
        relation: Relation,
        /// The bound.
        bound: f64,
        /// How the bound is printed.
        shown: Shown,
        /// The words after it, with their leading space or comma (" of open loop").
        tail: &'static str,
    },
    /// `value` in `[low, high)`, on [`Observation::Value`]: "{subject} {low}–{high}{tail}".
    Between {
        /// The least value.
        low: f64,
        /// The bound it stays below.
        high: f64,
        /// The words before the range.
        subject: &'static str,
        /// The words after it.
        tail: &'static str,
    },
    /// A range measured over the run equals `[low, high]` (to `tolerance`, the rounding
    /// of the reading, not printed), on [`Observation::Values`] `[least, largest]`:
    /// "spans [3, 33] rad/s".
    Spans {
        /// The range's lower end.
        low: f64,
        /// Its upper end.
        high: f64,
        /// How far an end may be from the stated one.
        tolerance: f64,
        /// The unit, printed after the range.
        unit: &'static str,
    },
    /// A judgement stated in words, on [`Observation::Met`]: whether the measuring
    /// function saw it (a run stopped for divergence, two traces of the same length).
    Qualitative {
        /// The rule, as the report states it.
        rule: &'static str,
    },
    /// Exactly `count` values, each meeting `each` (on [`Observation::Value`]), on
    /// [`Observation::Values`]; the text is `each`'s.
    EachOf {
        /// How many values must have been measured.
        count: usize,
        /// The criterion every value meets.
        each: Box<Criterion>,
    },
    /// Every part holds on its own observation, in order, on [`Observation::Each`] with
    /// as many observations as parts; the text is the parts' joined by `joiner`.
    AllOf {
        /// The criteria, all of which must hold.
        parts: Vec<Criterion>,
        /// What stands between their texts.
        joiner: &'static str,
    },
    // --- aec_rig section ---
    /// `low ≤ value ≤ high` on [`Observation::Value`], or for every value of a non-empty
    /// [`Observation::Values`]; an open side is `±∞`. The text is `rule` with `{low}` and
    /// `{high}` where the bounds are printed (see [`fill`]): "between {low} and {high} dB".
    InRange {
        /// The least value that holds.
        low: f64,
        /// The largest value that holds.
        high: f64,
        /// The text, with the bounds' places marked.
        rule: Cow<'static, str>,
    },
    /// `value < bound`, strictly, on [`Observation::Value`] or every value of a non-empty
    /// [`Observation::Values`]; `{bound}` in `rule` prints it: "below {bound:e} rad/s".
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
}

/// `rule` with each `{name}` of `numbers` replaced by the number as [`num`] prints it,
/// and each `{name:e}` by its exponent form (`1e-6`): the number is written once, in the
/// criterion, and the text cannot state another.
fn fill(rule: &str, numbers: &[(&str, f64)]) -> String {
    numbers.iter().fold(rule.to_owned(), |text, (name, x)| {
        text.replace(&format!("{{{name}:e}}"), &format!("{x:e}"))
            .replace(&format!("{{{name}}}"), &num(*x))
    })
}

/// `ok` of one value, or of every value of a non-empty list; `None` for another kind.
fn each_value(observation: &Observation, ok: impl Fn(f64) -> bool) -> Option<bool> {
    match observation {
        Observation::Value(v) => Some(ok(*v)),
        Observation::Values(v) => Some(!v.is_empty() && v.iter().all(|x| ok(*x))),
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
        Observation::Fact(_) | Observation::Met(_) => false,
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
            // --- afc section ---
            Criterion::Compare {
                subject,
                bound,
                shown,
                tail,
                ..
            } => match shown {
                Shown::Percent => format!("{subject} {} %{tail}", num(100.0 * bound)),
                Shown::Exponent => format!("{subject} {bound:e}{tail}"),
                Shown::Plain => format!("{subject} {}{tail}", num(*bound)),
                Shown::InWords => format!("{subject}{tail}"),
            },
            Criterion::Between {
                low,
                high,
                subject,
                tail,
            } => format!("{subject} {}–{}{tail}", num(*low), num(*high)),
            Criterion::Spans {
                low, high, unit, ..
            } => format!("spans [{}, {}] {unit}", num(*low), num(*high)),
            Criterion::Qualitative { rule } => (*rule).to_owned(),
            Criterion::EachOf { each, .. } => each.describe(),
            // --- aec_rig section ---
            Criterion::InRange { low, high, rule } => fill(rule, &[("low", *low), ("high", *high)]),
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
            Criterion::Observed { rule } | Criterion::Not { rule, .. } => rule.clone().into_owned(),
            Criterion::AllOf { parts, joiner }
            | Criterion::All { parts, joiner }
            | Criterion::Any { parts, joiner } => parts
                .iter()
                .map(Criterion::describe)
                .collect::<Vec<_>>()
                .join(joiner),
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
            // --- afc section ---
            (
                Criterion::Compare {
                    relation, bound, ..
                },
                Value(v),
            ) => relation.test(*v, *bound),
            (
                Criterion::Compare {
                    relation, bound, ..
                },
                Relative { value, target },
            ) => relation.test(value / target.abs(), *bound),
            (Criterion::Between { low, high, .. }, Value(v)) => (*low..*high).contains(v),
            (
                Criterion::Spans {
                    low,
                    high,
                    tolerance,
                    ..
                },
                Values(v),
            ) => match v.as_slice() {
                [a, b] => (a - low).abs() < *tolerance && (b - high).abs() < *tolerance,
                _ => false,
            },
            (Criterion::Qualitative { .. }, Observation::Met(seen)) => *seen,
            // Every value and every part is judged, not only up to the first that fails,
            // so that a part given the wrong kind of observation is never hidden.
            (Criterion::EachOf { count, each }, Values(v)) => {
                let each: Vec<bool> = v
                    .iter()
                    .map(|x| each.holds(&Value(*x)))
                    .collect::<Option<_>>()?;
                v.len() == *count && each.into_iter().all(|ok| ok)
            }
            (Criterion::AllOf { parts, .. }, Observation::Each(obs)) => {
                if obs.len() != parts.len() {
                    return None;
                }
                let each: Vec<bool> = parts
                    .iter()
                    .zip(obs)
                    .map(|(part, o)| part.holds(o))
                    .collect::<Option<_>>()?;
                each.into_iter().all(|ok| ok)
            }
            // --- aec_rig section ---
            (Criterion::InRange { low, high, .. }, o) => {
                return each_value(o, |v| *low <= v && v <= *high);
            }
            (Criterion::Below { bound, .. }, o) => return each_value(o, |v| v < *bound),
            (Criterion::Above { bound, .. }, o) => return each_value(o, |v| v > *bound),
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
            (Criterion::Not { part, .. }, o) => !part.holds(o)? && !has_nan(o),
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
    // --- afc section ---
    /// Whether a qualitative rule was seen to hold in the run (a loop diverged).
    Met(bool),
    // --- aec_rig section ---
    /// Whether a qualitative fact was observed on the traces.
    Fact(bool),
    /// One observation per part of a [`Criterion::All`], [`Criterion::AllOf`] or [`Criterion::Any`], in order.
    Each(Vec<Observation>),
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

// --- afc section ---
/// How a quantity of [`Criterion::Compare`] must stand to its bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Relation {
    /// `<`.
    Below,
    /// `≤`.
    AtMost,
    /// `≥`.
    AtLeast,
    /// `>`.
    Above,
}

impl Relation {
    /// Whether `value` stands so to `bound`; a NaN never does.
    fn test(self, value: f64, bound: f64) -> bool {
        match self {
            Relation::Below => value < bound,
            Relation::AtMost => value <= bound,
            Relation::AtLeast => value >= bound,
            Relation::Above => value > bound,
        }
    }
}

// --- afc section ---
/// How [`Criterion::Compare`] prints its bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shown {
    /// As a percentage: `0.01` is "1 %".
    Percent,
    /// In exponent form: "1e-9".
    Exponent,
    /// As the number: "0.8".
    Plain,
    /// Not printed: the subject's words state it ("the open left half-plane" for `< 0`).
    InWords,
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

    // --- afc section ---
    #[test]
    fn a_comparison_prints_its_bound_as_it_judges_by_it() {
        let below = |shown, subject, tail| Criterion::Compare {
            subject,
            relation: Relation::Below,
            bound: 0.01,
            shown,
            tail,
        };
        let c = below(Shown::Percent, "late RMS below", " of open loop");
        assert_eq!(c.describe(), "late RMS below 1 % of open loop");
        let rel = |value| Observation::Relative {
            value,
            target: -2.0,
        };
        assert_eq!(c.holds(&rel(0.0199)), Some(true));
        assert_eq!(c.holds(&rel(0.02)), Some(false));
        assert_eq!(c.holds(&rel(f64::NAN)), Some(false));
        assert_eq!(c.holds(&Observation::Value(0.0099)), Some(true));
        assert_eq!(c.holds(&Observation::Met(true)), None);
        let c = below(Shown::Exponent, "numerator exact to", "");
        assert_eq!(c.describe(), "numerator exact to 1e-2");
        let c = below(Shown::Plain, "gap below", " N");
        assert_eq!(c.describe(), "gap below 0.01 N");
        let c = below(Shown::InWords, "small", "");
        assert_eq!(c.describe(), "small");
        let at = |relation, v| {
            Criterion::Compare {
                subject: "",
                relation,
                bound: 0.8,
                shown: Shown::Plain,
                tail: "",
            }
            .holds(&Observation::Value(v))
        };
        assert_eq!(at(Relation::AtLeast, 0.8), Some(true));
        assert_eq!(at(Relation::Above, 0.8), Some(false));
        assert_eq!(at(Relation::AtMost, 0.8), Some(true));
        assert_eq!(at(Relation::Below, 0.8), Some(false));
        assert_eq!(at(Relation::AtLeast, f64::NAN), Some(false));
    }

    // --- afc section ---
    #[test]
    fn ranges_judgements_and_compounds_decide_on_their_observations() {
        let c = Criterion::Between {
            low: 1.6,
            high: 2.6,
            subject: "each halving divides the gap by",
            tail: "",
        };
        assert_eq!(c.describe(), "each halving divides the gap by 1.6–2.6");
        assert_eq!(c.holds(&Observation::Value(1.6)), Some(true));
        assert_eq!(c.holds(&Observation::Value(2.6)), Some(false));
        let c = Criterion::Spans {
            low: 3.0,
            high: 33.0,
            tolerance: 1e-6,
            unit: "rad/s",
        };
        assert_eq!(c.describe(), "spans [3, 33] rad/s");
        assert_eq!(c.holds(&Observation::Values(vec![3.0, 33.0])), Some(true));
        assert_eq!(c.holds(&Observation::Values(vec![3.0, 32.99])), Some(false));
        assert_eq!(c.holds(&Observation::Values(vec![3.0])), Some(false));
        let c = Criterion::Qualitative {
            rule: "the loop diverges",
        };
        assert_eq!(c.describe(), "the loop diverges");
        assert_eq!(c.holds(&Observation::Met(true)), Some(true));
        assert_eq!(c.holds(&Observation::Met(false)), Some(false));
        assert_eq!(c.holds(&Observation::Value(1.0)), None);
        let below_5 = Criterion::Compare {
            subject: "both below",
            relation: Relation::Below,
            bound: 0.05,
            shown: Shown::Percent,
            tail: " of open loop",
        };
        let c = Criterion::EachOf {
            count: 2,
            each: Box::new(below_5.clone()),
        };
        assert_eq!(c.describe(), "both below 5 % of open loop");
        assert_eq!(c.holds(&Observation::Values(vec![0.01, 0.04])), Some(true));
        assert_eq!(
            c.holds(&Observation::Values(vec![0.01, f64::INFINITY])),
            Some(false)
        );
        assert_eq!(c.holds(&Observation::Values(vec![0.01])), Some(false));
        let c = Criterion::AllOf {
            parts: vec![
                below_5,
                Criterion::Qualitative {
                    rule: "sample for sample",
                },
            ],
            joiner: ", ",
        };
        assert_eq!(
            c.describe(),
            "both below 5 % of open loop, sample for sample"
        );
        let each = |v, seen| Observation::Each(vec![Observation::Value(v), Observation::Met(seen)]);
        assert_eq!(c.holds(&each(0.01, true)), Some(true));
        assert_eq!(c.holds(&each(0.01, false)), Some(false));
        assert_eq!(c.holds(&each(0.06, true)), Some(false));
        assert_eq!(
            c.holds(&Observation::Each(vec![Observation::Value(0.01)])),
            None
        );
        assert_eq!(c.holds(&Observation::Values(vec![0.01])), None);
        // A failing part does not hide a later part's wrong observation.
        assert_eq!(
            c.holds(&Observation::Each(vec![
                Observation::Value(0.06),
                Observation::Value(1.0)
            ])),
            None
        );
    }

    // --- aec_rig section ---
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
}
