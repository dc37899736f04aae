#version 460
// Stage: turn the shadow-queue size into indirect dispatch arguments. One invocation.
#include "bindings.glsl"

layout(local_size_x = 1) in;

void main() {
    uint count = min(counters.shadow_count, frame.shadow_capacity);
    counters.shadow_count = count;
    counters.shadow_dispatch = uvec4((count + WORKGROUP_SIZE - 1u) / WORKGROUP_SIZE, 1u, 1u, 0u);
    stats[stats_index(pc.bounce)].shadow_rays += count;
}
