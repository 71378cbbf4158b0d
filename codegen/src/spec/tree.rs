//! A TOML document as a tree that keeps the byte span of every key and value.
//!
//! We do not deserialize the spec straight into typed structs: serde's derived
//! errors ("missing field", "unknown field", "invalid type") would have to be
//! recognised by their message text to pick a [`SpecErrorKind`], and they
//! carry no span for missing keys. Instead the document is read once into this
//! generic tree (toml does the syntax, we keep the spans) and validated by hand
//! in `build.rs`, which then knows the exact key, line and kind of every error.
//!
//! [`SpecErrorKind`]: super::SpecErrorKind

use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};
use std::fmt;
use std::ops::Range;

// The field names by which toml 0.8 (through serde_spanned 0.6) recognises a
// request for a span. `toml::Spanned<T>` cannot be used directly: it fails
// where toml has no span to offer (implicit tables, the keys of a datetime's
// internal map), whereas this visitor falls back to an unspanned value. The
// unit test `spans_are_recorded` fails loudly if a toml upgrade renames them.
const SPANNED_NAME: &str = "$__serde_spanned_private_Spanned";
const SPANNED_START: &str = "$__serde_spanned_private_start";
const SPANNED_END: &str = "$__serde_spanned_private_end";
const SPANNED_VALUE: &str = "$__serde_spanned_private_value";
const SPANNED_FIELDS: &[&str] = &[SPANNED_START, SPANNED_END, SPANNED_VALUE];
// toml 0.8 hands a datetime to `deserialize_any` as a one-entry map with this key.
const DATETIME_FIELD: &str = "$__toml_private_datetime";

/// A TOML value with its byte span in the source, when toml knows it.
#[derive(Clone, Debug)]
pub(crate) struct Node {
    pub span: Option<Range<usize>>,
    pub value: Value,
}

/// The TOML value kinds.
#[derive(Clone, Debug)]
pub(crate) enum Value {
    Str(String),
    Int(i64),
    Float(f64),
    Bool(bool),
    /// No spec key takes a datetime, but `[meta]` may hold one.
    Datetime,
    Array(Vec<Node>),
    /// Entries in document order; the key nodes carry the keys' spans.
    Table(Vec<(Node, Node)>),
}

impl Value {
    /// The TOML type name, for "expected a string, found an integer" messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::Str(_) => "a string",
            Value::Int(_) => "an integer",
            Value::Float(_) => "a float",
            Value::Bool(_) => "a boolean",
            Value::Datetime => "a datetime",
            Value::Array(_) => "an array",
            Value::Table(_) => "a table",
        }
    }
}

impl Node {
    /// The key text of a key node (keys are always strings).
    pub fn key_str(&self) -> &str {
        match &self.value {
            Value::Str(s) => s,
            _ => "",
        }
    }
}

impl<'de> de::Deserialize<'de> for Node {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Node, D::Error> {
        // Ask for a span; deserializers that have none answer as `deserialize_any`.
        d.deserialize_struct(SPANNED_NAME, SPANNED_FIELDS, NodeVisitor)
    }
}

/// Deserializes the value inside a span wrapper without asking for a span
/// again (which would recurse forever).
struct Plain;

impl<'de> DeserializeSeed<'de> for Plain {
    type Value = Node;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Node, D::Error> {
        d.deserialize_any(NodeVisitor)
    }
}

struct NodeVisitor;

fn plain(value: Value) -> Node {
    Node { span: None, value }
}

impl<'de> Visitor<'de> for NodeVisitor {
    type Value = Node;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a TOML value")
    }

    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Node, E> {
        Ok(plain(Value::Bool(v)))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Node, E> {
        Ok(plain(Value::Int(v)))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Node, E> {
        // TOML integers are i64; this only guards other deserializers.
        i64::try_from(v)
            .map(|v| plain(Value::Int(v)))
            .map_err(|_| E::custom("integer out of range"))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Node, E> {
        Ok(plain(Value::Float(v)))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Node, E> {
        Ok(plain(Value::Str(v.to_string())))
    }
    fn visit_string<E: de::Error>(self, v: String) -> Result<Node, E> {
        Ok(plain(Value::Str(v)))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Node, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element::<Node>()? {
            items.push(item);
        }
        Ok(plain(Value::Array(items)))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Node, A::Error> {
        let Some(first) = map.next_key::<Node>()? else {
            return Ok(plain(Value::Table(Vec::new())));
        };
        match first.key_str() {
            SPANNED_START => {
                let start: usize = map.next_value()?;
                let _ = map.next_key::<Node>()?; // SPANNED_END
                let end: usize = map.next_value()?;
                let _ = map.next_key::<Node>()?; // SPANNED_VALUE
                let mut inner = map.next_value_seed(Plain)?;
                inner.span = Some(start..end);
                Ok(inner)
            }
            DATETIME_FIELD => {
                let _: de::IgnoredAny = map.next_value()?;
                Ok(plain(Value::Datetime))
            }
            _ => {
                let mut entries = vec![(first, map.next_value::<Node>()?)];
                while let Some(k) = map.next_key::<Node>()? {
                    let v = map.next_value::<Node>()?;
                    entries.push((k, v));
                }
                Ok(plain(Value::Table(entries)))
            }
        }
    }
}

/// Maps byte offsets to 1-based line numbers.
#[derive(Clone, Debug)]
pub(crate) struct LineIndex {
    starts: Vec<usize>,
}

impl LineIndex {
    pub fn new(text: &str) -> LineIndex {
        let mut starts = vec![0];
        starts.extend(
            text.bytes()
                .enumerate()
                .filter(|(_, b)| *b == b'\n')
                .map(|(i, _)| i + 1),
        );
        LineIndex { starts }
    }

    /// The 1-based line holding byte `offset`.
    pub fn line(&self, offset: usize) -> usize {
        match self.starts.binary_search(&offset) {
            Ok(i) => i + 1,
            Err(i) => i, // `starts[0] == 0`, so `i >= 1`
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_are_recorded() {
        let text = "a = 1\n[t]\nb = [\"x\",\n  \"y\"]\nd = 1979-05-27\n";
        let root: Node = toml::from_str(text).unwrap();
        let lines = LineIndex::new(text);
        let Value::Table(top) = &root.value else {
            panic!("not a table")
        };
        let (k, v) = &top[0];
        assert_eq!(k.key_str(), "a");
        assert_eq!(lines.line(k.span.clone().unwrap().start), 1);
        assert!(matches!(v.value, Value::Int(1)));
        let (_, t) = &top[1];
        let Value::Table(inner) = &t.value else {
            panic!("not a table")
        };
        let (kb, vb) = &inner[0];
        assert_eq!(lines.line(kb.span.clone().unwrap().start), 3);
        let Value::Array(items) = &vb.value else {
            panic!("not an array")
        };
        assert_eq!(lines.line(items[1].span.clone().unwrap().start), 4);
        assert!(matches!(&inner[1].1.value, Value::Datetime));
    }

    #[test]
    fn line_index() {
        let l = LineIndex::new("ab\ncd\n\nx");
        assert_eq!(l.line(0), 1);
        assert_eq!(l.line(2), 1);
        assert_eq!(l.line(3), 2);
        assert_eq!(l.line(6), 3);
        assert_eq!(l.line(7), 4);
    }
}
