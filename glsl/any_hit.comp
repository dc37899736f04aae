#version 460
// Stage: whether anything lies on each queued ray before its tmax (batch visibility queries);
// writes t = 1 for occluded rays and t = -1 for free ones.
#include "queries.glsl"

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= counters.ray_count[pc.bounce & 1u]) {
        return;
    }
    RayItem ray = ray_in(i);
    ray_time = query_time(ray.pixel);
    HitItem hit;
    hit.t = scene_occluded(ray.origin, ray.direction, ray.tmax) ? 1.0 : -1.0;
    hit.object = 0xffffffffu;
    hit.primitive = 0u;
    hit.u = 0.0;
    hit.v = 0.0;
    hit.pad0 = 0u;
    hits[i] = hit;
}
