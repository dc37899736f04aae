//! The octree: leaves that reference exactly the primitives overlapping their grown boxes,
//! occupancy masks, the termination rule, bit-identical builds across thread counts, the depth
//! bound on degenerate inputs, the stream walk's order and limit, and the walk's closest and any
//! hit against brute force (the kd-tree tests' comparison and rays).

use glam::Vec3;

use super::bvh::{dragon_res3, load, meshes, rays};
use super::kdtree::{
    axis_aligned_targets, check_stream, compare, degenerate_meshes, degenerate_rays, face_rays,
    walk_cost,
};
use super::scenes::{bunny, soup, Mesh};
use crate::accel::bvh::{Query, Segment, WalkCost};
use crate::accel::kdtree::NodeBox;
use crate::accel::octree::{
    octant, Octree, OctreeNode, OctreeStats, OctreeWalk, MAX_DEPTH, MAX_LEAF_PRIMITIVES,
};
use crate::accel::{Boxes, Primitives};

fn overlaps_grown(tree: &Octree, prims: &impl Primitives, prim: u32, b: &NodeBox) -> bool {
    let (lo, hi) = tree.enlarged(b.lo, b.hi);
    prims.overlaps(prim as usize, lo, hi)
}

/// Every node reached once from the root, eight contiguous children, occupancy masks exactly
/// the children with references, leaf ranges that partition `references` with ascending
/// primitives, levels at most `MAX_DEPTH`, leaves over `MAX_LEAF_PRIMITIVES` only at
/// `MAX_DEPTH` or where no octant would hold fewer; every reference overlaps its leaf's grown
/// box, and every bounded primitive is referenced by every leaf whose grown box it overlaps,
/// among them one whose own box it overlaps. Returns the deepest leaf's level.
fn check_tree(tree: &Octree, prims: &impl Primitives) -> usize {
    let bounded: Vec<u32> = (0..prims.len() as u32)
        .filter(|&i| prims.bounds(i as usize).is_some())
        .collect();
    if bounded.is_empty() {
        assert!(tree.nodes.is_empty() && tree.references.is_empty());
        return 0;
    }
    let side = tree.max - tree.min;
    // A cube up to the rounding of `min + side`.
    assert!(
        side.max_element() - side.min_element() <= side.max_element() * 1e-6,
        "not a cube: {side}"
    );
    let boxes = tree.node_boxes();
    let mut parents = vec![0u32; tree.nodes.len()];
    let mut seen = vec![0u32; tree.references.len()];
    let mut deepest = 0;
    let mut pending = vec![0usize];
    let holds_references = |index: usize| {
        let n = tree.nodes[index];
        !n.is_leaf() || n.count > 0
    };
    while let Some(index) = pending.pop() {
        let (node, b) = (tree.nodes[index], boxes[index]);
        assert!(b.level <= MAX_DEPTH, "node {index} at level {}", b.level);
        assert_eq!(node.reserved, 0);
        if node.is_leaf() {
            deepest = deepest.max(b.level);
            assert_eq!(node.flags, OctreeNode::LEAF);
            let refs = tree.leaf_references(index);
            assert_eq!(refs.len(), node.count as usize, "{node:?}");
            let first = node.first as usize;
            for slot in &mut seen[first..first + refs.len()] {
                *slot += 1;
            }
            assert!(refs.windows(2).all(|w| w[0] < w[1]), "{node:?}");
            for &prim in refs {
                assert!(
                    overlaps_grown(tree, prims, prim, &b),
                    "leaf {index} references {prim}, which misses its grown box"
                );
            }
            if refs.len() > MAX_LEAF_PRIMITIVES && b.level < MAX_DEPTH {
                // The termination rule: splitting would separate nothing.
                for c in 0..8 {
                    let (lo, hi) = octant(b.lo, b.hi, c);
                    let (lo, hi) = tree.enlarged(lo, hi);
                    let count = refs
                        .iter()
                        .filter(|&&p| prims.overlaps(p as usize, lo, hi))
                        .count();
                    assert!(
                        count == 0 || count == refs.len(),
                        "leaf {index} of {} would split into {count}",
                        refs.len()
                    );
                }
            }
            continue;
        }
        assert_eq!(node.count, 0, "{node:?}");
        assert_eq!(node.flags >> 8, 0, "{node:?}");
        for c in 0..8 {
            let child = node.first as usize + c;
            parents[child] += 1;
            assert_eq!(node.occupied(c), holds_references(child), "{node:?}: {c}");
            let (lo, hi) = octant(b.lo, b.hi, c);
            assert_eq!((boxes[child].lo, boxes[child].hi), (lo, hi));
            pending.push(child);
        }
    }
    assert_eq!(parents[0], 0);
    assert!(parents[1..].iter().all(|&n| n == 1), "unreachable nodes");
    assert!(
        seen.iter().all(|&n| n == 1),
        "leaf ranges overlap or leave gaps"
    );

    for &prim in &bounded {
        let mut in_own_box = false;
        let mut pending = vec![0usize];
        while let Some(index) = pending.pop() {
            let (node, b) = (tree.nodes[index], boxes[index]);
            if !overlaps_grown(tree, prims, prim, &b) {
                continue;
            }
            if node.is_leaf() {
                assert!(
                    tree.leaf_references(index).binary_search(&prim).is_ok(),
                    "primitive {prim} overlaps leaf {index}'s grown box but is not in it"
                );
                in_own_box |= prims.overlaps(prim as usize, b.lo, b.hi);
            } else {
                pending.extend((0..8).map(|c| node.first as usize + c));
            }
        }
        assert!(
            in_own_box,
            "primitive {prim} is in no leaf whose box it meets"
        );
    }
    deepest
}

fn check_stats(tree: &Octree, stats: &OctreeStats, depth: usize) {
    assert_eq!(stats.max_depth, depth);
    assert_eq!(stats.nodes, tree.nodes.len());
    assert_eq!(stats.leaves, 1 + (tree.nodes.len() - 1) / 8 * 7);
    assert_eq!(stats.references, tree.references.len());
    assert_eq!(stats.bytes, 16 * stats.nodes + 4 * stats.references);
}

#[test]
fn layout_is_pinned() {
    assert_eq!(std::mem::size_of::<OctreeNode>(), 16);
    assert_eq!(std::mem::offset_of!(OctreeNode, first), 0);
    assert_eq!(std::mem::offset_of!(OctreeNode, count), 4);
    assert_eq!(std::mem::offset_of!(OctreeNode, flags), 8);
    assert_eq!(std::mem::offset_of!(OctreeNode, reserved), 12);
    let words: [u32; 4] = bytemuck::cast(OctreeNode::leaf(5, 6));
    assert_eq!(words, [5, 6, 0x8000_0000, 0]);
    let (tree, _) = Octree::build(&bunny().expect("bunny").prims());
    let record = tree.record(3, 4);
    assert_eq!(record.min, tree.min.extend(0.0).to_array());
    assert_eq!(record.max, tree.max.extend(0.0).to_array());
    assert_eq!(
        record.nodes,
        [3, tree.nodes.len() as u32, 4, tree.depth() as u32]
    );
}

#[test]
fn leaves_reference_exactly_the_overlapping_primitives() {
    for (name, mesh) in meshes() {
        let (tree, stats) = Octree::build_with_threads(&mesh.prims(), 2);
        let depth = check_tree(&tree, &mesh.prims());
        check_stats(&tree, &stats, depth);
        eprintln!("{name}: {stats:?}");
    }
}

#[test]
fn skipped_primitives_are_not_referenced() {
    let mut mesh = soup(11, 500, 0.05);
    mesh.push([Vec3::ZERO, Vec3::X, Vec3::X * 2.0]);
    mesh.push([Vec3::ZERO, Vec3::X, Vec3::splat(f32::NAN)]);
    mesh.triangles.push([0, 1, 1_000_000]);
    mesh.push([Vec3::ONE; 3]);
    let (tree, stats) = Octree::build(&mesh.prims());
    check_tree(&tree, &mesh.prims());
    assert_eq!(stats.skipped, 4);
    assert!(tree.references.iter().all(|&r| r < 500));
}

#[test]
fn builds_are_identical_across_thread_counts() {
    for (name, mesh) in meshes() {
        let (one, _) = Octree::build_with_threads(&mesh.prims(), 1);
        for threads in [2, 3, 8] {
            let (tree, _) = Octree::build_with_threads(&mesh.prims(), threads);
            assert_eq!(tree, one, "{name}: {threads} threads");
        }
    }
}

#[test]
fn depth_stays_bounded_on_degenerate_inputs() {
    for (name, mesh) in degenerate_meshes() {
        let (tree, stats) = Octree::build_with_threads(&mesh.prims(), 2);
        let depth = check_tree(&tree, &mesh.prims());
        check_stats(&tree, &stats, depth);
        eprintln!(
            "{name}: depth {depth}, {} nodes, {} leaves, {} references",
            stats.nodes, stats.leaves, stats.references
        );
        let walk = |s: &Segment, q, f: &mut dyn FnMut(u32, f32) -> Option<f32>| tree.walk(s, q, f);
        compare(name, &mesh, &walk, &rays(&mesh, 91, 1000));
        // At most a few copies of each triangle.
        assert!(
            stats.references <= 8 * mesh.triangles.len(),
            "{name}: {stats:?}"
        );
        if name == "identical" {
            assert_eq!(tree.nodes, [OctreeNode::leaf(0, 10_000)]);
        }
    }
}

#[test]
fn empty_and_single_primitive() {
    let empty = Mesh::default();
    let (tree, stats) = Octree::build(&empty.prims());
    assert!(tree.nodes.is_empty() && tree.references.is_empty());
    assert_eq!(stats.nodes, 0);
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
    let (tree, _) = Octree::build(&prims);
    check_tree(&tree, &prims);
    assert_eq!(tree.nodes, [OctreeNode::leaf(0, 1)]);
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
}

#[test]
fn degenerate_rays_end() {
    let mesh = soup(41, 2000, 0.05);
    let (tree, _) = Octree::build(&mesh.prims());
    let never = |_: u32, _: f32| None;
    degenerate_rays(
        &|s: &Segment| tree.walk(s, Query::Closest, never).1,
        tree.nodes.len(),
    );
}

#[test]
fn walk_matches_brute_force() {
    for (name, mesh, count) in [
        ("bunny", bunny().expect("bunny"), 10_000),
        ("dragon_res3", dragon_res3(), 2_000),
        ("soup", soup(7, 20_000, 0.02), 2_000),
    ] {
        let (tree, _) = Octree::build(&mesh.prims());
        let walk = |s: &Segment, q, f: &mut dyn FnMut(u32, f32) -> Option<f32>| tree.walk(s, q, f);
        let (hits, cost) = compare(name, &mesh, &walk, &rays(&mesh, 500, count));
        assert!(hits > count / 5, "{name}: only {hits} hits");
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

#[test]
fn hits_on_planes_match_brute_force() {
    let (mesh, targets) = axis_aligned_targets();
    let (tree, _) = Octree::build(&mesh.prims());
    check_tree(&tree, &mesh.prims());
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
fn stream_yields_leaves_in_t_order() {
    let mesh = bunny().expect("bunny");
    let (tree, _) = Octree::build(&mesh.prims());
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
            if let Some(mut walk) = OctreeWalk::begin(&tree, &segment) {
                while let Some(leaf) = walk.next_leaf(&mut cost) {
                    out.push(leaf);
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
/// `cargo test --release --lib octree_build_speed -- --ignored --nocapture`.
#[test]
#[ignore]
fn octree_build_speed() {
    for (name, mesh) in [
        ("bunny", bunny().expect("bunny")),
        ("dragon_res3", dragon_res3()),
        ("dragon", load("scenes/meshes/dragon.obj.gz")),
    ] {
        for threads in [1, 2] {
            let mut seconds = Vec::new();
            let mut last = None;
            for _ in 0..3 {
                let (tree, stats) = Octree::build_with_threads(&mesh.prims(), threads);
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
                 of {}), depth {}, {:.2} references and {:.1} B a triangle; a ray visits \
                 {nodes:.1} nodes and tests {tests:.1} triangles",
                stats.primitives,
                median * 1e3,
                stats.nodes,
                stats.empty_leaves,
                stats.leaves,
                stats.max_depth,
                stats.references as f64 / stats.primitives as f64,
                stats.bytes_per_primitive,
            );
        }
    }
}
