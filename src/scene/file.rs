//! Reads the TOML scene format (docs/scene-format.md) into a validated [`Scene`].
//!
//! Every problem in a file becomes one [`Error::Scene`] with the line and column of the
//! offending value (or key, or table) and a message that starts with the field's dotted path,
//! e.g. `objects[2].radius: must be > 0, got -1`.
//!
//! The file is read in two steps:
//!
//! 1. serde turns the text into a small tree ([`Node`]) that keeps the byte position of every
//!    key and array element. Its visitors accept anything TOML can hold, so the only errors
//!    left to this step are TOML syntax errors.
//! 2. The tree is checked field by field: unknown fields, missing fields, wrong types, wrong
//!    array lengths, non-finite numbers, ranges, and the cross-field rules (look_at differs
//!    from position, up is not parallel to the view, materials exist, triangles have area).
//!
//! Derived `Deserialize` structs with `#[serde(deny_unknown_fields)]` are not used because the
//! errors serde produces for them name neither the table nor the array index (`unknown field
//! "radiu"` or `invalid type: string, expected f64` without saying where in `objects` it is),
//! internally tagged enums (the objects' `type`) lose all position information, and
//! `toml::Spanned` fails on tables that have no span of their own (dotted keys, implicit
//! parent tables). Checking the tree by hand gives every message its path and position, and
//! unknown fields are still errors everywhere.

use std::fmt;
use std::ops::Range;
use std::path::Path;

use glam::{DVec3, Vec3};
use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use toml::Spanned;

use super::{
    Camera, Checker, FovAxis, Material, Object, PointLight, RenderSettings, Scene, ShadowMode,
    Shape, MAX_DEPTH_LIMIT,
};
use crate::{Error, Result};

/// Name under which the built-in default material is listed when an object needs it.
const DEFAULT_MATERIAL: &str = "default";

/// Parses and validates the scene in `text`; `path` is only used in error messages.
pub(super) fn parse(text: &str, path: &Path) -> Result<Scene> {
    let cx = Cx { text, path };
    let root: RootNode = toml::from_str(text).map_err(|e| cx.toml_error(&e))?;
    let mut top = Fields {
        cx: &cx,
        path: String::new(),
        at: 0,
        entries: match root.0 {
            Node::Table(entries) => entries,
            // The document root is always a table; this arm only keeps the code total.
            other => return Err(cx.error(0, format!("expected a table, got {}", other.kind()))),
        },
    };
    top.reject_unknown(
        &[
            "background",
            "ambient",
            "camera",
            "render",
            "lights",
            "materials",
            "objects",
        ],
        "the scene",
    )?;

    let background = top.take("background").map(Field::color).transpose()?;
    let ambient = top.take("ambient").map(Field::color).transpose()?;
    let camera = match top.take("camera") {
        Some(field) => camera(field.table()?)?,
        None => {
            return Err(cx.error(
                0,
                "camera: required table is missing (add a [camera] section)",
            ))
        }
    };
    let render = top
        .take("render")
        .map(|f| f.table().and_then(render))
        .transpose()?;
    let lights = match top.take("lights") {
        Some(field) => field
            .tables()?
            .into_iter()
            .map(light)
            .collect::<Result<Vec<_>>>()?,
        None => Vec::new(),
    };
    let (mut material_names, mut materials) = match top.take("materials") {
        Some(field) => field
            .table()?
            .into_fields()
            .into_iter()
            .map(|(name, field)| Ok((name, material(field.table()?)?)))
            .collect::<Result<Vec<_>>>()?
            .into_iter()
            .unzip(),
        None => (Vec::new(), Vec::new()),
    };
    let parsed = match top.take("objects") {
        Some(field) => field
            .tables()?
            .into_iter()
            .map(object)
            .collect::<Result<Vec<_>>>()?,
        None => Vec::new(),
    };

    // Objects without a material (or naming "default" explicitly) use the built-in default,
    // unless the file defines its own `[materials.default]`.
    let defined = material_names.join(", ");
    let wants_default = parsed
        .iter()
        .any(|(_, m)| m.as_ref().is_none_or(|m| m.name == DEFAULT_MATERIAL));
    if wants_default && !material_names.iter().any(|n| n == DEFAULT_MATERIAL) {
        material_names.push(DEFAULT_MATERIAL.to_owned());
        materials.push(Material::default());
    }
    let mut objects = Vec::with_capacity(parsed.len());
    for (shape, reference) in parsed {
        let name = reference
            .as_ref()
            .map_or(DEFAULT_MATERIAL, |m| m.name.as_str());
        let index = material_names.iter().position(|n| n == name);
        let material = match (index, reference) {
            (Some(index), _) => index,
            (None, Some(m)) => {
                let known = if defined.is_empty() {
                    "no materials are defined".to_owned()
                } else {
                    format!("defined: {defined}")
                };
                return Err(cx.error(
                    m.at,
                    format!("{}: unknown material {:?} ({known})", m.path, m.name),
                ));
            }
            // The default material was appended above whenever an object lacks a reference.
            (None, None) => return Err(cx.error(0, "internal error: default material missing")),
        };
        let material =
            u32::try_from(material).map_err(|_| cx.error(0, "materials: too many materials"))?;
        objects.push(Object { shape, material });
    }

    Ok(Scene {
        camera,
        background: background.unwrap_or(Vec3::ZERO),
        ambient: ambient.unwrap_or(Vec3::ZERO),
        lights,
        materials,
        material_names,
        objects,
        render: render.unwrap_or_default(),
    })
}

fn camera(mut t: Fields<'_>) -> Result<Camera> {
    t.reject_unknown(
        &[
            "position", "look_at", "up", "fov", "fov_axis", "width", "height",
        ],
        "[camera]",
    )?;
    let position = t.require("position")?.vec3()?;
    let look_at_field = t.require("look_at")?;
    let look_at_at = look_at_field.at;
    let look_at = look_at_field.vec3()?;
    let up_field = t.take("up");
    let up_at = up_field.as_ref().map(|f| f.at);
    let up = up_field.map(Field::vec3).transpose()?.unwrap_or(Vec3::Y);
    let fov_degrees = t
        .take("fov")
        .map(|f| f.number_where("in (0, 180)", |x| x > 0.0 && x < 180.0))
        .transpose()?
        .unwrap_or(45.0);
    let fov_axis = t
        .take("fov_axis")
        .map(|f| {
            f.choice(
                "fov axis",
                &[
                    ("vertical", FovAxis::Vertical),
                    ("horizontal", FovAxis::Horizontal),
                ],
            )
        })
        .transpose()?
        .unwrap_or(FovAxis::Vertical);
    let width = t.take("width").map(Field::size).transpose()?.unwrap_or(640);
    let height = t
        .take("height")
        .map(Field::size)
        .transpose()?
        .unwrap_or(480);

    let cx = t.cx;
    let view = look_at - position;
    if view == Vec3::ZERO {
        return Err(cx.error(
            look_at_at,
            format!("camera.look_at: equals camera.position ({})", V(position)),
        ));
    }
    // The renderer normalises the view direction in f32, so that must work.
    let Some(dir) = view.try_normalize() else {
        return Err(cx.error(
            look_at_at,
            "camera.look_at: too close to or too far from camera.position to give a view direction",
        ));
    };
    let Some(up) = normalize(up) else {
        let at = up_at.unwrap_or(t.at);
        return Err(cx.error(at, format!("camera.up: must not be zero, got {}", V(up))));
    };
    // |dir × up| is the sine of the angle between two unit vectors: this is the relative
    // tolerance |a × b| < 1e-6·|a|·|b|.
    if dir.cross(up).length() < 1e-6 {
        return Err(match up_at {
            Some(at) => cx.error(
                at,
                format!(
                    "camera.up: parallel to the view direction from camera.position to \
                     camera.look_at ({})",
                    V(dir)
                ),
            ),
            None => cx.error(
                look_at_at,
                "camera.look_at: the view direction is parallel to camera.up (default \
                 [0, 1, 0]); set camera.up to another direction",
            ),
        });
    }
    Ok(Camera {
        position,
        look_at,
        up,
        fov_degrees,
        fov_axis,
        width,
        height,
    })
}

fn render(mut t: Fields<'_>) -> Result<RenderSettings> {
    t.reject_unknown(&["max_depth", "min_contribution", "shadows"], "[render]")?;
    let defaults = RenderSettings::default();
    let max_depth = match t.take("max_depth") {
        // The bounds fit in u32, so the conversion cannot fail once the range check passed.
        Some(f) => u32::try_from(f.integer(0, i64::from(MAX_DEPTH_LIMIT))?).unwrap_or(0),
        None => defaults.max_depth,
    };
    let min_contribution = t
        .take("min_contribution")
        .map(|f| f.number_where("in [0, 1]", |x| (0.0..=1.0).contains(&x)))
        .transpose()?
        .unwrap_or(defaults.min_contribution);
    let shadows = t
        .take("shadows")
        .map(|f| {
            f.choice(
                "shadow mode",
                &[
                    ("filtered", ShadowMode::Filtered),
                    ("opaque", ShadowMode::Opaque),
                ],
            )
        })
        .transpose()?
        .unwrap_or(defaults.shadows);
    Ok(RenderSettings {
        max_depth,
        min_contribution,
        shadows,
    })
}

fn light(mut t: Fields<'_>) -> Result<PointLight> {
    t.reject_unknown(
        &["position", "color", "intensity", "attenuation"],
        "a light",
    )?;
    let position = t.require("position")?.vec3()?;
    let color = t.take("color").map(Field::color).transpose()?;
    let intensity = t.take("intensity").map(Field::non_negative).transpose()?;
    let attenuation = match t.take("attenuation") {
        Some(f) => {
            let (at, path) = (f.at, f.path.clone());
            let c = f.color()?;
            if c == Vec3::ZERO {
                return Err(t.cx.error(
                    at,
                    format!("{path}: must not be all zero (f_att = 1/(c0 + c1·d + c2·d²))"),
                ));
            }
            c.to_array()
        }
        None => [1.0, 0.0, 0.0],
    };
    Ok(PointLight {
        position,
        color: color.unwrap_or(Vec3::ONE),
        intensity: intensity.unwrap_or(1.0),
        attenuation,
    })
}

fn material(mut t: Fields<'_>) -> Result<Material> {
    t.reject_unknown(
        &[
            "ambient",
            "diffuse",
            "color",
            "specular",
            "specular_color",
            "shininess",
            "reflectivity",
            "transmissivity",
            "transmission_color",
            "ior",
            "checker",
        ],
        "a material",
    )?;
    let d = Material::default();
    let mut scalar = |key: &str, default: f32, rule: &str, ok: fn(f32) -> bool| {
        t.take(key)
            .map(|f| f.number_where(rule, ok))
            .transpose()
            .map(|v| v.unwrap_or(default))
    };
    let unit = |x: f32| (0.0..=1.0).contains(&x);
    let ambient = scalar("ambient", d.ambient, ">= 0", |x| x >= 0.0)?;
    let diffuse = scalar("diffuse", d.diffuse, ">= 0", |x| x >= 0.0)?;
    let specular = scalar("specular", d.specular, ">= 0", |x| x >= 0.0)?;
    let shininess = scalar("shininess", d.shininess, ">= 0", |x| x >= 0.0)?;
    let reflectivity = scalar("reflectivity", d.reflectivity, "in [0, 1]", unit)?;
    let transmissivity = scalar("transmissivity", d.transmissivity, "in [0, 1]", unit)?;
    let ior = scalar("ior", d.ior, "> 0", |x| x > 0.0)?;
    let mut color = |key: &str, default: Vec3| {
        t.take(key)
            .map(Field::color)
            .transpose()
            .map(|v| v.unwrap_or(default))
    };
    let color_d = color("color", d.color)?;
    let specular_color = color("specular_color", d.specular_color)?;
    let transmission_color = color("transmission_color", d.transmission_color)?;
    let checker = t
        .take("checker")
        .map(|f| f.table().and_then(checker))
        .transpose()?;
    Ok(Material {
        ambient,
        diffuse,
        color: color_d,
        specular,
        specular_color,
        shininess,
        reflectivity,
        transmissivity,
        transmission_color,
        ior,
        checker,
    })
}

fn checker(mut t: Fields<'_>) -> Result<Checker> {
    t.reject_unknown(&["colors", "size"], "a checker")?;
    let colors = t.require("colors")?.elements(2, "2 colours")?;
    let mut pair = [Vec3::ZERO; 2];
    for (slot, f) in pair.iter_mut().zip(colors) {
        *slot = f.color()?;
    }
    let size = t
        .take("size")
        .map(|f| f.number_where("> 0", |x| x > 0.0))
        .transpose()?
        .unwrap_or(1.0);
    Ok(Checker { colors: pair, size })
}

/// An object's `material = "name"`, resolved once all materials are known.
struct MaterialRef {
    name: String,
    path: String,
    at: usize,
}

fn object(mut t: Fields<'_>) -> Result<(Shape, Option<MaterialRef>)> {
    #[derive(Clone, Copy)]
    enum Kind {
        Sphere,
        Plane,
        Triangle,
    }
    // Unknown fields first: a misspelt `type` should be reported as such, not as missing.
    t.reject_unknown(
        &[
            "type", "center", "radius", "point", "normal", "vertices", "material",
        ],
        "an object",
    )?;
    let kind = t.require("type")?.choice(
        "object type",
        &[
            ("sphere", Kind::Sphere),
            ("plane", Kind::Plane),
            ("triangle", Kind::Triangle),
        ],
    )?;
    let (fields, owner): (&[&str], _) = match kind {
        Kind::Sphere => (&["type", "center", "radius", "material"], "a sphere"),
        Kind::Plane => (&["type", "point", "normal", "material"], "a plane"),
        Kind::Triangle => (&["type", "vertices", "material"], "a triangle"),
    };
    t.reject_unknown(fields, owner)?;
    let shape = match kind {
        Kind::Sphere => Shape::Sphere {
            center: t.require("center")?.vec3()?,
            radius: t.require("radius")?.number_where("> 0", |x| x > 0.0)?,
        },
        Kind::Plane => {
            let point = t.require("point")?.vec3()?;
            let f = t.require("normal")?;
            let (at, path) = (f.at, f.path.clone());
            let normal = f.vec3()?;
            let Some(normal) = normalize(normal) else {
                return Err(t
                    .cx
                    .error(at, format!("{path}: must not be zero, got {}", V(normal))));
            };
            Shape::Plane { point, normal }
        }
        Kind::Triangle => {
            let f = t.require("vertices")?;
            let (at, path) = (f.at, f.path.clone());
            let mut vertices = [Vec3::ZERO; 3];
            for (slot, v) in vertices.iter_mut().zip(f.elements(3, "3 vertices")?) {
                *slot = v.vec3()?;
            }
            if degenerate(vertices) {
                return Err(t.cx.error(
                    at,
                    format!("{path}: degenerate triangle (its vertices coincide or lie on a line)"),
                ));
            }
            Shape::Triangle { vertices }
        }
    };
    let material = match t.take("material") {
        Some(f) => Some(MaterialRef {
            name: f.string()?.to_owned(),
            path: f.path,
            at: f.at,
        }),
        None => None,
    };
    Ok((shape, material))
}

/// Normalises `v` after scaling it by its largest component, so that vectors whose squared
/// length under- or overflows f32 still normalise; `None` only for the zero vector.
fn normalize(v: Vec3) -> Option<Vec3> {
    let scale = v.abs().max_element();
    if scale > 0.0 {
        (v / scale).try_normalize()
    } else {
        None
    }
}

/// Whether a triangle has (numerically) no area: twice its area is small next to the square
/// of its longest edge. Computed in f64 so that huge or tiny coordinates don't overflow.
fn degenerate([a, b, c]: [Vec3; 3]) -> bool {
    let (a, b, c) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
    let longest = (b - a)
        .length_squared()
        .max((c - b).length_squared())
        .max((a - c).length_squared());
    let twice_area = DVec3::cross(b - a, c - a).length();
    twice_area <= 1e-6 * longest
}

// ---------------------------------------------------------------------------------------------
// Checking fields

/// The text being read and its path, for turning byte positions into error locations.
struct Cx<'a> {
    text: &'a str,
    path: &'a Path,
}

impl Cx<'_> {
    fn error(&self, at: usize, msg: impl Into<String>) -> Error {
        let (line, col) = line_col(self.text, at);
        Error::Scene {
            path: self.path.to_path_buf(),
            line,
            col,
            msg: msg.into(),
        }
    }

    fn toml_error(&self, e: &toml::de::Error) -> Error {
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
    fn value_at(&self, key: &Range<usize>) -> usize {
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
fn line_col(text: &str, at: usize) -> (usize, usize) {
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
fn key_segment(key: &str) -> String {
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

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key_segment(key)
    } else {
        format!("{path}.{}", key_segment(key))
    }
}

/// A table being checked: fields are taken out one by one.
struct Fields<'a> {
    cx: &'a Cx<'a>,
    /// Dotted path of the table; empty for the document root.
    path: String,
    /// Where the table is (its header, its key, or its first character).
    at: usize,
    entries: Vec<(Spanned<String>, Node)>,
}

impl<'a> Fields<'a> {
    /// Fails on the first field (in file order) that is not in `allowed`.
    fn reject_unknown(&self, allowed: &[&str], owner: &str) -> Result<()> {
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

    fn take(&mut self, key: &str) -> Option<Field<'a>> {
        let i = self.entries.iter().position(|(k, _)| k.get_ref() == key)?;
        let (k, node) = self.entries.remove(i);
        Some(Field {
            cx: self.cx,
            path: join(&self.path, key),
            at: self.cx.value_at(&k.span()),
            node,
        })
    }

    fn require(&mut self, key: &str) -> Result<Field<'a>> {
        match self.take(key) {
            Some(field) => Ok(field),
            None => Err(self.cx.error(
                self.at,
                format!("{}: required field is missing", join(&self.path, key)),
            )),
        }
    }

    /// All remaining fields with their keys, sorted by key.
    fn into_fields(self) -> Vec<(String, Field<'a>)> {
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
struct Field<'a> {
    cx: &'a Cx<'a>,
    path: String,
    at: usize,
    node: Node,
}

impl<'a> Field<'a> {
    fn fail<T>(&self, msg: impl fmt::Display) -> Result<T> {
        Err(self.cx.error(self.at, format!("{}: {msg}", self.path)))
    }

    fn expected<T>(&self, what: &str) -> Result<T> {
        self.fail(format_args!("expected {what}, got {}", self.node.kind()))
    }

    fn table(self) -> Result<Fields<'a>> {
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
    fn tables(self) -> Result<Vec<Fields<'a>>> {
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
    fn elements(self, n: usize, what: &str) -> Result<Vec<Field<'a>>> {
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
    fn number(&self) -> Result<f32> {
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
    fn number_where(self, rule: &str, ok: impl Fn(f32) -> bool) -> Result<f32> {
        let x = self.number()?;
        if ok(x) {
            Ok(x)
        } else {
            self.fail(format_args!("must be {rule}, got {}", self.node))
        }
    }

    fn non_negative(self) -> Result<f32> {
        self.number_where(">= 0", |x| x >= 0.0)
    }

    fn vec3(self) -> Result<Vec3> {
        let mut v = [0.0; 3];
        for (slot, f) in v.iter_mut().zip(self.elements(3, "3 numbers")?) {
            *slot = f.number()?;
        }
        Ok(Vec3::from_array(v))
    }

    /// Three numbers, each >= 0 (colours; also attenuation coefficients).
    fn color(self) -> Result<Vec3> {
        let mut v = [0.0; 3];
        for (slot, f) in v.iter_mut().zip(self.elements(3, "3 numbers")?) {
            *slot = f.non_negative()?;
        }
        Ok(Vec3::from_array(v))
    }

    /// An integer in `lo..=hi`.
    fn integer(&self, lo: i64, hi: i64) -> Result<i64> {
        match self.node {
            Node::Int(i) if i < lo => self.fail(format_args!("must be >= {lo}, got {i}")),
            Node::Int(i) if i > hi => self.fail(format_args!("must be <= {hi}, got {i}")),
            Node::Int(i) => Ok(i),
            Node::Float(x) => self.fail(format_args!("must be an integer, got {}", Num(x))),
            _ => self.expected("an integer"),
        }
    }

    /// An image size in pixels.
    fn size(self) -> Result<u32> {
        let n = self.integer(1, i64::from(u32::MAX))?;
        // In range by the check above.
        Ok(u32::try_from(n).unwrap_or(u32::MAX))
    }

    fn string(&self) -> Result<&str> {
        match &self.node {
            Node::Str(s) => Ok(s),
            _ => self.expected("a string"),
        }
    }

    /// One of the strings in `options`; `what` names the setting in the message.
    fn choice<T: Copy>(&self, what: &str, options: &[(&str, T)]) -> Result<T> {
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
struct Num(f64);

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
struct V(Vec3);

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
enum Node {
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
    fn kind(&self) -> &'static str {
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
enum Ctx {
    /// A field's value. No field holds a table, so a table here is only named (`Opaque`).
    Value,
    /// The document root.
    Root,
    /// `[camera]`, `[render]`, one light, material or object, or a material's checker.
    Section,
    /// `lights` and `objects`: arrays of sections.
    Sections,
    /// `materials`: a table of sections.
    Materials,
}

impl Ctx {
    fn child(self, key: &str) -> Ctx {
        match (self, key) {
            (Ctx::Root, "camera" | "render") => Ctx::Section,
            (Ctx::Root, "lights" | "objects") => Ctx::Sections,
            (Ctx::Root, "materials") => Ctx::Materials,
            (Ctx::Materials, _) | (Ctx::Section, "checker") => Ctx::Section,
            _ => Ctx::Value,
        }
    }
}

/// Reads a [`Node`] in a given context.
struct NodeSeed(Ctx);

impl<'de> DeserializeSeed<'de> for NodeSeed {
    type Value = Node;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Node, D::Error> {
        d.deserialize_any(NodeVisitor(self.0))
    }
}

// `Spanned` (the only way to learn an array element's position) needs a `Deserialize` type
// rather than a seed, hence one wrapper per context an array element can be in.

/// The document.
struct RootNode(Node);
/// An array element in a field value.
struct ValueNode(Node);
/// An element of `lights` or `objects`.
struct SectionNode(Node);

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
struct NodeVisitor(Ctx);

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

#[cfg(test)]
mod tests {
    use super::*;

    const FULL: &str = r#"
background = [0.1, 0.2, 0.5]
ambient = [0.2, 0.2, 0.2]

[camera]
position = [0, 1, 5]
look_at = [0, 0.5, 0]
fov = 60
fov_axis = "horizontal"
width = 320

[render]
max_depth = 8
shadows = "opaque"

[[lights]]
position = [5, 10, 5]
intensity = 0.5
attenuation = [1, 0.1, 0]

[[lights]]
position = [-5, 10, 5]
color = [1, 0.5, 0.25]

[materials.glass]
diffuse = 0.1
transmissivity = 0.9
ior = 1.5

[materials.floor]
checker = { colors = [[1, 1, 1], [0, 0, 0]], size = 0.5 }

[[objects]]
type = "sphere"
center = [0, 1, 0]
radius = 1.0
material = "glass"

[[objects]]
type = "plane"
point = [0, 0, 0]
normal = [0, 2, 0]
material = "floor"

[[objects]]
type = "triangle"
vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
"#;

    /// The smallest valid scene (3 lines, ending inside `[camera]`); bad inputs append to it.
    const MINIMAL: &str = "[camera]\nposition = [0, 1, 5]\nlook_at = [0, 0, 0]\n";

    fn parse_str(text: &str) -> Result<Scene> {
        parse(text, Path::new("test.toml"))
    }

    /// `MINIMAL` followed by `extra`, which starts on line 4.
    fn with(extra: &str) -> String {
        format!("{MINIMAL}{extra}")
    }

    /// `MINIMAL` and one object with the given fields, which start on line 5.
    fn with_object(fields: &str) -> String {
        with(&format!("[[objects]]\n{fields}"))
    }

    /// Parses `text`, expecting a scene error; returns its line, column and message.
    fn fail(text: &str) -> (usize, usize, String) {
        match parse_str(text) {
            Err(Error::Scene {
                path,
                line,
                col,
                msg,
            }) => {
                assert_eq!(path, Path::new("test.toml"));
                assert!(!msg.contains('\n'), "multi-line message: {msg:?}");
                (line, col, msg)
            }
            Err(other) => panic!("expected a scene error, got {other}"),
            Ok(_) => panic!("expected an error for:\n{text}"),
        }
    }

    /// Asserts that `text` fails on `line` with a message containing each of `parts`.
    #[track_caller]
    fn fails_at(text: &str, line: usize, parts: &[&str]) {
        let (l, c, msg) = fail(text);
        assert_eq!(l, line, "wrong line ({l}:{c}) for {msg:?}");
        for part in parts {
            assert!(msg.contains(part), "{msg:?} lacks {part:?}");
        }
    }

    #[test]
    fn full_scene() {
        let s = parse_str(FULL).unwrap();
        assert_eq!(s.background, Vec3::new(0.1, 0.2, 0.5));
        assert_eq!(s.ambient, Vec3::splat(0.2));
        let camera = Camera {
            position: Vec3::new(0.0, 1.0, 5.0),
            look_at: Vec3::new(0.0, 0.5, 0.0),
            up: Vec3::Y,
            fov_degrees: 60.0,
            fov_axis: FovAxis::Horizontal,
            width: 320,
            height: 480,
        };
        assert_eq!(s.camera, camera);
        let render = RenderSettings {
            max_depth: 8,
            min_contribution: 1.0 / 256.0,
            shadows: ShadowMode::Opaque,
        };
        assert_eq!(s.render, render);
        let light = |position, color, intensity, attenuation| PointLight {
            position,
            color,
            intensity,
            attenuation,
        };
        assert_eq!(
            s.lights,
            [
                light(Vec3::new(5.0, 10.0, 5.0), Vec3::ONE, 0.5, [1.0, 0.1, 0.0]),
                light(
                    Vec3::new(-5.0, 10.0, 5.0),
                    Vec3::new(1.0, 0.5, 0.25),
                    1.0,
                    [1.0, 0.0, 0.0]
                ),
            ]
        );
        // User materials sorted by name, then the default one for the triangle.
        assert_eq!(s.material_names, ["floor", "glass", "default"]);
        let checker = Checker {
            colors: [Vec3::ONE, Vec3::ZERO],
            size: 0.5,
        };
        let floor = Material {
            checker: Some(checker),
            ..Material::default()
        };
        let glass = Material {
            diffuse: 0.1,
            transmissivity: 0.9,
            ior: 1.5,
            ..Material::default()
        };
        assert_eq!(s.materials, [floor, glass, Material::default()]);
        let sphere = Shape::Sphere {
            center: Vec3::Y,
            radius: 1.0,
        };
        // The normal was given as [0, 2, 0].
        let plane = Shape::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        };
        let triangle = Shape::Triangle {
            vertices: [Vec3::ZERO, Vec3::X, Vec3::Y],
        };
        let object = |shape, material| Object { shape, material };
        assert_eq!(
            s.objects,
            [object(sphere, 1), object(plane, 0), object(triangle, 2)]
        );
    }

    #[test]
    fn minimal_scene_uses_defaults() {
        let s = parse_str(MINIMAL).unwrap();
        assert_eq!((s.background, s.ambient), (Vec3::ZERO, Vec3::ZERO));
        assert_eq!(s.camera.up, Vec3::Y);
        assert_eq!(s.camera.fov_degrees, 45.0);
        assert_eq!(s.camera.fov_axis, FovAxis::Vertical);
        assert_eq!((s.camera.width, s.camera.height), (640, 480));
        assert_eq!(s.render, RenderSettings::default());
        assert!(s.lights.is_empty() && s.objects.is_empty());
        assert!(s.materials.is_empty() && s.material_names.is_empty());
    }

    #[test]
    fn default_material() {
        let sphere = "type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n";
        // The user's own "default" is used instead of the built-in one.
        let s = parse_str(&with(&format!(
            "[materials.default]\ndiffuse = 0.5\n[[objects]]\n{sphere}"
        )))
        .unwrap();
        assert_eq!(s.material_names, ["default"]);
        assert_eq!(s.materials[0].diffuse, 0.5);
        assert_eq!(s.objects[0].material, 0);
        // Naming "default" without defining it picks the built-in one.
        let s = parse_str(&with_object(&format!("{sphere}material = \"default\"\n"))).unwrap();
        assert_eq!(s.material_names, ["default"]);
        assert_eq!(s.materials, [Material::default()]);
        // Nothing is appended when every object names a material.
        let s = parse_str(&with(&format!(
            "[materials.red]\n[[objects]]\n{sphere}material = \"red\"\n"
        )))
        .unwrap();
        assert_eq!(s.material_names, ["red"]);
    }

    #[test]
    fn inline_tables_and_dotted_keys() {
        let text = "camera.position = [0, 1, 5]\n\
                    camera.look_at = [0, 0, 0]\n\
                    materials.red.color = [1, 0, 0]\n\
                    objects = [{ type = \"sphere\", center = [0, 0, 0], radius = 2, \
                    material = \"red\" }]\n";
        let s = parse_str(text).unwrap();
        assert_eq!(s.material_names, ["red"]);
        assert_eq!(s.materials[0].color, Vec3::X);
        assert_eq!(s.objects[0].material, 0);
        // Positions inside inline tables point at the value.
        let text = "objects = [{ type = \"sphere\", center = [0, 0, 0], radius = -2 }]\n";
        let (line, col, msg) = fail(&format!("{text}{MINIMAL}"));
        assert_eq!((line, col), (1, 60));
        assert_eq!(msg, "objects[0].radius: must be > 0, got -2");
    }

    #[test]
    fn tiny_up_and_normal_are_normalised() {
        let text = with(
            "up = [0, 1e-30, 0]\n[[objects]]\ntype = \"plane\"\npoint = [0, 0, 0]\n\
             normal = [1e-30, 0, 0]\n",
        );
        let s = parse_str(&text).unwrap();
        assert_eq!(s.camera.up, Vec3::Y);
        let plane = Shape::Plane {
            point: Vec3::ZERO,
            normal: Vec3::X,
        };
        assert_eq!(s.objects[0].shape, plane);
    }

    #[test]
    fn syntax_errors() {
        fails_at(&with("fov = 45 deg\n"), 4, &["invalid TOML"]);
        // An unclosed array is noticed where the next line fails to continue it.
        let text = "[camera]\nposition = [0, 1, 5\nlook_at = [0, 0, 0]\n";
        fails_at(text, 3, &["invalid TOML"]);
        fails_at("[camera]\nposition = \n", 2, &["TOML"]);
        fails_at(&with("fov = 1\nfov = 2\n"), 5, &["duplicate key `fov`"]);
    }

    #[test]
    fn unknown_fields() {
        fails_at(
            &format!("colour = [1, 1, 1]\n{MINIMAL}"),
            1,
            &["colour: unknown field (the scene has: background, ambient, camera"],
        );
        fails_at(
            &with("fov_angle = 40\n"),
            4,
            &["camera.fov_angle: unknown field"],
        );
        fails_at(
            &with("[camera.lens]\nf = 1\n"),
            4,
            &["camera.lens: unknown field"],
        );
        fails_at(
            &with("[render]\nbounces = 3\n"),
            5,
            &["render.bounces: unknown field"],
        );
        fails_at(
            &with("[[lights]]\nposition = [0, 0, 0]\ncolour = [1, 1, 1]\n"),
            6,
            &["lights[0].colour: unknown field"],
        );
        fails_at(
            &with("[materials.m]\nrefraction = 1\n"),
            5,
            &["materials.m.refraction: unknown field"],
        );
        fails_at(
            &with("[materials.m]\nchecker = { colors = [[1, 1, 1], [0, 0, 0]], scale = 2 }\n"),
            5,
            &["materials.m.checker.scale: unknown field"],
        );
    }

    #[test]
    fn unknown_field_in_object() {
        let text = with(
            "[[objects]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\n\
             [[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nnormal = [0, 1, 0]\n",
        );
        fails_at(
            &text,
            12,
            &["objects[1].normal: unknown field (a sphere has: "],
        );
        let text = with_object("type = \"sphere\"\ncentre = [0, 0, 0]\nradius = 1\n");
        fails_at(&text, 6, &["objects[0].centre: unknown field"]);
        // A misspelt `type` is reported as unknown rather than `type` as missing.
        let text = with_object("typ = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n");
        fails_at(&text, 5, &["objects[0].typ: unknown field"]);
    }

    #[test]
    fn unknown_object_type() {
        fails_at(
            &with_object("type = \"cube\"\n"),
            5,
            &[r#"objects[0].type: unknown object type "cube" (expected "sphere", "plane" or "#],
        );
        fails_at(
            &with_object("center = [0, 0, 0]\n"),
            4,
            &["objects[0].type: required field is missing"],
        );
    }

    #[test]
    fn unknown_material() {
        let text = with(
            "[materials.floor]\n[materials.glass]\n[materials.mirror]\n[[objects]]\n\
             type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"glas\"\n",
        );
        let (line, col, msg) = fail(&text);
        assert_eq!((line, col), (11, 12));
        let expected =
            r#"objects[0].material: unknown material "glas" (defined: floor, glass, mirror)"#;
        assert_eq!(msg, expected);
        let text =
            with_object("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"x\"\n");
        fails_at(
            &text,
            8,
            &["unknown material \"x\" (no materials are defined)"],
        );
    }

    #[test]
    fn bad_radius() {
        let sphere = |r: &str| {
            with_object(&format!(
                "type = \"sphere\"\ncenter = [0, 0, 0]\nradius = {r}\n"
            ))
        };
        let (line, col, msg) = fail(&sphere("-1"));
        assert_eq!((line, col), (7, 10));
        assert_eq!(msg, "objects[0].radius: must be > 0, got -1");
        fails_at(&sphere("0"), 7, &["objects[0].radius: must be > 0, got 0"]);
        fails_at(
            &sphere("\"big\""),
            7,
            &["objects[0].radius: expected a number, got a string"],
        );
    }

    #[test]
    fn non_finite_numbers() {
        let (line, col, msg) = fail("[camera]\nposition = [0, nan, 5]\nlook_at = [0, 0, 0]\n");
        assert_eq!((line, col), (2, 16));
        assert_eq!(msg, "camera.position[1]: must be a finite number, got nan");
        fails_at(
            &with("[[lights]]\nposition = [0, 0, 0]\nintensity = inf\n"),
            6,
            &["lights[0].intensity: must be a finite number, got inf"],
        );
        fails_at(
            &with("fov = -inf\n"),
            4,
            &["camera.fov: must be a finite number, got -inf"],
        );
        // Finite in TOML (f64) but not in the renderer's f32.
        let text = "[camera]\nposition = [0, 0, 1e39]\nlook_at = [0, 0, 0]\n";
        fails_at(text, 2, &["camera.position[2]: 1e39 is out of range"]);
    }

    #[test]
    fn zero_normal() {
        let text = with_object("type = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 0, 0]\n");
        fails_at(
            &text,
            7,
            &["objects[0].normal: must not be zero, got [0, 0, 0]"],
        );
    }

    #[test]
    fn camera_geometry() {
        fails_at(
            &with("up = [0, 0, 0]\n"),
            4,
            &["camera.up: must not be zero"],
        );
        fails_at(
            "[camera]\nposition = [0, 1, 5]\nlook_at = [0, 1, 5]\n",
            3,
            &["camera.look_at: equals camera.position ([0, 1, 5])"],
        );
        // Looking straight down with the default up.
        fails_at(
            "[camera]\nposition = [0, 5, 0]\nlook_at = [0, 0, 0]\n",
            3,
            &["camera.look_at: the view direction is parallel to camera.up"],
        );
        fails_at(
            "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\nup = [0, 0, -2]\n",
            4,
            &["camera.up: parallel to the view direction"],
        );
        // Nearly but not quite parallel is fine.
        let text = "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\nup = [0, 0.001, 1]\n";
        assert!(parse_str(text).is_ok());
        fails_at(
            &with("fov = 180\n"),
            4,
            &["camera.fov: must be in (0, 180), got 180"],
        );
        fails_at(
            &with("fov = 0\n"),
            4,
            &["camera.fov: must be in (0, 180), got 0"],
        );
        fails_at(
            &with("fov_axis = \"diagonal\"\n"),
            4,
            &[
                r#"camera.fov_axis: unknown fov axis "diagonal""#,
                r#"(expected "vertical" or "#,
            ],
        );
    }

    #[test]
    fn bad_integers() {
        fails_at(
            &with("width = 0\n"),
            4,
            &["camera.width: must be >= 1, got 0"],
        );
        fails_at(
            &with("height = 480.5\n"),
            4,
            &["camera.height: must be an integer, got 480.5"],
        );
        fails_at(
            &with("width = 1e3\n"),
            4,
            &["camera.width: must be an integer, got 1000"],
        );
        fails_at(
            &with("[render]\nmax_depth = 17\n"),
            5,
            &["render.max_depth: must be <= 16, got 17"],
        );
        fails_at(
            &with("[render]\nmax_depth = -1\n"),
            5,
            &["render.max_depth: must be >= 0"],
        );
    }

    #[test]
    fn render_settings() {
        fails_at(
            &with("[render]\nmin_contribution = 2\n"),
            5,
            &["render.min_contribution: must be in [0, 1], got 2"],
        );
        fails_at(
            &with("[render]\nshadows = \"soft\"\n"),
            5,
            &[r#"render.shadows: unknown shadow mode "soft" (expected "filtered" or "opaque")"#],
        );
    }

    #[test]
    fn material_ranges() {
        fails_at(
            &with("[materials.mirror]\nreflectivity = 1.5\n"),
            5,
            &["materials.mirror.reflectivity: must be in [0, 1], got 1.5"],
        );
        fails_at(
            &with("[materials.m]\ntransmissivity = -0.1\n"),
            5,
            &["materials.m.transmissivity: must be in [0, 1], got -0.1"],
        );
        fails_at(
            &with("[materials.m]\nior = 0\n"),
            5,
            &["materials.m.ior: must be > 0"],
        );
        fails_at(
            &with("[materials.m]\nshininess = -1\n"),
            5,
            &["materials.m.shininess: must be >= 0"],
        );
        fails_at(
            &with("[materials.m]\ncolor = [1, -0.5, 1]\n"),
            5,
            &["materials.m.color[1]: must be >= 0, got -0.5"],
        );
        fails_at(
            &with(
                "[materials.\"my mat\"]\nchecker = { colors = [[1, 1, 1], [0, 0, 0]], size = 0 }\n",
            ),
            5,
            &["materials.\"my mat\".checker.size: must be > 0"],
        );
        fails_at(
            &with("[materials.m]\nchecker = { colors = [[1, 1, 1]] }\n"),
            5,
            &["materials.m.checker.colors: expected an array of 2 colours, got 1 element"],
        );
        fails_at(
            &with("[materials.m]\nchecker = { size = 1 }\n"),
            5,
            &["materials.m.checker.colors: required field is missing"],
        );
    }

    #[test]
    fn missing_camera() {
        let (line, col, msg) = fail("background = [0, 0, 0]\n");
        assert_eq!((line, col), (1, 1));
        assert!(
            msg.starts_with("camera: required table is missing"),
            "{msg}"
        );
        let text = "\n[camera]\nposition = [0, 0, 0]\n";
        fails_at(text, 2, &["camera.look_at: required field is missing"]);
    }

    #[test]
    fn wrong_array_length() {
        fails_at(
            "[camera]\nposition = [0, 1]\nlook_at = [0, 0, 0]\n",
            2,
            &["camera.position: expected an array of 3 numbers, got 2 elements"],
        );
        fails_at(
            &format!("background = [0, 0, 0, 1]\n{MINIMAL}"),
            1,
            &["background: expected an array of 3 numbers, got 4 elements"],
        );
        fails_at(
            &with_object("type = \"triangle\"\nvertices = [[0, 0, 0], [1, 0, 0]]\n"),
            6,
            &["objects[0].vertices: expected an array of 3 vertices, got 2 elements"],
        );
        fails_at(
            &with_object(
                "type = \"triangle\"\nvertices = [\n  [0, 0, 0],\n  [1, 0],\n  [0, 1, 0],\n]\n",
            ),
            8,
            &["objects[0].vertices[1]: expected an array of 3 numbers, got 2 elements"],
        );
    }

    #[test]
    fn degenerate_triangle() {
        let triangle = |v: &str| with_object(&format!("type = \"triangle\"\nvertices = {v}\n"));
        let collinear = triangle("[[0, 0, 0], [1, 1, 1], [2, 2, 2]]");
        fails_at(&collinear, 6, &["objects[0].vertices: degenerate triangle"]);
        let repeated = triangle("[[1, 0, 0], [1, 0, 0], [0, 1, 0]]");
        fails_at(&repeated, 6, &["objects[0].vertices: degenerate triangle"]);
        // Thin is fine as long as it has area.
        assert!(parse_str(&triangle("[[0, 0, 0], [1, 0, 0], [0.5, 0.001, 0]]")).is_ok());
    }

    #[test]
    fn light_checks() {
        fails_at(
            &with("[[lights]]\nposition = [0, 0, 0]\nattenuation = [0, 0, 0]\n"),
            6,
            &["lights[0].attenuation: must not be all zero"],
        );
        fails_at(
            &with("[[lights]]\nposition = [0, 0, 0]\nattenuation = [1, -1, 0]\n"),
            6,
            &["lights[0].attenuation[1]: must be >= 0, got -1"],
        );
        fails_at(
            &with("[[lights]]\nintensity = 1\n"),
            4,
            &["lights[0].position: required field is missing"],
        );
    }

    #[test]
    fn wrong_kinds() {
        fails_at(
            "camera = 5\n",
            1,
            &["camera: expected a table, got an integer"],
        );
        fails_at(
            &with("[objects]\ntype = \"sphere\"\n"),
            4,
            &["objects: expected an array of tables, got a table"],
        );
        fails_at(
            &format!("objects = [5]\n{MINIMAL}"),
            1,
            &["objects[0]: expected a table, got an integer"],
        );
        fails_at(
            &with_object("type = 1\n"),
            5,
            &["objects[0].type: expected a string, got an integer"],
        );
        fails_at(
            &with("up.x = 1\n"),
            4,
            &["camera.up: expected an array of 3 numbers, got a table"],
        );
        fails_at(
            &with("width = true\n"),
            4,
            &["camera.width: expected an integer, got a boolean"],
        );
    }

    #[test]
    fn date_times() {
        // toml hands date-times to serde as a special map; they must read as values, not tables.
        fails_at(
            &with("when = 1979-05-27\n"),
            4,
            &["camera.when: unknown field"],
        );
        fails_at(
            "camera = 1979-05-27T07:32:00Z\n",
            1,
            &["camera: expected a table, got a date-time"],
        );
        fails_at(
            &with("fov = 1979-05-27\n"),
            4,
            &["camera.fov: expected a number, got a date-time"],
        );
        fails_at(
            &format!("objects = [1979-05-27]\n{MINIMAL}"),
            1,
            &["objects[0]: expected a table, got a date-time"],
        );
        fails_at(
            &with("position = [0, 07:32:00, 0]\n").replacen("position = [0, 1, 5]\n", "", 1),
            3,
            &["camera.position[1]: expected a number, got a date-time"],
        );
    }

    /// The complete example in docs/scene-format.md is a valid scene.
    #[test]
    fn documented_example_parses() {
        let doc = include_str!("../../docs/scene-format.md");
        let example = doc
            .split("## Complete example")
            .nth(1)
            .and_then(|rest| rest.split("```toml\n").nth(1))
            .and_then(|rest| rest.split("```").next())
            .expect("docs/scene-format.md has a complete example");
        let s = parse_str(example).unwrap();
        assert_eq!(s.objects.len(), 5);
        assert_eq!(
            s.material_names,
            ["floor", "glass", "mirror", "red", "default"]
        );
        assert_eq!(s.objects[4].material, 4);
    }

    #[test]
    fn line_col_counts_characters() {
        let text = "ä = 1\nbé = 2\n";
        assert_eq!(line_col(text, 0), (1, 1));
        assert_eq!(line_col(text, 3), (1, 3));
        assert_eq!(line_col(text, text.len() - 2), (2, 6));
        assert_eq!(line_col(text, 1000), (3, 1));
    }

    /// Every prefix of a valid file, and the file with any one character removed, parses or
    /// fails with a scene error; nothing panics.
    #[test]
    fn never_panics() {
        for (i, c) in FULL.char_indices() {
            let removed = format!("{}{}", &FULL[..i], &FULL[i + c.len_utf8()..]);
            for text in [&FULL[..i], removed.as_str()] {
                match parse_str(text) {
                    Ok(_) | Err(Error::Scene { .. }) => {}
                    Err(other) => panic!("unexpected error {other}"),
                }
            }
        }
    }
}
