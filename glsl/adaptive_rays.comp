#version 460
// Stage: the camera rays of one level of adaptive supersampling (glsl/common/adaptive.glsl).
// One invocation per tile pixel of the wave: it finds the lattice points the level adds to the
// pixel, zeroes their film slots (so a retraced wave starts them afresh) and queues a camera ray
// for each into the bounce-0 queue, whose size it counts.
#include "adaptive.glsl"
#include "sampling.glsl"

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

uint level;
uint local_pixel;

void queue_point(uvec2 at) {
    uint slot = lattice_slot(local_pixel, at);
    for (uint c = 0u; c < FILM_CHANNELS; ++c) {
#if FILM_FLOAT_ATOMICS
        film[FILM_CHANNELS * slot + c] = 0.0;
#else
        film[FILM_CHANNELS * slot + c] = 0u;
#endif
    }
    uint queued = atomicAdd(counters.ray_count[0], 1u);
    if (queued >= frame.ray_capacity) {
        atomicAdd(stats[stats_index(0u)].dropped, 1u);
        return;
    }
    vec2 film_at = vec2(tile_pixel(local_pixel)) + vec2(at) / float(lattice_steps());
    vec2 lens = frame_uses(SCENE_KINDS_LENS) && frame.lens_filter.x > 0.0 ? sample_random4(slot, 0u, DIM_LENS).xy : vec2(0.0);
    RayItem ray;
    camera_ray(film_at, lens, ray.origin, ray.direction);
    ray.pixel = slot;
    ray.depth = 0u;
    ray.weight = vec3(1.0);
    ray.tmax = T_INFINITY;
    rays_in[queued] = ray;
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.pixel_count) {
        return;
    }
    level = pc.sample_index;
    local_pixel = pc.first_pixel + i;
    uint masks = split_masks(local_pixel, level);
    if (level > 0u && masks == 0u) {
        // Nothing of the pixel split: most pixels of most levels.
        return;
    }
    uint count = adaptive_points(local_pixel, masks, level);
    for (uint j = 0u; j < count; ++j) {
        queue_point(uvec2(points[j] & 0xffu, points[j] >> 8u));
    }
}
