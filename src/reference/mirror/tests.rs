//! The mirror against the f64 brute force of `crate::reference`, and its costs against what a
//! walk must cost.

use std::path::Path;

use glam::{DVec3, Vec3};

use super::*;
use crate::gpu::SHADOWS_FILTERED;
use crate::reference;
use crate::render::geometry;
use crate::rng::Rng;
use crate::scene::{Scene, Shape};

/// A floor and a back wall, four spheres (one of glass), two lone triangles and two bunny
/// instances (one rotated and non-uniformly scaled).
fn scene() -> Scene {
    let bunny = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/meshes/bunny.obj");
    let text = format!(
        r#"
        [camera]
        position = [0, 8, 25]
        look_at = [0, 3, 0]
        [materials.matte]
        [materials.glass]
        transmissivity = 0.5
        transmission_color = [1.0, 0.5, 0.25]
        [[objects]]
        type = "plane"
        point = [0, 0, 0]
        normal = [0, 1, 0]
        material = "matte"
        [[objects]]
        type = "plane"
        point = [0, 0, -40]
        normal = [0, 0, 1]
        material = "matte"
        [[objects]]
        type = "sphere"
        center = [0, 2, 0]
        radius = 2
        material = "glass"
        [[objects]]
        type = "sphere"
        center = [0, 1, 6]
        radius = 1
        [[objects]]
        type = "sphere"
        center = [3, 5, -4]
        radius = 1.5
        [[objects]]
        type = "sphere"
        center = [-3, 0.7, 5]
        radius = 0.7
        [[objects]]
        type = "triangle"
        vertices = [[-10, 0, -8], [10, 0, -8], [0, 12, -9]]
        [[objects]]
        type = "triangle"
        vertices = [[2, 6, 2], [5, 7, 3], [3, 9, 1]]
        [[objects]]
        type = "mesh"
        path = "{bunny}"
        translate = [-7, 0, 0]
        rotate = {{ axis = [0, 1, 0], degrees = 30 }}
        scale = 0.8
        material = "matte"
        [[objects]]
        type = "mesh"
        path = "{bunny}"
        translate = [7, 0, -1]
        rotate = {{ axis = [1, 1, 0], degrees = 20 }}
        scale = [1.0, 0.7, 1.2]
        material = "glass"
        "#
    );
    Scene::from_toml(&text, Path::new("unit.toml")).expect("test scene")
}

/// Rays from around the scene toward points among its objects, a few with a finite tmax.
fn rays(rng: &mut Rng, n: usize) -> Vec<(Vec3, Vec3, f32)> {
    (0..n)
        .map(|i| {
            let o = rng.in_box(Vec3::new(-20.0, 0.5, -15.0), Vec3::new(20.0, 20.0, 30.0));
            let target = rng.in_box(Vec3::new(-10.0, 0.0, -8.0), Vec3::new(10.0, 10.0, 8.0));
            let d = (target - o) * (0.5 + rng.unit());
            let tmax = if i % 7 == 0 {
                rng.unit() * 1.5
            } else {
                T_INFINITY
            };
            (o, d, tmax)
        })
        .collect()
}

fn f64_closest(scene: &Scene, o: DVec3, d: DVec3, tmax: f32) -> Option<reference::SceneHit> {
    let tmax = if tmax >= T_INFINITY {
        f64::INFINITY
    } else {
        tmax as f64
    };
    reference::scene_closest_hit(scene, o, d, tmax)
}

fn agree(a: Option<reference::SceneHit>, b: Option<ClosestHit>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => {
            a.object == b.object as usize
                && a.primitive == b.triangle as usize
                && (a.t - b.t as f64).abs() <= 1e-4 * a.t.max(1e-3)
        }
        _ => false,
    }
}

/// Whether nudging the ray by a few f32 rounding errors changes the f64 answer: a hit on an
/// edge, a grazing hit or a near tie, which f32 may legitimately decide either way.
fn ill_conditioned(scene: &Scene, o: DVec3, d: DVec3, tmax: f32) -> bool {
    let base = f64_closest(scene, o, d, tmax);
    let same = |n: Option<reference::SceneHit>| match (n, base) {
        (None, None) => true,
        (Some(n), Some(b)) => {
            n.object == b.object
                && n.primitive == b.primitive
                && (n.t - b.t).abs() <= 1e-4 * b.t.max(1e-3)
        }
        _ => false,
    };
    let (eo, ed) = (1e-5 * o.length().max(1.0), 1e-5 * d.length());
    (0..6).any(|k| {
        let mut e = DVec3::ZERO;
        e[k / 2] = if k % 2 == 0 { 1.0 } else { -1.0 };
        !same(f64_closest(scene, o + e * eo, d, tmax))
            || !same(f64_closest(scene, o, d + e * ed, tmax))
    })
}

#[test]
fn closest_hits_agree_with_f64_brute_force() {
    let scene = scene();
    let g = geometry::build(&scene, crate::accel::DEFAULT_DENSITY, Default::default());
    let (mut hits, mut ambiguous) = (0, 0);
    let rays = rays(&mut Rng(0x7a5e_0001), 3000);
    for &(o, d, tmax) in &rays {
        let (mirror, cost) = scene_closest(&g, o.to_array(), d.to_array(), tmax);
        assert!(cost.tests >= g.planes.len() as u32);
        let (od, dd) = (o.as_dvec3(), d.as_dvec3());
        let cpu = f64_closest(&scene, od, dd, tmax);
        if agree(cpu, mirror) {
            hits += mirror.is_some() as usize;
            continue;
        }
        assert!(
            ill_conditioned(&scene, od, dd, tmax),
            "ray {o} + t·{d} (tmax {tmax}): mirror {mirror:?}, f64 {cpu:?}"
        );
        ambiguous += 1;
    }
    assert!(hits > rays.len() / 2, "only {hits} hits");
    assert!(
        ambiguous * 200 < rays.len(),
        "{ambiguous} ill-conditioned rays"
    );
}

#[test]
fn any_hit_agrees_with_closest_hit() {
    let scene = scene();
    let g = geometry::build(&scene, crate::accel::DEFAULT_DENSITY, Default::default());
    for &(o, d, tmax) in &rays(&mut Rng(0x7a5e_0002), 3000) {
        let (closest, _) = scene_closest(&g, o.to_array(), d.to_array(), tmax);
        let (occluded, cost) = scene_occluded(&g, o.to_array(), d.to_array(), tmax);
        assert_eq!(
            occluded,
            closest.is_some(),
            "ray {o} + t·{d} (tmax {tmax}): {closest:?}"
        );
        assert!(cost.tests >= 1);
    }
}

#[test]
fn costs_are_what_the_walk_must_cost() {
    let scene = scene();
    // Through the grid, whose cells the counts below are.
    let grid = crate::accel::AccelChoice::both(crate::accel::AccelKind::Grid);
    let g = geometry::build(&scene, crate::accel::DEFAULT_DENSITY, grid);
    let planes = g.planes.len() as u32;
    assert_eq!(planes, 2);
    let top = g.top_grid;
    let above = [0.0, top.max[1] + 5.0, 0.0];
    // Straight up from above the grid: both planes tested and missed, no cell.
    let (hit, cost) = scene_closest(&g, above, [0.0, 1.0, 0.0], T_INFINITY);
    assert_eq!(
        (hit, cost),
        (
            None,
            Cost {
                cells: 0,
                tests: planes,
                intervals: 0
            }
        )
    );
    assert_eq!(
        scene_occluded(&g, above, [0.0, 1.0, 0.0], T_INFINITY),
        (false, cost)
    );
    // Straight down onto the floor beside the grid: the floor is hit, the grid missed.
    let beside = [top.max[0] + 1.0, 3.0, 0.0];
    let (hit, cost) = scene_closest(&g, beside, [0.0, -1.0, 0.0], T_INFINITY);
    assert_eq!(hit.map(|h| (h.object, h.t)), Some((0, 3.0)));
    assert_eq!(
        cost,
        Cost {
            cells: 0,
            tests: planes,
            intervals: 0
        }
    );
    // Any-hit stops at the first plane that blocks.
    assert_eq!(
        scene_occluded(&g, beside, [0.0, -1.0, 0.0], T_INFINITY),
        (
            true,
            Cost {
                cells: 0,
                tests: 1,
                intervals: 0
            }
        )
    );
    // Along x through the grid's top front row of cells, above every mesh and sphere: every
    // cell of the row, each sphere or triangle it references tested once; a mesh instance
    // reference is no test itself, and its mesh grid (below the row) is not entered.
    let row = [
        top.min[0] - 1.0,
        top.max[1] - 0.25 * top.cell_size[1],
        top.max[2] - 0.25 * top.cell_size[2],
    ];
    let (hit, cost) = scene_closest(&g, row, [1.0, 0.0, 0.0], T_INFINITY);
    assert_eq!(hit, None);
    let [nx, ny, nz, first] = top.resolution;
    let (mut analytic, mut instances) = (0, 0);
    for x in 0..nx {
        let [base, count] = g.cells[(first + x + nx * ((ny - 1) + ny * (nz - 1))) as usize];
        for &r in &g.references[(top.reference_base[0] + base) as usize..][..count as usize] {
            match g.objects[r as usize].kind {
                OBJECT_MESH => instances += 1,
                _ => analytic += 1,
            }
        }
    }
    assert!(
        instances > 0,
        "the row should pass through a mesh instance's bounds"
    );
    assert_eq!(
        cost,
        Cost {
            cells: nx,
            tests: planes + analytic,
            intervals: 0
        }
    );
}

#[test]
fn shadow_rays_filter_through_glass() {
    let scene = scene();
    let g = geometry::build(&scene, crate::accel::DEFAULT_DENSITY, Default::default());
    // Down through the glass sphere's centre, above the floor: two crossings of kt·Ot.
    let (o, to) = ([0.0, 2.0, 2.5], [0.0, 0.0, -5.0]);
    let (t, cost) = shadow_transmittance(&g, SHADOWS_FILTERED, o, to);
    assert_eq!(t, [0.25, 0.0625, 0.015625]);
    assert!(
        cost.cells > 0 && cost.tests > g.planes.len() as u32,
        "{cost:?}"
    );
    assert_eq!(shadow_transmittance(&g, SHADOWS_OPAQUE, o, to).0, [0.0; 3]);
    // Down through the sphere on to the floor: the floor blocks it before any cell is walked.
    let (t, cost) = shadow_transmittance(&g, SHADOWS_FILTERED, [0.0, 4.5, 0.0], [0.0, -5.0, 0.0]);
    assert_eq!(t, [0.0; 3]);
    assert_eq!(
        cost,
        Cost {
            cells: 0,
            tests: 2,
            intervals: 0
        }
    );
    // Through empty space.
    let (t, _) = shadow_transmittance(&g, SHADOWS_FILTERED, [-15.0, 15.0, 0.0], [30.0, 0.0, 0.0]);
    assert_eq!(t, [1.0; 3]);
}

/// Every surface crossing of the segment o + t·d, t in (0, 1), in f64: (object, count).
fn f64_crossings(scene: &Scene, o: DVec3, d: DVec3) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for (i, object) in scene.objects.iter().enumerate() {
        let count = match object.shape {
            Shape::Mesh { mesh, .. } => {
                let m = &scene.meshes[mesh as usize];
                let inverse = glam::Mat4::from(object.transform).as_dmat4().inverse();
                let (lo, ld) = (inverse.transform_point3(o), inverse.transform_vector3(d));
                m.triangles
                    .iter()
                    .filter(|t| {
                        let v = t.map(|k| m.positions[k as usize].as_dvec3());
                        reference::intersect_triangle(lo, ld, v, 0.0, 1.0).is_some()
                    })
                    .count()
            }
            _ => reference::object_crossings(object, o, d)
                .iter()
                .filter(|c| c.t > 0.0 && c.t < 1.0)
                .count(),
        };
        if count > 0 {
            out.push((i, count));
        }
    }
    out
}

#[test]
fn filtered_shadows_count_every_crossing() {
    let scene = scene();
    let g = geometry::build(&scene, crate::accel::DEFAULT_DENSITY, Default::default());
    let mut rng = Rng(0x7a5e_0003);
    let (mut checked, mut ambiguous) = (0, 0);
    for _ in 0..1500 {
        let o = rng.in_box(Vec3::new(-12.0, 0.2, -8.0), Vec3::new(12.0, 10.0, 8.0));
        let light = rng.in_box(Vec3::new(-20.0, 0.5, -20.0), Vec3::new(20.0, 25.0, 25.0));
        let d = light - o;
        let (t, _) = shadow_transmittance(&g, SHADOWS_FILTERED, o.to_array(), d.to_array());
        let (opaque, _) = shadow_transmittance(&g, SHADOWS_OPAQUE, o.to_array(), d.to_array());
        let (occluded, _) = scene_occluded(&g, o.to_array(), d.to_array(), 1.0);
        // Expected: the product of kt·Ot over the crossings, in f64.
        let mut expected = [1.0f64; 3];
        let crossings = f64_crossings(&scene, o.as_dvec3(), d.as_dvec3());
        for &(i, n) in &crossings {
            let m = &g.materials[scene.objects[i].material as usize];
            let kt = m.shininess_kr_kt_ior[2] as f64;
            for (c, e) in expected.iter_mut().enumerate() {
                *e *= (kt * m.transmission_color_specular[c] as f64).powi(n as i32);
            }
        }
        let close = (0..3).all(|c| (t[c] as f64 - expected[c]).abs() <= 1e-5);
        let consistent = (opaque == [1.0; 3]) != occluded
            && (opaque == [1.0; 3]) == crossings.is_empty()
            && (opaque == [0.0; 3] || opaque == [1.0; 3]);
        if close && consistent {
            checked += 1;
        } else {
            // A crossing at an edge or tangent point is f32-undecidable: allow a few.
            ambiguous += 1;
            assert!(ambiguous <= 3, "segment {o} → {light}: {t:?}, f64 {expected:?} {crossings:?}, opaque {opaque:?}, occluded {occluded}");
        }
    }
    assert!(checked > 1400);
}

/// A tie goes to the lower object, then the lower triangle, through every kind: the scene with
/// every object placed twice (the copies after the originals) and every mesh's triangles listed
/// twice (the copies after the originals) gives each ray the original's hit, bit for bit.
#[test]
fn coincident_copies_lose_every_tie_through_every_kind() {
    let single = scene();
    let mut doubled = single.clone();
    doubled.objects.extend(single.objects.iter().cloned());
    doubled.meshes = single
        .meshes
        .iter()
        .map(|mesh| {
            let mut twice = (**mesh).clone();
            twice.triangles.extend_from_slice(&mesh.triangles);
            twice
                .triangle_materials
                .extend_from_slice(&mesh.triangle_materials);
            twice.degenerate_triangles *= 2;
            std::sync::Arc::new(twice)
        })
        .collect();
    let rays = rays(&mut Rng(0x7a5e_0004), 2000);
    for kind in crate::accel::AccelKind::ALL {
        let accel = crate::accel::AccelChoice::both(kind);
        let once = geometry::build(&single, crate::accel::DEFAULT_DENSITY, accel);
        let twice = geometry::build(&doubled, crate::accel::DEFAULT_DENSITY, accel);
        let mut hits = 0;
        for &(o, d, tmax) in &rays {
            let (expected, _) = scene_closest(&once, o.to_array(), d.to_array(), tmax);
            let (hit, _) = scene_closest(&twice, o.to_array(), d.to_array(), tmax);
            let bits = |h: Option<ClosestHit>| {
                h.map(|h| {
                    (
                        h.object,
                        h.triangle,
                        h.t.to_bits(),
                        h.u.to_bits(),
                        h.v.to_bits(),
                    )
                })
            };
            assert_eq!(
                bits(hit),
                bits(expected),
                "{kind:?}: ray {o} + t·{d} (tmax {tmax})"
            );
            hits += expected.is_some() as usize;
        }
        assert!(hits > rays.len() / 2, "{kind:?}: only {hits} hits");
    }
}
