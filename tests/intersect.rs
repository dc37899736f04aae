//! GPU closest hit (the closest_hit kernel) against the CPU f64 reference in src/reference/:
//! 10 000+ random rays per primitive, and a mixed scene where the nearest of many must win.

mod common;

use glam::{DVec3, Vec3};
use luch::gpu::RayItem;
use luch::reference;
use luch::render::{RenderOptions, Renderer};
use luch::scene::{Object, Scene, Shape};
use luch::shape::{Plane, Sphere, Triangle};

use luch::rng::Rng;

const RAYS: usize = 12_000;

fn scene_with(objects: Vec<Object>) -> Scene {
    let mut scene = common::scene(
        "[camera]\nposition = [0, 0, 10]\nlook_at = [0, 0, 0]\nwidth = 8\nheight = 8\n[materials.m]\n",
    );
    scene.objects = objects;
    scene
}

/// Random rays from a shell around the origin toward random points near it; a fifth of them
/// axis-parallel, some starting inside the objects' region.
fn random_rays(rng: &mut Rng, n: usize) -> Vec<RayItem> {
    (0..n)
        .map(|i| {
            let origin = if i % 7 == 0 {
                rng.vec3(-1.0, 1.0)
            } else {
                rng.vec3(-6.0, 6.0)
            };
            let target = rng.vec3(-1.5, 1.5);
            let mut d = (target - origin).normalize_or(Vec3::X);
            if i % 5 == 0 {
                let axis = (i / 5) % 3;
                let sign = if (i / 15) % 2 == 0 { 1.0 } else { -1.0 };
                d = Vec3::ZERO;
                d[axis] = sign;
            }
            RayItem::new(origin.to_array(), d.to_array())
        })
        .collect()
}

/// Compares GPU hits with the f64 reference. `ambiguous` says whether a ray passes so close to
/// an edge or silhouette that f32 and f64 may legitimately disagree on hit versus miss.
fn compare(
    scene: &Scene,
    rays: &[RayItem],
    ambiguous: impl Fn(DVec3, DVec3) -> bool,
) -> (usize, usize) {
    let Some(context) = common::context() else {
        return (0, 0);
    };
    let renderer = Renderer::new(&context, scene, RenderOptions::default()).expect("renderer");
    let hits = renderer.intersect(rays, false).expect("intersect");
    common::assert_no_validation_messages(&context);
    assert_eq!(hits.len(), rays.len());
    let (mut compared, mut hit_count) = (0, 0);
    for (ray, hit) in rays.iter().zip(&hits) {
        let o = Vec3::from(ray.origin).as_dvec3();
        let d = Vec3::from(ray.direction).as_dvec3();
        if ambiguous(o, d) {
            continue;
        }
        compared += 1;
        match reference::closest_hit(&scene.objects, o, d) {
            None => assert!(
                hit.t < 0.0,
                "GPU hit object {} at t={} where the reference misses: {ray:?}",
                hit.object,
                hit.t
            ),
            Some((object, t)) => {
                hit_count += 1;
                assert!(
                    hit.t >= 0.0,
                    "GPU misses where the reference hits object {object} at t={t}: {ray:?}"
                );
                assert_eq!(
                    hit.object as usize, object,
                    "object for {ray:?} (t {} vs {t})",
                    hit.t
                );
                let tol = 1e-4 * t.max(1.0);
                assert!(
                    (hit.t as f64 - t).abs() <= tol,
                    "t {} vs reference {t} for {ray:?}",
                    hit.t
                );
            }
        }
    }
    (compared, hit_count)
}

fn sphere_ambiguous(center: DVec3, radius: f64) -> impl Fn(DVec3, DVec3) -> bool {
    move |o, d| {
        let oc = center - o;
        let closest = (oc - d * oc.dot(d)).length();
        // Grazing rays, and rays starting on the surface.
        (closest - radius).abs() < 1e-4 * radius
            || ((o - center).length() - radius).abs() < 1e-4 * radius
    }
}

#[test]
fn spheres_match_reference() {
    let mut rng = Rng(0x5eed_0001);
    let center = Vec3::new(0.2, -0.1, 0.3);
    let radius = 1.1;
    let scene = scene_with(vec![Object {
        transform: glam::Affine3A::IDENTITY,
        shape: Shape::Sphere(Sphere { center, radius }),
        material: 0,
        motion: None,
    }]);
    let rays = random_rays(&mut rng, RAYS);
    let (compared, hits) = compare(
        &scene,
        &rays,
        sphere_ambiguous(center.as_dvec3(), radius as f64),
    );
    if compared > 0 {
        assert!(
            compared >= RAYS * 99 / 100,
            "only {compared} unambiguous rays"
        );
        assert!(
            hits > RAYS / 4 && hits < RAYS * 9 / 10,
            "{hits} hits: rays should both hit and miss"
        );
    }
}

#[test]
fn planes_match_reference() {
    let mut rng = Rng(0x5eed_0002);
    let normal = Vec3::new(0.3, 1.0, -0.2).normalize();
    let point = Vec3::new(0.0, 0.25, 0.0);
    let scene = scene_with(vec![Object {
        transform: glam::Affine3A::IDENTITY,
        shape: Shape::Plane(Plane { point, normal }),
        material: 0,
        motion: None,
    }]);
    let rays = random_rays(&mut rng, RAYS);
    let n = normal.as_dvec3();
    let offset = n.dot(point.as_dvec3());
    let (compared, hits) = compare(&scene, &rays, |o, d| {
        n.dot(d).abs() < 1e-6 || (n.dot(o) - offset).abs() < 1e-5
    });
    if compared > 0 {
        assert!(compared >= RAYS * 99 / 100);
        assert!(
            hits > RAYS / 4 && hits < RAYS * 95 / 100,
            "{hits} hits: rays should both hit and miss"
        );
    }
}

#[test]
fn triangles_match_reference() {
    let mut rng = Rng(0x5eed_0003);
    let v = [
        Vec3::new(-1.2, -0.8, 0.1),
        Vec3::new(1.3, -0.6, -0.4),
        Vec3::new(0.1, 1.4, 0.3),
    ];
    let scene = scene_with(vec![Object {
        transform: glam::Affine3A::IDENTITY,
        shape: Shape::Triangle(Triangle { vertices: v }),
        material: 0,
        motion: None,
    }]);
    let rays = random_rays(&mut rng, RAYS);
    let vd = v.map(|p| p.as_dvec3());
    let (compared, hits) = compare(&scene, &rays, |o, d| {
        // Rays through an edge (barycentric near 0) or nearly in the triangle's plane.
        let e1 = vd[1] - vd[0];
        let e2 = vd[2] - vd[0];
        let n = e1.cross(e2).normalize();
        if n.dot(d).abs() < 1e-4 {
            return true;
        }
        let t = n.dot(vd[0] - o) / n.dot(d);
        let p = o + t * d;
        let area = |a: DVec3, b: DVec3, c: DVec3| (b - a).cross(c - a).dot(n);
        let total = area(vd[0], vd[1], vd[2]);
        let bary = [
            area(p, vd[1], vd[2]),
            area(vd[0], p, vd[2]),
            area(vd[0], vd[1], p),
        ]
        .map(|a| a / total);
        bary.iter().any(|b| b.abs() < 1e-5) || t.abs() < 1e-5
    });
    if compared > 0 {
        assert!(compared >= RAYS * 98 / 100);
        assert!(hits > RAYS / 20, "{hits} hits");
    }
}

#[test]
fn nearest_of_many_objects_wins() {
    let mut rng = Rng(0x5eed_0004);
    let mut objects = Vec::new();
    for _ in 0..24 {
        objects.push(Object {
            transform: glam::Affine3A::IDENTITY,
            shape: Shape::Sphere(Sphere {
                center: rng.vec3(-2.0, 2.0),
                radius: rng.range(0.1, 0.6),
            }),
            material: 0,
            motion: None,
        });
    }
    for _ in 0..24 {
        let c = rng.vec3(-2.0, 2.0);
        objects.push(Object {
            transform: glam::Affine3A::IDENTITY,
            shape: Shape::Triangle(Triangle {
                vertices: [
                    c + rng.vec3(-0.7, 0.7),
                    c + rng.vec3(-0.7, 0.7),
                    c + rng.vec3(-0.7, 0.7),
                ],
            }),
            material: 0,
            motion: None,
        });
    }
    objects.push(Object {
        transform: glam::Affine3A::IDENTITY,
        shape: Shape::Plane(Plane {
            point: Vec3::new(0.0, -2.5, 0.0),
            normal: Vec3::Y,
        }),
        material: 0,
        motion: None,
    });
    let scene = scene_with(objects.clone());
    let rays = random_rays(&mut rng, RAYS);
    let (compared, hits) = compare(&scene, &rays, |o, d| {
        // Ambiguous when two objects are hit at nearly the same distance, or one is grazed.
        let mut ts: Vec<f64> = objects
            .iter()
            .filter_map(|obj| reference::intersect_object(obj, o, d, 0.0, f64::INFINITY))
            .collect();
        ts.sort_by(f64::total_cmp);
        let near_tie = ts.windows(2).any(|w| w[1] - w[0] < 1e-3 * w[0].max(1.0));
        let grazes = objects.iter().any(|obj| match &obj.shape {
            Shape::Sphere(Sphere { center, radius }) => {
                sphere_ambiguous(center.as_dvec3(), *radius as f64)(o, d)
            }
            Shape::Triangle(Triangle { vertices }) => {
                // Perturbing the ray slightly changes the answer.
                let eps = DVec3::splat(2e-5);
                let v = vertices.map(|p| p.as_dvec3());
                reference::intersect_triangle(o + eps, d, v, 0.0, f64::INFINITY).is_some()
                    != reference::intersect_triangle(o - eps, d, v, 0.0, f64::INFINITY).is_some()
            }
            Shape::Plane(Plane { .. }) => d.y.abs() < 1e-6,
            other => unreachable!("the scene holds no {}", other.kind().name()),
        });
        near_tie || grazes
    });
    if compared > 0 {
        assert!(
            compared >= RAYS * 80 / 100,
            "only {compared} unambiguous rays"
        );
        assert!(hits > RAYS / 2, "{hits} hits");
    }
}
