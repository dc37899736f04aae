#version 460
// Benchmark kernel (`luch bench --suite kernels`): per queued ray, SLAB_BOXES ray/box slab tests
// (Kay & Kajiya 1986) with the reciprocal of the direction computed once per ray, as a BVH walk
// does. The boxes are the bounds of pseudo-random triangles of the scene's first mesh, read from
// the bench data (SLAB_BOXES = BENCH_BOXES: the boxes of four BVH nodes' child pairs), or, with
// SLAB_MESH_BOUNDS, the bounds of the whole mesh (box 0), which every lane reads alike: the
// test's arithmetic without a gather. The hit record holds what src/bench/kernel_data.rs
// recomputes on the CPU:
// t = the nearest entry of a box hit in [0, tmax] (-1 if none), object = the mask of the boxes
// hit (bit k for the k-th), primitive = the triangle whose box is entered first (or ~0).
#include "bench.glsl"

#ifndef SLAB_BOXES
#define SLAB_BOXES BENCH_BOXES
#endif
#ifndef SLAB_MESH_BOUNDS
#define SLAB_MESH_BOUNDS 0
#endif

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

// Where the ray o + t·d (d = 1 / inv_d) enters the box [lo, hi] within [0, tmax], or -1.
float slab_entry(vec3 o, vec3 inv_d, vec3 lo, vec3 hi, float tmax) {
    vec3 t0 = (lo - o) * inv_d;
    vec3 t1 = (hi - o) * inv_d;
    vec3 near = min(t0, t1);
    vec3 far = max(t0, t1);
    float t_near = max(max(near.x, near.y), max(near.z, 0.0));
    float t_far = min(min(far.x, far.y), min(far.z, tmax));
    return t_near <= t_far ? t_near : -1.0;
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= counters.ray_count[pc.bounce & 1u]) {
        return;
    }
    RayItem ray = rays_in[i];
    vec3 inv_d = 1.0 / ray.direction;
    uint triangles = max(pc.pixel_count, 1u);
    float t_best = -1.0;
    uint mask = 0u;
    uint best = 0xffffffffu;
    uint h = i;
    for (uint k = 0u; k < SLAB_BOXES; ++k) {
        h = bench_hash(h + k);
#if SLAB_MESH_BOUNDS
        uint triangle = 0u;
        uint box = 0u;
#else
        uint triangle = h % triangles;
        uint box = 1u + triangle;
#endif
        vec3 lo = bench_data[bench_box(box)].xyz;
        vec3 hi = bench_data[bench_box(box) + 1u].xyz;
        float t = slab_entry(ray.origin, inv_d, lo, hi, ray.tmax);
        if (t >= 0.0) {
            mask |= 1u << k;
            if (t_best < 0.0 || t < t_best) {
                t_best = t;
                best = triangle;
            }
        }
    }
    bench_hit(i, t_best, mask, best, vec2(0.0));
}
