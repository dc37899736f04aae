#version 460
// Benchmark kernel (`luch bench --suite kernels`): per queued ray, the loads of BENCH_TRIANGLES
// triangle tests without the tests — a triangle's vertex indices, then its three positions —
// at pseudo-random triangles, through the geometry accessors. Run once with the arrays bound
// and once with them addressed, it prices the two load paths on the same data. The triangle
// count of the scene's first mesh comes in pc.pixel_count.
#include "bench.glsl"
#include "geometry_arrays.glsl"

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= counters.ray_count[pc.bounce & 1u]) {
        return;
    }
    uint triangles = max(pc.pixel_count, 1u);
    GpuMesh m = mesh_at(0);
    vec3 sum = vec3(0.0);
    uint h = i;
    for (uint k = 0u; k < BENCH_TRIANGLES; ++k) {
        h = bench_hash(h + k);
        uvec4 idx = geometry_triangle(m.triangle_base + h % triangles);
        sum += geometry_position(m.vertex_base + idx.x).xyz + geometry_position(m.vertex_base + idx.y).xyz
             + geometry_position(m.vertex_base + idx.z).xyz;
    }
    bench_hit(i, sum.x + sum.y + sum.z, 0xffffffffu, 0u, vec2(0.0));
}
