//! Building CSG trees in code and checking them against the exact f64 reference
//! (src/shape/csg.rs), for tests/csg.rs and tests/csg_scenes.rs: constructors for nodes and
//! leaves, a palette that makes a first hit's AOV albedo name its material, and the reference
//! of one placed CSG with the test for rays f32 cannot decide.

use glam::{Affine3A, DVec3, Quat, Vec3};
use luch::gpu::HitItem;
use luch::reference;
use luch::scene::{Material, Object, Scene};
use luch::shape::{
    Blob, BlobComponent, Cone, Csg, Cuboid, Cylinder, Operation, Plane, Quadric, Shape, Sphere,
    Torus,
};

pub fn place(scale: Vec3, axis: Vec3, angle: f32, translate: Vec3) -> Affine3A {
    Affine3A::from_scale_rotation_translation(
        scale,
        Quat::from_axis_angle(axis.normalize(), angle),
        translate,
    )
}

pub fn leaf(shape: Shape, transform: Affine3A, material: u32) -> Object {
    Object {
        shape,
        transform,
        material,
        motion: None,
    }
}

pub fn node(operation: Operation, children: Vec<Object>, transform: Affine3A) -> Object {
    Object {
        shape: Shape::Csg(Csg {
            operation,
            children,
        }),
        transform,
        material: 0,
        motion: None,
    }
}

pub fn sphere(center: Vec3, radius: f32) -> Shape {
    Shape::Sphere(Sphere { center, radius })
}

pub fn cuboid(min: Vec3, max: Vec3) -> Shape {
    Shape::Box(Cuboid { min, max })
}

pub fn cylinder(base: Vec3, cap: Vec3, radius: f32) -> Shape {
    Shape::Cylinder(Cylinder {
        base,
        cap,
        radius,
        open: false,
    })
}

pub fn cone(base: Vec3, base_radius: f32, cap: Vec3, cap_radius: f32) -> Shape {
    Shape::Cone(Cone {
        base,
        base_radius,
        cap,
        cap_radius,
        open: false,
    })
}

pub fn torus(major_radius: f32, minor_radius: f32) -> Shape {
    Shape::Torus(Torus {
        major_radius,
        minor_radius,
    })
}

/// The ellipsoid x²/a² + y²/b² + z²/c² = 1 as a quadric, clipped by the box `(min, max)`.
pub fn ellipsoid(radii: Vec3, min: Vec3, max: Vec3) -> Shape {
    let k = Vec3::ONE / (radii * radii);
    Shape::Quadric(Quadric {
        coefficients: [k.x, k.y, k.z, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0],
        min,
        max,
    })
}

/// The half-space behind the plane (opposite its normal).
pub fn half_space(point: Vec3, normal: Vec3) -> Shape {
    Shape::Plane(Plane {
        point,
        normal: normal.normalize(),
    })
}

pub fn blob(threshold: f32, components: &[(Vec3, f32, f32)]) -> Shape {
    Shape::Blob(Blob {
        threshold,
        components: components
            .iter()
            .map(|&(center, radius, strength)| BlobComponent {
                center,
                radius,
                strength,
            })
            .collect(),
    })
}

pub fn csg_of(object: &Object) -> &Csg {
    match &object.shape {
        Shape::Csg(c) => c,
        other => panic!("not a CSG: {other:?}"),
    }
}

/// The diffuse colour of material `i`: distinct for every material the tests use, so that a
/// first hit's AOV albedo names its material.
pub fn palette(i: u32) -> Vec3 {
    Vec3::new(
        0.05 + 0.09 * i as f32,
        1.0 - 0.07 * i as f32,
        0.1 + 0.3 * (i % 3) as f32,
    )
}

/// A scene holding `objects` and twelve materials coloured by [`palette`].
pub fn scene_with(objects: Vec<Object>) -> Scene {
    let mut scene = super::scene(
        "[camera]\nposition = [0.5, 1.5, 6]\nlook_at = [0, 0, 0]\nwidth = 96\nheight = 64\n\
         [materials.m]\n[[lights]]\nposition = [5, 8, 6]\n",
    );
    scene.materials = (0..12)
        .map(|i| Material {
            color: palette(i),
            ..Default::default()
        })
        .collect();
    scene.material_names = (0..12).map(|i| format!("m{i}")).collect();
    scene.objects = objects;
    scene
}

/// A reference hit of a CSG: distance, boundary part, the material of the leaf it lies on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f64,
    pub part: u32,
    pub material: u32,
}

/// The f64 reference of one placed CSG, with what every ray looks up computed once.
pub struct Reference<'a> {
    pub object: &'a Object,
    /// The material of each leaf in the reference's numbering of parts (`Csg::leaves`).
    pub materials: Vec<u32>,
    /// The flattened leaves placed in world space.
    pub leaves: Vec<Object>,
    /// The object's world size: nudges and tolerances scale with it.
    pub size: f64,
}

impl<'a> Reference<'a> {
    pub fn new(object: &'a Object, size: f64) -> Reference<'a> {
        let csg = csg_of(object);
        Reference {
            object,
            materials: csg.leaves().iter().map(|l| l.material).collect(),
            leaves: csg
                .flatten()
                .into_iter()
                .map(|l| Object {
                    transform: object.transform * l.object.transform,
                    ..l.object
                })
                .collect(),
            size,
        }
    }

    pub fn hit(&self, o: DVec3, d: DVec3) -> Option<Hit> {
        let (t, part) = reference::object_hit(self.object, o, d, 0.0, f64::INFINITY)?;
        Some(Hit {
            t,
            part,
            material: self.materials[(part >> 8) as usize],
        })
    }

    /// The outward unit world normal at a hit.
    pub fn normal(&self, o: DVec3, d: DVec3, hit: &Hit) -> DVec3 {
        reference::world_normal(self.object, o + hit.t * d, hit.part)
    }

    /// (t, normal) for the shared ray makers.
    pub fn hit_normal(&self, o: DVec3, d: DVec3) -> Option<(f64, DVec3)> {
        self.hit(o, d).map(|h| (h.t, self.normal(o, d, &h)))
    }

    /// The reference hit, or `None` where f32 cannot decide the ray: as for a primitive
    /// (nudging its origin by a tiny fraction of the object's size changes hit versus miss or
    /// moves the hit far), or the nudge moves the hit onto another leaf's material, or the hit
    /// lies within a hair of another leaf's boundary (an edge of the tree).
    pub fn decide(&self, o: DVec3, d: DVec3) -> Option<Option<Hit>> {
        let base = self.hit(o, d);
        let (u, v) = d.normalize().any_orthonormal_pair();
        for n in [u, -u, v, -v] {
            match (base, self.hit(o + 2e-5 * self.size * n, d)) {
                (None, None) => {}
                (Some(a), Some(b))
                    if (a.t - b.t).abs() <= 1e-3 * a.t.max(self.size)
                        && a.material == b.material => {}
                _ => return None,
            }
        }
        if let Some(hit) = base {
            let near = 2e-5 * self.size / d.length();
            let boundaries: usize = self
                .leaves
                .iter()
                .map(|l| {
                    reference::object_crossings(l, o, d)
                        .iter()
                        .filter(|c| (c.t - hit.t).abs() < near)
                        .count()
                })
                .sum();
            if boundaries > 1 {
                return None;
            }
        }
        Some(base)
    }
}

/// The material of a GPU hit on a CSG: its primitive names the leaf of the flattened program.
pub fn gpu_material(csg: &Csg, hit: &HitItem) -> Option<u32> {
    csg.flatten()
        .get((hit.primitive >> 8) as usize)
        .map(|l| l.object.material)
}

/// The index of the material declared as `[materials.<name>]`.
pub fn material_index(scene: &Scene, name: &str) -> u32 {
    scene
        .material_names
        .iter()
        .position(|n| n == name)
        .expect("material") as u32
}
