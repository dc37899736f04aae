//! The pre-pass over OBJ text: checks every `v`, `vt`, `vn`, `f`, `usemtl` and `mtllib`
//! statement as tobj will read it, and rewrites the lines tobj would misread.
//!
//! The statement helpers ([`Statement`], [`words`], [`rest_of`]) are shared with the MTL parser.

use std::fmt::Display;
use std::path::Path;

use super::at;
use crate::{Error, Result};

/// Keyword and name of the three kinds of data a face refers to.
const ELEMENTS: [(&str, &str); 3] = [
    ("v", "vertex"),
    ("vt", "texture coordinate"),
    ("vn", "normal"),
];

/// The whitespace-separated words of `line` with their byte offsets in it.
pub(super) fn words(line: &str) -> impl Iterator<Item = (usize, &str)> + '_ {
    line.split_whitespace()
        .map(move |word| (word.as_ptr() as usize - line.as_ptr() as usize, word))
}

/// 1-based character column of byte `offset` in `line`.
fn column(line: &str, offset: usize) -> usize {
    line.get(..offset).map_or(1, |s| s.chars().count() + 1)
}

/// The text after `keyword` on its line, trimmed: a name, which may contain spaces.
pub(super) fn rest_of<'a>(line: &'a str, keyword: &str) -> &'a str {
    line.trim_start().get(keyword.len()..).unwrap_or("").trim()
}

/// One statement (line) of an OBJ or MTL file, for error messages.
pub(super) struct Statement<'a> {
    pub(super) path: &'a Path,
    /// 1-based line number.
    pub(super) number: usize,
    pub(super) line: &'a str,
    pub(super) keyword: &'a str,
    /// Byte offset of `keyword` in `line`.
    pub(super) offset: usize,
}

impl Statement<'_> {
    /// An error at byte `offset` of the line.
    pub(super) fn error(&self, offset: usize, msg: impl Display) -> Error {
        let msg = format!("{}: {msg}", self.keyword);
        at(self.path, self.number, column(self.line, offset), msg)
    }

    /// `word` as a number.
    fn number(&self, (offset, word): (usize, &str)) -> Result<f32> {
        word.parse()
            .map_err(|_| self.error(offset, format_args!("expected a number, got \"{word}\"")))
    }

    /// `word` as a finite number.
    pub(super) fn finite(&self, word: (usize, &str)) -> Result<f32> {
        let x = self.number(word)?;
        if !x.is_finite() {
            return Err(self.error(word.0, format_args!("must be a finite number, got {x}")));
        }
        Ok(x)
    }

    /// The next `N` words as numbers, with their offsets.
    fn numbers<'w, const N: usize>(
        &self,
        words: &mut impl Iterator<Item = (usize, &'w str)>,
    ) -> Result<([f32; N], [usize; N])> {
        let mut values = [0.0; N];
        let mut offsets = [0; N];
        for (k, (value, offset)) in values.iter_mut().zip(&mut offsets).enumerate() {
            let Some(word) = words.next() else {
                return Err(self.error(self.offset, format_args!("expected {N} numbers, got {k}")));
            };
            *value = self.number(word)?;
            *offset = word.0;
        }
        Ok((values, offsets))
    }

    /// Fails unless all of `v` are finite.
    fn all_finite(&self, v: [f32; 3], offsets: [usize; 3], what: &str) -> Result<()> {
        match v.iter().position(|x| !x.is_finite()) {
            None => Ok(()),
            Some(k) => Err(self.error(
                offsets[k],
                format_args!("{what} must be finite, got ({}, {}, {})", v[0], v[1], v[2]),
            )),
        }
    }
}

/// What [`check_obj`] learnt besides the file's validity.
#[derive(Default)]
pub(super) struct ObjCheck {
    /// Some line must be rewritten before tobj reads the text (see [`normalize_obj`]).
    pub(super) rewrite: bool,
    pub(super) usemtl: Vec<Usemtl>,
}

/// A `usemtl` statement.
pub(super) struct Usemtl {
    pub(super) line: usize,
    pub(super) name: String,
    /// `mtllib` statements above it.
    pub(super) libraries: usize,
}

/// Checks the statements tobj reads, as tobj reads them, so that tobj neither fails without a
/// line nor panics (it overflows on some `vt`/`vn` references) nor yields non-finite values.
pub(super) fn check_obj(text: &str, path: &Path) -> Result<ObjCheck> {
    let mut check = ObjCheck::default();
    // Statements seen so far of `v`, `vt`, `vn`.
    let mut counts = [0; 3];
    // Per kind, the largest positive (possibly forward) reference and its line and column.
    let mut farthest = [None; 3];
    let mut coloured = 0;
    let mut libraries = 0;
    for (i, line) in text.lines().enumerate() {
        let mut words = words(line);
        let Some((offset, keyword)) = words.next() else {
            continue;
        };
        let st = Statement {
            path,
            number: i + 1,
            line,
            keyword,
            offset,
        };
        match keyword {
            "v" => {
                coloured += usize::from(check_vertex(&st, &mut words)?);
                counts[0] += 1;
            }
            "vt" => {
                // tobj wants 2 numbers; `vt u` is padded with v = 0.
                let u = words.next();
                st.number(u.ok_or_else(|| st.error(offset, "expected 2 numbers (u v), got 0"))?)?;
                match words.next() {
                    Some(v) => {
                        st.number(v)?;
                    }
                    None => check.rewrite = true,
                }
                counts[1] += 1;
            }
            "vn" => {
                let (normal, offsets) = st.numbers::<3>(&mut words)?;
                st.all_finite(normal, offsets, "normal")?;
                counts[2] += 1;
            }
            "f" => check_face(&st, words, &counts, &mut farthest)?,
            "l" => check.rewrite = true,
            "usemtl" | "mtllib" => {
                let name = rest_of(line, keyword);
                if name.is_empty() && keyword == "usemtl" {
                    return Err(st.error(offset, "missing material name"));
                }
                // tobj takes the text after the line's first space, wrong after tabs or indents.
                let tobj_name = line.split_once(' ').map_or("", |(_, rest)| rest.trim());
                check.rewrite |= tobj_name != name;
                if keyword == "usemtl" {
                    check.usemtl.push(Usemtl {
                        line: i + 1,
                        name: name.to_owned(),
                        libraries,
                    });
                } else {
                    libraries += 1;
                }
            }
            _ => {}
        }
    }
    // tobj reads vertex colours only when every vertex has one.
    check.rewrite |= coloured != 0 && coloured != counts[0];
    for (k, far) in farthest.into_iter().enumerate() {
        if let Some((index, line, col)) = far {
            if index >= counts[k] {
                let (keyword, name) = ELEMENTS[k];
                let msg = format!(
                    "f: {name} index {} is out of range (the file has {} `{keyword}` statements)",
                    index + 1,
                    counts[k]
                );
                return Err(at(path, line, col, msg));
            }
        }
    }
    Ok(check)
}

/// Checks `v x y z [w | r g b]`; returns whether it has a colour.
fn check_vertex<'w>(
    st: &Statement,
    words: &mut impl Iterator<Item = (usize, &'w str)>,
) -> Result<bool> {
    let (mut xyz, offsets) = st.numbers::<3>(words)?;
    let mut what = "vertex";
    let mut coloured = false;
    match [words.next(), words.next(), words.next(), words.next()] {
        [None, ..] => {}
        [Some(word), None, ..] => {
            let w = st.number(word)?;
            if w == 0.0 {
                return Err(st.error(word.0, "the weight w is 0"));
            }
            // As tobj does.
            for c in &mut xyz {
                *c /= w;
            }
            what = "vertex (divided by w)";
        }
        [Some(r), Some(g), Some(b), None] => {
            for c in [r, g, b] {
                st.number(c)?;
            }
            coloured = true;
        }
        [Some((offset, _)), ..] => {
            return Err(st.error(offset, "expected `v x y z`, `v x y z w` or `v x y z r g b`"));
        }
    }
    st.all_finite(xyz, offsets, what)?;
    Ok(coloured)
}

/// Checks the vertex references of an `f` statement against the `v`, `vt`, `vn` seen so far;
/// positive references may point forward, and `farthest` keeps the largest for a final check.
fn check_face<'w>(
    st: &Statement,
    words: impl Iterator<Item = (usize, &'w str)>,
    counts: &[usize; 3],
    farthest: &mut [Option<(usize, usize, usize)>; 3],
) -> Result<()> {
    let mut corners = 0;
    for (offset, word) in words {
        corners += 1;
        let bad = || {
            let msg =
                format!("expected a vertex reference (v, v/vt, v//vn or v/vt/vn), got \"{word}\"");
            st.error(offset, msg)
        };
        let mut parts = word.split('/');
        for (k, part) in parts.by_ref().take(3).enumerate() {
            if part.is_empty() {
                if k == 0 {
                    return Err(bad());
                }
                continue;
            }
            let index: isize = part.parse().map_err(|_| bad())?;
            let (keyword, name) = ELEMENTS[k];
            if index > 0 {
                let index = index.unsigned_abs() - 1;
                if farthest[k].is_none_or(|(far, _, _)| index > far) {
                    farthest[k] = Some((index, st.number, column(st.line, offset)));
                }
            } else if index == 0 {
                let msg = format!("{name} index 0 is invalid (OBJ indices count from 1)");
                return Err(st.error(offset, msg));
            } else if index.unsigned_abs() > counts[k] {
                let msg = format!(
                    "relative {name} index {index} reaches before the first `{keyword}` \
                     statement (there are {} so far)",
                    counts[k]
                );
                return Err(st.error(offset, msg));
            }
        }
        if parts.next().is_some() {
            return Err(bad());
        }
    }
    if corners < 3 {
        let msg = format!("a face needs at least 3 vertices, got {corners}");
        return Err(st.error(st.offset, msg));
    }
    Ok(())
}

/// Rewrites, keeping the line count, the lines tobj would misread: `l` (tobj turns a polyline of
/// 3 or more points into a face), `usemtl`/`mtllib` after a tab or an indent, `vt u` (tobj wants
/// 2 numbers) and vertex colours (tobj fails unless every vertex has one; luch uses none).
pub(super) fn normalize_obj(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 64);
    for line in text.lines() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("l") => {}
            Some(keyword @ ("usemtl" | "mtllib")) => {
                out.push_str(keyword);
                out.push(' ');
                out.push_str(rest_of(line, keyword));
            }
            Some("v") if words.clone().count() == 6 => {
                out.push('v');
                for word in words.take(3) {
                    out.push(' ');
                    out.push_str(word);
                }
            }
            Some("vt") if words.clone().count() == 1 => {
                out.push_str(line);
                out.push_str(" 0");
            }
            _ => out.push_str(line),
        }
        out.push('\n');
    }
    out
}
