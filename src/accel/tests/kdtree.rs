//! The kd-tree: leaves that reference exactly the primitives overlapping their grown boxes (and
//! so every primitive from a leaf whose box it overlaps), consistent boxes and flags,
//! bit-identical builds across thread counts, the SAH against median splits, the depth limit on
//! degenerate inputs, the stream walk's order and limit, and the walk's closest and any hit
//! against brute force over every triangle with the same f64 Möller–Trumbore intersector on
//! both sides, on rays through the meshes and along the tree's own planes.
//!
//! The comparison against brute force and the rays along node faces are shared with the
//! octree's tests.

use glam::Vec3;

use super::bvh::{brute_force, dragon_res3, load, meshes, rays, scattered_boxes, Costed};
use super::scenes::{bunny, intersect_triangle, soup, Mesh, Ray, Rng};
use crate::accel::bvh::{Query, Segment, WalkCost};
use crate::accel::kdtree::{
    KdNode, KdTree, KdTreeStats, KdTreeWalk, Leaf, NodeBox, Split, TreeRecord, MAX_DEPTH,
};
use crate::accel::{Boxes, Primitives};

/// Whether primitive `prim` overlaps the box `b` grown by `margin`, as the builders decide.
fn overlaps_grown(prims: &impl Primitives, prim: u32, b: &NodeBox, margin: f32) -> bool {
    let (lo, hi) = crate::accel::kdtree::enlarged(b.lo, b.hi, margin);
    prims.overlaps(prim as usize, lo, hi)
}

/// Every node reached once from the root, children adjacent and flagged empty exactly when
/// they are empty leaves, planes strictly inside their nodes, leaf ranges that partition
/// `references` with ascending primitives, levels within the depth limit; every reference
/// overlaps its leaf's grown box, and every bounded primitive is referenced by every leaf whose
/// grown box it overlaps (found by descending through the grown boxes it overlaps), among them
/// one whose own box it overlaps. Returns the deepest leaf's level.
fn check_tree(tree: &KdTree, stats: &KdTreeStats, prims: &impl Primitives) -> usize {
    let bounded: Vec<u32> = (0..prims.len() as u32)
        .filter(|&i| prims.bounds(i as usize).is_some())
        .collect();
    if bounded.is_empty() {
        assert!(tree.nodes.is_empty() && tree.references.is_empty());
        return 0;
    }
    assert!(stats.depth_limit <= MAX_DEPTH);
    let boxes = tree.node_boxes();
    let mut parents = vec![0u32; tree.nodes.len()];
    let mut seen = vec![0u32; tree.references.len()];
    let mut deepest = 0;
    let mut pending = vec![0usize];
    while let Some(index) = pending.pop() {
        let (node, b) = (tree.nodes[index], boxes[index]);
        assert!(
            b.level <= stats.depth_limit,
            "node {index} at level {}",
            b.level
        );
        if node.is_leaf() {
            deepest = deepest.max(b.level);
            assert_eq!(node.split, 0, "{node:?}");
            let refs = tree.leaf_references(index);
            assert_eq!(refs.len(), node.count as usize, "{node:?}");
            let first = node.child_or_first as usize;
            for slot in &mut seen[first..first + refs.len()] {
                *slot += 1;
            }
            assert!(refs.windows(2).all(|w| w[0] < w[1]), "{node:?}");
            for &prim in refs {
                assert!(
                    overlaps_grown(prims, prim, &b, tree.margin),
                    "leaf {index} references {prim}, which misses its grown box"
                );
            }
            continue;
        }
        assert_eq!(node.count, 0, "{node:?}");
        assert_eq!(node.flags & !15, 0, "{node:?}");
        let (axis, split) = (node.axis(), node.split_position());
        assert!(
            b.lo[axis] < split && split < b.hi[axis],
            "{node:?} in {b:?}"
        );
        let below = node.child_or_first as usize;
        for (child, flag) in [
            (below, KdNode::BELOW_EMPTY),
            (below + 1, KdNode::ABOVE_EMPTY),
        ] {
            parents[child] += 1;
            let c = tree.nodes[child];
            let empty = c.is_leaf() && c.count == 0;
            assert_eq!(node.flags & flag != 0, empty, "{node:?}: child {child}");
            pending.push(child);
        }
    }
    assert_eq!(parents[0], 0);
    assert!(parents[1..].iter().all(|&n| n == 1), "unreachable nodes");
    assert!(
        seen.iter().all(|&n| n == 1),
        "leaf ranges overlap or leave gaps"
    );
    assert!(tree
        .references
        .iter()
        .all(|&r| prims.bounds(r as usize).is_some()));

    for &prim in &bounded {
        let mut in_own_box = false;
        let mut pending = vec![0usize];
        while let Some(index) = pending.pop() {
            let (node, b) = (tree.nodes[index], boxes[index]);
            if !overlaps_grown(prims, prim, &b, tree.margin) {
                continue;
            }
            if node.is_leaf() {
                assert!(
                    tree.leaf_references(index).binary_search(&prim).is_ok(),
                    "primitive {prim} overlaps leaf {index}'s grown box but is not in it"
                );
                in_own_box |= prims.overlaps(prim as usize, b.lo, b.hi);
            } else {
                let below = node.child_or_first as usize;
                pending.extend([below, below + 1]);
            }
        }
        assert!(
            in_own_box,
            "primitive {prim} is in no leaf whose box it meets"
        );
    }
    deepest
}

#[test]
fn layouts_are_pinned() {
    assert_eq!(std::mem::size_of::<KdNode>(), 16);
    assert_eq!(std::mem::offset_of!(KdNode, split), 0);
    assert_eq!(std::mem::offset_of!(KdNode, flags), 4);
    assert_eq!(std::mem::offset_of!(KdNode, child_or_first), 8);
    assert_eq!(std::mem::offset_of!(KdNode, count), 12);
    assert_eq!(std::mem::size_of::<TreeRecord>(), 48);
    assert_eq!(std::mem::offset_of!(TreeRecord, min), 0);
    assert_eq!(std::mem::offset_of!(TreeRecord, max), 16);
    assert_eq!(std::mem::offset_of!(TreeRecord, nodes), 32);
    // A node is a uvec4 of the shared node array, word for word.
    let node = KdNode {
        split: 1.5f32.to_bits(),
        flags: 2 | KdNode::ABOVE_EMPTY,
        child_or_first: 7,
        count: 0,
    };
    let words: [u32; 4] = bytemuck::cast(node);
    assert_eq!(words, [0x3fc0_0000, 10, 7, 0]);
    assert_eq!((node.axis(), node.split_position()), (2, 1.5));
    assert!(!node.is_leaf() && KdNode::leaf(3, 4).is_leaf());

    let (tree, _) = KdTree::build(&bunny().expect("bunny").prims());
    let record = tree.record(100, 2000);
    assert_eq!(record.min, tree.min.extend(0.0).to_array());
    assert_eq!(record.max, tree.max.extend(0.0).to_array());
    assert_eq!(
        record.nodes,
        [100, tree.nodes.len() as u32, 2000, tree.depth() as u32]
    );
}

#[test]
fn leaves_reference_exactly_the_overlapping_primitives() {
    for (name, mesh) in meshes() {
        for split in [Split::Sah, Split::Median] {
            let (tree, stats) = KdTree::build_with(&mesh.prims(), split, 2);
            let depth = check_tree(&tree, &stats, &mesh.prims());
            assert_eq!(stats.max_depth, depth);
            assert_eq!(stats.nodes, tree.nodes.len());
            assert_eq!(stats.leaves, tree.nodes.len().div_ceil(2));
            assert_eq!(stats.references, tree.references.len());
            assert_eq!(stats.bytes, 16 * stats.nodes + 4 * stats.references);
            assert!(stats.references >= mesh.triangles.len());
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
    let (tree, stats) = KdTree::build(&mesh.prims());
    check_tree(&tree, &stats, &mesh.prims());
    assert_eq!(stats.skipped, 4);
    assert!(tree.references.iter().all(|&r| r < 500));
}

#[test]
fn builds_are_identical_across_thread_counts() {
    for (name, mesh) in meshes() {
        let (one, _) = KdTree::build_with_threads(&mesh.prims(), 1);
        for threads in [2, 3, 8] {
            let (tree, _) = KdTree::build_with_threads(&mesh.prims(), threads);
            assert!(
                bytemuck::cast_slice::<_, u8>(&tree.nodes)
                    == bytemuck::cast_slice::<_, u8>(&one.nodes),
                "{name}: nodes differ on {threads} threads"
            );
            assert_eq!(tree, one, "{name}: {threads} threads");
        }
        let (again, _) = KdTree::build_with(&mesh.prims(), Split::Median, 3);
        let (median, _) = KdTree::build_with(&mesh.prims(), Split::Median, 1);
        assert_eq!(again, median, "{name}: median build differs");
    }
}

#[test]
fn sah_costs_less_than_median_splits() {
    let mut best_ratio = f64::INFINITY;
    for (name, mesh) in meshes() {
        let (_, sah) = KdTree::build_with(&mesh.prims(), Split::Sah, 2);
        let (_, median) = KdTree::build_with(&mesh.prims(), Split::Median, 2);
        let ratio = sah.sah_cost / median.sah_cost;
        eprintln!(
            "{name}: SAH cost {:.2} ({} nodes, depth {}), median planes {:.2} ({} nodes, depth \
             {}): ratio {ratio:.3}",
            sah.sah_cost, sah.nodes, sah.max_depth, median.sah_cost, median.nodes, median.max_depth
        );
        assert!(sah.sah_cost < median.sah_cost, "{name}");
        best_ratio = best_ratio.min(ratio);
    }
    assert!(best_ratio < 0.8, "SAH never clearly better: {best_ratio}");
}

/// 10 000 copies of one triangle, a long thin strip of 20 000, and 100 triangles whose sizes
/// and gaps double.
pub(super) fn degenerate_meshes() -> Vec<(&'static str, Mesh)> {
    let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let mut identical = Mesh::default();
    for _ in 0..10_000 {
        identical.push(tri);
    }
    let mut strip = Mesh::default();
    for i in 0..20_000 {
        let x = i as f32 * 0.01;
        strip.push([
            Vec3::new(x, 0.0, 0.0),
            Vec3::new(x + 0.01, 0.0, 0.0),
            Vec3::new(x, 0.001, 0.0),
        ]);
    }
    let mut geometric = Mesh::default();
    for i in 0..100 {
        let s = 2f32.powi(i);
        geometric.push([
            Vec3::new(s, 0.0, 0.0),
            Vec3::new(2.0 * s, 0.0, 0.0),
            Vec3::splat(s),
        ]);
    }
    vec![
        ("identical", identical),
        ("strip", strip),
        ("geometric", geometric),
    ]
}

#[test]
fn depth_stays_bounded_on_degenerate_inputs() {
    for (name, mesh) in degenerate_meshes() {
        let (tree, stats) = KdTree::build_with_threads(&mesh.prims(), 2);
        let depth = check_tree(&tree, &stats, &mesh.prims());
        assert!(depth <= stats.depth_limit, "{name}: depth {depth}");
        eprintln!(
            "{name}: depth {depth} (limit {}), {} nodes, {} leaves, {} references",
            stats.depth_limit, stats.nodes, stats.leaves, stats.references
        );
        // The walk never overflows its stack: brute force agrees on every ray.
        compare(
            name,
            &mesh,
            &|s, q, f| tree.walk(s, q, f),
            &rays(&mesh, 91, 1000),
        );
        if name == "identical" {
            // Nothing separates copies: they stay together in one leaf.
            let full: Vec<_> = tree.nodes.iter().filter(|n| n.count > 0).collect();
            assert_eq!(full.len(), 1, "{stats:?}");
            assert_eq!(full[0].count, 10_000);
        }
    }
}

#[test]
fn empty_and_single_primitive() {
    let empty = Mesh::default();
    let (tree, stats) = KdTree::build(&empty.prims());
    assert!(tree.nodes.is_empty() && tree.references.is_empty());
    assert_eq!((stats.nodes, stats.sah_cost), (0, 0.0));
    assert_eq!(tree.record(0, 0).nodes, [0; 4]);
    let ray = Segment {
        origin: Vec3::ZERO,
        dir: Vec3::X,
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    let (hit, cost) = tree.walk(&ray, Query::Closest, |_, _| panic!("no primitive"));
    assert_eq!((hit, cost), (None, WalkCost::default()));

    let boxes = [(Vec3::splat(-1.0), Vec3::splat(1.0))];
    let prims = Boxes { boxes: &boxes };
    let (tree, stats) = KdTree::build(&prims);
    check_tree(&tree, &stats, &prims);
    // A box that fills the root: no plane cuts anything off.
    assert_eq!(tree.nodes, [KdNode::leaf(0, 1)]);
    assert_eq!(tree.references, [0]);
    assert!(tree.min.cmplt(Vec3::splat(-1.0)).all() && tree.max.cmpgt(Vec3::ONE).all());
    let from_outside = Segment {
        origin: Vec3::new(-5.0, 0.0, 0.0),
        ..ray
    };
    let (hit, cost) = tree.walk(&from_outside, Query::Closest, |p, _| Some(p as f32 + 4.0));
    assert_eq!(hit, Some((0, 4.0)));
    assert_eq!(cost, WalkCost { nodes: 1, tests: 1 });
    let away = Segment {
        dir: -Vec3::X,
        ..from_outside
    };
    let (hit, cost) = tree.walk(&away, Query::Closest, |_, _| panic!("culled"));
    assert_eq!((hit, cost), (None, WalkCost::default()));

    // A cluster of small triangles in a corner of a large root, and one in the far corner:
    // the empty space around the cluster is cut off.
    let mut mesh = Mesh::default();
    for k in 0..8 {
        let o = Vec3::splat(0.1 * k as f32);
        mesh.push([o, o + Vec3::X * 0.2, o + Vec3::Y * 0.2]);
    }
    mesh.push([
        Vec3::splat(10.0),
        Vec3::splat(10.0) + Vec3::X,
        Vec3::splat(10.0) + Vec3::Z,
    ]);
    let (tree, stats) = KdTree::build(&mesh.prims());
    check_tree(&tree, &stats, &mesh.prims());
    assert!(stats.empty_leaves > 0, "{stats:?}");
}

#[test]
fn degenerate_rays_end() {
    let mesh = soup(41, 2000, 0.05);
    let (tree, _) = KdTree::build(&mesh.prims());
    let never = |_: u32, _: f32| None;
    degenerate_rays(
        &|s: &Segment| tree.walk(s, Query::Closest, never).1,
        tree.nodes.len(),
    );
}

/// NaN or infinity anywhere, empty segments and rays away from the root visit nothing; a zero
/// direction, a tiny component and a negative zero visit some nodes but not all.
pub(super) fn degenerate_rays(nodes_of: &dyn Fn(&Segment) -> WalkCost, total: usize) {
    let inside = Vec3::splat(0.5);
    let segment = |origin, dir, tmin, tmax| Segment {
        origin,
        dir,
        tmin,
        tmax,
    };
    for s in [
        segment(inside, Vec3::new(f32::NAN, 1.0, 0.0), 0.0, 1.0),
        segment(inside, Vec3::new(f32::INFINITY, 1.0, 0.0), 0.0, 1.0),
        segment(Vec3::splat(f32::NAN), Vec3::X, 0.0, 1.0),
        segment(inside, Vec3::X, f32::NAN, 1.0),
        segment(inside, Vec3::X, 0.0, f32::NAN),
        segment(inside, Vec3::X, 2.0, 1.0),
        segment(Vec3::splat(-10.0), -Vec3::ONE, 0.0, f32::INFINITY),
    ] {
        assert_eq!(nodes_of(&s).nodes, 0, "{s:?}");
    }
    for s in [
        segment(inside, Vec3::ZERO, 0.0, f32::INFINITY),
        segment(inside, Vec3::new(1e-45, 0.0, 1.0), 0.0, f32::INFINITY),
        segment(inside, Vec3::new(-0.0, 0.0, 1.0), 0.0, f32::INFINITY),
    ] {
        let nodes = nodes_of(&s).nodes as usize;
        assert!((1..total).contains(&nodes), "{nodes} nodes for {s:?}");
    }
}

/// A walk as the tests run it: `(segment, query, intersect) -> (best, cost)`.
pub(super) type Walk<'a> = dyn Fn(&Segment, Query, &mut dyn FnMut(u32, f32) -> Option<f32>) -> (Option<(u32, f32)>, WalkCost)
    + 'a;

/// Walks each ray of `rays` through `walk` for closest and any hit and checks them against
/// brute force: the same distance bit for bit and a triangle at that distance (the intersector
/// is the same on both sides, so only exact ties may differ), any hit exactly when closest hit,
/// at a distance the intersector confirms. Returns the hits and the walks' total cost.
pub(super) fn compare(name: &str, mesh: &Mesh, walk: &Walk, rays: &[Ray]) -> (usize, WalkCost) {
    let (mut hits, mut ties, mut total) = (0, 0, WalkCost::default());
    for &ray in rays {
        let segment = Segment {
            origin: ray.origin,
            dir: ray.dir,
            tmin: ray.tmin,
            tmax: ray.tmax,
        };
        let mut intersect = |prim: u32, t_max: f32| {
            intersect_triangle(mesh.vertices(prim as usize), &Ray { tmax: t_max, ..ray })
        };
        let expected = brute_force(mesh, &ray);
        let (closest, cost) = walk(&segment, Query::Closest, &mut intersect);
        let (any, any_cost) = walk(&segment, Query::Any, &mut intersect);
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
    let count = rays.len().max(1);
    eprintln!(
        "{name}: {hits} hits of {} rays agree with brute force ({ties} at tied distances); \
         {:.1} nodes and {:.1} triangles a ray (of {})",
        rays.len(),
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
        let (tree, _) = KdTree::build(&mesh.prims());
        let walk = |s: &Segment, q, f: &mut dyn FnMut(u32, f32) -> Option<f32>| tree.walk(s, q, f);
        let (hits, cost) = compare(name, &mesh, &walk, &rays(&mesh, 500, count));
        assert!(hits > count / 5, "{name}: only {hits} hits");
        // The walk must cull: far fewer triangles a ray than brute force tests.
        assert!(
            (cost.tests as usize) < count * mesh.triangles.len() / 100,
            "{name}: {cost:?}"
        );
        let boxes = tree.node_boxes();
        let (hits, _) = compare(
            &format!("{name} (node faces)"),
            &mesh,
            &walk,
            &face_rays(&mesh, &boxes, 501, count / 2),
        );
        assert!(hits > 0, "{name}: no hit along node faces");
    }
}

/// Rays along the faces and edges of the tree's nodes: origins on a face plane (often on an
/// edge, set from a vertex or from the box), directions in that plane (one component ±0) or
/// along the edge (axis-parallel), some starting outside the node, some on the mesh's vertices.
pub(super) fn face_rays(mesh: &Mesh, boxes: &[NodeBox], seed: u64, count: usize) -> Vec<Ray> {
    let mut rng = Rng::seeded(seed);
    (0..count)
        .map(|k| {
            let b = boxes[rng.below(boxes.len())];
            let a = rng.below(3);
            let (u, v) = ((a + 1) % 3, (a + 2) % 3);
            let mut origin = rng.in_box(b.lo, b.hi);
            origin[a] = if rng.unit() < 0.5 { b.lo[a] } else { b.hi[a] };
            let zero = if rng.unit() < 0.5 { -0.0 } else { 0.0 };
            let mut dir = Vec3::splat(zero);
            match k % 4 {
                0 => {
                    // In the face plane, through a vertex's coordinate.
                    let vertex = mesh.positions[rng.below(mesh.positions.len())];
                    origin[u] = vertex[u];
                    dir[u] = rng.range(-1.0, 1.0);
                    dir[v] = rng.range(-1.0, 1.0);
                }
                1 => {
                    // In the face plane, anywhere.
                    dir[u] = rng.range(-1.0, 1.0);
                    dir[v] = rng.range(-1.0, 1.0);
                }
                _ => {
                    // Along an edge: on two face planes, parallel to the third axis.
                    origin[u] = if rng.unit() < 0.5 { b.lo[u] } else { b.hi[u] };
                    let sign = if rng.unit() < 0.5 { -1.0 } else { 1.0 };
                    dir[v] = sign;
                    if k % 4 == 3 {
                        origin[v] -= sign * (b.hi[v] - b.lo[v]) * rng.range(0.0, 3.0);
                    }
                }
            }
            Ray {
                origin,
                dir,
                tmin: 0.0,
                tmax: f32::INFINITY,
            }
        })
        .collect()
}

/// Axis-aligned right triangles, whose boxes are flat and whose legs lie on their boxes' faces,
/// hit by rays aimed from afar at their vertices and legs: the hits lie on the triangles'
/// bounding planes, which the SAH picks for its planes.
pub(super) fn axis_aligned_targets() -> (Mesh, Vec<Ray>) {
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
    let rays = targets
        .iter()
        .step_by(3)
        .map(|&target| {
            let origin = Vec3::splat(0.5) + rng.direction() * rng.range(2.0, 50.0);
            Ray {
                origin,
                dir: target - origin,
                tmin: 0.0,
                tmax: f32::INFINITY,
            }
        })
        .collect();
    (mesh, rays)
}

#[test]
fn hits_on_planes_match_brute_force() {
    let (mesh, targets) = axis_aligned_targets();
    let (tree, stats) = KdTree::build(&mesh.prims());
    check_tree(&tree, &stats, &mesh.prims());
    let walk = |s: &Segment, q, f: &mut dyn FnMut(u32, f32) -> Option<f32>| tree.walk(s, q, f);
    let (hits, _) = compare("axis-aligned", &mesh, &walk, &targets);
    assert!(hits > targets.len() / 4, "{hits}");
    let boxes = tree.node_boxes();
    compare(
        "axis-aligned (node faces)",
        &mesh,
        &walk,
        &face_rays(&mesh, &boxes, 78, 3000),
    );
}

#[test]
fn median_tree_walks_the_same() {
    let mesh = bunny().expect("bunny");
    let (tree, _) = KdTree::build_with(&mesh.prims(), Split::Median, 2);
    let walk = |s: &Segment, q, f: &mut dyn FnMut(u32, f32) -> Option<f32>| tree.walk(s, q, f);
    compare("bunny (median)", &mesh, &walk, &rays(&mesh, 501, 5000));
}

/// The leaves of `walk` in order: within the segment, each range ordered, one after another
/// (a leaf begins where an earlier one ended or beyond); after `limit(t)`, none begins beyond
/// `t`, and the stream is a prefix of the unlimited one.
pub(super) fn check_stream(
    name: &str,
    ray: &Segment,
    mut leaves: impl FnMut(Option<f32>) -> Vec<Leaf>,
) {
    let all = leaves(None);
    let mut last_exit = f32::NEG_INFINITY;
    for leaf in &all {
        assert!(leaf.count > 0, "{name}: {leaf:?}");
        assert!(
            leaf.entry >= ray.tmin && leaf.exit <= ray.tmax,
            "{name}: {leaf:?}"
        );
        assert!(leaf.entry <= leaf.exit, "{name}: {leaf:?} on {ray:?}");
        assert!(
            leaf.entry >= last_exit,
            "{name}: {leaf:?} after {last_exit}"
        );
        last_exit = leaf.exit;
    }
    if let Some(middle) = all.get(all.len() / 2) {
        let t = (middle.entry + middle.exit) * 0.5;
        let limited = leaves(Some(t));
        assert!(limited.iter().all(|l| l.entry <= t), "{name}: limit {t}");
        assert!(limited.len() > all.len() / 2, "{name}: limit {t}");
        // The same leaves, those after the limit ending at it.
        for (got, full) in limited.iter().zip(&all) {
            let clipped = Leaf {
                exit: full.exit.min(t),
                ..*full
            };
            assert!(
                got == full || *got == clipped,
                "{name}: {got:?} for {full:?}"
            );
        }
    }
}

#[test]
fn stream_yields_leaves_in_t_order() {
    let mesh = bunny().expect("bunny");
    let (tree, _) = KdTree::build(&mesh.prims());
    for ray in rays(&mesh, 600, 2000) {
        let segment = Segment {
            origin: ray.origin,
            dir: ray.dir,
            tmin: ray.tmin,
            tmax: ray.tmax,
        };
        check_stream("bunny", &segment, |limit| {
            let mut out = Vec::new();
            let mut cost = WalkCost::default();
            if let Some(mut walk) = KdTreeWalk::begin(&tree, &segment) {
                while let Some(leaf) = walk.next_leaf(&mut cost) {
                    out.push(leaf);
                    // Limit once the leaf that holds `t` has come, as a query would.
                    if let Some(t) = limit.filter(|&t| leaf.exit >= t) {
                        walk.limit(t);
                    }
                }
            }
            out
        });
    }
}

/// Build speed on one and two threads, memory per triangle and the walk's cost; run with
/// `cargo test --release --lib kdtree_build_speed -- --ignored --nocapture`.
#[test]
#[ignore]
fn kdtree_build_speed() {
    for (name, mesh) in [
        ("bunny", bunny().expect("bunny")),
        ("dragon_res3", dragon_res3()),
        ("dragon", load("scenes/meshes/dragon.obj.gz")),
    ] {
        for threads in [1, 2] {
            let mut seconds = Vec::new();
            let mut last = None;
            for _ in 0..3 {
                let (tree, stats) = KdTree::build_with_threads(&mesh.prims(), threads);
                seconds.push(stats.build_seconds);
                last = Some((tree, stats));
            }
            seconds.sort_by(f64::total_cmp);
            let median = seconds[seconds.len() / 2];
            let (tree, stats) = last.expect("three builds");
            let walk =
                |s: &Segment, q, f: &mut dyn FnMut(u32, f32) -> Option<f32>| tree.walk(s, q, f);
            let (nodes, tests) = walk_cost(&mesh, &walk, 20_000);
            eprintln!(
                "{name}: {} triangles, {threads} threads: {:.1} ms; {} nodes ({} empty leaves \
                 of {}), depth {} (limit {}), {:.2} references and {:.1} B a triangle, SAH cost \
                 {:.2}; a ray visits {nodes:.1} nodes and tests {tests:.1} triangles",
                stats.primitives,
                median * 1e3,
                stats.nodes,
                stats.empty_leaves,
                stats.leaves,
                stats.max_depth,
                stats.depth_limit,
                stats.references as f64 / stats.primitives as f64,
                stats.bytes_per_primitive,
                stats.sah_cost,
            );
        }
    }
}

/// Mean nodes visited and triangles tested by a closest-hit walk of `count` rays of [`rays`].
pub(super) fn walk_cost(mesh: &Mesh, walk: &Walk, count: usize) -> (f64, f64) {
    let mut total = WalkCost::default();
    for ray in rays(mesh, 500, count) {
        let segment = Segment {
            origin: ray.origin,
            dir: ray.dir,
            tmin: ray.tmin,
            tmax: ray.tmax,
        };
        let (_, cost) = walk(&segment, Query::Closest, &mut |prim, tmax| {
            intersect_triangle(mesh.vertices(prim as usize), &Ray { tmax, ..ray })
        });
        total.nodes += cost.nodes;
        total.tests += cost.tests;
    }
    let n = count as f64;
    (f64::from(total.nodes) / n, f64::from(total.tests) / n)
}

/// A primitive's test cost weighs the SAH, as in the BVH's build: over 64 scattered boxes whose
/// test costs 8 triangle tests (the top level's objects in a scene of CSGs), the tree has more
/// leaves, each holding fewer boxes, than at cost 1; both trees are sound, and the stats' SAH
/// cost weighs the leaves' boxes by the same cost.
#[test]
fn costly_primitives_get_smaller_leaves() {
    let boxes = scattered_boxes();
    let boxes = Boxes { boxes: &boxes };
    let shape = |cost: f32| {
        let prims = Costed {
            prims: &boxes,
            cost,
        };
        let (tree, stats) = KdTree::build(&prims);
        check_tree(&tree, &stats, &prims);
        let counts: Vec<u32> = tree
            .nodes
            .iter()
            .filter(|n| n.is_leaf() && n.count > 0)
            .map(|n| n.count)
            .collect();
        assert!(stats.sah_cost > 0.0);
        (counts, stats.sah_cost, tree.sah_cost(1.0))
    };
    let (cheap, cheap_sah, _) = shape(1.0);
    let (costly, costly_sah, costly_unweighted) = shape(8.0);
    let max = |c: &[u32]| c.iter().copied().max().unwrap_or(0);
    assert!(
        costly.len() > cheap.len() && max(&costly) < max(&cheap),
        "leaves {costly:?} at cost 8, {cheap:?} at cost 1"
    );
    // The weighted figure is the tree's leaves at 8 times their cost, so it exceeds the same
    // tree's at cost 1, and the build at cost 1 is no better than this tree at cost 1.
    assert!(
        costly_sah > costly_unweighted,
        "{costly_sah} {costly_unweighted}"
    );
    assert!(
        cheap_sah <= costly_unweighted * 1.001,
        "{cheap_sah} {costly_unweighted}"
    );
}
