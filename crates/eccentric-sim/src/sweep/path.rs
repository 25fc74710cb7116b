//! Writing a value at a field path of a scenario document, keeping the rest of the file
//! as it was (comments, layout, the other values: `toml_edit`).
//!
//! A path is keys separated by `.`, each optionally followed by `[index]`:
//! `reference.amplitude`, `disturbance.harmonics[0].amplitude`. In an array of tables
//! whose tables have a `name` (the `[[controller]]` tables, the metrics windows) a key
//! selects the table of that name: `controller.aec.gamma` is the `gamma` of the
//! controller named `aec`, whatever its position. A missing key is added (with a
//! missing table on the way: `sensor.seed` in a file without `[sensor]`), so that a
//! field left at its default can be swept; whether the scenario knows the field is then
//! the scenario parser's to say.

use super::set::Value;
use toml_edit::{DocumentMut, InlineTable, Item, Table, TableLike};

/// One step of a path.
#[derive(Debug, Clone, PartialEq)]
enum Segment {
    Key(String),
    Index(usize),
}

/// Splits a path whose syntax was checked (`set::Axis::new`).
fn segments(path: &str) -> Vec<Segment> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let mut pieces = part.split('[');
        if let Some(key) = pieces.next() {
            out.push(Segment::Key(key.to_owned()));
        }
        for index in pieces {
            if let Ok(i) = index.trim_end_matches(']').parse() {
                out.push(Segment::Index(i));
            }
        }
    }
    out
}

/// What was written: the field in the scenario errors' notation (`controller[0].gamma`)
/// and the type of the value it replaced, if there was one.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Written {
    pub field: String,
    pub previous: Option<&'static str>,
}

/// The kind of a TOML value, as [`Value::kind`] names it.
fn kind(v: &toml_edit::Value) -> &'static str {
    match v {
        toml_edit::Value::Integer(_) => "an integer",
        toml_edit::Value::Float(_) => "a float",
        toml_edit::Value::Boolean(_) => "a boolean",
        toml_edit::Value::String(_) => "a string",
        toml_edit::Value::Datetime(_) => "a date",
        toml_edit::Value::Array(_) => "an array",
        toml_edit::Value::InlineTable(_) => "a table",
    }
}

enum Node<'a> {
    /// A table, and whether it is inline (a table created inside it is inline too).
    Table(&'a mut dyn TableLike, bool),
    Item(&'a mut Item),
    Value(&'a mut toml_edit::Value),
}

fn push_key(field: &mut String, key: &str) {
    if !field.is_empty() {
        field.push('.');
    }
    field.push_str(key);
}

fn named(name: &str) -> impl Fn(Option<&toml_edit::Value>) -> bool + '_ {
    move |v| v.and_then(toml_edit::Value::as_str) == Some(name)
}

/// Writes `value` at `path` in `doc` (see the module docs).
pub(crate) fn write(doc: &mut DocumentMut, path: &str, value: &Value) -> Result<Written, String> {
    let segs = segments(path);
    let mut field = String::new();
    let previous = walk(
        Node::Table(doc.as_table_mut(), false),
        &segs,
        value,
        &mut field,
    )?;
    Ok(Written { field, previous })
}

fn replace(slot: &mut toml_edit::Value, value: &Value) -> &'static str {
    let previous = kind(slot);
    let decor = slot.decor().clone();
    let mut new = value.to_toml();
    *new.decor_mut() = decor;
    *slot = new;
    previous
}

fn walk(
    node: Node<'_>,
    segs: &[Segment],
    value: &Value,
    field: &mut String,
) -> Result<Option<&'static str>, String> {
    let Some((seg, rest)) = segs.split_first() else {
        return Ok(None);
    };
    let here = field.clone();
    let describe = |what: &str| {
        if here.is_empty() {
            what.to_owned()
        } else {
            format!("`{here}` is {what}")
        }
    };
    match (node, seg) {
        (Node::Table(t, inline), Segment::Key(k)) => {
            push_key(field, k);
            if rest.is_empty() {
                return match t.get_mut(k) {
                    Some(Item::Value(v)) => Ok(Some(replace(v, value))),
                    Some(Item::None) | None => {
                        t.insert(k, Item::Value(value.to_toml()));
                        Ok(None)
                    }
                    Some(other) => Err(format!(
                        "`{field}` is {}, not a value that can be set",
                        if other.is_array_of_tables() {
                            "an array of tables"
                        } else {
                            "a table"
                        }
                    )),
                };
            }
            if t.get(k).is_none_or(Item::is_none) {
                let table = if inline {
                    Item::Value(toml_edit::Value::InlineTable(InlineTable::new()))
                } else {
                    Item::Table(Table::new())
                };
                t.insert(k, table);
            }
            let child = t
                .get_mut(k)
                .ok_or_else(|| format!("`{field}` cannot be created"))?;
            walk(Node::Item(child), rest, value, field)
        }
        (Node::Item(item), _) => match item {
            Item::Value(v) => walk(Node::Value(v), segs, value, field),
            Item::Table(t) => walk(Node::Table(t, false), segs, value, field),
            Item::ArrayOfTables(a) => {
                let index = match seg {
                    Segment::Index(i) => *i,
                    Segment::Key(name) => a
                        .iter()
                        .position(|t| named(name)(t.get("name").and_then(Item::as_value)))
                        .ok_or_else(|| {
                            let names: Vec<&str> = a
                                .iter()
                                .filter_map(|t| t.get("name").and_then(Item::as_str))
                                .collect();
                            format!(
                                "no `{here}` is named `{name}` (the names are {})",
                                names.join(", ")
                            )
                        })?,
                };
                let len = a.len();
                field.push_str(&format!("[{index}]"));
                let table = a.get_mut(index).ok_or_else(|| {
                    format!("`{here}` has {len} table(s): there is no index {index}")
                })?;
                walk(Node::Table(table, false), rest, value, field)
            }
            Item::None => Err(describe("missing")),
        },
        (Node::Value(toml_edit::Value::InlineTable(t)), Segment::Key(_)) => {
            walk(Node::Table(t, true), segs, value, field)
        }
        (Node::Value(toml_edit::Value::Array(a)), seg) => {
            let index = match seg {
                Segment::Index(i) => *i,
                Segment::Key(name) => a
                    .iter()
                    .position(|v| named(name)(v.as_inline_table().and_then(|t| t.get("name"))))
                    .ok_or_else(|| format!("no table of `{here}` is named `{name}`"))?,
            };
            let len = a.len();
            field.push_str(&format!("[{index}]"));
            let slot = a.get_mut(index).ok_or_else(|| {
                format!("`{here}` has {len} element(s): there is no index {index}")
            })?;
            if rest.is_empty() {
                Ok(Some(replace(slot, value)))
            } else {
                walk(Node::Value(slot), rest, value, field)
            }
        }
        (Node::Value(v), _) => Err(describe(&format!("{}, it has no fields", kind(v)))),
        (Node::Table(..), Segment::Index(i)) => {
            Err(describe(&format!("a table, it has no element [{i}]")))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name = \"x\"\n\n[reference]\ntype = \"sinusoid\"\namplitude = 20.0 # rad/s\n\n[disturbance]\nharmonics = [{ amplitude = 0.1, phase = 3.0 }]\n\n[[controller]]\nname = \"pi\"\nkp = 1.0\n\n[[controller]]\nname = \"aec\"\ngamma = 5.0\n\n[metrics]\nwindows = [{ name = \"after\", start = 9.0, end = 10.0 }]\n";

    fn set(path: &str, value: Value) -> Result<(String, Written), String> {
        let mut doc: DocumentMut = TEXT.parse().unwrap();
        let w = write(&mut doc, path, &value)?;
        Ok((doc.to_string(), w))
    }

    #[test]
    fn writes_in_place_keeping_the_file() {
        let (text, w) = set("reference.amplitude", Value::Float(7.5)).unwrap();
        assert_eq!(
            text,
            TEXT.replace("amplitude = 20.0 #", "amplitude = 7.5 #")
        );
        assert_eq!(
            w,
            Written {
                field: "reference.amplitude".into(),
                previous: Some("a float")
            }
        );
        let (text, w) = set("controller.aec.gamma", Value::Integer(2)).unwrap();
        assert_eq!(text, TEXT.replace("gamma = 5.0", "gamma = 2"));
        assert_eq!(w.field, "controller[1].gamma");
        let (text, w) = set("disturbance.harmonics[0].amplitude", Value::Float(0.25)).unwrap();
        assert!(
            text.contains("harmonics = [{ amplitude = 0.25, phase = 3.0 }]"),
            "{text}"
        );
        assert_eq!(w.field, "disturbance.harmonics[0].amplitude");
        let (text, w) = set("metrics.windows.after.start", Value::Float(8.0)).unwrap();
        assert!(text.contains("start = 8.0"), "{text}");
        assert_eq!(w.field, "metrics.windows[0].start");
        let (_, w) = set("controller[0].kp", Value::Float(2.0)).unwrap();
        assert_eq!(w.field, "controller[0].kp");
    }

    #[test]
    fn adds_missing_fields_and_tables() {
        let (text, w) = set("controller.aec.substeps", Value::Integer(4)).unwrap();
        assert!(text.contains("gamma = 5.0\nsubsteps = 4\n"), "{text}");
        assert_eq!(w.previous, None);
        let (text, w) = set("sensor.seed", Value::Integer(9)).unwrap();
        assert!(text.ends_with("[sensor]\nseed = 9\n"), "{text}");
        assert_eq!(w.field, "sensor.seed");
        let parsed: toml::Table = toml::from_str(&text).unwrap();
        assert_eq!(parsed["sensor"]["seed"].as_integer(), Some(9));
    }

    #[test]
    fn refuses_paths_that_do_not_lead_to_a_value() {
        for (path, needle) in [
            (
                "controller.lqr.gamma",
                "no `controller` is named `lqr` (the names are pi, aec)",
            ),
            ("controller[5].gamma", "no index 5"),
            (
                "reference.amplitude.x",
                "`reference.amplitude` is a float, it has no fields",
            ),
            ("reference", "is a table, not a value"),
            ("controller", "is an array of tables"),
            ("disturbance.harmonics[3].amplitude", "no index 3"),
            ("name[0]", "is a string"),
        ] {
            let e = set(path, Value::Float(1.0)).unwrap_err();
            assert!(e.contains(needle), "{path}: {e}");
        }
    }
}
