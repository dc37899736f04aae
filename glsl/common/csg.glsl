// Constructive solid geometry on the GPU: the boundary of a CSG along a ray, swept in t order.
// src/shape/csg.rs is the CPU side: it flattens each CSG tree into a postfix program over its
// primitive leaves, stored as consecutive object records, each leaf placed in world space by its
// own transform, with `program` holding the set operations applied after pushing it.
//
// The CSG's record: a = (first leaf record, leaf count, 0, 0) as bits.
//
// Each ray keeps, per leaf, whether it is inside and its upcoming crossings (CSG_LEAVES of them,
// the most leaves any CSG of the scene has, set at load time). The sweep starts from each leaf's
// state at the segment's start — its crossings before it counted from the leaf's state at the
// line's far negative end — and then takes the leaves' crossings in increasing t: each toggles
// its leaf's bit, and the program, evaluated over the bits with a 32-bit stack, says whether the
// ray is inside the CSG. Where that changes, the ray crosses the CSG's boundary, on the leaf
// just crossed; the leaf's normal is flipped where the leaf and the CSG change in opposite
// directions (a subtracted child's surface).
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

layout(constant_id = SPEC_CSG_LEAVES) const uint CSG_LEAVES = 1u;

// The CSG's inside state from its leaves' bits (bit i: inside leaf i).
bool csg_evaluate(uint programs[CSG_LEAVES], uint count, uint inside) {
    uint stack = 0u;  // bit 0 is the top
    for (uint i = 0u; i < CSG_LEAVES; ++i) {
        if (i >= count) {
            continue;
        }
        stack = (stack << 1u) | ((inside >> i) & 1u);
        uint program = programs[i];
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
    uint count = min(floatBitsToUint(object_at(index).a.y), CSG_LEAVES);
    // Each leaf's upcoming crossings, the next in .x (T_INFINITY when there is none): taking
    // one shifts the rest down, so no lane indexes a vector by a per-lane number. The loops over
    // the leaves run to the constant CSG_LEAVES, so the driver can unroll them and keep this
    // state in registers.
    vec4 next_t[CSG_LEAVES];
    uvec4 next_part[CSG_LEAVES];
    uint programs[CSG_LEAVES];
    uint inside = 0u;
    for (uint i = 0u; i < CSG_LEAVES; ++i) {
        next_t[i] = vec4(T_INFINITY);
        next_part[i] = uvec4(0u);
        programs[i] = 0u;
        if (i >= count) {
            continue;
        }
        uint leaf = first + i;
        uint kind = object_at(leaf).kind;
        programs[i] = object_at(leaf).program;
        COUNT_TEST(kind);
        bool in_leaf;
        if (scene_has(OBJECT_BLOB) && kind == OBJECT_BLOB) {
            vec3 bo, bd;
            object_line(leaf, o, d, bo, bd);
            in_leaf = blob_inside(leaf, bo + lo * bd);
            float t;
            if (blob_next(leaf, bo, bd, lo, hi, in_leaf, t)) {
                next_t[i].x = t;
            }
        } else {
            Crossings c = object_crossings(leaf, kind, o, d, wr);
            in_leaf = csg_leaf_inside_first(leaf, kind, o, d);
            bvec4 used = lessThan(uvec4(0u, 1u, 2u, 3u), uvec4(c.count));
            vec4 t = mix(vec4(T_INFINITY), c.t, used);
            uvec4 part = c.part;
            // The crossings up to lo only set the leaf's state.
            for (uint k = 0u; k < 4u; ++k) {
                if (t.x <= lo) {
                    in_leaf = !in_leaf;
                    t = vec4(t.yzw, T_INFINITY);
                    part = uvec4(part.yzw, 0u);
                }
            }
            next_t[i] = t;
            next_part[i] = part;
        }
        inside |= in_leaf ? (1u << i) : 0u;
    }
    bool result = csg_evaluate(programs, count, inside);
    for (;;) {
        // The leaf crossed next.
        float t = hi;
        uint next = 0xffffffffu;
        for (uint i = 0u; i < CSG_LEAVES; ++i) {
            if (next_t[i].x < t) {
                t = next_t[i].x;
                next = i;
            }
        }
        if (next == 0xffffffffu) {
            return false;
        }
        COUNT_INTERVAL();
        uint bit = 1u << next;
        bool entering = (inside & bit) == 0u;
        inside ^= bit;
        uint part = 0u;
        for (uint i = 0u; i < CSG_LEAVES; ++i) {
            if (i == next) {
                part = next_part[i].x;
                next_t[i] = vec4(next_t[i].yzw, T_INFINITY);
                next_part[i] = uvec4(next_part[i].yzw, 0u);
            }
        }
        uint leaf = first + next;
        if (scene_has(OBJECT_BLOB) && object_at(leaf).kind == OBJECT_BLOB) {
            // A blob's crossings are found one at a time.
            vec3 bo, bd;
            object_line(leaf, o, d, bo, bd);
            float tn;
            COUNT_TEST(OBJECT_BLOB);
            bool more = blob_next(leaf, bo, bd, t, hi, entering, tn);
            for (uint i = 0u; i < CSG_LEAVES; ++i) {
                if (i == next && more) {
                    next_t[i].x = tn;
                }
            }
        }
        bool now = csg_evaluate(programs, count, inside);
        if (now == result) {
            continue;
        }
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
    return false;
}

#endif
