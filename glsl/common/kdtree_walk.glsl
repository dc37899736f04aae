// The kd-tree walk as a stream of candidates: the references of the tree's leaves along
// o + t·d in t order, each leaf with the [entry, exit] range of t it spans, and a limit that ends
// the walk at a hit. The front-to-back walk with a stack of the far children and their
// [near, far] ranges (Jansen 1986, "Data structures for ray tracing"; pbrt's KdTreeAccel), over
// the tree Wald & Havran's SAH builds, empty children skipped unfetched;
// src/accel/kdtree/walk.rs (KdTreeWalk) is the same walk operation for operation, so AOV cell
// counts equal its `nodes`.
//
// Arithmetic reproduces the CPU's bit for bit: 1/d, (p − o)·(1/d) (precise: never fused),
// comparisons, and min/max of values that are never NaN. An axis whose direction component is
// below 2^-TREE_WALK_DIRECTION_EXPONENT in magnitude is parallel: its plane distances are
// ±T_INFINITY by the side of the origin, never a division. The tree's record is GpuTree (Rust:
// accel::kdtree::TreeRecord); nodes and references are read through accel_node and
// grid_reference, relative to the tree's first node and first reference.
//
// Also the ray set-up both tree walks share (octree_walk.glsl includes this file).
#ifndef LUCH_KDTREE_WALK_GLSL
#define LUCH_KDTREE_WALK_GLSL

#include "costs.glsl"
#include "geometry_arrays.glsl"

// Below this magnitude a direction component makes its axis parallel (Rust: MIN_DIRECTION).
#define TREE_MIN_DIRECTION uintBitsToFloat((127u - TREE_WALK_DIRECTION_EXPONENT) << 23)

// The bit of each axis in the walks' axis masks (Revelles' octant numbering: x 4, y 2, z 1).
const uint TREE_AXIS_BITS[3] = uint[](4u, 2u, 1u);

// A ray set up for the tree walks (Rust: kdtree::walk::TreeRay).
struct TreeRay {
    vec3 o;
    vec3 inv;      // 1/d, or 0 along a parallel axis
    uint parallel; // TREE_AXIS_BITS of the parallel axes
    float tmin;    // the segment, clamped to ±T_INFINITY
    float tmax;
};

// The walks' ray for o + t·d over [tmin, tmax]; false for a NaN or infinity in o or d, a NaN
// bound, or tmin > tmax.
bool tree_ray_make(vec3 o, vec3 d, float tmin, float tmax, out TreeRay r) {
    r.o = o;
    r.inv = vec3(0.0);
    r.parallel = 0u;
    r.tmin = min(max(tmin, -T_INFINITY), T_INFINITY);
    r.tmax = min(max(tmax, -T_INFINITY), T_INFINITY);
    if (any(isnan(o)) || any(isinf(o)) || any(isnan(d)) || any(isinf(d)) || !(tmin <= tmax)) {
        return false;
    }
    for (int a = 0; a < 3; ++a) {
        if (abs(d[a]) < TREE_MIN_DIRECTION) {
            r.parallel |= TREE_AXIS_BITS[a];
        } else {
            precise float inv = 1.0 / d[a];
            r.inv[a] = inv;
        }
    }
    return true;
}

bool tree_ray_is_parallel(TreeRay r, uint axis) {
    return (r.parallel & TREE_AXIS_BITS[axis]) != 0u;
}

// Distance to the plane at `position` across `axis`; along a parallel axis +T_INFINITY below the
// plane, −T_INFINITY on or above it.
float tree_ray_plane(TreeRay r, uint axis, float position) {
    float o = axis == 0u ? r.o.x : (axis == 1u ? r.o.y : r.o.z);
    if (tree_ray_is_parallel(r, axis)) {
        return o < position ? T_INFINITY : -T_INFINITY;
    }
    float inv = axis == 0u ? r.inv.x : (axis == 1u ? r.inv.y : r.inv.z);
    precise float t = (position - o) * inv;
    return t;
}

// Per axis, the distances to the faces of [lo, hi] the ray enters and leaves by; along a
// parallel axis (−T_INFINITY, T_INFINITY) with the origin in the closed slab, else reversed.
void tree_ray_slabs(TreeRay r, vec3 lo, vec3 hi, out vec3 near, out vec3 far) {
    for (uint a = 0u; a < 3u; ++a) {
        if (tree_ray_is_parallel(r, a)) {
            bool inside = lo[a] <= r.o[a] && r.o[a] <= hi[a];
            near[a] = inside ? -T_INFINITY : T_INFINITY;
            far[a] = inside ? T_INFINITY : -T_INFINITY;
        } else {
            bool down = r.inv[a] < 0.0;
            near[a] = tree_ray_plane(r, a, down ? hi[a] : lo[a]);
            far[a] = tree_ray_plane(r, a, down ? lo[a] : hi[a]);
        }
    }
}

// The segment clipped to [lo, hi] (slab test, Kay & Kajiya 1986); false when it misses the box.
bool tree_ray_clip(TreeRay r, vec3 lo, vec3 hi, out float entry, out float exit) {
    vec3 near;
    vec3 far;
    tree_ray_slabs(r, lo, hi, near, far);
    entry = max(max(max(near.x, near.y), near.z), r.tmin);
    exit = min(min(min(far.x, far.y), far.z), r.tmax);
    return entry <= exit;
}

// The stacks of the two levels' walks, one half a level (tree_walk_level): nodes still to visit
// with their [near, far] ranges of t, the nearest on top.
uint kdtree_stack_node[2 * KDTREE_MAX_DEPTH];
float kdtree_stack_near[2 * KDTREE_MAX_DEPTH];
float kdtree_stack_far[2 * KDTREE_MAX_DEPTH];

// The state of a kd-tree walk (Rust: KdTreeWalk), and the current leaf's candidates.
struct KdTreeCandidates {
    TreeRay ray;
    float t_end; // where the walk ends: tmax, or a hit passed to the limit
    uint pushed; // entries on the stack
    uint base;   // this walk's first entry in the module-scope stacks
    float entry; // the current leaf's range of t
    float exit;
    uint next; // its next reference (index into the reference array)
    uint end;  // one past its last reference
};

// Starts the walk of tree t over [tmin, tmax] of o + t·d; false when it visits no node.
bool kdtree_candidates_begin(GpuTree t, vec3 o, vec3 d, float tmin, float tmax, out KdTreeCandidates c) {
    c.t_end = 0.0;
    c.pushed = 0u;
    c.base = 0u;
    c.entry = 0.0;
    c.exit = 0.0;
    c.next = 0u;
    c.end = 0u;
    float entry;
    float exit;
    if (!tree_ray_make(o, d, tmin, tmax, c.ray) || t.nodes.y == 0u ||
        !tree_ray_clip(c.ray, t.min.xyz, t.max.xyz, entry, exit)) {
        return false;
    }
    c.base = tree_walk_level(t) * KDTREE_MAX_DEPTH;
    kdtree_stack_node[c.base] = 0u;
    kdtree_stack_near[c.base] = entry;
    kdtree_stack_far[c.base] = exit;
    c.pushed = 1u;
    c.t_end = c.ray.tmax;
    return true;
}

// Descends to the next leaf with references, in t order; false at the end of the walk.
bool kdtree_candidates_next_leaf(GpuTree t, inout KdTreeCandidates c) {
    while (c.pushed > 0u) {
        --c.pushed;
        uint index = kdtree_stack_node[c.base + c.pushed];
        float near = kdtree_stack_near[c.base + c.pushed];
        if (near > c.t_end) {
            c.pushed = 0u;
            return false;
        }
        float far = min(kdtree_stack_far[c.base + c.pushed], c.t_end);
        for (;;) {
            if (index >= t.nodes.y) {
                c.pushed = 0u;
                return false;
            }
            // (split bits, axis | flags, child below or first reference, count)
            uvec4 node = accel_node(t.nodes.x + index);
            COUNT_CELL();
            uint axis = node.y & 3u;
            if (axis == KDTREE_LEAF) {
                if (node.w == 0u) {
                    break;
                }
                c.entry = near;
                c.exit = far;
                c.next = t.nodes.z + node.z;
                c.end = c.next + node.w;
                return true;
            }
            float tp = tree_ray_plane(c.ray, axis, uintBitsToFloat(node.x));
            bool below_empty = (node.y & KDTREE_BELOW_EMPTY) != 0u;
            bool above_empty = (node.y & KDTREE_ABOVE_EMPTY) != 0u;
            // The child the ray is in first and the one it crosses into at tp (a parallel ray
            // counts as going up).
            bool down = (axis == 0u ? c.ray.inv.x : (axis == 1u ? c.ray.inv.y : c.ray.inv.z)) < 0.0;
            uint first = down ? node.z + 1u : node.z;
            uint second = down ? node.z : node.z + 1u;
            bool first_empty = down ? above_empty : below_empty;
            bool second_empty = down ? below_empty : above_empty;
            if (tp >= far) {
                if (first_empty) {
                    break;
                }
                index = first;
            } else if (tp <= near) {
                if (second_empty) {
                    break;
                }
                index = second;
            } else if (first_empty) {
                if (second_empty) {
                    break;
                }
                index = second;
                near = tp;
            } else {
                if (!second_empty) {
                    if (c.pushed == KDTREE_MAX_DEPTH) {
                        c.pushed = 0u;
                        return false;
                    }
                    kdtree_stack_node[c.base + c.pushed] = second;
                    kdtree_stack_near[c.base + c.pushed] = tp;
                    kdtree_stack_far[c.base + c.pushed] = far;
                    ++c.pushed;
                }
                index = first;
                far = tp;
            }
        }
    }
    return false;
}

// The position in the reference array of the next candidate, descending on through the leaves
// as they run out; false at the walk's end. A query accepts a candidate's hit only up to c.exit.
bool kdtree_candidates_next(GpuTree t, inout KdTreeCandidates c, out uint reference) {
    reference = 0u;
    while (c.next == c.end) {
        if (!kdtree_candidates_next_leaf(t, c)) {
            return false;
        }
    }
    reference = c.next++;
    return true;
}

// Ends the walk at t: the leaves that begin beyond t are not visited (a closest hit at t was
// found). The current leaf's candidates still come.
void kdtree_candidates_limit(inout KdTreeCandidates c, float t) {
    c.t_end = min(c.t_end, t);
}

#endif
