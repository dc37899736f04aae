#version 460
// Benchmark kernel (`luch bench --suite kernels`): per queued ray, the film's three adds as
// shade and shadow_test make them (film_add), at one pixel per ray as camera rays have: in
// fixed point (uint atomics) or, built with FILM_FLOAT_ATOMICS, float atomics; or, with
// PLAIN_STORES, the three fixed-point words stored without atomics.
#include "film.glsl"

#ifndef PLAIN_STORES
#define PLAIN_STORES 0
#endif

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= counters.ray_count[pc.bounce & 1u]) {
        return;
    }
    RayItem ray = rays_in[i];
    uint pixel = i % max(uint(film.length()) / FILM_CHANNELS, 1u);
    // Positive in every channel, so that no add is skipped.
    vec3 radiance = abs(ray.direction) + vec3(0.25);
#if PLAIN_STORES
    uvec3 q = film_fixed(radiance);
    film[FILM_CHANNELS * pixel + 0] = q.r;
    film[FILM_CHANNELS * pixel + 1] = q.g;
    film[FILM_CHANNELS * pixel + 2] = q.b;
#else
    film_add(pixel, radiance);
#endif
}
