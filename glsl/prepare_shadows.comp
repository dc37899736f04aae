#version 460
// Stage: turn the shadow-queue size into indirect dispatch arguments. One invocation.
#include "bindings.glsl"

layout(local_size_x = 1) in;

// The workgroup size of the ray kernels these arguments are for.
layout(constant_id = SPEC_WORKGROUP_SIZE) const uint RAY_GROUP_SIZE = WORKGROUP_SIZE;

void main() {
    uint count = min(counters.shadow_count, frame.shadow_capacity);
    counters.shadow_count = count;
    counters.shadow_dispatch = uvec4((count + RAY_GROUP_SIZE - 1u) / RAY_GROUP_SIZE, 1u, 1u, 0u);
    stats[stats_index(pc.bounce)].shadow_rays += count;
}
