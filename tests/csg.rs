//! Constructive solid geometry on the GPU against the exact f64 reference (src/shape/csg.rs,
//! Roth's interval combination): closest hits, normals and materials of three nested trees —
//! a union, an intersection and a difference, each mixing every solid kind under non-uniform
//! transforms — untransformed and transformed as a whole; the postfix program the kernels
//! evaluate against the reference's intervals; and renders with analytic expectations: a die,
//! a cut face showing the subtracted child's material, a biconvex lens whose focal length the
//! thick-lens formula gives, and the filtered shadow of a glass union.

mod common;

use common::geometry::{angle, par_map, test_rays, warp};
use common::optics::{self, End};
use glam::{Affine3A, DVec3, Quat, Vec2, Vec3};
use luch::gpu::{HitItem, RayItem};
use luch::reference;
use luch::render::{RenderOptions, Renderer};
use luch::rng::Rng;
use luch::scene::{Material, Object, Scene};
use luch::shape::csg::FLIP;
use luch::shape::{
    Blob, BlobComponent, Cone, Csg, Cuboid, Cylinder, Disk, Operation, Plane, Quadric, Shape,
    Sphere, Torus,
};

const RAYS: usize = 10_000;
/// Undecidable rays allowed per tree and placement: every 11th ray grazes the surface on
/// purpose, and a tree's edges (where two leaves meet) add rays whose hit f32 cannot place on
/// one leaf or the other.
const UNDECIDABLE_CAP: usize = RAYS * 4 / 100;

// ---------------------------------------------------------------------------------------------
// Building trees

fn place(scale: Vec3, axis: Vec3, angle: f32, translate: Vec3) -> Affine3A {
    Affine3A::from_scale_rotation_translation(
        scale,
        Quat::from_axis_angle(axis.normalize(), angle),
        translate,
    )
}

fn leaf(shape: Shape, transform: Affine3A, material: u32) -> Object {
    Object {
        shape,
        transform,
        material,
    }
}

fn node(operation: Operation, children: Vec<Object>, transform: Affine3A) -> Object {
    Object {
        shape: Shape::Csg(Csg {
            operation,
            children,
        }),
        transform,
        material: 0,
    }
}

fn sphere(center: Vec3, radius: f32) -> Shape {
    Shape::Sphere(Sphere { center, radius })
}

fn cuboid(min: Vec3, max: Vec3) -> Shape {
    Shape::Box(Cuboid { min, max })
}

fn cylinder(base: Vec3, cap: Vec3, radius: f32) -> Shape {
    Shape::Cylinder(Cylinder {
        base,
        cap,
        radius,
        open: false,
    })
}

fn cone(base: Vec3, base_radius: f32, cap: Vec3, cap_radius: f32) -> Shape {
    Shape::Cone(Cone {
        base,
        base_radius,
        cap,
        cap_radius,
        open: false,
    })
}

fn torus(major_radius: f32, minor_radius: f32) -> Shape {
    Shape::Torus(Torus {
        major_radius,
        minor_radius,
    })
}

/// The ellipsoid x²/a² + y²/b² + z²/c² = 1 as a quadric, clipped by the box `(min, max)`.
fn ellipsoid(radii: Vec3, min: Vec3, max: Vec3) -> Shape {
    let k = Vec3::ONE / (radii * radii);
    Shape::Quadric(Quadric {
        coefficients: [k.x, k.y, k.z, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0],
        min,
        max,
    })
}

/// The half-space behind the plane (opposite its normal).
fn half_space(point: Vec3, normal: Vec3) -> Shape {
    Shape::Plane(Plane {
        point,
        normal: normal.normalize(),
    })
}

fn blob(threshold: f32, components: &[(Vec3, f32, f32)]) -> Shape {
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

/// Three trees, one per operation at the root, each nested three or four levels deep and
/// mixing a sphere, a box, a closed cylinder and cone, a torus, a bounded quadric, a plane
/// half-space and a blob, with a different material on every leaf (1, 2, ...).
fn trees() -> Vec<(&'static str, Object)> {
    let v = Vec3::new;
    let id = Affine3A::IDENTITY;
    let union = node(
        Operation::Union,
        vec![
            node(
                Operation::Intersection,
                vec![
                    leaf(sphere(Vec3::ZERO, 0.8), id, 1),
                    leaf(
                        cuboid(Vec3::splat(-0.6), Vec3::splat(0.6)),
                        place(v(1.0, 1.3, 0.8), v(1.0, 1.0, 0.0), 0.5, Vec3::ZERO),
                        2,
                    ),
                    node(
                        Operation::Difference,
                        vec![
                            leaf(cylinder(v(0.0, -1.0, 0.0), v(0.0, 1.0, 0.0), 0.7), id, 3),
                            leaf(
                                torus(0.6, 0.2),
                                place(v(1.0, 1.0, 1.5), Vec3::X, 1.2, v(0.0, 0.3, 0.0)),
                                4,
                            ),
                        ],
                        place(Vec3::ONE, Vec3::Z, 0.3, Vec3::ZERO),
                    ),
                ],
                place(v(1.0, 0.9, 1.1), Vec3::Y, 0.4, v(-0.5, 0.0, 0.0)),
            ),
            node(
                Operation::Union,
                vec![
                    leaf(
                        cone(v(0.0, -0.5, 0.0), 0.5, v(0.0, 0.5, 0.0), 0.15),
                        place(v(1.4, 1.0, 0.8), v(1.0, 0.0, 1.0), 0.6, Vec3::ZERO),
                        5,
                    ),
                    node(
                        Operation::Intersection,
                        vec![
                            leaf(
                                ellipsoid(v(0.5, 0.7, 0.4), Vec3::splat(-0.45), Vec3::splat(0.45)),
                                id,
                                6,
                            ),
                            leaf(half_space(v(0.0, 0.3, 0.0), v(0.2, 1.0, 0.0)), id, 7),
                        ],
                        place(Vec3::ONE, Vec3::X, 0.3, v(0.2, 0.3, 0.1)),
                    ),
                ],
                place(v(0.9, 1.2, 1.0), v(0.0, 1.0, 1.0), 0.5, v(0.6, 0.1, 0.2)),
            ),
            leaf(
                blob(0.4, &[(Vec3::ZERO, 0.6, 1.0), (v(0.4, 0.2, 0.0), 0.5, 0.8)]),
                place(v(1.3, 0.8, 1.0), Vec3::Y, 0.8, v(0.0, 0.6, -0.3)),
                8,
            ),
        ],
        id,
    );
    let intersection = node(
        Operation::Intersection,
        vec![
            node(
                Operation::Union,
                vec![
                    leaf(
                        cuboid(v(-0.5, -0.5, -0.45), v(0.5, 0.5, 0.45)),
                        place(v(1.1, 0.9, 1.0), v(1.0, 2.0, 3.0), 0.4, Vec3::ZERO),
                        1,
                    ),
                    node(
                        Operation::Difference,
                        vec![
                            leaf(sphere(Vec3::ZERO, 1.1), id, 2),
                            leaf(
                                cone(v(0.0, -1.2, 0.0), 0.6, v(0.0, 1.2, 0.0), 0.1),
                                place(v(1.0, 1.0, 1.4), Vec3::X, 0.5, Vec3::ZERO),
                                3,
                            ),
                            node(
                                Operation::Intersection,
                                vec![
                                    leaf(
                                        torus(0.95, 0.3),
                                        place(Vec3::ONE, Vec3::X, 1.57, Vec3::ZERO),
                                        4,
                                    ),
                                    leaf(
                                        cylinder(v(-1.2, 0.0, 0.0), v(1.2, 0.0, 0.0), 0.5),
                                        place(v(1.0, 1.2, 0.8), Vec3::Y, 0.3, Vec3::ZERO),
                                        5,
                                    ),
                                ],
                                place(v(1.0, 0.8, 1.2), Vec3::Z, 0.2, v(0.1, 0.0, 0.0)),
                            ),
                        ],
                        place(v(1.2, 1.0, 0.9), Vec3::X, 0.2, v(0.2, 0.0, 0.0)),
                    ),
                ],
                id,
            ),
            leaf(
                ellipsoid(v(1.2, 1.0, 1.1), v(-1.1, -0.9, -1.1), v(1.1, 0.9, 1.1)),
                place(v(1.0, 1.2, 1.0), v(0.0, 1.0, 1.0), 0.4, Vec3::ZERO),
                6,
            ),
            leaf(
                blob(
                    0.35,
                    &[
                        (v(-0.4, 0.0, 0.0), 1.3, 1.0),
                        (v(0.4, 0.0, 0.0), 1.3, 1.0),
                        (v(0.0, 0.9, 0.0), 0.6, -0.8),
                    ],
                ),
                id,
                7,
            ),
            leaf(half_space(v(0.0, 0.5, 0.0), v(0.3, 1.0, 0.2)), id, 8),
        ],
        id,
    );
    let difference = node(
        Operation::Difference,
        vec![
            node(
                Operation::Intersection,
                vec![
                    leaf(
                        cuboid(Vec3::splat(-0.8), Vec3::splat(0.8)),
                        place(v(1.2, 0.9, 1.0), Vec3::ONE, 0.5, Vec3::ZERO),
                        1,
                    ),
                    leaf(sphere(Vec3::ZERO, 1.15), id, 2),
                ],
                id,
            ),
            node(
                Operation::Union,
                vec![
                    leaf(
                        cylinder(v(-1.5, 0.0, 0.0), v(1.5, 0.0, 0.0), 0.3),
                        place(v(1.0, 1.3, 0.8), Vec3::Z, 0.4, Vec3::ZERO),
                        3,
                    ),
                    node(
                        Operation::Intersection,
                        vec![
                            leaf(cone(v(0.0, 0.0, -1.5), 1.0, v(0.0, 0.0, 1.5), 0.4), id, 4),
                            node(
                                Operation::Difference,
                                vec![
                                    leaf(
                                        torus(0.9, 0.35),
                                        place(v(1.0, 1.5, 1.0), Vec3::X, 1.2, Vec3::ZERO),
                                        5,
                                    ),
                                    leaf(sphere(v(0.7, 0.0, 0.0), 0.25), id, 6),
                                ],
                                id,
                            ),
                        ],
                        place(Vec3::ONE, Vec3::Y, 0.5, v(0.0, 0.1, 0.0)),
                    ),
                ],
                id,
            ),
            leaf(
                blob(
                    0.3,
                    &[
                        (v(0.6, 0.6, 0.5), 0.5, 1.0),
                        (v(0.3, 0.8, 0.6), 0.4, 0.7),
                        (v(0.5, 0.5, 0.7), 0.3, -0.5),
                    ],
                ),
                id,
                7,
            ),
            leaf(
                // x² + z² = 0.09: a cylinder of radius 0.3 along y, cut to its box.
                Shape::Quadric(Quadric {
                    coefficients: [1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.09],
                    min: v(-0.5, -1.5, -0.5),
                    max: v(0.5, 1.5, 0.5),
                }),
                place(Vec3::ONE, Vec3::X, 0.4, v(0.0, 0.0, 0.5)),
                8,
            ),
            leaf(
                half_space(v(0.0, 0.75, 0.0), Vec3::NEG_Y),
                place(Vec3::ONE, Vec3::X, 0.2, Vec3::ZERO),
                9,
            ),
        ],
        id,
    );
    vec![
        ("union", union),
        ("intersection", intersection),
        ("difference", difference),
    ]
}

fn csg_of(object: &Object) -> &Csg {
    match &object.shape {
        Shape::Csg(c) => c,
        other => panic!("not a CSG: {other:?}"),
    }
}

/// The diffuse colour of material `i`: distinct for every material the tests use, so that a
/// first hit's AOV albedo names its material.
fn palette(i: u32) -> Vec3 {
    Vec3::new(
        0.05 + 0.09 * i as f32,
        1.0 - 0.07 * i as f32,
        0.1 + 0.3 * (i % 3) as f32,
    )
}

/// A scene holding `objects` and twelve materials coloured by [`palette`].
fn scene_with(objects: Vec<Object>) -> Scene {
    let mut scene = common::scene(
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

// ---------------------------------------------------------------------------------------------
// Comparing with the reference

/// A reference hit of a CSG: distance, boundary part, the material of the leaf it lies on.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Hit {
    t: f64,
    part: u32,
    material: u32,
}

/// The f64 reference of one placed CSG, with what every ray looks up computed once.
struct Reference<'a> {
    object: &'a Object,
    /// The material of each leaf in the reference's numbering of parts (`Csg::leaves`).
    materials: Vec<u32>,
    /// The flattened leaves placed in world space.
    leaves: Vec<Object>,
    /// The object's world size: nudges and tolerances scale with it.
    size: f64,
}

impl<'a> Reference<'a> {
    fn new(object: &'a Object, size: f64) -> Reference<'a> {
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

    fn hit(&self, o: DVec3, d: DVec3) -> Option<Hit> {
        let (t, part) = reference::object_hit(self.object, o, d, 0.0, f64::INFINITY)?;
        Some(Hit {
            t,
            part,
            material: self.materials[(part >> 8) as usize],
        })
    }

    /// The outward unit world normal at a hit.
    fn normal(&self, o: DVec3, d: DVec3, hit: &Hit) -> DVec3 {
        reference::world_normal(self.object, o + hit.t * d, hit.part)
    }

    /// (t, normal) for the shared ray makers.
    fn hit_normal(&self, o: DVec3, d: DVec3) -> Option<(f64, DVec3)> {
        self.hit(o, d).map(|h| (h.t, self.normal(o, d, &h)))
    }

    /// The reference hit, or `None` where f32 cannot decide the ray: as for a primitive
    /// (nudging its origin by a tiny fraction of the object's size changes hit versus miss or
    /// moves the hit far), or the nudge moves the hit onto another leaf's material, or the hit
    /// lies within a hair of another leaf's boundary (an edge of the tree).
    fn decide(&self, o: DVec3, d: DVec3) -> Option<Option<Hit>> {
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
fn gpu_material(csg: &Csg, hit: &HitItem) -> Option<u32> {
    csg.flatten()
        .get((hit.primitive >> 8) as usize)
        .map(|l| l.object.material)
}

fn ray_od(ray: &RayItem) -> (DVec3, DVec3) {
    (
        Vec3::from(ray.origin).as_dvec3(),
        Vec3::from(ray.direction).as_dvec3(),
    )
}

/// Every tree untransformed and warped as a whole (`warp()`), each moved to its own place of a
/// `columns × 2` grid with the given spacing: one scene, so that one renderer (one compile of
/// the kernels) serves all six. An untransformed tree keeps the identity transform; its move
/// goes into its children's.
fn placements(spacing: Vec2) -> Vec<(String, Object)> {
    let mut out = Vec::new();
    for (row, (placement, warped)) in [("untransformed", false), ("warped", true)]
        .into_iter()
        .enumerate()
    {
        for (column, (name, tree)) in trees().into_iter().enumerate() {
            let offset = Vec3::new(
                (column as f32 - 1.0) * spacing.x,
                (0.5 - row as f32) * spacing.y,
                0.0,
            );
            let moved = Affine3A::from_translation(offset);
            let mut object = tree;
            if warped {
                object.transform = moved * warp();
            } else if let Shape::Csg(csg) = &mut object.shape {
                for child in &mut csg.children {
                    child.transform = moved * child.transform;
                }
            }
            out.push((format!("{name} {placement}"), object));
        }
    }
    out
}

/// Closest hits of 10 000 rays per tree and placement against the reference: hit or miss, t,
/// and the material of the leaf hit; and the occlusion query's answer. Each ray's tmax keeps
/// it from the other trees.
#[test]
fn closest_hits_match_the_reference() {
    let Some(context) = common::context() else {
        return;
    };
    let configurations = placements(Vec2::new(65.0, 70.0));
    let scene = scene_with(configurations.iter().map(|c| c.1.clone()).collect());
    let mut rng = Rng::seeded(0xc5a1);
    let mut references = Vec::new();
    let mut rays = Vec::new();
    for (k, (_, object)) in configurations.iter().enumerate() {
        let (lo, hi) = scene.object_bounds(k).expect("bounded CSG");
        let size = (hi - lo).length();
        let reference = Reference::new(object, size as f64);
        // Origins lie within 2.5 sizes of the tree's centre, so every hit within 3.
        rays.extend(
            test_rays(&mut rng, RAYS, (lo, hi), |o, d| reference.hit_normal(o, d))
                .into_iter()
                .map(|r| RayItem {
                    tmax: 3.1 * size,
                    ..r
                }),
        );
        references.push(reference);
    }
    let renderer = Renderer::new(&context, &scene, RenderOptions::default()).expect("renderer");
    let hits = renderer.intersect(&rays, false).expect("intersect");
    let occluded = renderer.intersect(&rays, true).expect("any hit");
    common::assert_no_validation_messages(&context);
    let (mut report, mut failures) = (Vec::new(), Vec::new());
    for (k, (name, object)) in configurations.iter().enumerate() {
        let reference = &references[k];
        let program = csg_of(object).flatten();
        let range = k * RAYS..(k + 1) * RAYS;
        let expected = par_map(&rays[range.clone()], |ray| {
            let (o, d) = ray_od(ray);
            reference.decide(o, d)
        });
        let (mut hit_count, mut skipped, mut wrong) = (0usize, 0usize, Vec::new());
        let mut materials = std::collections::BTreeSet::new();
        let queries = rays[range.clone()]
            .iter()
            .zip(&hits[range.clone()])
            .zip(&occluded[range]);
        for (((ray, hit), any), expected) in queries.zip(expected) {
            let Some(expected) = expected else {
                skipped += 1;
                continue;
            };
            // The occlusion query answers whether anything lies before tmax.
            if (any.t >= 0.0) != expected.is_some() {
                wrong.push(format!(
                    "any hit {} vs {:?}: {ray:?}",
                    any.t,
                    expected.map(|h| h.t)
                ));
            }
            match expected {
                None if hit.t < 0.0 => {}
                Some(h) if hit.t >= 0.0 && hit.object == k as u32 => {
                    hit_count += 1;
                    materials.insert(h.material);
                    let material = program
                        .get((hit.primitive >> 8) as usize)
                        .map(|l| l.object.material);
                    if (hit.t as f64 - h.t).abs() > 1e-4 * h.t.max(1.0)
                        || material != Some(h.material)
                    {
                        wrong.push(format!(
                            "t {} vs {}, material {material:?} vs {}: {ray:?}",
                            hit.t, h.t, h.material
                        ));
                    }
                }
                expected => wrong.push(format!(
                    "GPU t {} on object {} vs reference {:?}: {ray:?}",
                    hit.t,
                    hit.object,
                    expected.map(|h| h.t)
                )),
            }
        }
        report.push(format!(
            "{name}: {hit_count} hits on {} materials, {skipped} undecidable, {} wrong",
            materials.len(),
            wrong.len()
        ));
        if !wrong.is_empty() {
            failures.push(format!(
                "{name}: {} of {RAYS} rays disagree with the reference, e.g.\n{}",
                wrong.len(),
                wrong[..wrong.len().min(4)].join("\n")
            ));
        }
        if skipped > UNDECIDABLE_CAP {
            failures.push(format!(
                "{name}: {skipped} undecidable rays (cap {UNDECIDABLE_CAP})"
            ));
        }
        if hit_count < RAYS / 15 {
            failures.push(format!("{name}: only {hit_count} hits"));
        }
        // Every leaf shows on the surface, so every leaf's material must be checked.
        if materials.len() < reference.materials.len() {
            failures.push(format!(
                "{name}: hits on {} of {} leaves' materials",
                materials.len(),
                reference.materials.len()
            ));
        }
    }
    eprintln!("{}", report.join("\n"));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// First-hit normals and albedos (which name the material) of one rendered view of every tree
/// and placement against the reference.
#[test]
fn first_hit_normals_and_materials_match_the_reference() {
    let Some(context) = common::context() else {
        return;
    };
    let configurations = placements(Vec2::new(6.5, 5.0));
    let mut scene = scene_with(configurations.iter().map(|c| c.1.clone()).collect());
    scene.camera.position = Vec3::new(0.0, 1.0, 18.0);
    scene.camera.fov_degrees = 40.0;
    (scene.camera.width, scene.camera.height) = (224, 144);
    let references: Vec<Reference> = configurations
        .iter()
        .enumerate()
        .map(|(k, (_, object))| {
            let (lo, hi) = scene.object_bounds(k).expect("bounded CSG");
            Reference::new(object, (hi - lo).length() as f64)
        })
        .collect();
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
    let pixels: Vec<_> = rays.iter().zip(&aov).collect();
    // Per pixel: None (skipped), or (tree, normal angle if compared, a disagreement).
    let checked = par_map(&pixels, |(ray, pixel)| {
        let (o, d) = ray_od(ray);
        // The tree the pixel sees, if any; pixels that see two are skipped.
        let seen: Vec<usize> = (0..references.len())
            .filter(|&k| references[k].hit(o, d).is_some())
            .collect();
        let k = match seen[..] {
            [] => {
                let hit = pixel.albedo[3] == 1.0;
                return Some((
                    usize::MAX,
                    None,
                    hit.then(|| format!("a hit on nothing: {ray:?}")),
                ));
            }
            [k] => k,
            _ => return None,
        };
        let reference = &references[k];
        let h = reference.decide(o, d)??;
        if pixel.albedo[3] != 1.0 {
            return Some((k, None, Some(format!("a miss vs t {}: {ray:?}", h.t))));
        }
        let albedo = Vec3::new(pixel.albedo[0], pixel.albedo[1], pixel.albedo[2]);
        let wrong = ((albedo - palette(h.material)).abs().max_element() > 1e-4).then(|| {
            format!(
                "albedo {albedo} vs material {} ({}) at t {}: {ray:?}",
                h.material,
                palette(h.material),
                h.t
            )
        });
        // Near a cone's apex the normal turns faster than f32 can place the hit.
        let n = reference.normal(o, d, &h);
        let (u, _) = d.normalize().any_orthonormal_pair();
        let nudged = reference.hit_normal(o + 2e-5 * reference.size * u, d);
        if nudged.is_none_or(|(_, m)| angle(m, n) > 2e-4) {
            return Some((k, None, wrong));
        }
        let facing = if n.dot(d) > 0.0 { -n } else { n };
        let gpu = Vec3::new(
            pixel.normal_depth[0],
            pixel.normal_depth[1],
            pixel.normal_depth[2],
        );
        Some((k, Some(angle(gpu.as_dvec3().normalize(), facing)), wrong))
    });
    let mut failures = Vec::new();
    let wrong: Vec<&String> = checked
        .iter()
        .flatten()
        .filter_map(|c| c.2.as_ref())
        .collect();
    if !wrong.is_empty() {
        failures.push(format!(
            "{} pixels disagree on hit or material, e.g.\n{:?}",
            wrong.len(),
            &wrong[..wrong.len().min(4)]
        ));
    }
    for (k, (name, _)) in configurations.iter().enumerate() {
        let angles: Vec<f64> = checked
            .iter()
            .flatten()
            .filter(|c| c.0 == k)
            .filter_map(|c| c.1)
            .collect();
        let worst = angles.iter().copied().fold(0.0, f64::max);
        if angles.len() < 150 {
            failures.push(format!("{name}: only {} pixels compared", angles.len()));
        }
        if worst > 1e-3 {
            failures.push(format!("{name}: a normal is {worst} rad off the reference"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// The postfix program

/// Whether the point at `t` of the object-space line lies inside one primitive leaf (object
/// space of the CSG, the leaf placed by its transform), by the leaf's own geometry: the side
/// of a plane, the sign of an unbounded quadric, else the parity of the leaf's crossings
/// before `t`.
fn leaf_inside(leaf: &Object, o: DVec3, d: DVec3, t: f64) -> bool {
    let inverse = glam::Mat4::from(leaf.transform).as_dmat4().inverse();
    let (lo, ld) = (inverse.transform_point3(o), inverse.transform_vector3(d));
    let p = lo + t * ld;
    match &leaf.shape {
        Shape::Plane(k) => k.normal.as_dvec3().dot(p - k.point.as_dvec3()) < 0.0,
        Shape::Quadric(q) => q.implicit(p) < 0.0,
        shape => shape.crossings(lo, ld).iter().filter(|c| c.t < t).count() % 2 == 1,
    }
}

/// The kernels' program (`Csg::flatten`, evaluated by `Csg::evaluate` on each leaf's inside
/// state) against the reference's intervals (Roth's combination, inside where an odd number of
/// the CSG's crossings lie before the point), at 20 000 points on random lines per tree. A
/// program with every operation replaced by a union must disagree, so the comparison can fail.
#[test]
fn postfix_program_agrees_with_the_intervals() {
    let mut rng = Rng::seeded(0x9057);
    for (name, tree) in trees() {
        let csg = csg_of(&tree);
        let program = csg.flatten();
        let all_unions: Vec<_> = program
            .iter()
            .map(|l| luch::shape::csg::Leaf {
                ops: vec![Operation::Union; l.ops.len()],
                ..l.clone()
            })
            .collect();
        let (lo, hi) = csg.bounds().expect("bounded tree");
        let (mut inside, mut compared, mut wrong, mut union_wrong) = (0, 0, Vec::new(), 0);
        while compared < 20_000 {
            let o = rng.in_box(lo, hi).as_dvec3();
            let d = rng.direction().as_dvec3();
            let crossings = csg.crossings(o, d);
            for _ in 0..10 {
                let t = rng.range(-3.0, 3.0) as f64;
                // The point must not lie on any leaf's boundary (nor the result's).
                let near_boundary = program.iter().any(|l| {
                    let inverse = glam::Mat4::from(l.object.transform).as_dmat4().inverse();
                    let (lo, ld) = (inverse.transform_point3(o), inverse.transform_vector3(d));
                    let on_plane = match &l.object.shape {
                        Shape::Plane(k) => {
                            (k.normal.as_dvec3().dot(lo + t * ld - k.point.as_dvec3())).abs() < 1e-7
                        }
                        Shape::Quadric(q) => q.implicit(lo + t * ld).abs() < 1e-7,
                        _ => false,
                    };
                    on_plane
                        || l.object
                            .shape
                            .crossings(lo, ld)
                            .iter()
                            .any(|c| (c.t - t).abs() < 1e-7)
                });
                if near_boundary || crossings.iter().any(|c| (c.t - t).abs() < 1e-7) {
                    continue;
                }
                let expected = crossings.iter().filter(|c| c.t < t).count() % 2 == 1;
                let bits: Vec<bool> = program
                    .iter()
                    .map(|l| leaf_inside(&l.object, o, d, t))
                    .collect();
                compared += 1;
                inside += expected as usize;
                if Csg::evaluate(&program, &bits) != expected {
                    wrong.push(format!("{o} + {t}·{d}: bits {bits:?}, expected {expected}"));
                }
                union_wrong += (Csg::evaluate(&all_unions, &bits) != expected) as usize;
            }
        }
        assert!(
            wrong.is_empty(),
            "{name}: the program disagrees with the intervals at {} of {compared} points, e.g.\n{}",
            wrong.len(),
            wrong[..wrong.len().min(4)].join("\n")
        );
        assert!(
            inside > 1000 && compared - inside > 1000,
            "{name}: {inside} of {compared} points inside"
        );
        assert!(
            union_wrong > 100,
            "{name}: a program of unions only disagrees at only {union_wrong} points"
        );
        assert!(
            Csg::stack_depth(&program) <= luch::shape::csg::MAX_STACK,
            "{name}: program too deep"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// The die

const DIE_HOLE: f32 = 0.5;
const DIE_SPHERE: f32 = 1.35;

/// (box ∩ sphere) − three cylinders along x, y and z: box material 1, sphere 2, the holes 3, 4
/// and 5.
fn die() -> Object {
    let v = Vec3::new;
    let id = Affine3A::IDENTITY;
    node(
        Operation::Difference,
        vec![
            node(
                Operation::Intersection,
                vec![
                    leaf(cuboid(Vec3::splat(-1.0), Vec3::splat(1.0)), id, 1),
                    leaf(sphere(Vec3::ZERO, DIE_SPHERE), id, 2),
                ],
                id,
            ),
            leaf(
                cylinder(v(-1.5, 0.0, 0.0), v(1.5, 0.0, 0.0), DIE_HOLE),
                id,
                3,
            ),
            leaf(
                cylinder(v(0.0, -1.5, 0.0), v(0.0, 1.5, 0.0), DIE_HOLE),
                id,
                4,
            ),
            leaf(
                cylinder(v(0.0, 0.0, -1.5), v(0.0, 0.0, 1.5), DIE_HOLE),
                id,
                5,
            ),
        ],
        id,
    )
}

/// An analytic hit: t, material, outward normal.
type Expected = (f32, u32, DVec3);

/// Rays with analytic answers: down each hole's axis and parallel to it inside the hole (they
/// pass through), onto each face off the holes (the face, the box's material), onto a rounded
/// corner (the sphere), and from inside each hole out onto its wall (at the hole's radius, its
/// material, the normal pointing back into the hole).
#[test]
fn die_has_its_holes_faces_and_corners() {
    let Some(context) = common::context() else {
        return;
    };
    let object = die();
    let csg = csg_of(&object).clone();
    let scene = scene_with(vec![object.clone()]);
    let die_reference = Reference::new(&object, 3.5);
    let mut rng = Rng::seeded(0xd1e);
    let mut cases: Vec<(RayItem, Option<Expected>)> = Vec::new();
    for axis in 0..3 {
        let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
        for sign in [1.0f32, -1.0] {
            let mut d = Vec3::ZERO;
            d[axis] = -sign;
            for _ in 0..50 {
                // Down the hole: on its axis, or anywhere well inside its radius.
                let mut o = Vec3::ZERO;
                o[axis] = 5.0 * sign;
                let r = rng.range(0.0, 0.8 * DIE_HOLE);
                let phi = rng.range(0.0, std::f32::consts::TAU);
                o[a1] = r * phi.cos();
                o[a2] = r * phi.sin();
                cases.push((RayItem::new(o.to_array(), d.to_array()), None));
                // Onto the face, off the hole and inside the sphere.
                let r = rng.range(
                    1.1 * DIE_HOLE,
                    0.95 * (DIE_SPHERE * DIE_SPHERE - 1.0).sqrt(),
                );
                o[a1] = r * phi.cos();
                o[a2] = r * phi.sin();
                let mut n = DVec3::ZERO;
                n[axis] = sign as f64;
                cases.push((RayItem::new(o.to_array(), d.to_array()), Some((4.0, 1, n))));
                // Onto the rounded corner: inside the box's outline, outside the sphere's.
                let c = rng.range(0.75, 0.93);
                let s = if rng.below(2) == 0 { 1.0 } else { -1.0 };
                let s2 = if rng.below(2) == 0 { 1.0 } else { -1.0 };
                o[a1] = s * c;
                o[a2] = s2 * c;
                let along = ((DIE_SPHERE as f64).powi(2) - 2.0 * (c as f64).powi(2)).sqrt();
                let mut p = o.as_dvec3();
                p[axis] = along * sign as f64;
                cases.push((
                    RayItem::new(o.to_array(), d.to_array()),
                    Some(((5.0 - along) as f32, 2, p / p.length())),
                ));
            }
        }
        // From inside the hole, across the axis, onto the wall: the hole's material and its
        // cylinder's normal flipped, toward the axis.
        for _ in 0..100 {
            let mut o = Vec3::ZERO;
            o[axis] = rng.range(0.6, 0.95) * if rng.below(2) == 0 { 1.0 } else { -1.0 };
            let phi = rng.range(0.0, std::f32::consts::TAU);
            let mut d = Vec3::ZERO;
            d[a1] = phi.cos();
            d[a2] = phi.sin();
            let mut inward = DVec3::ZERO;
            inward[a1] = -d[a1] as f64;
            inward[a2] = -d[a2] as f64;
            cases.push((
                RayItem::new(o.to_array(), d.to_array()),
                Some((DIE_HOLE, 3 + axis as u32, inward)),
            ));
        }
    }
    let rays: Vec<RayItem> = cases.iter().map(|c| c.0).collect();
    let renderer = Renderer::new(&context, &scene, RenderOptions::default()).expect("renderer");
    let hits = renderer.intersect(&rays, false).expect("intersect");
    common::assert_no_validation_messages(&context);
    let mut wrong = Vec::new();
    for ((ray, expected), hit) in cases.iter().zip(&hits) {
        let o = Vec3::from(ray.origin).as_dvec3();
        let d = Vec3::from(ray.direction).as_dvec3();
        // The reference must give the analytic answer too, normal included.
        let reference = die_reference.hit(o, d);
        match (expected, reference) {
            (None, None) => {}
            (Some((t, material, n)), Some(h))
                if (h.t - *t as f64).abs() < 1e-6
                    && h.material == *material
                    && angle(die_reference.normal(o, d, &h), *n) < 1e-7 => {}
            _ => panic!("the reference gives {reference:?} for {ray:?}, expected {expected:?}"),
        }
        let got = (hit.t >= 0.0).then(|| (hit.t, gpu_material(&csg, hit)));
        let ok = match (expected, got) {
            (None, None) => true,
            (Some((t, material, _)), Some((gt, gm))) => {
                (gt - t).abs() < 1e-4 * t.max(1.0) && gm == Some(*material)
            }
            _ => false,
        };
        if !ok {
            wrong.push(format!(
                "{ray:?}: GPU (t, material) {got:?}, expected {expected:?}"
            ));
        }
    }
    assert!(
        wrong.is_empty(),
        "{} of {} die rays wrong, e.g.\n{}",
        wrong.len(),
        cases.len(),
        wrong[..wrong.len().min(6)].join("\n")
    );
}

/// A two-coloured wall behind the glass: red above y = 0, blue below, at z = −3.
const WALL: &str = r#"
    background = [0, 1, 0]
    ambient = [1, 1, 1]
    [render]
    max_depth = 10
    [camera]
    position = [2.6, 2.2, 5]
    look_at = [0, 0, 0]
    fov = 40
    width = 80
    height = 80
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

fn material_index(scene: &Scene, name: &str) -> u32 {
    scene
        .material_names
        .iter()
        .position(|n| n == name)
        .expect("material") as u32
}

/// Compares each pixel of a render of `scene` (clear glass objects, the rest flat-coloured
/// ambient walls) with the f64 path of its camera ray; returns (pixels compared, pixels whose
/// camera ray first enters the last object through a flipped boundary part). Paths the
/// reference cannot decide, or that a tiny tilt ends elsewhere, are skipped.
fn compare_with_traced_paths(scene: &Scene, name: &str) -> (usize, usize) {
    let Some(context) = common::context() else {
        return (0, 0);
    };
    let renderer = Renderer::new(&context, scene, RenderOptions::default()).expect("renderer");
    let frame = renderer.render().expect("render");
    let rays = renderer.camera_rays().expect("camera rays");
    common::assert_no_validation_messages(&context);
    let depth = scene.render.max_depth;
    let last = scene.objects.len() - 1;
    let is_glass = |i: usize| i == last;
    let (mut compared, mut flipped, mut wrong) = (0, 0, Vec::new());
    for (ray, film) in rays.iter().zip(&frame.film) {
        let o = Vec3::from(ray.origin).as_dvec3();
        let d = Vec3::from(ray.direction).as_dvec3();
        let Some(path) = optics::trace(scene, o, d, 1.5, depth, is_glass) else {
            continue;
        };
        let (u, w) = d.any_orthonormal_pair();
        if [u, -u, w, -w].iter().any(|n| {
            optics::trace(scene, o, (d + 2e-5 * *n).normalize(), 1.5, depth, is_glass) != Some(path)
        }) {
            continue;
        }
        compared += 1;
        if let Some((_, part)) =
            reference::object_hit(&scene.objects[last], o, d, 0.0, f64::INFINITY)
        {
            // A CSG's part: the first hit's is flipped where the ray enters a subtracted child.
            flipped +=
                (matches!(scene.objects[last].shape, Shape::Csg(_)) && part & FLIP != 0) as usize;
        }
        let expected = match path.end {
            End::Background => scene.background,
            End::Exhausted => Vec3::ZERO,
            End::Object(i) => scene.materials[scene.objects[i].material as usize].color,
        };
        if (Vec3::from(*film) - expected).abs().max_element() > 1e-3 {
            wrong.push(format!("{film:?} vs {expected} ({path:?}) for {ray:?}"));
        }
    }
    assert!(
        wrong.len() * 1000 <= compared,
        "{name}: {} of {compared} pixels differ from the traced path, e.g.\n{}",
        wrong.len(),
        wrong[..wrong.len().min(4)].join("\n")
    );
    (compared, flipped)
}

/// The die in clear glass before the two-coloured wall, pixel by pixel against the f64 path:
/// rays that enter the glass through a hole's wall refract by its flipped normal (with the
/// cylinder's own normal they would be taken as leaving the glass, and bend the other way).
#[test]
fn glass_die_refracts_as_snells_law_says() {
    let mut scene = common::scene(WALL);
    let glass = material_index(&scene, "glass");
    let die = die();
    let Shape::Csg(mut csg) = die.shape else {
        unreachable!()
    };
    fn set_material(csg: &mut Csg, material: u32) {
        for c in &mut csg.children {
            c.material = material;
            if let Shape::Csg(inner) = &mut c.shape {
                set_material(inner, material);
            }
        }
    }
    set_material(&mut csg, glass);
    scene.objects.push(Object {
        shape: Shape::Csg(csg),
        transform: place(Vec3::ONE, Vec3::new(1.0, -1.0, 0.0), 0.3, Vec3::ZERO),
        material: glass,
    });
    let (compared, through_hole_walls) = compare_with_traced_paths(&scene, "glass die");
    if compared == 0 && !common::in_ci() {
        return;
    }
    assert!(compared > 3000, "only {compared} pixels compared");
    assert!(
        through_hole_walls > 100,
        "only {through_hole_walls} compared rays enter the glass through a hole's wall"
    );
}

// ---------------------------------------------------------------------------------------------
// A cut face

/// A box minus a sphere on its corner: the hollow the sphere leaves shows the sphere's
/// material, the rest the box's, pixel by pixel as the reference says, under a transform.
#[test]
fn cut_face_shows_the_subtracted_childs_material() {
    let Some(context) = common::context() else {
        return;
    };
    let id = Affine3A::IDENTITY;
    let object = node(
        Operation::Difference,
        vec![
            leaf(cuboid(Vec3::splat(-1.0), Vec3::splat(1.0)), id, 1),
            leaf(sphere(Vec3::new(0.7, 0.8, 0.9), 1.0), id, 2),
        ],
        place(Vec3::new(1.2, 1.0, 0.8), Vec3::Y, 0.3, Vec3::ZERO),
    );
    let mut scene = scene_with(vec![object.clone()]);
    scene.camera.position = Vec3::new(3.0, 3.5, 5.0);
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
    let reference = Reference::new(&object, 3.0);
    let (mut box_pixels, mut cut_pixels, mut wrong) = (0, 0, Vec::new());
    for (ray, pixel) in rays.iter().zip(&aov) {
        let (o, d) = ray_od(ray);
        let Some(Some(h)) = reference.decide(o, d) else {
            continue;
        };
        let albedo = Vec3::new(pixel.albedo[0], pixel.albedo[1], pixel.albedo[2]);
        match h.material {
            1 => box_pixels += 1,
            _ => cut_pixels += 1,
        }
        if pixel.albedo[3] != 1.0 || (albedo - palette(h.material)).abs().max_element() > 1e-4 {
            wrong.push(format!(
                "albedo {albedo} vs material {}'s {}: {ray:?}",
                h.material,
                palette(h.material)
            ));
        }
    }
    assert!(
        box_pixels > 500 && cut_pixels > 300,
        "{box_pixels} box and {cut_pixels} cut-face pixels"
    );
    assert!(
        wrong.is_empty(),
        "{} pixels show the wrong material, e.g.\n{}",
        wrong.len(),
        wrong[..wrong.len().min(4)].join("\n")
    );
}

// ---------------------------------------------------------------------------------------------
// A lens

/// The biconvex lens: the intersection of two spheres of radius R whose surfaces meet the z axis
/// at ±d/2, so light travelling along −z meets R₁ = R, then R₂ = −R.
const LENS_R: f64 = 2.0;
const LENS_D: f64 = 0.5;
const LENS_IOR: f64 = 1.5;

fn lens(material: u32) -> Object {
    let c = (LENS_R - LENS_D / 2.0) as f32;
    let r = LENS_R as f32;
    node(
        Operation::Intersection,
        vec![
            leaf(
                sphere(Vec3::new(0.0, 0.0, -c), r),
                Affine3A::IDENTITY,
                material,
            ),
            leaf(
                sphere(Vec3::new(0.0, 0.0, c), r),
                Affine3A::IDENTITY,
                material,
            ),
        ],
        Affine3A::IDENTITY,
    )
}

/// Thick-lens focal length 1/f = (n−1)[1/R₁ − 1/R₂ + (n−1)d/(n R₁ R₂)], and the distance of
/// the principal planes inside the vertices, f(n−1)d/(n R) for this symmetric lens.
fn thick_lens() -> (f64, f64) {
    let (n, r1, r2, d) = (LENS_IOR, LENS_R, -LENS_R, LENS_D);
    let f = 1.0 / ((n - 1.0) * (1.0 / r1 - 1.0 / r2 + (n - 1.0) * d / (n * r1 * r2)));
    (f, f * (n - 1.0) * d / (n * LENS_R))
}

/// A paraxial ray parallel to the axis, traced through the lens in f64 with the reference's
/// hits and normals, crosses the axis at the back focal point the formula gives; with the index
/// 2 % higher it would miss it by 2 ‰ of f — far beyond the tolerance.
#[test]
fn lens_focuses_paraxial_rays_where_the_thick_lens_formula_says() {
    let object = lens(0);
    let (f, principal) = thick_lens();
    let back_focal_distance = f - principal;
    let crossing = |ior: f64| {
        let (mut o, mut d) = (DVec3::new(1e-3, 0.0, 5.0), DVec3::NEG_Z);
        for entering in [true, false] {
            let (t, part) =
                reference::object_hit(&object, o, d, 1e-9, f64::INFINITY).expect("lens hit");
            let p = o + t * d;
            let n = reference::world_normal(&object, p, part);
            let (facing, eta) = if entering { (n, 1.0 / ior) } else { (-n, ior) };
            d = optics::refract(d, facing, eta)
                .expect("refracts")
                .normalize();
            o = p;
        }
        // Where the emerging ray meets x = 0, measured from the back vertex at z = −d/2.
        let t = -o.x / d.x;
        -LENS_D / 2.0 - (o + t * d).z
    };
    let measured = crossing(LENS_IOR);
    assert!(
        (measured - back_focal_distance).abs() < 1e-5 * f,
        "back focal distance {measured}, thick-lens formula {back_focal_distance}"
    );
    let wrong_index = crossing(LENS_IOR * 1.02);
    assert!((wrong_index - back_focal_distance).abs() > 2e-2 * f);
}

/// The GPU's lens: with the camera at the front focal point the thick-lens formula gives, rays
/// leave the lens parallel, so a bright disk of radius ρ behind it looks the same size however
/// far away it is. Paraxially its angular radius is α = ρ / (u + L(1 − u/f)) for a camera u
/// before the front principal plane and the disk L behind the back one: renders at two L give
/// f = u / (1 − ρ·Δ(1/α)/ΔL). Every pixel is also compared with its f64 refracted path.
#[test]
fn lens_focal_length_measured_on_the_gpu_matches_the_formula() {
    let Some(context) = common::context() else {
        return;
    };
    const RHO: f64 = 0.12;
    const PIXELS: u32 = 96;
    const FOV: f64 = 10.0;
    let (f, principal) = thick_lens();
    // Camera to the front principal plane: f.
    let camera_z = LENS_D / 2.0 + f - principal;
    let mut inverse_alpha = Vec::new();
    let distances = [2.0, 20.0];
    for &l in &distances {
        let mut scene = common::scene(&format!(
            r#"
            background = [0, 0, 0]
            ambient = [1, 1, 1]
            [render]
            max_depth = 4
            [camera]
            position = [0, 0, {camera_z}]
            look_at = [0, 0, 0]
            fov = {FOV}
            width = {PIXELS}
            height = {PIXELS}
            [materials.glass]
            ambient = 0.0
            diffuse = 0.0
            transmissivity = 1.0
            ior = {LENS_IOR}
            [materials.spot]
            ambient = 1.0
            diffuse = 0.0
            color = [1, 1, 1]
            "#
        ));
        let glass = material_index(&scene, "glass");
        let spot = material_index(&scene, "spot");
        // L is measured from the back principal plane, `principal` inside the back vertex.
        let z = -(LENS_D / 2.0 - principal + l);
        scene.objects = vec![
            Object::new(
                Shape::Disk(Disk {
                    center: Vec3::new(0.0, 0.0, z as f32),
                    normal: Vec3::Z,
                    radius: RHO as f32,
                    hole_radius: 0.0,
                }),
                spot,
            ),
            Object {
                material: glass,
                ..lens(glass)
            },
        ];
        let renderer = Renderer::new(&context, &scene, RenderOptions::default()).expect("renderer");
        let frame = renderer.render().expect("render");
        let rays = renderer.camera_rays().expect("camera rays");
        common::assert_no_validation_messages(&context);
        let (mut lit, mut wrong, mut compared) = (0usize, Vec::new(), 0usize);
        for (ray, film) in rays.iter().zip(&frame.film) {
            let bright = film[0] > 0.5;
            lit += bright as usize;
            let o = Vec3::from(ray.origin).as_dvec3();
            let d = Vec3::from(ray.direction).as_dvec3();
            let Some(path) = optics::trace(&scene, o, d, LENS_IOR, 4, |i| i == 1) else {
                continue;
            };
            // The spot's edge may fall either way in f32.
            let (u, w) = d.any_orthonormal_pair();
            if [u, -u, w, -w].iter().any(|n| {
                optics::trace(&scene, o, (d + 2e-5 * *n).normalize(), LENS_IOR, 4, |i| {
                    i == 1
                }) != Some(path)
            }) {
                continue;
            }
            compared += 1;
            if bright != (path.end == End::Object(0)) {
                wrong.push(format!("{film:?} vs {path:?} for {ray:?}"));
            }
        }
        assert!(
            wrong.len() * 1000 <= compared,
            "disk at L = {l}: {} of {compared} pixels differ from the traced path, e.g.\n{}",
            wrong.len(),
            wrong[..wrong.len().min(4)].join("\n")
        );
        // The spot's image on the image plane (at distance 1) is a disk of radius tan α.
        let pixel = 2.0 * (FOV / 2.0).to_radians().tan() / PIXELS as f64;
        let tan_alpha = (lit as f64 / std::f64::consts::PI).sqrt() * pixel;
        assert!(lit > 1000, "the spot covers only {lit} pixels at L = {l}");
        inverse_alpha.push(1.0 / tan_alpha.atan());
    }
    let slope = (inverse_alpha[1] - inverse_alpha[0]) / (distances[1] - distances[0]);
    let measured = f / (1.0 - RHO * slope);
    eprintln!("focal length: measured {measured}, thick-lens formula {f}");
    // Set on lavapipe: pixel counting and the lens's spherical aberration at the spot's height
    // hold the measurement to about 0.3 %; rendered with an index of 1.47 instead of 1.5 the lens
    // measures 2.209 (its formula: 2.216), 6 % off.
    assert!(
        (measured - f).abs() < 1e-2 * f,
        "focal length measured {measured}, thick-lens formula {f} (1/α at L = {distances:?}: \
         {inverse_alpha:?})"
    );
}

// ---------------------------------------------------------------------------------------------
// Filtered shadows

/// A glass union of two overlapping spheres (kt·Ot = 0.5) over a lit floor: a shadow ray
/// through both spheres' overlap crosses the union's boundary twice, so the floor there gets
/// 0.5² of its light, not the 0.5⁴ that four sphere surfaces would give. Each floor pixel's
/// light is compared with the unshadowed render times 0.5ⁿ, n the shadow ray's crossings of
/// the union in the reference; the two spheres as separate objects give 0.5⁴ there instead.
#[test]
fn filtered_shadow_of_a_glass_union_counts_its_boundary_only() {
    let Some(context) = common::context() else {
        return;
    };
    let base = common::scene(
        r#"
        ambient = [0, 0, 0]
        [camera]
        position = [2.5, 1.2, 0]
        look_at = [0, 0, 0]
        fov = 30
        width = 96
        height = 64
        [materials.floor]
        ambient = 0.0
        diffuse = 1.0
        [materials.glass]
        ambient = 0.0
        diffuse = 0.0
        transmissivity = 0.5
        ior = 1.0
        [[lights]]
        position = [0, 10, 0]
        [[objects]]
        type = "box"
        min = [-6, -1, -6]
        max = [6, 0, 6]
        material = "floor"
        "#,
    );
    let glass = material_index(&base, "glass");
    let spheres = [
        sphere(Vec3::new(-0.35, 3.0, 0.0), 0.6),
        sphere(Vec3::new(0.35, 3.0, 0.0), 0.6),
    ];
    let union = node(
        Operation::Union,
        spheres
            .iter()
            .map(|s| leaf(s.clone(), Affine3A::IDENTITY, glass))
            .collect(),
        Affine3A::IDENTITY,
    );
    let mut rays = Vec::new();
    let mut with = |objects: Vec<Object>| {
        let mut scene = base.clone();
        scene.objects.extend(objects);
        let renderer = Renderer::new(&context, &scene, RenderOptions::default()).expect("renderer");
        let frame = renderer.render().expect("render");
        rays = renderer.camera_rays().expect("camera rays");
        common::assert_no_validation_messages(&context);
        frame.film
    };
    let unshadowed = with(vec![]);
    let shadowed = with(vec![Object {
        material: glass,
        ..union.clone()
    }]);
    let separate = with(
        spheres
            .iter()
            .map(|s| Object::new(s.clone(), glass))
            .collect(),
    );
    let light = base.lights[0].position.as_dvec3();
    let (mut overlap, mut wrong, mut separate_matches) = (0, Vec::new(), 0);
    for (i, ray) in rays.iter().enumerate() {
        let o = Vec3::from(ray.origin).as_dvec3();
        let d = Vec3::from(ray.direction).as_dvec3();
        let Some((t, _)) = reference::object_hit(&base.objects[0], o, d, 0.0, f64::INFINITY) else {
            continue;
        };
        let p = o + t * d;
        // Crossings of the shadow segment p → light (t in (0, 1)), and whether a nudge of the
        // floor point changes them (a shadow ray grazing a sphere).
        let count = |object: &Object, p: DVec3| {
            reference::object_crossings(object, p, light - p)
                .iter()
                .filter(|c| c.t > 0.0 && c.t < 1.0)
                .count()
        };
        let n = count(&union, p);
        if [DVec3::X, DVec3::Z, DVec3::NEG_X, DVec3::NEG_Z]
            .iter()
            .any(|&e| count(&union, p + 2e-4 * e) != n)
        {
            continue;
        }
        let through_both = spheres
            .iter()
            .all(|s| count(&Object::new(s.clone(), glass), p) == 2);
        overlap += through_both as usize;
        let lit = Vec3::from(unshadowed[i]);
        let expected = lit * 0.5f32.powi(n as i32);
        if (Vec3::from(shadowed[i]) - expected).abs().max_element()
            > 1e-4 + 1e-3 * lit.max_element()
        {
            wrong.push(format!(
                "{:?} vs {expected} ({n} crossings) for {ray:?}",
                shadowed[i]
            ));
        }
        if through_both {
            let fourth = lit * 0.5f32.powi(4);
            separate_matches += ((Vec3::from(separate[i]) - fourth).abs().max_element()
                <= 1e-4 + 1e-3 * lit.max_element()) as usize;
        }
    }
    assert!(
        overlap > 100,
        "only {overlap} floor pixels are shadowed through both spheres"
    );
    assert!(
        wrong.is_empty(),
        "{} floor pixels get the wrong light through the glass union, e.g.\n{}",
        wrong.len(),
        wrong[..wrong.len().min(4)].join("\n")
    );
    // The same pixels under two separate spheres are filtered four times: the check above
    // tells the two apart.
    assert_eq!(
        separate_matches, overlap,
        "separate spheres: only {separate_matches} of {overlap} overlap pixels filtered 0.5⁴"
    );
}
