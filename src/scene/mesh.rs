//! OBJ/MTL triangle meshes: reading, validation, and MTL materials mapped onto Phong.
//!
//! [`Mesh::load`] reads a Wavefront OBJ file, or a gzip-compressed one (`.obj.gz`, decompressed
//! in memory), with `tobj`. All objects and groups of the file become one triangle list in the
//! order of its `f` statements; a polygon is fanned (`f 1 2 3 4` gives `[0, 1, 2]`, `[0, 2, 3]`).
//! The MTL libraries named by `mtllib` are read from the OBJ file's directory.
//!
//! Every `v`, `vt`, `vn`, `f`, `usemtl` and `mtllib` statement is checked before `tobj` reads the
//! text, so a bad file is reported at its line and column instead of panicking inside `tobj` (it
//! does on some out-of-range `vt`/`vn` references) or reaching the GPU as garbage. MTL files are
//! parsed here rather than by `tobj`, whose MTL parser panics on `Kd 0.5` and knows no lines;
//! `tobj` only resolves `usemtl` names against them.
//!
//! # Errors and warnings
//!
//! | Input | Outcome |
//! |---|---|
//! | missing or unreadable OBJ file | error ([`Error::Io`]) |
//! | `.gz` file, or one starting with gzip's magic, that is not valid gzip | error |
//! | malformed `v`, `vt`, `vn`, `f`, `usemtl`; `f` with under 3 vertices | error at the statement |
//! | index 0 or out of range (`v`, `vt` and `vn` indices alike) | error at the reference |
//! | NaN or infinite `v` (also after dividing by `w`) or `vn` | error at the statement |
//! | no triangles | error |
//! | malformed MTL statement or value | error at the MTL statement |
//! | missing or unreadable MTL library | warning; its materials are absent |
//! | `usemtl` of a name no library defines | warning; its triangles get `default` |
//! | degenerate triangle (repeated index, or zero area) | kept in place, counted, warning |
//! | zero-length normal, or some vertices without a normal | warning; all normals dropped |
//! | `l` (polyline) and `p` (point) statements, vertex colours | ignored |
//!
//! Errors are [`Error::Scene`], shown as `PATH:LINE:COL: MESSAGE` (columns count characters from
//! 1); errors that belong to no line have line 1, column 1. For example:
//!
//! ```text
//! bunny.obj:7:5: v: expected a number, got "x"
//! bunny.obj:9:7: f: vertex index 12 is out of range (the file has 8 `v` statements)
//! bunny.obj:9:3: f: vertex index 0 is invalid (OBJ indices count from 1)
//! bunny.obj:3:3: v: vertex must be finite, got (NaN, 0, 0)
//! bunny.obj:1:1: no triangles: the file has no `f` statement
//! bunny.obj.gz:1:1: not a valid gzip file: invalid gzip header
//! bunny.mtl:4:1: Kd: expected 1 or 3 numbers, got 2
//! ```
//!
//! A triangle is degenerate when two of its indices are equal or when
//! `|(b - a) × (c - a)| <= 1e-12 · (longest edge)²`, computed in f64. Degenerate triangles can
//! never be hit; they stay in the list so that triangle `i` is still the `i`-th triangle of the
//! file.
//!
//! # MTL → Phong
//!
//! | MTL | [`Material`] | Rule |
//! |---|---|---|
//! | `Kd r g b` | `diffuse` kd, `color` Od | kd = 1, Od = Kd; without `Kd`, kd = 0.9, Od = (1,1,1) |
//! | `Ka r g b` | `ambient` ka | ka = largest component of Ka; 0.1 without `Ka` |
//! | `Ks r g b` | `specular` ks, `specular_color` Os | ks = 1, Os = Ks if Ks ≠ 0; else ks = 0 |
//! | `Ns n` | `shininess` n | n = Ns; 32 without `Ns` |
//! | `Ni η` | `ior` η | η = Ni; 1 without `Ni` (Ni ≤ 0 warns and gives 1) |
//! | `d a`, `Tr t` | `transmissivity` kt | kt = 1 − d (d = 1 − Tr if only `Tr`); kt = 0 without |
//! | `Tf r g b` | `transmission_color` Ot | Ot = Tf; (1, 1, 1) without `Tf` |
//! | `illum 3`, `5`, `8` | `reflectivity` kr | kr = max component of Ks (≤ 1), 0.5 without `Ks` |
//! | `illum 4`, `6`, `7`, `9` | kr, kt | kr as for 3; kt = 1 − d, or 0.9 without `d`, `Tr` |
//! | `illum 0`, `1` | `specular` ks | ks = 0 whatever Ks: these models have no highlight |
//! | `illum 2`, `10`, none | | highlights; kr = 0 |
//! | others (`Ke`, `map_Kd`, `bump`, `Pr`, …) | | ignored |
//!
//! kd = 1 keeps kd·Od = Kd exactly and lets Od = Kd colour the ambient term `Ia·ka·Od` too.
//! A colour may be one number (`Kd 0.5` is grey), as the MTL specification allows. Colours must
//! be ≥ 0, `Ns` ≥ 0, `d` and `Tr` in [0, 1], and `illum` an integer from 0 to 10. When the mesh
//! has materials, triangles without a (known) `usemtl` get the library's material `default`, or
//! else a material `default` with [`Material::default`] values, added after the others.

use std::cell::RefCell;
use std::collections::HashSet;
use std::fmt::Display;
use std::io::Read;
use std::path::Path;

use glam::{DVec3, Vec3};

use crate::scene::Material;
use crate::{Error, Result};

/// A triangle mesh in object space, with the materials of its MTL libraries.
#[derive(Clone, Debug)]
pub struct Mesh {
    /// Vertex positions, object space. One vertex per distinct `v`/`vn` pair that a face uses,
    /// in order of first use (tobj's single index), so unused `v` statements are dropped and
    /// vertex `i` is not in general the file's `i`-th `v`.
    pub positions: Vec<Vec3>,
    /// Per-vertex unit normals for smooth shading, same indexing as `positions`; empty when the
    /// file has none (then shading uses face normals).
    pub normals: Vec<Vec3>,
    /// Triangles as vertex indices, in file order after triangulation (polygons fanned).
    /// Degenerate triangles stay in place (so triangle indices keep their file order) and are
    /// counted.
    pub triangles: Vec<[u32; 3]>,
    /// Per-triangle index into `materials`; empty when the mesh has no MTL materials.
    pub triangle_materials: Vec<u32>,
    /// Materials from the MTL file(s), mapped onto Phong (see the module documentation).
    pub materials: Vec<Material>,
    /// `materials[i]` was declared as `newmtl <material_names[i]>`.
    pub material_names: Vec<String>,
    /// Triangles with zero area (or repeated indices); they can never be hit.
    pub degenerate_triangles: usize,
}

/// gzip's magic bytes (RFC 1952): a compressed file is read whatever its name.
const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// A triangle whose |cross product| is at most this times its longest edge squared has no area.
const DEGENERATE_RATIO: f64 = 1e-12;

/// The material of triangles without one, when the mesh has materials (as in scene files).
const DEFAULT_MATERIAL: &str = "default";

/// Keyword and name of the three kinds of data a face refers to.
const ELEMENTS: [(&str, &str); 3] = [
    ("v", "vertex"),
    ("vt", "texture coordinate"),
    ("vn", "normal"),
];

impl Mesh {
    /// Loads `path` (.obj, or gzip-compressed .obj.gz read directly) with its MTL libraries.
    pub fn load(path: &Path) -> Result<Mesh> {
        let mut warnings = Vec::new();
        let mesh = load(path, &mut warnings);
        for warning in &warnings {
            log::warn!("{warning}");
        }
        mesh
    }

    /// Object-space bounds (min, max) over all vertices referenced by triangles; both zero for a
    /// mesh without triangles.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut corners = self
            .triangles
            .iter()
            .flatten()
            .filter_map(|&i| self.positions.get(i as usize));
        let Some(&first) = corners.next() else {
            return (Vec3::ZERO, Vec3::ZERO);
        };
        corners.fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p)))
    }
}

/// [`Mesh::load`], collecting the warnings instead of logging them.
fn load(path: &Path, warnings: &mut Vec<String>) -> Result<Mesh> {
    let bytes = read_source(path)?;
    // Keywords and numbers are ASCII: invalid UTF-8 can only be in comments and names.
    let text = String::from_utf8_lossy(&bytes);
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let check = check_obj(text, path)?;
    let normalized;
    let text = if check.rewrite {
        normalized = normalize_obj(text);
        normalized.as_str()
    } else {
        text
    };

    let libraries = RefCell::new(MtlLibraries {
        obj: path,
        dir: path.parent().unwrap_or(Path::new("")),
        materials: Vec::new(),
        names: Vec::new(),
        warnings: Vec::new(),
        loaded: Vec::new(),
        error: None,
    });
    let loaded = tobj::load_obj_buf(&mut text.as_bytes(), &load_options(), |name| {
        libraries.borrow_mut().add(name)
    });
    let mut libraries = libraries.into_inner();
    warnings.append(&mut libraries.warnings);
    if let Some(error) = libraries.error {
        return Err(error);
    }
    let (models, _) = loaded.map_err(|e| at(path, 1, 1, format!("parse error: {e}")))?;
    let joined = join(&models, path, text)?;
    if joined.triangles.is_empty() {
        let msg = "no triangles: the file has no `f` statement";
        return Err(at(path, 1, 1, msg));
    }

    let triangle_materials = triangle_materials(
        &joined.material_ids,
        &mut libraries,
        &check.usemtl,
        path,
        warnings,
    )?;
    let vertices = joined.positions.len();
    let normals = finish_normals(
        joined.normals,
        joined.missing_normals,
        vertices,
        path,
        warnings,
    );
    let degenerate_triangles = joined
        .triangles
        .iter()
        .filter(|t| is_degenerate(&joined.positions, t))
        .count();
    if degenerate_triangles > 0 {
        warnings.push(format!(
            "{}: {degenerate_triangles} of {} triangles are degenerate (zero area or a repeated \
             vertex); they can never be hit",
            path.display(),
            joined.triangles.len()
        ));
    }
    Ok(Mesh {
        positions: joined.positions,
        normals,
        triangles: joined.triangles,
        triangle_materials,
        materials: libraries.materials,
        material_names: libraries.names,
        degenerate_triangles,
    })
}

/// Per triangle, its index into the libraries' materials (a `default` one is added if needed);
/// empty if there are no materials. Warns about `usemtl` names that tobj could not resolve.
fn triangle_materials(
    ids: &[Option<usize>],
    libraries: &mut MtlLibraries,
    usemtl: &[Usemtl],
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<Vec<u32>> {
    if libraries.materials.is_empty() {
        return Ok(Vec::new());
    }
    let mut warned = HashSet::new();
    for u in usemtl {
        // tobj resolves a name against the libraries of the `mtllib`s above it.
        let known = u
            .libraries
            .checked_sub(1)
            .and_then(|l| libraries.loaded.get(l));
        let known = libraries
            .names
            .get(..known.copied().unwrap_or(0))
            .unwrap_or(&[]);
        if !known.contains(&u.name) && warned.insert(u.name.as_str()) {
            let why = if libraries.names.contains(&u.name) {
                "only an `mtllib` below defines it"
            } else {
                "no material library defines it"
            };
            warnings.push(format!(
                "{}:{}: usemtl {}: {why}; its triangles get the material `{DEFAULT_MATERIAL}`",
                path.display(),
                u.line,
                u.name
            ));
        }
    }
    let mut default = None;
    let mut indices = Vec::with_capacity(ids.len());
    for id in ids {
        let index = match *id {
            Some(i) if i < libraries.materials.len() => i,
            Some(i) => return Err(at(path, 1, 1, format!("parse error: no material {i}"))),
            None => *default.get_or_insert_with(|| libraries.default_material()),
        };
        indices.push(index as u32);
    }
    Ok(indices)
}

/// The file's bytes, decompressed if it is gzip.
fn read_source(path: &Path) -> Result<Vec<u8>> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let gz_name = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gz"));
    if !gz_name && !bytes.starts_with(&GZIP_MAGIC) {
        return Ok(bytes);
    }
    let mut text = Vec::new();
    flate2::read::MultiGzDecoder::new(bytes.as_slice())
        .read_to_end(&mut text)
        .map_err(|e| at(path, 1, 1, format!("not a valid gzip file: {e}")))?;
    Ok(text)
}

/// tobj's options: triangles only, one index shared by position and normal.
// tobj has more fields behind cargo features; `..Default::default()` keeps this compiling.
#[allow(clippy::needless_update)]
fn load_options() -> tobj::LoadOptions {
    tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    }
}

/// An [`Error::Scene`].
fn at(path: &Path, line: usize, col: usize, msg: impl Into<String>) -> Error {
    Error::Scene {
        path: path.to_path_buf(),
        line,
        col,
        msg: msg.into(),
    }
}

/// The whitespace-separated words of `line` with their byte offsets in it.
fn words(line: &str) -> impl Iterator<Item = (usize, &str)> + '_ {
    line.split_whitespace()
        .map(move |word| (word.as_ptr() as usize - line.as_ptr() as usize, word))
}

/// 1-based character column of byte `offset` in `line`.
fn column(line: &str, offset: usize) -> usize {
    line.get(..offset).map_or(1, |s| s.chars().count() + 1)
}

/// The text after `keyword` on its line, trimmed: a name, which may contain spaces.
fn rest_of<'a>(line: &'a str, keyword: &str) -> &'a str {
    line.trim_start().get(keyword.len()..).unwrap_or("").trim()
}

/// One statement (line) of an OBJ or MTL file, for error messages.
struct Statement<'a> {
    path: &'a Path,
    /// 1-based line number.
    number: usize,
    line: &'a str,
    keyword: &'a str,
    /// Byte offset of `keyword` in `line`.
    offset: usize,
}

impl Statement<'_> {
    /// An error at byte `offset` of the line.
    fn error(&self, offset: usize, msg: impl Display) -> Error {
        let msg = format!("{}: {msg}", self.keyword);
        at(self.path, self.number, column(self.line, offset), msg)
    }

    /// `word` as a number.
    fn number(&self, (offset, word): (usize, &str)) -> Result<f32> {
        word.parse()
            .map_err(|_| self.error(offset, format_args!("expected a number, got \"{word}\"")))
    }

    /// `word` as a finite number.
    fn finite(&self, word: (usize, &str)) -> Result<f32> {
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
struct ObjCheck {
    /// Some line must be rewritten before tobj reads the text (see [`normalize_obj`]).
    rewrite: bool,
    usemtl: Vec<Usemtl>,
}

/// A `usemtl` statement.
struct Usemtl {
    line: usize,
    name: String,
    /// `mtllib` statements above it.
    libraries: usize,
}

/// Checks the statements tobj reads, as tobj reads them, so that tobj neither fails without a
/// line nor panics (it overflows on some `vt`/`vn` references) nor yields non-finite values.
fn check_obj(text: &str, path: &Path) -> Result<ObjCheck> {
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
fn normalize_obj(text: &str) -> String {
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

/// The tobj models of one file joined into one vertex and triangle list.
#[derive(Default)]
struct Joined {
    positions: Vec<Vec3>,
    /// Normals of the vertices that have one (all of them unless `missing_normals > 0`).
    normals: Vec<Vec3>,
    /// Vertices without a normal, in a file that has normals.
    missing_normals: usize,
    triangles: Vec<[u32; 3]>,
    /// Per triangle, the material tobj resolved its `usemtl` to.
    material_ids: Vec<Option<usize>>,
}

/// Joins tobj's models (one per object, group or material change, in file order) into one mesh,
/// checking every index; `text` is what tobj read, to find the line of a bad triangle.
fn join(models: &[tobj::Model], path: &Path, text: &str) -> Result<Joined> {
    let mut joined = Joined::default();
    let mut any_normals = false;
    for model in models {
        let mesh = &model.mesh;
        let offset = joined.positions.len();
        let count = mesh.positions.len() / 3;
        for (k, p) in mesh.positions.chunks_exact(3).enumerate() {
            let p = Vec3::from_slice(p);
            if !p.is_finite() {
                let msg = format!("vertex {} is not finite: {p}", offset + k);
                return Err(at(path, 1, 1, msg));
            }
            joined.positions.push(p);
        }
        any_normals |= !mesh.normals.is_empty();
        if mesh.normals.len() == mesh.positions.len() {
            joined
                .normals
                .extend(mesh.normals.chunks_exact(3).map(Vec3::from_slice));
        } else {
            joined.missing_normals += count.saturating_sub(mesh.normals.len() / 3);
        }
        let corners = mesh.indices.chunks_exact(3);
        if !corners.remainder().is_empty() {
            let msg = "parse error: tobj returned a partial triangle";
            return Err(at(path, 1, 1, msg));
        }
        for corners in corners {
            let t = joined.triangles.len();
            let mut triangle = [0; 3];
            for (slot, &i) in triangle.iter_mut().zip(corners) {
                let i = i as usize;
                if i >= count {
                    let line = face_line(text, t).unwrap_or(1);
                    let msg = format!(
                        "triangle {t} refers to vertex {i} of its object, which has {count} \
                         vertices"
                    );
                    return Err(at(path, line, 1, msg));
                }
                let too_many = "too many vertices (more than 2^32 after triangulation)";
                *slot = u32::try_from(offset + i).map_err(|_| at(path, 1, 1, too_many))?;
            }
            joined.triangles.push(triangle);
            joined.material_ids.push(mesh.material_id);
        }
    }
    if !any_normals {
        joined.missing_normals = 0;
    }
    Ok(joined)
}

/// The line of the `f` statement that triangle `t` (counted from 0) comes from.
fn face_line(text: &str, t: usize) -> Option<usize> {
    let mut end = 0;
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() == Some("f") {
            end += words.count().saturating_sub(2);
            if end > t {
                return Some(i + 1);
            }
        }
    }
    None
}

/// Unit normals, or none (face normals) if any vertex lacks one or has a zero-length one.
fn finish_normals(
    mut normals: Vec<Vec3>,
    missing: usize,
    vertices: usize,
    path: &Path,
    warnings: &mut Vec<String>,
) -> Vec<Vec3> {
    if missing > 0 {
        warnings.push(format!(
            "{}: {missing} of {vertices} vertices have no normal (`vn`); using face normals",
            path.display(),
        ));
        return Vec::new();
    }
    // In f64, so that tiny f32 normals still normalise.
    let zero = normals
        .iter()
        .filter(|n| n.as_dvec3().length() == 0.0)
        .count();
    if zero > 0 {
        warnings.push(format!(
            "{}: {zero} vertex normals have zero length; using face normals",
            path.display()
        ));
        return Vec::new();
    }
    for n in &mut normals {
        *n = n.as_dvec3().normalize().as_vec3();
    }
    normals
}

/// Whether a triangle has a repeated index or zero area (relative to its size).
fn is_degenerate(positions: &[Vec3], &[a, b, c]: &[u32; 3]) -> bool {
    if a == b || b == c || c == a {
        return true;
    }
    let p = |i: u32| {
        positions
            .get(i as usize)
            .map_or(DVec3::ZERO, |p| p.as_dvec3())
    };
    let (a, b, c) = (p(a), p(b), p(c));
    let longest = (b - a)
        .length_squared()
        .max((c - b).length_squared())
        .max((a - c).length_squared());
    (b - a).cross(c - a).length() <= DEGENERATE_RATIO * longest
}

/// The MTL libraries of one OBJ file, filled as tobj meets its `mtllib` statements.
struct MtlLibraries<'a> {
    obj: &'a Path,
    dir: &'a Path,
    materials: Vec<Material>,
    names: Vec<String>,
    warnings: Vec<String>,
    /// `names.len()` after each `mtllib`.
    loaded: Vec<usize>,
    /// The first malformed library, reported once tobj is done.
    error: Option<Error>,
}

impl MtlLibraries<'_> {
    /// Index of the material for triangles without one: the library's `default`, or a new one.
    fn default_material(&mut self) -> usize {
        if let Some(i) = self.names.iter().rposition(|n| n == DEFAULT_MATERIAL) {
            return i;
        }
        self.names.push(DEFAULT_MATERIAL.to_owned());
        self.materials.push(Material::default());
        self.names.len() - 1
    }

    /// tobj's material loader: reads the library, and hands tobj the new materials' names, which
    /// it numbers after those of earlier libraries, as `names` does.
    fn add(&mut self, name: &Path) -> tobj::MTLLoadResult {
        let first = self.names.len();
        if self.error.is_none() {
            if let Err(error) = self.read(&name.to_string_lossy()) {
                self.error = Some(error);
            }
        }
        self.loaded.push(self.names.len());
        let names = &self.names[first..];
        let materials = names
            .iter()
            .map(|name| tobj::Material {
                name: name.clone(),
                ..Default::default()
            })
            .collect();
        // A repeated name resolves to its last definition, as in tobj.
        let index = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), i))
            .collect();
        Ok((materials, index))
    }

    fn read(&mut self, name: &str) -> Result<()> {
        if name.is_empty() {
            let obj = self.obj.display();
            self.warnings.push(format!("{obj}: `mtllib` names no file"));
            return Ok(());
        }
        let path = self.dir.join(name);
        match std::fs::read(&path) {
            Ok(bytes) => {
                let text = String::from_utf8_lossy(&bytes);
                for (name, material) in parse_mtl(&text, &path, &mut self.warnings)? {
                    self.names.push(name);
                    self.materials.push(material);
                }
            }
            // `mtllib a.mtl b.mtl` names two libraries, but tobj passes the rest of the line as
            // one name, since a file name may contain spaces.
            Err(_) if name.split_whitespace().nth(1).is_some() => {
                for part in name.split_whitespace() {
                    self.read(part)?;
                }
            }
            Err(e) => self.warnings.push(format!(
                "{}: cannot read material library {} ({e}); continuing without it",
                self.obj.display(),
                path.display()
            )),
        }
        Ok(())
    }
}

/// One `newmtl` block as written.
#[derive(Default)]
struct MtlRecord {
    ka: Option<Vec3>,
    kd: Option<Vec3>,
    ks: Option<Vec3>,
    tf: Option<Vec3>,
    ns: Option<f32>,
    ni: Option<f32>,
    d: Option<f32>,
    tr: Option<f32>,
    illum: Option<u32>,
}

impl MtlRecord {
    /// The Phong material, by the table in the module documentation.
    fn phong(&self) -> Material {
        let mut m = Material::default();
        let illum = self.illum.unwrap_or(2);
        if let Some(kd) = self.kd {
            m.diffuse = 1.0;
            m.color = kd;
        }
        if let Some(ka) = self.ka {
            m.ambient = ka.max_element();
        }
        m.specular = 0.0;
        if let Some(ks) = self.ks.filter(|&ks| ks != Vec3::ZERO && illum >= 2) {
            m.specular = 1.0;
            m.specular_color = ks;
        }
        if let Some(ns) = self.ns {
            m.shininess = ns;
        }
        if let Some(ni) = self.ni {
            m.ior = ni;
        }
        if let Some(tf) = self.tf {
            m.transmission_color = tf;
        }
        m.reflectivity = match illum {
            3..=9 => self.ks.map_or(0.5, |ks| ks.max_element().min(1.0)),
            _ => 0.0,
        };
        let dissolve = self.d.or(self.tr.map(|tr| 1.0 - tr));
        m.transmissivity = match (dissolve, illum) {
            (Some(d), _) => 1.0 - d,
            (None, 4 | 6 | 7 | 9) => 0.9,
            (None, _) => 0.0,
        };
        m
    }
}

/// Parses an MTL library into named Phong materials, in file order.
fn parse_mtl(
    text: &str,
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<Vec<(String, Material)>> {
    let mut materials = Vec::new();
    let mut current: Option<(String, MtlRecord)> = None;
    let unit = |x: f32| (0.0..=1.0).contains(&x);
    for (i, line) in text
        .strip_prefix('\u{feff}')
        .unwrap_or(text)
        .lines()
        .enumerate()
    {
        let mut words = words(line);
        let Some((offset, keyword)) = words.next() else {
            continue;
        };
        if keyword.starts_with('#') {
            continue;
        }
        let st = Statement {
            path,
            number: i + 1,
            line,
            keyword,
            offset,
        };
        if keyword == "newmtl" {
            let name = rest_of(line, keyword);
            if name.is_empty() {
                return Err(st.error(offset, "missing material name"));
            }
            materials.extend(current.take().map(|(name, m)| (name, m.phong())));
            current = Some((name.to_owned(), MtlRecord::default()));
            continue;
        }
        // Statements before the first `newmtl` belong to no material.
        let Some((name, m)) = current.as_mut() else {
            continue;
        };
        let values: Vec<_> = words.take_while(|(_, w)| !w.starts_with('#')).collect();
        match keyword {
            "Ka" => m.ka = Some(mtl_colour(&st, &values)?),
            "Kd" => m.kd = Some(mtl_colour(&st, &values)?),
            "Ks" => m.ks = Some(mtl_colour(&st, &values)?),
            "Tf" => m.tf = Some(mtl_colour(&st, &values)?),
            "Ns" => m.ns = Some(mtl_scalar(&st, &values, ">= 0", |x| x >= 0.0)?),
            "Ni" => {
                let ni = mtl_scalar(&st, &values, "finite", |_| true)?;
                if ni <= 0.0 {
                    warnings.push(format!(
                        "{}:{}: material {name}: Ni {ni} is not an index of refraction; using 1",
                        path.display(),
                        st.number
                    ));
                }
                m.ni = Some(if ni > 0.0 { ni } else { 1.0 });
            }
            "d" => {
                let values = match values.as_slice() {
                    [(_, "-halo"), rest @ ..] => rest,
                    all => all,
                };
                m.d = Some(mtl_scalar(&st, values, "in [0, 1]", unit)?);
            }
            "Tr" => m.tr = Some(mtl_scalar(&st, &values, "in [0, 1]", unit)?),
            "illum" => {
                let [(offset, word)] = values[..] else {
                    let msg = format!("expected 1 number, got {}", values.len());
                    return Err(st.error(st.offset, msg));
                };
                let illum = word.parse().ok().filter(|&n: &u32| n <= 10);
                let msg = format!("must be an integer from 0 to 10, got \"{word}\"");
                m.illum = Some(illum.ok_or_else(|| st.error(offset, msg))?);
            }
            _ => {}
        }
    }
    materials.extend(current.map(|(name, m)| (name, m.phong())));
    Ok(materials)
}

/// An MTL colour: `r g b`, or one number for grey; components finite and >= 0.
fn mtl_colour(st: &Statement, values: &[(usize, &str)]) -> Result<Vec3> {
    let component = |word: (usize, &str)| {
        let x = st.finite(word)?;
        if x < 0.0 {
            return Err(st.error(word.0, format_args!("must be >= 0, got {x}")));
        }
        Ok(x)
    };
    match *values {
        [grey] => Ok(Vec3::splat(component(grey)?)),
        [r, g, b] => Ok(Vec3::new(component(r)?, component(g)?, component(b)?)),
        _ => {
            let msg = format!("expected 1 or 3 numbers, got {}", values.len());
            Err(st.error(st.offset, msg))
        }
    }
}

/// One finite MTL number that must satisfy `ok`, described by `rule`.
fn mtl_scalar(
    st: &Statement,
    values: &[(usize, &str)],
    rule: &str,
    ok: impl Fn(f32) -> bool,
) -> Result<f32> {
    let [word] = *values else {
        let msg = format!("expected 1 number, got {}", values.len());
        return Err(st.error(st.offset, msg));
    };
    let x = st.finite(word)?;
    if !ok(x) {
        return Err(st.error(word.0, format_args!("must be {rule}, got {x}")));
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use std::io::Write;
    use std::path::PathBuf;

    use super::*;

    /// A directory of test files under the system's temp dir, removed when dropped.
    struct TempDir(PathBuf);

    impl TempDir {
        fn new(test: &str) -> TempDir {
            let dir = std::env::temp_dir()
                .join(format!("luch-mesh-{}", std::process::id()))
                .join(test);
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            TempDir(dir)
        }

        fn write(&self, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
            let path = self.0.join(name);
            std::fs::write(&path, contents).unwrap();
            path
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
            // Fails while other tests still use it; the last one removes it.
            if let Some(parent) = self.0.parent() {
                let _ = std::fs::remove_dir(parent);
            }
        }
    }

    /// Writes `files` (the first is the OBJ) to a fresh directory and loads the OBJ.
    fn load_files(test: &str, files: &[(&str, &str)]) -> (Result<Mesh>, Vec<String>, PathBuf) {
        let dir = TempDir::new(test);
        let paths: Vec<_> = files
            .iter()
            .map(|(name, text)| dir.write(name, text))
            .collect();
        let mut warnings = Vec::new();
        let mesh = load(&paths[0], &mut warnings);
        (mesh, warnings, paths[0].clone())
    }

    fn load_obj(test: &str, obj: &str) -> (Result<Mesh>, Vec<String>, PathBuf) {
        load_files(test, &[("mesh.obj", obj)])
    }

    /// Asserts that `result` is an `Error::Scene` at `path:line:col` whose message contains
    /// `needle`, and that its one-line display starts with the location.
    fn assert_scene_error(
        result: Result<Mesh>,
        path: &Path,
        line: usize,
        col: usize,
        needle: &str,
    ) {
        let error = match result {
            Ok(_) => panic!(
                "{}: expected an error containing {needle:?}",
                path.display()
            ),
            Err(e) => e,
        };
        let shown = error.to_string();
        let Error::Scene {
            path: p,
            line: l,
            col: c,
            msg,
        } = error
        else {
            panic!("expected Error::Scene, got {error:?}");
        };
        assert_eq!(p, path);
        assert_eq!((l, c), (line, col), "{msg}");
        assert!(msg.contains(needle), "{msg:?} lacks {needle:?}");
        assert!(!shown.contains('\n'), "{shown}");
        assert!(
            shown.starts_with(&format!("{}:{line}:{col}: ", path.display())),
            "{shown}"
        );
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() <= 1e-6 * b.abs().max(1.0)
    }

    const QUAD: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";

    #[test]
    fn quad_and_pentagon_are_fanned_in_order() {
        let (mesh, warnings, _) = load_obj("quad", &format!("{QUAD}v 0.5 2 0\nf 1 2 3 5 4\n"));
        let mesh = mesh.unwrap();
        assert_eq!(
            mesh.triangles,
            [[0, 1, 2], [0, 2, 3], [0, 1, 2], [0, 2, 4], [0, 4, 3]]
        );
        assert_eq!(mesh.positions.len(), 5);
        assert_eq!(mesh.positions[2], Vec3::new(1.0, 1.0, 0.0));
        assert!(mesh.normals.is_empty());
        assert!(mesh.materials.is_empty() && mesh.triangle_materials.is_empty());
        assert_eq!(mesh.degenerate_triangles, 0);
        assert_eq!(mesh.bounds(), (Vec3::ZERO, Vec3::new(1.0, 2.0, 0.0)));
        assert!(warnings.is_empty(), "{warnings:?}");
    }

    /// A cube of half-size 1 with one (non-unit) `vn` per face.
    const CUBE: &str = "\
        v -1 -1 -1\nv 1 -1 -1\nv -1 1 -1\nv 1 1 -1\nv -1 -1 1\nv 1 -1 1\nv -1 1 1\nv 1 1 1\n\
        vn -2 0 0\nvn 3 0 0\nvn 0 -1 0\nvn 0 0.5 0\nvn 0 0 -1\nvn 0 0 7\n\
        f 1//1 5//1 7//1 3//1\nf 2//2 4//2 8//2 6//2\nf 1//3 2//3 6//3 5//3\n\
        f 3//4 7//4 8//4 4//4\nf 1//5 3//5 4//5 2//5\nf 5//6 6//6 8//6 7//6\n";

    #[test]
    fn cube_normals_are_per_vertex_and_unit() {
        let (mesh, warnings, _) = load_obj("cube", CUBE);
        let mesh = mesh.unwrap();
        assert_eq!(mesh.triangles.len(), 12);
        // Each corner appears once per face it belongs to, with that face's normal.
        assert_eq!(mesh.positions.len(), 24);
        assert_eq!(mesh.normals.len(), 24);
        let axes = [
            Vec3::NEG_X,
            Vec3::X,
            Vec3::NEG_Y,
            Vec3::Y,
            Vec3::NEG_Z,
            Vec3::Z,
        ];
        for (t, triangle) in mesh.triangles.iter().enumerate() {
            for &i in triangle {
                let (p, n) = (mesh.positions[i as usize], mesh.normals[i as usize]);
                assert_eq!(n, axes[t / 2], "triangle {t}");
                assert_eq!(p.dot(n), 1.0, "triangle {t}: {p} is not on the face");
            }
        }
        assert_eq!(mesh.bounds(), (Vec3::splat(-1.0), Vec3::ONE));
        assert!(warnings.is_empty(), "{warnings:?}");
    }

    #[test]
    fn objects_are_joined_in_file_order() {
        let obj = "\
            o first\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n\
            o second\nv 0 0 5\nv 1 0 5\nv 0 1 5\nv 1 1 5\nf 4 5 6\nf 5 7 6\n\
            g third\nf -7 -6 -5\n";
        let mesh = load_obj("objects", obj).0.unwrap();
        assert_eq!(mesh.triangles, [[0, 1, 2], [3, 4, 5], [4, 6, 5], [7, 8, 9]]);
        let z = |t: usize| mesh.triangles[t].map(|i| mesh.positions[i as usize].z);
        assert_eq!(
            [z(0), z(1), z(2), z(3)],
            [[0.0; 3], [5.0; 3], [5.0; 3], [0.0; 3]]
        );
        assert_eq!(
            mesh.positions[mesh.triangles[2][1] as usize],
            Vec3::new(1.0, 1.0, 5.0)
        );
    }

    #[test]
    fn gzip_is_read_directly() {
        let dir = TempDir::new("gzip");
        let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        encoder.write_all(QUAD.as_bytes()).unwrap();
        let gz = encoder.finish().unwrap();
        let plain = Mesh::load(&dir.write("quad.obj", QUAD)).unwrap();
        // By name, and by content for a compressed file without the `.gz`.
        for name in ["quad.obj.gz", "quad.OBJ.GZ", "packed.obj"] {
            let mesh = Mesh::load(&dir.write(name, &gz)).unwrap();
            assert_eq!(mesh.triangles, plain.triangles, "{name}");
            assert_eq!(mesh.positions, plain.positions, "{name}");
        }

        let bad = dir.write("bad.obj.gz", QUAD);
        assert_scene_error(Mesh::load(&bad), &bad, 1, 1, "not a valid gzip file");
        let truncated = dir.write("truncated.obj.gz", &gz[..gz.len() / 2]);
        assert_scene_error(
            Mesh::load(&truncated),
            &truncated,
            1,
            1,
            "not a valid gzip file",
        );
    }

    const MATERIALS: &str = "\
        # materials\n\
        newmtl red\nKa 0.2 0.3 0.1\nKd 0.8 0.1 0.1\nKs 0.5 0.4 0.3\nNs 50\nillum 3\n\n\
        newmtl glass\n  Kd 0.1 0.1 0.1\n  Ks 2 2 2\n  Ni 1.5\n  d 0.2\n  Tf 0.9 1 0.9\n  illum 4\n\
        newmtl clear\nillum 7\n\
        newmtl matte\nKd 0.5 # grey\nKs 1 1 1\nillum 1\n\
        newmtl veil\nTr 0.25\nKs 0 0 0\nmap_Kd veil.png\n";

    #[test]
    fn mtl_maps_onto_phong() {
        let obj = "\
            mtllib mesh.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n\
            f 1 2 3\nusemtl red\nf 1 2 3\nusemtl glass\nf 2 4 3\nusemtl clear\nf 1 2 4\n\
            usemtl\tmatte\nf 1 3 4\nusemtl nosuch\nf 1 2 3\nusemtl veil\nf 2 3 4\n\
            usemtl red\nf 2 4 3\n";
        let (mesh, warnings, _) = load_files("mtl", &[("mesh.obj", obj), ("mesh.mtl", MATERIALS)]);
        let mesh = mesh.unwrap();
        let names = ["red", "glass", "clear", "matte", "veil", "default"];
        assert_eq!(mesh.material_names, names);
        assert_eq!(mesh.triangle_materials, [5, 0, 1, 2, 3, 5, 4, 0]);
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(
            warnings[0].contains("mesh.obj:15: usemtl nosuch"),
            "{warnings:?}"
        );

        let [red, glass, clear, matte, veil, default] = mesh.materials[..] else {
            panic!("{} materials", mesh.materials.len());
        };
        let d = Material::default();
        assert_eq!(default, d);
        assert_eq!((red.ambient, red.diffuse), (0.3, 1.0));
        assert_eq!(red.color, Vec3::new(0.8, 0.1, 0.1));
        assert_eq!(
            (red.specular, red.specular_color),
            (1.0, Vec3::new(0.5, 0.4, 0.3))
        );
        assert_eq!(
            (red.shininess, red.reflectivity, red.transmissivity),
            (50.0, 0.5, 0.0)
        );
        assert_eq!(red.ior, 1.0);

        assert_eq!(
            (glass.ambient, glass.diffuse, glass.color),
            (0.1, 1.0, Vec3::splat(0.1))
        );
        assert_eq!(
            (glass.specular, glass.specular_color),
            (1.0, Vec3::splat(2.0))
        );
        assert_eq!((glass.ior, glass.reflectivity), (1.5, 1.0));
        assert!(close(glass.transmissivity, 0.8), "{}", glass.transmissivity);
        assert_eq!(glass.transmission_color, Vec3::new(0.9, 1.0, 0.9));
        assert_eq!(glass.shininess, d.shininess);

        assert_eq!((clear.diffuse, clear.color), (d.diffuse, d.color));
        assert_eq!(
            (clear.reflectivity, clear.transmissivity, clear.specular),
            (0.5, 0.9, 0.0)
        );

        assert_eq!((matte.diffuse, matte.color), (1.0, Vec3::splat(0.5)));
        assert_eq!((matte.specular, matte.reflectivity), (0.0, 0.0));

        assert_eq!(
            (veil.transmissivity, veil.specular, veil.reflectivity),
            (0.25, 0.0, 0.0)
        );
        assert_eq!(
            (veil.diffuse, veil.color, veil.ambient),
            (d.diffuse, d.color, d.ambient)
        );
    }

    #[test]
    fn mtl_default_and_library_lists() {
        let obj = "mtllib a.mtl b.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nusemtl b\nf 1 2 3\n";
        let a = "newmtl default\nKd 0 1 0\n";
        let b = "newmtl b\nKd 0 0 1\n";
        let (mesh, warnings, _) =
            load_files("mtllists", &[("mesh.obj", obj), ("a.mtl", a), ("b.mtl", b)]);
        let mesh = mesh.unwrap();
        // The library's own `default` serves the triangles without `usemtl`.
        assert_eq!(mesh.material_names, ["default", "b"]);
        assert_eq!(mesh.triangle_materials, [0, 1]);
        assert_eq!(mesh.materials[1].color, Vec3::Z);
        assert!(warnings.is_empty(), "{warnings:?}");
    }

    #[test]
    fn usemtl_above_its_mtllib_gets_the_default() {
        let obj = format!("usemtl b\nmtllib b.mtl\n{QUAD}usemtl b\nf 1 2 3\n");
        let b = "newmtl b\nKd 0 0 1\n";
        let (mesh, warnings, _) = load_files("usemtl_order", &[("mesh.obj", &obj), ("b.mtl", b)]);
        let mesh = mesh.unwrap();
        assert_eq!(mesh.material_names, ["b", "default"]);
        assert_eq!(mesh.triangle_materials, [1, 1, 0]);
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(warnings[0].contains("mesh.obj:1: usemtl b: only an `mtllib` below"));
    }

    #[test]
    fn missing_mtl_is_a_warning() {
        let obj = format!("mtllib gone.mtl\nusemtl red\n{QUAD}");
        let (mesh, warnings, _) = load_obj("nomtl", &obj);
        let mesh = mesh.unwrap();
        assert!(mesh.materials.is_empty() && mesh.material_names.is_empty());
        assert!(mesh.triangle_materials.is_empty());
        assert_eq!(mesh.triangles.len(), 2);
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(warnings[0].contains("gone.mtl"), "{warnings:?}");
    }

    #[test]
    fn bad_mtl_is_an_error_at_its_line() {
        let cases = [
            (
                "newmtl m\nKd 0.5 0.5\n",
                2,
                1,
                "Kd: expected 1 or 3 numbers, got 2",
            ),
            ("newmtl m\nKs\n", 2, 1, "Ks: expected 1 or 3 numbers, got 0"),
            (
                "newmtl m\nKd 1 x 1\n",
                2,
                6,
                "Kd: expected a number, got \"x\"",
            ),
            ("newmtl m\nKd 1 -1 1\n", 2, 6, "Kd: must be >= 0, got -1"),
            (
                "newmtl m\nKa nan 1 1\n",
                2,
                4,
                "Ka: must be a finite number, got NaN",
            ),
            ("newmtl m\n\td 2\n", 2, 4, "d: must be in [0, 1], got 2"),
            ("newmtl m\nNs -1\n", 2, 4, "Ns: must be >= 0, got -1"),
            ("newmtl m\nNi 1 2\n", 2, 1, "Ni: expected 1 number, got 2"),
            (
                "newmtl m\nillum 2.5\n",
                2,
                7,
                "illum: must be an integer from 0 to 10",
            ),
            ("newmtl\n", 1, 1, "newmtl: missing material name"),
        ];
        for (i, (mtl, line, col, needle)) in cases.into_iter().enumerate() {
            let obj = format!("mtllib mesh.mtl\n{QUAD}");
            let dir = TempDir::new(&format!("badmtl{i}"));
            let obj = dir.write("mesh.obj", obj);
            let mtl = dir.write("mesh.mtl", mtl);
            assert_scene_error(Mesh::load(&obj), &mtl, line, col, needle);
        }
    }

    #[test]
    fn mtl_ni_zero_warns() {
        let obj = format!("mtllib m.mtl\nusemtl m\n{QUAD}");
        let (mesh, warnings, _) = load_files(
            "ni",
            &[
                ("mesh.obj", &obj),
                ("m.mtl", "newmtl m\nNi 0\nd -halo 0.5\n"),
            ],
        );
        let mesh = mesh.unwrap();
        assert_eq!(
            (mesh.materials[0].ior, mesh.materials[0].transmissivity),
            (1.0, 0.5)
        );
        assert!(
            warnings.len() == 1 && warnings[0].contains("m.mtl:2"),
            "{warnings:?}"
        );
    }

    #[test]
    fn missing_file_is_an_io_error() {
        let dir = TempDir::new("missing");
        for path in [dir.0.join("nothing.obj"), dir.0.clone()] {
            match Mesh::load(&path) {
                Err(Error::Io { path: p, .. }) => assert_eq!(p, path),
                Err(e) => panic!("expected Error::Io, got {e:?}"),
                Ok(_) => panic!("{} loaded", path.display()),
            }
        }
    }

    #[test]
    fn bad_obj_is_an_error_at_its_line() {
        // `T` stands for three good vertices on lines 1 to 3.
        let cases = [
            (
                "v 0 0 0\nv 1 x 0\n",
                2,
                5,
                "v: expected a number, got \"x\"",
            ),
            ("v 0 0\n", 1, 1, "v: expected 3 numbers, got 2"),
            ("v 0 0 0 1 1\n", 1, 9, "v: expected `v x y z`"),
            ("v 1 2 3 0\n", 1, 9, "v: the weight w is 0"),
            (
                "# c\nv nan 0 0\n",
                2,
                3,
                "v: vertex must be finite, got (NaN, 0, 0)",
            ),
            (
                "v 0 1e39 0\n",
                1,
                5,
                "v: vertex must be finite, got (0, inf, 0)",
            ),
            (
                "v 1 1 1 1e-40\n",
                1,
                3,
                "vertex (divided by w) must be finite",
            ),
            (
                "vn 0 -inf 0\n",
                1,
                6,
                "vn: normal must be finite, got (0, -inf, 0)",
            ),
            ("vn 0 1\n", 1, 1, "vn: expected 3 numbers, got 2"),
            ("vt\n", 1, 1, "vt: expected 2 numbers"),
            (
                "Tf 1 2 4\n",
                4,
                7,
                "f: vertex index 4 is out of range (the file has 3 `v` statements)",
            ),
            (
                "Tf 1 2 3\nf 1 2 99\n",
                5,
                7,
                "f: vertex index 99 is out of range",
            ),
            (
                "Tf 1 0 2\n",
                4,
                5,
                "f: vertex index 0 is invalid (OBJ indices count from 1)",
            ),
            (
                "Tf -4 1 2\n",
                4,
                3,
                "f: relative vertex index -4 reaches before the first `v`",
            ),
            (
                "Tvn 0 0 1\nf 1//0 2//1 3//1\n",
                5,
                3,
                "f: normal index 0 is invalid",
            ),
            (
                "Tvn 0 0 1\nf 1//-5 2//1 3//1\n",
                5,
                3,
                "relative normal index -5",
            ),
            (
                "Tvn 0 0 1\nf 1//9 2//1 3//1\n",
                5,
                3,
                "normal index 9 is out of range (the file has 1",
            ),
            (
                "Tf 1/1 2/1 3/1\n",
                4,
                3,
                "texture coordinate index 1 is out of range (the file has 0",
            ),
            (
                "Tvt 0 0\nf 1/-9223372036854775807 2/1 3/1\n",
                5,
                3,
                "relative texture coordinate",
            ),
            (
                "Tf 1 2\n",
                4,
                1,
                "f: a face needs at least 3 vertices, got 2",
            ),
            ("Tf 1 2 3 # tri\n", 4, 9, "f: expected a vertex reference"),
            ("Tf 1/1/1/1 2 3\n", 4, 3, "f: expected a vertex reference"),
            ("Tf /1 2 3\n", 4, 3, "f: expected a vertex reference"),
            (
                "Tf 1 2 99999999999999999999\n",
                4,
                7,
                "f: expected a vertex reference",
            ),
            ("Tusemtl \n", 4, 1, "usemtl: missing material name"),
            ("", 1, 1, "no triangles"),
            ("T# nothing here\n", 1, 1, "no triangles"),
        ];
        for (i, (obj, line, col, needle)) in cases.into_iter().enumerate() {
            let obj = obj.replacen('T', "v 0 0 0\nv 1 0 0\nv 0 1 0\n", 1);
            let (mesh, _, path) = load_obj(&format!("badobj{i}"), &obj);
            assert_scene_error(mesh, &path, line, col, needle);
        }
    }

    #[test]
    fn one_line_display() {
        let (mesh, _, path) = load_obj("display", "v 0 0 0\nv 1 x 0\n");
        let shown = mesh.err().map(|e| e.to_string());
        let expected = format!("{}:2:5: v: expected a number, got \"x\"", path.display());
        assert_eq!(shown, Some(expected));
    }

    #[test]
    fn degenerate_triangles_are_counted_in_place() {
        let obj = "\
            v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 0 0 0\nv 1e-20 0 0\nv 0 1e-20 0\n\
            f 1 2 4\nf 1 1 4\nf 1 2 3\nf 1 5 4\nf 2 3 4\nf 1 6 7\n";
        let (mesh, warnings, _) = load_obj("degenerate", obj);
        let mesh = mesh.unwrap();
        // Repeated index, collinear, coincident corners; the tiny triangle is fine.
        assert_eq!(mesh.degenerate_triangles, 3);
        assert_eq!(
            mesh.triangles[..5],
            [[0, 1, 2], [0, 0, 2], [0, 1, 3], [0, 4, 2], [1, 3, 2]]
        );
        assert_eq!(mesh.triangles.len(), 6);
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(
            warnings[0].contains("3 of 6 triangles are degenerate"),
            "{warnings:?}"
        );
    }

    #[test]
    fn bad_normals_fall_back_to_face_normals() {
        let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n";
        let zero = format!("{tri}vn 0 0 1\nvn 0 0 0\nf 1//1 2//1 3//2\n");
        let partial = format!("{tri}vn 0 0 1\nf 1//1 2//1 3//1\nf 2 4 3\n");
        let objects = format!("{tri}vn 0 0 1\no a\nf 1//1 2//1 3//1\no b\nf 2 4 3\n");
        let cases = [
            (zero, "1 vertex normals have zero length"),
            (partial, "3 of 6 vertices have no normal"),
            (objects, "3 of 6 vertices have no normal"),
        ];
        for (i, (obj, needle)) in cases.into_iter().enumerate() {
            let (mesh, warnings, _) = load_obj(&format!("normals{i}"), &obj);
            assert!(mesh.unwrap().normals.is_empty(), "{obj}");
            assert_eq!(warnings.len(), 1, "{warnings:?}");
            assert!(
                warnings[0].contains(needle),
                "{warnings:?} lacks {needle:?}"
            );
        }
        let tiny = format!("{tri}vn 1e-30 0 0\nf 1//1 2//1 3//1\n");
        let mesh = load_obj("normals_tiny", &tiny).0.unwrap();
        assert_eq!(mesh.normals, [Vec3::X; 3]);
    }

    #[test]
    fn awkward_but_valid_text_loads() {
        // BOM, CRLF, a Latin-1 comment, tabs, `vt u`, a polyline, points, mixed vertex colours.
        let mut obj = b"\xef\xbb\xbf# caf\xe9\r\nv 0 0 0 1 0 0\r\n".to_vec();
        obj.extend_from_slice(
            b"\tv 1 0 0\r\nv 0 1 0\r\nvt 0.5\r\nl 1 2 3\r\np 1\r\nf\t1/1 2/1 3/1\r\n",
        );
        let dir = TempDir::new("awkward");
        let mesh = Mesh::load(&dir.write("mesh.obj", obj)).unwrap();
        assert_eq!(mesh.triangles, [[0, 1, 2]]);
        assert_eq!(mesh.positions, [Vec3::ZERO, Vec3::X, Vec3::Y]);
    }

    #[test]
    fn bad_tobj_indices_are_caught() {
        let model = |indices: Vec<u32>| tobj::Model {
            mesh: tobj::Mesh {
                positions: vec![0.0; 9],
                indices,
                ..Default::default()
            },
            name: String::new(),
        };
        let path = Path::new("mesh.obj");
        let text = "f 1 2 3\nf 1 2 3 4\n";
        let models = [model(vec![0, 1, 2]), model(vec![0, 1, 2, 2, 1, 3])];
        let error = join(&models, path, text).err().map(|e| e.to_string());
        let expected = "mesh.obj:2:1: triangle 2 refers to vertex 3 of its object, which has 3 \
                        vertices";
        assert_eq!(error.as_deref(), Some(expected));
        let partial = [model(vec![0, 1])];
        assert!(join(&partial, path, text).is_err());
    }

    /// The Stanford bunny shipped in scenes/meshes (see its README).
    #[test]
    fn bunny() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/meshes/bunny.obj");
        let mesh = Mesh::load(&path).unwrap();
        assert_eq!(mesh.triangles.len(), 3674);
        assert_eq!(mesh.positions.len(), 1839);
        assert_eq!(mesh.degenerate_triangles, 0);
        assert!(mesh.normals.is_empty() && mesh.materials.is_empty());
        let (lo, hi) = mesh.bounds();
        let expected = (
            Vec3::new(-4.958475, -0.003149, -3.729833),
            Vec3::new(4.94885, 9.654748, 3.810639),
        );
        for (got, want) in [(lo, expected.0), (hi, expected.1)] {
            assert!((got - want).abs().max_element() <= 1e-6, "{got} != {want}");
        }
    }
}
