// The disk (or annulus) in its canonical frame: the plane z = 0, centre at the origin, normal
// +z; src/shape/disk.rs is its CPU twin. a = (radius, hole_radius).
#ifndef LUCH_SHAPE_DISK_GLSL
#define LUCH_SHAPE_DISK_GLSL

#include "crossings.glsl"

void disk_crossings(vec4 params, vec3 o, vec3 d, inout Crossings c) {
    if (d.z == 0.0) {
        return;
    }
    float t = -o.z / d.z;
    vec2 p = o.xy + t * d.xy;
    float r2 = dot(p, p);
    if (r2 <= params.x * params.x && r2 >= params.y * params.y) {
        crossings_push(c, t, 0u);
    }
}

vec3 disk_normal() {
    return vec3(0.0, 0.0, 1.0);
}

#endif
