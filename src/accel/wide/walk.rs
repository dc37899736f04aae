//! The CPU walk of a [`WideBvh`], the twin, operation for operation, of the kernels' walks
//! (glsl/common/bvh4_walk.glsl and bvh8_walk.glsl): at each node the children's quantized
//! boxes are tested in the segment's parameter space, each plane's distance one multiply and
//! add from the node's origin and scale, moved out by a bound on its rounding
//! ([`BVH4_PAD`](crate::gpu::BVH4_PAD)); the hits are sorted by entry distance with the node's
//! sorting network ([`WideNode::NETWORK`]: five exchanges for four children, nineteen for
//! eight), the nearest entered next and the others pushed farthest first with their entry
//! distances, so that pops come nearest first and a pop beyond the best hit so far is dropped
//! without a fetch. The stack has [`STACK_SIZE`] entries, which the collapse keeps every tree
//! within. The root's box is tested as the binary walk tests boxes
//! ([`SlabRay::entry`]).

use crate::accel::bvh::walk::{
    glsl_max, glsl_min, walk_segment, CandidateStream, SlabRay, WalkState,
};
pub(crate) use crate::accel::bvh::walk::{COUNT_BITS, NONE};
use crate::accel::bvh::{Query, Segment, WalkCost};
use crate::gpu::{BVH4_MIN_DIRECTION, BVH4_PAD};

use super::{Bvh4Node, Bvh8Node, WideBvh, WideNode, MAX_WIDTH, STACK_SIZE};

/// The count bits of a packed child.
pub(crate) const COUNT_MASK: u32 = (1 << COUNT_BITS) - 1;

/// The sort key of a child the ray misses, or of an unused slot: after every hit's, whose keys
/// are at most `f32::MAX`.
const MISSED: f32 = f32::INFINITY;

impl<N: WideNode> WideBvh<N> {
    /// [`crate::accel::Bvh::walk`] over this tree: the same contract, the same costs counted.
    pub fn walk(
        &self,
        segment: &Segment,
        query: Query,
        intersect: impl FnMut(u32, f32) -> Option<f32>,
    ) -> (Option<(u32, f32)>, WalkCost) {
        let bounds = (self.bounds.0.to_array(), self.bounds.1.to_array());
        walk_segment(segment, query, intersect, |o, d, tmin, tmax| {
            WideCandidates::begin(&self.nodes, &self.references, bounds, o, d, tmin, tmax)
        })
    }
}

/// `Bvh4Candidates` of glsl/common/bvh4_walk.glsl (which the 8-wide walk shares): a walk
/// through the tree `nodes` (whose leaves index `references`) yielding the primitives of the
/// leaves whose boxes the segment meets, leaf by leaf, nearer boxes first.
#[derive(Clone, Debug)]
pub struct WideCandidates<'a, N> {
    nodes: &'a [N],
    references: &'a [u32],
    o: [f32; 3],
    /// The reciprocal direction, `±1 / BVH4_MIN_DIRECTION` where `|d|` is below it.
    inv: [f32; 3],
    /// The axes along which `|d| <` [`BVH4_MIN_DIRECTION`].
    slow: [bool; 3],
    /// The axes along which `inv < 0`.
    negative: [bool; 3],
    tmin: f32,
    limit: f32,
    state: WalkState<STACK_SIZE>,
}

/// The walk of a 4-wide tree.
pub type Bvh4Candidates<'a> = WideCandidates<'a, Bvh4Node>;

/// The walk of an 8-wide tree.
pub type Bvh8Candidates<'a> = WideCandidates<'a, Bvh8Node>;

impl<'a, N: WideNode> WideCandidates<'a, N> {
    /// `bvh4_candidates_begin`: the walk over `[tmin, tmax]` of `o + t·d`, or `None` when the
    /// segment misses the root's box `bounds` (or the tree is empty).
    pub fn begin(
        nodes: &'a [N],
        references: &'a [u32],
        (lo, hi): ([f32; 3], [f32; 3]),
        o: [f32; 3],
        d: [f32; 3],
        tmin: f32,
        tmax: f32,
    ) -> Option<Self> {
        if nodes.is_empty() {
            return None;
        }
        // The root's box, exactly as the binary walk tests boxes.
        SlabRay::new(o, d).entry(lo, hi, tmin, tmax)?;
        // An axis slower than BVH4_MIN_DIRECTION enters slabs as if at that speed, its sign
        // kept (no later than the ray truly does), and leaves them at +∞ unless it is past them
        // (`child`).
        let slow = d.map(|c| c.abs() < BVH4_MIN_DIRECTION);
        let inv = [0, 1, 2].map(|a| {
            if slow[a] {
                (1.0 / BVH4_MIN_DIRECTION).copysign(d[a])
            } else {
                1.0 / d[a]
            }
        });
        Some(WideCandidates {
            nodes,
            references,
            o,
            inv,
            slow,
            negative: inv.map(|c| c < 0.0),
            tmin,
            limit: tmax,
            // Node 0, packed.
            state: WalkState::new(0),
        })
    }

    /// The planes of `node` in the segment's parameter space, as `bvh4_next_leaf` makes them:
    /// `(step, base_near, base_far)`, a plane of byte `q` being at `q · step + base`.
    fn planes(&self, node: &N) -> ([f32; 3], [f32; 3], [f32; 3]) {
        let (p, s) = (node.origin(), node.scales());
        let (mut step, mut near, mut far) = ([0.0; 3], [0.0; 3], [0.0; 3]);
        for a in 0..3 {
            let base = (p[a] - self.o[a]) * self.inv[a];
            step[a] = s[a] * self.inv[a];
            let pad = BVH4_PAD * (base.abs() + 255.0 * step[a].abs());
            (near[a], far[a]) = (base - pad, base + pad);
        }
        (step, near, far)
    }

    /// `bvh4_child`: the sort key of slot `i` of `node` — its conservative entry distance, at
    /// most `f32::MAX`, if the segment meets its box, else [`MISSED`] — and the child (`NONE`
    /// when missed).
    fn child(&self, node: &N, planes: &([f32; 3], [f32; 3], [f32; 3]), i: usize) -> (f32, u32) {
        let (step, base_near, base_far) = planes;
        let (mut near3, mut far3) = ([0.0f32; 3], [0.0f32; 3]);
        for a in 0..3 {
            // The near plane is the high bound along a negative axis.
            let near = node.bound(self.negative[a], a, i) as f32;
            let far = node.bound(!self.negative[a], a, i) as f32;
            near3[a] = near * step[a] + base_near[a];
            far3[a] = far * step[a] + base_far[a];
            // Along a slow axis a slab is left at +∞ unless the ray is past it.
            let far_open = if self.slow[a] { 0.0 } else { f32::INFINITY };
            if far3[a] >= far_open {
                far3[a] = f32::INFINITY;
            }
        }
        let entry = glsl_max(glsl_max(near3[0], glsl_max(near3[1], near3[2])), self.tmin);
        let exit = glsl_min(glsl_min(far3[0], glsl_min(far3[1], far3[2])), self.limit);
        let child = node.child(i);
        if child != NONE && entry <= exit {
            (glsl_min(entry, f32::MAX), child)
        } else {
            (MISSED, NONE)
        }
    }

    /// `bvh4_next_leaf` (`bvh8_next_leaf`): walks on to the next leaf whose box the segment meets and makes its
    /// references current, counting every node entered (leaves included) into `nodes`; false
    /// at the end.
    fn next_leaf(&mut self, nodes: &mut u32) -> bool {
        while let Some(node) = self.state.take(self.limit) {
            *nodes += 1;
            let index = node >> COUNT_BITS;
            let count = node & COUNT_MASK;
            if count > 0 {
                self.state.enter_leaf(index, count);
                return true;
            }
            let Some(wide) = self.nodes.get(index as usize) else {
                continue;
            };
            let planes = self.planes(wide);
            let mut kids = [(MISSED, NONE); MAX_WIDTH];
            for (i, kid) in kids.iter_mut().enumerate().take(N::WIDTH) {
                *kid = self.child(wide, &planes, i);
            }
            for &(a, b) in N::NETWORK {
                if kids[b].0 < kids[a].0 {
                    kids.swap(a, b);
                }
            }
            // Farthest first, each child written as the kernels write it (`bvh4_push`).
            for &kid in kids[1..N::WIDTH].iter().rev() {
                self.state.push(kid);
            }
            self.state.node = kids[0].1;
        }
        false
    }
}

impl<N: WideNode> CandidateStream for WideCandidates<'_, N> {
    /// `bvh4_candidates_next`: the next candidate primitive, walking on through the leaves as
    /// they run out; a reference past the end of `references` ends the walk.
    fn next(&mut self, nodes: &mut u32) -> Option<u32> {
        while !self.state.in_leaf() {
            if !self.next_leaf(nodes) {
                return None;
            }
        }
        self.state.reference(self.references)
    }

    fn limit(&self) -> f32 {
        self.limit
    }

    /// `bvh4_candidates_limit`.
    fn set_limit(&mut self, t: f32) {
        self.limit = glsl_min(self.limit, t);
    }
}
