//! The wide BVHs with compressed child boxes: the binary-SAH BVH ([`Bvh`]) collapsed so that
//! each node holds up to four ([`Bvh4`]) or eight ([`Bvh8`]) children, each child's box
//! quantized to 8 bits per bound relative to its parent's box, as in Ylitie, Karras & Laine,
//! "Efficient Incoherent Ray Traversal on GPUs Through Compressed Wide BVHs" (High-Performance
//! Graphics 2017). A 4-wide node is 64 bytes, four 16-byte words for four child boxes, where
//! the binary tree spends two words on each box; an 8-wide node is 96 bytes, six words for
//! eight.
//!
//! - `collapse`: the binary tree to the wide one (largest child opened first), within the walk's
//!   stack, and the conservative quantization.
//! - [`walk`]: the ordered traversal that yields candidate primitives to a query (the kernels'
//!   twins are glsl/common/bvh4_walk.glsl and bvh8_walk.glsl).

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

pub use walk::{Bvh4Candidates, Bvh8Candidates, WideCandidates};

/// The largest coordinate magnitude the walk takes, of boxes and of ray origins: its distances
/// stay finite within it (`crate::gpu::BVH4_MIN_DIRECTION`).
pub const MAX_COORDINATE: f32 = 1e18;

/// Children a node of any width holds at most.
pub const MAX_WIDTH: usize = 8;

/// Entries of the walk's stack, which the collapse keeps every tree within: on every path from
/// the root to a leaf, the children a walk pushes (all but one of each node's) add up to at most
/// this. Both widths' walks share it (and the kernels' stacks).
pub const STACK_SIZE: usize = BVH4_STACK_SIZE as usize;

/// A node layout of the wide BVH: how many children it holds, where their quantized bounds and
/// packed words live, and the sorting network its walk orders them by.
///
/// Child `i`'s box along axis `a` is `origin[a] + q · scale[a]` in real arithmetic for its
/// bound's byte `q`, with `scale[a] = 2^(exponent − 127)` for the exponent's byte `a` of
/// `exponents`: the f32 bit pattern `exponent << 23`. This quantized box contains the child's
/// box; the walk measures its distances to these real planes. A child is packed as a BVH stack
/// entry: `index << 3 | count`, a node of this tree (count 0) or a leaf of `count` references
/// from `index`; an unused slot is `u32::MAX`, its bytes 0.
pub trait WideNode: Pod + Default + PartialEq + Eq + std::fmt::Debug + Send + Sync {
    /// Children a node holds at most (at most [`MAX_WIDTH`]).
    const WIDTH: usize;
    /// The comparators of the walk's sort of the children by entry distance, in order: each
    /// pair `(a, b)` puts the smaller key first. It sorts any `WIDTH` keys.
    const NETWORK: &'static [(usize, usize)];

    /// The node of the given parts: the origin's f32 bits, the exponents' bytes, each child's
    /// quantized `[low, high]` bytes per axis, and the packed children (`children.len() ==
    /// WIDTH`, `bounds.len() <= WIDTH`, the slots past `bounds` left at 0).
    fn from_parts(
        origin: [u32; 3],
        exponents: u32,
        bounds: &[[[u32; 3]; 2]],
        children: &[u32],
    ) -> Self;

    /// The origin's f32 bits and the exponents' bytes (x in the low byte).
    fn header(&self) -> ([u32; 3], u32);

    /// Child `i`'s quantized low (`high == false`) or high bound along `axis`.
    fn bound(&self, high: bool, axis: usize, i: usize) -> u32;

    /// Child `i`, packed, or `u32::MAX` for an unused slot.
    fn child(&self, i: usize) -> u32;

    /// The box's origin.
    fn origin(&self) -> [f32; 3] {
        self.header().0.map(f32::from_bits)
    }

    /// The scale along each axis.
    fn scales(&self) -> [f32; 3] {
        let exponents = self.header().1;
        [0, 1, 2].map(|a| f32::from_bits(((exponents >> (8 * a)) & 255) << 23))
    }

    /// The node's leaf children, as `(first reference, count)`.
    fn leaves(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        (0..Self::WIDTH)
            .map(|i| self.child(i))
            .filter(|&c| c != walk::NONE && c & walk::COUNT_MASK != 0)
            .map(|c| (c >> walk::COUNT_BITS, c & walk::COUNT_MASK))
    }

    /// Child `i`'s quantized box, each plane rounded to f32 (which keeps it containing the
    /// child's box: the rounding is monotone and the child's bounds are f32).
    fn child_box(&self, i: usize) -> ([f32; 3], [f32; 3]) {
        let (origin, scales) = (self.origin(), self.scales());
        let bound = |high: bool, a: usize| origin[a] + self.bound(high, a, i) as f32 * scales[a];
        (
            [0, 1, 2].map(|a| bound(false, a)),
            [0, 1, 2].map(|a| bound(true, a)),
        )
    }
}

/// A 4-wide node: the box of its children (origin and power-of-two scales), their boxes
/// quantized within it, and the children (64 bytes, four 16-byte words; see [`WideNode`]).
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

impl WideNode for Bvh4Node {
    const WIDTH: usize = 4;
    const NETWORK: &'static [(usize, usize)] = &[(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)];

    fn from_parts(
        origin: [u32; 3],
        exponents: u32,
        bounds: &[[[u32; 3]; 2]],
        children: &[u32],
    ) -> Self {
        let mut node = Bvh4Node {
            origin,
            exponents,
            children: std::array::from_fn(|i| children[i]),
            ..Default::default()
        };
        pack(bounds, &mut node.lo, &mut node.hi, |a, _| a);
        node
    }

    fn header(&self) -> ([u32; 3], u32) {
        (self.origin, self.exponents)
    }

    fn bound(&self, high: bool, axis: usize, i: usize) -> u32 {
        unpack(if high { &self.hi } else { &self.lo }, axis, i)
    }

    fn child(&self, i: usize) -> u32 {
        self.children[i]
    }
}

/// An 8-wide node: as [`Bvh4Node`], with eight children (96 bytes, six 16-byte words). Each
/// axis's bounds take two words, children 0–3 in the first and 4–7 in the second, a byte each,
/// so that the words read `[header] [lo x, lo y] [lo z, hi x] [hi y, hi z] [children 0–3]
/// [children 4–7]`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct Bvh8Node {
    /// Low corner of the union of the children's boxes (f32 bits).
    pub origin: [u32; 3],
    /// Biased exponents of the three scales, one byte each (x in the low byte).
    pub exponents: u32,
    /// Quantized low bounds: `lo[2a + i / 4]` byte `i % 4` is child `i`'s along axis `a`.
    pub lo: [u32; 6],
    /// Quantized high bounds, as `lo`.
    pub hi: [u32; 6],
    /// The children, packed; `u32::MAX` for an unused slot.
    pub children: [u32; 8],
}

const _: () = assert!(size_of::<Bvh8Node>() == 96);
const _: () = assert!(offset_of!(Bvh8Node, lo) == 16);
const _: () = assert!(offset_of!(Bvh8Node, hi) == 40);
const _: () = assert!(offset_of!(Bvh8Node, children) == 64);

impl WideNode for Bvh8Node {
    const WIDTH: usize = 8;
    /// Batcher's odd–even merge sort of eight keys, 19 comparators (the fewest for eight).
    const NETWORK: &'static [(usize, usize)] = &[
        (0, 2),
        (1, 3),
        (4, 6),
        (5, 7),
        (0, 4),
        (1, 5),
        (2, 6),
        (3, 7),
        (0, 1),
        (2, 3),
        (4, 5),
        (6, 7),
        (2, 4),
        (3, 5),
        (1, 4),
        (3, 6),
        (1, 2),
        (3, 4),
        (5, 6),
    ];

    fn from_parts(
        origin: [u32; 3],
        exponents: u32,
        bounds: &[[[u32; 3]; 2]],
        children: &[u32],
    ) -> Self {
        let mut node = Bvh8Node {
            origin,
            exponents,
            children: std::array::from_fn(|i| children[i]),
            ..Default::default()
        };
        pack(bounds, &mut node.lo, &mut node.hi, |a, i| 2 * a + i / 4);
        node
    }

    fn header(&self) -> ([u32; 3], u32) {
        (self.origin, self.exponents)
    }

    fn bound(&self, high: bool, axis: usize, i: usize) -> u32 {
        unpack(if high { &self.hi } else { &self.lo }, 2 * axis + i / 4, i)
    }

    fn child(&self, i: usize) -> u32 {
        self.children[i]
    }
}

/// A wide BVH of nodes `N`: node 0 is the root (no nodes at all when no primitive has bounds),
/// its box `bounds`; the leaves index `references`, in the binary tree's order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WideBvh<N> {
    pub nodes: Vec<N>,
    pub references: Vec<u32>,
    /// The root's box, exact: the union of every primitive's bounds.
    pub bounds: (Vec3, Vec3),
}

/// Packs each child's quantized bounds a byte a child into the `lo` and `hi` words: child `i`'s
/// along axis `a` into word `word(a, i)`, byte `i % 4`.
fn pack(
    bounds: &[[[u32; 3]; 2]],
    lo: &mut [u32],
    hi: &mut [u32],
    word: impl Fn(usize, usize) -> usize,
) {
    for (i, [b_lo, b_hi]) in bounds.iter().enumerate() {
        for a in 0..3 {
            lo[word(a, i)] |= b_lo[a] << (8 * (i % 4));
            hi[word(a, i)] |= b_hi[a] << (8 * (i % 4));
        }
    }
}

/// Child `i`'s byte of bound word `word` of `words`.
fn unpack(words: &[u32], word: usize, i: usize) -> u32 {
    (words[word] >> (8 * (i % 4))) & 255
}

/// The 4-wide BVH.
pub type Bvh4 = WideBvh<Bvh4Node>;

/// The 8-wide BVH.
pub type Bvh8 = WideBvh<Bvh8Node>;

impl<N: WideNode> WideBvh<N> {
    /// Builds the binary binned-SAH BVH over `prims` ([`Bvh::build`]) and collapses it.
    pub fn build(prims: &impl Primitives) -> (Self, BvhStats) {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        Self::build_with(prims, Split::Sah, threads)
    }

    /// [`WideBvh::build`] from a binary tree split by `split` on at most `threads` threads. The
    /// result is the same, bit for bit, for every thread count. The stats are the wide tree's;
    /// the build time covers both steps.
    pub fn build_with(prims: &impl Primitives, split: Split, threads: usize) -> (Self, BvhStats) {
        let start = Instant::now();
        let (binary, skipped) = Bvh::build_tree(prims, split, threads);
        let primitives = prims.len();
        let wide = Self::collapse(binary);
        let bytes = wide.bytes();
        let stats = BvhStats {
            build_seconds: start.elapsed().as_secs_f64(),
            primitives,
            skipped,
            nodes: wide.nodes.len(),
            leaves: wide.leaves(),
            max_depth: wide.depth(),
            references: wide.references.len(),
            bytes,
            bytes_per_primitive: if primitives > 0 {
                bytes as f64 / primitives as f64
            } else {
                0.0
            },
            sah_cost: wide.sah_cost(prims.test_cost().max(0.0)),
        };
        log::debug!("bvh{} ({split:?}) built: {stats:?}", N::WIDTH);
        (wide, stats)
    }

    /// The wide tree of a binary one, its references taken over.
    pub fn collapse(binary: Bvh) -> Self {
        collapse::collapse(binary)
    }

    /// Bytes of the two arrays the GPU reads: `nodes` (64 or 96 each) and `references` (4
    /// each).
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
            (0..N::WIDTH)
                .filter(move |&i| node.child(i) != walk::NONE)
                .map(move |i| (n, i, node.child(i)))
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
                    (0..N::WIDTH)
                        .map(|i| node.child(i))
                        .filter(|&c| c != walk::NONE && c & walk::COUNT_MASK == 0)
                        .map(|c| ((c >> walk::COUNT_BITS) as usize, level + 1)),
                );
            }
        }
        deepest
    }

    /// The tree's expected cost of a ray that hits the root box, as [`Bvh::sah_cost`] with the
    /// quantized boxes: each node costs `TRAVERSAL_COST` times the probability of entering it,
    /// each leaf `INTERSECTION_COST · test_cost` per primitive.
    pub fn sah_cost(&self, test_cost: f32) -> f64 {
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
                    f64::from(INTERSECTION_COST) * f64::from(test_cost) * f64::from(count)
                };
                ratio(area(self.nodes[n].child_box(i))) * cost
            })
            .sum();
        f64::from(TRAVERSAL_COST) + children
    }
}
