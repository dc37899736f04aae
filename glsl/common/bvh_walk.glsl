// The walk of one BVH (src/accel/bvh): an ordered, stack-based traversal that yields the
// primitives of the leaves whose boxes the ray meets, nearer boxes first, as a stream of
// candidates like the grid walk's (grid_walk.glsl). Both children's boxes are tested at their
// parent (Kay & Kajiya 1986 slab tests); the nearer is entered next and the farther pushed with
// its entry distance, so that a pop beyond the best hit so far is dropped without a fetch. Each
// primitive is in one leaf only, so a candidate's range is the whole segment.
// src/accel/bvh/walk.rs is its CPU twin, operation for operation.
#ifndef LUCH_BVH_WALK_GLSL
#define LUCH_BVH_WALK_GLSL

#include "costs.glsl"
#include "geometry_arrays.glsl"

// Node words: node i of a tree is words 2i (lo.xyz, left child or first reference) and 2i + 1
// (hi.xyz, primitive count; 0 for an interior node) from the tree's first word. A node on the
// walk's stack is (left child or first reference) << BVH_COUNT_BITS | count.
#define BVH_COUNT_BITS 3u
#define BVH_NONE 0xffffffffu

// BVH_SLACK_LOW and BVH_SLACK_HIGH, the slab tests' rounding margin (Ize 2013), and
// BVH_MIN_DIRECTION come as macros from src/gpu/constants.rs, which says why.

// The stacks of the two levels' walks, one half a level (tree_walk_level).
uint bvh_stack[2 * BVH_STACK_SIZE];
float bvh_stack_entry[2 * BVH_STACK_SIZE];

struct BvhCandidates {
    vec3 o;
    vec3 inv;       // reciprocal direction (1 on still axes)
    bvec3 still;    // axes along which the ray does not move (|d| < BVH_MIN_DIRECTION)
    float tmin;
    float limit;    // the walk's far end: tmax, then the best hit so far
    uint nodes;     // the tree's first node word
    uint references;// the tree's first reference
    uint node;      // the node to enter next (packed), or BVH_NONE
    uint depth;     // entries on the stack
    uint base;      // this walk's first entry in the module-scope stack
    uint next;      // the current leaf's next reference (index into the reference array)
    uint end;       // one past its last reference
};

// The smaller and the larger of two distances that are never NaN, as one compare and select.
// GLSL's min and max return the other operand where one is NaN, which llvmpipe pays for with a
// test for NaN and a second select each; the walks' plane distances are products and sums of
// finite values (or ±∞ where a bound is open), never NaN, so both give the same values.
float bvh_min(float a, float b) {
    return b < a ? b : a;
}

float bvh_max(float a, float b) {
    return b > a ? b : a;
}

vec3 bvh_min(vec3 a, vec3 b) {
    return mix(a, b, lessThan(b, a));
}

vec3 bvh_max(vec3 a, vec3 b) {
    return mix(a, b, greaterThan(b, a));
}

// The conservative entry distance into the box [box_lo, box_hi], if [tmin, limit] of the ray
// o + t·d meets it (inv: the reciprocal direction, 1 on still axes).
bool bvh_slab(vec3 o, vec3 inv, bvec3 still, vec3 box_lo, vec3 box_hi, float tmin, float limit, out float entry) {
    // Along a still axis the ray is inside the slab for every t, or for none.
    uvec3 outside = uvec3(lessThan(o, box_lo)) | uvec3(greaterThan(o, box_hi));
    if (any(bvec3(uvec3(still) & outside))) {
        entry = 0.0;
        return false;
    }
    vec3 t0 = (box_lo - o) * inv;
    vec3 t1 = (box_hi - o) * inv;
    vec3 near3 = mix(bvh_min(t0, t1), vec3(-T_INFINITY), still);
    vec3 far3 = mix(bvh_max(t0, t1), vec3(T_INFINITY), still);
    float near = bvh_max(near3.x, bvh_max(near3.y, near3.z));
    float far = bvh_min(far3.x, bvh_min(far3.y, far3.z));
    near *= near > 0.0 ? BVH_SLACK_LOW : BVH_SLACK_HIGH;
    far *= far > 0.0 ? BVH_SLACK_HIGH : BVH_SLACK_LOW;
    entry = bvh_max(near, tmin);
    return entry <= bvh_min(far, limit);
}

// The conservative entry distance into node `index`'s box, if [tmin, limit] meets it, and the
// node packed for the stack.
bool bvh_box(BvhCandidates c, uint index, out float entry, out uint packed) {
    uvec4 lo = accel_node(c.nodes + 2u * index);
    uvec4 hi = accel_node(c.nodes + 2u * index + 1u);
    packed = (lo.w << BVH_COUNT_BITS) | hi.w;
    return bvh_slab(c.o, c.inv, c.still, uintBitsToFloat(lo.xyz), uintBitsToFloat(hi.xyz), c.tmin, c.limit, entry);
}

// Starts the walk of tree t over [tmin, tmax] of o + t·d; false when the ray misses its root.
bool bvh_candidates_begin(GpuTree t, vec3 o, vec3 d, float tmin, float tmax, out BvhCandidates c) {
    c.still = lessThan(abs(d), vec3(BVH_MIN_DIRECTION));
    c.o = o;
    c.inv = 1.0 / mix(d, vec3(1.0), c.still);
    c.tmin = tmin;
    c.limit = tmax;
    c.nodes = t.nodes.x;
    c.references = t.nodes.z;
    c.node = BVH_NONE;
    c.depth = 0u;
    c.base = tree_walk_level(t) * BVH_STACK_SIZE;
    c.next = 0u;
    c.end = 0u;
    float entry;
    uint root;
    if (t.nodes.y == 0u || !bvh_box(c, 0u, entry, root)) {
        return false;
    }
    c.node = root;
    return true;
}

// The node to enter next: the nearest child picked at the last node, else the nearest entry on
// the stack that is not beyond the best hit so far; false at the walk's end.
bool bvh_pop(inout BvhCandidates c, out uint node) {
    node = c.node;
    if (node != BVH_NONE) {
        c.node = BVH_NONE;
        return true;
    }
    do {
        if (c.depth == 0u) {
            return false;
        }
        --c.depth;
        // The entry distance is already shrunk by the slack.
    } while (bvh_stack_entry[c.base + c.depth] > c.limit);
    node = bvh_stack[c.base + c.depth];
    return true;
}

// Walks on to the next leaf whose box the ray meets and makes its references current; false
// at the walk's end.
bool bvh_next_leaf(inout BvhCandidates c) {
    uint node;
    if (!bvh_pop(c, node)) {
        return false;
    }
    COUNT_CELL();
    // The leaf test at the end of each pass over a node, as in bvh4_next_leaf: no pass over a
    // node's code after the last lane has reached its leaf.
    if ((node & ((1u << BVH_COUNT_BITS) - 1u)) == 0u) {
        do {
            uint first = node >> BVH_COUNT_BITS;
            float ta, tb;
            uint a, b;
            bool hit_a = bvh_box(c, first, ta, a);
            bool hit_b = bvh_box(c, first + 1u, tb, b);
            if (hit_a && hit_b) {
                // The builder keeps every tree within the stack; the depth is clamped all the
                // same, so that no tree could write outside it.
                bool swap = tb < ta;
                uint slot = c.base + min(c.depth, BVH_STACK_SIZE - 1u);
                bvh_stack[slot] = swap ? a : b;
                bvh_stack_entry[slot] = swap ? ta : tb;
                c.depth = min(c.depth + 1u, BVH_STACK_SIZE);
                c.node = swap ? b : a;
            } else if (hit_a) {
                c.node = a;
            } else if (hit_b) {
                c.node = b;
            }
            if (!bvh_pop(c, node)) {
                return false;
            }
            COUNT_CELL();
        } while ((node & ((1u << BVH_COUNT_BITS) - 1u)) == 0u);
    }
    c.next = c.references + (node >> BVH_COUNT_BITS);
    c.end = c.next + (node & ((1u << BVH_COUNT_BITS) - 1u));
    return true;
}

// The position in the reference array of the next candidate, walking on through the leaves as
// they run out; false at the walk's end.
bool bvh_candidates_next(inout BvhCandidates c, out uint reference) {
    reference = 0u;
    // A leaf that bvh_next_leaf makes current has references: no loop.
    if (c.next == c.end && !bvh_next_leaf(c)) {
        return false;
    }
    reference = c.next++;
    return true;
}

// Ends the walk at t: boxes beyond t are not entered (a closest hit at t was found).
void bvh_candidates_limit(inout BvhCandidates c, float t) {
    c.limit = min(c.limit, t);
}

#endif
