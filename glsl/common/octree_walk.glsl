// The octree walk as a stream of candidates: the references of the tree's leaves along o + t·d
// in t order, each leaf with the [entry, exit] range of t it spans, and a limit that ends the
// walk at a hit. The parametric walk of Revelles, Ureña & Lastra 2000, "An efficient parametric
// algorithm for octree traversal": a node's child distances are its own and its middle ones
// tm = (t0 + t1)·0.5, the first octant comes from the entry distance (first_node), the next from
// the least exit distance (new_node); octants are numbered along the ray (c ^ mirror), and the
// recursion is a fixed stack of one frame per interior node on the path. Along a parallel axis
// a frame holds the node's spatial interval instead, halved the same way. src/accel/octree/
// walk.rs (OctreeWalk) is the same walk operation for operation, so AOV cell counts equal its
// `nodes`; the arithmetic rules and the ray set-up are the kd-tree walk's (kdtree_walk.glsl).
#ifndef LUCH_OCTREE_WALK_GLSL
#define LUCH_OCTREE_WALK_GLSL

#include "kdtree_walk.glsl"

// The frames of the two levels' walks, one half a level (tree_walk_level). Per interior node on
// the path: its first child; its occupied children (bits 4-11) and the next octant along the ray
// (bits 0-3, 8: none left); its t0 and t1.
uint octree_frame_first[2 * OCTREE_MAX_DEPTH];
uint octree_frame_state[2 * OCTREE_MAX_DEPTH];
vec3 octree_frame_t0[2 * OCTREE_MAX_DEPTH];
vec3 octree_frame_t1[2 * OCTREE_MAX_DEPTH];

// The state of an octree walk (Rust: OctreeWalk), and the current leaf's candidates.
struct OctreeCandidates {
    TreeRay ray;
    uint mirror;       // TREE_AXIS_BITS of the axes along which the ray goes down
    bool root_pending; // the root is still to be entered, its t0 and t1 in the first frame
    uint depth;        // frames on the stack
    uint base;         // this walk's first frame in the module-scope frames
    float t_end; // where the walk ends: tmax, or a hit passed to the limit
    float entry; // the current leaf's range of t
    float exit;
    uint next; // its next reference (index into the reference array)
    uint end;  // one past its last reference
};

// The octant a node's walk starts in: along each axis the upper half (along the ray) once the
// ray has crossed the middle by `start`; along a parallel axis the half holding the origin.
uint octree_first_octant(TreeRay r, vec3 t0, vec3 t1, float start) {
    precise vec3 tm = (t0 + t1) * 0.5;
    uint c = 0u;
    for (uint a = 0u; a < 3u; ++a) {
        float key = tree_ray_is_parallel(r, a) ? r.o[a] : start;
        if (tm[a] <= key) {
            c |= TREE_AXIS_BITS[a];
        }
    }
    return c;
}

// A node's (entry, exit) from its frame values, before clipping: parallel axes do not bound it.
vec2 octree_entry_exit(TreeRay r, vec3 t0, vec3 t1) {
    float entry = -T_INFINITY;
    float exit = T_INFINITY;
    for (uint a = 0u; a < 3u; ++a) {
        if (!tree_ray_is_parallel(r, a)) {
            entry = max(entry, t0[a]);
            exit = min(exit, t1[a]);
        }
    }
    return vec2(entry, exit);
}

// The bit of the axis by which the ray leaves an octant with exit distances t1, ties to z, then
// y (new_node); a parallel axis is never left.
uint octree_exit_bit(TreeRay r, vec3 t1) {
    float x = tree_ray_is_parallel(r, 0u) ? T_INFINITY : t1.x;
    float y = tree_ray_is_parallel(r, 1u) ? T_INFINITY : t1.y;
    float z = tree_ray_is_parallel(r, 2u) ? T_INFINITY : t1.z;
    if (x < y) {
        if (x < z) {
            return 4u;
        }
    } else if (y < z) {
        return 2u;
    }
    return 1u;
}

// Starts the walk of tree t over [tmin, tmax] of o + t·d; false when it visits no node.
bool octree_candidates_begin(GpuTree t, vec3 o, vec3 d, float tmin, float tmax, out OctreeCandidates c) {
    c.mirror = 0u;
    c.root_pending = false;
    c.depth = 0u;
    c.base = 0u;
    c.t_end = 0.0;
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
    vec3 t0;
    vec3 t1;
    tree_ray_slabs(c.ray, t.min.xyz, t.max.xyz, t0, t1);
    for (uint a = 0u; a < 3u; ++a) {
        if (tree_ray_is_parallel(c.ray, a)) {
            t0[a] = t.min[a];
            t1[a] = t.max[a];
        } else if (c.ray.inv[a] < 0.0) {
            c.mirror |= TREE_AXIS_BITS[a];
        }
    }
    c.base = tree_walk_level(t) * OCTREE_MAX_DEPTH;
    octree_frame_t0[c.base] = t0;
    octree_frame_t1[c.base] = t1;
    c.root_pending = true;
    c.t_end = c.ray.tmax;
    return true;
}

// Enters node `index` with frame values t0, t1 and range [entry, exit]: true for a leaf with
// references (now the current leaf); an interior node is pushed.
bool octree_enter(GpuTree t, inout OctreeCandidates c, uint index, vec3 t0, vec3 t1, float entry, float exit) {
    if (index >= t.nodes.y) {
        c.depth = 0u;
        return false;
    }
    // (first child or first reference, count, LEAF or occupied children, 0)
    uvec4 node = accel_node(t.nodes.x + index);
    COUNT_CELL();
    if ((node.z & OCTREE_LEAF) != 0u) {
        if (node.y == 0u) {
            return false;
        }
        c.entry = entry;
        c.exit = exit;
        c.next = t.nodes.z + node.x;
        c.end = c.next + node.y;
        return true;
    }
    if (c.depth == OCTREE_MAX_DEPTH) {
        c.depth = 0u;
        return false;
    }
    uint f = c.base + c.depth;
    octree_frame_first[f] = node.x;
    octree_frame_state[f] = ((node.z & 0xffu) << 4) | octree_first_octant(c.ray, t0, t1, entry);
    octree_frame_t0[f] = t0;
    octree_frame_t1[f] = t1;
    ++c.depth;
    return false;
}

// Walks on to the next leaf with references, in t order; false at the end of the walk.
bool octree_candidates_next_leaf(GpuTree t, inout OctreeCandidates c) {
    if (c.root_pending) {
        c.root_pending = false;
        vec3 t0 = octree_frame_t0[c.base];
        vec3 t1 = octree_frame_t1[c.base];
        vec2 range = octree_entry_exit(c.ray, t0, t1);
        if (octree_enter(t, c, 0u, t0, t1, max(range.x, c.ray.tmin), min(range.y, c.t_end))) {
            return true;
        }
    }
    while (c.depth > 0u) {
        uint f = c.base + c.depth - 1u;
        uint state = octree_frame_state[f];
        uint octant = state & 15u;
        if (octant >= 8u) {
            --c.depth;
            continue;
        }
        vec3 t0 = octree_frame_t0[f];
        vec3 t1 = octree_frame_t1[f];
        precise vec3 tm = (t0 + t1) * 0.5;
        bvec3 upper = bvec3((octant & 4u) != 0u, (octant & 2u) != 0u, (octant & 1u) != 0u);
        t0 = mix(t0, tm, upper);
        t1 = mix(tm, t1, upper);
        uint bit = octree_exit_bit(c.ray, t1);
        uint next = ((octant & bit) != 0u || (c.ray.parallel & bit) != 0u) ? 8u : (octant | bit);
        octree_frame_state[f] = (state & ~15u) | next;
        vec2 range = octree_entry_exit(c.ray, t0, t1);
        if (range.x > c.t_end) {
            c.depth = 0u;
            return false;
        }
        uint child = octant ^ c.mirror;
        if (range.y < c.ray.tmin || ((state >> 4) & (1u << child)) == 0u) {
            continue;
        }
        if (octree_enter(t, c, octree_frame_first[f] + child, t0, t1, max(range.x, c.ray.tmin),
                         min(range.y, c.t_end))) {
            return true;
        }
    }
    return false;
}

// The position in the reference array of the next candidate, walking on through the leaves as
// they run out; false at the walk's end. A query accepts a candidate's hit only up to c.exit.
bool octree_candidates_next(GpuTree t, inout OctreeCandidates c, out uint reference) {
    reference = 0u;
    while (c.next == c.end) {
        if (!octree_candidates_next_leaf(t, c)) {
            return false;
        }
    }
    reference = c.next++;
    return true;
}

// Ends the walk at t: the leaves that begin beyond t are not visited (a closest hit at t was
// found). The current leaf's candidates still come.
void octree_candidates_limit(inout OctreeCandidates c, float t) {
    c.t_end = min(c.t_end, t);
}

#endif
