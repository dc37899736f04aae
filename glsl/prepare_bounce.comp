#version 460
// Stage: turn the bounce's ray-queue size into indirect dispatch arguments, record it, and empty
// the queues this bounce fills (next rays, shadow rays). One invocation.
#include "bindings.glsl"

layout(local_size_x = 1) in;

// The workgroup size of the ray kernels these arguments are for.
layout(constant_id = SPEC_WORKGROUP_SIZE) const uint RAY_GROUP_SIZE = WORKGROUP_SIZE;

void main() {
    uint current = pc.bounce & 1u;
    uint count = min(counters.ray_count[current], frame.ray_capacity);
    counters.ray_count[current] = count;
    counters.ray_count[current ^ 1u] = 0u;
    counters.shadow_count = 0u;
    counters.ray_dispatch = uvec4((count + RAY_GROUP_SIZE - 1u) / RAY_GROUP_SIZE, 1u, 1u, 0u);
    stats[stats_index(pc.bounce)].rays += count;
}
