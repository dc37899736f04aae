//! The octree: an adaptive subdivision of a cube into eight octants, built on the CPU, in the
//! flat layout a GPU walk reads, and its CPU walk.
//!
//! - `build`: the top-down subdivision, references by exact overlap.
//! - [`walk`]: the parametric walk of Revelles, Ureña & Lastra, "An efficient parametric
//!   algorithm for octree traversal" (WSCG 2000), as a stream of leaves, the one
//!   glsl/common/octree_walk.glsl mirrors operation for operation.
//!
//! Termination (the classic rule): a node becomes a leaf when it holds at most
//! [`MAX_LEAF_PRIMITIVES`] primitives or lies at level [`MAX_DEPTH`], and also when splitting it
//! would separate nothing: when every child that holds a primitive would hold all of the node's
//! (10 000 copies of one triangle, or a cell that all its primitives cross), which without the
//! rule would make a full tree of copies down to `MAX_DEPTH`.
//!
//! As with the kd-tree (see `crate::accel::kdtree`), leaves reference exactly the primitives
//! that overlap their box grown by [`Octree::margin`], and a walk yields leaves in t order with
//! their `[entry, exit]` ranges; the root is a cube, so that flat scenes get square cells.

mod build;
pub mod walk;

use std::mem::{offset_of, size_of};

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

use super::kdtree::{enlarged, NodeBox, TreeRecord};
use super::Primitives;

pub use walk::OctreeWalk;

/// Deepest level a leaf may have (the root is level 0), and so the number of frames of the
/// walk's fixed stack (one per interior node on the path). 10 levels make cells of 1/1024 of
/// the root's side.
pub const MAX_DEPTH: usize = crate::gpu::OCTREE_MAX_DEPTH as usize;

/// Most primitives a leaf above [`MAX_DEPTH`] holds, unless splitting it separates nothing (the
/// "K" of the termination rule).
pub const MAX_LEAF_PRIMITIVES: usize = 8;

/// One node of the flattened octree, as the GPU reads it: 16 bytes, four u32 words.
///
/// - `first`: interior: the first of its eight children, which are contiguous, child `c` being
///   the octant `c = 4·x + 2·y + z` where `x`, `y`, `z` are 1 for the upper half along that
///   axis (Revelles' numbering); leaf: its first reference.
/// - `count`: leaf: its number of references; interior: 0.
/// - `flags`: bit 31 ([`OctreeNode::LEAF`]): a leaf; interior: bit `c` (0–7) set when child `c`
///   holds references, so the walk skips empty children unfetched.
/// - `reserved`: 0.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct OctreeNode {
    /// First child (interior) or first reference (leaf).
    pub first: u32,
    /// References of a leaf; 0 for an interior node.
    pub count: u32,
    /// [`OctreeNode::LEAF`], or the mask of children with references.
    pub flags: u32,
    /// Always 0.
    pub reserved: u32,
}

const _: () = assert!(size_of::<OctreeNode>() == 16);
const _: () = assert!(offset_of!(OctreeNode, first) == 0);
const _: () = assert!(offset_of!(OctreeNode, count) == 4);
const _: () = assert!(offset_of!(OctreeNode, flags) == 8);
const _: () = assert!(offset_of!(OctreeNode, reserved) == 12);

impl OctreeNode {
    /// Flag of a leaf.
    pub const LEAF: u32 = crate::gpu::OCTREE_LEAF;

    /// A leaf of the references `first..first + count`.
    pub fn leaf(first: u32, count: u32) -> Self {
        OctreeNode {
            first,
            count,
            flags: Self::LEAF,
            reserved: 0,
        }
    }

    /// Whether the node is a leaf.
    pub fn is_leaf(&self) -> bool {
        self.flags & Self::LEAF != 0
    }

    /// Whether child `c` of an interior node holds references.
    pub fn occupied(&self, c: usize) -> bool {
        !self.is_leaf() && self.flags & (1 << c) != 0
    }
}

/// An octree over primitives: node 0 is the root (no nodes at all when no primitive has
/// bounds).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Octree {
    /// Low corner of the root cube: the grid's padded box of the primitives' bounds.
    pub min: Vec3,
    /// High corner of the root cube: `min` plus the padded box's longest side on every axis.
    pub max: Vec3,
    /// How far beyond its box a leaf references primitives (as the kd-tree's).
    pub margin: f32,
    /// The nodes, the eight children of each interior node contiguous.
    pub nodes: Vec<OctreeNode>,
    /// Primitive indices, grouped by leaf, ascending within a leaf.
    pub references: Vec<u32>,
}

/// What a build did and what it cost.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OctreeStats {
    /// Wall time of the build.
    pub build_seconds: f64,
    /// Primitives offered (`Primitives::len`).
    pub primitives: usize,
    /// Primitives left out: no bounds, non-finite bounds, or an index past `u32::MAX`.
    pub skipped: usize,
    /// Entries in `nodes`.
    pub nodes: usize,
    /// Leaves among them.
    pub leaves: usize,
    /// Leaves without references.
    pub empty_leaves: usize,
    /// Deepest leaf's level (the root is level 0).
    pub max_depth: usize,
    /// Entries in `references`.
    pub references: usize,
    /// [`Octree::bytes`].
    pub bytes: usize,
    /// `bytes` per primitive offered.
    pub bytes_per_primitive: f64,
}

impl Octree {
    /// Builds an octree over `prims` on `available_parallelism` threads.
    pub fn build(prims: &impl Primitives) -> (Octree, OctreeStats) {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        Self::build_with_threads(prims, threads)
    }

    /// [`Octree::build`] on at most `threads` threads (at least one); small subtrees build on
    /// the calling thread whatever `threads` says.
    ///
    /// Primitives whose bounds are `None` or not finite are left out. The result is the same,
    /// bit for bit, for every thread count.
    pub fn build_with_threads(prims: &impl Primitives, threads: usize) -> (Octree, OctreeStats) {
        build::build(prims, threads.max(1))
    }

    /// Bytes of the two arrays the GPU reads: `nodes` (16 each) and `references` (4 each).
    pub fn bytes(&self) -> usize {
        size_of_val(self.nodes.as_slice()) + size_of_val(self.references.as_slice())
    }

    /// The root cube `(min, max)`.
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
                let first = n.first as usize;
                self.references.get(first..first + n.count as usize)
            })
            .unwrap_or(&[])
    }

    /// Every node's box and level, by node index, found by halving from the root cube as the
    /// builder does; nodes the walk does not reach (none in a built tree) keep a default entry.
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
            if node.is_leaf() || level >= MAX_DEPTH {
                continue;
            }
            for c in 0..8 {
                let (c_lo, c_hi) = octant(lo, hi, c);
                pending.push((node.first as usize + c, c_lo, c_hi, level + 1));
            }
        }
        boxes
    }

    /// Level of the deepest leaf (0 for a lone root, and for an empty tree).
    pub fn depth(&self) -> usize {
        self.node_boxes().iter().map(|b| b.level).max().unwrap_or(0)
    }

    /// The box `[lo, hi]` grown by [`Octree::margin`]: the box whose overlapping primitives a
    /// leaf of box `[lo, hi]` references.
    pub fn enlarged(&self, lo: Vec3, hi: Vec3) -> (Vec3, Vec3) {
        enlarged(lo, hi, self.margin)
    }
}

/// Octant `c` (`4·x + 2·y + z`) of the box `[lo, hi]`, split at its f32 middle
/// `(lo + hi) · 0.5`.
pub fn octant(lo: Vec3, hi: Vec3, c: usize) -> (Vec3, Vec3) {
    let mid = (lo + hi) * 0.5;
    let (mut c_lo, mut c_hi) = (lo, mid);
    for (axis, bit) in [(0, 4), (1, 2), (2, 1)] {
        if c & bit != 0 {
            c_lo[axis] = mid[axis];
            c_hi[axis] = hi[axis];
        }
    }
    (c_lo, c_hi)
}
