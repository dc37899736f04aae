#version 460
// Stage: turn the bounce's ray-queue size into indirect dispatch arguments, record it, and empty
// the queues this bounce fills (next rays, shadow rays). One invocation.
#include "bindings.glsl"

layout(local_size_x = 1) in;

void main() {
    uint current = pc.bounce & 1u;
    uint count = min(counters.ray_count[current], frame.ray_capacity);
    counters.ray_count[current] = count;
    counters.ray_count[current ^ 1u] = 0u;
    counters.shadow_count = 0u;
    counters.ray_dispatch = uvec4((count + WORKGROUP_SIZE - 1u) / WORKGROUP_SIZE, 1u, 1u, 0u);
    stats[stats_index(pc.bounce)].rays += count;
}
