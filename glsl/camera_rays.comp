#version 460
// Stage: generate camera rays. One ray per sample slot of the wave, through this pass's sample
// of the slot's pixel (glsl/common/sampling.glsl), into the bounce-0 ray queue (the host sets
// its size to the wave's slot count).
#include "sampling.glsl"

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.pixel_count) {
        return;
    }
    uint slot = pc.first_pixel + i;
    ivec2 pixel = slot_pixel(slot);
    // Pixel (0, 0) is the top-left corner of the image.
    vec2 film = vec2(pixel) + 0.5 + sample_offset(pixel, pc.sample_index);
    vec2 lens = frame_uses(SCENE_KINDS_LENS) && frame.lens_filter.x > 0.0 ? sample_random4(slot, 0u, DIM_LENS).xy : vec2(0.0);
    RayItem ray;
    camera_ray(film, lens, ray.origin, ray.direction);
    ray.pixel = slot;
    ray.depth = 0u;
    ray.weight = vec3(1.0);
    ray.tmax = T_INFINITY;
    rays_in[i] = ray;
}
