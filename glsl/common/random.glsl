// Counter-based random numbers: every number is a hash of (sample key, sample, bounce,
// dimension, seed), so nothing is stored per ray and an image depends only on its seed — not on
// the device, the wave size or the tile split. The hash is pcg4d (Jarzynski & Olano 2020, "Hash
// Functions for GPU Rendering"), applied twice; src/sampling/mod.rs is its CPU twin.
#ifndef LUCH_RANDOM_GLSL
#define LUCH_RANDOM_GLSL

#include "bindings.glsl"
#include "scene_kinds.glsl"

uvec4 pcg4d(uvec4 v) {
    v = v * 1664525u + 1013904223u;
    v.x += v.y * v.w;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v.w += v.y * v.z;
    v ^= v >> 16u;
    v.x += v.y * v.w;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v.w += v.y * v.z;
    return v;
}

// Four numbers uniform in [0, 1) (24 bits each) for sample `sample_index` of the sample keyed `key`.
vec4 random4(uvec2 key, uint sample_index, uint bounce, uint dim) {
    uvec4 v = pcg4d(uvec4(key, sample_index, frame.sampling.x));
    v.x ^= (bounce << 16u) | dim;
    v = pcg4d(v);
    return vec4(v >> 8u) * (1.0 / 16777216.0);
}

// The image pixel of sample slot `slot` of the wave's tile (it may lie in the tile's filter
// margin, outside the image).
ivec2 slot_pixel(uint slot) {
    return ivec2(pc.tile_x0 + int(slot % pc.tile_stride), pc.tile_y0 + int(slot / pc.tile_stride));
}

// The adaptive sampler's lattice: each pixel of a tile has (2^depth + 1)² sample slots, the
// points (i, j) / 2^depth of the pixel from its top-left corner (glsl/common/adaptive.glsl).
uint lattice_steps() { return 1u << frame.sampling.y; }
uint lattice_side() { return lattice_steps() + 1u; }
uint lattice_points() { return lattice_side() * lattice_side(); }

// The image pixel of tile pixel `local` (row-major in the tile, no margin).
ivec2 tile_pixel(uint local) {
    return ivec2(pc.tile_x0 + int(local % pc.tile_width), pc.tile_y0 + int(local / pc.tile_width));
}

// What a slot's random numbers are keyed by: its pixel, or for the adaptive sampler its point
// of the image-wide lattice (so a point shared by neighbouring pixels draws the same numbers).
uvec2 sample_key(uint slot) {
    if (frame_uses(SCENE_KINDS_ADAPTIVE)) {
        uint point = slot % lattice_points();
        ivec2 pixel = tile_pixel(slot / lattice_points());
        uvec2 at = uvec2(point % lattice_side(), point / lattice_side());
        return uvec2(pixel) * lattice_steps() + at;
    }
    return uvec2(slot_pixel(slot));
}

// Random numbers of the sample a ray of slot `slot` belongs to: this pass's sample of its pixel,
// or its adaptive lattice point (the same at every level).
vec4 sample_random4(uint slot, uint bounce, uint dim) {
    uint sample_index = frame_uses(SCENE_KINDS_ADAPTIVE) ? 0u : pc.sample_index;
    return random4(sample_key(slot), sample_index, bounce, dim);
}

// The time of the slot's sample within the shutter; the whole path shares it.
float sample_time(uint slot) {
    float open = frame.shutter.x;
    float close = frame.shutter.y;
    return close > open ? mix(open, close, sample_random4(slot, 0u, DIM_TIME).x) : open;
}

#endif
