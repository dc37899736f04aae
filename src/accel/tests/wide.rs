//! The wide BVHs, both widths: every bounded primitive in exactly one leaf, quantized boxes that contain
//! their contents and are within one step of them, the walk's stack bound on every path,
//! bit-identical builds across thread counts, and the walk's closest and any hit against brute
//! force (the binary tree's checks, `super::bvh`).

use std::mem::size_of;

use glam::Vec3;

use super::bvh::{meshes, rays};
use super::kdtree::{compare, degenerate_meshes, Walk};
use super::scenes::{bunny, intersect_triangle, soup, Mesh, Ray};
use crate::accel::bvh::{Query, Segment, Split, WalkCost, MAX_LEAF_PRIMITIVES};
use crate::accel::wide::{Bvh4Node, Bvh8Node, WideBvh, WideNode, STACK_SIZE};
use crate::accel::{Boxes, Bvh, BvhNode, Primitives};
use crate::rng::Rng;

const NONE: u32 = u32::MAX;

/// Checks the tree against `prims` and returns the most pushes on any path from the root.
///
/// Every node but the root is one node's child once; each used slot holds a leaf of `1..=MAX_LEAF_PRIMITIVES` references in range or a node;
/// leaf ranges partition `references`, and every bounded primitive is in one of them; a node's
/// origin is the low corner of the exact union of its contents, and each child's quantized box
/// contains the child's exact contents and lies within one scale step of them on every side.
fn check_tree<N: WideNode>(tree: &WideBvh<N>, prims: &impl Primitives) -> usize {
    let bounded = (0..prims.len())
        .filter(|&i| prims.bounds(i).is_some())
        .count();
    assert_eq!(tree.references.len(), bounded);
    if bounded == 0 {
        assert!(tree.nodes.is_empty());
        return 0;
    }
    let mut seen_refs = vec![0u32; tree.references.len()];
    let mut parents = vec![0u32; tree.nodes.len()];
    let (lo, hi, pushes) = exact(tree, prims, 0, 0, &mut seen_refs, &mut parents);
    assert_eq!((lo, hi), tree.bounds, "root box");
    assert!(
        seen_refs.iter().all(|&n| n == 1),
        "leaf ranges overlap or miss"
    );
    let mut seen_prims = vec![0u32; prims.len()];
    for &p in &tree.references {
        seen_prims[p as usize] += 1;
    }
    for (i, &n) in seen_prims.iter().enumerate() {
        assert_eq!(n, u32::from(prims.bounds(i).is_some()), "primitive {i}");
    }
    assert_eq!(parents[0], 0);
    assert!(parents[1..].iter().all(|&n| n == 1), "unreachable nodes");
    pushes
}

/// The exact box of node `index`'s contents, checking it and its children (see [`check_tree`]),
/// and the most pushes on a path below it, `pushes` being those above.
fn exact<N: WideNode>(
    tree: &WideBvh<N>,
    prims: &impl Primitives,
    index: usize,
    pushes: usize,
    seen_refs: &mut [u32],
    parents: &mut [u32],
) -> (Vec3, Vec3, usize) {
    let node = tree.nodes[index];
    let children: Vec<u32> = (0..N::WIDTH).map(|i| node.child(i)).collect();
    let used = children.iter().filter(|&&c| c != NONE).count();
    assert!((1..=N::WIDTH).contains(&used), "node {index}: {node:?}");
    let below = pushes + used - 1;
    let mut deepest = below;
    let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    let mut boxes = Vec::new();
    for (slot, &child) in children.iter().enumerate() {
        if child == NONE {
            continue;
        }
        let (count, first) = (child & 7, (child >> 3) as usize);
        let (c_lo, c_hi) = if count > 0 {
            assert!(count as usize <= MAX_LEAF_PRIMITIVES);
            let (mut c_lo, mut c_hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
            let range = first..first + count as usize;
            for (seen, &prim) in seen_refs[range.clone()]
                .iter_mut()
                .zip(&tree.references[range])
            {
                *seen += 1;
                let (p_lo, p_hi) = prims
                    .bounds(prim as usize)
                    .expect("referenced primitive has bounds");
                (c_lo, c_hi) = (c_lo.min(p_lo), c_hi.max(p_hi));
            }
            (c_lo, c_hi)
        } else {
            parents[first] += 1;
            let (c_lo, c_hi, d) = exact(tree, prims, first, below, seen_refs, parents);
            deepest = deepest.max(d);
            (c_lo, c_hi)
        };
        (lo, hi) = (lo.min(c_lo), hi.max(c_hi));
        boxes.push((slot, c_lo, c_hi));
    }
    assert_eq!(Vec3::from_array(node.origin()), lo, "node {index}: origin");
    let scales = Vec3::from_array(node.scales());
    for (slot, c_lo, c_hi) in boxes {
        let (q_lo, q_hi) = node.child_box(slot);
        let (q_lo, q_hi) = (Vec3::from_array(q_lo), Vec3::from_array(q_hi));
        assert!(
            q_lo.cmple(c_lo).all() && c_hi.cmple(q_hi).all(),
            "node {index} slot {slot}: {q_lo} {q_hi} does not contain {c_lo} {c_hi}"
        );
        assert!(
            (c_lo - q_lo).cmple(scales).all() && (q_hi - c_hi).cmple(scales).all(),
            "node {index} slot {slot}: {q_lo} {q_hi} is more than a step {scales} from {c_lo} \
             {c_hi}"
        );
    }
    // The scale is the smallest power of two that spans the node in 255 steps.
    for a in 0..3 {
        let extent = f64::from(hi[a]) - f64::from(lo[a]);
        let scale = f64::from(scales[a]);
        assert!(255.0 * scale >= extent, "node {index} axis {a}");
        assert!(
            scale <= f64::from(f32::MIN_POSITIVE) || 255.0 * scale / 2.0 < extent,
            "node {index} axis {a}: scale {scale} for {extent}"
        );
    }
    (lo, hi, deepest)
}

/// [`compare`] of `tree`'s walk over `count` rays of [`rays`].
fn compare_walk<N: WideNode>(
    name: &str,
    mesh: &Mesh,
    tree: &WideBvh<N>,
    count: usize,
    seed: u64,
) -> (usize, WalkCost) {
    let walk: &Walk = &|s, q, f| tree.walk(s, q, f);
    compare(name, mesh, walk, &rays(mesh, seed, count))
}

#[test]
fn every_primitive_is_in_one_leaf_of_containing_boxes() {
    every_primitive_in_one_leaf::<Bvh4Node>();
    every_primitive_in_one_leaf::<Bvh8Node>();
}

fn every_primitive_in_one_leaf<N: WideNode>() {
    let degenerate: Vec<_> = degenerate_meshes()
        .into_iter()
        .map(|(n, m)| (n, m, false))
        .collect();
    let ordinary = meshes().into_iter().map(|(n, m)| (n, m, true));
    for (name, mesh, ordinary) in ordinary.chain(degenerate) {
        let (tree, stats) = WideBvh::<N>::build(&mesh.prims());
        let pushes = check_tree(&tree, &mesh.prims());
        assert!(pushes <= STACK_SIZE, "{name}: {pushes} pushes");
        // Nodes of ordinary meshes are mostly full: at most 0.6 of the binary tree's interior
        // nodes (a third, were every node full; leaves cannot be opened).
        let (binary, _) = Bvh::build(&mesh.prims());
        let interior = binary.nodes.iter().filter(|n| !n.is_leaf()).count();
        eprintln!(
            "{name}, width {}: {} nodes for {interior} binary interior nodes, depth {}, {pushes} \
             pushes at most, {:.1} B/triangle, SAH cost {:.2}",
            N::WIDTH,
            stats.nodes,
            stats.max_depth,
            stats.bytes_per_primitive,
            stats.sah_cost
        );
        if ordinary {
            assert!(5 * stats.nodes <= 3 * interior.max(1), "{name}: {stats:?}");
        }
        assert_eq!(
            stats.bytes,
            size_of::<N>() * stats.nodes + 4 * stats.references
        );
    }
}

#[test]
fn skipped_primitives_are_not_referenced() {
    skipped_primitives::<Bvh4Node>();
    skipped_primitives::<Bvh8Node>();
}

fn skipped_primitives<N: WideNode>() {
    let boxes = [
        (Vec3::ZERO, Vec3::ONE),
        (Vec3::splat(f32::NAN), Vec3::ONE),
        (Vec3::splat(2.0), Vec3::splat(3.0)),
        (Vec3::ONE, Vec3::splat(f32::INFINITY)),
    ];
    let prims = Boxes { boxes: &boxes };
    let (tree, stats) = WideBvh::<N>::build(&prims);
    assert_eq!(stats.skipped, 2);
    let mut refs = tree.references.clone();
    refs.sort_unstable();
    assert_eq!(refs, [0, 2]);
    check_tree(&tree, &prims);
}

#[test]
fn builds_are_identical_across_thread_counts() {
    identical_builds::<Bvh4Node>();
    identical_builds::<Bvh8Node>();
}

fn identical_builds<N: WideNode>() {
    for (name, mesh) in meshes() {
        let (one, _) = WideBvh::<N>::build_with(&mesh.prims(), Split::Sah, 1);
        for threads in [2, 3] {
            let (tree, _) = WideBvh::<N>::build_with(&mesh.prims(), Split::Sah, threads);
            assert!(tree == one, "{name}: {threads} threads, width {}", N::WIDTH);
        }
    }
}

/// A binary tree of triangles by hand: a leaf of one, or two subtrees.
enum Shape {
    Leaf(usize),
    Node(Box<Shape>, Box<Shape>),
}

/// Flattens `shape` into `nodes` at `index` (siblings adjacent, as the builder lays them out),
/// appending its leaves' triangles to `references`; returns its box.
fn flatten(
    shape: &Shape,
    prims: &impl Primitives,
    index: usize,
    nodes: &mut Vec<BvhNode>,
    references: &mut Vec<u32>,
) -> (Vec3, Vec3) {
    let (lo, hi, left_or_first, count) = match shape {
        Shape::Leaf(t) => {
            references.push(*t as u32);
            let (lo, hi) = prims.bounds(*t).expect("a triangle has bounds");
            (lo, hi, references.len() as u32 - 1, 1)
        }
        Shape::Node(a, b) => {
            let left = nodes.len();
            nodes.extend([BvhNode::default(); 2]);
            let (a_lo, a_hi) = flatten(a, prims, left, nodes, references);
            let (b_lo, b_hi) = flatten(b, prims, left + 1, nodes, references);
            (a_lo.min(b_lo), a_hi.max(b_hi), left as u32, 0)
        }
    };
    nodes[index] = BvhNode {
        lo: lo.to_array(),
        left_or_first,
        hi: hi.to_array(),
        count,
    };
    (lo, hi)
}

#[test]
fn the_stack_bound_holds_where_the_binary_tree_is_deepest() {
    stack_bound::<Bvh4Node>();
    stack_bound::<Bvh8Node>();
}

fn stack_bound<N: WideNode>() {
    // A spine as deep as binary trees go (bvh::MAX_DEPTH): each spine node's children are the
    // rest of the spine, small, and a large subtree of three triangles two levels deep. The
    // collapse opens the large side twice, so each wide node would hold the spine and three
    // subtrees and push 3 a spine level, 90 in all, but for the stack bound.
    let levels = crate::accel::bvh::MAX_DEPTH - 2;
    let mut mesh = Mesh::default();
    let mut triangle = |x0: f32, x1: f32, h: f32| {
        mesh.push([
            Vec3::new(x0, 0.0, 0.0),
            Vec3::new(x1, h, 0.0),
            Vec3::new(x0, 0.0, h),
        ]);
        mesh.triangles.len() - 1
    };
    // Level k lies in x ∈ [3^-(k+1), 3^-k], below 3^-k in y and z; the levels below it in a
    // third of that.
    let mut big = Vec::new();
    for k in 0..levels {
        let (a, b) = (3f32.powi(-(k as i32) - 1), 3f32.powi(-(k as i32)));
        let w = (b - a) / 3.0;
        let ts = [0, 1, 2].map(|i| triangle(a + i as f32 * w, a + (i + 1) as f32 * w, b));
        big.push(Shape::Node(
            Box::new(Shape::Node(
                Box::new(Shape::Leaf(ts[0])),
                Box::new(Shape::Leaf(ts[1])),
            )),
            Box::new(Shape::Leaf(ts[2])),
        ));
    }
    let end = 3f32.powi(-(levels as i32) - 1);
    let mut spine = Shape::Leaf(triangle(0.0, end, end));
    for subtree in big.into_iter().rev() {
        spine = Shape::Node(Box::new(spine), Box::new(subtree));
    }
    let prims = mesh.prims();
    let (mut nodes, mut references) = (vec![BvhNode::default()], Vec::new());
    flatten(&spine, &prims, 0, &mut nodes, &mut references);
    let binary = Bvh { nodes, references };
    assert_eq!(binary.depth(), crate::accel::bvh::MAX_DEPTH);
    let tree = WideBvh::<N>::collapse(binary);
    let pushes = check_tree(&tree, &prims);
    eprintln!(
        "spine, width {}: {pushes} pushes, depth {}",
        N::WIDTH,
        tree.depth()
    );
    // Opening one more child would have pushed past the stack.
    assert!(
        pushes <= STACK_SIZE && pushes > STACK_SIZE - 3,
        "width {}: {pushes}",
        N::WIDTH
    );
    compare_walk("spine", &mesh, &tree, 2000, 91);
}

#[test]
fn empty_and_single_primitive() {
    empty_and_single::<Bvh4Node>();
    empty_and_single::<Bvh8Node>();
}

fn empty_and_single<N: WideNode>() {
    let empty = Mesh::default();
    let (tree, stats) = WideBvh::<N>::build(&empty.prims());
    assert!(tree.nodes.is_empty() && tree.references.is_empty());
    assert_eq!((stats.nodes, stats.sah_cost), (0, 0.0));
    let ray = Segment {
        origin: Vec3::new(-5.0, 0.0, 0.0),
        dir: Vec3::X,
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    let (hit, cost) = tree.walk(&ray, Query::Closest, |_, _| panic!("no primitive"));
    assert_eq!((hit, cost), (None, WalkCost::default()));

    let boxes = [(Vec3::splat(-1.0), Vec3::splat(1.0))];
    let (tree, _) = WideBvh::<N>::build(&Boxes { boxes: &boxes });
    assert_eq!(tree.nodes.len(), 1);
    let children: Vec<u32> = (0..N::WIDTH).map(|i| tree.nodes[0].child(i)).collect();
    assert_eq!(children[0], 1);
    assert!(children[1..].iter().all(|&c| c == NONE), "{children:?}");
    check_tree(&tree, &Boxes { boxes: &boxes });
    // The root node and then its one leaf.
    let (hit, cost) = tree.walk(&ray, Query::Closest, |p, _| Some(p as f32 + 4.0));
    assert_eq!(hit, Some((0, 4.0)));
    assert_eq!(cost, WalkCost { nodes: 2, tests: 1 });
    let away = Segment {
        dir: -Vec3::X,
        ..ray
    };
    let (hit, cost) = tree.walk(&away, Query::Closest, |_, _| panic!("culled"));
    assert_eq!((hit, cost), (None, WalkCost::default()));
}

#[test]
fn degenerate_rays_end() {
    degenerate_rays::<Bvh4Node>();
    degenerate_rays::<Bvh8Node>();
}

fn degenerate_rays<N: WideNode>() {
    let mesh = soup(41, 2000, 0.05);
    let (tree, _) = WideBvh::<N>::build(&mesh.prims());
    super::bvh::degenerate_rays(
        &|s: &Segment| tree.walk(s, Query::Closest, |_, _| None).1.nodes,
        (tree.nodes.len() + tree.leaves()) as u32,
    );
}

#[test]
fn walk_matches_brute_force() {
    walk_against_brute_force::<Bvh4Node>();
    walk_against_brute_force::<Bvh8Node>();
}

fn walk_against_brute_force<N: WideNode>() {
    for (name, mesh, count) in [
        ("bunny", bunny().expect("bunny"), 10_000),
        ("dragon_res3", super::bvh::dragon_res3(), 2_000),
        ("soup", soup(7, 20_000, 0.02), 2_000),
    ] {
        let (tree, _) = WideBvh::<N>::build(&mesh.prims());
        let (binary, _) = Bvh::build(&mesh.prims());
        let (hits, cost) = compare_walk(name, &mesh, &tree, count, 500);
        assert!(hits > count / 5, "{name}: only {hits} hits");
        // The same leaves, fewer nodes on the way: the binary walk over the same rays tests as
        // many triangles or fewer (the quantized boxes are looser) and enters more nodes.
        let mut binary_cost = WalkCost::default();
        for ray in rays(&mesh, 500, count) {
            let (_, c) = binary.walk(&segment(&ray), Query::Closest, |p, tmax| {
                intersect_triangle(mesh.vertices(p as usize), &Ray { tmax, ..ray })
            });
            binary_cost.nodes += c.nodes;
            binary_cost.tests += c.tests;
        }
        eprintln!("{name}: {}-wide {cost:?}, binary {binary_cost:?}", N::WIDTH);
        assert!(cost.nodes < binary_cost.nodes, "{name}");
        assert!(cost.tests >= binary_cost.tests, "{name}");
        assert!(
            f64::from(cost.tests) < 1.25 * f64::from(binary_cost.tests),
            "{name}: quantization loosened the boxes too much"
        );
    }
}

/// A ray with zero direction components, which the walk moves along those axes at
/// `BVH4_MIN_DIRECTION` and leaves their slabs only once past them, culls each child's box
/// along them as tightly as the same rays tilted off the axis by 10⁻⁴: it enters about as many
/// nodes and tests about as many triangles. (Leaving those slabs at +∞ only where the ray is past
/// the node's whole extent, a cheaper test per node, entered 3.8× the nodes and tested 4.1× the
/// triangles.)
#[test]
fn axis_parallel_rays_cull_nearly_as_tilted_ones() {
    axis_parallel_culling::<Bvh4Node>();
    axis_parallel_culling::<Bvh8Node>();
}

fn axis_parallel_culling<N: WideNode>() {
    let mesh = bunny().expect("bunny");
    let (tree, _) = WideBvh::<N>::build(&mesh.prims());
    let (lo, hi) = tree.bounds;
    let extent = hi - lo;
    let mut costs = [WalkCost::default(); 2];
    let mut hits = [0usize; 2];
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for sign in [1.0f32, -1.0] {
            for i in 0..24 {
                for j in 0..24 {
                    let mut origin = lo + extent * 0.5;
                    origin[u] = lo[u] + extent[u] * (i as f32 + 0.5) / 24.0;
                    origin[v] = lo[v] + extent[v] * (j as f32 + 0.5) / 24.0;
                    origin[axis] =
                        if sign > 0.0 { lo[axis] } else { hi[axis] } - sign * extent[axis];
                    let mut parallel = Vec3::ZERO;
                    parallel[axis] = sign;
                    let mut tilted = parallel;
                    tilted[u] = 1e-4;
                    tilted[v] = -1e-4;
                    for (k, dir) in [parallel, tilted].into_iter().enumerate() {
                        let ray = Ray {
                            origin,
                            dir,
                            tmin: 0.0,
                            tmax: f32::INFINITY,
                        };
                        let (hit, cost) = tree.walk(&segment(&ray), Query::Closest, |p, tmax| {
                            intersect_triangle(mesh.vertices(p as usize), &Ray { tmax, ..ray })
                        });
                        hits[k] += usize::from(hit.is_some());
                        costs[k].nodes += cost.nodes;
                        costs[k].tests += cost.tests;
                    }
                }
            }
        }
    }
    eprintln!(
        "{}-wide: axis-parallel {:?}, tilted {:?}, hits {hits:?}",
        N::WIDTH,
        costs[0],
        costs[1]
    );
    assert!(hits[0] > 1000 && hits[0].abs_diff(hits[1]) < 20, "{hits:?}");
    assert!(costs[0].nodes < costs[1].nodes * 5 / 4, "{costs:?}");
    assert!(costs[0].tests < costs[1].tests * 5 / 4, "{costs:?}");
}

/// Far from the origin, near the walk's coordinate limit, and at scales where the node scales
/// bottom out at the smallest normal exponent, the walk still agrees with brute force.
#[test]
fn walks_far_out_and_at_tiny_scales() {
    far_out_and_tiny::<Bvh4Node>();
    far_out_and_tiny::<Bvh8Node>();
}

fn far_out_and_tiny<N: WideNode>() {
    for (name, scale, offset) in [
        ("far out", 1e15, Vec3::new(3e16, -2e16, 1e16)),
        ("tiny", 1e-30, Vec3::new(2e-30, 0.0, -1e-30)),
        ("tinier", 1e-36, Vec3::ZERO),
    ] {
        let mut mesh = soup(11, 3000, 0.03);
        for p in &mut mesh.positions {
            *p = *p * scale + offset;
        }
        let (tree, _) = WideBvh::<N>::build(&mesh.prims());
        check_tree(&tree, &mesh.prims());
        let (hits, _) = compare_walk(name, &mesh, &tree, 1000, 17);
        assert!(hits > 100, "{name}: {hits} hits");
    }
}

#[test]
fn median_tree_walks_the_same() {
    let mesh = bunny().expect("bunny");
    let (tree, _) = WideBvh::<Bvh4Node>::build_with(&mesh.prims(), Split::Median, 2);
    check_tree(&tree, &mesh.prims());
    compare_walk("bunny (median)", &mesh, &tree, 5000, 501);
    let (tree, _) = WideBvh::<Bvh8Node>::build_with(&mesh.prims(), Split::Median, 2);
    check_tree(&tree, &mesh.prims());
    compare_walk("bunny (median, 8-wide)", &mesh, &tree, 5000, 502);
}

/// By the 0–1 principle, a comparator network sorts every input iff it sorts every input of
/// zeros and ones.
#[test]
fn the_sorting_networks_sort() {
    fn sorts<N: WideNode>() {
        for bits in 0u32..1 << N::WIDTH {
            let mut keys: Vec<u32> = (0..N::WIDTH).map(|i| (bits >> i) & 1).collect();
            for &(a, b) in N::NETWORK {
                if keys[b] < keys[a] {
                    keys.swap(a, b);
                }
            }
            assert!(
                keys.windows(2).all(|w| w[0] <= w[1]),
                "width {}: {bits:b}",
                N::WIDTH
            );
        }
    }
    sorts::<Bvh4Node>();
    sorts::<Bvh8Node>();
    assert_eq!((Bvh4Node::NETWORK.len(), Bvh8Node::NETWORK.len()), (5, 19));
}

#[test]
fn node_words_are_pinned() {
    let node = Bvh4Node {
        origin: [1, 2, 3],
        exponents: 4,
        lo: [5, 6, 7, 0],
        hi: [8, 9, 10, 0],
        children: [11, 12, 13, 14],
    };
    let words: &[u32] = bytemuck::cast_slice(std::slice::from_ref(&node));
    assert_eq!(words, [1, 2, 3, 4, 5, 6, 7, 0, 8, 9, 10, 0, 11, 12, 13, 14]);
    // The 8-wide node's bound words as glsl/common/bvh8_walk.glsl reads them, and a byte of
    // each: child 5's low y bound is byte 1 of lo[3] (the second word of axis y).
    let node = Bvh8Node {
        origin: [1, 2, 3],
        exponents: 4,
        lo: [5, 6, 7 << 8, 8 << 8, 9, 10],
        hi: [11, 12, 13, 14, 15, 16],
        children: [17, 18, 19, 20, 21, 22, 23, 24],
    };
    let words: &[u32] = bytemuck::cast_slice(std::slice::from_ref(&node));
    assert_eq!(
        words,
        [
            1, 2, 3, 4, 5, 6, 1792, 2048, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22,
            23, 24
        ]
    );
    assert_eq!((node.bound(false, 1, 5), node.bound(false, 1, 1)), (8, 7));
    assert_eq!((node.bound(true, 2, 4), node.child(7)), (16, 24));
    let parts = Bvh8Node::from_parts(
        [1, 2, 3],
        4,
        &[[[1, 2, 3], [4, 5, 6]]; 6],
        &[17, 18, 19, 20, 21, 22, 23, 24],
    );
    for i in 0..8 {
        let expected = if i < 6 { [1, 2, 3, 4, 5, 6] } else { [0; 6] };
        let bounds = [false, true].map(|high| [0, 1, 2].map(|a| parts.bound(high, a, i)));
        assert_eq!(bounds.concat(), expected, "child {i}");
    }
}

fn segment(ray: &Ray) -> Segment {
    Segment {
        origin: ray.origin,
        dir: ray.dir,
        tmin: ray.tmin,
        tmax: ray.tmax,
    }
}

/// How much of a batch of 8 lanes does useful work, for rays like the grid suite's through the
/// bunny's 4-wide tree: on a SIMD device (lavapipe's 8 lanes) a batch walks until its costliest
/// ray is done, so its cost is at least its costliest lane's. Prints, per ray set, the mean cost
/// of a ray over that of its batch's costliest (cost: nodes entered plus half the triangles
/// tested, two a pass), for the rays in order and for those alone that enter the root box, as
/// a prepass that compacted them would leave them; checks that each is a share, and that
/// compacting raises the random rays' by more than 0.1. Run with `cargo test --release --lib
/// batch_divergence -- --ignored --nocapture`.
#[test]
#[ignore]
fn batch_divergence() {
    let mesh = bunny().expect("bunny");
    let (tree, _) = WideBvh::<Bvh4Node>::build(&mesh.prims());
    let (lo, hi) = tree.bounds;
    let center = (lo + hi) * 0.5;
    let half = (hi - lo) * 0.5;
    let size = 512usize;
    // As the grid suite frames the mesh: from +z, the bounds' front face filling a 45° image.
    let tan = (0.5 * 45.0f32.to_radians()).tan();
    let eye = center + Vec3::new(0.0, 0.0, half.x.max(half.y) / tan + half.z);
    let primary = (0..size * size)
        .map(|p| {
            let x = ((p % size) as f32 + 0.5) / size as f32 * 2.0 - 1.0;
            let y = 1.0 - ((p / size) as f32 + 0.5) / size as f32 * 2.0;
            ray_from(eye, Vec3::new(x * tan, y * tan, -1.0).normalize())
        })
        .collect::<Vec<_>>();
    // As the grid suite draws them: origins uniform in the bounds enlarged 1.5×, directions
    // uniform on the sphere.
    let mut rng = Rng::seeded(1);
    let random = (0..size * size)
        .map(|_| {
            ray_from(
                rng.in_box(center - half * 1.5, center + half * 1.5),
                rng.direction(),
            )
        })
        .collect::<Vec<_>>();
    for (name, rays) in [("camera", primary), ("random", random)] {
        let costs: Vec<WalkCost> = rays
            .iter()
            .map(|ray| {
                tree.walk(&segment(ray), Query::Closest, |p, tmax| {
                    intersect_triangle(mesh.vertices(p as usize), &Ray { tmax, ..*ray })
                })
                .1
            })
            .collect();
        let entered: Vec<WalkCost> = costs.iter().copied().filter(|c| c.nodes > 0).collect();
        let mut shares = Vec::new();
        for (order, list) in [("in order", &costs), ("entering the root box", &entered)] {
            let cost = |c: &WalkCost| c.nodes as f64 + 0.5 * c.tests as f64;
            let batches: f64 = list
                .chunks(8)
                .map(|b| b.iter().map(cost).fold(0.0, f64::max))
                .sum();
            let mean: f64 = list
                .chunks(8)
                .map(|b| b.iter().map(cost).sum::<f64>() / b.len() as f64)
                .sum();
            eprintln!(
                "{name} rays, {order}: {} rays, {:.2} nodes and {:.2} tests a ray; a ray's cost \
                 over its batch's costliest: {:.3}",
                list.len(),
                list.iter().map(|c| c.nodes as f64).sum::<f64>() / list.len() as f64,
                list.iter().map(|c| c.tests as f64).sum::<f64>() / list.len() as f64,
                mean / batches
            );
            shares.push(mean / batches);
        }
        // Each is a share of a batch's cost; compacting the random rays raises theirs well
        // (docs/BENCHMARKS.md, "What a batch's divergence costs").
        assert!(
            shares.iter().all(|&s| s > 0.0 && s <= 1.0),
            "{name}: {shares:?}"
        );
        assert!(
            name != "random" || shares[1] > shares[0] + 0.1,
            "{name}: {shares:?}"
        );
    }
}

fn ray_from(origin: Vec3, dir: Vec3) -> Ray {
    Ray {
        origin,
        dir,
        tmin: 0.0,
        tmax: f32::INFINITY,
    }
}
