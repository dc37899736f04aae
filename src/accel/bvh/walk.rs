//! The CPU walk of a [`Bvh`]: an ordered, stack-based traversal that yields candidate
//! primitives to the caller's intersector, so that closest hit and any hit are one walk. It is
//! written as the GPU walk will be: a fixed stack of [`MAX_DEPTH`] entries, both children's
//! boxes tested at their parent, the nearer entered first and the farther pushed with its entry
//! distance, so that a pop beyond the best hit so far is dropped without a fetch.
//!
//! The slab test (Kay & Kajiya, "Ray tracing complex scenes", SIGGRAPH 1986) is made
//! conservative as in Ize, "Robust BVH Ray Traversal" (JCGT 2(2), 2013): each slab distance is
//! `(bound − o) · (1/d)`, three roundings, so the entry distance is shrunk and the exit distance
//! grown by `2γ₃` of their magnitudes; a primitive that touches a box, or misses it by less than
//! that rounding, is never culled. A zero direction component gives `1/d = ±∞`: a box whose slab
//! holds the origin spans all `t`, one beyond it none, and an origin exactly on the slab's plane
//! (`0 · ∞ = NaN`) counts as inside, since `f32::max` and `f32::min` drop a NaN operand. A ray
//! with a NaN anywhere in it misses, as in the grid walk.

use glam::Vec3;

use super::{Bvh, BvhNode, MAX_DEPTH};

/// `γ₃ = 3u / (1 − 3u)` with `u = 2^-24`, the f32 unit roundoff (Higham; Ize 2013), doubled.
const SLAB_SLACK: f32 = 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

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
    /// On a tree deeper than [`MAX_DEPTH`], which the builder never makes, the walk ends when
    /// its stack is full rather than grow it, as the GPU's must.
    pub fn walk(
        &self,
        segment: &Segment,
        query: Query,
        mut intersect: impl FnMut(u32, f32) -> Option<f32>,
    ) -> (Option<(u32, f32)>, WalkCost) {
        let mut cost = WalkCost::default();
        let Segment {
            origin,
            dir,
            tmin,
            tmax,
        } = *segment;
        if origin.is_nan() || dir.is_nan() || tmin.is_nan() || tmax.is_nan() {
            return (None, cost);
        }
        let slab = Slab::new(origin, dir, tmin);
        let Some(root) = self.nodes.first() else {
            return (None, cost);
        };
        if slab.entry(root, tmax).is_none() {
            return (None, cost);
        }

        let mut best: Option<(u32, f32)> = None;
        let mut stack = [(0u32, 0.0f32); MAX_DEPTH];
        let mut pushed = 0;
        let mut current = Some(0u32);
        loop {
            let limit = best.map_or(tmax, |b| b.1);
            let index = match current.take() {
                Some(index) => index,
                None => {
                    if pushed == 0 {
                        return (best, cost);
                    }
                    pushed -= 1;
                    let (index, entry) = stack[pushed];
                    // The entry distance is already shrunk by the slack.
                    if entry > limit {
                        continue;
                    }
                    index
                }
            };
            let Some(node) = self.nodes.get(index as usize) else {
                return (best, cost);
            };
            cost.nodes += 1;
            if node.is_leaf() {
                let first = node.left_or_first as usize;
                let refs = self
                    .references
                    .get(first..first + node.count as usize)
                    .unwrap_or(&[]);
                for &primitive in refs {
                    cost.tests += 1;
                    let limit = best.map_or(tmax, |b| b.1);
                    if let Some(t) = intersect(primitive, limit) {
                        best = Some((primitive, t));
                        if query == Query::Any {
                            return (best, cost);
                        }
                    }
                }
                continue;
            }
            let left = node.left_or_first;
            let entry = |child: u32| {
                self.nodes
                    .get(child as usize)
                    .and_then(|n| slab.entry(n, limit))
                    .map(|t| (child, t))
            };
            match (entry(left), entry(left + 1)) {
                (Some(a), Some(b)) => {
                    let (near, far) = if b.1 < a.1 { (b, a) } else { (a, b) };
                    if pushed == MAX_DEPTH {
                        return (best, cost);
                    }
                    stack[pushed] = far;
                    pushed += 1;
                    current = Some(near.0);
                }
                (Some((child, _)), None) | (None, Some((child, _))) => current = Some(child),
                (None, None) => {}
            }
        }
    }
}

/// A ray's reciprocal direction, ready for slab tests.
struct Slab {
    origin: Vec3,
    inv_dir: Vec3,
    /// Per axis, whether the direction's sign bit is set (so −0 counts as negative).
    negative: [bool; 3],
    tmin: f32,
}

impl Slab {
    fn new(origin: Vec3, dir: Vec3, tmin: f32) -> Self {
        Slab {
            origin,
            inv_dir: dir.recip(),
            negative: [0, 1, 2].map(|a| dir[a].is_sign_negative()),
            tmin,
        }
    }

    /// The conservative entry distance into `node`'s box if the segment `[tmin, limit]` meets it.
    fn entry(&self, node: &BvhNode, limit: f32) -> Option<f32> {
        let (mut near, mut far) = (f32::NEG_INFINITY, f32::INFINITY);
        for a in 0..3 {
            let (first, last) = if self.negative[a] {
                (node.hi[a], node.lo[a])
            } else {
                (node.lo[a], node.hi[a])
            };
            near = near.max((first - self.origin[a]) * self.inv_dir[a]);
            far = far.min((last - self.origin[a]) * self.inv_dir[a]);
        }
        let near = near - SLAB_SLACK * near.abs();
        let far = far + SLAB_SLACK * far.abs();
        // `±∞ ∓ ∞` would be NaN; an infinite distance keeps its value.
        let near = if near.is_nan() { f32::INFINITY } else { near };
        let far = if far.is_nan() { f32::NEG_INFINITY } else { far };
        let entry = near.max(self.tmin);
        (entry <= far.min(limit)).then_some(entry)
    }
}
