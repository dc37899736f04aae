//! Every primitive kind on the GPU against its exact f64 reference (src/shape/, through
//! src/reference/): closest hits of 10 000 rays per kind and placement — random, from inside,
//! axis-parallel and grazing rays, untransformed and under a non-uniform transform — and the
//! first-hit normals of a rendered view; rays aimed at box edges and cap rims, none of which may
//! slip through; and the lecture's ellipsoid against its analytic silhouette.

mod common;

use common::geometry::{angle, test_rays, undecidable, warp};
use glam::{Affine3A, DVec3, Vec3};
use luch::gpu::{HitItem, RayItem};
use luch::reference;
use luch::render::{RenderOptions, Renderer};
use luch::rng::Rng;
use luch::scene::{Object, Scene};
use luch::shape::{
    Blob, BlobComponent, Cone, Csg, Cuboid, Cylinder, Disk, Kind, Operation, Plane, Quadric, Shape,
    Sphere, Torus, Triangle,
};

const RAYS: usize = 10_000;
/// Undecidable rays allowed per kind and placement: every 11th ray is aimed within about 1° of
/// the surface's tangent plane on purpose.
const UNDECIDABLE_CAP: usize = RAYS * 6 / 100;

/// One object of every kind (and the variants that take other code paths: open cylinders and
/// cones, a pointed cone, an annulus).
fn cases() -> Vec<(&'static str, Shape)> {
    let v = Vec3::new;
    vec![
        (
            "sphere",
            Shape::Sphere(Sphere {
                center: v(0.2, -0.1, 0.3),
                radius: 0.9,
            }),
        ),
        (
            "plane",
            Shape::Plane(Plane {
                point: v(0.0, -0.3, 0.0),
                normal: v(0.2, 1.0, -0.1).normalize(),
            }),
        ),
        (
            "triangle",
            Shape::Triangle(Triangle {
                vertices: [v(-1.0, -0.8, 0.1), v(1.1, -0.5, -0.3), v(0.1, 1.0, 0.4)],
            }),
        ),
        (
            "box",
            Shape::Box(Cuboid {
                min: v(-0.8, -0.5, -0.6),
                max: v(0.7, 0.9, 0.5),
            }),
        ),
        (
            "annulus",
            Shape::Disk(Disk {
                center: v(0.1, 0.0, 0.0),
                normal: v(1.0, 2.0, 3.0).normalize(),
                radius: 1.0,
                hole_radius: 0.35,
            }),
        ),
        (
            "cylinder",
            Shape::Cylinder(Cylinder {
                base: v(-0.5, -0.7, 0.1),
                cap: v(0.6, 0.8, -0.2),
                radius: 0.45,
                open: false,
            }),
        ),
        (
            "open cylinder",
            Shape::Cylinder(Cylinder {
                base: v(0.0, -0.9, 0.0),
                cap: v(0.0, 0.9, 0.0),
                radius: 0.6,
                open: true,
            }),
        ),
        (
            "cone",
            Shape::Cone(Cone {
                base: v(0.0, -0.8, 0.0),
                base_radius: 0.8,
                cap: v(0.2, 0.8, 0.1),
                cap_radius: 0.25,
                open: false,
            }),
        ),
        (
            "pointed cone",
            Shape::Cone(Cone {
                base: v(0.1, -0.7, -0.2),
                base_radius: 0.7,
                cap: v(-0.1, 0.9, 0.2),
                cap_radius: 0.0,
                open: false,
            }),
        ),
        (
            "open cone",
            Shape::Cone(Cone {
                base: v(0.0, 0.8, 0.0),
                base_radius: 0.2,
                cap: v(0.0, -0.8, 0.0),
                cap_radius: 0.9,
                open: true,
            }),
        ),
        (
            "torus",
            Shape::Torus(Torus {
                major_radius: 1.0,
                minor_radius: 0.35,
            }),
        ),
        (
            "hyperboloid",
            Shape::Quadric(Quadric {
                // x² − y² + z² − 0.25 = 0
                coefficients: [1.0, -1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.25],
                min: v(-1.2, -1.0, -1.2),
                max: v(1.2, 1.0, 1.2),
            }),
        ),
        (
            "paraboloid",
            Shape::Quadric(Quadric {
                // x² + 2z² + 0.3xz − y − 0.5 = 0
                coefficients: [1.0, 0.0, 2.0, 0.0, 0.3, 0.0, 0.0, -1.0, 0.0, -0.5],
                min: v(-1.0, -1.0, -1.0),
                max: v(1.0, 1.0, 1.0),
            }),
        ),
        ("die", die()),
        (
            "blob",
            Shape::Blob(Blob {
                threshold: 0.4,
                components: vec![
                    BlobComponent {
                        center: v(-0.5, 0.0, 0.0),
                        radius: 1.0,
                        strength: 1.0,
                    },
                    BlobComponent {
                        center: v(0.6, 0.1, 0.0),
                        radius: 0.9,
                        strength: 1.0,
                    },
                    BlobComponent {
                        center: v(0.0, 0.5, 0.3),
                        radius: 0.6,
                        strength: -0.6,
                    },
                ],
            }),
        ),
    ]
}

/// The course's die: (box ∩ sphere) minus three cylinders, one along each axis (tests/csg.rs
/// tests CSGs at length; here the die runs every test every kind runs).
fn die() -> Shape {
    let v = Vec3::new;
    let child = |shape: Shape| Object::new(shape, 0);
    let hole = |axis: Vec3| {
        child(Shape::Cylinder(Cylinder {
            base: -1.5 * axis,
            cap: 1.5 * axis,
            radius: 0.45,
            open: false,
        }))
    };
    Shape::Csg(Csg {
        operation: Operation::Difference,
        children: vec![
            child(Shape::Csg(Csg {
                operation: Operation::Intersection,
                children: vec![
                    child(Shape::Box(Cuboid {
                        min: v(-0.9, -0.9, -0.9),
                        max: v(0.9, 0.9, 0.9),
                    })),
                    child(Shape::Sphere(Sphere {
                        center: Vec3::ZERO,
                        radius: 1.2,
                    })),
                ],
            })),
            hole(Vec3::X),
            hole(Vec3::Y),
            hole(Vec3::Z),
        ],
    })
}

fn scene_of(shape: Shape, transform: Affine3A) -> Scene {
    let mut scene = common::scene(
        "[camera]\nposition = [0.5, 1.5, 6]\nlook_at = [0, 0, 0]\nwidth = 96\nheight = 64\n\
         [materials.m]\n[[lights]]\nposition = [5, 8, 6]\n",
    );
    scene.objects = vec![Object {
        shape,
        transform,
        material: 0,
        motion: None,
    }];
    scene
}

/// World bounds of the case (planes: a box around the origin).
fn world_bounds(scene: &Scene) -> (Vec3, Vec3) {
    scene
        .object_bounds(0)
        .unwrap_or((Vec3::splat(-1.5), Vec3::splat(1.5)))
}

/// The f64 reference hit: (t, world normal).
fn reference_hit(scene: &Scene, o: DVec3, d: DVec3) -> Option<(f64, DVec3)> {
    let object = &scene.objects[0];
    let (t, part) = reference::object_hit(object, o, d, 0.0, f64::INFINITY)?;
    Some((t, reference::world_normal(object, o + t * d, part)))
}

#[test]
fn every_kind_matches_its_f64_reference() {
    let Some(context) = common::context() else {
        return;
    };
    let mut rng = Rng::seeded(0x5a9e);
    let (mut report, mut failures) = (Vec::new(), Vec::new());
    for (name, shape) in cases() {
        for (placement, transform) in [("untransformed", Affine3A::IDENTITY), ("warped", warp())] {
            let scene = scene_of(shape.clone(), transform);
            let (lo, hi) = world_bounds(&scene);
            let size = (hi - lo).length() as f64;
            let rays = test_rays(&mut rng, RAYS, world_bounds(&scene), |o, d| {
                reference_hit(&scene, o, d)
            });
            let renderer =
                Renderer::new(&context, &scene, RenderOptions::default()).expect("renderer");
            let hits: Vec<HitItem> = renderer.intersect(&rays, false).expect("intersect");
            common::assert_no_validation_messages(&context);
            let (mut hit_count, mut skipped, mut wrong) = (0usize, 0usize, Vec::new());
            for (ray, hit) in rays.iter().zip(&hits) {
                let o = Vec3::from(ray.origin).as_dvec3();
                let d = Vec3::from(ray.direction).as_dvec3();
                if undecidable(|o, d| reference_hit(&scene, o, d), o, d, size) {
                    skipped += 1;
                    continue;
                }
                match reference_hit(&scene, o, d) {
                    None if hit.t < 0.0 => {}
                    Some((t, _)) if hit.t >= 0.0 => {
                        hit_count += 1;
                        if (hit.t as f64 - t).abs() > 1e-4 * t.max(1.0) {
                            wrong.push(format!("t {} vs {t}: {ray:?}", hit.t));
                        }
                    }
                    expected => wrong.push(format!(
                        "GPU t {} vs reference {:?}: {ray:?}",
                        hit.t,
                        expected.map(|e| e.0)
                    )),
                }
            }
            report.push(format!(
                "{name} {placement}: {hit_count} hits, {skipped} undecidable, {} wrong",
                wrong.len()
            ));
            if !wrong.is_empty() {
                failures.push(format!(
                    "{name} {placement}: {} of {RAYS} rays disagree with the reference, e.g.\n{}",
                    wrong.len(),
                    wrong[..wrong.len().min(4)].join("\n")
                ));
            }
            if skipped > UNDECIDABLE_CAP {
                failures.push(format!(
                    "{name} {placement}: {skipped} undecidable rays (cap {UNDECIDABLE_CAP})"
                ));
            }
            if hit_count < RAYS / 12 {
                failures.push(format!("{name} {placement}: only {hit_count} hits"));
            }
        }
    }
    eprintln!("{}", report.join("\n"));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn first_hit_normals_match_the_reference() {
    let Some(context) = common::context() else {
        return;
    };
    let options = RenderOptions {
        aov: true,
        ..Default::default()
    };
    for (name, shape) in cases() {
        for (placement, transform) in [("untransformed", Affine3A::IDENTITY), ("warped", warp())] {
            let scene = scene_of(shape.clone(), transform);
            let size = {
                let (lo, hi) = world_bounds(&scene);
                (hi - lo).length() as f64
            };
            let renderer = Renderer::new(&context, &scene, options).expect("renderer");
            let frame = renderer.render().expect("render");
            let rays = renderer.camera_rays().expect("camera rays");
            common::assert_no_validation_messages(&context);
            let aov = frame.aov.expect("AOVs");
            let (mut compared, mut worst) = (0usize, 0.0f64);
            for (ray, pixel) in rays.iter().zip(&aov) {
                let o = Vec3::from(ray.origin).as_dvec3();
                let d = Vec3::from(ray.direction).as_dvec3();
                if pixel.albedo[3] != 1.0
                    || undecidable(|o, d| reference_hit(&scene, o, d), o, d, size)
                {
                    continue;
                }
                let Some((_, n)) = reference_hit(&scene, o, d) else {
                    continue;
                };
                // Near a cone's apex the normal turns faster than f32 can place the hit.
                let (u, _) = d.normalize().any_orthonormal_pair();
                let nudged = reference_hit(&scene, o + 2e-5 * size * u, d);
                if nudged.is_none_or(|(_, m)| angle(m, n) > 2e-4) {
                    continue;
                }
                let facing = if n.dot(d) > 0.0 { -n } else { n };
                let gpu = Vec3::new(
                    pixel.normal_depth[0],
                    pixel.normal_depth[1],
                    pixel.normal_depth[2],
                );
                let a = angle(gpu.as_dvec3().normalize(), facing);
                worst = worst.max(a);
                compared += 1;
            }
            assert!(
                compared > 50,
                "{name} {placement}: only {compared} pixels hit"
            );
            assert!(
                worst <= 1e-3,
                "{name} {placement}: a normal is {worst} rad off the reference"
            );
        }
    }
}

/// Rays through points of an edge where two faces of a closed solid meet, each pointing into
/// the solid (against both faces' outward normals): every one must hit.
#[test]
fn no_ray_slips_through_an_edge_or_a_rim() {
    let Some(context) = common::context() else {
        return;
    };
    const EDGE_RAYS: usize = 100_000;
    let mut rng = Rng::seeded(0xed6e);
    let solids = [
        Shape::Box(Cuboid {
            min: Vec3::new(-0.8, -0.5, -0.6),
            max: Vec3::new(0.7, 0.9, 0.5),
        }),
        Shape::Cylinder(Cylinder {
            base: Vec3::new(-0.5, -0.7, 0.1),
            cap: Vec3::new(0.6, 0.8, -0.2),
            radius: 0.45,
            open: false,
        }),
        Shape::Cone(Cone {
            base: Vec3::new(0.0, -0.8, 0.0),
            base_radius: 0.8,
            cap: Vec3::new(0.2, 0.8, 0.1),
            cap_radius: 0.25,
            open: false,
        }),
    ];
    for shape in solids {
        for transform in [Affine3A::IDENTITY, warp()] {
            let scene = scene_of(shape.clone(), transform);
            let rays: Vec<RayItem> = (0..EDGE_RAYS / 6)
                .map(|_| {
                    let (p, n1, n2) = edge_point(&shape, &mut rng);
                    // A direction into the solid at the edge: against both outward normals.
                    let d = loop {
                        let d = rng.direction().as_dvec3();
                        if d.dot(n1) < -0.05 && d.dot(n2) < -0.05 {
                            break d;
                        }
                    };
                    let to_world =
                        glam::DAffine3::from_mat4(glam::Mat4::from(transform).as_dmat4());
                    let (pw, dw) = (to_world.transform_point3(p), to_world.transform_vector3(d));
                    let origin = pw - 3.0 * dw;
                    RayItem::new(origin.as_vec3().to_array(), dw.as_vec3().to_array())
                })
                .collect();
            let renderer =
                Renderer::new(&context, &scene, RenderOptions::default()).expect("renderer");
            let hits = renderer.intersect(&rays, false).expect("intersect");
            common::assert_no_validation_messages(&context);
            let missed: Vec<_> = rays.iter().zip(&hits).filter(|(_, h)| h.t < 0.0).collect();
            assert!(
                missed.is_empty(),
                "{} of {} rays slipped through an edge of the {}, e.g. {:?}",
                missed.len(),
                rays.len(),
                shape.kind().name(),
                missed[0].0
            );
        }
    }
}

/// A random point on an edge of a closed solid (object space) with the outward normals of the
/// two faces meeting there.
fn edge_point(shape: &Shape, rng: &mut Rng) -> (DVec3, DVec3, DVec3) {
    match shape {
        Shape::Box(b) => {
            let (lo, hi) = (b.min.as_dvec3(), b.max.as_dvec3());
            let along = rng.below(3);
            let (a1, a2) = ((along + 1) % 3, (along + 2) % 3);
            let (s1, s2) = (rng.below(2) == 1, rng.below(2) == 1);
            let mut p = DVec3::ZERO;
            p[along] = lo[along] + (hi[along] - lo[along]) * rng.unit() as f64;
            p[a1] = if s1 { hi[a1] } else { lo[a1] };
            p[a2] = if s2 { hi[a2] } else { lo[a2] };
            let mut n1 = DVec3::ZERO;
            n1[a1] = if s1 { 1.0 } else { -1.0 };
            let mut n2 = DVec3::ZERO;
            n2[a2] = if s2 { 1.0 } else { -1.0 };
            (p, n1, n2)
        }
        Shape::Cylinder(c) => rim(c.base, c.cap, c.radius, c.radius, rng),
        Shape::Cone(c) => rim(c.base, c.cap, c.base_radius, c.cap_radius, rng),
        other => unreachable!("no edges on a {}", other.kind().name()),
    }
}

/// A point on one of the two rims of a cylinder or cone frustum, with the side's and the
/// cap's outward normals there.
fn rim(base: Vec3, cap: Vec3, r_base: f32, r_cap: f32, rng: &mut Rng) -> (DVec3, DVec3, DVec3) {
    let (b, c) = (base.as_dvec3(), cap.as_dvec3());
    let axis = c - b;
    let length = axis.length();
    let w = axis / length;
    let (u, v) = w.any_orthonormal_pair();
    let phi = std::f64::consts::TAU * rng.unit() as f64;
    let radial = u * phi.cos() + v * phi.sin();
    let at_cap = rng.below(2) == 1 || r_base == 0.0;
    let (center, r, cap_normal) = if at_cap {
        (c, r_cap as f64, w)
    } else {
        (b, r_base as f64, -w)
    };
    // The side's outward normal leans along the axis by the slope of the radius.
    let slope = (r_cap as f64 - r_base as f64) / length;
    let side_normal = (radial - slope * w).normalize();
    (center + r * radial, side_normal, cap_normal)
}

/// The lecture's worked example: a unit sphere scaled 2× along x, then moved. Its silhouette
/// is the set of camera rays that meet the ellipsoid (x − 1)²/4 + (y − 0.5)² + z² = 1.
#[test]
fn lectures_ellipsoid_has_its_analytic_silhouette() {
    let Some(context) = common::context() else {
        return;
    };
    let mut scene = common::scene(
        "[camera]\nposition = [0.5, 1, 7]\nlook_at = [1, 0.5, 0]\nwidth = 160\nheight = 100\n\
         [materials.m]\n[[lights]]\nposition = [5, 8, 6]\n\
         [[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nscale = [2, 1, 1]\n\
         translate = [1, 0.5, 0]\n",
    );
    scene.background = Vec3::ZERO;
    let renderer = Renderer::new(
        &context,
        &scene,
        RenderOptions {
            aov: true,
            ..Default::default()
        },
    )
    .expect("renderer");
    let frame = renderer.render().expect("render");
    let rays = renderer.camera_rays().expect("camera rays");
    common::assert_no_validation_messages(&context);
    let aov = frame.aov.expect("AOVs");
    let (mut inside, mut wrong) = (0, 0);
    for (ray, pixel) in rays.iter().zip(&aov) {
        let o = Vec3::from(ray.origin).as_dvec3() - DVec3::new(1.0, 0.5, 0.0);
        let d = Vec3::from(ray.direction).as_dvec3();
        // In the ellipsoid's frame, scaled back to the unit sphere.
        let (os, ds) = (o * DVec3::new(0.5, 1.0, 1.0), d * DVec3::new(0.5, 1.0, 1.0));
        let (a, b, c) = (ds.dot(ds), os.dot(ds), os.dot(os) - 1.0);
        let disc = b * b - a * c;
        let hit = disc >= 0.0 && (-b + disc.sqrt()) > 0.0;
        inside += hit as usize;
        // Pixels within a hair of the silhouette may go either way in f32.
        if (pixel.albedo[3] == 1.0) != hit && disc.abs() > 1e-4 * a {
            wrong += 1;
        }
    }
    assert_eq!(
        wrong, 0,
        "{wrong} pixels disagree with the analytic silhouette"
    );
    assert!(inside > 1000, "the ellipsoid covers only {inside} pixels");
    // The silhouette really is twice as wide as it is high (about: perspective).
    let covered = |row: u32| {
        (0..160)
            .filter(|&x| aov[(row * 160 + x) as usize].albedo[3] == 1.0)
            .count()
    };
    let widest = (0..100).map(covered).max().unwrap_or(0);
    let tallest = (0..160)
        .map(|x| {
            (0..100)
                .filter(|&y| aov[(y * 160 + x) as usize].albedo[3] == 1.0)
                .count()
        })
        .max()
        .unwrap_or(0);
    assert!(
        widest as f64 > 1.6 * tallest as f64,
        "{widest} wide, {tallest} tall"
    );
}

#[test]
fn every_kind_has_a_case() {
    let kinds: std::collections::BTreeSet<Kind> = cases().iter().map(|(_, s)| s.kind()).collect();
    for kind in Kind::ALL {
        assert!(
            kind == Kind::Mesh || kinds.contains(&kind),
            "no test case for {}",
            kind.name()
        );
    }
}
