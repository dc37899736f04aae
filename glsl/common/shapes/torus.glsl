// The torus in its canonical frame: major radius 1 around the y axis in the xz plane, minor
// radius a.x; src/shape/torus.rs is its CPU twin.
#ifndef LUCH_SHAPE_TORUS_GLSL
#define LUCH_SHAPE_TORUS_GLSL

#include "crossings.glsl"
#include "shapes/poly.glsl"

// (|p|² + 1 - r²)² - 4(x² + z²) = 0 along the line, solved on the chord of the bounding sphere
// from its entry point along the unit direction: small coefficients, so f32 holds the roots.
void torus_crossings(vec4 params, vec3 o, vec3 d, inout Crossings c) {
    float r = params.x;
    float len = length(d);
    vec3 u = d / len;
    float bound = (1.0 + r) * 1.001;
    float mid = -dot(o, u);
    vec3 closest = o + mid * u;
    float perp2 = dot(closest, closest);
    if (!(perp2 < bound * bound)) {
        return;
    }
    float half_chord = sqrt(bound * bound - perp2);
    float s0 = mid - half_chord;
    vec3 p = o + s0 * u;
    float m = dot(p, u);
    float k = dot(p, p) + 1.0 - r * r;
    vec4 coefficients = vec4(k * k - 4.0 * (p.x * p.x + p.z * p.z),
                             4.0 * m * k - 8.0 * (p.x * u.x + p.z * u.z),
                             4.0 * m * m + 2.0 * k - 4.0 * (u.x * u.x + u.z * u.z),
                             4.0 * m);
    Crossings s = crossings_none();
    quartic_roots(coefficients, 0.0, 2.0 * half_chord, s);
    c.count = s.count;
    c.t = mix(vec4(T_INFINITY), (vec4(s0) + s.t) / len, lessThan(uvec4(0u, 1u, 2u, 3u), uvec4(s.count)));
}

vec3 torus_normal(vec4 params, vec3 p) {
    float r = params.x;
    float k = dot(p, p) + 1.0 - r * r;
    return unit_or(k * p - 2.0 * vec3(p.x, 0.0, p.z), vec3(0.0, 1.0, 0.0));
}

#endif
