//! `--set PATH=VALUES`: the values one axis of a sweep takes.
//!
//! `VALUES` is a comma-separated list whose items are TOML scalars (`5`, `2.5`, `1e-3`,
//! `true`, `"exact"`; a bare word such as `exact` is taken as a string) or ranges
//! `start:stop:step`. A range includes `stop` when it falls on the grid of steps, and
//! is computed in decimal: `0.1:0.3:0.1` is `0.1, 0.2, 0.3` (each the `f64` nearest to
//! the decimal value, never an accumulated sum such as `0.30000000000000004`). A range
//! whose three bounds are integers (no `.`, no exponent) gives integers, so that it can
//! set an integer field (`substeps`); otherwise it gives floats.

use std::fmt;

/// A value a sweep writes into a scenario: a TOML scalar.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A TOML integer.
    Integer(i64),
    /// A TOML float.
    Float(f64),
    /// A TOML boolean.
    Boolean(bool),
    /// A TOML string.
    String(String),
}

impl Value {
    /// The TOML type's name, for messages.
    pub fn kind(&self) -> &'static str {
        match self {
            Value::Integer(_) => "an integer",
            Value::Float(_) => "a float",
            Value::Boolean(_) => "a boolean",
            Value::String(_) => "a string",
        }
    }

    /// The value as a `toml_edit` value.
    pub(crate) fn to_toml(&self) -> toml_edit::Value {
        match self {
            Value::Integer(v) => toml_edit::Value::from(*v),
            Value::Float(v) => toml_edit::Value::from(*v),
            Value::Boolean(v) => toml_edit::Value::from(*v),
            Value::String(v) => toml_edit::Value::from(v.as_str()),
        }
    }

    /// Parses one list item: a TOML scalar, or else a bare string.
    fn parse_item(item: &str) -> Result<Self, String> {
        match item.parse::<toml_edit::Value>() {
            Ok(toml_edit::Value::Integer(v)) => Ok(Value::Integer(*v.value())),
            Ok(toml_edit::Value::Float(v)) => Ok(Value::Float(*v.value())),
            Ok(toml_edit::Value::Boolean(v)) => Ok(Value::Boolean(*v.value())),
            Ok(toml_edit::Value::String(v)) => Ok(Value::String(v.value().clone())),
            Ok(other) => Err(format!(
                "`{item}` is {}: only numbers, booleans and strings can be swept",
                other.type_name()
            )),
            Err(_) if item.starts_with(['"', '\'']) => {
                Err(format!("`{item}` is not a valid TOML string"))
            }
            Err(_) => Ok(Value::String(item.to_owned())),
        }
    }
}

/// The form written into `sweep.csv`: integers and booleans as TOML writes them, floats
/// in the shortest form that reads back to the same `f64` (as the traces), strings
/// unquoted.
impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Integer(v) => write!(f, "{v}"),
            Value::Float(v) => f.write_str(ryu::Buffer::new().format(*v)),
            Value::Boolean(v) => write!(f, "{v}"),
            Value::String(v) => f.write_str(v),
        }
    }
}

/// One axis of a sweep: a field path and the values it takes, in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The field, as `--set` names it (`controller.aec.gamma`, `reference.amplitude`).
    pub path: String,
    /// The values, in the order the grid visits them.
    pub values: Vec<Value>,
}

/// The most values one axis may take (a range beyond this is a typo, not a study).
pub const MAX_AXIS_VALUES: usize = 10_000_000;

impl Axis {
    /// An axis from its path and values (at least one).
    pub fn new(path: &str, values: Vec<Value>) -> Result<Self, String> {
        check_path_syntax(path)?;
        if values.is_empty() {
            return Err(format!("`{path}` needs at least one value"));
        }
        Ok(Self {
            path: path.to_owned(),
            values,
        })
    }

    /// Parses `PATH=VALUES` (see the module docs).
    pub fn parse(spec: &str) -> Result<Self, String> {
        let Some((path, values)) = spec.split_once('=') else {
            return Err("expected PATH=VALUES (for example controller.aec.gamma=1,2,5)".into());
        };
        let (path, values) = (path.trim(), values.trim());
        if values.is_empty() {
            return Err(format!("`{path}` has no value after `=`"));
        }
        let mut out = Vec::new();
        for item in values.split(',').map(str::trim) {
            if item.is_empty() {
                return Err(format!("an empty item in `{values}`"));
            }
            if item.contains(':') && !item.starts_with(['"', '\'']) {
                out.extend(range(item)?);
            } else {
                out.push(Value::parse_item(item)?);
            }
            if out.len() > MAX_AXIS_VALUES {
                return Err(format!("more than {MAX_AXIS_VALUES} values"));
            }
        }
        Self::new(path, out)
    }
}

/// A path is dot-separated keys, each optionally followed by `[index]`s.
fn check_path_syntax(path: &str) -> Result<(), String> {
    let bad = || {
        format!(
            "`{path}` is not a field path (keys separated by `.`, such as controller.aec.gamma or disturbance.harmonics[0].amplitude)"
        )
    };
    if path.is_empty() {
        return Err(bad());
    }
    for segment in path.split('.') {
        let key = segment.split('[').next().unwrap_or("");
        if key.is_empty()
            || !key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(bad());
        }
        let mut rest = &segment[key.len()..];
        while !rest.is_empty() {
            let Some(inner) = rest.strip_prefix('[').and_then(|r| r.split_once(']')) else {
                return Err(bad());
            };
            if inner.0.parse::<usize>().is_err() {
                return Err(bad());
            }
            rest = inner.1;
        }
    }
    Ok(())
}

/// A decimal number `mantissa · 10^exponent`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Decimal {
    mantissa: i128,
    exponent: i32,
    /// Written without a fraction or an exponent.
    integer: bool,
}

fn decimal(s: &str) -> Option<Decimal> {
    let s = s.replace('_', "");
    let (body, exp) = match s.find(['e', 'E']) {
        Some(i) => (&s[..i], s[i + 1..].parse::<i32>().ok()?),
        None => (&s[..], 0),
    };
    let (negative, body) = match body.strip_prefix('-') {
        Some(b) => (true, b),
        None => (false, body.strip_prefix('+').unwrap_or(body)),
    };
    let (int, frac) = body.split_once('.').unwrap_or((body, ""));
    if int.is_empty() && frac.is_empty() {
        return None;
    }
    if !int.chars().chain(frac.chars()).all(|c| c.is_ascii_digit()) || int.len() + frac.len() > 30 {
        return None;
    }
    let digits: i128 = format!("{int}{frac}").parse().ok()?;
    Some(Decimal {
        mantissa: if negative { -digits } else { digits },
        exponent: exp.checked_sub(i32::try_from(frac.len()).ok()?)?,
        integer: !s.contains(['.', 'e', 'E']),
    })
}

/// `start:stop:step`, inclusive of `stop` when it is on the grid.
fn range(item: &str) -> Result<Vec<Value>, String> {
    let parts: Vec<&str> = item.split(':').map(str::trim).collect();
    let [a, b, c] = parts.as_slice() else {
        return Err(format!("`{item}` is not a range start:stop:step"));
    };
    let parse = |s: &str, what: &str| {
        decimal(s).ok_or_else(|| format!("the {what} `{s}` of the range `{item}` is not a number"))
    };
    let (start, stop, step) = (parse(a, "start")?, parse(b, "stop")?, parse(c, "step")?);
    if step.mantissa == 0 {
        return Err(format!("the range `{item}` has a step of 0"));
    }
    let exponent = start.exponent.min(stop.exponent).min(step.exponent);
    let scale = |d: Decimal| -> Result<i128, String> {
        let shift = u32::try_from(d.exponent - exponent).unwrap_or(u32::MAX);
        10i128
            .checked_pow(shift)
            .and_then(|p| d.mantissa.checked_mul(p))
            .ok_or_else(|| format!("the range `{item}` has too many digits"))
    };
    let (m0, m1, dm) = (scale(start)?, scale(stop)?, scale(step)?);
    let count = (m1 - m0) / dm;
    if count < 0 {
        return Err(format!(
            "the range `{item}` is empty: the step goes away from the stop"
        ));
    }
    let count = usize::try_from(count + 1)
        .ok()
        .filter(|&n| n <= MAX_AXIS_VALUES)
        .ok_or_else(|| format!("the range `{item}` has more than {MAX_AXIS_VALUES} values"))?;
    let integers = start.integer && stop.integer && step.integer;
    (0..count)
        .map(|i| {
            let m = m0 + dm * i as i128;
            if integers {
                i64::try_from(m)
                    .map(Value::Integer)
                    .map_err(|_| format!("the range `{item}` leaves the 64-bit integers"))
            } else {
                // The decimal string is rounded to the nearest f64 by the parser.
                format!("{m}e{exponent}")
                    .parse::<f64>()
                    .map(Value::Float)
                    .map_err(|e| e.to_string())
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn floats(spec: &str) -> Vec<f64> {
        Axis::parse(spec)
            .unwrap()
            .values
            .into_iter()
            .map(|v| match v {
                Value::Float(x) => x,
                other => panic!("{other:?}"),
            })
            .collect()
    }

    #[test]
    fn lists_and_ranges() {
        let a = Axis::parse("controller.aec.gamma=1,2,5.5,10").unwrap();
        assert_eq!(a.path, "controller.aec.gamma");
        assert_eq!(
            a.values,
            [
                Value::Integer(1),
                Value::Integer(2),
                Value::Float(5.5),
                Value::Integer(10)
            ]
        );
        assert_eq!(
            floats("reference.amplitude=5.0:40:5"),
            [5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0]
        );
        // Decimal, not accumulated: 0.3 is the f64 nearest to 0.3.
        assert_eq!(floats("x=0.1:0.3:0.1"), [0.1, 0.2, 0.3]);
        assert_eq!(floats("x=1e-3:3e-3:1e-3"), [1e-3, 2e-3, 3e-3]);
        // A stop off the grid is not reached; a falling range needs a negative step.
        assert_eq!(floats("x=0:1:0.4"), [0.0, 0.4, 0.8]);
        assert_eq!(floats("x=1:0:-0.5"), [1.0, 0.5, 0.0]);
        let ints = Axis::parse("controller.aec.substeps=1:3:1,10").unwrap();
        assert_eq!(
            ints.values,
            [
                Value::Integer(1),
                Value::Integer(2),
                Value::Integer(3),
                Value::Integer(10)
            ]
        );
        let words = Axis::parse("sensor.velocity=exact,\"difference\",true").unwrap();
        assert_eq!(
            words.values,
            [
                Value::String("exact".into()),
                Value::String("difference".into()),
                Value::Boolean(true)
            ]
        );
    }

    #[test]
    fn refuses_bad_specs() {
        for (spec, needle) in [
            ("gamma", "PATH=VALUES"),
            ("x=", "no value"),
            ("x=1,,2", "empty item"),
            ("x=1:5:0", "step of 0"),
            ("x=0.0:1:0", "step of 0"),
            ("x=5:1:1", "empty"),
            ("x=1:2", "not a range"),
            ("x=a:2:1", "not a number"),
            ("x=0:1e9:1e-3", "more than"),
            ("x=[1]", "only numbers"),
            (".x=1", "not a field path"),
            ("x[a]=1", "not a field path"),
            ("x=\"open", "not a valid TOML string"),
        ] {
            let e = Axis::parse(spec).unwrap_err();
            assert!(e.contains(needle), "{spec}: {e}");
        }
        assert!(Axis::parse("disturbance.harmonics[0].amplitude=0.1").is_ok());
    }

    #[test]
    fn values_print_as_they_read_back() {
        assert_eq!(Value::Float(5.0).to_string(), "5.0");
        assert_eq!(Value::Float(0.1 + 0.2).to_string(), "0.30000000000000004");
        assert_eq!(Value::Integer(-3).to_string(), "-3");
        assert_eq!(Value::String("exact".into()).to_string(), "exact");
    }

    proptest! {
        /// An integer range has exactly the values a loop gives, and its float twin the
        /// nearest f64 of each (checked against a second computation, in f64 from
        /// integers: exact for these magnitudes).
        #[test]
        fn ranges_match_a_loop(start in -1000i64..1000, len in 0i64..50, step in 1i64..20, down in any::<bool>()) {
            let (stop, step) = if down { (start - len, -step) } else { (start + len, step) };
            let values = Axis::parse(&format!("x={start}:{stop}:{step}")).unwrap().values;
            let want: Vec<Value> = (0..).map(|i| start + i * step)
                .take_while(|v| if down { *v >= stop } else { *v <= stop })
                .map(Value::Integer).collect();
            prop_assert_eq!(&values, &want);
            let tenths = floats(&format!("x={:?}:{:?}:{:?}", start as f64 / 10.0, stop as f64 / 10.0, step as f64 / 10.0));
            let want: Vec<f64> = want.iter().map(|v| match v { Value::Integer(i) => *i as f64 / 10.0, _ => unreachable!() }).collect();
            prop_assert_eq!(tenths, want);
        }
    }
}
