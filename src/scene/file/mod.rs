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
//!    from position, up is not parallel to the view, materials exist, triangles have area,
//!    boxes have min < max, axes have a direction, holes and tubes fit inside their radius,
//!    csg children are solids and each top-level csg fits the kernels' limits, blobs have a
//!    positive component).
//!
//! Derived `Deserialize` structs with `#[serde(deny_unknown_fields)]` are not used because the
//! errors serde produces for them name neither the table nor the array index (`unknown field
//! "radiu"` or `invalid type: string, expected f64` without saying where in `objects` it is),
//! internally tagged enums (the objects' `type`) lose all position information, and
//! `toml::Spanned` fails on tables that have no span of their own (dotted keys, implicit
//! parent tables). Checking the tree by hand gives every message its path and position, and
//! unknown fields are still errors everywhere.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Affine3A, DVec3, Mat4, Quat, Vec3};

use super::mesh::Mesh;
use super::{
    Camera, Checker, Filter, Fog, FovAxis, Light, LightShape, Material, Object, RenderSettings,
    Sampler, Sampling, Scene, ShadowMode, Shape, DEFAULT_AREA_LIGHT_SAMPLES, MAX_DEPTH_LIMIT,
};
use crate::shape::{
    Cone, Csg, Cuboid, Cylinder, Disk, Kind, Motion, Operation, Plane, Quadric, Sphere, Torus,
    Triangle,
};
use crate::{gpu, Result};

mod blob;
mod csg;
mod fields;
use fields::*;

/// Name under which the built-in default material is listed when an object needs it.
const DEFAULT_MATERIAL: &str = "default";

/// Parses and validates the scene in `text`; `path` is only used in error messages.
pub(super) fn parse(text: &str, path: &Path) -> Result<Scene> {
    let cx = Cx { text, path };
    let scene_dir = path.parent().unwrap_or(Path::new(""));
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
            "fog",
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
            .enumerate()
            .map(|(i, t)| light(t, i))
            .collect::<Result<Vec<_>>>()?,
        None => Vec::new(),
    };
    let fog = top
        .take("fog")
        .map(|f| f.table().and_then(fog))
        .transpose()?;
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
            .map(|f| object(f, scene_dir, false))
            .collect::<Result<Vec<_>>>()?,
        None => Vec::new(),
    };

    // Objects and csg children without a material (or naming "default" explicitly) use the
    // built-in default, unless the file defines its own `[materials.default]`.
    let defined = material_names.join(", ");
    let wants_default = parsed.iter().any(|p| wants_default(p, None));
    if wants_default && !material_names.iter().any(|n| n == DEFAULT_MATERIAL) {
        material_names.push(DEFAULT_MATERIAL.to_owned());
        materials.push(Material::default());
    }
    let names = MaterialNames {
        cx: &cx,
        names: &material_names,
        defined,
    };
    let mut objects = Vec::with_capacity(parsed.len());
    let mut meshes: Vec<Arc<Mesh>> = Vec::new();
    let mut mesh_files: Vec<PathBuf> = Vec::new();
    for parsed_object in parsed {
        let ParsedObject {
            shape: ParsedShape::Mesh { file, at, path },
            transform,
            motion,
            material: reference,
            ..
        } = parsed_object
        else {
            let (at, path) = (parsed_object.at, parsed_object.path.clone());
            let object = resolve(parsed_object, None, &names)?;
            if let Shape::Csg(c) = &object.shape {
                csg::check_limits(&cx, c, at, &path)?;
            }
            objects.push(object);
            continue;
        };
        // Instancing: a file used by several objects is loaded and stored once.
        let key = std::fs::canonicalize(&file).unwrap_or_else(|_| file.clone());
        let index = match mesh_files.iter().position(|f| *f == key) {
            Some(i) => i,
            None => {
                if !file.is_file() {
                    return Err(cx.error(
                        at,
                        format!("{path}: mesh file {} not found", file.display()),
                    ));
                }
                meshes.push(Arc::new(Mesh::load(&file)?));
                mesh_files.push(key);
                meshes.len() - 1
            }
        };
        objects.push(Object {
            shape: Shape::Mesh {
                mesh: index as u32,
                use_mesh_materials: reference.is_none(),
            },
            transform,
            material: names.index(reference.as_ref())?,
            motion,
        });
    }

    Ok(Scene {
        camera,
        background: background.unwrap_or(Vec3::ZERO),
        ambient: ambient.unwrap_or(Vec3::ZERO),
        lights,
        materials,
        material_names,
        objects,
        meshes,
        render: render.unwrap_or_default(),
        fog,
    })
}

fn camera(mut t: Fields<'_>) -> Result<Camera> {
    t.reject_unknown(
        &[
            "position",
            "look_at",
            "up",
            "fov",
            "fov_axis",
            "width",
            "height",
            "aperture",
            "focus_distance",
            "shutter",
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
    let aperture = t
        .take("aperture")
        .map(Field::non_negative)
        .transpose()?
        .unwrap_or(0.0);
    let focus_distance = t
        .take("focus_distance")
        .map(|f| f.number_where("> 0", |x| x > 0.0))
        .transpose()?;
    let shutter = match t.take("shutter") {
        Some(f) => {
            let (at, path) = (f.at, f.path.clone());
            let mut v = [0.0; 2];
            for (slot, e) in v.iter_mut().zip(f.elements(2, "2 numbers [open, close]")?) {
                *slot = e.number()?;
            }
            if v[1] < v[0] {
                return Err(t.cx.error(
                    at,
                    format!(
                        "{path}: close {} is before open {} (give [open, close])",
                        Num(v[1].into()),
                        Num(v[0].into())
                    ),
                ));
            }
            v
        }
        None => [0.0, 1.0],
    };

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
        aperture,
        focus_distance,
        shutter,
    })
}

fn render(mut t: Fields<'_>) -> Result<RenderSettings> {
    t.reject_unknown(
        &[
            "max_depth",
            "min_contribution",
            "shadows",
            "samples",
            "sampler",
            "filter",
            "filter_radius",
            "seed",
            "aa_threshold",
            "aa_depth",
            "accel",
        ],
        "[render]",
    )?;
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
    let d = defaults.sampling;
    // The bounds fit in u32, so the conversions cannot fail once the range checks passed.
    let integer = |f: Option<Field<'_>>, lo: u32, hi: u32, default: u32| -> Result<u32> {
        match f {
            Some(f) => Ok(u32::try_from(f.integer(lo.into(), hi.into())?).unwrap_or(default)),
            None => Ok(default),
        }
    };
    let samples = integer(
        t.take("samples"),
        1,
        crate::sampling::MAX_SAMPLES,
        d.samples,
    )?;
    let sampler = t
        .take("sampler")
        .map(|f| {
            let choices: Vec<_> = Sampler::ALL.iter().map(|s| (s.name(), *s)).collect();
            f.choice("sampler", &choices)
        })
        .transpose()?
        .unwrap_or(d.sampler);
    let filter = t
        .take("filter")
        .map(|f| {
            let choices: Vec<_> = Filter::ALL.iter().map(|s| (s.name(), *s)).collect();
            f.choice("filter", &choices)
        })
        .transpose()?
        .unwrap_or(d.filter);
    let max_radius = crate::sampling::MAX_FILTER_RADIUS;
    let filter_radius = t
        .take("filter_radius")
        .map(|f| {
            f.number_where(&format!("in (0, {max_radius}] pixels"), |x| {
                x > 0.0 && x <= max_radius
            })
        })
        .transpose()?;
    let seed = integer(t.take("seed"), 0, u32::MAX, d.seed)?;
    let aa_threshold = t
        .take("aa_threshold")
        .map(Field::non_negative)
        .transpose()?
        .unwrap_or(d.aa_threshold);
    let aa_depth = integer(
        t.take("aa_depth"),
        1,
        crate::sampling::MAX_AA_DEPTH,
        d.aa_depth,
    )?;
    let accel = t
        .take("accel")
        .map(|f| {
            let text = f.string()?;
            crate::accel::AccelChoice::parse(text).or_else(|msg| f.fail(msg))
        })
        .transpose()?;
    Ok(RenderSettings {
        accel,
        max_depth,
        min_contribution,
        shadows,
        sampling: Sampling {
            samples,
            sampler,
            filter,
            filter_radius,
            seed,
            aa_threshold,
            aa_depth,
        },
    })
}

/// Light `index` of the file.
fn light(mut t: Fields<'_>, index: usize) -> Result<Light> {
    const COMMON: [&str; 5] = ["position", "color", "intensity", "attenuation", "shape"];
    let shape_field = t.take("shape");
    let shape_at = shape_field.as_ref().map_or(t.at, |f| f.at);
    let kind = shape_field
        .map(|f| {
            f.choice(
                "light shape",
                &[
                    ("point", gpu::LIGHT_POINT),
                    ("rectangle", gpu::LIGHT_RECTANGLE),
                    ("disk", gpu::LIGHT_DISK),
                    ("sphere", gpu::LIGHT_SPHERE),
                ],
            )
        })
        .transpose()?
        .unwrap_or(gpu::LIGHT_POINT);
    let (own, owner): (&[&str], &str) = match kind {
        gpu::LIGHT_RECTANGLE => (&["edge1", "edge2", "samples"], "a rectangle light"),
        gpu::LIGHT_DISK => (&["normal", "radius", "samples"], "a disk light"),
        gpu::LIGHT_SPHERE => (&["radius", "samples"], "a sphere light"),
        _ => (&[], "a point light"),
    };
    let allowed: Vec<&str> = COMMON.iter().chain(own).copied().collect();
    t.reject_unknown(&allowed, owner)?;
    if kind != gpu::LIGHT_POINT && index as u32 > gpu::MAX_AREA_LIGHT_INDEX {
        return Err(t.cx.error(
            shape_at,
            format!(
                "{}.shape: an area light must be among the first {} lights (their samples' \
                 random numbers run out); move it up",
                t.path,
                gpu::MAX_AREA_LIGHT_INDEX + 1
            ),
        ));
    }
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
    let radius = |t: &mut Fields<'_>| t.require("radius")?.number_where("> 0", |x| x > 0.0);
    let shape = match kind {
        gpu::LIGHT_RECTANGLE => {
            let edge = |t: &mut Fields<'_>, key: &str| -> Result<(Vec3, usize, String)> {
                let f = t.require(key)?;
                let (at, path) = (f.at, f.path.clone());
                let v = f.vec3()?;
                if normalize(v).is_none() {
                    return Err(t
                        .cx
                        .error(at, format!("{path}: must not be zero, got {}", V(v))));
                }
                Ok((v, at, path))
            };
            let (edge1, _, path1) = edge(&mut t, "edge1")?;
            let (edge2, at2, path2) = edge(&mut t, "edge2")?;
            let (a, b) = (edge1.as_dvec3(), edge2.as_dvec3());
            if a.cross(b).length() <= 1e-6 * a.length() * b.length() {
                return Err(t.cx.error(
                    at2,
                    format!(
                        "{path2}: parallel to {path1} ({}); the edges must span a rectangle",
                        V(edge1)
                    ),
                ));
            }
            LightShape::Rectangle { edge1, edge2 }
        }
        gpu::LIGHT_DISK => {
            let normal = unit_normal(t.require("normal")?)?;
            LightShape::Disk {
                normal,
                radius: radius(&mut t)?,
            }
        }
        gpu::LIGHT_SPHERE => LightShape::Sphere {
            radius: radius(&mut t)?,
        },
        _ => LightShape::Point,
    };
    let samples = match t.take("samples") {
        // The bounds fit in u32, so the conversion cannot fail once the range check passed.
        Some(f) => u32::try_from(f.integer(1, i64::from(gpu::MAX_LIGHT_SAMPLES))?).unwrap_or(1),
        None if kind == gpu::LIGHT_POINT => 1,
        None => DEFAULT_AREA_LIGHT_SAMPLES,
    };
    Ok(Light {
        position,
        color: color.unwrap_or(Vec3::ONE),
        intensity: intensity.unwrap_or(1.0),
        attenuation,
        shape,
        samples,
    })
}

fn fog(mut t: Fields<'_>) -> Result<Fog> {
    t.reject_unknown(&["color", "distance", "height_falloff"], "fog")?;
    let color = t.require("color")?.color()?;
    let distance = t.require("distance")?.number_where("> 0", |x| x > 0.0)?;
    let height_falloff = t
        .take("height_falloff")
        .map(Field::non_negative)
        .transpose()?
        .unwrap_or(0.0);
    Ok(Fog {
        color,
        distance,
        height_falloff,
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
            "reflection_roughness",
            "transmission_roughness",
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
    let reflection_roughness = scalar(
        "reflection_roughness",
        d.reflection_roughness,
        "in [0, 1]",
        unit,
    )?;
    let transmission_roughness = scalar(
        "transmission_roughness",
        d.transmission_roughness,
        "in [0, 1]",
        unit,
    )?;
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
        reflection_roughness,
        transmission_roughness,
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

/// An object's geometry as read: ready, a mesh file still to be loaded, or a csg whose
/// children's materials are still to be resolved.
enum ParsedShape {
    Ready(Shape),
    Mesh {
        file: PathBuf,
        at: usize,
        path: String,
    },
    Csg {
        operation: Operation,
        children: Vec<ParsedObject>,
    },
}

/// The fields that place an object (see [`object_transform`]) and move it ([`object_motion`]).
const TRANSFORM_FIELDS: [&str; 5] = ["translate", "rotate", "scale", "matrix", "motion"];

/// An object (or csg child) as read.
struct ParsedObject {
    shape: ParsedShape,
    transform: Affine3A,
    /// Top-level objects only; csg children move with their csg.
    motion: Option<Motion>,
    material: Option<MaterialRef>,
    /// Where its table is, and its path (`objects[2]`, `objects[0].children[1]`).
    at: usize,
    path: String,
}

/// Whether the built-in default material is needed: an object or csg child names it, or a
/// primitive has no material of its own or from a csg around it (`inherited`).
fn wants_default(p: &ParsedObject, inherited: Option<&MaterialRef>) -> bool {
    let own = p.material.as_ref();
    if own.is_some_and(|m| m.name == DEFAULT_MATERIAL) {
        return true;
    }
    let effective = own.or(inherited);
    match &p.shape {
        ParsedShape::Csg { children, .. } => children.iter().any(|c| wants_default(c, effective)),
        ParsedShape::Ready(_) | ParsedShape::Mesh { .. } => effective.is_none(),
    }
}

/// The material names in index order, for resolving references.
struct MaterialNames<'a> {
    cx: &'a Cx<'a>,
    names: &'a [String],
    /// The names the file defines, for messages.
    defined: String,
}

impl MaterialNames<'_> {
    /// The index of the material `reference` names, or of `default` for none.
    fn index(&self, reference: Option<&MaterialRef>) -> Result<u32> {
        let name = reference.map_or(DEFAULT_MATERIAL, |m| m.name.as_str());
        let index = match (self.names.iter().position(|n| n == name), reference) {
            (Some(index), _) => index,
            (None, Some(m)) => {
                let known = if self.defined.is_empty() {
                    "no materials are defined".to_owned()
                } else {
                    format!("defined: {}", self.defined)
                };
                return Err(self.cx.error(
                    m.at,
                    format!("{}: unknown material {:?} ({known})", m.path, m.name),
                ));
            }
            // The default material was appended whenever an object lacks a reference.
            (None, None) => {
                return Err(self.cx.error(0, "internal error: default material missing"))
            }
        };
        u32::try_from(index).map_err(|_| self.cx.error(0, "materials: too many materials"))
    }
}

/// The object a parsed primitive or csg becomes once materials are known; `inherited` is the
/// material of the nearest csg around it that names one. A csg's own index is that material,
/// or its first child's when it has none (its children's are the ones shown).
fn resolve(
    p: ParsedObject,
    inherited: Option<&MaterialRef>,
    names: &MaterialNames<'_>,
) -> Result<Object> {
    let effective = p.material.as_ref().or(inherited);
    let (shape, material) = match p.shape {
        ParsedShape::Ready(shape) => (shape, names.index(effective)?),
        ParsedShape::Csg {
            operation,
            children,
        } => {
            let children = children
                .into_iter()
                .map(|c| resolve(c, effective, names))
                .collect::<Result<Vec<_>>>()?;
            let material = match (effective, children.first()) {
                (Some(m), _) => names.index(Some(m))?,
                (None, Some(first)) => first.material,
                (None, None) => names.index(None)?,
            };
            let csg = Csg {
                operation,
                children,
            };
            (Shape::Csg(csg), material)
        }
        // Meshes are rejected as csg children and loaded by the caller at the top level.
        ParsedShape::Mesh { at, path, .. } => {
            return Err(names
                .cx
                .error(at, format!("{path}: internal error: mesh not loaded")))
        }
    };
    Ok(Object {
        shape,
        transform: p.transform,
        material,
        motion: p.motion,
    })
}

/// The fields of each object type besides `type`, `material` and the transform fields.
fn kind_fields(kind: Kind) -> &'static [&'static str] {
    match kind {
        Kind::Sphere => &["center", "radius"],
        Kind::Plane => &["point", "normal"],
        Kind::Triangle => &["vertices"],
        Kind::Mesh => &["path"],
        Kind::Box => &["min", "max"],
        Kind::Disk => &["center", "normal", "radius", "hole_radius"],
        Kind::Cylinder => &["base", "cap", "radius", "open"],
        Kind::Cone => &["base", "base_radius", "cap", "cap_radius", "open"],
        Kind::Torus => &["major_radius", "minor_radius"],
        Kind::Quadric => &["coefficients", "bounds"],
        Kind::Csg => &["operation", "children"],
        Kind::Blob => &["threshold", "components"],
    }
}

/// Reads one object of `objects`, or with `in_csg` one child of a csg (which must be a solid).
fn object(mut t: Fields<'_>, scene_dir: &Path, in_csg: bool) -> Result<ParsedObject> {
    // Unknown fields first, against the fields of the object's type when it has a valid one,
    // else against those of every type: a misspelt `type` should be reported as such, not as
    // missing.
    let named = t.entries.iter().find_map(|(key, node)| match node {
        Node::Str(s) if key.get_ref() == "type" => Kind::ALL.into_iter().find(|k| k.name() == s),
        _ => None,
    });
    let fields = |kind: Kind| -> Vec<&str> {
        ["type", "material"]
            .into_iter()
            .chain(kind_fields(kind).iter().copied())
            .chain(TRANSFORM_FIELDS)
            .collect()
    };
    match named {
        // Every type's name starts with a consonant.
        Some(kind) => t.reject_unknown(&fields(kind), &format!("a {}", kind.name()))?,
        None => {
            let mut every: Vec<&str> = Vec::new();
            for field in Kind::ALL.into_iter().flat_map(fields) {
                if !every.contains(&field) {
                    every.push(field);
                }
            }
            t.reject_unknown(&every, "an object")?;
        }
    }
    let types: Vec<(&str, Kind)> = Kind::ALL.iter().map(|&k| (k.name(), k)).collect();
    let kind = t.require("type")?.choice("object type", &types)?;
    if in_csg {
        csg::check_child_kind(&t, kind)?;
    }
    let transform = object_transform(&mut t)?;
    let motion = match t.take("motion") {
        Some(f) if in_csg => {
            return f.fail("a csg child moves with its csg; give the top-level csg the motion")
        }
        Some(f) => object_motion(f)?,
        None => None,
    };
    let cx = t.cx;
    let positive = |f: Field<'_>| f.number_where("> 0", |x| x > 0.0);
    let shape = match kind {
        Kind::Csg => csg::csg(&mut t, scene_dir)?,
        Kind::Blob => ParsedShape::Ready(Shape::Blob(blob::blob(&mut t)?)),
        Kind::Mesh => {
            let f = t.require("path")?;
            let (at, path) = (f.at, f.path.clone());
            let file = scene_dir.join(f.string()?);
            ParsedShape::Mesh { file, at, path }
        }
        Kind::Sphere => ParsedShape::Ready(Shape::Sphere(Sphere {
            center: t.require("center")?.vec3()?,
            radius: positive(t.require("radius")?)?,
        })),
        Kind::Plane => {
            let point = t.require("point")?.vec3()?;
            let normal = unit_normal(t.require("normal")?)?;
            ParsedShape::Ready(Shape::Plane(Plane { point, normal }))
        }
        Kind::Triangle => {
            let f = t.require("vertices")?;
            let (at, path) = (f.at, f.path.clone());
            let mut vertices = [Vec3::ZERO; 3];
            for (slot, v) in vertices.iter_mut().zip(f.elements(3, "3 vertices")?) {
                *slot = v.vec3()?;
            }
            if degenerate(vertices) {
                return Err(cx.error(
                    at,
                    format!("{path}: degenerate triangle (its vertices coincide or lie on a line)"),
                ));
            }
            ParsedShape::Ready(Shape::Triangle(Triangle { vertices }))
        }
        Kind::Box => {
            let (min, max) = min_max(&mut t)?;
            ParsedShape::Ready(Shape::Box(Cuboid { min, max }))
        }
        Kind::Disk => {
            let center = t.require("center")?.vec3()?;
            let normal = unit_normal(t.require("normal")?)?;
            let radius = positive(t.require("radius")?)?;
            let hole_radius = match t.take("hole_radius") {
                Some(f) => {
                    let hole = f.number()?;
                    if hole < 0.0 {
                        return f.fail(format_args!("must be >= 0, got {}", f.node));
                    }
                    if hole >= radius {
                        return f.fail(format_args!("must be < radius ({radius}), got {}", f.node));
                    }
                    hole
                }
                None => 0.0,
            };
            ParsedShape::Ready(Shape::Disk(Disk {
                center,
                normal,
                radius,
                hole_radius,
            }))
        }
        Kind::Cylinder => {
            let (base, cap) = axis_ends(&mut t)?;
            let radius = positive(t.require("radius")?)?;
            let open = open(&mut t)?;
            ParsedShape::Ready(Shape::Cylinder(Cylinder {
                base,
                cap,
                radius,
                open,
            }))
        }
        Kind::Cone => {
            let (base, cap) = axis_ends(&mut t)?;
            let base_radius = t.require("base_radius")?.non_negative()?;
            let f = t.require("cap_radius")?;
            let cap_radius = f.number()?;
            if cap_radius < 0.0 {
                return f.fail(format_args!("must be >= 0, got {}", f.node));
            }
            if base_radius == 0.0 && cap_radius == 0.0 {
                return f.fail("base_radius and cap_radius must not both be 0");
            }
            let open = open(&mut t)?;
            ParsedShape::Ready(Shape::Cone(Cone {
                base,
                base_radius,
                cap,
                cap_radius,
                open,
            }))
        }
        Kind::Torus => {
            let major_radius = positive(t.require("major_radius")?)?;
            let f = t.require("minor_radius")?;
            let minor_radius = f.number()?;
            if minor_radius <= 0.0 {
                return f.fail(format_args!("must be > 0, got {}", f.node));
            }
            if minor_radius >= major_radius {
                return f.fail(format_args!(
                    "must be < major_radius ({major_radius}), got {}",
                    f.node
                ));
            }
            ParsedShape::Ready(Shape::Torus(Torus {
                major_radius,
                minor_radius,
            }))
        }
        Kind::Quadric => {
            let f = t.require("coefficients")?;
            let (at, path) = (f.at, f.path.clone());
            let mut coefficients = [0.0f32; 10];
            for (slot, c) in coefficients
                .iter_mut()
                .zip(f.elements(10, "10 numbers (A to J)")?)
            {
                *slot = c.number()?;
            }
            if coefficients.iter().all(|&c| c == 0.0) {
                return Err(cx.error(at, format!("{path}: must not all be zero")));
            }
            if coefficients[..9].iter().all(|&c| c == 0.0) {
                return Err(cx.error(
                    at,
                    format!(
                        "{path}: A to I must not all be zero (a constant function has no surface)"
                    ),
                ));
            }
            let Some(bounds) = t.take("bounds") else {
                return Err(cx.error(
                    t.at,
                    format!(
                        "{}: required field is missing (a quadric is clipped to \
                         bounds = {{ min = [x, y, z], max = [x, y, z] }})",
                        join(&t.path, "bounds")
                    ),
                ));
            };
            let mut bounds = bounds.table()?;
            bounds.reject_unknown(&["min", "max"], "bounds")?;
            let (min, max) = min_max(&mut bounds)?;
            ParsedShape::Ready(Shape::Quadric(Quadric {
                coefficients,
                min,
                max,
            }))
        }
    };
    if in_csg {
        if let ParsedShape::Ready(shape) = &shape {
            csg::check_child_solid(&t, shape)?;
        }
    }
    let material = match t.take("material") {
        Some(f) => Some(MaterialRef {
            name: f.string()?.to_owned(),
            path: f.path,
            at: f.at,
        }),
        None => None,
    };
    Ok(ParsedObject {
        shape,
        transform,
        motion,
        material,
        at: t.at,
        path: t.path,
    })
}

/// A normal given as any non-zero vector, normalised.
fn unit_normal(f: Field<'_>) -> Result<Vec3> {
    let (at, path, cx) = (f.at, f.path.clone(), f.cx);
    let normal = f.vec3()?;
    normalize(normal)
        .ok_or_else(|| cx.error(at, format!("{path}: must not be zero, got {}", V(normal))))
}

/// The corners `min` and `max` of a box, with min < max on every axis.
fn min_max(t: &mut Fields<'_>) -> Result<(Vec3, Vec3)> {
    let min_field = t.require("min")?;
    let min_path = min_field.path.clone();
    let min = min_field.vec3()?;
    let f = t.require("max")?;
    let (at, path) = (f.at, f.path.clone());
    let max = f.vec3()?;
    if !max.cmpgt(min).all() {
        return Err(t.cx.error(
            at,
            format!(
                "{path}: must be > {min_path} ({}) on every axis, got {}",
                V(min),
                V(max)
            ),
        ));
    }
    Ok((min, max))
}

/// The ends `base` and `cap` of a cylinder's or cone's axis, which must give it a direction.
fn axis_ends(t: &mut Fields<'_>) -> Result<(Vec3, Vec3)> {
    let base_field = t.require("base")?;
    let base_path = base_field.path.clone();
    let base = base_field.vec3()?;
    let f = t.require("cap")?;
    let (at, path) = (f.at, f.path.clone());
    let cap = f.vec3()?;
    if cap == base {
        return Err(t
            .cx
            .error(at, format!("{path}: equals {base_path} ({})", V(base))));
    }
    // The axis is normalised in f32 (bounds, the GPU frame), so that must work.
    if (cap - base).try_normalize().is_none() {
        return Err(t.cx.error(
            at,
            format!("{path}: too close to or too far from {base_path} to give an axis direction"),
        ));
    }
    Ok((base, cap))
}

/// A cylinder's or cone's `open` (default false).
fn open(t: &mut Fields<'_>) -> Result<bool> {
    t.take("open")
        .map(|f| f.boolean())
        .transpose()
        .map(|open| open.unwrap_or(false))
}

/// An object's object-to-world transform: `matrix` (4×4, row-major, last row [0, 0, 0, 1]), or
/// `translate`, `rotate` (axis-angle: `{ axis = [x, y, z], degrees = a }`, right-handed) and
/// `scale` (a number or a vector) applied as M = T·R·S — scale first, then rotate, then translate.
fn object_transform(t: &mut Fields<'_>) -> Result<Affine3A> {
    if let Some(f) = t.take("matrix") {
        let (at, path) = (f.at, f.path.clone());
        for other in ["translate", "rotate", "scale"] {
            if let Some(o) = t.take(other) {
                return o.fail(format!("cannot be combined with {path}"));
            }
        }
        let mut rows = [[0.0f32; 4]; 4];
        for (row, r) in rows.iter_mut().zip(f.elements(4, "4 rows")?) {
            for (slot, x) in row.iter_mut().zip(r.elements(4, "4 numbers")?) {
                *slot = x.number()?;
            }
        }
        if rows[3] != [0.0, 0.0, 0.0, 1.0] {
            return Err(t.cx.error(
                at,
                format!("{path}: last row must be [0, 0, 0, 1] (an affine transform)"),
            ));
        }
        let m = Mat4::from_cols_array_2d(&rows).transpose();
        let affine = Affine3A::from_mat4(m);
        let det = affine.matrix3.determinant();
        if det.is_nan() || det.abs() <= 1e-12 {
            return Err(t.cx.error(at, format!("{path}: not invertible")));
        }
        return Ok(affine);
    }
    let translate = t
        .take("translate")
        .map(Field::vec3)
        .transpose()?
        .unwrap_or(Vec3::ZERO);
    let rotation = match t.take("rotate") {
        Some(f) => {
            let (axis, degrees) = axis_angle(f)?;
            Quat::from_axis_angle(axis, degrees.to_radians())
        }
        None => Quat::IDENTITY,
    };
    let scale = match t.take("scale") {
        Some(f) => {
            let (at, path) = (f.at, f.path.clone());
            let s = if f.is_array() {
                f.vec3()?
            } else {
                Vec3::splat(f.number()?)
            };
            if s.min_element().abs() == 0.0 || s.x * s.y * s.z == 0.0 {
                return Err(t.cx.error(
                    at,
                    format!("{path}: components must not be zero, got {}", V(s)),
                ));
            }
            s
        }
        None => Vec3::ONE,
    };
    Ok(Affine3A::from_scale_rotation_translation(
        scale, rotation, translate,
    ))
}

/// A `rotate = { axis = vector, degrees = number }`: the unit axis and the angle in degrees.
fn axis_angle(f: Field<'_>) -> Result<(Vec3, f32)> {
    let (at, path, cx) = (f.at, f.path.clone(), f.cx);
    let mut r = f.table()?;
    r.reject_unknown(&["axis", "degrees"], "rotate")?;
    let axis = r.require("axis")?.vec3()?;
    let degrees = r.require("degrees")?.number()?;
    let Some(axis) = normalize(axis) else {
        return Err(cx.error(at, format!("{path}.axis: must not be zero")));
    };
    Ok((axis, degrees))
}

/// An object's `motion = { translate = vector, rotate = { axis, degrees } }`: where it has
/// moved at time 1 (see [`crate::shape::motion`]); `None` when it does not move.
fn object_motion(f: Field<'_>) -> Result<Option<Motion>> {
    let mut m = f.table()?;
    m.reject_unknown(&["translate", "rotate"], "motion")?;
    let translate = m
        .take("translate")
        .map(Field::vec3)
        .transpose()?
        .unwrap_or(Vec3::ZERO);
    let (axis, degrees) = match m.take("rotate") {
        Some(r) => axis_angle(r)?,
        None => (Vec3::Y, 0.0),
    };
    let radians = degrees.to_radians();
    Ok(
        (translate != Vec3::ZERO || radians != 0.0).then_some(Motion {
            translate,
            axis,
            radians,
        }),
    )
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

#[cfg(test)]
mod tests;
