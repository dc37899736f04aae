// Film accumulation. Many rays add to one pixel, so adds are atomic: either float atomics
// (VK_EXT_shader_atomic_float) or fixed point in uint, which any device has and which sums
// in any order to the same bits.
#ifndef LUCH_FILM_GLSL
#define LUCH_FILM_GLSL

#include "bindings.glsl"

#if FILM_FLOAT_ATOMICS
#extension GL_EXT_shader_atomic_float : require
#endif

// The fixed-point film's words for a radiance (negative channels add nothing).
uvec3 film_fixed(vec3 radiance) {
    radiance = max(radiance, vec3(0.0));
    return uvec3(min(radiance, vec3(float(FILM_FIXED_MAX_CONTRIBUTION))) * float(FILM_FIXED_SCALE) + 0.5);
}

void film_add(uint pixel, vec3 radiance) {
#if FILM_FLOAT_ATOMICS
    radiance = max(radiance, vec3(0.0));
    if (radiance.r > 0.0) atomicAdd(film[FILM_CHANNELS * pixel + 0], radiance.r);
    if (radiance.g > 0.0) atomicAdd(film[FILM_CHANNELS * pixel + 1], radiance.g);
    if (radiance.b > 0.0) atomicAdd(film[FILM_CHANNELS * pixel + 2], radiance.b);
#else
    uvec3 q = film_fixed(radiance);
    if (q.r != 0u) atomicAdd(film[FILM_CHANNELS * pixel + 0], q.r);
    if (q.g != 0u) atomicAdd(film[FILM_CHANNELS * pixel + 1], q.g);
    if (q.b != 0u) atomicAdd(film[FILM_CHANNELS * pixel + 2], q.b);
#endif
}

vec3 film_read(uint pixel) {
    uvec3 w = uvec3(film_word(pixel, 0u), film_word(pixel, 1u), film_word(pixel, 2u));
#if FILM_FLOAT_ATOMICS
    return uintBitsToFloat(w);
#else
    return vec3(w) / float(FILM_FIXED_SCALE);
#endif
}

#endif
