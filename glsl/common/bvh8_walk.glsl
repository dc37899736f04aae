// The walk of one 8-wide BVH with compressed child boxes (src/accel/wide; Ylitie, Karras &
// Laine 2017): the 4-wide walk (bvh4_walk.glsl) at width 8. It shares that walk's state, stack,
// start, limit and child test; a node is six words, its eight children's boxes are tested as
// the 4-wide walk tests four, sorted by entry distance with Batcher's nineteen-exchange network,
// the nearest entered next and the others pushed farthest first. src/accel/wide/walk.rs is its
// CPU twin, operation for operation.
#ifndef LUCH_BVH8_WALK_GLSL
#define LUCH_BVH8_WALK_GLSL

#include "bvh4_walk.glsl"

// Node words (Bvh8Node): node i of a tree is words 6i to 6i + 5 from the tree's first word:
// origin.xyz and the exponents; the quantized bounds, two words an axis (children 0–3, then
// 4–7, a byte a child) in the order lo x, lo y | lo z, hi x | hi y, hi z; the children 0–3;
// the children 4–7.

// Walks on to the next leaf whose box the ray meets and makes its references current; false
// at the walk's end.
bool bvh8_next_leaf(inout Bvh4Candidates c) {
    uint node;
    if (!bvh4_pop_live(c, node)) {
        return false;
    }
    COUNT_CELL();
    // The leaf test at the end of each pass, as in bvh4_next_leaf.
    if (!bvh4_enter_leaf(c, node)) {
        do {
            uint word = c.nodes + 6u * (node >> BVH_COUNT_BITS);
            uvec4 header = accel_node(word);
            uvec4 w1 = accel_node(word + 1u);
            uvec4 w2 = accel_node(word + 2u);
            uvec4 w3 = accel_node(word + 3u);
            uvec4 kids_a = accel_node(word + 4u);
            uvec4 kids_b = accel_node(word + 5u);
            vec3 step, base_near, base_far, far_open;
            bvh4_planes(c, header, step, base_near, base_far, far_open);
            // Children 0–3 (a) and 4–7 (b).
            uvec3 near_a, far_a, near_b, far_b;
            bvh4_near_far(c, uvec3(w1.x, w1.z, w2.x), uvec3(w2.z, w3.x, w3.z), near_a, far_a);
            bvh4_near_far(c, uvec3(w1.y, w1.w, w2.y), uvec3(w2.w, w3.y, w3.w), near_b, far_b);
            float k0 = bvh4_child(c, step, base_near, base_far, far_open, near_a, far_a, 0u, kids_a.x);
            float k1 = bvh4_child(c, step, base_near, base_far, far_open, near_a, far_a, 8u, kids_a.y);
            float k2 = bvh4_child(c, step, base_near, base_far, far_open, near_a, far_a, 16u, kids_a.z);
            float k3 = bvh4_child(c, step, base_near, base_far, far_open, near_a, far_a, 24u, kids_a.w);
            float k4 = bvh4_child(c, step, base_near, base_far, far_open, near_b, far_b, 0u, kids_b.x);
            float k5 = bvh4_child(c, step, base_near, base_far, far_open, near_b, far_b, 8u, kids_b.y);
            float k6 = bvh4_child(c, step, base_near, base_far, far_open, near_b, far_b, 16u, kids_b.z);
            float k7 = bvh4_child(c, step, base_near, base_far, far_open, near_b, far_b, 24u, kids_b.w);
            uint c0 = k0 < BVH4_MISSED ? kids_a.x : BVH_NONE;
            uint c1 = k1 < BVH4_MISSED ? kids_a.y : BVH_NONE;
            uint c2 = k2 < BVH4_MISSED ? kids_a.z : BVH_NONE;
            uint c3 = k3 < BVH4_MISSED ? kids_a.w : BVH_NONE;
            uint c4 = k4 < BVH4_MISSED ? kids_b.x : BVH_NONE;
            uint c5 = k5 < BVH4_MISSED ? kids_b.y : BVH_NONE;
            uint c6 = k6 < BVH4_MISSED ? kids_b.z : BVH_NONE;
            uint c7 = k7 < BVH4_MISSED ? kids_b.w : BVH_NONE;
            // Batcher's odd–even merge sort (Bvh8Node::NETWORK).
            bvh4_order(k0, c0, k2, c2);
            bvh4_order(k1, c1, k3, c3);
            bvh4_order(k4, c4, k6, c6);
            bvh4_order(k5, c5, k7, c7);
            bvh4_order(k0, c0, k4, c4);
            bvh4_order(k1, c1, k5, c5);
            bvh4_order(k2, c2, k6, c6);
            bvh4_order(k3, c3, k7, c7);
            bvh4_order(k0, c0, k1, c1);
            bvh4_order(k2, c2, k3, c3);
            bvh4_order(k4, c4, k5, c5);
            bvh4_order(k6, c6, k7, c7);
            bvh4_order(k2, c2, k4, c4);
            bvh4_order(k3, c3, k5, c5);
            bvh4_order(k1, c1, k4, c4);
            bvh4_order(k3, c3, k6, c6);
            bvh4_order(k1, c1, k2, c2);
            bvh4_order(k3, c3, k4, c4);
            bvh4_order(k5, c5, k6, c6);
            bvh4_push(c, k7, c7);
            bvh4_push(c, k6, c6);
            bvh4_push(c, k5, c5);
            bvh4_push(c, k4, c4);
            bvh4_push(c, k3, c3);
            bvh4_push(c, k2, c2);
            bvh4_push(c, k1, c1);
            c.node = c0;
            if (!bvh4_pop_live(c, node)) {
                return false;
            }
            COUNT_CELL();
        } while (!bvh4_enter_leaf(c, node));
    }
    return true;
}

// The position in the reference array of the next candidate, walking on through the leaves as
// they run out; false at the walk's end.
bool bvh8_candidates_next(inout Bvh4Candidates c, out uint reference) {
    reference = 0u;
    // A leaf that bvh8_next_leaf makes current has references: no loop.
    if (c.next == c.end && !bvh8_next_leaf(c)) {
        return false;
    }
    reference = c.next++;
    return true;
}

#endif
