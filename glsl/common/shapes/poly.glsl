// Real roots of a monic quartic in an interval, after Yuksel 2022, "High-Performance
// Polynomial Root Finding for Graphics" (HPG): the roots of the derivative split the interval
// into pieces where the polynomial is monotonic, and each piece whose ends differ in sign holds
// one root, found by Newton steps kept inside the piece by bisection. src/shape/poly.rs runs
// the same scheme in f64.
#ifndef LUCH_SHAPE_POLY_GLSL
#define LUCH_SHAPE_POLY_GLSL

#include "crossings.glsl"

// p(x) = x⁴ + c.w x³ + c.z x² + c.y x + c.x
float quartic(vec4 c, float x) {
    return (((x + c.w) * x + c.z) * x + c.y) * x + c.x;
}

// p'(x) = 4x³ + 3 c.w x² + 2 c.z x + c.y
float quartic_slope(vec4 c, float x) {
    return ((4.0 * x + 3.0 * c.w) * x + 2.0 * c.z) * x + c.y;
}

// p''(x) = 12x² + 6 c.w x + 2 c.z
float quartic_curvature(vec4 c, float x) {
    return (12.0 * x + 6.0 * c.w) * x + 2.0 * c.z;
}

// The root in [lo, hi] of a function monotonic there whose ends differ in sign: `slope`
// selects p' (true, with p'' as its derivative) or p (with p').
float monotonic_root(vec4 c, bool slope, float lo, float hi) {
    float f_lo = slope ? quartic_slope(c, lo) : quartic(c, lo);
    bool rising = f_lo < 0.0;
    float x = 0.5 * (lo + hi);
    for (int i = 0; i < 32; ++i) {
        float f = slope ? quartic_slope(c, x) : quartic(c, x);
        float df = slope ? quartic_curvature(c, x) : quartic_slope(c, x);
        if (f == 0.0) {
            break;
        }
        if ((f < 0.0) == rising) {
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

// The roots of p in [lo, hi], in increasing order, into c (count at most 4). A root where p
// only touches zero (a tangent ray) is found only when p is exactly 0 at a critical point.
void quartic_roots(vec4 k, float lo, float hi, inout Crossings c) {
    // Critical points of p': the roots of p'' = 12x² + 6 k.w x + 2 k.z. Both lists of ends are
    // vectors (crossings.glsl's lane_at).
    vec4 ends1 = vec4(lo);
    uint n1 = 1u;
    float disc = 36.0 * k.w * k.w - 96.0 * k.z;
    if (disc > 0.0) {
        float s = sqrt(disc);
        float q = -0.5 * (6.0 * k.w + (k.w < 0.0 ? -s : s));
        float x0 = q / 12.0;
        float x1 = q == 0.0 ? x0 : 2.0 * k.z / q;
        float a = min(x0, x1);
        float b = max(x0, x1);
        if (a > lo && a < hi) {
            ends1 = lane_with(ends1, n1++, a);
        }
        if (b > lo && b < hi) {
            ends1 = lane_with(ends1, n1++, b);
        }
    }
    ends1 = lane_with(ends1, n1++, hi);
    // Critical points of p: the roots of p' between consecutive ends. The list starts at lo;
    // `ends2` holds the rest (at most three roots and hi).
    vec4 ends2 = vec4(hi);
    uint n2 = 1u;
    // Both lists hold two ends at least, so these loops test at their end (do-whiles: llvmpipe
    // leaves a loop at the end of a pass once no lane is left in it, so a test at the top costs
    // one more pass, a root search included, with every lane masked off).
    uint i = 0u;
    do {
        float a = lane_at(ends1, i);
        float b = lane_at(ends1, i + 1u);
        float fa = quartic_slope(k, a);
        float fb = quartic_slope(k, b);
        if ((fa < 0.0) != (fb < 0.0)) {
            ends2 = lane_with(ends2, n2++ - 1u, monotonic_root(k, true, a, b));
        }
    } while (++i + 1u < n1);
    ends2 = lane_with(ends2, n2++ - 1u, hi);
    i = 0u;
    do {
        float a = i == 0u ? lo : lane_at(ends2, i - 1u);
        float b = lane_at(ends2, i);
        float fa = quartic(k, a);
        float fb = quartic(k, b);
        if (fa == 0.0) {
            crossings_push(c, a, 0u);
        } else if ((fa < 0.0) != (fb < 0.0) && fb != 0.0) {
            crossings_push(c, monotonic_root(k, false, a, b), 0u);
        }
    } while (++i + 1u < n2);
}

#endif
