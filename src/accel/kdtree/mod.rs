//! The kd-tree: a binary space subdivision by axis-aligned planes, built on the CPU by the
//! surface area heuristic in O(N log N) after Wald & Havran, "On building fast kd-Trees for Ray
//! Tracing, and on doing that in O(N log N)" (IEEE Symposium on Interactive Ray Tracing 2006),
//! in the flat layout a GPU walk reads, and its CPU walk.
//!
//! - `build`: the sorted event lists, the plane sweep, the split with perfect clipping.
//! - [`walk`]: the ordered walk as a stream of leaves, the one glsl/common/kdtree_walk.glsl
//!   mirrors operation for operation.
//!
//! Like the grid, the kd-tree subdivides space and references a primitive from every leaf it
//! overlaps, so a walk yields leaves in t order, each with the `[entry, exit]` range of t it
//! spans, and a query accepts a hit only up to the exit of the leaf that yielded it (a hit
//! beyond is found again in the leaf that holds it). Leaf `L` references exactly the primitives
//! that overlap its box grown by [`KdTree::margin`] ([`Primitives::overlaps`]); the margin, as the
//! grid's, covers the f32 rounding of the walk's plane distances.
//!
//! The octree (`crate::accel::octree`) shares the 48-byte [`TreeRecord`], the margin and the ray
//! set-up of the walk with this module.

mod build;
pub mod walk;

use std::mem::{offset_of, size_of};

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

use super::builder::{round_down, round_up};
use super::grid::MARGIN_SCALE_RELATIVE;
use super::Primitives;

pub use walk::{query_leaves, KdTreeWalk, Leaf, LeafWalk};

/// Deepest level a leaf may have (the root is level 0), and so the size of the walk's fixed
/// stack, which holds at most one entry per level below the root. The depth limit of a build,
/// `8 + 1.3 · log2 N` (Wald & Havran 2006), reaches it at about 360 000 primitives.
pub const MAX_DEPTH: usize = crate::gpu::KDTREE_MAX_DEPTH as usize;

/// SAH cost of visiting an interior node (one plane distance, a 16-byte fetch, maybe a push),
/// relative to [`INTERSECTION_COST`]. Measured with the walk's counts over 20 000 rays of the
/// bunny and the 48 k dragon, the per-ray work `nodes + 1.5 · tests` is least at 1 (22.2 and
/// 27.2) against 2 (22.8, 27.8) and 3 (23.7, 28.9); but 2 halves the tree (bunny 161 → 84,
/// 202 k dragon 157 → 81 bytes a triangle) and takes 0.64 of the build, for kernel walks
/// 0.91–1.0 as fast on lavapipe (docs/BENCHMARKS.md), and a tree half the size stays within
/// the device's storage-buffer range, and so off the slower address path, for meshes twice as
/// large.
pub const TRAVERSAL_COST: f64 = 2.0;

/// SAH cost of testing one primitive of `test_cost` 1 (a triangle); the builder weighs each
/// primitive by its set's [`Primitives::test_cost`], as the BVH builder does.
pub const INTERSECTION_COST: f64 = 1.5;

/// Factor on the SAH cost of a split that leaves one side empty, which favours cutting off
/// empty space (Wald & Havran's 0.8; against 1, the same per-ray work within 2 % either way).
pub const EMPTY_BONUS: f64 = 0.8;

/// One node of the flattened kd-tree, as the GPU reads it: 16 bytes, four u32 words (a `uvec4`
/// of the shared node array).
///
/// - `split`: interior: the plane's coordinate, as f32 bits; leaf: 0.
/// - `flags`: bits 0–1: the split axis (0 x, 1 y, 2 z), or 3 ([`KdNode::LEAF`]) for a leaf;
///   bit 2 ([`KdNode::BELOW_EMPTY`]): the child below the plane is an empty leaf; bit 3
///   ([`KdNode::ABOVE_EMPTY`]): the child above it is. The walk skips empty children unfetched.
/// - `child_or_first`: interior: the child below the plane, the child above being the next
///   node; leaf: its first reference.
/// - `count`: leaf: its number of references; interior: 0.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct KdNode {
    /// The split coordinate's f32 bits (interior) or 0 (leaf).
    pub split: u32,
    /// Axis or [`KdNode::LEAF`] in bits 0–1, empty children in bits 2–3.
    pub flags: u32,
    /// The child below the plane (interior) or the first reference (leaf).
    pub child_or_first: u32,
    /// References of a leaf; 0 for an interior node.
    pub count: u32,
}

const _: () = assert!(size_of::<KdNode>() == 16);
const _: () = assert!(offset_of!(KdNode, split) == 0);
const _: () = assert!(offset_of!(KdNode, flags) == 4);
const _: () = assert!(offset_of!(KdNode, child_or_first) == 8);
const _: () = assert!(offset_of!(KdNode, count) == 12);

impl KdNode {
    /// The value of the axis bits of a leaf.
    pub const LEAF: u32 = crate::gpu::KDTREE_LEAF;
    /// Flag: the child below the plane is an empty leaf.
    pub const BELOW_EMPTY: u32 = crate::gpu::KDTREE_BELOW_EMPTY;
    /// Flag: the child above the plane is an empty leaf.
    pub const ABOVE_EMPTY: u32 = crate::gpu::KDTREE_ABOVE_EMPTY;

    /// A leaf of the references `first..first + count`.
    pub fn leaf(first: u32, count: u32) -> Self {
        KdNode {
            split: 0,
            flags: Self::LEAF,
            child_or_first: first,
            count,
        }
    }

    /// Whether the node is a leaf.
    pub fn is_leaf(&self) -> bool {
        self.flags & 3 == Self::LEAF
    }

    /// The split axis of an interior node (0 x, 1 y, 2 z).
    pub fn axis(&self) -> usize {
        (self.flags & 3) as usize
    }

    /// The split plane's coordinate along [`KdNode::axis`].
    pub fn split_position(&self) -> f32 {
        f32::from_bits(self.split)
    }
}

/// The 48-byte record of one tree the GPU receives (GLSL's `GpuTree`).
pub use crate::gpu::GpuTree as TreeRecord;

impl TreeRecord {
    /// The record of a tree with root box `(min, max)`, `node_count` nodes from `first_node`,
    /// references from `first_reference`, and `depth` levels.
    pub fn new(
        (min, max): (Vec3, Vec3),
        first_node: u32,
        node_count: u32,
        first_reference: u32,
        depth: u32,
    ) -> Self {
        TreeRecord {
            min: min.extend(0.0).to_array(),
            max: max.extend(0.0).to_array(),
            nodes: [first_node, node_count, first_reference, depth],
        }
    }
}

/// A kd-tree over primitives: node 0 is the root (no nodes at all when no primitive has bounds).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KdTree {
    /// Low corner of the root box: the primitives' bounds padded as the grid's
    /// (`1e-5 · (|extent| + max |coordinate|)`), so that none lies on its faces.
    pub min: Vec3,
    /// High corner of the root box.
    pub max: Vec3,
    /// How far beyond its box a leaf references primitives (see [`spatial_margin`]).
    pub margin: f32,
    /// The nodes, the two children of each interior node adjacent.
    pub nodes: Vec<KdNode>,
    /// Primitive indices, grouped by leaf, ascending within a leaf.
    pub references: Vec<u32>,
}

/// How the builder chooses a node's plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    /// The cheapest plane by the SAH over every event of the three axes (Wald & Havran 2006).
    Sah,
    /// The spatial middle of the node's longest axis, with the same SAH termination: the
    /// baseline the SAH planes are measured against.
    Median,
}

/// What a build did and what it cost.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KdTreeStats {
    /// Wall time of the build.
    pub build_seconds: f64,
    /// Primitives offered (`Primitives::len`).
    pub primitives: usize,
    /// Primitives left out: no bounds, non-finite bounds, or an index past 2^30.
    pub skipped: usize,
    /// Entries in `nodes`.
    pub nodes: usize,
    /// Leaves among them.
    pub leaves: usize,
    /// Leaves without references.
    pub empty_leaves: usize,
    /// Deepest leaf's level (the root is level 0).
    pub max_depth: usize,
    /// The build's depth limit, `min(8 + 1.3 · log2 N, MAX_DEPTH)` rounded.
    pub depth_limit: usize,
    /// Entries in `references`.
    pub references: usize,
    /// [`KdTree::bytes`].
    pub bytes: usize,
    /// `bytes` per primitive offered.
    pub bytes_per_primitive: f64,
    /// [`KdTree::sah_cost`].
    pub sah_cost: f64,
}

/// A node's box and level, as [`KdTree::node_boxes`] finds them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NodeBox {
    /// Low corner.
    pub lo: Vec3,
    /// High corner.
    pub hi: Vec3,
    /// Level (the root is 0).
    pub level: usize,
}

impl KdTree {
    /// Builds an SAH kd-tree over `prims` on `available_parallelism` threads.
    pub fn build(prims: &impl Primitives) -> (KdTree, KdTreeStats) {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        Self::build_with(prims, Split::Sah, threads)
    }

    /// [`KdTree::build`] on at most `threads` threads (at least one).
    pub fn build_with_threads(prims: &impl Primitives, threads: usize) -> (KdTree, KdTreeStats) {
        Self::build_with(prims, Split::Sah, threads)
    }

    /// A kd-tree over `prims` split by `split`, on at most `threads` threads (at least one);
    /// small subtrees build on the calling thread whatever `threads` says.
    ///
    /// Primitives whose bounds are `None` or not finite are left out. The result is the same,
    /// bit for bit, for every thread count, and no leaf is deeper than [`MAX_DEPTH`].
    pub fn build_with(
        prims: &impl Primitives,
        split: Split,
        threads: usize,
    ) -> (KdTree, KdTreeStats) {
        build::build(prims, split, threads.max(1))
    }

    /// Bytes of the two arrays the GPU reads: `nodes` (16 each) and `references` (4 each).
    pub fn bytes(&self) -> usize {
        size_of_val(self.nodes.as_slice()) + size_of_val(self.references.as_slice())
    }

    /// The root box `(min, max)`.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.min, self.max)
    }

    /// The GPU record of this tree, its nodes and references placed at `first_node` and
    /// `first_reference` of the shared arrays.
    pub fn record(&self, first_node: u32, first_reference: u32) -> TreeRecord {
        TreeRecord::new(
            self.bounds(),
            first_node,
            u32::try_from(self.nodes.len()).unwrap_or(u32::MAX),
            first_reference,
            u32::try_from(self.depth()).unwrap_or(u32::MAX),
        )
    }

    /// Primitives of leaf `node` (empty for interior nodes and past the end).
    pub fn leaf_references(&self, node: usize) -> &[u32] {
        self.nodes
            .get(node)
            .filter(|n| n.is_leaf())
            .and_then(|n| {
                let first = n.child_or_first as usize;
                self.references.get(first..first + n.count as usize)
            })
            .unwrap_or(&[])
    }

    /// Every node's box and level, by node index, found by walking the tree from the root box;
    /// nodes the walk does not reach (there are none in a built tree) keep a default entry.
    pub fn node_boxes(&self) -> Vec<NodeBox> {
        let mut boxes = vec![NodeBox::default(); self.nodes.len()];
        let mut pending = if self.nodes.is_empty() {
            vec![]
        } else {
            vec![(0usize, self.min, self.max, 0usize)]
        };
        while let Some((index, lo, hi, level)) = pending.pop() {
            let Some(node) = self.nodes.get(index) else {
                continue;
            };
            boxes[index] = NodeBox { lo, hi, level };
            if node.is_leaf() || level >= self.nodes.len() {
                continue;
            }
            let (axis, split) = (node.axis(), node.split_position());
            let (mut below_hi, mut above_lo) = (hi, lo);
            below_hi[axis] = split;
            above_lo[axis] = split;
            let below = node.child_or_first as usize;
            pending.push((below, lo, below_hi, level + 1));
            pending.push((below + 1, above_lo, hi, level + 1));
        }
        boxes
    }

    /// Level of the deepest leaf (0 for a lone root, and for an empty tree).
    pub fn depth(&self) -> usize {
        self.node_boxes().iter().map(|b| b.level).max().unwrap_or(0)
    }

    /// The tree's expected cost of a ray that meets the root box (MacDonald & Booth 1990):
    /// the sum over interior nodes of `TRAVERSAL_COST · area(node) / area(root)` and over
    /// leaves of `INTERSECTION_COST · test_cost · count · area(leaf) / area(root)`, areas being
    /// surface areas and `test_cost` a primitive's ([`Primitives::test_cost`], as the builder
    /// weighs it; no empty-space bonus: this is the tree's cost, not the builder's heuristic).
    pub fn sah_cost(&self, test_cost: f32) -> f64 {
        let root_area = half_area(self.min, self.max);
        self.node_boxes()
            .iter()
            .zip(&self.nodes)
            .map(|(b, n)| {
                let ratio = if root_area > 0.0 {
                    half_area(b.lo, b.hi) / root_area
                } else {
                    1.0
                };
                let cost = if n.is_leaf() {
                    INTERSECTION_COST * f64::from(test_cost) * f64::from(n.count)
                } else {
                    TRAVERSAL_COST
                };
                ratio * cost
            })
            .sum()
    }

    /// The box `[lo, hi]` grown by [`KdTree::margin`]: the box whose overlapping primitives a
    /// leaf of box `[lo, hi]` references.
    pub fn enlarged(&self, lo: Vec3, hi: Vec3) -> (Vec3, Vec3) {
        enlarged(lo, hi, self.margin)
    }
}

/// Half the surface area of the box `[lo, hi]`, in f64 (the SAH needs only ratios).
pub(in crate::accel) fn half_area(lo: Vec3, hi: Vec3) -> f64 {
    let d = (hi - lo).as_dvec3();
    d.x * d.y + d.y * d.z + d.z * d.x
}

/// The margin of a tree whose root box is `[min, max]`: the grid's relative margin
/// ([`MARGIN_SCALE_RELATIVE`]) of `|max − min| + max |coordinate|`, rounded up.
///
/// It covers the f32 error of the walk's plane distances (three roundings each, `(s − o) · 1/d`)
/// and of the octree's halved ones, for origins up to about ten root diagonals away; a node
/// box needs no term of its own, as its planes are f32 values the walk reads or halves exactly
/// as the builder did.
pub(in crate::accel) fn spatial_margin(min: Vec3, max: Vec3) -> f32 {
    let scale = (max - min).as_dvec3().length() + f64::from(min.abs().max(max.abs()).max_element());
    round_up(f64::from(MARGIN_SCALE_RELATIVE) * scale)
}

/// The box `[lo, hi]` grown by `margin` on every side, in f64 and rounded outward to f32.
pub(in crate::accel) fn enlarged(lo: Vec3, hi: Vec3, margin: f32) -> (Vec3, Vec3) {
    let m = f64::from(margin);
    (
        Vec3::from_array(lo.to_array().map(|x| round_down(f64::from(x) - m))),
        Vec3::from_array(hi.to_array().map(|x| round_up(f64::from(x) + m))),
    )
}
