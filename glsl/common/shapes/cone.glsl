// The cone frustum in its canonical frame: x² + y² = (r0 + (r1 - r0)·z)², z from 0 (base,
// radius r0) to 1 (cap, radius r1); src/shape/cone.rs is its CPU twin. a = (r0, r1, open).
// Parts: 0 the side, 1 the base cap, 2 the cap.
#ifndef LUCH_SHAPE_CONE_GLSL
#define LUCH_SHAPE_CONE_GLSL

#include "crossings.glsl"
#include "shapes/cylinder.glsl"

void cone_crossings(vec4 params, vec3 o_far, vec3 d, inout Crossings c) {
    // Solved from the point of the line nearest the frustum's centre, which keeps the
    // quadratic's coefficients small for distant origins; t_shift is added back at the end.
    float t_shift = -dot(o_far - vec3(0.0, 0.0, 0.5), d) / dot(d, d);
    vec3 o = o_far + t_shift * d;
    float r0 = params.x;
    float k = params.y - params.x;
    bool open = params.z != 0.0;
    // g(t) = A t² + 2 b t + C, negative inside the (double) cone.
    float rho = r0 + k * o.z;
    float A = dot(d.xy, d.xy) - k * k * d.z * d.z;
    float b = dot(o.xy, d.xy) - rho * k * d.z;
    float C = dot(o.xy, o.xy) - rho * rho;
    float disc = b * b - A * C;
    bool roots = disc >= 0.0 && A != 0.0;
    float s0 = 0.0;
    float s1 = 0.0;
    if (roots) {
        float q = -(b + (b < 0.0 ? -1.0 : 1.0) * sqrt(disc));
        float q0 = q / A;
        float q1 = q == 0.0 ? q0 : C / q;
        s0 = min(q0, q1);
        s1 = max(q0, q1);
    }
    if (open) {
        if (roots) {
            float z0 = o.z + s0 * d.z;
            float z1 = o.z + s1 * d.z;
            if (z0 >= 0.0 && z0 <= 1.0) {
                crossings_push(c, s0 + t_shift, 0u);
            }
            if (z1 >= 0.0 && z1 <= 1.0) {
                crossings_push(c, s1 + t_shift, 0u);
            }
        } else if (A == 0.0 && b != 0.0) {
            float s = -0.5 * C / b;
            float z = o.z + s * d.z;
            if (z >= 0.0 && z <= 1.0) {
                crossings_push(c, s + t_shift, 0u);
            }
        }
        return;
    }
    // Closed: within the slab 0 <= z <= 1 only one nappe exists and the solid is convex, so
    // the line is inside on one interval: the cone's inside clipped to the slab. No ray slips
    // through a rim.
    float z_in, z_out;
    uint in_part, out_part;
    if (!axis_slab(o, d, z_in, z_out, in_part, out_part)) {
        return;
    }
    // The cone's inside along the line: [lo, hi], or its complement (lo, hi) when A < 0.
    float lo = -T_INFINITY;
    float hi = T_INFINITY;
    bool outside_between = false;
    if (A > 0.0) {
        if (!roots) {
            return;
        }
        lo = s0;
        hi = s1;
    } else if (A < 0.0) {
        if (roots) {
            lo = s0;
            hi = s1;
            outside_between = true;
        }
    } else if (b != 0.0) {
        float s = -0.5 * C / b;
        lo = b > 0.0 ? -T_INFINITY : s;
        hi = b > 0.0 ? s : T_INFINITY;
    } else if (C > 0.0) {
        return;
    }
    float t_in, t_out;
    bool side_in, side_out;
    if (outside_between) {
        // Two pieces, (-inf, lo] and [hi, inf): keep the longer part within the slab (the other
        // nappe meets the slab at most in the apex).
        float a_in = z_in;
        float a_out = min(lo, z_out);
        float b_in = max(hi, z_in);
        float b_out = z_out;
        if (a_out - a_in >= b_out - b_in) {
            t_in = a_in;
            t_out = a_out;
            side_in = false;
            side_out = lo <= z_out;
        } else {
            t_in = b_in;
            t_out = b_out;
            side_in = hi >= z_in;
            side_out = false;
        }
    } else {
        t_in = max(lo, z_in);
        t_out = min(hi, z_out);
        side_in = lo >= z_in;
        side_out = hi <= z_out;
    }
    if (t_in <= t_out && t_in > -T_INFINITY && t_out < T_INFINITY) {
        crossings_push(c, t_in + t_shift, side_in ? 0u : in_part);
        crossings_push(c, t_out + t_shift, side_out ? 0u : out_part);
    }
}

vec3 cone_normal(vec4 params, vec3 p, uint part) {
    float k = params.y - params.x;
    return part == 1u ? vec3(0.0, 0.0, -1.0)
                      : (part == 2u ? vec3(0.0, 0.0, 1.0) : unit_or(vec3(p.xy, -(params.x + k * p.z) * k), vec3(0.0, 0.0, sign(k))));
}

#endif
