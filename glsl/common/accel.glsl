// The one accelerator interface the scene queries are written over (queries.glsl): a walk
// through one level's structure — the top level over the scene's objects, or a mesh's over its
// triangles — as a stream of candidate primitives in t order, each with the [entry, exit)
// range of t in which its hits count. A candidate is yielded as its reference's position in the
// reference array: the query fetches the primitive it names (grid_reference), or, for a kind
// that references each primitive once (accel_references_once), finds the primitive's data
// from the position alone. A hit beyond `exit` is found again later in the walk
// (a grid, kd-tree or octree references a primitive from every cell or leaf it overlaps); a BVH
// yields each primitive once, over the whole segment. `candidates_limit` ends the walk at a closest hit found.
//
// Which structure each level uses is the specialization constant SPEC_ACCELS
// (src/accel/kind.rs): the driver compiles only the walks in use. src/reference/mirror.rs
// mirrors this dispatch.
#ifndef LUCH_ACCEL_GLSL
#define LUCH_ACCEL_GLSL

#include "bvh4_walk.glsl"
#include "bvh8_walk.glsl"
#include "bvh_walk.glsl"
#include "grid_walk.glsl"
#include "kdtree_walk.glsl"
#include "octree_walk.glsl"

layout(constant_id = SPEC_ACCELS) const uint ACCELS = 0u;

// The ACCEL_* code of the top level, and of the meshes.
uint top_accel() {
    return ACCELS & 15u;
}

uint mesh_accel() {
    return (ACCELS >> ACCEL_MESH_SHIFT) & 15u;
}

// A walk of any kind; only the kind in use is ever touched.
struct Candidates {
    GridCandidates grid;
    BvhCandidates bvh;
    Bvh4Candidates bvh4; // the 4-wide or the 8-wide walk
    KdTreeCandidates kdtree;
    OctreeCandidates octree;
    float entry;  // the current candidate's range of t
    float exit;
};

// Starts the walk of a level of kind `kind` (ACCEL_*) — grid g or tree t — over [tmin, tmax] of o + t·d;
// false when it yields nothing.
bool candidates_begin(uint kind, GpuGrid g, GpuTree t, vec3 o, vec3 d, float tmin, float tmax, out Candidates c) {
    c.entry = -T_INFINITY;
    c.exit = T_INFINITY;
    if (kind == ACCEL_BVH) {
        return bvh_candidates_begin(t, o, d, tmin, tmax, c.bvh);
    }
    if (kind == ACCEL_BVH4 || kind == ACCEL_BVH8) {
        return bvh4_candidates_begin(t, o, d, tmin, tmax, c.bvh4);
    }
    if (kind == ACCEL_KDTREE) {
        return kdtree_candidates_begin(t, o, d, tmin, tmax, c.kdtree);
    }
    if (kind == ACCEL_OCTREE) {
        return octree_candidates_begin(t, o, d, tmin, tmax, c.octree);
    }
    bool any = grid_candidates_begin(g, o, d, tmin, tmax, c.grid);
    c.entry = c.grid.entry;
    c.exit = c.grid.exit;
    return any;
}

// Whether a kind references every primitive from one leaf only (the BVHs), so that its
// references are a permutation of the level's primitives (Rust: AccelKind::references_once).
bool accel_references_once(uint kind) {
    return kind == ACCEL_BVH || kind == ACCEL_BVH4 || kind == ACCEL_BVH8;
}

// The next candidate (its reference's position in the reference array) and its range; false at
// the walk's end.
bool candidates_next(uint kind, GpuGrid g, GpuTree t, inout Candidates c, out uint reference) {
    if (kind == ACCEL_BVH) {
        return bvh_candidates_next(c.bvh, reference);
    }
    if (kind == ACCEL_BVH4) {
        return bvh4_candidates_next(c.bvh4, reference);
    }
    if (kind == ACCEL_BVH8) {
        return bvh8_candidates_next(c.bvh4, reference);
    }
    if (kind == ACCEL_KDTREE) {
        bool more = kdtree_candidates_next(t, c.kdtree, reference);
        c.entry = c.kdtree.entry;
        c.exit = c.kdtree.exit;
        return more;
    }
    if (kind == ACCEL_OCTREE) {
        bool more = octree_candidates_next(t, c.octree, reference);
        c.entry = c.octree.entry;
        c.exit = c.octree.exit;
        return more;
    }
    bool more = grid_candidates_next(g, c.grid, reference);
    c.entry = c.grid.entry;
    c.exit = c.grid.exit;
    return more;
}

// The current leaf's next candidate without walking on, where the kind's leaves are ranges of
// references yielded over the whole segment (the BVHs); false when the leaf has none left, and
// always for the other kinds. A query that tests it in the same pass as the candidate before
// tests the same candidates in the same order, each with the best hit so far, and the walk
// enters the same nodes: only the passes are fewer.
bool candidates_next_in_leaf(uint kind, inout Candidates c, out uint reference) {
    reference = 0u;
    if (kind == ACCEL_BVH && c.bvh.next != c.bvh.end) {
        reference = c.bvh.next++;
        return true;
    }
    if ((kind == ACCEL_BVH4 || kind == ACCEL_BVH8) && c.bvh4.next != c.bvh4.end) {
        reference = c.bvh4.next++;
        return true;
    }
    return false;
}

// Ends the walk at t: nothing beyond t is yielded but the current grid cell's candidates.
void candidates_limit(uint kind, inout Candidates c, float t) {
    if (kind == ACCEL_BVH) {
        bvh_candidates_limit(c.bvh, t);
    } else if (kind == ACCEL_BVH4 || kind == ACCEL_BVH8) {
        bvh4_candidates_limit(c.bvh4, t);
    } else if (kind == ACCEL_KDTREE) {
        kdtree_candidates_limit(c.kdtree, t);
    } else if (kind == ACCEL_OCTREE) {
        octree_candidates_limit(c.octree, t);
    } else {
        grid_candidates_limit(c.grid, t);
    }
}

#endif
