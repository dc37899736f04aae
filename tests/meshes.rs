//! Meshes through the uniform grids on the GPU against CPU brute force (f64, every triangle):
//! the Stanford bunny, the 47 794-triangle dragon and random triangle soups, 100 000+ rays each
//! (random, axis-parallel, grazing and starting inside the grid); any-hit against closest hit;
//! instanced meshes; and the bunny's silhouette against a CPU reference mask.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Affine3A, DVec3, Quat, Vec3};
use luch::accel::{AccelChoice, AccelKind};
use luch::gpu::{HitItem, RayItem, T_INFINITY};
use luch::reference;
use luch::render::{RenderOptions, Renderer};
use luch::scene::{Mesh, Object, Scene, Shape};
use luch::shape::{Sphere, Triangle};

use luch::rng::Rng;

const RAYS: usize = 100_000;

fn data(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// A scene holding the given objects over `meshes`, with a camera that is never used.
fn scene_of(meshes: Vec<Arc<Mesh>>, objects: Vec<Object>) -> Scene {
    let mut scene =
        common::scene("[camera]\nposition = [0, 0, 50]\nlook_at = [0, 0, 0]\n[materials.m]\n");
    scene.meshes = meshes;
    scene.objects = objects;
    scene
}

fn mesh_object(mesh: u32, transform: Affine3A) -> Object {
    Object {
        shape: Shape::Mesh {
            mesh,
            use_mesh_materials: false,
        },
        transform,
        material: 0,
        motion: None,
    }
}

/// CPU brute force, sped up only by skipping chunks of 64 triangles whose (padded) bounds the
/// ray misses: every triangle the ray could hit is still tested, in f64.
struct BruteForce<'a> {
    scene: &'a Scene,
    chunks: Vec<Vec<(DVec3, DVec3)>>,
}

impl<'a> BruteForce<'a> {
    fn new(scene: &'a Scene) -> Self {
        let chunks = scene
            .meshes
            .iter()
            .map(|m| {
                m.triangles
                    .chunks(64)
                    .map(|c| {
                        let mut lo = DVec3::splat(f64::INFINITY);
                        let mut hi = DVec3::splat(f64::NEG_INFINITY);
                        for t in c {
                            for &i in t {
                                let p = m.positions[i as usize].as_dvec3();
                                lo = lo.min(p);
                                hi = hi.max(p);
                            }
                        }
                        let pad = (hi - lo).max_element() * 1e-6 + 1e-12;
                        (lo - pad, hi + pad)
                    })
                    .collect()
            })
            .collect();
        BruteForce { scene, chunks }
    }

    /// The closest hit of every ray, on every core.
    fn closest_all(&self, rays: &[RayItem]) -> Vec<Option<reference::SceneHit>> {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        let chunk = rays.len().div_ceil(threads).max(1);
        std::thread::scope(|scope| {
            let workers: Vec<_> = rays
                .chunks(chunk)
                .map(|part| {
                    scope.spawn(move || {
                        part.iter()
                            .map(|ray| {
                                let o = Vec3::from(ray.origin).as_dvec3();
                                let d = Vec3::from(ray.direction).as_dvec3();
                                self.closest(o, d, ray.tmax as f64)
                            })
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            workers
                .into_iter()
                .flat_map(|w| w.join().expect("brute force"))
                .collect()
        })
    }

    fn closest(&self, o: DVec3, d: DVec3, tmax: f64) -> Option<reference::SceneHit> {
        let mut best: Option<reference::SceneHit> = None;
        for (i, object) in self.scene.objects.iter().enumerate() {
            let transform = object.transform;
            let Shape::Mesh { mesh, .. } = object.shape else {
                let single = Scene {
                    objects: vec![object.clone()],
                    ..self.scene.clone()
                };
                if let Some(mut h) =
                    reference::scene_closest_hit(&single, o, d, best.map_or(tmax, |b| b.t))
                {
                    h.object = i;
                    best = Some(h);
                }
                continue;
            };
            let m = &self.scene.meshes[mesh as usize];
            let inverse = glam::Mat4::from(transform).as_dmat4().inverse();
            let lo = inverse.transform_point3(o);
            let ld = inverse.transform_vector3(d);
            for (c, &(blo, bhi)) in self.chunks[mesh as usize].iter().enumerate() {
                let limit = best.map_or(tmax, |b| b.t);
                if !slab(lo, ld, blo, bhi, limit) {
                    continue;
                }
                for (k, tri) in m.triangles.iter().enumerate().skip(c * 64).take(64) {
                    let limit = best.map_or(tmax, |b| b.t);
                    let v = tri.map(|idx| m.positions[idx as usize].as_dvec3());
                    if let Some((t, u, w)) = reference::intersect_triangle(lo, ld, v, 0.0, limit) {
                        best = Some(reference::SceneHit {
                            object: i,
                            primitive: k,
                            t,
                            u,
                            v: w,
                        });
                    }
                }
            }
        }
        best
    }
}

fn slab(o: DVec3, d: DVec3, lo: DVec3, hi: DVec3, tmax: f64) -> bool {
    let (mut t0, mut t1) = (0.0f64, tmax);
    for a in 0..3 {
        if d[a] == 0.0 {
            if o[a] < lo[a] || o[a] > hi[a] {
                return false;
            }
        } else {
            let (n, f) = ((lo[a] - o[a]) / d[a], (hi[a] - o[a]) / d[a]);
            t0 = t0.max(n.min(f));
            t1 = t1.min(n.max(f));
        }
    }
    t0 <= t1
}

/// Random, axis-parallel, grazing and inside rays around `lo..hi` (world space).
fn rays_for(scene: &Scene, rng: &mut Rng, lo: Vec3, hi: Vec3, n: usize) -> Vec<RayItem> {
    let size = hi - lo;
    let center = (lo + hi) * 0.5;
    let mesh = &scene.meshes[0];
    let transform = scene.objects[0].transform;
    (0..n)
        .map(|i| {
            let inside = lo
                + size
                    * Vec3::new(
                        rng.range(0.0, 1.0),
                        rng.range(0.0, 1.0),
                        rng.range(0.0, 1.0),
                    );
            let outside = center + size * rng.vec3(-1.5, 1.5);
            let (origin, direction) = match i % 6 {
                // Axis-parallel, from outside or inside.
                0 | 1 => {
                    let mut d = Vec3::ZERO;
                    d[(i / 6) % 3] = if (i / 18) % 2 == 0 { 1.0 } else { -1.0 };
                    (if i % 6 == 0 { outside } else { inside }, d)
                }
                // Starting inside the grid.
                2 => (inside, rng.vec3(-1.0, 1.0)),
                // Grazing: along a random triangle's plane, through a point on one of its edges.
                3 => {
                    let t = mesh.triangles[(rng.next_u64() % mesh.triangles.len() as u64) as usize];
                    let [a, b, c] =
                        t.map(|k| transform.transform_point3(mesh.positions[k as usize]));
                    let n = (b - a).cross(c - a).normalize_or_zero();
                    let on_edge = a + (b - a) * rng.range(0.0, 1.0);
                    let along = ((c - a) + n * rng.range(-1e-3, 1e-3)).normalize_or(Vec3::X);
                    (on_edge - along * size.max_element(), along)
                }
                // Random, unnormalised directions of any length.
                _ => (outside, (inside - outside) * rng.range(0.2, 3.0)),
            };
            let direction = if direction == Vec3::ZERO {
                Vec3::Y
            } else {
                direction
            };
            RayItem {
                origin: origin.to_array(),
                direction: direction.to_array(),
                tmax: if i % 11 == 0 {
                    rng.range(0.1, 2.0) * size.max_element() / direction.length()
                } else {
                    T_INFINITY
                },
                ..Default::default()
            }
        })
        .collect()
}

/// Whether two answers name the same triangle at the same distance.
fn same(a: Option<reference::SceneHit>, object: usize, primitive: usize, t: f64) -> bool {
    a.is_some_and(|a| {
        a.object == object && a.primitive == primitive && (a.t - t).abs() <= 1e-4 * a.t.max(1e-3)
    })
}

/// Whether a ray is ill-conditioned at f32 precision: nudging its origin or direction by a few
/// f32 rounding errors changes the f64 answer (a hit on an edge or vertex, a grazing hit, a
/// near tie between two triangles). Then f32 may legitimately give any of the nudged answers.
fn ill_conditioned(
    brute: &BruteForce<'_>,
    o: DVec3,
    d: DVec3,
    tmax: f64,
    scale: f64,
    gpu: &HitItem,
) -> bool {
    let base = brute.closest(o, d, tmax);
    let eps_o = 4e-6 * scale;
    let eps_d = 4e-6 * d.length();
    let mut nudged = Vec::new();
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let mut e = DVec3::ZERO;
            e[axis] = sign;
            nudged.push(brute.closest(o + e * eps_o, d, tmax));
            nudged.push(brute.closest(o, d + e * eps_d, tmax));
        }
    }
    let unstable = nudged.iter().any(|n| match (n, base) {
        (None, None) => false,
        (Some(n), Some(b)) => !same(Some(*n), b.object, b.primitive, b.t),
        _ => true,
    });
    let gpu_among_nudged = gpu.t >= 0.0
        && nudged.iter().any(|n| {
            same(
                *n,
                gpu.object as usize,
                gpu.primitive as usize,
                gpu.t as f64,
            )
        });
    let miss_among_nudged = gpu.t < 0.0 && nudged.iter().any(Option::is_none);
    unstable && (gpu_among_nudged || miss_among_nudged || gpu.t >= 0.0)
}

/// Checks the closest and any hits of `rays` against brute force through every kind of
/// accelerator, both levels of one kind (and, with `mixed`, each kind at one level with the
/// grid at the other).
fn check(scene: &Scene, rays: &[RayItem], what: &str) {
    check_accels(scene, rays, what, false);
}

fn check_accels(scene: &Scene, rays: &[RayItem], what: &str, mixed: bool) {
    let Some(context) = common::context() else {
        return;
    };
    let brute = BruteForce::new(scene);
    let cpu = brute.closest_all(rays);
    let mut accels: Vec<AccelChoice> = AccelKind::ALL.map(AccelChoice::both).to_vec();
    if mixed {
        // Each tree at each level is covered by tests/aov.rs; here one tree over the grid,
        // and the grid over a tree.
        for accel in ["top:bvh,mesh:grid", "top:grid,mesh:kdtree"] {
            accels.push(AccelChoice::parse(accel).expect("accel"));
        }
    }
    for accel in accels {
        let options = RenderOptions {
            accel: Some(accel),
            ..Default::default()
        };
        let renderer = Renderer::new(&context, scene, options).expect("renderer");
        let hits: Vec<HitItem> = renderer.intersect(rays, false).expect("closest hits");
        let any: Vec<HitItem> = renderer.intersect(rays, true).expect("any hits");
        common::assert_no_validation_messages(&context);
        check_hits(
            scene,
            &brute,
            rays,
            &cpu,
            &hits,
            &any,
            &format!("{what} ({accel})"),
        );
    }
}

fn check_hits(
    scene: &Scene,
    brute: &BruteForce<'_>,
    rays: &[RayItem],
    cpu: &[Option<reference::SceneHit>],
    hits: &[HitItem],
    any: &[HitItem],
    what: &str,
) {
    let scale = scene.scale() as f64;
    let (mut hit_count, mut ambiguous) = (0usize, 0usize);
    for (k, (((ray, gpu), any), &cpu)) in rays.iter().zip(hits).zip(any).zip(cpu).enumerate() {
        assert_eq!(
            any.t >= 0.0,
            gpu.t >= 0.0,
            "{what} ray {k}: any-hit disagrees with closest hit: {ray:?}"
        );
        let o = Vec3::from(ray.origin).as_dvec3();
        let d = Vec3::from(ray.direction).as_dvec3();
        let tmax = ray.tmax as f64;
        let agrees = match cpu {
            None => gpu.t < 0.0,
            Some(c) => {
                gpu.t >= 0.0
                    && same(
                        cpu,
                        gpu.object as usize,
                        gpu.primitive as usize,
                        gpu.t as f64,
                    )
                    && c.t > 0.0
            }
        };
        if agrees {
            hit_count += cpu.is_some() as usize;
            continue;
        }
        let raw = (gpu.t >= 0.0).then(|| {
            let m = match scene.objects[gpu.object as usize].shape {
                Shape::Mesh { mesh, .. } => &scene.meshes[mesh as usize],
                _ => return None,
            };
            let v = m.triangles[gpu.primitive as usize].map(|i| m.positions[i as usize].as_dvec3());
            let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
            let p = d.cross(e2);
            let det = e1.dot(p);
            let s = o - v[0];
            let q = s.cross(e1);
            Some((e2.dot(q) / det, s.dot(p) / det, d.dot(q) / det, det, v))
        });
        // A grazing hit (the ray within 0.6° of the GPU triangle's plane) near that triangle
        // in f64 is also ill-conditioned: f32 barycentrics err by ~ε/cos θ there.
        let grazing = raw.flatten().is_some_and(|(_, u, v, det, tri)| {
            let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
            let cos = det.abs() / (d.length() * n.length());
            cos < 0.01 && u > -0.01 && v > -0.01 && 1.0 - u - v > -0.01
        });
        assert!(
            grazing || ill_conditioned(brute, o, d, tmax, scale, gpu),
            "{what} ray {k}: GPU {} but CPU {:?}; f64 on the GPU's triangle (t, u, v, det, vertices): {raw:?}: {ray:?}",
            if gpu.t >= 0.0 {
                format!("hits {}/{} at {} (uv {} {})", gpu.object, gpu.primitive, gpu.t, gpu.u, gpu.v)
            } else {
                "misses".to_string()
            },
            cpu
        );
        ambiguous += 1;
    }
    eprintln!(
        "{what}: {hit_count} hits agree, {ambiguous} ill-conditioned of {} rays",
        rays.len()
    );
    assert!(
        hit_count > rays.len() / 10,
        "{what}: only {hit_count} hits: rays should hit the mesh"
    );
    // A sixth of the rays graze a triangle on purpose (1e-3 off its plane, through its edge).
    assert!(
        ambiguous * 25 < rays.len(),
        "{what}: {ambiguous} ill-conditioned rays is too many"
    );
}

fn load(path: &str) -> Arc<Mesh> {
    Arc::new(Mesh::load(&data(path)).unwrap_or_else(|e| panic!("{path}: {e}")))
}

#[test]
fn bunny_closest_hits_match_brute_force() {
    let bunny = load("scenes/meshes/bunny.obj");
    let (lo, hi) = bunny.bounds();
    let scene = scene_of(vec![bunny], vec![mesh_object(0, Affine3A::IDENTITY)]);
    let rays = rays_for(&scene, &mut Rng(0xb0b0_0001), lo, hi, RAYS);
    check(&scene, &rays, "bunny");
}

#[test]
fn dragon_closest_hits_match_brute_force() {
    let dragon = load("tests/data/dragon_res3.obj.gz");
    assert_eq!(dragon.triangles.len(), 47_794);
    let (lo, hi) = dragon.bounds();
    let scene = scene_of(vec![dragon], vec![mesh_object(0, Affine3A::IDENTITY)]);
    let rays = rays_for(&scene, &mut Rng(0xd2a6_0002), lo, hi, RAYS);
    check(&scene, &rays, "dragon_res3");
}

fn soup(rng: &mut Rng, n: usize, spread: f32, size: f32) -> Mesh {
    let mut positions = Vec::with_capacity(3 * n);
    let mut triangles = Vec::with_capacity(n);
    for i in 0..n {
        let c = rng.vec3(-spread, spread);
        // A tenth of the triangles are long slivers that span many cells.
        let s = if i % 10 == 0 { size * 8.0 } else { size };
        for _ in 0..3 {
            positions.push(c + rng.vec3(-s, s));
        }
        triangles.push([3 * i as u32, 3 * i as u32 + 1, 3 * i as u32 + 2]);
    }
    Mesh {
        positions,
        normals: Vec::new(),
        triangles,
        triangle_materials: Vec::new(),
        materials: Vec::new(),
        material_names: Vec::new(),
        degenerate_triangles: 0,
    }
}

#[test]
fn triangle_soup_closest_hits_match_brute_force() {
    let mut rng = Rng(0x50_0b03);
    let mesh = Arc::new(soup(&mut rng, 20_000, 5.0, 0.3));
    let (lo, hi) = mesh.bounds();
    let scene = scene_of(vec![mesh], vec![mesh_object(0, Affine3A::IDENTITY)]);
    let rays = rays_for(&scene, &mut rng, lo, hi, RAYS);
    check(&scene, &rays, "soup");
}

#[test]
fn instanced_meshes_with_analytic_objects_match_brute_force() {
    let bunny = load("scenes/meshes/bunny.obj");
    let t0 = Affine3A::from_scale_rotation_translation(
        Vec3::new(1.0, 0.6, 1.3),
        Quat::from_axis_angle(Vec3::new(1.0, 1.0, 0.0).normalize(), 0.7),
        Vec3::new(-6.0, 0.0, 0.0),
    );
    let t1 = Affine3A::from_scale_rotation_translation(
        Vec3::splat(0.5),
        Quat::from_rotation_y(2.0),
        Vec3::new(7.0, 2.0, 1.0),
    );
    let mut objects = vec![mesh_object(0, t0), mesh_object(0, t1)];
    objects.push(Object::new(
        Shape::Sphere(Sphere {
            center: Vec3::new(0.0, 3.0, 0.0),
            radius: 2.5,
        }),
        0,
    ));
    objects.push(Object::new(
        Shape::Triangle(Triangle {
            vertices: [
                Vec3::new(-12.0, -1.0, -5.0),
                Vec3::new(12.0, -1.0, -5.0),
                Vec3::new(0.0, 12.0, -6.0),
            ],
        }),
        0,
    ));
    let scene = scene_of(vec![bunny], objects);
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for i in 0..scene.objects.len() {
        let (a, b) = scene.object_bounds(i).unwrap();
        lo = lo.min(a);
        hi = hi.max(b);
    }
    let rays = rays_for(&scene, &mut Rng(0x1257_0004), lo, hi, RAYS);
    check_accels(&scene, &rays, "instances", true);
}

/// A scene's one mesh instance is walked before the top level, and a top level of it alone is
/// not walked (SCENE_KINDS_ONE_MESH). Its hits must be those the top level's walk finds, to the
/// bit. Three scenes, through every kind at both levels: the instance alone; beside a small
/// sphere that no ray meets, so that the mesh goes first and the top level is still walked; and
/// beside a second, distant instance of the mesh, so that the top level's walk tests both.
#[test]
fn the_one_mesh_instance_hits_as_the_top_levels_walk_does() {
    let Some(context) = common::context() else {
        return;
    };
    let bunny = load("scenes/meshes/bunny.obj");
    let placed = Affine3A::from_scale_rotation_translation(
        Vec3::new(1.0, 0.6, 1.3),
        Quat::from_axis_angle(Vec3::new(1.0, 1.0, 0.0).normalize(), 0.7),
        Vec3::new(-0.5, 0.2, 0.0),
    );
    let far = Vec3::new(300.0, -350.0, 250.0);
    let alone = scene_of(vec![bunny.clone()], vec![mesh_object(0, placed)]);
    let sphere = Object::new(
        Shape::Sphere(Sphere {
            center: far,
            radius: 0.01,
        }),
        0,
    );
    let beside_sphere = scene_of(vec![bunny.clone()], vec![mesh_object(0, placed), sphere]);
    let second = mesh_object(0, Affine3A::from_translation(far));
    let walked = scene_of(vec![bunny], vec![mesh_object(0, placed), second]);
    let (lo, hi) = alone.object_bounds(0).unwrap();
    let rays = rays_for(&alone, &mut Rng(0x1e0e_0005), lo, hi, RAYS / 4);
    let key = |h: &HitItem| {
        (
            h.t.to_bits(),
            h.object,
            h.primitive,
            h.u.to_bits(),
            h.v.to_bits(),
        )
    };
    for kind in AccelKind::ALL {
        let options = || RenderOptions {
            accel: Some(AccelChoice::both(kind)),
            ..Default::default()
        };
        let reference = Renderer::new(&context, &walked, options()).expect("renderer");
        for any_hit in [false, true] {
            let expected: Vec<HitItem> = reference.intersect(&rays, any_hit).expect("hits");
            let hits = expected.iter().filter(|h| h.t >= 0.0).count();
            assert!(hits > rays.len() / 10, "{kind:?}: only {hits} hits");
            for (what, scene) in [("alone", &alone), ("beside a sphere", &beside_sphere)] {
                let renderer = Renderer::new(&context, scene, options()).expect("renderer");
                let found: Vec<HitItem> = renderer.intersect(&rays, any_hit).expect("hits");
                for (k, (a, b)) in found.iter().zip(&expected).enumerate() {
                    assert_eq!(
                        key(a),
                        key(b),
                        "{kind:?} {what} any_hit {any_hit} ray {k}: {:?}",
                        rays[k]
                    );
                }
            }
        }
        common::assert_no_validation_messages(&context);
    }
}

#[test]
fn bunny_silhouette_matches_reference_mask() {
    let Some(context) = common::context() else {
        return;
    };
    let mut scene = common::scene(
        r#"
        ambient = [1, 1, 1]
        [camera]
        position = [4, 8, 22]
        look_at = [0, 4.5, 0]
        fov = 35
        width = 200
        height = 160
        [materials.flat]
        ambient = 1.0
        diffuse = 0.0
        "#,
    );
    scene.meshes = vec![load("scenes/meshes/bunny.obj")];
    scene.objects = vec![mesh_object(0, Affine3A::from_rotation_y(0.4))];
    let frame = common::render(&context, &scene, RenderOptions::default());
    let basis = luch::render::CameraBasis::new(&scene);
    let brute = BruteForce::new(&scene);
    let (mut agree, mut covered) = (0, 0);
    for y in 0..160 {
        for x in 0..200 {
            let d = basis.ray_direction(x, y, 200, 160).as_dvec3();
            let cpu = brute
                .closest(scene.camera.position.as_dvec3(), d, f64::INFINITY)
                .is_some();
            let gpu = frame.film[(y * 200 + x) as usize][0] > 0.5;
            covered += cpu as usize;
            agree += (cpu == gpu) as usize;
        }
    }
    let total = 200 * 160;
    assert!(covered > total / 10, "the bunny covers {covered} pixels");
    assert!(
        agree as f64 >= 0.999 * total as f64,
        "{agree} of {total} pixels agree"
    );
}

/// Coincident surfaces: a tie goes to the lower object index, then the lower triangle, through
/// every accelerator, so that every kind shows the same surface. The mesh holds each triangle
/// of a soup twice at shuffled indices, it is placed twice at the same transform, and a sphere
/// is placed twice too.
#[test]
fn coincident_faces_go_to_the_lowest_index_through_every_accelerator() {
    let Some(context) = common::context() else {
        return;
    };
    let mut rng = Rng(0xc01c_0005);
    let base = soup(&mut rng, 3_000, 5.0, 0.3);
    let n = base.triangles.len();
    // slots[k]: the indices of soup triangle k's two copies.
    let mut order: Vec<usize> = (0..2 * n).collect();
    for i in (1..order.len()).rev() {
        order.swap(i, rng.below(i + 1));
    }
    let triangles: Vec<[u32; 3]> = order.iter().map(|&k| base.triangles[k % n]).collect();
    let mut slots = vec![Vec::new(); n];
    for (slot, &k) in order.iter().enumerate() {
        slots[k % n].push(slot as u32);
    }
    let mesh = Arc::new(Mesh { triangles, ..base });
    let (lo, hi) = mesh.bounds();
    let sphere = || {
        Object::new(
            Shape::Sphere(Sphere {
                center: Vec3::new(9.0, 0.0, 0.0),
                radius: 3.0,
            }),
            0,
        )
    };
    let objects = vec![
        mesh_object(0, Affine3A::IDENTITY),
        sphere(),
        mesh_object(0, Affine3A::IDENTITY),
        sphere(),
    ];
    let scene = scene_of(vec![mesh.clone()], objects);
    let rays = rays_for(
        &scene,
        &mut rng,
        lo,
        hi.max(Vec3::new(12.0, 3.0, 3.0)),
        40_000,
    );

    let mut accels: Vec<AccelChoice> = AccelKind::ALL.map(AccelChoice::both).to_vec();
    accels.push(AccelChoice::parse("top:bvh,mesh:grid").expect("accel"));
    accels.push(AccelChoice::parse("top:grid,mesh:bvh4").expect("accel"));
    let mut first: Option<(AccelChoice, Vec<HitItem>)> = None;
    for accel in accels {
        let options = RenderOptions {
            accel: Some(accel),
            ..Default::default()
        };
        let renderer = Renderer::new(&context, &scene, options).expect("renderer");
        let hits: Vec<HitItem> = renderer.intersect(&rays, false).expect("closest hits");
        common::assert_no_validation_messages(&context);
        let (mut mesh_hits, mut sphere_hits) = (0usize, 0usize);
        for (k, hit) in hits.iter().enumerate() {
            if hit.t < 0.0 {
                continue;
            }
            match hit.object {
                0 => {
                    let twins = &slots[order[hit.primitive as usize] % n];
                    let lowest = *twins.iter().min().expect("two copies");
                    assert_eq!(
                        hit.primitive, lowest,
                        "{accel}: ray {k} hit copy {} of twins {twins:?}: {:?}",
                        hit.primitive, rays[k]
                    );
                    mesh_hits += 1;
                }
                1 => sphere_hits += 1,
                other => panic!(
                    "{accel}: ray {k} hit object {other}, the later copy: {:?}",
                    rays[k]
                ),
            }
        }
        assert!(
            mesh_hits > rays.len() / 10 && sphere_hits > rays.len() / 100,
            "{accel}: {mesh_hits} mesh and {sphere_hits} sphere hits of {}",
            rays.len()
        );
        match &first {
            None => first = Some((accel, hits)),
            Some((reference, expected)) => {
                for (k, (a, b)) in expected.iter().zip(&hits).enumerate() {
                    assert!(
                        a.object == b.object
                            && a.primitive == b.primitive
                            && a.t.to_bits() == b.t.to_bits(),
                        "ray {k}: {reference} hits {a:?} but {accel} hits {b:?}"
                    );
                }
            }
        }
    }
}
