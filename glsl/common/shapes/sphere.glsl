// The sphere; src/shape/sphere.rs is its CPU twin. a = (center, radius).
#ifndef LUCH_SHAPE_SPHERE_GLSL
#define LUCH_SHAPE_SPHERE_GLSL

#include "crossings.glsl"

// Both roots of |o + t·d - c|² = r² (t0 <= t1), or false when the ray misses.
// Uses the stable form of the quadratic (Numerical Recipes §5.6) so near-tangent and distant
// spheres keep their precision.
bool sphere_roots(vec3 o, vec3 d, vec4 sphere, out float t0, out float t1) {
    vec3 oc = o - sphere.xyz;
    float a = dot(d, d);
    float b = dot(oc, d);
    // c computed as |oc|² - r² loses precision far away; subtracting the projection on d first
    // (Hearn & Baker / Ray Tracing Gems ch. 7) keeps the discriminant accurate.
    vec3 perp = oc - (b / a) * d;
    float disc = sphere.w * sphere.w - dot(perp, perp);
    if (disc < 0.0) {
        return false;
    }
    float c = dot(oc, oc) - sphere.w * sphere.w;
    float q = -b - sign(b) * sqrt(a * disc);
    if (b == 0.0) {
        q = -sqrt(a * disc);
    }
    float r0 = c / q;
    float r1 = q / a;
    t0 = min(r0, r1);
    t1 = max(r0, r1);
    return true;
}

void sphere_crossings(vec4 sphere, vec3 o, vec3 d, inout Crossings c) {
    float t0, t1;
    if (sphere_roots(o, d, sphere, t0, t1)) {
        c.t.xy = vec2(t0, t1);
        c.count = 2u;
    }
}

vec3 sphere_normal(vec4 sphere, vec3 p) {
    return (p - sphere.xyz) / sphere.w;
}

#endif
