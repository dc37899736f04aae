//! Bounding volume hierarchy: a binary BVH over primitives, built on the CPU by binned SAH
//! (Wald, "On fast Construction of SAH-based Bounding Volume Hierarchies", IEEE Symposium on
//! Interactive Ray Tracing 2007), in the flat layout a GPU walk reads, and its CPU walk.
//!
//! - `build`: the parallel, deterministic build (bounds, binning, partition, flattening).
//! - [`walk`]: the ordered traversal that yields candidate primitives to a query.
//!
//! The cost model is MacDonald & Booth, "Heuristics for ray tracing using space subdivision"
//! (The Visual Computer 6(3), 1990): a node costs [`TRAVERSAL_COST`] plus, for each child, the
//! probability of a ray that hits the node hitting the child (their surface-area ratio) times
//! the child's cost; a leaf costs [`INTERSECTION_COST`] per primitive, times the primitives'
//! [`Primitives::test_cost`] (1 for triangles; more for the top level's objects in a scene
//! whose objects the kernels test with long code).

mod build;
pub mod walk;

use std::mem::{offset_of, size_of};

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

use super::Primitives;

pub use walk::{BvhCandidates, Query, Segment, WalkCost, MAX_PACKED_INDEX};

/// Deepest level a node may have (the root is level 0), and so the size of the walk's fixed
/// stack: a walk pushes at most one node per level it descends.
///
/// The builder guarantees it for every input (see `build`): a node that could not otherwise
/// reach leaves of at most [`MAX_LEAF_PRIMITIVES`] within the levels left is split at its
/// median, which halves it. 32 levels hold 4 · 2^32 primitives that way, and the binned SAH
/// reaches 13, 18 and 20 levels on the bunny and the 48 k and 202 k dragons, so the bound costs
/// nothing there while keeping the GPU walk's stack at 32 words.
pub const MAX_DEPTH: usize = 32;

/// Most primitives in a leaf. Nodes with more are always split; nodes with at most this many
/// become leaves when the SAH says splitting costs more.
pub const MAX_LEAF_PRIMITIVES: usize = 4;

/// Bins per axis over a node's centroid bounds. Wald 2007 finds 16 bins within a few percent of
/// the full sweep's SAH cost; 16 bins of the three axes (48 bounds) stay in L1.
pub const BINS: usize = 16;

/// SAH cost of visiting an interior node (two box tests and a 64-byte fetch), relative to
/// [`INTERSECTION_COST`]. Measured with the walk's counts over 20 000 rays of the bunny and the
/// 48 k dragon, taking a node visit as two triangle tests: the cost `2 · nodes + triangles` a ray
/// moves by under 2 % from a traversal cost of 1 to 3, while larger leaves shrink the tree from
/// 41 and 37 to 27 bytes per triangle at 2 (and 25 at 3, where leaves fill to the cap).
pub const TRAVERSAL_COST: f32 = 2.0;

/// SAH cost of testing one triangle (one primitive of `test_cost` 1).
pub const INTERSECTION_COST: f32 = 1.0;

/// One node of the flattened BVH, as the GPU reads it (32 bytes, two to a 64-byte line).
///
/// `count == 0`: an interior node whose children are nodes `left_or_first` and
/// `left_or_first + 1`, adjacent so that one index reaches both. `count > 0`: a leaf of the
/// primitives `references[left_or_first..left_or_first + count]`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct BvhNode {
    /// Low corner of the node's box: the union of its primitives' bounds.
    pub lo: [f32; 3],
    /// First child (interior) or first reference (leaf).
    pub left_or_first: u32,
    /// High corner of the node's box.
    pub hi: [f32; 3],
    /// Primitives of a leaf; 0 for an interior node.
    pub count: u32,
}

const _: () = assert!(size_of::<BvhNode>() == 32);
const _: () = assert!(offset_of!(BvhNode, lo) == 0);
const _: () = assert!(offset_of!(BvhNode, left_or_first) == 12);
const _: () = assert!(offset_of!(BvhNode, hi) == 16);
const _: () = assert!(offset_of!(BvhNode, count) == 28);

impl BvhNode {
    /// Whether the node is a leaf.
    pub fn is_leaf(&self) -> bool {
        self.count > 0
    }

    /// The node's box.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (Vec3::from_array(self.lo), Vec3::from_array(self.hi))
    }
}

/// A BVH over primitives: node 0 is the root (no nodes at all when no primitive has bounds).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bvh {
    /// The nodes, each pair of siblings adjacent.
    pub nodes: Vec<BvhNode>,
    /// Primitive indices, grouped by leaf; each bounded primitive appears exactly once.
    pub references: Vec<u32>,
}

/// How the builder chooses where to split a node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    /// Binned SAH over [`BINS`] bins on each axis (Wald 2007).
    Sah,
    /// Half the primitives on each side, by centroid along the widest axis of the centroids:
    /// the baseline the SAH is measured against, and a tree of minimal depth.
    Median,
}

/// What a build did and what it cost.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BvhStats {
    /// Wall time of the build.
    pub build_seconds: f64,
    /// Primitives offered (`Primitives::len`).
    pub primitives: usize,
    /// Primitives left out: no bounds, non-finite bounds, or an index past 2^31.
    pub skipped: usize,
    /// Entries in `nodes`.
    pub nodes: usize,
    /// Leaves among them.
    pub leaves: usize,
    /// Deepest leaf's level (the root is level 0).
    pub max_depth: usize,
    /// Entries in `references`.
    pub references: usize,
    /// [`Bvh::bytes`].
    pub bytes: usize,
    /// `bytes` per primitive offered.
    pub bytes_per_primitive: f64,
    /// [`Bvh::sah_cost`].
    pub sah_cost: f64,
}

impl Bvh {
    /// Builds a binned-SAH BVH over `prims` on `available_parallelism` threads.
    pub fn build(prims: &impl Primitives) -> (Bvh, BvhStats) {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        Self::build_with(prims, Split::Sah, threads)
    }

    /// [`Bvh::build`] on at most `threads` threads (at least one).
    pub fn build_with_threads(prims: &impl Primitives, threads: usize) -> (Bvh, BvhStats) {
        Self::build_with(prims, Split::Sah, threads)
    }

    /// A BVH over `prims` split by `split`, on at most `threads` threads (at least one); small
    /// subtrees build on the calling thread whatever `threads` says.
    ///
    /// Primitives whose bounds are `None` or not finite are left out. The result is the same,
    /// bit for bit, for every thread count, and no leaf is deeper than [`MAX_DEPTH`] or holds
    /// more than [`MAX_LEAF_PRIMITIVES`].
    pub fn build_with(prims: &impl Primitives, split: Split, threads: usize) -> (Bvh, BvhStats) {
        build::build(prims, split, threads.max(1))
    }

    /// [`Bvh::build_with`] without measuring the tree (what a wide tree is collapsed from):
    /// the tree and how many primitives it left out.
    pub(crate) fn build_tree(
        prims: &impl Primitives,
        split: Split,
        threads: usize,
    ) -> (Bvh, usize) {
        build::build_tree(prims, split, threads.max(1))
    }

    /// Bytes of the two arrays the GPU reads: `nodes` (32 each) and `references` (4 each).
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(self.nodes.as_slice())
            + std::mem::size_of_val(self.references.as_slice())
    }

    /// Primitives of leaf `node` (empty for interior nodes and past the end).
    pub fn leaf_references(&self, node: usize) -> &[u32] {
        self.nodes
            .get(node)
            .filter(|n| n.is_leaf())
            .and_then(|n| {
                let first = n.left_or_first as usize;
                self.references.get(first..first + n.count as usize)
            })
            .unwrap_or(&[])
    }

    /// The tree's expected cost of a ray that hits the root box (MacDonald & Booth 1990): the sum
    /// over interior nodes of `TRAVERSAL_COST · area(node) / area(root)` and over leaves of
    /// `INTERSECTION_COST · test_cost · count · area(leaf) / area(root)`, areas being surface
    /// areas and `test_cost` a primitive's ([`Primitives::test_cost`], as the builder weighs
    /// it). 0 for an empty tree; a root of zero area (all primitives flat in one axis-aligned
    /// line) counts every node as if it had the root's area.
    pub fn sah_cost(&self, test_cost: f32) -> f64 {
        let Some(root) = self.nodes.first() else {
            return 0.0;
        };
        let root_area = half_area(root.lo, root.hi);
        self.nodes
            .iter()
            .map(|n| {
                let ratio = if root_area > 0.0 {
                    half_area(n.lo, n.hi) / root_area
                } else {
                    1.0
                };
                let cost = if n.is_leaf() {
                    f64::from(INTERSECTION_COST) * f64::from(test_cost) * f64::from(n.count)
                } else {
                    f64::from(TRAVERSAL_COST)
                };
                ratio * cost
            })
            .sum()
    }

    /// Level of the deepest leaf (0 for a lone root, and for an empty tree), found by walking the
    /// tree; nodes past the end or cycles deeper than `nodes.len()` levels end the search.
    pub fn depth(&self) -> usize {
        let mut deepest = 0;
        let mut pending = if self.nodes.is_empty() {
            vec![]
        } else {
            vec![(0usize, 0usize)]
        };
        while let Some((index, level)) = pending.pop() {
            let Some(node) = self.nodes.get(index) else {
                continue;
            };
            deepest = deepest.max(level);
            if !node.is_leaf() && level < self.nodes.len() {
                let left = node.left_or_first as usize;
                pending.push((left, level + 1));
                pending.push((left + 1, level + 1));
            }
        }
        deepest
    }
}

/// Half the surface area of the box `[lo, hi]`, in f64 (the SAH needs only ratios).
pub(crate) fn half_area(lo: [f32; 3], hi: [f32; 3]) -> f64 {
    let d = (Vec3::from_array(hi) - Vec3::from_array(lo)).as_dvec3();
    d.x * d.y + d.y * d.z + d.z * d.x
}
