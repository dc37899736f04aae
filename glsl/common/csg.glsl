// Constructive solid geometry on the GPU: the boundary of a CSG along a ray, swept in t order.
// src/shape/csg.rs is the CPU side: it flattens each CSG tree into a postfix program over its
// primitive leaves, stored as consecutive object records, each leaf placed in world space by its
// own transform, with `program` holding the set operations applied after pushing it.
//
// The CSG's record: a = (first leaf record, leaf count, 0, 0) as bits.
//
// The sweep starts from each leaf's state at the segment's start — its crossings before it
// counted from the leaf's state at the line's far negative end — and then takes the leaves'
// crossings in the order (t, leaf, the leaf's own order): each toggles its leaf's bit, and the
// program, evaluated over the bits with a 32-bit stack, says whether the ray is inside the CSG.
// Where that changes, the ray crosses the CSG's boundary, on the leaf just crossed; the leaf's
// normal is flipped where the leaf and the CSG change in opposite directions (a subtracted
// child's surface).
//
// A ray keeps no per-leaf crossings: a pass over the CSG's own leaves recomputes their
// crossings and finds the first after the last taken (the cursor) and the first of any other
// leaf after it. The crossings after the first on its own leaf are kept, so the sweep takes them
// without a pass until the other leaf's comes first; it takes that one, and then passes again.
// The state is a few scalars whatever the leaf count, every loop runs to the CSG's own leaf
// count, and a small CSG costs what its leaves cost even in a scene holding a large one. A
// blob's crossings are found one at a time, each from the one before, so each blob leaf keeps
// its next crossing (CSG_BLOB_LEAVES of them, the most blob leaves any CSG of the scene has).
#ifndef LUCH_CSG_GLSL
#define LUCH_CSG_GLSL

#include "costs.glsl"
#include "filters.glsl"
#include "shapes.glsl"

#define CSG_UNION 1u
#define CSG_INTERSECTION 2u
#define CSG_DIFFERENCE 3u
// A boundary crossing's primitive: leaf << CSG_LEAF_SHIFT | flip | the leaf's own part.
#define CSG_LEAF_SHIFT 8u
#define CSG_FLIP 128u
#define CSG_PART_MASK 127u

layout(constant_id = SPEC_CSG_BLOB_LEAVES) const uint CSG_BLOB_LEAVES = 1u;

#define CSG_NO_LEAF 0xffffffffu

// The CSG's inside state from its leaves' bits (bit i: inside leaf i), the programs read from
// the leaves' records.
bool csg_evaluate(uint first, uint count, uint inside) {
    uint stack = 0u;  // bit 0 is the top
    for (uint i = 0u; i < count; ++i) {
        stack = (stack << 1u) | ((inside >> i) & 1u);
        uint program = object_at(first + i).program;
        uint ops = program & 15u;
        for (uint k = 0u; k < ops; ++k) {
            uint op = (program >> (4u + 2u * k)) & 3u;
            uint b = stack & 1u;
            uint a = (stack >> 1u) & 1u;
            uint r = op == CSG_UNION ? (a | b) : (op == CSG_INTERSECTION ? (a & b) : (a & (b ^ 1u)));
            stack = ((stack >> 2u) << 1u) | r;
        }
    }
    return (stack & 1u) != 0u;
}

// Whether leaf `leaf` (of kind `kind`) holds the far negative end of the world-space line:
// only half-spaces (planes) and unbounded quadrics can.
bool csg_leaf_inside_first(uint leaf, uint kind, vec3 o, vec3 d) {
    if (kind != OBJECT_PLANE && kind != OBJECT_QUADRIC) {
        return false;
    }
    vec3 lo, ld;
    object_line(leaf, o, d, lo, ld);
    vec4 a = object_at(leaf).a;
    if (kind == OBJECT_PLANE) {
        // The inside is the side opposite the normal.
        float along = dot(a.xyz, ld);
        return along != 0.0 ? along > 0.0 : dot(a.xyz, lo) < a.w;
    }
    return quadric_inside_first(a, object_at(leaf).b, object_at(leaf).c, lo, ld);
}

// The CSG `index`'s boundary crossings along o + t·d with lo < t < hi, in increasing t. With
// `first_only`, returns at the first with its t and primitive. Otherwise multiplies `transmit`
// by the filter of each crossing in [entry, exit) (the leaf's material), and returns whether
// the light is blocked.
bool csg_sweep(uint index, vec3 o, vec3 d, WatertightRay wr, float lo, float hi, float entry, float exit,
               bool first_only, out float t_hit, out uint part_hit, inout vec3 transmit) {
    t_hit = -1.0;
    part_hit = 0u;
    uint first = floatBitsToUint(object_at(index).a.x);
    uint count = min(floatBitsToUint(object_at(index).a.y), CSG_MAX_LEAVES);
    // Each blob leaf's next crossing (T_INFINITY when there is none), by the blob leaves' order.
    float blob_t[CSG_BLOB_LEAVES];
    for (uint b = 0u; b < CSG_BLOB_LEAVES; ++b) {
        blob_t[b] = T_INFINITY;
    }
    uint inside = 0u;
    bool result = false;
    // The cursor: the crossing taken last, as (t, leaf, slot among the leaf's crossings). The
    // first pass takes none but sets each leaf's state from its crossings up to lo; a leaf
    // index past every leaf makes "after the cursor" mean t > lo.
    float cursor_t = lo;
    uint cursor_leaf = CSG_NO_LEAF;
    uint cursor_slot = 0u;
    // The crossing to take (t, next, slot, part; next_blob counts the blob leaves before it),
    // the crossings after it on its leaf (rest_t, rest_part), and the first crossing of any
    // other leaf after the cursor (t2, leaf2, slot2, part2, blob2).
    float t = hi;
    uint next = CSG_NO_LEAF;
    uint slot = 0u;
    uint part = 0u;
    uint next_blob = 0u;
    vec4 rest_t = vec4(T_INFINITY);
    uvec4 rest_part = uvec4(0u);
    float t2 = hi;
    uint leaf2 = CSG_NO_LEAF;
    uint slot2 = 0u;
    uint part2 = 0u;
    uint blob2 = 0u;
    bool first_pass = true;
    bool pass = true;
    bool took_second = false;
    for (;;) {
        if (pass) {
            t = hi;
            next = CSG_NO_LEAF;
            t2 = hi;
            leaf2 = CSG_NO_LEAF;
            uint blob = 0u;
            for (uint i = 0u; i < count; ++i) {
                uint leaf = first + i;
                uint kind = object_at(leaf).kind;
                // The leaf's first crossing after the cursor, and those after it.
                float tk;
                uint sk, pk;
                vec4 rt = vec4(T_INFINITY);
                uvec4 rp = uvec4(0u);
                if (scene_has(OBJECT_BLOB) && kind == OBJECT_BLOB) {
                    tk = T_INFINITY;
                    for (uint b = 0u; b < CSG_BLOB_LEAVES; ++b) {
                        tk = b == blob ? blob_t[b] : tk;
                    }
                    if (first_pass) {
                        COUNT_TEST(kind);
                        vec3 bo, bd;
                        object_line(leaf, o, d, bo, bd);
                        bool in_leaf = blob_inside(leaf, bo + lo * bd);
                        inside |= in_leaf ? (1u << i) : 0u;
                        float tn;
                        tk = blob_next(leaf, bo, bd, lo, hi, in_leaf, tn) ? tn : T_INFINITY;
                        for (uint b = 0u; b < CSG_BLOB_LEAVES; ++b) {
                            blob_t[b] = b == blob ? tk : blob_t[b];
                        }
                    }
                    sk = 0u;
                    pk = 0u;
                } else {
                    COUNT_TEST(kind);
                    Crossings c = object_crossings(leaf, kind, o, d, wr);
                    bvec4 used = lessThan(uvec4(0u, 1u, 2u, 3u), uvec4(c.count));
                    if (first_pass) {
                        // The crossings up to lo only set the leaf's state.
                        uvec4 before = uvec4(used) * uvec4(lessThanEqual(c.t, vec4(lo)));
                        bool in_leaf = csg_leaf_inside_first(leaf, kind, o, d);
                        in_leaf = in_leaf != (((before.x + before.y + before.z + before.w) & 1u) != 0u);
                        inside |= in_leaf ? (1u << i) : 0u;
                    }
                    // After the cursor: later in t, or at its t and later in the order (a later
                    // leaf, or a later slot of the cursor's leaf). The crossings are in
                    // increasing t, so the first after the cursor is the first set.
                    bool later_leaf = cursor_leaf != CSG_NO_LEAF && i > cursor_leaf;
                    bvec4 later_slot = i == cursor_leaf ? greaterThan(uvec4(0u, 1u, 2u, 3u), uvec4(cursor_slot))
                                                        : bvec4(later_leaf);
                    bvec4 after = bvec4(uvec4(used) * (uvec4(greaterThan(c.t, vec4(cursor_t))) |
                                                       uvec4(equal(c.t, vec4(cursor_t))) * uvec4(later_slot)));
                    vec4 ct = mix(vec4(T_INFINITY), c.t, used);
                    sk = after.x ? 0u : (after.y ? 1u : (after.z ? 2u : (after.w ? 3u : 4u)));
                    tk = sk == 0u ? ct.x : (sk == 1u ? ct.y : (sk == 2u ? ct.z : (sk == 3u ? ct.w : T_INFINITY)));
                    pk = sk == 0u ? c.part.x : (sk == 1u ? c.part.y : (sk == 2u ? c.part.z : c.part.w));
                    rt = sk == 0u ? vec4(ct.yzw, T_INFINITY)
                                  : (sk == 1u ? vec4(ct.zw, T_INFINITY, T_INFINITY)
                                              : vec4(sk == 2u ? ct.w : T_INFINITY, T_INFINITY, T_INFINITY, T_INFINITY));
                    rp = sk == 0u ? uvec4(c.part.yzw, 0u)
                                  : (sk == 1u ? uvec4(c.part.zw, 0u, 0u) : uvec4(c.part.w, 0u, 0u, 0u));
                }
                // Ties go to the lower leaf, which comes first.
                if (tk < t) {
                    t2 = t;
                    leaf2 = next;
                    slot2 = slot;
                    part2 = part;
                    blob2 = next_blob;
                    t = tk;
                    next = i;
                    slot = sk;
                    part = pk;
                    next_blob = blob;
                    rest_t = rt;
                    rest_part = rp;
                } else if (tk < t2) {
                    t2 = tk;
                    leaf2 = i;
                    slot2 = sk;
                    part2 = pk;
                    blob2 = blob;
                }
                blob += (scene_has(OBJECT_BLOB) && kind == OBJECT_BLOB) ? 1u : 0u;
            }
            if (first_pass) {
                result = csg_evaluate(first, count, inside);
                first_pass = false;
            }
        }
        if (next == CSG_NO_LEAF) {
            return false;
        }
        // Take it.
        COUNT_INTERVAL();
        cursor_t = t;
        cursor_leaf = next;
        cursor_slot = slot;
        uint bit = 1u << next;
        bool entering = (inside & bit) == 0u;
        inside ^= bit;
        uint leaf = first + next;
        if (scene_has(OBJECT_BLOB) && object_at(leaf).kind == OBJECT_BLOB) {
            // A blob's crossings are found one at a time.
            vec3 bo, bd;
            object_line(leaf, o, d, bo, bd);
            float tn;
            COUNT_TEST(OBJECT_BLOB);
            float tb = blob_next(leaf, bo, bd, t, hi, entering, tn) ? tn : T_INFINITY;
            for (uint b = 0u; b < CSG_BLOB_LEAVES; ++b) {
                blob_t[b] = b == next_blob ? tb : blob_t[b];
            }
            rest_t = vec4(tb, T_INFINITY, T_INFINITY, T_INFINITY);
            rest_part = uvec4(0u);
        }
        bool now = csg_evaluate(first, count, inside);
        if (now != result) {
            result = now;
            if (first_only) {
                t_hit = t;
                part_hit = (next << CSG_LEAF_SHIFT) | (entering != now ? CSG_FLIP : 0u) | part;
                return true;
            }
            if (t >= entry && t < exit) {
                transmit *= crossing_filter(object_at(leaf).material);
                if (blocked(transmit)) {
                    return true;
                }
            }
        }
        // The crossing after it: the next on its leaf unless the other leaf's comes first. The
        // crossings after that one are unknown, so a pass follows it.
        if (took_second) {
            took_second = false;
            pass = true;
            continue;
        }
        pass = false;
        if (rest_t.x < hi && (rest_t.x < t2 || (rest_t.x == t2 && next < leaf2))) {
            t = rest_t.x;
            part = rest_part.x;
            ++slot;
            rest_t = vec4(rest_t.yzw, T_INFINITY);
            rest_part = uvec4(rest_part.yzw, 0u);
        } else {
            t = t2;
            next = leaf2;
            slot = slot2;
            part = part2;
            next_blob = blob2;
            took_second = true;
        }
    }
    return false;
}

#endif
