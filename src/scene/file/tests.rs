//! Tests of the scene reader: a full scene, defaults, and every kind of bad input.

use super::*;
use crate::shape::{Blob, BlobComponent};
use crate::Error;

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
        aperture: 0.0,
        focus_distance: None,
        shutter: [0.0, 1.0],
    };
    assert_eq!(s.camera, camera);
    let render = RenderSettings {
        max_depth: 8,
        min_contribution: 1.0 / 256.0,
        shadows: ShadowMode::Opaque,
        ..RenderSettings::default()
    };
    assert_eq!(s.render, render);
    let light = |position, color, intensity, attenuation| Light {
        position,
        color,
        intensity,
        attenuation,
        ..Light::default()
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
    let sphere = Shape::Sphere(Sphere {
        center: Vec3::Y,
        radius: 1.0,
    });
    // The normal was given as [0, 2, 0].
    let plane = Shape::Plane(Plane {
        point: Vec3::ZERO,
        normal: Vec3::Y,
    });
    let triangle = Shape::Triangle(Triangle {
        vertices: [Vec3::ZERO, Vec3::X, Vec3::Y],
    });
    let object = Object::new;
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
    let plane = Shape::Plane(Plane {
        point: Vec3::ZERO,
        normal: Vec3::X,
    });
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
        &[
            r#"objects[0].type: unknown object type "cube" (expected "sphere", "plane", "triangle", "mesh", "box", "disk", "cylinder", "cone", "torus", "quadric", "csg" or "blob")"#,
        ],
    );
    fails_at(
        &with_object("center = [0, 0, 0]\n"),
        4,
        &["objects[0].type: required field is missing"],
    );
    // A missing field is reported where the table that lacks it starts.
    let (line, col, msg) = fail(&with_object("type = \"sphere\"\ncenter = [0, 0, 0]\n"));
    assert_eq!((line, col), (4, 1));
    assert_eq!(msg, "objects[0].radius: required field is missing");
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
    let text = with_object("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"x\"\n");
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
    let second = with(
        "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n\
         [[objects]]\ntype = \"sphere\"\ncenter = [2, 0, 0]\nradius = 0\n",
    );
    fails_at(&second, 11, &["objects[1].radius: must be > 0, got 0"]);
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
    fails_at(
        "[camera]\nposition = [0, inf, 5]\nlook_at = [0, 0, 0]\n",
        2,
        &["camera.position[1]: must be a finite number, got inf"],
    );
    let (line, col, msg) = fail(&with_object(
        "type = \"sphere\"\ncenter = [nan, 0, 0]\nradius = 1\n",
    ));
    assert_eq!((line, col), (6, 11));
    assert_eq!(
        msg,
        "objects[0].center[0]: must be a finite number, got nan"
    );
    fails_at(
        &with("[[lights]]\nposition = [-inf, 5, 5]\n"),
        5,
        &["lights[0].position[0]: must be a finite number, got -inf"],
    );
    // Finite in TOML (f64) but not in the renderer's f32, in an array and alone.
    let text = "[camera]\nposition = [0, 0, 1e39]\nlook_at = [0, 0, 0]\n";
    fails_at(text, 2, &["camera.position[2]: 1e39 is out of range"]);
    fails_at(
        &with_object("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1e39\n"),
        7,
        &["objects[0].radius: 1e39 is out of range (32-bit floats reach about ±3.4e38)"],
    );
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

/// One object of every new type, with and without its optional fields.
const NEW_KINDS: &str = r#"
[[objects]]
type = "box"
min = [-1, 0, -2]
max = [1, 0.5, 2]

[[objects]]
type = "disk"
center = [0, 1, 0]
normal = [0, 0, 3]
radius = 2

[[objects]]
type = "disk"
center = [1, 2, 3]
normal = [0, -1, 0]
radius = 2
hole_radius = 0.5

[[objects]]
type = "cylinder"
base = [0, 0, 0]
cap = [0, 2, 0]
radius = 0.5

[[objects]]
type = "cylinder"
base = [1, 0, 0]
cap = [1, 0, 1]
radius = 0.25
open = true

[[objects]]
type = "cone"
base = [0, 0, 0]
base_radius = 1
cap = [0, 1, 0]
cap_radius = 0

[[objects]]
type = "cone"
base = [0, 0, 0]
base_radius = 0.5
cap = [0, 0, -1]
cap_radius = 1
open = false

[[objects]]
type = "torus"
major_radius = 2
minor_radius = 0.5

[[objects]]
type = "quadric"
coefficients = [1, 1, -1, 0, 0, 0, 0, 0, 0, -0.25]
bounds = { min = [-2, -2, -1], max = [2, 2, 1] }

[[objects]]
type = "quadric"
coefficients = [0, 0, 0, 1, 0, 0, 0, 0, 0, 0]
[objects.bounds]
min = [-1, -1, -1]
max = [1, 1, 1]
"#;

#[test]
fn new_kinds_parse() {
    let s = parse_str(&format!("{MINIMAL}{NEW_KINDS}")).unwrap();
    let disk = |center, normal, radius, hole_radius| {
        Shape::Disk(Disk {
            center,
            normal,
            radius,
            hole_radius,
        })
    };
    let cylinder = |base, cap, radius, open| {
        Shape::Cylinder(Cylinder {
            base,
            cap,
            radius,
            open,
        })
    };
    let cone = |base, base_radius, cap, cap_radius, open| {
        Shape::Cone(Cone {
            base,
            base_radius,
            cap,
            cap_radius,
            open,
        })
    };
    let mut saddle = [0.0; 10];
    saddle[3] = 1.0;
    let shapes = [
        Shape::Box(Cuboid {
            min: Vec3::new(-1.0, 0.0, -2.0),
            max: Vec3::new(1.0, 0.5, 2.0),
        }),
        // The normal was given as [0, 0, 3]; no hole by default.
        disk(Vec3::Y, Vec3::Z, 2.0, 0.0),
        disk(Vec3::new(1.0, 2.0, 3.0), -Vec3::Y, 2.0, 0.5),
        // Closed by default.
        cylinder(Vec3::ZERO, 2.0 * Vec3::Y, 0.5, false),
        cylinder(Vec3::X, Vec3::new(1.0, 0.0, 1.0), 0.25, true),
        cone(Vec3::ZERO, 1.0, Vec3::Y, 0.0, false),
        cone(Vec3::ZERO, 0.5, -Vec3::Z, 1.0, false),
        Shape::Torus(Torus {
            major_radius: 2.0,
            minor_radius: 0.5,
        }),
        Shape::Quadric(Quadric {
            coefficients: [1.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.25],
            min: Vec3::new(-2.0, -2.0, -1.0),
            max: Vec3::new(2.0, 2.0, 1.0),
        }),
        // Bounds written as a sub-table header rather than an inline table.
        Shape::Quadric(Quadric {
            coefficients: saddle,
            min: Vec3::splat(-1.0),
            max: Vec3::ONE,
        }),
    ];
    let expected: Vec<Object> = shapes.into_iter().map(|s| Object::new(s, 0)).collect();
    assert_eq!(s.objects, expected);
    assert_eq!(s.material_names, ["default"]);
    // Solids and sheets as the format describes them.
    let solid: Vec<bool> = s.objects.iter().map(|o| o.shape.is_solid()).collect();
    assert_eq!(
        solid,
        [true, false, false, true, false, true, true, true, true, true]
    );
}

#[test]
fn transforms_apply_to_new_kinds() {
    let text = with_object(
        "type = \"torus\"\nmajor_radius = 1\nminor_radius = 0.25\nmaterial = \"m\"\n\
         translate = [1, 2, 3]\nrotate = { axis = [1, 0, 0], degrees = 90 }\nscale = [2, 1, 0.5]\n\
         [[objects]]\ntype = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\n\
         matrix = [[0, -1, 0, 4], [1, 0, 0, 5], [0, 0, 3, 6], [0, 0, 0, 1]]\n\
         [[objects]]\ntype = \"cone\"\nbase = [0, 0, 0]\nbase_radius = 1\ncap = [0, 1, 0]\n\
         cap_radius = 0.5\nscale = 3\n\
         [materials.m]\n",
    );
    let s = parse_str(&text).unwrap();
    let trs = Affine3A::from_scale_rotation_translation(
        Vec3::new(2.0, 1.0, 0.5),
        Quat::from_axis_angle(Vec3::X, 90f32.to_radians()),
        Vec3::new(1.0, 2.0, 3.0),
    );
    assert_eq!(s.objects[0].transform, trs);
    assert_eq!(s.objects[0].material, 0);
    // The torus's own parameters are untouched by its transform.
    let torus = Shape::Torus(Torus {
        major_radius: 1.0,
        minor_radius: 0.25,
    });
    assert_eq!(s.objects[0].shape, torus);
    // Row-major matrix: the columns of the linear part are x → y, y → −x, z → 3z.
    let m = s.objects[1].transform;
    assert_eq!(m.transform_point3(Vec3::ZERO), Vec3::new(4.0, 5.0, 6.0));
    assert_eq!(m.transform_vector3(Vec3::X), Vec3::Y);
    assert_eq!(m.transform_vector3(Vec3::Y), -Vec3::X);
    assert_eq!(m.transform_vector3(Vec3::Z), 3.0 * Vec3::Z);
    assert_eq!(
        s.objects[2].transform,
        Affine3A::from_scale(Vec3::splat(3.0))
    );
}

/// Bad new-type objects: (fields of the only object, from line 5; a fragment of the message;
/// line; column).
const BAD_NEW_KINDS: &[(&str, &str, usize, usize)] = &[
    // box
    (
        "type = \"box\"\nmin = [0, 0, 0]\nmax = [1, 0, 1]\n",
        "objects[0].max: must be > objects[0].min ([0, 0, 0]) on every axis, got [1, 0, 1]",
        7,
        7,
    ),
    (
        "type = \"box\"\nmax = [1, 1, -1]\nmin = [0, 0, 0]\n",
        "objects[0].max: must be > objects[0].min ([0, 0, 0]) on every axis, got [1, 1, -1]",
        6,
        7,
    ),
    (
        "type = \"box\"\nmin = [0, 0, 0]\n",
        "objects[0].max: required field is missing",
        4,
        1,
    ),
    (
        "type = \"box\"\nmin = [0, inf, 0]\nmax = [1, 1, 1]\n",
        "objects[0].min[1]: must be a finite number, got inf",
        6,
        11,
    ),
    (
        "type = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nradius = 1\n",
        "objects[0].radius: unknown field (a box has: type, material, min, max, translate, \
         rotate, scale, matrix, motion)",
        8,
        1,
    ),
    // disk
    (
        "type = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 1, 0]\nradius = 0\n",
        "objects[0].radius: must be > 0, got 0",
        8,
        10,
    ),
    (
        "type = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 1, 0]\nradius = -2\n",
        "objects[0].radius: must be > 0, got -2",
        8,
        10,
    ),
    (
        "type = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 1, 0]\nradius = 1\nhole_radius = -0.5\n",
        "objects[0].hole_radius: must be >= 0, got -0.5",
        9,
        15,
    ),
    (
        "type = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 1, 0]\nradius = 1\nhole_radius = 1\n",
        "objects[0].hole_radius: must be < radius (1), got 1",
        9,
        15,
    ),
    (
        "type = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 1, 0]\nhole_radius = 3\nradius = 2.5\n",
        "objects[0].hole_radius: must be < radius (2.5), got 3",
        8,
        15,
    ),
    (
        "type = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 0, 0]\nradius = 1\n",
        "objects[0].normal: must not be zero, got [0, 0, 0]",
        7,
        10,
    ),
    (
        "type = \"disk\"\ncenter = [0, nan, 0]\nnormal = [0, 1, 0]\nradius = 1\n",
        "objects[0].center[1]: must be a finite number, got nan",
        6,
        14,
    ),
    (
        "type = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 1, 0]\nradius = 1\nhole = 0.5\n",
        "objects[0].hole: unknown field (a disk has: type, material, center, normal, radius, \
         hole_radius, translate",
        9,
        1,
    ),
    // cylinder
    (
        "type = \"cylinder\"\nbase = [0, 0, 0]\ncap = [0, 1, 0]\nradius = 0\n",
        "objects[0].radius: must be > 0, got 0",
        8,
        10,
    ),
    (
        "type = \"cylinder\"\nbase = [0, 0, 0]\ncap = [0, 1, 0]\nradius = -1\n",
        "objects[0].radius: must be > 0, got -1",
        8,
        10,
    ),
    (
        "type = \"cylinder\"\nbase = [0, 1, 0]\ncap = [0, 1, 0]\nradius = 1\n",
        "objects[0].cap: equals objects[0].base ([0, 1, 0])",
        7,
        7,
    ),
    (
        "type = \"cylinder\"\nbase = [0, 0, 0]\ncap = [0, 1e-30, 0]\nradius = 1\n",
        "objects[0].cap: too close to or too far from objects[0].base to give an axis direction",
        7,
        7,
    ),
    (
        "type = \"cylinder\"\nbase = [0, 0, 0]\ncap = [0, 1, 0]\nradius = 1\nopen = \"yes\"\n",
        "objects[0].open: expected a boolean (true or false), got a string",
        9,
        8,
    ),
    (
        "type = \"cylinder\"\nbase = [0, 0, 0]\ncap = [0, 1, 0]\nradius = 1\nopen = 1\n",
        "objects[0].open: expected a boolean (true or false), got an integer",
        9,
        8,
    ),
    (
        "type = \"cylinder\"\nbase = [0, 0, 0]\ncap = [0, 1, 0]\nradius = 1\nbase_radius = 1\n",
        "objects[0].base_radius: unknown field (a cylinder has: type, material, base, cap, \
         radius, open, translate",
        9,
        1,
    ),
    // cone
    (
        "type = \"cone\"\nbase = [0, 0, 0]\nbase_radius = 1\ncap = [0, 0, 0]\ncap_radius = 0\n",
        "objects[0].cap: equals objects[0].base ([0, 0, 0])",
        8,
        7,
    ),
    (
        "type = \"cone\"\nbase = [0, 0, 0]\nbase_radius = -1\ncap = [0, 1, 0]\ncap_radius = 0\n",
        "objects[0].base_radius: must be >= 0, got -1",
        7,
        15,
    ),
    (
        "type = \"cone\"\nbase = [0, 0, 0]\nbase_radius = 1\ncap = [0, 1, 0]\ncap_radius = -0.5\n",
        "objects[0].cap_radius: must be >= 0, got -0.5",
        9,
        14,
    ),
    (
        "type = \"cone\"\nbase = [0, 0, 0]\nbase_radius = 0\ncap = [0, 1, 0]\ncap_radius = 0.0\n",
        "objects[0].cap_radius: base_radius and cap_radius must not both be 0",
        9,
        14,
    ),
    (
        "type = \"cone\"\nbase = [0, 0, 0]\nbase_radius = 1\ncap = [0, 1, 0]\ncap_radius = inf\n",
        "objects[0].cap_radius: must be a finite number, got inf",
        9,
        14,
    ),
    (
        "type = \"cone\"\nbase = [0, 0, 0]\nbase_radius = 1\ncap = [0, 1, 0]\ncap_radius = 0\n\
         open = \"no\"\n",
        "objects[0].open: expected a boolean (true or false), got a string",
        10,
        8,
    ),
    (
        "type = \"cone\"\nbase = [0, 0, 0]\nradius = 1\ncap = [0, 1, 0]\ncap_radius = 0\n",
        "objects[0].radius: unknown field (a cone has: type, material, base, base_radius, cap, \
         cap_radius, open, translate",
        7,
        1,
    ),
    // torus
    (
        "type = \"torus\"\nmajor_radius = 2\nminor_radius = 0\n",
        "objects[0].minor_radius: must be > 0, got 0",
        7,
        16,
    ),
    (
        "type = \"torus\"\nmajor_radius = 2\nminor_radius = -0.5\n",
        "objects[0].minor_radius: must be > 0, got -0.5",
        7,
        16,
    ),
    (
        "type = \"torus\"\nmajor_radius = 2\nminor_radius = 2\n",
        "objects[0].minor_radius: must be < major_radius (2), got 2",
        7,
        16,
    ),
    (
        "type = \"torus\"\nminor_radius = 3\nmajor_radius = 1.5\n",
        "objects[0].minor_radius: must be < major_radius (1.5), got 3",
        6,
        16,
    ),
    (
        "type = \"torus\"\nmajor_radius = 0\nminor_radius = 0.5\n",
        "objects[0].major_radius: must be > 0, got 0",
        6,
        16,
    ),
    (
        "type = \"torus\"\nmajor_radius = nan\nminor_radius = 0.5\n",
        "objects[0].major_radius: must be a finite number, got nan",
        6,
        16,
    ),
    (
        "type = \"torus\"\nmajor_radius = 2\n",
        "objects[0].minor_radius: required field is missing",
        4,
        1,
    ),
    (
        "type = \"torus\"\ncenter = [0, 0, 0]\nmajor_radius = 2\nminor_radius = 0.5\n",
        "objects[0].center: unknown field (a torus has: type, material, major_radius, \
         minor_radius, translate",
        6,
        1,
    ),
    // quadric
    (
        "type = \"quadric\"\ncoefficients = [1, 1, 1, 0, 0, 0, 0, 0, 0, -1]\n",
        "objects[0].bounds: required field is missing (a quadric is clipped to bounds = ",
        4,
        1,
    ),
    (
        "type = \"quadric\"\ncoefficients = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0.0]\n\
         bounds = { min = [-1, -1, -1], max = [1, 1, 1] }\n",
        "objects[0].coefficients: must not all be zero",
        6,
        16,
    ),
    (
        "type = \"quadric\"\ncoefficients = [0, 0, 0, 0, 0, 0, 0, 0, 0, 1]\n\
         bounds = { min = [-1, -1, -1], max = [1, 1, 1] }\n",
        "objects[0].coefficients: A to I must not all be zero",
        6,
        16,
    ),
    (
        "type = \"quadric\"\ncoefficients = [1, 1, 1, 0, 0, 0, 0, 0, -1]\n\
         bounds = { min = [-1, -1, -1], max = [1, 1, 1] }\n",
        "objects[0].coefficients: expected an array of 10 numbers (A to J), got 9 elements",
        6,
        16,
    ),
    (
        "type = \"quadric\"\ncoefficients = [1, 1, 1, 0, 0, 0, 0, 0, 0, -1, 0]\n\
         bounds = { min = [-1, -1, -1], max = [1, 1, 1] }\n",
        "objects[0].coefficients: expected an array of 10 numbers (A to J), got 11 elements",
        6,
        16,
    ),
    (
        "type = \"quadric\"\ncoefficients = 1\nbounds = { min = [-1, -1, -1], max = [1, 1, 1] }\n",
        "objects[0].coefficients: expected an array of 10 numbers (A to J), got an integer",
        6,
        16,
    ),
    (
        "type = \"quadric\"\ncoefficients = [1, 1, 1, nan, 0, 0, 0, 0, 0, -1]\n\
         bounds = { min = [-1, -1, -1], max = [1, 1, 1] }\n",
        "objects[0].coefficients[3]: must be a finite number, got nan",
        6,
        26,
    ),
    (
        "type = \"quadric\"\ncoefficients = [1, 1, 1, 0, 0, 0, 0, 0, 0, -1]\n\
         bounds = { min = [-1, -1, -1], max = [1, -1, 1] }\n",
        "objects[0].bounds.max: must be > objects[0].bounds.min ([-1, -1, -1]) on every axis, \
         got [1, -1, 1]",
        7,
        38,
    ),
    (
        "type = \"quadric\"\ncoefficients = [1, 1, 1, 0, 0, 0, 0, 0, 0, -1]\n\
         bounds = { min = [-1, -1, -1] }\n",
        "objects[0].bounds.max: required field is missing",
        7,
        10,
    ),
    (
        "type = \"quadric\"\ncoefficients = [1, 1, 1, 0, 0, 0, 0, 0, 0, -1]\n\
         bounds = { min = [-1, -1, -1], max = [1, 1, 1], mid = [0, 0, 0] }\n",
        "objects[0].bounds.mid: unknown field (bounds has: min, max)",
        7,
        49,
    ),
    (
        "type = \"quadric\"\ncoefficients = [1, 1, 1, 0, 0, 0, 0, 0, 0, -1]\nbounds = [1, 2]\n",
        "objects[0].bounds: expected a table, got an array",
        7,
        10,
    ),
    (
        "type = \"quadric\"\ncoefficients = [1, 1, 1, 0, 0, 0, 0, 0, 0, -1]\n\
         min = [-1, -1, -1]\nmax = [1, 1, 1]\n",
        "objects[0].min: unknown field (a quadric has: type, material, coefficients, bounds, \
         translate",
        7,
        1,
    ),
    // Transforms are checked for every type.
    (
        "type = \"cylinder\"\nbase = [0, 0, 0]\ncap = [0, 1, 0]\nradius = 1\n\
         matrix = [[1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n",
        "objects[0].matrix: not invertible",
        9,
        10,
    ),
    (
        "type = \"cone\"\nbase = [0, 0, 0]\nbase_radius = 1\ncap = [0, 1, 0]\ncap_radius = 0\n\
         matrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]\n",
        "objects[0].matrix: last row must be [0, 0, 0, 1]",
        10,
        10,
    ),
    (
        "type = \"quadric\"\ncoefficients = [1, 1, 1, 0, 0, 0, 0, 0, 0, -1]\n\
         bounds = { min = [-1, -1, -1], max = [1, 1, 1] }\nscale = [1, 0, 1]\n",
        "objects[0].scale: components must not be zero, got [1, 0, 1]",
        8,
        9,
    ),
    (
        "type = \"torus\"\nmajor_radius = 2\nminor_radius = 0.5\nscale = 0\n",
        "objects[0].scale: components must not be zero, got [0, 0, 0]",
        8,
        9,
    ),
    (
        "type = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 1, 0]\nradius = 1\n\
         matrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\ntranslate = [1, 0, 0]\n",
        "objects[0].translate: cannot be combined with objects[0].matrix",
        10,
        13,
    ),
    (
        "type = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nrotate = { axis = [0, 0, 0], degrees = 30 }\n",
        "objects[0].rotate.axis: must not be zero",
        8,
        10,
    ),
];

#[test]
fn bad_new_kinds() {
    for &(fields, expected, line, col) in BAD_NEW_KINDS {
        let (l, c, msg) = fail(&with_object(fields));
        assert!(msg.contains(expected), "{msg:?} lacks {expected:?}");
        assert_eq!((l, c), (line, col), "wrong position for {msg:?}");
    }
}

/// A difference of a box and a union, the union holding a cylinder and an intersection, in
/// `[[objects.children]]` headers; then a union with inline children, one of them a blob.
const NESTED_CSG: &str = r#"
[materials.blue]
[materials.green]
[materials.red]

[[objects]]
type = "csg"
operation = "difference"
material = "blue"
rotate = { axis = [0, 1, 0], degrees = 35 }

[[objects.children]]
type = "box"
min = [-1, -1, -1]
max = [1, 1, 1]

[[objects.children]]
type = "csg"
operation = "union"
translate = [0, 0.5, 0]

[[objects.children.children]]
type = "cylinder"
base = [-2, 0, 0]
cap = [2, 0, 0]
radius = 0.5

[[objects.children.children]]
type = "csg"
operation = "intersection"
material = "green"
scale = 2

[[objects.children.children.children]]
type = "sphere"
center = [0, 0, 0]
radius = 0.3
material = "red"

[[objects.children.children.children]]
type = "plane"
point = [0, 0, 0]
normal = [0, 3, 0]

[[objects]]
type = "csg"
operation = "union"
children = [
  { type = "blob", threshold = 0.5, components = [{ center = [0, 0, 0], radius = 1, strength = 1 }] },
  { type = "quadric", coefficients = [1, 1, 1, 0, 0, 0, 0, 0, 0, -1], bounds = { min = [-1, -1, -1], max = [1, 1, 1] }, material = "red", matrix = [[1, 0, 0, 4], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]] },
]
"#;

#[test]
fn nested_csg() {
    let s = parse_str(&format!("{MINIMAL}{NESTED_CSG}")).unwrap();
    // The blob takes the default material, which is appended after the file's.
    assert_eq!(s.material_names, ["blue", "green", "red", "default"]);
    let (blue, green, red, default) = (0, 1, 2, 3);
    let at = |shape, transform, material| Object {
        shape,
        transform,
        material,
        motion: None,
    };
    let csg = |operation, children| {
        Shape::Csg(Csg {
            operation,
            children,
        })
    };
    let id = Affine3A::IDENTITY;
    let intersection = csg(
        Operation::Intersection,
        vec![
            at(
                Shape::Sphere(Sphere {
                    center: Vec3::ZERO,
                    radius: 0.3,
                }),
                id,
                red,
            ),
            // Inherits green from its csg; the normal is normalised as for any plane.
            at(
                Shape::Plane(Plane {
                    point: Vec3::ZERO,
                    normal: Vec3::Y,
                }),
                id,
                green,
            ),
        ],
    );
    let union = csg(
        Operation::Union,
        vec![
            at(
                Shape::Cylinder(Cylinder {
                    base: -2.0 * Vec3::X,
                    cap: 2.0 * Vec3::X,
                    radius: 0.5,
                    open: false,
                }),
                id,
                blue,
            ),
            at(intersection, Affine3A::from_scale(Vec3::splat(2.0)), green),
        ],
    );
    let difference = csg(
        Operation::Difference,
        vec![
            at(
                Shape::Box(Cuboid {
                    min: Vec3::splat(-1.0),
                    max: Vec3::ONE,
                }),
                id,
                blue,
            ),
            // No material of its own: blue from the top.
            at(
                union,
                Affine3A::from_translation(Vec3::new(0.0, 0.5, 0.0)),
                blue,
            ),
        ],
    );
    let rotation = Affine3A::from_quat(Quat::from_axis_angle(Vec3::Y, 35f32.to_radians()));
    assert_eq!(s.objects[0], at(difference, rotation, blue));

    let Shape::Csg(second) = &s.objects[1].shape else {
        panic!("objects[1] is not a csg: {:?}", s.objects[1].shape);
    };
    let kinds: Vec<&str> = second
        .children
        .iter()
        .map(|c| c.shape.kind().name())
        .collect();
    assert_eq!(kinds, ["blob", "quadric"]);
    let materials: Vec<u32> = second.children.iter().map(|c| c.material).collect();
    assert_eq!(materials, [default, red]);
    assert_eq!(
        second.children[1].transform,
        Affine3A::from_translation(4.0 * Vec3::X)
    );
    // Without a material of its own, a csg reports its first child's.
    assert_eq!(s.objects[1].material, default);

    // The flattened leaves compose the transforms down the tree, in child order.
    let Shape::Csg(first) = &s.objects[0].shape else {
        unreachable!()
    };
    let leaves = first.flatten();
    let kinds: Vec<&str> = leaves
        .iter()
        .map(|l| l.object.shape.kind().name())
        .collect();
    assert_eq!(kinds, ["box", "cylinder", "sphere", "plane"]);
    let sphere_leaf = Affine3A::from_translation(Vec3::new(0.0, 0.5, 0.0))
        * Affine3A::from_scale(Vec3::splat(2.0));
    assert_eq!(leaves[2].object.transform, sphere_leaf);
    // A bounded quadric flattens to two leaves.
    assert_eq!(second.flatten().len(), 3);
    // Both are bounded: the difference by its box, the union by its children's boxes.
    assert!(s.object_bounds(0).is_some() && s.object_bounds(1).is_some());
}

#[test]
fn csg_materials() {
    let child = "{ type = \"sphere\", center = [0, 0, 0], radius = 1, material = \"red\" }";
    // Every child has a material: the default is not needed, even with none on the csg.
    let text = with(&format!(
        "[materials.red]\n[[objects]]\ntype = \"csg\"\noperation = \"union\"\n\
         children = [{child}, {child}]\n"
    ));
    let s = parse_str(&text).unwrap();
    assert_eq!(s.material_names, ["red"]);
    assert_eq!(s.objects[0].material, 0);
    // A child without one takes the default when no csg above it names one.
    let text = with_object(
        "type = \"csg\"\noperation = \"intersection\"\n\
         children = [{ type = \"box\", min = [0, 0, 0], max = [1, 1, 1] }]\n",
    );
    let s = parse_str(&text).unwrap();
    assert_eq!(s.material_names, ["default"]);
    // A csg naming "default" explicitly gets it, whatever its children name.
    let text = with(&format!(
        "[materials.red]\n[[objects]]\ntype = \"csg\"\noperation = \"union\"\n\
         material = \"default\"\nchildren = [{child}]\n"
    ));
    let s = parse_str(&text).unwrap();
    assert_eq!(s.material_names, ["red", "default"]);
    assert_eq!(s.objects[0].material, 1);
}

#[test]
fn blob() {
    let text = with_object(
        "type = \"blob\"\nthreshold = 0.5\ntranslate = [0, 1, 0]\n\
         components = [{ center = [2, 0.8, -1.6], radius = 1.2, strength = 1.0 }, \
         { center = [3, 1, -1.9], radius = 1.1, strength = -0.5 }]\n",
    );
    let s = parse_str(&text).unwrap();
    let blob = Shape::Blob(Blob {
        threshold: 0.5,
        components: vec![
            BlobComponent {
                center: Vec3::new(2.0, 0.8, -1.6),
                radius: 1.2,
                strength: 1.0,
            },
            BlobComponent {
                center: Vec3::new(3.0, 1.0, -1.9),
                radius: 1.1,
                strength: -0.5,
            },
        ],
    });
    let expected = Object {
        shape: blob,
        transform: Affine3A::from_translation(Vec3::Y),
        material: 0,
        motion: None,
    };
    assert_eq!(s.objects, [expected]);
    assert!(s.objects[0].shape.is_solid());
    // Bounded by the positive component's sphere.
    let (lo, hi) = s.object_bounds(0).unwrap();
    assert!((lo - Vec3::new(0.8, 0.6, -2.8)).abs().max_element() < 1e-6);
    assert!((hi - Vec3::new(3.2, 3.0, -0.4)).abs().max_element() < 1e-6);
    // Components as `[[objects.components]]` headers.
    let text = with_object(
        "type = \"blob\"\nthreshold = 0.5\ntranslate = [0, 1, 0]\n\
         [[objects.components]]\ncenter = [2, 0.8, -1.6]\nradius = 1.2\nstrength = 1.0\n\
         [[objects.components]]\ncenter = [3, 1, -1.9]\nradius = 1.1\nstrength = -0.5\n",
    );
    assert_eq!(parse_str(&text).unwrap().objects, s.objects);
}

/// `n` levels of csgs, each a union of a sphere and the next level, the last of two spheres.
fn nested_unions(n: usize) -> String {
    let sphere = "{ type = \"sphere\", center = [0, 0, 0], radius = 1 }";
    let mut inner = format!("{sphere}, {sphere}");
    for _ in 1..n {
        inner =
            format!("{sphere}, {{ type = \"csg\", operation = \"union\", children = [{inner}] }}");
    }
    format!("type = \"csg\"\noperation = \"union\"\nchildren = [{inner}]\n")
}

/// A csg of `n` copies of `child` (one line).
fn csg_of(operation: &str, child: &str, n: usize) -> String {
    let children = vec![child; n].join(", ");
    format!("type = \"csg\"\noperation = \"{operation}\"\nchildren = [{children}]\n")
}

const SPHERE: &str = "{ type = \"sphere\", center = [0, 0, 0], radius = 1 }";
const PLANE: &str = "{ type = \"plane\", point = [0, 0, 0], normal = [0, 1, 0] }";

#[test]
fn csg_limits() {
    // 32 primitives and 14 set operations at one primitive are the most.
    assert!(parse_str(&with_object(&csg_of("union", SPHERE, 32))).is_ok());
    assert!(parse_str(&with_object(&nested_unions(14))).is_ok());
    let quadric = "{ type = \"quadric\", coefficients = [1, 1, 1, 0, 0, 0, 0, 0, 0, -1], \
                   bounds = { min = [-1, -1, -1], max = [1, 1, 1] } }";
    let cases = [
        (
            csg_of("union", SPHERE, 33),
            "objects[0]: csg has 33 primitives after flattening (a bounded quadric counts 2); \
             at most 32",
        ),
        (
            csg_of("intersection", quadric, 17),
            "objects[0]: csg has 34 primitives after flattening",
        ),
        (
            nested_unions(15),
            "objects[0]: csg closes 15 set operations at one primitive",
        ),
        (
            format!("type = \"csg\"\noperation = \"union\"\nchildren = [{SPHERE}, {PLANE}]\n"),
            "objects[0]: csg is unbounded (",
        ),
        (
            format!("type = \"csg\"\noperation = \"difference\"\nchildren = [{PLANE}, {SPHERE}]\n"),
            "bound it by intersecting with a solid",
        ),
        (
            csg_of("intersection", PLANE, 2),
            "objects[0]: csg is unbounded",
        ),
        // Unbounded through a nested csg.
        (
            format!(
                "type = \"csg\"\noperation = \"union\"\nchildren = [{SPHERE}, \
                 {{ type = \"csg\", operation = \"union\", children = [{PLANE}] }}]\n"
            ),
            "objects[0]: csg is unbounded",
        ),
    ];
    for (fields, expected) in cases {
        // At the object's [[objects]] header.
        let (l, c, msg) = fail(&with_object(&fields));
        assert!(msg.contains(expected), "{msg:?} lacks {expected:?}");
        assert_eq!((l, c), (4, 1), "wrong position for {msg:?}");
    }
    // Bounded half-spaces and differences of a plane are fine.
    let ok = [
        format!("type = \"csg\"\noperation = \"intersection\"\nchildren = [{SPHERE}, {PLANE}]\n"),
        format!("type = \"csg\"\noperation = \"difference\"\nchildren = [{SPHERE}, {PLANE}]\n"),
    ];
    for fields in ok {
        assert!(parse_str(&with_object(&fields)).is_ok(), "{fields}");
    }
}

/// Bad csgs and blobs: (fields of the only object, from line 5; a fragment of the message;
/// line; column).
const BAD_CSG_AND_BLOB: &[(&str, &str, usize, usize)] = &[
    // csg
    (
        "type = \"csg\"\noperation = \"xor\"\nchildren = [{ type = \"sphere\", center = [0, 0, 0], radius = 1 }]\n",
        r#"objects[0].operation: unknown csg operation "xor" (expected "union", "intersection" or "difference")"#,
        6,
        13,
    ),
    (
        "type = \"csg\"\nchildren = [{ type = \"sphere\", center = [0, 0, 0], radius = 1 }]\n",
        "objects[0].operation: required field is missing",
        4,
        1,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\n",
        "objects[0].children: required field is missing",
        4,
        1,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\nchildren = []\n",
        "objects[0].children: must hold at least one child object",
        7,
        12,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\nchildren = 1\n",
        "objects[0].children: expected an array of tables, got an integer",
        7,
        12,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\nchildren = { type = \"sphere\" }\n",
        "objects[0].children: expected an array of tables, got a table",
        7,
        12,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\nchildren = [1]\n",
        "objects[0].children[0]: expected a table, got an integer",
        7,
        13,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\nchildren = [{ type = \"mesh\", path = \"a.obj\" }]\n",
        "objects[0].children[0]: closed meshes are not supported as csg children",
        7,
        13,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\n\
         children = [{ type = \"sphere\", center = [0, 0, 0], radius = 1 }, \
         { type = \"triangle\", vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]] }]\n",
        "objects[0].children[1]: a triangle is a thin sheet, not a solid; csg children must be \
         solids",
        7,
        66,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\n\
         children = [{ type = \"disk\", center = [0, 0, 0], normal = [0, 1, 0], radius = 1 }]\n",
        "objects[0].children[0]: a disk is a thin sheet, not a solid",
        7,
        13,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\n\
         children = [{ type = \"cylinder\", base = [0, 0, 0], cap = [0, 1, 0], radius = 1, open = true }]\n",
        "objects[0].children[0]: an open cylinder is a thin sheet, not a solid; csg children \
         must be solids",
        7,
        13,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\n\
         children = [{ type = \"cone\", base = [0, 0, 0], base_radius = 1, cap = [0, 1, 0], cap_radius = 0, open = true }]\n",
        "objects[0].children[0]: an open cone is a thin sheet",
        7,
        13,
    ),
    // The path names the child at any depth.
    (
        "type = \"csg\"\noperation = \"union\"\n[[objects.children]]\ntype = \"csg\"\n\
         operation = \"intersection\"\n\
         children = [{ type = \"box\", min = [0, 0, 0], max = [1, 1, 1] }, \
         { type = \"disk\", center = [0, 0, 0], normal = [0, 1, 0], radius = 1 }]\n",
        "objects[0].children[0].children[1]: a disk is a thin sheet",
        10,
        65,
    ),
    // Children are checked as objects are.
    (
        "type = \"csg\"\noperation = \"union\"\n\
         children = [{ type = \"sphere\", center = [0, 0, 0], radius = -1 }]\n",
        "objects[0].children[0].radius: must be > 0, got -1",
        7,
        61,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\n\
         children = [{ type = \"sphere\", center = [0, 0, 0], radius = 1, size = 2 }]\n",
        "objects[0].children[0].size: unknown field (a sphere has: type, material, center, \
         radius, translate",
        7,
        64,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\n\
         children = [{ type = \"sphere\", center = [0, 0, 0], radius = 1, scale = 0 }]\n",
        "objects[0].children[0].scale: components must not be zero, got [0, 0, 0]",
        7,
        72,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\n\
         children = [{ type = \"sphere\", center = [0, 0, 0], radius = 1, material = \"x\" }]\n",
        r#"objects[0].children[0].material: unknown material "x" (no materials are defined)"#,
        7,
        75,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\nmaterial = \"y\"\n\
         children = [{ type = \"sphere\", center = [0, 0, 0], radius = 1 }]\n",
        r#"objects[0].material: unknown material "y""#,
        7,
        12,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\n\
         children = [{ type = \"cube\" }]\n",
        r#"objects[0].children[0].type: unknown object type "cube""#,
        7,
        22,
    ),
    (
        "type = \"csg\"\noperation = \"union\"\nthreshold = 1\n\
         children = [{ type = \"sphere\", center = [0, 0, 0], radius = 1 }]\n",
        "objects[0].threshold: unknown field (a csg has: type, material, operation, children, \
         translate",
        7,
        1,
    ),
    // blob
    (
        "type = \"blob\"\nthreshold = 0\ncomponents = [{ center = [0, 0, 0], radius = 1, strength = 1 }]\n",
        "objects[0].threshold: must be > 0, got 0",
        6,
        13,
    ),
    (
        "type = \"blob\"\ncomponents = [{ center = [0, 0, 0], radius = 1, strength = 1 }]\n",
        "objects[0].threshold: required field is missing",
        4,
        1,
    ),
    (
        "type = \"blob\"\nthreshold = 0.5\ncomponents = []\n",
        "objects[0].components: must hold at least one component",
        7,
        14,
    ),
    (
        "type = \"blob\"\nthreshold = 0.5\ncomponents = [[0, 0, 0]]\n",
        "objects[0].components[0]: expected a table, got an array",
        7,
        15,
    ),
    (
        "type = \"blob\"\nthreshold = 0.5\n\
         components = [{ center = [0, 0, 0], radius = 1, strength = 1, falloff = 2 }]\n",
        "objects[0].components[0].falloff: unknown field (a blob component has: center, radius, \
         strength)",
        7,
        63,
    ),
    (
        "type = \"blob\"\nthreshold = 0.5\ncomponents = [{ center = [0, 0, 0], radius = 0, strength = 1 }]\n",
        "objects[0].components[0].radius: must be > 0, got 0",
        7,
        46,
    ),
    (
        "type = \"blob\"\nthreshold = 0.5\ncomponents = [{ center = [0, 0, 0], radius = 1, strength = 0 }]\n",
        "objects[0].components[0].strength: must not be 0",
        7,
        60,
    ),
    (
        "type = \"blob\"\nthreshold = 0.5\ncomponents = [{ center = [0, 0, 0], radius = 1, strength = nan }]\n",
        "objects[0].components[0].strength: must be a finite number, got nan",
        7,
        60,
    ),
    (
        "type = \"blob\"\nthreshold = 0.5\ncomponents = [{ radius = 1, strength = 1 }]\n",
        "objects[0].components[0].center: required field is missing",
        7,
        15,
    ),
    (
        "type = \"blob\"\nthreshold = 0.5\n\
         components = [{ center = [0, 0, 0], radius = 1, strength = -1 }, \
         { center = [1, 0, 0], radius = 1, strength = -0.5 }]\n",
        "objects[0].components: at least one component must have a positive strength",
        7,
        14,
    ),
];

#[test]
fn bad_csg_and_blob() {
    for &(fields, expected, line, col) in BAD_CSG_AND_BLOB {
        let (l, c, msg) = fail(&with_object(fields));
        assert!(msg.contains(expected), "{msg:?} lacks {expected:?}");
        assert_eq!((l, c), (line, col), "wrong position for {msg:?}");
    }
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
        &with("height = -24\n"),
        4,
        &["camera.height: must be >= 1, got -24"],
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
        &with("[materials.\"my mat\"]\nchecker = { colors = [[1, 1, 1], [0, 0, 0]], size = 0 }\n"),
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
    let doc = include_str!("../../../docs/scene-format.md");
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

/// The object examples in docs/scene-format.md parse, one object of each newer type.
#[test]
fn documented_object_examples_parse() {
    let doc = include_str!("../../../docs/scene-format.md");
    let example = doc
        .split("### Object examples")
        .nth(1)
        .and_then(|rest| rest.split("```toml\n").nth(1))
        .and_then(|rest| rest.split("```").next())
        .expect("docs/scene-format.md has object examples");
    let s = parse_str(&format!("{MINIMAL}{example}")).unwrap();
    let kinds: Vec<&str> = s.objects.iter().map(|o| o.shape.kind().name()).collect();
    assert_eq!(
        kinds,
        ["box", "disk", "cylinder", "cone", "torus", "quadric"]
    );
    let solid: Vec<bool> = s.objects.iter().map(|o| o.shape.is_solid()).collect();
    assert_eq!(solid, [true, false, true, false, true, true]);
}

/// The CSG and blob examples in docs/scene-format.md parse as they describe themselves.
#[test]
fn documented_csg_examples_parse() {
    let doc = include_str!("../../../docs/scene-format.md");
    let example = doc
        .split("### CSG and blob examples")
        .nth(1)
        .and_then(|rest| rest.split("```toml\n").nth(1))
        .and_then(|rest| rest.split("```").next())
        .expect("docs/scene-format.md has csg and blob examples");
    let s = parse_str(&format!("{MINIMAL}{example}")).unwrap();
    let kinds: Vec<&str> = s.objects.iter().map(|o| o.shape.kind().name()).collect();
    assert_eq!(kinds, ["csg", "csg", "blob"]);
    assert_eq!(s.material_names, ["blue", "red", "default"]);
    let Shape::Csg(cube) = &s.objects[0].shape else {
        unreachable!()
    };
    let materials: Vec<u32> = cube.leaves().iter().map(|l| l.material).collect();
    assert_eq!(materials, [0, 0, 1]);
    let Shape::Csg(half) = &s.objects[1].shape else {
        unreachable!()
    };
    assert_eq!(half.operation, Operation::Intersection);
    assert_eq!(half.children.len(), 2);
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

/// Bad lights, roughness and fog: (text from line 4, after `MINIMAL`; a fragment of the
/// message; line; column).
const BAD_LIGHTS_ROUGHNESS_FOG: &[(&str, &str, usize, usize)] = &[
    (
        "[[lights]]\nposition = [0, 5, 0]\nshape = \"tube\"\n",
        r#"lights[0].shape: unknown light shape "tube" (expected "point", "rectangle", "disk" or "sphere")"#,
        6,
        9,
    ),
    (
        "[[lights]]\nposition = [0, 5, 0]\nshape = \"rectangle\"\nedge1 = [1, 0, 0]\nedge2 = [-2, 0, 0]\n",
        "lights[0].edge2: parallel to lights[0].edge1 ([1, 0, 0]); the edges must span a rectangle",
        8,
        9,
    ),
    (
        "[[lights]]\nposition = [0, 5, 0]\nshape = \"rectangle\"\nedge1 = [0, 0, 0]\nedge2 = [0, 0, 1]\n",
        "lights[0].edge1: must not be zero, got [0, 0, 0]",
        7,
        9,
    ),
    (
        "[[lights]]\nposition = [0, 5, 0]\nshape = \"rectangle\"\nedge1 = [1, 0, 0]\n",
        "lights[0].edge2: required field is missing",
        4,
        1,
    ),
    (
        "[[lights]]\nposition = [0, 5, 0]\nshape = \"disk\"\nnormal = [0, -1, 0]\nradius = 0\n",
        "lights[0].radius: must be > 0, got 0",
        8,
        10,
    ),
    (
        "[[lights]]\nposition = [0, 5, 0]\nshape = \"disk\"\nnormal = [0, 0, 0]\nradius = 1\n",
        "lights[0].normal: must not be zero, got [0, 0, 0]",
        7,
        10,
    ),
    (
        "[[lights]]\nposition = [0, 5, 0]\nshape = \"sphere\"\nradius = -1\n",
        "lights[0].radius: must be > 0, got -1",
        7,
        10,
    ),
    (
        "[[lights]]\nposition = [0, 5, 0]\nshape = \"sphere\"\nradius = 1\nsamples = 0\n",
        "lights[0].samples: must be >= 1, got 0",
        8,
        11,
    ),
    (
        "[[lights]]\nposition = [0, 5, 0]\nshape = \"sphere\"\nradius = 1\nsamples = 257\n",
        "lights[0].samples: must be <= 256, got 257",
        8,
        11,
    ),
    (
        "[[lights]]\nposition = [0, 5, 0]\nshape = \"sphere\"\nradius = 1\nsamples = 2.5\n",
        "lights[0].samples: must be an integer, got 2.5",
        8,
        11,
    ),
    (
        "[[lights]]\nposition = [0, 5, 0]\nsamples = 4\n",
        "lights[0].samples: unknown field (a point light has: position, color, intensity, \
         attenuation, shape)",
        6,
        1,
    ),
    (
        "[[lights]]\nposition = [0, 5, 0]\nshape = \"disk\"\nnormal = [0, 1, 0]\nradius = 1\nedge1 = [1, 0, 0]\n",
        "lights[0].edge1: unknown field (a disk light has: position, color, intensity, \
         attenuation, shape, normal, radius, samples)",
        9,
        1,
    ),
    (
        "[[lights]]\nposition = [0, 5, 0]\nshape = \"sphere\"\nnormal = [0, 1, 0]\nradius = 1\n",
        "lights[0].normal: unknown field (a sphere light has: position, color, intensity, \
         attenuation, shape, radius, samples)",
        7,
        1,
    ),
    (
        "[[lights]]\nposition = [0, 5, 0]\nshape = \"rectangle\"\nedge1 = [1, 0, 0]\nedge2 = [0, 0, 1]\nradius = 1\n",
        "lights[0].radius: unknown field (a rectangle light has: position, color, intensity, \
         attenuation, shape, edge1, edge2, samples)",
        9,
        1,
    ),
    (
        "[materials.m]\nreflection_roughness = 1.5\n",
        "materials.m.reflection_roughness: must be in [0, 1], got 1.5",
        5,
        24,
    ),
    (
        "[materials.m]\ntransmission_roughness = -0.1\n",
        "materials.m.transmission_roughness: must be in [0, 1], got -0.1",
        5,
        26,
    ),
    (
        "[fog]\ncolor = [1, 1, 1]\ndistance = 0\n",
        "fog.distance: must be > 0, got 0",
        6,
        12,
    ),
    (
        "[fog]\ncolor = [1, 1, 1]\ndistance = 5\nheight_falloff = -1\n",
        "fog.height_falloff: must be >= 0, got -1",
        7,
        18,
    ),
    (
        "[fog]\ncolor = [1, 1, 1]\n",
        "fog.distance: required field is missing",
        4,
        2,
    ),
    (
        "[fog]\ncolor = [1, 1, 1]\ndistance = 5\ndensity = 2\n",
        "fog.density: unknown field (fog has: color, distance, height_falloff)",
        7,
        1,
    ),
];

#[test]
fn bad_lights_roughness_and_fog() {
    for &(extra, expected, line, col) in BAD_LIGHTS_ROUGHNESS_FOG {
        let (l, c, msg) = fail(&with(extra));
        assert!(msg.contains(expected), "{msg:?} lacks {expected:?}");
        assert_eq!((l, c), (line, col), "wrong position for {msg:?}");
    }
}

#[test]
fn area_lights_roughness_and_fog() {
    let s = parse_str(&with(
        "[[lights]]\nposition = [0, 5, 0]\nshape = \"rectangle\"\nedge1 = [2, 0, 0]\n\
         edge2 = [0, 0, 1]\n\
         [[lights]]\nposition = [1, 5, 0]\nshape = \"disk\"\nnormal = [0, -3, 0]\nradius = 0.5\n\
         samples = 9\n\
         [[lights]]\nposition = [2, 5, 0]\nshape = \"sphere\"\nradius = 0.25\nsamples = 1\n\
         [[lights]]\nposition = [3, 5, 0]\nshape = \"point\"\n\
         [materials.m]\nreflection_roughness = 0.2\ntransmission_roughness = 1\n\
         [fog]\ncolor = [0.5, 0.6, 0.7]\ndistance = 20\nheight_falloff = 0.5\n",
    ))
    .unwrap();
    let shapes: Vec<_> = s.lights.iter().map(|l| (l.shape, l.samples)).collect();
    assert_eq!(
        shapes,
        [
            (
                LightShape::Rectangle {
                    edge1: Vec3::new(2.0, 0.0, 0.0),
                    edge2: Vec3::Z
                },
                DEFAULT_AREA_LIGHT_SAMPLES
            ),
            (
                LightShape::Disk {
                    normal: -Vec3::Y,
                    radius: 0.5
                },
                9
            ),
            (LightShape::Sphere { radius: 0.25 }, 1),
            (LightShape::Point, 1),
        ]
    );
    assert_eq!(s.shadow_rays_per_hit(), 16 + 9 + 1 + 1);
    let m = s.materials[0];
    assert_eq!(
        (m.reflection_roughness, m.transmission_roughness),
        (0.2, 1.0)
    );
    assert_eq!(
        s.fog,
        Some(Fog {
            color: Vec3::new(0.5, 0.6, 0.7),
            distance: 20.0,
            height_falloff: 0.5
        })
    );
    assert_eq!(parse_str(MINIMAL).unwrap().fog, None);
}

const SPHERE_FIELDS: &str = "type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n";

/// (fields after a sphere's, expected message, line, column) of objects that move wrongly.
const BAD_MOTION: &[(&str, &str, usize, usize)] = &[
    (
        "motion = { translate = [1, 0, 0], speed = 2 }\n",
        "objects[0].motion.speed: unknown field (motion has: translate, rotate)",
        8,
        35,
    ),
    (
        "motion = [1, 0, 0]\n",
        "objects[0].motion: expected a table, got an array",
        8,
        10,
    ),
    (
        "motion = { translate = [1, 0] }\n",
        "objects[0].motion.translate: expected an array of 3 numbers",
        8,
        24,
    ),
    (
        "motion = { translate = [1, \"x\", 0] }\n",
        "objects[0].motion.translate[1]: expected a number",
        8,
        28,
    ),
    (
        "motion = { rotate = { axis = [0, 0, 0], degrees = 90 } }\n",
        "objects[0].motion.rotate.axis: must not be zero",
        8,
        21,
    ),
    (
        "motion = { rotate = { axis = [0, 1, 0] } }\n",
        "objects[0].motion.rotate.degrees: required field is missing",
        8,
        21,
    ),
    (
        "motion = { rotate = { axis = [0, 1, 0], angle = 90 } }\n",
        "objects[0].motion.rotate.angle: unknown field (rotate has: axis, degrees)",
        8,
        41,
    ),
    (
        "motion = { rotate = 90 }\n",
        "objects[0].motion.rotate: expected a table, got an integer",
        8,
        21,
    ),
];

#[test]
fn bad_motion() {
    for &(fields, expected, line, col) in BAD_MOTION {
        let (l, c, msg) = fail(&with_object(&format!("{SPHERE_FIELDS}{fields}")));
        assert!(msg.contains(expected), "{msg:?} lacks {expected:?}");
        assert_eq!((l, c), (line, col), "wrong position for {msg:?}");
    }
    // A csg child moves with its csg.
    let (l, c, msg) = fail(&with_object(
        "type = \"csg\"\noperation = \"union\"\nchildren = [{ type = \"sphere\", center = [0, 0, 0], radius = 1, motion = { translate = [1, 0, 0] } }]\n",
    ));
    assert!(
        msg.contains("objects[0].children[0].motion: a csg child moves with its csg"),
        "{msg:?}"
    );
    assert_eq!((l, c), (7, 73), "wrong position for {msg:?}");
}

#[test]
fn motion() {
    let s = parse_str(&with_object(&format!(
        "{SPHERE_FIELDS}translate = [1, 2, 3]\nmotion = {{ translate = [0, 0, 2], rotate = {{ axis = [0, 2, 0], degrees = 720 }} }}\n\
         [[objects]]\n{SPHERE_FIELDS}motion = {{ translate = [0, 0, 0] }}\n\
         [[objects]]\n{SPHERE_FIELDS}motion = {{ translate = [1, 0, 0] }}\n"
    )))
    .unwrap();
    let m = s.objects[0].motion.expect("object 0 moves");
    assert_eq!(m.translate, Vec3::new(0.0, 0.0, 2.0));
    assert_eq!(m.axis, Vec3::Y);
    // Whole turns are kept: the angle is interpolated, not the orientation.
    assert_eq!(m.radians, 720f32.to_radians());
    // A motion that moves nothing is none.
    assert_eq!(s.objects[1].motion, None);
    let m = s.objects[2].motion.expect("object 2 moves");
    assert_eq!((m.translate, m.radians), (Vec3::X, 0.0));
    // Halfway: a full turn about the object's origin (1, 2, 3) and half the translation.
    let half = s.objects[0].transform_at(0.5);
    let p = half.transform_point3(Vec3::new(1.0, 0.0, 0.0));
    assert!((p - Vec3::new(2.0, 2.0, 4.0)).length() < 1e-5, "{p}");
}

/// Bad camera lens and shutter and bad sampling settings: (text from line 4, inside `[camera]`
/// unless it opens `[render]`; a fragment of the message).
const BAD_LENS_AND_SAMPLING: &[(&str, &str)] = &[
    (
        "aperture = -0.5\n",
        "camera.aperture: must be >= 0, got -0.5",
    ),
    (
        "focus_distance = 0\n",
        "camera.focus_distance: must be > 0, got 0",
    ),
    (
        "shutter = [1, 0.5]\n",
        "camera.shutter: close 0.5 is before open 1 (give [open, close])",
    ),
    (
        "shutter = [0]\n",
        "camera.shutter: expected an array of 2 numbers",
    ),
    (
        "[render]\nsamples = 0\n",
        "render.samples: must be >= 1, got 0",
    ),
    (
        "[render]\nsamples = 65\n",
        "render.samples: must be <= 64, got 65",
    ),
    (
        "[render]\naccel = \"kd\"\n",
        r#"render.accel: unknown accelerator "kd" (expected one of grid, bvh, bvh4, bvh8, kdtree, octree)"#,
    ),
    (
        "[render]\naccel = \"top:bvh,mesh:octopus\"\n",
        r#"render.accel: unknown accelerator "octopus" (expected one of grid, bvh, bvh4, bvh8, kdtree, octree)"#,
    ),
    (
        "[render]\naccel = 3\n",
        "render.accel: expected a string, got an integer",
    ),
    (
        "[render]\nsampler = \"stratified\"\n",
        r#"render.sampler: unknown sampler "stratified" (expected "grid", "jittered", "adaptive" or "random")"#,
    ),
    (
        "[render]\nfilter = \"lanczos\"\n",
        r#"render.filter: unknown filter "lanczos" (expected "box", "tent", "gaussian" or "mitchell")"#,
    ),
    (
        "[render]\nfilter_radius = 0\n",
        "render.filter_radius: must be in (0, 8] pixels, got 0",
    ),
    (
        "[render]\naa_depth = 4\n",
        "render.aa_depth: must be <= 3, got 4",
    ),
    (
        "[render]\naa_threshold = -1\n",
        "render.aa_threshold: must be >= 0, got -1",
    ),
    ("[render]\nseed = -1\n", "render.seed: must be >= 0, got -1"),
];

#[test]
fn bad_lens_shutter_and_sampling() {
    for &(extra, expected) in BAD_LENS_AND_SAMPLING {
        let (l, c, msg) = fail(&with(extra));
        assert!(msg.contains(expected), "{msg:?} lacks {expected:?}");
        // The value of the field's line: after `key = `.
        let line = extra.lines().count() + 3;
        let key = extra.lines().last().unwrap().split(" = ").next().unwrap();
        assert_eq!((l, c), (line, key.len() + 4), "wrong position for {msg:?}");
    }
}

#[test]
fn lens_shutter_and_sampling() {
    let s = parse_str(&with(
        "aperture = 0.1\nfocus_distance = 4\nshutter = [0.25, 0.5]\n[render]\nsamples = 3\n\
         sampler = \"adaptive\"\nfilter = \"mitchell\"\nfilter_radius = 1.5\nseed = 7\n\
         aa_threshold = 0.2\naa_depth = 2\n",
    ))
    .unwrap();
    assert_eq!(
        (s.camera.aperture, s.camera.focus_distance, s.camera.shutter),
        (0.1, Some(4.0), [0.25, 0.5])
    );
    assert_eq!(
        s.render.sampling,
        Sampling {
            samples: 3,
            sampler: Sampler::Adaptive,
            filter: Filter::Mitchell,
            filter_radius: Some(1.5),
            seed: 7,
            aa_threshold: 0.2,
            aa_depth: 2,
        }
    );
    let d = parse_str(MINIMAL).unwrap();
    assert_eq!(d.render.sampling, Sampling::default());
    // The focus defaults to the distance to look_at: |(0, 1, 5)| = √26.
    assert!((d.camera.focus() - 26f32.sqrt()).abs() < 1e-6);
    assert_eq!((d.camera.aperture, d.camera.shutter), (0.0, [0.0, 1.0]));
}

#[test]
fn render_accel_names_each_level() {
    use crate::accel::{AccelChoice, AccelKind};
    assert_eq!(parse_str(&with("")).unwrap().render.accel, None);
    let both = parse_str(&with("[render]\naccel = \"bvh\"\n")).unwrap();
    assert_eq!(both.render.accel, Some(AccelChoice::both(AccelKind::Bvh)));
    let mixed = parse_str(&with("[render]\naccel = \"top:bvh,mesh:grid\"\n")).unwrap();
    assert_eq!(
        mixed.render.accel,
        Some(AccelChoice {
            top: AccelKind::Bvh,
            mesh: AccelKind::Grid
        })
    );
}
