#version 460
// Stage: shadow test. Each shadow ray adds its contribution when nothing opaque lies between
// its origin and its light (filtered by transparent surfaces on the way, unless shadows are opaque).
// Unoccluded rays are counted with one atomic each, or per workgroup with WORKGROUP_TALLIES.
#define TALLY_UNOCCLUDED 0
#define TALLY_COUNT 1

#include "film.glsl"
#include "queries.glsl"
#include "tally.glsl"

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

void main() {
    tally_begin();
    uint i = gl_GlobalInvocationID.x;
    if (i < counters.shadow_count) {
        ShadowRay shadow = shadow_ray_in(i);
        ray_time = query_time(shadow.pixel);
        vec3 transmit = shadow_transmittance(shadow.origin, shadow.to_light);
#if AOV
        if (shadow.pixel < uint(aov.length())) {
            atomicAdd(aov[shadow.pixel].cells, cost_cells);
            atomicAdd(aov[shadow.pixel].tests, cost_tests);
            if (cost_intervals != 0u) {
                atomicAdd(aov[shadow.pixel].intervals, cost_intervals);
            }
            atomicAdd(aov[shadow.pixel].shadow_rays, 1u);
            flush_kind_tests();
        }
#endif
        if (max(transmit.r, max(transmit.g, transmit.b)) > 0.0) {
            if (WORKGROUP_TALLIES) {
                tally_add(TALLY_UNOCCLUDED, 1u);
            } else {
                atomicAdd(stats[stats_index(pc.bounce)].shadow_unoccluded, 1u);
            }
            film_add(shadow.pixel, shadow.contribution * transmit);
        }
    }
    tally_end();
    if (WORKGROUP_TALLIES && gl_LocalInvocationIndex == 0u && tally[TALLY_UNOCCLUDED] != 0u) {
        atomicAdd(stats[stats_index(pc.bounce)].shadow_unoccluded, tally[TALLY_UNOCCLUDED]);
    }
}
