// The blob: the iso-surface F(p) = threshold of F(p) = Σ strength·(1 − |p − c|²/r²)² over the
// components within reach (POV-Ray 3.7's field), inside where F > threshold; src/shape/blob.rs
// is its CPU twin. The blob's record: a = (threshold, first component record, component count,
// 0); each component's record: a = (center, radius), b = (strength, 1/radius², 0, 0).
//
// Along a line, each component reaches over the interval where the line is within its radius,
// and on each piece between consecutive interval ends F is one quartic in t. The crossings are
// found piece by piece, in increasing t, by the same derivative bracketing as poly.glsl (Yuksel
// 2022) on the piece's quartic, which need not be monic: strengths of opposite signs can cancel
// its leading coefficient.
#ifndef LUCH_SHAPE_BLOB_GLSL
#define LUCH_SHAPE_BLOB_GLSL

#include "bindings.glsl"
#include "shapes/sphere.glsl"

// p(x) = k.x + k.y x + k.z x² + k.w x³ + k4 x⁴ and its first two derivatives.
float blob_poly(vec4 k, float k4, float x) {
    return (((k4 * x + k.w) * x + k.z) * x + k.y) * x + k.x;
}

float blob_poly_slope(vec4 k, float k4, float x) {
    return ((4.0 * k4 * x + 3.0 * k.w) * x + 2.0 * k.z) * x + k.y;
}

float blob_poly_curvature(vec4 k, float k4, float x) {
    return (12.0 * k4 * x + 6.0 * k.w) * x + 2.0 * k.z;
}

// The root in [lo, hi] of p (or of p' with `slope`), monotonic there, whose sign at lo is
// `positive_lo` and differs at hi: Newton steps kept inside the bracket by bisection.
float blob_monotonic_root(vec4 k, float k4, bool slope, float lo, float hi, bool positive_lo) {
    float x = 0.5 * (lo + hi);
    for (int i = 0; i < 40; ++i) {
        float f = slope ? blob_poly_slope(k, k4, x) : blob_poly(k, k4, x);
        float df = slope ? blob_poly_curvature(k, k4, x) : blob_poly_slope(k, k4, x);
        if (f == 0.0) {
            break;
        }
        if ((f > 0.0) == positive_lo) {
            lo = x;
        } else {
            hi = x;
        }
        float next = x - f / df;
        if (!(next > lo && next < hi)) {
            next = 0.5 * (lo + hi);
        }
        if (next == x || hi - lo <= 0.0) {
            break;
        }
        x = next;
    }
    return x;
}

// The first x in (0, len] where p's sign differs from `positive` (its known sign just after
// 0, which is taken over evaluating p(0): 0 may be a crossing just found).
bool blob_poly_first_change(vec4 k, float k4, float len, bool positive, out float x) {
    x = 0.0;
    // Critical points of p': the roots of p'' = 12 k4 x² + 6 k.w x + 2 k.z. Both lists of ends
    // are vectors (crossings.glsl's lane_at).
    vec4 ends1 = vec4(0.0);
    uint n1 = 1u;
    float qa = 12.0 * k4, qb = 6.0 * k.w, qc = 2.0 * k.z;
    if (qa != 0.0) {
        float disc = qb * qb - 4.0 * qa * qc;
        if (disc > 0.0) {
            float q = -0.5 * (qb + (qb < 0.0 ? -1.0 : 1.0) * sqrt(disc));
            float r0 = q / qa;
            float r1 = q == 0.0 ? r0 : qc / q;
            float a = min(r0, r1), b = max(r0, r1);
            if (a > 0.0 && a < len) ends1 = lane_with(ends1, n1++, a);
            if (b > 0.0 && b < len) ends1 = lane_with(ends1, n1++, b);
        }
    } else if (qb != 0.0) {
        float r = -qc / qb;
        if (r > 0.0 && r < len) ends1 = lane_with(ends1, n1++, r);
    }
    ends1 = lane_with(ends1, n1++, len);
    // Critical points of p: the roots of p' between consecutive ends. The list starts at 0;
    // `ends2` holds the rest (at most three roots and len).
    vec4 ends2 = vec4(len);
    uint n2 = 1u;
    // Both lists hold two ends at least, so these loops test at their end (do-whiles: llvmpipe
    // leaves a loop at the end of a pass once no lane is left in it, so a test at the top costs
    // one more pass with every lane masked off).
    uint i = 0u;
    do {
        float fa = blob_poly_slope(k, k4, lane_at(ends1, i));
        float fb = blob_poly_slope(k, k4, lane_at(ends1, i + 1u));
        if ((fa > 0.0) != (fb > 0.0)) {
            ends2 = lane_with(ends2, n2++ - 1u,
                              blob_monotonic_root(k, k4, true, lane_at(ends1, i), lane_at(ends1, i + 1u), fa > 0.0));
        }
    } while (++i + 1u < n1);
    ends2 = lane_with(ends2, n2++ - 1u, len);
    // The first piece whose ends differ in sign holds the crossing; its root is found once,
    // after the scan, so that the root's loop is not run under a mask at every piece.
    bool sign_a = positive;
    bool found = false;
    float a = 0.0;
    float b = 0.0;
    i = 0u;
    do {
        b = lane_at(ends2, i);
        bool sign_b = blob_poly(k, k4, b) > 0.0;
        if (sign_b != sign_a) {
            found = true;
            break;
        }
        sign_a = sign_b;
        a = b;
    } while (++i + 1u < n2);
    if (!found) {
        return false;
    }
    x = blob_monotonic_root(k, k4, false, a, b, sign_a);
    return x > 0.0;
}

float blob_field(uint index, vec3 p) {
    uint first = floatBitsToUint(object_at(index).a.y);
    uint count = floatBitsToUint(object_at(index).a.z);
    float f = 0.0;
    // A blob has a component at least (the scene's rule): the loops over them test at their end.
    uint j = 0u;
    do {
        vec4 c = object_at(first + j).a;
        vec2 s = object_at(first + j).b.xy;
        vec3 v = p - c.xyz;
        float q = 1.0 - dot(v, v) * s.y;
        if (q > 0.0) {
            f += s.x * q * q;
        }
    } while (++j < count);
    return f;
}

bool blob_inside(uint index, vec3 p) {
    return blob_field(index, p) > object_at(index).a.x;
}

// Whether p may take the sign other than `positive` somewhere in [0, len]: false only where
// every Bernstein coefficient of p on [0, len] (whose convex hull bounds p there) has the sign
// `positive` with a margin, 1e-4 of the coefficients' sum of magnitudes, far above what f32
// Horner steps can get wrong, so that blob_poly_first_change finds no change where this is
// false. NaN coefficients may cross.
bool blob_piece_may_change(vec4 k, float k4, float len, bool positive) {
    float l2 = len * len;
    vec4 c = k * vec4(1.0, len, l2, l2 * len);
    float c4 = k4 * l2 * l2;
    float b0 = c.x;
    float b1 = c.x + 0.25 * c.y;
    float b2 = c.x + 0.5 * c.y + c.z * (1.0 / 6.0);
    float b3 = c.x + 0.75 * c.y + 0.5 * c.z + 0.25 * c.w;
    float b4 = c.x + c.y + c.z + c.w + c4;
    float margin = 1e-4 * (abs(c.x) + abs(c.y) + abs(c.z) + abs(c.w) + abs(c4));
    if (positive) {
        return !(min(min(min(b0, b1), min(b2, b3)), b4) > margin);
    }
    return !(max(max(max(b0, b1), max(b2, b3)), b4) < -margin);
}

// The first crossing with lo < t < hi of the line o + t·d, given whether the line is inside at
// lo: the first piece's sign change away from that state. The pieces that cannot hold one
// (blob_piece_may_change) are passed over in an inner loop, so that the root search runs once
// per piece that may hold a crossing, not under a mask at every piece a lane passes.
bool blob_next(uint index, vec3 o, vec3 d, float lo, float hi, bool inside, out float t) {
    t = -1.0;
    float threshold = object_at(index).a.x;
    uint first = floatBitsToUint(object_at(index).a.y);
    uint count = floatBitsToUint(object_at(index).a.z);
    float a = lo;
    // Each piece ends at the next component interval end; there are at most 2·count of them.
    // Every loop here tests at its end (see blob_poly_first_change).
    uint piece = 0u;
    if (!(a < hi)) {
        return false;
    }
    do {
        float b = hi;
        vec4 k = vec4(0.0);
        float k4 = 0.0;
        bool suspect = false;
        do {
            ++piece;
            b = hi;
            k = vec4(-threshold, 0.0, 0.0, 0.0);
            k4 = 0.0;
            bool reached = false;
            uint j = 0u;
            do {
                vec4 c = object_at(first + j).a;
                float t0, t1;
                if (!sphere_roots(o, d, c, t0, t1) || t1 <= a) {
                    continue;
                }
                if (t0 > a) {
                    b = min(b, t0);
                    continue;
                }
                b = min(b, t1);
                // Reaches over the piece from a: s·q(x)² with q(x) = 1 − |oc + x·d|²/r², x = t − a.
                vec2 s = object_at(first + j).b.xy;
                vec3 oc = o + a * d - c.xyz;
                float q0 = 1.0 - dot(oc, oc) * s.y;
                float q1 = -2.0 * dot(oc, d) * s.y;
                float q2 = -dot(d, d) * s.y;
                k += s.x * vec4(q0 * q0, 2.0 * q0 * q1, q1 * q1 + 2.0 * q0 * q2, 2.0 * q1 * q2);
                k4 += s.x * q2 * q2;
                reached = true;
            } while (++j < count);
            if (reached && blob_piece_may_change(k, k4, b - a, inside)) {
                suspect = true;
                break;
            }
            a = b;
        } while (piece <= 2u * count && a < hi);
        if (!suspect) {
            return false;
        }
        float x;
        if (blob_poly_first_change(k, k4, b - a, inside, x)) {
            t = a + x;
            return t > lo && t < hi;
        }
        a = b;
    } while (piece <= 2u * count && a < hi);
    return false;
}

// The outward normal −∇F (unnormalised) at p.
vec3 blob_normal(uint index, vec3 p) {
    uint first = floatBitsToUint(object_at(index).a.y);
    uint count = floatBitsToUint(object_at(index).a.z);
    vec3 n = vec3(0.0);
    uint j = 0u;
    do {
        vec4 c = object_at(first + j).a;
        vec2 s = object_at(first + j).b.xy;
        vec3 v = p - c.xyz;
        float q = 1.0 - dot(v, v) * s.y;
        if (q > 0.0) {
            n += (4.0 * s.x * q * s.y) * v;
        }
    } while (++j < count);
    return n;
}

#endif
