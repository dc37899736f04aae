#version 460
// Stage: closest hit of every ray in the bounce's queue, through the uniform grids.
#include "queries.glsl"

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

void main() {
    uint i = gl_GlobalInvocationID.x;
    uint current = pc.bounce & 1u;
    if (i >= counters.ray_count[current]) {
        return;
    }
    RayItem ray = ray_in(i);
    ray_time = query_time(ray.pixel);
    float t;
    uint triangle;
    vec2 uv;
    int object = scene_closest(ray.origin, ray.direction, ray.tmax, t, triangle, uv);
    HitItem hit;
    hit.t = object >= 0 ? t : -1.0;
    hit.object = object >= 0 ? uint(object) : 0xffffffffu;
    hit.primitive = triangle;
    hit.u = uv.x;
    hit.v = uv.y;
    hit.pad0 = 0u;
    hits[i] = hit;
#if AOV
    // Batch queries (Renderer::intersect) may carry any pixel index.
    if (ray.pixel < uint(aov.length())) {
        atomicAdd(aov[ray.pixel].cells, cost_cells);
        atomicAdd(aov[ray.pixel].tests, cost_tests);
        if (cost_intervals != 0u) {
            atomicAdd(aov[ray.pixel].intervals, cost_intervals);
        }
        atomicAdd(aov[ray.pixel].rays, 1u);
        flush_kind_tests();
    }
#endif
}
