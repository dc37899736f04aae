// Points of area lights; src/sampling/light.rs is the CPU twin.
// Light l's shadow sample k takes two numbers from dimension DIM_LIGHT + l * MAX_LIGHT_SAMPLES + k.
// The first strata_x * strata_y samples are jittered over that grid of the unit square, the rest
// uniform over it; the square is mapped onto the shape area-preservingly, so each sample stands
// for an equal share of the light, or for a sphere onto the cap the shading point sees.
#ifndef LUCH_LIGHTS_GLSL
#define LUCH_LIGHTS_GLSL

#include "lobes.glsl"
#include "sampling.glsl"

// The point of the sphere (c, radius) that p sees in a direction uniform in solid angle over the
// cone the sphere subtends (Shirley et al. 1996; pbrt's Sphere::Sample). Inside the sphere: a
// uniform point of the whole surface.
vec3 sphere_cap_point(vec3 c, float radius, vec3 p, vec2 u) {
    vec3 wc = c - p;
    float dc2 = dot(wc, wc);
    float r2 = radius * radius;
    float phi = 6.28318531 * u.y;
    if (dc2 <= r2) {
        float z = 1.0 - 2.0 * u.x;
        float s = sqrt(max(1.0 - z * z, 0.0));
        return c + radius * vec3(s * cos(phi), s * sin(phi), z);
    }
    float dc = sqrt(dc2);
    float sin2_max = r2 / dc2;
    float cos_max = sqrt(max(1.0 - sin2_max, 0.0));
    // 1 - cos(theta), accurate for small cones: 1 - cos(theta_max) = sin^2 / (1 + cos).
    float x = u.x * (sin2_max / (1.0 + cos_max));
    float cos_t = 1.0 - x;
    float sin2_t = max(x * (2.0 - x), 0.0);
    float sin_t = sqrt(sin2_t);
    float ds = dc * cos_t - sqrt(max(r2 - dc2 * sin2_t, 0.0));
    vec3 w = wc / dc;
    vec3 t1;
    vec3 t2;
    orthonormal_basis(w, t1, t2);
    vec3 dir = (sin_t * cos(phi)) * t1 + (sin_t * sin(phi)) * t2 + cos_t * w;
    return p + ds * dir;
}

// Where shadow sample k of light l goes from shading point p, for the sample keyed by
// (slot, bounce). A point light is its position.
vec3 light_sample_point(GpuLight light, uint l, uint k, vec3 p, uint slot, uint bounce) {
    if (!frame_uses(SCENE_KINDS_AREA_LIGHTS) || light.shape == LIGHT_POINT) {
        return light.position.xyz;
    }
    vec2 u = sample_random4(slot, bounce, DIM_LIGHT + l * MAX_LIGHT_SAMPLES + k).xy;
    uint sx = light.strata_x;
    uint sy = light.strata_y;
    if (k < sx * sy) {
        u = (vec2(float(k % sx), float(k / sx)) + u) / vec2(float(sx), float(sy));
    }
    switch (light.shape) {
    case LIGHT_RECTANGLE:
        return light.position.xyz + (u.x - 0.5) * light.axis_u.xyz + (u.y - 0.5) * light.axis_v.xyz;
    case LIGHT_DISK: {
        vec2 d = concentric_disk(u);
        return light.position.xyz + d.x * light.axis_u.xyz + d.y * light.axis_v.xyz;
    }
    case LIGHT_SPHERE:
        return sphere_cap_point(light.position.xyz, light.axis_u.w, p, u);
    }
    return light.position.xyz;
}

#endif
