//! The 4-wide BVH with compressed child boxes: the binary-SAH BVH ([`Bvh`]) collapsed so that
//! each node holds up to four children, each child's box quantized to 8 bits per bound relative
//! to its parent's box, as in Ylitie, Karras & Laine, "Efficient Incoherent Ray Traversal on
//! GPUs Through Compressed Wide BVHs" (High-Performance Graphics 2017), at width 4. A node is 64
//! bytes, four 16-byte words for four child boxes, where the binary tree spends two words on
//! each box.
//!
//! - `collapse`: the binary tree to the wide one (largest child opened first), within the walk's
//!   stack, and the conservative quantization.
//! - [`walk`]: the ordered traversal that yields candidate primitives to a query (the kernels'
//!   twin is glsl/common/bvh4_walk.glsl).

mod collapse;
pub mod walk;

use std::mem::{offset_of, size_of};
use std::time::Instant;

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

use super::bvh::{BvhStats, Split};
use super::kdtree::TreeRecord;
use super::{Bvh, Primitives};
use crate::gpu::BVH4_STACK_SIZE;

pub use walk::Bvh4Candidates;

/// The largest coordinate magnitude the walk takes, of boxes and of ray origins: its distances
/// stay finite within it (`crate::gpu::BVH4_MIN_DIRECTION`).
pub const MAX_COORDINATE: f32 = 1e18;

/// Children a node holds at most.
pub const WIDTH: usize = 4;

/// Entries of the walk's stack, which the collapse keeps every tree within: on every path from
/// the root to a leaf, the children a walk pushes (all but one of each node's) add up to at most
/// this.
pub const STACK_SIZE: usize = BVH4_STACK_SIZE as usize;

/// One node: the box of its children (origin and power-of-two scales), their boxes quantized
/// within it, and the children (64 bytes, four 16-byte words).
///
/// Child `i`'s box along axis `a` is `origin[a] + q · scale[a]` in real arithmetic for its
/// bound's byte `q` (byte `i` of `lo[a]` or `hi[a]`), with `scale[a] = 2^(exponent − 127)` for
/// the exponent's byte `a` of `exponents`: the f32 bit pattern `exponent << 23`. This quantized
/// box contains the child's box; the walk measures its distances to these real planes. A child is packed as a
/// BVH stack entry: `index << 3 | count`, a node of this tree (count 0) or a leaf of `count`
/// references from `index`; an unused slot is `u32::MAX`, its bytes 0.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct Bvh4Node {
    /// Low corner of the union of the children's boxes (f32 bits).
    pub origin: [u32; 3],
    /// Biased exponents of the three scales, one byte each (x in the low byte).
    pub exponents: u32,
    /// Quantized low bounds: `lo[a]` byte `i` is child `i`'s along axis `a`; `lo[3]` is 0.
    pub lo: [u32; 4],
    /// Quantized high bounds, as `lo`.
    pub hi: [u32; 4],
    /// The children, packed; `u32::MAX` for an unused slot.
    pub children: [u32; 4],
}

const _: () = assert!(size_of::<Bvh4Node>() == 64);
const _: () = assert!(offset_of!(Bvh4Node, exponents) == 12);
const _: () = assert!(offset_of!(Bvh4Node, lo) == 16);
const _: () = assert!(offset_of!(Bvh4Node, hi) == 32);
const _: () = assert!(offset_of!(Bvh4Node, children) == 48);

impl Bvh4Node {
    /// The box's origin.
    pub fn origin(&self) -> [f32; 3] {
        self.origin.map(f32::from_bits)
    }

    /// The scale along each axis.
    pub fn scales(&self) -> [f32; 3] {
        [0, 1, 2].map(|a| f32::from_bits(((self.exponents >> (8 * a)) & 255) << 23))
    }

    /// The node's leaf children, as `(first reference, count)`.
    pub fn leaves(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        self.children
            .iter()
            .filter(|&&c| c != walk::NONE && c & walk::COUNT_MASK != 0)
            .map(|&c| (c >> walk::COUNT_BITS, c & walk::COUNT_MASK))
    }

    /// Child `i`'s quantized box, each plane rounded to f32 (which keeps it containing the
    /// child's box: the rounding is monotone and the child's bounds are f32).
    pub fn child_box(&self, i: usize) -> ([f32; 3], [f32; 3]) {
        let (origin, scales) = (self.origin(), self.scales());
        let bound = |words: &[u32; 4], a: usize| {
            let q = (words[a] >> (8 * i)) & 255;
            origin[a] + q as f32 * scales[a]
        };
        (
            [0, 1, 2].map(|a| bound(&self.lo, a)),
            [0, 1, 2].map(|a| bound(&self.hi, a)),
        )
    }
}

/// A 4-wide BVH: node 0 is the root (no nodes at all when no primitive has bounds), its box
/// `bounds`; the leaves index `references`, in the binary tree's order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bvh4 {
    pub nodes: Vec<Bvh4Node>,
    pub references: Vec<u32>,
    /// The root's box, exact: the union of every primitive's bounds.
    pub bounds: (Vec3, Vec3),
}

impl Bvh4 {
    /// Builds the binary binned-SAH BVH over `prims` ([`Bvh::build`]) and collapses it.
    pub fn build(prims: &impl Primitives) -> (Bvh4, BvhStats) {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        Self::build_with(prims, Split::Sah, threads)
    }

    /// [`Bvh4::build`] from a binary tree split by `split` on at most `threads` threads. The
    /// result is the same, bit for bit, for every thread count. The stats are the wide tree's;
    /// the build time covers both steps.
    pub fn build_with(prims: &impl Primitives, split: Split, threads: usize) -> (Bvh4, BvhStats) {
        let start = Instant::now();
        let (binary, binary_stats) = Bvh::build_with(prims, split, threads);
        let wide = Self::collapse(binary);
        let bytes = wide.bytes();
        let stats = BvhStats {
            build_seconds: start.elapsed().as_secs_f64(),
            primitives: binary_stats.primitives,
            skipped: binary_stats.skipped,
            nodes: wide.nodes.len(),
            leaves: wide.leaves(),
            max_depth: wide.depth(),
            references: wide.references.len(),
            bytes,
            bytes_per_primitive: if binary_stats.primitives > 0 {
                bytes as f64 / binary_stats.primitives as f64
            } else {
                0.0
            },
            sah_cost: wide.sah_cost(),
        };
        log::debug!("bvh4 ({split:?}) built: {stats:?}");
        (wide, stats)
    }

    /// The wide tree of a binary one, its references taken over.
    pub fn collapse(binary: Bvh) -> Bvh4 {
        collapse::collapse(binary)
    }

    /// Bytes of the two arrays the GPU reads: `nodes` (64 each) and `references` (4 each).
    pub fn bytes(&self) -> usize {
        size_of_val(self.nodes.as_slice()) + size_of_val(self.references.as_slice())
    }

    /// The GPU record of this tree, its nodes and references placed at `first_node` (in 16-byte
    /// words) and `first_reference` of the shared arrays.
    pub fn record(&self, first_node: u32, first_reference: u32) -> TreeRecord {
        TreeRecord::new(
            self.bounds,
            first_node,
            u32::try_from(self.nodes.len()).unwrap_or(u32::MAX),
            first_reference,
            u32::try_from(self.depth()).unwrap_or(u32::MAX),
        )
    }

    /// Every child of every node, as `(node, slot, packed child)`, unused slots left out.
    pub fn children(&self) -> impl Iterator<Item = (usize, usize, u32)> + '_ {
        self.nodes.iter().enumerate().flat_map(|(n, node)| {
            (0..WIDTH)
                .filter(move |&i| node.children[i] != walk::NONE)
                .map(move |i| (n, i, node.children[i]))
        })
    }

    /// Leaves: children that hold references.
    pub fn leaves(&self) -> usize {
        self.children()
            .filter(|&(_, _, c)| c & walk::COUNT_MASK != 0)
            .count()
    }

    /// Level of the deepest node (0 for a lone root and for an empty tree), found by walking the
    /// tree; children past the end or deeper than `nodes.len()` levels end the search.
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
            if level < self.nodes.len() {
                pending.extend(
                    node.children
                        .iter()
                        .filter(|&&c| c != walk::NONE && c & walk::COUNT_MASK == 0)
                        .map(|&c| ((c >> walk::COUNT_BITS) as usize, level + 1)),
                );
            }
        }
        deepest
    }

    /// The tree's expected cost of a ray that hits the root box, as [`Bvh::sah_cost`] with the
    /// quantized boxes: each node costs `TRAVERSAL_COST` times the probability of entering it,
    /// each leaf `INTERSECTION_COST` per primitive.
    pub fn sah_cost(&self) -> f64 {
        use super::bvh::{INTERSECTION_COST, TRAVERSAL_COST};
        if self.nodes.is_empty() {
            return 0.0;
        }
        let area = |(lo, hi): ([f32; 3], [f32; 3])| {
            let d = (Vec3::from_array(hi) - Vec3::from_array(lo)).as_dvec3();
            d.x * d.y + d.y * d.z + d.z * d.x
        };
        let root = area((self.bounds.0.to_array(), self.bounds.1.to_array()));
        let ratio = |a: f64| if root > 0.0 { a / root } else { 1.0 };
        let children: f64 = self
            .children()
            .map(|(n, i, c)| {
                let count = c & walk::COUNT_MASK;
                let cost = if count == 0 {
                    f64::from(TRAVERSAL_COST)
                } else {
                    f64::from(INTERSECTION_COST) * f64::from(count)
                };
                ratio(area(self.nodes[n].child_box(i))) * cost
            })
            .sum();
        f64::from(TRAVERSAL_COST) + children
    }
}
