//! The CPU walk of a [`Bvh`]: an ordered, stack-based traversal that yields the primitives of
//! the leaves a ray meets as a stream ([`BvhCandidates`]), the twin, operation for operation,
//! of the kernels' walk (glsl/common/bvh_walk.glsl). [`Bvh::walk`] runs closest and any hit
//! over it through one callback. The walk has a fixed stack of [`MAX_DEPTH`] entries; both
//! children's boxes are tested at their parent, the nearer entered next and the farther pushed
//! with its entry distance, so that a pop beyond the best hit so far is dropped without a
//! fetch.
//!
//! The slab test (Kay & Kajiya, "Ray tracing complex scenes", SIGGRAPH 1986) is made
//! conservative as in Ize, "Robust BVH Ray Traversal" (JCGT 2(2), 2013): each slab distance is
//! `(bound − o) · (1/d)`, three roundings, so the entry distance is scaled down and the exit
//! distance up by `2γ₃` ([`BVH_SLACK_LOW`], [`BVH_SLACK_HIGH`]); a primitive that touches a
//! box, or misses it by less than that rounding, is never culled. Along an axis whose direction
//! component is below [`BVH_MIN_DIRECTION`] in magnitude (a still axis) the ray counts as not
//! moving: it is inside that slab for every t when its origin is, and for none otherwise. So no
//! slab distance is `0 · ∞ = NaN` — GLSL's `min` and `max` of a NaN are undefined — and a ray
//! along a box's face is inside the box. A ray with a NaN anywhere in it is outside what is
//! defined (the GPU's answer for it is the driver's); the CPU walk returns no hit for it.

use glam::Vec3;

use crate::gpu::{BVH_MIN_DIRECTION, BVH_SLACK_HIGH, BVH_SLACK_LOW, T_INFINITY};

use super::{Bvh, BvhNode, MAX_DEPTH};

/// The ray segment a walk covers: `origin + t · dir` for `t` in `[tmin, tmax]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Where `t = 0` is.
    pub origin: Vec3,
    /// Need not be normalised; zero components are fine.
    pub dir: Vec3,
    /// Nearest distance of interest.
    pub tmin: f32,
    /// Farthest distance of interest (may be infinite).
    pub tmax: f32,
}

/// What the walk looks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Query {
    /// The nearest hit: the walk goes on until no box left is nearer than the best hit.
    Closest,
    /// Any hit (shadow rays): the walk ends at the first.
    Any,
}

/// What a walk cost, for the "nodes visited" and "primitives tested" views.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WalkCost {
    /// Nodes entered (the root included): each an interior node whose two children's boxes were
    /// tested, or a leaf whose primitives were.
    pub nodes: u32,
    /// Primitives handed to the intersector.
    pub tests: u32,
}

impl Bvh {
    /// Walks `segment` through the tree, nearer boxes first, calling `intersect(primitive,
    /// t_max)` on each primitive of each leaf whose box it meets, where `t_max` is the best hit
    /// so far (or `segment.tmax`). `intersect` returns the primitive's hit distance if it has one
    /// in `[segment.tmin, t_max]`, and that hit becomes the best; a later primitive at the same
    /// distance replaces an earlier one. Returns the best `(primitive, t)` (for
    /// [`Query::Any`], the first) and the walk's cost.
    ///
    /// On a tree deeper than [`MAX_DEPTH`], which the builder never makes, a push onto the full
    /// stack overwrites its top entry rather than grow it, as the GPU's must not write past it.
    pub fn walk(
        &self,
        segment: &Segment,
        query: Query,
        intersect: impl FnMut(u32, f32) -> Option<f32>,
    ) -> (Option<(u32, f32)>, WalkCost) {
        walk_segment(segment, query, intersect, |o, d, tmin, tmax| {
            BvhCandidates::begin(&self.nodes, &self.references, o, d, tmin, tmax)
        })
    }
}

/// Runs `query` over the walk that `begin` starts on the segment's origin, direction, tmin and
/// tmax; a segment with a NaN yields nothing at no cost, as does a walk that does not start.
pub(crate) fn walk_segment<S: CandidateStream>(
    segment: &Segment,
    query: Query,
    intersect: impl FnMut(u32, f32) -> Option<f32>,
    begin: impl FnOnce([f32; 3], [f32; 3], f32, f32) -> Option<S>,
) -> (Option<(u32, f32)>, WalkCost) {
    let Segment {
        origin,
        dir,
        tmin,
        tmax,
    } = *segment;
    if origin.is_nan() || dir.is_nan() || tmin.is_nan() || tmax.is_nan() {
        return (None, WalkCost::default());
    }
    match begin(origin.to_array(), dir.to_array(), tmin, tmax) {
        Some(mut walk) => run_query(&mut walk, query, intersect),
        None => (None, WalkCost::default()),
    }
}

/// A walk that yields candidate primitives one at a time and can be shortened to a hit found:
/// [`BvhCandidates`] and `crate::accel::wide::WideCandidates`.
pub trait CandidateStream {
    /// The next candidate, counting the nodes entered for it into `nodes`; `None` at the end.
    fn next(&mut self, nodes: &mut u32) -> Option<u32>;
    /// The walk's far end: `tmax`, then the best hit so far.
    fn limit(&self) -> f32;
    /// Ends the walk at `t`.
    fn set_limit(&mut self, t: f32);
}

/// Runs `query` over a candidate stream, as the kernels' queries do over a BVH's: each
/// candidate goes to `intersect(primitive, limit)`, and a hit it returns becomes the best (a
/// later one at the same distance replaces an earlier) and shortens the walk, or ends it for
/// [`Query::Any`].
pub(crate) fn run_query(
    walk: &mut impl CandidateStream,
    query: Query,
    mut intersect: impl FnMut(u32, f32) -> Option<f32>,
) -> (Option<(u32, f32)>, WalkCost) {
    let mut cost = WalkCost::default();
    let mut best: Option<(u32, f32)> = None;
    while let Some(primitive) = walk.next(&mut cost.nodes) {
        cost.tests += 1;
        if let Some(t) = intersect(primitive, walk.limit()) {
            best = Some((primitive, t));
            if query == Query::Any {
                break;
            }
            walk.set_limit(t);
        }
    }
    (best, cost)
}

/// The ray of a BVH walk, ready for slab tests: origin, reciprocal direction (1 on still axes)
/// and still axes (`|d| <` [`BVH_MIN_DIRECTION`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct SlabRay {
    pub o: [f32; 3],
    pub inv: [f32; 3],
    pub still: [bool; 3],
}

impl SlabRay {
    pub fn new(o: [f32; 3], d: [f32; 3]) -> SlabRay {
        let still = d.map(|c| c.abs() < BVH_MIN_DIRECTION);
        SlabRay {
            o,
            inv: [0, 1, 2].map(|a| 1.0 / if still[a] { 1.0 } else { d[a] }),
            still,
        }
    }

    /// `bvh_slab`: the conservative entry distance into the box `[lo, hi]` if `[tmin, limit]`
    /// meets it.
    pub fn entry(&self, lo: [f32; 3], hi: [f32; 3], tmin: f32, limit: f32) -> Option<f32> {
        // Along a still axis the ray is inside the slab for every t, or for none.
        if (0..3).any(|a| self.still[a] && (self.o[a] < lo[a] || self.o[a] > hi[a])) {
            return None;
        }
        let (mut near3, mut far3) = ([0.0f32; 3], [0.0f32; 3]);
        for a in 0..3 {
            let t0 = (lo[a] - self.o[a]) * self.inv[a];
            let t1 = (hi[a] - self.o[a]) * self.inv[a];
            (near3[a], far3[a]) = if self.still[a] {
                (-T_INFINITY, T_INFINITY)
            } else {
                (glsl_min(t0, t1), glsl_max(t0, t1))
            };
        }
        let mut near = glsl_max(near3[0], glsl_max(near3[1], near3[2]));
        let mut far = glsl_min(far3[0], glsl_min(far3[1], far3[2]));
        near *= if near > 0.0 {
            BVH_SLACK_LOW
        } else {
            BVH_SLACK_HIGH
        };
        far *= if far > 0.0 {
            BVH_SLACK_HIGH
        } else {
            BVH_SLACK_LOW
        };
        let entry = glsl_max(near, tmin);
        (entry <= glsl_min(far, limit)).then_some(entry)
    }
}

/// No node to enter next (`BVH_NONE`).
pub(crate) const NONE: u32 = u32::MAX;
/// Bits of a packed node that hold its leaf's primitive count (`BVH_COUNT_BITS`): a node on the
/// stack is `left_or_first << COUNT_BITS | count`.
pub(crate) const COUNT_BITS: u32 = 3;
const _: () = assert!(super::MAX_LEAF_PRIMITIVES < 1 << COUNT_BITS);

/// Most nodes or references a tree may have for its nodes to pack into one stack word.
pub const MAX_PACKED_INDEX: usize = 1 << (32 - COUNT_BITS);

/// `BvhCandidates` of glsl/common/bvh_walk.glsl: a walk through the tree `nodes` (whose leaves
/// index `references`) yielding the primitives of the leaves whose boxes the segment meets,
/// leaf by leaf, nearer boxes first. [`BvhCandidates::set_limit`] shortens the walk to a best
/// hit found.
#[derive(Clone, Debug)]
pub struct BvhCandidates<'a> {
    nodes: &'a [BvhNode],
    references: &'a [u32],
    ray: SlabRay,
    tmin: f32,
    limit: f32,
    state: WalkState<MAX_DEPTH>,
}

impl<'a> BvhCandidates<'a> {
    /// `bvh_candidates_begin`: the walk over `[tmin, tmax]` of `o + t·d`, or `None` when the
    /// segment misses the root's box (or the tree is empty).
    pub fn begin(
        nodes: &'a [BvhNode],
        references: &'a [u32],
        o: [f32; 3],
        d: [f32; 3],
        tmin: f32,
        tmax: f32,
    ) -> Option<Self> {
        let mut walk = BvhCandidates {
            nodes,
            references,
            ray: SlabRay::new(o, d),
            tmin,
            limit: tmax,
            state: WalkState::new(NONE),
        };
        let (_, root) = walk.boxed(0)?;
        walk.state.node = root;
        Some(walk)
    }

    /// `bvh_box`: the conservative entry distance into node `index`'s box if `[tmin, limit]`
    /// meets it, and the node packed for the stack. A node past the end is missed.
    fn boxed(&self, index: u32) -> Option<(f32, u32)> {
        let node = self.nodes.get(index as usize)?;
        let packed = (node.left_or_first << COUNT_BITS) | node.count;
        let entry = self.ray.entry(node.lo, node.hi, self.tmin, self.limit)?;
        Some((entry, packed))
    }

    /// `bvh_next_leaf`: walks on to the next leaf whose box the segment meets and makes its
    /// references current, counting every node entered into `nodes`; false at the end.
    fn next_leaf(&mut self, nodes: &mut u32) -> bool {
        while let Some(node) = self.state.take(self.limit) {
            *nodes += 1;
            let first = node >> COUNT_BITS;
            let count = node & ((1 << COUNT_BITS) - 1);
            if count > 0 {
                self.state.enter_leaf(first, count);
                return true;
            }
            match (self.boxed(first), self.boxed(first + 1)) {
                (Some((ta, a)), Some((tb, b))) => {
                    let swap = tb < ta;
                    // The builder keeps every tree within the stack; the kernels clamp it.
                    self.state.push(if swap { (ta, a) } else { (tb, b) });
                    self.state.node = if swap { b } else { a };
                }
                (Some((_, a)), None) => self.state.node = a,
                (None, Some((_, b))) => self.state.node = b,
                (None, None) => {}
            }
        }
        false
    }
}

impl CandidateStream for BvhCandidates<'_> {
    /// `bvh_candidates_next`: the next candidate primitive, walking on through the leaves as
    /// they run out, counting the nodes entered into `nodes`; `None` at the walk's end. A
    /// reference past the end of `references` ends the walk.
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

    /// `bvh_candidates_limit`: ends the walk at `t` (boxes beyond it are not entered).
    fn set_limit(&mut self, t: f32) {
        self.limit = glsl_min(self.limit, t);
    }
}

/// What both BVH walks keep besides their ray (`node`, `depth`, the module-scope stack and
/// `next`/`end` of their GLSL structs): the node to enter next, the nodes pushed with their
/// entry distances, at most `N`, and the current leaf's references.
#[derive(Clone, Debug)]
pub(crate) struct WalkState<const N: usize> {
    /// The node to enter next (packed), or `NONE`.
    pub node: u32,
    depth: usize,
    stack: [u32; N],
    stack_entry: [f32; N],
    next: usize,
    end: usize,
}

impl<const N: usize> WalkState<N> {
    pub fn new(node: u32) -> Self {
        WalkState {
            node,
            depth: 0,
            stack: [0; N],
            stack_entry: [0.0; N],
            next: 0,
            end: 0,
        }
    }

    /// The node to enter next: the one set, else the top of the stack, dropping those whose
    /// entry distance (already moved out by the walk's slack or pad) is beyond `limit`; `None`
    /// when the stack is empty.
    pub fn take(&mut self, limit: f32) -> Option<u32> {
        if self.node != NONE {
            return Some(std::mem::replace(&mut self.node, NONE));
        }
        while self.depth > 0 {
            self.depth -= 1;
            if self.stack_entry[self.depth] > limit {
                continue;
            }
            return Some(self.stack[self.depth]);
        }
        None
    }

    /// Pushes `child` with its entry distance unless it is `NONE`, over the top entry when the
    /// stack is full, as the kernels do (`bvh_next_leaf`, `bvh4_push`). The builders keep every
    /// walk within the stack, so the clamp never acts on their trees.
    pub fn push(&mut self, (entry, child): (f32, u32)) {
        if child == NONE {
            return;
        }
        let slot = self.depth.min(N - 1);
        self.stack[slot] = child;
        self.stack_entry[slot] = entry;
        self.depth = (self.depth + 1).min(N);
    }

    /// Makes the leaf of `count` references from `first` current.
    pub fn enter_leaf(&mut self, first: u32, count: u32) {
        self.next = first as usize;
        self.end = self.next + count as usize;
    }

    /// Whether the current leaf has references left.
    pub fn in_leaf(&self) -> bool {
        self.next != self.end
    }

    /// The current leaf's next reference, from `references`; one past its end ends the walk.
    pub fn reference(&mut self, references: &[u32]) -> Option<u32> {
        let Some(&primitive) = references.get(self.next) else {
            self.next = self.end;
            return None;
        };
        self.next += 1;
        Some(primitive)
    }
}

/// GLSL's `min` on non-NaN operands as lavapipe evaluates it: `b < a ? b : a`.
pub(crate) fn glsl_min(a: f32, b: f32) -> f32 {
    if b < a {
        b
    } else {
        a
    }
}

/// GLSL's `max` on non-NaN operands: `a < b ? b : a`.
pub(crate) fn glsl_max(a: f32, b: f32) -> f32 {
    if a < b {
        b
    } else {
        a
    }
}
