#version 460
// Benchmark kernel (`luch bench --suite kernels`): per queued ray, the loads of BENCH_TRIANGLES
// triangle tests without the tests — a triangle's vertex indices, then its three positions —
// at pseudo-random triangles, through the geometry accessors. Run once with the arrays bound
// and once with them addressed, it prices the two load paths on the same data.
#include "geometry_arrays.glsl"

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

#define BENCH_TRIANGLES 8u

// Triangle count of the scene's first mesh comes in pc.pixel_count.
uint hash(uint x) {
    // Wang's integer hash (T. Wang, "Integer Hash Function", 1997).
    x = (x ^ 61u) ^ (x >> 16);
    x *= 9u;
    x ^= x >> 4;
    x *= 0x27d4eb2du;
    x ^= x >> 15;
    return x;
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= counters.ray_count[pc.bounce & 1u]) {
        return;
    }
    uint triangles = max(pc.pixel_count, 1u);
    GpuMesh m = meshes[0];
    vec3 sum = vec3(0.0);
    uint h = i;
    for (uint k = 0u; k < BENCH_TRIANGLES; ++k) {
        h = hash(h + k);
        uvec4 idx = geometry_triangle(m.triangle_base + h % triangles);
        sum += geometry_position(m.vertex_base + idx.x).xyz + geometry_position(m.vertex_base + idx.y).xyz
             + geometry_position(m.vertex_base + idx.z).xyz;
    }
    HitItem hit;
    hit.t = sum.x + sum.y + sum.z;
    hit.object = 0xffffffffu;
    hit.primitive = 0u;
    hit.u = 0.0;
    hit.v = 0.0;
    hit.pad0 = 0u;
    hits[i] = hit;
}
