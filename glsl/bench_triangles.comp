#version 460
// Benchmark kernel (`luch bench --suite kernels`): per queued ray, BENCH_TRIANGLES ray/triangle
// tests against triangles of the scene's first mesh, in its object space: first the triangle the
// ray hits (from the hit buffer, which holds the ray's closest hit; a pseudo-random one for a
// ray that misses), then pseudo-random ones. The hit record gets the nearest hit in [0, tmax] —
// t (-1 if none), the triangle in primitive, its barycentrics — and in object the number of
// tests that hit. TRIANGLE_LAYOUT says how a triangle is stored and tested:
//   0 indexed: the mesh's arrays, as closest_hit reads them (the vertex indices, then three
//     positions, through the geometry accessors: bound or by address as the probe builds it),
//     and closest_hit's watertight test (Woop, Benthin & Wald 2013);
//   1 triplets: its three vertices side by side in the bench data (3 vec4, one array), and the
//     same watertight test: the same hits, bit for bit, as indexed;
//   2 Woop: the rows of the affine map that takes it to the unit triangle, in the bench data
//     (3 vec4), and the unit-triangle test of Woop, Benthin & Wald 2004 ("Real-time ray tracing
//     of dynamic scenes on an FPGA chip"): no per-ray set-up, one division per triangle.
// The triangle count comes in pc.pixel_count.
#include "bench.glsl"
#include "geometry_arrays.glsl"
#include "shapes.glsl"

#ifndef TRIANGLE_LAYOUT
#define TRIANGLE_LAYOUT 0
#endif

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

// The Woop test: the ray in the triangle's unit space, whose z = 0 plane holds the triangle
// and whose x, y are the barycentrics of v1 and v2. t in [tmin, tmax], or -1.
float intersect_woop(vec4 row_u, vec4 row_v, vec4 row_w, vec3 o, vec3 d, float tmin, float tmax, out vec2 uv) {
    float t = -(dot(row_w.xyz, o) + row_w.w) / dot(row_w.xyz, d);
    uv = vec2(dot(row_u.xyz, o) + row_u.w + t * dot(row_u.xyz, d), dot(row_v.xyz, o) + row_v.w + t * dot(row_v.xyz, d));
    if (!(t >= tmin && t <= tmax) || uv.x < 0.0 || uv.y < 0.0 || uv.x + uv.y > 1.0) {
        uv = vec2(0.0);
        return -1.0;
    }
    return t;
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= counters.ray_count[pc.bounce & 1u]) {
        return;
    }
    RayItem ray = rays_in[i];
    HitItem closest = hits[i];
    uint triangles = max(pc.pixel_count, 1u);
    GpuMesh m = mesh_at(0);
    vec3 o, d;
    instance_ray(instance_at(object_at(0).instance), ray.origin, ray.direction, o, d);
#if TRIANGLE_LAYOUT != 2
    WatertightRay wr = watertight_ray(d);
#endif
    float t_best = -1.0;
    uint best = 0xffffffffu;
    vec2 uv_best = vec2(0.0);
    uint count = 0u;
    uint h = i;
    for (uint k = 0u; k < BENCH_TRIANGLES; ++k) {
        h = bench_hash(h + k);
        uint tri = k == 0u && closest.object != 0xffffffffu ? closest.primitive : h % triangles;
        vec2 uv;
#if TRIANGLE_LAYOUT == 0
        uvec4 idx = geometry_triangle(m.triangle_base + tri);
        float t = intersect_watertight(wr, o, geometry_position(m.vertex_base + idx.x).xyz,
                                       geometry_position(m.vertex_base + idx.y).xyz,
                                       geometry_position(m.vertex_base + idx.z).xyz, 0.0, ray.tmax, uv);
#elif TRIANGLE_LAYOUT == 1
        uint base = bench_triplet(triangles, tri);
        float t = intersect_watertight(wr, o, bench_data[base].xyz, bench_data[base + 1u].xyz,
                                       bench_data[base + 2u].xyz, 0.0, ray.tmax, uv);
#else
        uint base = bench_woop(triangles, tri);
        float t = intersect_woop(bench_data[base], bench_data[base + 1u], bench_data[base + 2u], o, d, 0.0,
                                 ray.tmax, uv);
#endif
        if (t >= 0.0) {
            ++count;
            if (t_best < 0.0 || t < t_best) {
                t_best = t;
                best = tri;
                uv_best = uv;
            }
        }
    }
    bench_hit(i, t_best, count, best, uv_best);
}
