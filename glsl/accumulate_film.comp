#version 460
// Stage: add this pass's samples into the tile's accumulation. Each pixel of the tile gathers
// the samples of the pixels within the filter's reach (the tile's sample film holds them, its
// margin included) weighted by the filter at their offsets from its centre:
//   accum += (Σ w·L, Σ w)
// The gather order is fixed, so the sums are the same bits for any wave size and tile split.
// The AOV variant adds the pass's costs too and keeps the first pass's first-hit surfaces.
// With the adaptive sampler the tile's film is its lattice, which persists over the levels:
// each level replaces the accumulation by the pixel's value so far (adaptive.glsl).
#include "adaptive.glsl"
#include "film.glsl"
#include "sampling.glsl"

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

#if AOV
// Adds the pass's costs of the pixel's own slot into tile pixel i's totals; its first-hit
// surfaces are the first pass's.
void accumulate_aov(uint i, uint own) {
    AovPixel pass_aov = aov[own];
    AovPixel total = aov_total[i];
    total.cells += pass_aov.cells;
    total.tests += pass_aov.tests;
    total.rays += pass_aov.rays;
    total.shadow_rays += pass_aov.shadow_rays;
    total.intervals += pass_aov.intervals;
    if (pc.sample_index == 0u) {
        total.normal_depth = pass_aov.normal_depth;
        total.albedo = pass_aov.albedo;
    }
    aov_total[i] = total;
}
#endif

void main() {
    int apron = int(pc.apron);
    uint width = pc.tile_width;
    uint stride = gl_NumWorkGroups.x * gl_WorkGroupSize.x;
    for (uint i = gl_GlobalInvocationID.x; i < pc.pixel_count; i += stride) {
        if (frame_uses(SCENE_KINDS_ADAPTIVE)) {
            accum[i] = vec4(adaptive_value(i, pc.sample_index), 1.0);
            continue;
        }
        ivec2 local = ivec2(int(i % width), int(i / width));
        // Decided by a specialization constant, so that only one of the two paths is compiled:
        // the driver would run both under masks.
        if (!frame_uses(SCENE_KINDS_GATHER)) {
            // The box filter within the pixel: each sample of the pixel weighs 1.
            accum[i] = accum_in(i) + vec4(film_read(uint(local.y) * pc.tile_stride + uint(local.x)), 1.0);
#if AOV
            accumulate_aov(i, uint(local.y) * pc.tile_stride + uint(local.x));
#endif
            continue;
        }
        ivec2 pixel = ivec2(pc.tile_x0, pc.tile_y0) + apron + local;
        vec2 centre = vec2(pixel) + 0.5;
        vec4 sum = vec4(0.0);
        for (int dy = -apron; dy <= apron; ++dy) {
            for (int dx = -apron; dx <= apron; ++dx) {
                ivec2 q = pixel + ivec2(dx, dy);
                uint slot = uint(local.y + apron + dy) * pc.tile_stride + uint(local.x + apron + dx);
                vec2 at = vec2(q) + 0.5 + sample_offset(q, pc.sample_index);
                float w = filter_weight(at - centre);
                if (w != 0.0) {
                    sum += vec4(w * film_read(slot), w);
                }
            }
        }
        accum[i] = accum_in(i) + sum;
#if AOV
        accumulate_aov(i, uint(local.y + apron) * pc.tile_stride + uint(local.x + apron));
#endif
    }
}
