// Where this pass's sample of a pixel lies, and the thin-lens camera ray through it.
// src/sampling/mod.rs is the CPU twin of the sample positions.
#ifndef LUCH_SAMPLING_GLSL
#define LUCH_SAMPLING_GLSL

#include "random.glsl"
#include "scene_kinds.glsl"

// Offset from the pixel's centre, in pixels within [-1/2, 1/2)², of sample `s` of the N×N
// samples of the pixel at `pixel`: grid strata centres, one uniform point per stratum
// (jittered), or uniform over the pixel (random).
vec2 sample_offset(ivec2 pixel, uint s) {
    uint n = frame.sampling.y;
    uint kind = frame.sampling.z;
    vec2 stratum = vec2(float(s % n), float(s / n));
    vec2 u = vec2(0.5);
    if (frame_uses(SCENE_KINDS_JITTER) && kind != SAMPLER_GRID) {
        u = random4(uvec2(pixel), s, 0u, DIM_PIXEL).xy;
    }
    if (kind == SAMPLER_RANDOM) {
        return u - 0.5;
    }
    return (stratum + u) / float(n) - 0.5;
}

// A point of the unit disk from two uniform numbers, area-preserving (Shirley & Chiu 1997).
vec2 concentric_disk(vec2 u) {
    vec2 p = 2.0 * u - 1.0;
    if (p.x == 0.0 && p.y == 0.0) {
        return vec2(0.0);
    }
    float r;
    float phi;
    if (abs(p.x) > abs(p.y)) {
        r = p.x;
        phi = 0.78539816 * (p.y / p.x);
    } else {
        r = p.y;
        phi = 1.57079633 - 0.78539816 * (p.x / p.y);
    }
    return r * vec2(cos(phi), sin(phi));
}

// The camera ray through image point `film` (pixels, (0, 0) the image's top-left corner). With
// a lens (frame.lens_filter.x > 0) it starts at a point of the lens drawn from `lens` and passes
// through the point the pinhole ray meets on the plane in focus.
void camera_ray(vec2 film, vec2 lens, out vec3 origin, out vec3 dir) {
    float sx = (2.0 * film.x / float(frame.width) - 1.0) * frame.camera_forward.w;
    float sy = (1.0 - 2.0 * film.y / float(frame.height)) * frame.camera_right.w;
    dir = normalize(frame.camera_forward.xyz + sx * frame.camera_right.xyz + sy * frame.camera_up.xyz);
    origin = frame.camera_origin.xyz;
    float aperture = frame.lens_filter.x;
    if (frame_uses(SCENE_KINDS_LENS) && aperture > 0.0) {
        float focus = frame.lens_filter.y;
        vec3 in_focus = origin + dir * (focus / dot(dir, frame.camera_forward.xyz));
        vec2 d = aperture * concentric_disk(lens);
        origin += d.x * frame.camera_right.xyz + d.y * frame.camera_up.xyz;
        dir = normalize(in_focus - origin);
    }
}

// One axis of a reconstruction filter of radius r at offset x (pixels).
float filter_1d(uint kind, float x, float r) {
    x = abs(x);
    if (x > r) {
        return 0.0;
    }
    if (kind == FILTER_TENT) {
        return 1.0 - x / r;
    }
    if (kind == FILTER_GAUSSIAN) {
        // pbrt's truncated Gaussian, sigma = r / 3, shifted to reach zero at the radius.
        float s = r / 3.0;
        float k = -0.5 / (s * s);
        return max(exp(k * x * x) - exp(k * r * r), 0.0);
    }
    if (kind == FILTER_MITCHELL) {
        // Mitchell & Netravali 1988, B = C = 1/3, stretched over [-r, r].
        float t = 2.0 * x / r;
        const float B = 1.0 / 3.0;
        const float C = 1.0 / 3.0;
        float t2 = t * t;
        float t3 = t2 * t;
        if (t < 1.0) {
            return ((12.0 - 9.0 * B - 6.0 * C) * t3 + (-18.0 + 12.0 * B + 6.0 * C) * t2 + (6.0 - 2.0 * B)) / 6.0;
        }
        return ((-B - 6.0 * C) * t3 + (6.0 * B + 30.0 * C) * t2 + (-12.0 * B - 48.0 * C) * t + (8.0 * B + 24.0 * C)) / 6.0;
    }
    return 1.0;  // FILTER_BOX
}

// The weight of a sample at offset d (pixels) from a pixel's centre: a separable filter.
float filter_weight(vec2 d) {
    uint kind = frame.sampling.w;
    float r = frame.lens_filter.z;
    if (!frame_uses(SCENE_KINDS_FILTER)) {
        // The box filter.
        return abs(d.x) <= r && abs(d.y) <= r ? 1.0 : 0.0;
    }
    return filter_1d(kind, d.x, r) * filter_1d(kind, d.y, r);
}

#endif
