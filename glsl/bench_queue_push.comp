#version 460
// Benchmark kernel (`luch bench --suite kernels`): per queued ray, one push into the next
// bounce's ray queue as shade makes it — an atomicAdd on the queue's counter for the slot, then
// the ray's store — or, with PLAIN_STORES, the same store at the ray's own index without the
// atomic. shade pushes each secondary ray, and each shadow ray into the shadow queue, this way.
#include "bindings.glsl"

#ifndef PLAIN_STORES
#define PLAIN_STORES 0
#endif

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

void main() {
    uint i = gl_GlobalInvocationID.x;
    uint current = pc.bounce & 1u;
    if (i >= counters.ray_count[current]) {
        return;
    }
    RayItem ray = rays_in[i];
    ray.depth += 1u;
#if PLAIN_STORES
    uint slot = i;
#else
    uint slot = atomicAdd(counters.ray_count[current ^ 1u], 1u);
#endif
    if (slot < frame.ray_capacity) {
        rays_out[slot] = ray;
    }
}
