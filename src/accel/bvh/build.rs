//! The BVH build: bounds of every primitive (parallel over contiguous chunks), then a top-down
//! split of the primitive list in place, each node's list partitioned into its children's. Nodes
//! are written as they are made, depth first into the layout of [`Bvh`], siblings adjacent. The
//! second subtree of a large node is built on another thread while one is free, into nodes of
//! its own that are then moved into place; a large node's binning is split between its thread
//! and the free ones.
//!
//! Every choice of a node depends only on the primitives in its list and their order, which
//! depends only on its ancestors' choices; the bounds passes are exact `min`/`max` and counts.
//! So the tree is bit-identical whatever the number of threads.
//!
//! The depth bound: with `n` primitives at level `d`, a node needs `h(n) = ⌈log2 ⌈n / L⌉⌉` more
//! levels to reach leaves of at most `L = MAX_LEAF_PRIMITIVES` by halving. A node with
//! `d + h(n) >= MAX_DEPTH` is split at its median, which lowers `h` by one, and any other split
//! leaves `h` of the children at most `h(n)`; so `d + h(n) <= MAX_DEPTH` holds at every node from
//! the root down, and a node at `MAX_DEPTH` has `h = 0`: it fits in a leaf.

use std::time::Instant;

use glam::Vec3A;

use super::{
    half_area, Bvh, BvhNode, BvhStats, Split, BINS, INTERSECTION_COST, MAX_DEPTH,
    MAX_LEAF_PRIMITIVES, TRAVERSAL_COST,
};
use crate::accel::builder::{in_chunks, valid_bounds, Workers};
use crate::accel::Primitives;

/// Below this many primitives a node's two subtrees build on the calling thread: a thread costs
/// tens of microseconds, which a subtree this small does not repay.
const PARALLEL_MIN_PRIMITIVES: usize = 4096;

/// From this many primitives a node's binning is split between its thread and the free ones:
/// at the top of the tree, where one node holds every primitive and the other threads would
/// otherwise wait for its split.
const PARALLEL_BINNING_MIN_PRIMITIVES: usize = 32_768;

/// Most primitives a BVH holds: its `2N - 1` nodes must have u32 indices.
const MAX_PRIMITIVES: usize = 1 << 31;

/// A primitive on its way into a leaf.
#[derive(Clone, Copy, Debug)]
struct Entry {
    lo: Vec3A,
    hi: Vec3A,
    centroid: Vec3A,
    primitive: u32,
}

/// Builds the BVH and measures it; `threads >= 1`.
pub(super) fn build(prims: &impl Primitives, split: Split, threads: usize) -> (Bvh, BvhStats) {
    let start = Instant::now();
    let (bvh, skipped) = build_tree(prims, split, threads);
    let build_seconds = start.elapsed().as_secs_f64();
    let offered = prims.len();
    let bytes = bvh.bytes();
    let stats = BvhStats {
        build_seconds,
        primitives: offered,
        skipped,
        nodes: bvh.nodes.len(),
        leaves: bvh.nodes.iter().filter(|n| n.is_leaf()).count(),
        max_depth: bvh.depth(),
        references: bvh.references.len(),
        bytes,
        bytes_per_primitive: if offered > 0 {
            bytes as f64 / offered as f64
        } else {
            0.0
        },
        sah_cost: bvh.sah_cost(prims.test_cost().max(0.0)),
    };
    log::debug!("bvh ({split:?}) built: {stats:?}");
    (bvh, stats)
}

/// Builds the BVH alone (what a wide tree is collapsed from); returns it and how many
/// primitives it left out. `threads >= 1`.
pub(super) fn build_tree(prims: &impl Primitives, split: Split, threads: usize) -> (Bvh, usize) {
    let offered = prims.len();
    // Primitive, reference and node indices are u32, and `N` primitives make up to `2N - 1`
    // nodes.
    let usable = offered.min(MAX_PRIMITIVES);
    if usable < offered {
        log::warn!(
            "bvh: {} primitives past index 2^31 are skipped",
            offered - usable
        );
    }
    let bounds_threads = if usable < PARALLEL_MIN_PRIMITIVES {
        1
    } else {
        threads
    };
    let mut chunks = in_chunks(usable, bounds_threads, |range| {
        // The first chunk has room for every entry, so the others append without moving it.
        let capacity = if range.start == 0 {
            usable
        } else {
            range.len()
        };
        let mut chunk = Vec::with_capacity(capacity);
        chunk.extend(range.filter_map(|i| {
            let (lo, hi) = prims.bounds(i)?;
            let valid = valid_bounds(lo, hi);
            // Vec3A: the binning's min and max are one SIMD instruction each, with the
            // same results lane by lane.
            valid.then(|| Entry {
                lo: lo.into(),
                hi: hi.into(),
                centroid: ((lo + hi) * 0.5).into(),
                // `i < 2^31` by the `usable` cap.
                primitive: i as u32,
            })
        }));
        let bounds = NodeBounds::of(&chunk);
        (chunk, bounds)
    })
    .into_iter();
    let (mut entries, mut bounds) = chunks.next().unwrap_or((Vec::new(), NodeBounds::EMPTY));
    for (chunk, chunk_bounds) in chunks {
        entries.extend_from_slice(&chunk);
        bounds = bounds.union(&chunk_bounds);
    }
    let bounded = entries.len();

    if entries.is_empty() {
        return (Bvh::default(), offered);
    }
    let workers = Workers::new(threads);
    let mut nodes = Vec::with_capacity(2 * bounded - 1);
    nodes.push(BvhNode::default());
    let context = Context {
        split,
        workers: &workers,
        intersection_cost: f64::from(INTERSECTION_COST) * f64::from(prims.test_cost().max(0.0)),
    };
    subtree(&mut entries, bounds, 0, 0, context, &mut nodes, 0);
    let bvh = Bvh {
        nodes,
        references: entries.iter().map(|e| e.primitive).collect(),
    };
    (bvh, offered - bounded)
}

/// The bounds of a node's primitives and of their centroids.
#[derive(Clone, Copy, Debug)]
struct NodeBounds {
    lo: Vec3A,
    hi: Vec3A,
    c_lo: Vec3A,
    c_hi: Vec3A,
}

impl NodeBounds {
    const EMPTY: NodeBounds = NodeBounds {
        lo: Vec3A::INFINITY,
        hi: Vec3A::NEG_INFINITY,
        c_lo: Vec3A::INFINITY,
        c_hi: Vec3A::NEG_INFINITY,
    };

    fn grow(&mut self, e: &Entry) {
        self.lo = self.lo.min(e.lo);
        self.hi = self.hi.max(e.hi);
        self.c_lo = self.c_lo.min(e.centroid);
        self.c_hi = self.c_hi.max(e.centroid);
    }

    fn union(&self, other: &NodeBounds) -> NodeBounds {
        NodeBounds {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
            c_lo: self.c_lo.min(other.c_lo),
            c_hi: self.c_hi.max(other.c_hi),
        }
    }

    fn of(entries: &[Entry]) -> NodeBounds {
        entries.iter().fold(NodeBounds::EMPTY, |mut b, e| {
            b.grow(e);
            b
        })
    }
}

/// What every node of one build shares.
#[derive(Clone, Copy)]
struct Context<'a> {
    split: Split,
    workers: &'a Workers,
    /// `INTERSECTION_COST` times the primitives' `test_cost`: a leaf's cost per primitive.
    intersection_cost: f64,
}

/// Builds the subtree over `entries` (not empty), whose bounds are `bounds` and which start at
/// reference `first`, at `level`: its root goes to `nodes[index]`, and the rest is appended to
/// `nodes` depth first, each node's children an adjacent pair followed by their subtrees.
fn subtree(
    entries: &mut [Entry],
    bounds: NodeBounds,
    first: usize,
    level: usize,
    context: Context,
    nodes: &mut Vec<BvhNode>,
    index: usize,
) {
    let n = entries.len();
    let NodeBounds { lo, hi, c_lo, c_hi } = bounds;
    // `first + n <= 2^31` by the `usable` cap in `build`.
    nodes[index] = BvhNode {
        lo: lo.to_array(),
        left_or_first: first as u32,
        hi: hi.to_array(),
        count: n as u32,
    };
    // Each `return` below leaves the node as written: a leaf.
    // A split costs at least `TRAVERSAL_COST` (its children's share is never negative), so a
    // node whose leaf costs no more than that is a leaf whatever the SAH would find.
    if n == 1 || context.intersection_cost * n as f64 <= f64::from(TRAVERSAL_COST) {
        return;
    }
    let must_halve = level + levels_to_leaves(n) >= MAX_DEPTH;
    let sah = match context.split {
        Split::Sah if !must_halve => best_sah_split(
            entries,
            (lo, hi),
            (c_lo, c_hi),
            context.intersection_cost,
            context.workers,
        ),
        _ => None,
    };
    // The children's bounds come out of the partition, exact min and max as a fold over each
    // side would give, so no pass over the entries is spent on them.
    let (mid, left_bounds, right_bounds) = match sah {
        Some(choice) => {
            if n <= MAX_LEAF_PRIMITIVES && context.intersection_cost * n as f64 <= choice.cost {
                return;
            }
            let binning = Binning::new(c_lo, c_hi, choice.axis);
            partition(entries, |e| binning.bin(e.centroid) <= choice.last_left_bin)
        }
        None if n <= MAX_LEAF_PRIMITIVES => return,
        None => {
            let mid = median_split(entries, c_lo, c_hi);
            let (left, right) = entries.split_at(mid);
            (mid, NodeBounds::of(left), NodeBounds::of(right))
        }
    };

    let (left, right) = entries.split_at_mut(mid);
    let children = nodes.len();
    nodes.extend([BvhNode::default(); 2]);
    // At most `2 · 2^31 - 1` nodes by the `usable` cap in `build`.
    nodes[index].left_or_first = children as u32;
    nodes[index].count = 0;
    let (first_right, level) = (first + mid, level + 1);
    if n >= PARALLEL_MIN_PRIMITIVES && context.workers.take() {
        let right = std::thread::scope(|scope| {
            let right = scope.spawn(move || {
                let mut own = Vec::with_capacity(2 * right.len() - 1);
                own.push(BvhNode::default());
                subtree(
                    right,
                    right_bounds,
                    first_right,
                    level,
                    context,
                    &mut own,
                    0,
                );
                // Free for another large node as soon as this subtree is done.
                context.workers.give_back(1);
                own
            });
            subtree(left, left_bounds, first, level, context, nodes, children);
            right
                .join()
                .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
        });
        // The right subtree's nodes follow the left's, its interior nodes' children moved by
        // the same offset: `right[i]` (`i >= 1`) lands at `base + i - 1`.
        let base = nodes.len();
        nodes[children + 1] = moved(right[0], base - 1);
        nodes.extend(right[1..].iter().map(|&node| moved(node, base - 1)));
    } else {
        subtree(left, left_bounds, first, level, context, nodes, children);
        subtree(
            right,
            right_bounds,
            first_right,
            level,
            context,
            nodes,
            children + 1,
        );
    }
}

/// `node` with its children's index (if it has children) moved up by `offset`.
fn moved(mut node: BvhNode, offset: usize) -> BvhNode {
    if !node.is_leaf() {
        // At most `2 · 2^31 - 1` nodes by the `usable` cap in `build`.
        node.left_or_first = (node.left_or_first as usize + offset) as u32;
    }
    node
}

/// `⌈log2 ⌈n / MAX_LEAF_PRIMITIVES⌉⌉`: the levels below a node of `n` primitives that halving
/// needs to reach leaves of at most `MAX_LEAF_PRIMITIVES`.
fn levels_to_leaves(n: usize) -> usize {
    n.div_ceil(MAX_LEAF_PRIMITIVES)
        .next_power_of_two()
        .trailing_zeros() as usize
}

/// The SAH's choice for a node: primitives in bins `0..=last_left_bin` of `axis` go left.
#[derive(Clone, Copy, Debug)]
struct SahSplit {
    axis: usize,
    last_left_bin: usize,
    /// `TRAVERSAL_COST + c · Σ area(child) · count(child) / area(node)`, c the build's cost of
    /// a primitive's test (`INTERSECTION_COST · test_cost`).
    cost: f64,
}

/// Maps centroids to bins along one axis (Wald 2007: `k1 · (c − c_min)`, truncated).
struct Binning {
    axis: usize,
    c_lo: f32,
    scale: f32,
}

impl Binning {
    fn new(c_lo: Vec3A, c_hi: Vec3A, axis: usize) -> Self {
        Binning {
            axis,
            c_lo: c_lo[axis],
            scale: BINS as f32 / (c_hi[axis] - c_lo[axis]),
        }
    }

    /// The bin of `centroid`; `as` saturates, so an overflowing scale or the rounding of the
    /// largest centroid past the last bin stays in range, and NaN (`0 · ∞`) goes to bin 0.
    fn bin(&self, centroid: Vec3A) -> usize {
        (((centroid[self.axis] - self.c_lo) * self.scale) as usize).min(BINS - 1)
    }
}

/// Bounds and count of the primitives in one bin.
#[derive(Clone, Copy)]
struct Bin {
    lo: Vec3A,
    hi: Vec3A,
    count: u32,
}

impl Bin {
    const EMPTY: Bin = Bin {
        lo: Vec3A::INFINITY,
        hi: Vec3A::NEG_INFINITY,
        count: 0,
    };

    fn grow(&mut self, other: &Bin) {
        self.lo = self.lo.min(other.lo);
        self.hi = self.hi.max(other.hi);
        self.count += other.count;
    }

    fn half_area(&self) -> f64 {
        half_area(self.lo.to_array(), self.hi.to_array())
    }
}

/// The cheapest split over the bins of the three axes, ties to the lower axis and bin; `None`
/// when no axis separates the centroids into two non-empty sides.
fn best_sah_split(
    entries: &[Entry],
    (lo, hi): (Vec3A, Vec3A),
    (c_lo, c_hi): (Vec3A, Vec3A),
    intersection_cost: f64,
    workers: &Workers,
) -> Option<SahSplit> {
    let helpers = if entries.len() >= PARALLEL_BINNING_MIN_PRIMITIVES {
        workers.take_up_to(entries.len() / PARALLEL_BINNING_MIN_PRIMITIVES)
    } else {
        0
    };
    let bins = if helpers == 0 {
        bin_entries(entries, c_lo, c_hi)
    } else {
        // Exact `min`/`max` and counts merge to the bins of one pass, in any order.
        let parts = in_chunks(entries.len(), helpers + 1, |range| {
            bin_entries(&entries[range], c_lo, c_hi)
        });
        workers.give_back(helpers);
        let mut all = [[Bin::EMPTY; BINS]; 3];
        for part in &parts {
            for (all, part) in all.iter_mut().zip(part) {
                for (all, part) in all.iter_mut().zip(part) {
                    all.grow(part);
                }
            }
        }
        all
    };
    // In f64: the areas of scenes past 1e19 units overflow f32.
    let node_area = half_area(lo.to_array(), hi.to_array());
    // The cheapest split by `area · count` summed over both sides; the node's area divides it
    // once, for the chosen split.
    let mut best: Option<(usize, usize, f64, u32)> = None;
    for (axis, bins) in bins.iter().enumerate() {
        if c_hi[axis] <= c_lo[axis] {
            continue;
        }
        // Only the occupied bins: a split after an empty bin has the cost of the split after
        // the occupied bin before it, which is lower and so wins the tie, and an empty bin
        // leaves every running bound and count as it is. The choice is the full sweep's.
        let mut occupied = [0usize; BINS];
        let mut m = 0;
        for (i, bin) in bins.iter().enumerate() {
            if bin.count > 0 {
                occupied[m] = i;
                m += 1;
            }
        }
        // right_cost[j]: area · count of occupied bins j + 1 .. m together.
        let mut right_cost = [0.0f64; BINS];
        let mut right_count = [0u32; BINS];
        let mut acc = Bin::EMPTY;
        for j in (1..m).rev() {
            acc.grow(&bins[occupied[j]]);
            right_cost[j - 1] = acc.half_area() * f64::from(acc.count);
            right_count[j - 1] = acc.count;
        }
        let mut left = Bin::EMPTY;
        for j in 0..m.saturating_sub(1) {
            left.grow(&bins[occupied[j]]);
            let weighted = left.half_area() * f64::from(left.count) + right_cost[j];
            if best.is_none_or(|b| weighted < b.2) {
                best = Some((axis, occupied[j], weighted, left.count + right_count[j]));
            }
        }
    }
    best.map(|(axis, last_left_bin, weighted, count)| {
        // A node of zero area (possible only for boxes, not triangles): every child is hit.
        let ratio = if node_area > 0.0 {
            weighted / node_area
        } else {
            f64::from(count)
        };
        SahSplit {
            axis,
            last_left_bin,
            cost: f64::from(TRAVERSAL_COST) + intersection_cost * ratio,
        }
    })
}

/// The bins of `entries` on the three axes over the centroid bounds `[c_lo, c_hi]`.
fn bin_entries(entries: &[Entry], c_lo: Vec3A, c_hi: Vec3A) -> [[Bin; BINS]; 3] {
    // The same per-axis f32 operations as `Binning::bin`, three axes at once; an axis of zero
    // extent (scale ∞, every centroid in bin 0) is binned but never split.
    let scale = Vec3A::splat(BINS as f32) / (c_hi - c_lo);
    let mut bins = [[Bin::EMPTY; BINS]; 3];
    for e in entries {
        let k = (e.centroid - c_lo) * scale;
        for (a, bins) in bins.iter_mut().enumerate() {
            let bin = &mut bins[(k[a] as usize).min(BINS - 1)];
            bin.lo = bin.lo.min(e.lo);
            bin.hi = bin.hi.max(e.hi);
            bin.count += 1;
        }
    }
    bins
}

/// Reorders `entries` so that those satisfying `left` come first; returns how many do, and the
/// bounds of both sides.
fn partition(
    entries: &mut [Entry],
    left: impl Fn(&Entry) -> bool,
) -> (usize, NodeBounds, NodeBounds) {
    let mut mid = 0;
    let mut left_bounds = NodeBounds::EMPTY;
    let mut right_bounds = NodeBounds::EMPTY;
    for i in 0..entries.len() {
        if left(&entries[i]) {
            left_bounds.grow(&entries[i]);
            entries.swap(mid, i);
            mid += 1;
        } else {
            right_bounds.grow(&entries[i]);
        }
    }
    (mid, left_bounds, right_bounds)
}

/// Splits `entries` at half their count along the widest axis of the centroids (ties to the
/// lower axis), centroid ties broken by primitive index, so that even coincident centroids
/// halve; returns the left count.
fn median_split(entries: &mut [Entry], c_lo: Vec3A, c_hi: Vec3A) -> usize {
    let extent = c_hi - c_lo;
    let axis = (0..3).fold(0, |best, a| if extent[a] > extent[best] { a } else { best });
    let mid = entries.len() / 2;
    entries.select_nth_unstable_by(mid, |a, b| {
        a.centroid[axis]
            .total_cmp(&b.centroid[axis])
            .then(a.primitive.cmp(&b.primitive))
    });
    mid
}
