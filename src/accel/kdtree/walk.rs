//! The CPU walk of a [`KdTree`], as a stream of leaves: [`KdTreeWalk::begin`] clips the segment
//! to the root box, [`KdTreeWalk::next_leaf`] descends to the next non-empty leaf in t order and
//! yields its references with the `[entry, exit]` range of t it spans, and
//! [`KdTreeWalk::limit`] ends the walk at a hit (leaves that begin beyond it are not visited).
//! glsl/common/kdtree_walk.glsl is the same walk, operation for operation: the front-to-back
//! traversal with a stack of the far children and their `[near, far]` ranges (Jansen, "Data
//! structures for ray tracing", 1986; pbrt's `KdTreeAccel`), the stack fixed at [`MAX_DEPTH`]
//! entries, and empty children (flagged in their parent) skipped without a fetch.
//!
//! Arithmetic GLSL reproduces bit for bit: the only float operations are `1 / d`, `(p − o) · r`
//! with `r` that reciprocal (one subtraction, one product: nothing a compiler may fuse into an
//! FMA; the GLSL marks them `precise` all the same), comparisons, and `min`/`max` of operands
//! that are never NaN. For that, an axis along which the direction's component is below `2^-64`
//! in magnitude (zero, subnormals, which GPUs may flush, and tiny values whose reciprocal would
//! overflow) is *parallel*: the walk never divides by it, and the distance to a plane across it
//! is `+T_INFINITY` when the origin is below the plane and `−T_INFINITY` otherwise (the ray is
//! on the upper side of a plane it lies in), as the grid walk does. A ray with so small a
//! component drifts from the walk's by at most `2^-64 · t` along that axis, inside the tree's
//! margin for any `t` below `2^40` times the scene's size. `tmin` and `tmax` are clamped to
//! `±T_INFINITY` (the kernels' "no limit", finite so that GPU arithmetic on it stays defined),
//! so every distance the walk compares lies in that range. Division is IEEE on the CPU and on
//! lavapipe (Vulkan allows 2.5 ulp, which the margin covers as well). A segment with a NaN or an
//! infinity in its origin or direction, or a NaN bound, visits nothing.

use glam::Vec3;

use super::{KdNode, KdTree, MAX_DEPTH};
use crate::accel::bvh::{Query, Segment, WalkCost};
use crate::gpu::{TREE_WALK_DIRECTION_EXPONENT, T_INFINITY};

/// One leaf a walk yields: its references `first..first + count` (into the tree's references)
/// and the range `[entry, exit]` of t it spans.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leaf {
    /// First reference, relative to the tree's references.
    pub first: u32,
    /// Number of references (never 0: empty leaves are skipped).
    pub count: u32,
    /// Where the segment enters the leaf (at least the segment's `tmin`).
    pub entry: f32,
    /// Where it leaves it: at most the segment's `tmax` (clamped to `T_INFINITY`), or the
    /// limit set before the leaf came.
    pub exit: f32,
}

/// `2^-e`: along an axis where the direction's component is smaller in magnitude, the ray is
/// parallel to the axis's planes.
pub(in crate::accel) const MIN_DIRECTION: f32 =
    f32::from_bits((127 - TREE_WALK_DIRECTION_EXPONENT) << 23);

/// The bit of each axis (x, y, z) in the walks' axis masks (Revelles' octant numbering).
pub(in crate::accel) const AXIS_BITS: [u32; 3] = [4, 2, 1];

/// GLSL's `min` (`y < x ? y : x`) for operands that are never NaN.
pub(in crate::accel) fn min(x: f32, y: f32) -> f32 {
    if y < x {
        y
    } else {
        x
    }
}

/// GLSL's `max` (`x < y ? y : x`) for operands that are never NaN.
pub(in crate::accel) fn max(x: f32, y: f32) -> f32 {
    if x < y {
        y
    } else {
        x
    }
}

/// A segment set up for the tree walks: origin, reciprocal direction, parallel axes and
/// clamped bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(in crate::accel) struct TreeRay {
    pub origin: Vec3,
    /// Per axis `1 / d`, or 0 along a parallel axis.
    pub inv: Vec3,
    /// [`AXIS_BITS`] of the parallel axes (`|d| < 2^-64`).
    pub parallel: u32,
    /// The segment's bounds, clamped to `±T_INFINITY`.
    pub tmin: f32,
    pub tmax: f32,
}

impl TreeRay {
    /// The walk's ray for `segment`; `None` for a NaN or infinity in its origin or direction, a
    /// NaN bound, or `tmin > tmax`.
    pub fn new(segment: &Segment) -> Option<Self> {
        let Segment {
            origin,
            dir,
            tmin,
            tmax,
        } = *segment;
        // `tmin <= tmax` is false for a NaN bound too.
        let ordered = tmin <= tmax;
        if !(origin.is_finite() && dir.is_finite() && ordered) {
            return None;
        }
        let mut inv = Vec3::ZERO;
        let mut parallel = 0;
        for a in 0..3 {
            if dir[a].abs() < MIN_DIRECTION {
                parallel |= AXIS_BITS[a];
            } else {
                inv[a] = 1.0 / dir[a];
            }
        }
        Some(TreeRay {
            origin,
            inv,
            parallel,
            tmin: min(max(tmin, -T_INFINITY), T_INFINITY),
            tmax: min(max(tmax, -T_INFINITY), T_INFINITY),
        })
    }

    /// Whether the ray is parallel to the planes across `axis`.
    pub fn is_parallel(&self, axis: usize) -> bool {
        self.parallel & AXIS_BITS[axis] != 0
    }

    /// Distance along the ray to the plane at `position` across `axis`; for a parallel axis,
    /// `+T_INFINITY` below the plane and `−T_INFINITY` on or above it.
    pub fn plane(&self, axis: usize, position: f32) -> f32 {
        if self.is_parallel(axis) {
            if self.origin[axis] < position {
                T_INFINITY
            } else {
                -T_INFINITY
            }
        } else {
            (position - self.origin[axis]) * self.inv[axis]
        }
    }

    /// Per axis, the distances to the box's face the ray enters by and to the face it leaves by;
    /// for a parallel axis `(−T_INFINITY, T_INFINITY)` when the origin is within the closed
    /// slab, `(T_INFINITY, −T_INFINITY)` when not.
    pub fn slabs(&self, lo: Vec3, hi: Vec3) -> (Vec3, Vec3) {
        let (mut near, mut far) = (Vec3::ZERO, Vec3::ZERO);
        for a in 0..3 {
            if self.is_parallel(a) {
                let inside = lo[a] <= self.origin[a] && self.origin[a] <= hi[a];
                (near[a], far[a]) = if inside {
                    (-T_INFINITY, T_INFINITY)
                } else {
                    (T_INFINITY, -T_INFINITY)
                };
                continue;
            }
            let (first, last) = if self.inv[a] < 0.0 {
                (hi[a], lo[a])
            } else {
                (lo[a], hi[a])
            };
            near[a] = self.plane(a, first);
            far[a] = self.plane(a, last);
        }
        (near, far)
    }

    /// The segment clipped to the box `[lo, hi]` (slab test, Kay & Kajiya 1986), if it meets it.
    pub fn clip(&self, lo: Vec3, hi: Vec3) -> Option<(f32, f32)> {
        let (near, far) = self.slabs(lo, hi);
        let entry = max(max(max(near.x, near.y), near.z), self.tmin);
        let exit = min(min(min(far.x, far.y), far.z), self.tmax);
        (entry <= exit).then_some((entry, exit))
    }
}

/// A walk through a [`KdTree`], yielding its leaves in t order.
#[derive(Clone, Debug)]
pub struct KdTreeWalk<'a> {
    nodes: &'a [KdNode],
    ray: TreeRay,
    /// Nodes still to visit, each with its `[near, far]` range of t, the nearest on top.
    stack: [(u32, f32, f32); MAX_DEPTH],
    pushed: usize,
    /// Where the walk ends: `tmax`, or a hit passed to [`KdTreeWalk::limit`].
    t_end: f32,
}

impl<'a> KdTreeWalk<'a> {
    /// Starts the walk of `segment` through `tree`; `None` when it meets no node (an empty tree,
    /// a segment that misses the root box, or one with a NaN or infinity in it).
    pub fn begin(tree: &'a KdTree, segment: &Segment) -> Option<Self> {
        Self::begin_in(&tree.nodes, tree.min, tree.max, segment)
    }

    /// [`KdTreeWalk::begin`] through the nodes `nodes` of a tree whose root box is
    /// `[min, max]`, wherever they are stored (the packed node array the kernels read).
    pub fn begin_in(nodes: &'a [KdNode], min: Vec3, max: Vec3, segment: &Segment) -> Option<Self> {
        let ray = TreeRay::new(segment)?;
        if nodes.is_empty() {
            return None;
        }
        let (near, far) = ray.clip(min, max)?;
        let mut stack = [(0u32, 0.0f32, 0.0f32); MAX_DEPTH];
        stack[0] = (0, near, far);
        Some(KdTreeWalk {
            nodes,
            ray,
            stack,
            pushed: 1,
            t_end: ray.tmax,
        })
    }

    /// Ends the walk at `t`: the leaves that begin beyond `t` are not visited.
    pub fn limit(&mut self, t: f32) {
        self.t_end = min(self.t_end, t);
    }

    /// The next leaf with references, counting in `cost.nodes` every node entered (fetched),
    /// leaves included; `None` at the end of the walk.
    ///
    /// On a tree deeper than [`MAX_DEPTH`], which the builder never makes, the walk ends when its
    /// stack is full rather than grow it, as the GPU's must.
    pub fn next_leaf(&mut self, cost: &mut WalkCost) -> Option<Leaf> {
        let nodes = self.nodes;
        while self.pushed > 0 {
            self.pushed -= 1;
            let (mut index, mut near, far) = self.stack[self.pushed];
            if near > self.t_end {
                self.pushed = 0;
                return None;
            }
            let mut far = min(far, self.t_end);
            loop {
                let Some(node) = nodes.get(index as usize) else {
                    self.pushed = 0;
                    return None;
                };
                cost.nodes += 1;
                if node.is_leaf() {
                    if node.count == 0 {
                        break;
                    }
                    return Some(Leaf {
                        first: node.child_or_first,
                        count: node.count,
                        entry: near,
                        exit: far,
                    });
                }
                let axis = node.axis();
                let t = self.ray.plane(axis, node.split_position());
                let below = node.child_or_first;
                let below_empty = node.flags & super::KdNode::BELOW_EMPTY != 0;
                let above_empty = node.flags & super::KdNode::ABOVE_EMPTY != 0;
                // The child the ray is in first, and the one it crosses into at t (a parallel
                // ray counts as going up).
                let (first, first_empty, second, second_empty) = if self.ray.inv[axis] < 0.0 {
                    (below + 1, above_empty, below, below_empty)
                } else {
                    (below, below_empty, below + 1, above_empty)
                };
                if t >= far {
                    if first_empty {
                        break;
                    }
                    index = first;
                } else if t <= near {
                    if second_empty {
                        break;
                    }
                    index = second;
                } else if first_empty {
                    if second_empty {
                        break;
                    }
                    (index, near) = (second, t);
                } else {
                    if !second_empty {
                        if self.pushed == MAX_DEPTH {
                            self.pushed = 0;
                            return None;
                        }
                        self.stack[self.pushed] = (second, t, far);
                        self.pushed += 1;
                    }
                    (index, far) = (first, t);
                }
            }
        }
        None
    }
}

/// A walk that yields leaves in t order: what the queries run over.
pub trait LeafWalk {
    /// The next leaf with references, counting the nodes entered in `cost.nodes`.
    fn next_leaf(&mut self, cost: &mut WalkCost) -> Option<Leaf>;
    /// Ends the walk at `t`.
    fn limit(&mut self, t: f32);
}

impl LeafWalk for KdTreeWalk<'_> {
    fn next_leaf(&mut self, cost: &mut WalkCost) -> Option<Leaf> {
        KdTreeWalk::next_leaf(self, cost)
    }

    fn limit(&mut self, t: f32) {
        KdTreeWalk::limit(self, t);
    }
}

/// Runs `query` over the leaves of `walk` (or over none), whose references index
/// `references`: `intersect(primitive, t_max)` on each reference of each leaf in t order,
/// `t_max` being the best hit so far (or `segment.tmax`) but at most the leaf's exit; a hit
/// becomes the best and limits the walk; a later primitive at the same distance replaces an
/// earlier one. Returns the best `(primitive, t)` (for [`Query::Any`], the first) and the
/// walk's cost.
pub fn query_leaves(
    walk: Option<impl LeafWalk>,
    references: &[u32],
    segment: &Segment,
    query: Query,
    mut intersect: impl FnMut(u32, f32) -> Option<f32>,
) -> (Option<(u32, f32)>, WalkCost) {
    let mut cost = WalkCost::default();
    let Some(mut walk) = walk else {
        return (None, cost);
    };
    let mut best: Option<(u32, f32)> = None;
    while let Some(leaf) = walk.next_leaf(&mut cost) {
        let first = leaf.first as usize;
        let refs = references
            .get(first..first + leaf.count as usize)
            .unwrap_or(&[]);
        for &primitive in refs {
            cost.tests += 1;
            let t_max = min(best.map_or(segment.tmax, |b| b.1), leaf.exit);
            if let Some(t) = intersect(primitive, t_max) {
                best = Some((primitive, t));
                if query == Query::Any {
                    return (best, cost);
                }
                walk.limit(t);
            }
        }
    }
    (best, cost)
}

impl KdTree {
    /// Walks `segment` through the tree, calling `intersect(primitive, t_max)` on each
    /// reference of each leaf in t order, where `t_max` is the best hit so far (or
    /// `segment.tmax`) but at most the leaf's exit. `intersect` returns the primitive's hit
    /// distance if it has one in `[segment.tmin, t_max]`, and that hit becomes the best and
    /// limits the walk; a later primitive at the same distance replaces an earlier one. Returns
    /// the best `(primitive, t)` (for [`Query::Any`], the first) and the walk's cost.
    ///
    /// The same contract as `Bvh::walk`, written over [`KdTreeWalk`] ([`query_leaves`]) as the
    /// GPU queries are over its GLSL twin.
    pub fn walk(
        &self,
        segment: &Segment,
        query: Query,
        intersect: impl FnMut(u32, f32) -> Option<f32>,
    ) -> (Option<(u32, f32)>, WalkCost) {
        let walk = KdTreeWalk::begin(self, segment);
        query_leaves(walk, &self.references, segment, query, intersect)
    }
}
