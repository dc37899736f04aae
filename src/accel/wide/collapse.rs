//! The collapse of a binary BVH into a wide one, top down: a wide node starts from a binary
//! node's two children and opens its interior child of largest surface area, in its place,
//! until it holds [`WideNode::WIDTH`] children or only leaves (the rule of the wide-BVH
//! literature, which keeps the children a ray is likeliest to enter apart). Then each child's
//! box is quantized, conservatively, within the node's.
//!
//! The stack bound: a walk pushes at most all but one of a node's children, so the pushes along
//! a path add up to the sum of `children − 1` of its nodes. A node is opened only while that sum
//! from the root, plus the height of the binary subtrees below its children (what they would
//! push as binary nodes), stays within [`STACK_SIZE`]; so every path stays within it. Binary
//! trees are at most `bvh::MAX_DEPTH` = 32 levels deep and the stack is 48, so two children
//! always fit.

use std::cmp::Ordering;

use super::walk::{COUNT_BITS, NONE};
use super::{WideBvh, WideNode, MAX_WIDTH, STACK_SIZE};
use crate::accel::bvh::half_area;
use crate::accel::{Bvh, BvhNode};

/// The wide tree of `binary`, nodes in depth-first order from the root.
pub(super) fn collapse<N: WideNode>(binary: Bvh) -> WideBvh<N> {
    let Bvh { nodes, references } = binary;
    let Some(root) = nodes.first() else {
        return WideBvh {
            nodes: Vec::new(),
            references,
            bounds: Default::default(),
        };
    };
    let bounds = root.bounds();
    let heights = heights(&nodes);
    let mut wide = vec![N::default()];
    // (binary node, pushes on the path above it, its wide node)
    let mut pending = vec![(0usize, 0usize, 0usize)];
    while let Some((binary_node, pushes, index)) = pending.pop() {
        let kids = open(&nodes, &heights, binary_node, pushes, N::WIDTH);
        let mut children = [NONE; MAX_WIDTH];
        let below = pushes + kids.len() - 1;
        for (slot, &kid) in kids.iter().enumerate() {
            let node = &nodes[kid];
            children[slot] = if node.is_leaf() {
                (node.left_or_first << COUNT_BITS) | node.count
            } else {
                // A tree of 2^29 nodes or more, whose indices would wrap here, is refused where
                // trees are placed (`SceneGeometry::tree_limit_error`).
                let wide_index = wide.len();
                wide.push(N::default());
                pending.push((kid, below, wide_index));
                (wide_index as u32) << COUNT_BITS
            };
        }
        // Children first in, first walked: the pending stack takes them in reverse.
        let start = pending.len() - kids.iter().filter(|&&k| !nodes[k].is_leaf()).count();
        pending[start..].reverse();
        let boxes: Vec<_> = kids.iter().map(|&k| (nodes[k].lo, nodes[k].hi)).collect();
        wide[index] = quantize(&nodes[binary_node], &boxes, &children[..N::WIDTH]);
    }
    WideBvh {
        nodes: wide,
        references,
        bounds,
    }
}

/// Levels below each binary node: 0 for a leaf. Children follow their parents in the flat
/// layout, so one pass from the end sees every child before its parent.
fn heights(nodes: &[BvhNode]) -> Vec<usize> {
    let mut heights = vec![0; nodes.len()];
    for i in (0..nodes.len()).rev() {
        if !nodes[i].is_leaf() {
            let left = nodes[i].left_or_first as usize;
            heights[i] = 1 + heights[left].max(heights[left + 1]);
        }
    }
    heights
}

/// The children of the wide node made from binary node `index`, `pushes` being the pushes on
/// the path above it: a leaf is its own one child; an interior node's two children, then the
/// interior child of largest area opened in its place (the first of equals) while there is
/// room in the node (`width` children) and on the stack.
fn open(
    nodes: &[BvhNode],
    heights: &[usize],
    index: usize,
    pushes: usize,
    width: usize,
) -> Vec<usize> {
    let node = &nodes[index];
    if node.is_leaf() {
        return vec![index];
    }
    let left = node.left_or_first as usize;
    let mut kids = vec![left, left + 1];
    while kids.len() < width {
        let Some(pos) = kids
            .iter()
            .enumerate()
            .filter(|&(_, &k)| !nodes[k].is_leaf())
            .fold(None, |best: Option<(usize, f64)>, (pos, &k)| {
                let area = half_area(nodes[k].lo, nodes[k].hi);
                match best {
                    Some((_, a)) if a >= area => best,
                    _ => Some((pos, area)),
                }
            })
            .map(|(pos, _)| pos)
        else {
            break;
        };
        let opened = nodes[kids[pos]].left_or_first as usize;
        let mut wider = kids.clone();
        wider.splice(pos..=pos, [opened, opened + 1]);
        let tallest = wider.iter().map(|&k| heights[k]).max().unwrap_or(0);
        if pushes + wider.len() - 1 + tallest > STACK_SIZE {
            break;
        }
        kids = wider;
    }
    kids
}

/// The node of `children` (packed) with binary boxes `boxes` inside `parent`'s box: each bound
/// quantized outwards, so that the real box `origin + q · scale` contains the child's. (At
/// `q = 0` the plane is the origin, at most any low bound; at 255 it is at least the node's
/// high corner, which the exponent's choice guarantees.)
fn quantize<N: WideNode>(parent: &BvhNode, boxes: &[([f32; 3], [f32; 3])], children: &[u32]) -> N {
    let (origin, top) = (parent.lo, parent.hi);
    let exponents = [0, 1, 2].map(|a| exponent(origin[a], top[a]));
    let scales = exponents.map(|e| f32::from_bits(e << 23));
    // The plane of byte q along axis a, `origin + q · scale` in real arithmetic (the walk's
    // distances are to the real plane), against a bound.
    let plane = |a: usize, q: u32, bound: f32| real_sum_cmp(origin[a], q as f32 * scales[a], bound);
    let mut bounds = [[[0u32; 3]; 2]; MAX_WIDTH];
    for (i, (lo, hi)) in boxes.iter().enumerate() {
        for a in 0..3 {
            let steps =
                |bound: f32| (f64::from(bound) - f64::from(origin[a])) / f64::from(scales[a]);
            let mut q_lo = steps(lo[a]).floor().clamp(0.0, 255.0) as u32;
            while q_lo > 0 && plane(a, q_lo, lo[a]) == Ordering::Greater {
                q_lo -= 1;
            }
            let mut q_hi = steps(hi[a]).ceil().clamp(0.0, 255.0) as u32;
            while q_hi < 255 && plane(a, q_hi, hi[a]) == Ordering::Less {
                q_hi += 1;
            }
            bounds[i][0][a] = q_lo;
            bounds[i][1][a] = q_hi;
        }
    }
    N::from_parts(
        origin.map(f32::to_bits),
        exponents[0] | exponents[1] << 8 | exponents[2] << 16,
        &bounds[..boxes.len()],
        children,
    )
}

/// The smallest biased f32 exponent `e` in `1..=254` whose scale `2^(e − 127)` spans
/// `[origin, top]` in 255 steps, exactly: `origin + 255 · scale >= top` in real arithmetic (1
/// for an empty extent). 254 spans every finite box.
fn exponent(origin: f32, top: f32) -> u32 {
    let spans = |e: u32| {
        let scale = f32::from_bits(e << 23);
        real_sum_cmp(origin, 255.0 * scale, top) != Ordering::Less
    };
    let extent = f64::from(top) - f64::from(origin);
    let guess = if extent > 0.0 {
        ((extent / 255.0).log2().ceil() as i64 + 127).clamp(1, 254) as u32
    } else {
        1
    };
    let mut e = guess;
    while e < 254 && !spans(e) {
        e += 1;
    }
    while e > 1 && spans(e - 1) {
        e -= 1;
    }
    e
}

/// `a + b` in real arithmetic against `bound`, for f32 operands: exact, by the error term of
/// Knuth's two-sum in f64.
pub(super) fn real_sum_cmp(a: f32, b: f32, bound: f32) -> Ordering {
    let (a, b) = (f64::from(a), f64::from(b));
    let sum = a + b;
    let b_part = sum - a;
    let error = (a - (sum - b_part)) + (b - b_part);
    // The real sum is `sum + error`, |error| at most half an ulp of `sum`, and `bound` is a
    // double: unless `sum == bound`, the rounded sum orders as the real one.
    match sum.partial_cmp(&f64::from(bound)) {
        Some(Ordering::Equal) | None => error.partial_cmp(&0.0).unwrap_or(Ordering::Equal),
        Some(order) => order,
    }
}
