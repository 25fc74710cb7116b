//! Where in a scenario file a value is: field paths, spans, lines, and the error that
//! names them.

use serde::de::DeserializeOwned;
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// One step of a [`FieldPath`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Segment {
    /// A table key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// The path of a value in a document, written `controller[1].kv`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct FieldPath(pub Vec<Segment>);

impl FieldPath {
    /// The path of a top-level key.
    pub fn root(key: &str) -> Self {
        Self(vec![Segment::Key(key.to_owned())])
    }

    /// This path extended by a key.
    pub fn key(&self, key: &str) -> Self {
        let mut p = self.clone();
        p.0.push(Segment::Key(key.to_owned()));
        p
    }

    /// This path extended by an index.
    pub fn index(&self, i: usize) -> Self {
        let mut p = self.clone();
        p.0.push(Segment::Index(i));
        p
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            return f.write_str("(document)");
        }
        for (i, s) in self.0.iter().enumerate() {
            match s {
                Segment::Key(k) if i == 0 => write!(f, "{k}")?,
                Segment::Key(k) => write!(f, ".{k}")?,
                Segment::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

/// A scenario that could not be loaded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{}: cannot read the scenario: {message}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The operating system's reason.
        message: String,
    },
    /// The file was read but is not a valid scenario.
    #[error("{}:{line}:{column}: {field}: {message}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The offending field, as a path (`controller[0].kv`).
        field: String,
        /// What is wrong.
        message: String,
    },
}

impl ScenarioError {
    /// The field path of an [`ScenarioError::Invalid`] error.
    pub fn field(&self) -> Option<&str> {
        match self {
            ScenarioError::Invalid { field, .. } => Some(field),
            ScenarioError::Io { .. } => None,
        }
    }

    /// The line of an [`ScenarioError::Invalid`] error.
    pub fn line(&self) -> Option<usize> {
        match self {
            ScenarioError::Invalid { line, .. } => Some(*line),
            ScenarioError::Io { .. } => None,
        }
    }
}

/// The largest input file read: 16 MiB (a scenario with a calibrated table of 10⁵
/// entries is about 2 MiB).
pub const MAX_INPUT_BYTES: u64 = 16 << 20;

/// Reads a text input file, refusing what is not a regular file (a device such as
/// `/dev/urandom` would be read until memory runs out, a FIFO would block until a writer
/// comes) and anything larger than `cap` bytes, with a message that says which limit.
/// The type is checked before the file is opened (opening a FIFO blocks), and the read
/// itself stops at `cap + 1` bytes in case the file grows meanwhile.
pub fn read_input(path: &Path, cap: u64) -> Result<String, String> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        let what = if meta.is_dir() {
            "a directory"
        } else {
            "not a regular file (a device, a FIFO or a socket)"
        };
        return Err(format!("{what}: only regular files are read"));
    }
    if meta.len() > cap {
        return Err(format!(
            "{} bytes is larger than the {cap} bytes an input file may have",
            meta.len()
        ));
    }
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(cap + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > cap {
        return Err(format!(
            "the file grew beyond the {cap} bytes an input file may have while it was read"
        ));
    }
    String::from_utf8(bytes).map_err(|e| format!("not UTF-8 text: {e}"))
}

/// A parsed scenario document with the spans of all its keys and values.
pub struct Document<'a> {
    file: &'a Path,
    text: &'a str,
    root: Spanned<DeTable<'a>>,
}

impl<'a> Document<'a> {
    /// Parses `text` (read from `file`); a syntax error is reported at its position.
    pub fn parse(file: &'a Path, text: &'a str) -> Result<Self, ScenarioError> {
        match DeTable::parse(text) {
            Ok(root) => Ok(Self { file, text, root }),
            Err(e) => {
                let offset = e.span().map_or(0, |s| s.start);
                let (line, column) = line_column(text, offset);
                Err(ScenarioError::Invalid {
                    file: file.to_owned(),
                    line,
                    column,
                    field: "(syntax)".to_owned(),
                    message: e.message().to_owned(),
                })
            }
        }
    }

    /// The top-level table.
    pub fn root(&self) -> &DeTable<'a> {
        self.root.get_ref()
    }

    /// An error at byte `offset`.
    fn error_at_offset(&self, offset: usize, field: &FieldPath, message: String) -> ScenarioError {
        let (line, column) = line_column(self.text, offset);
        ScenarioError::Invalid {
            file: self.file.to_owned(),
            line,
            column,
            field: field.to_string(),
            message,
        }
    }

    /// An error about the value at `path`, or, if that key is absent (a default was
    /// used), about the nearest enclosing table that is present.
    pub fn error(&self, path: &FieldPath, message: impl Into<String>) -> ScenarioError {
        let offset = self.span_of(path).map_or(0, |s| s.start);
        self.error_at_offset(offset, path, message.into())
    }

    /// The span of the value at `path`, or of its nearest present ancestor.
    fn span_of(&self, path: &FieldPath) -> Option<Range<usize>> {
        let mut best = None;
        let mut current: Option<&Spanned<DeValue<'a>>> = None;
        let mut table: Option<&DeTable<'a>> = Some(self.root.get_ref());
        for seg in &path.0 {
            let next = match (seg, table, current.map(|c| c.get_ref())) {
                (Segment::Key(k), Some(t), _) => t.get(k.as_str()),
                (Segment::Index(i), _, Some(DeValue::Array(a))) => a.get(*i),
                _ => None,
            };
            let Some(next) = next else { break };
            best = Some(next.span());
            current = Some(next);
            table = match next.get_ref() {
                DeValue::Table(t) => Some(t),
                _ => None,
            };
        }
        best
    }

    /// The value at `path`, if present.
    pub fn get(&self, path: &FieldPath) -> Option<&Spanned<DeValue<'a>>> {
        let mut current: Option<&Spanned<DeValue<'a>>> = None;
        for seg in &path.0 {
            current = match (seg, current.map(|c| c.get_ref())) {
                (Segment::Key(k), None) => self.root.get_ref().get(k.as_str()),
                (Segment::Key(k), Some(DeValue::Table(t))) => t.get(k.as_str()),
                (Segment::Index(i), Some(DeValue::Array(a))) => a.get(*i),
                _ => None,
            };
            current?;
        }
        current
    }

    /// The innermost key path whose key or value span contains `span`.
    fn path_at(&self, span: &Range<usize>) -> FieldPath {
        fn walk(
            value: &DeValue<'_>,
            span: &Range<usize>,
            path: &mut FieldPath,
            best: &mut FieldPath,
        ) {
            let contains =
                |s: Range<usize>| s.start <= span.start && span.end <= s.end.max(s.start + 1);
            match value {
                DeValue::Table(t) => {
                    for (k, v) in t.iter() {
                        path.0.push(Segment::Key(k.get_ref().to_string()));
                        if (contains(k.span()) || contains(v.span())) && path.0.len() > best.0.len()
                        {
                            *best = path.clone();
                        }
                        walk(v.get_ref(), span, path, best);
                        path.0.pop();
                    }
                }
                DeValue::Array(a) => {
                    for (i, v) in a.iter().enumerate() {
                        path.0.push(Segment::Index(i));
                        if contains(v.span()) && path.0.len() > best.0.len() {
                            *best = path.clone();
                        }
                        walk(v.get_ref(), span, path, best);
                        path.0.pop();
                    }
                }
                _ => {}
            }
        }
        let mut best = FieldPath::default();
        let root = DeValue::Table(self.root.get_ref().clone());
        walk(&root, span, &mut FieldPath::default(), &mut best);
        best
    }

    /// Deserialises the table at `path` into `T`, leaving out the keys in `skip` (a
    /// discriminant such as `type`, read separately). `T` should deny unknown fields.
    pub fn section<T: DeserializeOwned>(
        &self,
        path: &FieldPath,
        value: &Spanned<DeValue<'a>>,
        skip: &[&str],
    ) -> Result<T, ScenarioError> {
        let DeValue::Table(table) = value.get_ref() else {
            return Err(self.error(
                path,
                format!("expected a table, found {}", value.get_ref().type_str()),
            ));
        };
        let mut table = table.clone();
        for k in skip {
            table.remove(*k);
        }
        T::deserialize(toml::de::Deserializer::from(Spanned::new(
            value.span(),
            table,
        )))
        .map_err(|e| self.serde_error(path, &e))
    }

    /// Deserialises a single value (not necessarily a table).
    pub fn value<T: DeserializeOwned>(
        &self,
        path: &FieldPath,
        value: &Spanned<DeValue<'a>>,
    ) -> Result<T, ScenarioError> {
        // Wrap the value in a one-key table so that the table deserializer can read it.
        use serde::Deserialize;
        #[derive(Deserialize)]
        struct Wrap<T> {
            v: T,
        }
        let mut t = DeTable::new();
        t.insert(Spanned::new(value.span(), "v".into()), value.clone());
        Wrap::<T>::deserialize(toml::de::Deserializer::from(Spanned::new(value.span(), t)))
            .map(|w| w.v)
            .map_err(|e| {
                let offset = e.span().map_or(value.span().start, |s| s.start);
                self.error_at_offset(offset, path, e.message().replace("`v`", "value"))
            })
    }

    /// Maps a deserialisation error inside the section at `section` to its field.
    fn serde_error(&self, section: &FieldPath, e: &toml::de::Error) -> ScenarioError {
        let span = e.span().unwrap_or(0..0);
        let mut field = self.path_at(&span);
        if field.0.len() < section.0.len() {
            field = section.clone();
        }
        // "missing field `x`" points at the table: name the missing field itself.
        let message = e.message().to_owned();
        if let Some(name) = message
            .strip_prefix("missing field `")
            .and_then(|rest| rest.split('`').next())
        {
            field = field.key(name);
        }
        self.error_at_offset(span.start, &field, message)
    }
}

/// 1-based line and column (in characters) of byte `offset`.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_and_columns() {
        let t = "a = 1\nbb = 2\n";
        assert_eq!(line_column(t, 0), (1, 1));
        assert_eq!(line_column(t, 6), (2, 1));
        assert_eq!(line_column(t, 11), (2, 6));
    }

    #[test]
    fn paths_display_like_toml_keys() {
        let p = FieldPath::root("controller").index(1).key("kv");
        assert_eq!(p.to_string(), "controller[1].kv");
    }

    #[test]
    fn finds_values_and_their_lines() {
        let text =
            "name = \"x\"\n[[controller]]\nname = \"a\"\n[[controller]]\nname = \"b\"\nkv = 3\n";
        let file = Path::new("s.toml");
        let doc = Document::parse(file, text).unwrap();
        let p = FieldPath::root("controller").index(1).key("kv");
        let err = doc.error(&p, "bad");
        assert_eq!(err.line(), Some(6));
        assert_eq!(err.field(), Some("controller[1].kv"));
        // An absent key is reported at its table.
        let p = FieldPath::root("controller").index(1).key("k0");
        assert_eq!(doc.error(&p, "bad").line(), Some(4));
        assert!(
            doc.get(&FieldPath::root("controller").index(0).key("name"))
                .is_some()
        );
    }
}
