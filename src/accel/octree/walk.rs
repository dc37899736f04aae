//! The CPU walk of an [`Octree`], as a stream of leaves, after Revelles, Ureña & Lastra 2000:
//! each node carries the distances `t0`, `t1` at which the ray crosses its entry and exit faces
//! on each axis; a child's are its parent's and the parent's middle distances
//! `tm = (t0 + t1) · 0.5` (the parametric middle, no division), the first child is found from
//! the entry distance, and each next one from the axis whose exit distance is least (their
//! tables `first_node` and `new_node`). Octants are numbered along the ray, an axis on which the
//! ray goes down being mirrored (`c ^ mirror`), so the walk never needs the ray to go up.
//!
//! The recursion becomes a fixed stack of one frame per interior node on the path: its first
//! child, its occupied-children mask, its `t0` and `t1` and the next octant to visit; so at
//! most [`MAX_DEPTH`] frames. [`OctreeWalk::next_leaf`] yields the next non-empty leaf with its
//! `[entry, exit]`, [`OctreeWalk::limit`] ends the walk at a hit. glsl/common/octree_walk.glsl is
//! the same walk operation for operation, with the kd-tree walk's arithmetic rules
//! (`crate::accel::kdtree::walk`: no division along a parallel axis, nothing fused into an FMA,
//! `min`/`max` of values that are never NaN): the halving is an addition, then a product by 0.5.
//!
//! The walk's middle distances are the builder's middle planes `(lo + hi) · 0.5` up to a few
//! roundings per level, which the octree's margin covers. Along a parallel axis (see
//! `crate::accel::kdtree::walk`) the ray crosses no plane: there a frame holds the node's
//! spatial interval `[lo, hi]` instead of distances, halved the same way (and so exactly as the
//! builder halves it), the octant's half is the one holding the origin (the upper one on the
//! middle plane), and the axis neither bounds the entry and exit nor is ever crossed.

use glam::Vec3;

use super::{Octree, OctreeNode, MAX_DEPTH};
use crate::accel::bvh::{Query, Segment, WalkCost};
use crate::accel::kdtree::walk::{max, min, query_leaves, Leaf, LeafWalk, TreeRay, AXIS_BITS};
use crate::gpu::T_INFINITY;

/// One interior node on the walk's path.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Frame {
    /// The node's first child.
    first: u32,
    /// Bits 4–11: the node's occupied children (actual octants); bits 0–3: the next octant
    /// to visit, numbered along the ray (8: none left).
    state: u32,
    /// Per axis, the distance to the face the ray enters by (along a parallel axis, the
    /// node's low coordinate).
    t0: Vec3,
    /// Per axis, the distance to the face it leaves by (along a parallel axis, the high
    /// coordinate).
    t1: Vec3,
}

/// The octant a node's walk starts in: along each axis the upper half (along the ray) when the
/// ray has crossed the middle by `start` (Revelles' `first_node`), along a parallel axis the
/// half that holds the origin.
fn first_octant(ray: &TreeRay, t0: Vec3, t1: Vec3, start: f32) -> u32 {
    let tm = (t0 + t1) * 0.5;
    let mut c = 0;
    for a in 0..3 {
        let key = if ray.is_parallel(a) {
            ray.origin[a]
        } else {
            start
        };
        if tm[a] <= key {
            c |= AXIS_BITS[a];
        }
    }
    c
}

/// The range `[entry, exit]` of distances of a node whose frame values are `t0`, `t1`, before
/// clipping to the segment: parallel axes do not bound it.
fn entry_exit(ray: &TreeRay, t0: Vec3, t1: Vec3) -> (f32, f32) {
    let (mut entry, mut exit) = (-T_INFINITY, T_INFINITY);
    for a in 0..3 {
        if !ray.is_parallel(a) {
            entry = max(entry, t0[a]);
            exit = min(exit, t1[a]);
        }
    }
    (entry, exit)
}

/// The bit of the axis by which the ray leaves an octant whose exit distances are `t1`, ties
/// to z, then y (Revelles' `new_node`); parallel axes count as never left.
fn exit_bit(ray: &TreeRay, t1: Vec3) -> u32 {
    let t = |a: usize| {
        if ray.is_parallel(a) {
            T_INFINITY
        } else {
            t1[a]
        }
    };
    let (x, y, z) = (t(0), t(1), t(2));
    if x < y {
        if x < z {
            return 4;
        }
    } else if y < z {
        return 2;
    }
    1
}

/// A walk through an [`Octree`], yielding its leaves in t order.
#[derive(Clone, Debug)]
pub struct OctreeWalk<'a> {
    nodes: &'a [OctreeNode],
    ray: TreeRay,
    /// Bit 4, 2, 1 set when the ray goes down along x, y, z: octant `c` along the ray is
    /// octant `c ^ mirror` of the node.
    mirror: u32,
    /// Whether the root is still to be entered, its `t0` and `t1` waiting in frame 0.
    root_pending: bool,
    frames: [Frame; MAX_DEPTH],
    depth: usize,
    /// Where the walk ends: `tmax`, or a hit passed to [`OctreeWalk::limit`].
    t_end: f32,
}

impl<'a> OctreeWalk<'a> {
    /// Starts the walk of `segment` through `tree`; `None` when it meets no node (an empty tree,
    /// a segment that misses the root cube, or one with a NaN or infinity in it).
    pub fn begin(tree: &'a Octree, segment: &Segment) -> Option<Self> {
        Self::begin_in(&tree.nodes, tree.min, tree.max, segment)
    }

    /// [`OctreeWalk::begin`] through the nodes `nodes` of an octree whose root cube is
    /// `[min, max]`, wherever they are stored (the packed node array the kernels read).
    pub fn begin_in(
        nodes: &'a [OctreeNode],
        min: Vec3,
        max: Vec3,
        segment: &Segment,
    ) -> Option<Self> {
        let ray = TreeRay::new(segment)?;
        if nodes.is_empty() {
            return None;
        }
        ray.clip(min, max)?;
        let (mut t0, mut t1) = ray.slabs(min, max);
        let mut mirror = 0;
        for a in 0..3 {
            if ray.is_parallel(a) {
                (t0[a], t1[a]) = (min[a], max[a]);
            } else if ray.inv[a] < 0.0 {
                mirror |= AXIS_BITS[a];
            }
        }
        let mut frames = [Frame::default(); MAX_DEPTH];
        (frames[0].t0, frames[0].t1) = (t0, t1);
        Some(OctreeWalk {
            nodes,
            ray,
            mirror,
            root_pending: true,
            frames,
            depth: 0,
            t_end: ray.tmax,
        })
    }

    /// Ends the walk at `t`: the leaves that begin beyond `t` are not visited.
    pub fn limit(&mut self, t: f32) {
        self.t_end = min(self.t_end, t);
    }

    /// The next leaf with references, counting in `cost.nodes` every node entered (fetched),
    /// leaves included; `None` at the end of the walk.
    pub fn next_leaf(&mut self, cost: &mut WalkCost) -> Option<Leaf> {
        if self.root_pending {
            self.root_pending = false;
            let (t0, t1) = (self.frames[0].t0, self.frames[0].t1);
            let (entry, exit) = entry_exit(&self.ray, t0, t1);
            let (entry, exit) = (max(entry, self.ray.tmin), min(exit, self.t_end));
            if let Some(leaf) = self.enter(0, t0, t1, entry, exit, cost) {
                return Some(leaf);
            }
        }
        while self.depth > 0 {
            let frame = self.frames[self.depth - 1];
            let c = frame.state & 15;
            if c >= 8 {
                self.depth -= 1;
                continue;
            }
            let tm = (frame.t0 + frame.t1) * 0.5;
            let (mut t0, mut t1) = (frame.t0, frame.t1);
            for (axis, bit) in AXIS_BITS.into_iter().enumerate() {
                if c & bit != 0 {
                    t0[axis] = tm[axis];
                } else {
                    t1[axis] = tm[axis];
                }
            }
            let bit = exit_bit(&self.ray, t1);
            let next = if c & bit != 0 || self.ray.parallel & bit != 0 {
                8
            } else {
                c | bit
            };
            self.frames[self.depth - 1].state = (frame.state & !15) | next;
            let (entry, exit) = entry_exit(&self.ray, t0, t1);
            if entry > self.t_end {
                self.depth = 0;
                return None;
            }
            let octant = c ^ self.mirror;
            if exit < self.ray.tmin || (frame.state >> 4) & (1 << octant) == 0 {
                continue;
            }
            let entry = max(entry, self.ray.tmin);
            let exit = min(exit, self.t_end);
            if let Some(leaf) = self.enter(frame.first + octant, t0, t1, entry, exit, cost) {
                return Some(leaf);
            }
        }
        None
    }

    /// Enters node `index`, whose distances are `t0`, `t1` and range `[entry, exit]`: a leaf
    /// with references is returned, an interior node pushed (or, on a tree deeper than
    /// [`MAX_DEPTH`], which the builder never makes, the walk ended).
    fn enter(
        &mut self,
        index: u32,
        t0: Vec3,
        t1: Vec3,
        entry: f32,
        exit: f32,
        cost: &mut WalkCost,
    ) -> Option<Leaf> {
        let Some(node) = self.nodes.get(index as usize) else {
            self.depth = 0;
            return None;
        };
        cost.nodes += 1;
        if node.is_leaf() {
            return (node.count > 0).then_some(Leaf {
                first: node.first,
                count: node.count,
                entry,
                exit,
            });
        }
        if self.depth == MAX_DEPTH {
            self.depth = 0;
            return None;
        }
        self.frames[self.depth] = Frame {
            first: node.first,
            state: (node.flags & 0xff) << 4 | first_octant(&self.ray, t0, t1, entry),
            t0,
            t1,
        };
        self.depth += 1;
        None
    }
}

impl LeafWalk for OctreeWalk<'_> {
    fn next_leaf(&mut self, cost: &mut WalkCost) -> Option<Leaf> {
        OctreeWalk::next_leaf(self, cost)
    }

    fn limit(&mut self, t: f32) {
        OctreeWalk::limit(self, t);
    }
}

impl Octree {
    /// Walks `segment` through the tree, with the contract of `KdTree::walk`: `intersect` is
    /// called on each reference of each leaf in t order with the best hit so far (or
    /// `segment.tmax`), but at most the leaf's exit, as `t_max`; a hit becomes the best and
    /// limits the walk. Returns the best `(primitive, t)` (for [`Query::Any`], the first) and
    /// the walk's cost.
    pub fn walk(
        &self,
        segment: &Segment,
        query: Query,
        intersect: impl FnMut(u32, f32) -> Option<f32>,
    ) -> (Option<(u32, f32)>, WalkCost) {
        let walk = OctreeWalk::begin(self, segment);
        query_leaves(walk, &self.references, segment, query, intersect)
    }
}
