#version 460
// Benchmark kernel (`luch bench --suite kernels`): load each queued ray and store a hit record,
// the memory traffic every ray kernel pays before it does any work.
#include "bindings.glsl"

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= counters.ray_count[pc.bounce & 1u]) {
        return;
    }
    RayItem ray = rays_in[i];
    HitItem hit;
    hit.t = ray.tmax;
    hit.object = ray.pixel;
    hit.primitive = ray.depth;
    hit.u = ray.origin.x + ray.direction.x;
    hit.v = ray.origin.y + ray.direction.y;
    hit.pad0 = 0u;
    hits[i] = hit;
}
