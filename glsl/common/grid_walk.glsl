// The 3D-DDA walk through one uniform grid, after Amanatides & Woo 1987, "A Fast Voxel
// Traversal Algorithm for Ray Tracing": it yields the grid's cells along o + t·d in t order,
// each with the [entry, exit) range of t it spans, and knows nothing of what the cells hold.
// queries.glsl runs the scene queries over it; src/reference/mirror.rs mirrors it.
#ifndef LUCH_GRID_WALK_GLSL
#define LUCH_GRID_WALK_GLSL

#include "costs.glsl"
#include "geometry_arrays.glsl"

// The state of a walk through one grid along o + t·d.
struct GridWalk {
    ivec3 cell;
    ivec3 step;
    vec3 t_next;   // t at which the walk crosses into the next cell along each axis
    vec3 t_delta;  // t between two boundaries along each axis
    float t_entry; // t where the current cell begins
    float t_end;   // t where the walk ends (grid exit or tmax)
    int budget;    // cells left before the walk must have ended (guards against NaN input)
};

// Clips [tmin, tmax] to the grid's box (slab test); false when the ray misses it. Axis-parallel
// rays (d component 0) are inside a slab or miss it outright, without dividing by zero.
bool grid_walk_begin(GpuGrid g, vec3 o, vec3 d, float tmin, float tmax, out GridWalk w) {
    float t0 = tmin;
    float t1 = tmax;
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.0) {
            if (o[a] < g.min[a] || o[a] > g.max[a]) {
                return false;
            }
        } else {
            float inv = 1.0 / d[a];
            float near = (g.min[a] - o[a]) * inv;
            float far = (g.max[a] - o[a]) * inv;
            t0 = max(t0, min(near, far));
            t1 = min(t1, max(near, far));
        }
    }
    if (!(t0 <= t1)) {
        return false;
    }
    ivec3 res = ivec3(g.resolution.xyz);
    vec3 p = o + t0 * d;
    w.cell = clamp(ivec3(floor((p - g.min.xyz) / g.cell_size.xyz)), ivec3(0), res - 1);
    for (int a = 0; a < 3; ++a) {
        if (d[a] > 0.0) {
            w.step[a] = 1;
            w.t_next[a] = (g.min[a] + float(w.cell[a] + 1) * g.cell_size[a] - o[a]) / d[a];
            w.t_delta[a] = g.cell_size[a] / d[a];
        } else if (d[a] < 0.0) {
            w.step[a] = -1;
            w.t_next[a] = (g.min[a] + float(w.cell[a]) * g.cell_size[a] - o[a]) / d[a];
            w.t_delta[a] = -g.cell_size[a] / d[a];
        } else {
            w.step[a] = 0;
            w.t_next[a] = T_INFINITY;
            w.t_delta[a] = T_INFINITY;
        }
    }
    w.t_entry = t0;
    w.t_end = t1;
    w.budget = res.x + res.y + res.z + 3;
    return true;
}

// Where the current cell ends along the ray.
float grid_walk_exit(GridWalk w) {
    return min(min(w.t_next.x, min(w.t_next.y, w.t_next.z)), w.t_end);
}

// Index of the current cell in the grid's cell array.
uint grid_walk_cell(GpuGrid g, GridWalk w) {
    uvec3 c = uvec3(w.cell);
    return g.resolution.w + c.x + g.resolution.x * (c.y + g.resolution.y * c.z);
}

// Steps into the next cell; false when the walk has ended. Ties go to x, then y, then z.
// Component selects instead of indexing by the axis: a per-invocation index into a vector is
// slow on SIMD implementations.
bool grid_walk_next(GpuGrid g, inout GridWalk w) {
    float exit_t = grid_walk_exit(w);
    if (exit_t >= w.t_end || --w.budget <= 0) {
        return false;
    }
    bool x = w.t_next.x <= w.t_next.y && w.t_next.x <= w.t_next.z;
    bool y = !x && w.t_next.y <= w.t_next.z;
    bvec3 axis = bvec3(x, y, !x && !y);
    w.cell += w.step * ivec3(axis);
    if (any(lessThan(w.cell, ivec3(0))) || any(greaterThanEqual(w.cell, ivec3(g.resolution.xyz)))) {
        return false;
    }
    w.t_entry = x ? w.t_next.x : (y ? w.t_next.y : w.t_next.z);
    w.t_next = mix(w.t_next, w.t_next + w.t_delta, axis);
    return true;
}

// A grid walk as a stream of candidates: the references of the cells it visits, in t order,
// each with the [entry, exit) range of its cell. A query reads them one by one with
// grid_candidates_next and may shorten the walk with grid_candidates_limit; the walk itself is
// written only here.
struct GridCandidates {
    GridWalk w;
    uint next;    // the current cell's next reference (index into the reference array)
    uint end;     // one past its last reference
    float entry;  // the current cell's t range
    float exit;
};

void grid_candidates_enter_cell(GpuGrid g, inout GridCandidates c) {
    COUNT_CELL();
    c.entry = c.w.t_entry;
    c.exit = grid_walk_exit(c.w);
    uvec2 range = grid_cell(grid_walk_cell(g, c.w));
    c.next = g.reference_base.x + range.x;
    c.end = c.next + range.y;
}

// Starts the walk of grid g over [tmin, tmax] of o + t·d; false when it visits no cell.
bool grid_candidates_begin(GpuGrid g, vec3 o, vec3 d, float tmin, float tmax, out GridCandidates c) {
    if (!grid_walk_begin(g, o, d, tmin, tmax, c.w)) {
        return false;
    }
    grid_candidates_enter_cell(g, c);
    return true;
}

// The position in the reference array of the next candidate, stepping on through the cells as
// they run out; false at the walk's end.
bool grid_candidates_next(GpuGrid g, inout GridCandidates c, out uint reference) {
    reference = 0u;
    while (c.next == c.end) {
        if (!grid_walk_next(g, c.w)) {
            return false;
        }
        grid_candidates_enter_cell(g, c);
    }
    reference = c.next++;
    return true;
}

// Ends the walk at t: the cells beyond t are not visited (a closest hit at t was found). The
// current cell's candidates still come.
void grid_candidates_limit(inout GridCandidates c, float t) {
    c.w.t_end = min(c.w.t_end, t);
}

#endif
