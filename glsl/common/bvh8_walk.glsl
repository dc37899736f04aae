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
    for (;;) {
        uint node;
        if (c.node != BVH_NONE) {
            node = c.node;
            c.node = BVH_NONE;
        } else {
            if (c.depth == 0u) {
                return false;
            }
            --c.depth;
            // The entry distance is already moved out by the pad.
            if (bvh4_stack_entry[c.base + c.depth] > c.limit) {
                continue;
            }
            node = bvh4_stack[c.base + c.depth];
        }
        COUNT_CELL();
        uint index = node >> BVH_COUNT_BITS;
        uint count = node & ((1u << BVH_COUNT_BITS) - 1u);
        if (count > 0u) {
            c.next = c.references + index;
            c.end = c.next + count;
            return true;
        }
        uint word = c.nodes + 6u * index;
        uvec4 header = accel_node(word);
        uvec4 w1 = accel_node(word + 1u);
        uvec4 w2 = accel_node(word + 2u);
        uvec4 w3 = accel_node(word + 3u);
        uvec4 kids_a = accel_node(word + 4u);
        uvec4 kids_b = accel_node(word + 5u);
        uvec3 lo_a = uvec3(w1.x, w1.z, w2.x);
        uvec3 lo_b = uvec3(w1.y, w1.w, w2.y);
        uvec3 hi_a = uvec3(w2.z, w3.x, w3.z);
        uvec3 hi_b = uvec3(w2.w, w3.y, w3.w);
        vec3 p = uintBitsToFloat(header.xyz);
        vec3 s = uintBitsToFloat(((uvec3(header.w) >> uvec3(0u, 8u, 16u)) & 255u) << 23u);
        // The planes as the 4-wide walk makes them (bvh4_next_leaf).
        vec3 base = (p - c.o) * c.inv;
        vec3 step = s * c.inv;
        vec3 pad = BVH4_PAD * (abs(base) + 255.0 * abs(step));
        vec3 base_near = base - pad;
        vec3 base_far = base + pad;
        vec3 far_open = mix(vec3(BVH4_MISSED), vec3(0.0), c.slow);
        uvec3 near_a = uvec3(c.negative.x ? hi_a.x : lo_a.x, c.negative.y ? hi_a.y : lo_a.y, c.negative.z ? hi_a.z : lo_a.z);
        uvec3 far_a = uvec3(c.negative.x ? lo_a.x : hi_a.x, c.negative.y ? lo_a.y : hi_a.y, c.negative.z ? lo_a.z : hi_a.z);
        uvec3 near_b = uvec3(c.negative.x ? hi_b.x : lo_b.x, c.negative.y ? hi_b.y : lo_b.y, c.negative.z ? hi_b.z : lo_b.z);
        uvec3 far_b = uvec3(c.negative.x ? lo_b.x : hi_b.x, c.negative.y ? lo_b.y : hi_b.y, c.negative.z ? lo_b.z : hi_b.z);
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
        // A full stack ends the walk (the collapse keeps every tree within it).
        if (!(bvh4_push(c, k7, c7) && bvh4_push(c, k6, c6) && bvh4_push(c, k5, c5) && bvh4_push(c, k4, c4) &&
              bvh4_push(c, k3, c3) && bvh4_push(c, k2, c2) && bvh4_push(c, k1, c1))) {
            return false;
        }
        c.node = c0;
    }
    return false;
}

// The next candidate, walking on through the leaves as they run out; false at the walk's end.
bool bvh8_candidates_next(inout Bvh4Candidates c, out uint candidate) {
    candidate = 0u;
    while (c.next == c.end) {
        if (!bvh8_next_leaf(c)) {
            return false;
        }
    }
    candidate = grid_reference(c.next++);
    return true;
}

#endif
