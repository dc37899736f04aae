// The axis-aligned box [min, max] of object space; src/shape/cuboid.rs is its CPU twin.
// a = min, b = max. Parts: 2·axis for the face at min[axis], 2·axis + 1 for the face at max.
#ifndef LUCH_SHAPE_BOX_GLSL
#define LUCH_SHAPE_BOX_GLSL

#include "crossings.glsl"

// The slab test (Kay & Kajiya 1986). Entry and exit are the largest slab entry and the
// smallest slab exit, so a ray through an edge or a corner is inside every slab at once and
// cannot slip between two faces.
void box_crossings(vec4 lo, vec4 hi, vec3 o, vec3 d, inout Crossings c) {
    float t_near = -T_INFINITY;
    float t_far = T_INFINITY;
    uint near_part = 0u;
    uint far_part = 0u;
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.0) {
            if (o[a] < lo[a] || o[a] > hi[a]) {
                return;
            }
            continue;
        }
        bool rising = d[a] > 0.0;
        float t_lo = (lo[a] - o[a]) / d[a];
        float t_hi = (hi[a] - o[a]) / d[a];
        float enter = rising ? t_lo : t_hi;
        float leave = rising ? t_hi : t_lo;
        if (enter > t_near) {
            t_near = enter;
            near_part = 2u * uint(a) + (rising ? 0u : 1u);
        }
        if (leave < t_far) {
            t_far = leave;
            far_part = 2u * uint(a) + (rising ? 1u : 0u);
        }
    }
    if (t_near <= t_far && t_near > -T_INFINITY && t_far < T_INFINITY) {
        crossings_push(c, t_near, near_part);
        crossings_push(c, t_far, far_part);
    }
}

vec3 box_normal(uint part) {
    vec3 n = vec3(equal(uvec3(part / 2u), uvec3(0u, 1u, 2u)));
    return (part % 2u == 0u) ? -n : n;
}

#endif
