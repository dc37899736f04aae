// The quadric A x² + B y² + C z² + D xy + E xz + F yz + G x + H y + I z + J = 0 clipped to the
// box [min, max]; src/shape/quadric.rs is its CPU twin. a = (A, B, C, D), b = (E, F, G, H),
// c = (I, J, min.x, min.y), d = (min.z, max.x, max.y, max.z).
#ifndef LUCH_SHAPE_QUADRIC_GLSL
#define LUCH_SHAPE_QUADRIC_GLSL

#include "crossings.glsl"

// f(o + t·d) = qa t² + 2 qb t + qc
void quadric_line(vec4 pa, vec4 pb, vec4 pc, vec3 o, vec3 d, out float qa, out float qb, out float qc) {
    float A = pa.x, B = pa.y, C = pa.z, D = pa.w;
    float E = pb.x, F = pb.y, G = pb.z, H = pb.w;
    float I = pc.x, J = pc.y;
    qa = A * d.x * d.x + B * d.y * d.y + C * d.z * d.z + D * d.x * d.y + E * d.x * d.z + F * d.y * d.z;
    qb = A * o.x * d.x + B * o.y * d.y + C * o.z * d.z + 0.5 * (D * (o.x * d.y + o.y * d.x) + E * (o.x * d.z + o.z * d.x) +
                                                                    F * (o.y * d.z + o.z * d.y) + G * d.x + H * d.y + I * d.z);
    qc = A * o.x * o.x + B * o.y * o.y + C * o.z * o.z + D * o.x * o.y + E * o.x * o.z + F * o.y * o.z + G * o.x + H * o.y +
               I * o.z + J;
}

// Whether f < 0 holds at the line's far negative end (t → −∞): for a CSG leaf, whose inside
// {f < 0} may be unbounded.
bool quadric_inside_first(vec4 pa, vec4 pb, vec4 pc, vec3 o, vec3 d) {
    float qa, qb, qc;
    quadric_line(pa, pb, pc, o, d, qa, qb, qc);
    return qa != 0.0 ? qa < 0.0 : (qb != 0.0 ? qb > 0.0 : qc < 0.0);
}

void quadric_crossings(vec4 pa, vec4 pb, vec4 pc, vec4 pd, vec3 o, vec3 d, inout Crossings c) {
    vec3 lo = vec3(pc.zw, pd.x);
    vec3 hi = pd.yzw;
    float qa, qb, qc;
    quadric_line(pa, pb, pc, o, d, qa, qb, qc);
    float t0, t1;
    uint n = 0u;
    if (qa == 0.0) {
        if (qb == 0.0) {
            return;
        }
        t0 = -0.5 * qc / qb;
        t1 = t0;
        n = 1u;
    } else {
        float disc = qb * qb - qa * qc;
        if (disc < 0.0) {
            return;
        }
        float q = -(qb + (qb < 0.0 ? -1.0 : 1.0) * sqrt(disc));
        float r0 = q / qa;
        float r1 = q == 0.0 ? r0 : qc / q;
        t0 = min(r0, r1);
        t1 = max(r0, r1);
        n = 2u;
    }
    vec3 p0 = o + t0 * d;
    if (all(greaterThanEqual(p0, lo)) && all(lessThanEqual(p0, hi))) {
        crossings_push(c, t0, 0u);
    }
    vec3 p1 = o + t1 * d;
    if (n == 2u && all(greaterThanEqual(p1, lo)) && all(lessThanEqual(p1, hi))) {
        crossings_push(c, t1, 0u);
    }
}

vec3 quadric_normal(vec4 pa, vec4 pb, vec4 pc, vec3 p) {
    float A = pa.x, B = pa.y, C = pa.z, D = pa.w;
    float E = pb.x, F = pb.y, G = pb.z, H = pb.w;
    float I = pc.x;
    return unit_or(vec3(2.0 * A * p.x + D * p.y + E * p.z + G, 2.0 * B * p.y + D * p.x + F * p.z + H, 2.0 * C * p.z + E * p.x + F * p.y + I),
                   vec3(0.0, 1.0, 0.0));
}

#endif
