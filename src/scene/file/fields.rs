//! The span-keeping TOML tree the scene reader checks field by field, and its accessors.

use std::fmt;
use std::ops::Range;
use std::path::Path;

use glam::Vec3;
use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use toml::Spanned;

use crate::{Error, Result};

// ---------------------------------------------------------------------------------------------
// Checking fields

/// The text being read and its path, for turning byte positions into error locations.
pub(super) struct Cx<'a> {
    pub(super) text: &'a str,
    pub(super) path: &'a Path,
}

impl Cx<'_> {
    pub(super) fn error(&self, at: usize, msg: impl Into<String>) -> Error {
        let (line, col) = line_col(self.text, at);
        Error::Scene {
            path: self.path.to_path_buf(),
            line,
            col,
            msg: msg.into(),
        }
    }

    pub(super) fn toml_error(&self, e: &toml::de::Error) -> Error {
        // toml's messages span several lines ("invalid array\nexpected `]`"); ours are one.
        let msg = e
            .message()
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect::<Vec<_>>()
            .join("; ");
        let msg = if msg.is_empty() {
            "invalid TOML syntax".to_owned()
        } else {
            format!("invalid TOML: {msg}")
        };
        self.error(e.span().map_or(0, |s| s.start), msg)
    }

    /// Where the value of the entry whose key spans `key` starts: after `key =`. Keys in table
    /// headers (`[camera]`) and the leading parts of dotted keys have no `=` after them; the
    /// key itself is the best place to point at then.
    pub(super) fn value_at(&self, key: &Range<usize>) -> usize {
        let Some(rest) = self.text.get(key.end..) else {
            return key.start;
        };
        let after_key = rest.trim_start_matches([' ', '\t']);
        match after_key.strip_prefix('=') {
            Some(value) => key.end + rest.len() - value.trim_start_matches([' ', '\t']).len(),
            None => key.start,
        }
    }
}

/// 1-based line and column (in characters) of byte offset `at`.
pub(super) fn line_col(text: &str, at: usize) -> (usize, usize) {
    let (mut line, mut col) = (1, 1);
    for (i, c) in text.char_indices() {
        if i >= at {
            break;
        }
        if c == '\n' {
            line += 1;
            col = 1;
        } else {
            col += 1;
        }
    }
    (line, col)
}

/// The dotted-path form of a key: bare if TOML allows it bare, quoted otherwise.
pub(super) fn key_segment(key: &str) -> String {
    let bare = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if bare {
        key.to_owned()
    } else {
        format!("{key:?}")
    }
}

pub(super) fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key_segment(key)
    } else {
        format!("{path}.{}", key_segment(key))
    }
}

/// A table being checked: fields are taken out one by one.
pub(super) struct Fields<'a> {
    pub(super) cx: &'a Cx<'a>,
    /// Dotted path of the table; empty for the document root.
    pub(super) path: String,
    /// Where the table is (its header, its key, or its first character).
    pub(super) at: usize,
    pub(super) entries: Vec<(Spanned<String>, Node)>,
}

impl<'a> Fields<'a> {
    /// Fails on the first field (in file order) that is not in `allowed`.
    pub(super) fn reject_unknown(&self, allowed: &[&str], owner: &str) -> Result<()> {
        let unknown = self
            .entries
            .iter()
            .map(|(key, _)| key)
            .filter(|key| !allowed.contains(&key.get_ref().as_str()))
            .min_by_key(|key| key.span().start);
        match unknown {
            Some(key) => Err(self.cx.error(
                key.span().start,
                format!(
                    "{}: unknown field ({owner} has: {})",
                    join(&self.path, key.get_ref()),
                    allowed.join(", ")
                ),
            )),
            None => Ok(()),
        }
    }

    pub(super) fn take(&mut self, key: &str) -> Option<Field<'a>> {
        let i = self.entries.iter().position(|(k, _)| k.get_ref() == key)?;
        let (k, node) = self.entries.remove(i);
        Some(Field {
            cx: self.cx,
            path: join(&self.path, key),
            at: self.cx.value_at(&k.span()),
            node,
        })
    }

    pub(super) fn require(&mut self, key: &str) -> Result<Field<'a>> {
        match self.take(key) {
            Some(field) => Ok(field),
            None => Err(self.cx.error(
                self.at,
                format!("{}: required field is missing", join(&self.path, key)),
            )),
        }
    }

    /// All remaining fields with their keys, sorted by key.
    pub(super) fn into_fields(self) -> Vec<(String, Field<'a>)> {
        let mut entries = self.entries;
        entries.sort_by(|(a, _), (b, _)| a.get_ref().cmp(b.get_ref()));
        entries
            .into_iter()
            .map(|(key, node)| {
                let field = Field {
                    cx: self.cx,
                    path: join(&self.path, key.get_ref()),
                    at: self.cx.value_at(&key.span()),
                    node,
                };
                (key.into_inner(), field)
            })
            .collect()
    }
}

/// One value being checked, with its dotted path and position.
pub(super) struct Field<'a> {
    pub(super) cx: &'a Cx<'a>,
    pub(super) path: String,
    pub(super) at: usize,
    pub(super) node: Node,
}

impl<'a> Field<'a> {
    pub(super) fn fail<T>(&self, msg: impl fmt::Display) -> Result<T> {
        Err(self.cx.error(self.at, format!("{}: {msg}", self.path)))
    }

    pub(super) fn expected<T>(&self, what: &str) -> Result<T> {
        self.fail(format_args!("expected {what}, got {}", self.node.kind()))
    }

    pub(super) fn table(self) -> Result<Fields<'a>> {
        match self.node {
            Node::Table(entries) => Ok(Fields {
                cx: self.cx,
                path: self.path,
                at: self.at,
                entries,
            }),
            _ => self.expected("a table"),
        }
    }

    /// An array of tables (`[[lights]]` or `lights = [{ ... }, ...]`).
    pub(super) fn tables(self) -> Result<Vec<Fields<'a>>> {
        let items = match self.node {
            Node::Array(items) => items,
            _ => return self.expected("an array of tables"),
        };
        items
            .into_iter()
            .enumerate()
            .map(|(i, (at, node))| {
                Field {
                    cx: self.cx,
                    path: format!("{}[{i}]", self.path),
                    at,
                    node,
                }
                .table()
            })
            .collect()
    }

    /// The elements of an array that must hold exactly `n` of them.
    pub(super) fn elements(self, n: usize, what: &str) -> Result<Vec<Field<'a>>> {
        let len = match &self.node {
            Node::Array(items) => items.len(),
            _ => return self.expected(&format!("an array of {what}")),
        };
        if len != n {
            let s = if len == 1 { "" } else { "s" };
            return self.fail(format_args!(
                "expected an array of {what}, got {len} element{s}"
            ));
        }
        let Node::Array(items) = self.node else {
            return Ok(Vec::new());
        };
        Ok(items
            .into_iter()
            .enumerate()
            .map(|(i, (at, node))| Field {
                cx: self.cx,
                path: format!("{}[{i}]", self.path),
                at,
                node,
            })
            .collect())
    }

    /// A finite number that is also finite as an f32.
    pub(super) fn number(&self) -> Result<f32> {
        let x = match self.node {
            // i64 to f32 rounds but always gives a finite value.
            Node::Int(i) => return Ok(i as f32),
            Node::Float(x) => x,
            _ => return self.expected("a number"),
        };
        if !x.is_finite() {
            return self.fail(format_args!("must be a finite number, got {}", Num(x)));
        }
        let y = x as f32;
        if !y.is_finite() {
            return self.fail(format_args!(
                "{} is out of range (32-bit floats reach about ±3.4e38)",
                Num(x)
            ));
        }
        Ok(y)
    }

    /// A number for which `ok` holds; `rule` says what `ok` checks, for the message.
    pub(super) fn number_where(self, rule: &str, ok: impl Fn(f32) -> bool) -> Result<f32> {
        let x = self.number()?;
        if ok(x) {
            Ok(x)
        } else {
            self.fail(format_args!("must be {rule}, got {}", self.node))
        }
    }

    pub(super) fn non_negative(self) -> Result<f32> {
        self.number_where(">= 0", |x| x >= 0.0)
    }

    pub(super) fn vec3(self) -> Result<Vec3> {
        let mut v = [0.0; 3];
        for (slot, f) in v.iter_mut().zip(self.elements(3, "3 numbers")?) {
            *slot = f.number()?;
        }
        Ok(Vec3::from_array(v))
    }

    /// Three numbers, each >= 0 (colours; also attenuation coefficients).
    pub(super) fn color(self) -> Result<Vec3> {
        let mut v = [0.0; 3];
        for (slot, f) in v.iter_mut().zip(self.elements(3, "3 numbers")?) {
            *slot = f.non_negative()?;
        }
        Ok(Vec3::from_array(v))
    }

    /// An integer in `lo..=hi`.
    pub(super) fn integer(&self, lo: i64, hi: i64) -> Result<i64> {
        match self.node {
            Node::Int(i) if i < lo => self.fail(format_args!("must be >= {lo}, got {i}")),
            Node::Int(i) if i > hi => self.fail(format_args!("must be <= {hi}, got {i}")),
            Node::Int(i) => Ok(i),
            Node::Float(x) => self.fail(format_args!("must be an integer, got {}", Num(x))),
            _ => self.expected("an integer"),
        }
    }

    /// An image size in pixels.
    pub(super) fn size(self) -> Result<u32> {
        let n = self.integer(1, i64::from(u32::MAX))?;
        // In range by the check above.
        Ok(u32::try_from(n).unwrap_or(u32::MAX))
    }

    pub(super) fn boolean(&self) -> Result<bool> {
        match self.node {
            Node::Bool(b) => Ok(b),
            _ => self.expected("a boolean (true or false)"),
        }
    }

    pub(super) fn is_array(&self) -> bool {
        matches!(self.node, Node::Array(_))
    }

    pub(super) fn string(&self) -> Result<&str> {
        match &self.node {
            Node::Str(s) => Ok(s),
            _ => self.expected("a string"),
        }
    }

    /// One of the strings in `options`; `what` names the setting in the message.
    pub(super) fn choice<T: Copy>(&self, what: &str, options: &[(&str, T)]) -> Result<T> {
        let s = self.string()?;
        match options.iter().find(|(name, _)| *name == s) {
            Some(&(_, value)) => Ok(value),
            None => {
                let names: Vec<String> = options.iter().map(|(n, _)| format!("{n:?}")).collect();
                let expected = match names.split_last() {
                    Some((last, rest)) if !rest.is_empty() => {
                        format!("{} or {last}", rest.join(", "))
                    }
                    _ => names.join(""),
                };
                self.fail(format_args!("unknown {what} {s:?} (expected {expected})"))
            }
        }
    }
}

/// An f64 for messages: `nan`/`inf` as TOML writes them, exponents for extreme magnitudes.
pub(super) struct Num(pub(super) f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if x.is_nan() {
            f.write_str("nan")
        } else if x.is_infinite() {
            f.write_str(if x > 0.0 { "inf" } else { "-inf" })
        } else if x != 0.0 && !(1e-6..1e16).contains(&x.abs()) {
            write!(f, "{x:e}")
        } else {
            write!(f, "{x}")
        }
    }
}

/// A vector for messages, as it would be written in the file.
pub(super) struct V(pub(super) Vec3);

impl fmt::Display for V {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [x, y, z] = self.0.to_array();
        write!(f, "[{x}, {y}, {z}]")
    }
}

// ---------------------------------------------------------------------------------------------
// Reading the TOML into a tree with positions

/// A TOML value with the byte positions of the keys and array elements inside it.
#[derive(Debug)]
pub(super) enum Node {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    /// Elements with their byte offsets.
    Array(Vec<(usize, Node)>),
    /// A table where the format has tables, with the span of every key.
    Table(Vec<(Spanned<String>, Node)>),
    /// A table where the format has none, or a date-time: kept only to name it in messages.
    Opaque(&'static str),
}

impl Node {
    /// What the value is, for "expected X, got Y" messages.
    pub(super) fn kind(&self) -> &'static str {
        match self {
            Node::Bool(_) => "a boolean",
            Node::Int(_) => "an integer",
            Node::Float(_) => "a float",
            Node::Str(_) => "a string",
            Node::Array(_) => "an array",
            Node::Table(_) => "a table",
            Node::Opaque(kind) => kind,
        }
    }
}

impl fmt::Display for Node {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Node::Int(i) => write!(f, "{i}"),
            Node::Float(x) => write!(f, "{}", Num(*x)),
            Node::Str(s) => write!(f, "{s:?}"),
            Node::Bool(b) => write!(f, "{b}"),
            other => f.write_str(other.kind()),
        }
    }
}

/// Where in the format a value sits; decides how a TOML table there is read.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Ctx {
    /// A field's value. No field holds a table, so a table here is only named (`Opaque`).
    Value,
    /// The document root.
    Root,
    /// `[camera]`, `[render]`, one light, material or object, a material's checker, an
    /// object's rotate or motion, a quadric's bounds, a csg's child or a blob's component.
    Section,
    /// `lights`, `objects`, a csg's `children` and a blob's `components`: arrays of sections.
    Sections,
    /// `materials`: a table of sections.
    Materials,
}

impl Ctx {
    pub(super) fn child(self, key: &str) -> Ctx {
        match (self, key) {
            (Ctx::Root, "camera" | "render" | "fog") => Ctx::Section,
            (Ctx::Root, "lights" | "objects") | (Ctx::Section, "children" | "components") => {
                Ctx::Sections
            }
            (Ctx::Root, "materials") => Ctx::Materials,
            (Ctx::Materials, _) | (Ctx::Section, "checker" | "rotate" | "bounds" | "motion") => {
                Ctx::Section
            }
            _ => Ctx::Value,
        }
    }
}

/// Reads a [`Node`] in a given context.
pub(super) struct NodeSeed(pub(super) Ctx);

impl<'de> DeserializeSeed<'de> for NodeSeed {
    type Value = Node;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Node, D::Error> {
        d.deserialize_any(NodeVisitor(self.0))
    }
}

// `Spanned` (the only way to learn an array element's position) needs a `Deserialize` type
// rather than a seed, hence one wrapper per context an array element can be in.

/// The document.
pub(super) struct RootNode(pub(super) Node);
/// An array element in a field value.
pub(super) struct ValueNode(pub(super) Node);
/// An element of `lights`, `objects`, `children` or `components`.
pub(super) struct SectionNode(pub(super) Node);

impl<'de> Deserialize<'de> for RootNode {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        NodeSeed(Ctx::Root).deserialize(d).map(RootNode)
    }
}

impl<'de> Deserialize<'de> for ValueNode {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        NodeSeed(Ctx::Value).deserialize(d).map(ValueNode)
    }
}

impl<'de> Deserialize<'de> for SectionNode {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        NodeSeed(Ctx::Section).deserialize(d).map(SectionNode)
    }
}

/// Accepts every TOML value, so that all checking (and all error messages) happen later.
pub(super) struct NodeVisitor(pub(super) Ctx);

impl<'de> Visitor<'de> for NodeVisitor {
    type Value = Node;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("any TOML value")
    }

    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Node, E> {
        Ok(Node::Bool(v))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Node, E> {
        Ok(Node::Int(v))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Node, E> {
        // TOML integers are i64; this only keeps the visitor total.
        Ok(i64::try_from(v).map_or(Node::Float(v as f64), Node::Int))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Node, E> {
        Ok(Node::Float(v))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Node, E> {
        Ok(Node::Str(v.to_owned()))
    }

    fn visit_string<E: de::Error>(self, v: String) -> Result<Node, E> {
        Ok(Node::Str(v))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Node, A::Error> {
        let mut items = Vec::new();
        if self.0 == Ctx::Sections {
            while let Some(item) = seq.next_element::<Spanned<SectionNode>>()? {
                items.push((item.span().start, item.into_inner().0));
            }
        } else {
            while let Some(item) = seq.next_element::<Spanned<ValueNode>>()? {
                items.push((item.span().start, item.into_inner().0));
            }
        }
        Ok(Node::Array(items))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Node, A::Error> {
        if matches!(self.0, Ctx::Value | Ctx::Sections) {
            // No table belongs here. toml::Value tells a date-time (which toml hands to
            // visitors as a special one-entry map) from a table, and swallows dotted keys.
            let value = toml::Value::deserialize(de::value::MapAccessDeserializer::new(map))?;
            return Ok(Node::Opaque(match value {
                toml::Value::Datetime(_) => "a date-time",
                _ => "a table",
            }));
        }
        let mut entries = Vec::new();
        loop {
            let key = match map.next_key::<Spanned<String>>() {
                Ok(Some(key)) => key,
                Ok(None) => break,
                // Every key of a real TOML table has a span. The one map whose first key has
                // none is toml's stand-in for a date-time, which is no table either.
                Err(_) if entries.is_empty() => return Ok(Node::Opaque("a date-time")),
                Err(e) => return Err(e),
            };
            let node = map.next_value_seed(NodeSeed(self.0.child(key.get_ref())))?;
            entries.push((key, node));
        }
        Ok(Node::Table(entries))
    }
}
