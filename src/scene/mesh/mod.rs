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

mod check;
mod mtl;

use std::cell::RefCell;
use std::collections::HashSet;
use std::io::Read;
use std::path::Path;

use glam::{DVec3, Vec3};

use crate::scene::Material;
use crate::{Error, Result};

use check::{check_obj, normalize_obj, Usemtl};
use mtl::MtlLibraries;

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

/// The most MTL materials one mesh may use (2²⁴: every slot is exact as an f32).
pub const MAX_MATERIALS: usize = 1 << 24;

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
    // The ray queries read a triangle's slot as a whole float (render::geometry's triplets).
    if libraries.materials.len() > MAX_MATERIALS {
        let msg = format!(
            "{} materials, more than the {MAX_MATERIALS} a mesh may have",
            libraries.materials.len()
        );
        return Err(at(path, 1, 1, msg));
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

#[cfg(test)]
mod tests;
