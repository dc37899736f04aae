//! Refraction through every solid kind and a closed mesh, total internal reflection included:
//! each pixel of a render of a clear glass solid in front of a two-coloured wall is compared with a CPU trace
//! of the same path in f64 (src/reference/ for every hit and normal, Snell's law at every
//! crossing, reflection where it fails).
//!
//! The glass has kt = 1, Ot = 1 and nothing else, the wall only ambient colour, so a pixel's
//! linear film value is exactly the colour of the wall (or background) its path ends on.

mod common;

use common::optics::refract;
use glam::{Affine3A, DVec3, Quat, Vec3};
use luch::reference;
use luch::render::{RenderOptions, Renderer};
use luch::scene::{Object, Scene};
use luch::shape::{Cone, Cuboid, Cylinder, Quadric, Shape, Sphere, Torus};

const MAX_DEPTH: u32 = 10;
const IOR: f64 = 1.5;

const WALL: &str = r#"
    background = [0, 1, 0]
    ambient = [1, 1, 1]
    [render]
    max_depth = 10
    [camera]
    position = [0, 0, 6]
    look_at = [0, 0, 0]
    fov = 40
    width = 96
    height = 96
    [materials.glass]
    ambient = 0.0
    diffuse = 0.0
    transmissivity = 1.0
    ior = 1.5
    [materials.red]
    ambient = 1.0
    diffuse = 0.0
    color = [1, 0, 0]
    [materials.blue]
    ambient = 1.0
    diffuse = 0.0
    color = [0, 0, 1]
    [[objects]]
    type = "triangle"
    vertices = [[-8, 0, -3], [8, 0, -3], [8, 8, -3]]
    material = "red"
    [[objects]]
    type = "triangle"
    vertices = [[-8, 0, -3], [8, 8, -3], [-8, 8, -3]]
    material = "red"
    [[objects]]
    type = "triangle"
    vertices = [[-8, -8, -3], [8, -8, -3], [8, 0, -3]]
    material = "blue"
    [[objects]]
    type = "triangle"
    vertices = [[-8, -8, -3], [8, 0, -3], [-8, 0, -3]]
    material = "blue"
"#;

/// Where a traced path ends, and how many times it was totally internally reflected.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Path {
    color: [u8; 3],
    total_reflections: u32,
}

/// The path of a camera ray in f64: (wall colour, total internal reflections); `None` when a
/// hit lies too close to another, or grazes, for f32 to be sure of it.
fn trace(scene: &Scene, mut o: DVec3, mut d: DVec3) -> Option<Path> {
    let eps = 1e-5 * scene.scale() as f64;
    let mut total_reflections = 0;
    for _ in 0..=MAX_DEPTH {
        let mut hits: Vec<(f64, usize, u32)> = (0..scene.objects.len())
            .filter_map(|i| hit(scene, i, o, d).map(|(t, p)| (t, i, p)))
            .collect();
        hits.sort_by(|a, b| a.0.total_cmp(&b.0));
        let Some(&(t, i, part)) = hits.first() else {
            return Some(Path {
                color: [0, 1, 0],
                total_reflections,
            });
        };
        if hits.get(1).is_some_and(|h| h.0 - t < 1e-4 * t.max(1.0)) {
            return None;
        }
        let object = &scene.objects[i];
        if i < 4 {
            let color = if object.material as usize == material(scene, "red") {
                [1, 0, 0]
            } else {
                [0, 0, 1]
            };
            return Some(Path {
                color,
                total_reflections,
            });
        }
        let p = o + t * d;
        let n = normal(scene, object, p, part);
        let cos = n.dot(d);
        if cos.abs() < 1e-3 {
            return None;
        }
        let entering = cos < 0.0;
        let facing = if entering { n } else { -n };
        let eta = if entering { 1.0 / IOR } else { IOR };
        match refract(d, facing, eta) {
            Some(r) => {
                // A ray that barely refracts is as uncertain as one that barely fails to.
                if 1.0 - eta * eta * (1.0 - cos * cos) < 1e-3 {
                    return None;
                }
                d = r.normalize();
                o = p - eps * facing;
            }
            None => {
                total_reflections += 1;
                d = (d - 2.0 * d.dot(facing) * facing).normalize();
                o = p + eps * facing;
            }
        }
    }
    Some(Path {
        color: [0, 0, 0],
        total_reflections,
    })
}

/// The nearest hit of object `i` in (0, ∞): (t, part), or for a mesh (t, triangle).
fn hit(scene: &Scene, i: usize, o: DVec3, d: DVec3) -> Option<(f64, u32)> {
    let object = &scene.objects[i];
    if let Shape::Mesh { .. } = object.shape {
        let single = Scene {
            objects: vec![object.clone()],
            ..scene.clone()
        };
        return reference::scene_closest_hit(&single, o, d, f64::INFINITY)
            .map(|h| (h.t, h.primitive as u32));
    }
    reference::object_hit(object, o, d, 0.0, f64::INFINITY)
}

/// The outward world normal at p: a mesh triangle's face normal, else the shape's.
fn normal(scene: &Scene, object: &Object, p: DVec3, part: u32) -> DVec3 {
    let Shape::Mesh { mesh, .. } = object.shape else {
        return reference::world_normal(object, p, part);
    };
    let m = &scene.meshes[mesh as usize];
    let [a, b, c] = m.triangles[part as usize].map(|k| m.positions[k as usize].as_dvec3());
    let inverse = glam::Mat4::from(object.transform).as_dmat4().inverse();
    inverse
        .transpose()
        .transform_vector3((b - a).cross(c - a))
        .normalize()
}

fn material(scene: &Scene, name: &str) -> usize {
    scene
        .material_names
        .iter()
        .position(|n| n == name)
        .expect("material")
}

fn solids() -> Vec<(&'static str, Shape)> {
    let v = Vec3::new;
    vec![
        (
            "sphere",
            Shape::Sphere(Sphere {
                center: Vec3::ZERO,
                radius: 1.0,
            }),
        ),
        (
            "box",
            Shape::Box(Cuboid {
                min: v(-0.9, -0.8, -0.7),
                max: v(0.9, 0.8, 0.7),
            }),
        ),
        (
            "cylinder",
            Shape::Cylinder(Cylinder {
                base: v(-1.0, -0.3, 0.0),
                cap: v(1.0, 0.3, 0.0),
                radius: 0.7,
                open: false,
            }),
        ),
        (
            "cone",
            Shape::Cone(Cone {
                base: v(0.0, -1.0, 0.0),
                base_radius: 1.0,
                cap: v(0.0, 1.0, 0.0),
                cap_radius: 0.3,
                open: false,
            }),
        ),
        (
            "torus",
            Shape::Torus(Torus {
                major_radius: 1.0,
                minor_radius: 0.45,
            }),
        ),
        (
            "ellipsoid quadric",
            Shape::Quadric(Quadric {
                // x² + 2y² + 1.5z² − 1 = 0, inside its bounds.
                coefficients: [1.0, 2.0, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0],
                min: v(-1.1, -1.1, -1.1),
                max: v(1.1, 1.1, 1.1),
            }),
        ),
    ]
}

#[test]
fn every_solid_refracts_and_reflects_totally_as_snells_law_says() {
    let Some(context) = common::context() else {
        return;
    };
    let tilt = Affine3A::from_scale_rotation_translation(
        Vec3::new(1.2, 0.9, 1.0),
        Quat::from_axis_angle(Vec3::new(1.0, 1.0, 0.3).normalize(), 0.6),
        Vec3::new(0.1, -0.1, 0.0),
    );
    let (mut total_reflections, mut report) = (0, Vec::new());
    // A closed mesh too: an octahedron, its faces wound counter-clockwise seen from outside.
    let obj = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("octahedron.obj");
    std::fs::write(
        &obj,
        "v 1.1 0 0\nv -1.1 0 0\nv 0 1.1 0\nv 0 -1.1 0\nv 0 0 1.1\nv 0 0 -1.1\n\
         f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n",
    )
    .expect("write the octahedron");
    let with_mesh = common::scene(&format!(
        "{WALL}\n[[objects]]\ntype = \"mesh\"\npath = {:?}\nmaterial = \"glass\"\n",
        obj.display().to_string()
    ));
    let octahedron = with_mesh.objects.last().expect("the mesh object").clone();
    let mut cases: Vec<(&str, Object)> = solids()
        .into_iter()
        .map(|(name, shape)| {
            (
                name,
                Object::new(shape, material(&with_mesh, "glass") as u32),
            )
        })
        .collect();
    cases.push(("octahedron mesh", octahedron));
    for (name, object) in cases {
        for (placement, transform) in [("untransformed", Affine3A::IDENTITY), ("tilted", tilt)] {
            let mut scene = with_mesh.clone();
            scene.objects.pop();
            scene.objects.push(Object {
                transform,
                ..object.clone()
            });
            let renderer =
                Renderer::new(&context, &scene, RenderOptions::default()).expect("renderer");
            let frame = renderer.render().expect("render");
            let rays = renderer.camera_rays().expect("camera rays");
            common::assert_no_validation_messages(&context);
            let (mut compared, mut through, mut wrong) = (0, 0, Vec::new());
            for (ray, film) in rays.iter().zip(&frame.film) {
                let o = Vec3::from(ray.origin).as_dvec3();
                let d = Vec3::from(ray.direction).as_dvec3();
                let Some(path) = trace(&scene, o, d) else {
                    continue;
                };
                // Paths near a wall's colour edge or a silhouette may end either side in f32.
                let (u, w) = d.any_orthonormal_pair();
                if [u, -u, w, -w]
                    .iter()
                    .any(|n| trace(&scene, o, (d + 2e-5 * *n).normalize()) != Some(path))
                {
                    continue;
                }
                compared += 1;
                let glass = hit(&scene, scene.objects.len() - 1, o, d);
                through += glass.is_some() as usize;
                total_reflections += path.total_reflections;
                let expected = Vec3::new(
                    path.color[0] as f32,
                    path.color[1] as f32,
                    path.color[2] as f32,
                );
                if (Vec3::from(*film) - expected).abs().max_element() > 1e-3 {
                    wrong.push(format!("{film:?} vs {expected} ({path:?}) for {ray:?}"));
                }
            }
            report.push(format!(
                "{name} {placement}: {compared} pixels compared, {through} through the glass, {} differ",
                wrong.len()
            ));
            assert!(
                through > 500,
                "{name} {placement}: only {through} paths through the glass"
            );
            assert!(
                wrong.len() * 1000 <= compared,
                "{name} {placement}: {} of {compared} pixels differ from the traced path, e.g.\n{}",
                wrong.len(),
                wrong[..wrong.len().min(4)].join("\n")
            );
        }
    }
    eprintln!(
        "{}\n{total_reflections} total internal reflections",
        report.join("\n")
    );
    assert!(
        total_reflections > 1000,
        "only {total_reflections} total internal reflections on the compared paths"
    );
}
