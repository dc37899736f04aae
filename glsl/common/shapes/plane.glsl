// The plane n·p = offset; src/shape/plane.rs is its CPU twin. a = (unit normal, offset), in
// world space.
#ifndef LUCH_SHAPE_PLANE_GLSL
#define LUCH_SHAPE_PLANE_GLSL

#include "crossings.glsl"

void plane_crossings(vec4 plane, vec3 o, vec3 d, inout Crossings c) {
    float denom = dot(plane.xyz, d);
    if (denom != 0.0) {
        crossings_push(c, (plane.w - dot(plane.xyz, o)) / denom, 0u);
    }
}

vec3 plane_normal(vec4 plane) {
    return plane.xyz;
}

#endif
