//! The kd-tree build after Wald & Havran 2006: every node carries its primitives' events, three
//! lists (one per axis) sorted once at the root; a node's plane is found by one sweep over each
//! list, and the lists are split into the children's in linear time: the events of
//! primitives wholly on one side keep their order, and only the primitives that straddle the
//! plane are clipped to each child ("perfect splits", [`Primitives::clipped_bounds`]), their
//! new events sorted and merged in. O(N log N) in all.
//!
//! Membership is exact: a child references a primitive iff [`Primitives::overlaps`] says it
//! meets the child's box grown by the margin (see the `KdTree` docs). Events are the clipped
//! bounds grown by twice the margin and clamped to the node, so the sweep's "wholly on one side"
//! (an end event at or before the plane, a start at or after it) implies missing the other
//! child's grown box, and the overlap test is left to the primitives near the plane.
//!
//! Determinism: a node's choices depend only on its primitives (in ascending index order) and
//! their events, sorted by a total order; the second subtree of a large node builds on another
//! thread while one is free. So the tree is bit-identical whatever the number of threads.

use std::time::Instant;

use glam::Vec3;

use super::{
    enlarged, half_area, spatial_margin, KdNode, KdTree, KdTreeStats, Split, EMPTY_BONUS,
    INTERSECTION_COST, MAX_DEPTH, TRAVERSAL_COST,
};
use crate::accel::builder::{in_chunks, round_down, round_up, valid_bounds, Workers};
use crate::accel::{Grid, Primitives};

/// Below this many primitives a node's two subtrees build on the calling thread.
const PARALLEL_MIN_PRIMITIVES: usize = 4096;

/// Most primitives a kd-tree holds: an event keeps a node-local primitive index in 30 bits.
const MAX_PRIMITIVES: usize = 1 << 30;

/// Event kinds, in the sweep's order at one position (Wald & Havran 2006: ends, then
/// planar events, then starts).
const END: u64 = 0;
const PLANAR: u64 = 1;
const START: u64 = 2;

/// An event as one sortable u64: the position's order-preserving bits (high 32), the kind (2
/// bits) and the node-local primitive index (30 bits). Sorting the u64s sorts by position, then
/// kind, then primitive: a total order.
type Event = u64;

fn event(position: f32, kind: u64, local: u32) -> Event {
    // +0.0 for −0.0, so that both zeros are one position.
    let bits = (position + 0.0).to_bits();
    let ordered = if bits >> 31 == 1 {
        !bits
    } else {
        bits | 0x8000_0000
    };
    (u64::from(ordered) << 32) | (kind << 30) | u64::from(local)
}

fn event_position(e: Event) -> f32 {
    let ordered = (e >> 32) as u32;
    f32::from_bits(if ordered >> 31 == 1 {
        ordered & 0x7fff_ffff
    } else {
        !ordered
    })
}

fn event_kind(e: Event) -> u64 {
    (e >> 30) & 3
}

fn event_local(e: Event) -> u32 {
    (e & 0x3fff_ffff) as u32
}

fn relabel(e: Event, local: u32) -> Event {
    (e & !0x3fff_ffff) | u64::from(local)
}

/// What every node's build reads.
struct Context<'a, P> {
    prims: &'a P,
    split: Split,
    margin: f32,
    /// How far events reach beyond the clipped bounds: twice the margin.
    event_slack: f64,
    depth_limit: usize,
    /// `INTERSECTION_COST` times the primitives' `test_cost`: a leaf's cost per primitive.
    intersection_cost: f64,
}

/// A node on its way into the tree: its box, its primitives and their events.
struct Node {
    lo: Vec3,
    hi: Vec3,
    /// Primitive indices, ascending; an event's local index points here.
    prims: Vec<u32>,
    /// Per axis, the events, sorted.
    events: [Vec<Event>; 3],
}

/// A built subtree, before flattening.
enum Tree {
    Leaf(Vec<u32>),
    Interior {
        axis: usize,
        split: f32,
        children: Box<[Tree; 2]>,
    },
}

/// A candidate plane and its SAH cost.
#[derive(Clone, Copy, Debug)]
struct Plane {
    axis: usize,
    position: f32,
    cost: f64,
}

/// Builds the kd-tree; `threads >= 1`.
pub(super) fn build(
    prims: &impl Primitives,
    split: Split,
    threads: usize,
) -> (KdTree, KdTreeStats) {
    let start = Instant::now();
    let offered = prims.len();
    let usable = offered.min(MAX_PRIMITIVES);
    if usable < offered {
        log::warn!(
            "kd-tree: {} primitives past index 2^30 are skipped",
            offered - usable
        );
    }
    let bounds_threads = if usable < PARALLEL_MIN_PRIMITIVES {
        1
    } else {
        threads
    };
    let bounded: Vec<(u32, Vec3, Vec3)> = in_chunks(usable, bounds_threads, |range| {
        range
            .filter_map(|i| {
                let (lo, hi) = prims.bounds(i)?;
                // `i < 2^30` by the `usable` cap.
                valid_bounds(lo, hi).then_some((i as u32, lo, hi))
            })
            .collect::<Vec<_>>()
    })
    .concat();
    let union = bounded
        .iter()
        .map(|&(_, lo, hi)| (lo, hi))
        .reduce(|(lo, hi), (b_lo, b_hi)| (lo.min(b_lo), hi.max(b_hi)));

    let mut tree = KdTree::default();
    let mut depth_limit = 0;
    if union.is_some() {
        let (min, max) = Grid::padded_box(union);
        let margin = spatial_margin(min, max);
        depth_limit = depth_limit_for(bounded.len());
        let ctx = Context {
            prims,
            split,
            margin,
            event_slack: 2.0 * f64::from(margin),
            depth_limit,
            intersection_cost: INTERSECTION_COST * f64::from(prims.test_cost().max(0.0)),
        };
        // Every primitive lies inside the root box, so its bounds are its clipped bounds.
        let mut events: [Vec<Event>; 3] = Default::default();
        for (local, &(_, lo, hi)) in bounded.iter().enumerate() {
            push_events(&ctx, &mut events, local as u32, (lo, hi), (min, max));
        }
        sort_axes(
            &mut events,
            bounded.len() >= PARALLEL_MIN_PRIMITIVES,
            threads,
        );
        let root = Node {
            lo: min,
            hi: max,
            prims: bounded.iter().map(|&(i, _, _)| i).collect(),
            events,
        };
        let workers = Workers::new(threads);
        let built = subtree(&ctx, root, 0, &workers, &mut Scratch::default());
        tree = KdTree {
            min,
            max,
            margin,
            nodes: vec![KdNode::default()],
            references: Vec::new(),
        };
        flatten(&built, 0, &mut tree);
    }

    let boxes = tree.node_boxes();
    let bytes = tree.bytes();
    let stats = KdTreeStats {
        build_seconds: start.elapsed().as_secs_f64(),
        primitives: offered,
        skipped: offered - bounded.len(),
        nodes: tree.nodes.len(),
        leaves: tree.nodes.iter().filter(|n| n.is_leaf()).count(),
        empty_leaves: tree
            .nodes
            .iter()
            .filter(|n| n.is_leaf() && n.count == 0)
            .count(),
        max_depth: boxes.iter().map(|b| b.level).max().unwrap_or(0),
        depth_limit,
        references: tree.references.len(),
        bytes,
        bytes_per_primitive: if offered > 0 {
            bytes as f64 / offered as f64
        } else {
            0.0
        },
        sah_cost: tree.sah_cost(prims.test_cost().max(0.0)),
    };
    log::debug!("kd-tree ({split:?}) built: {stats:?}");
    (tree, stats)
}

/// Sorts the three axes' events, on up to three threads when `parallel`.
fn sort_axes(events: &mut [Vec<Event>; 3], parallel: bool, threads: usize) {
    let [x, y, z] = events;
    if !parallel || threads < 2 {
        for list in [x, y, z] {
            list.sort_unstable();
        }
        return;
    }
    std::thread::scope(|scope| {
        scope.spawn(|| x.sort_unstable());
        if threads >= 3 {
            scope.spawn(|| y.sort_unstable());
        } else {
            y.sort_unstable();
        }
        z.sort_unstable();
    });
}

/// Wald & Havran's depth limit `8 + 1.3 · log2 n`, rounded, at most [`MAX_DEPTH`].
fn depth_limit_for(n: usize) -> usize {
    let limit = (8.0 + 1.3 * (n.max(1) as f64).log2()).round() as usize;
    limit.min(MAX_DEPTH)
}

/// Appends the events of primitive `local`, whose part in the node's grown box has the bounds
/// `clipped`, for the node `[lo, hi]`: per axis, the bounds grown by the event slack, rounded
/// outward and clamped to the node; a start and an end, or one planar event where they meet.
fn push_events<P>(
    ctx: &Context<P>,
    events: &mut [Vec<Event>; 3],
    local: u32,
    (c_lo, c_hi): (Vec3, Vec3),
    (lo, hi): (Vec3, Vec3),
) {
    for (axis, list) in events.iter_mut().enumerate() {
        let first = round_down(f64::from(c_lo[axis]) - ctx.event_slack).clamp(lo[axis], hi[axis]);
        let last = round_up(f64::from(c_hi[axis]) + ctx.event_slack).clamp(lo[axis], hi[axis]);
        if first == last {
            list.push(event(first, PLANAR, local));
        } else {
            list.push(event(first, START, local));
            list.push(event(last, END, local));
        }
    }
}

/// Buffers a thread reuses from node to node, so that small nodes cost no allocations but
/// their children's lists.
#[derive(Default)]
struct Scratch {
    /// Per node-local primitive, its first and last event position on the plane's axis.
    first: Vec<f32>,
    last: Vec<f32>,
    /// Per node-local primitive, its `BELOW`, `ABOVE` and `TESTED` bits.
    sides: Vec<u8>,
    /// Per node-local primitive, its local index in each child.
    ids: [Vec<u32>; 2],
    /// Per axis, the new events of the primitives clipped into one child.
    fresh: [Vec<Event>; 3],
}

/// The subtree of `node` at `level`.
fn subtree<P: Primitives>(
    ctx: &Context<P>,
    node: Node,
    level: usize,
    workers: &Workers,
    scratch: &mut Scratch,
) -> Tree {
    let n = node.prims.len();
    if n == 0 || level >= ctx.depth_limit {
        return Tree::Leaf(node.prims);
    }
    let plane = match ctx.split {
        Split::Sah => best_plane(&node, ctx.intersection_cost),
        Split::Median => median_plane(&node, ctx.intersection_cost, scratch),
    };
    // Wald & Havran's termination: a leaf where no split is cheaper than one.
    let Some(plane) = plane.filter(|p| p.cost < ctx.intersection_cost * n as f64) else {
        return Tree::Leaf(node.prims);
    };
    let [below, above] = split_node(ctx, node, plane, scratch);
    let children = if n >= PARALLEL_MIN_PRIMITIVES && workers.take() {
        std::thread::scope(|scope| {
            let above = scope.spawn(move || {
                let tree = subtree(ctx, above, level + 1, workers, &mut Scratch::default());
                // Free for another large node as soon as this subtree is done.
                workers.give_back(1);
                tree
            });
            let below = subtree(ctx, below, level + 1, workers, scratch);
            let above = above
                .join()
                .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
            [below, above]
        })
    } else {
        [
            subtree(ctx, below, level + 1, workers, scratch),
            subtree(ctx, above, level + 1, workers, scratch),
        ]
    };
    Tree::Interior {
        axis: plane.axis,
        split: plane.position,
        children: Box::new(children),
    }
}

/// The SAH cost of splits of the node `[lo, hi]` along one axis (Wald & Havran 2006, with
/// the empty-space bonus), the area terms that do not depend on the plane computed once: a
/// child of width `w` along the axis has half the surface area `w · (d_u + d_v) + d_u · d_v`.
struct AxisCost {
    lo: f64,
    hi: f64,
    /// `d_u + d_v` and `d_u · d_v` of the two other axes' extents.
    sum: f64,
    product: f64,
    /// `1 / half_area(node)`, or 0 for a node of zero area (then every child is hit).
    inv_area: f64,
    /// A primitive's cost in a leaf (`Context::intersection_cost`).
    intersection_cost: f64,
}

impl AxisCost {
    fn new(lo: Vec3, hi: Vec3, axis: usize, intersection_cost: f64) -> Self {
        let d = (hi - lo).as_dvec3();
        let (u, v) = (d[(axis + 1) % 3], d[(axis + 2) % 3]);
        let area = half_area(lo, hi);
        AxisCost {
            lo: f64::from(lo[axis]),
            hi: f64::from(hi[axis]),
            sum: u + v,
            product: u * v,
            inv_area: if area > 0.0 { 1.0 / area } else { 0.0 },
            intersection_cost,
        }
    }

    /// The cost of the plane at `position` with `below` and `above` primitives on its sides.
    fn cost(&self, position: f32, below: usize, above: usize) -> f64 {
        let p = f64::from(position);
        let (p_below, p_above) = if self.inv_area > 0.0 {
            (
                ((p - self.lo) * self.sum + self.product) * self.inv_area,
                ((self.hi - p) * self.sum + self.product) * self.inv_area,
            )
        } else {
            (1.0, 1.0)
        };
        let bonus = if below == 0 || above == 0 {
            EMPTY_BONUS
        } else {
            1.0
        };
        bonus
            * (TRAVERSAL_COST
                + self.intersection_cost * (p_below * below as f64 + p_above * above as f64))
    }
}

/// The cheapest plane strictly inside the node over the events of all three axes, ties to the
/// lower axis and position; `None` when the node has no event inside.
///
/// The sweep (Wald & Havran 2006): at each position `p`, the primitives
/// whose events end at `p` or are planar there leave the count above; the plane at `p` has
/// below it those that started before `p` and the planar ones at `p`; the starts at `p` then
/// join the count below.
fn best_plane(node: &Node, intersection_cost: f64) -> Option<Plane> {
    let n = node.prims.len();
    let mut best: Option<Plane> = None;
    for (axis, events) in node.events.iter().enumerate() {
        let costs = AxisCost::new(node.lo, node.hi, axis, intersection_cost);
        let (mut below, mut above) = (0usize, n);
        let mut i = 0;
        while i < events.len() {
            let position = event_position(events[i]);
            let mut counts = [0usize; 3];
            while i < events.len() && event_position(events[i]) == position {
                counts[event_kind(events[i]) as usize] += 1;
                i += 1;
            }
            let [ends, planars, starts] = counts;
            above -= ends + planars;
            if node.lo[axis] < position && position < node.hi[axis] {
                let cost = costs.cost(position, below + planars, above);
                if best.is_none_or(|b| cost < b.cost) {
                    best = Some(Plane {
                        axis,
                        position,
                        cost,
                    });
                }
            }
            below += starts + planars;
        }
    }
    best
}

/// The spatial middle of the node's longest axis (ties to the lower axis), with its SAH cost;
/// `None` when the middle rounds onto a face of the node.
fn median_plane(node: &Node, intersection_cost: f64, scratch: &mut Scratch) -> Option<Plane> {
    let extent = node.hi - node.lo;
    let axis = (0..3).fold(0, |best, a| if extent[a] > extent[best] { a } else { best });
    let position = (node.lo[axis] + node.hi[axis]) * 0.5;
    if !(node.lo[axis] < position && position < node.hi[axis]) {
        return None;
    }
    // As `split_node` classifies: below unless starting at or after the plane (and not
    // ending at or before it), above unless ending at or before it.
    extents(node, axis, scratch);
    let below = scratch
        .first
        .iter()
        .zip(&scratch.last)
        .filter(|&(&f, &l)| f < position || l <= position)
        .count();
    let above = scratch.last.iter().filter(|&&l| l > position).count();
    Some(Plane {
        axis,
        position,
        cost: AxisCost::new(node.lo, node.hi, axis, intersection_cost).cost(position, below, above),
    })
}

/// Per node-local primitive, the first and last event position on `axis`, into
/// `scratch.first` and `scratch.last`.
fn extents(node: &Node, axis: usize, scratch: &mut Scratch) {
    let n = node.prims.len();
    let (first, last) = (&mut scratch.first, &mut scratch.last);
    first.clear();
    first.resize(n, 0.0);
    last.clear();
    last.resize(n, 0.0);
    for &e in &node.events[axis] {
        let (local, position) = (event_local(e) as usize, event_position(e));
        match event_kind(e) {
            START => first[local] = position,
            END => last[local] = position,
            _ => (first[local], last[local]) = (position, position),
        }
    }
}

/// Which children a primitive goes to.
const BELOW: u8 = 1;
const ABOVE: u8 = 2;
/// Set when the side was decided by an overlap test, so the primitive's events are new.
const TESTED: u8 = 4;

/// Splits `node` at `plane` into its two children (Wald & Havran 2006): classification
/// by the plane axis's events, overlap tests and clipping for the primitives near the plane,
/// then the children's event lists: the untested primitives' events filtered in order, the
/// tested ones' new events sorted and merged in.
fn split_node<P: Primitives>(
    ctx: &Context<P>,
    node: Node,
    plane: Plane,
    scratch: &mut Scratch,
) -> [Node; 2] {
    let Plane { axis, position, .. } = plane;
    let n = node.prims.len();
    let (mut below_hi, mut above_lo) = (node.hi, node.lo);
    below_hi[axis] = position;
    above_lo[axis] = position;
    let boxes = [(node.lo, below_hi), (above_lo, node.hi)];
    let grown = boxes.map(|(lo, hi)| enlarged(lo, hi, ctx.margin));

    extents(&node, axis, scratch);
    let Scratch {
        first,
        last,
        sides,
        ids,
        fresh,
    } = scratch;
    sides.clear();
    sides.extend((0..n).map(|local| {
        if last[local] <= position {
            BELOW
        } else if first[local] >= position {
            ABOVE
        } else {
            let prim = node.prims[local] as usize;
            let below = ctx.prims.overlaps(prim, grown[0].0, grown[0].1);
            let above = ctx.prims.overlaps(prim, grown[1].0, grown[1].1);
            TESTED | (u8::from(below) * BELOW) | (u8::from(above) * ABOVE)
        }
    }));
    // Each child's local indices, in the parent's order: monotone, so relabelled events keep
    // their order.
    let mut counts = [0u32; 2];
    for (child, side) in [(0, BELOW), (1, ABOVE)] {
        ids[child].clear();
        ids[child].extend(sides.iter().map(|&s| {
            if s & side == 0 {
                return u32::MAX;
            }
            counts[child] += 1;
            counts[child] - 1
        }));
    }

    // The untested primitives' events, relabelled, in one pass for both children (each has
    // one side); two events a primitive at most.
    let mut lists: [[Vec<Event>; 3]; 2] =
        counts.map(|count| std::array::from_fn(|_| Vec::with_capacity(2 * count as usize)));
    for (a, events) in node.events.iter().enumerate() {
        for &e in events {
            let local = event_local(e) as usize;
            let s = sides[local];
            if s & TESTED == 0 {
                let child = usize::from(s & ABOVE != 0);
                lists[child][a].push(relabel(e, ids[child][local]));
            }
        }
    }

    let mut lists = lists.into_iter();
    [(0usize, BELOW), (1, ABOVE)].map(|(child, side)| {
        let ids = &ids[child];
        let mut prims = Vec::with_capacity(counts[child] as usize);
        prims.extend(
            node.prims
                .iter()
                .zip(sides.iter())
                .filter(|&(_, &s)| s & side != 0)
                .map(|(&p, _)| p),
        );
        for list in fresh.iter_mut() {
            list.clear();
        }
        for (local, &s) in sides.iter().enumerate() {
            if s & side != 0 && s & TESTED != 0 {
                let prim = node.prims[local] as usize;
                let (g_lo, g_hi) = grown[child];
                let clipped = ctx
                    .prims
                    .clipped_bounds(prim, g_lo, g_hi)
                    .unwrap_or(grown[child]);
                push_events(ctx, fresh, ids[local], clipped, boxes[child]);
            }
        }
        let mut events = lists.next().unwrap_or_default();
        for (list, new) in events.iter_mut().zip(fresh.iter_mut()) {
            new.sort_unstable();
            merge_into(list, new);
        }
        Node {
            lo: boxes[child].0,
            hi: boxes[child].1,
            prims,
            events,
        }
    })
}

/// Merges the sorted `new` into the sorted `list`, from the back, in place.
fn merge_into(list: &mut Vec<Event>, new: &[Event]) {
    let kept = list.len();
    list.resize(kept + new.len(), 0);
    let (mut i, mut j) = (kept, new.len());
    for k in (0..list.len()).rev() {
        if j == 0 {
            break;
        }
        if i > 0 && list[i - 1] > new[j - 1] {
            list[k] = list[i - 1];
            i -= 1;
        } else {
            list[k] = new[j - 1];
            j -= 1;
        }
    }
}

/// Writes `tree` into `kd.nodes[index]`, appending its children as an adjacent pair and then
/// their subtrees, depth first, and its leaves' references to `kd.references`.
fn flatten(tree: &Tree, index: usize, kd: &mut KdTree) {
    match tree {
        Tree::Leaf(prims) => {
            // At most 2^32 references: each leaf holds at most 2^30, and a tree past 2^32 in
            // all would not fit the GPU's u32 indices anyway.
            let first = kd.references.len() as u32;
            kd.references.extend(prims);
            kd.nodes[index] = KdNode::leaf(first, prims.len() as u32);
        }
        Tree::Interior {
            axis,
            split,
            children,
        } => {
            let below = kd.nodes.len();
            kd.nodes.extend([KdNode::default(); 2]);
            let empty = |child: &Tree| matches!(child, Tree::Leaf(p) if p.is_empty());
            let flags = *axis as u32
                | if empty(&children[0]) {
                    KdNode::BELOW_EMPTY
                } else {
                    0
                }
                | if empty(&children[1]) {
                    KdNode::ABOVE_EMPTY
                } else {
                    0
                };
            kd.nodes[index] = KdNode {
                split: split.to_bits(),
                flags,
                child_or_first: below as u32,
                count: 0,
            };
            flatten(&children[0], below, kd);
            flatten(&children[1], below + 1, kd);
        }
    }
}
