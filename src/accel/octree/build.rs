//! The octree build: bounds of every primitive (parallel over contiguous chunks), the root cube,
//! then a top-down subdivision in which each node hands its primitives to the octants whose
//! grown boxes they overlap; a large node's upper four octants build on another thread while
//! one is free. Last, the tree is flattened depth first, the eight
//! children of a node contiguous.
//!
//! A primitive's bounds, clipped to the node's grown box, decide most octants without an overlap
//! test: an octant whose grown box they miss does not get it, and one whose grown box contains
//! them gets it (all of the primitive's part in the node lies in it). Only the octants in
//! between ask [`Primitives::overlaps`].
//!
//! Each node depends only on its box and its primitives (ascending), so the tree is
//! bit-identical whatever the number of threads.

use std::time::Instant;

use glam::Vec3;

use super::{octant, Octree, OctreeNode, OctreeStats, MAX_DEPTH, MAX_LEAF_PRIMITIVES};
use crate::accel::builder::{in_chunks, valid_bounds, Workers};
use crate::accel::kdtree::{enlarged, spatial_margin};
use crate::accel::{Grid, Primitives};

/// Below this many primitives a node's children build on the calling thread.
const PARALLEL_MIN_PRIMITIVES: usize = 4096;

/// What every node's build reads.
struct Context<'a, P> {
    prims: &'a P,
    /// Bounds by primitive index (unbounded primitives are never referenced).
    bounds: Vec<(Vec3, Vec3)>,
    margin: f32,
}

/// A built subtree, before flattening.
enum Tree {
    Leaf(Vec<u32>),
    Interior(Box<[Tree; 8]>),
}

impl Tree {
    fn is_empty(&self) -> bool {
        matches!(self, Tree::Leaf(p) if p.is_empty())
    }
}

/// Builds the octree; `threads >= 1`.
pub(super) fn build(prims: &impl Primitives, threads: usize) -> (Octree, OctreeStats) {
    let start = Instant::now();
    let offered = prims.len();
    let usable = offered.min(u32::MAX as usize);
    if usable < offered {
        log::warn!(
            "octree: {} primitives past index u32::MAX are skipped",
            offered - usable
        );
    }
    let bounds_threads = if usable < PARALLEL_MIN_PRIMITIVES {
        1
    } else {
        threads
    };
    let bounds: Vec<Option<(Vec3, Vec3)>> = in_chunks(usable, bounds_threads, |range| {
        range
            .map(|i| prims.bounds(i).filter(|&(lo, hi)| valid_bounds(lo, hi)))
            .collect::<Vec<_>>()
    })
    .concat();
    let union = bounds
        .iter()
        .flatten()
        .copied()
        .reduce(|(lo, hi), (b_lo, b_hi)| (lo.min(b_lo), hi.max(b_hi)));
    // `i < u32::MAX` by the `usable` cap.
    let bounded: Vec<u32> = (0..usable)
        .filter(|&i| bounds[i].is_some())
        .map(|i| i as u32)
        .collect();

    let mut tree = Octree::default();
    if union.is_some() {
        let (lo, hi) = Grid::padded_box(union);
        let side = (hi - lo).max_element();
        // `lo + side` may round below `hi` on the longest axis.
        let (min, max) = (lo, (lo + Vec3::splat(side)).max(hi));
        let margin = spatial_margin(min, max);
        let ctx = Context {
            prims,
            bounds: bounds
                .iter()
                .map(|b| b.unwrap_or((Vec3::ZERO, Vec3::ZERO)))
                .collect(),
            margin,
        };
        let workers = Workers::new(threads);
        let built = subtree(&ctx, (min, max), bounded, 0, &workers);
        tree = Octree {
            min,
            max,
            margin,
            nodes: vec![OctreeNode::default()],
            references: Vec::new(),
        };
        flatten(&built, 0, &mut tree);
    }

    let boxes = tree.node_boxes();
    let bytes = tree.bytes();
    let stats = OctreeStats {
        build_seconds: start.elapsed().as_secs_f64(),
        primitives: offered,
        skipped: offered - bounded_count(&bounds),
        nodes: tree.nodes.len(),
        leaves: tree.nodes.iter().filter(|n| n.is_leaf()).count(),
        empty_leaves: tree
            .nodes
            .iter()
            .filter(|n| n.is_leaf() && n.count == 0)
            .count(),
        max_depth: boxes.iter().map(|b| b.level).max().unwrap_or(0),
        references: tree.references.len(),
        bytes,
        bytes_per_primitive: if offered > 0 {
            bytes as f64 / offered as f64
        } else {
            0.0
        },
    };
    log::debug!("octree built: {stats:?}");
    (tree, stats)
}

fn bounded_count(bounds: &[Option<(Vec3, Vec3)>]) -> usize {
    bounds.iter().flatten().count()
}

/// The subtree of the node `(lo, hi)` at `level` holding `prims` (ascending).
fn subtree<P: Primitives>(
    ctx: &Context<P>,
    (lo, hi): (Vec3, Vec3),
    prims: Vec<u32>,
    level: usize,
    workers: &Workers,
) -> Tree {
    let n = prims.len();
    if n <= MAX_LEAF_PRIMITIVES || level >= MAX_DEPTH {
        return Tree::Leaf(prims);
    }
    let octants = distribute(ctx, (lo, hi), &prims);
    // Splitting separates nothing when every occupied octant would hold all of them.
    if octants.iter().all(|o| o.is_empty() || o.len() == n) {
        return Tree::Leaf(prims);
    }
    drop(prims);
    let boxes: [(Vec3, Vec3); 8] = std::array::from_fn(|c| octant(lo, hi, c));
    let boxes = &boxes;
    let mut lower: Vec<(usize, Vec<u32>)> = octants.into_iter().enumerate().collect();
    let children: Vec<Tree> = if n >= PARALLEL_MIN_PRIMITIVES && workers.take() {
        // Octants 4–7 on a free thread, which is free again once they are built.
        let upper = lower.split_off(4);
        std::thread::scope(|scope| {
            let upper = scope.spawn(move || {
                let trees = upper
                    .into_iter()
                    .map(|(c, list)| subtree(ctx, boxes[c], list, level + 1, workers))
                    .collect::<Vec<_>>();
                workers.give_back(1);
                trees
            });
            let mut children: Vec<Tree> = lower
                .into_iter()
                .map(|(c, list)| subtree(ctx, boxes[c], list, level + 1, workers))
                .collect();
            children.extend(
                upper
                    .join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic)),
            );
            children
        })
    } else {
        lower
            .into_iter()
            .map(|(c, list)| subtree(ctx, boxes[c], list, level + 1, workers))
            .collect()
    };
    match <[Tree; 8]>::try_from(children) {
        Ok(children) => Tree::Interior(Box::new(children)),
        Err(_) => unreachable!("eight octants"),
    }
}

/// The primitives of each octant of the node `(lo, hi)`: those of `prims` that overlap the
/// octant's grown box, ascending.
fn distribute<P: Primitives>(
    ctx: &Context<P>,
    (lo, hi): (Vec3, Vec3),
    prims: &[u32],
) -> [Vec<u32>; 8] {
    let (g_lo, g_hi) = enlarged(lo, hi, ctx.margin);
    let grown: [(Vec3, Vec3); 8] = std::array::from_fn(|c| {
        let (c_lo, c_hi) = octant(lo, hi, c);
        enlarged(c_lo, c_hi, ctx.margin)
    });
    // Per axis, the grown lower half ends at `below_hi`, the grown upper half starts at
    // `above_lo` (octant 0 is the lower half on every axis, octant 7 the upper).
    let (below_hi, above_lo) = (grown[0].1, grown[7].0);
    let mut octants: [Vec<u32>; 8] = Default::default();
    for &prim in prims {
        let (b_lo, b_hi) = ctx.bounds[prim as usize];
        let (b_lo, b_hi) = (b_lo.max(g_lo), b_hi.min(g_hi));
        for (c, list) in octants.iter_mut().enumerate() {
            let (mut meets, mut inside) = (true, true);
            for (axis, bit) in [(0, 4), (1, 2), (2, 1)] {
                if c & bit == 0 {
                    meets &= b_lo[axis] <= below_hi[axis];
                    inside &= b_hi[axis] <= below_hi[axis];
                } else {
                    meets &= b_hi[axis] >= above_lo[axis];
                    inside &= b_lo[axis] >= above_lo[axis];
                }
            }
            let (o_lo, o_hi) = grown[c];
            if meets && (inside || ctx.prims.overlaps(prim as usize, o_lo, o_hi)) {
                list.push(prim);
            }
        }
    }
    octants
}

/// Writes `tree` into `octree.nodes[index]`, appending its eight children contiguously and then
/// their subtrees, depth first, and its leaves' references to `octree.references`.
fn flatten(tree: &Tree, index: usize, octree: &mut Octree) {
    match tree {
        Tree::Leaf(prims) => {
            // References past u32::MAX would not fit the GPU's u32 indices anyway.
            let first = octree.references.len() as u32;
            octree.references.extend(prims);
            octree.nodes[index] = OctreeNode::leaf(first, prims.len() as u32);
        }
        Tree::Interior(children) => {
            let first = octree.nodes.len();
            octree.nodes.extend([OctreeNode::default(); 8]);
            let occupied = children
                .iter()
                .enumerate()
                .filter(|(_, child)| !child.is_empty())
                .fold(0u32, |mask, (c, _)| mask | 1 << c);
            octree.nodes[index] = OctreeNode {
                first: first as u32,
                count: 0,
                flags: occupied,
                reserved: 0,
            };
            for (c, child) in children.iter().enumerate() {
                flatten(child, first + c, octree);
            }
        }
    }
}
