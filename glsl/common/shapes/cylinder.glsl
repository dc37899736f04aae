// The cylinder in its canonical frame: x² + y² = r², z from 0 (base) to 1 (cap); src/shape/
// cylinder.rs is its CPU twin. a = (radius, open). Parts: 0 the side, 1 the base cap, 2 the cap.
#ifndef LUCH_SHAPE_CYLINDER_GLSL
#define LUCH_SHAPE_CYLINDER_GLSL

#include "crossings.glsl"

// The slab 0 <= z <= 1 of a cylinder's or cone's canonical frame along the line: where the line
// enters and leaves it, through the base (part 1) or cap (part 2); false when a line parallel to
// it lies outside (a parallel line inside has the whole line).
bool axis_slab(vec3 o, vec3 d, out float z_in, out float z_out, out uint in_part, out uint out_part) {
    z_in = -T_INFINITY;
    z_out = T_INFINITY;
    in_part = 0u;
    out_part = 0u;
    if (d.z != 0.0) {
        float ta = -o.z / d.z;
        float tb = (1.0 - o.z) / d.z;
        bool rising = d.z > 0.0;
        z_in = rising ? ta : tb;
        z_out = rising ? tb : ta;
        in_part = rising ? 1u : 2u;
        out_part = rising ? 2u : 1u;
        return true;
    }
    return o.z >= 0.0 && o.z <= 1.0;
}

// Where the line crosses the infinite cylinder x² + y² = r² (s0 <= s1); false when it misses
// or runs parallel to the axis. The discriminant is written as a·r² - (o × d)_z², which keeps
// its precision for distant origins.
bool cylinder_side_roots(vec3 o, vec3 d, float r, out float s0, out float s1) {
    s0 = 0.0;
    s1 = 0.0;
    float a = dot(d.xy, d.xy);
    if (a == 0.0) {
        return false;
    }
    float b = dot(o.xy, d.xy);
    float cross_z = o.x * d.y - o.y * d.x;
    float disc = a * r * r - cross_z * cross_z;
    if (disc < 0.0) {
        return false;
    }
    float c = dot(o.xy, o.xy) - r * r;
    float q = -(b + (b < 0.0 ? -1.0 : 1.0) * sqrt(disc));
    float r0 = q / a;
    float r1 = q == 0.0 ? r0 : c / q;
    s0 = min(r0, r1);
    s1 = max(r0, r1);
    return true;
}

void cylinder_crossings(vec4 params, vec3 o, vec3 d, inout Crossings c) {
    float r = params.x;
    bool open = params.y != 0.0;
    float s0, s1;
    bool side = cylinder_side_roots(o, d, r, s0, s1);
    if (open) {
        if (side) {
            float z0 = o.z + s0 * d.z;
            float z1 = o.z + s1 * d.z;
            if (z0 >= 0.0 && z0 <= 1.0) {
                crossings_push(c, s0, 0u);
            }
            if (z1 >= 0.0 && z1 <= 1.0) {
                crossings_push(c, s1, 0u);
            }
        }
        return;
    }
    // Closed: the solid is the infinite cylinder's inside within the slab 0 <= z <= 1, so the
    // line is inside where both intervals overlap — no ray slips through a rim.
    if (!side) {
        if (dot(d.xy, d.xy) != 0.0 || dot(o.xy, o.xy) > r * r) {
            return;
        }
        s0 = -T_INFINITY;  // parallel to the axis and inside the side
        s1 = T_INFINITY;
    }
    float z_in, z_out;
    uint in_part, out_part;
    if (!axis_slab(o, d, z_in, z_out, in_part, out_part)) {
        return;
    }
    float t_in = max(s0, z_in);
    float t_out = min(s1, z_out);
    if (t_in <= t_out && t_in > -T_INFINITY && t_out < T_INFINITY) {
        crossings_push(c, t_in, s0 >= z_in ? 0u : in_part);
        crossings_push(c, t_out, s1 <= z_out ? 0u : out_part);
    }
}

vec3 cylinder_normal(vec3 p, uint part) {
    return part == 1u ? vec3(0.0, 0.0, -1.0) : (part == 2u ? vec3(0.0, 0.0, 1.0) : unit_or(vec3(p.xy, 0.0), vec3(1.0, 0.0, 0.0)));
}

#endif
