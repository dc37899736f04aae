//! The BVH: every bounded primitive in exactly one leaf, boxes that contain their contents,
//! bit-identical builds across thread counts, the SAH against median splits, the depth bound on
//! degenerate inputs, and the walk's closest and any hit against brute force over every triangle
//! with the same f64 Möller–Trumbore intersector on both sides.

use std::path::PathBuf;

use glam::Vec3;

use super::scenes::{bunny, intersect_triangle, soup, Mesh, Ray, Rng};
use crate::accel::bvh::{
    Bvh, BvhNode, Query, Segment, Split, WalkCost, MAX_DEPTH, MAX_LEAF_PRIMITIVES,
};
use crate::accel::{Boxes, Primitives};

/// A mesh loaded through the scene loader (gzip included), as a test mesh.
pub(super) fn load(relative: &str) -> Mesh {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(relative);
    let mesh = crate::scene::Mesh::load(&path).unwrap_or_else(|e| panic!("{relative}: {e}"));
    Mesh {
        positions: mesh.positions,
        triangles: mesh.triangles,
    }
}

pub(super) fn dragon_res3() -> Mesh {
    let mesh = load("tests/data/dragon_res3.obj.gz");
    assert_eq!(mesh.triangles.len(), 47_794);
    mesh
}

/// The test meshes: bunny, dragon_res3 and a random soup.
pub(super) fn meshes() -> Vec<(&'static str, Mesh)> {
    vec![
        ("bunny", bunny().expect("bunny")),
        ("dragon_res3", dragon_res3()),
        ("soup", soup(7, 20_000, 0.02)),
    ]
}

/// Each leaf's range lies in `references` and the ranges partition it; every bounded
/// primitive is referenced exactly once and no other is; every node but the root is some
/// node's child exactly once; boxes are exactly the unions of their children's or primitives'
/// bounds; leaves hold `1..=MAX_LEAF_PRIMITIVES` primitives; returns the deepest leaf's level.
fn check_tree(bvh: &Bvh, prims: &impl Primitives) -> usize {
    let bounded = (0..prims.len())
        .filter(|&i| prims.bounds(i).is_some())
        .count();
    assert_eq!(bvh.references.len(), bounded);
    if bounded == 0 {
        assert!(bvh.nodes.is_empty());
        return 0;
    }
    let mut seen_refs = vec![0u32; bvh.references.len()];
    let mut seen_prims = vec![0u32; prims.len()];
    let mut parents = vec![0u32; bvh.nodes.len()];
    let mut pending = vec![(0usize, 0usize)];
    let mut deepest = 0;
    while let Some((index, level)) = pending.pop() {
        assert!(level <= MAX_DEPTH, "node {index} at level {level}");
        deepest = deepest.max(level);
        let node = bvh.nodes[index];
        let (lo, hi) = node.bounds();
        let (mut u_lo, mut u_hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        if node.is_leaf() {
            assert!(node.count as usize <= MAX_LEAF_PRIMITIVES, "{node:?}");
            let first = node.left_or_first as usize;
            let range = first..first + node.count as usize;
            for (seen, &prim) in seen_refs[range.clone()]
                .iter_mut()
                .zip(&bvh.references[range])
            {
                *seen += 1;
                let prim = prim as usize;
                seen_prims[prim] += 1;
                let (p_lo, p_hi) = prims.bounds(prim).expect("referenced primitive has bounds");
                assert!(lo.cmple(p_lo).all() && p_hi.cmple(hi).all(), "{node:?}");
                (u_lo, u_hi) = (u_lo.min(p_lo), u_hi.max(p_hi));
            }
        } else {
            let left = node.left_or_first as usize;
            for child in [left, left + 1] {
                parents[child] += 1;
                let (c_lo, c_hi) = bvh.nodes[child].bounds();
                assert!(lo.cmple(c_lo).all() && c_hi.cmple(hi).all(), "{node:?}");
                (u_lo, u_hi) = (u_lo.min(c_lo), u_hi.max(c_hi));
                pending.push((child, level + 1));
            }
        }
        assert_eq!((u_lo, u_hi), (lo, hi), "node {index} is not tight");
    }
    assert!(seen_refs.iter().all(|&n| n == 1), "leaf ranges overlap");
    for (i, &n) in seen_prims.iter().enumerate() {
        let expected = u32::from(prims.bounds(i).is_some());
        assert_eq!(n, expected, "primitive {i} referenced {n} times");
    }
    assert_eq!(parents[0], 0);
    assert!(parents[1..].iter().all(|&n| n == 1), "unreachable nodes");
    deepest
}

#[test]
fn node_layout_is_pinned() {
    assert_eq!(std::mem::size_of::<BvhNode>(), 32);
    assert_eq!(std::mem::offset_of!(BvhNode, lo), 0);
    assert_eq!(std::mem::offset_of!(BvhNode, left_or_first), 12);
    assert_eq!(std::mem::offset_of!(BvhNode, hi), 16);
    assert_eq!(std::mem::offset_of!(BvhNode, count), 28);
}

#[test]
fn every_primitive_is_in_one_leaf_of_tight_boxes() {
    for (name, mesh) in meshes() {
        for split in [Split::Sah, Split::Median] {
            let (bvh, stats) = Bvh::build_with(&mesh.prims(), split, 2);
            let depth = check_tree(&bvh, &mesh.prims());
            assert_eq!(stats.max_depth, depth);
            assert_eq!(stats.nodes, bvh.nodes.len());
            assert_eq!(stats.leaves, bvh.nodes.len().div_ceil(2));
            assert_eq!(stats.references, mesh.triangles.len());
            assert_eq!(stats.bytes, 32 * stats.nodes + 4 * stats.references);
            eprintln!("{name} {split:?}: {stats:?}");
        }
    }
}

#[test]
fn skipped_primitives_are_not_referenced() {
    let mut mesh = soup(11, 500, 0.05);
    // Zero-area, non-finite and out-of-range triangles have no bounds.
    mesh.push([Vec3::ZERO, Vec3::X, Vec3::X * 2.0]);
    mesh.push([Vec3::ZERO, Vec3::X, Vec3::splat(f32::NAN)]);
    mesh.triangles.push([0, 1, 1_000_000]);
    mesh.push([Vec3::ONE; 3]);
    let (bvh, stats) = Bvh::build(&mesh.prims());
    check_tree(&bvh, &mesh.prims());
    assert_eq!(stats.skipped, 4);
    assert_eq!(bvh.references.len(), 500);
    assert!(bvh.references.iter().all(|&r| r < 500));
}

/// Primitives whose test costs `cost` triangle tests.
pub(super) struct Costed<'a, P> {
    pub prims: &'a P,
    pub cost: f32,
}

impl<P: Primitives> Primitives for Costed<'_, P> {
    fn len(&self) -> usize {
        self.prims.len()
    }
    fn bounds(&self, i: usize) -> Option<(Vec3, Vec3)> {
        self.prims.bounds(i)
    }
    fn overlaps(&self, i: usize, lo: Vec3, hi: Vec3) -> bool {
        self.prims.overlaps(i, lo, hi)
    }
    fn test_cost(&self) -> f32 {
        self.cost
    }
}

/// 64 unit boxes scattered over a 20-unit cube (fixed seed): far apart, so that a tree can give
/// each a leaf of its own.
pub(super) fn scattered_boxes() -> Vec<(Vec3, Vec3)> {
    let mut rng = Rng::seeded(0x7e57);
    (0..64)
        .map(|_| {
            let c = rng.vec3(0.0, 20.0);
            (c - Vec3::splat(0.5), c + Vec3::splat(0.5))
        })
        .collect()
}

/// A primitive's test cost weighs the leaves: where a test costs 8 triangle tests, as the top
/// level's objects do in a scene of CSGs, the tree over 64 scattered boxes has leaves of one
/// box, while at cost 1 it packs them up to four to a leaf; both trees are sound.
#[test]
fn costly_primitives_get_leaves_of_their_own() {
    let boxes = scattered_boxes();
    let boxes = Boxes { boxes: &boxes };
    let leaves = |cost: f32| {
        let prims = Costed {
            prims: &boxes,
            cost,
        };
        let (bvh, stats) = Bvh::build(&prims);
        check_tree(&bvh, &prims);
        let counts: Vec<u32> = bvh
            .nodes
            .iter()
            .filter(|n| n.is_leaf())
            .map(|n| n.count)
            .collect();
        assert_eq!(counts.len(), stats.leaves);
        counts
    };
    let cheap = leaves(1.0);
    let costly = leaves(8.0);
    assert!(costly.iter().all(|&n| n == 1), "{costly:?}");
    assert!(
        cheap.len() * 3 < 2 * costly.len(),
        "{} leaves at cost 1",
        cheap.len()
    );
    assert!(cheap.iter().any(|&n| n > 2), "{cheap:?}");
}

#[test]
fn builds_are_identical_across_thread_counts() {
    for (name, mesh) in meshes() {
        let (one, _) = Bvh::build_with_threads(&mesh.prims(), 1);
        for threads in [2, 3, 8] {
            let (bvh, _) = Bvh::build_with_threads(&mesh.prims(), threads);
            assert!(
                bytemuck::cast_slice::<_, u8>(&bvh.nodes)
                    == bytemuck::cast_slice::<_, u8>(&one.nodes),
                "{name}: nodes differ on {threads} threads"
            );
            assert_eq!(bvh.references, one.references, "{name}: {threads} threads");
        }
        let (again, _) = Bvh::build_with(&mesh.prims(), Split::Median, 3);
        let (median, _) = Bvh::build_with(&mesh.prims(), Split::Median, 1);
        assert_eq!(again, median, "{name}: median build differs");
    }
}

#[test]
fn sah_costs_less_than_median_splits() {
    let mut best_ratio = f64::INFINITY;
    for (name, mesh) in meshes() {
        let (_, sah) = Bvh::build_with(&mesh.prims(), Split::Sah, 2);
        let (_, median) = Bvh::build_with(&mesh.prims(), Split::Median, 2);
        let ratio = sah.sah_cost / median.sah_cost;
        eprintln!(
            "{name}: SAH cost {:.2} ({} nodes, depth {}), median split {:.2} ({} nodes, depth \
             {}): ratio {ratio:.3}",
            sah.sah_cost, sah.nodes, sah.max_depth, median.sah_cost, median.nodes, median.max_depth
        );
        assert!(sah.sah_cost <= median.sah_cost, "{name}");
        best_ratio = best_ratio.min(ratio);
    }
    assert!(best_ratio < 0.8, "SAH never clearly better: {best_ratio}");
}

#[test]
fn depth_stays_bounded_on_degenerate_inputs() {
    let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let mut identical = Mesh::default();
    for _ in 0..10_000 {
        identical.push(tri);
    }
    // A long thin strip along x.
    let mut strip = Mesh::default();
    for i in 0..20_000 {
        let x = i as f32 * 0.01;
        strip.push([
            Vec3::new(x, 0.0, 0.0),
            Vec3::new(x + 0.01, 0.0, 0.0),
            Vec3::new(x, 0.001, 0.0),
        ]);
    }
    // Sizes and gaps doubling: the SAH cuts off the largest triangles a few at a time, which
    // would make a tree about as deep as the mesh is long without the depth bound.
    let mut geometric = Mesh::default();
    for i in 0..100 {
        let s = 2f32.powi(i);
        geometric.push([
            Vec3::new(s, 0.0, 0.0),
            Vec3::new(2.0 * s, 0.0, 0.0),
            Vec3::splat(s),
        ]);
    }
    for (name, mesh) in [
        ("identical", &identical),
        ("strip", &strip),
        ("geometric", &geometric),
    ] {
        let (bvh, stats) = Bvh::build_with_threads(&mesh.prims(), 2);
        let depth = check_tree(&bvh, &mesh.prims());
        assert!(depth <= MAX_DEPTH, "{name}: depth {depth}");
        eprintln!(
            "{name}: depth {depth}, {} nodes, {} leaves",
            stats.nodes, stats.leaves
        );
        // The walk never overflows its stack: brute force agrees on every ray.
        compare(name, mesh, &bvh, 1000, 91);
        if name == "geometric" {
            assert_eq!(depth, MAX_DEPTH, "the bound should have been needed");
        }
    }
    // Coincident centroids halve by index: a balanced tree.
    let (_, stats) = Bvh::build(&identical.prims());
    assert_eq!(stats.max_depth, 12, "{stats:?}");
}

#[test]
fn empty_and_single_primitive() {
    let empty = Mesh::default();
    let (bvh, stats) = Bvh::build(&empty.prims());
    assert!(bvh.nodes.is_empty() && bvh.references.is_empty());
    assert_eq!((stats.nodes, stats.sah_cost), (0, 0.0));
    let ray = Segment {
        origin: Vec3::ZERO,
        dir: Vec3::X,
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    let (hit, cost) = bvh.walk(&ray, Query::Closest, |_, _| panic!("no primitive"));
    assert_eq!((hit, cost), (None, WalkCost::default()));

    let boxes = [(Vec3::splat(-1.0), Vec3::splat(1.0))];
    let (bvh, stats) = Bvh::build(&Boxes { boxes: &boxes });
    assert_eq!(bvh.nodes.len(), 1);
    assert_eq!(bvh.references, [0]);
    assert_eq!(
        bvh.nodes[0],
        BvhNode {
            lo: [-1.0; 3],
            left_or_first: 0,
            hi: [1.0; 3],
            count: 1
        }
    );
    assert_eq!(stats.sah_cost, 1.0);
    let from_outside = Segment {
        origin: Vec3::new(-5.0, 0.0, 0.0),
        ..ray
    };
    let (hit, cost) = bvh.walk(&from_outside, Query::Closest, |p, _| Some(p as f32 + 4.0));
    assert_eq!(hit, Some((0, 4.0)));
    assert_eq!(cost, WalkCost { nodes: 1, tests: 1 });
    let away = Segment {
        dir: -Vec3::X,
        ..from_outside
    };
    let (hit, cost) = bvh.walk(&away, Query::Closest, |_, _| panic!("culled"));
    assert_eq!((hit, cost), (None, WalkCost::default()));
}

/// The walks' stack as the kernels keep it: a `NONE` push is passed over, and a push onto a
/// full stack overwrites the top instead of writing past it.
#[test]
fn pushes_skip_none_and_clamp_at_a_full_stack() {
    use crate::accel::bvh::walk::{WalkState, NONE};
    let mut state = WalkState::<2>::new(NONE);
    state.push((1.0, 10));
    state.push((2.0, NONE));
    state.push((2.0, 20));
    state.push((3.0, 30));
    // 30 took the place of 20 at the top; a pop beyond the limit is dropped.
    assert_eq!(state.take(f32::INFINITY), Some(30));
    assert_eq!(state.take(f32::INFINITY), Some(10));
    assert_eq!(state.take(f32::INFINITY), None);
    state.push((5.0, 40));
    state.push((1.0, 50));
    assert_eq!(state.take(2.0), Some(50));
    assert_eq!(state.take(2.0), None);
}

#[test]
fn degenerate_rays_end() {
    let mesh = soup(41, 2000, 0.05);
    let (bvh, _) = Bvh::build(&mesh.prims());
    degenerate_rays(
        &|s: &Segment| bvh.walk(s, Query::Closest, |_, _| None).1.nodes,
        bvh.nodes.len() as u32,
    );
}

/// A BVH walk's nodes for segments a soup in the unit cube cannot match: NaN anywhere, empty
/// segments and rays away from the root box enter none; a zero direction enters the boxes that
/// hold its origin, and a tiny component (its reciprocal overflows) walks like an
/// axis-parallel ray: some nodes of the `total`, not all.
pub(super) fn degenerate_rays(nodes: &dyn Fn(&Segment) -> u32, total: u32) {
    let inside = Vec3::splat(0.5);
    let segment = |origin, dir, tmin, tmax| Segment {
        origin,
        dir,
        tmin,
        tmax,
    };
    for s in [
        segment(inside, Vec3::new(f32::NAN, 1.0, 0.0), 0.0, 1.0),
        segment(Vec3::splat(f32::NAN), Vec3::X, 0.0, 1.0),
        segment(inside, Vec3::X, f32::NAN, 1.0),
        segment(inside, Vec3::X, 0.0, f32::NAN),
        segment(inside, Vec3::X, 2.0, 1.0),
        segment(Vec3::splat(-10.0), -Vec3::ONE, 0.0, f32::INFINITY),
    ] {
        assert_eq!(nodes(&s), 0, "{s:?}");
    }
    for s in [
        segment(inside, Vec3::ZERO, 0.0, f32::INFINITY),
        segment(inside, Vec3::new(1e-45, 0.0, 1.0), 0.0, f32::INFINITY),
        segment(inside, Vec3::new(-0.0, 0.0, 1.0), 0.0, f32::INFINITY),
    ] {
        let n = nodes(&s);
        assert!((1..total).contains(&n), "{n} nodes for {s:?}");
    }
}

/// Nearest hit over all triangles, and all triangles at that distance.
pub(super) fn brute_force(mesh: &Mesh, ray: &Ray) -> Option<(f32, Vec<u32>)> {
    let mut best: Option<(f32, Vec<u32>)> = None;
    for i in 0..mesh.triangles.len() {
        let Some(t) = intersect_triangle(mesh.vertices(i), ray) else {
            continue;
        };
        match &mut best {
            Some((best_t, ties)) if t == *best_t => ties.push(i as u32),
            Some((best_t, _)) if t > *best_t => {}
            _ => best = Some((t, vec![i as u32])),
        }
    }
    best
}

/// Rays around the mesh's box, in a fixed mix: from outside aimed inside, starting inside,
/// axis-parallel (signed zeros, origins on vertex planes, so on box faces), parallel to one axis
/// plane, limited segments, mostly missing, and unnormalised.
pub(super) fn rays(mesh: &Mesh, seed: u64, count: usize) -> Vec<Ray> {
    let mut rng = Rng::seeded(seed);
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let center = (lo + hi) * 0.5;
    let radius = (hi - lo).length();
    (0..count)
        .map(|k| {
            let inside = rng.in_box(lo, hi);
            let mut ray = Ray {
                origin: inside,
                dir: rng.direction(),
                tmin: 0.0,
                tmax: f32::INFINITY,
            };
            match k % 8 {
                0 => {}
                1 => {
                    ray.origin = center + rng.direction() * radius * rng.range(0.6, 3.0);
                    ray.dir = (inside - ray.origin).normalize();
                }
                2 | 3 => {
                    let a = rng.below(3);
                    let sign = if rng.unit() < 0.5 { -1.0 } else { 1.0 };
                    let zero = if rng.unit() < 0.5 { -0.0 } else { 0.0 };
                    ray.dir = Vec3::splat(zero);
                    ray.dir[a] = sign;
                    let vertex = mesh.positions[rng.below(mesh.positions.len())];
                    for b in 0..3 {
                        if b != a && rng.unit() < 0.5 {
                            ray.origin[b] = vertex[b];
                        }
                    }
                    if k % 8 == 3 {
                        ray.origin[a] = center[a] - sign * radius;
                    }
                }
                4 => {
                    ray.dir[rng.below(3)] = 0.0;
                    ray.dir = ray.dir.normalize();
                }
                5 => {
                    ray.tmin = rng.range(0.0, 0.3) * radius;
                    ray.tmax = ray.tmin + rng.range(0.0, 0.6) * radius;
                }
                6 => {
                    ray.origin = center + rng.direction() * radius * rng.range(0.6, 2.0);
                    ray.dir = rng.direction();
                }
                _ => ray.dir *= rng.range(0.01, 100.0),
            }
            ray
        })
        .collect()
}

/// Walks `count` rays through `bvh` for closest and any hit and checks them against brute
/// force: the same distance bit for bit and a triangle at that distance (the intersector is the
/// same on both sides, so only exact ties may differ), any hit exactly when closest hit, at a
/// distance the intersector confirms. Returns the hits and the walks' total cost.
fn compare(name: &str, mesh: &Mesh, bvh: &Bvh, count: usize, seed: u64) -> (usize, WalkCost) {
    let intersect = |ray: Ray| {
        move |prim: u32, t_max: f32| {
            intersect_triangle(mesh.vertices(prim as usize), &Ray { tmax: t_max, ..ray })
        }
    };
    let (mut hits, mut ties, mut total) = (0, 0, WalkCost::default());
    for ray in rays(mesh, seed, count) {
        let segment = Segment {
            origin: ray.origin,
            dir: ray.dir,
            tmin: ray.tmin,
            tmax: ray.tmax,
        };
        let expected = brute_force(mesh, &ray);
        let (closest, cost) = bvh.walk(&segment, Query::Closest, intersect(ray));
        let (any, any_cost) = bvh.walk(&segment, Query::Any, intersect(ray));
        match (&expected, closest) {
            (None, None) => {}
            (Some((t, tied)), Some((prim, got_t))) => {
                assert_eq!(got_t, *t, "{name}: distance differs on {ray:?}");
                assert!(
                    tied.contains(&prim),
                    "{name}: hit {prim} of {tied:?} on {ray:?}"
                );
                hits += 1;
                ties += usize::from(tied.len() > 1);
            }
            _ => panic!("{name}: walk {closest:?} but brute force {expected:?} on {ray:?}"),
        }
        assert_eq!(
            any.is_some(),
            closest.is_some(),
            "{name}: any hit on {ray:?}"
        );
        if let Some((prim, t)) = any {
            assert_eq!(
                intersect_triangle(mesh.vertices(prim as usize), &ray),
                Some(t)
            );
        }
        // Until its first hit the any-hit walk is the closest-hit walk, then it stops.
        if closest.is_none() {
            assert_eq!(any_cost, cost, "{name}: {ray:?}");
        } else {
            assert!(any_cost.nodes <= cost.nodes && any_cost.tests <= cost.tests);
        }
        total.nodes += cost.nodes;
        total.tests += cost.tests;
    }
    eprintln!(
        "{name}: {hits} hits of {count} rays agree with brute force ({ties} at tied distances); \
         {:.1} nodes and {:.1} triangles a ray (of {})",
        f64::from(total.nodes) / count as f64,
        f64::from(total.tests) / count as f64,
        mesh.triangles.len()
    );
    (hits, total)
}

#[test]
fn walk_matches_brute_force() {
    for (name, mesh, count) in [
        // Brute force tests every triangle for every ray: counts sized to keep this a few
        // seconds.
        ("bunny", bunny().expect("bunny"), 10_000),
        ("dragon_res3", dragon_res3(), 2_000),
        ("soup", soup(7, 20_000, 0.02), 2_000),
    ] {
        let (bvh, _) = Bvh::build(&mesh.prims());
        let (hits, cost) = compare(name, &mesh, &bvh, count, 500);
        assert!(hits > count / 5, "{name}: only {hits} hits");
        // The walk must cull: far fewer triangles a ray than brute force tests.
        assert!(
            (cost.tests as usize) < count * mesh.triangles.len() / 100,
            "{name}: {cost:?}"
        );
    }
}

/// Axis-aligned right triangles, whose boxes are flat and whose legs lie on their boxes' faces,
/// hit by rays aimed from afar at their vertices and legs: the hits lie on box faces and edges,
/// where an unpadded slab test can round a box away.
#[test]
fn hits_on_box_faces_match_brute_force() {
    let mut rng = Rng::seeded(77);
    let mut mesh = Mesh::default();
    let mut targets = Vec::new();
    for _ in 0..3000 {
        let normal = rng.below(3);
        let (u, v) = ((normal + 1) % 3, (normal + 2) % 3);
        let corner = rng.in_box(Vec3::ZERO, Vec3::ONE);
        let (mut a, mut b) = (corner, corner);
        a[u] += rng.range(0.01, 0.1);
        b[v] += rng.range(0.01, 0.1);
        mesh.push([corner, a, b]);
        let s = rng.unit();
        targets.extend([
            corner,
            a,
            b,
            corner + (a - corner) * s,
            corner + (b - corner) * s,
        ]);
    }
    let (bvh, _) = Bvh::build(&mesh.prims());
    let mut hits = 0;
    for (k, &target) in targets.iter().enumerate().step_by(3) {
        let origin = Vec3::splat(0.5) + rng.direction() * rng.range(2.0, 50.0);
        let ray = Ray {
            origin,
            dir: target - origin,
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        let segment = Segment {
            origin,
            dir: ray.dir,
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        let (closest, _) = bvh.walk(&segment, Query::Closest, |prim, tmax| {
            intersect_triangle(mesh.vertices(prim as usize), &Ray { tmax, ..ray })
        });
        match (brute_force(&mesh, &ray), closest) {
            (None, None) => {}
            (Some((t, tied)), Some((prim, got_t))) => {
                assert_eq!(got_t, t, "ray {k}: {ray:?}");
                assert!(tied.contains(&prim), "ray {k}: {prim} of {tied:?}");
                hits += 1;
            }
            (expected, got) => panic!("ray {k}: walk {got:?}, brute force {expected:?}: {ray:?}"),
        }
    }
    eprintln!(
        "box faces: {hits} hits of {} rays agree",
        targets.len().div_ceil(3)
    );
    assert!(hits > targets.len() / 12, "{hits}");
}

#[test]
fn median_tree_walks_the_same() {
    let mesh = bunny().expect("bunny");
    let (bvh, _) = Bvh::build_with(&mesh.prims(), Split::Median, 2);
    compare("bunny (median)", &mesh, &bvh, 5000, 501);
}

/// Build speed on two threads and memory per triangle; run with `cargo test --release --lib
/// bvh_build_speed -- --ignored --nocapture`.
#[test]
#[ignore]
fn bvh_build_speed() {
    for (name, mesh) in [
        ("bunny", bunny().expect("bunny")),
        ("dragon_res3", dragon_res3()),
        ("dragon", load("scenes/meshes/dragon.obj.gz")),
    ] {
        for threads in [1, 2] {
            let mut seconds = Vec::new();
            let mut last = None;
            for _ in 0..5 {
                let (_, stats) = Bvh::build_with_threads(&mesh.prims(), threads);
                seconds.push(stats.build_seconds);
                last = Some(stats);
            }
            seconds.sort_by(f64::total_cmp);
            let median = seconds[seconds.len() / 2];
            let stats = last.expect("five builds");
            let (bvh, _) = Bvh::build_with_threads(&mesh.prims(), threads);
            let cost = walk_cost(&mesh, &bvh, 20_000);
            eprintln!(
                "{name}: {} triangles, {threads} threads: {:.2} ms, {:.2} Mtriangles/s; {} nodes, \
                 {} leaves, depth {}, {:.1} B/triangle, SAH cost {:.2}; a ray visits {:.1} nodes \
                 and tests {:.1} triangles; tree hash {:016x}",
                stats.primitives,
                median * 1e3,
                stats.primitives as f64 / median / 1e6,
                stats.nodes,
                stats.leaves,
                stats.max_depth,
                stats.bytes_per_primitive,
                stats.sah_cost,
                cost.0,
                cost.1,
                tree_hash(&bvh)
            );
        }
    }
}

/// FNV-1a over the tree's nodes and references: a builder change that claims to leave every
/// tree as it was must leave this as it was.
fn tree_hash(bvh: &Bvh) -> u64 {
    let bytes = bytemuck::cast_slice::<_, u8>(&bvh.nodes)
        .iter()
        .chain(bytemuck::cast_slice::<_, u8>(&bvh.references));
    bytes.fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Mean nodes visited and triangles tested by a closest-hit walk of `count` rays of [`rays`].
fn walk_cost(mesh: &Mesh, bvh: &Bvh, count: usize) -> (f64, f64) {
    let mut total = WalkCost::default();
    for ray in rays(mesh, 500, count) {
        let segment = Segment {
            origin: ray.origin,
            dir: ray.dir,
            tmin: ray.tmin,
            tmax: ray.tmax,
        };
        let (_, cost) = bvh.walk(&segment, Query::Closest, |prim, tmax| {
            intersect_triangle(mesh.vertices(prim as usize), &Ray { tmax, ..ray })
        });
        total.nodes += cost.nodes;
        total.tests += cost.tests;
    }
    let n = count as f64;
    (f64::from(total.nodes) / n, f64::from(total.tests) / n)
}
