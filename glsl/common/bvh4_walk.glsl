// The walk of one 4-wide BVH with compressed child boxes (src/accel/bvh4; Ylitie, Karras &
// Laine 2017 at width 4): at each node the four children's boxes, quantized to 8 bits per bound
// within the node's, are tested in the ray's parameter space — each plane's distance one
// multiply and add from the node's origin and scale, moved out by a bound on its rounding —
// then sorted by entry distance with a five-exchange network; the nearest is entered next and
// the others pushed farthest first with their entry distances, so that a pop beyond the best
// hit so far is dropped without a fetch. Each primitive is in one leaf only, so a candidate's range is the whole
// segment. src/accel/bvh4/walk.rs is its CPU twin, operation for operation.
#ifndef LUCH_BVH4_WALK_GLSL
#define LUCH_BVH4_WALK_GLSL

#include "bvh_walk.glsl"

// Node words (Bvh4Node): node i of a tree is words 4i to 4i + 3 from the tree's first word:
// origin.xyz and the scales' biased exponents (a byte an axis); the children's quantized low
// bounds, an axis a word, a byte a child; their high bounds; the children, packed as the
// binary walk's stack entries (BVH_COUNT_BITS), BVH_NONE for an unused slot.

// The sort key of a missed child or an unused slot (+∞), and the largest key of a hit.
#define BVH4_MISSED uintBitsToFloat(0x7f800000u)
#define BVH4_KEY_MAX uintBitsToFloat(0x7f7fffffu)

// The stacks of the two levels' walks, one half a level (tree_walk_level).
uint bvh4_stack[2 * BVH4_STACK_SIZE];
float bvh4_stack_entry[2 * BVH4_STACK_SIZE];

struct Bvh4Candidates {
    vec3 o;
    vec3 inv;       // reciprocal direction, ±1/BVH4_MIN_DIRECTION where |d| is below it
    bvec3 slow;     // axes along which |d| < BVH4_MIN_DIRECTION
    bvec3 negative; // axes along which inv < 0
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

// Starts the walk of tree t over [tmin, tmax] of o + t·d; false when the ray misses its box.
bool bvh4_candidates_begin(GpuTree t, vec3 o, vec3 d, float tmin, float tmax, out Bvh4Candidates c) {
    // An axis slower than BVH4_MIN_DIRECTION enters slabs as if at that speed, its sign kept
    // (no later than the ray truly does), and leaves them at +∞ unless it is past them
    // (bvh4_child).
    c.slow = lessThan(abs(d), vec3(BVH4_MIN_DIRECTION));
    vec3 slowest = uintBitsToFloat((floatBitsToUint(d) & 0x80000000u) | floatBitsToUint(1.0 / BVH4_MIN_DIRECTION));
    c.o = o;
    c.inv = mix(1.0 / mix(d, vec3(1.0), c.slow), slowest, c.slow);
    c.negative = lessThan(c.inv, vec3(0.0));
    c.tmin = tmin;
    c.limit = tmax;
    c.nodes = t.nodes.x;
    c.references = t.nodes.z;
    c.node = 0u;
    c.depth = 0u;
    c.base = tree_walk_level(t) * BVH4_STACK_SIZE;
    c.next = 0u;
    c.end = 0u;
    // The root's box, exactly as the binary walk tests boxes.
    bvec3 still = lessThan(abs(d), vec3(BVH_MIN_DIRECTION));
    float entry;
    return t.nodes.y != 0u && bvh_slab(o, 1.0 / mix(d, vec3(1.0), still), still, t.min.xyz, t.max.xyz, tmin, tmax, entry);
}

// The sort key of the child in the byte at `shift`: its conservative entry distance (at most
// BVH4_KEY_MAX) if [tmin, limit] meets its box, else BVH4_MISSED. The slab distances of its
// planes are q · step + base, from the node's (bvh4_next_leaf) and the planes' bytes, q_near
// and q_far for the near and far plane of each slab as the ray's direction picks them; a far
// distance at or above far_open is +∞.
float bvh4_child(Bvh4Candidates c, vec3 step, vec3 base_near, vec3 base_far, vec3 far_open, uvec3 q_near, uvec3 q_far, uint shift, uint child) {
    vec3 near3 = vec3((q_near >> shift) & 255u) * step + base_near;
    vec3 far3 = vec3((q_far >> shift) & 255u) * step + base_far;
    far3 = mix(far3, vec3(BVH4_MISSED), greaterThanEqual(far3, far_open));
    float entry = bvh_max(bvh_max(near3.x, bvh_max(near3.y, near3.z)), c.tmin);
    float exit = bvh_min(bvh_min(far3.x, bvh_min(far3.y, far3.z)), c.limit);
    return child != BVH_NONE && entry <= exit ? bvh_min(entry, BVH4_KEY_MAX) : BVH4_MISSED;
}

// Puts the smaller key (and its child) first.
void bvh4_order(inout float key_a, inout uint child_a, inout float key_b, inout uint child_b) {
    bool swap = key_b < key_a;
    float key = key_a;
    uint child = child_a;
    key_a = swap ? key_b : key_a;
    child_a = swap ? child_b : child_a;
    key_b = swap ? key : key_b;
    child_b = swap ? child : child_b;
}

// Pushes a hit child with its entry distance (not an unused slot or a missed child,
// BVH_NONE). The collapse keeps every tree within the stack (src/accel/wide/collapse.rs); the
// depth is clamped all the same, so that no tree could write outside it, where ending the walk
// on a full stack cost a branch a push.
void bvh4_push(inout Bvh4Candidates c, float key, uint child) {
    if (child != BVH_NONE) {
        uint slot = c.base + min(c.depth, BVH4_STACK_SIZE - 1u);
        bvh4_stack[slot] = child;
        bvh4_stack_entry[slot] = key;
        c.depth = min(c.depth + 1u, BVH4_STACK_SIZE);
    }
}

// The node to enter next: the nearest child picked at the last node, else the stack's top, or
// BVH_NONE for an entry beyond the best hit so far (dropped without a fetch); false at the
// walk's end.
bool bvh4_pop(inout Bvh4Candidates c, out uint node) {
    node = c.node;
    if (node != BVH_NONE) {
        c.node = BVH_NONE;
        return true;
    }
    if (c.depth == 0u) {
        return false;
    }
    --c.depth;
    // The entry distance is already moved out by the pad.
    if (bvh4_stack_entry[c.base + c.depth] <= c.limit) {
        node = bvh4_stack[c.base + c.depth];
    }
    return true;
}

// The next node to enter, passing over the dropped entries; false at the walk's end.
bool bvh4_pop_live(inout Bvh4Candidates c, out uint node) {
    do {
        if (!bvh4_pop(c, node)) {
            return false;
        }
    } while (node == BVH_NONE);
    return true;
}

// Makes a leaf's references current; false for a node, which leaves an empty range (no
// current leaf).
bool bvh4_enter_leaf(inout Bvh4Candidates c, uint node) {
    uint count = node & ((1u << BVH_COUNT_BITS) - 1u);
    c.next = c.references + (node >> BVH_COUNT_BITS);
    c.end = c.next + count;
    return count > 0u;
}

// The planes of a node with the given header (origin and exponents) in the ray's parameter
// space: a plane p + q·s is at t = (p + q·s − o) / d = q · step + base, moved out by a pad that
// bounds the rounding of the two (BVH4_PAD), base_near for near planes and base_far for far
// ones. Along a slow axis, whose speed the walk overstates, a slab is entered no later than the
// ray truly enters it, and left at +∞ unless the ray is past it (a far distance below 0:
// far_open).
void bvh4_planes(Bvh4Candidates c, uvec4 header, out vec3 step, out vec3 base_near, out vec3 base_far,
                 out vec3 far_open) {
    vec3 p = uintBitsToFloat(header.xyz);
    vec3 s = uintBitsToFloat(((uvec3(header.w) >> uvec3(0u, 8u, 16u)) & 255u) << 23u);
    vec3 base = (p - c.o) * c.inv;
    step = s * c.inv;
    vec3 pad = BVH4_PAD * (abs(base) + 255.0 * abs(step));
    base_near = base - pad;
    base_far = base + pad;
    far_open = mix(vec3(BVH4_MISSED), vec3(0.0), c.slow);
}

// The bound words of each axis's near and far planes, as the ray's direction picks them from
// the low and high bounds.
void bvh4_near_far(Bvh4Candidates c, uvec3 q_lo, uvec3 q_hi, out uvec3 q_near, out uvec3 q_far) {
    q_near = uvec3(c.negative.x ? q_hi.x : q_lo.x, c.negative.y ? q_hi.y : q_lo.y, c.negative.z ? q_hi.z : q_lo.z);
    q_far = uvec3(c.negative.x ? q_lo.x : q_hi.x, c.negative.y ? q_lo.y : q_hi.y, c.negative.z ? q_lo.z : q_hi.z);
}

// Walks on to the next leaf whose box the ray meets and makes its references current; false
// at the walk's end.
bool bvh4_next_leaf(inout Bvh4Candidates c) {
    uint node;
    if (!bvh4_pop_live(c, node)) {
        return false;
    }
    COUNT_CELL();
    // The test for a leaf ends each pass over a node (a do-while), so that the last pass, which
    // reaches a leaf, is not followed by one more over a node's code with every lane masked off
    // (llvmpipe leaves a loop at the end of a pass, once no lane is left in it).
    if (!bvh4_enter_leaf(c, node)) {
        do {
            uint word = c.nodes + 4u * (node >> BVH_COUNT_BITS);
            uvec4 header = accel_node(word);
            uvec3 q_lo = accel_node(word + 1u).xyz;
            uvec3 q_hi = accel_node(word + 2u).xyz;
            uvec4 kids = accel_node(word + 3u);
            vec3 step, base_near, base_far, far_open;
            bvh4_planes(c, header, step, base_near, base_far, far_open);
            uvec3 q_near, q_far;
            bvh4_near_far(c, q_lo, q_hi, q_near, q_far);
            float k0 = bvh4_child(c, step, base_near, base_far, far_open, q_near, q_far, 0u, kids.x);
            float k1 = bvh4_child(c, step, base_near, base_far, far_open, q_near, q_far, 8u, kids.y);
            float k2 = bvh4_child(c, step, base_near, base_far, far_open, q_near, q_far, 16u, kids.z);
            float k3 = bvh4_child(c, step, base_near, base_far, far_open, q_near, q_far, 24u, kids.w);
            uint c0 = k0 < BVH4_MISSED ? kids.x : BVH_NONE;
            uint c1 = k1 < BVH4_MISSED ? kids.y : BVH_NONE;
            uint c2 = k2 < BVH4_MISSED ? kids.z : BVH_NONE;
            uint c3 = k3 < BVH4_MISSED ? kids.w : BVH_NONE;
            bvh4_order(k0, c0, k1, c1);
            bvh4_order(k2, c2, k3, c3);
            bvh4_order(k0, c0, k2, c2);
            bvh4_order(k1, c1, k3, c3);
            bvh4_order(k1, c1, k2, c2);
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
bool bvh4_candidates_next(inout Bvh4Candidates c, out uint reference) {
    reference = 0u;
    // A leaf that bvh4_next_leaf makes current has references: no loop.
    if (c.next == c.end && !bvh4_next_leaf(c)) {
        return false;
    }
    reference = c.next++;
    return true;
}

// Ends the walk at t: boxes beyond t are not entered (a closest hit at t was found).
void bvh4_candidates_limit(inout Bvh4Candidates c, float t) {
    c.limit = min(c.limit, t);
}

#endif
